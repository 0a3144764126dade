//! The planning pipeline: a validated [`Problem`] to a checked [`Plan`].
//!
//! - [`Mode::Full`] (default): the world (grown obstacles, field wall) ->
//!   the shortest clear leg between every pair of stops
//!   ([`legs::all_pairs`], the configured leg planner) -> the memetic PSO
//!   order on those real leg costs -> the legs of that order from the table.
//! - [`Mode::Paper`]: the paper as written: the improved PSO (no local
//!   search) on straight-line distances, then every leg of that order whose
//!   straight segment is blocked is repaired by grid A*
//!   ([`legs::repair_leg`], the grid planner whatever `leg_planner` says).
//!
//! Then, with `smooth`, each detoured leg is replaced by its spline when
//! [`smooth::smooth_path`] keeps clearance. The result is checked: every
//! leg is clear ([`World::path_clear`]) and every spray point is visited
//! exactly once; a failure is [`PlanError::Internal`] (a bug, not input).
//!
//! `convergence` is the best route length per PSO iteration on the costs
//! the swarm saw (leg costs in full mode, straight lines in paper mode);
//! `fitness` is eqs. 1-5 over the final trajectory at spray altitude
//! (see [`fitness`]).
//!
//! Pure: no clock, no I/O; the same problem gives the same plan.

use super::error::PlanError;
use super::fitness::{self, SAMPLE_STEP_M};
use super::geom::path_length;
use super::legs::{self, LegTable};
use super::order::{self, Costs, DenseCosts};
use super::smooth;
use super::types::{Leg, Plan, Stop};
use super::world::World;
use crate::scenario::model::{LegPlannerKind, Mode, Problem, Pt};

impl Costs for LegTable {
    fn n(&self) -> usize {
        LegTable::n(self)
    }
    fn cost(&self, i: usize, j: usize) -> f64 {
        LegTable::cost(self, i, j)
    }
}

/// Node `k` of the optimiser (0 = home, k = spray point k - 1) as a stop.
fn stop(node: usize) -> Stop {
    if node == 0 {
        Stop::Home
    } else {
        Stop::Spray(node - 1)
    }
}

/// Plans the closed route from home through every spray point. See the
/// module docs. `progress(done, total)` follows the PSO iterations.
pub fn plan(problem: &Problem, progress: &mut dyn FnMut(usize, usize)) -> Result<Plan, PlanError> {
    let cfg = &problem.planner;
    let world = World::new(problem)?;
    let radius = problem.vehicle.waypoint_radius;
    let (points, ids) = stops(problem);

    let (result, mut legs) = match cfg.mode {
        Mode::Full => {
            let table = legs::all_pairs(&world, &points, &ids, cfg, radius)?;
            let result = order::optimise(&table, cfg, true, progress);
            let legs = table_legs(&table, &result.order);
            (result, legs)
        }
        Mode::Paper => {
            let xy: Vec<[f64; 2]> = points.iter().map(|p| [p.x, p.y]).collect();
            let straight = DenseCosts::euclidean(&xy);
            let result = order::optimise(&straight, cfg, false, progress);
            let mut grid_cfg = cfg.clone();
            grid_cfg.leg_planner = LegPlannerKind::Grid;
            let mut legs = Vec::with_capacity(result.order.len() + 1);
            for w in route_nodes(&result.order).windows(2) {
                let (a, b) = (points[w[0]], points[w[1]]);
                let clear = world.segment_clear(a, b);
                let path = if clear {
                    vec![a, b]
                } else {
                    legs::repair_leg(&world, a, b, &grid_cfg, radius).ok_or_else(|| {
                        // Name the spray point of the leg (home is always reachable
                        // when any point is).
                        let far = if w[1] == 0 { w[0] } else { w[1] };
                        PlanError::Unreachable {
                            item: ids.get(far).cloned().unwrap_or_default(),
                        }
                    })?
                };
                legs.push(Leg {
                    from: stop(w[0]),
                    to: stop(w[1]),
                    length_m: path_length(&path),
                    detoured: !clear,
                    path,
                });
            }
            (result, legs)
        }
    };

    if cfg.smooth {
        for leg in legs.iter_mut().filter(|l| l.detoured) {
            if let Some(p) = smooth::smooth_path(&world, &leg.path) {
                leg.length_m = path_length(&p);
                leg.path = p;
            }
        }
    }

    let order: Vec<usize> = result.order.iter().map(|&k| k - 1).collect();
    check(&world, problem.spray_points.len(), &order, &legs)?;
    Ok(finish(problem, &world, order, legs, result.convergence))
}

/// Home and the spray points as the optimiser's nodes (0 = home, k = spray
/// point k - 1), with their ids.
fn stops(problem: &Problem) -> (Vec<Pt>, Vec<String>) {
    let points: Vec<Pt> = std::iter::once(problem.home)
        .chain(problem.spray_points.iter().map(|s| s.at))
        .collect();
    let ids: Vec<String> = std::iter::once("home".to_string())
        .chain(problem.spray_points.iter().map(|s| s.id.clone()))
        .collect();
    (points, ids)
}

/// The legs home -> `nodes` -> home from the table.
fn table_legs(table: &LegTable, nodes: &[usize]) -> Vec<Leg> {
    route_nodes(nodes)
        .windows(2)
        .map(|w| {
            let path = table.path(w[0], w[1]);
            Leg {
                from: stop(w[0]),
                to: stop(w[1]),
                length_m: path_length(&path),
                detoured: table.detoured(w[0], w[1]),
                path,
            }
        })
        .collect()
}

/// The world and the exact leg table of `problem` (node 0 = home, node k =
/// spray point k - 1), on the configured leg planner: what the sortie
/// stage plans on, whatever the mode.
pub fn world_and_legs(problem: &Problem) -> Result<(World, LegTable), PlanError> {
    let world = World::new(problem)?;
    let (points, ids) = stops(problem);
    let table = legs::all_pairs(
        &world,
        &points,
        &ids,
        &problem.planner,
        problem.vehicle.waypoint_radius,
    )?;
    Ok((world, table))
}

/// A closed route home -> `order` (spray point indices, each at most once,
/// a subset for one sortie) -> home on the table's legs, checked, with its
/// fitness.
pub fn plan_from_table(
    problem: &Problem,
    world: &World,
    table: &LegTable,
    order: &[usize],
    convergence: Vec<f64>,
) -> Result<Plan, PlanError> {
    let nodes: Vec<usize> = order.iter().map(|&i| i + 1).collect();
    let legs = table_legs(table, &nodes);
    check_subset(world, problem.spray_points.len(), order, &legs)?;
    Ok(finish(problem, world, order.to_vec(), legs, convergence))
}

/// The plan with its length and fitness.
fn finish(
    problem: &Problem,
    world: &World,
    order: Vec<usize>,
    legs: Vec<Leg>,
    convergence: Vec<f64>,
) -> Plan {
    let cfg = &problem.planner;
    let mut plan = Plan {
        order,
        length_m: legs.iter().map(|l| l.length_m).sum(),
        legs,
        fitness: fitness::fitness(&[], &[], cfg.phi),
        convergence,
        grown: world.grown().to_vec(),
        overflown: world.overflown().to_vec(),
    };
    let nodes = fitness::sample_route(&plan.route(), problem.vehicle.altitude, SAMPLE_STEP_M);
    plan.fitness = fitness::fitness(&nodes, &problem.obstacles, cfg.phi);
    plan
}

/// Home, the order, home.
fn route_nodes(order: &[usize]) -> Vec<usize> {
    std::iter::once(0)
        .chain(order.iter().copied())
        .chain(std::iter::once(0))
        .collect()
}

/// The invariants every returned plan satisfies.
fn check(world: &World, count: usize, order: &[usize], legs: &[Leg]) -> Result<(), PlanError> {
    check_subset(world, count, order, legs)?;
    if order.len() != count {
        return Err(PlanError::Internal(format!(
            "{} of {count} spray points are visited",
            order.len()
        )));
    }
    Ok(())
}

/// [`check`] for a route over some of the points (a sortie): each at most once.
fn check_subset(
    world: &World,
    count: usize,
    order: &[usize],
    legs: &[Leg],
) -> Result<(), PlanError> {
    let mut seen = vec![false; count];
    for &i in order {
        match seen.get_mut(i) {
            Some(s) if !*s => *s = true,
            _ => {
                return Err(PlanError::Internal(format!(
                    "spray point index {i} visited twice or out of range"
                )))
            }
        }
    }
    if legs.len() != order.len() + 1 {
        return Err(PlanError::Internal(format!(
            "{} legs for {} spray points",
            legs.len(),
            order.len()
        )));
    }
    for (k, leg) in legs.iter().enumerate() {
        if leg.path.len() < 2 || !world.path_clear(&leg.path) {
            return Err(PlanError::Internal(format!(
                "leg {k} ({:?} to {:?}) is not clear of the obstacles and the field wall",
                leg.from, leg.to
            )));
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::plan::geom::{dist, pt};
    use crate::plan::testutil::{circle, poly, square, test_problem};
    use crate::scenario::model::{Obstacle, PlannerConfig, Shape};
    use proptest::prelude::*;

    fn open_field(points: &[(f64, f64)]) -> Problem {
        test_problem(square(0.0, 0.0, 700.0), pt(5.0, 5.0), points, vec![])
    }

    fn visits_each_once(plan: &Plan, count: usize) -> bool {
        let mut sorted = plan.order.clone();
        sorted.sort_unstable();
        sorted == (0..count).collect::<Vec<_>>()
    }

    fn legs_are_continuous(plan: &Plan, problem: &Problem) -> bool {
        let at = |s: Stop| match s {
            Stop::Home => Some(problem.home),
            Stop::Spray(i) => problem.spray_points.get(i).map(|p| p.at),
        };
        plan.legs.windows(2).all(|w| w[0].to == w[1].from)
            && plan.legs.first().map(|l| l.from) == Some(Stop::Home)
            && plan.legs.last().map(|l| l.to) == Some(Stop::Home)
            && plan.legs.iter().all(|l| {
                l.path.first().copied() == at(l.from) && l.path.last().copied() == at(l.to)
            })
    }

    #[test]
    fn open_field_square_is_flown_around_its_edge() {
        let problem = open_field(&[(605.0, 5.0), (605.0, 605.0), (5.0, 605.0)]);
        let plan = plan(&problem, &mut |_, _| {}).expect("plans");
        assert!((plan.length_m - 2400.0).abs() < 1e-6);
        assert!(plan.legs.iter().all(|l| !l.detoured && l.path.len() == 2));
        assert!((plan.fitness.f_l - 2400.0).abs() < 1e-6);
        assert_eq!((plan.fitness.f_c, plan.fitness.f_h), (0.0, 0.0));
        assert_eq!(plan.convergence.len(), problem.planner.iterations + 1);
    }

    #[test]
    fn a_barn_between_two_points_is_detoured_in_both_modes() {
        let mut problem = test_problem(
            square(0.0, 0.0, 700.0),
            pt(5.0, 5.0),
            &[(100.0, 300.0), (500.0, 300.0)],
            vec![poly(
                "barn",
                &[
                    (250.0, 200.0),
                    (350.0, 200.0),
                    (350.0, 400.0),
                    (250.0, 400.0),
                ],
            )],
        );
        for mode in [Mode::Full, Mode::Paper] {
            problem.planner.mode = mode;
            let plan = plan(&problem, &mut |_, _| {}).expect("plans");
            assert!(visits_each_once(&plan, 2));
            assert!(legs_are_continuous(&plan, &problem));
            let detour = plan
                .legs
                .iter()
                .find(|l| l.detoured)
                .expect("the leg between the points goes around the barn");
            assert!(detour.length_m > 400.0);
            assert_eq!(plan.fitness.f_c, 0.0, "{mode:?}");
            assert_eq!(plan.grown.len(), 1);
        }
    }

    #[test]
    fn full_mode_is_no_longer_than_paper_mode_around_obstacles() {
        let mut problem = test_problem(
            square(0.0, 0.0, 700.0),
            pt(5.0, 5.0),
            &[
                (100.0, 300.0),
                (500.0, 300.0),
                (300.0, 600.0),
                (300.0, 50.0),
                (650.0, 650.0),
                (60.0, 650.0),
            ],
            vec![
                poly(
                    "barn",
                    &[
                        (250.0, 200.0),
                        (350.0, 200.0),
                        (350.0, 400.0),
                        (250.0, 400.0),
                    ],
                ),
                circle("silo", 450.0, 500.0, 40.0),
            ],
        );
        let full = plan(&problem, &mut |_, _| {}).expect("full");
        problem.planner.mode = Mode::Paper;
        let paper = plan(&problem, &mut |_, _| {}).expect("paper");
        assert!(full.length_m <= paper.length_m + 1e-6);
    }

    #[test]
    fn low_obstacles_are_overflown_and_reported() {
        let shed = Obstacle {
            id: "shed".into(),
            shape: Shape::Circle {
                center: pt(300.0, 300.0),
                radius: 30.0,
            },
            height: 3.0,
        };
        let problem = test_problem(
            square(0.0, 0.0, 700.0),
            pt(5.0, 5.0),
            &[(200.0, 300.0), (400.0, 300.0)],
            vec![shed],
        );
        let plan = plan(&problem, &mut |_, _| {}).expect("plans");
        assert_eq!(plan.overflown, vec!["shed".to_string()]);
        assert!(plan.grown.is_empty());
        assert!(plan.legs.iter().all(|l| !l.detoured));
        assert_eq!(plan.fitness.f_c, 0.0, "3 m shed under a 5 m flight");
    }

    #[test]
    fn a_walled_in_point_is_reported_unreachable_in_both_modes() {
        // A ring of four walls around P2, gaps smaller than the margin.
        let walls = vec![
            poly(
                "n",
                &[
                    (380.0, 420.0),
                    (420.0, 420.0),
                    (420.0, 430.0),
                    (380.0, 430.0),
                ],
            ),
            poly(
                "s",
                &[
                    (380.0, 370.0),
                    (420.0, 370.0),
                    (420.0, 380.0),
                    (380.0, 380.0),
                ],
            ),
            poly(
                "w",
                &[
                    (370.0, 370.0),
                    (380.0, 370.0),
                    (380.0, 430.0),
                    (370.0, 430.0),
                ],
            ),
            poly(
                "e",
                &[
                    (420.0, 370.0),
                    (430.0, 370.0),
                    (430.0, 430.0),
                    (420.0, 430.0),
                ],
            ),
        ];
        let mut problem = test_problem(
            square(0.0, 0.0, 700.0),
            pt(5.0, 5.0),
            &[(100.0, 100.0), (400.0, 400.0)],
            walls,
        );
        for mode in [Mode::Full, Mode::Paper] {
            problem.planner.mode = mode;
            match plan(&problem, &mut |_, _| {}) {
                Err(PlanError::Unreachable { item }) => assert_eq!(item, "P2", "{mode:?}"),
                other => panic!("{mode:?}: expected unreachable P2, got {other:?}"),
            }
        }
    }

    #[test]
    fn smoothing_keeps_the_route_clear_and_the_same_order() {
        let mut problem = test_problem(
            square(0.0, 0.0, 700.0),
            pt(5.0, 5.0),
            &[(100.0, 300.0), (500.0, 300.0)],
            vec![circle("silo", 300.0, 300.0, 60.0)],
        );
        let sharp = plan(&problem, &mut |_, _| {}).expect("plans");
        problem.planner.smooth = true;
        let smooth = plan(&problem, &mut |_, _| {}).expect("plans");
        assert_eq!(sharp.order, smooth.order);
        assert_eq!(smooth.fitness.f_c, 0.0);
        assert!(smooth.length_m > 0.0);
        assert!(legs_are_continuous(&smooth, &problem));
    }

    #[test]
    fn the_same_problem_gives_the_same_plan() {
        let pts: Vec<(f64, f64)> = (0..25)
            .map(|i| {
                (
                    ((i * 97) % 680) as f64 + 10.0,
                    ((i * 61) % 680) as f64 + 10.0,
                )
            })
            .collect();
        let mut problem = open_field(&pts);
        problem.obstacles = vec![circle("silo", 350.0, 350.0, 30.0)];
        for mode in [Mode::Full, Mode::Paper] {
            problem.planner.mode = mode;
            let a = plan(&problem, &mut |_, _| {}).expect("plans");
            let b = plan(&problem, &mut |_, _| {}).expect("plans");
            assert_eq!(a, b);
        }
    }

    #[test]
    fn length_is_the_sum_of_the_flown_legs() {
        let problem = open_field(&[(100.0, 100.0), (300.0, 50.0), (200.0, 400.0)]);
        let plan = plan(&problem, &mut |_, _| {}).expect("plans");
        let route = plan.route();
        let flown: f64 = route.windows(2).map(|w| dist(w[0], w[1])).sum();
        assert!((flown - plan.length_m).abs() < 1e-9);
        assert_eq!(route.first(), Some(&problem.home));
        assert_eq!(route.last(), Some(&problem.home));
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(24))]
        #[test]
        fn every_point_is_visited_once_and_no_leg_enters_an_obstacle(
            pts in proptest::collection::vec((20.0f64..680.0, 20.0f64..680.0), 1..12),
            silo in (150.0f64..550.0, 150.0f64..550.0, 5.0f64..40.0),
            paper in proptest::bool::ANY,
            seed in 0u64..100,
        ) {
            let obstacles = vec![circle("silo", silo.0, silo.1, silo.2)];
            let mut problem = test_problem(square(0.0, 0.0, 700.0), pt(5.0, 5.0), &pts, obstacles);
            problem.planner = PlannerConfig {
                seed,
                iterations: 20,
                particles: 10,
                mode: if paper { Mode::Paper } else { Mode::Full },
                ..PlannerConfig::default()
            };
            let world = World::new(&problem);
            // Points generated inside the grown silo are rejected as input.
            prop_assume!(world.is_ok());
            let plan = plan(&problem, &mut |_, _| {}).expect("plans");
            prop_assert!(visits_each_once(&plan, pts.len()));
            prop_assert!(legs_are_continuous(&plan, &problem));
            let world = World::new(&problem).expect("world");
            prop_assert!(plan.legs.iter().all(|l| world.path_clear(&l.path)));
            prop_assert_eq!(plan.fitness.f_c, 0.0);
        }
    }
}
