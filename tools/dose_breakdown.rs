//! Where an area job's predicted dose goes wrong: every sprayable cell of
//! the flown-spray model's map classed by how many pump-on runs reach it and
//! by what they are (headland ring or swath), with the dose figures.
//!
//! `cargo run --release --example dose_breakdown -- SCENARIO [--runs]`
//! (`--runs`: where each pump-on run's ON and OFF act, the vehicle's speed
//! then, and its strip's planned start and end, on stderr).

use sprayplan::coverage::StretchKind;
use sprayplan::dose::{self, flown, Sample};
use sprayplan::geom;
use sprayplan::scenario::{self, Overrides, SourceKind};
use std::collections::BTreeMap;

/// The sprayed stretch of `cov` with the least `dist`.
fn nearest(
    cov: &sprayplan::coverage::Coverage,
    dist: impl Fn(&sprayplan::coverage::Stretch) -> f64,
) -> Option<&sprayplan::coverage::Stretch> {
    cov.stretches
        .iter()
        .filter(|st| st.spray)
        .min_by(|x, y| dist(x).total_cmp(&dist(y)))
}

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let Some(path) = args.get(1).map(std::path::Path::new) else {
        eprintln!("usage: dose_breakdown SCENARIO [--runs]");
        std::process::exit(2);
    };
    let show_runs = args.iter().any(|a| a == "--runs");
    let text = std::fs::read_to_string(path).expect("read");
    let kind = SourceKind::from_path(path, &text);
    let problem = scenario::parse(&text, kind, &Overrides::default()).expect("scenario");
    let planned = sprayplan::report::plan_job(problem.clone(), None, &mut |_, _| {}, text, kind)
        .expect("plan");
    let area = planned.area.as_ref().expect("an area job");
    let a = problem.area.as_ref().unwrap();
    let flow = problem.vehicle.flow_lpm.unwrap();
    let world = sprayplan::plan::world::World::new(&problem).unwrap();
    let region = sprayplan::coverage::region::Region::new(&problem, &world);
    let spray_speed = planned.coverage.as_ref().unwrap().spray_speed;
    let full = sprayplan::mission::rate::full_output_speed(&problem, spray_speed);
    // every pump-on run of every sortie, with the stretch kind nearest its middle
    let mut runs: Vec<(Vec<Sample>, &'static str)> = Vec::new();
    for (s, built) in area.sorties.iter().zip(&planned.built) {
        let track = flown::predict(&problem, built, full);
        let mut cur: Vec<Sample> = Vec::new();
        let mut padded = track.clone();
        if let Some(last) = track.last() {
            padded.push(Sample {
                level: 0.0,
                ..*last
            });
            padded.push(Sample {
                level: 0.0,
                ..*last
            });
        }
        for w in padded.windows(2) {
            if w[0].level > 0.0 {
                if cur.is_empty() {
                    cur.push(w[0]);
                }
                cur.push(w[1]);
            } else if !cur.is_empty() {
                let mid = cur[cur.len() / 2].at;
                let k = nearest(&s.coverage, |st| {
                    st.path
                        .windows(2)
                        .map(|l| geom::dist_point_segment(mid, l[0], l[1]))
                        .fold(f64::INFINITY, f64::min)
                })
                .map(|st| match st.kind {
                    StretchKind::Headland { .. } => "ring",
                    _ => "swath",
                })
                .unwrap_or("?");
                let starts = nearest(&s.coverage, |st| geom::dist(st.path[0], cur[0].at));
                if let (true, Some(st)) = (show_runs, starts) {
                    let sp = |i: usize| {
                        let (a, b) = (cur[i], cur[(i + 1).min(cur.len() - 1)]);
                        geom::dist(a.at, b.at) / (b.t - a.t).max(1e-9)
                    };
                    let n = cur.len();
                    let end = *st.path.last().unwrap();
                    eprintln!(
                        "{k:5} on ({:6.1},{:6.1}) v {:.2}  start ({:6.1},{:6.1}) d {:4.1} | off ({:6.1},{:6.1}) v {:.2} end ({:6.1},{:6.1}) d {:4.1}",
                        cur[0].at.x, cur[0].at.y, sp(0), st.path[0].x, st.path[0].y, geom::dist(cur[0].at, st.path[0]),
                        cur[n - 1].at.x, cur[n - 1].at.y, sp(n - 2), end.x, end.y, geom::dist(cur[n - 1].at, end)
                    );
                }
                runs.push((std::mem::take(&mut cur), k));
            }
        }
    }
    let maps: Vec<dose::DoseMap> = runs
        .iter()
        .map(|(r, _)| dose::lay(r, &region, a.swath_m, flow, a.rate_l_ha))
        .collect();
    let whole = {
        let refs: Vec<&[Sample]> = runs.iter().map(|(r, _)| r.as_slice()).collect();
        dose::lay_all(&refs, &region, a.swath_m, flow, a.rate_l_ha)
    };
    let mut class: BTreeMap<String, f64> = BTreeMap::new();
    let cell2 = whole.cell_m * whole.cell_m;
    let mut total = 0.0;
    for i in 0..whole.l_m2.len() {
        if !whole.sprayable[i] {
            continue;
        }
        total += cell2;
        let r = whole.ratio(i);
        let hit: Vec<usize> = (0..maps.len()).filter(|&k| maps[k].l_m2[i] > 0.0).collect();
        let band = if r == 0.0 {
            "none"
        } else if (r - 1.0).abs() <= 0.1 {
            "within"
        } else if r > 1.5 {
            "over1.5"
        } else if r > 1.1 {
            "1.1-1.5"
        } else {
            "under0.9"
        };
        let why = match hit.len() {
            0 => "-".to_string(),
            1 => format!("1 {}", runs[hit[0]].1),
            _ => {
                let mut k: Vec<&str> = hit.iter().map(|&h| runs[h].1).collect();
                k.sort();
                k.dedup();
                format!("{} runs {}", hit.len().min(3), k.join("+"))
            }
        };
        *class.entry(format!("{band:9} {why}")).or_default() += cell2;
    }
    println!("{}", whole.figures().line());
    for (k, v) in &class {
        if 100.0 * v / total >= 0.05 {
            println!("{:6.2} %  {k}", 100.0 * v / total);
        }
    }
}
