//! `sprayplan show FILE` and `sprayplan convert IN OUT`.

use super::fsio::{read_text, write_atomic};
use super::{bad_input, failure, CliResult, Failure};
use anyhow::anyhow;
use clap::Args;
use sprayplan::formats::{self, MissionFormat};
use sprayplan::mission::{self, MissionSet};
use std::path::{Path, PathBuf};

#[derive(Args, Debug)]
pub struct ShowArgs {
    /// Mission file: .waypoints, .plan or .geojson.
    pub file: PathBuf,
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
    let findings = mission::file_findings(&set);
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

pub fn convert(args: ConvertArgs) -> CliResult {
    let set = read_mission_file(&args.input)?;
    let format = format_of(&args.output)?;
    let (text, notes) = formats::write_mission_noted(&set, format)
        .map_err(|e| bad_input(anyhow!("{}: {e}", args.output.display())))?;
    write_atomic(&args.output, text.as_bytes()).map_err(failure)?;
    print_notes(&args.output, &notes);
    Ok(())
}
