//! A simulated vehicle with ArduPilot or PX4 mission-protocol habits, and a
//! lossy link between it and an engine, all on simulated time (pure, seeded).
//! For tests and benchmarks; the Python mock autopilot plays the same part
//! over real sockets.

#![allow(deprecated)] // the vehicle asks with the legacy MISSION_REQUEST like ArduPilot

use super::engine::{Flavour, Peer, Time, Transfer};
use super::verify::{ardupilot_stores, px4_stores};
use super::wire::{item_from_legacy, item_from_wire, item_to_wire, mav_type};
use crate::mission::{MissionItem, MissionType};
use mavlink::dialects::ardupilotmega::{
    MavAutopilot, MavMessage, MavMissionResult, MavMissionType, MavModeFlag, MavState, MavType,
    HEARTBEAT_DATA, MISSION_ACK_DATA, MISSION_COUNT_DATA, MISSION_REQUEST_DATA,
    MISSION_REQUEST_INT_DATA,
};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use std::collections::{BTreeMap, VecDeque};
use std::time::Duration;

/// How the simulated vehicle behaves.
#[derive(Clone, Debug, PartialEq)]
pub struct VehicleConfig {
    pub personality: Flavour,
    pub id: Peer,
    /// Most items of one type it stores.
    pub capacity: usize,
    /// Answer the item with this seq with this error ack.
    pub error_at: Option<(u16, MavMissionResult)>,
    /// Corrupt this stored item (its y moves by 1000) so a read-back must catch it.
    pub corrupt: Option<u16>,
    /// Stay in MAV_STATE_BOOT (answering MISSION_COUNT with NO_SPACE) until this time.
    pub boot_until: Time,
    /// Stop answering after receiving this item (a reboot mid-transfer).
    pub silent_after: Option<u16>,
    /// Parameters answered to PARAM_REQUEST_READ (by name; others get no answer, like ArduPilot).
    pub params: Vec<(String, f32)>,
}

impl VehicleConfig {
    pub fn new(personality: Flavour) -> Self {
        VehicleConfig {
            personality,
            id: Peer {
                system: 1,
                component: 1,
            },
            capacity: if personality == Flavour::Px4 {
                500
            } else {
                700
            },
            error_at: None,
            corrupt: None,
            boot_until: Duration::ZERO,
            silent_after: None,
            params: Vec::new(),
        }
    }
}

#[derive(Clone, Debug)]
struct Receiving {
    mission_type: MissionType,
    count: u16,
    next: u16,
    items: Vec<MissionItem>,
    last_rx: Time,
    rerequest_at: Time,
    partner: Peer,
}

/// The vehicle side of the mission protocol.
#[derive(Clone, Debug)]
pub struct SimVehicle {
    pub cfg: VehicleConfig,
    store: [Vec<MissionItem>; 3],
    receiving: Option<Receiving>,
    /// Download in progress: (type, next expected request).
    sending: Option<(MissionType, u16)>,
    out: VecDeque<(Peer, MavMessage)>,
    next_heartbeat: Time,
    silent: bool,
    /// Requests sent, re-requests included.
    pub requests_sent: u32,
    /// Unrequested or out-of-order items received.
    pub stray_items: u32,
}

fn home_item() -> MissionItem {
    MissionItem {
        x: 473_970_000,
        y: 85_450_000,
        z: 488.0,
        ..MissionItem::new(0, 16)
    }
}

fn slot(t: MissionType) -> usize {
    usize::from(t.wire())
}

fn from_wire_type(t: MavMissionType) -> Option<MissionType> {
    match t {
        MavMissionType::MAV_MISSION_TYPE_MISSION => Some(MissionType::Mission),
        MavMissionType::MAV_MISSION_TYPE_FENCE => Some(MissionType::Fence),
        MavMissionType::MAV_MISSION_TYPE_RALLY => Some(MissionType::Rally),
        _ => None,
    }
}

impl SimVehicle {
    pub fn new(cfg: VehicleConfig) -> Self {
        let mut store: [Vec<MissionItem>; 3] = Default::default();
        if cfg.personality == Flavour::ArduPilot {
            store[0] = vec![home_item()];
        }
        SimVehicle {
            cfg,
            store,
            receiving: None,
            sending: None,
            out: VecDeque::new(),
            next_heartbeat: Duration::ZERO,
            silent: false,
            requests_sent: 0,
            stray_items: 0,
        }
    }

    /// What the vehicle holds of one type (ArduPilot: home at row 0).
    pub fn stored(&self, t: MissionType) -> &[MissionItem] {
        self.store.get(slot(t)).map_or(&[], Vec::as_slice)
    }

    pub fn poll_transmit(&mut self) -> Option<(Peer, MavMessage)> {
        self.out.pop_front()
    }

    pub fn poll_timeout(&self) -> Option<Time> {
        if self.silent {
            return None;
        }
        let mut t = self.next_heartbeat;
        if let Some(r) = &self.receiving {
            t = t.min(r.rerequest_at);
        }
        Some(t)
    }

    fn ardupilot(&self) -> bool {
        self.cfg.personality == Flavour::ArduPilot
    }

    fn rerequest_interval(&self) -> Duration {
        if self.ardupilot() {
            Duration::from_secs(1)
        } else {
            Duration::from_millis(250)
        }
    }

    fn give_up_after(&self) -> Duration {
        if self.ardupilot() {
            Duration::from_secs(8)
        } else {
            Duration::from_secs(5)
        }
    }

    fn send(&mut self, to: Peer, msg: MavMessage) {
        if !self.silent {
            self.out.push_back((to, msg));
        }
    }

    fn ack(&mut self, to: Peer, t: MissionType, r: MavMissionResult) {
        self.send(
            to,
            MavMessage::MISSION_ACK(MISSION_ACK_DATA {
                target_system: to.system,
                target_component: to.component,
                mavtype: r,
                mission_type: mav_type(t),
                opaque_id: 0,
            }),
        );
    }

    fn request(&mut self, to: Peer, t: MissionType, seq: u16) {
        self.requests_sent += 1;
        let msg = if self.ardupilot() {
            MavMessage::MISSION_REQUEST(MISSION_REQUEST_DATA {
                seq,
                target_system: to.system,
                target_component: to.component,
                mission_type: mav_type(t),
            })
        } else {
            MavMessage::MISSION_REQUEST_INT(MISSION_REQUEST_INT_DATA {
                seq,
                target_system: to.system,
                target_component: to.component,
                mission_type: mav_type(t),
            })
        };
        self.send(to, msg);
    }

    pub fn handle_timeout(&mut self, now: Time) {
        if self.silent {
            return;
        }
        if now >= self.next_heartbeat {
            let booting = now < self.cfg.boot_until;
            let autopilot = if self.ardupilot() {
                MavAutopilot::MAV_AUTOPILOT_ARDUPILOTMEGA
            } else {
                MavAutopilot::MAV_AUTOPILOT_PX4
            };
            self.send(
                Peer {
                    system: 0,
                    component: 0,
                },
                MavMessage::HEARTBEAT(HEARTBEAT_DATA {
                    custom_mode: 0,
                    mavtype: MavType::MAV_TYPE_QUADROTOR,
                    autopilot,
                    base_mode: MavModeFlag::empty(),
                    system_status: if booting {
                        MavState::MAV_STATE_BOOT
                    } else {
                        MavState::MAV_STATE_STANDBY
                    },
                    mavlink_version: 3,
                }),
            );
            self.next_heartbeat = now + Duration::from_secs(1);
        }
        let Some(r) = self.receiving.clone() else {
            return;
        };
        if now >= r.rerequest_at {
            if now.saturating_sub(r.last_rx) >= self.give_up_after() {
                self.receiving = None;
                if self.ardupilot() {
                    self.ack(
                        r.partner,
                        r.mission_type,
                        MavMissionResult::MAV_MISSION_OPERATION_CANCELLED,
                    );
                }
                return;
            }
            self.request(r.partner, r.mission_type, r.next);
            let next = now + self.rerequest_interval();
            if let Some(rr) = self.receiving.as_mut() {
                rr.rerequest_at = next;
            }
        }
    }

    pub fn handle_message(&mut self, now: Time, from: Peer, msg: &MavMessage) {
        if self.silent {
            return;
        }
        match msg {
            MavMessage::MISSION_COUNT(c) => {
                let Some(t) = from_wire_type(c.mission_type) else {
                    return;
                };
                if now < self.cfg.boot_until && self.ardupilot() {
                    return self.ack(from, t, MavMissionResult::MAV_MISSION_NO_SPACE);
                }
                if usize::from(c.count) > self.cfg.capacity {
                    return self.ack(from, t, MavMissionResult::MAV_MISSION_NO_SPACE);
                }
                if c.count == 0 {
                    if let Some(s) = self.store.get_mut(slot(t)) {
                        s.clear();
                    }
                    return self.ack(from, t, MavMissionResult::MAV_MISSION_ACCEPTED);
                }
                self.receiving = Some(Receiving {
                    mission_type: t,
                    count: c.count,
                    next: 0,
                    items: Vec::new(),
                    last_rx: now,
                    rerequest_at: now + self.rerequest_interval(),
                    partner: from,
                });
                self.request(from, t, 0);
            }
            MavMessage::MISSION_ITEM_INT(d) => {
                self.on_item(now, from, d.mission_type, item_from_wire(d));
            }
            // PX4 takes the float MISSION_ITEM in reply to MISSION_REQUEST_INT.
            MavMessage::MISSION_ITEM(d) if !self.ardupilot() => {
                self.on_item(now, from, d.mission_type, item_from_legacy(d));
            }
            MavMessage::PARAM_REQUEST_READ(r) => {
                let name = r
                    .param_id
                    .to_str()
                    .unwrap_or("")
                    .trim_end_matches('\0')
                    .to_string();
                let count = u16::try_from(self.cfg.params.len()).unwrap_or(u16::MAX);
                let found = self.cfg.params.iter().position(|(n, _)| *n == name);
                if let Some(i) = found {
                    let value = self.cfg.params.get(i).map_or(0.0, |p| p.1);
                    self.send(
                        from,
                        MavMessage::PARAM_VALUE(mavlink::dialects::ardupilotmega::PARAM_VALUE_DATA {
                            param_value: value,
                            param_count: count,
                            param_index: u16::try_from(i).unwrap_or(u16::MAX),
                            param_id: name.as_str().into(),
                            param_type:
                                mavlink::dialects::ardupilotmega::MavParamType::MAV_PARAM_TYPE_REAL32,
                        }),
                    );
                }
            }
            MavMessage::MISSION_REQUEST_LIST(l) => {
                let Some(t) = from_wire_type(l.mission_type) else {
                    return;
                };
                let count = u16::try_from(self.stored(t).len()).unwrap_or(u16::MAX);
                self.sending = Some((t, 0));
                self.send(
                    from,
                    MavMessage::MISSION_COUNT(MISSION_COUNT_DATA {
                        count,
                        target_system: from.system,
                        target_component: from.component,
                        mission_type: mav_type(t),
                        opaque_id: 0,
                    }),
                );
            }
            MavMessage::MISSION_REQUEST_INT(r) => {
                self.on_request(from, r.mission_type, r.seq);
            }
            MavMessage::MISSION_REQUEST(r) => {
                self.on_request(from, r.mission_type, r.seq);
            }
            MavMessage::MISSION_CLEAR_ALL(c) => {
                let Some(t) = from_wire_type(c.mission_type) else {
                    return;
                };
                let home = self.ardupilot() && t == MissionType::Mission;
                if let Some(s) = self.store.get_mut(slot(t)) {
                    s.clear();
                    if home {
                        s.push(home_item());
                    }
                }
                self.ack(from, t, MavMissionResult::MAV_MISSION_ACCEPTED);
            }
            MavMessage::MISSION_ACK(a) => {
                if let (Some((t, _)), Some(at)) = (self.sending, from_wire_type(a.mission_type)) {
                    if t == at {
                        self.sending = None;
                    }
                }
            }
            _ => {}
        }
    }

    fn on_request(&mut self, from: Peer, t: MavMissionType, seq: u16) {
        let Some(t) = from_wire_type(t) else {
            return;
        };
        if !self.ardupilot() {
            // PX4 aborts a download on a request that is neither the expected nor the previous one.
            match self.sending {
                Some((st, expected)) if st == t => {
                    if seq != expected && seq.checked_add(1) != Some(expected) {
                        self.sending = None;
                        return self.ack(from, t, MavMissionResult::MAV_MISSION_ERROR);
                    }
                    if seq == expected {
                        self.sending = Some((st, expected.saturating_add(1)));
                    }
                }
                _ => return,
            }
        }
        let Some(mut item) = self.stored(t).get(usize::from(seq)).copied() else {
            return;
        };
        if !self.ardupilot() {
            item = px4_stores(&item); // format_mavlink_mission_item
        }
        if let Some(w) = item_to_wire(&item, seq, t, (from.system, from.component)) {
            self.send(from, MavMessage::MISSION_ITEM_INT(w));
        }
    }

    fn on_item(&mut self, now: Time, from: Peer, wire_type: MavMissionType, d: MissionItem) {
        let Some(mut r) = self.receiving.clone() else {
            return;
        };
        if from_wire_type(wire_type) != Some(r.mission_type) {
            return;
        }
        if d.seq != r.next {
            self.stray_items += 1;
            if self.ardupilot() {
                self.ack(
                    from,
                    r.mission_type,
                    MavMissionResult::MAV_MISSION_INVALID_SEQUENCE,
                );
            }
            return;
        }
        if let Some((seq, result)) = self.cfg.error_at {
            if seq == d.seq {
                self.receiving = None;
                return self.ack(from, r.mission_type, result);
            }
        }
        let cmd = d.command;
        if !self.ardupilot() && matches!(cmd, 181 | 183 | 216) {
            self.receiving = None;
            return self.ack(
                from,
                r.mission_type,
                MavMissionResult::MAV_MISSION_UNSUPPORTED,
            );
        }
        let mut item = d;
        if self.ardupilot() {
            item = ardupilot_stores(&item);
            if r.mission_type == MissionType::Mission && d.seq == 0 {
                item = home_item();
            }
        }
        r.items.push(item);
        r.next = r.next.saturating_add(1);
        r.last_rx = now;
        r.rerequest_at = now + self.rerequest_interval();
        if self.cfg.silent_after == Some(d.seq) {
            self.silent = true;
            self.receiving = None;
            return;
        }
        if r.next >= r.count {
            let mut items = std::mem::take(&mut r.items);
            if let Some(c) = self.cfg.corrupt {
                if let Some(it) = items.get_mut(usize::from(c)) {
                    it.y += 1000;
                }
            }
            if let Some(s) = self.store.get_mut(slot(r.mission_type)) {
                *s = items;
            }
            self.receiving = None;
            self.ack(from, r.mission_type, MavMissionResult::MAV_MISSION_ACCEPTED);
        } else {
            let (t, next) = (r.mission_type, r.next);
            self.receiving = Some(r);
            self.request(from, t, next);
        }
    }
}

/// Faults on the simulated link.
#[derive(Clone, Copy, Debug, PartialEq, Default)]
pub struct Faults {
    /// Probability a message to the vehicle is lost.
    pub loss_up: f64,
    /// Probability a message to the ground station is lost.
    pub loss_down: f64,
    /// Probability a message is delivered twice.
    pub duplicate: f64,
    /// One-way delay.
    pub delay: Duration,
    /// Extra random delay, uniform in [0, jitter].
    pub jitter: Duration,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Dir {
    ToVehicle,
    ToGcs,
}

/// A ground-station engine and a simulated vehicle joined by a faulty link.
#[derive(Debug)]
pub struct Harness {
    pub vehicle: SimVehicle,
    pub gcs: Peer,
    faults: Faults,
    rng: ChaCha8Rng,
    now: Time,
    counter: u64,
    in_flight: BTreeMap<(Time, u64), (Dir, MavMessage)>,
    /// Every message put on the link (before faults), with its time.
    pub trace: Vec<(Time, Dir, MavMessage)>,
}

impl Harness {
    pub fn new(vehicle: SimVehicle, faults: Faults, seed: u64) -> Self {
        Harness {
            vehicle,
            gcs: Peer {
                system: 255,
                component: 190,
            },
            faults,
            rng: ChaCha8Rng::seed_from_u64(seed),
            now: Duration::ZERO,
            counter: 0,
            in_flight: BTreeMap::new(),
            trace: Vec::new(),
        }
    }

    pub fn now(&self) -> Time {
        self.now
    }

    fn put(&mut self, dir: Dir, msg: MavMessage) {
        self.trace.push((self.now, dir, msg.clone()));
        let loss = match dir {
            Dir::ToVehicle => self.faults.loss_up,
            Dir::ToGcs => self.faults.loss_down,
        };
        let copies = if self.rng.random_bool(self.faults.duplicate.clamp(0.0, 1.0)) {
            2
        } else {
            1
        };
        for _ in 0..copies {
            if self.rng.random_bool(loss.clamp(0.0, 1.0)) {
                continue;
            }
            let jitter = if self.faults.jitter.is_zero() {
                Duration::ZERO
            } else {
                self.faults.jitter.mul_f64(self.rng.random::<f64>())
            };
            let at = self.now + self.faults.delay + jitter;
            self.counter += 1;
            self.in_flight
                .insert((at, self.counter), (dir, msg.clone()));
        }
    }

    fn flush(&mut self, engine: &mut Transfer) {
        while let Some(m) = engine.poll_transmit() {
            self.put(Dir::ToVehicle, m);
        }
        while let Some((_, m)) = self.vehicle.poll_transmit() {
            self.put(Dir::ToGcs, m);
        }
    }

    /// Runs until the engine is done or `limit` of simulated time passes;
    /// returns whether it finished. At most `limit / 1 µs` steps, so it always ends.
    pub fn run(&mut self, engine: &mut Transfer, limit: Duration) -> bool {
        let end = self.now + limit;
        let max_steps = 2_000_000u32;
        for _ in 0..max_steps {
            self.flush(engine);
            if engine.is_done() {
                return true;
            }
            let mut next = end;
            if let Some((&(t, _), _)) = self.in_flight.first_key_value() {
                next = next.min(t);
            }
            if let Some(t) = engine.poll_timeout() {
                next = next.min(t);
            }
            if let Some(t) = self.vehicle.poll_timeout() {
                next = next.min(t);
            }
            self.now = self.now.max(next);
            if self.now >= end {
                return engine.is_done();
            }
            if let Some(entry) = self.in_flight.first_entry() {
                if entry.key().0 <= self.now {
                    let (dir, msg) = entry.remove();
                    match dir {
                        Dir::ToVehicle => self.vehicle.handle_message(self.now, self.gcs, &msg),
                        Dir::ToGcs => engine.handle_message(self.now, self.vehicle.cfg.id, &msg),
                    }
                    continue;
                }
            }
            if engine.poll_timeout().is_some_and(|t| t <= self.now) {
                engine.handle_timeout(self.now);
            }
            if self.vehicle.poll_timeout().is_some_and(|t| t <= self.now) {
                self.vehicle.handle_timeout(self.now);
            }
        }
        engine.is_done()
    }
}
