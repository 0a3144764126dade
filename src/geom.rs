//! Planar geometry primitives for obstacle checks: rings, bounding boxes,
//! tolerant segment-versus-polygon tests, convex hulls and conservative
//! circle approximations. All lengths are metres in the local ENU frame.
//!
//! Invariants: no function here panics, whatever the input (empty rings,
//! duplicate or collinear vertices, zero-length segments, NaN); a NaN input
//! makes the "is it clear" questions answer "no".

pub use crate::scenario::model::Pt;
use std::f64::consts::PI;

/// Distance within which a point counts as touching a boundary (metres).
pub const TOUCH_TOL: f64 = 1e-6;

/// Number of edges of the circumscribed polygon that stands for a full circle.
pub const CIRCLE_SEGMENTS: usize = 32;

pub fn pt(x: f64, y: f64) -> Pt {
    Pt { x, y }
}

pub fn sub(a: Pt, b: Pt) -> Pt {
    pt(a.x - b.x, a.y - b.y)
}

pub fn add(a: Pt, b: Pt) -> Pt {
    pt(a.x + b.x, a.y + b.y)
}

pub fn scale(a: Pt, k: f64) -> Pt {
    pt(a.x * k, a.y * k)
}

pub fn dot(a: Pt, b: Pt) -> f64 {
    a.x * b.x + a.y * b.y
}

/// z of the cross product of two vectors.
pub fn cross2(a: Pt, b: Pt) -> f64 {
    a.x * b.y - a.y * b.x
}

/// Orientation of `c` relative to the line `a -> b`: > 0 left, < 0 right.
pub fn orient(a: Pt, b: Pt, c: Pt) -> f64 {
    cross2(sub(b, a), sub(c, a))
}

pub fn dist(a: Pt, b: Pt) -> f64 {
    let (dx, dy) = (a.x - b.x, a.y - b.y);
    (dx * dx + dy * dy).sqrt()
}

pub fn lerp(a: Pt, b: Pt, t: f64) -> Pt {
    pt(a.x + (b.x - a.x) * t, a.y + (b.y - a.y) * t)
}

pub fn is_finite(p: Pt) -> bool {
    p.x.is_finite() && p.y.is_finite()
}

/// Length of a polyline.
pub fn path_length(path: &[Pt]) -> f64 {
    path.windows(2).map(|w| dist(w[0], w[1])).sum()
}

/// Distance from `p` to the segment `a b`.
pub fn dist_point_segment(p: Pt, a: Pt, b: Pt) -> f64 {
    dist2_point_segment(p, a, b).sqrt()
}

/// Squared distance from `p` to the segment `a b`.
pub fn dist2_point_segment(p: Pt, a: Pt, b: Pt) -> f64 {
    let ab = sub(b, a);
    let len2 = dot(ab, ab);
    let t = if len2 > 0.0 {
        (dot(sub(p, a), ab) / len2).clamp(0.0, 1.0)
    } else {
        0.0
    };
    let q = sub(p, lerp(a, b, t));
    dot(q, q)
}

/// Edges of a ring (closing edge included), as vertex pairs.
pub fn edges(ring: &[Pt]) -> impl Iterator<Item = (Pt, Pt)> + '_ {
    let n = ring.len();
    (0..n).filter_map(move |i| Some((*ring.get(i)?, *ring.get((i + 1) % n)?)))
}

/// Twice the signed area (> 0 for counter-clockwise rings).
pub fn signed_area2(ring: &[Pt]) -> f64 {
    edges(ring).map(|(a, b)| cross2(a, b)).sum()
}

/// The ring in counter-clockwise order.
pub fn ccw(mut ring: Vec<Pt>) -> Vec<Pt> {
    if signed_area2(&ring) < 0.0 {
        ring.reverse();
    }
    ring
}

/// Drops consecutive duplicate vertices and a closing duplicate.
pub fn dedup_ring(ring: &[Pt]) -> Vec<Pt> {
    let mut out: Vec<Pt> = Vec::with_capacity(ring.len());
    for &p in ring {
        if out.last().is_none_or(|&q| dist(p, q) > 1e-9) {
            out.push(p);
        }
    }
    while out.len() > 1
        && out
            .first()
            .zip(out.last())
            .is_some_and(|(a, b)| dist(*a, *b) <= 1e-9)
    {
        out.pop();
    }
    out
}

/// True if `p` is inside the ring (even-odd rule; boundary points are ambiguous).
pub fn point_in_ring(p: Pt, ring: &[Pt]) -> bool {
    let mut inside = false;
    for (a, b) in edges(ring) {
        if (a.y > p.y) != (b.y > p.y) {
            let x = a.x + (p.y - a.y) / (b.y - a.y) * (b.x - a.x);
            if p.x < x {
                inside = !inside;
            }
        }
    }
    inside
}

/// Distance from `p` to the ring's boundary.
pub fn dist_to_ring(p: Pt, ring: &[Pt]) -> f64 {
    edges(ring)
        .map(|(a, b)| dist2_point_segment(p, a, b))
        .fold(f64::INFINITY, f64::min)
        .sqrt()
}

/// True if `p` is inside the ring deeper than `tol` (same as
/// `ring_depth(p, ring) > tol`, faster). NaN gives false.
pub fn inside_deeper(p: Pt, ring: &[Pt], tol: f64) -> bool {
    is_finite(p) && point_in_ring(p, ring) && dist_to_ring(p, ring) > tol
}

/// True if `p` is outside the ring farther than `tol` (same as
/// `ring_depth(p, ring) < -tol`, faster). NaN gives true.
pub fn outside_beyond(p: Pt, ring: &[Pt], tol: f64) -> bool {
    !is_finite(p) || (!point_in_ring(p, ring) && dist_to_ring(p, ring) > tol)
}

/// Signed distance to the ring's boundary: positive inside, negative outside.
/// NaN input gives NaN.
pub fn ring_depth(p: Pt, ring: &[Pt]) -> f64 {
    if !is_finite(p) {
        return f64::NAN;
    }
    let d = dist_to_ring(p, ring);
    if point_in_ring(p, ring) {
        d
    } else {
        -d
    }
}

/// True if the ring is convex (collinear vertices allowed) and has area.
pub fn is_convex(ring: &[Pt]) -> bool {
    let n = ring.len();
    if n < 3 || signed_area2(ring).abs() <= 1e-12 {
        return false;
    }
    let sign = signed_area2(ring).signum();
    (0..n).all(|i| {
        let (Some(&a), Some(&b), Some(&c)) =
            (ring.get(i), ring.get((i + 1) % n), ring.get((i + 2) % n))
        else {
            return false;
        };
        orient(a, b, c) * sign >= -1e-12 * (1.0 + dist(a, b) * dist(b, c))
    })
}

/// Convex hull (Andrew's monotone chain), counter-clockwise, without collinear
/// vertices. Non-finite points are ignored.
pub fn convex_hull(points: &[Pt]) -> Vec<Pt> {
    let mut pts: Vec<Pt> = points.iter().copied().filter(|p| is_finite(*p)).collect();
    pts.sort_by(|a, b| a.x.total_cmp(&b.x).then(a.y.total_cmp(&b.y)));
    pts.dedup_by(|a, b| dist(*a, *b) <= 1e-12);
    if pts.len() < 3 {
        return pts;
    }
    let mut lower: Vec<Pt> = Vec::new();
    for &p in &pts {
        while lower.len() >= 2 && orient(lower[lower.len() - 2], lower[lower.len() - 1], p) <= 0.0 {
            lower.pop();
        }
        lower.push(p);
    }
    let mut upper: Vec<Pt> = Vec::new();
    for &p in pts.iter().rev() {
        while upper.len() >= 2 && orient(upper[upper.len() - 2], upper[upper.len() - 1], p) <= 0.0 {
            upper.pop();
        }
        upper.push(p);
    }
    lower.pop();
    upper.pop();
    lower.extend(upper);
    lower
}

/// Vertices of a regular `k`-gon that CONTAINS the circle (centre, radius):
/// its edges are tangent to the circle, so its vertices lie at
/// `radius / cos(π/k)`. Counter-clockwise, first vertex at angle π/k.
pub fn circumscribed_polygon(center: Pt, radius: f64, k: usize) -> Vec<Pt> {
    let k = k.max(3);
    let r = radius.max(0.0) / (PI / k as f64).cos();
    (0..k)
        .map(|i| {
            let a = (2 * i + 1) as f64 * PI / k as f64;
            pt(center.x + r * a.cos(), center.y + r * a.sin())
        })
        .collect()
}

/// Axis-aligned bounding box.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Bbox {
    pub min: Pt,
    pub max: Pt,
}

impl Bbox {
    pub fn of(points: &[Pt]) -> Bbox {
        let mut b = Bbox {
            min: pt(f64::INFINITY, f64::INFINITY),
            max: pt(f64::NEG_INFINITY, f64::NEG_INFINITY),
        };
        for p in points {
            b.min.x = b.min.x.min(p.x);
            b.min.y = b.min.y.min(p.y);
            b.max.x = b.max.x.max(p.x);
            b.max.y = b.max.y.max(p.y);
        }
        b
    }

    pub fn expand(&self, d: f64) -> Bbox {
        Bbox {
            min: pt(self.min.x - d, self.min.y - d),
            max: pt(self.max.x + d, self.max.y + d),
        }
    }

    pub fn contains(&self, p: Pt) -> bool {
        p.x >= self.min.x && p.x <= self.max.x && p.y >= self.min.y && p.y <= self.max.y
    }

    /// Distance from `p` to the box (0 inside).
    pub fn dist(&self, p: Pt) -> f64 {
        let dx = (self.min.x - p.x).max(p.x - self.max.x).max(0.0);
        let dy = (self.min.y - p.y).max(p.y - self.max.y).max(0.0);
        (dx * dx + dy * dy).sqrt()
    }

    /// True if the segment `a b` meets the box (Liang-Barsky clipping).
    pub fn meets_segment(&self, a: Pt, b: Pt) -> bool {
        let d = sub(b, a);
        let mut t0 = 0.0_f64;
        let mut t1 = 1.0_f64;
        for (p, q) in [
            (-d.x, a.x - self.min.x),
            (d.x, self.max.x - a.x),
            (-d.y, a.y - self.min.y),
            (d.y, self.max.y - a.y),
        ] {
            if p == 0.0 {
                if q < 0.0 {
                    return false;
                }
            } else {
                let r = q / p;
                if p < 0.0 {
                    t0 = t0.max(r);
                } else {
                    t1 = t1.min(r);
                }
                if t0 > t1 {
                    return false;
                }
            }
        }
        // NaN anywhere makes the comparisons false: treat as meeting.
        t0.partial_cmp(&t1) != Some(std::cmp::Ordering::Greater)
    }
}

/// Parameters `t` in (0, 1) where the segment `a b` meets the ring's
/// boundary (crossings, and ring vertices within `tol` of the segment),
/// sorted, with 0 and 1 added. Between two consecutive parameters the
/// segment is entirely on one side of the boundary.
fn cut_params(a: Pt, b: Pt, ring: &[Pt], tol: f64) -> Vec<f64> {
    cut_params_of(a, b, edges(ring), ring.iter().copied(), tol)
}

/// [`cut_params`] over the edges and vertices given (those of a ring that
/// can lie within the tolerance of the segment: the same parameters).
fn cut_params_of(
    a: Pt,
    b: Pt,
    ring_edges: impl Iterator<Item = (Pt, Pt)>,
    vertices: impl Iterator<Item = Pt>,
    tol: f64,
) -> Vec<f64> {
    let r = sub(b, a);
    let rr = dot(r, r);
    let mut ts = vec![0.0, 1.0];
    if rr <= 0.0 {
        return ts;
    }
    let rlen = rr.sqrt();
    for (c, d) in ring_edges {
        let s = sub(d, c);
        let denom = cross2(r, s);
        let slen = dot(s, s).sqrt();
        if denom.abs() > 1e-12 * rlen * slen {
            let ca = sub(c, a);
            let t = cross2(ca, s) / denom;
            let u = cross2(ca, r) / denom;
            let ue = tol / slen.max(1e-300);
            if t > 0.0 && t < 1.0 && u >= -ue && u <= 1.0 + ue {
                ts.push(t);
            }
        }
    }
    let vtol = tol.max(1e-9 * rlen);
    for v in vertices {
        let av = sub(v, a);
        // distance to the segment's line first (cheap), then the exact one
        if cross2(r, av).abs() > vtol * rlen * 1.000001 {
            continue;
        }
        let t = dot(av, r) / rr;
        if t > 0.0 && t < 1.0 && dist(v, lerp(a, b, t)) <= vtol {
            ts.push(t);
        }
    }
    ts.sort_by(f64::total_cmp);
    ts.dedup_by(|x, y| (*x - *y).abs() <= 1e-15);
    ts
}

/// True if the segment `a b` enters the ring's interior deeper than `tol`
/// (touching a vertex, running along an edge, grazing: not entering).
pub fn segment_enters_ring(a: Pt, b: Pt, ring: &[Pt], tol: f64) -> bool {
    if !is_finite(a) || !is_finite(b) {
        return true;
    }
    let len = dist(a, b);
    if len <= 0.0 {
        return inside_deeper(a, ring, tol);
    }
    // quick exact reject: every vertex beyond `tol` on one side of the line
    let r = sub(b, a);
    let lim = tol * len;
    let (mut left, mut right) = (false, false);
    for &v in ring {
        let o = cross2(r, sub(v, a));
        left |= o >= -lim;
        right |= o <= lim;
        if left && right {
            break;
        }
    }
    if !(left && right) {
        return false;
    }
    let ts = cut_params(a, b, ring, tol);
    ts.windows(2)
        .any(|w| inside_deeper(lerp(a, b, 0.5 * (w[0] + w[1])), ring, tol))
}

/// True if the segment `a b` leaves the ring (goes outside deeper than `tol`).
pub fn segment_leaves_ring(a: Pt, b: Pt, ring: &[Pt], tol: f64) -> bool {
    if !is_finite(a) || !is_finite(b) {
        return true;
    }
    if outside_beyond(a, ring, tol) || outside_beyond(b, ring, tol) {
        return true;
    }
    if dist(a, b) <= 0.0 {
        return false;
    }
    let ts = cut_params(a, b, ring, tol);
    ts.windows(2)
        .any(|w| outside_beyond(lerp(a, b, 0.5 * (w[0] + w[1])), ring, tol))
}

/// A ring's edges bucketed in a uniform grid of cells, each edge in every
/// cell its bounding box (grown by the pad) meets: the point and segment
/// tests of a ring of many vertices look only at the edges near them, with
/// the same answers as [`outside_beyond`] and [`segment_leaves_ring`] for
/// tolerances up to the pad.
#[derive(Clone, Debug)]
pub struct EdgeGrid {
    ring: Vec<Pt>,
    x0: f64,
    y0: f64,
    cell: f64,
    nx: usize,
    ny: usize,
    pad: f64,
    cells: Vec<Vec<u32>>,
}

impl EdgeGrid {
    /// The grid of `ring` for tests within `tol` (about one cell per vertex).
    pub fn new(ring: &[Pt], tol: f64) -> EdgeGrid {
        let ring: Vec<Pt> = ring.to_vec();
        let n = ring.len().max(1);
        let (mut lo, mut hi) = (
            pt(f64::INFINITY, f64::INFINITY),
            pt(f64::NEG_INFINITY, f64::NEG_INFINITY),
        );
        for p in &ring {
            lo = pt(lo.x.min(p.x), lo.y.min(p.y));
            hi = pt(hi.x.max(p.x), hi.y.max(p.y));
        }
        if !(is_finite(lo) && is_finite(hi)) {
            lo = pt(0.0, 0.0);
            hi = pt(0.0, 0.0);
        }
        let diag = dist(lo, hi);
        // a segment's vertex tolerance grows to 1e-9 of its length (cut_params)
        let pad = tol.max(0.0).max(2e-9 * (diag + 1.0)) + 1e-9;
        let (x0, y0) = (lo.x - 2.0 * pad, lo.y - 2.0 * pad);
        let (w, h) = (hi.x - lo.x + 4.0 * pad, hi.y - lo.y + 4.0 * pad);
        let side = (n as f64).sqrt().ceil().clamp(1.0, 512.0);
        let cell = (w.max(h) / side).max(1e-6);
        let nx = ((w / cell).ceil() as usize).clamp(1, 1024);
        let ny = ((h / cell).ceil() as usize).clamp(1, 1024);
        let mut g = EdgeGrid {
            ring,
            x0,
            y0,
            cell,
            nx,
            ny,
            pad,
            cells: vec![Vec::new(); nx * ny],
        };
        for i in 0..g.ring.len() {
            let (a, b) = g.edge(i as u32);
            let (c0, c1) = (g.col(a.x.min(b.x) - pad), g.col(a.x.max(b.x) + pad));
            let (r0, r1) = (g.row(a.y.min(b.y) - pad), g.row(a.y.max(b.y) + pad));
            for r in r0..=r1 {
                for c in c0..=c1 {
                    g.cells[r * nx + c].push(i as u32);
                }
            }
        }
        g
    }

    fn edge(&self, i: u32) -> (Pt, Pt) {
        let n = self.ring.len();
        let i = i as usize;
        (self.ring[i], self.ring[(i + 1) % n])
    }

    fn col(&self, x: f64) -> usize {
        let c = ((x - self.x0) / self.cell).floor();
        if c.is_nan() || c < 0.0 {
            0
        } else {
            (c as usize).min(self.nx - 1)
        }
    }

    fn row(&self, y: f64) -> usize {
        let r = ((y - self.y0) / self.cell).floor();
        if r.is_nan() || r < 0.0 {
            0
        } else {
            (r as usize).min(self.ny - 1)
        }
    }

    /// Whether `p` lies in the grid's box (the ring's, grown by the pad).
    fn covers(&self, p: Pt) -> bool {
        p.x >= self.x0
            && p.y >= self.y0
            && p.x <= self.x0 + self.nx as f64 * self.cell
            && p.y <= self.y0 + self.ny as f64 * self.cell
    }

    /// [`point_in_ring`]: the edges of the cells on `p`'s row from `p` east.
    pub fn point_in_ring(&self, p: Pt) -> bool {
        if !self.covers(p) {
            return false;
        }
        let r = self.row(p.y);
        let mut cand: Vec<u32> = (self.col(p.x)..self.nx)
            .flat_map(|c| self.cells[r * self.nx + c].iter().copied())
            .collect();
        cand.sort_unstable();
        cand.dedup();
        let mut inside = false;
        for i in cand {
            let (a, b) = self.edge(i);
            if (a.y > p.y) != (b.y > p.y) {
                let x = a.x + (p.y - a.y) / (b.y - a.y) * (b.x - a.x);
                if p.x < x {
                    inside = !inside;
                }
            }
        }
        inside
    }

    /// [`outside_beyond`] for `tol` up to the pad.
    pub fn outside_beyond(&self, p: Pt, tol: f64) -> bool {
        if !is_finite(p) {
            return true;
        }
        if !self.covers(p) || tol > self.pad {
            return outside_beyond(p, &self.ring, tol);
        }
        if self.point_in_ring(p) {
            return false;
        }
        let cell = &self.cells[self.row(p.y) * self.nx + self.col(p.x)];
        let d2 = cell
            .iter()
            .map(|&i| {
                let (a, b) = self.edge(i);
                dist2_point_segment(p, a, b)
            })
            .fold(f64::INFINITY, f64::min);
        d2.sqrt() > tol
    }

    /// The edges in every cell the segment `a b` passes through.
    fn near_segment(&self, a: Pt, b: Pt) -> Vec<u32> {
        let pad = self.pad;
        let (xl, xh) = (a.x.min(b.x), a.x.max(b.x));
        let mut out = vec![];
        for c in self.col(xl - pad)..=self.col(xh + pad) {
            let cx0 = (self.x0 + c as f64 * self.cell - pad).max(xl);
            let cx1 = (self.x0 + (c + 1) as f64 * self.cell + pad).min(xh);
            let y_at = |x: f64| {
                if b.x == a.x {
                    None
                } else {
                    Some(a.y + (x - a.x) / (b.x - a.x) * (b.y - a.y))
                }
            };
            let (yl, yh) = match (y_at(cx0), y_at(cx1)) {
                (Some(u), Some(v)) if cx0 <= cx1 => (u.min(v), u.max(v)),
                _ => (a.y.min(b.y), a.y.max(b.y)),
            };
            for r in self.row(yl - pad)..=self.row(yh + pad) {
                out.extend_from_slice(&self.cells[r * self.nx + c]);
            }
        }
        out.sort_unstable();
        out.dedup();
        out
    }

    /// [`segment_leaves_ring`] for `tol` up to the pad.
    pub fn segment_leaves(&self, a: Pt, b: Pt, tol: f64) -> bool {
        if !is_finite(a) || !is_finite(b) {
            return true;
        }
        if !(self.covers(a) && self.covers(b)) || tol > self.pad {
            return segment_leaves_ring(a, b, &self.ring, tol);
        }
        if self.outside_beyond(a, tol) || self.outside_beyond(b, tol) {
            return true;
        }
        if dist(a, b) <= 0.0 {
            return false;
        }
        let cand = self.near_segment(a, b);
        let n = self.ring.len();
        let mut verts: Vec<usize> = cand
            .iter()
            .flat_map(|&i| [i as usize, (i as usize + 1) % n])
            .collect();
        verts.sort_unstable();
        verts.dedup();
        let ts = cut_params_of(
            a,
            b,
            cand.iter().map(|&i| self.edge(i)),
            verts.iter().map(|&v| self.ring[v]),
            tol,
        );
        ts.windows(2)
            .any(|w| self.outside_beyond(lerp(a, b, 0.5 * (w[0] + w[1])), tol))
    }
}

/// True if `p` lies inside the triangle `a b c` deeper than `tol` from every side.
pub fn point_strictly_in_triangle(p: Pt, a: Pt, b: Pt, c: Pt, tol: f64) -> bool {
    let area2 = orient(a, b, c);
    if area2.abs() <= 1e-15 {
        return false;
    }
    let s = area2.signum();
    [(a, b), (b, c), (c, a)].iter().all(|&(u, v)| {
        let len = dist(u, v);
        len > 0.0 && orient(u, v, p) * s / len > tol
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn square(x0: f64, y0: f64, s: f64) -> Vec<Pt> {
        vec![
            pt(x0, y0),
            pt(x0 + s, y0),
            pt(x0 + s, y0 + s),
            pt(x0, y0 + s),
        ]
    }

    #[test]
    fn segment_through_square_enters_it() {
        let sq = square(0.0, 0.0, 10.0);
        assert!(segment_enters_ring(
            pt(-5.0, 5.0),
            pt(15.0, 5.0),
            &sq,
            TOUCH_TOL
        ));
        assert!(segment_enters_ring(
            pt(-5.0, -4.0),
            pt(15.0, 14.0),
            &sq,
            TOUCH_TOL
        ));
    }

    #[test]
    fn segment_touching_corner_or_along_edge_does_not_enter() {
        let sq = square(0.0, 0.0, 10.0);
        // touches the corner (10, 10) only
        assert!(!segment_enters_ring(
            pt(0.0, 20.0),
            pt(20.0, 0.0),
            &sq,
            TOUCH_TOL
        ));
        // runs along the bottom edge and beyond
        assert!(!segment_enters_ring(
            pt(-5.0, 0.0),
            pt(15.0, 0.0),
            &sq,
            TOUCH_TOL
        ));
        // from one corner to the next along the edge
        assert!(!segment_enters_ring(
            pt(0.0, 0.0),
            pt(10.0, 0.0),
            &sq,
            TOUCH_TOL
        ));
        // the diagonal between two corners goes through the inside
        assert!(segment_enters_ring(
            pt(0.0, 0.0),
            pt(10.0, 10.0),
            &sq,
            TOUCH_TOL
        ));
    }

    #[test]
    fn segment_into_non_convex_pocket_is_detected() {
        // U shape open to the top: pocket between x 4..6, y 2..10
        let u = vec![
            pt(0.0, 0.0),
            pt(10.0, 0.0),
            pt(10.0, 10.0),
            pt(6.0, 10.0),
            pt(6.0, 2.0),
            pt(4.0, 2.0),
            pt(4.0, 10.0),
            pt(0.0, 10.0),
        ];
        // straight down the pocket: never inside
        assert!(!segment_enters_ring(
            pt(5.0, 15.0),
            pt(5.0, 2.0),
            &u,
            TOUCH_TOL
        ));
        // across the pocket from one arm to the other: inside both arms
        assert!(segment_enters_ring(
            pt(-1.0, 8.0),
            pt(11.0, 8.0),
            &u,
            TOUCH_TOL
        ));
        // across the pocket between its inner corners (touching both): stays outside
        assert!(!segment_enters_ring(
            pt(4.0, 10.0),
            pt(6.0, 10.0),
            &u,
            TOUCH_TOL
        ));
        // leaving a non-convex field through the pocket
        assert!(segment_leaves_ring(
            pt(2.0, 8.0),
            pt(8.0, 8.0),
            &u,
            TOUCH_TOL
        ));
        assert!(!segment_leaves_ring(
            pt(2.0, 1.0),
            pt(8.0, 1.0),
            &u,
            TOUCH_TOL
        ));
    }

    #[test]
    fn circumscribed_polygon_contains_its_circle() {
        let c = pt(3.0, -2.0);
        let poly = circumscribed_polygon(c, 5.0, 16);
        for i in 0..720 {
            let a = i as f64 * PI / 360.0;
            let p = pt(c.x + 5.0 * a.cos(), c.y + 5.0 * a.sin());
            assert!(ring_depth(p, &poly) >= -1e-9, "circle point {p:?} outside");
        }
    }

    #[test]
    fn hull_of_degenerate_input_does_not_panic() {
        assert!(convex_hull(&[]).is_empty());
        assert_eq!(convex_hull(&[pt(1.0, 1.0), pt(1.0, 1.0)]).len(), 1);
        assert_eq!(
            convex_hull(&[pt(0.0, 0.0), pt(1.0, 1.0), pt(2.0, 2.0)]).len(),
            2
        );
        assert_eq!(convex_hull(&square(0.0, 0.0, 1.0)).len(), 4);
        assert!(!segment_enters_ring(
            pt(0.0, 0.0),
            pt(0.0, 0.0),
            &[],
            TOUCH_TOL
        ));
        assert!(segment_enters_ring(
            pt(f64::NAN, 0.0),
            pt(0.0, 0.0),
            &square(0.0, 0.0, 1.0),
            0.0
        ));
    }

    #[test]
    fn bbox_segment_test_matches_geometry() {
        let b = Bbox::of(&square(0.0, 0.0, 1.0));
        assert!(b.meets_segment(pt(-1.0, 0.5), pt(2.0, 0.5)));
        assert!(!b.meets_segment(pt(-1.0, 2.0), pt(2.0, 2.0)));
        assert!(!b.meets_segment(pt(2.0, -1.0), pt(3.0, 3.0)));
    }
}

#[cfg(test)]
mod edge_grid_tests {
    use super::*;
    use rand::{Rng, SeedableRng};

    /// A star-shaped ring of `n` vertices at random radii about (50, 50).
    fn star(rng: &mut rand_chacha::ChaCha8Rng, n: usize) -> Vec<Pt> {
        (0..n)
            .map(|i| {
                let t = i as f64 / n as f64 * std::f64::consts::TAU;
                let r = rng.random_range(10.0..50.0);
                pt(50.0 + r * t.cos(), 50.0 + r * t.sin())
            })
            .collect()
    }

    /// The grid answers as the plain tests do: random rings of 3 to 800
    /// vertices, random segments and points, segments between vertices
    /// (grazing the boundary) and points on it.
    #[test]
    fn edge_grid_answers_as_the_plain_ring_tests() {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(18);
        let tol = 1e-6;
        for n in [3, 4, 7, 30, 200, 800] {
            let ring = star(&mut rng, n);
            let g = EdgeGrid::new(&ring, tol);
            for _ in 0..400 {
                let p = pt(rng.random_range(-5.0..105.0), rng.random_range(-5.0..105.0));
                let q = pt(rng.random_range(-5.0..105.0), rng.random_range(-5.0..105.0));
                assert_eq!(
                    g.outside_beyond(p, tol),
                    outside_beyond(p, &ring, tol),
                    "{p:?}"
                );
                assert_eq!(g.point_in_ring(p), point_in_ring(p, &ring), "{p:?}");
                assert_eq!(
                    g.segment_leaves(p, q, tol),
                    segment_leaves_ring(p, q, &ring, tol),
                    "{p:?} {q:?}"
                );
                let (i, j) = (rng.random_range(0..n), rng.random_range(0..n));
                let (a, b) = (ring[i], ring[j]);
                assert_eq!(
                    g.segment_leaves(a, b, tol),
                    segment_leaves_ring(a, b, &ring, tol),
                    "vertices {i} {j}"
                );
                let m = lerp(a, ring[(i + 1) % n], rng.random_range(0.0..1.0));
                assert_eq!(g.outside_beyond(m, tol), outside_beyond(m, &ring, tol));
                assert_eq!(
                    g.segment_leaves(m, p, tol),
                    segment_leaves_ring(m, p, &ring, tol)
                );
            }
        }
    }
}
