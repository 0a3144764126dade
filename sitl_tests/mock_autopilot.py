#!/usr/bin/env python3
"""A mock autopilot speaking the MAVLink mission protocol, like ArduPilot or PX4.

It is the vehicle side of the mission, fence and rally protocol (upload,
download, clear), sends HEARTBEAT at 1 Hz, answers PARAM_REQUEST_READ from a
table, and can break the link on purpose (loss, duplicates, delay, jitter,
reordering, an error ack, silence, a corrupted item).

Behaviour follows the real firmware:
ArduPilot (libraries/GCS_MAVLink/MissionItemProtocol.cpp, AP_Mission.cpp):
  asks with MISSION_REQUEST; re-requests after 1 s without an item; cancels
  (MISSION_ACK OPERATION_CANCELLED) after 8 s without an accepted item; stores
  items as they come (truncates to the new count first: not atomic); keeps its
  own home at seq 0; an item that is not the requested one gets
  INVALID_SEQUENCE and the transfer goes on; NO_SPACE over its capacity, and
  while booting ("Only 0 items are supported"); items sent when no upload is
  under way are ignored; download requests are answered at any time (DENIED
  while an upload is under way); read-back normalises items like Copter.
PX4 (src/modules/mavlink/mavlink_mission.cpp):
  asks with MISSION_REQUEST_INT; re-requests 250 ms after its last request;
  gives up (silently, back to idle) after 5 s without a message; stores
  atomically (only a complete upload replaces the old one); no home item;
  ignores an item that is not the expected one; rejects DO_SET_SERVO,
  DO_SET_RELAY, DO_SPRAYER with UNSUPPORTED; a repeated last item after the
  final ack gets the ack again; a download request that is neither the
  expected nor the previous item aborts the download with MISSION_ACK ERROR.
  PX4 keeps x/y of a MAV_FRAME_MISSION item (DO_SET_ACTUATOR's actuators 5
  and 6) in a float: a MISSION_ITEM_INT's INT32_MAX is stored as 2.1e9, a
  float MISSION_ITEM's NaN as NaN (it takes MISSION_ITEM in reply to its
  MISSION_REQUEST_INT). Read back with MISSION_REQUEST_INT it returns what
  format_mavlink_mission_item makes of the stored item: frames 0/3 as 5/6,
  NAV_WAYPOINT param3 0 and param4 wrapped into [0, 360), NAV_LOITER_TIME
  param2/param4 as 0/1, NAV_TAKEOFF params 1-3 0, NAV_LAND params 1 and 3 0,
  mission-frame x/y rounded, NaN or out of range as INT32_MIN.
ArduPilot after MISSION_CLEAR_ALL of the mission holds nothing, not even its
home (a real Copter then returns count 0) until a mission comes again.
MAV_CMD_REQUEST_MESSAGE for HOME_POSITION / GLOBAL_POSITION_INT is answered
with the --home position (--no-home-position: HOME_POSITION is refused).

Transports (127.0.0.1 only): --udp 127.0.0.1:PORT (answers the last sender),
--tcp 127.0.0.1:PORT (one client at a time; a new one replaces the old),
--serial-pty (creates a pseudo-terminal and prints its path). Port 0 lets the
OS choose. One JSON line on stdout says where it listens:
  {"ready": true, "transport": "udp", "port": 40123, "url": "udpout:127.0.0.1:40123", ...}

--tlog FILE records every message as the vehicle saw it (received after the
uplink loss, sent before the downlink loss), in pymavlink's tlog format:
8-byte big-endian microseconds since the epoch, then the raw packet.
--store FILE holds what the vehicle stores, as JSON (see `store_json`),
rewritten atomically when a transfer ends or a type is cleared, at most every
200 ms while items come in, and at exit.
"""

from __future__ import annotations

import argparse
import heapq
import json
import math
import os
import random
import selectors
import signal
import socket
import struct
import sys
import time
import tty

os.environ.setdefault("MAVLINK20", "1")
from pymavlink.dialects.v10 import common as mavlink_v1  # noqa: E402
from pymavlink.dialects.v20 import common as mavlink  # noqa: E402
from pymavlink.generator.mavcrc import x25crc  # noqa: E402

import mock_flight  # noqa: E402  (--fly: arming, modes, the flight, a second link)
import mock_terrain  # noqa: E402  (ArduPilot's terrain database)

MT_MISSION, MT_FENCE, MT_RALLY, MT_ALL = 0, 1, 2, 255
TYPE_NAMES = {MT_MISSION: "mission", MT_FENCE: "fence", MT_RALLY: "rally"}

ACCEPTED = mavlink.MAV_MISSION_ACCEPTED
ERROR = mavlink.MAV_MISSION_ERROR
UNSUPPORTED = mavlink.MAV_MISSION_UNSUPPORTED
NO_SPACE = mavlink.MAV_MISSION_NO_SPACE
INVALID_SEQUENCE = mavlink.MAV_MISSION_INVALID_SEQUENCE
DENIED = mavlink.MAV_MISSION_DENIED
CANCELLED = mavlink.MAV_MISSION_OPERATION_CANCELLED

GLOBAL_FRAMES = {0, 3, 5, 6, 10, 11}
# MISSION_ITEM carries no *_INT frames: the int frames map to their float twins.
INT_TO_FLOAT_FRAME = {5: 0, 6: 3, 11: 10}

CMD_NAV_WAYPOINT = 16
CMD_NAV_LOITER_TIME = 19
CMD_NAV_RTL = 20
CMD_NAV_LAND = 21
CMD_NAV_TAKEOFF = 22
CMD_NAV_LAST = 95
CMD_DO_CHANGE_SPEED = 178
CMD_DO_SET_RELAY = 181
CMD_DO_SET_SERVO = 183
CMD_DO_SET_ACTUATOR = 187
CMD_DO_SPRAYER = 216
PX4_UNSUPPORTED = {CMD_DO_SET_SERVO, CMD_DO_SET_RELAY, CMD_DO_SPRAYER}

ITEM_KEYS = ("seq", "frame", "command", "current", "autocontinue",
             "param1", "param2", "param3", "param4", "x", "y", "z")

PERSONALITIES = {
    "ardupilot": dict(autopilot=mavlink.MAV_AUTOPILOT_ARDUPILOTMEGA, retry_ms=1000,
                      timeout_ms=8000, capacity=700, fence_capacity=84, rally_capacity=10),
    "px4": dict(autopilot=mavlink.MAV_AUTOPILOT_PX4, retry_ms=250,
                timeout_ms=5000, capacity=500, fence_capacity=64, rally_capacity=8),
}

def default_params(personality: str) -> dict:
    """The parameters a freshly set-up vehicle of each kind has (the ones sprayplan reads).

    ArduPilot Copter 4.5: SERVO1..32_FUNCTION (1-4 motors 33-36, the rest 0),
    RELAY1..6_FUNCTION 0, the sprayer library disabled. PX4 on a Pixhawk with
    8 MAIN and 8 AUX outputs: PWM_MAIN_FUNC1-4 motors 101-104, the rest 0.
    --params and --param override or add to these.
    """
    if personality == "px4":
        t = {f"PWM_MAIN_FUNC{n}": float(100 + n if n <= 4 else 0) for n in range(1, 9)}
        t.update({f"PWM_AUX_FUNC{n}": 0.0 for n in range(1, 9)})
        t.update({"MIS_TAKEOFF_ALT": 2.5, "MPC_XY_CRUISE": 5.0, "NAV_ACC_RAD": 2.0})
        return t
    t = {f"SERVO{n}_FUNCTION": float(32 + n if n <= 4 else 0) for n in range(1, 33)}
    t.update({f"RELAY{n}_FUNCTION": 0.0 for n in range(1, 7)})
    t.update({"SPRAY_ENABLE": 0.0, "SPRAY_PUMP_MIN": 0.0, "SPRAY_SPEED_MIN": 100.0, "SPRAY_PUMP_RATE": 10.0,
              "SPRAY_SPINNER": 1300.0, "WPNAV_RADIUS": 200.0, "WPNAV_SPEED": 1000.0})
    # terrain (AP_Terrain, Copter 4.5 defaults): data on, 100 m grid; waypoints
    # would use a downward rangefinder (WPNAV_RFND_USE 1), but none is fitted
    t.update({"TERRAIN_ENABLE": 1.0, "TERRAIN_SPACING": 100.0, "WPNAV_RFND_USE": 1.0,
              "RNGFND1_TYPE": 0.0, "RNGFND1_ORIENT": 25.0})
    return t


# Home the ArduPilot personality keeps at seq 0 (a field near Wageningen).
DEFAULT_HOME = (51.9873000, 5.6637000, 0.0)


def f32(v: float) -> float:
    """The value a float32 field really holds."""
    return struct.unpack("<f", struct.pack("<f", float(v)))[0]


def trunc_u(v: float, hi: int) -> float:
    """What a C cast of a float param to an unsigned field keeps."""
    if not math.isfinite(v) or v <= 0:
        return 0.0
    return float(min(int(v), hi))


def item_from_msg(msg) -> dict:
    """A stored item (MISSION_ITEM_INT layout) from MISSION_ITEM or MISSION_ITEM_INT."""
    def whole(v):  # a C cast: NaN and what does not fit give 0 here
        return int(round(v)) if math.isfinite(v) and abs(v) < 2 ** 31 else 0
    if msg.get_type() == "MISSION_ITEM_INT":
        x, y = int(msg.x), int(msg.y)
    elif msg.frame in GLOBAL_FRAMES:
        x, y = whole(msg.x * 1e7), whole(msg.y * 1e7)
    else:
        x, y = whole(msg.x), whole(msg.y)
    return {
        "seq": int(msg.seq), "frame": int(msg.frame), "command": int(msg.command),
        "current": int(msg.current), "autocontinue": int(msg.autocontinue),
        "param1": f32(msg.param1), "param2": f32(msg.param2),
        "param3": f32(msg.param3), "param4": f32(msg.param4),
        "x": x, "y": y, "z": f32(msg.z),
    }


INT32_MIN = -2 ** 31


def px4_float_xy(v) -> float:
    """What PX4 keeps of a mission-frame x/y: a float32 (NaN survives)."""
    return f32(v)


def px4_int_xy(v: float) -> int:
    """PX4's read-back of a float x/y into MISSION_ITEM_INT: round(), and what
    does not fit an int32 (NaN, 2147483648.0) as INT32_MIN (the C cast on x86)."""
    if not math.isfinite(v):
        return INT32_MIN
    r = round(v)
    return r if -2 ** 31 <= r < 2 ** 31 else INT32_MIN


def wrap360(v: float) -> float:
    if not math.isfinite(v):
        return math.nan
    w = f32(math.fmod(math.fmod(v, 360.0) + 360.0, 360.0))
    return 0.0 if w >= 360.0 else w


def px4_readback(item: dict) -> dict:
    """What PX4 (format_mavlink_mission_item) returns for a stored item when
    asked with MISSION_REQUEST_INT."""
    out = dict(item)
    out["current"] = 0
    fr = item["frame"]
    out["frame"] = {0: 5, 3: 6}.get(fr, fr)
    p = [item["param1"], item["param2"], item["param3"], item["param4"]]
    if fr == 2:
        out["x"], out["y"] = px4_int_xy(item["x"]), px4_int_xy(item["y"])
    elif out["frame"] in (5, 6):
        cmd = item["command"]
        flag = lambda v: 1.0 if v > 0 else 0.0  # noqa: E731 (NaN > 0 is False)
        if cmd == CMD_NAV_WAYPOINT:
            p = [p[0], p[1], 0.0, wrap360(p[3])]
        elif cmd == CMD_NAV_LOITER_TIME:
            p = [p[0], flag(p[1]), p[2], flag(p[3])]
        elif cmd == CMD_NAV_TAKEOFF:
            p = [0.0, 0.0, 0.0, wrap360(p[3])]
        elif cmd == CMD_NAV_LAND:
            p = [0.0, p[1], 0.0, wrap360(p[3])]
    out["param1"], out["param2"], out["param3"], out["param4"] = (f32(v) for v in p)
    return out


def px4_item_from_msg(msg) -> dict:
    """What PX4 stores of a received item: a mission-frame item's x/y as float32."""
    if msg.frame != 2:
        return item_from_msg(msg)
    item = item_from_msg_xy(msg, 0, 0)
    item["x"], item["y"] = px4_float_xy(float(msg.x)), px4_float_xy(float(msg.y))
    return item


def item_from_msg_xy(msg, x, y) -> dict:
    return {
        "seq": int(msg.seq), "frame": int(msg.frame), "command": int(msg.command),
        "current": int(msg.current), "autocontinue": int(msg.autocontinue),
        "param1": f32(msg.param1), "param2": f32(msg.param2),
        "param3": f32(msg.param3), "param4": f32(msg.param4),
        "x": x, "y": y, "z": f32(msg.z),
    }


def ardupilot_readback(item: dict) -> dict:
    """What a real ArduPilot Copter returns for a mission item it stored.

    Frames 6 -> 3, 5 -> 0, 11 -> 10; DO/CONDITION items come back in frame 0
    with x = y = z = 0 and only the params they use; NAV_WAYPOINT keeps only
    param1 (hold, whole seconds); NAV_LOITER_TIME param1 whole seconds and
    param3 a direction (-1 if negative, else 1); NAV_TAKEOFF and NAV_LAND keep
    param1 (whole); RTL none; autocontinue is 1 and current 0.
    """
    out = dict(item)
    out["autocontinue"] = 1
    out["current"] = 0
    cmd = item["command"]
    p = [item["param1"], item["param2"], item["param3"], item["param4"]]
    if cmd <= CMD_NAV_LAST:
        out["frame"] = {6: 3, 5: 0, 11: 10}.get(item["frame"], item["frame"])
        if cmd == CMD_NAV_WAYPOINT:
            p = [trunc_u(p[0], 65535), 0.0, 0.0, 0.0]
        elif cmd == CMD_NAV_LOITER_TIME:
            p = [trunc_u(p[0], 65535), 0.0, -1.0 if p[2] < 0 else 1.0, 0.0]
        elif cmd in (CMD_NAV_TAKEOFF, CMD_NAV_LAND):
            p = [trunc_u(p[0], 65535), 0.0, 0.0, 0.0]
        elif cmd == CMD_NAV_RTL:
            p = [0.0, 0.0, 0.0, 0.0]
    else:
        out["frame"] = 0
        out["x"], out["y"], out["z"] = 0, 0, 0.0
        if cmd == CMD_DO_CHANGE_SPEED:
            p = [trunc_u(p[0], 255), p[1], p[2], 0.0]
        elif cmd == CMD_DO_SET_SERVO:
            p = [trunc_u(p[0], 255), trunc_u(p[1], 65535), 0.0, 0.0]
        elif cmd == CMD_DO_SET_RELAY:
            p = [trunc_u(p[0], 255), trunc_u(p[1], 255), 0.0, 0.0]
        elif cmd == CMD_DO_SPRAYER:
            p = [trunc_u(p[0], 65535), 0.0, 0.0, 0.0]
    out["param1"], out["param2"], out["param3"], out["param4"] = (f32(v) for v in p)
    return out


def pack_v1(msg, mav) -> bytes:
    """A MAVLink 1 packet as a v1-only autopilot sends it: no extension fields.

    (pymavlink's force_mavlink1 keeps the extensions in the payload.)
    """
    raw = msg.pack(mav, force_mavlink1=True)
    cls = mavlink_v1.mavlink_map.get(msg.get_msgId())
    base = cls.unpacker.size if cls is not None else raw[1]
    if base >= raw[1]:
        return raw
    body = bytearray(raw[:6 + base])
    body[1] = base
    crc = x25crc(bytes(body[1:]))
    crc.accumulate(struct.pack("B", msg.crc_extra))
    return bytes(body) + struct.pack("<H", crc.crc)


def parse_result(text: str) -> int:
    """A MAV_MISSION_RESULT from a number or a name (ERROR, MAV_MISSION_DENIED...)."""
    if text.isdigit():
        return int(text)
    name = text.upper()
    if not name.startswith("MAV_MISSION_"):
        name = "MAV_MISSION_" + name
    value = getattr(mavlink, name, None)
    if not isinstance(value, int):
        raise argparse.ArgumentTypeError(f"unknown MAV_MISSION_RESULT {text}")
    return value


def parse_param(text: str):
    name, sep, value = text.partition("=")
    if not sep or not name:
        raise argparse.ArgumentTypeError(f"--param wants NAME=VALUE, got {text}")
    try:
        return name, float(value)
    except ValueError:
        raise argparse.ArgumentTypeError(f"--param {name}: {value} is not a number") from None


# ---------------------------------------------------------------- transports

class UdpTransport:
    kind = "udp"

    def __init__(self, host: str, port: int):
        self.sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.sock.bind((host, port))
        self.sock.setblocking(False)
        self.peer = None
        self.new_peer = False
        self.port = self.sock.getsockname()[1]

    def ready_info(self):
        return {"transport": "udp", "port": self.port, "url": f"udpout:127.0.0.1:{self.port}"}

    def register(self, sel):
        sel.register(self.sock, selectors.EVENT_READ, self.on_readable)

    def on_readable(self, sel):
        out = []
        while True:
            try:
                data, addr = self.sock.recvfrom(65535)
            except (BlockingIOError, InterruptedError):
                break
            except OSError:
                break
            if addr != self.peer:
                self.new_peer = True  # greet a new GCS with a heartbeat at once
            self.peer = addr
            out.append(data)
        return b"".join(out)

    def write(self, data: bytes):
        if self.peer is None:
            return
        try:
            self.sock.sendto(data, self.peer)
        except OSError:
            pass

    def close(self):
        self.sock.close()


class TcpTransport:
    kind = "tcp"

    def __init__(self, host: str, port: int):
        self.lsock = socket.socket(socket.AF_INET, socket.SOCK_STREAM)
        self.lsock.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
        self.lsock.bind((host, port))
        self.lsock.listen(4)
        self.lsock.setblocking(False)
        self.port = self.lsock.getsockname()[1]
        self.conn = None
        self.sel = None
        self.new_peer = False

    def ready_info(self):
        return {"transport": "tcp", "port": self.port, "url": f"tcpout:127.0.0.1:{self.port}"}

    def register(self, sel):
        self.sel = sel
        sel.register(self.lsock, selectors.EVENT_READ, self.on_accept)

    def on_accept(self, sel):
        try:
            conn, _ = self.lsock.accept()
        except OSError:
            return b""
        self.drop_conn()
        conn.setblocking(False)
        conn.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)
        self.conn = conn
        self.new_peer = True
        sel.register(conn, selectors.EVENT_READ, self.on_readable)
        return b""

    def drop_conn(self):
        if self.conn is not None:
            try:
                self.sel.unregister(self.conn)
            except (KeyError, ValueError):
                pass
            self.conn.close()
            self.conn = None

    def on_readable(self, sel):
        try:
            data = self.conn.recv(65535)
        except (BlockingIOError, InterruptedError):
            return b""
        except OSError:
            data = b""
        if not data:
            self.drop_conn()
        return data

    def write(self, data: bytes):
        if self.conn is None:
            return
        try:
            self.conn.sendall(data)
        except (BlockingIOError, InterruptedError):
            pass  # a full socket buffer: the packet is lost, as on a radio
        except OSError:
            self.drop_conn()

    def close(self):
        self.drop_conn()
        self.lsock.close()


class PtyTransport:
    kind = "serial"

    def __init__(self):
        self.master, self.slave = os.openpty()
        tty.setraw(self.slave)
        tty.setraw(self.master)
        os.set_blocking(self.master, False)
        self.path = os.ttyname(self.slave)

    def ready_info(self):
        return {"transport": "serial", "path": self.path, "url": f"serial:{self.path}:57600"}

    def register(self, sel):
        sel.register(self.master, selectors.EVENT_READ, self.on_readable)

    def on_readable(self, sel):
        try:
            return os.read(self.master, 65535)
        except (BlockingIOError, InterruptedError):
            return b""
        except OSError:
            return b""

    def write(self, data: bytes):
        try:
            os.write(self.master, data)
        except (BlockingIOError, InterruptedError, OSError):
            pass  # nobody reads the other end, or its buffer is full: lost

    def close(self):
        os.close(self.master)
        os.close(self.slave)


# ---------------------------------------------------------------- the vehicle

class Upload:
    """One upload under way."""

    def __init__(self, mtype, count, partner, now):
        self.mtype = mtype
        self.count = count
        self.partner = partner  # (sysid, compid)
        self.seq = 0  # the item asked for
        self.items = []  # received items (PX4: the staging buffer)
        self.last_request = now
        self.last_recv = now


class Download:
    """PX4's download state (ArduPilot's downloads are stateless)."""

    def __init__(self, mtype, count, partner, now):
        self.mtype = mtype
        self.count = count
        self.partner = partner
        self.seq = 0  # the next request expected
        self.last_recv = now


class Vehicle:
    def __init__(self, args, emit, log):
        self.args = args
        self.emit = emit  # emit(msg): queue a message for the GCS
        self.log = log
        self.px4 = args.personality == "px4"
        pers = PERSONALITIES[args.personality]
        self.autopilot = pers["autopilot"]
        self.retry_s = (args.retry_ms or pers["retry_ms"]) / 1000.0
        self.timeout_s = (args.timeout_ms or pers["timeout_ms"]) / 1000.0
        self.capacity = {
            MT_MISSION: args.capacity or pers["capacity"],
            MT_FENCE: args.fence_capacity or pers["fence_capacity"],
            MT_RALLY: args.rally_capacity or pers["rally_capacity"],
        }
        self.stores = {MT_MISSION: [], MT_FENCE: [], MT_RALLY: []}
        self.home = {
            "seq": 0, "frame": 0, "command": CMD_NAV_WAYPOINT, "current": 0,
            "autocontinue": 1, "param1": 0.0, "param2": 0.0, "param3": 0.0, "param4": 0.0,
            "x": int(round(args.home[0] * 1e7)), "y": int(round(args.home[1] * 1e7)),
            "z": f32(args.home[2]),
        }
        self.upload = None
        self.download = None
        self.px4_last_done = None  # (mtype, count, partner) of the last completed upload
        self.ap_cleared = False  # ArduPilot: mission cleared, not even home held
        self.params = dict(args.param_table)
        self.start = None
        self.silent = False
        self.silent_until = None
        self.items_received = 0  # mission items accepted, for the fault triggers
        self.dirty = False
        self.ops = []  # what happened, for the store file
        self.rebooted_at = None
        # ArduPilot's terrain database (TERRAIN_ENABLE): its traffic starts once
        # a terrain-frame mission is held or --ground is given (a real Copter
        # sends it whenever it knows its position; the other tests keep a quiet link)
        self.terrain = None if self.px4 else mock_terrain.TerrainDb(self, emit)
        self.terrain_on = args.ground is not None

    # ---- helpers
    def booting(self, now):
        ref = self.rebooted_at if self.rebooted_at is not None else self.start
        return now - ref < self.args.boot_s

    def ack(self, partner, result, mtype):
        self.emit(mavlink.MAVLink_mission_ack_message(partner[0], partner[1], result, mtype))

    def statustext(self, severity, text):
        self.emit(mavlink.MAVLink_statustext_message(severity, text.encode()[:50]))

    def request(self, up, now):
        if self.px4:
            msg = mavlink.MAVLink_mission_request_int_message(
                up.partner[0], up.partner[1], up.seq, up.mtype)
        else:
            msg = mavlink.MAVLink_mission_request_message(
                up.partner[0], up.partner[1], up.seq, up.mtype)
        up.last_request = now
        self.emit(msg)

    def readback(self, mtype):
        """The items a download returns, in order."""
        return [self.readback_item(mtype, i) for i in range(self.readback_count(mtype))]

    def readback_count(self, mtype):
        n = len(self.stores[mtype])
        if self.px4 or mtype != MT_MISSION:
            return n
        if n == 0 and self.ap_cleared:
            return 0  # a real Copter after MISSION_CLEAR_ALL: nothing, not even home
        return max(1, n)  # ArduPilot otherwise holds its home

    def readback_item(self, mtype, seq):
        items = self.stores[mtype]
        if self.px4 and mtype == MT_MISSION:
            return dict(px4_readback(items[seq]), seq=seq)
        if self.px4 or mtype != MT_MISSION:
            return dict(items[seq], seq=seq)
        if seq == 0:
            return dict(self.home)
        return dict(ardupilot_readback(items[seq]), seq=seq)

    def mark(self, now, what):
        self.dirty = True
        self.ops.append({"t": round(now - self.start, 3), "op": what})

    # ---- message handling
    def handle(self, msg, now):
        if self.silent:
            return
        t = msg.get_type()
        tgt = getattr(msg, "target_system", None)
        if tgt is not None and tgt not in (0, self.args.sysid):
            return
        partner = (msg.get_srcSystem(), msg.get_srcComponent())
        flight = getattr(self, "flight", None)
        if flight is not None and flight.handle(msg, partner, now):
            return
        if self.terrain is not None and self.terrain.handle(msg, now):
            self.terrain_on = True
            return
        handler = {
            "MISSION_COUNT": self.on_count,
            "MISSION_ITEM": self.on_item,
            "MISSION_ITEM_INT": self.on_item,
            "MISSION_REQUEST_LIST": self.on_request_list,
            "MISSION_REQUEST": self.on_request,
            "MISSION_REQUEST_INT": self.on_request,
            "MISSION_CLEAR_ALL": self.on_clear,
            "MISSION_ACK": self.on_ack,
            "PARAM_REQUEST_READ": self.on_param_read,
            "PARAM_REQUEST_LIST": self.on_param_list,
            "COMMAND_LONG": self.on_command_long,
        }.get(t)
        if handler is not None:
            handler(msg, partner, now)

    def on_count(self, msg, partner, now):
        mtype = getattr(msg, "mission_type", 0)
        if mtype not in TYPE_NAMES:
            self.ack(partner, mavlink.MAV_MISSION_INVALID if self.px4 else UNSUPPORTED, mtype)
            return
        if mtype != MT_MISSION and self.args.mavlink1 and not self.px4:
            self.statustext(mavlink.MAV_SEVERITY_WARNING, "Need mavlink2 for item transfer")
            self.ack(partner, UNSUPPORTED, mtype)
            return
        if self.px4:
            self.px4_count(msg, mtype, partner, now)
        else:
            self.ap_count(msg, mtype, partner, now)

    def ap_count(self, msg, mtype, partner, now):
        up = self.upload
        if up is not None:
            if partner != up.partner:
                self.ack(partner, DENIED, mtype)
                return
            self.upload = None  # the same GCS may restart
        cap = 0 if self.booting(now) else self.capacity[mtype]
        if msg.count > cap:
            self.ack(partner, NO_SPACE, mtype)
            self.statustext(mavlink.MAV_SEVERITY_WARNING, f"Only {cap} items are supported")
            return
        if mtype != MT_FENCE:
            # AP_Mission / AP_Rally truncate: the old items are cut to the new count, then
            # replaced as items come (the fence loader stages the whole fence instead)
            del self.stores[mtype][msg.count:]
            self.mark(now, f"truncate {TYPE_NAMES[mtype]} to {msg.count}")
        if msg.count == 0:
            self.stores[mtype] = []
            self.mark(now, f"clear {TYPE_NAMES[mtype]}")
            self.flush_store()
            self.ack(partner, ACCEPTED, mtype)
            return
        self.upload = Upload(mtype, msg.count, partner, now)
        self.request(self.upload, now)

    def px4_count(self, msg, mtype, partner, now):
        up = self.upload
        if self.download is not None:
            self.statustext(mavlink.MAV_SEVERITY_CRITICAL, "WPM: IGN MISSION_COUNT: Busy")
            self.ack(partner, ERROR, mtype)
            return
        if up is not None:
            up.last_recv = now
            if partner != up.partner:
                self.ack(partner, ERROR, mtype)
                return
            if up.seq == 0:
                self.request(up, now)  # our first request was lost: ask again
            else:
                self.statustext(mavlink.MAV_SEVERITY_CRITICAL, "WPM: REJ. CMD: Busy")
                self.ack(partner, ERROR, mtype)
            return
        if msg.count > self.capacity[mtype]:
            self.ack(partner, NO_SPACE, mtype)
            return
        if msg.count == 0:
            self.stores[mtype] = []
            self.mark(now, f"clear {TYPE_NAMES[mtype]}")
            self.flush_store()
            self.ack(partner, ACCEPTED, mtype)
            return
        self.px4_last_done = None
        self.upload = Upload(mtype, msg.count, partner, now)
        self.request(self.upload, now)

    def on_item(self, msg, partner, now):
        mtype = getattr(msg, "mission_type", 0)
        up = self.upload
        if self.px4:
            self.px4_item(msg, mtype, partner, now)
            return
        if up is None or mtype != up.mtype:
            return  # ArduPilot: no upload under way, the item is dropped
        if msg.seq != up.seq:
            self.ack(partner, INVALID_SEQUENCE, mtype)
            return
        if partner != up.partner:
            self.ack(partner, DENIED, mtype)
            return
        item = item_from_msg(msg)
        if self.fault_before_store(up, item, partner, now):
            return
        store = self.stores[mtype]
        if mtype == MT_FENCE:
            up.items.append(item)  # the fence loader checks the whole fence first
        elif item["seq"] < len(store):
            store[item["seq"]] = item
        else:
            store.append(item)
        up.last_recv = now
        up.seq += 1
        self.after_store(up, partner, now)
        if self.silent:
            return
        if up.seq >= up.count:
            if mtype == MT_FENCE:
                self.stores[mtype] = up.items
            self.upload = None
            self.mark(now, f"upload {TYPE_NAMES[mtype]} {up.count} accepted")
            self.flush_store()
            self.ack(partner, ACCEPTED, mtype)
        else:
            if mtype != MT_FENCE:
                self.dirty = True
            self.request(up, now)

    def px4_item(self, msg, mtype, partner, now):
        up = self.upload
        if up is None:
            last = self.px4_last_done
            if self.download is not None:
                self.statustext(mavlink.MAV_SEVERITY_CRITICAL, "IGN MISSION_ITEM: Busy")
                self.ack(partner, ERROR, mtype)
            elif last is not None and last[0] == mtype and last[1] == msg.seq + 1 and last[2] == partner:
                self.ack(partner, ACCEPTED, mtype)  # our final ack was lost
            else:
                self.statustext(mavlink.MAV_SEVERITY_CRITICAL, "IGN MISSION_ITEM: No transfer")
                self.ack(partner, ERROR, mtype)
            return
        if partner != up.partner:
            return
        if mtype != up.mtype:
            self.ack(partner, ERROR, mtype)
            return
        up.last_recv = now
        if msg.seq != up.seq:
            return  # PX4 ignores it; its timer asks again
        item = px4_item_from_msg(msg)
        if mtype == MT_MISSION and item["command"] in PX4_UNSUPPORTED:
            self.statustext(mavlink.MAV_SEVERITY_CRITICAL, "IGN MISSION_ITEM: Invalid item")
            self.upload = None
            self.mark(now, f"upload {TYPE_NAMES[mtype]} rejected item {msg.seq} unsupported")
            self.ack(partner, UNSUPPORTED, mtype)
            return
        if self.fault_before_store(up, item, partner, now):
            return
        up.items.append(item)
        up.seq += 1
        self.after_store(up, partner, now)
        if self.silent:
            return
        if up.seq >= up.count:
            self.stores[mtype] = up.items
            self.upload = None
            self.px4_last_done = (mtype, up.count, partner)
            self.mark(now, f"upload {TYPE_NAMES[mtype]} {up.count} accepted")
            self.flush_store()
            self.ack(partner, ACCEPTED, mtype)
        else:
            self.request(up, now)

    def fault_before_store(self, up, item, partner, now):
        """--error-ack-at and --corrupt-item; True when the transfer ended here."""
        a = self.args
        if up.mtype != MT_MISSION:
            return False
        if a.error_ack_at is not None and item["seq"] == a.error_ack_at:
            self.upload = None
            self.mark(now, f"error ack {a.error_ack} at item {item['seq']}")
            self.flush_store()
            self.ack(partner, a.error_ack, up.mtype)
            return True
        if a.corrupt_item is not None and item["seq"] == a.corrupt_item:
            if item["command"] <= CMD_NAV_LAST and item["x"] != 0:
                item["x"] += 100  # 1e-5 degree of latitude, about 1.1 m
            else:
                item["param1"] = f32(item["param1"] + 1.0)
            self.mark(now, f"corrupted item {item['seq']}")
        return False

    def after_store(self, up, partner, now):
        a = self.args
        if up.mtype == MT_MISSION:
            self.items_received += 1
        if a.silent_after is not None and up.mtype == MT_MISSION and item_seq(up) == a.silent_after:
            self.go_silent(now)

    def go_silent(self, now):
        self.silent = True
        self.upload = None
        self.download = None
        self.mark(now, "silent (reboot)")
        self.flush_store()
        if self.args.silent_for is not None:
            self.silent_until = now + self.args.silent_for

    def on_request_list(self, msg, partner, now):
        mtype = getattr(msg, "mission_type", 0)
        if mtype not in TYPE_NAMES:
            self.ack(partner, UNSUPPORTED, mtype)
            return
        count = self.readback_count(mtype)
        if self.px4:
            d = self.download
            if d is not None and d.seq == d.count:
                self.download = d = None  # all sent, the final ack was lost
            if self.upload is not None or (d is not None and (d.partner != partner or d.mtype != mtype)):
                self.statustext(mavlink.MAV_SEVERITY_INFO, "Mission download request ignored, already active")
                return
            self.download = Download(mtype, count, partner, now)
            self.dirty = True
        elif self.upload is not None and self.upload.mtype == mtype:
            self.ack(partner, DENIED, mtype)  # ArduPilot: that type is being uploaded
            return
        self.emit(mavlink.MAVLink_mission_count_message(partner[0], partner[1], count, mtype))

    def on_request(self, msg, partner, now):
        mtype = getattr(msg, "mission_type", 0)
        as_int = msg.get_type() == "MISSION_REQUEST_INT"
        if mtype not in TYPE_NAMES:
            self.ack(partner, UNSUPPORTED, mtype)
            return
        if self.px4:
            d = self.download
            if d is None or d.partner != partner:
                return  # silently ignored, as PX4 does
            if d.mtype != mtype:
                return
            d.last_recv = now
            if msg.seq == d.seq and d.seq < d.count:
                d.seq += 1
            elif msg.seq == d.seq - 1:
                pass  # asked again
            else:
                self.download = None
                self.dirty = True
                self.ack(partner, ERROR, mtype)
                self.statustext(mavlink.MAV_SEVERITY_CRITICAL, "WPM: REJ. CMD: Req. WP was unexpected")
                return
        elif self.upload is not None and self.upload.mtype == mtype:
            self.ack(partner, DENIED, mtype)
            return
        if msg.seq >= self.readback_count(mtype):
            if self.px4:
                self.download = None
                self.ack(partner, ERROR, mtype)
            else:
                self.ack(partner, INVALID_SEQUENCE, mtype)
            return
        it = self.readback_item(mtype, msg.seq)
        if self.px4 and not as_int and mtype == MT_MISSION:
            # float mode: the stored float x/y as they are (NaN stays NaN)
            raw = self.stores[mtype][msg.seq]
            it = dict(it, frame=raw["frame"])
            if raw["frame"] == 2:
                it = dict(it, x=raw["x"], y=raw["y"])
        if as_int:
            out = mavlink.MAVLink_mission_item_int_message(
                partner[0], partner[1], msg.seq, it["frame"], it["command"], it["current"],
                it["autocontinue"], it["param1"], it["param2"], it["param3"], it["param4"],
                it["x"], it["y"], it["z"], mtype)
        else:
            frame = it["frame"]
            if frame in GLOBAL_FRAMES:
                x, y = it["x"] / 1e7, it["y"] / 1e7
            else:
                x, y = float(it["x"]), float(it["y"])
            out = mavlink.MAVLink_mission_item_message(
                partner[0], partner[1], msg.seq, INT_TO_FLOAT_FRAME.get(frame, frame), it["command"],
                it["current"], it["autocontinue"], it["param1"], it["param2"], it["param3"],
                it["param4"], x, y, it["z"], mtype)
        self.emit(out)

    def on_ack(self, msg, partner, now):
        d = self.download
        if self.px4 and d is not None and d.partner == partner and d.mtype == getattr(msg, "mission_type", 0):
            self.download = None
            self.dirty = True
        elif self.px4 and self.upload is not None and msg.type == CANCELLED and partner == self.upload.partner:
            self.upload = None
            self.mark(now, "upload cancelled by the GCS")

    def on_clear(self, msg, partner, now):
        mtype = getattr(msg, "mission_type", 0)
        types = list(TYPE_NAMES) if mtype == MT_ALL else [mtype]
        if any(t not in TYPE_NAMES for t in types):
            self.ack(partner, UNSUPPORTED, mtype)
            return
        busy = self.upload is not None and (self.px4 or self.upload.mtype in types)
        if busy or (self.px4 and self.download is not None):
            if self.px4:
                self.statustext(mavlink.MAV_SEVERITY_CRITICAL, "WPM: IGN CLEAR CMD: Busy")
            else:
                self.ack(partner, ERROR, mtype)
            return
        for t in types:
            self.stores[t] = []
        if not self.px4 and MT_MISSION in types:
            self.ap_cleared = True
        self.mark(now, "clear " + ",".join(TYPE_NAMES[t] for t in types))
        self.flush_store()
        self.ack(partner, ACCEPTED, mtype)

    # ---- parameters
    def param_value(self, index):
        name = sorted(self.params)[index]
        value = self.params[name]
        is_int = float(value).is_integer()
        ptype = mavlink.MAV_PARAM_TYPE_INT32 if is_int else mavlink.MAV_PARAM_TYPE_REAL32
        if is_int and self.args.param_bytewise:
            wire = struct.unpack("<f", struct.pack("<i", int(value)))[0]
        else:
            wire = float(value)
        return mavlink.MAVLink_param_value_message(
            name.encode()[:16], wire, ptype, len(self.params), index)

    def on_param_read(self, msg, partner, now):
        names = sorted(self.params)
        pid = msg.param_id
        if isinstance(pid, bytes):
            pid = pid.decode(errors="replace")
        pid = pid.rstrip("\x00")
        if msg.param_index >= 0:
            if msg.param_index < len(names):
                self.emit(self.param_value(msg.param_index))
            return
        if pid in self.params:
            self.emit(self.param_value(names.index(pid)))
        # an unknown name gets no answer at all, like the real autopilots

    def on_param_list(self, msg, partner, now):
        for i in range(len(self.params)):
            self.emit(self.param_value(i))

    def on_command_long(self, msg, partner, now):
        cap = (mavlink.MAV_PROTOCOL_CAPABILITY_MISSION_INT | mavlink.MAV_PROTOCOL_CAPABILITY_MAVLINK2
               | mavlink.MAV_PROTOCOL_CAPABILITY_MISSION_FENCE | mavlink.MAV_PROTOCOL_CAPABILITY_MISSION_RALLY)
        if self.args.param_bytewise:
            cap |= mavlink.MAV_PROTOCOL_CAPABILITY_PARAM_ENCODE_BYTEWISE
        wants_version = msg.command == mavlink.MAV_CMD_REQUEST_AUTOPILOT_CAPABILITIES or (
            msg.command == mavlink.MAV_CMD_REQUEST_MESSAGE and int(msg.param1) == mavlink.MAVLINK_MSG_ID_AUTOPILOT_VERSION)
        if msg.command == mavlink.MAV_CMD_REQUEST_MESSAGE and int(msg.param1) in (
                mavlink.MAVLINK_MSG_ID_HOME_POSITION, mavlink.MAVLINK_MSG_ID_GLOBAL_POSITION_INT):
            self.send_position(int(msg.param1), partner)
            return
        result = mavlink.MAV_RESULT_ACCEPTED if wants_version else mavlink.MAV_RESULT_UNSUPPORTED
        self.emit(mavlink.MAVLink_command_ack_message(msg.command, result, 0, 0, partner[0], partner[1]))
        if wants_version:
            self.emit(mavlink.MAVLink_autopilot_version_message(
                cap, 0x04050000, 0, 0, 0, [0] * 8, [0] * 8, [0] * 8, 0, 0, 1, [0] * 18))

    def send_position(self, msg_id, partner):
        """HOME_POSITION or GLOBAL_POSITION_INT at --home, on the ground."""
        lat, lon, alt = self.args.home
        lat7, lon7, alt_mm = int(round(lat * 1e7)), int(round(lon * 1e7)), int(round(alt * 1000))
        cmd = mavlink.MAV_CMD_REQUEST_MESSAGE
        if msg_id == mavlink.MAVLINK_MSG_ID_HOME_POSITION:
            if self.args.no_home_position:
                self.emit(mavlink.MAVLink_command_ack_message(cmd, mavlink.MAV_RESULT_FAILED, 0, 0, *partner))
                return
            self.emit(mavlink.MAVLink_command_ack_message(cmd, mavlink.MAV_RESULT_ACCEPTED, 0, 0, *partner))
            self.emit(mavlink.MAVLink_home_position_message(
                lat7, lon7, alt_mm, 0.0, 0.0, 0.0, [1.0, 0.0, 0.0, 0.0], 0.0, 0.0, 0.0, 0))
        else:
            self.emit(mavlink.MAVLink_command_ack_message(cmd, mavlink.MAV_RESULT_ACCEPTED, 0, 0, *partner))
            self.emit(mavlink.MAVLink_global_position_int_message(0, lat7, lon7, alt_mm, 0, 0, 0, 0, 0))

    # ---- timers
    def terrain_active(self):
        if self.terrain is None or self.silent:
            return False
        if not self.terrain_on and any(it["frame"] in (10, 11) for it in self.stores[MT_MISSION]):
            self.terrain_on = True
        return self.terrain_on

    def tick(self, now):
        if self.terrain_active():
            self.terrain.tick(now)
        if self.silent:
            if self.silent_until is not None and now >= self.silent_until:
                self.silent = False
                self.silent_until = None
                self.rebooted_at = now
                self.mark(now, "rebooted")
            return
        up = self.upload
        if up is not None:
            if self.px4:
                if now - up.last_recv > self.timeout_s:
                    self.upload = None
                    self.statustext(mavlink.MAV_SEVERITY_CRITICAL, "Operation timeout")
                    self.mark(now, f"upload {TYPE_NAMES[up.mtype]} timed out at item {up.seq}")
                elif now - up.last_request > self.retry_s:
                    self.request(up, now)
            else:
                if now - up.last_recv > self.timeout_s:
                    self.upload = None  # fence: the staged items are dropped; mission, rally: kept
                    self.mark(now, f"upload {TYPE_NAMES[up.mtype]} cancelled at item {up.seq}")
                    self.flush_store()
                    self.ack(up.partner, CANCELLED, up.mtype)
                elif now - up.last_request > self.retry_s:
                    self.request(up, now)
        d = self.download
        if d is not None and now - d.last_recv > self.timeout_s:
            self.download = None
            self.dirty = True
            self.statustext(mavlink.MAV_SEVERITY_CRITICAL, "Operation timeout")

    def next_deadline(self, now):
        if self.silent:
            return self.silent_until
        times = []
        if self.terrain_active():
            t = self.terrain.next_deadline()
            if t is not None:
                times.append(t)
        up = self.upload
        if up is not None:
            times += [up.last_recv + self.timeout_s + 0.001, up.last_request + self.retry_s + 0.001]
        if self.download is not None:
            times.append(self.download.last_recv + self.timeout_s + 0.001)
        return min(times) if times else None

    def heartbeat(self, now):
        if self.silent or getattr(self, "flight", None) is not None:
            return None  # with --fly the flight sends heartbeats, per link
        status = mavlink.MAV_STATE_BOOT if self.booting(now) else mavlink.MAV_STATE_STANDBY
        return mavlink.MAVLink_heartbeat_message(
            mavlink.MAV_TYPE_QUADROTOR, self.autopilot,
            mavlink.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED, 0, status, 3)

    # ---- the store file
    def store_json(self):
        return {
            "personality": self.args.personality,
            "sysid": self.args.sysid,
            "home": self.home,
            "mission": self.stores[MT_MISSION],
            "fence": self.stores[MT_FENCE],
            "rally": self.stores[MT_RALLY],
            "readback": {TYPE_NAMES[t]: self.readback(t) for t in TYPE_NAMES},
            "ops": self.ops,
            # the transfer under way: "idle", "upload" or "download" (PX4 keeps a download open
            # until the GCS acks it or 5 s pass)
            "transfer": "upload" if self.upload is not None else "download" if self.download is not None else "idle",
            "terrain": None if self.terrain is None else {
                "spacing": self.terrain.spacing(), "requests_sent": self.terrain.requests_sent,
                "data_received": self.terrain.data_received,
                "pending": self.terrain.statistics()[0], "loaded": self.terrain.statistics()[1]},
        }

    def flush_store(self):
        self.dirty = False
        path = self.args.store
        if not path:
            return
        tmp = f"{path}.tmp{os.getpid()}"
        with open(tmp, "w") as f:
            json.dump(self.store_json(), f, indent=1)
        os.replace(tmp, path)


def item_seq(up):
    return up.seq - 1  # the item just stored


# ---------------------------------------------------------------- the link with faults

class Mock:
    def __init__(self, args):
        self.args = args
        self.mav = mavlink.MAVLink(None, srcSystem=args.sysid, srcComponent=args.compid)
        self.mav.robust_parsing = True
        self.decoy = mavlink.MAVLink(None, srcSystem=args.decoy_sysid or 0, srcComponent=1)
        self.parser = mavlink.MAVLink(None, srcSystem=0, srcComponent=0)
        self.parser.robust_parsing = True
        # one random stream per direction and message type: the faults a given
        # message meets do not depend on how many heartbeats went out before it
        self.rngs = {}
        self.queue = []  # (due, order, direction, payload)
        self.order = 0
        # unbuffered: a test may read the log while the mock runs
        self.tlog = open(args.tlog, "wb", buffering=0) if args.tlog else None
        self.vehicle = Vehicle(args, self.emit, self.log)
        self.flight = None
        self.running = True
        self.stats = {"rx": 0, "tx": 0, "lost_up": 0, "lost_down": 0, "dup": 0}
        self.now = time.monotonic()

    def log(self, text):
        if self.args.verbose:
            print(f"mock: {text}", file=sys.stderr, flush=True)

    def record(self, raw: bytes):
        if self.tlog is not None:
            self.tlog.write(struct.pack(">Q", int(time.time() * 1e6)) + raw)

    def rng(self, direction, msg):
        key = (direction, msg.get_msgId())
        r = self.rngs.get(key)
        if r is None:
            r = self.rngs[key] = random.Random(f"{self.args.seed}-{direction}-{key[1]}")
        return r

    def link_delay(self, rng):
        a = self.args
        d = a.delay_ms / 1000.0
        if a.jitter_ms:
            d += rng.uniform(0, a.jitter_ms / 1000.0)
        if a.reorder and rng.random() < a.reorder:
            d += (a.jitter_ms + 30) / 1000.0  # held back: later packets overtake it
        return d

    def schedule(self, due, direction, payload):
        self.order += 1
        heapq.heappush(self.queue, (due, self.order, direction, payload))

    def through_link(self, direction, msg, payload, loss, send):
        """One direction's faults: duplication, loss per copy, delay and jitter.
        `payload` goes to `send` now, or is scheduled when delayed or queued."""
        rng = self.rng(direction, msg)
        copies = 1
        if self.args.dup and rng.random() < self.args.dup:
            copies = 2
            self.stats["dup"] += 1
        for _ in range(copies):
            if loss and rng.random() < loss:
                self.stats["lost_" + direction] += 1
                continue
            d = self.link_delay(rng)
            if d <= 0 and not self.queue:
                send(payload)
            else:
                self.schedule(self.now + d, direction, payload)

    def emit(self, msg, mav=None):
        """The vehicle sends a message: encode, record, then the downlink faults."""
        mav = mav or self.mav
        raw = pack_v1(msg, mav) if self.args.mavlink1 else msg.pack(mav)
        if hasattr(self.transport, "tag"):
            raw = self.transport.tag(raw)  # several links: for the one being answered
        self.record(raw)
        self.stats["tx"] += 1
        self.through_link("down", msg, raw, self.args.loss_down, self.transport.write)

    def on_bytes(self, data: bytes):
        if not data:
            return
        for msg in self.parser.parse_buffer(data) or []:
            if msg.get_type() == "BAD_DATA":
                continue
            self.stats["rx"] += 1
            msg._link = getattr(self.transport, "reading", None)
            self.through_link("up", msg, msg, self.args.loss_up, self.deliver)

    def deliver(self, msg):
        self.record(msg.get_msgbuf())
        if self.args.verbose:
            self.log(f"<- {msg}")
        if hasattr(self.transport, "target"):
            self.transport.target = getattr(msg, "_link", None)
        self.vehicle.handle(msg, self.now)
        if hasattr(self.transport, "target"):
            self.transport.target = None

    def run(self):
        a = self.args
        if a.udp:
            host, port = a.udp
            self.transport = UdpTransport(host, port)
        elif a.tcp:
            host, port = a.tcp
            self.transport = TcpTransport(host, port)
        else:
            self.transport = PtyTransport()
        self.transport = mock_flight.wrap_links(self.transport, a, UdpTransport, TcpTransport, host_port)
        self.flight = mock_flight.attach(self)
        sel = selectors.DefaultSelector()
        self.transport.register(sel)
        # a signal wakes the select at once through this socket pair
        wake_r, wake_w = socket.socketpair()
        wake_r.setblocking(False)
        wake_w.setblocking(False)
        signal.set_wakeup_fd(wake_w.fileno(), warn_on_full_buffer=False)
        sel.register(wake_r, selectors.EVENT_READ, lambda _sel: (wake_r.recv(64), b"")[1])
        signal.signal(signal.SIGTERM, self.stop)
        signal.signal(signal.SIGINT, self.stop)
        start = time.monotonic()
        self.vehicle.start = start
        self.now = start
        deadline = start + a.exit_after
        next_hb = start
        next_flush = start + 0.2
        self.vehicle.flush_store()
        ready = {"ready": True, "personality": a.personality, "sysid": a.sysid, "pid": os.getpid()}
        ready.update(self.transport.ready_info())
        print(json.dumps(ready), flush=True)
        while self.running:
            self.now = time.monotonic()
            if self.now >= deadline:
                break
            if getattr(self.transport, "new_peer", False):
                self.transport.new_peer = False
                next_hb = self.now
                if self.flight is not None:
                    self.flight.greet()
            if self.now >= next_hb:
                hb = self.vehicle.heartbeat(self.now)
                if hb is not None:
                    self.emit(hb)
                if a.decoy_sysid:
                    self.emit(mavlink.MAVLink_heartbeat_message(
                        mavlink.MAV_TYPE_QUADROTOR, self.vehicle.autopilot,
                        mavlink.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED, 0, mavlink.MAV_STATE_STANDBY, 3),
                        mav=self.decoy)
                next_hb += 1.0
                if next_hb < self.now:
                    next_hb = self.now + 1.0
            while self.queue and self.queue[0][0] <= self.now:
                _, _, direction, payload = heapq.heappop(self.queue)
                if direction == "down":
                    self.transport.write(payload)
                else:
                    self.deliver(payload)
            self.vehicle.tick(self.now)
            if self.flight is not None:
                self.flight.tick(self.now)
            if self.vehicle.dirty and self.now >= next_flush:
                self.vehicle.flush_store()
                next_flush = self.now + 0.2
            wake = [deadline, next_hb]
            if self.queue:
                wake.append(self.queue[0][0])
            vd = self.vehicle.next_deadline(self.now)
            if vd is not None:
                wake.append(vd)
            if self.vehicle.dirty:
                wake.append(next_flush)
            if self.flight is not None:
                wake.append(self.flight.next_deadline(self.now))
            timeout = max(0.0, min(wake) - time.monotonic())
            for key, _ in sel.select(timeout):
                if not self.running:
                    break
                self.now = time.monotonic()
                self.on_bytes(key.data(sel))
        self.vehicle.flush_store()
        if self.flight is not None:
            self.flight.close()
        if self.tlog is not None:
            self.tlog.close()
        self.transport.close()
        if a.verbose:
            self.log(json.dumps(self.stats))
        return 0

    def stop(self, *_):
        self.running = False


def host_port(text: str):
    host, sep, port = text.rpartition(":")
    if not sep or not port.isdigit():
        raise argparse.ArgumentTypeError(f"want HOST:PORT, got {text}")
    if host not in ("127.0.0.1", "localhost"):
        raise argparse.ArgumentTypeError("the mock listens on 127.0.0.1 only")
    return "127.0.0.1", int(port)


def probability(text: str) -> float:
    v = float(text)
    if not 0.0 <= v <= 1.0:
        raise argparse.ArgumentTypeError(f"{text} is not a probability in [0, 1]")
    return v


def build_parser():
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    link = p.add_mutually_exclusive_group(required=True)
    link.add_argument("--udp", type=host_port, metavar="127.0.0.1:PORT")
    link.add_argument("--tcp", type=host_port, metavar="127.0.0.1:PORT")
    link.add_argument("--serial-pty", action="store_true")
    p.add_argument("--personality", choices=sorted(PERSONALITIES), default="ardupilot")
    p.add_argument("--sysid", type=int, default=1)
    p.add_argument("--compid", type=int, default=1)
    p.add_argument("--decoy-sysid", type=int, default=None,
                   help="also send heartbeats as this system id (a second vehicle that answers nothing)")
    p.add_argument("--mavlink1", action="store_true", help="send MAVLink 1 packets")
    p.add_argument("--boot-s", type=float, default=0.0, help="seconds in MAV_STATE_BOOT after start")
    p.add_argument("--home", type=float, nargs=3, default=DEFAULT_HOME, metavar=("LAT", "LON", "ALT"))
    p.add_argument("--no-home-position", action="store_true",
                   help="refuse MAV_CMD_REQUEST_MESSAGE for HOME_POSITION (no home set yet)")
    p.add_argument("--capacity", type=int, default=None, help="mission items (ArduPilot 700, PX4 500)")
    p.add_argument("--fence-capacity", type=int, default=None)
    p.add_argument("--rally-capacity", type=int, default=None)
    p.add_argument("--retry-ms", type=int, default=None, help="re-request period (ArduPilot 1000, PX4 250)")
    p.add_argument("--timeout-ms", type=int, default=None, help="give-up time (ArduPilot 8000, PX4 5000)")
    p.add_argument("--param", dest="params", type=parse_param, action="append", default=[],
                   metavar="NAME=VALUE")
    p.add_argument("--params", dest="params_file", metavar="FILE.json", help='{"NAME": value, ...}')
    p.add_argument("--no-default-params", action="store_true",
                   help="start from an empty table, not the personality's usual parameters")
    p.add_argument("--param-bytewise", action="store_true",
                   help="send integer params bytewise in the float (PX4's encoding)")
    p.add_argument("--loss-up", type=probability, default=0.0, help="drop GCS -> vehicle packets")
    p.add_argument("--loss-down", type=probability, default=0.0, help="drop vehicle -> GCS packets")
    p.add_argument("--dup", type=probability, default=0.0, help="duplicate packets (both ways)")
    p.add_argument("--delay-ms", type=float, default=0.0, help="one-way delay, both ways")
    p.add_argument("--jitter-ms", type=float, default=0.0, help="extra uniform random delay")
    p.add_argument("--reorder", type=probability, default=0.0, help="hold a packet back so later ones overtake it")
    p.add_argument("--seed", type=int, default=1)
    p.add_argument("--error-ack-at", type=int, default=None, metavar="N",
                   help="answer mission item N with an error ack")
    p.add_argument("--error-ack", type=parse_result, default=ERROR, metavar="RESULT")
    p.add_argument("--silent-after", type=int, default=None, metavar="N",
                   help="stop answering after storing mission item N (a reboot)")
    p.add_argument("--silent-for", type=float, default=None, metavar="S",
                   help="come back (booting) S seconds after going silent; default never")
    p.add_argument("--corrupt-item", type=int, default=None, metavar="N",
                   help="store mission item N altered (lat + 1e-5 deg, or param1 + 1)")
    p.add_argument("--tlog", metavar="FILE")
    p.add_argument("--store", metavar="FILE")
    p.add_argument("--exit-after", type=float, default=60.0, metavar="S")
    p.add_argument("--verbose", action="store_true")
    p.add_argument("--ground", type=mock_terrain.ground_model, default=None, metavar="hills:LAT,LON",
                   help="the true ground (metres AMSL) under the flying mock, for --output-log's agl; "
                        "starts the terrain database's traffic at once")
    mock_flight.add_arguments(p)
    return p


def main(argv=None):
    args = build_parser().parse_args(argv)
    table = {} if args.no_default_params else default_params(args.personality)
    if args.params_file:
        with open(args.params_file) as f:
            raw = json.load(f)
        for k, v in raw.items():
            table[str(k)] = float(v)
    for name, value in args.params:
        table[name] = value
    args.param_table = table
    if not 0 < args.exit_after <= 3600:
        print("mock: --exit-after must be in (0, 3600] s", file=sys.stderr)
        return 2
    return Mock(args).run()


if __name__ == "__main__":
    sys.exit(main())
