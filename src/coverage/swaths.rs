//! Parallel swaths over the inner area, the angle that minimises the job
//! time, and the boustrophedon cells (runs of swaths with one neighbour
//! each side).

use crate::geom::{self, pt};
use crate::scenario::model::Pt;

/// A swath direction: `u` along the swaths, `n` across.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Axes {
    pub u: Pt,
    pub n: Pt,
}

impl Axes {
    /// Swaths along `bearing_deg` (clockwise from north).
    pub fn bearing(bearing_deg: f64) -> Axes {
        let r = bearing_deg.to_radians();
        Axes {
            u: pt(r.sin(), r.cos()),
            n: pt(r.cos(), -r.sin()),
        }
    }
    pub fn s(&self, p: Pt) -> f64 {
        geom::dot(p, self.u)
    }
    pub fn t(&self, p: Pt) -> f64 {
        geom::dot(p, self.n)
    }
    pub fn at(&self, s: f64, t: f64) -> Pt {
        geom::add(geom::scale(self.u, s), geom::scale(self.n, t))
    }
}

/// Where the line `t` crosses `rings` (even-odd: holes included), as sorted
/// `[s0, s1]` intervals inside.
pub fn intervals(rings: &[Vec<Pt>], axes: &Axes, t: f64) -> Vec<(f64, f64)> {
    let mut xs = Vec::new();
    for r in rings {
        for (a, b) in geom::edges(r) {
            let (ta, tb) = (axes.t(a), axes.t(b));
            if (ta <= t) != (tb <= t) {
                let k = (t - ta) / (tb - ta);
                xs.push(axes.s(a) + k * (axes.s(b) - axes.s(a)));
            }
        }
    }
    xs.sort_by(f64::total_cmp);
    xs.chunks_exact(2).map(|c| (c[0], c[1])).collect()
}

/// The `t` of each swath line covering `[t_min, t_max]` with strips `w`
/// wide, `spacing` apart, the excess split evenly on both sides.
pub fn lines(t_min: f64, t_max: f64, w: f64, spacing: f64) -> Vec<f64> {
    let span = t_max - t_min;
    if span.is_nan() || span <= 0.0 {
        return Vec::new();
    }
    let m = (((span - w) / spacing).ceil().max(0.0) as usize) + 1;
    let covered = (m - 1) as f64 * spacing + w;
    let first = t_min + w / 2.0 - (covered - span) / 2.0;
    (0..m).map(|j| first + j as f64 * spacing).collect()
}

fn t_range(rings: &[Vec<Pt>], axes: &Axes) -> (f64, f64) {
    let mut lo = f64::INFINITY;
    let mut hi = f64::NEG_INFINITY;
    for p in rings.iter().flatten() {
        lo = lo.min(axes.t(*p));
        hi = hi.max(axes.t(*p));
    }
    (lo, hi)
}

/// One sprayed swath piece, in the axes' frame: line `t`, from `s0` to `s1`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Piece {
    pub line: usize,
    pub t: f64,
    pub s0: f64,
    pub s1: f64,
}

/// Swath pieces over `inner` (the area the swaths must cover), each kept
/// where its centre line is `lead` deep inside `safe` (where a strip centred
/// on the line stays sprayable), so the flown run `[s0 - lead, s1 + lead]`
/// is safe too. Each piece spans the strip's reach into `inner`.
pub fn pieces(
    inner: &[Vec<Pt>],
    safe: &[Vec<Pt>],
    axes: &Axes,
    w: f64,
    spacing: f64,
    lead: f64,
) -> Vec<Piece> {
    let (lo, hi) = t_range(inner, axes);
    let mut out = Vec::new();
    for (j, t) in lines(lo, hi, w, spacing).into_iter().enumerate() {
        let probes: Vec<Vec<(f64, f64)>> = [-0.5, -0.25, 0.0, 0.25, 0.5]
            .iter()
            .map(|k| intervals(inner, axes, t + k * w * 0.999))
            .collect();
        let verts: Vec<f64> = inner
            .iter()
            .flatten()
            .filter(|p| (axes.t(**p) - t).abs() < w / 2.0)
            .map(|p| axes.s(*p))
            .collect();
        for (a, b) in intervals(safe, axes, t) {
            let (a, b) = (a + lead, b - lead);
            if b - a < 1e-6 {
                continue;
            }
            let mut s0 = f64::INFINITY;
            let mut s1 = f64::NEG_INFINITY;
            for &(p, q) in probes.iter().flatten() {
                if q > a && p < b {
                    s0 = s0.min(p.max(a));
                    s1 = s1.max(q.min(b));
                }
            }
            for &s in &verts {
                if s > a && s < b && s0 <= s1 {
                    s0 = s0.min(s);
                    s1 = s1.max(s);
                }
            }
            if s1 - s0 > 0.05 {
                out.push(Piece { line: j, t, s0, s1 });
            }
        }
    }
    out
}

/// Estimated job time of swaths along `axes` over `inner`: spraying time
/// plus a stop (deceleration and acceleration, `stop_s`) and a hop of
/// `spacing` at each end of every piece.
pub fn estimate(
    inner: &[Vec<Pt>],
    axes: &Axes,
    w: f64,
    spacing: f64,
    speed: f64,
    stop_s: f64,
) -> f64 {
    let (lo, hi) = t_range(inner, axes);
    let mut len = 0.0;
    let mut ends = 0usize;
    for t in lines(lo, hi, w, spacing) {
        // a piece reaches as far as its strip does (slanted ends are longer)
        let edges: Vec<(f64, f64)> = [-0.5, 0.5]
            .iter()
            .flat_map(|k| intervals(inner, axes, t + k * w * 0.999))
            .collect();
        for (a, b) in intervals(inner, axes, t) {
            let (mut s0, mut s1) = (a, b);
            for &(p, q) in &edges {
                if q > a && p < b {
                    s0 = s0.min(p);
                    s1 = s1.max(q);
                }
            }
            len += s1 - s0;
            ends += 2;
        }
    }
    len / speed + ends as f64 * (stop_s + spacing / speed / 2.0)
}

/// Candidate swath bearings (degrees in [0, 180)), best [`estimate`]
/// first: every whole degree and every edge direction of `inner`, ties to
/// the smaller angle, at most `k`, each at least 3° from the ones before it.
pub fn ranked_bearings(
    inner: &[Vec<Pt>],
    w: f64,
    spacing: f64,
    speed: f64,
    stop_s: f64,
    k: usize,
) -> Vec<f64> {
    let mut cands: Vec<f64> = (0..180).map(f64::from).collect();
    for r in inner {
        for (a, b) in geom::edges(r) {
            let d = geom::sub(b, a);
            if d.x.hypot(d.y) > 2.0 * w {
                cands.push(d.x.atan2(d.y).to_degrees().rem_euclid(180.0));
            }
        }
    }
    let mut scored: Vec<(f64, f64)> = cands
        .into_iter()
        .map(|c| {
            (
                estimate(inner, &Axes::bearing(c), w, spacing, speed, stop_s),
                c,
            )
        })
        .collect();
    scored.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.total_cmp(&b.1)));
    let mut out: Vec<f64> = Vec::new();
    for (_, c) in scored {
        let far = out.iter().all(|&o| {
            let d = (o - c).rem_euclid(180.0);
            d.min(180.0 - d) >= 3.0
        });
        if far {
            out.push(c);
            if out.len() == k {
                break;
            }
        }
    }
    out
}

/// The swath bearing with the best [`estimate`] (see [`ranked_bearings`]).
pub fn best_bearing(inner: &[Vec<Pt>], w: f64, spacing: f64, speed: f64, stop_s: f64) -> f64 {
    ranked_bearings(inner, w, spacing, speed, stop_s, 1)
        .first()
        .copied()
        .unwrap_or(0.0)
}

/// Boustrophedon cells: chains of pieces on consecutive lines where each
/// piece overlaps exactly one piece of the next line and that one exactly
/// one of this line. Each cell lists piece indices line by line.
pub fn cells(pieces: &[Piece]) -> Vec<Vec<usize>> {
    let overlap = |a: &Piece, b: &Piece| a.s0 < b.s1 && b.s0 < a.s1;
    let n = pieces.len();
    let nexts: Vec<Vec<usize>> = (0..n)
        .map(|i| {
            (0..n)
                .filter(|&k| {
                    pieces[k].line == pieces[i].line + 1 && overlap(&pieces[i], &pieces[k])
                })
                .collect()
        })
        .collect();
    let mut prevs: Vec<Vec<usize>> = vec![Vec::new(); n];
    for (i, ks) in nexts.iter().enumerate() {
        for &k in ks {
            prevs[k].push(i);
        }
    }
    let mut taken = vec![false; n];
    let mut out = Vec::new();
    for i in 0..n {
        if taken[i] {
            continue;
        }
        // start a chain where the link back is not unique
        let starts_here = !(prevs[i].len() == 1 && nexts[prevs[i][0]].len() == 1);
        if !starts_here {
            continue;
        }
        let mut chain = vec![i];
        taken[i] = true;
        let mut cur = i;
        while nexts[cur].len() == 1 && prevs[nexts[cur][0]].len() == 1 && !taken[nexts[cur][0]] {
            cur = nexts[cur][0];
            taken[cur] = true;
            chain.push(cur);
        }
        out.push(chain);
    }
    // anything left (cannot happen with the rule above, kept for safety)
    for (i, t) in taken.iter().enumerate() {
        if !t {
            out.push(vec![i]);
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn lines_cover_the_span_centred() {
        let l = lines(0.0, 20.0, 5.0, 5.0);
        assert_eq!(l, vec![2.5, 7.5, 12.5, 17.5]);
        let l = lines(0.0, 21.0, 5.0, 5.0);
        assert_eq!(l.len(), 5);
        assert!((l[0] - (2.5 - 2.0)).abs() < 1e-12);
    }

    #[test]
    fn a_square_with_a_hole_splits_lines_into_three_cells() {
        let sq = vec![
            pt(0.0, 0.0),
            pt(100.0, 0.0),
            pt(100.0, 100.0),
            pt(0.0, 100.0),
        ];
        let hole = vec![
            pt(40.0, 40.0),
            pt(40.0, 60.0),
            pt(60.0, 60.0),
            pt(60.0, 40.0),
        ];
        let rings = vec![sq.clone(), hole];
        let axes = Axes::bearing(0.0); // swaths run north
        let p = pieces(&rings, &rings, &axes, 5.0, 5.0, 0.0);
        assert_eq!(p.iter().filter(|q| q.line == 10).count(), 2);
        let c = cells(&p);
        // left block, lower and upper halves beside the hole, right block
        assert_eq!(c.len(), 4, "{c:?}");
        assert_eq!(c.iter().map(Vec::len).sum::<usize>(), p.len());
    }

    #[test]
    fn the_best_bearing_runs_along_a_long_rectangle() {
        // 300 x 60 m, long side east-west: swaths should run east (90°)
        let r = vec![pt(0.0, 0.0), pt(300.0, 0.0), pt(300.0, 60.0), pt(0.0, 60.0)];
        let b = best_bearing(&[r], 5.0, 5.0, 4.0, 3.2);
        assert!((b - 90.0).abs() < 1e-9, "{b}");
    }
}
