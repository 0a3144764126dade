//! The engine on simulated time: a checklist of what it must do.

#![allow(deprecated)] // legacy MISSION_REQUEST is part of what is tested

use super::engine::*;
use super::items::{from_vehicle, to_wire};
use super::sim::{Dir, Faults, Harness, SimVehicle, VehicleConfig};
use super::verify::compare;
use crate::mission::{MissionItem, MissionType};
use mavlink::dialects::ardupilotmega::{
    MavMessage, MavMissionResult, MavMissionType, MISSION_ACK_DATA, MISSION_COUNT_DATA,
    MISSION_ITEM_INT_DATA, MISSION_REQUEST_DATA, MISSION_REQUEST_INT_DATA,
};
use mavlink::Message;
use proptest::prelude::*;
use std::time::Duration;

const VEHICLE: Peer = Peer {
    system: 1,
    component: 1,
};

fn ms(v: u64) -> Duration {
    Duration::from_millis(v)
}

fn wp(seq: u16) -> MissionItem {
    MissionItem {
        seq,
        x: 473_977_420 + i32::from(seq) * 100,
        y: 85_455_940 + i32::from(seq) * 37,
        z: 10.0 + f32::from(seq % 7),
        ..MissionItem::new(3, 16)
    }
}

/// A spraying-like mission: home, then waypoints with a servo on/off every few rows.
fn mission(n: u16) -> Vec<MissionItem> {
    (0..n)
        .map(|i| {
            let mut it = wp(i);
            if i % 5 == 4 {
                it.command = 183;
                it.param1 = 9.0;
                it.param2 = if i % 10 == 4 { 1900.0 } else { 1100.0 };
            }
            it
        })
        .collect()
}

fn cfg() -> Config {
    Config::default()
}

fn upload(n: u16, c: Config) -> Transfer {
    let t = Transfer::new(
        Operation::Upload(MissionType::Mission, mission(n)),
        c,
        Duration::ZERO,
    );
    t.unwrap_or_else(|e| panic!("{e}"))
}

fn drain(t: &mut Transfer) -> Vec<MavMessage> {
    std::iter::from_fn(|| t.poll_transmit()).collect()
}

fn req(seq: u16) -> MavMessage {
    MavMessage::MISSION_REQUEST_INT(MISSION_REQUEST_INT_DATA {
        seq,
        target_system: 255,
        target_component: 190,
        mission_type: MavMissionType::MAV_MISSION_TYPE_MISSION,
    })
}

fn legacy_req(seq: u16) -> MavMessage {
    MavMessage::MISSION_REQUEST(MISSION_REQUEST_DATA {
        seq,
        target_system: 255,
        target_component: 190,
        mission_type: MavMissionType::MAV_MISSION_TYPE_MISSION,
    })
}

fn ack(r: MavMissionResult) -> MavMessage {
    MavMessage::MISSION_ACK(MISSION_ACK_DATA {
        target_system: 255,
        target_component: 190,
        mavtype: r,
        mission_type: MavMissionType::MAV_MISSION_TYPE_MISSION,
        opaque_id: 0,
    })
}

fn item_seqs(msgs: &[MavMessage]) -> Vec<u16> {
    msgs.iter()
        .filter_map(|m| match m {
            MavMessage::MISSION_ITEM_INT(d) => Some(d.seq),
            _ => None,
        })
        .collect()
}

fn counts(msgs: &[MavMessage]) -> usize {
    msgs.iter()
        .filter(|m| matches!(m, MavMessage::MISSION_COUNT(_)))
        .count()
}

fn err_text(t: &Transfer) -> String {
    match t.outcome() {
        Some(Err(e)) => e.to_string(),
        other => format!("not a failure: {other:?}"),
    }
}

#[test]
fn resends_count_until_first_request() {
    let mut t = upload(3, cfg());
    assert_eq!(counts(&drain(&mut t)), 1);
    t.handle_timeout(ms(100));
    assert!(drain(&mut t).is_empty(), "re-sent before the timeout");
    t.handle_timeout(ms(250));
    assert_eq!(counts(&drain(&mut t)), 1);
    t.handle_timeout(ms(500));
    assert_eq!(counts(&drain(&mut t)), 1);
    t.handle_message(ms(510), VEHICLE, &req(0));
    let out = drain(&mut t);
    assert_eq!((counts(&out), item_seqs(&out)), (0, vec![0]));
    for step in 1..20u64 {
        t.handle_timeout(ms(510 + step * 250));
        assert_eq!(
            counts(&drain(&mut t)),
            0,
            "COUNT re-sent after the first request"
        );
    }
}

#[test]
fn gives_up_after_n_retries() {
    let mut c = cfg();
    c.timing.retries = 3;
    let mut t = upload(3, c);
    let mut sent = counts(&drain(&mut t));
    let mut now = Duration::ZERO;
    while let Some(d) = t.poll_timeout() {
        now = d;
        t.handle_timeout(now);
        sent += counts(&drain(&mut t));
        assert!(now < Duration::from_secs(5), "did not give up");
    }
    assert_eq!(sent, 3);
    assert_eq!(
        err_text(&t),
        "upload mission: vehicle did not answer MISSION_COUNT after 3 tries"
    );
    assert_eq!(now, ms(750));
}

#[test]
fn gives_up_when_the_vehicle_goes_quiet_mid_transfer() {
    let mut c = cfg();
    c.timing.retries = 4;
    let mut t = upload(10, c);
    drain(&mut t);
    t.handle_message(ms(5), VEHICLE, &req(0));
    t.handle_message(ms(10), VEHICLE, &req(1));
    let mut now = ms(10);
    for _ in 0..1000 {
        let Some(d) = t.poll_timeout() else { break };
        now = d;
        t.handle_timeout(now);
        drain(&mut t);
    }
    assert_eq!(
        err_text(&t),
        "upload mission: vehicle stopped answering at item 1 of 10 (no progress for 1000 ms)"
    );
    assert!(now >= ms(1010) && now < ms(1300), "gave up at {now:?}");
}

#[test]
fn answers_legacy_request() {
    let mut t = upload(3, cfg());
    drain(&mut t);
    t.handle_message(ms(5), VEHICLE, &legacy_req(0));
    t.handle_message(ms(6), VEHICLE, &legacy_req(1));
    assert_eq!(item_seqs(&drain(&mut t)), vec![0, 1]);
}

#[test]
fn ignores_duplicate_request() {
    let mut t = upload(3, cfg());
    drain(&mut t);
    for (at, seq) in [(5, 0), (6, 0), (7, 1), (8, 1), (9, 0), (10, 2), (11, 2)] {
        t.handle_message(ms(at), VEHICLE, &req(seq));
    }
    // Each request answered with the item asked for; nothing skipped, nothing failed.
    assert_eq!(item_seqs(&drain(&mut t)), vec![0, 0, 1, 1, 0, 2, 2]);
    assert!(t.outcome().is_none());
    t.handle_message(
        ms(12),
        VEHICLE,
        &ack(MavMissionResult::MAV_MISSION_ACCEPTED),
    );
    let items = match t.outcome() {
        Some(Ok(s)) => s.items.clone(),
        other => panic!("{other:?}"),
    };
    assert_eq!(items, mission(3));
}

#[test]
fn ack_arrives_too_early() {
    let mut t = upload(5, cfg());
    drain(&mut t);
    // A stale ACCEPTED before any request belongs to an earlier transfer: ignored.
    t.handle_message(ms(1), VEHICLE, &ack(MavMissionResult::MAV_MISSION_ACCEPTED));
    assert!(t.outcome().is_none());
    t.handle_message(ms(5), VEHICLE, &req(0));
    t.handle_message(ms(6), VEHICLE, &req(1));
    t.handle_message(ms(7), VEHICLE, &ack(MavMissionResult::MAV_MISSION_ACCEPTED));
    assert_eq!(
        err_text(&t),
        "upload mission: vehicle accepted after requesting only 2 of 5 items"
    );
}

#[test]
fn does_not_crash_on_random_messages() {
    let mut t = upload(3, cfg());
    drain(&mut t);
    let stranger = Peer {
        system: 42,
        component: 1,
    };
    for id in 0..13_000u32 {
        if let Some(m) = MavMessage::default_message_from_id(id) {
            // Anything from another system, and any non-mission message from the vehicle.
            t.handle_message(ms(1), stranger, &m);
            if !m.message_name().starts_with("MISSION") {
                t.handle_message(ms(1), VEHICLE, &m);
            }
        }
    }
    assert!(t.outcome().is_none());
    assert!(drain(&mut t).is_empty());
    for seq in 0..3 {
        t.handle_message(ms(2), VEHICLE, &req(seq));
    }
    t.handle_message(ms(3), VEHICLE, &ack(MavMissionResult::MAV_MISSION_ACCEPTED));
    assert!(matches!(t.outcome(), Some(Ok(_))));
}

#[test]
fn can_be_cancelled() {
    let mut t = upload(5, cfg());
    drain(&mut t);
    t.handle_message(ms(5), VEHICLE, &req(0));
    drain(&mut t);
    t.cancel(ms(6));
    let out = drain(&mut t);
    assert!(matches!(
        out.as_slice(),
        [MavMessage::MISSION_ACK(a)] if a.mavtype == MavMissionResult::MAV_MISSION_OPERATION_CANCELLED
    ));
    assert_eq!(err_text(&t), "upload mission: cancelled");
    assert_eq!(t.poll_timeout(), None);
    // Nothing more happens after the end.
    t.handle_message(ms(7), VEHICLE, &req(1));
    assert!(drain(&mut t).is_empty());
}

#[test]
fn invalid_sequence_mid_transfer_is_harmless() {
    let mut t = upload(3, cfg());
    drain(&mut t);
    t.handle_message(ms(5), VEHICLE, &req(0));
    t.handle_message(
        ms(6),
        VEHICLE,
        &ack(MavMissionResult::MAV_MISSION_INVALID_SEQUENCE),
    );
    t.handle_message(ms(7), VEHICLE, &req(1));
    t.handle_message(ms(8), VEHICLE, &req(2));
    t.handle_message(ms(9), VEHICLE, &ack(MavMissionResult::MAV_MISSION_ACCEPTED));
    assert!(matches!(t.outcome(), Some(Ok(_))), "{:?}", t.outcome());
}

#[test]
fn error_ack_names_item_and_result() {
    let mut t = upload(6, cfg());
    drain(&mut t);
    for seq in 0..5 {
        t.handle_message(ms(5), VEHICLE, &req(seq));
    }
    t.handle_message(
        ms(6),
        VEHICLE,
        &ack(MavMissionResult::MAV_MISSION_UNSUPPORTED),
    );
    assert_eq!(
        err_text(&t),
        "upload mission: vehicle rejected item 4 (command 183): MAV_MISSION_UNSUPPORTED (command not supported)"
    );
}

#[test]
fn count_refused_names_the_count_and_result() {
    let mut t = upload(6, cfg());
    drain(&mut t);
    t.handle_message(ms(5), VEHICLE, &ack(MavMissionResult::MAV_MISSION_NO_SPACE));
    assert_eq!(
        err_text(&t),
        "upload mission: vehicle refused 6 items: MAV_MISSION_NO_SPACE (more items than the vehicle can store)"
    );
}

#[test]
fn messages_for_another_mission_type_or_gcs_are_ignored() {
    let mut t = upload(2, cfg());
    drain(&mut t);
    let mut r = MISSION_REQUEST_INT_DATA {
        seq: 0,
        target_system: 255,
        target_component: 190,
        mission_type: MavMissionType::MAV_MISSION_TYPE_FENCE,
    };
    t.handle_message(ms(1), VEHICLE, &MavMessage::MISSION_REQUEST_INT(r.clone()));
    r.mission_type = MavMissionType::MAV_MISSION_TYPE_MISSION;
    r.target_system = 7;
    t.handle_message(ms(1), VEHICLE, &MavMessage::MISSION_REQUEST_INT(r));
    assert!(item_seqs(&drain(&mut t)).is_empty());
}

#[test]
fn mavlink1_refuses_fence_before_sending() {
    let mut c = cfg();
    c.mavlink1 = true;
    let e = Transfer::new(
        Operation::Upload(MissionType::Fence, mission(3)),
        c,
        Duration::ZERO,
    );
    assert_eq!(
        e.map(|_| ()).map_err(|e| e.to_string()),
        Err("fence: mavlink 1 carries only missions; use mavlink 2 for fence and rally".into())
    );
}

#[test]
fn command_outside_the_dialect_is_refused_naming_the_item() {
    let mut items = mission(3);
    if let Some(i) = items.get_mut(2) {
        i.command = 64_000;
    }
    let e = Transfer::new(
        Operation::Upload(MissionType::Mission, items),
        cfg(),
        Duration::ZERO,
    );
    assert_eq!(
        e.map(|_| ()).map_err(|e| e.to_string()),
        Err("mission item 2: command 64000 frame 3 is not in the mavlink ardupilotmega dialect (common and ardupilot commands)".into())
    );
}

#[test]
fn eager_resend_sends_last_requested_and_next_items() {
    let mut t = upload(10, cfg());
    drain(&mut t);
    t.handle_message(ms(10), VEHICLE, &req(0)); // round trip 10 ms
    t.handle_message(ms(20), VEHICLE, &req(1));
    assert_eq!(item_seqs(&drain(&mut t)), vec![0, 1]);
    let first = t.poll_timeout().unwrap_or_default();
    assert!(
        first > ms(20) && first <= ms(60),
        "eager deadline {first:?}"
    );
    t.handle_timeout(first);
    assert_eq!(item_seqs(&drain(&mut t)), vec![1, 2]);
    let second = t.poll_timeout().unwrap_or_default();
    t.handle_timeout(second);
    assert_eq!(item_seqs(&drain(&mut t)), vec![1, 2, 3]);
    assert!(second - first > first - ms(20), "the wait does not grow");
}

#[test]
fn ardupilot_boot_no_space_is_waited_out() {
    let mut t = upload(3, cfg());
    drain(&mut t);
    let hb = MavMessage::HEARTBEAT(mavlink::dialects::ardupilotmega::HEARTBEAT_DATA {
        system_status: mavlink::dialects::ardupilotmega::MavState::MAV_STATE_BOOT,
        ..Default::default()
    });
    t.handle_message(ms(1), VEHICLE, &hb);
    t.handle_message(ms(2), VEHICLE, &ack(MavMissionResult::MAV_MISSION_NO_SPACE));
    assert!(t.outcome().is_none());
    let again = t.poll_timeout().unwrap_or_default();
    assert_eq!(again, ms(1002));
    t.handle_timeout(again);
    assert_eq!(counts(&drain(&mut t)), 1);
}

#[test]
fn download_requests_one_at_a_time() {
    let mut t = Transfer::new(
        Operation::Download(MissionType::Mission),
        cfg(),
        Duration::ZERO,
    )
    .unwrap_or_else(|e| panic!("{e}"));
    assert!(matches!(
        drain(&mut t).as_slice(),
        [MavMessage::MISSION_REQUEST_LIST(_)]
    ));
    let count = MavMessage::MISSION_COUNT(MISSION_COUNT_DATA {
        count: 3,
        target_system: 255,
        target_component: 190,
        mission_type: MavMissionType::MAV_MISSION_TYPE_MISSION,
        opaque_id: 0,
    });
    t.handle_message(ms(4), VEHICLE, &count);
    let requested = |msgs: Vec<MavMessage>| -> Vec<u16> {
        msgs.iter()
            .filter_map(|m| match m {
                MavMessage::MISSION_REQUEST_INT(r) => Some(r.seq),
                _ => None,
            })
            .collect()
    };
    assert_eq!(requested(drain(&mut t)), vec![0]);
    // Re-requested on timeout, never the next one before the item came.
    for _ in 0..3 {
        let d = t.poll_timeout().unwrap_or_default();
        t.handle_timeout(d);
        assert_eq!(requested(drain(&mut t)), vec![0]);
    }
    for seq in 0..3u16 {
        let w = super::wire::item_to_wire(&wp(seq), seq, MissionType::Mission, (255, 190));
        let w: MISSION_ITEM_INT_DATA = w.unwrap_or_default();
        t.handle_message(ms(100), VEHICLE, &MavMessage::MISSION_ITEM_INT(w));
        let out = drain(&mut t);
        if seq < 2 {
            assert_eq!(requested(out), vec![seq + 1]);
        } else {
            assert!(
                matches!(out.as_slice(), [MavMessage::MISSION_ACK(a)] if a.mavtype == MavMissionResult::MAV_MISSION_ACCEPTED)
            );
        }
    }
    match t.outcome() {
        Some(Ok(s)) => assert_eq!(s.items, vec![wp(0), wp(1), wp(2)]),
        other => panic!("{other:?}"),
    }
}

/// Upload `file` through the simulated link, then read it back and verify.
fn round_trip(
    flavour: Flavour,
    file: &[MissionItem],
    faults: Faults,
    seed: u64,
    eager: bool,
) -> (Duration, Harness) {
    let mut h = Harness::new(SimVehicle::new(VehicleConfig::new(flavour)), faults, seed);
    let mut c = cfg();
    c.flavour = flavour;
    if !eager {
        // Like MAVProxy: answer requests; on a second of silence re-send COUNT or the last item.
        c.timing.eager = false;
        c.timing.timeout = Duration::from_secs(1);
        c.timing.retries = 60;
    }
    let wire = to_wire(flavour, MissionType::Mission, file);
    let mut up = Transfer::new(
        Operation::Upload(MissionType::Mission, wire.clone()),
        c,
        h.now(),
    )
    .unwrap_or_else(|e| panic!("{e}"));
    assert!(
        h.run(&mut up, Duration::from_secs(900)),
        "upload did not end"
    );
    let upload_time = match up.outcome() {
        Some(Ok(s)) => s.elapsed,
        other => panic!("upload failed: {other:?}"),
    };
    let mut c = cfg();
    c.flavour = flavour;
    let mut down = Transfer::new(Operation::Download(MissionType::Mission), c, h.now())
        .unwrap_or_else(|e| panic!("{e}"));
    assert!(
        h.run(&mut down, Duration::from_secs(120)),
        "download did not end"
    );
    let held = match down.take_outcome() {
        Some(Ok(s)) => s.items,
        other => panic!("download failed: {other:?}"),
    };
    assert_eq!(compare(flavour, MissionType::Mission, &wire, &held), Ok(()));
    if flavour == Flavour::Px4 {
        let rows = from_vehicle(flavour, MissionType::Mission, &held, file.first());
        assert_eq!(compare(flavour, MissionType::Mission, file, &rows), Ok(()));
    }
    (upload_time, h)
}

fn lossy() -> Faults {
    Faults {
        loss_up: 0.2,
        loss_down: 0.2,
        duplicate: 0.1,
        delay: Duration::from_micros(300),
        jitter: Duration::from_micros(200),
    }
}

#[test]
fn px4_upload_skips_home() {
    let file: Vec<MissionItem> = (0..6).map(wp).collect();
    let (_, h) = round_trip(Flavour::Px4, &file, Faults::default(), 1, true);
    let stored = h.vehicle.stored(MissionType::Mission);
    assert_eq!(stored.len(), 5);
    assert_eq!(stored.first().map(|s| s.x), file.get(1).map(|f| f.x));
}

/// A PX4 spraying mission with the actuator pump: home, waypoint, pump on
/// (actuator 1 = 1, actuators 2-6 unchanged), loiter, pump off, RTL.
fn px4_actuator_mission() -> Vec<MissionItem> {
    use crate::mission::pump::INT_UNSET;
    let act = |v: f32| MissionItem {
        param1: v,
        param2: f32::NAN,
        param3: f32::NAN,
        param4: f32::NAN,
        x: INT_UNSET,
        y: INT_UNSET,
        ..MissionItem::new(2, 187)
    };
    let loiter = MissionItem {
        command: 19,
        param1: 2.0,
        param4: f32::NAN,
        ..wp(2)
    };
    let mut m = vec![
        wp(0),
        wp(1),
        act(1.0),
        loiter,
        act(-1.0),
        MissionItem::new(2, 20),
    ];
    for (i, it) in m.iter_mut().enumerate() {
        it.seq = i as u16;
    }
    m
}

#[test]
fn px4_actuator_items_go_as_float_mission_item_with_nan_and_verify() {
    let file = px4_actuator_mission();
    for faults in [Faults::default(), lossy()] {
        let (_, h) = round_trip(Flavour::Px4, &file, faults, 5, true);
        let mut floats = 0;
        for (_, _, m) in &h.trace {
            match m {
                MavMessage::MISSION_ITEM(d) => {
                    floats += 1;
                    assert_eq!(d.command as u32, 187, "{d:?}");
                    assert!(d.x.is_nan() && d.y.is_nan() && d.param2.is_nan(), "{d:?}");
                }
                MavMessage::MISSION_ITEM_INT(d) if d.target_system == 1 => {
                    assert_ne!(
                        d.command as u32, 187,
                        "an actuator item went as MISSION_ITEM_INT"
                    )
                }
                _ => {}
            }
        }
        assert!(floats >= 2, "{floats} float items");
        // PX4 read back the unset actuators 5/6 as INT32_MIN, and that verified.
        let back: Vec<MissionItem> = h
            .trace
            .iter()
            .filter_map(|(_, _, m)| match m {
                MavMessage::MISSION_ITEM_INT(d)
                    if d.target_system == 255 && d.command as u32 == 187 =>
                {
                    Some(crate::link::wire::item_from_wire(d))
                }
                _ => None,
            })
            .collect();
        assert!(!back.is_empty() && back.iter().all(|b| b.x == i32::MIN && b.y == i32::MIN));
    }
}

#[test]
fn a_late_upload_ack_during_the_read_back_is_ignored() {
    let mut c = cfg();
    c.flavour = Flavour::Px4;
    let mut t = Transfer::new(Operation::Download(MissionType::Mission), c, Duration::ZERO)
        .unwrap_or_else(|e| panic!("{e}"));
    drain(&mut t);
    let count = MavMessage::MISSION_COUNT(MISSION_COUNT_DATA {
        count: 2,
        target_system: 255,
        target_component: 190,
        mission_type: MavMissionType::MAV_MISSION_TYPE_MISSION,
        opaque_id: 0,
    });
    t.handle_message(ms(1), VEHICLE, &count);
    drain(&mut t);
    t.handle_message(ms(2), VEHICLE, &ack(MavMissionResult::MAV_MISSION_ACCEPTED));
    assert!(t.outcome().is_none(), "{:?}", t.outcome());
    for seq in 0..2 {
        let item = crate::link::wire::item_to_wire(&wp(seq), seq, MissionType::Mission, (255, 190));
        let item = item.unwrap_or_else(|| panic!("wire"));
        t.handle_message(
            ms(3 + u64::from(seq)),
            VEHICLE,
            &MavMessage::MISSION_ITEM_INT(item),
        );
    }
    assert!(
        matches!(t.outcome(), Some(Ok(s)) if s.items.len() == 2),
        "{:?}",
        t.outcome()
    );
}

#[test]
fn ardupilot_gets_every_item_as_mission_item_int() {
    let file = mission(12);
    let (_, h) = round_trip(Flavour::ArduPilot, &file, Faults::default(), 5, true);
    assert!(!h
        .trace
        .iter()
        .any(|(_, _, m)| matches!(m, MavMessage::MISSION_ITEM(_))));
}

#[test]
fn lossy_link_completes() {
    for flavour in [Flavour::ArduPilot, Flavour::Px4] {
        let n = if flavour == Flavour::Px4 { 300 } else { 500 };
        let file: Vec<MissionItem> = (0..n).map(wp).collect();
        for seed in 1..4 {
            round_trip(flavour, &file, lossy(), seed, true);
        }
    }
}

#[test]
fn lossless_500_items_well_under_a_second() {
    let file = mission(500);
    let faults = Faults {
        delay: Duration::from_micros(200),
        ..Faults::default()
    };
    let (t, _) = round_trip(Flavour::ArduPilot, &file, faults, 1, true);
    assert!(t < ms(500), "500 items took {t:?}");
}

#[test]
fn eager_upload_is_over_3x_faster_than_a_waiting_uploader_on_a_lossy_link() {
    let file = mission(500);
    for seed in [7, 8] {
        let (fast, _) = round_trip(Flavour::ArduPilot, &file, lossy(), seed, true);
        let (slow, _) = round_trip(Flavour::ArduPilot, &file, lossy(), seed, false);
        assert!(slow > fast * 3, "eager {fast:?}, waiting {slow:?}");
    }
}

#[test]
fn rejected_servo_on_px4_names_the_item() {
    let file = mission(12);
    let mut h = Harness::new(
        SimVehicle::new(VehicleConfig::new(Flavour::Px4)),
        Faults::default(),
        3,
    );
    let wire = to_wire(Flavour::Px4, MissionType::Mission, &file);
    let mut up = Transfer::new(
        Operation::Upload(MissionType::Mission, wire),
        cfg(),
        h.now(),
    )
    .unwrap_or_else(|e| panic!("{e}"));
    assert!(h.run(&mut up, Duration::from_secs(60)));
    assert_eq!(
        err_text(&up),
        "upload mission: vehicle rejected item 3 (command 183): MAV_MISSION_UNSUPPORTED (command not supported)"
    );
}

#[test]
fn booting_ardupilot_is_waited_for() {
    let mut vc = VehicleConfig::new(Flavour::ArduPilot);
    vc.boot_until = Duration::from_millis(2500);
    let mut h = Harness::new(SimVehicle::new(vc), Faults::default(), 3);
    let mut c = cfg();
    c.flavour = Flavour::ArduPilot;
    c.booting = true;
    let mut up = Transfer::new(
        Operation::Upload(MissionType::Mission, mission(5)),
        c,
        h.now(),
    )
    .unwrap_or_else(|e| panic!("{e}"));
    assert!(h.run(&mut up, Duration::from_secs(60)));
    assert!(matches!(up.outcome(), Some(Ok(_))), "{:?}", up.outcome());
    assert!(h.now() >= ms(2500));
}

#[test]
fn corrupted_item_is_caught_by_the_read_back() {
    let mut vc = VehicleConfig::new(Flavour::ArduPilot);
    vc.corrupt = Some(7);
    let mut h = Harness::new(SimVehicle::new(vc), lossy(), 4);
    let file = mission(20);
    let mut up = Transfer::new(
        Operation::Upload(MissionType::Mission, file.clone()),
        cfg(),
        h.now(),
    )
    .unwrap_or_else(|e| panic!("{e}"));
    assert!(h.run(&mut up, Duration::from_secs(60)));
    let mut down = Transfer::new(Operation::Download(MissionType::Mission), cfg(), h.now())
        .unwrap_or_else(|e| panic!("{e}"));
    assert!(h.run(&mut down, Duration::from_secs(60)));
    let held = match down.take_outcome() {
        Some(Ok(s)) => s.items,
        other => panic!("{other:?}"),
    };
    let e =
        compare(Flavour::ArduPilot, MissionType::Mission, &file, &held).map_err(|e| e.to_string());
    assert_eq!(
        e,
        Err(format!(
            "verify mission: item 7 (command 16) y is {} on the vehicle, {} was sent",
            wp(7).y + 1000,
            wp(7).y
        ))
    );
}

#[test]
fn clear_and_empty_download() {
    let mut h = Harness::new(
        SimVehicle::new(VehicleConfig::new(Flavour::Px4)),
        lossy(),
        9,
    );
    for t in [MissionType::Mission, MissionType::Fence, MissionType::Rally] {
        let mut clear =
            Transfer::new(Operation::Clear(t), cfg(), h.now()).unwrap_or_else(|e| panic!("{e}"));
        assert!(h.run(&mut clear, Duration::from_secs(30)));
        assert!(
            matches!(clear.outcome(), Some(Ok(_))),
            "{:?}",
            clear.outcome()
        );
        let mut down =
            Transfer::new(Operation::Download(t), cfg(), h.now()).unwrap_or_else(|e| panic!("{e}"));
        assert!(h.run(&mut down, Duration::from_secs(30)));
        assert!(
            matches!(down.outcome(), Some(Ok(s)) if s.items.is_empty()),
            "{:?}",
            down.outcome()
        );
    }
}

#[test]
fn fence_and_rally_round_trip() {
    let fence: Vec<MissionItem> = (0..4)
        .map(|i| MissionItem {
            command: 5001,
            frame: 5,
            param1: 4.0,
            ..wp(i)
        })
        .collect();
    let mut h = Harness::new(
        SimVehicle::new(VehicleConfig::new(Flavour::ArduPilot)),
        lossy(),
        5,
    );
    let mut up = Transfer::new(
        Operation::Upload(MissionType::Fence, fence.clone()),
        cfg(),
        h.now(),
    )
    .unwrap_or_else(|e| panic!("{e}"));
    assert!(h.run(&mut up, Duration::from_secs(30)));
    assert!(matches!(up.outcome(), Some(Ok(_))));
    assert_eq!(h.vehicle.stored(MissionType::Fence).len(), 4);
    assert!(
        h.vehicle.stored(MissionType::Mission).len() == 1,
        "the mission was touched"
    );
}

/// One input to the engine in the property test.
#[derive(Clone, Debug)]
enum Event {
    Request(u16, bool),
    Ack(u8),
    Count(u16),
    Item(u16),
    Timeout,
    Wait(u16),
}

fn event() -> impl Strategy<Value = Event> {
    prop_oneof![
        (0u16..12, any::<bool>()).prop_map(|(s, l)| Event::Request(s, l)),
        (0u8..16).prop_map(Event::Ack),
        (0u16..12).prop_map(Event::Count),
        (0u16..12).prop_map(Event::Item),
        Just(Event::Timeout),
        (0u16..2000).prop_map(Event::Wait),
    ]
}

fn to_result(v: u8) -> MavMissionResult {
    num_traits::FromPrimitive::from_u8(v).unwrap_or(MavMissionResult::MAV_MISSION_ERROR)
}

proptest! {
    #[test]
    fn any_input_ends_in_done_or_a_clear_failure(
        kind in 0u8..3,
        n in 0u16..8,
        events in proptest::collection::vec(event(), 0..80),
    ) {
        let mut c = cfg();
        c.timing.retries = 5;
        let op = match kind {
            0 => Operation::Upload(MissionType::Mission, mission(n)),
            1 => Operation::Download(MissionType::Mission),
            _ => Operation::Clear(MissionType::Mission),
        };
        let mut t = Transfer::new(op, c, Duration::ZERO).map_err(|e| TestCaseError::fail(e.to_string()))?;
        let mut now = Duration::ZERO;
        for e in events {
            let msg = match e {
                Event::Request(s, false) => Some(req(s)),
                Event::Request(s, true) => Some(legacy_req(s)),
                Event::Ack(r) => Some(ack(to_result(r))),
                Event::Count(k) => Some(MavMessage::MISSION_COUNT(MISSION_COUNT_DATA {
                    count: k, target_system: 255, target_component: 190,
                    mission_type: MavMissionType::MAV_MISSION_TYPE_MISSION, opaque_id: 0 })),
                Event::Item(s) => super::wire::item_to_wire(&wp(s), s, MissionType::Mission, (255, 190))
                    .map(MavMessage::MISSION_ITEM_INT),
                Event::Timeout => {
                    if let Some(d) = t.poll_timeout() { now = now.max(d); t.handle_timeout(now); }
                    None
                }
                Event::Wait(m) => { now += Duration::from_millis(u64::from(m)); t.handle_timeout(now); None }
            };
            if let Some(m) = msg { t.handle_message(now, VEHICLE, &m); }
            drain(&mut t);
            if t.outcome().is_none() { prop_assert!(t.poll_timeout().is_some(), "waiting on nothing"); }
        }
        // From here on the vehicle is silent: the engine must end by itself, soon.
        let limit = now + c.timing.timeout * (c.timing.retries + 2) + c.timing.boot_wait;
        let mut steps = 0;
        while let Some(d) = t.poll_timeout() {
            prop_assert!(d <= limit, "deadline {d:?} beyond {limit:?}");
            now = now.max(d);
            t.handle_timeout(now);
            drain(&mut t);
            steps += 1;
            prop_assert!(steps < 10_000, "no end");
        }
        match t.outcome() {
            Some(Ok(_)) => {}
            Some(Err(e)) => {
                let text = e.to_string();
                prop_assert!(!text.is_empty() && !text.contains('\n') && !text.ends_with('.'));
            }
            None => prop_assert!(false, "no outcome and no deadline"),
        }
    }
}

#[test]
fn lost_final_ack_ends_unacknowledged_after_the_vehicle_stays_quiet() {
    let mut c = cfg();
    c.flavour = Flavour::ArduPilot;
    let mut t = upload(3, c);
    drain(&mut t);
    for seq in 0..3 {
        t.handle_message(ms(10 + u64::from(seq)), VEHICLE, &req(seq));
    }
    drain(&mut t);
    let mut now = ms(12);
    while let Some(d) = t.poll_timeout() {
        now = d;
        t.handle_timeout(now);
        // The last item is re-sent (a PX4 would repeat its ack), nothing beyond it.
        assert!(item_seqs(&drain(&mut t)).iter().all(|s| *s == 2));
    }
    match t.outcome() {
        Some(Ok(s)) => assert!(!s.acknowledged),
        other => panic!("{other:?}"),
    }
    assert!(now >= ms(1512) && now < ms(2000), "ended at {now:?}");
}

#[test]
fn download_gives_up_when_the_list_request_is_never_answered() {
    let mut c = cfg();
    c.timing.retries = 4;
    let mut t = Transfer::new(Operation::Download(MissionType::Rally), c, Duration::ZERO)
        .unwrap_or_else(|e| panic!("{e}"));
    let mut lists = 0;
    loop {
        lists += drain(&mut t)
            .iter()
            .filter(|m| matches!(m, MavMessage::MISSION_REQUEST_LIST(_)))
            .count();
        let Some(d) = t.poll_timeout() else { break };
        t.handle_timeout(d);
    }
    assert_eq!(lists, 4);
    assert_eq!(
        err_text(&t),
        "download rally: vehicle did not answer MISSION_REQUEST_LIST after 4 tries"
    );
}

#[test]
fn current_2_or_3_never_goes_out_as_a_guided_request() {
    let mut items = mission(3);
    if let Some(i) = items.get_mut(1) {
        i.current = 2;
    }
    if let Some(i) = items.get_mut(2) {
        i.current = 3;
    }
    let mut t = Transfer::new(
        Operation::Upload(MissionType::Mission, items),
        cfg(),
        Duration::ZERO,
    )
    .unwrap_or_else(|e| panic!("{e}"));
    drain(&mut t);
    for seq in 0..3 {
        t.handle_message(ms(1), VEHICLE, &req(seq));
    }
    let current: Vec<u8> = drain(&mut t)
        .iter()
        .filter_map(|m| match m {
            MavMessage::MISSION_ITEM_INT(d) => Some(d.current),
            _ => None,
        })
        .collect();
    assert_eq!(current, vec![0, 0, 0]);
}

#[test]
fn ardupilot_only_commands_such_as_do_sprayer_go_on_the_wire() {
    let mut items = mission(3);
    if let Some(i) = items.get_mut(2) {
        i.command = 216;
        i.frame = 2;
        i.param1 = 1.0;
    }
    let mut t = Transfer::new(
        Operation::Upload(MissionType::Mission, items),
        cfg(),
        Duration::ZERO,
    )
    .unwrap_or_else(|e| panic!("{e}"));
    drain(&mut t);
    t.handle_message(ms(1), VEHICLE, &req(2));
    let sent = drain(&mut t);
    assert!(
        matches!(sent.as_slice(), [MavMessage::MISSION_ITEM_INT(d)] if d.command as u32 == 216 && d.param1 == 1.0),
        "{sent:?}"
    );
}

#[test]
fn lost_last_request_and_lost_ack_still_end_once_everything_went_out() {
    let mut c = cfg();
    c.flavour = Flavour::ArduPilot;
    let mut t = upload(4, c);
    drain(&mut t);
    for seq in 0..3 {
        t.handle_message(ms(10), VEHICLE, &req(seq));
    }
    // The request for 3 is lost; the eager round sends 3 unasked; the vehicle
    // stores it and its ACCEPTED is lost: silence.
    let mut sent = Vec::new();
    while let Some(d) = t.poll_timeout() {
        t.handle_timeout(d);
        sent.extend(item_seqs(&drain(&mut t)));
        assert!(d < Duration::from_secs(3), "still waiting at {d:?}");
    }
    assert!(sent.contains(&3));
    assert!(
        matches!(t.outcome(), Some(Ok(s)) if !s.acknowledged),
        "{:?}",
        t.outcome()
    );
}

#[test]
fn error_ack_for_a_stray_item_after_the_vehicle_finished_is_not_a_rejection() {
    let mut t = upload(3, cfg());
    drain(&mut t);
    for seq in 0..3 {
        t.handle_message(ms(10), VEHICLE, &req(seq));
    }
    // ACCEPTED lost; the eager re-send of item 2 reaches an idle vehicle.
    t.handle_message(ms(60), VEHICLE, &ack(MavMissionResult::MAV_MISSION_ERROR));
    assert!(
        matches!(t.outcome(), Some(Ok(s)) if !s.acknowledged),
        "{:?}",
        t.outcome()
    );
    // Before every item went out, the same ack is a rejection.
    let mut t = upload(3, cfg());
    drain(&mut t);
    t.handle_message(ms(10), VEHICLE, &req(0));
    t.handle_message(ms(11), VEHICLE, &ack(MavMissionResult::MAV_MISSION_ERROR));
    assert!(matches!(
        t.outcome(),
        Some(Err(TransferError::Rejected { seq: 0, .. }))
    ));
}

fn download_of(count: u16) -> Transfer {
    let mut t = Transfer::new(
        Operation::Download(MissionType::Mission),
        cfg(),
        Duration::ZERO,
    )
    .unwrap_or_else(|e| panic!("{e}"));
    drain(&mut t);
    let msg = MavMessage::MISSION_COUNT(MISSION_COUNT_DATA {
        count,
        target_system: 255,
        target_component: 190,
        mission_type: MavMissionType::MAV_MISSION_TYPE_MISSION,
        opaque_id: 0,
    });
    t.handle_message(ms(4), VEHICLE, &msg);
    drain(&mut t);
    t
}

#[test]
fn stray_error_ack_during_download_is_asked_again_not_fatal() {
    // A late re-sent upload item makes PX4 answer MAV_MISSION_ERROR ("busy")
    // in the middle of the read-back; it goes on serving the download.
    let mut t = download_of(2);
    t.handle_message(ms(10), VEHICLE, &ack(MavMissionResult::MAV_MISSION_ERROR));
    assert!(
        t.outcome().is_none(),
        "one stray error ack ended the download"
    );
    let again: Vec<u16> = drain(&mut t)
        .iter()
        .filter_map(|m| match m {
            MavMessage::MISSION_REQUEST_INT(r) => Some(r.seq),
            _ => None,
        })
        .collect();
    assert_eq!(again, vec![0], "the current item is asked for again");
    for seq in 0..2u16 {
        let w = super::wire::item_to_wire(&wp(seq), seq, MissionType::Mission, (255, 190));
        t.handle_message(
            ms(20),
            VEHICLE,
            &MavMessage::MISSION_ITEM_INT(w.unwrap_or_default()),
        );
    }
    assert!(matches!(t.outcome(), Some(Ok(s)) if s.items == vec![wp(0), wp(1)]));
}

#[test]
fn repeated_error_acks_during_download_end_it_with_the_result() {
    let mut t = download_of(5);
    for i in 0..4u64 {
        t.handle_message(
            ms(10 + i),
            VEHICLE,
            &ack(MavMissionResult::MAV_MISSION_ERROR),
        );
        drain(&mut t);
    }
    match t.outcome() {
        Some(Err(e)) => assert!(e.to_string().contains("MAV_MISSION_ERROR"), "{e}"),
        other => panic!("a vehicle that keeps refusing must end the download: {other:?}"),
    }
}

/// A link that reorders: each message is late by up to several round trips.
fn reordering() -> Faults {
    Faults {
        loss_up: 0.1,
        loss_down: 0.1,
        duplicate: 0.1,
        delay: Duration::from_millis(2),
        jitter: Duration::from_millis(40),
    }
}

#[test]
fn px4_download_restarts_after_a_reordered_request_aborts_it() {
    // PX4 ends a download with MAV_MISSION_ERROR when a request is neither
    // the expected item nor the one before ("Req. WP was unexpected") and
    // then ignores requests ("No active transfer"): a late copy of an old
    // request on a reordering link does that. The read-back must start
    // again with MISSION_REQUEST_LIST, not ask on until it gives up.
    let file: Vec<MissionItem> = (0..40).map(wp).collect();
    let mut aborted = 0;
    for seed in 0..40 {
        let (_, h) = round_trip(Flavour::Px4, &file, reordering(), seed, true);
        let errors = h
            .trace
            .iter()
            .filter(|(_, d, m)| {
                *d == Dir::ToGcs
                    && matches!(m, MavMessage::MISSION_ACK(a) if a.mavtype == MavMissionResult::MAV_MISSION_ERROR)
            })
            .count();
        if errors > 0 {
            aborted += 1;
        }
    }
    assert!(aborted > 0, "no seed made the vehicle abort a download");
}

#[test]
fn px4_read_back_on_a_reordering_link_always_verifies() {
    // Reordering alone (no loss): each message late by up to 50 ms, ten
    // times the round trip, so many requests are overtaken. Every read-back
    // must end verified, whatever the seed (round_trip fails otherwise), and
    // some must have needed a restart.
    let faults = Faults {
        loss_up: 0.0,
        loss_down: 0.0,
        duplicate: 0.0,
        delay: Duration::from_millis(1),
        jitter: Duration::from_millis(50),
    };
    let file: Vec<MissionItem> = (0..24).map(wp).collect();
    let mut aborted = 0;
    for seed in 100..300 {
        let (_, h) = round_trip(Flavour::Px4, &file, faults, seed, true);
        let errors = h
            .trace
            .iter()
            .filter(|(_, d, m)| {
                *d == Dir::ToGcs
                    && matches!(m, MavMessage::MISSION_ACK(a) if a.mavtype == MavMissionResult::MAV_MISSION_ERROR)
            })
            .count();
        aborted += usize::from(errors > 0);
    }
    assert!(aborted > 0, "no seed made the vehicle abort a download");
}

fn counts_sent(msgs: &[MavMessage]) -> usize {
    msgs.iter()
        .filter(|m| matches!(m, MavMessage::MISSION_COUNT(_)))
        .count()
}

/// Runs `t` on simulated time from `now` until it ends or `until` passes,
/// answering each MISSION_COUNT it sends again with `answer` (a vehicle
/// still busy); the time it stopped at and how many counts it sent.
fn answer_counts(
    t: &mut Transfer,
    mut now: Duration,
    until: Duration,
    answer: MavMissionResult,
) -> (Duration, usize) {
    let mut asked = 0;
    while t.outcome().is_none() && now < until {
        now = t.poll_timeout().expect("a deadline while waiting");
        t.handle_timeout(now);
        let sent = counts_sent(&drain(t));
        asked += sent;
        if sent > 0 {
            t.handle_message(now, VEHICLE, &ack(answer));
        }
    }
    (now, asked)
}

#[test]
fn a_busy_px4_is_asked_again_until_it_takes_the_upload() {
    let mut c = cfg();
    c.flavour = Flavour::Px4;
    let mut t = upload(3, c);
    assert_eq!(counts_sent(&drain(&mut t)), 1);
    // "WPM: IGN MISSION_COUNT: Busy": a download whose final ack was lost
    t.handle_message(ms(20), VEHICLE, &ack(MavMissionResult::MAV_MISSION_ERROR));
    assert!(t.outcome().is_none(), "busy is not a refusal");
    let (_, asked) = answer_counts(
        &mut t,
        ms(20),
        ms(4500),
        MavMissionResult::MAV_MISSION_ERROR,
    );
    assert!(asked >= 3, "asked again about once a second: {asked}");
    // PX4 dropped the stale download: the next count is taken
    let now = t.poll_timeout().expect("a deadline");
    t.handle_timeout(now);
    drain(&mut t);
    for seq in 0..3 {
        t.handle_message(now + ms(10), VEHICLE, &req(seq));
    }
    t.handle_message(
        now + ms(20),
        VEHICLE,
        &ack(MavMissionResult::MAV_MISSION_ACCEPTED),
    );
    assert!(matches!(t.outcome(), Some(Ok(_))), "{:?}", t.outcome());
}

#[test]
fn a_px4_busy_for_good_is_named_after_the_wait() {
    let mut c = cfg();
    c.flavour = Flavour::Px4;
    let mut t = upload(3, c);
    drain(&mut t);
    t.handle_message(ms(20), VEHICLE, &ack(MavMissionResult::MAV_MISSION_ERROR));
    let (now, _) = answer_counts(
        &mut t,
        ms(20),
        ms(60_000),
        MavMissionResult::MAV_MISSION_ERROR,
    );
    assert_eq!(
        err_text(&t),
        "upload mission: vehicle refused 3 items: MAV_MISSION_ERROR (vehicle busy with another transfer)"
    );
    assert!(now >= ms(9000) && now <= ms(10_500), "{now:?}");
}

#[test]
fn an_ardupilot_denied_for_someone_elses_request_does_not_end_the_upload() {
    let mut c = cfg();
    c.flavour = Flavour::ArduPilot;
    let mut t = upload(3, c);
    drain(&mut t);
    t.handle_message(ms(5), VEHICLE, &req(0));
    // a late download request of an earlier ground station, answered DENIED
    t.handle_message(ms(6), VEHICLE, &ack(MavMissionResult::MAV_MISSION_DENIED));
    assert!(t.outcome().is_none());
    t.handle_message(ms(7), VEHICLE, &req(1));
    t.handle_message(ms(8), VEHICLE, &req(2));
    t.handle_message(ms(9), VEHICLE, &ack(MavMissionResult::MAV_MISSION_ACCEPTED));
    assert!(matches!(t.outcome(), Some(Ok(_))), "{:?}", t.outcome());
}

#[test]
fn an_ardupilot_denied_just_after_the_count_waits_for_the_first_request() {
    let mut c = cfg();
    c.flavour = Flavour::ArduPilot;
    let mut t = upload(3, c);
    drain(&mut t);
    // DENIED for a late download request of an earlier ground station,
    // just after ArduPilot took this count
    t.handle_message(ms(4), VEHICLE, &ack(MavMissionResult::MAV_MISSION_DENIED));
    assert!(t.outcome().is_none());
    for seq in 0..3 {
        t.handle_message(ms(10 + u64::from(seq)), VEHICLE, &req(seq));
    }
    t.handle_message(
        ms(20),
        VEHICLE,
        &ack(MavMissionResult::MAV_MISSION_ACCEPTED),
    );
    assert!(matches!(t.outcome(), Some(Ok(_))), "{:?}", t.outcome());
}

#[test]
fn an_ardupilot_another_station_uploads_to_is_named_busy_after_the_wait() {
    let mut c = cfg();
    c.flavour = Flavour::ArduPilot;
    let mut t = upload(3, c);
    drain(&mut t);
    t.handle_message(ms(4), VEHICLE, &ack(MavMissionResult::MAV_MISSION_DENIED));
    answer_counts(
        &mut t,
        ms(4),
        ms(60_000),
        MavMissionResult::MAV_MISSION_DENIED,
    );
    assert_eq!(
        err_text(&t),
        "upload mission: vehicle refused 3 items: MAV_MISSION_DENIED (vehicle busy with another transfer)"
    );
}

#[test]
fn an_ardupilot_denied_followed_by_silence_ends_the_upload_naming_the_item() {
    let mut c = cfg();
    c.flavour = Flavour::ArduPilot;
    let mut t = upload(6, c);
    drain(&mut t);
    for seq in 0..5 {
        t.handle_message(ms(5), VEHICLE, &req(seq));
    }
    t.handle_message(ms(6), VEHICLE, &ack(MavMissionResult::MAV_MISSION_DENIED));
    let mut now = ms(6);
    while t.outcome().is_none() && now < ms(60_000) {
        now = t.poll_timeout().expect("a deadline");
        t.handle_timeout(now);
        drain(&mut t);
    }
    assert_eq!(
        err_text(&t),
        "upload mission: vehicle rejected item 4 (command 183): MAV_MISSION_DENIED (not accepting mission commands)"
    );
    assert!(now >= ms(1500) && now <= ms(2500), "{now:?}");
}
