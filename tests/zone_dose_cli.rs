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

/// A field of east-west strips at 50 L/ha (4 m/s from 6 L/min over 5 m)
/// with a wide zone at 60 L/ha (3.33 m/s) and a zone 8 m wide along the
/// strips at 30 L/ha (6.67 m/s, near the 7 m/s top speed): the vehicle
/// cannot reach the thin zone's speed on its 8 m pieces, so `plan` warns
/// that its speed is the cause, naming it and not the wide zone; with a
/// flow curve (the level method) there is no speed change and no warning.
#[test]
fn a_zone_whose_speed_cannot_be_reached_on_its_strips_is_warned_about() {
    let dir = tempdir();
    let scen = |curve: &str| {
        format!(
            r#"{{"name": "thin-zone", "origin": {{"lat": 47.4, "lon": 8.55, "alt": 470.0}}, "frame": "enu",
  "field": {{"boundary": [[0, 0], [200, 0], [200, 100], [0, 100]]}}, "home": [4, 4],
  "vehicle": {{"autopilot": "ardupilot", "altitude": 5.0, "speed": 5.0, "flow_lpm": 6.0, "max_speed": 7.0,
              "pump": {{"method": "servo", "channel": 9, "on_pwm": 1900, "off_pwm": 1100{curve}}}}},
  "area": {{"swath_m": 5.0, "rate_l_ha": 50.0, "headland_passes": 1, "angle_deg": 90,
           "rate_zones": [
             {{"id": "wide", "polygon": [[20, 10], [90, 10], [90, 90], [20, 90]], "rate_l_ha": 60.0}},
             {{"id": "thin", "polygon": [[130, 10], [138, 10], [138, 90], [130, 90]], "rate_l_ha": 30.0}}
           ]}},
  "planner": {{"seed": 1}}}}"#
        )
    };
    let plan = |text: String| {
        let f = dir.path().join("s.json");
        std::fs::write(&f, text).unwrap();
        let out = dir.path().join("m.waypoints");
        ok(run(&["plan", s(&f), "-o", s(&out)]))
    };
    let printed = plan(scen(""));
    let warnings: Vec<&str> = printed
        .lines()
        .filter(|l| l.starts_with("warning: rate zone"))
        .collect();
    assert_eq!(warnings.len(), 1, "{printed}");
    let w = warnings[0];
    assert!(
        w.contains("rate zone thin (30 L/ha at 6.667 m/s, near vehicle.max_speed 7 m/s)"),
        "{w}"
    );
    assert!(w.contains("the speed is the cause"), "{w}");
    let curve = r#", "flow_curve": [[1200, 2.0], [1500, 5.0], [1900, 9.0], [2000, 11.0]]"#;
    let printed = plan(scen(curve));
    assert!(!printed.contains("warning: rate zone"), "{printed}");
}
