"""End to end, a job with an area and spray points (the area first, then the spots), cut
into sorties by the tank: area sortie 1 is flown by the flying mock and interrupted (RTL)
on its first swath while `watch --job` follows it; `resume` asks the vehicle, plans the
rest of the coverage path from the last metre sprayed and then every spot in sorties of
their own, supersedes the sorties not flown, uploads the first new sortie and verifies
it against the vehicle's read-back."""

from __future__ import annotations

import json

from missionlib import read_waypoints
from test_area_job_flight import SCENARIO as AREA_SCENARIO
from test_area_job_flight import TANK_L
from test_area_job_flight import pump_ons, rows_of, sortie
from test_e2e import ok, sp
from test_job_flight import fly_job_sortie

# the area job's field (about 7.5 L of strip, a 2.8 L tank: 3 area sorties) and three spots of
# 10 s at 6 L/min = 1 L each: 2 more sorties
SCENARIO = dict(AREA_SCENARIO, name="mixed-job-flight",
                spray_points=[{"id": "P1", "at": [10, 10], "hover_s": 10.0},
                              {"id": "P2", "at": [40, 5], "hover_s": 10.0},
                              {"id": "P3", "at": [30, 20], "hover_s": 10.0}])



def plan_job(sprayplan_bin, tmp_path):
    """Plans SCENARIO into a job file: (its path, its JSON)."""
    scenario = tmp_path / "field.json"
    scenario.write_text(json.dumps(SCENARIO))
    job = tmp_path / "job.json"
    ok(sp(sprayplan_bin, "plan", scenario, "-o", tmp_path / "m.waypoints", "--job", job, "--quiet"))
    return job, json.loads(job.read_text())

def test_a_mixed_job_interrupted_in_its_area_is_resumed_from_the_last_metre_with_every_spot(
        sprayplan_bin, mock, tmp_path):
    job, j = plan_job(sprayplan_bin, tmp_path)
    area_sorties = [s for s in j["sorties"] if "area" in s]
    spot_sorties = [s for s in j["sorties"] if "area" not in s]
    assert len(area_sorties) == 3 and len(spot_sorties) >= 2, [s["litres"] for s in j["sorties"]]
    assert max(s["index"] for s in area_sorties) < min(s["index"] for s in spot_sorties)
    n0 = len(j["sorties"])
    total = j["area"]["strip_m"]

    # area sortie 1: RTL 3 vehicle seconds after its first swath's end waypoint became current
    rows1 = rows_of(tmp_path, j, 1)
    on = pump_ons(rows1)[0]
    end_seq = next(i for i in range(on + 1, len(rows1)) if rows1[i]["command"] == 16)
    m1, events, _ = fly_job_sortie(sprayplan_bin, mock, tmp_path, job, 1, "s1",
                                   ["--interrupt-at", str(end_seq), "--interrupt-after", "3"], 5,
                                   exit_after=120, watch_timeout=90)
    assert [e for e in events if e["event"] == "area_sprayed"], events
    j = json.loads(job.read_text())
    assert sortie(j, 1)["state"] == "interrupted"
    last = sortie(j, 1)["area"]["sprayed_to"]
    assert 0 < last["strip_m"] < sortie(j, 1)["area"]["to"]["strip_m"], last
    p = ok(sp(sprayplan_bin, "job", job))
    assert "an area and 3 spray points: 0 of 3 points done, 3 left" in p.stdout, p.stdout

    # resume asks the vehicle (it holds sortie 1), plans the rest, uploads the first new sortie
    p = ok(sp(sprayplan_bin, "resume", job, "--connect", m1.url, "--heartbeat-timeout", "10", "--upload",
              timeout=90))
    assert f"sortie {n0 + 1} uploaded and verified" in p.stdout, p.stdout + p.stderr
    assert "3 points left, planned into" in p.stdout, p.stdout
    j = json.loads(job.read_text())
    assert j["last_uploaded"] == n0 + 1
    assert [s["state"] for s in j["sorties"][:n0]] == ["interrupted"] + ["superseded"] * (n0 - 1)
    new = [s for s in j["sorties"] if s["index"] > n0]
    assert [s["index"] for s in new] == list(range(n0 + 1, n0 + 1 + len(new)))
    new_area = [s for s in new if "area" in s]
    new_spots = [s for s in new if "area" not in s]
    # the area first: from the last metre sprayed, contiguous, to the end of the strip
    assert new_area and new == new_area + new_spots
    assert new_area[0]["area"]["from"]["strip_m"] <= last["strip_m"]
    assert new_area[0]["area"]["from"]["strip_m"] >= last["strip_m"] - 0.01
    for x, y in zip(new_area, new_area[1:]):
        assert x["area"]["to"] == y["area"]["from"]
    assert new_area[-1]["area"]["to"]["strip_m"] == total
    # then every spot, once, each in a sortie of its own after the area's, within the tank
    assert sorted(pid for s in new_spots for pid in s["points"]) == ["P1", "P2", "P3"]
    assert {p["id"]: p["sortie"] for p in j["points"]} == {
        pid: s["index"] for s in new_spots for pid in s["points"]}
    assert all(s["litres"] <= TANK_L + 1e-6 for s in new)
    # each spot sortie's mission dwells at its points: a loiter (NAV_LOITER_TIME) per point
    for s in new_spots:
        rows = read_waypoints(str(tmp_path / s["files"][0]["path"]))
        assert sum(1 for r in rows if r["command"] == 19) == len(s["points"])
    # the vehicle now holds the first new sortie, as written
    stored = m1.store()["mission"]
    rows_new = rows_of(tmp_path, j, n0 + 1)
    assert [(r["command"], r["x"], r["y"]) for r in stored[1:]] == \
        [(r["command"], r["x"], r["y"]) for r in rows_new[1:]]
    # a superseded spot sortie is never uploaded again
    bad = sp(sprayplan_bin, "upload", "--job", job, "--sortie", spot_sorties[0]["index"], "--connect",
             "udpout:127.0.0.1:9", timeout=30)
    assert bad.returncode == 2 and "superseded" in bad.stderr, bad.stderr


def test_a_mixed_jobs_spot_sortie_cut_short_is_resumed_from_the_vehicle_with_the_area_and_the_points_left(
        sprayplan_bin, mock, tmp_path):
    job, j = plan_job(sprayplan_bin, tmp_path)
    n0 = len(j["sorties"])
    total = j["area"]["strip_m"]
    # the spot sortie of two points flown first, RTL one vehicle second into its second dwell
    s = next(s for s in j["sorties"] if "area" not in s and len(s["points"]) == 2)
    k = s["index"]
    rows = rows_of(tmp_path, j, k)
    second_dwell = [i for i, r in enumerate(rows) if r["command"] == 19][1]
    m, events, _ = fly_job_sortie(sprayplan_bin, mock, tmp_path, job, k, f"s{k}",
                                  ["--interrupt-at", str(second_dwell), "--interrupt-after", "1"], 10,
                                  exit_after=120, watch_timeout=90)
    first, second = s["points"]
    assert [e["point"] for e in events if e["event"] == "point_done"] == [first], events
    j = json.loads(job.read_text())
    assert sortie(j, k)["state"] == "interrupted"

    # resume asks the vehicle: it holds sortie k, its current item is the second point's dwell
    p = ok(sp(sprayplan_bin, "resume", job, "--connect", m.url, "--heartbeat-timeout", "10", "--upload",
              timeout=90))
    assert f"point {second}: its dwell was cut short" in p.stderr, p.stderr
    assert "2 points left, planned into" in p.stdout, p.stdout
    assert f"sortie {n0 + 1} uploaded and verified" in p.stdout, p.stdout
    j = json.loads(job.read_text())
    assert sortie(j, k)["state"] == "interrupted"
    assert all(x["state"] == "superseded" for x in j["sorties"][:n0] if x["index"] != k)
    new = [x for x in j["sorties"] if x["index"] > n0]
    new_area = [x for x in new if "area" in x]
    new_spots = [x for x in new if "area" not in x]
    # nothing of the area was sprayed: all of it again, then the two points not done
    assert new == new_area + new_spots and new_area and new_spots
    assert new_area[0]["area"]["from"]["strip_m"] == 0.0
    assert new_area[-1]["area"]["to"]["strip_m"] == total
    left = sorted(pid for x in new_spots for pid in x["points"])
    assert left == sorted({"P1", "P2", "P3"} - {first}), left
    assert next(q for q in j["points"] if q["id"] == first)["state"] == "done"
