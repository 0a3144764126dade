"""PX4 flies what sprayplan plans for it: every waypoint is one PX4's
navigator counts reached (only within its acceptance radius), and at a
spray point the pump waits for the hover. The mock's PX4 personality flies
as PX4's navigator and trajectory do (mock_flight.py, src/mission/reach.rs);
its output log (vehicle time, positions, ground speed) is the judge."""

from __future__ import annotations

import json
import math
import time

from missionlib import read_waypoints, write_waypoints
from test_e2e import FAST_LINK, ok, sp
from test_watch import PX4_PARAMS, pilot_starts_the_mission, read_log

HERE = __import__("pathlib").Path(__file__).resolve().parent
ORIGIN = (47.397742, 8.545594)
# the L-field of the PX4 SIH flight record (flights/README.md)
L_FIELD = {
    "name": "px4-area-lfield",
    "origin": {"lat": ORIGIN[0], "lon": ORIGIN[1], "alt": 488.0},
    "frame": "enu",
    "field": {"boundary": [[0, 0], [75, 0], [75, 30], [40, 30], [40, 60], [0, 60]]},
    "home": [2, 2],
    "spray_points": [],
    "obstacles": [{"id": "tank", "circle": {"center": [15, 42], "radius": 3.0}, "height": 6.0}],
    "area": {"swath_m": 5.0, "rate_l_ha": 40.0, "headland_passes": 1, "angle_deg": "auto",
             "no_spray": [{"id": "pond", "polygon": [[50, 8], [62, 8], [62, 20], [50, 20]]}]},
    "vehicle": {"autopilot": "px4", "altitude": 4.0, "speed": 6.0, "finish": "rtl", "flow_lpm": 4.0,
                "pump": {"method": "actuator", "index": 1, "on_value": 1, "off_value": -1}},
    "planner": {"seed": 3, "safety_margin": 2.0},
}
SPOTS = {
    "name": "px4-spots",
    "origin": {"lat": ORIGIN[0], "lon": ORIGIN[1], "alt": 488.0},
    "frame": "enu",
    "field": {"boundary": [[-60, -60], [60, -60], [60, 60], [-60, 60]]},
    "home": [0, 0],
    "spray_points": [{"id": f"P{i + 1}", "at": at, "hover_s": 2.0}
                     for i, at in enumerate([[30, 10], [-25, 35], [10, -40]])],
    "vehicle": {"autopilot": "px4", "altitude": 5.0, "speed": 6.0, "flow_lpm": 6,
                "pump": {"method": "actuator", "index": 1, "on_value": 1, "off_value": -1}},
    "planner": {"seed": 1, "iterations": 20},
}


def enu(lat, lon):
    n = math.radians(lat - ORIGIN[0]) * 6378137.0
    e = math.radians(lon - ORIGIN[1]) * 6378137.0 * math.cos(math.radians(ORIGIN[0]))
    return e, n


def inside(p, ring):
    x, y = p
    c = False
    for (x1, y1), (x2, y2) in zip(ring, ring[1:] + ring[:1]):
        if (y1 > y) != (y2 > y) and x < x1 + (y - y1) * (x2 - x1) / (y2 - y1):
            c = not c
    return c


def fly_file(sprayplan_bin, mock, tmp_path, wps, name, speedup, limit_s):
    """Uploads `wps` to a flying PX4 mock, starts it and waits until it lands (or `limit_s` wall
    seconds); returns the output log."""
    log = tmp_path / f"{name}.jsonl"
    m = mock("--personality", "px4", "--fly", "--speedup", str(speedup), "--link2-udp", "127.0.0.1:0",
             "--output-log", str(log), "--exit-after", str(limit_s + 30), "--home", str(ORIGIN[0]), str(ORIGIN[1]),
             "488", *PX4_PARAMS, name=name)
    ok(sp(sprayplan_bin, "upload", wps, "--connect", m.url, "--force", "--quiet", *FAST_LINK))
    pilot_starts_the_mission(m.ready["links"][1]["url"], "px4")
    deadline = time.monotonic() + limit_s
    while time.monotonic() < deadline:
        if log.exists() and '"landed"' in log.read_text():
            break
        time.sleep(0.5)
    return read_log(log)


def pump_intervals(log):
    """[(on event, [track lines while on], off event or None)] of actuator 1."""
    out, cur = [], None
    for e in log:
        if e["event"] == "output" and e["output"] == "actuator1":
            if e["value"] > 0 and cur is None:
                cur = (e, [])
            elif e["value"] <= 0 and cur is not None:
                out.append((cur[0], cur[1], e))
                cur = None
        elif e["event"] == "track" and cur is not None:
            cur[1].append(e)
    if cur is not None:
        out.append((cur[0], cur[1], None))
    return out


def test_the_mission_that_stalled_real_px4_stalls_the_mock_at_the_same_lead_out(sprayplan_bin, mock, tmp_path):
    log = fly_file(sprayplan_bin, mock, tmp_path, HERE / "flights" / "px4-sih-area-lfield-stall.waypoints",
                   "stall", speedup=25, limit_s=60)
    stalls = [e for e in log if e["event"] == "stall"]
    assert stalls, "the mock's PX4 completed the mission real PX4 stalled on"
    # real PX4 stalled at seq 110, this swath's lead-out 0.3 m past its end; the mock stalls at a
    # lead-out of that mission too (the first one it flies by outside its 0.3 m)
    rows = read_waypoints(str(HERE / "flights" / "px4-sih-area-lfield-stall.waypoints"))
    s = stalls[0]["seq"]
    assert rows[s + 1]["command"] == 16 and abs(rows[s + 1]["param2"] - 0.3) < 1e-6, stalls[0]
    assert rows[s + 2]["command"] == 187 and rows[s + 2]["param1"] == -1, "not a lead-out (pump OFF after it)"
    assert 0.3 < stalls[0]["miss_m"] < 1.0, stalls[0]
    assert not any(e["event"] == "landed" for e in log)


def test_a_px4_area_job_completes_lands_and_never_sprays_off_the_field(sprayplan_bin, mock, tmp_path):
    scenario = tmp_path / "lfield.json"
    scenario.write_text(json.dumps(L_FIELD))
    wps = tmp_path / "lfield.waypoints"
    ok(sp(sprayplan_bin, "plan", scenario, "-o", wps, "--quiet"))
    rows = read_waypoints(str(wps))
    log = fly_file(sprayplan_bin, mock, tmp_path, wps, "area", speedup=25, limit_s=90)
    assert not [e for e in log if e["event"] == "stall"]
    assert any(e["event"] == "landed" for e in log), "the mission did not land"
    currents = [e["seq"] for e in log if e["event"] == "current"]
    last_nav = max(i for i, r in enumerate(rows) if r["command"] in (16, 19, 20, 21)) - 1  # PX4: no home row
    assert currents and currents[-1] == last_nav, (currents[-5:], last_nav)
    ring = [tuple(p) for p in L_FIELD["field"]["boundary"]]
    intervals = pump_intervals(log)
    ons = sum(1 for r in rows if r["command"] == 187 and r["param1"] == 1)
    assert len(intervals) == ons and all(off is not None for _, _, off in intervals)
    for on, track, off in intervals:
        for e in [on, *track, off]:
            assert inside(enu(e["lat"], e["lon"]), ring), ("the pump is on off the field", e)


def fast_pump_s(on, track):
    """Seconds the pump is on at more than 0.5 m/s (track lines every 0.2 s; the ON itself counts)."""
    return 0.2 * (sum(1 for e in track if e["speed"] > 0.5) + (1 if on["speed"] > 0.5 else 0))


def test_px4_spray_points_switch_the_pump_on_only_once_the_vehicle_is_still(sprayplan_bin, mock, tmp_path):
    scenario = tmp_path / "spots.json"
    scenario.write_text(json.dumps(SPOTS))
    wps = tmp_path / "spots.waypoints"
    ok(sp(sprayplan_bin, "plan", scenario, "-o", wps, "--quiet"))
    log = fly_file(sprayplan_bin, mock, tmp_path, wps, "spots", speedup=10, limit_s=60)
    intervals = pump_intervals(log)
    assert len(intervals) == len(SPOTS["spray_points"])
    for on, track, off in intervals:
        assert on["speed"] <= 0.5, on
        # at most 0.3 s at more than 0.5 m/s
        assert fast_pump_s(on, track) <= 0.3, track
    assert any(e["event"] == "landed" for e in log)


def test_without_the_settle_px4_switches_the_pump_on_while_braking(sprayplan_bin, mock, tmp_path):
    """The same mission with the spray points' hold (the settle) set to 0: PX4 takes the 0.3 m
    radius still braking at about 1 m/s and the pump comes on then (the SIH flight of such a
    mission: on for 1.1 s at up to 1.07 m/s). The check above fails on it."""
    scenario = tmp_path / "spots.json"
    scenario.write_text(json.dumps(SPOTS))
    wps = tmp_path / "spots.waypoints"
    ok(sp(sprayplan_bin, "plan", scenario, "-o", wps, "--quiet"))
    rows = read_waypoints(str(wps))
    settled = [i for i, r in enumerate(rows[:-1]) if r["command"] == 16 and r["param1"] > 0
               and rows[i + 1]["command"] == 187 and rows[i + 1]["param1"] == 1]
    assert len(settled) == len(SPOTS["spray_points"]), "no settle on the spray points"
    for i in settled:
        rows[i]["param1"] = 0.0
    bare = tmp_path / "bare.waypoints"
    write_waypoints(str(bare), rows)
    log = fly_file(sprayplan_bin, mock, tmp_path, bare, "bare", speedup=10, limit_s=60)
    intervals = pump_intervals(log)
    assert len(intervals) == len(SPOTS["spray_points"])
    for on, track, off in intervals:
        assert on["speed"] > 0.5, (on, track[:5])

