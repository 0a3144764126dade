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
    // a hair above a whole number of spacings (rounding) is that number:
    // no extra line
    let m = (((span - w) / spacing - 1e-9).ceil().max(0.0) as usize) + 1;
    let covered = (m - 1) as f64 * spacing + w;
    let first = t_min + w / 2.0 - (covered - span) / 2.0;
    (0..m).map(|j| first + j as f64 * spacing).collect()
}

/// How far inside the safe band's edge (metres) an outermost line is
/// pulled: a line exactly on the edge would be lost to rounding.
pub const SAFE_T_TOL_M: f64 = 1e-3;

/// [`lines`], with the outermost lines pulled in to `[safe_lo + tol,
/// safe_hi - tol]` (where a line's strip stays sprayable) where they would
/// lie outside it, e.g. a span of whole swaths with no headland beside it:
/// the lines in between then spread evenly, a little closer than
/// `spacing`, rather than an edge line being dropped.
pub fn lines_within(
    t_min: f64,
    t_max: f64,
    w: f64,
    spacing: f64,
    (safe_lo, safe_hi): (f64, f64),
    tol: f64,
) -> Vec<f64> {
    let mut l = lines(t_min, t_max, w, spacing);
    let (lo, hi) = (safe_lo + tol, safe_hi - tol);
    let (Some(&first), Some(&last)) = (l.first(), l.last()) else {
        return l;
    };
    if first >= lo && last <= hi {
        return l;
    }
    let (a, b) = (first.max(lo), last.min(hi));
    if b < a {
        return l;
    }
    let m = l.len();
    if m == 1 {
        l[0] = (a + b) / 2.0;
    } else {
        for (j, x) in l.iter_mut().enumerate() {
            *x = a + (b - a) * j as f64 / (m - 1) as f64;
        }
    }
    l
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

/// Slanted swath ends. A piece's strip reaches `D` past where its centre
/// line leaves the inner area at a slanted edge. Flying all of it leaves no
/// gap but overlaps the headland by about `w D`; not flying the last `f D`
/// saves `f D` of spraying and about `w f D (1 - f/4)` of overlap and leaves
/// a gap of `w f² D / 4`. For a given total gap, the same fraction `f` at
/// every end saves the most length, so one `f` is taken per bearing: the
/// largest, up to [`END_TRIM_MAX`], whose gaps total at most [`GAP_BUDGET`]
/// of the inner area.
pub const END_TRIM_MAX: f64 = 0.5;
/// Slanted ends reaching further than this many swath widths (an edge
/// crossed at a shallow angle, below about 7° for this value) are flown in
/// full: trimming them would leave long thin gaps along the edge.
pub const TRIM_REACH_MAX_W: f64 = 4.0;
/// The share of the inner area slanted ends may leave unsprayed (see
/// [`END_TRIM_MAX`]).
pub const GAP_BUDGET: f64 = 0.001;

/// The trimmed fraction `f` for swaths `w` wide over `area_m2` of inner
/// area whose slanted ends reach `sum_d` metres in all (see [`END_TRIM_MAX`]).
pub fn end_trim(area_m2: f64, sum_d: f64, w: f64) -> f64 {
    if sum_d <= 1e-9 || w <= 0.0 {
        return 0.0;
    }
    (4.0 * GAP_BUDGET * area_m2 / (w * sum_d))
        .sqrt()
        .min(END_TRIM_MAX)
}

/// Swath pieces over `inner` (the area the swaths must cover), each kept
/// where its centre line is `lead` deep inside `safe` (where a strip centred
/// on the line stays sprayable), so the flown run `[s0 - lead, s1 + lead]`
/// is safe too. Each piece spans the strip's reach into `inner`, less the
/// fraction [`end_trim`] (at most `trim_max`) of it past where the centre
/// line leaves `inner`.
pub fn pieces(
    inner: &[Vec<Pt>],
    safe: &[Vec<Pt>],
    axes: &Axes,
    w: f64,
    spacing: f64,
    lead: f64,
    trim_max: f64,
) -> Vec<Piece> {
    let (lo, hi) = t_range(inner, axes);
    // (piece, where the centre line leaves the inner area at each end)
    let mut cands: Vec<(Piece, f64, f64)> = Vec::new();
    let mut area = 0.0;
    let lines = lines_within(lo, hi, w, spacing, t_range(safe, axes), SAFE_T_TOL_M);
    for (j, t) in lines.into_iter().enumerate() {
        let probes: Vec<Vec<(f64, f64)>> = [-0.5, -0.25, 0.0, 0.25, 0.5]
            .iter()
            .map(|k| intervals(inner, axes, t + k * w * 0.999))
            .collect();
        area += probes[2].iter().map(|(p, q)| q - p).sum::<f64>() * spacing;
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
            // where the centre line leaves the inner area, as the mean of
            // where the strip's two edges do (exact on a straight edge; no
            // trim where an edge of the strip misses the inner area, e.g.
            // a line along an edge of it)
            let reach = |k: usize| {
                let mut e = (f64::INFINITY, f64::NEG_INFINITY);
                for &(p, q) in &probes[k] {
                    if q > a && p < b {
                        e = (e.0.min(p.max(a)), e.1.max(q.min(b)));
                    }
                }
                e
            };
            let (l, r) = (reach(0), reach(4));
            let (mut c0, mut c1) = ((l.0 + r.0) / 2.0, (l.1 + r.1) / 2.0);
            if !(c0.is_finite() && c1.is_finite() && c0 <= c1) {
                (c0, c1) = (s0, s1);
            }
            cands.push((Piece { line: j, t, s0, s1 }, c0.max(s0), c1.min(s1)));
        }
    }
    // ends that cross their edge at a shallow angle (a reach beyond
    // TRIM_REACH_MAX_W swaths: a line nearly along an edge) are flown in full
    let trimmed = |d: f64| if d <= TRIM_REACH_MAX_W * w { d } else { 0.0 };
    let sum_d: f64 = cands
        .iter()
        .map(|(p, c0, c1)| trimmed(c0 - p.s0) + trimmed(p.s1 - c1))
        .sum();
    let f = end_trim(area, sum_d, w).min(trim_max);
    cands
        .into_iter()
        .map(|(p, c0, c1)| Piece {
            s0: p.s0 + f * trimmed(c0 - p.s0),
            s1: p.s1 - f * trimmed(p.s1 - c1),
            ..p
        })
        .filter(|p| p.s1 - p.s0 > 0.05)
        .collect()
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
    let mut reach = 0.0;
    let mut area = 0.0;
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
            let (d0, d1) = (a - s0, s1 - b);
            len += b - a;
            area += (b - a) * spacing;
            for d in [d0, d1] {
                if d <= TRIM_REACH_MAX_W * w {
                    reach += d;
                } else {
                    len += d;
                }
            }
            ends += 2;
        }
    }
    // as `pieces` flies the slanted ends (the fraction `f` not flown), with
    // the gap that leaves counted as the length that would spray it
    // (f²/4 of the reach), so no bearing wins by leaving ground unsprayed
    let f = end_trim(area, reach, w);
    len += (1.0 - f + f * f / 4.0) * reach;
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

/// The bearings (degrees in [0, 180)) of the `k` directions along which
/// the edges of `rings` are longest in total, longest first: edges grouped
/// by direction to 0.5°, each group's bearing its longest edge's, the ones
/// taken at least 3° apart.
pub fn main_edge_bearings(rings: &[Vec<Pt>], k: usize) -> Vec<f64> {
    // (bin, total length, longest edge's length, its bearing)
    let mut bins: Vec<(i64, f64, f64, f64)> = Vec::new();
    for r in rings {
        for (a, b) in geom::edges(r) {
            let d = geom::sub(b, a);
            let len = d.x.hypot(d.y);
            if len < 1e-9 {
                continue;
            }
            let brg = d.x.atan2(d.y).to_degrees().rem_euclid(180.0);
            let bin = ((brg * 2.0).round() as i64).rem_euclid(360);
            match bins.iter_mut().find(|x| x.0 == bin) {
                Some(x) => {
                    x.1 += len;
                    if len > x.2 {
                        (x.2, x.3) = (len, brg);
                    }
                }
                None => bins.push((bin, len, len, brg)),
            }
        }
    }
    bins.sort_by(|x, y| y.1.total_cmp(&x.1).then(x.0.cmp(&y.0)));
    let mut out: Vec<f64> = Vec::new();
    for (_, _, _, brg) in bins {
        if out.len() == k {
            break;
        }
        let far = out.iter().all(|&o| {
            let d = (o - brg).rem_euclid(180.0);
            d.min(180.0 - d) >= 3.0
        });
        if far {
            out.push(brg);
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
    fn a_whole_number_of_swaths_lays_no_extra_line_for_rounding() {
        // 90 m = 18 swaths of 5 m, a rounding error above it is still 18
        for hi in [90.0, 90.0 + 1e-12, 90.0 + 3e-11] {
            let l = lines(0.0, hi, 5.0, 5.0);
            assert_eq!(l.len(), 18, "{hi}: {l:?}");
            assert!((l[0] - 2.5).abs() < 1e-9);
        }
        assert_eq!(lines(0.0, 90.01, 5.0, 5.0).len(), 19);
    }

    #[test]
    fn slanted_ends_are_trimmed_within_the_gap_budget() {
        use crate::coverage::figures::strip;
        use crate::coverage::region::polygon;
        use geo::{Area as _, BooleanOps, MultiPolygon};
        // a parallelogram whose short sides slant 45° across north-running swaths
        let inner = vec![vec![
            pt(0.0, 0.0),
            pt(100.0, 0.0),
            pt(200.0, 100.0),
            pt(100.0, 100.0),
        ]];
        let axes = Axes::bearing(90.0); // swaths run east
        let (w, safe) = (
            5.0,
            vec![vec![
                pt(-50.0, -50.0),
                pt(300.0, -50.0),
                pt(300.0, 150.0),
                pt(-50.0, 150.0),
            ]],
        );
        let full = pieces(&inner, &safe, &axes, w, w, 0.0, 0.0);
        let cut = pieces(&inner, &safe, &axes, w, w, 0.0, END_TRIM_MAX);
        assert_eq!(full.len(), cut.len());
        let len = |ps: &[Piece]| ps.iter().map(|p| p.s1 - p.s0).sum::<f64>();
        let inner_mp = MultiPolygon::new(vec![polygon(&inner[0])]);
        let uncovered = |ps: &[Piece]| {
            let strips: Vec<MultiPolygon<f64>> = ps
                .iter()
                .map(|p| strip(&[axes.at(p.s0, p.t), axes.at(p.s1, p.t)], w))
                .collect();
            let u = geo::unary_union(strips.iter().flat_map(|m| m.0.iter()));
            inner_mp.difference(&u).unsigned_area()
        };
        // flying every end in full leaves nothing of the inner area uncovered
        assert!(uncovered(&full) < 1.0, "{}", uncovered(&full));
        // trimmed: shorter, and the gap within the budget (10 000 m² inner area)
        let area = inner_mp.unsigned_area();
        let gap = uncovered(&cut);
        assert!(
            gap <= GAP_BUDGET * area * 1.05 + 1.0,
            "gap {gap} m² of {area}"
        );
        assert!(gap > 0.0);
        // each slanted end reaches 2.5 m past the centre line's end here (45°):
        // the budget allows f = sqrt(4 * 0.001 * area / (w * sum_d))
        let ends = 2.0 * full.len() as f64;
        let f = (4.0 * GAP_BUDGET * area / (w * 2.5 * ends))
            .sqrt()
            .min(END_TRIM_MAX);
        let saved = len(&full) - len(&cut);
        assert!(
            (saved - f * 2.5 * ends).abs() < 0.05 * saved,
            "{saved} vs {}",
            f * 2.5 * ends
        );
    }

    #[test]
    fn outer_lines_outside_the_safe_band_are_pulled_in_not_dropped() {
        // 30 m of whole 6 m swaths: lines at 3 .. 27, the safe band 3.15 .. 26.85
        let l = lines_within(0.0, 30.0, 6.0, 6.0, (3.15, 26.85), 0.0);
        assert_eq!(l.len(), 5);
        assert!(
            (l[0] - 3.15).abs() < 1e-12 && (l[4] - 26.85).abs() < 1e-12,
            "{l:?}"
        );
        let gaps: Vec<f64> = l.windows(2).map(|p| p[1] - p[0]).collect();
        assert!(gaps.iter().all(|g| (g - 5.925).abs() < 1e-9), "{gaps:?}");
        // lines already inside the band are left alone
        assert_eq!(
            lines_within(0.0, 30.0, 6.0, 6.0, (0.0, 30.0), 0.0),
            lines(0.0, 30.0, 6.0, 6.0)
        );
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
        let p = pieces(&rings, &rings, &axes, 5.0, 5.0, 0.0, END_TRIM_MAX);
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
