"""End to end, terrain data for ArduPilot: a terrain-frame mission over hills
is uploaded with `--dem` to the mock's ArduPilot personality, which asks for
its terrain as the firmware does (TERRAIN_REQUEST for the blocks around it
and under the mission) and stores the TERRAIN_DATA; `upload` watches
TERRAIN_CHECK / TERRAIN_REPORT until the vehicle holds the ground of every
item with nothing pending. The mock then flies the mission holding the
items' height above the ground its database holds, `watch --dem` following;
its output log gives the height above the true ground (the --ground model
the DEM was sampled from)."""

from __future__ import annotations

import json
import math
import struct
import subprocess
import time

from mock_terrain import hills
from missionlib import assert_same_items, read_waypoints
from test_e2e import FAST_LINK, ROOT, ok, sp
from test_watch import pilot_starts_the_mission, read_log

HOME = (51.9873, 5.6637)
GROUND = hills(*HOME)
SPRAY_AGL = 3.0


def write_geotiff(path, south, west, north, east, step_deg_lat, step_deg_lon, height):
    """A one-band float32 GeoTIFF in EPSG:4326 (pixel-is-area), heights from height(lat, lon)."""
    cols = int(round((east - west) / step_deg_lon))
    rows = int(round((north - south) / step_deg_lat))
    data = bytearray()
    for r in range(rows):
        lat = north - (r + 0.5) * step_deg_lat
        data += struct.pack(f"<{cols}f", *(height(lat, west + (c + 0.5) * step_deg_lon) for c in range(cols)))
    scale = struct.pack("<3d", step_deg_lon, step_deg_lat, 0.0)
    tie = struct.pack("<6d", 0.0, 0.0, 0.0, west, north, 0.0)
    keys = struct.pack("<16H", 1, 1, 0, 3, 1024, 0, 1, 2, 1025, 0, 1, 1, 2048, 0, 1, 4326)
    # header, then the extra blobs, then the image, then the IFD
    blobs = bytearray()
    base = 8
    scale_at = base + len(blobs)
    blobs += scale
    tie_at = base + len(blobs)
    blobs += tie
    keys_at = base + len(blobs)
    blobs += keys
    image_at = base + len(blobs)
    ifd_at = image_at + len(data)
    entries = [
        (256, 4, 1, cols), (257, 4, 1, rows), (258, 3, 1, 32), (259, 3, 1, 1), (262, 3, 1, 1),
        (273, 4, 1, image_at), (277, 3, 1, 1), (278, 4, 1, rows), (279, 4, 1, len(data)),
        (339, 3, 1, 3), (33550, 12, 3, scale_at), (33922, 12, 6, tie_at), (34735, 3, 16, keys_at),
    ]
    ifd = struct.pack("<H", len(entries))
    for tag, typ, count, value in entries:
        if typ == 3 and count == 1:
            ifd += struct.pack("<HHIHH", tag, typ, count, value, 0)
        else:
            ifd += struct.pack("<HHII", tag, typ, count, value)
    ifd += struct.pack("<I", 0)
    path.write_bytes(b"II*\x00" + struct.pack("<I", ifd_at) + bytes(blobs) + bytes(data) + ifd)


def offset(lat, lon, north, east):
    return lat + math.degrees(north / 6378137.0), lon + math.degrees(east / (6378137.0 * math.cos(math.radians(lat))))


def terrain_mission(path):
    """Take-off to 3 m above the ground, a spray run of four rows across the hills (pump on a
    servo), RTL: every NAV item in MAV_FRAME_GLOBAL_TERRAIN_ALT (10)."""
    rows = [(0, 1, 0, 16, 0, 0, 0, 0, HOME[0], HOME[1], round(GROUND(*HOME), 2), 1),
            (1, 0, 10, 22, 0, 0, 0, 0, 0, 0, SPRAY_AGL, 1)]
    seq = 2
    for k, north in enumerate((40.0, 90.0, 140.0, 190.0)):
        east = (20.0, 260.0) if k % 2 == 0 else (260.0, 20.0)
        a = offset(*HOME, north, east[0])
        b = offset(*HOME, north, east[1])
        rows.append((seq, 0, 10, 16, 0, 0, 0, 0, a[0], a[1], SPRAY_AGL, 1))
        rows.append((seq + 1, 0, 0, 183, 9, 1900, 0, 0, 0, 0, 0, 1))
        rows.append((seq + 2, 0, 10, 16, 0, 0, 0, 0, b[0], b[1], SPRAY_AGL, 1))
        rows.append((seq + 3, 0, 0, 183, 9, 1100, 0, 0, 0, 0, 0, 1))
        seq += 4
    rows.append((seq, 0, 0, 20, 0, 0, 0, 0, 0, 0, 0, 1))
    lines = ["QGC WPL 110"]
    for r in rows:
        lines.append("\t".join(str(v) if not isinstance(v, float) else f"{v:.8f}" for v in r))
    path.write_text("\n".join(lines) + "\n")
    return rows


def dem_around_home(tmp_path, half_m, name="dem.tif"):
    south, west = offset(*HOME, -half_m, -half_m)
    north, east = offset(*HOME, half_m, half_m)
    path = tmp_path / name
    write_geotiff(path, south, west, north, east, 8.0 / 111320.0, 8.0 / (111320.0 * math.cos(math.radians(HOME[0]))),
                  GROUND)
    return path


def held_terrain(store, wait_s=3.0):
    """The mock's terrain statistics, once its store file shows nothing pending (or after wait_s)."""
    deadline = time.monotonic() + wait_s
    while True:
        held = json.loads(store.read_text())["terrain"]
        if held["pending"] == 0 or time.monotonic() > deadline:
            return held
        time.sleep(0.1)


def ardupilot(mock, tmp_path, name, *extra):
    log = tmp_path / f"{name}.jsonl"
    store = tmp_path / f"{name}-store.json"
    m = mock("--personality", "ardupilot", "--fly", "--speedup", "10", "--link2-udp", "127.0.0.1:0",
             "--output-log", str(log), "--store", str(store), "--exit-after", "150",
             "--home", str(HOME[0]), str(HOME[1]), f"{GROUND(*HOME):.2f}",
             "--ground", f"hills:{HOME[0]},{HOME[1]}", "--param", "TERRAIN_SPACING=20", *extra, name=name)
    return m, log, store


def test_a_terrain_frame_mission_is_loaded_and_flown_at_the_spray_height_above_the_hills(
        sprayplan_bin, mock, tmp_path):
    dem = dem_around_home(tmp_path, 1200.0)
    mission = tmp_path / "hills.waypoints"
    rows = terrain_mission(mission)
    m, log_path, store = ardupilot(mock, tmp_path, "terrain")
    r = ok(sp(sprayplan_bin, "upload", mission, "--dem", dem, "--check-params", "--connect", m.url, "--json",
              *FAST_LINK))
    report = json.loads(r.stdout)
    t = report["terrain"]
    nav_places = len({(row[8], row[9]) for row in rows if row[3] <= 95 and (row[8] or row[9])})
    assert t["places"] == nav_places, t
    assert t["spacing_m"] == 20 and t["blocks"] >= 4 and t["data_sent"] >= 56 * t["blocks"], t
    held = held_terrain(store)
    assert held["pending"] == 0 and held["data_received"] >= t["data_sent"] * 0.9, held

    watch = subprocess.Popen([str(sprayplan_bin), "watch", "--mission", str(mission), "--dem", str(dem),
                              "--connect", m.url, "--json"],
                             stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        pilot_starts_the_mission(m.ready["links"][1]["url"], "ardupilot")
        _, err = watch.communicate(timeout=120)
    finally:
        if watch.poll() is None:
            watch.kill()
            watch.communicate()
    assert watch.returncode == 0, err
    log = read_log(log_path)
    assert not [e for e in log if e["event"] == "terrain_failsafe"]
    # the spray run: from the first waypoint reached to the last, pump on or between rows
    first, last = 2, len(rows) - 2
    track = [e for e in log if e["event"] == "track" and e["seq"] is not None and first < e["seq"] <= last]
    assert len(track) > 60, len(track)
    ground = [e["amsl"] - e["agl"] for e in track]
    assert max(ground) - min(ground) > 8.0, "the run crosses the hills"
    worst = max(abs(e["agl"] - SPRAY_AGL) for e in track)
    # the database holds whole metres at 20 m points: at most 0.5 m rounding and a little bilinear
    assert worst < 0.75, worst
    sprayed = [e for e in log if e["event"] == "output" and e["output"] == "servo9"]
    assert len(sprayed) == 8 and all(abs(e["agl"] - SPRAY_AGL) < 0.75 for e in sprayed), sprayed


def test_a_dem_short_of_the_vehicle_grid_blocks_fails_and_says_which(sprayplan_bin, mock, tmp_path):
    dem = dem_around_home(tmp_path, 300.0, "small.tif")
    mission = tmp_path / "hills.waypoints"
    terrain_mission(mission)
    m, _, _ = ardupilot(mock, tmp_path, "short")
    r = sp(sprayplan_bin, "upload", mission, "--dem", dem, "--connect", m.url, *FAST_LINK)
    assert r.returncode == 1, r.stderr
    line = r.stderr.strip().splitlines()[-1]
    assert "the DEM does not cover what the vehicle asks for" in line, line
    assert "TERRAIN_SPACING 20 m" in line and "will not arm" in line, line


def test_check_params_refuses_a_terrain_frame_mission_without_terrain_or_rangefinder(
        sprayplan_bin, mock, tmp_path):
    mission = tmp_path / "hills.waypoints"
    terrain_mission(mission)
    m, _, store = ardupilot(mock, tmp_path, "noterrain", "--param", "TERRAIN_ENABLE=0")
    r = sp(sprayplan_bin, "upload", mission, "--check-params", "--connect", m.url, *FAST_LINK)
    assert r.returncode == 1, r.stderr
    assert "TERRAIN_ENABLE = 0" in r.stderr and "nothing uploaded" in r.stderr, r.stderr
    assert json.loads(store.read_text())["mission"] == []


def test_uploading_a_scenario_with_a_dem_sends_the_amsl_mission_plan_writes(sprayplan_bin, mock, tmp_path):
    """`upload SCENARIO` plans the scenario over its own DEM: the vehicle
    holds the AMSL mission `plan` writes (its golden), not the flat one."""
    golden = read_waypoints(str(ROOT / "missions" / "golden" / "hilly-field.ardupilot.sprayer.waypoints"))
    m = mock("--personality", "ardupilot")
    ok(sp(sprayplan_bin, "upload", ROOT / "missions" / "hilly-field.json", "--connect", m.url, *FAST_LINK))
    stored = m.store()["mission"]
    assert_same_items(stored, golden, "mission")
    assert {r["frame"] for r in golden[1:] if r["command"] in (16, 19, 22)} == {0}, "AMSL NAV items"


def test_upload_refuses_a_vehicle_whose_terrain_spacing_the_mission_was_not_planned_for(
        sprayplan_bin, mock, tmp_path):
    """Terrain-frame heights planned over the database at one TERRAIN_SPACING are wrong at another."""
    dem = dem_around_home(tmp_path, 1200.0)
    mission = tmp_path / "hills.waypoints"
    terrain_mission(mission)
    m, _, store = ardupilot(mock, tmp_path, "spacing")
    r = sp(sprayplan_bin, "upload", mission, "--dem", dem, "--terrain-spacing", "30", "--connect", m.url,
           *FAST_LINK)
    assert r.returncode == 1, r.stderr
    line = r.stderr.strip().splitlines()[-1]
    assert "TERRAIN_SPACING 30 m" in line and "TERRAIN_SPACING 20 m" in line and "nothing uploaded" in line, line
    assert not json.loads(store.read_text()).get("mission"), "nothing reached the vehicle"
    # the spacing it has: uploaded and loaded
    r = ok(sp(sprayplan_bin, "upload", mission, "--dem", dem, "--terrain-spacing", "20", "--connect", m.url,
              "--json", *FAST_LINK))
    assert json.loads(r.stdout)["terrain"]["spacing_m"] == 20

