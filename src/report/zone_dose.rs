//! The predicted dose per rate zone (issue 18): the shares of each zone's
//! sprayable area that the flown-spray model's application map doses
//! within ±10 % of the zone's own rate, above 1.5× it, or not at all, the
//! area outside every zone last. The cells are the map's ([`dose::DoseMap`]),
//! each in the first zone holding its centre (as `mission::rate::zone_at`),
//! so the zones' cells add up to the map's figures. Pure.

use crate::dose::DoseMap;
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
    let computed;
    let owner = if map.cell_zone.len() == map.l_m2.len() {
        &map.cell_zone
    } else {
        computed = map.zones_of_cells(a);
        &computed
    };
    map.figures_by(n + 1, |i| owner[i])
        .iter()
        .enumerate()
        .map(|(z, f)| ZoneDose {
            zone: a.rate_zones.get(z).map(|rz| rz.id.clone()),
            rate_l_ha: a.rate_zones.get(z).map_or(a.rate_l_ha, |rz| rz.rate_l_ha),
            sprayable_m2: f.sprayable_m2,
            within_10pct_share: f.within_10pct_share,
            over_1_5x_share: f.over_1_5x_share,
            none_share: f.none_share,
        })
        .collect()
}
