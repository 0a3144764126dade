//! `sprayplan fields FILE [--json]`: what a farm file holds.

use super::{bad_input, CliResult, Failure};
use anyhow::anyhow;
use clap::Args;
use sprayplan::fields::{self, FieldSet, FieldsError, Vfs};
use std::path::{Path, PathBuf};

#[derive(Args, Debug)]
pub struct FieldsArgs {
    /// A farm file: ISOXML TASKDATA.XML (or its folder or .zip), .kml/.kmz,
    /// .shp (or a .zip of one), fence/.poly text, a QGC .plan, or a
    /// sprayplan scenario / GeoJSON.
    pub file: PathBuf,
    /// Print the summary as JSON.
    #[arg(long)]
    pub json: bool,
}

/// The files on disk beside the main file (GDAL's habit: companions are
/// found by name in the same folder, whatever their case).
pub struct DirVfs {
    root: PathBuf,
}

impl DirVfs {
    fn walk(&self, dir: &Path, depth: usize, out: &mut Vec<String>) {
        let Ok(rd) = std::fs::read_dir(dir) else {
            return;
        };
        let mut entries: Vec<PathBuf> = rd.filter_map(|e| e.ok().map(|e| e.path())).collect();
        entries.sort();
        for p in entries {
            if out.len() > 20_000 {
                return;
            }
            if p.is_dir() {
                if depth > 0 {
                    self.walk(&p, depth - 1, out);
                }
            } else {
                out.push(p.to_string_lossy().replace('\\', "/"));
            }
        }
    }
}

impl Vfs for DirVfs {
    fn list(&self) -> Vec<String> {
        let mut out = vec![];
        self.walk(&self.root, 2, &mut out);
        out
    }
    fn read(&self, name: &str) -> Result<Vec<u8>, FieldsError> {
        std::fs::read(name).map_err(|e| FieldsError::Missing {
            file: name.to_string(),
            what: format!("file ({e})"),
            name: name.to_string(),
        })
    }
}

/// Reads a farm file (or folder) into its fields; refuses a file without
/// any field. Errors are bad input (exit 2).
pub fn read_fields(path: &Path) -> Result<(String, FieldSet), Failure> {
    if !path.exists() {
        return Err(bad_input(anyhow!(
            "{}: no such file or folder",
            path.display()
        )));
    }
    let (vfs, main) = if path.is_dir() {
        let vfs = DirVfs {
            root: path.to_path_buf(),
        };
        let names = vfs.list();
        let main = names
            .iter()
            .filter(|n| {
                n.rsplit('/')
                    .next()
                    .is_some_and(|b| b.eq_ignore_ascii_case("TASKDATA.XML"))
            })
            .min_by_key(|n| n.matches('/').count())
            .cloned()
            .ok_or_else(|| {
                bad_input(anyhow!(
                    "{}: folder holds no TASKDATA.XML (name a file instead)",
                    path.display()
                ))
            })?;
        (vfs, main)
    } else {
        let parent = match path.parent() {
            Some(p) if !p.as_os_str().is_empty() => p.to_path_buf(),
            _ => PathBuf::from("."),
        };
        let main = parent
            .join(path.file_name().unwrap_or_default())
            .to_string_lossy()
            .replace('\\', "/");
        (DirVfs { root: parent }, main)
    };
    let set = fields::read(&vfs, &main).map_err(bad_input)?;
    Ok((main, set))
}

fn ha(m2: f64) -> String {
    format!("{:.2} ha", m2 / 10_000.0)
}

pub fn run(args: FieldsArgs) -> CliResult {
    let (main, set) = read_fields(&args.file)?;
    let s = fields::summary(&main, &set);
    if args.json {
        let text = serde_json::to_string_pretty(&s)
            .map_err(|e| super::failure(anyhow!("cannot write JSON: {e}")))?;
        say!("{text}");
        return Ok(());
    }
    say!("{} ({}): {} field(s)", s.file, s.format, s.fields.len());
    for f in &s.fields {
        let area = f
            .area_m2
            .map(ha)
            .unwrap_or_else(|| "no boundary".to_string());
        say!(
            "  {} {:?}: {area}, {} outer vertices, {} hole(s)",
            f.id,
            f.name,
            f.outer_vertices,
            f.holes
        );
        for e in &f.exclusions {
            say!("    exclusion {}: {}", e.kind, ha(e.area_m2));
        }
        for z in &f.zones {
            say!("    zone {} {}: {}", z.rate, z.unit.name(), ha(z.area_m2));
        }
    }
    for n in &s.notes {
        say!("note: {n}");
    }
    Ok(())
}
