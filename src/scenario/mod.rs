//! Scenario files to a validated [`Problem`]. Pure: text in, value or error out.
//!
//! Three formats carry the same content:
//! - JSON, and TOML (same keys) when the file ends in `.toml` ([`raw`]);
//! - a GeoJSON FeatureCollection ([`geojson`]) whose features carry
//!   `properties.kind` = `field`, `obstacle`, `spray_point` or `home`.
//!
//! Each is read into a [`validate::Draft`] that labels every item the way the
//! file names it, command-line [`Overrides`] are laid over it, and one
//! validation pass checks every invariant [`Problem`] promises and converts
//! positions to ENU metres with [`crate::geodesy`]. Every rejection is a
//! [`ScenarioError`] whose message is one line naming the key or item.
//!
//! # JSON / TOML keys
//! | key | required | meaning |
//! | --- | --- | --- |
//! | `name` | yes | free text |
//! | `frame` | yes | `"enu"`: positions are `[east, north]` metres from `origin`; `"wgs84"`: `[lon, lat]` degrees (GeoJSON order) |
//! | `origin` `{lat, lon, alt}` | with `enu` | ENU origin, degrees and metres AMSL (`alt` default 0); with `wgs84` it defaults to home at alt 0 |
//! | `field.boundary` | yes | simple polygon, >= 3 vertices (a closing duplicate is accepted) |
//! | `home` | yes | a position strictly inside the field |
//! | `spray_points[]` `{id, at, hover_s}` | yes, >= 1 (unless `area` is given) | unique `id`; `at` inside the field; `hover_s` seconds in 0..=3600 (default 2) |
//! | `obstacles[]` `{id, polygon \| circle {center, radius}, height}` | no | unique `id`; `radius` metres in both frames, in (0, 20000]; `height` metres above home, 0..=10000 |
//! | `vehicle.autopilot` | yes | `"ardupilot"` or `"px4"` |
//! | `vehicle.altitude`, `vehicle.speed` | yes | spray altitude above home (m, in (0, 1000]), cruise speed (m/s, in (0, 100]) |
//! | `vehicle.pump` | yes | `{"method":"servo","channel":1..=32,"on_pwm":800..=2200,"off_pwm":800..=2200}`, `{"method":"relay","relay":0..=15}`, `{"method":"sprayer"}` (ArduPilot); `{"method":"actuator","index":1..=6,"on_value":1,"off_value":-1}` (PX4; values in -1..=1) |
//! | `vehicle.finish` | no | `"rtl"` (default) or `"land"` |
//! | `vehicle.waypoint_radius` | no | metres, in (0, 1000] (default 2) |
//! | `vehicle.flow_lpm`, `vehicle.max_speed` | no | pump flow L/min in (0, 1000] (an `area` needs it); highest speed m/s in (0, 100] (default 10) |
//! | `area` `{swath_m, rate_l_ha, headland_passes, angle_deg, overlap, no_spray[] {id, polygon}}` | no | whole-field spraying: `swath_m` in (0, 100], `rate_l_ha` in (0, 10000] (its spraying speed `flow_lpm / (rate_l_ha * swath_m) * 10000 / 60` must lie in 0.5..=`vehicle.max_speed`), `headland_passes` 0..=20 (default 1), `angle_deg` a bearing or `"auto"` (default), `overlap` 0..=0.5 (default 0), no-spray zones inside the field with unique ids |
//! | `area.rate_zones[]` `{id, polygon, rate_l_ha}` | no | variable rate (issue 18, docs/variable-rate.md): disjoint zones inside the field (`id` default `zone-N`), each with a rate in (0, 10000] L/ha the pump can give (by the speed within 0.5..=`vehicle.max_speed`, or with `vehicle.pump.flow_curve` by a level on it); outside every zone `rate_l_ha` |
//! | `vehicle.pump.flow_curve` | no | servo or actuator: `[[level, L/min], ...]`, at least 2, both increasing, the off level outside it |
//! | `planner.*` | no | every [`PlannerConfig`] field by name: `seed`, `safety_margin` (metres, 0..=1000), `particles` (1..=100000), `iterations` (0..=100000), `c1`, `c2`, `w_max`, `w_min` (<= `w_max`), `alpha`, `beta` (all >= 0), `clusters` (0 = automatic, at most the number of spray points), `mode` (`"full"`/`"paper"`), `leg_planner` (`"visibility"`/`"grid"`), `grid_resolution` (> 0; the grid over the field may have at most 25 million cells), `heuristic` (`"octile"`/`"manhattan"`), `smooth`, `phi` (3 numbers >= 0) |
//!
//! Unknown keys are errors (typos do not pass silently). Every position must
//! lie within 20 km of the origin (the flat local frame's honest range).
//! The pump method must be one the autopilot runs in a mission.
//!
//! Invariants of the result: all numbers finite; field and obstacle polygons
//! simple and counter-clockwise (no closing duplicate vertex); home and every
//! spray point strictly inside the field; spray point ids and obstacle ids
//! unique and non-empty; at least one spray point; every position within
//! 20 km of the origin. Not checked here (the planner does): points inside a
//! grown obstacle, points that cannot be reached.

pub mod error;
pub mod geojson;
pub mod geometry;
pub mod model;
pub mod raw;
pub mod validate;

pub use error::ScenarioError;
pub use model::*;
pub use validate::MIN_SPRAY_SPACING_M;

use raw::{RawObstacle, RawScenario};
use validate::{
    Draft, DraftArea, DraftNoSpray, DraftObstacle, DraftRateZone, DraftRing, DraftShape, DraftSpray,
};

/// Which reader a scenario text needs.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum SourceKind {
    Json,
    Toml,
    GeoJson,
}

impl SourceKind {
    /// `.toml` -> TOML; `.geojson`, or JSON whose top-level `"type"` is
    /// `"FeatureCollection"` -> GeoJSON; anything else JSON.
    pub fn from_path(path: &std::path::Path, text: &str) -> SourceKind {
        let ext = path
            .extension()
            .and_then(|e| e.to_str())
            .map(|e| e.to_ascii_lowercase());
        match ext.as_deref() {
            Some("toml") => SourceKind::Toml,
            Some("geojson") => SourceKind::GeoJson,
            _ => {
                #[derive(serde::Deserialize)]
                struct Peek {
                    #[serde(rename = "type")]
                    ty: Option<serde_json::Value>,
                }
                match serde_json::from_str::<Peek>(text) {
                    Ok(Peek {
                        ty: Some(serde_json::Value::String(t)),
                    }) if t == "FeatureCollection" => SourceKind::GeoJson,
                    _ => SourceKind::Json,
                }
            }
        }
    }
}

/// Settings given on the command line; each wins over the file (and, for
/// GeoJSON, over the defaults: ardupilot, 5 m, 5 m/s, servo ch 9 1900/1100).
#[derive(Clone, Debug, Default, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct Overrides {
    pub autopilot: Option<Autopilot>,
    pub altitude: Option<f64>,
    pub speed: Option<f64>,
    pub pump: Option<Pump>,
    pub finish: Option<Finish>,
    pub waypoint_radius: Option<f64>,
    pub point_accept_radius: Option<f64>,
    pub max_speed: Option<f64>,
    pub tank_l: Option<f64>,
    pub flow_lpm: Option<f64>,
    pub endurance_s: Option<f64>,
    pub turnaround_s: Option<f64>,
    pub seed: Option<u64>,
    pub safety_margin: Option<f64>,
    pub particles: Option<usize>,
    pub iterations: Option<usize>,
    pub c1: Option<f64>,
    pub c2: Option<f64>,
    pub w_max: Option<f64>,
    pub w_min: Option<f64>,
    pub alpha: Option<f64>,
    pub beta: Option<f64>,
    pub clusters: Option<usize>,
    pub mode: Option<Mode>,
    pub leg_planner: Option<LegPlannerKind>,
    pub grid_resolution: Option<f64>,
    pub heuristic: Option<Heuristic>,
    pub smooth: Option<bool>,
}

/// Parses and validates a scenario text.
pub fn parse(
    text: &str,
    kind: SourceKind,
    overrides: &Overrides,
) -> Result<Problem, ScenarioError> {
    let draft = match kind {
        SourceKind::Json => draft_from_raw(raw::from_json(text)?)?,
        SourceKind::Toml => draft_from_raw(raw::from_toml(text)?)?,
        SourceKind::GeoJson => geojson::draft(text)?,
    };
    validate::validate(draft, overrides)
}

fn draft_from_raw(r: RawScenario) -> Result<Draft, ScenarioError> {
    let spray = r
        .spray_points
        .into_iter()
        .enumerate()
        .map(|(i, s)| DraftSpray {
            label: format!("spray_points[{i}] ({})", s.id),
            at_key: "at".to_string(),
            id: s.id,
            at: s.at.0,
            hover_s: s.hover_s,
            dose_l: s.dose_l,
        })
        .collect();
    let obstacles = r
        .obstacles
        .into_iter()
        .enumerate()
        .map(|(i, o)| obstacle(i, o))
        .collect::<Result<Vec<_>, _>>()?;
    Ok(Draft {
        name: r.name,
        frame: r.frame,
        origin: r.origin.map(|o| (o.lat, o.lon, o.alt)),
        field: DraftRing {
            name: "field.boundary".to_string(),
            vertex_prefix: "field.boundary".to_string(),
            vertices: r.field.boundary.iter().map(|p| p.0).collect(),
        },
        home_key: "home".to_string(),
        home: r.home.0,
        home_alt: 0.0,
        spray,
        obstacles,
        vehicle: r.vehicle,
        planner: r.planner,
        terrain: r.terrain,
        area: r.area.map(|a| DraftArea {
            swath_m: a.swath_m,
            rate_l_ha: a.rate_l_ha,
            headland_passes: a.headland_passes,
            angle_deg: a.angle_deg,
            overlap: a.overlap,
            no_spray: a
                .no_spray
                .into_iter()
                .enumerate()
                .map(|(i, z)| {
                    let label = format!("area.no_spray[{i}] ({})", z.id);
                    DraftNoSpray {
                        ring: DraftRing {
                            name: format!("{label}: polygon"),
                            vertex_prefix: format!("{label}: polygon"),
                            vertices: z.polygon.iter().map(|p| p.0).collect(),
                        },
                        label,
                        id: z.id,
                    }
                })
                .collect(),
            rate_zones: a
                .rate_zones
                .into_iter()
                .enumerate()
                .map(|(i, z)| {
                    let id = z.id.unwrap_or_else(|| format!("zone-{}", i + 1));
                    let label = format!("area.rate_zones[{i}] ({id})");
                    DraftRateZone {
                        ring: DraftRing {
                            name: format!("{label}: polygon"),
                            vertex_prefix: format!("{label}: polygon"),
                            vertices: z.polygon.iter().map(|p| p.0).collect(),
                        },
                        label,
                        id,
                        rate_l_ha: z.rate_l_ha,
                    }
                })
                .collect(),
        }),
    })
}

fn obstacle(i: usize, o: RawObstacle) -> Result<DraftObstacle, ScenarioError> {
    let label = format!("obstacles[{i}] ({})", o.id);
    let shape = match (o.polygon, o.circle) {
        (Some(vertices), None) => DraftShape::Polygon(DraftRing {
            name: format!("{label}: polygon"),
            vertex_prefix: format!("{label}: polygon"),
            vertices: vertices.iter().map(|p| p.0).collect(),
        }),
        (None, Some(c)) => DraftShape::Circle {
            center_key: "circle.center".to_string(),
            center: c.center.0,
            radius: c.radius,
        },
        _ => {
            return Err(ScenarioError::invalid(
                label,
                "needs exactly one of `polygon` or `circle`",
            ))
        }
    };
    Ok(DraftObstacle {
        label,
        id: o.id,
        shape,
        height: o.height,
    })
}

#[cfg(test)]
mod area_tests;
#[cfg(test)]
mod tests;
