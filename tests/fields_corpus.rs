//! `sprayplan fields --json` on every file of the real farm-file corpus,
//! checked against the facts its `INDEX.json` gives (computed independently
//! with pyproj / shapely / lxml): every field, areas within 0.5 %, the same
//! outer-vertex and hole counts, every exclusion, zones with the same rates
//! and units; the broken files refused with exit 2 and one line. Each file
//! is read in at most 1 s.
//!
//! The corpus is `tests/data/fields` (a copy of the shared corpus without
//! the two files without a licence and the detail files of the two
//! shapefiles that are refused); `SPRAYPLAN_FIELDS_CORPUS`
//! points the test at another copy.

use serde_json::Value;
use std::path::{Path, PathBuf};
use std::process::Command;
use std::time::{Duration, Instant};

fn corpus() -> PathBuf {
    match std::env::var_os("SPRAYPLAN_FIELDS_CORPUS") {
        Some(p) => PathBuf::from(p),
        None => Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data/fields"),
    }
}

struct Run {
    code: i32,
    json: Option<Value>,
    stderr: String,
    took: Duration,
}

fn fields_json(path: &Path) -> Run {
    let t = Instant::now();
    let o = Command::new(env!("CARGO_BIN_EXE_sprayplan"))
        .arg("fields")
        .arg(path)
        .arg("--json")
        .output()
        .expect("sprayplan runs");
    let took = t.elapsed();
    Run {
        code: o.status.code().unwrap_or(-1),
        json: serde_json::from_slice(&o.stdout).ok(),
        stderr: String::from_utf8_lossy(&o.stderr).into_owned(),
        took,
    }
}

fn close(ours: f64, theirs: f64) -> bool {
    // 0.5 %, or 1 m² for the degenerate slivers of a few square metres.
    (ours - theirs).abs() <= (0.005 * theirs.abs()).max(1.0)
}

fn notes_say(e: &Value, what: &str) -> bool {
    e["notes"].as_array().is_some_and(|n| {
        n.iter()
            .any(|s| s.as_str().is_some_and(|s| s.contains(what)))
    })
}

/// Why the index says the file must be refused, if it does.
fn refusal(e: &Value) -> Option<&'static str> {
    let ex = &e["expected"];
    match e["kind"].as_str().unwrap_or("") {
        "isoxml" => {
            if notes_say(e, "which is not present") {
                Some("a missing external file")
            } else if notes_say(e, "grid binary") && notes_say(e, "missing") {
                Some("a missing grid")
            } else if notes_say(e, "grid type 2 binary is") {
                Some("a grid of the wrong length")
            } else if ex["fields"].as_array().is_none_or(|f| f.is_empty()) {
                Some("no partfield")
            } else {
                None
            }
        }
        "kml" | "kmz" => {
            if ex["parse_ok"] == Value::Bool(false) {
                Some("invalid XML")
            } else if ex["polygon_placemark_count"].as_u64() == Some(0) {
                Some("no polygon placemark")
            } else {
                None
            }
        }
        "shp" => {
            if ex["polygon_feature_count"].as_u64() == Some(0) {
                Some("no polygon record")
            } else if notes_say(e, "the .prj does not match the data") {
                Some("coordinates outside WGS84 after the .prj")
            } else {
                None
            }
        }
        "qgc-plan" => {
            let polys = ex["complex_items"]
                .as_array()
                .map(|c| c.iter().filter(|i| i["polygon_vertices"].is_u64()).count())
                .unwrap_or(0)
                + ex["geofence_polygons"].as_array().map_or(0, Vec::len);
            (polys == 0).then_some("no polygon")
        }
        _ => None,
    }
}

/// `"216.25 kg/ha (DDI 0006, raw 21625)"` → (216.25, "kg/ha").
fn parse_rate(s: &str) -> Option<(f64, String)> {
    let (head, _) = s.split_once(" (DDI")?;
    let (num, unit) = head.split_once(' ')?;
    let unit = match unit {
        "kg/m³ (=g/l)" => "kg/m3",
        u => u,
    };
    Some((num.parse().ok()?, unit.to_string()))
}

fn detail_fields(root: &Path, e: &Value) -> Vec<Value> {
    if let Some(f) = e["expected_detail_file"].as_str() {
        let text = std::fs::read_to_string(root.join(f)).expect("detail file");
        let d: Value = serde_json::from_str(&text).expect("detail JSON");
        return d["fields"].as_array().cloned().unwrap_or_default();
    }
    e["expected"]["fields"]
        .as_array()
        .cloned()
        .unwrap_or_default()
}

fn check_field(
    file: &str,
    i: usize,
    ours: &Value,
    want_vertices: &Value,
    want_holes: &Value,
    want_area: &Value,
    errs: &mut Vec<String>,
) {
    let tag = format!("{file} field {i} ({})", ours["name"]);
    if ours["outer_vertices"] != *want_vertices {
        errs.push(format!(
            "{tag}: outer_vertices {} != {}",
            ours["outer_vertices"], want_vertices
        ));
    }
    if ours["holes"] != *want_holes {
        errs.push(format!("{tag}: holes {} != {}", ours["holes"], want_holes));
    }
    match (ours["area_m2"].as_f64(), want_area.as_f64()) {
        (Some(a), Some(b)) if close(a, b) => {}
        (None, None) => {}
        (a, b) => errs.push(format!("{tag}: area {a:?} != {b:?}")),
    }
}

#[test]
fn every_corpus_file_reads_as_its_index_says() {
    let root = corpus();
    let index: Vec<Value> = serde_json::from_str(
        &std::fs::read_to_string(root.join("INDEX.json")).expect("INDEX.json"),
    )
    .expect("INDEX.json parses");
    let mut errs = vec![];
    let mut checked = 0;
    let mut refused = 0;
    let mut fields_checked = 0;
    for e in index.iter().filter(|e| e["role"] == "main") {
        let file = e["file"].as_str().unwrap();
        let kind = e["kind"].as_str().unwrap();
        let path = root.join(file);
        if !path.exists() {
            continue;
        }
        checked += 1;
        let r = fields_json(&path);
        if r.took > Duration::from_secs(1) {
            errs.push(format!("{file}: read in {:?} (> 1 s)", r.took));
        }
        if let Some(why) = refusal(e) {
            refused += 1;
            let lines = r.stderr.trim().lines().count();
            if r.code != 2 || lines != 1 || !r.stderr.contains(file.rsplit('/').next().unwrap()) {
                errs.push(format!("{file}: should be refused ({why}) with exit 2 and one line naming it; got {} {:?}", r.code, r.stderr));
            }
            continue;
        }
        let Some(j) = r.json.filter(|_| r.code == 0) else {
            errs.push(format!("{file}: exit {} {}", r.code, r.stderr.trim()));
            continue;
        };
        let ours = j["fields"].as_array().cloned().unwrap_or_default();
        let ex = &e["expected"];
        match kind {
            "isoxml" => {
                let want = ex["fields"].as_array().unwrap();
                if ours.len() != want.len() {
                    errs.push(format!(
                        "{file}: {} fields, index says {}",
                        ours.len(),
                        want.len()
                    ));
                }
                for (i, w) in want.iter().enumerate() {
                    let Some(o) = ours.iter().find(|o| o["id"] == w["id"]) else {
                        errs.push(format!("{file}: field {} missing", w["id"]));
                        continue;
                    };
                    fields_checked += 1;
                    if o["name"] != w["name"] {
                        errs.push(format!(
                            "{file}: field {}: name {} != {}",
                            w["id"], o["name"], w["name"]
                        ));
                    }
                    check_field(
                        file,
                        i,
                        o,
                        &w["outer_boundary_vertex_count"],
                        &w["holes"],
                        &w["area_m2"],
                        &mut errs,
                    );
                    let n_excl = o["exclusions"].as_array().map_or(0, Vec::len);
                    if Some(n_excl as u64) != w["exclusions"].as_u64() {
                        errs.push(format!(
                            "{file}: field {}: {n_excl} exclusions, index says {}",
                            w["id"], w["exclusions"]
                        ));
                    }
                    // Every rate of every zone of the field's tasks.
                    for p in ex["prescriptions"].as_array().unwrap() {
                        if p["partfield_ref"] != w["id"] {
                            continue;
                        }
                        for z in p["zones"].as_array().unwrap() {
                            for rate in z["rates"].as_array().unwrap() {
                                let Some((v, unit)) = parse_rate(rate.as_str().unwrap()) else {
                                    continue;
                                };
                                let found = o["zones"].as_array().unwrap().iter().any(|oz| {
                                    oz["unit"] == unit.as_str()
                                        && oz["rate"]
                                            .as_f64()
                                            .is_some_and(|r| (r - v).abs() <= 1e-9 + 1e-6 * v.abs())
                                });
                                if !found {
                                    errs.push(format!(
                                        "{file}: field {}: zone {} rate {rate} not listed",
                                        w["id"], z["code"]
                                    ));
                                }
                                if let Some(a) = z["polygon_area_m2"].as_f64() {
                                    let has = o["zones"].as_array().unwrap().iter().any(|oz| {
                                        oz["unit"] == unit.as_str()
                                            && oz["area_m2"].as_f64().is_some_and(|x| close(x, a))
                                    });
                                    if !has {
                                        errs.push(format!(
                                            "{file}: field {}: zone {} area {a} not listed",
                                            w["id"], z["code"]
                                        ));
                                    }
                                }
                            }
                        }
                    }
                }
            }
            "kml" | "kmz" | "shp" => {
                let want = detail_fields(&root, e);
                if ours.len() != want.len() {
                    errs.push(format!(
                        "{file}: {} fields, index says {}",
                        ours.len(),
                        want.len()
                    ));
                }
                for (i, (o, w)) in ours.iter().zip(&want).enumerate() {
                    fields_checked += 1;
                    if let Some(n) = w["name"].as_str() {
                        if o["name"] != n {
                            errs.push(format!("{file}: field {i}: name {} != {n:?}", o["name"]));
                        }
                    }
                    let area = if w["area_m2"].is_null() {
                        &w["area_m2_geodesic"]
                    } else {
                        &w["area_m2"]
                    };
                    // Degenerate coverage slivers: the index has no area for them.
                    if area.is_null() {
                        continue;
                    }
                    check_field(
                        file,
                        i,
                        o,
                        &w["outer_boundary_vertex_count"],
                        &w["holes"],
                        area,
                        &mut errs,
                    );
                }
            }
            "poly" => {
                fields_checked += 1;
                let o = &ours[0];
                check_field(
                    file,
                    0,
                    o,
                    &ex["polygon_vertices"],
                    &Value::from(0),
                    &ex["polygon_area_m2_geodesic"],
                    &mut errs,
                );
                let want_fmt = if ex["looks_like_fence_file"] == Value::Bool(true) {
                    "fence"
                } else {
                    "poly"
                };
                if j["format"] != want_fmt {
                    errs.push(format!("{file}: format {} != {want_fmt}", j["format"]));
                }
            }
            "qgc-plan" => {
                let want: Vec<&Value> = ex["complex_items"]
                    .as_array()
                    .unwrap()
                    .iter()
                    .filter(|c| c["polygon_vertices"].is_u64())
                    .collect();
                if ours.len() != want.len() {
                    errs.push(format!(
                        "{file}: {} fields, index says {}",
                        ours.len(),
                        want.len()
                    ));
                }
                for (i, (o, w)) in ours.iter().zip(want).enumerate() {
                    fields_checked += 1;
                    check_field(
                        file,
                        i,
                        o,
                        &w["polygon_vertices"],
                        &Value::from(0),
                        &w["polygon_area_m2_geodesic"],
                        &mut errs,
                    );
                }
            }
            "geotiff" => {
                // the data cells, a field per separate part; a zone per
                // value of a class band: their sums against the index
                let band = &ex["bands"][0];
                if ours.is_empty() {
                    errs.push(format!("{file}: no field"));
                    continue;
                }
                fields_checked += ours.len();
                let near = |a: f64, b: f64| (a - b).abs() <= 0.005 * b;
                let (got, want) = (
                    ours.iter()
                        .map(|o| o["area_m2"].as_f64().unwrap_or(0.0))
                        .sum::<f64>(),
                    band["valid_area_m2"].as_f64().unwrap_or(-1.0),
                );
                if !near(got, want) {
                    errs.push(format!(
                        "{file}: area {got} m² over {} field(s), index {want} m² of data cells",
                        ours.len()
                    ));
                }
                let zones: Vec<Value> = ours
                    .iter()
                    .flat_map(|o| o["zones"].as_array().cloned().unwrap_or_default())
                    .collect();
                match band["area_m2_per_value"].as_object() {
                    Some(per) => {
                        let mut values: Vec<f64> =
                            zones.iter().filter_map(|z| z["rate"].as_f64()).collect();
                        values.sort_by(f64::total_cmp);
                        values.dedup();
                        if values.len() != per.len() {
                            errs.push(format!(
                                "{file}: {} zone values, index has {} values",
                                values.len(),
                                per.len()
                            ));
                        }
                        for (v, a) in per {
                            let rate: f64 = v.parse().unwrap_or(f64::NAN);
                            let want = a.as_f64().unwrap_or(-1.0);
                            let of: Vec<&Value> = zones
                                .iter()
                                .filter(|z| z["rate"].as_f64() == Some(rate))
                                .collect();
                            let sum: f64 = of
                                .iter()
                                .map(|z| z["area_m2"].as_f64().unwrap_or(0.0))
                                .sum();
                            if of.is_empty() {
                                errs.push(format!("{file}: no zone of value {v}"));
                            } else if !of.iter().all(|z| z["unit"] == "zone") || !near(sum, want) {
                                errs.push(format!(
                                    "{file}: zone {v}: {sum} m² over {} field(s), index {want} m²",
                                    of.len()
                                ));
                            }
                        }
                    }
                    // a continuous band (yield, NDVI) has no zones
                    None => {
                        if !zones.is_empty() {
                            errs.push(format!(
                                "{file}: {} zones from a continuous band",
                                zones.len()
                            ));
                        }
                    }
                }
            }
            k => errs.push(format!("{file}: kind {k} not checked")),
        }
    }
    assert!(
        checked >= 60,
        "only {checked} corpus files found under {}",
        root.display()
    );
    assert!(
        refused >= 10 && fields_checked >= 100,
        "{refused} refused, {fields_checked} fields checked"
    );
    assert!(
        errs.is_empty(),
        "{} problems:\n{}",
        errs.len(),
        errs.join("\n")
    );
}
