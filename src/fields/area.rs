//! Rings as the files give them → clean rings and `geo` polygons; geodesic
//! areas (Karney's algorithm, the `geo` crate) on the WGS84 ellipsoid.

use super::LonLat;
use geo::{BooleanOps, Coord, GeodesicArea, LineString, MultiPolygon, Polygon};

/// A ring of distinct `[lon, lat]` vertices, without the closing repeat.
pub type Ring = Vec<LonLat>;

/// What [`clean_ring`] did to a ring.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct Cleaned {
    /// The last point repeated the first.
    pub closed_in_file: bool,
    /// Consecutive repeated points dropped.
    pub duplicates: usize,
    /// Vertices as the file counts them: its points without the closing repeat.
    pub vertices: usize,
}

/// Drops the closing repeat and consecutive duplicate points.
pub fn clean_ring(points: &[LonLat]) -> (Ring, Cleaned) {
    let mut out: Ring = Vec::with_capacity(points.len());
    let mut c = Cleaned::default();
    for p in points {
        if out.last() == Some(p) {
            c.duplicates += 1;
        } else {
            out.push(*p);
        }
    }
    if out.len() > 1 && out.first() == out.last() {
        out.pop();
        c.closed_in_file = true;
    }
    c.vertices = points.len() - usize::from(c.closed_in_file);
    (out, c)
}

fn line(ring: &[LonLat]) -> LineString<f64> {
    LineString(ring.iter().map(|p| Coord { x: p[0], y: p[1] }).collect())
}

/// A polygon from an outer ring and holes (closed by `geo`).
/// Geodesic area of one polygon, m².
///
/// Each ring's signed area (Karney's, reduced to within half the
/// ellipsoid) is taken whatever its winding, so a clockwise, degenerate or
/// self-crossing ring is never read as the rest of the Earth; holes are
/// subtracted from the exterior.
pub fn polygon_area_m2(p: &Polygon<f64>) -> f64 {
    let ring = |ls: &LineString<f64>| {
        Polygon::new(ls.clone(), vec![])
            .geodesic_area_signed()
            .abs()
    };
    let holes: f64 = p.interiors().iter().map(ring).sum();
    ring(p.exterior()) - holes
}

pub fn polygon(outer: &[LonLat], holes: &[Ring]) -> Polygon<f64> {
    Polygon::new(line(outer), holes.iter().map(|h| line(h)).collect())
}

/// Distinct vertices of a `geo` ring (without the closing repeat).
pub fn ring_of(ls: &LineString<f64>) -> Ring {
    let pts: Vec<LonLat> = ls.0.iter().map(|c| [c.x, c.y]).collect();
    clean_ring(&pts).0
}

/// Geodesic area of a multipolygon, m² (outer minus holes, any winding).
pub fn geodesic_area_m2(mp: &MultiPolygon<f64>) -> f64 {
    mp.0.iter().map(polygon_area_m2).sum()
}

/// Planar shoelace area in degrees² (for ordering and orientation only).
pub fn signed_planar(ring: &[LonLat]) -> f64 {
    let n = ring.len();
    let mut s = 0.0;
    for i in 0..n {
        let a = ring[i];
        let b = ring[(i + 1) % n];
        s += a[0] * b[1] - b[0] * a[1];
    }
    s / 2.0
}

pub fn planar_abs(p: &Polygon<f64>) -> f64 {
    signed_planar(&ring_of(p.exterior())).abs()
}

/// The union of several polygons (overlapping boundary polygons of one field).
pub fn union_all(polys: Vec<Polygon<f64>>) -> MultiPolygon<f64> {
    let mut it = polys.into_iter();
    let Some(first) = it.next() else {
        return MultiPolygon(vec![]);
    };
    let mut acc = MultiPolygon(vec![first]);
    for p in it {
        acc = acc.union(&MultiPolygon(vec![p]));
    }
    acc
}

/// Whether point `p` is strictly inside ring `r` (even-odd rule).
pub fn inside(p: LonLat, r: &[LonLat]) -> bool {
    let n = r.len();
    let mut c = false;
    let mut j = n.wrapping_sub(1);
    for i in 0..n {
        let (a, b) = (r[i], r[j]);
        if (a[1] > p[1]) != (b[1] > p[1]) {
            let x = (b[0] - a[0]) * (p[1] - a[1]) / (b[1] - a[1]) + a[0];
            if p[0] < x {
                c = !c;
            }
        }
        j = i;
    }
    c
}

/// Whether ring `inner` lies inside ring `outer` (by its vertices' mean,
/// then its first vertex).
pub fn ring_inside(inner: &[LonLat], outer: &[LonLat]) -> bool {
    if inner.is_empty() {
        return false;
    }
    let n = inner.len() as f64;
    let m = [
        inner.iter().map(|p| p[0]).sum::<f64>() / n,
        inner.iter().map(|p| p[1]).sum::<f64>() / n,
    ];
    inside(m, outer) || inside(inner[0], outer)
}

/// Whether two segments cross (proper intersection or touching interiors).
fn segments_cross(a: LonLat, b: LonLat, c: LonLat, d: LonLat) -> bool {
    let o = |p: LonLat, q: LonLat, r: LonLat| {
        (q[0] - p[0]) * (r[1] - p[1]) - (q[1] - p[1]) * (r[0] - p[0])
    };
    let d1 = o(c, d, a);
    let d2 = o(c, d, b);
    let d3 = o(a, b, c);
    let d4 = o(a, b, d);
    ((d1 > 0.0 && d2 < 0.0) || (d1 < 0.0 && d2 > 0.0))
        && ((d3 > 0.0 && d4 < 0.0) || (d3 < 0.0 && d4 > 0.0))
}

/// The first pair of non-adjacent edges of a ring that cross, if any
/// (edge `i` runs from vertex `i` to `i + 1`). Sweeps edges sorted by
/// their west end, so long rings stay fast.
pub fn self_crossing(ring: &[LonLat]) -> Option<(usize, usize)> {
    if ring.len() < 4 {
        return None;
    }
    let mut best: Option<(usize, usize)> = None;
    sweep_edge_pairs(ring, |i, j, (a, b), (c, d)| {
        if segments_cross(a, b, c, d) {
            let pair = (i.min(j), i.max(j));
            if best.is_none_or(|b| pair < b) {
                best = Some(pair);
            }
        }
        false
    });
    best
}

/// Every pair `(i, j)` of non-adjacent edges of `ring` whose west-east
/// extents overlap, with the edges' ends, found by a sweep over the edges
/// sorted by their west end; `visit` returns true to stop the sweep.
fn sweep_edge_pairs(
    ring: &[LonLat],
    mut visit: impl FnMut(usize, usize, (LonLat, LonLat), (LonLat, LonLat)) -> bool,
) {
    let n = ring.len();
    let edge = |i: usize| (ring[i], ring[(i + 1) % n]);
    let minx = |i: usize| {
        let (a, b) = edge(i);
        a[0].min(b[0])
    };
    let maxx = |i: usize| {
        let (a, b) = edge(i);
        a[0].max(b[0])
    };
    let mut order: Vec<usize> = (0..n).collect();
    order.sort_by(|&a, &b| minx(a).total_cmp(&minx(b)));
    for (k, &i) in order.iter().enumerate() {
        let xi = maxx(i);
        for &j in &order[k + 1..] {
            if minx(j) > xi {
                break;
            }
            if (i + 1) % n == j || (j + 1) % n == i {
                continue;
            }
            if visit(i, j, edge(i), edge(j)) {
                return;
            }
        }
    }
}

/// Degrees (about 0.1 mm) within which two segments count as touching:
/// the scenario's own check runs in metres, where a vertex this near an
/// edge may fall on it or across it.
const TOUCH_DEG: f64 = 1e-9;

/// Whether two segments share a point, or come within [`TOUCH_DEG`].
fn segments_touch(a: LonLat, b: LonLat, c: LonLat, d: LonLat) -> bool {
    let o = |p: LonLat, q: LonLat, r: LonLat| {
        (q[0] - p[0]) * (r[1] - p[1]) - (q[1] - p[1]) * (r[0] - p[0])
    };
    let (o1, o2, o3, o4) = (o(a, b, c), o(a, b, d), o(c, d, a), o(c, d, b));
    if o1 * o2 < 0.0 && o3 * o4 < 0.0 {
        return true;
    }
    // the distance of point `r` to segment `p..q`
    let near = |p: LonLat, q: LonLat, r: LonLat| {
        let (dx, dy) = (q[0] - p[0], q[1] - p[1]);
        let l2 = dx * dx + dy * dy;
        let t = if l2 > 0.0 {
            (((r[0] - p[0]) * dx + (r[1] - p[1]) * dy) / l2).clamp(0.0, 1.0)
        } else {
            0.0
        };
        (p[0] + t * dx - r[0]).hypot(p[1] + t * dy - r[1]) <= TOUCH_DEG
    };
    near(a, b, c) || near(a, b, d) || near(c, d, a) || near(c, d, b)
}

/// Whether a ring is not simple as a scenario reads it: two non-adjacent
/// edges that cross or touch, or a repeated vertex (the sweep of
/// [`self_crossing`], touching included).
pub fn self_touching(ring: &[LonLat]) -> bool {
    if ring.len() < 3 {
        return true;
    }
    let mut hit = false;
    sweep_edge_pairs(ring, |_, _, (a, b), (c, d)| {
        hit = segments_touch(a, b, c, d);
        hit
    });
    hit
}
