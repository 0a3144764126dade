"""The mock autopilot itself, driven by a pymavlink ground station (no Rust needed).

Each test proves one behaviour the end-to-end suite relies on: the protocol
habits of each personality, the faults, the transports and the records.
"""

from __future__ import annotations

import json
import os
import struct
import subprocess
import sys
import time

import pytest

os.environ.setdefault("MAVLINK20", "1")
from pymavlink import mavutil  # noqa: E402
import math  # noqa: E402

from pymavlink.dialects.v20 import common as mavlink  # noqa: E402

from mavproxy_like_upload import UploadError  # noqa: E402
from mockproc import MOCK  # noqa: E402

VEHICLE = 1


def wp(seq, lat_e7, lon_e7, alt=10.0, frame=3, command=16, p=(0.0, 0.0, 0.0, 0.0)):
    return {"seq": seq, "current": 0, "frame": frame, "command": command, "param1": p[0],
            "param2": p[1], "param3": p[2], "param4": p[3], "x": lat_e7, "y": lon_e7, "z": alt,
            "autocontinue": 1}


def mission(n, lat0=519873000, lon0=56637000):
    """Home (row 0) then n waypoints."""
    rows = [wp(0, lat0, lon0, alt=0.0, frame=0)]
    rows += [wp(i, lat0 + 40 * i, lon0 + 25 * i) for i in range(1, n + 1)]
    return rows


def sent_by_vehicle(m, types=None):
    return [msg for _, msg in m.tlog_messages()
            if msg.get_srcSystem() == VEHICLE and (types is None or msg.get_type() in types)]


def ack_of(g, timeout=3.0, mission_type=0):
    while True:
        m = g.recv({"MISSION_ACK"}, timeout)
        if m is None or m.mission_type == mission_type:
            return m


def count(g, n, mission_type=0):
    g.send(mavlink.MAVLink_mission_count_message(VEHICLE, 1, n, mission_type))


def same_item(stored, row):
    for k in ("frame", "command", "x", "y", "autocontinue"):
        assert stored[k] == row[k], (k, stored, row)
    for k in ("param1", "param2", "param3", "param4", "z"):
        assert stored[k] == pytest.approx(row[k], abs=1e-4), (k, stored, row)


# ------------------------------------------------------------ protocol per personality

@pytest.mark.parametrize("personality,request_type,other", [
    ("ardupilot", "MISSION_REQUEST", "MISSION_REQUEST_INT"),
    ("px4", "MISSION_REQUEST_INT", "MISSION_REQUEST"),
])
def test_each_personality_asks_with_its_own_request_message(mock, gcs, personality, request_type, other):
    m = mock("--personality", personality)
    g = gcs(m.url)
    g.wait_vehicle()
    rows = mission(5)
    g.upload(rows)
    types = [x.get_type() for x in sent_by_vehicle(m, {"MISSION_REQUEST", "MISSION_REQUEST_INT"})]
    assert types.count(request_type) == len(rows)
    assert other not in types


@pytest.mark.parametrize("personality,autopilot", [("ardupilot", 3), ("px4", 12)])
def test_heartbeat_names_autopilot_and_quadrotor_at_one_hz(mock, gcs, personality, autopilot):
    m = mock("--personality", personality)
    g = gcs(m.url)
    g.wait_vehicle()
    t0 = time.monotonic()
    beats = []
    while len(beats) < 2 and time.monotonic() - t0 < 3:
        hb = g.recv({"HEARTBEAT"}, 2.0)
        if hb is not None:
            beats.append((time.monotonic(), hb))
    assert len(beats) == 2
    assert all(hb.autopilot == autopilot and hb.type == mavlink.MAV_TYPE_QUADROTOR for _, hb in beats)
    assert beats[1][0] - beats[0][0] == pytest.approx(1.0, abs=0.3)


def test_ardupilot_stores_what_came_and_reads_back_normalised_with_its_own_home(mock, gcs):
    m = mock("--personality", "ardupilot", "--home", "52.0", "5.5", "12.5")
    g = gcs(m.url)
    g.wait_vehicle()
    rows = [
        wp(0, 519000000, 56000000, alt=0.0, frame=0),
        wp(1, 519873000, 56637000, frame=6, command=22, p=(0, 0, 0, 90.0)),     # takeoff, yaw dropped
        wp(2, 519873400, 56637300, frame=6, command=16, p=(2.7, 1.5, 0.5, 45)),  # hold 2.7 -> 2
        wp(3, 0, 0, alt=0.0, frame=2, command=183, p=(9, 1900, 0, 0)),           # servo
        wp(4, 519873800, 56637600, frame=5, command=19, p=(5, 0, 0, 0)),         # loiter time
        wp(5, 123, 456, alt=7.0, frame=3, command=178, p=(1, 5.0, -1, 3)),       # change speed
        wp(6, 0, 0, alt=0.0, frame=2, command=20),
    ]
    rows[2]["autocontinue"] = 0
    g.upload(rows)
    store = m.store()
    for stored, row in zip(store["mission"], rows):
        same_item(stored, row)
    back = g.download()
    assert len(back) == len(rows)
    assert (back[0]["x"], back[0]["y"]) == (520000000, 55000000)
    assert back[0]["z"] == pytest.approx(12.5)
    assert (back[1]["frame"], back[1]["param4"]) == (3, 0.0)
    assert (back[2]["frame"], back[2]["param1"], back[2]["param2"], back[2]["param4"]) == (3, 2.0, 0.0, 0.0)
    assert back[2]["autocontinue"] == 1
    assert (back[3]["frame"], back[3]["x"], back[3]["param1"], back[3]["param2"]) == (0, 0, 9.0, 1900.0)
    assert (back[4]["frame"], back[4]["param3"]) == (0, 1.0)
    assert (back[5]["frame"], back[5]["x"], back[5]["y"], back[5]["z"]) == (0, 0, 0, 0.0)
    assert (back[5]["param1"], back[5]["param2"], back[5]["param3"], back[5]["param4"]) == (1.0, 5.0, -1.0, 0.0)
    assert store["readback"]["mission"][2]["param1"] == 2.0


def test_px4_keeps_no_home_and_reads_back_what_it_stored_as_px4_formats_it(mock, gcs):
    m = mock("--personality", "px4")
    g = gcs(m.url)
    g.wait_vehicle()
    rows = mission(4)[1:]
    rows[0]["frame"] = 6
    g.upload(rows)
    back = g.download()
    assert len(back) == 4
    assert [b["frame"] for b in back] == [6, 6, 6, 6]  # frame 3 comes back as its _INT twin
    for b, row in zip(back, rows):
        same_item(b, dict(row, frame=6))


@pytest.mark.parametrize("personality,period", [("ardupilot", 1.0), ("px4", 0.25)])
def test_vehicle_re_requests_an_unanswered_item_on_its_own_timer(mock, gcs, personality, period):
    m = mock("--personality", personality)
    g = gcs(m.url)
    g.wait_vehicle()
    count(g, 3)
    times = []
    t0 = time.monotonic()
    while time.monotonic() - t0 < period * 3.5:
        r = g.recv({"MISSION_REQUEST", "MISSION_REQUEST_INT"}, 0.2)
        if r is not None:
            assert r.seq == 0
            times.append(time.monotonic())
    assert len(times) in (2, 3, 4)
    gaps = [b - a for a, b in zip(times, times[1:])]
    assert all(period * 0.8 < gap < period * 1.8 for gap in gaps), gaps


@pytest.mark.parametrize("personality,give_up,cancel_ack", [("ardupilot", 8.0, True), ("px4", 5.0, False)])
def test_vehicle_gives_up_an_upload_after_its_timeout(mock, gcs, personality, give_up, cancel_ack):
    m = mock("--personality", personality)
    g = gcs(m.url)
    g.wait_vehicle()
    count(g, 3)
    t0 = time.monotonic()
    a = ack_of(g, timeout=give_up + 1.5)
    if cancel_ack:
        assert a is not None and a.type == mavlink.MAV_MISSION_OPERATION_CANCELLED
        assert time.monotonic() - t0 == pytest.approx(give_up, abs=0.9)
    else:
        assert a is None  # PX4 goes back to idle without a word
        # ...and no longer asks
        assert g.recv({"MISSION_REQUEST_INT"}, 0.6) is None
    assert any("cancelled" in op["op"] or "timed out" in op["op"] for op in m.store()["ops"])


@pytest.mark.parametrize("personality", ["ardupilot", "px4"])
def test_half_finished_upload_leaves_ardupilot_half_stored_and_px4_untouched(mock, gcs, personality):
    m = mock("--personality", personality, "--timeout-ms", "800")
    g = gcs(m.url)
    g.wait_vehicle()
    old = mission(8, lat0=500000000)
    g.upload(old)
    new = mission(5, lat0=510000000)
    count(g, len(new))
    for seq in range(3):
        r = g.recv({"MISSION_REQUEST", "MISSION_REQUEST_INT"}, 2.0)
        assert r is not None and r.seq == seq
        g.send(g.item_msg(seq, new[seq], 0))
    time.sleep(1.5)  # the vehicle gives up
    stored = m.store()["mission"]
    if personality == "ardupilot":
        assert len(stored) == len(new)  # truncated to the new count
        assert [s["x"] for s in stored[:3]] == [r["x"] for r in new[:3]]
        assert [s["x"] for s in stored[3:]] == [r["x"] for r in old[3:6]]
    else:
        assert [s["x"] for s in stored] == [r["x"] for r in old]


def test_ardupilot_answers_out_of_order_item_with_invalid_sequence_and_goes_on(mock, gcs):
    m = mock("--personality", "ardupilot")
    g = gcs(m.url)
    g.wait_vehicle()
    rows = mission(3)
    count(g, len(rows))
    r = g.recv({"MISSION_REQUEST"}, 2.0)
    assert r.seq == 0
    g.send(g.item_msg(2, rows[2], 0))
    a = ack_of(g)
    assert a.type == mavlink.MAV_MISSION_INVALID_SEQUENCE
    for seq in range(len(rows)):
        g.send(g.item_msg(seq, rows[seq], 0))
        if seq < len(rows) - 1:
            r = g.recv({"MISSION_REQUEST"}, 2.0)
            assert r.seq == seq + 1
    assert ack_of(g).type == mavlink.MAV_MISSION_ACCEPTED
    assert len(m.store()["mission"]) == len(rows)


def test_px4_ignores_out_of_order_item_and_asks_again(mock, gcs):
    m = mock("--personality", "px4")
    g = gcs(m.url)
    g.wait_vehicle()
    rows = mission(2)[1:]
    count(g, len(rows))
    assert g.recv({"MISSION_REQUEST_INT"}, 2.0).seq == 0
    g.send(g.item_msg(1, rows[1], 0))
    r = g.recv({"MISSION_REQUEST_INT", "MISSION_ACK"}, 1.0)
    assert r.get_type() == "MISSION_REQUEST_INT" and r.seq == 0
    g.upload(rows)
    assert len(m.store()["mission"]) == 2


@pytest.mark.parametrize("personality,capacity", [("ardupilot", 700), ("px4", 500)])
def test_count_over_capacity_gets_no_space(mock, gcs, personality, capacity):
    m = mock("--personality", personality)
    g = gcs(m.url)
    g.wait_vehicle()
    count(g, capacity + 1)
    assert ack_of(g).type == mavlink.MAV_MISSION_NO_SPACE
    count(g, capacity)
    assert g.recv({"MISSION_REQUEST", "MISSION_REQUEST_INT"}, 2.0).seq == 0


def test_ardupilot_answers_no_space_while_booting_then_accepts(mock, gcs):
    m = mock("--personality", "ardupilot", "--boot-s", "1.5")
    g = gcs(m.url)
    hb = g.wait_vehicle(standby=False)
    assert hb.system_status == mavlink.MAV_STATE_BOOT
    count(g, 3)
    assert ack_of(g).type == mavlink.MAV_MISSION_NO_SPACE
    text = g.recv({"STATUSTEXT"}, 1.0)
    assert text is not None and "Only 0 items are supported" in text.text
    hb = g.wait_vehicle(standby=True, timeout=4.0)
    assert hb.system_status == mavlink.MAV_STATE_STANDBY
    g.upload(mission(2))
    assert len(m.store()["mission"]) == 3


@pytest.mark.parametrize("command", [183, 181, 216])
def test_px4_rejects_ardupilot_pump_commands_as_unsupported(mock, gcs, command):
    m = mock("--personality", "px4")
    g = gcs(m.url)
    g.wait_vehicle()
    rows = mission(3)[1:]
    rows[1] = wp(1, 0, 0, alt=0.0, frame=2, command=command, p=(9, 1900, 0, 0))
    with pytest.raises(UploadError, match="MAV_MISSION_UNSUPPORTED after item 1"):
        g.upload(rows)
    assert m.store()["mission"] == []


def test_ardupilot_accepts_its_pump_commands(mock, gcs):
    m = mock("--personality", "ardupilot")
    g = gcs(m.url)
    g.wait_vehicle()
    rows = mission(4)
    rows[2] = wp(2, 0, 0, alt=0, frame=2, command=183, p=(9, 1900, 0, 0))
    rows[3] = wp(3, 0, 0, alt=0, frame=2, command=181, p=(0, 1, 0, 0))
    rows[4] = wp(4, 0, 0, alt=0, frame=2, command=216, p=(1, 0, 0, 0))
    g.upload(rows)
    assert [s["command"] for s in m.store()["mission"]] == [16, 16, 183, 181, 216]


def test_px4_aborts_download_on_a_request_neither_expected_nor_previous(mock, gcs):
    m = mock("--personality", "px4")
    g = gcs(m.url)
    g.wait_vehicle()
    g.upload(mission(5)[1:])
    g.send(mavlink.MAVLink_mission_request_list_message(VEHICLE, 1, 0))
    assert g.recv({"MISSION_COUNT"}, 2.0).count == 5
    for seq in (0, 1, 1):  # the previous one again is fine
        g.send(mavlink.MAVLink_mission_request_int_message(VEHICLE, 1, seq, 0))
        assert g.recv({"MISSION_ITEM_INT"}, 2.0).seq == seq
    g.send(mavlink.MAVLink_mission_request_int_message(VEHICLE, 1, 3, 0))
    a = g.recv({"MISSION_ACK", "MISSION_ITEM_INT"}, 2.0)
    assert a.get_type() == "MISSION_ACK" and a.type == mavlink.MAV_MISSION_ERROR
    # no transfer now: further requests are silently ignored
    g.send(mavlink.MAVLink_mission_request_int_message(VEHICLE, 1, 2, 0))
    assert g.recv({"MISSION_ITEM_INT"}, 0.6) is None


def test_px4_answers_a_stray_item_during_download_with_error_and_goes_on(mock, gcs):
    m = mock("--personality", "px4")
    g = gcs(m.url)
    g.wait_vehicle()
    rows = mission(3)[1:]
    g.upload(rows)
    g.send(mavlink.MAVLink_mission_request_list_message(VEHICLE, 1, 0))
    assert g.recv({"MISSION_COUNT"}, 2.0).count == 3
    g.send(mavlink.MAVLink_mission_request_int_message(VEHICLE, 1, 0, 0))
    assert g.recv({"MISSION_ITEM_INT"}, 2.0).seq == 0
    g.send(g.item_msg(2, rows[2], 0))  # a late copy of the last upload item
    assert ack_of(g).type == mavlink.MAV_MISSION_ERROR  # "IGN MISSION_ITEM: Busy"
    for seq in (1, 2):  # the download is still on
        g.send(mavlink.MAVLink_mission_request_int_message(VEHICLE, 1, seq, 0))
        assert g.recv({"MISSION_ITEM_INT"}, 2.0).seq == seq


@pytest.mark.parametrize("personality,answer", [("px4", "MAV_MISSION_ACCEPTED"), ("ardupilot", None)])
def test_last_item_sent_again_after_the_final_ack(mock, gcs, personality, answer):
    """PX4 acks a repeated last item again (its ack was lost); ArduPilot ignores it."""
    m = mock("--personality", personality)
    g = gcs(m.url)
    g.wait_vehicle()
    rows = mission(2)
    g.upload(rows)
    g.send(g.item_msg(len(rows) - 1, rows[-1], 0))
    a = ack_of(g, timeout=0.8)
    if answer is None:
        assert a is None
    else:
        assert a is not None and mavlink.enums["MAV_MISSION_RESULT"][a.type].name == answer


def test_ardupilot_answers_requests_in_any_order(mock, gcs):
    m = mock("--personality", "ardupilot")
    g = gcs(m.url)
    g.wait_vehicle()
    g.upload(mission(5))
    for seq in (4, 1, 3):
        g.send(mavlink.MAVLink_mission_request_int_message(VEHICLE, 1, seq, 0))
        assert g.recv({"MISSION_ITEM_INT"}, 2.0).seq == seq


@pytest.mark.parametrize("personality", ["ardupilot", "px4"])
def test_legacy_request_is_answered_with_float_mission_item(mock, gcs, personality):
    m = mock("--personality", personality)
    g = gcs(m.url)
    g.wait_vehicle()
    rows = mission(2)
    g.upload(rows if personality == "ardupilot" else rows[1:])
    g.send(mavlink.MAVLink_mission_request_list_message(VEHICLE, 1, 0))
    assert g.recv({"MISSION_COUNT"}, 2.0).count == (3 if personality == "ardupilot" else 2)
    for seq in (0, 1):
        g.send(mavlink.MAVLink_mission_request_message(VEHICLE, 1, seq, 0))
        item = g.recv({"MISSION_ITEM"}, 2.0)
    assert item is not None and item.seq == 1
    expect = rows[1] if personality == "ardupilot" else rows[2]
    assert item.x == pytest.approx(expect["x"] / 1e7, abs=1e-6)
    assert item.frame == 3


@pytest.mark.parametrize("personality", ["ardupilot", "px4"])
def test_clear_all_and_count_zero_empty_the_store(mock, gcs, personality):
    m = mock("--personality", personality)
    g = gcs(m.url)
    g.wait_vehicle()
    g.upload(mission(3))
    g.send(mavlink.MAVLink_mission_clear_all_message(VEHICLE, 1, 0))
    assert ack_of(g).type == mavlink.MAV_MISSION_ACCEPTED
    assert m.store()["mission"] == []
    assert len(g.download()) == 0  # a real Copter holds not even its home after a clear
    g.upload(mission(3))
    count(g, 0)
    assert ack_of(g).type == mavlink.MAV_MISSION_ACCEPTED
    assert m.store()["mission"] == []


@pytest.mark.parametrize("personality", ["ardupilot", "px4"])
def test_fence_and_rally_go_up_and_come_back_separately(mock, gcs, personality):
    m = mock("--personality", personality)
    g = gcs(m.url)
    g.wait_vehicle()
    fence = [wp(i, 519873000 + 100 * i, 56637000 + (i % 2) * 100, alt=0.0, frame=0, command=5001,
                p=(4, 0, 0, 0)) for i in range(4)]
    fence.append(wp(4, 519873500, 56637500, alt=0.0, frame=0, command=5004, p=(15.0, 0, 0, 0)))
    rally = [wp(0, 519872000, 56636000, alt=20.0, frame=3, command=5100)]
    g.upload(fence, mission_type=1)
    g.upload(rally, mission_type=2)
    g.upload(mission(2))
    store = m.store()
    assert [s["command"] for s in store["fence"]] == [5001] * 4 + [5004]
    assert [s["command"] for s in store["rally"]] == [5100]
    back = g.download(mission_type=1)
    for b, row in zip(back, fence):
        same_item(b, row)
    assert len(g.download(mission_type=2)) == 1
    g.send(mavlink.MAVLink_mission_clear_all_message(VEHICLE, 1, 1))
    assert ack_of(g, mission_type=1).type == mavlink.MAV_MISSION_ACCEPTED
    store = m.store()
    assert store["fence"] == [] and len(store["rally"]) == 1 and len(store["mission"]) > 0


def test_clear_all_types_at_once(mock, gcs):
    m = mock("--personality", "px4")
    g = gcs(m.url)
    g.wait_vehicle()
    g.upload([wp(0, 519872000, 56636000, command=5100)], mission_type=2)
    g.upload(mission(2)[1:])
    g.send(mavlink.MAVLink_mission_clear_all_message(VEHICLE, 1, 255))
    assert ack_of(g, mission_type=255).type == mavlink.MAV_MISSION_ACCEPTED
    s = m.store()
    assert s["mission"] == [] and s["rally"] == [] and s["fence"] == []


# ------------------------------------------------------------ parameters

def read_param(g, name, timeout=1.0):
    g.send(mavlink.MAVLink_param_request_read_message(VEHICLE, 1, name.encode(), -1))
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        p = g.recv({"PARAM_VALUE"}, deadline - time.monotonic())
        if p is not None and p.param_id == name:
            return p
    return None


def test_params_come_from_the_command_line_and_a_file(mock, gcs, tmp_path):
    f = tmp_path / "params.json"
    f.write_text(json.dumps({"SERVO9_FUNCTION": 0, "SPRAY_ENABLE": 1, "WPNAV_SPEED": 500.5}))
    m = mock("--no-default-params", "--params", f, "--param", "SERVO9_FUNCTION=22")
    g = gcs(m.url)
    g.wait_vehicle()
    p = read_param(g, "SERVO9_FUNCTION")
    assert p.param_value == 22.0 and p.param_count == 3
    assert read_param(g, "WPNAV_SPEED").param_value == pytest.approx(500.5)
    assert read_param(g, "SPRAY_ENABLE").param_value == 1.0


@pytest.mark.parametrize("personality,name,value", [
    ("ardupilot", "SERVO1_FUNCTION", 33.0), ("ardupilot", "SERVO32_FUNCTION", 0.0),
    ("ardupilot", "SPRAY_ENABLE", 0.0), ("px4", "PWM_MAIN_FUNC1", 101.0), ("px4", "PWM_AUX_FUNC8", 0.0)])
def test_each_personality_has_its_usual_parameters(mock, gcs, personality, name, value):
    m = mock("--personality", personality)
    g = gcs(m.url)
    g.wait_vehicle()
    assert read_param(g, name).param_value == value


def test_param_bytewise_sends_integers_as_px4_does(mock, gcs):
    m = mock("--personality", "px4", "--param-bytewise", "--param", "PWM_MAIN_FUNC5=301")
    g = gcs(m.url)
    g.wait_vehicle()
    p = read_param(g, "PWM_MAIN_FUNC5")
    assert p.param_type == mavlink.MAV_PARAM_TYPE_INT32
    assert struct.unpack("<i", struct.pack("<f", p.param_value))[0] == 301


def test_unknown_param_gets_no_answer(mock, gcs):
    m = mock("--param", "A=1")
    g = gcs(m.url)
    g.wait_vehicle()
    assert read_param(g, "NO_SUCH_PARAM", timeout=0.8) is None
    assert read_param(g, "A") is not None


# ------------------------------------------------------------ faults

@pytest.mark.parametrize("personality", ["ardupilot", "px4"])
def test_lossy_duplicating_link_still_lets_a_patient_upload_through(mock, gcs, personality):
    m = mock("--personality", personality, "--loss-up", "0.2", "--loss-down", "0.2", "--dup", "0.1",
             "--seed", "7", "--retry-ms", "200")
    g = gcs(m.url)
    g.wait_vehicle(timeout=15)
    rows = mission(12)
    try:
        g.upload(rows, idle_timeout=3.0)
    except UploadError as e:
        # only the final ack may be lost for good: this uploader never re-sends
        assert f"got to {len(rows) - 1}" in str(e)
    stored = m.store()["mission"]
    assert len(stored) == len(rows)
    for s, r in zip(stored, rows):
        same_item(s, r)
    types = sent_by_vehicle(m, {"MISSION_REQUEST", "MISSION_REQUEST_INT"})
    assert len(types) > len(rows)  # some requests were lost and asked again


def test_loss_is_seeded(tmp_path):
    from mavproxy_like_upload import Gcs
    from mockproc import MockAutopilot
    names = [f"P{i:02d}" for i in range(40)]
    answered = []
    for run in range(2):
        with MockAutopilot(tmp_path, "--loss-down", "0.5", "--seed", "11", name=f"m{run}", exit_after=10,
                           *[f"--param={n}={i}" for i, n in enumerate(names)]) as m:
            g = Gcs(m.url)
            g.wait_vehicle()
            for n in names:
                g.send(mavlink.MAVLink_param_request_read_message(VEHICLE, 1, n.encode(), -1))
            got = set()
            while (p := g.recv({"PARAM_VALUE"}, 0.5)) is not None:
                got.add(p.param_id)
            g.close()
        answered.append(got)
    assert answered[0] == answered[1]
    assert 8 < len(answered[0]) < 32


def test_loss_applies_only_to_the_chosen_direction(mock, gcs):
    m = mock("--loss-up", "1.0")
    g = gcs(m.url)
    g.wait_vehicle()  # heartbeats still come down
    g.send(mavlink.MAVLink_param_request_read_message(VEHICLE, 1, b"A", -1))
    count(g, 2)
    assert g.recv({"MISSION_REQUEST", "PARAM_VALUE", "MISSION_ACK"}, 1.0) is None


@pytest.mark.parametrize("result", ["ERROR", "INVALID_PARAM1", "DENIED"])
def test_error_ack_at_item_n_ends_the_upload_there(mock, gcs, result):
    m = mock("--error-ack-at", "2", "--error-ack", result)
    g = gcs(m.url)
    g.wait_vehicle()
    with pytest.raises(UploadError, match=f"MAV_MISSION_{result} after item 2"):
        g.upload(mission(4))


def test_silent_after_n_stops_everything_like_a_reboot(mock, gcs):
    m = mock("--personality", "ardupilot", "--silent-after", "3")
    g = gcs(m.url)
    g.wait_vehicle()
    with pytest.raises(UploadError, match="did not request all items"):
        g.upload(mission(6), idle_timeout=1.5)
    assert g.recv({"HEARTBEAT"}, 1.5) is None
    assert len(m.store()["mission"]) == 4  # items 0..3 stored as they came
    assert m.store()["ops"][-1]["op"] == "silent (reboot)"


def test_silent_for_brings_the_vehicle_back_booting(mock, gcs):
    m = mock("--personality", "ardupilot", "--silent-after", "1", "--silent-for", "1.5", "--boot-s", "0.5")
    g = gcs(m.url)
    g.wait_vehicle(timeout=5)
    with pytest.raises(UploadError):
        g.upload(mission(3), idle_timeout=0.8)
    hb = g.recv({"HEARTBEAT"}, 3.0)
    assert hb is not None and hb.system_status == mavlink.MAV_STATE_BOOT
    g.wait_vehicle(timeout=3.0)


@pytest.mark.parametrize("personality", ["ardupilot", "px4"])
def test_corrupt_item_is_stored_altered_so_the_read_back_differs(mock, gcs, personality):
    m = mock("--personality", personality, "--corrupt-item", "2")
    g = gcs(m.url)
    g.wait_vehicle()
    rows = mission(4)
    if personality == "px4":
        rows = rows[1:]
    g.upload(rows)
    back = g.download()
    assert back[2]["x"] == rows[2]["x"] + 100
    assert [b["x"] for i, b in enumerate(back) if i not in (0, 2)] == \
           [r["x"] for i, r in enumerate(rows) if i not in (0, 2)]


def test_corrupt_do_item_changes_param1(mock, gcs):
    m = mock("--personality", "ardupilot", "--corrupt-item", "1")
    g = gcs(m.url)
    g.wait_vehicle()
    rows = mission(2)
    rows[1] = wp(1, 0, 0, alt=0, frame=2, command=183, p=(9, 1900, 0, 0))
    g.upload(rows)
    assert g.download()[1]["param1"] == 10.0


def test_duplicates_reach_the_vehicle_twice(mock, gcs):
    m = mock("--dup", "1.0")
    g = gcs(m.url)
    g.wait_vehicle()
    g.send(mavlink.MAVLink_param_request_read_message(VEHICLE, 1, b"X", -1))
    time.sleep(0.3)
    m.stop()
    received = [x for x in m.tlog_types(sender=255) if x == "PARAM_REQUEST_READ"]
    assert len(received) == 2


def test_delay_slows_every_round_trip(mock, gcs):
    m = mock("--delay-ms", "150", "--param", "A=1")
    g = gcs(m.url)
    g.wait_vehicle()
    t0 = time.monotonic()
    assert read_param(g, "A", timeout=2.0) is not None
    assert time.monotonic() - t0 >= 0.29


def test_reorder_lets_later_packets_overtake_held_ones(mock, gcs):
    names = [f"P{i:02d}" for i in range(20)]
    m = mock("--reorder", "0.4", "--seed", "2", "--no-default-params", *[f"--param={n}=1" for n in names])
    g = gcs(m.url)
    g.wait_vehicle()
    for n in names:
        g.send(mavlink.MAVLink_param_request_read_message(VEHICLE, 1, n.encode(), -1))
        time.sleep(0.002)
    got = []
    while (p := g.recv({"PARAM_VALUE"}, 0.3)) is not None:
        got.append(p.param_id)
    assert sorted(got) == names  # nothing lost
    assert got != names  # but not in order


def test_reorder_and_jitter_still_deliver_every_request(mock, gcs):
    m = mock("--reorder", "0.3", "--jitter-ms", "20", "--seed", "5", "--personality", "px4")
    g = gcs(m.url)
    g.wait_vehicle()
    rows = mission(20)[1:]
    g.upload(rows)
    assert len(m.store()["mission"]) == 20


# ------------------------------------------------------------ transports and records

@pytest.mark.parametrize("transport", ["tcp", "serial"])
def test_upload_over_other_transports(mock, gcs, transport):
    if transport == "serial" and not hasattr(os, "openpty"):
        pytest.skip("no pseudo-terminals on this platform")
    m = mock("--personality", "px4", transport=transport)
    assert m.url.startswith({"tcp": "tcpout:127.0.0.1:", "serial": "serial:/dev/"}[transport])
    g = gcs(m.url)
    g.wait_vehicle()
    rows = mission(6)[1:]
    g.upload(rows)
    assert len(g.download()) == 6


def test_mavlink1_flag_makes_the_vehicle_speak_v1(mock, gcs):
    m = mock("--mavlink1")
    g = gcs(m.url)
    g.wait_vehicle()
    g.upload(mission(2))
    m.stop()
    from_vehicle = [msg.get_msgbuf()[0] for _, msg in m.tlog_messages() if msg.get_srcSystem() == VEHICLE]
    assert from_vehicle and set(from_vehicle) == {0xFE}
    # and a v1 MISSION_REQUEST has no mission_type byte: 4 bytes of payload
    req = [msg for _, msg in m.tlog_messages() if msg.get_type() == "MISSION_REQUEST"]
    assert req and all(msg.get_msgbuf()[1] == 4 for msg in req)


def test_mavlink1_ardupilot_refuses_fence_upload(mock, gcs):
    m = mock("--mavlink1", "--personality", "ardupilot")
    g = gcs(m.url)
    g.wait_vehicle()
    g.send(mavlink.MAVLink_mission_count_message(VEHICLE, 1, 3, 1))
    a = ack_of(g, mission_type=0)  # a v1 ack carries no mission_type
    assert a.type == mavlink.MAV_MISSION_UNSUPPORTED


def test_tlog_is_readable_by_pymavlink_and_holds_both_directions(mock, gcs):
    m = mock()
    g = gcs(m.url)
    g.wait_vehicle()
    g.upload(mission(3))
    m.stop()
    log = mavutil.mavlink_connection(str(m.tlog_path))
    seen = []
    while True:
        msg = log.recv_match()
        if msg is None:
            break
        seen.append((msg.get_srcSystem(), msg.get_type()))
        assert abs(msg._timestamp - time.time()) < 120
    assert (255, "MISSION_COUNT") in seen and (255, "MISSION_ITEM_INT") in seen
    assert (1, "MISSION_REQUEST") in seen and (1, "MISSION_ACK") in seen and (1, "HEARTBEAT") in seen


def test_messages_for_another_system_are_ignored_and_a_decoy_only_beats(mock, gcs):
    m = mock("--sysid", "7", "--decoy-sysid", "3")
    g = gcs(m.url)
    hb = g.wait_vehicle(sysid=3)
    assert hb.get_srcSystem() == 3
    count(g, 2)  # addressed to system 3: nobody answers
    assert g.recv({"MISSION_REQUEST", "MISSION_ACK"}, 1.2) is None
    g.wait_vehicle(sysid=7)
    g.upload(mission(2))
    assert len(m.store()["mission"]) == 3


def test_store_is_written_atomically_as_json_at_start_and_after_each_change(mock, gcs):
    m = mock("--personality", "px4")
    assert m.store()["mission"] == []
    g = gcs(m.url)
    g.wait_vehicle()
    g.upload(mission(2)[1:])
    assert len(m.store()["mission"]) == 2  # written before the ack went out
    assert not list(m.workdir.glob("*.tmp*"))


def test_mock_exits_by_itself_and_on_sigterm(tmp_path):
    t0 = time.monotonic()
    p = subprocess.run([sys.executable, str(MOCK), "--udp", "127.0.0.1:0", "--exit-after", "1",
                        "--store", str(tmp_path / "s.json")], capture_output=True, timeout=10)
    assert p.returncode == 0 and time.monotonic() - t0 < 5
    assert json.loads(p.stdout.splitlines()[0])["ready"] is True
    assert json.loads((tmp_path / "s.json").read_text())["mission"] == []
    p = subprocess.Popen([sys.executable, str(MOCK), "--tcp", "127.0.0.1:0"], stdout=subprocess.PIPE)
    assert json.loads(p.stdout.readline())["transport"] == "tcp"
    p.terminate()
    assert p.wait(5) == 0
    p.stdout.close()


def test_mock_refuses_an_address_other_than_loopback():
    p = subprocess.run([sys.executable, str(MOCK), "--udp", "0.0.0.0:0", "--exit-after", "1"],
                       capture_output=True, timeout=10)
    assert p.returncode == 2 and b"127.0.0.1 only" in p.stderr


def test_tlog_timestamps_are_big_endian_microseconds(mock, gcs):
    m = mock()
    g = gcs(m.url)
    g.wait_vehicle()
    m.stop()
    data = m.tlog_path.read_bytes()
    (ts,) = struct.unpack(">Q", data[:8])
    assert abs(ts / 1e6 - time.time()) < 120


# ------------------------------------------------------------ PX4's float x/y and read-back

INT32_MAX, INT32_MIN = 2 ** 31 - 1, -2 ** 31
NAN = float("nan")


def actuator_row(seq, value):
    return {"seq": seq, "current": 0, "frame": 2, "command": 187, "param1": value, "param2": NAN,
            "param3": NAN, "param4": NAN, "x": INT32_MAX, "y": INT32_MAX, "z": 0.0, "autocontinue": 1}


def float_items_for_frame_2(g):
    """Make the GCS send MAV_FRAME_MISSION items as float MISSION_ITEM with NaN x/y."""
    as_int = g.item_msg

    def item_msg(seq, row, mission_type):
        if row["frame"] != 2:
            return as_int(seq, row, mission_type)
        return mavlink.MAVLink_mission_item_message(
            g.target[0], g.target[1], seq, 2, row["command"], row["current"], row["autocontinue"],
            row["param1"], row["param2"], row["param3"], row["param4"],
            NAN if row["x"] == INT32_MAX else float(row["x"]),
            NAN if row["y"] == INT32_MAX else float(row["y"]), row["z"], mission_type)
    g.item_msg = item_msg


@pytest.mark.parametrize("as_float", [False, True])
def test_px4_keeps_actuator_x_y_in_a_float_and_reads_them_back_as_int32_min(mock, gcs, as_float):
    """PX4 (main, 2026-03): an INT32_MAX in a MISSION_ITEM_INT is stored as
    2.1e9 (actuators 5/6 to their maximum); only a float MISSION_ITEM keeps
    NaN. Either way MISSION_REQUEST_INT reads it back as INT32_MIN."""
    m = mock("--personality", "px4")
    g = gcs(m.url)
    g.wait_vehicle()
    if as_float:
        float_items_for_frame_2(g)
    rows = [mission(1)[1], actuator_row(1, 1.0), actuator_row(2, -1.0)]
    g.upload(rows)
    stored = m.store()["mission"]
    for s in stored[1:]:
        if as_float:
            assert math.isnan(s["x"]) and math.isnan(s["y"]), s
        else:
            assert s["x"] == s["y"] == 2147483648.0, s
    back = g.download()
    assert [(b["x"], b["y"]) for b in back[1:]] == [(INT32_MIN, INT32_MIN)] * 2
    assert [b["param1"] for b in back[1:]] == [1.0, -1.0]


def test_px4_reads_back_its_normalisations(mock, gcs):
    m = mock("--personality", "px4")
    g = gcs(m.url)
    g.wait_vehicle()
    lat, lon = 519873000, 56637000
    rows = [
        wp(0, lat, lon, frame=3, command=22, p=(1.0, 2.0, 3.0, -90.0)),         # takeoff
        wp(1, lat + 40, lon, frame=3, command=16, p=(1.5, 0.3, 4.0, -45.0)),    # waypoint
        wp(2, lat + 40, lon, frame=3, command=19, p=(2.0, 5.0, 0.0, NAN)),      # loiter time
        wp(3, lat, lon, frame=0, command=21, p=(7.0, 1.0, 9.0, 370.0)),         # land, AMSL
    ]
    g.upload(rows)
    back = g.download()
    assert [b["frame"] for b in back] == [6, 6, 6, 5]
    params = [tuple(round(b[k], 4) for k in ("param1", "param2", "param3", "param4")) for b in back]
    assert params == [(0.0, 0.0, 0.0, 270.0), (1.5, 0.3, 0.0, 315.0), (2.0, 1.0, 0.0, 0.0),
                      (0.0, 1.0, 0.0, 10.0)]


def test_vehicle_home_and_position_are_answered_on_request(mock, gcs):
    m = mock("--personality", "ardupilot", "--home", "47.5", "8.5", "400")
    g = gcs(m.url)
    g.wait_vehicle()
    for msg_id, kind in ((242, "HOME_POSITION"), (33, "GLOBAL_POSITION_INT")):
        g.send(mavlink.MAVLink_command_long_message(VEHICLE, 1, mavlink.MAV_CMD_REQUEST_MESSAGE, 0,
                                                    msg_id, 0, 0, 0, 0, 0, 0))
        got = g.recv({kind}, 2.0)
        assert got is not None, kind
        lat = got.latitude if kind == "HOME_POSITION" else got.lat
        assert lat == 475000000

