//! QGroundControl's altitude representation of a `.plan` `SimpleItem`
//! (QGC's `SimpleMissionItem` save/load): `AltitudeMode`, `Altitude`,
//! `AMSLAltAboveTerrain` beside the item's `frame` and `params[6]`.
//!
//! QGC's modes (`QGroundControlQmlGlobal::AltMode`), as sprayplan writes them:
//!
//! | mode | name | `frame` | `params[6]` | `Altitude` | `AMSLAltAboveTerrain` |
//! | --- | --- | --- | --- | --- | --- |
//! | 1 | relative | 3 | above home | = `params[6]` | `null` |
//! | 2 | absolute | 0 | AMSL | = `params[6]` | `null` |
//! | 3 | calculated above terrain | 0 | AMSL (ground + `Altitude`) | above the ground | = `params[6]` |
//! | 4 | terrain frame | 10 | above the ground | = `params[6]` | ground + `Altitude` (`null` without a DEM) |
//!
//! A mission lifted over a DEM is written in mode 3 (AMSL, frame 0) or 4
//! (ArduPilot's terrain frame), the ground read off the DEM at each item, so
//! QGroundControl shows it as its own terrain-follow plan. Without a DEM an
//! AMSL item is mode 2, as before. Mode 0 (mixed) and 5 (none) are plan-wide
//! or distance modes, never an item's.
//!
//! Reading checks that the mode agrees with the frame (a disagreeing file
//! would fly another height than QGroundControl shows) and, in mode 3, takes
//! the AMSL altitude from `AMSLAltAboveTerrain` when `params[6]` is `null`.

use super::FormatError;
use crate::mission::{frame, MissionItem};
use crate::terrain::Dem;
use serde_json::{Map, Value};

pub const MODE_MIXED: u64 = 0;
pub const MODE_RELATIVE: u64 = 1;
pub const MODE_ABSOLUTE: u64 = 2;
pub const MODE_CALC_ABOVE_TERRAIN: u64 = 3;
pub const MODE_TERRAIN_FRAME: u64 = 4;
const MODE_NONE: u64 = 5;

/// Two AMSL altitudes of one item further apart than this (metres) disagree.
const SAME_ALT_M: f64 = 0.01;

const TERRAIN_ALT: u8 = 10;
const TERRAIN_ALT_INT: u8 = 11;

fn num(v: f64) -> Value {
    serde_json::Number::from_f64(v).map_or(Value::Null, Value::Number)
}

/// Millimetres: a height difference of f32 altitudes and an f64 ground.
fn mm(v: f64) -> f64 {
    (v * 1000.0).round() / 1000.0
}

/// The ground under an item, from the DEM.
pub fn ground_under(dem: &Dem, it: &MissionItem) -> Option<f64> {
    dem.elevation(f64::from(it.x) / 1e7, f64::from(it.y) / 1e7)
}

/// The altitude fields of a navigation item with a position: its mode, and
/// `Altitude` / `AMSLAltAboveTerrain`; `ground` is the DEM's height under
/// it when the mission was lifted over one. None for a frame QGroundControl
/// has no altitude mode for.
pub fn fields(it: &MissionItem, ground: Option<f64>) -> Option<(u64, Value, Value)> {
    let z = f64::from(it.z);
    match (it.frame, ground) {
        (frame::GLOBAL_RELATIVE_ALT | frame::GLOBAL_RELATIVE_ALT_INT, _) => {
            Some((MODE_RELATIVE, num(z), Value::Null))
        }
        (frame::GLOBAL | frame::GLOBAL_INT, None) => Some((MODE_ABSOLUTE, num(z), Value::Null)),
        (frame::GLOBAL | frame::GLOBAL_INT, Some(g)) => {
            Some((MODE_CALC_ABOVE_TERRAIN, num(mm(z - g)), num(z)))
        }
        (TERRAIN_ALT | TERRAIN_ALT_INT, g) => Some((
            MODE_TERRAIN_FRAME,
            num(z),
            g.map_or(Value::Null, |g| num(mm(g + z))),
        )),
        _ => None,
    }
}

/// Inserts the fields (see [`fields`]) into an item's JSON object.
pub fn insert(m: &mut Map<String, Value>, it: &MissionItem, ground: Option<f64>) -> Option<u64> {
    let (mode, alt, amsl) = fields(it, ground)?;
    m.insert("AMSLAltAboveTerrain".into(), amsl);
    m.insert("Altitude".into(), alt);
    m.insert("AltitudeMode".into(), Value::from(mode));
    Some(mode)
}

/// The plan-wide `globalPlanAltitudeMode` of the items' modes: the one
/// they share, mixed when they differ; relative (QGC's default) when none
/// has a mode or the mission was not lifted over a DEM.
pub fn global_mode(modes: &[u64], lifted: bool) -> u64 {
    match (lifted, modes.first()) {
        (true, Some(&first)) if modes.iter().all(|&m| m == first) => first,
        (true, Some(_)) => MODE_MIXED,
        _ => MODE_RELATIVE,
    }
}

fn mode_name(mode: u64) -> &'static str {
    match mode {
        MODE_MIXED => "mixed",
        MODE_RELATIVE => "relative",
        MODE_ABSOLUTE => "absolute",
        MODE_CALC_ABOVE_TERRAIN => "calculated above terrain",
        MODE_TERRAIN_FRAME => "terrain frame",
        MODE_NONE => "none",
        _ => "unknown",
    }
}

/// The frames an item's mode goes with.
fn frames_of(mode: u64) -> &'static [u8] {
    match mode {
        MODE_RELATIVE => &[frame::GLOBAL_RELATIVE_ALT, frame::GLOBAL_RELATIVE_ALT_INT],
        MODE_ABSOLUTE | MODE_CALC_ABOVE_TERRAIN => &[frame::GLOBAL, frame::GLOBAL_INT],
        MODE_TERRAIN_FRAME => &[TERRAIN_ALT, TERRAIN_ALT_INT],
        _ => &[],
    }
}

/// A number or `null` (NaN) at `key` of `obj`, named `path.key` in errors.
fn number_or_null(obj: &Map<String, Value>, path: &str, key: &str) -> Result<f64, FormatError> {
    match obj.get(key) {
        None => Err(FormatError::MissingKey(format!("{path}.{key}"))),
        Some(Value::Null) => Ok(f64::NAN),
        Some(Value::Number(n)) => n.as_f64().ok_or_else(|| FormatError::BadKey {
            key: format!("{path}.{key}"),
            msg: "not a number".to_string(),
        }),
        Some(other) => Err(FormatError::BadKey {
            key: format!("{path}.{key}"),
            msg: format!(
                "expected a number or null, got {}",
                super::clip(&other.to_string())
            ),
        }),
    }
}

/// Reads an item's altitude fields (`path` names the item, e.g.
/// `mission.items[3]`) into `it`, whose frame and `params[6]` are read:
/// nothing when the item has none; QGroundControl requires all three
/// once one is there.
pub fn read(obj: &Map<String, Value>, path: &str, it: &mut MissionItem) -> Result<(), FormatError> {
    let keys = ["AltitudeMode", "Altitude", "AMSLAltAboveTerrain"];
    if !keys.iter().any(|k| obj.contains_key(*k)) {
        return Ok(());
    }
    let mode_key = format!("{path}.AltitudeMode");
    let mode = match obj.get("AltitudeMode") {
        None => return Err(FormatError::MissingKey(mode_key)),
        Some(v) => v.as_u64().ok_or_else(|| FormatError::BadKey {
            key: mode_key.clone(),
            msg: format!(
                "expected QGroundControl's altitude mode 1-4, got {}",
                super::clip(&v.to_string())
            ),
        })?,
    };
    let bad = |msg: String| FormatError::BadKey {
        key: mode_key.clone(),
        msg,
    };
    let _altitude = number_or_null(obj, path, "Altitude")?;
    let amsl = number_or_null(obj, path, "AMSLAltAboveTerrain")?;
    let frames = frames_of(mode);
    if frames.is_empty() {
        return Err(bad(format!(
            "{mode} ({}) is not an item's altitude mode (1 relative, 2 absolute, 3 calculated above terrain, 4 terrain frame)",
            mode_name(mode)
        )));
    }
    if !frames.contains(&it.frame) {
        return Err(bad(format!(
            "{mode} ({}) goes with frame {}, but the item's frame is {}: the vehicle would fly another height than QGroundControl shows",
            mode_name(mode),
            frames[0],
            it.frame
        )));
    }
    if mode == MODE_CALC_ABOVE_TERRAIN {
        let z = f64::from(it.z);
        match (z.is_nan(), amsl.is_nan()) {
            (true, true) => {
                return Err(bad(format!(
                    "{mode} ({}) with no AMSL altitude (params[6] and AMSLAltAboveTerrain are null): QGroundControl saved it before its terrain data came; open it there again, or plan it with --dem",
                    mode_name(mode)
                )))
            }
            (true, false) => {
                if amsl.abs() > f64::from(f32::MAX) {
                    return Err(bad(format!("AMSLAltAboveTerrain {amsl} does not fit a 32-bit float")));
                }
                it.z = amsl as f32;
            }
            (false, false) if (z - amsl).abs() > SAME_ALT_M => {
                return Err(bad(format!(
                    "{mode} ({}): params[6] {z:.2} m and AMSLAltAboveTerrain {amsl:.2} m disagree",
                    mode_name(mode)
                )))
            }
            _ => {}
        }
    }
    Ok(())
}
