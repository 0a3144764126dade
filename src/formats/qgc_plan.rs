//! QGroundControl `.plan` (JSON, `fileType` "Plan", `version` 1).
//!
//! - `mission` (version 2): `firmwareType` (3 ArduPilot, 12 PX4, 0 generic),
//!   `vehicleType` 2 (quadrotor), `cruiseSpeed`, `hoverSpeed`,
//!   `globalPlanAltitudeMode` (1 relative; over a DEM the items' shared
//!   terrain mode, see [`super::qgc_alt`]), `plannedHomePosition`
//!   `[lat, lon, alt AMSL]` (row 0: QGC keeps home out of `items`), and
//!   `items`: one `SimpleItem` per item from row 1, with `autoContinue`,
//!   `command`, `doJumpId` (= seq), `frame`, `params` (7: p1-p4, lat, lon,
//!   alt; NaN as `null`), and for NAV items with a position QGroundControl's
//!   `AltitudeMode`, `Altitude` and `AMSLAltAboveTerrain` ([`super::qgc_alt`]:
//!   relative, absolute, and over a DEM calculated above terrain or terrain
//!   frame), checked against the frame on reading.
//! - `geoFence` (version 2): `polygons` `[{inclusion, polygon: [[lat, lon]...], version 1}]`,
//!   `circles` `[{circle: {center: [lat, lon], radius}, inclusion, version 1}]`
//!   and, when the fence has one, `breachReturn` `[lat, lon, alt]` (the
//!   `FENCE_RETURN_POINT` item).
//! - A fence file (fence items, no mission: a `.waypoints` of fence rows) has
//!   no home: its planned home is the first fence vertex, said in a note.
//! - `rallyPoints` (version 2): `points` `[[lat, lon, alt]]` (altitude relative to home).
//!
//! Keys are written sorted (as QGroundControl writes them), indented by 4.

use super::num::{param_to_xy, xy_text, xy_to_param};
use super::qgc_alt;
use super::waypoints::FENCE_RETURN_POINT;
use super::FormatError;
use crate::mission::build::BuiltMission;
use crate::mission::check::is_nav;
use crate::mission::pump::INT_UNSET;
use crate::mission::{cmd, frame, MissionItem, MissionSet};
use crate::scenario::model::{Autopilot, Problem};
use crate::terrain::Dem;
use serde::Serialize;
use serde_json::{json, Map, Value};

const QGC_ARDUPILOT: u64 = 3;
const QGC_PX4: u64 = 12;
const QGC_GENERIC: u64 = 0;
const VEHICLE_QUADROTOR: u64 = 2;
/// QGroundControl's default cruise speed for a multicopter plan with none given.
const DEFAULT_SPEED: f64 = 5.0;

fn num(v: f64) -> Value {
    serde_json::Number::from_f64(v).map_or(Value::Null, Value::Number)
}

fn num32(v: f32) -> Value {
    num(f64::from(v))
}

fn deg(v: i32) -> Value {
    if v == INT_UNSET {
        Value::Null
    } else {
        num(f64::from(v) / 1e7)
    }
}

/// An item's JSON; `ground` is the DEM's height under it (a mission lifted
/// over a DEM), for QGroundControl's terrain modes ([`super::qgc_alt`]).
/// Returns the item's altitude mode too, when it has one.
fn item_json(it: &MissionItem, ground: Option<f64>) -> (Value, Option<u64>) {
    let mut m = Map::new();
    m.insert("autoContinue".into(), Value::Bool(it.autocontinue != 0));
    m.insert("command".into(), json!(it.command));
    m.insert("doJumpId".into(), json!(it.seq));
    m.insert("frame".into(), json!(it.frame));
    m.insert(
        "params".into(),
        Value::Array(vec![
            num32(it.param1),
            num32(it.param2),
            num32(it.param3),
            num32(it.param4),
            num(xy_to_param(it.frame, it.x)),
            num(xy_to_param(it.frame, it.y)),
            num32(it.z),
        ]),
    );
    m.insert("type".into(), json!("SimpleItem"));
    let mode = if is_nav(it.command) && it.x != INT_UNSET {
        qgc_alt::insert(&mut m, it, ground)
    } else {
        None
    };
    (Value::Object(m), mode)
}

fn fence_json(fence: &[MissionItem]) -> Value {
    let mut polygons = Vec::new();
    let mut circles = Vec::new();
    let mut i = 0usize;
    while let Some(it) = fence.get(i) {
        match it.command {
            cmd::NAV_FENCE_POLYGON_VERTEX_INCLUSION | cmd::NAV_FENCE_POLYGON_VERTEX_EXCLUSION => {
                // a polygon: the run of vertices of this command (param1 = count)
                let n = if it.param1.is_finite() && it.param1 >= 1.0 {
                    it.param1 as usize
                } else {
                    1
                };
                let verts: Vec<Value> = fence
                    .iter()
                    .skip(i)
                    .take(n)
                    .take_while(|v| v.command == it.command)
                    .map(|v| json!([deg(v.x), deg(v.y)]))
                    .collect();
                i += verts.len().max(1);
                polygons.push(json!({
                    "inclusion": it.command == cmd::NAV_FENCE_POLYGON_VERTEX_INCLUSION,
                    "polygon": verts,
                    "version": 1,
                }));
            }
            cmd::NAV_FENCE_CIRCLE_INCLUSION | cmd::NAV_FENCE_CIRCLE_EXCLUSION => {
                circles.push(json!({
                    "circle": {"center": [deg(it.x), deg(it.y)], "radius": num32(it.param1)},
                    "inclusion": it.command == cmd::NAV_FENCE_CIRCLE_INCLUSION,
                    "version": 1,
                }));
                i += 1;
            }
            _ => i += 1,
        }
    }
    let mut g = json!({"circles": circles, "polygons": polygons, "version": 2});
    if let Some(r) = fence.iter().find(|it| it.command == FENCE_RETURN_POINT) {
        g["breachReturn"] = json!([deg(r.x), deg(r.y), num32(r.z)]);
    }
    g
}

/// What a `.plan` loses of row 0: it keeps home as `plannedHomePosition`
/// (latitude, longitude, altitude) and reads it back as a plain home item.
fn home_note(home: &MissionItem) -> Option<String> {
    let params = [home.param1, home.param2, home.param3, home.param4];
    let plain = home.frame == frame::GLOBAL
        && home.command == cmd::NAV_WAYPOINT
        && params.iter().all(|p| p.to_bits() == 0)
        && home.autocontinue == 1
        && !home.z.is_nan();
    (!plain).then(|| {
        format!(
            "row 0 (home) keeps only its position in a .plan: frame {}, command {}, params [{}, {}, {}, {}], autocontinue {}, alt {} read back as frame 0, command 16, params 0, autocontinue 1",
            home.frame,
            home.command,
            home.param1,
            home.param2,
            home.param3,
            home.param4,
            home.autocontinue,
            home.z
        )
    })
}

/// Where a fence item goes in a `.plan`: polygons, circles, the return point.
fn fence_rank(command: u16) -> Option<u8> {
    match command {
        cmd::NAV_FENCE_POLYGON_VERTEX_INCLUSION | cmd::NAV_FENCE_POLYGON_VERTEX_EXCLUSION => {
            Some(0)
        }
        cmd::NAV_FENCE_CIRCLE_INCLUSION | cmd::NAV_FENCE_CIRCLE_EXCLUSION => Some(1),
        FENCE_RETURN_POINT => Some(2),
        _ => None,
    }
}

/// What a `.plan` geofence cannot keep of `fence` as it is: items it has no
/// place for, a second return point, an order other than its own.
fn fence_notes(fence: &[MissionItem]) -> Vec<String> {
    let mut notes = Vec::new();
    for it in fence.iter().filter(|it| fence_rank(it.command).is_none()) {
        notes.push(format!(
            "fence item {} (command {}) is left out: a .plan geofence holds polygons, circles and one return point",
            it.seq, it.command
        ));
    }
    let returns: Vec<&MissionItem> = fence
        .iter()
        .filter(|it| it.command == FENCE_RETURN_POINT)
        .collect();
    if let [_, second, ..] = returns.as_slice() {
        notes.push(format!(
            "fence item {} is a second return point and is left out: a .plan holds one",
            second.seq
        ));
    }
    let ranks: Vec<u8> = fence
        .iter()
        .filter_map(|it| fence_rank(it.command))
        .collect();
    if ranks.windows(2).any(|w| w[0] > w[1]) {
        notes.push(
            "fence items reordered: a .plan keeps polygons, then circles, then the return point"
                .to_string(),
        );
    }
    notes
}

fn firmware(a: Option<Autopilot>) -> u64 {
    match a {
        Some(Autopilot::ArduPilot) => QGC_ARDUPILOT,
        Some(Autopilot::Px4) => QGC_PX4,
        None => QGC_GENERIC,
    }
}

/// The `.plan` text; `dem`: the DEM the mission was lifted over, for
/// QGroundControl's terrain modes ([`super::qgc_alt`]).
fn render(
    set: &MissionSet,
    cruise: f64,
    hover: f64,
    dem: Option<&Dem>,
) -> Result<String, FormatError> {
    let home = set.mission.first().ok_or_else(|| FormatError::Unwritable {
        seq: 0,
        msg: "the mission has no row 0 (home) for `plannedHomePosition`".to_string(),
    })?;
    let mut modes = Vec::new();
    let mut items: Vec<Value> = Vec::with_capacity(set.mission.len());
    for it in set.mission.iter().skip(1) {
        let ground = dem.and_then(|d| qgc_alt::ground_under(d, it));
        let (v, mode) = item_json(it, ground);
        modes.extend(mode);
        items.push(v);
    }
    let rally: Vec<Value> = set
        .rally
        .iter()
        .map(|r| json!([deg(r.x), deg(r.y), num32(r.z)]))
        .collect();
    let doc = json!({
        "fileType": "Plan",
        "geoFence": fence_json(&set.fence),
        "groundStation": "sprayplan",
        "mission": {
            "cruiseSpeed": num(cruise),
            "firmwareType": firmware(set.autopilot),
            "globalPlanAltitudeMode": qgc_alt::global_mode(&modes, dem.is_some()),
            "hoverSpeed": num(hover),
            "items": items,
            "plannedHomePosition": [deg(home.x), deg(home.y), num32(home.z)],
            "vehicleType": VEHICLE_QUADROTOR,
            "version": 2,
        },
        "rallyPoints": {"points": rally, "version": 2},
        "version": 1,
    });
    let mut buf = Vec::new();
    let fmt = serde_json::ser::PrettyFormatter::with_indent(b"    ");
    let mut ser = serde_json::Serializer::with_formatter(&mut buf, fmt);
    doc.serialize(&mut ser)
        .map_err(|e| FormatError::Unwritable {
            seq: 0,
            msg: e.to_string(),
        })?;
    let mut s = String::from_utf8(buf).map_err(|e| FormatError::Unwritable {
        seq: 0,
        msg: e.to_string(),
    })?;
    s.push('\n');
    Ok(s)
}

fn check_writable(set: &MissionSet) -> Result<(), FormatError> {
    for (kind, list) in [
        ("mission", &set.mission),
        ("fence", &set.fence),
        ("rally", &set.rally),
    ] {
        for it in list {
            let ps = [it.param1, it.param2, it.param3, it.param4, it.z];
            if let Some(k) = ps.iter().position(|p| p.is_infinite()) {
                let name = ["param1", "param2", "param3", "param4", "alt"]
                    .get(k)
                    .copied()
                    .unwrap_or("?");
                return Err(FormatError::Unwritable {
                    seq: usize::from(it.seq),
                    msg: format!("{kind} {name} is infinite, which a .plan (JSON) cannot hold"),
                });
            }
        }
    }
    Ok(())
}

/// The speed of the first `DO_CHANGE_SPEED`, if any.
fn mission_speed(set: &MissionSet) -> Option<f64> {
    set.mission
        .iter()
        .find(|it| it.command == cmd::DO_CHANGE_SPEED && it.param2.is_finite() && it.param2 > 0.0)
        .map(|it| f64::from(it.param2))
}

/// A `.plan` from a mission set alone (see the module docs).
pub fn write(set: &MissionSet) -> Result<String, FormatError> {
    write_noted(set).map(|(text, _)| text)
}

/// [`write`], with notes: for a fence file (a fence and no mission, as a
/// `.waypoints` of fence rows reads) the planned home it takes, the first
/// fence vertex at altitude 0; and what the geofence could not keep.
pub fn write_noted(set: &MissionSet) -> Result<(String, Vec<String>), FormatError> {
    check_writable(set)?;
    let speed = mission_speed(set).unwrap_or(DEFAULT_SPEED);
    let mut notes = fence_notes(&set.fence);
    if let Some(home) = set.mission.first() {
        notes.extend(home_note(home));
    }
    let text = match (set.mission.is_empty(), set.fence.first()) {
        (true, Some(first)) => {
            let home = MissionItem {
                current: 1,
                x: first.x,
                y: first.y,
                ..MissionItem::new(frame::GLOBAL, cmd::NAV_WAYPOINT)
            };
            notes.push(format!(
                "no home row (a fence file): planned home is the first fence vertex ({}, {}) at altitude 0",
                xy_text(frame::GLOBAL, first.x),
                xy_text(frame::GLOBAL, first.y)
            ));
            let with_home = MissionSet {
                mission: vec![home],
                ..set.clone()
            };
            render(&with_home, speed, speed, None)?
        }
        _ => render(set, speed, speed, None)?,
    };
    Ok((text, notes))
}

/// The full `.plan` for `sprayplan plan --plan`: mission, fence and rally of
/// the built mission, speeds from the vehicle.
pub fn write_plan_file(problem: &Problem, built: &BuiltMission) -> String {
    plan_file(problem, built, None)
}

/// [`write_plan_file`] for a mission lifted over `dem`: its items in
/// QGroundControl's terrain modes (calculated above terrain for AMSL items,
/// terrain frame for frame 10), with the DEM's ground under each.
pub fn write_plan_file_over(problem: &Problem, built: &BuiltMission, dem: &Dem) -> String {
    plan_file(problem, built, Some(dem))
}

fn plan_file(problem: &Problem, built: &BuiltMission, dem: Option<&Dem>) -> String {
    let speed = problem.vehicle.speed;
    match render(&built.set, speed, speed, dem) {
        Ok(s) => s,
        // only an empty mission fails, and build() never makes one
        Err(e) => format!("{{\"error\": {}}}\n", Value::String(e.to_string())),
    }
}

// ---------------------------------------------------------------- reading

pub(super) struct Cursor<'a> {
    pub(super) v: &'a Value,
    pub(super) path: String,
}

impl<'a> Cursor<'a> {
    pub(super) fn key(&self, k: &str) -> Result<Cursor<'a>, FormatError> {
        let path = if self.path.is_empty() {
            k.to_string()
        } else {
            format!("{}.{k}", self.path)
        };
        match self.v.get(k) {
            Some(v) => Ok(Cursor { v, path }),
            None => Err(FormatError::MissingKey(path)),
        }
    }

    pub(super) fn opt(&self, k: &str) -> Option<Cursor<'a>> {
        self.key(k).ok()
    }

    pub(super) fn bad(&self, msg: impl Into<String>) -> FormatError {
        FormatError::BadKey {
            key: self.path.clone(),
            msg: msg.into(),
        }
    }

    pub(super) fn array(&self) -> Result<Vec<Cursor<'a>>, FormatError> {
        match self.v {
            Value::Array(a) => Ok(a
                .iter()
                .enumerate()
                .map(|(i, v)| Cursor {
                    v,
                    path: format!("{}[{i}]", self.path),
                })
                .collect()),
            other => Err(self.bad(format!("expected an array, got {}", kind(other)))),
        }
    }

    /// A number, or NaN for `null`.
    fn number(&self) -> Result<f64, FormatError> {
        match self.v {
            Value::Null => Ok(f64::NAN),
            Value::Number(n) => n.as_f64().ok_or_else(|| self.bad("not a number")),
            other => Err(self.bad(format!("expected a number, got {}", kind(other)))),
        }
    }

    fn uint(&self, max: u64) -> Result<u64, FormatError> {
        match self.v.as_u64() {
            Some(n) if n <= max => Ok(n),
            _ => Err(self.bad(format!(
                "expected an integer 0-{max}, got {}",
                short(self.v)
            ))),
        }
    }

    fn boolean(&self) -> Result<bool, FormatError> {
        self.v
            .as_bool()
            .ok_or_else(|| self.bad(format!("expected true or false, got {}", short(self.v))))
    }

    fn coord(&self, frame: u8, v: f64) -> Result<i32, FormatError> {
        param_to_xy(frame, v).map_err(|m| self.bad(m))
    }
}

fn kind(v: &Value) -> &'static str {
    match v {
        Value::Null => "null",
        Value::Bool(_) => "a boolean",
        Value::Number(_) => "a number",
        Value::String(_) => "a string",
        Value::Array(_) => "an array",
        Value::Object(_) => "an object",
    }
}

fn short(v: &Value) -> String {
    super::clip(&v.to_string())
}

fn json_error(e: &serde_json::Error) -> FormatError {
    let msg = e.to_string();
    let msg = match msg.rfind(" at line ") {
        Some(i) => msg.get(..i).unwrap_or(&msg).to_string(),
        None => msg,
    };
    FormatError::Json {
        line: e.line(),
        column: e.column(),
        msg,
    }
}

fn f32_of(c: &Cursor) -> Result<f32, FormatError> {
    let v = c.number()?;
    if v.is_finite() && v.abs() > f64::from(f32::MAX) {
        return Err(c.bad(format!("{v} does not fit a 32-bit float")));
    }
    Ok(v as f32)
}

pub(super) fn read_item(c: &Cursor, seq: usize) -> Result<MissionItem, FormatError> {
    let ty = c.key("type")?;
    match ty.v.as_str() {
        Some("SimpleItem") => {}
        Some(other) => {
            return Err(ty.bad(format!(
                "`{}` is not a mission item type (SimpleItem or ComplexItem)",
                super::clip(other)
            )))
        }
        None => return Err(ty.bad(format!("expected a string, got {}", short(ty.v)))),
    }
    let command = c.key("command")?.uint(u64::from(u16::MAX))? as u16;
    let frame = c.key("frame")?.uint(u64::from(u8::MAX))? as u8;
    let auto = c.key("autoContinue")?.boolean()?;
    let pc = c.key("params")?;
    let params = pc.array()?;
    if params.len() != 7 {
        return Err(pc.bad(format!("expected 7 params, got {}", params.len())));
    }
    let p = |i: usize| -> Result<&Cursor, FormatError> {
        params.get(i).ok_or_else(|| pc.bad("expected 7 params"))
    };
    let seq = u16::try_from(seq).map_err(|_| c.bad("more than 65535 items"))?;
    let mut it = MissionItem {
        seq,
        frame,
        command,
        current: 0,
        autocontinue: u8::from(auto),
        param1: f32_of(p(0)?)?,
        param2: f32_of(p(1)?)?,
        param3: f32_of(p(2)?)?,
        param4: f32_of(p(3)?)?,
        x: p(4)?.coord(frame, p(4)?.number()?)?,
        y: p(5)?.coord(frame, p(5)?.number()?)?,
        z: f32_of(p(6)?)?,
    };
    if let Value::Object(obj) = c.v {
        qgc_alt::read(obj, &c.path, &mut it)?;
    }
    Ok(it)
}

fn latlon(c: &Cursor, want: usize) -> Result<Vec<f64>, FormatError> {
    let a = c.array()?;
    if a.len() < want {
        return Err(c.bad(format!(
            "expected [lat, lon{}], got {} numbers",
            if want == 3 { ", alt" } else { "" },
            a.len()
        )));
    }
    a.iter().take(want).map(|x| x.number()).collect()
}

fn geo_item(
    c: &Cursor,
    command: u16,
    f: u8,
    ll: &[f64],
    p1: f32,
    z: f32,
) -> Result<MissionItem, FormatError> {
    let lat = ll.first().copied().unwrap_or(f64::NAN);
    let lon = ll.get(1).copied().unwrap_or(f64::NAN);
    Ok(MissionItem {
        seq: 0,
        frame: f,
        command,
        current: 0,
        autocontinue: 1,
        param1: p1,
        param2: 0.0,
        param3: 0.0,
        param4: 0.0,
        x: c.coord(f, lat)?,
        y: c.coord(f, lon)?,
        z,
    })
}

/// Reads a `.plan`: mission (row 0 from `plannedHomePosition`), fence, rally,
/// and the autopilot from `firmwareType`.
pub fn read(text: &str) -> Result<MissionSet, FormatError> {
    read_noted(text).map(|(set, _)| set)
}

/// [`read`], with a note for each complex item read as the items
/// QGroundControl generated inside it (`super::qgc_complex`).
pub fn read_noted(text: &str) -> Result<(MissionSet, Vec<String>), FormatError> {
    let mut notes = Vec::new();
    let root_v: Value = serde_json::from_str(text).map_err(|e| json_error(&e))?;
    let root = Cursor {
        v: &root_v,
        path: String::new(),
    };
    let ft = root.key("fileType")?;
    if ft.v.as_str() != Some("Plan") {
        return Err(ft.bad(format!("expected \"Plan\", got {}", short(ft.v))));
    }
    let m = root.key("mission")?;
    let autopilot = match m
        .opt("firmwareType")
        .map(|c| c.uint(u64::from(u8::MAX)))
        .transpose()?
    {
        Some(QGC_ARDUPILOT) => Some(Autopilot::ArduPilot),
        Some(QGC_PX4) => Some(Autopilot::Px4),
        _ => None,
    };
    let hc = m.key("plannedHomePosition")?;
    let home = latlon(&hc, 3)?;
    let mut home_item = geo_item(&hc, cmd::NAV_WAYPOINT, frame::GLOBAL, &home, 0.0, 0.0)?;
    home_item.current = 1;
    let alt = home.get(2).copied().unwrap_or(0.0);
    home_item.z = if alt.is_nan() { 0.0 } else { alt as f32 };
    let mut mission = vec![home_item];
    for c in m.key("items")?.array()? {
        if c.v.get("type").and_then(Value::as_str) == Some(super::qgc_complex::COMPLEX_ITEM) {
            let (items, note) = super::qgc_complex::read(&c, mission.len())?;
            mission.extend(items);
            notes.push(note);
            continue;
        }
        let it = read_item(&c, mission.len())?;
        mission.push(it);
    }
    let mut fence = Vec::new();
    if let Some(g) = root.opt("geoFence") {
        if let Some(polys) = g.opt("polygons") {
            for pc in polys.array()? {
                let inclusion = pc.key("inclusion")?.boolean()?;
                let command = if inclusion {
                    cmd::NAV_FENCE_POLYGON_VERTEX_INCLUSION
                } else {
                    cmd::NAV_FENCE_POLYGON_VERTEX_EXCLUSION
                };
                let verts = pc.key("polygon")?;
                let vs = verts.array()?;
                if vs.len() < 3 {
                    return Err(verts.bad(format!(
                        "a fence polygon needs at least 3 vertices, got {}",
                        vs.len()
                    )));
                }
                for v in &vs {
                    let ll = latlon(v, 2)?;
                    fence.push(geo_item(
                        v,
                        command,
                        frame::GLOBAL,
                        &ll,
                        vs.len() as f32,
                        0.0,
                    )?);
                }
            }
        }
        let breach = g.opt("breachReturn");
        if let Some(circles) = g.opt("circles") {
            for cc in circles.array()? {
                let inclusion = cc.key("inclusion")?.boolean()?;
                let circle = cc.key("circle")?;
                let center = circle.key("center")?;
                let ll = latlon(&center, 2)?;
                let radius = f32_of(&circle.key("radius")?)?;
                let command = if inclusion {
                    cmd::NAV_FENCE_CIRCLE_INCLUSION
                } else {
                    cmd::NAV_FENCE_CIRCLE_EXCLUSION
                };
                fence.push(geo_item(&center, command, frame::GLOBAL, &ll, radius, 0.0)?);
            }
        }
        if let Some(rc) = breach {
            let ll = latlon(&rc, 3)?;
            let z = ll.get(2).copied().unwrap_or(0.0);
            let z = if z.is_nan() { 0.0 } else { z as f32 };
            fence.push(geo_item(
                &rc,
                FENCE_RETURN_POINT,
                frame::GLOBAL,
                &ll,
                0.0,
                z,
            )?);
        }
    }
    let mut rally = Vec::new();
    if let Some(r) = root.opt("rallyPoints") {
        if let Some(points) = r.opt("points") {
            for pc in points.array()? {
                let ll = latlon(&pc, 3)?;
                let z = ll.get(2).copied().unwrap_or(0.0) as f32;
                rally.push(geo_item(
                    &pc,
                    cmd::NAV_RALLY_POINT,
                    frame::GLOBAL_RELATIVE_ALT,
                    &ll,
                    0.0,
                    z,
                )?);
            }
        }
    }
    for list in [&mut fence, &mut rally] {
        for (i, it) in list.iter_mut().enumerate() {
            it.seq = u16::try_from(i).unwrap_or(u16::MAX);
        }
    }
    let set = MissionSet {
        autopilot,
        mission,
        fence,
        rally,
    };
    Ok((set, notes))
}
