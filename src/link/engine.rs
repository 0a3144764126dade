//! The mission-transfer protocol engine: a state machine with no I/O and no
//! clock (quinn-proto's shape). Events and the current time go in
//! ([`Transfer::handle_message`], [`Transfer::handle_timeout`]); messages and
//! the next deadline come out ([`Transfer::poll_transmit`],
//! [`Transfer::poll_timeout`]). Time is a [`Duration`] since any origin the
//! caller picks; the engine only compares and adds times, so the same inputs at
//! the same times give the same outputs.
//!
//! Timing: the vehicle drives an upload and re-requests a lost item only on its
//! own timer (ArduPilot 1 s, PX4 250 ms). The engine measures the round trip
//! (`MISSION_COUNT` to first request, then each item to the next request) and,
//! when no new request comes within a few round trips, re-sends the last
//! requested item and sends the next ones unasked (a vehicle ignores an item
//! it did not ask for). It gives up after `timeout × retries` without progress.

#![allow(deprecated)] // the legacy MISSION_REQUEST and MISSION_ITEM are answered on purpose

use super::wire::{busy_words, mav_type, result_words, type_name, wire_item, WireItem};
use crate::mission::{MissionItem, MissionType};
use mavlink::dialects::ardupilotmega::{
    MavMessage, MavMissionResult, MavState, MISSION_ACK_DATA, MISSION_CLEAR_ALL_DATA,
    MISSION_COUNT_DATA, MISSION_REQUEST_INT_DATA, MISSION_REQUEST_LIST_DATA,
};
use std::collections::VecDeque;
use std::time::Duration;

/// Engine time: a duration since an origin the caller chooses.
pub type Time = Duration;

/// Which autopilot's habits to expect.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Flavour {
    ArduPilot,
    Px4,
    Generic,
}

/// A MAVLink system/component pair.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Peer {
    pub system: u8,
    pub component: u8,
}

/// Timeouts and retry budget.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Timing {
    /// Longest wait before re-sending (MISSION_COUNT, MISSION_REQUEST_LIST,
    /// CLEAR_ALL are re-sent at this interval; item re-sends use the measured
    /// round trip, never waiting longer than this).
    pub timeout: Duration,
    /// Re-sends of one message without an answer before giving up; the whole
    /// transfer gives up after `timeout × retries` without progress.
    pub retries: u32,
    /// Shortest wait before an eager re-send.
    pub min_gap: Duration,
    /// Send items ahead of the vehicle's requests when it goes quiet.
    pub eager: bool,
    /// How long to keep retrying while a booting vehicle answers NO_SPACE.
    pub boot_wait: Duration,
}

impl Default for Timing {
    fn default() -> Self {
        Timing {
            timeout: Duration::from_millis(250),
            retries: 20,
            min_gap: Duration::from_millis(10),
            eager: true,
            boot_wait: Duration::from_secs(30),
        }
    }
}

/// Who talks to whom, and how.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Config {
    /// This ground station.
    pub own: Peer,
    /// The vehicle.
    pub target: Peer,
    pub flavour: Flavour,
    pub timing: Timing,
    /// MAVLink 1 carries no `mission_type`: only missions can be moved.
    pub mavlink1: bool,
    /// The vehicle's last heartbeat said MAV_STATE_BOOT (an early NO_SPACE is then waited out).
    pub booting: bool,
}

impl Default for Config {
    fn default() -> Self {
        Config {
            own: Peer {
                system: 255,
                component: 190,
            },
            target: Peer {
                system: 1,
                component: 1,
            },
            flavour: Flavour::Generic,
            timing: Timing::default(),
            mavlink1: false,
            booting: false,
        }
    }
}

/// What to do.
#[derive(Clone, Debug, PartialEq)]
pub enum Operation {
    /// Upload these items (as they go on the wire: row 0 already removed for PX4).
    Upload(MissionType, Vec<MissionItem>),
    Download(MissionType),
    Clear(MissionType),
}

/// The kind of an operation, for messages.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Kind {
    Upload,
    Download,
    Clear,
}

impl Kind {
    pub fn word(self) -> &'static str {
        match self {
            Kind::Upload => "upload",
            Kind::Download => "download",
            Kind::Clear => "clear",
        }
    }
}

/// A finished transfer.
#[derive(Clone, Debug, PartialEq)]
pub struct Summary {
    pub kind: Kind,
    pub mission_type: MissionType,
    /// Items uploaded, or downloaded (seq as the vehicle numbered them).
    pub items: Vec<MissionItem>,
    /// Time from start to end.
    pub elapsed: Duration,
    /// Messages the engine sent.
    pub messages_sent: u32,
    /// Item messages sent beyond one per item (re-sends and eager sends).
    pub extra_items_sent: u32,
    /// Last smoothed round-trip estimate.
    pub rtt: Option<Duration>,
    /// Download: times the vehicle ended it and it started again from
    /// MISSION_REQUEST_LIST (PX4 ends a download on an out-of-order request).
    pub restarts: u32,
    /// Upload: the vehicle's MISSION_ACK ACCEPTED came. When the ack is lost
    /// (ArduPilot does not repeat it) the upload ends once the vehicle stays
    /// quiet after the last item; only a read-back can then confirm it.
    pub acknowledged: bool,
}

/// Why a transfer failed. Messages are one line, lower case.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum TransferError {
    #[error("{mission_type} item {seq}: command {command} frame {frame} is not in the mavlink ardupilotmega dialect (common and ardupilot commands)")]
    NotInDialect {
        mission_type: &'static str,
        seq: usize,
        command: u16,
        frame: u8,
    },
    #[error("{mission_type}: {count} items do not fit in a mavlink transfer (at most 65535)")]
    TooMany {
        mission_type: &'static str,
        count: usize,
    },
    #[error("{mission_type}: mavlink 1 carries only missions; use mavlink 2 for fence and rally")]
    NeedsMavlink2 { mission_type: &'static str },
    #[error("{kind} {mission_type}: vehicle refused {count} items: {result}")]
    Refused {
        kind: &'static str,
        mission_type: &'static str,
        count: u16,
        result: &'static str,
    },
    #[error("{kind} {mission_type}: vehicle rejected item {seq} (command {command}): {result}")]
    Rejected {
        kind: &'static str,
        mission_type: &'static str,
        seq: u16,
        command: u16,
        result: &'static str,
    },
    #[error(
        "{kind} {mission_type}: vehicle stopped the transfer at item {seq} of {count}: {result}"
    )]
    Aborted {
        kind: &'static str,
        mission_type: &'static str,
        seq: u16,
        count: u16,
        result: &'static str,
    },
    #[error("{kind} {mission_type}: vehicle did not answer {what} after {tries} tries")]
    NoAnswer {
        kind: &'static str,
        mission_type: &'static str,
        what: &'static str,
        tries: u32,
    },
    #[error("{kind} {mission_type}: vehicle stopped answering at item {seq} of {count} (no progress for {millis} ms)")]
    Stalled {
        kind: &'static str,
        mission_type: &'static str,
        seq: u16,
        count: u16,
        millis: u128,
    },
    #[error("upload {mission_type}: vehicle accepted after requesting only {requested} of {count} items")]
    EarlyAccept {
        mission_type: &'static str,
        requested: u16,
        count: u16,
    },
    #[error("{kind} {mission_type}: cancelled")]
    Cancelled {
        kind: &'static str,
        mission_type: &'static str,
    },
}

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum State {
    /// Upload: MISSION_COUNT sent, no request yet.
    UpCount,
    /// Upload: items flowing.
    UpItems,
    /// Download: MISSION_REQUEST_LIST sent.
    DownList,
    /// Download: items flowing.
    DownItems,
    /// Clear: MISSION_CLEAR_ALL sent.
    Clearing,
    Done,
}

/// One transfer (upload, download or clear of one mission type).
#[derive(Debug)]
pub struct Transfer {
    cfg: Config,
    kind: Kind,
    mission_type: MissionType,
    state: State,
    start: Time,
    out: VecDeque<MavMessage>,
    deadline: Option<Time>,
    outcome: Option<Result<Summary, TransferError>>,
    /// Upload: the wire messages (PX4 gets `DO_SET_ACTUATOR` as a float
    /// `MISSION_ITEM`, see [`super::wire::needs_float_item`]); download: what came in.
    up: Vec<WireItem>,
    down: Vec<MissionItem>,
    /// Download: number the vehicle announced.
    down_count: u16,
    /// Sends of the current control message (COUNT, REQUEST_LIST, CLEAR_ALL, REQUEST_INT).
    sends: u32,
    /// Last time the transfer moved forward.
    progress_at: Time,
    /// Upload: highest seq requested so far.
    highest: Option<u16>,
    /// When each item was first sent (upload) or requested (download), for round trips.
    sent_at: Vec<Option<Time>>,
    /// How often each was sent: a round trip is measured only on a single send (Karn).
    sent_count: Vec<u8>,
    /// Upload: when the last request (any seq) came.
    request_at: Time,
    /// When the last control message went out (round trip for the first answer).
    control_at: Time,
    srtt: Option<Duration>,
    /// Consecutive eager rounds without progress.
    eager_rounds: u32,
    booting: bool,
    boot_until: Option<Time>,
    /// Upload: the vehicle said it is busy with another transfer (this
    /// answer); asked again until then.
    busy_until: Option<(Time, MavMissionResult)>,
    /// Upload (ArduPilot): a DENIED came mid-upload; it ended the upload
    /// unless the vehicle asks for a new item within [`DENIED_GRACE`].
    denied_at: Option<Time>,
    /// Download: MAV_MISSION_ERROR acks since the last item came (see `on_ack`).
    stray_errors: u32,
    /// Download: times it started again from MISSION_REQUEST_LIST (see `handle_timeout`).
    restarts: u32,
    /// Download (PX4): the vehicle ended it (an error ack); no request goes
    /// out until the restart, so that none arrives late in the new transfer.
    draining: bool,
    /// Download (PX4): the shortest wait before asking again for an item,
    /// doubled by every abort: a copy asked too early, overtaken by the
    /// next request, is what makes PX4 end the transfer.
    resend_floor: Duration,
    messages_sent: u32,
    items_sent: u32,
}

const EAGER_WINDOW: u32 = 4;
/// Download: error acks tolerated in a row before the transfer counts as stopped.
const MAX_STRAY_ERRORS: u32 = 3;
/// Download: how often it may start again from MISSION_REQUEST_LIST after the
/// vehicle dropped it.
const MAX_RESTARTS: u32 = 8;
/// Download (PX4): the first re-send floor after an abort (a little over a
/// radio's reordering depth); it doubles with each abort, up to `timeout`.
const RESEND_FLOOR: Duration = Duration::from_millis(50);
/// Download (PX4): time without an item after which the transfer counts as
/// dropped by the vehicle.
const RESTART_AFTER: Duration = Duration::from_secs(1);

/// How long an upload waits for a vehicle busy with another transfer (such
/// as a download whose final ack was lost): PX4 gives a transfer up after
/// 5 s without a message from its partner (`mavlink_mission.cpp`),
/// ArduPilot an upload after 8 s without an item.
const BUSY_WAIT: Duration = Duration::from_secs(9);

/// How long a DENIED mid-upload waits for the vehicle's next request before
/// it counts as the vehicle's answer (ArduPilot asks again after 1 s).
const DENIED_GRACE: Duration = Duration::from_millis(1500);

impl Transfer {
    /// Starts `op` at time `now`; the first message is ready in [`Self::poll_transmit`].
    pub fn new(op: Operation, cfg: Config, now: Time) -> Result<Self, TransferError> {
        let (kind, mission_type) = match &op {
            Operation::Upload(t, _) => (Kind::Upload, *t),
            Operation::Download(t) => (Kind::Download, *t),
            Operation::Clear(t) => (Kind::Clear, *t),
        };
        let tname = type_name(mission_type);
        if cfg.mavlink1 && mission_type != MissionType::Mission {
            return Err(TransferError::NeedsMavlink2 {
                mission_type: tname,
            });
        }
        let mut up = Vec::new();
        if let Operation::Upload(_, items) = &op {
            if items.len() > usize::from(u16::MAX) {
                return Err(TransferError::TooMany {
                    mission_type: tname,
                    count: items.len(),
                });
            }
            for (i, item) in items.iter().enumerate() {
                let seq = u16::try_from(i).unwrap_or(u16::MAX);
                let target = (cfg.target.system, cfg.target.component);
                // `current` 2 and 3 make ArduPilot fly to the item (a guided-mode
                // request) instead of storing it: only 0 and 1 ever go out.
                let item = MissionItem {
                    current: u8::from(item.current == 1),
                    ..*item
                };
                match wire_item(cfg.flavour, &item, seq, mission_type, target) {
                    Some(w) => up.push(w),
                    None => {
                        return Err(TransferError::NotInDialect {
                            mission_type: tname,
                            seq: i,
                            command: item.command,
                            frame: item.frame,
                        })
                    }
                }
            }
        }
        let mut t = Transfer {
            cfg,
            kind,
            mission_type,
            state: State::Done,
            start: now,
            out: VecDeque::new(),
            deadline: None,
            outcome: None,
            sent_at: vec![None; up.len()],
            sent_count: vec![0; up.len()],
            up,
            down: Vec::new(),
            down_count: 0,
            sends: 0,
            progress_at: now,
            highest: None,
            control_at: now,
            request_at: now,
            srtt: None,
            eager_rounds: 0,
            booting: cfg.booting,
            boot_until: None,
            busy_until: None,
            denied_at: None,
            stray_errors: 0,
            restarts: 0,
            draining: false,
            resend_floor: Duration::ZERO,
            messages_sent: 0,
            items_sent: 0,
        };
        match kind {
            Kind::Upload => {
                t.state = State::UpCount;
                t.send_count(now);
            }
            Kind::Download => {
                t.state = State::DownList;
                t.send_control(now, t.request_list());
            }
            Kind::Clear => {
                t.state = State::Clearing;
                t.send_control(now, t.clear_all());
            }
        }
        Ok(t)
    }

    /// The next message to send, if any.
    pub fn poll_transmit(&mut self) -> Option<MavMessage> {
        self.out.pop_front()
    }

    /// When [`Self::handle_timeout`] should next be called; `None` once done.
    pub fn poll_timeout(&self) -> Option<Time> {
        if self.outcome.is_some() {
            None
        } else {
            self.deadline
        }
    }

    /// The result, once the transfer has ended.
    pub fn outcome(&self) -> Option<&Result<Summary, TransferError>> {
        self.outcome.as_ref()
    }

    /// Takes the result out, once the transfer has ended.
    pub fn take_outcome(&mut self) -> Option<Result<Summary, TransferError>> {
        self.outcome.take()
    }

    pub fn is_done(&self) -> bool {
        self.state == State::Done
    }

    pub fn kind(&self) -> Kind {
        self.kind
    }

    pub fn mission_type(&self) -> MissionType {
        self.mission_type
    }

    /// (items done, items in all), for a progress bar; the total is 0 until known.
    pub fn progress(&self) -> (u16, u16) {
        match self.kind {
            Kind::Upload => {
                let total = u16::try_from(self.up.len()).unwrap_or(u16::MAX);
                let done = if self.state == State::Done {
                    total
                } else {
                    self.highest.unwrap_or(0)
                };
                (done, total)
            }
            Kind::Download => (
                u16::try_from(self.down.len()).unwrap_or(u16::MAX),
                self.down_count,
            ),
            Kind::Clear => (u16::from(self.state == State::Done), 1),
        }
    }

    /// Stops the transfer: tells the vehicle (MISSION_ACK OPERATION_CANCELLED) and ends with an error.
    pub fn cancel(&mut self, _now: Time) {
        if self.state == State::Done {
            return;
        }
        let ack = self.ack(MavMissionResult::MAV_MISSION_OPERATION_CANCELLED);
        self.push(ack);
        self.fail(TransferError::Cancelled {
            kind: self.kind.word(),
            mission_type: type_name(self.mission_type),
        });
    }

    /// Feeds one message received from `from` at `now`.
    pub fn handle_message(&mut self, now: Time, from: Peer, msg: &MavMessage) {
        if self.state == State::Done || from.system != self.cfg.target.system {
            return;
        }
        if let MavMessage::HEARTBEAT(hb) = msg {
            self.booting = hb.system_status == MavState::MAV_STATE_BOOT;
            return;
        }
        if let MavMessage::STATUSTEXT(st) = msg {
            let text = String::from_utf8_lossy(&st.text[..]);
            if text.contains("Only 0 items") {
                self.booting = true;
            }
            return;
        }
        if from.component != self.cfg.target.component {
            return;
        }
        match msg {
            MavMessage::MISSION_REQUEST_INT(r)
                if self.addressed(r.target_system, r.mission_type as u8) =>
            {
                self.on_request(now, r.seq);
            }
            MavMessage::MISSION_REQUEST(r)
                if self.addressed(r.target_system, r.mission_type as u8) =>
            {
                self.on_request(now, r.seq);
            }
            MavMessage::MISSION_ACK(a) if self.addressed(a.target_system, a.mission_type as u8) => {
                self.on_ack(now, a.mavtype);
            }
            MavMessage::MISSION_COUNT(c)
                if self.addressed(c.target_system, c.mission_type as u8) =>
            {
                self.on_count(now, c.count);
            }
            MavMessage::MISSION_ITEM_INT(d)
                if self.addressed(d.target_system, d.mission_type as u8) =>
            {
                self.on_item(now, super::wire::item_from_wire(d));
            }
            MavMessage::MISSION_ITEM(d)
                if self.addressed(d.target_system, d.mission_type as u8) =>
            {
                self.on_item(now, super::wire::item_from_legacy(d));
            }
            _ => {}
        }
    }

    /// Call at (or after) the time [`Self::poll_timeout`] gave.
    pub fn handle_timeout(&mut self, now: Time) {
        let Some(deadline) = self.deadline else {
            return;
        };
        if now < deadline || self.state == State::Done {
            return;
        }
        let tname = type_name(self.mission_type);
        let kind = self.kind.word();
        let timing = self.cfg.timing;
        match self.state {
            State::UpCount => {
                if let Some(until) = self.boot_until {
                    if now >= until {
                        return self.fail(TransferError::Refused {
                            kind,
                            mission_type: tname,
                            count: self.up_len(),
                            result: "MAV_MISSION_NO_SPACE (vehicle still booting)",
                        });
                    }
                    // Waiting out the boot: this re-send does not use up a retry.
                    self.sends = self.sends.saturating_sub(1);
                }
                if let Some((until, result)) = self.busy_until {
                    if now >= until {
                        return self.fail(TransferError::Refused {
                            kind,
                            mission_type: tname,
                            count: self.up_len(),
                            result: busy_words(result),
                        });
                    }
                    self.sends = self.sends.saturating_sub(1);
                }
                if self.sends >= timing.retries.max(1) {
                    return self.fail(TransferError::NoAnswer {
                        kind,
                        mission_type: tname,
                        what: "MISSION_COUNT",
                        tries: self.sends,
                    });
                }
                self.send_count(now);
            }
            State::DownList | State::Clearing => {
                if self.sends >= timing.retries.max(1) {
                    let what = if self.state == State::Clearing {
                        "MISSION_CLEAR_ALL"
                    } else {
                        "MISSION_REQUEST_LIST"
                    };
                    return self.fail(TransferError::NoAnswer {
                        kind,
                        mission_type: tname,
                        what,
                        tries: self.sends,
                    });
                }
                let msg = if self.state == State::Clearing {
                    self.clear_all()
                } else {
                    self.request_list()
                };
                self.send_control(now, msg);
            }
            State::UpItems => {
                if self.denied_at.is_some_and(|t| now >= t + DENIED_GRACE) {
                    let seq = self.highest.unwrap_or(0);
                    let command = self.up.get(usize::from(seq)).map_or(0, WireItem::command);
                    return self.fail(TransferError::Rejected {
                        kind,
                        mission_type: tname,
                        seq,
                        command,
                        result: result_words(MavMissionResult::MAV_MISSION_DENIED),
                    });
                }
                if self.stalled(now) {
                    let seq = self.highest.unwrap_or(0);
                    let count = self.up_len();
                    return self.fail(self.stalled_error(seq, count));
                }
                self.eager_rounds = self.eager_rounds.saturating_add(1);
                let first = self.highest.unwrap_or(0);
                let ahead = if timing.eager {
                    self.eager_rounds.min(EAGER_WINDOW)
                } else {
                    0
                };
                let end = self.up_len().saturating_sub(1);
                // Every item went out and the vehicle, which re-requests what it
                // lacks, has stayed quiet: it holds them and its ack was lost
                // (the last request may have been lost too, the item sent unasked).
                if self.all_sent() && now.saturating_sub(self.request_at) >= self.ack_wait() {
                    return self.finish_with(now, false);
                }
                let last = (u32::from(first) + ahead).min(u32::from(end));
                for seq in u32::from(first)..=last {
                    self.send_item(now, seq as u16);
                }
                self.deadline = Some(now + self.gap());
            }
            State::DownItems => {
                let seq = u16::try_from(self.down.len()).unwrap_or(u16::MAX);
                // The vehicle ended the transfer: PX4 after a request that is
                // neither the expected item nor the one before ("Req. WP was
                // unexpected", a late copy of an old request on a reordering
                // link; its error ack may be lost too: then no item comes for
                // a second), after which it ignores requests ("No active
                // transfer"); or an error ack came and the request after it
                // went unanswered. Start again from the list. (A real PX4
                // busy storing the mission just uploaded took 0.11 s to
                // answer the first request: well inside.)
                let px4_quiet = self.cfg.flavour == Flavour::Px4
                    && now.saturating_sub(self.progress_at) >= RESTART_AFTER;
                if self.draining || self.stray_errors > 0 || px4_quiet {
                    if px4_quiet && !self.draining {
                        self.raise_resend_floor();
                    }
                    return self.restart(now, seq);
                }
                if self.stalled(now) {
                    return self.fail(self.stalled_error(seq, self.down_count));
                }
                self.eager_rounds = self.eager_rounds.saturating_add(1);
                if let Some(c) = self.sent_count.get_mut(usize::from(seq)) {
                    *c = c.saturating_add(1);
                }
                let req = self.request_int(seq);
                self.push(req);
                self.deadline = Some(now + self.down_gap());
            }
            State::Done => {}
        }
    }

    /// Download: starts again from MISSION_REQUEST_LIST after the vehicle
    /// ended it, at most [`MAX_RESTARTS`] times (each then has the whole
    /// no-progress budget); past that the download fails naming the item.
    fn restart(&mut self, now: Time, seq: u16) {
        if self.restarts >= MAX_RESTARTS {
            return self.fail(TransferError::Aborted {
                kind: self.kind.word(),
                mission_type: type_name(self.mission_type),
                seq,
                count: self.down_count,
                result: "the vehicle ended the transfer again after every restart",
            });
        }
        self.restarts += 1;
        self.draining = false;
        self.stray_errors = 0;
        self.eager_rounds = 0;
        self.down.clear();
        self.state = State::DownList;
        self.sends = 0;
        self.progress_at = now;
        let msg = self.request_list();
        self.send_control(now, msg);
    }

    /// After an abort: re-send a request no sooner than twice as late as
    /// before (at least [`RESEND_FLOOR`] and four round trips, at most `timeout`).
    fn raise_resend_floor(&mut self) {
        let rtt4 = self.srtt.map_or(Duration::ZERO, |r| r * 4);
        self.resend_floor = (self.resend_floor * 2)
            .max(RESEND_FLOOR)
            .max(rtt4)
            .min(self.cfg.timing.timeout);
    }

    /// Quiet time after the last item after which the vehicle is taken to hold
    /// it (it would have re-requested it): a little over its re-request period.
    fn ack_wait(&self) -> Duration {
        match self.cfg.flavour {
            Flavour::Px4 => Duration::from_millis(700),
            Flavour::ArduPilot | Flavour::Generic => Duration::from_millis(1500),
        }
    }

    fn all_sent(&self) -> bool {
        self.sent_at.iter().all(Option::is_some)
    }

    fn stalled_error(&self, seq: u16, count: u16) -> TransferError {
        let t = self.cfg.timing;
        TransferError::Stalled {
            kind: self.kind.word(),
            mission_type: type_name(self.mission_type),
            seq,
            count,
            millis: (t.timeout * t.retries.max(1)).as_millis(),
        }
    }

    fn stalled(&self, now: Time) -> bool {
        let t = self.cfg.timing;
        now.saturating_sub(self.progress_at) >= t.timeout * t.retries.max(1)
    }

    /// Wait before re-sending: a few round trips, growing while nothing comes, at most `timeout`.
    fn gap(&self) -> Duration {
        let t = self.cfg.timing;
        let Some(rtt) = self.srtt else {
            return t.timeout;
        };
        if !t.eager {
            return t.timeout;
        }
        let base = (rtt * 3).max(t.min_gap);
        // Grows by half each quiet round: quick to repair a loss, gentle on a slow radio.
        let factor = 1.5f64.powi(i32::try_from(self.eager_rounds.min(12)).unwrap_or(12));
        base.mul_f64(factor)
            .min(t.timeout)
            .max(t.min_gap.min(t.timeout))
    }

    fn addressed(&self, target_system: u8, mission_type: u8) -> bool {
        (target_system == self.cfg.own.system || target_system == 0)
            && (self.cfg.mavlink1 || mission_type == self.mission_type.wire())
    }

    fn up_len(&self) -> u16 {
        u16::try_from(self.up.len()).unwrap_or(u16::MAX)
    }

    fn sample_rtt(&mut self, sample: Duration) {
        self.srtt = Some(match self.srtt {
            None => sample,
            Some(s) => (s * 7 + sample) / 8,
        });
    }

    fn on_request(&mut self, now: Time, seq: u16) {
        if self.kind != Kind::Upload {
            return;
        }
        if !matches!(self.state, State::UpCount | State::UpItems) {
            return;
        }
        if usize::from(seq) >= self.up.len() {
            return;
        }
        if self.state == State::UpCount {
            self.state = State::UpItems;
            self.boot_until = None;
            self.busy_until = None;
            self.sample_rtt(now.saturating_sub(self.control_at));
        }
        self.request_at = now;
        let new = self.highest.is_none_or(|h| seq > h);
        if new {
            if seq > 0 {
                if let (Some(Some(at)), Some(1)) = (
                    self.sent_at.get(usize::from(seq - 1)),
                    self.sent_count.get(usize::from(seq - 1)),
                ) {
                    let at = *at;
                    self.sample_rtt(now.saturating_sub(at));
                }
            }
            self.highest = Some(seq);
            self.progress_at = now;
            self.eager_rounds = 0;
            self.denied_at = None;
            self.send_item(now, seq);
            self.deadline = Some(now + self.gap());
        } else {
            // Repeated or older request: answer it, keep the timer.
            self.send_item(now, seq);
        }
    }

    fn wait_busy(&mut self, now: Time, result: MavMissionResult) {
        let (until, _) = *self.busy_until.get_or_insert((now + BUSY_WAIT, result));
        self.deadline = Some(until.min(now + Duration::from_secs(1)));
    }

    fn on_ack(&mut self, now: Time, result: MavMissionResult) {
        let tname = type_name(self.mission_type);
        let kind = self.kind.word();
        use MavMissionResult::*;
        match (self.state, result) {
            (_, MAV_MISSION_INVALID_SEQUENCE) => {}
            (State::UpCount, MAV_MISSION_ACCEPTED) if self.up.is_empty() => self.finish(now),
            // A late ack of an earlier transfer: nothing asked for yet.
            (State::UpCount, MAV_MISSION_ACCEPTED) => {}
            (State::UpCount, MAV_MISSION_NO_SPACE) if self.booting || self.boot_until.is_some() => {
                self.boot_until
                    .get_or_insert(now + self.cfg.timing.boot_wait);
                self.deadline = Some(now + Duration::from_secs(1));
            }
            // PX4 answers a MISSION_COUNT with MAV_MISSION_ERROR ("Busy")
            // while another transfer is under way, such as a download whose
            // final ack was lost; it drops that one after 5 s of silence.
            // ArduPilot answers DENIED to a download request while an upload
            // is under way (a late request of an earlier ground station,
            // arriving just after this count) and to a count while another
            // ground station uploads. Either way: ask again each second, for
            // a while; this upload's first request ends the wait.
            (State::UpCount, MAV_MISSION_ERROR) if self.cfg.flavour == Flavour::Px4 => {
                self.wait_busy(now, result)
            }
            (State::UpCount, MAV_MISSION_DENIED) if self.cfg.flavour == Flavour::ArduPilot => {
                self.wait_busy(now, result)
            }
            (State::UpCount, r) => self.fail(TransferError::Refused {
                kind,
                mission_type: tname,
                count: self.up_len(),
                result: result_words(r),
            }),
            (State::UpItems, MAV_MISSION_ACCEPTED) => {
                // The last item may have gone out unasked (its request lost).
                if self.sent_at.last().is_some_and(Option::is_some) {
                    self.finish(now);
                } else {
                    self.fail(TransferError::EarlyAccept {
                        mission_type: tname,
                        requested: self.highest.map_or(0, |h| h + 1),
                        count: self.up_len(),
                    });
                }
            }
            // ArduPilot answers a download request (a late copy of an
            // earlier ground station's, on a reordering link) with DENIED
            // while an upload is under way, and an item or count from
            // another ground station. It is this upload's end only if the
            // vehicle then stops asking for items.
            (State::UpItems, MAV_MISSION_DENIED) if self.cfg.flavour == Flavour::ArduPilot => {
                if self.denied_at.is_none() {
                    self.denied_at = Some(now);
                    let grace = now + DENIED_GRACE;
                    self.deadline = Some(self.deadline.map_or(grace, |d| d.min(grace)));
                }
            }
            (State::UpItems, MAV_MISSION_OPERATION_CANCELLED) => {
                self.fail(TransferError::Aborted {
                    kind,
                    mission_type: tname,
                    seq: self.highest.unwrap_or(0),
                    count: self.up_len(),
                    result: result_words(result),
                })
            }
            // A vehicle that already finished answers a stray re-sent item with
            // MAV_MISSION_ERROR ("no transfer"): its ACCEPTED was lost. The read-back decides.
            (State::UpItems, MAV_MISSION_ERROR) if self.all_sent() => self.finish_with(now, false),
            (State::UpItems, r) => {
                let seq = self.highest.unwrap_or(0);
                let command = self.up.get(usize::from(seq)).map_or(0, WireItem::command);
                self.fail(TransferError::Rejected {
                    kind,
                    mission_type: tname,
                    seq,
                    command,
                    result: result_words(r),
                })
            }
            // Acks left over from an upload just before: not an answer to the list request.
            (State::DownList, MAV_MISSION_ACCEPTED | MAV_MISSION_ERROR) => {}
            (State::DownList, r) => self.fail(TransferError::Refused {
                kind,
                mission_type: tname,
                count: 0,
                result: result_words(r),
            }),
            // The upload's ACCEPTED, repeated for a late copy of its last item
            // (PX4) and overtaken on a reordering link, can arrive during the
            // read-back: a vehicle never ends a download with ACCEPTED (the
            // ground station does), so it is no answer to the download.
            (State::DownItems, MAV_MISSION_ACCEPTED) => {}
            // A late copy of an item re-sent by the upload just before reaches
            // PX4 during the read-back: it answers "IGN MISSION_ITEM: Busy" with
            // MAV_MISSION_ERROR and goes on with the download. Ask again; a
            // vehicle that really stopped says so again and again.
            // PX4 ends the download on an out-of-order request (a late copy
            // of an old one); it also answers a late re-sent upload item with
            // this ack and goes on. Either way: send nothing until the late
            // copies still on the way have arrived, then start again from
            // MISSION_REQUEST_LIST (which PX4 also takes mid-download).
            (State::DownItems, MAV_MISSION_ERROR) if self.cfg.flavour == Flavour::Px4 => {
                if !self.draining {
                    self.draining = true;
                    self.raise_resend_floor();
                    self.deadline = Some(now + self.resend_floor);
                }
            }
            (State::DownItems, MAV_MISSION_ERROR) if self.stray_errors < MAX_STRAY_ERRORS => {
                self.stray_errors += 1;
                self.request_next(now);
            }
            (State::DownItems, r) => {
                let seq = u16::try_from(self.down.len()).unwrap_or(u16::MAX);
                self.fail(TransferError::Aborted {
                    kind,
                    mission_type: tname,
                    seq,
                    count: self.down_count,
                    result: result_words(r),
                })
            }
            (State::Clearing, MAV_MISSION_ACCEPTED) => self.finish(now),
            (State::Clearing, r) => self.fail(TransferError::Refused {
                kind,
                mission_type: tname,
                count: 0,
                result: result_words(r),
            }),
            (State::Done, _) => {}
        }
    }

    fn on_count(&mut self, now: Time, count: u16) {
        if self.state != State::DownList {
            return;
        }
        self.sample_rtt(now.saturating_sub(self.control_at));
        self.progress_at = now;
        self.down_count = count;
        if count == 0 {
            let ack = self.ack(MavMissionResult::MAV_MISSION_ACCEPTED);
            self.push(ack);
            return self.finish(now);
        }
        self.state = State::DownItems;
        self.sent_at = vec![None; usize::from(count)];
        self.sent_count = vec![0; usize::from(count)];
        self.request_next(now);
    }

    fn on_item(&mut self, now: Time, item: MissionItem) {
        if self.state != State::DownItems || self.draining {
            return;
        }
        let expected = self.down.len();
        if usize::from(item.seq) != expected {
            return;
        }
        if let (Some(Some(at)), Some(1)) =
            (self.sent_at.get(expected), self.sent_count.get(expected))
        {
            let at = *at;
            self.sample_rtt(now.saturating_sub(at));
        }
        self.down.push(item);
        self.progress_at = now;
        self.eager_rounds = 0;
        self.stray_errors = 0;
        if self.down.len() >= usize::from(self.down_count) {
            let ack = self.ack(MavMissionResult::MAV_MISSION_ACCEPTED);
            self.push(ack);
            self.finish(now);
        } else {
            self.request_next(now);
        }
    }

    /// Wait before asking again for a download item: [`Self::gap`], and on
    /// PX4 at least the floor its aborts have set.
    fn down_gap(&self) -> Duration {
        self.gap().max(self.resend_floor)
    }

    fn request_next(&mut self, now: Time) {
        let seq = self.down.len();
        if let Some(slot) = self.sent_at.get_mut(seq) {
            *slot = Some(now);
        }
        if let Some(c) = self.sent_count.get_mut(seq) {
            *c = 1;
        }
        let req = self.request_int(u16::try_from(seq).unwrap_or(u16::MAX));
        self.push(req);
        self.deadline = Some(now + self.down_gap());
    }

    fn finish(&mut self, now: Time) {
        self.finish_with(now, true);
    }

    fn finish_with(&mut self, now: Time, acknowledged: bool) {
        let items = match self.kind {
            Kind::Upload => self.up.iter().map(WireItem::item).collect(),
            Kind::Download => std::mem::take(&mut self.down),
            Kind::Clear => Vec::new(),
        };
        let extra = self
            .items_sent
            .saturating_sub(u32::try_from(self.up.len()).unwrap_or(u32::MAX));
        self.state = State::Done;
        self.deadline = None;
        self.outcome = Some(Ok(Summary {
            kind: self.kind,
            mission_type: self.mission_type,
            items,
            elapsed: now.saturating_sub(self.start),
            messages_sent: self.messages_sent,
            extra_items_sent: if self.kind == Kind::Upload { extra } else { 0 },
            rtt: self.srtt,
            restarts: self.restarts,
            acknowledged,
        }));
    }

    fn fail(&mut self, e: TransferError) {
        self.state = State::Done;
        self.deadline = None;
        self.outcome = Some(Err(e));
    }

    fn push(&mut self, msg: MavMessage) {
        self.messages_sent = self.messages_sent.saturating_add(1);
        self.out.push_back(msg);
    }

    fn send_control(&mut self, now: Time, msg: MavMessage) {
        self.sends = self.sends.saturating_add(1);
        self.control_at = now;
        self.push(msg);
        self.deadline = Some(now + self.cfg.timing.timeout);
    }

    fn send_count(&mut self, now: Time) {
        let msg = MavMessage::MISSION_COUNT(MISSION_COUNT_DATA {
            count: self.up_len(),
            target_system: self.cfg.target.system,
            target_component: self.cfg.target.component,
            mission_type: mav_type(self.mission_type),
            opaque_id: 0,
        });
        self.send_control(now, msg);
    }

    fn send_item(&mut self, now: Time, seq: u16) {
        let Some(w) = self.up.get(usize::from(seq)) else {
            return;
        };
        let msg = w.message();
        if let Some(slot @ None) = self.sent_at.get_mut(usize::from(seq)) {
            *slot = Some(now);
        }
        if let Some(c) = self.sent_count.get_mut(usize::from(seq)) {
            *c = c.saturating_add(1);
        }
        self.items_sent = self.items_sent.saturating_add(1);
        self.push(msg);
    }

    fn request_list(&self) -> MavMessage {
        MavMessage::MISSION_REQUEST_LIST(MISSION_REQUEST_LIST_DATA {
            target_system: self.cfg.target.system,
            target_component: self.cfg.target.component,
            mission_type: mav_type(self.mission_type),
        })
    }

    fn clear_all(&self) -> MavMessage {
        MavMessage::MISSION_CLEAR_ALL(MISSION_CLEAR_ALL_DATA {
            target_system: self.cfg.target.system,
            target_component: self.cfg.target.component,
            mission_type: mav_type(self.mission_type),
        })
    }

    fn request_int(&self, seq: u16) -> MavMessage {
        MavMessage::MISSION_REQUEST_INT(MISSION_REQUEST_INT_DATA {
            seq,
            target_system: self.cfg.target.system,
            target_component: self.cfg.target.component,
            mission_type: mav_type(self.mission_type),
        })
    }

    fn ack(&self, result: MavMissionResult) -> MavMessage {
        MavMessage::MISSION_ACK(MISSION_ACK_DATA {
            target_system: self.cfg.target.system,
            target_component: self.cfg.target.component,
            mavtype: result,
            mission_type: mav_type(self.mission_type),
            opaque_id: 0,
        })
    }
}
