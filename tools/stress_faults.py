#!/usr/bin/env python3
"""Runs each fault of the fault matrix (sitl_tests/fault_matrix.py) many
times against the mock autopilot, on both personalities, and prints the
failures per fault.

One run is what the end-to-end test does once: `sprayplan upload` of a
five-point spray mission (upload, then the read-back that verifies it)
through the faulty link; it passes when sprayplan exits 0 and the vehicle
stores the file row for row. One mock process serves all the runs of a
job, its random draws going on from run to run (so every run meets other
faults); a job starts its mock with its own seed. Between two runs the
tool waits until the mock has no transfer open (PX4 keeps a download open
for 5 s when the ground station's final ack is lost), so that a run never
meets the one before it.

    tools/stress_faults.py [--runs 500] [--jobs 2] [--fault reorder] [--personality px4]
                           [--bin target/release/sprayplan] [--seed 1] [--keep DIR]

Prints one markdown row per (fault, personality): runs, failures, and the
first failure's error line; exits 1 if any run failed.
"""

from __future__ import annotations

import argparse
import concurrent.futures
import json
import os
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT / "sitl_tests"))
sys.path.insert(0, str(ROOT / "tools"))

from fault_matrix import FAULTS, PERSONALITIES, pump_method  # noqa: E402
from missionlib import assert_same_items, spray_mission, write_waypoints  # noqa: E402
from mockproc import MockAutopilot  # noqa: E402

RUN_TIMEOUT_S = 120.0
IDLE_WAIT_S = 8.0


def wait_idle(mock: MockAutopilot) -> None:
    deadline = time.monotonic() + IDLE_WAIT_S
    while time.monotonic() < deadline:
        try:
            if mock.store().get("transfer", "idle") == "idle":
                return
        except (OSError, json.JSONDecodeError):
            pass
        time.sleep(0.05)


def one_job(bin_path: Path, fault: str, personality: str, runs: int, seed: int, workdir: Path):
    """`runs` uploads against one mock; returns (runs done, [error lines])."""
    rows = spray_mission(pump_method(personality), 5)
    f = workdir / "m.waypoints"
    write_waypoints(str(f), rows)
    want = rows[1:] if personality == "px4" else rows
    failures = []
    done = 0
    # the mock exits by itself after this long (at most an hour), whatever happens here
    life = min(3600.0, runs * RUN_TIMEOUT_S)
    mock = MockAutopilot(workdir, "--personality", personality, "--seed", seed, *FAULTS[fault],
                         exit_after=life, name="mock").start()
    try:
        for i in range(runs):
            try:
                p = subprocess.run([str(bin_path), "upload", str(f), "--connect", mock.url, "--quiet",
                                    "--heartbeat-timeout", "10"], capture_output=True, text=True,
                                   timeout=RUN_TIMEOUT_S, stdin=subprocess.DEVNULL)
                if p.returncode != 0:
                    lines = [ln for ln in p.stderr.strip().splitlines() if ln.strip()]
                    failures.append(f"run {i}: exit {p.returncode}: {lines[-1] if lines else ''}")
                else:
                    wait_idle(mock)
                    try:
                        assert_same_items(mock.store()["mission"], want, "mission")
                    except AssertionError as e:
                        failures.append(f"run {i}: stored mission differs: {str(e).splitlines()[0]}")
            except subprocess.TimeoutExpired:
                failures.append(f"run {i}: no end after {RUN_TIMEOUT_S:.0f} s")
            done += 1
            wait_idle(mock)
    finally:
        mock.stop()
    return done, failures


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--runs", type=int, default=500, help="runs per fault and personality")
    ap.add_argument("--jobs", type=int, default=2, help="mocks (and uploads) at once")
    ap.add_argument("--fault", action="append", choices=sorted(FAULTS), help="only this fault (repeatable)")
    ap.add_argument("--personality", action="append", choices=PERSONALITIES, help="only this personality")
    ap.add_argument("--bin", type=Path, default=ROOT / "target" / "release" / "sprayplan")
    ap.add_argument("--seed", type=int, default=1, help="first mock seed (job k uses seed + k)")
    ap.add_argument("--keep", type=Path, help="keep each job's mock tlog and store here")
    a = ap.parse_args(argv)
    if not a.bin.is_file():
        print(f"error: {a.bin}: no sprayplan binary (cargo build --release)", file=sys.stderr)
        return 2
    if a.runs < 1 or a.jobs < 1:
        print("error: --runs and --jobs must be at least 1", file=sys.stderr)
        return 2
    faults = a.fault or sorted(FAULTS)
    personalities = a.personality or PERSONALITIES
    cases = [(fault, pers) for fault in faults for pers in personalities]
    # each case's runs are split over `jobs` mocks; all cases' jobs share the pool
    tasks = []
    for fault, pers in cases:
        per = [a.runs // a.jobs + (1 if k < a.runs % a.jobs else 0) for k in range(a.jobs)]
        for k, n in enumerate(per):
            if n:
                tasks.append((fault, pers, n, a.seed + k))
    tmp = Path(tempfile.mkdtemp(prefix="stress_faults."))
    results = {c: [0, []] for c in cases}
    t0 = time.monotonic()
    try:
        with concurrent.futures.ThreadPoolExecutor(max_workers=a.jobs) as pool:
            futs = {}
            for j, (fault, pers, n, seed) in enumerate(tasks):
                wd = tmp / f"{fault}-{pers}-{j}"
                wd.mkdir()
                futs[pool.submit(one_job, a.bin, fault, pers, n, seed, wd)] = (fault, pers, wd)
            for fut in concurrent.futures.as_completed(futs):
                fault, pers, wd = futs[fut]
                done, failures = fut.result()
                results[(fault, pers)][0] += done
                results[(fault, pers)][1] += failures
                for line in failures:
                    print(f"{fault} {pers}: {line}", file=sys.stderr, flush=True)
                if a.keep:
                    dest = a.keep / wd.name
                    shutil.rmtree(dest, ignore_errors=True)
                    shutil.copytree(wd, dest)
    finally:
        shutil.rmtree(tmp, ignore_errors=True)
    print("| fault | personality | runs | failures | first failure |")
    print("| --- | --- | ---: | ---: | --- |")
    bad = 0
    for fault, pers in cases:
        done, failures = results[(fault, pers)]
        bad += len(failures)
        first = failures[0].replace("|", "/") if failures else ""
        print(f"| {fault} | {pers} | {done} | {len(failures)} | {first} |")
    print(f"\n{sum(r[0] for r in results.values())} runs in {time.monotonic() - t0:.0f} s, "
          f"{bad} failed ({os.cpu_count()} cores, --jobs {a.jobs})")
    return 1 if bad else 0


if __name__ == "__main__":
    sys.exit(main())
