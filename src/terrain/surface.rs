//! The ground (3D surface) area of a region over a DEM (pure): on slopes
//! the ground is larger than its map (horizontal) area, by `√(1 + |∇z|²)`
//! at each place.

use super::Dem;
use crate::geodesy::LocalFrame;
use crate::scenario::model::Pt;

/// The ratio of the ground area to the map area of the region `inside`
/// tells (within the box `lo`..`hi`, local ENU metres), over the DEM:
/// the mean of `√(1 + zx² + zy²)` on a grid of one DEM cell (at least 1 m),
/// the slopes by central differences across the cell on the DEM's bilinear
/// surface. Places without DEM data are left out; None when the DEM has
/// none of the region.
pub fn ground_ratio(
    dem: &Dem,
    frame: &LocalFrame,
    inside: &dyn Fn(Pt) -> bool,
    lo: Pt,
    hi: Pt,
) -> Option<f64> {
    let step = dem.resolution_m(frame.origin().lat).max(1.0);
    let half = step / 2.0;
    let z = |p: Pt| {
        let (lat, lon) = frame.pt_to_latlon(p);
        dem.elevation(lat, lon)
    };
    let nx = (((hi.x - lo.x) / step).ceil().max(0.0)) as usize;
    let ny = (((hi.y - lo.y) / step).ceil().max(0.0)) as usize;
    let (mut sum, mut n) = (0.0, 0usize);
    for j in 0..ny {
        for i in 0..nx {
            let c = Pt {
                x: lo.x + (i as f64 + 0.5) * step,
                y: lo.y + (j as f64 + 0.5) * step,
            };
            if !inside(c) {
                continue;
            }
            let at = |dx: f64, dy: f64| {
                z(Pt {
                    x: c.x + dx,
                    y: c.y + dy,
                })
            };
            let (Some(e), Some(w), Some(nn), Some(s)) =
                (at(half, 0.0), at(-half, 0.0), at(0.0, half), at(0.0, -half))
            else {
                continue;
            };
            let (zx, zy) = ((e - w) / step, (nn - s) / step);
            sum += (1.0 + zx * zx + zy * zy).sqrt();
            n += 1;
        }
    }
    (n > 0).then(|| sum / n as f64)
}
