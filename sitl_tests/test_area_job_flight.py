"""End to end, an area job cut into sorties by the tank: sortie 1 is flown by
the flying mock and interrupted (RTL) in the middle of its first swath while
`watch --job` follows it; the job records the last metre sprayed; `resume`
plans the rest of the coverage path from there and uploads the first new
sortie, verified; that sortie is flown and watched. The mock's output log
(vehicle time, positions) judges where the pump went off and on again."""

from __future__ import annotations

import json
import math

from missionlib import read_waypoints
from test_e2e import FAST_LINK, ok, sp
from test_job_flight import fly_job_sortie, planned_job

HOME = (47.397742, 8.545594)
# 5 swaths of about 50 m at 3.33 m/s (6 L/min, 50 L/ha, 6 m; the outer two pulled in to keep their
# strips in the field): about 7.5 L; a 2.8 L tank: 3 sorties
TANK_L = 2.8
SCENARIO = {
    "name": "area-job-flight",
    "origin": {"lat": HOME[0], "lon": HOME[1], "alt": 488.0},
    "frame": "enu",
    "field": {"boundary": [[-5, -5], [55, -5], [55, 25], [-5, 25]]},
    "home": [0, 0],
    "vehicle": {"autopilot": "ardupilot", "altitude": 5.0, "speed": 5.0, "tank_l": TANK_L, "flow_lpm": 6,
                "turnaround_s": 0,
                "pump": {"method": "servo", "channel": 9, "on_pwm": 1900, "off_pwm": 1100}},
    "area": {"swath_m": 6.0, "rate_l_ha": 50.0, "headland_passes": 0, "angle_deg": 90.0, "no_spray": []},
    "planner": {"seed": 1},
}
SERVO_ON = 1900


def metres(a, b):
    dn = (a[0] - b[0]) * 111_320.0
    de = (a[1] - b[1]) * 111_320.0 * math.cos(math.radians(a[0]))
    return math.hypot(dn, de)


def fly(sprayplan_bin, mock, tmp_path, job, k, name, interrupt=None, speedup=10):
    """Uploads sortie k, flies it with `watch --job` on the mock's second link; `interrupt`:
    (item, vehicle seconds after it) for the RTL."""
    extra = []
    if interrupt is not None:
        extra = ["--interrupt-at", str(interrupt[0]), "--interrupt-after", str(interrupt[1])]
    return fly_job_sortie(sprayplan_bin, mock, tmp_path, job, k, name, extra, speedup, exit_after=120,
                          watch_timeout=90)


def sortie(j, k):
    return next(s for s in j["sorties"] if s["index"] == k)


def rows_of(tmp_path, j, k):
    return read_waypoints(str(tmp_path / sortie(j, k)["files"][0]["path"]))


def pump_ons(rows):
    """Indices of the pump ON items (DO_SET_SERVO to the on value)."""
    return [i for i, r in enumerate(rows) if r["command"] == 183 and r["param2"] == SERVO_ON]


def test_an_area_sortie_interrupted_mid_swath_is_resumed_from_its_last_metre(sprayplan_bin, mock, tmp_path):
    job = planned_job(sprayplan_bin, tmp_path, SCENARIO)
    j = json.loads(job.read_text())
    assert len(j["sorties"]) == 3, [s["litres"] for s in j["sorties"]]
    total = j["area"]["strip_m"]
    s1 = sortie(j, 1)["area"]
    assert s1["from"]["strip_m"] == 0.0

    # sortie 1: RTL 3 vehicle seconds after the first swath's end waypoint became current
    rows1 = rows_of(tmp_path, j, 1)
    on = pump_ons(rows1)[0]
    end_seq = next(i for i in range(on + 1, len(rows1)) if rows1[i]["command"] == 16)
    m1, events, log1 = fly(sprayplan_bin, mock, tmp_path, job, 1, "s1", interrupt=(end_seq, 3), speedup=5)
    sprayed = [e["strip_m"] for e in events if e["event"] == "area_sprayed"]
    assert sprayed and sprayed == sorted(sprayed), events
    j = json.loads(job.read_text())
    a = sortie(j, 1)["area"]
    assert sortie(j, 1)["state"] == "interrupted"
    # about 3 s x 3.33 m/s into the swath, the position streamed at 2 Hz (up to 1.7 m behind, and
    # a little more when this machine is busy)
    assert 4.0 <= a["sprayed_to"]["strip_m"] <= 10.6, a
    assert a["sprayed_to"]["swath"] == a["from"]["swath"]
    p = ok(sp(sprayplan_bin, "job", job))
    assert "% of the coverage path's strip sprayed" in p.stdout, p.stdout

    # resume asks the vehicle (it holds sortie 1), plans the rest from the last metre, uploads sortie 4
    p = ok(sp(sprayplan_bin, "resume", job, "--connect", m1.url, "--heartbeat-timeout", "10", "--upload",
              timeout=90))
    assert "sortie 4 uploaded and verified" in p.stdout, p.stdout + p.stderr
    j = json.loads(job.read_text())
    assert [s["state"] for s in j["sorties"][:3]] == ["interrupted", "superseded", "superseded"]
    new = [s for s in j["sorties"] if s["index"] > 3]
    assert new[0]["area"]["from"]["strip_m"] == a["sprayed_to"]["strip_m"]
    assert new[-1]["area"]["to"]["strip_m"] == total
    for x, y in zip(new, new[1:]):
        assert x["area"]["to"]["strip_m"] == y["area"]["from"]["strip_m"]
    assert all(s["litres"] <= TANK_L + 1e-6 for s in new)
    stored = m1.store()["mission"]
    rows4 = rows_of(tmp_path, j, 4)
    assert [(r["command"], r["x"], r["y"]) for r in stored[1:]] == [(r["command"], r["x"], r["y"]) for r in rows4[1:]]

    # where sortie 1's pump went off (the follower's OFF after the RTL), and where sortie 4's strip starts:
    # the same place on the swath, sortie 4 starting at or a little before it (never a gap)
    offs = [e for e in log1 if e["event"] == "output" and e["output"] == "servo9" and e["value"] != SERVO_ON]
    off_at = (offs[-1]["lat"], offs[-1]["lon"])
    k4 = pump_ons(rows4)[0]
    start = rows4[k4 - 1]
    start_at = (start["x"] / 1e7, start["y"] / 1e7)
    end = next(r for r in rows4[k4 + 1:] if r["command"] == 16)
    assert metres(start_at, off_at) <= 4.0, (start_at, off_at)
    # along the swath, sortie 4 starts before (never after) where sortie 1's pump went off
    east = lambda p: (p[1] - HOME[1]) * 111_320.0 * math.cos(math.radians(HOME[0]))  # noqa: E731
    heading = 1.0 if end["y"] / 1e7 > start_at[1] else -1.0
    assert heading * (east(off_at) - east(start_at)) >= -0.3, (start_at, off_at)

    # sortie 4 flown and watched: its pump comes on at its strip start, and it is recorded flown
    _, events, log4 = fly(sprayplan_bin, mock, tmp_path, job, 4, "s4", speedup=15)
    first_on = next(e for e in log4 if e["event"] == "output" and e["output"] == "servo9" and e["value"] == SERVO_ON)
    assert metres((first_on["lat"], first_on["lon"]), start_at) <= 2.5
    j = json.loads(job.read_text())
    assert sortie(j, 4)["state"] == "flown", sortie(j, 4)
    assert sortie(j, 4)["area"]["sprayed_to"] == sortie(j, 4)["area"]["to"]


# the same field with a rate zone over its east half at half the rate, a servo pump with a flow curve:
# the zone's level (a DO_SET_SERVO between the OFF and the ON values) is set in the middle of each swath
VR_SCENARIO = json.loads(json.dumps(SCENARIO))
VR_SCENARIO["name"] = "area-vr-flight"
VR_SCENARIO["vehicle"].pop("tank_l")
VR_SCENARIO["vehicle"]["pump"]["flow_curve"] = [[1200, 2.0], [1500, 5.0], [1900, 9.0], [2000, 11.0]]
VR_SCENARIO["area"]["rate_zones"] = [{"id": "east", "polygon": [[25, -5], [55, -5], [55, 25], [25, 25]],
                                      "rate_l_ha": 25.0}]


def test_a_zone_level_inside_a_swath_is_spraying_and_a_resume_inside_the_zone_starts_at_its_level(
        sprayplan_bin, mock, tmp_path):
    job = planned_job(sprayplan_bin, tmp_path, VR_SCENARIO)
    j = json.loads(job.read_text())
    assert len(j["sorties"]) == 1
    rows = rows_of(tmp_path, j, 1)
    servo = [(i, r["param2"]) for i, r in enumerate(rows) if r["command"] == 183 and r["param1"] == 9]
    # the first change down to the zone's level inside a sprayed stretch
    k = next(k for k in range(1, len(servo)) if 1100 < servo[k][1] < servo[k - 1][1])
    level_seq, low = servo[k]
    on_seq = servo[k - 1][0]
    assert servo[k - 2][1] == 1100, servo
    # RTL 1.5 vehicle seconds after the waypoint after it became current (the level is set as it does)
    assert rows[level_seq + 1]["command"] == 16, rows[level_seq + 1]
    m1, events, log = fly(sprayplan_bin, mock, tmp_path, job, 1, "vr1", interrupt=(level_seq + 1, 1.5),
                          speedup=5)
    outs = [e for e in log if e["event"] == "output" and e["output"] == "servo9"]
    assert [e["value"] for e in outs[:k + 2]] == [v for _, v in servo[:k + 1]] + [1100], outs[:k + 3]
    j = json.loads(job.read_text())
    a = sortie(j, 1)["area"]
    assert sortie(j, 1)["state"] == "interrupted", a
    # the metres at the zone's level count as sprayed: recorded past where the level was set
    start = rows[on_seq - 1]
    start_at = (start["x"] / 1e7, start["y"] / 1e7)
    at_level = metres(start_at, (outs[k]["lat"], outs[k]["lon"]))
    assert a["sprayed_to"]["along_m"] >= at_level + 1.0, (a, at_level)
    assert a["sprayed_to"]["strip_m"] < a["to"]["strip_m"], a
    # the rest starts inside the zone, with the pump ON at the zone's level
    ok(sp(sprayplan_bin, "resume", job, "--quiet"))
    j = json.loads(job.read_text())
    new = [s for s in j["sorties"] if s["index"] > 1]
    assert new and new[0]["area"]["from"]["strip_m"] == a["sprayed_to"]["strip_m"]
    rows2 = rows_of(tmp_path, j, new[0]["index"])
    first_on = next(r for r in rows2 if r["command"] == 183 and r["param1"] == 9 and r["param2"] != 1100)
    assert first_on["param2"] == low, first_on
