//! The memetic PSO over giant tours.
//!
//! A particle's keys decode (argsort) to a giant tour; the split cuts it
//! into routes; the local search improves them; the result is written back
//! into the keys (routes concatenated, keys by rank) and scored by its
//! objective. Personal and global bests are feasible solutions. The swarm
//! moves by the paper's eq. 14-15 and the Cauchy mutation
//! ([`crate::plan::order::pso::move_particle`]), initialised from K-means
//! clusters as the order optimiser is; 80 % of the moves are instead a
//! crossover of two personal bests (binary tournament), written into the
//! particle's keys: half an order crossover of their giant tours, half a
//! crossover that keeps whole routes of the first ([`route_crossover`]).
//! The educations (split + local search) are a budget ([`budget`]), a
//! count scaled by n (from 151 to 301 nodes capped by the local search's
//! work), spread over the iterations, particles in turn.

use super::ls::{LocalSearch, Penalty};
use super::split::split_routes;
use super::{Instance, Solution};
use crate::plan::order::kmeans::{self, ClusterOrder};
use crate::plan::order::pso::{decode, encode, inertia, initial_keys, move_particle};
use crate::plan::order::{DenseCosts, Matrix};
use crate::scenario::model::PlannerConfig;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// Granular neighbourhood: the nearest customers of each customer, 16
/// up to `GRANULAR_SMALL_N` nodes (CVRPLIB X-n101/X-n120: 0.1-0.4 % shorter
/// than 12 in the same time), 12 above (where a wider list costs more than
/// it finds; the last local search on the best uses `FINAL_GRANULAR`).
fn granular(n: usize) -> usize {
    if n <= GRANULAR_SMALL_N {
        16
    } else {
        12
    }
}
const GRANULAR_SMALL_N: usize = 500;
/// Penalty adaptation: every this many local searches, towards this share
/// of feasible local optima.
const ADAPT_EVERY: usize = 50;
const TARGET_FEASIBLE: f64 = 0.45;
/// Share of particle moves made by an order crossover of two personal
/// bests instead of eq. 14 (the swarm alone stagnates after a few dozen
/// iterations on CVRPLIB X instances; 0.8 rather than 0.5: X-n120-k6 0.7 %
/// shorter on the mean of 5 seeds, and a crossover child starts nearer a
/// local optimum, so its education is cheaper).
const CROSSOVER_SHARE: f64 = 0.8;
/// Educations (split + local search) after initialisation: about
/// `EDUCATION_WORK / n`, within `MIN_EDUCATIONS..=MAX_EDUCATIONS`, at most one per
/// particle and iteration. Measured on CVRPLIB X-n101-k25 (2-core machine):
/// about 1.5 ms of CPU per education at n = 100.
const EDUCATION_WORK: usize = 50_000;
/// Up to `LARGE_BUDGET_N` nodes the budget is `WIDE_EDUCATION_WORK / n`
/// educations (about 1 s of CPU at n = 120 on the loaded 2-core machine).
/// Above, and up to `WIDE_BUDGET_N` nodes (300 spray points),
/// `LARGE_EDUCATION_WORK / n` educations, fewer if the local search's work
/// ([`super::ls::WORK_PER_PAIR`]) after initialisation reaches
/// `WORK_BUDGET` first: an education's cost grows with the routes' length
/// (SWAP* and its insertion places are quadratic in it), and the cap holds
/// the CPU time of long routes (CVRPLIB X-n261-k13, 13 routes of 20
/// points: 2.1-2.7 s of CPU on the 2-core machine at load 4-5, seeds 1-6;
/// X-n157-k13 and X-n209-k16, where the cap does not bind, 1.2-1.7 s),
/// within the 3 s for 300 points. Above `WIDE_BUDGET_N`, the bundled
/// 1000-point job keeps its 50 educations.
const WIDE_BUDGET_N: usize = 301;
const WIDE_EDUCATION_WORK: usize = 75_000;
const LARGE_BUDGET_N: usize = 150;
const LARGE_EDUCATION_WORK: usize = 140_000;
const WORK_BUDGET: u64 = 1_000_000_000;
const MIN_EDUCATIONS: usize = 50;
const MAX_EDUCATIONS: usize = 800;
/// Granular neighbourhood of the last local search on the best solution
/// (one education's worth of work, and 0.2-0.3 % off the bundled
/// 1000-point job: the 12 nearest miss moves there).
const FINAL_GRANULAR: usize = 80;
/// Educations of the initial population: about `INITIAL_EDUCATION_WORK /
/// n` of the particles, the best by split cost, at least
/// `MIN_INITIAL_EDUCATIONS` (all of them up to n = 120 with 50 particles).
const INITIAL_EDUCATION_WORK: usize = 6_000;
const MIN_INITIAL_EDUCATIONS: usize = 8;

/// Scratch space of the order crossover.
#[derive(Default)]
struct Crossover {
    packed: Vec<u64>,
    a: Vec<usize>,
    b: Vec<usize>,
    child: Vec<usize>,
    taken: Vec<bool>,
}

/// Order crossover (OX) of the giant tours of keys `pa` and `pb`: a random
/// slice of the first kept in place, the rest filled in the second's order
/// after the slice. The child's ranks are written into `out`.
fn crossover(pa: &[f64], pb: &[f64], out: &mut [f64], xo: &mut Crossover, rng: &mut ChaCha8Rng) {
    let m = out.len();
    decode(pa, &mut xo.packed, &mut xo.a);
    decode(pb, &mut xo.packed, &mut xo.b);
    let i = rng.random_range(0..m);
    let mut j = rng.random_range(0..m);
    while m > 1 && j == i {
        j = rng.random_range(0..m);
    }
    xo.taken.clear();
    xo.taken.resize(m + 1, false);
    xo.child.clear();
    xo.child.resize(m, 0);
    let mut p = i;
    loop {
        xo.child[p] = xo.a[p];
        xo.taken[xo.a[p]] = true;
        if p == j {
            break;
        }
        p = (p + 1) % m;
    }
    let mut fill = (j + 1) % m;
    for k in 0..m {
        let v = xo.b[(j + 1 + k) % m];
        if !xo.taken[v] {
            xo.child[fill] = v;
            fill = (fill + 1) % m;
        }
    }
    encode(&xo.child, out);
}

/// Share of the crossovers that keep whole routes of the first parent
/// ([`route_crossover`]) instead of a slice of its giant tour.
const ROUTE_CROSSOVER_SHARE: f64 = 0.5;

/// Crossover keeping whole routes: the routes of `ra` whose mean polar
/// angle around the depot lies in a random arc of 1/4 to 3/4 of a turn
/// (without coordinates: each route with probability 1/2) are kept, in
/// their order, followed by the other customers in the order of the giant
/// tour of keys `pb`. The child's ranks are written into `out`.
fn route_crossover(
    ra: &[Vec<usize>],
    angle: &[f64],
    pb: &[f64],
    out: &mut [f64],
    xo: &mut Crossover,
    rng: &mut ChaCha8Rng,
) {
    let m = out.len();
    decode(pb, &mut xo.packed, &mut xo.b);
    xo.taken.clear();
    xo.taken.resize(m + 1, false);
    xo.child.clear();
    let turn = std::f64::consts::TAU;
    let from = rng.random_range(0.0..turn);
    let width = rng.random_range(0.25..0.75) * turn;
    for r in ra.iter().filter(|r| !r.is_empty()) {
        let keep = if angle.is_empty() {
            rng.random_bool(0.5)
        } else {
            let (sx, sy) = r.iter().fold((0.0, 0.0), |(x, y), &v| {
                (x + angle[v].cos(), y + angle[v].sin())
            });
            (sy.atan2(sx) - from).rem_euclid(turn) < width
        };
        if keep {
            for &v in r {
                xo.taken[v] = true;
                xo.child.push(v);
            }
        }
    }
    for &v in &xo.b {
        if !xo.taken[v] {
            xo.child.push(v);
        }
    }
    encode(&xo.child, out);
}

/// The k nearest other customers of each customer (symmetrised costs),
/// nearest first, ties by index; the depot's list is empty.
pub(super) fn neighbours(inst: &Instance, k: usize) -> Vec<Vec<usize>> {
    let n = inst.n;
    let mut out = vec![Vec::new(); n];
    for (u, list) in out.iter_mut().enumerate().skip(1) {
        let mut row: Vec<(f64, usize)> = (1..n)
            .filter(|&v| v != u)
            .map(|v| (inst.c(u, v) + inst.c(v, u), v))
            .collect();
        let by = |a: &(f64, usize), b: &(f64, usize)| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1));
        if k < row.len() {
            // A total order: the k smallest, then sorted, are the first k
            // of the whole row sorted.
            row.select_nth_unstable_by(k, by);
            row.truncate(k);
        }
        row.sort_by(by);
        list.extend(row.iter().map(|&(_, v)| v));
    }
    out
}

/// Share of feasible local optima per limit, and the weights.
struct Penalties {
    pen: Penalty,
    seen: usize,
    ok: [usize; 3],
}

impl Penalties {
    fn new(inst: &Instance) -> Penalties {
        let max_arc = inst.cost.iter().copied().fold(0.0f64, f64::max).max(1e-9);
        let max_demand = inst.demand.iter().copied().fold(0.0f64, f64::max);
        let load = if max_demand > 0.0 {
            (max_arc / max_demand).clamp(0.1, 1000.0)
        } else {
            1.0
        };
        Penalties {
            pen: Penalty {
                load,
                cost: 1.0,
                items: max_arc,
            },
            seen: 0,
            ok: [0; 3],
        }
    }

    fn record(&mut self, inst: &Instance, routes: &[Vec<usize>]) {
        let mut ok = [true; 3];
        for r in routes {
            let s = inst.route_stats(r);
            ok[0] &= inst.capacity.is_none_or(|c| s.load <= c);
            ok[1] &= inst.max_route_cost.is_none_or(|m| s.cost() <= m);
            ok[2] &= inst.max_items.is_none_or(|m| s.items <= u64::from(m));
        }
        for (count, good) in self.ok.iter_mut().zip(ok) {
            *count += usize::from(good);
        }
        self.seen += 1;
        if self.seen == ADAPT_EVERY {
            let weights = [&mut self.pen.load, &mut self.pen.cost, &mut self.pen.items];
            for (w, &count) in weights.into_iter().zip(&self.ok) {
                let share = count as f64 / ADAPT_EVERY as f64;
                if share < TARGET_FEASIBLE - 0.05 {
                    *w = (*w * 1.2).min(1e9);
                } else if share > TARGET_FEASIBLE + 0.05 {
                    *w = (*w * 0.85).max(1e-6);
                }
            }
            self.seen = 0;
            self.ok = [0; 3];
        }
    }
}

/// Decoding, split, local search and repair of one giant tour.
struct Educator<'a> {
    inst: &'a Instance,
    ls: LocalSearch<'a>,
    penalties: Penalties,
    packed: Vec<u64>,
    giant: Vec<usize>,
}

impl<'a> Educator<'a> {
    /// The split of the giant tour of `keys` (no local search) and its
    /// objective.
    fn split_only(&mut self, keys: &[f64]) -> (Vec<Vec<usize>>, f64) {
        decode(keys, &mut self.packed, &mut self.giant);
        let routes =
            split_routes(self.inst, &self.giant).unwrap_or_else(|| vec![self.giant.clone()]);
        let cost = self.inst.objective(&routes);
        (routes, cost)
    }

    /// The routes of `keys` after local search (feasible), their giant
    /// tour written back into `keys`, and their objective.
    fn educate(&mut self, keys: &mut [f64], rng: &mut ChaCha8Rng) -> (Vec<Vec<usize>>, f64) {
        let inst = self.inst;
        decode(keys, &mut self.packed, &mut self.giant);
        let start = split_routes(inst, &self.giant).unwrap_or_else(|| vec![self.giant.clone()]);
        let pen = self.penalties.pen;
        let mut routes = self.ls.run(&start, pen, rng);
        self.penalties.record(inst, &routes);
        for k in [10.0, 100.0] {
            if feasible(inst, &routes) {
                break;
            }
            routes = self.ls.run(&routes, pen.scaled(k), rng);
        }
        if !feasible(inst, &routes) {
            let giant: Vec<usize> = routes.concat();
            routes = split_routes(inst, &giant).unwrap_or(start);
        }
        let giant: Vec<usize> = routes.concat();
        encode(&giant, keys);
        let cost = inst.objective(&routes);
        (routes, cost)
    }
}

fn feasible(inst: &Instance, routes: &[Vec<usize>]) -> bool {
    routes.iter().all(|r| inst.route_feasible(r))
}

/// Runs the swarm (the instance is validated).
pub(super) fn run(
    inst: &Instance,
    cfg: &PlannerConfig,
    progress: &mut dyn FnMut(usize, usize),
) -> Solution {
    let iterations = cfg.iterations;
    let m = inst.n - 1;
    if m == 0 {
        progress(0, iterations);
        for t in 1..=iterations {
            progress(t, iterations);
        }
        return Solution {
            routes: Vec::new(),
            cost: 0.0,
            convergence: vec![0.0; iterations + 1],
        };
    }
    let mut rng = ChaCha8Rng::seed_from_u64(cfg.seed);
    let sym = Matrix::from_costs(&DenseCosts::from_fn(inst.n, |i, j| inst.c(i, j)));
    let neigh = neighbours(inst, granular(inst.n));
    let mut edu = Educator {
        inst,
        ls: LocalSearch::new(inst, &neigh),
        penalties: Penalties::new(inst),
        packed: Vec::new(),
        giant: Vec::new(),
    };

    let particles = cfg.particles.max(1);
    let k = if cfg.clusters == 0 {
        kmeans::auto_clusters(m)
    } else {
        cfg.clusters
    };
    let groups = kmeans::cluster(&sym, k, &mut rng);
    let mut x = Vec::with_capacity(particles);
    let mut v = Vec::with_capacity(particles);
    for p in 0..particles {
        let how = match p {
            0 => ClusterOrder::Nearest,
            _ if p % 2 == 1 => ClusterOrder::RandomisedNearest,
            _ => ClusterOrder::Random,
        };
        let init = kmeans::initial_order(&sym, &groups, how, &mut rng);
        let (keys, vel) = initial_keys(&init, m, p > 0, &mut rng);
        x.push(keys);
        v.push(vel);
    }
    let mut bests = Bests {
        pbest: x.clone(),
        pbest_cost: vec![f64::INFINITY; particles],
        pbest_routes: vec![Vec::new(); particles],
        gbest: x[0].clone(),
        routes: Vec::new(),
        cost: f64::INFINITY,
    };
    // Every initial particle is split (cheap); only the best
    // `initial_educations` of them by split cost are educated now, the
    // others wait for their turn in the iterations.
    let split_all: Vec<(Vec<Vec<usize>>, f64)> =
        x.iter().map(|keys| edu.split_only(keys)).collect();
    let mut rank: Vec<usize> = (0..particles).collect();
    rank.sort_by(|&a, &b| split_all[a].1.total_cmp(&split_all[b].1).then(a.cmp(&b)));
    let initial_educations =
        (INITIAL_EDUCATION_WORK / inst.n).clamp(MIN_INITIAL_EDUCATIONS.min(particles), particles);
    let mut educate_now = vec![false; particles];
    for &i in rank.iter().take(initial_educations) {
        educate_now[i] = true;
    }
    for (i, (keys, split)) in x.iter_mut().zip(split_all).enumerate() {
        let (routes, cost) = if educate_now[i] {
            edu.educate(keys, &mut rng)
        } else {
            split
        };
        bests.consider(i, keys, routes, cost);
    }
    let mut xo = Crossover::default();
    // Polar angles of the nodes around the depot (empty without coordinates).
    let angle: Vec<f64> = inst.coords.as_ref().map_or_else(Vec::new, |xy| {
        xy.iter()
            .map(|p| (p[1] - xy[0][1]).atan2(p[0] - xy[0][0]))
            .collect()
    });
    let mut convergence = Vec::with_capacity(iterations + 1);
    convergence.push(bests.cost);
    progress(0, iterations);
    // The budget after initialisation, spread evenly over the iterations,
    // particles taken in turn, at most one education per particle and
    // iteration: a number of educations, from 151 to 301 nodes capped by
    // the local search's work.
    let budget = budget(inst.n);
    let work0 = edu.ls.work;
    let mut next = 0usize;
    let mut done = 0usize;
    let per = iterations.max(1) as u64;
    for t in 1..=iterations {
        let w = inertia(cfg, t);
        let step = ((1.0 - t as f64) * cfg.beta).exp();
        let cap = particles * t;
        loop {
            let more = match budget {
                Budget::Educations(b) => done < (b * t / iterations.max(1)).min(cap),
                Budget::Capped(b, work) => {
                    done < (b * t / iterations.max(1)).min(cap)
                        && (edu.ls.work - work0 < work * t as u64 / per
                            || done < MIN_EDUCATIONS * t / iterations.max(1))
                }
            };
            if !more {
                break;
            }
            let i = next;
            next = (next + 1) % particles;
            done += 1;
            let (keys, vel) = (&mut x[i], &mut v[i]);
            if particles >= 2 && rng.random_bool(CROSSOVER_SHARE) {
                let a = bests.tournament(&mut rng);
                let b = bests.tournament(&mut rng);
                if rng.random_bool(ROUTE_CROSSOVER_SHARE) {
                    let ra = &bests.pbest_routes[a];
                    route_crossover(ra, &angle, &bests.pbest[b], keys, &mut xo, &mut rng);
                } else {
                    crossover(&bests.pbest[a], &bests.pbest[b], keys, &mut xo, &mut rng);
                }
            } else {
                move_particle(
                    keys,
                    vel,
                    &bests.pbest[i],
                    &bests.gbest,
                    cfg,
                    (w, step),
                    &mut rng,
                );
            }
            let (routes, cost) = edu.educate(keys, &mut rng);
            bests.consider(i, keys, routes, cost);
        }
        convergence.push(bests.cost);
        progress(t, iterations);
    }
    // A last, wider local search on the best solution.
    if !bests.routes.is_empty() {
        let wide = neighbours(inst, FINAL_GRANULAR);
        let mut ls = LocalSearch::new(inst, &wide);
        let pen = edu.penalties.pen.scaled(100.0);
        let routes = ls.run(&bests.routes, pen, &mut rng);
        if feasible(inst, &routes) {
            let cost = inst.objective(&routes);
            if cost < bests.cost {
                bests.cost = cost;
                bests.routes = routes;
                if let Some(last) = convergence.last_mut() {
                    *last = cost;
                }
            }
        }
    }
    Solution {
        routes: bests.routes,
        cost: bests.cost,
        convergence,
    }
}

/// What the iterations may spend after initialisation.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(super) enum Budget {
    /// This many educations.
    Educations(usize),
    /// This many educations, fewer if the local search's work
    /// ([`LocalSearch::work`](super::ls::LocalSearch)) reaches the second
    /// figure first.
    Capped(usize, u64),
}

/// The budget of an instance of `n` nodes (see `WIDE_BUDGET_N`).
pub(super) fn budget(n: usize) -> Budget {
    let educations =
        |work: usize| Budget::Educations((work / n).clamp(MIN_EDUCATIONS, MAX_EDUCATIONS));
    if n <= LARGE_BUDGET_N {
        educations(WIDE_EDUCATION_WORK)
    } else if n <= WIDE_BUDGET_N {
        match educations(LARGE_EDUCATION_WORK) {
            Budget::Educations(b) => Budget::Capped(b, WORK_BUDGET),
            other => other,
        }
    } else {
        educations(EDUCATION_WORK)
    }
}

/// Personal and global bests (feasible solutions).
struct Bests {
    pbest: Vec<Vec<f64>>,
    pbest_cost: Vec<f64>,
    /// The routes of each personal best.
    pbest_routes: Vec<Vec<Vec<usize>>>,
    gbest: Vec<f64>,
    routes: Vec<Vec<usize>>,
    cost: f64,
}

impl Bests {
    /// Binary tournament on the personal bests.
    fn tournament(&self, rng: &mut ChaCha8Rng) -> usize {
        let k = self.pbest.len();
        let a = rng.random_range(0..k);
        let b = rng.random_range(0..k);
        if self.pbest_cost[b] < self.pbest_cost[a] {
            b
        } else {
            a
        }
    }

    fn consider(&mut self, i: usize, keys: &[f64], routes: Vec<Vec<usize>>, cost: f64) {
        if cost < self.pbest_cost[i] {
            self.pbest_cost[i] = cost;
            self.pbest[i].copy_from_slice(keys);
            self.pbest_routes[i].clone_from(&routes);
        }
        if cost < self.cost {
            self.cost = cost;
            self.gbest.copy_from_slice(keys);
            self.routes = routes;
        }
    }
}
