//! Plan -> mission items, fence and rally (pure).
//!
//! The item pattern (issue 3):
//! - seq 0: home, frame `GLOBAL` (0), altitude AMSL (`origin.alt`: home is the ENU origin's height);
//! - `NAV_TAKEOFF` (22) at home to `vehicle.altitude`, frame `GLOBAL_RELATIVE_ALT` (3);
//! - `DO_CHANGE_SPEED` (178): param1 1 (ground speed), param2 `vehicle.speed`, param3 -1 (throttle unchanged);
//! - `NAV_WAYPOINT` (16) per detour vertex: hold 0, acceptance radius 0 (the autopilot's default), pass radius 0;
//! - at each spray point: `NAV_WAYPOINT`, pump ON, `NAV_LOITER_TIME` (19) for `hover_s`, pump OFF;
//!   on PX4 that `NAV_WAYPOINT` has param2 (acceptance radius) `vehicle.point_accept_radius`
//!   and param1 (hold) the settle time `mission::reach::spot_settle_s` (PX4 takes the
//!   radius while still braking: the pump ON waits until it is at rest);
//! - `NAV_RETURN_TO_LAUNCH` (20), or `NAV_LAND` (21) at home.
//!
//! A DO item runs when the NAV item before it completes, on both autopilots,
//! so the pump runs only during the loiter. Yaw params (param4 of 16, 19, 21
//! and 22) are NaN on PX4 ("keep the current heading mode", as QGC writes them)
//! and 0 on ArduPilot (which ignores them on a copter).
//!
//! ArduPilot keeps loiter times as whole seconds (it truncates): a fractional
//! `hover_s` is rounded up there, with a note.

use super::check::check_built;
use super::error::MissionError;
use super::item::{cmd, frame, MissionItem, MissionSet, ParamRequirement};
use super::pump;
use crate::geodesy::LocalFrame;
use crate::plan::{Plan, Stop};
use crate::scenario::model::{Autopilot, Finish, Problem, Pt};

/// Items an ArduPilot on a Pixhawk keeps without an SD card (about 700).
pub const ARDUPILOT_MAX_ITEMS: usize = 700;
/// PX4's default mission capacity.
pub const PX4_MAX_ITEMS: usize = 500;
/// ArduPilot stores a loiter time in 16 bits.
const ARDUPILOT_MAX_LOITER_S: f64 = 65_535.0;

/// A mission built from a plan, checked and ready to write or upload.
#[derive(Clone, Debug, PartialEq)]
pub struct BuiltMission {
    pub set: MissionSet,
    /// Things the operator should know, e.g. "spray point P4: hover 2.5 s
    /// rounded up to 3 s for ardupilot (it keeps whole seconds)".
    pub notes: Vec<String>,
    /// Vehicle parameters the pump method relies on.
    pub params: Vec<ParamRequirement>,
    /// ENU position of each mission item (index = seq); `None` for items
    /// without a position (DO items, RTL).
    pub enu: Vec<Option<Pt>>,
}

/// The mission capacity of `autopilot`, or `max_items` when given.
pub fn item_limit(autopilot: Autopilot, max_items: Option<usize>) -> (usize, String) {
    match (max_items, autopilot) {
        (Some(n), _) => (n, "set by --max-items".to_string()),
        (None, Autopilot::ArduPilot) => (
            ARDUPILOT_MAX_ITEMS,
            "ardupilot on a pixhawk without an sd card; --max-items overrides".to_string(),
        ),
        (None, Autopilot::Px4) => (
            PX4_MAX_ITEMS,
            "px4's default mission capacity; --max-items overrides".to_string(),
        ),
    }
}

/// Mission items in the making, with each one's ENU position (spot and
/// area missions alike).
pub(crate) struct Builder<'a> {
    pub(crate) frame: LocalFrame,
    pub(crate) problem: &'a Problem,
    pub(crate) items: Vec<MissionItem>,
    pub(crate) enu: Vec<Option<Pt>>,
}

impl<'a> Builder<'a> {
    pub(crate) fn new(problem: &'a Problem) -> Builder<'a> {
        Builder {
            frame: LocalFrame::new(problem.origin),
            problem,
            items: Vec::new(),
            enu: Vec::new(),
        }
    }

    /// Yaw of the navigation items: PX4 NaN (keep its heading), ArduPilot 0.
    pub(crate) fn yaw(&self) -> f32 {
        match self.problem.vehicle.autopilot {
            Autopilot::Px4 => f32::NAN,
            Autopilot::ArduPilot => 0.0,
        }
    }

    pub(crate) fn latlon(&self, p: Pt) -> Result<(i32, i32), MissionError> {
        latlon_e7(&self.frame, p).ok_or_else(|| MissionError::BadValue {
            seq: self.items.len(),
            reason: format!(
                "position ({:.3}, {:.3}) m does not convert to a valid latitude/longitude",
                p.x, p.y
            ),
        })
    }

    pub(crate) fn push(&mut self, mut it: MissionItem, at: Option<Pt>) {
        it.seq = self.items.len() as u16;
        self.items.push(it);
        self.enu.push(at);
    }

    pub(crate) fn nav(
        &mut self,
        command: u16,
        at: Pt,
        z: f32,
        params: [f32; 4],
    ) -> Result<(), MissionError> {
        let (x, y) = self.latlon(at)?;
        let it = MissionItem {
            param1: params[0],
            param2: params[1],
            param3: params[2],
            param4: params[3],
            x,
            y,
            z,
            ..MissionItem::new(frame::GLOBAL_RELATIVE_ALT, command)
        };
        self.push(it, Some(at));
        Ok(())
    }

    /// Items 0-2 of every mission: home (AMSL), the takeoff at home, the
    /// mission speed. Returns home's degrees × 1e7.
    pub(crate) fn start(&mut self) -> Result<(i32, i32), MissionError> {
        let home_e7 = self.takeoff()?;
        self.push(speed_item(self.problem.vehicle.speed), None);
        Ok(home_e7)
    }

    /// Home (seq 0) and `NAV_TAKEOFF`, without the speed item [`Self::start`]
    /// adds: the caller sets the first leg's speed.
    pub(crate) fn takeoff(&mut self) -> Result<(i32, i32), MissionError> {
        let v = &self.problem.vehicle;
        let home = self.problem.home;
        let (hx, hy) = self.latlon(home)?;
        self.push(
            MissionItem {
                current: 1,
                x: hx,
                y: hy,
                z: self.problem.origin.alt as f32,
                ..MissionItem::new(frame::GLOBAL, cmd::NAV_WAYPOINT)
            },
            Some(home),
        );
        let yaw = self.yaw();
        // param1 minimum pitch (fixed wing only)
        self.nav(
            cmd::NAV_TAKEOFF,
            home,
            v.altitude as f32,
            [0.0, 0.0, 0.0, yaw],
        )?;
        Ok((hx, hy))
    }

    /// The last item: RTL, or the landing at home.
    pub(crate) fn finish(&mut self) -> Result<(), MissionError> {
        match self.problem.vehicle.finish {
            Finish::Rtl => {
                self.push(
                    MissionItem::new(frame::MISSION, cmd::NAV_RETURN_TO_LAUNCH),
                    None,
                );
                Ok(())
            }
            // param1 abort altitude 0 (default), param2 0: no precision landing
            Finish::Land => {
                let yaw = self.yaw();
                self.nav(cmd::NAV_LAND, self.problem.home, 0.0, [0.0, 0.0, 0.0, yaw])
            }
        }
    }
}

/// `DO_CHANGE_SPEED`: param1 1 = ground speed, param2 m/s, param3 -1 =
/// throttle unchanged.
pub(crate) fn speed_item(speed: f64) -> MissionItem {
    MissionItem {
        param1: 1.0,
        param2: speed as f32,
        param3: -1.0,
        ..MissionItem::new(frame::MISSION, cmd::DO_CHANGE_SPEED)
    }
}

/// Degrees × 1e7 of an ENU point, or `None` if not finite or out of range.
pub fn latlon_e7(frame: &LocalFrame, p: Pt) -> Option<(i32, i32)> {
    let (lat, lon) = frame.pt_to_latlon(p);
    Some((deg_e7(lat, 90.0)?, deg_e7(lon, 180.0)?))
}

fn deg_e7(v: f64, max: f64) -> Option<i32> {
    if v.is_finite() && v.abs() <= max {
        Some((v * 1e7).round() as i32)
    } else {
        None
    }
}

/// The loiter time for spray point `idx` (its loiter will be item `seq`).
fn hover_seconds(
    problem: &Problem,
    idx: usize,
    seq: usize,
    notes: &mut Vec<String>,
) -> Result<f32, MissionError> {
    let sp = problem
        .spray_points
        .get(idx)
        .ok_or_else(|| MissionError::PlanMismatch(format!("no spray point {idx}")))?;
    let h = sp.hover_s;
    match problem.vehicle.autopilot {
        Autopilot::ArduPilot => {
            let up = h.ceil();
            if !(0.0..=ARDUPILOT_MAX_LOITER_S).contains(&up) {
                return Err(MissionError::BadValue {
                    seq,
                    reason: format!(
                        "spray point {}: hover {h} s is outside ardupilot's 0-65535 s",
                        sp.id
                    ),
                });
            }
            if up != h {
                notes.push(format!(
                    "spray point {}: hover {} s rounded up to {} s for ardupilot (it keeps whole seconds)",
                    sp.id, h, up
                ));
            }
            Ok(up as f32)
        }
        Autopilot::Px4 => {
            // never spray less than asked: round the f32 up if needed
            let mut f = h as f32;
            if f >= 0.0 && f64::from(f) < h {
                // the next f32 up (hover times are never negative)
                f = f32::from_bits(f.to_bits() + 1);
            }
            Ok(f)
        }
    }
}

/// Builds the mission, fence and rally for `plan`, checks it (see
/// [`super::check`]), and counts it against the item limit.
pub fn build(
    problem: &Problem,
    plan: &Plan,
    max_items: Option<usize>,
) -> Result<BuiltMission, MissionError> {
    let v = &problem.vehicle;
    pump::validate(&v.pump, v.autopilot)?;
    check_plan_shape(problem, plan)?;
    if !(v.altitude.is_finite() && v.altitude > 0.0) {
        return Err(MissionError::BadValue {
            seq: 1,
            reason: format!("takeoff altitude {} m is not above home", v.altitude),
        });
    }
    if !(v.speed.is_finite() && v.speed > 0.0) {
        return Err(MissionError::BadValue {
            seq: 2,
            reason: format!("speed {} m/s is not positive", v.speed),
        });
    }
    let mut notes = Vec::new();
    let mut b = Builder::new(problem);
    let alt = v.altitude as f32;
    let yaw = b.yaw();

    // 0: home (AMSL), 1: takeoff, 2: speed
    let (hx, hy) = b.start()?;
    let wp = [0.0, 0.0, 0.0, yaw];
    // PX4 accepts a waypoint within NAV_ACC_RAD (2 m): a spray point gets its
    // own acceptance radius, and PX4 takes it while still braking: the
    // waypoint holds the settle time (param1) before the pump ON.
    // ArduPilot Copter ignores param2 (it uses WPNAV_RADIUS).
    let spray_wp = match v.autopilot {
        Autopilot::Px4 => [
            super::reach::spot_settle_s(v) as f32,
            v.point_accept_radius as f32,
            0.0,
            yaw,
        ],
        Autopilot::ArduPilot => wp,
    };
    for leg in &plan.legs {
        let n = leg.path.len();
        for p in leg.path.iter().take(n.saturating_sub(1)).skip(1) {
            b.nav(cmd::NAV_WAYPOINT, *p, alt, wp)?;
        }
        match leg.to {
            Stop::Spray(i) => {
                let at = problem
                    .spray_points
                    .get(i)
                    .map(|s| s.at)
                    .ok_or_else(|| MissionError::PlanMismatch(format!("no spray point {i}")))?;
                // the loiter follows the waypoint and the pump ON
                let hover = hover_seconds(problem, i, b.items.len() + 2, &mut notes)?;
                b.nav(cmd::NAV_WAYPOINT, at, alt, spray_wp)?;
                b.push(pump::switch_item(&v.pump, true), None);
                // param2 0: no heading required, param3 0: radius (fixed wing), param4 yaw/xtrack
                b.nav(cmd::NAV_LOITER_TIME, at, alt, [hover, 0.0, 0.0, yaw])?;
                b.push(pump::switch_item(&v.pump, false), None);
            }
            Stop::Home => b.finish()?,
        }
    }

    let built = assemble(
        problem,
        Parts {
            frame: &b.frame,
            home_e7: (hx, hy),
            items: b.items,
            enu: b.enu,
            grown: &plan.grown,
            notes,
        },
        max_items,
    )?;
    check_built(problem, &built)?;
    Ok(built)
}

fn check_plan_shape(problem: &Problem, plan: &Plan) -> Result<(), MissionError> {
    let n = problem.spray_points.len();
    let mut seen = vec![0usize; n];
    let mut prev = Stop::Home;
    for (k, leg) in plan.legs.iter().enumerate() {
        if leg.from != prev {
            return Err(MissionError::PlanMismatch(format!(
                "leg {k} starts at {:?}, not where leg {} ended ({prev:?})",
                leg.from,
                k.wrapping_sub(1)
            )));
        }
        let end = match leg.to {
            Stop::Home => problem.home,
            Stop::Spray(i) => {
                let c = seen.get_mut(i).ok_or_else(|| {
                    MissionError::PlanMismatch(format!("leg {k} goes to spray point {i} of {n}"))
                })?;
                *c += 1;
                problem
                    .spray_points
                    .get(i)
                    .map(|s| s.at)
                    .unwrap_or(problem.home)
            }
        };
        match leg.path.last() {
            Some(p) if (p.x - end.x).hypot(p.y - end.y) <= 1e-6 => {}
            _ => {
                return Err(MissionError::PlanMismatch(format!(
                    "leg {k} path does not end at {:?}",
                    leg.to
                )))
            }
        }
        prev = leg.to;
    }
    if prev != Stop::Home || plan.legs.is_empty() {
        return Err(MissionError::PlanMismatch(
            "the route does not return home".to_string(),
        ));
    }
    if let Some(i) = seen.iter().position(|&c| c != 1) {
        let id = problem
            .spray_points
            .get(i)
            .map(|s| s.id.as_str())
            .unwrap_or("?");
        return Err(MissionError::PlanMismatch(format!(
            "spray point {id} is visited {} times",
            seen.get(i).copied().unwrap_or(0)
        )));
    }
    Ok(())
}

fn fence_item(command: u16, x: i32, y: i32, param1: f32) -> MissionItem {
    MissionItem {
        param1,
        x,
        y,
        ..MissionItem::new(frame::GLOBAL, command)
    }
}

/// What a builder made: the items, their positions, the notes.
pub(crate) struct Parts<'a> {
    pub(crate) frame: &'a LocalFrame,
    /// Home as lat/lon × 1e7.
    pub(crate) home_e7: (i32, i32),
    pub(crate) items: Vec<MissionItem>,
    pub(crate) enu: Vec<Option<Pt>>,
    pub(crate) grown: &'a [crate::plan::GrownObstacle],
    pub(crate) notes: Vec<String>,
}

/// The mission set every builder returns: its items counted against the
/// capacity (and MAVLink's 16-bit numbering), the geofence, the rally point
/// at home at the spray altitude, the pump's parameters. Not yet checked.
pub(crate) fn assemble(
    problem: &Problem,
    p: Parts,
    max_items: Option<usize>,
) -> Result<BuiltMission, MissionError> {
    let v = &problem.vehicle;
    let (limit, why) = item_limit(v.autopilot, max_items);
    if p.items.len() > limit {
        return Err(MissionError::TooManyItems {
            count: p.items.len(),
            limit,
            why,
        });
    }
    if p.items.len() > usize::from(u16::MAX) {
        return Err(MissionError::TooManyItems {
            count: p.items.len(),
            limit: usize::from(u16::MAX),
            why: "mavlink numbers items with 16 bits".to_string(),
        });
    }
    let fence = build_fence(p.frame, problem, p.grown)?;
    let rally = vec![MissionItem {
        x: p.home_e7.0,
        y: p.home_e7.1,
        z: v.altitude as f32,
        ..MissionItem::new(frame::GLOBAL_RELATIVE_ALT, cmd::NAV_RALLY_POINT)
    }];
    Ok(BuiltMission {
        set: MissionSet {
            autopilot: Some(v.autopilot),
            mission: p.items,
            fence,
            rally,
        },
        notes: p.notes,
        params: pump::required_params(&v.pump),
        enu: p.enu,
    })
}

pub(crate) fn build_fence(
    frame: &LocalFrame,
    problem: &Problem,
    grown: &[crate::plan::GrownObstacle],
) -> Result<Vec<MissionItem>, MissionError> {
    let bad = |what: String| MissionError::BadValue {
        seq: 0,
        reason: format!("fence: {what} does not convert to a valid latitude/longitude"),
    };
    let mut out = Vec::new();
    let count = problem.field.len() as f32;
    for p in &problem.field {
        let (x, y) = latlon_e7(frame, *p).ok_or_else(|| bad("field vertex".to_string()))?;
        out.push(fence_item(
            cmd::NAV_FENCE_POLYGON_VERTEX_INCLUSION,
            x,
            y,
            count,
        ));
    }
    // polygons first, then circles: the order a `.plan` keeps them in
    for g in grown.iter().filter(|g| g.circle.is_none()) {
        // Few vertices, inside the grown ring, at least half the margin
        // around the obstacle (see `fence.rs`).
        let ring = match problem.obstacles.iter().find(|o| o.id == g.id) {
            Some(crate::scenario::model::Obstacle {
                shape: crate::scenario::model::Shape::Polygon(outline),
                ..
            }) => super::fence::reduce_ring(&g.ring, outline, problem.planner.safety_margin / 2.0),
            _ => g.ring.clone(),
        };
        let count = ring.len() as f32;
        for p in &ring {
            let (x, y) = latlon_e7(frame, *p).ok_or_else(|| bad(format!("obstacle {}", g.id)))?;
            out.push(fence_item(
                cmd::NAV_FENCE_POLYGON_VERTEX_EXCLUSION,
                x,
                y,
                count,
            ));
        }
    }
    for g in grown {
        if let Some((c, r)) = g.circle {
            let (x, y) = latlon_e7(frame, c).ok_or_else(|| bad(format!("obstacle {}", g.id)))?;
            out.push(fence_item(cmd::NAV_FENCE_CIRCLE_EXCLUSION, x, y, r as f32));
        }
    }
    for (i, it) in out.iter_mut().enumerate() {
        it.seq = i as u16;
    }
    Ok(out)
}
