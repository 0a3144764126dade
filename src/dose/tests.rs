use super::*;
use crate::geom::pt;
use crate::plan::world::World;
use crate::scenario::model::{Area, Problem};

/// A 40 × 20 m field, nothing forbidden, 4 m swaths at 40 L/ha.
fn field() -> Problem {
    let mut p = crate::plan::testutil::barn_problem();
    p.field = vec![pt(0.0, 0.0), pt(40.0, 0.0), pt(40.0, 20.0), pt(0.0, 20.0)];
    p.obstacles.clear();
    p.spray_points.clear();
    p.home = pt(1.0, 1.0);
    p.area = Some(Area {
        swath_m: 4.0,
        rate_l_ha: 40.0,
        headland_passes: 0,
        angle_deg: None,
        overlap: 0.0,
        no_spray: Vec::new(),
        spray_speed: 2.5,
        rate_zones: Vec::new(),
    });
    p
}

fn region(p: &Problem) -> Region {
    Region::new(p, &World::new(p).unwrap())
}

/// A straight run from `a` to `b` at `speed`, sampled every 0.1 s, pump at `level`.
fn run(a: Pt, b: Pt, speed: f64, level: f64, t0: f64) -> Vec<Sample> {
    let n = (geom::dist(a, b) / speed / 0.1).round() as usize;
    (0..=n)
        .map(|k| Sample {
            t: t0 + k as f64 * 0.1,
            at: geom::lerp(a, b, k as f64 / n as f64),
            level: if k < n { level } else { 0.0 },
        })
        .collect()
}

#[test]
fn a_constant_flow_at_the_spraying_speed_lays_the_planned_rate() {
    let p = field();
    let r = region(&p);
    // 4 L/min over 4 m at 2.5 m/s: 66.7 mL/s over 10 m²/s = 66.7 L/ha
    let rate = 4.0 / 60.0 / (4.0 * 2.5) * 10_000.0;
    let track = run(pt(0.0, 10.0), pt(40.0, 10.0), 2.5, 1.0, 0.0);
    let m = lay(&track, &r, 4.0, 4.0, rate);
    let f = m.figures();
    // the strip is 4 of the field's 20 m: a fifth dosed right, the rest not
    assert!((f.within_10pct_share - 0.2).abs() < 0.01, "{f:?}");
    assert!((f.none_share - 0.8).abs() < 0.01, "{f:?}");
    assert_eq!(f.over_1_5x_share, 0.0);
    assert!((f.ratio_p5_p50_p95[1] - 1.0).abs() < 1e-6, "{f:?}");
    // the litres laid are the pump's
    let laid: f64 = m.l_m2.iter().sum::<f64>() * CELL_M * CELL_M;
    let pumped = track_figures(&track, 4.0, 2.5).litres;
    assert!((laid - pumped).abs() < 0.02 * pumped, "{laid} vs {pumped}");
}

#[test]
fn half_the_speed_doubles_the_dose_and_a_sprayer_halves_the_flow_with_it() {
    let p = field();
    let r = region(&p);
    let rate = 4.0 / 60.0 / (4.0 * 2.5) * 10_000.0;
    let slow = run(pt(0.0, 10.0), pt(40.0, 10.0), 1.25, 1.0, 0.0);
    let f = lay(&slow, &r, 4.0, 4.0, rate).figures();
    assert!((f.over_1_5x_share - 0.2).abs() < 0.01, "{f:?}");
    assert!((f.ratio_p5_p50_p95[1] - 2.0).abs() < 1e-6, "{f:?}");
    let scaled = run(pt(0.0, 10.0), pt(40.0, 10.0), 1.25, 0.5, 0.0);
    let f = lay(&scaled, &r, 4.0, 4.0, rate).figures();
    assert!((f.within_10pct_share - 0.2).abs() < 0.01, "{f:?}");
}

#[test]
fn spray_beyond_the_field_is_forbidden_and_a_pump_off_lays_nothing() {
    let p = field();
    let r = region(&p);
    // along the border: half the strip outside
    let edge = run(pt(0.0, 0.0), pt(40.0, 0.0), 2.5, 1.0, 0.0);
    let f = lay(&edge, &r, 4.0, 4.0, 66.7).figures();
    assert!((f.forbidden_m2 - 80.0).abs() < 2.0, "{f:?}");
    let off = run(pt(0.0, 10.0), pt(40.0, 10.0), 2.5, 0.0, 0.0);
    let f = lay(&off, &r, 4.0, 4.0, 66.7).figures();
    assert_eq!(f.none_share, 1.0);
    assert_eq!(f.forbidden_m2, 0.0);
}

#[test]
fn the_dose_svg_draws_every_class_it_counts() {
    let p = field();
    let r = region(&p);
    let rate = 4.0 / 60.0 / (4.0 * 2.5) * 10_000.0;
    let mut track = run(pt(0.0, 6.0), pt(40.0, 6.0), 2.5, 1.0, 0.0);
    track.extend(run(pt(0.0, 14.0), pt(40.0, 14.0), 1.0, 1.0, 100.0));
    let m = lay(&track, &r, 4.0, 4.0, rate);
    let f = m.figures();
    let svg = crate::formats::dose_svg::dose_svg(&p, &m, &f);
    assert!(svg.starts_with("<svg") && svg.trim_end().ends_with("</svg>"));
    // right (green), over 1.5× (red) and unsprayed (grey) ground all drawn
    for fill in ["#31a354", "#de2d26", "#d9d9d9"] {
        assert!(svg.contains(&format!("fill=\"{fill}\"/>")), "{fill}");
    }
    assert!(svg.contains(&f.line()));
}

#[test]
fn the_flown_track_takes_the_time_models_time_and_passes_every_waypoint() {
    use crate::mission::item::cmd;
    use crate::scenario::model::Autopilot;
    use crate::sortie::time::{flown, predict, TimeModel};
    for ap in [Autopilot::ArduPilot, Autopilot::Px4] {
        let p = crate::plan::testutil::area_problem(ap);
        let cov = crate::coverage::plan_area(&p).unwrap();
        let built = crate::mission::area::build_area(&p, &cov, Some(5000)).unwrap();
        let items = &built.set.mission;
        let m = TimeModel::new(&p.vehicle);
        let f = flown(&m, items, &built.enu);
        let pred = predict(&m, items, &built.enu);
        let rtl = items
            .iter()
            .position(|i| i.command == cmd::NAV_RETURN_TO_LAUNCH || i.command == cmd::NAV_LAND)
            .unwrap();
        let t = pred.items[rtl].started_s;
        assert!((f.end_s - t).abs() < 1e-6 * t, "{ap:?}: {} vs {t}", f.end_s);
        // the track ends where the last waypoint is, at rest
        let (end, v) = f.at(f.end_s);
        let last = built.enu[..rtl].iter().rev().flatten().next().unwrap();
        assert!(
            geom::dist(end, *last) < 1e-6 && v < 1e-9,
            "{ap:?}: {end:?} {v}"
        );
        // each waypoint is passed within the waypoint radius
        let samples = f.samples(0.05);
        for l in &f.legs {
            let near = samples
                .iter()
                .map(|s| geom::dist(s.1, l.to))
                .fold(f64::INFINITY, f64::min);
            assert!(
                near <= p.vehicle.waypoint_radius + 1e-6,
                "{ap:?}: seq {} {near}",
                l.seq
            );
        }
    }
}

#[test]
fn mask_is_contains() {
    use geo::{LineString, Polygon};
    let ring = |pts: &[(f64, f64)]| LineString::from(pts.to_vec());
    // a field with a notch, a hole with vertices and edges on cell centres,
    // a second polygon inside the hole, and a slanted sliver
    let mp = MultiPolygon::new(vec![
        Polygon::new(
            ring(&[
                (0.0, 0.0),
                (30.0, 0.0),
                (30.0, 20.0),
                (17.3, 20.0),
                (15.0, 9.625),
                (12.1, 20.0),
                (0.0, 20.0),
            ]),
            vec![ring(&[
                (2.125, 2.125),
                (8.125, 2.125),
                (8.125, 8.125),
                (2.125, 8.125),
            ])],
        ),
        Polygon::new(ring(&[(4.0, 4.0), (6.0, 4.3), (5.0, 6.0)]), vec![]),
        Polygon::new(
            ring(&[(20.0, 3.0), (28.0, 3.0000001), (28.0, 3.3), (20.0, 3.0)]),
            vec![],
        ),
    ]);
    let (x0, y0, cell) = (-1.875, -1.875, 0.25);
    let (nx, ny) = (140, 100);
    let m = mask(&mp, x0, y0, cell, nx, ny);
    let mut inside = 0;
    for iy in 0..ny {
        for ix in 0..nx {
            let p = Point::new(x0 + ix as f64 * cell, y0 + iy as f64 * cell);
            assert_eq!(
                m[iy * nx + ix],
                mp.contains(&p),
                "cell ({ix}, {iy}) at {p:?}"
            );
            inside += usize::from(m[iy * nx + ix]);
        }
    }
    // the field less its hole and notch, the islands: thousands of cells in
    assert!(inside > 8000, "{inside}");
}
