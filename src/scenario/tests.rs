//! Scenario parsing and validation: what a user sees for good and bad files.

use super::*;
use crate::geodesy::LocalFrame;
use proptest::prelude::*;
use serde_json::{json, Value};

/// The issue's example, with two spray points.
fn base() -> Value {
    json!({
      "name": "north-field",
      "origin": {"lat": 47.397742, "lon": 8.545594, "alt": 488.0},
      "frame": "enu",
      "field": {"boundary": [[0, 0], [700, 0], [700, 700], [0, 700]]},
      "home": [5, 5],
      "spray_points": [
        {"id": "P1", "at": [120.5, 340.0], "hover_s": 2.0},
        {"id": "P2", "at": [600, 650]}
      ],
      "obstacles": [
        {"id": "barn", "polygon": [[300, 300], [340, 300], [340, 330], [300, 330]], "height": 12.0},
        {"id": "pole", "circle": {"center": [500, 200], "radius": 1.5}, "height": 25.0}
      ],
      "vehicle": {"autopilot": "ardupilot", "altitude": 5.0, "speed": 5.0,
                  "pump": {"method": "servo", "channel": 9, "on_pwm": 1900, "off_pwm": 1100}},
      "planner": {"seed": 1, "safety_margin": 2.0}
    })
}

/// `base()` with the value at JSON pointer `ptr` set (parents created).
fn with(mut v: Value, ptr: &str, new: Value) -> Value {
    let (parent, key) = ptr.rsplit_once('/').unwrap_or(("", ptr));
    let mut cur = &mut v;
    for part in parent.split('/').filter(|p| !p.is_empty()) {
        cur = match cur {
            Value::Array(a) => &mut a[part.parse::<usize>().unwrap()],
            Value::Object(m) => m.entry(part.to_string()).or_insert(json!({})),
            _ => panic!("bad pointer {ptr}"),
        };
    }
    match cur {
        Value::Array(a) => a[key.parse::<usize>().unwrap()] = new,
        Value::Object(m) => {
            m.insert(key.to_string(), new);
        }
        _ => panic!("bad pointer {ptr}"),
    }
    v
}

fn without(mut v: Value, ptr: &str) -> Value {
    let (parent, key) = ptr.rsplit_once('/').unwrap_or(("", ptr));
    if let Some(Value::Object(m)) = v.pointer_mut(parent) {
        m.remove(key);
    }
    v
}

fn parse_json(v: &Value) -> Result<Problem, ScenarioError> {
    parse(&v.to_string(), SourceKind::Json, &Overrides::default())
}

fn check_text(text: &str, kind: SourceKind, expect: &str) {
    match parse(text, kind, &Overrides::default()) {
        Ok(_) => panic!("expected an error containing {expect:?}, got Ok"),
        Err(e) => {
            let msg = e.to_string();
            assert!(
                msg.contains(expect),
                "expected {expect:?} in the message, got {msg:?}"
            );
            assert!(!msg.contains('\n'), "message is not one line: {msg:?}");
            assert!(!msg.ends_with('.'), "message ends with a period: {msg:?}");
        }
    }
}

fn check(v: Value, expect: &str) {
    check_text(&v.to_string(), SourceKind::Json, expect);
}

#[test]
fn the_issue_example_parses_into_enu_problem() {
    let p = parse_json(&base()).unwrap();
    assert_eq!(p.name, "north-field");
    assert_eq!(p.field.len(), 4);
    assert_eq!(p.home, Pt { x: 5.0, y: 5.0 });
    assert_eq!(p.spray_points.len(), 2);
    assert_eq!(p.spray_points[1].hover_s, 2.0, "default hover");
    assert_eq!(p.obstacles.len(), 2);
    assert_eq!(
        p.obstacles[1].shape,
        Shape::Circle {
            center: Pt { x: 500.0, y: 200.0 },
            radius: 1.5
        }
    );
    assert_eq!(p.vehicle.finish, Finish::Rtl);
    assert_eq!(p.vehicle.waypoint_radius, 2.0);
    assert_eq!(
        p.vehicle.pump,
        Pump::Servo {
            channel: 9,
            on_pwm: 1900,
            off_pwm: 1100
        }
    );
    assert_eq!(p.planner, PlannerConfig::default());
}

#[test]
fn bad_inputs_are_rejected_with_a_message_naming_the_key() {
    let b = base;
    let cases: Vec<(Value, &str)> = vec![
        (
            with(b(), "/vehicle/foo", json!(1)),
            "unknown key `foo` in vehicle",
        ),
        (
            with(b(), "/foo", json!(1)),
            "unknown key `foo` at the top level",
        ),
        (
            with(b(), "/vehicle/pump/foo", json!(1)),
            "unknown key `foo` in vehicle.pump",
        ),
        (
            with(b(), "/spray_points/1/colour", json!(1)),
            "unknown key `colour` in spray_points[1]",
        ),
        (
            with(b(), "/planner/particle", json!(1)),
            "unknown key `particle` in planner",
        ),
        (without(b(), "/home"), "missing key `home`"),
        (
            without(b(), "/vehicle/altitude"),
            "missing key `vehicle.altitude`",
        ),
        (without(b(), "/vehicle/pump"), "missing key `vehicle.pump`"),
        (
            without(b(), "/vehicle/autopilot"),
            "missing key `vehicle.autopilot`",
        ),
        (
            without(b(), "/vehicle/speed"),
            "missing key `vehicle.speed`",
        ),
        (
            without(b(), "/vehicle/pump/channel"),
            "missing key `vehicle.pump.channel`",
        ),
        (
            without(b(), "/obstacles/0/height"),
            "missing key `obstacles[0].height`",
        ),
        (without(b(), "/origin"), "missing key `origin`"),
        (
            with(b(), "/spray_points/0/hover_s", json!(-1)),
            "spray_points[0] (P1): hover_s must be >= 0, got -1",
        ),
        (
            with(b(), "/vehicle/altitude", json!(0)),
            "vehicle.altitude must be > 0, got 0",
        ),
        (
            with(b(), "/vehicle/altitude", json!(-5)),
            "vehicle.altitude must be > 0, got -5",
        ),
        (
            with(b(), "/vehicle/speed", json!(-1)),
            "vehicle.speed must be > 0, got -1",
        ),
        (
            with(b(), "/vehicle/waypoint_radius", json!(0)),
            "vehicle.waypoint_radius must be > 0",
        ),
        (
            with(b(), "/vehicle/finish", json!("crash")),
            "vehicle.finish: unknown variant `crash`",
        ),
        (
            with(b(), "/vehicle/autopilot", json!("inav")),
            "vehicle.autopilot: unknown variant `inav`",
        ),
        (
            with(b(), "/vehicle/altitude", json!("high")),
            "vehicle.altitude: invalid type: string",
        ),
        (
            with(b(), "/origin/lat", json!(91)),
            "origin.lat must be within ±90°, got 91",
        ),
        (
            with(b(), "/origin/lon", json!(-181)),
            "origin.lon must be within ±180°, got -181",
        ),
        (
            with(b(), "/frame", json!("utm")),
            "frame: unknown variant `utm`",
        ),
        (
            with(b(), "/planner/particles", json!(0)),
            "planner.particles must be within 1..=100000, got 0",
        ),
        (
            with(b(), "/planner/iterations", json!(1_000_000)),
            "planner.iterations must be within 0..=100000, got 1000000",
        ),
        (
            with(b(), "/planner/iterations", json!(-3)),
            "planner.iterations must be within 0..=100000, got -3",
        ),
        (
            with(b(), "/planner/grid_resolution", json!(0)),
            "planner.grid_resolution must be > 0, got 0",
        ),
        (
            with(b(), "/planner/grid_resolution", json!(-1)),
            "planner.grid_resolution must be > 0, got -1",
        ),
        (
            with(
                with(b(), "/planner/grid_resolution", json!(0.01)),
                "/planner/leg_planner",
                json!("grid"),
            ),
            "planner.grid_resolution of 0.01 m makes a 70000 x 70000 cell grid",
        ),
        (
            with(b(), "/planner/w_min", json!(0.95)),
            "planner.w_min must be <= planner.w_max (0.9), got 0.95",
        ),
        (
            with(b(), "/planner/safety_margin", json!(-0.5)),
            "planner.safety_margin must be >= 0, got -0.5",
        ),
        (
            with(b(), "/planner/c1", json!(-1)),
            "planner.c1 must be >= 0, got -1",
        ),
        (
            with(b(), "/planner/clusters", json!(3)),
            "planner.clusters must be at most the number of spray points (2), got 3",
        ),
        (
            with(b(), "/planner/phi", json!([1, -1, 1])),
            "planner.phi[1] must be >= 0, got -1",
        ),
        (
            with(b(), "/planner/phi", json!([1, 1])),
            "planner.phi: invalid length 2",
        ),
        (
            with(b(), "/planner/mode", json!("fast")),
            "planner.mode: unknown variant `fast`",
        ),
        (
            with(b(), "/planner/heuristic", json!("euclid")),
            "planner.heuristic: unknown variant `euclid`",
        ),
        (
            with(b(), "/field/boundary", json!([[0, 0], [700, 0]])),
            "field.boundary is not a simple polygon: it has 2 vertices",
        ),
        (
            with(
                b(),
                "/field/boundary",
                json!([[0, 0], [700, 700], [700, 0], [0, 700]]),
            ),
            "field.boundary is not a simple polygon: edges 0 and 2 cross",
        ),
        (
            with(
                b(),
                "/field/boundary",
                json!([[0, 0], [700, 0], [700, 700], [700, 0], [0, 700]]),
            ),
            "field.boundary is not a simple polygon: vertices 1 and 3 are the same point",
        ),
        (
            with(b(), "/field/boundary/2", json!([700, 700, 3])),
            "field.boundary[2]: invalid length 3, expected a position of 2 numbers",
        ),
        (
            with(
                b(),
                "/obstacles/0/polygon",
                json!([[300, 300], [340, 330], [340, 300], [300, 330]]),
            ),
            "obstacles[0] (barn): polygon is not a simple polygon: edges 0 and 2 cross",
        ),
        (
            with(b(), "/home", json!([800, 5])),
            "home lies outside the field",
        ),
        (
            with(b(), "/home", json!([0, 300])),
            "home lies on the field boundary",
        ),
        (
            with(b(), "/spray_points/1/at", json!([710, 10])),
            "spray_points[1] (P2) lies outside the field",
        ),
        (
            with(b(), "/spray_points/1/id", json!("P1")),
            "duplicate id `P1` (spray_points[1] (P1))",
        ),
        (
            with(b(), "/spray_points/1/at", json!([120.5, 340.05])),
            "spray_points[1] (P2) is 5.0 cm from spray_points[0] (P1): spray points must be at least 10 cm apart",
        ),
        (
            with(b(), "/spray_points/1/id", json!(" ")),
            "spray_points[1] ( ): id must not be empty",
        ),
        (
            with(b(), "/obstacles/1/id", json!("barn")),
            "duplicate id `barn` (obstacles[1] (barn))",
        ),
        (with(b(), "/spray_points", json!([])), "no spray points"),
        (
            with(b(), "/obstacles/0/height", json!(-12)),
            "obstacles[0] (barn): height must be >= 0, got -12",
        ),
        (
            with(b(), "/obstacles/1/circle/radius", json!(-1.5)),
            "obstacles[1] (pole): circle.radius must be > 0, got -1.5",
        ),
        (
            with(b(), "/obstacles/1/circle/radius", json!(0)),
            "obstacles[1] (pole): circle.radius must be > 0, got 0",
        ),
        (
            with(b(), "/obstacles/1/polygon", json!([[1, 1], [2, 1], [2, 2]])),
            "obstacles[1] (pole) needs exactly one of `polygon` or `circle`",
        ),
        (
            without(b(), "/obstacles/0/polygon"),
            "obstacles[0] (barn) needs exactly one of `polygon` or `circle`",
        ),
        (
            with(b(), "/vehicle/pump/channel", json!(0)),
            "vehicle.pump.channel must be within 1..=32, got 0",
        ),
        (
            with(b(), "/vehicle/pump/channel", json!(40)),
            "vehicle.pump.channel must be within 1..=32, got 40",
        ),
        (
            with(b(), "/vehicle/pump/on_pwm", json!(3000)),
            "vehicle.pump.on_pwm must be within 800..=2200, got 3000",
        ),
        (
            with(b(), "/vehicle/pump/off_pwm", json!(100)),
            "vehicle.pump.off_pwm must be within 800..=2200, got 100",
        ),
        (
            with(
                b(),
                "/vehicle/pump",
                json!({"method": "relay", "relay": 99}),
            ),
            "vehicle.pump.relay must be within 0..=15, got 99",
        ),
        (
            with(b(), "/vehicle/pump", json!({"method": "hose"})),
            "vehicle.pump.method: unknown variant `hose`",
        ),
        (
            with(
                b(),
                "/vehicle/pump",
                json!({"method": "sprayer", "rate": 3}),
            ),
            "unknown key `rate` in vehicle.pump",
        ),
        (
            with(
                with(b(), "/vehicle/autopilot", json!("px4")),
                "/vehicle/pump",
                json!({"method": "actuator", "index": 7}),
            ),
            "vehicle.pump.index must be within 1..=6, got 7",
        ),
        (
            with(
                with(b(), "/vehicle/autopilot", json!("px4")),
                "/vehicle/pump",
                json!({"method": "actuator", "index": 1, "on_value": 2}),
            ),
            "vehicle.pump.on_value must be within -1..=1, got 2",
        ),
        (
            with(b(), "/vehicle/autopilot", json!("px4")),
            "vehicle.pump.method `servo` is not supported on px4",
        ),
        (
            with(
                b(),
                "/vehicle/pump",
                json!({"method": "actuator", "index": 1}),
            ),
            "vehicle.pump.method `actuator` is not supported on ardupilot",
        ),
        (
            with(
                b(),
                "/field/boundary",
                json!([[0, 0], [30000, 0], [30000, 700], [0, 700]]),
            ),
            "field.boundary[1] is 30.0 km from the origin; every position must be within 20 km",
        ),
        (
            with(b(), "/name", json!(3)),
            "name: invalid type: integer `3`, expected a string",
        ),
    ];
    for (input, expect) in cases {
        check(input, expect);
    }
}

#[test]
fn unparseable_files_name_the_line_and_column() {
    check_text(
        "{\n  \"name\": \"x\",\n  oops\n}",
        SourceKind::Json,
        "(line 3, column 3)",
    );
    check_text("", SourceKind::Json, "EOF while parsing");
    check_text(
        "\n  [1, 2]",
        SourceKind::Json,
        "a scenario must be a JSON object `{...}`, found `[` (line 2, column 3)",
    );
    check_text(
        &format!("{} trailing", base()),
        SourceKind::Json,
        "trailing characters",
    );
    check_text("name = \"x\"\nframe = [", SourceKind::Toml, "(line 2");
    check_text("[[[", SourceKind::GeoJson, "(line 1, column");
    // wrong types report the key and where it is
    let text = base()
        .to_string()
        .replace("\"altitude\":5.0", "\"altitude\":true");
    check_text(
        &text,
        SourceKind::Json,
        "vehicle.altitude: invalid type: boolean `true`",
    );
}

const BASE_TOML: &str = r#"
name = "north-field"
frame = "enu"
home = [5, 5]
origin = { lat = 47.397742, lon = 8.545594, alt = 488.0 }
field = { boundary = [[0, 0], [700, 0], [700, 700], [0, 700]] }

[[spray_points]]
id = "P1"
at = [120.5, 340.0]
hover_s = 2.0

[[spray_points]]
id = "P2"
at = [600, 650]

[[obstacles]]
id = "barn"
polygon = [[300, 300], [340, 300], [340, 330], [300, 330]]
height = 12.0

[[obstacles]]
id = "pole"
circle = { center = [500, 200], radius = 1.5 }
height = 25.0

[vehicle]
autopilot = "ardupilot"
altitude = 5.0
speed = 5.0
pump = { method = "servo", channel = 9, on_pwm = 1900, off_pwm = 1100 }

[planner]
seed = 1
safety_margin = 2.0
"#;

#[test]
fn toml_and_json_of_the_same_scenario_give_equal_problems() {
    let from_toml = parse(BASE_TOML, SourceKind::Toml, &Overrides::default()).unwrap();
    assert_eq!(from_toml, parse_json(&base()).unwrap());
}

#[test]
fn toml_non_finite_numbers_are_rejected_with_their_key() {
    let cases = [
        (
            "hover_s = 2.0",
            "hover_s = nan",
            "spray_points[0] (P1): hover_s must be a finite number, got NaN",
        ),
        (
            "altitude = 5.0",
            "altitude = inf",
            "vehicle.altitude must be a finite number, got inf",
        ),
        (
            "speed = 5.0",
            "speed = -inf",
            "vehicle.speed must be a finite number, got -inf",
        ),
        (
            "lat = 47.397742",
            "lat = nan",
            "origin.lat must be a finite number, got NaN",
        ),
        (
            "height = 12.0",
            "height = nan",
            "obstacles[0] (barn): height must be a finite number, got NaN",
        ),
        (
            "radius = 1.5",
            "radius = inf",
            "obstacles[1] (pole): circle.radius must be a finite number, got inf",
        ),
        (
            "at = [600, 650]",
            "at = [nan, 650]",
            "spray_points[1] (P2): at must be finite numbers, got [NaN, 650]",
        ),
        (
            "home = [5, 5]",
            "home = [5, inf]",
            "home must be finite numbers, got [5, inf]",
        ),
        (
            "[0, 700]] }",
            "[0, nan]] }",
            "field.boundary[3] must be finite numbers, got [0, NaN]",
        ),
        (
            "safety_margin = 2.0",
            "safety_margin = nan",
            "planner.safety_margin must be a finite number, got NaN",
        ),
        (
            "seed = 1",
            "seed = 1\nfoo = 2",
            "unknown key `foo` in planner (line",
        ),
        (
            "seed = 1",
            "seed = -1",
            "planner.seed: invalid value: integer `-1`",
        ),
        (
            "[[spray_points]]\nid = \"P2\"",
            "[[spray_points]]\nidd = \"P2\"",
            "unknown key `idd` in spray_points[1]",
        ),
    ];
    for (from, to, expect) in cases {
        assert!(BASE_TOML.contains(from), "{from}");
        check_text(&BASE_TOML.replacen(from, to, 1), SourceKind::Toml, expect);
    }
}

/// The base scenario written in the `wgs84` frame, converted with an
/// independent use of the same origin.
fn base_wgs84(with_origin: bool) -> Value {
    let frame = LocalFrame::new(Geodetic {
        lat: 47.397742,
        lon: 8.545594,
        alt: 488.0,
    });
    let ll = |v: &Value| -> Value {
        let (lat, lon) = frame.pt_to_latlon(Pt {
            x: v[0].as_f64().unwrap(),
            y: v[1].as_f64().unwrap(),
        });
        json!([lon, lat])
    };
    let mut v = base();
    v["frame"] = json!("wgs84");
    let b: Vec<Value> = v["field"]["boundary"]
        .as_array()
        .unwrap()
        .iter()
        .map(ll)
        .collect();
    v["field"]["boundary"] = json!(b);
    v["home"] = ll(&v["home"]);
    for i in 0..2 {
        v["spray_points"][i]["at"] = ll(&v["spray_points"][i]["at"]);
    }
    let p: Vec<Value> = v["obstacles"][0]["polygon"]
        .as_array()
        .unwrap()
        .iter()
        .map(ll)
        .collect();
    v["obstacles"][0]["polygon"] = json!(p);
    v["obstacles"][1]["circle"]["center"] = ll(&v["obstacles"][1]["circle"]["center"]);
    if !with_origin {
        v.as_object_mut().unwrap().remove("origin");
    }
    v
}

fn close(a: Pt, b: Pt, tol: f64) -> bool {
    (a.x - b.x).abs() < tol && (a.y - b.y).abs() < tol
}

#[test]
fn wgs84_frame_with_origin_gives_the_enu_problem_to_a_micrometre() {
    let enu = parse_json(&base()).unwrap();
    let wgs = parse_json(&base_wgs84(true)).unwrap();
    assert_eq!(wgs.origin, enu.origin);
    for (a, b) in wgs.field.iter().zip(&enu.field) {
        assert!(close(*a, *b, 1e-6), "{a:?} vs {b:?}");
    }
    assert!(close(wgs.home, enu.home, 1e-6));
    for (a, b) in wgs.spray_points.iter().zip(&enu.spray_points) {
        assert!(close(a.at, b.at, 1e-6));
    }
    match (&wgs.obstacles[1].shape, &enu.obstacles[1].shape) {
        (
            Shape::Circle {
                center: a,
                radius: ra,
            },
            Shape::Circle {
                center: b,
                radius: rb,
            },
        ) => {
            assert!(close(*a, *b, 1e-6));
            assert_eq!(ra, rb, "radius stays in metres");
        }
        other => panic!("{other:?}"),
    }
}

#[test]
fn wgs84_frame_without_origin_puts_the_origin_at_home() {
    let wgs = parse_json(&base_wgs84(false)).unwrap();
    let enu = parse_json(&base()).unwrap();
    assert!(close(wgs.home, Pt { x: 0.0, y: 0.0 }, 1e-9));
    assert_eq!(wgs.origin.alt, 0.0);
    // Relative geometry is kept: P1 - home the same within a few centimetres
    // (the file's positions were made at 488 m, they are read at 0 m).
    let d = |p: &Problem| Pt {
        x: p.spray_points[0].at.x - p.home.x,
        y: p.spray_points[0].at.y - p.home.y,
    };
    assert!(
        close(d(&wgs), d(&enu), 0.05),
        "{:?} vs {:?}",
        d(&wgs),
        d(&enu)
    );
}

#[test]
fn wgs84_positions_out_of_range_name_the_vertex() {
    let v = with(base_wgs84(true), "/field/boundary/2/1", json!(91.0));
    check(v, "field.boundary[2] latitude must be within ±90°, got 91");
    let v = with(base_wgs84(true), "/spray_points/0/at/0", json!(200.0));
    check(
        v,
        "spray_points[0] (P1): at longitude must be within ±180°, got 200",
    );
    let v = with(base_wgs84(true), "/spray_points/0/at", json!([9.0, 47.39]));
    check(v, "spray_points[0] (P1): at is 34.");
}

#[test]
fn clockwise_and_closed_rings_are_normalised_to_open_counter_clockwise() {
    let v = with(
        base(),
        "/field/boundary",
        json!([[0, 0], [0, 700], [700, 700], [700, 0], [0, 0]]),
    );
    let p = parse_json(&v).unwrap();
    assert_eq!(p.field.len(), 4);
    assert!(geometry::signed_area2(&p.field) > 0.0);
}

#[test]
fn overrides_win_over_the_file_and_are_validated_too() {
    let o = Overrides {
        altitude: Some(12.0),
        seed: Some(7),
        mode: Some(Mode::Paper),
        particles: Some(10),
        finish: Some(Finish::Land),
        ..Overrides::default()
    };
    let p = parse(&base().to_string(), SourceKind::Json, &o).unwrap();
    assert_eq!(p.vehicle.altitude, 12.0);
    assert_eq!(p.vehicle.finish, Finish::Land);
    assert_eq!(
        (p.planner.seed, p.planner.mode, p.planner.particles),
        (7, Mode::Paper, 10)
    );
    let bad = Overrides {
        speed: Some(-2.0),
        ..Overrides::default()
    };
    let e = parse(&base().to_string(), SourceKind::Json, &bad).unwrap_err();
    assert_eq!(e.to_string(), "vehicle.speed must be > 0, got -2");
    let filled = Overrides {
        altitude: Some(4.0),
        ..Overrides::default()
    };
    let text = without(base(), "/vehicle/altitude").to_string();
    assert_eq!(
        parse(&text, SourceKind::Json, &filled)
            .unwrap()
            .vehicle
            .altitude,
        4.0
    );
    let pump = Overrides {
        pump: Some(Pump::Servo {
            channel: 0,
            on_pwm: 1900,
            off_pwm: 1100,
        }),
        ..Overrides::default()
    };
    let e = parse(&base().to_string(), SourceKind::Json, &pump).unwrap_err();
    assert_eq!(
        e.to_string(),
        "vehicle.pump.channel must be within 1..=32, got 0"
    );
}

#[test]
fn pump_methods_parse_with_their_defaults() {
    let p = parse_json(&with(
        base(),
        "/vehicle/pump",
        json!({"method": "relay", "relay": 0}),
    ))
    .unwrap();
    assert_eq!(p.vehicle.pump, Pump::Relay { relay: 0 });
    let p = parse_json(&with(base(), "/vehicle/pump", json!({"method": "sprayer"}))).unwrap();
    assert_eq!(p.vehicle.pump, Pump::Sprayer);
    let v = with(
        with(base(), "/vehicle/autopilot", json!("px4")),
        "/vehicle/pump",
        json!({"method": "actuator", "index": 2}),
    );
    assert_eq!(
        parse_json(&v).unwrap().vehicle.pump,
        Pump::Actuator {
            index: 2,
            on_value: 1.0,
            off_value: -1.0
        }
    );
}

#[test]
fn source_kind_follows_extension_then_content() {
    use std::path::Path;
    assert_eq!(
        SourceKind::from_path(Path::new("a.toml"), "{}"),
        SourceKind::Toml
    );
    assert_eq!(
        SourceKind::from_path(Path::new("a.GeoJSON"), ""),
        SourceKind::GeoJson
    );
    let fc = r#"{"features": [], "type": "FeatureCollection"}"#;
    assert_eq!(
        SourceKind::from_path(Path::new("a.json"), fc),
        SourceKind::GeoJson
    );
    assert_eq!(
        SourceKind::from_path(Path::new("a.json"), &base().to_string()),
        SourceKind::Json
    );
    assert_eq!(
        SourceKind::from_path(Path::new("noext"), "not json"),
        SourceKind::Json
    );
}

// ---------------------------------------------------------------- GeoJSON

fn feature(kind: &str, geometry: Value, mut props: Value) -> Value {
    props["kind"] = json!(kind);
    json!({"type": "Feature", "geometry": geometry, "properties": props})
}

fn point(lon: f64, lat: f64) -> Value {
    json!({"type": "Point", "coordinates": [lon, lat]})
}

fn polygon(ring: &[(f64, f64)]) -> Value {
    let mut r: Vec<Value> = ring.iter().map(|&(x, y)| json!([x, y])).collect();
    r.push(r[0].clone());
    json!({"type": "Polygon", "coordinates": [r]})
}

fn base_geojson() -> Value {
    let (lon, lat) = (8.5456, 47.3977);
    let d = 0.004;
    json!({
        "type": "FeatureCollection",
        "name": "test-field",
        "features": [
            feature("field", polygon(&[(lon, lat), (lon + d, lat), (lon + d, lat + d), (lon, lat + d)]), json!({})),
            feature("home", point(lon + 0.0001, lat + 0.0001), json!({"alt": 500.0})),
            feature("spray_point", point(lon + 0.001, lat + 0.001), json!({"hover_s": 3.0})),
            feature("spray_point", point(lon + 0.002, lat + 0.003), json!({"id": 17, "fid": 4})),
            feature("spray_point", point(lon + 0.003, lat + 0.001), json!(null)),
            feature("obstacle", polygon(&[(lon + 0.0015, lat + 0.0015), (lon + 0.0020, lat + 0.0015), (lon + 0.0020, lat + 0.0020)]), json!({"height": 10})),
            feature("obstacle", point(lon + 0.0030, lat + 0.0030), json!({"height": 20, "radius": 2.5, "id": "mast"})),
        ]
    })
}

fn parse_geojson(v: &Value, o: &Overrides) -> Result<Problem, ScenarioError> {
    parse(&v.to_string(), SourceKind::GeoJson, o)
}

#[test]
fn geojson_feature_collection_parses_with_default_ids_and_vehicle() {
    let p = parse_geojson(&base_geojson(), &Overrides::default()).unwrap();
    assert_eq!(p.name, "test-field");
    assert!(
        close(p.home, Pt { x: 0.0, y: 0.0 }, 1e-9),
        "home is the origin"
    );
    assert_eq!(p.origin.alt, 500.0);
    let ids: Vec<&str> = p.spray_points.iter().map(|s| s.id.as_str()).collect();
    assert_eq!(ids, ["P1", "17", "P3"]);
    assert_eq!(p.spray_points[0].hover_s, 3.0);
    assert_eq!(p.spray_points[1].hover_s, 2.0);
    let ob: Vec<&str> = p.obstacles.iter().map(|o| o.id.as_str()).collect();
    assert_eq!(ob, ["O1", "mast"]);
    assert!(matches!(p.obstacles[1].shape, Shape::Circle { radius, .. } if radius == 2.5));
    assert_eq!(p.field.len(), 4, "closing vertex dropped");
    // 0.004° of longitude at 47.4° N is about 302 m; of latitude about 445 m.
    let east =
        p.field.iter().map(|q| q.x).fold(f64::MIN, f64::max) - p.field[0].x.min(p.field[3].x);
    assert!((east - 302.0).abs() < 2.0, "east extent {east}");
    assert_eq!(p.vehicle.autopilot, Autopilot::ArduPilot);
    assert_eq!((p.vehicle.altitude, p.vehicle.speed), (5.0, 5.0));
    assert_eq!(
        p.vehicle.pump,
        Pump::Servo {
            channel: 9,
            on_pwm: 1900,
            off_pwm: 1100
        }
    );
    let o = Overrides {
        autopilot: Some(Autopilot::Px4),
        pump: Some(Pump::Actuator {
            index: 1,
            on_value: 1.0,
            off_value: -1.0,
        }),
        altitude: Some(3.0),
        ..Overrides::default()
    };
    let p = parse_geojson(&base_geojson(), &o).unwrap();
    assert_eq!(
        (p.vehicle.autopilot, p.vehicle.altitude),
        (Autopilot::Px4, 3.0)
    );
}

#[test]
fn geojson_single_part_multi_geometries_and_feature_ids_are_accepted() {
    let mut g = base_geojson();
    let field = g["features"][0]["geometry"]["coordinates"].clone();
    g["features"][0]["geometry"] = json!({"type": "MultiPolygon", "coordinates": [field]});
    let pt = g["features"][2]["geometry"]["coordinates"].clone();
    g["features"][2]["geometry"] = json!({"type": "MultiPoint", "coordinates": [pt]});
    g["features"][2]["id"] = json!("feature-id");
    let multi = parse_geojson(&g, &Overrides::default()).unwrap();
    let plain = parse_geojson(&base_geojson(), &Overrides::default()).unwrap();
    assert_eq!(multi.field, plain.field);
    assert_eq!(multi.spray_points[0].at, plain.spray_points[0].at);
    assert_eq!(multi.spray_points[0].id, "feature-id");
    g["features"][0]["geometry"]["coordinates"] = json!([field.clone(), field]);
    check_text(
        &g.to_string(),
        SourceKind::GeoJson,
        "features[0]: a MultiPolygon with 2 parts; give one Polygon per feature",
    );
}

#[test]
fn bad_geojson_names_the_feature() {
    let g = base_geojson;
    let cases: Vec<(Value, &str)> = vec![
        (with(g(), "/features/2/properties/kind", json!("tree")), "features[2]: unknown kind `tree`"),
        (without(g(), "/features/2/properties/kind"), "features[2]: missing key `properties.kind`"),
        (with(g(), "/features/2/properties", json!(null)), "features[2]: missing key `properties.kind`"),
        (with(g(), "/features/2/properties/hover_s", json!(-1)), "features[2] (spray_point P1): hover_s must be >= 0, got -1"),
        (with(g(), "/features/2/properties/hover_s", json!("long")), "features[2].properties.hover_s must be a number"),
        (with(g(), "/features/2/geometry", polygon(&[(0., 0.), (1., 0.), (1., 1.)])), "features[2]: a `spray_point` must be a Point"),
        (without(g(), "/features/5/properties/height"), "features[5] (obstacle O1): missing key `properties.height`"),
        (without(g(), "/features/6/properties/radius"), "features[6] (obstacle mast): a Point obstacle needs `properties.radius`"),
        (with(g(), "/features/6/properties/radius", json!(-2)), "features[6] (obstacle mast): circle.radius must be > 0, got -2"),
        (with(g(), "/features/1/properties/kind", json!("field")), "features[1]: a second field (the first is features[0])"),
        (with(g(), "/features/2/properties/kind", json!("home")), "features[2]: a second home (the first is features[1])"),
        (with(g(), "/features/0/properties/kind", json!("spray_point")), "features[0]: a `spray_point` must be a Point, got geometry type `Polygon`"),
        (with(g(), "/features/1/geometry/coordinates", json!([8.0, 91.0])), "features[1] (home) latitude must be within ±90°, got 91"),
        (with(g(), "/features/2/geometry/coordinates", json!([8.0])), "features[2].geometry.coordinates must be a position [lon, lat]"),
        (with(g(), "/features/2/geometry/coordinates", json!([9.0, 47.3979])), "features[2] (spray_point P1): geometry.coordinates is 34."),
        (with(g(), "/features/2/geometry/coordinates", json!([8.5446, 47.3979])), "features[2] (spray_point P1) lies outside the field"),
        (with(g(), "/features/3/properties/id", json!("P1")), "duplicate id `P1` (features[3] (spray_point P1))"),
        (
            with(
                with(g(), "/features/0/geometry/coordinates/0/1", json!([8.5496, 47.4017])),
                "/features/0/geometry/coordinates/0/2",
                json!([8.5496, 47.3977]),
            ),
            "features[0] (field) is not a simple polygon: edges 0 and 2 cross",
        ),
        (
            with(g(), "/features/0/geometry/coordinates", json!([[[8.5456, 47.3977], [8.5496, 47.3977], [8.5496, 47.4017], [8.5456, 47.3977]], [[8.546, 47.398], [8.547, 47.398], [8.547, 47.399], [8.546, 47.398]]])),
            "features[0].geometry.coordinates has 1 holes; holes are not supported",
        ),
        (
            with(g(), "/features/5/geometry", json!({"type": "LineString", "coordinates": [[8.5, 47.3], [8.6, 47.4]]})),
            "features[5] (obstacle O1): geometry must be a Polygon or a Point with a radius, got `LineString`",
        ),
        (
            {
                let mut v = g();
                v["features"].as_array_mut().unwrap().remove(0);
                v
            },
            "no feature with kind `field`",
        ),
        (with(g(), "/features/1/properties/kind", json!("spray_point")), "no feature with kind `home`"),
        (with(g(), "/type", json!("Feature")), "type must be `FeatureCollection`, got `Feature`"),
        (without(g(), "/features"), "missing key `features`"),
        (json!([1, 2]), "a GeoJSON file must be an object"),
    ];
    for (input, expect) in cases {
        check_text(&input.to_string(), SourceKind::GeoJson, expect);
    }
    let only = json!({"type": "FeatureCollection", "features": [base_geojson()["features"][0], base_geojson()["features"][1]]});
    check_text(&only.to_string(), SourceKind::GeoJson, "no spray points");
}

// ---------------------------------------------------------------- bundled missions

const MISSIONS: &[(&str, &str, SourceKind)] = &[
    (
        "paper-30.json",
        include_str!("../../missions/paper-30.json"),
        SourceKind::Json,
    ),
    (
        "paper-30-obstacles.json",
        include_str!("../../missions/paper-30-obstacles.json"),
        SourceKind::Json,
    ),
    (
        "north-field.geojson",
        include_str!("../../missions/north-field.geojson"),
        SourceKind::GeoJson,
    ),
    (
        "px4-field.toml",
        include_str!("../../missions/px4-field.toml"),
        SourceKind::Toml,
    ),
    (
        "relay-field.json",
        include_str!("../../missions/relay-field.json"),
        SourceKind::Json,
    ),
    (
        "sprayer-field.json",
        include_str!("../../missions/sprayer-field.json"),
        SourceKind::Json,
    ),
];

fn blocking(p: &Problem) -> impl Iterator<Item = &Obstacle> {
    p.obstacles
        .iter()
        .filter(move |o| o.height > p.vehicle.altitude - 1.0)
}

fn dist_to_obstacle(q: Pt, o: &Obstacle) -> f64 {
    match &o.shape {
        Shape::Polygon(r) => {
            if geometry::inside_ring(q, r) {
                0.0
            } else {
                geometry::dist_to_ring(q, r)
            }
        }
        Shape::Circle { center, radius } => {
            ((q.x - center.x).hypot(q.y - center.y) - radius).max(0.0)
        }
    }
}

fn segment_blocked(a: Pt, b: Pt, o: &Obstacle, margin: f64) -> bool {
    // Sampled: fine for a sanity check of the bundled files.
    (0..=200).any(|i| {
        let t = i as f64 / 200.0;
        let q = Pt {
            x: a.x + t * (b.x - a.x),
            y: a.y + t * (b.y - a.y),
        };
        dist_to_obstacle(q, o) < margin
    })
}

#[test]
fn every_bundled_mission_parses_and_keeps_its_points_clear_of_obstacles() {
    for (name, text, kind) in MISSIONS {
        let guessed = SourceKind::from_path(std::path::Path::new(name), text);
        assert_eq!(guessed, *kind, "{name}");
        let p = parse(text, *kind, &Overrides::default()).unwrap_or_else(|e| panic!("{name}: {e}"));
        let margin = p.planner.safety_margin;
        let mut stops: Vec<(String, Pt)> = vec![("home".into(), p.home)];
        stops.extend(p.spray_points.iter().map(|s| (s.id.clone(), s.at)));
        for (id, q) in &stops {
            for o in blocking(&p) {
                assert!(
                    dist_to_obstacle(*q, o) > margin + 0.5,
                    "{name}: {id} is within the grown obstacle {}",
                    o.id
                );
            }
            assert!(
                geometry::dist_to_ring(*q, &p.field) > 1.0,
                "{name}: {id} on the boundary"
            );
        }
    }
}

#[test]
fn bundled_missions_have_the_promised_shape() {
    let get = |n: &str| {
        let (_, text, kind) = MISSIONS.iter().find(|m| m.0 == n).unwrap();
        parse(text, *kind, &Overrides::default()).unwrap()
    };
    let plain = get("paper-30.json");
    let obst = get("paper-30-obstacles.json");
    assert_eq!(plain.spray_points.len(), 30);
    assert!(plain.obstacles.is_empty());
    assert_eq!(plain.spray_points, obst.spray_points, "the same points");
    assert_eq!(
        (
            plain.vehicle.altitude,
            plain.vehicle.speed,
            plain.planner.seed
        ),
        (5.0, 5.0, 1)
    );
    let blockers: Vec<&Obstacle> = blocking(&obst).collect();
    assert!(
        blockers.len() >= 4 && blockers.len() < obst.obstacles.len(),
        "one obstacle is overflown"
    );
    // Several straight legs between each point and its nearest neighbours are blocked.
    let pts = &obst.spray_points;
    let mut blocked_pairs = 0;
    for (i, a) in pts.iter().enumerate() {
        let mut near: Vec<(f64, usize)> = pts
            .iter()
            .enumerate()
            .filter(|(j, _)| *j != i)
            .map(|(j, b)| ((a.at.x - b.at.x).hypot(a.at.y - b.at.y), j))
            .collect();
        near.sort_by(|x, y| x.0.total_cmp(&y.0));
        for &(_, j) in near.iter().take(3) {
            if j > i
                && blockers
                    .iter()
                    .any(|o| segment_blocked(a.at, pts[j].at, o, obst.planner.safety_margin))
            {
                blocked_pairs += 1;
            }
        }
    }
    assert!(
        blocked_pairs >= 5,
        "only {blocked_pairs} near-neighbour legs blocked"
    );
    let px4 = get("px4-field.toml");
    assert_eq!(px4.vehicle.autopilot, Autopilot::Px4);
    assert!(matches!(px4.vehicle.pump, Pump::Actuator { .. }));
    assert!(matches!(
        get("relay-field.json").vehicle.pump,
        Pump::Relay { .. }
    ));
    assert!(matches!(
        get("sprayer-field.json").vehicle.pump,
        Pump::Sprayer
    ));
    let geo = get("north-field.geojson");
    assert!(geo.spray_points.len() >= 8);
    assert!(geometry::signed_area2(&geo.field) > 0.0);
}

// ---------------------------------------------------------------- no panics

/// Every leaf of `v` as a JSON pointer.
fn leaves(v: &Value, at: String, out: &mut Vec<String>) {
    match v {
        Value::Object(m) => m
            .iter()
            .for_each(|(k, c)| leaves(c, format!("{at}/{k}"), out)),
        Value::Array(a) => a
            .iter()
            .enumerate()
            .for_each(|(i, c)| leaves(c, format!("{at}/{i}"), out)),
        _ => out.push(at),
    }
}

fn arb_json() -> impl Strategy<Value = Value> {
    let leaf = prop_oneof![
        Just(Value::Null),
        any::<bool>().prop_map(Value::from),
        any::<i64>().prop_map(Value::from),
        any::<f64>().prop_map(|f| serde_json::Number::from_f64(f)
            .map(Value::Number)
            .unwrap_or(Value::Null)),
        (-1000.0f64..1000.0).prop_map(Value::from),
        "[a-z_]{0,8}".prop_map(Value::from),
        prop_oneof![
            Just("enu"),
            Just("wgs84"),
            Just("servo"),
            Just("px4"),
            Just("Point"),
            Just("Polygon")
        ]
        .prop_map(Value::from),
    ];
    leaf.prop_recursive(4, 32, 6, |inner| {
        prop_oneof![
            prop::collection::vec(inner.clone(), 0..6).prop_map(Value::Array),
            prop::collection::btree_map("[a-z_]{1,8}", inner, 0..6)
                .prop_map(|m| Value::Object(m.into_iter().collect())),
        ]
    })
}

proptest! {
    #[test]
    fn arbitrary_bytes_never_panic(bytes in prop::collection::vec(any::<u8>(), 0..400)) {
        let text = String::from_utf8_lossy(&bytes);
        for kind in [SourceKind::Json, SourceKind::Toml, SourceKind::GeoJson] {
            let _ = parse(&text, kind, &Overrides::default());
        }
    }

    #[test]
    fn arbitrary_json_values_never_panic(v in arb_json()) {
        let text = v.to_string();
        let _ = parse(&text, SourceKind::Json, &Overrides::default());
        let _ = parse(&text, SourceKind::GeoJson, &Overrides::default());
    }

    #[test]
    fn any_one_changed_value_in_a_valid_file_never_panics(pick in any::<prop::sample::Index>(), new in arb_json()) {
        for doc in [base(), base_wgs84(true), base_geojson()] {
            let mut ptrs = Vec::new();
            leaves(&doc, String::new(), &mut ptrs);
            let ptr = pick.get(&ptrs).clone();
            let changed = with(doc, &ptr, new.clone());
            let text = changed.to_string();
            for kind in [SourceKind::Json, SourceKind::GeoJson] {
                if let Err(e) = parse(&text, kind, &Overrides::default()) {
                    prop_assert!(!e.to_string().contains('\n'));
                }
            }
        }
    }

    #[test]
    fn any_one_changed_value_in_a_valid_toml_file_never_panics(
        pick in 0usize..40,
        new in prop_oneof![Just("nan"), Just("inf"), Just("-1"), Just("0"), Just("1e308"), Just("\"x\""), Just("[]"), Just("{}")],
    ) {
        let lines: Vec<&str> = BASE_TOML.lines().collect();
        let i = pick % lines.len();
        let mut out: Vec<String> = lines.iter().map(|l| l.to_string()).collect();
        if let Some((k, _)) = lines[i].split_once(" = ") {
            out[i] = format!("{k} = {new}");
        }
        let _ = parse(&out.join("\n"), SourceKind::Toml, &Overrides::default());
    }
}

/// A random valid scenario: a rectangle field, points strictly inside it.
fn arb_scenario() -> impl Strategy<Value = Value> {
    (
        10.0f64..2000.0,
        10.0f64..2000.0,
        prop::collection::vec((0.01f64..0.99, 0.01f64..0.99, 0.0f64..30.0), 1..25),
        prop::collection::vec((0.05f64..0.95, 0.05f64..0.95, 0.5f64..20.0, 0.0f64..40.0), 0..5),
        0..i64::MAX as u64, // TOML integers are i64
        prop_oneof![Just("ardupilot"), Just("px4")],
    )
        .prop_map(|(w, h, pts, obs, seed, ap)| {
            // valid spray points are at least MIN_SPRAY_SPACING_M apart
            let mut kept: Vec<(f64, f64, f64)> = Vec::new();
            for &(fx, fy, hov) in &pts {
                let far = |k: &(f64, f64, f64)| {
                    ((k.0 - fx) * w).hypot((k.1 - fy) * h) >= 2.0 * crate::scenario::MIN_SPRAY_SPACING_M
                };
                if kept.iter().all(far) {
                    kept.push((fx, fy, hov));
                }
            }
            let spray: Vec<Value> = kept
                .iter()
                .enumerate()
                .map(|(i, (fx, fy, hov))| json!({"id": format!("S{i}"), "at": [fx * w, fy * h], "hover_s": hov}))
                .collect();
            let obstacles: Vec<Value> = obs
                .iter()
                .enumerate()
                .map(|(i, (fx, fy, r, ht))| json!({"id": format!("O{i}"), "circle": {"center": [fx * w, fy * h], "radius": r}, "height": ht}))
                .collect();
            let pump = if ap == "px4" {
                json!({"method": "actuator", "index": 3})
            } else {
                json!({"method": "relay", "relay": 1})
            };
            json!({
                "name": "random",
                "origin": {"lat": -45.0, "lon": 170.0, "alt": 10.0},
                "frame": "enu",
                "field": {"boundary": [[0.0, 0.0], [0.0, h], [w, h], [w, 0.0]]},
                "home": [w / 2.0, h * 0.005],
                "spray_points": spray,
                "obstacles": obstacles,
                "vehicle": {"autopilot": ap, "altitude": 5.0, "speed": 4.0, "pump": pump},
                "planner": {"seed": seed, "particles": 20}
            })
        })
}

proptest! {
    #[test]
    fn random_valid_scenarios_parse_the_same_from_json_and_toml_and_keep_the_invariants(v in arb_scenario()) {
        let from_json = parse_json(&v).map_err(|e| TestCaseError::fail(e.to_string()))?;
        let toml_text = toml::to_string(&v).map_err(|e| TestCaseError::fail(e.to_string()))?;
        let from_toml = parse(&toml_text, SourceKind::Toml, &Overrides::default())
            .map_err(|e| TestCaseError::fail(format!("{e}\n{toml_text}")))?;
        prop_assert_eq!(&from_json, &from_toml);
        prop_assert!(geometry::signed_area2(&from_json.field) > 0.0, "counter-clockwise");
        prop_assert_eq!(from_json.spray_points.len(), v["spray_points"].as_array().map_or(0, |a| a.len()));
        for s in &from_json.spray_points {
            prop_assert!(geometry::inside_ring(s.at, &from_json.field));
        }
    }
}

#[test]
fn geojson_and_wgs84_json_of_the_same_field_give_the_same_geometry() {
    let g = base_geojson();
    let f = |i: usize| g["features"][i]["geometry"]["coordinates"].clone();
    let mut field = f(0)[0].as_array().unwrap().clone();
    field.pop();
    let json_doc = json!({
        "name": "test-field",
        "frame": "wgs84",
        "origin": {"lat": f(1)[1], "lon": f(1)[0], "alt": 500.0},
        "field": {"boundary": field},
        "home": f(1),
        "spray_points": [
            {"id": "P1", "at": f(2), "hover_s": 3.0},
            {"id": "17", "at": f(3)},
            {"id": "P3", "at": f(4)}
        ],
        "obstacles": [
            {"id": "O1", "polygon": f(5)[0].as_array().unwrap()[..3], "height": 10},
            {"id": "mast", "circle": {"center": f(6), "radius": 2.5}, "height": 20}
        ],
        "vehicle": {"autopilot": "ardupilot", "altitude": 5.0, "speed": 5.0,
                    "pump": {"method": "servo", "channel": 9, "on_pwm": 1900, "off_pwm": 1100}}
    });
    let a = parse_json(&json_doc).unwrap();
    let b = parse_geojson(&g, &Overrides::default()).unwrap();
    assert_eq!(a, b);
}

#[test]
fn sortie_keys_parse_with_their_defaults_and_kinematics_per_autopilot() {
    let p = parse_json(&base()).unwrap();
    assert_eq!(p.vehicle.tank_l, None);
    assert_eq!(p.vehicle.endurance_s, None);
    assert_eq!(p.vehicle.turnaround_s, 180.0);
    assert_eq!(
        p.vehicle.kinematics,
        Kinematics::defaults(p.vehicle.autopilot)
    );
    assert!(!p.has_sortie_limits());
    let v = with(base(), "/vehicle/tank_l", json!(10));
    let v = with(v, "/vehicle/flow_lpm", json!(1.5));
    let v = with(v, "/vehicle/endurance_s", json!(600));
    let v = with(v, "/vehicle/turnaround_s", json!(0));
    let v = with(
        v,
        "/vehicle/kinematics",
        json!({"accel": 3.0, "rtl_loiter_s": 0, "rtl_speed": 6}),
    );
    let v = with(v, "/spray_points/0/dose_l", json!(0.25));
    let p = parse_json(&v).unwrap();
    assert_eq!(p.vehicle.tank_l, Some(10.0));
    assert_eq!(p.vehicle.turnaround_s, 0.0);
    assert_eq!(p.vehicle.kinematics.accel, 3.0);
    assert_eq!(p.vehicle.kinematics.rtl_loiter_s, 0.0);
    assert_eq!(p.vehicle.kinematics.rtl_speed, 6.0);
    assert_eq!(
        p.vehicle.kinematics.jerk,
        Kinematics::defaults(p.vehicle.autopilot).jerk
    );
    assert!(p.has_sortie_limits());
    // its own dose, then flow * hover / 60
    assert_eq!(p.dose_l(0), 0.25);
    let hover = p.spray_points[1].hover_s;
    assert!((p.dose_l(1) - 1.5 * hover / 60.0).abs() < 1e-12);
}

#[test]
fn bad_sortie_keys_are_rejected_naming_the_key() {
    let b = base;
    let cases = [
        (
            with(b(), "/vehicle/tank_l", json!(0)),
            "vehicle.tank_l must be > 0, got 0",
        ),
        (
            with(
                with(b(), "/vehicle/tank_l", json!(10)),
                "/vehicle/flow_lpm",
                json!(-1),
            ),
            "vehicle.flow_lpm must be > 0, got -1",
        ),
        (
            with(b(), "/vehicle/endurance_s", json!(-600)),
            "vehicle.endurance_s must be > 0, got -600",
        ),
        (
            with(b(), "/vehicle/turnaround_s", json!(-1)),
            "vehicle.turnaround_s must be >= 0, got -1",
        ),
        (
            with(b(), "/vehicle/kinematics", json!({"accel": 0})),
            "vehicle.kinematics.accel must be > 0, got 0",
        ),
        (
            with(b(), "/vehicle/kinematics", json!({"rtl_speed": 0})),
            "vehicle.kinematics.rtl_speed must be > 0, got 0",
        ),
        (
            with(b(), "/vehicle/kinematics", json!({"jerk_limit": 1})),
            "unknown key `jerk_limit` in vehicle.kinematics",
        ),
        (
            with(b(), "/spray_points/0/dose_l", json!(-0.5)),
            "spray_points[0] (P1): dose_l must be >= 0, got -0.5",
        ),
        (
            with(b(), "/vehicle/tank_l", json!(10)),
            "vehicle.tank_l 10 L is set, but nothing would fill it",
        ),
        (
            with(
                with(b(), "/vehicle/tank_l", json!(10)),
                "/spray_points/0/dose_l",
                json!(1),
            ),
            "spray_points[1] (P2): dose_l missing",
        ),
        (
            with(b(), "/vehicle/point_accept_radius", json!(0)),
            "vehicle.point_accept_radius must be > 0, got 0",
        ),
    ];
    for (input, expect) in cases {
        check(input, expect);
    }
}

#[test]
fn toml_nan_in_a_sortie_key_names_it() {
    let text = toml::to_string(&base())
        .unwrap()
        .replace("[vehicle]\n", "[vehicle]\nendurance_s = nan\n");
    check_text(
        &text,
        SourceKind::Toml,
        "vehicle.endurance_s must be a finite number, got NaN",
    );
}
