//! Replays what `sprayplan watch` recorded (`--tlog`) through the follower,
//! with no sockets and no clock: the vehicle's messages go in at their
//! recorded times, and the follower must send the same messages at the same
//! times and reach the same end.
//!
//! `sitl_tests/transcripts/watch_rtl_ardupilot.tlog`: three-point servo
//! sortie (`missionlib.spray_mission("servo", 3)`), the mock autopilot with
//! `--personality ardupilot --fly --speedup 5 --link2-udp 127.0.0.1:0
//! --interrupt-at 9 --interrupt-after 1 --loss-up 0.15 --loss-down 0.15
//! --seed 3`; the pilot armed and started AUTO on the second link, `watch
//! --connect <first link> --json --tlog ...` recorded. The vehicle switched
//! to RTL one second into point 2's dwell.

use mavlink::dialects::ardupilotmega::{MavCmd, MavMessage};
use sprayplan::link::engine::{Flavour, Peer};
use sprayplan::link::follow::{
    Event, FollowConfig, FollowMission, Follower, OffReason, PointState,
};
use sprayplan::link::wire::{item_from_wire, parse_frame};
use sprayplan::mission::MissionItem;
use std::collections::BTreeMap;
use std::time::Duration;

const GCS: Peer = Peer {
    system: 255,
    component: 190,
};
const VEHICLE: Peer = Peer {
    system: 1,
    component: 1,
};

/// How late the driver may wake for a due timer.
const SLACK: Duration = Duration::from_millis(5);

fn read_tlog(path: &str) -> Vec<(Duration, Peer, MavMessage)> {
    let bytes = std::fs::read(path).unwrap_or_else(|e| panic!("{path}: {e}"));
    let mut out = Vec::new();
    let mut rest = bytes.as_slice();
    let mut first = None;
    while rest.len() > 8 {
        let (ts, frame) = rest.split_at(8);
        let ts = u64::from_be_bytes(ts.try_into().expect("8 bytes"));
        let (f, len) = parse_frame(frame)
            .unwrap_or_else(|| panic!("{path}: no frame at byte {}", bytes.len() - frame.len()));
        let base = *first.get_or_insert(ts);
        out.push((
            Duration::from_micros(ts - base),
            Peer {
                system: f.system,
                component: f.component,
            },
            f.msg,
        ));
        rest = &frame[len..];
    }
    out
}

fn is_stream_request(m: &MavMessage) -> bool {
    matches!(m, MavMessage::COMMAND_LONG(c) if c.command == MavCmd::MAV_CMD_SET_MESSAGE_INTERVAL)
}

#[test]
fn watch_transcript_replays_exactly() {
    let records = read_tlog("sitl_tests/transcripts/watch_rtl_ardupilot.tlog");
    // the mission as the vehicle sent it during the read-back
    let mut items: BTreeMap<u16, MissionItem> = BTreeMap::new();
    let start = records
        .iter()
        .position(|(_, from, m)| *from == GCS && is_stream_request(m))
        .expect("the follower's first stream request");
    for (_, from, m) in &records[..start] {
        if let (true, MavMessage::MISSION_ITEM_INT(d)) = (*from == VEHICLE, m) {
            items.insert(d.seq, item_from_wire(d));
        }
    }
    let items: Vec<MissionItem> = items.into_values().collect();
    assert_eq!(items.len(), 16, "home and 15 items");
    let mission = FollowMission::from_items(&items, None).expect("spray points");
    assert_eq!(mission.points.len(), 3);
    let cfg = FollowConfig {
        own: GCS,
        target: VEHICLE,
        flavour: Flavour::ArduPilot,
        ..FollowConfig::default()
    };
    let t0 = records[start].0;
    let mut f = Follower::new(mission, cfg, t0);
    let mut sent: Vec<(Duration, MavMessage)> = Vec::new();
    let mut events: Vec<Event> = Vec::new();
    let mut expected: Vec<(Duration, MavMessage)> = Vec::new();
    let collect = |f: &mut Follower, t, sent: &mut Vec<_>, events: &mut Vec<_>| {
        while let Some(m) = f.poll_transmit() {
            sent.push((t, m));
        }
        while let Some(e) = f.poll_event() {
            events.push(e);
        }
    };
    collect(&mut f, t0, &mut sent, &mut events);
    // when the driver fired a timer, the time it handed over is that of the
    // message it sent then (tokio wakes a little after the deadline)
    let out_times: Vec<Duration> = records[start..]
        .iter()
        .filter(|(_, from, m)| *from == GCS && !matches!(m, MavMessage::HEARTBEAT(_)))
        .map(|(t, _, _)| *t)
        .collect();
    for (t, from, m) in &records[start..] {
        if *from == GCS {
            if matches!(m, MavMessage::HEARTBEAT(_)) {
                continue; // the driver's own 1 Hz heartbeat
            }
            expected.push((*t, m.clone()));
            // a timer fired here: the driver hands its real time to the follower
            if f.poll_timeout().is_some_and(|d| d <= *t) {
                f.handle_timeout(*t);
                collect(&mut f, *t, &mut sent, &mut events);
            }
            continue;
        }
        // A timer due before this message fired before it, at the time of
        // what it sent; one due within the driver's wake-up slack may have
        // lost the race to the message (tokio's select picks either).
        while let Some(d) = f.poll_timeout().filter(|d| *d + SLACK < *t) {
            let fired = out_times
                .iter()
                .copied()
                .find(|o| *o >= d && o <= t)
                .unwrap_or(d);
            f.handle_timeout(fired);
            collect(&mut f, fired, &mut sent, &mut events);
        }
        f.handle_message(*t, *from, m);
        collect(&mut f, *t, &mut sent, &mut events);
    }
    assert_eq!(sent.len(), expected.len(), "as many messages as recorded");
    for ((ts, ms), (te, me)) in sent.iter().zip(&expected) {
        assert_eq!((ts, ms), (te, me));
    }
    // the end the watcher reported
    let done: Vec<&str> = events
        .iter()
        .filter_map(|e| match e {
            Event::PointDone { id, .. } => Some(id.as_str()),
            _ => None,
        })
        .collect();
    assert_eq!(done, ["#1"]);
    let cut = events.iter().find_map(|e| match e {
        Event::PointCutShort { id, t, .. } => Some((id.clone(), *t)),
        _ => None,
    });
    let off = events.iter().find_map(|e| match e {
        Event::PumpOffSent {
            t,
            reason: OffReason::LeftAuto { mode },
            attempt: 1,
        } => Some((*t, mode.clone())),
        _ => None,
    });
    let (cut_id, cut_t) = cut.expect("point 2 cut short");
    let (off_t, mode) = off.expect("an OFF when the vehicle left AUTO");
    assert_eq!((cut_id.as_str(), mode.as_str()), ("#2", "RTL"));
    assert_eq!(off_t, cut_t, "the OFF goes out with the mode change");
    assert!(events
        .iter()
        .any(|e| matches!(e, Event::PumpOffConfirmed { .. })));
    assert!(f.is_finished());
    assert_eq!(
        f.point_states(),
        [PointState::Done, PointState::CutShort, PointState::NotDone]
    );
}
