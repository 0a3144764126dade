"""`sprayplan watch` against the flying mock autopilot (mock_flight.py).

The test plays the pilot: it uploads the sortie, arms and starts the mission
on one link of the mock; `watch` listens on another link, as it would beside
the pilot's ground station. The mock's output log (vehicle time) is the
judge of what was sprayed: a dwell is the pump on at a spray point, standing.
"""

from __future__ import annotations

import json
import math
import subprocess
import time

import pytest

from missionlib import spray_mission, write_waypoints
from mavproxy_like_upload import Gcs
from pymavlink.dialects.v20 import common as mavlink

HOVER_S = 2.0  # spray_mission's loiter
STOPS = 3
PUMP_ON = {"servo": ("servo9", 1900), "relay": ("relay0", 1), "actuator": ("actuator1", 1.0)}
PX4_PARAMS = ("--param", "PWM_MAIN_FUNC5=301")
# the loiter of spray point k (1-based): ArduPilot numbers from home (seq 0)
def loiter_seq(personality, k):
    return 4 * k + 1 - (1 if personality == "px4" else 0)


def read_log(path):
    return [json.loads(line) for line in path.read_text().splitlines() if line.strip()]


def dwells(log, output, on_value):
    """Pump-on intervals: (t_on, t_off, standing seconds at the switch-on place, lat, lon)."""
    out, on, moving = [], None, False
    standing_until = None
    for e in log:
        if e["event"] in ("move", "stop"):
            moving = e["event"] == "move"
            if on is not None and moving and standing_until is None:
                standing_until = e["t"]
        if e["event"] == "output" and e["output"] == output:
            is_on = e["value"] == on_value
            if is_on and on is None:
                on, standing_until = e, (e["t"] if e["moving"] else None)
            elif not is_on and on is not None:
                stood = (standing_until if standing_until is not None else e["t"]) - on["t"]
                out.append((on["t"], e["t"], stood, on["lat"], on["lon"]))
                on, standing_until = None, None
    if on is not None:
        out.append((on["t"], None, None, on["lat"], on["lon"]))
    return out


def spray_points(rows):
    return [(r["x"] / 1e7, r["y"] / 1e7) for r in rows if r["command"] == 19]


def near(a, b, metres=0.5):
    dn = (a[0] - b[0]) * 111_320.0
    de = (a[1] - b[1]) * 111_320.0 * math.cos(math.radians(a[0]))
    return math.hypot(dn, de) <= metres


def pilot_starts_the_mission(url, personality, timeout=20.0):
    """Arms and switches to AUTO / AUTO.MISSION, asking again until the heartbeat shows it."""
    g = Gcs(url)
    deadline = time.monotonic() + timeout
    try:
        while time.monotonic() < deadline:
            hb = g.recv(["HEARTBEAT"], 1.0)
            if hb is None:
                continue
            armed = bool(hb.base_mode & mavlink.MAV_MODE_FLAG_SAFETY_ARMED)
            auto = hb.custom_mode == ((4 << 16) | (4 << 24) if personality == "px4" else 3)
            if armed and auto:
                return
            if not armed:
                g.send(mavlink.MAVLink_command_long_message(1, 1, 400, 0, 1, 0, 0, 0, 0, 0, 0))
            if not auto:
                if personality == "px4":
                    g.send(mavlink.MAVLink_command_long_message(1, 1, 176, 0, 1, 4, 4, 0, 0, 0, 0))
                else:
                    g.send(mavlink.MAVLink_set_mode_message(1, 1, 3))
        raise AssertionError("the pilot could not arm and start the mission")
    finally:
        g.close()


# Vehicle time runs `speedup` times faster than the wall clock: at 3, a
# 330 ms stall of a loaded machine already costs 1 s of vehicle time.
def fly_and_watch(sprayplan_bin, mock, tmp_path, personality, method, *faults, interrupt=2,
                  speedup=3, watch_args=(), mission_file=False, interrupt_after=1):
    rows = spray_mission(method, STOPS)
    wps = tmp_path / "sortie.waypoints"
    write_waypoints(str(wps), rows)
    log = tmp_path / "outputs.jsonl"
    extra = list(PX4_PARAMS) if personality == "px4" else []
    if interrupt is not None:
        extra += ["--interrupt-at", str(loiter_seq(personality, interrupt)), "--interrupt-after", str(interrupt_after)]
    m = mock("--personality", personality, "--fly", "--speedup", str(speedup), "--link2-udp", "127.0.0.1:0",
             "--output-log", str(log), "--exit-after", "120", *extra, *faults)
    up = subprocess.run([str(sprayplan_bin), "upload", str(wps), "--connect", m.url, "--force"],
                        capture_output=True, text=True, timeout=90)
    assert up.returncode == 0, up.stderr
    if mission_file:
        watch_args = ("--mission", str(wps), *watch_args)
    watch = subprocess.Popen([str(sprayplan_bin), "watch", "--connect", m.url, "--json",
                              "--tlog", str(tmp_path / "watch.tlog"), *watch_args],
                             stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        pilot_starts_the_mission(m.ready["links"][1]["url"], personality)
        out, err = watch.communicate(timeout=90)
    finally:
        if watch.poll() is None:
            watch.kill()
            watch.communicate()
    events = [json.loads(line) for line in out.splitlines() if line.startswith("{")]
    return watch.returncode, events, err, read_log(log), rows


CASES = [("ardupilot", "servo"), ("ardupilot", "relay"), ("px4", "actuator")]


@pytest.mark.parametrize("personality,method", CASES)
def test_an_interrupted_sortie_gets_its_pump_cut_within_a_second(sprayplan_bin, mock, tmp_path,
                                                                 personality, method):
    rc, events, err, log, rows = fly_and_watch(sprayplan_bin, mock, tmp_path, personality, method)
    assert rc == 0, err
    kinds = [e["event"] for e in events]
    assert [e["point"] for e in events if e["event"] == "point_done"] == ["#1"]
    assert [e["point"] for e in events if e["event"] == "point_cut_short"] == ["#2"]
    off = [e for e in events if e["event"] == "pump_off_sent"]
    assert off and off[0]["reason"] == "left_auto" and off[0]["mode"] in ("RTL", "AUTO.RTL")
    assert "pump_off_confirmed" in kinds and kinds[-2:] == ["finished", "end"]
    assert events[-1]["points_done"] == 1 and events[-1]["points_cut_short"] == 1
    # the vehicle's own record: the pump went off within 1 s of vehicle time after the mode change
    output, on_value = PUMP_ON[method]
    t_mode = next(e["t"] for e in log if e["event"] == "mode" and e.get("why") == "interrupt")
    got = dwells(log, output, on_value)
    assert len(got) == 2, got
    t_off = got[1][1]
    assert t_off is not None and 0 <= t_off - t_mode <= 1.0, (t_mode, t_off)
    print(f"{personality} {method}: pump off {t_off - t_mode:.3f} s of vehicle time after the mode change")
    # point 1: one full dwell, standing at it; point 2: one partial dwell; point 3: none
    points = spray_points(rows)
    assert near(got[0][3:], points[0]) and got[0][2] >= HOVER_S - 0.05
    assert near(got[1][3:], points[1]) and 0.5 <= got[1][2] < HOVER_S
    assert not any(near(d[3:], points[2]) for d in got)


@pytest.mark.parametrize("personality,method", [("ardupilot", "servo"), ("px4", "actuator")])
def test_a_pilot_taking_over_the_instant_the_pump_comes_on_gets_it_cut(sprayplan_bin, mock, tmp_path,
                                                                       personality, method):
    """The mode change comes with the pump ON item, before any output
    reading shows the pump on: the pump still goes off within 1 s."""
    rc, events, err, log, rows = fly_and_watch(sprayplan_bin, mock, tmp_path, personality, method,
                                               interrupt_after=0)
    assert rc == 0, err
    assert [e["point"] for e in events if e["event"] == "point_done"] == ["#1"]
    off = [e for e in events if e["event"] == "pump_off_sent"]
    assert off and off[0]["reason"] == "left_auto", events
    output, on_value = PUMP_ON[method]
    t_mode = next(e["t"] for e in log if e["event"] == "mode" and e.get("why") == "interrupt")
    got = dwells(log, output, on_value)
    assert len(got) == 2, got
    assert got[1][1] is not None and 0 <= got[1][1] - t_mode <= 1.0, (t_mode, got)


def test_the_same_over_a_lossy_link(sprayplan_bin, mock, tmp_path):
    rc, events, err, log, rows = fly_and_watch(
        sprayplan_bin, mock, tmp_path, "ardupilot", "servo",
        "--loss-up", "0.2", "--loss-down", "0.2", "--seed", "7", speedup=2)
    assert rc == 0, err
    assert [e["point"] for e in events if e["event"] == "point_done"] == ["#1"]
    assert [e["point"] for e in events if e["event"] == "point_cut_short"] == ["#2"]
    t_mode = next(e["t"] for e in log if e["event"] == "mode" and e.get("why") == "interrupt")
    got = dwells(log, "servo9", 1900)
    assert len(got) == 2 and got[1][1] is not None and got[1][1] - t_mode <= 1.0, (t_mode, got)
    assert got[0][2] >= HOVER_S - 0.05 and got[1][2] < HOVER_S


@pytest.mark.parametrize("personality,method", [("ardupilot", "servo"), ("px4", "actuator")])
def test_a_sortie_flown_to_the_end_from_a_mission_file_marks_every_point(sprayplan_bin, mock, tmp_path,
                                                                         personality, method):
    rc, events, err, log, rows = fly_and_watch(sprayplan_bin, mock, tmp_path, personality, method,
                                               interrupt=None, speedup=8, mission_file=True)
    assert rc == 0, err
    assert [e["point"] for e in events if e["event"] == "point_done"] == ["#1", "#2", "#3"]
    assert not any(e["event"].startswith("pump_off") for e in events), "no pump command sent"
    assert events[-1]["finished"] and events[-1]["points_done"] == STOPS
    output, on_value = PUMP_ON[method]
    got = dwells(log, output, on_value)
    points = spray_points(rows)
    assert len(got) == STOPS
    for d, p in zip(got, points):
        assert near(d[3:], p) and d[2] >= HOVER_S - 0.05


def test_ctrl_c_ends_watch_cleanly(sprayplan_bin, mock, tmp_path):
    import signal
    m = mock("--fly")
    wps = tmp_path / "sortie.waypoints"
    write_waypoints(str(wps), spray_mission("servo", 1))
    p = subprocess.Popen([str(sprayplan_bin), "watch", "--connect", m.url, "--mission", str(wps)],
                         stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    time.sleep(1.5)
    assert p.poll() is None, "still watching a vehicle on the ground"
    p.send_signal(signal.SIGINT)
    out, err = p.communicate(timeout=10)
    assert p.returncode == 0, err
    assert "0 of 1 points done" in err


def test_the_mock_serves_a_second_tcp_link(mock):
    m = mock("--fly", "--link2-tcp", "127.0.0.1:0")
    second = m.ready["links"][1]["url"]
    assert second.startswith("tcpout:")
    a, b = Gcs(m.url), Gcs(second)
    try:
        assert a.recv(["HEARTBEAT"], 5) is not None and b.recv(["HEARTBEAT"], 5) is not None
        # a command on the second link is answered there only
        b.send(mavlink.MAVLink_command_long_message(1, 1, 400, 0, 1, 0, 0, 0, 0, 0, 0))
        ack = b.recv(["COMMAND_ACK"], 3)
        assert ack is not None and ack.command == 400
        assert a.recv(["COMMAND_ACK"], 1.0) is None
        hb = b.recv(["HEARTBEAT"], 3)
        assert hb.base_mode & mavlink.MAV_MODE_FLAG_SAFETY_ARMED
    finally:
        a.close()
        b.close()


def test_no_heartbeat_is_a_bounded_wait_and_exit_1(sprayplan_bin, tmp_path):
    import socket
    s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    s.bind(("127.0.0.1", 0))
    port = s.getsockname()[1]
    t0 = time.monotonic()
    p = subprocess.run([str(sprayplan_bin), "watch", "--connect", f"udpout:127.0.0.1:{port}",
                        "--heartbeat-timeout", "1"], capture_output=True, text=True, timeout=30)
    s.close()
    assert p.returncode == 1
    assert "no heartbeat" in p.stderr and time.monotonic() - t0 < 10


def test_mock_pump_commands_act_on_the_outputs_and_are_acknowledged(mock, tmp_path):
    log = tmp_path / "outputs.jsonl"
    m = mock("--fly", "--output-log", str(log))
    g = Gcs(m.url)
    try:
        assert g.recv(["HEARTBEAT"], 5) is not None
        g.send(mavlink.MAVLink_command_long_message(1, 1, 183, 0, 9, 1300, 0, 0, 0, 0, 0))
        ack = g.recv(["COMMAND_ACK"], 3)
        assert ack.command == 183 and ack.result == mavlink.MAV_RESULT_ACCEPTED
        g.send(mavlink.MAVLink_command_long_message(1, 1, 511, 0, 36, 100_000, 0, 0, 0, 0, 0))
        assert g.recv(["COMMAND_ACK"], 3).result == mavlink.MAV_RESULT_ACCEPTED
        raw = g.recv(["SERVO_OUTPUT_RAW"], 3)
        assert raw is not None and raw.servo9_raw == 1300
    finally:
        g.close()
    m.stop()
    assert any(e["event"] == "output" and e["output"] == "servo9" and e["value"] == 1300
               for e in read_log(log))


def test_a_pump_off_never_confirmed_is_reported_loudly_and_exits_1(sprayplan_bin, mock, tmp_path):
    rows = spray_mission("servo", STOPS)
    wps = tmp_path / "sortie.waypoints"
    write_waypoints(str(wps), rows)
    m = mock("--fly", "--speedup", "5", "--link2-udp", "127.0.0.1:0", "--refuse-pump-commands",
             "--interrupt-at", str(loiter_seq("ardupilot", 1)), "--interrupt-after", "1")
    assert subprocess.run([str(sprayplan_bin), "upload", str(wps), "--connect", m.url],
                          capture_output=True, timeout=90).returncode == 0
    watch = subprocess.Popen([str(sprayplan_bin), "watch", "--connect", m.url, "--json", "--link-dead-s", "2"],
                             stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        pilot_starts_the_mission(m.ready["links"][1]["url"], "ardupilot")
        seen = []
        deadline = time.monotonic() + 40
        while time.monotonic() < deadline:
            line = watch.stdout.readline()
            if not line:
                break
            seen.append(json.loads(line)["event"])
            if seen[-1] == "pump_off_unconfirmed":
                break
        assert "pump_off_refused" in seen and seen[-1] == "pump_off_unconfirmed", seen
        m.stop()  # the link dies with the pump still on
        out, err = watch.communicate(timeout=20)
    finally:
        if watch.poll() is None:
            watch.kill()
            watch.communicate()
    assert watch.returncode == 1
    assert "PUMP OFF NEVER CONFIRMED" in err and err.count("\n") == 1, err


def test_bad_input_is_exit_2_with_one_line(sprayplan_bin, mock, tmp_path):
    missing = subprocess.run([str(sprayplan_bin), "watch", "--connect", "udpout:127.0.0.1:9",
                              "--mission", str(tmp_path / "nope.waypoints")],
                             capture_output=True, text=True, timeout=30)
    assert missing.returncode == 2 and "nope.waypoints" in missing.stderr
    assert missing.stderr.count("\n") == 1
    # a mission without a spray point: nothing to follow, said after connecting
    rows = [r for r in spray_mission("servo", 2) if r["command"] != 183]
    wps = tmp_path / "plain.waypoints"
    write_waypoints(str(wps), rows)
    m = mock("--fly")
    p = subprocess.run([str(sprayplan_bin), "watch", "--connect", m.url, "--mission", str(wps)],
                       capture_output=True, text=True, timeout=30)
    assert p.returncode == 2
    assert "plain.waypoints: the mission has no spray point" in p.stderr


def test_a_link_lost_during_a_dwell_sends_off_on_its_return(sprayplan_bin, mock, tmp_path):
    # the link dies as point 1's dwell begins and returns 3 s (6 s of vehicle
    # time) later, the dwell long completed: OFF at once on the return, point 1 done
    rc, events, err, log, rows = fly_and_watch(
        sprayplan_bin, mock, tmp_path, "ardupilot", "servo", "--blackout-at",
        str(loiter_seq("ardupilot", 1)), "--blackout-s", "3", interrupt=None, speedup=2)
    assert rc == 0, err
    kinds = [e["event"] for e in events]
    assert "link_lost" in kinds and "link_back" in kinds
    back = next(e for e in events if e["event"] == "link_back")
    off = [e for e in events if e["event"] == "pump_off_sent"]
    assert off and off[0]["reason"] == "link_lost" and off[0]["t"] == back["t"]
    assert [e["point"] for e in events if e["event"] == "point_done"] == ["#1", "#2", "#3"]
    assert not any(e["event"] == "point_cut_short" for e in events)
    got = dwells(log, "servo9", 1900)
    assert len(got) == STOPS and all(d[2] >= HOVER_S - 0.05 for d in got)
