//! Variable rate on `missions/vr-field.json`: what each pump method flies
//! in each zone, the litres per zone, the tank and the dose.

use super::*;
use crate::coverage::plan_area;
use crate::mission::area::{build_area, slow_down_m};
use crate::mission::pump::{PumpEffect, PumpModel};
use crate::mission::BuiltMission;
use crate::scenario::model::Autopilot;
use crate::scenario::{parse, Overrides, SourceKind};
use geo::{BooleanOps, Euclidean, Length, LineString, MultiLineString, Polygon};

const VR: &str = include_str!("../../../missions/vr-field.json");

fn vr(autopilot: Option<Autopilot>, pump: Option<Pump>) -> Problem {
    let o = Overrides {
        iterations: Some(30),
        autopilot,
        pump,
        ..Overrides::default()
    };
    parse(VR, SourceKind::Json, &o).unwrap()
}

/// A sample of the mission as flown with the pump on: where, the speed
/// last commanded (and how many metres of path before it its waypoint
/// was), the pump level last set.
struct OnSample {
    at: Pt,
    cum: f64,
    speed: f64,
    speed_since: f64,
    /// The speed was commanded along the strip (not by the transit before it).
    changed_on: bool,
    level: Option<f32>,
}

/// Every 0.5 m of the legs flown with the pump on.
fn on_samples(p: &Problem, built: &BuiltMission) -> Vec<OnSample> {
    let model = PumpModel::of_vehicle(&p.vehicle);
    let (mut here, mut cum) = (p.home, 0.0);
    let (mut speed, mut since, mut level, mut on) = (p.vehicle.speed, 0.0, None, false);
    let mut changed_on = false;
    let mut out = Vec::new();
    for (seq, it) in built.set.mission.iter().enumerate() {
        if crate::mission::check::is_nav(it.command) {
            let Some(Some(to)) = built.enu.get(seq).copied() else {
                continue;
            };
            let d = geom::dist(here, to);
            if on && d > 0.0 {
                let n = (d / 0.5).ceil() as usize;
                for i in 0..n {
                    out.push(OnSample {
                        at: geom::lerp(here, to, (i as f64 + 0.5) / n as f64),
                        cum: cum + d * (i as f64 + 0.5) / n as f64,
                        speed,
                        speed_since: since,
                        changed_on,
                        level,
                    });
                }
            }
            cum += d;
            here = to;
        } else if it.command == cmd::DO_CHANGE_SPEED {
            speed = f64::from(it.param2);
            since = cum;
            changed_on = on;
        } else {
            match model.effect(it) {
                PumpEffect::On => {
                    on = true;
                    level = pump::level_value(&p.vehicle.pump, it);
                }
                PumpEffect::Off => on = false,
                _ => {}
            }
        }
    }
    out
}

/// The share of the sampled sprayed metres in each zone (and outside,
/// last) flown at `want(zone)`.
fn share_at(
    p: &Problem,
    samples: &[OnSample],
    got: impl Fn(&OnSample) -> f64,
    want: impl Fn(Option<usize>) -> f64,
) -> Vec<f64> {
    let a = p.area.as_ref().unwrap();
    let n = a.rate_zones.len();
    let (mut right, mut all) = (vec![0.0_f64; n + 1], vec![0.0_f64; n + 1]);
    for s in samples {
        let z = zone_at(a, s.at);
        let k = z.unwrap_or(n);
        all[k] += 1.0;
        if (got(s) - want(z)).abs() < 1e-3 {
            right[k] += 1.0;
        }
    }
    right
        .iter()
        .zip(&all)
        .map(|(r, a)| r / a.max(1.0_f64))
        .collect()
}

#[test]
fn a_servo_with_a_flow_curve_sets_each_zone_s_level_at_its_border() {
    let p = vr(None, None);
    assert_eq!(method(&p), Method::Level);
    let cov = plan_area(&p).unwrap();
    let built = build_area(&p, &cov, None).unwrap();
    // the curve [[1200, 2], [1500, 5], [1900, 9], [2000, 11]] inverted at
    // 6 L/min (50 L/ha at 3.333 m/s over 6 m), 9.6 (80 L/ha), 3.6 (30 L/ha)
    assert_eq!(level_of(&p, &cov, None), Some(1600.0));
    assert_eq!(level_of(&p, &cov, Some(0)), Some(1930.0));
    assert_eq!(level_of(&p, &cov, Some(1)), Some(1360.0));
    let samples = on_samples(&p, &built);
    // one speed everywhere
    assert!(samples
        .iter()
        .all(|s| (s.speed - cov.spray_speed).abs() < 1e-4));
    let shares = share_at(
        &p,
        &samples,
        |s| f64::from(s.level.unwrap()),
        |z| f64::from(level_of(&p, &cov, z).unwrap()),
    );
    // wrong only within r past a border (and corners of a zone under 1 m)
    for (k, s) in shares.iter().enumerate() {
        assert!(*s > 0.93, "zone {k}: {shares:?}");
    }
    // each level item follows a waypoint `lead` past a zone border
    let model = PumpModel::of_vehicle(&p.vehicle);
    let a = p.area.as_ref().unwrap();
    let items = &built.set.mission;
    let (mut on, mut changes) = (false, 0);
    for (seq, it) in items.iter().enumerate() {
        if model.effect(it) == PumpEffect::On && on {
            changes += 1;
            let wp = built.enu[seq - 1].unwrap();
            let prev = (0..seq - 1).rev().find_map(|k| built.enu[k]).unwrap();
            let back = geom::lerp(wp, prev, cov.lead_m / geom::dist(wp, prev));
            let on_border = a
                .rate_zones
                .iter()
                .any(|z| geom::dist_to_ring(back, &z.ring) < 1e-6);
            assert!(on_border, "seq {seq}: {back:?} is no border");
        }
        match model.effect(it) {
            PumpEffect::On => on = true,
            PumpEffect::Off => on = false,
            _ => {}
        }
    }
    assert!(changes >= 20, "{changes} level changes");
}

#[test]
fn a_constant_flow_relay_flies_each_zone_at_its_speed_from_the_border() {
    let p = vr(None, Some(Pump::Relay { relay: 0 }));
    assert_eq!(method(&p), Method::Speed);
    let cov = plan_area(&p).unwrap();
    let built = build_area(&p, &cov, None).unwrap();
    // flow / (rate × swath): 6 L/min over 6 m at 80, 30 and 50 L/ha
    let speeds = [
        speed_of(&p, &cov, Some(0)),
        speed_of(&p, &cov, Some(1)),
        speed_of(&p, &cov, None),
    ];
    for (got, want) in speeds.iter().zip([2.083_333, 5.555_556, 3.333_333]) {
        assert!((got - want).abs() < 1e-5, "{speeds:?}");
    }
    let samples = on_samples(&p, &built);
    // the rest is commanded early, the change before the next border
    let shares = share_at(&p, &samples, |s| s.speed, |z| speed_of(&p, &cov, z));
    for (k, s) in shares.iter().enumerate() {
        assert!(*s > 0.65, "zone {k}: {shares:?}");
    }
    // at each border crossed at a new speed commanded along the strip, it
    // was commanded the jerk-limited change plus the lead before it (within
    // the sampling; a strip entered at a zone's speed got it from the
    // transit's own rule before the strip)
    let a = p.area.as_ref().unwrap();
    let mut checked = 0;
    for w in samples.windows(2) {
        let (z0, z1) = (zone_at(a, w[0].at), zone_at(a, w[1].at));
        if z0 == z1 || w[1].cum - w[0].cum > 0.6 || (w[1].speed - w[0].speed).abs() > 1e-6 {
            continue;
        }
        let (v0, v1) = (speed_of(&p, &cov, z0), speed_of(&p, &cov, z1));
        if (w[1].speed - v1).abs() > 1e-4 || (v0 - v1).abs() < 1e-6 || !w[1].changed_on {
            continue;
        }
        let need = slow_down_m(&p, v0, v1, cov.lead_m);
        assert!(
            w[1].cum - w[1].speed_since >= need - 0.6,
            "{:?}: {v1} m/s set {:.2} m before the border, {need:.2} m needed",
            w[1].at,
            w[1].cum - w[1].speed_since
        );
        checked += 1;
    }
    assert!(checked >= 10, "{checked} borders checked");
}

#[test]
fn the_sprayer_sets_its_rate_by_the_speed_with_full_output_at_the_slowest_zone() {
    let p = vr(None, Some(Pump::Sprayer));
    assert_eq!(method(&p), Method::Speed);
    let cov = plan_area(&p).unwrap();
    let built = build_area(&p, &cov, None).unwrap();
    // SPRAY_PUMP_RATE: full output at the 80 L/ha zone's 2.08 m/s
    let rate = built
        .params
        .iter()
        .find(|r| r.names.iter().any(|n| n == "SPRAY_PUMP_RATE"))
        .unwrap();
    assert_eq!(rate.rule, crate::mission::ParamRule::Eq(48.0));
    let samples = on_samples(&p, &built);
    // the rest is commanded early, the change before the next border
    let shares = share_at(&p, &samples, |s| s.speed, |z| speed_of(&p, &cov, z));
    for (k, s) in shares.iter().enumerate() {
        assert!(*s > 0.65, "zone {k}: {shares:?}");
    }
}

#[test]
fn px4_actuator_missions_with_zones_build_and_pass_their_checks() {
    let act = Pump::Actuator {
        index: 1,
        on_value: 1.0,
        off_value: -1.0,
    };
    let p = vr(Some(Autopilot::Px4), Some(act));
    let cov = plan_area(&p).unwrap();
    // the lead is PX4's reach radius at the fastest zone's speed
    assert!(
        (cov.lead_m - crate::scurve::px4_reach_radius(5.555_556)).abs() < 1e-3,
        "{}",
        cov.lead_m
    );
    build_area(&p, &cov, None).unwrap();
}

/// Strip metres of `cov`'s sprayed stretches inside `ring`, by geo's clip.
fn clipped_m(cov: &Coverage, ring: &[Pt]) -> f64 {
    let poly = Polygon::new(LineString::from(ring.to_vec()), vec![]);
    cov.stretches
        .iter()
        .filter(|s| s.spray)
        .map(|s| {
            let ls = MultiLineString::new(vec![LineString::from(s.path.clone())]);
            Euclidean.length(&poly.clip(&ls, false))
        })
        .sum()
}

#[test]
fn litres_per_zone_are_its_strip_at_its_rate_and_sum_to_the_job() {
    let p = vr(None, Some(Pump::Relay { relay: 0 }));
    let mut cov = plan_area(&p).unwrap();
    let z = zone_figures(&p, &cov);
    let a = p.area.as_ref().unwrap();
    assert_eq!(z.len(), 3);
    let mut inside = 0.0;
    for (k, zone) in a.rate_zones.iter().enumerate() {
        let m = clipped_m(&cov, &zone.ring);
        inside += m;
        assert!(
            (z[k].strip_m - m).abs() < 0.01,
            "{}: {} vs {m}",
            zone.id,
            z[k].strip_m
        );
        assert!((z[k].ha - m * 6.0 / 10_000.0).abs() < 1e-6);
        assert!((z[k].litres - z[k].ha * zone.rate_l_ha).abs() < 1e-6);
        assert_eq!(z[k].zone.as_deref(), Some(zone.id.as_str()));
    }
    assert!((z[2].strip_m - (cov.figures.spray_m - inside)).abs() < 0.01);
    assert!((z[2].litres - z[2].ha * 50.0).abs() < 1e-6);
    apply_figures(&p, &mut cov);
    let total: f64 = z.iter().map(|z| z.litres).sum();
    assert!((cov.figures.litres - total).abs() < 1e-9);
    // a 20 L tank: every sortie's litres at its zones' rates fit, together the job's
    let mut p20 = p.clone();
    p20.vehicle.tank_l = Some(20.0);
    let s = crate::sortie::area::plan_area_sorties(&p20, &cov, None, 0.0, 1).unwrap();
    assert!(s.sorties.len() >= 5, "{}", s.sorties.len());
    let mut sum = 0.0;
    for x in &s.sorties {
        assert!(
            x.litres <= 20.0 + 1e-6,
            "sortie {}: {} L",
            x.index,
            x.litres
        );
        assert!((x.litres - litres(&p20, &x.coverage)).abs() < 1e-9);
        sum += x.litres;
    }
    assert!((sum - total).abs() < 0.05, "{sum} vs {total}");
    // all but the last are nearly full: the tank maths is the zones'
    for x in &s.sorties[..s.sorties.len() - 1] {
        assert!(x.litres > 19.0, "sortie {}: {} L", x.index, x.litres);
    }
}

#[test]
fn the_dose_map_measures_each_cell_against_its_own_zone() {
    let p = vr(None, None);
    let cov = plan_area(&p).unwrap();
    let built = build_area(&p, &cov, None).unwrap();
    let (map, f) = crate::dose::predict_job(&p, &[built], cov.spray_speed).unwrap();
    assert_eq!(map.planned_cell_l_m2.len(), map.l_m2.len());
    // the same map against the area's one rate: the zones look wrong
    let mut one = map.clone();
    one.planned_cell_l_m2.clear();
    let g = one.figures();
    assert!(f.within_10pct_share > 0.7, "{f:?}");
    assert!(
        f.within_10pct_share > g.within_10pct_share + 0.15,
        "{f:?} vs {g:?}"
    );
    // inside each zone, the median cell is dosed at that zone's rate
    let a = p.area.as_ref().unwrap();
    for (k, z) in a.rate_zones.iter().enumerate() {
        let mut r: Vec<f64> = (0..map.l_m2.len())
            .filter(|&i| map.sprayable[i] && map.l_m2[i] > 0.0)
            .filter(|&i| zone_at(a, map.centre(i)) == Some(k))
            .map(|i| map.l_m2[i] * 10_000.0 / z.rate_l_ha)
            .collect();
        r.sort_by(f64::total_cmp);
        let med = r[r.len() / 2];
        assert!((med - 1.0).abs() < 0.1, "{}: median {med}", z.id);
    }
}

#[test]
fn pieces_shorter_than_a_metre_take_their_neighbour_s_rate() {
    let p = vr(None, None);
    let a = p.area.as_ref().unwrap();
    // along y = 40 from x 0 to 100: outside, wet-hollow (20..80), outside;
    // then a line grazing 0.5 m of its corner
    let line = [geom::pt(5.0, 40.0), geom::pt(100.0, 40.0)];
    let v = pieces(a, &line);
    assert_eq!(v.len(), 3);
    assert!((v[1].s0 - 15.0).abs() < 1e-9 && (v[1].s1 - 75.0).abs() < 1e-9);
    assert_eq!(v[1].zone, Some(0));
    let graze = [geom::pt(79.5, 30.0), geom::pt(79.5, 10.0)];
    let s = split(a, &graze);
    assert_eq!(s.len(), 2, "{s:?}");
    let v = pieces(a, &graze);
    assert_eq!(v.len(), 2, "{v:?}");
    let graze = [
        geom::pt(70.0, 20.5),
        geom::pt(100.0, 20.5),
        geom::pt(100.0, 30.0),
    ];
    let v = pieces(a, &graze);
    assert_eq!(v.len(), 2, "{v:?}");
}

#[test]
fn without_zones_the_items_are_the_area_builder_s_own() {
    let mut p = vr(None, None);
    p.area.as_mut().unwrap().rate_zones.clear();
    let cov = plan_area(&p).unwrap();
    for s in cov.stretches.iter().filter(|s| s.spray) {
        let e = stretch_events(&p, &cov, s);
        let want: Vec<Event> = s
            .path
            .iter()
            .skip(1)
            .map(|q| Event::Wp(*q, false))
            .collect();
        assert_eq!(e, want);
        assert_eq!(
            on_item(&p, &cov, s),
            pump::switch_item(&p.vehicle.pump, true)
        );
        assert_eq!(start_speed(&p, &cov, s), cov.spray_speed);
    }
}
