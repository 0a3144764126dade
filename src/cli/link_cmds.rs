//! `sprayplan upload | download | clear`: build the transfers, run them with
//! the tokio driver, print progress and the summary.

use super::{bad_input, failure, fsio, CliResult, Failure};
use anyhow::anyhow;
use clap::Args;
use sprayplan::formats::{waypoints::is_fence_file, write_mission_noted, MissionFormat};
use sprayplan::link::driver::{Link, LinkError, LinkOptions, PositionSource};
use sprayplan::link::engine::{Flavour, Operation, Summary, Timing, TransferError};
use sprayplan::link::{items, terrain, verify};
use sprayplan::mission::{required_params_for_items, MissionItem, MissionSet, MissionType};
use sprayplan::scenario::model::Autopilot;
use sprayplan::terrain::Dem;
use std::io::IsTerminal;
use std::path::{Path, PathBuf};
use std::time::Duration;

/// How to reach the vehicle (shared by the three commands).
#[derive(Args, Debug)]
pub struct LinkArgs {
    /// MAVLink URL: udpin:127.0.0.1:14550, udpout:HOST:PORT, tcpin:, tcpout:HOST:PORT, serial:PORT:BAUD.
    #[arg(long, value_name = "URL")]
    pub connect: String,
    /// System id of the vehicle, when several answer.
    #[arg(long, value_name = "N")]
    pub target_system: Option<u8>,
    /// Speak MAVLink 1 (otherwise 2, or 1 when the vehicle's heartbeat is MAVLink 1).
    #[arg(long)]
    pub mavlink1: bool,
    /// Longest wait before re-sending a message, milliseconds.
    #[arg(long, value_name = "MS", default_value_t = 250)]
    pub timeout_ms: u64,
    /// Re-sends without an answer before giving up (the transfer gives up after timeout × retries without progress).
    #[arg(long, value_name = "N", default_value_t = 20)]
    pub retries: u32,
    /// Longest wait for the vehicle's heartbeat, seconds.
    #[arg(long, value_name = "S", default_value_t = 5.0)]
    pub heartbeat_timeout: f64,
    /// Print nothing but errors.
    #[arg(long)]
    pub quiet: bool,
    /// Print a JSON summary on stdout.
    #[arg(long)]
    pub json: bool,
    /// Record every message both ways as a telemetry log (.tlog, pymavlink's format).
    #[arg(long, value_name = "FILE")]
    pub tlog: Option<PathBuf>,
}

#[derive(Args, Debug)]
pub struct UploadArgs {
    /// Mission file (.waypoints, .plan) or a scenario (planned first); not with --job.
    #[arg(required_unless_present = "job", conflicts_with = "job")]
    pub file: Option<PathBuf>,
    /// Upload a sortie of this job file (written by `plan --job`) and record it there.
    #[arg(long, value_name = "JOB.json")]
    pub job: Option<PathBuf>,
    /// The sortie to upload (default: the first one still planned).
    #[arg(long, value_name = "K", requires = "job")]
    pub sortie: Option<usize>,
    #[command(flatten)]
    pub link: LinkArgs,
    /// Skip the read-back (success then rests on the vehicle's ack alone).
    #[arg(long)]
    pub no_verify: bool,
    /// Upload even when the file was made for the other autopilot.
    #[arg(long)]
    pub force: bool,
    /// Read the parameters the pump method relies on and refuse if one is wrong.
    #[arg(long)]
    pub check_params: bool,
    /// Types to upload: mission,fence,rally.
    #[arg(long, value_name = "LIST", default_value = "mission,fence,rally")]
    pub types: String,
    /// DEM (GeoTIFF or SRTM .hgt): after a terrain-frame mission is uploaded,
    /// ArduPilot's terrain requests are answered from it until the vehicle
    /// holds the ground under every item.
    #[arg(long, value_name = "FILE")]
    pub dem: Option<PathBuf>,
    /// The TERRAIN_SPACING (metres) a terrain-frame mission was planned
    /// over (the scenario's terrain.spacing_m): a vehicle with another one
    /// is refused before anything is sent.
    #[arg(long, value_name = "M")]
    pub terrain_spacing: Option<u16>,
}

#[derive(Args, Debug)]
pub struct DownloadArgs {
    #[command(flatten)]
    pub link: LinkArgs,
    /// Output file (.waypoints or .plan).
    #[arg(short = 'o', long = "output", value_name = "FILE")]
    pub output: PathBuf,
    /// Types to download: mission,fence,rally (a .waypoints file holds only the mission).
    #[arg(long, value_name = "LIST")]
    pub types: Option<String>,
}

#[derive(Args, Debug)]
pub struct ClearArgs {
    #[command(flatten)]
    pub link: LinkArgs,
    /// What to clear: mission, fence, rally or all.
    #[arg(long = "type", value_name = "TYPE", default_value = "all")]
    pub kind: String,
}

fn parse_types(list: &str) -> Result<Vec<MissionType>, Failure> {
    let mut out = Vec::new();
    for word in list.split(',').map(str::trim).filter(|w| !w.is_empty()) {
        let t = match word {
            "mission" => MissionType::Mission,
            "fence" => MissionType::Fence,
            "rally" => MissionType::Rally,
            "all" => {
                out.extend([MissionType::Mission, MissionType::Fence, MissionType::Rally]);
                continue;
            }
            other => {
                return Err(bad_input(anyhow!(
                    "--types: unknown type `{other}` (mission, fence, rally)"
                )))
            }
        };
        if !out.contains(&t) {
            out.push(t);
        }
    }
    if out.is_empty() {
        return Err(bad_input(anyhow!("--types: no type given")));
    }
    Ok(out)
}

pub(crate) fn options(a: &LinkArgs) -> Result<LinkOptions, Failure> {
    if !(a.heartbeat_timeout.is_finite()
        && a.heartbeat_timeout > 0.0
        && a.heartbeat_timeout < 3600.0)
    {
        return Err(bad_input(anyhow!(
            "--heartbeat-timeout: {} is not a number of seconds between 0 and 3600",
            a.heartbeat_timeout
        )));
    }
    if a.timeout_ms == 0 || a.timeout_ms > 60_000 {
        return Err(bad_input(anyhow!(
            "--timeout-ms: {} is not between 1 and 60000",
            a.timeout_ms
        )));
    }
    if a.retries == 0 {
        return Err(bad_input(anyhow!("--retries: must be at least 1")));
    }
    Ok(LinkOptions {
        url: a.connect.clone(),
        target_system: a.target_system,
        mavlink1: a.mavlink1,
        heartbeat_timeout: Duration::from_secs_f64(a.heartbeat_timeout),
        timing: Timing {
            timeout: Duration::from_millis(a.timeout_ms),
            retries: a.retries,
            ..Timing::default()
        },
        tlog: a.tlog.clone(),
    })
}

pub(crate) fn runtime() -> Result<tokio::runtime::Runtime, Failure> {
    tokio::runtime::Builder::new_current_thread()
        .enable_all()
        .build()
        .map_err(|e| failure(anyhow!("cannot start the async runtime: {e}")))
}

pub(crate) fn link_failure(e: LinkError) -> Failure {
    match e {
        LinkError::Transfer(
            t @ (TransferError::NotInDialect { .. }
            | TransferError::TooMany { .. }
            | TransferError::NeedsMavlink2 { .. }),
        ) => bad_input(t),
        other => failure(other),
    }
}

pub(crate) fn flavour_name(f: Flavour) -> &'static str {
    match f {
        Flavour::ArduPilot => "ardupilot",
        Flavour::Px4 => "px4",
        Flavour::Generic => "generic",
    }
}

fn type_items(set: &MissionSet, t: MissionType) -> &[MissionItem] {
    match t {
        MissionType::Mission => &set.mission,
        MissionType::Fence => &set.fence,
        MissionType::Rally => &set.rally,
    }
}

/// A progress bar on stderr when it is a terminal and not `--quiet`.
struct Progress {
    bar: Option<indicatif::ProgressBar>,
}

impl Progress {
    fn new(quiet: bool, label: String) -> Self {
        let bar = (!quiet && std::io::stderr().is_terminal()).then(|| {
            let b = indicatif::ProgressBar::new(0);
            if let Ok(style) =
                indicatif::ProgressStyle::with_template("{msg:>18} [{bar:40}] {pos}/{len} items")
            {
                b.set_style(style.progress_chars("=> "));
            }
            b.set_message(label);
            b
        });
        Progress { bar }
    }

    fn update(&self, done: u16, total: u16) {
        if let Some(b) = &self.bar {
            b.set_length(u64::from(total));
            b.set_position(u64::from(done));
        }
    }

    fn finish(&self) {
        if let Some(b) = &self.bar {
            b.finish_and_clear();
        }
    }
}

pub(crate) async fn run_op(
    link: &mut Link,
    op: Operation,
    quiet: bool,
    label: String,
) -> Result<Summary, Failure> {
    let p = Progress::new(quiet, label.clone());
    let r = link.run(op, &mut |d, t| p.update(d, t)).await;
    p.finish();
    if let Ok(s) = &r {
        // said once, even with --quiet: the link reorders or loses enough to matter
        if s.restarts > 0 {
            eprintln!(
                "{label}: the vehicle ended the transfer {} {}; started again from MISSION_REQUEST_LIST and finished",
                s.restarts,
                if s.restarts == 1 { "time" } else { "times" }
            );
        }
    }
    r.map_err(link_failure)
}

/// A mission file, or a scenario planned (over `dem` or its own DEM).
pub(crate) fn load(path: &Path, dem: Option<&Path>) -> Result<MissionSet, Failure> {
    match MissionFormat::from_path(path) {
        Some(_) => super::files_cmd::read_mission_file(path),
        None => super::plan_cmd::mission_from_scenario(path, dem),
    }
}

fn autopilot_flavour(a: Autopilot) -> Flavour {
    match a {
        Autopilot::ArduPilot => Flavour::ArduPilot,
        Autopilot::Px4 => Flavour::Px4,
    }
}

/// A job's sortie for `watch` and `resume`: `index`, else the one last
/// uploaded; its mission file checked against the job.
pub(crate) fn job_sortie_for(
    job_path: &Path,
    index: Option<usize>,
) -> Result<(sprayplan::job::Job, usize, PathBuf), Failure> {
    let text = fsio::read_text(job_path).map_err(bad_input)?;
    let j = sprayplan::job::Job::from_json(&text)
        .map_err(|e| bad_input(anyhow!("{}: {e}", job_path.display())))?;
    let k = match index.or(j.last_uploaded) {
        Some(k) => k,
        None => {
            return Err(bad_input(anyhow!(
                "{}: no sortie was uploaded from this job yet; give --sortie K",
                job_path.display()
            )))
        }
    };
    let (j, k, path) = job_sortie_file(job_path, Some(k), true)?;
    Ok((j, k, path))
}

/// The mission file of the sortie an `upload --job` sends, checked against
/// the job: the job itself, the sortie's index, and the file.
fn job_sortie_file(
    job_path: &Path,
    sortie: Option<usize>,
    force: bool,
) -> Result<(sprayplan::job::Job, usize, PathBuf), Failure> {
    use sprayplan::job::{self, SortieState};
    let text = fsio::read_text(job_path).map_err(bad_input)?;
    let j = job::Job::from_json(&text)
        .map_err(|e| bad_input(anyhow!("{}: {e}", job_path.display())))?;
    let s = match sortie {
        Some(k) => j.sortie(k).ok_or_else(|| {
            bad_input(anyhow!(
                "{}: --sortie {k}: the job has sorties 1..={}",
                job_path.display(),
                j.sorties.len()
            ))
        })?,
        None => j.next_planned().ok_or_else(|| {
            bad_input(anyhow!(
                "{}: no sortie is still planned (every sortie is flown or interrupted)",
                job_path.display()
            ))
        })?,
    };
    if s.state == SortieState::Superseded {
        return Err(bad_input(anyhow!(
            "{}: sortie {} is superseded: its points were planned again by `resume` into later sorties",
            job_path.display(),
            s.index
        )));
    }
    if s.state != SortieState::Planned && !force {
        return Err(bad_input(anyhow!(
            "{}: sortie {} is {}, not planned (use --force to upload it anyway)",
            job_path.display(),
            s.index,
            s.state.name()
        )));
    }
    let file = s
        .files
        .iter()
        .find(|f| f.path.ends_with(".plan"))
        .or_else(|| s.files.first())
        .ok_or_else(|| {
            bad_input(anyhow!(
                "{}: sortie {} has no mission file (plan with -o or --plan)",
                job_path.display(),
                s.index
            ))
        })?;
    let path = super::plan_cmd::resolve_job_path(job_path, &file.path);
    let bytes = fsio::read_text(&path).map_err(bad_input)?;
    if job::sha256_hex(bytes.as_bytes()) != file.sha256 {
        return Err(bad_input(anyhow!(
            "{}: sortie {}'s file {} no longer matches the job (its sha256 changed since planning); plan the job again",
            job_path.display(),
            s.index,
            path.display()
        )));
    }
    let index = s.index;
    Ok((j, index, path))
}

pub fn upload(args: UploadArgs) -> CliResult {
    let types = parse_types(&args.types)?;
    let opts = options(&args.link)?;
    let job = match &args.job {
        Some(j) => Some(job_sortie_file(j, args.sortie, args.force)?),
        None => None,
    };
    let file = match (&job, &args.file) {
        (Some((_, _, path)), _) => path.clone(),
        (None, Some(f)) => f.clone(),
        (None, None) => return Err(bad_input(anyhow!("give a mission file or --job JOB.json"))),
    };
    let set = load(&file, args.dem.as_deref())?;
    let todo: Vec<MissionType> = types
        .into_iter()
        // a fence-only file (MAVProxy's fence rows) leaves the vehicle's mission alone
        .filter(|t| match t {
            MissionType::Mission => !is_fence_file(&set),
            _ => !type_items(&set, *t).is_empty(),
        })
        .collect();
    let quiet = args.link.quiet;
    let dem = args.dem.as_deref().map(read_dem).transpose()?;
    let todo_mission = todo.contains(&MissionType::Mission);
    let rt = runtime()?;
    let report = rt.block_on(async {
        let mut link = Link::connect(opts).await.map_err(link_failure)?;
        let vehicle = link.vehicle;
        if let Some(a) = set.autopilot {
            let made_for = autopilot_flavour(a);
            if vehicle.flavour != Flavour::Generic && made_for != vehicle.flavour && !args.force {
                return Err(bad_input(anyhow!(
                    "{}: made for {}, the vehicle is {} (use --force to upload anyway)",
                    file.display(),
                    flavour_name(made_for),
                    flavour_name(vehicle.flavour)
                )));
            }
        }
        if vehicle.mavlink1 && todo.iter().any(|t| *t != MissionType::Mission) {
            return Err(bad_input(anyhow!(
                "{}: fence and rally need mavlink 2 and the link speaks mavlink 1 (use --types mission)",
                file.display()
            )));
        }
        if args.check_params {
            check_params(&mut link, &set.mission).await?;
        }
        let terrain_mission = terrain::uses_terrain_frame(&set.mission);
        if let (Some(want), true) = (args.terrain_spacing, terrain_mission) {
            let name = "TERRAIN_SPACING".to_string();
            let values = link
                .read_params(std::slice::from_ref(&name))
                .await
                .map_err(link_failure)?;
            let has = values.get(&name).copied().flatten();
            if has.is_none_or(|v| (v - f32::from(want)).abs() > 0.5) {
                let has = has.map_or("no TERRAIN_SPACING".to_string(), |v| {
                    format!("TERRAIN_SPACING {v} m")
                });
                return Err(failure(anyhow!(
                    "{}: its terrain-frame heights were planned over the vehicle's terrain \
                     database at TERRAIN_SPACING {want} m (terrain.spacing_m) and the vehicle has \
                     {has}: nothing uploaded; plan again with terrain.spacing_m set to the \
                     vehicle's, or set TERRAIN_SPACING",
                    file.display()
                )));
            }
        }
        if dem.is_some() && terrain_mission && vehicle.flavour == Flavour::Px4 {
            return Err(bad_input(anyhow!(
                "{}: terrain-frame items on PX4, which has no terrain frame in missions (plan with AMSL altitudes)",
                file.display()
            )));
        }
        let mut rows = Vec::new();
        for t in todo {
            let tname = sprayplan::link::wire::type_name(t);
            let wire = items::to_wire(vehicle.flavour, t, type_items(&set, t));
            let up = run_op(&mut link, Operation::Upload(t, wire.clone()), quiet, format!("upload {tname}")).await?;
            let mut verified = false;
            if !args.no_verify {
                let down = run_op(&mut link, Operation::Download(t), quiet, format!("verify {tname}")).await?;
                verify::compare(vehicle.flavour, t, &wire, &down.items).map_err(failure)?;
                verified = true;
            } else if !up.acknowledged {
                return Err(failure(anyhow!(
                    "upload {tname}: the vehicle's MISSION_ACK never came; run without --no-verify to check what it holds"
                )));
            }
            if !quiet && !args.link.json {
                eprintln!(
                    "{tname}: {} items uploaded in {:.2} s{}",
                    wire.len(),
                    up.elapsed.as_secs_f64(),
                    if verified { ", verified" } else { " (not verified)" }
                );
            }
            rows.push(serde_json::json!({
                "type": tname,
                "items": wire.len(),
                "upload_ms": up.elapsed.as_millis() as u64,
                "acknowledged": up.acknowledged,
                "verified": verified,
                "extra_items_sent": up.extra_items_sent,
            }));
        }
        let mut terrain_json = serde_json::Value::Null;
        if let (Some(dem), true) = (&dem, terrain_mission && todo_mission) {
            terrain_json = load_terrain(&mut link, dem, &set.mission, quiet, args.link.json).await?;
        } else if dem.is_some() && !quiet && !args.link.json {
            eprintln!("{}: no terrain-frame items: the vehicle needs no terrain data", file.display());
        }
        Ok::<_, Failure>(serde_json::json!({
            "ok": true,
            "command": "upload",
            "file": file.display().to_string(),
            "vehicle": vehicle_json(&link),
            "transfers": rows,
            "terrain": terrain_json,
        }))
    })?;
    if let (Some(job_path), Some((mut j, index, _))) = (&args.job, job) {
        j.last_uploaded = Some(index);
        fsio::write_atomic(job_path, j.to_json().as_bytes()).map_err(failure)?;
        if !quiet && !args.link.json {
            eprintln!("{}: sortie {index} uploaded", job_path.display());
        }
    }
    if args.link.json {
        say!("{report}");
    }
    Ok(())
}

fn vehicle_json(link: &Link) -> serde_json::Value {
    let v = link.vehicle;
    serde_json::json!({
        "system": v.peer.system,
        "component": v.peer.component,
        "autopilot": flavour_name(v.flavour),
        "mavlink": if v.mavlink1 { 1 } else { 2 },
    })
}

/// Reads a DEM file (GeoTIFF or SRTM `.hgt`); a bad one is bad input.
pub(crate) fn read_dem(path: &Path) -> Result<Dem, Failure> {
    let bytes = std::fs::read(path)
        .map_err(|e| bad_input(anyhow!("{}: cannot read the DEM: {e}", path.display())))?;
    let name = path.display().to_string();
    Dem::from_bytes(&name, &bytes).map_err(bad_input)
}

/// Serves the DEM to the vehicle until it holds the ground under every
/// item of `mission` and nothing is pending; a progress bar meanwhile.
pub(crate) async fn load_terrain(
    link: &mut Link,
    dem: &Dem,
    mission: &[MissionItem],
    quiet: bool,
    json: bool,
) -> Result<serde_json::Value, Failure> {
    let checks = terrain::checks_for(mission);
    let bar = (!quiet && std::io::stderr().is_terminal()).then(|| {
        let b = indicatif::ProgressBar::new(checks.len() as u64);
        if let Ok(style) =
            indicatif::ProgressStyle::with_template("{msg:>18} [{bar:40}] {pos}/{len} places")
        {
            b.set_style(style.progress_chars("=> "));
        }
        b.set_message("terrain");
        b
    });
    let r = link
        .load_terrain(dem, checks, terrain::LoadTiming::default(), &mut |d, t| {
            if let Some(b) = &bar {
                b.set_length(t as u64);
                b.set_position(d as u64);
            }
        })
        .await;
    if let Some(b) = &bar {
        b.finish_and_clear();
    }
    let s = r.map_err(link_failure)?;
    if !quiet && !json {
        eprintln!(
            "terrain: the vehicle holds the ground of {} places, nothing pending ({} grid blocks at {} m, {} TERRAIN_DATA sent in {:.1} s)",
            s.places,
            s.stats.blocks,
            s.stats.spacing.unwrap_or(0),
            s.stats.data_sent,
            s.elapsed.as_secs_f64()
        );
    }
    Ok(serde_json::json!({
        "places": s.places,
        "blocks": s.stats.blocks,
        "spacing_m": s.stats.spacing,
        "data_sent": s.stats.data_sent,
        "requests": s.stats.requests,
        "load_ms": s.elapsed.as_millis() as u64,
        "heights_m": s.stats.heights.map(|(lo, hi)| [lo, hi]),
    }))
}

async fn check_params(link: &mut Link, mission: &[MissionItem]) -> Result<(), Failure> {
    let reqs = required_params_for_items(mission);
    let terrain_mission = terrain::uses_terrain_frame(mission);
    if reqs.is_empty() && !terrain_mission {
        return Ok(());
    }
    let mut names: Vec<String> = reqs.iter().flat_map(|r| r.names.iter().cloned()).collect();
    if terrain_mission {
        names.extend(terrain::TERRAIN_PARAMS.iter().map(|n| n.to_string()));
    }
    names.sort();
    names.dedup();
    let values = link.read_params(&names).await.map_err(link_failure)?;
    let mut wrong = Vec::new();
    let value_of = |n: &str| values.get(n).copied().flatten();
    for r in &reqs {
        if !r.holds(value_of) {
            let seen: Vec<String> = r.offending(value_of).into_iter().take(3).collect();
            let seen = if seen.is_empty() {
                "not on the vehicle".to_string()
            } else {
                format!("vehicle has {}", seen.join(", "))
            };
            wrong.push(format!("{} ({seen})", r.text));
        }
    }
    if terrain_mission {
        if let Err(why) = terrain::terrain_params_hold(&value_of) {
            wrong.push(why);
        }
    }
    if wrong.is_empty() {
        Ok(())
    } else {
        Err(failure(anyhow!(
            "parameter check failed, nothing uploaded: {}",
            wrong.join("; ")
        )))
    }
}

pub fn download(args: DownloadArgs) -> CliResult {
    let format = MissionFormat::from_path(&args.output).ok_or_else(|| {
        bad_input(anyhow!(
            "{}: unknown mission format (use .waypoints or .plan)",
            args.output.display()
        ))
    })?;
    let default_types = if format == MissionFormat::Plan {
        "mission,fence,rally"
    } else {
        "mission"
    };
    let types = parse_types(args.types.as_deref().unwrap_or(default_types))?;
    let opts = options(&args.link)?;
    let quiet = args.link.quiet;
    let rt = runtime()?;
    let (set, report) = rt.block_on(async {
        let mut link = Link::connect(opts).await.map_err(link_failure)?;
        let flavour = link.vehicle.flavour;
        let mut set = MissionSet {
            autopilot: match flavour {
                Flavour::ArduPilot => Some(Autopilot::ArduPilot),
                Flavour::Px4 => Some(Autopilot::Px4),
                Flavour::Generic => None,
            },
            ..MissionSet::default()
        };
        let mut rows = Vec::new();
        for t in types {
            let tname = sprayplan::link::wire::type_name(t);
            let down = run_op(&mut link, Operation::Download(t), quiet, format!("download {tname}")).await?;
            let got = items::from_vehicle(flavour, t, &down.items, None);
            rows.push(serde_json::json!({"type": tname, "items": got.len(), "download_ms": down.elapsed.as_millis() as u64}));
            match t {
                MissionType::Mission => set.mission = got,
                MissionType::Fence => set.fence = got,
                MissionType::Rally => set.rally = got,
            }
        }
        // Nothing on board (ArduPilot after `clear` returns no items at all,
        // not even its home): the file's home row comes from the vehicle's
        // HOME_POSITION, as QGroundControl takes it, or else its position.
        let mut home_note = None;
        if set.mission.is_empty() {
            let (at, source) = link.vehicle_home().await.map_err(link_failure)?.ok_or_else(|| {
                failure(anyhow!(
                    "{}: the vehicle holds no mission items and sent neither HOME_POSITION nor GLOBAL_POSITION_INT for the file's home row",
                    args.output.display()
                ))
            })?;
            set.mission = vec![MissionItem {
                current: 1,
                x: at.lat_e7,
                y: at.lon_e7,
                z: at.alt_m,
                ..MissionItem::new(0, 16)
            }];
            home_note = Some(match source {
                PositionSource::Home => "home row from the vehicle's HOME_POSITION",
                PositionSource::Current => "home row from the vehicle's position (GLOBAL_POSITION_INT: it sent no HOME_POSITION)",
            });
        }
        let report = serde_json::json!({
            "ok": true,
            "command": "download",
            "home_from": home_note,
            "file": args.output.display().to_string(),
            "vehicle": vehicle_json(&link),
            "transfers": rows,
        });
        Ok::<_, Failure>((set, report))
    })?;
    let (text, notes) = write_mission_noted(&set, format)
        .map_err(|e| failure(anyhow!("{}: {e}", args.output.display())))?;
    if !quiet && !args.link.json {
        super::files_cmd::print_notes(&args.output, &notes);
    }
    fsio::write_atomic(&args.output, text.as_bytes()).map_err(failure)?;
    if args.link.json {
        say!("{report}");
    } else if !quiet {
        if let Some(note) = report["home_from"].as_str() {
            eprintln!(
                "{}: the vehicle holds no mission items; {note}",
                args.output.display()
            );
        }
        eprintln!(
            "{}: {} mission, {} fence, {} rally items written",
            args.output.display(),
            set.mission.len(),
            set.fence.len(),
            set.rally.len()
        );
    }
    Ok(())
}

pub fn clear(args: ClearArgs) -> CliResult {
    let types = match args.kind.as_str() {
        "mission" | "fence" | "rally" | "all" => parse_types(&args.kind)?,
        other => {
            return Err(bad_input(anyhow!(
                "--type: unknown type `{other}` (mission, fence, rally, all)"
            )))
        }
    };
    let opts = options(&args.link)?;
    let quiet = args.link.quiet;
    let rt = runtime()?;
    let report = rt.block_on(async {
        let mut link = Link::connect(opts).await.map_err(link_failure)?;
        let mut done = Vec::new();
        for t in types {
            let tname = sprayplan::link::wire::type_name(t);
            run_op(
                &mut link,
                Operation::Clear(t),
                true,
                format!("clear {tname}"),
            )
            .await?;
            done.push(tname);
        }
        Ok::<_, Failure>(serde_json::json!({
            "ok": true,
            "command": "clear",
            "vehicle": vehicle_json(&link),
            "cleared": done,
        }))
    })?;
    if args.link.json {
        say!("{report}");
    } else if !quiet {
        eprintln!("cleared {}", report["cleared"]);
    }
    Ok(())
}
