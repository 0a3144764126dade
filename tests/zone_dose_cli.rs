//! The predicted dose per rate zone (issue 18): `plan` on the
//! variable-rate example gives each zone's planned rate and the shares of
//! its sprayable area the flown-spray model doses within ±10 % of that
//! rate, above 1.5× it and not at all, in the report JSON and in the
//! summary; the zones' shares add up to the whole area's.

use serde_json::Value;
mod common;
use common::*;

fn planned(pump: Option<&str>) -> (Value, String) {
    let dir = tempdir();
    let report = dir.path().join("r.json");
    let scen = repo("missions/vr-field.json");
    let out = dir.path().join("vr.waypoints");
    let mut args = vec!["plan", s(&scen), "-o", s(&out), "--report", s(&report)];
    if let Some(p) = pump {
        args.extend(["--pump", p]);
    }
    let printed = ok(run(&args));
    let r: Value = serde_json::from_str(&std::fs::read_to_string(&report).unwrap()).unwrap();
    (r, printed)
}

#[test]
fn each_rate_zone_gets_its_predicted_dose_shares() {
    for pump in [None, Some("relay")] {
        let (r, printed) = planned(pump);
        let zones = r["area"]["rate_zones"].as_array().unwrap();
        assert_eq!(zones.len(), 3, "two zones and the area outside them");
        let whole = &r["dose"];
        let total: f64 = zones
            .iter()
            .map(|z| z["dose_sprayable_m2"].as_f64().unwrap())
            .sum();
        assert!(
            (total - whole["sprayable_m2"].as_f64().unwrap()).abs() < 1.0,
            "{pump:?}: the zones' {total} m² are the sprayable area"
        );
        for key in [
            "dose_within_10pct_share",
            "dose_over_1_5x_share",
            "dose_none_share",
        ] {
            // area-weighted, the zones' shares are the whole area's
            let sum: f64 = zones
                .iter()
                .map(|z| z[key].as_f64().unwrap() * z["dose_sprayable_m2"].as_f64().unwrap())
                .sum::<f64>()
                / total;
            assert!(
                (sum - whole[key].as_f64().unwrap()).abs() < 0.002,
                "{pump:?} {key}: zones {sum}, whole {}",
                whole[key]
            );
        }
        for z in zones {
            let within = z["dose_within_10pct_share"].as_f64().unwrap();
            // measured against the zone's own rate: most of each zone is
            // dosed at it (at the area's 50 L/ha, 80 and 30 L/ha would not be)
            assert!(
                within > 0.5,
                "{pump:?} zone {} at {} L/ha: {within} within ±10 %",
                z["zone"],
                z["rate_l_ha"]
            );
            let name = z["zone"].as_str().unwrap_or("(outside every zone)");
            let line = printed
                .lines()
                .find(|l| l.starts_with(&format!("rate zone {name}:")))
                .unwrap_or_else(|| panic!("no line for {name} in:\n{printed}"));
            // the printed figure is the report's (which keeps 3 decimals of
            // the share) to the printed tenth of a point
            let printed_within: f64 = line
                .split("as flown dosed within ±10 %: ")
                .nth(1)
                .and_then(|r| r.split(' ').next())
                .and_then(|v| v.parse().ok())
                .unwrap_or_else(|| panic!("no dose in {line}"));
            assert!(
                (printed_within - 100.0 * within).abs() <= 0.1 + 1e-9,
                "{line}: the report says {within}"
            );
        }
    }
}
