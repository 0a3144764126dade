//! Mission file formats: text in, text out (pure: no I/O, never prints).
//!
//! - [`waypoints`]: QGC WPL 110 `.waypoints` (the mission; or a fence alone,
//!   as MAVProxy saves one).
//! - [`qgc_plan`]: QGroundControl `.plan` JSON (mission, geofence, rally points);
//!   its survey and corridor-scan complex items read as the items
//!   QGroundControl generated inside them (`qgc_complex`).
//! - [`svg`]: the route map and the convergence chart (pictures, not read back).
//! - [`geojson`]: an RFC 7946 FeatureCollection of the field, obstacles,
//!   margins, spray points, home and the route. Reading one back gives the
//!   route as waypoints (with a loiter at each spray point) and the fence: it
//!   holds no pump commands.
//! - [`table`]: a readable table of a mission set (for `show`).
//!
//! Writing a [`MissionSet`] and reading it back gives the same items (for
//! `.plan`: with row 0 rebuilt from `plannedHomePosition`, `current` set on
//! row 0 only, and fence polygons before circles, as QGroundControl keeps them).
//! A `.waypoints` file holding only fence rows becomes a `.plan` with that
//! geofence, no mission items and the first fence vertex as planned home,
//! and that `.plan` becomes the same fence rows again.

pub mod dose_svg;
pub mod geojson;
pub mod num;
pub mod qgc_alt;
mod qgc_complex;
pub mod qgc_plan;
pub mod svg;
pub mod table;
pub mod waypoints;

use crate::mission::MissionSet;
use thiserror::Error;

pub use geojson::write_geojson;
pub use qgc_plan::{write_plan_file, write_plan_file_over};
pub use table::mission_table;

/// Errors reading or writing a mission file: one line, naming the line,
/// column or key that was wrong.
#[derive(Debug, Error, Clone, PartialEq)]
pub enum FormatError {
    #[error("line {line}: {msg}")]
    Line { line: usize, msg: String },
    #[error("line {line} column {column} ({name}): {msg}")]
    Field {
        line: usize,
        column: usize,
        name: &'static str,
        msg: String,
    },
    #[error("missing key `{0}`")]
    MissingKey(String),
    #[error("key `{key}`: {msg}")]
    BadKey { key: String, msg: String },
    #[error("line {line} column {column}: {msg}")]
    Json {
        line: usize,
        column: usize,
        msg: String,
    },
    #[error("{0}")]
    Unsupported(String),
    #[error("item {seq}: {msg}")]
    Unwritable { seq: usize, msg: String },
}

/// A mission file format.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum MissionFormat {
    Waypoints,
    Plan,
    GeoJson,
}

impl MissionFormat {
    /// By file extension: `.waypoints` (also `.txt`, as Mission Planner saves
    /// them), `.plan`, `.geojson`.
    pub fn from_path(path: &std::path::Path) -> Option<MissionFormat> {
        let ext = path.extension()?.to_str()?.to_ascii_lowercase();
        match ext.as_str() {
            "waypoints" | "txt" => Some(MissionFormat::Waypoints),
            "plan" => Some(MissionFormat::Plan),
            "geojson" => Some(MissionFormat::GeoJson),
            _ => None,
        }
    }

    /// By name (`--format`): `waypoints`, `plan`, `geojson`.
    pub fn from_name(s: &str) -> Option<MissionFormat> {
        match s.to_ascii_lowercase().as_str() {
            "waypoints" | "wpl" => Some(MissionFormat::Waypoints),
            "plan" | "qgc" => Some(MissionFormat::Plan),
            "geojson" => Some(MissionFormat::GeoJson),
            _ => None,
        }
    }

    /// The usual file extension.
    pub fn extension(self) -> &'static str {
        match self {
            MissionFormat::Waypoints => "waypoints",
            MissionFormat::Plan => "plan",
            MissionFormat::GeoJson => "geojson",
        }
    }
}

/// Reads a mission file.
pub fn read_mission(text: &str, format: MissionFormat) -> Result<MissionSet, FormatError> {
    read_mission_noted(text, format).map(|(set, _)| set)
}

/// Reads a mission file, with notes on what the reader had to assume (one
/// line each, for the user: e.g. a renumbered seq column). The formats never
/// print; the caller shows the notes.
pub fn read_mission_noted(
    text: &str,
    format: MissionFormat,
) -> Result<(MissionSet, Vec<String>), FormatError> {
    match format {
        MissionFormat::Waypoints => waypoints::read_noted(text),
        MissionFormat::Plan => qgc_plan::read_noted(text),
        MissionFormat::GeoJson => geojson::read(text).map(|s| (s, Vec::new())),
    }
}

/// Writes a mission file from a mission set alone. A `.plan` derives
/// `plannedHomePosition` from row 0 and `cruiseSpeed` from the first
/// `DO_CHANGE_SPEED`; GeoJSON cannot be written without the problem and plan
/// (use [`write_geojson`]).
pub fn write_mission(set: &MissionSet, format: MissionFormat) -> Result<String, FormatError> {
    write_mission_noted(set, format).map(|(text, _)| text)
}

/// [`write_mission`], with notes on what the file could not hold as it was
/// or had to assume (e.g. a fence file's planned home), one line each.
pub fn write_mission_noted(
    set: &MissionSet,
    format: MissionFormat,
) -> Result<(String, Vec<String>), FormatError> {
    match format {
        MissionFormat::Waypoints => Ok(waypoints::write_noted(set)),
        MissionFormat::Plan => qgc_plan::write_noted(set),
        MissionFormat::GeoJson => Err(FormatError::Unsupported(
            "geojson is written from a plan (`sprayplan plan --geojson`), not from a mission file"
                .to_string(),
        )),
    }
}

/// Text quoted in an error: one line, at most 40 characters.
pub(crate) fn clip(s: &str) -> String {
    let mut out: String = s
        .chars()
        .map(|c| if c.is_control() { ' ' } else { c })
        .take(40)
        .collect();
    if s.chars().count() > 40 {
        out.push_str("...");
    }
    out
}

#[cfg(test)]
mod tests;
