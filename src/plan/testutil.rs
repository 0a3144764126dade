//! Helpers for tests: build a [`Problem`] without the scenario parser.

use crate::plan::geom::pt;
use crate::scenario::model::{
    Area, Autopilot, Finish, Geodetic, Kinematics, NoSprayZone, Obstacle, PlannerConfig, Problem,
    Pt, Pump, Shape, SprayPoint, Vehicle,
};

/// A problem with spray points `P1..Pn` at `points`, altitude 5 m, margin 2 m,
/// waypoint radius 2 m and the default planner settings.
pub(crate) fn test_problem(
    field: Vec<Pt>,
    home: Pt,
    points: &[(f64, f64)],
    obstacles: Vec<Obstacle>,
) -> Problem {
    Problem {
        name: "test".into(),
        origin: Geodetic {
            lat: 47.0,
            lon: 8.0,
            alt: 400.0,
        },
        field,
        home,
        spray_points: points
            .iter()
            .enumerate()
            .map(|(i, &(x, y))| SprayPoint {
                id: format!("P{}", i + 1),
                at: pt(x, y),
                hover_s: 2.0,
                dose_l: None,
            })
            .collect(),
        obstacles,
        vehicle: Vehicle {
            autopilot: Autopilot::ArduPilot,
            altitude: 5.0,
            speed: 5.0,
            pump: Pump::Sprayer,
            finish: Finish::Rtl,
            waypoint_radius: 2.0,
            point_accept_radius: 0.3,
            max_speed: 10.0,
            tank_l: None,
            flow_lpm: None,
            endurance_s: None,
            turnaround_s: 180.0,
            kinematics: Kinematics::defaults(Autopilot::ArduPilot),
            sprayer: Default::default(),
            flow_curve: None,
        },
        planner: PlannerConfig::default(),
        area: None,
        terrain: Default::default(),
    }
}

/// The planner tests' usual layout: a 100 m square field, home at (5, 5),
/// one spray point P1 at (90, 90), and `obstacles`.
pub(crate) fn square_field_with(obstacles: Vec<Obstacle>) -> Problem {
    test_problem(
        square(0.0, 0.0, 100.0),
        pt(5.0, 5.0),
        &[(90.0, 90.0)],
        obstacles,
    )
}

/// [`square_field_with`] a 20 m square barn at (40..60, 40..60).
pub(crate) fn barn_problem() -> Problem {
    square_field_with(vec![poly(
        "barn",
        &[(40.0, 40.0), (60.0, 40.0), (60.0, 60.0), (40.0, 60.0)],
    )])
}

pub(crate) fn square(x0: f64, y0: f64, s: f64) -> Vec<Pt> {
    vec![
        pt(x0, y0),
        pt(x0 + s, y0),
        pt(x0 + s, y0 + s),
        pt(x0, y0 + s),
    ]
}

/// A 12 m tall polygon obstacle.
pub(crate) fn poly(id: &str, ring: &[(f64, f64)]) -> Obstacle {
    Obstacle {
        id: id.into(),
        shape: Shape::Polygon(ring.iter().map(|&(x, y)| pt(x, y)).collect()),
        height: 12.0,
    }
}

/// A 12 m tall circular obstacle.
pub(crate) fn circle(id: &str, x: f64, y: f64, r: f64) -> Obstacle {
    Obstacle {
        id: id.into(),
        shape: Shape::Circle {
            center: pt(x, y),
            radius: r,
        },
        height: 12.0,
    }
}

/// Home followed by the spray points, and their ids ("home", "P1", ...).
pub(crate) fn points_and_ids(p: &Problem) -> (Vec<Pt>, Vec<String>) {
    let mut pts = vec![p.home];
    let mut ids = vec!["home".to_string()];
    for sp in &p.spray_points {
        pts.push(sp.at);
        ids.push(sp.id.clone());
    }
    (pts, ids)
}

/// A 120 m x 60 m area field (5 m swath, 50 L/ha at 6 L/min, one headland
/// pass) with a 20 m pond, for `autopilot` with its usual pump.
pub(crate) fn area_problem(autopilot: Autopilot) -> Problem {
    let field = vec![pt(0.0, 0.0), pt(120.0, 0.0), pt(120.0, 60.0), pt(0.0, 60.0)];
    let mut p = test_problem(field, pt(3.0, 3.0), &[], vec![]);
    p.vehicle.autopilot = autopilot;
    p.vehicle.pump = match autopilot {
        Autopilot::ArduPilot => Pump::Servo {
            channel: 9,
            on_pwm: 1900,
            off_pwm: 1100,
        },
        Autopilot::Px4 => Pump::Actuator {
            index: 1,
            on_value: 1.0,
            off_value: -1.0,
        },
    };
    p.vehicle.flow_lpm = Some(6.0);
    p.area = Some(Area {
        swath_m: 5.0,
        rate_l_ha: 50.0,
        headland_passes: 1,
        angle_deg: None,
        overlap: 0.0,
        no_spray: vec![NoSprayZone {
            id: "pond".into(),
            ring: vec![
                pt(50.0, 20.0),
                pt(70.0, 20.0),
                pt(70.0, 40.0),
                pt(50.0, 40.0),
            ],
        }],
        spray_speed: 4.0,
        rate_zones: Vec::new(),
    });
    p
}
