#!/usr/bin/env python3
"""Sortie-planner benchmark, side by side: sprayplan vs PyVRP vs OR-Tools.

Runs the Rust benchmark (``cargo run --release --example bench_cvrp``) on
the CVRPLIB instances of ``tools/data/cvrp/`` (capacity only, unlimited
routes, no service, route gap 0, TSPLIB-rounded distances: the objective is
the distance), then solves the very same instances with PyVRP (1 s and
10 s) and OR-Tools routing with a capacity dimension (guided local search,
1 s and 10 s), and prints a markdown table with our ratio to each.

``--json FILE`` runs a generic instance instead (``{"cost": [[..]],
"service": [..], "demand": [..], "capacity": .., "max_route_cost": ..,
"route_gap": ..}``, node 0 the depot; absent or null limits are unlimited):
PyVRP gets the cost matrix as durations (scaled to integers), the service
durations, the capacity, the maximum route duration and a fixed vehicle
cost of ``route_gap``; every solver's routes are then scored on the float
costs by one formula, ``Σ (arcs + service) + route_gap × (routes - 1)``.
``--random N`` writes such an instance (N customers, seeded) to try that
path.

Usage (any python with ``pyvrp`` and ``ortools``, see
``tools/requirements-bench.txt``)::

    python tools/bench_cvrp.py [--quick] [--seeds N] [--json FILE]... [--random N]
        [--bin PATH]

``--bin PATH`` runs a built ``bench_cvrp`` binary instead of ``cargo run``.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import random
import subprocess
import sys
import tempfile
import time

REPO = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
CVRP = {  # name: optimum (best known total distance)
    "A-n32-k5": 784,
    "E-n51-k5": 521,
    "X-n101-k25": 27591,
    "X-n120-k6": 13332,
    "X-n157-k13": 16876,
    "X-n209-k16": 30656,
    "X-n261-k13": 26558,
}
SCALE = 1000  # float durations to PyVRP's integers (ms for seconds)


def vrp_path(name):
    """tools/data/cvrp/NAME.vrp, else the shared benchmark folder."""
    local = os.path.join(REPO, "tools", "data", "cvrp", f"{name}.vrp")
    if os.path.exists(local):
        return local
    return os.path.join(REPO, "..", "shared", "benchmarks", "cvrp", f"{name}.vrp")


def read_vrp(path):
    """A VRPLIB EUC_2D file: the rounded distance matrix, demands, capacity.

    Takes CVRPLIB's own header layout (``KEY : \tvalue\t``, section names
    followed by tabs) as well as plain spaces."""
    coords, demand, capacity, section = [], [], None, ""
    with open(path) as f:
        for raw in f:
            line = raw.strip()
            if not line:
                continue
            if ":" in line:
                key, value = (x.strip() for x in line.split(":", 1))
                if key == "CAPACITY":
                    capacity = float(value)
                continue
            if line in ("NODE_COORD_SECTION", "DEMAND_SECTION", "DEPOT_SECTION"):
                section = line
                continue
            if line == "EOF":
                break
            f_ = line.split()
            if section == "NODE_COORD_SECTION":
                coords.append((float(f_[1]), float(f_[2])))
            elif section == "DEMAND_SECTION":
                demand.append(float(f_[1]))
    d = [[float(int(math.dist(a, b) + 0.5)) for b in coords] for a in coords]
    return {"cost": d, "demand": demand, "capacity": capacity,
            "service": [0.0] * len(d), "max_route_cost": None, "route_gap": 0.0}


def read_json(path):
    with open(path) as f:
        inst = json.load(f)
    n = len(inst["cost"])
    inst.setdefault("service", [0.0] * n)
    inst.setdefault("demand", [0.0] * n)
    for k in ("capacity", "max_route_cost"):
        inst.setdefault(k, None)
    inst["route_gap"] = inst.get("route_gap") or 0.0
    return inst


def objective(inst, routes):
    """Σ route (arcs + service) + route_gap × (routes - 1), on the floats."""
    c, s = inst["cost"], inst["service"]
    total, count = 0.0, 0
    for r in routes:
        if not r:
            continue
        prev, arcs, serv = 0, 0.0, 0.0
        for v in r:
            arcs += c[prev][v]
            serv += s[v]
            prev = v
        arcs += c[prev][0]
        total += arcs + serv
        count += 1
    return total + inst["route_gap"] * max(count - 1, 0)


def feasible(inst, routes):
    seen = sorted(v for r in routes for v in r)
    if seen != list(range(1, len(inst["cost"]))):
        return False
    for r in routes:
        load = sum(inst["demand"][v] for v in r)
        if inst["capacity"] is not None and load > inst["capacity"] + 1e-9:
            return False
        if inst["max_route_cost"] is not None:
            cost = objective({**inst, "route_gap": 0.0}, [r])
            if cost > inst["max_route_cost"] + 1e-6:
                return False
    return True


def ints(xs):
    return [int(round(x * SCALE)) for x in xs]


def solve_pyvrp(inst, seconds, seed=1):
    from pyvrp import Model
    from pyvrp.stop import MaxRuntime

    c, n = inst["cost"], len(inst["cost"])
    integral = all(float(x).is_integer() for row in c for x in row) and not any(inst["service"])
    scale = 1 if integral else SCALE
    start = time.perf_counter()
    m = Model()
    cap = inst["capacity"]
    demand_scale = 1 if all(float(d).is_integer() for d in inst["demand"]) else SCALE
    kw = {}
    if inst["max_route_cost"] is not None:
        kw["shift_duration"] = int(inst["max_route_cost"] * scale)
    m.add_vehicle_type(
        num_available=n,
        capacity=int(round(cap * demand_scale)) if cap is not None else 2**40,
        fixed_cost=int(round(inst["route_gap"] * scale)),
        unit_distance_cost=1,
        **kw,
    )
    locs = [m.add_location(x=0, y=0) for _ in range(n)]
    m.add_depot(locs[0])
    for i in range(1, n):
        m.add_client(locs[i], delivery=int(round(inst["demand"][i] * demand_scale)),
                     service_duration=int(round(inst["service"][i] * scale)))
    for i in range(n):
        for j in range(n):
            if i != j:
                w = int(round(c[i][j] * scale))
                m.add_edge(locs[i], locs[j], distance=w, duration=w)
    res = m.solve(stop=MaxRuntime(seconds), seed=seed, display=False)
    elapsed = time.perf_counter() - start
    # A route lists its activities; a client's `idx` counts the clients
    # from 0 (the one depot comes first among the nodes).
    routes = [[a.idx + 1 for a in r if a.is_client()] for r in res.best.routes()]
    ok = res.best.is_feasible() and feasible(inst, routes)
    return (objective(inst, routes) if ok else None), elapsed


def solve_ortools(inst, seconds):
    from ortools.constraint_solver import pywrapcp, routing_enums_pb2

    c, n = inst["cost"], len(inst["cost"])
    scale = 1 if all(float(x).is_integer() for row in c for x in row) else SCALE
    m = [[int(round(x * scale)) for x in row] for row in c]
    serv = [int(round(s * scale)) for s in inst["service"]]
    start = time.perf_counter()
    vehicles = n - 1
    manager = pywrapcp.RoutingIndexManager(n, vehicles, 0)
    routing = pywrapcp.RoutingModel(manager)

    def arc(i, j):
        a, b = manager.IndexToNode(i), manager.IndexToNode(j)
        return m[a][b]

    cb = routing.RegisterTransitCallback(arc)
    routing.SetArcCostEvaluatorOfAllVehicles(cb)
    if inst["capacity"] is not None:
        demand_scale = 1 if all(float(d).is_integer() for d in inst["demand"]) else SCALE
        dem = [int(round(d * demand_scale)) for d in inst["demand"]]
        dcb = routing.RegisterUnaryTransitCallback(lambda i: dem[manager.IndexToNode(i)])
        routing.AddDimensionWithVehicleCapacity(
            dcb, 0, [int(round(inst["capacity"] * demand_scale))] * vehicles, True, "load")
    if inst["max_route_cost"] is not None:
        def dur(i, j):
            a, b = manager.IndexToNode(i), manager.IndexToNode(j)
            return m[a][b] + serv[a]
        tcb = routing.RegisterTransitCallback(dur)
        routing.AddDimension(tcb, 0, int(inst["max_route_cost"] * scale), True, "time")
    if inst["route_gap"]:
        routing.SetFixedCostOfAllVehicles(int(round(inst["route_gap"] * scale)))
    params = pywrapcp.DefaultRoutingSearchParameters()
    params.first_solution_strategy = routing_enums_pb2.FirstSolutionStrategy.PATH_CHEAPEST_ARC
    params.local_search_metaheuristic = routing_enums_pb2.LocalSearchMetaheuristic.GUIDED_LOCAL_SEARCH
    params.time_limit.seconds = int(seconds)
    sol = routing.SolveWithParameters(params)
    elapsed = time.perf_counter() - start
    if sol is None:
        return None, elapsed
    routes = []
    for k in range(vehicles):
        idx, r = routing.Start(k), []
        while not routing.IsEnd(idx):
            node = manager.IndexToNode(idx)
            if node != 0:
                r.append(node)
            idx = sol.Value(routing.NextVar(idx))
        if r:
            routes.append(r)
    return (objective(inst, routes) if feasible(inst, routes) else None), elapsed


def run_rust(args, binary=None):
    if binary:
        cmd = [os.path.abspath(binary), *args]
    else:
        cmd = ["cargo", "run", "--quiet", "--release", "--example", "bench_cvrp", "--", *args]
    out = subprocess.run(cmd, cwd=REPO, check=True, stdout=subprocess.PIPE, text=True)
    return [json.loads(line) for line in out.stdout.splitlines() if line.startswith("{")]


def random_instance(customers, seed, path):
    """Points in 700 m x 700 m flown at 5 m/s (cost = seconds), 5 s dwell,
    takeoff 20 s and landing 30 s on the depot arcs, 0.3-1 L per point,
    a 10 L tank, 600 s endurance, 180 s turnaround."""
    rng = random.Random(seed)
    pts = [(350.0, 0.0)] + [(rng.uniform(0, 700), rng.uniform(0, 700)) for _ in range(customers)]
    n = len(pts)
    cost = [[0.0 if i == j else math.dist(pts[i], pts[j]) / 5.0 + (20.0 if i == 0 else 0.0)
             + (30.0 if j == 0 else 0.0) for j in range(n)] for i in range(n)]
    inst = {"cost": cost, "service": [0.0] + [5.0] * customers,
            "demand": [0.0] + [round(rng.uniform(0.3, 1.0), 2) for _ in range(customers)],
            "capacity": 10.0, "max_route_cost": 600.0, "route_gap": 180.0}
    with open(path, "w") as f:
        json.dump(inst, f)


def fmt(x):
    return "-" if x is None else (f"{x:.0f}" if x >= 1000 else f"{x:.1f}")


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="other solvers 1 s only")
    ap.add_argument("--seeds", type=int, default=1, help="our seeds per instance")
    ap.add_argument("--json", action="append", default=[], help="generic instance file")
    ap.add_argument("--random", type=int, help="write and run a random instance of N customers")
    ap.add_argument("--no-ortools", action="store_true")
    ap.add_argument("--bin", help="a built bench_cvrp binary to run instead of cargo run "
                    "(e.g. another checkout's, to compare two versions on one machine)")
    args = ap.parse_args()

    t0 = time.perf_counter()
    files = list(args.json)
    if args.random:
        path = os.path.join(tempfile.mkdtemp(prefix="sprayplan-vrp-"), f"random{args.random}.json")
        random_instance(args.random, 2026, path)
        files.append(path)
    rust_args = ["--seeds", str(args.seeds)]
    instances = {}
    if files:
        for p in files:
            rust_args += ["--json", p]
            instances[os.path.splitext(os.path.basename(p))[0]] = read_json(p)
    else:
        for name in CVRP:
            p = vrp_path(name)
            rust_args += ["--vrp", p]
            instances[name] = read_vrp(p)
    ours = run_rust(rust_args, args.bin)
    print(f"# ours done ({time.perf_counter() - t0:.0f} s)", file=sys.stderr)

    rows = []
    for name, inst in instances.items():
        mine = [r for r in ours if r["instance"] == name]
        for r in mine:
            assert feasible(inst, r["solution"]), f"{name}: our solution is infeasible"
            assert abs(objective(inst, r["solution"]) - r["cost"]) < 1e-6 * max(1, r["cost"])
        others = []
        solvers = [("PyVRP", solve_pyvrp)]
        if not args.no_ortools:
            solvers.append(("OR-Tools", solve_ortools))
        for label, fn in solvers:
            for secs in ([1] if args.quick else [1, 10]):
                cost, el = fn(inst, secs)
                others.append((f"{label} {secs} s", cost, el))
        rows.append((name, inst, mine, others))
        print(f"# {name} done ({time.perf_counter() - t0:.0f} s)", file=sys.stderr)

    print("| instance | n | solver | objective | time s | ours/other objective | ours/other time |")
    print("| --- | --- | --- | --- | --- | --- | --- |")
    for name, inst, mine, others in rows:
        best = min(mine, key=lambda r: r["cost"])
        r0 = mine[0]
        mean = sum(r["cost"] for r in mine) / len(mine)
        worst_s = max(r["ms"] for r in mine) / 1000
        opt = CVRP.get(name)
        gap = f", {(r0['cost'] / opt - 1) * 100:+.2f} %" if opt else ""
        label = f"{name} (optimum {opt}{gap})" if opt else name
        seeds = f", seeds 1-{len(mine)}: best {fmt(best['cost'])}, mean {mean:.1f}" if len(mine) > 1 else ""
        r0 = mine[0]
        print(f"| {label} | {len(inst['cost'])} | sprayplan seed 1{seeds} | {fmt(r0['cost'])} | "
              f"{r0['ms'] / 1000:.3f} [{r0['cpu_ms'] / 1000:.3f} CPU, worst {worst_s:.3f}] | 1 | 1 |")
        for lab, cost, el in others:
            ratio = "-" if cost is None else f"{r0['cost'] / cost:.4f}"
            print(f"| | | {lab} | {fmt(cost)} | {el:.2f} | {ratio} | {r0['ms'] / 1000 / el:.3f} |")
    print("\n## Targets (seed 1, wall-clock time)\n")
    for name, inst, mine, others in rows:
        r0 = mine[0]
        get = {lab: cost for lab, cost, _ in others}
        p1, p10 = get.get("PyVRP 1 s"), get.get("PyVRP 10 s")
        checks = []
        if CVRP.get(name) in (784, 521):
            checks.append(("optimum", abs(r0["cost"] - CVRP[name]) < 0.5))
        if p1 is not None:
            checks.append(("<= PyVRP 1 s in <= 1 s", r0["cost"] <= p1 + 1e-6 and r0["ms"] <= 1000))
        if p10 is not None:
            checks.append(("within 1 % of PyVRP 10 s in <= 2 s",
                           r0["cost"] <= p10 * 1.01 and r0["ms"] <= 2000))
        text = ", ".join(f"{k}: {'pass' if ok else 'FAIL'}" for k, ok in checks)
        gap = f"{(r0['cost'] / p10 - 1) * 100:+.2f} % vs PyVRP 10 s" if p10 else ""
        print(f"- {name}: {text} ({fmt(r0['cost'])}, {r0['ms']:.0f} ms wall, "
              f"{r0['cpu_ms']:.0f} ms CPU{', ' + gap if gap else ''})")
    print(f"\n(total benchmark time {time.perf_counter() - t0:.0f} s)")


if __name__ == "__main__":
    main()
