//! Conversions between the plain mission model and `mavlink` messages (pure).

#![allow(deprecated)] // the legacy MISSION_REQUEST and MISSION_ITEM are answered on purpose

use super::engine::Flavour;
use crate::mission::pump::INT_UNSET;
use crate::mission::{cmd, frame, MissionItem, MissionType};
use mavlink::dialects::ardupilotmega::{
    MavCmd, MavFrame, MavMessage, MavMissionResult, MavMissionType, MISSION_ITEM_DATA,
    MISSION_ITEM_INT_DATA,
};
use num_traits::FromPrimitive;

/// The `mavlink` enum for a mission type.
pub fn mav_type(t: MissionType) -> MavMissionType {
    match t {
        MissionType::Mission => MavMissionType::MAV_MISSION_TYPE_MISSION,
        MissionType::Fence => MavMissionType::MAV_MISSION_TYPE_FENCE,
        MissionType::Rally => MavMissionType::MAV_MISSION_TYPE_RALLY,
    }
}

/// The name of a mission type as the user reads it.
pub fn type_name(t: MissionType) -> &'static str {
    match t {
        MissionType::Mission => "mission",
        MissionType::Fence => "fence",
        MissionType::Rally => "rally",
    }
}

/// A `MISSION_ITEM_INT` for `item`, addressed to `target`; `None` when the
/// command or frame is not in the ardupilotmega dialect (which holds the common one).
pub fn item_to_wire(
    item: &MissionItem,
    seq: u16,
    mission_type: MissionType,
    target: (u8, u8),
) -> Option<MISSION_ITEM_INT_DATA> {
    Some(MISSION_ITEM_INT_DATA {
        param1: item.param1,
        param2: item.param2,
        param3: item.param3,
        param4: item.param4,
        x: item.x,
        y: item.y,
        z: item.z,
        seq,
        command: MavCmd::from_u16(item.command)?,
        target_system: target.0,
        target_component: target.1,
        frame: MavFrame::from_u8(item.frame)?,
        current: item.current,
        autocontinue: item.autocontinue,
        mission_type: mav_type(mission_type),
    })
}

/// One mission item as it goes on the wire: `MISSION_ITEM_INT`, or the float
/// `MISSION_ITEM` where only a float can say what the item means.
#[derive(Clone, Debug, PartialEq)]
pub enum WireItem {
    Int(MISSION_ITEM_INT_DATA),
    Float(MISSION_ITEM_DATA),
}

impl WireItem {
    /// The message that carries it.
    pub fn message(&self) -> MavMessage {
        match self {
            WireItem::Int(d) => MavMessage::MISSION_ITEM_INT(d.clone()),
            WireItem::Float(d) => MavMessage::MISSION_ITEM(d.clone()),
        }
    }

    pub fn command(&self) -> u16 {
        match self {
            WireItem::Int(d) => d.command as u32 as u16,
            WireItem::Float(d) => d.command as u32 as u16,
        }
    }

    /// The plain item it carries.
    pub fn item(&self) -> MissionItem {
        match self {
            WireItem::Int(d) => item_from_wire(d),
            WireItem::Float(d) => item_from_legacy(d),
        }
    }
}

/// Whether `flavour` must get `item` as a float `MISSION_ITEM`: PX4 keeps x/y
/// of a `MAV_FRAME_MISSION` item in a float, and only a float message can
/// carry NaN ("leave unchanged") there. Through `MISSION_ITEM_INT` the
/// "unset" `INT32_MAX` is stored as 2.1e9 and would drive actuators 5 and 6 of
/// a `DO_SET_ACTUATOR` to their maximum. PX4 accepts a `MISSION_ITEM` in reply
/// to its `MISSION_REQUEST_INT`.
pub fn needs_float_item(flavour: Flavour, item: &MissionItem) -> bool {
    flavour == Flavour::Px4
        && (item.command == cmd::DO_SET_ACTUATOR
            || (item.frame == frame::MISSION && (item.x == INT_UNSET || item.y == INT_UNSET)))
}

/// A float `MISSION_ITEM` for a non-position item (`MAV_FRAME_MISSION`):
/// x/y as plain numbers, [`INT_UNSET`] as NaN. `None` when the command or
/// frame is not in the dialect.
pub fn float_item_to_wire(
    item: &MissionItem,
    seq: u16,
    mission_type: MissionType,
    target: (u8, u8),
) -> Option<MISSION_ITEM_DATA> {
    let plain = |v: i32| if v == INT_UNSET { f32::NAN } else { v as f32 };
    Some(MISSION_ITEM_DATA {
        param1: item.param1,
        param2: item.param2,
        param3: item.param3,
        param4: item.param4,
        x: plain(item.x),
        y: plain(item.y),
        z: item.z,
        seq,
        command: MavCmd::from_u16(item.command)?,
        target_system: target.0,
        target_component: target.1,
        frame: MavFrame::from_u8(item.frame)?,
        current: item.current,
        autocontinue: item.autocontinue,
        mission_type: mav_type(mission_type),
    })
}

/// The wire form of `item` for `flavour` (see [`needs_float_item`]).
pub fn wire_item(
    flavour: Flavour,
    item: &MissionItem,
    seq: u16,
    mission_type: MissionType,
    target: (u8, u8),
) -> Option<WireItem> {
    if needs_float_item(flavour, item) {
        float_item_to_wire(item, seq, mission_type, target).map(WireItem::Float)
    } else {
        item_to_wire(item, seq, mission_type, target).map(WireItem::Int)
    }
}

/// The plain item a `MISSION_ITEM_INT` carries.
pub fn item_from_wire(d: &MISSION_ITEM_INT_DATA) -> MissionItem {
    MissionItem {
        seq: d.seq,
        frame: d.frame as u8,
        command: d.command as u32 as u16,
        current: d.current,
        autocontinue: d.autocontinue,
        param1: d.param1,
        param2: d.param2,
        param3: d.param3,
        param4: d.param4,
        x: d.x,
        y: d.y,
        z: d.z,
    }
}

/// The plain item a legacy float `MISSION_ITEM` carries (global frames
/// scaled by 1e7; a NaN x/y of a non-position item, e.g. an unset actuator,
/// becomes [`INT_UNSET`] as `MISSION_ITEM_INT` spells it, not 0).
pub fn item_from_legacy(d: &MISSION_ITEM_DATA) -> MissionItem {
    let global = matches!(d.frame as u8, 0 | 3 | 5 | 6 | 10 | 11);
    let scale = |v: f32| -> i32 {
        if v.is_nan() {
            INT_UNSET
        } else if global {
            (f64::from(v) * 1e7).round() as i32
        } else {
            v as i32
        }
    };
    MissionItem {
        seq: d.seq,
        frame: d.frame as u8,
        command: d.command as u32 as u16,
        current: d.current,
        autocontinue: d.autocontinue,
        param1: d.param1,
        param2: d.param2,
        param3: d.param3,
        param4: d.param4,
        x: scale(d.x),
        y: scale(d.y),
        z: d.z,
    }
}

/// `MAV_MISSION_RESULT` in words, e.g. "MAV_MISSION_NO_SPACE (no space left for the items)".
/// The words for a vehicle that stayed busy with another transfer.
pub fn busy_words(r: MavMissionResult) -> &'static str {
    match r {
        MavMissionResult::MAV_MISSION_DENIED => {
            "MAV_MISSION_DENIED (vehicle busy with another transfer)"
        }
        _ => "MAV_MISSION_ERROR (vehicle busy with another transfer)",
    }
}

pub fn result_words(r: MavMissionResult) -> &'static str {
    use MavMissionResult::*;
    match r {
        MAV_MISSION_ACCEPTED => "MAV_MISSION_ACCEPTED (accepted)",
        MAV_MISSION_ERROR => "MAV_MISSION_ERROR (generic error)",
        MAV_MISSION_UNSUPPORTED_FRAME => {
            "MAV_MISSION_UNSUPPORTED_FRAME (coordinate frame not supported)"
        }
        MAV_MISSION_UNSUPPORTED => "MAV_MISSION_UNSUPPORTED (command not supported)",
        MAV_MISSION_NO_SPACE => "MAV_MISSION_NO_SPACE (more items than the vehicle can store)",
        MAV_MISSION_INVALID => "MAV_MISSION_INVALID (a parameter is invalid)",
        MAV_MISSION_INVALID_PARAM1 => "MAV_MISSION_INVALID_PARAM1 (param1 invalid)",
        MAV_MISSION_INVALID_PARAM2 => "MAV_MISSION_INVALID_PARAM2 (param2 invalid)",
        MAV_MISSION_INVALID_PARAM3 => "MAV_MISSION_INVALID_PARAM3 (param3 invalid)",
        MAV_MISSION_INVALID_PARAM4 => "MAV_MISSION_INVALID_PARAM4 (param4 invalid)",
        MAV_MISSION_INVALID_PARAM5_X => "MAV_MISSION_INVALID_PARAM5_X (x / latitude invalid)",
        MAV_MISSION_INVALID_PARAM6_Y => "MAV_MISSION_INVALID_PARAM6_Y (y / longitude invalid)",
        MAV_MISSION_INVALID_PARAM7 => "MAV_MISSION_INVALID_PARAM7 (z / altitude invalid)",
        MAV_MISSION_INVALID_SEQUENCE => "MAV_MISSION_INVALID_SEQUENCE (item out of sequence)",
        MAV_MISSION_DENIED => "MAV_MISSION_DENIED (not accepting mission commands)",
        MAV_MISSION_OPERATION_CANCELLED => "MAV_MISSION_OPERATION_CANCELLED (operation cancelled)",
    }
}

/// One MAVLink frame taken from bytes.
#[derive(Clone, Debug, PartialEq)]
pub struct Frame {
    pub system: u8,
    pub component: u8,
    pub v1: bool,
    pub msg: mavlink::dialects::ardupilotmega::MavMessage,
}

/// Parses the frame at the start of `bytes`: `Some((frame, length))`, or
/// `None` when the bytes are not a whole frame of a known message. The
/// checksum is not checked (the transport already did, or the bytes are ours).
pub fn parse_frame(bytes: &[u8]) -> Option<(Frame, usize)> {
    use mavlink::{MavlinkVersion, Message};
    let (&stx, rest) = bytes.split_first()?;
    let len = usize::from(*rest.first()?);
    let (v1, total, head) = match stx {
        0xFE => (true, len + 8, 6),
        0xFD => {
            let sig = if rest.get(1)? & 1 == 1 { 13 } else { 0 };
            (false, len + 12 + sig, 10)
        }
        _ => return None,
    };
    let frame = bytes.get(..total)?;
    let (system, component, id) = if v1 {
        (*frame.get(3)?, *frame.get(4)?, u32::from(*frame.get(5)?))
    } else {
        let id = u32::from_le_bytes([*frame.get(7)?, *frame.get(8)?, *frame.get(9)?, 0]);
        (*frame.get(5)?, *frame.get(6)?, id)
    };
    let payload = frame.get(head..head + len)?;
    let version = if v1 {
        MavlinkVersion::V1
    } else {
        MavlinkVersion::V2
    };
    let msg = mavlink::dialects::ardupilotmega::MavMessage::parse(version, id, payload).ok()?;
    Some((
        Frame {
            system,
            component,
            v1,
            msg,
        },
        total,
    ))
}

/// The bytes of one frame carrying `msg` from `from`.
pub fn frame_bytes(
    msg: &mavlink::dialects::ardupilotmega::MavMessage,
    from: (u8, u8),
    sequence: u8,
    v1: bool,
) -> Vec<u8> {
    let header = mavlink::MavHeader {
        system_id: u32::from(from.0),
        component_id: from.1,
        sequence,
    };
    if v1 {
        let mut r = mavlink::MAVLinkV1MessageRaw::new();
        r.serialize_message(header, msg);
        r.raw_bytes().to_vec()
    } else {
        let mut r = mavlink::MAVLinkV2MessageRaw::new();
        r.serialize_message(header, msg);
        r.raw_bytes().to_vec()
    }
}

#[cfg(test)]
mod tests {
    #[test]
    fn a_legacy_item_with_nan_actuators_reads_as_unset_not_zero() {
        use mavlink::dialects::ardupilotmega::{
            MavCmd, MavFrame, MavMissionType, MISSION_ITEM_DATA,
        };
        let d = MISSION_ITEM_DATA {
            param1: 1.0,
            param2: f32::NAN,
            param3: f32::NAN,
            param4: f32::NAN,
            x: f32::NAN,
            y: 0.0,
            z: 0.0,
            seq: 5,
            command: MavCmd::MAV_CMD_DO_SET_ACTUATOR,
            target_system: 255,
            target_component: 190,
            frame: MavFrame::MAV_FRAME_MISSION,
            current: 0,
            autocontinue: 1,
            mission_type: MavMissionType::MAV_MISSION_TYPE_MISSION,
        };
        let it = super::item_from_legacy(&d);
        assert_eq!((it.x, it.y), (super::INT_UNSET, 0));
        assert_eq!(it.command, 187);
    }

    #[test]
    fn frames_round_trip_in_both_versions() {
        use mavlink::dialects::ardupilotmega::{MavMessage, MISSION_REQUEST_INT_DATA};
        let msg = MavMessage::MISSION_REQUEST_INT(MISSION_REQUEST_INT_DATA {
            seq: 7,
            target_system: 255,
            target_component: 190,
            mission_type:
                mavlink::dialects::ardupilotmega::MavMissionType::MAV_MISSION_TYPE_MISSION,
        });
        for v1 in [false, true] {
            let mut bytes = frame_bytes(&msg, (1, 1), 3, v1);
            let n = bytes.len();
            bytes.extend_from_slice(&[0xFD, 0x09]);
            let got = parse_frame(&bytes);
            assert_eq!(
                got.map(|(f, len)| (f.system, f.v1, f.msg, len)),
                Some((1, v1, msg.clone(), n))
            );
        }
        assert_eq!(parse_frame(&[0xFD, 0x20, 0, 0]), None);
        assert_eq!(parse_frame(&[0x00, 1, 2]), None);
    }

    use super::*;

    #[test]
    fn px4_actuator_items_go_as_float_with_nan_and_the_rest_as_int() {
        let act = MissionItem {
            param1: 1.0,
            param2: f32::NAN,
            param3: f32::NAN,
            param4: f32::NAN,
            x: INT_UNSET,
            y: -1,
            ..MissionItem::new(frame::MISSION, cmd::DO_SET_ACTUATOR)
        };
        let w = wire_item(Flavour::Px4, &act, 4, MissionType::Mission, (1, 1));
        let Some(WireItem::Float(d)) = &w else {
            panic!("not a float item: {w:?}");
        };
        assert!(d.x.is_nan());
        assert_eq!((d.y, d.seq, d.param1), (-1.0, 4, 1.0));
        // NaN != NaN: compare the printed items
        assert_eq!(
            format!("{:?}", w.as_ref().map(WireItem::item)),
            format!("{:?}", Some(MissionItem { seq: 4, ..act }))
        );
        for flavour in [Flavour::ArduPilot, Flavour::Generic] {
            assert!(matches!(
                wire_item(flavour, &act, 4, MissionType::Mission, (1, 1)),
                Some(WireItem::Int(_))
            ));
        }
        let speed = MissionItem {
            param2: 5.0,
            ..MissionItem::new(frame::MISSION, cmd::DO_CHANGE_SPEED)
        };
        assert!(matches!(
            wire_item(Flavour::Px4, &speed, 1, MissionType::Mission, (1, 1)),
            Some(WireItem::Int(_))
        ));
        // Any MAV_FRAME_MISSION item whose x/y must be NaN goes as a float.
        let jump = MissionItem {
            x: INT_UNSET,
            ..MissionItem::new(frame::MISSION, 177)
        };
        assert!(needs_float_item(Flavour::Px4, &jump));
    }

    #[test]
    fn item_survives_the_wire() {
        let item = MissionItem {
            seq: 3,
            frame: 6,
            command: 16,
            current: 0,
            autocontinue: 1,
            param1: 2.0,
            param2: 0.5,
            param3: 0.0,
            param4: f32::NAN,
            x: 473_977_420,
            y: 85_455_940,
            z: 12.5,
        };
        let w = item_to_wire(&item, 3, MissionType::Mission, (1, 1));
        let back = w.as_ref().map(item_from_wire);
        let back = back.map(|b| (b.seq, b.frame, b.command, b.x, b.y, b.z, b.param4.is_nan()));
        assert_eq!(back, Some((3, 6, 16, 473_977_420, 85_455_940, 12.5, true)));
    }

    #[test]
    fn unknown_command_is_refused() {
        let item = MissionItem {
            seq: 0,
            frame: 0,
            command: 65_000,
            current: 0,
            autocontinue: 1,
            param1: 0.0,
            param2: 0.0,
            param3: 0.0,
            param4: 0.0,
            x: 0,
            y: 0,
            z: 0.0,
        };
        assert!(item_to_wire(&item, 0, MissionType::Mission, (1, 1)).is_none());
    }
}
