"""End to end: the release `sprayplan` binary against the mock autopilot.

Every test starts a mock (ports and pty paths from its ready line, 127.0.0.1
only), runs the binary with a timeout, and checks what the vehicle stored
(the mock's JSON store) or what went over the link (the mock's tlog) against
the mission file, item for item.
"""

from __future__ import annotations

import json
import re
from math import isnan
import subprocess
import sys
import time
from pathlib import Path

import pytest

from missionlib import (INT_UNSET, assert_same_items, fence_rows, plan_fence_and_rally, rally_rows, read_waypoints,
                        spray_mission, waypoint_mission, write_plan, write_waypoints)
from fault_matrix import FAULTS, SEEDS
from mock_autopilot import ardupilot_readback, px4_readback

ROOT = Path(__file__).resolve().parent.parent
SCENARIOS = sorted(p for p in (ROOT / "missions").glob("*")
                   if p.suffix in (".json", ".toml", ".geojson") and p.is_file())
PERSONALITY_OF_FIRMWARE = {3: "ardupilot", 12: "px4"}
FAST_LINK = ["--heartbeat-timeout", "10"]


def sp(bin_path, *args, timeout=90):
    """Runs sprayplan; returns the CompletedProcess (text)."""
    return subprocess.run([str(bin_path), *map(str, args)], capture_output=True, text=True, timeout=timeout,
                          stdin=subprocess.DEVNULL)


def one_line_error(p):
    lines = [ln for ln in p.stderr.splitlines() if ln.strip()]
    assert len(lines) == 1, f"want one error line, got: {p.stderr!r}"
    return lines[0]


def upload(bin_path, f, mock, *extra, timeout=90):
    return sp(bin_path, "upload", f, "--connect", mock.url, "--quiet", *FAST_LINK, *extra, timeout=timeout)


def ok(p):
    assert p.returncode == 0, f"exit {p.returncode}: {p.stderr.strip()}"
    return p


def stored_matches_file(mock, rows, personality):
    """The vehicle's stored mission is the file, row for row (PX4: without row 0, home)."""
    stored = mock.store()["mission"]
    want = rows[1:] if personality == "px4" else rows
    assert_same_items(stored, want, "mission")


def mission_file(tmp_path, rows, name="m.waypoints"):
    f = tmp_path / name
    write_waypoints(str(f), rows)
    return f


def sent_by_gcs(mock):
    return [m.get_type() for _, m in mock.tlog_messages() if m.get_srcSystem() != mock.ready["sysid"]]


# ------------------------------------------------------------ bundled scenarios

def test_bundled_scenarios_are_there():
    names = {p.name for p in SCENARIOS}
    assert len(SCENARIOS) >= 3, names


# each scenario over one transport, in turn, so all three carry a planned mission
SCENARIO_LINKS = [(s, ("udp", "tcp", "serial")[i % 3]) for i, s in enumerate(SCENARIOS)]


@pytest.mark.parametrize("scenario,transport", SCENARIO_LINKS,
                         ids=[f"{s.name}-{t}" for s, t in SCENARIO_LINKS])
def test_planned_scenario_is_stored_item_for_item(sprayplan_bin, mock, tmp_path, scenario, transport):
    wps, plan = tmp_path / "out.waypoints", tmp_path / "out.plan"
    ok(sp(sprayplan_bin, "plan", scenario, "-o", wps, "--plan", plan, "--seed", "1", timeout=120))
    rows = read_waypoints(str(wps))
    firmware, fence, rally = plan_fence_and_rally(plan)
    personality = PERSONALITY_OF_FIRMWARE[firmware]
    m = mock("--personality", personality, transport=transport)
    ok(upload(sprayplan_bin, plan, m))
    store = m.store()
    want = rows[1:] if personality == "px4" else rows
    stored = store["mission"]
    # the .plan carries home as plannedHomePosition: row 0 compared by position only
    if personality == "ardupilot":
        assert (stored[0]["x"], stored[0]["y"]) == (rows[0]["x"], rows[0]["y"])
        stored, want = stored[1:], want[1:]
    assert_same_items(stored, want, "mission")
    got_fence = sorted((s["command"], s["param1"], s["x"], s["y"]) for s in store["fence"])
    assert [(c, x, y) for c, _, x, y in got_fence] == [(c, x, y) for c, _, x, y in sorted(fence)]
    for (_, p_got, _, _), (_, p_want, _, _) in zip(got_fence, sorted(fence)):
        assert p_got == pytest.approx(p_want, rel=1e-6)
    assert sorted((s["x"], s["y"]) for s in store["rally"]) == sorted((x, y) for x, y, _ in rally)


@pytest.mark.parametrize("scenario", SCENARIOS, ids=lambda p: p.name)
def test_planned_waypoints_file_goes_up_verified(sprayplan_bin, mock, tmp_path, scenario):
    wps, plan = tmp_path / "out.waypoints", tmp_path / "out.plan"
    ok(sp(sprayplan_bin, "plan", scenario, "-o", wps, "--plan", plan, "--seed", "1", timeout=120))
    personality = PERSONALITY_OF_FIRMWARE[plan_fence_and_rally(plan)[0]]
    m = mock("--personality", personality)
    ok(upload(sprayplan_bin, wps, m))
    stored_matches_file(m, read_waypoints(str(wps)), personality)


def test_scenario_file_is_planned_and_uploaded_in_one_step(sprayplan_bin, mock, tmp_path):
    scenario = ROOT / "missions" / "px4-field.toml"
    wps = tmp_path / "out.waypoints"
    ok(sp(sprayplan_bin, "plan", scenario, "-o", wps, timeout=120))
    m = mock("--personality", "px4")
    ok(upload(sprayplan_bin, scenario, m, timeout=150))
    stored_matches_file(m, read_waypoints(str(wps)), "px4")


# ------------------------------------------------------------ transports, personalities, pump methods

@pytest.mark.parametrize("transport", ["udp", "tcp", "serial"])
@pytest.mark.parametrize("personality,pump", [("ardupilot", "servo"), ("px4", "actuator")])
def test_upload_over_each_transport(sprayplan_bin, mock, tmp_path, transport, personality, pump):
    rows = spray_mission(pump, 3)
    m = mock("--personality", personality, transport=transport)
    ok(upload(sprayplan_bin, mission_file(tmp_path, rows), m))
    stored_matches_file(m, rows, personality)


@pytest.mark.parametrize("personality,pump", [
    ("ardupilot", "servo"), ("ardupilot", "relay"), ("ardupilot", "sprayer"), ("px4", "actuator")])
def test_every_pump_method_is_stored_item_for_item(sprayplan_bin, mock, tmp_path, personality, pump):
    rows = spray_mission(pump, 4)
    m = mock("--personality", personality)
    p = ok(upload(sprayplan_bin, mission_file(tmp_path, rows), m, "--json"))
    summary = json.loads(p.stdout)
    assert summary["ok"] is True
    stored_matches_file(m, rows, personality)
    pump_items = [s for s in m.store()["mission"] if s["command"] in (183, 181, 216, 187)]
    assert len(pump_items) == 8


@pytest.mark.parametrize("personality", ["ardupilot", "px4"])
def test_plan_with_fence_and_rally_stores_all_three_types(sprayplan_bin, mock, tmp_path, personality):
    rows = spray_mission("actuator" if personality == "px4" else "servo", 2)
    f = tmp_path / "m.plan"
    write_plan(f, rows, fence_rows(), rally_rows(), firmware=12 if personality == "px4" else 3)
    m = mock("--personality", personality)
    ok(upload(sprayplan_bin, f, m))
    store = m.store()
    want = rows[1:] if personality == "px4" else rows
    got = store["mission"][1:] if personality == "ardupilot" else store["mission"]
    assert_same_items(got, want[1:] if personality == "ardupilot" else want, "mission")
    assert_same_items(store["fence"], fence_rows(), "fence", keys=("command", "x", "y", "param1"))
    assert_same_items(store["rally"], rally_rows(), "rally", keys=("command", "x", "y", "z"))


# ------------------------------------------------------------ download and clear

@pytest.mark.parametrize("personality", ["ardupilot", "px4"])
def test_download_gives_back_what_the_vehicle_holds(sprayplan_bin, mock, tmp_path, personality):
    rows = spray_mission("actuator" if personality == "px4" else "relay", 3)
    m = mock("--personality", personality)
    ok(upload(sprayplan_bin, mission_file(tmp_path, rows), m))
    back = tmp_path / "back.waypoints"
    ok(sp(sprayplan_bin, "download", "--connect", m.url, "-o", back, "--quiet", *FAST_LINK))
    got = read_waypoints(str(back))
    readback = m.store()["readback"]["mission"]
    if personality == "px4":
        assert len(got) == len(rows)  # home put back at row 0
        # PX4's INT32_MIN for an unset actuator comes back as NaN (unset) in the file
        unset = [dict(r, x=INT_UNSET if r["frame"] == 2 and r["x"] == -2 ** 31 else r["x"],
                      y=INT_UNSET if r["frame"] == 2 and r["y"] == -2 ** 31 else r["y"]) for r in readback]
        assert_same_items(got[1:], unset, "download")
        # the file modulo what a real PX4 keeps
        want = [dict(px4_readback(r), x=r["x"], y=r["y"]) if r["frame"] == 2
                else px4_readback(r) for r in rows[1:]]
        assert_same_items(got[1:], want, "download")
    else:
        assert_same_items(got, readback, "download")
        # the file modulo what a real ArduPilot Copter keeps
        assert_same_items(got[1:], [ardupilot_readback(r) for r in rows[1:]], "download")


@pytest.mark.parametrize("personality", ["ardupilot", "px4"])
def test_download_plan_carries_fence_and_rally(sprayplan_bin, mock, tmp_path, personality):
    rows = spray_mission("actuator" if personality == "px4" else "relay", 1)
    f = tmp_path / "m.plan"
    write_plan(f, rows, fence_rows(), rally_rows(), firmware=12 if personality == "px4" else 3)
    m = mock("--personality", personality)
    ok(upload(sprayplan_bin, f, m))
    back = tmp_path / "back.plan"
    ok(sp(sprayplan_bin, "download", "--connect", m.url, "-o", back, "--quiet", *FAST_LINK))
    firmware, fence, rally = plan_fence_and_rally(back)
    assert PERSONALITY_OF_FIRMWARE[firmware] == personality
    assert sorted((c, x, y) for c, _, x, y in fence) == sorted((r["command"], r["x"], r["y"]) for r in fence_rows())
    assert [(x, y) for x, y, _ in rally] == [(r["x"], r["y"]) for r in rally_rows()]


@pytest.mark.parametrize("personality", ["ardupilot", "px4"])
def test_clear_one_type_then_all(sprayplan_bin, mock, tmp_path, personality):
    rows = spray_mission("actuator" if personality == "px4" else "servo", 1)
    f = tmp_path / "m.plan"
    write_plan(f, rows, fence_rows(), rally_rows(), firmware=12 if personality == "px4" else 3)
    m = mock("--personality", personality)
    ok(upload(sprayplan_bin, f, m))
    ok(sp(sprayplan_bin, "clear", "--connect", m.url, "--type", "fence", "--quiet", *FAST_LINK))
    s = m.store()
    assert s["fence"] == [] and len(s["rally"]) == 1 and len(s["mission"]) > 0
    ok(sp(sprayplan_bin, "clear", "--connect", m.url, "--type", "all", "--quiet", *FAST_LINK))
    s = m.store()
    assert s["mission"] == [] and s["fence"] == [] and s["rally"] == []


# ------------------------------------------------------------ faults

@pytest.mark.parametrize("fault", sorted(FAULTS))
@pytest.mark.parametrize("personality", ["ardupilot", "px4"])
def test_each_fault_alone_still_gives_a_verified_upload(sprayplan_bin, mock, tmp_path, fault, personality):
    rows = spray_mission("actuator" if personality == "px4" else "servo", 5)
    m = mock("--personality", personality, "--seed", SEEDS[fault], *FAULTS[fault])
    ok(upload(sprayplan_bin, mission_file(tmp_path, rows), m, timeout=120))
    stored_matches_file(m, rows, personality)


@pytest.mark.parametrize("seed", [1, 2])
@pytest.mark.parametrize("personality", ["ardupilot", "px4"])
def test_mixed_faults_loss_both_ways_and_duplicates(sprayplan_bin, mock, tmp_path, personality, seed):
    """20 % loss each way and 10 % duplicates; ArduPilot asks with the legacy MISSION_REQUEST."""
    rows = spray_mission("actuator" if personality == "px4" else "servo", 10)
    m = mock("--personality", personality, "--seed", seed,
             "--loss-up", "0.2", "--loss-down", "0.2", "--dup", "0.1")
    ok(upload(sprayplan_bin, mission_file(tmp_path, rows), m, timeout=150))
    stored_matches_file(m, rows, personality)
    vehicle_requests = {t for t in (x.get_type() for _, x in m.tlog_messages() if x.get_srcSystem() == 1)
                        if t.startswith("MISSION_REQUEST")}
    assert vehicle_requests == ({"MISSION_REQUEST"} if personality == "ardupilot" else {"MISSION_REQUEST_INT"})


@pytest.mark.parametrize("personality", ["ardupilot", "px4"])
def test_error_ack_at_item_n_fails_naming_the_item(sprayplan_bin, mock, tmp_path, personality):
    rows = spray_mission("actuator" if personality == "px4" else "servo", 2)
    m = mock("--personality", personality, "--error-ack-at", "4", "--error-ack", "DENIED")
    p = upload(sprayplan_bin, mission_file(tmp_path, rows), m)
    assert p.returncode == 1, p.stderr
    line = one_line_error(p)
    assert re.search(r"\b4\b", line) and re.search(r"denied", line, re.I), line


@pytest.mark.parametrize("personality", ["ardupilot", "px4"])
def test_vehicle_silent_mid_upload_fails_in_bounded_time(sprayplan_bin, mock, tmp_path, personality):
    rows = spray_mission("actuator" if personality == "px4" else "servo", 3)
    m = mock("--personality", personality, "--silent-after", "3")
    t0 = time.monotonic()
    p = upload(sprayplan_bin, mission_file(tmp_path, rows), m, "--timeout-ms", "200", "--retries", "5")
    assert p.returncode == 1, p.stderr
    one_line_error(p)
    assert time.monotonic() - t0 < 30


@pytest.mark.parametrize("personality", ["ardupilot", "px4"])
def test_corrupted_stored_item_fails_the_read_back_naming_it(sprayplan_bin, mock, tmp_path, personality):
    rows = spray_mission("actuator" if personality == "px4" else "servo", 3)
    m = mock("--personality", personality, "--corrupt-item", "5")
    p = upload(sprayplan_bin, mission_file(tmp_path, rows), m)
    assert p.returncode == 1, p.stderr
    line = one_line_error(p)
    # item 5 as the vehicle numbers it (for PX4 that is file row 6)
    assert re.search(r"item 5\b" if personality == "ardupilot" else r"item [56]\b", line), line


def test_no_verify_trusts_the_ack_and_misses_the_corruption(sprayplan_bin, mock, tmp_path):
    rows = spray_mission("servo", 2)
    m = mock("--corrupt-item", "3")
    ok(upload(sprayplan_bin, mission_file(tmp_path, rows), m, "--no-verify"))
    assert "MISSION_REQUEST_LIST" not in sent_by_gcs(m)


@pytest.mark.parametrize("personality", ["ardupilot", "px4"])
def test_capacity_exceeded_fails_with_the_vehicles_answer(sprayplan_bin, mock, tmp_path, personality):
    rows = waypoint_mission(30)
    m = mock("--personality", personality, "--capacity", "20")
    p = upload(sprayplan_bin, mission_file(tmp_path, rows), m)
    assert p.returncode == 1, p.stderr
    line = one_line_error(p)
    assert re.search(r"no.?space", line, re.I), line
    assert m.store()["mission"] == []


def test_ardupilot_booting_is_waited_for_not_failed(sprayplan_bin, mock, tmp_path):
    rows = spray_mission("servo", 2)
    m = mock("--personality", "ardupilot", "--boot-s", "3")
    ok(upload(sprayplan_bin, mission_file(tmp_path, rows), m))
    stored_matches_file(m, rows, "ardupilot")


# ------------------------------------------------------------ parameters

PARAMS_OK = {
    "servo": ["--param", "SERVO9_FUNCTION=0"],
    "relay": ["--param", "RELAY1_FUNCTION=1"],
    "sprayer": ["--param", "SPRAY_ENABLE=1", "--param", "SERVO10_FUNCTION=22",
                "--param", "SPRAY_SPEED_MIN=0", "--param", "SPRAY_PUMP_MIN=30"],
    "actuator": ["--param", "PWM_MAIN_FUNC5=301"],
}
PARAMS_WRONG = {
    "servo": (["--param", "SERVO9_FUNCTION=22"], "SERVO9_FUNCTION"),
    "relay": (["--param", "RELAY1_FUNCTION=0"], "RELAY1_FUNCTION"),
    "sprayer": (["--param", "SPRAY_ENABLE=0", "--param", "SERVO10_FUNCTION=22",
                 "--param", "SPRAY_SPEED_MIN=0", "--param", "SPRAY_PUMP_MIN=30"], "SPRAY_ENABLE"),
    "actuator": (["--param", "PWM_MAIN_FUNC5=0"], "PWM_MAIN_FUNC"),
}


def personality_of(pump):
    return "px4" if pump == "actuator" else "ardupilot"


@pytest.mark.parametrize("pump", sorted(PARAMS_OK))
def test_check_params_passes_when_the_vehicle_is_set_up(sprayplan_bin, mock, tmp_path, pump):
    rows = spray_mission(pump, 1)
    m = mock("--personality", personality_of(pump), *PARAMS_OK[pump])
    ok(upload(sprayplan_bin, mission_file(tmp_path, rows), m, "--check-params", timeout=120))
    assert "PARAM_REQUEST_READ" in sent_by_gcs(m)
    stored_matches_file(m, rows, personality_of(pump))


def test_check_params_reads_px4_bytewise_integers(sprayplan_bin, mock, tmp_path):
    """A real PX4 puts an INT32 parameter's bytes in PARAM_VALUE's float."""
    rows = spray_mission("actuator", 1)
    m = mock("--personality", "px4", "--param-bytewise", *PARAMS_OK["actuator"])
    ok(upload(sprayplan_bin, mission_file(tmp_path, rows), m, "--check-params", timeout=120))
    stored_matches_file(m, rows, "px4")


@pytest.mark.parametrize("pump", sorted(PARAMS_WRONG))
def test_wrong_param_is_refused_before_any_item_is_sent(sprayplan_bin, mock, tmp_path, pump):
    rows = spray_mission(pump, 1)
    params, name = PARAMS_WRONG[pump]
    m = mock("--personality", personality_of(pump), *params)
    p = upload(sprayplan_bin, mission_file(tmp_path, rows), m, "--check-params", timeout=120)
    assert p.returncode == 1, p.stderr
    assert name in one_line_error(p)
    m.stop()
    sent = sent_by_gcs(m)
    assert "PARAM_REQUEST_READ" in sent
    assert not {"MISSION_COUNT", "MISSION_ITEM", "MISSION_ITEM_INT"} & set(sent), sent
    assert m.store()["mission"] == []


def test_an_output_on_actuator_set_6_is_no_longer_refused_and_stays_untouched(sprayplan_bin, mock, tmp_path):
    """PX4 keeps a mission DO_SET_ACTUATOR's x/y (actuators 5, 6) in a float:
    sprayplan sends those items as float MISSION_ITEM with NaN there, so an
    output on Actuator Set 6 is left alone and --check-params has no reason to
    refuse it (it used to: INT32_MAX would have driven it to its maximum)."""
    rows = spray_mission("actuator", 1)
    m = mock("--personality", "px4", *PARAMS_OK["actuator"], "--param", "PWM_AUX_FUNC2=306")
    ok(upload(sprayplan_bin, mission_file(tmp_path, rows), m, "--check-params", timeout=120))
    stored = [r for r in m.store()["mission"] if r["command"] == 187]
    assert len(stored) == 2 and all(isnan(r["x"]) and isnan(r["y"]) for r in stored), stored


# ------------------------------------------------------------ vehicle identity

def test_target_system_picks_one_of_several_vehicles(sprayplan_bin, mock, tmp_path):
    rows = spray_mission("servo", 1)
    m = mock("--sysid", "7", "--decoy-sysid", "3")
    ok(upload(sprayplan_bin, mission_file(tmp_path, rows), m, "--target-system", "7"))
    stored_matches_file(m, rows, "ardupilot")
    items = [x for _, x in m.tlog_messages() if x.get_type() == "MISSION_ITEM_INT" and x.get_srcSystem() != 7]
    assert items and all(x.target_system == 7 for x in items)


@pytest.mark.parametrize("made_for,vehicle", [("px4", "ardupilot"), ("ardupilot", "px4")])
def test_mission_for_the_other_autopilot_is_refused_without_force(sprayplan_bin, mock, tmp_path, made_for, vehicle):
    rows = spray_mission("actuator" if made_for == "px4" else "servo", 1)
    f = tmp_path / "m.plan"
    write_plan(f, rows, firmware=12 if made_for == "px4" else 3)
    m = mock("--personality", vehicle)
    p = upload(sprayplan_bin, f, m)
    assert p.returncode == 2, p.stderr
    assert "--force" in one_line_error(p)
    assert "MISSION_COUNT" not in sent_by_gcs(m)
    forced = upload(sprayplan_bin, f, m, "--force")
    if vehicle == "ardupilot":
        ok(forced)  # the mock ArduPilot stores DO_SET_ACTUATOR
    else:
        assert forced.returncode == 1  # PX4 rejects DO_SET_SERVO
        assert re.search(r"unsupported", one_line_error(forced), re.I)


def test_mavlink1_vehicle_is_answered_in_mavlink1(sprayplan_bin, mock, tmp_path):
    rows = spray_mission("servo", 1)
    m = mock("--mavlink1")
    ok(upload(sprayplan_bin, mission_file(tmp_path, rows), m))
    stored_matches_file(m, rows, "ardupilot")
    m.stop()
    gcs_items = [x for _, x in m.tlog_messages() if x.get_type() in ("MISSION_COUNT", "MISSION_ITEM_INT")]
    assert gcs_items and all(x.get_msgbuf()[0] == 0xFE for x in gcs_items)


# ------------------------------------------------------------ size and failures of input/link

@pytest.mark.parametrize("personality", ["ardupilot", "px4"])
def test_five_hundred_items_upload_and_verify_quickly(sprayplan_bin, mock, tmp_path, personality):
    rows = waypoint_mission(500)
    m = mock("--personality", personality)
    t0 = time.monotonic()
    ok(upload(sprayplan_bin, mission_file(tmp_path, rows), m))
    elapsed = time.monotonic() - t0
    stored_matches_file(m, rows, personality)
    assert elapsed < 10, f"{elapsed:.1f} s"


@pytest.mark.parametrize("personality", ["ardupilot", "px4"])
def test_five_hundred_items_through_a_lossy_link_complete_and_verify(sprayplan_bin, mock, tmp_path, personality):
    """Issue 4: 20 % loss each way + 10 % duplicates, 500 items, both personalities."""
    rows = waypoint_mission(500)
    m = mock("--personality", personality, "--seed", "1", "--loss-up", "0.2", "--loss-down", "0.2", "--dup", "0.1",
             exit_after=150)
    ok(upload(sprayplan_bin, mission_file(tmp_path, rows), m, timeout=140))
    stored_matches_file(m, rows, personality)


def test_no_heartbeat_exits_1_naming_the_url(sprayplan_bin, mock, tmp_path):
    m = mock()
    m.stop()  # nobody listens any more
    p = sp(sprayplan_bin, "upload", mission_file(tmp_path, spray_mission("servo", 1)), "--connect", m.url,
           "--heartbeat-timeout", "1", timeout=30)
    assert p.returncode == 1
    line = one_line_error(p)
    assert "heartbeat" in line and m.url.split(":", 1)[1] in line


def test_bad_mission_file_exits_2(sprayplan_bin, mock, tmp_path):
    f = tmp_path / "bad.waypoints"
    f.write_text("QGC WPL 110\n0\t1\t0\t16\tx\n")
    m = mock()
    p = upload(sprayplan_bin, f, m)
    assert p.returncode == 2
    assert "bad.waypoints" in one_line_error(p)
    missing = upload(sprayplan_bin, tmp_path / "nope.waypoints", m)
    assert missing.returncode == 2 and "nope.waypoints" in one_line_error(missing)


def test_benchmark_tool_prints_the_side_by_side_table(sprayplan_bin):
    p = subprocess.run([sys.executable, str(ROOT / "tools" / "bench_upload.py"), "--bin", str(sprayplan_bin),
                        "--items", "20", "--only", "lossless", "--personality", "px4"],
                       capture_output=True, text=True, timeout=120)
    assert p.returncode == 0, p.stderr
    table = [ln for ln in p.stdout.splitlines() if ln.startswith("| lossless | px4 | 20 |")]
    assert len(table) == 1 and table[0].count("| yes |") == 2, p.stdout


# ------------------------------------------------------------ real PX4 and ArduPilot habits (issue 11)

def gcs_items(mock):
    """(type, command, x) of every mission item the ground station sent."""
    return [(msg.get_type(), msg.command, msg.x) for _, msg in mock.tlog_messages()
            if msg.get_srcSystem() != mock.ready["sysid"] and msg.get_type() in ("MISSION_ITEM", "MISSION_ITEM_INT")]


def test_px4_actuator_mission_goes_as_float_items_and_verifies(sprayplan_bin, mock, tmp_path):
    """The bundled PX4 scenario against a mock that keeps x/y as PX4 does and
    reads back INT32_MIN there: before, this panicked in verify (exit 101)."""
    scenario = ROOT / "missions" / "px4-field.toml"
    wps = tmp_path / "px4.waypoints"
    ok(sp(sprayplan_bin, "plan", scenario, "-o", wps, "--quiet"))
    rows = read_waypoints(str(wps))
    m = mock("--personality", "px4")
    p = ok(upload(sprayplan_bin, wps, m, "--json"))
    assert json.loads(p.stdout)["transfers"][0]["verified"] is True
    stored_matches_file(m, rows, "px4")  # NaN held for every unset actuator, nothing at 2.1e9
    sent = gcs_items(m)
    assert {t for t, c, _ in sent if c == 187} == {"MISSION_ITEM"}, sent
    assert all(isnan(x) for t, c, x in sent if c == 187)
    assert {t for t, c, _ in sent if c != 187} == {"MISSION_ITEM_INT"}, sent
    back = m.store()["readback"]["mission"]
    assert all(b["x"] == -2 ** 31 for b in back if b["command"] == 187)
    # spray waypoints carry the 0.3 m acceptance radius (param2)
    spray_wps = [r for k, r in enumerate(rows[:-1]) if r["command"] == 16 and rows[k + 1]["command"] == 187]
    assert spray_wps and all(abs(r["param2"] - 0.3) < 1e-6 for r in spray_wps)


def test_px4_download_gives_unset_actuators_back_as_nan(sprayplan_bin, mock, tmp_path):
    rows = spray_mission("actuator", 2)
    m = mock("--personality", "px4")
    ok(upload(sprayplan_bin, mission_file(tmp_path, rows), m))
    back = tmp_path / "onboard.waypoints"
    ok(sp(sprayplan_bin, "download", "--connect", m.url, "-o", back, "--quiet", *FAST_LINK))
    text = back.read_text()
    assert "-2147483648" not in text
    act = [ln.split("\t") for ln in text.splitlines()[1:] if ln.split("\t")[3] == "187"]
    assert len(act) == 4 and all(a[8] == "NaN" and a[9] == "NaN" for a in act), act


@pytest.mark.parametrize("home_position", [True, False])
def test_ardupilot_download_after_clear_all_writes_valid_empty_files(sprayplan_bin, mock, tmp_path, home_position):
    """A real Copter returns no items at all after `clear --type all`: the
    .plan has no items and its planned home from HOME_POSITION (or, without
    one, GLOBAL_POSITION_INT); the .waypoints holds that home row; exit 0."""
    extra = [] if home_position else ["--no-home-position"]
    m = mock("--personality", "ardupilot", "--home", "47.3977420", "8.5455940", "488.5", *extra)
    ok(upload(sprayplan_bin, mission_file(tmp_path, spray_mission("servo", 1)), m))
    ok(sp(sprayplan_bin, "clear", "--connect", m.url, "--type", "all", "--quiet", *FAST_LINK))
    plan = tmp_path / "onboard.plan"
    p = ok(sp(sprayplan_bin, "download", "--connect", m.url, "-o", plan, *FAST_LINK))
    source = "HOME_POSITION" if home_position else "GLOBAL_POSITION_INT"
    assert source in p.stderr, p.stderr
    doc = json.loads(plan.read_text())
    assert doc["mission"]["items"] == []
    assert doc["mission"]["plannedHomePosition"] == pytest.approx([47.397742, 8.545594, 488.5])
    assert doc["geoFence"]["polygons"] == [] and doc["rallyPoints"]["points"] == []
    wps = tmp_path / "onboard.waypoints"
    ok(sp(sprayplan_bin, "download", "--connect", m.url, "-o", wps, "--quiet", *FAST_LINK))
    got = read_waypoints(str(wps))
    assert len(got) == 1 and (got[0]["x"], got[0]["y"], got[0]["frame"]) == (473977420, 85455940, 0)
    assert got[0]["z"] == pytest.approx(488.5)
    # the empty .plan reads back (show exits 0)
    assert sp(sprayplan_bin, "show", plan).returncode == 0


def test_no_heartbeat_says_another_program_may_hold_the_link(sprayplan_bin, mock, tmp_path):
    m = mock("--personality", "px4")
    m.stop()
    p = sp(sprayplan_bin, "download", "--connect", m.url, "-o", tmp_path / "x.plan", "--heartbeat-timeout", "1",
           timeout=30)
    assert p.returncode == 1
    line = one_line_error(p)
    assert "another program" in line and "PX4 answers only the first ground station" in line, line
    assert not (tmp_path / "x.plan").exists()

# ------------------------------------------------------------ area jobs (issue 10)

@pytest.mark.parametrize("personality,pump", [("ardupilot", "servo"), ("px4", "actuator")])
def test_area_mission_is_uploaded_and_verified_item_for_item(sprayplan_bin, mock, tmp_path, personality, pump):
    """The bundled area job, planned for each autopilot, goes up verified;
    the vehicle holds every pump switch and both speeds."""
    scenario = ROOT / "missions" / "area-field.json"
    wps = tmp_path / "area.waypoints"
    p = ok(sp(sprayplan_bin, "plan", scenario, "-o", wps, "--autopilot", personality, "--pump", pump,
              timeout=120))
    assert "covered" in p.stdout and "sprayed where forbidden 0.00 m²" in p.stdout, p.stdout
    rows = read_waypoints(str(wps))
    m = mock("--personality", personality)
    ok(upload(sprayplan_bin, wps, m))
    stored_matches_file(m, rows, personality)
    stored = m.store()["mission"]
    pump_cmd = 183 if pump == "servo" else 187
    switches = [s for s in stored if s["command"] == pump_cmd]
    assert len(switches) >= 20 and len(switches) % 2 == 0
    speeds = {round(s["param2"], 3) for s in stored if s["command"] == 178}
    assert speeds == {6.0, 3.333}, speeds
