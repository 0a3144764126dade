//! Coverage planner: covered area, nothing sprayed where forbidden, clear transits.

use super::*;
use crate::plan::testutil::test_problem;
use crate::scenario::model::{Area, NoSprayZone, Obstacle, Shape};

pub(crate) fn area(swath: f64) -> Area {
    Area {
        swath_m: swath,
        rate_l_ha: 50.0,
        headland_passes: 1,
        angle_deg: None,
        overlap: 0.0,
        no_spray: vec![],
        spray_speed: 4.0,
        rate_zones: Vec::new(),
    }
}

fn field_problem(field: Vec<Pt>, home: Pt, obstacles: Vec<Obstacle>, a: Area) -> Problem {
    let mut p = test_problem(field, home, &[], obstacles);
    p.vehicle.flow_lpm = Some(6.0);
    p.area = Some(a);
    p
}

fn rect(x0: f64, y0: f64, x1: f64, y1: f64) -> Vec<Pt> {
    vec![pt(x0, y0), pt(x1, y0), pt(x1, y1), pt(x0, y1)]
}

/// Every transit is clear of the grown obstacles and inside the field, as flown.
fn assert_transits_clear(p: &Problem, c: &Coverage) {
    let world = World::new(p).unwrap();
    for s in &c.stretches {
        assert!(
            world.flown_path_clear(&s.flown(), p.vehicle.waypoint_radius),
            "stretch {:?} not clear: {:?}",
            s.kind,
            s.flown()
        );
    }
}

#[test]
fn a_rectangle_is_covered_with_nothing_sprayed_outside() {
    let p = field_problem(
        rect(0.0, 0.0, 200.0, 100.0),
        pt(3.0, 3.0),
        vec![],
        area(5.0),
    );
    let c = plan_area(&p).unwrap();
    let f = c.figures;
    assert!((f.sprayable_ha - 2.0).abs() < 1e-6, "{f:?}");
    assert!(f.covered_pct >= 99.0, "{f:?}");
    assert!(f.forbidden_m2 < 0.01, "{f:?}");
    // the swaths run along the long side
    assert!((c.bearing_deg - 90.0).abs() < 1e-9, "{}", c.bearing_deg);
    assert_eq!(c.headland_rings, 1);
    assert_eq!(c.cells, 1);
    assert_transits_clear(&p, &c);
    // the path starts and ends at home, stretches chain up
    let first = c.stretches.first().unwrap().flown()[0];
    let last = *c.stretches.last().unwrap().flown().last().unwrap();
    assert!(geom::dist(first, p.home) < 1e-9 && geom::dist(last, p.home) < 1e-9);
    for w in c.stretches.windows(2) {
        let a = *w[0].flown().last().unwrap();
        let b = w[1].flown()[0];
        assert!(
            geom::dist(a, b) < 1e-9,
            "gap between {:?} and {:?}",
            w[0].kind,
            w[1].kind
        );
    }
    // the turn between two swaths: lead-out, then over to the next swath's
    // lead-in on its own line, `r` before its start, so that the pump ON
    // fires on the strip's line and not on the diagonal of the turn
    let r = lead_m(&p);
    let mut turns = 0;
    for k in 1..c.stretches.len() - 1 {
        let (a, t, b) = (&c.stretches[k - 1], &c.stretches[k], &c.stretches[k + 1]);
        let swath = |s: &Stretch| matches!(s.kind, StretchKind::Swath { .. });
        if swath(a) && swath(b) && !t.spray && t.path.len() == 2 {
            let (s0, s1) = (b.path[0], b.path[b.path.len() - 1]);
            assert!((geom::dist(b.lead_in, s0) - r).abs() < 1e-6, "{b:?}");
            assert!(geom::dist_point_segment(s0, b.lead_in, s1) < 1e-9, "{b:?}");
            assert!(geom::dist(*t.path.last().unwrap(), b.lead_in) < 1e-9);
            turns += 1;
        }
    }
    assert!(turns >= 15, "{turns} swath-to-swath turns");
    // litres: spraying length at 4 m/s and 6 L/min
    assert!((f.litres - f.spray_m / 4.0 * 6.0 / 60.0).abs() < 1e-9);
    // same input, same output
    assert_eq!(plan_area(&p).unwrap(), c);
}

#[test]
fn a_fixed_angle_is_kept() {
    let mut a = area(5.0);
    a.angle_deg = Some(0.0);
    let p = field_problem(rect(0.0, 0.0, 200.0, 100.0), pt(3.0, 3.0), vec![], a);
    let c = plan_area(&p).unwrap();
    assert_eq!(c.bearing_deg, 0.0);
    for s in c
        .stretches
        .iter()
        .filter(|s| matches!(s.kind, StretchKind::Swath { .. }))
    {
        assert!((s.path[0].x - s.path[1].x).abs() < 1e-9, "{:?}", s.path);
    }
    assert!(c.figures.covered_pct >= 99.0);
}

#[test]
fn obstacles_low_sheds_and_no_spray_zones_are_not_sprayed() {
    let barn = Obstacle {
        id: "barn".into(),
        shape: Shape::Polygon(rect(60.0, 40.0, 90.0, 60.0)),
        height: 12.0,
    };
    let shed = Obstacle {
        id: "shed".into(),
        shape: Shape::Polygon(rect(140.0, 20.0, 150.0, 28.0)),
        height: 2.0,
    };
    let mut a = area(5.0);
    a.no_spray = vec![NoSprayZone {
        id: "pond".into(),
        ring: rect(120.0, 60.0, 160.0, 85.0),
    }];
    let p = field_problem(
        rect(0.0, 0.0, 200.0, 100.0),
        pt(3.0, 3.0),
        vec![barn, shed],
        a,
    );
    let c = plan_area(&p).unwrap();
    let f = c.figures;
    let expect = (20_000.0 - 34.0 * 24.0 - 80.0 - 1000.0) / 10_000.0;
    // the grown barn's corners are 32-gon arcs, a little less than 34 x 24
    assert!((f.sprayable_ha - expect).abs() < 0.002, "{f:?} vs {expect}");
    assert!(f.covered_pct >= 99.0, "{f:?}");
    assert!(f.forbidden_m2 < 0.01, "{f:?}");
    // rings round the field, the barn, the shed and the pond
    assert_eq!(c.headland_rings, 4);
    assert!(c.cells > 1);
    assert_transits_clear(&p, &c);
}

#[test]
fn auto_is_no_slower_than_the_bearings_beside_it() {
    // the benchmark's irregular hexagon with two buildings, a low shed and a
    // water buffer (../shared/benchmarks/area/obstacles.json)
    let ring = |v: &[(f64, f64)]| v.iter().map(|&(x, y)| pt(x, y)).collect::<Vec<Pt>>();
    let field = ring(&[
        (275.2, 141.7),
        (223.5, 267.3),
        (81.9, 257.0),
        (6.3, 172.3),
        (86.8, 33.0),
        (222.2, -3.5),
    ]);
    let ob = |id: &str, v: &[(f64, f64)], height: f64| Obstacle {
        id: id.into(),
        shape: Shape::Polygon(ring(v)),
        height,
    };
    let obstacles = vec![
        ob(
            "B1",
            &[(98.6, 144.7), (118.3, 148.2), (113.1, 177.7), (93.4, 174.3)],
            9.0,
        ),
        ob(
            "B2",
            &[
                (182.7, 109.4),
                (197.7, 108.1),
                (199.0, 123.1),
                (184.0, 124.4),
            ],
            14.0,
        ),
        ob(
            "S1",
            &[
                (150.9, 192.2),
                (160.9, 192.2),
                (160.9, 200.2),
                (150.9, 200.2),
            ],
            2.5,
        ),
    ];
    let mut a = area(5.0);
    a.no_spray = vec![NoSprayZone {
        id: "water_buffer".into(),
        ring: ring(&[(6.3, 172.3), (86.8, 33.0), (97.7, 30.1), (11.9, 178.5)]),
    }];
    let p = field_problem(field, pt(245.7, 203.0), obstacles, a);
    let c = plan_area(&p).unwrap();
    for db in REFINE_DEG {
        let mut q = p.clone();
        q.area.as_mut().unwrap().angle_deg = Some((c.bearing_deg + db).rem_euclid(180.0));
        let beside = plan_area(&q).unwrap();
        assert!(
            score_s(&c) <= score_s(&beside) / (1.0 - TIME_TIE) + 1e-6,
            "auto {} ({} s) vs {} ({} s)",
            c.bearing_deg,
            score_s(&c),
            beside.bearing_deg,
            score_s(&beside)
        );
    }
}

#[test]
fn auto_plans_the_main_edge_directions_of_an_l_shaped_field() {
    // the benchmark's L with a pond (../shared/benchmarks/area/lshape.json):
    // the estimate ranks bearings beside its sides above the sides
    // themselves, where it is fastest; the sides are planned too
    let text = r#"{"name": "lshape", "origin": {"lat": 47.397742, "lon": 8.545594, "alt": 488.0},
      "frame": "enu", "home": [4, 4], "obstacles": [],
      "field": {"boundary": [[0, 0], [250, 0], [250, 130], [130, 130], [130, 250], [0, 250]]},
      "vehicle": {"autopilot": "ardupilot", "altitude": 5.0, "speed": 5.0, "flow_lpm": 6.0,
        "pump": {"method": "servo", "channel": 9, "on_pwm": 1900, "off_pwm": 1100}},
      "area": {"swath_m": 5.0, "rate_l_ha": 50.0, "headland_passes": 1, "angle_deg": "auto",
        "no_spray": [{"id": "pond", "polygon": [[50, 62.5], [90, 62.5], [90, 87.5], [50, 87.5]]}]},
      "planner": {"seed": 1, "safety_margin": 2.0}}"#;
    let p = crate::scenario::parse(text, crate::scenario::SourceKind::Json, &Default::default())
        .unwrap();
    let edges = swaths::main_edge_bearings(std::slice::from_ref(&p.field), 2);
    assert_eq!(edges.len(), 2);
    assert!(edges.iter().any(|&e| (e - 90.0).abs() < 1e-9), "{edges:?}");
    assert!(edges.iter().any(|&e| e.abs() < 1e-9), "{edges:?}");
    let c = plan_area(&p).unwrap();
    for b in [0.0, 90.0, 91.0] {
        let mut q = p.clone();
        q.area.as_mut().unwrap().angle_deg = Some(b);
        let fixed = plan_area(&q).unwrap();
        assert!(
            score_s(&c) <= score_s(&fixed) + 1e-6,
            "auto {} ({} s) vs {b} ({} s)",
            c.bearing_deg,
            score_s(&c),
            score_s(&fixed)
        );
    }
}

mod props {
    use super::*;
    use proptest::prelude::*;
    use proptest::test_runner::TestCaseError;

    /// `p` planned: covered >= 99 %, nothing sprayed where forbidden, every
    /// stretch clear as flown, and its mission passing the area checks.
    fn covered_clear_and_checked(p: &Problem) -> Result<Coverage, TestCaseError> {
        let c = plan_area(p).unwrap();
        let f = c.figures;
        prop_assert!(f.covered_pct >= 99.0, "{:?}", f);
        prop_assert!(f.forbidden_m2 < 0.05, "{:?}", f);
        let world = World::new(p).unwrap();
        for s in &c.stretches {
            prop_assert!(
                world.flown_path_clear(&s.flown(), p.vehicle.waypoint_radius),
                "{:?}",
                s
            );
        }
        // every strip is flown in a whole lead before its start and out a
        // whole lead past its end (the pump items may fire that early)
        for s in c.stretches.iter().filter(|s| s.spray) {
            let (a, b) = (s.path[0], s.path[s.path.len() - 1]);
            prop_assert!(
                (geom::dist(s.lead_in, a) - c.lead_m).abs() < 1e-6,
                "{:?}",
                s
            );
            // a straight swath's lead-out may lie farther on its line (where
            // the firmware completes it; the checks keep its strip sprayable)
            let out = geom::dist(b, s.lead_out);
            let straight = s.path.len() == 2 && geom::dist_point_segment(b, a, s.lead_out) < 1e-6;
            prop_assert!(
                (out - c.lead_m).abs() < 1e-6 || (straight && out > c.lead_m),
                "{:?}",
                s
            );
        }
        let built = crate::mission::area::build_area(p, &c, Some(100_000)).unwrap();
        prop_assert!(crate::mission::area::check_area(p, &built, Some(&c)).is_ok());
        Ok(c)
    }

    /// A star-shaped field round the origin (convex or not), radii 150-250 m,
    /// with a hole in the middle: a blocking barn, a no-spray pond or a low
    /// shed (every part of the field stays far more than three swaths wide).
    fn layout() -> impl Strategy<Value = (Vec<Pt>, u8, f64, f64, Option<f64>)> {
        (
            proptest::collection::vec(150.0f64..250.0, 6..11),
            0u8..3,
            10.0f64..35.0,
            4.0f64..8.0,
            prop_oneof![Just(None), (0.0f64..180.0).prop_map(Some)],
        )
            .prop_map(|(radii, hole, size, swath, angle)| {
                let n = radii.len();
                let field = radii
                    .iter()
                    .enumerate()
                    .map(|(i, r)| {
                        let a = i as f64 / n as f64 * std::f64::consts::TAU;
                        pt(r * a.cos(), r * a.sin())
                    })
                    .collect();
                (field, hole, size, swath, angle)
            })
    }

    proptest! {
        #![proptest_config(ProptestConfig { cases: 24, ..ProptestConfig::default() })]
        #[test]
        fn random_fields_are_covered_with_nothing_sprayed_where_forbidden(
            (field, hole, size, swath, angle) in layout()
        ) {
            let home = geom::scale(field[0], 0.9);
            let sq = rect(-size / 2.0, -size / 2.0, size / 2.0, size / 2.0);
            let mut a = area(swath);
            a.angle_deg = angle;
            let mut obstacles = vec![];
            match hole {
                0 => obstacles.push(Obstacle { id: "barn".into(), shape: Shape::Polygon(sq), height: 10.0 }),
                1 => a.no_spray.push(NoSprayZone { id: "pond".into(), ring: sq }),
                _ => obstacles.push(Obstacle { id: "shed".into(), shape: Shape::Polygon(sq), height: 1.0 }),
            }
            let p = field_problem(field, home, obstacles, a);
            covered_clear_and_checked(&p)?;
        }
    }

    /// A rectangle with a notch cut from one corner (L-shaped, non-convex)
    /// or from the middle of one side (U-shaped), turned by `turn` degrees
    /// about the origin, with two holes of any kind (blocking, no-spray,
    /// low) in parts that stay wide. Sizes keep every part of the field
    /// (arms, and the gaps round the holes) at least three swaths wide.
    #[allow(clippy::type_complexity)]
    fn notched() -> impl Strategy<Value = (Vec<Pt>, [u8; 2], [f64; 2], f64, f64, Option<f64>)> {
        (
            (0u8..2, 200.0f64..300.0, 160.0f64..240.0, 0.3f64..0.5),
            (0u8..3, 0u8..3),
            (8.0f64..16.0, 8.0f64..16.0),
            4.0f64..7.0,
            0.0f64..180.0,
            prop_oneof![Just(None), (0.0f64..180.0).prop_map(Some)],
        )
            .prop_map(
                |((shape, w, h, cut), (k0, k1), (s0, s1), swath, turn, angle)| {
                    let (cw, ch) = (w * cut, h * cut);
                    let ring = if shape == 0 {
                        // L: the top-right corner cut out
                        vec![
                            pt(0.0, 0.0),
                            pt(w, 0.0),
                            pt(w, h - ch),
                            pt(w - cw, h - ch),
                            pt(w - cw, h),
                            pt(0.0, h),
                        ]
                    } else {
                        // U: a notch from the middle of the top side
                        let x0 = (w - cw) / 2.0;
                        vec![
                            pt(0.0, 0.0),
                            pt(w, 0.0),
                            pt(w, h),
                            pt(x0 + cw, h),
                            pt(x0 + cw, h - ch),
                            pt(x0, h - ch),
                            pt(x0, h),
                            pt(0.0, h),
                        ]
                    };
                    let r = turn.to_radians();
                    let rot =
                        |p: Pt| pt(p.x * r.cos() - p.y * r.sin(), p.x * r.sin() + p.y * r.cos());
                    let field: Vec<Pt> = ring.into_iter().map(rot).collect();
                    (field, [k0, k1], [s0, s1], swath, turn, angle)
                },
            )
    }

    proptest! {
        #![proptest_config(ProptestConfig { cases: 12, ..ProptestConfig::default() })]
        #[test]
        fn non_convex_fields_with_two_holes_are_covered_with_clear_transits(
            (field, kinds, sizes, swath, turn, angle) in notched()
        ) {
            // the holes sit in the unturned frame's bottom band (a quarter up,
            // at least 30 m from the notch and the bottom side); turn them too
            let r = turn.to_radians();
            let rot = |p: Pt| pt(p.x * r.cos() - p.y * r.sin(), p.x * r.sin() + p.y * r.cos());
            let unturned: Vec<Pt> = field.iter().map(|p| pt(p.x * r.cos() + p.y * r.sin(), -p.x * r.sin() + p.y * r.cos())).collect();
            let w = unturned.iter().map(|p| p.x).fold(0.0f64, f64::max);
            let h = unturned.iter().map(|p| p.y).fold(0.0f64, f64::max);
            let mut a = area(swath);
            a.angle_deg = angle;
            let mut obstacles = vec![];
            for (i, (&kind, &size)) in kinds.iter().zip(&sizes).enumerate() {
                let c = pt(w * (1.0 + i as f64) / 3.0, h * 0.25);
                let sq: Vec<Pt> = rect(c.x - size / 2.0, c.y - size / 2.0, c.x + size / 2.0, c.y + size / 2.0)
                    .into_iter()
                    .map(rot)
                    .collect();
                let id = format!("h{i}");
                match kind {
                    0 => obstacles.push(Obstacle { id, shape: Shape::Polygon(sq), height: 10.0 }),
                    1 => a.no_spray.push(NoSprayZone { id, ring: sq }),
                    _ => obstacles.push(Obstacle { id, shape: Shape::Polygon(sq), height: 1.0 }),
                }
            }
            let home = rot(pt(4.0, 4.0));
            let p = field_problem(field, home, obstacles, a);
            let c = covered_clear_and_checked(&p)?;
            // every stretch joins the next, from home back to home
            prop_assert!(geom::dist(c.stretches[0].flown()[0], p.home) < 1e-9);
            for w2 in c.stretches.windows(2) {
                let (x, y) = (*w2[0].flown().last().unwrap(), w2[1].flown()[0]);
                prop_assert!(geom::dist(x, y) < 1e-9, "gap {:?} -> {:?}", w2[0].kind, w2[1].kind);
            }
        }
    }
}

#[test]
fn a_field_of_whole_swaths_without_a_headland_gets_every_swath() {
    // 60 x 30 m, 6 m swaths along it, no headland: five swaths, the outer
    // two pulled in by the strip's safety allowance rather than dropped
    let mut a = area(6.0);
    a.headland_passes = 0;
    a.angle_deg = Some(90.0);
    let p = field_problem(rect(-5.0, -5.0, 55.0, 25.0), pt(0.0, 0.0), vec![], a);
    let c = plan_area(&p).unwrap();
    let swaths: Vec<f64> = c
        .stretches
        .iter()
        .filter(|s| matches!(s.kind, StretchKind::Swath { .. }))
        .map(|s| s.path[0].y)
        .collect();
    assert_eq!(swaths.len(), 5, "{swaths:?}");
    let (lo, hi) = swaths
        .iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(l, h), &y| {
            (l.min(y), h.max(y))
        });
    // a strip half a swath (3 m) plus SAFETY_M from the border
    assert!((lo - (-5.0 + 3.0 + SAFETY_M)).abs() < 0.01, "{swaths:?}");
    assert!((hi - (25.0 - 3.0 - SAFETY_M)).abs() < 0.01, "{swaths:?}");
    assert!(c.figures.forbidden_m2 < 0.01, "{:?}", c.figures);
    // only the swath ends (each r + w/2 + SAFETY_M short of the border) and
    // the two 0.15 m bands along it are left
    assert!(c.figures.covered_pct > 80.0, "{:?}", c.figures);
}
