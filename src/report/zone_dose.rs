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

/// A rate zone flown at its own speed (the speed method) and dosed within
/// ±10 % on this much less of it than the rest of the area is warned about.
pub const SPEED_WARN_GAP: f64 = 0.2;

/// With the speed method (a constant-flow pump or the sprayer), a line per
/// rate whose zones' within-±10 % share (area-weighted over them) lies
/// [`SPEED_WARN_GAP`] or more below the rest of the area's and whose speed
/// differs from the area's: the vehicle spends its pieces of strip in the zone changing
/// speed (the jerk-limited change as `scurve::change_m` gives it, against
/// the pieces' mean length), so the speed is the cause. Empty otherwise.
pub fn speed_warnings(
    problem: &Problem,
    cov: &crate::coverage::Coverage,
    doses: &[ZoneDose],
) -> Vec<String> {
    use crate::mission::rate;
    let Some(a) = problem.area.as_ref().filter(|a| !a.rate_zones.is_empty()) else {
        return Vec::new();
    };
    if rate::method(problem) != rate::Method::Speed || doses.len() != a.rate_zones.len() + 1 {
        return Vec::new();
    }
    let n = a.rate_zones.len();
    let mut pieces = vec![(0usize, 0.0f64); n + 1];
    for s in cov.stretches.iter().filter(|s| s.spray) {
        for p in rate::split(a, &s.path) {
            let e = &mut pieces[p.zone.unwrap_or(n)];
            e.0 += 1;
            e.1 += p.s1 - p.s0;
        }
    }
    let v = &problem.vehicle;
    let v0 = cov.spray_speed;
    let total: f64 = doses.iter().map(|d| d.sprayable_m2).sum();
    let within: f64 = doses
        .iter()
        .map(|d| d.within_10pct_share * d.sprayable_m2)
        .sum();
    // the zones of one rate fly one speed: one line for them all
    let mut rates: Vec<f64> = a.rate_zones.iter().map(|z| z.rate_l_ha).collect();
    rates.sort_by(f64::total_cmp);
    rates.dedup();
    let mut out = vec![];
    for rate in rates {
        let of: Vec<usize> = (0..n)
            .filter(|&k| a.rate_zones[k].rate_l_ha == rate && doses[k].sprayable_m2 > 0.0)
            .collect();
        let m2: f64 = of.iter().map(|&k| doses[k].sprayable_m2).sum();
        let count: usize = of.iter().map(|&k| pieces[k].0).sum();
        let metres: f64 = of.iter().map(|&k| pieces[k].1).sum();
        let rest_m2 = total - m2;
        if of.is_empty() || m2 <= 0.0 || rest_m2 <= 0.0 || count == 0 {
            continue;
        }
        let share = of
            .iter()
            .map(|&k| doses[k].within_10pct_share * doses[k].sprayable_m2)
            .sum::<f64>()
            / m2;
        let rest = (within - share * m2) / rest_m2;
        let vk = rate::speed_of(problem, cov, Some(of[0]));
        if share > rest - SPEED_WARN_GAP || (vk - v0).abs() <= 0.05 * v0 {
            continue;
        }
        let lim = crate::scurve::Limits {
            speed: v0.max(vk),
            accel: v.kinematics.accel,
            jerk: v.kinematics.jerk,
            jerk_time: crate::scurve::jerk_time_s(v.autopilot),
        };
        let change = crate::scurve::change_m(v0, vk, &lim);
        let top = if vk >= 0.9 * v.max_speed {
            format!(", near vehicle.max_speed {} m/s", v.max_speed)
        } else {
            String::new()
        };
        let name = match of.as_slice() {
            [k] => format!("rate zone {}", a.rate_zones[*k].id),
            [k, more @ ..] => format!(
                "the {} rate zones {}, ... ({} more)",
                of.len(),
                a.rate_zones[*k].id,
                more.len()
            ),
            [] => continue,
        };
        out.push(format!(
            "{name} ({rate} L/ha at {vk:.3} m/s{top}) dosed within ±10 % on {:.1} % of {}, the rest of the area on {:.1} %: the speed is the cause: from the area's {v0:.3} m/s the change takes {change:.1} m, and the {count} pieces of strip in {} average {:.1} m (a pump level from vehicle.pump.flow_curve sets the rate without a speed change)",
            100.0 * share,
            if of.len() == 1 { "it" } else { "them" },
            100.0 * rest,
            if of.len() == 1 { "it" } else { "them" },
            metres / count as f64
        ));
    }
    out
}
