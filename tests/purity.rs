//! The pure core does no I/O, reads no clock, uses no global RNG and never
//! prints. This test reads the sources of those layers and fails on any
//! mention of what they must not touch.

use std::path::{Path, PathBuf};

const PURE: &[&str] = &[
    "src/scenario",
    "src/geodesy.rs",
    "src/geom.rs",
    "src/scurve.rs",
    "src/plan",
    "src/mission",
    "src/formats",
    "src/sortie",
    "src/job",
    "src/coverage",
    "src/terrain",
    "src/dose",
    "src/fields",
    "src/report",
    // the link layer's protocol engine and its helpers: only
    // `src/link/driver.rs` knows tokio, sockets and the clock
    "src/link/engine.rs",
    "src/link/engine_tests.rs",
    "src/link/follow.rs",
    "src/link/follow_tests.rs",
    "src/link/verify.rs",
    "src/link/items.rs",
    "src/link/wire.rs",
    "src/link/sim.rs",
    "src/link/terrain.rs",
    "src/link/terrain_tests.rs",
];

const FORBIDDEN: &[&str] = &[
    "std::fs",
    "std::net",
    "std::io",
    "std::time::Instant",
    "SystemTime",
    "Instant::now",
    "tokio",
    "println!",
    "eprintln!",
    "print!(",
    "eprint!(",
    "dbg!(",
    "thread_rng",
    "rand::rng()",
    "from_entropy",
    "from_os_rng",
    "OsRng",
    "std::env",
    "std::process",
];

/// What a pure layer may name although it starts like a forbidden word.
const ALLOWED: &[&str] = &["std::io::Cursor", "std::io::Read as _"];

fn rust_files(path: &Path, out: &mut Vec<PathBuf>) {
    if path.is_dir() {
        let mut entries: Vec<_> = std::fs::read_dir(path)
            .expect("readable source dir")
            .map(|e| e.expect("dir entry").path())
            .collect();
        entries.sort();
        for e in entries {
            rust_files(&e, out);
        }
    } else if path.extension().is_some_and(|e| e == "rs") {
        out.push(path.to_path_buf());
    }
}

#[test]
fn pure_layers_do_no_io_read_no_clock_and_never_print() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let mut files = Vec::new();
    for p in PURE {
        rust_files(&root.join(p), &mut files);
    }
    assert!(
        files.len() >= 4,
        "expected the pure layers' sources, found {files:?}"
    );
    let mut offences = Vec::new();
    for f in &files {
        let text = std::fs::read_to_string(f).expect("readable source");
        // Test modules may use what they like (tempdirs, clocks for property tests).
        let code = match text.find("#[cfg(test)]") {
            Some(i) => &text[..i],
            None => &text[..],
        };
        for (n, line) in code.lines().enumerate() {
            let l = line.trim_start();
            if l.starts_with("//") {
                continue;
            }
            // In-memory byte readers (the zip, shapefile and dbase crates
            // read through them) are not I/O.
            let l = ALLOWED
                .iter()
                .fold(l.to_string(), |l, ok| l.replace(ok, ""));
            for bad in FORBIDDEN {
                if l.contains(bad) {
                    offences.push(format!(
                        "{}:{}: `{bad}`",
                        f.strip_prefix(root).unwrap_or(f).display(),
                        n + 1
                    ));
                }
            }
        }
    }
    assert!(
        offences.is_empty(),
        "the pure core touches I/O, clocks or printing:\n{}",
        offences.join("\n")
    );
}
