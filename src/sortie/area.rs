//! Area jobs cut into sorties (issue 10, "Tank, battery and items").
//! Pure: no I/O, no clock.
//!
//! The coverage path's sprayed stretches, laid end to end, form one line of
//! `spray_m` metres (the *sprayed coordinate* `s`). A sortie sprays one
//! interval `[s0, s1]` of it: it flies from home (takeoff, a transit by the
//! exact leg planner) to a lead-in `lead_m` before `s0` on the stretch it
//! continues, sprays from `s0` (pump ON at the waypoint there), follows the
//! coverage path (its own transits between stretches) up to `s1`, flies a
//! lead-out `lead_m` past `s1` (pump OFF there) and goes home. Its part of
//! the coverage is a [`Coverage`] of its own, so [`build_area`] and every
//! area check build and prove it unchanged.
//!
//! # Breakpoints
//! Greedy, each sortie as far as it can go: the tank bounds `s1` directly
//! (litres = `flow_lpm` × spraying time, the strip length at the spraying
//! speed, as the coverage figures count them); within that, the largest
//! `s1` whose built mission fits the item capacity and whose predicted
//! time ([`super::time::predict`] on its items: takeoff, the flight out,
//! the spraying, the flight home and the landing) fits `endurance_s` is
//! found by bisection, and the sortie is then built and checked in full
//! (and shrunk, should the built mission not hold the limits).
//!
//! # Where a cut may fall
//! On a straight swath anywhere: the lead-in and lead-out stay on the
//! swath's own line, inside its planned lead. On a headland ring (a
//! polyline) either at a corner or at least `lead_m` from both ends of its
//! side, so both leads run along the side being sprayed; other cuts move
//! back to the nearest such place (the sortie sprays a little less).
//! The pump of the ending sortie runs up to `lead_m` past the breakpoint,
//! the next one's up to `lead_m` before it (the acceptance radius, docs/area.md,
//! "Acceptance radius"); no metre of the planned strip is left out.

use super::time::{predict, TimeModel};
use crate::coverage::figures;
use crate::coverage::region::Region;
use crate::coverage::{Coverage, Stretch, StretchKind};
use crate::geom;
use crate::mission::area::{area_items, build_area};
use crate::mission::{item_limit, BuiltMission, MissionError};
use crate::plan::legs::repair_leg;
use crate::plan::world::World;
use crate::plan::PlanError;
use crate::scenario::model::{Problem, Pt};
use serde::{Deserialize, Serialize};

/// Bisection stops when the interval is this short (metres of spraying).
pub const CUT_TOL_M: f64 = 0.25;
const EPS: f64 = 1e-6;
/// Less strip than this left after `from_m` is nothing left (metres).
pub const NOTHING_LEFT_M: f64 = 0.05;

/// A place on the coverage path's sprayed stretches.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct PathPos {
    /// Metres along the whole coverage path (as [`Stretch::start_m`]).
    pub path_m: f64,
    /// The sprayed stretch ([`Stretch::swath`]: headland rings and swaths
    /// in flying order, from 0).
    pub swath: usize,
    /// Metres along that stretch's strip.
    pub along_m: f64,
    /// Metres of strip (all sprayed stretches end to end) before it: the
    /// sprayed coordinate.
    pub strip_m: f64,
}

/// One sortie of an area job.
#[derive(Clone, Debug, PartialEq)]
pub struct AreaSortie {
    /// From 1 (or after the job's last sortie, for `resume`).
    pub index: usize,
    /// The sortie's part of the coverage (home transits included).
    pub coverage: Coverage,
    pub built: BuiltMission,
    /// Where its spraying starts and ends.
    pub from: PathPos,
    pub to: PathPos,
    /// The same interval in the sprayed coordinate (metres of strip).
    pub from_s: f64,
    pub to_s: f64,
    pub litres: f64,
    pub distance_m: f64,
    pub predicted_s: f64,
    pub items: usize,
}

/// The sorties of an area job.
#[derive(Clone, Debug, PartialEq)]
pub struct AreaSorties {
    pub sorties: Vec<AreaSortie>,
    /// Σ predicted times + `turnaround_s` between sorties.
    pub job_time_s: f64,
    pub item_limit: usize,
    /// The metre of strip the sorties were asked to start from (0 for a
    /// whole job; `resume` passes the last metre sprayed) and the first
    /// sortie's index: what planning them again for other budgets keeps.
    pub from_strip_m: f64,
    pub first_index: usize,
}

#[derive(Debug, thiserror::Error, Clone, PartialEq)]
pub enum AreaSortieError {
    #[error("area: the {tank_l} L tank holds {metres:.2} m of spraying ({litres_per_m:.4} L per metre at {speed:.2} m/s and {flow} L/min), too little for a sortie")]
    TankTooSmall {
        tank_l: f64,
        metres: f64,
        litres_per_m: f64,
        speed: f64,
        flow: f64,
    },
    #[error("area: the battery cannot spray {what}: home, {metres:.1} m of spraying from there, home is predicted at {predicted_s:.1} s, endurance_s is {endurance_s} s")]
    TooFar {
        what: String,
        metres: f64,
        predicted_s: f64,
        endurance_s: f64,
    },
    #[error("area: a sortie spraying {metres:.1} m of {what} needs {items} mission items, more than the limit of {limit} ({why})")]
    TooManyItems {
        what: String,
        metres: f64,
        items: usize,
        limit: usize,
        why: String,
    },
    #[error(
        "area: {what} cannot be reached from home inside the field clear of the grown obstacles"
    )]
    Unreachable { what: String },
    #[error("area: nothing left to spray after {from_m:.1} m of strip")]
    NothingLeft { from_m: f64 },
    #[error(transparent)]
    Plan(#[from] PlanError),
    #[error(transparent)]
    Mission(#[from] MissionError),
}

impl AreaSortieError {
    /// True when the scenario is at fault (exit status 2).
    pub fn is_input_error(&self) -> bool {
        match self {
            AreaSortieError::Plan(e) => e.is_input_error(),
            AreaSortieError::Mission(e) => e.is_input_error(),
            _ => true,
        }
    }
}

/// The sprayed stretches of a coverage and their places in the sprayed coordinate.
pub struct Line<'a> {
    cov: &'a Coverage,
    /// Indices into `cov.stretches` of the sprayed ones, in order.
    idx: Vec<usize>,
    /// `cum[k]`: the sprayed coordinate at the start of sprayed stretch k.
    cum: Vec<f64>,
    lead: f64,
}

impl<'a> Line<'a> {
    pub fn new(cov: &'a Coverage) -> Line<'a> {
        let idx: Vec<usize> = (0..cov.stretches.len())
            .filter(|&k| cov.stretches[k].spray)
            .collect();
        let mut cum = Vec::with_capacity(idx.len() + 1);
        let mut acc = 0.0;
        for &k in &idx {
            cum.push(acc);
            acc += cov.stretches[k].length_m();
        }
        cum.push(acc);
        Line {
            cov,
            idx,
            cum,
            lead: cov.lead_m,
        }
    }

    /// Metres of strip in all.
    pub fn total(&self) -> f64 {
        *self.cum.last().unwrap_or(&0.0)
    }

    fn stretch(&self, k: usize) -> &Stretch {
        &self.cov.stretches[self.idx[k]]
    }

    /// The sprayed stretch and metres along it at `s`: as the start of a
    /// sortie (`start`: the stretch that begins there) or as its end.
    fn locate(&self, s: f64, start: bool) -> (usize, f64) {
        let n = self.idx.len();
        if n == 0 {
            return (0, 0.0);
        }
        let s = s.clamp(0.0, self.total());
        let mut k = match self.cum[..n].binary_search_by(|c| c.total_cmp(&s)) {
            Ok(k) => k,
            Err(k) => k.saturating_sub(1),
        };
        k = k.min(n - 1);
        // a start at a stretch's end begins the next; an end at a start ends the one before
        if start {
            while k + 1 < n && s >= self.cum[k + 1] - EPS {
                k += 1;
            }
        } else {
            while k > 0 && s <= self.cum[k] + EPS {
                k -= 1;
            }
        }
        let len = self.cum[k + 1] - self.cum[k];
        (k, (s - self.cum[k]).clamp(0.0, len))
    }

    /// The place at `s` (see [`Line::locate`]).
    pub fn pos(&self, s: f64, start: bool) -> PathPos {
        let (k, a) = self.locate(s, start);
        let st = self.stretch(k);
        PathPos {
            path_m: st.start_m + a,
            swath: st.swath.unwrap_or(k),
            along_m: a,
            strip_m: self.cum[k] + a,
        }
    }

    /// The largest place at or before `s` where a cut may fall (module docs):
    /// the pump ON of the sortie starting there may fire a lead early and
    /// the OFF of the one ending there a lead early, so both leads must lie
    /// on the stretch's own flown line: a cut lies at least a lead from a
    /// straight swath's start (before that its lead-in would leave the line
    /// the swath is flown in on) and, on a polyline, either on a side at
    /// least a lead from its ends or at a corner whose sides are both at
    /// least a lead long (else at the stretch's start).
    pub fn snap_down(&self, s: f64) -> f64 {
        let (k, a) = self.locate(s, false);
        let st = self.stretch(k);
        let lead = self.lead;
        if st.path.len() <= 2 {
            return if a < lead { self.cum[k] } else { s };
        }
        let sides: Vec<f64> = st.path.windows(2).map(|w| geom::dist(w[0], w[1])).collect();
        // the side `a` lies on, and how far along it
        let mut i = 0;
        let mut at = 0.0;
        while i + 1 < sides.len() && a > at + sides[i] + EPS {
            at += sides[i];
            i += 1;
        }
        let mut t = a - at;
        if i + 1 == sides.len() && t >= sides[i] - EPS {
            // the stretch's end: the next one starts there
            return self.cum[k] + at + sides[i];
        }
        loop {
            let l = sides[i];
            // the corner at this side's end
            if t >= l - EPS && l >= lead && sides.get(i + 1).is_some_and(|&n| n >= lead) {
                return self.cum[k] + at + l;
            }
            // on this side, a lead clear of both its ends
            if l >= 2.0 * lead && t >= lead {
                return self.cum[k] + at + t.min(l - lead);
            }
            if i == 0 {
                return self.cum[k];
            }
            i -= 1;
            at -= sides[i];
            t = sides[i];
        }
    }

    /// Point at `a` metres along stretch `k`'s path, the index of the
    /// segment it lies on, and the offset in it.
    fn point_at(&self, k: usize, a: f64) -> (Pt, usize, f64) {
        let path = &self.stretch(k).path;
        let mut at = 0.0;
        for (i, w) in path.windows(2).enumerate() {
            let l = geom::dist(w[0], w[1]);
            if a <= at + l + EPS || i + 2 == path.len() {
                let t = (a - at).clamp(0.0, l);
                let p = if l > 0.0 {
                    geom::lerp(w[0], w[1], t / l)
                } else {
                    w[0]
                };
                return (p, i, t);
            }
            at += l;
        }
        (
            path.first()
                .copied()
                .unwrap_or(self.cov.stretches[0].lead_in),
            0,
            0.0,
        )
    }

    /// Stretch `k` from `a0` to `a1` metres along it, with its leads.
    fn part(&self, k: usize, a0: f64, a1: f64) -> Stretch {
        let st = self.stretch(k);
        let len = self.cum[k + 1] - self.cum[k];
        let lead = self.lead;
        let (p0, i0, _) = self.point_at(k, a0);
        let (p1, i1, t1) = self.point_at(k, a1);
        let mut path = vec![p0];
        path.extend(st.path[i0 + 1..=i1].iter().copied());
        path.push(p1);
        path.dedup_by(|a, b| geom::dist(*a, *b) < 1e-9);
        let towards = |from: Pt, to: Pt| -> Pt {
            let d = geom::dist(from, to);
            if d < 1e-9 {
                from
            } else {
                geom::lerp(from, to, (lead / d).min(1.0))
            }
        };
        let poly = st.path.len() > 2;
        let along = |p: Pt, i: usize, sign: f64| -> Pt {
            let (u, w) = (st.path[i], st.path[i + 1]);
            let d = geom::dist(u, w).max(1e-9);
            geom::add(p, geom::scale(geom::sub(w, u), sign * lead / d))
        };
        let lead_in = if a0 <= EPS {
            st.lead_in
        } else if poly {
            // back along the side it is on (a corner: the side before it)
            towards(p0, st.path[i0])
        } else {
            along(p0, i0, -1.0)
        };
        let seg_len = geom::dist(st.path[i1], st.path[i1 + 1]);
        let lead_out = if a1 >= len - EPS {
            st.lead_out
        } else if poly && t1 >= seg_len - EPS && i1 + 2 < st.path.len() {
            // at a corner: on along the side after it
            towards(p1, st.path[i1 + 2])
        } else if poly {
            towards(p1, st.path[i1 + 1])
        } else {
            along(p1, i1, 1.0)
        };
        Stretch {
            kind: st.kind,
            spray: true,
            swath: st.swath,
            path,
            lead_in,
            lead_out,
            start_m: st.start_m + a0,
        }
    }

    /// The sortie's coverage for `[s0, s1]`: home, transit, the stretches,
    /// transit, home. Figures are those of `cov` until [`finish`] sets them.
    fn sortie_cov(
        &self,
        problem: &Problem,
        world: &World,
        s0: f64,
        s1: f64,
    ) -> Result<Coverage, AreaSortieError> {
        let (k0, a0) = self.locate(s0, true);
        let (k1, a1) = self.locate(s1, false);
        let mut mid: Vec<Stretch> = Vec::new();
        if k0 == k1 {
            mid.push(self.part(k0, a0, a1));
        } else {
            let len0 = self.cum[k0 + 1] - self.cum[k0];
            mid.push(self.part(k0, a0, len0));
            mid.extend(
                self.cov.stretches[self.idx[k0] + 1..self.idx[k1]]
                    .iter()
                    .cloned(),
            );
            mid.push(self.part(k1, 0.0, a1));
        }
        let radius = problem.vehicle.waypoint_radius;
        let home = problem.home;
        let what = |st: &Stretch| match st.kind {
            StretchKind::Headland { pass } => format!(
                "headland pass {} at ({:.1}, {:.1}) m",
                pass + 1,
                st.path[0].x,
                st.path[0].y
            ),
            _ => format!("the swath at ({:.1}, {:.1}) m", st.path[0].x, st.path[0].y),
        };
        let leg = |a: Pt, b: Pt, w: String| -> Result<Vec<Pt>, AreaSortieError> {
            if geom::dist(a, b) < 1e-9 {
                return Ok(vec![a]);
            }
            repair_leg(world, a, b, &problem.planner, radius)
                .ok_or(AreaSortieError::Unreachable { what: w })
        };
        let first = &mid[0];
        let out = leg(home, first.lead_in, what(first))?;
        let last = &mid[mid.len() - 1];
        let back = leg(last.lead_out, home, format!("home from {}", what(last)))?;
        let mut stretches = Vec::with_capacity(mid.len() + 2);
        let transit = |path: Vec<Pt>, start_m: f64| Stretch {
            kind: StretchKind::Transit,
            spray: false,
            swath: None,
            lead_in: path[0],
            lead_out: *path.last().unwrap_or(&path[0]),
            path,
            start_m,
        };
        if out.len() >= 2 {
            stretches.push(transit(out, first.start_m));
        }
        let end_m = last.start_m + last.length_m();
        stretches.extend(mid);
        if back.len() >= 2 {
            stretches.push(transit(back, end_m));
        }
        Ok(Coverage {
            stretches,
            ..self.cov.clone()
        })
    }
}

/// What one candidate sortie measures.
struct Eval {
    cov: Coverage,
    items: usize,
    predicted_s: f64,
}

/// Cuts `cov` (planned on `problem`) into sorties from `from_strip_m`
/// metres of its strip (the sprayed coordinate, [`PathPos::strip_m`]: 0
/// for a new job; `resume` passes the last metre sprayed) to its end,
/// numbered from `first_index`. A job the tank, the
/// battery and the item capacity let fly whole from the start is one
/// sortie on `cov` itself (the one-sortie mission unchanged).
pub fn plan_area_sorties(
    problem: &Problem,
    cov: &Coverage,
    max_items: Option<usize>,
    from_strip_m: f64,
    first_index: usize,
) -> Result<AreaSorties, AreaSortieError> {
    let v = &problem.vehicle;
    let (limit, why) = item_limit(v.autopilot, max_items);
    let tm = TimeModel::new(v);
    let line = Line::new(cov);
    let total = line.total();
    // a resumed job starts where a cut may fall, at or before that metre
    let s_start = if from_strip_m <= 0.0 {
        0.0
    } else {
        line.snap_down(from_strip_m.min(total))
    };
    if total - s_start < NOTHING_LEFT_M {
        return Err(AreaSortieError::NothingLeft {
            from_m: from_strip_m,
        });
    }
    // with rate zones (issue 18) the tank holds the most strip at the
    // lowest rate, and each cut is held to the litres of its zones' rates
    let zones = crate::mission::rate::has_zones(problem);
    let litres_per_m = if zones {
        crate::mission::rate::min_litres_per_m(problem).unwrap_or(0.0)
    } else {
        v.flow_lpm.map_or(0.0, |f| f / 60.0 / cov.spray_speed)
    };
    let tank_m = match v.tank_l {
        Some(t) if litres_per_m > 0.0 => t / litres_per_m,
        _ => f64::INFINITY,
    };
    let endurance = v.endurance_s.unwrap_or(f64::INFINITY);
    let world = World::new(problem)?;
    let measure = |c: Coverage| -> Result<Eval, AreaSortieError> {
        let (items, enu) = area_items(problem, &c)?;
        let predicted_s = predict(&tm, &items, &enu).total_s;
        Ok(Eval {
            cov: c,
            items: items.len(),
            predicted_s,
        })
    };
    let eval = |s0: f64, s1: f64| -> Result<Eval, AreaSortieError> {
        if s0 <= EPS && s1 >= total - EPS {
            return measure(cov.clone());
        }
        measure(line.sortie_cov(problem, &world, s0, s1)?)
    };
    let fits = |e: &Eval, s0: f64, s1: f64| {
        s1 - s0 <= tank_m + EPS
            && e.items <= limit
            && e.predicted_s <= endurance
            && (!zones
                || v.tank_l
                    .is_none_or(|t| crate::mission::rate::litres(problem, &e.cov) <= t + 1e-9))
    };
    let mut cuts: Vec<(f64, f64, Eval)> = Vec::new();
    let mut s0 = s_start;
    while s0 < total - EPS {
        let hi = (s0 + tank_m).min(total);
        let hi_s = if hi >= total - EPS {
            total
        } else {
            line.snap_down(hi)
        };
        let e = if hi_s > s0 + EPS {
            Some(eval(s0, hi_s)?)
        } else {
            None
        };
        let (s1, e) = match e {
            Some(e) if fits(&e, s0, hi_s) => (hi_s, e),
            _ => {
                // bisection: lo feasible (or s0), hi not
                let (mut lo, mut hi) = (s0, hi);
                let mut best: Option<(f64, Eval)> = None;
                while hi - lo > CUT_TOL_M {
                    let mid = 0.5 * (lo + hi);
                    let m = line.snap_down(mid);
                    if m <= s0 + EPS {
                        lo = mid;
                        continue;
                    }
                    let e = eval(s0, m)?;
                    if fits(&e, s0, m) {
                        lo = mid;
                        best = Some((m, e));
                    } else {
                        hi = mid;
                    }
                }
                match best {
                    Some(b) => b,
                    None => {
                        return Err(no_progress(&line, problem, s0, tank_m, limit, &why, &eval)?)
                    }
                }
            }
        };
        cuts.push((s0, s1, e));
        s0 = s1;
    }
    let region = Region::new(problem, &world);
    let mut sorties = Vec::with_capacity(cuts.len());
    for (n, (a, b, e)) in cuts.into_iter().enumerate() {
        let mut c = e.cov;
        if !(a <= EPS && b >= total - EPS) {
            c.figures = figures::figures(
                problem,
                &region,
                &c.stretches,
                c.swath_m,
                c.lead_m,
                c.spray_speed,
            );
        }
        crate::mission::rate::apply_figures(problem, &mut c);
        let built = build_area(problem, &c, max_items)?;
        let predicted_s = predict(&tm, &built.set.mission, &built.enu).total_s;
        if predicted_s > endurance || built.set.mission.len() > limit {
            return Err(MissionError::Check {
                seq: 0,
                reason: format!(
                    "internal error: area sortie {} was cut at {:.1} s and {} items, built at {predicted_s:.1} s and {} items",
                    first_index + n,
                    e.predicted_s,
                    e.items,
                    built.set.mission.len()
                ),
            }
            .into());
        }
        sorties.push(AreaSortie {
            index: first_index + n,
            from: line.pos(a, true),
            to: line.pos(b, false),
            from_s: a,
            to_s: b,
            litres: c.figures.litres,
            distance_m: c.figures.path_m,
            predicted_s,
            items: built.set.mission.len(),
            coverage: c,
            built,
        });
    }
    let job_time_s = sorties.iter().map(|s| s.predicted_s).sum::<f64>()
        + v.turnaround_s * sorties.len().saturating_sub(1) as f64;
    Ok(AreaSorties {
        sorties,
        job_time_s,
        item_limit: limit,
        from_strip_m,
        first_index,
    })
}

/// Why no sortie can start at `s0`: the one-line refusal (measured on the
/// shortest sortie from there, 1 m of spraying).
fn no_progress(
    line: &Line,
    problem: &Problem,
    s0: f64,
    tank_m: f64,
    limit: usize,
    why: &str,
    eval: &dyn Fn(f64, f64) -> Result<Eval, AreaSortieError>,
) -> Result<AreaSortieError, AreaSortieError> {
    let v = &problem.vehicle;
    let step = 1.0f64.min(line.total() - s0);
    let p = line.pos(s0, true);
    let (k, a) = line.locate(s0, true);
    let (at, _, _) = line.point_at(k, a);
    let what = format!(
        "sprayed stretch {} at ({:.1}, {:.1}) m, {:.1} m along the coverage path",
        p.swath + 1,
        at.x,
        at.y,
        p.path_m
    );
    let e = eval(s0, s0 + step)?;
    if e.items > limit {
        return Ok(AreaSortieError::TooManyItems {
            what,
            metres: step,
            items: e.items,
            limit,
            why: why.to_string(),
        });
    }
    if let Some(endurance_s) = v.endurance_s.filter(|&en| e.predicted_s > en) {
        return Ok(AreaSortieError::TooFar {
            what,
            metres: step,
            predicted_s: e.predicted_s,
            endurance_s,
        });
    }
    let flow = v.flow_lpm.unwrap_or(0.0);
    let speed = line.cov.spray_speed;
    Ok(AreaSortieError::TankTooSmall {
        tank_l: v.tank_l.unwrap_or(0.0),
        metres: tank_m,
        litres_per_m: flow / 60.0 / speed,
        speed,
        flow,
    })
}

#[cfg(test)]
pub(crate) mod tests;
