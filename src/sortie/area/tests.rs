use super::*;
use crate::coverage::plan_area;
use crate::mission::area::check_area;
use crate::mission::pump::{PumpEffect, PumpModel};
use crate::plan::testutil::area_problem as problem;
use crate::scenario::model::Autopilot;
use proptest::prelude::*;

fn sprayed_m(c: &Coverage) -> f64 {
    c.stretches
        .iter()
        .filter(|s| s.spray)
        .map(|s| s.length_m())
        .sum()
}

/// Every invariant a user relies on: the intervals tile the whole sprayed
/// line in order, each sortie's strips are exactly its interval and lie on
/// the planned stretches, each holds tank, endurance and items, and its
/// figures are those of its built mission.
fn assert_sound(p: &Problem, cov: &Coverage, plan: &AreaSorties, max_items: Option<usize>) {
    let total = Line::new(cov).total();
    let v = &p.vehicle;
    let tm = TimeModel::new(v);
    let (limit, _) = item_limit(v.autopilot, max_items);
    let mut at = 0.0;
    for (n, s) in plan.sorties.iter().enumerate() {
        assert_eq!(s.index, n + 1);
        assert!(
            (s.from_s - at).abs() < 1e-9,
            "sortie {} starts at {} not {at}",
            s.index,
            s.from_s
        );
        assert!(s.to_s > s.from_s);
        at = s.to_s;
        let m = sprayed_m(&s.coverage);
        assert!(
            (m - (s.to_s - s.from_s)).abs() < 1e-6,
            "sortie {} sprays {m} m for an interval of {}",
            s.index,
            s.to_s - s.from_s
        );
        if let Some(t) = v.tank_l {
            assert!(
                s.litres <= t + 1e-9,
                "sortie {}: {} L > {t}",
                s.index,
                s.litres
            );
        }
        assert!((s.litres - m / cov.spray_speed * 6.0 / 60.0).abs() < 1e-6);
        if let Some(e) = v.endurance_s {
            assert!(
                s.predicted_s <= e,
                "sortie {}: {} s > {e}",
                s.index,
                s.predicted_s
            );
        }
        assert!(s.items <= limit);
        assert_eq!(s.items, s.built.set.mission.len());
        let pred = predict(&tm, &s.built.set.mission, &s.built.enu).total_s;
        assert_eq!(pred, s.predicted_s);
        // every strip of the sortie lies on a planned stretch of the whole coverage
        if let Err(e) = check_area(p, &s.built, Some(cov)) {
            let sp: Vec<_> = s
                .coverage
                .stretches
                .iter()
                .map(|t| (t.spray, t.swath, t.lead_in, t.path.clone(), t.lead_out))
                .collect();
            let orig: Vec<_> = cov
                .stretches
                .iter()
                .filter(|t| {
                    t.spray && (t.swath == Some(s.from.swath) || t.swath == Some(s.to.swath))
                })
                .map(|t| (t.swath, t.lead_in, t.path.clone(), t.lead_out))
                .collect();
            panic!(
                "{e}: sortie {} {:?} {:?}\n{sp:?}\nORIG {orig:?}",
                s.index, s.from, s.to
            );
        }
        // one pump ON per sprayed stretch of the sortie
        let model = PumpModel::Known(v.pump.clone());
        let ons = s
            .built
            .set
            .mission
            .iter()
            .filter(|i| model.effect(i) == PumpEffect::On)
            .count();
        assert_eq!(ons, s.coverage.stretches.iter().filter(|t| t.spray).count());
        crate::mission::area::tests::assert_strips_start_at_the_spraying_speed(
            p,
            &s.built,
            cov.spray_speed,
            cov.lead_m,
        );
        // home first and last
        let first = &s.coverage.stretches[0];
        assert!(geom::dist(first.path[0], p.home) < 1e-9 || first.spray);
    }
    assert!(
        (at - total).abs() < 1e-9,
        "the sorties end at {at}, the line at {total}"
    );
    let sum: f64 = plan.sorties.iter().map(|s| s.predicted_s).sum();
    let turns = plan.sorties.len().saturating_sub(1) as f64 * v.turnaround_s;
    assert!((plan.job_time_s - sum - turns).abs() < 1e-9);
}

#[test]
fn a_job_within_every_limit_is_the_one_mission_of_today() {
    let p = problem(Autopilot::ArduPilot);
    let cov = plan_area(&p).unwrap();
    let plan = plan_area_sorties(&p, &cov, None, 0.0, 1).unwrap();
    assert_eq!(plan.sorties.len(), 1);
    let s = &plan.sorties[0];
    assert_eq!(s.coverage, cov);
    assert_eq!(s.built, build_area(&p, &cov, None).unwrap());
    assert_sound(&p, &cov, &plan, None);
}

#[test]
fn the_tank_cuts_the_path_into_full_tank_sorties() {
    let mut p = problem(Autopilot::ArduPilot);
    let cov = plan_area(&p).unwrap();
    let need = cov.figures.litres;
    p.vehicle.tank_l = Some(10.0);
    let plan = plan_area_sorties(&p, &cov, None, 0.0, 1).unwrap();
    assert_eq!(
        plan.sorties.len(),
        (need / 10.0).ceil() as usize,
        "{need} L"
    );
    assert_sound(&p, &cov, &plan, None);
    // all but the last take a full tank (a swath's straight line can be cut anywhere)
    for s in &plan.sorties[..plan.sorties.len() - 1] {
        assert!(s.litres > 10.0 - 0.2, "sortie {}: {} L", s.index, s.litres);
    }
    // some sortie ends mid-swath and the next continues that swath
    let mid = plan
        .sorties
        .windows(2)
        .any(|w| w[0].to.swath == w[1].from.swath && w[0].to.along_m > 0.0);
    assert!(mid);
    for w in plan.sorties.windows(2) {
        assert!(
            (w[0].to.path_m - w[1].from.path_m).abs() < 1e-9 || w[0].to.swath != w[1].from.swath
        );
    }
}

#[test]
fn sorties_fly_out_fast_and_slow_to_the_spraying_speed_before_their_strip() {
    for ap in [Autopilot::ArduPilot, Autopilot::Px4] {
        let mut p = problem(ap);
        p.vehicle.speed = 8.0;
        let cov = plan_area(&p).unwrap();
        p.vehicle.tank_l = Some(6.0);
        let plan = plan_area_sorties(&p, &cov, None, 0.0, 1).unwrap();
        let mut changed = 0;
        for s in &plan.sorties {
            changed += crate::mission::area::tests::assert_strips_start_at_the_spraying_speed(
                &p,
                &s.built,
                cov.spray_speed,
                cov.lead_m,
            );
        }
        // the later sorties start far from home: out at 8 m/s, then slowed
        assert!(
            changed >= plan.sorties.len() / 2,
            "{ap:?}: {changed} strips after a fast transit"
        );
        // the change is jerk-limited: metres, not the lead alone
        let d = crate::mission::area::slow_down_m(&p, 8.0, cov.spray_speed, cov.lead_m);
        assert!(d > cov.lead_m + 5.0, "{ap:?}: {d} m");
    }
}

#[test]
fn the_battery_cuts_on_the_predicted_time_of_the_built_mission() {
    for ap in [Autopilot::ArduPilot, Autopilot::Px4] {
        let mut p = problem(ap);
        let cov = plan_area(&p).unwrap();
        let whole = plan_area_sorties(&p, &cov, None, 0.0, 1).unwrap();
        let t = whole.sorties[0].predicted_s;
        p.vehicle.endurance_s = Some((t / 3.0).round());
        p.vehicle.turnaround_s = 120.0;
        let plan = plan_area_sorties(&p, &cov, None, 0.0, 1).unwrap();
        assert!(plan.sorties.len() >= 3, "{} sorties", plan.sorties.len());
        assert_sound(&p, &cov, &plan, None);
        // greedy: each sortie but the last is close to the endurance
        let e = p.vehicle.endurance_s.unwrap();
        for s in &plan.sorties[..plan.sorties.len() - 1] {
            assert!(
                s.predicted_s > e - 15.0,
                "{ap:?} sortie {}: {} s of {e}",
                s.index,
                s.predicted_s
            );
        }
    }
}

#[test]
fn the_item_capacity_cuts_the_path() {
    let p = problem(Autopilot::ArduPilot);
    let cov = plan_area(&p).unwrap();
    let whole = build_area(&p, &cov, None).unwrap().set.mission.len();
    let limit = whole / 3;
    let plan = plan_area_sorties(&p, &cov, Some(limit), 0.0, 1).unwrap();
    assert!(plan.sorties.len() >= 3);
    assert_sound(&p, &cov, &plan, Some(limit));
}

#[test]
fn what_no_sortie_can_fly_is_refused_naming_the_limit() {
    let mut p = problem(Autopilot::ArduPilot);
    let cov = plan_area(&p).unwrap();
    p.vehicle.tank_l = Some(0.001);
    let e = plan_area_sorties(&p, &cov, None, 0.0, 1).unwrap_err();
    assert!(matches!(e, AreaSortieError::TankTooSmall { .. }), "{e}");
    assert!(e.is_input_error());
    assert!(e.to_string().contains("0.001 L tank"), "{e}");

    let mut p = problem(Autopilot::ArduPilot);
    p.vehicle.endurance_s = Some(20.0);
    let e = plan_area_sorties(&p, &cov, None, 0.0, 1).unwrap_err();
    assert!(matches!(e, AreaSortieError::TooFar { .. }), "{e}");
    assert!(e.to_string().contains("endurance_s is 20 s"), "{e}");

    let p = problem(Autopilot::ArduPilot);
    let e = plan_area_sorties(&p, &cov, Some(8), 0.0, 1).unwrap_err();
    assert!(matches!(e, AreaSortieError::TooManyItems { .. }), "{e}");
}

#[test]
fn resuming_from_a_metre_sprays_the_rest_from_there() {
    let mut p = problem(Autopilot::ArduPilot);
    let cov = plan_area(&p).unwrap();
    p.vehicle.tank_l = Some(12.0);
    let first = plan_area_sorties(&p, &cov, None, 0.0, 1).unwrap();
    // interrupted 40 m into sortie 2's spraying
    let s2 = &first.sorties[1];
    let line = Line::new(&cov);
    let stop = line.pos(s2.from_s + 40.0, false);
    let rest = plan_area_sorties(&p, &cov, None, stop.strip_m, 7).unwrap();
    assert_eq!(rest.sorties[0].index, 7);
    // from that metre, or the nearest place a cut may fall before it (a ring's side)
    let want = line.snap_down(s2.from_s + 40.0);
    assert!(want <= s2.from_s + 40.0 + 1e-9);
    assert!((rest.sorties[0].from_s - want).abs() < 1e-6);
    if want == s2.from_s + 40.0 {
        assert!((rest.sorties[0].from.path_m - stop.path_m).abs() < 1e-6);
    }
    let last = rest.sorties.last().unwrap();
    assert!((last.to_s - line.total()).abs() < 1e-9);
    // nothing left after the end
    let end = line.total();
    assert!(matches!(
        plan_area_sorties(&p, &cov, None, end, 1),
        Err(AreaSortieError::NothingLeft { .. })
    ));
}

#[test]
fn cuts_on_a_headland_ring_fall_at_corners_or_clear_of_them() {
    let p = problem(Autopilot::ArduPilot);
    let cov = plan_area(&p).unwrap();
    let line = Line::new(&cov);
    let ring = cov
        .stretches
        .iter()
        .position(|s| s.spray && s.path.len() > 2)
        .unwrap();
    let k = line.idx.iter().position(|&i| i == ring).unwrap();
    let st = &cov.stretches[ring];
    let side0 = geom::dist(st.path[0], st.path[1]);
    // 1 m before the first corner: back to 1 lead before it
    let s = line.cum[k] + side0 - 1.0;
    let snapped = line.snap_down(s);
    assert!((snapped - (line.cum[k] + side0 - cov.lead_m)).abs() < 1e-9);
    // 1 m past the corner: the corner itself
    let s = line.cum[k] + side0 + 1.0;
    assert!((line.snap_down(s) - (line.cum[k] + side0)).abs() < 1e-9);
    // the two parts' leads run along the ring's sides
    let a = line.part(k, 0.0, side0);
    let b = line.part(k, side0, line.cum[k + 1] - line.cum[k]);
    let next = st.path[2];
    assert!(geom::dist_point_segment(a.lead_out, st.path[1], next) < 1e-9);
    assert!(geom::dist_point_segment(b.lead_in, st.path[0], st.path[1]) < 1e-9);
}

#[test]
fn every_cut_leaves_a_whole_lead_either_side() {
    let p = problem(Autopilot::ArduPilot);
    let cov = plan_area(&p).unwrap();
    let line = Line::new(&cov);
    let lead = cov.lead_m;
    let mut swaths = 0;
    for (k, &i) in line.idx.iter().enumerate() {
        let st = &cov.stretches[i];
        if st.path.len() != 2 || st.length_m() < 4.0 * lead {
            continue;
        }
        swaths += 1;
        let c = line.cum[k];
        // its lead-in would leave the line the swath is flown in on
        assert_eq!(line.snap_down(c + 0.5 * lead), c);
        assert_eq!(line.snap_down(c + 1.5 * lead), c + 1.5 * lead);
    }
    assert!(swaths > 5);
    // wherever a cut falls (rings with short, rounded sides too), the sortie
    // ending there flies a whole lead past it and the next a whole lead in
    let mut cuts = 0;
    for k in 0..line.idx.len() {
        let len = line.cum[k + 1] - line.cum[k];
        let mut a = 0.35;
        while a < len {
            let c = line.snap_down(line.cum[k] + a) - line.cum[k];
            if c > EPS && c < len - EPS {
                let (end, start) = (line.part(k, 0.0, c), line.part(k, c, len));
                let at = *end.path.last().unwrap();
                assert!(
                    (geom::dist(at, end.lead_out) - lead).abs() < 1e-6,
                    "stretch {k} cut at {c}"
                );
                assert!(
                    (geom::dist(start.lead_in, at) - lead).abs() < 1e-6,
                    "stretch {k} cut at {c}"
                );
                cuts += 1;
            }
            a += 0.7;
        }
    }
    assert!(cuts > 100, "{cuts}");
}

#[test]
fn same_input_same_sorties() {
    let mut p = problem(Autopilot::Px4);
    let cov = plan_area(&p).unwrap();
    p.vehicle.tank_l = Some(9.0);
    p.vehicle.endurance_s = Some(200.0);
    let a = plan_area_sorties(&p, &cov, None, 0.0, 1).unwrap();
    let b = plan_area_sorties(&p, &cov, None, 0.0, 1).unwrap();
    assert!(a.sorties.len() > 1);
    // Debug text: PX4's yaw is NaN, which no `==` holds equal
    assert_eq!(format!("{a:?}"), format!("{b:?}"));
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 6, ..ProptestConfig::default() })]
    #[test]
    fn every_metre_is_in_exactly_one_sortie_within_its_limits(
        tank in prop::option::of(4.0f64..30.0),
        endurance in prop::option::of(120.0f64..600.0),
        items in prop::option::of(40usize..300),
        px4 in any::<bool>(),
    ) {
        let mut p = problem(if px4 { Autopilot::Px4 } else { Autopilot::ArduPilot });
        let cov = plan_area(&p).unwrap();
        p.vehicle.tank_l = tank;
        p.vehicle.endurance_s = endurance;
        match plan_area_sorties(&p, &cov, items, 0.0, 1) {
            Ok(plan) => assert_sound(&p, &cov, &plan, items),
            // only the one-line refusals of what no sortie can fly
            Err(e) => prop_assert!(matches!(e, AreaSortieError::TooFar { .. } | AreaSortieError::TooManyItems { .. }), "{}", e),
        }
    }
}
