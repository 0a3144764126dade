//! What `sprayplan fields --json` prints: the exact shape of issue 18.

use super::{FieldSet, RateUnit};
use serde::Serialize;

#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Summary {
    pub file: String,
    pub format: &'static str,
    pub fields: Vec<FieldSummary>,
    pub notes: Vec<String>,
}

#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct FieldSummary {
    pub id: String,
    pub name: String,
    /// Geodesic, outer minus holes; `null` for a field without geometry.
    pub area_m2: Option<f64>,
    pub outer_vertices: usize,
    pub holes: usize,
    pub exclusions: Vec<ExclusionSummary>,
    pub zones: Vec<ZoneSummary>,
}

#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct ExclusionSummary {
    pub kind: &'static str,
    pub area_m2: f64,
}

#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct ZoneSummary {
    pub rate: f64,
    pub unit: RateUnit,
    pub area_m2: f64,
}

fn dm(x: f64) -> f64 {
    (x * 10.0).round() / 10.0
}

/// The summary of a read file; what each field ignores (headland,
/// guidance) joins the notes.
pub fn summary(file: &str, set: &FieldSet) -> Summary {
    let mut notes = set.notes.clone();
    let fields = set
        .fields
        .iter()
        .map(|f| {
            for i in &f.ignored {
                notes.push(format!("field {} ({}): ignores {i}", f.id, f.name));
            }
            FieldSummary {
                id: f.id.clone(),
                name: f.name.clone(),
                area_m2: f.area_m2().map(dm),
                outer_vertices: f.outer_vertices,
                holes: f.holes,
                exclusions: f
                    .exclusions
                    .iter()
                    .map(|e| ExclusionSummary {
                        kind: e.kind.name(),
                        area_m2: dm(super::geodesic_area_m2(&e.area)),
                    })
                    .collect(),
                zones: f
                    .zones
                    .iter()
                    .map(|z| ZoneSummary {
                        rate: z.rate,
                        unit: z.unit,
                        area_m2: dm(z.area_m2),
                    })
                    .collect(),
            }
        })
        .collect();
    Summary {
        file: file.to_string(),
        format: set.format.name(),
        fields,
        notes,
    }
}
