//! The sprayable region: the field minus grown blocking obstacles, low
//! obstacles (overflown, never sprayed) and no-spray zones; its insets.

use crate::geom::{self, circumscribed_polygon};
use crate::plan::world::World;
use crate::scenario::model::{Problem, Pt, Shape};
use geo::{Area as _, BooleanOps, Buffer, LineString, MultiPolygon, Polygon, Simplify};

/// Extra inset (metres) on top of half a swath for every line the vehicle
/// sprays along: covers the chords of the buffer's arcs and the
/// simplification of inset rings, so no strip reaches a forbidden area.
pub const SAFETY_M: f64 = 0.15;
/// Ramer-Douglas-Peucker tolerance for inset rings (metres): fewer waypoints.
pub const SIMPLIFY_M: f64 = 0.1;

/// A polygon of an open ring.
pub fn polygon(ring: &[Pt]) -> Polygon<f64> {
    let mut v = ring.to_vec();
    if let Some(&f) = v.first() {
        v.push(f);
    }
    Polygon::new(LineString::new(v), vec![])
}

/// Exterior and interior rings of every polygon, open (no closing duplicate).
pub fn rings(mp: &MultiPolygon<f64>) -> Vec<Vec<Pt>> {
    let mut out = Vec::new();
    for p in &mp.0 {
        out.push(open(p.exterior()));
        for h in p.interiors() {
            out.push(open(h));
        }
    }
    out.retain(|r| r.len() >= 3);
    out
}

fn open(ls: &LineString<f64>) -> Vec<Pt> {
    let mut v = ls.0.clone();
    if v.len() > 1 && v.first() == v.last() {
        v.pop();
    }
    v
}

/// What may and may not be sprayed.
#[derive(Clone, Debug)]
pub struct Region {
    pub field: Polygon<f64>,
    /// Grown blocking obstacles, low obstacles and no-spray zones, within the field.
    pub forbidden: MultiPolygon<f64>,
    /// `field - forbidden`.
    pub sprayable: MultiPolygon<f64>,
}

impl Region {
    pub fn new(problem: &Problem, world: &World) -> Region {
        let field = polygon(world.field());
        let mut parts: Vec<Polygon<f64>> = world.grown().iter().map(|g| polygon(&g.ring)).collect();
        for ob in &problem.obstacles {
            if world.overflown().iter().any(|id| id == &ob.id) {
                parts.push(match &ob.shape {
                    Shape::Polygon(r) => polygon(r),
                    Shape::Circle { center, radius } => {
                        polygon(&circumscribed_polygon(*center, *radius, 32))
                    }
                });
            }
        }
        if let Some(a) = &problem.area {
            parts.extend(a.no_spray.iter().map(|z| polygon(&z.ring)));
        }
        let union = geo::unary_union(parts.iter());
        let forbidden = union.intersection(&field);
        let sprayable = MultiPolygon::new(vec![field.clone()]).difference(&union);
        Region {
            field,
            forbidden,
            sprayable,
        }
    }

    pub fn sprayable_m2(&self) -> f64 {
        self.sprayable.unsigned_area()
    }
}

/// `mp` shrunk by `d` metres (round joins), simplified, tiny parts dropped.
pub fn inset(mp: &MultiPolygon<f64>, d: f64) -> MultiPolygon<f64> {
    let b = if d > 0.0 { mp.buffer(-d) } else { mp.clone() };
    let b = b.simplify(SIMPLIFY_M);
    MultiPolygon::new(
        b.0.into_iter()
            .filter(|p| p.unsigned_area() > 1e-3 && p.exterior().0.len() >= 4)
            .collect(),
    )
}

/// Length of a closed ring.
pub fn ring_length(ring: &[Pt]) -> f64 {
    geom::edges(ring).map(|(a, b)| geom::dist(a, b)).sum()
}
