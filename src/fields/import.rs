//! A field read from a farm file → a sprayplan area scenario (JSON text,
//! WGS84 frame): the boundary, holes and water / buffer / road exclusions
//! as no-spray zones, buildings and obstacles as obstacles of a given
//! height, home at the boundary's first point unless given. Every choice is
//! a line of the scenario's `notes`.

use super::area::{self, ring_of};
use super::simplify;
use super::{ExclusionKind, Field, FieldSet, FieldsError, Format, LonLat};
use geo::{Area, BooleanOps, Contains, MultiPolygon, Polygon};
use serde_json::{json, Value};

/// What the operator chose on the command line.
#[derive(Clone, Debug, PartialEq)]
pub struct ImportOptions {
    /// `--field`: an id, a name, or the field's number in the listing (1-based).
    pub field: Option<String>,
    pub home: Option<LonLat>,
    /// Height of buildings and obstacles above home, metres.
    pub obstacle_height: Option<f64>,
    pub swath_m: f64,
    /// `--rate`; `None`: the prescription's rate over most of the field, or
    /// [`DEFAULT_RATE_L_HA`].
    pub rate_l_ha: Option<f64>,
    /// `--zone-rates`: a zone raster's values as rates.
    pub zone_rates: Option<ZoneRates>,
    /// `--simplify`: the tolerance (metres) a raster's staircase outline is
    /// simplified inward within, and a grid's or raster's zone outlines;
    /// `None`: [`RASTER_SIMPLIFY_SWATHS`] swaths for the field,
    /// [`ZONE_SIMPLIFY_SWATHS`] for the zones.
    pub simplify_m: Option<f64>,
    /// The `vehicle` object of the scenario; without `flow_lpm` the import
    /// chooses the pump's flow ([`DEFAULT_FLOW_LPM`] when it gives every rate).
    pub vehicle: Value,
}

/// The pump flow an import writes when none is given and it gives every
/// rate of the field at a speed within `0.5..=max_speed`, L/min.
pub const DEFAULT_FLOW_LPM: f64 = 6.0;

/// The top speed a scenario gets without `vehicle.max_speed`, m/s.
const DEFAULT_MAX_SPEED: f64 = 10.0;

/// The vehicle's speed without `vehicle.speed`, m/s.
const DEFAULT_SPEED: f64 = 5.0;

/// The scenario's vehicle with its pump flow: every import's pump (no flow
/// curve) sets a rate by the speed, `flow / (rate × swath)`, which must lie
/// in 0.5..=`max_speed` for the area's rate and every zone's. Without a
/// given flow: [`DEFAULT_FLOW_LPM`] when it gives them all, else the flow
/// that gives the area's rate at the vehicle's speed (kept within the
/// flows that give them all), noted. Rates further apart than the speeds
/// are (a prescription of 0.03 and 20 L/ha) cannot be flown: refused.
fn with_flow(
    file: &str,
    f: &Field,
    opt: &ImportOptions,
    rx: &Prescription,
    notes: &mut Vec<String>,
) -> Result<Value, FieldsError> {
    let mut vehicle = opt.vehicle.clone();
    let num = |k: &str, d: f64| vehicle.get(k).and_then(Value::as_f64).unwrap_or(d);
    let v_max = num("max_speed", DEFAULT_MAX_SPEED);
    let v_min = crate::scenario::validate::MIN_SPRAY_SPEED;
    let rates = std::iter::once(rx.rate_l_ha).chain(
        rx.rate_zones
            .iter()
            .filter_map(|z| z.get("rate_l_ha").and_then(Value::as_f64)),
    );
    let (r_min, r_max) = rates
        .filter(|r| r.is_finite() && *r > 0.0)
        .fold((f64::INFINITY, 0.0f64), |(a, b), r| (a.min(r), b.max(r)));
    if r_max <= 0.0 || !opt.swath_m.is_finite() || opt.swath_m <= 0.0 || v_max < v_min {
        return Ok(vehicle); // the scenario's own checks name what is wrong
    }
    let flow_at = |rate: f64, v: f64| crate::scenario::flow_for_rate(rate, opt.swath_m, v);
    // the flows that give the highest rate at 0.5 m/s or faster and the lowest at max_speed or slower
    let (lo, hi) = (flow_at(r_max, v_min), flow_at(r_min, v_max));
    if lo > hi * (1.0 + 1e-9) {
        return Err(FieldsError::invalid(
            file,
            format!("field {} ({:?}) prescription", f.id, f.name),
            format!(
                "cannot be flown with a constant-flow pump: its rates {r_min} to {r_max} L/ha (the area's {} L/ha and its zones') need speeds {:.0}× apart, and 0.5..={v_max} m/s spans {:.0}× (--rate sets the area's rate)",
                rx.rate_l_ha,
                r_max / r_min,
                v_max / v_min
            ),
        ));
    }
    if vehicle.get("flow_lpm").is_some() {
        return Ok(vehicle);
    }
    let flow = if (lo..=hi).contains(&DEFAULT_FLOW_LPM) {
        DEFAULT_FLOW_LPM
    } else {
        let v = num("speed", DEFAULT_SPEED).clamp(v_min, v_max);
        let exact = flow_at(rx.rate_l_ha, v).clamp(lo, hi);
        let rounded = (exact * 1000.0).round() / 1000.0;
        let flow = if (lo..=hi).contains(&rounded) {
            rounded
        } else {
            exact
        };
        notes.push(format!(
            "pump flow {flow} L/min (no --flow-lpm; {DEFAULT_FLOW_LPM} L/min cannot give {r_min} to {r_max} L/ha over a {} m swath within 0.5..={v_max} m/s): the area's {} L/ha at {v} m/s",
            opt.swath_m, rx.rate_l_ha
        ));
        flow
    };
    if let Some(m) = vehicle.as_object_mut() {
        m.insert("flow_lpm".into(), flow.into());
    }
    Ok(vehicle)
}

/// The field `select` names (id, name or 1-based number), or the only
/// field with a boundary when `select` is `None`.
pub fn select<'a>(
    file: &str,
    set: &'a FieldSet,
    select: Option<&str>,
) -> Result<&'a Field, FieldsError> {
    let with_geometry: Vec<(usize, &Field)> = set
        .fields
        .iter()
        .enumerate()
        .filter(|(_, f)| !f.boundary.0.is_empty())
        .collect();
    let list = |v: &[(usize, &Field)]| {
        v.iter()
            .map(|(i, f)| format!("{} {} {:?}", i + 1, f.id, f.name))
            .collect::<Vec<_>>()
            .join(", ")
    };
    let all: Vec<(usize, &Field)> = set.fields.iter().enumerate().collect();
    let matches: Vec<(usize, &Field)> = match select {
        None => with_geometry.clone(),
        Some(s) => {
            let by_id: Vec<_> = all.iter().copied().filter(|(_, f)| f.id == s).collect();
            let by_name: Vec<_> = all.iter().copied().filter(|(_, f)| f.name == s).collect();
            let by_n: Vec<_> = match s.parse::<usize>() {
                Ok(n) if n >= 1 && n <= all.len() => vec![all[n - 1]],
                _ => vec![],
            };
            if !by_id.is_empty() {
                by_id
            } else if !by_name.is_empty() {
                by_name
            } else {
                by_n
            }
        }
    };
    let wanted = select.unwrap_or("(none given)").to_string();
    match matches.as_slice() {
        [(_, f)] if !f.boundary.0.is_empty() => Ok(f),
        [(_, f)] => Err(FieldsError::Select {
            file: file.to_string(),
            wanted,
            found: format!("field {} {:?}, which has no boundary", f.id, f.name),
            candidates: list(&with_geometry),
        }),
        [] => Err(FieldsError::Select {
            file: file.to_string(),
            wanted,
            found: "no field".to_string(),
            candidates: list(&with_geometry),
        }),
        several => Err(FieldsError::Select {
            file: file.to_string(),
            wanted,
            found: format!("{} fields", several.len()),
            candidates: list(several),
        }),
    }
}

/// A point `d` metres from vertex `i` of `ring` along the bisector of its
/// corner, on the inside (the vertex itself when neither side is inside).
fn inside_near(ring: &[LonLat], i: usize, d: f64) -> LonLat {
    let n = ring.len();
    let v = ring[i];
    let k = v[1].to_radians().cos().max(1e-6);
    let m_per_deg = 111_320.0;
    let unit = |p: LonLat| {
        let e = (p[0] - v[0]) * k * m_per_deg;
        let nn = (p[1] - v[1]) * m_per_deg;
        let l = e.hypot(nn).max(1e-12);
        [e / l, nn / l]
    };
    // the neighbours distinct from `v` (a closed ring repeats its first point)
    let differs = |p: &LonLat| p[0] != v[0] || p[1] != v[1];
    let prev = (1..n)
        .map(|k| ring[(i + n - k) % n])
        .find(differs)
        .unwrap_or(v);
    let next = (1..n).map(|k| ring[(i + k) % n]).find(differs).unwrap_or(v);
    let a = unit(prev);
    let b = unit(next);
    let mut dir = [a[0] + b[0], a[1] + b[1]];
    let l = dir[0].hypot(dir[1]);
    dir = if l < 1e-9 {
        [-a[1], a[0]]
    } else {
        [dir[0] / l, dir[1] / l]
    };
    for s in [1.0, -1.0] {
        let p = [
            v[0] + s * dir[0] * d / (k * m_per_deg),
            v[1] + s * dir[1] * d / m_per_deg,
        ];
        if area::inside(p, ring) {
            return p;
        }
    }
    // a vertex too sharp for the bisector: beside the middle of its next side
    let mid = [(v[0] + next[0]) / 2.0, (v[1] + next[1]) / 2.0];
    for s in [1.0, -1.0] {
        let p = [
            mid[0] - s * b[1] * d / (k * m_per_deg),
            mid[1] + s * b[0] * d / m_per_deg,
        ];
        if area::inside(p, ring) {
            return p;
        }
    }
    v
}

fn ring_json(r: &[LonLat]) -> Value {
    Value::Array(r.iter().map(|p| json!([p[0], p[1]])).collect())
}

/// A raster's staircase outline is simplified inward within this many
/// swaths (2.5 m at a 5 m swath: the steps of a raster of cells up to 2.5 m go).
pub const RASTER_SIMPLIFY_SWATHS: f64 = 0.5;

/// `main` with every hole that reaches beyond its outer ring (an ISOXML
/// hole PLN drawn across the boundary) cut out of the outer ring instead,
/// noted; the largest part left.
fn cut_crossing_holes(main: &Polygon<f64>, notes: &mut Vec<String>) -> Polygon<f64> {
    let outer = Polygon::new(main.exterior().clone(), vec![]);
    let (inside, crossing): (Vec<_>, Vec<_>) = main
        .interiors()
        .iter()
        .enumerate()
        .partition(|(_, h)| outer.contains(&Polygon::new((*h).clone(), vec![])));
    if crossing.is_empty() {
        return main.clone();
    }
    let mut acc = MultiPolygon(vec![Polygon::new(
        main.exterior().clone(),
        inside.iter().map(|(_, h)| (*h).clone()).collect(),
    )]);
    for (k, h) in &crossing {
        acc = acc.difference(&Polygon::new((*h).clone(), vec![]));
        notes.push(format!(
            "hole {} of the boundary reaches beyond its outer ring: cut out of the boundary",
            k + 1
        ));
    }
    acc.0
        .into_iter()
        .max_by(|a, b| area::planar_abs(a).total_cmp(&area::planar_abs(b)))
        .unwrap_or_else(|| main.clone())
}

/// A boundary that crosses itself only in small loops (a recorded outline
/// overlapping where it closes): the polygon the overlay makes of it, when
/// its largest part keeps all but [`MAX_LOOP_SHARE`] of the area; with the
/// area cut off (m², geodesic).
fn uncross(p: &Polygon<f64>) -> Option<(Polygon<f64>, f64)> {
    let parts = MultiPolygon(vec![Polygon::new(p.exterior().clone(), vec![])])
        .union(&MultiPolygon::<f64>(vec![]));
    let total = area::geodesic_area_m2(&parts);
    let main = parts
        .0
        .into_iter()
        .max_by(|a, b| area::planar_abs(a).total_cmp(&area::planar_abs(b)))?;
    let kept = area::polygon_area_m2(&main);
    let cut = total - kept;
    let main = ring_of(main.exterior());
    if kept <= 0.0 || cut > MAX_LOOP_SHARE * total || area::self_crossing(&main).is_some() {
        return None;
    }
    let holes: Vec<_> = p.interiors().iter().map(ring_of).collect();
    Some((area::polygon(&main, &holes), cut))
}

/// The most of a self-crossing boundary's area its loops may hold for it
/// to be repaired by cutting them off.
pub const MAX_LOOP_SHARE: f64 = 0.01;

/// A rate-zone or no-spray part smaller than this (m², planar) is left to
/// the area's rate.
const MIN_ZONE_M2: f64 = 1.0;

/// The area's rate when `--rate` is not given and no prescription covers
/// most of the field, L/ha.
pub const DEFAULT_RATE_L_HA: f64 = 20.0;

/// A zone traced along grid or raster cells is simplified within this many
/// swaths (1.25 m at a 5 m swath), unless `--simplify` says otherwise.
pub const ZONE_SIMPLIFY_SWATHS: f64 = 0.25;

/// How a zone raster's values (unit `zone`) become rates (`--zone-rates`).
#[derive(Clone, Debug, PartialEq)]
pub enum ZoneRates {
    /// The values are rates in L/ha (a rate raster).
    Values,
    /// Each value's rate, L/ha (a management-zone map).
    Map(Vec<(f64, f64)>),
}

/// What a field's prescription makes of the scenario's area.
struct Prescription {
    rate_zones: Vec<Value>,
    no_spray: Vec<Value>,
    rate_l_ha: f64,
}

/// One rate of the prescription: every zone of it merged, clipped to the field.
struct RateGroup {
    rate: f64,
    area: MultiPolygon<f64>,
    traced: bool,
    labels: Vec<String>,
}

/// The field's prescription zones in L/ha (or a zone raster's values with
/// `--zone-rates`): the zones of one rate merged and clipped to the imported
/// boundary `main`, a traced (grid or raster) outline simplified within the
/// tolerance (a rate zone inward, a no-spray zone outward), cut into parts
/// without holes (a scenario's zone is one ring) by north-south lines
/// through its holes. Rate 0: no-spray zones. Without `--rate`, the rate
/// covering most of the field is the area's rate (its zones not written).
/// Zones of other units, without an outline, or overlapping a rate taken
/// before (another task's map) are left, each said in `notes`.
fn prescription(
    f: &Field,
    main: &Polygon<f64>,
    opt: &ImportOptions,
    notes: &mut Vec<String>,
) -> Prescription {
    let field = MultiPolygon(vec![main.clone()]);
    let k = {
        let r = ring_of(main.exterior());
        let lat = r.iter().map(|p| p[1]).sum::<f64>() / r.len().max(1) as f64;
        lat.to_radians().cos().max(1e-6)
    };
    let m2 = |p: &Polygon<f64>| p.unsigned_area() * 111_320.0 * 111_320.0 * k;
    let tol = opt.simplify_m.unwrap_or(ZONE_SIMPLIFY_SWATHS * opt.swath_m);
    let mut left: Vec<String> = vec![];
    let mut groups: Vec<RateGroup> = vec![];
    for z in &f.zones {
        let label = format!("zone {} ({} {})", z.name, z.rate, z.unit.name());
        let rate = match (z.unit, &opt.zone_rates) {
            (super::RateUnit::LitresPerHa, _) => z.rate,
            (super::RateUnit::Zone, Some(ZoneRates::Values)) => z.rate,
            (super::RateUnit::Zone, Some(ZoneRates::Map(m))) => {
                match m.iter().find(|(v, _)| *v == z.rate) {
                    Some((_, r)) => *r,
                    None => {
                        left.push(format!("{label}: no rate for it in --zone-rates"));
                        continue;
                    }
                }
            }
            (super::RateUnit::Zone, None) => {
                left.push(format!(
                    "{label}: a zone number, no rate (--zone-rates VALUE=L_HA,... gives each value its rate)"
                ));
                continue;
            }
            _ => {
                left.push(format!("{label}: not a liquid rate (L/ha)"));
                continue;
            }
        };
        if z.area.0.is_empty() {
            left.push(format!("{label}: no outline"));
            continue;
        }
        if !rate.is_finite() || rate < 0.0 {
            left.push(format!("{label}: no rate"));
            continue;
        }
        let clipped = z.area.intersection(&field);
        if clipped.0.iter().map(m2).sum::<f64>() < MIN_ZONE_M2 {
            left.push(format!("{label}: nothing of it inside the field"));
            continue;
        }
        match groups.iter_mut().find(|g| g.rate == rate) {
            Some(g) => {
                g.area = g.area.union(&clipped);
                g.traced &= z.traced;
                g.labels.push(label);
            }
            None => groups.push(RateGroup {
                rate,
                area: clipped,
                traced: z.traced,
                labels: vec![label],
            }),
        }
    }
    // a rate overlapping one taken before is another task's map
    let mut taken: Vec<RateGroup> = vec![];
    for g in groups {
        if taken
            .iter()
            .any(|t| m2_of(&g.area.intersection(&t.area), k) > 0.01)
        {
            left.push(format!(
                "{}: overlaps a zone taken before (another task's map)",
                g.labels.join(", ")
            ));
        } else {
            taken.push(g);
        }
    }
    let field_m2 = m2(main);
    let area_of = |g: &RateGroup| g.area.0.iter().map(m2).sum::<f64>();
    let base = match opt.rate_l_ha {
        Some(r) => r,
        None => taken
            .iter()
            .filter(|g| g.rate > 0.0)
            .map(|g| (g.rate, area_of(g)))
            .filter(|(_, a)| *a > 0.5 * field_m2)
            .max_by(|a, b| a.1.total_cmp(&b.1))
            .map(|(r, a)| {
                notes.push(format!(
                    "the prescription's {r} L/ha covers {:.0} % of the field: the area's rate (its zones not written; --rate sets another)",
                    100.0 * a / field_m2.max(1e-9)
                ));
                r
            })
            .unwrap_or(DEFAULT_RATE_L_HA),
    };
    let fmt_rate = |r: f64| {
        let t = format!("{r}");
        t.replace('.', "_")
    };
    let mut out = Prescription {
        rate_zones: vec![],
        no_spray: vec![],
        rate_l_ha: base,
    };
    for g in &taken {
        if g.rate == base {
            continue;
        }
        let mut parts: Vec<Polygon<f64>> = vec![];
        let mut simplified = 0usize;
        let mut not_simple = 0usize;
        for p in &g.area.0 {
            let q = if !g.traced {
                MultiPolygon(vec![p.clone()])
            } else if g.rate > 0.0 {
                let s = simplify::inward(p, tol);
                simplified += s.before - s.after;
                MultiPolygon(vec![s.polygon])
            } else {
                // a no-spray outline grows outward: every cell of it stays unsprayed
                let s = simplify::outward(p, tol);
                simplified += s.before - s.after;
                MultiPolygon(vec![s.polygon]).intersection(&field)
            };
            for r in q.0 {
                for part in without_holes(&r) {
                    if !area::self_touching(&ring_of(part.exterior())) {
                        parts.push(part);
                        continue;
                    }
                    // a ring pinched at a point: the overlay's simple parts
                    let split = MultiPolygon(vec![part]).union(&MultiPolygon::<f64>(vec![]));
                    for sp in split.0.iter().flat_map(without_holes) {
                        if area::self_touching(&ring_of(sp.exterior())) {
                            not_simple += 1;
                        } else {
                            parts.push(sp);
                        }
                    }
                }
            }
        }
        // a no-spray part smaller than a swath square is sprayed over anyway
        let min = if g.rate > 0.0 {
            MIN_ZONE_M2
        } else {
            (opt.swath_m * opt.swath_m).max(MIN_ZONE_M2)
        };
        let before = parts.len();
        parts.retain(|p| m2(p) >= min);
        let small = before - parts.len();
        let id_base = format!("rate-{}", fmt_rate(g.rate));
        for (j, p) in parts.iter().enumerate() {
            let id = if parts.len() > 1 {
                format!("{id_base}.{}", j + 1)
            } else {
                id_base.clone()
            };
            let ring = ring_json(&ring_of(p.exterior()));
            if g.rate > 0.0 {
                out.rate_zones
                    .push(json!({"id": id, "polygon": ring, "rate_l_ha": g.rate}));
            } else {
                out.no_spray.push(json!({"id": id, "polygon": ring}));
            }
        }
        let what = if g.rate > 0.0 {
            "rate zone(s)"
        } else {
            "no-spray zone(s) (a rate of 0: not sprayed)"
        };
        notes.push(format!(
            "{} L/ha ({}): {} {what} of {:.0} m² inside the field{}{}{}",
            g.rate,
            g.labels.join(", "),
            parts.len(),
            parts.iter().map(m2).sum::<f64>().max(0.0),
            if simplified > 0 {
                format!(
                    ", cell outlines simplified {} within {tol} m (--simplify)",
                    if g.rate > 0.0 { "inward" } else { "outward" }
                )
            } else {
                String::new()
            },
            if small > 0 {
                format!(" ({small} part(s) under {min} m² left to the area's rate)")
            } else {
                String::new()
            },
            if not_simple > 0 {
                format!(" ({not_simple} part(s) touching themselves left to the area's rate)")
            } else {
                String::new()
            }
        ));
    }
    if !left.is_empty() {
        notes.push(format!(
            "{} prescription zone(s) not imported (the area's {base} L/ha there): {}",
            left.len(),
            left.join("; ")
        ));
    }
    out
}

fn m2_of(mp: &MultiPolygon<f64>, k: f64) -> f64 {
    mp.unsigned_area() * 111_320.0 * 111_320.0 * k
}

/// `p` as polygons without holes: cut by a north-south line through the
/// middle of each hole (every hole then opens onto a cut).
fn without_holes(p: &Polygon<f64>) -> Vec<Polygon<f64>> {
    if p.interiors().is_empty() {
        return vec![p.clone()];
    }
    use geo::BoundingRect;
    let Some(bb) = p.bounding_rect() else {
        return vec![];
    };
    let mut cuts: Vec<f64> = p
        .interiors()
        .iter()
        .filter_map(|h| h.bounding_rect())
        .map(|r| 0.5 * (r.min().x + r.max().x))
        .collect();
    cuts.sort_by(f64::total_cmp);
    let mut xs = vec![bb.min().x - 1.0];
    xs.extend(cuts);
    xs.push(bb.max().x + 1.0);
    let (y0, y1) = (bb.min().y - 1.0, bb.max().y + 1.0);
    let mut out = vec![];
    let whole = MultiPolygon(vec![p.clone()]);
    for w in xs.windows(2) {
        let slab = geo::Rect::new((w[0], y0), (w[1], y1)).to_polygon();
        for q in whole.intersection(&MultiPolygon(vec![slab])).0 {
            if q.interiors().is_empty() {
                out.push(q);
            } else {
                out.extend(without_holes(&q));
            }
        }
    }
    out
}

/// The scenario JSON text for the selected field, and its notes.
pub fn to_scenario(
    file: &str,
    set: &FieldSet,
    opt: &ImportOptions,
) -> Result<(String, Vec<String>), FieldsError> {
    let f = select(file, set, opt.field.as_deref())?;
    let mut notes = vec![format!(
        "imported from {file} ({}), field {} {:?}",
        set.format.name(),
        f.id,
        f.name
    )];
    let Some(main) = f.main_polygon() else {
        return Err(FieldsError::NoField {
            file: file.to_string(),
            why: format!("field {} has no boundary", f.id),
        });
    };
    if f.boundary.0.len() > 1 {
        notes.push(format!(
            "the field has {} parts; the largest is imported",
            f.boundary.0.len()
        ));
    }
    let main = cut_crossing_holes(main, &mut notes);
    if set.format == Format::Geotiff {
        // how the raster was read: its CRS, its values, zones or classes
        notes.extend(set.notes.iter().cloned());
    }
    let main = if set.format == Format::Geotiff {
        let tol = opt
            .simplify_m
            .unwrap_or(RASTER_SIMPLIFY_SWATHS * opt.swath_m);
        let s = simplify::inward(&main, tol);
        if s.after < s.before {
            notes.push(format!(
                "the raster's staircase outline ({} vertices) simplified inward within {tol} m to {} vertices (--simplify): {:.0} m² of the field's edge left unsprayed, nothing outside it",
                s.before, s.after, s.lost_m2
            ));
        }
        s.polygon
    } else {
        main
    };
    let main = match area::self_crossing(&ring_of(main.exterior())) {
        None => main,
        Some((i, j)) => match uncross(&main) {
            Some((p, cut)) => {
                notes.push(format!(
                    "the boundary crosses itself (edges {i} and {j}): its loops of {cut:.1} m² cut off, the main ring kept"
                ));
                p
            }
            None => {
                return Err(FieldsError::invalid(
                    file,
                    format!("field {} boundary", f.id),
                    format!("the ring crosses itself (edges {i} and {j}) and cannot be repaired"),
                ))
            }
        },
    };
    let outer = ring_of(main.exterior());
    let mut no_spray = vec![];
    for (k, h) in main.interiors().iter().enumerate() {
        no_spray.push(json!({"id": format!("hole-{}", k + 1), "polygon": ring_json(&ring_of(h))}));
        notes.push(format!("hole {} of the boundary: a no-spray zone", k + 1));
    }
    let mut obstacles = vec![];
    for (k, e) in f.exclusions.iter().enumerate() {
        let name = e
            .name
            .clone()
            .unwrap_or_else(|| format!("{}-{}", e.kind.name(), k + 1));
        let id = format!("{}-{}", e.kind.name(), k + 1);
        if e.area.0.is_empty() {
            notes.push(format!("exclusion {id} ({name}) has no outline; not used"));
            continue;
        }
        for (j, p) in e.area.0.iter().enumerate() {
            let ring = ring_of(p.exterior());
            let pid = if e.area.0.len() > 1 {
                format!("{id}.{}", j + 1)
            } else {
                id.clone()
            };
            match e.kind {
                ExclusionKind::Water | ExclusionKind::Buffer | ExclusionKind::Road => {
                    no_spray.push(json!({"id": pid, "polygon": ring_json(&ring)}));
                    notes.push(format!("{} {pid} ({name}): a no-spray zone", e.kind.name()));
                }
                ExclusionKind::Building | ExclusionKind::Obstacle => {
                    let Some(h) = opt.obstacle_height else {
                        return Err(FieldsError::invalid(
                            file,
                            format!("field {} ({:?}) exclusion {pid} ({name})", f.id, f.name),
                            format!(
                                "{} needs --obstacle-height (its height above home, metres)",
                                e.kind.name()
                            ),
                        ));
                    };
                    obstacles.push(json!({"id": pid, "polygon": ring_json(&ring), "height": h}));
                    notes.push(format!(
                        "{} {pid} ({name}): an obstacle {h} m high",
                        e.kind.name()
                    ));
                }
                ExclusionKind::Other => {
                    notes.push(format!("exclusion {pid} ({name}) of kind other: not used"));
                }
            }
        }
    }
    let rx = prescription(f, &main, opt, &mut notes);
    let vehicle = with_flow(file, f, opt, &rx, &mut notes)?;
    no_spray.extend(rx.no_spray);
    let home = match opt.home {
        Some(h) => {
            notes.push(format!("home at {}, {} (--home)", h[1], h[0]));
            h
        }
        None => {
            // the first vertex with room beside it (a sharp first corner, as
            // where a repaired ring crossed itself, may have none)
            let (i, h) = (0..outer.len())
                .map(|i| (i, inside_near(&outer, i, 2.0)))
                .find(|(i, h)| *h != outer[*i] && area::inside(*h, &outer))
                .unwrap_or((0, outer[0]));
            let which = if i == 0 {
                "first point".to_string()
            } else {
                format!("vertex {} (the first with room inside it)", i + 1)
            };
            notes.push(format!(
                "home 2 m inside the boundary's {which} {}, {} (home must be inside the field): {}, {}",
                outer[i][1], outer[i][0], h[1], h[0]
            ));
            h
        }
    };
    notes.push(format!("swath {} m, {} L/ha", opt.swath_m, rx.rate_l_ha));
    let name = if f.name.is_empty() {
        f.id.clone()
    } else {
        f.name.clone()
    };
    let scenario = json!({
        "name": name,
        "frame": "wgs84",
        "field": {"boundary": ring_json(&outer)},
        "home": [home[0], home[1]],
        "obstacles": obstacles,
        "vehicle": vehicle,
        "area": {
            "swath_m": opt.swath_m,
            "rate_l_ha": rx.rate_l_ha,
            "headland_passes": 1,
            "angle_deg": "auto",
            "no_spray": no_spray,
            "rate_zones": rx.rate_zones,
        },
        "planner": {"seed": 1},
        "notes": notes,
    });
    let text = serde_json::to_string_pretty(&scenario)
        .map_err(|e| FieldsError::invalid(file, "scenario", e.to_string()))?;
    Ok((text + "\n", notes))
}

#[cfg(test)]
mod home_tests {
    use super::*;

    /// A ring written closed (its first point repeated last) still gets a
    /// home inside it, 2 m from the first point, at a convex and at a
    /// reflex first vertex.
    #[test]
    fn home_is_inside_a_closed_ring() {
        let sq: Vec<LonLat> = vec![
            [10.0, 50.0],
            [10.001, 50.0],
            [10.001, 50.001],
            [10.0, 50.001],
            [10.0, 50.0],
        ];
        let notch: Vec<LonLat> = vec![
            [10.0005, 50.0005],
            [10.0, 50.001],
            [10.0, 50.0],
            [10.001, 50.0],
            [10.001, 50.001],
            [10.0005, 50.0005],
        ];
        for ring in [sq, notch] {
            let h = inside_near(&ring, 0, 2.0);
            assert!(area::inside(h, &ring), "{h:?} not inside {ring:?}");
            let d = ((h[0] - ring[0][0]) * 50f64.to_radians().cos() * 111_320.0)
                .hypot((h[1] - ring[0][1]) * 111_320.0);
            assert!(d > 1.0 && d < 3.0, "home {d} m from the first point");
        }
    }
}
