//! `sprayplan plan` on area jobs (issue 10) as an operator runs it.

use std::path::{Path, PathBuf};
mod common;
use common::*;

fn edited(dir: &Path, name: &str, from: &str, to: &str) -> PathBuf {
    let text = std::fs::read_to_string(repo("missions/area-field.json")).expect("bundled area");
    assert!(text.contains(from), "{from} not in the bundled scenario");
    let path = dir.join(name);
    std::fs::write(&path, text.replace(from, to)).expect("write");
    path
}

#[test]
fn an_area_job_prints_its_figures_and_writes_identical_files_twice() {
    let dir = tempfile::tempdir().expect("tmp");
    let scenario = repo("missions/area-field.json");
    let s = scenario.to_str().expect("utf-8");
    let (a, b) = (
        dir.path().join("a.waypoints"),
        dir.path().join("b.waypoints"),
    );
    let (svg, report) = (dir.path().join("a.svg"), dir.path().join("a.json"));
    let o = run(&[
        "plan",
        s,
        "-o",
        a.to_str().unwrap(),
        "--svg",
        svg.to_str().unwrap(),
        "--report",
        report.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let out = String::from_utf8_lossy(&o.stdout);
    // the walk's figure (tests/cover_walk.rs): the headland corners' outer
    // squares are not sprayed
    assert!(out.contains("ha sprayable, covered 98.81 %"), "{out}");
    assert!(out.contains("sprayed where forbidden 0.00 m²"), "{out}");
    assert!(out.contains("spraying speed 3.333 m/s"), "{out}");
    let o = run(&["plan", s, "-o", b.to_str().unwrap(), "--quiet"]);
    assert!(o.status.success());
    assert_eq!(std::fs::read(&a).unwrap(), std::fs::read(&b).unwrap());
    let svg = std::fs::read_to_string(&svg).unwrap();
    assert!(svg.contains("class=\"swath\"") && svg.contains("class=\"headland\""));
    assert!(svg.contains("class=\"nospray\""));
    let r: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&report).unwrap()).unwrap();
    assert!(r["area"]["covered_pct"].as_f64().unwrap() >= 98.5);
    assert_eq!(r["area"]["forbidden_m2"].as_f64().unwrap(), 0.0);
    // each sprayed stretch is flown from its lead-in to its lead-out, a lead
    // before its start and past its end
    let lead = r["area"]["lead_m"].as_f64().unwrap();
    let xy = |v: &serde_json::Value| (v[0].as_f64().unwrap(), v[1].as_f64().unwrap());
    let d = |a: (f64, f64), b: (f64, f64)| (a.0 - b.0).hypot(a.1 - b.1);
    let mut sprayed = 0;
    for st in r["area"]["stretches"].as_array().unwrap() {
        let path = st["path"].as_array().unwrap();
        if st["spray"].as_bool().unwrap() {
            let (a, b) = (xy(&path[0]), xy(&path[path.len() - 1]));
            assert!((d(xy(&st["lead_in"]), a) - lead).abs() < 0.01, "{st}");
            // (a straight swath's may lie farther on, where the firmware
            // completes it)
            let out = d(b, xy(&st["lead_out"]));
            assert!(
                (out - lead).abs() < 0.01 || (path.len() == 2 && out > lead),
                "{st}"
            );
            sprayed += 1;
        } else {
            assert!(st.get("lead_in").is_none(), "{st}");
        }
    }
    assert!(sprayed > 10);
}

#[test]
fn bad_area_jobs_exit_2_with_one_line_naming_the_key() {
    let dir = tempfile::tempdir().expect("tmp");
    let cases = [
        (
            "\"rate_l_ha\": 50.0",
            "\"rate_l_ha\": 1000.0",
            "area.rate_l_ha",
        ),
        (
            "\"swath_m\": 6.0",
            "\"swath_m\": 0",
            "area.swath_m must be > 0",
        ),
        ("\"flow_lpm\": 6.0,", "", "needs vehicle.flow_lpm"),
        (
            "\"no_spray\": [",
            "\"no_spray\": [{\"id\": \"x\", \"polygon\": [[500, 500], [510, 500], [510, 510]]}, ",
            "area.no_spray[0] (x): polygon[0] lies outside the field",
        ),
    ];
    for (k, (from, to, want)) in cases.iter().enumerate() {
        let path = edited(dir.path(), &format!("bad{k}.json"), from, to);
        let out = dir.path().join(format!("bad{k}.waypoints"));
        let o = run(&["plan", path.to_str().unwrap(), "-o", out.to_str().unwrap()]);
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(2), "{want}: {err}");
        assert!(err.contains(want), "want {want:?} in {err:?}");
        assert_eq!(err.trim().lines().count(), 1, "{err}");
        assert!(!out.exists(), "half-written output for {want}");
    }
}

fn json(path: &Path) -> serde_json::Value {
    serde_json::from_str(&std::fs::read_to_string(path).expect("read")).expect("json")
}

#[test]
fn a_tank_cuts_the_area_into_sorties_each_continuing_where_the_last_stopped() {
    let dir = tempfile::tempdir().expect("tmp");
    let s = repo("missions/area-field.json");
    let d = |n: &str| dir.path().join(n);
    let args = |out: &str, rep: &str, job: &str, svg: &str| {
        run(&[
            "plan",
            s.to_str().unwrap(),
            "--tank-l",
            "10",
            "-o",
            d(out).to_str().unwrap(),
            "--report",
            d(rep).to_str().unwrap(),
            "--job",
            d(job).to_str().unwrap(),
            "--svg",
            d(svg).to_str().unwrap(),
        ])
    };
    let o = args("a.waypoints", "a.json", "j.json", "a.svg");
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let out = String::from_utf8_lossy(&o.stdout);
    assert!(out.contains("sprays (coverage path m"), "{out}");
    let r = json(&d("a.json"));
    let sorties = r["sorties"].as_array().unwrap();
    let need = r["area"]["litres"].as_f64().unwrap();
    assert_eq!(sorties.len(), (need / 10.0).ceil() as usize, "{need} L");
    assert!(out.contains(&format!(
        "the flight times of {} sorties + {} turnarounds",
        sorties.len(),
        sorties.len() - 1
    )));
    let mut sprayed = 0.0;
    for (k, x) in sorties.iter().enumerate() {
        let f = d(&format!("a-s{}.waypoints", k + 1));
        assert!(f.exists(), "{}", f.display());
        assert!(x["litres"].as_f64().unwrap() <= 10.0 + 1e-3);
        sprayed += x["sprayed_m"].as_f64().unwrap();
        if let Some(next) = sorties.get(k + 1) {
            assert_eq!(x["to_m"], next["from_m"]);
            assert_eq!(x["to"], next["from"]);
        }
    }
    assert!((sprayed - r["area"]["spray_m"].as_f64().unwrap()).abs() < 0.01);
    assert_eq!(sorties[0]["from"]["along_m"].as_f64().unwrap(), 0.0);
    let total_time: f64 = sorties
        .iter()
        .map(|x| x["predicted_s"].as_f64().unwrap())
        .sum();
    let turns = 180.0 * (sorties.len() - 1) as f64;
    assert!((r["job_time_s"].as_f64().unwrap() - total_time - turns).abs() < 0.01);
    // the job file: each sortie's stretch of the coverage path, and the whole path
    let j = json(&d("j.json"));
    assert_eq!(j["version"], 1);
    assert_eq!(j["area"]["strip_m"], r["area"]["spray_m"]);
    for (x, js) in sorties.iter().zip(j["sorties"].as_array().unwrap()) {
        assert_eq!(js["area"]["from"]["path_m"], x["from_m"]);
        assert_eq!(js["area"]["to"]["swath"], x["to"]["swath"]);
        assert_eq!(js["state"], "planned");
    }
    // the SVG: each sortie in its colour, a breakpoint where each one after the first starts
    let svg = std::fs::read_to_string(d("a.svg")).unwrap();
    assert_eq!(
        svg.matches("class=\"breakpoint\"").count(),
        sorties.len() - 1
    );
    for k in 1..=sorties.len() {
        assert_eq!(
            svg.matches(&format!("data-for=\"s{k}\"")).count(),
            1,
            "sortie {k}'s legend entry"
        );
    }
    // same input, same bytes
    let o = args("b.waypoints", "b.json", "k.json", "b.svg");
    assert!(o.status.success());
    for k in 1..=sorties.len() {
        assert_eq!(
            std::fs::read(d(&format!("a-s{k}.waypoints"))).unwrap(),
            std::fs::read(d(&format!("b-s{k}.waypoints"))).unwrap()
        );
    }
    assert_eq!(
        std::fs::read(d("a.svg")).unwrap(),
        std::fs::read(d("b.svg")).unwrap()
    );
    // `job` shows the area's progress
    let o = run(&["job", d("j.json").to_str().unwrap()]);
    assert!(o.status.success());
    let out = String::from_utf8_lossy(&o.stdout);
    assert!(
        out.contains("area: 0.0 % of the coverage path's strip sprayed (0 of 2317 m, 0.000 ha)"),
        "{out}"
    );
    assert!(
        out.contains("sorties, an area job") && !out.contains("points done"),
        "{out}"
    );
    // resume without a vehicle and nothing recorded: the whole path again, after the last sortie
    let o = run(&["resume", d("j.json").to_str().unwrap(), "--quiet"]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let j = json(&d("j.json"));
    let all = j["sorties"].as_array().unwrap();
    assert_eq!(all.len(), 2 * sorties.len());
    assert!(all[..sorties.len()]
        .iter()
        .all(|x| x["state"] == "superseded"));
    assert_eq!(all[sorties.len()]["index"], sorties.len() + 1);
    assert_eq!(
        all[sorties.len()]["area"]["from"],
        j["sorties"][0]["area"]["from"]
    );
}

#[test]
fn an_area_no_sortie_can_fly_exits_2_with_one_line_naming_the_limit() {
    let dir = tempfile::tempdir().expect("tmp");
    let s = repo("missions/area-field.json");
    let out = dir.path().join("x.waypoints");
    for (flag, value, want) in [
        (
            "--tank-l",
            "0.0001",
            "the 0.0001 L tank holds 0.00 m of spraying",
        ),
        (
            "--endurance-s",
            "30",
            "the battery cannot spray sprayed stretch 1",
        ),
        (
            "--max-items",
            "8",
            "needs 9 mission items, more than the limit of 8",
        ),
    ] {
        let o = run(&[
            "plan",
            s.to_str().unwrap(),
            flag,
            value,
            "-o",
            out.to_str().unwrap(),
        ]);
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(2), "{flag}: {err}");
        assert!(err.contains(want), "want {want:?} in {err:?}");
        assert_eq!(err.trim().lines().count(), 1, "{err}");
        assert!(!out.exists() && !dir.path().join("x-s1.waypoints").exists());
    }
}

#[test]
fn spots_after_the_area_are_flown_in_sorties_of_their_own_after_it() {
    let dir = tempfile::tempdir().expect("tmp");
    let path = edited(
        dir.path(),
        "mixed.json",
        "\"obstacles\": [",
        "\"spray_points\": [{\"id\": \"P1\", \"at\": [20, 60], \"hover_s\": 3}, {\"id\": \"P2\", \"at\": [90, 10], \"hover_s\": 3}], \"obstacles\": [",
    );
    let d = |n: &str| dir.path().join(n);
    let o = run(&[
        "plan",
        path.to_str().unwrap(),
        "--tank-l",
        "20",
        "-o",
        d("m.waypoints").to_str().unwrap(),
        "--report",
        d("r.json").to_str().unwrap(),
        "--job",
        d("j.json").to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let r = json(&d("r.json"));
    let sorties = r["sorties"].as_array().unwrap();
    let n = sorties.len();
    assert!(n >= 2);
    // every area sortie first, then the spots
    assert!(sorties[..n - 1]
        .iter()
        .all(|x| x["points"].as_array().unwrap().is_empty() && x.get("from_m").is_some()));
    let last = &sorties[n - 1];
    assert_eq!(last["points"], serde_json::json!(["P1", "P2"]));
    assert!(last.get("from_m").is_none());
    let spots = std::fs::read_to_string(d(&format!("m-s{n}.waypoints"))).unwrap();
    assert!(
        spots.lines().any(|l| l.split('\t').nth(3) == Some("19")),
        "a loiter per point"
    );
    let j = json(&d("j.json"));
    assert!(j["points"]
        .as_array()
        .unwrap()
        .iter()
        .all(|p| p["sortie"] == n));
    assert!(j["area"].is_object());
}

#[test]
fn an_area_covered_less_than_99_percent_is_flagged_with_what_to_change() {
    let dir = tempfile::tempdir().expect("tmp");
    let scenario = edited(
        dir.path(),
        "no-headland.json",
        "\"headland_passes\": 1",
        "\"headland_passes\": 0",
    );
    let out = dir.path().join("m.waypoints");
    let o = run(&[
        "plan",
        scenario.to_str().unwrap(),
        "-o",
        out.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let text = String::from_utf8_lossy(&o.stdout);
    let warning = text
        .lines()
        .find(|l| l.starts_with("warning: the swaths cover only"))
        .unwrap_or_else(|| panic!("no warning in {text}"));
    assert!(
        warning.contains("set area.headland_passes to 1"),
        "{warning}"
    );
    // with the bundled headland pass the border is sprayed: the hint is not
    // to add one
    let o = run(&[
        "plan",
        repo("missions/area-field.json").to_str().unwrap(),
        "-o",
        out.to_str().unwrap(),
    ]);
    assert!(!String::from_utf8_lossy(&o.stdout).contains("set area.headland_passes"));
}
