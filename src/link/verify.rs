//! Read-back comparison: what the vehicle holds against what was sent,
//! compared by meaning, not by one autopilot's spelling (pure).
//!
//! Each autopilot rewrites some fields when it stores an item and reads it
//! back. [`normalise`] applies that autopilot's known rewriting to one item;
//! [`compare`] applies it to **both** sides (what was sent and what came back)
//! and compares the results, so an exact echo always verifies, the real
//! autopilot's rewriting verifies, and a real difference fails.
//!
//! ArduPilot (AP_Mission stores a packed command, not the MAVLink item):
//! frames 6 and 5 come back as 3 and 0; DO and CONDITION items come back with
//! frame 0 and x = y = z = 0 (except the few that carry a location); a
//! `NAV_WAYPOINT` keeps only param1 in whole seconds; `NAV_LOITER_TIME` keeps
//! param1 in whole seconds and param3 as a direction (±1, 0 comes back as 1);
//! a DO item keeps only the params it uses; autocontinue is always 1; row 0 is
//! its own home; fence vertices and rally points store no frame.
//!
//! PX4 (`MavlinkMissionManager::format_mavlink_mission_item`, read back with
//! `MISSION_REQUEST_INT`): frames 0 and 3 come back as 5 and 6;
//! `NAV_WAYPOINT` param3 comes back 0 and param4 (yaw) wrapped into
//! [0, 360); `NAV_LOITER_TIME` param2 and param4 as 0/1 (1 when the value
//! was above 0, so NaN gives 0); `NAV_TAKEOFF` params 1-3 as 0; `NAV_LAND`
//! params 1 and 3 as 0 (both take-off and landing yaw wrapped like the
//! waypoint's); a `MAV_FRAME_MISSION` item keeps x/y in a float and reads
//! them back rounded to an integer, a NaN or out-of-range value (such as
//! `INT32_MAX` stored as 2.1e9) as `INT32_MIN`.
//!
//! No arithmetic here can overflow or panic, whatever a vehicle sends.

use super::engine::Flavour;
use crate::mission::pump::INT_UNSET;
use crate::mission::{cmd, frame, MissionItem, MissionType};

/// The first difference found between the sent and the held items.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum Mismatch {
    #[error("verify {mission_type}: vehicle holds {held} items, {sent} were sent")]
    Count {
        mission_type: &'static str,
        sent: usize,
        held: usize,
    },
    #[error("verify {mission_type}: item {seq} (command {command}) {field} is {held} on the vehicle, {sent} was sent{}", compared_as(.normalised))]
    Field {
        mission_type: &'static str,
        seq: usize,
        command: u16,
        field: &'static str,
        /// The value as it was sent.
        sent: String,
        /// The value as the vehicle returned it.
        held: String,
        /// (autopilot, sent, held) after the autopilot's normalisation,
        /// when it changed either value.
        normalised: Option<Box<(&'static str, String, String)>>,
    },
}

fn compared_as(n: &Option<Box<(&'static str, String, String)>>) -> String {
    match n.as_deref() {
        Some((who, s, h)) => format!(" (compared as {who} keeps them: {s} sent, {h} held)"),
        None => String::new(),
    }
}

/// What an autopilot keeps of one item's params: `Some(f)` kept after
/// mapping with `f`, `None` dropped (read back as 0).
type Keep = [Option<fn(f32) -> f32>; 4];

fn same(v: f32) -> f32 {
    v
}
fn whole(v: f32) -> f32 {
    v.trunc()
}
fn direction(v: f32) -> f32 {
    if v < 0.0 {
        -1.0
    } else {
        1.0
    }
}
/// PX4 keeps a flag: `value > 0` (NaN is not).
fn flag(v: f32) -> f32 {
    if v > 0.0 {
        1.0
    } else {
        0.0
    }
}
/// PX4's `wrap_2pi` on a yaw in degrees: [0, 360); NaN and infinities give NaN.
fn wrap360(v: f32) -> f32 {
    if !v.is_finite() {
        return f32::NAN;
    }
    let w = f64::from(v).rem_euclid(360.0) as f32;
    if w >= 360.0 {
        0.0
    } else {
        w
    }
}

const ALL: Keep = [Some(same), Some(same), Some(same), Some(same)];

/// DO and CONDITION commands (no location unless listed in `DO_WITH_LOCATION`).
fn is_do(command: u16) -> bool {
    (112..=159).contains(&command) || (176..=252).contains(&command) || command == 3000
}

/// DO commands ArduPilot stores with their location.
const DO_WITH_LOCATION: [u16; 4] = [179, 189, 195, 201];

fn ardupilot_params(command: u16) -> Keep {
    match command {
        cmd::NAV_WAYPOINT => [Some(whole), None, None, None],
        cmd::NAV_LOITER_TIME => [Some(whole), None, Some(direction), None],
        cmd::NAV_RETURN_TO_LAUNCH | cmd::NAV_LAND | cmd::NAV_TAKEOFF => [None; 4],
        cmd::DO_CHANGE_SPEED => [Some(same), Some(same), Some(same), None],
        cmd::DO_SET_RELAY | cmd::DO_SET_SERVO => [Some(same), Some(same), None, None],
        cmd::DO_SPRAYER => [Some(same), None, None, None],
        cmd::NAV_FENCE_POLYGON_VERTEX_INCLUSION | cmd::NAV_FENCE_POLYGON_VERTEX_EXCLUSION => {
            [Some(same), None, None, None]
        }
        cmd::NAV_FENCE_CIRCLE_INCLUSION | cmd::NAV_FENCE_CIRCLE_EXCLUSION => {
            [Some(same), None, None, None]
        }
        cmd::NAV_RALLY_POINT => [None; 4],
        _ => ALL,
    }
}

/// PX4's params of an item in a global frame (`format_mavlink_mission_item`).
fn px4_params(command: u16) -> Keep {
    match command {
        cmd::NAV_WAYPOINT => [Some(same), Some(same), None, Some(wrap360)],
        cmd::NAV_LOITER_TIME => [Some(same), Some(flag), Some(same), Some(flag)],
        cmd::NAV_TAKEOFF => [None, None, None, Some(wrap360)],
        cmd::NAV_LAND => [None, Some(same), None, Some(wrap360)],
        _ => ALL,
    }
}

fn apply(keep: Keep, it: &mut MissionItem) {
    let p = [it.param1, it.param2, it.param3, it.param4];
    let mut out = [0.0f32; 4];
    for (o, (k, v)) in out.iter_mut().zip(keep.iter().zip(p)) {
        *o = k.map_or(0.0, |f| f(v));
    }
    [it.param1, it.param2, it.param3, it.param4] = out;
}

/// Frames compared by class: the `_INT` variants equal their float ones.
fn frame_class(f: u8) -> u8 {
    match f {
        5 => 0,
        6 => 3,
        11 => 10,
        other => other,
    }
}

/// PX4 keeps x/y of a `MAV_FRAME_MISSION` item in a float (`params[4..6]`)
/// and reads them back with `round()` into an `int32_t`: what does not fit
/// (NaN, `INT32_MAX` as 2147483648.0) comes back as `INT32_MIN`.
/// [`INT_UNSET`] is this model's NaN.
pub fn px4_mission_xy(v: i32) -> i32 {
    if v == INT_UNSET {
        return i32::MIN;
    }
    let f = f64::from(v as f32).round();
    if !(-2_147_483_648.0..2_147_483_648.0).contains(&f) {
        i32::MIN
    } else {
        f as i32
    }
}

/// What `flavour` reads back for `item` of `mission_type` (its normalisation).
/// Row 0 of an ArduPilot mission (its own home) is the caller's.
pub fn normalise(flavour: Flavour, item: &MissionItem) -> MissionItem {
    match flavour {
        Flavour::ArduPilot => ardupilot_compared(item),
        Flavour::Px4 => px4_stores(item),
        Flavour::Generic => MissionItem {
            frame: frame_class(item.frame),
            ..*item
        },
    }
}

/// What ArduPilot reads back for `item` (its normalisation, as [`compare`] assumes it).
/// Used by the simulated vehicle; row 0 handling is the caller's.
pub fn ardupilot_stores(item: &MissionItem) -> MissionItem {
    let mut h = *item;
    h.frame = frame_class(h.frame);
    h.autocontinue = 1;
    h.current = 0;
    apply(ardupilot_params(item.command), &mut h);
    if is_do(item.command) && !DO_WITH_LOCATION.contains(&item.command)
        || item.command == cmd::NAV_RETURN_TO_LAUNCH
    {
        h.frame = 0;
        h.x = 0;
        h.y = 0;
        h.z = 0.0;
    }
    h
}

/// [`ardupilot_stores`] plus what only matters for comparing: fence vertices
/// and rally points store no frame (ArduPilot re-chooses it), and a fence
/// vertex or circle no altitude.
fn ardupilot_compared(item: &MissionItem) -> MissionItem {
    let mut h = ardupilot_stores(item);
    if (5000..=5100).contains(&item.command) {
        h.frame = 0;
    }
    if matches!(
        item.command,
        cmd::NAV_FENCE_POLYGON_VERTEX_INCLUSION
            | cmd::NAV_FENCE_POLYGON_VERTEX_EXCLUSION
            | cmd::NAV_FENCE_CIRCLE_INCLUSION
            | cmd::NAV_FENCE_CIRCLE_EXCLUSION
    ) {
        h.z = 0.0;
    }
    h
}

/// What PX4 reads back (with `MISSION_REQUEST_INT`) for `item`.
pub fn px4_stores(item: &MissionItem) -> MissionItem {
    let mut h = *item;
    h.current = 0;
    match item.frame {
        frame::GLOBAL | frame::GLOBAL_INT => h.frame = frame::GLOBAL_INT,
        frame::GLOBAL_RELATIVE_ALT | frame::GLOBAL_RELATIVE_ALT_INT => {
            h.frame = frame::GLOBAL_RELATIVE_ALT_INT
        }
        _ => {}
    }
    if h.frame == frame::MISSION {
        h.x = px4_mission_xy(item.x);
        h.y = px4_mission_xy(item.y);
    } else if matches!(h.frame, frame::GLOBAL_INT | frame::GLOBAL_RELATIVE_ALT_INT) {
        apply(px4_params(item.command), &mut h);
    }
    h
}

/// Floats equal in meaning: both NaN, equal, or within 1e-4 relative (at least 1e-4 absolute).
fn close(a: f32, b: f32) -> bool {
    if a.is_nan() || b.is_nan() {
        return a.is_nan() && b.is_nan();
    }
    if a == b {
        return true;
    }
    let (a, b) = (f64::from(a), f64::from(b));
    (a - b).abs() <= 1e-4 * a.abs().max(b.abs()).max(1.0)
}

/// Two yaws in [0, 360) equal on the circle (359.99995 and 0 are the same heading).
fn close_yaw(a: f32, b: f32) -> bool {
    if close(a, b) {
        return true;
    }
    if !(a.is_finite() && b.is_finite()) {
        return false;
    }
    let d = (f64::from(a) - f64::from(b)).abs();
    (360.0 - d).abs() <= 1e-3
}

fn show(v: f32) -> String {
    format!("{v}")
}

/// Compares `sent` (as they went on the wire, seq renumbered) with `held`
/// (as read back), both normalised as `flavour` stores items. Row 0 of an
/// ArduPilot mission is its own home and is skipped.
pub fn compare(
    flavour: Flavour,
    mission_type: MissionType,
    sent: &[MissionItem],
    held: &[MissionItem],
) -> Result<(), Mismatch> {
    let tname = super::wire::type_name(mission_type);
    if sent.len() != held.len() {
        return Err(Mismatch::Count {
            mission_type: tname,
            sent: sent.len(),
            held: held.len(),
        });
    }
    for (seq, (s, h)) in sent.iter().zip(held).enumerate() {
        if flavour == Flavour::ArduPilot && mission_type == MissionType::Mission && seq == 0 {
            continue;
        }
        compare_item(flavour, tname, seq, s, h)?;
    }
    Ok(())
}

fn autopilot_word(flavour: Flavour) -> &'static str {
    match flavour {
        Flavour::ArduPilot => "ardupilot",
        Flavour::Px4 => "px4",
        Flavour::Generic => "the vehicle",
    }
}

/// One field of an item: its name, its text, and whether two normalised
/// values of it are equal.
struct Field {
    name: &'static str,
    raw: (String, String),
    norm: (String, String),
    equal: bool,
}

fn compare_item(
    flavour: Flavour,
    tname: &'static str,
    seq: usize,
    s: &MissionItem,
    h: &MissionItem,
) -> Result<(), Mismatch> {
    let ns = normalise(flavour, s);
    let nh = normalise(flavour, h);
    let fail = |f: Field| Mismatch::Field {
        mission_type: tname,
        seq,
        command: s.command,
        field: f.name,
        normalised: (f.norm != f.raw)
            .then(|| Box::new((autopilot_word(flavour), f.norm.0, f.norm.1))),
        sent: f.raw.0,
        held: f.raw.1,
    };
    let int_field = |name: &'static str, raw: (i64, i64), norm: (i64, i64), tol: i64| Field {
        name,
        raw: (raw.0.to_string(), raw.1.to_string()),
        norm: (norm.0.to_string(), norm.1.to_string()),
        equal: (norm.0 - norm.1).abs() <= tol,
    };
    let float_field = |name: &'static str, raw: (f32, f32), norm: (f32, f32), equal: bool| Field {
        name,
        raw: (show(raw.0), show(raw.1)),
        norm: (show(norm.0), show(norm.1)),
        equal,
    };
    if ns.command != nh.command {
        return Err(fail(int_field(
            "command",
            (s.command.into(), h.command.into()),
            (ns.command.into(), nh.command.into()),
            0,
        )));
    }
    // A location-less item's frame means nothing (PX4 keeps DO items in MAV_FRAME_MISSION).
    if !is_do(s.command) {
        let f = int_field(
            "frame",
            (s.frame.into(), h.frame.into()),
            (frame_class(ns.frame).into(), frame_class(nh.frame).into()),
            0,
        );
        if !f.equal {
            return Err(fail(f));
        }
    }
    let f = int_field(
        "autocontinue",
        (s.autocontinue.into(), h.autocontinue.into()),
        (ns.autocontinue.into(), nh.autocontinue.into()),
        0,
    );
    if !f.equal {
        return Err(fail(f));
    }
    let yaw_in_param4 = flavour == Flavour::Px4
        && matches!(
            s.command,
            cmd::NAV_WAYPOINT | cmd::NAV_TAKEOFF | cmd::NAV_LAND
        );
    let names = ["param1", "param2", "param3", "param4"];
    let sp = [s.param1, s.param2, s.param3, s.param4];
    let hp = [h.param1, h.param2, h.param3, h.param4];
    let nsp = [ns.param1, ns.param2, ns.param3, ns.param4];
    let nhp = [nh.param1, nh.param2, nh.param3, nh.param4];
    for (i, name) in names.iter().enumerate() {
        let (Some(&a), Some(&b), Some(&na), Some(&nb)) =
            (sp.get(i), hp.get(i), nsp.get(i), nhp.get(i))
        else {
            continue;
        };
        let equal = if yaw_in_param4 && i == 3 {
            close_yaw(na, nb)
        } else {
            close(na, nb)
        };
        if !equal {
            return Err(fail(float_field(name, (a, b), (na, nb), false)));
        }
    }
    // Positions: 1e-7 degree of rounding either way.
    for (name, a, b, na, nb) in [("x", s.x, h.x, ns.x, nh.x), ("y", s.y, h.y, ns.y, nh.y)] {
        let f = int_field(name, (a.into(), b.into()), (na.into(), nb.into()), 1);
        if !f.equal {
            return Err(fail(f));
        }
    }
    // Mission altitudes to the centimetre; ArduPilot keeps rally altitudes in whole metres.
    let z_step = if flavour == Flavour::ArduPilot && s.command == cmd::NAV_RALLY_POINT {
        1.0
    } else {
        0.01
    };
    let z_equal = close(ns.z, nh.z)
        || (ns.z.is_finite()
            && nh.z.is_finite()
            && (f64::from(ns.z) - f64::from(nh.z)).abs() <= z_step);
    if !z_equal {
        return Err(fail(float_field("z", (s.z, h.z), (ns.z, nh.z), false)));
    }
    Ok(())
}
#[cfg(test)]
mod tests {
    use super::*;

    fn item(seq: u16, command: u16, frame: u8) -> MissionItem {
        MissionItem {
            seq,
            frame,
            command,
            current: 0,
            autocontinue: 1,
            param1: 0.0,
            param2: 0.0,
            param3: 0.0,
            param4: 0.0,
            x: 473_977_420,
            y: 85_455_940,
            z: 10.0,
        }
    }

    fn mission() -> Vec<MissionItem> {
        let mut wp = item(1, cmd::NAV_WAYPOINT, 6);
        wp.param1 = 2.5;
        wp.param2 = 1.0;
        let mut loiter = item(2, cmd::NAV_LOITER_TIME, 6);
        loiter.param1 = 5.0;
        let mut servo = item(3, cmd::DO_SET_SERVO, 6);
        servo.param1 = 9.0;
        servo.param2 = 1900.0;
        servo.param3 = 7.0;
        vec![item(0, cmd::NAV_WAYPOINT, 0), wp, loiter, servo]
    }

    #[test]
    fn ardupilot_normalisations_are_not_mismatches() {
        let sent = mission();
        let mut held: Vec<MissionItem> = sent.iter().map(ardupilot_stores).collect();
        if let Some(home) = held.first_mut() {
            home.x += 12_345; // its own home
        }
        assert_eq!(
            compare(Flavour::ArduPilot, MissionType::Mission, &sent, &held),
            Ok(())
        );
        assert_eq!(
            held.get(1).map(|h| (h.frame, h.param1, h.param2)),
            Some((3, 2.0, 0.0))
        );
        assert_eq!(held.get(2).map(|h| h.param3), Some(1.0));
        assert_eq!(held.get(3).map(|h| (h.frame, h.x, h.z)), Some((0, 0, 0.0)));
    }

    #[test]
    fn a_kept_field_that_differs_names_seq_and_field() {
        let sent = mission();
        let mut held: Vec<MissionItem> = sent.iter().map(ardupilot_stores).collect();
        if let Some(s) = held.get_mut(3) {
            s.param2 = 1100.0;
        }
        let e = compare(Flavour::ArduPilot, MissionType::Mission, &sent, &held);
        let text = e.map_err(|e| e.to_string());
        assert_eq!(
            text,
            Err(
                "verify mission: item 3 (command 183) param2 is 1100 on the vehicle, 1900 was sent"
                    .into()
            )
        );
    }

    #[test]
    fn px4_keeps_fractional_hold_time_so_truncating_it_is_a_mismatch() {
        let sent = mission();
        let held: Vec<MissionItem> = sent.iter().map(ardupilot_stores).collect();
        let e = compare(Flavour::Px4, MissionType::Mission, &sent, &held);
        assert!(
            matches!(
                e,
                Err(Mismatch::Field {
                    seq: 1,
                    field: "param1",
                    ..
                })
            ),
            "{e:?}"
        );
    }

    #[test]
    fn ardupilot_fence_and_rally_frames_and_whole_metre_rally_altitude_are_not_mismatches() {
        let mut vertex = item(0, cmd::NAV_FENCE_POLYGON_VERTEX_INCLUSION, 3);
        vertex.param1 = 4.0;
        let mut held_vertex = vertex;
        held_vertex.frame = 0;
        held_vertex.z = 0.0;
        let mut rally = item(0, cmd::NAV_RALLY_POINT, 3);
        rally.z = 15.4;
        let mut held_rally = rally;
        held_rally.frame = 0;
        held_rally.z = 15.0;
        assert_eq!(
            compare(
                Flavour::ArduPilot,
                MissionType::Fence,
                &[vertex],
                &[held_vertex]
            ),
            Ok(())
        );
        assert_eq!(
            compare(
                Flavour::ArduPilot,
                MissionType::Rally,
                &[rally],
                &[held_rally]
            ),
            Ok(())
        );
        held_vertex.param1 = 5.0;
        assert!(compare(
            Flavour::ArduPilot,
            MissionType::Fence,
            &[vertex],
            &[held_vertex]
        )
        .is_err());
        held_rally.z = 25.0;
        assert!(compare(
            Flavour::ArduPilot,
            MissionType::Rally,
            &[rally],
            &[held_rally]
        )
        .is_err());
    }

    #[test]
    fn an_exact_echo_verifies_on_every_autopilot() {
        // The case: a loiter sent with param3 0 and held with param3 0
        // is not "1 was sent".
        let sent = mission();
        for flavour in [Flavour::ArduPilot, Flavour::Px4, Flavour::Generic] {
            assert_eq!(
                compare(flavour, MissionType::Mission, &sent, &sent),
                Ok(()),
                "{flavour:?}"
            );
        }
    }

    fn actuator(seq: u16, value: f32) -> MissionItem {
        MissionItem {
            seq,
            param1: value,
            param2: f32::NAN,
            param3: f32::NAN,
            param4: f32::NAN,
            x: INT_UNSET,
            y: INT_UNSET,
            ..MissionItem::new(frame::MISSION, cmd::DO_SET_ACTUATOR)
        }
    }

    /// PX4's read-back as measured on PX4 main (2026-03): relative frame as
    /// its `_INT` twin, loiter param4 NaN as 0, unset actuators 5/6 as INT32_MIN.
    #[test]
    fn px4_readback_of_a_real_vehicle_verifies() {
        let mut loiter = item(1, cmd::NAV_LOITER_TIME, frame::GLOBAL_RELATIVE_ALT);
        loiter.param1 = 2.0;
        loiter.param4 = f32::NAN;
        let mut wp = item(0, cmd::NAV_WAYPOINT, frame::GLOBAL_RELATIVE_ALT);
        wp.param4 = -90.0;
        let sent = vec![wp, loiter, actuator(2, 1.0), actuator(3, -1.0)];
        let mut held = sent.clone();
        if let [w, l, a, b] = held.as_mut_slice() {
            w.frame = frame::GLOBAL_RELATIVE_ALT_INT;
            w.param4 = 270.0;
            l.frame = frame::GLOBAL_RELATIVE_ALT_INT;
            l.param4 = 0.0;
            for a in [a, b] {
                a.x = i32::MIN;
                a.y = i32::MIN;
            }
        }
        assert_eq!(
            compare(Flavour::Px4, MissionType::Mission, &sent, &held),
            Ok(())
        );
        // The same read-back as PX4 normalises it.
        let norm: Vec<MissionItem> = sent.iter().map(px4_stores).collect();
        assert_eq!(
            compare(Flavour::Px4, MissionType::Mission, &sent, &norm),
            Ok(())
        );
        assert_eq!(norm.get(2).map(|a| (a.x, a.y)), Some((i32::MIN, i32::MIN)));
        // A pump switched the wrong way is a real difference.
        if let Some(a) = held.get_mut(2) {
            a.param1 = -1.0;
        }
        let e =
            compare(Flavour::Px4, MissionType::Mission, &sent, &held).map_err(|e| e.to_string());
        assert_eq!(
            e,
            Err(
                "verify mission: item 2 (command 187) param1 is -1 on the vehicle, 1 was sent"
                    .into()
            )
        );
    }

    #[test]
    fn px4_mission_xy_reads_back_like_px4() {
        assert_eq!(px4_mission_xy(INT_UNSET), i32::MIN);
        assert_eq!(px4_mission_xy(i32::MIN), i32::MIN);
        assert_eq!(px4_mission_xy(i32::MAX - 1), i32::MIN); // 2147483648.0 as a float
        assert_eq!(px4_mission_xy(1), 1);
        assert_eq!(px4_mission_xy(-1), -1);
        assert_eq!(px4_mission_xy(16_777_217), 16_777_216); // float precision
    }

    #[test]
    fn the_message_shows_both_forms_when_normalisation_changed_them() {
        let sent = mission();
        let mut held: Vec<MissionItem> = sent.iter().map(ardupilot_stores).collect();
        if let Some(w) = held.get_mut(1) {
            w.param1 = 3.0; // 2.5 was sent; ArduPilot keeps 2
        }
        let e = compare(Flavour::ArduPilot, MissionType::Mission, &sent, &held)
            .map_err(|e| e.to_string());
        assert_eq!(
            e,
            Err("verify mission: item 1 (command 16) param1 is 3 on the vehicle, 2.5 was sent (compared as ardupilot keeps them: 2 sent, 3 held)".into())
        );
    }

    #[test]
    fn extreme_positions_do_not_overflow() {
        let mut s = item(0, cmd::NAV_WAYPOINT, frame::GLOBAL_RELATIVE_ALT);
        s.x = i32::MAX;
        let mut h = s;
        h.x = i32::MIN;
        for flavour in [Flavour::Px4, Flavour::Generic, Flavour::ArduPilot] {
            let e = compare(flavour, MissionType::Fence, &[s], &[h]);
            assert!(
                matches!(e, Err(Mismatch::Field { field: "x", .. })),
                "{e:?}"
            );
        }
    }

    #[test]
    fn missing_items_are_a_count_mismatch() {
        let sent = mission();
        let held = sent
            .get(..2)
            .map(<[MissionItem]>::to_vec)
            .unwrap_or_default();
        assert!(matches!(
            compare(Flavour::ArduPilot, MissionType::Mission, &sent, &held),
            Err(Mismatch::Count {
                sent: 4,
                held: 2,
                ..
            })
        ));
    }

    #[test]
    fn moved_waypoint_is_caught_on_both_autopilots() {
        let sent = mission();
        for flavour in [Flavour::ArduPilot, Flavour::Px4] {
            let mut held = sent.clone();
            if let Some(w) = held.get_mut(1) {
                w.y += 100;
            }
            if flavour == Flavour::ArduPilot {
                held = held.iter().map(ardupilot_stores).collect();
            }
            let e = compare(flavour, MissionType::Mission, &sent, &held);
            assert!(
                matches!(
                    e,
                    Err(Mismatch::Field {
                        seq: 1,
                        field: "y",
                        ..
                    })
                ),
                "{flavour:?} {e:?}"
            );
        }
    }

    mod props {
        use super::super::*;
        use proptest::prelude::*;

        fn any_f32() -> impl Strategy<Value = f32> {
            prop_oneof![
                Just(f32::NAN),
                Just(f32::INFINITY),
                Just(f32::NEG_INFINITY),
                Just(0.0f32),
                Just(-0.0f32),
                -400.0f32..400.0f32,
                any::<u32>().prop_map(f32::from_bits),
            ]
        }

        fn any_i32() -> impl Strategy<Value = i32> {
            prop_oneof![Just(i32::MAX), Just(i32::MIN), Just(0), any::<i32>(),]
        }

        prop_compose! {
            fn any_item()(
                frame in prop_oneof![Just(0u8), Just(2), Just(3), Just(5), Just(6), any::<u8>()],
                command in prop_oneof![
                    Just(16u16), Just(19), Just(20), Just(21), Just(22), Just(178),
                    Just(183), Just(187), Just(5001), Just(5003), Just(5100), any::<u16>()
                ],
                current in any::<u8>(),
                autocontinue in any::<u8>(),
                p in proptest::array::uniform4(any_f32()),
                x in any_i32(),
                y in any_i32(),
                z in any_f32(),
            ) -> MissionItem {
                MissionItem {
                    seq: 1, frame, command, current, autocontinue,
                    param1: p[0], param2: p[1], param3: p[2], param4: p[3], x, y, z,
                }
            }
        }

        const FLAVOURS: [Flavour; 3] = [Flavour::ArduPilot, Flavour::Px4, Flavour::Generic];
        const TYPES: [MissionType; 3] =
            [MissionType::Mission, MissionType::Fence, MissionType::Rally];

        proptest! {
            #![proptest_config(ProptestConfig::with_cases(2000))]

            /// Any read-back, whatever a vehicle puts in its fields, gives an
            /// answer and never panics; an exact echo always verifies; the
            /// autopilot's own rewriting always verifies.
            #[test]
            fn any_readback_is_compared_without_panic(s in any_item(), h in any_item()) {
                for flavour in FLAVOURS {
                    for t in TYPES {
                        // seq 0 of an ArduPilot mission is its home: compare row 1
                        let home = MissionItem::new(0, 16);
                        let _ = compare(flavour, t, &[home, s], &[home, h]);
                        prop_assert_eq!(compare(flavour, t, &[home, s], &[home, s]), Ok(()));
                        prop_assert_eq!(compare(flavour, t, &[home, h], &[home, h]), Ok(()));
                        let n = normalise(flavour, &s);
                        prop_assert_eq!(compare(flavour, t, &[home, s], &[home, n]), Ok(()),
                            "{:?} {:?}", flavour, n);
                        if let Err(e) = compare(flavour, t, &[home, s], &[home, h]) {
                            prop_assert!(!e.to_string().is_empty());
                        }
                    }
                }
            }
        }
    }
}
