//! A scenario's whole job planned: its sorties (spot sorties, or an
//! area's coverage path cut into sorties and the spray points after them),
//! each one's built mission, and an area's predicted dose. Nothing is
//! written; `planning_ms` is left for the caller to measure.

use super::{Planned, ReportError};
use crate::coverage;
use crate::dose;
use crate::mission::{self, BuiltMission};
use crate::plan::{self, Plan};
use crate::scenario::{Problem, SourceKind};
use crate::sortie::{self, SortiePlan};

/// Plans, builds and checks a validated problem (`text`/`kind` are what
/// the job file embeds). `progress(done, total)` is told the planner's
/// iterations of a spot job.
pub fn plan_job(
    problem: Problem,
    max_items: Option<usize>,
    progress: &mut dyn FnMut(usize, usize),
    text: String,
    kind: SourceKind,
) -> Result<Planned, ReportError> {
    if problem.area.is_some() {
        return match plan_area_from(problem, max_items, &text, kind, 0.0, 1)? {
            AreaRest::Planned(p) => Ok(*p),
            AreaRest::NothingLeft => Err(ReportError::NothingToSpray),
        };
    }
    let sorties = sortie::plan_sorties(&problem, max_items, progress)?;
    let many = sorties.sorties.len() > 1;
    let mut built = Vec::with_capacity(sorties.sorties.len());
    for s in &sorties.sorties {
        let b = mission::build(&s.problem, &s.plan, max_items).map_err(|source| {
            ReportError::Build {
                sortie: many.then_some(s.index),
                source,
            }
        })?;
        if b.set.mission.len() != s.items {
            return Err(ReportError::ItemCount {
                sortie: s.index,
                planned: s.items,
                built: b.set.mission.len(),
            });
        }
        built.push(b);
    }
    Ok(Planned {
        dose: None,
        zone_dose: Vec::new(),
        ground_ha: None,
        problem,
        plan: sorties.whole.clone(),
        sorties,
        coverage: None,
        area: None,
        built,
        planning_ms: 0.0,
        text,
        kind,
    })
}

/// What is left to plan of a job with an area.
pub enum AreaRest {
    /// The area's sorties from the metre asked (none when the whole strip
    /// is sprayed), then the spray points given, in sorties of their own.
    Planned(Box<Planned>),
    /// The whole coverage path is sprayed and no spray point is given.
    NothingLeft,
}

/// An area job's sorties from `from_m` metres of its strip (0 for `plan`;
/// `resume` passes the last metre sprayed), numbered from `first_index`,
/// then the problem's spray points (for `resume`: the points not done) as
/// spot sorties of their own after them. When the whole strip is sprayed
/// the spots alone are planned (a spot job's sorties, numbered from
/// `first_index`).
pub fn plan_area_from(
    problem: Problem,
    max_items: Option<usize>,
    text: &str,
    kind: SourceKind,
    from_m: f64,
    first_index: usize,
) -> Result<AreaRest, ReportError> {
    // the coverage path reads the area alone, never the spots
    let mut cov = coverage::plan_area(&problem)?;
    mission::rate::apply_figures(&problem, &mut cov);
    plan_area_on(problem, cov, max_items, text, kind, from_m, first_index)
}

/// A job planned again for the budgets `problem` and `max_items` tighten:
/// an area job on the coverage path it was planned on (`planned.coverage`):
/// the coverage path does not depend on the sortie budgets
/// (`vehicle.endurance_s`, the item limit), so the job is the one
/// [`plan_area_from`] plans for them, from the same metre of strip and
/// numbered from the same sortie (a resumed job's rest stays the rest),
/// without planning the path again. A job without an area sortie (a spot
/// job, or a resumed job whose strip is sprayed) is planned again as a
/// spot job, its sorties keeping their first index.
pub fn replan(
    planned: &Planned,
    problem: Problem,
    max_items: Option<usize>,
) -> Result<Planned, ReportError> {
    let (Some(cov), Some(area)) = (planned.coverage.clone(), planned.area.as_ref()) else {
        let mut again = plan_job(
            problem,
            max_items,
            &mut |_, _| {},
            planned.text.clone(),
            planned.kind,
        )?;
        again.number_from(planned.first_index());
        return Ok(again);
    };
    match plan_area_on(
        problem,
        cov,
        max_items,
        &planned.text,
        planned.kind,
        area.from_strip_m,
        area.first_index,
    )? {
        AreaRest::Planned(p) => Ok(*p),
        AreaRest::NothingLeft => Err(ReportError::NothingToSpray),
    }
}

/// [`plan_area_from`] on the area's coverage path `cov` (its rate figures
/// applied).
fn plan_area_on(
    problem: Problem,
    cov: coverage::Coverage,
    max_items: Option<usize>,
    text: &str,
    kind: SourceKind,
    from_m: f64,
    first_index: usize,
) -> Result<AreaRest, ReportError> {
    let mut area_problem = problem.clone();
    area_problem.spray_points.clear();
    let area = match sortie::plan_area_sorties(&area_problem, &cov, max_items, from_m, first_index)
    {
        Ok(a) => a,
        Err(sortie::AreaSortieError::NothingLeft { .. }) => {
            if problem.spray_points.is_empty() {
                return Ok(AreaRest::NothingLeft);
            }
            // the area is sprayed: the spots left, as a spot job's sorties
            let mut spots = problem;
            spots.area = None;
            let mut planned = plan_job(spots, max_items, &mut |_, _| {}, text.to_string(), kind)?;
            planned.number_from(first_index);
            return Ok(AreaRest::Planned(Box::new(planned)));
        }
        Err(e) => return Err(e.into()),
    };
    let world = plan::world::World::new(&problem).map_err(|e| ReportError::Sorties(e.into()))?;
    let mut plan = Plan {
        order: Vec::new(),
        legs: Vec::new(),
        length_m: area.sorties.iter().map(|s| s.distance_m).sum(),
        fitness: plan::Fitness {
            f_l: 0.0,
            f_c: 0.0,
            f_h: 0.0,
            f: 0.0,
        },
        convergence: Vec::new(),
        grown: world.grown().to_vec(),
        overflown: world.overflown().to_vec(),
    };
    let mut sorties: Vec<sortie::Sortie> = area
        .sorties
        .iter()
        .map(|a| sortie::Sortie {
            index: a.index,
            points: Vec::new(),
            problem: problem.clone(),
            plan: plan.clone(),
            litres: a.litres,
            distance_m: a.distance_m,
            predicted_s: a.predicted_s,
            items: a.items,
        })
        .collect();
    let mut built: Vec<_> = area.sorties.iter().map(|a| a.built.clone()).collect();
    let mut job_time_s = area.job_time_s;
    if !problem.spray_points.is_empty() {
        let (spot_sorties, spot_built) = spots_after_area(&problem, max_items)?;
        // numbered after the area's sorties
        let offset = first_index - 1 + sorties.len();
        job_time_s += problem.vehicle.turnaround_s + spot_sorties.job_time_s;
        plan.order.clone_from(&spot_sorties.whole.order);
        plan.legs.clone_from(&spot_sorties.whole.legs);
        plan.length_m += spot_sorties.whole.length_m;
        plan.fitness = spot_sorties.whole.fitness;
        plan.convergence.clone_from(&spot_sorties.whole.convergence);
        for mut s in spot_sorties.sorties {
            s.index += offset;
            sorties.push(s);
        }
        built.extend(spot_built);
    }
    let sorties = SortiePlan {
        sorties,
        job_time_s,
        whole: plan.clone(),
        item_limit: area.item_limit,
    };
    let area_built = &built[..area.sorties.len().min(built.len())];
    let dose = dose::predict_job(&area_problem, area_built, cov.spray_speed);
    let zone_dose = dose
        .as_ref()
        .map(|(map, _)| super::zone_dose(&area_problem, map))
        .unwrap_or_default();
    Ok(AreaRest::Planned(Box::new(Planned {
        dose,
        zone_dose,
        ground_ha: None,
        problem,
        plan,
        sorties,
        coverage: Some(cov),
        area: Some(area),
        built,
        planning_ms: 0.0,
        text: text.to_string(),
        kind,
    })))
}

/// The spray points of a job with an area, planned as spot sorties of
/// their own (flown after the area's): the job without its area.
fn spots_after_area(
    problem: &Problem,
    max_items: Option<usize>,
) -> Result<(SortiePlan, Vec<BuiltMission>), ReportError> {
    let mut spots = problem.clone();
    spots.area = None;
    let plan = sortie::plan_sorties(&spots, max_items, &mut |_, _| {})?;
    let mut built = Vec::with_capacity(plan.sorties.len());
    for s in &plan.sorties {
        let b = mission::build(&s.problem, &s.plan, max_items).map_err(|source| {
            ReportError::SpotBuild {
                sortie: s.index,
                source,
            }
        })?;
        built.push(b);
    }
    Ok((plan, built))
}
