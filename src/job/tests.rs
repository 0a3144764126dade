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
                area: None,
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
                area: None,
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
        area: None,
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

fn pos(strip_m: f64) -> AreaPos {
    AreaPos {
        path_m: strip_m * 1.5,
        swath: (strip_m / 100.0) as usize,
        along_m: strip_m % 100.0,
        strip_m,
    }
}

/// An area job of three sorties over 300 m of strip.
fn area_job() -> Job {
    let mut j = job();
    j.points.clear();
    j.area = Some(JobArea {
        strip_m: 300.0,
        path_m: 450.0,
        swath_m: 5.0,
        sprayable_ha: 0.15,
    });
    let s = j.sorties[0].clone();
    j.sorties = (0..3)
        .map(|k| JobSortie {
            index: k + 1,
            points: vec![],
            area: Some(AreaInterval {
                from: pos(100.0 * k as f64),
                to: pos(100.0 * (k + 1) as f64),
                sprayed_to: None,
            }),
            ..s.clone()
        })
        .collect();
    j
}

#[test]
fn an_area_job_counts_what_its_sorties_sprayed_and_resumes_after_the_last_metre() {
    let mut j = area_job();
    assert_eq!(j.area_progress().unwrap().sprayed_m, 0.0);
    assert_eq!(j.area_resume_m(), 0.0);
    // sortie 1 flown to its end
    assert!(j.record_area_sprayed(1, pos(100.0)));
    j.end_sortie(1, Some(90.0));
    assert_eq!(j.sortie(1).unwrap().state, SortieState::Flown);
    // sortie 2 stopped 40 m in; the furthest record is kept, capped at its end
    assert!(j.record_area_sprayed(2, pos(140.0)));
    assert!(j.record_area_sprayed(2, pos(120.0)));
    j.end_sortie(2, None);
    assert_eq!(j.sortie(2).unwrap().state, SortieState::Interrupted);
    let p = j.area_progress().unwrap();
    assert!((p.sprayed_m - 140.0).abs() < 1e-9);
    assert!((p.sprayed_ha - 140.0 * 5.0 / 10_000.0).abs() < 1e-12);
    assert!((j.area_resume_m() - 140.0).abs() < 1e-9);
    // resume re-plans the rest: sortie 3 (planned) is superseded, 2 stays interrupted
    let mut new = j.sorties[2].clone();
    new.index = 4;
    new.area = Some(AreaInterval {
        from: pos(140.0),
        to: pos(300.0),
        sprayed_to: None,
    });
    j.append_replanned(Some(2), vec![new]);
    assert_eq!(j.sortie(3).unwrap().state, SortieState::Superseded);
    assert_eq!(j.sortie(2).unwrap().state, SortieState::Interrupted);
    assert_eq!(j.next_planned().unwrap().index, 4);
    // the job file keeps all of it, and reads back
    let back = Job::from_json(&j.to_json()).unwrap();
    assert_eq!(back, j);
    // a repeat over sprayed strip is counted once
    assert!(j.record_area_sprayed(4, pos(200.0)));
    j.end_sortie(4, None);
    assert!((j.area_progress().unwrap().sprayed_m - 200.0).abs() < 1e-9);
    // a sortie with nothing recorded is interrupted, and counts nothing
    let mut k = area_job();
    k.end_sortie(1, None);
    assert_eq!(k.sortie(1).unwrap().state, SortieState::Interrupted);
    assert_eq!(k.area_progress().unwrap().sprayed_m, 0.0);
}

#[test]
fn a_version_1_spot_job_without_the_area_keys_still_reads() {
    let j = job();
    let text = j.to_json();
    assert!(!text.contains("\"area\""));
    assert_eq!(Job::from_json(&text).unwrap(), j);
}

/// An area job of three sorties, then spot sortie 4 with points A and B.
fn mixed_job() -> Job {
    let mut j = area_job();
    let spots = job();
    let mut s4 = spots.sorties[0].clone();
    s4.index = 4;
    s4.points = vec!["A".to_string(), "B".to_string()];
    j.sorties.push(s4);
    j.points = spots.points;
    for p in &mut j.points {
        p.sortie = 4;
    }
    j
}

#[test]
fn a_mixed_job_resumed_supersedes_the_area_and_spot_sorties_it_re_plans() {
    // the area stopped 40 m into sortie 2: the rest of the area and both spots re-planned
    let mut j = mixed_job();
    assert!(Job::from_json(&j.to_json()).is_ok());
    j.record_area_sprayed(1, pos(100.0));
    j.end_sortie(1, None);
    j.record_area_sprayed(2, pos(140.0));
    j.end_sortie(2, None);
    let mut area5 = j.sorties[2].clone();
    area5.index = 5;
    area5.area = Some(AreaInterval {
        from: pos(140.0),
        to: pos(300.0),
        sprayed_to: None,
    });
    let mut spot6 = j.sorties[3].clone();
    spot6.index = 6;
    j.append_replanned(Some(2), vec![area5, spot6]);
    let states: Vec<_> = j.sorties.iter().map(|s| s.state).collect();
    use SortieState::*;
    assert_eq!(
        states,
        [Flown, Interrupted, Superseded, Superseded, Planned, Planned]
    );
    assert!(j.points.iter().all(|p| p.sortie == 6));
    assert_eq!(j.next_planned().unwrap().index, 5);
    let back = Job::from_json(&j.to_json()).unwrap();
    assert_eq!(back, j);

    // the whole area sprayed, A done in sortie 4: only B re-planned; an area
    // sortie still planned (nothing left for it) is superseded as well
    let mut j = mixed_job();
    for k in 1..=2 {
        j.record_area_sprayed(k, pos(100.0 * k as f64));
        j.end_sortie(k, None);
    }
    j.record_area_sprayed(3, pos(300.0));
    assert_eq!(j.area_resume_m(), 200.0, "sortie 3 not ended yet");
    j.end_sortie(3, None);
    assert_eq!(j.area_resume_m(), 300.0);
    assert!(j.mark_done("A", "t"));
    j.end_sortie(4, None);
    assert_eq!(j.sortie(4).unwrap().state, Interrupted);
    assert_eq!(j.points_left(), vec!["B".to_string()]);
    let mut spot5 = j.sorties[3].clone();
    spot5.index = 5;
    spot5.points = vec!["B".to_string()];
    spot5.state = Planned;
    let mut k = j.clone();
    k.sorties[2].state = Planned; // as if its end was never recorded
    k.append_replanned(Some(4), vec![spot5]);
    assert_eq!(k.sortie(3).unwrap().state, Superseded);
    assert_eq!(k.sortie(4).unwrap().state, Interrupted);
    assert_eq!(
        k.points.iter().map(|p| p.sortie).collect::<Vec<_>>(),
        [4, 5]
    );
    assert_eq!(k.next_planned().unwrap().index, 5);
}
