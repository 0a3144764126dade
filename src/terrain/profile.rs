//! The fewest waypoints that keep straight 3D lines at a height over a
//! ground profile (pure).
//!
//! A leg is sampled along its length (`d`, metres) with the height it must
//! hold there (`h`: ground + spray height). A waypoint sits on the profile
//! (at `h`); between two waypoints the vehicle flies the straight line. The
//! line from sample `i` to `j` holds the band at every sample between when
//! its slope lies in the intersection of the slopes each sample allows:
//! `[(h_k - tol - h_i) / (d_k - d_i), (h_k + tol - h_i) / (d_k - d_i)]`
//! (a spraying leg: within `tol` both ways) or only the lower bound (a
//! transit: never lower than `h - tol`, higher is allowed). Growing `j` the
//! window only narrows, so every line from `i` is tested in one pass, and a
//! shortest path over the feasible lines is the fewest waypoints.

/// What a leg must hold.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Band {
    /// Pump on: within the tolerance above and below.
    Spray,
    /// Pump off: never lower than the height minus the tolerance.
    Transit,
}

/// Indices of the interior samples (strictly between 0 and `d.len() - 1`,
/// ascending) where waypoints are needed so that the straight lines between
/// them hold `h` within `tol` by `band`; the fewest such, the earliest
/// among equals. `d` must ascend; `d.len() >= 2`.
pub fn fewest_waypoints(d: &[f64], h: &[f64], tol: f64, band: Band) -> Vec<usize> {
    let n = d.len().min(h.len());
    if n <= 2 {
        return Vec::new();
    }
    // hops[j]: fewest lines from 0 to j; prev[j]: the waypoint before j
    let mut hops = vec![usize::MAX; n];
    let mut prev = vec![0usize; n];
    hops[0] = 0;
    for i in 0..n - 1 {
        if hops[i] == usize::MAX {
            continue;
        }
        let (mut lo, mut hi) = (f64::NEG_INFINITY, f64::INFINITY);
        for j in i + 1..n {
            let run = d[j] - d[i];
            if run <= 0.0 {
                break;
            }
            let s = (h[j] - h[i]) / run;
            // a hair of slack for rounding
            let eps = 1e-12 * (1.0 + s.abs());
            if s >= lo - eps && s <= hi + eps && hops[i] + 1 < hops[j] {
                hops[j] = hops[i] + 1;
                prev[j] = i;
            }
            lo = lo.max((h[j] - tol - h[i]) / run);
            if band == Band::Spray {
                hi = hi.min((h[j] + tol - h[i]) / run);
            }
            if lo > hi {
                break;
            }
        }
    }
    let mut out = Vec::new();
    let mut j = n - 1;
    while j != 0 {
        j = prev[j];
        if j != 0 {
            out.push(j);
        }
    }
    out.reverse();
    out
}

/// How [`blend_corners`] checks a rounded corner.
pub struct Blend<'a> {
    /// The waypoint radius: the blend starts this far before a bend (at
    /// most half the leg) and ends this far after it.
    pub r: f64,
    /// The band a corner must hold (the spray height ± `tol`, or not lower
    /// than `tol` under it by `band`).
    pub tol: f64,
    pub band: Band,
    /// The height to hold at a distance along the leg, between samples too
    /// (None where the DEM has none: a corner there is not held).
    pub h_at: &'a dyn Fn(f64) -> Option<f64>,
    /// The spacing a chord is checked at, metres.
    pub fine: f64,
}

impl Blend<'_> {
    /// The rounded corner at a knot as the 3D walk models it: the chord
    /// from `a` before the knot to `b` after it (`a`, `b` = the waypoint
    /// radius, at most half the line either side), on the lines into and
    /// out of it. Whether that chord holds the band every `fine` metres.
    fn holds(&self, k: [(f64, f64); 3]) -> bool {
        let [(di, zi), (dj, zj), (dk, zk)] = k;
        let (a, b) = (self.r.min((dj - di) / 2.0), self.r.min((dk - dj) / 2.0));
        if a <= 0.0 || b <= 0.0 {
            return true;
        }
        let z_in = zj - (zj - zi) * a / (dj - di);
        let z_out = zj + (zk - zj) * b / (dk - dj);
        let n = (((a + b) / self.fine.max(1e-3)).ceil() as usize).max(1);
        (0..=n).all(|m| {
            let t = m as f64 / n as f64;
            let z = z_in + (z_out - z_in) * t;
            (self.h_at)(dj - a + (a + b) * t).is_some_and(|hk| {
                z >= hk - self.tol - 1e-9
                    && (self.band == Band::Transit || z <= hk + self.tol + 1e-9)
            })
        })
    }
}

/// A waypoint of a leg's lines.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Knot {
    /// On the profile, at sample `k` (a [`fewest_waypoints`] index).
    Sample(usize),
    /// Added on a line: distance along the leg, height.
    On(f64, f64),
}

/// The knots of a leg's lines (`knots`: interior sample indices, as
/// [`fewest_waypoints`] gives them), with a waypoint added on each line
/// either side of a knot whose rounded corner ([`Blend::holds`]) would
/// leave the band: close enough that the corner holds it (a near-vertical
/// step of the ground, where the lines bend sharply). The added waypoints
/// lie on the lines already planned, so the path between knots is
/// unchanged; they only shorten the blend at the bend. A knot no spacing
/// down to [`MIN_BLEND_M`] mends is left as it is (the walk then names it).
pub fn blend_corners(d: &[f64], h: &[f64], knots: &[usize], blend: &Blend) -> Vec<Knot> {
    let n = d.len().min(h.len());
    let mut all: Vec<(f64, f64)> = Vec::with_capacity(knots.len() + 2);
    all.push((d[0], h[0]));
    all.extend(knots.iter().map(|&k| (d[k], h[k])));
    all.push((d[n - 1], h[n - 1]));
    let on =
        |p: (f64, f64), q: (f64, f64), x: f64| (x, p.1 + (q.1 - p.1) * (x - p.0) / (q.0 - p.0));
    let mut out = Vec::with_capacity(knots.len());
    for (w, &k) in all.windows(3).zip(knots) {
        let (i, j, l) = (w[0], w[1], w[2]);
        let sample = Knot::Sample(k);
        if blend.r <= 0.0 || blend.holds([i, j, l]) {
            out.push(sample);
            continue;
        }
        // the widest spacing that holds the corner, halving from the radius
        let mut e = 2.0 * blend.r;
        let mut mended = None;
        while e >= MIN_BLEND_M {
            let before = j.0 - e.min((j.0 - i.0) / 2.0);
            let after = j.0 + e.min((l.0 - j.0) / 2.0);
            let (pb, pa) = (on(i, j, before), on(j, l, after));
            if blend.holds([pb, j, pa]) {
                mended = Some((pb, pa));
                break;
            }
            e /= 2.0;
        }
        match mended {
            Some((pb, pa)) => out.extend([Knot::On(pb.0, pb.1), sample, Knot::On(pa.0, pa.1)]),
            None => out.push(sample),
        }
    }
    out
}

/// The closest a waypoint is added beside a sharp bend, metres (the walk
/// counts a waypoint a corner from 0.1 m).
pub const MIN_BLEND_M: f64 = 0.2;

/// Whether the straight lines through `waypoints` (interior sample
/// indices, with both ends added) hold `h` within `tol` by `band`.
pub fn holds(d: &[f64], h: &[f64], waypoints: &[usize], tol: f64, band: Band) -> bool {
    let n = d.len().min(h.len());
    let mut knots = vec![0];
    knots.extend_from_slice(waypoints);
    knots.push(n - 1);
    knots.windows(2).all(|w| {
        let (i, j) = (w[0], w[1]);
        (i + 1..j).all(|k| {
            let z = h[i] + (h[j] - h[i]) * (d[k] - d[i]) / (d[j] - d[i]);
            z >= h[k] - tol - 1e-9 && (band == Band::Transit || z <= h[k] + tol + 1e-9)
        })
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn hill(n: usize, step: f64) -> (Vec<f64>, Vec<f64>) {
        let d: Vec<f64> = (0..n).map(|i| i as f64 * step).collect();
        let h = d
            .iter()
            .map(|x| 5.0 + 8.0 * (-((x - 120.0) / 25.0).powi(2)).exp() + 0.01 * x)
            .collect();
        (d, h)
    }

    #[test]
    fn a_plane_needs_no_waypoint_and_a_hill_needs_a_few() {
        let d: Vec<f64> = (0..101).map(|i| i as f64).collect();
        let h: Vec<f64> = d.iter().map(|x| 3.0 + 0.05 * x).collect();
        assert!(fewest_waypoints(&d, &h, 0.3, Band::Spray).is_empty());
        let (d, h) = hill(301, 1.0);
        let w = fewest_waypoints(&d, &h, 0.3, Band::Spray);
        assert!(holds(&d, &h, &w, 0.3, Band::Spray));
        assert!(!w.is_empty() && w.len() < 20, "{w:?}");
        // a transit may fly over the valleys: never more waypoints
        let t = fewest_waypoints(&d, &h, 0.3, Band::Transit);
        assert!(holds(&d, &h, &t, 0.3, Band::Transit));
        assert!(t.len() <= w.len(), "{t:?} vs {w:?}");
        // and a spraying band is not held by the transit's points
        assert!(!holds(&d, &h, &t, 0.3, Band::Spray));
    }

    #[test]
    fn fewest_is_the_fewest_by_brute_force() {
        // every subset of the interior of a 13-sample bumpy profile
        let d: Vec<f64> = (0..13).map(|i| i as f64 * 2.0).collect();
        let h: Vec<f64> = d
            .iter()
            .map(|x| 4.0 + (x * 0.7).sin() * 1.5 + 0.1 * x)
            .collect();
        for band in [Band::Spray, Band::Transit] {
            for tol in [0.1, 0.3, 0.8] {
                let w = fewest_waypoints(&d, &h, tol, band);
                assert!(holds(&d, &h, &w, tol, band));
                let mut best = usize::MAX;
                for mask in 0u32..(1 << 11) {
                    let pts: Vec<usize> = (1..12).filter(|k| mask >> (k - 1) & 1 == 1).collect();
                    if pts.len() < best && holds(&d, &h, &pts, tol, band) {
                        best = pts.len();
                    }
                }
                assert_eq!(w.len(), best, "{band:?} tol {tol}");
            }
        }
    }

    #[test]
    fn a_sharp_bend_gets_waypoints_beside_it_on_the_lines_planned() {
        // a 2.5 m step over 2 m, sampled every 0.5 m
        let d: Vec<f64> = (0..201).map(|i| i as f64 * 0.5).collect();
        let ground = |x: f64| 6.0 + (x - 50.0).clamp(0.0, 2.0) * 1.25;
        let h: Vec<f64> = d.iter().map(|x| ground(*x)).collect();
        let knots = fewest_waypoints(&d, &h, 0.24, Band::Spray);
        assert_eq!(knots.len(), 2, "{knots:?}");
        let h_at = |x: f64| Some(ground(x));
        let blend = |r: f64| Blend {
            r,
            tol: 0.24,
            band: Band::Spray,
            h_at: &h_at,
            fine: 0.05,
        };
        // no radius: the knots as they are
        let plain = blend_corners(&d, &h, &knots, &blend(0.0));
        assert_eq!(
            plain,
            knots.iter().map(|&k| Knot::Sample(k)).collect::<Vec<_>>()
        );
        // a 1.5 m radius: the corner chords at both bends leave the band, so
        // each bend gets a waypoint either side
        let b = blend(1.5);
        let all: Vec<(f64, f64)> = (std::iter::once((0.0, h[0])))
            .chain(knots.iter().map(|&k| (d[k], h[k])))
            .chain(std::iter::once((100.0, h[200])))
            .collect();
        assert!(all.windows(3).all(|w| !b.holds([w[0], w[1], w[2]])));
        let mended = blend_corners(&d, &h, &knots, &b);
        assert_eq!(mended.len(), 6, "{mended:?}");
        let pts: Vec<(f64, f64)> = std::iter::once((0.0, h[0]))
            .chain(mended.iter().map(|k| match *k {
                Knot::Sample(k) => (d[k], h[k]),
                Knot::On(x, z) => (x, z),
            }))
            .chain(std::iter::once((100.0, h[200])))
            .collect();
        // every corner now holds, and the added points lie on the lines
        // between the knots planned (the path is the same)
        assert!(pts.windows(3).all(|w| b.holds([w[0], w[1], w[2]])));
        for (k, m) in mended.iter().enumerate() {
            if let Knot::On(x, z) = *m {
                let (p, q) = (pts[k], pts[k + 2]);
                let on = p.1 + (q.1 - p.1) * (x - p.0) / (q.0 - p.0);
                assert!((on - z).abs() < 1e-9, "{m:?}");
            }
        }
    }

    #[test]
    fn fewer_than_uniform_spacing_for_the_same_tolerance() {
        // a long gentle slope with one hill: uniform spacing must be as
        // dense everywhere as the hill needs
        let (d, h) = hill(601, 0.5);
        let w = fewest_waypoints(&d, &h, 0.3, Band::Spray);
        // the widest uniform spacing (in samples) that holds the band
        let uniform = (1..600)
            .rev()
            .map(|every| {
                let pts: Vec<usize> = (1..600).filter(|k| k % every == 0).collect();
                pts
            })
            .find(|pts| holds(&d, &h, pts, 0.3, Band::Spray))
            .unwrap();
        assert!(
            w.len() * 3 <= uniform.len(),
            "fewest {} vs uniform {}",
            w.len(),
            uniform.len()
        );
    }
}
