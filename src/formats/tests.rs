//! Format tests: layout, round trips (property tests), malformed input.

use super::*;
use crate::mission::pump::INT_UNSET;
use crate::mission::{cmd, frame, MissionItem, MissionSet};
use crate::scenario::model::Autopilot;
use proptest::prelude::*;

/// Items compare by bits, so NaN equals NaN and -0 differs from 0.
type Key = (u16, u8, u16, u8, u8, [u32; 5], i32, i32);

fn key(it: &MissionItem) -> Key {
    (
        it.seq,
        it.frame,
        it.command,
        it.current,
        it.autocontinue,
        [
            it.param1.to_bits(),
            it.param2.to_bits(),
            it.param3.to_bits(),
            it.param4.to_bits(),
            it.z.to_bits(),
        ],
        it.x,
        it.y,
    )
}

fn keys(items: &[MissionItem]) -> Vec<Key> {
    items.iter().map(key).collect()
}

/// Fence items as MAVProxy saves them: current 0, autocontinue 0.
fn mavproxy_rows(fence: &[MissionItem]) -> Vec<MissionItem> {
    fence
        .iter()
        .map(|it| MissionItem {
            current: 0,
            autocontinue: 0,
            ..*it
        })
        .collect()
}

fn home(x: i32, y: i32, z: f32) -> MissionItem {
    MissionItem {
        current: 1,
        x,
        y,
        z,
        ..MissionItem::new(frame::GLOBAL, cmd::NAV_WAYPOINT)
    }
}

fn sample() -> MissionSet {
    let mut m = vec![home(473_977_418, 85_455_939, 488.0)];
    let wp = |x: i32, y: i32| MissionItem {
        frame: frame::GLOBAL_RELATIVE_ALT,
        current: 0,
        param4: f32::NAN,
        z: 5.0,
        ..home(x, y, 5.0)
    };
    m.push(MissionItem {
        command: cmd::NAV_TAKEOFF,
        ..wp(473_977_418, 85_455_939)
    });
    m.push(MissionItem {
        frame: frame::MISSION,
        command: cmd::DO_CHANGE_SPEED,
        current: 0,
        param1: 1.0,
        param2: 4.5,
        param3: -1.0,
        x: 0,
        y: 0,
        z: 0.0,
        ..home(0, 0, 0.0)
    });
    m.push(wp(473_978_000, 85_456_000));
    m.push(MissionItem {
        frame: frame::MISSION,
        command: cmd::DO_SET_ACTUATOR,
        current: 0,
        param1: 1.0,
        param2: f32::NAN,
        param3: f32::NAN,
        param4: f32::NAN,
        x: INT_UNSET,
        y: INT_UNSET,
        z: 0.0,
        ..home(0, 0, 0.0)
    });
    for (i, it) in m.iter_mut().enumerate() {
        it.seq = i as u16;
    }
    MissionSet {
        autopilot: Some(Autopilot::Px4),
        mission: m,
        fence: vec![],
        rally: vec![],
    }
}

#[test]
fn waypoints_file_has_the_header_and_12_tab_separated_columns() {
    let text = write_mission(&sample(), MissionFormat::Waypoints).expect("write");
    let lines: Vec<&str> = text.lines().collect();
    assert_eq!(lines[0], "QGC WPL 110");
    assert_eq!(lines.len(), 6);
    for l in &lines[1..] {
        assert_eq!(l.split('\t').count(), 12, "{l}");
    }
    assert_eq!(
        lines[1],
        "0\t1\t0\t16\t0\t0\t0\t0\t47.39774180\t8.54559390\t488\t1"
    );
    assert_eq!(lines[3], "2\t0\t2\t178\t1\t4.5\t-1\t0\t0\t0\t0\t1");
    assert_eq!(lines[5], "4\t0\t2\t187\t1\tNaN\tNaN\tNaN\tNaN\tNaN\t0\t1");
}

#[test]
fn waypoints_round_trip_the_sample_with_nan() {
    let set = sample();
    let text = write_mission(&set, MissionFormat::Waypoints).expect("write");
    let back = read_mission(&text, MissionFormat::Waypoints).expect("read");
    assert_eq!(keys(&back.mission), keys(&set.mission));
    assert_eq!(back.autopilot, None);
}

#[test]
fn plan_has_the_qgc_layout() {
    let text = write_mission(&sample(), MissionFormat::Plan).expect("write");
    let v: serde_json::Value = serde_json::from_str(&text).expect("json");
    assert_eq!(v["fileType"], "Plan");
    assert_eq!(v["version"], 1);
    assert_eq!(v["mission"]["version"], 2);
    assert_eq!(v["mission"]["firmwareType"], 12);
    assert_eq!(v["mission"]["vehicleType"], 2);
    assert_eq!(v["mission"]["cruiseSpeed"], 4.5);
    assert_eq!(v["mission"]["plannedHomePosition"][0], 47.3977418);
    let items = v["mission"]["items"].as_array().expect("items");
    assert_eq!(items.len(), 4, "home is not an item");
    let takeoff = &items[0];
    assert_eq!(takeoff["type"], "SimpleItem");
    assert_eq!(takeoff["command"], 22);
    assert_eq!(takeoff["doJumpId"], 1);
    assert_eq!(takeoff["autoContinue"], true);
    assert_eq!(takeoff["AltitudeMode"], 1);
    assert_eq!(takeoff["Altitude"], 5.0);
    assert!(takeoff["AMSLAltAboveTerrain"].is_null());
    assert!(takeoff["params"][3].is_null(), "NaN is null");
    assert_eq!(takeoff["params"].as_array().map(Vec::len), Some(7));
    assert!(
        items[1].get("Altitude").is_none(),
        "DO items carry no altitude"
    );
    assert_eq!(v["geoFence"]["version"], 2);
    assert_eq!(v["rallyPoints"]["version"], 2);
}

#[test]
fn plan_round_trips_fence_and_rally() {
    let mut set = sample();
    let fv = |command: u16, x: i32, y: i32, p1: f32, seq: u16| MissionItem {
        seq,
        current: 0,
        command,
        param1: p1,
        z: 0.0,
        ..home(x, y, 0.0)
    };
    set.fence = vec![
        fv(
            cmd::NAV_FENCE_POLYGON_VERTEX_INCLUSION,
            473_970_000,
            85_450_000,
            3.0,
            0,
        ),
        fv(
            cmd::NAV_FENCE_POLYGON_VERTEX_INCLUSION,
            473_980_000,
            85_450_000,
            3.0,
            1,
        ),
        fv(
            cmd::NAV_FENCE_POLYGON_VERTEX_INCLUSION,
            473_980_000,
            85_460_000,
            3.0,
            2,
        ),
        fv(
            cmd::NAV_FENCE_CIRCLE_EXCLUSION,
            473_975_000,
            85_455_000,
            7.25,
            3,
        ),
    ];
    set.rally = vec![MissionItem {
        frame: frame::GLOBAL_RELATIVE_ALT,
        command: cmd::NAV_RALLY_POINT,
        current: 0,
        z: 5.0,
        ..home(473_977_418, 85_455_939, 5.0)
    }];
    let text = write_mission(&set, MissionFormat::Plan).expect("write");
    let back = read_mission(&text, MissionFormat::Plan).expect("read");
    assert_eq!(keys(&back.mission), keys(&set.mission));
    assert_eq!(keys(&back.fence), keys(&set.fence));
    assert_eq!(keys(&back.rally), keys(&set.rally));
    assert_eq!(back.autopilot, Some(Autopilot::Px4));
}

#[test]
fn malformed_waypoints_get_one_line_errors_naming_the_line() {
    let good = write_mission(&sample(), MissionFormat::Waypoints).expect("write");
    let e = read_mission("QGC WPL 100\n", MissionFormat::Waypoints).expect_err("header");
    assert_eq!(
        e.to_string(),
        "line 1: bad header `QGC WPL 100`: expected `QGC WPL 110`"
    );
    let short = good.replacen("\t1\n", "\n", 2);
    let e = read_mission(&short, MissionFormat::Waypoints).expect_err("columns");
    assert_eq!(
        e.to_string(),
        "line 2: expected 12 tab-separated columns, got 11"
    );
    let nan_lat = good.replace("47.39780000", "abc");
    let e = read_mission(&nan_lat, MissionFormat::Waypoints).expect_err("number");
    assert_eq!(e.to_string(), "line 5 column 9 (lat): not a number: `abc`");
    let bad_frame = good.replacen("\t0\t16\t", "\tx\t16\t", 1);
    let e = read_mission(&bad_frame, MissionFormat::Waypoints).expect_err("frame");
    assert_eq!(
        e.to_string(),
        "line 2 column 3 (frame): not an integer in range: `x`"
    );
    let e = read_mission("", MissionFormat::Waypoints).expect_err("empty");
    assert!(e.to_string().starts_with("line 1: empty file"));
}

#[test]
fn waypoints_accept_unknown_commands_and_crlf() {
    let text = "QGC WPL 110\r\n0\t1\t0\t16\t0\t0\t0\t0\t47.1\t8.2\t400\t1\r\n1\t0\t2\t31000\t1\t2\t3\t4\t0\t0\t0\t1\r\n";
    let set = read_mission(text, MissionFormat::Waypoints).expect("read");
    assert_eq!(set.mission[1].command, 31000);
    assert_eq!(set.mission[0].x, 471_000_000);
}

#[test]
fn malformed_plans_name_the_missing_or_bad_key() {
    let good = write_mission(&sample(), MissionFormat::Plan).expect("write");
    let mut v: serde_json::Value = serde_json::from_str(&good).expect("json");
    let no_cmd = {
        let mut v = v.clone();
        v["mission"]["items"][3]
            .as_object_mut()
            .expect("obj")
            .remove("command");
        v.to_string()
    };
    let e = read_mission(&no_cmd, MissionFormat::Plan).expect_err("missing");
    assert_eq!(e.to_string(), "missing key `mission.items[3].command`");
    v["mission"]["items"][1]["params"] = serde_json::json!([1, 2]);
    let e = read_mission(&v.to_string(), MissionFormat::Plan).expect_err("params");
    assert_eq!(
        e.to_string(),
        "key `mission.items[1].params`: expected 7 params, got 2"
    );
    let e = read_mission("{\"fileType\": \"Plan\"}", MissionFormat::Plan).expect_err("mission");
    assert_eq!(e.to_string(), "missing key `mission`");
    let e = read_mission(
        "{\n  \"fileType\": \"Plan\",\n  oops\n}",
        MissionFormat::Plan,
    )
    .expect_err("syntax");
    assert!(e.to_string().starts_with("line 3 column 3: "), "{e}");
    let e = read_mission("{\"fileType\": \"Survey\"}", MissionFormat::Plan).expect_err("type");
    assert_eq!(
        e.to_string(),
        "key `fileType`: expected \"Plan\", got \"Survey\""
    );
}

#[test]
fn format_is_chosen_by_extension_or_name() {
    use std::path::Path;
    assert_eq!(
        MissionFormat::from_path(Path::new("a/m.waypoints")),
        Some(MissionFormat::Waypoints)
    );
    assert_eq!(
        MissionFormat::from_path(Path::new("m.PLAN")),
        Some(MissionFormat::Plan)
    );
    assert_eq!(
        MissionFormat::from_path(Path::new("m.geojson")),
        Some(MissionFormat::GeoJson)
    );
    assert_eq!(MissionFormat::from_path(Path::new("m.csv")), None);
    assert_eq!(MissionFormat::from_name("plan"), Some(MissionFormat::Plan));
    assert_eq!(MissionFormat::from_name("kml"), None);
}

// ---------------------------------------------------------------- properties

fn f32_any() -> impl Strategy<Value = f32> {
    prop_oneof![
        4 => any::<f32>().prop_filter("finite", |v| v.is_finite()),
        1 => Just(f32::NAN),
        1 => Just(0.0f32),
        1 => (-100i32..100).prop_map(|v| v as f32),
    ]
}

fn xy_any() -> impl Strategy<Value = i32> {
    prop_oneof![
        4 => -1_800_000_000i32..=1_800_000_000,
        1 => Just(INT_UNSET),
        1 => -1000i32..1000,
    ]
}

fn item_any() -> impl Strategy<Value = MissionItem> {
    (
        prop_oneof![
            Just(0u8),
            Just(2),
            Just(3),
            Just(5),
            Just(6),
            Just(1),
            any::<u8>()
        ],
        any::<u16>(),
        0u8..=1,
        [f32_any(), f32_any(), f32_any(), f32_any(), f32_any()],
        xy_any(),
        xy_any(),
    )
        .prop_map(|(frame, command, autocontinue, p, x, y)| MissionItem {
            autocontinue,
            param1: p[0],
            param2: p[1],
            param3: p[2],
            param4: p[3],
            x,
            y,
            z: p[4],
            ..MissionItem::new(frame, command)
        })
}

fn fence_any() -> impl Strategy<Value = Vec<MissionItem>> {
    let vertex = (
        -900_000_000i32..900_000_000,
        -1_800_000_000i32..1_800_000_000,
    );
    (
        prop::collection::vec(
            (any::<bool>(), prop::collection::vec(vertex.clone(), 3..6)),
            0..3,
        ),
        prop::collection::vec((any::<bool>(), vertex, 0.0f32..1000.0), 0..3),
    )
        .prop_map(|(polys, circles)| {
            let mut out = Vec::new();
            for (inc, verts) in polys {
                let command = if inc {
                    cmd::NAV_FENCE_POLYGON_VERTEX_INCLUSION
                } else {
                    cmd::NAV_FENCE_POLYGON_VERTEX_EXCLUSION
                };
                let n = verts.len() as f32;
                for (x, y) in verts {
                    out.push(MissionItem {
                        command,
                        param1: n,
                        current: 0,
                        z: 0.0,
                        ..home(x, y, 0.0)
                    });
                }
            }
            for (inc, (x, y), r) in circles {
                let command = if inc {
                    cmd::NAV_FENCE_CIRCLE_INCLUSION
                } else {
                    cmd::NAV_FENCE_CIRCLE_EXCLUSION
                };
                out.push(MissionItem {
                    command,
                    param1: r,
                    current: 0,
                    z: 0.0,
                    ..home(x, y, 0.0)
                });
            }
            for (i, it) in out.iter_mut().enumerate() {
                it.seq = i as u16;
            }
            out
        })
}

fn set_any() -> impl Strategy<Value = MissionSet> {
    (
        (
            -900_000_000i32..900_000_000,
            -1_800_000_000i32..1_800_000_000,
            -500.0f32..5000.0,
        ),
        prop::collection::vec(item_any(), 0..20),
        fence_any(),
        prop::collection::vec(
            (
                -900_000_000i32..900_000_000,
                -1_800_000_000i32..1_800_000_000,
                0.0f32..200.0,
            ),
            0..3,
        ),
        prop_oneof![
            Just(None),
            Just(Some(Autopilot::ArduPilot)),
            Just(Some(Autopilot::Px4))
        ],
    )
        .prop_map(|((hx, hy, hz), items, fence, rally, autopilot)| {
            let mut mission = vec![home(hx, hy, hz)];
            mission.extend(items);
            for (i, it) in mission.iter_mut().enumerate() {
                it.seq = i as u16;
            }
            let rally = rally
                .into_iter()
                .enumerate()
                .map(|(i, (x, y, z))| MissionItem {
                    seq: i as u16,
                    frame: frame::GLOBAL_RELATIVE_ALT,
                    command: cmd::NAV_RALLY_POINT,
                    current: 0,
                    z,
                    ..home(x, y, z)
                })
                .collect();
            MissionSet {
                autopilot,
                mission,
                fence,
                rally,
            }
        })
}

proptest! {
    #[test]
    fn every_latitude_integer_survives_the_waypoints_text(v in -1_800_000_000i32..=1_800_000_000) {
        let text = num::xy_text(frame::GLOBAL, v);
        let dec = text.split('.').nth(1).map(str::len);
        prop_assert_eq!(dec, Some(8));
        let back: f64 = text.parse().map_err(|_| TestCaseError::fail("parse"))?;
        prop_assert_eq!(num::param_to_xy(frame::GLOBAL, back), Ok(v));
    }

    #[test]
    fn waypoints_write_then_read_gives_the_same_items(set in set_any()) {
        let text = write_mission(&set, MissionFormat::Waypoints).map_err(|e| TestCaseError::fail(e.to_string()))?;
        let back = read_mission(&text, MissionFormat::Waypoints).map_err(|e| TestCaseError::fail(e.to_string()))?;
        if waypoints::is_fence_file(&set) {
            // no mission beyond home: the file holds the fence rows, as MAVProxy saves them
            prop_assert!(back.mission.is_empty());
            prop_assert_eq!(keys(&back.fence), keys(&mavproxy_rows(&set.fence)));
        } else {
            prop_assert_eq!(keys(&back.mission), keys(&set.mission));
        }
    }

    #[test]
    fn plan_write_then_read_gives_the_same_items(set in set_any()) {
        let text = write_mission(&set, MissionFormat::Plan).map_err(|e| TestCaseError::fail(e.to_string()))?;
        let back = read_mission(&text, MissionFormat::Plan).map_err(|e| TestCaseError::fail(e.to_string()))?;
        prop_assert_eq!(keys(&back.mission), keys(&set.mission));
        prop_assert_eq!(keys(&back.fence), keys(&set.fence));
        prop_assert_eq!(keys(&back.rally), keys(&set.rally));
        prop_assert_eq!(back.autopilot, set.autopilot);
    }

    #[test]
    fn random_text_never_panics_and_errors_are_one_line(text in "\\PC{0,200}", prefix in prop_oneof![Just(""), Just("QGC WPL 110\n"), Just("{\"fileType\":\"Plan\",\"mission\":")]) {
        let text = format!("{prefix}{text}");
        for f in [MissionFormat::Waypoints, MissionFormat::Plan, MissionFormat::GeoJson] {
            if let Err(e) = read_mission(&text, f) {
                let msg = e.to_string();
                prop_assert!(!msg.contains('\n'), "{}", msg);
                prop_assert!(!msg.ends_with('.'), "{}", msg);
            }
        }
    }

    #[test]
    fn mangled_waypoints_lines_never_panic(set in set_any(), cut in 0usize..2000, junk in "[0-9a-zA-Z\\t .-]{0,12}") {
        let text = write_mission(&set, MissionFormat::Waypoints).map_err(|e| TestCaseError::fail(e.to_string()))?;
        let cut = (0..=cut.min(text.len())).rev().find(|i| text.is_char_boundary(*i)).unwrap_or(0);
        let mangled = format!("{}{}{}", &text[..cut], junk, &text[cut..]);
        let _ = read_mission(&mangled, MissionFormat::Waypoints);
    }
}

// ---------------------------------------------------------------- from a plan

mod from_plan {
    use super::super::*;
    use crate::mission::build;
    use crate::mission::fixture::{plan, problem, servo};
    use crate::scenario::model::Autopilot;
    use serde_json::Value;

    #[test]
    fn plan_file_holds_mission_fence_and_rally_and_reads_back_the_same() {
        let p = problem(Autopilot::ArduPilot, servo());
        let b = build(&p, &plan(&p), None).expect("build");
        let text = write_plan_file(&p, &b);
        let v: Value = serde_json::from_str(&text).expect("json");
        assert_eq!(v["mission"]["firmwareType"], 3);
        assert_eq!(v["mission"]["cruiseSpeed"], 5.0);
        assert_eq!(v["geoFence"]["polygons"][0]["inclusion"], true);
        assert_eq!(
            v["geoFence"]["polygons"][0]["polygon"]
                .as_array()
                .map(Vec::len),
            Some(4)
        );
        assert_eq!(v["geoFence"]["polygons"][1]["inclusion"], false);
        assert_eq!(v["geoFence"]["circles"][0]["inclusion"], false);
        assert_eq!(v["rallyPoints"]["points"].as_array().map(Vec::len), Some(1));
        let back = read_mission(&text, MissionFormat::Plan).expect("read");
        assert_eq!(super::keys(&back.mission), super::keys(&b.set.mission));
        assert_eq!(super::keys(&back.fence), super::keys(&b.set.fence));
        assert_eq!(super::keys(&back.rally), super::keys(&b.set.rally));
        assert_eq!(
            write_mission(&back, MissionFormat::Plan).expect("rewrite"),
            text
        );
    }

    #[test]
    fn geojson_has_lon_lat_closed_ccw_rings_and_the_route() {
        let p = problem(Autopilot::ArduPilot, servo());
        let pl = plan(&p);
        let text = write_geojson(&p, &pl);
        let v: Value = serde_json::from_str(&text).expect("json");
        assert_eq!(v["type"], "FeatureCollection");
        let fs = v["features"].as_array().expect("features");
        let kind = |k: &str| {
            fs.iter()
                .filter(|f| f["properties"]["kind"] == k)
                .collect::<Vec<_>>()
        };
        let field = kind("field");
        let ring = field[0]["geometry"]["coordinates"][0]
            .as_array()
            .expect("ring");
        assert_eq!(ring.len(), 5, "closed");
        assert_eq!(ring[0], ring[4]);
        let lon = ring[0][0].as_f64().expect("lon");
        let lat = ring[0][1].as_f64().expect("lat");
        assert!(
            (lon - 8.0).abs() < 0.01 && (lat - 47.0).abs() < 0.01,
            "[lon, lat] order"
        );
        let area: f64 = ring
            .windows(2)
            .map(|w| {
                w[0][0].as_f64().unwrap_or(0.0) * w[1][1].as_f64().unwrap_or(0.0)
                    - w[1][0].as_f64().unwrap_or(0.0) * w[0][1].as_f64().unwrap_or(0.0)
            })
            .sum();
        assert!(area > 0.0, "counter-clockwise");
        assert_eq!(kind("obstacle").len(), 2);
        assert_eq!(kind("margin").len(), 2);
        let sprays = kind("spray_point");
        assert_eq!(sprays.len(), 2);
        assert_eq!(sprays[0]["properties"]["order"], 1);
        assert_eq!(sprays[0]["properties"]["id"], "P1");
        let route = kind("route");
        assert_eq!(route[0]["geometry"]["type"], "LineString");
        assert_eq!(
            route[0]["geometry"]["coordinates"].as_array().map(Vec::len),
            Some(pl.route().len())
        );
        let decimals = text
            .lines()
            .filter_map(|l| {
                l.trim()
                    .trim_end_matches(',')
                    .split('.')
                    .nth(1)
                    .map(str::len)
            })
            .max();
        assert!(decimals.unwrap_or(0) <= 7, "7 decimals at most");
    }

    #[test]
    fn geojson_reads_back_as_the_route_with_a_loiter_per_spray_point() {
        let p = problem(Autopilot::ArduPilot, servo());
        let pl = plan(&p);
        let set = read_mission(&write_geojson(&p, &pl), MissionFormat::GeoJson).expect("read");
        let cmds: Vec<u16> = set.mission.iter().map(|i| i.command).collect();
        assert_eq!(cmds, vec![16, 22, 16, 19, 16, 16, 16, 19, 16, 20]);
        assert_eq!(set.mission[3].param1, 2.0);
        assert!(set
            .fence
            .iter()
            .any(|i| i.command == crate::mission::cmd::NAV_FENCE_POLYGON_VERTEX_INCLUSION));
        crate::mission::check_file(&set).expect("the route passes the file checks");
    }
}

#[test]
fn table_names_commands_and_marks_pump_switches() {
    let t = mission_table(&sample());
    assert!(t.starts_with("autopilot: px4\nmission (5 items)\n"), "{t}");
    assert!(t.contains("NAV_TAKEOFF") && t.contains("GLOBAL_RELATIVE_ALT"));
    let act = t
        .lines()
        .find(|l| l.contains("DO_SET_ACTUATOR"))
        .expect("row");
    // the only actuator command is also the last: inferred as OFF
    assert!(act.ends_with("pump OFF"), "{act}");
}

/// Replaces the `pick`-th node (in a depth-first walk) of `v` with `junk`.
fn replace_node(v: &mut serde_json::Value, pick: &mut usize, junk: &serde_json::Value) -> bool {
    if *pick == 0 {
        *v = junk.clone();
        return true;
    }
    *pick -= 1;
    match v {
        serde_json::Value::Array(a) => a.iter_mut().any(|c| replace_node(c, pick, junk)),
        serde_json::Value::Object(o) => o.values_mut().any(|c| replace_node(c, pick, junk)),
        _ => false,
    }
}

proptest! {
    #[test]
    fn a_plan_with_any_value_replaced_reads_or_fails_with_one_line_naming_a_key(
        pick in 0usize..400,
        junk in prop_oneof![
            Just(serde_json::Value::Null),
            Just(serde_json::json!("x")),
            Just(serde_json::json!(-1)),
            Just(serde_json::json!(1e300)),
            Just(serde_json::json!([])),
            Just(serde_json::json!({})),
            Just(serde_json::json!(true)),
        ],
    ) {
        let text = write_mission(&sample(), MissionFormat::Plan).map_err(|e| TestCaseError::fail(e.to_string()))?;
        let mut v: serde_json::Value = serde_json::from_str(&text).map_err(|e| TestCaseError::fail(e.to_string()))?;
        let mut k = pick;
        replace_node(&mut v, &mut k, &junk);
        if let Err(e) = read_mission(&v.to_string(), MissionFormat::Plan) {
            let msg = e.to_string();
            prop_assert!(!msg.contains('\n'));
            prop_assert!(msg.contains('`'), "names a key: {}", msg);
        }
    }
}

// ---------------------------------------------------------------- files from other tools

/// A `.waypoints` file from rows of 12 columns given as text with spaces.
fn wpl(rows: &[&str]) -> String {
    let mut s = String::from("QGC WPL 110\n");
    for r in rows {
        s.push_str(&r.split_whitespace().collect::<Vec<_>>().join("\t"));
        s.push('\n');
    }
    s
}

/// Items compare without `current` (a `.plan` sets it on row 0 only).
fn keys_but_current(items: &[MissionItem]) -> Vec<Key> {
    items
        .iter()
        .map(|it| key(&MissionItem { current: 0, ..*it }))
        .collect()
}

/// What a `.waypoints` file holds, in file order: its mission, or its fence rows.
fn file_rows(set: &MissionSet) -> Vec<MissionItem> {
    if set.mission.is_empty() {
        set.fence.clone()
    } else {
        set.mission.clone()
    }
}

/// The rows of a first and a last file, and the notes between.
type RoundTrip = (Vec<MissionItem>, Vec<MissionItem>, Vec<String>);

/// `.waypoints` -> `.plan` -> `.waypoints`: the rows of the first file and
/// of the last, and the notes of the `.plan` writer.
fn through_plan(text: &str) -> Result<RoundTrip, String> {
    let first = read_mission(text, MissionFormat::Waypoints).map_err(|e| e.to_string())?;
    let (plan, notes) =
        write_mission_noted(&first, MissionFormat::Plan).map_err(|e| e.to_string())?;
    let mid = read_mission(&plan, MissionFormat::Plan).map_err(|e| e.to_string())?;
    let again = write_mission(&mid, MissionFormat::Waypoints).map_err(|e| e.to_string())?;
    let last = read_mission(&again, MissionFormat::Waypoints).map_err(|e| e.to_string())?;
    Ok((file_rows(&first), file_rows(&last), notes))
}

const HOME_MP: &str = "0 1 0 16 0 0 0 0 47.39774180 8.54559390 488.5 1";
const HOME_MAVPROXY: &str = "0 0 0 16 0 0 0 0 -35.36326200 149.16523000 584.08 1";

#[test]
fn a_skipping_seq_column_is_renumbered_in_file_order_with_one_note_naming_the_line() {
    let text = wpl(&[
        HOME_MP,
        "1 0 3 22 0 0 0 0 0 0 10 1",
        "2 0 3 16 0 0 0 0 47.39784180 8.54559390 10 1",
        "4 0 3 16 0 0 0 0 47.39794180 8.54569390 10 1",
        "5 0 3 16 0 0 0 0 47.39794180 8.54579390 10 1",
        "9 0 3 20 0 0 0 0 0 0 0 1",
    ]);
    let (set, notes) = read_mission_noted(&text, MissionFormat::Waypoints).expect("read");
    let seqs: Vec<u16> = set.mission.iter().map(|i| i.seq).collect();
    assert_eq!(seqs, vec![0, 1, 2, 3, 4, 5]);
    assert_eq!(set.mission[3].x, 473_979_418, "row order kept");
    assert_eq!(notes.len(), 1, "{notes:?}");
    assert!(
        notes[0].starts_with("line 5: seq 4 renumbered to 3"),
        "{}",
        notes[0]
    );
    // written back numbered 0..5
    let back = write_mission(&set, MissionFormat::Waypoints).expect("write");
    let firsts: Vec<&str> = back
        .lines()
        .skip(1)
        .filter_map(|l| l.split('\t').next())
        .collect();
    assert_eq!(firsts, vec!["0", "1", "2", "3", "4", "5"]);
    // a file in order says nothing
    let (_, quiet) = read_mission_noted(&back, MissionFormat::Waypoints).expect("read");
    assert!(quiet.is_empty(), "{quiet:?}");
}

#[test]
fn out_of_order_and_repeated_seqs_are_renumbered_too() {
    let text = wpl(&[
        HOME_MP,
        "2 0 3 16 0 0 0 0 47.39784180 8.54559390 10 1",
        "1 0 3 16 0 0 0 0 47.39794180 8.54569390 10 1",
        "1 0 3 16 0 0 0 0 47.39794180 8.54579390 10 1",
    ]);
    let (set, notes) = read_mission_noted(&text, MissionFormat::Waypoints).expect("read");
    let ys: Vec<i32> = set.mission.iter().map(|i| i.y).collect();
    assert_eq!(ys, vec![85_455_939, 85_455_939, 85_456_939, 85_457_939]);
    assert_eq!(notes.len(), 1, "{notes:?}");
    assert!(
        notes[0].starts_with("line 3: seq 2 renumbered to 1"),
        "{}",
        notes[0]
    );
}

#[test]
fn a_do_jump_whose_target_row_moved_gets_its_own_note() {
    let text = wpl(&[
        HOME_MP,
        "1 0 3 22 0 0 0 0 0 0 10 1",
        "3 0 3 16 0 0 0 0 47.39784180 8.54559390 10 1",
        "4 0 2 177 3 2 0 0 0 0 0 1",
    ]);
    let (set, notes) = read_mission_noted(&text, MissionFormat::Waypoints).expect("read");
    assert_eq!(set.mission[3].param1, 3.0, "the jump keeps its number");
    assert_eq!(notes.len(), 2, "{notes:?}");
    assert!(
        notes[1].starts_with("line 5: DO_JUMP to 3") && notes[1].contains("line 4, now item 2"),
        "{}",
        notes[1]
    );
}

#[test]
fn a_fence_only_file_becomes_a_plan_geofence_with_no_items_and_back_the_same_rows() {
    // as MAVProxy saves a fence: no home row, current 0, autocontinue 0
    let text = wpl(&[
        "0 0 0 5001 4 0 0 0 47.39700000 8.54500000 0 0",
        "1 0 0 5001 4 0 0 0 47.39700000 8.54700000 0 0",
        "2 0 0 5001 4 0 0 0 47.39900000 8.54700000 0 0",
        "3 0 0 5001 4 0 0 0 47.39900000 8.54500000 0 0",
        "4 0 0 5002 3 0 0 0 47.39800000 8.54550000 0 0",
        "5 0 0 5002 3 0 0 0 47.39810000 8.54560000 0 0",
        "6 0 0 5002 3 0 0 0 47.39800000 8.54570000 0 0",
        "7 0 0 5003 250 0 0 0 47.39800000 8.54600000 0 0",
        "8 0 0 5004 12.5 0 0 0 47.39850000 8.54650000 0 0",
    ]);
    let set = read_mission(&text, MissionFormat::Waypoints).expect("read");
    assert!(set.mission.is_empty(), "fence rows are not mission items");
    assert_eq!(set.fence.len(), 9);
    let (plan, notes) = write_mission_noted(&set, MissionFormat::Plan).expect("plan");
    let v: serde_json::Value = serde_json::from_str(&plan).expect("json");
    assert_eq!(v["mission"]["items"].as_array().map(Vec::len), Some(0));
    assert_eq!(
        v["mission"]["plannedHomePosition"],
        serde_json::json!([47.397, 8.545, 0.0])
    );
    let polys = &v["geoFence"]["polygons"];
    assert_eq!(polys[0]["inclusion"], true);
    assert_eq!(polys[0]["polygon"].as_array().map(Vec::len), Some(4));
    assert_eq!(polys[1]["inclusion"], false);
    assert_eq!(polys[1]["polygon"][1], serde_json::json!([47.3981, 8.5456]));
    let circles = &v["geoFence"]["circles"];
    assert_eq!(circles[0]["inclusion"], true);
    assert_eq!(circles[0]["circle"]["radius"], 250.0);
    assert_eq!(circles[1]["inclusion"], false);
    assert_eq!(notes.len(), 1, "{notes:?}");
    assert!(
        notes[0].contains("planned home is the first fence vertex (47.39700000, 8.54500000)"),
        "{}",
        notes[0]
    );
    // and back: the same rows, with no home row
    let back_set = read_mission(&plan, MissionFormat::Plan).expect("read plan");
    let (again, notes) = write_mission_noted(&back_set, MissionFormat::Waypoints).expect("wpl");
    assert_eq!(again, text);
    assert!(notes.is_empty(), "home is the first vertex: {notes:?}");
}

#[test]
fn a_fence_file_keeps_its_return_point_as_breach_return() {
    let text = wpl(&[
        "0 0 0 5000 0 0 0 0 47.39800000 8.54600000 20 0",
        "1 0 0 5001 3 0 0 0 47.39700000 8.54500000 0 0",
        "2 0 0 5001 3 0 0 0 47.39700000 8.54700000 0 0",
        "3 0 0 5001 3 0 0 0 47.39900000 8.54700000 0 0",
    ]);
    let set = read_mission(&text, MissionFormat::Waypoints).expect("read");
    let (plan, notes) = write_mission_noted(&set, MissionFormat::Plan).expect("plan");
    let v: serde_json::Value = serde_json::from_str(&plan).expect("json");
    assert_eq!(
        v["geoFence"]["breachReturn"],
        serde_json::json!([47.398, 8.546, 20.0])
    );
    assert!(
        notes.iter().any(|n| n.contains("reordered")),
        "the return point moves after the polygon: {notes:?}"
    );
    let back = read_mission(&plan, MissionFormat::Plan).expect("read plan");
    let cmds: Vec<u16> = back.fence.iter().map(|i| i.command).collect();
    assert_eq!(cmds, vec![5001, 5001, 5001, 5000]);
    assert_eq!(back.fence[3].z, 20.0);
}

#[test]
fn a_plan_of_a_mission_without_a_fence_return_point_has_no_breach_return() {
    let text = write_mission(&sample(), MissionFormat::Plan).expect("plan");
    let v: serde_json::Value = serde_json::from_str(&text).expect("json");
    assert!(v["geoFence"].get("breachReturn").is_none());
}

#[test]
fn a_plan_says_what_it_cannot_keep_of_an_unusual_home_row() {
    let mut set = sample();
    set.mission[0].frame = frame::GLOBAL_RELATIVE_ALT;
    let (_, notes) = write_mission_noted(&set, MissionFormat::Plan).expect("plan");
    assert_eq!(notes.len(), 1, "{notes:?}");
    assert!(notes[0].starts_with("row 0 (home) keeps only its position"));
    let (_, notes) = write_mission_noted(&sample(), MissionFormat::Plan).expect("plan");
    assert!(notes.is_empty(), "{notes:?}");
}

/// Small files as Mission Planner, MAVProxy and people write them: each
/// survives `.waypoints` -> `.plan` -> `.waypoints` item for item (the
/// `current` column aside), and the `.plan` writer reports no loss.
#[test]
fn varied_small_files_survive_waypoints_plan_waypoints_item_for_item() {
    let files: Vec<(&str, String)> = vec![
        ("home only", wpl(&[HOME_MP])),
        (
            "mission planner survey with speed, servo and loiter",
            wpl(&[
                HOME_MP,
                "1 0 3 22 15 0 0 0 0 0 20 1",
                "2 0 3 178 1 7.5 -1 0 0 0 0 1",
                "3 0 3 16 2 0.3 0 NaN 47.39784180 8.54559390 20 1",
                "4 0 0 183 9 1900 0 0 0 0 0 1",
                "5 0 3 19 3 0 1 0 47.39784180 8.54559390 20 1",
                "6 0 0 183 9 1100 0 0 0 0 0 1",
                "7 0 3 20 0 0 0 0 0 0 0 1",
            ]),
        ),
        (
            "mavproxy home, commands other tools use, terrain and AMSL frames",
            wpl(&[
                HOME_MAVPROXY,
                "1 0 3 84 0 0 0 0 0 0 30 1",
                "2 0 10 16 0 0 0 0 -35.36200000 149.16500000 25 1",
                "3 0 0 31 0 1 0 0 -35.36250000 149.16550000 610.5 1",
                "4 0 3 115 90 20 1 0 0 0 0 1",
                "5 0 3 211 1 1 0 0 0 0 0 1",
                "6 0 3 189 0 0 0 0 -35.36300000 149.16500000 0 1",
                "7 0 3 82 0 0 0 0 -35.36310000 149.16510000 15 1",
                "8 0 2 177 2 3 0 0 0 0 0 1",
                "9 0 3 21 0 0 0 0 -35.36326200 149.16523000 0 1",
            ]),
        ),
        (
            "rover sprayer pattern with DO items in frame 0 and autocontinue 0",
            wpl(&[
                "0 0 0 16 0 0 0 0 40.07137500 -105.22978900 -0.02 1",
                "1 0 3 16 0 0 0 0 40.07136400 -105.23044000 100 1",
                "2 0 0 216 1 0 0 0 0 0 0 1",
                "3 0 3 16 0 0 0 0 40.07131900 -105.23033100 100 0",
                "4 0 0 216 0 0 0 0 0 0 0 1",
            ]),
        ),
        (
            "px4 actuator with NaN and a local frame item",
            wpl(&[
                HOME_MP,
                "1 0 3 22 0 0 0 NaN 47.39774180 8.54559390 5 1",
                "2 0 2 187 1 NaN NaN NaN NaN NaN 0 1",
                "3 0 1 16 0 0 0 0 12.50000 -3.25000 -5 1",
                "4 0 2 187 -1 NaN NaN NaN NaN NaN 0 1",
                "5 0 6 21 0 0 0 0 47.39774180 8.54559390 0 1",
            ]),
        ),
        (
            "seq column that skips numbers",
            wpl(&[
                HOME_MP,
                "1 0 3 22 0 0 0 0 0 0 10 1",
                "3 0 3 16 0 0 0 0 47.39784180 8.54559390 10 1",
                "7 0 3 20 0 0 0 0 0 0 0 1",
            ]),
        ),
        (
            "mavproxy fence: inclusion polygon and circle",
            wpl(&[
                "0 0 0 5001 3 0 0 0 -35.36000000 149.16000000 0 0",
                "1 0 0 5001 3 0 0 0 -35.36000000 149.17000000 0 0",
                "2 0 0 5001 3 0 0 0 -35.37000000 149.17000000 0 0",
                "3 0 0 5003 300 0 0 0 -35.36300000 149.16500000 0 0",
            ]),
        ),
        (
            "mavproxy fence: one exclusion circle",
            wpl(&["0 0 0 5004 20 0 0 0 40.07243000 -105.22800400 0 0"]),
        ),
    ];
    for (name, text) in &files {
        let (first, last, notes) = through_plan(text).unwrap_or_else(|e| panic!("{name}: {e}"));
        assert!(!first.is_empty(), "{name}: read nothing");
        assert_eq!(keys_but_current(&last), keys_but_current(&first), "{name}");
        let losses: Vec<&String> = notes
            .iter()
            .filter(|n| !n.contains("planned home is the first fence vertex"))
            .collect();
        assert!(losses.is_empty(), "{name}: {losses:?}");
    }
}

proptest! {
    #[test]
    fn every_waypoints_file_survives_a_plan_item_for_item(set in set_any()) {
        let text = write_mission(&set, MissionFormat::Waypoints).map_err(|e| TestCaseError::fail(e.to_string()))?;
        let (first, last, _) = through_plan(&text).map_err(TestCaseError::fail)?;
        prop_assert_eq!(keys_but_current(&last), keys_but_current(&first));
    }
}
