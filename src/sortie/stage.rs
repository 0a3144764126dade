//! The sortie stage: a validated problem to the sorties of a job (issue 8).
//!
//! - No tank, no endurance, and the single closed tour fits the mission
//!   capacity: one sortie, planned exactly as before (the paper's pipeline,
//!   [`crate::plan::pipeline::plan`]), so one-sortie jobs keep their order,
//!   objective and golden files.
//! - Otherwise the job is a vehicle-routing problem on predicted time: the
//!   exact obstacle-avoiding legs of [`crate::plan::pipeline::world_and_legs`]
//!   costed by the flight-time model ([`super::time`]), each point's dwell,
//!   its dose against the tank, its four mission items (and a detour's
//!   corners) against the capacity; [`super::vrp::solve`] (random-key PSO,
//!   Prins' split, local search on sorties) minimises the job time: the sum
//!   of the sorties' predicted times plus `turnaround_s` between sorties.
//!
//! Each sortie is then a closed route of its own, on its own problem (the
//! job's with only the sortie's points), so the mission builder and every
//! mission check work on it unchanged. Pure: no I/O, no clock.

use super::time::TimeModel;
use super::vrp::{self, Instance};
use crate::mission::item_limit;
use crate::plan::legs::LegTable;
use crate::plan::pipeline;
use crate::plan::types::{Leg, Plan};
use crate::plan::PlanError;
use crate::scenario::model::{Problem, Pt};

/// Mission items every sortie has: home, takeoff, speed, and the return
/// (`NAV_RETURN_TO_LAUNCH` or `NAV_LAND`).
pub const ITEMS_PER_SORTIE: usize = 4;
/// Mission items per spray point: waypoint, pump on, loiter, pump off.
pub const ITEMS_PER_POINT: usize = 4;

#[derive(Debug, thiserror::Error, Clone, PartialEq)]
pub enum SortieError {
    #[error(transparent)]
    Plan(#[from] PlanError),
    #[error("spray point {point}: its dose of {dose_l:.3} L is more than the {tank_l} L tank")]
    DoseOverTank {
        point: String,
        dose_l: f64,
        tank_l: f64,
    },
    #[error("spray point {point} cannot be sprayed within the endurance even alone: home, the point with its dwell, home is predicted at {predicted_s:.1} s, endurance_s is {endurance_s} s")]
    TooFarAlone {
        point: String,
        predicted_s: f64,
        endurance_s: f64,
    },
    #[error("spray point {point}: a sortie with it alone needs {items} mission items, more than the limit of {limit} ({why})")]
    TooManyItemsAlone {
        point: String,
        items: usize,
        limit: usize,
        why: String,
    },
    #[error("internal sortie planner error: {0}")]
    Internal(String),
}

impl SortieError {
    /// True when the error is the input's fault (exit status 2).
    pub fn is_input_error(&self) -> bool {
        match self {
            SortieError::Plan(e) => e.is_input_error(),
            SortieError::Internal(_) => false,
            _ => true,
        }
    }
}

/// One sortie: take off, spray its points, come home, land.
#[derive(Clone, Debug, PartialEq)]
pub struct Sortie {
    /// From 1.
    pub index: usize,
    /// Indices into the job's `Problem::spray_points`, in visiting order.
    pub points: Vec<usize>,
    /// The job's problem with only this sortie's spray points (in the job's
    /// order of `spray_points`).
    pub problem: Problem,
    /// The sortie's closed route, on `problem`'s indices.
    pub plan: Plan,
    pub litres: f64,
    pub distance_m: f64,
    /// The flight-time model's prediction, from the takeoff on the ground to
    /// landed and disarmed.
    pub predicted_s: f64,
    /// Mission items of the sortie (as the builder writes them).
    pub items: usize,
}

/// A planned job.
#[derive(Clone, Debug, PartialEq)]
pub struct SortiePlan {
    pub sorties: Vec<Sortie>,
    /// Σ predicted times + `turnaround_s` between sorties.
    pub job_time_s: f64,
    /// The whole job on the job's problem: `order` lists the points of every
    /// sortie one after the other, `legs` every sortie's legs, `length_m`
    /// their sum, fitness over that trajectory; `convergence` the search's.
    pub whole: Plan,
    /// The mission item capacity each sortie was held to.
    pub item_limit: usize,
}

/// The predicted time of one closed route (`plan.legs` from home to home),
/// composed of the time model's primitives exactly as the mission is flown:
/// takeoff, every leg stop to stop (detour corners pass-through), the dwell
/// at each point, and the finish from the last waypoint (the last detour
/// corner of the home leg, or the last point).
pub fn route_time_s(tm: &TimeModel, problem: &Problem, plan: &Plan) -> f64 {
    let mut t = tm.takeoff_s();
    let n = plan.legs.len();
    for (k, leg) in plan.legs.iter().enumerate() {
        if k + 1 == n {
            t += home_leg_s(tm, &leg.path, problem.home);
        } else {
            t += tm.path_s(&leg.path);
        }
        if let crate::plan::Stop::Spray(i) = leg.to {
            t += problem
                .spray_points
                .get(i)
                .map(|s| tm.dwell_s(s.hover_s))
                .unwrap_or(0.0);
        }
    }
    t
}

/// The last leg: its detour corners are flown as waypoints, then the finish
/// (RTL or land) from the last one.
fn home_leg_s(tm: &TimeModel, path: &[Pt], home: Pt) -> f64 {
    match path {
        [] => 0.0,
        [only] => tm.finish_s(*only, home),
        [.., last_corner, _home] if path.len() > 2 => {
            tm.path_s(&path[..path.len() - 1]) + tm.finish_s(*last_corner, home)
        }
        [from, _home] => tm.finish_s(*from, home),
        _ => 0.0,
    }
}

/// Mission items of a closed route.
pub fn route_items(plan: &Plan) -> usize {
    ITEMS_PER_SORTIE
        + ITEMS_PER_POINT * plan.order.len()
        + plan
            .legs
            .iter()
            .map(|l| l.path.len().saturating_sub(2))
            .sum::<usize>()
}

/// Plans the sorties of `problem` (see the module docs). `max_items`
/// overrides the autopilot's capacity; `progress(done, total)` follows the
/// search.
pub fn plan_sorties(
    problem: &Problem,
    max_items: Option<usize>,
    progress: &mut dyn FnMut(usize, usize),
) -> Result<SortiePlan, SortieError> {
    let (limit, why) = item_limit(problem.vehicle.autopilot, max_items);
    let tm = TimeModel::new(&problem.vehicle);
    if !problem.has_sortie_limits() {
        let plan = pipeline::plan(problem, progress)?;
        if route_items(&plan) <= limit {
            let all: Vec<usize> = plan.order.clone();
            let sortie = make_sortie(problem, &tm, 1, &all, plan.clone())?;
            let job_time_s = sortie.predicted_s;
            return Ok(SortiePlan {
                sorties: vec![sortie],
                job_time_s,
                whole: plan,
                item_limit: limit,
            });
        }
    }
    let (world, table) = pipeline::world_and_legs(problem)?;
    let inst = instance(problem, &tm, &table, limit);
    check_alone(problem, &inst, limit, &why)?;
    let solution = vrp::solve(&inst, &problem.planner, progress)
        .map_err(|e| SortieError::Internal(format!("{e:?}")))?;

    let mut sorties = Vec::with_capacity(solution.routes.len());
    let mut order_all = Vec::new();
    let mut legs_all: Vec<Leg> = Vec::new();
    for (k, route) in solution.routes.iter().enumerate() {
        let points: Vec<usize> = route.iter().map(|&v| v - 1).collect();
        let plan = pipeline::plan_from_table(problem, &world, &table, &points, Vec::new())?;
        order_all.extend_from_slice(&plan.order);
        legs_all.extend(plan.legs.iter().cloned());
        sorties.push(make_sortie(problem, &tm, k + 1, &points, plan)?);
    }
    let job_time_s = sorties.iter().map(|s| s.predicted_s).sum::<f64>()
        + problem.vehicle.turnaround_s * sorties.len().saturating_sub(1) as f64;
    for s in &sorties {
        if let Some(e) = problem.vehicle.endurance_s {
            if s.predicted_s > e + 1e-6 {
                return Err(SortieError::Internal(format!(
                    "sortie {} is predicted at {:.1} s, over the endurance of {e} s",
                    s.index, s.predicted_s
                )));
            }
        }
        if let Some(tank) = problem.vehicle.tank_l {
            if s.litres > tank + 1e-9 {
                return Err(SortieError::Internal(format!(
                    "sortie {} sprays {:.3} L, more than the {tank} L tank",
                    s.index, s.litres
                )));
            }
        }
        if s.items > limit {
            return Err(SortieError::Internal(format!(
                "sortie {} has {} items, over the limit of {limit}",
                s.index, s.items
            )));
        }
    }
    // every sortie's legs one after the other; the fitness over them
    let mut whole = Plan {
        order: order_all,
        length_m: legs_all.iter().map(|l| l.length_m).sum(),
        legs: legs_all,
        fitness: crate::plan::fitness::fitness(&[], &[], problem.planner.phi),
        convergence: solution.convergence.clone(),
        grown: world.grown().to_vec(),
        overflown: world.overflown().to_vec(),
    };
    let nodes = crate::plan::fitness::sample_route(
        &whole.route(),
        problem.vehicle.altitude,
        crate::plan::fitness::SAMPLE_STEP_M,
    );
    whole.fitness = crate::plan::fitness::fitness(&nodes, &problem.obstacles, problem.planner.phi);
    Ok(SortiePlan {
        sorties,
        job_time_s,
        whole,
        item_limit: limit,
    })
}

/// The routing instance: node 0 home, node k spray point k - 1; arc costs
/// in predicted seconds.
pub fn instance(problem: &Problem, tm: &TimeModel, table: &LegTable, limit: usize) -> Instance {
    let n = table.n();
    let home = problem.home;
    let takeoff = tm.takeoff_s();
    let mut cost = vec![0.0; n * n];
    let mut arc_items = vec![0u32; n * n];
    for i in 0..n {
        for j in 0..n {
            if i == j {
                continue;
            }
            if i > 0 && j > 0 && i > j && !table.detoured(i, j) {
                // a straight stop-to-stop leg takes the same time both ways
                cost[i * n + j] = cost[j * n + i];
                continue;
            }
            let path = table.path(i, j);
            arc_items[i * n + j] = path.len().saturating_sub(2) as u32;
            cost[i * n + j] = if j == 0 {
                home_leg_s(tm, &path, home)
            } else if i == 0 {
                takeoff + tm.path_s(&path)
            } else {
                tm.path_s(&path)
            };
        }
    }
    let mut service = vec![0.0; n];
    let mut demand = vec![0.0; n];
    let mut node_items = vec![0u32; n];
    for (k, sp) in problem.spray_points.iter().enumerate() {
        service[k + 1] = tm.dwell_s(sp.hover_s);
        demand[k + 1] = problem.dose_l(k);
        node_items[k + 1] = ITEMS_PER_POINT as u32;
    }
    Instance {
        n,
        cost,
        service,
        demand,
        node_items,
        arc_items: Some(arc_items),
        route_items: ITEMS_PER_SORTIE as u32,
        capacity: problem.vehicle.tank_l,
        max_route_cost: problem.vehicle.endurance_s,
        max_items: Some(u32::try_from(limit).unwrap_or(u32::MAX)),
        route_gap: problem.vehicle.turnaround_s,
        coords: Some(
            std::iter::once(home)
                .chain(problem.spray_points.iter().map(|s| s.at))
                .map(|p| [p.x, p.y])
                .collect(),
        ),
    }
}

/// A point that no sortie can hold even alone is the input's fault: name it.
fn check_alone(
    problem: &Problem,
    inst: &Instance,
    limit: usize,
    why: &str,
) -> Result<(), SortieError> {
    let n = inst.n;
    for (k, sp) in problem.spray_points.iter().enumerate() {
        let v = k + 1;
        if let Some(tank) = problem.vehicle.tank_l {
            let dose = inst.demand[v];
            if dose > tank {
                return Err(SortieError::DoseOverTank {
                    point: sp.id.clone(),
                    dose_l: dose,
                    tank_l: tank,
                });
            }
        }
        if let Some(endurance) = problem.vehicle.endurance_s {
            let alone = inst.cost[v] + inst.service[v] + inst.cost[v * n];
            if alone > endurance {
                return Err(SortieError::TooFarAlone {
                    point: sp.id.clone(),
                    predicted_s: alone,
                    endurance_s: endurance,
                });
            }
        }
        let arcs = inst
            .arc_items
            .as_ref()
            .map(|a| (a[v] + a[v * n]) as usize)
            .unwrap_or(0);
        let items = ITEMS_PER_SORTIE + ITEMS_PER_POINT + arcs;
        if items > limit {
            return Err(SortieError::TooManyItemsAlone {
                point: sp.id.clone(),
                items,
                limit,
                why: why.to_string(),
            });
        }
    }
    Ok(())
}

/// The sortie over `points` (job indices, visiting order) whose route on the
/// job's problem is `job_plan`: re-indexed onto its own problem.
fn make_sortie(
    problem: &Problem,
    tm: &TimeModel,
    index: usize,
    points: &[usize],
    job_plan: Plan,
) -> Result<Sortie, SortieError> {
    // the sortie's problem keeps the job's order of spray points
    let mut members: Vec<usize> = points.to_vec();
    members.sort_unstable();
    let mut sub = problem.clone();
    sub.spray_points = members
        .iter()
        .filter_map(|&i| problem.spray_points.get(i).cloned())
        .collect();
    let remap = |i: usize| {
        members
            .binary_search(&i)
            .map_err(|_| SortieError::Internal(format!("point {i} is not in sortie {index}")))
    };
    let mut plan = job_plan;
    plan.order = plan
        .order
        .iter()
        .map(|&i| remap(i))
        .collect::<Result<_, _>>()?;
    for leg in &mut plan.legs {
        for s in [&mut leg.from, &mut leg.to] {
            if let crate::plan::Stop::Spray(i) = *s {
                *s = crate::plan::Stop::Spray(remap(i)?);
            }
        }
    }
    let litres = points.iter().map(|&i| problem.dose_l(i)).sum();
    let predicted_s = route_time_s(tm, &sub, &plan);
    let items = route_items(&plan);
    Ok(Sortie {
        index,
        points: points.to_vec(),
        distance_m: plan.length_m,
        problem: sub,
        plan,
        litres,
        predicted_s,
        items,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::mission;
    use crate::plan::geom::pt;
    use crate::plan::testutil::{poly, square, test_problem};
    use crate::scenario::model::{PlannerConfig, Problem};
    use crate::sortie::time::predict;
    use proptest::prelude::*;

    /// `n` points on a 300 m field, a barn in the middle, a 1 L/min pump.
    fn field(points: &[(f64, f64)], with_barn: bool) -> Problem {
        let obstacles = if with_barn {
            vec![poly(
                "barn",
                &[
                    (130.0, 130.0),
                    (170.0, 130.0),
                    (170.0, 170.0),
                    (130.0, 170.0),
                ],
            )]
        } else {
            vec![]
        };
        let mut p = test_problem(square(0.0, 0.0, 300.0), pt(5.0, 5.0), points, obstacles);
        p.vehicle.flow_lpm = Some(6.0); // 2 s hover = 0.2 L
        p.planner = PlannerConfig {
            iterations: 20,
            particles: 10,
            ..PlannerConfig::default()
        };
        p
    }

    fn grid_points(n: usize) -> Vec<(f64, f64)> {
        (0..n)
            .map(|i| (20.0 + (i % 9) as f64 * 30.0, 20.0 + (i / 9) as f64 * 30.0))
            .collect()
    }

    fn covers_each_once(p: &Problem, s: &SortiePlan) -> bool {
        let mut all: Vec<usize> = s.sorties.iter().flat_map(|x| x.points.clone()).collect();
        all.sort_unstable();
        all == (0..p.spray_points.len()).collect::<Vec<_>>()
    }

    #[test]
    fn without_limits_a_job_is_the_single_tour_of_the_pipeline() {
        let p = field(&grid_points(12), true);
        let s = plan_sorties(&p, None, &mut |_, _| {}).unwrap();
        let tour = pipeline::plan(&p, &mut |_, _| {}).unwrap();
        assert_eq!(s.sorties.len(), 1);
        assert_eq!(s.whole, tour);
        assert_eq!(s.sorties[0].plan, tour);
        assert_eq!(s.sorties[0].problem, p);
        assert_eq!(s.job_time_s, s.sorties[0].predicted_s);
    }

    #[test]
    fn the_tank_cuts_the_job_and_every_sortie_holds_its_limits() {
        let mut p = field(&grid_points(20), true);
        p.vehicle.tank_l = Some(1.0); // 5 points a sortie at most
        p.vehicle.endurance_s = Some(400.0);
        let s = plan_sorties(&p, None, &mut |_, _| {}).unwrap();
        assert!(s.sorties.len() >= 4, "{} sorties", s.sorties.len());
        assert!(covers_each_once(&p, &s));
        for x in &s.sorties {
            assert!(x.litres <= 1.0 + 1e-9);
            assert!(x.predicted_s <= 400.0);
        }
        let sum: f64 = s.sorties.iter().map(|x| x.predicted_s).sum();
        let gaps = p.vehicle.turnaround_s * (s.sorties.len() - 1) as f64;
        assert!((s.job_time_s - sum - gaps).abs() < 1e-6);
        assert_eq!(
            s.whole.order,
            s.sorties
                .iter()
                .flat_map(|x| x.points.clone())
                .collect::<Vec<_>>()
        );
    }

    #[test]
    fn the_item_capacity_alone_cuts_a_job_that_does_not_fit() {
        let p = field(&grid_points(20), false);
        // 4 + 4 per point: 28 items hold 6 points
        let s = plan_sorties(&p, Some(28), &mut |_, _| {}).unwrap();
        assert!(s.sorties.len() >= 4);
        assert!(covers_each_once(&p, &s));
        assert!(s.sorties.iter().all(|x| x.items <= 28));
    }

    #[test]
    fn each_sortie_builds_a_checked_mission_whose_predicted_time_is_the_stage_s() {
        // pairs on opposite sides of the barn, and home's corner
        let pts = [
            (150.0, 110.0),
            (150.0, 190.0),
            (110.0, 150.0),
            (190.0, 150.0),
            (120.0, 120.0),
            (180.0, 180.0),
            (20.0, 60.0),
            (60.0, 20.0),
        ];
        let mut p = field(&pts, true);
        p.vehicle.tank_l = Some(0.5);
        let s = plan_sorties(&p, None, &mut |_, _| {}).unwrap();
        assert!(s.sorties.len() > 1);
        let tm = TimeModel::new(&p.vehicle);
        let mut detoured = 0;
        for x in &s.sorties {
            let built = mission::build(&x.problem, &x.plan, None).unwrap();
            assert_eq!(built.set.mission.len(), x.items, "sortie {}", x.index);
            let pred = predict(&tm, &built.set.mission, &built.enu);
            assert!(
                (pred.total_s - x.predicted_s).abs() < 1e-6,
                "sortie {}: mission {} s, stage {} s",
                x.index,
                pred.total_s,
                x.predicted_s
            );
            detoured += x.plan.legs.iter().filter(|l| l.detoured).count();
        }
        assert!(detoured > 0, "the barn should force detours");
    }

    #[test]
    fn a_point_no_sortie_can_hold_is_named() {
        let mut p = field(&[(50.0, 50.0), (290.0, 290.0)], false);
        p.vehicle.tank_l = Some(1.0);
        p.spray_points[1].dose_l = Some(1.5);
        let e = plan_sorties(&p, None, &mut |_, _| {}).unwrap_err();
        assert!(
            matches!(e, SortieError::DoseOverTank { ref point, .. } if point == "P2"),
            "{e}"
        );
        assert!(e.is_input_error());

        let mut p = field(&[(50.0, 50.0), (290.0, 290.0)], false);
        p.vehicle.endurance_s = Some(150.0);
        let e = plan_sorties(&p, None, &mut |_, _| {}).unwrap_err();
        let msg = e.to_string();
        assert!(
            msg.contains("spray point P2") && msg.contains("endurance_s is 150 s"),
            "{msg}"
        );

        let p = field(&[(50.0, 50.0), (290.0, 290.0)], false);
        let e = plan_sorties(&p, Some(7), &mut |_, _| {}).unwrap_err();
        assert!(
            matches!(
                e,
                SortieError::TooManyItemsAlone {
                    items: 8,
                    limit: 7,
                    ..
                }
            ),
            "{e}"
        );
    }

    #[test]
    fn same_problem_same_sorties() {
        let mut p = field(&grid_points(18), true);
        p.vehicle.tank_l = Some(1.0);
        let a = plan_sorties(&p, None, &mut |_, _| {}).unwrap();
        let b = plan_sorties(&p, None, &mut |_, _| {}).unwrap();
        assert_eq!(a, b);
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(24))]
        #[test]
        fn every_point_is_in_exactly_one_sortie_within_every_limit(
            pts in prop::collection::vec((10.0f64..290.0, 10.0f64..290.0), 1..14),
            tank in 0.3f64..2.0,
            endurance in 200.0f64..600.0,
            items in 9usize..40,
            seed in 0u64..1000,
        ) {
            // keep points apart and off the barn
            let mut kept: Vec<(f64, f64)> = Vec::new();
            for (x, y) in pts {
                let in_barn = (125.0..=175.0).contains(&x) && (125.0..=175.0).contains(&y);
                if !in_barn && kept.iter().all(|&(a, b)| (a - x).hypot(b - y) > 1.0) {
                    kept.push((x, y));
                }
            }
            prop_assume!(!kept.is_empty());
            let mut p = field(&kept, true);
            p.planner.seed = seed;
            p.vehicle.tank_l = Some(tank);
            p.vehicle.endurance_s = Some(endurance);
            match plan_sorties(&p, Some(items), &mut |_, _| {}) {
                Ok(s) => {
                    prop_assert!(covers_each_once(&p, &s));
                    for x in &s.sorties {
                        prop_assert!(x.litres <= tank + 1e-9);
                        prop_assert!(x.predicted_s <= endurance + 1e-6);
                        prop_assert!(x.items <= items);
                        prop_assert!(!x.points.is_empty());
                    }
                }
                Err(e) => prop_assert!(e.is_input_error(), "{}", e),
            }
        }
    }
}
