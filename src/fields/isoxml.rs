//! ISO 11783-10 TaskData (ISOXML 3.x and 4.x): partfields (PFD) with their
//! boundary (PLN type 1: LSG type 1 exterior, type 2 interior rings),
//! exclusions (PLN 3..8, 11), headland and guidance (listed as ignored), and
//! tasks (TSK) whose treatment zones (TZN: PLN type 2 polygons, PDV rates)
//! and grids (GRD type 1: a TZN code per cell; type 2: an int32 per cell for
//! each PDV of TZN `J`) are the field's prescription.
//!
//! External files (XFR → an XFC document), grids' `.BIN` and `LINKLIST.XML`
//! are found beside the main file whatever their case. PNT `C` is the
//! latitude, `D` the longitude.

use super::area::{self, clean_ring, polygon, Ring};
use super::{
    Exclusion, ExclusionKind, Field, FieldSet, FieldsError, Format, LonLat, RateUnit, Vfs, Zone,
};
use geo::{MultiPolygon, Polygon};
use roxmltree::{Document, Node};
use std::collections::BTreeMap;

/// Decodes XML bytes: drops a UTF-8 byte-order mark (noted), reads UTF-8,
/// or Latin-1 when the bytes are not UTF-8 (noted).
pub fn decode_xml(file: &str, bytes: &[u8], notes: &mut Vec<String>) -> String {
    let b = match bytes.strip_prefix(b"\xEF\xBB\xBF") {
        Some(rest) => {
            notes.push(format!("{file}: dropped a UTF-8 byte-order mark"));
            rest
        }
        None => bytes,
    };
    match std::str::from_utf8(b) {
        Ok(s) => s.to_string(),
        Err(_) => {
            notes.push(format!("{file}: not UTF-8, read as Latin-1"));
            b.iter().map(|&c| c as char).collect()
        }
    }
}

/// Parses XML text, mapping a syntax error to its line and column.
pub fn parse_xml<'a>(file: &str, text: &'a str) -> Result<Document<'a>, FieldsError> {
    let opt = roxmltree::ParsingOptions {
        allow_dtd: true,
        ..Default::default()
    };
    Document::parse_with_options(text, opt).map_err(|e| {
        let p = e.pos();
        FieldsError::Xml {
            file: file.to_string(),
            line: p.row,
            column: p.col,
            message: e.to_string(),
        }
    })
}

fn elements<'a, 'i>(n: Node<'a, 'i>, tag: &'a str) -> impl Iterator<Item = Node<'a, 'i>> + 'a {
    n.children()
        .filter(move |c| c.is_element() && c.tag_name().name() == tag)
}

fn attr<'a>(n: Node<'a, '_>, a: &str) -> Option<&'a str> {
    n.attribute(a).map(str::trim)
}

struct Ctx<'f> {
    file: &'f str,
    notes: Vec<String>,
}

impl Ctx<'_> {
    fn num(&self, n: Node, a: &str, place: &str) -> Result<f64, FieldsError> {
        let v = attr(n, a).ok_or_else(|| {
            FieldsError::invalid(self.file, place, format!("attribute {a} is missing"))
        })?;
        v.parse::<f64>()
            .ok()
            .filter(|x| x.is_finite())
            .ok_or_else(|| {
                FieldsError::invalid(
                    self.file,
                    place,
                    format!("attribute {a}={v:?} is not a number"),
                )
            })
    }

    fn int(&self, n: Node, a: &str, place: &str) -> Result<i64, FieldsError> {
        let v = attr(n, a).ok_or_else(|| {
            FieldsError::invalid(self.file, place, format!("attribute {a} is missing"))
        })?;
        v.parse::<i64>().map_err(|_| {
            FieldsError::invalid(
                self.file,
                place,
                format!("attribute {a}={v:?} is not an integer"),
            )
        })
    }

    /// The points of an LSG as `[lon, lat]`, checked to lie on WGS84.
    fn points(&self, lsg: Node, place: &str) -> Result<Vec<LonLat>, FieldsError> {
        let mut out = Vec::new();
        for (k, p) in elements(lsg, "PNT").enumerate() {
            let here = format!("{place}/PNT[{k}]");
            let lat = self.num(p, "C", &here)?;
            let lon = self.num(p, "D", &here)?;
            if !(-90.0..=90.0).contains(&lat) || !(-180.0..=180.0).contains(&lon) {
                return Err(FieldsError::invalid(
                    self.file,
                    here,
                    format!("latitude {lat}, longitude {lon} is outside WGS84"),
                ));
            }
            out.push([lon, lat]);
        }
        Ok(out)
    }
}

/// The rings of a PLN: exteriors (LSG type 1) and interiors (LSG type 2),
/// and closed lines of other LSG types (read as outlines for exclusions).
struct PlnRings {
    exteriors: Vec<Ring>,
    /// Vertices of each exterior as the file counts them.
    ext_vertices: Vec<usize>,
    interiors: Vec<Ring>,
    closed_lines: Vec<Ring>,
}

fn pln_rings(ctx: &mut Ctx, pln: Node, place: &str) -> Result<PlnRings, FieldsError> {
    let mut r = PlnRings {
        exteriors: vec![],
        ext_vertices: vec![],
        interiors: vec![],
        closed_lines: vec![],
    };
    for (k, lsg) in elements(pln, "LSG").enumerate() {
        let here = format!("{place}/LSG[{k}]");
        let ty = ctx.int(lsg, "A", &here)?;
        let pts = ctx.points(lsg, &here)?;
        let (ring, c) = clean_ring(&pts);
        match ty {
            1 | 2 => {
                if ring.len() < 3 {
                    ctx.notes.push(format!(
                        "{}: {here}: ring of {} distinct points skipped",
                        ctx.file,
                        ring.len()
                    ));
                    continue;
                }
                if !c.closed_in_file {
                    ctx.notes.push(format!(
                        "{}: {here}: ring not closed in the file; closed",
                        ctx.file
                    ));
                }
                if ty == 1 {
                    r.ext_vertices.push(c.vertices);
                    r.exteriors.push(ring);
                } else {
                    r.interiors.push(ring);
                }
            }
            _ => {
                if c.closed_in_file && ring.len() >= 3 {
                    r.closed_lines.push(ring);
                }
            }
        }
    }
    Ok(r)
}

fn exclusion_kind(pln_type: i64) -> Option<ExclusionKind> {
    Some(match pln_type {
        3 => ExclusionKind::Water,
        4 => ExclusionKind::Building,
        5 => ExclusionKind::Road,
        6 => ExclusionKind::Obstacle,
        7 | 8 => ExclusionKind::Other,
        11 => ExclusionKind::Buffer,
        _ => return None,
    })
}

fn pln_type_name(t: i64) -> &'static str {
    match t {
        1 => "boundary",
        2 => "treatment zone",
        3 => "water",
        4 => "building",
        5 => "road",
        6 => "obstacle",
        7 => "flag",
        8 => "other",
        9 => "mainfield",
        10 => "headland",
        11 => "buffer zone",
        12 => "windbreak",
        _ => "unknown",
    }
}

/// Polygons from exteriors, each with the interiors inside it.
fn assemble(exteriors: &[Ring], interiors: &[Ring]) -> Vec<Polygon<f64>> {
    let mut holes: Vec<Vec<Ring>> = vec![vec![]; exteriors.len()];
    for h in interiors {
        if let Some(i) = exteriors.iter().position(|e| area::ring_inside(h, e)) {
            holes[i].push(h.clone());
        }
    }
    exteriors
        .iter()
        .zip(holes)
        .map(|(e, hs)| polygon(e, &hs))
        .collect()
}

/// ISO 11783-11 DDI of a rate → unit and the factor from the raw value.
fn ddi_unit(ddi: u32) -> Option<(RateUnit, f64)> {
    Some(match ddi {
        0x0001 => (RateUnit::LitresPerHa, 1e-4),
        0x0006 => (RateUnit::KgPerHa, 0.01),
        0x000B => (RateUnit::CountPerHa, 10.0),
        0x0010 => (RateUnit::Mm, 1.0),
        0x0079 => (RateUnit::KgPerM3, 0.001),
        _ => return None,
    })
}

fn round_rate(x: f64) -> f64 {
    (x * 1e6).round() / 1e6
}

/// Reads a TASKDATA.XML (or a bare PFD / TSK fragment) and what it references.
pub fn read(vfs: &dyn Vfs, main: &str, bytes: &[u8]) -> Result<FieldSet, FieldsError> {
    let mut ctx = Ctx {
        file: main,
        notes: vec![],
    };
    let text = decode_xml(main, bytes, &mut ctx.notes);
    let doc = parse_xml(main, &text)?;
    let root = doc.root_element();
    let rname = root.tag_name().name();
    if rname != "ISO11783_TaskData" {
        if matches!(rname, "PFD" | "TSK" | "XFC") {
            ctx.notes.push(format!(
                "{main}: root element is <{rname}>, not <ISO11783_TaskData>: read as a fragment"
            ));
        } else {
            return Err(FieldsError::invalid(
                main,
                format!("root element <{rname}>"),
                "not ISOXML task data (expected <ISO11783_TaskData>)",
            ));
        }
    } else {
        let major = attr(root, "VersionMajor").unwrap_or("");
        if major != "3" && major != "4" {
            ctx.notes.push(format!(
                "{main}: VersionMajor={major:?} is neither 3 nor 4; read as version 4"
            ));
        }
    }

    // External files: XFR A="PFD00000" → PFD00000.XML holding an <XFC>.
    let mut ext_texts: Vec<(String, String)> = vec![];
    for x in elements(root, "XFR") {
        let Some(name) = attr(x, "A") else { continue };
        let want = format!("{name}.XML");
        let found = vfs
            .find_beside(main, &want)
            .ok_or_else(|| FieldsError::Missing {
                file: main.to_string(),
                what: "external file".to_string(),
                name: want.clone(),
            })?;
        let b = vfs.read(&found)?;
        let t = decode_xml(&found, &b, &mut ctx.notes);
        ext_texts.push((found, t));
    }
    let mut ext_docs = Vec::with_capacity(ext_texts.len());
    for (name, t) in &ext_texts {
        ext_docs.push((name.as_str(), parse_xml(name, t)?));
    }
    if let Some(ll) = vfs.find_beside(main, "LINKLIST.XML") {
        let b = vfs.read(&ll)?;
        let mut sink = vec![];
        let t = decode_xml(&ll, &b, &mut sink);
        let d = parse_xml(&ll, &t)?;
        let links = d.descendants().filter(|n| n.has_tag_name("LNK")).count();
        ctx.notes.push(format!(
            "{ll}: link list of {links} links read (identifiers only)"
        ));
    }

    // Every top-level element, from the main file and the external ones.
    let mut top: Vec<Node> = if matches!(rname, "PFD" | "TSK") {
        vec![root]
    } else {
        root.children().filter(|c| c.is_element()).collect()
    };
    for (_, d) in &ext_docs {
        top.extend(d.root_element().children().filter(|c| c.is_element()));
    }

    let mut fields = Vec::new();
    let mut index: BTreeMap<String, usize> = BTreeMap::new();
    for pfd in top.iter().filter(|n| n.tag_name().name() == "PFD") {
        let f = partfield(&mut ctx, *pfd)?;
        index.insert(f.id.clone(), fields.len());
        fields.push(f);
    }
    for tsk in top.iter().filter(|n| n.tag_name().name() == "TSK") {
        task(&mut ctx, vfs, *tsk, &index, &mut fields)?;
    }
    Ok(FieldSet {
        format: Format::Isoxml,
        fields,
        notes: ctx.notes,
    })
}

fn partfield(ctx: &mut Ctx, pfd: Node) -> Result<Field, FieldsError> {
    let id = attr(pfd, "A").unwrap_or("").to_string();
    let name = attr(pfd, "C").unwrap_or("").to_string();
    let place = format!("PFD {id}");
    let mut exteriors = vec![];
    let mut ext_vertices = vec![];
    let mut interiors = vec![];
    let mut exclusions = vec![];
    let mut ignored = vec![];
    let mut hole_only_plns = 0;
    for (k, pln) in elements(pfd, "PLN").enumerate() {
        let ty = ctx.int(pln, "A", &format!("{place}/PLN[{k}]"))?;
        let here = format!("{place}/PLN[{k}] (type {ty})");
        let r = pln_rings(ctx, pln, &here)?;
        if ty == 1 {
            if r.exteriors.is_empty() && !r.interiors.is_empty() {
                hole_only_plns += 1;
            }
            ext_vertices.extend(r.ext_vertices);
            exteriors.extend(r.exteriors);
            interiors.extend(r.interiors);
        } else if let Some(kind) = exclusion_kind(ty) {
            let mut polys = assemble(&r.exteriors, &r.interiors);
            if polys.is_empty() && !r.closed_lines.is_empty() {
                ctx.notes.push(format!(
                    "{}: {here}: outline given as closed lines, read as polygons",
                    ctx.file
                ));
                polys = r.closed_lines.iter().map(|l| polygon(l, &[])).collect();
            }
            exclusions.push(Exclusion {
                kind,
                name: attr(pln, "B").map(str::to_string),
                area: MultiPolygon(polys),
            });
        } else {
            ignored.push(format!(
                "PLN {} ({})",
                attr(pln, "B").unwrap_or("-"),
                pln_type_name(ty)
            ));
        }
    }
    if hole_only_plns > 0 {
        ctx.notes.push(format!(
            "{}: {place}: {hole_only_plns} hole(s) given as separate boundary PLNs holding only an interior ring; subtracted from the exterior around them",
            ctx.file
        ));
    }
    for g in elements(pfd, "GGP") {
        let n = g.descendants().filter(|d| d.has_tag_name("GPN")).count();
        ignored.push(format!(
            "guidance group {} ({n} patterns)",
            attr(g, "B").or(attr(g, "A")).unwrap_or("-")
        ));
    }
    let lsgs = elements(pfd, "LSG").count();
    if lsgs > 0 {
        ignored.push(format!("{lsgs} line(s) beside the boundary"));
    }
    let holes = interiors.len();
    let outer_vertices = exteriors
        .iter()
        .zip(&ext_vertices)
        .max_by(|a, b| {
            area::signed_planar(a.0)
                .abs()
                .total_cmp(&area::signed_planar(b.0).abs())
        })
        .map(|(_, &n)| n)
        .unwrap_or(0);
    let polys = assemble(&exteriors, &interiors);
    let unplaced = interiors.len() - polys.iter().map(|p| p.interiors().len()).sum::<usize>();
    if unplaced > 0 {
        ctx.notes.push(format!(
            "{}: {place}: {unplaced} interior ring(s) lie in no exterior; ignored",
            ctx.file
        ));
    }
    let boundary = if polys.len() > 1 {
        ctx.notes.push(format!(
            "{}: {place}: {} exterior rings; the field is their union",
            ctx.file,
            polys.len()
        ));
        area::union_all(polys)
    } else {
        MultiPolygon(polys)
    };
    if boundary.0.is_empty() {
        ctx.notes
            .push(format!("{}: {place} ({name}): no boundary", ctx.file));
    }
    Ok(Field {
        id,
        name,
        boundary,
        outer_vertices,
        holes,
        exclusions,
        zones: vec![],
        ignored,
    })
}

/// The most distinct values of a type-2 grid whose cells are outlined
/// per value (a prescription map of a few rates).
const MAX_TRACED_VALUES: usize = 32;

/// A TZN as read: code, name, rates, polygons.
type TznRead = (String, String, Vec<Pdv>, Vec<Polygon<f64>>);

struct Pdv {
    unit: RateUnit,
    factor: f64,
    raw: f64,
}

fn task(
    ctx: &mut Ctx,
    vfs: &dyn Vfs,
    tsk: Node,
    index: &BTreeMap<String, usize>,
    fields: &mut [Field],
) -> Result<(), FieldsError> {
    let id = attr(tsk, "A").unwrap_or("").to_string();
    let place = format!("TSK {id}");
    // Zones by code, with their rates.
    let mut zones: Vec<TznRead> = vec![];
    for (k, tzn) in elements(tsk, "TZN").enumerate() {
        let code = attr(tzn, "A").unwrap_or("").to_string();
        let here = format!("{place}/TZN[{k}] {code}");
        let mut pdvs = vec![];
        for (j, pdv) in elements(tzn, "PDV").enumerate() {
            let ph = format!("{here}/PDV[{j}]");
            let ddi_s = attr(pdv, "A").unwrap_or("");
            let ddi = u32::from_str_radix(ddi_s, 16).map_err(|_| {
                FieldsError::invalid(ctx.file, &ph, format!("DDI {ddi_s:?} is not hexadecimal"))
            })?;
            let raw = ctx.num(pdv, "B", &ph)?;
            match ddi_unit(ddi) {
                Some((unit, factor)) => pdvs.push(Pdv { unit, factor, raw }),
                None => ctx.notes.push(format!(
                    "{}: {ph}: DDI {ddi_s} is not an application rate; skipped",
                    ctx.file
                )),
            }
        }
        let mut polys = vec![];
        for (j, pln) in elements(tzn, "PLN").enumerate() {
            let r = pln_rings(ctx, pln, &format!("{here}/PLN[{j}]"))?;
            polys.extend(assemble(&r.exteriors, &r.interiors));
        }
        let name = attr(tzn, "B").map(str::to_string).unwrap_or(code.clone());
        zones.push((code, name, pdvs, polys));
    }
    // Grids.
    let mut cell_area_by_code: BTreeMap<String, f64> = BTreeMap::new();
    let mut cell_polys_by_code: BTreeMap<String, Vec<Polygon<f64>>> = BTreeMap::new();
    let mut grid_zones: Vec<Zone> = vec![];
    for (k, grd) in elements(tsk, "GRD").enumerate() {
        let here = format!("{place}/GRD[{k}]");
        let lat0 = ctx.num(grd, "A", &here)?;
        let lon0 = ctx.num(grd, "B", &here)?;
        let dlat = ctx.num(grd, "C", &here)?;
        let dlon = ctx.num(grd, "D", &here)?;
        let cols = ctx.int(grd, "E", &here)?;
        let rows = ctx.int(grd, "F", &here)?;
        let gname = attr(grd, "G").unwrap_or("").to_string();
        let declared = attr(grd, "H").and_then(|h| h.parse::<i64>().ok());
        let gtype = ctx.int(grd, "I", &here)?;
        if cols <= 0 || rows <= 0 || cols * rows > 50_000_000 || dlat <= 0.0 || dlon <= 0.0 {
            return Err(FieldsError::invalid(
                ctx.file,
                &here,
                format!("grid of {cols} x {rows} cells of {dlat} x {dlon} degrees cannot be read"),
            ));
        }
        let want = format!("{gname}.BIN");
        let found = vfs
            .find_beside(ctx.file, &want)
            .ok_or_else(|| FieldsError::Missing {
                file: ctx.file.to_string(),
                what: format!("grid binary of {here}"),
                name: want.clone(),
            })?;
        let data = vfs.read(&found)?;
        let cells = (cols * rows) as usize;
        // Cell area per row (geodesic).
        let row_area: Vec<f64> = (0..rows)
            .map(|r| {
                let la = lat0 + r as f64 * dlat;
                let ring = vec![
                    [lon0, la],
                    [lon0 + dlon, la],
                    [lon0 + dlon, la + dlat],
                    [lon0, la + dlat],
                ];
                area::polygon_area_m2(&polygon(&ring, &[]))
            })
            .collect();
        let (per_cell, tzn_j, npdv) = match gtype {
            1 => (1usize, None, 1usize),
            2 => {
                let j = attr(grd, "J").unwrap_or("").to_string();
                let n = zones
                    .iter()
                    .find(|z| z.0 == j)
                    .map(|z| z.2.len())
                    .unwrap_or(0)
                    .max(1);
                (4 * n, Some(j), n)
            }
            t => {
                return Err(FieldsError::invalid(
                    ctx.file,
                    &here,
                    format!("grid type I={t} is neither 1 nor 2"),
                ))
            }
        };
        let need = cells * per_cell;
        if data.len() != need {
            return Err(FieldsError::invalid(
                ctx.file,
                format!("{here} ({found})"),
                format!(
                    "grid of the wrong length: {} bytes, {cols} x {rows} cells of type {gtype} need {need}",
                    data.len()
                ),
            ));
        }
        if declared != Some(need as i64) {
            ctx.notes.push(format!(
                "{}: {here}: H (file length) says {}, the grid has {need} bytes as its size needs; read",
                ctx.file,
                declared.map(|d| d.to_string()).unwrap_or("nothing".into())
            ));
        }
        if gtype == 1 {
            let mut unknown = std::collections::BTreeSet::new();
            for (i, &b) in data.iter().enumerate() {
                let code = b.to_string();
                let a = row_area[i / cols as usize];
                if !zones.iter().any(|z| z.0 == code) {
                    unknown.insert(b);
                }
                *cell_area_by_code.entry(code).or_insert(0.0) += a;
            }
            // each code's cells traced (row 0 at the grid's south edge)
            let corner = |i: i64, j: i64| -> Result<LonLat, FieldsError> {
                Ok([lon0 + i as f64 * dlon, lat0 + j as f64 * dlat])
            };
            let codes: std::collections::BTreeSet<u8> = data.iter().copied().collect();
            for b in codes.into_iter().filter(|b| !unknown.contains(b)) {
                let mask: Vec<bool> = data.iter().map(|x| *x == b).collect();
                let mp = super::raster::trace_cells(cols as usize, rows as usize, &mask, &corner)?;
                cell_polys_by_code
                    .entry(b.to_string())
                    .or_default()
                    .extend(mp.0);
            }
            if !unknown.is_empty() {
                ctx.notes.push(format!(
                    "{}: {here}: cells use zone codes {:?} that have no TZN; not listed",
                    ctx.file,
                    unknown.into_iter().collect::<Vec<_>>()
                ));
            }
        } else {
            let j = tzn_j.unwrap_or_default();
            let Some(z) = zones.iter().find(|z| z.0 == j) else {
                ctx.notes.push(format!(
                    "{}: {here}: J={j:?} names no TZN; the grid's values are not listed",
                    ctx.file
                ));
                continue;
            };
            for (p, pdv) in z.2.iter().enumerate() {
                let mut by_value: BTreeMap<i64, f64> = BTreeMap::new();
                let values: Vec<i64> = (0..cells)
                    .map(|c| {
                        let o = (c * npdv + p) * 4;
                        i64::from(i32::from_le_bytes([
                            data[o],
                            data[o + 1],
                            data[o + 2],
                            data[o + 3],
                        ]))
                    })
                    .collect();
                for (c, v) in values.iter().enumerate() {
                    *by_value.entry(*v).or_insert(0.0) += row_area[c / cols as usize];
                }
                // each value's cells traced (row 0 at the grid's south edge),
                // for a map of a few values
                let corner = |i: i64, j: i64| -> Result<LonLat, FieldsError> {
                    Ok([lon0 + i as f64 * dlon, lat0 + j as f64 * dlat])
                };
                let traced = by_value.len() <= MAX_TRACED_VALUES;
                if !traced {
                    ctx.notes.push(format!(
                        "{}: {here}: {} distinct values: their cells are not outlined (at most {MAX_TRACED_VALUES})",
                        ctx.file,
                        by_value.len()
                    ));
                }
                for (v, a) in by_value {
                    let area = if traced {
                        let mask: Vec<bool> = values.iter().map(|x| *x == v).collect();
                        super::raster::trace_cells(cols as usize, rows as usize, &mask, &corner)?
                    } else {
                        MultiPolygon(vec![])
                    };
                    grid_zones.push(Zone {
                        name: format!("{gname} value {v}"),
                        rate: round_rate(v as f64 * pdv.factor),
                        unit: pdv.unit,
                        traced: !area.0.is_empty(),
                        area,
                        area_m2: a,
                    });
                }
            }
        }
    }
    let target = attr(tsk, "E").and_then(|e| index.get(e).copied());
    let Some(fi) = target else {
        if !zones.is_empty() || !grid_zones.is_empty() {
            ctx.notes.push(format!(
                "{}: {place}: names no partfield of the file; its prescription is not listed",
                ctx.file
            ));
        }
        return Ok(());
    };
    let field = &mut fields[fi];
    for (code, name, pdvs, polys) in zones {
        let drawn = MultiPolygon(polys);
        let a =
            area::geodesic_area_m2(&drawn) + cell_area_by_code.get(&code).copied().unwrap_or(0.0);
        // a type-1 grid's cells of this code, beside any polygon drawn
        let cells = cell_polys_by_code.remove(&code).unwrap_or_default();
        let traced = drawn.0.is_empty() && !cells.is_empty();
        let mut mp = drawn;
        mp.0.extend(cells);
        for p in pdvs {
            field.zones.push(Zone {
                name: name.clone(),
                rate: round_rate(p.raw * p.factor),
                unit: p.unit,
                area: mp.clone(),
                area_m2: a,
                traced,
            });
        }
    }
    field.zones.extend(grid_zones);
    Ok(())
}
