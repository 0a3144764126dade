//! The improved PSO of the paper over random keys, optionally memetic.
//!
//! Encoding: a particle's position is a key vector `x` in `[0, 1]^m`, one key
//! per spray node; its visiting order is the argsort of the keys (ties broken
//! by node index, so decoding is deterministic). Its fitness is the closed
//! route length from home on the cost matrix.
//!
//! One iteration `t = 1..=T` follows the paper's steps:
//! - Step 5: inertia weight by eq. 15,
//!   `w = (w_max - w_min) exp((1 - t) alpha) + w_min`, and Cauchy mutation by eqs. 21-22 applied to every particle:
//!   `x_d <- x_d + x_d CM_d exp((1 - t) beta)` with `CM_d = tan(pi (u - 1/2))`.
//!   The paper writes one `CM` per particle; a single factor scales all keys
//!   alike and leaves a random-key order unchanged, so each key draws its own
//!   `CM_d`. As in the paper the mutated position is kept unconditionally
//!   (it is not evaluated on its own; Step 6 moves it on).
//! - Step 6: velocity and position by eq. 14 with fresh `r1, r2` per key,
//!   the velocity clamped to `[-v_max, v_max]` (`v_max` = 0.1 of the key
//!   range) and the keys to `[0, 1]` (the boundary value when crossed).
//! - Steps 3-4: decode, evaluate, personal bests by eq. 12 (replaced only by a
//!   strictly better position), global best by eq. 13.
//!
//! Initialisation: K-means clusters ([`super::kmeans`]); particle 0 visits
//! them nearest-next from home, the others in randomised-nearest or random
//! cluster orders; keys are the ranks `(r + 1/2) / m` plus uniform noise of
//! +-1.5 ranks, so neighbouring points swap and the population is diverse.
//! Initial velocities are uniform in +-1 rank.
//!
//! Memetic (beyond the paper): local search ([`super::local_search`]) on
//! the first `max(2, 2000 / n)` initial particles, on the best particle of
//! the iteration every `max(10, n / 100)` iterations, and an iterated local
//! search on the global best every iteration (`n / 20` kicks, 5 to 20).
//! Improved orders are written back into the keys (the ranks of the
//! improved order), so the swarm follows them. A final local search polishes
//! the global best. All of it is counted in iterations, so the work (and
//! the result) does not depend on the machine.

use super::kmeans::{self, ClusterOrder};
use super::local_search::{neighbour_lists, LocalSearch, NEIGHBOURS};
use super::{Matrix, OrderResult};
use crate::scenario::model::PlannerConfig;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// `v_max` as a fraction of the key range `[0, 1]`.
const V_MAX: f64 = 0.1;
/// Iterated-local-search kicks on the global best per iteration: n / 20,
/// within these bounds; each kick swaps segments of up to n / 10 nodes
/// (within the segment bounds). Measured on 1000 random points, 6 seeds:
/// 20 kicks give the same mean length as 40 (16 047 m vs 16 048 m) in
/// about 70 % of the time.
const KICKS_MIN: usize = 5;
const KICKS_MAX: usize = 20;
const SEGMENT_MIN: usize = 10;
const SEGMENT_MAX: usize = 100;
/// The best particle of an iteration is polished every `n / POLISH_EVERY_N`
/// iterations (every 10th iteration at least): a local search from a swarm
/// position costs O(n log n) flips of O(n).
const POLISH_EVERY_N: usize = 100;
const POLISH_MIN_EVERY: usize = 10;
/// Initial particles polished by local search: all for small n, fewer for
/// large n (about `INIT_POLISH_WORK / n`, at least 2).
const INIT_POLISH_WORK: usize = 2_000;

/// Argsort of `keys` (ties by index) as spray nodes `1..=m`, into `out`.
///
/// Keys are in `[0, 1]`; for speed each is quantised to 40 bits (steps of
/// about 1e-12) and packed above its 24-bit index into one integer, so one
/// primitive sort gives the order with ties broken by index.
pub(crate) fn decode(keys: &[f64], packed: &mut Vec<u64>, out: &mut Vec<usize>) {
    out.clear();
    if keys.len() < (1 << 24) {
        const SCALE: f64 = (1u64 << 40) as f64;
        packed.clear();
        packed.extend(keys.iter().enumerate().map(|(i, &k)| {
            let q = (k.clamp(0.0, 1.0) * SCALE) as u64;
            (q << 24) | i as u64
        }));
        packed.sort_unstable();
        out.extend(packed.iter().map(|&p| (p & 0xff_ffff) as usize + 1));
    } else {
        let mut idx: Vec<usize> = (0..keys.len()).collect();
        idx.sort_unstable_by(|&a, &b| keys[a].total_cmp(&keys[b]).then(a.cmp(&b)));
        out.extend(idx.iter().map(|&i| i + 1));
    }
}

/// Keys whose argsort is `order`: rank r gets (r + 1/2) / m.
pub(crate) fn encode(order: &[usize], keys: &mut [f64]) {
    let m = keys.len().max(1) as f64;
    for (rank, &node) in order.iter().enumerate() {
        if let Some(k) = keys.get_mut(node.wrapping_sub(1)) {
            *k = (rank as f64 + 0.5) / m;
        }
    }
}

/// Initial keys of a particle whose order is `init` (`m` keys): the ranks,
/// plus (`perturb`) uniform noise of +-1.5 ranks; and its initial velocity,
/// uniform in +-1 rank.
pub(crate) fn initial_keys(
    init: &[usize],
    m: usize,
    perturb: bool,
    rng: &mut ChaCha8Rng,
) -> (Vec<f64>, Vec<f64>) {
    let rank = 1.0 / m.max(1) as f64;
    let mut keys = vec![0.5; m];
    encode(init, &mut keys);
    if perturb {
        for key in keys.iter_mut() {
            *key = (*key + rng.random_range(-1.5..=1.5) * rank).clamp(0.0, 1.0);
        }
    }
    let vel: Vec<f64> = (0..m).map(|_| rng.random_range(-rank..=rank)).collect();
    (keys, vel)
}

/// Steps 5-6 of one iteration for one particle: Cauchy mutation (eq. 22)
/// with step factor `step`, then velocity and position by eq. 14 with
/// inertia `w`, both clamped. `(w, step)` come from [`inertia`] and
/// `exp((1 - t) beta)`.
pub(crate) fn move_particle(
    x: &mut [f64],
    v: &mut [f64],
    pbest: &[f64],
    gbest: &[f64],
    cfg: &PlannerConfig,
    (w, step): (f64, f64),
    rng: &mut ChaCha8Rng,
) {
    let m = x.len().min(v.len()).min(pbest.len()).min(gbest.len());
    for d in 0..m {
        // Step 5: Cauchy mutation (eq. 22).
        let u: f64 = rng.random();
        if x[d] != 0.0 {
            // (A zero key stays zero: skip the tangent.)
            x[d] = (x[d] + x[d] * cauchy(u) * step).clamp(0.0, 1.0);
        }
        // Step 6: eq. 14 with clamping.
        let r1: f64 = rng.random();
        let r2: f64 = rng.random();
        let vel = w * v[d] + cfg.c1 * r1 * (pbest[d] - x[d]) + cfg.c2 * r2 * (gbest[d] - x[d]);
        v[d] = if vel.is_finite() {
            vel.clamp(-V_MAX, V_MAX)
        } else {
            0.0
        };
        x[d] = (x[d] + v[d]).clamp(0.0, 1.0);
    }
}

/// Eq. 15.
pub fn inertia(cfg: &PlannerConfig, t: usize) -> f64 {
    (cfg.w_max - cfg.w_min) * ((1.0 - t as f64) * cfg.alpha).exp() + cfg.w_min
}

/// Eq. 21: a standard Cauchy variate from a uniform one.
pub fn cauchy(u: f64) -> f64 {
    (std::f64::consts::PI * (u - 0.5)).tan()
}

/// A swarm's positions, velocities, fitness and bests (also the coverage
/// cell order's swarm, `crate::coverage::route`).
pub(crate) struct Swarm {
    pub(crate) x: Vec<Vec<f64>>,
    pub(crate) v: Vec<Vec<f64>>,
    pub(crate) fit: Vec<f64>,
    pub(crate) pbest: Vec<Vec<f64>>,
    pub(crate) pbest_fit: Vec<f64>,
    pub(crate) gbest: Vec<f64>,
    pub(crate) gbest_order: Vec<usize>,
    pub(crate) gbest_fit: f64,
}

impl Swarm {
    /// An empty swarm of `particles` over `m` keys, nothing evaluated yet
    /// (`gbest_order` until one is).
    pub(crate) fn new(particles: usize, m: usize, gbest_order: Vec<usize>) -> Swarm {
        Swarm {
            x: Vec::with_capacity(particles),
            v: Vec::with_capacity(particles),
            fit: vec![f64::INFINITY; particles],
            pbest: Vec::with_capacity(particles),
            pbest_fit: vec![f64::INFINITY; particles],
            gbest: vec![0.5; m],
            gbest_order,
            gbest_fit: f64::INFINITY,
        }
    }

    /// Personal and global bests after particle `i` was evaluated.
    pub(crate) fn update_bests(&mut self, i: usize, order: &[usize]) {
        if self.fit[i] < self.pbest_fit[i] {
            self.pbest_fit[i] = self.fit[i];
            self.pbest[i].clone_from(&self.x[i]);
        }
        if self.fit[i] < self.gbest_fit {
            self.gbest_fit = self.fit[i];
            self.gbest.clone_from(&self.x[i]);
            self.gbest_order.clear();
            self.gbest_order.extend_from_slice(order);
        }
    }

    /// Writes an improved order into particle `i` (position and bests).
    fn adopt(&mut self, i: usize, order: &[usize], length: f64) {
        encode(order, &mut self.x[i]);
        self.fit[i] = length;
        self.update_bests(i, order);
    }
}

/// Runs the swarm on a symmetric matrix. See the module docs.
pub fn run(
    mat: &Matrix,
    cfg: &PlannerConfig,
    memetic: bool,
    progress: &mut dyn FnMut(usize, usize),
) -> OrderResult {
    let n = mat.n.max(1);
    let m = n - 1;
    let iterations = cfg.iterations;
    let mut rng = ChaCha8Rng::seed_from_u64(cfg.seed);
    if m <= 1 {
        let order: Vec<usize> = (1..n).collect();
        let length = mat.route_length(&order);
        progress(0, iterations);
        for t in 1..=iterations {
            progress(t, iterations);
        }
        return OrderResult {
            order,
            length,
            convergence: vec![length; iterations + 1],
        };
    }
    let particles = cfg.particles.max(1);

    // Initialisation: K-means clusters and cluster-ordered particles.
    let k = if cfg.clusters == 0 {
        kmeans::auto_clusters(m)
    } else {
        cfg.clusters
    };
    let groups = kmeans::cluster(mat, k, &mut rng);
    let mut swarm = Swarm::new(particles, m, (1..n).collect());
    let mut idx: Vec<u64> = Vec::with_capacity(m);
    let mut order = Vec::with_capacity(m);
    for p in 0..particles {
        let how = match p {
            0 => ClusterOrder::Nearest,
            _ if p % 2 == 1 => ClusterOrder::RandomisedNearest,
            _ => ClusterOrder::Random,
        };
        let init = kmeans::initial_order(mat, &groups, how, &mut rng);
        let (keys, vel) = initial_keys(&init, m, p > 0, &mut rng);
        swarm.pbest.push(keys.clone());
        swarm.x.push(keys);
        swarm.v.push(vel);
    }
    for i in 0..particles {
        decode(&swarm.x[i], &mut idx, &mut order);
        swarm.fit[i] = mat.route_length(&order);
        swarm.update_bests(i, &order);
    }

    let mut memo = if memetic {
        Some(Memetic::new(mat, &swarm.gbest_order))
    } else {
        None
    };
    if let Some(mm) = memo.as_mut() {
        let polish = particles.min((INIT_POLISH_WORK / n).max(2));
        for i in 0..polish {
            decode(&swarm.x[i], &mut idx, &mut order);
            let (better, len) = mm.polish(&order);
            swarm.adopt(i, &better, len);
        }
        mm.ls.load(&cycle(&swarm.gbest_order));
        mm.ls.optimise_all();
    }

    let mut convergence = Vec::with_capacity(iterations + 1);
    convergence.push(swarm.gbest_fit);
    progress(0, iterations);

    let kicks = (n / 20).clamp(KICKS_MIN, KICKS_MAX);
    let polish_every = (n / POLISH_EVERY_N).max(POLISH_MIN_EVERY);
    if let Some(mm) = memo.as_mut() {
        mm.ls.kick_segment = (n / 10).clamp(SEGMENT_MIN, SEGMENT_MAX);
    }
    for t in 1..=iterations {
        let w = inertia(cfg, t);
        let step = ((1.0 - t as f64) * cfg.beta).exp();
        let mut iter_best = (f64::INFINITY, 0usize);
        for i in 0..particles {
            move_particle(
                &mut swarm.x[i],
                &mut swarm.v[i],
                &swarm.pbest[i],
                &swarm.gbest,
                cfg,
                (w, step),
                &mut rng,
            );
            // Steps 3-4.
            decode(&swarm.x[i], &mut idx, &mut order);
            swarm.fit[i] = mat.route_length(&order);
            if swarm.fit[i] < iter_best.0 {
                iter_best = (swarm.fit[i], i);
            }
            swarm.update_bests(i, &order);
        }
        if let Some(mm) = memo.as_mut() {
            let i = iter_best.1;
            decode(&swarm.x[i], &mut idx, &mut order);
            if t % polish_every == 0 {
                let (better, len) = mm.polish(&order);
                swarm.adopt(i, &better, len);
            }
            if swarm.gbest_fit < mm.ls.length - 1e-9 {
                mm.ls.load(&cycle(&swarm.gbest_order));
                mm.ls.optimise_all();
            }
            mm.ls.iterate(kicks, &mut rng);
            let (better, len) = mm.current();
            if len < swarm.gbest_fit {
                swarm.gbest_fit = len;
                swarm.gbest_order = better;
                encode(&swarm.gbest_order, &mut swarm.gbest);
            }
        }
        convergence.push(swarm.gbest_fit);
        progress(t, iterations);
    }

    let (order, length) = match memo.as_mut() {
        Some(mm) => {
            let (better, len) = mm.polish(&swarm.gbest_order);
            if len < swarm.gbest_fit {
                (better, len)
            } else {
                (swarm.gbest_order.clone(), swarm.gbest_fit)
            }
        }
        None => (swarm.gbest_order.clone(), swarm.gbest_fit),
    };
    if let Some(last) = convergence.last_mut() {
        *last = last.min(length);
    }
    OrderResult {
        order,
        length,
        convergence,
    }
}

/// Home followed by `order`: the cycle the local search works on.
fn cycle(order: &[usize]) -> Vec<usize> {
    std::iter::once(0).chain(order.iter().copied()).collect()
}

/// The local-search side of the memetic swarm.
struct Memetic<'m> {
    mat: &'m Matrix,
    /// Iterated local search on the global best.
    ls: LocalSearch<'m>,
    /// Scratch local search for particles.
    scratch: LocalSearch<'m>,
}

impl<'m> Memetic<'m> {
    fn new(mat: &'m Matrix, gbest: &[usize]) -> Memetic<'m> {
        let (neigh, k) = neighbour_lists(mat, NEIGHBOURS);
        let start = cycle(gbest);
        let mut ls = LocalSearch::new(mat, neigh.clone(), k, &start);
        ls.optimise_all();
        let scratch = LocalSearch::new(mat, neigh, k, &start);
        Memetic { mat, ls, scratch }
    }

    /// Local optimum from `order`, and its length. Tiny instances (fewer
    /// than 4 spray nodes, where the moves do not apply) are enumerated.
    fn polish(&mut self, order: &[usize]) -> (Vec<usize>, f64) {
        if order.len() < 4 {
            return best_permutation(self.mat, order);
        }
        self.scratch.load(&cycle(order));
        self.scratch.optimise_all();
        let out = rest_after_home(&self.scratch.tour.cycle_from(0));
        let len = self.mat.route_length(&out);
        (out, len)
    }

    /// The global-best tour of the iterated local search.
    fn current(&self) -> (Vec<usize>, f64) {
        let out = rest_after_home(&self.ls.tour.cycle_from(0));
        let len = self.mat.route_length(&out);
        (out, len)
    }
}

fn rest_after_home(cycle: &[usize]) -> Vec<usize> {
    cycle.iter().skip(1).copied().collect()
}

/// The best order of up to three nodes by enumeration.
fn best_permutation(mat: &Matrix, order: &[usize]) -> (Vec<usize>, f64) {
    super::exact::best_permutation_by(order, 0.0, |o| mat.route_length(o))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn inertia_follows_eq_15() {
        let cfg = PlannerConfig::default();
        assert!((inertia(&cfg, 1) - cfg.w_max).abs() < 1e-12);
        let w200 = (cfg.w_max - cfg.w_min) * (-199.0 * cfg.alpha).exp() + cfg.w_min;
        assert!((inertia(&cfg, 200) - w200).abs() < 1e-12);
        assert!(inertia(&cfg, 50) < inertia(&cfg, 10));
    }

    #[test]
    fn cauchy_inverts_the_cumulative_distribution_eq_21() {
        for u in [0.1, 0.25, 0.5, 0.75, 0.9] {
            let cm = cauchy(u);
            let back = cm.atan() / std::f64::consts::PI + 0.5;
            assert!((back - u).abs() < 1e-12);
        }
        assert!(cauchy(0.5).abs() < 1e-12);
    }

    #[test]
    fn decoding_is_the_stable_argsort_of_the_keys() {
        let (mut idx, mut out) = (Vec::<u64>::new(), Vec::new());
        decode(&[0.7, 0.1, 0.7, 0.0], &mut idx, &mut out);
        assert_eq!(out, vec![4, 2, 1, 3]);
        let mut keys = vec![0.0; 4];
        encode(&out, &mut keys);
        decode(&keys, &mut idx, &mut out);
        assert_eq!(out, vec![4, 2, 1, 3]);
    }
}
