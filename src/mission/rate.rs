//! Variable rate (issue 18): an area's `rate_zones` given their own rate
//! along the sprayed stretches of its mission (pure).
//!
//! Every sprayed path is split at the zone borders into pieces, each at
//! one rate (a zone's, or the area's own outside every zone; a piece
//! shorter than [`MIN_PIECE_M`] joins the one before it, or after it at the
//! start). How a piece gets its rate depends on the pump ([`Method`]):
//! - **speed** (a constant-flow pump: `relay`, `servo` or `actuator`
//!   without `vehicle.pump.flow_curve`; and ArduPilot's `sprayer`): the
//!   piece is flown at `flow / (rate × swath)`. A `DO_CHANGE_SPEED` follows
//!   a waypoint placed `scurve::change_m + r` before the border (the
//!   jerk-limited change as the firmware flies it, plus the acceptance
//!   radius `r` by which the waypoint may complete early), so the vehicle
//!   flies the new zone at its speed from the border on. Where the border
//!   before is nearer than that, the change follows the previous change (or
//!   the strip's start): that short piece is flown at the next one's speed.
//! - **level** (`servo` or `actuator` with a `flow_curve`): the piece is
//!   flown at the area's spraying speed with the pump at the level whose
//!   flow lays its rate (the curve inverted, linear between its points; a
//!   servo's PWM rounded to 1 µs, an actuator's value to 0.001). The level
//!   item (`DO_SET_SERVO` / `DO_SET_ACTUATOR`) follows a waypoint `r` past
//!   the border: the firmware runs it when that waypoint completes, up to
//!   `r` before it, so the new level starts at the border. The pump ON item
//!   at a strip's start carries its first piece's level.
//!
//! ArduPilot's `AC_Sprayer` lays `SPRAY_PUMP_RATE` % of full flow per m/s,
//! the same litres per m² at every speed, and `SPRAY_PUMP_RATE` is a
//! parameter, not a mission item (`DO_SPRAYER` only switches it): one rate
//! per mission. So the sprayer takes the speed method with full output
//! reached at the slowest zone's speed ([`full_output_speed`]): every zone
//! is flown at or above it, where the output is full flow and the rate
//! follows the speed.
//!
//! A scenario without rate zones gets exactly the items it got before.

use super::item::{cmd, frame, MissionItem};
use super::pump;
use crate::coverage::{Coverage, Stretch};
use crate::geom;
use crate::scenario::model::{flow_for_rate, level_for_flow, spray_speed, Area, Problem, Pt, Pump};
use serde::Serialize;

/// A piece of sprayed path shorter than this (metres) takes its
/// neighbour's rate: no change of speed or level for a zone's corner.
pub const MIN_PIECE_M: f64 = 1.0;
/// An inserted waypoint this near (metres) a path vertex is that vertex.
const SNAP_M: f64 = 0.05;

/// How the pump gives a zone its rate (see the module docs).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Method {
    /// By the speed along the strip (constant flow, or the sprayer).
    Speed,
    /// By the pump's level from `vehicle.pump.flow_curve`.
    Level,
}

/// The problem's method.
pub fn method(problem: &Problem) -> Method {
    if problem.vehicle.flow_curve.is_some() {
        Method::Level
    } else {
        Method::Speed
    }
}

/// True when the problem's area has rate zones.
pub fn has_zones(problem: &Problem) -> bool {
    problem
        .area
        .as_ref()
        .is_some_and(|a| !a.rate_zones.is_empty())
}

/// A part of a sprayed path at one rate: metres `s0..s1` along it, in
/// zone `zone` (an index in `area.rate_zones`), `None` outside every zone.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Piece {
    pub s0: f64,
    pub s1: f64,
    pub zone: Option<usize>,
}

/// The zone holding `p`, if any.
pub fn zone_at(area: &Area, p: Pt) -> Option<usize> {
    area.rate_zones
        .iter()
        .position(|z| geom::point_in_ring(p, &z.ring))
}

/// `path` split exactly at every zone border it crosses.
pub fn split(area: &Area, path: &[Pt]) -> Vec<Piece> {
    let mut out: Vec<Piece> = Vec::new();
    let mut at = 0.0;
    for w in path.windows(2) {
        let (a, b) = (w[0], w[1]);
        let len = geom::dist(a, b);
        if len < 1e-12 {
            continue;
        }
        let mut ts = vec![0.0, 1.0];
        for z in &area.rate_zones {
            for (c, d) in geom::edges(&z.ring) {
                if let Some(t) = crossing(a, b, c, d) {
                    ts.push(t);
                }
            }
        }
        ts.sort_by(f64::total_cmp);
        ts.dedup_by(|x, y| (*x - *y).abs() * len < 1e-9);
        for t in ts.windows(2) {
            let mid = geom::lerp(a, b, 0.5 * (t[0] + t[1]));
            let zone = zone_at(area, mid);
            let (s0, s1) = (at + t[0] * len, at + t[1] * len);
            match out.last_mut() {
                Some(last) if last.zone == zone => last.s1 = s1,
                _ => out.push(Piece { s0, s1, zone }),
            }
        }
        at += len;
    }
    out
}

/// [`split`], then every piece shorter than [`MIN_PIECE_M`] joined to the
/// one before it (the first to the one after it): the pieces a mission
/// flies at their own rate.
pub fn pieces(area: &Area, path: &[Pt]) -> Vec<Piece> {
    let mut v = split(area, path);
    let mut i = 0;
    while v.len() > 1 && i < v.len() {
        if v[i].s1 - v[i].s0 >= MIN_PIECE_M {
            i += 1;
            continue;
        }
        if i > 0 {
            v[i - 1].s1 = v[i].s1;
            v.remove(i);
        } else {
            v[1].s0 = v[0].s0;
            v.remove(0);
        }
        // neighbours of one zone become one piece
        let mut j = 1;
        while j < v.len() {
            if v[j].zone == v[j - 1].zone {
                v[j - 1].s1 = v[j].s1;
                v.remove(j);
            } else {
                j += 1;
            }
        }
        i = 0;
    }
    v
}

/// The parameter along `a..b` where it crosses segment `c..d` (proper or
/// touching), if it does.
fn crossing(a: Pt, b: Pt, c: Pt, d: Pt) -> Option<f64> {
    let r = geom::sub(b, a);
    let s = geom::sub(d, c);
    let den = geom::cross2(r, s);
    if den.abs() < 1e-15 {
        return None;
    }
    let q = geom::sub(c, a);
    let t = geom::cross2(q, s) / den;
    let u = geom::cross2(q, r) / den;
    ((0.0..=1.0).contains(&t) && (-1e-12..=1.0 + 1e-12).contains(&u)).then_some(t)
}

/// The rate (L/ha) of zone `zone` (`None`: the area's own).
pub fn rate_of(area: &Area, zone: Option<usize>) -> f64 {
    zone.map_or(area.rate_l_ha, |z| area.rate_zones[z].rate_l_ha)
}

/// The speed a piece in `zone` is flown at, m/s: the area's spraying speed
/// outside every zone and with the level method, else the speed at which
/// `vehicle.flow_lpm` lays the zone's rate.
pub fn speed_of(problem: &Problem, cov: &Coverage, zone: Option<usize>) -> f64 {
    match (
        problem.area.as_ref(),
        zone,
        method(problem),
        problem.vehicle.flow_lpm,
    ) {
        (Some(a), Some(z), Method::Speed, Some(flow)) => {
            spray_speed(flow, a.rate_zones[z].rate_l_ha, a.swath_m)
        }
        _ => cov.spray_speed,
    }
}

/// The pump level of a piece in `zone` (the level method only): where the
/// flow curve gives the flow that lays the zone's rate at the spraying
/// speed (outside every zone, `vehicle.flow_lpm`).
pub fn level_of(problem: &Problem, cov: &Coverage, zone: Option<usize>) -> Option<f32> {
    let v = &problem.vehicle;
    let curve = v.flow_curve.as_ref()?;
    let a = problem.area.as_ref()?;
    let flow = match zone {
        Some(z) => flow_for_rate(a.rate_zones[z].rate_l_ha, a.swath_m, cov.spray_speed),
        None => v.flow_lpm?,
    };
    let level = level_for_flow(curve, flow)?;
    Some(match v.pump {
        Pump::Servo { .. } => level.round() as f32,
        _ => ((level * 1000.0).round() / 1000.0) as f32,
    })
}

/// The item that sets the pump to `level` (a servo PWM or an actuator value).
pub fn level_item(pump: &Pump, level: f32) -> MissionItem {
    match *pump {
        Pump::Servo { channel, .. } => MissionItem {
            param1: f32::from(channel),
            param2: level,
            ..MissionItem::new(frame::MISSION, cmd::DO_SET_SERVO)
        },
        Pump::Actuator {
            index, off_value, ..
        } => pump::switch_item(
            &Pump::Actuator {
                index,
                on_value: level,
                off_value,
            },
            true,
        ),
        _ => pump::switch_item(pump, true),
    }
}

/// The zone whose rate sprayed stretch `s` starts at: its first piece's,
/// or with the speed method the second's when the first is shorter than
/// the change between their speeds (the strip is then entered at the
/// second's speed: the first piece is sprayed at the next zone's rate
/// rather than that zone too late).
fn first_zone(problem: &Problem, cov: &Coverage, s: &Stretch) -> Option<usize> {
    let a = problem.area.as_ref()?;
    if a.rate_zones.is_empty() {
        return None;
    }
    let ps = pieces(a, &s.path);
    match (ps.first(), ps.get(1), method(problem)) {
        (Some(p0), Some(p1), Method::Speed) => {
            let (v0, v1) = (
                speed_of(problem, cov, p0.zone),
                speed_of(problem, cov, p1.zone),
            );
            let d = super::area::slow_down_m(problem, v0, v1, cov.lead_m);
            if p0.s1 - p0.s0 < d {
                p1.zone
            } else {
                p0.zone
            }
        }
        (p0, _, _) => p0.and_then(|p| p.zone),
    }
}

/// The speed sprayed stretch `s` starts at (the builder slows to it before
/// the strip, as to the spraying speed).
pub fn start_speed(problem: &Problem, cov: &Coverage, s: &Stretch) -> f64 {
    speed_of(problem, cov, first_zone(problem, cov, s))
}

/// The pump ON item of sprayed stretch `s`: with the level method, at its
/// first piece's level.
pub fn on_item(problem: &Problem, cov: &Coverage, s: &Stretch) -> MissionItem {
    let pump = &problem.vehicle.pump;
    if !has_zones(problem) {
        return pump::switch_item(pump, true);
    }
    match level_of(problem, cov, first_zone(problem, cov, s)) {
        Some(level) => level_item(pump, level),
        None => pump::switch_item(pump, true),
    }
}

/// What the builder emits along a sprayed stretch after its pump ON.
#[derive(Clone, Debug, PartialEq)]
pub enum Event {
    /// A waypoint: a path vertex (`false`) or one inserted for a change
    /// (`true`: it carries the lead as its PX4 acceptance radius).
    Wp(Pt, bool),
    /// The speed from the next NAV item on.
    Speed(f64),
    /// A DO item after the waypoint before it (a pump level).
    Item(MissionItem),
}

/// The waypoints and changes of sprayed stretch `s` after its first
/// waypoint and pump ON, up to (not including) its lead-out: its path's
/// vertices, and with rate zones the change of speed or level at each
/// zone border (see the module docs).
pub fn stretch_events(problem: &Problem, cov: &Coverage, s: &Stretch) -> Vec<Event> {
    let vertices = || {
        s.path
            .iter()
            .skip(1)
            .map(|p| Event::Wp(*p, false))
            .collect()
    };
    let Some(a) = problem.area.as_ref().filter(|a| !a.rate_zones.is_empty()) else {
        return vertices();
    };
    let ps = pieces(a, &s.path);
    if ps.len() < 2 {
        return vertices();
    }
    let lead = cov.lead_m;
    let total = geom::path_length(&s.path);
    // (metres along the path, event); the path's vertices first
    let mut at: Vec<(f64, Event)> = Vec::new();
    let mut cum = 0.0;
    for w in s.path.windows(2) {
        cum += geom::dist(w[0], w[1]);
        at.push((cum, Event::Wp(w[1], false)));
    }
    match method(problem) {
        Method::Level => {
            for p in &ps[1..] {
                let Some(level) = level_of(problem, cov, p.zone) else {
                    continue;
                };
                let c = p.s0 + lead;
                at.push((c, Event::Item(level_item(&problem.vehicle.pump, level))));
            }
        }
        Method::Speed => {
            let mut prev = 0.0_f64;
            let mut v0 = start_speed(problem, cov, s);
            for p in &ps[1..] {
                let v1 = speed_of(problem, cov, p.zone);
                if (v1 - v0).abs() < 1e-9 {
                    continue;
                }
                let d = super::area::slow_down_m(problem, v0, v1, lead);
                let c = (p.s0 - d).max(prev);
                at.push((c, Event::Speed(v1)));
                prev = c;
                v0 = v1;
            }
        }
    }
    // in order along the path; at one place the vertex before its change
    at.sort_by(|x, y| {
        x.0.total_cmp(&y.0)
            .then_with(|| matches!(y.1, Event::Wp(..)).cmp(&matches!(x.1, Event::Wp(..))))
    });
    let mut out: Vec<Event> = Vec::new();
    let mut last_wp = 0.0_f64;
    for (c, e) in at {
        match e {
            Event::Wp(..) => {
                out.push(e);
                last_wp = c;
            }
            change => {
                if c - last_wp > SNAP_M {
                    out.push(Event::Wp(point_at(s, total, c), true));
                    last_wp = c;
                }
                out.push(change);
            }
        }
    }
    out
}

/// The point `c` metres along sprayed stretch `s` (past its end: on the
/// lead-out, the same line).
fn point_at(s: &Stretch, total: f64, c: f64) -> Pt {
    let mut cum = 0.0;
    for w in s.path.windows(2) {
        let l = geom::dist(w[0], w[1]);
        if cum + l >= c && l > 0.0 {
            return geom::lerp(w[0], w[1], ((c - cum) / l).clamp(0.0, 1.0));
        }
        cum += l;
    }
    let end = *s.path.last().unwrap_or(&s.lead_out);
    let l = geom::dist(end, s.lead_out);
    if l > 0.0 {
        geom::lerp(end, s.lead_out, ((c - total) / l).clamp(0.0, 1.0))
    } else {
        end
    }
}

/// The speed at which ArduPilot's sprayer is set to reach full output (its
/// `SPRAY_PUMP_RATE` = 100 / this): the slowest of the area's spraying
/// speed and its zones' speeds.
pub fn full_output_speed(problem: &Problem, spray_speed_m_s: f64) -> f64 {
    let (Some(a), Some(flow)) = (problem.area.as_ref(), problem.vehicle.flow_lpm) else {
        return spray_speed_m_s;
    };
    if method(problem) == Method::Level {
        return spray_speed_m_s;
    }
    a.rate_zones
        .iter()
        .map(|z| spray_speed(flow, z.rate_l_ha, a.swath_m))
        .fold(spray_speed_m_s, f64::min)
}

/// Litres and hectares of a coverage in one zone (or outside every zone).
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct ZoneFigures {
    /// The zone's id; `None`: the area outside every zone.
    pub zone: Option<String>,
    pub rate_l_ha: f64,
    /// Planned strip metres in it.
    pub strip_m: f64,
    /// Strip area sprayed in it (strip metres × swath), hectares.
    pub ha: f64,
    /// Litres laid in it at its rate.
    pub litres: f64,
    /// The speed flown in it, m/s, and with the level method the level.
    pub speed_m_s: f64,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub level: Option<f32>,
}

/// Per zone (in `area.rate_zones` order, then outside every zone): the
/// strip metres of `cov`'s sprayed stretches in it, their hectares and
/// litres. Empty without rate zones.
pub fn zone_figures(problem: &Problem, cov: &Coverage) -> Vec<ZoneFigures> {
    let Some(a) = problem.area.as_ref().filter(|a| !a.rate_zones.is_empty()) else {
        return Vec::new();
    };
    let n = a.rate_zones.len();
    let mut metres = vec![0.0; n + 1];
    for s in cov.stretches.iter().filter(|s| s.spray) {
        for p in split(a, &s.path) {
            metres[p.zone.unwrap_or(n)] += p.s1 - p.s0;
        }
    }
    (0..=n)
        .map(|k| {
            let zone = (k < n).then_some(k);
            let rate = rate_of(a, zone);
            let ha = metres[k] * a.swath_m / 10_000.0;
            ZoneFigures {
                zone: zone.map(|z| a.rate_zones[z].id.clone()),
                rate_l_ha: rate,
                strip_m: metres[k],
                ha,
                litres: ha * rate,
                speed_m_s: speed_of(problem, cov, zone),
                level: level_of(problem, cov, zone),
            }
        })
        .collect()
}

/// Litres `cov` lays: with rate zones each zone's strip at its rate, else
/// its figures' litres (the flow for the spraying time).
pub fn litres(problem: &Problem, cov: &Coverage) -> f64 {
    if !has_zones(problem) {
        return cov.figures.litres;
    }
    zone_figures(problem, cov).iter().map(|z| z.litres).sum()
}

/// Spraying time of `cov` (the pump on), seconds: each zone's strip at its
/// speed (without zones, its figures' `spray_s`).
pub fn spray_s(problem: &Problem, cov: &Coverage) -> f64 {
    if !has_zones(problem) {
        return cov.figures.spray_s;
    }
    zone_figures(problem, cov)
        .iter()
        .map(|z| z.strip_m / z.speed_m_s.max(1e-9))
        .sum()
}

/// The least litres per strip metre anywhere in the area (the lowest of
/// its rates): the longest strip a tank may hold.
pub fn min_litres_per_m(problem: &Problem) -> Option<f64> {
    let a = problem.area.as_ref()?;
    let rate = a
        .rate_zones
        .iter()
        .map(|z| z.rate_l_ha)
        .fold(a.rate_l_ha, f64::min);
    Some(rate * a.swath_m / 10_000.0)
}

/// Sets `cov`'s litres and spraying time to the zones' (each zone's strip
/// at its rate and speed); nothing changes without rate zones. The
/// coverage planner's own figures assume one rate.
pub fn apply_figures(problem: &Problem, cov: &mut Coverage) {
    if has_zones(problem) {
        cov.figures.litres = litres(problem, cov);
        cov.figures.spray_s = spray_s(problem, cov);
    }
}

#[cfg(test)]
mod tests;
