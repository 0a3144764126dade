//! The files of a mission over a DEM (issue 17, item 8): QGroundControl's
//! terrain modes in `.plan` (and back), GeoJSON with altitudes (and back),
//! `show --dem` on every format, and `resume --dem`.

use serde_json::Value;
use sprayplan::formats::{read_mission, MissionFormat};
use sprayplan::mission::{cmd, MissionItem};
use sprayplan::terrain::Dem;
use std::path::{Path, PathBuf};
mod common;
use common::*;

fn ground(dem: &Dem, it: &MissionItem) -> f64 {
    dem.elevation(f64::from(it.x) / 1e7, f64::from(it.y) / 1e7)
        .expect("over the DEM")
}

fn has_place(it: &MissionItem) -> bool {
    matches!(
        it.command,
        cmd::NAV_WAYPOINT | cmd::NAV_LOITER_TIME | cmd::NAV_TAKEOFF | cmd::NAV_LAND
    ) && (it.x != 0 || it.y != 0)
}

/// Plans the hilly field with `extra` flags into `dir/NAME.{waypoints,plan,geojson}`.
fn plan_hilly(dir: &Path, name: &str, extra: &[&str]) -> (PathBuf, PathBuf, PathBuf) {
    let wp = dir.join(format!("{name}.waypoints"));
    let plan = dir.join(format!("{name}.plan"));
    let geo = dir.join(format!("{name}.geojson"));
    let scenario = repo("missions/hilly-field.json");
    let mut args = vec![
        "plan",
        s(&scenario),
        "-o",
        s(&wp),
        "--plan",
        s(&plan),
        "--geojson",
        s(&geo),
        "--quiet",
    ];
    args.extend(extra);
    ok(run(&args));
    (wp, plan, geo)
}

fn read(path: &Path, f: MissionFormat) -> sprayplan::mission::MissionSet {
    read_mission(&std::fs::read_to_string(path).unwrap(), f).unwrap()
}

fn json(path: &Path) -> Value {
    serde_json::from_str(&std::fs::read_to_string(path).unwrap()).unwrap()
}

#[test]
fn an_amsl_plan_is_qgcs_calculated_above_terrain_and_reads_back_to_the_same_items() {
    let dir = tempfile::tempdir().unwrap();
    let dem = hilly_dem();
    let (wp, plan, _) = plan_hilly(dir.path(), "amsl", &[]);
    let doc = json(&plan);
    assert_eq!(doc["mission"]["globalPlanAltitudeMode"], 3);
    let items = doc["mission"]["items"].as_array().unwrap();
    let set = read(&wp, MissionFormat::Waypoints);
    let mut moded = 0;
    for (k, v) in items.iter().enumerate() {
        let it = &set.mission[k + 1];
        let Some(mode) = v.get("AltitudeMode") else {
            assert!(!has_place(it), "item {}: {v}", k + 1);
            continue;
        };
        moded += 1;
        assert_eq!(mode, 3, "{v}");
        assert_eq!(v["frame"], 0, "{v}");
        let p7 = v["params"][6].as_f64().unwrap();
        assert_eq!(v["AMSLAltAboveTerrain"].as_f64(), Some(p7), "{v}");
        // Altitude is the height above the DEM's ground: the spray height, 0 on landing
        let want = if it.command == cmd::NAV_LAND {
            0.0
        } else {
            6.0
        };
        let alt = v["Altitude"].as_f64().unwrap();
        assert!((alt - want).abs() < 0.002, "{v}");
        assert!((p7 - ground(&dem, it) - alt).abs() < 0.002, "{v}");
    }
    assert!(moded > 20, "{moded}");
    // read back: the very items of the .waypoints
    let back = read(&plan, MissionFormat::Plan);
    assert_eq!(back.mission.len(), set.mission.len());
    for (a, b) in back.mission.iter().zip(&set.mission).skip(1) {
        assert_eq!(a, b);
    }
}

#[test]
fn a_terrain_frame_plan_is_qgcs_terrain_frame_with_the_dems_amsl_beside() {
    let dir = tempfile::tempdir().unwrap();
    let dem = hilly_dem();
    let (wp, plan, _) = plan_hilly(dir.path(), "terrain", &["--alt-frame", "terrain"]);
    let doc = json(&plan);
    assert_eq!(doc["mission"]["globalPlanAltitudeMode"], 4);
    let set = read(&wp, MissionFormat::Waypoints);
    for (k, v) in doc["mission"]["items"]
        .as_array()
        .unwrap()
        .iter()
        .enumerate()
    {
        let Some(mode) = v.get("AltitudeMode") else {
            continue;
        };
        let it = &set.mission[k + 1];
        assert_eq!(
            (mode.as_u64(), v["frame"].as_u64()),
            (Some(4), Some(10)),
            "{v}"
        );
        assert_eq!(v["Altitude"], v["params"][6], "{v}");
        let amsl = v["AMSLAltAboveTerrain"].as_f64().unwrap();
        let alt = v["Altitude"].as_f64().unwrap();
        assert!((amsl - ground(&dem, it) - alt).abs() < 0.002, "{v}");
    }
    let back = read(&plan, MissionFormat::Plan);
    for (a, b) in back.mission.iter().zip(&set.mission).skip(1) {
        assert_eq!(a, b);
    }
}

/// The hilly `.plan` with one item's fields edited.
fn edited_plan(dir: &Path, edit: impl FnOnce(&mut Value)) -> PathBuf {
    let (_, plan, _) = plan_hilly(dir, "e", &[]);
    let mut doc = json(&plan);
    let items = doc["mission"]["items"].as_array_mut().unwrap();
    let v = items
        .iter_mut()
        .find(|v| v["command"] == 16 && v.get("AltitudeMode").is_some())
        .unwrap();
    edit(v);
    let out = dir.join("edited.plan");
    std::fs::write(&out, serde_json::to_string_pretty(&doc).unwrap()).unwrap();
    out
}

fn show_refused(path: &Path, want: &str) {
    let o = run(&["show", s(path)]);
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{err}");
    assert_eq!(err.trim().lines().count(), 1, "{err}");
    assert!(err.contains(want), "wanted `{want}` in {err}");
}

#[test]
fn the_plan_reader_refuses_a_mode_that_disagrees_with_the_frame_and_fills_a_missing_amsl() {
    let dir = tempfile::tempdir().unwrap();
    // a terrain-frame mode on an AMSL item: QGC would show another height than flown
    let p = edited_plan(dir.path(), |v| v["AltitudeMode"] = 4.into());
    show_refused(
        &p,
        "AltitudeMode`: 4 (terrain frame) goes with frame 10, but the item's frame is 0",
    );
    // the two AMSL altitudes of a calculated-above-terrain item disagree
    let p = edited_plan(dir.path(), |v| v["AMSLAltAboveTerrain"] = 1.0.into());
    show_refused(&p, "disagree");
    // QGC saved it before its terrain came: nothing to fly
    let p = edited_plan(dir.path(), |v| {
        v["params"][6] = Value::Null;
        v["AMSLAltAboveTerrain"] = Value::Null;
    });
    show_refused(&p, "no AMSL altitude");
    // params[6] null but AMSLAltAboveTerrain known: that is the altitude
    let mut want = 0.0;
    let p = edited_plan(dir.path(), |v| {
        want = v["params"][6].as_f64().unwrap();
        v["params"][6] = Value::Null;
    });
    let set = read(&p, MissionFormat::Plan);
    assert!(set
        .mission
        .iter()
        .any(|it| (f64::from(it.z) - want).abs() < 1e-3));
    assert!(set.mission.iter().all(|it| !it.z.is_nan()));
}

#[test]
fn geojson_over_a_dem_has_every_altitude_and_reads_back_as_the_amsl_path() {
    let dir = tempfile::tempdir().unwrap();
    let dem = hilly_dem();
    let (wp, _, geo) = plan_hilly(dir.path(), "g", &[]);
    let doc = json(&geo);
    assert_eq!(doc["altitude_reference"], "AMSL");
    let at = |c: &Value| {
        let a = c.as_array().unwrap();
        assert_eq!(a.len(), 3, "{c}");
        let (lon, lat, z) = (
            a[0].as_f64().unwrap(),
            a[1].as_f64().unwrap(),
            a[2].as_f64().unwrap(),
        );
        (z, dem.elevation(lat, lon).unwrap())
    };
    for f in doc["features"].as_array().unwrap() {
        let kind = f["properties"]["kind"].as_str().unwrap();
        let c = &f["geometry"]["coordinates"];
        match kind {
            "field" | "obstacle" | "margin" => {
                for v in c[0].as_array().unwrap() {
                    let (z, g) = at(v);
                    assert!((z - g).abs() < 0.002, "{kind}: {v}");
                }
            }
            "spray_point" => {
                let (z, g) = at(c);
                assert!((z - g - 6.0).abs() < 0.002, "{c}");
            }
            "home" => {
                let (z, g) = at(c);
                assert!((z - g).abs() < 0.002, "{c}");
                assert_eq!(f["properties"]["alt_amsl_m"], c[2]);
            }
            "route" => {
                let pts = c.as_array().unwrap();
                // every vertex after take-off at the spray height over its ground
                // (the RTL line may fly higher; the landing is on the ground)
                let heights: Vec<f64> = pts
                    .iter()
                    .map(|v| {
                        let (z, g) = at(v);
                        z - g
                    })
                    .collect();
                assert!(heights[0].abs() < 0.002 && heights.last().unwrap().abs() < 0.002);
                assert!(
                    heights[1..heights.len() - 1].iter().all(|h| *h > 6.0 - 0.3),
                    "{heights:?}"
                );
                assert!((heights[1] - 6.0).abs() < 0.002, "take-off");
            }
            _ => {}
        }
    }
    // read back: AMSL waypoints at the mission's own heights, a loiter at each point
    let back = read(&geo, MissionFormat::GeoJson);
    let set = read(&wp, MissionFormat::Waypoints);
    assert_eq!(back.mission[1].command, cmd::NAV_TAKEOFF);
    let loiters = |m: &[MissionItem]| {
        m.iter()
            .filter(|it| it.command == cmd::NAV_LOITER_TIME)
            .count()
    };
    assert_eq!(loiters(&back.mission), loiters(&set.mission));
    for it in back.mission.iter().skip(1).filter(|it| has_place(it)) {
        assert_eq!(it.frame, 0);
        let near = set.mission.iter().filter(|m| has_place(m)).any(|m| {
            (m.x - it.x).abs() <= 1 && (m.y - it.y).abs() <= 1 && (m.z - it.z).abs() < 0.002
        });
        let above = f64::from(it.z) - ground(&dem, it);
        assert!(near || above >= 6.0 - 0.3, "{it:?}");
    }
    // and show --dem on it finds nothing
    let out = ok(run(&[
        "show",
        s(&geo),
        "--dem",
        s(&repo("missions/hilly-field.dem.tif")),
    ]));
    assert!(
        !out.contains("below the ground") && !out.contains("pump on:"),
        "{out}"
    );
}

/// `show FILE --dem`'s "above ground" column by row.
fn shown_heights(out: &str) -> Vec<(usize, f64)> {
    let table = out.split("above ground\n").nth(1).expect("a heights table");
    table
        .lines()
        .map_while(|l| {
            let f: Vec<&str> = l.split_whitespace().collect();
            let row = f.first()?.parse::<usize>().ok()?;
            let above = f.get(f.len().checked_sub(2)?)?.parse::<f64>().ok()?;
            Some((row, above))
        })
        .collect()
}

#[test]
fn show_dem_prints_every_rows_height_above_the_ground_in_every_format() {
    let dir = tempfile::tempdir().unwrap();
    let dem_path = repo("missions/hilly-field.dem.tif");
    let (wp, plan, _) = plan_hilly(dir.path(), "amsl", &[]);
    // `show --dem` reads a terrain-frame row as held over the real ground
    // (a rangefinder's): the job planned for one
    let mut sc = json(&repo("missions/hilly-field.json"));
    sc["terrain"]["dem"] = Value::String(dem_path.display().to_string());
    sc["terrain"]["follow"] = Value::String("rangefinder".into());
    let rf = dir.path().join("rangefinder.json");
    std::fs::write(&rf, sc.to_string()).unwrap();
    let twp = dir.path().join("terrain.waypoints");
    ok(run(&[
        "plan",
        s(&rf),
        "-o",
        s(&twp),
        "--quiet",
        "--alt-frame",
        "terrain",
    ]));
    for file in [&wp, &plan, &twp] {
        let out = ok(run(&["show", s(file), "--dem", s(&dem_path)]));
        let rows = shown_heights(&out);
        assert!(rows.len() > 20, "{out}");
        let set = read(file, MissionFormat::from_path(file).unwrap());
        for (row, above) in &rows {
            let it = &set.mission[*row];
            let want = match it.command {
                _ if *row == 0 => 0.0,
                cmd::NAV_LAND => 0.0,
                _ => 6.0,
            };
            assert!(
                (above - want).abs() < 0.006,
                "{}: row {row}: {above}\n{out}",
                file.display()
            );
        }
        assert!(
            out.contains("spray height 6.0 m ± 0.3 m above the ground, the take-off's"),
            "{out}"
        );
        assert!(out.contains(": ok"), "{out}");
    }
    // planned over the vehicle's terrain database (the default, TERRAIN_SPACING
    // 100): read over the ground that database holds, every row is at the
    // spray height; read as a rangefinder holds it, off by the database's error
    let (db, _, _) = plan_hilly(dir.path(), "database", &["--alt-frame", "terrain"]);
    let out = ok(run(&[
        "show",
        s(&db),
        "--dem",
        s(&dem_path),
        "--terrain-spacing",
        "100",
    ]));
    let rows = shown_heights(&out);
    assert!(rows.len() > 20, "{out}");
    let set = read(&db, MissionFormat::Waypoints);
    for (row, above) in &rows {
        let want = match set.mission[*row].command {
            _ if *row == 0 => 0.0,
            cmd::NAV_LAND => 0.0,
            _ => 6.0,
        };
        assert!((above - want).abs() < 0.006, "row {row}: {above}\n{out}");
    }
    assert!(out.contains(": ok"), "{out}");
    let out = ok(run(&["show", s(&db), "--dem", s(&dem_path)]));
    assert!(
        shown_heights(&out)
            .iter()
            .any(|(_, above)| (above - 6.0).abs() > 0.3),
        "{out}"
    );
}

/// The hilly scenario without its `terrain` (no DEM), written into `dir`.
fn flat_scenario(dir: &Path) -> PathBuf {
    let mut v: Value =
        serde_json::from_str(&std::fs::read_to_string(repo("missions/hilly-field.json")).unwrap())
            .unwrap();
    v.as_object_mut().unwrap().remove("terrain");
    let scenario = dir.join("flat.json");
    std::fs::write(&scenario, serde_json::to_string(&v).unwrap()).unwrap();
    scenario
}

/// [`flat_scenario`] planned: its mission, heights above home only.
fn planned_flat(dir: &Path) -> PathBuf {
    let wp = dir.join("flat.waypoints");
    ok(run(&[
        "plan",
        s(&flat_scenario(dir)),
        "-o",
        s(&wp),
        "--quiet",
    ]));
    wp
}

#[test]
fn show_dem_finds_a_flat_mission_flown_into_the_hills() {
    let dir = tempfile::tempdir().unwrap();
    // the hilly field planned without its DEM: heights above home only
    let wp = planned_flat(dir.path());
    let dem_path = repo("missions/hilly-field.dem.tif");
    let o = run(&["show", s(&wp), "--dem", s(&dem_path)]);
    let out = ok(o);
    assert!(out.contains("finding(s):"), "{out}");
    let findings: Vec<&str> = out.lines().filter(|l| l.contains("pump on:")).collect();
    assert!(!findings.is_empty(), "{out}");
    assert!(
        findings
            .iter()
            .all(|l| l.contains("the spray height 6.0 m (tolerance 0.3 m; the take-off's)")),
        "{findings:?}"
    );
    // the rows themselves: far from 6 m where the ground rises and falls
    let rows = shown_heights(&out);
    let spread = rows
        .iter()
        .skip(2)
        .map(|r| r.1)
        .fold(f64::NEG_INFINITY, f64::max)
        - rows
            .iter()
            .skip(2)
            .map(|r| r.1)
            .fold(f64::INFINITY, f64::min);
    assert!(spread > 3.0, "{rows:?}");
    // a given spray height: the same rows checked against it
    let out = ok(run(&[
        "show",
        s(&wp),
        "--dem",
        s(&dem_path),
        "--altitude",
        "30",
        "--tolerance",
        "0.5",
    ]));
    assert!(
        out.contains("spray height 30.0 m ± 0.5 m above the ground, given"),
        "{out}"
    );
    // a mission whose home the DEM does not reach: one line, exit 2
    let zurich = repo("missions/golden/paper-30.ardupilot.servo.waypoints");
    let o = run(&["show", s(&zurich), "--dem", s(&dem_path)]);
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{err}");
    assert_eq!(err.trim().lines().count(), 1, "{err}");
    assert!(err.contains("the DEM does not cover home (row 0"), "{err}");
}

#[test]
fn resume_lifts_the_new_sorties_over_the_dem_and_refuses_a_lifted_job_without_one() {
    let dir = tempfile::tempdir().unwrap();
    let dem_path = repo("missions/hilly-field.dem.tif");
    // a scenario without terrain.dem, planned with --dem: the job's sorties are AMSL
    let scenario = flat_scenario(dir.path());
    let job = dir.path().join("job.json");
    let wp = dir.path().join("m.waypoints");
    ok(run(&[
        "plan",
        s(&scenario),
        "--job",
        s(&job),
        "-o",
        s(&wp),
        "--dem",
        s(&dem_path),
        "--alt-frame",
        "terrain",
        "--quiet",
    ]));
    let o = run(&["resume", s(&job), "--sortie", "1"]);
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{err}");
    assert!(
        err.contains("in the terrain frame over a DEM") && err.contains("--dem FILE"),
        "{err}"
    );
    ok(run(&[
        "resume",
        s(&job),
        "--sortie",
        "1",
        "--dem",
        s(&dem_path),
        "--quiet",
    ]));
    let text = std::fs::read_to_string(&job).unwrap();
    let j: Value = serde_json::from_str(&text).unwrap();
    let sorties = j["sorties"].as_array().unwrap();
    assert!(sorties.len() >= 2, "{text}");
    let last = sorties.last().unwrap()["files"][0]["path"]
        .as_str()
        .unwrap();
    let path = dir.path().join(last);
    let set = read(&path, MissionFormat::Waypoints);
    // the job's own frame kept: every NAV item with a place at the spray
    // height over the ground the vehicle's terrain database will hold
    let navs: Vec<&MissionItem> = set.mission[1..]
        .iter()
        .filter(|it| has_place(it) && it.command != cmd::NAV_LAND)
        .collect();
    assert!(!navs.is_empty());
    assert!(
        navs.iter()
            .all(|it| it.frame == 10 && (f64::from(it.z) - 6.0).abs() < 5.0),
        "{navs:?}"
    );
    // the scenario's own terrain.dem is used without the flag
    let job2 = dir.path().join("job2.json");
    ok(run(&[
        "plan",
        s(&repo("missions/hilly-field.json")),
        "--job",
        s(&job2),
        "-o",
        s(&dir.path().join("h.waypoints")),
        "--quiet",
    ]));
    ok(run(&["resume", s(&job2), "--sortie", "1", "--quiet"]));
    let j: Value = serde_json::from_str(&std::fs::read_to_string(&job2).unwrap()).unwrap();
    let last = j["sorties"].as_array().unwrap().last().unwrap()["files"][0]["path"]
        .as_str()
        .unwrap()
        .to_string();
    let set = read(&dir.path().join(last), MissionFormat::Waypoints);
    let dem = hilly_dem();
    for it in set.mission[1..]
        .iter()
        .filter(|it| has_place(it) && it.command != cmd::NAV_LAND)
    {
        assert_eq!(it.frame, 0);
        assert!(
            (f64::from(it.z) - ground(&dem, it) - 6.0).abs() < 0.01,
            "{it:?}"
        );
    }
}

#[test]
fn show_dem_walks_the_rtl_home_at_rtl_alt_and_finds_where_it_comes_too_low() {
    let dir = tempfile::tempdir().unwrap();
    // the hilly field planned without its DEM, ending with RTL
    let wp = planned_flat(dir.path());
    let set = read(&wp, MissionFormat::Waypoints);
    let rtl = set.mission.len() - 1;
    assert_eq!(set.mission[rtl].command, cmd::NAV_RETURN_TO_LAUNCH);
    let dem_path = repo("missions/hilly-field.dem.tif");
    let show = |rtl_alt: &str| {
        ok(run(&[
            "show",
            s(&wp),
            "--dem",
            s(&dem_path),
            "--rtl-alt",
            rtl_alt,
        ]))
    };
    // RTL_ALT 0: home at the last waypoint's height, 6 m over home, across
    // ground that rises more than that
    let out = show("0");
    let line = out
        .lines()
        .find(|l| l.contains(&format!("the RTL at row {rtl}")))
        .unwrap_or_else(|| panic!("{out}"));
    assert!(line.contains("RTL_ALT 0 m above home"), "{line}");
    assert!(
        line.contains("under the spray height 6.0 m") || line.contains("below the ground"),
        "{line}"
    );
    // RTL_ALT 60 m clears every hill of the field
    let out = show("60");
    assert!(!out.contains("the RTL at row"), "{out}");
}
