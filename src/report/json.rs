//! The report JSON (`plan --report`) and the job file of a planned job.
//! The caller names the files (how the job file names a path depends on
//! where it is written); everything else is the planned job's.

use super::{params_and_notes, point_ids, r3, stop_id, Planned};
use crate::coverage::Coverage;
use crate::dose;
use crate::job;
use crate::mission;
use crate::scenario::{model::Pt, Overrides};
use crate::sortie;
use serde_json::json;

/// The report as a JSON value; `files[k]` names the files written for the
/// k-th sortie (index 0 = the first sortie of the run).
pub fn report_value(p: &Planned, files: &[Vec<String>]) -> serde_json::Value {
    let problem = &p.problem;
    let plan = &p.plan;
    let order: Vec<String> = point_ids(problem, &plan.order);
    let route: Vec<[f64; 2]> = plan.route().iter().map(|c| [r3(c.x), r3(c.y)]).collect();
    let legs: Vec<serde_json::Value> = plan
        .legs
        .iter()
        .map(|l| {
            json!({
                "from": stop_id(problem, l.from),
                "to": stop_id(problem, l.to),
                "length_m": r3(l.length_m),
                "detoured": l.detoured,
                "path": l.path.iter().map(|c| [r3(c.x), r3(c.y)]).collect::<Vec<_>>(),
            })
        })
        .collect();
    let (params, notes) = params_and_notes(p);
    let sorties: Vec<serde_json::Value> = p
        .sorties
        .sorties
        .iter()
        .enumerate()
        .map(|(k, s)| {
            let mut v = json!({
                "index": s.index,
                "points": point_ids(problem, &s.points),
                "litres": r3(s.litres),
                "distance_m": r3(s.distance_m),
                "predicted_s": r3(s.predicted_s),
                "battery_margin_s": problem.vehicle.endurance_s.map(|e| r3(e - s.predicted_s)),
                "items": s.items,
                "files": files.get(k).cloned().unwrap_or_default(),
            });
            if let (Some(a), Some(obj)) = (
                p.area.as_ref().and_then(|a| a.sorties.get(k)),
                v.as_object_mut(),
            ) {
                let end = |q: &sortie::PathPos| json!({"swath": q.swath, "along_m": r3(q.along_m)});
                obj.insert("from_m".into(), json!(r3(a.from.path_m)));
                obj.insert("to_m".into(), json!(r3(a.to.path_m)));
                obj.insert("from".into(), end(&a.from));
                obj.insert("to".into(), end(&a.to));
                obj.insert("sprayed_m".into(), json!(r3(a.to_s - a.from_s)));
            }
            v
        })
        .collect();
    let mut report = json!({
        "name": problem.name,
        "autopilot": problem.vehicle.autopilot,
        "order": order,
        "route": route,
        "length_m": r3(plan.length_m),
        "legs": legs,
        "detoured_legs": plan.legs.iter().filter(|l| l.detoured).count(),
        "fitness": {
            "f_L": r3(plan.fitness.f_l),
            "f_C": r3(plan.fitness.f_c),
            "f_H": r3(plan.fitness.f_h),
            "F": r3(plan.fitness.f),
        },
        "convergence": plan.convergence.iter().map(|&v| r3(v)).collect::<Vec<_>>(),
        "overflown_obstacles": plan.overflown,
        "mission_items": p.built.iter().map(|b| b.set.mission.len()).sum::<usize>(),
        "vehicle_parameters": params,
        "notes": notes,
        "planner": problem.planner,
        "sorties": sorties,
        "job_time_s": r3(p.sorties.job_time_s),
        "planning_ms": r3(p.planning_ms),
    });
    if let (Some(c), Some(obj)) = (&p.coverage, report.as_object_mut()) {
        let mut area = area_value(c);
        if let (Some(g), Some(a)) = (p.ground_ha, area.as_object_mut()) {
            // over a DEM: the sprayable region's ground (3D surface) area
            a.insert("ground_ha".to_string(), json!(r3(g)));
        }
        obj.insert("area".to_string(), area);
        let zones = mission::rate::zone_figures(problem, c);
        if let (false, Some(a)) = (zones.is_empty(), obj.get_mut("area")) {
            a["rate_method"] = json!(mission::rate::method(problem));
            a["rate_zones"] = json!(zones
                .iter()
                .enumerate()
                .map(|(k, z)| {
                    let mut v = json!({
                        "zone": z.zone,
                        "rate_l_ha": z.rate_l_ha,
                        "strip_m": r3(z.strip_m),
                        "ha": r3(z.ha),
                        "litres": r3(z.litres),
                        "speed_m_s": r3(z.speed_m_s),
                    });
                    if let Some(l) = z.level {
                        v["level"] = json!(l);
                    }
                    if let Some(d) = p.zone_dose.get(k) {
                        v["dose_sprayable_m2"] = json!(r3(d.sprayable_m2));
                        v["dose_within_10pct_share"] = json!(r3(d.within_10pct_share));
                        v["dose_over_1_5x_share"] = json!(r3(d.over_1_5x_share));
                        v["dose_none_share"] = json!(r3(d.none_share));
                    }
                    v
                })
                .collect::<Vec<_>>());
        }
        if let Some((_, f)) = &p.dose {
            obj.insert("dose".to_string(), dose_value(f));
        }
    }
    report
}

/// The report file's text: the JSON value, pretty, with a final newline.
pub fn report_text(p: &Planned, files: &[Vec<String>]) -> String {
    let mut s = serde_json::to_string_pretty(&report_value(p, files)).unwrap_or_default();
    s.push('\n');
    s
}

/// The area figures for the report.
pub fn area_value(c: &Coverage) -> serde_json::Value {
    let f = &c.figures;
    let xy = |p: &Pt| [r3(p.x), r3(p.y)];
    let stretches: Vec<serde_json::Value> = c
        .stretches
        .iter()
        .map(|s| {
            let mut v = json!({
                "kind": s.kind,
                "spray": s.spray,
                "swath": s.swath,
                "start_m": r3(s.start_m),
                "path": s.path.iter().map(xy).collect::<Vec<_>>(),
            });
            // a sprayed stretch is flown from its lead-in to its lead-out
            // (the pump may run from `lead_m` before the start, and runs to
            // the lead-out)
            if s.spray {
                v["lead_in"] = json!(xy(&s.lead_in));
                v["lead_out"] = json!(xy(&s.lead_out));
            }
            v
        })
        .collect();
    json!({
        "bearing_deg": r3(c.bearing_deg),
        "swath_m": c.swath_m,
        "spray_speed": r3(c.spray_speed),
        "lead_m": c.lead_m,
        "cells": c.cells,
        "headland_rings": c.headland_rings,
        "sprayable_ha": r3(f.sprayable_ha),
        "covered_pct": r3(f.covered_pct),
        "overlap_pct": r3(f.overlap_pct),
        "forbidden_m2": r3(f.forbidden_m2),
        "path_m": r3(f.path_m),
        "spray_m": r3(f.spray_m),
        "transit_m": r3(f.transit_m),
        "turns": f.turns,
        "litres": r3(f.litres),
        "spraying_s": r3(f.spray_s),
        "stretches": stretches,
    })
}

/// The predicted dose figures for the report (shares 0..1).
pub fn dose_value(f: &dose::DoseFigures) -> serde_json::Value {
    json!({
        "model": "flown-spray model: the flight-time model's track of each built mission, the pump output along it",
        "sprayable_m2": r3(f.sprayable_m2),
        "covered_pct": r3(f.covered_pct),
        "dose_within_10pct_share": r3(f.within_10pct_share),
        "dose_over_1_5x_share": r3(f.over_1_5x_share),
        "dose_none_share": r3(f.none_share),
        "forbidden_m2": r3(f.forbidden_m2),
        "rate_ratio_p5_p50_p95": f.ratio_p5_p50_p95.iter().map(|&v| r3(v)).collect::<Vec<_>>(),
    })
}

/// The job file of a planning run: the scenario embedded (`scenario_file`
/// as the user named it), the settings, the sorties (`files[k]`: the k-th
/// sortie's files as the job file names them), every point planned.
pub fn job_file(
    p: &Planned,
    scenario_file: &str,
    overrides: &Overrides,
    max_items: Option<usize>,
    files: &[Vec<job::JobFile>],
) -> job::Job {
    let problem = &p.problem;
    let points: Vec<job::JobPoint> = problem
        .spray_points
        .iter()
        .enumerate()
        .map(|(i, sp)| job::JobPoint {
            id: sp.id.clone(),
            state: job::PointState::Planned,
            sortie: p
                .sorties
                .sorties
                .iter()
                .find(|s| s.points.contains(&i))
                .map(|s| s.index)
                .unwrap_or(0),
            done_at: None,
        })
        .collect();
    job::Job {
        format: job::FORMAT.to_string(),
        version: job::VERSION,
        name: problem.name.clone(),
        scenario: job::EmbeddedScenario {
            file: scenario_file.to_string(),
            kind: p.kind.into(),
            sha256: job::sha256_hex(p.text.as_bytes()),
            text: p.text.clone(),
        },
        settings: job::Settings {
            overrides: overrides.clone(),
            max_items,
        },
        planner: serde_json::to_value(&problem.planner).unwrap_or_default(),
        job_time_s: r3(p.sorties.job_time_s),
        last_uploaded: None,
        sorties: job_sorties(p, files),
        points,
        area: job_area(p),
    }
}

fn job_pos(p: &sortie::PathPos) -> job::AreaPos {
    job::AreaPos {
        path_m: r3(p.path_m),
        swath: p.swath,
        along_m: r3(p.along_m),
        strip_m: r3(p.strip_m),
    }
}

/// An area job's coverage path, for the job file.
pub fn job_area(p: &Planned) -> Option<job::JobArea> {
    let c = p.coverage.as_ref()?;
    Some(job::JobArea {
        strip_m: r3(c.figures.spray_m),
        path_m: r3(c.figures.path_m),
        swath_m: c.swath_m,
        sprayable_ha: r3(c.figures.sprayable_ha),
    })
}

/// The job file's record of each sortie of a planning run (`files[k]`:
/// the k-th sortie's files).
pub fn job_sorties(p: &Planned, files: &[Vec<job::JobFile>]) -> Vec<job::JobSortie> {
    let problem = &p.problem;
    p.sorties
        .sorties
        .iter()
        .enumerate()
        .map(|(k, s)| job::JobSortie {
            index: s.index,
            state: job::SortieState::Planned,
            points: point_ids(problem, &s.points),
            litres: r3(s.litres),
            distance_m: r3(s.distance_m),
            predicted_s: r3(s.predicted_s),
            items: s.items,
            files: files.get(k).cloned().unwrap_or_default(),
            flown_s: None,
            area: p
                .area
                .as_ref()
                .and_then(|a| a.sorties.get(k))
                .map(|a| job::AreaInterval {
                    from: job_pos(&a.from),
                    to: job_pos(&a.to),
                    sprayed_to: None,
                }),
        })
        .collect()
}
