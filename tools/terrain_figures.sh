#!/usr/bin/env bash
# The figures of docs/terrain.md ("Jobs over test DEMs"): the hilly field's
# spot job and an area job on its field, over the bundled DEM and the two
# test DEMs of tools/make_test_dems.py, on both autopilots.
# bash tools/terrain_figures.sh   (after cargo build --release)
set -u
root=$(cd "$(dirname "$0")/.." && pwd)
bin=${SPRAYPLAN_BIN:-$root/target/release/sprayplan}
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
cp "$root/missions/hilly-field.dem.tif" "$work/"
python3 "$root/tools/make_test_dems.py" "$work"
python3 - "$root/missions/hilly-field.json" "$work" <<'PY'
import json, sys
v = json.load(open(sys.argv[1]))
json.dump(v, open(sys.argv[2] + '/spot.json', 'w'))
a = dict(v)
del a['spray_points']
a['vehicle'] = dict(v['vehicle'], flow_lpm=6.0)
a['area'] = {"swath_m": 6.0, "rate_l_ha": 50.0, "headland_passes": 1}
json.dump(a, open(sys.argv[2] + '/area.json', 'w'))
# the area job with a pump that takes a level: a servo (ArduPilot) or an
# actuator (PX4) with a flow curve, 6 L/min at its ON level
c = dict(a)
c['vehicle'] = dict(a['vehicle'], pump={"method": "servo", "channel": 9, "on_pwm": 1900, "off_pwm": 1100,
                                       "flow_curve": [[1150, 0.3], [1900, 6.0], [2000, 7.0]]})
json.dump(c, open(sys.argv[2] + '/curve-ardupilot.json', 'w'))
c['vehicle'] = dict(a['vehicle'], autopilot="px4",
                    pump={"method": "actuator", "index": 1, "on_value": 1.0, "off_value": -1.0,
                          "flow_curve": [[-0.9, 0.3], [1.0, 6.0]]})
json.dump(c, open(sys.argv[2] + '/curve-px4.json', 'w'))
PY
echo "| DEM | job | autopilot | result | sorties | items | predicted s | ground / map ha | wall s |"
echo "| --- | --- | --- | --- | --- | --- | --- | --- | --- |"
for dem in hilly-field.dem.tif gully.tif terrace.tif; do
  for job in spot area curve; do
    for ap in ardupilot px4; do
      extra=()
      [ "$ap" = px4 ] && extra=(--pump actuator)
      file=$job.json
      [ "$job" = curve ] && { file=curve-$ap.json; extra=(); }
      start=$(date +%s.%N)
      "$bin" plan "$work/$file" --dem "$work/$dem" --autopilot "$ap" "${extra[@]}" \
        -o "$work/o.waypoints" --report "$work/r.json" --quiet 2>"$work/err" 
      rc=$?
      wall=$(echo "$(date +%s.%N) - $start" | bc)
      if [ $rc = 0 ]; then
        python3 - "$work/r.json" "$dem" "$job" "$ap" "$wall" <<'PY'
import json, sys
r = json.load(open(sys.argv[1]))
a = r.get('area', {})
g = f"{a['ground_ha']:.3f} / {a['sprayable_ha']:.3f}" if 'ground_ha' in a else '—'
t = ' + '.join(f"{s['predicted_s']:.0f}" for s in r['sorties'])
print(f"| {sys.argv[2]} | {sys.argv[3]} | {sys.argv[4]} | planned | {len(r['sorties'])} | "
      f"{r['mission_items']} | {t} | {g} | {float(sys.argv[5]):.2f} |")
PY
      else
        echo "| $dem | $job | $ap | exit $rc: $(cut -c1-110 "$work/err" | sed 's/|/\\|/g') | | | | | $(printf %.2f "$wall") |"
      fi
    done
  done
done
