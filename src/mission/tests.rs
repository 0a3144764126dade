//! Builder and check tests on hand-made plans (no planner needed).

use super::check::walk;
use super::fixture::{actuator, leg, plan, problem, servo};
use super::pump::{PumpModel, INT_UNSET};
use super::*;
use crate::geodesy::LocalFrame;
use crate::plan::geom::pt;
use crate::plan::Stop;
use crate::scenario::model::{Autopilot, Finish, Problem, Pt, Pump};

fn commands(b: &BuiltMission) -> Vec<u16> {
    b.set.mission.iter().map(|i| i.command).collect()
}

fn built(autopilot: Autopilot, pump: Pump) -> (Problem, BuiltMission) {
    let p = problem(autopilot, pump);
    let b = build(&p, &plan(&p), None).expect("build");
    (p, b)
}

#[test]
fn ardupilot_servo_mission_follows_the_issue_item_pattern() {
    let (_, b) = built(Autopilot::ArduPilot, servo());
    assert_eq!(
        commands(&b),
        vec![16, 22, 178, 16, 183, 19, 183, 16, 16, 16, 183, 19, 183, 16, 20]
    );
    let m = &b.set.mission;
    assert_eq!((m[0].frame, m[0].current), (frame::GLOBAL, 1));
    assert_eq!(m[0].z, 400.0, "home is AMSL: the origin's altitude");
    assert!(m.iter().skip(1).all(|i| i.current == 0));
    assert_eq!((m[1].frame, m[1].z), (frame::GLOBAL_RELATIVE_ALT, 5.0));
    assert_eq!((m[2].param1, m[2].param2, m[2].param3), (1.0, 5.0, -1.0));
    assert_eq!((m[4].param1, m[4].param2), (9.0, 1900.0));
    assert_eq!((m[6].param1, m[6].param2), (9.0, 1100.0));
    assert_eq!(m[5].param1, 2.0, "loiter for hover_s");
    for (i, it) in m.iter().enumerate() {
        assert_eq!(usize::from(it.seq), i);
    }
}

#[test]
fn item_positions_are_the_plan_positions_within_a_centimetre() {
    let (p, b) = built(Autopilot::ArduPilot, servo());
    let f = LocalFrame::new(p.origin);
    for (it, enu) in b.set.mission.iter().zip(&b.enu) {
        if let Some(e) = enu {
            let back = f.latlon_to_pt(f64::from(it.x) / 1e7, f64::from(it.y) / 1e7);
            assert!((back.x - e.x).hypot(back.y - e.y) < 0.01, "item {}", it.seq);
        }
    }
    // the detour vertices appear as waypoints, in order
    let wp = |k: usize| b.enu[k].expect("positioned");
    assert_eq!((wp(7), wp(8)), (pt(40.0, 40.0), pt(60.0, 40.0)));
}

#[test]
fn pump_is_on_only_while_hovering_over_a_spray_point() {
    for (ap, pump) in [
        (Autopilot::ArduPilot, servo()),
        (Autopilot::ArduPilot, Pump::Relay { relay: 0 }),
        (Autopilot::ArduPilot, Pump::Sprayer),
        (Autopilot::Px4, actuator(1)),
        (Autopilot::Px4, actuator(6)),
    ] {
        let (p, b) = built(ap, pump.clone());
        let w = walk(
            &b.set.mission,
            &b.enu,
            p.home,
            &PumpModel::Known(pump.clone()),
        )
        .expect("walk");
        assert_eq!(w.dwells.len(), 2, "{pump:?}");
        for (d, sp) in w.dwells.iter().zip(&p.spray_points) {
            assert_eq!(d.at, sp.at);
            assert_eq!(b.set.mission[d.seq].command, cmd::NAV_LOITER_TIME);
        }
        // every pump ON directly follows the waypoint at the point and precedes the loiter
        let m = &b.set.mission;
        let model = PumpModel::Known(pump);
        for (k, it) in m.iter().enumerate() {
            if model.effect(it) == pump::PumpEffect::On {
                assert_eq!(m[k - 1].command, cmd::NAV_WAYPOINT);
                assert_eq!(m[k + 1].command, cmd::NAV_LOITER_TIME);
                assert_eq!(model.effect(&m[k + 2]), pump::PumpEffect::Off);
                assert_eq!((m[k - 1].x, m[k - 1].y), (m[k + 1].x, m[k + 1].y));
            }
        }
    }
}

#[test]
fn ardupilot_rounds_a_fractional_hover_up_and_says_so() {
    let mut p = problem(Autopilot::ArduPilot, servo());
    p.spray_points[1].hover_s = 2.5;
    let b = build(&p, &plan(&p), None).expect("build");
    let loiters: Vec<f32> = b
        .set
        .mission
        .iter()
        .filter(|i| i.command == cmd::NAV_LOITER_TIME)
        .map(|i| i.param1)
        .collect();
    assert_eq!(loiters, vec![2.0, 3.0]);
    assert_eq!(b.notes.len(), 1);
    assert!(
        b.notes[0].contains("P2") && b.notes[0].contains("2.5 s rounded up to 3 s"),
        "{}",
        b.notes[0]
    );
}

#[test]
fn px4_keeps_a_fractional_hover_and_nan_yaw() {
    let mut p = problem(Autopilot::Px4, actuator(1));
    p.spray_points[0].hover_s = 2.5;
    let b = build(&p, &plan(&p), None).expect("build");
    let loiter = b
        .set
        .mission
        .iter()
        .find(|i| i.command == cmd::NAV_LOITER_TIME)
        .expect("loiter");
    assert_eq!(loiter.param1, 2.5);
    assert!(loiter.param4.is_nan());
    assert!(b.notes.is_empty());
    assert!(b
        .set
        .mission
        .iter()
        .filter(|i| i.command == cmd::NAV_WAYPOINT && i.seq > 0)
        .all(|i| i.param4.is_nan()));
}

#[test]
fn px4_rejects_servo_relay_and_sprayer_with_a_clear_error() {
    for pump in [servo(), Pump::Relay { relay: 1 }, Pump::Sprayer] {
        let p = problem(Autopilot::Px4, pump);
        let e = build(&p, &plan(&p), None).expect_err("px4 must reject");
        let msg = e.to_string();
        assert!(
            msg.contains("px4 rejects") && msg.contains("actuator"),
            "{msg}"
        );
        assert!(e.is_input_error());
    }
    let p = problem(Autopilot::ArduPilot, actuator(1));
    let e = build(&p, &plan(&p), None).expect_err("ardupilot must reject actuator");
    assert!(e.to_string().contains("ardupilot"), "{e}");
}

#[test]
fn actuator_item_sets_only_its_index_and_leaves_the_rest_unset() {
    let (_, b) = built(Autopilot::Px4, actuator(3));
    let on = b
        .set
        .mission
        .iter()
        .find(|i| i.command == cmd::DO_SET_ACTUATOR)
        .expect("on");
    assert!(on.param1.is_nan() && on.param2.is_nan() && on.param4.is_nan());
    assert_eq!(on.param3, 1.0);
    assert_eq!((on.x, on.y, on.z), (INT_UNSET, INT_UNSET, 0.0));
    let (_, b) = built(Autopilot::Px4, actuator(5));
    let items: Vec<&MissionItem> = b
        .set
        .mission
        .iter()
        .filter(|i| i.command == cmd::DO_SET_ACTUATOR)
        .collect();
    assert_eq!((items[0].x, items[0].y), (1, INT_UNSET));
    assert_eq!((items[1].x, items[1].y), (-1, INT_UNSET));
    assert!(items[0].param1.is_nan());
}

#[test]
fn actuator_5_with_a_fractional_value_is_refused() {
    let p = problem(
        Autopilot::Px4,
        Pump::Actuator {
            index: 5,
            on_value: 0.5,
            off_value: -1.0,
        },
    );
    let e = build(&p, &plan(&p), None).expect_err("fractional");
    assert!(e.to_string().contains("on_value"), "{e}");
}

#[test]
fn too_many_items_names_the_count_and_the_limit() {
    let p = problem(Autopilot::ArduPilot, servo());
    let e = build(&p, &plan(&p), Some(10)).expect_err("limit");
    assert_eq!(
        e,
        MissionError::TooManyItems {
            count: 15,
            limit: 10,
            why: "set by --max-items".to_string()
        }
    );
    assert!(e
        .to_string()
        .starts_with("mission has 15 items but the limit is 10"));
    assert!(build(&p, &plan(&p), Some(15)).is_ok());
    assert_eq!(item_limit(Autopilot::ArduPilot, None).0, 700);
    assert_eq!(item_limit(Autopilot::Px4, None).0, 500);
}

#[test]
fn land_finish_ends_with_nav_land_at_home() {
    let mut p = problem(Autopilot::ArduPilot, Pump::Sprayer);
    p.vehicle.finish = Finish::Land;
    let b = build(&p, &plan(&p), None).expect("build");
    let last = b.set.mission.last().expect("items");
    assert_eq!(last.command, cmd::NAV_LAND);
    assert_eq!((last.x, last.y), (b.set.mission[0].x, b.set.mission[0].y));
}

#[test]
fn fence_holds_the_field_and_each_grown_obstacle_and_rally_is_home() {
    let (p, b) = built(Autopilot::ArduPilot, servo());
    let f = &b.set.fence;
    let incl: Vec<&MissionItem> = f
        .iter()
        .filter(|i| i.command == cmd::NAV_FENCE_POLYGON_VERTEX_INCLUSION)
        .collect();
    assert_eq!(incl.len(), 4);
    assert!(incl.iter().all(|i| i.param1 == 4.0));
    let excl_items: Vec<&MissionItem> = f
        .iter()
        .filter(|i| i.command == cmd::NAV_FENCE_POLYGON_VERTEX_EXCLUSION)
        .collect();
    let excl = excl_items.len();
    assert!(excl_items.iter().all(|i| i.param1 == excl as f32));
    let grown_block = plan(&p)
        .grown
        .iter()
        .find(|g| g.id == "block")
        .map(|g| g.ring.len())
        .expect("block");
    // the exclusion is the grown ring reduced to few vertices (fence storage is small)
    assert!(excl >= 4 && excl < grown_block, "{excl} of {grown_block}");
    let circles: Vec<&MissionItem> = f
        .iter()
        .filter(|i| i.command == cmd::NAV_FENCE_CIRCLE_EXCLUSION)
        .collect();
    assert_eq!(circles.len(), 1);
    assert!(circles[0].param1 >= 5.0, "post radius 3 m grown by 2 m");
    assert_eq!(b.set.rally.len(), 1);
    assert_eq!(
        (b.set.rally[0].x, b.set.rally[0].y),
        (b.set.mission[0].x, b.set.mission[0].y)
    );
    assert_eq!(b.set.rally[0].command, cmd::NAV_RALLY_POINT);
}

#[test]
fn required_params_name_the_vehicle_settings_of_each_method() {
    let texts = |pump: &Pump| -> Vec<String> {
        required_params(pump).into_iter().map(|r| r.text).collect()
    };
    assert!(texts(&servo())[0].starts_with("SERVO9_FUNCTION = 0"));
    assert!(texts(&Pump::Relay { relay: 0 })[0].starts_with("RELAY1_FUNCTION = 1"));
    let spray = texts(&Pump::Sprayer);
    assert!(spray.iter().any(|t| t.starts_with("SPRAY_ENABLE = 1")));
    assert!(spray.iter().any(|t| t.contains("SERVOn_FUNCTION = 22")));
    assert!(spray.iter().any(|t| t.starts_with("SPRAY_SPEED_MIN = 0")));
    assert!(spray.iter().any(|t| t.starts_with("SPRAY_PUMP_MIN > 0")));
    // Only the pump's own output: unset actuators 5 and 6 go to PX4 as NaN
    // (float MISSION_ITEM), so outputs on Actuator Set 5/6 are no concern.
    assert_eq!(
        texts(&actuator(2)),
        vec!["some PWM_MAIN_FUNCn or PWM_AUX_FUNCn = 302 (\"Peripheral via Actuator Set 2\")"]
    );
    let act5 = texts(&actuator(5));
    assert_eq!(act5.len(), 1, "{act5:?}");
    assert!(act5[0].contains("= 305"), "{act5:?}");
}

#[test]
fn an_output_on_actuator_set_5_or_6_does_not_break_the_requirements() {
    let reqs = required_params(&actuator(1));
    let vehicle = |extra: &'static [(&'static str, f32)]| {
        move |n: &str| match n {
            "PWM_MAIN_FUNC5" => Some(301.0),
            "PWM_MAIN_FUNC1" => Some(101.0),
            _ => extra.iter().find(|(k, _)| *k == n).map(|(_, v)| *v),
        }
    };
    assert!(reqs.iter().all(|r| r.holds(vehicle(&[]))));
    let set6 = vehicle(&[("PWM_AUX_FUNC2", 306.0)]);
    assert!(reqs.iter().all(|r| r.holds(set6)));
    // the pump's own output missing is shown with what the vehicle has
    let none = |n: &str| (n == "PWM_MAIN_FUNC1").then_some(101.0);
    assert!(!reqs[0].holds(none));
    assert_eq!(
        reqs[0].offending(none),
        vec!["PWM_MAIN_FUNC1 = 101".to_string()]
    );
}

#[test]
fn params_inferred_from_the_items_match_the_pump_method() {
    for (ap, pump) in [
        (Autopilot::ArduPilot, servo()),
        (Autopilot::ArduPilot, Pump::Relay { relay: 2 }),
        (Autopilot::ArduPilot, Pump::Sprayer),
        (Autopilot::Px4, actuator(4)),
        (Autopilot::Px4, actuator(6)),
    ] {
        let (_, b) = built(ap, pump.clone());
        assert_eq!(
            required_params_for_items(&b.set.mission),
            required_params(&pump),
            "{pump:?}"
        );
    }
}

fn check_fails(p: &Problem, b: &BuiltMission, want: &str) {
    match check_built(p, b) {
        Err(MissionError::Check { reason, .. }) => assert!(reason.contains(want), "{reason}"),
        other => panic!("expected a check failure containing {want:?}, got {other:?}"),
    }
}

#[test]
fn px4_spray_waypoints_carry_the_point_acceptance_radius_and_the_check_requires_it() {
    let (p, b) = built(Autopilot::Px4, actuator(1));
    let spray_wps: Vec<usize> = b
        .set
        .mission
        .iter()
        .enumerate()
        .filter(|(i, it)| {
            it.command == cmd::NAV_WAYPOINT
                && b.set.mission.get(i + 1).map(|n| n.command) == Some(cmd::DO_SET_ACTUATOR)
        })
        .map(|(i, _)| i)
        .collect();
    assert_eq!(spray_wps.len(), p.spray_points.len());
    for &i in &spray_wps {
        assert_eq!(b.set.mission[i].param2, 0.3, "item {i}");
    }
    // detour corners keep PX4's default (0)
    assert!(b
        .set
        .mission
        .iter()
        .enumerate()
        .filter(|(i, it)| *i > 0 && it.command == cmd::NAV_WAYPOINT && !spray_wps.contains(i))
        .all(|(_, it)| it.param2 == 0.0));
    assert_eq!(check_built(&p, &b), Ok(()));
    let first = spray_wps[0];
    for (bad, word) in [(0.0, "missing"), (f32::NAN, "missing"), (2.0, "2 m")] {
        let mut b2 = b.clone();
        b2.set.mission[first].param2 = bad;
        check_fails(&p, &b2, &format!("acceptance radius (param2) is {word}"));
    }
    // PX4 takes the 0.3 m radius while still braking: the waypoint holds
    // the settle before the pump ON (PX4's defaults, 3 m/s² and 4 m/s³:
    // 1.2 s), and the check refuses a shorter hold (the pump would start
    // while moving)
    let settle = crate::mission::reach::px4_settle_s(
        0.3,
        p.vehicle.kinematics.accel,
        p.vehicle.kinematics.jerk,
    ) as f32;
    assert!(settle > 0.5, "{settle}");
    for &i in &spray_wps {
        assert_eq!(b.set.mission[i].param1, settle, "item {i}");
    }
    let mut b4 = b.clone();
    b4.set.mission[first].param1 = 0.0;
    check_fails(&p, &b4, "the pump would start while braking");
    // the vehicle's own radius
    let mut p2 = p.clone();
    p2.vehicle.point_accept_radius = 0.5;
    let b3 = build(&p2, &plan(&p2), None).expect("build");
    assert_eq!(b3.set.mission[first].param2, 0.5);
    // ArduPilot ignores param2: its spray waypoints keep 0
    let (pa, ba) = built(Autopilot::ArduPilot, servo());
    assert!(ba
        .set
        .mission
        .iter()
        .all(|it| it.command != cmd::NAV_WAYPOINT || (it.param2 == 0.0 && it.param1 == 0.0)));
    assert_eq!(check_built(&pa, &ba), Ok(()));
}

fn remove(b: &mut BuiltMission, k: usize) {
    b.set.mission.remove(k);
    b.enu.remove(k);
    for (i, it) in b.set.mission.iter_mut().enumerate() {
        it.seq = i as u16;
    }
}

#[test]
fn check_catches_a_pump_left_on_between_points() {
    let (p, mut b) = built(Autopilot::ArduPilot, servo());
    remove(&mut b, 6); // the first pump OFF
    check_fails(&p, &b, "pump is on while the vehicle flies");
}

#[test]
fn check_catches_a_pump_switched_on_before_arriving() {
    let (p, mut b) = built(Autopilot::ArduPilot, servo());
    b.set.mission.swap(3, 4); // pump ON before the waypoint at P1
    b.enu.swap(3, 4);
    check_fails(&p, &b, "pump is on while the vehicle flies");
}

#[test]
fn check_catches_a_missing_and_a_short_dwell() {
    let (p, mut b) = built(Autopilot::ArduPilot, servo());
    b.set.mission[5].param1 = 1.0;
    check_fails(&p, &b, "gets 1 s of spray, not 2 s");
    let (p, mut b) = built(Autopilot::ArduPilot, servo());
    remove(&mut b, 4); // the first pump ON
    remove(&mut b, 5); // and its OFF (now at 5)
    check_fails(&p, &b, "spray point P1 has no dwell");
}

#[test]
fn check_catches_a_second_dwell_at_a_point() {
    let (p, mut b) = built(Autopilot::ArduPilot, servo());
    let extra: Vec<MissionItem> = b.set.mission[4..7].to_vec();
    let extra_enu: Vec<Option<Pt>> = b.enu[4..7].to_vec();
    for (k, (it, e)) in extra.into_iter().zip(extra_enu).enumerate() {
        b.set.mission.insert(7 + k, it);
        b.enu.insert(7 + k, e);
    }
    check_fails(&p, &b, "second dwell");
}

#[test]
fn check_catches_a_waypoint_inside_an_obstacle_and_a_leg_through_one() {
    let (p, mut b) = built(Autopilot::ArduPilot, servo());
    b.enu[7] = Some(pt(50.0, 20.0));
    check_fails(&p, &b, "inside a grown obstacle");
    let (p, mut b) = built(Autopilot::ArduPilot, servo());
    // skip the detour: P1 -> P2 straight through the block
    remove(&mut b, 7);
    remove(&mut b, 7);
    check_fails(&p, &b, "crosses a grown obstacle");
}

#[test]
fn build_refuses_a_plan_whose_detour_cuts_the_obstacle() {
    let p = problem(Autopilot::ArduPilot, servo());
    let mut pl = plan(&p);
    pl.legs[1].path = vec![pt(20.0, 20.0), pt(80.0, 20.0)];
    match build(&p, &pl, None) {
        Err(MissionError::Check { seq, reason }) => {
            assert_eq!(seq, 5, "the leg starts at P1's loiter");
            assert!(reason.contains("crosses"), "{reason}");
        }
        other => panic!("expected a check failure, got {other:?}"),
    }
}

#[test]
fn build_refuses_a_plan_that_skips_a_spray_point() {
    let p = problem(Autopilot::ArduPilot, servo());
    let mut pl = plan(&p);
    pl.legs = vec![
        leg(Stop::Home, Stop::Spray(0), vec![p.home, pt(20.0, 20.0)]),
        leg(Stop::Spray(0), Stop::Home, vec![pt(20.0, 20.0), p.home]),
    ];
    let e = build(&p, &pl, None).expect_err("skips P2");
    assert!(e.to_string().contains("P2"), "{e}");
    assert!(!e.is_input_error());
}

#[test]
fn file_check_passes_a_built_mission_and_catches_a_pump_on_move() {
    for (ap, pump) in [
        (Autopilot::ArduPilot, servo()),
        (Autopilot::ArduPilot, Pump::Relay { relay: 0 }),
        (Autopilot::Px4, actuator(2)),
    ] {
        let (_, b) = built(ap, pump);
        check_file(&b.set).expect("built mission passes the file check");
        let mut set = b.set.clone();
        set.mission.remove(6); // the first pump OFF
        match check_file(&set) {
            Err(MissionError::Check { seq, reason }) => {
                assert_eq!(seq, 6, "the detour waypoint flown with the pump on");
                assert!(reason.contains("pump is on"), "{reason}");
            }
            other => panic!("expected a check failure, got {other:?}"),
        }
    }
}

#[test]
fn file_check_catches_a_position_outside_the_fence() {
    let (_, b) = built(Autopilot::ArduPilot, servo());
    let mut set = b.set.clone();
    // move the first detour waypoint into the block's exclusion polygon
    let p = problem(Autopilot::ArduPilot, servo());
    let f = LocalFrame::new(p.origin);
    let (lat, lon) = f.pt_to_latlon(pt(50.0, 20.0));
    set.mission[7].x = (lat * 1e7).round() as i32;
    set.mission[7].y = (lon * 1e7).round() as i32;
    match check_file(&set) {
        Err(MissionError::Check { seq, .. }) => assert_eq!(seq, 7),
        other => panic!("expected a check failure, got {other:?}"),
    }
    let (lat, lon) = f.pt_to_latlon(pt(150.0, 20.0));
    set.mission[7].x = (lat * 1e7).round() as i32;
    set.mission[7].y = (lon * 1e7).round() as i32;
    assert!(matches!(
        check_file(&set),
        Err(MissionError::Check { seq: 7, .. })
    ));
}

#[test]
fn file_check_names_a_vehicle_home_outside_the_fence() {
    // what a download from a vehicle armed 2 km away looks like
    let (_, b) = built(Autopilot::ArduPilot, servo());
    let mut set = b.set.clone();
    let p = problem(Autopilot::ArduPilot, servo());
    let (lat, lon) = LocalFrame::new(p.origin).pt_to_latlon(pt(-2000.0, 0.0));
    set.mission[0].x = (lat * 1e7).round() as i32;
    set.mission[0].y = (lon * 1e7).round() as i32;
    match check_file(&set) {
        Err(MissionError::Check { seq: 0, reason }) => {
            assert!(reason.contains("2.0 km outside the fence"), "{reason}");
            assert!(reason.contains("vehicle's own home"), "{reason}");
        }
        other => panic!("expected a home check failure, got {other:?}"),
    }
}

#[test]
fn ardupilot_hover_beyond_16_bits_is_refused() {
    let mut p = problem(Autopilot::ArduPilot, servo());
    p.spray_points[0].hover_s = 70_000.0;
    let e = build(&p, &plan(&p), None).expect_err("too long");
    assert!(
        e.to_string().contains("P1") && e.to_string().contains("65535"),
        "{e}"
    );
}

mod properties {
    use super::super::*;
    use crate::plan::geom::pt;
    use crate::plan::testutil::{square, test_problem};
    use crate::plan::{Fitness, Plan, Stop};
    use crate::scenario::model::{Autopilot, Pump};
    use proptest::prelude::*;

    fn straight_plan(p: &crate::scenario::model::Problem) -> Plan {
        let n = p.spray_points.len();
        let stops: Vec<Stop> = std::iter::once(Stop::Home)
            .chain((0..n).map(Stop::Spray))
            .chain(std::iter::once(Stop::Home))
            .collect();
        let at = |s: Stop| match s {
            Stop::Home => p.home,
            Stop::Spray(i) => p.spray_points[i].at,
        };
        let legs = stops
            .windows(2)
            .map(|w| super::leg(w[0], w[1], vec![at(w[0]), at(w[1])]))
            .collect();
        Plan {
            order: (0..n).collect(),
            legs,
            length_m: 0.0,
            fitness: Fitness {
                f_l: 0.0,
                f_c: 0.0,
                f_h: 0.0,
                f: 0.0,
            },
            convergence: vec![],
            grown: vec![],
            overflown: vec![],
        }
    }

    proptest! {
        #[test]
        fn any_open_field_plan_builds_a_mission_that_passes_every_check(
            pts in prop::collection::vec((1.0f64..199.0, 1.0f64..199.0, 0.0f64..30.0), 1..25),
            px4 in any::<bool>(),
            lat in -60.0f64..60.0,
            lon in -179.0f64..179.0,
        ) {
            let xy: Vec<(f64, f64)> = pts.iter().map(|&(x, y, _)| (x, y)).collect();
            // the scenario layer refuses spray points closer than this
            prop_assume!(xy.iter().enumerate().all(|(i, a)| xy[i + 1..].iter().all(|b| {
                (a.0 - b.0).hypot(a.1 - b.1) >= crate::scenario::MIN_SPRAY_SPACING_M
            })));
            let mut p = test_problem(square(0.0, 0.0, 200.0), pt(0.5, 0.5), &xy, vec![]);
            p.origin.lat = lat;
            p.origin.lon = lon;
            for (sp, &(_, _, h)) in p.spray_points.iter_mut().zip(&pts) {
                sp.hover_s = h;
            }
            if px4 {
                p.vehicle.autopilot = Autopilot::Px4;
                p.vehicle.pump = Pump::Actuator { index: 2, on_value: 0.8, off_value: -1.0 };
            }
            let b = build(&p, &straight_plan(&p), None).map_err(|e| TestCaseError::fail(e.to_string()))?;
            // home, takeoff, speed, 4 per point, RTL
            prop_assert_eq!(b.set.mission.len(), 3 + 4 * pts.len() + 1);
            check_file(&b.set).map_err(|e| TestCaseError::fail(e.to_string()))?;
            let loiters: Vec<f32> = b.set.mission.iter().filter(|i| i.command == cmd::NAV_LOITER_TIME).map(|i| i.param1).collect();
            for (t, sp) in loiters.iter().zip(&p.spray_points) {
                prop_assert!(f64::from(*t) >= sp.hover_s, "never spray less than asked");
                if !px4 {
                    prop_assert_eq!(f64::from(*t), sp.hover_s.ceil());
                }
            }
        }
    }
}

mod file_check_robustness {
    use super::super::*;
    use proptest::prelude::*;

    fn item() -> impl Strategy<Value = MissionItem> {
        (
            prop_oneof![
                Just(16u16),
                Just(19),
                Just(20),
                Just(21),
                Just(22),
                Just(178),
                Just(181),
                Just(183),
                Just(187),
                Just(216),
                any::<u16>()
            ],
            prop_oneof![Just(0u8), Just(2), Just(3), any::<u8>()],
            prop_oneof![
                Just(0.0f32),
                Just(1.0),
                Just(f32::NAN),
                Just(1e30),
                any::<f32>()
            ],
            prop_oneof![Just(0.0f32), Just(1.0), Just(f32::NAN), any::<f32>()],
            prop_oneof![
                470_000_000i32..470_010_000,
                Just(0),
                Just(i32::MAX),
                any::<i32>()
            ],
            prop_oneof![
                80_000_000i32..80_010_000,
                Just(0),
                Just(i32::MAX),
                any::<i32>()
            ],
        )
            .prop_map(|(command, frame, p1, p2, x, y)| MissionItem {
                param1: p1,
                param2: p2,
                x,
                y,
                z: 5.0,
                ..MissionItem::new(frame, command)
            })
    }

    proptest! {
        #[test]
        fn file_check_never_panics_and_names_an_item(
            mission in prop::collection::vec(item(), 0..30),
            fence in prop::collection::vec(item().prop_map(|mut i| { i.command = 5001 + i.command % 4; i }), 0..12),
        ) {
            let set = MissionSet { autopilot: None, mission, fence, rally: vec![] };
            if let Err(e) = check_file(&set) {
                prop_assert!(matches!(e, MissionError::Check { .. }), "{e}");
                prop_assert!(!e.to_string().contains('\n'));
            }
            let _ = required_params_for_items(&set.mission);
        }
    }
}
