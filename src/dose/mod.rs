//! The dose (issue 19): what the pump lays on the ground along the track
//! the vehicle flies. Pure: no I/O, no clock.
//!
//! - [`Sample`]: one position of a track and the pump output from then to
//!   the next sample (a share of `vehicle.flow_lpm`: 1 for a constant-flow
//!   pump that is on, ArduPilot's sprayer its speed-scaled level, 0 off).
//!   A track comes from a flight record or from [`flown::predict`], the
//!   flight-time model's track of a built mission.
//! - [`lay`]: every pair of consecutive samples with the pump on sweeps a
//!   flat-ended strip of the swath width along the segment between them,
//!   and the litres of that interval (flow × output × time) are spread
//!   evenly over that strip; the [`DoseMap`] holds the litres per square
//!   metre at the centre of every cell of a grid over the field (a point
//!   lies in exactly one of the strips of a straight run, so a point's dose
//!   is the local rate, flow over speed × swath).
//! - [`DoseMap::figures`]: the shares of the sprayable area dosed within
//!   ±10 % of the planned rate, above 1.5×, or not at all, and the
//!   quantiles of the dose over the plan on the sprayed part.

pub mod flown;

use crate::coverage::region::Region;
use crate::geom;
use crate::scenario::model::Pt;
use geo::{Contains, Coord, MultiPolygon, Point};
use serde::Serialize;

/// Grid cell side, m.
pub const CELL_M: f64 = 0.25;
/// "Within" share: the dose within this fraction of the planned rate.
pub const WITHIN: f64 = 0.10;
/// "Above" share: the dose above this times the planned rate.
pub const OVER: f64 = 1.5;

/// One position of a track and the pump output until the next sample.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct Sample {
    /// Seconds (any origin; only differences count).
    pub t: f64,
    /// ENU metres.
    pub at: Pt,
    /// Pump output from `t` to the next sample, share of full flow (0..=1).
    pub level: f64,
}

/// Litres per square metre at the centre of every cell of a grid.
#[derive(Clone, Debug, PartialEq)]
pub struct DoseMap {
    /// Centre of cell (0, 0), ENU m.
    pub x0: f64,
    pub y0: f64,
    pub cell_m: f64,
    pub nx: usize,
    pub ny: usize,
    /// L/m², row-major (`iy * nx + ix`).
    pub l_m2: Vec<f64>,
    /// The cell's centre lies in the sprayable region.
    pub sprayable: Vec<bool>,
    /// The planned rate, L/m².
    pub planned_l_m2: f64,
    /// With rate zones (issue 18): each cell's own planned rate, L/m² (its
    /// zone's, or `planned_l_m2` outside every zone); empty: `planned_l_m2`
    /// everywhere.
    pub planned_cell_l_m2: Vec<f64>,
    /// With rate zones: each cell's zone (the first of `area.rate_zones`
    /// holding its centre, as `mission::rate::zone_at`; their count for a
    /// cell outside every zone); empty without zones.
    pub cell_zone: Vec<usize>,
}

/// What a [`DoseMap`] says of a job (shares of the sprayable area, 0..=1).
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct DoseFigures {
    pub sprayable_m2: f64,
    /// Sprayable area reached by the pump at all, %.
    pub covered_pct: f64,
    pub within_10pct_share: f64,
    pub over_1_5x_share: f64,
    pub none_share: f64,
    /// Area dosed outside the sprayable region (within the grid), m².
    pub forbidden_m2: f64,
    /// Dose over the planned rate at the 5th, 50th and 95th percentiles of
    /// the sprayed sprayable area.
    pub ratio_p5_p50_p95: [f64; 3],
}

/// Pump and track figures of a track.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct TrackFigures {
    /// Seconds with the pump on.
    pub pump_on_s: f64,
    /// Metres flown with the pump on.
    pub sprayed_m: f64,
    /// Litres laid.
    pub litres: f64,
    /// Share of the sprayed track flown within 10 % of `spray_speed`.
    pub within_10pct_speed_share: f64,
}

/// The pump and speed figures of `track` (`flow_lpm` at full output).
pub fn track_figures(track: &[Sample], flow_lpm: f64, spray_speed: f64) -> TrackFigures {
    let (mut on_s, mut on_m, mut litres, mut at_speed) = (0.0, 0.0, 0.0, 0.0);
    for w in track.windows(2) {
        let (a, b) = (w[0], w[1]);
        let dt = b.t - a.t;
        if a.level <= 0.0 || dt.is_nan() || dt <= 0.0 {
            continue;
        }
        let d = geom::dist(a.at, b.at);
        on_s += dt;
        on_m += d;
        litres += flow_lpm / 60.0 * a.level * dt;
        if ((d / dt) / spray_speed - 1.0).abs() <= WITHIN {
            at_speed += d;
        }
    }
    TrackFigures {
        pump_on_s: on_s,
        sprayed_m: on_m,
        litres,
        within_10pct_speed_share: if on_m > 0.0 { at_speed / on_m } else { 0.0 },
    }
}

/// Lays `track` on a grid over the field: see the module docs. `swath_m`
/// wide strips, `flow_lpm` at full output, `planned_l_ha` the plan's rate.
pub fn lay(
    track: &[Sample],
    region: &Region,
    swath_m: f64,
    flow_lpm: f64,
    planned_l_ha: f64,
) -> DoseMap {
    lay_all(&[track], region, swath_m, flow_lpm, planned_l_ha)
}

/// The predicted application map and figures of an area job's sorties
/// (each built mission flown by [`flown::predict`], laid on one map);
/// `None` without an area or a known flow.
pub fn predict_job(
    problem: &crate::scenario::model::Problem,
    built: &[crate::mission::BuiltMission],
    spray_speed: f64,
) -> Option<(DoseMap, DoseFigures)> {
    let a = problem.area.as_ref()?;
    let flow = problem.vehicle.flow_lpm?;
    let world = crate::plan::world::World::new(problem).ok()?;
    let region = Region::new(problem, &world);
    let tracks: Vec<Vec<Sample>> = built
        .iter()
        .map(|b| {
            let full = crate::mission::rate::full_output_speed(problem, spray_speed);
            flown::predict(problem, b, full)
        })
        .collect();
    let refs: Vec<&[Sample]> = tracks.iter().map(Vec::as_slice).collect();
    let mut map = lay_all(&refs, &region, a.swath_m, flow, a.rate_l_ha);
    if !a.rate_zones.is_empty() {
        // each cell measured against its own zone's rate
        map.cell_zone = map.zones_of_cells(a);
        map.planned_cell_l_m2 = map
            .cell_zone
            .iter()
            .map(|&z| {
                crate::mission::rate::rate_of(a, (z < a.rate_zones.len()).then_some(z)) / 10_000.0
            })
            .collect();
    }
    let f = map.figures();
    Some((map, f))
}

/// A spot mission's litres per spray point as flown: the pump runs from
/// the completion of the waypoint that turns it on to the completion of
/// the item that turns it off (the flight-time model's times: ArduPilot
/// keeps whole seconds), at full flow for a constant-flow pump and at
/// `SPRAY_PUMP_MIN` for the sprayer at a hover (none when
/// `SPRAY_SPEED_MIN` is above 0). `(index in problem.spray_points, litres)`,
/// in the mission's order.
pub fn spot_litres(
    problem: &crate::scenario::model::Problem,
    built: &crate::mission::BuiltMission,
) -> Vec<(usize, f64)> {
    use crate::mission::pump::{PumpEffect, PumpModel};
    let v = &problem.vehicle;
    let Some(flow) = v.flow_lpm else {
        return Vec::new();
    };
    let level = match v.pump {
        crate::scenario::model::Pump::Sprayer => {
            let s = v.sprayer;
            if s.speed_min_cms.unwrap_or(100.0) > 0.0 {
                0.0
            } else {
                s.pump_min.unwrap_or(0.0) / 100.0
            }
        }
        _ => 1.0,
    };
    let items = &built.set.mission;
    let track =
        crate::sortie::time::flown(&crate::sortie::time::TimeModel::new(v), items, &built.enu);
    let model = PumpModel::of_vehicle(v);
    let mut out = Vec::new();
    let (mut last_nav, mut on_at): (Option<usize>, Option<f64>) = (None, None);
    for (i, it) in items.iter().enumerate() {
        if crate::mission::check::is_nav(it.command) {
            last_nav = Some(i);
            continue;
        }
        let t = last_nav.map_or(0.0, |n| track.done_s[n]);
        match model.effect(it) {
            PumpEffect::On => on_at = Some(t),
            PumpEffect::Off => {
                let (Some(t0), Some(n)) = (on_at.take(), last_nav) else {
                    continue;
                };
                let at = built.enu.get(n).copied().flatten();
                let point = at.and_then(|a| {
                    problem
                        .spray_points
                        .iter()
                        .position(|s| geom::dist(s.at, a) < 0.05)
                });
                if let Some(k) = point {
                    out.push((k, flow / 60.0 * level * (t - t0).max(0.0)));
                }
            }
            _ => {}
        }
    }
    out
}

/// [`lay`] for several tracks (the sorties of a job) on one map.
pub fn lay_all(
    tracks: &[&[Sample]],
    region: &Region,
    swath_m: f64,
    flow_lpm: f64,
    planned_l_ha: f64,
) -> DoseMap {
    let cell = CELL_M;
    // the grid: the field's box and the swath beyond it (spray outside the
    // field counts as forbidden)
    let ring = region.field.exterior();
    let (mut lo, mut hi) = (
        Pt {
            x: f64::INFINITY,
            y: f64::INFINITY,
        },
        Pt {
            x: f64::NEG_INFINITY,
            y: f64::NEG_INFINITY,
        },
    );
    for c in ring.coords() {
        lo = Pt {
            x: lo.x.min(c.x),
            y: lo.y.min(c.y),
        };
        hi = Pt {
            x: hi.x.max(c.x),
            y: hi.y.max(c.y),
        };
    }
    let pad = if swath_m.is_finite() { swath_m } else { 0.0 };
    let (x0, y0) = (lo.x - pad + cell / 2.0, lo.y - pad + cell / 2.0);
    let span = |a: f64, b: f64| {
        let n = ((b - a + 2.0 * pad) / cell).ceil();
        if n.is_finite() && n > 0.0 {
            (n as usize).min(20_000)
        } else {
            0
        }
    };
    let (nx, ny) = (span(lo.x, hi.x), span(lo.y, hi.y));
    let sprayable = mask(&region.sprayable, x0, y0, cell, nx, ny);
    let mut l_m2 = vec![0.0; nx * ny];
    let half = swath_m / 2.0;
    for w in tracks.iter().flat_map(|t| t.windows(2)) {
        let (a, b) = (w[0], w[1]);
        let dt = b.t - a.t;
        let len = geom::dist(a.at, b.at);
        if a.level.is_nan() || a.level <= 0.0 || dt.is_nan() || dt <= 0.0 || len < 1e-9 {
            continue;
        }
        let litres = flow_lpm / 60.0 * a.level * dt;
        let per_m2 = litres / (len * swath_m);
        let u = geom::scale(geom::sub(b.at, a.at), 1.0 / len);
        let n = Pt { x: -u.y, y: u.x };
        // the strip's box, in cells
        let corners = [
            geom::add(a.at, geom::scale(n, half)),
            geom::sub(a.at, geom::scale(n, half)),
            geom::add(b.at, geom::scale(n, half)),
            geom::sub(b.at, geom::scale(n, half)),
        ];
        let bx = corners
            .iter()
            .fold((f64::INFINITY, f64::NEG_INFINITY), |m, c| {
                (m.0.min(c.x), m.1.max(c.x))
            });
        let by = corners
            .iter()
            .fold((f64::INFINITY, f64::NEG_INFINITY), |m, c| {
                (m.0.min(c.y), m.1.max(c.y))
            });
        let idx = |v: f64, o: f64, n: usize| -> usize {
            let i = ((v - o) / cell).floor();
            if i.is_nan() || i < 0.0 {
                0
            } else {
                (i as usize).min(n)
            }
        };
        let (ix0, ix1) = (idx(bx.0, x0, nx), idx(bx.1, x0, nx.saturating_sub(1)) + 1);
        let (iy0, iy1) = (idx(by.0, y0, ny), idx(by.1, y0, ny.saturating_sub(1)) + 1);
        for iy in iy0..iy1.min(ny) {
            let y = y0 + iy as f64 * cell;
            for ix in ix0..ix1.min(nx) {
                let x = x0 + ix as f64 * cell;
                let d = Pt {
                    x: x - a.at.x,
                    y: y - a.at.y,
                };
                let along = geom::dot(d, u);
                // half-open along the track: a point on the boundary of two
                // consecutive strips is in one of them
                if along >= 0.0 && along < len && geom::dot(d, n).abs() <= half {
                    l_m2[iy * nx + ix] += per_m2;
                }
            }
        }
    }
    DoseMap {
        x0,
        y0,
        cell_m: cell,
        nx,
        ny,
        l_m2,
        sprayable,
        planned_l_m2: planned_l_ha / 10_000.0,
        planned_cell_l_m2: Vec::new(),
        cell_zone: Vec::new(),
    }
}

/// Which cell centres lie in `mp` (strictly inside, as `Contains`).
///
/// Row by row: where a row crosses each ring's edges, cells between an odd
/// and an even crossing of a polygon's exterior and outside its holes are
/// in it. A cell within [`MASK_EPS_M`] of a crossing, and every cell of a
/// row passing that close to a vertex, is decided by `Contains` itself, so
/// the mask is the exact predicate's (`mask_is_contains` tests it).
fn mask(mp: &MultiPolygon<f64>, x0: f64, y0: f64, cell: f64, nx: usize, ny: usize) -> Vec<bool> {
    let mut out = vec![false; nx * ny];
    let rings: Vec<Vec<Vec<Coord>>> = mp
        .iter()
        .map(|p| {
            std::iter::once(p.exterior())
                .chain(p.interiors())
                .map(|r| r.coords().copied().collect())
                .collect()
        })
        .collect();
    let exact = |x: f64, y: f64| mp.contains(&Point::from(Coord { x, y }));
    let near_vertex = |y: f64| {
        rings
            .iter()
            .flatten()
            .flatten()
            .any(|c| (c.y - y).abs() <= MASK_EPS_M)
    };
    let mut poly_row = vec![false; nx];
    let mut crossings: Vec<f64> = Vec::new();
    let mut all: Vec<f64> = Vec::new();
    // the cells whose centre lies strictly between `a` and `b`
    let span = |a: f64, b: f64| -> std::ops::Range<usize> {
        let lo = ((a - x0) / cell).floor().max(0.0);
        let hi = ((b - x0) / cell).ceil() + 1.0;
        let clamp = |v: f64| if v.is_nan() { 0 } else { (v as usize).min(nx) };
        clamp(lo)..clamp(hi.max(0.0))
    };
    for iy in 0..ny {
        let y = y0 + iy as f64 * cell;
        let row = &mut out[iy * nx..(iy + 1) * nx];
        if near_vertex(y) {
            for (ix, o) in row.iter_mut().enumerate() {
                *o = exact(x0 + ix as f64 * cell, y);
            }
            continue;
        }
        all.clear();
        for poly in &rings {
            poly_row.iter_mut().for_each(|c| *c = false);
            for (k, ring) in poly.iter().enumerate() {
                crossings.clear();
                for e in ring.windows(2) {
                    let (a, b) = (e[0], e[1]);
                    if (a.y < y) != (b.y < y) {
                        crossings.push(a.x + (y - a.y) * (b.x - a.x) / (b.y - a.y));
                    }
                }
                crossings.sort_by(f64::total_cmp);
                all.extend_from_slice(&crossings);
                for pair in crossings.chunks_exact(2) {
                    for ix in span(pair[0], pair[1]) {
                        let x = x0 + ix as f64 * cell;
                        if x > pair[0] && x < pair[1] {
                            // inside the exterior, or in a hole
                            poly_row[ix] = k == 0;
                        }
                    }
                }
            }
            for (o, p) in row.iter_mut().zip(&poly_row) {
                *o |= *p;
            }
        }
        for &c in &all {
            for ix in span(c - MASK_EPS_M, c + MASK_EPS_M) {
                let x = x0 + ix as f64 * cell;
                if (x - c).abs() <= MASK_EPS_M {
                    row[ix] = exact(x, y);
                }
            }
        }
    }
    out
}

/// Closer than this to a ring (metres) a cell centre is decided by the
/// exact predicate.
const MASK_EPS_M: f64 = 1e-6;

impl DoseMap {
    /// Litres per square metre over the planned rate at cell `i`.
    pub fn ratio(&self, i: usize) -> f64 {
        let planned = self
            .planned_cell_l_m2
            .get(i)
            .copied()
            .unwrap_or(self.planned_l_m2);
        if planned > 0.0 {
            self.l_m2[i] / planned
        } else {
            0.0
        }
    }

    /// The centre of cell `i`, ENU m.
    pub fn centre(&self, i: usize) -> Pt {
        Pt {
            x: self.x0 + (i % self.nx.max(1)) as f64 * self.cell_m,
            y: self.y0 + (i / self.nx.max(1)) as f64 * self.cell_m,
        }
    }

    /// The shares (see [`DoseFigures`]).
    pub fn figures(&self) -> DoseFigures {
        let mut one = self.figures_by(1, |_| 0);
        one.remove(0)
    }

    /// [`Self::figures`] of each of `groups` groups of cells, cell `i` in
    /// group `group(i)` (below `groups`; a cell of another group counts in
    /// none): one pass over the map.
    pub fn figures_by(&self, groups: usize, group: impl Fn(usize) -> usize) -> Vec<DoseFigures> {
        let a = self.cell_m * self.cell_m;
        // per group: sprayable, within, over, none, forbidden cells
        let mut count = vec![[0usize; 5]; groups];
        let mut ratios: Vec<Vec<f64>> = vec![Vec::new(); groups];
        for i in 0..self.l_m2.len() {
            let g = group(i);
            let Some(c) = count.get_mut(g) else {
                continue;
            };
            if !self.sprayable[i] {
                if self.l_m2[i] > 0.0 {
                    c[4] += 1;
                }
                continue;
            }
            c[0] += 1;
            if self.l_m2[i] <= 0.0 {
                c[3] += 1;
                continue;
            }
            let r = self.ratio(i);
            ratios[g].push(r);
            if (r - 1.0).abs() <= WITHIN {
                c[1] += 1;
            } else if r > OVER {
                c[2] += 1;
            }
        }
        count
            .iter()
            .zip(ratios.iter_mut())
            .map(|(&[n, within, over, none, forbidden], ratios)| {
                ratios.sort_by(f64::total_cmp);
                let q = |p: f64| -> f64 {
                    if ratios.is_empty() {
                        return 0.0;
                    }
                    let k = ((ratios.len() - 1) as f64 * p).round() as usize;
                    ratios[k.min(ratios.len() - 1)]
                };
                let share = |k: usize| if n > 0 { k as f64 / n as f64 } else { 0.0 };
                DoseFigures {
                    sprayable_m2: n as f64 * a,
                    covered_pct: 100.0 * share(n - none),
                    within_10pct_share: share(within),
                    over_1_5x_share: share(over),
                    none_share: share(none),
                    forbidden_m2: forbidden as f64 * a,
                    ratio_p5_p50_p95: [q(0.05), q(0.5), q(0.95)],
                }
            })
            .collect()
    }

    /// Each cell's rate zone of `area` (the first holding the cell's
    /// centre, as `mission::rate::zone_at`; `area.rate_zones.len()` for a
    /// cell outside every zone), each zone tested on the cells of its box.
    pub fn zones_of_cells(&self, area: &crate::scenario::model::Area) -> Vec<usize> {
        let n = area.rate_zones.len();
        let mut owner = vec![n; self.l_m2.len()];
        let (nx, ny) = (self.nx, self.ny);
        let index = |v: f64, o: f64, max: usize| -> usize {
            let i = ((v - o) / self.cell_m).floor();
            if i.is_nan() || i < 0.0 {
                0
            } else {
                (i as usize).min(max)
            }
        };
        for (z, rz) in area.rate_zones.iter().enumerate() {
            let (lo_x, hi_x, lo_y, hi_y) = rz.ring.iter().fold(
                (
                    f64::INFINITY,
                    f64::NEG_INFINITY,
                    f64::INFINITY,
                    f64::NEG_INFINITY,
                ),
                |b, p| (b.0.min(p.x), b.1.max(p.x), b.2.min(p.y), b.3.max(p.y)),
            );
            let (ix0, ix1) = (index(lo_x, self.x0, nx), index(hi_x, self.x0, nx) + 1);
            let (iy0, iy1) = (index(lo_y, self.y0, ny), index(hi_y, self.y0, ny) + 1);
            // the same answers as geom::point_in_ring, from the edges near each row
            let grid = geom::EdgeGrid::new(&rz.ring, 0.0);
            for iy in iy0..iy1.min(ny) {
                for ix in ix0..ix1.min(nx) {
                    let i = iy * nx + ix;
                    if owner[i] == n && grid.point_in_ring(self.centre(i)) {
                        owner[i] = z;
                    }
                }
            }
        }
        owner
    }
}

impl DoseFigures {
    /// The one line `plan` prints.
    pub fn line(&self) -> String {
        shares_line(
            self.within_10pct_share,
            self.over_1_5x_share,
            self.none_share,
        )
    }
}

/// "dosed within ±10 %: …, above 1.5×: …, not sprayed: …" of three shares
/// (0..=1): the words every dose figure is printed in.
pub fn shares_line(within: f64, over: f64, none: f64) -> String {
    format!(
        "dosed within ±10 %: {:.1} %, above 1.5×: {:.1} %, not sprayed: {:.1} %",
        100.0 * within,
        100.0 * over,
        100.0 * none
    )
}

#[cfg(test)]
mod tests;
