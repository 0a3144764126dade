//! The predicted dose per rate zone (issue 18): the shares of each zone's
//! sprayable area that the flown-spray model's application map doses
//! within ±10 % of the zone's own rate, above 1.5× it, or not at all, the
//! area outside every zone last. The cells are the map's ([`dose::DoseMap`]),
//! each in the first zone holding its centre (as `mission::rate::zone_at`),
//! so the zones' cells add up to the map's figures. Pure.

use crate::dose::{self, DoseMap};
use crate::geom;
use crate::scenario::Problem;
use serde::Serialize;

/// The predicted dose in one rate zone, or outside every zone.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct ZoneDose {
    /// The zone's id; `None`: the area outside every zone.
    pub zone: Option<String>,
    /// Its planned rate, L/ha.
    pub rate_l_ha: f64,
    /// Its sprayable area on the map, m².
    pub sprayable_m2: f64,
    pub within_10pct_share: f64,
    pub over_1_5x_share: f64,
    pub none_share: f64,
}

impl ZoneDose {
    /// "dosed within ±10 %: …, above 1.5×: …, not sprayed: …".
    pub fn line(&self) -> String {
        crate::dose::shares_line(
            self.within_10pct_share,
            self.over_1_5x_share,
            self.none_share,
        )
    }
}

/// Per zone of `problem.area.rate_zones` (in their order, then outside
/// every zone) the dose shares of `map`; empty without rate zones.
pub fn zone_dose(problem: &Problem, map: &DoseMap) -> Vec<ZoneDose> {
    let Some(a) = problem.area.as_ref().filter(|a| !a.rate_zones.is_empty()) else {
        return Vec::new();
    };
    let n = a.rate_zones.len();
    let cells = map.l_m2.len();
    let mut owner = vec![n; cells];
    let (nx, ny) = (map.nx, map.ny);
    let index = |v: f64, o: f64, max: usize| -> usize {
        let i = ((v - o) / map.cell_m).floor();
        if i.is_nan() || i < 0.0 {
            0
        } else {
            (i as usize).min(max)
        }
    };
    for (z, rz) in a.rate_zones.iter().enumerate() {
        let (lo_x, hi_x, lo_y, hi_y) = rz.ring.iter().fold(
            (
                f64::INFINITY,
                f64::NEG_INFINITY,
                f64::INFINITY,
                f64::NEG_INFINITY,
            ),
            |b, p| (b.0.min(p.x), b.1.max(p.x), b.2.min(p.y), b.3.max(p.y)),
        );
        let (ix0, ix1) = (index(lo_x, map.x0, nx), index(hi_x, map.x0, nx) + 1);
        let (iy0, iy1) = (index(lo_y, map.y0, ny), index(hi_y, map.y0, ny) + 1);
        for iy in iy0..iy1.min(ny) {
            for ix in ix0..ix1.min(nx) {
                let i = iy * nx + ix;
                if owner[i] == n && geom::point_in_ring(map.centre(i), &rz.ring) {
                    owner[i] = z;
                }
            }
        }
    }
    // per zone: sprayable cells, within, above, none
    let mut count = vec![[0usize; 4]; n + 1];
    for i in 0..cells {
        if !map.sprayable[i] {
            continue;
        }
        let c = &mut count[owner[i]];
        c[0] += 1;
        if map.l_m2[i] <= 0.0 {
            c[3] += 1;
            continue;
        }
        let r = map.ratio(i);
        if (r - 1.0).abs() <= dose::WITHIN {
            c[1] += 1;
        } else if r > dose::OVER {
            c[2] += 1;
        }
    }
    let cell_m2 = map.cell_m * map.cell_m;
    count
        .iter()
        .enumerate()
        .map(|(z, c)| {
            let share = |k: usize| {
                if c[0] > 0 {
                    k as f64 / c[0] as f64
                } else {
                    0.0
                }
            };
            ZoneDose {
                zone: a.rate_zones.get(z).map(|rz| rz.id.clone()),
                rate_l_ha: a.rate_zones.get(z).map_or(a.rate_l_ha, |rz| rz.rate_l_ha),
                sprayable_m2: c[0] as f64 * cell_m2,
                within_10pct_share: share(c[1]),
                over_1_5x_share: share(c[2]),
                none_share: share(c[3]),
            }
        })
        .collect()
}
