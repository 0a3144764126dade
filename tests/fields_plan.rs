//! Every field under 100 ha of the farm-file corpus imports and plans as
//! an area job that passes the area checks (issue 18's goal): `plan FILE
//! --field N` writes its mission (the checks run before anything is
//! written), and its report sprays nowhere forbidden.
//!
//! The fields come from the corpus `INDEX.json` (`tests/data/fields`, or
//! `SPRAYPLAN_FIELDS_CORPUS`), read by `sprayplan fields --json`: every
//! field with a boundary under 100 ha, of every farm format, except
//! AgOpenGPS's worked-area coverage patches (the `Sections` placemarks the
//! index tells from its `Boundaries`) and the files the index notes as "not
//! farm data" (the Mission Planner no-fly-zone KMZs). CI plans the fields of at most
//! [`CI_MAX_VERTICES`] outer vertices and each GeoTIFF raster's largest
//! part (field 1) with its parts of at most that many vertices;
//! `tools/plan_fields.sh` plans them all (minutes), with the same rules.
//!
//! A field copied into several files (the same area to the m² and the
//! same vertex count) is planned once.
//!
//! A field narrower than the default 5 m swath is refused naming that; it
//! is planned again with a 2 m swath. The pump's flow is the import's
//! choice. A field whose prescription "cannot be flown" (rates further
//! apart than the speeds a constant-flow pump has) may be refused so, in
//! one line; nothing else.

use serde_json::Value;
use std::path::{Path, PathBuf};
use std::process::Command;

/// Outer vertices of the largest field CI plans (a raster's largest part whatever its count).
const CI_MAX_VERTICES: usize = 100;

fn corpus() -> PathBuf {
    match std::env::var_os("SPRAYPLAN_FIELDS_CORPUS") {
        Some(p) => PathBuf::from(p),
        None => Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data/fields"),
    }
}

fn sprayplan(args: &[&str]) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_sprayplan"))
        .args(args)
        .output()
        .unwrap_or_else(|e| panic!("sprayplan runs: {e}"))
}

struct Candidate {
    file: PathBuf,
    label: String,
    number: usize,
    vertices: usize,
    raster: bool,
}

/// Every field under 100 ha the index's main files hold (see the module docs).
fn candidates(root: &Path) -> Vec<Candidate> {
    let text = std::fs::read_to_string(root.join("INDEX.json"))
        .unwrap_or_else(|e| panic!("{}: {e}", root.display()));
    let index: Vec<Value> = serde_json::from_str(&text).unwrap_or_else(|e| panic!("{e}"));
    let mut out = vec![];
    // the same field copied into several files (area to the m², vertices) is planned once
    let mut seen = std::collections::BTreeSet::new();
    for e in &index {
        let kind = e["kind"].as_str().unwrap_or("");
        let rel = e["file"].as_str().unwrap_or("");
        let file = root.join(rel);
        let not_farm = e["notes"]
            .as_array()
            .into_iter()
            .flatten()
            .any(|n| n.as_str().is_some_and(|n| n.contains("not farm data")));
        if e["role"] != "main" || not_farm || !file.exists() {
            continue;
        }
        let boundaries: Option<Vec<&str>> = e["expected"]["placemarks_in_Boundaries_folders"]
            .as_array()
            .map(|v| v.iter().filter_map(Value::as_str).collect());
        let o = sprayplan(&["fields", file.to_str().unwrap_or(""), "--json"]);
        if !o.status.success() {
            continue; // refused files: tests/fields_corpus.rs
        }
        let s: Value = serde_json::from_slice(&o.stdout).unwrap_or_else(|e| panic!("{rel}: {e}"));
        for (i, f) in s["fields"].as_array().into_iter().flatten().enumerate() {
            let Some(a) = f["area_m2"].as_f64() else {
                continue;
            };
            let name = f["name"].as_str().unwrap_or("");
            if a >= 1e6 || boundaries.as_ref().is_some_and(|b| !b.contains(&name)) {
                continue;
            }
            let vertices = f["outer_vertices"].as_u64().unwrap_or(0) as usize;
            if !seen.insert((a.round() as i64, vertices)) {
                continue;
            }
            out.push(Candidate {
                file: file.clone(),
                label: format!("{rel} field {} {name:?}", i + 1),
                number: i + 1,
                vertices,
                raster: kind == "geotiff",
            });
        }
    }
    out
}

/// Plans `c` as an area job; `Err` says why not.
fn plan(c: &Candidate, dir: &Path) -> Result<(), String> {
    let out = dir.join(format!("f{}.waypoints", c.number));
    let report = dir.join(format!("f{}.json", c.number));
    let n = c.number.to_string();
    let run = |swath: &str| {
        sprayplan(&[
            "plan",
            c.file.to_str().unwrap_or(""),
            "--field",
            &n,
            "--obstacle-height",
            "10",
            "--swath",
            swath,
            "-o",
            out.to_str().unwrap_or(""),
            "--report",
            report.to_str().unwrap_or(""),
            "-q",
        ])
    };
    let mut o = run("5");
    let err = String::from_utf8_lossy(&o.stderr).to_string();
    if !o.status.success() && err.contains("no 5 m swath fits") {
        o = run("2");
    }
    if !o.status.success() {
        let err = String::from_utf8_lossy(&o.stderr).trim().to_string();
        if o.status.code() == Some(2) && err.contains("cannot be flown") && err.lines().count() == 1
        {
            return Ok(());
        }
        return Err(err);
    }
    // one file per sortie (`f1-s1.waypoints`, ...) or the one sortie's
    let stem = format!("f{}", c.number);
    let written = std::fs::read_dir(dir)
        .map(|rd| {
            rd.filter_map(Result::ok)
                .map(|e| e.file_name().to_string_lossy().to_string())
                .filter(|f| f.starts_with(&stem) && f.ends_with(".waypoints"))
                .count()
        })
        .unwrap_or(0);
    if written == 0 {
        return Err("no mission written".into());
    }
    let r: Value = serde_json::from_str(&std::fs::read_to_string(&report).unwrap_or_default())
        .map_err(|e| format!("report: {e}"))?;
    let forbidden = r["area"]["forbidden_m2"].as_f64();
    if forbidden != Some(0.0) {
        return Err(format!("sprayed where forbidden: {forbidden:?} m²"));
    }
    let covered = r["area"]["covered_pct"].as_f64().unwrap_or(0.0);
    if covered < 90.0 {
        return Err(format!("covers only {covered} % of the sprayable area"));
    }
    Ok(())
}

fn plan_all(filter: impl Fn(&Candidate) -> bool) -> usize {
    let root = corpus();
    let dir = tempfile::tempdir().unwrap_or_else(|e| panic!("{e}"));
    let all: Vec<Candidate> = candidates(&root).into_iter().filter(filter).collect();
    let failed: Vec<String> = all
        .iter()
        .enumerate()
        .filter_map(|(k, c)| {
            let d = dir.path().join(k.to_string());
            std::fs::create_dir_all(&d).ok()?;
            plan(c, &d).err().map(|e| format!("{}: {e}", c.label))
        })
        .collect();
    assert!(
        failed.is_empty(),
        "{} of {} fields do not plan:\n{}",
        failed.len(),
        all.len(),
        failed.join("\n")
    );
    all.len()
}

#[test]
fn every_small_corpus_field_plans_as_an_area_job() {
    let n = plan_all(|c| !c.raster && c.vertices <= CI_MAX_VERTICES);
    assert!(n >= 30, "only {n} fields planned");
}

#[test]
fn every_raster_field_plans_as_an_area_job() {
    let n = plan_all(|c| c.raster && (c.number == 1 || c.vertices <= CI_MAX_VERTICES));
    assert!(n >= 3, "only {n} raster fields planned");
}
