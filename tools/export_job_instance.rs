//! Writes the routing instance of a scenario's sortie planning (leg times
//! from the flight-time model on the exact obstacle legs, dwells, doses,
//! tank, endurance, turnaround) as the generic JSON `tools/bench_cvrp.py
//! --json` runs through our solver and PyVRP:
//!
//! ```text
//! cargo run --release --example export_job_instance -- SCENARIO OUT.json
//! ```
//!
//! It prints the wall time of the leg table and of the time matrix on
//! stderr; with `EXPORT_SOLVE=1` also the solver's on the instance exactly
//! as `sprayplan plan` builds it (mission-item limits included).

use sprayplan::plan::pipeline;
use sprayplan::scenario::{self, Overrides, SourceKind};
use sprayplan::sortie::{stage, time::TimeModel};

fn main() -> Result<(), String> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let [scenario_path, out] = args.as_slice() else {
        return Err("usage: export_job_instance SCENARIO OUT.json".to_string());
    };
    let text =
        std::fs::read_to_string(scenario_path).map_err(|e| format!("{scenario_path}: {e}"))?;
    let kind = SourceKind::from_path(std::path::Path::new(scenario_path), &text);
    let problem = scenario::parse(&text, kind, &Overrides::default())
        .map_err(|e| format!("{scenario_path}: {e}"))?;
    let t0 = std::time::Instant::now();
    let (_, table) = pipeline::world_and_legs(&problem).map_err(|e| e.to_string())?;
    let t1 = std::time::Instant::now();
    let tm = TimeModel::new(&problem.vehicle);
    let (limit, _) = sprayplan::mission::item_limit(problem.vehicle.autopilot, None);
    let inst = stage::instance(&problem, &tm, &table, limit);
    let t2 = std::time::Instant::now();
    eprintln!(
        "leg table {:.0} ms, time matrix {:.0} ms",
        (t1 - t0).as_secs_f64() * 1e3,
        (t2 - t1).as_secs_f64() * 1e3
    );
    if std::env::var_os("EXPORT_SOLVE").is_some() {
        // The solver on the instance exactly as `plan` builds it (with
        // the mission-item limits the JSON does not carry).
        let sol = sprayplan::sortie::vrp::solve(&inst, &problem.planner, &mut |_, _| {})
            .map_err(|e| e.to_string())?;
        eprintln!(
            "solver {:.0} ms: {} routes, objective {:.3}",
            t2.elapsed().as_secs_f64() * 1e3,
            sol.routes.len(),
            sol.cost
        );
    }
    let n = inst.n;
    let cost: Vec<Vec<f64>> = (0..n)
        .map(|i| inst.cost[i * n..(i + 1) * n].to_vec())
        .collect();
    let v = serde_json::json!({
        "name": problem.name,
        "cost": cost,
        "service": inst.service,
        "demand": inst.demand,
        "capacity": inst.capacity,
        "max_route_cost": inst.max_route_cost,
        "route_gap": inst.route_gap,
        "xy": inst.coords,
    });
    std::fs::write(out, v.to_string()).map_err(|e| format!("{out}: {e}"))?;
    eprintln!("{out}: {n} nodes");
    Ok(())
}
