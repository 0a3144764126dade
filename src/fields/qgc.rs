//! QGroundControl `.plan` polygons: survey and structure-scan polygons and
//! inclusion geofence polygons are fields; exclusion geofence polygons are
//! exclusions of the field they lie in. Points are `[lat, lon]`.

use super::area::{self, clean_ring, polygon, Ring};
use super::{Exclusion, ExclusionKind, Field, FieldSet, FieldsError, Format};
use geo::MultiPolygon;
use serde_json::Value;

fn ring(file: &str, place: &str, v: &Value) -> Result<(Ring, usize), FieldsError> {
    let arr = v
        .as_array()
        .ok_or_else(|| FieldsError::invalid(file, place, "polygon is not a list"))?;
    let mut pts = vec![];
    for (k, p) in arr.iter().enumerate() {
        let ll = p
            .as_array()
            .and_then(|a| Some([a.first()?.as_f64()?, a.get(1)?.as_f64()?]));
        let Some([lat, lon]) = ll else {
            return Err(FieldsError::invalid(
                file,
                format!("{place}[{k}]"),
                "is not [lat, lon]",
            ));
        };
        if !(-90.0..=90.0).contains(&lat) || !(-180.0..=180.0).contains(&lon) {
            return Err(FieldsError::invalid(
                file,
                format!("{place}[{k}]"),
                format!("latitude {lat}, longitude {lon} is outside WGS84"),
            ));
        }
        pts.push([lon, lat]);
    }
    let (r, c) = clean_ring(&pts);
    Ok((r, c.vertices))
}

pub fn read(file: &str, bytes: &[u8]) -> Result<FieldSet, FieldsError> {
    let mut notes = vec![];
    let text = String::from_utf8_lossy(bytes);
    let text = text.trim_start_matches('\u{feff}');
    let v: Value = serde_json::from_str(text).map_err(|e| {
        FieldsError::invalid(
            file,
            format!("line {}, column {}", e.line(), e.column()),
            e.to_string(),
        )
    })?;
    if v.get("fileType").and_then(Value::as_str) != Some("Plan") {
        return Err(FieldsError::invalid(
            file,
            "fileType",
            "not a QGroundControl plan (fileType \"Plan\")",
        ));
    }
    let mut fields = vec![];
    let empty = vec![];
    let items = v
        .pointer("/mission/items")
        .and_then(Value::as_array)
        .unwrap_or(&empty);
    for (i, it) in items.iter().enumerate() {
        if it.get("type").and_then(Value::as_str) != Some("ComplexItem") {
            continue;
        }
        let kind = it
            .get("complexItemType")
            .and_then(Value::as_str)
            .unwrap_or("?");
        let place = format!("mission.items[{i}] ({kind})");
        match kind {
            "survey" | "StructureScan" => {
                let Some(pv) = it.get("polygon") else {
                    notes.push(format!("{file}: {place}: no polygon"));
                    continue;
                };
                let (r, nv) = ring(file, &format!("{place}.polygon"), pv)?;
                if r.len() < 3 {
                    notes.push(format!(
                        "{file}: {place}: polygon of {} vertices; skipped",
                        r.len()
                    ));
                    continue;
                }
                if let Some((a, b)) = area::self_crossing(&r) {
                    notes.push(format!(
                        "{file}: {place}: polygon crosses itself (edges {a} and {b})"
                    ));
                }
                fields.push(Field {
                    id: format!("item{i}"),
                    name: format!("{kind} {i}"),
                    boundary: MultiPolygon(vec![polygon(&r, &[])]),
                    outer_vertices: nv,
                    holes: 0,
                    exclusions: vec![],
                    zones: vec![],
                    ignored: vec![],
                });
            }
            _ => notes.push(format!(
                "{file}: {place}: a {kind} follows a line, it has no area polygon; skipped"
            )),
        }
    }
    let polys = v
        .pointer("/geoFence/polygons")
        .and_then(Value::as_array)
        .unwrap_or(&empty);
    let mut exclusions = vec![];
    for (k, p) in polys.iter().enumerate() {
        let place = format!("geoFence.polygons[{k}]");
        let Some(pv) = p.get("polygon") else { continue };
        let (r, nv) = ring(file, &format!("{place}.polygon"), pv)?;
        if r.len() < 3 {
            continue;
        }
        if p.get("inclusion").and_then(Value::as_bool).unwrap_or(true) {
            fields.push(Field {
                id: format!("fence{k}"),
                name: format!("geofence {k}"),
                boundary: MultiPolygon(vec![polygon(&r, &[])]),
                outer_vertices: nv,
                holes: 0,
                exclusions: vec![],
                zones: vec![],
                ignored: vec![],
            });
        } else {
            exclusions.push(r);
        }
    }
    for r in exclusions {
        match fields.iter_mut().find(|f| {
            f.main_polygon()
                .is_some_and(|p| area::ring_inside(&r, &area::ring_of(p.exterior())))
        }) {
            Some(f) => f.exclusions.push(Exclusion {
                kind: ExclusionKind::Other,
                name: Some("exclusion geofence".to_string()),
                area: MultiPolygon(vec![polygon(&r, &[])]),
            }),
            None => notes.push(format!(
                "{file}: an exclusion geofence lies in no field; ignored"
            )),
        }
    }
    Ok(FieldSet {
        format: Format::QgcPlan,
        fields,
        notes,
    })
}
