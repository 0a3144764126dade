//! `sprayplan job` (the operation at a glance) and `sprayplan resume` (what
//! is done, from the job and the vehicle; the rest planned again as new
//! sorties). The job's rules live in `sprayplan::job`, the done/cut-short
//! rule in `link::follow::point_states`; this file reads, asks, prints and
//! writes.

use super::fsio::{read_text, write_atomic};
use super::link_cmds::{link_failure, options, runtime, LinkArgs};
use super::plan_cmd::{self, OutputArgs};
use super::terrain_cmd::{self, AltFrameArg};
use super::{bad_input, failure, CliResult, Failure};
use anyhow::anyhow;
use clap::Args;
use sprayplan::formats::MissionFormat;
use sprayplan::job::{Job, PointState, SortieState};
use sprayplan::link::driver::Link;
use sprayplan::link::engine::Operation;
use sprayplan::link::follow::{self, FollowMission};
use sprayplan::link::{items, terrain, verify};
use sprayplan::mission::MissionType;
use sprayplan::report;
use std::path::{Path, PathBuf};

#[derive(Args, Debug)]
pub struct JobArgs {
    /// The job file (written by `plan --job`).
    pub job: PathBuf,
    /// Print the job as JSON.
    #[arg(long)]
    pub json: bool,
}

#[derive(Args, Debug)]
pub struct ResumeArgs {
    /// The job file (written by `plan --job`).
    pub job: PathBuf,
    /// Also ask the vehicle: the mission it holds (compared with the job's
    /// sortie) and its current item.
    #[arg(long, value_name = "URL")]
    pub connect: Option<String>,
    /// The interrupted sortie (default: the sortie last uploaded).
    #[arg(long, value_name = "K")]
    pub sortie: Option<usize>,
    /// Upload the first new sortie and verify it (needs --connect).
    #[arg(long, requires = "connect")]
    pub upload: bool,
    /// Base name of the new sortie files (.waypoints, .plan or .geojson);
    /// default: the job's own naming, beside the job file.
    #[arg(short = 'o', long = "output")]
    pub output: Option<PathBuf>,
    /// Also write QGroundControl .plan files of the new sorties.
    #[arg(long = "plan", value_name = "FILE")]
    pub plan_file: Option<PathBuf>,
    /// Also write GeoJSON of the new sorties.
    #[arg(long, value_name = "FILE")]
    pub geojson: Option<PathBuf>,
    /// Write the `plan` report of the new sorties.
    #[arg(long, value_name = "FILE")]
    pub report: Option<PathBuf>,
    /// Longest wait for the vehicle's heartbeat, seconds.
    #[arg(long, value_name = "S", default_value_t = 5.0)]
    pub heartbeat_timeout: f64,
    /// DEM (GeoTIFF or SRTM .hgt) the new sorties are lifted over, as `plan
    /// --dem` does (wins over the scenario's terrain.dem, which is beside the
    /// scenario file the job was planned from).
    #[arg(long, value_name = "FILE")]
    pub dem: Option<PathBuf>,
    /// Altitude frame of the new sorties over the DEM (default: the
    /// scenario's terrain.frame, else the frame of the job's sortie files).
    #[arg(long, value_enum)]
    pub alt_frame: Option<AltFrameArg>,
    /// Print nothing but errors.
    #[arg(short, long)]
    pub quiet: bool,
}

/// How the job's own sortie files hold their heights: over a DEM in the
/// terrain frame or AMSL, or None (relative to home, or no file to read).
fn job_frame(job_path: &Path, job: &Job) -> Option<AltFrameArg> {
    let f = job.sorties.iter().flat_map(|s| s.files.iter()).next()?;
    let path = plan_cmd::resolve_job_path(job_path, &f.path);
    let text = read_text(&path).ok()?;
    let set = sprayplan::formats::read_mission(&text, MissionFormat::from_path(&path)?).ok()?;
    let navs: Vec<u8> = set
        .mission
        .iter()
        .skip(1)
        .filter(|it| sprayplan::mission::check::is_nav(it.command) && (it.x != 0 || it.y != 0))
        .map(|it| it.frame)
        .collect();
    if navs.iter().any(|f| matches!(f, 10 | 11)) {
        Some(AltFrameArg::Terrain)
    } else if navs.iter().any(|f| matches!(f, 0 | 5)) {
        Some(AltFrameArg::Amsl)
    } else {
        None
    }
}

/// Lifts the sorties `resume` planned over the DEM as `plan` does: `--dem`,
/// else the scenario's `terrain.dem`; refused when the job's sorties were
/// lifted over a DEM and none is given now (the new sorties would hold
/// their heights above home, not above the ground).
fn lift_resumed(
    args: &ResumeArgs,
    job: &Job,
    planned: &mut plan_cmd::Planned,
) -> Result<Option<sprayplan::terrain::Dem>, Failure> {
    let scenario = PathBuf::from(&job.scenario.file);
    let own = job_frame(&args.job, job);
    let frame = args.alt_frame.or(match planned.problem.terrain.frame {
        Some(_) => None,
        None => own,
    });
    let has_dem = args.dem.is_some() || planned.problem.terrain.dem.is_some();
    if let (Some(f), false) = (own, has_dem) {
        return Err(bad_input(anyhow!(
            "{}: the job's sorties are {} over a DEM (planned with --dem); give resume --dem FILE so the new sorties hold the spray height over the ground too",
            args.job.display(),
            match f {
                AltFrameArg::Terrain => "in the terrain frame",
                AltFrameArg::Amsl => "AMSL",
            }
        )));
    }
    terrain_cmd::apply(
        &scenario,
        planned,
        args.dem.as_deref(),
        frame,
        job.settings.max_items,
    )
}

fn read_job(path: &Path) -> Result<Job, Failure> {
    let text = read_text(path).map_err(bad_input)?;
    Job::from_json(&text).map_err(|e| bad_input(anyhow!("{}: {e}", path.display())))
}

/// `sprayplan job JOB.json`.
pub fn show(args: JobArgs) -> CliResult {
    let job = read_job(&args.job)?;
    if args.json {
        say!("{}", job.to_json().trim_end());
        return Ok(());
    }
    let problem = job
        .problem()
        .map_err(|e| bad_input(anyhow!("{}: {e}", args.job.display())))?;
    for line in report::job_view::lines(&job, &problem) {
        say!("{line}");
    }
    Ok(())
}

/// The job's naming of sortie files: `DIR/STEM.EXT` from its first sortie
/// file (`m-s1.waypoints` -> `m.waypoints`), else beside the job file.
fn default_base(job_path: &Path, job: &Job) -> PathBuf {
    let first = job.sorties.iter().flat_map(|s| s.files.iter()).next();
    match first {
        Some(f) => {
            let p = plan_cmd::resolve_job_path(job_path, &f.path);
            let stem = p
                .file_stem()
                .map(|s| s.to_string_lossy().into_owned())
                .unwrap_or_default();
            let stem = match stem.rfind("-s") {
                Some(i)
                    if stem[i + 2..].chars().all(|c| c.is_ascii_digit()) && i + 2 < stem.len() =>
                {
                    stem[..i].to_string()
                }
                _ => stem,
            };
            let ext = p
                .extension()
                .map(|e| e.to_string_lossy().into_owned())
                .unwrap_or_else(|| "waypoints".to_string());
            p.with_file_name(format!("{stem}.{ext}"))
        }
        None => job_path.with_extension("waypoints"),
    }
}

/// What the vehicle says: points done and cut short of sortie `index` (by
/// its current item), after checking it holds that sortie's mission.
async fn vehicle_states(
    link: &mut Link,
    job_path: &Path,
    index: usize,
    file: &Path,
    ids: &[String],
) -> Result<(Vec<String>, Vec<String>), Failure> {
    let (held, current) = vehicle_current(link, job_path, index, file).await?;
    let m = FollowMission::from_items(&held, Some(ids))
        .map_err(|e| failure(anyhow!("{}: sortie {index}: {e}", job_path.display())))?;
    let states = follow::point_states(&m, current);
    let mut done = Vec::new();
    let mut cut = Vec::new();
    for (p, s) in m.points.iter().zip(states) {
        match s {
            follow::PointState::Done => done.push(p.id.clone()),
            follow::PointState::CutShort => cut.push(p.id.clone()),
            follow::PointState::NotDone => {}
        }
    }
    Ok((done, cut))
}

/// `sprayplan resume JOB.json`.
pub fn resume(args: ResumeArgs) -> CliResult {
    let mut job = read_job(&args.job)?;
    let index = args.sortie.or(job.last_uploaded);
    let link_args = args.connect.as_ref().map(|url| LinkArgs {
        connect: url.clone(),
        target_system: None,
        mavlink1: false,
        timeout_ms: 250,
        retries: 20,
        heartbeat_timeout: args.heartbeat_timeout,
        quiet: true,
        json: false,
        tlog: None,
    });
    let rt = runtime()?;
    let mut link: Option<Link> = None;
    if let Some(la) = &link_args {
        let Some(k) = index else {
            return Err(bad_input(anyhow!(
                "{}: no sortie was uploaded from this job; give --sortie K",
                args.job.display()
            )));
        };
        let (_, k, file) = super::link_cmds::job_sortie_for(&args.job, Some(k))?;
        let ids = job.sortie(k).map(|s| s.points.clone()).unwrap_or_default();
        let opts = options(la)?;
        if job.sortie(k).is_some_and(|s| s.area.is_some()) {
            // an area sortie: how far it sprayed, by the vehicle's current item
            let (l, current) = rt.block_on(async {
                let mut l = Link::connect(opts).await.map_err(link_failure)?;
                let current = vehicle_current(&mut l, &args.job, k, &file).await?;
                Ok::<_, Failure>((l, current))
            })?;
            area_from_vehicle(&args.job, &mut job, k, &file, current)?;
            return resume_area(&args, job, Some(k), Some(l), &rt);
        }
        let (l, done, cut) = rt.block_on(async {
            let mut l = Link::connect(opts).await.map_err(link_failure)?;
            let (done, cut) = vehicle_states(&mut l, &args.job, k, &file, &ids).await?;
            Ok::<_, Failure>((l, done, cut))
        })?;
        link = Some(l);
        let at = format!(
            "{} (from the vehicle's current item)",
            humantime::format_rfc3339_seconds(std::time::SystemTime::now())
        );
        for id in &done {
            job.mark_done(id, &at);
        }
        if !args.quiet {
            for id in &cut {
                if !job
                    .points
                    .iter()
                    .any(|p| &p.id == id && p.state == PointState::Done)
                {
                    eprintln!("point {id}: its dwell was cut short; it is not done and is sprayed again in full");
                }
            }
        }
    }
    if job.area.is_some() {
        return resume_area(&args, job, index, link, &rt);
    }
    let left = job.points_left();
    if left.is_empty() {
        if let Some(k) = index {
            job.end_sortie(k, None);
        }
        write_atomic(&args.job, job.to_json().as_bytes()).map_err(failure)?;
        if !args.quiet {
            say!(
                "{}: every point is done; nothing to plan",
                args.job.display()
            );
        }
        return Ok(());
    }

    // plan the points not done, with the job's scenario, settings and seed
    let mut problem = job
        .problem()
        .map_err(|e| bad_input(anyhow!("{}: {e}", args.job.display())))?;
    problem.spray_points.retain(|p| left.contains(&p.id));
    let mut planned = plan_cmd::plan_problem(
        &args.job,
        problem,
        job.settings.max_items,
        false,
        job.scenario.text.clone(),
        job.scenario.kind.into(),
    )?;
    let first_new = job.next_index();
    planned.number_from(first_new);
    let dem = lift_resumed(&args, &job, &mut planned)?;
    let outputs = write_replanned(&args, &mut job, &planned, index, dem.as_ref())?;
    if !args.quiet {
        say!(
            "{}: {} points left, planned into sorties {}..={}",
            args.job.display(),
            left.len(),
            first_new,
            first_new + planned.sorties.sorties.len() - 1
        );
        say_replanned(&planned, &outputs);
    }
    if args.upload {
        if let Some(l) = link.take() {
            upload_first_new(&args, l, &rt, first_new, dem.as_ref())?;
        }
    }
    Ok(())
}

/// Writes the sorties `resume` re-planned (`FILE-sK` files, and the report
/// when asked) and the job with them appended, the interrupted sortie
/// `index` ended; returns what was written.
fn write_replanned(
    args: &ResumeArgs,
    job: &mut Job,
    planned: &plan_cmd::Planned,
    index: Option<usize>,
    dem: Option<&sprayplan::terrain::Dem>,
) -> Result<Vec<(PathBuf, String)>, Failure> {
    let base = args
        .output
        .clone()
        .unwrap_or_else(|| default_base(&args.job, job));
    let format = MissionFormat::from_path(&base).ok_or_else(|| {
        bad_input(anyhow!(
            "{}: unknown mission format (use .waypoints, .plan or .geojson)",
            base.display()
        ))
    })?;
    let (mut outputs, files) = plan_cmd::render_outputs(
        planned,
        &OutputArgs {
            output: Some(base),
            format: Some(format),
            plan_file: args.plan_file.as_deref(),
            geojson: args.geojson.as_deref(),
            report: args.report.as_deref(),
            svg: None,
            convergence: None,
            dose_svg: None,
            always_suffix: true,
            dem,
        },
    )?;
    let new = report::json::job_sorties(planned, &plan_cmd::job_files(&args.job, &outputs, &files));
    let interrupted = index.filter(|k| {
        job.sortie(*k)
            .map(|s| s.state != SortieState::Flown)
            .unwrap_or(false)
    });
    job.append_replanned(interrupted, new);
    job.job_time_s = planned.sorties.job_time_s;
    outputs.push((args.job.clone(), job.to_json()));
    for (path, text) in &outputs {
        write_atomic(path, text.as_bytes()).map_err(failure)?;
    }
    Ok(outputs)
}

/// The re-planned sorties' table and the files written.
fn say_replanned(planned: &plan_cmd::Planned, outputs: &[(PathBuf, String)]) {
    for line in report::SortieTable::of(planned).lines() {
        say!("{line}");
    }
    for (path, _) in outputs {
        say!("wrote {}", path.display());
    }
}

/// Uploads sortie `first_new` of the job just written and verifies it; a
/// terrain-frame sortie then gets its ground from the DEM it was lifted
/// over (the vehicle's `TERRAIN_REQUEST`s answered until it holds every
/// item's ground), as `upload --dem` does.
fn upload_first_new(
    args: &ResumeArgs,
    mut l: Link,
    rt: &tokio::runtime::Runtime,
    first_new: usize,
    dem: Option<&sprayplan::terrain::Dem>,
) -> Result<(), Failure> {
    {
        {
            let (j, k, file) = super::link_cmds::job_sortie_for(&args.job, Some(first_new))?;
            let set = super::files_cmd::read_mission_file(&file)?;
            let flavour = l.vehicle.flavour;
            let wire = items::to_wire(flavour, MissionType::Mission, &set.mission);
            rt.block_on(async {
                l.run(
                    Operation::Upload(MissionType::Mission, wire.clone()),
                    &mut |_, _| {},
                )
                .await
                .map_err(link_failure)?;
                let down = l
                    .run(Operation::Download(MissionType::Mission), &mut |_, _| {})
                    .await
                    .map_err(link_failure)?;
                verify::compare(flavour, MissionType::Mission, &wire, &down.items)
                    .map_err(failure)?;
                if let Some(dem) = dem.filter(|_| terrain::uses_terrain_frame(&set.mission)) {
                    super::link_cmds::load_terrain(&mut l, dem, &set.mission, args.quiet, false)
                        .await?;
                }
                Ok::<_, Failure>(())
            })?;
            let mut j = j;
            j.last_uploaded = Some(k);
            write_atomic(&args.job, j.to_json().as_bytes()).map_err(failure)?;
            if !args.quiet {
                say!("sortie {k} uploaded and verified");
            }
        }
    }
    Ok(())
}

/// The vehicle's current item, after checking it holds sortie `index`'s mission.
async fn vehicle_current(
    link: &mut Link,
    job_path: &Path,
    index: usize,
    file: &Path,
) -> Result<(Vec<sprayplan::mission::MissionItem>, u16), Failure> {
    let set = super::files_cmd::read_mission_file(file)?;
    let flavour = link.vehicle.flavour;
    let sent = items::to_wire(flavour, MissionType::Mission, &set.mission);
    let held = link
        .run(Operation::Download(MissionType::Mission), &mut |_, _| {})
        .await
        .map_err(link_failure)?
        .items;
    if let Err(e) = verify::compare(flavour, MissionType::Mission, &sent, &held) {
        return Err(failure(anyhow!(
            "{}: the vehicle holds another mission than sortie {index} ({e}); nothing changed",
            job_path.display()
        )));
    }
    let current = link
        .mission_current()
        .await
        .map_err(link_failure)?
        .ok_or_else(|| {
            failure(anyhow!(
                "{}: the vehicle did not say its current mission item (MISSION_CURRENT); nothing changed",
                job_path.display()
            ))
        })?;
    Ok((held, current))
}

/// What the vehicle's current item says an area sortie sprayed: every
/// stretch whose pump OFF is behind it, and on the stretch it is on, the
/// strip up to the waypoint it last reached (the position is not asked:
/// that part is `watch`'s). Kept when it is further than what `watch` recorded.
fn area_from_vehicle(
    job_path: &Path,
    job: &mut Job,
    index: usize,
    file: &Path,
    (held, current): (Vec<sprayplan::mission::MissionItem>, u16),
) -> Result<(), Failure> {
    let _ = file;
    let Some(a) = job.sortie(index).and_then(|s| s.area) else {
        return Ok(());
    };
    let problem = job
        .problem()
        .map_err(|e| bad_input(anyhow!("{}: {e}", job_path.display())))?;
    let cov = sprayplan::coverage::plan_area(&problem)
        .map_err(|e| bad_input(anyhow!("{}: {e}", job_path.display())))?;
    let m = FollowMission::from_items(&held, None)
        .map_err(|e| failure(anyhow!("{}: sortie {index}: {e}", job_path.display())))?
        .with_strip_ends(
            &sprayplan::link::follow::planned_ends(
                &cov,
                &sprayplan::geodesy::LocalFrame::new(problem.origin),
            ),
            cov.lead_m,
        );
    let rel = m
        .spans
        .iter()
        .filter_map(|s| {
            if s.off_seq < current {
                Some(s.start_m + s.len_m)
            } else {
                s.sprayed_m(current, None)
            }
        })
        .fold(None, |a: Option<f64>, b| Some(a.map_or(b, |a| a.max(b))));
    let Some(rel) = rel else {
        return Ok(());
    };
    let to = super::watch_cmd::area_pos(&a, &cov, m.strip_m(), rel);
    job.record_area_sprayed(index, to);
    Ok(())
}

/// "sortie K" or "sorties A..=B".
fn sortie_range(a: usize, b: usize) -> String {
    if a == b {
        format!("sortie {a}")
    } else {
        format!("sorties {a}..={b}")
    }
}

/// `resume` of a job with an area: the coverage path from the last metre
/// sprayed, cut into new sorties after the job's last, then every spray
/// point not done in spot sorties of their own (only those once the whole
/// path is sprayed); sorties not flown superseded.
fn resume_area(
    args: &ResumeArgs,
    mut job: Job,
    index: Option<usize>,
    link: Option<Link>,
    rt: &tokio::runtime::Runtime,
) -> CliResult {
    if let Some(k) = index {
        if job
            .sortie(k)
            .is_some_and(|s| s.state == SortieState::Planned)
        {
            job.end_sortie(k, None);
        }
    }
    let progress = job.area_progress();
    let from_m = job.area_resume_m();
    // the points not done (recorded by `watch --job`, or by the vehicle above)
    let left = job.points_left();
    let mut problem = job
        .problem()
        .map_err(|e| bad_input(anyhow!("{}: {e}", args.job.display())))?;
    problem.spray_points.retain(|p| left.contains(&p.id));
    let first_new = job.next_index();
    let mut planned = match plan_cmd::plan_area_from(
        &args.job,
        problem,
        job.settings.max_items,
        &job.scenario.text.clone(),
        job.scenario.kind.into(),
        from_m,
        first_new,
    )? {
        plan_cmd::AreaRest::Planned(p) => *p,
        plan_cmd::AreaRest::NothingLeft => {
            write_atomic(&args.job, job.to_json().as_bytes()).map_err(failure)?;
            if !args.quiet {
                say!(
                    "{}: the whole coverage path is sprayed{}; nothing to plan",
                    args.job.display(),
                    if job.points.is_empty() {
                        ""
                    } else {
                        " and every point is done"
                    }
                );
            }
            return Ok(());
        }
    };
    let dem = lift_resumed(args, &job, &mut planned)?;
    let outputs = write_replanned(args, &mut job, &planned, index, dem.as_ref())?;
    if !args.quiet {
        let area_n = planned.area.as_ref().map_or(0, |a| a.sorties.len());
        let n = planned.sorties.sorties.len();
        if area_n > 0 {
            say!(
                "{}: area sprayed to {:.1} m of the coverage path ({:.0} of {:.0} m of strip); the rest planned into {}",
                args.job.display(),
                progress.and_then(|p| p.last).map_or(0.0, |l| l.path_m),
                progress.map_or(0.0, |p| p.sprayed_m),
                progress.map_or(0.0, |p| p.total_m),
                sortie_range(first_new, first_new + area_n - 1)
            );
        } else {
            say!("{}: the whole coverage path is sprayed", args.job.display());
        }
        if n > area_n {
            say!(
                "{}: {} points left, planned into {}",
                args.job.display(),
                left.len(),
                sortie_range(first_new + area_n, first_new + n - 1)
            );
        }
        say_replanned(&planned, &outputs);
    }
    if args.upload {
        if let Some(l) = link {
            upload_first_new(args, l, rt, first_new, dem.as_ref())?;
        }
    }
    Ok(())
}
