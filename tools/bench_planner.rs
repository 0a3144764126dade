//! Planner benchmark: speed and quality of the order optimiser and the
//! planning pipeline (release build):
//!
//! ```text
//! cargo run --release --example bench_planner -- [--export FILE] [--seeds N]
//! ```
//!
//! Prints one JSON object per line on stdout (our results) and, with
//! `--export`, writes every instance (points or cost matrix) to FILE so that
//! `tools/bench_planner.py` can give the very same instances to OR-Tools and
//! fast-tsp. Time is measured here, around the calls; peak memory is the
//! process's VmHWM (reset before each run through /proc/self/clear_refs).
//!
//! Instances: TSPLIB eil51, berlin52, st70, kroA100 (EUC_2D: each edge
//! rounded to the nearest integer), 1000 seeded random points in 700 m x
//! 700 m, and the paper scenarios `missions/paper-30.json` and
//! `missions/paper-30-obstacles.json` (30 seeded points when absent), plus
//! the leg planners compared on the obstacle scenario.

#[path = "bench_util.rs"]
mod bench_util;
use bench_util::{cpu_ms, peak_memory_mb, reset_peak_memory};

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde_json::{json, Value};
use sprayplan::plan::legs;
use sprayplan::plan::order::{self, DenseCosts};
use sprayplan::plan::pipeline;
use sprayplan::plan::world::World;
use sprayplan::scenario::{
    self, LegPlannerKind, Mode, Overrides, PlannerConfig, Problem, SourceKind,
};
use std::path::{Path, PathBuf};
use std::time::Instant;

const TSPLIB: [(&str, f64); 4] = [
    ("eil51", 426.0),
    ("berlin52", 7542.0),
    ("st70", 675.0),
    ("kroA100", 21282.0),
];
const RANDOM_POINTS: usize = 1000;
const RANDOM_SEED: u64 = 2026;

fn repo_root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

/// NODE_COORD_SECTION of a TSPLIB file.
fn read_tsplib(path: &Path) -> Result<Vec<[f64; 2]>, String> {
    let text = std::fs::read_to_string(path).map_err(|e| format!("{}: {e}", path.display()))?;
    let mut points = Vec::new();
    let mut inside = false;
    for (lineno, line) in text.lines().enumerate() {
        let line = line.trim();
        if line.starts_with("NODE_COORD_SECTION") {
            inside = true;
            continue;
        }
        if line == "EOF" {
            break;
        }
        if inside && !line.is_empty() {
            let f: Vec<f64> = line
                .split_whitespace()
                .map(|x| x.parse::<f64>())
                .collect::<Result<_, _>>()
                .map_err(|e| format!("{}:{}: {e}", path.display(), lineno + 1))?;
            match f.as_slice() {
                [_, x, y] => points.push([*x, *y]),
                _ => {
                    return Err(format!(
                        "{}:{}: expected 3 numbers",
                        path.display(),
                        lineno + 1
                    ))
                }
            }
        }
    }
    Ok(points)
}

fn tsplib_costs(points: &[[f64; 2]]) -> DenseCosts {
    DenseCosts::from_fn(points.len(), |i, j| {
        let (a, b) = (points[i], points[j]);
        ((a[0] - b[0]).hypot(a[1] - b[1]) + 0.5).floor()
    })
}

/// Runs `f`: its result, wall time (ms), peak memory (MB) and CPU time (ms).
/// On a busy machine the CPU time is the fairer figure.
fn timed<T>(f: impl FnOnce() -> T) -> (T, f64, f64, f64) {
    reset_peak_memory();
    let cpu0 = cpu_ms();
    let start = Instant::now();
    let out = f();
    let ms = start.elapsed().as_secs_f64() * 1000.0;
    (out, ms, peak_memory_mb(), cpu_ms() - cpu0)
}

fn emit(v: &Value) {
    println!("{v}");
}

fn load_problem(path: &Path) -> Option<Problem> {
    let text = std::fs::read_to_string(path).ok()?;
    let kind = SourceKind::from_path(path, &text);
    match scenario::parse(&text, kind, &Overrides::default()) {
        Ok(p) => Some(p),
        Err(e) => {
            eprintln!("{}: {e}", path.display());
            None
        }
    }
}

/// 30 seeded points in 700 m x 700 m with home at (10, 10).
fn fallback_points() -> Vec<[f64; 2]> {
    let mut rng = ChaCha8Rng::seed_from_u64(30);
    std::iter::once([10.0, 10.0])
        .chain((0..30).map(|_| [rng.random_range(0.0..700.0), rng.random_range(0.0..700.0)]))
        .collect()
}

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let mut export: Option<PathBuf> = None;
    let mut seeds: u64 = 10;
    let mut it = args.iter();
    while let Some(a) = it.next() {
        match a.as_str() {
            "--export" => export = it.next().map(PathBuf::from),
            "--seeds" => seeds = it.next().and_then(|s| s.parse().ok()).unwrap_or(seeds),
            other => {
                eprintln!("bench_planner: unknown argument {other}");
                std::process::exit(2);
            }
        }
    }
    let cfg = PlannerConfig::default();
    let mut instances: Vec<Value> = Vec::new();

    // TSPLIB.
    let dir = repo_root().join("../shared/benchmarks/tsplib");
    for (name, optimum) in TSPLIB {
        let points = match read_tsplib(&dir.join(format!("{name}.tsp"))) {
            Ok(p) => p,
            Err(e) => {
                eprintln!("bench_planner: {e}");
                continue;
            }
        };
        let costs = tsplib_costs(&points);
        for (mode, memetic) in [("full", true), ("paper", false)] {
            let (r, ms, mb, cpu) = timed(|| order::optimise(&costs, &cfg, memetic, &mut |_, _| {}));
            // Other seeds: how often the optimum is reached, and the worst time.
            let mut hits = usize::from((r.length - optimum).abs() < 0.5);
            let mut worst_cpu = cpu;
            for seed in 2..=seeds {
                let c = PlannerConfig {
                    seed,
                    ..cfg.clone()
                };
                let (o, _, _, t) = timed(|| order::optimise(&costs, &c, memetic, &mut |_, _| {}));
                hits += usize::from((o.length - optimum).abs() < 0.5);
                worst_cpu = worst_cpu.max(t);
            }
            emit(&json!({
                "instance": name, "n": points.len(), "mode": mode, "length": r.length,
                "optimum": optimum, "gap_pct": (r.length / optimum - 1.0) * 100.0,
                "ms": ms, "peak_mb": mb, "seeds": seeds, "optimum_hits": hits,
                "worst_cpu_ms": worst_cpu, "cpu_ms": cpu,
            }));
        }
        instances.push(json!({"name": name, "metric": "tsplib", "points": points}));
    }

    // 1000 random points.
    let mut rng = ChaCha8Rng::seed_from_u64(RANDOM_SEED);
    let points: Vec<[f64; 2]> = (0..RANDOM_POINTS)
        .map(|_| [rng.random_range(0.0..700.0), rng.random_range(0.0..700.0)])
        .collect();
    let name = format!("random{RANDOM_POINTS}");
    for (mode, memetic) in [("full", true), ("paper", false)] {
        let (r, ms, mb, cpu) = timed(|| {
            let costs = DenseCosts::euclidean(&points);
            order::optimise(&costs, &cfg, memetic, &mut |_, _| {})
        });
        emit(&json!({
            "instance": name, "n": points.len(), "mode": mode, "length": r.length,
            "ms": ms, "peak_mb": mb, "cpu_ms": cpu,
        }));
    }
    instances.push(json!({"name": name, "metric": "euclid", "points": points}));

    // The paper scenarios through the whole pipeline.
    for file in ["paper-30.json", "paper-30-obstacles.json"] {
        let path = repo_root().join("missions").join(file);
        let stem = file.trim_end_matches(".json");
        let Some(problem) = load_problem(&path) else {
            if file == "paper-30.json" {
                let pts = fallback_points();
                let costs = DenseCosts::euclidean(&pts);
                let (r, ms, mb, cpu) =
                    timed(|| order::optimise(&costs, &cfg, true, &mut |_, _| {}));
                emit(
                    &json!({"instance": "paper-30-generated", "n": pts.len(), "mode": "full",
                    "length": r.length, "ms": ms, "peak_mb": mb, "cpu_ms": cpu}),
                );
                instances
                    .push(json!({"name": "paper-30-generated", "metric": "euclid", "points": pts}));
            }
            continue;
        };
        for mode in [Mode::Full, Mode::Paper] {
            let mut p = problem.clone();
            p.planner.mode = mode;
            let (r, ms, mb, cpu) = timed(|| pipeline::plan(&p, &mut |_, _| {}));
            match r {
                Ok(plan) => emit(&json!({
                    "instance": stem, "n": problem.spray_points.len() + 1,
                    "mode": if mode == Mode::Full { "full" } else { "paper" },
                    "length": plan.length_m, "ms": ms, "peak_mb": mb, "cpu_ms": cpu,
                    "detoured_legs": plan.legs.iter().filter(|l| l.detoured).count(),
                    "fitness": plan.fitness.f,
                })),
                Err(e) => eprintln!("bench_planner: {stem}: {e}"),
            }
        }
        // The instance for the other solvers: the real leg costs.
        let world = World::new(&problem);
        let points: Vec<_> = std::iter::once(problem.home)
            .chain(problem.spray_points.iter().map(|s| s.at))
            .collect();
        let ids: Vec<String> = std::iter::once("home".to_string())
            .chain(problem.spray_points.iter().map(|s| s.id.clone()))
            .collect();
        let radius = problem.vehicle.waypoint_radius;
        if let Ok(world) = world {
            let (vis, vis_ms, _, _) =
                timed(|| legs::all_pairs(&world, &points, &ids, &problem.planner, radius));
            if let Ok(vis) = vis {
                let n = vis.n();
                let matrix: Vec<Vec<f64>> = (0..n)
                    .map(|i| (0..n).map(|j| vis.cost(i, j)).collect())
                    .collect();
                instances.push(json!({"name": stem, "metric": "matrix", "matrix": matrix}));
                if vis.detour_count() > 0 {
                    // Obstacle legs: grid A* with shortening against the exact planner.
                    let grid_cfg = PlannerConfig {
                        leg_planner: LegPlannerKind::Grid,
                        ..problem.planner.clone()
                    };
                    let (grid, grid_ms, _, _) =
                        timed(|| legs::all_pairs(&world, &points, &ids, &grid_cfg, radius));
                    if let Ok(grid) = grid {
                        let mut worst: f64 = 0.0;
                        let mut sum = 0.0;
                        let mut count = 0usize;
                        for i in 0..n {
                            for j in i + 1..n {
                                if vis.detoured(i, j) || grid.detoured(i, j) {
                                    let ratio = grid.cost(i, j) / vis.cost(i, j) - 1.0;
                                    worst = worst.max(ratio);
                                    sum += ratio;
                                    count += 1;
                                }
                            }
                        }
                        emit(&json!({
                            "instance": format!("{stem}-legs"), "detoured_pairs": count,
                            "visibility_ms": vis_ms, "grid_ms": grid_ms,
                            "grid_resolution": grid_cfg.grid_resolution,
                            "grid_worst_excess_pct": worst * 100.0,
                            "grid_mean_excess_pct": if count > 0 { sum / count as f64 * 100.0 } else { 0.0 },
                        }));
                    }
                }
            }
        }
    }

    if let Some(path) = export {
        let text = serde_json::to_string(&json!({ "instances": instances }))
            .unwrap_or_else(|_| "{}".to_string());
        if let Err(e) = std::fs::write(&path, text) {
            eprintln!("bench_planner: {}: {e}", path.display());
            std::process::exit(1);
        }
    }
}
