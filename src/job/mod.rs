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
/// The version this code writes and reads.
pub const VERSION: u32 = 1;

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
    /// its points is done, else `interrupted`.
    pub fn end_sortie(&mut self, index: usize, flown_s: Option<f64>) {
        let done: std::collections::BTreeSet<&str> = self
            .points
            .iter()
            .filter(|p| p.state == PointState::Done)
            .map(|p| p.id.as_str())
            .collect();
        if let Some(s) = self.sorties.iter_mut().find(|s| s.index == index) {
            s.state = if s.points.iter().all(|id| done.contains(id.as_str())) {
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
    pub fn append_replanned(&mut self, interrupted: Option<usize>, new: Vec<JobSortie>) {
        let moved: std::collections::BTreeMap<String, usize> = new
            .iter()
            .flat_map(|s| s.points.iter().map(move |id| (id.clone(), s.index)))
            .collect();
        for s in &mut self.sorties {
            if Some(s.index) == interrupted {
                s.state = SortieState::Interrupted;
            } else if s.state == SortieState::Planned
                && s.points.iter().any(|id| moved.contains_key(id))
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
