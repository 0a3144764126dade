"""Our exported missions, read by pymavlink's own loader.

Every golden `.waypoints` under missions/golden/ (or $SPRAYPLAN_GOLDEN_DIR)
is loaded with `pymavlink.mavwp.MAVWPLoader`, and every item is checked
against what issue 3 promises: home at row 0, takeoff, speed, the pump
switched on only between the waypoint and the loiter at a spray point and
off on every move, the end. The `.plan` beside each file is read with
`json` and must hold the same items. Needs no cargo: it reads files.

Run: /tmp/venvtest/bin/python -m pytest sitl_tests/test_formats.py
"""

import json
import math
import os
import pathlib

import pytest
from pymavlink import mavwp

ROOT = pathlib.Path(__file__).resolve().parent.parent
GOLDEN = pathlib.Path(os.environ.get("SPRAYPLAN_GOLDEN_DIR", ROOT / "missions" / "golden"))
# area jobs (issue 10) spray while moving: their own test below
# spot missions relative to home; the hilly field's are AMSL over its DEM
FILES = sorted(p for p in GOLDEN.glob("*.waypoints") if not p.name.startswith(("area-", "hilly-", "vr-")))
HILLY_FILES = sorted(GOLDEN.glob("hilly-*.waypoints"))
AREA_FILES = sorted(GOLDEN.glob("area-*.waypoints"))
# variable-rate area jobs: each zone at its own pump level or speed
VR_FILES = sorted(GOLDEN.glob("vr-*.waypoints"))

NAV_WAYPOINT, NAV_LOITER_TIME, NAV_RTL, NAV_LAND, NAV_TAKEOFF = 16, 19, 20, 21, 22
DO_CHANGE_SPEED = 178
PUMP_COMMANDS = {181, 183, 187, 216}
FRAME_GLOBAL, FRAME_MISSION, FRAME_RELATIVE = 0, 2, 3


def test_golden_files_exist():
    assert FILES, f"no .waypoints under {GOLDEN}"


def load(path):
    loader = mavwp.MAVWPLoader()
    n = loader.load(str(path))
    items = [loader.wp(i) for i in range(loader.count())]
    assert n == len(items)
    return items


def autopilot_of(path):
    # <scenario>.<autopilot>.<method>.waypoints
    return path.name.split(".")[-3]


def pump_value(item):
    """(switch, value) for a pump command."""
    if item.command == 183:
        return (183, int(item.param1)), item.param2
    if item.command == 181:
        return (181, int(item.param1)), item.param2
    if item.command == 216:
        return (216, 0), item.param1
    values = [item.param1, item.param2, item.param3, item.param4, item.x, item.y]
    finite = [(i, v) for i, v in enumerate(values) if not math.isnan(v)]
    assert len(finite) == 1, f"seq {item.seq}: DO_SET_ACTUATOR must set exactly one actuator"
    return (187, finite[0][0]), finite[0][1]


def pump_states(items):
    """For each item, True if it switches the pump on, False off, None if no pump item."""
    cmds = [it for it in items if it.command in PUMP_COMMANDS]
    off = {}
    for it in cmds:  # the last value of each switch is "off": the mission ends off
        key, v = pump_value(it)
        off[key] = v
    out = []
    for it in items:
        if it.command not in PUMP_COMMANDS:
            out.append(None)
            continue
        key, v = pump_value(it)
        if it.command in (181, 216):
            assert v in (0.0, 1.0), f"seq {it.seq}: relay/sprayer value {v}"
            out.append(v == 1.0)
        else:
            out.append(v != off[key])
    return out


@pytest.mark.parametrize("path", FILES, ids=[p.name for p in FILES])
def test_pymavlink_loads_every_item_as_issue_3_lays_them_out(path):
    items = load(path)
    text_rows = [l.split("\t") for l in path.read_text().splitlines()[1:] if l.strip()]
    assert path.read_text().splitlines()[0] == "QGC WPL 110"
    assert len(items) == len(text_rows)
    for row in text_rows:
        assert len(row) == 12
        for col in (8, 9):  # lat/lon with at least 8 decimals where they are degrees
            if row[2] in ("0", "3") and row[col] != "NaN":
                assert len(row[col].split(".")[1]) >= 8, row
    for i, it in enumerate(items):
        assert it.seq == i
        assert it.autocontinue == 1
        assert it.current == (1 if i == 0 else 0)

    home, takeoff, speed = items[0], items[1], items[2]
    assert (home.frame, home.command) == (FRAME_GLOBAL, NAV_WAYPOINT)
    assert -90 <= home.x <= 90 and -180 <= home.y <= 180
    assert (takeoff.command, takeoff.frame) == (NAV_TAKEOFF, FRAME_RELATIVE)
    alt = takeoff.z
    assert alt > 0
    assert (speed.command, speed.param1, speed.param3) == (DO_CHANGE_SPEED, 1.0, -1.0)
    assert speed.param2 > 0
    assert items[-1].command in (NAV_RTL, NAV_LAND)

    ardupilot = autopilot_of(path) == "ardupilot"
    states = pump_states(items)
    on = False
    here = (home.x, home.y)
    dwells = 0
    for i, it in enumerate(items[1:], start=1):
        s = states[i]
        if s is not None:
            if s:
                assert not on, f"seq {i}: pump switched on twice"
                prev, nxt, after = items[i - 1], items[i + 1], items[i + 2]
                assert prev.command == NAV_WAYPOINT, f"seq {i}: pump on not right after the waypoint"
                assert nxt.command == NAV_LOITER_TIME
                assert (nxt.x, nxt.y) == (prev.x, prev.y), f"seq {i}: loiter not at the spray point"
                assert states[i + 2] is False, f"seq {i + 2}: pump not off right after the loiter"
                assert nxt.param1 > 0
                if ardupilot:
                    assert nxt.param1 == int(nxt.param1), "ardupilot keeps whole seconds"
                else:
                    assert math.isnan(nxt.param4), "px4 yaw NaN"
                dwells += 1
            on = s
            assert it.frame == FRAME_MISSION
            continue
        if it.command in (NAV_WAYPOINT, NAV_LOITER_TIME, NAV_LAND):
            assert it.frame == FRAME_RELATIVE
            assert abs(it.x - home.x) < 0.05 and abs(it.y - home.y) < 0.05, f"seq {i}: far from home"
            if it.command != NAV_LAND:
                assert it.z == alt, f"seq {i}: not at the spray altitude"
            moves = (it.x, it.y) != here
            assert not (on and moves), f"seq {i}: pump on while flying"
            here = (it.x, it.y)
        if it.command in (NAV_RTL, NAV_LAND, NAV_TAKEOFF):
            assert not on, f"seq {i}: pump on during {it.command}"
    assert not on, "pump on at the end"
    assert dwells >= 1
    assert dwells == sum(1 for it in items if it.command == NAV_LOITER_TIME)


@pytest.mark.parametrize("path", HILLY_FILES, ids=[p.name for p in HILLY_FILES])
def test_a_mission_over_a_dem_is_amsl_from_the_takeoff_on(path):
    """Over a DEM every NAV item (takeoff included) is in the AMSL frame, as
    pymavlink reads the file; the takeoff climbs to the spray height above
    home's ground."""
    items = load(path)
    home = items[0]
    scenario = json.loads((ROOT / "missions" / (path.name.split(".")[0] + ".json")).read_text())
    assert (home.frame, home.command) == (FRAME_GLOBAL, NAV_WAYPOINT)
    navs = [it for it in items[1:] if it.command in (NAV_TAKEOFF, NAV_WAYPOINT, NAV_LOITER_TIME, NAV_LAND)]
    assert navs and navs[0].command == NAV_TAKEOFF
    assert navs[0].z == pytest.approx(home.z + scenario["vehicle"]["altitude"], abs=1e-3)
    for it in navs:
        assert it.frame == FRAME_GLOBAL, f"seq {it.seq}: frame {it.frame}"


@pytest.mark.parametrize("path", FILES + HILLY_FILES, ids=[p.name for p in FILES + HILLY_FILES])
def test_plan_beside_it_holds_the_same_items(path):
    plan_path = path.with_suffix(".plan")
    assert plan_path.exists(), f"{plan_path.name} missing"
    doc = json.loads(plan_path.read_text())
    assert doc["fileType"] == "Plan"
    mission = doc["mission"]
    assert mission["firmwareType"] == (3 if autopilot_of(path) == "ardupilot" else 12)
    items = load(path)
    home = mission["plannedHomePosition"]
    assert home[0] == pytest.approx(items[0].x, abs=1e-9)
    assert home[1] == pytest.approx(items[0].y, abs=1e-9)
    assert len(mission["items"]) == len(items) - 1
    for it, js in zip(items[1:], mission["items"]):
        assert js["type"] == "SimpleItem"
        assert (js["command"], js["frame"], js["doJumpId"]) == (it.command, it.frame, it.seq)
        assert js["autoContinue"] is True
        ours = [it.param1, it.param2, it.param3, it.param4, it.x, it.y, it.z]
        for a, b in zip(js["params"], ours):
            if b is None or math.isnan(b):
                assert a is None, f"seq {it.seq}: NaN must be null"
            else:
                # altitudes: the .waypoints file writes 6 decimals (a µm)
                assert a == pytest.approx(b, abs=1e-6), f"seq {it.seq}"
    fence = doc["geoFence"]
    assert fence["version"] == 2
    inclusions = [p for p in fence["polygons"] if p["inclusion"]]
    assert len(inclusions) == 1, "the field is the one inclusion polygon"
    assert all(not c["inclusion"] for c in fence["circles"])
    assert doc["rallyPoints"]["points"][0][:2] == pytest.approx(home[:2], abs=1e-9)


@pytest.mark.parametrize("path", AREA_FILES, ids=[p.name for p in AREA_FILES])
def test_area_missions_switch_the_pump_after_waypoints_and_never_on_a_climb_or_return(path):
    """An area mission: home, takeoff, speed; every pump ON and OFF follows a
    NAV_WAYPOINT, ON and OFF alternate, the spraying speed (not the
    scenario's transit speed) is set before each ON, the pump is off on
    takeoff, landing and RTL and at the end."""
    items = load(path)
    scenario = json.loads((ROOT / "missions" / (path.name.split(".")[0] + ".json")).read_text())
    transit = scenario["vehicle"]["speed"]
    assert items[0].command == NAV_WAYPOINT and items[0].frame == FRAME_GLOBAL
    assert items[1].command == NAV_TAKEOFF
    assert items[2].command == DO_CHANGE_SPEED
    on = False
    ons = 0
    on_value = None
    speed = items[2].param2
    spray_speed = None
    for prev, it in zip(items, items[1:]):
        if it.command in PUMP_COMMANDS:
            assert prev.command in (NAV_WAYPOINT, DO_CHANGE_SPEED), f"seq {it.seq}: pump item after {prev.command}"
            (_, value) = pump_value(it)
            on_value = value if ons == 0 and not on else on_value
            turning_on = not on
            assert (value == on_value) == turning_on, f"seq {it.seq}: pump switched {'on' if on else 'off'} twice"
            on = not on
            if turning_on:
                ons += 1
                assert speed != pytest.approx(transit), f"seq {it.seq}: pump on at the transit speed"
                spray_speed = speed if spray_speed is None else spray_speed
                assert speed == spray_speed, f"seq {it.seq}: another spraying speed"
        elif it.command == DO_CHANGE_SPEED:
            speed = it.param2
        elif it.command in (NAV_TAKEOFF, NAV_LAND, NAV_RTL):
            assert not on, f"seq {it.seq}: pump on during command {it.command}"
    assert not on, "pump still on at the end"
    assert ons > 0
    assert items[-1].command in (NAV_RTL, NAV_LAND)


@pytest.mark.parametrize("path", VR_FILES, ids=[p.name for p in VR_FILES])
def test_variable_rate_missions_keep_the_pump_off_on_climbs_and_returns(path):
    """A variable-rate area mission: every pump item follows a NAV_WAYPOINT
    or a speed item; the pump is off (its final value) on takeoff, landing
    and RTL and at the end; it is never on at the transit speed; and the
    zones differ, by pump level or by spraying speed."""
    items = load(path)
    scenario = json.loads((ROOT / "missions" / (path.name.split(".")[0] + ".json")).read_text())
    transit = scenario["vehicle"]["speed"]
    assert items[1].command == NAV_TAKEOFF and items[2].command == DO_CHANGE_SPEED
    states = pump_states(items)
    on = False
    speed = items[2].param2
    on_levels, on_speeds = set(), set()
    for prev, it, s in zip(items, items[1:], states[1:]):
        if s is not None:
            assert prev.command in (NAV_WAYPOINT, DO_CHANGE_SPEED), f"seq {it.seq}: pump item after {prev.command}"
            on = s
            if on:
                on_levels.add(pump_value(it))
        elif it.command == DO_CHANGE_SPEED:
            speed = it.param2
        elif it.command in (NAV_TAKEOFF, NAV_LAND, NAV_RTL):
            assert not on, f"seq {it.seq}: pump on during command {it.command}"
        if on and it.command == NAV_WAYPOINT:
            assert speed != pytest.approx(transit), f"seq {it.seq}: pump on at the transit speed"
            on_speeds.add(round(speed, 3))
    assert not on, "pump still on at the end"
    assert on_levels, "the pump never comes on"
    assert len(on_levels) > 1 or len(on_speeds) > 1, "every zone sprayed alike"
