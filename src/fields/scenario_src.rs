//! sprayplan's own scenario files (JSON, TOML, GeoJSON) as a field: the
//! boundary, obstacles as obstacle exclusions, no-spray zones as other
//! exclusions. A scenario that does not validate is refused with the
//! scenario layer's message.

use super::area::polygon;
use super::{Exclusion, ExclusionKind, Field, FieldSet, FieldsError, Format, LonLat};
use crate::geodesy::LocalFrame;
use crate::geom::Pt;
use crate::scenario::{self, model::Shape, SourceKind};
use geo::MultiPolygon;

pub fn read(file: &str, bytes: &[u8]) -> Result<FieldSet, FieldsError> {
    let text = String::from_utf8_lossy(bytes).to_string();
    let kind = SourceKind::from_path(file.as_ref(), &text);
    let p = scenario::parse(&text, kind, &scenario::Overrides::default())
        .map_err(|e| FieldsError::invalid(file, "scenario", e.to_string()))?;
    let frame = LocalFrame::new(p.origin);
    let ll = |pts: &[Pt]| -> Vec<LonLat> {
        pts.iter()
            .map(|q| {
                let (lat, lon) = frame.pt_to_latlon(*q);
                [lon, lat]
            })
            .collect()
    };
    let mut exclusions = vec![];
    for o in &p.obstacles {
        let ring = match &o.shape {
            Shape::Polygon(r) => ll(r),
            _ => continue,
        };
        exclusions.push(Exclusion {
            kind: ExclusionKind::Obstacle,
            name: Some(o.id.clone()),
            area: MultiPolygon(vec![polygon(&ring, &[])]),
        });
    }
    if let Some(a) = &p.area {
        for z in &a.no_spray {
            exclusions.push(Exclusion {
                kind: ExclusionKind::Other,
                name: Some(z.id.clone()),
                area: MultiPolygon(vec![polygon(&ll(&z.ring), &[])]),
            });
        }
    }
    let outer = ll(&p.field);
    Ok(FieldSet {
        format: if kind == SourceKind::GeoJson {
            Format::Geojson
        } else {
            Format::Scenario
        },
        fields: vec![Field {
            id: "1".to_string(),
            name: p.name.clone(),
            outer_vertices: outer.len(),
            boundary: MultiPolygon(vec![polygon(&outer, &[])]),
            holes: 0,
            exclusions,
            zones: vec![],
            ignored: vec![],
        }],
        notes: vec![],
    })
}
