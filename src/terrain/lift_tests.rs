//! The terrain stage on random smooth DEMs: an independent dense 3D walk of
//! the lifted missions, and the refusals.

use super::lift::{check_problem, lift, AltFrame, Settings, TerrainFollow, GLOBAL_TERRAIN_ALT};
use super::{Crs, Dem, GridLayout, TerrainError};
use crate::geodesy::LocalFrame;
use crate::geom::{dist, lerp};
use crate::mission::pump::{PumpEffect, PumpModel};
use crate::mission::{build, cmd, frame, BuiltMission};
use crate::plan::testutil::test_problem;
use crate::scenario::model::{Autopilot, Finish, Problem, Pt};
use proptest::prelude::*;

/// A smooth DEM around the test problems' origin (47 N 8 E): bumps of
/// `amp` metres with wavelengths of 120-400 m, on a 2 m-ish grid over
/// -100..400 m both ways; the ground at the origin is `base`.
fn smooth_dem(base: f64, bumps: &[(f64, f64, f64, f64)]) -> Dem {
    let step_lat = 2.0 / 111_180.0;
    let step_lon = 2.0 / 75_840.0;
    let (w, h) = (250usize, 250usize);
    let lat_top = 47.0 + 400.0 / 111_180.0;
    let lon_west = 8.0 - 100.0 / 75_840.0;
    let f = LocalFrame::new(crate::scenario::model::Geodetic {
        lat: 47.0,
        lon: 8.0,
        alt: base,
    });
    let ground = |x: f64, y: f64| {
        base + bumps
            .iter()
            .map(|&(a, kx, ky, ph)| a * ((x * kx + ph).sin() * (y * ky).cos() - ph.sin()))
            .sum::<f64>()
    };
    let mut values = Vec::with_capacity(w * h);
    for r in 0..h {
        for c in 0..w {
            let lat = lat_top - r as f64 * step_lat;
            let lon = lon_west + c as f64 * step_lon;
            let p = f.latlon_to_pt(lat, lon);
            values.push(ground(p.x, p.y) as f32);
        }
    }
    Dem::from_grid(
        "smooth.tif",
        GridLayout {
            crs: Crs::Geographic,
            width: w,
            height: h,
            x0: lon_west,
            y0: lat_top,
            dx: step_lon,
            dy: -step_lat,
        },
        values,
    )
    .unwrap()
}

fn problem(points: &[(f64, f64)], autopilot: Autopilot, finish: Finish) -> Problem {
    let mut p = test_problem(
        crate::plan::testutil::square(0.0, 0.0, 300.0),
        crate::geom::pt(10.0, 10.0),
        points,
        vec![],
    );
    p.vehicle.autopilot = autopilot;
    p.vehicle.finish = finish;
    p.vehicle.kinematics = crate::scenario::model::Kinematics::defaults(autopilot);
    if autopilot == Autopilot::Px4 {
        p.vehicle.pump = crate::scenario::model::Pump::Actuator {
            index: 1,
            on_value: 1.0,
            off_value: -1.0,
        };
    }
    p.planner.iterations = 20;
    p.planner.particles = 10;
    p
}

fn settings(frame: AltFrame) -> Settings {
    Settings {
        frame,
        tolerance: 0.3,
        item_limit: 700,
        follow: TerrainFollow::Rangefinder,
        spacing: 100,
    }
}

fn built(p: &Problem) -> BuiltMission {
    let plan = crate::plan::pipeline::plan(p, &mut |_, _| {}).unwrap();
    build(p, &plan, None).unwrap()
}

/// Walks every leg between navigation items every 0.1 m: (worst height
/// below `altitude` anywhere, worst offset while spraying).
fn dense_walk(p: &Problem, m: &BuiltMission, dem: &Dem) -> (f64, f64) {
    let f = LocalFrame::new(p.origin);
    let ground = |q: Pt| {
        let (lat, lon) = f.pt_to_latlon(q);
        dem.elevation(lat, lon).unwrap()
    };
    let pump = PumpModel::Known(p.vehicle.pump.clone());
    let alt = p.vehicle.altitude;
    let (mut low, mut off) = (0.0f64, 0.0f64);
    let mut last: Option<(Pt, f64)> = None;
    let mut on = false;
    for (i, it) in m.set.mission.iter().enumerate().skip(1) {
        match it.command {
            cmd::NAV_TAKEOFF | cmd::NAV_WAYPOINT | cmd::NAV_LOITER_TIME => {
                assert_eq!(it.frame, frame::GLOBAL, "item {i}");
                let at = m.enu[i].unwrap();
                let z = f64::from(it.z);
                if let Some((a, za)) = last {
                    let n = (dist(a, at) / 0.1).ceil().max(1.0) as usize;
                    for k in 0..=n {
                        let t = k as f64 / n as f64;
                        let above = za + (z - za) * t - ground(lerp(a, at, t));
                        low = low.max(alt - above);
                        if on {
                            off = off.max((above - alt).abs());
                        }
                    }
                }
                if it.command == cmd::NAV_LOITER_TIME {
                    // every dwell at the spray height over its ground
                    assert!((z - ground(at) - alt).abs() < 0.01, "item {i}");
                }
                last = Some((at, z));
            }
            cmd::NAV_LAND | cmd::NAV_RETURN_TO_LAUNCH => break,
            _ => match pump.effect(it) {
                PumpEffect::On => on = true,
                PumpEffect::Off => on = false,
                _ => {}
            },
        }
    }
    (low, off)
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 8, ..ProptestConfig::default() })]
    #[test]
    fn lifted_spot_missions_hold_the_height_over_random_smooth_ground(
        seed_pts in proptest::collection::vec((20.0f64..280.0, 20.0f64..280.0), 3..7),
        bumps in proptest::collection::vec(
            (1.0f64..8.0, 0.015f64..0.05, 0.015f64..0.05, 0.0f64..3.0), 1..4),
        px4 in any::<bool>(),
    ) {
        let autopilot = if px4 { Autopilot::Px4 } else { Autopilot::ArduPilot };
        let p = problem(&seed_pts, autopilot, Finish::Land);
        let dem = smooth_dem(p.origin.alt, &bumps);
        let s = settings(AltFrame::Amsl);
        check_problem(&p, &dem, &s).unwrap();
        let m = lift(&p, &built(&p), &dem, &s).unwrap();
        let (low, off) = dense_walk(&p, &m, &dem);
        prop_assert!(low <= 0.3 + 1e-6, "flies {low:.3} m under the spray height");
        prop_assert!(off <= 0.3 + 1e-6, "sprays {off:.3} m off the spray height");
        // the sortie lands at home, its ground height
        let land = m.set.mission.last().unwrap();
        prop_assert_eq!(land.command, cmd::NAV_LAND);
    }
}

#[test]
fn a_flat_dem_adds_no_interstitials_and_keeps_the_flat_heights() {
    let p = problem(
        &[(100.0, 100.0), (200.0, 150.0)],
        Autopilot::ArduPilot,
        Finish::Land,
    );
    let dem = smooth_dem(p.origin.alt, &[]);
    let flat = built(&p);
    let m = lift(&p, &flat, &dem, &settings(AltFrame::Amsl)).unwrap();
    // one waypoint above home before the landing, nothing else added
    assert_eq!(m.set.mission.len(), flat.set.mission.len() + 1);
    for (a, b) in flat.set.mission.iter().zip(&m.set.mission).skip(1) {
        if a.command == cmd::NAV_LAND {
            break;
        }
        assert_eq!((a.x, a.y, a.command), (b.x, b.y, b.command));
        if crate::mission::check::is_nav(a.command) {
            // relative 5 m over ground at 400 m AMSL (the ENU plane curves
            // a few millimetres under the ellipsoid 250 m out)
            assert!((f64::from(b.z) - 405.0).abs() < 0.02, "{b:?}");
        }
    }
}

#[test]
fn the_terrain_frame_puts_every_nav_item_at_the_spray_height_and_is_refused_on_px4() {
    let p = problem(
        &[(100.0, 100.0), (200.0, 150.0)],
        Autopilot::ArduPilot,
        Finish::Rtl,
    );
    let dem = smooth_dem(p.origin.alt, &[(6.0, 0.03, 0.02, 0.5)]);
    let s = settings(AltFrame::Terrain);
    check_problem(&p, &dem, &s).unwrap();
    let flat = built(&p);
    let m = lift(&p, &flat, &dem, &s).unwrap();
    for it in m.set.mission.iter().skip(1) {
        if crate::mission::check::is_nav(it.command) && it.command != cmd::NAV_RETURN_TO_LAUNCH {
            assert_eq!(it.frame, GLOBAL_TERRAIN_ALT, "{it:?}");
            if it.command != cmd::NAV_LAND {
                assert_eq!(it.z, 5.0);
            }
        }
    }
    let px4 = problem(&[(100.0, 100.0)], Autopilot::Px4, Finish::Rtl);
    let err = check_problem(&px4, &dem, &s).unwrap_err();
    assert_eq!(err, TerrainError::TerrainFrameOnPx4);
    assert!(err
        .to_string()
        .contains("PX4 missions have no terrain frame"));
}

#[test]
fn rtl_is_kept_only_where_its_straight_line_home_clears_the_ground() {
    // a 40 m ridge between the point and home, higher than RTL_ALT (15 m)
    let mut p = problem(&[(250.0, 250.0)], Autopilot::ArduPilot, Finish::Rtl);
    p.vehicle.kinematics.rtl_alt = 15.0;
    let ridge = smooth_dem(p.origin.alt, &[(20.0, 0.012, 0.0, 0.0)]);
    let m = lift(&p, &built(&p), &ridge, &settings(AltFrame::Amsl)).unwrap();
    let last = m.set.mission.last().unwrap();
    assert_eq!(last.command, cmd::NAV_LAND, "{:?}", m.notes);
    assert!(m
        .notes
        .iter()
        .any(|n| n.contains("returns by terrain-following waypoints and lands")));
    let (low, _) = dense_walk(&p, &m, &ridge);
    assert!(low <= 0.3 + 1e-6);
    // gentle ground: RTL stays, and the note names RTL_ALT
    let gentle = smooth_dem(p.origin.alt, &[(1.0, 0.02, 0.02, 0.0)]);
    let m = lift(&p, &built(&p), &gentle, &settings(AltFrame::Amsl)).unwrap();
    assert_eq!(
        m.set.mission.last().unwrap().command,
        cmd::NAV_RETURN_TO_LAUNCH
    );
    assert!(m.notes.iter().any(|n| n.contains("RTL_ALT 15 m")));
}

#[test]
fn a_wrong_origin_alt_or_an_uncovered_point_is_refused_by_name() {
    let mut p = problem(&[(100.0, 100.0)], Autopilot::ArduPilot, Finish::Land);
    let dem = smooth_dem(p.origin.alt, &[]);
    p.origin.alt = 388.0;
    let err = check_problem(&p, &dem, &settings(AltFrame::Amsl))
        .unwrap_err()
        .to_string();
    assert!(
        err.starts_with("origin.alt 388.0 m is 12.0 m from the DEM's 400.0 m"),
        "{err}"
    );
    let mut p = problem(
        &[(100.0, 100.0), (100.0, 480.0)],
        Autopilot::ArduPilot,
        Finish::Land,
    );
    p.field = crate::plan::testutil::square(0.0, 0.0, 500.0);
    let err = check_problem(&p, &dem, &settings(AltFrame::Amsl))
        .unwrap_err()
        .to_string();
    assert!(
        err.starts_with("smooth.tif: the DEM does not cover field vertex 2")
            && err.ends_with("m outside the DEM's cells"),
        "{err}"
    );
    p.field = crate::plan::testutil::square(0.0, 0.0, 300.0);
    p.spray_points[1].at = crate::geom::pt(100.0, 280.0);
    assert!(check_problem(&p, &dem, &settings(AltFrame::Amsl)).is_ok());
}

/// A DEM over the test problems' area (as [`smooth_dem`]) of any ground.
fn dem_of(base: f64, ground: impl Fn(f64, f64) -> f64) -> Dem {
    let flat = smooth_dem(base, &[]);
    let l = flat.layout();
    let f = LocalFrame::new(crate::scenario::model::Geodetic {
        lat: 47.0,
        lon: 8.0,
        alt: base,
    });
    let mut values = Vec::with_capacity(l.width * l.height);
    for r in 0..l.height {
        for c in 0..l.width {
            let p = f.latlon_to_pt(l.y0 + r as f64 * l.dy, l.x0 + c as f64 * l.dx);
            values.push(ground(p.x, p.y) as f32);
        }
    }
    Dem::from_grid("ground.tif", l, values).unwrap()
}

#[test]
fn a_nodata_hole_under_a_leg_is_refused_naming_the_leg() {
    // home (10, 10) → (50, 50) → (250, 250) → home: every leg on the diagonal
    let p = problem(
        &[(50.0, 50.0), (250.0, 250.0)],
        Autopilot::ArduPilot,
        Finish::Rtl,
    );
    let hole = |x: f64, y: f64| (x - 150.0).hypot(y - 150.0) < 8.0;
    let dem = dem_of(p.origin.alt, |x, y| {
        if hole(x, y) {
            f64::NAN
        } else {
            p.origin.alt + 0.01 * x
        }
    });
    let s = settings(AltFrame::Amsl);
    // every place the job names has data; the leg between the points does not
    check_problem(&p, &dem, &s).unwrap();
    let err = lift(&p, &built(&p), &dem, &s).unwrap_err();
    let TerrainError::NoData { what, .. } = &err else {
        panic!("{err}");
    };
    assert!(what.starts_with("the leg into item"), "{err}");
    assert!(err
        .to_string()
        .starts_with("ground.tif: the DEM has no data under the leg into item"));
    // and a hole under a spray point names the point
    let dem = dem_of(p.origin.alt, |x, y| {
        if (x - 250.0).hypot(y - 250.0) < 6.0 {
            f64::NAN
        } else {
            p.origin.alt
        }
    });
    let err = check_problem(&p, &dem, &s).unwrap_err();
    assert!(
        err.to_string().contains("no data under spray point"),
        "{err}"
    );
}

/// Home, take-off, a sprayed leg from (0, 0) to (h, 0) climbing `dz` m at
/// `speed` (AMSL over ground at 100 m), pump ON before and OFF after it.
fn sprayed_leg(p: &Problem, h: f64, dz: f64) -> BuiltMission {
    sprayed_legs(p, &[(h, dz)])
}

/// Home, take-off, pump ON, then sprayed legs east along y = 0, each
/// `(h, dz)` metres further and higher, and the pump OFF.
fn sprayed_legs(p: &Problem, legs: &[(f64, f64)]) -> BuiltMission {
    use crate::mission::item::MissionItem;
    use crate::mission::pump::switch_item;
    let z = 100.0 + p.vehicle.altitude;
    let nav = |c: u16, z: f64| MissionItem {
        z: z as f32,
        ..MissionItem::new(frame::GLOBAL, c)
    };
    let o = Some(Pt { x: 0.0, y: 0.0 });
    let mut items = vec![
        nav(cmd::NAV_WAYPOINT, 100.0),
        nav(cmd::NAV_TAKEOFF, z),
        switch_item(&p.vehicle.pump, true),
    ];
    let mut enu = vec![o, o, None];
    let (mut x, mut zz) = (0.0, z);
    for &(h, dz) in legs {
        x += h;
        zz += dz;
        items.push(nav(cmd::NAV_WAYPOINT, zz));
        enu.push(Some(Pt { x, y: 0.0 }));
    }
    items.push(switch_item(&p.vehicle.pump, false));
    enu.push(None);
    for (k, it) in items.iter_mut().enumerate() {
        it.seq = k as u16;
    }
    let mut m = built(&problem(&[(50.0, 50.0)], Autopilot::ArduPilot, Finish::Rtl));
    m.set.mission = items;
    m.enu = enu;
    m
}

/// A servo on channel 9 (ON 1900, OFF 1100), with a flow curve: 8 L/min
/// (`vehicle.flow_lpm`) at its ON level, `lowest` L/min at 1200 µs.
fn servo_with_curve(p: &mut Problem, lowest: f64) {
    p.vehicle.pump = crate::scenario::model::Pump::Servo {
        channel: 9,
        on_pwm: 1900,
        off_pwm: 1100,
    };
    p.vehicle.flow_lpm = Some(8.0);
    p.vehicle.flow_curve = Some(vec![(1200.0, lowest), (1900.0, 8.0), (2000.0, 9.0)]);
}

/// The servo levels a mission sets, in order.
fn servo_levels(m: &BuiltMission) -> Vec<f32> {
    m.set
        .mission
        .iter()
        .filter(|it| it.command == cmd::DO_SET_SERVO)
        .map(|it| it.param2)
        .collect()
}

/// Litres laid per metre of sprayed track by the flown-spray model, over
/// the planned litres per metre (flow at the commanded speed).
fn laid_over_planned(p: &Problem, m: &BuiltMission) -> f64 {
    let flow = p.vehicle.flow_lpm.unwrap();
    let track = crate::dose::flown::predict(p, m, p.vehicle.speed);
    let f = crate::dose::track_figures(&track, flow, p.vehicle.speed);
    (f.litres / f.sprayed_m) / (flow / 60.0 / p.vehicle.speed)
}

#[test]
fn a_slope_the_vertical_limits_slow_is_sprayed_at_the_planned_rate_or_refused_saying_what_would() {
    let mut p = problem(&[(50.0, 50.0)], Autopilot::ArduPilot, Finish::Rtl);
    p.vehicle.speed = 6.0;
    p.vehicle.pump = crate::scenario::model::Pump::Servo {
        channel: 9,
        on_pwm: 1900,
        off_pwm: 1100,
    };
    // WPNAV_SPEED_UP 2.5 m/s, _DN 1.5 m/s: at 6 m/s a climb steeper than
    // 41.7 % or a descent steeper than 25 % is flown slower
    let k = p.vehicle.kinematics;
    assert_eq!((k.climb_speed, k.descent_speed), (2.5, 1.5));
    let slowed = |p: &Problem, m: &BuiltMission| super::lift::slopes(p, m).map(|r| r.1);
    // a constant-flow pump (a servo without a flow curve): 20 % down is
    // fine, 30 % down is refused naming the leg and the slope, and saying
    // what would keep the rate
    assert_eq!(slowed(&p, &sprayed_leg(&p, 100.0, -20.0)), Ok(0));
    assert_eq!(slowed(&p, &sprayed_leg(&p, 100.0, 40.0)), Ok(0));
    let err = super::lift::slopes(&p, &sprayed_leg(&p, 100.0, -30.0)).unwrap_err();
    let line = err.to_string();
    assert!(
        line.starts_with(
            "the sprayed leg from item 1 to item 3 (at (50.0, 0.0) m) descends at a 30.0 % slope"
        ),
        "{line}"
    );
    assert!(line.contains("kinematics.descent_speed 1.50 m/s"), "{line}");
    assert!(line.contains("at 5.00 m/s over the ground"), "{line}");
    for hint in [
        "give vehicle.pump.flow_curve",
        "use pump.method sprayer",
        "kinematics.descent_speed 1.80 m/s",
        "spray at 5.00 m/s or slower",
    ] {
        assert!(line.contains(hint), "no `{hint}` in: {line}");
    }
    // ArduPilot's sprayer scales its flow with the ground speed: flown slower
    p.vehicle.pump = crate::scenario::model::Pump::Sprayer;
    assert_eq!(slowed(&p, &sprayed_leg(&p, 100.0, -30.0)), Ok(1));
    // until the ground speed falls under SPRAY_SPEED_MIN (1 m/s): 160 % down
    let err = super::lift::slopes(&p, &sprayed_leg(&p, 100.0, -30.0 * 16.0 / 3.0)).unwrap_err();
    assert!(
        err.to_string().contains("under SPRAY_SPEED_MIN 1.00 m/s"),
        "{err}"
    );

    // a servo with a flow curve: the slowed leg gets a lower level, the
    // level leg after it the planned one back, and the flown-spray model
    // lays the planned litres per metre, where the planned level would lay
    // a fifth more
    servo_with_curve(&mut p, 2.0);
    let m = sprayed_legs(&p, &[(100.0, -30.0), (100.0, 0.0)]);
    let (paced, n) = super::lift::slopes(&p, &m).unwrap();
    assert_eq!(n, 1);
    let levels = servo_levels(&paced);
    assert_eq!(levels.len(), 3, "{levels:?}");
    assert!(levels[0] < 1900.0 && levels[0] > 1200.0, "{levels:?}");
    assert_eq!(&levels[1..], &[1900.0, 1100.0], "{levels:?}");
    // the ON item carries the slowed leg's level: no item added for it
    assert_eq!(paced.set.mission.len(), m.set.mission.len() + 1);
    let one = sprayed_leg(&p, 100.0, -30.0);
    let (one_paced, _) = super::lift::slopes(&p, &one).unwrap();
    let laid = laid_over_planned(&p, &one_paced);
    assert!((laid - 1.0).abs() < 0.02, "{laid}");
    let constant = laid_over_planned(&p, &one);
    assert!(constant > 1.2, "{constant}");
    // a flow under the curve's lowest is refused naming the leg and why
    servo_with_curve(&mut p, 7.5);
    let err = super::lift::slopes(&p, &m).unwrap_err().to_string();
    assert!(
        err.starts_with("the sprayed leg from item 1 to item 3"),
        "{err}"
    );
    assert!(
        err.contains("under the lowest flow of vehicle.pump.flow_curve (7.50 L/min at level 1200)"),
        "{err}"
    );
}

#[test]
fn the_ground_ratio_of_a_plane_is_its_slope_factor() {
    let base = 500.0;
    let dem = dem_of(base, |x, y| base + 0.3 * x - 0.1 * y);
    let f = LocalFrame::new(crate::scenario::model::Geodetic {
        lat: 47.0,
        lon: 8.0,
        alt: base,
    });
    let inside = |q: Pt| q.x.hypot(q.y - 100.0) < 80.0;
    let lo = Pt { x: -90.0, y: 10.0 };
    let hi = Pt { x: 90.0, y: 190.0 };
    let r = super::surface::ground_ratio(&dem, &f, &inside, lo, hi).unwrap();
    let want = (1.0f64 + 0.09 + 0.01).sqrt();
    assert!((r - want).abs() < 2e-3, "{r} vs {want}");
    let flat = dem_of(base, |_, _| base);
    let r = super::surface::ground_ratio(&flat, &f, &inside, lo, hi).unwrap();
    assert!((r - 1.0).abs() < 1e-9, "{r}");
}

/// The sprayable share the pump-on legs of a mission cover (flat-ended
/// strips from waypoint to waypoint, as `tests/cover_walk.rs`).
fn walked_share(p: &Problem, m: &BuiltMission, swath: f64) -> f64 {
    use geo::{Area as _, BooleanOps as _, Polygon};
    let model = PumpModel::Known(p.vehicle.pump.clone());
    let (mut on, mut here) = (false, p.home);
    let mut strips = Vec::new();
    for (seq, it) in m.set.mission.iter().enumerate() {
        match model.effect(it) {
            PumpEffect::On => on = true,
            PumpEffect::Off => on = false,
            _ => {}
        }
        if let Some(Some(at)) = m.enu.get(seq) {
            if on && it.command < 100 {
                strips.push(crate::coverage::figures::strip(&[here, *at], swath));
            }
            here = *at;
        }
    }
    let polys: Vec<&Polygon<f64>> = strips.iter().flat_map(|s| s.0.iter()).collect();
    let u = geo::unary_union(polys);
    let world = crate::plan::world::World::new(p).unwrap();
    let region = crate::coverage::region::Region::new(p, &world);
    u.intersection(&region.sprayable).unsigned_area() / region.sprayable_m2()
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 6, ..ProptestConfig::default() })]
    #[test]
    fn lifted_area_missions_follow_random_smooth_ground_and_cover_as_the_flat_one(
        w in 80.0f64..200.0,
        h in 50.0f64..140.0,
        skew in -20.0f64..20.0,
        bumps in proptest::collection::vec(
            (0.5f64..2.5, 0.01f64..0.03, 0.01f64..0.03, 0.0f64..3.0), 1..4),
        px4 in any::<bool>(),
    ) {
        let autopilot = if px4 { Autopilot::Px4 } else { Autopilot::ArduPilot };
        let mut p = crate::plan::testutil::area_problem(autopilot);
        p.vehicle.kinematics = crate::scenario::model::Kinematics::defaults(autopilot);
        let x0 = 20.0;
        p.field = vec![
            Pt { x: x0, y: 20.0 },
            Pt { x: x0 + w, y: 20.0 },
            Pt { x: x0 + w + skew, y: 20.0 + h },
            Pt { x: x0 + skew.max(0.0), y: 20.0 + h },
        ];
        p.home = Pt { x: x0 + 3.0, y: 23.0 };
        if let Some(a) = &mut p.area {
            a.no_spray.clear();
        }
        let dem = smooth_dem(p.origin.alt, &bumps);
        let s = Settings { item_limit: 5000, ..settings(AltFrame::Amsl) };
        check_problem(&p, &dem, &s).unwrap();
        let cov = crate::coverage::plan_area(&p).unwrap();
        let flat = crate::mission::area::build_area(&p, &cov, Some(5000)).unwrap();
        let m = lift(&p, &flat, &dem, &s).unwrap();
        let (low, off) = dense_walk(&p, &m, &dem);
        prop_assert!(low <= 0.3 + 1e-6, "flies {low:.3} m under the spray height");
        prop_assert!(off <= 0.3 + 1e-6, "sprays {off:.3} m off the spray height");
        let (a, b) = (walked_share(&p, &flat, cov.swath_m), walked_share(&p, &m, cov.swath_m));
        prop_assert!(b >= 0.99 * a, "covers {b:.4} over the DEM, {a:.4} flat");
    }
}

#[test]
fn a_terrace_step_is_flown_with_waypoints_beside_its_edges() {
    // a 2.5 m step over one 2 m cell across the field at x = 150, and a
    // spray point just before its foot: the leg from the points beyond
    // comes down the step, bending sharply at its top and foot, where the
    // rounded corner (1.5 m radius) would cut into the band
    let mut cut = 0;
    for x in [146.0, 147.0, 148.0, 149.0] {
        let p = problem(
            &[(x, 120.0), (240.0, 220.0), (250.0, 60.0)],
            Autopilot::ArduPilot,
            Finish::Land,
        );
        let base = p.origin.alt;
        let dem = dem_of(base, |x, _| if x > 150.0 { base + 2.5 } else { base });
        let s = settings(AltFrame::Amsl);
        let m = lift(&p, &built(&p), &dem, &s).unwrap();
        let (low, _) = dense_walk(&p, &m, &dem);
        assert!(low <= 0.3 + 1e-6, "{low}");
        // lifted for sharp corners (no radius), the same bends flown
        // rounded cut under the band: the waypoints beside them hold it
        let mut sharp_p = p.clone();
        sharp_p.vehicle.waypoint_radius = 0.0;
        let sharp = lift(&sharp_p, &built(&p), &dem, &s).unwrap();
        if let Err(e) = super::lift::walk(&p, &sharp, &dem, &s) {
            assert!(
                e.to_string().starts_with("the rounded corner at item"),
                "{e}"
            );
            assert!(m.set.mission.len() > sharp.set.mission.len());
            cut += 1;
        }
    }
    assert!(cut > 0);
}

#[test]
fn a_sprayed_leg_over_a_terrace_step_holds_the_band_with_the_sprayer_and_names_where_otherwise() {
    let mut p = problem(&[(50.0, 50.0)], Autopilot::ArduPilot, Finish::Rtl);
    p.vehicle.pump = crate::scenario::model::Pump::Sprayer;
    // WPNAV_SPEED_UP 2.5 m/s: the step's 125 % is flown at 2 m/s
    p.vehicle.speed = 4.0;
    let base = p.origin.alt;
    let dem = dem_of(base, |x, _| if x > 150.0 { base + 2.5 } else { base });
    // home, take-off, then a sprayed leg at y = 100 across the step
    let e = |x: f64| Some(Pt { x, y: 100.0 });
    let leg = |p: &Problem| {
        let mut m = sprayed_leg(p, 100.0, 0.0);
        m.enu = vec![e(0.0), e(0.0), None, e(280.0), None];
        m
    };
    let s = settings(AltFrame::Amsl);
    let lifted = lift(&p, &leg(&p), &dem, &s).unwrap();
    let (low, off) = dense_walk(&p, &lifted, &dem);
    assert!(low <= 0.3 + 1e-6 && off <= 0.3 + 1e-6, "{low} {off}");
    assert!(lifted.notes.iter().any(|n| n.contains("flies them slower")));
    // without the waypoints beside the bends the rounded corners leave it
    let mut sharp_p = p.clone();
    sharp_p.vehicle.waypoint_radius = 0.0;
    let sharp = lift(&sharp_p, &leg(&p), &dem, &s).unwrap();
    assert!(super::lift::walk(&p, &sharp, &dem, &s).is_err());
    assert!(lifted.set.mission.len() >= sharp.set.mission.len() + 4);
    // a constant-flow pump: the step is too steep to keep the rate; the
    // refusal names the leg and where it is
    p.vehicle.pump = crate::scenario::model::Pump::Servo {
        channel: 9,
        on_pwm: 1900,
        off_pwm: 1100,
    };
    let err = lift(&p, &leg(&p), &dem, &s).unwrap_err().to_string();
    assert!(err.starts_with("the sprayed leg from item"), "{err}");
    let at = err.split("(at (").nth(1).unwrap();
    let x: f64 = at.split(',').next().unwrap().parse().unwrap();
    assert!((x - 150.0).abs() < 3.0, "{err}");
    assert!(err.contains("give vehicle.pump.flow_curve"), "{err}");
    // the same servo with a flow curve: lower levels over the step, the
    // planned one back beyond it, and the legs flown slower laid at the
    // planned litres per metre by the flown-spray model (at the planned
    // level they would get several times that)
    servo_with_curve(&mut p, 0.2);
    let paced = lift(&p, &leg(&p), &dem, &s).unwrap();
    let (low, off) = dense_walk(&p, &paced, &dem);
    assert!(low <= 0.3 + 1e-6 && off <= 0.3 + 1e-6, "{low} {off}");
    let levels = servo_levels(&paced);
    assert!(levels.len() >= 4, "{levels:?}");
    assert_eq!(&levels[levels.len() - 2..], &[1900.0, 1100.0], "{levels:?}");
    assert!(
        levels[1..levels.len() - 2].iter().all(|l| *l < 1900.0),
        "{levels:?}"
    );
    assert!(paced
        .notes
        .iter()
        .any(|n| n.contains("vehicle.pump.flow_curve")));
    let laid = |m: &BuiltMission| {
        let flow = p.vehicle.flow_lpm.unwrap();
        let track = crate::dose::flown::predict(&p, m, p.vehicle.speed);
        let (mut litres, mut metres) = (0.0, 0.0);
        for w in track.windows(2) {
            if (w[0].at.x - 150.5).abs() < 2.5 && w[0].level > 0.0 {
                litres += flow / 60.0 * w[0].level * (w[1].t - w[0].t);
                metres += dist(w[0].at, w[1].at);
            }
        }
        litres / metres / (flow / 60.0 / p.vehicle.speed)
    };
    // the legs from the step's foot to its top and beside them
    let r = laid(&paced);
    assert!((r - 1.0).abs() < 0.15, "{r}");
    let mut constant = paced.clone();
    for it in &mut constant.set.mission {
        if it.command == cmd::DO_SET_SERVO && it.param2 != 1100.0 {
            it.param2 = 1900.0;
        }
    }
    assert!(laid(&constant) > 3.0, "{}", laid(&constant));
}

/// How a terrain-frame mission flies over a vehicle's terrain database at
/// `spacing`: the item heights interpolated along each leg over the ground
/// the database holds, relative to home (`height_above_terrain`); returns
/// the lowest and highest height above the real ground, every half metre
/// after the take-off, and the worst distance from the spray height at the
/// spray points' waypoints.
fn flown_over_database(p: &Problem, m: &BuiltMission, dem: &Dem, spacing: u16) -> (f64, f64, f64) {
    let f = LocalFrame::new(p.origin);
    let dem_at = |q| {
        let (lat, lon) = f.pt_to_latlon(q);
        dem.elevation(lat, lon).unwrap()
    };
    let held = |q| {
        let (lat, lon) = f.pt_to_latlon(q);
        crate::terrain::grid::held_height(&|a, b| dem.elevation(a, b), lat, lon, spacing).unwrap()
    };
    let home = p.home;
    let above = |q: Pt, a: f64| a + held(q) - held(home) + dem_at(home) - dem_at(q);
    let nodes: Vec<(Pt, f64)> = m
        .set
        .mission
        .iter()
        .enumerate()
        .skip(1)
        .filter(|(_, it)| matches!(it.command, cmd::NAV_WAYPOINT | cmd::NAV_LOITER_TIME))
        .filter_map(|(i, it)| m.enu[i].map(|q| (q, f64::from(it.z))))
        .collect();
    let (mut lo, mut hi, mut at_points) = (f64::INFINITY, f64::NEG_INFINITY, 0.0f64);
    for w in nodes.windows(2) {
        let ((a, za), (b, zb)) = (w[0], w[1]);
        let n = ((dist(a, b) / 0.5).ceil() as usize).max(1);
        for k in 0..=n {
            let t = k as f64 / n as f64;
            let h = above(lerp(a, b, t), za + (zb - za) * t);
            lo = lo.min(h);
            hi = hi.max(h);
        }
    }
    for sp in &p.spray_points {
        if let Some(&(q, z)) = nodes.iter().find(|(q, _)| dist(*q, sp.at) < 1e-6) {
            at_points = at_points.max((above(q, z) - p.vehicle.altitude).abs());
        }
    }
    (lo, hi, at_points)
}

#[test]
fn over_the_vehicles_terrain_database_the_terrain_frame_holds_the_real_ground() {
    // hills of 8 m: the database at TERRAIN_SPACING 30 (whole metres,
    // bilinear) is off the DEM by up to about a metre
    let p = problem(
        &[(60.0, 80.0), (150.0, 220.0), (260.0, 120.0), (230.0, 40.0)],
        Autopilot::ArduPilot,
        Finish::Rtl,
    );
    let dem = smooth_dem(
        p.origin.alt,
        &[(8.0, 0.035, 0.025, 0.7), (3.0, 0.02, 0.05, 0.2)],
    );
    let flat = built(&p);
    let alt = p.vehicle.altitude;
    // items at the spray height, as for a rangefinder: off by the database's error
    let naive = lift(&p, &flat, &dem, &settings(AltFrame::Terrain)).unwrap();
    let (lo, hi, pts) = flown_over_database(&p, &naive, &dem, 30);
    assert!(
        lo < alt - 0.5 || hi > alt + 0.5 || pts > 0.5,
        "{lo} {hi} {pts}"
    );
    // planned over the database it will hold
    let s = Settings {
        follow: TerrainFollow::Database,
        spacing: 30,
        ..settings(AltFrame::Terrain)
    };
    let m = lift(&p, &flat, &dem, &s).unwrap();
    for it in m.set.mission.iter().skip(1) {
        if crate::mission::check::is_nav(it.command) && it.command != cmd::NAV_RETURN_TO_LAUNCH {
            assert_eq!(it.frame, GLOBAL_TERRAIN_ALT, "{it:?}");
        }
    }
    let (lo, _, pts) = flown_over_database(&p, &m, &dem, 30);
    assert!(lo >= alt - 0.3 - 1e-6, "lowest {lo}");
    assert!(pts <= 0.3 * 0.8 + 1e-6, "at the points off by {pts}");
    assert!(
        m.set.mission.len() > naive.set.mission.len(),
        "interstitials where the error bends"
    );
    assert!(
        m.notes.iter().any(|n| n.contains("interstitial")),
        "{:?}",
        m.notes
    );
}
