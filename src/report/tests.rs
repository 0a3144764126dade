use super::*;
use crate::scenario::{self, Overrides, SourceKind};

fn row(index: usize, flight_s: f64, margin_s: Option<f64>) -> SortieRow {
    SortieRow {
        index,
        points: 3,
        litres: 1.5,
        distance_m: 412.4,
        flight_s,
        margin_s,
        items: 17,
        sprays: None,
    }
}

#[test]
fn durations_read_as_minutes_or_hours() {
    assert_eq!(fmt_duration(1127.0), "18m47s");
    assert_eq!(fmt_duration(59.4), "0m59s");
    assert_eq!(fmt_duration(3600.0), "1h00m00s");
    assert_eq!(fmt_duration(-3.0), "0m00s");
}

#[test]
fn a_spot_table_has_a_row_per_sortie_and_the_job_time_with_its_turnarounds() {
    let t = SortieTable {
        area: false,
        rows: vec![row(1, 300.0, Some(120.4)), row(2, 250.0, None)],
        job_time_s: 730.0,
        turnaround_s: 180.0,
    };
    let lines = t.lines();
    assert_eq!(lines.len(), 4);
    assert_eq!(
        lines[0],
        "sortie  points    litres    distance  flight time  battery margin  items"
    );
    assert_eq!(
        lines[1],
        "     1       3      1.50       412 m        5m00s           120 s     17"
    );
    assert_eq!(
        lines[2],
        "     2       3      1.50       412 m        4m10s               -     17"
    );
    assert_eq!(
        lines[3],
        "job time 12m10s: the flight times of 2 sorties + 1 turnaround of 180 s"
    );
}

#[test]
fn the_job_time_line_names_one_sortie_or_counts_the_turnarounds() {
    let mut t = SortieTable {
        area: false,
        rows: vec![row(1, 300.0, None)],
        job_time_s: 300.0,
        turnaround_s: 120.0,
    };
    assert_eq!(
        t.job_time_line(),
        "job time 5m00s: the flight time of its one sortie"
    );
    t.rows = vec![
        row(1, 100.0, None),
        row(2, 100.0, None),
        row(3, 100.0, None),
    ];
    t.job_time_s = 540.0;
    assert_eq!(
        t.job_time_line(),
        "job time 9m00s: the flight times of 3 sorties + 2 turnarounds of 120 s"
    );
}

#[test]
fn an_area_table_says_what_each_sortie_sprays() {
    let pos = |path_m, swath, along_m| sortie::PathPos {
        path_m,
        swath,
        along_m,
        strip_m: 0.0,
    };
    let mut a = row(1, 600.0, Some(300.0));
    a.sprays = Some(Sprays::Path {
        from: pos(0.0, 0, 0.0),
        to: pos(812.25, 3, 40.5),
    });
    let mut b = row(2, 200.0, Some(700.0));
    b.sprays = Some(Sprays::Points(vec!["P1".into(), "P4".into()]));
    let lines = SortieTable {
        area: true,
        rows: vec![a, b],
        job_time_s: 980.0,
        turnaround_s: 180.0,
    }
    .lines();
    assert!(lines[0].starts_with("sortie    litres    distance  flight time"));
    assert!(lines[0].ends_with("sprays (coverage path m; stretch:m along)"));
    assert!(!lines[0].contains("points"));
    assert!(
        lines[1].ends_with("  0.0..812.2 (1:0.0 .. 4:40.5)")
            || lines[1].ends_with("  0.0..812.3 (1:0.0 .. 4:40.5)"),
        "{}",
        lines[1]
    );
    assert!(lines[1].contains("10m00s") && lines[1].contains("300 s"));
    assert!(lines[2].ends_with("  spray points P1 P4"), "{}", lines[2]);
}

#[test]
fn planning_errors_name_the_sortie_and_say_whose_fault() {
    let e = ReportError::ItemCount {
        sortie: 2,
        planned: 30,
        built: 31,
    };
    assert_eq!(
        e.to_string(),
        "internal error: sortie 2 was planned with 30 mission items, the mission has 31"
    );
    assert!(!e.is_input_error());
    assert!(ReportError::NothingToSpray.is_input_error());
    let bad = MissionError::BadPump {
        key: "vehicle.pump.relay".into(),
        reason: "out of range".into(),
    };
    let one = ReportError::Build {
        sortie: None,
        source: bad.clone(),
    };
    let many = ReportError::Build {
        sortie: Some(3),
        source: bad,
    };
    assert_eq!(
        one.to_string(),
        "pump setting `vehicle.pump.relay`: out of range"
    );
    assert_eq!(
        many.to_string(),
        "sortie 3: pump setting `vehicle.pump.relay`: out of range"
    );
    assert!(one.is_input_error());
}

/// The relay field, cut into sorties by a small tank.
fn planned_relay_field() -> Planned {
    let text = include_str!("../../missions/relay-field.json");
    let overrides = Overrides {
        tank_l: Some(0.2),
        flow_lpm: Some(1.0),
        endurance_s: Some(900.0),
        iterations: Some(30),
        particles: Some(10),
        ..Overrides::default()
    };
    let problem = scenario::parse(text, SourceKind::Json, &overrides).expect("valid scenario");
    plan_job(
        problem,
        None,
        &mut |_, _| {},
        text.to_string(),
        SourceKind::Json,
    )
    .expect("the relay field plans")
}

#[test]
fn the_table_report_and_job_file_tell_the_same_sorties() {
    let p = planned_relay_field();
    let n = p.sorties.sorties.len();
    assert!(n >= 2, "a 0.2 L tank cuts the 8 points into sorties");
    let t = SortieTable::of(&p);
    assert!(!t.area);
    assert_eq!(t.rows.len(), n);
    for (r, s) in t.rows.iter().zip(&p.sorties.sorties) {
        assert_eq!(r.index, s.index);
        assert_eq!(r.points, s.points.len());
        assert_eq!(r.flight_s, s.predicted_s);
        assert_eq!(r.margin_s, Some(900.0 - s.predicted_s));
        assert_eq!(r.items, p.built[s.index - 1].set.mission.len());
    }
    // the summary carries the table as it is printed
    let summary = summary_lines(&p);
    let lines = t.lines();
    let at = summary
        .iter()
        .position(|l| l == &lines[0])
        .expect("the table is in the summary");
    assert_eq!(&summary[at..at + lines.len()], &lines[..]);
    assert!(summary[0].starts_with("relay-field: 8 spray points, route "));
    // the report's sorties and job time are the table's
    let files: Vec<Vec<String>> = (1..=n).map(|k| vec![format!("m-s{k}.waypoints")]).collect();
    let v = json::report_value(&p, &files);
    assert_eq!(v["sorties"].as_array().map(Vec::len), Some(n));
    assert_eq!(v["sorties"][1]["files"][0], "m-s2.waypoints");
    assert_eq!(v["job_time_s"].as_f64(), Some(r3(t.job_time_s)));
    assert!(v.get("area").is_none());
    // the job file: every point planned in the sortie that sprays it
    let job = json::job_file(&p, "relay-field.json", &Overrides::default(), None, &[]);
    assert_eq!(job.points.len(), 8);
    for jp in &job.points {
        let s = job
            .sorties
            .iter()
            .find(|s| s.index == jp.sortie)
            .expect("a point's sortie is in the job");
        assert!(s.points.contains(&jp.id));
    }
    assert!(job.sorties.iter().all(|s| s.files.is_empty()));
    let back = crate::job::Job::from_json(&job.to_json()).expect("the job file reads back");
    assert_eq!(back.sorties.len(), n);
    assert_eq!(back.job_time_s, r3(p.sorties.job_time_s));
}

#[test]
fn the_job_view_counts_points_done_and_the_time_left() {
    let p = planned_relay_field();
    let mut job = json::job_file(&p, "relay-field.json", &Overrides::default(), None, &[]);
    let first = job.sorties[0].points.clone();
    for id in &first {
        job.mark_done(id, "2026-01-01T00:00:00Z");
    }
    let problem = job.problem().expect("the embedded scenario");
    let lines = job_view::lines(&job, &problem);
    let n = job.sorties.len();
    assert_eq!(
        lines[0],
        format!(
            "relay-field: {n} sorties, {} of 8 points done, {} left",
            first.len(),
            8 - first.len()
        )
    );
    assert_eq!(lines.len(), 2 + n + 1);
    let last = lines.last().expect("a last line");
    assert!(last.starts_with("sprayed "), "{last}");
}
