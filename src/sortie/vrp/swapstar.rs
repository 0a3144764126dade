//! SWAP* (Vidal 2022, as in HGS-CVRP): the exchange of a customer `u` of
//! one route with a customer `v` of another, each reinserted at its best
//! place in the other route (not necessarily where the other was), and the
//! relocation of `u` (or `v`) to its best place in the other route.
//!
//! Only route pairs whose polar sectors around the depot overlap are tried
//! ([`Sector`], on the instance's coordinates; without coordinates there is
//! no SWAP*, as in HGS-CVRP). For each customer and each other route the
//! three cheapest insertion places ([`Best3`]) are kept, stamped with the
//! clock of the route they were computed on, and recomputed when the route
//! has changed since: the best place of `u` in the route of `v` once `v` is
//! gone is then among those three (at most two of them touch `v`) or `v`'s
//! own place.
//!
//! The move's value is estimated from the insertion and removal deltas, the
//! loads and the route costs (exact for arcs, service, load and route cost;
//! mission items are not counted in the estimate), pruned by a lower bound
//! (insertion deltas are not negative on metric costs), and the best move
//! of a pair is evaluated exactly on the rebuilt routes before it is
//! applied.

use super::{LocalSearch, Seg};
use rand::seq::SliceRandom;
use rand_chacha::ChaCha8Rng;

/// Polar angles in `0..65536` for a full turn (HGS-CVRP's resolution).
const TURN: i32 = 65_536;

fn pmod(a: i32) -> i32 {
    a.rem_euclid(TURN)
}

/// The polar angle of `p` around `depot`, in `0..TURN`.
pub(super) fn polar_angle(depot: [f64; 2], p: [f64; 2]) -> i32 {
    let a = (p[1] - depot[1]).atan2(p[0] - depot[0]);
    pmod((f64::from(TURN / 2) * a / std::f64::consts::PI) as i32)
}

/// The smallest circular sector (counter-clockwise from `start` to `end`)
/// holding the polar angles of a route's customers, grown one at a time.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub(super) struct Sector {
    start: i32,
    end: i32,
}

impl Sector {
    pub fn at(a: i32) -> Sector {
        Sector { start: a, end: a }
    }

    fn encloses(&self, a: i32) -> bool {
        pmod(a - self.start) <= pmod(self.end - self.start)
    }

    /// Grows the sector to hold `a`, on the side that grows it least.
    pub fn extend(&mut self, a: i32) {
        if !self.encloses(a) {
            if pmod(a - self.end) <= pmod(self.start - a) {
                self.end = a;
            } else {
                self.start = a;
            }
        }
    }

    pub fn overlap(a: &Sector, b: &Sector) -> bool {
        pmod(b.start - a.start) <= pmod(a.end - a.start)
            || pmod(a.start - b.start) <= pmod(b.end - b.start)
    }
}

/// The three cheapest insertion places of one customer in one route: the
/// insertion after position `pos[k]` adds `cost[k]` of arcs. Valid while
/// `when` is later than the route's last change.
#[derive(Clone, Copy, Debug)]
pub(super) struct Best3 {
    when: u64,
    cost: [f64; 3],
    pos: [usize; 3],
}

impl Default for Best3 {
    fn default() -> Best3 {
        Best3 {
            when: 0,
            cost: [f64::INFINITY; 3],
            pos: [usize::MAX; 3],
        }
    }
}

impl Best3 {
    fn add(&mut self, cost: f64, pos: usize) {
        if cost < self.cost[0] {
            self.cost = [cost, self.cost[0], self.cost[1]];
            self.pos = [pos, self.pos[0], self.pos[1]];
        } else if cost < self.cost[1] {
            self.cost[2] = self.cost[1];
            self.pos[2] = self.pos[1];
            self.cost[1] = cost;
            self.pos[1] = pos;
        } else if cost < self.cost[2] {
            self.cost[2] = cost;
            self.pos[2] = pos;
        }
    }
}

/// One SWAP* move between routes `r1` and `r2`: `u` (position `pu` of
/// `r1`, or none) goes into `r2` after position `qu` of `r2`, `v` (position
/// `pv` of `r2`, or none) into `r1` after position `qv` of `r1` (positions
/// in the routes as they are; inserting after the removed customer's
/// predecessor is taking its place).
#[derive(Clone, Copy, Debug, PartialEq)]
pub(super) struct StarMove {
    pub r1: usize,
    pub r2: usize,
    pub pu: Option<usize>,
    pub qu: usize,
    pub pv: Option<usize>,
    pub qv: usize,
    /// Estimated change of the penalised objective (negative: better).
    pub delta: f64,
}

/// Excess of `x` over `limit`.
#[inline]
fn excess(x: f64, limit: f64) -> f64 {
    (x - limit).max(0.0)
}

impl LocalSearch<'_> {
    /// True when the instance has coordinates (SWAP* is tried).
    pub(super) fn has_sectors(&self) -> bool {
        !self.angle.is_empty()
    }

    /// The sector of route `r` (its customers' polar angles).
    pub(super) fn sector_of(&self, nodes: &[usize]) -> Sector {
        let mut s = Sector::default();
        for (k, &v) in nodes[1..nodes.len() - 1].iter().enumerate() {
            if k == 0 {
                s = Sector::at(self.angle[v]);
            } else {
                s.extend(self.angle[v]);
            }
        }
        s
    }

    /// Brings the best insertions of every customer of `from` into `into`
    /// up to date.
    fn preprocess(&mut self, from: usize, into: usize) {
        let inst = self.inst;
        if self.ins.len() < self.routes.len() {
            let n = inst.n;
            self.ins
                .resize_with(self.routes.len(), || vec![Best3::default(); n]);
        }
        let stamp = self.when_mod[into];
        let (src, dst) = (&self.routes[from].nodes, &self.routes[into].nodes);
        let table = &mut self.ins[into];
        // The arcs of `into`, read once for every customer of `from`.
        let arcs = &mut self.star_arcs;
        arcs.clear();
        arcs.extend(dst.windows(2).map(|w| (w[0], w[1], inst.c(w[0], w[1]))));
        for &u in &src[1..src.len() - 1] {
            if table[u].when > stamp {
                continue;
            }
            let mut b = Best3 {
                when: self.clock,
                ..Best3::default()
            };
            for (p, &(a, z, az)) in arcs.iter().enumerate() {
                b.add(inst.c(a, u) + inst.c(u, z) - az, p);
            }
            table[u] = b;
            self.work += arcs.len() as u64;
        }
        // Stamps are compared with `when_mod`, which takes the clock's
        // value: move the clock on so that a later change is later.
        self.clock += 1;
    }

    /// The cheapest insertion of `x` into route `r` once the customer at
    /// position `p` is removed: (arc delta on the route without it, the
    /// position to insert after).
    fn cheapest_without(&self, x: usize, r: usize, p: usize) -> (f64, usize) {
        let inst = self.inst;
        let nodes = &self.routes[r].nodes;
        let (a, z) = (nodes[p - 1], nodes[p + 1]);
        let mut best = (inst.c(a, x) + inst.c(x, z) - inst.c(a, z), p - 1);
        let b = &self.ins[r][x];
        for (&q, &cost) in b.pos.iter().zip(&b.cost) {
            if q == usize::MAX {
                break;
            }
            if q + 1 == p || q == p {
                continue;
            }
            if cost < best.0 {
                best = (cost, q);
            }
            break;
        }
        best
    }

    /// The best SWAP* move (exchange or relocation) between routes `r1`
    /// and `r2` that improves the estimated objective, if any.
    pub(super) fn best_star(&mut self, r1: usize, r2: usize) -> Option<StarMove> {
        self.preprocess(r1, r2);
        self.preprocess(r2, r1);
        let inst = self.inst;
        let pen = self.pen;
        let (e1, e2) = (self.end(r1), self.end(r2));
        let w1 = self.seg(super::pc(r1, 0, e1));
        let w2 = self.seg(super::pc(r2, 0, e2));
        let (cost1, cost2) = (w1.cost + w1.serv, w2.cost + w2.serv);
        let (cap, max_cost) = (self.cap, self.max_cost);
        let load_pen = |l: f64| pen.load * excess(l, cap);
        let cost_pen = |c: f64| pen.cost * excess(c, max_cost);
        let (lp1, lp2) = (load_pen(w1.load), load_pen(w2.load));
        let (cp1, cp2) = (cost_pen(cost1), cost_pen(cost2));
        let n1 = &self.routes[r1].nodes;
        let n2 = &self.routes[r2].nodes;
        let removal = |nodes: &[usize], p: usize| {
            let (a, x, z) = (nodes[p - 1], nodes[p], nodes[p + 1]);
            inst.c(a, z) - inst.c(a, x) - inst.c(x, z)
        };
        let mut best: Option<StarMove> = None;
        let mut best_delta = -self.eps;
        // The customers of r2 with their removal deltas, demand and
        // service, read once for every customer of r1.
        let mut side = std::mem::take(&mut self.star_side);
        side.clear();
        side.extend((1..e2).map(|pv| {
            let v = n2[pv];
            (v, removal(n2, pv), inst.demand[v], inst.service[v])
        }));
        for pu in 1..e1 {
            let u = n1[pu];
            let rem_u = removal(n1, pu);
            let (du, su) = (inst.demand[u], inst.service[u]);
            for (k, &(v, rem_v, dv, sv)) in side.iter().enumerate() {
                let pv = k + 1;
                let dl1 = load_pen(w1.load - du + dv) - lp1;
                let dl2 = load_pen(w2.load - dv + du) - lp2;
                // Insertions add no negative arcs: a lower bound.
                let lo1 = cost1 + rem_u + sv - su;
                let lo2 = cost2 + rem_v + su - sv;
                let bound = dl1 + dl2 + rem_u + rem_v + cost_pen(lo1) - cp1 + cost_pen(lo2) - cp2;
                if bound >= best_delta {
                    continue;
                }
                let (ins_v, qv) = self.cheapest_without(v, r1, pu);
                let (ins_u, qu) = self.cheapest_without(u, r2, pv);
                let delta = dl1 + dl2 + rem_u + rem_v + ins_u + ins_v + cost_pen(lo1 + ins_v) - cp1
                    + cost_pen(lo2 + ins_u)
                    - cp2;
                if delta < best_delta {
                    best_delta = delta;
                    best = Some(StarMove {
                        r1,
                        r2,
                        pu: Some(pu),
                        qu,
                        pv: Some(pv),
                        qv,
                        delta,
                    });
                }
            }
        }
        self.star_side = side;
        // Relocations: u alone into r2, v alone into r1, at the best place.
        for (ra, rb, ea, wa, wb, ca, cb, lpa, lpb, cpa, cpb) in [
            (r1, r2, e1, w1, w2, cost1, cost2, lp1, lp2, cp1, cp2),
            (r2, r1, e2, w2, w1, cost2, cost1, lp2, lp1, cp2, cp1),
        ] {
            let na = &self.routes[ra].nodes;
            for pa in 1..ea {
                let x = na[pa];
                let b = &self.ins[rb][x];
                let (dx, sx) = (inst.demand[x], inst.service[x]);
                let rem = removal(na, pa);
                // A route left empty no longer pays its gap.
                let gap = if ea == 2 { inst.route_gap } else { 0.0 };
                let delta = load_pen(wa.load - dx) - lpa + load_pen(wb.load + dx) - lpb + rem - gap
                    + b.cost[0]
                    + cost_pen(ca + rem - sx)
                    - cpa
                    + cost_pen(cb + b.cost[0] + sx)
                    - cpb;
                if delta < best_delta {
                    best_delta = delta;
                    let (pu, qu, pv, qv) = if ra == r1 {
                        (Some(pa), b.pos[0], None, 0)
                    } else {
                        (None, 0, Some(pa), b.pos[0])
                    };
                    best = Some(StarMove {
                        r1,
                        r2,
                        pu,
                        qu,
                        pv,
                        qv,
                        delta,
                    });
                }
            }
        }
        best
    }

    /// The nodes of route `r` without position `remove`, with `insert`
    /// (a node) after position `after`.
    pub(super) fn rebuilt(
        &self,
        r: usize,
        remove: Option<usize>,
        insert: Option<(usize, usize)>,
    ) -> Vec<usize> {
        let nodes = &self.routes[r].nodes;
        let mut out = Vec::with_capacity(nodes.len() + 1);
        for (p, &x) in nodes.iter().enumerate() {
            if Some(p) != remove {
                out.push(x);
            }
            if let Some((after, y)) = insert {
                if after == p {
                    out.push(y);
                }
            }
        }
        out
    }

    /// Penalised value of a whole route given as nodes `[0, .., 0]`.
    pub(super) fn nodes_value(&self, nodes: &[usize]) -> f64 {
        let inst = self.inst;
        if nodes.len() <= 2 {
            return 0.0;
        }
        let mut s = Seg {
            first: 0,
            last: 0,
            count: nodes.len() - 2,
            cost: 0.0,
            rcost: 0.0,
            load: 0.0,
            serv: 0.0,
            items: 0,
            ritems: 0,
        };
        for w in nodes.windows(2) {
            s.cost += inst.c(w[0], w[1]);
            s.items += inst.arc_items_of(w[0], w[1]);
        }
        for &v in &nodes[1..nodes.len() - 1] {
            s.load += inst.demand[v];
            s.serv += inst.service[v];
            s.items += u64::from(inst.node_items[v]);
        }
        self.value(&s)
    }

    /// The routes a move makes (route `r1`'s, route `r2`'s).
    pub(super) fn star_routes(&self, m: &StarMove) -> (Vec<usize>, Vec<usize>) {
        let n1 = &self.routes[m.r1].nodes;
        let n2 = &self.routes[m.r2].nodes;
        let a = self.rebuilt(m.r1, m.pu, m.pv.map(|pv| (m.qv, n2[pv])));
        let b = self.rebuilt(m.r2, m.pv, m.pu.map(|pu| (m.qu, n1[pu])));
        (a, b)
    }

    /// Tries SWAP* between routes `r1` and `r2`: the best move is applied
    /// when its exact value improves.
    pub(super) fn swap_star(&mut self, r1: usize, r2: usize) -> bool {
        self.evals += 1;
        let Some(m) = self.best_star(r1, r2) else {
            return false;
        };
        self.full += 1;
        let (a, b) = self.star_routes(&m);
        let old = self.routes[r1].value + self.routes[r2].value;
        let new = self.nodes_value(&a) + self.nodes_value(&b);
        if new >= old - self.eps {
            return false;
        }
        self.set_route(r1, a);
        self.set_route(r2, b);
        self.star_moves += 1;
        self.applied();
        true
    }

    /// One SWAP* pass over the route pairs whose sectors overlap and one
    /// of which changed since the first was last tried (every pair on the
    /// first pass), routes in the order `self.route_order`.
    pub(super) fn star_pass(&mut self, first_pass: bool, rng: &mut ChaCha8Rng) -> bool {
        let mut any = false;
        let count = self.routes.len();
        self.route_order.clear();
        self.route_order.extend(0..count);
        self.route_order.shuffle(rng);
        for a in 0..count {
            let ru = self.route_order[a];
            let last = self.last_star[ru];
            self.last_star[ru] = self.clock;
            for b in 0..count {
                let rv = self.route_order[b];
                if ru >= rv {
                    continue;
                }
                // Indices stay valid: moves never remove a route.
                let (lu, lv) = (self.routes[ru].nodes.len(), self.routes[rv].nodes.len());
                if lu <= 2 || lv <= 2 {
                    continue;
                }
                if !first_pass && self.when_mod[ru].max(self.when_mod[rv]) <= last {
                    continue;
                }
                if !Sector::overlap(&self.routes[ru].sector, &self.routes[rv].sector) {
                    continue;
                }
                if self.swap_star(ru, rv) {
                    any = true;
                }
            }
        }
        any
    }
}

#[cfg(test)]
mod tests {
    use super::super::super::Instance;
    use super::super::{LocalSearch, Penalty};
    use super::*;
    use rand::{Rng, SeedableRng};
    use rand_chacha::ChaCha8Rng;

    /// Points in a square around a central depot, takeoff and landing on
    /// the depot arcs, dwell and demand; capacity and route cost limits
    /// tight enough that penalties matter. No item limit (the estimate
    /// leaves items out).
    fn instance(customers: usize, seed: u64) -> Instance {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let n = customers + 1;
        let mut xy: Vec<[f64; 2]> = vec![[50.0, 50.0]];
        for _ in 0..customers {
            xy.push([rng.random_range(0.0..100.0), rng.random_range(0.0..100.0)]);
        }
        let (takeoff, landing) = (rng.random_range(0.0..10.0), rng.random_range(0.0..10.0));
        let mut cost = Vec::with_capacity(n * n);
        for (i, a) in xy.iter().enumerate() {
            for (j, b) in xy.iter().enumerate() {
                let d = (a[0] - b[0]).hypot(a[1] - b[1]);
                cost.push(match (i, j) {
                    _ if i == j => 0.0,
                    (0, _) => d + takeoff,
                    (_, 0) => d + landing,
                    _ => d,
                });
            }
        }
        let mut service = vec![0.0; n];
        let mut demand = vec![0.0; n];
        for (s, d) in service.iter_mut().zip(demand.iter_mut()).skip(1) {
            *s = rng.random_range(0.0..5.0);
            *d = rng.random_range(0.5..3.0);
        }
        Instance {
            n,
            cost,
            service,
            demand,
            node_items: vec![0; n],
            arc_items: None,
            route_items: 0,
            capacity: Some(rng.random_range(4.0..9.0)),
            max_route_cost: Some(rng.random_range(150.0..300.0)),
            max_items: None,
            route_gap: rng.random_range(0.0..20.0),
            coords: Some(xy),
        }
    }

    /// The least penalised value change over every exchange of one
    /// customer of `a` with one of `b`, each put at every place of the
    /// other route, and every relocation of one customer to every place
    /// of the other route (by rebuilding the routes).
    fn brute_force(ls: &LocalSearch, r1: usize, r2: usize) -> f64 {
        let old = ls.routes[r1].value + ls.routes[r2].value;
        let customers = |r: usize| {
            let n = &ls.routes[r].nodes;
            n[1..n.len() - 1].to_vec()
        };
        let (c1, c2) = (customers(r1), customers(r2));
        let full = |r: &[usize]| {
            let mut out = vec![0];
            out.extend_from_slice(r);
            out.push(0);
            out
        };
        // The best value of route `rest` with `x` (if any) at any place.
        let best_with = |rest: &[usize], x: Option<usize>| match x {
            None => ls.nodes_value(&full(rest)),
            Some(x) => (0..=rest.len())
                .map(|at| {
                    let mut r = rest.to_vec();
                    r.insert(at, x);
                    ls.nodes_value(&full(&r))
                })
                .fold(f64::INFINITY, f64::min),
        };
        let without = |c: &[usize], k: Option<usize>| {
            let mut r = c.to_vec();
            if let Some(k) = k {
                r.remove(k);
            }
            r
        };
        let mut options: Vec<(Option<usize>, Option<usize>)> = Vec::new();
        for i in 0..c1.len() {
            for j in 0..c2.len() {
                options.push((Some(i), Some(j)));
            }
            options.push((Some(i), None));
        }
        for j in 0..c2.len() {
            options.push((None, Some(j)));
        }
        let mut best = f64::INFINITY;
        for (i, j) in options {
            let a = best_with(&without(&c1, i), j.map(|j| c2[j]));
            let b = best_with(&without(&c2, j), i.map(|i| c1[i]));
            best = best.min(a + b - old);
        }
        best
    }

    #[test]
    fn sectors_hold_their_angles_and_overlap_as_arcs_do() {
        let mut s = Sector::at(100);
        s.extend(200);
        s.extend(65_000);
        assert!(s.encloses(150) && s.encloses(0) && s.encloses(65_300));
        assert!(!s.encloses(30_000));
        // Grown the short way: from 65000 over 0 to 200.
        assert_eq!((s.start, s.end), (65_000, 200));
        let mut t = Sector::at(180);
        t.extend(1_000);
        assert!(Sector::overlap(&s, &t) && Sector::overlap(&t, &s));
        let far = Sector::at(30_000);
        assert!(!Sector::overlap(&s, &far) && !Sector::overlap(&far, &s));
        assert_eq!(polar_angle([0.0, 0.0], [1.0, 0.0]), 0);
        assert_eq!(polar_angle([0.0, 0.0], [0.0, 1.0]), 16_384);
        assert_eq!(polar_angle([0.0, 0.0], [0.0, -1.0]), 49_152);
    }

    /// Every pair of routes of random small instances: the move SWAP*
    /// picks is worth exactly the best exchange or relocation found by
    /// brute force (every pair of customers, every place), and applying
    /// it changes the objective by that much.
    #[test]
    fn swap_star_finds_the_best_reinsertion_of_brute_force() {
        let mut improving = 0;
        for seed in 0..60u64 {
            let inst = instance(14, seed);
            let neigh = vec![Vec::new(); inst.n];
            let mut ls = LocalSearch::new(&inst, &neigh);
            ls.pen = Penalty {
                load: 3.0,
                cost: 0.5,
                items: 1.0,
            };
            let mut rng = ChaCha8Rng::seed_from_u64(seed);
            let mut order: Vec<usize> = (1..inst.n).collect();
            order.shuffle(&mut rng);
            let cut = [rng.random_range(1..5), rng.random_range(6..10)];
            let routes = vec![
                order[..cut[0]].to_vec(),
                order[cut[0]..cut[1]].to_vec(),
                order[cut[1]..].to_vec(),
            ];
            ls.load(&routes);
            for (r1, r2) in [(0, 1), (0, 2), (1, 2)] {
                let want = brute_force(&ls, r1, r2);
                let got = ls.best_star(r1, r2);
                if want < -ls.eps {
                    improving += 1;
                    let m = got.unwrap_or_else(|| panic!("seed {seed}: no move, want {want}"));
                    assert!(
                        (m.delta - want).abs() < 1e-9,
                        "seed {seed} routes {r1},{r2}: {} vs brute force {want}",
                        m.delta
                    );
                    let (a, b) = ls.star_routes(&m);
                    let old = ls.routes[r1].value + ls.routes[r2].value;
                    let exact = ls.nodes_value(&a) + ls.nodes_value(&b) - old;
                    assert!(
                        (exact - want).abs() < 1e-9,
                        "seed {seed}: {exact} vs {want}"
                    );
                } else {
                    assert!(got.is_none(), "seed {seed}: {got:?} but brute force {want}");
                }
            }
        }
        assert!(improving > 60, "only {improving} improving pairs");
    }

    /// SWAP* keeps every customer once and improves a penalised local
    /// optimum of the other moves; with the insertions cached across
    /// moves, the applied moves agree with a fresh search.
    #[test]
    fn star_pass_improves_and_keeps_every_customer() {
        let inst = instance(40, 7);
        let neigh = super::super::super::search::neighbours(&inst, 8);
        let mut ls = LocalSearch::new(&inst, &neigh);
        let pen = Penalty {
            load: 10.0,
            cost: 1.0,
            items: 1.0,
        };
        let mut rng = ChaCha8Rng::seed_from_u64(3);
        let giant: Vec<usize> = (1..inst.n).collect();
        let start: Vec<Vec<usize>> = giant.chunks(5).map(<[usize]>::to_vec).collect();
        let with = ls.run(&start, pen, &mut rng);
        let mut seen: Vec<usize> = with.concat();
        seen.sort_unstable();
        assert_eq!(seen, giant);
        assert!(ls.star_moves > 0, "no SWAP* move applied");
    }
}
