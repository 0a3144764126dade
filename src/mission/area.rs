//! Area jobs (issue 10): a [`Coverage`] to mission items, and the checks
//! of a mission that sprays while it moves (pure).
//!
//! # Item pattern (one sortie)
//! - seq 0 home, `NAV_TAKEOFF`, `DO_CHANGE_SPEED` to the first leg's speed
//!   (`vehicle.speed`, or the spraying speed where the first leg flies
//!   straight into a strip's start);
//! - per transit: a `NAV_WAYPOINT` at each corner and at its end, the
//!   sprayed stretch's lead-in point (none there when the lead-in lies on
//!   the straight line from the waypoint before it to the strip's start:
//!   the vehicle flies through it);
//! - per sprayed stretch: `DO_CHANGE_SPEED` to the spraying speed (when not
//!   already), `NAV_WAYPOINT` at the strip's start, pump ON, a
//!   `NAV_WAYPOINT` at each turn point of a headland ring, `NAV_WAYPOINT`
//!   at the lead-out (`lead_m` past the end), pump OFF; back to
//!   `vehicle.speed` before a transit longer than [`FAST_TRANSIT_M`]
//!   (each `DO_CHANGE_SPEED` only where a NAV item follows it before the
//!   next one, and only where it changes the speed);
//! - `NAV_RETURN_TO_LAUNCH` or `NAV_LAND` at home.
//!
//! On PX4 the lead-in, start and lead-out waypoints carry param2 (acceptance
//! radius) = the lead, `vehicle.point_accept_radius` or more: PX4 counts a
//! waypoint reached only within its radius, and the lead is at least the
//! radius it is sure to take at the spraying speed
//! ([`crate::scurve::px4_reach_radius`]; [`super::reach`]); on
//! ArduPilot (which takes no per-item radius on a copter) the lead is
//! `vehicle.waypoint_radius` (`WPNAV_RADIUS`). See [`crate::coverage`].
//!
//! # Checks
//! [`check_area`] walks the items as the autopilot runs them (a DO item
//! acts when the NAV item before it completes) and collects every segment
//! flown with the pump on, plus the lead before its start (where the pump
//! may already run). It proves: every position is in the field and outside
//! every grown obstacle, every path (as flown, corners rounded within the
//! waypoint radius) is clear; the pump is off on takeoff, landing, RTL and
//! at the end; given the coverage, every pump-on segment lies on a planned
//! sprayed stretch; and the strips of the pump-on segments (the swath wide)
//! cover nothing outside the field, over a no-spray zone, a low or a grown
//! obstacle (at most [`FORBIDDEN_TOL_M2`], the polygon arithmetic's noise).

use super::build::{assemble, speed_item, Builder, BuiltMission, Parts};
use super::error::MissionError;
use super::item::{cmd, MissionItem, ParamRequirement, ParamRule};
use super::pump::{self, PumpEffect, PumpModel};
use super::rate;
use crate::coverage::figures::strip;
use crate::coverage::region::Region;
use crate::coverage::Coverage;
use crate::geom;
use crate::plan::world::World;
use crate::scenario::model::{Autopilot, Problem, Pt, Pump, SprayerParams};
use crate::scurve;
use geo::{Area as _, BooleanOps, MultiPolygon};

/// Transits longer than this (metres) are flown at `vehicle.speed`; shorter
/// ones (the turn between two swaths) keep the spraying speed.
pub const FAST_TRANSIT_M: f64 = 30.0;
/// Forbidden strip area below this (m²) is the polygon arithmetic's noise.
pub const FORBIDDEN_TOL_M2: f64 = 0.05;

fn fail(seq: usize, reason: impl Into<String>) -> MissionError {
    MissionError::Check {
        seq,
        reason: reason.into(),
    }
}

/// The area builder: the shared [`Builder`], the speed last set by an item
/// and the speed wanted for the next NAV item (set only when a NAV item
/// follows, so a transit flown without a waypoint of its own does not
/// leave a `DO_CHANGE_SPEED` pair that cancels out).
struct B<'a> {
    b: Builder<'a>,
    speed: f64,
    want: f64,
}

impl B<'_> {
    /// A waypoint at the spraying altitude; `accept`: PX4 takes the point's
    /// own acceptance radius, the lead (ArduPilot Copter ignores param2).
    fn wp(&mut self, at: Pt, accept: bool) -> Result<(), MissionError> {
        let v = &self.b.problem.vehicle;
        let param2 = match (v.autopilot, accept) {
            (Autopilot::Px4, true) => crate::coverage::lead_m(self.b.problem) as f32,
            _ => 0.0,
        };
        let (z, yaw) = (v.altitude as f32, self.b.yaw());
        self.flush_speed();
        self.b
            .nav(cmd::NAV_WAYPOINT, at, z, [0.0, param2, 0.0, yaw])
    }
    /// The speed for the NAV items from the next one on.
    fn speed(&mut self, s: f64) {
        self.want = s;
    }
    /// `DO_CHANGE_SPEED` to the wanted speed, where it is not the one set.
    fn flush_speed(&mut self) {
        if (self.want - self.speed).abs() < 1e-9 {
            return;
        }
        self.speed = self.want;
        self.b.push(speed_item(self.want), None);
    }
}

/// The mission items of an area sortie (a whole coverage, or a sortie's
/// part of it: see [`crate::sortie::area`]) and their positions, before
/// fence, rally, capacity and checks: what [`build_area`] writes.
pub fn area_items(
    problem: &Problem,
    cov: &Coverage,
) -> Result<(Vec<MissionItem>, Vec<Option<Pt>>), MissionError> {
    let (b, _) = items_of(problem, cov)?;
    Ok((b.items, b.enu))
}

/// Builds the mission of an area job (one sortie), fence and rally, and
/// checks it ([`check_area`] with the coverage).
pub fn build_area(
    problem: &Problem,
    cov: &Coverage,
    max_items: Option<usize>,
) -> Result<BuiltMission, MissionError> {
    let v = &problem.vehicle;
    let (b, (hx, hy)) = items_of(problem, cov)?;
    let world = World::new(problem).map_err(|e| fail(0, e.to_string()))?;
    let notes = Vec::new();
    let built = assemble(
        problem,
        Parts {
            frame: &b.frame,
            home_e7: (hx, hy),
            items: b.items,
            enu: b.enu,
            grown: world.grown(),
            notes,
        },
        max_items,
    )?;
    let mut built = built;
    if v.pump == Pump::Sprayer {
        let full = super::rate::full_output_speed(problem, cov.spray_speed);
        built.params = area_sprayer_params(&built.params, &v.sprayer, full);
    }
    check_area(problem, &built, Some(cov))?;
    Ok(built)
}

/// The parameters an area mission with ArduPilot's sprayer relies on: the
/// pump method's own (`SPRAY_ENABLE`, the pump output), and instead of the
/// spot jobs' hover settings the speed scaling that gives the planned rate
/// ([`crate::dose::flown::sprayer_params`]: the scenario's keys, else the
/// advised ones): `SPRAY_PUMP_RATE`, `SPRAY_PUMP_MIN`, `SPRAY_SPEED_MIN`.
/// One set: the same values the dose is predicted with.
pub fn area_sprayer_params(
    base: &[ParamRequirement],
    given: &SprayerParams,
    spray_speed: f64,
) -> Vec<ParamRequirement> {
    let s = crate::dose::flown::sprayer_params(given, spray_speed);
    let (rate, min, speed_min) = (
        s.pump_rate.unwrap_or(0.0),
        s.pump_min.unwrap_or(0.0),
        s.speed_min_cms.unwrap_or(0.0),
    );
    let mut out: Vec<ParamRequirement> = base
        .iter()
        .filter(|r| {
            !r.names
                .iter()
                .any(|n| n == "SPRAY_SPEED_MIN" || n == "SPRAY_PUMP_MIN" || n == "SPRAY_PUMP_RATE")
        })
        .cloned()
        .collect();
    let eq = |name: &str, v: f64, text: String| ParamRequirement {
        names: vec![name.to_string()],
        rule: ParamRule::Eq(v as f32),
        text,
    };
    let full = if rate > 0.0 {
        100.0 / rate
    } else {
        f64::INFINITY
    };
    out.push(eq(
        "SPRAY_PUMP_RATE",
        rate,
        format!("SPRAY_PUMP_RATE = {rate:.1} (% of full output per m/s: full output, vehicle.flow_lpm, at {full:.2} m/s; the spraying speed is {spray_speed:.2} m/s)"),
    ));
    out.push(eq(
        "SPRAY_PUMP_MIN",
        min,
        format!("SPRAY_PUMP_MIN = {min:.0} (% of full output: slower flight lays less, the same litres per m²)"),
    ));
    out.push(eq(
        "SPRAY_SPEED_MIN",
        speed_min,
        format!("SPRAY_SPEED_MIN = {speed_min:.0} (cm/s: slower, the pump stops)"),
    ));
    out
}

/// The area mission's items and home's degrees × 1e7.
fn items_of<'a>(
    problem: &'a Problem,
    cov: &Coverage,
) -> Result<(Builder<'a>, (i32, i32)), MissionError> {
    let v = &problem.vehicle;
    pump::validate(&v.pump, v.autopilot)?;
    let mut b = B {
        b: Builder::new(problem),
        // none set yet: the first NAV item after the takeoff sets its own
        speed: f64::NAN,
        want: v.speed,
    };
    let home_e7 = b.b.takeoff()?;
    let home = problem.home;
    let mut here = home;
    let n = cov.stretches.len();
    for (k, s) in cov.stretches.iter().enumerate() {
        if !s.spray {
            let last = k + 1 == n;
            let next = cov.stretches.get(k + 1).filter(|t| t.spray);
            // the transit's waypoints: (position, the point's own radius applies)
            let pts = &s.path;
            let end = if last {
                pts.len().saturating_sub(1)
            } else {
                pts.len()
            };
            let mut route: Vec<(Pt, bool)> = Vec::new();
            let mut at = here;
            for (i, p) in pts.iter().enumerate().take(end).skip(1) {
                let is_end = i + 1 == pts.len();
                // the next strip's lead-in on the way to its start: no waypoint
                if is_end && next.is_some_and(|t| lead_on_the_way(at, t)) {
                    continue;
                }
                route.push((*p, !last && is_end));
                at = *p;
            }
            // slow to the spraying speed early enough to spray at it
            let start = next.map_or(cov.spray_speed, |t| rate::start_speed(problem, cov, t));
            let slow = match next {
                Some(t) => {
                    let d = slow_down_m(problem, b.want, start, cov.lead_m);
                    slow_after(&mut route, here, t, d)
                }
                None => Slow::Never,
            };
            if slow == Slow::AtStart {
                b.speed(start);
            }
            for (i, &(p, accept)) in route.iter().enumerate() {
                b.wp(p, accept)?;
                if slow == Slow::After(i) {
                    b.speed(start);
                }
            }
            here = route.last().map_or(here, |r| r.0);
            continue;
        }
        if geom::dist(here, s.lead_in) > 1e-6 && !lead_on_the_way(here, s) {
            b.wp(s.lead_in, true)?;
        }
        b.speed(rate::start_speed(problem, cov, s));
        let first = s.path.first().copied().unwrap_or(s.lead_in);
        b.wp(first, true)?;
        // the rate zones' hook (issue 18): the ON at the first zone's level,
        // the path's vertices and each border's change of speed or level
        b.b.push(rate::on_item(problem, cov, s), None);
        let mut events = rate::stretch_events(problem, cov, s);
        if one_leg(s)
            && off_past_end(problem, cov, k)
            && matches!(events.last(), Some(rate::Event::Wp(p, false)) if geom::dist(*p, s.path[1]) < 1e-9)
        {
            // a straight stretch is one leg from its start to the lead-out:
            // a waypoint at its end would be followed by the short leg to
            // the lead-out, which the vehicle crawls along braking, pump on
            events.pop();
        }
        for e in events {
            match e {
                rate::Event::Wp(p, accept) => b.wp(p, accept)?,
                rate::Event::Speed(v) => b.speed(v),
                rate::Event::Item(it) => b.b.push(it, None),
            }
        }
        b.wp(s.lead_out, true)?;
        b.b.push(pump::switch_item(&v.pump, false), None);
        here = s.lead_out;
        let next_long = cov
            .stretches
            .get(k + 1)
            .is_none_or(|t| !t.spray && t.length_m() > FAST_TRANSIT_M);
        if next_long {
            b.speed(v.speed);
        }
    }
    b.flush_speed();
    b.b.finish()?;
    Ok((b.b, home_e7))
}

/// Whether sprayed stretch `s` is flown as one leg from its start to its
/// lead-out: a straight strip (two points) whose lead-out lies on its line
/// past its end. No waypoint marks the strip's end then; `watch` and
/// `resume` read it from the lead-out ([`crate::link::follow`]).
pub fn one_leg(s: &crate::coverage::Stretch) -> bool {
    s.spray
        && s.path.len() == 2
        && geom::dist(s.path[1], s.lead_out) > 1e-9
        && geom::dist_point_segment(s.path[1], s.path[0], s.lead_out) < 1e-6
}

/// Whether the pump OFF after sprayed stretch `k`'s lead-out, flown as one
/// leg from its start, acts at or past the strip's end: the firmware
/// completes the lead-out before reaching it by
/// [`crate::coverage::lead_out_want_m`] less its margin (ArduPilot where it
/// blends into the next leg; nothing where it stops there), which the
/// coverage planned the lead-out for where the sprayable region allows.
fn off_past_end(problem: &Problem, cov: &Coverage, k: usize) -> bool {
    let s = &cov.stretches[k];
    let (start, end) = (s.path[0], s.path[s.path.len() - 1]);
    let out = geom::dist(end, s.lead_out);
    let (leg, next_start) = match cov.stretches.get(k + 1) {
        Some(t) if !t.spray => (
            t.path.clone(),
            cov.stretches
                .get(k + 2)
                .filter(|n| n.spray)
                .and_then(|n| n.path.first().copied()),
        ),
        Some(t) => (vec![s.lead_out, t.lead_in], t.path.first().copied()),
        None => (Vec::new(), None),
    };
    // the way home: a stop at the lead-out unless a corner follows it
    let next = match next_start {
        Some(n) => Some(crate::coverage::first_target(&leg, n)),
        None => (leg.len() > 2).then(|| leg[1]),
    };
    let Some(next) = next else {
        return true;
    };
    let model = crate::sortie::time::TimeModel::new(&problem.vehicle);
    let fast = geom::path_length(&leg) > FAST_TRANSIT_M;
    let want = crate::coverage::lead_out_want_m(
        problem, &model, start, s.lead_out, next, fast, cov.lead_m,
    );
    want - crate::coverage::LEAD_OUT_PAST_M <= out + 1e-3
}

/// Where a transit into a sprayed stretch slows to the spraying speed.
#[derive(Clone, Copy, Debug, PartialEq)]
enum Slow {
    /// Before its first waypoint: it is too short to fly faster.
    AtStart,
    /// After its waypoint `i`.
    After(usize),
    /// It leads to no sprayed stretch.
    Never,
}

/// Metres before a strip's start where a transit flown at `from` m/s
/// starts changing to the spraying speed `spray`, so that it flies the
/// strip at that speed: the jerk-limited change as the autopilot flies it
/// ([`scurve::change_m`], the vehicle's `accel` and `jerk`), plus the lead
/// (the pump ON may run that early). 0 when the speeds are the same.
pub(crate) fn slow_down_m(problem: &Problem, from: f64, spray: f64, lead: f64) -> f64 {
    if (from - spray).abs() < 1e-9 {
        return 0.0;
    }
    let v = &problem.vehicle;
    let lim = scurve::Limits {
        speed: from.max(spray),
        accel: v.kinematics.accel,
        jerk: v.kinematics.jerk,
        jerk_time: scurve::jerk_time_s(v.autopilot),
    };
    scurve::change_m(from, spray, &lim) + lead
}

/// Where the transit flying `route` from `here` into sprayed stretch `t`
/// changes to the spraying speed: at the point `d` metres before `t`'s start
/// along the way (a waypoint inserted there, on a leg already flown, unless
/// one lies within [`SLOW_SNAP_M`] before it), or from the start when the
/// way is too short to speed up and slow down again (`2 d - lead` at least,
/// taken as `2 d`). `d` 0: no change needed.
fn slow_after(route: &mut Vec<(Pt, bool)>, here: Pt, t: &crate::coverage::Stretch, d: f64) -> Slow {
    let Some(&start) = t.path.first() else {
        return Slow::AtStart;
    };
    if d <= 0.0 {
        return Slow::AtStart;
    }
    let way: Vec<Pt> = std::iter::once(here)
        .chain(route.iter().map(|r| r.0))
        .chain(std::iter::once(start))
        .collect();
    let total: f64 = way.windows(2).map(|w| geom::dist(w[0], w[1])).sum();
    if total < 2.0 * d {
        return Slow::AtStart;
    }
    // walk back from the start: segment (j, j + 1) holds the point d before it
    let mut back = 0.0;
    for j in (0..way.len() - 1).rev() {
        let l = geom::dist(way[j], way[j + 1]);
        if back + l < d {
            back += l;
            continue;
        }
        let q = geom::lerp(way[j + 1], way[j], (d - back) / l);
        if geom::dist(q, way[j]) < SLOW_SNAP_M {
            // a waypoint just before it: slow there (way[0] is `here`)
            return if j == 0 {
                Slow::AtStart
            } else {
                Slow::After(j - 1)
            };
        }
        // way[j] is route[j - 1] (or `here`): q goes in after it
        route.insert(j, (q, false));
        return Slow::After(j);
    }
    Slow::AtStart
}

/// A waypoint within this many metres before the slow-down point serves as
/// it (slowing a little earlier is safe).
pub const SLOW_SNAP_M: f64 = 1.0;

/// Whether the lead-in of sprayed stretch `s` lies strictly on the way
/// from `here` to its start: the approach flies through it without a
/// waypoint of its own (the pump ON after the start may fire up to the lead
/// early along that line, which the planner found sprayable).
fn lead_on_the_way(here: Pt, s: &crate::coverage::Stretch) -> bool {
    let Some(&start) = s.path.first() else {
        return false;
    };
    geom::dist(here, s.lead_in) > 1e-6
        && geom::dist(s.lead_in, start) > 1e-6
        && geom::dist_point_segment(s.lead_in, here, start) < 1e-6
}

/// Segments flown with the pump on, each with the lead before it where the
/// pump may already run: `(seq of the NAV item ending it, from, to)`.
type Sprayed = Vec<(usize, Pt, Pt)>;
/// Flown polylines between climbs and returns: `(seq of their first item, points)`.
type Paths = Vec<(usize, Vec<Pt>)>;

fn walk(
    problem: &Problem,
    built: &BuiltMission,
    lead: f64,
) -> Result<(Sprayed, Paths), MissionError> {
    let items = &built.set.mission;
    let model = PumpModel::of_vehicle(&problem.vehicle);
    let home = problem.home;
    let mut here = home;
    let mut prev = home;
    let mut on = false;
    let mut just_on = false;
    let mut sprayed = Vec::new();
    let mut paths: Vec<(usize, Vec<Pt>)> = vec![(0, vec![home])];
    for (seq, it) in items.iter().enumerate().skip(1) {
        if !super::check::is_nav(it.command) {
            match model.effect(it) {
                PumpEffect::On => {
                    // a level change while on (rate zones) starts no strip
                    just_on = !on;
                    on = true;
                }
                PumpEffect::Off => on = false,
                PumpEffect::None => {}
                PumpEffect::Unknown => {
                    return Err(fail(
                        seq,
                        "pump command sets neither the pump's on nor its off value",
                    ))
                }
            }
            continue;
        }
        let vertical = matches!(
            it.command,
            cmd::NAV_TAKEOFF | cmd::NAV_LAND | cmd::NAV_RETURN_TO_LAUNCH
        );
        if on && vertical {
            return Err(fail(
                seq,
                format!(
                    "the pump is on during a climb, landing or return (command {})",
                    it.command
                ),
            ));
        }
        let target = match (it.command, built.enu.get(seq).copied().flatten()) {
            (cmd::NAV_RETURN_TO_LAUNCH, _) => home,
            (_, Some(p)) => p,
            (_, None) => here,
        };
        if on && geom::dist(here, target) > 1e-6 {
            let from = if just_on {
                // the pump may start up to `lead` before the waypoint that
                // turns it on: the leg into it must be that long, or the
                // strip tested here would not be all it may spray
                let back = geom::dist(prev, here);
                if back < lead - 1e-6 {
                    return Err(fail(
                        seq,
                        format!(
                            "the pump ON may fire {lead} m early, before the {back:.2} m leg into its waypoint"
                        ),
                    ));
                }
                if back > 1e-9 {
                    geom::lerp(here, prev, (lead / back).min(1.0))
                } else {
                    here
                }
            } else {
                here
            };
            if just_on {
                sprayed.push((seq, from, here));
            }
            sprayed.push((seq, here, target));
            just_on = false;
        }
        if geom::dist(here, target) > 1e-6 {
            if let Some((_, p)) = paths.last_mut() {
                p.push(target);
            }
            prev = here;
            here = target;
        }
        if vertical {
            paths.push((seq, vec![here]));
        }
    }
    if on {
        return Err(fail(
            items.len().saturating_sub(1),
            "the pump is still on when the mission ends",
        ));
    }
    Ok((sprayed, paths))
}

/// Checks an area mission (see the module docs). Without `cov` the
/// "only along a planned swath" rule is skipped; the others always hold.
pub fn check_area(
    problem: &Problem,
    built: &BuiltMission,
    cov: Option<&Coverage>,
) -> Result<(), MissionError> {
    let items = &built.set.mission;
    if built.enu.len() != items.len() {
        return Err(fail(0, "positions do not match the items"));
    }
    let world = World::new(problem).map_err(|e| fail(0, e.to_string()))?;
    let lead = crate::coverage::lead_m(problem);
    let (sprayed, paths) = walk(problem, built, lead)?;
    super::check::check_reached(problem, built)?;
    for (seq, p) in built.enu.iter().enumerate() {
        if let Some(p) = p {
            if !world.point_free(*p) {
                return Err(fail(
                    seq,
                    format!(
                        "position ({:.2}, {:.2}) m is outside the field or inside a grown obstacle",
                        p.x, p.y
                    ),
                ));
            }
        }
    }
    for (start, path) in &paths {
        if path.len() > 1 && !world.flown_path_clear(path, problem.vehicle.waypoint_radius) {
            return Err(fail(*start, format!(
                "the path flown from here, rounding waypoints within {} m, leaves the field or touches a grown obstacle",
                problem.vehicle.waypoint_radius
            )));
        }
    }
    if let Some(cov) = cov {
        for &(seq, a, b) in &sprayed {
            // on one stretch's flown line: the segment's ends and points
            // every half metre between (a run across collinear windows, as a
            // sortie's cut near a swath's end flies, counts; a chord across
            // a corner does not)
            let steps = (geom::dist(a, b) / 0.5).ceil().max(1.0) as usize;
            let on_plan = cov.stretches.iter().filter(|s| s.spray).any(|s| {
                let f = s.flown();
                (0..=steps).all(|i| {
                    let q = geom::lerp(a, b, i as f64 / steps as f64);
                    f.windows(2)
                        .any(|w| geom::dist_point_segment(q, w[0], w[1]) < 1e-3)
                })
            });
            if !on_plan {
                return Err(fail(seq, format!(
                    "the pump is on from ({:.2}, {:.2}) to ({:.2}, {:.2}) m, which is no planned swath",
                    a.x, a.y, b.x, b.y
                )));
            }
        }
    }
    let Some(a) = &problem.area else {
        return Ok(());
    };
    let region = Region::new(problem, &world);
    let mut worst: Option<(usize, f64)> = None;
    for &(seq, p, q) in &sprayed {
        let st: MultiPolygon<f64> = strip(&[p, q], a.swath_m);
        let bad = st.difference(&region.sprayable).unsigned_area();
        if bad > FORBIDDEN_TOL_M2 && worst.is_none_or(|w| bad > w.1) {
            worst = Some((seq, bad));
        }
    }
    if let Some((seq, bad)) = worst {
        return Err(fail(
            seq,
            format!(
            "the pump is on over {bad:.2} m² outside the field, over a no-spray zone or an obstacle"
        ),
        ));
    }
    Ok(())
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;
    use crate::coverage::plan_area;
    use crate::plan::testutil::area_problem as problem;

    /// Every strip starts at the spraying speed: the `DO_CHANGE_SPEED` to it
    /// acts at least `slow_down_m` before the strip's start along the
    /// flown path (after a stop, e.g. the takeoff, the vehicle accelerates
    /// from rest as at every turn: not asserted). Returns how many strips
    /// followed a change of speed.
    pub(crate) fn assert_strips_start_at_the_spraying_speed(
        p: &Problem,
        built: &BuiltMission,
        spray: f64,
        lead: f64,
    ) -> usize {
        let model = PumpModel::Known(p.vehicle.pump.clone());
        let (mut here, mut cum) = (p.home, 0.0);
        let (mut speed, mut from, mut since) = (None::<f64>, None::<f64>, 0.0);
        let mut changed = 0;
        for (seq, it) in built.set.mission.iter().enumerate() {
            if let (true, Some(Some(at))) = (
                crate::mission::check::is_nav(it.command),
                built.enu.get(seq).copied(),
            ) {
                cum += geom::dist(here, at);
                here = at;
            } else if it.command == cmd::DO_CHANGE_SPEED {
                let v = f64::from(it.param2);
                assert_ne!(speed, Some(v), "seq {seq}: the speed already set");
                (from, speed, since) = (speed, Some(v), cum);
            } else if model.effect(it) == PumpEffect::On {
                let v = speed.expect("a speed is set before the pump runs");
                assert!((v - spray).abs() < 1e-4, "seq {seq}: pump ON at {v} m/s");
                if let Some(v0) = from {
                    let need = slow_down_m(p, v0, spray, lead);
                    assert!(
                        cum - since >= need - 1e-6,
                        "seq {seq}: {} m from {v0} m/s to the spraying speed, {need} m needed",
                        cum - since
                    );
                    changed += 1;
                }
                from = None;
            }
        }
        changed
    }

    #[test]
    fn area_missions_build_and_pass_their_checks_on_both_autopilots() {
        for ap in [Autopilot::ArduPilot, Autopilot::Px4] {
            let p = problem(ap);
            let cov = plan_area(&p).unwrap();
            let built = build_area(&p, &cov, Some(5000)).unwrap();
            let items = &built.set.mission;
            let ons = items
                .iter()
                .filter(|i| {
                    pump::PumpModel::Known(p.vehicle.pump.clone()).effect(i) == PumpEffect::On
                })
                .count();
            assert_eq!(ons, cov.stretches.iter().filter(|s| s.spray).count());
            // the spraying speed is set, and the transit speed restored
            assert!(items
                .iter()
                .any(|i| i.command == cmd::DO_CHANGE_SPEED && i.param2 == 4.0));
            // the check hook finds it sound without the coverage too
            crate::mission::check_built(&p, &built).unwrap();
            if ap == Autopilot::Px4 {
                assert!(items.iter().any(|i| i.command == cmd::NAV_WAYPOINT
                    && i.param2 == crate::coverage::lead_m(&p) as f32));
            }
        }
    }

    /// The lead-in, start and lead-out radii of 0.3 m (PX4's stall: a
    /// waypoint flown by outside its radius) are refused; the lead's radius
    /// passes.
    #[test]
    fn a_px4_area_mission_with_waypoints_it_never_reaches_is_refused() {
        let p = problem(Autopilot::Px4);
        let cov = plan_area(&p).unwrap();
        let mut built = build_area(&p, &cov, Some(5000)).unwrap();
        let lead = crate::coverage::lead_m(&p) as f32;
        assert!(lead > 0.3, "{lead}");
        for it in built.set.mission.iter_mut() {
            if it.command == cmd::NAV_WAYPOINT && it.param2 == lead {
                it.param2 = 0.3;
            }
        }
        let e = check_area(&p, &built, Some(&cov)).unwrap_err().to_string();
        assert!(e.contains("never count it reached"), "{e}");
    }

    #[test]
    fn a_pump_left_on_over_the_pond_is_refused() {
        let p = problem(Autopilot::ArduPilot);
        let cov = plan_area(&p).unwrap();
        let mut built = build_area(&p, &cov, Some(5000)).unwrap();
        // drop every pump OFF but the last: the pump stays on across transits and the pond
        let model = PumpModel::Known(p.vehicle.pump.clone());
        let offs: Vec<usize> = built
            .set
            .mission
            .iter()
            .enumerate()
            .filter(|(_, i)| model.effect(i) == PumpEffect::Off)
            .map(|(k, _)| k)
            .collect();
        for &k in offs.iter().rev().skip(1) {
            built.set.mission.remove(k);
            built.enu.remove(k);
        }
        let e = check_area(&p, &built, Some(&cov)).unwrap_err().to_string();
        assert!(e.contains("no planned swath"), "{e}");
        // and a detour over the pond with the pump on, after the first ON
        let on = built
            .set
            .mission
            .iter()
            .position(|i| model.effect(i) == PumpEffect::On)
            .unwrap();
        let wp = built
            .set
            .mission
            .iter()
            .find(|i| i.command == cmd::NAV_WAYPOINT)
            .copied()
            .unwrap();
        built.set.mission.insert(on + 1, wp);
        built.enu.insert(on + 1, Some(geom::pt(60.0, 30.0)));
        let e = check_area(&p, &built, None).unwrap_err().to_string();
        assert!(
            e.contains("outside the field, over a no-spray zone or an obstacle"),
            "{e}"
        );
    }

    /// The sprayed stretches whose lead-in is not on their own line: the
    /// approach flies straight into the start (no lead-in waypoint).
    fn dropped_leads(cov: &Coverage) -> Vec<&crate::coverage::Stretch> {
        cov.stretches
            .iter()
            .filter(|s| s.spray && s.path.len() == 2)
            .filter(|s| {
                let (a, b) = (s.path[0], s.path[1]);
                geom::orient(a, b, s.lead_in).abs() / geom::dist(a, b) > 1e-3
            })
            .collect()
    }

    #[test]
    fn the_early_on_is_checked_along_the_leg_flown_into_the_start() {
        use crate::scenario::model::NoSprayZone;
        // no headland: beyond a swath's end only the early-ON strip of the
        // next swath's diagonal approach reaches (the planner keeps every
        // swath's lead-in on its line; each turn is made the straight way
        // into the next start here, as a ring's entry may be)
        let mut p = problem(Autopilot::ArduPilot);
        p.area.as_mut().unwrap().headland_passes = 0;
        let mut cov = plan_area(&p).unwrap();
        let lead = crate::coverage::lead_m(&p);
        for k in 1..cov.stretches.len() {
            let (t, s) = (&cov.stretches[k - 1], &cov.stretches[k]);
            if t.spray || t.path.len() != 2 || !s.spray || s.path.len() != 2 {
                continue;
            }
            let (from, start) = (t.path[0], s.path[0]);
            let back = geom::dist(from, start);
            if back < 2.0 * lead {
                continue;
            }
            let q = geom::lerp(start, from, lead / back);
            cov.stretches[k - 1].path[1] = q;
            cov.stretches[k - 1].lead_out = q;
            cov.stretches[k].lead_in = q;
        }
        let built = build_area(&p, &cov, Some(5000)).unwrap();
        let dropped = dropped_leads(&cov);
        assert!(!dropped.is_empty(), "no swath flown in without a lead-in");
        // no waypoint at a dropped lead-in: the vehicle flies through it
        for s in &dropped {
            assert!(
                !built
                    .enu
                    .iter()
                    .flatten()
                    .any(|e| geom::dist(*e, s.lead_in) < 1e-6),
                "a waypoint at the lead-in {:?}",
                s.lead_in
            );
        }
        // every other place the pump may run, and the lead along the swath
        // line (where a check that ignored the flown leg would put it)
        let w = p.area.as_ref().unwrap().swath_m;
        let mut others: Vec<MultiPolygon<f64>> = Vec::new();
        for s in cov.stretches.iter().filter(|s| s.spray) {
            let (a, b) = (s.path[0], s.path[1]);
            let back = geom::lerp(a, b, -lead / geom::dist(a, b));
            others.push(strip(&[back, a], w));
            others.push(strip(&s.path, w));
            others.push(strip(&[s.path[s.path.len() - 1], s.lead_out], w));
        }
        // a 0.4 m square zone in one early-ON strip (the side away from the
        // swath), clear of every other strip and inside the field
        let field = crate::coverage::region::polygon(&p.field);
        let mut zone = None;
        'find: for s in &dropped {
            let (q, st) = (s.lead_in, s.path[0]);
            let d = geom::scale(geom::sub(st, q), 1.0 / geom::dist(q, st));
            for side in [1.0, -1.0] {
                let n = geom::scale(geom::pt(-d.y, d.x), side * (w / 2.0 - 0.3));
                let c = geom::add(geom::lerp(q, st, 0.5), n);
                let sq: Vec<Pt> = [(-0.2, -0.2), (0.2, -0.2), (0.2, 0.2), (-0.2, 0.2)]
                    .iter()
                    .map(|&(x, y)| geom::pt(c.x + x, c.y + y))
                    .collect();
                let z = MultiPolygon::new(vec![crate::coverage::region::polygon(&sq)]);
                let clear = others
                    .iter()
                    .all(|o| o.intersection(&z).unsigned_area() < 1e-9);
                let inside = z.difference(&field).unsigned_area() < 1e-9;
                let hit = strip(&[q, st], w).intersection(&z).unsigned_area();
                if clear && inside && hit > FORBIDDEN_TOL_M2 {
                    zone = Some(sq);
                    break 'find;
                }
            }
        }
        let sq = zone.expect("an early-ON strip reaching where nothing else sprays");
        // the mission as planned passes; with that zone declared, the
        // early-ON strip (and only it) sprays over it
        check_area(&p, &built, Some(&cov)).unwrap();
        let mut p2 = p.clone();
        p2.area.as_mut().unwrap().no_spray.push(NoSprayZone {
            id: "ditch".into(),
            ring: sq,
        });
        let e = check_area(&p2, &built, Some(&cov)).unwrap_err().to_string();
        assert!(
            e.contains("outside the field, over a no-spray zone or an obstacle"),
            "{e}"
        );
        // and the planner's own mission, given the zone, sprays clear of it
        let cov2 = plan_area(&p2).unwrap();
        assert!(cov2.figures.forbidden_m2 < 0.01, "{:?}", cov2.figures);
        build_area(&p2, &cov2, Some(5000)).unwrap();
    }

    #[test]
    fn an_area_sprayer_mission_relies_on_one_set_of_sprayer_parameters() {
        let mut p = problem(Autopilot::ArduPilot);
        p.vehicle.pump = Pump::Sprayer;
        let cov = plan_area(&p).unwrap();
        let built = build_area(&p, &cov, Some(5000)).unwrap();
        let texts: Vec<&str> = built.params.iter().map(|r| r.text.as_str()).collect();
        let named = |n: &str| {
            built
                .params
                .iter()
                .filter(|r| r.names.iter().any(|x| x == n))
                .collect::<Vec<_>>()
        };
        // each sprayer parameter once, the speed-scaled set
        for n in [
            "SPRAY_PUMP_RATE",
            "SPRAY_PUMP_MIN",
            "SPRAY_SPEED_MIN",
            "SPRAY_ENABLE",
        ] {
            assert_eq!(named(n).len(), 1, "{n}: {texts:?}");
        }
        // AC_Sprayer: output % = SPRAY_PUMP_RATE × m/s: full at the spraying speed
        let rate = match named("SPRAY_PUMP_RATE")[0].rule {
            ParamRule::Eq(v) => f64::from(v),
            r => panic!("{r:?}"),
        };
        assert!((rate * cov.spray_speed - 100.0).abs() < 0.5, "{rate}");
        assert_eq!(named("SPRAY_SPEED_MIN")[0].rule, ParamRule::Eq(50.0));
        assert!(!texts.iter().any(|t| t.contains("hover")), "{texts:?}");
        assert!(
            built.notes.iter().all(|n| !n.contains("SPRAY_")),
            "{:?}",
            built.notes
        );
        // the scenario's own values are the ones relied on
        p.vehicle.sprayer.pump_rate = Some(25.0);
        p.vehicle.sprayer.speed_min_cms = Some(80.0);
        let built = build_area(&p, &cov, Some(5000)).unwrap();
        let t: Vec<&str> = built.params.iter().map(|r| r.text.as_str()).collect();
        assert!(
            t.iter().any(|x| x.starts_with("SPRAY_PUMP_RATE = 25.0")),
            "{t:?}"
        );
        assert!(
            t.iter().any(|x| x.starts_with("SPRAY_SPEED_MIN = 80")),
            "{t:?}"
        );
    }
}
