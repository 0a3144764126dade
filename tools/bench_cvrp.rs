//! Sortie-planner (vehicle routing) benchmark, release build:
//!
//! ```text
//! cargo run --release --example bench_cvrp -- [--seeds N] [--iterations T]
//!     [--particles P] [--json FILE]... [--vrp FILE]...
//! ```
//!
//! Without `--json`/`--vrp` it runs the CVRPLIB instances of
//! `tools/data/cvrp/` (capacity only, unlimited routes, no service,
//! route gap 0, TSPLIB-rounded distances: objective = distance). `--json
//! FILE` runs a generic instance: `{"cost": [[..]], "service": [..],
//! "demand": [..], "capacity": .., "max_route_cost": .., "route_gap": ..,
//! "xy": [[x, y], ..]}` (node 0 the depot; absent or null limits are
//! unlimited; `xy`, the nodes' planar coordinates, is optional: without it
//! there is no SWAP*).
//!
//! Prints one JSON object per line on stdout: instance, seed, cost, routes,
//! wall ms, CPU ms, peak MB. `tools/bench_cvrp.py` runs it beside PyVRP and
//! OR-Tools on the same instances.

#[path = "bench_util.rs"]
mod bench_util;
use bench_util::{cpu_ms, peak_memory_mb, reset_peak_memory};

use serde_json::{json, Value};
use sprayplan::scenario::PlannerConfig;
use sprayplan::sortie::vrp::{self, Instance};
use std::path::{Path, PathBuf};
use std::time::Instant;

const CVRPLIB: [&str; 7] = [
    "A-n32-k5",
    "E-n51-k5",
    "X-n101-k25",
    "X-n120-k6",
    "X-n157-k13",
    "X-n209-k16",
    "X-n261-k13",
];

fn repo_root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

/// A VRPLIB file (EUC_2D): the instance on rounded distances, and the
/// coordinates.
fn read_vrp(path: &Path) -> Result<(Instance, Vec<[f64; 2]>), String> {
    let text = std::fs::read_to_string(path).map_err(|e| format!("{}: {e}", path.display()))?;
    let mut capacity = None;
    let mut coords: Vec<[f64; 2]> = Vec::new();
    let mut demand: Vec<f64> = Vec::new();
    let mut depot: Option<usize> = None;
    let mut section = "";
    for (lineno, raw) in text.lines().enumerate() {
        let line = raw.trim();
        let err = |m: &str| format!("{}:{}: {m}", path.display(), lineno + 1);
        if line.is_empty() {
            continue;
        }
        if let Some((key, value)) = line.split_once(':') {
            let key = key.trim();
            if key == "CAPACITY" {
                capacity = Some(
                    value
                        .trim()
                        .parse::<f64>()
                        .map_err(|e| err(&e.to_string()))?,
                );
            } else if key == "EDGE_WEIGHT_TYPE" && value.trim() != "EUC_2D" {
                return Err(err("only EDGE_WEIGHT_TYPE EUC_2D is read"));
            }
            continue;
        }
        match line {
            "NODE_COORD_SECTION" | "DEMAND_SECTION" | "DEPOT_SECTION" => {
                section = match line {
                    "NODE_COORD_SECTION" => "coord",
                    "DEMAND_SECTION" => "demand",
                    _ => "depot",
                };
                continue;
            }
            "EOF" => break,
            _ => {}
        }
        let f: Vec<f64> = line
            .split_whitespace()
            .map(str::parse::<f64>)
            .collect::<Result<_, _>>()
            .map_err(|e| err(&e.to_string()))?;
        match (section, f.as_slice()) {
            ("coord", [_, x, y]) => coords.push([*x, *y]),
            ("demand", [_, d]) => demand.push(*d),
            ("depot", [d]) if *d > 0.0 => depot = Some(*d as usize),
            ("depot", _) => {}
            _ => return Err(err("unexpected line")),
        }
    }
    if depot != Some(1) || coords.len() != demand.len() || coords.is_empty() {
        return Err(format!(
            "{}: expected the depot at node 1 and one demand per node",
            path.display()
        ));
    }
    let n = coords.len();
    let cost: Vec<Vec<f64>> = (0..n)
        .map(|i| {
            (0..n)
                .map(|j| {
                    let (a, b) = (coords[i], coords[j]);
                    ((a[0] - b[0]).hypot(a[1] - b[1]) + 0.5).floor()
                })
                .collect()
        })
        .collect();
    let capacity = capacity.ok_or_else(|| format!("{}: no CAPACITY", path.display()))?;
    let mut inst = Instance::cvrp(cost, demand, capacity);
    inst.coords = Some(coords.clone());
    Ok((inst, coords))
}

/// A generic instance from JSON (see the module docs).
fn read_json(path: &Path) -> Result<Instance, String> {
    let text = std::fs::read_to_string(path).map_err(|e| format!("{}: {e}", path.display()))?;
    let v: Value = serde_json::from_str(&text).map_err(|e| format!("{}: {e}", path.display()))?;
    let err = |k: &str| format!("{}: key {k}: missing or not numbers", path.display());
    let cost: Vec<Vec<f64>> = v
        .get("cost")
        .and_then(Value::as_array)
        .ok_or_else(|| err("cost"))?
        .iter()
        .map(|row| {
            row.as_array()
                .map(|r| r.iter().map(|x| x.as_f64().unwrap_or(f64::NAN)).collect())
                .unwrap_or_default()
        })
        .collect();
    let n = cost.len();
    let vector = |k: &str| -> Result<Vec<f64>, String> {
        match v.get(k) {
            None | Some(Value::Null) => Ok(vec![0.0; n]),
            Some(a) => a
                .as_array()
                .map(|a| a.iter().map(|x| x.as_f64().unwrap_or(f64::NAN)).collect())
                .ok_or_else(|| err(k)),
        }
    };
    let scalar = |k: &str| -> Result<Option<f64>, String> {
        match v.get(k) {
            None | Some(Value::Null) => Ok(None),
            Some(x) => x.as_f64().map(Some).ok_or_else(|| err(k)),
        }
    };
    let coords = match v.get("xy") {
        None | Some(Value::Null) => None,
        Some(a) => Some(
            a.as_array()
                .ok_or_else(|| err("xy"))?
                .iter()
                .map(|p| match p.as_array().map(Vec::as_slice) {
                    Some([x, y]) => Ok([
                        x.as_f64().ok_or_else(|| err("xy"))?,
                        y.as_f64().ok_or_else(|| err("xy"))?,
                    ]),
                    _ => Err(err("xy")),
                })
                .collect::<Result<Vec<_>, _>>()?,
        ),
    };
    if cost.iter().any(|r| r.len() != n) {
        return Err(format!("{}: cost is not a square matrix", path.display()));
    }
    Ok(Instance {
        n,
        cost: cost.into_iter().flatten().collect(),
        service: vector("service")?,
        demand: vector("demand")?,
        node_items: vec![0; n],
        arc_items: None,
        route_items: 0,
        capacity: scalar("capacity")?,
        max_route_cost: scalar("max_route_cost")?,
        max_items: None,
        route_gap: scalar("route_gap")?.unwrap_or(0.0),
        coords,
    })
}

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let mut seeds: u64 = 1;
    let mut cfg = PlannerConfig::default();
    let mut files: Vec<(String, PathBuf, bool)> = Vec::new();
    let mut it = args.iter();
    let number = |x: Option<&String>, what: &str| -> u64 {
        match x.and_then(|s| s.parse().ok()) {
            Some(v) => v,
            None => {
                eprintln!("bench_cvrp: {what} needs a number");
                std::process::exit(2);
            }
        }
    };
    while let Some(a) = it.next() {
        match a.as_str() {
            "--seeds" => seeds = number(it.next(), "--seeds"),
            "--iterations" => cfg.iterations = number(it.next(), "--iterations") as usize,
            "--particles" => cfg.particles = number(it.next(), "--particles") as usize,
            "--json" | "--vrp" => match it.next() {
                Some(p) => {
                    let path = PathBuf::from(p);
                    let name = path
                        .file_stem()
                        .map_or_else(|| p.clone(), |s| s.to_string_lossy().into_owned());
                    files.push((name, path, a == "--json"));
                }
                None => {
                    eprintln!("bench_cvrp: {a} needs a file");
                    std::process::exit(2);
                }
            },
            other => {
                eprintln!("bench_cvrp: unknown argument {other}");
                std::process::exit(2);
            }
        }
    }
    if files.is_empty() {
        for name in CVRPLIB {
            let local = repo_root()
                .join("tools/data/cvrp")
                .join(format!("{name}.vrp"));
            let shared = repo_root()
                .join("../shared/benchmarks/cvrp")
                .join(format!("{name}.vrp"));
            let path = if local.exists() { local } else { shared };
            files.push((name.to_string(), path, false));
        }
    }
    for (name, path, is_json) in files {
        let inst = if is_json {
            read_json(&path)
        } else {
            read_vrp(&path).map(|(i, _)| i)
        };
        let inst = match inst {
            Ok(i) => i,
            Err(e) => {
                eprintln!("bench_cvrp: {e}");
                std::process::exit(2);
            }
        };
        for seed in 1..=seeds {
            let c = PlannerConfig {
                seed,
                ..cfg.clone()
            };
            reset_peak_memory();
            let cpu0 = cpu_ms();
            let start = Instant::now();
            // CPU time when the initial population is educated (the
            // solver reports progress 0 then).
            let mut init_cpu = 0.0;
            let got = vrp::solve(&inst, &c, &mut |done, _| {
                if done == 0 {
                    init_cpu = cpu_ms() - cpu0;
                }
            });
            let ms = start.elapsed().as_secs_f64() * 1000.0;
            let cpu = cpu_ms() - cpu0;
            match got {
                Ok(sol) => println!(
                    "{}",
                    json!({
                        "instance": name, "n": inst.n, "seed": seed, "cost": sol.cost,
                        "routes": sol.routes.len(), "ms": ms, "cpu_ms": cpu,
                        "init_cpu_ms": init_cpu,
                        "convergence": sol.convergence.iter().step_by((c.iterations / 10).max(1)).collect::<Vec<_>>(),
                        "peak_mb": peak_memory_mb(),
                        "particles": c.particles, "iterations": c.iterations,
                        "solution": sol.routes,
                    })
                ),
                Err(e) => {
                    eprintln!("bench_cvrp: {name}: {e}");
                    std::process::exit(2);
                }
            }
        }
    }
}
