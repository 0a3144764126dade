//! GeoTIFF zone / rate rasters (a prescription map as a raster): one band,
//! nodata outside the field. Read through the terrain layer's GeoTIFF
//! reader (`tiff` + GeoKeys); the grid's EPSG code goes to WGS84 through the
//! EPSG table and `proj4rs`, as a Shapefile's `.prj` does.
//!
//! - The field is the raster's data cells (every cell that is not nodata),
//!   traced along the cell edges into rings (cells touching only at a
//!   corner are apart), straight runs merged.
//! - A band of whole numbers with at most [`MAX_CLASSES`] distinct values is
//!   a zone map: each value is a zone (unit `zone`, its rate the value), its
//!   cells traced the same way. A band of other values (yield, NDVI, a
//!   continuous rate map) is no prescription: the field's outline only,
//!   said in a note; unless read as rates (a rate step given,
//!   [`ReadOptions::rate_step`]): then its classes (see [`super::classes`])
//!   are zones in L/ha, traced the same way.

use super::area::{self, Ring};
use super::classes::{self, RateStep};
use super::shp::{crs_from_epsg, crs_from_projstring, to_wgs84, Crs};
use super::{Field, FieldSet, FieldsError, Format, LonLat, RateUnit, ReadOptions, Zone};
use crate::terrain::{read_geotiff_raster, Raster, RasterCrs};
use geo::{MultiPolygon, Polygon};

/// The most distinct values a zone map holds.
pub const MAX_CLASSES: usize = 64;

const NONE: u32 = u32::MAX;
/// GeoTIFF's "user-defined" code: the CRS is spelt out by other GeoKeys.
const USER_DEFINED: u16 = 32767;

/// A user-defined projected CRS read from its ProjectionGeoKey, as GDAL and
/// ArcGIS write one: a UTM zone (EPSG projection codes 16001-16060 north,
/// 16101-16160 south) on the ellipsoid its GeoKeys give (GRS80 / WGS84
/// whose datums, GDA94 and the like, agree with WGS84 within a metre or
/// two, taken as WGS84 and said in a note).
fn user_defined(file: &str, r: &Raster, notes: &mut Vec<String>) -> Result<Crs, FieldsError> {
    let (zone, south) = match r.projection {
        Some(p @ 16001..=16060) => (p - 16000, false),
        Some(p @ 16101..=16160) => (p - 16100, true),
        Some(p) => {
            return Err(FieldsError::invalid(
                file,
                "GeoKeys",
                format!("a user-defined projected CRS with ProjectionGeoKey {p}: only UTM zones (16001-16060, 16101-16160) are read"),
            ))
        }
        None => {
            return Err(FieldsError::invalid(
                file,
                "GeoKeys",
                "a user-defined projected CRS without its ProjectionGeoKey",
            ))
        }
    };
    let ellps = match r.ellipsoid {
        Some((a, inv_f)) if a == 6_378_137.0 && (inv_f - 298.257_222_101).abs() < 1e-6 => "GRS80",
        Some((a, inv_f)) if a == 6_378_137.0 && (inv_f - 298.257_223_563).abs() < 1e-6 => "WGS84",
        None => "WGS84",
        Some((a, inv_f)) => {
            return Err(FieldsError::invalid(
                file,
                "GeoKeys",
                format!("a user-defined CRS on an ellipsoid of semi-major axis {a} m, inverse flattening {inv_f}: only GRS80 and WGS84 are read"),
            ))
        }
    };
    let projstr = format!(
        "+proj=utm +zone={zone}{} +ellps={ellps} +towgs84=0,0,0,0,0,0,0 +units=m +no_defs",
        if south { " +south" } else { "" }
    );
    notes.push(format!(
        "{file}: a user-defined CRS (ProjectionGeoKey {}): UTM zone {zone}{} on {ellps}, its datum taken as WGS84",
        r.projection.unwrap_or(0),
        if south { "S" } else { "N" }
    ));
    crs_from_projstring(file, "GeoKeys", &projstr, notes)
}

pub fn read(file: &str, bytes: &[u8], opt: &ReadOptions) -> Result<FieldSet, FieldsError> {
    let r = read_geotiff_raster(file, bytes)
        .map_err(|e| FieldsError::invalid(file, "GeoTIFF", e.to_string()))?;
    let mut notes = vec![];
    let crs = match r.crs {
        RasterCrs::Projected(USER_DEFINED) => user_defined(file, &r, &mut notes)?,
        RasterCrs::Geographic(c) | RasterCrs::Projected(c) => crs_from_epsg(file, c, &mut notes)?,
    };
    let valid: Vec<bool> = r.values.iter().map(|v| !v.is_nan()).collect();
    let cells = valid.iter().filter(|v| **v).count();
    if cells == 0 {
        return Err(FieldsError::NoField {
            file: file.to_string(),
            why: "every cell of the raster is nodata".to_string(),
        });
    }
    let place = |pt: [f64; 2]| -> Result<LonLat, FieldsError> {
        to_wgs84(file, &crs, pt[0], pt[1], &|| {
            format!("raster cell corner ({}, {})", pt[0], pt[1])
        })
    };
    let mut classes: Vec<f32> = r.values.iter().copied().filter(|v| !v.is_nan()).collect();
    let whole = classes.iter().all(|v| v.fract() == 0.0);
    classes.sort_by(f32::total_cmp);
    classes.dedup();
    let zone_map = whole && classes.len() <= MAX_CLASSES;
    let (lo, hi) = (
        f64::from(classes.first().copied().unwrap_or(0.0)),
        f64::from(classes.last().copied().unwrap_or(0.0)),
    );
    let step = match opt.rate_step {
        Some(s) if !zone_map => Some(classes::step_for(s, lo, hi)),
        _ => None,
    };
    if let Some(step) = step {
        let how = match opt.rate_step {
            Some(RateStep::Given(_)) => "--rate-step".to_string(),
            _ => format!(
                "the default step: 1, 2, 2.5 or 5 × 10^k, at most {} classes over the range; --rate-step sets it",
                classes::AUTO_CLASSES
            ),
        };
        notes.push(format!(
            "{file}: {} distinct values from {lo} to {hi} read as rates in L/ha, classed by rounding to a {step} L/ha step ({how}); each class's rate is the area-weighted mean of its cells (the raster's litres kept); regions under {} m² merged into the neighbouring class they share the most border with",
            classes.len(),
            opt.min_zone_m2
        ));
    } else if zone_map {
        notes.push(format!(
            "{file}: {} zone values ({}) read as zones, unit `zone` (a raster gives no rate unit)",
            classes.len(),
            classes
                .iter()
                .map(|c| c.to_string())
                .collect::<Vec<_>>()
                .join(", ")
        ));
    } else {
        notes.push(format!(
            "{file}: {} distinct values from {lo} to {hi}: not a zone map (whole numbers, at most {MAX_CLASSES}); the data cells' outline only, no zones (a rate map: --rate-step L/ha or --zone-rates L/ha classes it into rate zones)",
            classes.len()
        ));
    }
    let stem = file
        .rsplit('/')
        .next()
        .unwrap_or(file)
        .rsplit_once('.')
        .map_or(file, |(s, _)| s)
        .to_string();
    let parts = components(r.width, r.height, &valid);
    if parts.len() > 1 {
        notes.push(format!(
            "{file}: the data cells make {} separate parts (cells touching only at a corner are apart): each a field, the largest first",
            parts.len()
        ));
    }
    let mut fields = Vec::with_capacity(parts.len());
    for (k, part) in parts.iter().enumerate() {
        // the part's bounding window of cells, traced on its own
        let (c0, r0, w, h) = (part.c0, part.r0, part.c1 - part.c0, part.r1 - part.r0);
        let mask: Vec<bool> = part_mask(part, r.width, |_| true);
        let corner = |i: i64, j: i64| {
            place([
                r.x0 + ((i + c0 as i64) as f64 - 0.5) * r.dx,
                r.y0 + ((j + r0 as i64) as f64 - 0.5) * r.dy,
            ])
        };
        let boundary = trace_cells(w, h, &mask, &corner)?;
        let mut zones = vec![];
        if let Some(step) = step {
            // a cell's area: its row's cell at the part's middle column
            let mid = (w / 2) as i64;
            let mut row_m2 = vec![0.0; h];
            for (j, a) in row_m2.iter_mut().enumerate() {
                let j = j as i64;
                let ring: Vec<LonLat> = [
                    (mid, j),
                    (mid + 1, j),
                    (mid + 1, j + 1),
                    (mid, j + 1),
                    (mid, j),
                ]
                .iter()
                .map(|&(i, j)| corner(i, j))
                .collect::<Result<_, _>>()?;
                *a = area::geodesic_area_m2(&MultiPolygon(vec![area::polygon(&ring, &[])]));
            }
            let local = |i: usize| (i / r.width - r0) * w + (i % r.width - c0);
            let cells: Vec<usize> = part.cells.iter().map(|&i| local(i)).collect();
            let value = |l: usize| f64::from(r.values[(l / w + r0) * r.width + l % w + c0]);
            let weight = |l: usize| row_m2[l / w];
            let c = classes::classify(w, &cells, &value, &weight, step, opt.min_zone_m2);
            if c.merged > 0 {
                notes.push(format!(
                    "{file}: part {}: {} region(s) under {} m² merged into a neighbouring class; {} classes",
                    k + 1,
                    c.merged,
                    opt.min_zone_m2,
                    c.classes.len()
                ));
            }
            let decimals = (2.0 - step.log10().floor()).max(0.0) as usize;
            for cl in &c.classes {
                let mut mask = vec![false; w * h];
                for &l in &cl.cells {
                    mask[l] = true;
                }
                let mp = trace_cells(w, h, &mask, &corner)?;
                let rate: f64 = format!("{:.*}", decimals, cl.rate)
                    .parse()
                    .unwrap_or(cl.rate);
                let half = 0.5 * step;
                let centre = cl.index as f64 * step;
                zones.push(Zone {
                    name: format!(
                        "class {} ({}..{} L/ha)",
                        cl.index,
                        centre - half,
                        centre + half
                    ),
                    rate,
                    unit: RateUnit::LitresPerHa,
                    area_m2: area::geodesic_area_m2(&mp),
                    area: mp,
                    traced: true,
                });
            }
        } else if zone_map {
            for c in &classes {
                let mask = part_mask(part, r.width, |i| r.values[i] == *c);
                if !mask.iter().any(|m| *m) {
                    continue;
                }
                let mp = trace_cells(w, h, &mask, &corner)?;
                zones.push(Zone {
                    name: format!("value {c}"),
                    rate: f64::from(*c),
                    unit: RateUnit::Zone,
                    area_m2: area::geodesic_area_m2(&mp),
                    area: mp,
                    traced: true,
                });
            }
        }
        let main = boundary
            .0
            .iter()
            .max_by(|a, b| area::planar_abs(a).total_cmp(&area::planar_abs(b)));
        let outer_vertices = main.map_or(0, |p| p.exterior().0.len().saturating_sub(1));
        let holes = boundary.0.iter().map(|p| p.interiors().len()).sum();
        fields.push(Field {
            id: (k + 1).to_string(),
            name: if parts.len() > 1 {
                format!("{stem} part {}", k + 1)
            } else {
                stem.clone()
            },
            boundary,
            outer_vertices,
            holes,
            exclusions: vec![],
            zones,
            ignored: vec![],
        });
    }
    Ok(FieldSet {
        format: Format::Geotiff,
        fields,
        notes,
    })
}

/// A connected part of a raster's data cells (edge neighbours; cells
/// touching only at a corner are apart): its cells and their window.
struct Part {
    cells: Vec<usize>,
    c0: usize,
    r0: usize,
    c1: usize,
    r1: usize,
}

/// The part's cells where `keep` holds, as a mask over its window.
fn part_mask(p: &Part, width: usize, keep: impl Fn(usize) -> bool) -> Vec<bool> {
    let (w, h) = (p.c1 - p.c0, p.r1 - p.r0);
    let mut m = vec![false; w * h];
    for &i in &p.cells {
        if keep(i) {
            let (row, c) = (i / width, i % width);
            m[(row - p.r0) * w + (c - p.c0)] = true;
        }
    }
    m
}

/// The connected parts of `mask` (a `w` x `h` grid, row by row), the
/// largest first (then by their first cell).
fn components(w: usize, h: usize, mask: &[bool]) -> Vec<Part> {
    let mut seen = vec![false; mask.len()];
    let mut parts = vec![];
    for start in 0..mask.len() {
        if !mask[start] || seen[start] {
            continue;
        }
        let mut p = Part {
            cells: vec![],
            c0: usize::MAX,
            r0: usize::MAX,
            c1: 0,
            r1: 0,
        };
        let mut stack = vec![start];
        seen[start] = true;
        while let Some(i) = stack.pop() {
            let (row, c) = (i / w, i % w);
            p.cells.push(i);
            p.c0 = p.c0.min(c);
            p.r0 = p.r0.min(row);
            p.c1 = p.c1.max(c + 1);
            p.r1 = p.r1.max(row + 1);
            let mut visit = |j: usize| {
                if mask[j] && !seen[j] {
                    seen[j] = true;
                    stack.push(j);
                }
            };
            if c > 0 {
                visit(i - 1);
            }
            if c + 1 < w {
                visit(i + 1);
            }
            if row > 0 {
                visit(i - w);
            }
            if row + 1 < h {
                visit(i + w);
            }
        }
        parts.push(p);
    }
    parts.sort_by_key(|p| std::cmp::Reverse(p.cells.len()));
    parts
}

/// The cells of a `w` × `h` grid (row by row) where `mask` holds, as
/// polygons with holes: traced along the cell edges (cells touching only at
/// a corner are apart), straight runs merged, each cell corner `(i, j)`
/// (column, row) placed by `corner`.
pub(super) fn trace_cells(
    w: usize,
    h: usize,
    mask: &[bool],
    corner_at: &dyn Fn(i64, i64) -> Result<LonLat, FieldsError>,
) -> Result<MultiPolygon<f64>, FieldsError> {
    let at = |c: isize, row: isize| -> bool {
        c >= 0
            && row >= 0
            && (c as usize) < w
            && (row as usize) < h
            && mask
                .get(row as usize * w + c as usize)
                .copied()
                .unwrap_or(false)
    };
    let cw = w + 1;
    let corner = |i: usize, j: usize| (j * cw + i) as u32;
    // directed edges around each cell (index space, rows down: the cells on
    // the right of the way), at most two leaving a corner
    let mut from: Vec<u32> = vec![];
    let mut to: Vec<u32> = vec![];
    let mut out: Vec<[u32; 2]> = vec![[NONE, NONE]; cw * (h + 1)];
    let mut add = |a: u32, b: u32| {
        let id = from.len() as u32;
        from.push(a);
        to.push(b);
        if let Some(slot) = out.get_mut(a as usize) {
            if slot[0] == NONE {
                slot[0] = id;
            } else {
                slot[1] = id;
            }
        }
    };
    for row in 0..h {
        for c in 0..w {
            let (ci, ri) = (c as isize, row as isize);
            if !at(ci, ri) {
                continue;
            }
            if !at(ci, ri - 1) {
                add(corner(c, row), corner(c + 1, row));
            }
            if !at(ci + 1, ri) {
                add(corner(c + 1, row), corner(c + 1, row + 1));
            }
            if !at(ci, ri + 1) {
                add(corner(c + 1, row + 1), corner(c, row + 1));
            }
            if !at(ci - 1, ri) {
                add(corner(c, row + 1), corner(c, row));
            }
        }
    }
    let xy = |k: u32| -> (i64, i64) { (i64::from(k) % cw as i64, i64::from(k) / cw as i64) };
    let dir = |e: usize| -> (i64, i64) {
        let (a, b) = (xy(from[e]), xy(to[e]));
        (b.0 - a.0, b.1 - a.1)
    };
    let mut used = vec![false; from.len()];
    let mut rings: Vec<Vec<(i64, i64)>> = vec![];
    for start in 0..from.len() {
        if used[start] {
            continue;
        }
        let mut ring = vec![];
        let mut e = start;
        loop {
            used[e] = true;
            ring.push(xy(from[e]));
            let d = dir(e);
            let slots = out.get(to[e] as usize).copied().unwrap_or([NONE, NONE]);
            let free: Vec<usize> = slots
                .iter()
                .filter(|s| **s != NONE && !used[**s as usize])
                .map(|s| *s as usize)
                .collect();
            // at a corner two regions touch: turn towards the cells (right,
            // rows down), keeping corner-touching cells apart
            let right = (-d.1, d.0);
            let next = match free.as_slice() {
                [] => None,
                [one] => Some(*one),
                many => many
                    .iter()
                    .copied()
                    .find(|n| dir(*n) == right)
                    .or(many.first().copied()),
            };
            match next {
                Some(n) => e = n,
                None => break,
            }
        }
        // merge straight runs
        let n = ring.len();
        let kept: Vec<(i64, i64)> = (0..n)
            .filter(|&k| {
                let p = ring[(k + n - 1) % n];
                let q = ring[k];
                let s = ring[(k + 1) % n];
                (q.0 - p.0) * (s.1 - q.1) - (q.1 - p.1) * (s.0 - q.0) != 0
            })
            .map(|k| ring[k])
            .collect();
        if kept.len() >= 3 {
            rings.push(kept);
        }
    }
    // index-space signed area: outer rings one way round, holes the other
    let signed = |ring: &[(i64, i64)]| -> i64 {
        let n = ring.len();
        (0..n)
            .map(|k| {
                let (a, b) = (ring[k], ring[(k + 1) % n]);
                a.0 * b.1 - b.0 * a.1
            })
            .sum()
    };
    let to_geo = |ring: &[(i64, i64)]| -> Result<Ring, FieldsError> {
        ring.iter().map(|&(i, j)| corner_at(i, j)).collect()
    };
    let mut outers: Vec<(Ring, [i64; 4], Vec<Ring>)> = vec![];
    let mut holes: Vec<(Vec<(i64, i64)>, Ring)> = vec![];
    for ring in &rings {
        let g = to_geo(ring)?;
        if signed(ring) > 0 {
            let bb = ring
                .iter()
                .fold([i64::MAX, i64::MAX, i64::MIN, i64::MIN], |b, p| {
                    [b[0].min(p.0), b[1].min(p.1), b[2].max(p.0), b[3].max(p.1)]
                });
            outers.push((g, bb, vec![]));
        } else {
            holes.push((ring.clone(), g));
        }
    }
    for (idx, g) in holes {
        // the smallest outer ring around the hole's first corner
        let p = idx[0];
        let probe = g[0];
        let owner = outers
            .iter()
            .enumerate()
            .filter(|(_, o)| o.1[0] <= p.0 && p.0 <= o.1[2] && o.1[1] <= p.1 && p.1 <= o.1[3])
            .filter(|(_, o)| area::inside(probe, &o.0) || o.0.contains(&probe))
            .min_by_key(|(_, o)| (o.1[2] - o.1[0]) * (o.1[3] - o.1[1]))
            .map(|(k, _)| k);
        if let Some(k) = owner {
            if let Some(o) = outers.get_mut(k) {
                o.2.push(g);
            }
        }
    }
    Ok(MultiPolygon(
        outers
            .into_iter()
            .map(|(o, _, hs)| area::polygon(&o, &hs))
            .collect::<Vec<Polygon<f64>>>(),
    ))
}
