//! The command line: the only layer that prints, reads files and uses anyhow.
//!
//! Flags are parsed in two steps (ripgrep's habit): clap structs hold what was
//! typed; each command builds the real objects from them and calls the pure core.

/// Prints a line on stdout. A closed pipe (`sprayplan show f | head`) is not
/// an error worth a panic: the rest of the output is dropped.
macro_rules! say {
    ($($arg:tt)*) => {{
        use std::io::Write as _;
        let _ = writeln!(std::io::stdout().lock(), $($arg)*);
    }};
}

pub mod fields_cmd;
pub mod files_cmd;
pub mod fsio;
pub mod job_cmds;
pub mod link_cmds;
pub mod plan_cmd;
pub mod terrain_cmd;
pub mod watch_cmd;

use clap::{Parser, Subcommand};

/// A failed command: its exit status and a one-line message.
#[derive(Debug)]
pub struct Failure {
    /// 1 = vehicle or link failure (or an internal check), 2 = bad input.
    pub code: i32,
    pub error: anyhow::Error,
}

pub type CliResult = Result<(), Failure>;

/// Exit status 2: the input (a file, a flag) is wrong.
pub fn bad_input(error: impl Into<anyhow::Error>) -> Failure {
    Failure {
        code: 2,
        error: error.into(),
    }
}

/// Exit status 1: the vehicle, the link, or a check after planning failed.
pub fn failure(error: impl Into<anyhow::Error>) -> Failure {
    Failure {
        code: 1,
        error: error.into(),
    }
}

#[derive(Parser, Debug)]
#[command(
    name = "sprayplan",
    version,
    about = "Plan, export and upload crop-spraying missions (PSO-A*) for PX4 and ArduPilot"
)]
pub struct Cli {
    #[command(subcommand)]
    pub command: Command,
}

#[derive(Subcommand, Debug)]
pub enum Command {
    /// Plan a scenario: route, mission, exports.
    Plan(Box<plan_cmd::PlanArgs>),
    /// List the fields a farm file holds (ISOXML, KML/KMZ, Shapefile, fence/poly, QGC plan, scenario).
    Fields(fields_cmd::FieldsArgs),
    /// Write a scenario for one field of a farm file (takes `plan`'s vehicle flags; -o SCENARIO.json).
    Import(Box<plan_cmd::PlanArgs>),
    /// Print a mission file (.waypoints, .plan, .geojson) as a table and check it.
    Show(files_cmd::ShowArgs),
    /// Convert a mission file between .waypoints and .plan.
    Convert(files_cmd::ConvertArgs),
    /// Upload a mission (.waypoints, .plan, or a scenario) and verify it by reading it back.
    Upload(link_cmds::UploadArgs),
    /// Download the mission a vehicle holds.
    Download(link_cmds::DownloadArgs),
    /// Clear the mission, fence and/or rally points on a vehicle.
    Clear(link_cmds::ClearArgs),
    /// Follow a sortie in flight: pump OFF when it is interrupted, points done.
    Watch(watch_cmd::WatchArgs),
    /// A job at a glance: sorties and their state, points done and left, litres sprayed, time flown and left.
    Job(job_cmds::JobArgs),
    /// Work out what of a job is done (from the job file and, with --connect, the vehicle) and plan the rest as new sorties.
    Resume(job_cmds::ResumeArgs),
}

/// Parses arguments, runs the command, prints a failure as one line; returns the exit status.
pub fn run() -> i32 {
    let cli = match Cli::try_parse() {
        Ok(cli) => cli,
        Err(e) => {
            let code = if e.use_stderr() { 2 } else { 0 };
            let _ = e.print();
            return code;
        }
    };
    let result = match cli.command {
        Command::Plan(args) => plan_cmd::run(*args),
        Command::Fields(args) => fields_cmd::run(args),
        Command::Import(args) => fields_cmd::import(*args),
        Command::Show(args) => files_cmd::show(args),
        Command::Convert(args) => files_cmd::convert(args),
        Command::Upload(args) => link_cmds::upload(args),
        Command::Download(args) => link_cmds::download(args),
        Command::Clear(args) => link_cmds::clear(args),
        Command::Watch(args) => watch_cmd::run(args),
        Command::Job(args) => job_cmds::show(args),
        Command::Resume(args) => job_cmds::resume(args),
    };
    match result {
        Ok(()) => 0,
        Err(f) => {
            let msg = format!("{:#}", f.error).replace('\n', " ");
            eprintln!("error: {msg}");
            f.code
        }
    }
}
