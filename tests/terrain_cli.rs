//! `sprayplan plan` over the bundled hilly field's DEM (issue 17): the
//! written missions hold the spray height over the ground, the terrain
//! frame, and every bad input of the list (exit 2, one line naming
//! the file, nothing written).

use sprayplan::formats::{read_mission, MissionFormat};
use sprayplan::mission::{cmd, MissionItem};
use std::path::{Path, PathBuf};
use std::process::Output;
mod common;
use common::*;

fn scenario_json() -> serde_json::Value {
    serde_json::from_str(&std::fs::read_to_string(repo("missions/hilly-field.json")).unwrap())
        .unwrap()
}

/// Writes an edited copy of the hilly scenario beside a copy of its DEM.
fn edited(dir: &Path, edit: impl FnOnce(&mut serde_json::Value)) -> PathBuf {
    let mut v = scenario_json();
    edit(&mut v);
    std::fs::copy(
        repo("missions/hilly-field.dem.tif"),
        dir.join("hilly-field.dem.tif"),
    )
    .unwrap();
    let p = dir.join("s.json");
    std::fs::write(&p, serde_json::to_string(&v).unwrap()).unwrap();
    p
}

fn refused(o: &Output, out: &Path, want: &str) {
    let err = stderr(o);
    assert_eq!(o.status.code(), Some(2), "{err}");
    assert_eq!(err.trim().lines().count(), 1, "{err}");
    assert!(err.contains(want), "wanted `{want}` in: {err}");
    assert!(!out.exists(), "{} was written", out.display());
}

#[test]
fn hilly_missions_hold_the_spray_height_over_the_dem_on_both_autopilots() {
    let dir = tempfile::tempdir().unwrap();
    let dem = hilly_dem();
    for ap in ["ardupilot", "px4"] {
        let out = dir.path().join(format!("{ap}.waypoints"));
        let scenario = repo("missions/hilly-field.json");
        let mut args = vec![
            "plan",
            scenario.to_str().unwrap(),
            "-o",
            out.to_str().unwrap(),
            "--quiet",
            "--autopilot",
            ap,
        ];
        if ap == "px4" {
            args.extend(["--pump", "actuator"]);
        }
        let o = run(&args);
        assert!(o.status.success(), "{}", stderr(&o));
        let set = read_mission(
            &std::fs::read_to_string(&out).unwrap(),
            MissionFormat::Waypoints,
        )
        .unwrap();
        let mut loiters = 0;
        for it in &set.mission[1..] {
            if !matches!(
                it.command,
                cmd::NAV_WAYPOINT | cmd::NAV_LOITER_TIME | cmd::NAV_TAKEOFF
            ) {
                continue;
            }
            assert_eq!(it.frame, 0, "{ap}: {it:?}");
            let g = dem
                .elevation(f64::from(it.x) / 1e7, f64::from(it.y) / 1e7)
                .unwrap();
            let above = f64::from(it.z) - g;
            // every vertex at the spray height over its ground (6 m)
            assert!((above - 6.0).abs() < 0.01, "{ap}: {above} m at {it:?}");
            loiters += usize::from(it.command == cmd::NAV_LOITER_TIME);
        }
        assert_eq!(loiters, 10, "{ap}");
    }
}

/// `scenario` planned in the terrain frame into `out`: its navigation items
/// with a height (take-off, waypoints, loiters).
fn terrain_navs(scenario: &Path, out: &Path) -> Vec<MissionItem> {
    let o = run(&[
        "plan",
        scenario.to_str().unwrap(),
        "-o",
        out.to_str().unwrap(),
        "--quiet",
        "--alt-frame",
        "terrain",
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let set = read_mission(
        &std::fs::read_to_string(out).unwrap(),
        MissionFormat::Waypoints,
    )
    .unwrap();
    set.mission[1..]
        .iter()
        .filter(|it| {
            matches!(
                it.command,
                cmd::NAV_WAYPOINT | cmd::NAV_LOITER_TIME | cmd::NAV_TAKEOFF
            )
        })
        .copied()
        .collect()
}

#[test]
fn the_terrain_frame_on_ardupilot_and_its_refusals() {
    let dir = tempfile::tempdir().unwrap();
    let scenario = repo("missions/hilly-field.json");
    let s = scenario.to_str().unwrap();
    // over the vehicle's terrain database (the default, TERRAIN_SPACING
    // 100): each height is the spray height plus the error of the ground the
    // database will hold, which differs from place to place
    let navs = terrain_navs(&scenario, &dir.path().join("t.waypoints"));
    assert!(
        navs.iter()
            .all(|it| it.frame == 10 && (f64::from(it.z) - 6.0).abs() < 5.0),
        "{navs:?}"
    );
    assert!(navs.iter().any(|it| it.z != 6.0), "{navs:?}");
    // a vehicle following its rangefinder holds the real ground: every
    // item at the spray height
    let mut sc: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&scenario).unwrap()).unwrap();
    sc["terrain"]["dem"] =
        serde_json::Value::String(repo("missions/hilly-field.dem.tif").display().to_string());
    sc["terrain"]["follow"] = serde_json::Value::String("rangefinder".into());
    let rf = dir.path().join("rangefinder.json");
    std::fs::write(&rf, sc.to_string()).unwrap();
    let navs = terrain_navs(&rf, &dir.path().join("rf.waypoints"));
    assert!(
        navs.iter().all(|it| it.frame == 10 && it.z == 6.0),
        "{navs:?}"
    );

    let px4 = dir.path().join("px4.waypoints");
    let o = run(&[
        "plan",
        s,
        "-o",
        px4.to_str().unwrap(),
        "--autopilot",
        "px4",
        "--pump",
        "actuator",
        "--alt-frame",
        "terrain",
    ]);
    refused(&o, &px4, "PX4 missions have no terrain frame");

    let flat = dir.path().join("flat.waypoints");
    let o = run(&[
        "plan",
        repo("missions/sprayer-field.json").to_str().unwrap(),
        "-o",
        flat.to_str().unwrap(),
        "--alt-frame",
        "terrain",
    ]);
    refused(&o, &flat, "needs a DEM");
}

#[test]
fn bad_dems_and_scenarios_are_refused_with_one_line() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("m.waypoints");
    let o_arg = out.to_str().unwrap().to_string();
    let scenario = repo("missions/hilly-field.json");
    let s = scenario.to_str().unwrap().to_string();

    // a truncated GeoTIFF
    let bytes = std::fs::read(repo("missions/hilly-field.dem.tif")).unwrap();
    let cut = dir.path().join("cut.tif");
    std::fs::write(&cut, &bytes[..bytes.len() / 2]).unwrap();
    let o = run(&["plan", &s, "-o", &o_arg, "--dem", cut.to_str().unwrap()]);
    refused(&o, &out, "cut.tif: corrupt or truncated GeoTIFF");

    // an .hgt of the wrong size
    let hgt = dir.path().join("N51E005.hgt");
    std::fs::write(&hgt, vec![0u8; 1000]).unwrap();
    let o = run(&["plan", &s, "-o", &o_arg, "--dem", hgt.to_str().unwrap()]);
    refused(&o, &out, "1000 bytes is not an SRTM tile");

    // a DEM that misses the field: an SRTM tile one degree south
    let far = dir.path().join("N50E005.hgt");
    std::fs::write(&far, vec![0u8; 2 * 1201 * 1201]).unwrap();
    let o = run(&["plan", &s, "-o", &o_arg, "--dem", far.to_str().unwrap()]);
    refused(&o, &out, "the DEM does not cover the origin");

    // origin.alt 30 m off the DEM
    let sub = tempfile::tempdir().unwrap();
    let p = edited(sub.path(), |v| v["origin"]["alt"] = serde_json::json!(40.0));
    let o = run(&["plan", p.to_str().unwrap(), "-o", &o_arg]);
    refused(&o, &out, "origin.alt 40.0 m is");

    // a field reaching past the DEM's east edge
    let sub = tempfile::tempdir().unwrap();
    let p = edited(sub.path(), |v| {
        v["field"]["boundary"] = serde_json::json!([[0, 0], [460, 0], [460, 200], [0, 200]])
    });
    let o = run(&["plan", p.to_str().unwrap(), "-o", &o_arg]);
    refused(&o, &out, "the DEM does not cover field vertex 2");

    // an unknown key in the terrain object
    let sub = tempfile::tempdir().unwrap();
    let p = edited(sub.path(), |v| {
        v["terrain"]["datum"] = serde_json::json!("egm96")
    });
    let o = run(&["plan", p.to_str().unwrap(), "-o", &o_arg]);
    refused(&o, &out, "datum");
}

/// The report of `plan SCENARIO --report` with more flags (exit 0).
fn report(scenario: &Path, dir: &Path, more: &[&str]) -> serde_json::Value {
    let out = dir.join("m.waypoints");
    let rep = dir.join("r.json");
    let mut args = vec![
        "plan",
        scenario.to_str().unwrap(),
        "-o",
        out.to_str().unwrap(),
        "--report",
        rep.to_str().unwrap(),
        "--quiet",
    ];
    args.extend_from_slice(more);
    let o = run(&args);
    assert!(o.status.success(), "{}", stderr(&o));
    serde_json::from_str(&std::fs::read_to_string(rep).unwrap()).unwrap()
}

/// The hilly scenario without its DEM: the same job planned flat.
fn flat_copy(dir: &Path) -> PathBuf {
    edited(dir, |v| {
        v.as_object_mut().unwrap().remove("terrain");
    })
}

#[test]
fn climbs_and_descents_over_the_hills_cost_flight_time() {
    let dir = tempfile::tempdir().unwrap();
    let flat = report(&flat_copy(dir.path()), dir.path(), &[]);
    let hilly = report(&repo("missions/hilly-field.json"), dir.path(), &[]);
    let t = |r: &serde_json::Value| r["sorties"][0]["predicted_s"].as_f64().unwrap();
    // the same route: over the DEM its legs climb and descend
    assert_eq!(flat["order"], hilly["order"]);
    assert!(t(&hilly) > t(&flat) + 1.0, "{} vs {}", t(&hilly), t(&flat));
    assert_eq!(hilly["job_time_s"].as_f64(), Some(t(&hilly)));
}

#[test]
fn interstitial_items_go_to_more_sorties_by_the_item_limit() {
    let dir = tempfile::tempdir().unwrap();
    let limit = 24;
    let l = limit.to_string();
    let more = ["--max-items", l.as_str()];
    let flat = report(&flat_copy(dir.path()), dir.path(), &more);
    let sub = tempfile::tempdir().unwrap();
    let hilly = report(&repo("missions/hilly-field.json"), sub.path(), &more);
    let n = |r: &serde_json::Value| r["sorties"].as_array().unwrap().len();
    assert!(
        n(&hilly) > n(&flat),
        "{} sorties over the DEM, {} flat",
        n(&hilly),
        n(&flat)
    );
    let mut points = 0;
    for s in hilly["sorties"].as_array().unwrap() {
        let items = s["items"].as_u64().unwrap() as usize;
        assert!(items <= limit, "{s}");
        points += s["points"].as_array().unwrap().len();
        // the file written holds those items, AMSL
        let file = PathBuf::from(s["files"][0].as_str().unwrap());
        let set = read_mission(
            &std::fs::read_to_string(&file).unwrap(),
            MissionFormat::Waypoints,
        )
        .unwrap();
        assert_eq!(set.mission.len(), items, "{}", file.display());
        assert!(set.mission.iter().skip(1).any(|it| it.frame == 0));
    }
    assert_eq!(points, 10);
}

#[test]
fn area_jobs_over_the_dem_follow_the_ground_and_report_its_area() {
    let dem = hilly_dem();
    for ap in ["ardupilot", "px4"] {
        let dir = tempfile::tempdir().unwrap();
        let p = hilly_area(dir.path());
        let mut more = vec!["--autopilot", ap];
        if ap == "px4" {
            more.extend(["--pump", "actuator"]);
        }
        let r = report(&p, dir.path(), &more);
        let area = &r["area"];
        let (map, ground) = (
            area["sprayable_ha"].as_f64().unwrap(),
            area["ground_ha"].as_f64().unwrap(),
        );
        // the hills make the ground larger than its map, by under 5 %
        assert!(
            ground > map && ground < 1.05 * map,
            "{ap}: {ground} vs {map}"
        );
        assert!(
            area["covered_pct"].as_f64().unwrap() >= 98.5,
            "{ap}: {area}"
        );
        let set = read_mission(
            &std::fs::read_to_string(dir.path().join("m.waypoints")).unwrap(),
            MissionFormat::Waypoints,
        )
        .unwrap();
        // every navigation vertex at the spray height over its ground
        let mut vertices = 0;
        for it in &set.mission[1..] {
            if matches!(it.command, cmd::NAV_WAYPOINT | cmd::NAV_TAKEOFF) {
                assert_eq!(it.frame, 0, "{ap}: {it:?}");
                let g = dem
                    .elevation(f64::from(it.x) / 1e7, f64::from(it.y) / 1e7)
                    .unwrap();
                assert!((f64::from(it.z) - g - 6.0).abs() < 0.01, "{ap}: {it:?}");
                vertices += 1;
            }
        }
        assert!(vertices > 40, "{ap}: {vertices}");
        let notes = r["notes"].to_string();
        assert!(notes.contains("interstitial waypoint"), "{ap}: {notes}");
    }
}

/// The hilly field as an area job (no obstacles, no spots) in `dir`.
fn hilly_area(dir: &Path) -> PathBuf {
    edited(dir, |v| {
        let o = v.as_object_mut().unwrap();
        o.remove("spray_points");
        o.insert("obstacles".into(), serde_json::json!([]));
        o["field"]["boundary"] = serde_json::json!([[0, 0], [200, 0], [200, 120], [0, 120]]);
        o["vehicle"]["flow_lpm"] = serde_json::json!(6.0);
        o.insert(
            "area".into(),
            serde_json::json!({"swath_m": 6.0, "rate_l_ha": 50.0, "headland_passes": 1}),
        );
    })
}

#[test]
fn resume_over_the_dem_cuts_again_from_where_spraying_stopped_not_from_the_start() {
    let dir = tempfile::tempdir().unwrap();
    let scenario = hilly_area(dir.path());
    let job = dir.path().join("j.json");
    let wp = dir.path().join("m.waypoints");
    // an item limit the lifted sorties exceed: the terrain stage cuts again
    let o = run(&[
        "plan",
        s(&scenario),
        "--max-items",
        "60",
        "--job",
        s(&job),
        "-o",
        s(&wp),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let read_job = || -> serde_json::Value {
        serde_json::from_str(&std::fs::read_to_string(&job).unwrap()).unwrap()
    };
    let mut j = read_job();
    let n0 = j["sorties"].as_array().unwrap().len() as u64;
    assert!(n0 >= 3, "{n0} sorties");
    let total = j["area"]["strip_m"].as_f64().unwrap();
    // sortie 1 flown whole, sortie 2 stopped 10 m of strip into its spraying
    let stopped;
    {
        let all = j["sorties"].as_array_mut().unwrap();
        all[0]["state"] = "flown".into();
        all[0]["area"]["sprayed_to"] = all[0]["area"]["to"].clone();
        all[1]["state"] = "interrupted".into();
        let mut at = all[1]["area"]["from"].clone();
        for key in ["strip_m", "path_m", "along_m"] {
            at[key] = (at[key].as_f64().unwrap() + 10.0).into();
        }
        stopped = at["strip_m"].as_f64().unwrap();
        all[1]["area"]["sprayed_to"] = at;
    }
    j["last_uploaded"] = 2.into();
    std::fs::write(&job, serde_json::to_string_pretty(&j).unwrap()).unwrap();
    let o = run(&["resume", s(&job)]);
    assert!(o.status.success(), "{}", stderr(&o));
    let j1 = read_job();
    let new: Vec<&serde_json::Value> = j1["sorties"]
        .as_array()
        .unwrap()
        .iter()
        .filter(|s| s["index"].as_u64().unwrap() > n0)
        .collect();
    assert!(!new.is_empty(), "{}", stdout(&o));
    // numbered after the job's sorties, from the metre spraying stopped
    // (or the cut just before it) to the strip's end, each within the limit
    let from = new[0]["area"]["from"]["strip_m"].as_f64().unwrap();
    assert!(
        from <= stopped + 1e-6 && from >= stopped - 15.0,
        "the new sorties start at {from} m of strip; spraying stopped at {stopped} m"
    );
    for (a, b) in new.iter().zip(new.iter().skip(1)) {
        assert_eq!(a["area"]["to"]["strip_m"], b["area"]["from"]["strip_m"]);
    }
    let to = new.last().unwrap()["area"]["to"]["strip_m"]
        .as_f64()
        .unwrap();
    assert!((to - total).abs() < 1e-6, "{to} of {total}");
    for (k, s) in new.iter().enumerate() {
        assert_eq!(s["index"].as_u64(), Some(n0 + 1 + k as u64), "{s}");
        let file = dir.path().join(s["files"][0]["path"].as_str().unwrap());
        let set = read_mission(
            &std::fs::read_to_string(&file).unwrap(),
            MissionFormat::Waypoints,
        )
        .unwrap();
        assert!(set.mission.len() <= 60, "{}", file.display());
    }
}

#[test]
fn a_resumed_spot_job_cut_again_over_the_dem_keeps_its_new_sorties_after_the_jobs() {
    let dir = tempfile::tempdir().unwrap();
    let job = dir.path().join("j.json");
    let o = run(&[
        "plan",
        s(&repo("missions/hilly-field.json")),
        "--max-items",
        "24",
        "--job",
        s(&job),
        "-o",
        s(&dir.path().join("m.waypoints")),
        "--quiet",
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let sorties = |j: &serde_json::Value| j["sorties"].as_array().unwrap().clone();
    let j0: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&job).unwrap()).unwrap();
    let n0 = sorties(&j0).len() as u64;
    let o = run(&["resume", s(&job), "--sortie", "1"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let out = stdout(&o);
    assert!(
        out.contains(&format!("planned into sorties {}..", n0 + 1)),
        "{out}"
    );
    let j1: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&job).unwrap()).unwrap();
    let all = sorties(&j1);
    // the job's sorties kept, the new ones numbered after them, each once
    let idx: Vec<u64> = all.iter().map(|s| s["index"].as_u64().unwrap()).collect();
    let want: Vec<u64> = (1..=all.len() as u64).collect();
    assert_eq!(idx, want, "{out}");
    assert!(all.len() as u64 > n0, "{out}");
    for p in j1["points"].as_array().unwrap() {
        if p["state"] != "done" {
            assert!(p["sortie"].as_u64().unwrap() > n0, "{p}");
        }
    }
}

/// The hilly field as an area job over `tools/make_test_dems.py`'s
/// `terrace.tif` (a 2.5 m step across it at x = 161 m), sprayed by a servo
/// with a flow curve (6 L/min at its ON level, down to 0.3 L/min), in `dir`.
fn terrace_servo_job(dir: &Path) -> PathBuf {
    let o = std::process::Command::new("python3")
        .arg(repo("tools/make_test_dems.py"))
        .arg(dir)
        .output()
        .expect("python3 runs tools/make_test_dems.py");
    assert!(o.status.success(), "{}", stderr(&o));
    let mut v = scenario_json();
    let o = v.as_object_mut().unwrap();
    o.remove("spray_points");
    o.insert("obstacles".into(), serde_json::json!([]));
    o["field"]["boundary"] = serde_json::json!([[0, 0], [200, 0], [200, 120], [0, 120]]);
    o["vehicle"]["flow_lpm"] = serde_json::json!(6.0);
    o["vehicle"]["pump"] = serde_json::json!({
        "method": "servo", "channel": 9, "on_pwm": 1900, "off_pwm": 1100,
        "flow_curve": [[1150, 0.3], [1900, 6.0], [2000, 7.0]]
    });
    o.insert(
        "area".into(),
        serde_json::json!({"swath_m": 6.0, "rate_l_ha": 50.0, "headland_passes": 1}),
    );
    o["terrain"] = serde_json::json!({"dem": "terrace.tif"});
    let p = dir.join("terrace.json");
    std::fs::write(&p, serde_json::to_string(&v).unwrap()).unwrap();
    p
}

/// A written mission as the flown-spray model needs it: its items and
/// their ENU positions (home's row included).
fn flown_file(
    problem: &sprayplan::scenario::Problem,
    file: &Path,
) -> sprayplan::mission::BuiltMission {
    let set = read_mission(
        &std::fs::read_to_string(file).unwrap(),
        MissionFormat::Waypoints,
    )
    .unwrap();
    let f = sprayplan::geodesy::LocalFrame::new(problem.origin);
    let enu = set
        .mission
        .iter()
        .map(|it| {
            (it.command < 100 && it.command != cmd::NAV_RETURN_TO_LAUNCH)
                .then(|| f.latlon_to_pt(f64::from(it.x) / 1e7, f64::from(it.y) / 1e7))
        })
        .collect();
    sprayplan::mission::BuiltMission {
        set,
        notes: Vec::new(),
        params: Vec::new(),
        enu,
    }
}

/// Every sprayed leg of `m` climbing or descending steeper than 100 %:
/// (item it ends at, the servo level in effect on it).
fn steep_legs(m: &sprayplan::mission::BuiltMission) -> Vec<(usize, f32)> {
    let (mut level, mut last) = (1100.0f32, None::<(sprayplan::scenario::model::Pt, f32)>);
    let mut out = Vec::new();
    for (i, it) in m.set.mission.iter().enumerate().skip(1) {
        if it.command == cmd::DO_SET_SERVO && it.param1 == 9.0 {
            level = it.param2;
        }
        if it.command != cmd::NAV_WAYPOINT {
            continue;
        }
        let p = m.enu[i].unwrap();
        if let Some((q, zq)) = last {
            let h = ((p.x - q.x).powi(2) + (p.y - q.y).powi(2)).sqrt();
            if level > 1100.0 && h > 0.05 && (it.z - zq).abs() as f64 > h {
                out.push((i, level));
            }
        }
        last = Some((p, it.z));
    }
    out
}

/// Litres laid per metre of track by the flown-spray model where the pump
/// is on at under `below` of full flow, over the terrace step (x
/// 160.8..163.5 m, both ways), over the planned litres per metre.
fn step_dose(
    problem: &sprayplan::scenario::Problem,
    m: &sprayplan::mission::BuiltMission,
    below: f64,
) -> f64 {
    let v = &problem.vehicle;
    let speed = problem.area.as_ref().unwrap().spray_speed;
    let flow = v.flow_lpm.unwrap();
    let track = sprayplan::dose::flown::predict(problem, m, speed);
    let (mut litres, mut metres) = (0.0, 0.0);
    for w in track.windows(2) {
        if (160.8..163.5).contains(&w[0].at.x) && w[0].level > 0.0 && w[0].level < below {
            litres += flow / 60.0 * w[0].level * (w[1].t - w[0].t);
            metres += ((w[1].at.x - w[0].at.x).powi(2) + (w[1].at.y - w[0].at.y).powi(2)).sqrt();
        }
    }
    litres / metres / (flow / 60.0 / speed)
}

#[test]
fn a_servo_with_a_flow_curve_sprays_a_terrace_step_at_a_lower_level_and_a_resume_on_it_starts_there(
) {
    let dir = tempfile::tempdir().unwrap();
    let scenario = terrace_servo_job(dir.path());
    let problem = sprayplan::scenario::parse(
        &std::fs::read_to_string(&scenario).unwrap(),
        sprayplan::scenario::SourceKind::Json,
        &Default::default(),
    )
    .unwrap();
    let job = dir.path().join("j.json");
    let wp = dir.path().join("m.waypoints");
    let r = dir.path().join("r.json");
    let o = run(&[
        "plan",
        s(&scenario),
        "--job",
        s(&job),
        "-o",
        s(&wp),
        "--report",
        s(&r),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(
        stdout(&o).contains("the pump is set to the level"),
        "{}",
        stdout(&o)
    );
    let m = flown_file(&problem, &wp);
    // every swath crosses the step both ways: each climb and descent at a
    // lower PWM than the ON level
    let steep = steep_legs(&m);
    assert!(steep.len() >= 20, "{steep:?}");
    for (i, level) in &steep {
        assert!(*level < 1900.0, "the leg into item {i} at {level} µs");
    }
    // the flown-spray model lays the planned rate on the legs paced over
    // the step, and over the whole step under half what the ON level
    // throughout would lay
    let paced = step_dose(&problem, &m, 1.0);
    assert!((paced - 1.0).abs() < 0.1, "{paced}");
    let step = step_dose(&problem, &m, f64::INFINITY);
    let mut constant = m.clone();
    for it in &mut constant.set.mission {
        if it.command == cmd::DO_SET_SERVO && it.param2 != 1100.0 {
            it.param2 = 1900.0;
        }
    }
    let at_on = step_dose(&problem, &constant, f64::INFINITY);
    assert!(at_on > 3.0 && step < 0.5 * at_on, "{step} {at_on}");

    // the sortie stopped in the middle of the first climb up the step (the
    // headland ring from x = 10 m): the rest starts there, with the pump
    // ON at the step's level
    let mut j: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&job).unwrap()).unwrap();
    {
        let first = &mut j["sorties"][0];
        first["state"] = "interrupted".into();
        let mut at = first["area"]["from"].clone();
        for key in ["strip_m", "path_m", "along_m"] {
            at[key] = (at[key].as_f64().unwrap() + 151.5).into();
        }
        first["area"]["sprayed_to"] = at;
    }
    j["last_uploaded"] = 1.into();
    std::fs::write(&job, serde_json::to_string_pretty(&j).unwrap()).unwrap();
    let o = run(&["resume", s(&job)]);
    assert!(o.status.success(), "{}", stderr(&o));
    let j: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&job).unwrap()).unwrap();
    let new = j["sorties"]
        .as_array()
        .unwrap()
        .iter()
        .find(|s| s["index"].as_u64() == Some(2))
        .expect("a new sortie");
    let file = dir.path().join(new["files"][0]["path"].as_str().unwrap());
    let m2 = flown_file(&problem, &file);
    let on = m2
        .set
        .mission
        .iter()
        .position(|it| it.command == cmd::DO_SET_SERVO && it.param2 != 1100.0)
        .unwrap();
    let first_steep = steep_legs(&m2)[0];
    assert!(
        first_steep.0 > on && first_steep.1 < 1900.0,
        "{first_steep:?}"
    );
    assert_eq!(m2.set.mission[on].param2, first_steep.1);
    // the first leg it sprays is on the step
    let wp_after = (on + 1..m2.set.mission.len())
        .find(|&k| m2.set.mission[k].command == cmd::NAV_WAYPOINT)
        .unwrap();
    assert_eq!(first_steep.0, wp_after);
}
