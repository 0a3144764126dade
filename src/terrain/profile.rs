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
