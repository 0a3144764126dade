//! Local search on routes, on granular neighbour lists.
//!
//! Routes are arrays `[0, v1, .., vk, 0]` with prefix sums of the forward
//! and the reversed arc costs, load, service and items, so that any
//! consecutive piece of a route, read forward or reversed, is summarised in
//! O(1) ([`Seg`]) and a move is evaluated exactly as the concatenation of a
//! few pieces (asymmetric arcs included: a reversed piece costs its reversed
//! arcs). For a customer `u` and each `v` among its nearest customers:
//!
//! - relocate `u` after or before `v`; relocate `(u, succ u)` after `v`,
//!   forward and reversed, and `(u, succ u, succ succ u)` forward (inside a
//!   route too: Or-opt);
//! - swap `u` with `v`, `(u, succ u)` with `v`, `(u, succ u)` with
//!   `(v, succ v)`;
//! - between routes, 2-opt* both ways (`u -> succ v` and `v -> succ u`, or
//!   `u -> v` with the tails reversed); inside a route, 2-opt (the path
//!   between `u` and `v` reversed);
//! - (after the first pass) `u`, `(u, succ u)` moved into an empty route,
//!   and the route of `u` cut after `u` into two;
//! - after each pass over the customers, SWAP* between routes whose polar
//!   sectors overlap ([`swapstar`], when the instance has coordinates).
//!
//! Before a move's bound, an arc pre-filter prices only the arcs it
//! changes (O(1), a few matrix reads): a move whose arcs alone add at least
//! the two routes' penalties, plus a margin well over float noise, is one
//! the bound refuses too, so the search makes the same moves, faster.
//!
//! The first improving move is applied. Capacity, route cost and items are
//! soft: their excess is charged with the weights in [`Penalty`]. A pair
//! `(u, v)` is skipped when neither route changed since `u` was last tried.

#[path = "swapstar.rs"]
mod swapstar;

use super::Instance;
use rand::seq::SliceRandom;
use rand_chacha::ChaCha8Rng;
use swapstar::{polar_angle, Best3, Sector};

/// SWAP* is tried up to this many nodes: on the bundled 1000-point job
/// (19 sorties of about 53 points whose sectors around home overlap) its
/// passes took the solver from 2 s to about 10 s of CPU.
const STAR_MAX_N: usize = 500;

/// Work of trying the moves of one pair `(u, v)` of the granular lists,
/// in the units of [`LocalSearch::work`], where one unit is one insertion
/// place priced by SWAP*'s preprocessing. Fitted on the CPU time of whole
/// runs on CVRPLIB X-n101..X-n261 and random 190-300-node instances of
/// 8-40 routes (2-core machine): about 230 ns a pair, 2 ns an insertion
/// place, the rest of the search (moves applied, SWAP*'s move loop, the
/// split) in proportion; within 15 % of the CPU time on every one.
pub(super) const WORK_PER_PAIR: u64 = 128;

/// Weights of the excess over each limit.
#[derive(Clone, Copy, Debug)]
pub(super) struct Penalty {
    pub load: f64,
    pub cost: f64,
    pub items: f64,
}

impl Penalty {
    pub fn scaled(&self, k: f64) -> Penalty {
        Penalty {
            load: self.load * k,
            cost: self.cost * k,
            items: self.items * k,
        }
    }
}

/// A consecutive piece of a route: its ends and totals, both directions.
#[derive(Clone, Copy, Debug)]
struct Seg {
    first: usize,
    last: usize,
    /// Customers in the piece.
    count: usize,
    cost: f64,
    /// Cost of the piece read backwards.
    rcost: f64,
    load: f64,
    serv: f64,
    items: u64,
    ritems: u64,
}

impl Seg {
    fn reversed(self) -> Seg {
        Seg {
            first: self.last,
            last: self.first,
            cost: self.rcost,
            rcost: self.cost,
            items: self.ritems,
            ritems: self.items,
            ..self
        }
    }
}

/// Positions `i..=j` of route `r`, reversed or not; empty when `i > j`.
#[derive(Clone, Copy, Debug)]
struct Piece {
    r: usize,
    i: usize,
    j: usize,
    rev: bool,
}

fn pc(r: usize, i: usize, j: usize) -> Piece {
    Piece {
        r,
        i,
        j,
        rev: false,
    }
}

fn pr(r: usize, i: usize, j: usize) -> Piece {
    Piece { r, i, j, rev: true }
}

/// Prefix sums at one position of a route.
#[derive(Clone, Copy, Debug, Default)]
struct Prefix {
    /// Σ of arcs `nodes[t] -> nodes[t+1]` for t < p; `cb` the arcs
    /// `nodes[t+1] -> nodes[t]`.
    cf: f64,
    cb: f64,
    /// Σ of demand and service of `nodes[t]`, t < p.
    ld: f64,
    sv: f64,
    /// Σ of node items of `nodes[t]`, t < p; arc items like `cf`, `cb`.
    ni: u64,
    af: u64,
    ab: u64,
}

#[derive(Clone, Debug, Default)]
struct Route {
    nodes: Vec<usize>,
    /// `pre[p]` for p in 0..=len (`pre[len]` closes the node sums).
    pre: Vec<Prefix>,
    value: f64,
    /// [`LocalSearch::side_bound`] of the whole route: `value - base` is
    /// what its penalties add (the slack of the arc pre-filter).
    base: f64,
    /// Polar sector of the customers (SWAP*; default without coordinates).
    sector: Sector,
}

pub(super) struct LocalSearch<'a> {
    inst: &'a Instance,
    neigh: &'a [Vec<usize>],
    pen: Penalty,
    cap: f64,
    max_cost: f64,
    max_items: f64,
    eps: f64,
    routes: Vec<Route>,
    route_of: Vec<usize>,
    pos_of: Vec<usize>,
    when_mod: Vec<u64>,
    /// Bounds of route `ru` without 1, 2, 3 nodes from `u` on, the same for
    /// every `v`: valid for `(u, ru, when_mod[ru])`.
    removal_key: (usize, usize, u64),
    removal: [f64; 3],
    last_test: Vec<u64>,
    clock: u64,
    order: Vec<usize>,
    /// Polar angle of each node around the depot (empty: no coordinates,
    /// no SWAP*).
    angle: Vec<i32>,
    /// `ins[r][u]`: the three best insertions of customer `u` into route `r`.
    ins: Vec<Vec<Best3>>,
    /// Clock when each route was last tried first in a SWAP* pair.
    last_star: Vec<u64>,
    route_order: Vec<usize>,
    /// Scratch of SWAP*: the arcs of a route (from, to, cost), and the
    /// customers of a route with their removal delta, demand and service.
    star_arcs: Vec<(usize, usize, f64)>,
    star_side: Vec<(usize, f64, f64, f64)>,
    /// Work done, in units of about 2 ns of CPU on the 2-core machine
    /// (see [`WORK_PER_PAIR`]): what the search's budget counts.
    pub work: u64,
    /// Moves applied, of them SWAP* moves.
    pub moves: u64,
    pub star_moves: u64,
    pub evals: u64,
    pub full: u64,
    /// The arc pre-filter before each move's bound (on by default; off
    /// only to test that it keeps the same moves).
    pub(super) prefilter: bool,
}

impl<'a> LocalSearch<'a> {
    pub fn new(inst: &'a Instance, neigh: &'a [Vec<usize>]) -> LocalSearch<'a> {
        let max_arc = inst.cost.iter().copied().fold(0.0f64, f64::max);
        LocalSearch {
            inst,
            neigh,
            pen: Penalty {
                load: 1.0,
                cost: 1.0,
                items: 1.0,
            },
            cap: inst.capacity.unwrap_or(f64::INFINITY),
            max_cost: inst.max_route_cost.unwrap_or(f64::INFINITY),
            max_items: inst.max_items.map_or(f64::INFINITY, f64::from),
            eps: 1e-9 * max_arc.max(1.0),
            routes: Vec::new(),
            route_of: vec![0; inst.n],
            pos_of: vec![0; inst.n],
            when_mod: Vec::new(),
            removal_key: (usize::MAX, 0, 0),
            removal: [0.0; 3],
            last_test: vec![0; inst.n],
            clock: 1,
            order: (1..inst.n).collect(),
            angle: inst
                .coords
                .as_ref()
                .filter(|_| inst.n <= STAR_MAX_N)
                .map_or_else(Vec::new, |xy| {
                    xy.iter().map(|&p| polar_angle(xy[0], p)).collect()
                }),
            ins: Vec::new(),
            last_star: Vec::new(),
            route_order: Vec::new(),
            star_arcs: Vec::new(),
            star_side: Vec::new(),
            work: 0,
            moves: 0,
            star_moves: 0,
            evals: 0,
            full: 0,
            prefilter: true,
        }
    }

    /// Local optimum from `routes` under the penalty weights `pen`.
    pub fn run(
        &mut self,
        routes: &[Vec<usize>],
        pen: Penalty,
        rng: &mut ChaCha8Rng,
    ) -> Vec<Vec<usize>> {
        self.pen = pen;
        self.load(routes);
        self.order.shuffle(rng);
        let mut loop_id = 0usize;
        loop {
            let mut improved = false;
            for k in 0..self.order.len() {
                let u = self.order[k];
                if self.improve_node(u, loop_id) {
                    improved = true;
                }
            }
            if self.has_sectors() && self.star_pass(loop_id == 0, rng) {
                improved = true;
            }
            // The first pass leaves out the moves into an empty route:
            // always make a second one.
            if !improved && loop_id > 0 {
                break;
            }
            loop_id += 1;
        }
        self.routes
            .iter()
            .filter(|r| r.nodes.len() > 2)
            .map(|r| r.nodes[1..r.nodes.len() - 1].to_vec())
            .collect()
    }

    fn load(&mut self, routes: &[Vec<usize>]) {
        self.routes.clear();
        self.when_mod.clear();
        self.last_star.clear();
        for r in routes.iter().filter(|r| !r.is_empty()) {
            let mut nodes = Vec::with_capacity(r.len() + 2);
            nodes.push(0);
            nodes.extend_from_slice(r);
            nodes.push(0);
            self.push_route(nodes);
        }
        self.push_route(vec![0, 0]);
        // The clock runs on across runs: the cached insertions and the
        // removal bounds are stamped with it.
        self.last_test.iter_mut().for_each(|t| *t = 0);
    }

    fn push_route(&mut self, nodes: Vec<usize>) {
        let idx = self.routes.len();
        self.routes.push(Route::default());
        self.when_mod.push(0);
        self.last_star.push(0);
        self.set_route(idx, nodes);
    }

    /// Replaces route `r` by `nodes` and refreshes its prefix sums.
    fn set_route(&mut self, r: usize, nodes: Vec<usize>) {
        let inst = self.inst;
        let len = nodes.len();
        let mut route = std::mem::take(&mut self.routes[r]);
        route.pre.clear();
        let mut acc = Prefix::default();
        for p in 0..len {
            let v = nodes[p];
            let mut at = acc;
            if p > 0 {
                let u = nodes[p - 1];
                at.cf += inst.c(u, v);
                at.cb += inst.c(v, u);
                at.af += inst.arc_items_of(u, v);
                at.ab += inst.arc_items_of(v, u);
            }
            // Node sums of this entry cover t < p: keep them from `acc`.
            route.pre.push(at);
            acc = at;
            if v != 0 {
                acc.ld += inst.demand[v];
                acc.sv += inst.service[v];
                acc.ni += u64::from(inst.node_items[v]);
                self.route_of[v] = r;
                self.pos_of[v] = p;
            }
        }
        route.pre.push(acc);
        if self.has_sectors() {
            route.sector = self.sector_of(&nodes);
        }
        route.nodes = nodes;
        self.routes[r] = route;
        let whole = self.seg(pc(r, 0, len - 1));
        self.routes[r].value = self.value(&whole);
        self.routes[r].base = self.side_bound(&[pc(r, 0, len - 1)]);
        self.when_mod[r] = self.clock;
        self.clock += 1;
    }

    #[inline]
    fn seg(&self, p: Piece) -> Seg {
        let r = &self.routes[p.r];
        let (i, j) = (p.i, p.j);
        let last_customer = r.nodes.len() - 2;
        let lo = i.max(1);
        let hi = j.min(last_customer);
        let (a, b, b1) = (&r.pre[i], &r.pre[j], &r.pre[j + 1]);
        let nodes = b1.ni - a.ni;
        let s = Seg {
            first: r.nodes[i],
            last: r.nodes[j],
            count: if hi >= lo { hi - lo + 1 } else { 0 },
            cost: b.cf - a.cf,
            rcost: b.cb - a.cb,
            load: b1.ld - a.ld,
            serv: b1.sv - a.sv,
            items: nodes + (b.af - a.af),
            ritems: nodes + (b.ab - a.ab),
        };
        if p.rev {
            s.reversed()
        } else {
            s
        }
    }

    /// Penalised value of a whole route (depot to depot), gap included.
    #[inline]
    fn value(&self, s: &Seg) -> f64 {
        if s.count == 0 {
            return 0.0;
        }
        let cost = s.cost + s.serv;
        let items = (s.items + u64::from(self.inst.route_items)) as f64;
        cost + self.inst.route_gap
            + self.pen.load * (s.load - self.cap).max(0.0)
            + self.pen.cost * (cost - self.max_cost).max(0.0)
            + self.pen.items * (items - self.max_items).max(0.0)
    }

    fn side_value(&self, pieces: &[Piece]) -> f64 {
        let inst = self.inst;
        let items_matter = inst.max_items.is_some();
        let mut acc: Option<Seg> = None;
        for &p in pieces {
            if p.i > p.j {
                continue;
            }
            let s = self.seg(p);
            acc = Some(match acc {
                None => s,
                Some(mut a) => {
                    a.cost += inst.c(a.last, s.first) + s.cost;
                    if items_matter {
                        a.items += inst.arc_items_of(a.last, s.first) + s.items;
                    }
                    a.last = s.last;
                    a.count += s.count;
                    a.load += s.load;
                    a.serv += s.serv;
                    a
                }
            });
        }
        acc.map_or(0.0, |s| self.value(&s))
    }

    /// A lower bound of [`Self::side_value`]: arcs, service and gap, no
    /// penalties (they are never negative).
    #[inline(always)]
    fn side_bound(&self, pieces: &[Piece]) -> f64 {
        let inst = self.inst;
        let mut cost = 0.0;
        let mut count = 0usize;
        let mut prev: Option<usize> = None;
        for &p in pieces {
            if p.i > p.j {
                continue;
            }
            let r = &self.routes[p.r];
            let (a, b) = (&r.pre[p.i], &r.pre[p.j]);
            let (first, last, inner) = if p.rev {
                (r.nodes[p.j], r.nodes[p.i], b.cb - a.cb)
            } else {
                (r.nodes[p.i], r.nodes[p.j], b.cf - a.cf)
            };
            if let Some(l) = prev {
                cost += inst.c(l, first);
            }
            cost += inner + (r.pre[p.j + 1].sv - a.sv);
            count += p.j - p.i + 1;
            prev = Some(last);
        }
        // Every side has its two depots; more is a customer.
        if count > 2 {
            cost + inst.route_gap
        } else {
            0.0
        }
    }

    fn build(&self, pieces: &[Piece]) -> Vec<usize> {
        let mut out = Vec::new();
        for &p in pieces {
            if p.i > p.j {
                continue;
            }
            let nodes = &self.routes[p.r].nodes[p.i..=p.j];
            if p.rev {
                out.extend(nodes.iter().rev());
            } else {
                out.extend_from_slice(nodes);
            }
        }
        out
    }

    /// Applies the move when it improves: route `ra` becomes `a`, and route
    /// `rb` (another route) becomes `b`. Const-sized pieces so that the
    /// bound, the hot path of the search, is unrolled per move.
    #[inline(always)]
    fn attempt<const A: usize, const B: usize>(
        &mut self,
        ra: usize,
        a: [Piece; A],
        rb: usize,
        b: [Piece; B],
    ) -> bool {
        let bound_a = self.side_bound(&a);
        self.attempt_with(ra, a, bound_a, rb, b)
    }

    /// [`Self::attempt`] with the bound of side `a` already known.
    #[inline(always)]
    fn attempt_with<const A: usize, const B: usize>(
        &mut self,
        ra: usize,
        a: [Piece; A],
        bound_a: f64,
        rb: usize,
        b: [Piece; B],
    ) -> bool {
        self.evals += 1;
        let old = self.routes[ra].value + self.routes[rb].value;
        let bound = bound_a + self.side_bound(&b);
        if bound >= old - self.eps {
            return false;
        }
        self.full += 1;
        let new = self.side_value(&a) + self.side_value(&b);
        if new >= old - self.eps {
            return false;
        }
        let na = self.build(&a);
        let nb = self.build(&b);
        self.set_route(ra, na);
        self.set_route(rb, nb);
        self.applied();
        true
    }

    /// [`Self::attempt`] inside one route: route `r` becomes `a`.
    #[inline(always)]
    fn attempt_in<const A: usize>(&mut self, r: usize, a: [Piece; A]) -> bool {
        self.evals += 1;
        let old = self.routes[r].value;
        if self.side_bound(&a) >= old - self.eps {
            return false;
        }
        self.full += 1;
        if self.side_value(&a) >= old - self.eps {
            return false;
        }
        let na = self.build(&a);
        self.set_route(r, na);
        self.applied();
        true
    }

    fn applied(&mut self) {
        self.moves += 1;
        if !self.routes.iter().any(|r| r.nodes.len() == 2) {
            self.push_route(vec![0, 0]);
        }
    }

    /// Penalties of route `r` on top of its arcs, service and gap.
    #[inline(always)]
    fn slack(&self, r: usize) -> f64 {
        self.routes[r].value - self.routes[r].base
    }

    /// Reversing positions `i..=j` of route `r` changes its inner arcs by
    /// this much (0 on symmetric costs).
    #[inline(always)]
    fn rev_diff(&self, r: usize, i: usize, j: usize) -> f64 {
        let pre = &self.routes[r].pre;
        (pre[j].cb - pre[i].cb) - (pre[j].cf - pre[i].cf)
    }

    /// Index of the last position (the closing depot) of route `r`.
    fn end(&self, r: usize) -> usize {
        self.routes[r].nodes.len() - 1
    }

    fn improve_node(&mut self, u: usize, loop_id: usize) -> bool {
        let last = self.last_test[u];
        self.last_test[u] = self.clock;
        let mut any = false;
        let neigh = self.neigh;
        for &v in &neigh[u] {
            let (ru, rv) = (self.route_of[u], self.route_of[v]);
            if loop_id > 0 && self.when_mod[ru].max(self.when_mod[rv]) <= last {
                continue;
            }
            self.work += WORK_PER_PAIR;
            if self.moves_uv(u, v) {
                any = true;
            }
        }
        if loop_id > 0 {
            if let Some(re) = self.routes.iter().position(|r| r.nodes.len() == 2) {
                if self.moves_empty(u, re) {
                    any = true;
                }
            }
        }
        any
    }

    /// Moves into the empty route `re`.
    fn moves_empty(&mut self, u: usize, re: usize) -> bool {
        let (ru, pu) = (self.route_of[u], self.pos_of[u]);
        let eu = self.end(ru);
        if eu <= 2 {
            return false;
        }
        let depot = [pc(re, 0, 0)];
        // u alone.
        if self.attempt(
            ru,
            [pc(ru, 0, pu - 1), pc(ru, pu + 1, eu)],
            re,
            [depot[0], pc(ru, pu, pu), pc(re, 1, 1)],
        ) {
            return true;
        }
        // (u, x).
        if pu + 1 < eu
            && self.attempt(
                ru,
                [pc(ru, 0, pu - 1), pc(ru, pu + 2, eu)],
                re,
                [depot[0], pc(ru, pu, pu + 1), pc(re, 1, 1)],
            )
        {
            return true;
        }
        // The route cut after u.
        self.attempt(
            ru,
            [pc(ru, 0, pu), pc(re, 1, 1)],
            re,
            [depot[0], pc(ru, pu + 1, eu)],
        )
    }

    fn moves_uv(&mut self, u: usize, v: usize) -> bool {
        let (ru, pu) = (self.route_of[u], self.pos_of[u]);
        let (rv, pv) = (self.route_of[v], self.pos_of[v]);
        let (eu, ev) = (self.end(ru), self.end(rv));
        // Customers after u and v in their routes (0, 1 or 2 considered).
        let xu = (eu - 1 - pu).min(2);
        let xv = (ev - 1 - pv).min(2);
        if ru != rv {
            let key = (u, ru, self.when_mod[ru]);
            if self.removal_key != key {
                for len in 1..=3 {
                    self.removal[len - 1] =
                        self.side_bound(&[pc(ru, 0, pu - 1), pc(ru, pu + len, eu)]);
                }
                self.removal_key = key;
            }
            // The arc pre-filter: a move whose arcs alone add at least the
            // penalties of both routes (plus a margin over float noise)
            // fails the bound of `attempt` too, so the search is the same.
            // Only where no side can be left empty (4 customers or more in
            // the route of u).
            let thr = if eu >= 5 && self.prefilter {
                self.slack(ru) + self.slack(rv) + self.eps
            } else {
                f64::INFINITY
            };
            let inst = self.inst;
            let c = |i: usize, j: usize| inst.c(i, j);
            let (a, b1, x, y1) = {
                let (nu, nv) = (&self.routes[ru].nodes, &self.routes[rv].nodes);
                (nu[pu - 1], nu[pu + 1], nv[pv - 1], nv[pv + 1])
            };
            let rem1 = c(a, b1) - c(a, u) - c(u, b1);
            // Relocate u after v, before v.
            for q in [pv, pv - 1] {
                let (before, after) = if q == pv { (v, y1) } else { (x, v) };
                if rem1 + c(before, u) + c(u, after) - c(before, after) >= thr {
                    continue;
                }
                if self.attempt_with(
                    ru,
                    [pc(ru, 0, pu - 1), pc(ru, pu + 1, eu)],
                    self.removal[0],
                    rv,
                    [pc(rv, 0, q), pc(ru, pu, pu), pc(rv, q + 1, ev)],
                ) {
                    return true;
                }
            }
            // Relocate (u, x) after v, forward and reversed; (u, x, x') forward.
            for (len, rev) in [(2usize, false), (2, true), (3, false)] {
                if xu + 1 < len || pu + len - 1 > eu - 1 {
                    continue;
                }
                let d = {
                    let nu = &self.routes[ru].nodes;
                    let (e, after) = (nu[pu + len - 1], nu[pu + len]);
                    let rem = c(a, after) - c(a, u) - c(e, after);
                    if rev {
                        rem + c(v, e) + c(u, y1) - c(v, y1) + self.rev_diff(ru, pu, pu + len - 1)
                    } else {
                        rem + c(v, u) + c(e, y1) - c(v, y1)
                    }
                };
                if d >= thr {
                    continue;
                }
                let s = Piece {
                    r: ru,
                    i: pu,
                    j: pu + len - 1,
                    rev,
                };
                if self.attempt_with(
                    ru,
                    [pc(ru, 0, pu - 1), pc(ru, pu + len, eu)],
                    self.removal[len - 1],
                    rv,
                    [pc(rv, 0, pv), s, pc(rv, pv + 1, ev)],
                ) {
                    return true;
                }
            }
            // Swaps.
            for (lu, lv) in [(1usize, 1usize), (2, 1), (2, 2)] {
                if xu + 1 < lu || xv + 1 < lv {
                    continue;
                }
                let d = {
                    let (nu, nv) = (&self.routes[ru].nodes, &self.routes[rv].nodes);
                    let (ue, ua) = (nu[pu + lu - 1], nu[pu + lu]);
                    let (ve, va) = (nv[pv + lv - 1], nv[pv + lv]);
                    c(a, v) + c(ve, ua) - c(a, u) - c(ue, ua) + c(x, u) + c(ue, va)
                        - c(x, v)
                        - c(ve, va)
                };
                if d >= thr {
                    continue;
                }
                if self.attempt(
                    ru,
                    [
                        pc(ru, 0, pu - 1),
                        pc(rv, pv, pv + lv - 1),
                        pc(ru, pu + lu, eu),
                    ],
                    rv,
                    [
                        pc(rv, 0, pv - 1),
                        pc(ru, pu, pu + lu - 1),
                        pc(rv, pv + lv, ev),
                    ],
                ) {
                    return true;
                }
            }
            // 2-opt*: u -> succ v and v -> succ u.
            if c(u, y1) + c(v, b1) - c(u, b1) - c(v, y1) < thr
                && self.attempt(
                    ru,
                    [pc(ru, 0, pu), pc(rv, pv + 1, ev)],
                    rv,
                    [pc(rv, 0, pv), pc(ru, pu + 1, eu)],
                )
            {
                return true;
            }
            // 2-opt*: u -> v (v's head reversed), succ u's tail reversed -> succ v.
            // (With u and v both last, the second route is left empty: no
            // pre-filter.)
            let d = c(u, v) + c(b1, y1) - c(u, b1) - c(v, y1)
                + self.rev_diff(rv, 0, pv)
                + self.rev_diff(ru, pu + 1, eu);
            let empties = pu + 1 == eu && pv + 1 == ev;
            if (empties || d < thr)
                && self.attempt(
                    ru,
                    [pc(ru, 0, pu), pr(rv, 0, pv)],
                    rv,
                    [pr(ru, pu + 1, eu), pc(rv, pv + 1, ev)],
                )
            {
                return true;
            }
            return false;
        }
        // Same route.
        let r = ru;
        let e = eu;
        // The arc pre-filter (see above); the route keeps its customers.
        let thr = if self.prefilter {
            self.slack(r) + self.eps
        } else {
            f64::INFINITY
        };
        let inst = self.inst;
        let c = |i: usize, j: usize| inst.c(i, j);
        // Relocate a piece of 1-3 nodes starting at u after position q.
        for (len, rev, q) in [
            (1usize, false, pv),
            (1, false, pv - 1),
            (2, false, pv),
            (2, true, pv),
            (3, false, pv),
        ] {
            if xu + 1 < len {
                continue;
            }
            let (s0, s1) = (pu, pu + len - 1);
            if q + 1 >= s0 && q <= s1 {
                continue;
            }
            let d = {
                let n = &self.routes[r].nodes;
                let (f, l, rd) = if rev {
                    (n[s1], n[s0], self.rev_diff(r, s0, s1))
                } else {
                    (n[s0], n[s1], 0.0)
                };
                c(n[s0 - 1], n[s1 + 1]) - c(n[s0 - 1], n[s0]) - c(n[s1], n[s1 + 1])
                    + c(n[q], f)
                    + c(l, n[q + 1])
                    - c(n[q], n[q + 1])
                    + rd
            };
            if d >= thr {
                continue;
            }
            let s = Piece {
                r,
                i: s0,
                j: s1,
                rev,
            };
            let done = if q + 1 < s0 {
                self.attempt_in(r, [pc(r, 0, q), s, pc(r, q + 1, s0 - 1), pc(r, s1 + 1, e)])
            } else if q > s1 {
                self.attempt_in(r, [pc(r, 0, s0 - 1), pc(r, s1 + 1, q), s, pc(r, q + 1, e)])
            } else {
                false
            };
            if done {
                return true;
            }
        }
        // Swaps inside the route (non-overlapping pieces).
        for (lu, lv) in [(1usize, 1usize), (2, 1), (2, 2)] {
            if xu + 1 < lu || xv + 1 < lv {
                continue;
            }
            let (a0, a1, b0, b1, la, lb) = if pu < pv {
                (pu, pu + lu - 1, pv, pv + lv - 1, lu, lv)
            } else {
                (pv, pv + lv - 1, pu, pu + lu - 1, lv, lu)
            };
            let _ = (la, lb);
            if a1 >= b0 {
                continue;
            }
            if self.attempt_in(
                r,
                [
                    pc(r, 0, a0 - 1),
                    pc(r, b0, b1),
                    pc(r, a1 + 1, b0 - 1),
                    pc(r, a0, a1),
                    pc(r, b1 + 1, e),
                ],
            ) {
                return true;
            }
        }
        // 2-opt: reverse the path between u and v so that they meet.
        let (a, b) = if pu < pv { (pu, pv) } else { (pv, pu) };
        if b > a + 1 {
            let (d1, d2) = {
                let n = &self.routes[r].nodes;
                (
                    c(n[a], n[b]) + c(n[a + 1], n[b + 1]) - c(n[a], n[a + 1]) - c(n[b], n[b + 1])
                        + self.rev_diff(r, a + 1, b),
                    c(n[a - 1], n[b - 1]) + c(n[a], n[b]) - c(n[a - 1], n[a]) - c(n[b - 1], n[b])
                        + self.rev_diff(r, a, b - 1),
                )
            };
            if d1 < thr && self.attempt_in(r, [pc(r, 0, a), pr(r, a + 1, b), pc(r, b + 1, e)]) {
                return true;
            }
            if d2 < thr && self.attempt_in(r, [pc(r, 0, a - 1), pr(r, a, b - 1), pc(r, b, e)]) {
                return true;
            }
        }
        false
    }
}
