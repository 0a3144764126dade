"""End to end, a whole job: plan it as sorties, fly sortie 1 and have it
interrupted during a dwell while `watch --job` follows it, `resume` plans the
points not done, then every new sortie is uploaded from the job, flown and
watched. The mocks' output logs (vehicle time) judge what was sprayed: each
point exactly one full dwell, the interrupted point one partial dwell
besides, nothing else."""

from __future__ import annotations

import json
import subprocess

import pytest

from missionlib import read_waypoints
from test_e2e import FAST_LINK, ok, sp
from test_watch import HOVER_S, dwells, near, pilot_starts_the_mission, read_log

# six points near home, 2 s dwells at 6 L/min = 0.2 L each, a 0.4 L tank: 3 sorties of 2
SCENARIO = {
    "name": "job-flight",
    "origin": {"lat": 47.397742, "lon": 8.545594, "alt": 488.0},
    "frame": "enu",
    "field": {"boundary": [[-60, -60], [60, -60], [60, 60], [-60, 60]]},
    "home": [0, 0],
    "spray_points": [{"id": f"P{i + 1}", "at": at, "hover_s": 2.0}
                     for i, at in enumerate([[20, 10], [25, 20], [-20, 15], [-25, 25], [10, -20], [20, -25]])],
    "vehicle": {"autopilot": "ardupilot", "altitude": 5.0, "speed": 5.0, "tank_l": 0.4, "flow_lpm": 6,
                "turnaround_s": 0,
                "pump": {"method": "servo", "channel": 9, "on_pwm": 1900, "off_pwm": 1100}},
    "planner": {"seed": 1, "iterations": 20},
}


def planned_job(sprayplan_bin, tmp_path, scenario):
    """`sprayplan plan` of the scenario dict into `tmp_path/job.json` (mission `m.waypoints`); the job
    file's path."""
    path = tmp_path / "field.json"
    path.write_text(json.dumps(scenario))
    job = tmp_path / "job.json"
    ok(sp(sprayplan_bin, "plan", path, "-o", tmp_path / "m.waypoints", "--job", job, "--quiet"))
    return job


def fly_job_sortie(sprayplan_bin, mock, tmp_path, job, k, name, extra=(), speedup=10, exit_after=150,
                   watch_timeout=120):
    """Uploads sortie k from the job to a flying ArduPilot mock (with `extra` arguments), has the
    pilot start it and `watch --job` follow it on the second link; returns (mock, watch events,
    output log)."""
    log = tmp_path / f"{name}.jsonl"
    m = mock("--personality", "ardupilot", "--fly", "--speedup", str(speedup), "--link2-udp", "127.0.0.1:0",
             "--output-log", str(log), "--exit-after", str(exit_after), "--home", "47.397742", "8.545594", "488",
             *extra, name=name)
    ok(sp(sprayplan_bin, "upload", "--job", job, "--sortie", k, "--connect", m.url, "--quiet", *FAST_LINK))
    watch = subprocess.Popen([str(sprayplan_bin), "watch", "--job", str(job), "--connect", m.url, "--json"],
                             stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        pilot_starts_the_mission(m.ready["links"][1]["url"], "ardupilot")
        out, err = watch.communicate(timeout=watch_timeout)
    finally:
        if watch.poll() is None:
            watch.kill()
            watch.communicate()
    assert watch.returncode == 0, err
    events = [json.loads(line) for line in out.splitlines() if line.startswith("{")]
    return m, events, read_log(log)


def fly(sprayplan_bin, mock, tmp_path, job, k, name, faults=(), interrupt_seq=None, speedup=10):
    """Flies sortie k (see `fly_job_sortie`), interrupted one second after item `interrupt_seq`
    when given; returns (mock, watch events, output log, the sortie's rows)."""
    extra = list(faults)
    if interrupt_seq is not None:
        extra += ["--interrupt-at", str(interrupt_seq), "--interrupt-after", "1"]
    m, events, log = fly_job_sortie(sprayplan_bin, mock, tmp_path, job, k, name, extra, speedup)
    j = json.loads(job.read_text())
    files = next(s["files"] for s in j["sorties"] if s["index"] == k)
    rows = read_waypoints(str(tmp_path / files[0]["path"]))
    return m, events, log, rows


@pytest.mark.parametrize("faults", [(), ("--loss-up", "0.2", "--loss-down", "0.2", "--seed", "5")],
                         ids=["clean", "lossy"])
def test_an_interrupted_job_is_resumed_and_every_point_gets_exactly_one_full_dwell(
        sprayplan_bin, mock, tmp_path, faults):
    job = planned_job(sprayplan_bin, tmp_path, SCENARIO)
    j = json.loads(job.read_text())
    assert len(j["sorties"]) == 3
    where = {p["id"]: p["at"] for p in SCENARIO["spray_points"]}

    # sortie 1: RTL one second into its second point's dwell (the loiter of point 2 is seq 9)
    m1, events, log1, rows1 = fly(sprayplan_bin, mock, tmp_path, job, 1, "s1", faults, interrupt_seq=9)
    first, second = j["sorties"][0]["points"]
    assert [e["point"] for e in events if e["event"] == "point_done"] == [first]
    assert [e["point"] for e in events if e["event"] == "point_cut_short"] == [second]
    j = json.loads(job.read_text())
    assert j["sorties"][0]["state"] == "interrupted"
    assert [p["id"] for p in j["points"] if p["state"] == "done"] == [first]

    # resume asks the vehicle too: it holds sortie 1 and its current item is point 2's dwell;
    # --upload sends the first new sortie and verifies it
    before = job.read_text()
    p = ok(sp(sprayplan_bin, "resume", job, "--connect", m1.url, "--heartbeat-timeout", "10", "--upload",
              timeout=120))
    assert f"point {second}: its dwell was cut short" in p.stderr
    assert "sortie 4 uploaded and verified" in p.stdout
    j = json.loads(job.read_text())
    assert j["last_uploaded"] == 4
    s4 = next(s for s in j["sorties"] if s["index"] == 4)
    stored = m1.store()["mission"]
    assert [(r["command"], r["x"], r["y"]) for r in stored[1:]] == \
        [(r["command"], r["x"], r["y"]) for r in read_waypoints(str(tmp_path / s4["files"][0]["path"]))[1:]]
    # resuming again against a vehicle that now holds another mission than sortie 1: exit 1, nothing changed
    after = job.read_text()
    p = sp(sprayplan_bin, "resume", job, "--connect", m1.url, "--sortie", "1", "--heartbeat-timeout", "10",
           timeout=120)
    assert p.returncode == 1 and "holds another mission than sortie 1" in p.stderr, p.stderr
    assert job.read_text() == after != before
    new = [s for s in j["sorties"] if s["index"] > 3]
    assert [s["index"] for s in new] == list(range(4, 4 + len(new)))
    assert sorted(pid for s in new for pid in s["points"]) == sorted(set(where) - {first})
    assert [s["state"] for s in j["sorties"][:3]] == ["interrupted", "superseded", "superseded"]
    assert all(f["path"].startswith("m-s") for s in new for f in s["files"])
    # a superseded sortie is never uploaded again
    bad = sp(sprayplan_bin, "upload", "--job", job, "--sortie", "2", "--connect", "udpout:127.0.0.1:9", timeout=30)
    assert bad.returncode == 2 and "superseded" in bad.stderr

    logs = [log1]
    for s in new:
        _, events, log, _ = fly(sprayplan_bin, mock, tmp_path, job, s["index"], f"s{s['index']}", faults,
                                speedup=15)
        assert sorted(e["point"] for e in events if e["event"] == "point_done") == sorted(s["points"])
        logs.append(log)
    j = json.loads(job.read_text())
    assert all(p["state"] == "done" for p in j["points"]), j["points"]
    assert [s["state"] for s in j["sorties"][3:]] == ["flown"] * len(new)

    # the vehicles' own record: one full standing dwell per point, the interrupted one a partial besides
    home = (47.397742, 8.545594)

    def latlon(xy):
        import math
        return (home[0] + xy[1] / 111_320.0, home[1] + xy[0] / (111_320.0 * math.cos(math.radians(home[0]))))

    all_dwells = [d for log in logs for d in dwells(log, "servo9", 1900)]
    for pid, xy in where.items():
        at = [d for d in all_dwells if near(d[3:], latlon(xy), metres=1.0)]
        full = [d for d in at if d[1] is not None and d[2] >= HOVER_S - 0.05]
        partial = [d for d in at if d not in full]
        assert len(full) == 1, (pid, at)
        assert len(partial) == (1 if pid == second else 0), (pid, at)
    assert len(all_dwells) == len(where) + 1, all_dwells


def test_job_prints_the_operation_at_a_glance(sprayplan_bin, tmp_path):
    job = planned_job(sprayplan_bin, tmp_path, SCENARIO)
    p = ok(sp(sprayplan_bin, "job", job))
    assert "0 of 6 points done, 6 left" in p.stdout
    assert p.stdout.count("planned") >= 3 and "job time left" in p.stdout
    j = json.loads(job.read_text())
    j["points"][0]["state"] = "done"
    job.write_text(json.dumps(j))
    p = ok(sp(sprayplan_bin, "job", job))
    assert "1 of 6 points done, 5 left" in p.stdout and "sprayed 0.20 L" in p.stdout
    # resume without a vehicle: the job's record alone
    p = ok(sp(sprayplan_bin, "resume", job))
    j = json.loads(job.read_text())
    assert sorted(pid for s in j["sorties"] if s["index"] > 3 for pid in s["points"]) == \
        sorted(p["id"] for p in SCENARIO["spray_points"][1:])
    broken = tmp_path / "broken.json"
    broken.write_text(job.read_text().replace('"format": "sprayplan-job"', '"format": "other"'))
    p = sp(sprayplan_bin, "job", broken)
    assert p.returncode == 2 and "sprayplan-job" in p.stderr
