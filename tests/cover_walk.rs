//! The coverage figure `plan` prints and the mission's own walk agree.

use geo::{Area as _, BooleanOps, MultiPolygon, Polygon};
use sprayplan::coverage::{figures::strip, plan_area, region::Region};
use sprayplan::mission::area::build_area;
use sprayplan::mission::pump::{PumpEffect, PumpModel};
use sprayplan::plan::world::World;
use sprayplan::scenario::{self, Overrides, Problem, SourceKind};
use std::path::PathBuf;

fn load(rel: &str) -> Problem {
    let path = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join(rel);
    let text = std::fs::read_to_string(&path).unwrap();
    scenario::parse(
        &text,
        SourceKind::from_path(&path, &text),
        &Overrides::default(),
    )
    .unwrap()
}

/// The sprayable share the strips of the mission's pump-on legs cover (each
/// leg flown with the pump on, from waypoint to waypoint, a flat-ended strip).
fn walked_pct(p: &Problem) -> (f64, f64) {
    let cov = plan_area(p).unwrap();
    let built = build_area(p, &cov, Some(5000)).unwrap();
    let model = PumpModel::Known(p.vehicle.pump.clone());
    let (mut on, mut here) = (false, p.home);
    let mut strips: Vec<MultiPolygon<f64>> = Vec::new();
    for (seq, it) in built.set.mission.iter().enumerate() {
        match model.effect(it) {
            PumpEffect::On => on = true,
            PumpEffect::Off => on = false,
            _ => {}
        }
        if let Some(Some(at)) = built.enu.get(seq) {
            if on && it.command < 100 {
                strips.push(strip(&[here, *at], cov.swath_m));
            }
            here = *at;
        }
    }
    let polys: Vec<&Polygon<f64>> = strips.iter().flat_map(|m| m.0.iter()).collect();
    let u = geo::unary_union(polys);
    let world = World::new(p).unwrap();
    let region = Region::new(p, &world);
    let pct = 100.0 * u.intersection(&region.sprayable).unsigned_area() / region.sprayable_m2();
    (cov.figures.covered_pct, pct)
}

#[test]
fn plan_and_walk_agree() {
    for f in [
        "missions/area-field.json",
        "tests/data/flights/arducopter-area-lfield/scenario.json",
    ] {
        let (plan, walk) = walked_pct(&load(f));
        eprintln!("{f}: plan {plan:.3} % walk {walk:.3} %");
        assert!(
            (plan - walk).abs() < 0.05,
            "{f}: plan {plan:.3} % walk {walk:.3} %"
        );
    }
}
