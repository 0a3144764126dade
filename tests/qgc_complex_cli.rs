//! QGroundControl plans with complex items in `show` and `convert` (issue 18):
//! a survey or a corridor scan becomes the items QGroundControl generated
//! inside it (`TransectStyleComplexItem.Items`), in place, numbered on from
//! the items before it; what cannot be read is refused with exit 2, one
//! line naming the item (index, kind, version), and nothing written.
//!
//! The survey is QGroundControl's own output from MAVSDK's test plans (the
//! corpus copy in `tests/data/fields/qgc-plan`): the `wrong_version` file is
//! MAVSDK's valid survey plan with its version raised from 5 to 9, so the
//! test puts the 5 back. The corridor and structure scans
//! (`tests/data/qgc_complex`) are written with every key QGroundControl 4
//! saves. Goldens: `tests/data/qgc_complex/*.waypoints`
//! (`UPDATE_GOLDEN=1` rewrites them).

use serde_json::Value;
use std::path::{Path, PathBuf};
use std::process::Command;

fn data(rel: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("tests/data")
        .join(rel)
}

fn run(args: &[&str]) -> (i32, String, String) {
    let out = Command::new(env!("CARGO_BIN_EXE_sprayplan"))
        .args(args)
        .output()
        .unwrap_or_else(|e| panic!("sprayplan runs: {e}"));
    (
        out.status.code().unwrap_or(-1),
        String::from_utf8_lossy(&out.stdout).into_owned(),
        String::from_utf8_lossy(&out.stderr).into_owned(),
    )
}

const MAVSDK_SURVEY: &str =
    "fields/qgc-plan/mavsdk_qgroundcontrol_sample_with_survey_wrong_version.plan";

/// MAVSDK's survey plan as QGroundControl saved it (version 5).
fn survey_plan(dir: &Path) -> (PathBuf, Value) {
    let text = std::fs::read_to_string(data(MAVSDK_SURVEY)).unwrap_or_else(|e| panic!("{e}"));
    let mut v: Value = serde_json::from_str(&text).unwrap_or_else(|e| panic!("{e}"));
    assert_eq!(
        v["mission"]["items"][1]["version"], 9,
        "the corpus file changed"
    );
    v["mission"]["items"][1]["version"] = 5.into();
    let path = dir.join("survey.plan");
    std::fs::write(&path, serde_json::to_string_pretty(&v).unwrap_or_default())
        .unwrap_or_else(|e| panic!("{e}"));
    (path, v)
}

fn golden(name: &str, text: &str) {
    let path = data("qgc_complex").join(name);
    if std::env::var_os("UPDATE_GOLDEN").is_some_and(|v| v == "1") {
        std::fs::write(&path, text).unwrap_or_else(|e| panic!("{e}"));
        return;
    }
    let want = std::fs::read_to_string(&path)
        .unwrap_or_else(|e| panic!("{}: {e} (UPDATE_GOLDEN=1 writes it)", path.display()));
    assert!(
        want == text,
        "{name} differs from its golden (UPDATE_GOLDEN=1 rewrites it):\n{text}"
    );
}

/// The rows of a `.waypoints` file after its header.
fn rows(text: &str) -> Vec<Vec<String>> {
    text.lines()
        .skip(1)
        .map(|l| l.split('\t').map(str::to_string).collect())
        .collect()
}

fn convert(input: &Path, dir: &Path) -> (String, String) {
    let out = dir.join("out.waypoints");
    let (code, _, err) = run(&[
        "convert",
        input.to_str().unwrap_or(""),
        out.to_str().unwrap_or(""),
    ]);
    assert_eq!(code, 0, "convert {}: {err}", input.display());
    (
        std::fs::read_to_string(&out).unwrap_or_else(|e| panic!("{e}")),
        err,
    )
}

/// Each generated item's command, frame and position is the saved one.
fn assert_rows_are_the_items(rows: &[Vec<String>], items: &[Value], first: usize) {
    for (k, it) in items.iter().enumerate() {
        let row = &rows[first + k];
        assert_eq!(row[0], (first + k).to_string(), "row {} seq", first + k);
        assert_eq!(row[2], it["frame"].to_string(), "row {} frame", first + k);
        assert_eq!(
            row[3],
            it["command"].to_string(),
            "row {} command",
            first + k
        );
        for (col, p) in [(8, 4), (9, 5)] {
            let want = it["params"][p].as_f64().unwrap_or(0.0);
            let got: f64 = row[col].parse().unwrap_or(f64::NAN);
            assert!(
                (got - want).abs() < 1e-7,
                "row {} param {p}: {got} vs {want}",
                first + k
            );
        }
    }
}

#[test]
fn a_qgc_survey_converts_to_the_items_qgroundcontrol_generated() {
    let d = tempfile::tempdir().unwrap_or_else(|e| panic!("{e}"));
    let (plan, v) = survey_plan(d.path());
    let (text, err) = convert(&plan, d.path());
    let items = v["mission"]["items"][1]["TransectStyleComplexItem"]["Items"]
        .as_array()
        .cloned()
        .unwrap_or_default();
    assert_eq!(items.len(), 12);
    let rows = rows(&text);
    // home, the speed change before the survey, its 12 items
    assert_eq!(rows.len(), 2 + 12, "{text}");
    assert_eq!(
        rows[1][3], "530",
        "the simple item before the survey stays row 1"
    );
    assert_rows_are_the_items(&rows, &items, 2);
    assert!(
        err.contains("mission.items[1] (survey version 5): its 12 generated items")
            && err.contains("rows 2-13"),
        "the note says where the rows came from: {err}"
    );
    golden("mavsdk_survey.waypoints", &text);
    // and show reads it: the table lists every row, exit 0
    let (code, out, err) = run(&["show", plan.to_str().unwrap_or("")]);
    assert_eq!(code, 0, "{err}");
    assert!(out.contains("206"), "{out}");
}

#[test]
fn a_qgc_corridor_scan_converts_between_the_items_around_it() {
    let d = tempfile::tempdir().unwrap_or_else(|e| panic!("{e}"));
    let plan = data("qgc_complex/corridor_scan.plan");
    let v: Value = serde_json::from_str(&std::fs::read_to_string(&plan).unwrap_or_default())
        .unwrap_or_else(|e| panic!("{e}"));
    let items = v["mission"]["items"][1]["TransectStyleComplexItem"]["Items"]
        .as_array()
        .cloned()
        .unwrap_or_default();
    let (text, err) = convert(&plan, d.path());
    let rows = rows(&text);
    // home, takeoff, the corridor's items, RTL after them
    assert_eq!(rows.len(), 2 + items.len() + 1, "{text}");
    assert_eq!(rows[1][3], "22");
    assert_rows_are_the_items(&rows, &items, 2);
    assert_eq!(rows[2 + items.len()][3], "20", "RTL follows the corridor");
    assert!(err.contains("(CorridorScan version 2)"), "{err}");
    golden("corridor_scan.waypoints", &text);
    // back to a .plan: the same rows, now as simple items
    let back = d.path().join("back.plan");
    let out = d.path().join("out.waypoints");
    let (code, _, err) = run(&[
        "convert",
        out.to_str().unwrap_or(""),
        back.to_str().unwrap_or(""),
    ]);
    assert_eq!(code, 0, "{err}");
    let (again, _) = convert(&back, d.path());
    assert_eq!(again, text, ".plan -> .waypoints -> .plan -> .waypoints");
}

/// A complex item that cannot be read: exit 2, one line naming the file and
/// the item, and no output file.
fn refused(plan: &Path, want: &[&str]) {
    let d = tempfile::tempdir().unwrap_or_else(|e| panic!("{e}"));
    let out = d.path().join("out.waypoints");
    for args in [
        vec![
            "convert",
            plan.to_str().unwrap_or(""),
            out.to_str().unwrap_or(""),
        ],
        vec!["show", plan.to_str().unwrap_or("")],
    ] {
        let (code, stdout, err) = run(&args);
        assert_eq!(code, 2, "{args:?}: {err}");
        assert!(!out.exists(), "nothing written");
        assert!(stdout.is_empty(), "{stdout}");
        let line = err.trim();
        assert_eq!(line.lines().count(), 1, "{line}");
        assert!(line.contains(&*plan.display().to_string()), "{line}");
        for w in want {
            assert!(line.contains(w), "`{w}` in: {line}");
        }
        assert!(!line.contains("panicked"), "{line}");
    }
}

#[test]
fn a_survey_of_a_version_qgroundcontrol_does_not_write_is_refused_naming_it() {
    refused(
        &data(MAVSDK_SURVEY),
        &["mission.items[1]", "survey version 9", "cannot be read"],
    );
}

#[test]
fn a_survey_without_its_generated_items_is_refused_naming_it() {
    refused(
        &data("fields/qgc-plan/mavsdk_qgroundcontrol_sample_with_survey_missing_items.plan"),
        &[
            "mission.items[1].TransectStyleComplexItem",
            "survey version 5: no `Items`",
        ],
    );
}

#[test]
fn a_structure_scan_is_refused_because_qgroundcontrol_saves_no_items_for_it() {
    refused(
        &data("qgc_complex/structure_scan.plan"),
        &[
            "mission.items[1]",
            "StructureScan version 3",
            "no item to fly",
        ],
    );
}

#[test]
fn unreadable_complex_items_are_refused_naming_kind_version_and_index() {
    let d = tempfile::tempdir().unwrap_or_else(|e| panic!("{e}"));
    let (_, base) = survey_plan(d.path());
    type Edit = fn(&mut Value);
    let cases: [(&str, Edit, &[&str]); 7] = [
        (
            "empty",
            |v| v["TransectStyleComplexItem"]["Items"] = serde_json::json!([]),
            &[
                "mission.items[1].TransectStyleComplexItem.Items",
                "survey version 5 holds no generated items",
            ],
        ),
        (
            "kind",
            |v| v["complexItemType"] = "spiral".into(),
            &[
                "mission.items[1]",
                "spiral version 5",
                "not a complex item sprayplan reads",
            ],
        ),
        (
            "qgc3",
            |v| v["version"] = 3.into(),
            &["mission.items[1]", "survey version 3", "QGroundControl 3.x"],
        ),
        (
            "inner",
            |v| v["TransectStyleComplexItem"]["version"] = 7.into(),
            &[
                "mission.items[1].TransectStyleComplexItem",
                "TransectStyleComplexItem version 7",
            ],
        ),
        (
            "noinner",
            |v| {
                if let Some(o) = v.as_object_mut() {
                    o.remove("TransectStyleComplexItem");
                }
            },
            &[
                "mission.items[1]",
                "survey version 5: has no `TransectStyleComplexItem`",
            ],
        ),
        (
            "badsub",
            |v| v["TransectStyleComplexItem"]["Items"][3]["params"] = serde_json::json!([1, 2]),
            &[
                "mission.items[1].TransectStyleComplexItem.Items[3].params",
                "expected 7 params",
            ],
        ),
        (
            "noversion",
            |v| v["version"] = "five".into(),
            &["mission.items[1]", "expected a whole version number"],
        ),
    ];
    for (name, edit, want) in cases {
        let mut v = base.clone();
        edit(&mut v["mission"]["items"][1]);
        let path = d.path().join(format!("{name}.plan"));
        std::fs::write(&path, serde_json::to_string_pretty(&v).unwrap_or_default())
            .unwrap_or_else(|e| panic!("{e}"));
        refused(&path, want);
    }
}
