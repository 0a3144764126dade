//! The terrain stage on random smooth DEMs: an independent dense 3D walk of
//! the lifted missions, and the refusals.

use super::lift::{check_problem, lift, AltFrame, Settings, GLOBAL_TERRAIN_ALT};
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
