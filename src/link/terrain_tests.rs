//! Terrain protocol tests: the grid maths against AP_Terrain's worked
//! values, and loads on simulated time against a simulated ArduPilot terrain
//! database (its cache, requests every 2 s, `TERRAIN_CHECK`, statistics) on
//! a seeded lossy link.

use super::engine::{Peer, Time};
use super::terrain::*;
use mavlink::dialects::ardupilotmega::{MavMessage, TERRAIN_REPORT_DATA, TERRAIN_REQUEST_DATA};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use std::collections::{BTreeMap, VecDeque};
use std::time::Duration;

// ---------------------------------------------------------------- grid maths

/// Values worked by hand from `calculate_grid_info` (TerrainUtil.cpp) in
/// single precision: ArduPilot SITL's default home (CMAC, a negative
/// latitude: the floor is -36) at the default spacing of 100 m, and a field
/// near Wageningen at 30 and 100 m.
#[test]
fn grid_info_matches_ap_terrain_worked_values() {
    let g = grid_info(-353_632_620, 1_491_652_370, 100);
    assert_eq!((g.lat_degrees, g.lon_degrees), (-36, 149));
    assert_eq!((g.grid_idx_x, g.grid_idx_y), (29, 5));
    assert_eq!((g.idx_x, g.idx_y), (12, 9));
    assert!((g.frac_x - 0.8094).abs() < 1e-3 && (g.frac_y - 0.4090).abs() < 1e-3);
    assert!((g.grid_lat - -353_747_690).abs() <= 1, "{}", g.grid_lat);
    assert!((g.grid_lon - 1_491_548_424).abs() <= 1, "{}", g.grid_lon);

    let g = grid_info(519_873_000, 56_637_000, 30);
    assert_eq!((g.lat_degrees, g.lon_degrees), (51, 5));
    assert_eq!((g.grid_idx_x, g.grid_idx_y), (152, 54));
    assert_eq!((g.idx_x, g.idx_y), (15, 21));
    assert!((g.grid_lat - 519_831_219).abs() <= 1 && (g.grid_lon - 56_544_468).abs() <= 1);

    let g = grid_info(519_873_000, 56_637_000, 100);
    assert_eq!(
        (g.grid_idx_x, g.grid_idx_y, g.idx_x, g.idx_y),
        (45, 16, 19, 11)
    );
    assert!((g.grid_lat - 519_701_861).abs() <= 1 && (g.grid_lon - 56_462_755).abs() <= 1);
    // block origins step by 24 points north and 28 east (one sub-block row of overlap)
    assert_eq!(
        (BLOCK_SIZE_X, BLOCK_SIZE_Y, BLOCK_SPACING_X, BLOCK_SPACING_Y),
        (28, 32, 24, 28)
    );
}

#[test]
fn bitmap_bits_count_east_first_then_north() {
    assert_eq!(BITMAP_MASK, 0x00ff_ffff_ffff_ffff);
    assert_eq!(grid_bitnum(0, 0), 0);
    assert_eq!(grid_bitnum(0, 31), 7); // the east end of the south row
    assert_eq!(grid_bitnum(4, 0), 8); // one sub-block north
    assert_eq!(grid_bitnum(27, 31), 55);
    assert_eq!(grid_bitnum(13, 22), 3 * 8 + 5);
    for bit in 0..56u8 {
        let (x, y) = bit_origin(bit);
        assert_eq!(grid_bitnum(x, y), bit);
        assert_eq!(grid_bitnum(x + 3, y + 3), bit);
    }
    assert_eq!(bit_origin(55), (24, 28));
}

#[test]
fn east_blocks_is_the_file_stride_of_a_degree() {
    // At the equator a degree is 111319 m; with the margin of two 32-point
    // blocks (6400 m) that is 117719 m / (28 × 100 m) = 42.04 → 42 blocks a
    // row; at 51° a degree is cos 51° as wide.
    assert_eq!(east_blocks(0, 0, 100), 42);
    assert_eq!(east_blocks(51, 5, 100), 27);
    assert_eq!(east_blocks(-36, 149, 100), 34);
    assert_eq!(east_blocks(51, 5, 30), 85);
}

#[test]
fn a_grid_point_is_where_the_vehicle_looks_it_up() {
    // Every point of a block, looked up with calculate_grid_info, falls on
    // that point (fractions ~0) of the same block.
    for &(lat, lon, s) in &[
        (519_873_000, 56_637_000, 30u16),
        (-353_632_620, 1_491_652_370, 100),
        (519_500_000, 56_500_000, 5),
    ] {
        let g = grid_info(lat, lon, s);
        for &(x, y) in &[(0, 0), (23, 27), (10, 5), (2, 20)] {
            let (plat, plon) = grid_point((g.grid_lat, g.grid_lon), s, x, y);
            // 3 cm north-east of the point: past the 1e-7° (1.1 cm) rounding
            // of a position and the vehicle's single precision (8 mm at 110 km)
            let nudge = 0.03 / 111_000.0;
            let back = grid_info(
                ((plat + nudge) * 1e7).round() as i32,
                ((plon + nudge * 2.0) * 1e7).round() as i32,
                s,
            );
            assert_eq!(
                (back.grid_lat, back.grid_lon, back.idx_x, back.idx_y),
                (g.grid_lat, g.grid_lon, x, y),
                "point ({x},{y}) of the block at {lat},{lon} spacing {s}"
            );
            assert!(back.frac_x < 0.02 && back.frac_y < 0.02);
        }
    }
}

#[test]
fn offset_and_distance_are_inverse_to_a_centimetre() {
    let at = (519_873_000, 56_637_000);
    let to = offset(at, 1234.5, -987.25);
    let (n, e) = distance_ne(at, to);
    assert!(
        (n - 1234.5).abs() < 0.02 && (e + 987.25).abs() < 0.03,
        "{n} {e}"
    );
}

// ---------------------------------------------------------------- DEMs

/// Gentle hills: 20 m ± 12 m with crests 400 m and 600 m apart.
struct Hills {
    /// Ground known only inside this box (lat, lon degrees), when set.
    only: Option<(f64, f64, f64, f64)>,
}

impl TerrainSource for Hills {
    fn elevation(&self, lat: f64, lon: f64) -> Option<f64> {
        if let Some((s, w, n, e)) = self.only {
            if lat < s || lat > n || lon < w || lon > e {
                return None;
            }
        }
        let north = (lat - 52.0) * 111_320.0;
        let east = (lon - 5.66) * 68_600.0;
        Some(
            20.0 + 8.0 * (north / 400.0 * std::f64::consts::TAU).sin()
                + 4.0 * (east / 600.0 * std::f64::consts::TAU).cos(),
        )
    }
}

#[test]
fn sub_blocks_carry_the_dem_rounded_to_whole_metres_north_rows_first() {
    let hills = Hills { only: None };
    let g = grid_info(519_873_000, 56_637_000, 30);
    let corner = (g.grid_lat, g.grid_lon);
    let data = sub_block(&hills, corner, 30, 13).unwrap();
    let (x0, y0) = bit_origin(13);
    assert_eq!((x0, y0), (4, 20));
    for x in 0..4 {
        for y in 0..4 {
            let (lat, lon) = grid_point(corner, 30, x0 + x, y0 + y);
            let want = hills.elevation(lat, lon).unwrap().round() as i16;
            assert_eq!(data[(x * 4 + y) as usize], want);
        }
    }
    // Unknown ground: the sub-block is refused with a place it lacks.
    let edge = Hills {
        only: Some((51.0, 5.0, 51.9875, 6.0)),
    };
    let (lat, _) = grid_point(corner, 30, 24, 0);
    assert!(lat > 51.9875);
    let err = sub_block(&edge, corner, 30, grid_bitnum(24, 0)).unwrap_err();
    assert!(err.0 > 51.9875);
    assert!(sub_block(&edge, corner, 30, 0).is_ok());
}

#[test]
fn terrain_frame_params_need_terrain_or_a_downward_rangefinder() {
    fn table<'a>(pairs: &'a [(&'static str, f32)]) -> impl Fn(&str) -> Option<f32> + 'a {
        move |n: &str| pairs.iter().find(|(k, _)| *k == n).map(|(_, v)| *v)
    }
    assert!(terrain_params_hold(&table(&[("TERRAIN_ENABLE", 1.0)])).is_ok());
    let rf = [
        ("TERRAIN_ENABLE", 0.0),
        ("WPNAV_RFND_USE", 1.0),
        ("RNGFND1_TYPE", 8.0),
        ("RNGFND1_ORIENT", 25.0),
    ];
    assert!(terrain_params_hold(&table(&rf)).is_ok());
    // a rangefinder looking forward does not hold the height
    let fwd = [
        ("TERRAIN_ENABLE", 0.0),
        ("WPNAV_RFND_USE", 1.0),
        ("RNGFND1_TYPE", 8.0),
        ("RNGFND1_ORIENT", 0.0),
    ];
    let e = terrain_params_hold(&table(&fwd)).unwrap_err();
    assert!(
        e.contains("TERRAIN_ENABLE = 0") && e.contains("RNGFND1_ORIENT = 0"),
        "{e}"
    );
    let e = terrain_params_hold(&table(&[("TERRAIN_ENABLE", 0.0), ("WPNAV_RFND_USE", 1.0)]))
        .unwrap_err();
    assert!(e.contains("no RNGFND1_TYPE"), "{e}");
}

// ---------------------------------------------------------------- a simulated AP_Terrain

#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord)]
enum CacheState {
    DiskWait,
    Valid,
    Dirty,
}

/// A block on the SD card: its bitmap and heights.
type Stored = (u64, Box<[[i16; 32]; 28]>);

#[derive(Clone, Debug)]
struct Grid {
    lat: i32,
    lon: i32,
    bitmap: u64,
    height: Box<[[i16; 32]; 28]>,
    state: CacheState,
    last_access: Time,
}

/// ArduPilot's terrain library as it talks to a ground station: a 12-block
/// LRU cache over an SD card, `update()` at 1 Hz (home, the current place,
/// the mission's waypoints and four points 10 spacings around each),
/// `send_request` on each stream tick (a `TERRAIN_REPORT` for the current
/// place, then one `TERRAIN_REQUEST` at most every 2 s for the first block
/// missing sub-blocks: the current one, its 8 neighbours, then the cache),
/// `TERRAIN_DATA` stored into a cached block, `TERRAIN_CHECK` answered.
struct SimTerrain {
    id: Peer,
    spacing: u16,
    enabled: bool,
    home: (i32, i32),
    position: (i32, i32),
    cache: Vec<Grid>,
    disk: BTreeMap<(i32, i32, u16), Stored>,
    mission: Vec<(i32, i32)>,
    next_mission: usize,
    next_pos: u8,
    last_request: Option<Time>,
    next_update: Time,
    next_stream: Time,
    out: VecDeque<MavMessage>,
    data_received: u32,
}

impl SimTerrain {
    fn new(spacing: u16, home: (i32, i32), mission: Vec<(i32, i32)>) -> SimTerrain {
        SimTerrain {
            id: Peer {
                system: 1,
                component: 1,
            },
            spacing,
            enabled: true,
            home,
            position: home,
            cache: Vec::new(),
            disk: BTreeMap::new(),
            mission,
            next_mission: 0,
            next_pos: 0,
            last_request: None,
            next_update: Duration::ZERO,
            next_stream: Duration::from_millis(250),
            out: VecDeque::new(),
            data_received: 0,
        }
    }

    fn find_grid(&mut self, now: Time, info: &GridInfo) -> usize {
        if let Some(i) = self
            .cache
            .iter()
            .position(|g| g.lat == info.grid_lat && g.lon == info.grid_lon)
        {
            self.cache[i].last_access = now;
            return i;
        }
        let fresh = Grid {
            lat: info.grid_lat,
            lon: info.grid_lon,
            bitmap: 0,
            height: Box::new([[0; 32]; 28]),
            state: CacheState::DiskWait,
            last_access: now,
        };
        if self.cache.len() < 12 {
            self.cache.push(fresh);
            return self.cache.len() - 1;
        }
        let oldest = (0..self.cache.len())
            .min_by_key(|&i| self.cache[i].last_access)
            .unwrap_or(0);
        self.cache[oldest] = fresh;
        oldest
    }

    /// schedule_disk_io: one dirty block written, or one waiting block read.
    fn disk_io(&mut self) {
        let s = self.spacing;
        if let Some(g) = self.cache.iter_mut().find(|g| g.state == CacheState::Dirty) {
            self.disk
                .insert((g.lat, g.lon, s), (g.bitmap, g.height.clone()));
            g.state = CacheState::Valid;
            return;
        }
        if let Some(g) = self
            .cache
            .iter_mut()
            .find(|g| g.state == CacheState::DiskWait)
        {
            if let Some((bitmap, h)) = self.disk.get(&(g.lat, g.lon, s)) {
                g.bitmap = *bitmap;
                g.height = h.clone();
            }
            g.state = CacheState::Valid;
        }
    }

    fn height_amsl(&mut self, now: Time, at: (i32, i32)) -> Option<f32> {
        let info = grid_info(at.0, at.1, self.spacing);
        let i = self.find_grid(now, &info);
        let g = &self.cache[i];
        let (x, y) = (info.idx_x, info.idx_y);
        let have = |x, y| g.bitmap & (1u64 << grid_bitnum(x, y)) != 0;
        if !(have(x, y) && have(x, y + 1) && have(x + 1, y) && have(x + 1, y + 1)) {
            return None;
        }
        let h = |x: u32, y: u32| f32::from(g.height[x as usize][y as usize]);
        let a1 = (1.0 - info.frac_x) * h(x, y) + info.frac_x * h(x + 1, y);
        let a2 = (1.0 - info.frac_x) * h(x, y + 1) + info.frac_x * h(x + 1, y + 1);
        Some((1.0 - info.frac_y) * a1 + info.frac_y * a2)
    }

    fn statistics(&self) -> (u16, u16) {
        let (mut pending, mut loaded) = (0u16, 0u16);
        for g in &self.cache {
            if g.state == CacheState::DiskWait {
                pending += 56;
                continue;
            }
            if g.state == CacheState::Dirty {
                pending += 1;
            }
            let n = (g.bitmap & BITMAP_MASK).count_ones() as u16;
            pending += 56 - n;
            loaded += n;
        }
        (pending, loaded)
    }

    fn report(&mut self, now: Time, at: (i32, i32)) {
        let home = self.height_amsl(now, self.home);
        let here = self.height_amsl(now, at);
        let (spacing, terrain_height) = match (home, here) {
            (Some(_), Some(h)) => (self.spacing, h),
            _ => (0, 0.0),
        };
        let (pending, loaded) = self.statistics();
        self.out
            .push_back(MavMessage::TERRAIN_REPORT(TERRAIN_REPORT_DATA {
                lat: at.0,
                lon: at.1,
                terrain_height,
                current_height: 0.0,
                spacing,
                pending,
                loaded,
            }));
    }

    fn request_missing(&mut self, now: Time, i: usize) -> bool {
        let g = &self.cache[i];
        if g.state == CacheState::DiskWait || g.bitmap & BITMAP_MASK == BITMAP_MASK {
            return false;
        }
        self.out
            .push_back(MavMessage::TERRAIN_REQUEST(TERRAIN_REQUEST_DATA {
                mask: BITMAP_MASK & !g.bitmap,
                lat: g.lat,
                lon: g.lon,
                grid_spacing: self.spacing,
            }));
        self.last_request = Some(now);
        true
    }

    fn send_request(&mut self, now: Time) {
        self.disk_io();
        self.report(now, self.position);
        if self
            .last_request
            .is_some_and(|t| now.saturating_sub(t) < Duration::from_secs(2))
        {
            return;
        }
        let s = f32::from(self.spacing);
        let here = grid_info(self.position.0, self.position.1, self.spacing);
        let i = self.find_grid(now, &here);
        if self.request_missing(now, i) {
            return;
        }
        for x in -1i32..=1 {
            for y in -1i32..=1 {
                let at = offset(
                    self.position,
                    x as f32 * 28.0 * 0.7 * s,
                    y as f32 * 32.0 * 0.7 * s,
                );
                let info = grid_info(at.0, at.1, self.spacing);
                let i = self.find_grid(now, &info);
                if self.request_missing(now, i) {
                    return;
                }
            }
        }
        for i in 0..self.cache.len() {
            if self.cache[i].state >= CacheState::Valid && self.request_missing(now, i) {
                return;
            }
        }
    }

    /// update(): home, the current place, and update_mission_data (which
    /// waits while anything is pending).
    fn update(&mut self, now: Time) {
        self.disk_io();
        let _ = self.height_amsl(now, self.home);
        let _ = self.height_amsl(now, self.position);
        if self.statistics().0 != 0 {
            return;
        }
        for _ in 0..20 {
            let Some(&wp) = self.mission.get(self.next_mission) else {
                return;
            };
            let at = if self.next_pos != 4 {
                let bearing = (45.0 + 90.0 * f32::from(self.next_pos)).to_radians();
                let d = f32::from(self.spacing) * 10.0;
                offset(wp, bearing.cos() * d, bearing.sin() * d)
            } else {
                wp
            };
            if self.height_amsl(now, at).is_none() {
                return;
            }
            self.next_pos += 1;
            if self.next_pos == 5 {
                self.next_mission += 1;
                self.next_pos = 0;
            }
        }
    }

    fn handle_message(&mut self, now: Time, msg: &MavMessage) {
        if !self.enabled {
            return;
        }
        match msg {
            MavMessage::TERRAIN_DATA(d) => {
                if d.grid_spacing != self.spacing || d.gridbit >= 56 {
                    return;
                }
                let Some(g) = self
                    .cache
                    .iter_mut()
                    .find(|g| g.lat == d.lat && g.lon == d.lon)
                else {
                    return;
                };
                let (x0, y0) = bit_origin(d.gridbit);
                for x in 0..4 {
                    for y in 0..4 {
                        g.height[(x0 + x) as usize][(y0 + y) as usize] =
                            d.data[(x * 4 + y) as usize];
                    }
                }
                g.bitmap |= 1u64 << d.gridbit;
                g.state = CacheState::Dirty;
                self.data_received += 1;
            }
            MavMessage::TERRAIN_CHECK(c) => self.report(now, (c.lat, c.lon)),
            _ => {}
        }
    }

    fn poll_timeout(&self) -> Time {
        self.next_update.min(self.next_stream)
    }

    fn handle_timeout(&mut self, now: Time) {
        if !self.enabled {
            self.next_update = now + Duration::from_secs(1);
            self.next_stream = self.next_update;
            return;
        }
        if now >= self.next_update {
            self.next_update = now + Duration::from_secs(1);
            self.update(now);
        }
        if now >= self.next_stream {
            // SRn_EXTRA3 at 2 Hz carries TERRAIN_REQUEST / TERRAIN_REPORT
            self.next_stream = now + Duration::from_millis(500);
            self.send_request(now);
        }
    }
}

/// The load and the simulated vehicle on a link losing `loss` of the
/// messages each way, `delay` each way; runs up to `limit` simulated time.
fn run(
    load: &mut Load<'_>,
    v: &mut SimTerrain,
    loss: f64,
    delay: Duration,
    seed: u64,
    limit: Duration,
) -> Time {
    let gcs = Peer {
        system: 255,
        component: 190,
    };
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut now = Duration::ZERO;
    let mut counter = 0u64;
    // (due, order) -> (to the vehicle?, message)
    let mut wire: BTreeMap<(Time, u64), (bool, MavMessage)> = BTreeMap::new();
    for _ in 0..2_000_000 {
        while let Some(m) = load.poll_transmit() {
            if !rng.random_bool(loss) {
                counter += 1;
                wire.insert((now + delay, counter), (true, m));
            }
        }
        while let Some(m) = v.out.pop_front() {
            if !rng.random_bool(loss) {
                counter += 1;
                wire.insert((now + delay, counter), (false, m));
            }
        }
        if load.is_done() || now >= limit {
            return now;
        }
        let mut next = limit.min(v.poll_timeout());
        if let Some(t) = load.poll_timeout() {
            next = next.min(t);
        }
        if let Some((&(t, _), _)) = wire.first_key_value() {
            next = next.min(t);
        }
        now = now.max(next);
        if let Some(e) = wire.first_entry() {
            if e.key().0 <= now {
                let (to_vehicle, m) = e.remove();
                if to_vehicle {
                    v.handle_message(now, &m);
                } else {
                    load.handle_message(now, v.id, &m);
                }
                continue;
            }
        }
        if load.poll_timeout().is_some_and(|t| t <= now) {
            load.handle_timeout(now);
        }
        if v.poll_timeout() <= now {
            v.handle_timeout(now);
        }
        let _ = gcs;
    }
    now
}

fn field_mission() -> Vec<(i32, i32)> {
    // a 400 m × 300 m field east of home, waypoints along its rows
    let home = (519_873_000, 56_637_000);
    let mut out = vec![home];
    for row in 0..4 {
        for k in 0..3 {
            let e = 50.0 + 150.0 * k as f32;
            let n = -150.0 + 100.0 * row as f32;
            out.push(offset(home, n, e));
        }
    }
    out
}

fn checks(places: &[(i32, i32)]) -> Vec<Check> {
    places
        .iter()
        .enumerate()
        .map(|(i, &(lat_e7, lon_e7))| Check {
            seq: i as u16,
            lat_e7,
            lon_e7,
        })
        .collect()
}

#[test]
fn a_mission_loads_on_a_lossy_link_and_the_vehicle_holds_the_dem() {
    let hills = Hills { only: None };
    let places = field_mission();
    let target = Peer {
        system: 1,
        component: 1,
    };
    for (seed, loss) in [(1u64, 0.0), (7, 0.1), (11, 0.25)] {
        let mut v = SimTerrain::new(30, places[0], places.clone());
        let mut load = Load::new(
            &hills,
            target,
            checks(&places),
            LoadTiming {
                stall: Duration::from_secs(60),
                ..LoadTiming::default()
            },
            Duration::ZERO,
        );
        let end = run(
            &mut load,
            &mut v,
            loss,
            Duration::from_millis(40),
            seed,
            Duration::from_secs(600),
        );
        let out = load.take_outcome().expect("finished");
        let s = out.unwrap_or_else(|e| panic!("loss {loss}: {e}"));
        assert_eq!(s.places, places.len());
        // the blocks around the vehicle and the field (6 at 30 m), every sub-block
        assert!(s.stats.blocks >= 4, "{:?}", s.stats);
        assert!(s.stats.data_sent >= 56 * s.stats.blocks, "{:?}", s.stats);
        // nothing pending and every waypoint's ground known, within the
        // whole-metre rounding and the bilinear between 30 m points
        assert_eq!(v.statistics().0, 0);
        for &p in &places {
            let h = v.height_amsl(end, p).expect("loaded");
            let want = hills
                .elevation(f64::from(p.0) * 1e-7, f64::from(p.1) * 1e-7)
                .unwrap();
            assert!((f64::from(h) - want).abs() < 1.0, "{h} vs {want}");
        }
        // the vehicle's own schedule: one block per 2 s at best
        let blocks = u64::from(s.stats.blocks);
        assert!(
            s.elapsed >= Duration::from_secs(2 * (blocks - 1)),
            "{:?}",
            s.elapsed
        );
        assert!(s.elapsed < Duration::from_secs(300), "{:?}", s.elapsed);
    }
}

#[test]
fn a_load_is_the_same_for_the_same_seed() {
    let hills = Hills { only: None };
    let places = field_mission();
    let target = Peer {
        system: 1,
        component: 1,
    };
    let once = || {
        let mut v = SimTerrain::new(30, places[0], places.clone());
        let mut load = Load::new(
            &hills,
            target,
            checks(&places),
            LoadTiming::default(),
            Duration::ZERO,
        );
        run(
            &mut load,
            &mut v,
            0.2,
            Duration::from_millis(30),
            5,
            Duration::from_secs(600),
        );
        load.take_outcome()
    };
    assert_eq!(once(), once());
}

#[test]
fn a_dem_short_of_the_blocks_around_the_vehicle_fails_naming_the_block() {
    // The DEM covers the field but not the grid blocks the vehicle asks
    // for first (around itself): it would never arm.
    let hills = Hills {
        only: Some((51.985, 5.66, 51.99, 5.67)),
    };
    let places = field_mission();
    let target = Peer {
        system: 1,
        component: 1,
    };
    let mut v = SimTerrain::new(30, places[0], places.clone());
    let mut load = Load::new(
        &hills,
        target,
        checks(&places),
        LoadTiming::default(),
        Duration::ZERO,
    );
    let end = run(
        &mut load,
        &mut v,
        0.0,
        Duration::from_millis(20),
        3,
        Duration::from_secs(600),
    );
    let e = load.take_outcome().expect("ended").unwrap_err();
    let LoadError::Uncovered { bits, spacing, .. } = &e else {
        panic!("{e}");
    };
    assert!(*bits > 0 && *spacing == 30);
    let text = e.to_string();
    assert!(
        text.contains("TERRAIN_SPACING 30 m") && text.contains("will not arm"),
        "{text}"
    );
    // it gave up after three fruitless asks, not at the stall timeout
    assert!(end < Duration::from_secs(20), "{end:?}");
}

#[test]
fn terrain_off_is_told_within_the_report_timeout() {
    let hills = Hills { only: None };
    let places = field_mission();
    let mut v = SimTerrain::new(30, places[0], places.clone());
    v.enabled = false;
    let target = Peer {
        system: 1,
        component: 1,
    };
    let mut load = Load::new(
        &hills,
        target,
        checks(&places),
        LoadTiming::default(),
        Duration::ZERO,
    );
    let end = run(
        &mut load,
        &mut v,
        0.0,
        Duration::ZERO,
        1,
        Duration::from_secs(60),
    );
    let e = load.take_outcome().expect("ended").unwrap_err();
    assert!(matches!(e, LoadError::NoReport { secs: 6 }), "{e}");
    assert!(end <= Duration::from_secs(6) + Duration::from_millis(1));
}

#[test]
fn a_server_answers_only_the_vehicle_and_not_twice_for_a_duplicate() {
    let hills = Hills { only: None };
    let target = Peer {
        system: 1,
        component: 1,
    };
    let mut s = Server::new(target);
    let g = grid_info(519_873_000, 56_637_000, 30);
    let req = MavMessage::TERRAIN_REQUEST(TERRAIN_REQUEST_DATA {
        mask: 0b1011,
        lat: g.grid_lat,
        lon: g.grid_lon,
        grid_spacing: 30,
    });
    let mut out = VecDeque::new();
    let other = Peer {
        system: 9,
        component: 1,
    };
    assert_eq!(
        s.handle(Duration::ZERO, other, &req, &hills, &mut out),
        None
    );
    assert_eq!(
        s.handle(Duration::ZERO, target, &req, &hills, &mut out),
        Some(0)
    );
    let bits: Vec<u8> = out
        .iter()
        .map(|m| match m {
            MavMessage::TERRAIN_DATA(d) => {
                assert_eq!((d.lat, d.lon, d.grid_spacing), (g.grid_lat, g.grid_lon, 30));
                d.gridbit
            }
            _ => panic!("{m:?}"),
        })
        .collect();
    assert_eq!(bits, vec![0, 1, 3]);
    out.clear();
    s.handle(Duration::from_millis(100), target, &req, &hills, &mut out);
    assert!(
        out.is_empty(),
        "a duplicate within 0.5 s is not answered again"
    );
    s.handle(Duration::from_millis(2100), target, &req, &hills, &mut out);
    assert_eq!(out.len(), 3, "the vehicle's re-request 2 s later is");
}
