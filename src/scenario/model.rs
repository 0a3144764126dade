//! The validated problem: what every later stage works on.
//!
//! All positions are local ENU metres relative to [`Problem::origin`]
//! (`x` = east, `y` = north). Heights and altitudes are metres; `altitude`
//! values are relative to home unless a name says AMSL. Nothing here does I/O.

use geo::Coord;
use serde::{Deserialize, Serialize};

/// A horizontal position in local ENU metres (x = east, y = north).
pub type Pt = Coord<f64>;

/// A WGS84 geodetic position: degrees, and metres above mean sea level.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct Geodetic {
    pub lat: f64,
    pub lon: f64,
    pub alt: f64,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Autopilot {
    #[serde(rename = "ardupilot")]
    ArduPilot,
    #[serde(rename = "px4")]
    Px4,
}

/// How the spray pump is switched (see docs/pumps.md).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(tag = "method", rename_all = "lowercase")]
pub enum Pump {
    /// ArduPilot `DO_SET_SERVO` (183) on `channel`.
    Servo {
        channel: u8,
        on_pwm: u16,
        off_pwm: u16,
    },
    /// ArduPilot `DO_SET_RELAY` (181).
    Relay { relay: u8 },
    /// ArduPilot `DO_SPRAYER` (216).
    Sprayer,
    /// PX4 `DO_SET_ACTUATOR` (187), actuator `index` 1..=6.
    Actuator {
        index: u8,
        on_value: f32,
        off_value: f32,
    },
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Finish {
    /// `NAV_RETURN_TO_LAUNCH`.
    Rtl,
    /// `NAV_LAND` at home.
    Land,
}

#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Vehicle {
    pub autopilot: Autopilot,
    /// Spray altitude, metres above home.
    pub altitude: f64,
    /// Cruise speed, m/s.
    pub speed: f64,
    pub pump: Pump,
    pub finish: Finish,
    /// Radius within which the autopilot rounds pass-through waypoints, metres
    /// (ArduPilot `WPNAV_RADIUS`, default 2 m).
    pub waypoint_radius: f64,
    /// Acceptance radius of a spray point's `NAV_WAYPOINT` (param2) on
    /// autopilots that honour it (PX4), metres (default 0.3).
    pub point_accept_radius: f64,
    /// Highest speed the vehicle may be asked to fly, m/s (default 10).
    pub max_speed: f64,
    /// Tank volume, litres; `None` = unlimited.
    pub tank_l: Option<f64>,
    /// Pump flow while spraying, litres per minute.
    pub flow_lpm: Option<f64>,
    /// Usable flight time on one battery with a full tank, seconds
    /// (operator's reserve already taken off); `None` = unlimited.
    pub endurance_s: Option<f64>,
    /// Time on the ground between two sorties, seconds (default 180).
    pub turnaround_s: f64,
    /// The flight-time model's vehicle figures.
    pub kinematics: Kinematics,
    /// ArduPilot's sprayer parameters as the vehicle has them (`sprayer`
    /// pump method); `None` keys: the values sprayplan advises.
    pub sprayer: SprayerParams,
    /// `vehicle.pump.flow_curve` (issue 18, variable rate): the pump's
    /// calibration, `(level, L/min)` pairs with both increasing, the level a
    /// servo PWM (µs) or a PX4 actuator value; `None`: a constant-flow pump.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub flow_curve: Option<Vec<(f64, f64)>>,
}

/// ArduPilot `AC_Sprayer` parameters (`vehicle.spray_pump_rate`,
/// `vehicle.spray_pump_min`, `vehicle.spray_speed_min`).
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize)]
pub struct SprayerParams {
    /// `SPRAY_PUMP_RATE`: pump output per m/s of ground speed, % of full.
    pub pump_rate: Option<f64>,
    /// `SPRAY_PUMP_MIN`: the least output while spraying, % of full.
    pub pump_min: Option<f64>,
    /// `SPRAY_SPEED_MIN`: below this ground speed the pump stops, cm/s.
    pub speed_min_cms: Option<f64>,
}

/// What the flight-time model needs to know of the vehicle (SI units).
/// Defaults per autopilot come from its own parameters (docs/sorties.md).
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct Kinematics {
    /// Horizontal acceleration limit, m/s² (ArduPilot `WPNAV_ACCEL`, PX4 `MPC_ACC_HOR`).
    pub accel: f64,
    /// Horizontal jerk limit, m/s³ (ArduPilot `WPNAV_JERK`, PX4 `MPC_JERK_AUTO`).
    pub jerk: f64,
    /// Climb speed, m/s (ArduPilot `WPNAV_SPEED_UP`, PX4 `MPC_Z_V_AUTO_UP`).
    pub climb_speed: f64,
    /// Descent speed, m/s (ArduPilot `WPNAV_SPEED_DN`, PX4 `MPC_Z_V_AUTO_DN`).
    pub descent_speed: f64,
    /// Final landing speed, m/s (ArduPilot `LAND_SPEED`, PX4 `MPC_LAND_SPEED`).
    pub land_speed: f64,
    /// Height above home below which the landing speed applies, m
    /// (ArduPilot `LAND_ALT_LOW`, PX4 `MPC_LAND_ALT2`).
    pub land_alt_low: f64,
    /// Return altitude above home, m (ArduPilot `RTL_ALT`, PX4 `RTL_RETURN_ALT`).
    pub rtl_alt: f64,
    /// Loiter above home before the RTL descent, s (ArduPilot `RTL_LOIT_TIME`,
    /// PX4 `RTL_LAND_DELAY`).
    pub rtl_loiter_s: f64,
    /// Horizontal speed of the return home, m/s (ArduPilot `RTL_SPEED`, whose
    /// 0 means `WPNAV_SPEED`, 10 m/s by default, not the mission's
    /// `DO_CHANGE_SPEED`; PX4 `MPC_XY_CRUISE`, 5 m/s).
    pub rtl_speed: f64,
}

impl Problem {
    /// Litres sprayed at spray point `i`: its own `dose_l`, else
    /// `flow_lpm * hover_s / 60`, else 0 (no flow known, no tank to fill).
    pub fn dose_l(&self, i: usize) -> f64 {
        let Some(p) = self.spray_points.get(i) else {
            return 0.0;
        };
        p.dose_l
            .or_else(|| self.vehicle.flow_lpm.map(|f| f * p.hover_s / 60.0))
            .unwrap_or(0.0)
    }

    /// True when the job must be cut into sorties by a tank or a battery.
    pub fn has_sortie_limits(&self) -> bool {
        self.vehicle.tank_l.is_some() || self.vehicle.endurance_s.is_some()
    }
}

impl Kinematics {
    /// The autopilot's default parameters.
    pub fn defaults(autopilot: Autopilot) -> Kinematics {
        match autopilot {
            Autopilot::ArduPilot => Kinematics {
                accel: 2.5,
                jerk: 1.0,
                climb_speed: 2.5,
                descent_speed: 1.5,
                land_speed: 0.5,
                land_alt_low: 10.0,
                rtl_alt: 15.0,
                rtl_loiter_s: 5.0,
                rtl_speed: 10.0,
            },
            Autopilot::Px4 => Kinematics {
                accel: 3.0,
                jerk: 4.0,
                climb_speed: 3.0,
                descent_speed: 1.5,
                land_speed: 0.7,
                land_alt_low: 5.0,
                rtl_alt: 60.0,
                rtl_loiter_s: 0.0,
                rtl_speed: 5.0,
            },
        }
    }
}

#[derive(Clone, Debug, PartialEq, Serialize)]
pub enum Shape {
    /// A simple polygon ring, no closing duplicate vertex.
    Polygon(Vec<Pt>),
    Circle {
        center: Pt,
        radius: f64,
    },
}

#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Obstacle {
    pub id: String,
    pub shape: Shape,
    /// Height above home, metres.
    pub height: f64,
}

#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct SprayPoint {
    pub id: String,
    pub at: Pt,
    /// Hover (spray) time at the point, seconds.
    pub hover_s: f64,
    /// Litres sprayed at the point; `None` = `flow_lpm * hover_s / 60`.
    pub dose_l: Option<f64>,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Mode {
    /// Leg costs on the real obstacle-avoiding paths, memetic PSO.
    Full,
    /// The paper as written: order on straight-line distances, then A* repair.
    Paper,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum LegPlannerKind {
    /// Exact shortest paths on the visibility graph.
    Visibility,
    /// 8-connected grid A* with line-of-sight shortening (the paper's).
    Grid,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Heuristic {
    /// Admissible on an 8-connected grid.
    Octile,
    /// The paper's eq. 7 (not admissible with diagonal moves).
    Manhattan,
}

/// Planner settings. Defaults are the paper's where it gives them.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct PlannerConfig {
    pub seed: u64,
    /// Metres by which every blocking obstacle is grown.
    pub safety_margin: f64,
    pub particles: usize,
    pub iterations: usize,
    pub c1: f64,
    pub c2: f64,
    pub w_max: f64,
    pub w_min: f64,
    /// Inertia decay rate, eq. 15.
    pub alpha: f64,
    /// Cauchy mutation step decay, eq. 22. The paper gives no value; 0.1
    /// lets the heavy-tailed mutation act for the first few dozen iterations
    /// and fade (at 0.02 it scrambles the keys for most of the run and the
    /// paper-mode swarm never improves on its K-means initialisation).
    pub beta: f64,
    /// K-means clusters for population initialisation; 0 = automatic.
    pub clusters: usize,
    pub mode: Mode,
    pub leg_planner: LegPlannerKind,
    /// Grid cell size for the grid A* leg planner, metres.
    pub grid_resolution: f64,
    pub heuristic: Heuristic,
    /// Cubic-spline smoothing of detour legs (kept only where clearance holds).
    pub smooth: bool,
    /// Fitness weights φ1, φ2, φ3 (eq. 1).
    pub phi: [f64; 3],
}

impl Default for PlannerConfig {
    fn default() -> Self {
        PlannerConfig {
            seed: 1,
            safety_margin: 2.0,
            particles: 50,
            iterations: 200,
            c1: 1.5,
            c2: 1.5,
            w_max: 0.9,
            w_min: 0.4,
            alpha: 0.02,
            beta: 0.1,
            clusters: 0,
            mode: Mode::Full,
            leg_planner: LegPlannerKind::Visibility,
            grid_resolution: 1.0,
            heuristic: Heuristic::Octile,
            smooth: false,
            phi: [1.0, 100.0, 1.0],
        }
    }
}

/// A validated scenario: every invariant the planner relies on holds
/// (finite numbers, simple field polygon, points inside the field, unique ids,
/// at least one spray point or an area).
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Problem {
    pub name: String,
    /// The ENU origin. Home is at `home` in this frame; its AMSL altitude is `origin.alt`.
    pub origin: Geodetic,
    /// Field boundary ring (no closing duplicate), ENU metres.
    pub field: Vec<Pt>,
    pub home: Pt,
    pub spray_points: Vec<SprayPoint>,
    pub obstacles: Vec<Obstacle>,
    pub vehicle: Vehicle,
    pub planner: PlannerConfig,
    /// Whole-field spraying (issue 10); flown before the spray points.
    pub area: Option<Area>,
    /// Heights over real ground (issue 17): the DEM and the altitude frame.
    #[serde(skip_serializing_if = "Terrain::is_default")]
    pub terrain: Terrain,
}

/// The altitude frame of a mission flown over a DEM.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum AltFrame {
    /// `MAV_FRAME_GLOBAL`: heights above mean sea level from the DEM (the default).
    Amsl,
    /// `MAV_FRAME_GLOBAL_TERRAIN_ALT` (ArduPilot only).
    Terrain,
}

/// The scenario's `terrain` object and `vehicle.terrain_tolerance`.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Terrain {
    /// `terrain.dem` as written (a path relative to the scenario file).
    pub dem: Option<String>,
    /// `terrain.frame`; None: AMSL when a DEM is given.
    pub frame: Option<AltFrame>,
    /// `vehicle.terrain_tolerance`, metres (default 0.3).
    pub tolerance: f64,
    /// `terrain.follow`: what a terrain-frame mission's vehicle holds its
    /// height over (default: its terrain database).
    pub follow: TerrainFollow,
    /// `terrain.spacing_m`: the vehicle's `TERRAIN_SPACING` (metres, default
    /// 100, ArduPilot's), the grid its terrain database holds.
    pub spacing_m: u16,
}

/// What an ArduPilot vehicle flying the terrain frame measures the ground by.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum TerrainFollow {
    /// Its terrain database (`TERRAIN_ENABLE = 1`), filled from the DEM at
    /// `TERRAIN_SPACING` in whole metres: the missions are planned over the
    /// ground it will hold.
    Database,
    /// A downward rangefinder (`WPNAV_RFND_USE = 1`): the real ground.
    Rangefinder,
}

/// ArduPilot's default `TERRAIN_SPACING`, metres.
pub const DEFAULT_TERRAIN_SPACING_M: u16 = 100;

/// The default `vehicle.terrain_tolerance`, metres.
pub const DEFAULT_TERRAIN_TOLERANCE: f64 = 0.3;

impl Default for Terrain {
    fn default() -> Terrain {
        Terrain {
            dem: None,
            frame: None,
            tolerance: DEFAULT_TERRAIN_TOLERANCE,
            follow: TerrainFollow::Database,
            spacing_m: DEFAULT_TERRAIN_SPACING_M,
        }
    }
}

impl Terrain {
    pub fn is_default(&self) -> bool {
        *self == Terrain::default()
    }
}

/// A no-spray zone of an area job: overflown with the pump off.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct NoSprayZone {
    pub id: String,
    /// Simple counter-clockwise ring (no closing duplicate), inside the field.
    pub ring: Vec<Pt>,
}

/// The `area` object: cover the field with parallel swaths.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Area {
    /// Spray width of one pass, metres.
    pub swath_m: f64,
    /// Application rate, litres per hectare.
    pub rate_l_ha: f64,
    /// Passes along the boundary (and around obstacles and no-spray zones).
    pub headland_passes: usize,
    /// Swath direction as a bearing (degrees clockwise from north, in
    /// [0, 180)); `None` = chosen by the planner ("auto").
    pub angle_deg: Option<f64>,
    /// Fraction of a swath that neighbouring swaths share, 0..=0.5.
    pub overlap: f64,
    pub no_spray: Vec<NoSprayZone>,
    /// Speed along the swaths that gives `rate_l_ha` at `vehicle.flow_lpm`, m/s.
    pub spray_speed: f64,
    /// Prescription zones with their own rate (issue 18); outside every
    /// zone `rate_l_ha` applies. Disjoint, inside the field.
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub rate_zones: Vec<RateZone>,
}

/// A rate zone of an area job: `rate_l_ha` is sprayed inside `ring`.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct RateZone {
    /// The zone's `id`, or `zone-N` (N its place in `area.rate_zones`, from 1).
    pub id: String,
    /// Simple counter-clockwise ring (no closing duplicate), inside the field.
    pub ring: Vec<Pt>,
    /// Litres per hectare inside the zone.
    pub rate_l_ha: f64,
}

/// The speed (m/s) at which `flow_lpm` litres a minute over a `swath_m`
/// wide strip give `rate_l_ha` litres per hectare.
pub fn spray_speed(flow_lpm: f64, rate_l_ha: f64, swath_m: f64) -> f64 {
    flow_lpm / (rate_l_ha * swath_m) * 10_000.0 / 60.0
}

/// The pump flow (L/min) that lays `rate_l_ha` over a `swath_m` wide strip
/// flown at `speed` m/s (the inverse of [`spray_speed`]).
pub fn flow_for_rate(rate_l_ha: f64, swath_m: f64, speed: f64) -> f64 {
    rate_l_ha * swath_m * speed * 60.0 / 10_000.0
}

/// The level at which a pump calibrated by `curve` (`(level, L/min)`, both
/// increasing) gives `lpm`, interpolated linearly; `None` outside the curve.
pub fn level_for_flow(curve: &[(f64, f64)], lpm: f64) -> Option<f64> {
    let w = curve
        .windows(2)
        .find(|w| (w[0].1..=w[1].1).contains(&lpm))?;
    let (a, b) = (w[0], w[1]);
    Some(a.0 + (b.0 - a.0) * (lpm - a.1) / (b.1 - a.1))
}

/// The flow (L/min) of a pump calibrated by `curve` at `level`,
/// interpolated linearly; `None` outside the curve.
pub fn flow_at_level(curve: &[(f64, f64)], level: f64) -> Option<f64> {
    let w = curve
        .windows(2)
        .find(|w| (w[0].0..=w[1].0).contains(&level))?;
    let (a, b) = (w[0], w[1]);
    Some(a.1 + (b.1 - a.1) * (level - a.0) / (b.0 - a.0))
}

impl Area {
    /// The fastest speed a strip of this area is flown at, m/s: the
    /// spraying speed, or a rate zone's speed where a constant-flow pump
    /// (`flow_lpm`, no flow curve) sets its rate by the speed.
    pub fn fastest_spray_speed(&self, flow_lpm: Option<f64>, flow_curve: bool) -> f64 {
        match (flow_lpm, flow_curve) {
            (Some(flow), false) => self
                .rate_zones
                .iter()
                .map(|z| spray_speed(flow, z.rate_l_ha, self.swath_m))
                .fold(self.spray_speed, f64::max),
            _ => self.spray_speed,
        }
    }
}
