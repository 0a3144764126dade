//! GeoJSON FeatureCollection (RFC 7946, WGS84 `[lon, lat]`) to a [`Draft`].
//!
//! Each feature's `properties.kind` says what it is:
//! - `field`: a Polygon (exactly one; holes are not supported: draw them as obstacles);
//! - `obstacle`: a Polygon, or a Point with `radius` (metres); `height` (metres) required;
//!   `id` optional (default `O1`, `O2`, ... in file order);
//! - `spray_point`: a Point; `id` (default `P1`, `P2`, ... in file order) and
//!   `hover_s` optional;
//! - `home`: a Point (exactly one); optional `alt` = its height above the
//!   ellipsoid, metres (default 0). Home is the ENU origin.
//!
//! A single-part `MultiPolygon` / `MultiPoint` (as QGIS layers write them)
//! counts as its one part; an `id` on the feature itself (RFC 7946 §3.2)
//! stands in for `properties.id`. Other properties (QGIS adds `fid` and the
//! like) are ignored. Vehicle and
//! planner settings come from [`super::Overrides`] or the defaults.

use super::error::ScenarioError;
use super::raw::{strip_json_position, Frame, RawPlanner, Xy};
use super::validate::{
    geojson_vehicle_defaults, Draft, DraftObstacle, DraftRing, DraftShape, DraftSpray,
};
use serde_json::{Map, Value};

fn other(msg: impl Into<String>) -> ScenarioError {
    ScenarioError::Other(msg.into())
}

/// Reads a GeoJSON FeatureCollection.
pub fn draft(text: &str) -> Result<Draft, ScenarioError> {
    let root: Value = serde_json::from_str(text).map_err(|e| ScenarioError::Syntax {
        message: strip_json_position(&e.to_string()),
        line: Some(e.line()),
        column: Some(e.column()),
    })?;
    let obj = root
        .as_object()
        .ok_or_else(|| other("a GeoJSON file must be an object (a FeatureCollection)"))?;
    match obj.get("type").and_then(Value::as_str) {
        Some("FeatureCollection") => {}
        Some(t) => {
            return Err(other(format!(
                "type must be `FeatureCollection`, got `{t}`"
            )))
        }
        None => return Err(other("missing key `type` (`FeatureCollection`)")),
    }
    let features = obj
        .get("features")
        .and_then(Value::as_array)
        .ok_or_else(|| other("missing key `features` (an array)"))?;

    let mut field: Option<(usize, DraftRing, Option<String>)> = None;
    let mut home: Option<(usize, Xy, f64)> = None;
    let mut spray = Vec::new();
    let mut obstacles = Vec::new();

    for (i, f) in features.iter().enumerate() {
        let at = format!("features[{i}]");
        let fo = f
            .as_object()
            .ok_or_else(|| other(format!("{at} must be an object")))?;
        let mut props: Map<String, Value> = match fo.get("properties") {
            Some(Value::Object(m)) => m.clone(),
            Some(Value::Null) | None => Map::new(),
            Some(_) => return Err(other(format!("{at}.properties must be an object"))),
        };
        // RFC 7946 allows the id on the feature itself.
        if !props.contains_key("id") {
            if let Some(id) = fo.get("id") {
                props.insert("id".to_string(), id.clone());
            }
        }
        let kind = match props.get("kind") {
            Some(Value::String(k)) => k.as_str(),
            Some(_) => return Err(other(format!("{at}.properties.kind must be a string"))),
            None => return Err(other(format!("{at}: missing key `properties.kind`"))),
        };
        let geom = fo
            .get("geometry")
            .and_then(Value::as_object)
            .ok_or_else(|| other(format!("{at}: missing key `geometry`")))?;
        let mut gtype = geom.get("type").and_then(Value::as_str).unwrap_or("");
        let mut coords = geom
            .get("coordinates")
            .ok_or_else(|| other(format!("{at}: missing key `geometry.coordinates`")))?;
        let mut ckey = format!("{at}.geometry.coordinates");
        // QGIS writes single parts as MultiPolygon / MultiPoint layers.
        if let Some(single) = gtype.strip_prefix("Multi") {
            match coords.as_array().map(Vec::as_slice) {
                Some([one]) => {
                    gtype = single;
                    coords = one;
                    ckey.push_str("[0]");
                }
                Some(parts) => {
                    return Err(other(format!(
                        "{at}: a {gtype} with {} parts; give one {single} per feature",
                        parts.len()
                    )))
                }
                None => return Err(other(format!("{ckey} must be an array"))),
            }
        }
        match kind {
            "field" => {
                if let Some((j, _, _)) = &field {
                    return Err(other(format!(
                        "{at}: a second field (the first is features[{j}]); give exactly one"
                    )));
                }
                expect_type(&at, kind, gtype, "Polygon")?;
                let ring = exterior_ring(&ckey, coords)?;
                let name = props
                    .get("name")
                    .and_then(Value::as_str)
                    .map(str::to_string);
                field = Some((
                    i,
                    DraftRing {
                        name: format!("{at} (field)"),
                        vertex_prefix: format!("{ckey}[0]"),
                        vertices: ring,
                    },
                    name,
                ));
            }
            "home" => {
                if let Some((j, _, _)) = &home {
                    return Err(other(format!(
                        "{at}: a second home (the first is features[{j}]); give exactly one"
                    )));
                }
                expect_type(&at, kind, gtype, "Point")?;
                let p = position(&ckey, coords)?;
                let alt = number(&props, "alt", &at)?.unwrap_or(0.0);
                home = Some((i, p, alt));
            }
            "spray_point" => {
                expect_type(&at, kind, gtype, "Point")?;
                let id = id_of(&props, &at)?.unwrap_or_else(|| format!("P{}", spray.len() + 1));
                let p = position(&ckey, coords)?;
                spray.push(DraftSpray {
                    label: format!("{at} (spray_point {id})"),
                    at_key: "geometry.coordinates".to_string(),
                    id,
                    at: p,
                    hover_s: number(&props, "hover_s", &at)?,
                    dose_l: number(&props, "dose_l", &at)?,
                });
            }
            "obstacle" => {
                let id = id_of(&props, &at)?.unwrap_or_else(|| format!("O{}", obstacles.len() + 1));
                let label = format!("{at} (obstacle {id})");
                let height = number(&props, "height", &at)?
                    .ok_or_else(|| other(format!("{label}: missing key `properties.height`")))?;
                let shape = match gtype {
                    "Polygon" => DraftShape::Polygon(DraftRing {
                        name: label.clone(),
                        vertex_prefix: format!("{ckey}[0]"),
                        vertices: exterior_ring(&ckey, coords)?,
                    }),
                    "Point" => DraftShape::Circle {
                        center_key: "geometry.coordinates".to_string(),
                        center: position(&ckey, coords)?,
                        radius: number(&props, "radius", &at)?.ok_or_else(|| {
                            other(format!(
                                "{label}: a Point obstacle needs `properties.radius` (metres)"
                            ))
                        })?,
                    },
                    t => {
                        return Err(other(format!(
                        "{label}: geometry must be a Polygon or a Point with a radius, got `{t}`"
                    )))
                    }
                };
                obstacles.push(DraftObstacle {
                    label,
                    id,
                    shape,
                    height,
                });
            }
            k => {
                return Err(other(format!(
                    "{at}: unknown kind `{k}` (expected field, obstacle, spray_point or home)"
                )))
            }
        }
    }
    let (_, field, field_name) =
        field.ok_or_else(|| other("no feature with kind `field` (a Polygon)"))?;
    let (home_index, home, home_alt) =
        home.ok_or_else(|| other("no feature with kind `home` (a Point)"))?;
    let name = obj
        .get("name")
        .and_then(Value::as_str)
        .map(str::to_string)
        .or(field_name)
        .unwrap_or_else(|| "field".to_string());
    Ok(Draft {
        name,
        frame: Frame::Wgs84,
        origin: None,
        field,
        home_key: format!("features[{home_index}] (home)"),
        home,
        home_alt,
        spray,
        obstacles,
        vehicle: geojson_vehicle_defaults(),
        planner: RawPlanner::default(),
        area: None,
        terrain: None,
    })
}

fn expect_type(at: &str, kind: &str, got: &str, want: &str) -> Result<(), ScenarioError> {
    if got == want {
        Ok(())
    } else {
        Err(other(format!(
            "{at}: a `{kind}` must be a {want}, got geometry type `{got}`"
        )))
    }
}

fn number(props: &Map<String, Value>, key: &str, at: &str) -> Result<Option<f64>, ScenarioError> {
    match props.get(key) {
        None | Some(Value::Null) => Ok(None),
        Some(v) => v
            .as_f64()
            .map(Some)
            .ok_or_else(|| other(format!("{at}.properties.{key} must be a number, got {v}"))),
    }
}

fn id_of(props: &Map<String, Value>, at: &str) -> Result<Option<String>, ScenarioError> {
    match props.get("id") {
        None | Some(Value::Null) => Ok(None),
        Some(Value::String(s)) => Ok(Some(s.clone())),
        Some(Value::Number(n)) => Ok(Some(n.to_string())),
        Some(v) => Err(other(format!(
            "{at}.properties.id must be a string or a number, got {v}"
        ))),
    }
}

/// A GeoJSON position `[lon, lat]` or `[lon, lat, alt]` (altitude ignored).
fn position(key: &str, v: &Value) -> Result<Xy, ScenarioError> {
    let bad = || {
        other(format!(
            "{key} must be a position [lon, lat], got {}",
            short(v)
        ))
    };
    let a = v.as_array().ok_or_else(bad)?;
    if a.len() < 2 || a.len() > 3 {
        return Err(bad());
    }
    let lon = a.first().and_then(Value::as_f64).ok_or_else(bad)?;
    let lat = a.get(1).and_then(Value::as_f64).ok_or_else(bad)?;
    Ok([lon, lat])
}

fn exterior_ring(key: &str, v: &Value) -> Result<Vec<Xy>, ScenarioError> {
    let rings = v
        .as_array()
        .ok_or_else(|| other(format!("{key} must be an array of rings")))?;
    match rings.len() {
        0 => return Err(other(format!("{key} has no ring"))),
        1 => {}
        n => {
            return Err(other(format!(
                "{key} has {} holes; holes are not supported (draw them as obstacles)",
                n - 1
            )))
        }
    }
    let ring = rings
        .first()
        .and_then(Value::as_array)
        .ok_or_else(|| other(format!("{key}[0] must be an array of positions")))?;
    ring.iter()
        .enumerate()
        .map(|(j, p)| position(&format!("{key}[0][{j}]"), p))
        .collect()
}

/// A value for an error message, cut short.
fn short(v: &Value) -> String {
    let s = v.to_string();
    if s.chars().count() > 40 {
        let cut: String = s.chars().take(40).collect();
        format!("{cut}...")
    } else {
        s
    }
}
