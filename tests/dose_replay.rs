//! The flown-spray model against real flights: two ArduPilot Copter SITL
//! flights of the same L-field area job (copied from ../shared/flights into
//! tests/data/flights), one with a constant-flow servo pump, one with
//! ArduPilot's speed-scaled sprayer. Each record's `flown.json` holds the
//! dose shares computed from its track and pump output on the recorder's
//! side; the map `sprayplan::dose::lay` makes of the same track must agree
//! within 3 points on each share, and the model's own prediction of the
//! uploaded mission (no record used) within 4 points.

use sprayplan::coverage::region::Region;
use sprayplan::dose::{self, flown, DoseFigures, Sample};
use sprayplan::formats::{read_mission, MissionFormat};
use sprayplan::geodesy::LocalFrame;
use sprayplan::mission::cmd;
use sprayplan::plan::world::World;
use sprayplan::scenario::{self, Overrides, Problem, Pt, SourceKind};
use std::path::{Path, PathBuf};

fn dir(name: &str) -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("tests/data/flights")
        .join(name)
}

fn read(path: &Path) -> String {
    std::fs::read_to_string(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()))
}

fn problem(name: &str) -> Problem {
    let path = dir(name).join("scenario.json");
    let text = read(&path);
    scenario::parse(&text, SourceKind::Json, &Overrides::default()).unwrap()
}

/// `track.csv` as ENU samples (pump off).
fn track(name: &str, p: &Problem) -> Vec<Sample> {
    let frame = LocalFrame::new(p.origin);
    read(&dir(name).join("track.csv"))
        .lines()
        .skip(1)
        .map(|l| {
            let c: Vec<f64> = l.split(',').map(|v| v.parse().unwrap()).collect();
            Sample {
                t: c[0],
                at: frame.latlon_to_pt(c[1], c[2]),
                level: 0.0,
            }
        })
        .collect()
}

/// Each sample's pump level: the last change at or before it.
fn with_levels(mut track: Vec<Sample>, changes: &[(f64, f64)]) -> Vec<Sample> {
    let mut k = 0;
    let mut level = 0.0;
    for s in &mut track {
        while k < changes.len() && changes[k].0 <= s.t + 1e-6 {
            level = changes[k].1;
            k += 1;
        }
        s.level = level;
    }
    track
}

/// The servo flight: `pump_events.json`, PWM above 1500 is on.
fn servo_changes(name: &str) -> Vec<(f64, f64)> {
    let ev: serde_json::Value =
        serde_json::from_str(&read(&dir(name).join("pump_events.json"))).unwrap();
    ev.as_array()
        .unwrap()
        .iter()
        .map(|e| {
            let on = e["pwm"].as_f64().unwrap() > 1500.0;
            (e["t_sim"].as_f64().unwrap(), if on { 1.0 } else { 0.0 })
        })
        .collect()
}

/// The sprayer flight: `pump_output.csv`, 1100 off, 1900 full output.
fn sprayer_changes(name: &str) -> Vec<(f64, f64)> {
    read(&dir(name).join("pump_output.csv"))
        .lines()
        .skip(1)
        .map(|l| {
            let c: Vec<f64> = l.split(',').map(|v| v.parse().unwrap()).collect();
            (c[0], ((c[1] - 1100.0) / 800.0).clamp(0.0, 1.0))
        })
        .collect()
}

fn figures_of(p: &Problem, track: &[Sample]) -> DoseFigures {
    let world = World::new(p).unwrap();
    let region = Region::new(p, &world);
    let a = p.area.as_ref().unwrap();
    dose::lay(
        track,
        &region,
        a.swath_m,
        p.vehicle.flow_lpm.unwrap(),
        a.rate_l_ha,
    )
    .figures()
}

fn recorded(name: &str) -> serde_json::Value {
    serde_json::from_str(&read(&dir(name).join("flown.json"))).unwrap()
}

fn assert_within(name: &str, f: &DoseFigures, rec: &serde_json::Value, tol: f64) {
    let n = |k: &str| rec[k].as_f64().unwrap();
    for (what, ours, theirs) in [
        (
            "within ±10 %",
            f.within_10pct_share,
            n("dose_within_10pct_share"),
        ),
        ("above 1.5×", f.over_1_5x_share, n("dose_over_1_5x_share")),
        ("not sprayed", f.none_share, n("dose_none_share")),
        ("covered", f.covered_pct / 100.0, n("covered_pct") / 100.0),
    ] {
        assert!(
            (ours - theirs).abs() <= tol,
            "{name}: {what} {:.1} % against the record's {:.1} % ({f:?})",
            100.0 * ours,
            100.0 * theirs
        );
    }
    let sprayable = n("sprayable_m2");
    assert!(
        (f.sprayable_m2 - sprayable).abs() < 0.01 * sprayable,
        "{f:?}"
    );
}

#[test]
fn the_map_of_the_servo_flight_is_the_records() {
    let name = "arducopter-area-lfield";
    let p = problem(name);
    let t = with_levels(track(name, &p), &servo_changes(name));
    let f = figures_of(&p, &t);
    eprintln!("{name}: replayed {f:?}");
    assert_within(name, &f, &recorded(name), 0.03);
}

#[test]
fn the_map_of_the_sprayer_flight_is_the_records() {
    let name = "arducopter-area-lfield-sprayer";
    let p = problem(name);
    let t = with_levels(track(name, &p), &sprayer_changes(name));
    let f = figures_of(&p, &t);
    eprintln!("{name}: replayed {f:?}");
    assert_within(name, &f, &recorded(name), 0.03);
}

/// The model's prediction of the uploaded mission, with the sprayer's
/// parameters the flight had (SPRAY_PUMP_RATE 30, SPRAY_SPEED_MIN 50).
fn predicted(name: &str) -> DoseFigures {
    let mut p = problem(name);
    if p.vehicle.pump == scenario::Pump::Sprayer {
        p.vehicle.sprayer.pump_rate = Some(30.0);
        p.vehicle.sprayer.speed_min_cms = Some(50.0);
        p.vehicle.sprayer.pump_min = Some(0.0);
    }
    let set = read_mission(
        &read(&dir(name).join("mission.waypoints")),
        MissionFormat::Waypoints,
    )
    .unwrap();
    let frame = LocalFrame::new(p.origin);
    let enu: Vec<Option<Pt>> = set
        .mission
        .iter()
        .map(|it| {
            let positioned = it.command < 100 && it.command != cmd::NAV_RETURN_TO_LAUNCH;
            positioned.then(|| frame.latlon_to_pt(f64::from(it.x) * 1e-7, f64::from(it.y) * 1e-7))
        })
        .collect();
    let built = sprayplan::mission::BuiltMission {
        set,
        notes: Vec::new(),
        params: Vec::new(),
        enu,
    };
    let spray_speed = p.area.as_ref().unwrap().spray_speed;
    let t = flown::predict(&p, &built, spray_speed);
    figures_of(&p, &t)
}

#[test]
fn the_model_predicts_the_flights_dose() {
    for name in ["arducopter-area-lfield", "arducopter-area-lfield-sprayer"] {
        let f = predicted(name);
        let rec = recorded(name);
        eprintln!("{name}: predicted {f:?}");
        // the track is the time model's, not the flight's: 4 points
        assert_within(name, &f, &rec, 0.04);
    }
}
