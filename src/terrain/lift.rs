//! The terrain stage of the flow: a built mission (positions in the local
//! frame, heights above home) lifted over a DEM, so that the spray height is
//! held above the ground under the vehicle (pure).
//!
//! - AMSL (the default with a DEM, both autopilots): every navigation item
//!   in `MAV_FRAME_GLOBAL` at ground + `altitude`, with interstitial
//!   waypoints only where the straight 3D line would leave the band
//!   ([`super::profile`]): within the tolerance while the pump is on, never
//!   lower than `altitude - tolerance` otherwise.
//! - Terrain frame (ArduPilot only): every navigation item in
//!   `MAV_FRAME_GLOBAL_TERRAIN_ALT`. The vehicle follows the ground it
//!   measures between them, holding the height interpolated along the leg:
//!   - with a rangefinder (`terrain.follow: "rangefinder"`) the real ground,
//!     so every item is at `altitude` and no interstitials are needed;
//!   - with its terrain database (the default) the ground it was sent,
//!     whole metres at `TERRAIN_SPACING` ([`super::grid::held_height`]),
//!     relative to the same at home (`height_above_terrain`). That ground
//!     is off the DEM by the rounding and by what a bilinear at the spacing
//!     misses, so each item is at `altitude` plus that error (the DEM less
//!     the held ground, less the same at home) and interstitials hold the
//!     band where the error bends, as the AMSL profile does over the DEM.
//!
//! Then the 3D walk ([`walk`]) proves the written mission safe over the DEM:
//! every leg and every rounded corner (the chord across the waypoint radius)
//! within the band, overflown obstacles cleared by 1 m, and the end of the
//! sortie: an RTL is kept only when its straight line home at
//! max(current, home ground + `rtl_alt`) clears the ground, otherwise the
//! sortie returns by terrain-following waypoints and lands.

use super::profile::{blend_corners, fewest_waypoints, Band, Blend, Knot};
use super::{Dem, TerrainError};
use crate::geodesy::LocalFrame;
use crate::geom::{dist, lerp, point_in_ring};
use crate::mission::pump::{PumpEffect, PumpModel};
use crate::mission::{cmd, frame, BuiltMission, MissionItem};
use crate::scenario::model::{Autopilot, Problem, Pt, Pump, Shape};

/// `MAV_FRAME_GLOBAL_TERRAIN_ALT`: altitude above the terrain under the vehicle.
pub const GLOBAL_TERRAIN_ALT: u8 = 10;

/// An origin altitude further than this from the DEM is a wrong DEM or datum.
pub const MAX_ORIGIN_OFFSET_M: f64 = 10.0;

/// Obstacles flown over are cleared by at least this, metres.
pub const OBSTACLE_CLEARANCE_M: f64 = 1.0;

pub use crate::scenario::model::{AltFrame, TerrainFollow};

/// How a mission is lifted.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Settings {
    pub frame: AltFrame,
    /// `vehicle.terrain_tolerance`, metres.
    pub tolerance: f64,
    /// The mission item capacity the sortie must fit.
    pub item_limit: usize,
    /// What the vehicle follows in the terrain frame (`terrain.follow`).
    pub follow: TerrainFollow,
    /// Its `TERRAIN_SPACING` (`terrain.spacing_m`), metres.
    pub spacing: u16,
}

impl Settings {
    /// Whether the terrain-frame heights are planned over the ground the
    /// vehicle's terrain database will hold.
    pub fn over_database(&self) -> bool {
        self.frame == AltFrame::Terrain && self.follow == TerrainFollow::Database
    }
}

/// The share of the tolerance the interstitials use; the rest covers the
/// ground between samples and the corner chords the walk checks.
const PLAN_SHARE: f64 = 0.8;

struct Ground<'a> {
    dem: &'a Dem,
    frame: LocalFrame,
    /// Terrain frame over the vehicle's database: its `TERRAIN_SPACING`
    /// and, at home, the DEM less the ground it holds.
    held: Option<(u16, f64)>,
}

impl<'a> Ground<'a> {
    fn new(problem: &Problem, dem: &'a Dem, s: &Settings) -> Result<Ground<'a>, TerrainError> {
        let mut g = Ground {
            dem,
            frame: LocalFrame::new(problem.origin),
            held: None,
        };
        if s.over_database() {
            let home = g.error_at(problem.home, s.spacing, "home")?;
            g.held = Some((s.spacing, home));
        }
        Ok(g)
    }

    /// The DEM less the ground the vehicle's database holds at `p`.
    fn error_at(&self, p: Pt, spacing: u16, what: &str) -> Result<f64, TerrainError> {
        let z = self.at(p, what)?;
        let (lat, lon) = self.frame.pt_to_latlon(p);
        let held = super::grid::held_height(&|a, b| self.dem.elevation(a, b), lat, lon, spacing)
            .ok_or_else(|| TerrainError::NoData {
                file: self.dem.name().to_string(),
                what: format!(
                    "the terrain grid point (TERRAIN_SPACING {spacing} m) next to {what} \
                     ({lat:.7}, {lon:.7})"
                ),
            })?;
        Ok(z - held)
    }

    /// The ground the items' heights are planned over: the DEM (AMSL), or
    /// in the terrain frame over the vehicle's database the DEM less the
    /// ground it holds, relative to home (0 where it holds the DEM).
    fn line_at(&self, p: Pt, what: &str) -> Result<f64, TerrainError> {
        match self.held {
            None => self.at(p, what),
            Some((spacing, home)) => Ok(self.error_at(p, spacing, what)? - home),
        }
    }

    fn at(&self, p: Pt, what: &str) -> Result<f64, TerrainError> {
        let (lat, lon) = self.frame.pt_to_latlon(p);
        if let Some(z) = self.dem.elevation(lat, lon) {
            return Ok(z);
        }
        let file = self.dem.name().to_string();
        Err(match self.dem.outside_by_m(lat, lon) {
            Some(by_m) => TerrainError::NotCovered {
                file,
                what: format!("{what} ({lat:.7}, {lon:.7})"),
                by_m,
            },
            None => TerrainError::NoData {
                file,
                what: format!("{what} ({lat:.7}, {lon:.7})"),
            },
        })
    }
}

/// Refuses an `origin.alt` that the DEM contradicts, and a terrain frame
/// on PX4.
pub fn check_problem(problem: &Problem, dem: &Dem, s: &Settings) -> Result<(), TerrainError> {
    if s.frame == AltFrame::Terrain && problem.vehicle.autopilot == Autopilot::Px4 {
        return Err(TerrainError::TerrainFrameOnPx4);
    }
    let o = problem.origin;
    let g = Ground {
        dem,
        frame: LocalFrame::new(o),
        held: None,
    };
    let at_origin = g.at(Pt { x: 0.0, y: 0.0 }, "the origin")?;
    if (o.alt - at_origin).abs() > MAX_ORIGIN_OFFSET_M {
        return Err(TerrainError::OriginAlt {
            file: dem.name().to_string(),
            origin_alt: o.alt,
            dem_alt: at_origin,
        });
    }
    for (i, p) in problem.field.iter().enumerate() {
        g.at(*p, &format!("field vertex {}", i + 1))?;
    }
    g.at(problem.home, "home")?;
    for sp in &problem.spray_points {
        g.at(sp.at, &format!("spray point {}", sp.id))?;
    }
    Ok(())
}

/// One navigation point of the lifted mission, for the walk.
#[derive(Clone, Copy, Debug)]
struct Node {
    seq: usize,
    at: Pt,
    /// AMSL height flown there.
    z: f64,
    /// The pump runs on the leg into this point.
    spraying_in: bool,
    /// A pass-through corner (0 s hold, the next item a waypoint elsewhere).
    corner: bool,
}

/// Lifts a built sortie over the DEM (see the module docs): [`lift_items`]
/// then [`check_lifted`].
pub fn lift(
    problem: &Problem,
    built: &BuiltMission,
    dem: &Dem,
    s: &Settings,
) -> Result<BuiltMission, TerrainError> {
    check_lifted(problem, lift_items(problem, built, dem, s)?, dem, s)
}

/// The lifted mission's items (heights, interstitials, the end of the
/// sortie, the pump levels of slowed sprayed legs: [`slopes`]), before the
/// 3D walk: what a sortie over the item limit or the endurance needs to
/// know before it is cut again.
pub fn lift_items(
    problem: &Problem,
    built: &BuiltMission,
    dem: &Dem,
    s: &Settings,
) -> Result<BuiltMission, TerrainError> {
    let g = Ground::new(problem, dem, s)?;
    let v = &problem.vehicle;
    let alt = v.altitude;
    let home = problem.home;
    let home_ground = g.at(home, "home")?;
    // interstitials: AMSL over the DEM, the terrain frame over the database
    let profiled = s.frame == AltFrame::Amsl || s.over_database();
    let pump = PumpModel::of_vehicle(v);
    let step = (dem.resolution_m(problem.origin.lat) / 4.0).clamp(0.05, 1.0);
    let yaw = match v.autopilot {
        Autopilot::Px4 => f32::NAN,
        Autopilot::ArduPilot => 0.0,
    };
    let terrain = s.frame == AltFrame::Terrain;
    let nav_frame = if terrain {
        GLOBAL_TERRAIN_ALT
    } else {
        frame::GLOBAL
    };

    let mut items: Vec<MissionItem> = Vec::with_capacity(built.set.mission.len());
    let mut enu: Vec<Option<Pt>> = Vec::with_capacity(built.enu.len());
    let mut notes = built.notes.clone();
    let mut push = |items: &mut Vec<MissionItem>, mut it: MissionItem, at: Option<Pt>| {
        it.seq = items.len() as u16;
        items.push(it);
        enu.push(at);
    };
    let mut here: Option<Pt> = None;
    let mut on = false;
    let mut interstitials = 0usize;
    let src = &built.set.mission;
    for (i, it) in src.iter().enumerate() {
        let at = built.enu.get(i).copied().flatten();
        if i == 0 {
            push(
                &mut items,
                MissionItem {
                    z: home_ground as f32,
                    ..*it
                },
                at,
            );
            continue;
        }
        match it.command {
            cmd::NAV_TAKEOFF => {
                let z = if terrain { alt } else { home_ground + alt };
                push(
                    &mut items,
                    MissionItem {
                        frame: nav_frame,
                        z: z as f32,
                        ..*it
                    },
                    at,
                );
                here = at.or(Some(home));
            }
            cmd::NAV_WAYPOINT | cmd::NAV_LOITER_TIME | cmd::NAV_LAND => {
                let Some(p) = at else {
                    push(&mut items, *it, at);
                    continue;
                };
                let landing = it.command == cmd::NAV_LAND;
                if let (Some(q), true) = (here, profiled) {
                    let band = if on { Band::Spray } else { Band::Transit };
                    for (w, zw) in
                        leg_waypoints(&g, q, p, alt, s.tolerance, band, step, v.waypoint_radius, i)?
                    {
                        interstitials += 1;
                        push(
                            &mut items,
                            nav_item(w, zw, &g.frame, i, yaw, nav_frame)?,
                            Some(w),
                        );
                    }
                    if landing && dist(q, p) > 0.01 && !terrain {
                        // NAV_LAND flies there level: arrive above home first
                        let zh = g.at(p, "the landing point")? + alt;
                        push(
                            &mut items,
                            nav_item(p, zh, &g.frame, i, yaw, nav_frame)?,
                            Some(p),
                        );
                    }
                }
                let z = if landing {
                    if terrain {
                        0.0
                    } else {
                        g.at(p, "the landing point")?
                    }
                } else if terrain && !profiled {
                    alt
                } else {
                    g.line_at(p, &format!("item {i}"))? + alt
                };
                push(
                    &mut items,
                    MissionItem {
                        frame: nav_frame,
                        z: z as f32,
                        ..*it
                    },
                    at,
                );
                here = Some(p);
            }
            cmd::NAV_RETURN_TO_LAUNCH => {
                let from = here.unwrap_or(home);
                let z_from = if terrain {
                    g.at(from, "the last waypoint")? + alt
                } else {
                    items
                        .iter()
                        .rev()
                        .find(|x| x.frame == frame::GLOBAL && x.command != cmd::DO_CHANGE_SPEED)
                        .map_or(home_ground + alt, |x| f64::from(x.z))
                };
                let rtl_z = z_from.max(home_ground + v.kinematics.rtl_alt);
                match rtl_clearance(&g, from, home, rtl_z, alt, s.tolerance, step)? {
                    None => {
                        notes.push(format!(
                            "the sortie ends with RTL: its straight line home at {rtl_z:.1} m AMSL \
                             (RTL_ALT {:.0} m above home, kinematics.rtl_alt) clears the ground by \
                             at least the spray height",
                            v.kinematics.rtl_alt
                        ));
                        push(&mut items, *it, at);
                    }
                    Some((low, by)) => {
                        notes.push(format!(
                            "RTL's straight line home at {rtl_z:.1} m AMSL (RTL_ALT {:.0} m) would \
                             pass {by:.1} m under the spray height at ({:.1}, {:.1}) m: the sortie \
                             returns by terrain-following waypoints and lands",
                            v.kinematics.rtl_alt, low.x, low.y
                        ));
                        if profiled {
                            for (w, zw) in leg_waypoints(
                                &g,
                                from,
                                home,
                                alt,
                                s.tolerance,
                                Band::Transit,
                                step,
                                v.waypoint_radius,
                                i,
                            )? {
                                interstitials += 1;
                                push(
                                    &mut items,
                                    nav_item(w, zw, &g.frame, i, yaw, nav_frame)?,
                                    Some(w),
                                );
                            }
                        }
                        let (x, y) = (src[0].x, src[0].y);
                        if dist(from, home) > 0.01 {
                            let z = if terrain { alt } else { home_ground + alt };
                            push(
                                &mut items,
                                MissionItem {
                                    frame: nav_frame,
                                    x,
                                    y,
                                    z: z as f32,
                                    param4: yaw,
                                    ..MissionItem::new(nav_frame, cmd::NAV_WAYPOINT)
                                },
                                Some(home),
                            );
                        }
                        push(
                            &mut items,
                            MissionItem {
                                x,
                                y,
                                z: if terrain { 0.0 } else { home_ground as f32 },
                                param4: yaw,
                                ..MissionItem::new(nav_frame, cmd::NAV_LAND)
                            },
                            Some(home),
                        );
                    }
                }
                here = Some(home);
            }
            _ => {
                match pump.effect(it) {
                    PumpEffect::On => on = true,
                    PumpEffect::Off => on = false,
                    _ => {}
                }
                push(&mut items, *it, at);
            }
        }
    }
    if interstitials > 0 {
        notes.push(format!(
            "{interstitials} interstitial waypoint(s) hold the spray height over the ground \
             (terrain tolerance {:.2} m)",
            s.tolerance
        ));
    }
    let mut params = built.params.clone();
    if s.over_database() {
        notes.push(format!(
            "terrain frame over the vehicle's terrain database: the heights are planned over \
             the ground it holds at TERRAIN_SPACING {} m (whole metres, bilinear), \
             terrain.spacing_m",
            s.spacing
        ));
        for (name, v, why) in [
            ("TERRAIN_ENABLE", 1.0, "terrain data"),
            (
                "TERRAIN_SPACING",
                f32::from(s.spacing),
                "the grid the heights are planned over",
            ),
        ] {
            params.push(crate::mission::ParamRequirement {
                names: vec![name.to_string()],
                rule: crate::mission::ParamRule::Eq(v),
                text: format!("{name} = {v} ({why})"),
            });
        }
    }
    let lifted = BuiltMission {
        set: crate::mission::MissionSet {
            mission: items,
            ..built.set.clone()
        },
        notes,
        params,
        enu,
    };
    let (mut lifted, slowed) = slopes(problem, &lifted)?;
    if slowed > 0 {
        lifted.notes.push(match level_curve(v) {
            Some(_) => format!(
                "{slowed} sprayed leg(s) climb or descend steeper than the vertical speed limits \
                 let the firmware keep the spraying speed: it flies them slower over the ground \
                 and the pump is set to the level of the flow that keeps the rate per hectare \
                 there (vehicle.pump.flow_curve), the planned level back after them (priced in \
                 the flight time)"
            ),
            None => format!(
                "{slowed} sprayed leg(s) climb or descend steeper than the vertical speed limits \
                 let the firmware keep the spraying speed: it flies them slower over the ground \
                 and AC_Sprayer lowers the pump with the ground speed, so the rate per hectare \
                 holds (priced in the flight time)"
            ),
        });
    }
    if lifted.set.mission.len() > s.item_limit {
        return Err(TerrainError::TooManyItems {
            needed: lifted.set.mission.len(),
            limit: s.item_limit,
        });
    }
    Ok(lifted)
}

/// The 3D walk ([`walk`]) of a lifted mission (its slopes paced by
/// [`lift_items`]): the mission as it may be written.
pub fn check_lifted(
    problem: &Problem,
    lifted: BuiltMission,
    dem: &Dem,
    s: &Settings,
) -> Result<BuiltMission, TerrainError> {
    walk(problem, &lifted, dem, s)?;
    Ok(lifted)
}

/// A sprayed leg the vertical limit slows: from NAV item `from`, and its
/// refusal.
#[derive(Clone, Debug)]
struct SlowLeg {
    from: usize,
    steep: SteepLeg,
}

/// What a refusal of a slowed leg names.
#[derive(Clone, Debug)]
struct SteepLeg {
    leg: String,
    verb: &'static str,
    slope: f64,
    limit: f64,
    key: &'static str,
    ground: f64,
    speed: f64,
}

impl SteepLeg {
    fn refuse(&self, why: String) -> TerrainError {
        TerrainError::TooSteep {
            leg: self.leg.clone(),
            verb: self.verb,
            slope_pct: 100.0 * self.slope,
            limit: self.limit,
            key: self.key,
            ground: self.ground,
            speed: self.speed,
            why,
        }
    }
}

/// The flow curve of a pump that takes a level (a servo PWM or a PX4
/// actuator value, `vehicle.pump.flow_curve`); None for a constant-flow
/// pump and the sprayer.
fn level_curve(v: &crate::scenario::model::Vehicle) -> Option<&[(f64, f64)]> {
    match v.pump {
        Pump::Servo { .. } | Pump::Actuator { .. } => v.flow_curve.as_deref(),
        _ => None,
    }
}

/// The slope check of the lifted mission's sprayed legs, and their pump
/// levels (docs/terrain.md, "Slopes on area stretches"). Where the 3D line
/// is steeper than the vertical limit lets the firmware fly at the spraying
/// speed (ArduPilot's and PX4's [`crate::scurve::kinematic_limit`]: the
/// horizontal speed falls to `climb_speed / slope` climbing,
/// `descent_speed / slope` descending), the firmware flies it slower over
/// the ground, and the planned rate holds only if the flow falls with it:
/// - ArduPilot's sprayer (`DO_SPRAYER`, AC_Sprayer) scales its pump with
///   the ground speed: the leg is flown slower at the planned rate, as long
///   as the ground speed stays above `SPRAY_SPEED_MIN` (where it stops) and
///   the scaled output above `SPRAY_PUMP_MIN` (where it would over-apply);
/// - a pump that takes a level (`servo` or `actuator` with
///   `vehicle.pump.flow_curve`) gets, for the slowed leg, the level whose
///   flow is the planned one (the level the mission sets there: the
///   stretch's or its rate zone's) times ground speed / speed, and the
///   planned level back for the first leg flown at the speed. The item
///   follows the waypoint the leg starts from, so the firmware runs it as
///   that leg starts (ArduPilot: when that waypoint completes; PX4: within
///   its acceptance radius), as it starts to fly slower; a pump ON or rate
///   zone level there is set to that level instead of adding one. Refused
///   where the flow needed is under the curve's lowest;
/// - a constant-flow pump (`relay`, a servo or actuator without a flow
///   curve) would put more on each metre: refused, saying what would let
///   the job keep its rate.
///
/// Returns the mission with those levels and how many sprayed legs the
/// firmware flies slower.
pub fn slopes(problem: &Problem, m: &BuiltMission) -> Result<(BuiltMission, usize), TerrainError> {
    let v = &problem.vehicle;
    let k = &v.kinematics;
    let items = &m.set.mission;
    let mut last: Option<(usize, Pt, f64)> = None;
    let mut slow: Vec<SlowLeg> = Vec::new();
    for (i, on, speed) in nav_legs(problem, m) {
        let it = &items[i];
        let Some(p) = m.enu.get(i).copied().flatten() else {
            continue;
        };
        let z = f64::from(it.z);
        if let (Some((j, q, zq)), true, frame::GLOBAL) = (last, on, it.frame) {
            let h = dist(q, p);
            let dz = z - zq;
            if h > 0.01 && dz.abs() > 1e-3 {
                let len = h.hypot(dz);
                let along =
                    crate::scurve::kinematic_limit(h, dz, speed, k.climb_speed, k.descent_speed);
                let ground = along * h / len;
                if ground < speed * (1.0 - SLOW_SHARE) {
                    let mid = lerp(q, p, 0.5);
                    let (verb, limit, key) = if dz > 0.0 {
                        ("climbs", k.climb_speed, "kinematics.climb_speed")
                    } else {
                        ("descends", k.descent_speed, "kinematics.descent_speed")
                    };
                    let steep = SteepLeg {
                        leg: format!(
                            "the sprayed leg from item {j} to item {i} (at ({:.1}, {:.1}) m)",
                            mid.x, mid.y
                        ),
                        verb,
                        slope: dz.abs() / h,
                        limit,
                        key,
                        ground,
                        speed,
                    };
                    slowed_leg(problem, &steep)?;
                    slow.push(SlowLeg { from: j, steep });
                }
            }
        }
        last = Some((i, p, z));
    }
    let n = slow.len();
    match level_curve(v) {
        Some(curve) if n > 0 => Ok((paced(problem, m, curve, &slow)?, n)),
        _ => Ok((m.clone(), n)),
    }
}

/// Refuses a slowed sprayed leg the pump cannot keep at the planned rate
/// by itself (the sprayer's limits, a constant-flow pump); a pump that
/// takes a level is checked where its level is set ([`paced`]).
fn slowed_leg(problem: &Problem, steep: &SteepLeg) -> Result<(), TerrainError> {
    let v = &problem.vehicle;
    let (ground, speed) = (steep.ground, steep.speed);
    if let Pump::Sprayer = v.pump {
        let sp = &v.sprayer;
        let min_speed = sp.speed_min_cms.unwrap_or(100.0) / 100.0;
        let rate = sp.pump_rate.unwrap_or(10.0);
        let pump_min = sp.pump_min.unwrap_or(0.0);
        if ground < min_speed {
            return Err(steep.refuse(format!(
                "under SPRAY_SPEED_MIN {min_speed:.2} m/s the sprayer stops"
            )));
        }
        if rate * ground < pump_min {
            return Err(steep.refuse(format!(
                "the sprayer's output would stop at SPRAY_PUMP_MIN {pump_min:.0} % and over-apply"
            )));
        }
        return Ok(());
    }
    if level_curve(v).is_some() {
        return Ok(());
    }
    // a constant-flow pump: what would keep the rate
    let pump = match (&v.pump, v.autopilot) {
        (Pump::Relay { .. }, _) => {
            "switch the pump by a servo output with vehicle.pump.flow_curve (its level then \
             follows the slower flight), or use pump.method sprayer (AC_Sprayer scales its flow \
             with the ground speed)"
        }
        (_, Autopilot::ArduPilot) => {
            "give vehicle.pump.flow_curve (the pump's level then follows the slower flight), or \
             use pump.method sprayer (AC_Sprayer scales its flow with the ground speed)"
        }
        _ => "give vehicle.pump.flow_curve (the pump's level then follows the slower flight)",
    };
    let flow = v
        .flow_lpm
        .map(|f| format!(" (vehicle.flow_lpm {:.2} L/min)", f * ground / speed))
        .unwrap_or_default();
    Err(steep.refuse(format!(
        "a constant-flow pump would put {:.0} % more on each metre: {pump}; or keep the spraying \
         speed on this slope with {} {:.2} m/s, or spray at {ground:.2} m/s or slower{flow}",
        100.0 * (speed / ground - 1.0),
        steep.key,
        (speed * steep.slope * 100.0).ceil() / 100.0,
    )))
}

/// A sprayed leg flown (between the moments its level and the next act)
/// at this share of the commanded speed or faster keeps the planned level.
const PACE_KEEP: f64 = 0.98;
/// A leg next to a run of slowed legs is paced with it when it is this
/// short or shorter (and twice the waypoint radius), m: the legs beside a
/// bend too sharp for the rounded corner.
const PACE_SHORT_M: f64 = 1.0;
/// The flight-time model's track is sampled this often to find the
/// speeds, s.
const PACE_DT_S: f64 = 0.05;

/// The NAV items of a mission with a position, up to its return or
/// landing: (item, the pump runs on the leg into it, the speed commanded
/// on that leg).
fn nav_legs(problem: &Problem, m: &BuiltMission) -> Vec<(usize, bool, f64)> {
    let model = PumpModel::of_vehicle(&problem.vehicle);
    let (mut on, mut speed) = (false, problem.vehicle.speed);
    let mut out = Vec::new();
    for (i, it) in m.set.mission.iter().enumerate().skip(1) {
        match it.command {
            cmd::NAV_TAKEOFF | cmd::NAV_WAYPOINT | cmd::NAV_LOITER_TIME => {
                if m.enu.get(i).copied().flatten().is_some() {
                    out.push((i, on, speed));
                }
            }
            cmd::NAV_LAND | cmd::NAV_RETURN_TO_LAUNCH => break,
            cmd::DO_CHANGE_SPEED => {
                let sp = f64::from(it.param2);
                if sp > 0.0 && sp.is_finite() {
                    speed = sp;
                }
            }
            _ => match model.effect(it) {
                PumpEffect::On => on = true,
                PumpEffect::Off => on = false,
                _ => {}
            },
        }
    }
    out
}

/// A mission flown by the flight-time model: the horizontal metres flown
/// from the start every [`PACE_DT_S`], and when each DO item acts.
struct Paced<'a> {
    problem: &'a Problem,
    m: &'a BuiltMission,
    track: crate::sortie::time::Flown,
    flown_m: Vec<f64>,
}

impl<'a> Paced<'a> {
    fn new(problem: &'a Problem, m: &'a BuiltMission) -> Paced<'a> {
        let tm = crate::sortie::time::TimeModel::new(&problem.vehicle);
        let track = crate::sortie::time::flown(&tm, &m.set.mission, &m.enu);
        let samples = track.samples(PACE_DT_S);
        let mut flown_m = Vec::with_capacity(samples.len());
        let mut d = 0.0;
        for (k, s) in samples.iter().enumerate() {
            if k > 0 {
                d += dist(samples[k - 1].1, s.1);
            }
            flown_m.push(d);
        }
        Paced {
            problem,
            m,
            track,
            flown_m,
        }
    }

    /// When a DO item after NAV item `n` acts, s.
    fn acts(&self, n: usize) -> f64 {
        crate::dose::flown::acts_at(
            &self.problem.vehicle,
            &self.m.set.mission,
            &self.m.enu,
            &self.track,
            n,
        )
    }

    /// Metres flown by `t` s.
    fn flown_by(&self, t: f64) -> f64 {
        let x = (t / PACE_DT_S).max(0.0);
        let k = (x.floor() as usize).min(self.flown_m.len().saturating_sub(1));
        let next = self.flown_m.get(k + 1).copied().unwrap_or(self.flown_m[k]);
        self.flown_m[k] + (next - self.flown_m[k]) * (x - k as f64).clamp(0.0, 1.0)
    }

    /// The mean ground speed between the moments a DO item after NAV item
    /// `k` and one after NAV item `next` act, m/s.
    fn mean_speed(&self, k: usize, next: usize) -> Option<f64> {
        let (t0, t1) = (self.acts(k), self.acts(next));
        (t1 - t0 > 1e-6).then(|| (self.flown_by(t1) - self.flown_by(t0)) / (t1 - t0))
    }
}

/// The mission with the pump level of every slowed sprayed leg (`slow`,
/// in mission order) set for the speed the vehicle flies there, and the
/// planned level back after it (see [`slopes`]). Each run of consecutive
/// slowed legs, extended both ways over the short sprayed legs next to it
/// that the vehicle flies slower than [`PACE_KEEP`] of the commanded speed
/// (the waypoints beside a terrace's edges, [`PACE_SHORT_M`]), gets, leg
/// by leg, the level that lays the planned level's flow times the mean
/// ground speed the flight-time model flies that leg at (between the
/// moments its level and the next act, as the flown-spray model times
/// them) over the commanded speed; every other leg keeps the planned level.
fn paced(
    problem: &Problem,
    m: &BuiltMission,
    curve: &[(f64, f64)],
    slow: &[SlowLeg],
) -> Result<BuiltMission, TerrainError> {
    use crate::mission::pump::level_value;
    use crate::scenario::model::{flow_at_level, level_for_flow};
    let v = &problem.vehicle;
    let model = PumpModel::of_vehicle(v);
    let flown = Paced::new(problem, m);
    let navs = nav_legs(problem, m);
    let (lo, hi) = (curve[0], curve[curve.len() - 1]);
    // the level that lays the planned level's flow at `ground` m/s where
    // `speed` is commanded
    let scaled = |planned: f32, ground: f64, speed: f64, leg: &SlowLeg| {
        let Some(flow) = flow_at_level(curve, f64::from(planned)).or(v.flow_lpm) else {
            return Err(leg.steep.refuse(format!(
                "the flow at the pump's level {planned} is not on vehicle.pump.flow_curve and \
                 vehicle.flow_lpm is not given"
            )));
        };
        let need = flow * ground / speed;
        let level = level_for_flow(curve, need).ok_or_else(|| {
            leg.steep.refuse(format!(
                "flown there at {ground:.2} m/s (the flight-time model), the pump would need \
                 {need:.2} L/min for the planned rate, under the lowest flow of \
                 vehicle.pump.flow_curve ({:.2} L/min at level {}): calibrate the curve lower, \
                 or raise {} so that the leg is flown faster",
                lo.1, lo.0, leg.steep.key
            ))
        })?;
        let level = match v.pump {
            Pump::Servo { .. } => level.round(),
            _ => (level * 1000.0).round() / 1000.0,
        };
        if let Pump::Actuator { index, .. } = v.pump {
            if index >= 5 && level.fract() != 0.0 {
                return Err(leg.steep.refuse(format!(
                    "the pump would need the level {level} (vehicle.pump.flow_curve), and a \
                     mission item holds actuator {index} only as a whole value: use an actuator \
                     1-4"
                )));
            }
        }
        if !(lo.0..=hi.0).contains(&level) {
            return Err(leg.steep.refuse(format!(
                "the pump's level {level} would leave vehicle.pump.flow_curve ({}..={})",
                lo.0, hi.0
            )));
        }
        Ok(level as f32)
    };
    let items = &m.set.mission;
    // the legs paced: by the index in `navs` of their start, the slowed
    // leg they are paced for (its run's), and the mean speed's share
    let share: Vec<f64> = navs
        .windows(2)
        .map(|w| {
            let ground = flown.mean_speed(w[0].0, w[1].0);
            match (w[1].1, ground) {
                (true, Some(g)) if w[1].2 > 0.0 => g / w[1].2,
                _ => 1.0,
            }
        })
        .collect();
    let at = |i: usize| m.enu.get(i).copied().flatten();
    let short = (2.0 * v.waypoint_radius).max(PACE_SHORT_M);
    let mut leg_pace: Vec<Option<usize>> = navs
        .windows(2)
        .map(|w| slow.iter().position(|s| s.from == w[0].0))
        .collect();
    for k in 0..leg_pace.len() {
        let Some(s) = leg_pace[k] else {
            continue;
        };
        let slowish = |x: usize| {
            let len = match (at(navs[x].0), at(navs[x + 1].0)) {
                (Some(a), Some(b)) => dist(a, b),
                _ => f64::INFINITY,
            };
            navs[x + 1].1 && share[x] < PACE_KEEP && len <= short
        };
        let mut b = k;
        while b > 0 && leg_pace[b - 1].is_none() && slowish(b - 1) {
            b -= 1;
            leg_pace[b] = Some(s);
        }
        let mut f = k + 1;
        while f < leg_pace.len() && leg_pace[f].is_none() && slowish(f) {
            leg_pace[f] = Some(s);
            f += 1;
        }
    }
    let mut pace: Vec<Option<usize>> = vec![None; items.len()];
    for (k, s) in leg_pace.iter().enumerate() {
        pace[navs[k].0] = *s;
    }
    let mut out: Vec<MissionItem> = Vec::with_capacity(items.len() + 2 * slow.len());
    let mut enu: Vec<Option<Pt>> = Vec::with_capacity(out.capacity());
    // the level the mission sets (None: the pump off), the level set
    let (mut planned, mut set): (Option<f32>, Option<f32>) = (None, None);
    // the last NAV item, and the pump item after it (in `out`)
    let (mut last_nav, mut pump_item): (Option<usize>, Option<usize>) = (None, None);
    for (i, it) in items.iter().enumerate() {
        if crate::mission::check::is_nav(it.command) {
            // the level of the leg from the last NAV item to this one
            if let (Some(j), Some(pl)) = (last_nav, planned) {
                let paced = pace.get(j).copied().flatten().and_then(|k| {
                    let speed = navs.iter().find(|n| n.0 == i)?.2;
                    let ground = flown.mean_speed(j, i)?;
                    (ground < PACE_KEEP * speed).then_some((ground, speed, &slow[k]))
                });
                let want = match paced {
                    Some((ground, speed, leg)) => scaled(pl, ground, speed, leg)?,
                    None => pl,
                };
                if set != Some(want) {
                    let item = crate::mission::rate::level_item(&v.pump, want);
                    match pump_item {
                        Some(k) => out[k] = item,
                        None => {
                            out.push(item);
                            enu.push(None);
                        }
                    }
                    set = Some(want);
                }
            }
            last_nav = Some(i);
            pump_item = None;
        } else {
            match model.effect(it) {
                PumpEffect::On => {
                    planned = level_value(&v.pump, it);
                    set = planned;
                    pump_item = Some(out.len());
                }
                PumpEffect::Off => (planned, set, pump_item) = (None, None, None),
                _ => {}
            }
        }
        out.push(*it);
        enu.push(m.enu.get(i).copied().flatten());
    }
    for (k, it) in out.iter_mut().enumerate() {
        it.seq = k as u16;
    }
    Ok(BuiltMission {
        set: crate::mission::MissionSet {
            mission: out,
            ..m.set.clone()
        },
        notes: m.notes.clone(),
        params: m.params.clone(),
        enu,
    })
}

/// A sprayed leg flown this share slower than the spraying speed (or less)
/// is at the spraying speed.
const SLOW_SHARE: f64 = 0.005;

/// A pass-through waypoint (hold 0, the autopilot's acceptance radius) in
/// `MAV_FRAME_GLOBAL`.
fn nav_item(
    p: Pt,
    z: f64,
    f: &LocalFrame,
    seq: usize,
    yaw: f32,
    nav_frame: u8,
) -> Result<MissionItem, TerrainError> {
    let (x, y) = crate::mission::build::latlon_e7(f, p).ok_or(TerrainError::Position { seq })?;
    Ok(MissionItem {
        x,
        y,
        z: z as f32,
        param4: yaw,
        ..MissionItem::new(nav_frame, cmd::NAV_WAYPOINT)
    })
}

/// A sampled leg: distances along it, ground heights, positions.
type Samples = (Vec<f64>, Vec<f64>, Vec<Pt>);

/// The ground profile of the leg `q → p` every `step` metres: the line
/// ground the heights are planned over (`line`), else the DEM.
fn profile(
    g: &Ground,
    q: Pt,
    p: Pt,
    step: f64,
    seq: usize,
    line: bool,
) -> Result<Samples, TerrainError> {
    let len = dist(q, p);
    let n = ((len / step).ceil() as usize).max(1) + 1;
    let mut d = Vec::with_capacity(n);
    let mut gz = Vec::with_capacity(n);
    let mut pts = Vec::with_capacity(n);
    for k in 0..n {
        let t = k as f64 / (n - 1) as f64;
        let w = lerp(q, p, t);
        d.push(len * t);
        let what = format!("the leg into item {seq}");
        gz.push(if line {
            g.line_at(w, &what)?
        } else {
            g.at(w, &what)?
        });
        pts.push(w);
    }
    Ok((d, gz, pts))
}

/// Interstitial waypoints (position, AMSL height) of the leg `q → p`.
#[allow(clippy::too_many_arguments)]
fn leg_waypoints(
    g: &Ground,
    q: Pt,
    p: Pt,
    alt: f64,
    tol: f64,
    band: Band,
    step: f64,
    radius: f64,
    seq: usize,
) -> Result<Vec<(Pt, f64)>, TerrainError> {
    if dist(q, p) < 0.01 {
        return Ok(Vec::new());
    }
    let (d, gz, pts) = profile(g, q, p, step, seq, true)?;
    let h: Vec<f64> = gz.iter().map(|z| z + alt).collect();
    let knots = fewest_waypoints(&d, &h, tol * PLAN_SHARE, band);
    let len = dist(q, p);
    Ok(blend_corners(
        &d,
        &h,
        &knots,
        &Blend {
            r: radius,
            tol: tol * PLAN_SHARE,
            band,
            // the ground between samples (a DEM cell's edge)
            h_at: &|x| g.line_at(lerp(q, p, x / len), "").ok().map(|z| z + alt),
            fine: step / 4.0,
        },
    )
    .into_iter()
    .map(|k| match k {
        Knot::Sample(k) => (pts[k], h[k]),
        Knot::On(x, z) => (lerp(q, p, x / len), z),
    })
    .collect())
}

/// Where RTL's level line home at `z` passes lowest under ground + `alt -
/// tol`: None when it clears everywhere.
fn rtl_clearance(
    g: &Ground,
    from: Pt,
    home: Pt,
    z: f64,
    alt: f64,
    tol: f64,
    step: f64,
) -> Result<Option<(Pt, f64)>, TerrainError> {
    let (_, gz, pts) = profile(g, from, home, step, 0, false)?;
    let mut worst: Option<(Pt, f64)> = None;
    for (w, ground) in pts.iter().zip(&gz) {
        let by = ground + alt - tol - z;
        if by > 0.0 && worst.is_none_or(|(_, b)| by > b) {
            worst = Some((*w, by + tol));
        }
    }
    Ok(worst)
}

/// The 3D walk of a lifted mission over the DEM (see the module docs):
/// the first place out of the band is the error, naming the leg.
pub fn walk(
    problem: &Problem,
    m: &BuiltMission,
    dem: &Dem,
    s: &Settings,
) -> Result<(), TerrainError> {
    if s.frame == AltFrame::Terrain && !s.over_database() {
        // the vehicle holds `altitude` over the ground its rangefinder sees
        return Ok(());
    }
    // over its database it holds the item heights over the ground it was
    // sent, relative to home: planned over the line ground
    let g = Ground::new(problem, dem, s)?;
    let v = &problem.vehicle;
    let alt = v.altitude;
    let tol = s.tolerance;
    let step = (dem.resolution_m(problem.origin.lat) / 8.0).clamp(0.05, 0.5);
    let pump = PumpModel::of_vehicle(v);
    let items = &m.set.mission;
    // the navigation points after take-off
    let mut nodes: Vec<Node> = Vec::new();
    let mut on = false;
    for (i, it) in items.iter().enumerate().skip(1) {
        match it.command {
            cmd::NAV_TAKEOFF | cmd::NAV_WAYPOINT | cmd::NAV_LOITER_TIME => {
                let Some(p) = m.enu.get(i).copied().flatten() else {
                    continue;
                };
                let next_wp = items[i + 1..]
                    .iter()
                    .enumerate()
                    .find(|(_, x)| crate::mission::check::is_nav(x.command))
                    .map(|(k, x)| (i + 1 + k, x));
                let corner = it.command == cmd::NAV_WAYPOINT
                    && it.param1 == 0.0
                    && next_wp.is_some_and(|(k, x)| {
                        x.command == cmd::NAV_WAYPOINT
                            && m.enu
                                .get(k)
                                .copied()
                                .flatten()
                                .is_some_and(|q| dist(q, p) > 0.1)
                    });
                nodes.push(Node {
                    seq: i,
                    at: p,
                    z: f64::from(it.z),
                    spraying_in: on,
                    corner,
                });
            }
            cmd::NAV_LAND | cmd::NAV_RETURN_TO_LAUNCH => break,
            _ => match pump.effect(it) {
                PumpEffect::On => on = true,
                PumpEffect::Off => on = false,
                _ => {}
            },
        }
    }
    let check = |a: Pt, za: f64, b: Pt, zb: f64, spraying: bool, leg: &str| {
        let len = dist(a, b);
        let n = ((len / step).ceil() as usize).max(1);
        for k in 0..=n {
            let t = k as f64 / n as f64;
            let w = lerp(a, b, t);
            let z = za + (zb - za) * t;
            let ground = g.line_at(w, leg)?;
            let above = z - ground;
            let off = above - alt;
            let bad = if spraying {
                off.abs() > tol + 1e-6
            } else {
                off < -tol - 1e-6
            };
            if bad {
                return Err(TerrainError::Unsafe {
                    leg: leg.to_string(),
                    at: w,
                    above_ground: above,
                    want: alt,
                    tol,
                    spraying,
                });
            }
            for o in &problem.obstacles {
                let inside = match &o.shape {
                    Shape::Circle { center, radius } => dist(w, *center) <= *radius,
                    Shape::Polygon(ring) => point_in_ring(w, ring),
                };
                if inside && above - o.height < OBSTACLE_CLEARANCE_M {
                    return Err(TerrainError::ObstacleTooClose {
                        leg: leg.to_string(),
                        obstacle: o.id.clone(),
                        clearance: above - o.height,
                    });
                }
            }
        }
        Ok(())
    };
    for w in nodes.windows(2) {
        let (a, b) = (w[0], w[1]);
        let leg = format!("the leg from item {} to item {}", a.seq, b.seq);
        check(a.at, a.z, b.at, b.z, b.spraying_in, &leg)?;
    }
    // rounded corners: the chord across the waypoint radius
    let r = v.waypoint_radius;
    if r > 0.0 {
        for w in nodes.windows(3) {
            let (a, b, c) = (w[0], w[1], w[2]);
            if !b.corner {
                continue;
            }
            let (lin, lout) = (dist(a.at, b.at), dist(b.at, c.at));
            if lin < 1e-6 || lout < 1e-6 {
                continue;
            }
            let ti = 1.0 - (r / lin).min(0.5);
            let to = (r / lout).min(0.5);
            let pin = lerp(a.at, b.at, ti);
            let zin = a.z + (b.z - a.z) * ti;
            let pout = lerp(b.at, c.at, to);
            let zout = b.z + (c.z - b.z) * to;
            let leg = format!("the rounded corner at item {}", b.seq);
            check(pin, zin, pout, zout, b.spraying_in && c.spraying_in, &leg)?;
        }
    }
    Ok(())
}
