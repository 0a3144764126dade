#!/usr/bin/env bash
# Every field under 100 ha of a farm-file corpus imported and planned as an
# area job (issue 18 goal), whatever its vertex count: `sprayplan plan FILE
# --field N` per field, its CPU time (user + system, steadier than the wall
# clock on a shared machine), exit status, the report's forbidden area and
# coverage. The same fields and rules as tests/fields_plan.rs (which CI
# runs on the fields of at most 100 vertices and the rasters): no AgOpenGPS
# `Sections` coverage patches, no file the index notes as "not farm data"
# (the Mission Planner no-fly-zone KMZs), a field narrower than the 5 m
# swath planned again at 2 m, the pump's flow the import's choice. A field
# refused as one that "cannot be flown" (its prescription's rates further
# apart than the speeds) is listed, not counted as a failure. Usage:
#   cargo build --release && bash tools/plan_fields.sh [CORPUS_DIR] [TIMEOUT_S]
set -euo pipefail
root="$(cd "$(dirname "$0")/.." && pwd)"
corpus="${1:-$root/tests/data/fields}"
limit="${2:-600}"
bin="${SPRAYPLAN_BIN:-$root/target/release/sprayplan}"
python3 - "$corpus" "$bin" "$limit" <<'PY'
import json, os, resource, subprocess, sys, tempfile
corpus, binary, limit = sys.argv[1], sys.argv[2], float(sys.argv[3])
rows, bad, refused, unread = [], [], [], []
for e in json.load(open(os.path.join(corpus, "INDEX.json"))):
    path = os.path.join(corpus, e["file"])
    not_farm = any("not farm data" in n for n in e.get("notes", []))
    if e.get("role") != "main" or not_farm or not os.path.exists(path):
        continue
    keep = e["expected"].get("placemarks_in_Boundaries_folders")
    p = subprocess.run([binary, "fields", path, "--json"], capture_output=True)
    if p.returncode != 0:
        unread.append(f"{e['file']}: {p.stderr.decode().strip()}")
        continue
    for i, f in enumerate(json.loads(p.stdout)["fields"]):
        if f["area_m2"] is None or f["area_m2"] >= 1e6 or (keep is not None and f["name"] not in keep):
            continue
        d = tempfile.mkdtemp()
        out, rep = os.path.join(d, "m.waypoints"), os.path.join(d, "r.json")
        def run(swath):
            cmd = [binary, "plan", path, "--field", str(i + 1), "--obstacle-height", "10",
                   "--swath", swath, "-o", out, "--report", rep, "-q"]
            try:
                q = subprocess.run(cmd, capture_output=True, timeout=limit)
                return q.returncode, q.stderr.decode().strip()
            except subprocess.TimeoutExpired:
                return "timeout", f"over {limit:.0f} s"
        def cpu():
            r = resource.getrusage(resource.RUSAGE_CHILDREN)
            return r.ru_utime + r.ru_stime
        t = cpu()
        rc, err = run("5")
        if rc != 0 and "no 5 m swath fits" in err:
            rc, err = run("2")
        dt = cpu() - t
        why = err
        if rc == 0:
            a = json.load(open(rep))["area"]
            if a["forbidden_m2"] != 0 or a["covered_pct"] < 90:
                rc, why = "checks", f"forbidden {a['forbidden_m2']} m², covered {a['covered_pct']} %"
        label = f"{e['file']} field {i + 1} {f['name']!r} ({f['area_m2'] / 1e4:.2f} ha, {f['outer_vertices']} vertices)"
        status = "planned" if rc == 0 else "refused" if rc == 2 and "cannot be flown" in why else "FAILED"
        rows.append((dt, label, status))
        if status == "refused":
            refused.append(f"{label}: {why}")
        elif rc != 0:
            bad.append(f"{label}: {why}")
for dt, label, status in sorted(rows, reverse=True) if os.environ.get("ALL") is None else rows:
    if os.environ.get("ALL") is not None or dt > 3 or status != "planned":
        print(f"{dt:7.1f} s  {status:8}  {label}")
print("| format | fields | planned | refused | failed | slowest (CPU) |")
print("| --- | --- | --- | --- | --- | --- |")
for kind in sorted({label.split("/")[0] for _, label, _ in rows}):
    of = [(dt, st) for dt, label, st in rows if label.split("/")[0] == kind]
    n = lambda s: sum(1 for _, st in of if st == s)
    print(f"| {kind} | {len(of)} | {n('planned')} | {n('refused')} | {n('FAILED')} | {max(dt for dt, _ in of):.1f} s |")
print(f"{len(rows)} fields: {len(rows) - len(bad) - len(refused)} planned, {len(refused)} refused, {len(bad)} failed; slowest {max(r[0] for r in rows):.1f} s; {len(unread)} files refused by `fields`")
for u in unread:
    print("UNREAD", u)
for r in refused:
    print("REFUSED", r)
for b in bad:
    print("FAILED", b)
sys.exit(1 if bad else 0)
PY
