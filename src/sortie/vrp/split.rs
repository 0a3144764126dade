//! Prins' *Split*: the optimal cutting of a giant tour into routes.
//!
//! Nodes `0..=m` of an auxiliary graph are the cut positions of the giant
//! tour `g[0..m]`; the arc `i -> j` (i < j) is the route `g[i..j]` when it
//! is feasible, weighted by its cost plus the route gap. The shortest path
//! from 0 to `m` (the graph is acyclic, so one pass in order) is the best
//! set of consecutive routes; the gap counted once per route is taken off
//! once at the end (`route_gap × (routes - 1)`).
//!
//! The inner loop extends a route one node at a time and sums in route
//! order, exactly as [`Instance::route_stats`] does, so a route accepted
//! here is feasible by the same arithmetic the checks use. It stops when a
//! lower bound that only grows (load; arcs so far plus service; items so
//! far) is over a limit; a route that is over a limit only because of its
//! way home is skipped, not a reason to stop.

use super::{Instance, Solution};

/// Prins' split of one giant tour (exposed for tests and the lead).
///
/// `giant` lists every customer `1..n` once. `None` when the instance is
/// invalid, `giant` is not such a permutation, or a customer fits in no
/// route (see [`Instance::validate`]).
pub fn split(inst: &Instance, giant: &[usize]) -> Option<Solution> {
    inst.validate().ok()?;
    let mut seen = vec![false; inst.n];
    let permutation = giant.len() + 1 == inst.n
        && giant
            .iter()
            .all(|&v| v >= 1 && v < inst.n && !std::mem::replace(&mut seen[v], true));
    if !permutation {
        return None;
    }
    let routes = split_routes(inst, giant)?;
    let cost = inst.objective(&routes);
    Some(Solution {
        routes,
        cost,
        convergence: Vec::new(),
    })
}

/// The split of a valid giant tour on a validated instance.
pub(crate) fn split_routes(inst: &Instance, giant: &[usize]) -> Option<Vec<Vec<usize>>> {
    let m = giant.len();
    let cap = inst.capacity.unwrap_or(f64::INFINITY);
    let max_cost = inst.max_route_cost.unwrap_or(f64::INFINITY);
    let max_items = inst.max_items.map_or(u64::MAX, u64::from);
    let mut value = vec![f64::INFINITY; m + 1];
    let mut pred = vec![usize::MAX; m + 1];
    value[0] = 0.0;
    for i in 0..m {
        if !value[i].is_finite() {
            continue;
        }
        let mut arcs = 0.0;
        let mut service = 0.0;
        let mut load = 0.0;
        let mut items = u64::from(inst.route_items);
        let mut prev = 0usize;
        for j in i + 1..=m {
            let v = giant[j - 1];
            arcs += inst.c(prev, v);
            items += inst.arc_items_of(prev, v) + u64::from(inst.node_items[v]);
            service += inst.service[v];
            load += inst.demand[v];
            prev = v;
            if load > cap || arcs + service > max_cost || items > max_items {
                break;
            }
            let total = arcs + inst.c(v, 0);
            let cost = total + service;
            let all_items = items + inst.arc_items_of(v, 0);
            if cost > max_cost || all_items > max_items {
                continue;
            }
            let through = value[i] + (cost + inst.route_gap);
            if through < value[j] {
                value[j] = through;
                pred[j] = i;
            }
        }
    }
    if !value[m].is_finite() {
        return None;
    }
    let mut routes = Vec::new();
    let mut j = m;
    while j > 0 {
        let i = pred[j];
        if i >= j {
            return None;
        }
        routes.push(giant[i..j].to_vec());
        j = i;
    }
    routes.reverse();
    Some(routes)
}
