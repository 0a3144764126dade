//! The thin tokio driver: moves the engine's messages over a `mavlink`
//! connection (UDP, TCP, serial), sends the GCS heartbeat at 1 Hz, finds the
//! vehicle by its heartbeat, reads parameters. The only part of `link` that
//! does I/O or reads a clock. Every wait is bounded; Ctrl-C cancels cleanly.

use super::engine::{Config, Flavour, Operation, Peer, Summary, Timing, Transfer, TransferError};
use mavlink::dialects::ardupilotmega::{
    MavAutopilot, MavMessage, MavModeFlag, MavParamType, MavState, MavType, HEARTBEAT_DATA,
    PARAM_REQUEST_READ_DATA,
};
use mavlink::{
    AsyncMavConnection, MAVLinkMessageRaw, MAVLinkV1MessageRaw, MAVLinkV2MessageRaw, MavHeader,
    MavlinkVersion, Message,
};
use std::collections::BTreeMap;
use std::future::Future;
use std::pin::Pin;
use std::sync::atomic::{AtomicBool, AtomicU8, Ordering};
use std::sync::Arc;
use std::time::Duration;
use tokio::sync::mpsc;
use tokio::time::Instant;

/// The `watch` loop (a child module: it moves the follower's messages over this link).
#[path = "watch.rs"]
pub mod watch;

/// The terrain loop (a child module: it moves a terrain load's messages over this link).
#[path = "terrain_link.rs"]
pub mod terrain_link;

/// How to reach the vehicle.
#[derive(Clone, Debug, PartialEq)]
pub struct LinkOptions {
    /// `udpin:HOST:PORT`, `udpout:`, `tcpin:`, `tcpout:`, `serial:PORT:BAUD`.
    pub url: String,
    /// Pick this system when several answer.
    pub target_system: Option<u8>,
    /// Speak MAVLink 1 whatever the vehicle speaks.
    pub mavlink1: bool,
    /// Longest wait for the vehicle's first heartbeat.
    pub heartbeat_timeout: Duration,
    pub timing: Timing,
    /// Record every message both ways, as the ground station saw it, in
    /// pymavlink's tlog format (8-byte big-endian µs timestamp + raw frame).
    /// Timestamps are the exact times handed to the engine, so a replay is exact.
    pub tlog: Option<std::path::PathBuf>,
}

/// The vehicle found by its heartbeat.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct VehicleInfo {
    pub peer: Peer,
    pub flavour: Flavour,
    /// Its heartbeat came in MAVLink 1 (or `--mavlink1`): answered in 1.
    pub mavlink1: bool,
    pub booting: bool,
}

/// A position the vehicle reported: degrees × 1e7 and metres AMSL.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Position {
    pub lat_e7: i32,
    pub lon_e7: i32,
    pub alt_m: f32,
}

/// Where a [`Position`] came from.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum PositionSource {
    /// `HOME_POSITION`: the vehicle's home.
    Home,
    /// `GLOBAL_POSITION_INT`: where it is now.
    Current,
}

#[derive(Debug, thiserror::Error)]
pub enum LinkError {
    #[error("{url}: cannot connect: {error}")]
    Connect { url: String, error: std::io::Error },
    #[error("no heartbeat from {url} within {secs} s: is the vehicle on, or does another program (QGroundControl, MAVProxy) hold the link? PX4 answers only the first ground station on each MAVLink instance (docs/autopilots.md: \"PX4: a MAVLink instance for sprayplan\")")]
    NoHeartbeat { url: String, secs: f64 },
    #[error("{url}: link lost: {error}")]
    Lost { url: String, error: String },
    #[error(transparent)]
    Transfer(#[from] TransferError),
    #[error(transparent)]
    Terrain(#[from] super::terrain::LoadError),
    #[error("interrupted (ctrl-c): {0} cancelled")]
    Interrupted(&'static str),
}

type Incoming = Result<(MavHeader, MavMessage, MavlinkVersion, Vec<u8>), String>;

/// The tlog writer: wall-clock µs at the origin plus engine time.
struct Tlog {
    out: std::io::BufWriter<std::fs::File>,
    base_us: u64,
}

type SharedTlog = Arc<std::sync::Mutex<Option<Tlog>>>;

fn record(tlog: &SharedTlog, now: Duration, bytes: &[u8]) {
    use std::io::Write;
    if let Ok(mut guard) = tlog.lock() {
        if let Some(t) = guard.as_mut() {
            let ts = t
                .base_us
                .saturating_add(u64::try_from(now.as_micros()).unwrap_or(u64::MAX));
            let _ = t.out.write_all(&ts.to_be_bytes());
            let _ = t.out.write_all(bytes);
            let _ = t.out.flush();
        }
    }
}

/// Engine time: whole microseconds since `origin`, so a recorded transcript replays exactly.
/// What woke a protocol loop ([`Link::wake`]), at link time `now`.
pub(super) enum Wake {
    Message {
        now: Duration,
        from: Peer,
        msg: Box<MavMessage>,
    },
    Deadline {
        now: Duration,
    },
    Interrupted {
        now: Duration,
    },
}

fn micros_since(origin: Instant) -> Duration {
    let us = u64::try_from(origin.elapsed().as_micros()).unwrap_or(u64::MAX);
    Duration::from_micros(us)
}

/// An open link to one vehicle.
pub struct Link {
    url: String,
    conn: Arc<mavlink::AsyncConnection<MavMessage>>,
    rx: mpsc::Receiver<Incoming>,
    origin: Instant,
    own: Peer,
    v1: Arc<AtomicBool>,
    seq: Arc<AtomicU8>,
    tasks: Vec<tokio::task::JoinHandle<()>>,
    tlog: SharedTlog,
    pub vehicle: VehicleInfo,
    opts: LinkOptions,
    /// The vehicle's last HOME_POSITION and GLOBAL_POSITION_INT seen.
    home: Option<Position>,
    /// The vehicle's current mission item (`MISSION_CURRENT`), when seen.
    current: Option<u16>,
    position: Option<Position>,
    /// A DEM answering terrain requests (`serve_terrain`).
    terrain: Option<terrain_link::TerrainFeed>,
}

impl Drop for Link {
    fn drop(&mut self) {
        for t in &self.tasks {
            t.abort();
        }
    }
}

const OWN: Peer = Peer {
    system: 255,
    component: 190,
};

async fn send_on(
    conn: &mavlink::AsyncConnection<MavMessage>,
    v1: bool,
    seq: &AtomicU8,
    own: Peer,
    msg: &MavMessage,
    tlog: (&SharedTlog, Duration),
) -> Result<(), String> {
    let header = MavHeader {
        system_id: u32::from(own.system),
        component_id: own.component,
        sequence: seq.fetch_add(1, Ordering::Relaxed),
    };
    let raw = if v1 {
        let mut r = MAVLinkV1MessageRaw::new();
        r.serialize_message(header, msg);
        MAVLinkMessageRaw::V1(r)
    } else {
        let mut r = MAVLinkV2MessageRaw::new();
        r.serialize_message(header, msg);
        MAVLinkMessageRaw::V2(r)
    };
    let bytes = match &raw {
        MAVLinkMessageRaw::V1(r) => r.raw_bytes(),
        MAVLinkMessageRaw::V2(r) => r.raw_bytes(),
    };
    record(tlog.0, tlog.1, bytes);
    conn.send_raw(&raw)
        .await
        .map(|_| ())
        .map_err(|e| e.to_string())
}

fn gcs_heartbeat() -> MavMessage {
    MavMessage::HEARTBEAT(HEARTBEAT_DATA {
        custom_mode: 0,
        mavtype: MavType::MAV_TYPE_GCS,
        autopilot: MavAutopilot::MAV_AUTOPILOT_INVALID,
        base_mode: MavModeFlag::empty(),
        system_status: MavState::MAV_STATE_ACTIVE,
        mavlink_version: 3,
    })
}

/// A parameter's value: PX4 sends integer parameters bytewise in the float
/// (22 arrives as a tiny denormal); ArduPilot sends them as float numbers.
fn param_number(v: f32, t: MavParamType) -> f32 {
    let integer = !matches!(
        t,
        MavParamType::MAV_PARAM_TYPE_REAL32 | MavParamType::MAV_PARAM_TYPE_REAL64
    );
    let looks_numeric = v == 0.0 || (v.fract() == 0.0 && v.abs() < 1e7);
    if integer && !looks_numeric {
        i32::from_le_bytes(v.to_le_bytes()) as f32
    } else {
        v
    }
}

impl Link {
    /// Connects, starts the 1 Hz GCS heartbeat, and waits (bounded) for the vehicle's heartbeat.
    pub async fn connect(opts: LinkOptions) -> Result<Link, LinkError> {
        let url = opts.url.clone();
        let mut conn = tokio::time::timeout(
            opts.heartbeat_timeout.max(Duration::from_secs(1)),
            mavlink::connect_async::<MavMessage>(&url),
        )
        .await
        .map_err(|_| LinkError::NoHeartbeat {
            url: url.clone(),
            secs: opts.heartbeat_timeout.as_secs_f64(),
        })?
        .map_err(|error| LinkError::Connect {
            url: url.clone(),
            error,
        })?;
        conn.set_allow_recv_any_version(true);
        let conn = Arc::new(conn);
        let (tx, rx) = mpsc::channel::<Incoming>(1024);
        let reader = {
            let conn = Arc::clone(&conn);
            tokio::spawn(async move {
                loop {
                    match conn.recv_raw().await {
                        Ok(raw) => {
                            let version = raw.version();
                            let parsed =
                                MavMessage::parse(version, raw.message_id(), raw.payload());
                            if let Ok(msg) = parsed {
                                let header = MavHeader {
                                    system_id: raw.system_id(),
                                    component_id: raw.component_id(),
                                    sequence: raw.sequence(),
                                };
                                let bytes = match &raw {
                                    MAVLinkMessageRaw::V1(r) => r.raw_bytes().to_vec(),
                                    MAVLinkMessageRaw::V2(r) => r.raw_bytes().to_vec(),
                                };
                                if tx.send(Ok((header, msg, version, bytes))).await.is_err() {
                                    return;
                                }
                            }
                        }
                        Err(mavlink::error::MessageReadError::Io(e))
                            if e.kind() != std::io::ErrorKind::WouldBlock =>
                        {
                            let _ = tx.send(Err(e.to_string())).await;
                            return;
                        }
                        Err(_) => {}
                    }
                }
            })
        };
        let v1 = Arc::new(AtomicBool::new(opts.mavlink1));
        let seq = Arc::new(AtomicU8::new(0));
        let origin = Instant::now();
        let tlog: SharedTlog = Arc::new(std::sync::Mutex::new(None));
        if let Some(path) = &opts.tlog {
            let file = std::fs::File::create(path).map_err(|error| LinkError::Connect {
                url: format!("{url} (tlog {})", path.display()),
                error,
            })?;
            let base_us = std::time::SystemTime::now()
                .duration_since(std::time::UNIX_EPOCH)
                .map_or(0, |d| u64::try_from(d.as_micros()).unwrap_or(0));
            if let Ok(mut g) = tlog.lock() {
                *g = Some(Tlog {
                    out: std::io::BufWriter::new(file),
                    base_us,
                });
            }
        }
        let heart = {
            let conn = Arc::clone(&conn);
            let v1 = Arc::clone(&v1);
            let seq = Arc::clone(&seq);
            let tlog = Arc::clone(&tlog);
            tokio::spawn(async move {
                let mut tick = tokio::time::interval(Duration::from_secs(1));
                loop {
                    tick.tick().await;
                    let _ = send_on(
                        &conn,
                        v1.load(Ordering::Relaxed),
                        &seq,
                        OWN,
                        &gcs_heartbeat(),
                        (&tlog, micros_since(origin)),
                    )
                    .await;
                }
            })
        };
        let mut link = Link {
            url,
            conn,
            rx,
            origin,
            own: OWN,
            v1,
            seq,
            tasks: vec![reader, heart],
            tlog,
            vehicle: VehicleInfo {
                peer: Peer {
                    system: 1,
                    component: 1,
                },
                flavour: Flavour::Generic,
                mavlink1: opts.mavlink1,
                booting: false,
            },
            opts,
            home: None,
            current: None,
            position: None,
            terrain: None,
        };
        link.vehicle = link.wait_heartbeat().await?;
        link.v1.store(link.vehicle.mavlink1, Ordering::Relaxed);
        Ok(link)
    }

    async fn wait_heartbeat(&mut self) -> Result<VehicleInfo, LinkError> {
        let until = Instant::now() + self.opts.heartbeat_timeout;
        let no_hb = || LinkError::NoHeartbeat {
            url: self.url.clone(),
            secs: self.opts.heartbeat_timeout.as_secs_f64(),
        };
        loop {
            let got = tokio::time::timeout_at(until, self.rx.recv()).await;
            let (header, msg, version, bytes) = match got {
                Err(_) => return Err(no_hb()),
                Ok(None) => return Err(no_hb()),
                Ok(Some(Err(error))) => {
                    return Err(LinkError::Lost {
                        url: self.url.clone(),
                        error,
                    })
                }
                Ok(Some(Ok(m))) => m,
            };
            record(&self.tlog, self.now(), &bytes);
            let MavMessage::HEARTBEAT(hb) = msg else {
                continue;
            };
            if hb.mavtype == MavType::MAV_TYPE_GCS
                || hb.autopilot == MavAutopilot::MAV_AUTOPILOT_INVALID
            {
                continue;
            }
            let Ok(system) = u8::try_from(header.system_id) else {
                continue;
            };
            if self.opts.target_system.is_some_and(|t| t != system) {
                continue;
            }
            let flavour = match hb.autopilot {
                MavAutopilot::MAV_AUTOPILOT_ARDUPILOTMEGA => Flavour::ArduPilot,
                MavAutopilot::MAV_AUTOPILOT_PX4 => Flavour::Px4,
                _ => Flavour::Generic,
            };
            return Ok(VehicleInfo {
                peer: Peer {
                    system,
                    component: header.component_id,
                },
                flavour,
                mavlink1: self.opts.mavlink1 || version == MavlinkVersion::V1,
                booting: hb.system_status == MavState::MAV_STATE_BOOT,
            });
        }
    }

    fn now(&self) -> Duration {
        micros_since(self.origin)
    }

    /// Waits for what wakes a protocol loop: the next message (recorded in
    /// the tlog, the vehicle's home and position noted), its `deadline`
    /// (link time), or Ctrl-C. A failed or closed link is the error.
    pub(super) async fn wake<F: Future>(
        &mut self,
        deadline: Duration,
        ctrl_c: &mut Pin<&mut F>,
    ) -> Result<Wake, LinkError> {
        let wake = self.origin + deadline;
        tokio::select! {
            got = self.rx.recv() => match got {
                Some(Ok((header, msg, _, bytes))) => {
                    let from = Peer {
                        system: u8::try_from(header.system_id).unwrap_or(0),
                        component: header.component_id,
                    };
                    let now = self.now();
                    record(&self.tlog, now, &bytes);
                    self.note(&header, &msg);
                    Ok(Wake::Message { now, from, msg: Box::new(msg) })
                }
                Some(Err(error)) => Err(LinkError::Lost { url: self.url.clone(), error }),
                None => Err(LinkError::Lost { url: self.url.clone(), error: "connection closed".into() }),
            },
            _ = tokio::time::sleep_until(wake) => Ok(Wake::Deadline { now: self.now().max(deadline) }),
            _ = ctrl_c.as_mut() => Ok(Wake::Interrupted { now: self.now() }),
        }
    }

    /// Remembers the vehicle's home and position when they pass by.
    fn note(&mut self, header: &MavHeader, msg: &MavMessage) {
        if u8::try_from(header.system_id).ok() != Some(self.vehicle.peer.system) {
            return;
        }
        match msg {
            MavMessage::HOME_POSITION(h) => {
                self.home = Some(Position {
                    lat_e7: h.latitude,
                    lon_e7: h.longitude,
                    alt_m: h.altitude as f32 / 1000.0,
                })
            }
            MavMessage::MISSION_CURRENT(c) => self.current = Some(c.seq),
            MavMessage::GLOBAL_POSITION_INT(g) if g.lat != 0 || g.lon != 0 => {
                self.position = Some(Position {
                    lat_e7: g.lat,
                    lon_e7: g.lon,
                    alt_m: g.alt as f32 / 1000.0,
                })
            }
            _ => {}
        }
    }

    /// The vehicle's home (`HOME_POSITION`, asked for with
    /// `MAV_CMD_REQUEST_MESSAGE` as QGroundControl does), or else where it is
    /// (`GLOBAL_POSITION_INT`); `None` when it sends neither. Bounded: at
    /// most 3 asks of `timeout` (at least 300 ms) each.
    pub async fn vehicle_home(&mut self) -> Result<Option<(Position, PositionSource)>, LinkError> {
        for (id, source) in [(242, PositionSource::Home), (33, PositionSource::Current)] {
            let got = |l: &Link| match source {
                PositionSource::Home => l.home,
                PositionSource::Current => l.position,
            };
            if got(self).is_none() {
                self.request_message(id, &|l: &Link| got(l).is_some())
                    .await?;
            }
            if let Some(p) = got(self) {
                return Ok(Some((p, source)));
            }
        }
        Ok(None)
    }

    /// The vehicle's current mission item (`MISSION_CURRENT`, asked for
    /// with `MAV_CMD_REQUEST_MESSAGE` when it does not stream it); `None`
    /// when it never says. Bounded as [`Link::request_message`].
    pub async fn mission_current(&mut self) -> Result<Option<u16>, LinkError> {
        // a fresh reading, not one from before
        self.current = None;
        self.request_message(42, &|l: &Link| l.current.is_some())
            .await?;
        Ok(self.current)
    }

    /// Asks for message `id` with `MAV_CMD_REQUEST_MESSAGE` until `seen`
    /// holds (what arrives meanwhile is noted): at most 3 asks of `timeout`
    /// (at least 300 ms) each.
    async fn request_message(
        &mut self,
        id: u32,
        seen: &dyn Fn(&Link) -> bool,
    ) -> Result<(), LinkError> {
        use mavlink::dialects::ardupilotmega::{MavCmd, COMMAND_LONG_DATA};
        let wait = self.opts.timing.timeout.max(Duration::from_millis(300));
        for _ in 0..3 {
            if seen(self) {
                return Ok(());
            }
            let ask = MavMessage::COMMAND_LONG(COMMAND_LONG_DATA {
                param1: id as f32,
                param2: 0.0,
                param3: 0.0,
                param4: 0.0,
                param5: 0.0,
                param6: 0.0,
                param7: 0.0,
                command: MavCmd::MAV_CMD_REQUEST_MESSAGE,
                target_system: self.vehicle.peer.system,
                target_component: self.vehicle.peer.component,
                confirmation: 0,
            });
            self.send(&ask, self.now()).await?;
            let until = Instant::now() + wait;
            while !seen(self) {
                if self.recv_noted(until).await?.is_none() {
                    break;
                }
            }
        }
        Ok(())
    }

    /// The next message before `until` (`None` when none came), recorded
    /// in the tlog and noted (home, position, current item).
    async fn recv_noted(&mut self, until: Instant) -> Result<Option<MavMessage>, LinkError> {
        match tokio::time::timeout_at(until, self.rx.recv()).await {
            Err(_) => Ok(None),
            Ok(None) => Err(LinkError::Lost {
                url: self.url.clone(),
                error: "connection closed".into(),
            }),
            Ok(Some(Err(error))) => Err(LinkError::Lost {
                url: self.url.clone(),
                error,
            }),
            Ok(Some(Ok((header, msg, _, bytes)))) => {
                record(&self.tlog, self.now(), &bytes);
                self.note(&header, &msg);
                Ok(Some(msg))
            }
        }
    }

    async fn send(&self, msg: &MavMessage, now: Duration) -> Result<(), LinkError> {
        send_on(
            &self.conn,
            self.v1.load(Ordering::Relaxed),
            &self.seq,
            self.own,
            msg,
            (&self.tlog, now),
        )
        .await
        .map_err(|error| LinkError::Lost {
            url: self.url.clone(),
            error,
        })
    }

    /// The engine configuration for this vehicle.
    pub fn config(&self) -> Config {
        Config {
            own: self.own,
            target: self.vehicle.peer,
            flavour: self.vehicle.flavour,
            timing: self.opts.timing,
            mavlink1: self.vehicle.mavlink1,
            booting: self.vehicle.booting,
        }
    }

    /// Runs one transfer to its end; `progress(done, total)` after each event.
    pub async fn run(
        &mut self,
        op: Operation,
        progress: &mut dyn FnMut(u16, u16),
    ) -> Result<Summary, LinkError> {
        let mut now = self.now();
        let mut engine = Transfer::new(op, self.config(), now)?;
        let ctrl_c = tokio::signal::ctrl_c();
        tokio::pin!(ctrl_c);
        loop {
            while let Some(m) = engine.poll_transmit() {
                self.send(&m, now).await?;
            }
            if let Some(outcome) = engine.take_outcome() {
                return outcome.map_err(LinkError::from);
            }
            let (done, total) = engine.progress();
            progress(done, total);
            // The engine always has a deadline while it runs; a second is a safe fallback.
            let deadline = engine
                .poll_timeout()
                .unwrap_or_else(|| self.now() + Duration::from_secs(1));
            match self.wake(deadline, &mut ctrl_c).await? {
                Wake::Message { now: t, from, msg } => {
                    now = t;
                    engine.handle_message(now, from, &msg);
                }
                Wake::Deadline { now: t } => {
                    now = t;
                    engine.handle_timeout(now);
                }
                Wake::Interrupted { now: t } => {
                    now = t;
                    engine.cancel(now);
                    while let Some(m) = engine.poll_transmit() {
                        let _ = self.send(&m, now).await;
                    }
                    return Err(LinkError::Interrupted(engine.kind().word()));
                }
            }
        }
    }

    /// Reads parameters by name (`PARAM_REQUEST_READ`): all asked at once,
    /// the unanswered asked again, at most 5 rounds; `None` for one the
    /// vehicle does not have (ArduPilot answers nothing for those).
    pub async fn read_params(
        &mut self,
        names: &[String],
    ) -> Result<BTreeMap<String, Option<f32>>, LinkError> {
        let mut out: BTreeMap<String, Option<f32>> =
            names.iter().map(|n| (n.clone(), None)).collect();
        let timing = self.opts.timing;
        let rounds = timing.retries.clamp(1, 5);
        let wait = timing.timeout.max(Duration::from_millis(200)) * 2;
        for _ in 0..rounds {
            let missing: Vec<String> = out
                .iter()
                .filter(|(_, v)| v.is_none())
                .map(|(n, _)| n.clone())
                .collect();
            if missing.is_empty() {
                break;
            }
            for name in &missing {
                let req = MavMessage::PARAM_REQUEST_READ(PARAM_REQUEST_READ_DATA {
                    param_index: -1,
                    target_system: self.vehicle.peer.system,
                    target_component: self.vehicle.peer.component,
                    param_id: name.as_str().into(),
                });
                self.send(&req, self.now()).await?;
            }
            let until = Instant::now() + wait;
            while out.values().any(Option::is_none) {
                let Some(msg) = self.recv_noted(until).await? else {
                    break;
                };
                if let MavMessage::PARAM_VALUE(p) = msg {
                    let id = p.param_id.to_str().unwrap_or("").trim_end_matches('\0');
                    if let Some(slot) = out.get_mut(id) {
                        *slot = Some(param_number(p.param_value, p.param_type));
                    }
                }
            }
        }
        Ok(out)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn px4_bytewise_integer_params_are_decoded_and_floats_kept() {
        let bytewise = f32::from_le_bytes(22i32.to_le_bytes());
        assert_eq!(
            param_number(bytewise, MavParamType::MAV_PARAM_TYPE_INT32),
            22.0
        );
        assert_eq!(param_number(22.0, MavParamType::MAV_PARAM_TYPE_INT32), 22.0);
        assert_eq!(param_number(0.5, MavParamType::MAV_PARAM_TYPE_REAL32), 0.5);
        assert_eq!(param_number(0.0, MavParamType::MAV_PARAM_TYPE_INT8), 0.0);
    }
}
