//! Which cell next and from which corner: a small ordering problem over
//! cells with four entry choices each (first or last line, either end),
//! solved by nearest-neighbour construction, then 2-opt and Or-opt moves on
//! the cell order with the best entries for each order found exactly by
//! dynamic programming (Viterbi over the four choices).

use crate::geom;
use crate::scenario::model::Pt;

/// Entry and exit of one cell for each of its four entry choices.
#[derive(Clone, Debug)]
pub struct CellEnds {
    /// `(entry, exit)` per choice.
    pub ends: [(Pt, Pt); 4],
}

/// Cost of flying `order` with the best entry choices, and those choices.
#[allow(clippy::needless_range_loop)] // four entry choices, indexed in step
pub fn best_entries(cells: &[CellEnds], order: &[usize], start: Pt, home: Pt) -> (f64, Vec<usize>) {
    if order.is_empty() {
        return (geom::dist(start, home), Vec::new());
    }
    let k = order.len();
    let mut cost = vec![[0.0f64; 4]; k];
    let mut back = vec![[0usize; 4]; k];
    for e in 0..4 {
        cost[0][e] = geom::dist(start, cells[order[0]].ends[e].0);
    }
    for i in 1..k {
        for e in 0..4 {
            let entry = cells[order[i]].ends[e].0;
            let mut best = (f64::INFINITY, 0);
            for p in 0..4 {
                let c = cost[i - 1][p] + geom::dist(cells[order[i - 1]].ends[p].1, entry);
                if c < best.0 {
                    best = (c, p);
                }
            }
            cost[i][e] = best.0;
            back[i][e] = best.1;
        }
    }
    let mut best = (f64::INFINITY, 0);
    for e in 0..4 {
        let c = cost[k - 1][e] + geom::dist(cells[order[k - 1]].ends[e].1, home);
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

/// The order of `cells` (and entry choice of each) from `start` back to `home`.
pub fn order(cells: &[CellEnds], start: Pt, home: Pt) -> Vec<(usize, usize)> {
    let n = cells.len();
    // nearest neighbour over entries
    let mut left: Vec<usize> = (0..n).collect();
    let mut seq = Vec::with_capacity(n);
    let mut here = start;
    while !left.is_empty() {
        let mut best = (f64::INFINITY, 0usize, 0usize);
        for (li, &c) in left.iter().enumerate() {
            for e in 0..4 {
                let d = geom::dist(here, cells[c].ends[e].0);
                if d < best.0 {
                    best = (d, li, e);
                }
            }
        }
        let c = left.remove(best.1);
        here = cells[c].ends[best.2].1;
        seq.push(c);
    }
    let mut cur = best_entries(cells, &seq, start, home).0;
    // 2-opt and Or-opt until no move helps (bounded)
    for _ in 0..50 {
        let mut improved = false;
        for i in 0..n {
            for j in i + 1..n {
                let mut cand = seq.clone();
                cand[i..=j].reverse();
                let c = best_entries(cells, &cand, start, home).0;
                if c < cur - 1e-9 {
                    seq = cand;
                    cur = c;
                    improved = true;
                }
            }
        }
        for i in 0..n {
            for j in 0..n {
                if i == j {
                    continue;
                }
                let mut cand = seq.clone();
                let c0 = cand.remove(i);
                cand.insert(j, c0);
                let c = best_entries(cells, &cand, start, home).0;
                if c < cur - 1e-9 {
                    seq = cand;
                    cur = c;
                    improved = true;
                }
            }
        }
        if !improved {
            break;
        }
    }
    let (_, choice) = best_entries(cells, &seq, start, home);
    seq.into_iter().zip(choice).collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geom::pt;

    fn cell(x: f64) -> CellEnds {
        let (a, b) = (pt(x, 0.0), pt(x + 10.0, 0.0));
        CellEnds {
            ends: [(a, b), (b, a), (a, b), (b, a)],
        }
    }

    #[test]
    fn cells_in_a_row_are_flown_in_a_row_from_the_near_end() {
        let cells = vec![cell(40.0), cell(0.0), cell(20.0)];
        let o = order(&cells, pt(-5.0, 0.0), pt(-5.0, 0.0));
        let seq: Vec<usize> = o.iter().map(|c| c.0).collect();
        // out along the row and back, or the reverse: both cost the same
        let (c, _) = best_entries(&cells, &seq, pt(-5.0, 0.0), pt(-5.0, 0.0));
        assert!((c - 80.0).abs() < 1e-9, "{c} for {seq:?}");
    }
}
