//! Exact shortest closed routes for small instances (Held-Karp dynamic
//! programming, O(2^n n^2)): the oracle the heuristics are tested against.

use super::{route_length, Costs};

/// Largest number of spray nodes (n - 1) [`held_karp`] accepts.
pub const MAX_NODES: usize = 16;

/// The optimal order of nodes `1..n` and its closed length from home, on the
/// directed costs. Instances with more than [`MAX_NODES`] spray nodes get
/// the identity order (not optimal), so the function never explodes.
pub fn held_karp(costs: &dyn Costs) -> (Vec<usize>, f64) {
    let n = costs.n();
    let m = n.saturating_sub(1);
    if m == 0 {
        return (Vec::new(), 0.0);
    }
    if m > MAX_NODES {
        let order: Vec<usize> = (1..n).collect();
        let len = route_length(costs, &order);
        return (order, len);
    }
    let full = 1usize << m;
    // best[mask * m + last]: shortest path from home through `mask` ending at `last`.
    let mut best = vec![f64::INFINITY; full * m];
    let mut from = vec![usize::MAX; full * m];
    for j in 0..m {
        best[(1 << j) * m + j] = costs.cost(0, j + 1);
    }
    for mask in 1..full {
        for last in 0..m {
            let here = best[mask * m + last];
            if mask & (1 << last) == 0 || !here.is_finite() {
                continue;
            }
            for next in 0..m {
                if mask & (1 << next) != 0 {
                    continue;
                }
                let nm = mask | (1 << next);
                let cand = here + costs.cost(last + 1, next + 1);
                if cand < best[nm * m + next] {
                    best[nm * m + next] = cand;
                    from[nm * m + next] = last;
                }
            }
        }
    }
    let all = full - 1;
    let mut end = 0usize;
    let mut total = f64::INFINITY;
    for last in 0..m {
        let cand = best[all * m + last] + costs.cost(last + 1, 0);
        if cand < total {
            total = cand;
            end = last;
        }
    }
    if !total.is_finite() {
        let order: Vec<usize> = (1..n).collect();
        let len = route_length(costs, &order);
        return (order, len);
    }
    let mut order = Vec::with_capacity(m);
    let mut mask = all;
    let mut cur = end;
    while cur != usize::MAX && mask != 0 {
        order.push(cur + 1);
        let prev = from[mask * m + cur];
        mask &= !(1 << cur);
        cur = prev;
    }
    order.reverse();
    (order, total)
}

/// Every order of `start`'s items (Heap's algorithm, iterative) scored by
/// `cost`: the first in enumeration order that is cheaper than every
/// earlier one by more than `eps`, and its cost. For a handful of items.
pub(crate) fn best_permutation_by(
    start: &[usize],
    eps: f64,
    mut cost: impl FnMut(&[usize]) -> f64,
) -> (Vec<usize>, f64) {
    let mut cur = start.to_vec();
    let mut best = cur.clone();
    let mut best_cost = cost(&cur);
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
            let v = cost(&cur);
            if v < best_cost - eps {
                best_cost = v;
                best.clone_from(&cur);
            }
            c[i] += 1;
            i = 0;
        } else {
            c[i] = 0;
            i += 1;
        }
    }
    (best, best_cost)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::plan::order::DenseCosts;

    fn permutations(items: &mut Vec<usize>, k: usize, out: &mut Vec<Vec<usize>>) {
        if k == items.len() {
            out.push(items.clone());
            return;
        }
        for i in k..items.len() {
            items.swap(k, i);
            permutations(items, k + 1, out);
            items.swap(k, i);
        }
    }

    #[test]
    fn held_karp_matches_enumeration_of_all_permutations() {
        let costs = DenseCosts::from_fn(7, |i, j| ((i * 7 + j * 3) % 11) as f64 + 1.0);
        let mut all = Vec::new();
        permutations(&mut (1..7).collect(), 0, &mut all);
        let brute = all
            .iter()
            .map(|o| route_length(&costs, o))
            .fold(f64::INFINITY, f64::min);
        let (order, len) = held_karp(&costs);
        assert!((len - brute).abs() < 1e-9);
        assert!((route_length(&costs, &order) - len).abs() < 1e-9);
    }

    #[test]
    fn a_square_is_flown_around_its_edge() {
        let pts = [[0.0, 0.0], [10.0, 0.0], [0.0, 10.0], [10.0, 10.0]];
        let (order, len) = held_karp(&DenseCosts::euclidean(&pts));
        assert!((len - 40.0).abs() < 1e-9);
        assert!(order == vec![1, 3, 2] || order == vec![2, 3, 1]);
    }
}
