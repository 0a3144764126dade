//! Which cell next and from which corner: an ordering problem over cells
//! with four entry choices each (first or last line, either end).
//!
//! The order is searched by the paper's improved PSO over random keys, one
//! key per cell (decode: the argsort of the keys is the cell order), reusing
//! [`crate::plan::order`]'s pieces: K-means initial particles (particle 0 is
//! the nearest-neighbour tour), eq. 15 inertia, Cauchy mutation (eqs.
//! 21-22), eq. 14 moves. For every decoded order the entry choices are
//! found exactly by dynamic programming (Viterbi over the four choices), so
//! the keys only carry the order. Local search is 2-opt and Or-opt on the
//! order (each candidate scored by that DP); improved orders are written
//! back into the particle's keys. Up to [`EXACT_MAX`] cells every order is
//! enumerated instead (exact). The work is bounded by counted DP steps
//! ([`WORK_BUDGET`]), never by time: same input and seed, same order.
//!
//! Costs are the caller's transit costs between the cells' ends (the
//! coverage planner gives seconds: the exact leg planner's length at the
//! transit speed plus a stop per corner of the leg).

use crate::geom;
use crate::plan::order::kmeans::{self, ClusterOrder};
use crate::plan::order::pso::{decode, encode, inertia, initial_keys, move_particle, Swarm};
use crate::plan::order::Matrix;
use crate::scenario::model::{PlannerConfig, Pt};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use std::collections::HashSet;

/// Entry and exit of one cell for each of its four entry choices.
#[derive(Clone, Debug)]
pub struct CellEnds {
    /// `(entry, exit)` per choice.
    pub ends: [(Pt, Pt); 4],
}

/// Up to this many cells every order is enumerated (8! orders × DP).
pub const EXACT_MAX: usize = 8;
/// Bound on the search's work, in DP steps (one step: one cell of one
/// candidate order scored over its 4 × 4 entry pairs).
pub const WORK_BUDGET: usize = 600_000;
/// The iteration's best particle is polished by local search every this
/// many iterations.
const POLISH_EVERY: usize = 10;

/// Transit costs between cell ends, precomputed once.
#[derive(Clone, Debug)]
pub struct CellCosts {
    n: usize,
    /// `start -> entry(c, e)`, index `4c + e`.
    from_start: Vec<f64>,
    /// `exit(c, e) -> home`.
    to_home: Vec<f64>,
    /// `exit(c, p) -> entry(d, e)`, index `(4c + p) * 4n + 4d + e`.
    between: Vec<f64>,
}

impl CellCosts {
    /// Costs by `cost(a, b)` (non-finite or negative costs become a large
    /// finite penalty, so comparisons stay total).
    pub fn new(
        cells: &[CellEnds],
        start: Pt,
        home: Pt,
        cost: &mut dyn FnMut(Pt, Pt) -> f64,
    ) -> CellCosts {
        let n = cells.len();
        let mut from_start = Vec::with_capacity(4 * n);
        let mut to_home = Vec::with_capacity(4 * n);
        for c in cells {
            for e in 0..4 {
                from_start.push(cost(start, c.ends[e].0));
                to_home.push(cost(c.ends[e].1, home));
            }
        }
        let mut between = vec![0.0; 16 * n * n];
        for (c, cc) in cells.iter().enumerate() {
            for p in 0..4 {
                for (d, cd) in cells.iter().enumerate() {
                    if c == d {
                        continue;
                    }
                    for e in 0..4 {
                        between[(4 * c + p) * 4 * n + 4 * d + e] = cost(cc.ends[p].1, cd.ends[e].0);
                    }
                }
            }
        }
        let mut costs = CellCosts {
            n,
            from_start,
            to_home,
            between,
        };
        costs.fix();
        costs
    }

    /// Straight-line distances.
    pub fn euclidean(cells: &[CellEnds], start: Pt, home: Pt) -> CellCosts {
        CellCosts::new(cells, start, home, &mut geom::dist)
    }

    fn fix(&mut self) {
        for c in self
            .from_start
            .iter_mut()
            .chain(self.to_home.iter_mut())
            .chain(self.between.iter_mut())
        {
            *c = finite(*c);
        }
    }

    /// The transits flown by `order` with entry choices `choice`, as
    /// `(slot, from, to)`.
    fn used(
        &self,
        cells: &[CellEnds],
        order: &[(usize, usize)],
        start: Pt,
        home: Pt,
    ) -> Vec<(Slot, Pt, Pt)> {
        let mut out = Vec::with_capacity(order.len() + 1);
        let Some(&(c0, e0)) = order.first() else {
            return out;
        };
        out.push((Slot::Start(4 * c0 + e0), start, cells[c0].ends[e0].0));
        for w in order.windows(2) {
            let ((c, p), (d, e)) = (w[0], w[1]);
            out.push((
                Slot::Between((4 * c + p) * 4 * self.n + 4 * d + e),
                cells[c].ends[p].1,
                cells[d].ends[e].0,
            ));
        }
        let (cl, el) = order[order.len() - 1];
        out.push((Slot::Home(4 * cl + el), cells[cl].ends[el].1, home));
        out
    }

    fn set(&mut self, slot: Slot, v: f64) {
        let v = finite(v);
        match slot {
            Slot::Start(i) => self.from_start[i] = v,
            Slot::Home(i) => self.to_home[i] = v,
            Slot::Between(i) => self.between[i] = v,
        }
    }

    pub fn n(&self) -> usize {
        self.n
    }

    #[inline]
    fn hop(&self, c: usize, p: usize, d: usize, e: usize) -> f64 {
        self.between[(4 * c + p) * 4 * self.n + 4 * d + e]
    }

    /// Cost of flying `order` with the best entry choices, and those choices.
    pub fn best_entries(&self, order: &[usize]) -> (f64, Vec<usize>) {
        let k = order.len();
        if k == 0 {
            return (0.0, Vec::new());
        }
        let mut cost = vec![[0.0f64; 4]; k];
        let mut back = vec![[0usize; 4]; k];
        for (e, c) in cost[0].iter_mut().enumerate() {
            *c = self.from_start[4 * order[0] + e];
        }
        for i in 1..k {
            for e in 0..4 {
                let mut best = (f64::INFINITY, 0);
                for (p, &cp) in cost[i - 1].iter().enumerate() {
                    let c = cp + self.hop(order[i - 1], p, order[i], e);
                    if c < best.0 {
                        best = (c, p);
                    }
                }
                cost[i][e] = best.0;
                back[i][e] = best.1;
            }
        }
        let mut best = (f64::INFINITY, 0);
        for (e, &ce) in cost[k - 1].iter().enumerate() {
            let c = ce + self.to_home[4 * order[k - 1] + e];
            if c < best.0 {
                best = (c, e);
            }
        }
        let mut choice = vec![0; k];
        choice[k - 1] = best.1;
        for i in (1..k).rev() {
            choice[i - 1] = back[i][choice[i]];
        }
        (best.0, choice)
    }

    /// The cost only (same DP, no back pointers).
    pub fn cost(&self, order: &[usize]) -> f64 {
        let Some(&first) = order.first() else {
            return 0.0;
        };
        let mut cur = [0.0f64; 4];
        for (e, c) in cur.iter_mut().enumerate() {
            *c = self.from_start[4 * first + e];
        }
        for w in order.windows(2) {
            let mut next = [f64::INFINITY; 4];
            for (e, ne) in next.iter_mut().enumerate() {
                for (p, &cp) in cur.iter().enumerate() {
                    *ne = ne.min(cp + self.hop(w[0], p, w[1], e));
                }
            }
            cur = next;
        }
        let last = order[order.len() - 1];
        (0..4)
            .map(|e| cur[e] + self.to_home[4 * last + e])
            .fold(f64::INFINITY, f64::min)
    }
}

/// Cost given to an impossible transit (finite, so comparisons stay total).
pub const UNREACHABLE: f64 = 1e12;

fn finite(c: f64) -> f64 {
    if c.is_finite() {
        c.max(0.0)
    } else {
        UNREACHABLE
    }
}

/// One entry of the cost tables.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
enum Slot {
    Start(usize),
    Home(usize),
    Between(usize),
}

/// Rounds of [`order_refined`] at most.
pub const REFINE_ROUNDS: usize = 8;

/// The order on lazily exact costs: `bound(a, b)` is a cheap lower bound of
/// the cost and whether it is already exact (a clear straight leg), `exact`
/// the real cost. The order is found on the bounds ([`order`]); the
/// transits it flies are made exact, and it is improved again (exact
/// enumeration up to [`EXACT_MAX`] cells, else local search from the last
/// winner), until the winner flies only exact transits (at most [`REFINE_ROUNDS`] rounds; the costs of the
/// returned order are exact either way, and among the orders seen the one
/// cheapest on exact costs is returned).
pub fn order_refined(
    cells: &[CellEnds],
    start: Pt,
    home: Pt,
    cfg: &PlannerConfig,
    bound: &mut dyn FnMut(Pt, Pt) -> (f64, bool),
    exact: &mut dyn FnMut(Pt, Pt) -> f64,
) -> Vec<(usize, usize)> {
    let mut is_exact: HashSet<Slot> = HashSet::new();
    let n = cells.len();
    let mut costs = CellCosts::new(cells, start, home, &mut |_, _| 0.0);
    for (c, cc) in cells.iter().enumerate() {
        for e in 0..4 {
            let (v, x) = bound(start, cc.ends[e].0);
            costs.set(Slot::Start(4 * c + e), v);
            if x {
                is_exact.insert(Slot::Start(4 * c + e));
            }
            let (v, x) = bound(cc.ends[e].1, home);
            costs.set(Slot::Home(4 * c + e), v);
            if x {
                is_exact.insert(Slot::Home(4 * c + e));
            }
            for (d, cd) in cells.iter().enumerate() {
                if c == d {
                    continue;
                }
                for f in 0..4 {
                    let slot = Slot::Between((4 * c + e) * 4 * n + 4 * d + f);
                    let (v, x) = bound(cc.ends[e].1, cd.ends[f].0);
                    costs.set(slot, v);
                    if x {
                        is_exact.insert(slot);
                    }
                }
            }
        }
    }
    let mut best: Option<(f64, Vec<(usize, usize)>)> = None;
    let mut prev: Option<Vec<usize>> = None;
    for _ in 0..REFINE_ROUNDS {
        let o = match prev.take() {
            // later rounds: local search from the last winner on the updated costs
            Some(mut seq) if n > EXACT_MAX => {
                let mut budget = Budget {
                    left: WORK_BUDGET / 4,
                };
                local_search(&costs, &mut seq, &mut budget);
                let (_, choice) = costs.best_entries(&seq);
                seq.into_iter().zip(choice).collect()
            }
            _ => order(&costs, cfg),
        };
        let mut fresh = false;
        for (slot, a, b) in costs.used(cells, &o, start, home) {
            if is_exact.insert(slot) {
                costs.set(slot, exact(a, b));
                fresh = true;
            }
        }
        let seq: Vec<usize> = o.iter().map(|c| c.0).collect();
        let (c, choice) = costs.best_entries(&seq);
        prev = Some(seq.clone());
        let flown: Vec<(usize, usize)> = seq.into_iter().zip(choice).collect();
        // the choices may differ from `o`'s once costs changed: score as flown
        let all_exact = costs
            .used(cells, &flown, start, home)
            .iter()
            .all(|u| is_exact.contains(&u.0));
        if all_exact && best.as_ref().is_none_or(|b| c < b.0 - 1e-12) {
            best = Some((c, flown));
        }
        if !fresh {
            break;
        }
    }
    match best {
        Some((_, o)) => o,
        None => order(&costs, cfg),
    }
}

/// Counted work (DP steps), shared by the whole search.
struct Budget {
    left: usize,
}

impl Budget {
    fn score(&mut self, costs: &CellCosts, order: &[usize]) -> f64 {
        self.left = self.left.saturating_sub(order.len().max(1));
        costs.cost(order)
    }
    fn spent(&self) -> bool {
        self.left == 0
    }
}

/// Nearest-neighbour construction over entries.
fn nearest_neighbour(costs: &CellCosts) -> Vec<usize> {
    let n = costs.n;
    let mut left: Vec<usize> = (0..n).collect();
    let mut seq = Vec::with_capacity(n);
    let mut at: Option<(usize, usize)> = None;
    while !left.is_empty() {
        let mut best = (f64::INFINITY, 0usize, 0usize);
        for (li, &c) in left.iter().enumerate() {
            for e in 0..4 {
                let d = match at {
                    None => costs.from_start[4 * c + e],
                    Some((pc, pe)) => costs.hop(pc, pe, c, e),
                };
                if d < best.0 {
                    best = (d, li, e);
                }
            }
        }
        let c = left.remove(best.1);
        at = Some((c, best.2));
        seq.push(c);
    }
    seq
}

/// 2-opt and Or-opt (segments of 1-3 cells) on `seq` until no move helps
/// or the budget is spent; returns the cost.
fn local_search(costs: &CellCosts, seq: &mut Vec<usize>, budget: &mut Budget) -> f64 {
    let n = seq.len();
    let mut cur = budget.score(costs, seq);
    if n < 2 {
        return cur;
    }
    let mut cand = Vec::with_capacity(n);
    loop {
        let mut improved = false;
        for i in 0..n {
            for j in i + 1..n {
                if budget.spent() {
                    return cur;
                }
                cand.clear();
                cand.extend_from_slice(seq);
                cand[i..=j].reverse();
                let c = budget.score(costs, &cand);
                if c < cur - 1e-9 {
                    seq.clone_from(&cand);
                    cur = c;
                    improved = true;
                }
            }
        }
        for len in 1..=3.min(n - 1) {
            for i in 0..=n - len {
                for j in 0..=n - len {
                    if j == i || budget.spent() {
                        if budget.spent() {
                            return cur;
                        }
                        continue;
                    }
                    cand.clear();
                    cand.extend_from_slice(seq);
                    let seg: Vec<usize> = cand.drain(i..i + len).collect();
                    let at = j.min(cand.len());
                    for (k, &c) in seg.iter().enumerate() {
                        cand.insert(at + k, c);
                    }
                    let c = budget.score(costs, &cand);
                    if c < cur - 1e-9 {
                        seq.clone_from(&cand);
                        cur = c;
                        improved = true;
                    }
                }
            }
        }
        if !improved {
            return cur;
        }
    }
}

/// Every order of up to [`EXACT_MAX`] cells (Heap's algorithm); the first
/// cheapest in enumeration order.
fn exact(costs: &CellCosts) -> Vec<usize> {
    let start: Vec<usize> = (0..costs.n).collect();
    crate::plan::order::exact::best_permutation_by(&start, 1e-12, |o| costs.cost(o)).0
}

/// The order of the cells (and the entry choice of each) on `costs`:
/// exact up to [`EXACT_MAX`] cells, else the PSO of the module docs,
/// seeded by `cfg.seed` with `cfg`'s swarm settings.
pub fn order(costs: &CellCosts, cfg: &PlannerConfig) -> Vec<(usize, usize)> {
    let n = costs.n;
    let seq = if n <= EXACT_MAX {
        exact(costs)
    } else {
        pso(costs, cfg)
    };
    let (_, choice) = costs.best_entries(&seq);
    seq.into_iter().zip(choice).collect()
}

/// The PSO over random keys (module docs); returns the best order found.
fn pso(costs: &CellCosts, cfg: &PlannerConfig) -> Vec<usize> {
    let m = costs.n;
    let mut rng = ChaCha8Rng::seed_from_u64(cfg.seed);
    let mut budget = Budget { left: WORK_BUDGET };
    let particles = cfg.particles.clamp(1, 64);
    // Swarm iterations within the budget (a quarter kept for local search).
    let per_iter = particles * m;
    let iterations = cfg.iterations.min(WORK_BUDGET * 3 / 4 / per_iter.max(1));

    // K-means over cells (node 0 = the start, cost = the cheapest entry pair)
    let mat = Matrix::from_fn(m + 1, |i, j| match (i, j) {
        (0, 0) => 0.0,
        (0, d) => (0..4)
            .map(|e| costs.from_start[4 * (d - 1) + e])
            .fold(f64::INFINITY, f64::min),
        (c, 0) => (0..4)
            .map(|e| costs.to_home[4 * (c - 1) + e])
            .fold(f64::INFINITY, f64::min),
        (c, d) if c == d => 0.0,
        (c, d) => {
            let mut best = f64::INFINITY;
            for p in 0..4 {
                for e in 0..4 {
                    best = best.min(costs.hop(c - 1, p, d - 1, e));
                }
            }
            best
        }
    });
    let k = if cfg.clusters == 0 {
        kmeans::auto_clusters(m)
    } else {
        cfg.clusters.min(m)
    };
    let groups = kmeans::cluster(&mat, k, &mut rng);

    let mut sw = Swarm::new(particles, m, (0..m).collect());
    let nodes = |o: &[usize]| -> Vec<usize> { o.iter().map(|c| c + 1).collect() };

    let mut order: Vec<usize> = Vec::with_capacity(m);
    let mut packed: Vec<u64> = Vec::with_capacity(m);
    for p in 0..particles {
        let init: Vec<usize> = if p == 0 {
            nodes(&nearest_neighbour(costs))
        } else {
            let how = if p % 2 == 1 {
                ClusterOrder::RandomisedNearest
            } else {
                ClusterOrder::Random
            };
            kmeans::initial_order(&mat, &groups, how, &mut rng)
        };
        let (keys, vel) = initial_keys(&init, m, p > 0, &mut rng);
        sw.pbest.push(keys.clone());
        sw.x.push(keys);
        sw.v.push(vel);
    }
    // evaluate; particle 0 (the NN tour) is polished and written back
    for i in 0..particles {
        decode(&sw.x[i], &mut packed, &mut order);
        let mut cells: Vec<usize> = order.iter().map(|c| c - 1).collect();
        sw.fit[i] = if i == 0 {
            let f = local_search(costs, &mut cells, &mut budget);
            encode(&nodes(&cells), &mut sw.x[i]);
            f
        } else {
            budget.score(costs, &cells)
        };
        sw.update_bests(i, &cells);
    }

    for t in 1..=iterations {
        if budget.spent() {
            break;
        }
        let w = inertia(cfg, t);
        let step = ((1.0 - t as f64) * cfg.beta).exp();
        let mut iter_best = (f64::INFINITY, 0usize);
        for i in 0..particles {
            move_particle(
                &mut sw.x[i],
                &mut sw.v[i],
                &sw.pbest[i],
                &sw.gbest,
                cfg,
                (w, step),
                &mut rng,
            );
            decode(&sw.x[i], &mut packed, &mut order);
            let cells: Vec<usize> = order.iter().map(|c| c - 1).collect();
            sw.fit[i] = budget.score(costs, &cells);
            if sw.fit[i] < iter_best.0 {
                iter_best = (sw.fit[i], i);
            }
            sw.update_bests(i, &cells);
        }
        if t % POLISH_EVERY == 0 {
            // polish the iteration's best and write it back into its keys
            let b = iter_best.1;
            decode(&sw.x[b], &mut packed, &mut order);
            let mut cells: Vec<usize> = order.iter().map(|c| c - 1).collect();
            sw.fit[b] = local_search(costs, &mut cells, &mut budget);
            encode(&nodes(&cells), &mut sw.x[b]);
            sw.update_bests(b, &cells);
        }
    }
    // final polish of the global best (a fresh budget slice for it)
    budget.left = budget.left.max(WORK_BUDGET / 8);
    let mut best = sw.gbest_order;
    let f = local_search(costs, &mut best, &mut budget);
    debug_assert!(f <= sw.gbest_fit + 1e-9);
    best
}

/// Transit costs priced so far, by node pair (lower index first).
type Known = std::collections::HashMap<(usize, usize), f64>;

/// The two ends of one sprayed run, as flown forward: entered at `a`,
/// left at `b` (flown backward: entered at `b`, left at `a`).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RunEnds {
    pub a: Pt,
    pub b: Pt,
}

/// Detoured transits [`polish_runs`] prices ahead for its neighbour lists
/// at most (each is an exact leg plan); the transits a tour flies are
/// always priced.
pub const DETOURS_MAX: usize = 150;

/// Matrix rebuilds of [`polish_runs`] at most (all rounds together).
pub const REBUILDS_MAX: usize = 6;

/// Iterated-local-search kicks of [`polish_runs`] per round.
pub const RUN_KICKS: usize = 30;

/// Improves a flown sequence of runs (`(run, forward)`, from `start` to
/// `home`) run by run, across cell borders: a run may move anywhere and be
/// flown either way (F2C's route planner's freedom, kept by the zigzag
/// start). The runs become a TSP: node 0 the start and 1 home (joined by a
/// forced edge), each run two nodes (its ends, joined by a forced edge of
/// cost 0; every other edge costs `K` more, `K` above any tour, so an
/// optimum keeps every forced edge); the paper's local search
/// ([`crate::plan::order::local_search`]: Or-opt and flip chains on
/// neighbour lists, then seeded kicks) works on it. Transit costs are lazy
/// as in [`order_refined`]: the lower bound `lower` (straight lines) until a
/// tour uses a transit, which `exact` then prices (cached), and the search
/// repeats while new transits were priced. The
/// result is the cheaper on exact costs of the given and the improved
/// sequence.
pub fn polish_runs(
    runs: &[RunEnds],
    seq: &[(usize, bool)],
    start: Pt,
    home: Pt,
    cfg: &PlannerConfig,
    lower: &dyn Fn(Pt, Pt) -> f64,
    exact: &mut dyn FnMut(Pt, Pt) -> f64,
) -> Vec<(usize, bool)> {
    use crate::plan::order::local_search::{neighbour_lists, LocalSearch, NEIGHBOURS};
    use std::collections::HashMap;
    let m = runs.len();
    if m < 2 || seq.len() != m {
        return seq.to_vec();
    }
    let n = 2 * m + 2;
    let at = |v: usize| -> Pt {
        match v {
            0 => start,
            1 => home,
            _ => {
                let r = &runs[(v - 2) / 2];
                if v % 2 == 0 {
                    r.a
                } else {
                    r.b
                }
            }
        }
    };
    let forced =
        |i: usize, j: usize| (i.min(j), i.max(j)) == (0, 1) || (i >= 2 && j >= 2 && i / 2 == j / 2);
    // known transit costs between nodes (lower index first): clear straight
    // legs and exact legs
    let mut known: HashMap<(usize, usize), f64> = HashMap::new();
    // how many priced transits cost more than their bound (the matrix changes)
    let raised = std::cell::Cell::new(0usize);
    let mut price = |i: usize, j: usize, known: &mut HashMap<(usize, usize), f64>| -> f64 {
        let key = (i.min(j), i.max(j));
        if let Some(&c) = known.get(&key) {
            return c;
        }
        let (a, b) = (at(key.0), at(key.1));
        let c = finite(exact(a, b));
        if c > lower(a, b) + 1e-9 {
            raised.set(raised.get() + 1);
        }
        known.insert(key, c);
        c
    };
    let cycle_of = |seq: &[(usize, bool)]| -> Vec<usize> {
        let mut c = Vec::with_capacity(n);
        c.push(0);
        for &(r, fwd) in seq {
            let (x, y) = (2 + 2 * r, 3 + 2 * r);
            if fwd {
                c.extend([x, y]);
            } else {
                c.extend([y, x]);
            }
        }
        c.push(1);
        c
    };
    let exact_cost = |seq: &[(usize, bool)],
                      known: &mut Known,
                      price: &mut dyn FnMut(usize, usize, &mut Known) -> f64|
     -> f64 {
        let c = cycle_of(seq);
        let mut total = 0.0;
        for w in c.windows(2) {
            if !forced(w[0], w[1]) {
                total += price(w[0], w[1], known);
            }
        }
        total
    };
    let given = exact_cost(seq, &mut known, &mut price);
    let mut best = (given, seq.to_vec());
    let mut cur = seq.to_vec();
    let mut rng = ChaCha8Rng::seed_from_u64(cfg.seed);
    let mut rebuilds = 0usize;
    for _ in 0..REFINE_ROUNDS {
        // the matrix on known costs, else the straight-line bound; every
        // edge the search may add (neighbour lists) is priced first, and
        // the lists are rebuilt while pricing changed a cost
        let (mat, neigh, kk) = loop {
            let mut max = 0.0f64;
            let mut raw = vec![0.0; n * n];
            for i in 0..n {
                for j in i + 1..n {
                    let c = if forced(i, j) {
                        0.0
                    } else {
                        known
                            .get(&(i, j))
                            .copied()
                            .unwrap_or_else(|| lower(at(i), at(j)))
                    };
                    max = max.max(c);
                    raw[i * n + j] = c;
                    raw[j * n + i] = c;
                }
            }
            let k = (max + 1.0) * (n as f64 + 1.0);
            let mat = Matrix::from_fn(n, |i, j| {
                if i == j || forced(i, j) {
                    0.0
                } else {
                    raw[i * n + j] + k
                }
            });
            let (neigh, kk) = neighbour_lists(&mat, NEIGHBOURS);
            let before = raised.get();
            'pricing: for i in 0..n {
                for &j in neigh.get(i * kk..(i + 1) * kk).unwrap_or(&[]) {
                    if raised.get() >= DETOURS_MAX {
                        break 'pricing;
                    }
                    if !forced(i, j as usize) {
                        price(i, j as usize, &mut known);
                    }
                }
            }
            rebuilds += 1;
            if raised.get() == before || rebuilds >= REBUILDS_MAX {
                break (mat, neigh, kk);
            }
        };
        let mut ls = LocalSearch::new(&mat, neigh, kk, &cycle_of(&cur));
        ls.optimise_all();
        ls.iterate(RUN_KICKS, &mut rng);
        let Some(next) = read_runs(&ls.tour.cycle_from(0), m) else {
            break;
        };
        // price what the new tour flies; repeat if a blocked leg was new
        let before = raised.get();
        let c = exact_cost(&next, &mut known, &mut price);
        if c < best.0 - 1e-9 {
            best = (c, next.clone());
        }
        cur = next;
        if raised.get() == before {
            break;
        }
    }
    best.1
}

/// The run sequence of a cycle from node 0 (home 1 next to it), or `None`
/// when a forced edge was broken.
fn read_runs(cycle: &[usize], m: usize) -> Option<Vec<(usize, bool)>> {
    let n = 2 * m + 2;
    if cycle.len() != n || cycle.first() != Some(&0) {
        return None;
    }
    let body: Vec<usize> = if cycle.last() == Some(&1) {
        cycle[1..n - 1].to_vec()
    } else if cycle.get(1) == Some(&1) {
        cycle[2..].iter().rev().copied().collect()
    } else {
        return None;
    };
    let mut out = Vec::with_capacity(m);
    for pair in body.chunks_exact(2) {
        let (x, y) = (pair[0], pair[1]);
        if x < 2 || y < 2 || x / 2 != y / 2 {
            return None;
        }
        out.push(((x - 2) / 2, x % 2 == 0));
    }
    Some(out)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geom::pt;
    use crate::plan::order::exact::held_karp;
    use crate::plan::order::DenseCosts;

    fn cell(x: f64) -> CellEnds {
        let (a, b) = (pt(x, 0.0), pt(x + 10.0, 0.0));
        CellEnds {
            ends: [(a, b), (b, a), (a, b), (b, a)],
        }
    }

    #[test]
    fn cells_in_a_row_are_flown_in_a_row_from_the_near_end() {
        let cells = vec![cell(40.0), cell(0.0), cell(20.0)];
        let costs = CellCosts::euclidean(&cells, pt(-5.0, 0.0), pt(-5.0, 0.0));
        let o = order(&costs, &PlannerConfig::default());
        let seq: Vec<usize> = o.iter().map(|c| c.0).collect();
        // out along the row and back, or the reverse: both cost the same
        let (c, _) = costs.best_entries(&seq);
        assert!((c - 80.0).abs() < 1e-9, "{c} for {seq:?}");
    }

    /// Point-like cells (all four ends at one point): the ordering problem
    /// is a TSP, so Held-Karp gives the optimum to compare with.
    fn points(n: usize, seed: u64) -> Vec<Pt> {
        let mut s = seed
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        (0..n)
            .map(|_| {
                let mut r = || {
                    s = s
                        .wrapping_mul(6364136223846793005)
                        .wrapping_add(1442695040888963407);
                    (s >> 33) as f64 / (1u64 << 31) as f64 * 500.0
                };
                pt(r(), r())
            })
            .collect()
    }

    #[test]
    fn the_pso_finds_the_optimum_where_held_karp_can_check_it() {
        for seed in 0..6u64 {
            let pts = points(12, seed);
            let home = pt(0.0, 0.0);
            let cells: Vec<CellEnds> = pts
                .iter()
                .map(|&p| CellEnds { ends: [(p, p); 4] })
                .collect();
            let costs = CellCosts::euclidean(&cells, home, home);
            let all: Vec<[f64; 2]> = std::iter::once(home)
                .chain(pts.iter().copied())
                .map(|p| [p.x, p.y])
                .collect();
            let (_, opt) = held_karp(&DenseCosts::euclidean(&all));
            let cfg = PlannerConfig {
                seed,
                ..PlannerConfig::default()
            };
            let o = order(&costs, &cfg);
            let seq: Vec<usize> = o.iter().map(|c| c.0).collect();
            let got = costs.cost(&seq);
            assert!(
                (got - opt).abs() < 1e-6,
                "seed {seed}: {got} vs optimum {opt}"
            );
        }
    }

    /// Strips side by side with their ends alternating: the entry choice
    /// matters, and the DP must pick the zigzag.
    #[test]
    fn entries_are_chosen_exactly_and_the_search_matches_enumeration() {
        let mk = |x: f64, len: f64| {
            let (a, b) = (pt(x, 0.0), pt(x, len));
            CellEnds {
                ends: [(a, b), (b, a), (a, b), (b, a)],
            }
        };
        // 8 cells in scrambled order: exact and PSO (forced by a low cap) agree
        let xs = [30.0, 0.0, 70.0, 10.0, 50.0, 20.0, 60.0, 40.0];
        let cells: Vec<CellEnds> = xs.iter().map(|&x| mk(x, 100.0)).collect();
        let home = pt(0.0, -5.0);
        let costs = CellCosts::euclidean(&cells, home, home);
        let ex = exact(&costs);
        let ps = pso(&costs, &PlannerConfig::default());
        assert!((costs.cost(&ex) - costs.cost(&ps)).abs() < 1e-9);
        // zigzag over 8 strips 10 m apart (transits only): 5 m in, 7 hops of
        // 10 m, home from the last strip's foot
        let (c, choice) = costs.best_entries(&ex);
        let expect = 5.0 + 70.0 + geom::dist(pt(70.0, 0.0), home);
        assert!((c - expect).abs() < 1e-9, "{c} vs {expect}, {choice:?}");
    }

    #[test]
    fn same_seed_same_order_on_many_cells() {
        let pts = points(40, 9);
        let cells: Vec<CellEnds> = pts
            .iter()
            .map(|&p| CellEnds {
                ends: [
                    (p, geom::add(p, pt(20.0, 0.0))),
                    (geom::add(p, pt(20.0, 0.0)), p),
                    (p, geom::add(p, pt(0.0, 20.0))),
                    (geom::add(p, pt(0.0, 20.0)), p),
                ],
            })
            .collect();
        let costs = CellCosts::euclidean(&cells, pt(0.0, 0.0), pt(0.0, 0.0));
        let cfg = PlannerConfig::default();
        let a = order(&costs, &cfg);
        assert_eq!(a, order(&costs, &cfg));
        let mut seen: Vec<usize> = a.iter().map(|c| c.0).collect();
        seen.sort_unstable();
        assert_eq!(seen, (0..40).collect::<Vec<_>>());
        // never worse than the nearest-neighbour tour polished alone
        let mut nn = nearest_neighbour(&costs);
        let mut b = Budget { left: usize::MAX };
        let nn_cost = local_search(&costs, &mut nn, &mut b);
        let seq: Vec<usize> = a.iter().map(|c| c.0).collect();
        assert!(costs.cost(&seq) <= nn_cost + 1e-9);
    }

    /// Ten parallel strips 10 m apart, 100 m long.
    fn strips() -> Vec<RunEnds> {
        (0..10)
            .map(|i| RunEnds {
                a: pt(i as f64 * 10.0, 0.0),
                b: pt(i as f64 * 10.0, 100.0),
            })
            .collect()
    }

    fn flown_cost(runs: &[RunEnds], seq: &[(usize, bool)], start: Pt, home: Pt) -> f64 {
        let mut at = start;
        let mut total = 0.0;
        for &(r, fwd) in seq {
            let (i, o) = if fwd {
                (runs[r].a, runs[r].b)
            } else {
                (runs[r].b, runs[r].a)
            };
            total += geom::dist(at, i);
            at = o;
        }
        total + geom::dist(at, home)
    }

    #[test]
    fn polishing_runs_turns_a_bad_sequence_into_the_zigzag() {
        let runs = strips();
        let home = pt(0.0, -10.0);
        // every strip flown forward, in a scrambled order
        let bad: Vec<(usize, bool)> = [3, 7, 1, 9, 0, 5, 2, 8, 4, 6]
            .iter()
            .map(|&r| (r, true))
            .collect();
        let cfg = PlannerConfig::default();
        let got = polish_runs(&runs, &bad, home, home, &cfg, &geom::dist, &mut geom::dist);
        let mut seen: Vec<usize> = got.iter().map(|r| r.0).collect();
        seen.sort_unstable();
        assert_eq!(seen, (0..10).collect::<Vec<_>>());
        // zigzag: 10 in, 9 hops of 10 m, back from (90, 0): 190.55 (the bad
        // sequence costs 1226); a local search may end within 0.5 % of it
        let zig = 10.0 + 90.0 + geom::dist(pt(90.0, 0.0), home);
        let c = flown_cost(&runs, &got, home, home);
        assert!(c >= zig - 1e-6 && c < zig * 1.005, "{c} vs {zig}: {got:?}");
        assert!(flown_cost(&runs, &bad, home, home) > 1000.0);
        assert_eq!(
            got,
            polish_runs(&runs, &bad, home, home, &cfg, &geom::dist, &mut geom::dist)
        );
    }

    #[test]
    fn polishing_prices_blocked_transits_exactly_and_avoids_them() {
        // a wall between strip 4 and 5 at the top: crossing it up there costs
        // 500 m more; the polish must cross at the bottom only
        let runs = strips();
        let home = pt(-10.0, 0.0);
        let mut exact = |a: Pt, b: Pt| {
            let d = geom::dist(a, b);
            let crosses = (a.x < 45.0) != (b.x < 45.0);
            if crosses && a.y > 50.0 && b.y > 50.0 {
                d + 500.0
            } else {
                d
            }
        };
        let zig: Vec<(usize, bool)> = (0..10).map(|r| (r, r % 2 == 0)).collect();
        let cfg = PlannerConfig::default();
        let got = polish_runs(&runs, &zig, home, home, &cfg, &geom::dist, &mut exact);
        let mut at = home;
        let mut total = 0.0;
        for &(r, fwd) in &got {
            let (i, o) = if fwd {
                (runs[r].a, runs[r].b)
            } else {
                (runs[r].b, runs[r].a)
            };
            total += exact(at, i);
            at = o;
        }
        total += exact(at, home);
        assert!(total < 500.0, "crossed the wall: {total} {got:?}");
    }
}
