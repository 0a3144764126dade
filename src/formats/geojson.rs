//! GeoJSON (RFC 7946): coordinates `[lon, lat]` in WGS84 degrees with 7
//! decimals (about 1 cm), polygons closed and counter-clockwise.
//!
//! One FeatureCollection; each feature's `properties.kind` says what it is:
//! - `field`: the boundary (Polygon);
//! - `obstacle`: each obstacle (Polygon; a circle as a 64-gon with
//!   `radius_m`), with `height_m`;
//! - `margin`: each blocking obstacle grown by the safety margin (the
//!   exclusion the route keeps out of);
//! - `spray_point`: Point with `id`, `order` (1 = visited first) and `hover_s`;
//! - `home`: Point with `alt_amsl_m`;
//! - `route`: the flown route as a LineString, with `length_m` and `altitude_m`.
//!
//! Over a DEM ([`write_geojson_over`], a mission lifted by the terrain
//! stage) every coordinate gets its altitude, `[lon, lat, alt]` in metres
//! above mean sea level (the DEM's datum, as the mission's `MAV_FRAME_GLOBAL`
//! items; the collection says so in `altitude_reference`): the field,
//! obstacles and margins at the ground under each vertex (a ring the DEM
//! does not cover whole stays 2D), spray points at ground + spray height,
//! home at its ground (`alt_amsl_m` too), and the route is the lifted
//! mission's own 3D path: home, the take-off climb, every waypoint and
//! interstitial at the height flown (a terrain-frame item at its height
//! above the DEM's ground), and an RTL as ArduPilot flies it (up to
//! max(current, home ground + `kinematics.rtl_alt`), across, down).
//!
//! Reading one back ([`read`]) gives the route as a mission without pump
//! commands: home, a waypoint per route vertex, a loiter of `hover_s` at
//! each spray point, RTL when the route ends at home; and the fence (field
//! as inclusion polygon, margins as exclusion polygons). A 3D route reads
//! back in `MAV_FRAME_GLOBAL` at its altitudes: a take-off where it first
//! climbs above home, a waypoint per vertex, a loiter where it arrives at
//! each spray point,
//! and a `NAV_LAND` where it ends coming down onto home.

use super::num::param_to_xy;
use super::FormatError;
use crate::geodesy::LocalFrame;
use crate::mission::{cmd, frame, BuiltMission, MissionItem, MissionSet};
use crate::plan::Plan;
use crate::scenario::model::{Problem, Pt, Shape};
use crate::terrain::Dem;
use serde_json::{json, Map, Value};

const CIRCLE_VERTICES: usize = 64;

fn round7(v: f64) -> Value {
    serde_json::Number::from_f64((v * 1e7).round() / 1e7).map_or(Value::Null, Value::Number)
}

fn round3(v: f64) -> Value {
    serde_json::Number::from_f64((v * 1e3).round() / 1e3).map_or(Value::Null, Value::Number)
}

fn lonlat(frame: &LocalFrame, p: Pt) -> Value {
    let (lat, lon) = frame.pt_to_latlon(p);
    Value::Array(vec![round7(lon), round7(lat)])
}

/// `[lon, lat, alt]` (alt in metres, 3 decimals).
fn lonlatalt(frame: &LocalFrame, p: Pt, alt: f64) -> Value {
    let (lat, lon) = frame.pt_to_latlon(p);
    Value::Array(vec![round7(lon), round7(lat), round3(alt)])
}

/// The ground under local points, from the DEM a mission was lifted over.
struct Ground<'a> {
    dem: &'a Dem,
    frame: &'a LocalFrame,
}

impl Ground<'_> {
    fn at(&self, p: Pt) -> Option<f64> {
        let (lat, lon) = self.frame.pt_to_latlon(p);
        self.dem.elevation(lat, lon)
    }
}

fn signed_area(ring: &[Pt]) -> f64 {
    let n = ring.len();
    (0..n)
        .map(|i| {
            let a = ring[i];
            let b = ring[(i + 1) % n];
            a.x * b.y - b.x * a.y
        })
        .sum::<f64>()
        / 2.0
}

/// A closed counter-clockwise ring of `[lon, lat]`; over a DEM `[lon, lat,
/// ground]` when the DEM covers every vertex.
fn ring_json(frame: &LocalFrame, ring: &[Pt], ground: Option<&Ground>) -> Value {
    let mut pts: Vec<Pt> = ring.to_vec();
    if let (Some(a), Some(b)) = (pts.first(), pts.last()) {
        if pts.len() > 1 && a == b {
            pts.pop();
        }
    }
    if signed_area(&pts) < 0.0 {
        pts.reverse();
    }
    if let Some(first) = pts.first().copied() {
        pts.push(first);
    }
    let heights: Option<Vec<f64>> = ground.and_then(|g| pts.iter().map(|p| g.at(*p)).collect());
    match heights {
        Some(h) => Value::Array(
            pts.iter()
                .zip(h)
                .map(|(p, z)| lonlatalt(frame, *p, z))
                .collect(),
        ),
        None => Value::Array(pts.iter().map(|p| lonlat(frame, *p)).collect()),
    }
}

fn circle_ring(c: Pt, r: f64) -> Vec<Pt> {
    (0..CIRCLE_VERTICES)
        .map(|k| {
            let a = std::f64::consts::TAU * k as f64 / CIRCLE_VERTICES as f64;
            Pt {
                x: c.x + r * a.cos(),
                y: c.y + r * a.sin(),
            }
        })
        .collect()
}

fn feature(geometry: Value, props: Value) -> Value {
    json!({"type": "Feature", "geometry": geometry, "properties": props})
}

fn polygon(frame: &LocalFrame, ring: &[Pt], ground: Option<&Ground>) -> Value {
    json!({"type": "Polygon", "coordinates": [ring_json(frame, ring, ground)]})
}

/// The FeatureCollection for `sprayplan plan --geojson`.
pub fn write_geojson(problem: &Problem, plan: &Plan) -> String {
    collection(problem, plan, None)
}

/// The FeatureCollection of a mission lifted over `dem` (`built`, by the
/// terrain stage): every coordinate with its altitude AMSL (module docs).
pub fn write_geojson_over(
    problem: &Problem,
    plan: &Plan,
    built: &BuiltMission,
    dem: &Dem,
) -> String {
    collection(problem, plan, Some((built, dem)))
}

/// The lifted mission's 3D path: (position, AMSL height) from home on the
/// ground, deduplicated.
fn route_3d(problem: &Problem, built: &BuiltMission, g: &Ground) -> Vec<(Pt, f64)> {
    let home = problem.home;
    let home_ground = g.at(home).unwrap_or(problem.origin.alt);
    let mut out: Vec<(Pt, f64)> = vec![(home, home_ground)];
    let push = |out: &mut Vec<(Pt, f64)>, p: Pt, z: f64| {
        let same = out
            .last()
            .is_some_and(|(q, zq)| (q.x - p.x).hypot(q.y - p.y) < 0.01 && (zq - z).abs() < 0.01);
        if !same {
            out.push((p, z));
        }
    };
    for (i, it) in built.set.mission.iter().enumerate().skip(1) {
        match it.command {
            cmd::NAV_TAKEOFF | cmd::NAV_WAYPOINT | cmd::NAV_LOITER_TIME | cmd::NAV_LAND => {
                let Some(p) = built.enu.get(i).copied().flatten() else {
                    continue;
                };
                let z = f64::from(it.z);
                let amsl = match it.frame {
                    10 | 11 => g.at(p).unwrap_or(home_ground) + z,
                    frame::GLOBAL_RELATIVE_ALT | frame::GLOBAL_RELATIVE_ALT_INT => home_ground + z,
                    _ => z,
                };
                push(&mut out, p, amsl);
            }
            cmd::NAV_RETURN_TO_LAUNCH => {
                let (here, z_here) = out.last().copied().unwrap_or((home, home_ground));
                let rtl_z = z_here.max(home_ground + problem.vehicle.kinematics.rtl_alt);
                push(&mut out, here, rtl_z);
                push(&mut out, home, rtl_z);
                push(&mut out, home, home_ground);
            }
            _ => {}
        }
    }
    out
}

fn collection(problem: &Problem, plan: &Plan, over: Option<(&BuiltMission, &Dem)>) -> String {
    let f = LocalFrame::new(problem.origin);
    let ground = over.map(|(_, dem)| Ground { dem, frame: &f });
    let g = ground.as_ref();
    let mut features = Vec::new();
    features.push(feature(
        polygon(&f, &problem.field, g),
        json!({"kind": "field", "name": problem.name}),
    ));
    for ob in &problem.obstacles {
        let (geom, radius) = match &ob.shape {
            Shape::Polygon(ring) => (polygon(&f, ring, g), None),
            Shape::Circle { center, radius } => (
                polygon(&f, &circle_ring(*center, *radius), g),
                Some(*radius),
            ),
        };
        let mut props = Map::new();
        props.insert("kind".into(), json!("obstacle"));
        props.insert("id".into(), json!(ob.id));
        props.insert("height_m".into(), round3(ob.height));
        props.insert(
            "overflown".into(),
            json!(plan.overflown.iter().any(|id| id == &ob.id)),
        );
        if let Some(r) = radius {
            props.insert("radius_m".into(), round3(r));
        }
        features.push(feature(geom, Value::Object(props)));
    }
    for m in &plan.grown {
        let mut props = Map::new();
        props.insert("kind".into(), json!("margin"));
        props.insert("id".into(), json!(m.id));
        props.insert("height_m".into(), round3(m.height));
        if let Some((_, r)) = m.circle {
            props.insert("radius_m".into(), round3(r));
        }
        features.push(feature(polygon(&f, &m.ring, g), Value::Object(props)));
    }
    let alt = problem.vehicle.altitude;
    let at = |p: Pt, above: f64| match g.and_then(|g| g.at(p)) {
        Some(z) => lonlatalt(&f, p, z + above),
        None => lonlat(&f, p),
    };
    for (pos, &i) in plan.order.iter().enumerate() {
        if let Some(sp) = problem.spray_points.get(i) {
            features.push(feature(
                json!({"type": "Point", "coordinates": at(sp.at, alt)}),
                json!({"kind": "spray_point", "id": sp.id, "order": pos + 1, "hover_s": sp.hover_s}),
            ));
        }
    }
    let home_alt = g
        .and_then(|g| g.at(problem.home))
        .unwrap_or(problem.origin.alt);
    features.push(feature(
        json!({"type": "Point", "coordinates": at(problem.home, 0.0)}),
        json!({"kind": "home", "alt_amsl_m": round3(home_alt)}),
    ));
    let route: Vec<Value> = match (over, g) {
        (Some((built, _)), Some(g)) => route_3d(problem, built, g)
            .into_iter()
            .map(|(p, z)| lonlatalt(&f, p, z))
            .collect(),
        _ => plan.route().iter().map(|p| lonlat(&f, *p)).collect(),
    };
    features.push(feature(
        json!({"type": "LineString", "coordinates": route}),
        json!({"kind": "route", "length_m": round3(plan.length_m), "altitude_m": round3(problem.vehicle.altitude)}),
    ));
    let mut doc = json!({"type": "FeatureCollection", "name": problem.name, "features": features});
    if over.is_some() {
        doc["altitude_reference"] = json!("AMSL");
    }
    let mut s = serde_json::to_string_pretty(&doc).unwrap_or_default();
    s.push('\n');
    s
}

// ---------------------------------------------------------------- reading

fn bad(key: &str, msg: impl Into<String>) -> FormatError {
    FormatError::BadKey {
        key: key.to_string(),
        msg: msg.into(),
    }
}

fn position(v: &Value, key: &str) -> Result<(i32, i32), FormatError> {
    let a = v
        .as_array()
        .ok_or_else(|| bad(key, "expected a [lon, lat] position"))?;
    let lon = a
        .first()
        .and_then(Value::as_f64)
        .ok_or_else(|| bad(key, "expected a [lon, lat] position"))?;
    let lat = a
        .get(1)
        .and_then(Value::as_f64)
        .ok_or_else(|| bad(key, "expected a [lon, lat] position"))?;
    let x = param_to_xy(frame::GLOBAL, lat).map_err(|m| bad(key, m))?;
    let y = param_to_xy(frame::GLOBAL, lon).map_err(|m| bad(key, m))?;
    Ok((x, y))
}

/// The altitude (third element) of a position, if it has one.
fn altitude(v: &Value, key: &str) -> Result<Option<f64>, FormatError> {
    match v.as_array().and_then(|a| a.get(2)) {
        None => Ok(None),
        Some(z) => match z.as_f64() {
            Some(z) if z.abs() <= f64::from(f32::MAX) => Ok(Some(z)),
            _ => Err(bad(key, "the altitude (third element) is not a number")),
        },
    }
}

fn item(command: u16, f: u8, (x, y): (i32, i32), p1: f32, z: f32) -> MissionItem {
    MissionItem {
        seq: 0,
        frame: f,
        command,
        current: 0,
        autocontinue: 1,
        param1: p1,
        param2: 0.0,
        param3: 0.0,
        param4: 0.0,
        x,
        y,
        z,
    }
}

/// Reads a FeatureCollection written by [`write_geojson`] back to a route
/// mission and fence (see the module docs).
pub fn read(text: &str) -> Result<MissionSet, FormatError> {
    let root: Value = serde_json::from_str(text).map_err(|e| FormatError::Json {
        line: e.line(),
        column: e.column(),
        msg: {
            let m = e.to_string();
            m.rfind(" at line ")
                .and_then(|i| m.get(..i))
                .unwrap_or(&m)
                .to_string()
        },
    })?;
    if root.get("type").and_then(Value::as_str) != Some("FeatureCollection") {
        return Err(bad("type", "expected \"FeatureCollection\""));
    }
    let features = root
        .get("features")
        .and_then(Value::as_array)
        .ok_or_else(|| FormatError::MissingKey("features".to_string()))?;
    let mut home: Option<((i32, i32), f32)> = None;
    let mut route: Option<(Vec<(i32, i32)>, f32)> = None;
    // the route's altitudes, when every vertex has one (a route over a DEM)
    let mut route_alts: Option<Vec<f64>> = None;
    let mut sprays: Vec<((i32, i32), f32)> = Vec::new();
    let mut fence = Vec::new();
    let mut exclusions = Vec::new();
    for (i, ft) in features.iter().enumerate() {
        let key = format!("features[{i}]");
        let kind = ft
            .pointer("/properties/kind")
            .and_then(Value::as_str)
            .unwrap_or("");
        let coords = ft.pointer("/geometry/coordinates");
        let ckey = format!("{key}.geometry.coordinates");
        let need = || FormatError::MissingKey(ckey.clone());
        match kind {
            "home" => {
                let c = coords.ok_or_else(need)?;
                let at = position(c, &ckey)?;
                let alt = match altitude(c, &ckey)? {
                    Some(z) => z,
                    None => ft
                        .pointer("/properties/alt_amsl_m")
                        .and_then(Value::as_f64)
                        .unwrap_or(0.0),
                };
                home = Some((at, alt as f32));
            }
            "route" => {
                let pts = coords.and_then(Value::as_array).ok_or_else(need)?;
                let mut out = Vec::new();
                let mut alts = Vec::new();
                for (k, p) in pts.iter().enumerate() {
                    let key = format!("{ckey}[{k}]");
                    out.push(position(p, &key)?);
                    alts.extend(altitude(p, &key)?);
                }
                route_alts = (!alts.is_empty()).then_some(alts);
                if route_alts.as_ref().is_some_and(|a| a.len() != out.len()) {
                    return Err(bad(
                        &ckey,
                        "some route vertices have an altitude and some do not",
                    ));
                }
                let alt = ft
                    .pointer("/properties/altitude_m")
                    .and_then(Value::as_f64)
                    .unwrap_or(0.0);
                route = Some((out, alt as f32));
            }
            "spray_point" => {
                let at = position(coords.ok_or_else(need)?, &ckey)?;
                let hover = ft
                    .pointer("/properties/hover_s")
                    .and_then(Value::as_f64)
                    .unwrap_or(0.0);
                sprays.push((at, hover.clamp(0.0, f64::from(f32::MAX)) as f32));
            }
            "field" | "margin" => {
                let ring = coords
                    .and_then(|c| c.get(0))
                    .and_then(Value::as_array)
                    .ok_or_else(need)?;
                let mut pts = Vec::new();
                for (k, p) in ring.iter().enumerate() {
                    pts.push(position(p, &format!("{ckey}[0][{k}]"))?);
                }
                if pts.len() > 1 && pts.first() == pts.last() {
                    pts.pop();
                }
                let command = if kind == "field" {
                    cmd::NAV_FENCE_POLYGON_VERTEX_INCLUSION
                } else {
                    cmd::NAV_FENCE_POLYGON_VERTEX_EXCLUSION
                };
                let n = pts.len() as f32;
                let items = pts
                    .into_iter()
                    .map(|p| item(command, frame::GLOBAL, p, n, 0.0));
                if kind == "field" {
                    fence.extend(items);
                } else {
                    exclusions.extend(items);
                }
            }
            _ => {}
        }
    }
    let (home_at, home_alt) =
        home.ok_or_else(|| FormatError::MissingKey("features[kind=home]".to_string()))?;
    let (route, alt) =
        route.ok_or_else(|| FormatError::MissingKey("features[kind=route]".to_string()))?;
    let mut mission = vec![item(
        cmd::NAV_WAYPOINT,
        frame::GLOBAL,
        home_at,
        0.0,
        home_alt,
    )];
    if let Some(m) = mission.first_mut() {
        m.current = 1;
    }
    if let Some(alts) = route_alts {
        mission.extend(route_3d_items(&route, &alts, &sprays));
        return Ok(finish(mission, fence, exclusions));
    }
    mission.push(item(
        cmd::NAV_TAKEOFF,
        frame::GLOBAL_RELATIVE_ALT,
        home_at,
        0.0,
        alt,
    ));
    let last = route.len().saturating_sub(1);
    for (k, p) in route.iter().enumerate().skip(1) {
        if k == last && *p == home_at {
            mission.push(item(
                cmd::NAV_RETURN_TO_LAUNCH,
                frame::MISSION,
                (0, 0),
                0.0,
                0.0,
            ));
            break;
        }
        mission.push(item(
            cmd::NAV_WAYPOINT,
            frame::GLOBAL_RELATIVE_ALT,
            *p,
            0.0,
            alt,
        ));
        if let Some((_, hover)) = sprays.iter().find(|(at, _)| at == p) {
            mission.push(item(
                cmd::NAV_LOITER_TIME,
                frame::GLOBAL_RELATIVE_ALT,
                *p,
                *hover,
                alt,
            ));
        }
    }
    Ok(finish(mission, fence, exclusions))
}

fn finish(
    mut mission: Vec<MissionItem>,
    mut fence: Vec<MissionItem>,
    exclusions: Vec<MissionItem>,
) -> MissionSet {
    fence.extend(exclusions);
    for list in [&mut mission, &mut fence] {
        for (i, it) in list.iter_mut().enumerate() {
            it.seq = u16::try_from(i).unwrap_or(u16::MAX);
        }
    }
    MissionSet {
        autopilot: None,
        mission,
        fence,
        rally: Vec::new(),
    }
}

/// The items (after home) of a 3D route, in `MAV_FRAME_GLOBAL` at its
/// altitudes (module docs).
fn route_3d_items(
    route: &[(i32, i32)],
    alts: &[f64],
    sprays: &[((i32, i32), f32)],
) -> Vec<MissionItem> {
    let mut out = Vec::new();
    let Some(&home) = route.first() else {
        return out;
    };
    let last = route.len().saturating_sub(1);
    let mut dwelt: Vec<usize> = Vec::new();
    for (k, (p, z)) in route.iter().zip(alts).enumerate().skip(1) {
        let z = *z as f32;
        let prev = route.get(k - 1).copied();
        let climbing_at_home = k == 1 && *p == home;
        let landing = k == last && *p == home && prev == Some(home);
        let command = if climbing_at_home {
            cmd::NAV_TAKEOFF
        } else if landing {
            cmd::NAV_LAND
        } else {
            cmd::NAV_WAYPOINT
        };
        out.push(item(command, frame::GLOBAL, *p, 0.0, z));
        // a loiter where the route arrives at a spray point (not where it
        // climbs or comes down there), once per point
        if command == cmd::NAV_WAYPOINT && prev != Some(*p) {
            if let Some(k) = sprays.iter().position(|(at, _)| at == p) {
                if !dwelt.contains(&k) {
                    dwelt.push(k);
                    out.push(item(
                        cmd::NAV_LOITER_TIME,
                        frame::GLOBAL,
                        *p,
                        sprays[k].1,
                        z,
                    ));
                }
            }
        }
    }
    out
}
