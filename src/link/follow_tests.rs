//! The follower on simulated time: what `watch` must do in flight.

use super::*;
use crate::mission::fixture;
use crate::mission::{build, MissionItem};
use crate::scenario::model::{Autopilot, Pump};
use mavlink::dialects::ardupilotmega::{
    MavState, MavVtolState, MissionState, COMMAND_ACK_DATA, EXTENDED_SYS_STATE_DATA,
    HEARTBEAT_DATA, MISSION_CURRENT_DATA, RELAY_STATUS_DATA, SERVO_OUTPUT_RAW_DATA,
};
use mavlink::{MavlinkVersion, Message};
use proptest::prelude::*;

const VEHICLE: Peer = Peer {
    system: 1,
    component: 1,
};
const COPTER_AUTO: u32 = 3;
const COPTER_RTL: u32 = 6;
const COPTER_LOITER: u32 = 5;

fn ms(v: u64) -> Duration {
    Duration::from_millis(v)
}

/// The fixture's two-point mission (home, P1, P2) as ArduPilot holds it.
fn built(pump: Pump, autopilot: Autopilot) -> Vec<MissionItem> {
    let p = fixture::problem(autopilot, pump);
    let plan = fixture::plan(&p);
    let b = build(&p, &plan, None).expect("fixture builds");
    super::super::items::to_wire(
        match autopilot {
            Autopilot::ArduPilot => Flavour::ArduPilot,
            Autopilot::Px4 => Flavour::Px4,
        },
        crate::mission::MissionType::Mission,
        &b.set.mission,
    )
}

fn servo_mission() -> FollowMission {
    FollowMission::from_items(&built(fixture::servo(), Autopilot::ArduPilot), None).expect("points")
}

fn cfg() -> FollowConfig {
    FollowConfig {
        flavour: Flavour::ArduPilot,
        ..FollowConfig::default()
    }
}

fn hb(custom_mode: u32, armed: bool) -> MavMessage {
    let mut base = MavModeFlag::MAV_MODE_FLAG_CUSTOM_MODE_ENABLED;
    if armed {
        base |= MavModeFlag::MAV_MODE_FLAG_SAFETY_ARMED;
    }
    MavMessage::HEARTBEAT(HEARTBEAT_DATA {
        custom_mode,
        mavtype: MavType::MAV_TYPE_QUADROTOR,
        autopilot: MavAutopilot::MAV_AUTOPILOT_ARDUPILOTMEGA,
        base_mode: base,
        system_status: MavState::MAV_STATE_ACTIVE,
        mavlink_version: 3,
    })
}

fn current(seq: u16) -> MavMessage {
    MavMessage::MISSION_CURRENT(MISSION_CURRENT_DATA {
        seq,
        total: 20,
        mission_state: MissionState::MISSION_STATE_ACTIVE,
        mission_mode: 1,
        ..MISSION_CURRENT_DATA::DEFAULT
    })
}

fn servo(channel: u8, pwm: u16) -> MavMessage {
    let mut s = SERVO_OUTPUT_RAW_DATA::DEFAULT;
    let v = [
        &mut s.servo1_raw,
        &mut s.servo2_raw,
        &mut s.servo3_raw,
        &mut s.servo4_raw,
        &mut s.servo5_raw,
        &mut s.servo6_raw,
        &mut s.servo7_raw,
        &mut s.servo8_raw,
        &mut s.servo9_raw,
    ];
    for (i, slot) in v.into_iter().enumerate() {
        *slot = if i + 1 == usize::from(channel) {
            pwm
        } else {
            1500
        };
    }
    MavMessage::SERVO_OUTPUT_RAW(s)
}

fn ack(command: MavCmd, result: MavResult) -> MavMessage {
    MavMessage::COMMAND_ACK(COMMAND_ACK_DATA {
        command,
        result,
        progress: 0,
        result_param2: 0,
        target_system: 255,
        target_component: 190,
    })
}

fn drain(f: &mut Follower) -> Vec<MavMessage> {
    std::iter::from_fn(|| f.poll_transmit()).collect()
}

fn events(f: &mut Follower) -> Vec<Event> {
    std::iter::from_fn(|| f.poll_event()).collect()
}

fn first_is_off(f: &mut Follower) -> bool {
    let out = drain(f);
    out.first().is_some_and(|m| is_off(f, m))
}

fn is_off(f: &Follower, m: &MavMessage) -> bool {
    matches!(m, MavMessage::COMMAND_LONG(c) if f.mission().off.matches(c))
}

/// Answers every stream request so only the OFF traffic is left.
fn settle_streams(f: &mut Follower, now: Duration) {
    for _ in 0..20 {
        let out = drain(f);
        if out.is_empty() {
            break;
        }
        for m in out {
            if let MavMessage::COMMAND_LONG(c) = m {
                if c.command == MavCmd::MAV_CMD_SET_MESSAGE_INTERVAL {
                    f.handle_message(
                        now,
                        VEHICLE,
                        &ack(c.command, MavResult::MAV_RESULT_ACCEPTED),
                    );
                }
            }
        }
    }
}

/// Armed in AUTO at the item `at` picks, the output reading the pump off.
fn in_auto_pump_off(at: impl Fn(&FollowMission) -> u16) -> (Follower, FollowMission) {
    let m = servo_mission();
    let mut f = Follower::new(m.clone(), cfg(), ms(0));
    settle_streams(&mut f, ms(0));
    f.handle_message(ms(100), VEHICLE, &hb(COPTER_AUTO, true));
    f.handle_message(ms(200), VEHICLE, &current(at(&m)));
    f.handle_message(ms(210), VEHICLE, &servo(9, 1100));
    (f, m)
}

/// Armed in AUTO, flown to the first point's dwell (pump on).
fn in_first_dwell() -> (Follower, FollowMission) {
    let m = servo_mission();
    let mut f = Follower::new(m.clone(), cfg(), ms(0));
    settle_streams(&mut f, ms(0));
    f.handle_message(ms(100), VEHICLE, &hb(COPTER_LOITER, false));
    f.handle_message(ms(200), VEHICLE, &hb(COPTER_LOITER, true));
    f.handle_message(ms(300), VEHICLE, &hb(COPTER_AUTO, true));
    f.handle_message(ms(400), VEHICLE, &current(1));
    f.handle_message(ms(5000), VEHICLE, &current(m.points[0].dwell_seq));
    f.handle_message(ms(5010), VEHICLE, &servo(9, 1900));
    events(&mut f);
    (f, m)
}

#[test]
fn finds_the_points_and_the_off_command_of_each_pump() {
    let m = servo_mission();
    assert_eq!(m.points.len(), 2);
    let p = &m.points[0];
    assert_eq!(p.id, "#1");
    assert_eq!((p.dwell_seq, p.off_seq), (p.on_seq + 1, p.on_seq + 2));
    assert_eq!(m.off.command, cmd::DO_SET_SERVO);
    assert_eq!(m.off.params[..2], [9.0, 1100.0]);
    assert_eq!(
        m.probe,
        PumpProbe::Servo {
            channel: 9,
            on: 1900.0,
            off: 1100.0
        }
    );
    let relay = FollowMission::from_items(
        &built(Pump::Relay { relay: 2 }, Autopilot::ArduPilot),
        Some(&["P1".to_string(), "P2".to_string()]),
    )
    .expect("relay points");
    assert_eq!(relay.probe, PumpProbe::Relay { instance: 2 });
    assert_eq!(relay.off.params[..2], [2.0, 0.0]);
    assert_eq!(relay.points[1].id, "P2");
    // PX4: no home row, the actuator's unset 5 and 6 become NaN in COMMAND_LONG
    let px4 = FollowMission::from_items(&built(fixture::actuator(1), Autopilot::Px4), None)
        .expect("px4 points");
    assert_eq!(px4.off.command, cmd::DO_SET_ACTUATOR);
    assert!(px4.off.params[4].is_nan() && px4.off.params[5].is_nan());
    assert_eq!(px4.off.params[6], 0.0);
    assert_eq!(px4.points[0].on_seq + 1, m.points[0].on_seq);
    assert_eq!(
        FollowMission::from_items(
            &built(fixture::servo(), Autopilot::ArduPilot),
            Some(&["P1".to_string()])
        ),
        Err(FollowError::IdCount { given: 1, found: 2 })
    );
    let no_pump: Vec<MissionItem> = built(fixture::servo(), Autopilot::ArduPilot)
        .into_iter()
        .filter(|i| i.command != cmd::DO_SET_SERVO)
        .collect();
    assert_eq!(
        FollowMission::from_items(&no_pump, None),
        Err(FollowError::NoPoints)
    );
}

#[test]
fn point_states_follow_the_current_item() {
    let m = servo_mission();
    let (a, b) = (&m.points[0], &m.points[1]);
    use PointState::*;
    assert_eq!(point_states(&m, 1), vec![NotDone, NotDone]);
    assert_eq!(point_states(&m, a.dwell_seq), vec![CutShort, NotDone]);
    assert_eq!(point_states(&m, a.off_seq), vec![CutShort, NotDone]);
    assert_eq!(point_states(&m, a.off_seq + 1), vec![Done, NotDone]);
    assert_eq!(point_states(&m, b.dwell_seq), vec![Done, CutShort]);
    assert_eq!(point_states(&m, b.off_seq + 1), vec![Done, Done]);
}

#[test]
fn asks_for_each_stream_in_turn_until_acknowledged() {
    let mut f = Follower::new(servo_mission(), cfg(), ms(0));
    let first = drain(&mut f);
    assert_eq!(first.len(), 1, "one request at a time");
    let MavMessage::COMMAND_LONG(c) = &first[0] else {
        panic!("a command")
    };
    assert_eq!(c.command, MavCmd::MAV_CMD_SET_MESSAGE_INTERVAL);
    assert_eq!((c.param1, c.param2), (0.0, 250_000.0), "heartbeat at 4 Hz");
    // unanswered: asked again after the wait, then given up after 3 tries
    assert_eq!(f.poll_timeout(), Some(ms(700)));
    f.handle_timeout(ms(700));
    let again = drain(&mut f);
    assert!(matches!(&again[..], [MavMessage::COMMAND_LONG(c)] if c.param1 == 0.0));
    f.handle_timeout(ms(1400));
    drain(&mut f);
    f.handle_timeout(ms(2100));
    let next = drain(&mut f);
    assert!(matches!(&next[..], [MavMessage::COMMAND_LONG(c)] if c.param1 == 42.0));
    // an ack moves on at once; the servo output stream is asked for a servo pump
    let mut ids = vec![42u32];
    for _ in 0..10 {
        f.handle_message(
            ms(2200),
            VEHICLE,
            &ack(
                MavCmd::MAV_CMD_SET_MESSAGE_INTERVAL,
                MavResult::MAV_RESULT_UNSUPPORTED,
            ),
        );
        for m in drain(&mut f) {
            if let MavMessage::COMMAND_LONG(c) = m {
                ids.push(c.param1 as u32);
            }
        }
    }
    assert_eq!(ids, vec![42, 1, 33, 245, 36]);
}

#[test]
fn a_sortie_flown_to_the_end_marks_each_point_done_and_sends_nothing() {
    let m = servo_mission();
    let mut f = Follower::new(m.clone(), cfg(), ms(0));
    settle_streams(&mut f, ms(0));
    f.handle_message(ms(100), VEHICLE, &hb(COPTER_AUTO, false));
    f.handle_message(ms(200), VEHICLE, &hb(COPTER_AUTO, true));
    let mut t = 300;
    for seq in 1..m.count {
        f.handle_message(ms(t), VEHICLE, &current(seq));
        let on = m.points.iter().any(|p| p.dwell_seq == seq);
        f.handle_message(ms(t + 10), VEHICLE, &servo(9, if on { 1900 } else { 1100 }));
        t += 1000;
        f.handle_message(ms(t), VEHICLE, &hb(COPTER_AUTO, true));
    }
    f.handle_message(ms(t), VEHICLE, &hb(COPTER_AUTO, false));
    assert!(drain(&mut f).is_empty(), "nothing but stream requests");
    let ev = events(&mut f);
    let done: Vec<(String, Duration)> = ev
        .iter()
        .filter_map(|e| match e {
            Event::PointDone { id, t, .. } => Some((id.clone(), *t)),
            _ => None,
        })
        .collect();
    assert_eq!(done.len(), 2);
    assert_eq!(done[0].0, "#1");
    // done when the item after the first OFF became current
    let after_off = u64::from(m.points[0].off_seq + 1 - 1);
    assert_eq!(done[0].1, ms(300 + after_off * 1000));
    assert!(matches!(ev.last(), Some(Event::Finished { .. })));
    assert!(f.is_finished());
    assert_eq!(f.status(ms(t)).flown, ms(t - 200));
}

#[test]
fn leaving_auto_during_a_dwell_sends_off_at_once_and_repeats_until_acknowledged() {
    let (mut f, m) = in_first_dwell();
    f.handle_message(ms(6000), VEHICLE, &hb(COPTER_RTL, true));
    let out = drain(&mut f);
    assert_eq!(out.len(), 1);
    assert!(is_off(&f, &out[0]));
    let ev = events(&mut f);
    assert!(ev.iter().any(|e| matches!(e,
        Event::PointCutShort { point: 0, t, .. } if *t == ms(6000))));
    assert!(ev.iter().any(|e| matches!(e,
        Event::PumpOffSent { t, attempt: 1, reason: OffReason::LeftAuto { mode } } if *t == ms(6000) && mode == "RTL")));
    // repeated every 300 ms while unconfirmed; a refusal does not stop it
    assert_eq!(f.poll_timeout(), Some(ms(6300)));
    f.handle_timeout(ms(6300));
    assert!(first_is_off(&mut f));
    f.handle_message(
        ms(6350),
        VEHICLE,
        &ack(MavCmd::MAV_CMD_DO_SET_SERVO, MavResult::MAV_RESULT_FAILED),
    );
    f.handle_timeout(ms(6600));
    assert!(first_is_off(&mut f));
    f.handle_message(
        ms(6650),
        VEHICLE,
        &ack(MavCmd::MAV_CMD_DO_SET_SERVO, MavResult::MAV_RESULT_ACCEPTED),
    );
    let ev = events(&mut f);
    assert!(ev
        .iter()
        .any(|e| matches!(e, Event::PumpOffRefused { result, .. } if result == "failed")));
    assert!(ev.iter().any(|e| matches!(e,
        Event::PumpOffConfirmed { by: Confirmation::Ack, attempts: 3, after, .. } if *after == ms(650))));
    f.handle_timeout(ms(8000));
    assert!(drain(&mut f).is_empty(), "no more OFF once acknowledged");
    // the vehicle flies home past the point's items: the point stays cut short
    f.handle_message(ms(9000), VEHICLE, &current(m.points[1].off_seq + 1));
    assert_eq!(f.point_states()[0], PointState::CutShort);
    assert!(!events(&mut f)
        .iter()
        .any(|e| matches!(e, Event::PointDone { point: 0, .. })));
}

#[test]
fn an_output_reading_off_confirms_the_off() {
    let (mut f, _) = in_first_dwell();
    f.handle_message(ms(6000), VEHICLE, &hb(COPTER_LOITER, true));
    assert!(first_is_off(&mut f));
    f.handle_message(ms(6100), VEHICLE, &servo(9, 1100));
    assert!(events(&mut f).iter().any(|e| matches!(e,
        Event::PumpOffConfirmed { by: Confirmation::Output, after, .. } if *after == ms(100))));
    assert!(!f.off_pending());
}

#[test]
fn disarming_with_the_pump_on_sends_off_and_finishes_only_once_confirmed() {
    let (mut f, _) = in_first_dwell();
    f.handle_message(ms(6000), VEHICLE, &hb(COPTER_AUTO, false));
    assert!(first_is_off(&mut f));
    assert!(!f.is_finished(), "an OFF is pending");
    let ev = events(&mut f);
    assert!(ev.iter().any(|e| matches!(
        e,
        Event::PumpOffSent {
            reason: OffReason::Disarmed,
            ..
        }
    )));
    f.handle_message(ms(6100), VEHICLE, &servo(9, 1100));
    assert!(f.is_finished());
}

#[test]
fn an_unconfirmed_off_is_reported_once_and_never_given_up() {
    let (mut f, _) = in_first_dwell();
    f.handle_message(ms(6000), VEHICLE, &hb(COPTER_RTL, true));
    let mut sent = drain(&mut f).len();
    let mut t = 6000;
    for _ in 0..100 {
        t += 300;
        f.handle_timeout(ms(t));
        // the vehicle keeps talking (link alive), the pump stays on
        f.handle_message(ms(t), VEHICLE, &hb(COPTER_RTL, true));
        f.handle_message(ms(t), VEHICLE, &servo(9, 1900));
        sent += drain(&mut f).iter().filter(|m| is_off(&f, m)).count();
    }
    assert_eq!(sent, 101);
    let warned = events(&mut f)
        .iter()
        .filter(|e| matches!(e, Event::PumpOffUnconfirmed { .. }))
        .count();
    assert_eq!(warned, 1);
}

#[test]
fn a_heartbeat_lost_with_the_pump_on_sends_off_when_the_link_returns() {
    let (mut f, _) = in_first_dwell();
    f.handle_message(ms(5500), VEHICLE, &hb(COPTER_AUTO, true));
    assert_eq!(f.poll_timeout(), Some(ms(7500)));
    f.handle_timeout(ms(7500));
    assert!(drain(&mut f).is_empty(), "2 s is not yet lost");
    f.handle_timeout(ms(7501));
    assert!(
        drain(&mut f).is_empty(),
        "nothing goes out to a silent link"
    );
    assert!(events(&mut f)
        .iter()
        .any(|e| matches!(e, Event::LinkLost { .. })));
    f.handle_timeout(ms(9000));
    assert!(drain(&mut f).is_empty());
    f.handle_message(ms(9500), VEHICLE, &hb(COPTER_AUTO, true));
    let out = drain(&mut f);
    assert!(
        out.iter().any(|m| is_off(&f, m)),
        "OFF on the link's return"
    );
    let ev = events(&mut f);
    assert!(ev
        .iter()
        .any(|e| matches!(e, Event::LinkBack { after, .. } if *after == ms(4000))));
    assert!(ev.iter().any(|e| matches!(e,
        Event::PumpOffSent { t, reason: OffReason::LinkLost { .. }, .. } if *t == ms(9500))));
    // still in that dwell: the OFF cut it short
    assert_eq!(f.point_states()[0], PointState::NotDone);
    f.handle_message(ms(9550), VEHICLE, &current(f.mission().points[0].dwell_seq));
    assert_eq!(f.point_states()[0], PointState::CutShort);
}

#[test]
fn a_dwell_completed_while_the_link_was_down_is_done() {
    let (mut f, m) = in_first_dwell();
    f.handle_message(ms(5500), VEHICLE, &hb(COPTER_AUTO, true));
    f.handle_timeout(ms(7600));
    f.handle_message(ms(9500), VEHICLE, &hb(COPTER_AUTO, true));
    assert!(
        drain(&mut f).iter().any(|x| is_off(&f, x)),
        "OFF on the return"
    );
    f.handle_message(ms(9550), VEHICLE, &current(m.points[0].off_seq + 1));
    assert_eq!(f.point_states()[0], PointState::Done);
    assert!(events(&mut f)
        .iter()
        .any(|e| matches!(e, Event::PointDone { point: 0, .. })));
}

#[test]
fn a_heartbeat_lost_with_the_pump_off_sends_nothing() {
    let m = servo_mission();
    let mut f = Follower::new(m, cfg(), ms(0));
    settle_streams(&mut f, ms(0));
    f.handle_message(ms(100), VEHICLE, &hb(COPTER_AUTO, true));
    f.handle_message(ms(100), VEHICLE, &current(1));
    f.handle_message(ms(100), VEHICLE, &servo(9, 1100));
    f.handle_timeout(ms(5000));
    f.handle_message(ms(6000), VEHICLE, &hb(COPTER_AUTO, true));
    assert!(!drain(&mut f).iter().any(|m| is_off(&f, m)));
}

#[test]
fn leaving_auto_between_points_with_the_pump_off_sends_nothing() {
    let (mut f, _) = in_auto_pump_off(|m| m.points[0].off_seq + 1);
    f.handle_message(ms(300), VEHICLE, &hb(COPTER_RTL, true));
    assert!(drain(&mut f).is_empty());
}

#[test]
fn relay_status_and_other_systems() {
    let m = FollowMission::from_items(&built(Pump::Relay { relay: 0 }, Autopilot::ArduPilot), None)
        .expect("relay");
    let mut f = Follower::new(m.clone(), cfg(), ms(0));
    settle_streams(&mut f, ms(0));
    f.handle_message(ms(100), VEHICLE, &hb(COPTER_AUTO, true));
    f.handle_message(ms(100), VEHICLE, &current(2));
    let relay = |on| {
        MavMessage::RELAY_STATUS(RELAY_STATUS_DATA {
            time_boot_ms: 0,
            on,
            present: 1,
        })
    };
    f.handle_message(ms(150), VEHICLE, &relay(1));
    assert!(f.status(ms(150)).pump_on);
    // another system's RTL is none of our business
    let other = Peer {
        system: 7,
        component: 1,
    };
    f.handle_message(ms(200), other, &hb(COPTER_RTL, true));
    assert!(drain(&mut f).is_empty());
    f.handle_message(ms(300), VEHICLE, &hb(COPTER_BRAKE, true));
    assert!(first_is_off(&mut f));
    f.handle_message(ms(350), VEHICLE, &relay(0));
    assert!(!f.off_pending());
}

const COPTER_BRAKE: u32 = 17;

#[test]
fn modes_of_both_autopilots() {
    let q = MavType::MAV_TYPE_QUADROTOR;
    let b = MavModeFlag::empty();
    assert_eq!(
        mode_of(Flavour::ArduPilot, q, b, 3),
        ("AUTO".to_string(), true)
    );
    assert_eq!(
        mode_of(Flavour::ArduPilot, q, b, 6),
        ("RTL".to_string(), false)
    );
    assert_eq!(
        mode_of(Flavour::ArduPilot, MavType::MAV_TYPE_FIXED_WING, b, 10),
        ("AUTO".to_string(), true)
    );
    let px4 = |main: u32, sub: u32| main << 16 | sub << 24;
    assert_eq!(
        mode_of(Flavour::Px4, q, b, px4(4, 4)),
        ("AUTO.MISSION".to_string(), true)
    );
    assert_eq!(
        mode_of(Flavour::Px4, q, b, px4(4, 5)),
        ("AUTO.RTL".to_string(), false)
    );
    assert_eq!(
        mode_of(Flavour::Px4, q, b, px4(3, 0)),
        ("POSCTL".to_string(), false)
    );
    assert_eq!(mode_of(Flavour::ArduPilot, q, b, 99).0, "mode 99");
}

#[test]
fn landed_state_gates_the_end() {
    let m = servo_mission();
    let mut f = Follower::new(m, cfg(), ms(0));
    settle_streams(&mut f, ms(0));
    let landed = |s| {
        MavMessage::EXTENDED_SYS_STATE(EXTENDED_SYS_STATE_DATA {
            vtol_state: MavVtolState::MAV_VTOL_STATE_UNDEFINED,
            landed_state: s,
        })
    };
    f.handle_message(ms(100), VEHICLE, &hb(COPTER_AUTO, true));
    f.handle_message(
        ms(100),
        VEHICLE,
        &landed(MavLandedState::MAV_LANDED_STATE_IN_AIR),
    );
    f.handle_message(ms(200), VEHICLE, &hb(COPTER_AUTO, false));
    assert!(!f.is_finished());
    f.handle_message(
        ms(300),
        VEHICLE,
        &landed(MavLandedState::MAV_LANDED_STATE_ON_GROUND),
    );
    assert!(f.is_finished());
}

/// Any message the vehicle (or someone else) could send, from random bytes.
fn any_message() -> impl Strategy<Value = (u64, bool, MavMessage)> {
    let ids = prop_oneof![
        Just(0u32),
        Just(1),
        Just(33),
        Just(36),
        Just(42),
        Just(46),
        Just(77),
        Just(245),
        Just(375),
        Just(376),
        0u32..400,
    ];
    (
        0u64..400,
        any::<bool>(),
        ids,
        proptest::collection::vec(any::<u8>(), 0..80),
    )
        .prop_filter_map("parses", |(dt, ours, id, bytes)| {
            MavMessage::parse(MavlinkVersion::V2, id, &bytes)
                .ok()
                .map(|m| (dt, ours, m))
        })
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(300))]
    /// No message sequence makes it panic, and it never sends anything but
    /// its stream requests and the mission's exact OFF command.
    #[test]
    fn never_panics_and_never_turns_the_pump_on(
        pump in 0usize..3,
        script in proptest::collection::vec(any_message(), 0..200),
    ) {
        let (items, flavour) = match pump {
            0 => (built(fixture::servo(), Autopilot::ArduPilot), Flavour::ArduPilot),
            1 => (built(Pump::Relay { relay: 1 }, Autopilot::ArduPilot), Flavour::ArduPilot),
            _ => (built(fixture::actuator(2), Autopilot::Px4), Flavour::Px4),
        };
        let mut m = FollowMission::from_items(&items, None).expect("points");
        if pump == 2 {
            m.probe = PumpProbe::Actuator { output: 5, on: 2000.0, off: 1000.0 };
        }
        let mut f = Follower::new(m, FollowConfig { flavour, ..cfg() }, ms(0));
        let mut t = 0u64;
        let check = |f: &mut Follower| -> Result<(), TestCaseError> {
            while let Some(out) = f.poll_transmit() {
                let MavMessage::COMMAND_LONG(c) = &out else {
                    return Err(TestCaseError::fail(format!("sent {}", out.message_name())));
                };
                prop_assert!(
                    c.command == MavCmd::MAV_CMD_SET_MESSAGE_INTERVAL || f.mission().off.matches(c),
                    "sent command {:?}", c.command
                );
            }
            while f.poll_event().is_some() {}
            Ok(())
        };
        for (dt, ours, msg) in script {
            t += dt;
            let from = if ours { VEHICLE } else { Peer { system: 9, component: 1 } };
            f.handle_message(ms(t), from, &msg);
            check(&mut f)?;
            if let Some(d) = f.poll_timeout() {
                if d <= ms(t + dt) {
                    f.handle_timeout(d.max(ms(t)));
                }
            }
            check(&mut f)?;
            let _ = f.status(ms(t));
        }
    }
}

#[test]
fn without_an_output_reading_a_dwell_counts_as_pump_on() {
    let mut m = servo_mission();
    m.probe = PumpProbe::None;
    let mut f = Follower::new(m.clone(), cfg(), ms(0));
    settle_streams(&mut f, ms(0));
    f.handle_message(ms(100), VEHICLE, &hb(COPTER_AUTO, true));
    f.handle_message(ms(200), VEHICLE, &current(m.points[0].dwell_seq));
    f.handle_message(ms(300), VEHICLE, &hb(COPTER_RTL, true));
    assert!(first_is_off(&mut f));
    f.handle_message(
        ms(400),
        VEHICLE,
        &ack(MavCmd::MAV_CMD_DO_SET_SERVO, MavResult::MAV_RESULT_ACCEPTED),
    );
    assert!(!f.off_pending());
}

#[test]
fn an_output_reading_off_after_an_interruption_is_trusted_at_the_disarm() {
    let (mut f, _) = in_first_dwell();
    f.handle_message(ms(6000), VEHICLE, &hb(COPTER_RTL, true));
    assert!(first_is_off(&mut f));
    f.handle_message(ms(6100), VEHICLE, &servo(9, 1100));
    f.handle_message(ms(9000), VEHICLE, &hb(COPTER_RTL, false));
    assert!(
        drain(&mut f).is_empty(),
        "the output reads off: no second OFF"
    );
    assert!(f.is_finished());
}

/// An area mission (the sortie module's test field: headland ring, pond,
/// swaths) as ArduPilot holds it, with its coverage and local frame.
fn area_mission() -> (
    FollowMission,
    crate::coverage::Coverage,
    crate::geodesy::LocalFrame,
) {
    let p = crate::plan::testutil::area_problem(Autopilot::ArduPilot);
    let cov = crate::coverage::plan_area(&p).expect("coverage");
    let (m, _, frame) = followed(&p, &cov);
    (m, cov, frame)
}

/// The ArduPilot area mission of `p` on `cov` as the vehicle holds it (its
/// wire items) and as the follower reads it, strip ends from the coverage.
fn followed(
    p: &crate::scenario::model::Problem,
    cov: &crate::coverage::Coverage,
) -> (FollowMission, Vec<MissionItem>, crate::geodesy::LocalFrame) {
    let b = crate::mission::area::build_area(p, cov, None).expect("area mission");
    let wire = super::super::items::to_wire(
        Flavour::ArduPilot,
        crate::mission::MissionType::Mission,
        &b.set.mission,
    );
    let frame = crate::geodesy::LocalFrame::new(p.origin);
    let m = FollowMission::from_items(&wire, None)
        .expect("sprayed stretches")
        .with_strip_ends(&planned_ends(cov, &frame), cov.lead_m);
    (m, wire, frame)
}

/// The planned strips' ends of `cov` in degrees.
#[test]
fn a_swath_flown_as_one_leg_to_its_lead_out_ends_its_strip_at_the_planned_end() {
    let p = crate::plan::testutil::area_problem(Autopilot::ArduPilot);
    let cov = crate::coverage::plan_area(&p).expect("coverage");
    let b = crate::mission::area::build_area(&p, &cov, None).expect("area mission");
    let wire = super::super::items::to_wire(
        Flavour::ArduPilot,
        crate::mission::MissionType::Mission,
        &b.set.mission,
    );
    let raw = FollowMission::from_items(&wire, None).expect("sprayed stretches");
    let sprayed: Vec<_> = cov.stretches.iter().filter(|s| s.spray).collect();
    // read alone, a one-leg swath's strip runs on to its lead-out
    let one_leg = raw
        .spans
        .iter()
        .filter(|s| s.lead_out_seq.is_none())
        .count();
    assert!(one_leg > 0);
    assert!(raw.strip_m() > cov.figures.spray_m + one_leg as f64 * cov.lead_m - 0.1);
    // with the planned ends every span is its planned strip, ending where it does
    let plan = crate::geodesy::LocalFrame::new(p.origin);
    let m = raw.with_strip_ends(&planned_ends(&cov, &plan), cov.lead_m);
    let (lat, lon) = m.origin.expect("origin");
    let held =
        crate::geodesy::LocalFrame::new(crate::scenario::model::Geodetic { lat, lon, alt: 0.0 });
    assert_eq!(m.spans.len(), sprayed.len());
    for (span, st) in m.spans.iter().zip(&sprayed) {
        let (lat, lon) = held.pt_to_latlon(span.strip.last().expect("strip").1);
        let end = plan.latlon_to_pt(lat, lon);
        let want = *st.path.last().expect("path");
        assert!(
            (span.len_m - st.length_m()).abs() < 0.05,
            "{} vs {}",
            span.len_m,
            st.length_m()
        );
        assert!(crate::geom::dist(end, want) < 0.05, "{end:?} vs {want:?}");
        assert!(span.lead_out_seq.is_some());
    }
    assert!((m.strip_m() - cov.figures.spray_m).abs() < 0.05 * sprayed.len() as f64);
}

fn position(frame: &crate::geodesy::LocalFrame, at: crate::geom::Pt) -> MavMessage {
    let (lat, lon) = frame.pt_to_latlon(at);
    MavMessage::GLOBAL_POSITION_INT(mavlink::dialects::ardupilotmega::GLOBAL_POSITION_INT_DATA {
        lat: (lat * 1e7).round() as i32,
        lon: (lon * 1e7).round() as i32,
        relative_alt: 5000,
        ..mavlink::dialects::ardupilotmega::GLOBAL_POSITION_INT_DATA::DEFAULT
    })
}

fn area_events(f: &mut Follower) -> Vec<f64> {
    events(f)
        .into_iter()
        .filter_map(|e| match e {
            Event::AreaSprayed { strip_m, .. } => Some(strip_m),
            _ => None,
        })
        .collect()
}

#[test]
fn an_area_mission_is_read_as_its_sprayed_stretches() {
    let (m, cov, _) = area_mission();
    let sprayed: Vec<_> = cov.stretches.iter().filter(|s| s.spray).collect();
    assert!(m.points.is_empty());
    assert_eq!(m.spans.len(), sprayed.len());
    // the strip as the vehicle holds it (centimetre waypoints) is the planned one
    assert!((m.strip_m() - cov.figures.spray_m).abs() < 0.05 * sprayed.len() as f64);
    for (span, st) in m.spans.iter().zip(&sprayed) {
        assert_eq!(span.strip.len(), st.path.len());
        assert!((span.len_m - st.length_m()).abs() < 0.05);
        assert!(span.lead_out_seq.is_some_and(|l| span.off_seq == l + 1));
    }
    assert_eq!(
        m.probe,
        PumpProbe::Servo {
            channel: 9,
            on: 1900.0,
            off: 1100.0
        }
    );
}

#[test]
fn the_last_metre_sprayed_follows_the_position_while_spraying_in_auto_and_stops_when_it_leaves() {
    let (m, cov, frame) = area_mission();
    let sprayed: Vec<_> = cov.stretches.iter().filter(|s| s.spray).collect();
    // the first swath (a straight line), after the headland rings
    let k = sprayed
        .iter()
        .position(|s| s.path.len() == 2)
        .expect("a swath");
    let (span, st) = (&m.spans[k], sprayed[k]);
    let (a, b) = (st.path[0], st.path[1]);
    let along = |d: f64| crate::geom::lerp(a, b, d / st.length_m());
    let mut f = Follower::new(m.clone(), cfg(), ms(0));
    settle_streams(&mut f, ms(0));
    f.handle_message(ms(100), VEHICLE, &hb(COPTER_AUTO, true));
    // the stretches before it done: their pump OFF is behind the current item
    f.handle_message(ms(200), VEHICLE, &current(span.strip[0].0));
    f.handle_message(ms(250), VEHICLE, &servo(9, 1100));
    let before = area_events(&mut f);
    assert!(
        (before.last().copied().unwrap() - span.start_m).abs() < 1e-9,
        "{before:?}"
    );
    // on the swath, pump on: its projection (a metre off the line counts along it)
    f.handle_message(ms(300), VEHICLE, &current(span.strip[1].0));
    f.handle_message(ms(310), VEHICLE, &servo(9, 1900));
    f.handle_message(
        ms(400),
        VEHICLE,
        &position(
            &frame,
            crate::geom::add(along(10.0), crate::geom::pt(0.0, 1.0)),
        ),
    );
    let got = f.area_sprayed_m().unwrap() - span.start_m;
    assert!((got - 10.0).abs() < 0.1, "{got}");
    // every 5 m an event; smaller steps wait
    f.handle_message(ms(500), VEHICLE, &position(&frame, along(12.0)));
    f.handle_message(ms(600), VEHICLE, &position(&frame, along(16.0)));
    let ev = area_events(&mut f);
    assert_eq!(ev.len(), 2, "{ev:?}");
    assert!((ev[1] - span.start_m - 16.0).abs() < 0.1);
    f.handle_message(ms(700), VEHICLE, &position(&frame, along(18.0)));
    assert!(area_events(&mut f).is_empty());
    // the pilot switches to RTL: the last metre is reported, the pump OFF goes out
    f.handle_message(ms(800), VEHICLE, &hb(COPTER_RTL, true));
    let ev = area_events(&mut f);
    assert_eq!(ev.len(), 1);
    assert!((ev[0] - span.start_m - 18.0).abs() < 0.1);
    assert!(first_is_off(&mut f));
    // out of AUTO the vehicle may drift on along the swath: nothing more is counted
    f.handle_message(ms(900), VEHICLE, &position(&frame, along(25.0)));
    assert!((f.area_sprayed_m().unwrap() - span.start_m - 18.0).abs() < 0.1);
    // the OFF read back; back in AUTO the pump stays off (the mission's ON is behind):
    // nothing more is counted, and never backwards
    f.handle_message(ms(950), VEHICLE, &servo(9, 1100));
    f.handle_message(ms(1000), VEHICLE, &hb(COPTER_AUTO, true));
    f.handle_message(ms(1100), VEHICLE, &position(&frame, along(30.0)));
    f.handle_message(ms(1200), VEHICLE, &position(&frame, along(3.0)));
    assert!((f.area_sprayed_m().unwrap() - span.start_m - 18.0).abs() < 0.1);
}

#[test]
fn with_the_pump_off_nothing_is_counted_and_past_the_last_off_the_whole_strip_is() {
    let (m, cov, frame) = area_mission();
    let first = &m.spans[0];
    let mut f = Follower::new(m.clone(), cfg(), ms(0));
    settle_streams(&mut f, ms(0));
    f.handle_message(ms(100), VEHICLE, &hb(COPTER_AUTO, true));
    // the output reads off (a pump that failed to start): nothing sprayed
    f.handle_message(ms(190), VEHICLE, &servo(9, 1100));
    f.handle_message(ms(200), VEHICLE, &current(first.strip[1].0));
    let p = crate::geom::lerp(first.strip[0].1, first.strip[1].1, 0.5);
    let _ = (&cov, &frame);
    f.handle_message(ms(300), VEHICLE, &position(&frame, frame_pt(&m, &frame, p)));
    assert_eq!(f.area_sprayed_m(), None);
    // the mission's RTL item current: every stretch's OFF behind it
    let last = m.spans.last().unwrap();
    f.handle_message(ms(400), VEHICLE, &current(last.off_seq + 2));
    assert!((f.area_sprayed_m().unwrap() - m.strip_m()).abs() < 1e-9);
}

/// A point of a span's local frame (metres from the mission's origin) in the test frame.
fn frame_pt(
    m: &FollowMission,
    frame: &crate::geodesy::LocalFrame,
    p: crate::geom::Pt,
) -> crate::geom::Pt {
    let (lat, lon) = m.origin.unwrap();
    let own =
        crate::geodesy::LocalFrame::new(crate::scenario::model::Geodetic { lat, lon, alt: 0.0 });
    let (la, lo) = own.pt_to_latlon(p);
    frame.latlon_to_pt(la, lo)
}

#[test]
fn leaving_auto_just_after_the_pump_on_item_sends_off_though_the_output_still_reads_off() {
    let (mut f, m) = in_auto_pump_off(|_| 1);
    // the ON item fired: the mission is in the dwell, the output not yet reported
    f.handle_message(ms(5000), VEHICLE, &current(m.points[0].dwell_seq));
    f.handle_message(ms(5100), VEHICLE, &hb(COPTER_RTL, true));
    assert!(first_is_off(&mut f), "the dwell had started: OFF at once");
}

#[test]
fn an_on_reading_just_after_leaving_auto_with_the_pump_off_sends_off() {
    let (mut f, _) = in_auto_pump_off(|_| 1);
    // RTL reported before both the ON item's progress and its output
    f.handle_message(ms(5000), VEHICLE, &hb(COPTER_RTL, true));
    assert!(drain(&mut f).is_empty(), "nothing on yet: nothing sent");
    f.handle_message(ms(5200), VEHICLE, &servo(9, 1900));
    assert!(first_is_off(&mut f), "the late ON is switched off");
    assert!(events(&mut f).iter().any(|e| matches!(
        e,
        Event::PumpOffSent { reason: OffReason::LeftAuto { mode }, .. } if mode == "RTL"
    )));
}

#[test]
fn a_pilots_own_on_well_after_leaving_auto_is_left_alone() {
    let (mut f, _) = in_auto_pump_off(|m| m.points[0].off_seq + 1);
    f.handle_message(ms(300), VEHICLE, &hb(COPTER_LOITER, true));
    f.handle_message(ms(9000), VEHICLE, &servo(9, 1900));
    assert!(drain(&mut f).is_empty());
}

/// The variable-rate example (a servo pump with its flow curve: a level
/// item at each zone border inside the sprayed stretches) as one mission,
/// as ArduPilot holds it, its sandy ridge at `sandy_l_ha` when given: the
/// follower's view, the wire items, the problem and its coverage, the test
/// frame.
fn vr_mission(
    sandy_l_ha: Option<f64>,
) -> (
    FollowMission,
    Vec<MissionItem>,
    crate::scenario::model::Problem,
    crate::coverage::Coverage,
    crate::geodesy::LocalFrame,
) {
    let text = include_str!("../../missions/vr-field.json");
    let o = crate::scenario::Overrides {
        iterations: Some(30),
        ..crate::scenario::Overrides::default()
    };
    let mut p =
        crate::scenario::parse(text, crate::scenario::SourceKind::Json, &o).expect("vr-field");
    if let (Some(r), Some(a)) = (sandy_l_ha, p.area.as_mut()) {
        for z in a.rate_zones.iter_mut().filter(|z| z.id == "sandy-ridge") {
            z.rate_l_ha = r;
        }
    }
    let mut cov = crate::coverage::plan_area(&p).expect("coverage");
    crate::mission::rate::apply_figures(&p, &mut cov);
    let (m, wire, frame) = followed(&p, &cov);
    (m, wire, p, cov, frame)
}

/// A level item inside a sprayed stretch: the span, the strip waypoints
/// before and after it (indices in the span's strip), its PWM.
fn level_items(m: &FollowMission, wire: &[MissionItem]) -> Vec<(usize, usize, f32)> {
    let mut out = vec![];
    for (k, s) in m.spans.iter().enumerate() {
        for it in wire
            .iter()
            .filter(|it| s.on_seq < it.seq && it.seq < s.off_seq)
            .filter(|it| it.command == crate::mission::item::cmd::DO_SET_SERVO)
        {
            // the strip waypoint it follows, and the next one
            if let Some(j) = s.strip.iter().rposition(|(seq, _)| *seq < it.seq) {
                if j + 1 < s.strip.len() {
                    out.push((k, j, it.param2));
                }
            }
        }
    }
    out
}

/// With the pump on a stretch of a variable-rate mission, the output read
/// at any level the mission sets (a zone's, past its border) is the pump
/// on: the metres sprayed go on growing with the position, nothing is sent,
/// and disarming there still sends the pump OFF. At 22 L/ha the sandy
/// ridge's level (PWM 1264) lies nearer the OFF (1100) than the first
/// stretch's ON level (1600) does.
#[test]
fn a_level_change_inside_a_stretch_is_not_read_as_the_pump_off() {
    for sandy in [None, Some(22.0)] {
        level_changes_read_as_the_pump_on(sandy);
    }
}

fn level_changes_read_as_the_pump_on(sandy_l_ha: Option<f64>) {
    let (m, wire, _, _, frame) = vr_mission(sandy_l_ha);
    let levels = level_items(&m, &wire);
    assert!(
        levels.len() >= 4,
        "level items inside stretches: {levels:?}"
    );
    let mut pwms: Vec<f32> = levels.iter().map(|l| l.2).collect();
    pwms.sort_by(f32::total_cmp);
    pwms.dedup();
    assert!(
        pwms.len() >= 3,
        "the zones' and the area's levels: {pwms:?}"
    );
    for &(k, j, pwm) in &levels {
        let span = &m.spans[k];
        let (w, n) = (span.strip[j], span.strip[j + 1]);
        let len = crate::geom::dist(w.1, n.1);
        if len < 4.0 {
            continue;
        }
        let at = |d: f64| {
            let p = crate::geom::lerp(w.1, n.1, d / len);
            position(&frame, frame_pt(&m, &frame, p))
        };
        let mut f = Follower::new(m.clone(), cfg(), ms(0));
        settle_streams(&mut f, ms(0));
        f.handle_message(ms(100), VEHICLE, &hb(COPTER_AUTO, true));
        f.handle_message(ms(200), VEHICLE, &current(n.0));
        f.handle_message(ms(210), VEHICLE, &servo(9, pwm as u16));
        f.handle_message(ms(300), VEHICLE, &at(1.0));
        let first = f.area_sprayed_m().expect("spraying");
        f.handle_message(ms(400), VEHICLE, &at(3.0));
        let then = f.area_sprayed_m().expect("spraying");
        assert!(
            (then - first - 2.0).abs() < 0.1,
            "{sandy_l_ha:?} PWM {pwm}: {first} then {then} m (the level read as the pump off)"
        );
        assert!(f.status(ms(400)).pump_on, "PWM {pwm}");
        assert!(drain(&mut f).is_empty(), "PWM {pwm}: nothing sent");
        // disarmed there (a crash, the pilot's kill switch): the OFF goes out
        f.handle_message(ms(500), VEHICLE, &hb(COPTER_AUTO, false));
        assert!(first_is_off(&mut f), "PWM {pwm}: disarmed, the OFF sent");
    }
}

/// A sortie of a variable-rate mission interrupted inside a zone (the
/// pilot takes over past the zone's border) is recorded to where it was,
/// and the job planned again from that metre starts with the pump ON at
/// that zone's level.
#[test]
fn an_interrupted_sortie_inside_a_zone_is_recorded_there_and_resumes_at_its_level() {
    let (m, wire, p, cov, frame) = vr_mission(None);
    let a = p.area.as_ref().expect("area");
    let levels = level_items(&m, &wire);
    // a level item into a zone, on a strip side long enough to stop 4 m in
    let &(k, j, pwm) = levels
        .iter()
        .find(|(k, j, _)| {
            let s = &m.spans[*k];
            let (w, n) = (s.strip[*j].1, s.strip[*j + 1].1);
            let mid = frame_pt(&m, &frame, crate::geom::lerp(w, n, 0.5));
            crate::geom::dist(w, n) > 12.0 && crate::mission::rate::zone_at(a, mid).is_some()
        })
        .expect("a long side inside a zone");
    let span = &m.spans[k];
    let (w, n) = (span.strip[j], span.strip[j + 1]);
    let len = crate::geom::dist(w.1, n.1);
    let stop = crate::geom::lerp(w.1, n.1, 6.0 / len);
    let mut f = Follower::new(m.clone(), cfg(), ms(0));
    settle_streams(&mut f, ms(0));
    f.handle_message(ms(100), VEHICLE, &hb(COPTER_AUTO, true));
    f.handle_message(ms(200), VEHICLE, &current(n.0));
    f.handle_message(ms(210), VEHICLE, &servo(9, pwm as u16));
    f.handle_message(
        ms(300),
        VEHICLE,
        &position(&frame, frame_pt(&m, &frame, stop)),
    );
    f.handle_message(ms(400), VEHICLE, &hb(COPTER_LOITER, true));
    assert!(first_is_off(&mut f), "left AUTO spraying: the OFF");
    let cum: f64 = span.strip[..=j]
        .windows(2)
        .map(|x| crate::geom::dist(x[0].1, x[1].1))
        .sum();
    let recorded = f.area_sprayed_m().expect("recorded");
    assert!(
        (recorded - (span.start_m + cum + 6.0)).abs() < 0.1,
        "{recorded} m, stopped at {} m",
        span.start_m + cum + 6.0
    );
    let ev = area_events(&mut f);
    assert!(
        ev.last().is_some_and(|e| (e - recorded).abs() < 1e-9),
        "{ev:?}"
    );
    // the rest of the job from there: its first pump ON at the zone's level
    let zone = crate::mission::rate::zone_at(a, frame_pt(&m, &frame, stop));
    let want = crate::mission::rate::level_of(&p, &cov, zone).expect("a level");
    assert_eq!(want, pwm, "the level item sets the zone's level");
    let text = include_str!("../../missions/vr-field.json");
    let rest = crate::report::plan_area_from(
        p.clone(),
        None,
        text,
        crate::scenario::SourceKind::Json,
        recorded,
        1,
    )
    .expect("the rest plans");
    let crate::report::AreaRest::Planned(rest) = rest else {
        panic!("something is left");
    };
    let model = crate::mission::pump::PumpModel::of_vehicle(&p.vehicle);
    let on = rest.built[0]
        .set
        .mission
        .iter()
        .find(|it| model.effect(it) == crate::mission::pump::PumpEffect::On)
        .expect("a pump ON");
    assert_eq!(on.param2, want, "resumed at the zone's level");
}
