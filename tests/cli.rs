//! The `sprayplan` binary as an operator uses it: exit statuses, one-line
//! errors naming the file, whole-or-nothing outputs, byte-identical reruns.

use std::path::{Path, PathBuf};
mod common;
use common::*;

/// A small valid scenario, edited by each bad-input case.
const GOOD: &str = r#"{
  "name": "t",
  "origin": {"lat": 47.397742, "lon": 8.545594, "alt": 488.0},
  "frame": "enu",
  "field": {"boundary": [[0, 0], [200, 0], [200, 200], [0, 200]]},
  "home": [5, 5],
  "spray_points": [
    {"id": "P1", "at": [50, 150], "hover_s": 2.0},
    {"id": "P2", "at": [150, 150], "hover_s": 2.0},
    {"id": "P3", "at": [150, 40], "hover_s": 1.5}
  ],
  "obstacles": [
    {"id": "barn", "polygon": [[90, 120], [110, 120], [110, 180], [90, 180]], "height": 12.0}
  ],
  "vehicle": {"autopilot": "ardupilot", "altitude": 5.0, "speed": 5.0,
              "pump": {"method": "servo", "channel": 9, "on_pwm": 1900, "off_pwm": 1100}},
  "planner": {"seed": 1, "safety_margin": 2.0, "iterations": 20}
}"#;

fn write(dir: &Path, name: &str, text: &str) -> PathBuf {
    let p = dir.join(name);
    std::fs::write(&p, text).expect("write scenario");
    p
}

#[test]
fn plan_writes_every_output_and_says_what_it_wrote() {
    let d = tempdir();
    let s = write(d.path(), "s.json", GOOD);
    let out = d.path().join("m.waypoints");
    let o = run(&[
        "plan",
        s.to_str().unwrap(),
        "-o",
        out.to_str().unwrap(),
        "--plan",
        d.path().join("m.plan").to_str().unwrap(),
        "--geojson",
        d.path().join("m.geojson").to_str().unwrap(),
        "--report",
        d.path().join("r.json").to_str().unwrap(),
        "--svg",
        d.path().join("r.svg").to_str().unwrap(),
        "--convergence",
        d.path().join("c.svg").to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let stdout = String::from_utf8_lossy(&o.stdout);
    assert!(stdout.contains("SERVO9_FUNCTION = 0"), "{stdout}");
    assert!(
        stdout.contains("rounded up"),
        "1.5 s hover is rounded up for ArduPilot: {stdout}"
    );
    let wp = std::fs::read_to_string(&out).unwrap();
    assert!(wp.starts_with("QGC WPL 110\n"));
    let report: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(d.path().join("r.json")).unwrap()).unwrap();
    let order = report["order"].as_array().unwrap();
    assert_eq!(order.len(), 3);
    for key in [
        "route",
        "length_m",
        "legs",
        "fitness",
        "convergence",
        "planning_ms",
    ] {
        assert!(report.get(key).is_some(), "report lacks {key}");
    }
    // The leg between P1 and P2 crosses the barn: it must be detoured.
    assert!(report["legs"]
        .as_array()
        .unwrap()
        .iter()
        .any(|l| l["detoured"] == true));
    for f in ["m.plan", "m.geojson", "r.svg", "c.svg"] {
        assert!(
            std::fs::metadata(d.path().join(f)).unwrap().len() > 100,
            "{f}"
        );
    }
}

#[test]
fn same_scenario_and_seed_give_byte_identical_files() {
    let d = tempdir();
    let s = write(d.path(), "s.json", GOOD);
    let mut runs = Vec::new();
    for i in 0..2 {
        let dir = d.path().join(format!("run{i}"));
        std::fs::create_dir(&dir).unwrap();
        let o = run(&[
            "plan",
            s.to_str().unwrap(),
            "-q",
            "-o",
            dir.join("m.waypoints").to_str().unwrap(),
            "--plan",
            dir.join("m.plan").to_str().unwrap(),
            "--geojson",
            dir.join("m.geojson").to_str().unwrap(),
            "--svg",
            dir.join("r.svg").to_str().unwrap(),
        ]);
        assert!(o.status.success(), "{}", stderr(&o));
        runs.push(dir);
    }
    for f in ["m.waypoints", "m.plan", "m.geojson", "r.svg"] {
        let a = std::fs::read(runs[0].join(f)).unwrap();
        let b = std::fs::read(runs[1].join(f)).unwrap();
        assert_eq!(a, b, "{f} differs between two identical runs");
    }
}

/// Each bad input: exit 2, one line on stderr naming the file and the fault,
/// no panic, and no output file left behind.
#[test]
fn bad_scenarios_exit_2_with_one_line_naming_file_and_fault() {
    let cases: &[(&str, &str, &str)] = &[
        ("{ not json", "", "s.json"),
        (r#""hover_s": 2.0}"#, r#""hover_s": -1.0}"#, "hover_s"),
        (
            r#""name": "t","#,
            r#""name": "t", "colour": "red","#,
            "colour",
        ),
        (r#""home": [5, 5],"#, "", "home"),
        (r#""altitude": 5.0"#, r#""altitude": -5.0"#, "altitude"),
        (r#""lat": 47.397742"#, r#""lat": 97.0"#, "lat"),
        (r#"[50, 150]"#, r#"[500, 150]"#, "P1"),
        (r#"[50, 150]"#, r#"[100, 150]"#, "barn"),
        (r#""id": "P2""#, r#""id": "P1""#, "P1"),
        (
            r#"[[0, 0], [200, 0], [200, 200], [0, 200]]"#,
            r#"[[0, 0], [200, 200], [200, 0], [0, 200]]"#,
            "simple",
        ),
        (
            r#""autopilot": "ardupilot""#,
            r#""autopilot": "px4""#,
            "px4",
        ),
    ];
    for (from, to, expect) in cases {
        let d = tempdir();
        let text = if to.is_empty() && from.starts_with('{') {
            from.to_string()
        } else {
            assert!(GOOD.contains(from), "case pattern {from} not in GOOD");
            GOOD.replacen(from, to, 1)
        };
        let s = write(d.path(), "s.json", &text);
        let out = d.path().join("m.waypoints");
        let o = run(&["plan", s.to_str().unwrap(), "-o", out.to_str().unwrap()]);
        let err = stderr(&o);
        assert_eq!(o.status.code(), Some(2), "case {expect}: {err}");
        assert_eq!(err.trim_end().lines().count(), 1, "case {expect}: {err}");
        assert!(err.starts_with("error: "), "case {expect}: {err}");
        assert!(
            err.contains("s.json"),
            "case {expect}: names the file: {err}"
        );
        assert!(err.contains(expect), "case {expect}: {err}");
        assert!(!err.contains("panicked"), "case {expect}: {err}");
        assert!(!out.exists(), "case {expect}: an output file was written");
    }
}

#[test]
fn walled_in_spray_point_is_refused_naming_it() {
    let d = tempdir();
    // Four walls around P3 (150, 40), taller than the spray altitude.
    let walled = GOOD.replace(
        r#"{"id": "barn", "polygon": [[90, 120], [110, 120], [110, 180], [90, 180]], "height": 12.0}"#,
        r#"{"id": "south", "polygon": [[130, 20], [170, 20], [170, 25], [130, 25]], "height": 12.0},
           {"id": "north", "polygon": [[130, 55], [170, 55], [170, 60], [130, 60]], "height": 12.0},
           {"id": "west", "polygon": [[130, 25], [135, 25], [135, 55], [130, 55]], "height": 12.0},
           {"id": "east", "polygon": [[165, 25], [170, 25], [170, 55], [165, 55]], "height": 12.0}"#,
    );
    assert_ne!(walled, GOOD);
    let s = write(d.path(), "s.json", &walled);
    let o = run(&["plan", s.to_str().unwrap()]);
    let err = stderr(&o);
    assert_eq!(o.status.code(), Some(2), "{err}");
    assert!(err.contains("P3") && err.contains("reached"), "{err}");
}

#[test]
fn unknown_output_extension_is_bad_input_and_writes_nothing() {
    let d = tempdir();
    let s = write(d.path(), "s.json", GOOD);
    let out = d.path().join("m.kml");
    let o = run(&["plan", s.to_str().unwrap(), "-o", out.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert!(stderr(&o).contains("m.kml"));
    assert!(!out.exists());
}

#[test]
fn show_and_convert_round_trip_a_mission() {
    let d = tempdir();
    let s = write(d.path(), "s.json", GOOD);
    let wp = d.path().join("m.waypoints");
    let o = run(&[
        "plan",
        s.to_str().unwrap(),
        "-q",
        "-o",
        wp.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let plan = d.path().join("m.plan");
    let back = d.path().join("back.waypoints");
    let o = run(&["convert", wp.to_str().unwrap(), plan.to_str().unwrap()]);
    assert!(o.status.success(), "{}", stderr(&o));
    let o = run(&["convert", plan.to_str().unwrap(), back.to_str().unwrap()]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert_eq!(
        std::fs::read_to_string(&wp).unwrap(),
        std::fs::read_to_string(&back).unwrap(),
        ".waypoints -> .plan -> .waypoints changed the mission"
    );
    let o = run(&["show", plan.to_str().unwrap()]);
    assert!(o.status.success(), "{}", stderr(&o));
    let table = String::from_utf8_lossy(&o.stdout);
    assert!(
        table.contains("DO_SET_SERVO") && table.contains("NAV_LOITER_TIME"),
        "{table}"
    );
}

#[test]
fn malformed_waypoints_file_is_bad_input_naming_the_line() {
    let d = tempdir();
    let wp = write(
        d.path(),
        "m.waypoints",
        "QGC WPL 110\n0\t1\t0\t16\t0\t0\t0\t0\t47.0\t8.0\t488\t1\n1\t0\t3\t16\t0\t0\t0\n",
    );
    let o = run(&["show", wp.to_str().unwrap()]);
    let err = stderr(&o);
    assert_eq!(o.status.code(), Some(2), "{err}");
    assert!(
        err.contains("m.waypoints") && err.contains("line 3"),
        "{err}"
    );
    let o = run(&["show", repo("Cargo.toml").to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
}

// ------------------------------------------------- mission files from other tools

/// A `.waypoints` file from rows written with spaces between the 12 columns.
fn wpl(dir: &Path, name: &str, rows: &[&str]) -> PathBuf {
    let mut s = String::from("QGC WPL 110\n");
    for r in rows {
        s.push_str(&r.split_whitespace().collect::<Vec<_>>().join("\t"));
        s.push('\n');
    }
    write(dir, name, &s)
}

#[test]
fn a_skipping_seq_column_is_accepted_renumbered_and_said_once_on_stderr() {
    let d = tempdir();
    let wp = wpl(
        d.path(),
        "gaps.waypoints",
        &[
            "0 1 0 16 0 0 0 0 47.39774180 8.54559390 488 1",
            "1 0 3 22 0 0 0 0 0 0 10 1",
            "2 0 3 16 0 0 0 0 47.39784180 8.54559390 10 1",
            "4 0 3 16 0 0 0 0 47.39794180 8.54569390 10 1",
            "6 0 3 16 0 0 0 0 47.39794180 8.54579390 10 1",
            "7 0 3 20 0 0 0 0 0 0 0 1",
        ],
    );
    let o = run(&["show", wp.to_str().unwrap()]);
    let err = stderr(&o);
    assert_eq!(o.status.code(), Some(0), "{err}");
    let notes: Vec<&str> = err.lines().filter(|l| l.contains("renumbered")).collect();
    assert_eq!(notes.len(), 1, "said once: {err}");
    assert!(
        notes[0].starts_with("note: ") && notes[0].contains("gaps.waypoints: line 5: seq 4"),
        "{err}"
    );
    let table = stdout(&o);
    assert!(table.contains("mission (6 items)"), "{table}");
    // convert writes it numbered in file order
    let out = d.path().join("fixed.waypoints");
    let o = run(&["convert", wp.to_str().unwrap(), out.to_str().unwrap()]);
    assert!(o.status.success(), "{}", stderr(&o));
    let seqs: Vec<String> = std::fs::read_to_string(&out)
        .unwrap()
        .lines()
        .skip(1)
        .map(|l| l.split('\t').next().unwrap_or("").to_string())
        .collect();
    assert_eq!(seqs, ["0", "1", "2", "3", "4", "5"]);
}

#[test]
fn show_names_the_commands_other_tools_write() {
    let d = tempdir();
    let wp = wpl(
        d.path(),
        "vtol.waypoints",
        &[
            "0 0 0 16 0 0 0 0 -35.36326200 149.16523000 584 1",
            "1 0 3 84 0 0 0 0 0 0 30 1",
            "2 0 3 115 90 20 1 0 0 0 0 1",
            "3 0 3 31 0 1 0 0 -35.36250000 149.16550000 40 1",
            "4 0 3 211 1 1 0 0 0 0 0 1",
            "5 0 3 189 0 0 0 0 0 0 0 1",
            "6 0 3 21 0 0 0 0 -35.36326200 149.16523000 0 1",
        ],
    );
    let o = run(&["show", wp.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    let table = stdout(&o);
    for name in [
        "NAV_VTOL_TAKEOFF",
        "CONDITION_YAW",
        "NAV_LOITER_TO_ALT",
        "DO_GRIPPER",
        "DO_LAND_START",
        "NAV_LAND",
    ] {
        assert!(table.contains(name), "{name}: {table}");
    }
    assert!(!table.contains("CMD_"), "{table}");
}

/// Modelled on a rover sprayer test: DO_SPRAYER on, drive to other
/// waypoints, off. `show` is a viewer: the table, the findings, exit 0; it
/// knows a mission that sprays while moving (issue 10) and finds only what
/// is wrong for one: a pump on during a takeoff, landing or return.
#[test]
fn show_lists_the_findings_of_a_mission_that_sprays_while_moving_and_exits_0() {
    let d = tempdir();
    let wp = wpl(
        d.path(),
        "rover-spray.waypoints",
        &[
            "0 0 0 16 0 0 0 0 47.39774180 8.54559390 488 1",
            "1 0 3 16 0 0 0 0 47.39774180 8.54569390 5 1",
            "2 0 0 216 1 0 0 0 0 0 0 1",
            "3 0 3 16 0 0 0 0 47.39784180 8.54579390 5 1",
            "4 0 3 16 0 0 0 0 47.39794180 8.54579390 5 1",
            "5 0 0 216 0 0 0 0 0 0 0 1",
            "6 0 3 16 0 0 0 0 47.39794180 8.54579390 5 1",
        ],
    );
    let o = run(&["show", wp.to_str().unwrap()]);
    let out = stdout(&o);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    assert!(
        out.contains("DO_SPRAYER") && out.contains("pump ON"),
        "{out}"
    );
    assert!(
        out.contains(
            "checks: a mission that sprays while moving: pump on only along waypoint legs"
        ),
        "{out}"
    );
    assert!(out.contains(": ok"), "{out}");
    // the same with the pump left on into the return home: one finding
    let rtl = wpl(
        d.path(),
        "on-into-rtl.waypoints",
        &[
            "0 0 0 16 0 0 0 0 47.39774180 8.54559390 488 1",
            "1 0 3 16 0 0 0 0 47.39774180 8.54569390 5 1",
            "2 0 0 216 1 0 0 0 0 0 0 1",
            "3 0 3 16 0 0 0 0 47.39784180 8.54579390 5 1",
            "4 0 3 20 0 0 0 0 0 0 0 1",
            "5 0 0 216 0 0 0 0 0 0 0 1",
        ],
    );
    let o = run(&["show", rtl.to_str().unwrap()]);
    let out = stdout(&o);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    assert!(out.contains("checks: 1 finding(s):"), "{out}");
    assert!(
        out.contains("  item 4: the pump is on during a takeoff, landing or return (command 20)"),
        "{out}"
    );
    // more than one finding: every one is listed (pump never switched off)
    let wp2 = wpl(
        d.path(),
        "never-off.waypoints",
        &[
            "0 0 0 16 0 0 0 0 47.39774180 8.54559390 488 1",
            "1 0 3 16 0 0 0 0 47.39774180 8.54569390 5 1",
            "2 0 0 216 1 0 0 0 0 0 0 1",
            "3 0 3 16 0 0 0 0 47.39784180 8.54579390 5 1",
            "4 0 0 216 0.5 0 0 0 0 0 0 1",
            "5 0 3 21 0 0 0 0 0 0 0 1",
        ],
    );
    let o = run(&["show", wp2.to_str().unwrap()]);
    let out = stdout(&o);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    assert!(out.contains("checks: 3 finding(s):"), "{out}");
    for what in [
        "item 4: pump command sets a value",
        "item 5: the pump is on during a takeoff, landing or return (command 21)",
        "item 5: the pump is still on when the mission ends",
    ] {
        assert!(out.contains(what), "{what}: {out}");
    }
}

#[test]
fn a_fence_only_file_converts_to_a_plan_geofence_and_back_to_the_same_rows() {
    let d = tempdir();
    let rows = [
        "0 0 0 5001 4 0 0 0 47.39700000 8.54500000 0 0",
        "1 0 0 5001 4 0 0 0 47.39700000 8.54700000 0 0",
        "2 0 0 5001 4 0 0 0 47.39900000 8.54700000 0 0",
        "3 0 0 5001 4 0 0 0 47.39900000 8.54500000 0 0",
        "4 0 0 5003 150 0 0 0 47.39800000 8.54600000 0 0",
    ];
    let wp = wpl(d.path(), "fence.waypoints", &rows);
    let plan = d.path().join("fence.plan");
    let o = run(&["convert", wp.to_str().unwrap(), plan.to_str().unwrap()]);
    let err = stderr(&o);
    assert_eq!(o.status.code(), Some(0), "{err}");
    assert_eq!(err.lines().count(), 1, "{err}");
    assert!(
        err.starts_with("note: ")
            && err.contains("fence.plan")
            && err.contains("planned home is the first fence vertex (47.39700000, 8.54500000)"),
        "{err}"
    );
    let v: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&plan).unwrap()).unwrap();
    assert_eq!(v["mission"]["items"].as_array().map(Vec::len), Some(0));
    assert_eq!(v["geoFence"]["polygons"][0]["inclusion"], true);
    assert_eq!(
        v["geoFence"]["polygons"][0]["polygon"]
            .as_array()
            .map(Vec::len),
        Some(4)
    );
    assert_eq!(v["geoFence"]["circles"][0]["inclusion"], true);
    assert_eq!(v["geoFence"]["circles"][0]["circle"]["radius"], 150.0);
    // back: the fence rows again, no home row
    let back = d.path().join("back.waypoints");
    let o = run(&["convert", plan.to_str().unwrap(), back.to_str().unwrap()]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert_eq!(
        std::fs::read_to_string(&back).unwrap(),
        std::fs::read_to_string(&wp).unwrap()
    );
    // show reads both, exits 0
    for f in [&wp, &plan] {
        let o = run(&["show", f.to_str().unwrap()]);
        assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
        assert!(stdout(&o).contains("fence (5 items)"), "{}", stdout(&o));
    }
}
