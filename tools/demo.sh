#!/usr/bin/env bash
# Plans the bundled paper scenario and exports everything into out/paper-30/.
set -euo pipefail
cd "$(dirname "$0")/.."
scenario="${1:-missions/paper-30.json}"
name="$(basename "${scenario%.*}")"
out="out/$name"
mkdir -p "$out"
cargo build --release --quiet
target/release/sprayplan plan "$scenario" \
  -o "$out/mission.waypoints" --plan "$out/mission.plan" --geojson "$out/mission.geojson" \
  --report "$out/report.json" --svg "$out/route.svg" --convergence "$out/convergence.svg"
echo "wrote $out/: mission.waypoints mission.plan mission.geojson report.json route.svg convergence.svg"
# the bundled hilly field over its DEM (missions/hilly-field.dem.tif, made by
# `cargo run --release --example make_hilly_dem`): AMSL heights over the ground
if [ -z "${1:-}" ]; then
  mkdir -p out/hilly-field
  target/release/sprayplan plan missions/hilly-field.json \
    -o out/hilly-field/mission.waypoints --plan out/hilly-field/mission.plan \
    --geojson out/hilly-field/mission.geojson --report out/hilly-field/report.json
  echo "wrote out/hilly-field/: mission.waypoints mission.plan mission.geojson report.json"
fi
