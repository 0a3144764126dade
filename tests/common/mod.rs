//! What the command-line tests share: running the built binary, reading
//! its output, the crate's own files.
#![allow(dead_code)] // each test file uses its own part of it

use sprayplan::terrain::Dem;
use std::path::{Path, PathBuf};
use std::process::{Command, Output};

/// The built `sprayplan` binary, to be given arguments.
pub fn bin() -> Command {
    Command::new(env!("CARGO_BIN_EXE_sprayplan"))
}

/// Runs `sprayplan ARGS` to its end.
pub fn run(args: &[&str]) -> Output {
    bin().args(args).output().expect("sprayplan runs")
}

/// A file of the crate (bundled missions, test data).
pub fn repo(p: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join(p)
}

pub fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

pub fn stdout(o: &Output) -> String {
    String::from_utf8_lossy(&o.stdout).into_owned()
}

/// The standard output of a run that must succeed.
pub fn ok(o: Output) -> String {
    assert!(
        o.status.success(),
        "exit {:?}: {}",
        o.status.code(),
        String::from_utf8_lossy(&o.stderr)
    );
    String::from_utf8_lossy(&o.stdout).into_owned()
}

/// A path as an argument.
pub fn s(p: &Path) -> &str {
    p.to_str().expect("a UTF-8 path")
}

pub fn tempdir() -> tempfile::TempDir {
    tempfile::tempdir().expect("temp dir")
}

/// The bundled hilly field's DEM.
pub fn hilly_dem() -> Dem {
    let path = repo("missions/hilly-field.dem.tif");
    Dem::from_bytes(
        "hilly-field.dem.tif",
        &std::fs::read(path).expect("bundled DEM"),
    )
    .expect("a valid DEM")
}
