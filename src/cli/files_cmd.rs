//! `sprayplan show FILE` and `sprayplan convert IN OUT`.

use super::fsio::{read_text, write_atomic};
use super::{bad_input, failure, CliResult, Failure};
use anyhow::anyhow;
use clap::Args;
use sprayplan::formats::{self, MissionFormat};
use sprayplan::mission::{self, MissionSet};
use sprayplan::terrain::heights;
use std::path::{Path, PathBuf};

#[derive(Args, Debug)]
pub struct ShowArgs {
    /// Mission file: .waypoints, .plan or .geojson.
    pub file: PathBuf,
    /// DEM (GeoTIFF or SRTM .hgt): print every row's height above the
    /// ground, and report spraying out of the tolerance or below the ground.
    #[arg(long, value_name = "FILE")]
    pub dem: Option<PathBuf>,
    /// With --dem: the spray height above the ground, metres (default: the
    /// take-off's height above the ground).
    #[arg(long, value_name = "M", requires = "dem")]
    pub altitude: Option<f64>,
    /// With --dem: how far from the spray height the pump may run, metres.
    #[arg(long, value_name = "M", default_value_t = 0.3, requires = "dem")]
    pub tolerance: f64,
    /// With --dem: terrain-frame rows are held over an ArduPilot terrain
    /// database sent the DEM at this TERRAIN_SPACING (metres; whole metres,
    /// bilinear, relative to home), not over the real ground a rangefinder sees.
    #[arg(long, value_name = "M", requires = "dem")]
    pub terrain_spacing: Option<u16>,
    /// With --dem: the vehicle's RTL_ALT above home, metres, for the RTL's
    /// straight line home (default: ArduPilot's 15, PX4's 60 for a PX4 file).
    #[arg(long, value_name = "M", requires = "dem")]
    pub rtl_alt: Option<f64>,
}

#[derive(Args, Debug)]
pub struct ConvertArgs {
    /// Mission file to read (.waypoints or .plan).
    pub input: PathBuf,
    /// Mission file to write (.waypoints or .plan).
    pub output: PathBuf,
}

fn format_of(path: &Path) -> Result<MissionFormat, Failure> {
    MissionFormat::from_path(path).ok_or_else(|| {
        bad_input(anyhow!(
            "{}: unknown mission format (use .waypoints, .plan or .geojson)",
            path.display()
        ))
    })
}

/// Prints what a reader or writer of `path` had to assume, one line each on stderr.
pub(crate) fn print_notes(path: &Path, notes: &[String]) {
    for n in notes {
        eprintln!("note: {}: {n}", path.display());
    }
}

/// Reads a mission file in any supported format; errors name the file, and
/// what the reader assumed (e.g. a renumbered seq column) is said on stderr.
pub fn read_mission_file(path: &Path) -> Result<MissionSet, Failure> {
    let format = format_of(path)?;
    let text = read_text(path).map_err(bad_input)?;
    let (set, notes) = formats::read_mission_noted(&text, format)
        .map_err(|e| bad_input(anyhow!("{}: {e}", path.display())))?;
    print_notes(path, &notes);
    Ok(set)
}

/// A viewer: the table, the vehicle parameters and every check's findings;
/// exit 0 whenever the file could be read.
pub fn show(args: ShowArgs) -> CliResult {
    let set = read_mission_file(&args.file)?;
    say!("{}", formats::mission_table(&set).trim_end());
    let params = mission::required_params_for_items(&set.mission);
    if !params.is_empty() {
        say!("vehicle parameters this mission relies on:");
        for p in &params {
            say!("  {}", p.text);
        }
    }
    let mut findings: Vec<String> = mission::file_findings(&set)
        .iter()
        .map(|f| f.to_string())
        .collect();
    if let Some(path) = &args.dem {
        findings.extend(show_heights(&args, path, &set)?);
    }
    if findings.is_empty() && mission::file_sprays_while_moving(&set) {
        say!(
            "checks: a mission that sprays while moving: pump on only along waypoint legs (off on takeoff, landing and return), off at the end, positions inside the fence: ok"
        );
    } else if findings.is_empty() {
        say!(
            "checks: pump off on every move, one dwell per spray point, positions inside the fence: ok"
        );
    } else {
        say!("checks: {} finding(s):", findings.len());
        for f in &findings {
            say!("  {f}");
        }
    }
    Ok(())
}

/// `show --dem`: every row's ground and height above it; returns the walk's findings.
fn show_heights(
    args: &ShowArgs,
    dem_path: &Path,
    set: &MissionSet,
) -> Result<Vec<String>, Failure> {
    for (name, v) in [
        ("--altitude", args.altitude),
        ("--tolerance", Some(args.tolerance)),
        ("--rtl-alt", args.rtl_alt),
    ] {
        if let Some(v) = v.filter(|v| !v.is_finite() || *v < 0.0) {
            return Err(bad_input(anyhow!("{name} {v}: expected metres, 0 or more")));
        }
    }
    let dem = super::terrain_cmd::read_dem(dem_path)?;
    let rtl_alt = args.rtl_alt.unwrap_or_else(|| {
        let ap = set
            .autopilot
            .unwrap_or(sprayplan::scenario::model::Autopilot::ArduPilot);
        sprayplan::scenario::model::Kinematics::defaults(ap).rtl_alt
    });
    let h = heights::file_heights(
        set,
        &dem,
        args.altitude,
        args.tolerance,
        rtl_alt,
        args.terrain_spacing.filter(|s| *s > 0),
    )
    .map_err(|e| bad_input(anyhow!("{}: {e}", args.file.display())))?;
    say!(
        "heights over {} (home's ground {:.1} m AMSL{}):",
        dem_path.display(),
        h.home_ground,
        match h.spray_height {
            Some((a, from)) => format!(
                "; spray height {a:.1} m ± {:.1} m above the ground, {from}",
                h.tolerance
            ),
            None => String::new(),
        }
    );
    say!(
        "{:>5}  {:>7}  {:>5}  {:>12}  {:>12}",
        "row",
        "command",
        "frame",
        "ground AMSL",
        "above ground"
    );
    for (i, (it, row)) in set.mission.iter().zip(&h.rows).enumerate() {
        let Some(r) = row else { continue };
        let m = |v: Option<f64>| v.map_or("-".to_string(), |v| format!("{v:.2} m"));
        say!(
            "{i:>5}  {:>7}  {:>5}  {:>12}  {:>12}",
            it.command,
            it.frame,
            m(r.ground),
            m(r.above)
        );
    }
    Ok(h.findings)
}

pub fn convert(args: ConvertArgs) -> CliResult {
    let set = read_mission_file(&args.input)?;
    let format = format_of(&args.output)?;
    let (text, notes) = formats::write_mission_noted(&set, format)
        .map_err(|e| bad_input(anyhow!("{}: {e}", args.output.display())))?;
    write_atomic(&args.output, text.as_bytes()).map_err(failure)?;
    print_notes(&args.output, &notes);
    Ok(())
}
