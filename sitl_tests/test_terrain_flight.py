"""End to end over hills (issue 17): the bundled hilly job, planned by
sprayplan over a DEM of the mock's ground model, in ArduPilot's terrain
frame (`--alt-frame terrain`) and AMSL (the default), uploaded to the mock's
ArduPilot personality with `--dem` (terrain data served to its database),
flown by it with `watch --dem` following; the mock's log gives the height
above the true ground (its --ground model, which the DEM samples).

Checked on each flight, as the issue's goals say: wherever the pump is on,
within 0.5 m of the spray height; after take-off (the climb done) until the
descent over home, never lower than the spray height - 0.5 m, RTL included.
The terrain-frame flight also measures what ArduPilot's whole-metre
TERRAIN_DATA costs: the vehicle's ground (its database) against the true
ground at every sample."""

from __future__ import annotations

import json
import math
import subprocess

from missionlib import read_waypoints
from mock_terrain import hills
from test_e2e import FAST_LINK, ROOT, ok, sp
from test_terrain_link import held_terrain, offset, write_geotiff
from test_watch import pilot_starts_the_mission, read_log

SCENARIO = json.loads((ROOT / "missions" / "hilly-field.json").read_text())
ORIGIN = (SCENARIO["origin"]["lat"], SCENARIO["origin"]["lon"])
# the hills' centre a little off the field, so the runs cross slopes both ways
CENTRE = offset(*ORIGIN, 150.0, -80.0)
GROUND = hills(*CENTRE)
SPRAY_AGL = SCENARIO["vehicle"]["altitude"]
BAND = 0.5
# the vehicle's TERRAIN_SPACING, and the scenario's terrain.spacing_m planned for it
SPACING = 30


def hilly_job(tmp_path):
    """The hilly scenario over a DEM of the mock's ground (8 m cells, 2 km around the field:
    the grid blocks the vehicle asks for at TERRAIN_SPACING 30)."""
    south, west = offset(*ORIGIN, -2000.0, -2000.0)
    north, east = offset(*ORIGIN, 2200.0, 2300.0)
    dem = tmp_path / "hills.tif"
    write_geotiff(dem, south, west, north, east, 8.0 / 111320.0,
                  8.0 / (111320.0 * math.cos(math.radians(ORIGIN[0]))), GROUND)
    s = json.loads(json.dumps(SCENARIO))
    s["origin"]["alt"] = round(GROUND(*ORIGIN), 2)
    s["terrain"] = {"dem": dem.name, "spacing_m": SPACING}
    path = tmp_path / "hills.json"
    path.write_text(json.dumps(s))
    return path, dem


def fly(sprayplan_bin, mock, tmp_path, mission, dem, name):
    rows = read_waypoints(str(mission))
    home = rows[0]
    log = tmp_path / f"{name}.jsonl"
    store = tmp_path / f"{name}-store.json"
    m = mock("--personality", "ardupilot", "--fly", "--speedup", "10", "--link2-udp", "127.0.0.1:0",
             "--output-log", str(log), "--store", str(store), "--exit-after", "200",
             "--home", str(home["x"] / 1e7), str(home["y"] / 1e7), f"{home['z']:.2f}",
             "--ground", f"hills:{CENTRE[0]},{CENTRE[1]}", "--param", f"TERRAIN_SPACING={SPACING}", name=name)
    r = ok(sp(sprayplan_bin, "upload", mission, "--dem", dem, "--check-params", "--connect", m.url, "--json",
              *FAST_LINK))
    report = json.loads(r.stdout)
    watch = subprocess.Popen([str(sprayplan_bin), "watch", "--mission", str(mission), "--dem", str(dem),
                              "--connect", m.url, "--json"],
                             stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        pilot_starts_the_mission(m.ready["links"][1]["url"], "ardupilot")
        _, err = watch.communicate(timeout=150)
    finally:
        if watch.poll() is None:
            watch.kill()
            watch.communicate()
    assert watch.returncode == 0, err
    return rows, read_log(log), report, store


def pump_on_samples(log, output="servo9", on_value=1900):
    """Track and output samples while the pump is on."""
    on, out = False, []
    for e in log:
        if e["event"] == "output" and e["output"] == output:
            on = e["value"] == on_value
            if on:
                out.append(e)
        elif e["event"] == "track" and on:
            out.append(e)
    return out


def after_takeoff(log, rows):
    """Track samples from the first item after take-off to the descent over home."""
    takeoff = next(r["seq"] for r in rows if r["command"] == 22)
    home = rows[0]
    out = []
    for e in log:
        if e["event"] != "track" or e["seq"] is None or e["seq"] <= takeoff:
            continue
        north = (e["lat"] - home["x"] / 1e7) * 111320.0
        east = (e["lon"] - home["y"] / 1e7) * 111320.0 * math.cos(math.radians(home["x"] / 1e7))
        final = rows[e["seq"]]["command"] in (20, 21) if e["seq"] < len(rows) else True
        if final and math.hypot(north, east) < 2.0:
            continue  # coming down onto home
        out.append(e)
    return out


def check_heights(log, rows, label):
    sprayed = pump_on_samples(log)
    assert len(sprayed) > 20, f"{label}: {len(sprayed)} pump-on samples"
    off = [e["agl"] - SPRAY_AGL for e in sprayed]
    assert max(abs(o) for o in off) <= BAND, f"{label}: pump on at {min(off):+.2f}..{max(off):+.2f} m"
    flown = after_takeoff(log, rows)
    assert len(flown) > 100, len(flown)
    lowest = min(e["agl"] for e in flown)
    assert lowest >= SPRAY_AGL - BAND, f"{label}: {lowest:.2f} m above the ground after take-off"
    ground = [e["amsl"] - e["agl"] for e in flown]
    assert max(ground) - min(ground) > 5.0, f"{label}: the job crosses the hills"
    assert [e for e in log if e["event"] == "landed"], f"{label}: landed"
    return min(off), max(off), lowest


def test_a_planned_terrain_frame_job_holds_the_spray_height_over_the_hills(sprayplan_bin, mock, tmp_path):
    scenario, dem = hilly_job(tmp_path)
    mission = tmp_path / "terrain.waypoints"
    ok(sp(sprayplan_bin, "plan", scenario, "--alt-frame", "terrain", "--pump", "servo", "-o", mission, "--quiet"))
    rows, log, report, store = fly(sprayplan_bin, mock, tmp_path, mission, dem, "terrainjob")
    navs = [r for r in rows[1:] if r["command"] in (16, 19, 22)]
    assert navs and all(r["frame"] == 10 for r in navs), navs
    # planned over the ground the database will hold: each height is the spray
    # height plus that ground's error there (relative to home), and some differ
    assert len({r["z"] for r in navs}) > 1 and all(abs(r["z"] - SPRAY_AGL) < 3.0 for r in navs), navs
    assert report["terrain"]["places"] >= len({(r["x"], r["y"]) for r in navs}), report["terrain"]
    assert held_terrain(store)["pending"] == 0
    assert not [e for e in log if e["event"] == "terrain_failsafe"]
    lo, hi, lowest = check_heights(log, rows, "terrain frame")
    # what the vehicle's terrain costs: its database (whole metres at TERRAIN_SPACING
    # points, bilinear between) against the true ground, where it flies
    held = [e for e in log if e["event"] == "track" and "db_ground" in e]
    assert len(held) > 100, len(held)
    err = [e["db_ground"] - (e["amsl"] - e["agl"]) for e in held]
    assert max(abs(x) for x in err) <= BAND, f"the database is {min(err):+.2f}..{max(err):+.2f} m off the ground"
    # the mission was planned over that ground, not over the DEM: the pump-on
    # heights hold the terrain tolerance (0.3 m) though the database is off by more
    assert max(abs(x) for x in err) > 0.3, "the database's error is visible here"
    assert -0.35 <= lo and hi <= 0.35, f"pump on at {lo:+.2f}..{hi:+.2f} m"
    print(f"terrain frame: pump on {SPRAY_AGL + lo:.2f}..{SPRAY_AGL + hi:.2f} m, lowest {lowest:.2f} m, "
          f"database ground {min(err):+.2f}..{max(err):+.2f} m off the true ground ({len(held)} samples)")


def test_a_planned_amsl_job_holds_the_spray_height_over_the_hills(sprayplan_bin, mock, tmp_path):
    scenario, dem = hilly_job(tmp_path)
    mission = tmp_path / "amsl.waypoints"
    ok(sp(sprayplan_bin, "plan", scenario, "--pump", "servo", "-o", mission, "--quiet"))
    rows, log, report, _ = fly(sprayplan_bin, mock, tmp_path, mission, dem, "amsljob")
    assert {r["frame"] for r in rows[1:] if r["command"] in (16, 19, 22)} == {0}
    assert "terrain" not in report or not report["terrain"], "an AMSL mission needs no terrain data"
    lo, hi, lowest = check_heights(log, rows, "AMSL")
    print(f"AMSL: pump on {SPRAY_AGL + lo:.2f}..{SPRAY_AGL + hi:.2f} m, lowest {lowest:.2f} m")


def test_resume_upload_of_a_terrain_frame_job_serves_the_vehicle_its_terrain_data(sprayplan_bin, mock, tmp_path):
    """A terrain-frame job's sortie 1 on the vehicle without its terrain data (uploaded without
    --dem): `resume --upload` sends the first new sortie and answers the vehicle's
    TERRAIN_REQUESTs from the job's DEM until it holds the ground of every item, as `upload --dem`."""
    scenario, dem = hilly_job(tmp_path)
    job = tmp_path / "job.json"
    ok(sp(sprayplan_bin, "plan", scenario, "--alt-frame", "terrain", "-o", tmp_path / "m.waypoints",
          "--job", job, "--quiet"))
    home = read_waypoints(str(tmp_path / "m.waypoints"))[0]
    store = tmp_path / "resume-store.json"
    m = mock("--personality", "ardupilot", "--fly", "--speedup", "10", "--store", str(store),
             "--exit-after", "120", "--home", str(home["x"] / 1e7), str(home["y"] / 1e7), f"{home['z']:.2f}",
             "--ground", f"hills:{CENTRE[0]},{CENTRE[1]}", "--param", f"TERRAIN_SPACING={SPACING}", name="resume")
    ok(sp(sprayplan_bin, "upload", "--job", job, "--connect", m.url, *FAST_LINK))
    before = json.loads(store.read_text())["terrain"]
    assert before["data_received"] == 0 and before["pending"] > 0, before

    p = ok(sp(sprayplan_bin, "resume", job, "--connect", m.url, "--heartbeat-timeout", "10", "--upload",
              timeout=120))
    assert "sortie 2 uploaded and verified" in p.stdout, p.stdout
    assert "terrain: the vehicle holds the ground of" in p.stderr, p.stderr
    held = held_terrain(store)
    assert held["pending"] == 0 and held["data_received"] > 0, held
    stored = json.loads(store.read_text())["mission"]
    nav = [r["frame"] for r in stored[1:] if r["command"] == 16]
    assert nav and all(f == 10 for f in nav), nav
