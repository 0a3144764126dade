//! Golden files: every bundled scenario (`missions/*.json|toml|geojson`) ×
//! both autopilots × every pump method the autopilot accepts in a mission
//! (ArduPilot: servo, relay, sprayer; PX4: actuator), written as `.waypoints`
//! and `.plan` under `missions/golden/` and compared byte for byte.
//!
//! Regenerate with `UPDATE_GOLDEN=1 cargo test --test golden`.
//!
//! The route comes from the real pipeline with `planner.iterations = 30`
//! (set through `Overrides`) so the test stays fast in debug builds; the
//! seed is the scenario's, so the output is deterministic. The autopilot and
//! pump method do not enter planning, so each scenario is planned once and
//! its route built into every autopilot × pump mission.

use sprayplan::formats::{
    read_mission, write_mission, write_plan_file, write_plan_file_over, MissionFormat,
};
use sprayplan::mission::check::is_nav;
use sprayplan::mission::{build, check_file, cmd, MissionItem};
use sprayplan::scenario::{self, Autopilot, Overrides, Problem, Pump, SourceKind};
use std::collections::BTreeSet;
use std::path::{Path, PathBuf};

const GOLDEN_ITERATIONS: usize = 30;

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

fn scenarios() -> Vec<PathBuf> {
    let mut out: Vec<PathBuf> = std::fs::read_dir(root().join("missions"))
        .expect("missions/ exists")
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| {
            p.is_file()
                && matches!(
                    p.extension().and_then(|e| e.to_str()),
                    Some("json" | "toml" | "geojson")
                )
        })
        .collect();
    out.sort();
    out
}

/// (autopilot, method name, pump) for every method the autopilot accepts.
fn combos(own: &Pump) -> Vec<(Autopilot, &'static str, Pump)> {
    // keep the scenario's own settings for its method, defaults otherwise
    let pick = |want: &str, default: Pump| -> Pump {
        let same = matches!(
            (want, own),
            ("servo", Pump::Servo { .. })
                | ("relay", Pump::Relay { .. })
                | ("actuator", Pump::Actuator { .. })
        );
        if same {
            own.clone()
        } else {
            default
        }
    };
    vec![
        (
            Autopilot::ArduPilot,
            "servo",
            pick(
                "servo",
                Pump::Servo {
                    channel: 9,
                    on_pwm: 1900,
                    off_pwm: 1100,
                },
            ),
        ),
        (
            Autopilot::ArduPilot,
            "relay",
            pick("relay", Pump::Relay { relay: 0 }),
        ),
        (Autopilot::ArduPilot, "sprayer", Pump::Sprayer),
        (
            Autopilot::Px4,
            "actuator",
            pick(
                "actuator",
                Pump::Actuator {
                    index: 1,
                    on_value: 1.0,
                    off_value: -1.0,
                },
            ),
        ),
    ]
}

fn ap_name(a: Autopilot) -> &'static str {
    match a {
        Autopilot::ArduPilot => "ardupilot",
        Autopilot::Px4 => "px4",
    }
}

/// A readable diff: each differing line with its number, at most 30.
fn diff(expected: &str, actual: &str) -> String {
    let e: Vec<&str> = expected.lines().collect();
    let a: Vec<&str> = actual.lines().collect();
    let mut out = String::new();
    let mut shown = 0;
    for i in 0..e.len().max(a.len()) {
        let (x, y) = (e.get(i), a.get(i));
        if x != y {
            if shown == 30 {
                out.push_str("  ...\n");
                break;
            }
            out.push_str(&format!(
                "  line {}:\n    - {}\n    + {}\n",
                i + 1,
                x.unwrap_or(&"<none>"),
                y.unwrap_or(&"<none>")
            ));
            shown += 1;
        }
    }
    format!("{} lines expected, {} got\n{out}", e.len(), a.len())
}

fn parse(path: &Path, vehicle: Option<(Autopilot, Pump)>) -> Problem {
    let text = std::fs::read_to_string(path).expect("read scenario");
    let kind = SourceKind::from_path(path, &text);
    let (autopilot, pump) = match vehicle {
        Some((a, p)) => (Some(a), Some(p)),
        None => (None, None),
    };
    let overrides = Overrides {
        iterations: Some(GOLDEN_ITERATIONS),
        autopilot,
        pump,
        ..Overrides::default()
    };
    scenario::parse(&text, kind, &overrides).unwrap_or_else(|e| panic!("{}: {e}", path.display()))
}

/// All golden outputs: file name -> text.
fn generate() -> Vec<(String, String)> {
    let mut out = Vec::new();
    for path in scenarios() {
        let stem = path
            .file_stem()
            .and_then(|s| s.to_str())
            .expect("utf-8 name")
            .to_string();
        let own = parse(&path, None);
        if own.area.is_some() {
            out.extend(area_goldens(&path, &stem, &own));
            continue;
        }
        let plan = sprayplan::plan::pipeline::plan(&own, &mut |_, _| {})
            .unwrap_or_else(|e| panic!("{}: {e}", path.display()));
        for (autopilot, method, pump) in combos(&own.vehicle.pump) {
            // through the scenario layer, so its autopilot/pump validation applies
            let p = parse(&path, Some((autopilot, pump)));
            let built = build(&p, &plan, None)
                .unwrap_or_else(|e| panic!("{stem} {} {method}: {e}", ap_name(autopilot)));
            let base = format!("{stem}.{}.{method}", ap_name(autopilot));
            // a scenario with a DEM (issue 17): lifted over it, AMSL
            let (built, terrain_notes, dem) = match lifted(&path, &p, &built) {
                Some((l, dem)) => {
                    let extra = l.notes.len() - built.notes.len();
                    (l, extra, Some(dem))
                }
                None => (built, 0, None),
            };
            // ardupilot rounds fractional hovers up, and says so for each point
            let fractional = p
                .spray_points
                .iter()
                .filter(|s| s.hover_s.fract() != 0.0)
                .count();
            let expect_notes = if autopilot == Autopilot::ArduPilot {
                fractional
            } else {
                0
            };
            assert_eq!(
                built.notes.len(),
                expect_notes + terrain_notes,
                "{base}: {:?}",
                built.notes
            );
            assert!(
                !built.params.is_empty(),
                "{base}: no vehicle parameters listed"
            );
            let wpl = write_mission(&built.set, MissionFormat::Waypoints).expect("waypoints");
            // over a DEM: QGroundControl's terrain modes (calculated above terrain)
            let plan_text = match &dem {
                Some(d) => write_plan_file_over(&p, &built, d),
                None => write_plan_file(&p, &built),
            };
            // the files read back to the same mission and pass the file checks
            let back = read_mission(&wpl, MissionFormat::Waypoints).expect("read waypoints");
            assert_eq!(back.mission.len(), built.set.mission.len(), "{base}");
            let back_plan = read_mission(&plan_text, MissionFormat::Plan).expect("read plan");
            check_file(&back_plan).unwrap_or_else(|e| panic!("{base}.plan: {e}"));
            out.push((format!("{base}.waypoints"), wpl));
            out.push((format!("{base}.plan"), plan_text));
        }
    }
    out
}

/// The mission lifted over the scenario's DEM (`terrain.dem`, relative to
/// it) in the AMSL frame, and the DEM; None without one.
fn lifted(
    path: &Path,
    p: &Problem,
    built: &sprayplan::mission::BuiltMission,
) -> Option<(sprayplan::mission::BuiltMission, sprayplan::terrain::Dem)> {
    use sprayplan::terrain::{lift, Dem};
    let rel = p.terrain.dem.as_ref()?;
    let dem_path = path.parent().expect("missions/").join(rel);
    let bytes = std::fs::read(&dem_path).expect("read the DEM");
    let dem = Dem::from_bytes(rel, &bytes).expect("a DEM");
    let s = lift::Settings {
        frame: sprayplan::scenario::AltFrame::Amsl,
        tolerance: p.terrain.tolerance,
        item_limit: sprayplan::mission::item_limit(p.vehicle.autopilot, None).0,
        follow: p.terrain.follow,
        spacing: p.terrain.spacing_m,
    };
    lift::check_problem(p, &dem, &s).expect("the DEM fits the scenario");
    let l = lift::lift(p, built, &dem, &s).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    Some((l, dem))
}

/// An area scenario (issue 10): planned per autopilot (the acceptance
/// radius the coverage leads by differs), built into every pump method.
fn area_goldens(path: &Path, stem: &str, own: &Problem) -> Vec<(String, String)> {
    let mut out = Vec::new();
    for (autopilot, method, pump) in combos(&own.vehicle.pump) {
        let p = parse(path, Some((autopilot, pump)));
        let base = format!("{stem}.{}.{method}", ap_name(autopilot));
        let cov = sprayplan::coverage::plan_area(&p).unwrap_or_else(|e| panic!("{base}: {e}"));
        // the walk's figure: headland corners' outer squares are not sprayed
        assert!(cov.figures.covered_pct >= 98.5, "{base}: {:?}", cov.figures);
        assert!(cov.figures.forbidden_m2 < 0.05, "{base}: {:?}", cov.figures);
        let built = sprayplan::mission::area::build_area(&p, &cov, None)
            .unwrap_or_else(|e| panic!("{base}: {e}"));
        every_speed_item_changes_the_speed_of_a_leg(&base, &built.set.mission);
        // the sprayer method says how to set its speed-proportional pump,
        // once, in the parameters relied on (no note beside them)
        assert!(built.notes.is_empty(), "{base}: {:?}", built.notes);
        let rate = built
            .params
            .iter()
            .filter(|r| r.text.starts_with("SPRAY_PUMP_RATE = "))
            .count();
        assert_eq!(
            rate,
            usize::from(method == "sprayer"),
            "{base}: {:?}",
            built.params
        );
        let wpl = write_mission(&built.set, MissionFormat::Waypoints).expect("waypoints");
        let plan_text = write_plan_file(&p, &built);
        let back = read_mission(&wpl, MissionFormat::Waypoints).expect("read waypoints");
        assert_eq!(back.mission.len(), built.set.mission.len(), "{base}");
        let back_plan = read_mission(&plan_text, MissionFormat::Plan).expect("read plan");
        assert_eq!(back_plan.mission.len(), built.set.mission.len(), "{base}");
        // `show`'s file-only check knows a mission that sprays while moving
        for (fmt, text) in [
            (MissionFormat::Waypoints, &wpl),
            (MissionFormat::Plan, &plan_text),
        ] {
            let set = read_mission(text, fmt).expect("read back");
            assert!(sprayplan::mission::file_sprays_while_moving(&set), "{base}");
            let found = sprayplan::mission::file_findings(&set);
            assert!(found.is_empty(), "{base} {fmt:?}: {found:?}");
        }
        out.push((format!("{base}.waypoints"), wpl));
        out.push((format!("{base}.plan"), plan_text));
    }
    out
}

/// Every `DO_CHANGE_SPEED` sets a speed other than the one in effect, and a
/// NAV item follows it before the next one: none is overridden unflown.
fn every_speed_item_changes_the_speed_of_a_leg(base: &str, items: &[MissionItem]) {
    let mut speed: Option<f32> = None;
    let mut pending: Option<usize> = None;
    let mut seen = 0;
    for (seq, it) in items.iter().enumerate() {
        if it.command == cmd::DO_CHANGE_SPEED {
            assert!(pending.is_none(), "{base}: seq {seq} overrides the speed item at seq {pending:?} before any leg flies it");
            assert_ne!(
                speed,
                Some(it.param2),
                "{base}: seq {seq} sets the speed already in effect"
            );
            speed = Some(it.param2);
            pending = Some(seq);
            seen += 1;
        } else if is_nav(it.command) {
            pending = None;
        }
    }
    assert!(
        seen >= 2,
        "{base}: the spraying and the transit speed are both set"
    );
}

#[test]
fn golden_missions_match_for_every_scenario_autopilot_and_pump() {
    let dir = root().join("missions").join("golden");
    let outputs = generate();
    assert!(!outputs.is_empty(), "no scenarios under missions/");
    let update = std::env::var_os("UPDATE_GOLDEN").is_some_and(|v| v == "1");
    if update {
        std::fs::create_dir_all(&dir).expect("create golden dir");
    }
    let mut failures = Vec::new();
    for (name, text) in &outputs {
        let path = dir.join(name);
        if update {
            std::fs::write(&path, text).expect("write golden");
            continue;
        }
        match std::fs::read_to_string(&path) {
            Ok(expected) if &expected == text => {}
            Ok(expected) => failures.push(format!("{name} differs:\n{}", diff(&expected, text))),
            Err(_) => failures.push(format!("{name} is missing")),
        }
    }
    // no stale files: every golden file is one we produce
    let produced: BTreeSet<&str> = outputs.iter().map(|(n, _)| n.as_str()).collect();
    if let Ok(entries) = std::fs::read_dir(&dir) {
        for e in entries.flatten() {
            let name = e.file_name().to_string_lossy().to_string();
            let ours = name.ends_with(".waypoints") || name.ends_with(".plan");
            if ours && !produced.contains(name.as_str()) {
                if update {
                    let _ = std::fs::remove_file(e.path());
                } else {
                    failures.push(format!("{name} is stale: no scenario produces it"));
                }
            }
        }
    }
    assert!(
        failures.is_empty(),
        "{}\n\nregenerate with UPDATE_GOLDEN=1 cargo test --test golden",
        failures.join("\n")
    );
}

#[test]
fn golden_outputs_are_deterministic() {
    let a = generate();
    let b = generate();
    assert_eq!(a.len(), b.len());
    for ((na, ta), (nb, tb)) in a.iter().zip(&b) {
        assert_eq!(na, nb);
        assert!(ta == tb, "{na} differs between two runs:\n{}", diff(ta, tb));
    }
}
