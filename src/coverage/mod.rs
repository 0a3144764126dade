//! Area coverage (issue 10): the whole field sprayed in parallel swaths,
//! with headland passes, around obstacles and no-spray zones. Pure: no I/O,
//! no clock, no global RNG.
//!
//! # Method
//! 1. [`region`]: the sprayable region S = field - grown blocking obstacles
//!    - low obstacles - no-spray zones (geo boolean ops).
//! 2. Headland: pass k (0-based) is every ring (outer boundary and each
//!    hole: around obstacles and zones the field continues around) of S
//!    shrunk by `(k + 1/2) d + 0.15 m`, `d = swath (1 - overlap)`.
//! 3. Inner area I = S shrunk by `passes * d` (S itself with no headland).
//!    Swath lines `d` apart cross I at the bearing that minimises the
//!    estimated job time (spraying time plus a stop, `v / accel`, and a hop
//!    at every piece end: turns are stops for a multicopter), or
//!    `angle_deg` ("auto" plans the [`AUTO_TRIALS`] best-estimated bearings
//!    and [`REFINE_DEG`] either side of the best, scoring job time plus the
//!    time to spray what a bearing leaves uncovered). A piece of a line runs
//!    as far as its strip reaches into I (so slanted edges leave no
//!    saw-tooth gaps) less the fraction [`swaths::end_trim`] of that reach
//!    past the centre line's end (no lower than [`COVER_FLOOR_PCT`] covered),
//!    and only where the line
//!    is `lead` inside "safe" = S shrunk by half a swath + 0.15 m, so the
//!    strip of the flown run never leaves S.
//! 4. [`swaths::cells`]: pieces are grouped into boustrophedon cells
//!    (consecutive lines with one overlapping piece each side); each cell
//!    is flown as a zigzag.
//! 5. [`route`]: headland rings first (nearest ring, entered at its vertex
//!    nearest the vehicle), then the cells in the order found by the paper's
//!    PSO over random keys (entry corners exact by DP, 2-opt/Or-opt local
//!    search written back into the keys; exact enumeration up to
//!    [`route::EXACT_MAX`] cells), then the swaths re-ordered one by one
//!    across cell borders ([`route::polish_runs`]). Costs are job time on
//!    lazily exact legs. Transits are the exact leg planner's legs
//!    ([`crate::plan::legs::repair_leg`]): inside the field, clear of the
//!    grown obstacles, rounding corners within the waypoint radius.
//!
//! # Acceptance radius
//! An autopilot counts a waypoint reached within its acceptance radius `r`
//! (ArduPilot `WPNAV_RADIUS`, PX4 the item's param2, which sprayplan sets to
//! `vehicle.point_accept_radius`): a pump ON after the waypoint at a strip's
//! start runs from up to `r` before it, a pump OFF after a waypoint `r` past
//! the strip's end stops between the end and `r` beyond. Every sprayed
//! stretch is flown as `lead_in` (`r` before the start, pump off), start
//! (pump ON after it), ..., `lead_out` (`r` past the end, pump OFF after
//! it): the planned strip is always sprayed, and the pump may run over
//! `[start - r, end + r]` along the same line, which the planner keeps in S.
//! A swath always keeps its lead-in on its own line: flown straight from
//! the previous swath's lead-out to its start (`r + sqrt(spacing² + r²)`
//! instead of `2r + spacing`), the pump ON would fire on that diagonal,
//! sweeping the headland band while the vehicle turns, which the flight
//! model's dose map prices above the few seconds saved (area-field: 80.3 %
//! instead of 78.4 % within ±10 %, 14.3 % instead of 16.1 % above 1.5×, the
//! job 72 s longer). A headland ring, whose entry lies on a straight side,
//! is entered straight where the approach into its start has a last
//! segment at least `r` long whose last `r` metres have a strip inside S:
//! its `lead_in` is then the point `r` before the start on that approach.

pub mod error;
pub mod figures;
pub mod region;
pub mod route;
pub mod swaths;

pub use error::CoverageError;
pub use figures::Figures;

use crate::geom::{self, pt};
use crate::plan::legs::repair_leg;
use crate::plan::world::World;
use crate::scenario::model::{Area, Autopilot, Problem, Pt};
use region::{inset, rings, Region, SAFETY_M};
use serde::Serialize;
use swaths::{Axes, Piece};

/// What a stretch of the coverage path is.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
pub enum StretchKind {
    /// A headland pass (0 = outermost) round one ring.
    Headland { pass: usize },
    /// A swath of boustrophedon cell `cell`.
    Swath { cell: usize },
    /// Pump off: from one sprayed stretch to the next, or home.
    Transit,
}

/// One stretch of the coverage path. A sprayed one (`spray`) is "a stretch
/// flown with the pump on": `path` is the planned strip's centre line (the
/// strip is the swath wide), flown from `lead_in` to `lead_out` (see the
/// module docs); builder, checks and figures all use this one type.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Stretch {
    pub kind: StretchKind,
    pub spray: bool,
    /// Index among the sprayed stretches in flying order (headland rings and
    /// swaths alike); `None` for transits.
    pub swath: Option<usize>,
    /// The polyline: a transit from its start to its end, or a strip's centre line.
    pub path: Vec<Pt>,
    /// For a sprayed stretch: where the vehicle joins its line (pump off)
    /// and leaves it (pump OFF issued there); equal to the path ends for transits.
    pub lead_in: Pt,
    pub lead_out: Pt,
    /// Metres along the coverage path at `path[0]`.
    pub start_m: f64,
}

impl Stretch {
    /// The polyline the vehicle flies for this stretch: lead-in, path, lead-out.
    pub fn flown(&self) -> Vec<Pt> {
        if !self.spray {
            return self.path.clone();
        }
        let mut v = vec![self.lead_in];
        v.extend(self.path.iter().copied());
        v.push(self.lead_out);
        v.dedup_by(|a, b| geom::dist(*a, *b) < 1e-9);
        v
    }

    pub fn length_m(&self) -> f64 {
        geom::path_length(&self.path)
    }
}

/// The planned coverage of an area.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Coverage {
    /// Home, transit, sprayed, transit, ..., home.
    pub stretches: Vec<Stretch>,
    /// Swath bearing, degrees clockwise from north, in [0, 180).
    pub bearing_deg: f64,
    pub swath_m: f64,
    /// Lead before and after each sprayed stretch, metres (the acceptance radius).
    pub lead_m: f64,
    /// Speed along sprayed stretches and on transits, m/s.
    pub spray_speed: f64,
    pub transit_speed: f64,
    pub cells: usize,
    pub headland_rings: usize,
    /// Sprayable region rings (outer and holes), for drawing.
    #[serde(skip)]
    pub sprayable: Vec<Vec<Pt>>,
    pub figures: Figures,
}

/// The acceptance radius the autopilot applies at the pump waypoints.
/// PX4 counts a waypoint reached only within its radius: at least the one
/// it is sure to take when flown by at the spraying speed
/// ([`crate::scurve::px4_reach_radius`]).
pub fn lead_m(problem: &Problem) -> f64 {
    match problem.vehicle.autopilot {
        Autopilot::ArduPilot => problem.vehicle.waypoint_radius,
        Autopilot::Px4 => {
            // the fastest strip: a rate zone flown faster (issue 18) too
            let spray = problem.area.as_ref().map_or(0.0, |a| {
                a.fastest_spray_speed(
                    problem.vehicle.flow_lpm,
                    problem.vehicle.flow_curve.is_some(),
                )
            });
            problem
                .vehicle
                .point_accept_radius
                .max(crate::scurve::px4_reach_radius(spray))
        }
    }
}

/// A sprayed unit before ordering.
struct Run {
    kind: StretchKind,
    path: Vec<Pt>,
    lead_in: Pt,
    lead_out: Pt,
}

impl Run {
    /// The same run flown the other way.
    fn reversed(self) -> Run {
        let mut path = self.path;
        path.reverse();
        Run {
            kind: self.kind,
            path,
            lead_in: self.lead_out,
            lead_out: self.lead_in,
        }
    }
}

/// Where a headland ring may be entered: at a vertex, or at a point (given
/// beside it) inserted after vertex `i` on the edge from it.
#[derive(Clone, Copy, Debug, PartialEq)]
enum RingEntry {
    Vertex(usize),
    OnEdge(usize),
}

/// The entries of `ring` for a vehicle at `from`: every vertex whose two
/// edges are at least `lead` long, and on every edge at least `2 lead`
/// long its point nearest `from` at least `lead` from both ends; every
/// vertex where there is none (each with its position).
fn ring_entries(ring: &[Pt], from: Pt, lead: f64) -> Vec<(Pt, RingEntry)> {
    let n = ring.len();
    let mut out = Vec::new();
    for i in 0..n {
        let (prev, v, next) = (ring[(i + n - 1) % n], ring[i], ring[(i + 1) % n]);
        if geom::dist(prev, v) >= lead && geom::dist(v, next) >= lead {
            out.push((v, RingEntry::Vertex(i)));
        }
        let l = geom::dist(v, next);
        if l >= 2.0 * lead && l > 1e-9 {
            let d = geom::sub(next, v);
            let t = (geom::dot(geom::sub(from, v), d) / l).clamp(lead, l - lead);
            // strictly inside the edge: a vertex entry covers its ends
            if t > 1e-6 && t < l - 1e-6 {
                out.push((geom::lerp(v, next, t / l), RingEntry::OnEdge(i)));
            }
        }
    }
    if out.is_empty() {
        out = ring
            .iter()
            .enumerate()
            .map(|(i, p)| (*p, RingEntry::Vertex(i)))
            .collect();
    }
    out
}

fn ring_run(ring: &[Pt], start: usize, lead: f64, pass: usize) -> Run {
    let n = ring.len();
    let mut path: Vec<Pt> = (0..=n).map(|k| ring[(start + k) % n]).collect();
    path.dedup_by(|a, b| geom::dist(*a, *b) < 1e-9);
    let v0 = ring[start];
    let prev = ring[(start + n - 1) % n];
    let next = ring[(start + 1) % n];
    let back = geom::dist(prev, v0).max(1e-9);
    let fwd = geom::dist(v0, next).max(1e-9);
    Run {
        kind: StretchKind::Headland { pass },
        lead_in: geom::lerp(v0, prev, (lead / back).min(1.0)),
        lead_out: geom::lerp(v0, next, (lead / fwd).min(1.0)),
        path,
    }
}

fn piece_run(axes: &Axes, p: &Piece, forward: bool, lead: f64, cell: usize) -> Run {
    let (a, b) = if forward { (p.s0, p.s1) } else { (p.s1, p.s0) };
    let dir = if forward { 1.0 } else { -1.0 };
    Run {
        kind: StretchKind::Swath { cell },
        path: vec![axes.at(a, p.t), axes.at(b, p.t)],
        lead_in: axes.at(a - dir * lead, p.t),
        lead_out: axes.at(b + dir * lead, p.t),
    }
}

/// Plans the coverage of `problem.area` (see the module docs).
pub fn plan_area(problem: &Problem) -> Result<Coverage, CoverageError> {
    let area: &Area = problem
        .area
        .as_ref()
        .ok_or_else(|| CoverageError::NothingToSpray("the scenario has no area".into()))?;
    let world = World::new(problem)?;
    let region = Region::new(problem, &world);
    let w = area.swath_m;
    let d = w * (1.0 - area.overlap);
    let lead = lead_m(problem);
    let v = &problem.vehicle;
    let stop_s = area.spray_speed / v.kinematics.accel.max(0.1);

    // headland rings, outermost pass first
    let mut ring_list: Vec<(usize, Vec<Pt>)> = Vec::new();
    for k in 0..area.headland_passes {
        let r = inset(&region.sprayable, (k as f64 + 0.5) * d + SAFETY_M);
        for ring in rings(&r) {
            if region::ring_length(&ring) > 2.0 * lead + 1.0 {
                ring_list.push((k, ring));
            }
        }
    }
    let inner = inset(&region.sprayable, area.headland_passes as f64 * d);
    let inner_rings = rings(&inner);
    let safe_rings = rings(&inset(&region.sprayable, w / 2.0 + SAFETY_M));
    let auto = area.angle_deg.is_none() && !inner_rings.is_empty();
    let bearings = match area.angle_deg {
        Some(a) => vec![a],
        None if inner_rings.is_empty() => vec![0.0],
        None => {
            let mut b =
                swaths::ranked_bearings(&inner_rings, w, d, area.spray_speed, stop_s, AUTO_TRIALS);
            // and the field's main edge directions, which the estimate can
            // rank below a degree beside them (an L-shaped field at 1° off
            // its sides is cut into slivers)
            for e in swaths::main_edge_bearings(&inner_rings, MAIN_EDGES) {
                let near = b.iter().any(|&o| {
                    let d = (o - e).rem_euclid(180.0);
                    d.min(180.0 - d) < 0.5
                });
                if !near {
                    b.push(e);
                }
            }
            b
        }
    };
    let plan = |b: f64| -> Result<Coverage, CoverageError> {
        let at = |trim: f64| {
            plan_at(
                problem,
                &world,
                &region,
                &ring_list,
                [&inner_rings, &safe_rings],
                b,
                trim,
            )
        };
        let mut c = at(swaths::END_TRIM_MAX)?;
        // slanted ends trimmed only while the field stays well covered
        if c.figures.covered_pct < COVER_FLOOR_PCT {
            let full = at(0.0)?;
            if full.figures.covered_pct > c.figures.covered_pct {
                c = full;
            }
        }
        Ok(c)
    };
    // a later (worse-estimated) bearing must be faster by more than
    // TIME_TIE: differences below the time model's accuracy keep the
    // estimate's choice (a rectangle keeps its swaths along its side)
    let better = |c: &Coverage, best: &Option<Coverage>| {
        best.as_ref()
            .is_none_or(|x| score_s(c) < score_s(x) * (1.0 - TIME_TIE))
    };
    // plan the few best-estimated bearings in full; keep the fastest job
    // (counting the time to spray what it leaves uncovered)
    let mut best: Option<Coverage> = None;
    for b in bearings {
        let c = plan(b)?;
        if better(&c, &best) {
            best = Some(c);
        }
    }
    // then a few degrees either side of the winner, planned in full too
    if let (true, Some(b0)) = (auto, best.as_ref().map(|c| c.bearing_deg)) {
        for db in REFINE_DEG {
            let c = plan((b0 + db).rem_euclid(180.0))?;
            if better(&c, &best) {
                best = Some(c);
            }
        }
    }
    best.ok_or_else(|| CoverageError::NothingToSpray("no swath bearing".into()))
}

/// What a bearing's coverage costs: its predicted job time plus the time
/// it would take to spray the ground it leaves uncovered (that area over
/// the swath width, at the spraying speed), so that no bearing wins by
/// leaving more of the field unsprayed (slanted swath ends, see
/// [`swaths::END_TRIM_MAX`]).
fn score_s(c: &Coverage) -> f64 {
    let f = &c.figures;
    let gap_m2 = (f.sprayable_ha * 10_000.0 * (1.0 - f.covered_pct / 100.0)).max(0.0);
    f.time_s + gap_m2 / c.swath_m / c.spray_speed.max(0.1)
}

/// Transit time from `a` to `b`: the exact leg planner's leg (straight where
/// clear) at `vehicle.speed`, plus `stop_s` per corner; infinite when no
/// clear leg exists.
fn transit_s(world: &World, problem: &Problem, a: Pt, b: Pt, stop_s: f64) -> f64 {
    let v = &problem.vehicle;
    let speed = v.speed.max(0.1);
    if world.segment_clear(a, b) {
        return geom::dist(a, b) / speed;
    }
    match repair_leg(world, a, b, &problem.planner, v.waypoint_radius) {
        Some(leg) => geom::path_length(&leg) / speed + figures::turns(&leg) as f64 * stop_s,
        None => f64::INFINITY,
    }
}

/// Strip area (m²) outside the sprayable region below which an early-ON
/// strip counts as sprayable (the polygon arithmetic's noise; well under
/// the checks' [`crate::mission::area::FORBIDDEN_TOL_M2`]).
pub const EARLY_ON_TOL_M2: f64 = 1e-3;

/// The strip `w` wide along `a`-`b` (flat ends) lies in the sprayable region.
pub fn strip_sprayable(region: &Region, a: Pt, b: Pt, w: f64) -> bool {
    use geo::{Area as _, BooleanOps};
    figures::strip(&[a, b], w)
        .difference(&region.sprayable)
        .unsigned_area()
        < EARLY_ON_TOL_M2
}

/// The approach to a sprayed run starting at `start` without a lead-in
/// waypoint: the exact leg from `at` straight to the strip's start, cut `lead` before it. The pump ON
/// after the start waypoint may fire up to `lead` early along that leg's
/// last segment, so this is taken only where that segment is at least
/// `lead` long and the strip of its last `lead` metres (the swath wide) is
/// sprayable ground (typically the headland band), and where it is shorter
/// than the approach through the lead-in (`via_len`). Returns the transit (from
/// `at` to the new lead-in point) and that point; `None` keeps the lead-in.
fn approach(
    problem: &Problem,
    world: &World,
    region: &Region,
    at: Pt,
    start: Pt,
    via_len: f64,
) -> Option<(Vec<Pt>, Pt)> {
    let lead = lead_m(problem);
    let w = problem.area.as_ref()?.swath_m;
    if lead <= 0.0 || geom::dist(at, start) < 1e-9 {
        return None;
    }
    let leg = if world.segment_clear(at, start) {
        vec![at, start]
    } else {
        repair_leg(
            world,
            at,
            start,
            &problem.planner,
            problem.vehicle.waypoint_radius,
        )?
    };
    let n = leg.len();
    if n < 2 {
        return None;
    }
    let prev = leg[n - 2];
    let back = geom::dist(prev, start);
    if back < lead {
        return None;
    }
    if geom::path_length(&leg) > via_len - 1e-9 {
        return None;
    }
    let q = geom::lerp(start, prev, lead / back);
    if !strip_sprayable(region, q, start, w) {
        return None;
    }
    let mut path = leg;
    path[n - 1] = q;
    path.dedup_by(|a, b| geom::dist(*a, *b) < 1e-9);
    Some((path, q))
}

/// How often a swath's lead-out is placed again for the turn it changes.
const LEAD_OUT_ITER: usize = 4;
/// How far past the strip's end the pump OFF is planned to act, m.
pub const LEAD_OUT_PAST_M: f64 = 0.5;

/// A swath flown as one leg from its start to its lead-out (see
/// [`crate::mission::area::one_leg`]).
fn one_leg_swath(s: &Stretch) -> bool {
    matches!(s.kind, StretchKind::Swath { .. }) && crate::mission::area::one_leg(s)
}

/// The first place the vehicle flies to on `leg` (from its lead-out to the
/// next strip's start): its first corner, else the start itself (the
/// lead-in on the straight way to the start has no waypoint).
pub(crate) fn first_target(leg: &[Pt], start: Pt) -> Pt {
    match leg {
        [_, q] if geom::dist_point_segment(*q, leg[0], start) < 1e-6 => start,
        [_, q, ..] => *q,
        _ => start,
    }
}

/// Swath `s`'s lead-out `want` m past its end on its line (at least
/// `lead`, which the swath planner keeps in the sprayable region), `None`
/// where its strip would leave the sprayable region.
fn lead_out_at(region: &Region, s: &Stretch, want: f64, lead: f64, w: f64) -> Option<Pt> {
    let (a, end) = (s.path[0], s.path[1]);
    let l = geom::dist(a, end).max(1e-9);
    let p = geom::lerp(a, end, 1.0 + want.max(lead) / l);
    (want <= lead + 1e-9 || strip_sprayable(region, end, p, w)).then_some(p)
}

/// How far past a straight strip's end (`from` its start, lead-out now at
/// `at`, then on to `next`, at `vehicle.speed` when `fast`) its lead-out
/// goes so that the pump OFF after it acts [`LEAD_OUT_PAST_M`] past the
/// end: where the flight model completes the lead-out before reaching it
/// (ArduPilot where its blend into the next leg starts,
/// [`crate::sortie::time::TimeModel::pass_through_m`]; PX4 at its
/// acceptance radius, the lead, or there if that comes first), plus that
/// margin.
pub fn lead_out_want_m(
    problem: &Problem,
    model: &crate::sortie::time::TimeModel,
    from: Pt,
    at: Pt,
    next: Pt,
    fast: bool,
    lead: f64,
) -> f64 {
    let v = &problem.vehicle;
    let spray = problem.area.as_ref().map_or(v.speed, |a| a.spray_speed);
    let blend = model.pass_through_m(from, at, next, spray, if fast { v.speed } else { spray });
    let early = match v.autopilot {
        Autopilot::ArduPilot => blend,
        // within its radius, or where it turns into the next leg if sooner
        Autopilot::Px4 => blend.max(lead),
    };
    (early + LEAD_OUT_PAST_M).max(lead)
}

/// Covered % below which a bearing is planned again with its slanted swath
/// ends flown in full ([`swaths::END_TRIM_MAX`] is then 0): trimming them
/// never takes a field below this, or below what flying them gives.
pub const COVER_FLOOR_PCT: f64 = 99.3;

/// Relative job-time difference below which two bearings count as equal.
pub const TIME_TIE: f64 = 1e-3;

/// Offsets (degrees) from the best planned bearing that `"auto"` plans in
/// full as well: the estimate ranks whole degrees and edge directions 3°
/// apart, and the planned job time is not smooth in the bearing.
pub const REFINE_DEG: [f64; 2] = [-3.0, 3.0];

/// How many of the best-estimated bearings `"auto"` plans in full.
pub const AUTO_TRIALS: usize = 4;
/// "auto" also plans this many of the inner area's main edge directions
/// (longest in total), see [`swaths::main_edge_bearings`].
pub const MAIN_EDGES: usize = 2;

/// The coverage with swaths along `bearing` (the rest of [`plan_area`]).
fn plan_at(
    problem: &Problem,
    world: &World,
    region: &Region,
    ring_list: &[(usize, Vec<Pt>)],
    [inner_rings, safe_rings]: [&[Vec<Pt>]; 2],
    bearing: f64,
    trim_max: f64,
) -> Result<Coverage, CoverageError> {
    let Some(area) = problem.area.as_ref() else {
        return Err(CoverageError::NothingToSpray(
            "the scenario has no area".into(),
        ));
    };
    let w = area.swath_m;
    let d = w * (1.0 - area.overlap);
    let lead = lead_m(problem);
    let v = &problem.vehicle;
    let axes = Axes::bearing(bearing);
    let pieces = if inner_rings.is_empty() {
        Vec::new()
    } else {
        swaths::pieces(inner_rings, safe_rings, &axes, w, d, lead, trim_max)
    };
    if pieces.is_empty() && ring_list.is_empty() {
        return Err(CoverageError::NothingToSpray(format!(
            "no {w} m swath fits in the field once obstacles, no-spray zones and the margin are taken off"
        )));
    }
    let cells = swaths::cells(&pieces);

    // headland rings: nearest first, each entered where it is nearest the
    // vehicle among the points whose ring runs on straight for at least the
    // lead both ways (a vertex with both edges that long, or a point of an
    // edge at least the lead from its ends): the lead-in and the lead-out
    // then lie a whole lead before and past the start, so however early
    // the pump ON or OFF fires, nothing is sprayed off the ring and no gap
    // is left where it closes (a ring with no such point: its vertices)
    let mut runs: Vec<Run> = Vec::new();
    let mut here = problem.home;
    let mut left: Vec<usize> = (0..ring_list.len()).collect();
    while !left.is_empty() {
        let mut best = (f64::INFINITY, 0, here, RingEntry::Vertex(0));
        for (li, &r) in left.iter().enumerate() {
            for (p, e) in ring_entries(&ring_list[r].1, here, lead) {
                let dd = geom::dist(here, p);
                if dd < best.0 {
                    best = (dd, li, p, e);
                }
            }
        }
        let r = left.remove(best.1);
        let (ring, start) = match best.3 {
            RingEntry::Vertex(v) => (ring_list[r].1.clone(), v),
            RingEntry::OnEdge(i) => {
                let mut ring = ring_list[r].1.clone();
                ring.insert(i + 1, best.2);
                (ring, i + 1)
            }
        };
        let run = ring_run(&ring, start, lead, ring_list[r].0);
        here = run.lead_out;
        runs.push(run);
    }

    // cells: four entries each (first/last line, either end), zigzag inside
    let cell_runs = |c: usize, e: usize| -> Vec<Run> {
        let mut ps: Vec<&Piece> = cells[c].iter().map(|&i| &pieces[i]).collect();
        if e >= 2 {
            ps.reverse();
        }
        let first_forward = e % 2 == 0;
        ps.iter()
            .enumerate()
            .map(|(i, p)| piece_run(&axes, p, first_forward == (i % 2 == 0), lead, c))
            .collect()
    };
    let ends: Vec<route::CellEnds> = (0..cells.len())
        .map(|c| {
            let mut e4 = [(pt(0.0, 0.0), pt(0.0, 0.0)); 4];
            for (e, slot) in e4.iter_mut().enumerate() {
                let rs = cell_runs(c, e);
                if let (Some(f), Some(l)) = (rs.first(), rs.last()) {
                    *slot = (f.lead_in, l.lead_out);
                }
            }
            route::CellEnds { ends: e4 }
        })
        .collect();
    // transit costs in seconds: the exact leg at transit speed plus a stop
    // (v / accel) at each of its corners, as the job time counts them
    let stop_s = area.spray_speed / v.kinematics.accel.max(0.1);
    let speed = v.speed.max(0.1);
    let mut bound =
        |a: Pt, b: Pt| -> (f64, bool) { (geom::dist(a, b) / speed, world.segment_clear(a, b)) };
    let mut exact = |a: Pt, b: Pt| -> f64 { transit_s(world, problem, a, b, stop_s) };
    let order = route::order_refined(
        &ends,
        here,
        problem.home,
        &problem.planner,
        &mut bound,
        &mut exact,
    );
    let mut swath_runs: Vec<Run> = Vec::new();
    for (c, e) in order {
        swath_runs.extend(cell_runs(c, e));
    }
    // then run by run across cell borders (the cell zigzags as the start)
    let ends: Vec<route::RunEnds> = swath_runs
        .iter()
        .map(|r| route::RunEnds {
            a: r.lead_in,
            b: r.lead_out,
        })
        .collect();
    let seq: Vec<(usize, bool)> = (0..swath_runs.len()).map(|i| (i, true)).collect();
    let lower = |a: Pt, b: Pt| geom::dist(a, b) / speed;
    let polished = route::polish_runs(
        &ends,
        &seq,
        here,
        problem.home,
        &problem.planner,
        &lower,
        &mut exact,
    );
    let mut slots: Vec<Option<Run>> = swath_runs.into_iter().map(Some).collect();
    for (i, fwd) in polished {
        if let Some(r) = slots.get_mut(i).and_then(Option::take) {
            runs.push(if fwd { r } else { r.reversed() });
        }
    }

    // stretches with transits by the exact leg planner
    let radius = v.waypoint_radius;
    let model = crate::sortie::time::TimeModel::new(v);
    let mut stretches: Vec<Stretch> = Vec::new();
    let mut at = problem.home;
    let mut metres = 0.0;
    let transit = |a: Pt, b: Pt, what: &str| -> Result<Vec<Pt>, CoverageError> {
        if geom::dist(a, b) < 1e-9 {
            return Ok(vec![a]);
        }
        repair_leg(world, a, b, &problem.planner, radius).ok_or_else(|| {
            CoverageError::Unreachable {
                what: what.to_string(),
            }
        })
    };
    for (idx, run) in runs.into_iter().enumerate() {
        let what = match run.kind {
            StretchKind::Headland { pass } => {
                format!(
                    "headland pass {} near ({:.1}, {:.1}) m",
                    pass + 1,
                    run.path[0].x,
                    run.path[0].y
                )
            }
            _ => format!("swath near ({:.1}, {:.1}) m", run.path[0].x, run.path[0].y),
        };
        let plan_leg = |at: Pt| -> Result<(Vec<Pt>, Pt), CoverageError> {
            let via_lead = transit(at, run.lead_in, &what)?;
            let via_len = geom::path_length(&via_lead) + geom::dist(run.lead_in, run.path[0]);
            // a swath is entered from its lead-in on its own line: the pump
            // ON then fires on the strip's line, not on the diagonal from the
            // turn, which would sweep the headland band and start the strip
            // while the vehicle is still turning (the flight model's dose,
            // not the shorter turn, decides); a ring may be entered straight
            if matches!(run.kind, StretchKind::Swath { .. }) {
                return Ok((via_lead, run.lead_in));
            }
            Ok(approach(problem, world, region, at, run.path[0], via_len)
                .unwrap_or((via_lead, run.lead_in)))
        };
        let (mut leg, mut lead_in) = plan_leg(at)?;
        // the swath before flown out to where the firmware completes its
        // lead-out just past the strip's end (the turn into this leg
        // decides it): as one leg from its start when its strip stays in
        // the sprayable region that far, else with a waypoint at its end
        // (the mission builder decides by the same rule)
        if let Some(prev) = stretches.last_mut().filter(|s| one_leg_swath(s)) {
            let (first, first_m) = (at, metres);
            for _ in 0..LEAD_OUT_ITER {
                let next = first_target(&leg, run.path[0]);
                let fast = geom::path_length(&leg) > crate::mission::area::FAST_TRANSIT_M;
                let want = lead_out_want_m(problem, &model, prev.path[0], at, next, fast, lead);
                let Some(out) = lead_out_at(region, prev, want, lead, w) else {
                    // not that far: the lead-out as planned
                    if geom::dist(first, at) > 1e-9 {
                        (prev.lead_out, at, metres) = (first, first, first_m);
                        (leg, lead_in) = plan_leg(at)?;
                    }
                    break;
                };
                if geom::dist(out, at) < 0.01 {
                    break;
                }
                metres += geom::dist(prev.path[1], out) - geom::dist(prev.path[1], at);
                prev.lead_out = out;
                at = out;
                (leg, lead_in) = plan_leg(at)?;
            }
        }
        let mut run = run;
        run.lead_in = lead_in;
        if leg.len() >= 2 {
            let len = geom::path_length(&leg);
            stretches.push(Stretch {
                kind: StretchKind::Transit,
                spray: false,
                swath: None,
                lead_in: leg[0],
                lead_out: *leg.last().unwrap_or(&leg[0]),
                path: leg,
                start_m: metres,
            });
            metres += len;
        }
        metres += geom::dist(run.lead_in, run.path[0]);
        let len = geom::path_length(&run.path);
        let end = *run.path.last().unwrap_or(&run.path[0]);
        stretches.push(Stretch {
            kind: run.kind,
            spray: true,
            swath: Some(idx),
            path: run.path,
            lead_in: run.lead_in,
            lead_out: run.lead_out,
            start_m: metres,
        });
        metres += len + geom::dist(end, run.lead_out);
        at = run.lead_out;
    }
    let leg = transit(at, problem.home, "home")?;
    if leg.len() >= 2 {
        stretches.push(Stretch {
            kind: StretchKind::Transit,
            spray: false,
            swath: None,
            lead_in: leg[0],
            lead_out: problem.home,
            path: leg,
            start_m: metres,
        });
    }
    let figures = figures::figures(problem, region, &stretches, w, lead, area.spray_speed);
    Ok(Coverage {
        bearing_deg: bearing,
        swath_m: w,
        lead_m: lead,
        spray_speed: area.spray_speed,
        transit_speed: v.speed,
        cells: cells.len(),
        headland_rings: ring_list.len(),
        sprayable: rings(&region.sprayable),
        stretches,
        figures,
    })
}

#[cfg(test)]
mod tests;
