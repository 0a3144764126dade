//! The planned job and what is told about it (issue 20): planning a
//! scenario's job whole (spot sorties, or an area's sorties and the spray
//! points after them) into [`Planned`], and the model of what the CLI
//! prints and writes from it: the summary lines, the sortie table, the
//! report JSON, the job file, and `job`'s view of a job file. Pure: no I/O,
//! no clock, no printing (the CLI measures `planning_ms`, names the files,
//! prints the lines and writes the texts).

pub mod job_view;
pub mod json;
pub mod plan;
pub mod table;
pub mod zone_dose;

#[cfg(test)]
mod tests;

use crate::coverage::{self, Coverage};
use crate::dose;
use crate::mission::{self, BuiltMission, MissionError};
use crate::plan::{Plan, Stop};
use crate::scenario::{Problem, SourceKind};
use crate::sortie::{self, AreaSortieError, SortieError, SortiePlan};

pub use plan::{plan_area_from, plan_job, replan, AreaRest};
pub use table::{fmt_duration, SortieRow, SortieTable, Sprays};
pub use zone_dose::{speed_warnings, zone_dose, ZoneDose, SPEED_WARN_GAP};

/// Everything one planning run produced, before anything is written.
pub struct Planned {
    pub problem: Problem,
    /// The whole job (every sortie's legs one after the other).
    pub plan: Plan,
    pub sorties: SortiePlan,
    /// One built mission per sortie.
    pub built: Vec<BuiltMission>,
    /// Wall-clock planning time, measured by the caller (0 from the core).
    pub planning_ms: f64,
    /// The scenario as read, for the job file.
    pub text: String,
    pub kind: SourceKind,
    /// The coverage of an area job.
    pub coverage: Option<Coverage>,
    /// An area job's sorties: each one's part of the coverage path.
    pub area: Option<sortie::AreaSorties>,
    /// An area job's predicted application map (the flown-spray model on
    /// its built missions) and its figures.
    pub dose: Option<(dose::DoseMap, dose::DoseFigures)>,
    /// With rate zones: the predicted dose per zone, from `dose`'s map.
    pub zone_dose: Vec<ZoneDose>,
    /// An area job over a DEM: its sprayable region's ground (3D surface)
    /// area, hectares (set by the terrain stage's caller).
    pub ground_ha: Option<f64>,
}

impl Planned {
    /// The index of the job's first sortie (1 unless numbered after a
    /// resumed job's).
    pub fn first_index(&self) -> usize {
        self.sorties.sorties.first().map_or(1, |s| s.index)
    }

    /// Numbers a spot job's sorties from `first` on (a resumed job's new
    /// sorties come after the job's).
    pub fn number_from(&mut self, first: usize) {
        let shift = first.saturating_sub(self.first_index());
        for s in &mut self.sorties.sorties {
            s.index += shift;
        }
    }
}

/// Why a job could not be planned; the caller puts the scenario's name in
/// front of the message.
#[derive(Debug, thiserror::Error, Clone, PartialEq)]
pub enum ReportError {
    #[error(transparent)]
    Sorties(#[from] SortieError),
    #[error(transparent)]
    Coverage(#[from] coverage::CoverageError),
    #[error(transparent)]
    AreaSorties(#[from] AreaSortieError),
    /// A sortie's mission could not be built (`sortie` named when the job
    /// has more than one).
    #[error("{}{source}", sortie.map(|k| format!("sortie {k}: ")).unwrap_or_default())]
    Build {
        sortie: Option<usize>,
        source: MissionError,
    },
    /// A spot sortie flown after an area's could not be built.
    #[error("spot sortie {sortie}: {source}")]
    SpotBuild { sortie: usize, source: MissionError },
    #[error("internal error: sortie {sortie} was planned with {planned} mission items, the mission has {built}")]
    ItemCount {
        sortie: usize,
        planned: usize,
        built: usize,
    },
    #[error("area: nothing to spray (the coverage path has no strip)")]
    NothingToSpray,
}

impl ReportError {
    /// True when the scenario is at fault (exit status 2).
    pub fn is_input_error(&self) -> bool {
        match self {
            ReportError::Sorties(e) => e.is_input_error(),
            ReportError::Coverage(e) => e.is_input_error(),
            ReportError::AreaSorties(e) => e.is_input_error(),
            ReportError::Build { source, .. } | ReportError::SpotBuild { source, .. } => {
                source.is_input_error()
            }
            ReportError::ItemCount { .. } => false,
            ReportError::NothingToSpray => true,
        }
    }
}

/// Below this covered share `plan` warns: an operator expects a whole field.
pub const LOW_COVER_PCT: f64 = 99.0;

/// Rounds to millimetres so reports are stable and readable.
pub(crate) fn r3(v: f64) -> f64 {
    (v * 1000.0).round() / 1000.0
}

/// A stop's name: `home` or the spray point's id.
pub fn stop_id(problem: &Problem, stop: Stop) -> String {
    match stop {
        Stop::Home => "home".to_string(),
        Stop::Spray(i) => problem
            .spray_points
            .get(i)
            .map(|p| p.id.clone())
            .unwrap_or_else(|| format!("#{i}")),
    }
}

/// The ids of spray points given by index.
pub fn point_ids(problem: &Problem, points: &[usize]) -> Vec<String> {
    points
        .iter()
        .map(|&i| stop_id(problem, Stop::Spray(i)))
        .collect()
}

/// Every vehicle parameter and note of every sortie, each once, in order
/// (a note named by its sortie when the job has several).
pub fn params_and_notes(p: &Planned) -> (Vec<String>, Vec<String>) {
    let mut params: Vec<String> = Vec::new();
    let mut notes: Vec<String> = Vec::new();
    let many = p.built.len() > 1;
    for (s, b) in p.sorties.sorties.iter().zip(&p.built) {
        for r in &b.params {
            if !params.contains(&r.text) {
                params.push(r.text.clone());
            }
        }
        for n in &b.notes {
            let n = if many {
                format!("sortie {}: {n}", s.index)
            } else {
                n.clone()
            };
            if !notes.contains(&n) {
                notes.push(n);
            }
        }
    }
    (params, notes)
}

/// Why an area is covered less than [`LOW_COVER_PCT`], and what to change.
pub fn low_cover_hint(problem: &Problem, c: &Coverage) -> String {
    let mut s = format!(
        "the swaths cover only {:.2} % of the sprayable area",
        c.figures.covered_pct
    );
    if problem
        .area
        .as_ref()
        .is_some_and(|a| a.headland_passes == 0)
    {
        s.push_str(&format!(
            ": with area.headland_passes 0 no pass sprays along the border; every swath stays {:.2} m from it (half a swath and a safety allowance) and its ends {:.2} m more (the pump's lead, the waypoint radius); set area.headland_passes to 1 or more",
            c.swath_m / 2.0 + coverage::region::SAFETY_M,
            coverage::lead_m(problem)
        ));
    } else {
        s.push_str(": parts narrower than a swath, or beside obstacles and no-spray zones, are left; check the picture (--svg)");
    }
    s
}

/// A spot job's litres per point as flown (the flown-spray model on each
/// sortie's mission), when the flow is known.
pub fn spot_litres_line(p: &Planned) -> Option<String> {
    p.problem.vehicle.flow_lpm?;
    let mut per: Vec<String> = Vec::new();
    for (s, b) in p.sorties.sorties.iter().zip(&p.built) {
        for (i, l) in dose::spot_litres(&s.problem, b) {
            per.push(format!("{} {l:.3} L", stop_id(&s.problem, Stop::Spray(i))));
        }
    }
    (!per.is_empty()).then(|| {
        format!(
            "litres per point as flown (flight model): {}",
            per.join(", ")
        )
    })
}

/// What `plan` prints of a planned job, line by line, before the files it
/// wrote: the figures, the sorties, the sortie table, the notes and the
/// vehicle parameters relied on.
pub fn summary_lines(p: &Planned) -> Vec<String> {
    let mut out = match &p.coverage {
        Some(c) => area_summary(p, c),
        None => spot_summary(p),
    };
    let (params, notes) = params_and_notes(p);
    for note in &notes {
        out.push(format!("note: {note}"));
    }
    if !params.is_empty() {
        out.push("vehicle parameters this mission relies on:".to_string());
        for r in &params {
            out.push(format!("  {r}"));
        }
    }
    out
}

fn area_summary(p: &Planned, c: &Coverage) -> Vec<String> {
    let f = &c.figures;
    let mut out = vec![format!(
        "{}: area {:.3} ha sprayable, covered {:.2} %, overlap {:.2} %, sprayed where forbidden {:.2} m², {} mission items ({} ms)",
        p.problem.name,
        f.sprayable_ha,
        f.covered_pct,
        f.overlap_pct,
        f.forbidden_m2,
        p.built.iter().map(|b| b.set.mission.len()).sum::<usize>(),
        p.planning_ms.round()
    )];
    if let Some(g) = p.ground_ha {
        out.push(format!(
            "ground area over the DEM {g:.3} ha ({:.3} ha on the map, {:+.2} %)",
            f.sprayable_ha,
            100.0 * (g / f.sprayable_ha - 1.0)
        ));
    }
    if f.covered_pct < LOW_COVER_PCT {
        out.push(format!("warning: {}", low_cover_hint(&p.problem, c)));
    }
    out.push(format!(
        "swaths at bearing {:.1}°, {} cells, {} headland rings; path {:.1} m (spraying {:.1} m, transit {:.1} m), {} turns",
        c.bearing_deg,
        c.cells,
        c.headland_rings,
        f.path_m,
        f.spray_m,
        f.transit_m,
        f.turns
    ));
    out.push(format!(
        "spraying speed {:.3} m/s, {:.1} L, spraying time {} (the pump on)",
        c.spray_speed,
        f.litres,
        fmt_duration(f.spray_s)
    ));
    for (k, z) in mission::rate::zone_figures(&p.problem, c)
        .iter()
        .enumerate()
    {
        let level = z
            .level
            .map_or(String::new(), |l| format!(", pump level {l}"));
        let dose = p
            .zone_dose
            .get(k)
            .map_or(String::new(), |d| format!("; as flown {}", d.line()));
        out.push(format!(
            "rate zone {}: {} L/ha, {:.3} ha, {:.1} L at {:.3} m/s{level}{dose}",
            z.zone.as_deref().unwrap_or("(outside every zone)"),
            z.rate_l_ha,
            z.ha,
            z.litres,
            z.speed_m_s
        ));
    }
    if let Some((_, d)) = &p.dose {
        out.push(format!("dose as flown (flight model): {}", d.line()));
    }
    for w in zone_dose::speed_warnings(&p.problem, c, &p.zone_dose) {
        out.push(format!("warning: {w}"));
    }
    out.extend(SortieTable::of(p).lines());
    if !p.plan.overflown.is_empty() {
        out.push(format!(
            "overflown (low) obstacles, not sprayed: {}",
            p.plan.overflown.join(", ")
        ));
    }
    out
}

fn spot_summary(p: &Planned) -> Vec<String> {
    let problem = &p.problem;
    let plan = &p.plan;
    let order: Vec<String> = point_ids(problem, &plan.order);
    let items: usize = p.built.iter().map(|b| b.set.mission.len()).sum();
    let mut out = vec![format!(
        "{}: {} spray points, route {:.1} m, {} detoured legs, {} mission items ({} ms)",
        problem.name,
        plan.order.len(),
        plan.length_m,
        plan.legs.iter().filter(|l| l.detoured).count(),
        items,
        p.planning_ms.round()
    )];
    if p.sorties.sorties.len() == 1 {
        out.push(format!("order: home {} home", order.join(" ")));
    } else {
        for s in &p.sorties.sorties {
            out.push(format!(
                "sortie {}: home {} home",
                s.index,
                point_ids(problem, &s.points).join(" ")
            ));
        }
    }
    out.push(format!(
        "fitness: F = {:.3} (f_L = {:.3}, f_C = {:.3}, f_H = {:.3})",
        plan.fitness.f, plan.fitness.f_l, plan.fitness.f_c, plan.fitness.f_h
    ));
    out.extend(SortieTable::of(p).lines());
    if let Some(line) = spot_litres_line(p) {
        out.push(line);
    }
    if !plan.overflown.is_empty() {
        out.push(format!(
            "overflown (low) obstacles: {}",
            plan.overflown.join(", ")
        ));
    }
    out
}
