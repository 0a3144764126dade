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
use sprayplan::sortie::stage::{ITEMS_PER_POINT, ITEMS_PER_SORTIE};
use sprayplan::sortie::time::{predict, TimeModel};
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

/// Re-cuts after a lift that overflows a sortie: at most this many.
const MAX_RECUTS: usize = 6;

/// Lifts every sortie of `planned` over the DEM given by `--dem` or the
/// scenario; nothing changes without one (and no terrain frame asked).
///
/// The sorties were cut on the flat missions. When a lifted sortie needs
/// more items than the vehicle keeps (its interstitials) or its 3D flight
/// time exceeds `endurance_s` (climbs and descents), the job is cut again
/// with the item budget and the endurance tightened by the worst overshoot,
/// and lifted again, until every sortie fits (a bounded number of times):
/// a job over hills gets more sorties by the existing limits.
///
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
    let (limit, _) = item_limit(planned.problem.vehicle.autopilot, max_items);
    let settings = lift::Settings {
        frame: frame.unwrap_or(AltFrame::Amsl),
        tolerance: planned.problem.terrain.tolerance,
        // the item limit is checked below, where a sortie over it is cut again
        item_limit: usize::MAX,
        follow: planned.problem.terrain.follow,
        spacing: planned.problem.terrain.spacing_m,
    };
    lift::check_problem(&planned.problem, &dem, &settings).map_err(named)?;
    let endurance = planned.problem.vehicle.endurance_s;
    let mut budget_items = limit;
    let mut budget_endurance = endurance;
    let mut round = 0;
    loop {
        round += 1;
        // the 3D walk only once the sorties fit (the slope check and the
        // pump levels of slowed legs are part of the lift: they add items)
        let lifted = lift_all(scenario, planned, &dem, &settings, lift::lift_items)?;
        let tm = TimeModel::new(&planned.problem.vehicle);
        let times: Vec<f64> = lifted
            .iter()
            .map(|b| predict(&tm, &b.set.mission, &b.enu).total_s)
            .collect();
        let over_items = lifted
            .iter()
            .map(|b| b.set.mission.len().saturating_sub(limit))
            .max()
            .unwrap_or(0);
        let over_s = endurance.map_or(0.0, |e| times.iter().map(|t| t - e).fold(0.0f64, f64::max));
        if over_items == 0 && over_s <= 0.0 {
            let lifted = check_all(scenario, planned, lifted, &dem, &settings)?;
            commit(planned, lifted, &times);
            planned.ground_ha = ground_ha(planned, &dem);
            return Ok(Some(dem));
        }
        // the worst sortie, for the refusal
        let refusal = || {
            let (k, b) = lifted
                .iter()
                .enumerate()
                .max_by_key(|(_, b)| b.set.mission.len())
                .map_or((0, 0), |(k, b)| (k, b.set.mission.len()));
            if over_items > 0 {
                anyhow!(
                    "{}: sortie {}: {}",
                    scenario.display(),
                    k + 1,
                    TerrainError::TooManyItems { needed: b, limit }
                )
            } else {
                let (k, t) = times
                    .iter()
                    .enumerate()
                    .max_by(|a, b| a.1.total_cmp(b.1))
                    .map_or((0, 0.0), |(k, t)| (k, *t));
                anyhow!(
                    "{}: sortie {}: over the terrain (climbs and descents at \
                     kinematics.climb_speed / descent_speed) it is predicted at {t:.1} s, over \
                     endurance_s {} s, and cutting the job into more sorties did not make it fit",
                    scenario.display(),
                    k + 1,
                    endurance.unwrap_or(0.0)
                )
            }
        };
        if round >= MAX_RECUTS {
            return Err(bad_input(refusal()));
        }
        // cut again with the budgets tightened as the worst sortie needs:
        // its flat share of what the lift added
        for (b, l) in planned.built.iter().zip(&lifted) {
            let (f, n) = (b.set.mission.len(), l.set.mission.len());
            if n > limit {
                let fits = f * limit / n;
                budget_items = budget_items.min(fits.saturating_sub(1));
            }
        }
        if let Some(e) = endurance {
            for (b, t) in planned.built.iter().zip(&times) {
                if *t > e {
                    let flat = predict(&tm, &b.set.mission, &b.enu).total_s;
                    let fits = flat * e / t - 1.0;
                    budget_endurance = budget_endurance.map(|x| x.min(fits));
                }
            }
        }
        if budget_items < ITEMS_PER_SORTIE + ITEMS_PER_POINT
            || budget_endurance.is_some_and(|e| e <= 0.0)
        {
            return Err(bad_input(refusal()));
        }
        let mut problem = planned.problem.clone();
        problem.vehicle.endurance_s = budget_endurance;
        let started = planned.planning_ms;
        let mut again = super::plan_cmd::replan(scenario, planned, problem, Some(budget_items))
            .map_err(|e| {
                bad_input(anyhow!(
                    "{}; cutting it into more sorties: {}",
                    refusal(),
                    e.error
                ))
            })?;
        // the job's own limits, not the budgets the cut was given
        again.problem.vehicle.endurance_s = endurance;
        for s in &mut again.sorties.sorties {
            s.problem.vehicle.endurance_s = endurance;
        }
        again.sorties.item_limit = limit;
        if let Some(a) = &mut again.area {
            a.item_limit = limit;
        }
        again.planning_ms += started;
        *planned = again;
    }
}

/// A terrain stage of one sortie: its sub-problem, its mission, the DEM.
type Stage =
    fn(&Problem, &BuiltMission, &Dem, &lift::Settings) -> Result<BuiltMission, TerrainError>;

/// Every sortie of `planned` lifted over the DEM by `stage` (none changed
/// yet).
fn lift_all(
    scenario: &Path,
    planned: &Planned,
    dem: &Dem,
    settings: &lift::Settings,
    stage: Stage,
) -> Result<Vec<BuiltMission>, Failure> {
    planned
        .built
        .iter()
        .enumerate()
        .map(|(i, b)| {
            stage(sub_problem(planned, i), b, dem, settings)
                .map_err(|e| named(scenario, planned, i, e))
        })
        .collect()
}

/// The 3D walk of every lifted sortie.
fn check_all(
    scenario: &Path,
    planned: &Planned,
    lifted: Vec<BuiltMission>,
    dem: &Dem,
    settings: &lift::Settings,
) -> Result<Vec<BuiltMission>, Failure> {
    lifted
        .into_iter()
        .enumerate()
        .map(|(i, l)| {
            lift::check_lifted(sub_problem(planned, i), l, dem, settings)
                .map_err(|e| named(scenario, planned, i, e))
        })
        .collect()
}

/// Sortie `i`'s problem (the job's when it has one sortie).
fn sub_problem(planned: &Planned, i: usize) -> &Problem {
    planned
        .sorties
        .sorties
        .get(i)
        .map_or(&planned.problem, |s| &s.problem)
}

/// A terrain refusal of sortie `i` (exit 2), naming the sortie of a job of
/// several.
fn named(scenario: &Path, planned: &Planned, i: usize, e: TerrainError) -> Failure {
    if planned.built.len() > 1 {
        bad_input(anyhow!("{}: sortie {}: {e}", scenario.display(), i + 1))
    } else {
        bad_input(anyhow!("{}: {e}", scenario.display()))
    }
}

/// The lifted missions become the job's: the sortie table and the job file
/// count their items and give their 3D predicted times.
fn commit(planned: &mut Planned, lifted: Vec<BuiltMission>, times: &[f64]) {
    planned.built = lifted;
    for ((s, b), t) in planned
        .sorties
        .sorties
        .iter_mut()
        .zip(&planned.built)
        .zip(times)
    {
        s.items = b.set.mission.len();
        s.predicted_s = *t;
    }
    if let Some(a) = &mut planned.area {
        for (s, t) in a.sorties.iter_mut().zip(times) {
            s.predicted_s = *t;
        }
        a.job_time_s = job_time(
            times[..a.sorties.len().min(times.len())].iter(),
            &planned.problem,
        );
    }
    planned.sorties.job_time_s = job_time(times.iter(), &planned.problem);
}

/// Σ flight times + `turnaround_s` between sorties.
fn job_time<'a>(times: impl Iterator<Item = &'a f64>, problem: &Problem) -> f64 {
    let (mut sum, mut n) = (0.0, 0usize);
    for t in times {
        sum += t;
        n += 1;
    }
    sum + problem.vehicle.turnaround_s * n.saturating_sub(1) as f64
}

/// An area job's sprayable region over the DEM: its ground (3D surface)
/// area, hectares (the map area times the DEM's ground ratio there).
fn ground_ha(planned: &Planned, dem: &Dem) -> Option<f64> {
    use geo::Contains;
    let c = planned.coverage.as_ref()?;
    let problem = &planned.problem;
    let world = sprayplan::plan::world::World::new(problem).ok()?;
    let region = sprayplan::coverage::region::Region::new(problem, &world);
    let inside =
        |p: sprayplan::scenario::model::Pt| region.sprayable.contains(&geo::Point::new(p.x, p.y));
    let xs = problem.field.iter().map(|p| p.x);
    let ys = problem.field.iter().map(|p| p.y);
    let lo = sprayplan::scenario::model::Pt {
        x: xs.clone().fold(f64::INFINITY, f64::min),
        y: ys.clone().fold(f64::INFINITY, f64::min),
    };
    let hi = sprayplan::scenario::model::Pt {
        x: xs.fold(f64::NEG_INFINITY, f64::max),
        y: ys.fold(f64::NEG_INFINITY, f64::max),
    };
    let frame = sprayplan::geodesy::LocalFrame::new(problem.origin);
    let ratio = sprayplan::terrain::surface::ground_ratio(dem, &frame, &inside, lo, hi)?;
    Some(c.figures.sprayable_ha * ratio)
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
