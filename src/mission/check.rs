//! Checks a mission before any file is written (pure).
//!
//! A tiny interpreter walks the mission items as an autopilot runs them: a
//! DO item takes effect when the NAV item before it completes, i.e. before
//! the next NAV item starts, so walking the list in order and applying each
//! DO item as it comes gives the pump state during every NAV item. It then
//! proves:
//! - every item position is inside the field and outside every grown
//!   obstacle, and no leg between consecutive positions crosses one (the
//!   path as flown, with pass-through waypoints rounded within the
//!   vehicle's waypoint radius, see [`World::flown_path_clear`]);
//! - the pump is off on every move (takeoff, landing, RTL, and every NAV
//!   item that goes somewhere else) and at the end;
//! - every spray point has exactly one dwell with the pump on (a NAV item
//!   that stays where the vehicle is), lasting at least its `hover_s`, and
//!   the pump is never on anywhere else;
//! - on PX4, every `NAV_WAYPOINT` at a spray point has an acceptance radius
//!   (param2) above 0 and at most `vehicle.point_accept_radius`: PX4 accepts a
//!   waypoint within `NAV_ACC_RAD` (2 m) otherwise, and the pump would start
//!   while the vehicle still brakes toward the point.
//!
//! [`check_file`] runs the same walk on a mission file alone: the pump's
//! on/off values are inferred ([`PumpModel::infer`]) and positions are
//! checked against the file's fence when it has one.
//!
//! Every check reports what it finds to a [`Findings`]: a strict one (the
//! checks that guard writing sprayplan's own files) turns the first finding
//! into an error; a collecting one (`show`, a viewer: [`file_findings`])
//! records every finding and the walk goes on. One walk serves both.

use super::build::BuiltMission;
use super::error::MissionError;
use super::item::{cmd, frame, MissionItem, MissionSet};
use super::pump::{PumpEffect, PumpModel, INT_UNSET};
use crate::geodesy::LocalFrame;
use crate::geom;
use crate::plan::world::World;
use crate::scenario::model::{Autopilot, Geodetic, Obstacle, Problem, Pt, Shape};

/// Two positions closer than this (metres) are the same place.
const SAME_PLACE_M: f64 = 0.05;

fn fail(seq: usize, reason: impl Into<String>) -> MissionError {
    MissionError::Check {
        seq,
        reason: reason.into(),
    }
}

/// One thing a check found wrong, at item `seq`.
#[derive(Clone, Debug, PartialEq)]
pub struct Finding {
    pub seq: usize,
    pub reason: String,
}

impl std::fmt::Display for Finding {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "item {}: {}", self.seq, self.reason)
    }
}

/// Where the checks report what they find: strict (the first finding is an
/// error, the check stops) or collecting (every finding is kept and the
/// check goes on).
#[derive(Debug, Default)]
pub struct Findings {
    collect: bool,
    found: Vec<Finding>,
}

impl Findings {
    /// The first finding is the check's error.
    pub fn strict() -> Findings {
        Findings::default()
    }

    /// Every finding is kept; the check goes on after each.
    pub fn collecting() -> Findings {
        Findings {
            collect: true,
            found: Vec::new(),
        }
    }

    /// Reports a finding at item `seq`: `Err` when strict, kept otherwise.
    pub fn report(&mut self, seq: usize, reason: impl Into<String>) -> Result<(), MissionError> {
        if self.collect {
            self.found.push(Finding {
                seq,
                reason: reason.into(),
            });
            Ok(())
        } else {
            Err(fail(seq, reason))
        }
    }

    /// Ends a collecting run: its findings, and the error that stopped it
    /// (a check that cannot go on, e.g. no home row) as the last finding.
    pub fn finish(mut self, outcome: Result<(), MissionError>) -> Vec<Finding> {
        if let Err(e) = outcome {
            let f = match e {
                MissionError::Check { seq, reason } => Finding { seq, reason },
                other => Finding {
                    seq: 0,
                    reason: other.to_string(),
                },
            };
            self.found.push(f);
        }
        self.found
    }
}

/// True for MAVLink NAV commands (they move the vehicle or hold it).
pub fn is_nav(command: u16) -> bool {
    (16..=95).contains(&command)
}

/// True for frames whose x/y are latitude/longitude × 1e7.
pub fn is_global_frame(f: u8) -> bool {
    matches!(
        f,
        frame::GLOBAL
            | frame::GLOBAL_RELATIVE_ALT
            | frame::GLOBAL_INT
            | frame::GLOBAL_RELATIVE_ALT_INT
            | 10
            | 11
    )
}

/// One stationary NAV item run with the pump on.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Dwell {
    pub seq: usize,
    pub at: Pt,
    /// Seconds the item holds (loiter time, or a waypoint's hold time).
    pub seconds: f64,
}

/// What the walk found.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Walk {
    /// Flown polylines between stops (a stop: home, a stationary NAV item).
    pub paths: Vec<(usize, Vec<Pt>)>,
    /// Every positioned item: (seq, position).
    pub positions: Vec<(usize, Pt)>,
    pub dwells: Vec<Dwell>,
}

fn close(a: Pt, b: Pt) -> bool {
    (a.x - b.x).hypot(a.y - b.y) <= SAME_PLACE_M
}

/// Walks `items` (row 0 = home at `home`), with `pos_of(seq)` giving each
/// item's position (`None`: no position: stays where it is, except RTL,
/// which goes home). Strict: the first finding is the error.
pub fn walk(
    items: &[MissionItem],
    pos: &[Option<Pt>],
    home: Pt,
    pump: &PumpModel,
) -> Result<Walk, MissionError> {
    walk_with(items, pos, home, pump, false, &mut Findings::strict())
}

/// Whether `items` switch the pump on and then fly a waypoint leg before
/// switching it off, and never hold still with it on: a moving-spray (area)
/// mission, like sprayplan's area jobs or a rover sprayer's. A mission that
/// dwells with the pump on sprays spots, and a pump left on across its
/// moves is a finding.
fn sprays_while_moving(
    items: &[MissionItem],
    pos: &[Option<Pt>],
    home: Pt,
    pump: &PumpModel,
) -> bool {
    let mut here = home;
    let mut on = false;
    let mut moving = false;
    for (seq, it) in items.iter().enumerate().skip(1) {
        if !is_nav(it.command) {
            match pump.effect(it) {
                PumpEffect::On => on = true,
                PumpEffect::Off => on = false,
                PumpEffect::None | PumpEffect::Unknown => {}
            }
            continue;
        }
        let target = match (it.command, pos.get(seq).copied().flatten()) {
            (cmd::NAV_RETURN_TO_LAUNCH, _) => home,
            (_, Some(p)) => p,
            (_, None) => here,
        };
        let dwells = it.command == cmd::NAV_LOITER_TIME
            || it.command
                == mavlink::dialects::ardupilotmega::MavCmd::MAV_CMD_NAV_LOITER_UNLIM as u16
            || (it.command == cmd::NAV_WAYPOINT && it.param1 > 0.0);
        if on && dwells {
            return false;
        }
        if on && it.command == cmd::NAV_WAYPOINT && !close(here, target) {
            moving = true;
        }
        here = target;
    }
    moving
}

/// Whether a mission file sprays while moving (see `show`): its pump-on
/// waypoint legs are sprayed stretches, not findings.
pub fn file_sprays_while_moving(set: &MissionSet) -> bool {
    let items = &set.mission;
    let Some(frame) = items.first().and_then(home_frame) else {
        return false;
    };
    let pos = file_positions(&frame, items);
    sprays_while_moving(items, &pos, FILE_HOME, &PumpModel::infer(items))
}

/// Home in a mission file's local frame ([`home_frame`]).
const FILE_HOME: Pt = Pt { x: 0.0, y: 0.0 };

/// The local frame centred on an item's latitude/longitude (degrees e7).
fn frame_at(x: i32, y: i32) -> LocalFrame {
    LocalFrame::new(Geodetic {
        lat: f64::from(x) / 1e7,
        lon: f64::from(y) / 1e7,
        alt: 0.0,
    })
}

/// A mission file's local frame, its home (row 0) at the origin; `None`
/// when that row has no latitude/longitude.
fn home_frame(home_item: &MissionItem) -> Option<LocalFrame> {
    (is_global_frame(home_item.frame) && home_item.x != INT_UNSET && home_item.y != INT_UNSET)
        .then(|| frame_at(home_item.x, home_item.y))
}

/// Each row's position in `frame`, home (row 0) at [`FILE_HOME`].
fn file_positions(frame: &LocalFrame, items: &[MissionItem]) -> Vec<Option<Pt>> {
    let mut pos: Vec<Option<Pt>> = items.iter().map(|it| file_position(frame, it)).collect();
    if let Some(p0) = pos.first_mut() {
        *p0 = Some(FILE_HOME);
    }
    pos
}

/// [`walk`], reporting to `findings`. A pump that stays on over several
/// moves is reported once, at the first move. With `moving_spray` (a file
/// that sprays along its waypoint legs) only a pump on during a takeoff,
/// landing or return is.
pub fn walk_with(
    items: &[MissionItem],
    pos: &[Option<Pt>],
    home: Pt,
    pump: &PumpModel,
    moving_spray: bool,
    findings: &mut Findings,
) -> Result<Walk, MissionError> {
    let mut out = Walk::default();
    let mut here = home;
    let mut on = false;
    // this pump-on interval already has its "flies with the pump on" finding
    let mut told = false;
    let mut path: Vec<Pt> = vec![home];
    let mut path_start = 0usize;
    out.positions.push((0, home));
    let last = items.len().saturating_sub(1);
    for (seq, it) in items.iter().enumerate().skip(1) {
        if !is_nav(it.command) {
            match pump.effect(it) {
                PumpEffect::None => {}
                PumpEffect::On => {
                    if !on {
                        told = false;
                    }
                    on = true;
                }
                PumpEffect::Off => on = false,
                PumpEffect::Unknown => findings.report(
                    seq,
                    "pump command sets a value that is neither the pump's on nor its off value",
                )?,
            }
            continue;
        }
        let target = match (it.command, pos.get(seq).copied().flatten()) {
            (cmd::NAV_RETURN_TO_LAUNCH, _) => home,
            (_, Some(p)) => p,
            (_, None) => here,
        };
        if let Some(p) = pos.get(seq).copied().flatten() {
            out.positions.push((seq, p));
        }
        let vertical = matches!(
            it.command,
            cmd::NAV_TAKEOFF | cmd::NAV_LAND | cmd::NAV_RETURN_TO_LAUNCH
        );
        let moves = !close(here, target);
        // a sprayed stretch of a moving-spray mission is no finding
        let flagged = vertical || (moves && !moving_spray);
        if on && flagged && !told {
            told = true;
            let reason = if moving_spray {
                format!(
                    "the pump is on during a takeoff, landing or return (command {})",
                    it.command
                )
            } else {
                format!(
                    "the pump is on while the vehicle flies (command {})",
                    it.command
                )
            };
            findings.report(seq, reason)?;
        }
        if moves {
            path.push(target);
            here = target;
        }
        let next_stays = items
            .iter()
            .enumerate()
            .skip(seq + 1)
            .find(|(_, n)| is_nav(n.command))
            .map(|(s, n)| {
                n.command != cmd::NAV_RETURN_TO_LAUNCH
                    && pos.get(s).copied().flatten().is_none_or(|p| close(p, here))
            })
            .unwrap_or(true);
        if !moves || vertical || next_stays {
            // a stop: the vehicle comes to rest here
            if path.len() > 1 {
                out.paths
                    .push((path_start, std::mem::replace(&mut path, vec![here])));
            }
            path = vec![here];
            path_start = seq;
        }
        if !moves && on {
            let seconds = match it.command {
                cmd::NAV_LOITER_TIME | cmd::NAV_WAYPOINT => f64::from(it.param1),
                _ => 0.0,
            };
            out.dwells.push(Dwell {
                seq,
                at: here,
                seconds,
            });
        }
    }
    if path.len() > 1 {
        out.paths.push((path_start, path));
    }
    if on {
        findings.report(last, "the pump is still on when the mission ends")?;
    }
    Ok(out)
}

fn check_geometry(
    world: &World,
    w: &Walk,
    radius: f64,
    findings: &mut Findings,
) -> Result<(), MissionError> {
    for &(seq, p) in &w.positions {
        if !world.point_free(p) {
            findings.report(
                seq,
                format!(
                    "position ({:.2}, {:.2}) m is outside the field or inside a grown obstacle",
                    p.x, p.y
                ),
            )?;
        }
    }
    for (start, path) in &w.paths {
        for (k, pair) in path.windows(2).enumerate() {
            if let [a, b] = pair {
                if !world.segment_clear(*a, *b) {
                    findings.report(
                        *start,
                        format!(
                            "segment {} of the path from here, ({:.2}, {:.2}) -> ({:.2}, {:.2}) m, leaves the field or crosses a grown obstacle",
                            k + 1,
                            a.x,
                            a.y,
                            b.x,
                            b.y
                        ),
                    )?;
                }
            }
        }
        if !world.flown_path_clear(path, radius) {
            findings.report(
                *start,
                format!(
                    "the path flown from here, rounding waypoints within {radius} m, touches a grown obstacle or the field edge"
                ),
            )?;
        }
    }
    Ok(())
}

/// Checks a built mission against its problem (see the module docs).
pub fn check_built(problem: &Problem, built: &BuiltMission) -> Result<(), MissionError> {
    if problem.area.is_some() {
        return super::area::check_area(problem, built, None);
    }
    let world = World::new(problem).map_err(|e| fail(0, e.to_string()))?;
    let model = PumpModel::of_vehicle(&problem.vehicle);
    let items = &built.set.mission;
    if built.enu.len() != items.len() {
        return Err(fail(0, "positions do not match the items"));
    }
    let w = walk(items, &built.enu, problem.home, &model)?;
    check_geometry(
        &world,
        &w,
        problem.vehicle.waypoint_radius,
        &mut Findings::strict(),
    )?;
    if problem.vehicle.autopilot == Autopilot::Px4 {
        check_px4_accept_radius(problem, built)?;
    }
    check_reached(problem, built)?;
    for sp in &problem.spray_points {
        let here: Vec<&Dwell> = w.dwells.iter().filter(|d| close(d.at, sp.at)).collect();
        match here.as_slice() {
            [d] => {
                if d.seconds + 1e-6 < sp.hover_s {
                    return Err(fail(
                        d.seq,
                        format!(
                            "spray point {} gets {} s of spray, not {} s",
                            sp.id, d.seconds, sp.hover_s
                        ),
                    ));
                }
            }
            [] => {
                return Err(fail(
                    items.len().saturating_sub(1),
                    format!("spray point {} has no dwell with the pump on", sp.id),
                ))
            }
            [_, second, ..] => {
                return Err(fail(
                    second.seq,
                    format!("spray point {} has a second dwell with the pump on", sp.id),
                ))
            }
        }
    }
    if let Some(d) = w
        .dwells
        .iter()
        .find(|d| !problem.spray_points.iter().any(|sp| close(d.at, sp.at)))
    {
        return Err(fail(
            d.seq,
            format!(
                "the pump is on at ({:.2}, {:.2}) m, which is no spray point",
                d.at.x, d.at.y
            ),
        ));
    }
    Ok(())
}

/// PX4: each spray point's `NAV_WAYPOINT` carries its acceptance radius.
fn check_px4_accept_radius(problem: &Problem, built: &BuiltMission) -> Result<(), MissionError> {
    let limit = problem.vehicle.point_accept_radius;
    for (seq, (it, at)) in built.set.mission.iter().zip(&built.enu).enumerate().skip(1) {
        if it.command != cmd::NAV_WAYPOINT {
            continue;
        }
        let Some(at) = at else { continue };
        let Some(sp) = problem.spray_points.iter().find(|sp| close(*at, sp.at)) else {
            continue;
        };
        let r = f64::from(it.param2);
        // f32 rounding of the radius itself is no excess
        if !(r > 0.0 && r <= limit + 1e-6) {
            let what = if r > 0.0 {
                format!("{r} m")
            } else {
                "missing".to_string()
            };
            return Err(fail(
                seq,
                format!(
                    "spray point {}: the waypoint's acceptance radius (param2) is {what}, not at most vehicle.point_accept_radius {limit} m: px4 would accept it within NAV_ACC_RAD and spray while still moving",
                    sp.id
                ),
            ));
        }
        let settle = super::reach::spot_settle_s(&problem.vehicle);
        if f64::from(it.param1) + 1e-6 < settle {
            return Err(fail(
                seq,
                format!(
                    "spray point {}: the waypoint holds {} s (param1), less than the {settle} s px4 takes to come to rest after taking its {r} m radius: the pump would start while braking",
                    sp.id, it.param1
                ),
            ));
        }
    }
    Ok(())
}

fn e7_pt(frame: &LocalFrame, x: i32, y: i32) -> Pt {
    frame.latlon_to_pt(f64::from(x) / 1e7, f64::from(y) / 1e7)
}

/// The ENU position of a positioned NAV item of a mission file, in `frame`.
/// Items with x = y = 0 ("here", as ArduPilot reads a takeoff or land) or
/// unset have none.
fn file_position(frame: &LocalFrame, it: &MissionItem) -> Option<Pt> {
    if !is_nav(it.command) || !is_global_frame(it.frame) {
        return None;
    }
    if (it.x == 0 && it.y == 0) || it.x == INT_UNSET || it.y == INT_UNSET {
        return None;
    }
    Some(e7_pt(frame, it.x, it.y))
}

/// Checks a mission file alone (no problem): the pump walk with inferred
/// on/off values, and, when the set has a fence, that every position is
/// inside its first inclusion polygon and outside its exclusion polygons and
/// circles, and no leg crosses them. A fence file (a fence and no mission
/// item beyond home) has its fence checked alone. Strict: the first finding
/// is the error.
pub fn check_file(set: &MissionSet) -> Result<(), MissionError> {
    file_checks(set, &mut Findings::strict())
}

/// Every finding of [`check_file`]'s checks on `set` (empty: all passed).
pub fn file_findings(set: &MissionSet) -> Vec<Finding> {
    let mut findings = Findings::collecting();
    let outcome = file_checks(set, &mut findings);
    findings.finish(outcome)
}

fn file_checks(set: &MissionSet, findings: &mut Findings) -> Result<(), MissionError> {
    let items = &set.mission;
    let Some(home_item) = items.first() else {
        if let Some(first) = set.fence.first() {
            // a fence file: its shapes must be whole
            fence_shapes(&frame_at(first.x, first.y), &set.fence)?;
            return Ok(());
        }
        return Err(fail(0, "the mission has no items (row 0 must be home)"));
    };
    let Some(frame) = home_frame(home_item) else {
        return Err(fail(0, "row 0 (home) has no latitude/longitude"));
    };
    let home = FILE_HOME;
    let pos = file_positions(&frame, items);
    let model = PumpModel::infer(items);
    let moving_spray = sprays_while_moving(items, &pos, home, &model);
    let w = walk_with(items, &pos, home, &model, moving_spray, findings)?;
    if set.fence.is_empty() {
        return Ok(());
    }
    let (field, obstacles) = fence_shapes(&frame, &set.fence)?;
    let field = match field {
        Some(f) => f,
        None => bounding_square(&w),
    };
    if items.len() <= 1 {
        // nothing is flown: a planned home alone (a fence file's .plan has
        // the first fence vertex there) need not be inside the fence
        return Ok(());
    }
    let world = World::build(&field, &obstacles, 0.0, 0.0, 0.0);
    if !world.point_free(home) {
        findings.report(0, home_outside_fence(home_item, &field))?;
    }
    check_geometry(&world, &w, 0.0, findings)
}

/// Why row 0 is not inside the fence, in the operator's terms: a mission
/// read back from a vehicle carries the vehicle's own home.
fn home_outside_fence(home_item: &MissionItem, field: &[Pt]) -> String {
    let (lat, lon) = (f64::from(home_item.x) / 1e7, f64::from(home_item.y) / 1e7);
    let home = Pt { x: 0.0, y: 0.0 };
    let place = if geom::point_in_ring(home, field) {
        "is inside an exclusion zone of the fence".to_string()
    } else {
        let d = geom::dist_to_ring(home, field);
        let d = if d >= 1000.0 {
            format!("{:.1} km", d / 1000.0)
        } else {
            format!("{d:.1} m")
        };
        format!("lies {d} outside the fence's inclusion polygon")
    };
    format!(
        "home ({lat:.7}, {lon:.7}) {place}; a mission downloaded from a vehicle carries the vehicle's own home (where it armed or got its first fix): arm it inside the field"
    )
}

fn bounding_square(w: &Walk) -> Vec<Pt> {
    let r = w
        .positions
        .iter()
        .map(|(_, p)| p.x.abs().max(p.y.abs()))
        .fold(0.0f64, f64::max)
        + 1000.0;
    vec![
        Pt { x: -r, y: -r },
        Pt { x: r, y: -r },
        Pt { x: r, y: r },
        Pt { x: -r, y: r },
    ]
}

type FenceShapes = (Option<Vec<Pt>>, Vec<Obstacle>);

/// The first inclusion polygon and every exclusion (as infinitely high
/// obstacles) of a fence item list.
pub fn fence_shapes(
    frame: &LocalFrame,
    fence: &[MissionItem],
) -> Result<FenceShapes, MissionError> {
    let mut field: Option<Vec<Pt>> = None;
    let mut obstacles = Vec::new();
    let mut i = 0usize;
    while let Some(it) = fence.get(i) {
        match it.command {
            cmd::NAV_FENCE_POLYGON_VERTEX_INCLUSION | cmd::NAV_FENCE_POLYGON_VERTEX_EXCLUSION => {
                let n = it.param1;
                if !(n.is_finite() && n >= 3.0 && n.fract() == 0.0) {
                    return Err(fail(
                        i,
                        format!(
                            "fence polygon vertex count {n} is not a whole number of at least 3"
                        ),
                    ));
                }
                let n = n as usize;
                let verts = fence.get(i..i.saturating_add(n)).ok_or_else(|| {
                    fail(
                        i,
                        format!(
                            "fence polygon of {n} vertices has only {} items",
                            fence.len() - i
                        ),
                    )
                })?;
                if let Some((k, _)) = verts
                    .iter()
                    .enumerate()
                    .find(|(_, v)| v.command != it.command || v.param1 != it.param1)
                {
                    return Err(fail(
                        i + k,
                        "fence polygon vertex does not match the polygon's first vertex",
                    ));
                }
                let ring: Vec<Pt> = verts.iter().map(|v| e7_pt(frame, v.x, v.y)).collect();
                if it.command == cmd::NAV_FENCE_POLYGON_VERTEX_INCLUSION {
                    if field.is_none() {
                        field = Some(ring);
                    }
                } else {
                    obstacles.push(Obstacle {
                        id: format!("fence item {i}"),
                        shape: Shape::Polygon(ring),
                        height: f64::INFINITY,
                    });
                }
                i += n;
            }
            cmd::NAV_FENCE_CIRCLE_EXCLUSION => {
                obstacles.push(Obstacle {
                    id: format!("fence item {i}"),
                    shape: Shape::Circle {
                        center: e7_pt(frame, it.x, it.y),
                        radius: f64::from(it.param1),
                    },
                    height: f64::INFINITY,
                });
                i += 1;
            }
            _ => i += 1,
        }
    }
    Ok((field, obstacles))
}

/// Every waypoint is one the firmware counts reached at the speed it
/// arrives with ([`super::reach`]): on PX4 a waypoint flown by outside its
/// acceptance radius stops the mission there.
pub fn check_reached(problem: &Problem, built: &BuiltMission) -> Result<(), MissionError> {
    let v = &problem.vehicle;
    if v.autopilot != Autopilot::Px4 {
        return Ok(());
    }
    match super::reach::px4_unreached(&built.set.mission, &built.enu, v.speed, v.kinematics.accel) {
        None => Ok(()),
        Some(u) => Err(fail(
            u.seq,
            format!(
                "px4 would pass this waypoint {:.2} m beside it at {:.2} m/s, outside its {:.2} m acceptance radius, and never count it reached (the mission would stop there)",
                u.miss_m, u.speed, u.radius_m
            ),
        )),
    }
}

#[cfg(test)]
mod findings_tests {
    use super::*;
    use crate::mission::build::build;
    use crate::mission::fixture::{plan, problem, servo};
    use crate::scenario::model::{Autopilot, Pump};
    use proptest::prelude::*;

    fn built_set(pump: Pump) -> MissionSet {
        let p = problem(Autopilot::ArduPilot, pump);
        build(&p, &plan(&p), None).expect("build").set
    }

    #[test]
    fn a_built_mission_has_no_findings() {
        for pump in [servo(), Pump::Sprayer] {
            assert_eq!(file_findings(&built_set(pump)), vec![]);
        }
    }

    #[test]
    fn collecting_lists_every_finding_where_strict_stops_at_the_first() {
        let mut set = built_set(Pump::Sprayer);
        let is_sprayer = |it: &MissionItem, v: f32| it.command == cmd::DO_SPRAYER && it.param1 == v;
        let on = set
            .mission
            .iter()
            .position(|it| is_sprayer(it, 1.0))
            .expect("pump on");
        // no pump OFF at all: on while flying after P1, and still on at the end
        set.mission.retain(|it| !is_sprayer(it, 0.0));
        // and a sprayer command that is neither on nor off
        let mut odd = set.mission[on];
        odd.param1 = 0.5;
        set.mission.insert(on + 1, odd);
        for (i, it) in set.mission.iter_mut().enumerate() {
            it.seq = i as u16;
        }
        let found = file_findings(&set);
        let reasons: Vec<&str> = found.iter().map(|f| f.reason.as_str()).collect();
        assert!(
            reasons
                .iter()
                .any(|r| r.starts_with("pump command sets a value")),
            "{reasons:?}"
        );
        assert_eq!(
            reasons
                .iter()
                .filter(|r| r.starts_with("the pump is on while the vehicle flies"))
                .count(),
            1,
            "one finding for one pump-on interval, however many moves: {reasons:?}"
        );
        assert!(
            reasons
                .iter()
                .any(|r| r.contains("still on when the mission ends")),
            "{reasons:?}"
        );
        let first = found.first().expect("findings");
        match check_file(&set) {
            Err(MissionError::Check { seq, reason }) => {
                assert_eq!((seq, reason.as_str()), (first.seq, first.reason.as_str()))
            }
            other => panic!("strict check: {other:?}"),
        }
    }

    #[test]
    fn a_fence_file_has_its_fence_checked_alone() {
        let vertex = |x: i32, y: i32, n: f32| MissionItem {
            param1: n,
            x,
            y,
            ..MissionItem::new(frame::GLOBAL, cmd::NAV_FENCE_POLYGON_VERTEX_INCLUSION)
        };
        let fence = vec![
            vertex(473_970_000, 85_450_000, 3.0),
            vertex(473_980_000, 85_450_000, 3.0),
            vertex(473_980_000, 85_460_000, 3.0),
        ];
        let set = MissionSet {
            fence: fence.clone(),
            ..MissionSet::default()
        };
        assert_eq!(file_findings(&set), vec![]);
        check_file(&set).expect("a whole fence passes");
        let broken = MissionSet {
            fence: fence[..2].to_vec(),
            ..MissionSet::default()
        };
        let found = file_findings(&broken);
        assert_eq!(found.len(), 1, "{found:?}");
        assert!(found[0].reason.contains("has only 2 items"), "{found:?}");
        let empty = file_findings(&MissionSet::default());
        assert!(empty[0].reason.contains("no items"), "{empty:?}");
    }

    fn item() -> impl Strategy<Value = MissionItem> {
        (
            prop_oneof![
                Just(cmd::NAV_WAYPOINT),
                Just(cmd::NAV_LOITER_TIME),
                Just(cmd::NAV_RETURN_TO_LAUNCH),
                Just(cmd::NAV_TAKEOFF),
                Just(cmd::DO_SET_SERVO),
                Just(cmd::DO_SPRAYER),
                Just(cmd::DO_SET_RELAY),
            ],
            prop_oneof![Just(0.0f32), Just(1.0), Just(9.0)],
            prop_oneof![Just(1100.0f32), Just(1900.0), Just(1500.0), Just(0.0)],
            473_970_000i32..473_990_000,
            85_450_000i32..85_470_000,
        )
            .prop_map(|(command, p1, p2, x, y)| MissionItem {
                param1: p1,
                param2: p2,
                x,
                y,
                z: 5.0,
                ..MissionItem::new(frame::GLOBAL_RELATIVE_ALT, command)
            })
    }

    proptest! {
        /// One walk: the strict check fails exactly when the collecting one
        /// finds something, and with its first finding.
        #[test]
        fn strict_fails_with_the_first_collected_finding(
            items in prop::collection::vec(item(), 0..25),
            with_fence in any::<bool>(),
        ) {
            let mut mission = vec![MissionItem {
                current: 1,
                x: 473_980_000,
                y: 85_460_000,
                z: 488.0,
                ..MissionItem::new(frame::GLOBAL, cmd::NAV_WAYPOINT)
            }];
            mission.extend(items);
            for (i, it) in mission.iter_mut().enumerate() {
                it.seq = i as u16;
            }
            let fence = if with_fence {
                [(473_972_000, 85_452_000), (473_988_000, 85_452_000), (473_988_000, 85_468_000), (473_972_000, 85_468_000)]
                    .iter()
                    .map(|&(x, y)| MissionItem { param1: 4.0, x, y, ..MissionItem::new(frame::GLOBAL, cmd::NAV_FENCE_POLYGON_VERTEX_INCLUSION) })
                    .collect()
            } else {
                Vec::new()
            };
            let set = MissionSet { mission, fence, ..MissionSet::default() };
            let found = file_findings(&set);
            match check_file(&set) {
                Ok(()) => prop_assert!(found.is_empty(), "{:?}", found),
                Err(MissionError::Check { seq, reason }) => {
                    let first = found.first().cloned();
                    prop_assert_eq!(first, Some(Finding { seq, reason }));
                }
                Err(e) => prop_assert!(false, "{}", e),
            }
        }
    }
}
