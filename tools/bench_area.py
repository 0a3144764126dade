#!/usr/bin/env python3
"""Area coverage benchmark (issue 10): sprayplan beside Fields2Cover.

Runs `sprayplan plan --report` on the three fields of
../shared/benchmarks/area (rect, lshape, obstacles) and on a generated 50 ha
field with five buildings, and prints, per field: covered %, area sprayed
where forbidden, swath path (swaths and the moves between them, as F2C
counts it: no headland passes, no legs from and to home), full path, turns
(swath-to-swath joins, as F2C counts them) and planning time.

Fields2Cover runs in the same run when `import fields2cover` works (e.g.
`/work/venv-f2c/bin/python tools/bench_area.py`): brute-force angle
(OBJ_NSwath), one headland, boustrophedon and its route planner, on the
field with the grown buildings, the low shed and the no-spray zones as
holes. Without it the script says so and prints F2C's best as recorded in
the benchmark folder's README (measured on this machine, same fields).

Usage: tools/bench_area.py [--bin target/release/sprayplan] [--dir ../shared/benchmarks/area]
"""

from __future__ import annotations

import argparse
import json
import math
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
# F2C's best per field, from ../shared/benchmarks/area/README.md ("Fields2Cover's best")
F2C_RECORDED = {
    "rect": {"path_m": 8861.7, "spray_m": 8700.1, "turns": 29, "covered_pct": 99.94, "forbidden_m2": 0.0},
    "lshape": {"path_m": 8672.9, "spray_m": 8290.0, "turns": 54, "covered_pct": 99.63, "forbidden_m2": 0.0},
    "obstacles": {"path_m": 8921.0, "spray_m": 8306.0, "turns": 65, "covered_pct": 98.26, "forbidden_m2": 0.0},
}


def big_field(path: Path) -> None:
    """A 50 ha field (1000 x 500 m) with five blocking buildings."""
    obstacles = []
    for i, (x, y) in enumerate([(150, 120), (380, 330), (520, 90), (700, 260), (860, 400)]):
        obstacles.append({"id": f"B{i + 1}", "polygon": [[x, y], [x + 30, y], [x + 30, y + 20], [x, y + 20]],
                          "height": 10.0})
    scenario = {
        "name": "big-50ha-5-buildings",
        "origin": {"lat": 47.397742, "lon": 8.545594, "alt": 488.0},
        "frame": "enu",
        "field": {"boundary": [[0, 0], [1000, 0], [1000, 500], [0, 500]]},
        "home": [4, 4],
        "obstacles": obstacles,
        "vehicle": {"autopilot": "ardupilot", "altitude": 5.0, "speed": 5.0, "flow_lpm": 6.0,
                    "pump": {"method": "servo", "channel": 9, "on_pwm": 1900, "off_pwm": 1100}},
        "area": {"swath_m": 5.0, "rate_l_ha": 50.0},
        "planner": {"seed": 1, "safety_margin": 2.0},
    }
    path.write_text(json.dumps(scenario))


def px4_copy(scenario: Path, tmp: Path) -> Path:
    """The scenario on PX4 (actuator pump): its pump waypoints carry a 0.3 m acceptance radius."""
    s = json.loads(scenario.read_text())
    s["vehicle"]["autopilot"] = "px4"
    s["vehicle"]["pump"] = {"method": "actuator", "index": 1}
    out = tmp / f"{scenario.stem}-px4.json"
    out.write_text(json.dumps(s))
    return out


def ours(binary: str, scenario: Path, tmp: Path) -> dict:
    report = tmp / (scenario.stem + ".report.json")
    t0 = time.perf_counter()
    p = subprocess.run([binary, "plan", str(scenario), "--quiet", "--max-items", "100000", "--report", str(report)],
                       capture_output=True, text=True, timeout=600)
    wall = time.perf_counter() - t0
    if p.returncode != 0:
        raise SystemExit(f"sprayplan failed on {scenario}: {p.stderr.strip()}")
    r = json.loads(report.read_text())
    a = r["area"]
    st = a["stretches"]
    swath_idx = [i for i, s in enumerate(st) if isinstance(s["kind"], dict) and "Swath" in s["kind"]]
    lead = a["lead_m"]
    # swaths and the moves between them (F2C's path): first swath start .. last swath end
    swath_path = 0.0
    swath_spray = 0.0
    if swath_idx:
        for s in st[swath_idx[0]:swath_idx[-1] + 1]:
            pts = s["path"]
            length = sum(math.dist(p, q) for p, q in zip(pts, pts[1:]))
            swath_path += length
            if s["spray"]:
                # the lead-in r before the start (on the swath line, or the
                # last r of a straight approach into the start) and the
                # lead-out r past the end
                swath_path += 2 * lead
                swath_spray += length
    leads = 2 * lead * len(swath_idx)
    # swaths flown in through a lead-in waypoint on their own line (the
    # transit before them ends on that line)
    on_line = 0
    for i in swath_idx:
        (ax, ay), (bx, by) = st[i]["path"][0], st[i]["path"][-1]
        prev = st[i - 1]
        lx, ly = prev["path"][-1] if not prev["spray"] else (ax, ay)
        if abs((bx - ax) * (ly - ay) - (by - ay) * (lx - ax)) / max(math.dist((ax, ay), (bx, by)), 1e-9) < 1e-3:
            on_line += 1
    return {
        "covered_pct": a["covered_pct"], "forbidden_m2": a["forbidden_m2"], "swath_path_m": swath_path,
        "swath_spray_m": swath_spray, "moves_m": swath_path - swath_spray - leads,
        "lead_ins": on_line, "overlap_pct": a["overlap_pct"],
        "path_m": a["path_m"], "swaths": len(swath_idx), "turns": max(len(swath_idx) - 1, 0),
        "corners": a["turns"], "planning_ms": r["planning_ms"], "wall_s": wall,
        "sprayable_ha": a["sprayable_ha"], "job_s": r["job_time_s"],
        "within_pct": 100.0 * (r.get("dose") or {}).get("dose_within_10pct_share", float("nan")),
        "over_pct": 100.0 * (r.get("dose") or {}).get("dose_over_1_5x_share", float("nan")),
    }


def f2c_run(scenario: Path):
    """Fields2Cover on the same field, or None when it cannot be imported."""
    try:
        import fields2cover as f2c  # noqa: F401
    except Exception as e:  # not installed, or its runtime libraries are missing
        return None, f"{type(e).__name__}: {e}"
    s = json.loads(scenario.read_text())
    w = s["area"]["swath_m"]
    margin = s.get("planner", {}).get("safety_margin", 2.0)
    alt = s["vehicle"]["altitude"]

    def ring(pts):
        r = f2c.LinearRing()
        for x, y in pts + [pts[0]]:
            r.addPoint(f2c.Point(float(x), float(y)))
        return r

    def grow(pts, d):
        # mitre offset of a convex ring, outward by d
        n = len(pts)
        area2 = sum(pts[i][0] * pts[(i + 1) % n][1] - pts[(i + 1) % n][0] * pts[i][1] for i in range(n))
        sgn = 1.0 if area2 > 0 else -1.0
        lines = []
        for i in range(n):
            (x0, y0), (x1, y1) = pts[i], pts[(i + 1) % n]
            L = math.hypot(x1 - x0, y1 - y0)
            nx, ny = sgn * (y1 - y0) / L, -sgn * (x1 - x0) / L
            lines.append(((x0 + nx * d, y0 + ny * d), (x1 - x0, y1 - y0)))
        out = []
        for i in range(n):
            (p, u), (q, v) = lines[i - 1], lines[i]
            den = u[0] * v[1] - u[1] * v[0]
            t = ((q[0] - p[0]) * v[1] - (q[1] - p[1]) * v[0]) / den
            out.append((p[0] + t * u[0], p[1] + t * u[1]))
        return out

    t0 = time.perf_counter()
    cell = f2c.Cell(ring(s["field"]["boundary"]))
    for o in s.get("obstacles", []):
        pts = o["polygon"]
        cell.addRing(ring(grow(pts, margin) if o["height"] > alt - 1.0 else pts))
    for z in s["area"].get("no_spray", []):
        cell.addRing(ring(z["polygon"]))
    cells = f2c.Cells(cell)
    robot = f2c.Robot(w, w)
    robot.setMinTurningRadius(0.5)
    mainland = f2c.HG_Const_gen().generateHeadlandArea(cells, w, 1)
    angle = f2c.SG_BruteForce().computeBestAngle(f2c.OBJ_NSwath(), w, mainland.getGeometry(0))
    swaths = f2c.SG_BruteForce().generateSwaths(angle, w, mainland.getGeometry(0))
    route = f2c.RP_Boustrophedon().genSortedSwaths(swaths)
    path = f2c.PP_PathPlanning().planPath(robot, route, f2c.PP_DubinsCurves())
    return {"path_m": path.length(), "turns": swaths.size() - 1, "plan_s": time.perf_counter() - t0,
            "order": "boustrophedon", "covered_pct": float("nan"), "forbidden_m2": float("nan")}, ""


def main() -> int:
    ap = argparse.ArgumentParser()
    ap.add_argument("--bin", default=os.environ.get("SPRAYPLAN_BIN", str(ROOT / "target" / "release" / "sprayplan")))
    ap.add_argument("--dir", default=str(ROOT.parent.parent / "shared" / "benchmarks" / "area"))
    args = ap.parse_args()
    bench = Path(args.dir)
    if not bench.is_dir():
        bench = Path("/work/shared/benchmarks/area")
    with tempfile.TemporaryDirectory() as td:
        tmp = Path(td)
        fields = [bench / f"{n}.json" for n in ("rect", "lshape", "obstacles")]
        big = tmp / "big-50ha.json"
        big_field(big)
        # the same fields on PX4 (acceptance radius 0.3 m at the pump waypoints)
        px4 = [px4_copy(f, tmp) for f in fields]
        print(f"{'field':13} {'ha':>6} {'covered %':>9} {'forbid m2':>9} {'swath path m':>12} {'F2C live m':>10} "
              f"{'F2C best m':>10} {'ratio':>6} {'turns':>5} {'F2C':>4} {'spray m':>8} {'F2C':>7} "
              f"{'moves m':>8} {'F2C':>6} {'full path m':>11} {'plan ms':>8} {'overlap %':>9} {'lead-ins':>8} "
              f"{'job s':>7} {'dose ±10 %':>10} {'>1.5x':>6}")
        f2c_note = None
        for f in fields + [big] + px4:
            o = ours(args.bin, f, tmp)
            name = f.stem
            base = name.removesuffix("-px4")
            try:
                live, why = (None, "") if name not in F2C_RECORDED else f2c_run(f)
            except Exception as e:  # an F2C API difference: say so, use the recorded figures
                live, why = None, f"F2C failed on {name}: {type(e).__name__}: {e}"
            if live is None and name in F2C_RECORDED:
                f2c_note = why
            best = F2C_RECORDED.get(base)
            lp = live["path_m"] if live else float("nan")
            bp = best["path_m"] if best else float("nan")
            bt = best["turns"] if best else ""
            bs = best["spray_m"] if best else float("nan")
            print(f"{name:13} {o['sprayable_ha']:6.2f} {o['covered_pct']:9.2f} {o['forbidden_m2']:9.2f} "
                  f"{o['swath_path_m']:12.1f} {lp:10.1f} {bp:10.1f} "
                  f"{o['swath_path_m'] / bp if best else float('nan'):6.3f} "
                  f"{o['turns']:5} {bt!s:>4} {o['swath_spray_m']:8.1f} {bs:7.1f} "
                  f"{o['moves_m']:8.1f} {bp - bs:6.1f} {o['path_m']:11.1f} {o['planning_ms']:8.0f} "
                  f"{o['overlap_pct']:9.2f} {o['lead_ins']:5}/{o['swaths']:<3} "
                  f"{o['job_s']:7.0f} {o['within_pct']:10.1f} {o['over_pct']:6.1f}")
        if f2c_note is not None:
            print(f"\nFields2Cover not run here ({f2c_note}); 'F2C live' is empty")
        else:
            print("\nF2C live: Fields2Cover in this run (boustrophedon, n_swath brute-force angle, one headland)")
        print(f"F2C best: its best plan per field as recorded in {bench}/README.md (route planner); "
              "ratio = our swath path / F2C best")
        print("swath path: swaths + moves between them (+ the lead before/after each swath), no headland, "
              "no home legs, as F2C counts; turns: swath-to-swath joins")
        print("spray m: the swaths alone; moves m: swath path - spray - leads (F2C: its transit)")
        print("lead: r before and after each swath (ArduPilot WPNAV_RADIUS 2 m; *-px4 rows: PX4 param2 0.3 m); "
              "sprayplan orders for the whole job (home to home), F2C's path is open at both ends")
        print("lead-ins: swaths flown in through a lead-in waypoint on their own line / swaths (the others fly "
              "straight into their start, the early pump ON landing on sprayable ground)")
        print("job s: the job's predicted flight time; dose: the flown-spray model's shares of the sprayable "
              "area dosed within 10 % of the planned rate and above 1.5x (fields without a flow: nan)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
