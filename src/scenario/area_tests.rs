//! The `area` object: what a user sees for good and bad area jobs.

use super::*;
use serde_json::{json, Value};

/// A 200 x 100 m field sprayed whole, with a pond; no spray points.
fn area_base() -> Value {
    json!({
      "name": "area",
      "origin": {"lat": 47.397742, "lon": 8.545594, "alt": 488.0},
      "frame": "enu",
      "field": {"boundary": [[0, 0], [200, 0], [200, 100], [0, 100]]},
      "home": [3, 3],
      "vehicle": {"autopilot": "ardupilot", "altitude": 5.0, "speed": 5.0, "flow_lpm": 6.0,
                  "pump": {"method": "servo", "channel": 9, "on_pwm": 1900, "off_pwm": 1100}},
      "area": {"swath_m": 5.0, "rate_l_ha": 50.0,
               "no_spray": [{"id": "pond", "polygon": [[50, 40], [90, 40], [90, 65], [50, 65]]}]}
    })
}

/// `v` with the value at JSON pointer `ptr` set (its parent must exist).
fn set(mut v: Value, ptr: &str, new: Value) -> Value {
    let (parent, key) = ptr.rsplit_once('/').expect("pointer");
    match v.pointer_mut(parent).expect("parent") {
        Value::Object(m) => {
            m.insert(key.to_string(), new);
        }
        Value::Array(a) => a[key.parse::<usize>().expect("index")] = new,
        _ => panic!("bad pointer {ptr}"),
    }
    v
}

fn remove(mut v: Value, parent: &str, key: &str) -> Value {
    v.pointer_mut(parent)
        .and_then(Value::as_object_mut)
        .expect("object")
        .remove(key);
    v
}

fn parse_json(v: &Value) -> Result<Problem, ScenarioError> {
    parse(&v.to_string(), SourceKind::Json, &Overrides::default())
}

fn check(v: Value, expect: &str) {
    match parse_json(&v) {
        Ok(_) => panic!("expected an error containing {expect:?}, got Ok"),
        Err(e) => {
            let msg = e.to_string();
            assert!(msg.contains(expect), "expected {expect:?} in {msg:?}");
            assert!(!msg.contains('\n'), "not one line: {msg:?}");
        }
    }
}

#[test]
fn an_area_without_spray_points_parses_with_its_defaults() {
    let p = parse_json(&area_base()).unwrap();
    assert!(p.spray_points.is_empty());
    let a = p.area.expect("area");
    assert_eq!(a.swath_m, 5.0);
    assert_eq!(a.rate_l_ha, 50.0);
    assert_eq!(a.headland_passes, 1);
    assert_eq!(a.angle_deg, None);
    assert_eq!(a.overlap, 0.0);
    assert_eq!(a.no_spray.len(), 1);
    assert_eq!(a.no_spray[0].id, "pond");
    // 6 L/min over 5 m at 50 L/ha: 6 / (50 * 5) * 10000 / 60 = 4 m/s
    assert!((a.spray_speed - 4.0).abs() < 1e-12);
    assert_eq!(p.vehicle.flow_lpm, Some(6.0));
    assert_eq!(p.vehicle.max_speed, 10.0);
}

#[test]
fn angle_is_a_bearing_or_auto_and_a_line_equals_its_reverse() {
    let p = parse_json(&set(area_base(), "/area/angle_deg", json!(200))).unwrap();
    assert_eq!(p.area.unwrap().angle_deg, Some(20.0));
    let p = parse_json(&set(area_base(), "/area/angle_deg", json!("auto"))).unwrap();
    assert_eq!(p.area.unwrap().angle_deg, None);
    let p = parse_json(&set(area_base(), "/area/angle_deg", json!(-30.5))).unwrap();
    assert_eq!(p.area.unwrap().angle_deg, Some(149.5));
}

#[test]
fn spots_and_an_area_may_come_together() {
    let v = set(
        area_base(),
        "/spray_points",
        json!([{"id": "P1", "at": [150, 50]}]),
    );
    let p = parse_json(&v).unwrap();
    assert_eq!(p.spray_points.len(), 1);
    assert!(p.area.is_some());
}

#[test]
fn neither_spots_nor_an_area_is_an_error() {
    check(remove(area_base(), "", "area"), "no spray points");
}

#[test]
fn bad_area_values_name_their_key() {
    let b = area_base;
    check(
        set(b(), "/area/swath_m", json!(0)),
        "area.swath_m must be > 0",
    );
    check(
        set(b(), "/area/swath_m", json!(-2)),
        "area.swath_m must be > 0",
    );
    check(
        set(b(), "/area/rate_l_ha", json!(0)),
        "area.rate_l_ha must be > 0",
    );
    check(
        set(b(), "/area/headland_passes", json!(-1)),
        "area.headland_passes must be within 0..=20",
    );
    check(
        set(b(), "/area/headland_passes", json!(1.5)),
        "area.headland_passes",
    );
    check(
        set(b(), "/area/overlap", json!(0.6)),
        "area.overlap must be a fraction of the swath within 0..=0.5",
    );
    check(
        set(b(), "/area/overlap", json!(-0.1)),
        "area.overlap must be >= 0",
    );
    check(
        set(b(), "/area/angle_deg", json!("north")),
        "area.angle_deg must be a bearing in degrees or \"auto\"",
    );
    check(set(b(), "/area/angle_deg", json!(1000)), "area.angle_deg");
    check(set(b(), "/area/angle_deg", json!(true)), "area.angle_deg");
    check(set(b(), "/area/swath_m", json!("5")), "area.swath_m");
    check(
        remove(b(), "/area", "swath_m"),
        "missing key `area.swath_m`",
    );
    check(
        remove(b(), "/area", "rate_l_ha"),
        "missing key `area.rate_l_ha`",
    );
    check(
        set(b(), "/area/no_spray/0/colour", json!("red")),
        "unknown key `colour` in area.no_spray[0]",
    );
    check(
        set(b(), "/area/swathe_m", json!(5)),
        "unknown key `swathe_m` in area",
    );
    check(
        set(b(), "/vehicle/flow_lpm", json!(-1)),
        "vehicle.flow_lpm must be > 0",
    );
    check(
        set(b(), "/vehicle/max_speed", json!(0)),
        "vehicle.max_speed must be > 0",
    );
}

#[test]
fn non_finite_area_numbers_are_refused_in_toml() {
    let text = r#"
name = "a"
frame = "enu"
home = [3, 3]
[origin]
lat = 47.0
lon = 8.0
[field]
boundary = [[0, 0], [200, 0], [200, 100], [0, 100]]
[vehicle]
autopilot = "ardupilot"
altitude = 5.0
speed = 5.0
flow_lpm = 6.0
pump = {method = "sprayer"}
[area]
swath_m = nan
rate_l_ha = 50.0
"#;
    let e = parse(text, SourceKind::Toml, &Overrides::default()).unwrap_err();
    assert_eq!(
        e.to_string(),
        "area.swath_m must be a finite number, got NaN"
    );
}

#[test]
fn the_rate_needs_the_flow_and_a_speed_the_vehicle_can_fly() {
    check(
        remove(area_base(), "/vehicle", "flow_lpm"),
        "area.rate_l_ha needs vehicle.flow_lpm",
    );
    // 6 L/min, 5 m, 5 L/ha: 40 m/s
    check(
        set(area_base(), "/area/rate_l_ha", json!(5.0)),
        "needs a spraying speed of 40.000 m/s, outside 0.5..=10 m/s (vehicle.max_speed)",
    );
    // 6 L/min, 5 m, 500 L/ha: 0.4 m/s
    check(
        set(area_base(), "/area/rate_l_ha", json!(500.0)),
        "needs a spraying speed of 0.400 m/s",
    );
    // a faster vehicle may fly it
    let v = set(area_base(), "/area/rate_l_ha", json!(5.0));
    let v = set(v, "/vehicle/max_speed", json!(40.0));
    assert!((parse_json(&v).unwrap().area.unwrap().spray_speed - 40.0).abs() < 1e-9);
}

#[test]
fn no_spray_zones_must_be_inside_the_field_simple_and_unique() {
    check(
        set(
            area_base(),
            "/area/no_spray/0/polygon",
            json!([[190, 40], [230, 40], [230, 65], [190, 65]]),
        ),
        "area.no_spray[0] (pond): polygon[1] lies outside the field",
    );
    check(
        set(
            area_base(),
            "/area/no_spray/0/polygon",
            json!([[50, 40], [90, 65], [90, 40], [50, 65]]),
        ),
        "area.no_spray[0] (pond): polygon is not a simple polygon",
    );
    let two = set(
        area_base(),
        "/area/no_spray",
        json!([
            {"id": "pond", "polygon": [[50, 40], [90, 40], [90, 65], [50, 65]]},
            {"id": "pond", "polygon": [[120, 40], [130, 40], [130, 65]]}
        ]),
    );
    check(two, "duplicate id `pond` (area.no_spray[1] (pond))");
    // a zone on the border (a water buffer along an edge) is inside
    let edge = set(
        area_base(),
        "/area/no_spray/0/polygon",
        json!([[0, 0], [200, 0], [200, 8], [0, 8]]),
    );
    assert!(parse_json(&edge).is_ok());
    // a zone whose edge cuts across a concave field's notch leaves the field
    let l = set(
        area_base(),
        "/field/boundary",
        json!([[0, 0], [200, 0], [200, 100], [100, 100], [100, 50], [0, 50]]),
    );
    let l = set(
        l,
        "/area/no_spray/0/polygon",
        json!([[90, 45], [105, 70], [110, 45]]),
    );
    check(l, "area.no_spray[0] (pond): polygon edge");
}

/// `area_base` with two rate zones (issue 18).
fn zoned() -> Value {
    set(
        area_base(),
        "/area/rate_zones",
        json!([
            {"id": "wet", "polygon": [[10, 10], [40, 10], [40, 90], [10, 90]], "rate_l_ha": 80.0},
            {"polygon": [[120, 10], [190, 10], [190, 90], [120, 90]], "rate_l_ha": 30.0}
        ]),
    )
}

#[test]
fn rate_zones_parse_with_their_rates_and_ids() {
    let p = parse_json(&zoned()).unwrap();
    let a = p.area.unwrap();
    assert_eq!(a.rate_zones.len(), 2);
    assert_eq!(a.rate_zones[0].id, "wet");
    assert_eq!(a.rate_zones[1].id, "zone-2");
    assert_eq!(a.rate_zones[1].rate_l_ha, 30.0);
    // counter-clockwise like every ring
    assert!(crate::geom::signed_area2(&a.rate_zones[0].ring) > 0.0);
    // zones sharing a border only touch
    let touching = set(
        zoned(),
        "/area/rate_zones/1/polygon",
        json!([[40, 10], [80, 10], [80, 90], [40, 90]]),
    );
    assert!(parse_json(&touching).is_ok());
}

#[test]
fn bad_rate_zones_get_one_line_naming_the_zone() {
    check(
        set(
            zoned(),
            "/area/rate_zones/1/polygon",
            json!([[30, 20], [80, 20], [80, 60], [30, 60]]),
        ),
        "area.rate_zones[1] (zone-2) overlaps area.rate_zones[0] (wet) by 400.00 m²",
    );
    check(
        set(
            zoned(),
            "/area/rate_zones/0/polygon",
            json!([[10, 10], [240, 10], [240, 90], [10, 90]]),
        ),
        "area.rate_zones[0] (wet): polygon[1] lies outside the field (40.00 m beyond its boundary): a rate zone must be inside the field",
    );
    check(
        set(zoned(), "/area/rate_zones/0/rate_l_ha", json!(-5.0)),
        "area.rate_zones[0] (wet): rate_l_ha",
    );
    check(
        set(zoned(), "/area/rate_zones/1/rate_l_ha", json!(0.0)),
        "area.rate_zones[1] (zone-2): rate_l_ha",
    );
    // a constant-flow pump cannot fly 6 L/min slowly enough for 500 L/ha
    check(
        set(zoned(), "/area/rate_zones/0/rate_l_ha", json!(500.0)),
        "area.rate_zones[0] (wet): rate_l_ha of 500 L/ha over a 5 m swath at vehicle.flow_lpm 6 L/min needs a spraying speed of 0.400 m/s, outside 0.5..=10 m/s",
    );
    check(
        set(zoned(), "/area/rate_zones/1/rate_l_ha", json!(5.0)),
        "area.rate_zones[1] (zone-2): rate_l_ha of 5 L/ha",
    );
    check(
        set(zoned(), "/area/rate_zones/0/colour", json!("blue")),
        "unknown key `colour` in area.rate_zones[0]",
    );
    check(
        set(zoned(), "/area/rate_zones/1/id", json!("wet")),
        "duplicate id `wet` (area.rate_zones[1] (wet))",
    );
    // NaN can be written in TOML
    let toml_text = r#"
name = "t"
frame = "enu"
home = [3.0, 3.0]
origin = { lat = 47.0, lon = 8.0 }
field = { boundary = [[0.0, 0.0], [200.0, 0.0], [200.0, 100.0], [0.0, 100.0]] }
[vehicle]
autopilot = "ardupilot"
altitude = 5.0
speed = 5.0
flow_lpm = 6.0
pump = { method = "relay", relay = 0 }
[area]
swath_m = 5.0
rate_l_ha = 50.0
rate_zones = [{ id = "wet", polygon = [[10.0, 10.0], [40.0, 10.0], [40.0, 90.0]], rate_l_ha = nan }]
"#;
    let e = parse(toml_text, SourceKind::Toml, &Overrides::default())
        .unwrap_err()
        .to_string();
    assert!(e.contains("area.rate_zones[0] (wet): rate_l_ha"), "{e}");
    assert!(!e.contains('\n'), "{e}");
}

#[test]
fn a_flow_curve_is_a_monotonic_calibration_covering_every_rate() {
    let curve = |c: Value| set(zoned(), "/vehicle/pump/flow_curve", c);
    let good = curve(json!([[1200, 2.0], [1500, 5.0], [2000, 11.0]]));
    let p = parse_json(&good).unwrap();
    assert_eq!(
        p.vehicle.flow_curve,
        Some(vec![(1200.0, 2.0), (1500.0, 5.0), (2000.0, 11.0)])
    );
    // the same method on the command line keeps the calibration; another drops it
    let o = Overrides {
        pump: Some(Pump::Servo {
            channel: 10,
            on_pwm: 1900,
            off_pwm: 1000,
        }),
        ..Overrides::default()
    };
    let p = parse(&good.to_string(), SourceKind::Json, &o).unwrap();
    assert!(p.vehicle.flow_curve.is_some());
    let o = Overrides {
        pump: Some(Pump::Relay { relay: 0 }),
        ..Overrides::default()
    };
    let p = parse(&good.to_string(), SourceKind::Json, &o).unwrap();
    assert!(p.vehicle.flow_curve.is_none());
    check(
        curve(json!([[1200, 2.0], [1500, 1.0], [2000, 11.0]])),
        "vehicle.pump.flow_curve[1] [1500, 1] after [1200, 2]: levels and flows must both increase",
    );
    check(
        curve(json!([[1200, 2.0]])),
        "vehicle.pump.flow_curve needs at least 2 [level, L/min] pairs",
    );
    check(
        curve(json!([[1000, 2.0], [2000, 11.0]])),
        "holds the pump's off level 1100",
    );
    // 80 L/ha over 5 m at 4 m/s (6 L/min at 50 L/ha) needs 9.6 L/min
    check(
        curve(json!([[1200, 2.0], [1500, 5.0], [2000, 9.0]])),
        "area.rate_zones[0] (wet): rate_l_ha of 80 L/ha over a 5 m swath at the spraying speed 4.000 m/s needs 9.600 L/min, outside vehicle.pump.flow_curve (2..=9 L/min)",
    );
    check(
        curve(json!([[1200, 7.0], [2000, 11.0]])),
        "vehicle.flow_lpm 6 L/min (the area's own rate) is outside vehicle.pump.flow_curve",
    );
    // a relay takes no level
    let relay = set(
        zoned(),
        "/vehicle/pump",
        json!({"method": "relay", "relay": 0, "flow_curve": [[0, 1], [1, 2]]}),
    );
    check(relay, "unknown key `flow_curve` in vehicle.pump");
}
