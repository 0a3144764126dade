//! One figure for one thing: every time `plan`, `job` and `resume` print
//! says what it is (spraying time, a sortie's flight time, the job time
//! with its turnarounds), and every figure on those lines is the report's
//! or the job file's own value.

use serde_json::Value;
use std::path::Path;
mod common;
use common::*;

fn json(path: &Path) -> Value {
    serde_json::from_str(&std::fs::read_to_string(path).expect("read")).expect("json")
}

fn num(v: &Value, key: &str) -> f64 {
    v[key]
        .as_f64()
        .unwrap_or_else(|| panic!("{key} missing in {v}"))
}

/// A duration as the CLI prints it: `XmYYs`, or `HhMMmSSs` from an hour.
fn hms(s: f64) -> String {
    let t = s.round().max(0.0) as u64;
    if t >= 3600 {
        format!("{}h{:02}m{:02}s", t / 3600, t / 60 % 60, t % 60)
    } else {
        format!("{}m{:02}s", t / 60, t % 60)
    }
}

/// `printed` is `expected` word for word, numbers equal to within one unit
/// of their last printed decimal (the report keeps three decimals, so a
/// value printed with two may round the other way).
fn same_figures(printed: &str, expected: &str) {
    let words = |t: &str| -> Vec<String> {
        t.split(|c: char| c.is_whitespace() || ",;()".contains(c))
            .filter(|w| !w.is_empty())
            .map(str::to_string)
            .collect()
    };
    let (a, b) = (words(printed), words(expected));
    assert_eq!(a.len(), b.len(), "{printed:?}\nvs {expected:?}");
    for (x, y) in a.iter().zip(&b) {
        match (x.parse::<f64>(), y.parse::<f64>()) {
            (Ok(u), Ok(v)) => {
                let decimals = x.split('.').nth(1).map_or(0, str::len) as i32;
                assert!(
                    (u - v).abs() <= 10f64.powi(-decimals) * 1.01,
                    "{x} vs {y} in {printed:?}"
                );
            }
            _ => assert_eq!(x, y, "{printed:?}\nvs {expected:?}"),
        }
    }
}

/// The one line starting with `head`.
fn line<'a>(out: &'a str, head: &str) -> &'a str {
    let found: Vec<&str> = out.lines().filter(|l| l.starts_with(head)).collect();
    assert_eq!(found.len(), 1, "one line starting {head:?} in\n{out}");
    found[0]
}

/// The whitespace-separated cells of the table row of sortie `index`.
fn row(out: &str, index: u64) -> Vec<String> {
    let rows: Vec<Vec<String>> = out
        .lines()
        .map(|l| l.split_whitespace().map(str::to_string).collect::<Vec<_>>())
        .filter(|c| c.first().map(String::as_str) == Some(&index.to_string()))
        .collect();
    assert_eq!(rows.len(), 1, "one row for sortie {index} in\n{out}");
    rows.into_iter().next().unwrap()
}

/// The job time line of a job of these sorties.
fn job_time_line(job_time_s: f64, n: usize, turnaround_s: f64) -> String {
    if n == 1 {
        format!(
            "job time {}: the flight time of its one sortie",
            hms(job_time_s)
        )
    } else {
        format!(
            "job time {}: the flight times of {n} sorties + {} turnaround{} of {turnaround_s} s",
            hms(job_time_s),
            n - 1,
            if n == 2 { "" } else { "s" }
        )
    }
}

/// Every time printed is one of these words' figures: no bare "predicted".
fn every_time_is_named(out: &str) {
    for l in out.lines() {
        assert!(
            !l.contains("predicted"),
            "a time without its name: {l:?}\n{out}"
        );
        if l.contains("time") {
            assert!(
                l.contains("flight time")
                    || l.contains("spraying time")
                    || l.contains("job time")
                    || l.contains("flight times"),
                "{l:?}"
            );
        }
    }
}

/// The sortie table's rows against the report's (or job's) sorties:
/// points, litres, distance, flight time, items. A spot row is `index
/// points litres distance m time margin.. items`, an area row `index litres
/// distance m time margin.. items sprays..`; the margin is `-` or `N s`.
fn check_rows(out: &str, sorties: &[Value], area: bool) {
    for s in sorties {
        let k = s["index"].as_u64().unwrap();
        let c = row(out, k);
        let at = if area { 1 } else { 2 };
        if !area {
            let points = s["points"].as_array().unwrap().len();
            assert_eq!(c[1], points.to_string(), "sortie {k} points");
        }
        assert_eq!(c[at], format!("{:.2}", num(s, "litres")), "sortie {k}");
        assert_eq!(c[at + 1], format!("{:.0}", num(s, "distance_m")));
        assert_eq!(c[at + 2], "m");
        assert_eq!(
            c[at + 3],
            hms(num(s, "predicted_s")),
            "sortie {k} flight time"
        );
        let items_at = at + 4 + if c[at + 4] == "-" { 1 } else { 2 };
        assert_eq!(c[items_at], s["items"].to_string(), "sortie {k} items");
    }
}

const SPOTS: &str = r#"{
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
              "tank_l": 0.6, "endurance_s": 400, "turnaround_s": 120,
              "pump": {"method": "servo", "channel": 9, "on_pwm": 1900, "off_pwm": 1100}},
  "planner": {"seed": 1, "iterations": 20}
}"#;

#[test]
fn plan_job_and_resume_print_the_report_and_job_figures_each_named() {
    let d = tempfile::tempdir().expect("tmp");
    let p = |n: &str| d.path().join(n).to_str().unwrap().to_string();
    std::fs::write(p("s.json"), SPOTS).unwrap();
    let out = ok(run(&[
        "plan",
        &p("s.json"),
        "--job",
        &p("job.json"),
        "--report",
        &p("r.json"),
    ]));
    every_time_is_named(&out);
    let r = json(Path::new(&p("r.json")));
    let sorties = r["sorties"].as_array().unwrap().clone();
    assert!(sorties.len() >= 3, "{out}");
    let first = line(&out, "t: ");
    same_figures(
        first,
        &format!(
            "t: 8 spray points, route {:.1} m, {} detoured legs, {} mission items ({} ms)",
            num(&r, "length_m"),
            r["detoured_legs"],
            r["mission_items"],
            num(&r, "planning_ms").round()
        ),
    );
    check_rows(&out, &sorties, false);
    for s in &sorties {
        let k = s["index"].as_u64().unwrap();
        assert_eq!(
            row(&out, k)[6],
            format!("{:.0}", 400.0 - num(s, "predicted_s")),
            "battery margin = endurance - flight time"
        );
    }
    let n = sorties.len();
    assert_eq!(
        line(&out, "job time"),
        job_time_line(num(&r, "job_time_s"), n, 120.0)
    );
    let sum: f64 = sorties.iter().map(|s| num(s, "predicted_s")).sum();
    assert!((num(&r, "job_time_s") - sum - 120.0 * (n - 1) as f64).abs() < 0.01);

    // `job`: the job file's figures
    let job_path = p("job.json");
    let out = ok(run(&["job", &job_path]));
    every_time_is_named(&out);
    let j = json(Path::new(&job_path));
    for s in j["sorties"].as_array().unwrap() {
        let c = row(&out, s["index"].as_u64().unwrap());
        assert_eq!(c[4], format!("{:.2}", num(s, "litres")));
        assert_eq!(c[5], hms(num(s, "predicted_s")), "flight time column");
        assert_eq!(c[6], "-", "not flown yet");
    }
    assert_eq!(
        line(&out, "sprayed"),
        format!(
            "sprayed 0.00 L; flown 0m00s (flight times of the sorties flown); job time left {} (the flight times of the {n} sorties planned + {} turnaround{} of 120 s)",
            hms(num(&j, "job_time_s")),
            n - 1,
            if n == 2 { "" } else { "s" }
        )
    );

    // sortie 1 flown (its points done, 200 s in the air): `job` adds it up
    let mut j = j.clone();
    let s1 = j["sorties"][0].clone();
    j["sorties"][0]["state"] = "flown".into();
    j["sorties"][0]["flown_s"] = 200.0.into();
    let done: Vec<Value> = s1["points"].as_array().unwrap().clone();
    for pt in j["points"].as_array_mut().unwrap() {
        if done.contains(&pt["id"]) {
            pt["state"] = "done".into();
            pt["done_at"] = "t+1".into();
        }
    }
    std::fs::write(&job_path, serde_json::to_string_pretty(&j).unwrap()).unwrap();
    let out = ok(run(&["job", &job_path]));
    every_time_is_named(&out);
    assert_eq!(row(&out, 1)[6], "3m20s", "flown time of sortie 1");
    let left: Vec<&Value> = j["sorties"].as_array().unwrap()[1..].iter().collect();
    let left_s: f64 =
        left.iter().map(|s| num(s, "predicted_s")).sum::<f64>() + 120.0 * (left.len() - 1) as f64;
    assert!(
        line(&out, "sprayed").contains(&format!(
            "; flown 3m20s (flight times of the sorties flown); job time left {} (",
            hms(left_s)
        )),
        "{out}"
    );

    // `resume`: the points left planned again, the table and the job time of the new sorties
    let out = ok(run(&["resume", &job_path, "--report", &p("r2.json")]));
    every_time_is_named(&out);
    let r2 = json(Path::new(&p("r2.json")));
    let new = r2["sorties"].as_array().unwrap().clone();
    assert!(!new.is_empty(), "{out}");
    check_rows(&out, &new, false);
    assert_eq!(
        line(&out, "job time"),
        job_time_line(num(&r2, "job_time_s"), new.len(), 120.0)
    );
}

#[test]
fn an_area_plan_prints_its_spraying_time_apart_from_the_flight_and_job_times() {
    let root = env!("CARGO_MANIFEST_DIR");
    let d = tempfile::tempdir().expect("tmp");
    let report = d.path().join("a.json");
    let out = ok(run(&[
        "plan",
        &format!("{root}/missions/area-field.json"),
        "--tank-l",
        "10",
        "-o",
        d.path().join("a.waypoints").to_str().unwrap(),
        "--report",
        report.to_str().unwrap(),
    ]));
    every_time_is_named(&out);
    let r = json(&report);
    let a = &r["area"];
    same_figures(
        line(&out, "area-field: "),
        &format!(
            "area-field: area {:.3} ha sprayable, covered {:.2} %, overlap {:.2} %, sprayed where forbidden {:.2} m², {} mission items ({} ms)",
            num(a, "sprayable_ha"),
            num(a, "covered_pct"),
            num(a, "overlap_pct"),
            num(a, "forbidden_m2"),
            r["mission_items"],
            num(&r, "planning_ms").round()
        )
    );
    same_figures(
        line(&out, "swaths at bearing"),
        &format!(
            "swaths at bearing {:.1}°, {} cells, {} headland rings; path {:.1} m (spraying {:.1} m, transit {:.1} m), {} turns",
            num(a, "bearing_deg"),
            a["cells"],
            a["headland_rings"],
            num(a, "path_m"),
            num(a, "spray_m"),
            num(a, "transit_m"),
            a["turns"]
        )
    );
    // the spraying time is the strip at the spraying speed, not a flight time
    let spraying_s = num(a, "spraying_s");
    assert!((spraying_s - num(a, "spray_m") / num(a, "spray_speed")).abs() < 0.5);
    same_figures(
        line(&out, "spraying speed"),
        &format!(
            "spraying speed {:.3} m/s, {:.1} L, spraying time {} (the pump on)",
            num(a, "spray_speed"),
            num(a, "litres"),
            hms(spraying_s)
        ),
    );
    let sorties = r["sorties"].as_array().unwrap().clone();
    assert_eq!(sorties.len(), 7, "{out}");
    check_rows(&out, &sorties, true);
    let flight: f64 = sorties.iter().map(|s| num(s, "predicted_s")).sum();
    assert!(
        flight > spraying_s,
        "flights {flight} s, spraying {spraying_s} s"
    );
    assert_eq!(
        line(&out, "job time"),
        job_time_line(num(&r, "job_time_s"), 7, 180.0)
    );
}
