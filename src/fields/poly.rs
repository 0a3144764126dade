//! ArduPilot / MAVProxy fence text and Mission Planner `.poly` text: one
//! `lat lon` pair a line (spaces, tabs or a comma between), `#` comments.
//! A fence file's first line is its return point and its last line repeats
//! the first polygon vertex; a `.poly` is vertices only. Which one a file
//! is, and why, is a note.

use super::area::{self, clean_ring, polygon};
use super::{Field, FieldSet, FieldsError, Format, LonLat};
use geo::MultiPolygon;

pub fn read(file: &str, bytes: &[u8]) -> Result<FieldSet, FieldsError> {
    let mut notes = vec![];
    if bytes.contains(&0) {
        return Err(FieldsError::invalid(
            file,
            "content",
            "binary data, not fence or poly text",
        ));
    }
    let text = String::from_utf8_lossy(bytes);
    let text = match text.strip_prefix('\u{feff}') {
        Some(t) => {
            notes.push(format!("{file}: dropped a UTF-8 byte-order mark"));
            t.to_string()
        }
        None => text.to_string(),
    };
    let mut pts: Vec<LonLat> = vec![];
    for (n, line) in text.lines().enumerate() {
        let l = line.trim();
        if l.is_empty() || l.starts_with('#') {
            continue;
        }
        let nums: Vec<&str> = l
            .split(|c: char| c.is_whitespace() || c == ',')
            .filter(|s| !s.is_empty())
            .collect();
        let parsed: Vec<f64> = nums.iter().filter_map(|s| s.parse::<f64>().ok()).collect();
        if nums.len() < 2 || parsed.len() != nums.len() {
            return Err(FieldsError::invalid(
                file,
                format!("line {}", n + 1),
                format!(
                    "{:?} is not `lat lon`",
                    l.chars().take(60).collect::<String>()
                ),
            ));
        }
        let (lat, lon) = (parsed[0], parsed[1]);
        if !(-90.0..=90.0).contains(&lat) || !(-180.0..=180.0).contains(&lon) {
            return Err(FieldsError::invalid(
                file,
                format!("line {}", n + 1),
                format!("latitude {lat}, longitude {lon} is outside WGS84"),
            ));
        }
        pts.push([lon, lat]);
    }
    let n = pts.len();
    let fence = n >= 5 && pts[n - 1] == pts[1] && pts[0] != pts[1];
    let (format, ring_pts, return_point) = if fence {
        notes.push(format!(
            "{file}: read as an ArduPilot fence: line 1 is the return point, the last line repeats the first vertex"
        ));
        (Format::Fence, pts[1..].to_vec(), Some(pts[0]))
    } else {
        notes.push(format!(
            "{file}: read as a Mission Planner .poly: every line is a vertex"
        ));
        (Format::Poly, pts.clone(), None)
    };
    let (ring, c) = clean_ring(&ring_pts);
    if ring.len() < 3 {
        return Err(FieldsError::NoField {
            file: file.to_string(),
            why: format!("{} distinct vertices, a polygon needs 3", ring.len()),
        });
    }
    if !c.closed_in_file {
        notes.push(format!("{file}: ring not closed in the file; closed"));
    }
    if let Some((i, j)) = area::self_crossing(&ring) {
        notes.push(format!("{file}: ring crosses itself (edges {i} and {j})"));
    }
    if let Some(rp) = return_point {
        if !area::inside(rp, &ring) {
            notes.push(format!("{file}: the return point lies outside the fence"));
        }
    }
    let stem = file.rsplit('/').next().unwrap_or(file);
    let stem = stem.rsplit_once('.').map(|(s, _)| s).unwrap_or(stem);
    Ok(FieldSet {
        format,
        fields: vec![Field {
            id: "1".to_string(),
            name: stem.to_string(),
            boundary: MultiPolygon(vec![polygon(&ring, &[])]),
            outer_vertices: c.vertices,
            holes: 0,
            exclusions: vec![],
            zones: vec![],
            ignored: vec![],
        }],
        notes,
    })
}
