//! `sprayplan plan`: scenario in, route, mission and exports out.

use super::fsio::{read_text, write_atomic};
use super::{bad_input, failure, CliResult, Failure};
use anyhow::anyhow;
use clap::{Args, ValueEnum};
use serde_json::json;
use sprayplan::coverage::{self, Coverage};
use sprayplan::formats::{self, MissionFormat};
use sprayplan::mission::{self, BuiltMission, MissionSet};
use sprayplan::plan::{self, Plan, PlanError, Stop};
use sprayplan::scenario::{self, Overrides, Problem, SourceKind};
use sprayplan::scenario::{Autopilot, Finish, Heuristic, LegPlannerKind, Mode, Pump};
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
    /// Write an SVG of the best fitness per iteration.
    #[arg(long, value_name = "FILE")]
    pub convergence: Option<PathBuf>,
    /// Mission item capacity of the vehicle (default: ArduPilot 700, PX4 500).
    #[arg(long)]
    pub max_items: Option<usize>,
    /// Print nothing but errors.
    #[arg(short, long)]
    pub quiet: bool,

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
    fn overrides(&self) -> Overrides {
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
struct Planned {
    problem: Problem,
    plan: Plan,
    /// The coverage of an area job.
    coverage: Option<Coverage>,
    built: BuiltMission,
    planning_ms: f64,
}

/// Reads, validates, plans, builds and checks; writes nothing.
fn plan_scenario(
    path: &Path,
    overrides: &Overrides,
    max_items: Option<usize>,
    show_progress: bool,
) -> Result<Planned, Failure> {
    let text = read_text(path).map_err(bad_input)?;
    let kind = SourceKind::from_path(path, &text);
    let problem = scenario::parse(&text, kind, overrides)
        .map_err(|e| bad_input(anyhow!("{}: {e}", path.display())))?;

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
        return plan_area_job(path, problem, max_items);
    }
    let started = Instant::now();
    let result = plan::pipeline::plan(&problem, &mut |done, total| {
        if let Some(bar) = &bar {
            bar.set_length(total as u64);
            bar.set_position(done as u64);
        }
    });
    let planning_ms = started.elapsed().as_secs_f64() * 1000.0;
    if let Some(bar) = bar {
        bar.finish_and_clear();
    }
    let plan = result.map_err(|e| plan_failure(path, e))?;
    let built = mission::build(&problem, &plan, max_items).map_err(|e| {
        let err = anyhow!("{}: {e}", path.display());
        if e.is_input_error() {
            bad_input(err)
        } else {
            failure(err)
        }
    })?;
    Ok(Planned {
        problem,
        plan,
        coverage: None,
        built,
        planning_ms,
    })
}

/// An area job: coverage, then its mission (one sortie).
fn plan_area_job(
    path: &Path,
    problem: Problem,
    max_items: Option<usize>,
) -> Result<Planned, Failure> {
    if !problem.spray_points.is_empty() {
        return Err(bad_input(anyhow!(
            "{}: spray_points with an area: spots after the area are not supported yet; plan them as a separate job",
            path.display()
        )));
    }
    let started = Instant::now();
    let cov = coverage::plan_area(&problem).map_err(|e| {
        let err = anyhow!("{}: {e}", path.display());
        if e.is_input_error() {
            bad_input(err)
        } else {
            failure(err)
        }
    })?;
    let planning_ms = started.elapsed().as_secs_f64() * 1000.0;
    let built = mission::area::build_area(&problem, &cov, max_items).map_err(|e| {
        let err = anyhow!("{}: {e}", path.display());
        if e.is_input_error() {
            bad_input(err)
        } else {
            failure(err)
        }
    })?;
    let world = plan::world::World::new(&problem).map_err(|e| plan_failure(path, e))?;
    let plan = Plan {
        order: Vec::new(),
        legs: Vec::new(),
        length_m: cov.figures.path_m,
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
    Ok(Planned {
        problem,
        plan,
        coverage: Some(cov),
        built,
        planning_ms,
    })
}

/// The area figures for the report.
fn area_json(c: &Coverage) -> serde_json::Value {
    let f = &c.figures;
    let stretches: Vec<serde_json::Value> = c
        .stretches
        .iter()
        .map(|s| {
            json!({
                "kind": s.kind,
                "spray": s.spray,
                "swath": s.swath,
                "start_m": r3(s.start_m),
                "path": s.path.iter().map(|p| [r3(p.x), r3(p.y)]).collect::<Vec<_>>(),
            })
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
        "time_s": r3(f.time_s),
        "stretches": stretches,
    })
}

fn plan_failure(path: &Path, e: PlanError) -> Failure {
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

fn report_json(p: &Planned) -> String {
    let problem = &p.problem;
    let plan = &p.plan;
    let order: Vec<String> = plan
        .order
        .iter()
        .map(|&i| stop_id(problem, Stop::Spray(i)))
        .collect();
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
    let params: Vec<&str> = p.built.params.iter().map(|r| r.text.as_str()).collect();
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
        "mission_items": p.built.set.mission.len(),
        "vehicle_parameters": params,
        "notes": p.built.notes,
        "planner": problem.planner,
        "planning_ms": r3(p.planning_ms),
    });
    let mut report = report;
    if let (Some(c), Some(obj)) = (&p.coverage, report.as_object_mut()) {
        obj.insert("area".to_string(), area_json(c));
    }
    let mut s = serde_json::to_string_pretty(&report).unwrap_or_default();
    s.push('\n');
    s
}

pub fn run(args: PlanArgs) -> CliResult {
    let overrides = args.overrides();
    let planned = plan_scenario(&args.scenario, &overrides, args.max_items, !args.quiet)?;

    // Render every output first, so a failure writes nothing.
    let mut outputs: Vec<(PathBuf, String)> = Vec::new();
    if let Some(out) = &args.output {
        let fmt = args.output_format(out)?;
        let text = match fmt {
            MissionFormat::Plan => formats::write_plan_file(&planned.problem, &planned.built),
            MissionFormat::GeoJson => formats::write_geojson(&planned.problem, &planned.plan),
            MissionFormat::Waypoints => formats::write_mission(&planned.built.set, fmt)
                .map_err(|e| failure(anyhow!("{}: {e}", out.display())))?,
        };
        outputs.push((out.clone(), text));
    }
    if let Some(path) = &args.plan_file {
        outputs.push((
            path.clone(),
            formats::write_plan_file(&planned.problem, &planned.built),
        ));
    }
    if let Some(path) = &args.geojson {
        outputs.push((
            path.clone(),
            formats::write_geojson(&planned.problem, &planned.plan),
        ));
    }
    if let Some(path) = &args.report {
        outputs.push((path.clone(), report_json(&planned)));
    }
    if let Some(path) = &args.svg {
        let svg = match &planned.coverage {
            Some(c) => formats::svg::area_svg(&planned.problem, &planned.plan, c),
            None => formats::svg::route_svg(&planned.problem, &planned.plan),
        };
        outputs.push((path.clone(), svg));
    }
    if let Some(path) = &args.convergence {
        let title = format!("{}: best fitness per iteration", planned.problem.name);
        outputs.push((
            path.clone(),
            formats::svg::convergence_svg(&planned.plan.convergence, &title),
        ));
    }
    for (path, text) in &outputs {
        write_atomic(path, text.as_bytes()).map_err(failure)?;
    }

    if !args.quiet {
        print_summary(&planned, &outputs);
    }
    Ok(())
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
        p.built.set.mission.len(),
        p.planning_ms.round()
    );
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
        "spraying speed {:.3} m/s, {:.1} L, predicted time {:.0} s",
        c.spray_speed,
        f.litres,
        f.time_s
    );
    if !p.plan.overflown.is_empty() {
        say!(
            "overflown (low) obstacles, not sprayed: {}",
            p.plan.overflown.join(", ")
        );
    }
    for note in &p.built.notes {
        say!("note: {note}");
    }
    if !p.built.params.is_empty() {
        say!("vehicle parameters this mission relies on:");
        for r in &p.built.params {
            say!("  {}", r.text);
        }
    }
    for (path, _) in outputs {
        say!("wrote {}", path.display());
    }
}

fn print_summary(p: &Planned, outputs: &[(PathBuf, String)]) {
    if let Some(c) = &p.coverage {
        return print_area_summary(p, c, outputs);
    }
    let problem = &p.problem;
    let plan = &p.plan;
    let order: Vec<String> = plan
        .order
        .iter()
        .map(|&i| stop_id(problem, Stop::Spray(i)))
        .collect();
    say!(
        "{}: {} spray points, route {:.1} m, {} detoured legs, {} mission items ({} ms)",
        problem.name,
        plan.order.len(),
        plan.length_m,
        plan.legs.iter().filter(|l| l.detoured).count(),
        p.built.set.mission.len(),
        p.planning_ms.round()
    );
    say!("order: home {} home", order.join(" "));
    say!(
        "fitness: F = {:.3} (f_L = {:.3}, f_C = {:.3}, f_H = {:.3})",
        plan.fitness.f,
        plan.fitness.f_l,
        plan.fitness.f_c,
        plan.fitness.f_h
    );
    if !plan.overflown.is_empty() {
        say!("overflown (low) obstacles: {}", plan.overflown.join(", "));
    }
    for note in &p.built.notes {
        say!("note: {note}");
    }
    if !p.built.params.is_empty() {
        say!("vehicle parameters this mission relies on:");
        for r in &p.built.params {
            say!("  {}", r.text);
        }
    }
    for (path, _) in outputs {
        say!("wrote {}", path.display());
    }
}

/// Plans a scenario file and builds its mission (for `upload SCENARIO`).
pub fn mission_from_scenario(path: &Path) -> Result<MissionSet, Failure> {
    let planned = plan_scenario(path, &Overrides::default(), None, false)?;
    Ok(planned.built.set)
}
