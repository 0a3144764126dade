//! A continuous rate raster (more distinct values than a zone map holds)
//! classed into rate zones, as farm software does before it sends a
//! prescription to a sprayer: each cell's value rounded to a rate step
//! (`--rate-step`, or a step of 1, 2, 2.5 or 5 × 10^k giving at most
//! [`AUTO_CLASSES`] classes over the values' range), each connected region
//! of a class smaller than a minimum area merged into the neighbouring
//! class it shares the most cell edges with, each class's rate the
//! area-weighted mean of its cells' values (so the litres over the class
//! are the raster's own).

/// The most classes the automatic step makes over the values' range.
pub const AUTO_CLASSES: f64 = 8.0;

/// How a continuous raster's values are classed (`--rate-step`).
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum RateStep {
    /// A step of 1, 2, 2.5 or 5 × 10^k: at most [`AUTO_CLASSES`] over the range.
    Auto,
    /// The values rounded to this step, L/ha.
    Given(f64),
}

/// The smallest of 1, 2, 2.5, 5 × 10^k at least `raw`.
pub fn nice_step(raw: f64) -> f64 {
    if !(raw.is_finite() && raw > 0.0) {
        return 1.0;
    }
    let e = raw.log10().floor();
    let base = 10f64.powf(e);
    for m in [1.0, 2.0, 2.5, 5.0, 10.0] {
        // a hair of tolerance: 0.3 / 0.1 is 2.9999999999999996
        if m * base >= raw * (1.0 - 1e-9) {
            return m * base;
        }
    }
    10.0 * base
}

/// The step for values from `lo` to `hi`.
pub fn step_for(step: RateStep, lo: f64, hi: f64) -> f64 {
    match step {
        RateStep::Given(s) => s,
        RateStep::Auto => nice_step((hi - lo) / AUTO_CLASSES),
    }
}

/// One class of the result: its cells (indices into the grid) and rate.
#[derive(Clone, Debug, PartialEq)]
pub struct Class {
    /// `round(value / step)`.
    pub index: i64,
    pub cells: Vec<usize>,
    /// The area-weighted mean of its cells' values.
    pub rate: f64,
}

/// What classing did.
#[derive(Clone, Debug, PartialEq)]
pub struct Classed {
    pub classes: Vec<Class>,
    /// Regions under the minimum area merged into a neighbour.
    pub merged: usize,
}

/// Classes the cells `cells` of a `w`-wide grid (row by row) whose values
/// are `value(i)` and areas `weight(i)` (m²): rounded to `step`, regions
/// (edge neighbours) under `min_m2` merged into the neighbouring class they
/// share the most edges with (the lower class on a tie), smallest first,
/// until none is left (a region with no other class beside it stays).
pub fn classify(
    w: usize,
    cells: &[usize],
    value: &dyn Fn(usize) -> f64,
    weight: &dyn Fn(usize) -> f64,
    step: f64,
    min_m2: f64,
) -> Classed {
    use std::collections::{BTreeMap, HashMap};
    let mut class: HashMap<usize, i64> = cells
        .iter()
        .map(|&i| (i, (value(i) / step).round() as i64))
        .collect();
    let nbrs = |i: usize| {
        let (r, c) = (i / w, i % w);
        let mut v = Vec::with_capacity(4);
        if c > 0 {
            v.push(i - 1);
        }
        if c + 1 < w {
            v.push(i + 1);
        }
        if r > 0 {
            v.push(i - w);
        }
        v.push(i + w);
        v
    };
    let mut order: Vec<usize> = cells.to_vec();
    order.sort_unstable();
    let mut merged = 0;
    for _round in 0..1000 {
        // the regions of one class, by their first cell
        let mut region: HashMap<usize, usize> = HashMap::with_capacity(order.len());
        let mut regions: Vec<(Vec<usize>, f64)> = vec![];
        for &s in &order {
            if region.contains_key(&s) {
                continue;
            }
            let k = class[&s];
            let id = regions.len();
            let mut members = vec![];
            let mut area = 0.0;
            let mut stack = vec![s];
            region.insert(s, id);
            while let Some(i) = stack.pop() {
                members.push(i);
                area += weight(i);
                for j in nbrs(i) {
                    if class.get(&j) == Some(&k) && !region.contains_key(&j) {
                        region.insert(j, id);
                        stack.push(j);
                    }
                }
            }
            regions.push((members, area));
        }
        let mut small: Vec<usize> = (0..regions.len())
            .filter(|&r| regions[r].1 < min_m2)
            .collect();
        small.sort_by(|a, b| regions[*a].1.total_cmp(&regions[*b].1).then(a.cmp(b)));
        let mut changed = false;
        let mut touched = vec![false; regions.len()];
        for r in small {
            if touched[r] {
                continue; // a neighbour merged into it this round: look again next round
            }
            let k = class[&regions[r].0[0]];
            let mut shared: BTreeMap<i64, usize> = BTreeMap::new();
            let mut beside: Vec<usize> = vec![];
            for &i in &regions[r].0 {
                for j in nbrs(i) {
                    if let Some(&kj) = class.get(&j) {
                        if kj != k {
                            *shared.entry(kj).or_default() += 1;
                            beside.push(region[&j]);
                        }
                    }
                }
            }
            let Some((&to, _)) = shared.iter().max_by(|a, b| a.1.cmp(b.1).then(b.0.cmp(a.0)))
            else {
                continue;
            };
            for &i in &regions[r].0 {
                class.insert(i, to);
            }
            for b in beside {
                touched[b] = true;
            }
            merged += 1;
            changed = true;
        }
        if !changed {
            break;
        }
    }
    let mut by: BTreeMap<i64, (Vec<usize>, f64, f64)> = BTreeMap::new();
    for &i in &order {
        let e = by.entry(class[&i]).or_default();
        e.0.push(i);
        e.1 += weight(i) * value(i);
        e.2 += weight(i);
    }
    Classed {
        classes: by
            .into_iter()
            .map(|(index, (cells, wv, ws))| Class {
                index,
                cells,
                rate: if ws > 0.0 {
                    wv / ws
                } else {
                    index as f64 * step
                },
            })
            .collect(),
        merged,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn nice_steps() {
        assert_eq!(nice_step(0.3), 0.5);
        assert_eq!(nice_step(3.0), 5.0);
        assert_eq!(nice_step(2.1), 2.5);
        assert_eq!(nice_step(12.0), 20.0);
        assert_eq!(nice_step(10.0), 10.0);
    }

    /// A 10 x 10 grid of a west-east ramp 0..9 with a one-cell speck of 50
    /// in it: classes of step 2, the speck merged into its neighbours'
    /// class, each class's rate its cells' mean, the total kept.
    #[test]
    fn a_ramp_with_a_speck() {
        let w = 10;
        let cells: Vec<usize> = (0..100).collect();
        let value = |i: usize| if i == 55 { 50.0 } else { (i % w) as f64 };
        let c = classify(w, &cells, &value, &|_| 1.0, 2.0, 5.0);
        assert_eq!(c.merged, 1);
        let total: f64 = c
            .classes
            .iter()
            .map(|k| k.rate * k.cells.len() as f64)
            .sum();
        let want: f64 = cells.iter().map(|&i| value(i)).sum();
        assert!((total - want).abs() < 1e-9, "{total} vs {want}");
        assert!(c.classes.iter().all(|k| k.cells.len() >= 5));
        assert!(c.classes.iter().all(|k| !k.cells.is_empty()));
        assert!(!c.classes.iter().any(|k| k.index == 25));
    }
}
