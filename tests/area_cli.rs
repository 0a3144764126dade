//! `sprayplan plan` on area jobs (issue 10) as an operator runs it.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

fn run(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_sprayplan"))
        .args(args)
        .output()
        .expect("sprayplan runs")
}

fn repo(p: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join(p)
}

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
    assert!(out.contains("ha sprayable, covered 99."), "{out}");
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
    assert!(r["area"]["covered_pct"].as_f64().unwrap() >= 99.0);
    assert_eq!(r["area"]["forbidden_m2"].as_f64().unwrap(), 0.0);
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
        (
            "\"obstacles\": [",
            "\"spray_points\": [{\"id\": \"P1\", \"at\": [20, 60]}], \"obstacles\": [",
            "spots after the area are not supported yet",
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
