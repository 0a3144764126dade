"""The mock autopilot flies: arming, modes, the mission it holds, the pump outputs, telemetry.

Enabled with --fly (mock_autopilot.py calls the hooks here). Both personalities:

- COMMAND_LONG MAV_CMD_COMPONENT_ARM_DISARM arms (on the ground) and disarms
  (on the ground, or anywhere with the force value 21196); SET_MODE and
  MAV_CMD_DO_SET_MODE switch the mode (ArduPilot Copter custom modes: 3 AUTO,
  5 LOITER, 6 RTL, 9 LAND, 17 BRAKE; PX4: main mode << 16 | sub mode << 24,
  AUTO.MISSION = 4/4, AUTO.LOITER 4/3, AUTO.RTL 4/5, AUTO.LAND 4/6). All are
  acknowledged on the link they came from.
- Armed in AUTO (ArduPilot) or AUTO.MISSION (PX4), it flies the mission it
  holds, from seq 1 (ArduPilot: 0 is home) or 0 (PX4), in vehicle time that
  runs --speedup times faster than the wall clock (as SITL's --speedup: the
  stream rates are in vehicle time too). NAV_TAKEOFF climbs at 2.5 m/s;
  NAV_WAYPOINT flies straight at the DO_CHANGE_SPEED ground speed (default
  WPNAV_SPEED / MPC_XY_CRUISE), climbing at 2.5 m/s, descending at 1.5 m/s
  (ArduPilot: on the straight 3D line, slower over the ground where the
  climb or descent would pass those, as AC_WPNav's track does),
  then holds param1 s; NAV_LOITER_TIME holds param1 s at its position;
  NAV_RETURN_TO_LAUNCH and RTL mode climb to RTL_ALT (15 m) when lower, fly
  home, loiter RTL_LOIT_TIME (5 s), descend, land at 0.5 m/s below 10 m and
  disarm; NAV_LAND and LAND mode descend where they are and disarm. A DO item
  runs when the NAV item before it completes (as both autopilots run them).
  MISSION_CURRENT goes out on every change, MISSION_ITEM_REACHED as a NAV item
  completes.
- Pump items and pump COMMAND_LONGs act on the outputs: DO_SET_SERVO sets
  output n's PWM (SERVO_OUTPUT_RAW, port 0 outputs 1-16, port 1 17-32);
  DO_SET_RELAY sets relay n (RELAY_STATUS, as ArduPilot 4.5+ reports it);
  DO_SPRAYER drives the output whose SERVOn_FUNCTION is 22 (off: 1100, on: 1900,
  SERVO_OUTPUT_RAW); PX4 DO_SET_ACTUATOR (set 0) drives the outputs whose
  PWM_MAIN_FUNCn / PWM_AUX_FUNCn is 301-306 to 1000 + (v + 1) * 500 us
  (ACTUATOR_OUTPUT_STATUS: MAIN 1-8 are 0-7, AUX 1-8 are 8-15). PX4 refuses
  DO_SET_SERVO / RELAY / SPRAYER, ArduPilot DO_SET_ACTUATOR (UNSUPPORTED).
- Telemetry per link, at the rates MAV_CMD_SET_MESSAGE_INTERVAL asked on that
  link (0: the default, -1: off): HEARTBEAT (1 Hz by default) with the real
  custom modes and the armed flag, SYS_STATUS (battery; PX4 1 Hz by default),
  GLOBAL_POSITION_INT, EXTENDED_SYS_STATE, MISSION_CURRENT, SERVO_OUTPUT_RAW,
  RELAY_STATUS (ArduPilot), ACTUATOR_OUTPUT_STATUS (PX4).
- --interrupt-at SEQ --interrupt-mode RTL [--interrupt-after S]: when item
  SEQ becomes current (and S vehicle seconds later), the mode switches,
  leaving the outputs as they are: RTL flies home and lands, LOITER holds,
  LAND lands where it is.
- --link2-udp / --link2-tcp 127.0.0.1:PORT: a second link served at once (as
  ArduPilot serves one per serial port, PX4 one per MAVLink instance);
  replies go to the link a request came from, telemetry to each link.
- --blackout-at SEQ [--blackout-s S]: when item SEQ becomes current, every
  link goes dead both ways for S wall-clock seconds (the vehicle flies on).
- --refuse-pump-commands: pump COMMAND_LONGs get MAV_RESULT_FAILED and
  change nothing (a fault, to test a pump OFF that is never confirmed).
- --output-log FILE: one JSON line per event, in vehicle seconds since the
  start: {"t", "event": "output", "output": "servo9", "value", "lat", "lon",
  "alt", "moving"}, {"event": "mode", "mode", "armed"}, {"event": "move"} /
  {"event": "stop"} (the vehicle starts / stops moving), {"event":
  "current", "seq"}, {"event": "landed"}; every 0.2 s in the air
  {"event": "track", "lat", "lon", "alt", "speed", "seq"} (ground speed,
  m/s; output lines carry "speed" too); with --ground, "amsl" / "agl" (above
  the --ground model) on the track, output, move and stop events, and
  "db_ground" (the ground its terrain database holds there) while it flies a
  terrain-frame item.
- Altitude frames: relative (3, 6) is above home, AMSL (0, 5) above sea level
  (home's altitude taken off); terrain (10, 11, ArduPilot) above the ground
  the vehicle's terrain database holds under it, relative to the same at home
  (AP_Terrain's height_above_terrain: the height above home plus the
  database's home ground less its ground here), followed as it flies (the
  terrain offset of AC_WPNav), the height interpolated along the leg from the
  one it starts at to the item's (AC_WPNav's 3D track), at most at the climb
  / descent rate. With no terrain data under it the terrain
  failsafe switches to RTL ("Terrain data missing"). Arming refuses a
  terrain-frame mission while terrain data is pending ("PreArm: Waiting for
  Terrain data") or with TERRAIN_ENABLE 0 and no downward rangefinder
  ("PreArm: terrain disabled").
- PX4 flies NAV_WAYPOINT / NAV_LOITER_TIME as its multicopter navigator and
  trajectory do (the model of src/mission/reach.rs): a waypoint is reached
  only within its acceptance radius (param2 > 0, else NAV_ACC_RAD 2 m), never
  by passing it; the setpoint heads for the current waypoint at most at the
  leg's speed and at most what brakes at MPC_ACC_HOR (3 m/s²) to the
  waypoint's exit speed (0 at a stop: a hold time, a loiter, the last one;
  else PX4's corner speed sqrt(a r tan(alpha/2)), at most what stops at the
  next waypoint), braking only once that waypoint is current; the last
  metre of a stop is jerk-limited (MPC_JERK_AUTO 4 m/s³), and a hold counts
  from reached while the vehicle is still braking onto the point; the
  vehicle flies beside the line by 0.2 s x its recent ground speed (low-pass
  1 s), built up over the first 10 m of each new line (a turn over 30 deg);
  braking to a stop it settles onto the line as it slows (the error follows
  the speed itself), so it takes a stop's 0.3 m radius still braking at about
  1 m/s, as real PX4 did at a spray point (1.07 m/s), and a DO item after it
  runs at that speed; a waypoint flown by outside its radius is never reached: the
  vehicle creeps on the way it was going at 0.5 m/s (the mission stalled,
  an output-log line {"event": "stall", "seq", "miss_m"}).
"""

from __future__ import annotations

import json
import math
import time

from pymavlink.dialects.v20 import common as mavlink

EARTH_R = 6378137.0
CLIMB_MS = 2.5
DESCENT_MS = 1.5
LAND_MS = 0.5
LAND_ALT_LOW = 10.0
RTL_ALT = 15.0
RTL_LOITER_S = 5.0
STEP_S = 0.02
# PX4 multicopter (see src/mission/reach.rs: the same rules and constants)
PX4_NAV_ACC_RAD = 2.0   # NAV_ACC_RAD (rc.mc_defaults)
PX4_ACC_HOR = 3.0       # MPC_ACC_HOR
PX4_JERK_AUTO = 4.0     # MPC_JERK_AUTO
PX4_TRACK_S = 0.2       # cross-track error per m/s of recent ground speed
PX4_TRACK_TAU_S = 1.0   # time constant of that speed
PX4_CREEP_MS = 0.5      # past a waypoint it never reached, it creeps on (the SIH record)
PX4_DT = 0.01
NEW_LINE_COS = math.cos(math.radians(30.0))
PX4_TRACK_BUILD_M = 10.0  # that error builds up over this much of each new line
TRACK_LOG_S = 0.2       # --output-log: a "track" line this often (vehicle s)

AP_MODES = {0: "STABILIZE", 2: "ALT_HOLD", 3: "AUTO", 4: "GUIDED", 5: "LOITER", 6: "RTL",
            9: "LAND", 16: "POSHOLD", 17: "BRAKE", 21: "SMART_RTL"}


def px4_mode(main, sub=0):
    return (main << 16) | (sub << 24)


PX4_MISSION = px4_mode(4, 4)
PX4_LOITER = px4_mode(4, 3)
PX4_RTL = px4_mode(4, 5)
PX4_LAND = px4_mode(4, 6)
PX4_NAMES = {PX4_MISSION: "AUTO.MISSION", PX4_LOITER: "AUTO.LOITER", PX4_RTL: "AUTO.RTL",
             PX4_LAND: "AUTO.LAND", px4_mode(3): "POSCTL", px4_mode(2): "ALTCTL"}

MSG = {"HEARTBEAT": 0, "SYS_STATUS": 1, "GLOBAL_POSITION_INT": 33, "SERVO_OUTPUT_RAW": 36,
       "MISSION_CURRENT": 42, "EXTENDED_SYS_STATE": 245, "ACTUATOR_OUTPUT_STATUS": 375,
       "RELAY_STATUS": 376}


def add_arguments(p):
    g = p.add_argument_group("flight (mock_flight.py)")
    g.add_argument("--fly", action="store_true", help="arm, fly the mission, report telemetry")
    g.add_argument("--speedup", type=float, default=1.0, help="vehicle time / wall time")
    g.add_argument("--interrupt-at", type=int, default=None, metavar="SEQ")
    g.add_argument("--interrupt-mode", choices=["RTL", "LOITER", "LAND"], default="RTL")
    g.add_argument("--interrupt-after", type=float, default=0.0, metavar="S",
                   help="vehicle seconds after SEQ became current")
    g.add_argument("--link2-udp", metavar="127.0.0.1:PORT", default=None)
    g.add_argument("--link2-tcp", metavar="127.0.0.1:PORT", default=None)
    g.add_argument("--output-log", metavar="FILE", default=None)
    g.add_argument("--blackout-at", type=int, default=None, metavar="SEQ",
                   help="when item SEQ becomes current, every link goes dead both ways for --blackout-s")
    g.add_argument("--blackout-s", type=float, default=3.0, metavar="S", help="wall-clock seconds")
    g.add_argument("--refuse-pump-commands", action="store_true",
                   help="answer pump COMMAND_LONGs with MAV_RESULT_FAILED and leave the outputs (a fault)")


# ---------------------------------------------------------------- several links


def kinematic_limit(de, dn, dz, max_xy, max_up, max_down):
    """The fastest speed along the direction (de, dn, dz) whose horizontal part
    is at most max_xy and vertical part at most max_up / max_down (AP_Math)."""
    length = math.sqrt(de * de + dn * dn + dz * dz)
    if length <= 0.0:
        return 0.0
    xy = math.hypot(de, dn) / length
    z = dz / length
    if abs(z) < 1e-9:
        return max_xy
    if xy < 1e-9:
        return max_up if z > 0 else max_down
    vmax = max_up if z > 0 else max_down
    if abs(z / xy) < vmax / max_xy:
        return max_xy / xy
    return abs(vmax / z)

class Tagged(bytes):
    """A packet that knows the link it is for (None: every link)."""
    link = None


class LinkSet:
    """Several transports served as one; replies go back to the link a message came from."""
    kind = "multi"

    def __init__(self, transports):
        self.links = transports
        self.target = None  # the link being answered, while a message is handled
        self.reading = None  # the link whose bytes are being parsed
        self.dead_until = None  # a blackout: nothing goes through either way until then (wall clock)

    def dead(self):
        return self.dead_until is not None and time.monotonic() < self.dead_until

    def ready_info(self):
        info = dict(self.links[0].ready_info())
        info["links"] = [t.ready_info() for t in self.links]
        return info

    @property
    def new_peer(self):
        return any(getattr(t, "new_peer", False) for t in self.links)

    @new_peer.setter
    def new_peer(self, value):
        for t in self.links:
            if hasattr(t, "new_peer"):
                t.new_peer = value

    def register(self, sel):
        for i, t in enumerate(self.links):
            inner = _Recorder(sel, self, i)
            t.register(inner)

    def tag(self, raw):
        out = Tagged(raw)
        out.link = self.target
        return out

    def write(self, data):
        if self.dead():
            return
        link = getattr(data, "link", None)
        if link is None:
            for t in self.links:
                t.write(bytes(data))
        elif 0 <= link < len(self.links):
            self.links[link].write(bytes(data))

    def write_to(self, link, data):
        self.links[link].write(bytes(data))

    def close(self):
        for t in self.links:
            t.close()


class _Recorder:
    """A selector front that notes which link a readable socket belongs to."""

    def __init__(self, sel, linkset, index):
        self.sel, self.linkset, self.index = sel, linkset, index

    def register(self, fileobj, events, callback):
        def wrapped(sel, cb=callback):
            self.linkset.reading = self.index
            data = cb(self)
            return b"" if self.linkset.dead() else data
        return self.sel.register(fileobj, events, wrapped)

    def unregister(self, fileobj):
        return self.sel.unregister(fileobj)


def wrap_links(transport, args, udp_cls, tcp_cls, host_port):
    """The mock's transport, with the second link when asked for."""
    extra = []
    if args.link2_udp:
        extra.append(udp_cls(*host_port(args.link2_udp)))
    if args.link2_tcp:
        extra.append(tcp_cls(*host_port(args.link2_tcp)))
    if not extra and not args.fly:
        return transport
    return LinkSet([transport, *extra])


# ---------------------------------------------------------------- the flight

class Flight:
    def __init__(self, mock):
        self.mock = mock
        self.vehicle = mock.vehicle
        self.args = mock.args
        self.px4 = self.vehicle.px4
        self.speedup = max(0.01, float(self.args.speedup))
        self.start_wall = None
        self.vt = 0.0
        self.armed = False
        self.mode = PX4_LOITER if self.px4 else 5
        self.landed = True
        self.home_lat = self.vehicle.home["x"] / 1e7
        self.home_lon = self.vehicle.home["y"] / 1e7
        self.home_alt = self.vehicle.home["z"]
        self.pos = [0.0, 0.0, 0.0]  # east, north, up (m from home)
        self.moving = False
        # PX4's trajectory setpoint: position (east, north), speed, the low-passed speed, direction
        self.nom = None
        self.pv = 0.0
        self.pw = 0.0
        self.pdir = (0.0, 0.0)
        self.prev_dir = (0.0, 0.0)
        self.pline = 0.0
        self.hspeed = 0.0
        self.track_due = 0.0
        self.speed = self.param("MPC_XY_CRUISE", 5.0) if self.px4 else self.param("WPNAV_SPEED", 1000.0) / 100.0
        self.items = None  # the mission being flown
        self.seq = None  # current item
        self.plan = []  # what the current item still has to do
        self.interrupted = False
        self.interrupt_due = None
        self.servo = {}  # output -> pwm
        self.relays = set()
        self.actuators = {}  # output index (0-based) -> value us
        self.battery = 100.0
        self.rates = {}  # link -> {msgid: interval (vehicle s) or None (off)}
        self.due = {}  # (link, msgid) -> vehicle time
        self.log_file = open(self.args.output_log, "a", buffering=1) if self.args.output_log else None
        for n in range(1, 17):
            self.servo[n] = 0 if n > 8 else 1100
        self.log({"event": "mode", "mode": self.mode_name(), "armed": False})

    # ---- helpers
    def param(self, name, default):
        return float(self.vehicle.params.get(name, default))

    def nlinks(self):
        t = self.mock.transport
        return len(t.links) if isinstance(t, LinkSet) else 1

    def log(self, rec):
        if self.log_file is None:
            return
        rec = dict(rec)
        rec["t"] = round(self.vt, 3)
        self.log_file.write(json.dumps(rec) + "\n")

    def latlon(self):
        lat = self.home_lat + math.degrees(self.pos[1] / EARTH_R)
        lon = self.home_lon + math.degrees(self.pos[0] / (EARTH_R * math.cos(math.radians(self.home_lat))))
        return lat, lon

    def enu(self, x, y):
        lat, lon = x / 1e7, y / 1e7
        n = math.radians(lat - self.home_lat) * EARTH_R
        e = math.radians(lon - self.home_lon) * EARTH_R * math.cos(math.radians(self.home_lat))
        return e, n

    def mode_name(self):
        if self.px4:
            return PX4_NAMES.get(self.mode, f"mode {self.mode}")
        return AP_MODES.get(self.mode, f"mode {self.mode}")

    def in_auto(self):
        return self.mode == (PX4_MISSION if self.px4 else 3)

    def emit_to(self, link, msg):
        t = self.mock.transport
        if isinstance(t, LinkSet):
            old = t.target
            t.target = link
            self.mock.emit(msg)
            t.target = old
        else:
            self.mock.emit(msg)

    def broadcast(self, msg):
        for i in range(self.nlinks()):
            self.emit_to(i, msg)

    def ack(self, partner, command, result):
        self.mock.emit(mavlink.MAVLink_command_ack_message(command, result, 0, 0, partner[0], partner[1]))

    # ---- outputs
    def set_output(self, name, value):
        lat, lon = self.latlon()
        self.log(self.heights({"event": "output", "output": name, "value": value, "lat": round(lat, 8),
                               "lon": round(lon, 8), "alt": round(self.pos[2], 2), "moving": self.moving,
                               "speed": round(self.hspeed, 3)}))

    def run_pump(self, command, p, from_mission):
        """Acts on the outputs; returns a MAV_RESULT."""
        if self.px4 and command in (183, 181, 216):
            return mavlink.MAV_RESULT_UNSUPPORTED
        if not self.px4 and command == 187:
            return mavlink.MAV_RESULT_UNSUPPORTED
        if command == 183:
            ch, pwm = int(p[0]), int(p[1])
            if not 1 <= ch <= 32:
                return mavlink.MAV_RESULT_FAILED
            self.servo[ch] = pwm
            self.set_output(f"servo{ch}", pwm)
        elif command == 181:
            inst, on = int(p[0]), p[1] >= 0.5
            if not 0 <= inst <= 15:
                return mavlink.MAV_RESULT_FAILED
            (self.relays.add if on else self.relays.discard)(inst)
            self.set_output(f"relay{inst}", 1 if on else 0)
        elif command == 216:
            on = p[0] >= 0.5
            pwm = 1900 if on else 1100
            for n in range(1, 33):
                if self.param(f"SERVO{n}_FUNCTION", 0) == 22:
                    self.servo[n] = pwm
            self.set_output("sprayer", 1 if on else 0)
        elif command == 187:
            if int(p[6] if len(p) > 6 and p[6] == p[6] else 0) != 0:
                return mavlink.MAV_RESULT_DENIED
            for k, v in enumerate(p[:6]):
                if v is None or v != v or v > 1e9:
                    continue
                fn = 301 + k
                for bank, base in (("MAIN", 0), ("AUX", 8)):
                    for n in range(1, 9):
                        if self.param(f"PWM_{bank}_FUNC{n}", 0) == fn:
                            self.actuators[base + n - 1] = 1000.0 + (max(-1.0, min(1.0, v)) + 1.0) * 500.0
                self.set_output(f"actuator{k + 1}", v)
        else:
            return None
        return mavlink.MAV_RESULT_ACCEPTED

    # ---- commands
    def handle(self, msg, partner, now):
        """True when the flight handled `msg` (the vehicle's own handlers are skipped)."""
        self.advance(now)
        t = msg.get_type()
        if t == "SET_MODE":
            self.set_mode(msg.custom_mode, "commanded")
            self.mock.emit(mavlink.MAVLink_command_ack_message(11, mavlink.MAV_RESULT_ACCEPTED, 0, 0,
                                                               partner[0], partner[1]))
            return True
        if t != "COMMAND_LONG":
            return False
        c = msg.command
        p = [msg.param1, msg.param2, msg.param3, msg.param4, msg.param5, msg.param6, msg.param7]
        if c == mavlink.MAV_CMD_COMPONENT_ARM_DISARM:
            if p[0] >= 0.5:
                ok = self.landed and self.items_ok()
                if ok and not self.armed:
                    self.armed = True
                    self.log({"event": "mode", "mode": self.mode_name(), "armed": True})
                    self.maybe_start()
            else:
                ok = self.landed or int(p[1]) == 21196
                if ok and self.armed:
                    self.disarm()
            self.ack(partner, c, mavlink.MAV_RESULT_ACCEPTED if ok else mavlink.MAV_RESULT_DENIED)
            return True
        if c == mavlink.MAV_CMD_REQUEST_MESSAGE and int(p[0]) == 42:
            # MISSION_CURRENT on request, as both firmwares answer it
            self.ack(partner, c, mavlink.MAV_RESULT_ACCEPTED)
            self.mock.emit(self.mission_current())
            return True
        if c == mavlink.MAV_CMD_DO_SET_MODE:
            mode = px4_mode(int(p[1]), int(p[2])) if self.px4 else int(p[1])
            self.set_mode(mode, "commanded")
            self.ack(partner, c, mavlink.MAV_RESULT_ACCEPTED)
            return True
        if c == mavlink.MAV_CMD_SET_MESSAGE_INTERVAL:
            link = self.current_link()
            mid, us = int(p[0]), p[1]
            known = set(MSG.values()) - ({376} if self.px4 else {375})
            if mid not in known:
                self.ack(partner, c, mavlink.MAV_RESULT_DENIED if self.px4 else mavlink.MAV_RESULT_FAILED)
                return True
            rates = self.rates.setdefault(link, {})
            if us < 0:
                rates[mid] = None
            elif us == 0:
                rates.pop(mid, None)
            else:
                rates[mid] = us / 1e6
            self.due.pop((link, mid), None)
            self.ack(partner, c, mavlink.MAV_RESULT_ACCEPTED)
            return True
        if self.args.refuse_pump_commands and c in (181, 183, 187, 216):
            self.ack(partner, c, mavlink.MAV_RESULT_FAILED)
            return True
        result = self.run_pump(c, p, False)
        if result is not None:
            self.ack(partner, c, result)
            return True
        return False

    def current_link(self):
        t = self.mock.transport
        return t.target if isinstance(t, LinkSet) and t.target is not None else 0

    def items_ok(self):
        items = self.vehicle.stores[0]
        if self.px4 or not any(it["frame"] in (10, 11) for it in items):
            return True
        db = self.vehicle.terrain
        rangefinder = (self.param("WPNAV_RFND_USE", 1) == 1 and self.param("RNGFND1_TYPE", 0) != 0
                       and self.param("RNGFND1_ORIENT", 25) == 25)
        if db is None or not db.enabled():
            if rangefinder:
                return True
            self.vehicle.statustext(mavlink.MAV_SEVERITY_CRITICAL, "PreArm: terrain disabled")
            return False
        if db.statistics()[0] != 0:
            self.vehicle.statustext(mavlink.MAV_SEVERITY_CRITICAL, "PreArm: Waiting for Terrain data")
            return False
        return True

    # ---- heights
    def amsl(self):
        return self.home_alt + self.pos[2]

    def db_ground(self):
        """The ground the terrain database holds under the vehicle (None: no data)."""
        db = self.vehicle.terrain
        if db is None or not db.enabled():
            return None
        lat, lon = self.latlon()
        return db.height_amsl((int(round(lat * 1e7)), int(round(lon * 1e7))), self.mock.now)

    def heights(self, rec):
        g = self.args.ground
        if g is not None:
            lat, lon = self.latlon()
            rec["amsl"] = round(self.amsl(), 3)
            rec["agl"] = round(self.amsl() - g(lat, lon), 3)
            if self.plan and self.plan[0][0] in ("tgo", "tclimb"):
                # flying in the terrain frame: the ground its database holds here
                under = self.db_ground()
                if under is not None:
                    rec["db_ground"] = round(under, 3)
        return rec

    def rel_alt(self, frame, z):
        """An item's altitude as height above home (terrain: None, followed as it flies)."""
        if frame in (0, 5):
            return z - self.home_alt
        if frame in (10, 11):
            return None
        return z

    def terrain_failsafe(self):
        self.vehicle.statustext(mavlink.MAV_SEVERITY_CRITICAL, "Terrain data missing")
        self.log({"event": "terrain_failsafe"})
        self.set_mode(PX4_RTL if self.px4 else 6, "terrain failsafe")

    def set_mode(self, mode, why):
        if mode == self.mode:
            return
        self.mode = mode
        self.log({"event": "mode", "mode": self.mode_name(), "armed": self.armed, "why": why})
        self.plan = []
        if self.in_auto():
            self.maybe_start()
        elif self.armed and not self.landed:
            name = self.mode_name()
            if name in ("RTL", "AUTO.RTL"):
                self.plan = self.rtl_plan()
            elif name in ("LAND", "AUTO.LAND"):
                self.plan = [("land",)]
            else:
                self.plan = [("hold", None)]

    def disarm(self):
        self.armed = False
        self.items = None
        # ArduPilot's mission keeps its current item after a disarm (an RTL'd
        # mission still reports the item it was on): MISSION_CURRENT says so
        if self.seq is not None:
            self.held_seq = self.seq
        self.seq = None
        self.plan = []
        self.log({"event": "mode", "mode": self.mode_name(), "armed": False})

    # ---- the mission
    def maybe_start(self):
        if not (self.armed and self.in_auto()):
            return
        if self.items is None:
            items = [dict(i) for i in self.vehicle.stores[0]]
            if not items:
                return
            self.items = items
            self.set_current(0 if self.px4 else 1, run_do=True)
        else:
            self.plan = self.item_plan(self.items[self.seq]) if self.seq is not None else []

    def set_current(self, seq, run_do):
        """Runs the DO items from seq on, then makes the next NAV item current."""
        while seq < len(self.items) and self.items[seq]["command"] > 95:
            if run_do:
                self.run_do(self.items[seq])
            seq += 1
        if seq >= len(self.items):
            self.seq = None
            self.plan = [("hold", None)]
            return
        self.seq = seq
        self.plan = self.item_plan(self.items[seq])
        self.broadcast(self.mission_current())
        self.log({"event": "current", "seq": seq})
        a = self.args
        if a.blackout_at is not None and seq == a.blackout_at and isinstance(self.mock.transport, LinkSet):
            self.mock.transport.dead_until = time.monotonic() + a.blackout_s
            self.log({"event": "blackout", "wall_s": a.blackout_s})
        if a.interrupt_at is not None and seq == a.interrupt_at and not self.interrupted:
            self.interrupt_due = self.vt + a.interrupt_after

    def run_do(self, it):
        c = it["command"]
        if c == 178 and it["param2"] > 0:
            self.speed = it["param2"]
            return
        p = [it["param1"], it["param2"], it["param3"], it["param4"]]
        x, y = it["x"], it["y"]
        p += [float("nan") if x == 2147483647 else float(x), float("nan") if y == 2147483647 else float(y),
              it["z"]]
        self.run_pump(c, p, True)

    def item_plan(self, it):
        c = it["command"]
        e, n = self.enu(it["x"], it["y"]) if (it["x"] or it["y"]) else (self.pos[0], self.pos[1])
        frame = it["frame"]
        if c == 22:
            if frame in (10, 11):
                return [("tclimb", it["z"])]
            return [("climb", self.rel_alt(frame, it["z"]))]
        if self.px4 and c in (16, 19) and self.rel_alt(frame, it["z"]) is not None:
            z = self.rel_alt(frame, it["z"])
            radius = it["param2"] if c == 16 and it["param2"] > 0 else PX4_NAV_ACC_RAD
            hold = max(0.0, it["param1"])
            stop = c == 19 or hold > 0
            plan = [("px4", {"e": e, "n": n, "z": z, "r": radius, "stop": stop, "exit": None})]
            if stop:
                plan.append(("px4hold", {"e": e, "n": n, "z": z, "left": hold}))
            return plan
        if c in (16, 19):
            z = self.rel_alt(frame, it["z"])
            go = ("tgo", e, n, it["z"]) if z is None else ("go", e, n, z)
            return [go, ("wait", it["param1"])]
        if c == 20:
            return self.rtl_plan()
        if c == 21:
            return [("go", e, n, self.pos[2]), ("land",)]
        return []

    def rtl_plan(self):
        alt = max(self.pos[2], RTL_ALT)
        return [("climb", alt), ("go", 0.0, 0.0, alt), ("wait", RTL_LOITER_S), ("land",)]

    def mission_current(self):
        seq = self.seq if self.seq is not None else getattr(self, "held_seq", 0)
        total = len(self.items) if self.items else len(self.vehicle.stores[0])
        return mavlink.MAVLink_mission_current_message(seq, total, 3 if self.armed else 1, 1 if self.in_auto() else 0)

    # ---- time
    def vehicle_time(self, now):
        if self.start_wall is None:
            self.start_wall = now
        return (now - self.start_wall) * self.speedup

    def advance(self, now):
        target = self.vehicle_time(now)
        while self.vt < target:
            dt = min(STEP_S, target - self.vt)
            before = (self.pos[0], self.pos[1])
            px4 = bool(self.plan) and self.plan[0][0] in ("px4", "px4hold", "px4creep")
            # between two PX4 items (a DO item runs) the vehicle flies on at the setpoint's speed
            between = self.px4 and not self.plan and self.nom is not None
            self.step(dt)
            if not px4 and not between:
                self.hspeed = math.hypot(self.pos[0] - before[0], self.pos[1] - before[1]) / dt if dt > 0 else 0.0
            self.vt += dt
            if self.armed and not self.landed and self.vt >= self.track_due:
                self.track_due = self.vt + TRACK_LOG_S
                lat, lon = self.latlon()
                self.log(self.heights({"event": "track", "lat": round(lat, 8), "lon": round(lon, 8),
                                       "alt": round(self.pos[2], 2), "speed": round(self.hspeed, 3),
                                       "seq": self.seq}))

    def step(self, dt):
        if self.interrupt_due is not None and self.vt >= self.interrupt_due and not self.interrupted:
            self.interrupted = True
            self.interrupt_due = None
            name = self.args.interrupt_mode
            mode = {"RTL": PX4_RTL, "LOITER": PX4_LOITER, "LAND": PX4_LAND}[name] if self.px4 else \
                {"RTL": 6, "LOITER": 5, "LAND": 9}[name]
            self.set_mode(mode, "interrupt")
        if not self.armed:
            self.set_moving(False)
            return
        if self.landed is False or self.plan:
            self.battery = max(0.0, self.battery - dt * 0.1)
        if not self.plan:
            if self.in_auto() and self.seq is not None:
                self.complete_item()
            self.set_moving(False)
            return
        act = self.plan[0]
        kind = act[0]
        moved = False
        ground = None
        if kind in ("tclimb", "tgo"):
            ground = self.db_ground()
            if ground is None:
                self.terrain_failsafe()
                return
            # heights above terrain are relative to the database's ground at home
            home_db = self.vehicle.terrain.height_amsl(self.vehicle.terrain.home(), self.mock.now)
            if home_db is None:
                self.terrain_failsafe()
                return
            if kind == "tclimb":
                self.plan[0] = act = ("climb", ground - home_db + act[1])
                kind = "climb"
        if kind not in ("px4", "px4hold", "px4creep"):
            self.nom = None
            self.pv = self.pw = 0.0
        if kind in ("px4", "px4hold", "px4creep"):
            self.px4_step(act, dt)
            moved = self.hspeed > 0.05 or abs(self.pos[2] - act[1]["z"]) > 0.05
        elif kind == "climb":
            if self.pos[2] < act[1] - 1e-6:
                self.landed = False
                self.pos[2] = min(act[1], self.pos[2] + CLIMB_MS * dt)
                moved = True
            else:
                self.plan.pop(0)
        elif kind == "go":
            _, e, n, z = act
            de, dn, dz = e - self.pos[0], n - self.pos[1], z - self.pos[2]
            dist = math.hypot(de, dn)
            if dist < 1e-3 and abs(dz) < 1e-3:
                self.pos = [e, n, z]
                self.plan.pop(0)
            else:
                # along the straight 3D line, at the fastest speed whose
                # horizontal and vertical parts keep within the limits (AC_WPNav's
                # S-curve track with AP_Math's kinematic_limit)
                self.landed = False
                length = math.sqrt(dist * dist + dz * dz)
                v = kinematic_limit(de, dn, dz, self.speed, CLIMB_MS, DESCENT_MS)
                h = min(length, v * dt)
                self.pos[0] += de / length * h
                self.pos[1] += dn / length * h
                self.pos[2] += dz / length * h
                moved = True
        elif kind == "tgo":
            # height above the database's ground (relative to home), held as
            # the ground moves under it, interpolated along the leg
            hag = self.pos[2] - (ground - home_db)
            if len(act) == 4:
                self.plan[0] = act = act + (self.pos[0], self.pos[1], hag)
            _, e, n, hag_want, e0, n0, hag0 = act
            de, dn = e - self.pos[0], n - self.pos[1]
            dist = math.hypot(de, dn)
            if dist < 1e-3 and abs(hag_want - hag) < 1e-3:
                self.pos[0], self.pos[1] = e, n
                self.pos[2] = ground - home_db + hag_want
                self.plan.pop(0)
            else:
                self.landed = False
                h = min(dist, self.speed * dt)
                if dist > 0:
                    self.pos[0] += de / dist * h
                    self.pos[1] += dn / dist * h
                total = math.hypot(e - e0, n - n0)
                done = 1.0 if total < 1e-6 else min(1.0, math.hypot(self.pos[0] - e0, self.pos[1] - n0) / total)
                dz = hag0 + (hag_want - hag0) * done - hag
                vs = CLIMB_MS if dz > 0 else DESCENT_MS
                hag += max(-vs * dt, min(vs * dt, dz))
                under = self.db_ground()
                if under is None:
                    self.terrain_failsafe()
                    return
                self.pos[2] = under - home_db + hag
                moved = True
        elif kind == "wait":
            if act[1] is None or act[1] <= 1e-9:
                self.plan.pop(0)
            else:
                self.plan[0] = ("wait", act[1] - dt)
        elif kind == "hold":
            pass
        elif kind == "land":
            vs = LAND_MS if self.pos[2] <= LAND_ALT_LOW else DESCENT_MS
            self.pos[2] = max(0.0, self.pos[2] - vs * dt)
            moved = True
            if self.pos[2] <= 0.0:
                self.landed = True
                self.plan = []
                self.set_moving(False)
                self.log({"event": "landed"})
                self.disarm()
                return
        self.set_moving(moved)

    # ---- PX4's navigator and trajectory (src/mission/reach.rs)
    def px4_exit_speed(self, t):
        """The speed the setpoint plans to pass the current waypoint with."""
        if t["stop"]:
            return 0.0
        speed = self.speed
        nxt = None
        for it in self.items[self.seq + 1:]:
            c = it["command"]
            if c == 178 and it["param2"] > 0:
                speed = it["param2"]
                continue
            if c > 95:
                continue
            if c in (16, 19) and (it["x"] or it["y"]):
                nxt = self.enu(it["x"], it["y"])
            break
        if nxt is None:
            return 0.0
        ax, ay = self.nom[0] - t["e"], self.nom[1] - t["n"]
        bx, by = nxt[0] - t["e"], nxt[1] - t["n"]
        la, lb = math.hypot(ax, ay), math.hypot(bx, by)
        corner = math.inf
        if la > 1e-9 and lb > 1e-9:
            alpha = math.acos(max(-1.0, min(1.0, (ax * bx + ay * by) / (la * lb))))
            if alpha < math.pi - 1e-9:
                corner = math.sqrt(PX4_ACC_HOR * t["r"] * math.tan(alpha / 2.0))
        return min(corner, speed, math.sqrt(2.0 * PX4_ACC_HOR * lb))

    def px4_place(self, z, dt, stopping=False):
        right = (self.pdir[1], -self.pdir[0])
        e = self.track_error(stopping)
        self.pos[0] = self.nom[0] + right[0] * e
        self.pos[1] = self.nom[1] + right[1] * e
        dz = z - self.pos[2]
        vs = CLIMB_MS if dz > 0 else DESCENT_MS
        self.pos[2] += max(-vs * dt, min(vs * dt, dz))
        # the ground speed: the setpoint's (the vehicle's sideways error shifts with it)
        self.hspeed = self.pv

    def px4_move(self, tx, ty, want, dt):
        d = math.hypot(tx - self.nom[0], ty - self.nom[1])
        self.pv += max(-PX4_ACC_HOR * dt, min(PX4_ACC_HOR * dt, want - self.pv))
        self.pv = max(0.0, self.pv)
        step = max(self.pv * dt, 1e-4)
        self.pline += min(step, d)
        if step >= d:
            self.nom = [tx, ty]
        else:
            self.nom = [self.nom[0] + self.pdir[0] * step, self.nom[1] + self.pdir[1] * step]
        self.pw += (self.pv - self.pw) * dt / PX4_TRACK_TAU_S

    def track_error(self, stopping=False):
        # braking to a stop on a point the vehicle settles onto the line as it slows: the error
        # follows the speed itself, not its low-pass (so PX4 takes a stop's 0.3 m radius still
        # braking, at about 1 m/s, as the SIH record of a spray point did: 1.07 m/s)
        w = min(self.pw, self.pv) if stopping else self.pw
        return PX4_TRACK_S * w * min(1.0, self.pline / PX4_TRACK_BUILD_M)

    def px4_stop_speed(self, d):
        """The speed that still stops within d: MPC_ACC_HOR, the last part jerk-limited."""
        return min(math.sqrt(2.0 * PX4_ACC_HOR * d), 0.5 * PX4_JERK_AUTO ** (1.0 / 3.0) * (6.0 * d) ** (2.0 / 3.0))

    def px4_step(self, act, dt):
        kind, t = act
        self.landed = False
        if self.nom is None:
            self.nom = [self.pos[0], self.pos[1]]
        n = max(1, int(round(dt / PX4_DT)))
        h = dt / n
        for _ in range(n):
            if kind == "px4creep":
                self.pv += max(-PX4_ACC_HOR * h, min(PX4_ACC_HOR * h, PX4_CREEP_MS - self.pv))
                self.nom = [self.nom[0] + self.pdir[0] * self.pv * h, self.nom[1] + self.pdir[1] * self.pv * h]
                self.pw += (self.pv - self.pw) * h / PX4_TRACK_TAU_S
                self.px4_place(self.pos[2], h)
                continue
            d = math.hypot(t["e"] - self.nom[0], t["n"] - self.nom[1])
            self.prev_dir = self.pdir
            if d > 1e-12:
                self.pdir = ((t["e"] - self.nom[0]) / d, (t["n"] - self.nom[1]) / d)
            if kind == "px4hold":
                # the hold counts from reached; the setpoint still brakes onto the point
                self.px4_move(t["e"], t["n"], min(self.speed, self.px4_stop_speed(d)), h)
                self.px4_place(t["z"], h, stopping=True)
                t["left"] -= h
                if t["left"] <= 1e-9:
                    self.plan.pop(0)
                    return True
                continue
            if t["exit"] is None:
                t["exit"] = self.px4_exit_speed(t)
                # a new line (a turn over 30 degrees): the cross-track error builds up again
                if d > 1e-12:
                    nd = ((t["e"] - self.nom[0]) / d, (t["n"] - self.nom[1]) / d)
                    if nd[0] * self.prev_dir[0] + nd[1] * self.prev_dir[1] < NEW_LINE_COS:
                        self.pline = 0.0
            right = (self.pdir[1], -self.pdir[0])
            e = self.track_error(stopping=t["exit"] == 0.0)
            miss = math.hypot(self.nom[0] + right[0] * e - t["e"], self.nom[1] + right[1] * e - t["n"])
            if miss <= t["r"] and abs(self.pos[2] - t["z"]) <= 1.0:
                self.plan.pop(0)
                return True
            if d <= 1e-12 and t["exit"] > 0:
                # flown by outside its radius: never reached, it creeps on
                self.plan[0] = ("px4creep", t)
                self.log({"event": "stall", "seq": self.seq, "miss_m": round(miss, 3)})
                return True
            ex = t["exit"]
            want = min(self.speed, math.sqrt(ex * ex + 2.0 * PX4_ACC_HOR * d))
            if ex == 0.0:
                want = min(want, self.px4_stop_speed(d))
            self.px4_move(t["e"], t["n"], want, h)
            self.px4_place(t["z"], h, stopping=ex == 0.0)
        return True

    def complete_item(self):
        seq = self.seq
        self.broadcast(mavlink.MAVLink_mission_item_reached_message(seq))
        self.set_current(seq + 1, run_do=True)

    def set_moving(self, moving):
        if moving != self.moving:
            self.moving = moving
            lat, lon = self.latlon()
            self.log(self.heights({"event": "move" if moving else "stop", "lat": round(lat, 8),
                                   "lon": round(lon, 8), "alt": round(self.pos[2], 2)}))

    # ---- telemetry
    def default_interval(self, mid):
        if mid == 0:
            return 1.0
        if self.px4 and mid == 1:
            return 1.0
        return None

    def telemetry(self, mid):
        v = self.vehicle
        if mid == 0:
            if v.silent:
                return None
            base = mavlink.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED
            if self.armed:
                base |= mavlink.MAV_MODE_FLAG_SAFETY_ARMED
            status = mavlink.MAV_STATE_ACTIVE if self.armed else mavlink.MAV_STATE_STANDBY
            return mavlink.MAVLink_heartbeat_message(mavlink.MAV_TYPE_QUADROTOR, v.autopilot, base,
                                                     self.mode, status, 3)
        ms = int(self.vt * 1000) & 0xFFFFFFFF
        if mid == 1:
            volts = int((12.6 + 4.2 * self.battery / 100.0) * 1000)
            return mavlink.MAVLink_sys_status_message(0, 0, 0, 0, volts, 1000 if self.armed else 0, 0, 0, 0,
                                                      0, 0, 0, int(self.battery))
        if mid == 33:
            lat, lon = self.latlon()
            return mavlink.MAVLink_global_position_int_message(
                ms, int(lat * 1e7), int(lon * 1e7), int((self.home_alt + self.pos[2]) * 1000),
                int(self.pos[2] * 1000), 0, 0, 0, 0)
        if mid == 42:
            return self.mission_current() if self.items else None
        if mid == 245:
            state = mavlink.MAV_LANDED_STATE_ON_GROUND if self.landed else mavlink.MAV_LANDED_STATE_IN_AIR
            return mavlink.MAVLink_extended_sys_state_message(0, state)
        if mid == 36:
            vals = [self.servo.get(n, 0) for n in range(1, 17)]
            return mavlink.MAVLink_servo_output_raw_message(ms * 1000 & 0xFFFFFFFF, 0, *vals)
        if mid == 376:
            present = 0x3F
            on = sum(1 << i for i in self.relays)
            return mavlink.MAVLink_relay_status_message(ms, on, present | on)
        if mid == 375:
            vals = [self.actuators.get(i, 0.0) for i in range(32)]
            active = sum(1 << i for i in self.actuators)
            return mavlink.MAVLink_actuator_output_status_message(int(self.vt * 1e6), active, vals)
        return None

    def tick(self, now):
        self.advance(now)
        if self.vehicle.silent:
            return
        for link in range(self.nlinks()):
            rates = self.rates.get(link, {})
            for mid in sorted(set(MSG.values())):
                iv = rates[mid] if mid in rates else self.default_interval(mid)
                if iv is None:
                    continue
                due = self.due.get((link, mid), self.vt)
                if self.vt + 1e-9 >= due:
                    msg = self.telemetry(mid)
                    if msg is not None:
                        self.emit_to(link, msg)
                    nxt = due + iv
                    if nxt < self.vt:
                        nxt = self.vt + iv
                    self.due[(link, mid)] = nxt

    def greet(self):
        """A new ground station: the heartbeat goes out at once."""
        for link in range(self.nlinks()):
            self.due[(link, 0)] = self.vt

    def next_deadline(self, now):
        """Wall time of the next thing to do."""
        nxt = [self.vt + STEP_S * 5] if self.armed else []
        for (link, mid), due in self.due.items():
            nxt.append(due)
        if self.interrupt_due is not None:
            nxt.append(self.interrupt_due)
        if not nxt:
            return now + 0.2
        vt = min(nxt)
        base = self.start_wall if self.start_wall is not None else now
        return base + vt / self.speedup

    def close(self):
        if self.log_file is not None:
            self.log_file.close()


def attach(mock):
    if not mock.args.fly:
        return None
    f = Flight(mock)
    mock.vehicle.flight = f
    return f
