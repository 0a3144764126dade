//! Replays recorded mission exchanges (`sitl_tests/transcripts/*.tlog`)
//! through the protocol engine, with no sockets and no clock: the vehicle's
//! messages go in at their recorded times, and the engine must send the
//! same messages, in the same order, and reach the same end.
//!
//! The transcripts are recorded on the ground-station side by `sprayplan
//! --tlog`, whose timestamps are the exact (whole-µs) times the driver handed
//! to the engine, so a replay is exact even for a lossy link. To re-record
//! one (from the crate root, with the mock autopilot of `sitl_tests/`):
//!
//! ```text
//! cargo build
//! python3 sitl_tests/mock_autopilot.py --udp 127.0.0.1:0 --personality px4 \
//!     --loss-up 0.2 --loss-down 0.2 --dup 0.1 --seed 3 --exit-after 30 &
//! # the mock prints {"url": "udpout:127.0.0.1:PORT", ...}
//! target/debug/sprayplan upload sitl_tests/transcripts/plain20.waypoints \
//!     --connect udpout:127.0.0.1:PORT --tlog sitl_tests/transcripts/lossy_px4.tlog
//! ```
//!
//! The other transcripts: `clean_ardupilot` (spray20, `--personality
//! ardupilot`), `lossy_ardupilot` (spray20, ardupilot, loss 0.2 / 0.2, dup
//! 0.1, seed 5), `booting_ardupilot` (spray20, ardupilot, `--boot-s 2.5`),
//! `unsupported_px4` (spray20, `--personality px4`: PX4 refuses
//! DO_SET_SERVO), `corrupt_ardupilot` (spray20, `--personality ardupilot
//! --corrupt-item 5`: the read-back catches it), `reorder_abort_px4`
//! (plain20, `--personality px4 --reorder 0.2 --jitter-ms 10 --seed 4`: PX4
//! ends the read-back on a late request and it starts again). Update `CASES` with the line
//! `sprayplan` printed if a re-recorded end differs.
//!
//! `real_px4_sih` and `real_arducopter` are exchanges with real firmware
//! (`sprayplan upload --tlog` against PX4 main 02e73e3b6f SIH and ArduPilot
//! Copter 4.7.0-dev 90700977c5), with the `.waypoints` that was sent; they
//! cannot be re-recorded here.

#![allow(deprecated)] // the legacy MISSION_ITEM is what sprayplan sends PX4 for actuator items

use mavlink::dialects::ardupilotmega::{MavAutopilot, MavMessage, MavState};
use mavlink::{MavlinkVersion, Message};
use sprayplan::formats::{read_mission, MissionFormat};
use sprayplan::link::engine::{
    Config, Flavour, Operation, Peer, Summary, Timing, Transfer, TransferError,
};
use sprayplan::link::{items, verify};
use sprayplan::mission::{MissionItem, MissionSet, MissionType};
use std::collections::VecDeque;
use std::path::{Path, PathBuf};
use std::time::Duration;

/// How late the driver may fire a due timer (tokio's timer has millisecond
/// granularity, and the recording machine may be busy).
const SLACK: Duration = Duration::from_millis(25);

const GCS: Peer = Peer {
    system: 255,
    component: 190,
};

struct Record {
    at: Duration,
    from: Peer,
    v1: bool,
    msg: MavMessage,
}

fn dir() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("sitl_tests/transcripts")
}

/// Parses a tlog: 8-byte big-endian µs timestamp, then one raw MAVLink frame.
fn read_tlog(path: &Path) -> Vec<Record> {
    let bytes = std::fs::read(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    let mut out = Vec::new();
    let mut rest = bytes.as_slice();
    let mut first: Option<u64> = None;
    while rest.len() > 8 {
        let (ts, frame) = rest.split_at(8);
        let ts = u64::from_be_bytes(ts.try_into().unwrap_or([0; 8]));
        let (version, len, header) = match frame {
            [0xFE, len, ..] => (MavlinkVersion::V1, usize::from(*len) + 8, 6),
            [0xFD, len, flags, ..] => {
                let sig = if flags & 1 == 1 { 13 } else { 0 };
                (MavlinkVersion::V2, usize::from(*len) + 12 + sig, 10)
            }
            _ => panic!(
                "{}: not a frame at byte {}",
                path.display(),
                bytes.len() - rest.len()
            ),
        };
        let frame = frame
            .get(..len)
            .unwrap_or_else(|| panic!("{}: truncated", path.display()));
        let payload_len = usize::from(frame[1]);
        let (sys, comp, id) = if version == MavlinkVersion::V1 {
            (frame[3], frame[4], u32::from(frame[5]))
        } else {
            (
                frame[5],
                frame[6],
                u32::from_le_bytes([frame[7], frame[8], frame[9], 0]),
            )
        };
        let payload = &frame[header..header + payload_len];
        let base = *first.get_or_insert(ts);
        if let Ok(msg) = MavMessage::parse(version, id, payload) {
            out.push(Record {
                at: Duration::from_micros(ts - base),
                from: Peer {
                    system: sys,
                    component: comp,
                },
                v1: version == MavlinkVersion::V1,
                msg,
            });
        }
        rest = &rest[8 + len..];
    }
    out
}

fn load(file: &str) -> MissionSet {
    let path = dir().join(file);
    let text = std::fs::read_to_string(&path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    let format = MissionFormat::from_path(&path).unwrap_or_else(|| panic!("{file}: format"));
    read_mission(&text, format).unwrap_or_else(|e| panic!("{file}: {e}"))
}

fn of_type(set: &MissionSet, t: MissionType) -> &[MissionItem] {
    match t {
        MissionType::Mission => &set.mission,
        MissionType::Fence => &set.fence,
        MissionType::Rally => &set.rally,
    }
}

fn mission_type(wire: u8) -> MissionType {
    match wire {
        1 => MissionType::Fence,
        2 => MissionType::Rally,
        _ => MissionType::Mission,
    }
}

/// What one transfer ended with.
#[derive(Debug)]
enum End {
    Done(Summary),
    Failed(TransferError),
}

/// Whether the engine's `sent` stands for the recorded `recorded`: the same
/// message, or (with `float_items`) the float `MISSION_ITEM` sprayplan now
/// sends where the recording, made before, has a `MISSION_ITEM_INT` carrying
/// the same item (NaN x/y there as the "unset" INT32_MAX).
fn same_message(sent: &MavMessage, recorded: &MavMessage, float_items: bool) -> bool {
    if format!("{sent:?}") == format!("{recorded:?}") {
        return true;
    }
    match (sent, recorded) {
        (MavMessage::MISSION_ITEM(f), MavMessage::MISSION_ITEM_INT(i)) if float_items => {
            let a = sprayplan::link::wire::item_from_legacy(f);
            let b = sprayplan::link::wire::item_from_wire(i);
            format!("{a:?}") == format!("{b:?}")
                && (f.target_system, f.target_component, f.mission_type)
                    == (i.target_system, i.target_component, i.mission_type)
        }
        _ => false,
    }
}

/// Feeds `records` to fresh engines, one per transfer the ground station
/// started, checking each message the engine sends against the recording.
fn replay(records: &[Record], set: &MissionSet, timing: Timing) -> Vec<End> {
    replay_with(records, set, timing, false).0
}

/// [`replay`]; with `float_items` a recorded `MISSION_ITEM_INT` may be
/// answered by the same item as a float `MISSION_ITEM` (counted in the second value).
fn replay_with(
    records: &[Record],
    set: &MissionSet,
    timing: Timing,
    float_items: bool,
) -> (Vec<End>, usize) {
    let mut floats = 0;
    let vehicle_hb = records.iter().find_map(|r| match &r.msg {
        MavMessage::HEARTBEAT(hb) if r.from != GCS => Some((r, hb.clone())),
        _ => None,
    });
    let (hb_rec, hb) =
        vehicle_hb.unwrap_or_else(|| panic!("no vehicle heartbeat in the transcript"));
    let flavour = match hb.autopilot {
        MavAutopilot::MAV_AUTOPILOT_ARDUPILOTMEGA => Flavour::ArduPilot,
        MavAutopilot::MAV_AUTOPILOT_PX4 => Flavour::Px4,
        _ => Flavour::Generic,
    };
    let cfg = Config {
        own: GCS,
        target: hb_rec.from,
        flavour,
        timing,
        mavlink1: hb_rec.v1,
        booting: hb.system_status == MavState::MAV_STATE_BOOT,
    };
    let mut ends = Vec::new();
    let mut engine: Option<Transfer> = None;
    let mut produced: VecDeque<MavMessage> = VecDeque::new();
    for (i, r) in records.iter().enumerate() {
        let from_gcs = r.from == GCS;
        if from_gcs
            && matches!(
                r.msg,
                MavMessage::HEARTBEAT(_) | MavMessage::PARAM_REQUEST_READ(_)
            )
        {
            continue; // the driver's heartbeat task and parameter reads, not the engine
        }
        if from_gcs {
            if produced.is_empty() {
                if let Some(e) = engine.as_mut() {
                    // Sent on a timer: the engine must be due at the recorded time.
                    let due = e.poll_timeout();
                    assert!(
                        due.is_some_and(|d| d <= r.at && r.at <= d + SLACK),
                        "record {i}: engine not due ({due:?}) at {:?} for {}",
                        r.at,
                        r.msg.message_name()
                    );
                    e.handle_timeout(r.at);
                    produced.extend(std::iter::from_fn(|| e.poll_transmit()));
                }
            }
            end_if_done(&mut engine, &mut ends, &produced);
            if engine.is_none() && produced.is_empty() {
                let op = match &r.msg {
                    MavMessage::MISSION_COUNT(c) => {
                        let t = mission_type(c.mission_type as u8);
                        Operation::Upload(t, items::to_wire(flavour, t, of_type(set, t)))
                    }
                    MavMessage::MISSION_REQUEST_LIST(l) => {
                        Operation::Download(mission_type(l.mission_type as u8))
                    }
                    MavMessage::MISSION_CLEAR_ALL(c) => {
                        Operation::Clear(mission_type(c.mission_type as u8))
                    }
                    other => panic!("record {i}: {} starts no transfer", other.message_name()),
                };
                let mut e = Transfer::new(op, cfg, r.at).unwrap_or_else(|e| panic!("{e}"));
                produced.extend(std::iter::from_fn(|| e.poll_transmit()));
                engine = Some(e);
            }
            let sent = produced.pop_front().unwrap_or_else(|| {
                panic!(
                    "record {i}: the engine sent nothing, the recording has {}",
                    r.msg.message_name()
                )
            });
            if float_items && matches!(sent, MavMessage::MISSION_ITEM(_)) {
                floats += 1;
            }
            assert!(
                same_message(&sent, &r.msg, float_items),
                "record {i} at {:?}: the engine sent {sent:?}, the recording has {:?}",
                r.at,
                r.msg
            );
        } else if let Some(e) = engine.as_mut() {
            // The driver sends all the engine gives before it reads again, and a
            // timer overdue by more than the slack would have fired before this.
            assert!(
                produced.is_empty(),
                "record {i}: {} unsent messages before a vehicle message",
                produced.len()
            );
            let due = e.poll_timeout();
            assert!(
                due.is_none_or(|d| r.at <= d + SLACK),
                "record {i}: the engine was due at {due:?}, long before {:?}, and nothing was recorded",
                r.at
            );
            e.handle_message(r.at, r.from, &r.msg);
            produced.extend(std::iter::from_fn(|| e.poll_transmit()));
        }
        end_if_done(&mut engine, &mut ends, &produced);
    }
    assert!(
        produced.is_empty(),
        "the engine sent {} more messages than recorded",
        produced.len()
    );
    if let Some(mut e) = engine.take() {
        // The recording ends here: the vehicle is silent; the engine must end by itself.
        for _ in 0..10_000 {
            let Some(d) = e.poll_timeout() else { break };
            e.handle_timeout(d);
            let extra: Vec<_> = std::iter::from_fn(|| e.poll_transmit()).collect();
            assert!(
                extra.is_empty() || e.outcome().is_some(),
                "unrecorded sends after the end: {extra:?}"
            );
        }
        end_if_done(&mut Some(e), &mut ends, &produced);
    }
    (ends, floats)
}

fn end_if_done(
    engine: &mut Option<Transfer>,
    ends: &mut Vec<End>,
    produced: &VecDeque<MavMessage>,
) {
    if !produced.is_empty() {
        return;
    }
    if let Some(outcome) = engine.as_mut().and_then(Transfer::take_outcome) {
        ends.push(match outcome {
            Ok(s) => End::Done(s),
            Err(e) => End::Failed(e),
        });
        *engine = None;
    }
}

/// The end the CLI reported when the transcript was recorded: `None` for
/// "verified", else its error line (after `error: `).
fn cli_end(flavour_of: &[Record], set: &MissionSet, ends: &[End]) -> Option<String> {
    let flavour = flavour_of
        .iter()
        .find_map(|r| match &r.msg {
            MavMessage::HEARTBEAT(hb) if r.from != GCS => Some(hb.autopilot),
            _ => None,
        })
        .map_or(Flavour::Generic, |a| match a {
            MavAutopilot::MAV_AUTOPILOT_ARDUPILOTMEGA => Flavour::ArduPilot,
            MavAutopilot::MAV_AUTOPILOT_PX4 => Flavour::Px4,
            _ => Flavour::Generic,
        });
    let mut sent: Option<(MissionType, Vec<MissionItem>)> = None;
    for end in ends {
        match end {
            End::Failed(e) => return Some(e.to_string()),
            End::Done(s) => match s.kind {
                sprayplan::link::engine::Kind::Upload => {
                    sent = Some((s.mission_type, s.items.clone()))
                }
                sprayplan::link::engine::Kind::Download => {
                    if let Some((t, wire)) = sent.take() {
                        if let Err(m) = verify::compare(flavour, t, &wire, &s.items) {
                            return Some(m.to_string());
                        }
                        // (printed: NaN params are not == themselves)
                        assert_eq!(
                            format!("{wire:?}"),
                            format!("{:?}", items::to_wire(flavour, t, of_type(set, t)))
                        );
                    }
                }
                sprayplan::link::engine::Kind::Clear => {}
            },
        }
    }
    None
}

fn check(tlog: &str, mission: &str, expected: Option<&str>) {
    let records = read_tlog(&dir().join(tlog));
    let set = load(mission);
    let ends = replay(&records, &set, Timing::default());
    assert!(!ends.is_empty(), "{tlog}: no transfer replayed");
    assert_eq!(
        cli_end(&records, &set, &ends).as_deref(),
        expected,
        "{tlog}"
    );
}

#[test]
fn clean_ardupilot_upload_replays_and_verifies() {
    check("clean_ardupilot.tlog", "spray20.waypoints", None);
}

#[test]
fn lossy_px4_upload_replays_message_for_message() {
    check("lossy_px4.tlog", "plain20.waypoints", None);
}

#[test]
fn px4_refusing_a_servo_item_replays_to_the_same_error() {
    check(
        "unsupported_px4.tlog",
        "spray20.waypoints",
        Some("upload mission: vehicle rejected item 3 (command 183): MAV_MISSION_UNSUPPORTED (command not supported)"),
    );
}

#[test]
fn corrupted_item_replays_to_the_same_verify_failure() {
    check(
        "corrupt_ardupilot.tlog",
        "spray20.waypoints",
        Some(
            "verify mission: item 5 (command 16) x is 473982520 on the vehicle, 473982420 was sent",
        ),
    );
}

#[test]
fn a_changed_engine_would_be_caught() {
    // Replaying a PX4 transcript against the ArduPilot flavour of the file
    // (row 0 kept) must not pass: the first item differs.
    let records = read_tlog(&dir().join("lossy_px4.tlog"));
    let mut set = load("plain20.waypoints");
    set.mission.retain(|m| m.seq != 1);
    let r = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
        replay(&records, &set, Timing::default())
    }));
    assert!(
        r.is_err(),
        "a different mission replayed without a difference"
    );
}

#[test]
fn lossy_ardupilot_upload_with_eager_sends_replays() {
    check("lossy_ardupilot.tlog", "spray20.waypoints", None);
}

#[test]
fn booting_ardupilot_no_space_is_waited_out_in_replay() {
    let records = read_tlog(&dir().join("booting_ardupilot.tlog"));
    let no_space = records.iter().any(|r| {
        matches!(&r.msg, MavMessage::MISSION_ACK(a)
            if a.mavtype == mavlink::dialects::ardupilotmega::MavMissionResult::MAV_MISSION_NO_SPACE)
    });
    assert!(no_space, "the transcript holds no boot-time NO_SPACE");
    check("booting_ardupilot.tlog", "spray20.waypoints", None);
}

#[test]
fn a_later_or_less_eager_engine_would_be_caught() {
    // Re-sending later than recorded, or without the items sent ahead, must not replay cleanly.
    let records = read_tlog(&dir().join("lossy_ardupilot.tlog"));
    let set = load("spray20.waypoints");
    let later = Timing {
        min_gap: Duration::from_millis(60),
        ..Timing::default()
    };
    let waiting = Timing {
        eager: false,
        ..Timing::default()
    };
    for timing in [later, waiting] {
        let r = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
            replay(&records, &set, timing)
        }));
        assert!(r.is_err(), "{timing:?} replayed without a difference");
    }
}

/// A real PX4 (main 02e73e3b6f, 2026-03, SIH quadrotor) took the actuator
/// mission and read it back with its own normalisations (frames as `_INT`,
/// loiter param4 NaN as 0, unset actuators 5/6 as INT32_MIN). sprayplan
/// panicked in verify then; replayed now it verifies. The engine answers the
/// vehicle's requests for the `DO_SET_ACTUATOR` items with float
/// `MISSION_ITEM`s (NaN x/y), not the recorded `MISSION_ITEM_INT`s: the
/// replay accepts those where they carry the same item.
#[test]
fn real_px4_upload_replays_and_its_readback_verifies() {
    let records = read_tlog(&dir().join("real_px4_sih.tlog"));
    let set = load("real_px4_sih.waypoints");
    let (ends, floats) = replay_with(&records, &set, Timing::default(), true);
    let actuators = set.mission.iter().filter(|m| m.command == 187).count();
    assert_eq!((actuators, floats), (8, 8));
    assert!(
        matches!(ends.as_slice(), [End::Done(u), End::Done(d)]
            if u.acknowledged && d.items.len() == 21 && d.kind == sprayplan::link::engine::Kind::Download),
        "{ends:?}"
    );
    // What PX4 returned, against the file that was sent.
    if let Some(End::Done(d)) = ends.get(1) {
        let held = &d.items;
        assert!(held
            .iter()
            .filter(|h| h.command == 187)
            .all(|h| (h.x, h.y) == (i32::MIN, i32::MIN)));
        let wire = items::to_wire(Flavour::Px4, MissionType::Mission, &set.mission);
        assert_eq!(
            verify::compare(Flavour::Px4, MissionType::Mission, &wire, held),
            Ok(())
        );
        let rows = items::from_vehicle(
            Flavour::Px4,
            MissionType::Mission,
            held,
            set.mission.first(),
        );
        assert_eq!(
            verify::compare(Flavour::Px4, MissionType::Mission, &set.mission, &rows),
            Ok(())
        );
    }
    assert_eq!(cli_end(&records, &set, &ends), None);
}

#[test]
fn real_px4_readback_with_a_switched_pump_would_fail() {
    // The same read-back with one pump-off turned into pump-on must not verify.
    let records = read_tlog(&dir().join("real_px4_sih.tlog"));
    let set = load("real_px4_sih.waypoints");
    let (ends, _) = replay_with(&records, &set, Timing::default(), true);
    let Some(End::Done(d)) = ends.get(1) else {
        panic!("{ends:?}");
    };
    let mut held = d.items.clone();
    if let Some(h) = held
        .iter_mut()
        .find(|h| h.command == 187 && h.param1 == -1.0)
    {
        h.param1 = 1.0;
    }
    let wire = items::to_wire(Flavour::Px4, MissionType::Mission, &set.mission);
    let e = verify::compare(Flavour::Px4, MissionType::Mission, &wire, &held)
        .map_err(|e| e.to_string());
    assert_eq!(
        e,
        Err("verify mission: item 7 (command 187) param1 is 1 on the vehicle, -1 was sent".into())
    );
}

/// A real ArduPilot Copter (4.7.0-dev 90700977c5) asked with the legacy
/// MISSION_REQUEST, accepted, and read back its own normalisation (loiter
/// direction 0 as 1, DO items in frame 0): it still replays and verifies.
#[test]
fn real_arducopter_upload_replays_and_verifies() {
    check("real_arducopter.tlog", "real_arducopter.waypoints", None);
}

/// PX4 ended the read-back ("Req. WP was unexpected": a late copy of an old
/// request on a reordering link, MISSION_ACK ERROR) and then ignored
/// requests. The engine asks nothing more until the late copies have
/// arrived, starts again from MISSION_REQUEST_LIST, and the upload verifies.
#[test]
fn px4_download_ended_by_a_reordered_request_restarts_and_verifies() {
    let records = read_tlog(&dir().join("reorder_abort_px4.tlog"));
    let set = load("plain20.waypoints");
    let lists: Vec<Duration> = records
        .iter()
        .filter(|r| r.from == GCS && matches!(r.msg, MavMessage::MISSION_REQUEST_LIST(_)))
        .map(|r| r.at)
        .collect();
    let abort = records.iter().find_map(|r| match &r.msg {
        MavMessage::MISSION_ACK(a)
            if r.from != GCS
                && a.mavtype
                    == mavlink::dialects::ardupilotmega::MavMissionResult::MAV_MISSION_ERROR =>
        {
            Some(r.at)
        }
        _ => None,
    });
    let abort = abort.unwrap_or_else(|| panic!("the transcript holds no abort"));
    assert!(
        lists.len() >= 2 && lists[0] < abort && abort < lists[1],
        "no restart after the abort: lists at {lists:?}, abort at {abort:?}"
    );
    // nothing was asked between the abort and the restart
    let asked = records.iter().any(|r| {
        r.from == GCS
            && r.at > abort
            && r.at < lists[1]
            && matches!(r.msg, MavMessage::MISSION_REQUEST_INT(_))
    });
    assert!(
        !asked,
        "a request went out while late copies were on the way"
    );
    let ends = replay(&records, &set, Timing::default());
    assert!(
        matches!(ends.as_slice(), [End::Done(u), End::Done(d)]
            if u.restarts == 0 && d.restarts == 1 && d.items.len() == 19),
        "{ends:?}"
    );
    assert_eq!(cli_end(&records, &set, &ends), None);
}
