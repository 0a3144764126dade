use super::*;
use proptest::prelude::*;
use rand::seq::SliceRandom;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// Random points in a square, the depot at index 0, an asymmetric twist
/// on the depot arcs (takeoff and landing), dwell, demand and items.
fn random_instance(customers: usize, seed: u64) -> Instance {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let n = customers + 1;
    let pts: Vec<[f64; 2]> = (0..n)
        .map(|_| [rng.random_range(0.0..100.0), rng.random_range(0.0..100.0)])
        .collect();
    let takeoff = rng.random_range(0.0..20.0);
    let landing = rng.random_range(0.0..20.0);
    let mut cost = Vec::with_capacity(n * n);
    for i in 0..n {
        for j in 0..n {
            let d = (pts[i][0] - pts[j][0]).hypot(pts[i][1] - pts[j][1]);
            cost.push(match (i, j) {
                (0, 0) => 0.0,
                (0, _) => d + takeoff,
                (_, 0) => d + landing,
                _ => d,
            });
        }
    }
    let service: Vec<f64> = (0..n)
        .map(|i| {
            if i == 0 {
                0.0
            } else {
                rng.random_range(0.0..10.0)
            }
        })
        .collect();
    let demand: Vec<f64> = (0..n)
        .map(|i| {
            if i == 0 {
                0.0
            } else {
                rng.random_range(0.5..4.0)
            }
        })
        .collect();
    let node_items: Vec<u32> = (0..n).map(|i| if i == 0 { 0 } else { 4 }).collect();
    let arc_items: Vec<u32> = (0..n * n)
        .map(|_| u32::from(rng.random_range(0..10) == 0))
        .collect();
    // The largest single-customer route, so that every customer fits.
    let worst_alone = (1..n)
        .map(|v| cost[v] + cost[v * n] + service[v])
        .fold(0.0f64, f64::max);
    Instance {
        n,
        cost,
        service,
        demand,
        node_items,
        arc_items: Some(arc_items),
        route_items: 3,
        capacity: Some(rng.random_range(4.0..10.0)),
        max_route_cost: Some(worst_alone * rng.random_range(1.05..1.6)),
        max_items: Some(rng.random_range(13..30)),
        route_gap: rng.random_range(0.0..50.0),
        coords: Some(pts),
    }
}

fn cfg(seed: u64) -> PlannerConfig {
    PlannerConfig {
        seed,
        particles: 10,
        iterations: 20,
        ..PlannerConfig::default()
    }
}

/// Every way of cutting `giant` into consecutive feasible routes: the
/// least objective (None when no cutting is feasible).
fn brute_force_cuts(inst: &Instance, giant: &[usize]) -> Option<f64> {
    let m = giant.len();
    let mut best: Option<f64> = None;
    for mask in 0u32..(1 << m.saturating_sub(1)) {
        let mut routes = Vec::new();
        let mut start = 0;
        for k in 1..m {
            if mask & (1 << (k - 1)) != 0 {
                routes.push(giant[start..k].to_vec());
                start = k;
            }
        }
        routes.push(giant[start..].to_vec());
        if routes.iter().all(|r| inst.route_feasible(r)) {
            let c = inst.objective(&routes);
            if best.is_none_or(|b| c < b) {
                best = Some(c);
            }
        }
    }
    best
}

/// All permutations of `items` (Heap's algorithm).
fn permutations(items: &[usize]) -> Vec<Vec<usize>> {
    let mut out = vec![items.to_vec()];
    let mut cur = items.to_vec();
    let k = cur.len();
    let mut c = vec![0usize; k];
    let mut i = 0;
    while i < k {
        if c[i] < i {
            if i % 2 == 0 {
                cur.swap(0, i);
            } else {
                cur.swap(c[i], i);
            }
            out.push(cur.clone());
            c[i] += 1;
            i = 0;
        } else {
            c[i] = 0;
            i += 1;
        }
    }
    out
}

/// The optimum over all partitions into routes and all orders in each
/// route: every permutation, every cutting.
fn brute_force_optimum(inst: &Instance) -> Option<f64> {
    let customers: Vec<usize> = (1..inst.n).collect();
    permutations(&customers)
        .iter()
        .filter_map(|g| brute_force_cuts(inst, g))
        .fold(None, |b: Option<f64>, c| Some(b.map_or(c, |b| b.min(c))))
}

fn assert_valid(inst: &Instance, sol: &Solution) {
    let mut seen = vec![0usize; inst.n];
    for r in &sol.routes {
        assert!(!r.is_empty(), "empty route in {:?}", sol.routes);
        for &v in r {
            assert!(v >= 1 && v < inst.n, "node {v} in {:?}", sol.routes);
            seen[v] += 1;
        }
        let s = inst.route_stats(r);
        if let Some(c) = inst.capacity {
            assert!(s.load <= c, "route {r:?}: load {} > {c}", s.load);
        }
        if let Some(m) = inst.max_route_cost {
            assert!(s.cost() <= m, "route {r:?}: cost {} > {m}", s.cost());
        }
        if let Some(m) = inst.max_items {
            assert!(
                s.items <= u64::from(m),
                "route {r:?}: {} items > {m}",
                s.items
            );
        }
    }
    assert!(
        seen[1..].iter().all(|&k| k == 1),
        "not every customer exactly once: {:?}",
        sol.routes
    );
    let cost = inst.objective(&sol.routes);
    assert!(
        (cost - sol.cost).abs() <= 1e-9 * cost.max(1.0),
        "{cost} vs {}",
        sol.cost
    );
}

#[test]
fn split_is_the_best_cutting_of_the_giant_tour() {
    for seed in 0..60u64 {
        let m = 2 + (seed as usize % 9);
        let inst = random_instance(m, seed);
        let mut giant: Vec<usize> = (1..=m).collect();
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        rand::seq::SliceRandom::shuffle(&mut giant[..], &mut rng);
        let best = brute_force_cuts(&inst, &giant).expect("each customer fits alone");
        let got = split(&inst, &giant).expect("a feasible split");
        assert_valid(&inst, &got);
        assert!(
            (got.cost - best).abs() < 1e-9,
            "seed {seed}: split {} vs brute force {best}",
            got.cost
        );
        // Routes are consecutive pieces of the giant tour, in its order.
        assert_eq!(got.routes.concat(), giant);
    }
}

#[test]
fn split_with_no_limits_and_no_gap_is_one_route_on_a_metric() {
    // Without limits one route never costs more than two (triangle
    // inequality through the depot), so the split keeps the whole tour.
    let mut inst = random_instance(8, 3);
    inst.capacity = None;
    inst.max_route_cost = None;
    inst.max_items = None;
    inst.arc_items = None;
    inst.route_gap = 0.0;
    let giant: Vec<usize> = (1..=8).collect();
    let got = split(&inst, &giant).expect("feasible");
    assert_eq!(got.routes, vec![giant]);
}

#[test]
fn split_refuses_what_is_not_a_permutation_of_the_customers() {
    let inst = random_instance(5, 1);
    assert!(split(&inst, &[1, 2, 3, 4]).is_none());
    assert!(split(&inst, &[1, 2, 3, 4, 4]).is_none());
    assert!(split(&inst, &[0, 1, 2, 3, 4]).is_none());
    assert!(split(&inst, &[1, 2, 3, 4, 6]).is_none());
    assert!(split(&inst, &[5, 4, 3, 2, 1]).is_some());
}

#[test]
fn solve_finds_the_brute_force_optimum_on_tiny_instances() {
    for seed in 0..24u64 {
        let m = 1 + (seed as usize % 7);
        let inst = random_instance(m, 1000 + seed);
        let best = brute_force_optimum(&inst).expect("feasible");
        let got = solve(&inst, &cfg(seed), &mut |_, _| {}).expect("solvable");
        assert_valid(&inst, &got);
        assert!(
            (got.cost - best).abs() < 1e-9 * best.max(1.0),
            "seed {seed}, {m} customers: {} vs optimum {best}",
            got.cost
        );
    }
}

#[test]
fn reversed_routes_are_costed_on_the_reversed_arcs() {
    // A one-way street: 1 -> 2 -> 3 is cheap, the reverse expensive; the
    // depot arcs are symmetric. The solver must fly the cheap direction.
    let n = 4;
    let mut cost = vec![50.0; n * n];
    for i in 0..n {
        cost[i * n + i] = 0.0;
    }
    for (a, b) in [(1, 2), (2, 3)] {
        cost[a * n + b] = 1.0;
    }
    for v in 1..n {
        cost[v] = 10.0;
        cost[v * n] = 10.0;
    }
    let inst = Instance {
        n,
        cost,
        service: vec![0.0; n],
        demand: vec![1.0; n],
        node_items: vec![0; n],
        arc_items: None,
        route_items: 0,
        capacity: None,
        max_route_cost: None,
        max_items: None,
        route_gap: 0.0,
        coords: None,
    };
    let got = solve(&inst, &cfg(1), &mut |_, _| {}).expect("solvable");
    assert_eq!(got.routes, vec![vec![1, 2, 3]]);
    assert!((got.cost - 22.0).abs() < 1e-12, "{}", got.cost);
}

#[test]
fn same_seed_same_solution() {
    let inst = random_instance(60, 5);
    let a = solve(&inst, &cfg(7), &mut |_, _| {}).expect("solvable");
    let b = solve(&inst, &cfg(7), &mut |_, _| {}).expect("solvable");
    assert_eq!(a, b);
    assert_valid(&inst, &a);
}

/// The local search's arc pre-filter only skips moves the bound refuses:
/// from the same start, with the same penalties and random order, the
/// local optimum is the same with and without it (depot arcs asymmetric,
/// and on some instances the arcs between customers too, so that reversed
/// pieces cost other arcs), and it skips bounds.
#[test]
fn the_arc_prefilter_keeps_the_same_local_optimum() {
    let mut skipped = 0;
    for seed in 0..80u64 {
        let mut inst = random_instance(40, seed);
        if seed % 4 == 0 {
            // A turnaround dear enough that emptying a route pays.
            inst.route_gap *= 8.0;
        }
        if seed % 2 == 1 {
            let n = inst.n;
            let mut rng = ChaCha8Rng::seed_from_u64(seed + 1000);
            for i in 1..n {
                for j in 1..n {
                    if i != j {
                        inst.cost[i * n + j] += rng.random_range(0.0..15.0);
                    }
                }
            }
        }
        let neigh = search::neighbours(&inst, 10);
        let mut order: Vec<usize> = (1..inst.n).collect();
        order.shuffle(&mut ChaCha8Rng::seed_from_u64(seed));
        let start: Vec<Vec<usize>> = order.chunks(4).map(<[usize]>::to_vec).collect();
        let pen = ls::Penalty {
            load: 5.0,
            cost: 2.0,
            items: 3.0,
        };
        let run = |prefilter: bool| {
            let mut search = ls::LocalSearch::new(&inst, &neigh);
            search.prefilter = prefilter;
            let routes = search.run(&start, pen, &mut ChaCha8Rng::seed_from_u64(seed));
            (routes, search.evals, search.moves)
        };
        let (with, evals_with, moves) = run(true);
        let (without, evals_without, _) = run(false);
        assert_eq!(with, without, "seed {seed}");
        assert!(moves > 0, "seed {seed}: no move made");
        skipped += evals_without - evals_with;
    }
    assert!(
        skipped > 10_000,
        "the pre-filter skipped only {skipped} bounds"
    );
}

#[test]
fn convergence_has_one_entry_per_iteration_and_never_rises() {
    let inst = random_instance(40, 9);
    let mut calls = Vec::new();
    let got = solve(&inst, &cfg(2), &mut |d, t| calls.push((d, t))).expect("solvable");
    assert_eq!(got.convergence.len(), 21);
    assert!(got.convergence.windows(2).all(|w| w[1] <= w[0]));
    assert_eq!(got.convergence.last().copied(), Some(got.cost));
    assert_eq!(calls, (0..=20).map(|d| (d, 20)).collect::<Vec<_>>());
}

/// `got` costs less than 0.8 of Prins' split of the identity giant tour.
fn assert_beats_its_first_split(inst: &Instance, got: &Solution) {
    let identity: Vec<usize> = (1..inst.n).collect();
    let plain = split(inst, &identity).expect("feasible");
    assert!(
        got.cost < plain.cost * 0.8,
        "{} vs {}",
        got.cost,
        plain.cost
    );
}

#[test]
fn the_search_improves_on_the_split_of_its_first_giant_tour() {
    let inst = random_instance(80, 11);
    let got = solve(&inst, &cfg(1), &mut |_, _| {}).expect("solvable");
    assert_beats_its_first_split(&inst, &got);
}

#[test]
fn granular_lists_are_the_nearest_in_order_ties_by_index() {
    // Points on a 5 x 8 grid, rounded distances: many ties.
    let pts: Vec<(f64, f64)> = (0..41)
        .map(|i| (f64::from(i % 5), f64::from(i / 5)))
        .collect();
    let cost: Vec<Vec<f64>> = pts
        .iter()
        .map(|a| {
            pts.iter()
                .map(|b| (a.0 - b.0).hypot(a.1 - b.1).round())
                .collect()
        })
        .collect();
    let inst = Instance::cvrp(cost, vec![1.0; 41], 10.0);
    for k in [0, 1, 7, 12, 16, 39, 40, 80] {
        let got = search::neighbours(&inst, k);
        assert!(got[0].is_empty());
        for (u, list) in got.iter().enumerate().skip(1) {
            let mut row: Vec<(f64, usize)> = (1..inst.n)
                .filter(|&v| v != u)
                .map(|v| (inst.c(u, v) + inst.c(v, u), v))
                .collect();
            row.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)));
            let want: Vec<usize> = row.iter().take(k).map(|p| p.1).collect();
            assert_eq!(list, &want, "node {u}, k = {k}");
        }
    }
}

#[test]
fn a_large_job_is_valid_and_far_better_than_its_plain_split() {
    // Above 120 nodes only the best initial particles are educated, above
    // 500 the granular lists are shorter, the budget is its minimum: all of
    // that on the default settings.
    let inst = random_instance(610, 21);
    let cfg = PlannerConfig {
        seed: 3,
        ..PlannerConfig::default()
    };
    let mut last = 0;
    let got = solve(&inst, &cfg, &mut |d, _| last = d).expect("solvable");
    assert_eq!(last, cfg.iterations);
    assert_valid(&inst, &got);
    assert_beats_its_first_split(&inst, &got);
}

/// From 151 to 301 nodes (150 to 300 spray points) the educations are
/// capped by one amount of local-search work, whatever the routes'
/// lengths: a 300-point job is not planned with the smaller budget of
/// larger ones.
#[test]
fn jobs_of_150_to_300_points_share_one_work_cap() {
    use search::{budget, Budget};
    let cap = |n: usize| match budget(n) {
        Budget::Capped(educations, work) => Some((educations, work)),
        Budget::Educations(_) => None,
    };
    let (at151, work) = cap(151).expect("capped at 151 nodes");
    for n in [200, 261, 300, 301] {
        let (educations, w) = cap(n).unwrap_or_else(|| panic!("{n} nodes not capped"));
        assert_eq!(w, work, "{n} nodes");
        assert!(educations < at151, "{n} nodes: {educations} educations");
    }
    assert!(cap(150).is_none() && cap(302).is_none());
}

/// On the capped budget (a 160-point job, default settings) the same seed
/// gives the same sorties, and they are valid.
#[test]
fn same_seed_same_solution_on_the_capped_budget() {
    let inst = random_instance(160, 8);
    let cfg = PlannerConfig {
        seed: 4,
        ..PlannerConfig::default()
    };
    let a = solve(&inst, &cfg, &mut |_, _| {}).expect("solvable");
    let b = solve(&inst, &cfg, &mut |_, _| {}).expect("solvable");
    assert_eq!(a, b);
    assert_valid(&inst, &a);
    assert_beats_its_first_split(&inst, &a);
}

#[test]
fn a_node_infeasible_alone_is_named() {
    let mut inst = random_instance(6, 2);
    inst.demand[4] = 100.0;
    assert_eq!(
        solve(&inst, &cfg(1), &mut |_, _| {}),
        Err(VrpError::Demand {
            node: 4,
            demand: 100.0,
            capacity: inst.capacity.unwrap_or(0.0)
        })
    );
    let mut inst = random_instance(6, 2);
    inst.service[3] = 1e6;
    let err = solve(&inst, &cfg(1), &mut |_, _| {}).unwrap_err();
    assert!(
        matches!(err, VrpError::RouteCost { node: 3, .. }),
        "{err:?}"
    );
    assert!(err.to_string().starts_with("node 3: its route alone costs"));
    let mut inst = random_instance(6, 2);
    inst.node_items[2] = 1000;
    let err = solve(&inst, &cfg(1), &mut |_, _| {}).unwrap_err();
    assert!(matches!(err, VrpError::Items { node: 2, .. }), "{err:?}");
    assert!(split(&inst, &[1, 2, 3, 4, 5, 6]).is_none());
}

#[test]
fn malformed_instances_are_refused_with_the_reason() {
    let base = random_instance(4, 1);
    let mut a = base.clone();
    a.cost.pop();
    assert!(
        matches!(solve(&a, &cfg(1), &mut |_, _| {}), Err(VrpError::Instance(m)) if m.contains("cost has 24 entries"))
    );
    let mut b = base.clone();
    b.cost[7] = f64::NAN;
    assert!(
        matches!(solve(&b, &cfg(1), &mut |_, _| {}), Err(VrpError::Instance(m)) if m.contains("arc 1 -> 2"))
    );
    let mut c = base.clone();
    c.demand[2] = -1.0;
    assert!(
        matches!(solve(&c, &cfg(1), &mut |_, _| {}), Err(VrpError::Instance(m)) if m.contains("demand of node 2"))
    );
    let mut d = base;
    d.capacity = Some(0.0);
    assert!(
        matches!(solve(&d, &cfg(1), &mut |_, _| {}), Err(VrpError::Instance(m)) if m.contains("capacity"))
    );
}

#[test]
fn no_customers_is_an_empty_solution() {
    let inst = Instance::cvrp(vec![vec![0.0]], vec![0.0], 10.0);
    let got = solve(&inst, &cfg(1), &mut |_, _| {}).expect("solvable");
    assert!(got.routes.is_empty());
    assert_eq!(got.cost, 0.0);
    assert_eq!(split(&inst, &[]).map(|s| s.routes), Some(Vec::new()));
}

#[test]
fn a_cvrplib_instance_reaches_its_optimum() {
    // A-n32-k5 (Augerat), optimum 784 on TSPLIB-rounded distances.
    let text = include_str!("../../../tools/data/cvrp/A-n32-k5.vrp");
    let mut coords = Vec::new();
    let mut demand = Vec::new();
    let mut section = "";
    for line in text.lines().map(str::trim) {
        match line {
            "NODE_COORD_SECTION" | "DEMAND_SECTION" | "DEPOT_SECTION" => {
                section = line;
                continue;
            }
            _ => {}
        }
        let f: Vec<f64> = line
            .split_whitespace()
            .filter_map(|x| x.parse().ok())
            .collect();
        match (section, f.as_slice()) {
            ("NODE_COORD_SECTION", [_, x, y]) => coords.push([*x, *y]),
            ("DEMAND_SECTION", [_, d]) => demand.push(*d),
            _ => {}
        }
    }
    assert_eq!(coords.len(), 32);
    let cost: Vec<Vec<f64>> = coords
        .iter()
        .map(|a: &[f64; 2]| {
            coords
                .iter()
                .map(|b| ((a[0] - b[0]).hypot(a[1] - b[1]) + 0.5).floor())
                .collect()
        })
        .collect();
    let mut inst = Instance::cvrp(cost, demand, 100.0);
    let got = solve(&inst, &PlannerConfig::default(), &mut |_, _| {}).expect("solvable");
    assert_valid(&inst, &got);
    assert_eq!(got.cost, 784.0);
    // With the coordinates (SWAP* and the polar route crossover): the
    // optimum too, and the same seed gives the same routes.
    inst.coords = Some(coords);
    let a = solve(&inst, &PlannerConfig::default(), &mut |_, _| {}).expect("solvable");
    let b = solve(&inst, &PlannerConfig::default(), &mut |_, _| {}).expect("solvable");
    assert_valid(&inst, &a);
    assert_eq!(a.cost, 784.0);
    assert_eq!(a, b);
}

#[test]
fn coordinates_of_the_wrong_size_or_not_finite_are_refused() {
    let mut inst = random_instance(5, 1);
    inst.coords = Some(vec![[0.0, 0.0]; 4]);
    let e = solve(&inst, &cfg(1), &mut |_, _| {}).unwrap_err();
    assert_eq!(
        e,
        VrpError::Instance("coords has 4 entries, expected n = 6".into())
    );
    inst.coords = Some(vec![
        [0.0, 0.0],
        [1.0, f64::NAN],
        [0.0, 0.0],
        [0.0, 0.0],
        [0.0, 0.0],
        [0.0, 0.0],
    ]);
    let e = solve(&inst, &cfg(1), &mut |_, _| {}).unwrap_err();
    assert_eq!(
        e,
        VrpError::Instance("coords of node 1 are not finite".into())
    );
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(40))]
    #[test]
    fn every_customer_once_and_every_route_within_its_limits(
        m in 1usize..45,
        seed in 0u64..10_000,
        particles in 1usize..6,
        iterations in 0usize..6,
    ) {
        let inst = random_instance(m, seed);
        let c = PlannerConfig { seed, particles, iterations, ..PlannerConfig::default() };
        let got = solve(&inst, &c, &mut |_, _| {});
        prop_assert!(got.is_ok());
        let got = got.unwrap_or_else(|_| unreachable!());
        assert_valid(&inst, &got);
        prop_assert_eq!(got.convergence.len(), iterations + 1);
    }

    #[test]
    fn split_routes_are_feasible_and_cover_the_tour(
        m in 1usize..60,
        seed in 0u64..10_000,
    ) {
        let inst = random_instance(m, seed);
        let mut giant: Vec<usize> = (1..=m).collect();
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        rand::seq::SliceRandom::shuffle(&mut giant[..], &mut rng);
        let got = split(&inst, &giant);
        prop_assert!(got.is_some());
        let got = got.unwrap_or_else(|| unreachable!());
        assert_valid(&inst, &got);
        prop_assert_eq!(got.routes.concat(), giant);
    }
}
