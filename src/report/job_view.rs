//! `sprayplan job`: what a job file says of the operation, line by line
//! (its sorties and their state, points done and left, the area's progress,
//! litres sprayed, time flown and left).

use super::fmt_duration;
use crate::job::{Job, PointState, SortieState};
use crate::scenario::Problem;

/// The lines `job JOB.json` prints; `problem` is the job's own scenario
/// (`Job::problem`).
pub fn lines(job: &Job, problem: &Problem) -> Vec<String> {
    let mut out = Vec::new();
    let dose = |id: &str| {
        problem
            .spray_points
            .iter()
            .position(|p| p.id == id)
            .map(|i| problem.dose_l(i))
            .unwrap_or(0.0)
    };
    let done: Vec<&str> = job
        .points
        .iter()
        .filter(|p| p.state == PointState::Done)
        .map(|p| p.id.as_str())
        .collect();
    if job.points.is_empty() && job.area.is_some() {
        // an area job: its progress is in metres (below), not points
        out.push(format!(
            "{}: {} sorties, an area job",
            job.name,
            job.sorties.len()
        ));
    } else if job.area.is_some() {
        // the area's progress in metres below, the spots' in points here
        out.push(format!(
            "{}: {} sorties, an area and {} spray points: {} of {} points done, {} left",
            job.name,
            job.sorties.len(),
            job.points.len(),
            done.len(),
            job.points.len(),
            job.points.len() - done.len()
        ));
    } else {
        out.push(format!(
            "{}: {} sorties, {} of {} points done, {} left",
            job.name,
            job.sorties.len(),
            done.len(),
            job.points.len(),
            job.points.len() - done.len()
        ));
    }
    out.push(format!(
        "{:>6}  {:<11}  {:>6}  {:>4}  {:>8}  {:>11}  {:>7}  {:>5}",
        "sortie", "state", "points", "done", "litres", "flight time", "flown", "items"
    ));
    for s in &job.sorties {
        let d = s
            .points
            .iter()
            .filter(|id| done.contains(&id.as_str()))
            .count();
        out.push(format!(
            "{:>6}  {:<11}  {:>6}  {:>4}  {:>8.2}  {:>11}  {:>7}  {:>5}{}",
            s.index,
            s.state.name(),
            s.points.len(),
            d,
            s.litres,
            fmt_duration(s.predicted_s),
            s.flown_s
                .map(fmt_duration)
                .unwrap_or_else(|| "-".to_string()),
            s.items,
            if job.last_uploaded == Some(s.index) {
                "  (last uploaded)"
            } else {
                ""
            }
        ));
    }
    if let Some(p) = job.area_progress() {
        out.push(format!(
            "area: {:.1} % of the coverage path's strip sprayed ({:.0} of {:.0} m, {:.3} ha){}",
            if p.total_m > 0.0 {
                100.0 * p.sprayed_m / p.total_m
            } else {
                0.0
            },
            p.sprayed_m,
            p.total_m,
            p.sprayed_ha,
            match p.last {
                Some(l) => format!(
                    "; last metre sprayed: {:.1} m along the path (stretch {}, {:.1} m along it)",
                    l.path_m,
                    l.swath + 1,
                    l.along_m
                ),
                None => String::new(),
            }
        ));
        for s in &job.sorties {
            if let Some(a) = s.area {
                out.push(format!(
                    "  sortie {}: {:.1}..{:.1} m of the path{}",
                    s.index,
                    a.from.path_m,
                    a.to.path_m,
                    a.sprayed_to
                        .map(|t| format!(", sprayed to {:.1} m", t.path_m))
                        .unwrap_or_default()
                ));
            }
        }
    }
    let sprayed: f64 = done.iter().map(|id| dose(id)).sum::<f64>()
        + job.area_progress().map_or(0.0, |p| {
            p.sprayed_m
                * problem.area.as_ref().map_or(0.0, |a| {
                    problem.vehicle.flow_lpm.unwrap_or(0.0) / 60.0 / a.spray_speed
                })
        });
    let flown: f64 = job.sorties.iter().filter_map(|s| s.flown_s).sum();
    let planned: Vec<_> = job
        .sorties
        .iter()
        .filter(|s| s.state == SortieState::Planned)
        .collect();
    let left: f64 = planned.iter().map(|s| s.predicted_s).sum::<f64>()
        + problem.vehicle.turnaround_s * planned.len().saturating_sub(1) as f64;
    out.push(format!(
        "sprayed {sprayed:.2} L; flown {} (flight times of the sorties flown); job time left {} ({})",
        fmt_duration(flown),
        fmt_duration(left),
        match planned.len() {
            0 => "no sortie planned".to_string(),
            1 => "the flight time of the 1 sortie planned".to_string(),
            n => format!(
                "the flight times of the {n} sorties planned + {} turnaround{} of {} s",
                n - 1,
                if n == 2 { "" } else { "s" },
                problem.vehicle.turnaround_s
            ),
        }
    ));
    out
}
