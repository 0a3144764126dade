//! Inward simplification of staircase outlines (a raster's or a grid's
//! cells traced along their edges): vertices are dropped only where the
//! chord that replaces them runs inside the field, within a tolerance of
//! every vertex it skips. The simplified field lies inside the original
//! (nothing outside the field is sprayed); at most the tolerance of its
//! edge is given up. Pure.

use super::area::{self, Ring};
use super::LonLat;
use geo::{Area, BooleanOps, MultiPolygon, Polygon};

/// Metres per degree of latitude (and of longitude at the equator), for
/// the local plane the tolerance is measured in.
const M_PER_DEG: f64 = 111_320.0;
/// A skipped vertex this near the chord on the field's side (metres) is on it.
const ON_CHORD_M: f64 = 1e-4;
/// A chord is looked for this many vertices past the last one it failed to reach.
const MISSES: usize = 16;

/// A local plane in metres around `lat0`.
#[derive(Clone, Copy)]
struct Plane {
    k: f64,
}

impl Plane {
    fn xy(&self, p: LonLat) -> [f64; 2] {
        [p[0] * self.k * M_PER_DEG, p[1] * M_PER_DEG]
    }
}

/// `ring` (no closing repeat) with the vertices dropped that a chord
/// inside the field replaces within `tol_m` metres; `field_left` tells on
/// which side of the ring's way the field lies (the outer ring of a
/// counter-clockwise polygon: left; a hole: the other side).
fn simplify_ring(ring: &[LonLat], tol_m: f64, field_left: bool) -> Ring {
    let n = ring.len();
    if n <= 4 || tol_m <= 0.0 {
        return ring.to_vec();
    }
    let lat0 = ring.iter().map(|p| p[1]).sum::<f64>() / n as f64;
    let plane = Plane {
        k: lat0.to_radians().cos().max(1e-6),
    };
    let xy: Vec<[f64; 2]> = ring.iter().map(|p| plane.xy(*p)).collect();
    // start at the westmost vertex (any vertex may be kept)
    let start = (0..n)
        .min_by(|&a, &b| xy[a][0].total_cmp(&xy[b][0]))
        .unwrap_or(0);
    let at = |k: usize| xy[(start + k) % n];
    // whether the chord from `i` to `j` (offsets from start) may skip every vertex between
    let fits = |i: usize, j: usize| -> bool {
        let (a, b) = (at(i), at(j));
        let d = [b[0] - a[0], b[1] - a[1]];
        let len = d[0].hypot(d[1]);
        if len < 1e-9 {
            return false;
        }
        (i + 1..j).all(|k| {
            let p = at(k);
            let cross = (d[0] * (p[1] - a[1]) - d[1] * (p[0] - a[0])) / len;
            // positive: on the left of the chord
            let field_side = if field_left { cross } else { -cross };
            field_side <= ON_CHORD_M && cross.abs() <= tol_m
        })
    };
    // from each kept vertex the farthest one a chord reaches (looking on
    // past up to MISSES vertices it cannot reach: a staircase's chords fit
    // every other vertex)
    let mut kept = vec![0usize];
    let mut i = 0;
    loop {
        let mut best = i + 1;
        let (mut j, mut misses) = (i + 2, 0);
        while j <= n && misses < MISSES {
            if fits(i, j) {
                best = j;
                misses = 0;
            } else {
                misses += 1;
            }
            j += 1;
        }
        if best >= n {
            break;
        }
        kept.push(best);
        i = best;
    }
    if kept.len() < 3 {
        return ring.to_vec();
    }
    kept.iter().map(|&k| ring[(start + k) % n]).collect()
}

/// What [`inward`] did to a polygon.
#[derive(Clone, Debug, PartialEq)]
pub struct Simplified {
    pub polygon: Polygon<f64>,
    /// Outer-ring vertices before and after.
    pub before: usize,
    pub after: usize,
    /// The field given up at its edge, m² (planar, local).
    pub lost_m2: f64,
}

/// `p` simplified inward within `tol_m` metres: its outer ring and holes
/// each by [`simplify_ring`], kept only when the result is simple and lies
/// inside `p` (else `p` as it is).
pub fn inward(p: &Polygon<f64>, tol_m: f64) -> Simplified {
    simplify(p, tol_m, true)
}

/// `p` simplified outward within `tol_m` metres (a no-spray zone: the
/// result holds all of `p`); `lost_m2` is then the area added.
pub fn outward(p: &Polygon<f64>, tol_m: f64) -> Simplified {
    simplify(p, tol_m, false)
}

fn simplify(p: &Polygon<f64>, tol_m: f64, inward: bool) -> Simplified {
    let outer = area::ring_of(p.exterior());
    let before = outer.len();
    let same = || Simplified {
        polygon: p.clone(),
        before,
        after: before,
        lost_m2: 0.0,
    };
    if outer.len() < 3 {
        return same();
    }
    let ccw = area::signed_planar(&outer) > 0.0;
    let new_outer = simplify_ring(&outer, tol_m, ccw == inward);
    let holes: Vec<Ring> = p
        .interiors()
        .iter()
        .map(|h| {
            let r = area::ring_of(h);
            let hole_ccw = area::signed_planar(&r) > 0.0;
            simplify_ring(&r, tol_m, hole_ccw != inward)
        })
        .collect();
    if area::self_touching(&new_outer) || holes.iter().any(|h| area::self_touching(h)) {
        return same();
    }
    let q = area::polygon(&new_outer, &holes);
    let lat0 = outer.iter().map(|v| v[1]).sum::<f64>() / outer.len() as f64;
    let m2_per_deg2 = M_PER_DEG * M_PER_DEG * lat0.to_radians().cos().max(1e-6);
    let (a, b) = if inward { (&q, p) } else { (p, &q) };
    let outside = MultiPolygon(vec![a.clone()])
        .difference(&MultiPolygon(vec![b.clone()]))
        .unsigned_area()
        * m2_per_deg2;
    if outside > 0.01 {
        return same();
    }
    let lost_m2 = (p.unsigned_area() - q.unsigned_area()).abs() * m2_per_deg2;
    Simplified {
        after: new_outer.len(),
        polygon: q,
        before,
        lost_m2,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A staircase of 2 m cells along a diagonal, as a raster traces it.
    fn staircase(steps: usize) -> Ring {
        let d = 2.0 / M_PER_DEG; // 2 m of latitude at the equator
        let mut r: Ring = vec![[0.0, 0.0]];
        for s in 0..steps {
            let (x, y) = (s as f64 * d, s as f64 * d);
            r.push([x + d, y]);
            r.push([x + d, y + d]);
        }
        let top = steps as f64 * d;
        r.push([0.0, top]);
        r
    }

    #[test]
    fn a_staircase_becomes_a_few_chords_inside_the_field() {
        let ring = staircase(40);
        let p = area::polygon(&ring, &[]);
        let s = inward(&p, 1.5);
        assert!(s.after <= 4, "{} vertices left of {}", s.after, s.before);
        assert!(s.after < s.before);
        // inside the original, and the edge given up within 1.5 m along 113 m
        let out = MultiPolygon(vec![s.polygon.clone()])
            .difference(&MultiPolygon(vec![p.clone()]))
            .unsigned_area();
        assert!(out * M_PER_DEG * M_PER_DEG < 0.01);
        let diag = 40.0 * 2.0 * 2f64.sqrt();
        assert!(s.lost_m2 > 0.0 && s.lost_m2 < 1.5 * diag, "{}", s.lost_m2);
    }

    #[test]
    fn outward_holds_all_of_the_staircase() {
        let ring = staircase(40);
        let p = area::polygon(&ring, &[]);
        let s = outward(&p, 1.5);
        assert!(s.after <= 6, "{} vertices left of {}", s.after, s.before);
        let uncovered = MultiPolygon(vec![p.clone()])
            .difference(&MultiPolygon(vec![s.polygon.clone()]))
            .unsigned_area();
        assert!(uncovered * M_PER_DEG * M_PER_DEG < 0.01);
        assert!(s.polygon.unsigned_area() > p.unsigned_area());
    }

    #[test]
    fn a_tolerance_under_the_step_keeps_the_staircase() {
        let ring = staircase(10);
        let s = inward(&area::polygon(&ring, &[]), 1.0);
        assert_eq!(s.after, s.before);
    }

    #[test]
    fn either_winding_keeps_the_field_inside() {
        let mut ring = staircase(20);
        ring.reverse();
        let p = area::polygon(&ring, &[]);
        let s = inward(&p, 1.5);
        assert!(s.after < s.before);
        let out = MultiPolygon(vec![s.polygon.clone()])
            .difference(&MultiPolygon(vec![p]))
            .unsigned_area();
        assert!(out * M_PER_DEG * M_PER_DEG < 0.01);
    }
}
