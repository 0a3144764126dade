//! The job file: what an operation of several sorties has planned and done
//! (issue 8). Pure: text in, value or error out; the CLI reads and writes
//! the file (whole or not at all).
//!
//! A job embeds the scenario it was planned from (its text and SHA-256),
//! the command-line settings laid over it, the sorties (index, state,
//! points, mission files with their SHA-256) and each point's state. Later
//! commands of the operation (`upload --job`, and the flight-following
//! commands) read it; a job whose embedded scenario no longer matches its
//! hash, or whose mission file changed since it was written, is refused.

use crate::scenario::{self, Overrides, Problem, ScenarioError, SourceKind};
use serde::{Deserialize, Serialize};
use sha2::{Digest, Sha256};

/// The value of the `format` key.
pub const FORMAT: &str = "sprayplan-job";
/// The version this code writes and reads (area jobs add optional keys;
/// version 1 files read as before).
pub const VERSION: u32 = 1;
/// An area sortie whose last metre sprayed is this close to its end (metres
/// of strip) sprayed its whole interval.
pub const AREA_END_TOL_M: f64 = 0.01;

#[derive(Debug, thiserror::Error)]
pub enum JobError {
    #[error("not a job file: {0}")]
    Parse(String),
    #[error("`format` is {0:?}, not \"sprayplan-job\"")]
    Format(String),
    #[error("version {0} is not supported (this sprayplan reads version 1)")]
    Version(u32),
    #[error("the embedded scenario does not match its sha256 (the job file was edited)")]
    ScenarioHash,
    #[error("the embedded scenario: {0}")]
    Scenario(#[from] ScenarioError),
    #[error("{0}")]
    Invalid(String),
}

/// SHA-256 of `bytes` as lowercase hex.
pub fn sha256_hex(bytes: &[u8]) -> String {
    let digest = Sha256::digest(bytes);
    let mut s = String::with_capacity(64);
    for b in digest {
        s.push_str(&format!("{b:02x}"));
    }
    s
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum ScenarioKind {
    Json,
    Toml,
    GeoJson,
}

impl From<SourceKind> for ScenarioKind {
    fn from(k: SourceKind) -> Self {
        match k {
            SourceKind::Json => ScenarioKind::Json,
            SourceKind::Toml => ScenarioKind::Toml,
            SourceKind::GeoJson => ScenarioKind::GeoJson,
        }
    }
}

impl From<ScenarioKind> for SourceKind {
    fn from(k: ScenarioKind) -> Self {
        match k {
            ScenarioKind::Json => SourceKind::Json,
            ScenarioKind::Toml => SourceKind::Toml,
            ScenarioKind::GeoJson => SourceKind::GeoJson,
        }
    }
}

/// The scenario a job was planned from, as it was read.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct EmbeddedScenario {
    /// The path it was read from (for messages).
    pub file: String,
    pub kind: ScenarioKind,
    pub sha256: String,
    pub text: String,
}

/// Settings of the planning run beyond the scenario file.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Settings {
    /// Command-line overrides laid over the scenario.
    pub overrides: Overrides,
    /// `--max-items`, when given.
    pub max_items: Option<usize>,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum SortieState {
    /// Planned, not flown yet.
    Planned,
    /// Flown to its end.
    Flown,
    /// Ended early; its points not done are planned again.
    Interrupted,
    /// Not flown; its points moved into sorties planned later by `resume`.
    /// Never uploaded again.
    Superseded,
}

impl SortieState {
    pub fn name(self) -> &'static str {
        match self {
            SortieState::Planned => "planned",
            SortieState::Flown => "flown",
            SortieState::Interrupted => "interrupted",
            SortieState::Superseded => "superseded",
        }
    }
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum PointState {
    Planned,
    Done,
}

/// A mission file written for a sortie.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct JobFile {
    pub path: String,
    pub sha256: String,
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct JobSortie {
    /// From 1.
    pub index: usize,
    pub state: SortieState,
    /// Spray point ids in visiting order.
    pub points: Vec<String>,
    pub litres: f64,
    pub distance_m: f64,
    pub predicted_s: f64,
    pub items: usize,
    pub files: Vec<JobFile>,
    /// Flight time recorded by `watch` (arming to disarmed), seconds.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub flown_s: Option<f64>,
    /// An area sortie: the stretch of coverage path it sprays, and how far
    /// it sprayed (recorded by `watch`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub area: Option<AreaInterval>,
}

/// A place on an area job's coverage path.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct AreaPos {
    /// Metres along the whole coverage path.
    pub path_m: f64,
    /// The sprayed stretch (headland rings and swaths in flying order, from 0).
    pub swath: usize,
    /// Metres along that stretch.
    pub along_m: f64,
    /// Metres of strip sprayed before it (all sprayed stretches end to end).
    pub strip_m: f64,
}

/// The part of the coverage path an area sortie sprays.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct AreaInterval {
    pub from: AreaPos,
    pub to: AreaPos,
    /// The last metre sprayed, as `watch` saw it (absent: not recorded).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub sprayed_to: Option<AreaPos>,
}

/// An area job's whole coverage path.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct JobArea {
    /// Metres of strip in all (every sprayed stretch).
    pub strip_m: f64,
    /// Length of the whole coverage path, metres.
    pub path_m: f64,
    pub swath_m: f64,
    pub sprayable_ha: f64,
}

/// How much of an area job is sprayed.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct AreaProgress {
    /// Metres of strip sprayed (flown sorties whole, interrupted ones up to
    /// their last metre sprayed).
    pub sprayed_m: f64,
    pub total_m: f64,
    /// `sprayed_m` × swath, hectares.
    pub sprayed_ha: f64,
    /// The furthest metre of the coverage path sprayed, when any.
    pub last: Option<AreaPos>,
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct JobPoint {
    pub id: String,
    pub state: PointState,
    /// The sortie it is planned in (index).
    pub sortie: usize,
    /// When it was recorded done (free text from the recorder: vehicle time
    /// or UTC), `None` while planned.
    #[serde(default)]
    pub done_at: Option<String>,
}

/// A job file.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Job {
    pub format: String,
    pub version: u32,
    pub name: String,
    pub scenario: EmbeddedScenario,
    pub settings: Settings,
    /// The planner settings the job was planned with (the seed among them),
    /// for the reader; re-planning takes them from the scenario + settings.
    pub planner: serde_json::Value,
    pub job_time_s: f64,
    /// The sortie last uploaded by `upload --job`.
    #[serde(default)]
    pub last_uploaded: Option<usize>,
    pub sorties: Vec<JobSortie>,
    pub points: Vec<JobPoint>,
    /// An area job's coverage path (absent for spot jobs).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub area: Option<JobArea>,
}

impl Job {
    /// Reads a job file's text and checks its marker, version and the
    /// embedded scenario's hash.
    pub fn from_json(text: &str) -> Result<Job, JobError> {
        let de = &mut serde_json::Deserializer::from_str(text);
        let job: Job = serde_path_to_error::deserialize(de).map_err(|e| {
            let path = e.path().to_string();
            let inner = e.into_inner();
            JobError::Parse(if path == "." || path.is_empty() {
                format!("{inner}")
            } else {
                format!("{path}: {inner}")
            })
        })?;
        if job.format != FORMAT {
            return Err(JobError::Format(job.format));
        }
        if job.version != VERSION {
            return Err(JobError::Version(job.version));
        }
        if sha256_hex(job.scenario.text.as_bytes()) != job.scenario.sha256 {
            return Err(JobError::ScenarioHash);
        }
        job.check_consistent()?;
        Ok(job)
    }

    /// The job as pretty JSON with a final newline (stable key order).
    pub fn to_json(&self) -> String {
        let mut s = serde_json::to_string_pretty(self).unwrap_or_default();
        s.push('\n');
        s
    }

    /// The validated problem the job was planned from.
    pub fn problem(&self) -> Result<Problem, JobError> {
        Ok(scenario::parse(
            &self.scenario.text,
            self.scenario.kind.into(),
            &self.settings.overrides,
        )?)
    }

    /// Sortie `index` (from 1).
    pub fn sortie(&self, index: usize) -> Option<&JobSortie> {
        self.sorties.iter().find(|s| s.index == index)
    }

    /// Marks point `id` done at `at`; false when the job has no such point.
    pub fn mark_done(&mut self, id: &str, at: &str) -> bool {
        match self.points.iter_mut().find(|p| p.id == id) {
            Some(p) => {
                if p.state != PointState::Done {
                    p.state = PointState::Done;
                    p.done_at = Some(at.to_string());
                }
                true
            }
            None => false,
        }
    }

    /// Ids of the points not done, in the job's order of points.
    pub fn points_left(&self) -> Vec<String> {
        self.points
            .iter()
            .filter(|p| p.state != PointState::Done)
            .map(|p| p.id.clone())
            .collect()
    }

    /// Records the end of sortie `index`'s flight: `flown` when every one of
    /// its points is done (and an area sortie sprayed to its end), else
    /// `interrupted`.
    pub fn end_sortie(&mut self, index: usize, flown_s: Option<f64>) {
        let done: std::collections::BTreeSet<&str> = self
            .points
            .iter()
            .filter(|p| p.state == PointState::Done)
            .map(|p| p.id.as_str())
            .collect();
        if let Some(s) = self.sorties.iter_mut().find(|s| s.index == index) {
            let area_done = s.area.is_none_or(|a| {
                a.sprayed_to
                    .is_some_and(|t| t.strip_m >= a.to.strip_m - AREA_END_TOL_M)
            });
            s.state = if area_done && s.points.iter().all(|id| done.contains(id.as_str())) {
                SortieState::Flown
            } else {
                SortieState::Interrupted
            };
            if flown_s.is_some() {
                s.flown_s = flown_s;
            }
        }
    }

    /// After `resume` re-planned every point not done into `new` (indices
    /// after the last sortie): the sortie that was interrupted stays so,
    /// sorties not flown whose points moved are `superseded`, and each point
    /// left is in its new sortie.
    /// Area sorties not flown are superseded: `resume` re-plans the whole
    /// rest of the area (none is left when `new` holds only spots).
    pub fn append_replanned(&mut self, interrupted: Option<usize>, new: Vec<JobSortie>) {
        let moved: std::collections::BTreeMap<String, usize> = new
            .iter()
            .flat_map(|s| s.points.iter().map(move |id| (id.clone(), s.index)))
            .collect();
        for s in &mut self.sorties {
            if Some(s.index) == interrupted {
                s.state = SortieState::Interrupted;
            } else if s.state == SortieState::Planned
                && (s.points.iter().any(|id| moved.contains_key(id)) || s.area.is_some())
            {
                s.state = SortieState::Superseded;
            }
        }
        for p in &mut self.points {
            if let Some(&k) = moved.get(&p.id) {
                p.sortie = k;
            }
        }
        self.sorties.extend(new);
    }

    /// The part of the coverage path sortie `index` sprayed, as far as
    /// known: a flown sortie its whole interval, an interrupted one up to
    /// its recorded last metre (nothing when none was recorded), others
    /// nothing. `(from, to)` in strip metres.
    pub fn area_sprayed(&self, index: usize) -> Option<(AreaPos, AreaPos)> {
        let s = self.sortie(index)?;
        let a = s.area?;
        match s.state {
            SortieState::Flown => Some((a.from, a.to)),
            SortieState::Interrupted => a
                .sprayed_to
                .filter(|t| t.strip_m > a.from.strip_m)
                .map(|t| (a.from, t)),
            _ => None,
        }
    }

    /// How much of an area job is sprayed (`None` for a spot job).
    pub fn area_progress(&self) -> Option<AreaProgress> {
        let area = self.area?;
        let mut parts: Vec<(f64, f64, AreaPos)> = self
            .sorties
            .iter()
            .filter_map(|s| self.area_sprayed(s.index))
            .map(|(a, b)| (a.strip_m, b.strip_m, b))
            .collect();
        parts.sort_by(|x, y| x.0.total_cmp(&y.0));
        // the union of the sprayed intervals (a resumed sortie may repeat a bit)
        let mut sprayed = 0.0;
        let mut reach = f64::NEG_INFINITY;
        let mut last: Option<AreaPos> = None;
        for (a, b, end) in parts {
            let a = a.max(reach);
            if b > a {
                sprayed += b - a;
            }
            if b > reach {
                reach = b;
                last = Some(end);
            }
        }
        Some(AreaProgress {
            sprayed_m: sprayed,
            total_m: area.strip_m,
            sprayed_ha: sprayed * area.swath_m / 10_000.0,
            last,
        })
    }

    /// Where `resume` continues an area job: after the last metre sprayed
    /// of the sorties flown or interrupted, in metres of strip (0 when
    /// nothing was sprayed).
    pub fn area_resume_m(&self) -> f64 {
        self.area_progress()
            .and_then(|p| p.last)
            .map_or(0.0, |l| l.strip_m)
    }

    /// Records how far area sortie `index` sprayed (the furthest kept).
    pub fn record_area_sprayed(&mut self, index: usize, to: AreaPos) -> bool {
        match self
            .sorties
            .iter_mut()
            .find(|s| s.index == index)
            .and_then(|s| s.area.as_mut())
        {
            Some(a) => {
                let to = if to.strip_m > a.to.strip_m { a.to } else { to };
                if a.sprayed_to.is_none_or(|t| to.strip_m > t.strip_m) {
                    a.sprayed_to = Some(to);
                }
                true
            }
            None => false,
        }
    }

    /// The next sortie index (after the last).
    pub fn next_index(&self) -> usize {
        self.sorties.iter().map(|s| s.index).max().unwrap_or(0) + 1
    }

    /// The first sortie still `planned`.
    pub fn next_planned(&self) -> Option<&JobSortie> {
        self.sorties
            .iter()
            .find(|s| s.state == SortieState::Planned)
    }

    /// Every point in exactly one sortie, sortie indices unique, states
    /// that agree.
    fn check_consistent(&self) -> Result<(), JobError> {
        let mut seen = std::collections::BTreeSet::new();
        for s in &self.sorties {
            if !seen.insert(s.index) {
                return Err(JobError::Invalid(format!(
                    "sorties: index {} appears twice",
                    s.index
                )));
            }
        }
        let mut planned_in = std::collections::BTreeMap::new();
        for s in &self.sorties {
            for id in &s.points {
                planned_in.entry(id.as_str()).or_insert(s.index);
            }
        }
        let mut ids = std::collections::BTreeSet::new();
        for p in &self.points {
            if !ids.insert(p.id.as_str()) {
                return Err(JobError::Invalid(format!("points: {} appears twice", p.id)));
            }
            if !seen.contains(&p.sortie) {
                return Err(JobError::Invalid(format!(
                    "points: {} is in sortie {}, which the job does not have",
                    p.id, p.sortie
                )));
            }
        }
        if let Some(id) = planned_in.keys().find(|id| !ids.contains(*id)) {
            return Err(JobError::Invalid(format!(
                "sorties: point {id} has no entry in `points`"
            )));
        }
        if let Some(k) = self.last_uploaded.filter(|k| !seen.contains(k)) {
            return Err(JobError::Invalid(format!(
                "last_uploaded: sortie {k} does not exist"
            )));
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests;
