//! What a JSON or TOML scenario file says, before validation: serde structs
//! that reject unknown keys, and the mapping of serde's errors to
//! [`ScenarioError`] lines that name the key path.

use super::error::ScenarioError;
use super::model::{Autopilot, Finish, Heuristic, LegPlannerKind, Mode};
use serde::Deserialize;

pub type Xy = [f64; 2];

/// A position as written: exactly two numbers.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct P2(pub Xy);

impl<'de> Deserialize<'de> for P2 {
    fn deserialize<D: serde::Deserializer<'de>>(d: D) -> Result<P2, D::Error> {
        let v: Vec<f64> = Vec::deserialize(d)?;
        match v.as_slice() {
            [a, b] => Ok(P2([*a, *b])),
            _ => Err(serde::de::Error::invalid_length(
                v.len(),
                &"a position of 2 numbers",
            )),
        }
    }
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawScenario {
    pub name: String,
    #[serde(default)]
    pub origin: Option<RawOrigin>,
    pub frame: Frame,
    pub field: RawField,
    pub home: P2,
    #[serde(default)]
    pub spray_points: Vec<RawSprayPoint>,
    #[serde(default)]
    pub obstacles: Vec<RawObstacle>,
    pub vehicle: RawVehicle,
    #[serde(default)]
    pub planner: RawPlanner,
    #[serde(default)]
    pub area: Option<RawArea>,
    #[serde(default)]
    pub terrain: Option<RawTerrain>,
    /// Free text: what an importer chose (issue 18); not read.
    #[serde(default)]
    pub notes: Vec<String>,
}

/// The `terrain` object (issue 17).
#[derive(Clone, Debug, Default, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawTerrain {
    #[serde(default)]
    pub dem: Option<String>,
    #[serde(default)]
    pub frame: Option<super::model::AltFrame>,
    #[serde(default)]
    pub follow: Option<super::model::TerrainFollow>,
    #[serde(default)]
    pub spacing_m: Option<f64>,
}

/// The `area` object (issue 10).
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawArea {
    pub swath_m: f64,
    pub rate_l_ha: f64,
    #[serde(default)]
    pub headland_passes: Option<i64>,
    #[serde(default)]
    pub angle_deg: Option<RawAngle>,
    #[serde(default)]
    pub overlap: Option<f64>,
    #[serde(default)]
    pub no_spray: Vec<RawNoSpray>,
    #[serde(default)]
    pub rate_zones: Vec<RawRateZone>,
}

/// `area.rate_zones[]`: a prescription zone (issue 18).
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawRateZone {
    #[serde(default)]
    pub id: Option<String>,
    pub polygon: Vec<P2>,
    pub rate_l_ha: f64,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawNoSpray {
    pub id: String,
    pub polygon: Vec<P2>,
}

/// `angle_deg`: a number, or the word `"auto"` (checked by validation).
#[derive(Clone, Debug, PartialEq)]
pub enum RawAngle {
    Deg(f64),
    Word(String),
}

impl<'de> Deserialize<'de> for RawAngle {
    fn deserialize<D: serde::Deserializer<'de>>(d: D) -> Result<RawAngle, D::Error> {
        struct V;
        impl serde::de::Visitor<'_> for V {
            type Value = RawAngle;
            fn expecting(&self, f: &mut std::fmt::Formatter) -> std::fmt::Result {
                f.write_str("a bearing in degrees or \"auto\"")
            }
            fn visit_f64<E: serde::de::Error>(self, v: f64) -> Result<RawAngle, E> {
                Ok(RawAngle::Deg(v))
            }
            fn visit_i64<E: serde::de::Error>(self, v: i64) -> Result<RawAngle, E> {
                Ok(RawAngle::Deg(v as f64))
            }
            fn visit_u64<E: serde::de::Error>(self, v: u64) -> Result<RawAngle, E> {
                Ok(RawAngle::Deg(v as f64))
            }
            fn visit_str<E: serde::de::Error>(self, v: &str) -> Result<RawAngle, E> {
                Ok(RawAngle::Word(v.to_string()))
            }
        }
        d.deserialize_any(V)
    }
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Frame {
    /// `[east, north]` metres from `origin`.
    Enu,
    /// `[lon, lat]` degrees (GeoJSON order).
    Wgs84,
}

#[derive(Clone, Copy, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawOrigin {
    pub lat: f64,
    pub lon: f64,
    #[serde(default)]
    pub alt: f64,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawField {
    pub boundary: Vec<P2>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawSprayPoint {
    pub id: String,
    pub at: P2,
    #[serde(default)]
    pub hover_s: Option<f64>,
    #[serde(default)]
    pub dose_l: Option<f64>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawObstacle {
    pub id: String,
    #[serde(default)]
    pub polygon: Option<Vec<P2>>,
    #[serde(default)]
    pub circle: Option<RawCircle>,
    pub height: f64,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawCircle {
    pub center: P2,
    pub radius: f64,
}

/// Vehicle keys. All optional here so that command-line overrides can fill
/// them in; validation reports the ones still missing.
#[derive(Clone, Debug, Default, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawVehicle {
    #[serde(default)]
    pub autopilot: Option<Autopilot>,
    #[serde(default)]
    pub altitude: Option<f64>,
    #[serde(default)]
    pub speed: Option<f64>,
    #[serde(default)]
    pub pump: Option<RawPump>,
    #[serde(default)]
    pub finish: Option<Finish>,
    #[serde(default)]
    pub waypoint_radius: Option<f64>,
    #[serde(default)]
    pub point_accept_radius: Option<f64>,
    #[serde(default)]
    pub max_speed: Option<f64>,
    #[serde(default)]
    pub tank_l: Option<f64>,
    #[serde(default)]
    pub flow_lpm: Option<f64>,
    #[serde(default)]
    pub endurance_s: Option<f64>,
    #[serde(default)]
    pub turnaround_s: Option<f64>,
    #[serde(default)]
    pub terrain_tolerance: Option<f64>,
    #[serde(default)]
    pub kinematics: Option<RawKinematics>,
    #[serde(default)]
    pub spray_pump_rate: Option<f64>,
    #[serde(default)]
    pub spray_pump_min: Option<f64>,
    #[serde(default)]
    pub spray_speed_min: Option<f64>,
}

/// `vehicle.kinematics`: every key optional, defaults per autopilot.
#[derive(Clone, Debug, Default, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawKinematics {
    #[serde(default)]
    pub accel: Option<f64>,
    #[serde(default)]
    pub jerk: Option<f64>,
    #[serde(default)]
    pub climb_speed: Option<f64>,
    #[serde(default)]
    pub descent_speed: Option<f64>,
    #[serde(default)]
    pub land_speed: Option<f64>,
    #[serde(default)]
    pub land_alt_low: Option<f64>,
    #[serde(default)]
    pub rtl_alt: Option<f64>,
    #[serde(default)]
    pub rtl_loiter_s: Option<f64>,
    #[serde(default)]
    pub rtl_speed: Option<f64>,
}

/// Integers are read wide so that range errors can say what was given.
#[derive(Clone, Debug, PartialEq, Deserialize)]
#[serde(tag = "method", rename_all = "lowercase", deny_unknown_fields)]
pub enum RawPump {
    Servo {
        channel: i64,
        on_pwm: i64,
        off_pwm: i64,
        #[serde(default)]
        flow_curve: Option<Vec<Xy>>,
    },
    Relay {
        relay: i64,
    },
    Sprayer {},
    Actuator {
        index: i64,
        #[serde(default = "one")]
        on_value: f64,
        #[serde(default = "minus_one")]
        off_value: f64,
        #[serde(default)]
        flow_curve: Option<Vec<Xy>>,
    },
}

fn one() -> f64 {
    1.0
}
fn minus_one() -> f64 {
    -1.0
}

#[derive(Clone, Debug, Default, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawPlanner {
    #[serde(default)]
    pub seed: Option<u64>,
    #[serde(default)]
    pub safety_margin: Option<f64>,
    #[serde(default)]
    pub particles: Option<i64>,
    #[serde(default)]
    pub iterations: Option<i64>,
    #[serde(default)]
    pub c1: Option<f64>,
    #[serde(default)]
    pub c2: Option<f64>,
    #[serde(default)]
    pub w_max: Option<f64>,
    #[serde(default)]
    pub w_min: Option<f64>,
    #[serde(default)]
    pub alpha: Option<f64>,
    #[serde(default)]
    pub beta: Option<f64>,
    #[serde(default)]
    pub clusters: Option<i64>,
    #[serde(default)]
    pub mode: Option<Mode>,
    #[serde(default)]
    pub leg_planner: Option<LegPlannerKind>,
    #[serde(default)]
    pub grid_resolution: Option<f64>,
    #[serde(default)]
    pub heuristic: Option<Heuristic>,
    #[serde(default)]
    pub smooth: Option<bool>,
    #[serde(default)]
    pub phi: Option<[f64; 3]>,
}

/// Parses a JSON scenario.
pub fn from_json(text: &str) -> Result<RawScenario, ScenarioError> {
    // serde would also take a struct from an array of its fields in order;
    // a scenario is an object.
    let trimmed = text.trim_start_matches(['\u{feff}', ' ', '\t', '\r', '\n']);
    if let Some(c) = trimmed.chars().next() {
        if c != '{' {
            let (line, column) = line_col(text, text.len() - trimmed.len());
            return Err(ScenarioError::Syntax {
                message: format!("a scenario must be a JSON object `{{...}}`, found `{c}`"),
                line: Some(line),
                column: Some(column),
            });
        }
    }
    let mut de = serde_json::Deserializer::from_str(text);
    let out: Result<RawScenario, _> = serde_path_to_error::deserialize(&mut de);
    let value = out.map_err(|e| {
        let path = e.path().to_string();
        let inner = e.into_inner();
        let (line, column) = if inner.line() > 0 {
            (Some(inner.line()), Some(inner.column()))
        } else {
            (None, None)
        };
        let message = strip_json_position(&inner.to_string());
        classify(
            &path,
            &message,
            line,
            column,
            inner.is_syntax() || inner.is_eof(),
        )
    })?;
    de.end().map_err(|e| ScenarioError::Syntax {
        message: strip_json_position(&e.to_string()),
        line: Some(e.line()),
        column: Some(e.column()),
    })?;
    Ok(value)
}

/// Parses a TOML scenario (the same keys as JSON).
pub fn from_toml(text: &str) -> Result<RawScenario, ScenarioError> {
    let de = toml::Deserializer::new(text);
    let out: Result<RawScenario, _> = serde_path_to_error::deserialize(de);
    out.map_err(|e| {
        let path = e.path().to_string();
        let inner = e.into_inner();
        let (line, column) = match inner.span() {
            Some(span) => {
                let (l, c) = line_col(text, span.start);
                (Some(l), Some(c))
            }
            None => (None, None),
        };
        let message = inner.message().trim().replace('\n', " ");
        let syntax = path == "." && !message.contains("field") && !message.contains("variant");
        classify(&path, &message, line, column, syntax)
    })
}

/// One-based line and column of byte `offset`.
pub fn line_col(text: &str, offset: usize) -> (usize, usize) {
    let mut line = 1;
    let mut col = 1;
    for (i, ch) in text.char_indices() {
        if i >= offset {
            break;
        }
        if ch == '\n' {
            line += 1;
            col = 1;
        } else {
            col += 1;
        }
    }
    (line, col)
}

/// `"... at line 3 column 5"` -> `"..."` (serde_json appends the position).
pub fn strip_json_position(msg: &str) -> String {
    match msg.rfind(" at line ") {
        Some(i) => msg[..i].to_string(),
        None => msg.to_string(),
    }
}

/// The text between the first pair of backticks.
fn first_quoted(msg: &str) -> Option<&str> {
    let start = msg.find('`')? + 1;
    let len = msg[start..].find('`')?;
    Some(&msg[start..start + len])
}

fn classify(
    path: &str,
    message: &str,
    line: Option<usize>,
    column: Option<usize>,
    is_syntax: bool,
) -> ScenarioError {
    // serde_path_to_error renders the root as "."
    let path = if path == "." { "" } else { path };
    let message = message
        .replace("expected f64", "expected a number")
        .replace("expected i64", "expected an integer")
        .replace("expected u64", "expected a non-negative integer");
    let message = message.as_str();
    if !is_syntax {
        if let Some(rest) = message.strip_prefix("unknown field ") {
            let key = first_quoted(rest).unwrap_or(rest).to_string();
            // The path may end in the unknown key itself.
            let parent = match path.rsplit_once('.') {
                Some((p, last)) if last == key => p.to_string(),
                None if path == key => String::new(),
                _ => path.to_string(),
            };
            return ScenarioError::UnknownKey {
                key,
                parent,
                line,
                column,
            };
        }
        if let Some(rest) = message.strip_prefix("missing field ") {
            let key = first_quoted(rest).unwrap_or(rest);
            let key = if path.is_empty() {
                key.to_string()
            } else {
                format!("{path}.{key}")
            };
            return ScenarioError::MissingKey { key, line, column };
        }
    }
    let message = if path.is_empty() {
        message.to_string()
    } else {
        format!("{path}: {message}")
    };
    ScenarioError::Syntax {
        message,
        line,
        column,
    }
}
