//! The coverage figures: sprayable area, covered %, overlap %, area sprayed
//! where it must not be, lengths, turns, litres and time.

use super::region::{polygon, Region};
use super::Stretch;
use crate::geom;
use crate::scenario::model::{Problem, Pt};
use geo::algorithm::buffer::{BufferStyle, LineCap};
use geo::{Area as _, BooleanOps, Buffer, LineString, MultiPolygon, Polygon};
use serde::Serialize;

/// Heading changes above this (degrees) count as a turn (a stop for a multicopter).
pub const TURN_DEG: f64 = 10.0;

#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct Figures {
    pub sprayable_ha: f64,
    /// Union of the strips the pump sprays as the mission runs it (from each
    /// strip's start to its lead-out, one flat-ended strip per leg) over
    /// the sprayable area, %.
    pub covered_pct: f64,
    /// Strip area sprayed twice or more, % of the covered area.
    pub overlap_pct: f64,
    /// Area of the flown strips (leads included) outside the sprayable
    /// region: outside the field, over grown obstacles, low obstacles and
    /// no-spray zones, m².
    pub forbidden_m2: f64,
    pub path_m: f64,
    pub spray_m: f64,
    pub transit_m: f64,
    pub turns: usize,
    pub litres: f64,
    /// Spraying time: the sprayed stretches at the spraying speed, seconds
    /// (the pump's running time; no takeoff, transit or turn in it).
    pub spray_s: f64,
    /// The planner's estimate of the coverage path's time, used to compare
    /// orders and bearings: spraying and transit time plus a stop
    /// (v / accel) per turn, seconds. Not a flight time: a sortie's flight
    /// time is `sortie::time::predict` on its built mission.
    pub time_s: f64,
}

/// The strip `w` wide centred on `path` (flat ends).
pub fn strip(path: &[Pt], w: f64) -> MultiPolygon<f64> {
    match path {
        [a, b] => {
            let len = geom::dist(*a, *b);
            if len <= 0.0 {
                return MultiPolygon::new(vec![]);
            }
            let n = geom::scale(
                Pt {
                    x: -(b.y - a.y),
                    y: b.x - a.x,
                },
                w / 2.0 / len,
            );
            MultiPolygon::new(vec![polygon(&[
                geom::sub(*a, n),
                geom::sub(*b, n),
                geom::add(*b, n),
                geom::add(*a, n),
            ])])
        }
        _ if path.len() > 2 => {
            let ls = LineString::new(path.to_vec());
            ls.buffer_with_style(BufferStyle::new(w / 2.0).line_cap(LineCap::Butt))
        }
        _ => MultiPolygon::new(vec![]),
    }
}

/// Heading changes above [`TURN_DEG`] along `pts`.
pub fn turns(pts: &[Pt]) -> usize {
    let mut v: Vec<Pt> = pts.to_vec();
    v.dedup_by(|a, b| geom::dist(*a, *b) < 1e-6);
    v.windows(3)
        .filter(|w| {
            let (d1, d2) = (geom::sub(w[1], w[0]), geom::sub(w[2], w[1]));
            let ang = geom::cross2(d1, d2).atan2(geom::dot(d1, d2)).abs();
            ang.to_degrees() > TURN_DEG
        })
        .count()
}

fn union(parts: &[MultiPolygon<f64>]) -> MultiPolygon<f64> {
    let polys: Vec<&Polygon<f64>> = parts.iter().flat_map(|m| m.0.iter()).collect();
    geo::unary_union(polys)
}

pub fn figures(
    problem: &Problem,
    region: &Region,
    stretches: &[Stretch],
    w: f64,
    _lead: f64,
    spray_speed: f64,
) -> Figures {
    let sprayed: Vec<&Stretch> = stretches.iter().filter(|s| s.spray).collect();
    // each leg of a strip's centre line a flat-ended strip of its own, as
    // the mission's walk (and the vehicle, cutting its corners) sprays it:
    // a buffer of the whole polyline would also count the outer corner of
    // every headland turn, which no pass sprays
    // every square metre it counts: from the strip's start (where the
    // pump ON acts) to its lead-out (where the OFF does)
    let planned: Vec<MultiPolygon<f64>> = sprayed
        .iter()
        .flat_map(|s| {
            let mut line = s.path.clone();
            line.push(s.lead_out);
            line.dedup_by(|a, b| geom::dist(*a, *b) < 1e-9);
            line.windows(2).map(|l| strip(l, w)).collect::<Vec<_>>()
        })
        .collect();
    // where the pump may run: the lead before the start (along the line the
    // vehicle comes in on, which need not be the strip's), the strip, and
    // the lead-out past its end
    let flown: Vec<MultiPolygon<f64>> = sprayed
        .iter()
        .flat_map(|s| {
            let (first, last) = (s.path[0], s.path[s.path.len() - 1]);
            [
                strip(&[s.lead_in, first], w),
                strip(&s.path, w),
                strip(&[last, s.lead_out], w),
            ]
        })
        .collect();
    let planned_u = union(&planned);
    let sprayable = region.sprayable_m2();
    let covered = planned_u.intersection(&region.sprayable).unsigned_area();
    let sum: f64 = planned.iter().map(|m| m.unsigned_area()).sum();
    let u_area = planned_u.unsigned_area();
    let forbidden = union(&flown).difference(&region.sprayable).unsigned_area();
    let spray_m: f64 = sprayed.iter().map(|s| s.length_m()).sum();
    let mut all: Vec<Pt> = Vec::new();
    for s in stretches {
        all.extend(s.flown());
    }
    let path_m = geom::path_length(&{
        let mut v = all.clone();
        v.dedup_by(|a, b| geom::dist(*a, *b) < 1e-9);
        v
    });
    let turns = turns(&all);
    let v = &problem.vehicle;
    let transit_m = (path_m - spray_m).max(0.0);
    let litres = v.flow_lpm.map_or(0.0, |f| spray_m / spray_speed * f / 60.0);
    let time_s = spray_m / spray_speed
        + transit_m / v.speed
        + turns as f64 * spray_speed / v.kinematics.accel.max(0.1);
    Figures {
        sprayable_ha: sprayable / 10_000.0,
        covered_pct: if sprayable > 0.0 {
            100.0 * covered / sprayable
        } else {
            0.0
        },
        overlap_pct: if u_area > 0.0 {
            100.0 * (sum - u_area).max(0.0) / u_area
        } else {
            0.0
        },
        forbidden_m2: forbidden,
        path_m,
        spray_m,
        transit_m,
        turns,
        litres,
        spray_s: spray_m / spray_speed,
        time_s,
    }
}
