#!/usr/bin/env bash
# Every field under 100 ha of a farm-file corpus imported and planned as an
# area job (issue 18 goal), whatever its vertex count: `sprayplan plan FILE
# --field N` per field, wall time, exit status, the report's forbidden area
# and coverage. The same fields and rules as tests/fields_plan.rs (which CI
# runs on the fields of at most 100 vertices and the rasters): no AgOpenGPS
# `Sections` coverage patches, no kmz no-fly zones, a field narrower than
# the 5 m swath planned again at 2 m and 1.2 L/min. Usage:
#   cargo build --release && bash tools/plan_fields.sh [CORPUS_DIR] [TIMEOUT_S]
set -euo pipefail
root="$(cd "$(dirname "$0")/.." && pwd)"
corpus="${1:-$root/tests/data/fields}"
limit="${2:-600}"
bin="${SPRAYPLAN_BIN:-$root/target/release/sprayplan}"
python3 - "$corpus" "$bin" "$limit" <<'PY'
import json, os, subprocess, sys, tempfile, time
corpus, binary, limit = sys.argv[1], sys.argv[2], float(sys.argv[3])
rows, bad = [], []
for e in json.load(open(os.path.join(corpus, "INDEX.json"))):
    path = os.path.join(corpus, e["file"])
    if e.get("role") != "main" or e["kind"] == "kmz" or not os.path.exists(path):
        continue
    keep = e["expected"].get("placemarks_in_Boundaries_folders")
    p = subprocess.run([binary, "fields", path, "--json"], capture_output=True)
    if p.returncode != 0:
        continue
    for i, f in enumerate(json.loads(p.stdout)["fields"]):
        if f["area_m2"] is None or f["area_m2"] >= 1e6 or (keep is not None and f["name"] not in keep):
            continue
        d = tempfile.mkdtemp()
        out, rep = os.path.join(d, "m.waypoints"), os.path.join(d, "r.json")
        def run(swath, flow):
            cmd = [binary, "plan", path, "--field", str(i + 1), "--obstacle-height", "10",
                   "--swath", swath, "--flow-lpm", flow, "-o", out, "--report", rep, "-q"]
            try:
                q = subprocess.run(cmd, capture_output=True, timeout=limit)
                return q.returncode, q.stderr.decode().strip()
            except subprocess.TimeoutExpired:
                return "timeout", f"over {limit:.0f} s"
        t = time.perf_counter()
        rc, err = run("5", "6")
        if rc != 0 and "no 5 m swath fits" in err:
            rc, err = run("2", "1.2")
        dt = time.perf_counter() - t
        why = err
        if rc == 0:
            a = json.load(open(rep))["area"]
            if a["forbidden_m2"] != 0 or a["covered_pct"] < 90:
                rc, why = "checks", f"forbidden {a['forbidden_m2']} m², covered {a['covered_pct']} %"
        label = f"{e['file']} field {i + 1} {f['name']!r} ({f['area_m2'] / 1e4:.2f} ha, {f['outer_vertices']} vertices)"
        rows.append((dt, label))
        if rc != 0:
            bad.append(f"{label}: {why}")
rows.sort(reverse=True)
for dt, label in rows[:8]:
    print(f"{dt:7.1f} s  {label}")
print(f"{len(rows)} fields, slowest {rows[0][0]:.1f} s, {len(bad)} not planned")
for b in bad:
    print("NOT PLANNED", b)
sys.exit(1 if bad else 0)
PY
