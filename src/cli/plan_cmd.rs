//! `sprayplan plan`: scenario in, route, mission and exports out.

use super::fsio::{read_text, write_atomic};
use super::terrain_cmd;
use super::{bad_input, failure, CliResult, Failure};
use anyhow::anyhow;
use clap::{Args, ValueEnum};
use sprayplan::coverage::Coverage;
use sprayplan::formats::{self, MissionFormat};
use sprayplan::job;
use sprayplan::mission::MissionSet;
use sprayplan::report::{self, ReportError};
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

pub(crate) use sprayplan::report::{AreaRest, Planned};

/// A planning error as the CLI says it: the scenario (or job) file first;
/// exit 2 when the input is at fault.
fn plan_failure(path: &Path, e: ReportError) -> Failure {
    let input = e.is_input_error();
    let err = anyhow!("{}: {e}", path.display());
    if input {
        bad_input(err)
    } else {
        failure(err)
    }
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

/// Plans, builds and checks a validated problem with the core
/// (`report::plan_job`), a progress bar on a terminal and the time it took
/// (`path` names it in messages; `text`/`kind` are what the job file
/// embeds); writes nothing.
pub(crate) fn plan_problem(
    path: &Path,
    problem: Problem,
    max_items: Option<usize>,
    show_progress: bool,
    text: String,
    kind: SourceKind,
) -> Result<Planned, Failure> {
    let bar = if show_progress && problem.area.is_none() && std::io::stderr().is_terminal() {
        let bar = indicatif::ProgressBar::new(problem.planner.iterations as u64);
        bar.set_style(
            indicatif::ProgressStyle::with_template("planning {bar:40} {pos}/{len} iterations")
                .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar()),
        );
        Some(bar)
    } else {
        None
    };
    let started = Instant::now();
    let result = report::plan_job(
        problem,
        max_items,
        &mut |done, total| {
            if let Some(bar) = &bar {
                bar.set_length(total as u64);
                bar.set_position(done as u64);
            }
        },
        text,
        kind,
    );
    let planning_ms = started.elapsed().as_secs_f64() * 1000.0;
    if let Some(bar) = bar {
        bar.finish_and_clear();
    }
    let mut planned = result.map_err(|e| plan_failure(path, e))?;
    planned.planning_ms = planning_ms;
    Ok(planned)
}

/// A job planned again with tighter sortie budgets (`report::replan`: an
/// area job on the coverage path it was planned on, from the same metre
/// and sortie index; a spot job's sorties numbered from the same first
/// index), timed.
pub(crate) fn replan(
    path: &Path,
    planned: &Planned,
    problem: Problem,
    max_items: Option<usize>,
) -> Result<Planned, Failure> {
    let started = Instant::now();
    let mut again =
        report::replan(planned, problem, max_items).map_err(|e| plan_failure(path, e))?;
    again.planning_ms = started.elapsed().as_secs_f64() * 1000.0;
    Ok(again)
}

/// An area job's sorties from `from_m` metres of its strip, numbered from
/// `first_index`, then its spray points (`report::plan_area_from`), timed.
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
    let mut rest = report::plan_area_from(problem, max_items, text, kind, from_m, first_index)
        .map_err(|e| plan_failure(path, e))?;
    if let AreaRest::Planned(p) = &mut rest {
        p.planning_ms = started.elapsed().as_secs_f64() * 1000.0;
    }
    Ok(rest)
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

/// The files written per sortie, by sortie (index 0 = sortie 1).
pub(crate) type SortieFiles = Vec<Vec<PathBuf>>;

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

/// The job file's record of each sortie's files: named as the job file
/// names them, with the SHA-256 of the text written.
pub(crate) fn job_files(
    job_path: &Path,
    outputs: &[(PathBuf, String)],
    files: &SortieFiles,
) -> Vec<Vec<job::JobFile>> {
    let hash_of = |path: &PathBuf| {
        outputs
            .iter()
            .find(|(q, _)| q == path)
            .map(|(_, text)| job::sha256_hex(text.as_bytes()))
            .unwrap_or_default()
    };
    files
        .iter()
        .map(|f| {
            f.iter()
                .map(|path| job::JobFile {
                    path: job_relative(job_path, path),
                    sha256: hash_of(path),
                })
                .collect()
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
        let names: Vec<Vec<String>> = files
            .iter()
            .map(|f| f.iter().map(|p| p.display().to_string()).collect())
            .collect();
        outputs.push((
            path.to_path_buf(),
            report::json::report_text(planned, &names),
        ));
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
    let dem = terrain_cmd::apply(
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
        let job = report::json::job_file(
            &planned,
            &args.scenario.display().to_string(),
            &overrides,
            args.max_items,
            &job_files(path, &outputs, &files),
        );
        outputs.push((path.clone(), job.to_json()));
    }
    for (path, text) in &outputs {
        write_atomic(path, text.as_bytes()).map_err(failure)?;
    }

    if !args.quiet {
        print_summary(&planned, &outputs);
    }
    Ok(())
}

/// `plan`'s summary: the report's lines, then the files written.
fn print_summary(p: &Planned, outputs: &[(PathBuf, String)]) {
    for line in report::summary_lines(p) {
        say!("{line}");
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
