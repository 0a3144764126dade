#!/usr/bin/env bash
# Reading time of every main file of a farm-file corpus (issue 18 goal:
# at most 1 s each): `sprayplan fields FILE --json` once per file, wall
# time, the slowest files first. Usage:
#   cargo build --release && bash tools/bench_fields.sh [CORPUS_DIR]
set -euo pipefail
root="$(cd "$(dirname "$0")/.." && pwd)"
corpus="${1:-$root/tests/data/fields}"
bin="${SPRAYPLAN_BIN:-$root/target/release/sprayplan}"
python3 - "$corpus" "$bin" <<'PY'
import json, subprocess, sys, time, os
corpus, binary = sys.argv[1], sys.argv[2]
rows = []
for e in json.load(open(os.path.join(corpus, "INDEX.json"))):
    path = os.path.join(corpus, e["file"])
    if e.get("role") != "main" or not os.path.exists(path):
        continue
    t = time.perf_counter()
    p = subprocess.run([binary, "fields", path, "--json"], capture_output=True)
    rows.append((time.perf_counter() - t, p.returncode, e["file"], os.path.getsize(path)))
rows.sort(reverse=True)
for dt, rc, f, size in rows[:8]:
    print(f"{dt*1000:7.0f} ms  exit {rc}  {size/1024:7.0f} KiB  {f}")
over = [r for r in rows if r[0] > 1.0]
print(f"{len(rows)} files, slowest {rows[0][0]*1000:.0f} ms, {len(over)} over 1 s")
sys.exit(1 if over else 0)
PY
