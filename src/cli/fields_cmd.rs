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
    /// A continuous raster's values are rates in L/ha: class them into
    /// rate zones by rounding to this step (`auto`: 1, 2, 2.5 or 5 × 10^k,
    /// at most 8 classes).
    #[arg(long, value_name = "L_HA|auto")]
    pub rate_step: Option<String>,
}

/// `--rate-step`: a step in L/ha above 0, or `auto`.
fn rate_step(t: &str) -> Result<fields::RateStep, Failure> {
    if t.trim().eq_ignore_ascii_case("auto") {
        return Ok(fields::RateStep::Auto);
    }
    match t.trim().parse::<f64>() {
        Ok(s) if s.is_finite() && s > 0.0 => Ok(fields::RateStep::Given(s)),
        _ => Err(bad_input(anyhow!(
            "--rate-step {t:?}: expected a step in L/ha above 0, or auto"
        ))),
    }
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
pub fn read_fields(path: &Path, opt: &fields::ReadOptions) -> Result<(String, FieldSet), Failure> {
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
    let set = fields::read_with(&vfs, &main, opt).map_err(bad_input)?;
    Ok((main, set))
}

fn ha(m2: f64) -> String {
    format!("{:.2} ha", m2 / 10_000.0)
}

pub fn run(args: FieldsArgs) -> CliResult {
    let opt = fields::ReadOptions {
        rate_step: args.rate_step.as_deref().map(rate_step).transpose()?,
        ..Default::default()
    };
    let (main, set) = read_fields(&args.file, &opt)?;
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

/// How a farm field becomes a scenario (shared by `import` and `plan FILE --field`).
#[derive(Args, Debug, Clone)]
pub struct ImportFlags {
    /// Home as LAT,LON (default: the boundary's first point).
    #[arg(long, value_name = "LAT,LON", help_heading = "Import")]
    pub home: Option<String>,
    /// Height above home of the buildings and obstacles the file holds, metres.
    #[arg(long, help_heading = "Import")]
    pub obstacle_height: Option<f64>,
    /// Spray width of one pass, metres.
    #[arg(long, default_value_t = 5.0, help_heading = "Import")]
    pub swath: f64,
    /// Application rate, litres per hectare (default: a prescription's rate
    /// over most of the field, else 20).
    #[arg(long, help_heading = "Import")]
    pub rate: Option<f64>,
    /// A zone raster's rates: VALUE=L_HA,... for each zone value, or `L/ha`
    /// when its values are rates in litres per hectare.
    #[arg(long, value_name = "V=L_HA,...|L/ha", help_heading = "Import")]
    pub zone_rates: Option<String>,
    /// A raster's staircase outline is simplified inward within this many
    /// metres (default: half the swath), and grid and raster zone outlines
    /// (default: a quarter of the swath); 0 keeps every cell corner.
    #[arg(long, value_name = "M", help_heading = "Import")]
    pub simplify: Option<f64>,
    /// A continuous raster's values are rates in L/ha: class them into rate
    /// zones by rounding to this step (default with `--zone-rates L/ha`:
    /// `auto`, 1, 2, 2.5 or 5 × 10^k, at most 8 classes); regions under
    /// four swath squares join a neighbouring class.
    #[arg(long, value_name = "L_HA|auto", help_heading = "Import")]
    pub rate_step: Option<String>,
}

/// The scenario's `vehicle` object: what was given, else the GeoJSON
/// scenarios' defaults (ardupilot, 5 m, 5 m/s, servo 9 at 1900/1100); the
/// pump's flow only when given (the import chooses it otherwise).
pub fn vehicle_json(o: &sprayplan::scenario::Overrides) -> serde_json::Value {
    use sprayplan::scenario::{Autopilot, Pump};
    let mut v = serde_json::Map::new();
    let ap = match o.autopilot.unwrap_or(Autopilot::ArduPilot) {
        Autopilot::ArduPilot => "ardupilot",
        Autopilot::Px4 => "px4",
    };
    v.insert("autopilot".into(), ap.into());
    v.insert("altitude".into(), o.altitude.unwrap_or(5.0).into());
    v.insert("speed".into(), o.speed.unwrap_or(5.0).into());
    let default_pump = if ap == "px4" {
        Pump::Actuator {
            index: 1,
            on_value: 1.0,
            off_value: -1.0,
        }
    } else {
        Pump::Servo {
            channel: 9,
            on_pwm: 1900,
            off_pwm: 1100,
        }
    };
    let pump = match o.pump.clone().unwrap_or(default_pump) {
        Pump::Servo {
            channel,
            on_pwm,
            off_pwm,
        } => {
            serde_json::json!({"method": "servo", "channel": channel, "on_pwm": on_pwm, "off_pwm": off_pwm})
        }
        Pump::Relay { relay } => serde_json::json!({"method": "relay", "relay": relay}),
        Pump::Sprayer => serde_json::json!({"method": "sprayer"}),
        Pump::Actuator {
            index,
            on_value,
            off_value,
        } => {
            serde_json::json!({"method": "actuator", "index": index, "on_value": on_value, "off_value": off_value})
        }
    };
    v.insert("pump".into(), pump);
    for (k, x) in [
        ("flow_lpm", o.flow_lpm),
        ("tank_l", o.tank_l),
        ("max_speed", o.max_speed),
        ("endurance_s", o.endurance_s),
    ] {
        if let Some(x) = x {
            v.insert(k.into(), x.into());
        }
    }
    serde_json::Value::Object(v)
}

/// Reads a farm file and makes the scenario text of one of its fields.
pub fn import_text(
    path: &Path,
    field: Option<&str>,
    flags: &ImportFlags,
    overrides: &sprayplan::scenario::Overrides,
) -> Result<(String, Vec<String>), Failure> {
    let step = flags.rate_step.as_deref().map(rate_step).transpose()?;
    let values = flags
        .zone_rates
        .as_deref()
        .is_some_and(|t| t.trim().eq_ignore_ascii_case("l/ha"));
    let read = fields::ReadOptions {
        rate_step: step.or(values.then_some(fields::RateStep::Auto)),
        min_zone_m2: (4.0 * flags.swath * flags.swath).max(1.0),
    };
    let (main, set) = read_fields(path, &read)?;
    let home = match &flags.home {
        None => None,
        Some(s) => {
            let parts: Vec<f64> = s.split(',').filter_map(|t| t.trim().parse().ok()).collect();
            match parts.as_slice() {
                [lat, lon] if lat.abs() <= 90.0 && lon.abs() <= 180.0 => Some([*lon, *lat]),
                _ => {
                    return Err(bad_input(anyhow!(
                        "--home {s:?}: expected LAT,LON in degrees"
                    )))
                }
            }
        }
    };
    let zone_rates = match flags.zone_rates.as_deref() {
        None => None,
        Some(t) if t.trim().eq_ignore_ascii_case("l/ha") => Some(fields::ZoneRates::Values),
        Some(t) => {
            let mut m = vec![];
            for part in t.split(',') {
                let pair = part.split_once('=').and_then(|(v, r)| {
                    Some((v.trim().parse::<f64>().ok()?, r.trim().parse::<f64>().ok()?))
                });
                match pair {
                    Some((v, r)) if v.is_finite() && r.is_finite() && r >= 0.0 => m.push((v, r)),
                    _ => {
                        return Err(bad_input(anyhow!(
                            "--zone-rates {t:?}: expected VALUE=L_HA,... (a rate of 0 or more for each zone value) or L/ha, not {part:?}"
                        )))
                    }
                }
            }
            Some(fields::ZoneRates::Map(m))
        }
    };
    let opt = fields::ImportOptions {
        field: field.map(str::to_string),
        home,
        obstacle_height: flags.obstacle_height,
        swath_m: flags.swath,
        rate_l_ha: flags.rate,
        zone_rates,
        simplify_m: flags.simplify,
        vehicle: vehicle_json(overrides),
    };
    fields::to_scenario(&main, &set, &opt).map_err(bad_input)
}

/// Whether `plan` should import `path` as a farm file first.
pub fn is_farm_file(path: &Path) -> bool {
    let ext = path
        .extension()
        .and_then(|e| e.to_str())
        .map(|e| e.to_ascii_lowercase());
    path.is_dir()
        || matches!(
            ext.as_deref(),
            Some("xml" | "zip" | "kml" | "kmz" | "shp" | "txt" | "poly" | "fen" | "plan")
        )
}

/// `sprayplan import FILE [--field F] -o SCENARIO.json` with `plan`'s vehicle flags.
pub fn import(args: super::plan_cmd::PlanArgs) -> CliResult {
    let overrides = args.overrides();
    let Some(out) = &args.output else {
        return Err(bad_input(anyhow!("import needs -o SCENARIO.json")));
    };
    let (text, notes) = import_text(
        &args.scenario,
        args.field.as_deref(),
        &args.import,
        &overrides,
    )?;
    // The scenario must validate before it is written.
    sprayplan::scenario::parse(&text, sprayplan::scenario::SourceKind::Json, &overrides).map_err(
        |e| {
            bad_input(anyhow!(
                "{}: the imported field is not a valid scenario: {e}",
                args.scenario.display()
            ))
        },
    )?;
    super::fsio::write_atomic(out, text.as_bytes()).map_err(super::failure)?;
    say!("wrote {}", out.display());
    for n in notes {
        say!("note: {n}");
    }
    Ok(())
}
