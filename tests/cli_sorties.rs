//! `plan` with sorties as an operator uses it: per-sortie files, the job
//! file, the printed table, and bad input refused in one line, exit 2.

use std::path::{Path, PathBuf};
mod common;
use common::*;

/// Eight points on a 200 m field, 6 L/min (2 s hover = 0.2 L).
const FIELD: &str = r#"{
  "name": "t",
  "origin": {"lat": 47.397742, "lon": 8.545594, "alt": 488.0},
  "frame": "enu",
  "field": {"boundary": [[0, 0], [200, 0], [200, 200], [0, 200]]},
  "home": [5, 5],
  "spray_points": [
    {"id": "A", "at": [50, 150]}, {"id": "B", "at": [150, 150]}, {"id": "C", "at": [150, 40]},
    {"id": "D", "at": [60, 60]}, {"id": "E", "at": [100, 100]}, {"id": "F", "at": [180, 100]},
    {"id": "G", "at": [20, 180]}, {"id": "H", "at": [120, 20]}
  ],
  "vehicle": {"autopilot": "ardupilot", "altitude": 5.0, "speed": 5.0, "flow_lpm": 6,
              "pump": {"method": "servo", "channel": 9, "on_pwm": 1900, "off_pwm": 1100}},
  "planner": {"seed": 1, "iterations": 20}
}"#;

fn setup(text: &str) -> (tempfile::TempDir, PathBuf) {
    let d = tempfile::tempdir().expect("temp dir");
    let s = d.path().join("s.json");
    std::fs::write(&s, text).expect("write");
    (d, s)
}

fn files(dir: &Path) -> Vec<String> {
    let mut v: Vec<String> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    v.sort();
    v
}

#[test]
fn a_tank_cuts_the_job_into_sortie_files_with_a_table_and_a_job_file() {
    let (d, s) = setup(FIELD);
    let out = d.path().join("m.waypoints");
    let job = d.path().join("job.json");
    let o = run(&[
        "plan",
        s.to_str().unwrap(),
        "--tank-l",
        "0.6",
        "--endurance-s",
        "900",
        "-o",
        out.to_str().unwrap(),
        "--job",
        job.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let stdout = String::from_utf8_lossy(&o.stdout);
    assert!(stdout.contains("battery margin"), "{stdout}");
    assert!(stdout.contains("job time"), "{stdout}");
    let names = files(d.path());
    for k in 1..=3 {
        assert!(names.contains(&format!("m-s{k}.waypoints")), "{names:?}");
    }
    assert!(!names.contains(&"m.waypoints".to_string()));
    let j: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&job).unwrap()).unwrap();
    assert_eq!(j["format"], "sprayplan-job");
    let sorties = j["sorties"].as_array().unwrap();
    assert!(sorties.len() >= 3);
    for s in sorties {
        assert_eq!(s["state"], "planned");
        assert!(s["litres"].as_f64().unwrap() <= 0.6 + 1e-9);
        assert!(s["predicted_s"].as_f64().unwrap() <= 900.0);
    }
    assert!(j["points"]
        .as_array()
        .unwrap()
        .iter()
        .all(|p| p["state"] == "planned"));
    // same input, same bytes
    let first: Vec<Vec<u8>> = names
        .iter()
        .filter(|n| n.starts_with("m-s"))
        .map(|n| std::fs::read(d.path().join(n)).unwrap())
        .collect();
    let o = run(&[
        "plan",
        s.to_str().unwrap(),
        "--tank-l",
        "0.6",
        "--endurance-s",
        "900",
        "-o",
        out.to_str().unwrap(),
        "--quiet",
    ]);
    assert!(o.status.success());
    let again: Vec<Vec<u8>> = names
        .iter()
        .filter(|n| n.starts_with("m-s"))
        .map(|n| std::fs::read(d.path().join(n)).unwrap())
        .collect();
    assert_eq!(first, again);
}

#[test]
fn a_one_sortie_job_writes_the_file_itself() {
    let (d, s) = setup(FIELD);
    let out = d.path().join("m.waypoints");
    let o = run(&[
        "plan",
        s.to_str().unwrap(),
        "--tank-l",
        "100",
        "-o",
        out.to_str().unwrap(),
        "--quiet",
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert_eq!(files(d.path()), vec!["m.waypoints", "s.json"]);
}

#[test]
fn impossible_sorties_exit_2_naming_the_point_and_write_nothing() {
    let cases: [(&[&str], &str, &str); 4] = [
        (
            &["--tank-l", "0.1"],
            "spray point A: its dose of 0.200 L is more than the 0.1 L tank",
            FIELD,
        ),
        (
            &["--endurance-s", "40"],
            "cannot be sprayed within the endurance even alone",
            FIELD,
        ),
        (
            &["--max-items", "7"],
            "needs 8 mission items, more than the limit of 7",
            FIELD,
        ),
        (
            &["--tank-l", "5"],
            "nothing would fill it",
            r#"{"name": "t", "origin": {"lat": 47.0, "lon": 8.0}, "frame": "enu",
                "field": {"boundary": [[0, 0], [200, 0], [200, 200], [0, 200]]}, "home": [5, 5],
                "spray_points": [{"id": "A", "at": [50, 150]}],
                "vehicle": {"autopilot": "ardupilot", "altitude": 5.0, "speed": 5.0,
                            "pump": {"method": "sprayer"}}}"#,
        ),
    ];
    for (flags, want, text) in cases {
        let (d, s) = setup(text);
        let out = d.path().join("m.waypoints");
        let mut args = vec!["plan", s.to_str().unwrap(), "-o", out.to_str().unwrap()];
        args.extend_from_slice(flags);
        let o = run(&args);
        assert_eq!(o.status.code(), Some(2), "{flags:?}: {}", stderr(&o));
        let e = stderr(&o);
        assert_eq!(e.trim_end().lines().count(), 1, "{e}");
        assert!(e.contains(want), "{flags:?}: want {want:?} in {e:?}");
        assert!(e.contains("s.json"), "{e}");
        assert_eq!(files(d.path()), vec!["s.json"], "{flags:?}");
    }
}
