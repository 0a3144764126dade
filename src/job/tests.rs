//! The job file: what a later command of the operation relies on.

use super::*;

const SCENARIO: &str = r#"{
  "name": "t", "frame": "enu",
  "origin": {"lat": 47.0, "lon": 8.0, "alt": 400.0},
  "field": {"boundary": [[0, 0], [100, 0], [100, 100], [0, 100]]},
  "home": [5, 5],
  "spray_points": [{"id": "A", "at": [50, 50]}, {"id": "B", "at": [80, 20]}],
  "vehicle": {"autopilot": "ardupilot", "altitude": 5, "speed": 5, "tank_l": 1, "flow_lpm": 1,
              "pump": {"method": "sprayer"}}
}"#;

fn job() -> Job {
    Job {
        format: FORMAT.to_string(),
        version: VERSION,
        name: "t".to_string(),
        scenario: EmbeddedScenario {
            file: "t.json".to_string(),
            kind: ScenarioKind::Json,
            sha256: sha256_hex(SCENARIO.as_bytes()),
            text: SCENARIO.to_string(),
        },
        settings: Settings {
            overrides: Overrides {
                seed: Some(7),
                ..Overrides::default()
            },
            max_items: Some(40),
        },
        planner: serde_json::json!({"seed": 7}),
        job_time_s: 100.0,
        last_uploaded: None,
        sorties: vec![
            JobSortie {
                index: 1,
                state: SortieState::Planned,
                points: vec!["A".to_string()],
                litres: 0.03,
                distance_m: 100.0,
                predicted_s: 40.0,
                items: 8,
                flown_s: None,
                files: vec![JobFile {
                    path: "m-s1.waypoints".to_string(),
                    sha256: sha256_hex(b"x"),
                }],
            },
            JobSortie {
                index: 2,
                state: SortieState::Planned,
                points: vec!["B".to_string()],
                litres: 0.03,
                distance_m: 100.0,
                predicted_s: 40.0,
                items: 8,
                flown_s: None,
                files: vec![],
            },
        ],
        points: vec![
            JobPoint {
                id: "A".to_string(),
                state: PointState::Planned,
                sortie: 1,
                done_at: None,
            },
            JobPoint {
                id: "B".to_string(),
                state: PointState::Planned,
                sortie: 2,
                done_at: None,
            },
        ],
    }
}

#[test]
fn a_job_round_trips_and_gives_back_its_problem_with_the_settings() {
    let j = job();
    let text = j.to_json();
    let back = Job::from_json(&text).unwrap();
    assert_eq!(back, j);
    assert_eq!(back.to_json(), text, "same job, same bytes");
    let p = back.problem().unwrap();
    assert_eq!(
        p.planner.seed, 7,
        "the overrides are laid over the scenario"
    );
    assert_eq!(p.vehicle.tank_l, Some(1.0));
    assert_eq!(back.next_planned().map(|s| s.index), Some(1));
}

#[test]
fn sha256_is_the_standard_digest() {
    assert_eq!(
        sha256_hex(b"abc"),
        "ba7816bf8f01cfea414140de5dae2223b00361a396177a9cb410ff61f20015ad"
    );
}

#[test]
fn an_edited_scenario_or_a_broken_file_is_refused_with_a_reason() {
    let mut j = job();
    j.scenario.text = j.scenario.text.replace("[50, 50]", "[51, 50]");
    let e = Job::from_json(&j.to_json()).unwrap_err();
    assert!(e.to_string().contains("does not match its sha256"), "{e}");

    let mut j = job();
    j.format = "something".to_string();
    assert!(Job::from_json(&j.to_json())
        .unwrap_err()
        .to_string()
        .contains("not \"sprayplan-job\""));

    let mut j = job();
    j.version = 9;
    assert!(Job::from_json(&j.to_json())
        .unwrap_err()
        .to_string()
        .contains("version 9"));

    let mut j = job();
    j.points[1].sortie = 5;
    let e = Job::from_json(&j.to_json()).unwrap_err();
    assert!(e.to_string().contains("B is in sortie 5"), "{e}");

    let text = job().to_json().replace("\"litres\"", "\"liters\"");
    let e = Job::from_json(&text).unwrap_err();
    assert!(e.to_string().contains("liters"), "{e}");
    assert!(!e.to_string().contains('\n'));

    let e = Job::from_json("{").unwrap_err();
    assert!(e.to_string().starts_with("not a job file"), "{e}");
}
