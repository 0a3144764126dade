//! Split and local search on sorties (issue 8): a vehicle-routing solver on
//! a cost matrix, in the paper's frame.
//!
//! - The PSO's random keys (the same particles, eq. 14-15 and the Cauchy
//!   mutation of [`crate::plan::order::pso`]) decode to a *giant tour* of
//!   all customers;
//! - Prins' optimal [`split`] cuts the giant tour into routes (sorties):
//!   the shortest path over the tour's feasible consecutive segments, each
//!   respecting the capacity (tank), the maximum route cost (endurance) and
//!   the maximum mission items;
//! - local search on the routes ([`ls`]): relocate of 1-3 nodes (reversed
//!   or not, also inside a route: Or-opt), swap of 1-2 with 1-2 nodes,
//!   2-opt* between routes (both ways), intra-route 2-opt, SWAP* between
//!   routes whose polar sectors overlap (`ls/swapstar`), on granular
//!   neighbour lists (the 16 nearest customers, 12 above 500 nodes, 80 in a
//!   last search on the best); infeasibility is penalised
//!   during the search with adaptive weights, and a penalised local optimum
//!   that is not feasible is repaired with heavier weights (else re-split);
//! - improved solutions are written back into the particles' keys (the
//!   routes concatenated into a giant tour, keys by rank), as the memetic
//!   PSO does for one tour;
//! - 80 % of the particle moves are a crossover of two personal bests
//!   instead of eq. 14 (beyond the paper: the swarm alone stagnates), half
//!   of them an order crossover of the giant tours, half keeping whole
//!   routes of one parent (those in a random polar arc around the depot)
//!   and the other customers in the other's order;
//! - the budget: a number of educations scaled by n, from 151 to 301 nodes
//!   capped by the local search's work (granular pairs tried, insertion
//!   places priced), so that jobs of long routes keep within the time.
//!
//! Every move is evaluated exactly on the given costs (asymmetric depot
//! arcs, the reversed direction of a reversed path). Work is counted in
//! iterations, never in time; all randomness is a `ChaCha8Rng` seeded from
//! `cfg.seed`. Pure: no I/O, no clock.

mod ls;
mod search;
mod split;
#[cfg(test)]
mod tests;

pub use split::split;

use crate::scenario::model::PlannerConfig;

/// A routing instance. Node 0 is the depot (home), nodes `1..n` the
/// customers (spray points). The depot's own `service`, `demand` and
/// `node_items` are not used (`route_items` counts what each route adds).
#[derive(Clone, Debug, PartialEq)]
pub struct Instance {
    /// nodes 0 = depot (home), 1..n customers (spray points)
    pub n: usize,
    /// n*n route cost (the sortie time, or distance for CVRP) of arc i->j,
    /// row-major; arcs between customers are symmetric up to float noise,
    /// arcs from/to the depot may be asymmetric (cost[0][j] includes the
    /// takeoff, cost[i][0] the way home and landing)
    pub cost: Vec<f64>,
    /// per node: cost added when the node is in a route (the dwell)
    pub service: Vec<f64>,
    /// per node: litres (CVRP: demand)
    pub demand: Vec<f64>,
    /// mission items per node (a spray point costs 4) and per arc (n*n:
    /// detour corners), and fixed per route (home, takeoff, speed, return)
    pub node_items: Vec<u32>,
    pub arc_items: Option<Vec<u32>>,
    pub route_items: u32,
    pub capacity: Option<f64>,
    /// maximum route cost (endurance), on Σ arcs + Σ service of the route
    pub max_route_cost: Option<f64>,
    pub max_items: Option<u32>,
    /// added to the objective once between consecutive routes:
    /// objective = Σ route costs + route_gap × (routes - 1) (turnaround)
    pub route_gap: f64,
    /// Planar coordinates of the nodes (metres, or any one unit), when
    /// known: SWAP* is tried between routes whose polar sectors around the
    /// depot overlap; without them there is no SWAP*.
    pub coords: Option<Vec<[f64; 2]>>,
}

/// A solution: routes of customers (depot not listed), each flown
/// depot -> route -> depot, and the objective.
#[derive(Clone, Debug, PartialEq)]
pub struct Solution {
    pub routes: Vec<Vec<usize>>,
    /// Σ route costs (arcs + service) + route_gap × (routes - 1).
    pub cost: f64,
    /// Best objective after initialisation (index 0) and after each
    /// iteration (`iterations + 1` entries); empty from [`split`].
    pub convergence: Vec<f64>,
}

/// Why an instance cannot be solved.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum VrpError {
    /// The instance itself is malformed (sizes, NaN, negative values).
    #[error("routing instance: {0}")]
    Instance(String),
    /// A customer whose demand exceeds the capacity.
    #[error("node {node}: demand {demand} exceeds the capacity {capacity}")]
    Demand {
        node: usize,
        demand: f64,
        capacity: f64,
    },
    /// A customer whose route alone (depot, the node with its service,
    /// depot) exceeds the maximum route cost.
    #[error("node {node}: its route alone costs {cost}, more than the maximum route cost {max}")]
    RouteCost { node: usize, cost: f64, max: f64 },
    /// A customer whose route alone has more mission items than allowed.
    #[error("node {node}: its route alone has {items} mission items, more than the maximum {max}")]
    Items { node: usize, items: u64, max: u32 },
}

/// Totals of one route, summed in route order (the one definition of a
/// route's cost and load that the split, the search and the checks share).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RouteStats {
    /// Σ arc costs depot -> route -> depot.
    pub arcs: f64,
    /// Σ service of the route's nodes.
    pub service: f64,
    pub load: f64,
    pub items: u64,
}

impl RouteStats {
    /// Arcs + service: the route's cost (its predicted time).
    pub fn cost(&self) -> f64 {
        self.arcs + self.service
    }
}

impl Instance {
    #[inline]
    pub(crate) fn c(&self, i: usize, j: usize) -> f64 {
        self.cost[i * self.n + j]
    }

    #[inline]
    pub(crate) fn arc_items_of(&self, i: usize, j: usize) -> u64 {
        match &self.arc_items {
            Some(a) => u64::from(a[i * self.n + j]),
            None => 0,
        }
    }

    /// The totals of `route` (customers in flying order).
    pub fn route_stats(&self, route: &[usize]) -> RouteStats {
        let mut arcs = 0.0;
        let mut service = 0.0;
        let mut load = 0.0;
        let mut items = u64::from(self.route_items);
        let mut prev = 0usize;
        for &v in route {
            arcs += self.c(prev, v);
            items += self.arc_items_of(prev, v) + u64::from(self.node_items[v]);
            service += self.service[v];
            load += self.demand[v];
            prev = v;
        }
        arcs += self.c(prev, 0);
        items += self.arc_items_of(prev, 0);
        RouteStats {
            arcs,
            service,
            load,
            items,
        }
    }

    /// True when the route respects capacity, maximum cost and items.
    pub fn route_feasible(&self, route: &[usize]) -> bool {
        self.stats_feasible(&self.route_stats(route))
    }

    pub(crate) fn stats_feasible(&self, s: &RouteStats) -> bool {
        self.capacity.is_none_or(|c| s.load <= c)
            && self.max_route_cost.is_none_or(|m| s.cost() <= m)
            && self.max_items.is_none_or(|m| s.items <= u64::from(m))
    }

    /// The objective of a set of routes (empty routes are not counted):
    /// Σ route costs + route_gap × (routes - 1).
    pub fn objective(&self, routes: &[Vec<usize>]) -> f64 {
        let mut total = 0.0;
        let mut count = 0usize;
        for r in routes.iter().filter(|r| !r.is_empty()) {
            total += self.route_stats(r).cost();
            count += 1;
        }
        total + self.route_gap * count.saturating_sub(1) as f64
    }

    /// Checks sizes and values, then that every customer fits in a route
    /// alone (the first customer that does not is named).
    pub fn validate(&self) -> Result<(), VrpError> {
        let n = self.n;
        let bad = |m: String| Err(VrpError::Instance(m));
        if n == 0 {
            return bad("no nodes (node 0 is the depot)".into());
        }
        if self.cost.len() != n * n {
            return bad(format!(
                "cost has {} entries, expected n*n = {}",
                self.cost.len(),
                n * n
            ));
        }
        for (name, len) in [
            ("service", self.service.len()),
            ("demand", self.demand.len()),
            ("node_items", self.node_items.len()),
        ] {
            if len != n {
                return bad(format!("{name} has {len} entries, expected n = {n}"));
            }
        }
        if let Some(a) = &self.arc_items {
            if a.len() != n * n {
                return bad(format!(
                    "arc_items has {} entries, expected n*n = {}",
                    a.len(),
                    n * n
                ));
            }
        }
        if let Some(xy) = &self.coords {
            if xy.len() != n {
                return bad(format!("coords has {} entries, expected n = {n}", xy.len()));
            }
            if let Some(i) = xy
                .iter()
                .position(|p| !p[0].is_finite() || !p[1].is_finite())
            {
                return bad(format!("coords of node {i} are not finite"));
            }
        }
        if let Some(k) = self.cost.iter().position(|c| !c.is_finite() || *c < 0.0) {
            return bad(format!(
                "cost of arc {} -> {} is {} (must be finite and >= 0)",
                k / n,
                k % n,
                self.cost[k]
            ));
        }
        for (name, v) in [("service", &self.service), ("demand", &self.demand)] {
            if let Some(i) = v.iter().position(|x| !x.is_finite() || *x < 0.0) {
                return bad(format!(
                    "{name} of node {i} is {} (must be finite and >= 0)",
                    v[i]
                ));
            }
        }
        for (name, v) in [
            ("capacity", self.capacity),
            ("max_route_cost", self.max_route_cost),
        ] {
            if let Some(x) = v {
                if !x.is_finite() || x <= 0.0 {
                    return bad(format!("{name} is {x} (must be finite and > 0)"));
                }
            }
        }
        if !self.route_gap.is_finite() || self.route_gap < 0.0 {
            return bad(format!(
                "route_gap is {} (must be finite and >= 0)",
                self.route_gap
            ));
        }
        for v in 1..n {
            let s = self.route_stats(&[v]);
            if let Some(c) = self.capacity {
                if s.load > c {
                    return Err(VrpError::Demand {
                        node: v,
                        demand: s.load,
                        capacity: c,
                    });
                }
            }
            if let Some(m) = self.max_route_cost {
                if s.cost() > m {
                    return Err(VrpError::RouteCost {
                        node: v,
                        cost: s.cost(),
                        max: m,
                    });
                }
            }
            if let Some(m) = self.max_items {
                if s.items > u64::from(m) {
                    return Err(VrpError::Items {
                        node: v,
                        items: s.items,
                        max: m,
                    });
                }
            }
        }
        Ok(())
    }

    /// A capacity-only instance (CVRP) on a cost matrix: no service, no
    /// items, no route gap.
    pub fn cvrp(cost: Vec<Vec<f64>>, demand: Vec<f64>, capacity: f64) -> Instance {
        let n = cost.len();
        Instance {
            n,
            cost: cost.into_iter().flatten().collect(),
            service: vec![0.0; n],
            demand,
            node_items: vec![0; n],
            arc_items: None,
            route_items: 0,
            capacity: Some(capacity),
            max_route_cost: None,
            max_items: None,
            route_gap: 0.0,
            coords: None,
        }
    }
}

/// Solves the instance: the memetic PSO over giant tours with the split and
/// the local search on routes (see the module docs). `progress(done,
/// total)` is called after initialisation and after every iteration.
pub fn solve(
    inst: &Instance,
    cfg: &PlannerConfig,
    progress: &mut dyn FnMut(usize, usize),
) -> Result<Solution, VrpError> {
    inst.validate()?;
    Ok(search::run(inst, cfg, progress))
}
