//! `sprayplan plan`: scenario in, route, mission and exports out.

use super::fsio::{read_text, write_atomic};
use super::terrain_cmd;
use super::{bad_input, failure, CliResult, Failure};
use anyhow::anyhow;
use clap::{Args, ValueEnum};
use serde_json::json;
use sprayplan::coverage::{self, Coverage};
use sprayplan::dose;
use sprayplan::formats::{self, MissionFormat};
use sprayplan::job;
use sprayplan::mission::{self, BuiltMission, MissionSet};
use sprayplan::plan::{self, Plan, Stop};
use sprayplan::scenario::{self, Overrides, Problem, SourceKind};
use sprayplan::scenario::{Autopilot, Finish, Heuristic, LegPlannerKind, Mode, Pump};
use sprayplan::sortie::{self, SortieError, SortiePlan};
use std::io::IsTerminal;
use std::path::{Path, PathBuf};
use std::time::Instant;

#[derive(Copy, Clone, Debug, ValueEnum)]
pub enum ModeArg {
    /// Leg costs on the real obstacle-avoiding paths, memetic PSO (default).
    Full,
    /// The paper as written: order on straight lines, then A* repair.
    Paper,
}

#[derive(Copy, Clone, Debug, ValueEnum)]
pub enum LegPlannerArg {
    Visibility,
    Grid,
}

#[derive(Copy, Clone, Debug, ValueEnum)]
pub enum HeuristicArg {
    Octile,
    Manhattan,
}

#[derive(Copy, Clone, Debug, ValueEnum)]
pub enum AutopilotArg {
    Ardupilot,
    Px4,
}

#[derive(Copy, Clone, Debug, ValueEnum)]
pub enum FinishArg {
    Rtl,
    Land,
}

#[derive(Copy, Clone, Debug, ValueEnum)]
pub enum PumpArg {
    Servo,
    Relay,
    Sprayer,
    Actuator,
}

#[derive(Copy, Clone, Debug, ValueEnum)]
pub enum FormatArg {
    Waypoints,
    Plan,
    Geojson,
}

#[derive(Args, Debug)]
pub struct PlanArgs {
    /// With a farm file (ISOXML, KML, Shapefile, ...): which field to plan
    /// (its id, name or number in `sprayplan fields`).
    #[arg(long)]
    pub field: Option<String>,
    #[command(flatten)]
    pub import: super::fields_cmd::ImportFlags,
    /// Scenario file (.json, .toml, or a GeoJSON FeatureCollection).
    pub scenario: PathBuf,
    /// Mission file to write (.waypoints, .plan or .geojson; or see --format).
    #[arg(short = 'o', long = "output")]
    pub output: Option<PathBuf>,
    /// Format of --output when its extension does not tell.
    #[arg(long, value_enum)]
    pub format: Option<FormatArg>,
    /// Also write a QGroundControl .plan (mission, geofence, rally point).
    #[arg(long = "plan", value_name = "FILE")]
    pub plan_file: Option<PathBuf>,
    /// Also write a GeoJSON FeatureCollection of field, obstacles, points and route.
    #[arg(long, value_name = "FILE")]
    pub geojson: Option<PathBuf>,
    /// Write a JSON report (order, route, legs, fitness, convergence, timing).
    #[arg(long, value_name = "FILE")]
    pub report: Option<PathBuf>,
    /// Write an SVG map of the route.
    #[arg(long, value_name = "FILE")]
    pub svg: Option<PathBuf>,
    /// Write an SVG of an area job's predicted application map (the dose
    /// as flown, cell by cell).
    #[arg(long, value_name = "FILE")]
    pub dose_svg: Option<PathBuf>,
    /// Write an SVG of the best fitness per iteration.
    #[arg(long, value_name = "FILE")]
    pub convergence: Option<PathBuf>,
    /// Mission item capacity of the vehicle, per sortie (default: ArduPilot 700, PX4 500).
    #[arg(long)]
    pub max_items: Option<usize>,
    /// Write the job file (scenario, settings, sorties, point states) that
    /// `upload --job` and later commands of the operation read.
    #[arg(long, value_name = "JOB.json")]
    pub job: Option<PathBuf>,
    /// Print nothing but errors.
    #[arg(short, long)]
    pub quiet: bool,

    /// DEM of the field (GeoTIFF or SRTM .hgt): hold the spray height over
    /// the ground (wins over the scenario's terrain.dem).
    #[arg(long, value_name = "FILE", help_heading = "Terrain")]
    pub dem: Option<PathBuf>,
    /// Altitude frame with a DEM: amsl (default, both autopilots) or
    /// terrain (ArduPilot MAV_FRAME_GLOBAL_TERRAIN_ALT).
    #[arg(long, value_enum, help_heading = "Terrain")]
    pub alt_frame: Option<super::terrain_cmd::AltFrameArg>,

    // Planner settings (override the scenario's `planner` section).
    #[arg(long, help_heading = "Planner")]
    pub seed: Option<u64>,
    #[arg(long, value_enum, help_heading = "Planner")]
    pub mode: Option<ModeArg>,
    #[arg(long, help_heading = "Planner")]
    pub particles: Option<usize>,
    #[arg(long, help_heading = "Planner")]
    pub iterations: Option<usize>,
    #[arg(long, help_heading = "Planner")]
    pub c1: Option<f64>,
    #[arg(long, help_heading = "Planner")]
    pub c2: Option<f64>,
    #[arg(long, help_heading = "Planner")]
    pub w_max: Option<f64>,
    #[arg(long, help_heading = "Planner")]
    pub w_min: Option<f64>,
    /// Inertia weight decay rate (eq. 15).
    #[arg(long, help_heading = "Planner")]
    pub alpha: Option<f64>,
    /// Cauchy mutation step decay (eq. 22).
    #[arg(long, help_heading = "Planner")]
    pub beta: Option<f64>,
    /// K-means clusters for the initial population (0 = automatic).
    #[arg(long, help_heading = "Planner")]
    pub clusters: Option<usize>,
    /// Metres by which blocking obstacles are grown.
    #[arg(long, help_heading = "Planner")]
    pub safety_margin: Option<f64>,
    #[arg(long, value_enum, help_heading = "Planner")]
    pub leg_planner: Option<LegPlannerArg>,
    /// Cell size of the grid A* leg planner, metres.
    #[arg(long, help_heading = "Planner")]
    pub grid_resolution: Option<f64>,
    #[arg(long, value_enum, help_heading = "Planner")]
    pub heuristic: Option<HeuristicArg>,
    /// Cubic-spline smoothing of detour legs (kept only where clearance holds).
    #[arg(long, help_heading = "Planner")]
    pub smooth: bool,

    // Vehicle settings (override the scenario; the only source for GeoJSON input).
    #[arg(long, value_enum, help_heading = "Vehicle")]
    pub autopilot: Option<AutopilotArg>,
    /// Spray altitude, metres above home.
    #[arg(long, help_heading = "Vehicle")]
    pub altitude: Option<f64>,
    /// Cruise speed, m/s.
    #[arg(long, help_heading = "Vehicle")]
    pub speed: Option<f64>,
    #[arg(long, value_enum, help_heading = "Vehicle")]
    pub finish: Option<FinishArg>,
    /// Waypoint radius of the autopilot (ArduPilot WPNAV_RADIUS), metres.
    #[arg(long, help_heading = "Vehicle")]
    pub waypoint_radius: Option<f64>,
    /// Acceptance radius of a spray point's waypoint where the autopilot takes one (PX4), metres.
    #[arg(long, help_heading = "Vehicle")]
    pub point_accept_radius: Option<f64>,
    /// Highest speed the vehicle may be asked to fly, m/s.
    #[arg(long, help_heading = "Vehicle")]
    pub max_speed: Option<f64>,
    /// Tank volume, litres (default: unlimited).
    #[arg(long, help_heading = "Sorties")]
    pub tank_l: Option<f64>,
    /// Pump flow while spraying, litres per minute (a point's dose = flow * hover_s / 60).
    #[arg(long, help_heading = "Sorties")]
    pub flow_lpm: Option<f64>,
    /// Usable flight time on one battery with a full tank, reserve taken off, seconds (default: unlimited).
    #[arg(long, help_heading = "Sorties")]
    pub endurance_s: Option<f64>,
    /// Time on the ground between two sorties, seconds (default 180).
    #[arg(long, help_heading = "Sorties")]
    pub turnaround_s: Option<f64>,
    /// Pump method.
    #[arg(long, value_enum, help_heading = "Vehicle")]
    pub pump: Option<PumpArg>,
    /// Servo output channel (pump servo).
    #[arg(long, default_value_t = 9, help_heading = "Vehicle")]
    pub pump_channel: u8,
    #[arg(long, default_value_t = 1900, help_heading = "Vehicle")]
    pub on_pwm: u16,
    #[arg(long, default_value_t = 1100, help_heading = "Vehicle")]
    pub off_pwm: u16,
    /// Relay number (pump relay).
    #[arg(long, default_value_t = 0, help_heading = "Vehicle")]
    pub relay: u8,
    /// PX4 actuator set index 1-6 (pump actuator).
    #[arg(long, default_value_t = 1, help_heading = "Vehicle")]
    pub actuator_index: u8,
    #[arg(
        long,
        default_value_t = 1.0,
        allow_hyphen_values = true,
        help_heading = "Vehicle"
    )]
    pub on_value: f32,
    #[arg(long, default_value_t = -1.0, allow_hyphen_values = true, help_heading = "Vehicle")]
    pub off_value: f32,
}

impl PlanArgs {
    pub(crate) fn overrides(&self) -> Overrides {
        let pump = self.pump.map(|p| match p {
            PumpArg::Servo => Pump::Servo {
                channel: self.pump_channel,
                on_pwm: self.on_pwm,
                off_pwm: self.off_pwm,
            },
            PumpArg::Relay => Pump::Relay { relay: self.relay },
            PumpArg::Sprayer => Pump::Sprayer,
            PumpArg::Actuator => Pump::Actuator {
                index: self.actuator_index,
                on_value: self.on_value,
                off_value: self.off_value,
            },
        });
        Overrides {
            autopilot: self.autopilot.map(|a| match a {
                AutopilotArg::Ardupilot => Autopilot::ArduPilot,
                AutopilotArg::Px4 => Autopilot::Px4,
            }),
            altitude: self.altitude,
            speed: self.speed,
            pump,
            finish: self.finish.map(|f| match f {
                FinishArg::Rtl => Finish::Rtl,
                FinishArg::Land => Finish::Land,
            }),
            waypoint_radius: self.waypoint_radius,
            point_accept_radius: self.point_accept_radius,
            max_speed: self.max_speed,
            tank_l: self.tank_l,
            flow_lpm: self.flow_lpm,
            endurance_s: self.endurance_s,
            turnaround_s: self.turnaround_s,
            seed: self.seed,
            safety_margin: self.safety_margin,
            particles: self.particles,
            iterations: self.iterations,
            c1: self.c1,
            c2: self.c2,
            w_max: self.w_max,
            w_min: self.w_min,
            alpha: self.alpha,
            beta: self.beta,
            clusters: self.clusters,
            mode: self.mode.map(|m| match m {
                ModeArg::Full => Mode::Full,
                ModeArg::Paper => Mode::Paper,
            }),
            leg_planner: self.leg_planner.map(|l| match l {
                LegPlannerArg::Visibility => LegPlannerKind::Visibility,
                LegPlannerArg::Grid => LegPlannerKind::Grid,
            }),
            grid_resolution: self.grid_resolution,
            heuristic: self.heuristic.map(|h| match h {
                HeuristicArg::Octile => Heuristic::Octile,
                HeuristicArg::Manhattan => Heuristic::Manhattan,
            }),
            smooth: if self.smooth { Some(true) } else { None },
        }
    }

    fn output_format(&self, path: &Path) -> Result<MissionFormat, Failure> {
        match self.format {
            Some(FormatArg::Waypoints) => Ok(MissionFormat::Waypoints),
            Some(FormatArg::Plan) => Ok(MissionFormat::Plan),
            Some(FormatArg::Geojson) => Ok(MissionFormat::GeoJson),
            None => MissionFormat::from_path(path).ok_or_else(|| {
                bad_input(anyhow!(
                    "{}: unknown mission format (use .waypoints, .plan or .geojson, or --format)",
                    path.display()
                ))
            }),
        }
    }
}

/// Everything one planning run produced, before anything is written.
pub(crate) struct Planned {
    pub(crate) problem: Problem,
    /// The whole job (every sortie's legs one after the other).
    pub(crate) plan: Plan,
    pub(crate) sorties: SortiePlan,
    /// One built mission per sortie.
    pub(crate) built: Vec<BuiltMission>,
    pub(crate) planning_ms: f64,
    /// The scenario as read, for the job file.
    pub(crate) text: String,
    pub(crate) kind: SourceKind,
    /// The coverage of an area job.
    pub(crate) coverage: Option<Coverage>,
    /// An area job's sorties: each one's part of the coverage path.
    pub(crate) area: Option<sortie::AreaSorties>,
    /// An area job's predicted application map (the flown-spray model on
    /// its built missions) and its figures.
    pub(crate) dose: Option<(dose::DoseMap, dose::DoseFigures)>,
    /// An area job over a DEM: its sprayable region's ground (3D surface)
    /// area, hectares (`terrain_cmd`).
    pub(crate) ground_ha: Option<f64>,
}

/// Reads, validates, plans, builds and checks; writes nothing.
pub(crate) fn plan_scenario(
    path: &Path,
    overrides: &Overrides,
    max_items: Option<usize>,
    show_progress: bool,
) -> Result<Planned, Failure> {
    let text = read_text(path).map_err(bad_input)?;
    let kind = SourceKind::from_path(path, &text);
    let problem = scenario::parse(&text, kind, overrides)
        .map_err(|e| bad_input(anyhow!("{}: {e}", path.display())))?;
    plan_problem(path, problem, max_items, show_progress, text, kind)
}

/// Plans, builds and checks a validated problem (`path` names it in
/// messages; `text`/`kind` are what the job file embeds); writes nothing.
pub(crate) fn plan_problem(
    path: &Path,
    problem: Problem,
    max_items: Option<usize>,
    show_progress: bool,
    text: String,
    kind: SourceKind,
) -> Result<Planned, Failure> {
    let bar = if show_progress && std::io::stderr().is_terminal() {
        let bar = indicatif::ProgressBar::new(problem.planner.iterations as u64);
        bar.set_style(
            indicatif::ProgressStyle::with_template("planning {bar:40} {pos}/{len} iterations")
                .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar()),
        );
        Some(bar)
    } else {
        None
    };
    if problem.area.is_some() {
        return plan_area_job(path, problem, max_items, &text, kind);
    }
    let started = Instant::now();
    let result = sortie::plan_sorties(&problem, max_items, &mut |done, total| {
        if let Some(bar) = &bar {
            bar.set_length(total as u64);
            bar.set_position(done as u64);
        }
    });
    let planning_ms = started.elapsed().as_secs_f64() * 1000.0;
    if let Some(bar) = bar {
        bar.finish_and_clear();
    }
    let sorties = result.map_err(|e| plan_failure(path, e))?;
    let mut built = Vec::with_capacity(sorties.sorties.len());
    for s in &sorties.sorties {
        let b = mission::build(&s.problem, &s.plan, max_items).map_err(|e| {
            let err = if sorties.sorties.len() > 1 {
                anyhow!("{}: sortie {}: {e}", path.display(), s.index)
            } else {
                anyhow!("{}: {e}", path.display())
            };
            if e.is_input_error() {
                bad_input(err)
            } else {
                failure(err)
            }
        })?;
        if b.set.mission.len() != s.items {
            return Err(failure(anyhow!(
                "{}: internal error: sortie {} was planned with {} mission items, the mission has {}",
                path.display(),
                s.index,
                s.items,
                b.set.mission.len()
            )));
        }
        built.push(b);
    }
    Ok(Planned {
        dose: None,
        ground_ha: None,
        problem,
        plan: sorties.whole.clone(),
        sorties,
        coverage: None,
        area: None,
        built,
        planning_ms,
        text,
        kind,
    })
}

/// An area job: coverage, then its sorties (one when tank, battery and
/// items allow the whole path).
fn plan_area_job(
    path: &Path,
    problem: Problem,
    max_items: Option<usize>,
    text: &str,
    kind: SourceKind,
) -> Result<Planned, Failure> {
    match plan_area_from(path, problem, max_items, text, kind, 0.0, 1)? {
        AreaRest::Planned(p) => Ok(*p),
        AreaRest::NothingLeft => Err(bad_input(anyhow!(
            "{}: area: nothing to spray (the coverage path has no strip)",
            path.display()
        ))),
    }
}

/// What is left to plan of a job with an area.
pub(crate) enum AreaRest {
    /// The area's sorties from the metre asked (none when the whole strip
    /// is sprayed), then the spray points given, in sorties of their own.
    Planned(Box<Planned>),
    /// The whole coverage path is sprayed and no spray point is given.
    NothingLeft,
}

/// An area job's sorties from `from_m` metres of its strip (0 for `plan`;
/// `resume` passes the last metre sprayed), numbered from `first_index`,
/// then the problem's spray points (for `resume`: the points not done) as
/// spot sorties of their own after them. When the whole strip is sprayed
/// the spots alone are planned (a spot job's sorties, numbered from
/// `first_index`).
pub(crate) fn plan_area_from(
    path: &Path,
    problem: Problem,
    max_items: Option<usize>,
    text: &str,
    kind: SourceKind,
    from_m: f64,
    first_index: usize,
) -> Result<AreaRest, Failure> {
    let started = Instant::now();
    // the area first, on the job without its spots; the spots after it
    let mut area_problem = problem.clone();
    area_problem.spray_points.clear();
    let mut cov = coverage::plan_area(&area_problem).map_err(|e| {
        let err = anyhow!("{}: {e}", path.display());
        if e.is_input_error() {
            bad_input(err)
        } else {
            failure(err)
        }
    })?;
    mission::rate::apply_figures(&area_problem, &mut cov);
    let area = match sortie::plan_area_sorties(&area_problem, &cov, max_items, from_m, first_index)
    {
        Ok(a) => a,
        Err(sortie::AreaSortieError::NothingLeft { .. }) => {
            if problem.spray_points.is_empty() {
                return Ok(AreaRest::NothingLeft);
            }
            // the area is sprayed: the spots left, as a spot job's sorties
            let mut spots = problem;
            spots.area = None;
            let mut planned = plan_problem(path, spots, max_items, false, text.to_string(), kind)?;
            for s in &mut planned.sorties.sorties {
                s.index += first_index - 1;
            }
            return Ok(AreaRest::Planned(Box::new(planned)));
        }
        Err(e) => {
            let err = anyhow!("{}: {e}", path.display());
            return Err(if e.is_input_error() {
                bad_input(err)
            } else {
                failure(err)
            });
        }
    };
    let world = plan::world::World::new(&problem).map_err(|e| plan_failure(path, e.into()))?;
    let plan = Plan {
        order: Vec::new(),
        legs: Vec::new(),
        length_m: area.sorties.iter().map(|s| s.distance_m).sum(),
        fitness: plan::Fitness {
            f_l: 0.0,
            f_c: 0.0,
            f_h: 0.0,
            f: 0.0,
        },
        convergence: Vec::new(),
        grown: world.grown().to_vec(),
        overflown: world.overflown().to_vec(),
    };
    let sorties: Vec<sortie::Sortie> = area
        .sorties
        .iter()
        .map(|a| sortie::Sortie {
            index: a.index,
            points: Vec::new(),
            problem: problem.clone(),
            plan: plan.clone(),
            litres: a.litres,
            distance_m: a.distance_m,
            predicted_s: a.predicted_s,
            items: a.items,
        })
        .collect();
    let mut built: Vec<_> = area.sorties.iter().map(|a| a.built.clone()).collect();
    let mut sorties = sorties;
    let mut job_time_s = area.job_time_s;
    let mut plan = plan;
    if !problem.spray_points.is_empty() {
        let (spot_sorties, spot_built) = spots_after_area(path, &problem, max_items)?;
        // numbered after the area's sorties
        let offset = first_index - 1 + sorties.len();
        job_time_s += problem.vehicle.turnaround_s + spot_sorties.job_time_s;
        plan.order.clone_from(&spot_sorties.whole.order);
        plan.legs.clone_from(&spot_sorties.whole.legs);
        plan.length_m += spot_sorties.whole.length_m;
        plan.fitness = spot_sorties.whole.fitness;
        plan.convergence.clone_from(&spot_sorties.whole.convergence);
        for mut s in spot_sorties.sorties {
            s.index += offset;
            sorties.push(s);
        }
        built.extend(spot_built);
    }
    let planning_ms = started.elapsed().as_secs_f64() * 1000.0;
    let sorties = SortiePlan {
        sorties,
        job_time_s,
        whole: plan.clone(),
        item_limit: area.item_limit,
    };
    let area_built = &built[..area.sorties.len().min(built.len())];
    let dose = dose::predict_job(&area_problem, area_built, cov.spray_speed);
    Ok(AreaRest::Planned(Box::new(Planned {
        dose,
        ground_ha: None,
        problem,
        plan,
        sorties,
        coverage: Some(cov),
        area: Some(area),
        built,
        planning_ms,
        text: text.to_string(),
        kind,
    })))
}

/// The spray points of a job with an area, planned as spot sorties of
/// their own (flown after the area's): the job without its area.
fn spots_after_area(
    path: &Path,
    problem: &Problem,
    max_items: Option<usize>,
) -> Result<(SortiePlan, Vec<BuiltMission>), Failure> {
    let mut spots = problem.clone();
    spots.area = None;
    let mut plan = sortie::plan_sorties(&spots, max_items, &mut |_, _| {})
        .map_err(|e| plan_failure(path, e))?;
    let mut built = Vec::with_capacity(plan.sorties.len());
    for s in &mut plan.sorties {
        let b = mission::build(&s.problem, &s.plan, max_items).map_err(|e| {
            let err = anyhow!("{}: spot sortie {}: {e}", path.display(), s.index);
            if e.is_input_error() {
                bad_input(err)
            } else {
                failure(err)
            }
        })?;
        built.push(b);
    }
    Ok((plan, built))
}

/// The area figures for the report.
fn area_json(c: &Coverage) -> serde_json::Value {
    let f = &c.figures;
    let stretches: Vec<serde_json::Value> = c
        .stretches
        .iter()
        .map(|s| {
            let xy = |p: &sprayplan::scenario::model::Pt| [r3(p.x), r3(p.y)];
            let mut v = json!({
                "kind": s.kind,
                "spray": s.spray,
                "swath": s.swath,
                "start_m": r3(s.start_m),
                "path": s.path.iter().map(xy).collect::<Vec<_>>(),
            });
            // a sprayed stretch is flown from its lead-in to its lead-out
            // (the pump may run from `lead_m` before the start, and runs to
            // the lead-out)
            if s.spray {
                v["lead_in"] = json!(xy(&s.lead_in));
                v["lead_out"] = json!(xy(&s.lead_out));
            }
            v
        })
        .collect();
    json!({
        "bearing_deg": r3(c.bearing_deg),
        "swath_m": c.swath_m,
        "spray_speed": r3(c.spray_speed),
        "lead_m": c.lead_m,
        "cells": c.cells,
        "headland_rings": c.headland_rings,
        "sprayable_ha": r3(f.sprayable_ha),
        "covered_pct": r3(f.covered_pct),
        "overlap_pct": r3(f.overlap_pct),
        "forbidden_m2": r3(f.forbidden_m2),
        "path_m": r3(f.path_m),
        "spray_m": r3(f.spray_m),
        "transit_m": r3(f.transit_m),
        "turns": f.turns,
        "litres": r3(f.litres),
        "spraying_s": r3(f.spray_s),
        "stretches": stretches,
    })
}

/// The predicted dose figures for the report (shares 0..1).
fn dose_json(f: &dose::DoseFigures) -> serde_json::Value {
    json!({
        "model": "flown-spray model: the flight-time model's track of each built mission, the pump output along it",
        "sprayable_m2": r3(f.sprayable_m2),
        "covered_pct": r3(f.covered_pct),
        "dose_within_10pct_share": r3(f.within_10pct_share),
        "dose_over_1_5x_share": r3(f.over_1_5x_share),
        "dose_none_share": r3(f.none_share),
        "forbidden_m2": r3(f.forbidden_m2),
        "rate_ratio_p5_p50_p95": f.ratio_p5_p50_p95.iter().map(|&v| r3(v)).collect::<Vec<_>>(),
    })
}

fn plan_failure(path: &Path, e: SortieError) -> Failure {
    let err = anyhow!("{}: {e}", path.display());
    if e.is_input_error() {
        bad_input(err)
    } else {
        failure(err)
    }
}

fn stop_id(problem: &Problem, stop: Stop) -> String {
    match stop {
        Stop::Home => "home".to_string(),
        Stop::Spray(i) => problem
            .spray_points
            .get(i)
            .map(|p| p.id.clone())
            .unwrap_or_else(|| format!("#{i}")),
    }
}

/// Rounds to millimetres (or 1e-6 for fitness) so reports are stable and readable.
fn r3(v: f64) -> f64 {
    (v * 1000.0).round() / 1000.0
}

/// The file of sortie `index` for `path`: `path` itself when the job has
/// one sortie, else `STEM-sK.EXT` beside it.
pub(crate) fn sortie_path(path: &Path, index: usize, count: usize) -> PathBuf {
    if count <= 1 {
        return path.to_path_buf();
    }
    let stem = path
        .file_stem()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_default();
    let name = match path.extension() {
        Some(ext) => format!("{stem}-s{index}.{}", ext.to_string_lossy()),
        None => format!("{stem}-s{index}"),
    };
    path.with_file_name(name)
}

/// Every vehicle parameter and note of every sortie, each once, in order.
fn job_params_and_notes(p: &Planned) -> (Vec<String>, Vec<String>) {
    let mut params: Vec<String> = Vec::new();
    let mut notes: Vec<String> = Vec::new();
    let many = p.built.len() > 1;
    for (s, b) in p.sorties.sorties.iter().zip(&p.built) {
        for r in &b.params {
            if !params.contains(&r.text) {
                params.push(r.text.clone());
            }
        }
        for n in &b.notes {
            let n = if many {
                format!("sortie {}: {n}", s.index)
            } else {
                n.clone()
            };
            if !notes.contains(&n) {
                notes.push(n);
            }
        }
    }
    (params, notes)
}

fn point_ids(problem: &Problem, points: &[usize]) -> Vec<String> {
    points
        .iter()
        .map(|&i| stop_id(problem, Stop::Spray(i)))
        .collect()
}

/// The files written per sortie, by sortie (index 0 = sortie 1).
type SortieFiles = Vec<Vec<PathBuf>>;

fn report_json(p: &Planned, files: &SortieFiles) -> String {
    let problem = &p.problem;
    let plan = &p.plan;
    let order: Vec<String> = point_ids(problem, &plan.order);
    let route: Vec<[f64; 2]> = plan.route().iter().map(|c| [r3(c.x), r3(c.y)]).collect();
    let legs: Vec<serde_json::Value> = plan
        .legs
        .iter()
        .map(|l| {
            json!({
                "from": stop_id(problem, l.from),
                "to": stop_id(problem, l.to),
                "length_m": r3(l.length_m),
                "detoured": l.detoured,
                "path": l.path.iter().map(|c| [r3(c.x), r3(c.y)]).collect::<Vec<_>>(),
            })
        })
        .collect();
    let (params, notes) = job_params_and_notes(p);
    let sorties: Vec<serde_json::Value> = p
        .sorties
        .sorties
        .iter()
        .enumerate()
        .map(|(k, s)| {
            let mut v = json!({
                "index": s.index,
                "points": point_ids(problem, &s.points),
                "litres": r3(s.litres),
                "distance_m": r3(s.distance_m),
                "predicted_s": r3(s.predicted_s),
                "battery_margin_s": problem.vehicle.endurance_s.map(|e| r3(e - s.predicted_s)),
                "items": s.items,
                "files": files
                    .get(k)
                    .map(|f| f.iter().map(|p| p.display().to_string()).collect::<Vec<_>>())
                    .unwrap_or_default(),
            });
            if let (Some(a), Some(obj)) = (
                p.area.as_ref().and_then(|a| a.sorties.get(k)),
                v.as_object_mut(),
            ) {
                let end = |q: &sortie::PathPos| json!({"swath": q.swath, "along_m": r3(q.along_m)});
                obj.insert("from_m".into(), json!(r3(a.from.path_m)));
                obj.insert("to_m".into(), json!(r3(a.to.path_m)));
                obj.insert("from".into(), end(&a.from));
                obj.insert("to".into(), end(&a.to));
                obj.insert("sprayed_m".into(), json!(r3(a.to_s - a.from_s)));
            }
            v
        })
        .collect();
    let report = json!({
        "name": problem.name,
        "autopilot": problem.vehicle.autopilot,
        "order": order,
        "route": route,
        "length_m": r3(plan.length_m),
        "legs": legs,
        "detoured_legs": plan.legs.iter().filter(|l| l.detoured).count(),
        "fitness": {
            "f_L": r3(plan.fitness.f_l),
            "f_C": r3(plan.fitness.f_c),
            "f_H": r3(plan.fitness.f_h),
            "F": r3(plan.fitness.f),
        },
        "convergence": plan.convergence.iter().map(|&v| r3(v)).collect::<Vec<_>>(),
        "overflown_obstacles": plan.overflown,
        "mission_items": p.built.iter().map(|b| b.set.mission.len()).sum::<usize>(),
        "vehicle_parameters": params,
        "notes": notes,
        "planner": problem.planner,
        "sorties": sorties,
        "job_time_s": r3(p.sorties.job_time_s),
        "planning_ms": r3(p.planning_ms),
    });
    let mut report = report;
    if let (Some(c), Some(obj)) = (&p.coverage, report.as_object_mut()) {
        let mut area = area_json(c);
        if let (Some(g), Some(a)) = (p.ground_ha, area.as_object_mut()) {
            // over a DEM: the sprayable region's ground (3D surface) area
            a.insert("ground_ha".to_string(), json!(r3(g)));
        }
        obj.insert("area".to_string(), area);
        let zones = mission::rate::zone_figures(problem, c);
        if let (false, Some(a)) = (zones.is_empty(), obj.get_mut("area")) {
            a["rate_method"] = json!(mission::rate::method(problem));
            a["rate_zones"] = json!(zones
                .iter()
                .map(|z| {
                    let mut v = json!({
                        "zone": z.zone,
                        "rate_l_ha": z.rate_l_ha,
                        "strip_m": r3(z.strip_m),
                        "ha": r3(z.ha),
                        "litres": r3(z.litres),
                        "speed_m_s": r3(z.speed_m_s),
                    });
                    if let Some(l) = z.level {
                        v["level"] = json!(l);
                    }
                    v
                })
                .collect::<Vec<_>>());
        }
        if let Some((_, f)) = &p.dose {
            obj.insert("dose".to_string(), dose_json(f));
        }
    }
    let mut s = serde_json::to_string_pretty(&report).unwrap_or_default();
    s.push('\n');
    s
}

/// How the job file names a file: relative to the job's folder when it
/// lies there or below, else absolute.
fn job_relative(job_path: &Path, file: &Path) -> String {
    let abs = |p: &Path| std::path::absolute(p).unwrap_or_else(|_| p.to_path_buf());
    let dir = abs(job_path)
        .parent()
        .map(Path::to_path_buf)
        .unwrap_or_default();
    let f = abs(file);
    match f.strip_prefix(&dir) {
        Ok(rel) => rel.display().to_string(),
        Err(_) => f.display().to_string(),
    }
}

/// A path recorded in the job file, as a path from here.
pub(crate) fn resolve_job_path(job_path: &Path, recorded: &str) -> PathBuf {
    let p = Path::new(recorded);
    if p.is_absolute() {
        return p.to_path_buf();
    }
    match job_path.parent() {
        Some(d) if !d.as_os_str().is_empty() => d.join(p),
        _ => p.to_path_buf(),
    }
}

/// The job file of a planning run.
fn job_json(
    p: &Planned,
    job_path: &Path,
    scenario_path: &Path,
    overrides: &Overrides,
    max_items: Option<usize>,
    outputs: &[(PathBuf, String)],
    files: &SortieFiles,
) -> String {
    let problem = &p.problem;
    let sorties = job_sorties(p, job_path, outputs, files);
    let mut points: Vec<job::JobPoint> = Vec::with_capacity(problem.spray_points.len());
    for (i, sp) in problem.spray_points.iter().enumerate() {
        let sortie = p
            .sorties
            .sorties
            .iter()
            .find(|s| s.points.contains(&i))
            .map(|s| s.index)
            .unwrap_or(0);
        points.push(job::JobPoint {
            id: sp.id.clone(),
            state: job::PointState::Planned,
            sortie,
            done_at: None,
        });
    }
    let j = job::Job {
        format: job::FORMAT.to_string(),
        version: job::VERSION,
        name: problem.name.clone(),
        scenario: job::EmbeddedScenario {
            file: scenario_path.display().to_string(),
            kind: p.kind.into(),
            sha256: job::sha256_hex(p.text.as_bytes()),
            text: p.text.clone(),
        },
        settings: job::Settings {
            overrides: overrides.clone(),
            max_items,
        },
        planner: serde_json::to_value(&problem.planner).unwrap_or_default(),
        job_time_s: r3(p.sorties.job_time_s),
        last_uploaded: None,
        sorties,
        points,
        area: job_area(p),
    };
    j.to_json()
}

fn job_pos(p: &sortie::PathPos) -> job::AreaPos {
    job::AreaPos {
        path_m: r3(p.path_m),
        swath: p.swath,
        along_m: r3(p.along_m),
        strip_m: r3(p.strip_m),
    }
}

/// An area job's coverage path, for the job file.
pub(crate) fn job_area(p: &Planned) -> Option<job::JobArea> {
    let c = p.coverage.as_ref()?;
    Some(job::JobArea {
        strip_m: r3(c.figures.spray_m),
        path_m: r3(c.figures.path_m),
        swath_m: c.swath_m,
        sprayable_ha: r3(c.figures.sprayable_ha),
    })
}

/// The job file's record of each sortie of a planning run.
pub(crate) fn job_sorties(
    p: &Planned,
    job_path: &Path,
    outputs: &[(PathBuf, String)],
    files: &SortieFiles,
) -> Vec<job::JobSortie> {
    let problem = &p.problem;
    let hash_of = |path: &PathBuf| {
        outputs
            .iter()
            .find(|(q, _)| q == path)
            .map(|(_, text)| job::sha256_hex(text.as_bytes()))
            .unwrap_or_default()
    };
    p.sorties
        .sorties
        .iter()
        .enumerate()
        .map(|(k, s)| job::JobSortie {
            index: s.index,
            state: job::SortieState::Planned,
            points: point_ids(problem, &s.points),
            litres: r3(s.litres),
            distance_m: r3(s.distance_m),
            predicted_s: r3(s.predicted_s),
            items: s.items,
            files: files
                .get(k)
                .map(|f| {
                    f.iter()
                        .map(|path| job::JobFile {
                            path: job_relative(job_path, path),
                            sha256: hash_of(path),
                        })
                        .collect()
                })
                .unwrap_or_default(),
            flown_s: None,
            area: p
                .area
                .as_ref()
                .and_then(|a| a.sorties.get(k))
                .map(|a| job::AreaInterval {
                    from: job_pos(&a.from),
                    to: job_pos(&a.to),
                    sprayed_to: None,
                }),
        })
        .collect()
}

/// Where a planning run writes (the file flags of `plan` and `resume`).
pub(crate) struct OutputArgs<'a> {
    pub(crate) output: Option<PathBuf>,
    pub(crate) format: Option<MissionFormat>,
    pub(crate) plan_file: Option<&'a Path>,
    pub(crate) geojson: Option<&'a Path>,
    pub(crate) report: Option<&'a Path>,
    pub(crate) svg: Option<&'a Path>,
    pub(crate) convergence: Option<&'a Path>,
    pub(crate) dose_svg: Option<&'a Path>,
    /// Name sortie files `-sK` even when there is one (resume continues a job).
    pub(crate) always_suffix: bool,
    /// The DEM the sorties were lifted over (their `.plan` and GeoJSON carry
    /// its heights).
    pub(crate) dem: Option<&'a sprayplan::terrain::Dem>,
}

/// Renders every output (nothing is written): the texts by path, and the
/// mission files of each sortie.
pub(crate) fn render_outputs(
    planned: &Planned,
    o: &OutputArgs,
) -> Result<(Vec<(PathBuf, String)>, SortieFiles), Failure> {
    let count = planned.sorties.sorties.len();
    let named = if o.always_suffix { count.max(2) } else { count };
    let mut outputs: Vec<(PathBuf, String)> = Vec::new();
    let mut files: SortieFiles = vec![Vec::new(); count];
    if let Some(out) = &o.output {
        let fmt = o.format.unwrap_or(MissionFormat::Waypoints);
        for (k, (s, built)) in planned
            .sorties
            .sorties
            .iter()
            .zip(&planned.built)
            .enumerate()
        {
            let path = sortie_path(out, s.index, named);
            let text = match fmt {
                MissionFormat::Plan => terrain_cmd::plan_text(&s.problem, built, o.dem),
                MissionFormat::GeoJson => {
                    terrain_cmd::geojson_text(&s.problem, &s.plan, built, o.dem)
                }
                MissionFormat::Waypoints => formats::write_mission(&built.set, fmt)
                    .map_err(|e| failure(anyhow!("{}: {e}", path.display())))?,
            };
            if fmt != MissionFormat::GeoJson {
                files[k].push(path.clone());
            }
            outputs.push((path, text));
        }
    }
    if let Some(plan_file) = o.plan_file {
        for (k, (s, built)) in planned
            .sorties
            .sorties
            .iter()
            .zip(&planned.built)
            .enumerate()
        {
            let path = sortie_path(plan_file, s.index, named);
            files[k].push(path.clone());
            outputs.push((path, terrain_cmd::plan_text(&s.problem, built, o.dem)));
        }
    }
    if let Some(geo) = o.geojson {
        for (s, built) in planned.sorties.sorties.iter().zip(&planned.built) {
            outputs.push((
                sortie_path(geo, s.index, named),
                terrain_cmd::geojson_text(&s.problem, &s.plan, built, o.dem),
            ));
        }
    }
    if let Some(path) = o.report {
        outputs.push((path.to_path_buf(), report_json(planned, &files)));
    }
    if let Some(path) = o.svg {
        let text = if let Some(c) = &planned.coverage {
            let parts: Vec<(usize, &Coverage)> = planned
                .area
                .iter()
                .flat_map(|a| a.sorties.iter().map(|s| (s.index, &s.coverage)))
                .collect();
            formats::svg::area_svg(
                &planned.problem,
                &planned.plan,
                c,
                &parts,
                planned.sorties.job_time_s,
            )
        } else if count > 1 {
            let routes: Vec<Vec<_>> = planned
                .sorties
                .sorties
                .iter()
                .map(|s| s.plan.route())
                .collect();
            formats::svg::sorties_svg(&planned.problem, &planned.plan, &routes)
        } else {
            formats::svg::route_svg(&planned.problem, &planned.plan)
        };
        outputs.push((path.to_path_buf(), text));
    }
    if let Some(path) = o.dose_svg {
        let Some((map, f)) = &planned.dose else {
            return Err(bad_input(anyhow!(
                "{}: --dose-svg draws an area job's dose: the scenario has no area (or no vehicle.flow_lpm)",
                path.display()
            )));
        };
        outputs.push((
            path.to_path_buf(),
            formats::dose_svg::dose_svg(&planned.problem, map, f),
        ));
    }
    if let Some(path) = o.convergence {
        let title = format!("{}: best fitness per iteration", planned.problem.name);
        outputs.push((
            path.to_path_buf(),
            formats::svg::convergence_svg(&planned.plan.convergence, &title),
        ));
    }
    Ok((outputs, files))
}

pub fn run(args: PlanArgs) -> CliResult {
    let overrides = args.overrides();
    let mut planned = if args.field.is_some() || super::fields_cmd::is_farm_file(&args.scenario) {
        // A farm file: imported in memory, then planned as its scenario.
        let (text, _) = super::fields_cmd::import_text(
            &args.scenario,
            args.field.as_deref(),
            &args.import,
            &overrides,
        )?;
        let problem = scenario::parse(&text, SourceKind::Json, &overrides).map_err(|e| {
            bad_input(anyhow!(
                "{}: the imported field is not a valid scenario: {e}",
                args.scenario.display()
            ))
        })?;
        plan_problem(
            &args.scenario,
            problem,
            args.max_items,
            !args.quiet,
            text,
            SourceKind::Json,
        )?
    } else {
        plan_scenario(&args.scenario, &overrides, args.max_items, !args.quiet)?
    };
    let dem = super::terrain_cmd::apply(
        &args.scenario,
        &mut planned,
        args.dem.as_deref(),
        args.alt_frame,
        args.max_items,
    )?;

    // Render every output first, so a failure writes nothing.
    let mut mission_out = args.output.clone();
    let mut format = match &args.output {
        Some(out) => Some(args.output_format(out)?),
        None => None,
    };
    if mission_out.is_none() && args.plan_file.is_none() && args.job.is_some() {
        // a job needs its sortie files: beside the job file by default
        mission_out = args.job.as_ref().map(|j| j.with_extension("waypoints"));
        format = Some(MissionFormat::Waypoints);
    }
    let (mut outputs, files) = render_outputs(
        &planned,
        &OutputArgs {
            output: mission_out,
            format,
            plan_file: args.plan_file.as_deref(),
            geojson: args.geojson.as_deref(),
            report: args.report.as_deref(),
            svg: args.svg.as_deref(),
            convergence: args.convergence.as_deref(),
            dose_svg: args.dose_svg.as_deref(),
            always_suffix: false,
            dem: dem.as_ref(),
        },
    )?;
    if let Some(path) = &args.job {
        let text = job_json(
            &planned,
            path,
            &args.scenario,
            &overrides,
            args.max_items,
            &outputs,
            &files,
        );
        outputs.push((path.clone(), text));
    }
    for (path, text) in &outputs {
        write_atomic(path, text.as_bytes()).map_err(failure)?;
    }

    if !args.quiet {
        print_summary(&planned, &outputs);
    }
    Ok(())
}

pub(crate) fn fmt_duration(s: f64) -> String {
    let total = s.round().max(0.0) as u64;
    if total >= 3600 {
        format!("{}h{:02}m{:02}s", total / 3600, total / 60 % 60, total % 60)
    } else {
        format!("{}m{:02}s", total / 60, total % 60)
    }
}

/// A sortie's battery margin for the tables: endurance minus predicted time.
fn battery_margin(problem: &Problem, predicted_s: f64) -> String {
    match problem.vehicle.endurance_s {
        Some(e) => format!("{:.0} s", e - predicted_s),
        None => "-".to_string(),
    }
}

/// The tables' last line: the job time with its turnarounds.
fn job_time_line(p: &Planned) -> String {
    let n = p.sorties.sorties.len();
    if n == 1 {
        format!(
            "job time {}: the flight time of its one sortie",
            fmt_duration(p.sorties.job_time_s)
        )
    } else {
        format!(
            "job time {}: the flight times of {} sorties + {} turnaround{} of {} s",
            fmt_duration(p.sorties.job_time_s),
            n,
            n - 1,
            if n == 2 { "" } else { "s" },
            p.problem.vehicle.turnaround_s
        )
    }
}

/// The sorties as a table (the printed summary and `job`).
pub(crate) fn sortie_table(p: &Planned) -> Vec<String> {
    if let Some(a) = &p.area {
        return area_sortie_table(p, a);
    }
    let problem = &p.problem;
    let mut lines = vec![format!(
        "{:>6}  {:>6}  {:>8}  {:>10}  {:>11}  {:>14}  {:>5}",
        "sortie", "points", "litres", "distance", "flight time", "battery margin", "items"
    )];
    for s in &p.sorties.sorties {
        let margin = battery_margin(problem, s.predicted_s);
        lines.push(format!(
            "{:>6}  {:>6}  {:>8.2}  {:>8.0} m  {:>11}  {:>14}  {:>5}",
            s.index,
            s.points.len(),
            s.litres,
            s.distance_m,
            fmt_duration(s.predicted_s),
            margin,
            s.items
        ));
    }
    lines.push(job_time_line(p));
    lines
}

/// An area job's sorties as a table: each one's stretch of the coverage path.
fn area_sortie_table(p: &Planned, a: &sortie::AreaSorties) -> Vec<String> {
    let problem = &p.problem;
    let mut lines = vec![format!(
        "{:>6}  {:>8}  {:>10}  {:>11}  {:>14}  {:>5}  sprays (coverage path m; stretch:m along)",
        "sortie", "litres", "distance", "flight time", "battery margin", "items"
    )];
    for s in &p.sorties.sorties {
        let margin = battery_margin(problem, s.predicted_s);
        let sprays = match a.sorties.iter().find(|x| x.index == s.index) {
            Some(x) => format!(
                "{:.1}..{:.1} ({}:{:.1} .. {}:{:.1})",
                x.from.path_m,
                x.to.path_m,
                x.from.swath + 1,
                x.from.along_m,
                x.to.swath + 1,
                x.to.along_m
            ),
            None => format!("spray points {}", point_ids(problem, &s.points).join(" ")),
        };
        lines.push(format!(
            "{:>6}  {:>8.2}  {:>8.0} m  {:>11}  {:>14}  {:>5}  {sprays}",
            s.index,
            s.litres,
            s.distance_m,
            fmt_duration(s.predicted_s),
            margin,
            s.items,
        ));
    }
    lines.push(job_time_line(p));
    lines
}

/// Below this covered share `plan` warns: an operator expects a whole field.
const LOW_COVER_PCT: f64 = 99.0;

/// Why an area is covered less than [`LOW_COVER_PCT`], and what to change.
fn low_cover_hint(problem: &Problem, c: &Coverage) -> String {
    let mut s = format!(
        "the swaths cover only {:.2} % of the sprayable area",
        c.figures.covered_pct
    );
    if problem
        .area
        .as_ref()
        .is_some_and(|a| a.headland_passes == 0)
    {
        s.push_str(&format!(
            ": with area.headland_passes 0 no pass sprays along the border; every swath stays {:.2} m from it (half a swath and a safety allowance) and its ends {:.2} m more (the pump's lead, the waypoint radius); set area.headland_passes to 1 or more",
            c.swath_m / 2.0 + coverage::region::SAFETY_M,
            coverage::lead_m(problem)
        ));
    } else {
        s.push_str(": parts narrower than a swath, or beside obstacles and no-spray zones, are left; check the picture (--svg)");
    }
    s
}

fn print_area_summary(p: &Planned, c: &Coverage, outputs: &[(PathBuf, String)]) {
    let f = &c.figures;
    say!(
        "{}: area {:.3} ha sprayable, covered {:.2} %, overlap {:.2} %, sprayed where forbidden {:.2} m², {} mission items ({} ms)",
        p.problem.name,
        f.sprayable_ha,
        f.covered_pct,
        f.overlap_pct,
        f.forbidden_m2,
        p.built.iter().map(|b| b.set.mission.len()).sum::<usize>(),
        p.planning_ms.round()
    );
    if let Some(g) = p.ground_ha {
        say!(
            "ground area over the DEM {g:.3} ha ({:.3} ha on the map, {:+.2} %)",
            f.sprayable_ha,
            100.0 * (g / f.sprayable_ha - 1.0)
        );
    }
    if f.covered_pct < LOW_COVER_PCT {
        say!("warning: {}", low_cover_hint(&p.problem, c));
    }
    say!(
        "swaths at bearing {:.1}°, {} cells, {} headland rings; path {:.1} m (spraying {:.1} m, transit {:.1} m), {} turns",
        c.bearing_deg,
        c.cells,
        c.headland_rings,
        f.path_m,
        f.spray_m,
        f.transit_m,
        f.turns
    );
    say!(
        "spraying speed {:.3} m/s, {:.1} L, spraying time {} (the pump on)",
        c.spray_speed,
        f.litres,
        fmt_duration(f.spray_s)
    );
    for z in mission::rate::zone_figures(&p.problem, c) {
        let level = z
            .level
            .map_or(String::new(), |l| format!(", pump level {l}"));
        say!(
            "rate zone {}: {} L/ha, {:.3} ha, {:.1} L at {:.3} m/s{level}",
            z.zone.as_deref().unwrap_or("(outside every zone)"),
            z.rate_l_ha,
            z.ha,
            z.litres,
            z.speed_m_s
        );
    }
    if let Some((_, d)) = &p.dose {
        say!("dose as flown (flight model): {}", d.line());
    }
    for line in sortie_table(p) {
        say!("{line}");
    }
    if !p.plan.overflown.is_empty() {
        say!(
            "overflown (low) obstacles, not sprayed: {}",
            p.plan.overflown.join(", ")
        );
    }
    print_notes_params_files(p, outputs);
}

fn print_summary(p: &Planned, outputs: &[(PathBuf, String)]) {
    if let Some(c) = &p.coverage {
        return print_area_summary(p, c, outputs);
    }
    let problem = &p.problem;
    let plan = &p.plan;
    let order: Vec<String> = point_ids(problem, &plan.order);
    let items: usize = p.built.iter().map(|b| b.set.mission.len()).sum();
    say!(
        "{}: {} spray points, route {:.1} m, {} detoured legs, {} mission items ({} ms)",
        problem.name,
        plan.order.len(),
        plan.length_m,
        plan.legs.iter().filter(|l| l.detoured).count(),
        items,
        p.planning_ms.round()
    );
    if p.sorties.sorties.len() == 1 {
        say!("order: home {} home", order.join(" "));
    } else {
        for s in &p.sorties.sorties {
            say!(
                "sortie {}: home {} home",
                s.index,
                point_ids(problem, &s.points).join(" ")
            );
        }
    }
    say!(
        "fitness: F = {:.3} (f_L = {:.3}, f_C = {:.3}, f_H = {:.3})",
        plan.fitness.f,
        plan.fitness.f_l,
        plan.fitness.f_c,
        plan.fitness.f_h
    );
    for line in sortie_table(p) {
        say!("{line}");
    }
    if let Some(line) = spot_litres_line(p) {
        say!("{line}");
    }
    if !plan.overflown.is_empty() {
        say!("overflown (low) obstacles: {}", plan.overflown.join(", "));
    }
    print_notes_params_files(p, outputs);
}

/// A spot job's litres per point as flown (the flown-spray model on each
/// sortie's mission), when the flow is known.
fn spot_litres_line(p: &Planned) -> Option<String> {
    p.problem.vehicle.flow_lpm?;
    let mut per: Vec<String> = Vec::new();
    for (s, b) in p.sorties.sorties.iter().zip(&p.built) {
        for (i, l) in dose::spot_litres(&s.problem, b) {
            per.push(format!("{} {l:.3} L", stop_id(&s.problem, Stop::Spray(i))));
        }
    }
    (!per.is_empty()).then(|| {
        format!(
            "litres per point as flown (flight model): {}",
            per.join(", ")
        )
    })
}

/// The summary's last lines: notes, the vehicle parameters relied on, the files written.
fn print_notes_params_files(p: &Planned, outputs: &[(PathBuf, String)]) {
    let (params, notes) = job_params_and_notes(p);
    for note in &notes {
        say!("note: {note}");
    }
    if !params.is_empty() {
        say!("vehicle parameters this mission relies on:");
        for r in &params {
            say!("  {r}");
        }
    }
    for (path, _) in outputs {
        say!("wrote {}", path.display());
    }
}

/// Plans a scenario file and builds its mission (for `upload SCENARIO`):
/// refused when the job needs more than one sortie.
/// The one mission of a scenario, over its DEM (`dem`, else the scenario's
/// `terrain.dem`) when it has one: what `upload SCENARIO` sends and `watch
/// SCENARIO` follows is what `plan` writes.
pub fn mission_from_scenario(path: &Path, dem: Option<&Path>) -> Result<MissionSet, Failure> {
    let mut planned = plan_scenario(path, &Overrides::default(), None, false)?;
    terrain_cmd::apply(path, &mut planned, dem, None, None)?;
    if planned.built.len() != 1 {
        return Err(bad_input(anyhow!(
            "{}: the job needs {} sorties; plan it with `sprayplan plan {} --job JOB.json` and upload each with `sprayplan upload --job JOB.json --connect URL`",
            path.display(),
            planned.built.len(),
            path.display()
        )));
    }
    Ok(planned.built.remove(0).set)
}
