//! The validation pass: a [`Draft`] (what any of the three formats said,
//! with a label for every item) to a [`Problem`] whose invariants hold.

use super::error::ScenarioError;
use super::geometry::{dist_to_ring, inside_ring, signed_area2, simplicity_problem};
use super::model::*;
use super::raw::{Frame, RawAngle, RawKinematics, RawPlanner, RawPump, RawVehicle, Xy};
use super::Overrides;
use crate::geodesy::{LocalFrame, MAX_RANGE_M};
use std::collections::BTreeMap;

/// Most iterations a run may ask for.
pub const MAX_ITERATIONS: usize = 100_000;
/// Most particles a swarm may have.
pub const MAX_PARTICLES: usize = 100_000;
/// Highest spray altitude above home, metres.
pub const MAX_ALTITUDE_M: f64 = 1000.0;
/// Highest cruise speed, m/s.
pub const MAX_SPEED: f64 = 100.0;
/// Longest hover at a spray point, seconds.
pub const MAX_HOVER_S: f64 = 3600.0;
/// Tallest obstacle, metres.
pub const MAX_HEIGHT_M: f64 = 10_000.0;
/// Widest safety margin and waypoint radius, metres.
pub const MAX_MARGIN_M: f64 = 1000.0;
/// Largest tank, litres (bigger is no multicopter).
pub const MAX_TANK_L: f64 = 10_000.0;
/// Largest pump flow, litres per minute.
pub const MAX_FLOW_LPM: f64 = 1_000.0;
/// Longest endurance or turnaround, seconds (a day).
pub const MAX_ENDURANCE_S: f64 = 86_400.0;
/// Slowest spraying speed an area job may need, m/s.
pub const MIN_SPRAY_SPEED: f64 = 0.5;
/// Widest swath, metres.
pub const MAX_SWATH_M: f64 = 100.0;
/// Highest application rate, L/ha.
pub const MAX_RATE_L_HA: f64 = 10_000.0;
/// Most headland passes.
pub const MAX_HEADLAND_PASSES: i64 = 20;
/// Most cells the grid A* leg planner may be asked to cover.
pub const MAX_GRID_CELLS: f64 = 25.0e6;

/// A polygon ring as written, with the names to report it by.
#[derive(Clone, Debug)]
pub struct DraftRing {
    /// The polygon as a whole, e.g. `field.boundary`.
    pub name: String,
    /// Key path prefix of its vertices, e.g. `field.boundary` -> `field.boundary[3]`.
    pub vertex_prefix: String,
    pub vertices: Vec<Xy>,
}

#[derive(Clone, Debug)]
pub struct DraftSpray {
    /// e.g. `spray_points[2] (P3)`.
    pub label: String,
    /// Key of the position within the item, e.g. `at`.
    pub at_key: String,
    pub id: String,
    pub at: Xy,
    pub hover_s: Option<f64>,
    pub dose_l: Option<f64>,
}

#[derive(Clone, Debug)]
pub enum DraftShape {
    Polygon(DraftRing),
    Circle {
        center_key: String,
        center: Xy,
        radius: f64,
    },
}

#[derive(Clone, Debug)]
pub struct DraftObstacle {
    pub label: String,
    pub id: String,
    pub shape: DraftShape,
    pub height: f64,
}

/// A no-spray zone as written.
#[derive(Clone, Debug)]
pub struct DraftNoSpray {
    /// e.g. `area.no_spray[0] (pond)`.
    pub label: String,
    pub id: String,
    pub ring: DraftRing,
}

/// The `area` object as written.
#[derive(Clone, Debug)]
pub struct DraftArea {
    pub swath_m: f64,
    pub rate_l_ha: f64,
    pub headland_passes: Option<i64>,
    pub angle_deg: Option<RawAngle>,
    pub overlap: Option<f64>,
    pub no_spray: Vec<DraftNoSpray>,
    pub rate_zones: Vec<DraftRateZone>,
}

/// A rate zone as written (issue 18).
#[derive(Clone, Debug)]
pub struct DraftRateZone {
    /// e.g. `area.rate_zones[0] (north)`.
    pub label: String,
    pub id: String,
    pub ring: DraftRing,
    pub rate_l_ha: f64,
}

/// Everything a file said, in its own frame, before any check.
#[derive(Clone, Debug)]
pub struct Draft {
    pub name: String,
    pub frame: Frame,
    pub origin: Option<(f64, f64, f64)>,
    pub field: DraftRing,
    pub home_key: String,
    pub home: Xy,
    /// Height of home above the ellipsoid, used when home becomes the origin.
    pub home_alt: f64,
    pub spray: Vec<DraftSpray>,
    pub obstacles: Vec<DraftObstacle>,
    pub vehicle: RawVehicle,
    pub planner: RawPlanner,
    pub area: Option<DraftArea>,
    pub terrain: Option<super::raw::RawTerrain>,
}

fn fmt_xy(v: Xy) -> String {
    format!("[{}, {}]", v[0], v[1])
}

/// Converts positions from the file's frame to ENU metres.
struct Converter {
    frame: Frame,
    local: LocalFrame,
}

impl Converter {
    fn pt(&self, key: &str, v: Xy) -> Result<Pt, ScenarioError> {
        if !(v[0].is_finite() && v[1].is_finite()) {
            return Err(ScenarioError::invalid(
                key,
                format!("must be finite numbers, got {}", fmt_xy(v)),
            ));
        }
        let p = match self.frame {
            Frame::Enu => Pt { x: v[0], y: v[1] },
            Frame::Wgs84 => {
                check_lon_lat(key, v)?;
                self.local.latlon_to_pt(v[1], v[0])
            }
        };
        let d = p.x.hypot(p.y);
        if d > MAX_RANGE_M || !d.is_finite() {
            return Err(ScenarioError::TooFar {
                item: key.to_string(),
                distance_km: d / 1000.0,
            });
        }
        Ok(p)
    }

    fn ring(&self, r: &DraftRing) -> Result<Vec<Pt>, ScenarioError> {
        let mut v: Vec<Xy> = r.vertices.clone();
        // Accept a closed ring (GeoJSON style): drop the closing duplicate.
        if v.len() > 1 && v.first() == v.last() {
            v.pop();
        }
        let pts = v
            .iter()
            .enumerate()
            .map(|(i, &xy)| self.pt(&format!("{}[{i}]", r.vertex_prefix), xy))
            .collect::<Result<Vec<Pt>, _>>()?;
        if let Some(reason) = simplicity_problem(&pts) {
            return Err(ScenarioError::NotSimple {
                item: r.name.clone(),
                reason,
            });
        }
        Ok(ccw(pts))
    }
}

/// The ring in counter-clockwise order.
fn ccw(mut ring: Vec<Pt>) -> Vec<Pt> {
    if signed_area2(&ring) < 0.0 {
        ring.reverse();
    }
    ring
}

fn check_lon_lat(key: &str, v: Xy) -> Result<(), ScenarioError> {
    if v[0].abs() > 180.0 {
        return Err(ScenarioError::invalid(
            key,
            format!("longitude must be within ±180°, got {}", v[0]),
        ));
    }
    if v[1].abs() > 90.0 {
        return Err(ScenarioError::invalid(
            key,
            format!("latitude must be within ±90°, got {}", v[1]),
        ));
    }
    Ok(())
}

fn finite(key: &str, v: f64) -> Result<f64, ScenarioError> {
    if v.is_finite() {
        Ok(v)
    } else {
        Err(ScenarioError::invalid(
            key,
            format!("must be a finite number, got {v}"),
        ))
    }
}

fn non_negative(key: &str, v: f64) -> Result<f64, ScenarioError> {
    finite(key, v)?;
    if v < 0.0 {
        return Err(ScenarioError::invalid(
            key,
            format!("must be >= 0, got {v}"),
        ));
    }
    Ok(v)
}

fn positive(key: &str, v: f64) -> Result<f64, ScenarioError> {
    finite(key, v)?;
    if v <= 0.0 {
        return Err(ScenarioError::invalid(key, format!("must be > 0, got {v}")));
    }
    Ok(v)
}

/// An item's id: not empty, and not one an earlier item of its list has
/// (`seen` maps each id to the label of the item that took it).
fn unique_id(
    seen: &mut BTreeMap<String, String>,
    id: &str,
    label: &str,
) -> Result<(), ScenarioError> {
    if id.trim().is_empty() {
        return Err(ScenarioError::invalid(
            format!("{label}: id"),
            "must not be empty",
        ));
    }
    if seen.insert(id.to_string(), label.to_string()).is_some() {
        return Err(ScenarioError::DuplicateId {
            id: id.to_string(),
            item: label.to_string(),
        });
    }
    Ok(())
}

/// `v` no larger than `hi` (bounds that keep later f32 fields and grids sane).
fn at_most(key: &str, v: f64, hi: f64) -> Result<f64, ScenarioError> {
    if v > hi {
        return Err(ScenarioError::invalid(
            key,
            format!("must be at most {hi}, got {v}"),
        ));
    }
    Ok(v)
}

fn int_in(key: &str, v: i64, lo: i64, hi: i64) -> Result<i64, ScenarioError> {
    if v < lo || v > hi {
        return Err(ScenarioError::invalid(
            key,
            format!("must be within {lo}..={hi}, got {v}"),
        ));
    }
    Ok(v)
}

fn missing(key: &str) -> ScenarioError {
    ScenarioError::MissingKey {
        key: key.to_string(),
        line: None,
        column: None,
    }
}

/// Defaults for the vehicle keys a GeoJSON file cannot carry.
pub fn geojson_vehicle_defaults() -> RawVehicle {
    RawVehicle {
        autopilot: Some(Autopilot::ArduPilot),
        altitude: Some(5.0),
        speed: Some(5.0),
        pump: Some(RawPump::Servo {
            channel: 9,
            on_pwm: 1900,
            off_pwm: 1100,
            flow_curve: None,
        }),
        ..RawVehicle::default()
    }
}

fn vehicle(raw: &RawVehicle, o: &Overrides) -> Result<Vehicle, ScenarioError> {
    let autopilot = o
        .autopilot
        .or(raw.autopilot)
        .ok_or_else(|| missing("vehicle.autopilot"))?;
    let altitude = o
        .altitude
        .or(raw.altitude)
        .ok_or_else(|| missing("vehicle.altitude"))?;
    let altitude = at_most(
        "vehicle.altitude",
        positive("vehicle.altitude", altitude)?,
        MAX_ALTITUDE_M,
    )?;
    let speed = o
        .speed
        .or(raw.speed)
        .ok_or_else(|| missing("vehicle.speed"))?;
    let speed = at_most(
        "vehicle.speed",
        positive("vehicle.speed", speed)?,
        MAX_SPEED,
    )?;
    let waypoint_radius = at_most(
        "vehicle.waypoint_radius",
        positive(
            "vehicle.waypoint_radius",
            o.waypoint_radius.or(raw.waypoint_radius).unwrap_or(2.0),
        )?,
        MAX_MARGIN_M,
    )?;
    let finish = o.finish.or(raw.finish).unwrap_or(Finish::Rtl);
    let point_accept_radius = at_most(
        "vehicle.point_accept_radius",
        positive(
            "vehicle.point_accept_radius",
            o.point_accept_radius
                .or(raw.point_accept_radius)
                .unwrap_or(0.3),
        )?,
        MAX_MARGIN_M,
    )?;
    let max_speed = at_most(
        "vehicle.max_speed",
        positive(
            "vehicle.max_speed",
            o.max_speed.or(raw.max_speed).unwrap_or(10.0),
        )?,
        MAX_SPEED,
    )?;
    let tank_l = o
        .tank_l
        .or(raw.tank_l)
        .map(|v| at_most("vehicle.tank_l", positive("vehicle.tank_l", v)?, MAX_TANK_L))
        .transpose()?;
    let flow_lpm = o
        .flow_lpm
        .or(raw.flow_lpm)
        .map(|v| {
            at_most(
                "vehicle.flow_lpm",
                positive("vehicle.flow_lpm", v)?,
                MAX_FLOW_LPM,
            )
        })
        .transpose()?;
    let endurance_s = o
        .endurance_s
        .or(raw.endurance_s)
        .map(|v| {
            at_most(
                "vehicle.endurance_s",
                positive("vehicle.endurance_s", v)?,
                MAX_ENDURANCE_S,
            )
        })
        .transpose()?;
    let turnaround_s = at_most(
        "vehicle.turnaround_s",
        non_negative(
            "vehicle.turnaround_s",
            o.turnaround_s.or(raw.turnaround_s).unwrap_or(180.0),
        )?,
        MAX_ENDURANCE_S,
    )?;
    let kinematics = kinematics(raw.kinematics.as_ref(), autopilot)?;
    // ArduPilot's ranges: SPRAY_PUMP_RATE and SPRAY_PUMP_MIN 0..100 %,
    // SPRAY_SPEED_MIN 0..1000 cm/s
    let ranged = |key: &str, v: Option<f64>, hi: f64| {
        v.map(|v| at_most(key, non_negative(key, v)?, hi))
            .transpose()
    };
    let sprayer = SprayerParams {
        pump_rate: ranged("vehicle.spray_pump_rate", raw.spray_pump_rate, 100.0)?,
        pump_min: ranged("vehicle.spray_pump_min", raw.spray_pump_min, 100.0)?,
        speed_min_cms: ranged("vehicle.spray_speed_min", raw.spray_speed_min, 1000.0)?,
    };
    // the file's flow curve is the pump's calibration: it stays with a
    // pump given on the command line of the same method
    let (pump, flow_curve) = match (&o.pump, raw.pump.as_ref()) {
        (Some(p), r) => {
            let p = check_pump_model(p)?;
            let curve = match r {
                Some(r) if std::mem::discriminant(&pump(r)?) == std::mem::discriminant(&p) => {
                    flow_curve(r, &p)?
                }
                _ => None,
            };
            (p, curve)
        }
        (None, r) => {
            let r = r.ok_or_else(|| missing("vehicle.pump"))?;
            let p = pump(r)?;
            let curve = flow_curve(r, &p)?;
            (p, curve)
        }
    };
    let (method, supported) = match (&pump, autopilot) {
        (Pump::Servo { .. }, a) => ("servo", a == Autopilot::ArduPilot),
        (Pump::Relay { .. }, a) => ("relay", a == Autopilot::ArduPilot),
        (Pump::Sprayer, a) => ("sprayer", a == Autopilot::ArduPilot),
        (Pump::Actuator { .. }, a) => ("actuator", a == Autopilot::Px4),
    };
    if !supported {
        let hint = match autopilot {
            Autopilot::Px4 => {
                "px4 rejects DO_SET_SERVO, DO_SET_RELAY and DO_SPRAYER in missions: use method `actuator`"
            }
            Autopilot::ArduPilot => {
                "ardupilot does not run DO_SET_ACTUATOR in missions: use method `servo`, `relay` or `sprayer`"
            }
        };
        return Err(ScenarioError::invalid(
            "vehicle.pump.method",
            format!(
                "`{method}` is not supported on {}: {hint}",
                autopilot_name(autopilot)
            ),
        ));
    }
    Ok(Vehicle {
        autopilot,
        altitude,
        speed,
        pump,
        finish,
        waypoint_radius,
        point_accept_radius,
        max_speed,
        tank_l,
        flow_lpm,
        endurance_s,
        turnaround_s,
        kinematics,
        sprayer,
        flow_curve,
    })
}

/// `vehicle.pump.flow_curve`: at least two `[level, L/min]` pairs, both
/// strictly increasing, levels in the method's range and the off level
/// outside the curve (a level on it always means "pump on").
fn flow_curve(raw: &RawPump, pump: &Pump) -> Result<Option<Vec<(f64, f64)>>, ScenarioError> {
    let (given, lo, hi, off) = match (raw, pump) {
        (RawPump::Servo { flow_curve, .. }, Pump::Servo { off_pwm, .. }) => {
            (flow_curve, 800.0, 2200.0, f64::from(*off_pwm))
        }
        (RawPump::Actuator { flow_curve, .. }, Pump::Actuator { off_value, .. }) => {
            (flow_curve, -1.0, 1.0, f64::from(*off_value))
        }
        _ => return Ok(None),
    };
    let Some(given) = given else {
        return Ok(None);
    };
    let key = "vehicle.pump.flow_curve";
    if given.len() < 2 {
        return Err(ScenarioError::invalid(
            key,
            format!(
                "needs at least 2 [level, L/min] pairs to interpolate, got {}",
                given.len()
            ),
        ));
    }
    let mut out: Vec<(f64, f64)> = Vec::with_capacity(given.len());
    for (i, &[level, lpm]) in given.iter().enumerate() {
        let k = format!("{key}[{i}]");
        if !(level.is_finite() && lpm.is_finite()) {
            return Err(ScenarioError::invalid(
                k,
                format!("must be finite numbers, got [{level}, {lpm}]"),
            ));
        }
        if !(lo..=hi).contains(&level) {
            return Err(ScenarioError::invalid(
                k,
                format!("level {level} is outside {lo}..={hi}"),
            ));
        }
        if !(0.0..=MAX_FLOW_LPM).contains(&lpm) {
            return Err(ScenarioError::invalid(
                k,
                format!("flow {lpm} L/min is outside 0..={MAX_FLOW_LPM}"),
            ));
        }
        if let Some(&(l0, f0)) = out.last() {
            if level <= l0 || lpm <= f0 {
                return Err(ScenarioError::invalid(
                    k,
                    format!(
                        "[{level}, {lpm}] after [{l0}, {f0}]: levels and flows must both increase (a monotonic calibration)"
                    ),
                ));
            }
        }
        out.push((level, lpm));
    }
    let (first, last) = (out[0].0, out[out.len() - 1].0);
    if (first..=last).contains(&off) {
        return Err(ScenarioError::invalid(
            key,
            format!("spans {first}..={last}, which holds the pump's off level {off}: the off level must lie outside the curve"),
        ));
    }
    Ok(Some(out))
}

/// `vehicle.kinematics`: each key over the autopilot's default.
fn kinematics(
    raw: Option<&RawKinematics>,
    autopilot: Autopilot,
) -> Result<Kinematics, ScenarioError> {
    let d = Kinematics::defaults(autopilot);
    let Some(r) = raw else {
        return Ok(d);
    };
    // (key, given, default, zero allowed, upper bound)
    let get = |key: &str, v: Option<f64>, default: f64, zero_ok: bool, hi: f64| {
        let key = format!("vehicle.kinematics.{key}");
        match v {
            None => Ok(default),
            Some(v) if zero_ok => at_most(&key, non_negative(&key, v)?, hi),
            Some(v) => at_most(&key, positive(&key, v)?, hi),
        }
    };
    Ok(Kinematics {
        accel: get("accel", r.accel, d.accel, false, 50.0)?,
        jerk: get("jerk", r.jerk, d.jerk, false, 500.0)?,
        climb_speed: get(
            "climb_speed",
            r.climb_speed,
            d.climb_speed,
            false,
            MAX_SPEED,
        )?,
        descent_speed: get(
            "descent_speed",
            r.descent_speed,
            d.descent_speed,
            false,
            MAX_SPEED,
        )?,
        land_speed: get("land_speed", r.land_speed, d.land_speed, false, MAX_SPEED)?,
        land_alt_low: get(
            "land_alt_low",
            r.land_alt_low,
            d.land_alt_low,
            true,
            MAX_ALTITUDE_M,
        )?,
        rtl_alt: get("rtl_alt", r.rtl_alt, d.rtl_alt, true, MAX_ALTITUDE_M)?,
        rtl_loiter_s: get(
            "rtl_loiter_s",
            r.rtl_loiter_s,
            d.rtl_loiter_s,
            true,
            MAX_ENDURANCE_S,
        )?,
        rtl_speed: get("rtl_speed", r.rtl_speed, d.rtl_speed, false, MAX_SPEED)?,
    })
}

fn autopilot_name(a: Autopilot) -> &'static str {
    match a {
        Autopilot::ArduPilot => "ardupilot",
        Autopilot::Px4 => "px4",
    }
}

fn pump(raw: &RawPump) -> Result<Pump, ScenarioError> {
    Ok(match *raw {
        RawPump::Servo {
            channel,
            on_pwm,
            off_pwm,
            ..
        } => Pump::Servo {
            channel: int_in("vehicle.pump.channel", channel, 1, 32)? as u8,
            on_pwm: int_in("vehicle.pump.on_pwm", on_pwm, 800, 2200)? as u16,
            off_pwm: int_in("vehicle.pump.off_pwm", off_pwm, 800, 2200)? as u16,
        },
        RawPump::Relay { relay } => Pump::Relay {
            relay: int_in("vehicle.pump.relay", relay, 0, 15)? as u8,
        },
        RawPump::Sprayer {} => Pump::Sprayer,
        RawPump::Actuator {
            index,
            on_value,
            off_value,
            ..
        } => Pump::Actuator {
            index: int_in("vehicle.pump.index", index, 1, 6)? as u8,
            on_value: actuator_value("vehicle.pump.on_value", on_value)?,
            off_value: actuator_value("vehicle.pump.off_value", off_value)?,
        },
    })
}

/// Checks a pump given as a model value (from overrides).
fn check_pump_model(p: &Pump) -> Result<Pump, ScenarioError> {
    let raw = match *p {
        Pump::Servo {
            channel,
            on_pwm,
            off_pwm,
        } => RawPump::Servo {
            channel: channel.into(),
            on_pwm: on_pwm.into(),
            off_pwm: off_pwm.into(),
            flow_curve: None,
        },
        Pump::Relay { relay } => RawPump::Relay {
            relay: relay.into(),
        },
        Pump::Sprayer => RawPump::Sprayer {},
        Pump::Actuator {
            index,
            on_value,
            off_value,
        } => RawPump::Actuator {
            index: index.into(),
            on_value: on_value.into(),
            off_value: off_value.into(),
            flow_curve: None,
        },
    };
    pump(&raw)
}

fn actuator_value(key: &str, v: f64) -> Result<f32, ScenarioError> {
    finite(key, v)?;
    if !(-1.0..=1.0).contains(&v) {
        return Err(ScenarioError::invalid(
            key,
            format!("must be within -1..=1, got {v}"),
        ));
    }
    Ok(v as f32)
}

fn planner(raw: &RawPlanner, o: &Overrides) -> Result<PlannerConfig, ScenarioError> {
    let d = PlannerConfig::default();
    let count =
        |key: &str, over: Option<usize>, file: Option<i64>, dflt: usize, lo: i64, hi: usize| {
            let v = match over {
                Some(v) => i64::try_from(v).unwrap_or(i64::MAX),
                None => file.unwrap_or(dflt as i64),
            };
            int_in(key, v, lo, hi as i64).map(|v| v as usize)
        };
    let particles = count(
        "planner.particles",
        o.particles,
        raw.particles,
        d.particles,
        1,
        MAX_PARTICLES,
    )?;
    let iterations = count(
        "planner.iterations",
        o.iterations,
        raw.iterations,
        d.iterations,
        0,
        MAX_ITERATIONS,
    )?;
    let clusters = count(
        "planner.clusters",
        o.clusters,
        raw.clusters,
        d.clusters,
        0,
        MAX_PARTICLES,
    )?;
    let f = |key: &str, over: Option<f64>, file: Option<f64>, dflt: f64| {
        non_negative(key, over.or(file).unwrap_or(dflt))
    };
    let w_max = f("planner.w_max", o.w_max, raw.w_max, d.w_max)?;
    let w_min = f("planner.w_min", o.w_min, raw.w_min, d.w_min)?;
    if w_min > w_max {
        return Err(ScenarioError::invalid(
            "planner.w_min",
            format!("must be <= planner.w_max ({w_max}), got {w_min}"),
        ));
    }
    let phi = raw.phi.unwrap_or(d.phi);
    for (i, &v) in phi.iter().enumerate() {
        non_negative(&format!("planner.phi[{i}]"), v)?;
    }
    Ok(PlannerConfig {
        seed: o.seed.or(raw.seed).unwrap_or(d.seed),
        safety_margin: at_most(
            "planner.safety_margin",
            f(
                "planner.safety_margin",
                o.safety_margin,
                raw.safety_margin,
                d.safety_margin,
            )?,
            MAX_MARGIN_M,
        )?,
        particles,
        iterations,
        c1: f("planner.c1", o.c1, raw.c1, d.c1)?,
        c2: f("planner.c2", o.c2, raw.c2, d.c2)?,
        w_max,
        w_min,
        alpha: f("planner.alpha", o.alpha, raw.alpha, d.alpha)?,
        beta: f("planner.beta", o.beta, raw.beta, d.beta)?,
        clusters,
        mode: o.mode.or(raw.mode).unwrap_or(d.mode),
        leg_planner: o.leg_planner.or(raw.leg_planner).unwrap_or(d.leg_planner),
        grid_resolution: positive(
            "planner.grid_resolution",
            o.grid_resolution
                .or(raw.grid_resolution)
                .unwrap_or(d.grid_resolution),
        )?,
        heuristic: o.heuristic.or(raw.heuristic).unwrap_or(d.heuristic),
        smooth: o.smooth.or(raw.smooth).unwrap_or(d.smooth),
        phi,
    })
}

/// Runs every check and builds the [`Problem`].
pub fn validate(draft: Draft, o: &Overrides) -> Result<Problem, ScenarioError> {
    let origin = match (draft.origin, draft.frame) {
        (Some((lat, lon, alt)), _) => {
            finite("origin.lat", lat)?;
            finite("origin.lon", lon)?;
            finite("origin.alt", alt)?;
            if lat.abs() > 90.0 {
                return Err(ScenarioError::invalid(
                    "origin.lat",
                    format!("must be within ±90°, got {lat}"),
                ));
            }
            if lon.abs() > 180.0 {
                return Err(ScenarioError::invalid(
                    "origin.lon",
                    format!("must be within ±180°, got {lon}"),
                ));
            }
            Geodetic { lat, lon, alt }
        }
        (None, Frame::Wgs84) => {
            let h = draft.home;
            if !(h[0].is_finite() && h[1].is_finite()) {
                return Err(ScenarioError::invalid(
                    draft.home_key.as_str(),
                    format!("must be finite numbers, got {}", fmt_xy(h)),
                ));
            }
            check_lon_lat(&draft.home_key, h)?;
            let alt = finite(&format!("{}: alt", draft.home_key), draft.home_alt)?;
            Geodetic {
                lat: h[1],
                lon: h[0],
                alt,
            }
        }
        (None, Frame::Enu) => return Err(missing("origin")),
    };
    let conv = Converter {
        frame: draft.frame,
        local: LocalFrame::new(origin),
    };

    let vehicle = vehicle(&draft.vehicle, o)?;
    let planner = planner(&draft.planner, o)?;

    let field = conv.ring(&draft.field)?;
    let home = conv.pt(&draft.home_key, draft.home)?;
    check_inside(&field, home, "home")?;

    if draft.spray.is_empty() && draft.area.is_none() {
        return Err(ScenarioError::NoSprayPoints);
    }
    let mut seen: BTreeMap<String, String> = BTreeMap::new();
    let mut spray_points = Vec::with_capacity(draft.spray.len());
    for s in &draft.spray {
        unique_id(&mut seen, &s.id, &s.label)?;
        let key = format!("{}: hover_s", s.label);
        let hover_s = at_most(
            &key,
            non_negative(&key, s.hover_s.unwrap_or(2.0))?,
            MAX_HOVER_S,
        )?;
        let at = conv.pt(&format!("{}: {}", s.label, s.at_key), s.at)?;
        check_inside(&field, at, &s.label)?;
        let dose_l = s
            .dose_l
            .map(|v| {
                let key = format!("{}: dose_l", s.label);
                at_most(&key, non_negative(&key, v)?, MAX_TANK_L)
            })
            .transpose()?;
        if let Some(tank) = vehicle.tank_l {
            if dose_l.is_none() && vehicle.flow_lpm.is_none() {
                let any_dose = draft.spray.iter().any(|d| d.dose_l.is_some());
                return Err(ScenarioError::invalid(
                    if any_dose {
                        format!("{}: dose_l", s.label)
                    } else {
                        "vehicle.tank_l".to_string()
                    },
                    if any_dose {
                        format!("missing: vehicle.tank_l ({tank} L) is set and there is no vehicle.flow_lpm to compute this point's dose from its hover_s")
                    } else {
                        format!("{tank} L is set, but nothing would fill it: give vehicle.flow_lpm (the dose is flow_lpm * hover_s / 60) or a dose_l on the spray points")
                    },
                ));
            }
        }
        spray_points.push(SprayPoint {
            id: s.id.clone(),
            at,
            hover_s,
            dose_l,
        });
    }
    check_spacing(&spray_points, &draft.spray)?;
    if planner.clusters > spray_points.len() {
        return Err(ScenarioError::invalid(
            "planner.clusters",
            format!(
                "must be at most the number of spray points ({}), got {}",
                spray_points.len(),
                planner.clusters
            ),
        ));
    }

    let mut seen: BTreeMap<String, String> = BTreeMap::new();
    let mut obstacles = Vec::with_capacity(draft.obstacles.len());
    for ob in &draft.obstacles {
        unique_id(&mut seen, &ob.id, &ob.label)?;
        let key = format!("{}: height", ob.label);
        let height = at_most(&key, non_negative(&key, ob.height)?, MAX_HEIGHT_M)?;
        let shape = match &ob.shape {
            DraftShape::Polygon(r) => Shape::Polygon(conv.ring(r)?),
            DraftShape::Circle {
                center_key,
                center,
                radius,
            } => {
                let key = format!("{}: circle.radius", ob.label);
                let radius = at_most(&key, positive(&key, *radius)?, MAX_RANGE_M)?;
                let center = conv.pt(&format!("{}: {center_key}", ob.label), *center)?;
                Shape::Circle { center, radius }
            }
        };
        obstacles.push(Obstacle {
            id: ob.id.clone(),
            shape,
            height,
        });
    }

    if planner.leg_planner == LegPlannerKind::Grid || planner.mode == Mode::Paper {
        check_grid_size(&field, planner.grid_resolution)?;
    }

    let area = match &draft.area {
        Some(a) => Some(area(a, &vehicle, &conv, &field)?),
        None => None,
    };

    let terrain = terrain(&draft, &vehicle)?;
    Ok(Problem {
        terrain,
        area,
        name: draft.name,
        origin,
        field,
        home,
        spray_points,
        obstacles,
        vehicle,
        planner,
    })
}

/// The `terrain` object and `vehicle.terrain_tolerance`.
fn terrain(draft: &Draft, vehicle: &Vehicle) -> Result<Terrain, ScenarioError> {
    let raw = draft.terrain.clone().unwrap_or_default();
    let tolerance = match draft.vehicle.terrain_tolerance {
        None => DEFAULT_TERRAIN_TOLERANCE,
        Some(t) => {
            let t = positive("vehicle.terrain_tolerance", t)?;
            if t >= vehicle.altitude {
                return Err(ScenarioError::Invalid {
                    key: "vehicle.terrain_tolerance".to_string(),
                    message: format!(
                        "must be below vehicle.altitude ({} m), got {t}",
                        vehicle.altitude
                    ),
                });
            }
            t
        }
    };
    if let Some(d) = &raw.dem {
        if d.trim().is_empty() {
            return Err(ScenarioError::Invalid {
                key: "terrain.dem".to_string(),
                message: "is empty (a DEM file relative to the scenario)".to_string(),
            });
        }
    }
    let spacing_m = match raw.spacing_m {
        None => DEFAULT_TERRAIN_SPACING_M,
        Some(v) if v.is_finite() && v.fract() == 0.0 && (1.0..=65535.0).contains(&v) => v as u16,
        Some(v) => {
            return Err(ScenarioError::Invalid {
                key: "terrain.spacing_m".to_string(),
                message: format!(
                    "must be the vehicle's TERRAIN_SPACING, a whole number of metres from 1 to 65535, got {v}"
                ),
            })
        }
    };
    Ok(Terrain {
        dem: raw.dem,
        frame: raw.frame,
        tolerance,
        follow: raw.follow.unwrap_or(TerrainFollow::Database),
        spacing_m,
    })
}

/// Checks the `area` object (see the module docs of [`super`]).
fn area(
    a: &DraftArea,
    vehicle: &Vehicle,
    conv: &Converter,
    field: &[Pt],
) -> Result<Area, ScenarioError> {
    let swath_m = at_most(
        "area.swath_m",
        positive("area.swath_m", a.swath_m)?,
        MAX_SWATH_M,
    )?;
    let rate_l_ha = at_most(
        "area.rate_l_ha",
        positive("area.rate_l_ha", a.rate_l_ha)?,
        MAX_RATE_L_HA,
    )?;
    let headland_passes = int_in(
        "area.headland_passes",
        a.headland_passes.unwrap_or(1),
        0,
        MAX_HEADLAND_PASSES,
    )? as usize;
    let angle_deg = match &a.angle_deg {
        None => None,
        Some(RawAngle::Word(w)) if w == "auto" => None,
        Some(RawAngle::Word(w)) => {
            return Err(ScenarioError::invalid(
                "area.angle_deg",
                format!("must be a bearing in degrees or \"auto\", got \"{w}\""),
            ))
        }
        Some(RawAngle::Deg(d)) => {
            let d = finite("area.angle_deg", *d)?;
            if !(-360.0..=360.0).contains(&d) {
                return Err(ScenarioError::invalid(
                    "area.angle_deg",
                    format!("must be within -360..=360 degrees, got {d}"),
                ));
            }
            // a swath and its reverse are the same line
            Some(d.rem_euclid(180.0))
        }
    };
    let overlap = non_negative("area.overlap", a.overlap.unwrap_or(0.0))?;
    if overlap > 0.5 {
        return Err(ScenarioError::invalid(
            "area.overlap",
            format!("must be a fraction of the swath within 0..=0.5, got {overlap}"),
        ));
    }
    let Some(flow) = vehicle.flow_lpm else {
        return Err(ScenarioError::invalid(
            "area.rate_l_ha",
            "needs vehicle.flow_lpm (the pump's flow in litres per minute) to set the spraying speed",
        ));
    };
    let speed = spray_speed(flow, rate_l_ha, swath_m);
    if !(MIN_SPRAY_SPEED..=vehicle.max_speed).contains(&speed) {
        return Err(ScenarioError::invalid(
            "area.rate_l_ha",
            format!(
                "of {rate_l_ha} L/ha over a {swath_m} m swath at vehicle.flow_lpm {flow} L/min needs a spraying speed of {speed:.3} m/s, \
                 outside {MIN_SPRAY_SPEED}..={} m/s (vehicle.max_speed)",
                vehicle.max_speed
            ),
        ));
    }
    let mut seen: BTreeMap<String, String> = BTreeMap::new();
    let mut no_spray = Vec::with_capacity(a.no_spray.len());
    for z in &a.no_spray {
        unique_id(&mut seen, &z.id, &z.label)?;
        let ring = conv.ring(&z.ring)?;
        check_zone_in_field(field, &ring, &z.label, "a no-spray zone")?;
        no_spray.push(NoSprayZone {
            id: z.id.clone(),
            ring,
        });
    }
    let rate_zones = rate_zones(a, vehicle, conv, field, swath_m, flow, speed)?;
    Ok(Area {
        swath_m,
        rate_l_ha,
        headland_passes,
        angle_deg,
        overlap,
        no_spray,
        spray_speed: speed,
        rate_zones,
    })
}

/// `area.rate_zones` (issue 18): each a simple ring inside the field, none
/// overlapping another, a finite rate in (0, 10000] L/ha that the pump can
/// give: by the speed (a constant-flow pump and the sprayer: within
/// 0.5..=`vehicle.max_speed`) or, with `vehicle.pump.flow_curve`, by a
/// level on the curve at the area's spraying speed.
fn rate_zones(
    a: &DraftArea,
    vehicle: &Vehicle,
    conv: &Converter,
    field: &[Pt],
    swath_m: f64,
    flow: f64,
    speed: f64,
) -> Result<Vec<RateZone>, ScenarioError> {
    use geo::{Area as _, BooleanOps};
    if let (Some(curve), false) = (&vehicle.flow_curve, a.rate_zones.is_empty()) {
        let (f0, f1) = (curve[0].1, curve[curve.len() - 1].1);
        if !(f0..=f1).contains(&flow) {
            return Err(ScenarioError::invalid(
                "vehicle.flow_lpm",
                format!("{flow} L/min (the area's own rate) is outside vehicle.pump.flow_curve ({f0}..={f1} L/min)"),
            ));
        }
    }
    let mut seen: BTreeMap<String, String> = BTreeMap::new();
    let mut out: Vec<RateZone> = Vec::with_capacity(a.rate_zones.len());
    let mut polys: Vec<geo::Polygon<f64>> = Vec::new();
    for z in &a.rate_zones {
        unique_id(&mut seen, &z.id, &z.label)?;
        let key = format!("{}: rate_l_ha", z.label);
        let rate = at_most(&key, positive(&key, z.rate_l_ha)?, MAX_RATE_L_HA)?;
        let ring = conv.ring(&z.ring)?;
        check_zone_in_field(field, &ring, &z.label, "a rate zone")?;
        let poly = geo::Polygon::new(geo::LineString::from(ring.clone()), vec![]);
        for (j, q) in polys.iter().enumerate() {
            let common = poly.intersection(q).unsigned_area();
            if common > ZONE_OVERLAP_TOL_M2 {
                return Err(ScenarioError::invalid(
                    z.label.clone(),
                    format!(
                        "overlaps {} by {common:.2} m²: rate zones must not overlap (which rate would apply?)",
                        a.rate_zones[j].label
                    ),
                ));
            }
        }
        match &vehicle.flow_curve {
            Some(curve) => {
                let need = flow_for_rate(rate, swath_m, speed);
                let (f0, f1) = (curve[0].1, curve[curve.len() - 1].1);
                if !(f0..=f1).contains(&need) {
                    return Err(ScenarioError::invalid(
                        key,
                        format!(
                            "of {rate} L/ha over a {swath_m} m swath at the spraying speed {speed:.3} m/s needs {need:.3} L/min, \
                             outside vehicle.pump.flow_curve ({f0}..={f1} L/min)"
                        ),
                    ));
                }
            }
            None => {
                let v = spray_speed(flow, rate, swath_m);
                if !(MIN_SPRAY_SPEED..=vehicle.max_speed).contains(&v) {
                    return Err(ScenarioError::invalid(
                        key,
                        format!(
                            "of {rate} L/ha over a {swath_m} m swath at vehicle.flow_lpm {flow} L/min needs a spraying speed of {v:.3} m/s, \
                             outside {MIN_SPRAY_SPEED}..={} m/s (vehicle.max_speed; a constant-flow pump sets the rate by the speed)",
                            vehicle.max_speed
                        ),
                    ));
                }
            }
        }
        polys.push(poly);
        out.push(RateZone {
            id: z.id.clone(),
            ring,
            rate_l_ha: rate,
        });
    }
    Ok(out)
}

/// Rate zones sharing less than this (m²) only touch (the polygon
/// arithmetic's noise on a shared border).
pub const ZONE_OVERLAP_TOL_M2: f64 = 0.01;

/// A no-spray zone must lie in the field: every vertex inside it or on its
/// boundary (within 1 cm), and no zone edge may cross the boundary.
fn check_zone_in_field(
    field: &[Pt],
    ring: &[Pt],
    label: &str,
    what: &str,
) -> Result<(), ScenarioError> {
    const TOL: f64 = 0.01;
    for (i, &p) in ring.iter().enumerate() {
        if !inside_ring(p, field) && dist_to_ring(p, field) > TOL {
            return Err(ScenarioError::OutsideField {
                item: format!("{label}: polygon[{i}]"),
                where_: format!(
                    "lies outside the field ({:.2} m beyond its boundary): {what} must be inside the field",
                    dist_to_ring(p, field)
                ),
            });
        }
    }
    let n = ring.len();
    for i in 0..n {
        let (a, b) = (ring[i], ring[(i + 1) % n]);
        if crate::geom::segment_leaves_ring(a, b, field, TOL) {
            return Err(ScenarioError::OutsideField {
                item: format!("{label}: polygon edge {i}"),
                where_: format!("leaves the field: {what} must be inside the field"),
            });
        }
    }
    Ok(())
}

fn check_inside(field: &[Pt], p: Pt, item: &str) -> Result<(), ScenarioError> {
    let scale = field
        .iter()
        .map(|q| q.x.abs().max(q.y.abs()))
        .fold(1.0, f64::max);
    if dist_to_ring(p, field) <= 1e-9 * scale {
        return Err(ScenarioError::OutsideField {
            item: item.to_string(),
            where_: "lies on the field boundary (it must be inside)".to_string(),
        });
    }
    if !inside_ring(p, field) {
        return Err(ScenarioError::OutsideField {
            item: item.to_string(),
            where_: "lies outside the field".to_string(),
        });
    }
    Ok(())
}

fn check_grid_size(field: &[Pt], res: f64) -> Result<(), ScenarioError> {
    let (mut x0, mut y0, mut x1, mut y1) = (f64::MAX, f64::MAX, f64::MIN, f64::MIN);
    for p in field {
        x0 = x0.min(p.x);
        y0 = y0.min(p.y);
        x1 = x1.max(p.x);
        y1 = y1.max(p.y);
    }
    let (w, h) = (((x1 - x0) / res).ceil(), ((y1 - y0) / res).ceil());
    if w * h > MAX_GRID_CELLS {
        let min_res = ((x1 - x0) * (y1 - y0) / MAX_GRID_CELLS).sqrt();
        return Err(ScenarioError::invalid(
            "planner.grid_resolution",
            format!(
                "of {res} m makes a {w} x {h} cell grid over this field (at most {MAX_GRID_CELLS} cells): \
                 use at least {:.2} m, or the visibility leg planner",
                min_res
            ),
        ));
    }
    Ok(())
}

/// Spray points must be at least this far apart (metres): two requests for
/// the same spot are ambiguous (twice the dose, or a duplicate?), and the
/// mission check tells dwells apart by position.
pub const MIN_SPRAY_SPACING_M: f64 = 0.1;

/// Error naming the first pair of spray points closer than
/// [`MIN_SPRAY_SPACING_M`] (a sweep over x, so 1000 points cost little).
fn check_spacing(points: &[SprayPoint], drafts: &[DraftSpray]) -> Result<(), ScenarioError> {
    let mut idx: Vec<usize> = (0..points.len()).collect();
    idx.sort_by(|&a, &b| points[a].at.x.total_cmp(&points[b].at.x).then(a.cmp(&b)));
    let mut close: Option<(usize, usize, f64)> = None;
    for (k, &i) in idx.iter().enumerate() {
        for &j in &idx[k + 1..] {
            let (p, q) = (points[i].at, points[j].at);
            if q.x - p.x >= MIN_SPRAY_SPACING_M {
                break;
            }
            let d = (q.x - p.x).hypot(q.y - p.y);
            let (a, b) = (i.min(j), i.max(j));
            if d < MIN_SPRAY_SPACING_M && close.is_none_or(|c| (a, b) < (c.0, c.1)) {
                close = Some((a, b, d));
            }
        }
    }
    match close {
        None => Ok(()),
        Some((a, b, d)) => Err(ScenarioError::invalid(
            drafts[b].label.clone(),
            format!(
                "is {:.1} cm from {}: spray points must be at least {:.0} cm apart; list the spot once (with the longer hover_s)",
                d * 100.0,
                drafts[a].label,
                MIN_SPRAY_SPACING_M * 100.0
            ),
        )),
    }
}
