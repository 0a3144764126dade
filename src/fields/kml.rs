//! KML and KMZ: every Placemark holding a Polygon (directly or in a
//! MultiGeometry, in any Folder) is a field; coordinates are `lon,lat[,alt]`.
//! Rings left open are closed, self-crossing rings and AgOpenGPS coverage
//! patches are noted. A KMZ's main document is found by content (the KML
//! member with the most placemarks), not by the name `doc.kml`.

use super::area::{self, clean_ring, polygon, Ring};
use super::isoxml::{decode_xml, parse_xml};
use super::{Field, FieldSet, FieldsError, Format, LonLat, Vfs, ZipVfs};
use geo::MultiPolygon;
use roxmltree::Node;

fn child<'a, 'i>(n: Node<'a, 'i>, tag: &str) -> Option<Node<'a, 'i>> {
    n.children()
        .find(|c| c.is_element() && c.tag_name().name() == tag)
}

/// Parses a `<coordinates>` text into `[lon, lat]` points.
fn coordinates(file: &str, place: &str, text: &str) -> Result<Vec<LonLat>, FieldsError> {
    let norm = text.replace(", ", ",").replace(" ,", ",");
    let mut out = vec![];
    for (k, tuple) in norm.split_whitespace().enumerate() {
        let mut it = tuple.split(',');
        let lon = it.next().and_then(|s| s.trim().parse::<f64>().ok());
        let lat = it.next().and_then(|s| s.trim().parse::<f64>().ok());
        let (Some(lon), Some(lat)) = (lon, lat) else {
            return Err(FieldsError::invalid(
                file,
                format!("{place}, coordinate {}", k + 1),
                format!("{tuple:?} is not lon,lat[,alt]"),
            ));
        };
        if !lon.is_finite()
            || !lat.is_finite()
            || !(-180.0..=180.0).contains(&lon)
            || !(-90.0..=90.0).contains(&lat)
        {
            return Err(FieldsError::invalid(
                file,
                format!("{place}, coordinate {}", k + 1),
                format!("longitude {lon}, latitude {lat} is outside WGS84"),
            ));
        }
        out.push([lon, lat]);
    }
    Ok(out)
}

fn ring_of(
    file: &str,
    place: &str,
    boundary: Node,
    notes: &mut Vec<String>,
) -> Result<Option<(Ring, usize)>, FieldsError> {
    let Some(lr) = child(boundary, "LinearRing") else {
        return Ok(None);
    };
    let Some(c) = child(lr, "coordinates") else {
        return Ok(None);
    };
    let pts = coordinates(file, place, c.text().unwrap_or(""))?;
    let (ring, cl) = clean_ring(&pts);
    if !cl.closed_in_file && ring.len() >= 3 {
        notes.push(format!(
            "{file}: {place}: ring not closed in the file; closed"
        ));
    }
    if ring.len() < 3 {
        notes.push(format!(
            "{file}: {place}: fewer than 3 distinct vertices (no area)"
        ));
    } else if let Some((i, j)) = area::self_crossing(&ring) {
        notes.push(format!(
            "{file}: {place}: ring crosses itself (edges {i} and {j})"
        ));
    }
    Ok(Some((ring, cl.vertices)))
}

fn folder_path(n: Node) -> Vec<String> {
    let mut v: Vec<String> = n
        .ancestors()
        .filter(|a| a.is_element() && a.tag_name().name() == "Folder")
        .map(|f| {
            child(f, "name")
                .and_then(|x| x.text())
                .unwrap_or("")
                .trim()
                .to_string()
        })
        .collect();
    v.reverse();
    v
}

/// Reads KML text.
pub fn read_kml(file: &str, bytes: &[u8], format: Format) -> Result<FieldSet, FieldsError> {
    let mut notes = vec![];
    let text = decode_xml(file, bytes, &mut notes);
    let doc = parse_xml(file, &text)?;
    let root = doc.root_element();
    if root.tag_name().name() != "kml" {
        return Err(FieldsError::invalid(
            file,
            format!("root element <{}>", root.tag_name().name()),
            "not KML (expected <kml>)",
        ));
    }
    let mut fields = vec![];
    let mut coverage = 0;
    for (pi, pm) in doc
        .descendants()
        .filter(|n| n.is_element() && n.tag_name().name() == "Placemark")
        .enumerate()
    {
        let name = child(pm, "name")
            .and_then(|x| x.text())
            .unwrap_or("")
            .trim()
            .to_string();
        let polys: Vec<Node> = pm
            .descendants()
            .filter(|n| n.is_element() && n.tag_name().name() == "Polygon")
            .collect();
        if polys.is_empty() {
            continue;
        }
        let mut parts = vec![];
        // (area, vertices) of the largest outer ring so far.
        let mut largest = (f64::NEG_INFINITY, 0);
        let mut holes = 0;
        for (k, pg) in polys.iter().enumerate() {
            let place = format!("Placemark {} ({name:?}) polygon {k}", pi + 1);
            let Some(ob) = child(*pg, "outerBoundaryIs") else {
                notes.push(format!("{file}: {place}: no outer boundary; skipped"));
                continue;
            };
            let Some((outer, nv)) = ring_of(file, &place, ob, &mut notes)? else {
                notes.push(format!("{file}: {place}: no outer ring; skipped"));
                continue;
            };
            let a = area::signed_planar(&outer).abs();
            if a > largest.0 {
                largest = (a, nv);
            }
            let mut inner = vec![];
            for (h, ib) in pg
                .children()
                .filter(|c| c.is_element() && c.tag_name().name() == "innerBoundaryIs")
                .enumerate()
            {
                if let Some((r, _)) = ring_of(file, &format!("{place} hole {h}"), ib, &mut notes)? {
                    inner.push(r);
                }
            }
            holes += inner.len();
            parts.push(polygon(&outer, &inner));
        }
        if parts.is_empty() {
            continue;
        }
        let path = folder_path(pm);
        if path.last().map(String::as_str) == Some("Sections") {
            coverage += 1;
        }
        let id = pm
            .attribute("id")
            .map(str::to_string)
            .unwrap_or_else(|| format!("{}", fields.len() + 1));
        fields.push(Field {
            id,
            name,
            boundary: MultiPolygon(parts),
            outer_vertices: largest.1,
            holes,
            exclusions: vec![],
            zones: vec![],
            ignored: vec![],
        });
    }
    if coverage > 0 {
        notes.push(format!(
            "{file}: {coverage} placemark(s) under Folder \"Sections\" are AgOpenGPS worked-area coverage, not field boundaries"
        ));
    }
    Ok(FieldSet {
        format,
        fields,
        notes,
    })
}

/// Reads a KMZ: the KML member with the most placemarks is the main document.
pub fn read_kmz(file: &str, bytes: &[u8]) -> Result<FieldSet, FieldsError> {
    let z = ZipVfs::new(file, bytes.to_vec())?;
    let mut best: Option<(usize, String)> = None;
    for name in z.list() {
        if !name.to_ascii_lowercase().ends_with(".kml") {
            continue;
        }
        let data = z.read(&name)?;
        let text = String::from_utf8_lossy(&data);
        let n = text.matches("<Placemark").count();
        if best.as_ref().is_none_or(|(b, _)| n > *b) {
            best = Some((n, name));
        }
    }
    let Some((_, main)) = best else {
        return Err(FieldsError::NoField {
            file: file.to_string(),
            why: "the KMZ holds no .kml document".to_string(),
        });
    };
    let data = z.read(&main)?;
    let mut set = read_kml(&format!("{file}!{main}"), &data, Format::Kmz)?;
    set.notes.insert(
        0,
        format!("{file}: main document `{main}` (the KML member with the most placemarks)"),
    );
    Ok(set)
}
