//! The flight-time model against real flights: two ArduPilot Copter 4.7
//! SITL flights of sprayplan missions (copied from ../shared/flights into
//! tests/data/flights: scenario, uploaded mission, and when each item
//! started and was reached), plus the model's sanity properties and the
//! agreement of its primitives with `predict` on a built mission.
//!
//! The leg-by-leg table of docs/sorties.md is this file's output: print it
//! with `cargo test --release --test flight_time docs_table -- --nocapture`;
//! the `docs_table_is_current` test fails when docs/sorties.md differs.

use sprayplan::formats::{read_mission, MissionFormat};
use sprayplan::geodesy::LocalFrame;
use sprayplan::mission::{build, cmd, names::command_name, MissionItem};
use sprayplan::scenario::{
    self, Autopilot, Finish, Kinematics, Overrides, Problem, Pt, SourceKind,
};
use sprayplan::sortie::time::{predict, Firmware, Prediction, TimeModel};
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

const FLIGHTS: [&str; 2] = ["arducopter-10pts-5ms-rtl", "arducopter-12pts-8ms-land"];

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

fn read(path: &Path) -> String {
    std::fs::read_to_string(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()))
}

fn problem_from(path: &Path, overrides: &Overrides) -> Problem {
    let text = read(path);
    scenario::parse(&text, SourceKind::from_path(path, &text), overrides)
        .unwrap_or_else(|e| panic!("{}: {e}", path.display()))
}

/// One recorded flight.
struct Flight {
    name: &'static str,
    problem: Problem,
    items: Vec<MissionItem>,
    enu: Vec<Option<Pt>>,
    /// First start of each item, simulator seconds.
    started: BTreeMap<usize, f64>,
    reached: BTreeMap<usize, f64>,
    auto_start: f64,
    end: f64,
    duration: f64,
}

fn load(name: &'static str) -> Flight {
    let dir = root().join("tests/data/flights").join(name);
    let problem = problem_from(&dir.join("scenario.json"), &Overrides::default());
    let set = read_mission(
        &read(&dir.join("mission.waypoints")),
        MissionFormat::Waypoints,
    )
    .expect("mission.waypoints reads");
    let frame = LocalFrame::new(problem.origin);
    let enu = set
        .mission
        .iter()
        .map(|it| {
            let positioned = it.command < 100 && it.command != cmd::NAV_RETURN_TO_LAUNCH;
            positioned.then(|| frame.latlon_to_pt(f64::from(it.x) * 1e-7, f64::from(it.y) * 1e-7))
        })
        .collect();
    let f: serde_json::Value = serde_json::from_str(&read(&dir.join("flight.json"))).unwrap();
    let num = |v: &serde_json::Value| v.as_f64().expect("a number");
    let mut started = BTreeMap::new();
    for it in f["items_started"].as_array().unwrap() {
        started
            .entry(it["seq"].as_u64().unwrap() as usize)
            .or_insert(num(&it["t_sim"]));
    }
    let reached = f["items_reached"]
        .as_array()
        .unwrap()
        .iter()
        .map(|it| (it["seq"].as_u64().unwrap() as usize, num(&it["t_sim"])))
        .collect();
    Flight {
        name,
        problem,
        items: set.mission,
        enu,
        started,
        reached,
        auto_start: num(&f["auto_start_t"]),
        end: num(&f["end_t"]),
        duration: num(&f["mission_duration_s"]),
    }
}

/// One navigation item: flown and predicted, s from its start to the next
/// item's start (the takeoff from the mission start, the last item to
/// disarmed).
struct Row {
    seq: usize,
    command: u16,
    flown: f64,
    predicted: f64,
}

fn rows(f: &Flight, p: &Prediction) -> Vec<Row> {
    let nav: Vec<usize> = (1..f.items.len())
        .filter(|&i| f.items[i].command < 100)
        .collect();
    let flown_start = |i: usize| {
        if i == 1 {
            f.auto_start
        } else {
            f.started[&i]
        }
    };
    nav.iter()
        .map(|&i| {
            let next = i + 1;
            let (flown_end, pred_end) = if next < f.items.len() {
                (f.started[&next], p.items[next].started_s)
            } else {
                (f.end, p.total_s)
            };
            Row {
                seq: i,
                command: f.items[i].command,
                flown: flown_end - flown_start(i),
                predicted: pred_end - p.items[i].started_s,
            }
        })
        .collect()
}

fn model_of(f: &Flight) -> TimeModel {
    TimeModel::new(&f.problem.vehicle)
}

fn prediction(f: &Flight) -> Prediction {
    predict(&model_of(f), &f.items, &f.enu)
}

/// Markdown: the leg-by-leg comparison of every flight.
fn comparison_table() -> String {
    let mut out = String::new();
    for name in FLIGHTS {
        let f = load(name);
        let p = prediction(&f);
        out.push_str(&format!(
            "`{}` ({} m/s, finish `{}`):\n\n| item | command | flown s | predicted s | error s |\n|---:|---|---:|---:|---:|\n",
            f.name,
            f.problem.vehicle.speed,
            match f.problem.vehicle.finish {
                Finish::Rtl => "rtl",
                Finish::Land => "land",
            }
        ));
        for r in rows(&f, &p) {
            out.push_str(&format!(
                "| {} | {} | {:.1} | {:.1} | {:+.1} |\n",
                r.seq,
                command_name(r.command).unwrap_or_else(|| "?".to_string()),
                r.flown,
                r.predicted,
                // rounded first so that a tiny negative prints as +0.0
                ((r.predicted - r.flown) * 10.0).round() / 10.0 + 0.0
            ));
        }
        out.push_str(&format!(
            "| | **whole flight** | **{:.1}** | **{:.1}** | **{:+.1} ({:+.2} %)** |\n\n",
            f.duration,
            p.total_s,
            p.total_s - f.duration,
            100.0 * (p.total_s - f.duration) / f.duration
        ));
    }
    format!("{}\n", out.trim_end())
}

#[test]
fn the_flights_are_what_the_readme_says() {
    for name in FLIGHTS {
        let f = load(name);
        assert!((f.end - f.auto_start - f.duration).abs() < 0.05, "{name}");
        assert_eq!(f.problem.vehicle.autopilot, Autopilot::ArduPilot);
    }
}

#[test]
fn whole_flight_within_two_percent() {
    for name in FLIGHTS {
        let f = load(name);
        let p = prediction(&f);
        let err = (p.total_s - f.duration) / f.duration;
        // the issue asks for 5 %; the model does much better, keep it there
        assert!(
            err.abs() < 0.02,
            "{name}: predicted {} s, flown {} s ({:+.2} %)",
            p.total_s,
            f.duration,
            100.0 * err
        );
    }
}

#[test]
fn every_item_close() {
    for name in FLIGHTS {
        let f = load(name);
        let p = prediction(&f);
        for r in rows(&f, &p) {
            let bound = match r.command {
                // the simulator reports at 10 Hz and its settling varies:
                // measured residuals -0.4..+0.6 s
                cmd::NAV_WAYPOINT => 0.75,
                cmd::NAV_LOITER_TIME => 0.15,
                cmd::NAV_TAKEOFF => 0.25,
                // the RTL and the landing: measured -0.2 and +0.2 s
                _ => 0.5,
            };
            let err = r.predicted - r.flown;
            assert!(
                err.abs() <= bound,
                "{name} item {} ({}): flown {:.2} s, predicted {:.2} s",
                r.seq,
                r.command,
                r.flown,
                r.predicted
            );
        }
    }
}

#[test]
fn the_items_reached_match() {
    // the autopilot's own MISSION_ITEM_REACHED, mission-relative
    for name in FLIGHTS {
        let f = load(name);
        let p = prediction(&f);
        for (&seq, &t) in &f.reached {
            let flown = t - f.auto_start;
            let predicted = p.items[seq].reached_s;
            assert!(
                (predicted - flown).abs() < 1.0,
                "{name} item {seq}: reached at {flown:.2} s, predicted {predicted:.2} s"
            );
        }
    }
}

/// Residual means with the fitted constants set to zero: the constants in
/// `Firmware::of` must be these fits (to the 0.01 s they are written with).
#[test]
fn the_constants_are_the_fit_on_the_flights() {
    let fw = Firmware::of(Autopilot::ArduPilot);
    let zero = Firmware {
        settle_s: 0.0,
        takeoff_ground_s: 0.0,
        land_detect_s: 0.0,
        disarm_s: 0.0,
        ..fw
    };
    let (mut settle, mut legs, mut takeoff) = (0.0, 0, 0.0);
    for name in FLIGHTS {
        let f = load(name);
        let p = predict(
            &TimeModel::with_firmware(&f.problem.vehicle, zero),
            &f.items,
            &f.enu,
        );
        for r in rows(&f, &p) {
            match r.command {
                cmd::NAV_WAYPOINT => {
                    settle += r.flown - r.predicted;
                    legs += 1;
                }
                cmd::NAV_TAKEOFF => takeoff += (r.flown - r.predicted) / FLIGHTS.len() as f64,
                _ => {}
            }
        }
    }
    settle /= legs as f64;
    assert!(
        (fw.settle_s - settle).abs() < 0.006,
        "settle: fit {settle:.4} s over {legs} legs"
    );
    assert!(
        (fw.takeoff_ground_s - takeoff).abs() < 0.006,
        "takeoff: fit {takeoff:.4} s"
    );

    // Landing. The RTL flight's RTL item is reached when landed (ArduPilot's
    // verify_RTL) and disarmed later: that gives the disarm time and one
    // touchdown-to-landed time; the land flight's NAV_LAND (no reached
    // message) gives another, from its disarm less the disarm time. The
    // constant is their mean.
    let fitted = Firmware {
        settle_s: fw.settle_s,
        takeoff_ground_s: fw.takeoff_ground_s,
        ..zero
    };
    let f = load(FLIGHTS[0]);
    let rtl = f.items.len() - 1;
    assert_eq!(f.items[rtl].command, cmd::NAV_RETURN_TO_LAUNCH);
    let p = predict(
        &TimeModel::with_firmware(&f.problem.vehicle, fitted),
        &f.items,
        &f.enu,
    );
    let disarm = f.end - f.reached[&rtl];
    assert!(
        (fw.disarm_s - disarm).abs() < 0.006,
        "disarm: measured {disarm:.3} s"
    );
    let detect_rtl =
        (f.reached[&rtl] - f.started[&rtl]) - (p.items[rtl].reached_s - p.items[rtl].started_s);

    let f = load(FLIGHTS[1]);
    let land = f.items.len() - 1;
    assert_eq!(f.items[land].command, cmd::NAV_LAND);
    let p = predict(
        &TimeModel::with_firmware(&f.problem.vehicle, fitted),
        &f.items,
        &f.enu,
    );
    let detect_land =
        (f.end - f.started[&land]) - disarm - (p.items[land].reached_s - p.items[land].started_s);
    let detect = 0.5 * (detect_rtl + detect_land);
    assert!(
        (fw.land_detect_s - detect).abs() < 0.006,
        "land detection: fit {detect:.3} s (rtl {detect_rtl:.3} s, land {detect_land:.3} s)"
    );
    // the two landings agree to half a second
    assert!(
        (detect_rtl - detect_land).abs() < 0.6,
        "rtl {detect_rtl:.3} s, land {detect_land:.3} s"
    );
}

#[test]
fn docs_table_is_current() {
    let table = comparison_table();
    println!("{table}");
    let page = read(&root().join("docs/sorties.md"));
    assert!(
        page.contains(&table),
        "docs/sorties.md's flight-time comparison is stale: paste the table printed by \
         `cargo test --release --test flight_time docs_table -- --nocapture`"
    );
}

fn vehicle(autopilot: Autopilot, finish: Finish) -> sprayplan::scenario::Vehicle {
    let f = load(FLIGHTS[0]);
    let mut v = f.problem.vehicle;
    v.autopilot = autopilot;
    v.kinematics = Kinematics::defaults(autopilot);
    v.finish = finish;
    v
}

fn p(x: f64, y: f64) -> Pt {
    Pt { x, y }
}

#[test]
fn higher_speed_never_slower_on_long_legs() {
    for ap in [Autopilot::ArduPilot, Autopilot::Px4] {
        let mut v = vehicle(ap, Finish::Rtl);
        for len in [60.0, 150.0, 400.0] {
            let mut last = f64::INFINITY;
            for i in 2..=24 {
                v.speed = f64::from(i) * 0.5;
                let t = TimeModel::new(&v).path_s(&[p(0.0, 0.0), p(len, 0.0)]);
                assert!(
                    t <= last + 1e-9,
                    "{ap:?} {len} m: {} m/s takes {t} s, slower took {last}",
                    v.speed
                );
                last = t;
            }
        }
    }
}

#[test]
fn both_finishes() {
    let home = p(0.0, 0.0);
    for ap in [Autopilot::ArduPilot, Autopilot::Px4] {
        let rtl = TimeModel::new(&vehicle(ap, Finish::Rtl));
        let land = TimeModel::new(&vehicle(ap, Finish::Land));
        let k = Kinematics::defaults(ap);
        let fw = Firmware::of(ap);
        let mut last = (0.0, 0.0);
        for d in [0.0, 5.0, 20.0, 80.0, 300.0] {
            let (r, l) = (
                rtl.finish_s(p(d, 0.0), home),
                land.finish_s(p(d, 0.0), home),
            );
            assert!(r.is_finite() && l.is_finite() && r > 0.0 && l > 0.0);
            assert!(
                r >= last.0 && l >= last.1,
                "{ap:?} {d} m: farther is never sooner"
            );
            // near home RTL climbs (rtl_alt > 5 m), loiters and comes down
            // from higher; far off its return speed (ardupilot's
            // WPNAV_SPEED 10 m/s) can beat the mission's 5 m/s
            if d <= 5.0 {
                assert!(r > l, "{ap:?} {d} m: rtl {r} s, land {l} s");
            }
            assert!(r > k.rtl_loiter_s + fw.disarm_s + fw.land_detect_s);
            last = (r, l);
        }
        // landing where it is: the descent from 5 m at the landing speed
        // and the land detection and disarm, nothing horizontal
        let l0 = land.finish_s(home, home);
        let descent = 5.0 / k.land_speed;
        assert!(l0 > descent + fw.land_detect_s + fw.disarm_s);
        assert!(
            l0 < descent + fw.land_detect_s + fw.disarm_s + 1.5,
            "{ap:?}: {l0}"
        );
    }
    // an RTL altitude below the spray altitude: no climb, returns at the
    // spray altitude, sooner than when it must climb
    let mut v = vehicle(Autopilot::ArduPilot, Finish::Rtl);
    let high = TimeModel::new(&v).finish_s(p(100.0, 0.0), home);
    v.kinematics.rtl_alt = 2.0;
    let low = TimeModel::new(&v).finish_s(p(100.0, 0.0), home);
    assert!(
        low < high - 10.0,
        "15 m RTL: {high} s, 2 m: {low} s (the landing from 15 m is 10 s more)"
    );
}

/// A sortie from the primitives is `predict` on its built mission: the
/// paper's 30 points with obstacles (detours on several legs), both
/// autopilots, both finishes, hover times rounded by the autopilot.
#[test]
fn primitives_equal_predict_on_a_built_mission_with_detours() {
    let path = root().join("missions/paper-30-obstacles.json");
    let over = Overrides {
        iterations: Some(30),
        ..Overrides::default()
    };
    let base = problem_from(&path, &over);
    let plan = sprayplan::plan::pipeline::plan(&base, &mut |_, _| {}).expect("plans");
    let detours = plan.legs.iter().filter(|l| l.path.len() > 2).count();
    assert!(detours >= 2, "the test needs detours: {detours}");
    for ap in [Autopilot::ArduPilot, Autopilot::Px4] {
        for finish in [Finish::Rtl, Finish::Land] {
            let mut pr = base.clone();
            pr.vehicle.autopilot = ap;
            pr.vehicle.finish = finish;
            pr.vehicle.kinematics = Kinematics::defaults(ap);
            // fractional hovers: ardupilot rounds them up
            for (i, s) in pr.spray_points.iter_mut().enumerate() {
                s.hover_s = 1.0 + 0.3 * (i % 4) as f64;
            }
            pr.vehicle.pump = match ap {
                Autopilot::ArduPilot => sprayplan::scenario::Pump::Sprayer,
                Autopilot::Px4 => sprayplan::scenario::Pump::Actuator {
                    index: 1,
                    on_value: 1.0,
                    off_value: -1.0,
                },
            };
            let built = build(&pr, &plan, Some(5000)).expect("builds");
            let m = TimeModel::new(&pr.vehicle);
            let predicted = predict(&m, &built.set.mission, &built.enu).total_s;
            let (last, to_points) = plan.legs.split_last().unwrap();
            let mut sum = m.takeoff_s() + m.return_s(&last.path);
            for leg in to_points {
                sum += m.path_s(&leg.path);
                if let sprayplan::plan::Stop::Spray(i) = leg.to {
                    sum += m.dwell_s(pr.spray_points[i].hover_s);
                }
            }
            assert!(
                (predicted - sum).abs() < 1e-9 * sum,
                "{ap:?} {finish:?}: predict {predicted} s, primitives {sum} s"
            );
            // and the detours matter: pass-through corners are cheaper
            // than stops, dearer than nothing
            assert!(predicted > 0.0);
        }
    }
}

#[test]
fn speed_changes_in_the_mission_are_honoured() {
    let f = load(FLIGHTS[0]);
    let m = model_of(&f);
    let base = predict(&m, &f.items, &f.enu).total_s;
    let mut faster = f.items.clone();
    let k = faster
        .iter()
        .position(|it| it.command == cmd::DO_CHANGE_SPEED)
        .unwrap();
    faster[k].param2 = 8.0;
    let quick = predict(&m, &faster, &f.enu).total_s;
    assert!(quick < base - 20.0, "5 m/s: {base} s, 8 m/s: {quick} s");
}
