//! `--dem` / `--alt-frame` (issue 17): reads the DEM file the flag or the
//! scenario's `terrain.dem` names and lifts every built sortie over it with
//! the core's terrain stage.

use super::plan_cmd::Planned;
use super::{bad_input, Failure};
use anyhow::anyhow;
use clap::ValueEnum;
use sprayplan::formats;
use sprayplan::mission::{item_limit, BuiltMission};
use sprayplan::plan::Plan;
use sprayplan::scenario::{AltFrame, Problem};
use sprayplan::terrain::{lift, Dem, TerrainError};
use std::path::{Path, PathBuf};

#[derive(Copy, Clone, Debug, ValueEnum)]
pub enum AltFrameArg {
    /// MAV_FRAME_GLOBAL: heights above mean sea level from the DEM (default with a DEM).
    Amsl,
    /// MAV_FRAME_GLOBAL_TERRAIN_ALT at the spray height (ArduPilot only).
    Terrain,
}

/// The DEM file in use: the flag wins over the scenario's `terrain.dem`
/// (relative to the scenario file).
pub(crate) fn dem_path(scenario: &Path, problem: &Problem, flag: Option<&Path>) -> Option<PathBuf> {
    if let Some(f) = flag {
        return Some(f.to_path_buf());
    }
    let rel = problem.terrain.dem.as_ref()?;
    let base = scenario.parent().unwrap_or(Path::new(""));
    Some(base.join(rel))
}

/// Reads a DEM file (exit 2 on any problem, naming it).
pub(crate) fn read_dem(path: &Path) -> Result<Dem, Failure> {
    let bytes = std::fs::read(path)
        .map_err(|e| bad_input(anyhow!("{}: cannot read the DEM: {e}", path.display())))?;
    Dem::from_bytes(&path.display().to_string(), &bytes).map_err(|e| bad_input(anyhow!("{e}")))
}

/// Lifts every sortie of `planned` over the DEM given by `--dem` or the
/// scenario; nothing changes without one (and no terrain frame asked).
/// Returns the DEM the sorties were lifted over (the files written from
/// them carry its heights).
pub(crate) fn apply(
    scenario: &Path,
    planned: &mut Planned,
    dem_flag: Option<&Path>,
    frame_flag: Option<AltFrameArg>,
    max_items: Option<usize>,
) -> Result<Option<Dem>, Failure> {
    let frame = match frame_flag {
        Some(AltFrameArg::Amsl) => Some(AltFrame::Amsl),
        Some(AltFrameArg::Terrain) => Some(AltFrame::Terrain),
        None => planned.problem.terrain.frame,
    };
    let named = |e: TerrainError| bad_input(anyhow!("{}: {e}", scenario.display()));
    let Some(path) = dem_path(scenario, &planned.problem, dem_flag) else {
        return match frame {
            Some(AltFrame::Terrain) => Err(named(TerrainError::TerrainFrameWithoutDem)),
            _ => Ok(None),
        };
    };
    let dem = read_dem(&path)?;
    let settings = lift::Settings {
        frame: frame.unwrap_or(AltFrame::Amsl),
        tolerance: planned.problem.terrain.tolerance,
        item_limit: item_limit(planned.problem.vehicle.autopilot, max_items).0,
    };
    lift::check_problem(&planned.problem, &dem, &settings).map_err(named)?;
    let many = planned.built.len() > 1;
    for (i, b) in planned.built.iter_mut().enumerate() {
        let sub = planned
            .sorties
            .sorties
            .get(i)
            .map_or(&planned.problem, |s| &s.problem);
        *b = lift::lift(sub, b, &dem, &settings).map_err(|e| {
            if many {
                bad_input(anyhow!("{}: sortie {}: {e}", scenario.display(), i + 1))
            } else {
                named(e)
            }
        })?;
    }
    // the sortie table and the job file count the items written
    for (s, b) in planned.sorties.sorties.iter_mut().zip(&planned.built) {
        s.items = b.set.mission.len();
    }
    Ok(Some(dem))
}

/// A sortie's `.plan`: over the DEM it was lifted over, in QGroundControl's
/// terrain modes.
pub(crate) fn plan_text(problem: &Problem, built: &BuiltMission, dem: Option<&Dem>) -> String {
    match dem {
        Some(d) => formats::write_plan_file_over(problem, built, d),
        None => formats::write_plan_file(problem, built),
    }
}

/// A sortie's GeoJSON: over the DEM it was lifted over, with altitudes.
pub(crate) fn geojson_text(
    problem: &Problem,
    plan: &Plan,
    built: &BuiltMission,
    dem: Option<&Dem>,
) -> String {
    match dem {
        Some(d) => formats::geojson::write_geojson_over(problem, plan, built, d),
        None => formats::write_geojson(problem, plan),
    }
}
