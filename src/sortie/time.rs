//! The flight-time model (issue 8): how long the autopilot takes to fly a
//! mission, item by item, the way it flies it. Pure: no I/O, no clock.
//!
//! - The takeoff climbs from the ground to the spray altitude along a
//!   jerk-limited vertical move, plus [`Firmware::takeoff_ground_s`] (motor
//!   spool-up and leaving the ground, fitted on the flights).
//! - Every leg is a stop-to-stop S-curve move ([`crate::scurve`]) with the
//!   vehicle's acceleration and jerk limits. A pass-through corner (a
//!   detour vertex) overlaps the two moves within the waypoint radius, as
//!   ArduPilot blends its legs; a stop ends with
//!   [`Firmware::settle_s`] (the vehicle catching up with its target, fitted).
//! - A dwell is the loiter time as the autopilot keeps it (ArduPilot: whole
//!   seconds), timed from the moment the waypoint is reached; DO items take
//!   no time.
//! - The way home: RTL climbs to the return altitude when it is higher
//!   (blended into the return leg as ArduPilot does), flies home at the
//!   autopilot's return speed, loiters, descends and lands; `land` flies to
//!   home at the spray altitude and lands. A landing ends with
//!   [`Firmware::land_detect_s`] (touchdown to "landed") and
//!   [`Firmware::disarm_s`] (landed to disarmed), both measured.
//!
//! The primitives ([`TimeModel::takeoff_s`], [`TimeModel::path_s`],
//! [`TimeModel::dwell_s`], [`TimeModel::finish_s`]) and [`predict`] share
//! one implementation, so a sortie costed from primitives is what
//! `predict` says of its built mission.
//!
//! Calibrated on two ArduPilot Copter 4.7 SITL flights (docs/sorties.md,
//! "Flight-time model"); the PX4 figures come from PX4's parameter
//! reference with the ArduPilot-fitted overheads (no PX4 flight yet).

use crate::geom::dist;
use crate::mission::item::{cmd, frame, MissionItem};
use crate::scenario::model::{Autopilot, Finish, Kinematics, Pt, Vehicle};
use crate::scurve::{corner_overlap, kinematic_limit, Blend, Limits, Move};

/// `v > 0` (false for NaN).
fn positive(v: f64) -> bool {
    v > 0.0
}

/// Positions closer than this are the same place, m.
const SAME_PLACE_M: f64 = 1e-3;

/// What the model knows of the autopilot beyond the vehicle's
/// [`Kinematics`]: firmware behaviour and default parameters the scenario
/// does not carry, and the constants fitted on recorded flights.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Firmware {
    /// Duration of each jerk ramp, s: ArduPilot 2 × `ATC_INPUT_TC` (0.15 s)
    /// = 0.3 s (`AC_WPNav` derives the S-curve's snap from it); PX4 0
    /// (constant-jerk trajectory).
    pub jerk_time_s: f64,
    /// Vertical acceleration climbing, m/s² (ArduPilot `WPNAV_ACCEL_Z`
    /// 1 m/s², PX4 `MPC_ACC_UP_MAX` 4 m/s²).
    pub accel_up: f64,
    /// Vertical acceleration descending, m/s² (ArduPilot `WPNAV_ACCEL_Z`
    /// 1 m/s², PX4 `MPC_ACC_DOWN_MAX` 3 m/s²).
    pub accel_down: f64,
    /// Takeoff climb speed, m/s; `None`: [`Kinematics::climb_speed`]
    /// (ArduPilot climbs at `WPNAV_SPEED_UP`; PX4 at `MPC_TKO_SPEED` 1.5).
    pub takeoff_speed: Option<f64>,
    /// ArduPilot `RTL_CONE_SLOPE` (3): near home the return altitude is at
    /// most this times the distance home (but at least the current altitude
    /// plus [`Firmware::rtl_cone_min_climb`]); 0: no cone.
    pub rtl_cone_slope: f64,
    /// ArduPilot `RTL_ABS_MIN_CLIMB` (2.5 m), the cone's least climb.
    pub rtl_cone_min_climb: f64,
    /// Height above home where the descent starts slowing down, m: PX4
    /// `MPC_LAND_ALT1` (10 m; the speed falls linearly to `MPC_LAND_SPEED`
    /// at [`Kinematics::land_alt_low`] = `MPC_LAND_ALT2`); ArduPilot has a
    /// step at `LAND_ALT_LOW`: `None`.
    pub land_alt_high: Option<f64>,
    /// ArduPilot's vertical position gain `PSC_POSZ_P` (1): its landing
    /// descent rate comes from a square-root controller on the height above
    /// `LAND_ALT_LOW` with this gain and the vertical acceleration, clamped
    /// between the landing and the descent speed.
    pub land_pos_p: f64,
    /// The autopilot keeps `NAV_LOITER_TIME` in whole seconds (ArduPilot
    /// truncates param1; the mission builder rounds hover times up).
    pub whole_second_loiter: bool,
    /// Fitted: time from the end of a stop-to-stop S-curve to the waypoint
    /// reached (the vehicle lags its target; ArduPilot slows the S-curve's
    /// clock to wait for it), s.
    pub settle_s: f64,
    /// Fitted: time of the takeoff beyond the vertical move (mission start
    /// to motors spooled up and the vehicle leaving the ground), s.
    pub takeoff_ground_s: f64,
    /// Fitted: touchdown (the descent's end at the landing speed) to
    /// "landed" (ArduPilot's land detector: throttle at its lower limit and
    /// no motion for 1 s; RTL's item is reached then), s.
    pub land_detect_s: f64,
    /// Measured: landed to disarmed, s.
    pub disarm_s: f64,
}

impl Firmware {
    /// The autopilot's behaviour with its default parameters.
    pub fn of(autopilot: Autopilot) -> Firmware {
        // fitted on the two ArduPilot flights (docs/sorties.md, "Flight-time model")
        let ardupilot = Firmware {
            jerk_time_s: crate::scurve::jerk_time_s(Autopilot::ArduPilot),
            accel_up: 1.0,
            accel_down: 1.0,
            takeoff_speed: None,
            rtl_cone_slope: 3.0,
            rtl_cone_min_climb: 2.5,
            land_alt_high: None,
            land_pos_p: 1.0,
            whole_second_loiter: true,
            settle_s: 0.30,
            takeoff_ground_s: 2.04,
            land_detect_s: 2.05,
            disarm_s: 5.8,
        };
        match autopilot {
            Autopilot::ArduPilot => ardupilot,
            Autopilot::Px4 => Firmware {
                jerk_time_s: crate::scurve::jerk_time_s(Autopilot::Px4),
                accel_up: 4.0,
                accel_down: 3.0,
                takeoff_speed: Some(1.5),
                rtl_cone_slope: 0.0,
                rtl_cone_min_climb: 0.0,
                land_alt_high: Some(10.0),
                whole_second_loiter: false,
                // PX4's land detector (LNDMC_TRIG_TIME 1 s) and
                // COM_DISARM_LAND (2 s); the others as ArduPilot's
                land_detect_s: 1.0,
                disarm_s: 2.0,
                ..ardupilot
            },
        }
    }
}

/// The flight-time model of one vehicle: built once per problem.
#[derive(Clone, Debug, PartialEq)]
pub struct TimeModel {
    speed: f64,
    altitude: f64,
    finish: Finish,
    radius: f64,
    kin: Kinematics,
    fw: Firmware,
    /// The hold before a spray point's pump ON (PX4's settle), s.
    spot_settle: f64,
}

/// One straight move of a flight, with its direction (ENU, unit; zero for a
/// zero-length move).
#[derive(Clone, Copy, Debug)]
struct Leg {
    mv: Move,
    dir: [f64; 3],
}

impl TimeModel {
    /// The model of `vehicle` with its autopilot's [`Firmware`].
    pub fn new(vehicle: &Vehicle) -> TimeModel {
        TimeModel::with_firmware(vehicle, Firmware::of(vehicle.autopilot))
    }

    /// The model of `vehicle` with other firmware figures (calibration).
    pub fn with_firmware(vehicle: &Vehicle, fw: Firmware) -> TimeModel {
        TimeModel {
            speed: vehicle.speed,
            altitude: vehicle.altitude,
            finish: vehicle.finish,
            radius: vehicle.waypoint_radius,
            kin: vehicle.kinematics,
            fw,
            spot_settle: crate::mission::reach::spot_settle_s(vehicle),
        }
    }

    /// The firmware figures in use.
    pub fn firmware(&self) -> &Firmware {
        &self.fw
    }

    fn horizontal(&self, speed: f64) -> Limits {
        Limits {
            speed,
            accel: self.kin.accel,
            jerk: self.kin.jerk,
            jerk_time: self.fw.jerk_time_s,
        }
    }

    fn vertical_up(&self, speed: f64) -> Limits {
        Limits {
            speed,
            accel: self.fw.accel_up,
            jerk: self.kin.jerk,
            jerk_time: self.fw.jerk_time_s,
        }
    }

    fn leg(&self, from: Pt, to: Pt, speed: f64) -> Leg {
        let d = dist(from, to);
        let dir = if d > 0.0 && d.is_finite() {
            [(to.x - from.x) / d, (to.y - from.y) / d, 0.0]
        } else {
            [0.0; 3]
        };
        Leg {
            mv: Move::new(d, &self.horizontal(speed)),
            dir,
        }
    }

    /// A straight move `from → to` that climbs `dz` m (down: negative) as
    /// the firmware flies it: along the 3D line, its speed and acceleration
    /// limited so the vertical part keeps within `kinematics.climb_speed` /
    /// `descent_speed` (ArduPilot `WPNAV_SPEED_UP` / `_DN`, PX4
    /// `MPC_Z_V_AUTO_UP` / `_DN`) and the vertical acceleration
    /// ([`kinematic_limit`]); a level move is [`TimeModel::leg`].
    fn leg3(&self, from: Pt, to: Pt, dz: f64, speed: f64) -> Leg {
        if dz == 0.0 || !dz.is_finite() {
            return self.leg(from, to, speed);
        }
        let h = dist(from, to);
        let h = if h.is_finite() { h } else { 0.0 };
        let len = h.hypot(dz);
        let k = &self.kin;
        let lim = Limits {
            speed: kinematic_limit(h, dz, speed, k.climb_speed, k.descent_speed),
            accel: kinematic_limit(h, dz, k.accel, self.fw.accel_up, self.fw.accel_down),
            jerk: k.jerk,
            jerk_time: self.fw.jerk_time_s,
        };
        Leg {
            mv: Move::new(len, &lim),
            dir: [(to.x - from.x) / len, (to.y - from.y) / len, dz / len],
        }
    }

    /// The overlap of two legs at a pass-through corner, s.
    fn corner(&self, a: &Leg, b: &Leg) -> f64 {
        let blend = Blend {
            radius: self.radius,
            accel_corner: 2.0 * self.kin.accel,
            accel_z: self.fw.accel_up.min(self.fw.accel_down),
        };
        corner_overlap(&a.mv, a.dir, &b.mv, b.dir, &blend)
    }

    /// A leg's share of the flight: its move, less half of each corner
    /// overlap it takes part in, plus the settling when it ends stopped.
    fn leg_share(&self, leg: &Leg, tau_in: f64, tau_out: f64, stops: bool) -> f64 {
        let settle = if stops && leg.mv.duration() > 0.0 {
            self.fw.settle_s
        } else {
            0.0
        };
        leg.mv.duration() - 0.5 * tau_in - 0.5 * tau_out + settle
    }

    /// Metres before a pass-through waypoint `at` where the firmware
    /// completes it, flying `from → at` at `speed` and then on to `next` at
    /// `next_speed` (level legs): where ArduPilot starts its blend into the
    /// next leg (the distance the braking target has left then; a DO item
    /// after `at` acts there). 0 when the legs do not blend.
    pub fn pass_through_m(&self, from: Pt, at: Pt, next: Pt, speed: f64, next_speed: f64) -> f64 {
        let a = self.leg(from, at, speed);
        let b = self.leg(at, next, next_speed);
        let tau = self.corner(&a, &b);
        if !positive(tau) {
            return 0.0;
        }
        // the braking mirrors the ramp: its last τ cover the ramp's first τ
        a.mv.ramp.at(tau.min(a.mv.ramp.duration())).0
    }

    /// Ground to spray altitude (`NAV_TAKEOFF`), s.
    pub fn takeoff_s(&self) -> f64 {
        let speed = self.fw.takeoff_speed.unwrap_or(self.kin.climb_speed);
        self.fw.takeoff_ground_s + Move::new(self.altitude, &self.vertical_up(speed)).duration()
    }

    /// Flies `path` (≥ 2 points, ENU m, at spray altitude, cruise speed),
    /// stopped at both ends, interior vertices pass-through corners, s.
    /// A path of fewer than 2 points takes no time.
    pub fn path_s(&self, path: &[Pt]) -> f64 {
        let mut total = 0.0;
        let mut tau_in = 0.0;
        let mut leg = match path {
            [a, b, ..] => self.leg(*a, *b, self.speed),
            _ => return 0.0,
        };
        for k in 1..path.len() {
            // the next leg, if this vertex is a pass-through corner (as in
            // `predict`: the next vertex is elsewhere)
            let next = path
                .get(k + 1)
                .filter(|p| dist(**p, path[k]) > SAME_PLACE_M)
                .map(|p| self.leg(path[k], *p, self.speed));
            let tau_out = next.as_ref().map_or(0.0, |n| self.corner(&leg, n));
            total += self.leg_share(&leg, tau_in, tau_out, next.is_none());
            tau_in = tau_out;
            leg = match (next, path.get(k + 1)) {
                (Some(n), _) => n,
                (None, Some(p)) => self.leg(path[k], *p, self.speed),
                (None, None) => break,
            };
        }
        total
    }

    /// The time spent at a spray point after its waypoint is reached (PX4's
    /// settle hold before the pump ON, then the loiter as the mission
    /// builder writes it and the autopilot rounds it), s.
    pub fn dwell_s(&self, hover_s: f64) -> f64 {
        self.spot_settle + self.loiter_item_s(self.loiter_param(hover_s))
    }

    /// `NAV_LOITER_TIME` param1 as the mission builder writes `hover_s`
    /// (ArduPilot: rounded up to whole seconds; PX4: the f32 at or above).
    fn loiter_param(&self, hover_s: f64) -> f32 {
        if !positive(hover_s) {
            return 0.0;
        }
        if self.fw.whole_second_loiter {
            hover_s.ceil() as f32
        } else {
            let mut f = hover_s as f32;
            if f64::from(f) < hover_s && f.is_finite() {
                f = f32::from_bits(f.to_bits() + 1);
            }
            f
        }
    }

    /// How long the autopilot loiters for a `NAV_LOITER_TIME` param1, s.
    fn loiter_item_s(&self, param1: f32) -> f64 {
        let p = f64::from(param1);
        if !positive(p) || !p.is_finite() {
            return 0.0;
        }
        if self.fw.whole_second_loiter {
            p.floor()
        } else {
            p
        }
    }

    /// From the last waypoint (stopped, at spray altitude) to landed and
    /// disarmed at home, by `vehicle.finish`; `from` is where the vehicle
    /// is, `home` the home position, s.
    pub fn finish_s(&self, from: Pt, home: Pt) -> f64 {
        let (landed, _) = match self.finish {
            Finish::Rtl => self.rtl_phases(from, home, self.altitude),
            Finish::Land => self.land_phases(from, home, self.speed, self.altitude),
        };
        landed + self.fw.disarm_s
    }

    /// The last leg of a sortie, its planned `path` from the last spray
    /// point to home (≥ 2 points): the mission flies its detour vertices as
    /// waypoints, stopping at the last one (the next item is the RTL or
    /// the landing), then [`TimeModel::finish_s`] from there, s. Equals
    /// `path_s(&path[..n - 1]) + finish_s(path[n - 2], path[n - 1])`.
    pub fn return_s(&self, path: &[Pt]) -> f64 {
        match path {
            [] | [_] => 0.0,
            [.., from, home] => {
                let n = path.len();
                self.path_s(&path[..n - 1]) + self.finish_s(*from, *home)
            }
        }
    }

    /// RTL from `from` at `alt` m above home (the spray altitude over flat
    /// ground): (to landed, the return altitude).
    fn rtl_phases(&self, from: Pt, home: Pt, alt: f64) -> (f64, f64) {
        let d = dist(from, home);
        let d = if d.is_finite() { d } else { 0.0 };
        let mut ret_alt = alt.max(self.kin.rtl_alt);
        if self.fw.rtl_cone_slope > 0.0 {
            let cone = (d * self.fw.rtl_cone_slope).max(alt + self.fw.rtl_cone_min_climb);
            ret_alt = alt.max(ret_alt.min(cone));
        }
        let climb = Leg {
            mv: Move::new(ret_alt - alt, &self.vertical_up(self.kin.climb_speed)),
            dir: [0.0, 0.0, 1.0],
        };
        let back = self.leg(from, home, self.kin.rtl_speed);
        let moving = climb.mv.duration() > 0.0 || back.mv.duration() > 0.0;
        let tau = if climb.mv.duration() > 0.0 && back.mv.duration() > 0.0 {
            self.corner(&climb, &back)
        } else {
            0.0
        };
        let mut t = climb.mv.duration() + back.mv.duration() - tau;
        if moving {
            t += self.fw.settle_s;
        }
        t += self.kin.rtl_loiter_s.max(0.0);
        t += self.descent_s(ret_alt) + self.fw.land_detect_s;
        (t, ret_alt)
    }

    /// `NAV_LAND` at `at` from `from` at spray altitude (`above` m above
    /// the ground there): (to landed, the horizontal part).
    fn land_phases(&self, from: Pt, at: Pt, speed: f64, above: f64) -> (f64, f64) {
        let leg = self.leg(from, at, speed);
        let fly = self.leg_share(&leg, 0.0, 0.0, true);
        (fly + self.descent_s(above) + self.fw.land_detect_s, fly)
    }

    /// The landing descent from `h` m above home to touchdown, s: the
    /// descent speed high up, the landing speed below `land_alt_low`, and
    /// in between ArduPilot's square-root slow-down toward `land_alt_low`
    /// (PX4: speed linear in height from `MPC_LAND_ALT1` down to
    /// `MPC_LAND_ALT2`); plus reaching the first speed from the hover.
    fn descent_s(&self, h: f64) -> f64 {
        let k = &self.kin;
        let a = self.fw.accel_down;
        let v_land = k.land_speed;
        let v_high = k.descent_speed.max(v_land);
        if !positive(h) || !h.is_finite() || !positive(v_land) || !positive(a) {
            return 0.0;
        }
        let low = k.land_alt_low.max(0.0);
        // below `low`: the landing speed
        let mut t = h.min(low) / v_land;
        if h > low {
            t += match self.fw.land_alt_high {
                Some(high) => linear_slowdown_s(h - low, high.max(low) - low, v_land, v_high),
                None => sqrt_slowdown_s(h - low, self.fw.land_pos_p, a, v_land, v_high),
            };
        }
        let v0 = if h > low { v_high } else { v_land };
        t + v0 / (2.0 * a)
    }
}

/// Time to descend `x` m to the slow-down's bottom when the speed falls
/// linearly from `v_high` at `span` m above it to `v_land` there, s.
fn linear_slowdown_s(x: f64, span: f64, v_land: f64, v_high: f64) -> f64 {
    let mut t = 0.0;
    let top = x.min(span);
    if top > 0.0 {
        let v_top = v_land + (v_high - v_land) * top / span;
        // ∫ dx / v(x) with v linear in x
        t += if v_top > v_land {
            span / (v_high - v_land) * (v_top / v_land).ln()
        } else {
            top / v_land
        };
    }
    if x > span {
        t += (x - span) / v_high;
    }
    t
}

/// Time to descend `x` m toward a target height at the rate ArduPilot's
/// `sqrt_controller` asks (gain `p`, acceleration `a`: `p e` within `a/p²`
/// of the target, `sqrt(2 a (e - a/(2 p²)))` beyond) clamped to
/// `[v_land, v_high]`, down to the target, s.
fn sqrt_slowdown_s(x: f64, p: f64, a: f64, v_land: f64, v_high: f64) -> f64 {
    if !positive(p) {
        return x / v_high;
    }
    let lin = a / (p * p);
    // the height above the target where the controller asks for speed v
    let e_of = |v: f64| {
        if v <= p * lin {
            v / p
        } else {
            v * v / (2.0 * a) + lin / 2.0
        }
    };
    // time spent while the asked speed goes from v1 down to v0 (v0 < v1)
    let between = |v0: f64, v1: f64| -> f64 {
        let mut t = 0.0;
        let knee = p * lin;
        // linear part: e = v/p, de/v = dv/(p v)
        let (l0, l1) = (v0.min(knee), v1.min(knee));
        if l1 > l0 {
            t += (l1 / l0).ln() / p;
        }
        // square-root part: e = v²/(2a) + c, de/v = dv/a
        let (s0, s1) = (v0.max(knee), v1.max(knee));
        if s1 > s0 {
            t += (s1 - s0) / a;
        }
        t
    };
    let (e_land, e_high) = (e_of(v_land), e_of(v_high));
    let mut t = 0.0;
    // above e_high: the descent speed
    if x > e_high {
        t += (x - e_high) / v_high;
    }
    // e_land..e_high: the controller's own speed
    let v_top = if x >= e_high {
        v_high
    } else if x > e_land {
        // invert e_of
        if x <= lin {
            x * p
        } else {
            (2.0 * a * (x - lin / 2.0)).sqrt()
        }
    } else {
        v_land
    };
    if v_top > v_land {
        t += between(v_land, v_top);
    }
    // 0..e_land: the landing speed
    t + x.min(e_land) / v_land
}

/// When one mission item started and was reached, s from the mission start.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ItemTime {
    pub seq: usize,
    pub started_s: f64,
    pub reached_s: f64,
}

/// A mission's predicted times.
#[derive(Clone, Debug, PartialEq)]
pub struct Prediction {
    /// Mission start on the ground to landed and disarmed, s (to the last
    /// item when the mission does not land).
    pub total_s: f64,
    /// One entry per mission item, in order.
    pub items: Vec<ItemTime>,
}

/// The height of a navigation item above home's row, m, in the frames that
/// give one: AMSL (`MAV_FRAME_GLOBAL`, a mission lifted over a DEM: less
/// the home row's AMSL height) and above home (`GLOBAL_RELATIVE_ALT`).
/// None in other frames (the terrain frame: the vehicle's own terrain data
/// sets its height), where legs are priced level.
fn height_of(items: &[MissionItem], i: usize) -> Option<f64> {
    let it = items.get(i)?;
    match it.frame {
        frame::GLOBAL | frame::GLOBAL_INT => Some(f64::from(it.z) - f64::from(items.first()?.z)),
        frame::GLOBAL_RELATIVE_ALT | frame::GLOBAL_RELATIVE_ALT_INT => Some(f64::from(it.z)),
        _ => None,
    }
}

/// Where the vehicle is in height along a mission: the take-off's height
/// (the spray altitude over home) and the last navigation item's.
#[derive(Clone, Copy, Debug, Default)]
struct Heights {
    takeoff: Option<f64>,
    now: Option<f64>,
}

impl Heights {
    /// The climb (m, down negative) from here to item `i`; 0 where a
    /// height is unknown.
    fn dz_to(&self, items: &[MissionItem], i: usize) -> f64 {
        self.dz(self.now, height_of(items, i))
    }

    fn dz(&self, from: Option<f64>, to: Option<f64>) -> f64 {
        match (from, to) {
            (Some(a), Some(b)) => b - a,
            _ => 0.0,
        }
    }

    /// The climb from item `i` to item `k`.
    fn dz_between(&self, items: &[MissionItem], i: usize, k: usize) -> f64 {
        self.dz(height_of(items, i), height_of(items, k))
    }

    /// The vehicle's height above home now: the spray altitude, less what
    /// it went down since the take-off.
    fn above_home(&self, altitude: f64) -> f64 {
        match (self.takeoff, self.now) {
            (Some(t), Some(n)) if n != t => altitude + (n - t),
            _ => altitude,
        }
    }

    /// The vehicle's height above the ground of a `NAV_LAND` at item `i`
    /// (AMSL: its height is the ground's there).
    fn above_land(&self, items: &[MissionItem], i: usize, altitude: f64) -> f64 {
        let now = self.above_home(altitude);
        match items.get(i).map(|it| it.frame) {
            Some(frame::GLOBAL | frame::GLOBAL_INT) => now - height_of(items, i).unwrap_or(0.0),
            _ => now,
        }
    }

    fn reach(&mut self, items: &[MissionItem], i: usize) {
        self.now = height_of(items, i);
    }
}

/// The next navigation item after `i` and the speed in effect when it
/// starts (the DO_CHANGE_SPEED items in between applied).
fn next_nav(
    items: &[MissionItem],
    i: usize,
    mut speed: f64,
    model: &TimeModel,
) -> Option<(usize, f64)> {
    for (k, it) in items.iter().enumerate().skip(i + 1) {
        match it.command {
            cmd::DO_CHANGE_SPEED => speed = model.speed_of(it, speed),
            c if c < 100 => return Some((k, speed)),
            _ => {}
        }
    }
    None
}

impl TimeModel {
    /// The speed after a `DO_CHANGE_SPEED` (param2 m/s; not positive:
    /// unchanged). The f32 of the vehicle's own speed is its speed.
    fn speed_of(&self, it: &MissionItem, current: f64) -> f64 {
        let s = f64::from(it.param2);
        if !positive(s) || !s.is_finite() {
            current
        } else if (s - self.speed).abs() <= 1e-6 * self.speed.abs() {
            self.speed
        } else {
            s
        }
    }
}

/// The whole mission, item by item, from the mission start on the ground to
/// landed and disarmed; `enu[seq]` is the item's ENU position (`None` for DO
/// items / RTL), as [`crate::mission::build::BuiltMission`] gives them.
/// Row 0 (home) is not flown. Legs fly at the spray altitude at the speed of
/// the last `DO_CHANGE_SPEED` (the vehicle's speed before any); a waypoint
/// is a pass-through corner when it holds 0 s and the next navigation item
/// is a waypoint elsewhere (ArduPilot's rule), a stop otherwise.
pub fn predict(model: &TimeModel, items: &[MissionItem], enu: &[Option<Pt>]) -> Prediction {
    let at = |i: usize| enu.get(i).copied().flatten();
    let home = at(0);
    let mut pos = home;
    let mut speed = model.speed;
    let mut t = 0.0;
    let mut tau_in = 0.0;
    let mut landed = false;
    let mut hz = Heights::default();
    let mut out = Vec::with_capacity(items.len());
    for (i, it) in items.iter().enumerate() {
        let started = t;
        if i > 0 && !landed {
            match it.command {
                cmd::NAV_TAKEOFF => {
                    t += model.takeoff_s();
                    pos = at(i).or(pos);
                    tau_in = 0.0;
                    hz.reach(items, i);
                    hz.takeoff = hz.now;
                }
                cmd::NAV_WAYPOINT => {
                    if let (Some(from), Some(to)) = (pos, at(i)) {
                        let leg = model.leg3(from, to, hz.dz_to(items, i), speed);
                        let hold = model.loiter_item_s(it.param1);
                        let next = next_nav(items, i, speed, model).and_then(|(k, v)| {
                            let pass = hold == 0.0
                                && items[k].command == cmd::NAV_WAYPOINT
                                && at(k).is_some_and(|p| dist(p, to) > SAME_PLACE_M);
                            pass.then(|| {
                                at(k).map(|p| model.leg3(to, p, hz.dz_between(items, i, k), v))
                            })
                            .flatten()
                        });
                        let tau_out = next.as_ref().map_or(0.0, |n| model.corner(&leg, n));
                        t += model.leg_share(&leg, tau_in, tau_out, next.is_none()) + hold;
                        tau_in = tau_out;
                        pos = Some(to);
                        hz.reach(items, i);
                    }
                }
                cmd::NAV_LOITER_TIME => {
                    if let (Some(from), Some(to)) = (pos, at(i)) {
                        // fly there first if the loiter is elsewhere
                        let leg = model.leg3(from, to, hz.dz_to(items, i), speed);
                        t += model.leg_share(&leg, tau_in, 0.0, true);
                        pos = Some(to);
                        hz.reach(items, i);
                    }
                    tau_in = 0.0;
                    t += model.loiter_item_s(it.param1);
                }
                cmd::NAV_RETURN_TO_LAUNCH => {
                    if let (Some(from), Some(h)) = (pos, home) {
                        t += model.rtl_phases(from, h, hz.above_home(model.altitude)).0;
                        pos = Some(h);
                    }
                    landed = true;
                }
                cmd::NAV_LAND => {
                    if let Some(from) = pos {
                        let to = at(i).unwrap_or(from);
                        let above = hz.above_land(items, i, model.altitude);
                        t += model.land_phases(from, to, speed, above).0;
                        pos = Some(to);
                    }
                    landed = true;
                }
                cmd::DO_CHANGE_SPEED => speed = model.speed_of(it, speed),
                _ => {}
            }
        }
        out.push(ItemTime {
            seq: usize::from(it.seq),
            started_s: started,
            reached_s: t,
        });
    }
    Prediction {
        total_s: if landed { t + model.fw.disarm_s } else { t },
        items: out,
    }
}

/// One straight move of the flown track: the target leaves `from` at
/// `start_s` and moves toward `to` along its S-curve ([`Move`]).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FlownLeg {
    /// The NAV item the move flies to.
    pub seq: usize,
    pub start_s: f64,
    pub from: Pt,
    pub to: Pt,
    mv: Move,
    /// The horizontal share of the move's length (1 on a level leg).
    level: f64,
}

impl FlownLeg {
    fn end_s(&self) -> f64 {
        self.start_s + self.mv.duration()
    }

    /// (horizontal metres from `from`, horizontal speed) `dt` seconds after
    /// the start.
    fn at(&self, dt: f64) -> (f64, f64) {
        let (x, v) = self.along(dt);
        if self.level == 1.0 {
            (x, v)
        } else {
            (x * self.level, v * self.level)
        }
    }

    /// (metres along the 3D move, speed along it) `dt` seconds after the start.
    fn along(&self, dt: f64) -> (f64, f64) {
        let r = &self.mv.ramp;
        let (rd, d) = (r.duration(), self.mv.duration());
        let len = 2.0 * r.distance() + r.peak * self.mv.cruise;
        if dt <= 0.0 {
            (0.0, 0.0)
        } else if dt >= d {
            (len, 0.0)
        } else if dt <= rd {
            let (x, v, _) = r.at(dt);
            (x, v)
        } else if dt <= rd + self.mv.cruise {
            (r.distance() + r.peak * (dt - rd), r.peak)
        } else {
            let (x, v, _) = r.at(d - dt);
            (len - x, v)
        }
    }

    fn dir(&self) -> Pt {
        let l = dist(self.from, self.to);
        if l > 0.0 && l.is_finite() {
            Pt {
                x: (self.to.x - self.from.x) / l,
                y: (self.to.y - self.from.y) / l,
            }
        } else {
            Pt { x: 0.0, y: 0.0 }
        }
    }
}

/// The horizontal track the flight-time model flies a mission along: the
/// same legs, corner overlaps and stops as [`predict`], with each leg
/// started when the firmware starts it (a pass-through corner: the next
/// leg starts `τ` before this one stops, ArduPilot's blend; its waypoint is
/// complete then).
#[derive(Clone, Debug, PartialEq)]
pub struct Flown {
    pub legs: Vec<FlownLeg>,
    /// Per item: when the autopilot moves on from it, s from the mission
    /// start (a DO item acts at the completion of the NAV item before it).
    pub done_s: Vec<f64>,
    /// Where the horizontal flight ends (the return or landing starts), s.
    pub end_s: f64,
    /// Where the vehicle is before the first leg.
    pub start: Pt,
}

impl Flown {
    /// The target's position and ground speed at `t` s.
    pub fn at(&self, t: f64) -> (Pt, f64) {
        let mut p = self.start;
        let (mut vx, mut vy) = (0.0, 0.0);
        for l in &self.legs {
            if l.start_s > t {
                break;
            }
            let (x, v) = l.at(t - l.start_s);
            let u = l.dir();
            p.x += u.x * x;
            p.y += u.y * x;
            vx += u.x * v;
            vy += u.y * v;
        }
        (p, vx.hypot(vy))
    }

    /// Samples every `dt` s from 0 to the end: (t, position, speed); a
    /// moving window over the legs (those ended are summed once).
    pub fn samples(&self, dt: f64) -> Vec<(f64, Pt, f64)> {
        let mut out = Vec::new();
        if dt.is_nan() || dt <= 0.0 || !self.end_s.is_finite() {
            return out;
        }
        let n = (self.end_s / dt).ceil().max(0.0) as usize;
        let mut lo = 0;
        let mut base = self.start;
        for k in 0..=n {
            let t = (k as f64 * dt).min(self.end_s);
            while lo < self.legs.len() && self.legs[lo].end_s() <= t {
                base = self.legs[lo].to;
                lo += 1;
            }
            let mut p = base;
            let (mut vx, mut vy) = (0.0, 0.0);
            for l in &self.legs[lo..] {
                if l.start_s > t {
                    break;
                }
                let (x, v) = l.at(t - l.start_s);
                let u = l.dir();
                p.x += u.x * x;
                p.y += u.y * x;
                vx += u.x * v;
                vy += u.y * v;
            }
            out.push((t, p, vx.hypot(vy)));
        }
        out
    }
}

/// The horizontal share of a leg's length: 1 on a level leg.
fn level_share(leg: &Leg) -> f64 {
    if leg.dir[2] == 0.0 {
        1.0
    } else {
        leg.dir[0].hypot(leg.dir[1])
    }
}

/// The track [`predict`] times (see [`Flown`]); the total to the end of the
/// horizontal flight equals `predict`'s time there.
pub fn flown(model: &TimeModel, items: &[MissionItem], enu: &[Option<Pt>]) -> Flown {
    let at = |i: usize| enu.get(i).copied().flatten();
    let home = at(0).unwrap_or(Pt { x: 0.0, y: 0.0 });
    let mut pos = at(0);
    let mut speed = model.speed;
    // when the next leg starts (the last NAV item done)
    let mut t = 0.0;
    let mut legs = Vec::new();
    let mut done = Vec::with_capacity(items.len());
    let mut end = None;
    let mut hz = Heights::default();
    for (i, it) in items.iter().enumerate() {
        if i > 0 && end.is_none() {
            match it.command {
                cmd::NAV_TAKEOFF => {
                    t += model.takeoff_s();
                    pos = at(i).or(pos);
                    hz.reach(items, i);
                    hz.takeoff = hz.now;
                }
                cmd::NAV_WAYPOINT => {
                    if let (Some(from), Some(to)) = (pos, at(i)) {
                        let leg = model.leg3(from, to, hz.dz_to(items, i), speed);
                        let hold = model.loiter_item_s(it.param1);
                        let next = next_nav(items, i, speed, model).and_then(|(k, v)| {
                            let pass = hold == 0.0
                                && items[k].command == cmd::NAV_WAYPOINT
                                && at(k).is_some_and(|p| dist(p, to) > SAME_PLACE_M);
                            pass.then(|| {
                                at(k).map(|p| model.leg3(to, p, hz.dz_between(items, i, k), v))
                            })
                            .flatten()
                        });
                        let d = leg.mv.duration();
                        if d > 0.0 {
                            legs.push(FlownLeg {
                                seq: i,
                                start_s: t,
                                from,
                                to,
                                mv: leg.mv,
                                level: level_share(&leg),
                            });
                        }
                        t += match &next {
                            Some(n) => d - model.corner(&leg, n),
                            None => model.leg_share(&leg, 0.0, 0.0, true) + hold,
                        };
                        pos = Some(to);
                        hz.reach(items, i);
                    }
                }
                cmd::NAV_LOITER_TIME => {
                    if let (Some(from), Some(to)) = (pos, at(i)) {
                        let leg = model.leg3(from, to, hz.dz_to(items, i), speed);
                        if leg.mv.duration() > 0.0 {
                            legs.push(FlownLeg {
                                seq: i,
                                start_s: t,
                                from,
                                to,
                                mv: leg.mv,
                                level: level_share(&leg),
                            });
                        }
                        t += model.leg_share(&leg, 0.0, 0.0, true);
                        pos = Some(to);
                        hz.reach(items, i);
                    }
                    t += model.loiter_item_s(it.param1);
                }
                cmd::NAV_RETURN_TO_LAUNCH | cmd::NAV_LAND => end = Some(t),
                cmd::DO_CHANGE_SPEED => speed = model.speed_of(it, speed),
                _ => {}
            }
        }
        done.push(t);
    }
    Flown {
        start: legs.first().map_or(home, |l| l.from),
        legs,
        done_s: done,
        end_s: end.unwrap_or(t),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geom::pt;
    use crate::plan::testutil;
    use proptest::prelude::*;

    /// Home, the take-off and one waypoint 100 m east, `dz` m above the
    /// take-off, in AMSL (frame 0) over ground at 50 m: (items, positions).
    fn sloped(dz: f64) -> (Vec<MissionItem>, Vec<Option<Pt>>) {
        let alt = 6.0;
        let mut items = vec![
            MissionItem {
                z: 50.0,
                ..MissionItem::new(frame::GLOBAL, cmd::NAV_WAYPOINT)
            },
            MissionItem {
                z: (50.0 + alt) as f32,
                ..MissionItem::new(frame::GLOBAL, cmd::NAV_TAKEOFF)
            },
            MissionItem {
                z: (50.0 + alt + dz) as f32,
                ..MissionItem::new(frame::GLOBAL, cmd::NAV_WAYPOINT)
            },
        ];
        for (k, it) in items.iter_mut().enumerate() {
            it.seq = k as u16;
        }
        let enu = vec![Some(pt(0.0, 0.0)), Some(pt(0.0, 0.0)), Some(pt(100.0, 0.0))];
        (items, enu)
    }

    /// Seconds from the take-off done to the waypoint reached.
    fn leg_s(m: &TimeModel, dz: f64) -> f64 {
        let (items, enu) = sloped(dz);
        let p = predict(m, &items, &enu);
        p.items[2].reached_s - p.items[1].reached_s
    }

    #[test]
    fn sloped_legs_fly_at_the_speed_the_vertical_limits_leave() {
        for autopilot in [Autopilot::ArduPilot, Autopilot::Px4] {
            let m = model_at(autopilot, 6.0, Finish::Rtl);
            let k = m.kin;
            let level = leg_s(&m, 0.0);
            // a gentle slope (10 %) keeps the horizontal speed: about the level time
            let gentle = leg_s(&m, 10.0);
            assert!(
                (gentle - level).abs() < 0.5,
                "{autopilot:?}: {gentle} vs {level}"
            );
            // 60 %: the climb limit holds the horizontal speed at climb / 0.6,
            // the descent limit at descent / 0.6
            let up = leg_s(&m, 60.0);
            let down = leg_s(&m, -60.0);
            let (v_up, v_down) = (k.climb_speed / 0.6, k.descent_speed / 0.6);
            assert!(v_up < 6.0 && v_down < v_up, "{autopilot:?}");
            assert!(
                up >= 100.0 / v_up && up < 100.0 / v_up + 6.0,
                "{autopilot:?}: {up}"
            );
            assert!(
                down >= 100.0 / v_down && down < 100.0 / v_down + 6.0,
                "{autopilot:?}: {down}"
            );
            assert!(
                level < 100.0 / 6.0 + 6.0 && up > level + 1.0,
                "{autopilot:?}: level {level}, up {up}"
            );
            // the flown track's horizontal part ends on the waypoint
            let (items, enu) = sloped(60.0);
            let f = flown(&m, &items, &enu);
            let (end, v) = f.at(f.end_s + 1.0);
            assert!(dist(end, pt(100.0, 0.0)) < 1e-6, "{autopilot:?}: {end:?}");
            assert_eq!(v, 0.0);
            let (_, cruise) = f.at(f.legs[0].start_s + 0.5 * f.legs[0].mv.duration());
            assert!(
                (cruise - v_up).abs() < 1e-6,
                "{autopilot:?}: {cruise} vs {v_up}"
            );
        }
    }

    #[test]
    fn relative_frame_missions_are_priced_level() {
        // the flat missions' frame: the same heights, no climb
        let m = model_at(Autopilot::ArduPilot, 6.0, Finish::Rtl);
        let (mut items, enu) = sloped(0.0);
        let amsl = predict(&m, &items, &enu).total_s;
        for it in &mut items {
            it.frame = frame::GLOBAL_RELATIVE_ALT;
            it.z = if it.command == cmd::NAV_WAYPOINT && it.seq == 0 {
                0.0
            } else {
                6.0
            };
        }
        assert_eq!(predict(&m, &items, &enu).total_s, amsl);
    }

    fn model(autopilot: Autopilot) -> TimeModel {
        let mut v = testutil::barn_problem().vehicle;
        v.autopilot = autopilot;
        v.kinematics = Kinematics::defaults(autopilot);
        TimeModel::new(&v)
    }

    #[test]
    fn the_return_flies_at_the_rtl_speed_not_the_mission_speed() {
        let mut v = testutil::barn_problem().vehicle;
        v.finish = crate::scenario::model::Finish::Rtl;
        let (from, home) = (pt(300.0, 0.0), pt(0.0, 0.0));
        let at = |rtl: f64, mission: f64| {
            let mut v = v.clone();
            v.kinematics.rtl_speed = rtl;
            v.speed = mission;
            TimeModel::new(&v).finish_s(from, home)
        };
        // the mission's own speed does not change the way home
        assert_eq!(at(10.0, 3.0), at(10.0, 8.0));
        // half the return speed: 300 m take about 30 s more (less what
        // the slower vehicle saves accelerating and braking)
        let slower = at(5.0, 5.0) - at(10.0, 5.0);
        assert!((25.0..30.0).contains(&slower), "{slower}");
    }

    #[test]
    fn longer_legs_never_take_less() {
        for ap in [Autopilot::ArduPilot, Autopilot::Px4] {
            let m = model(ap);
            let mut last = 0.0;
            for i in 1..400 {
                let l = f64::from(i) * 0.5;
                let t = m.path_s(&[pt(0.0, 0.0), pt(l, 0.0)]);
                assert!(t >= last, "{ap:?}: {l} m in {t} s, shorter took {last}");
                last = t;
            }
        }
    }

    #[test]
    fn more_hover_never_shorter() {
        for ap in [Autopilot::ArduPilot, Autopilot::Px4] {
            let m = model(ap);
            let mut last = 0.0;
            for i in 0..100 {
                let h = f64::from(i) * 0.25;
                let d = m.dwell_s(h);
                assert!(d >= last && d >= h, "{ap:?}: hover {h} dwell {d}");
                last = d;
            }
        }
        let m = model(Autopilot::ArduPilot);
        assert_eq!(m.dwell_s(2.5), 3.0, "ardupilot keeps whole seconds");
        assert_eq!(m.dwell_s(0.0), 0.0);
        assert_eq!(m.dwell_s(f64::NAN), 0.0);
    }

    #[test]
    fn a_detour_corner_costs_less_than_a_stop() {
        let m = model(Autopilot::ArduPilot);
        let (a, b, c) = (pt(0.0, 0.0), pt(50.0, 0.0), pt(50.0, 50.0));
        let through = m.path_s(&[a, b, c]);
        let stopped = m.path_s(&[a, b]) + m.path_s(&[b, c]);
        let straight = m.path_s(&[a, c]);
        assert!(through < stopped, "{through} vs {stopped}");
        assert!(through > straight, "{through} vs {straight}");
    }

    fn model_at(autopilot: Autopilot, speed: f64, finish: Finish) -> TimeModel {
        let mut v = testutil::barn_problem().vehicle;
        v.autopilot = autopilot;
        v.kinematics = Kinematics::defaults(autopilot);
        v.speed = speed;
        v.finish = finish;
        TimeModel::new(&v)
    }

    /// A mission as the builder lays it out: home, takeoff, speed, then
    /// per stop its detour waypoints, the spray waypoint, pump on, loiter,
    /// pump off; then the finish.
    fn mission(
        home: Pt,
        stops: &[(Vec<Pt>, Pt, f64)],
        last: &[Pt],
        m: &TimeModel,
        speed: f64,
        finish: Finish,
    ) -> (Vec<MissionItem>, Vec<Option<Pt>>) {
        use crate::mission::item::frame;
        let mut items = Vec::new();
        let mut enu = Vec::new();
        let mut push = |c: u16, p1: f32, p2: f32, at: Option<Pt>| {
            items.push(MissionItem {
                seq: items.len() as u16,
                param1: p1,
                param2: p2,
                ..MissionItem::new(frame::GLOBAL_RELATIVE_ALT, c)
            });
            enu.push(at);
        };
        push(cmd::NAV_WAYPOINT, 0.0, 0.0, Some(home));
        push(cmd::NAV_TAKEOFF, 0.0, 0.0, Some(home));
        push(cmd::DO_CHANGE_SPEED, 1.0, speed as f32, None);
        for (detours, at, hover) in stops {
            for d in detours {
                push(cmd::NAV_WAYPOINT, 0.0, 0.0, Some(*d));
            }
            // PX4's settle hold before the pump ON, as the builder writes it
            push(cmd::NAV_WAYPOINT, m.spot_settle as f32, 0.0, Some(*at));
            push(cmd::DO_SET_SERVO, 9.0, 1900.0, None);
            push(cmd::NAV_LOITER_TIME, m.loiter_param(*hover), 0.0, Some(*at));
            push(cmd::DO_SET_SERVO, 9.0, 1100.0, None);
        }
        for d in last {
            push(cmd::NAV_WAYPOINT, 0.0, 0.0, Some(*d));
        }
        match finish {
            Finish::Rtl => push(cmd::NAV_RETURN_TO_LAUNCH, 0.0, 0.0, None),
            Finish::Land => push(cmd::NAV_LAND, 0.0, 0.0, Some(home)),
        }
        (items, enu)
    }

    fn xy() -> impl Strategy<Value = Pt> {
        (-300.0f64..300.0, -300.0f64..300.0).prop_map(|(x, y)| pt(x, y))
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(64))]

        /// Never faster than cruising the whole length, corners never dearer
        /// than stopping at them.
        #[test]
        fn a_path_is_between_cruising_and_stopping(
            path in proptest::collection::vec(xy(), 2..7),
            speed in 0.5f64..15.0,
            px4 in proptest::bool::ANY,
        ) {
            let ap = if px4 { Autopilot::Px4 } else { Autopilot::ArduPilot };
            let m = model_at(ap, speed, Finish::Rtl);
            let t = m.path_s(&path);
            let len = crate::geom::path_length(&path);
            prop_assert!(t.is_finite());
            prop_assert!(t >= len / speed - 1e-9, "{t} s for {len} m at {speed} m/s");
            let stops: f64 = path.windows(2).map(|w| m.path_s(w)).sum();
            prop_assert!(t <= stops + 1e-9, "{t} s through, {stops} s stopping");
        }

        /// `predict` on a mission is the sum of the primitives.
        #[test]
        fn predict_is_the_primitives(
            home in xy(),
            stops in proptest::collection::vec(
                (proptest::collection::vec(xy(), 0..3), xy(), 0.0f64..6.0), 1..5),
            last in proptest::collection::vec(xy(), 0..3),
            speed in 1.0f64..12.0,
            px4 in proptest::bool::ANY,
            land in proptest::bool::ANY,
        ) {
            let ap = if px4 { Autopilot::Px4 } else { Autopilot::ArduPilot };
            let finish = if land { Finish::Land } else { Finish::Rtl };
            let m = model_at(ap, speed, finish);
            let (items, enu) = mission(home, &stops, &last, &m, speed, finish);
            let p = predict(&m, &items, &enu);
            let mut sum = m.takeoff_s();
            let mut from = home;
            for (detours, at, hover) in &stops {
                let mut path = vec![from];
                path.extend(detours.iter().copied());
                path.push(*at);
                sum += m.path_s(&path) + m.dwell_s(*hover);
                from = *at;
            }
            let mut path = vec![from];
            path.extend(last.iter().copied());
            path.push(home);
            sum += m.return_s(&path);
            prop_assert!((p.total_s - sum).abs() <= 1e-9 * sum, "predict {} s, primitives {sum} s", p.total_s);
            // the items are in order and each takes no negative time
            let mut t = 0.0;
            for it in &p.items {
                prop_assert!(it.started_s >= t - 1e-9 && it.reached_s >= it.started_s - 1e-9);
                t = it.reached_s;
            }
        }
    }

    #[test]
    fn a_repeated_vertex_is_a_stop() {
        let m = model(Autopilot::ArduPilot);
        let (a, b, c) = (pt(0.0, 0.0), pt(50.0, 0.0), pt(50.0, 50.0));
        let stopped = m.path_s(&[a, b]) + m.path_s(&[b, c]);
        assert!((m.path_s(&[a, b, b, c]) - stopped).abs() < 1e-12);
    }

    #[test]
    fn degenerate_paths_take_no_time() {
        let m = model(Autopilot::ArduPilot);
        assert_eq!(m.path_s(&[]), 0.0);
        assert_eq!(m.path_s(&[pt(1.0, 1.0)]), 0.0);
        assert_eq!(m.path_s(&[pt(1.0, 1.0), pt(1.0, 1.0)]), 0.0);
        assert!(m.path_s(&[pt(0.0, 0.0), pt(f64::NAN, 0.0)]).is_finite());
    }

    #[test]
    fn descent_slows_below_the_landing_altitudes() {
        for ap in [Autopilot::ArduPilot, Autopilot::Px4] {
            let m = model(ap);
            let k = m.kin;
            // below land_alt_low: the landing speed
            let t = m.descent_s(k.land_alt_low) - m.descent_s(0.5 * k.land_alt_low);
            assert!(
                (t - 0.5 * k.land_alt_low / k.land_speed).abs() < 1e-9,
                "{ap:?}"
            );
            // high up: the descent speed
            let t = m.descent_s(200.0) - m.descent_s(100.0);
            assert!((t - 100.0 / k.descent_speed).abs() < 1e-9, "{ap:?}");
            let mut last = 0.0;
            for i in 0..200 {
                let d = m.descent_s(f64::from(i) * 0.5);
                assert!(d >= last, "{ap:?}");
                last = d;
            }
        }
    }
}
