"""Mission files for the end-to-end tests: small missions per pump method, QGC
.plan files with fence and rally points, and item-for-item comparison with
what the mock autopilot stored."""

from __future__ import annotations

import json
import math
import struct

from mavproxy_like_upload import INT_UNSET, read_waypoints, write_waypoints

__all__ = ["INT_UNSET", "read_waypoints", "write_waypoints", "row", "pump_row", "spray_mission",
           "waypoint_mission", "fence_rows", "rally_rows", "write_plan", "plan_fence_and_rally",
           "assert_same_items", "item_differences", "same_value"]

LAT0, LON0 = 519873000, 56637000  # degrees x 1e7
PUMP_COMMANDS = {"servo": 183, "relay": 181, "sprayer": 216, "actuator": 187}
NAN = float("nan")


def row(command, frame=3, p=(0.0, 0.0, 0.0, 0.0), x=0, y=0, z=0.0, current=0):
    return {"seq": 0, "current": current, "frame": frame, "command": command,
            "param1": p[0], "param2": p[1], "param3": p[2], "param4": p[3],
            "x": x, "y": y, "z": z, "autocontinue": 1}


def pump_row(method, on):
    if method == "servo":
        return row(183, frame=2, p=(9, 1900 if on else 1100, 0, 0))
    if method == "relay":
        return row(181, frame=2, p=(0, 1 if on else 0, 0, 0))
    if method == "sprayer":
        return row(216, frame=2, p=(1 if on else 0, 0, 0, 0))
    if method == "actuator":  # PX4: actuator 1 of set 0, others unchanged
        return row(187, frame=2, p=(1.0 if on else -1.0, NAN, NAN, NAN), x=INT_UNSET, y=INT_UNSET, z=0.0)
    raise ValueError(method)


def spray_mission(method: str, stops: int, alt: float = 5.0) -> list[dict]:
    """Home, take-off, speed, then per stop: waypoint (hover), pump on, loiter, pump off; RTL."""
    rows = [row(16, frame=0, x=LAT0, y=LON0, z=0.0, current=1),
            row(22, frame=3, x=LAT0, y=LON0, z=alt),
            row(178, frame=2, p=(1, 5.0, -1, 0))]
    for i in range(stops):
        x, y = LAT0 + 450 * (i + 1), LON0 + 310 * ((i * 7) % 11)
        rows.append(row(16, frame=3, p=(2.0, 0, 0, 0), x=x, y=y, z=alt))
        rows.append(pump_row(method, True))
        rows.append(row(19, frame=3, p=(2.0, 0, 0, 0), x=x, y=y, z=alt))
        rows.append(pump_row(method, False))
    rows.append(row(20, frame=2))
    for i, r in enumerate(rows):
        r["seq"] = i
    return rows


def waypoint_mission(n: int, alt: float = 10.0) -> list[dict]:
    """Home then n plain waypoints (for size and speed)."""
    rows = [row(16, frame=0, x=LAT0, y=LON0, z=0.0, current=1)]
    for i in range(1, n + 1):
        rows.append(row(16, frame=3, x=LAT0 + 37 * i, y=LON0 + 23 * (i % 50), z=alt))
    for i, r in enumerate(rows):
        r["seq"] = i
    return rows


def fence_rows() -> list[dict]:
    """A square inclusion polygon and one exclusion circle around an obstacle."""
    d = 3000
    corners = [(LAT0 - d, LON0 - d), (LAT0 - d, LON0 + 9 * d), (LAT0 + 9 * d, LON0 + 9 * d), (LAT0 + 9 * d, LON0 - d)]
    out = [row(5001, frame=0, p=(4, 0, 0, 0), x=a, y=b) for a, b in corners]
    out.append(row(5004, frame=0, p=(12.5, 0, 0, 0), x=LAT0 + 2000, y=LON0 + 2000))
    for i, r in enumerate(out):
        r["seq"] = i
    return out


def rally_rows() -> list[dict]:
    return [dict(row(5100, frame=3, x=LAT0 - 1000, y=LON0 - 1000, z=15.0), seq=0)]


def write_plan(path, mission_rows, fence=(), rally=(), firmware: int = 3):
    """A QGroundControl .plan (firmwareType 3 ArduPilot, 12 PX4) with the same items."""
    home = mission_rows[0]

    def p(v):
        return None if isinstance(v, float) and math.isnan(v) else v

    items = []
    for i, r in enumerate(mission_rows[1:], start=1):
        xs = [r["x"], r["y"]]
        if r["frame"] in (0, 3, 5, 6, 10, 11):
            xs = [None if v == INT_UNSET else v / 1e7 for v in xs]
        else:
            xs = [None if v == INT_UNSET else v for v in xs]
        items.append({"type": "SimpleItem", "autoContinue": bool(r["autocontinue"]), "command": r["command"],
                      "doJumpId": i, "frame": r["frame"],
                      "params": [p(r["param1"]), p(r["param2"]), p(r["param3"]), p(r["param4"]), xs[0], xs[1],
                                 p(r["z"])]})
    polygons, circles = [], []
    k = 0
    fence = list(fence)
    while k < len(fence):
        f = fence[k]
        if f["command"] in (5001, 5002):
            n = int(f["param1"])
            polygons.append({"inclusion": f["command"] == 5001, "version": 1,
                             "polygon": [[v["x"] / 1e7, v["y"] / 1e7] for v in fence[k:k + n]]})
            k += n
        else:
            circles.append({"circle": {"center": [f["x"] / 1e7, f["y"] / 1e7], "radius": f["param1"]},
                            "inclusion": f["command"] == 5003, "version": 1})
            k += 1
    plan = {
        "fileType": "Plan", "groundStation": "QGroundControl", "version": 1,
        "mission": {"version": 2, "firmwareType": firmware, "vehicleType": 2, "cruiseSpeed": 5,
                    "hoverSpeed": 5, "items": items,
                    "plannedHomePosition": [home["x"] / 1e7, home["y"] / 1e7, home["z"]]},
        "geoFence": {"version": 2, "polygons": polygons, "circles": circles},
        "rallyPoints": {"version": 2, "points": [[r["x"] / 1e7, r["y"] / 1e7, r["z"]] for r in rally]},
    }
    with open(path, "w") as f:
        json.dump(plan, f, indent=1)


def plan_fence_and_rally(path):
    """Fence and rally points of a .plan as (command, param1, x, y) / (x, y, z) tuples."""
    with open(path) as f:
        plan = json.load(f)
    fence = []
    gf = plan.get("geoFence", {})
    for poly in gf.get("polygons", []):
        cmd = 5001 if poly.get("inclusion", True) else 5002
        for lat, lon in poly["polygon"]:
            fence.append((cmd, len(poly["polygon"]), round(lat * 1e7), round(lon * 1e7)))
    for c in gf.get("circles", []):
        cmd = 5003 if c.get("inclusion", True) else 5004
        lat, lon = c["circle"]["center"]
        fence.append((cmd, c["circle"]["radius"], round(lat * 1e7), round(lon * 1e7)))
    rally = [(round(lat * 1e7), round(lon * 1e7), alt) for lat, lon, alt in plan.get("rallyPoints", {}).get("points", [])]
    return plan["mission"].get("firmwareType"), fence, rally


def f32(v: float) -> float:
    return struct.unpack("<f", struct.pack("<f", float(v)))[0]


def same_value(a: float, b: float) -> bool:
    if math.isnan(a) or math.isnan(b):
        return math.isnan(a) and math.isnan(b)
    return f32(a) == f32(b) or abs(a - b) <= 1e-6 * max(1.0, abs(a), abs(b))


def item_differences(got: dict, want: dict, keys=("frame", "command", "autocontinue", "x", "y",
                                                  "param1", "param2", "param3", "param4", "z")) -> list[str]:
    out = []
    for k in keys:
        g, w = got[k], want[k]
        if k in ("x", "y") and w == INT_UNSET and isinstance(g, float):
            # PX4 keeps a mission-frame x/y in a float: the file's "unset" must
            # be held as NaN (2147483648.0 would drive the actuator to its maximum)
            ok = math.isnan(g)
        else:
            ok = same_value(g, w) if isinstance(w, float) or isinstance(g, float) else g == w
        if not ok:
            out.append(f"{k}: vehicle {g!r}, file {w!r}")
    return out


def assert_same_items(got: list[dict], want: list[dict], what: str = "items", keys=None):
    """Item for item; a readable diff naming the first rows that differ."""
    assert len(got) == len(want), f"{what}: vehicle holds {len(got)}, file has {len(want)}"
    bad = []
    for i, (g, w) in enumerate(zip(got, want)):
        d = item_differences(g, w) if keys is None else item_differences(g, w, keys)
        if d:
            bad.append(f"{what} row {i} (command {w['command']}): " + "; ".join(d))
    assert not bad, "\n".join(bad[:10])
