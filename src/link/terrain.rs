//! Terrain data for ArduPilot: the vehicle's `TERRAIN_REQUEST`s answered
//! with `TERRAIN_DATA` from a DEM, and the load of a terrain-frame mission
//! watched through `TERRAIN_CHECK` / `TERRAIN_REPORT` until the vehicle holds
//! the ground under every item and nothing is pending. A state machine in the
//! engine's shape (no I/O, no clock): [`Load::handle_message`],
//! [`Load::handle_timeout`] in; [`Load::poll_transmit`],
//! [`Load::poll_timeout`], [`Load::outcome`] out. [`Server`] alone answers
//! requests (for `watch --dem` during the flight).
//!
//! The grid is ArduPilot's (`libraries/AP_Terrain`): a grid block holds
//! 28 × 32 points (`x` north, `y` east) at `TERRAIN_SPACING` metres, sent as
//! 7 × 8 sub-blocks of 4 × 4 points; bit `y/4 + 8·(x/4)` of the 56-bit mask
//! stands for the sub-block at `(x, y)`. Blocks start on whole degrees
//! (the floor of the latitude and longitude) and repeat every 24 points
//! north and 28 points east, so neighbours overlap by one 4-point row.
//! Positions use ArduPilot's flat-earth `Location` maths
//! (`get_distance_NE`, `offset`), in single precision as its float builds.
//!
//! A point is at the grid position the vehicle itself computes for it, the
//! inverse of `calculate_grid_info` from the whole-degree reference, so the
//! heights it interpolates are the DEM's under the place it means. Heights
//! go as whole metres (`TERRAIN_DATA` carries `int16`), rounded to nearest.
//! A sub-block with a point the DEM does not know is not sent (no made-up
//! ground): ArduPilot then keeps asking for it, counts it pending and does
//! not arm; the load fails naming the block.

use super::engine::{Peer, Time};
use crate::mission::MissionItem;
use mavlink::dialects::ardupilotmega::{
    MavMessage, TERRAIN_CHECK_DATA, TERRAIN_DATA_DATA, TERRAIN_REQUEST_DATA,
};
use std::collections::{BTreeMap, VecDeque};
use std::time::Duration;

/// The ground under a place: metres above mean sea level, `None` where unknown.
pub trait TerrainSource {
    fn elevation(&self, lat_deg: f64, lon_deg: f64) -> Option<f64>;
}

pub use crate::terrain::grid::*;

/// The 16 heights of sub-block `bit` of a block, `data[4·x + y]` as
/// `TERRAIN_DATA` carries them; `Err` with the first point the DEM does not
/// know (or whose height does not fit an `int16`).
pub fn sub_block(
    src: &dyn TerrainSource,
    corner: (i32, i32),
    spacing: u16,
    bit: u8,
) -> Result<[i16; 16], (f64, f64)> {
    let (x0, y0) = bit_origin(bit);
    let mut data = [0i16; 16];
    for x in 0..MAVLINK_SIZE {
        for y in 0..MAVLINK_SIZE {
            let (lat, lon) = grid_point(corner, spacing, x0 + x, y0 + y);
            let h = src
                .elevation(lat, lon)
                .filter(|h| h.is_finite())
                .map(f64::round)
                .filter(|h| (f64::from(i16::MIN)..=f64::from(i16::MAX)).contains(h))
                .ok_or((lat, lon))?;
            data[(x * MAVLINK_SIZE + y) as usize] = h as i16;
        }
    }
    Ok(data)
}

/// A grid block (its corner and spacing) with sub-blocks the DEM could not fill.
#[derive(Clone, Debug, PartialEq)]
pub struct Gap {
    pub lat_e7: i32,
    pub lon_e7: i32,
    pub spacing: u16,
    /// The mask bits that were asked for and could not be answered.
    pub bits: u64,
    /// A point of them the DEM does not know (degrees).
    pub point: (f64, f64),
}

/// What a [`Server`] did.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct ServeStats {
    /// `TERRAIN_REQUEST`s received.
    pub requests: u32,
    /// `TERRAIN_DATA` messages sent.
    pub data_sent: u32,
    /// Distinct grid blocks asked for.
    pub blocks: u32,
    /// The grid spacing of the last request.
    pub spacing: Option<u16>,
    /// Lowest and highest height sent (metres).
    pub heights: Option<(i16, i16)>,
    /// Blocks with sub-blocks outside the DEM, by (lat, lon, spacing).
    pub gaps: BTreeMap<(i32, i32, u16), Gap>,
}

/// Answers `TERRAIN_REQUEST`s from a DEM, as a ground station does.
#[derive(Clone, Debug)]
pub struct Server {
    /// Who the vehicle is (requests from anyone else are ignored).
    pub target: Peer,
    /// A sub-block is not sent twice within this time (a duplicated request).
    pub resend_after: Duration,
    sent_at: BTreeMap<(i32, i32, u16, u8), Time>,
    seen: BTreeMap<(i32, i32, u16), ()>,
    pub stats: ServeStats,
}

impl Server {
    pub fn new(target: Peer) -> Server {
        Server {
            target,
            resend_after: Duration::from_millis(500),
            sent_at: BTreeMap::new(),
            seen: BTreeMap::new(),
            stats: ServeStats::default(),
        }
    }

    /// The `TERRAIN_DATA` answering `msg` when it is the vehicle's
    /// `TERRAIN_REQUEST` (nothing otherwise). Returns whether it was a
    /// request and the bits it asked for that cannot be answered.
    pub fn handle(
        &mut self,
        now: Time,
        from: Peer,
        msg: &MavMessage,
        src: &dyn TerrainSource,
        out: &mut VecDeque<MavMessage>,
    ) -> Option<u64> {
        let MavMessage::TERRAIN_REQUEST(req) = msg else {
            return None;
        };
        if from.system != self.target.system || req.grid_spacing == 0 {
            return None;
        }
        Some(self.answer(now, req, src, out))
    }

    fn answer(
        &mut self,
        now: Time,
        req: &TERRAIN_REQUEST_DATA,
        src: &dyn TerrainSource,
        out: &mut VecDeque<MavMessage>,
    ) -> u64 {
        let key = (req.lat, req.lon, req.grid_spacing);
        self.stats.requests = self.stats.requests.saturating_add(1);
        self.stats.spacing = Some(req.grid_spacing);
        if self.seen.insert(key, ()).is_none() {
            self.stats.blocks = self.stats.blocks.saturating_add(1);
        }
        let corner = (req.lat, req.lon);
        let mut missing = 0u64;
        for bit in 0..(BLOCK_MUL_X * BLOCK_MUL_Y) as u8 {
            if req.mask & (1u64 << bit) == 0 {
                continue;
            }
            let k = (req.lat, req.lon, req.grid_spacing, bit);
            if self
                .sent_at
                .get(&k)
                .is_some_and(|t| now.saturating_sub(*t) < self.resend_after)
            {
                continue;
            }
            match sub_block(src, corner, req.grid_spacing, bit) {
                Ok(data) => {
                    for h in data {
                        self.stats.heights = Some(match self.stats.heights {
                            None => (h, h),
                            Some((lo, hi)) => (lo.min(h), hi.max(h)),
                        });
                    }
                    self.sent_at.insert(k, now);
                    self.stats.data_sent = self.stats.data_sent.saturating_add(1);
                    out.push_back(MavMessage::TERRAIN_DATA(TERRAIN_DATA_DATA {
                        lat: req.lat,
                        lon: req.lon,
                        grid_spacing: req.grid_spacing,
                        data,
                        gridbit: bit,
                    }));
                }
                Err(point) => {
                    missing |= 1u64 << bit;
                    let gap = self.stats.gaps.entry(key).or_insert(Gap {
                        lat_e7: req.lat,
                        lon_e7: req.lon,
                        spacing: req.grid_spacing,
                        bits: 0,
                        point,
                    });
                    gap.bits |= 1u64 << bit;
                }
            }
        }
        missing
    }
}

/// One place whose ground the vehicle must hold.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Check {
    /// The mission item (0: home).
    pub seq: u16,
    pub lat_e7: i32,
    pub lon_e7: i32,
}

/// The places of a mission to check: every item with a position (NAV
/// commands in a global frame), one check per distinct place.
pub fn checks_for(items: &[MissionItem]) -> Vec<Check> {
    let mut out: Vec<Check> = Vec::new();
    for (i, it) in items.iter().enumerate() {
        let global = matches!(it.frame, 0 | 3 | 5 | 6 | 10 | 11);
        if it.command > 95 || !global || (it.x == 0 && it.y == 0) {
            continue;
        }
        if out.iter().any(|c| c.lat_e7 == it.x && c.lon_e7 == it.y) {
            continue;
        }
        out.push(Check {
            seq: u16::try_from(i).unwrap_or(u16::MAX),
            lat_e7: it.x,
            lon_e7: it.y,
        });
    }
    out
}

/// Whether a mission has items in a terrain frame (`MAV_FRAME_GLOBAL_TERRAIN_ALT`, `_INT`).
pub fn uses_terrain_frame(items: &[MissionItem]) -> bool {
    items.iter().any(|it| matches!(it.frame, 10 | 11))
}

/// What a terrain-frame mission relies on in ArduPilot: terrain data
/// (`TERRAIN_ENABLE = 1`) or a downward rangefinder used for waypoints
/// (`WPNAV_RFND_USE = 1` with `RNGFND1_TYPE` ≠ 0 and `RNGFND1_ORIENT` 25).
pub const TERRAIN_PARAMS: [&str; 4] = [
    "TERRAIN_ENABLE",
    "WPNAV_RFND_USE",
    "RNGFND1_TYPE",
    "RNGFND1_ORIENT",
];

/// `Err` with the reason when the vehicle's parameters (`None`: it has no
/// such parameter) can fly a terrain-frame mission neither way.
pub fn terrain_params_hold(value_of: &dyn Fn(&str) -> Option<f32>) -> Result<(), String> {
    let is = |n: &str, v: f32| value_of(n).is_some_and(|x| (x - v).abs() < 1e-4);
    let terrain = is("TERRAIN_ENABLE", 1.0);
    let rangefinder = is("WPNAV_RFND_USE", 1.0)
        && value_of("RNGFND1_TYPE").is_some_and(|t| t.abs() >= 1e-4)
        && is("RNGFND1_ORIENT", 25.0);
    if terrain || rangefinder {
        return Ok(());
    }
    let show = |n: &str| match value_of(n) {
        Some(v) => format!("{n} = {v}"),
        None => format!("no {n}"),
    };
    Err(format!(
        "a terrain-frame mission needs TERRAIN_ENABLE = 1 (terrain data), or WPNAV_RFND_USE = 1 with a downward rangefinder (RNGFND1_TYPE set, RNGFND1_ORIENT = 25): vehicle has {}",
        TERRAIN_PARAMS.map(show).join(", ")
    ))
}

/// Timing of a [`Load`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LoadTiming {
    /// `TERRAIN_CHECK`s go out this often for the places not loaded yet.
    pub check_every: Duration,
    /// At most this many checks a round.
    pub checks_per_round: usize,
    /// Give up when nothing moves forward for this long.
    pub stall: Duration,
    /// Give up when the vehicle answers no `TERRAIN_CHECK` within this time.
    pub no_report: Duration,
    /// Give up when the vehicle asked this many times for a block only for
    /// sub-blocks the DEM cannot fill (it re-asks every 2 s).
    pub gap_requests: u32,
}

impl Default for LoadTiming {
    fn default() -> Self {
        LoadTiming {
            check_every: Duration::from_millis(1000),
            checks_per_round: 8,
            stall: Duration::from_secs(20),
            no_report: Duration::from_secs(6),
            gap_requests: 3,
        }
    }
}

/// A finished load.
#[derive(Clone, Debug, PartialEq)]
pub struct LoadSummary {
    /// Places checked (distinct item positions).
    pub places: usize,
    pub elapsed: Duration,
    pub stats: ServeStats,
    /// 4 × 4 sub-blocks the vehicle holds in memory (its last `TERRAIN_REPORT`).
    pub vehicle_loaded: u16,
    /// `TERRAIN_CHECK`s sent.
    pub checks_sent: u32,
}

/// Why a load failed. One line, lower case.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum LoadError {
    #[error("terrain: the vehicle answered no TERRAIN_CHECK within {secs} s: terrain is off (TERRAIN_ENABLE 0) or not in this firmware")]
    NoReport { secs: u64 },
    #[error("terrain: the DEM does not cover what the vehicle asks for: {bits} of the 56 sub-blocks of the grid block at {lat:.7}, {lon:.7} (TERRAIN_SPACING {spacing} m), e.g. no ground at {point_lat:.7}, {point_lon:.7}; ArduPilot keeps them pending and will not arm (\"waiting for terrain data\"): use a DEM that covers the grid blocks around the field, or a larger TERRAIN_SPACING")]
    Uncovered {
        bits: u32,
        lat: f64,
        lon: f64,
        spacing: u16,
        point_lat: f64,
        point_lon: f64,
    },
    #[error("terrain: nothing moved for {secs} s: the vehicle holds the ground of {loaded} of {total} mission places (item {first_seq} not), {pending} sub-blocks pending")]
    Stalled {
        secs: u64,
        loaded: usize,
        total: usize,
        first_seq: u16,
        pending: u16,
    },
    #[error("terrain: cancelled")]
    Cancelled,
}

#[derive(Clone, Copy, Debug)]
struct Place {
    check: Check,
    loaded: bool,
}

/// Loading the ground of a mission into ArduPilot's terrain database.
pub struct Load<'a> {
    src: &'a dyn TerrainSource,
    target: Peer,
    timing: LoadTiming,
    server: Server,
    places: Vec<Place>,
    out: VecDeque<MavMessage>,
    start: Time,
    next_round: Time,
    progress_at: Time,
    /// The last `TERRAIN_REPORT`: (pending, loaded).
    report: Option<(u16, u16)>,
    /// Where the round-robin of checks goes on.
    cursor: usize,
    /// Requests in a row for a block asking only for sub-blocks the DEM lacks.
    gap_asks: BTreeMap<(i32, i32, u16), u32>,
    checks_sent: u32,
    outcome: Option<Result<LoadSummary, LoadError>>,
}

impl<'a> Load<'a> {
    /// Starts at `now`: the places are checked at once.
    pub fn new(
        src: &'a dyn TerrainSource,
        target: Peer,
        checks: Vec<Check>,
        timing: LoadTiming,
        now: Time,
    ) -> Load<'a> {
        let mut l = Load {
            src,
            target,
            timing,
            server: Server::new(target),
            places: checks
                .into_iter()
                .map(|check| Place {
                    check,
                    loaded: false,
                })
                .collect(),
            out: VecDeque::new(),
            start: now,
            next_round: now,
            progress_at: now,
            report: None,
            cursor: 0,
            gap_asks: BTreeMap::new(),
            checks_sent: 0,
            outcome: None,
        };
        l.handle_timeout(now);
        l
    }

    pub fn poll_transmit(&mut self) -> Option<MavMessage> {
        self.out.pop_front()
    }

    /// When [`Self::handle_timeout`] should next be called; `None` once done.
    pub fn poll_timeout(&self) -> Option<Time> {
        if self.outcome.is_some() {
            return None;
        }
        let no_report = self.start + self.timing.no_report;
        let stall = self.progress_at + self.timing.stall;
        let mut t = self.next_round.min(stall);
        if self.report.is_none() {
            t = t.min(no_report);
        }
        Some(t)
    }

    pub fn outcome(&self) -> Option<&Result<LoadSummary, LoadError>> {
        self.outcome.as_ref()
    }

    pub fn take_outcome(&mut self) -> Option<Result<LoadSummary, LoadError>> {
        self.outcome.take()
    }

    pub fn is_done(&self) -> bool {
        self.outcome.is_some()
    }

    /// (places loaded, places), for a progress bar.
    pub fn progress(&self) -> (usize, usize) {
        (
            self.places.iter().filter(|p| p.loaded).count(),
            self.places.len(),
        )
    }

    /// What was served so far.
    pub fn stats(&self) -> &ServeStats {
        &self.server.stats
    }

    pub fn cancel(&mut self) {
        if self.outcome.is_none() {
            self.outcome = Some(Err(LoadError::Cancelled));
        }
    }

    pub fn handle_message(&mut self, now: Time, from: Peer, msg: &MavMessage) {
        if self.outcome.is_some() || from.system != self.target.system {
            return;
        }
        if let Some(missing) = self.server.handle(now, from, msg, self.src, &mut self.out) {
            if let MavMessage::TERRAIN_REQUEST(req) = msg {
                let key = (req.lat, req.lon, req.grid_spacing);
                let only_gaps = missing != 0 && req.mask & BITMAP_MASK & !missing == 0;
                if only_gaps {
                    let n = self.gap_asks.entry(key).or_insert(0);
                    *n += 1;
                    if *n >= self.timing.gap_requests {
                        return self.fail_uncovered(key);
                    }
                } else {
                    self.gap_asks.remove(&key);
                    self.progress_at = now;
                }
            }
            return;
        }
        let MavMessage::TERRAIN_REPORT(r) = msg else {
            return;
        };
        let before = self.report;
        self.report = Some((r.pending, r.loaded));
        if before.is_none_or(|(p, l)| r.pending < p || r.loaded > l) {
            self.progress_at = now;
        }
        if r.spacing != 0 {
            for p in &mut self.places {
                if !p.loaded && p.check.lat_e7 == r.lat && p.check.lon_e7 == r.lon {
                    p.loaded = true;
                    self.progress_at = now;
                }
            }
        }
        if r.pending == 0 && self.places.iter().all(|p| p.loaded) {
            self.outcome = Some(Ok(LoadSummary {
                places: self.places.len(),
                elapsed: now.saturating_sub(self.start),
                stats: self.server.stats.clone(),
                vehicle_loaded: r.loaded,
                checks_sent: self.checks_sent,
            }));
        }
    }

    pub fn handle_timeout(&mut self, now: Time) {
        if self.outcome.is_some() {
            return;
        }
        if self.report.is_none() && now >= self.start + self.timing.no_report {
            self.outcome = Some(Err(LoadError::NoReport {
                secs: self.timing.no_report.as_secs(),
            }));
            return;
        }
        if now >= self.progress_at + self.timing.stall {
            if let Some(key) = self.server.stats.gaps.keys().next().copied() {
                return self.fail_uncovered(key);
            }
            let (loaded, total) = self.progress();
            let first_seq = self
                .places
                .iter()
                .find(|p| !p.loaded)
                .map_or(0, |p| p.check.seq);
            self.outcome = Some(Err(LoadError::Stalled {
                secs: self.timing.stall.as_secs(),
                loaded,
                total,
                first_seq,
                pending: self.report.map_or(0, |r| r.0),
            }));
            return;
        }
        if now >= self.next_round {
            self.next_round = now + self.timing.check_every;
            self.send_checks();
        }
    }

    /// Checks for the next places not loaded (round robin); with every
    /// place loaded, one check keeps the reports (and `pending`) coming.
    fn send_checks(&mut self) {
        let n = self.places.len();
        if n == 0 {
            return;
        }
        let mut sent = 0;
        for k in 0..n {
            if sent >= self.timing.checks_per_round.max(1) {
                break;
            }
            let i = (self.cursor + k) % n;
            if !self.places[i].loaded {
                self.push_check(i);
                sent += 1;
                self.cursor = (i + 1) % n;
            }
        }
        if sent == 0 {
            self.push_check(0);
        }
    }

    fn push_check(&mut self, i: usize) {
        let c = self.places[i].check;
        self.checks_sent = self.checks_sent.saturating_add(1);
        self.out
            .push_back(MavMessage::TERRAIN_CHECK(TERRAIN_CHECK_DATA {
                lat: c.lat_e7,
                lon: c.lon_e7,
            }));
    }

    fn fail_uncovered(&mut self, key: (i32, i32, u16)) {
        let gap = self.server.stats.gaps.get(&key).cloned().unwrap_or(Gap {
            lat_e7: key.0,
            lon_e7: key.1,
            spacing: key.2,
            bits: 0,
            point: (f64::from(key.0) * 1e-7, f64::from(key.1) * 1e-7),
        });
        self.outcome = Some(Err(LoadError::Uncovered {
            bits: gap.bits.count_ones(),
            lat: f64::from(gap.lat_e7) * 1e-7,
            lon: f64::from(gap.lon_e7) * 1e-7,
            spacing: gap.spacing,
            point_lat: gap.point.0,
            point_lon: gap.point.1,
        }));
    }
}

impl TerrainSource for crate::terrain::Dem {
    fn elevation(&self, lat_deg: f64, lon_deg: f64) -> Option<f64> {
        crate::terrain::Dem::elevation(self, lat_deg, lon_deg)
    }
}
