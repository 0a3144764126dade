//! Following a sortie in flight: a state machine with no I/O and no clock,
//! beside the upload engine and in its shape. Messages and the current time
//! go in ([`Follower::handle_message`], [`Follower::handle_timeout`]);
//! messages to send, events and the next deadline come out
//! ([`Follower::poll_transmit`], [`Follower::poll_event`],
//! [`Follower::poll_timeout`]).
//!
//! It tracks the vehicle's heartbeat (mode, armed), `SYS_STATUS` (battery),
//! `MISSION_CURRENT`, `MISSION_ITEM_REACHED`, `GLOBAL_POSITION_INT`,
//! `EXTENDED_SYS_STATE` and the pump output:
//! - servo (`DO_SET_SERVO`): `SERVO_OUTPUT_RAW` (port 0 carries outputs
//!   1-16, port 1 outputs 17-32);
//! - relay (`DO_SET_RELAY`): `RELAY_STATUS` (the bitmask ArduPilot 4.5 and
//!   later sends; older firmware reports no relay state, and the command's
//!   `COMMAND_ACK` is then the only confirmation);
//! - sprayer (`DO_SPRAYER`): ArduPilot drives the output whose
//!   `SERVOn_FUNCTION` is 22 and reports it in `SERVO_OUTPUT_RAW` (off is
//!   that output's `SERVOn_MIN`): the caller sets a [`PumpProbe::Servo`] when
//!   it knows the channel;
//! - actuator (PX4 `DO_SET_ACTUATOR`): `ACTUATOR_OUTPUT_STATUS`, the output
//!   whose function is "Peripheral via Actuator Set n" (the caller sets a
//!   [`PumpProbe::Actuator`] when it knows it).
//!
//! It asks for the streams it needs with `MAV_CMD_SET_MESSAGE_INTERVAL`, one
//! at a time until each is acknowledged (ArduPilot sends its heartbeat at
//! 1 Hz unless asked: too slow to react within a second). When the vehicle
//! leaves AUTO, disarms, or its heartbeat is lost for more than 2 s while
//! the pump is on, it sends the pump's OFF command as a `COMMAND_LONG` (the
//! mission's OFF item: same command, same values) at once (for a lost
//! heartbeat: when the link returns), and repeats it until the output reads
//! off or the command is acknowledged. It never changes the mode and never
//! turns the pump on: it sends nothing but its stream requests and that OFF.
//!
//! "Done" and "cut short" are decided here once ([`point_states`]), for
//! `watch` and a later `resume`.

use super::engine::{Flavour, Peer, Time};
use crate::mission::pump::{PumpEffect, PumpModel, INT_UNSET};
use crate::mission::{cmd, MissionItem};
use mavlink::dialects::ardupilotmega::{
    MavAutopilot, MavCmd, MavLandedState, MavMessage, MavModeFlag, MavResult, MavType,
    COMMAND_LONG_DATA,
};
use num_traits::FromPrimitive;
use std::collections::VecDeque;
use std::time::Duration;

/// One spray point of the mission as the vehicle numbers its items.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct PointSpan {
    /// The point's id (the scenario's, or `#k` in mission order).
    pub id: String,
    /// The pump-ON item.
    pub on_seq: u16,
    /// The dwell (the loiter between ON and OFF).
    pub dwell_seq: u16,
    /// The pump-OFF item.
    pub off_seq: u16,
}

/// The pump's OFF command as a `COMMAND_LONG`: the mission's OFF item.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct OffCommand {
    pub command: u16,
    /// param1-7 (a mission item's x, y, z are params 5-7; an integer "unset"
    /// becomes NaN, the float "unset").
    pub params: [f32; 7],
}

impl OffCommand {
    /// The OFF command of a mission's pump-OFF item.
    pub fn from_item(it: &MissionItem) -> OffCommand {
        let int = |v: i32| if v == INT_UNSET { f32::NAN } else { v as f32 };
        OffCommand {
            command: it.command,
            params: [
                it.param1,
                it.param2,
                it.param3,
                it.param4,
                int(it.x),
                int(it.y),
                it.z,
            ],
        }
    }

    /// True when `c` carries exactly this command and these values (NaN matches NaN).
    pub fn matches(&self, c: &COMMAND_LONG_DATA) -> bool {
        let same = |a: f32, b: f32| a.to_bits() == b.to_bits() || (a.is_nan() && b.is_nan());
        let got = [
            c.param1, c.param2, c.param3, c.param4, c.param5, c.param6, c.param7,
        ];
        c.command as u16 == self.command && self.params.iter().zip(got).all(|(a, b)| same(*a, b))
    }
}

/// Where the pump's output state can be read.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum PumpProbe {
    /// Nothing reports it: only the command's acknowledgement confirms an OFF.
    None,
    /// `SERVO_OUTPUT_RAW` output `channel` (1-32), microseconds; on when
    /// nearer `on` than `off`.
    Servo { channel: u8, on: f32, off: f32 },
    /// `RELAY_STATUS` bit `instance` (0-based, as `DO_SET_RELAY` numbers them).
    Relay { instance: u8 },
    /// `ACTUATOR_OUTPUT_STATUS` output `output` (1-32); on when nearer `on` than `off`.
    Actuator { output: u8, on: f32, off: f32 },
}

/// A stretch sprayed while moving (an area mission): the waypoint before
/// the pump ON starts the strip, the waypoints after it follow it, the last
/// one before the pump OFF is the lead-out past its end.
#[derive(Clone, Debug, PartialEq)]
pub struct SpraySpan {
    pub on_seq: u16,
    pub off_seq: u16,
    /// The strip's waypoints: seq and position in the mission's local frame
    /// (metres east and north of [`FollowMission::origin`]).
    pub strip: Vec<(u16, crate::geom::Pt)>,
    /// The lead-out waypoint, when the OFF follows one past the strip.
    pub lead_out_seq: Option<u16>,
    /// Metres of strip of the spans before this one, and this one's length.
    pub start_m: f64,
    pub len_m: f64,
}

impl SpraySpan {
    /// Metres of the sortie's strip sprayed when the vehicle, flying to
    /// item `current` with the pump on, is at `at` (`None`: not known):
    /// on a strip side its projection there (or the side's start), past
    /// the strip's last waypoint the span's end; `None` before the strip.
    pub fn sprayed_m(&self, current: u16, at: Option<crate::geom::Pt>) -> Option<f64> {
        if current <= self.on_seq || current > self.off_seq {
            return None;
        }
        let mut cum = 0.0;
        for w in self.strip.windows(2) {
            let l = crate::geom::dist(w[0].1, w[1].1);
            if w[1].0 == current {
                let t = match at {
                    Some(p) if l > 1e-9 => {
                        let d = crate::geom::sub(w[1].1, w[0].1);
                        (crate::geom::dot(crate::geom::sub(p, w[0].1), d) / l).clamp(0.0, l)
                    }
                    _ => 0.0,
                };
                return Some(self.start_m + cum + t);
            }
            cum += l;
        }
        // the lead-out (or the OFF): the whole strip is behind
        Some(self.start_m + self.len_m)
    }
}

/// What the follower needs to know about the sortie.
#[derive(Clone, Debug, PartialEq)]
pub struct FollowMission {
    /// Items the vehicle holds (its numbering: PX4 holds no home row).
    pub count: u16,
    pub points: Vec<PointSpan>,
    /// Stretches sprayed while moving (area missions), in mission order.
    pub spans: Vec<SpraySpan>,
    /// Latitude, longitude (degrees) of the spans' local frame.
    pub origin: Option<(f64, f64)>,
    pub off: OffCommand,
    pub probe: PumpProbe,
    /// The pump-ON value the mission sets nearest its OFF value (a servo's
    /// PWM, an actuator's value; a variable-rate mission's lowest zone
    /// level): an output read nearer this than the OFF is the pump on.
    pub on_nearest_off: Option<f32>,
}

#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
pub enum FollowError {
    #[error(
        "the mission has no spray point (no pump ON, dwell, pump OFF items) and no sprayed stretch"
    )]
    NoPoints,
    #[error("mission item {seq}: pump ON without a dwell and a pump OFF after it")]
    Unpaired { seq: u16 },
    #[error("mission item {seq}: pump command sets a value that is neither on nor off")]
    UnknownValue { seq: u16 },
    #[error("{given} point ids given for a mission with {found} spray points")]
    IdCount { given: usize, found: usize },
}

/// The value of the OFF's output that a pump-ON item of `items` sets
/// nearest the OFF's: `DO_SET_SERVO` on the OFF's channel, or
/// `DO_SET_ACTUATOR` on the first actuator the OFF sets.
fn nearest_on(items: &[MissionItem], off: &OffCommand) -> Option<f32> {
    let k = match off.command {
        cmd::DO_SET_SERVO => 1,
        cmd::DO_SET_ACTUATOR => off.params[..6].iter().position(|v| !v.is_nan())?,
        _ => return None,
    };
    let o = off.params[k];
    items
        .iter()
        .filter(|it| it.command == off.command)
        .map(OffCommand::from_item)
        .filter(|c| off.command != cmd::DO_SET_SERVO || c.params[0] == off.params[0])
        .map(|c| c.params[k])
        .filter(|v| v.is_finite() && *v != o)
        .min_by(|a, b| (a - o).abs().total_cmp(&(b - o).abs()))
}

/// Where the pump's output is read, from a mission's ON and OFF items.
fn probe_of(on: &MissionItem, off: &MissionItem) -> PumpProbe {
    match on.command {
        cmd::DO_SET_SERVO if (1.0..=32.0).contains(&on.param1) => PumpProbe::Servo {
            channel: on.param1 as u8,
            on: on.param2,
            off: off.param2,
        },
        cmd::DO_SET_RELAY if (0.0..=15.0).contains(&on.param1) => PumpProbe::Relay {
            instance: on.param1 as u8,
        },
        _ => PumpProbe::None,
    }
}

/// The planned strips' ends of an area job's coverage, in the order
/// flown, as latitude and longitude (degrees) in `frame`: what
/// [`FollowMission::with_strip_ends`] takes.
pub fn planned_ends(
    cov: &crate::coverage::Coverage,
    frame: &crate::geodesy::LocalFrame,
) -> Vec<(f64, f64)> {
    cov.stretches
        .iter()
        .filter(|s| s.spray)
        .filter_map(|s| s.path.last())
        .map(|p| frame.pt_to_latlon(*p))
        .collect()
}

impl FollowMission {
    /// Ends each straight stretch flown as one leg at its planned strip end.
    ///
    /// An area mission flies a straight stretch as one leg from the strip's
    /// start to its lead-out, with no waypoint at the strip's end: read from
    /// the items alone, such a span's strip runs to the lead-out. `ends`
    /// are the planned strips' ends (latitude, longitude in degrees: the
    /// job coverage's); a one-leg span's strip ends at the one on its leg
    /// nearest its lead-out and at least `lead_m` before it (a sortie's cut
    /// inside a swath, which none is: `lead_m` before the lead-out). The
    /// leg's waypoint is its lead-out then; the spans' metres are counted
    /// again.
    pub fn with_strip_ends(mut self, ends: &[(f64, f64)], lead_m: f64) -> FollowMission {
        use crate::geom::{dist, dist_point_segment, lerp};
        let Some((lat, lon)) = self.origin else {
            return self;
        };
        let frame = crate::geodesy::LocalFrame::new(crate::scenario::model::Geodetic {
            lat,
            lon,
            alt: 0.0,
        });
        let ends: Vec<crate::geom::Pt> = ends
            .iter()
            .map(|&(lat, lon)| frame.latlon_to_pt(lat, lon))
            .collect();
        // the waypoints' centimetre rounding
        const TOL_M: f64 = 0.05;
        let lead = if lead_m.is_finite() {
            lead_m.max(0.0)
        } else {
            0.0
        };
        let mut acc = 0.0;
        for s in &mut self.spans {
            if s.lead_out_seq.is_none() && s.strip.len() == 2 {
                let (a, (seq, b)) = (s.strip[0].1, s.strip[1]);
                let l = dist(a, b);
                let planned = ends
                    .iter()
                    .filter(|e| dist_point_segment(**e, a, b) < TOL_M)
                    .map(|e| dist(*e, b))
                    .filter(|d| *d >= lead - TOL_M && *d < l)
                    .fold(None, |m: Option<f64>, d| Some(m.map_or(d, |m| m.min(d))));
                let back = planned.unwrap_or(lead);
                if l > back + 1e-6 && back > 0.0 {
                    s.strip[1] = (seq, lerp(a, b, (l - back) / l));
                    s.lead_out_seq = Some(seq);
                }
            }
            s.len_m = s.strip.windows(2).map(|w| dist(w[0].1, w[1].1)).sum();
            s.start_m = acc;
            acc += s.len_m;
        }
        self
    }

    /// Metres of strip of every sprayed stretch (0 for a spot mission).
    pub fn strip_m(&self) -> f64 {
        self.spans.iter().map(|s| s.len_m).sum()
    }

    /// Finds the spray points (pump ON, the dwell, pump OFF) in `items` as
    /// the vehicle numbers them; the OFF command is the first OFF item's.
    /// `ids` names the points in mission order (default `#1`, `#2`, ...).
    pub fn from_items(
        items: &[MissionItem],
        ids: Option<&[String]>,
    ) -> Result<FollowMission, FollowError> {
        let model = PumpModel::infer(items);
        let mut points = Vec::new();
        type RawSpan = (u16, u16, Vec<(u16, (f64, f64))>, Option<u16>);
        let mut raw_spans: Vec<RawSpan> = Vec::new();
        let mut off: Option<OffCommand> = None;
        let mut probe = PumpProbe::None;
        let mut i = 0usize;
        while i < items.len() {
            let it = &items[i];
            match model.effect(it) {
                PumpEffect::Unknown => return Err(FollowError::UnknownValue { seq: it.seq }),
                PumpEffect::On => {
                    let dwell = items
                        .iter()
                        .skip(i + 1)
                        .position(|d| crate::mission::check::is_nav(d.command))
                        .map(|k| i + 1 + k)
                        .ok_or(FollowError::Unpaired { seq: it.seq })?;
                    // a waypoint elsewhere than the one before the ON is no
                    // dwell: a stretch sprayed as one leg to its lead-out
                    let before = items[..i]
                        .iter()
                        .rev()
                        .find(|d| crate::mission::check::is_nav(d.command));
                    let moves = items[dwell].command == cmd::NAV_WAYPOINT
                        && before.is_some_and(|b| {
                            // degrees × 1e7: 10 is about a metre's tenth
                            (i64::from(b.x) - i64::from(items[dwell].x)).abs()
                                + (i64::from(b.y) - i64::from(items[dwell].y)).abs()
                                > 10
                        });
                    let near = items
                        .iter()
                        .skip(dwell + 1)
                        .filter(|_| !moves)
                        .take_while(|d| !crate::mission::check::is_nav(d.command))
                        .position(|d| model.effect(d) == PumpEffect::Off)
                        .map(|k| dwell + 1 + k);
                    let off_at = match near {
                        Some(k) => k,
                        None => {
                            // sprayed while moving: the OFF comes after more waypoints
                            let off_at = items
                                .iter()
                                .skip(i + 1)
                                .position(|d| model.effect(d) == PumpEffect::Off)
                                .map(|k| i + 1 + k)
                                .ok_or(FollowError::Unpaired { seq: it.seq })?;
                            let ll = |d: &MissionItem| (f64::from(d.x) / 1e7, f64::from(d.y) / 1e7);
                            let start = items[..i]
                                .iter()
                                .rev()
                                .find(|d| crate::mission::check::is_nav(d.command))
                                .ok_or(FollowError::Unpaired { seq: it.seq })?;
                            let navs: Vec<&MissionItem> = items[i + 1..off_at]
                                .iter()
                                .filter(|d| crate::mission::check::is_nav(d.command))
                                .collect();
                            let (strip_items, lead_out) = if navs.len() >= 2 {
                                (&navs[..navs.len() - 1], navs.last().map(|d| d.seq))
                            } else {
                                (&navs[..], None)
                            };
                            if off.is_none() {
                                off = Some(OffCommand::from_item(&items[off_at]));
                                probe = probe_of(it, &items[off_at]);
                            }
                            let mut strip = vec![(start.seq, ll(start))];
                            strip.extend(strip_items.iter().map(|d| (d.seq, ll(d))));
                            raw_spans.push((it.seq, items[off_at].seq, strip, lead_out));
                            i = off_at + 1;
                            continue;
                        }
                    };
                    let off_item = &items[off_at];
                    if off.is_none() {
                        off = Some(OffCommand::from_item(off_item));
                        probe = probe_of(it, off_item);
                    }
                    points.push(PointSpan {
                        id: String::new(),
                        on_seq: it.seq,
                        dwell_seq: items[dwell].seq,
                        off_seq: off_item.seq,
                    });
                    i = off_at + 1;
                    continue;
                }
                PumpEffect::Off | PumpEffect::None => {}
            }
            i += 1;
        }
        let off = off.ok_or(FollowError::NoPoints)?;
        // a level pump's output reads on at every level the mission sets
        let on_nearest_off = nearest_on(items, &off);
        if let (
            PumpProbe::Servo {
                channel, off: o, ..
            },
            Some(on),
        ) = (probe, on_nearest_off)
        {
            probe = PumpProbe::Servo {
                channel,
                on,
                off: o,
            };
        }
        match ids {
            Some(ids) if ids.len() != points.len() => {
                return Err(FollowError::IdCount {
                    given: ids.len(),
                    found: points.len(),
                })
            }
            Some(ids) => {
                for (p, id) in points.iter_mut().zip(ids) {
                    p.id.clone_from(id);
                }
            }
            None => {
                for (k, p) in points.iter_mut().enumerate() {
                    p.id = format!("#{}", k + 1);
                }
            }
        }
        let origin = raw_spans.first().and_then(|r| r.2.first()).map(|x| x.1);
        let frame = origin.map(|(lat, lon)| {
            crate::geodesy::LocalFrame::new(crate::scenario::model::Geodetic { lat, lon, alt: 0.0 })
        });
        let mut spans = Vec::with_capacity(raw_spans.len());
        let mut acc = 0.0;
        for (on_seq, off_seq, strip, lead_out_seq) in raw_spans {
            let strip: Vec<(u16, crate::geom::Pt)> = strip
                .into_iter()
                .map(|(seq, (lat, lon))| {
                    let p = frame.map_or(crate::geom::pt(0.0, 0.0), |f| f.latlon_to_pt(lat, lon));
                    (seq, p)
                })
                .collect();
            let len_m: f64 = strip
                .windows(2)
                .map(|w| crate::geom::dist(w[0].1, w[1].1))
                .sum();
            spans.push(SpraySpan {
                on_seq,
                off_seq,
                strip,
                lead_out_seq,
                start_m: acc,
                len_m,
            });
            acc += len_m;
        }
        Ok(FollowMission {
            count: u16::try_from(items.len()).unwrap_or(u16::MAX),
            points,
            spans,
            origin,
            off,
            probe,
            on_nearest_off,
        })
    }
}

/// A point's state for a vehicle whose current item is known.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum PointState {
    /// Its pump-OFF item lies before the current item: the dwell completed.
    Done,
    /// The current item is its ON, dwell or OFF item: the dwell began and did not complete.
    CutShort,
    NotDone,
}

/// Which points are done or cut short when the vehicle's current item is
/// `current` (its numbering). The one rule for `watch` and `resume`.
pub fn point_states(mission: &FollowMission, current: u16) -> Vec<PointState> {
    mission
        .points
        .iter()
        .map(|p| {
            if p.off_seq < current {
                PointState::Done
            } else if p.on_seq <= current {
                PointState::CutShort
            } else {
                PointState::NotDone
            }
        })
        .collect()
}

/// Why the follower switched the pump off.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum OffReason {
    /// The vehicle left AUTO for this mode.
    LeftAuto {
        mode: String,
    },
    Disarmed,
    /// Its heartbeat was lost for more than the limit with the pump on.
    LinkLost {
        silent: Duration,
    },
}

/// How an OFF was confirmed.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Confirmation {
    /// `COMMAND_ACK` ACCEPTED.
    Ack,
    /// The output reads off.
    Output,
}

/// What happened, with the follower's time.
#[derive(Clone, Debug, PartialEq)]
pub enum Event {
    /// Mode or armed state changed.
    Vehicle {
        t: Time,
        mode: String,
        auto: bool,
        armed: bool,
    },
    /// `MISSION_CURRENT` changed.
    Current {
        t: Time,
        seq: u16,
    },
    Reached {
        t: Time,
        seq: u16,
    },
    /// A point's dwell completed (the item after its pump-OFF item became current).
    PointDone {
        point: usize,
        id: String,
        seq: u16,
        t: Time,
    },
    /// A point's dwell began and will not complete as planned.
    PointCutShort {
        point: usize,
        id: String,
        seq: u16,
        t: Time,
        why: String,
    },
    /// The pump OFF command went out (attempt 1 is the first).
    PumpOffSent {
        t: Time,
        reason: OffReason,
        attempt: u32,
    },
    PumpOffConfirmed {
        t: Time,
        by: Confirmation,
        /// Since the first OFF of this episode.
        after: Duration,
        attempts: u32,
    },
    /// The vehicle answered the OFF with something else than ACCEPTED (it is sent again).
    PumpOffRefused {
        t: Time,
        result: String,
    },
    /// Once per episode: the OFF is still unconfirmed after [`FollowConfig::unconfirmed_after`].
    PumpOffUnconfirmed {
        t: Time,
        since: Time,
        attempts: u32,
    },
    LinkLost {
        t: Time,
        silent: Duration,
    },
    LinkBack {
        t: Time,
        after: Duration,
    },
    /// An area mission: the last metre of the sortie's strip sprayed so far
    /// (metres of strip from its start; reported every [`AREA_EVENT_M`] and
    /// when spraying stops: the pump off, the mode out of AUTO, a stretch's
    /// end passed).
    AreaSprayed {
        t: Time,
        strip_m: f64,
    },
    /// The vehicle landed and disarmed after having flown; nothing is pending.
    Finished {
        t: Time,
    },
}

/// An area sortie's progress is reported each time it grows by this much (metres).
pub const AREA_EVENT_M: f64 = 5.0;

/// After leaving AUTO with the pump reading off, an ON reading within this
/// long is the mission's last ON item reported late (the output streams at
/// 4 Hz, the heartbeat at 1 Hz), and is switched off.
const GUARD_OFF: Duration = Duration::from_secs(2);

/// Timing of the follower.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FollowConfig {
    pub own: Peer,
    pub target: Peer,
    pub flavour: Flavour,
    /// A heartbeat gap longer than this is a lost link (2 s).
    pub heartbeat_loss: Duration,
    /// Interval between OFF repeats.
    pub off_repeat: Duration,
    /// Report an OFF still unconfirmed after this long.
    pub unconfirmed_after: Duration,
    /// Wait for a stream request's acknowledgement before the next try.
    pub stream_wait: Duration,
    /// Tries per stream request.
    pub stream_tries: u32,
}

impl Default for FollowConfig {
    fn default() -> Self {
        FollowConfig {
            own: Peer {
                system: 255,
                component: 190,
            },
            target: Peer {
                system: 1,
                component: 1,
            },
            flavour: Flavour::Generic,
            heartbeat_loss: Duration::from_secs(2),
            off_repeat: Duration::from_millis(300),
            unconfirmed_after: Duration::from_secs(3),
            stream_wait: Duration::from_millis(700),
            stream_tries: 3,
        }
    }
}

/// The latest figures, for a progress line.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Status {
    pub mode: Option<String>,
    pub auto: bool,
    pub armed: bool,
    pub current: Option<u16>,
    pub points_done: usize,
    pub points_cut: usize,
    pub points_total: usize,
    /// Battery volts and percent left, when the vehicle reports them.
    pub battery_v: Option<f32>,
    pub battery_pct: Option<u8>,
    /// Latitude, longitude (degrees) and height above home (m).
    pub position: Option<(f64, f64, f32)>,
    /// Time armed so far.
    pub flown: Duration,
    /// The pump as the follower believes it (output or mission).
    pub pump_on: bool,
    /// An OFF sent and not yet confirmed.
    pub off_pending: bool,
    pub link_lost: bool,
}

/// MAVLink message ids the follower asks for.
mod msg_id {
    pub const HEARTBEAT: u32 = 0;
    pub const SYS_STATUS: u32 = 1;
    pub const GLOBAL_POSITION_INT: u32 = 33;
    pub const SERVO_OUTPUT_RAW: u32 = 36;
    pub const MISSION_CURRENT: u32 = 42;
    pub const EXTENDED_SYS_STATE: u32 = 245;
    pub const ACTUATOR_OUTPUT_STATUS: u32 = 375;
    pub const RELAY_STATUS: u32 = 376;
}

#[derive(Clone, Debug)]
struct OffEpisode {
    reason: OffReason,
    since: Time,
    last_sent: Option<Time>,
    attempts: u32,
    warned: bool,
}

#[derive(Clone, Copy, Debug)]
struct StreamReq {
    id: u32,
    interval_us: f32,
    tries: u32,
    sent_at: Option<Time>,
}

/// Follows one sortie.
#[derive(Debug)]
pub struct Follower {
    cfg: FollowConfig,
    mission: FollowMission,
    out: VecDeque<MavMessage>,
    events: VecDeque<Event>,
    last_hb: Option<Time>,
    lost: bool,
    lost_with_pump: bool,
    mode: Option<String>,
    custom_mode: Option<u32>,
    /// Left AUTO armed with the pump off: until then, an output that reads
    /// on (the mission's last ON item, reported after the mode change) is
    /// switched off too. A pilot's own ON after that is left alone.
    guard_off: Option<Time>,
    auto: bool,
    armed: bool,
    was_armed: bool,
    armed_since: Option<Time>,
    flown: Duration,
    current: Option<u16>,
    /// A point's dwell began in AUTO (its dwell item was current).
    states: Vec<PointState>,
    battery_v: Option<f32>,
    battery_pct: Option<u8>,
    position: Option<(f64, f64, f32)>,
    landed: Option<bool>,
    output_on: Option<bool>,
    off: Option<OffEpisode>,
    /// The dwell the link was lost in, when an OFF went out on its return:
    /// the vehicle's next current item tells whether the OFF met the dwell.
    suspect: Option<usize>,
    streams: VecDeque<StreamReq>,
    finished: bool,
    now: Time,
    /// The spans' local frame.
    frame: Option<crate::geodesy::LocalFrame>,
    /// The last metre of strip sprayed (area missions), and the last reported.
    area_m: Option<f64>,
    area_reported: Option<f64>,
}

/// ArduPilot mode names (Copter; Plane and Rover where they differ).
fn ardupilot_mode(vehicle: MavType, m: u32) -> String {
    let plane = matches!(vehicle, MavType::MAV_TYPE_FIXED_WING);
    let rover = matches!(
        vehicle,
        MavType::MAV_TYPE_GROUND_ROVER | MavType::MAV_TYPE_SURFACE_BOAT
    );
    let name = if plane {
        match m {
            0 => "MANUAL",
            5 => "FBWA",
            10 => "AUTO",
            11 => "RTL",
            12 => "LOITER",
            15 => "GUIDED",
            _ => "",
        }
    } else if rover {
        match m {
            0 => "MANUAL",
            4 => "HOLD",
            10 => "AUTO",
            11 => "RTL",
            12 => "SMART_RTL",
            15 => "GUIDED",
            _ => "",
        }
    } else {
        match m {
            0 => "STABILIZE",
            1 => "ACRO",
            2 => "ALT_HOLD",
            3 => "AUTO",
            4 => "GUIDED",
            5 => "LOITER",
            6 => "RTL",
            7 => "CIRCLE",
            9 => "LAND",
            16 => "POSHOLD",
            17 => "BRAKE",
            21 => "SMART_RTL",
            _ => "",
        }
    };
    if name.is_empty() {
        format!("mode {m}")
    } else {
        name.to_string()
    }
}

/// PX4 custom mode: main mode in bits 16-23, sub mode in 24-31.
fn px4_mode(m: u32) -> String {
    let main = (m >> 16) & 0xff;
    let sub = (m >> 24) & 0xff;
    let name = match (main, sub) {
        (1, _) => "MANUAL",
        (2, _) => "ALTCTL",
        (3, _) => "POSCTL",
        (4, 1) => "AUTO.READY",
        (4, 2) => "AUTO.TAKEOFF",
        (4, 3) => "AUTO.LOITER",
        (4, 4) => "AUTO.MISSION",
        (4, 5) => "AUTO.RTL",
        (4, 6) => "AUTO.LAND",
        (4, 8) => "AUTO.FOLLOW_TARGET",
        (4, 9) => "AUTO.PRECLAND",
        (5, _) => "ACRO",
        (6, _) => "OFFBOARD",
        (7, _) => "STABILIZED",
        _ => "",
    };
    if name.is_empty() {
        format!("mode {main}.{sub}")
    } else {
        name.to_string()
    }
}

/// The mode's name and whether it flies the mission.
pub fn mode_of(
    flavour: Flavour,
    vehicle: MavType,
    base: MavModeFlag,
    custom: u32,
) -> (String, bool) {
    match flavour {
        Flavour::ArduPilot => {
            let auto_no = if matches!(
                vehicle,
                MavType::MAV_TYPE_FIXED_WING
                    | MavType::MAV_TYPE_GROUND_ROVER
                    | MavType::MAV_TYPE_SURFACE_BOAT
            ) {
                10
            } else {
                3
            };
            (ardupilot_mode(vehicle, custom), custom == auto_no)
        }
        Flavour::Px4 => (px4_mode(custom), custom == (4 << 16 | 4 << 24)),
        Flavour::Generic => {
            let auto = base.contains(MavModeFlag::MAV_MODE_FLAG_AUTO_ENABLED);
            (
                if auto {
                    "AUTO".into()
                } else {
                    format!("mode {custom}")
                },
                auto,
            )
        }
    }
}

fn servo_value(s: &mavlink::dialects::ardupilotmega::SERVO_OUTPUT_RAW_DATA, i: u8) -> u16 {
    match i {
        1 => s.servo1_raw,
        2 => s.servo2_raw,
        3 => s.servo3_raw,
        4 => s.servo4_raw,
        5 => s.servo5_raw,
        6 => s.servo6_raw,
        7 => s.servo7_raw,
        8 => s.servo8_raw,
        9 => s.servo9_raw,
        10 => s.servo10_raw,
        11 => s.servo11_raw,
        12 => s.servo12_raw,
        13 => s.servo13_raw,
        14 => s.servo14_raw,
        15 => s.servo15_raw,
        _ => s.servo16_raw,
    }
}

fn nearer_on(v: f32, on: f32, off: f32) -> Option<bool> {
    if !v.is_finite() || !on.is_finite() || !off.is_finite() {
        return None;
    }
    Some((v - on).abs() < (v - off).abs())
}

impl Follower {
    /// Starts following; the stream requests go out at once.
    pub fn new(mission: FollowMission, cfg: FollowConfig, now: Time) -> Follower {
        let hz = |ms: u64| (ms * 1000) as f32;
        let mut wanted = vec![
            (msg_id::HEARTBEAT, hz(250)),
            (msg_id::MISSION_CURRENT, hz(250)),
            (msg_id::SYS_STATUS, hz(1000)),
            (msg_id::GLOBAL_POSITION_INT, hz(500)),
            (msg_id::EXTENDED_SYS_STATE, hz(1000)),
        ];
        match mission.probe {
            PumpProbe::Servo { .. } => wanted.push((msg_id::SERVO_OUTPUT_RAW, hz(250))),
            PumpProbe::Relay { .. } => wanted.push((msg_id::RELAY_STATUS, hz(250))),
            PumpProbe::Actuator { .. } => wanted.push((msg_id::ACTUATOR_OUTPUT_STATUS, hz(250))),
            PumpProbe::None => {}
        }
        let n = mission.points.len();
        let mut f = Follower {
            cfg,
            mission,
            out: VecDeque::new(),
            events: VecDeque::new(),
            last_hb: None,
            lost: false,
            lost_with_pump: false,
            mode: None,
            custom_mode: None,
            guard_off: None,
            auto: false,
            armed: false,
            was_armed: false,
            armed_since: None,
            flown: Duration::ZERO,
            current: None,
            states: vec![PointState::NotDone; n],
            battery_v: None,
            battery_pct: None,
            position: None,
            landed: None,
            output_on: None,
            off: None,
            suspect: None,
            streams: wanted
                .into_iter()
                .map(|(id, interval_us)| StreamReq {
                    id,
                    interval_us,
                    tries: 0,
                    sent_at: None,
                })
                .collect(),
            finished: false,
            now,
            frame: None,
            area_m: None,
            area_reported: None,
        };
        f.frame = f.mission.origin.map(|(lat, lon)| {
            crate::geodesy::LocalFrame::new(crate::scenario::model::Geodetic { lat, lon, alt: 0.0 })
        });
        f.send_stream_request(now);
        f
    }

    pub fn mission(&self) -> &FollowMission {
        &self.mission
    }

    pub fn poll_transmit(&mut self) -> Option<MavMessage> {
        self.out.pop_front()
    }

    pub fn poll_event(&mut self) -> Option<Event> {
        self.events.pop_front()
    }

    /// True once the vehicle landed and disarmed after flying, with no OFF pending.
    pub fn is_finished(&self) -> bool {
        self.finished
    }

    /// Point states as seen so far (sticky: a cut-short point stays cut short).
    pub fn point_states(&self) -> &[PointState] {
        &self.states
    }

    /// An OFF sent and not confirmed.
    pub fn off_pending(&self) -> bool {
        self.off.is_some()
    }

    /// The next time [`Follower::handle_timeout`] wants to run.
    pub fn poll_timeout(&self) -> Option<Time> {
        let mut t: Vec<Time> = Vec::new();
        if let Some(hb) = self.last_hb {
            if !self.lost {
                t.push(hb + self.cfg.heartbeat_loss);
            }
        }
        if let Some(ep) = &self.off {
            if !self.lost {
                match ep.last_sent {
                    Some(s) => t.push(s + self.cfg.off_repeat),
                    None => t.push(self.now),
                }
            }
            if !ep.warned {
                t.push(ep.since + self.cfg.unconfirmed_after);
            }
        }
        if let Some(s) = self.streams.front().and_then(|s| s.sent_at) {
            t.push(s + self.cfg.stream_wait);
        }
        t.into_iter().min()
    }

    pub fn status(&self, now: Time) -> Status {
        let flown = self.flown
            + self
                .armed_since
                .map_or(Duration::ZERO, |s| now.saturating_sub(s));
        Status {
            mode: self.mode.clone(),
            auto: self.auto,
            armed: self.armed,
            current: self.current,
            points_done: self
                .states
                .iter()
                .filter(|s| **s == PointState::Done)
                .count(),
            points_cut: self
                .states
                .iter()
                .filter(|s| **s == PointState::CutShort)
                .count(),
            points_total: self.states.len(),
            battery_v: self.battery_v,
            battery_pct: self.battery_pct,
            position: self.position,
            flown,
            pump_on: self.pump_on(),
            off_pending: self.off.is_some(),
            link_lost: self.lost,
        }
    }

    /// The point whose dwell the current item is in (ON, dwell or OFF item).
    fn dwell_point(&self) -> Option<usize> {
        let c = self.current?;
        self.mission
            .points
            .iter()
            .position(|p| p.on_seq <= c && c <= p.off_seq)
    }

    /// The pump as far as the follower can tell: what the output last read,
    /// or, when nothing reports it, whether the vehicle is in a dwell.
    fn pump_on(&self) -> bool {
        self.output_on.unwrap_or_else(|| self.mission_pump_on())
    }

    /// The pump is on by the mission's own progress: in a dwell, or past a
    /// stretch's ON and not past its OFF.
    fn mission_pump_on(&self) -> bool {
        self.dwell_point().is_some()
            || self.current.is_some_and(|c| {
                self.mission
                    .spans
                    .iter()
                    .any(|s| s.on_seq < c && c <= s.off_seq)
            })
    }

    /// The last metre of the sortie's strip sprayed so far (area missions).
    pub fn area_sprayed_m(&self) -> Option<f64> {
        self.area_m
    }

    /// Moves the last metre sprayed on: in AUTO, armed, the pump on, from
    /// the current item and the position projected on the strip side flown.
    fn track_area(&mut self) {
        if self.mission.spans.is_empty() {
            return;
        }
        let Some(c) = self.current else {
            return;
        };
        let mut best = self.area_m;
        if self.auto {
            // stretches whose OFF is behind were sprayed whole
            for s in self.mission.spans.iter().filter(|s| s.off_seq < c) {
                let end = s.start_m + s.len_m;
                if best.is_none_or(|b| end > b) {
                    best = Some(end);
                }
            }
        }
        if self.auto && self.armed && self.pump_on() {
            let at = match (self.frame, self.position) {
                (Some(f), Some((lat, lon, _))) => Some(f.latlon_to_pt(lat, lon)),
                _ => None,
            };
            if let Some(m) = self.mission.spans.iter().find_map(|s| s.sprayed_m(c, at)) {
                if best.is_none_or(|b| m > b) {
                    best = Some(m);
                }
            }
        }
        self.area_m = best;
    }

    /// Reports the last metre sprayed when it grew by [`AREA_EVENT_M`], or
    /// at all once spraying stopped.
    fn report_area(&mut self, now: Time) {
        let Some(m) = self.area_m else {
            return;
        };
        let grown = self.area_reported.is_none_or(|r| m > r + 1e-9);
        if !grown {
            return;
        }
        let spraying = self.auto && self.armed && self.pump_on();
        if !spraying || self.area_reported.is_none_or(|r| m >= r + AREA_EVENT_M) {
            self.area_reported = Some(m);
            self.events
                .push_back(Event::AreaSprayed { t: now, strip_m: m });
        }
    }

    fn command_long(&self, command: MavCmd, p: [f32; 7]) -> MavMessage {
        MavMessage::COMMAND_LONG(COMMAND_LONG_DATA {
            param1: p[0],
            param2: p[1],
            param3: p[2],
            param4: p[3],
            param5: p[4],
            param6: p[5],
            param7: p[6],
            command,
            target_system: self.cfg.target.system,
            target_component: self.cfg.target.component,
            confirmation: 0,
        })
    }

    fn send_stream_request(&mut self, now: Time) {
        let Some(front) = self.streams.front_mut() else {
            return;
        };
        front.tries += 1;
        front.sent_at = Some(now);
        let (id, us) = (front.id, front.interval_us);
        let m = self.command_long(
            MavCmd::MAV_CMD_SET_MESSAGE_INTERVAL,
            [id as f32, us, 0.0, 0.0, 0.0, 0.0, 0.0],
        );
        self.out.push_back(m);
    }

    fn next_stream(&mut self, now: Time) {
        self.streams.pop_front();
        self.send_stream_request(now);
    }

    fn send_off(&mut self, now: Time) {
        let Some(command) = MavCmd::from_u16(self.mission.off.command) else {
            return;
        };
        let m = self.command_long(command, self.mission.off.params);
        let Some(ep) = self.off.as_mut() else {
            return;
        };
        ep.attempts += 1;
        ep.last_sent = Some(now);
        let (reason, attempt) = (ep.reason.clone(), ep.attempts);
        self.out.push_back(m);
        self.events.push_back(Event::PumpOffSent {
            t: now,
            reason,
            attempt,
        });
    }

    /// Starts an OFF episode (unless one is under way) and marks the dwell
    /// under way cut short (after a lost link: once the vehicle's current
    /// item shows it was still in that dwell).
    fn trigger_off(&mut self, now: Time, reason: OffReason) {
        if let Some(k) = self.dwell_point() {
            if matches!(reason, OffReason::LinkLost { .. }) {
                self.suspect = Some(k);
            } else {
                self.cut(k, now, format!("{reason:?}"));
            }
        }
        if self.off.is_some() {
            return;
        }
        self.off = Some(OffEpisode {
            reason,
            since: now,
            last_sent: None,
            attempts: 0,
            warned: false,
        });
        if !self.lost {
            self.send_off(now);
        }
    }

    fn cut(&mut self, k: usize, now: Time, why: String) {
        if let Some(s) = self.states.get_mut(k) {
            if *s == PointState::NotDone {
                *s = PointState::CutShort;
                let p = &self.mission.points[k];
                self.events.push_back(Event::PointCutShort {
                    point: k,
                    id: p.id.clone(),
                    seq: p.dwell_seq,
                    t: now,
                    why,
                });
            }
        }
    }

    fn confirm(&mut self, now: Time, by: Confirmation) {
        if let Some(ep) = self.off.take() {
            self.events.push_back(Event::PumpOffConfirmed {
                t: now,
                by,
                after: now.saturating_sub(ep.since),
                attempts: ep.attempts,
            });
        }
        self.check_finished(now);
    }

    fn check_finished(&mut self, now: Time) {
        if self.finished || self.off.is_some() || !self.was_armed || self.armed {
            return;
        }
        let on_ground =
            self.landed.unwrap_or(true) || self.position.is_some_and(|(_, _, alt)| alt.abs() < 1.0);
        if on_ground {
            self.finished = true;
            self.events.push_back(Event::Finished { t: now });
        }
    }

    fn on_current(&mut self, now: Time, seq: u16) {
        if let Some(k) = self.suspect.take() {
            // still in (or before the end of) that dwell when the OFF went out: cut short;
            // past its OFF item: the dwell completed while the link was down
            if self.mission.points.get(k).is_some_and(|p| seq <= p.off_seq) {
                self.cut(
                    k,
                    now,
                    "pump switched off after the link was lost".to_string(),
                );
            }
        }
        if self.current == Some(seq) {
            return;
        }
        self.current = Some(seq);
        self.events.push_back(Event::Current { t: now, seq });
        if !self.auto {
            return;
        }
        let states = point_states(&self.mission, seq);
        for (k, s) in states.into_iter().enumerate() {
            if s == PointState::Done && self.states[k] == PointState::NotDone {
                self.states[k] = PointState::Done;
                let p = &self.mission.points[k];
                self.events.push_back(Event::PointDone {
                    point: k,
                    id: p.id.clone(),
                    seq: p.dwell_seq,
                    t: now,
                });
            }
        }
    }

    fn on_output(&mut self, now: Time, on: Option<bool>) {
        let Some(on) = on else {
            return;
        };
        self.output_on = Some(on);
        if !on && self.off.as_ref().is_some_and(|ep| ep.attempts > 0) {
            self.confirm(now, Confirmation::Output);
        }
        let guarded = self.guard_off.is_some_and(|until| now <= until);
        if on && guarded && self.armed && !self.auto && self.off.is_none() {
            self.guard_off = None;
            let mode = self.mode.clone().unwrap_or_default();
            self.trigger_off(now, OffReason::LeftAuto { mode });
        }
    }

    /// A message from the link.
    pub fn handle_message(&mut self, now: Time, from: Peer, msg: &MavMessage) {
        self.handle_message_inner(now, from, msg);
        self.track_area();
        self.report_area(self.now);
    }

    fn handle_message_inner(&mut self, now: Time, from: Peer, msg: &MavMessage) {
        self.now = self.now.max(now);
        let now = self.now;
        if from.system != self.cfg.target.system {
            return;
        }
        if let MavMessage::HEARTBEAT(hb) = msg {
            if from.component != self.cfg.target.component
                || hb.mavtype == MavType::MAV_TYPE_GCS
                || hb.autopilot == MavAutopilot::MAV_AUTOPILOT_INVALID
            {
                return;
            }
        }
        if self.lost {
            self.lost = false;
            let after = self
                .last_hb
                .map_or(Duration::ZERO, |h| now.saturating_sub(h));
            self.events.push_back(Event::LinkBack { t: now, after });
            // a vehicle that rebooted forgot the stream rates: ask again
            self.streams.clear();
            let hz = |ms: u64| (ms * 1000) as f32;
            let mut again = vec![
                (msg_id::HEARTBEAT, hz(250)),
                (msg_id::MISSION_CURRENT, hz(250)),
            ];
            match self.mission.probe {
                PumpProbe::Servo { .. } => again.push((msg_id::SERVO_OUTPUT_RAW, hz(250))),
                PumpProbe::Relay { .. } => again.push((msg_id::RELAY_STATUS, hz(250))),
                PumpProbe::Actuator { .. } => again.push((msg_id::ACTUATOR_OUTPUT_STATUS, hz(250))),
                PumpProbe::None => {}
            }
            self.streams
                .extend(again.into_iter().map(|(id, interval_us)| StreamReq {
                    id,
                    interval_us,
                    tries: 0,
                    sent_at: None,
                }));
            self.send_stream_request(now);
            if self.lost_with_pump {
                self.lost_with_pump = false;
                let silent = after;
                self.trigger_off(now, OffReason::LinkLost { silent });
            } else if self.off.is_some() {
                self.send_off(now);
            }
        }
        match msg {
            MavMessage::HEARTBEAT(hb) => {
                self.last_hb = Some(now);
                let (mode, auto) =
                    mode_of(self.cfg.flavour, hb.mavtype, hb.base_mode, hb.custom_mode);
                let armed = hb
                    .base_mode
                    .contains(MavModeFlag::MAV_MODE_FLAG_SAFETY_ARMED);
                let changed = self.custom_mode != Some(hb.custom_mode) || self.armed != armed;
                let was_auto = self.auto;
                let was_armed_now = self.armed;
                self.custom_mode = Some(hb.custom_mode);
                self.auto = auto;
                if armed && !self.armed {
                    self.armed_since = Some(now);
                    self.was_armed = true;
                }
                if !armed && self.armed {
                    if let Some(s) = self.armed_since.take() {
                        self.flown += now.saturating_sub(s);
                    }
                }
                self.armed = armed;
                if changed {
                    self.mode = Some(mode.clone());
                    self.events.push_back(Event::Vehicle {
                        t: now,
                        mode: mode.clone(),
                        auto,
                        armed,
                    });
                }
                if auto {
                    self.guard_off = None;
                }
                if was_auto && !auto && (armed || was_armed_now) {
                    let pump_on = self.pump_on() || self.mission_pump_on();
                    if let Some(k) = self.dwell_point() {
                        self.cut(k, now, format!("left AUTO for {mode}"));
                    }
                    // an output reading may lag the mission's ON item: the
                    // mission's own progress also counts
                    if pump_on {
                        self.trigger_off(now, OffReason::LeftAuto { mode });
                    } else if armed {
                        self.guard_off = Some(now + GUARD_OFF);
                    }
                } else if was_armed_now && !armed {
                    if let Some(k) = self.dwell_point() {
                        self.cut(k, now, "disarmed".to_string());
                    }
                    if self.pump_on() {
                        self.trigger_off(now, OffReason::Disarmed);
                    }
                }
                self.check_finished(now);
            }
            MavMessage::MISSION_CURRENT(m) => self.on_current(now, m.seq),
            MavMessage::MISSION_ITEM_REACHED(m) => {
                self.events.push_back(Event::Reached { t: now, seq: m.seq })
            }
            MavMessage::SYS_STATUS(s) => {
                self.battery_v =
                    (s.voltage_battery != u16::MAX).then(|| f32::from(s.voltage_battery) / 1000.0);
                self.battery_pct = u8::try_from(s.battery_remaining).ok().filter(|p| *p <= 100);
            }
            MavMessage::GLOBAL_POSITION_INT(p) => {
                self.position = Some((
                    f64::from(p.lat) / 1e7,
                    f64::from(p.lon) / 1e7,
                    p.relative_alt as f32 / 1000.0,
                ));
                self.check_finished(now);
            }
            MavMessage::EXTENDED_SYS_STATE(s) => {
                self.landed = match s.landed_state {
                    MavLandedState::MAV_LANDED_STATE_ON_GROUND => Some(true),
                    MavLandedState::MAV_LANDED_STATE_UNDEFINED => None,
                    _ => Some(false),
                };
                self.check_finished(now);
            }
            MavMessage::SERVO_OUTPUT_RAW(s) => {
                if let PumpProbe::Servo { channel, on, off } = self.mission.probe {
                    let port = (channel.saturating_sub(1)) / 16;
                    if s.port == port {
                        let v = servo_value(s, (channel - 1) % 16 + 1);
                        // 0 or 65535: the output is not reported
                        if v != 0 && v != u16::MAX {
                            self.on_output(now, nearer_on(f32::from(v), on, off));
                        }
                    }
                }
            }
            MavMessage::RELAY_STATUS(r) => {
                if let PumpProbe::Relay { instance } = self.mission.probe {
                    let bit = 1u16.checked_shl(u32::from(instance)).unwrap_or(0);
                    if bit != 0 && r.present & bit != 0 {
                        self.on_output(now, Some(r.on & bit != 0));
                    }
                }
            }
            MavMessage::ACTUATOR_OUTPUT_STATUS(a) => {
                if let PumpProbe::Actuator { output, on, off } = self.mission.probe {
                    let i = usize::from(output.saturating_sub(1));
                    let active = u32::try_from(i).ok().and_then(|i| 1u32.checked_shl(i));
                    if let (Some(v), Some(bit)) = (a.actuator.get(i), active) {
                        if a.active & bit != 0 || *v != 0.0 {
                            self.on_output(now, nearer_on(*v, on, off));
                        }
                    }
                }
            }
            MavMessage::COMMAND_ACK(a) => {
                if a.target_system != 0 && a.target_system != self.cfg.own.system {
                    return;
                }
                let id = a.command as u32;
                if id == MavCmd::MAV_CMD_SET_MESSAGE_INTERVAL as u32 {
                    if a.result != MavResult::MAV_RESULT_IN_PROGRESS
                        && self.streams.front().is_some_and(|s| s.sent_at.is_some())
                    {
                        self.next_stream(now);
                    }
                } else if id == u32::from(self.mission.off.command) {
                    let attempted = self.off.as_ref().is_some_and(|ep| ep.attempts > 0);
                    if !attempted {
                        return;
                    }
                    match a.result {
                        MavResult::MAV_RESULT_ACCEPTED => self.confirm(now, Confirmation::Ack),
                        MavResult::MAV_RESULT_IN_PROGRESS => {}
                        other => self.events.push_back(Event::PumpOffRefused {
                            t: now,
                            result: format!("{other:?}")
                                .trim_start_matches("MAV_RESULT_")
                                .to_lowercase(),
                        }),
                    }
                }
            }
            _ => {}
        }
    }

    /// Time passed: heartbeat loss, OFF repeats, stream request retries.
    pub fn handle_timeout(&mut self, now: Time) {
        self.now = self.now.max(now);
        let now = self.now;
        if let Some(hb) = self.last_hb {
            let silent = now.saturating_sub(hb);
            if !self.lost && silent > self.cfg.heartbeat_loss {
                self.lost = true;
                self.events.push_back(Event::LinkLost { t: now, silent });
                if self.pump_on() || self.off.is_some() {
                    self.lost_with_pump = self.off.is_none();
                }
            }
        }
        if let Some(ep) = self.off.as_mut() {
            if !ep.warned && now >= ep.since + self.cfg.unconfirmed_after {
                ep.warned = true;
                let (since, attempts) = (ep.since, ep.attempts);
                self.events.push_back(Event::PumpOffUnconfirmed {
                    t: now,
                    since,
                    attempts,
                });
            }
        }
        let due = self.off.as_ref().is_some_and(|ep| match ep.last_sent {
            Some(s) => now >= s + self.cfg.off_repeat,
            None => true,
        });
        if due && !self.lost {
            self.send_off(now);
        }
        if let Some(s) = self.streams.front().copied() {
            if s.sent_at.is_some_and(|at| now >= at + self.cfg.stream_wait) {
                if s.tries >= self.cfg.stream_tries {
                    self.next_stream(now);
                } else {
                    self.send_stream_request(now);
                }
            }
        }
    }
}

#[cfg(test)]
#[path = "follow_tests.rs"]
mod tests;
