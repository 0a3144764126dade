//! `resume` and `job` of a job with an area and spray points (issue 10: the
//! area first, then the spots), as an operator runs them. The job file is
//! edited as `watch --job` would have recorded the flights.

use serde_json::Value;
use std::path::{Path, PathBuf};
mod common;
use common::*;

fn json(path: &Path) -> Value {
    serde_json::from_str(&std::fs::read_to_string(path).expect("read")).expect("json")
}

fn write_json(path: &Path, v: &Value) {
    std::fs::write(path, serde_json::to_string_pretty(v).unwrap()).expect("write");
}

/// The bundled area field with three spray points: 6 L, 6 L and 3 L at
/// 6 L/min, so a 10 L tank needs at least two spot sorties after the area's.
fn mixed(dir: &Path) -> PathBuf {
    let base = Path::new(env!("CARGO_MANIFEST_DIR")).join("missions/area-field.json");
    let text = std::fs::read_to_string(base).expect("bundled area");
    let spots = "\"spray_points\": [{\"id\": \"P1\", \"at\": [20, 60], \"hover_s\": 60}, {\"id\": \"P2\", \"at\": [90, 10], \"hover_s\": 60}, {\"id\": \"P3\", \"at\": [140, 20], \"hover_s\": 30}], \"obstacles\": [";
    assert!(text.contains("\"obstacles\": ["));
    let path = dir.join("mixed.json");
    std::fs::write(&path, text.replace("\"obstacles\": [", spots)).expect("write");
    path
}

/// [`mixed`] planned with a 10 L tank into `dir/j.json`.
fn planned_mixed(dir: &Path) -> PathBuf {
    let scenario = mixed(dir);
    let job = dir.join("j.json");
    ok(run(&[
        "plan",
        scenario.to_str().unwrap(),
        "--tank-l",
        "10",
        "--job",
        job.to_str().unwrap(),
        "--quiet",
    ]));
    job
}

fn sorties(j: &Value) -> &Vec<Value> {
    j["sorties"].as_array().expect("sorties")
}

fn sortie(j: &Value, k: u64) -> &Value {
    sorties(j)
        .iter()
        .find(|s| s["index"] == k)
        .unwrap_or_else(|| panic!("no sortie {k}"))
}

fn strip(p: &Value) -> f64 {
    p["strip_m"].as_f64().expect("strip_m")
}

fn index(s: &Value) -> u64 {
    s["index"].as_u64().unwrap()
}

fn ids(s: &Value) -> Vec<String> {
    s["points"]
        .as_array()
        .unwrap()
        .iter()
        .map(|p| p.as_str().unwrap().to_string())
        .collect()
}

/// Records sortie `s` as `watch --job` does when it sprayed its whole interval.
fn flown(s: &mut Value) {
    s["state"] = "flown".into();
    s["area"]["sprayed_to"] = s["area"]["to"].clone();
}

#[test]
fn a_mixed_job_resumes_the_area_from_its_last_metre_then_the_spots_then_the_spots_alone() {
    let dir = tempfile::tempdir().expect("tmp");
    let d = |n: &str| dir.path().join(n);
    let job = planned_mixed(dir.path());
    let js = job.to_str().unwrap();
    let j0 = json(&job);
    let total = j0["area"]["strip_m"].as_f64().unwrap();
    let area_n = sorties(&j0)
        .iter()
        .filter(|s| s.get("area").is_some())
        .count() as u64;
    let n0 = sorties(&j0).len() as u64;
    assert!(area_n >= 3, "{area_n} area sorties");
    assert!(n0 >= area_n + 2, "at least two spot sorties: {n0}");

    // `job`: the point counts and the area's progress
    let out = ok(run(&["job", js]));
    assert!(
        out.contains(&format!(
            "{n0} sorties, an area and 3 spray points: 0 of 3 points done, 3 left"
        )),
        "{out}"
    );
    assert!(
        out.contains("area: 0.0 % of the coverage path's strip sprayed"),
        "{out}"
    );

    // sortie 1 flown whole, sortie 2 stopped 5 m of strip in (as `watch` records it)
    let mut j = j0.clone();
    let s2_from = strip(&sortie(&j0, 2)["area"]["from"]);
    {
        let all = j["sorties"].as_array_mut().unwrap();
        flown(&mut all[0]);
        all[1]["state"] = "interrupted".into();
        let mut at = all[1]["area"]["from"].clone();
        for key in ["strip_m", "path_m", "along_m"] {
            at[key] = (at[key].as_f64().unwrap() + 5.0).into();
        }
        all[1]["area"]["sprayed_to"] = at;
    }
    j["last_uploaded"] = 2.into();
    write_json(&job, &j);
    let before = std::fs::read(&job).unwrap();
    let out = ok(run(&["resume", js]));
    let j1 = json(&job);
    let new: Vec<&Value> = sorties(&j1).iter().filter(|s| index(s) > n0).collect();
    let new_area: Vec<&&Value> = new.iter().filter(|s| s.get("area").is_some()).collect();
    let new_spots: Vec<&&Value> = new.iter().filter(|s| s.get("area").is_none()).collect();
    assert!(!new_area.is_empty() && !new_spots.is_empty(), "{out}");
    assert!(
        out.contains(&format!(
            "the rest planned into sorties {}..={}",
            n0 + 1,
            n0 + new_area.len() as u64
        )) || (new_area.len() == 1
            && out.contains(&format!("the rest planned into sortie {}", n0 + 1))),
        "{out}"
    );
    assert!(out.contains("3 points left, planned into"), "{out}");
    // the area first, from the last metre sprayed (or the nearest cut before it, never after), to its end
    let from = strip(&new_area[0]["area"]["from"]);
    assert!(from <= s2_from + 5.0 + 1e-6 && from >= s2_from, "{from}");
    for (a, b) in new_area.iter().zip(new_area.iter().skip(1)) {
        assert_eq!(a["area"]["to"], b["area"]["from"]);
    }
    assert!((strip(&new_area.last().unwrap()["area"]["to"]) - total).abs() < 1e-6);
    // then every spot, each once, in sorties numbered after the area's
    let mut spotted: Vec<String> = new_spots.iter().flat_map(|s| ids(s)).collect();
    spotted.sort();
    assert_eq!(spotted, ["P1", "P2", "P3"]);
    assert!(new_spots
        .iter()
        .all(|s| index(s) > index(new_area.last().unwrap())));
    for p in j1["points"].as_array().unwrap() {
        let k = p["sortie"].as_u64().unwrap();
        assert!(ids(sortie(&j1, k)).contains(&p["id"].as_str().unwrap().to_string()));
        assert!(k > n0);
    }
    assert!(new
        .iter()
        .all(|s| s["state"] == "planned" && s["litres"].as_f64().unwrap() <= 10.0 + 1e-6));
    // the old sorties: 1 flown, 2 interrupted, every other superseded (area and spots)
    for s in sorties(&j1).iter().filter(|s| index(s) <= n0) {
        let want = match index(s) {
            1 => "flown",
            2 => "interrupted",
            _ => "superseded",
        };
        assert_eq!(s["state"], want, "sortie {}", s["index"]);
    }
    // a file per new sortie, beside the job, named as the job's
    for s in &new {
        let f = d(&format!("j-s{}.waypoints", index(s)));
        assert!(f.exists(), "{}", f.display());
        assert_eq!(s["files"][0]["path"], format!("j-s{}.waypoints", index(s)));
    }
    // the same job resumed again gives the same bytes
    let again = tempfile::tempdir().expect("tmp");
    let job2 = again.path().join("j.json");
    std::fs::write(&job2, &before).unwrap();
    ok(run(&["resume", job2.to_str().unwrap(), "--quiet"]));
    for s in &new {
        let name = format!("j-s{}.waypoints", index(s));
        assert_eq!(
            std::fs::read(d(&name)).unwrap(),
            std::fs::read(again.path().join(&name)).unwrap(),
            "{name}"
        );
    }
    let out = ok(run(&["job", js]));
    assert!(out.contains("0 of 3 points done, 3 left"), "{out}");

    // every new area sortie flown, the first new spot sortie of two or more points flown with
    // its first point done only (the solver's order of the sorties is not part of the job):
    // resume plans the spots left alone, as for a spot job
    let mut j = j1.clone();
    let cut = new_spots
        .iter()
        .find(|s| ids(s).len() >= 2)
        .expect("a spot sortie of two or more points");
    let first_spot = index(cut);
    let done_id = ids(cut)[0].clone();
    for s in j["sorties"].as_array_mut().unwrap() {
        if index(s) > n0 && s.get("area").is_some() {
            flown(s);
        }
    }
    for p in j["points"].as_array_mut().unwrap() {
        if p["id"] == done_id.as_str() {
            p["state"] = "done".into();
            p["done_at"] = "2026-12-15T19:00:00Z".into();
        }
    }
    j["last_uploaded"] = first_spot.into();
    write_json(&job, &j);
    let n1 = sorties(&j).len() as u64;
    let out = ok(run(&["resume", js]));
    assert!(out.contains("the whole coverage path is sprayed"), "{out}");
    assert!(out.contains("2 points left, planned into"), "{out}");
    let j2 = json(&job);
    let newer: Vec<&Value> = sorties(&j2).iter().filter(|s| index(s) > n1).collect();
    assert!(!newer.is_empty());
    assert!(newer.iter().all(|s| s.get("area").is_none()));
    let mut left: Vec<String> = newer.iter().flat_map(|s| ids(s)).collect();
    left.sort();
    let mut want: Vec<String> = ["P1", "P2", "P3"]
        .iter()
        .map(|s| s.to_string())
        .filter(|s| *s != done_id)
        .collect();
    want.sort();
    assert_eq!(left, want);
    assert_eq!(sortie(&j2, first_spot)["state"], "interrupted");
    assert!(sorties(&j2)
        .iter()
        .filter(|s| index(s) > n0 && index(s) <= n1 && index(s) != first_spot)
        .all(|s| s["state"] != "planned"));
    // the spot sorties' table (points, not stretches of the coverage path)
    assert!(out.contains("sortie  points    litres"), "{out}");
    assert!(!out.contains("sprays (coverage path m"), "{out}");
    let out = ok(run(&["job", js]));
    assert!(out.contains("1 of 3 points done, 2 left"), "{out}");
    assert!(
        out.contains("area: 100.0 % of the coverage path's strip sprayed"),
        "{out}"
    );

    // everything done: nothing to plan, nothing new written
    let mut j = j2.clone();
    for p in j["points"].as_array_mut().unwrap() {
        p["state"] = "done".into();
        p["done_at"] = "2026-12-15T19:10:00Z".into();
    }
    write_json(&job, &j);
    let n2 = sorties(&j).len();
    let files_before = std::fs::read_dir(dir.path()).unwrap().count();
    let out = ok(run(&["resume", js]));
    assert!(
        out.contains("the whole coverage path is sprayed and every point is done; nothing to plan"),
        "{out}"
    );
    assert_eq!(sorties(&json(&job)).len(), n2);
    assert_eq!(std::fs::read_dir(dir.path()).unwrap().count(), files_before);
}

#[test]
fn resume_of_a_mixed_job_with_a_broken_sortie_or_job_exits_2_with_one_line() {
    let dir = tempfile::tempdir().expect("tmp");
    let job = planned_mixed(dir.path());
    let js = job.to_str().unwrap();
    let before = std::fs::read(&job).unwrap();
    // a point recorded in a sortie the job does not have
    let mut j = json(&job);
    j["points"][0]["sortie"] = 99.into();
    write_json(&job, &j);
    let o = run(&["resume", js]);
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{err}");
    assert!(err.contains("points: P1 is in sortie 99"), "{err}");
    assert_eq!(err.trim().lines().count(), 1, "{err}");
    // --connect without a sortie uploaded: exit 2, nothing changed
    std::fs::write(&job, &before).unwrap();
    let o = run(&["resume", js, "--connect", "udpout:127.0.0.1:9"]);
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{err}");
    assert!(err.contains("no sortie was uploaded"), "{err}");
    assert_eq!(std::fs::read(&job).unwrap(), before);
}
