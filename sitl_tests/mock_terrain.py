"""ArduPilot's terrain database for the mock autopilot (libraries/AP_Terrain).

Enabled on the ArduPilot personality when TERRAIN_ENABLE is 1 (the default,
as on a real Copter); TERRAIN_SPACING (default 100 m) is the grid.

- The grid: blocks of 28 x 32 points (x north, y east) from the whole
  degree south-west of a place, one every 24 points north and 28 east;
  sent by the ground station as 4 x 4 sub-blocks, bit y/4 + 8 (x/4) of a
  56-bit mask (calculate_grid_info, grid_bitnum, Location offset maths).
- A cache of 12 blocks (least recently used goes) over an "SD card" (a
  dict): a block not in the cache waits for a disk read (56 pending) first.
- update() at 1 Hz: home's and the current place's ground, then the
  mission's NAV_WAYPOINT / SPLINE_WAYPOINT items one by one, each with four
  points 10 spacings away at 45, 135, 225, 315 degrees, waiting while
  anything is pending (update_mission_data), from the start again when the
  mission changes.
- send_request() on each 2 Hz stream tick: a TERRAIN_REPORT for the current
  place, then at most one TERRAIN_REQUEST every 2 s, for the first block
  with sub-blocks missing: the current place's, its 8 neighbours (0.7 of a
  block away), then any in the cache.
- TERRAIN_DATA fills a sub-block of a cached block (ignored for a block not
  in the cache or another spacing); TERRAIN_CHECK is answered with a
  TERRAIN_REPORT for that place (spacing 0 while home's or its ground is
  not known).
- height_amsl: bilinear between the 4 points around a place, only when all
  their sub-blocks are in.
"""

from __future__ import annotations

import math

from pymavlink.dialects.v20 import common as mavlink

MAVLINK_SIZE = 4
MUL_X, MUL_Y = 7, 8
SPACING_X = (MUL_X - 1) * MAVLINK_SIZE  # 24
SPACING_Y = (MUL_Y - 1) * MAVLINK_SIZE  # 28
SIZE_X = MAVLINK_SIZE * MUL_X  # 28
SIZE_Y = MAVLINK_SIZE * MUL_Y  # 32
MASK = (1 << (MUL_X * MUL_Y)) - 1
CACHE_SIZE = 12
LSF = 0.011131884502145034
LSF_INV = 89.83204953368922

DISKWAIT, VALID, DIRTY = 1, 2, 3


def longitude_scale(lat_e7):
    return max(math.cos(math.radians(lat_e7 * 1e-7)), 0.01)


def c_div(a, b):
    """C integer division (towards zero)."""
    q = abs(a) // abs(b)
    return q if (a >= 0) == (b >= 0) else -q


def distance_ne(a, b):
    mean = c_div(a[0] + b[0], 2)
    return (b[0] - a[0]) * LSF, (b[1] - a[1]) * LSF * longitude_scale(mean)


def offset(at, north, east):
    dlat = int(north * LSF_INV)
    dlng = int((east * LSF_INV) / longitude_scale(at[0] + c_div(dlat, 2)))
    return at[0] + dlat, at[1] + dlng


def whole_degrees(v_e7):
    return c_div(v_e7 - 9999999 if v_e7 < 0 else v_e7, 10_000_000)


def grid_info(lat_e7, lon_e7, spacing):
    ref = (whole_degrees(lat_e7) * 10_000_000, whole_degrees(lon_e7) * 10_000_000)
    north, east = distance_ne(ref, (lat_e7, lon_e7))
    ix, iy = max(0, int(north / spacing)), max(0, int(east / spacing))
    gx, gy = ix // SPACING_X, iy // SPACING_Y
    corner = offset(ref, gx * SPACING_X * float(spacing), gy * SPACING_Y * float(spacing))
    return dict(corner=corner, idx_x=ix % SPACING_X, idx_y=iy % SPACING_Y,
                frac_x=(north - ix * spacing) / spacing, frac_y=(east - iy * spacing) / spacing)


def bitnum(x, y):
    return y // MAVLINK_SIZE + MUL_Y * (x // MAVLINK_SIZE)


class Grid:
    def __init__(self, corner, now):
        self.corner = corner
        self.bitmap = 0
        self.height = [[0] * SIZE_Y for _ in range(SIZE_X)]
        self.state = DISKWAIT
        self.last_access = now


class TerrainDb:
    def __init__(self, vehicle, emit):
        self.vehicle = vehicle
        self.emit = emit
        self.cache = []
        self.disk = {}
        self.last_request = None
        self.next_update = 0.0
        self.next_stream = 0.0
        self.mission_key = None
        self.next_mission = 0
        self.next_pos = 0
        self.data_received = 0
        self.requests_sent = 0

    # ---- parameters and the vehicle
    def enabled(self):
        return float(self.vehicle.params.get("TERRAIN_ENABLE", 1.0)) == 1.0

    def spacing(self):
        return max(1, int(self.vehicle.params.get("TERRAIN_SPACING", 100.0)))

    def home(self):
        h = self.vehicle.home
        return h["x"], h["y"]

    def position(self):
        flight = getattr(self.vehicle, "flight", None)
        if flight is not None:
            lat, lon = flight.latlon()
            return int(round(lat * 1e7)), int(round(lon * 1e7))
        return self.home()

    # ---- the cache
    def find_grid(self, info, now):
        for g in self.cache:
            if g.corner == info["corner"]:
                g.last_access = now
                return g
        g = Grid(info["corner"], now)
        if len(self.cache) < CACHE_SIZE:
            self.cache.append(g)
        else:
            oldest = min(range(len(self.cache)), key=lambda i: self.cache[i].last_access)
            self.cache[oldest] = g
        return g

    def disk_io(self):
        s = self.spacing()
        for g in self.cache:
            if g.state == DIRTY:
                self.disk[(g.corner, s)] = (g.bitmap, [row[:] for row in g.height])
                g.state = VALID
                self.vehicle.dirty = True
                return
        for g in self.cache:
            if g.state == DISKWAIT:
                stored = self.disk.get((g.corner, s))
                if stored is not None:
                    g.bitmap, rows = stored
                    g.height = [row[:] for row in rows]
                g.state = VALID
                return

    def height_amsl(self, at, now):
        """The ground the vehicle knows at `at` (degrees x 1e7), or None."""
        info = grid_info(at[0], at[1], self.spacing())
        g = self.find_grid(info, now)
        x, y = info["idx_x"], info["idx_y"]
        for dx, dy in ((0, 0), (0, 1), (1, 0), (1, 1)):
            if not g.bitmap & (1 << bitnum(x + dx, y + dy)):
                return None
        h = g.height
        fx, fy = info["frac_x"], info["frac_y"]
        a1 = (1 - fx) * h[x][y] + fx * h[x + 1][y]
        a2 = (1 - fx) * h[x][y + 1] + fx * h[x + 1][y + 1]
        return (1 - fy) * a1 + fy * a2

    def statistics(self):
        pending = loaded = 0
        for g in self.cache:
            if g.state == DISKWAIT:
                pending += 56
                continue
            if g.state == DIRTY:
                pending += 1
            n = bin(g.bitmap & MASK).count("1")
            pending += 56 - n
            loaded += n
        return pending, loaded

    # ---- messages
    def report(self, at, now, current_amsl=None):
        home_h = self.height_amsl(self.home(), now)
        here = self.height_amsl(at, now)
        spacing, height = (self.spacing(), here) if home_h is not None and here is not None else (0, 0.0)
        current = 0.0
        if spacing and current_amsl is not None:
            current = current_amsl - height
        pending, loaded = self.statistics()
        self.emit(mavlink.MAVLink_terrain_report_message(at[0], at[1], spacing, float(height), float(current),
                                                         pending, loaded))

    def request_missing(self, g, now):
        if g.state == DISKWAIT or g.bitmap & MASK == MASK:
            return False
        self.emit(mavlink.MAVLink_terrain_request_message(g.corner[0], g.corner[1], self.spacing(),
                                                          MASK & ~g.bitmap))
        self.last_request = now
        self.requests_sent += 1
        return True

    def send_request(self, now):
        self.disk_io()
        pos = self.position()
        flight = getattr(self.vehicle, "flight", None)
        amsl = flight.amsl() if flight is not None else None
        self.report(pos, now, amsl)
        if self.last_request is not None and now - self.last_request < 2.0:
            return
        s = self.spacing()
        info = grid_info(pos[0], pos[1], s)
        if self.request_missing(self.find_grid(info, now), now):
            return
        for x in (-1, 0, 1):
            for y in (-1, 0, 1):
                at = offset(pos, x * SIZE_X * 0.7 * s, y * SIZE_Y * 0.7 * s)
                if self.request_missing(self.find_grid(grid_info(at[0], at[1], s), now), now):
                    return
        for g in list(self.cache):
            if g.state >= VALID and self.request_missing(g, now):
                return

    def mission_waypoints(self):
        out = []
        for it in self.vehicle.stores[0]:
            if it["command"] in (16, 82) and (it["x"] or it["y"]):
                out.append((it["x"], it["y"]))
        return out

    def update(self, now):
        self.disk_io()
        self.height_amsl(self.home(), now)
        self.height_amsl(self.position(), now)
        wps = self.mission_waypoints()
        key = (tuple(wps), self.spacing())
        if key != self.mission_key:
            self.mission_key = key
            self.next_mission, self.next_pos = 0, 0
        if self.statistics()[0]:
            return
        s = self.spacing()
        for _ in range(20):
            if self.next_mission >= len(wps):
                return
            wp = wps[self.next_mission]
            at = wp
            if self.next_pos != 4:
                b = math.radians(45 + 90 * self.next_pos)
                at = offset(wp, math.cos(b) * s * 10, math.sin(b) * s * 10)
            if self.height_amsl(at, now) is None:
                return
            self.next_pos += 1
            if self.next_pos == 5:
                self.next_mission += 1
                self.next_pos = 0

    def handle(self, msg, now):
        """True when `msg` was a terrain message."""
        t = msg.get_type()
        if t not in ("TERRAIN_DATA", "TERRAIN_CHECK"):
            return False
        if not self.enabled():
            return True
        if t == "TERRAIN_CHECK":
            self.report((msg.lat, msg.lon), now)
            return True
        if msg.grid_spacing != self.spacing() or msg.gridbit >= 56:
            return True
        for g in self.cache:
            if g.corner == (msg.lat, msg.lon):
                x0 = (msg.gridbit // MUL_Y) * MAVLINK_SIZE
                y0 = (msg.gridbit % MUL_Y) * MAVLINK_SIZE
                for x in range(MAVLINK_SIZE):
                    for y in range(MAVLINK_SIZE):
                        g.height[x0 + x][y0 + y] = msg.data[x * MAVLINK_SIZE + y]
                g.bitmap |= 1 << msg.gridbit
                g.state = DIRTY
                self.data_received += 1
                self.vehicle.dirty = True  # the store file shows it
                break
        return True

    def tick(self, now):
        if not self.enabled():
            return
        if now >= self.next_update:
            self.next_update = now + 1.0
            self.update(now)
        if now >= self.next_stream:
            self.next_stream = now + 0.5
            self.send_request(now)

    def next_deadline(self):
        if not self.enabled():
            return None
        return min(self.next_update, self.next_stream)


# ---------------------------------------------------------------- the true ground

def hills(lat0, lon0):
    """Gentle hills around (lat0, lon0): 20 m +- 12 m, crests 400 and 600 m apart (metres AMSL)."""
    def ground(lat, lon):
        north = (lat - lat0) * 111320.0
        east = (lon - lon0) * 111320.0 * math.cos(math.radians(lat0))
        return 20.0 + 8.0 * math.sin(north / 400.0 * 2 * math.pi) + 4.0 * math.cos(east / 600.0 * 2 * math.pi)
    return ground


def ground_model(text):
    """--ground hills:LAT,LON -> a function (lat, lon) -> metres AMSL."""
    name, _, rest = text.partition(":")
    if name == "hills":
        lat0, lon0 = (float(v) for v in rest.split(","))
        return hills(lat0, lon0)
    raise ValueError(f"--ground: unknown model {name} (hills:LAT,LON)")
