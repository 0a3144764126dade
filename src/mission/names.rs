//! Human names of MAVLink commands and frames (for `show`'s table), taken
//! from the `mavlink` crate's generated `ardupilotmega` dialect, which
//! includes `common`: every `MAV_CMD` and `MAV_FRAME` of both dialects has
//! its name, nothing is kept by hand here.

use mavlink::dialects::ardupilotmega::{MavCmd, MavFrame};
use num_traits::FromPrimitive;

/// The variant's name (`MAV_CMD_NAV_WAYPOINT`) without `prefix`.
fn short(debug: String, prefix: &str) -> String {
    match debug.strip_prefix(prefix) {
        Some(s) => s.to_string(),
        None => debug,
    }
}

/// The `MAV_CMD` name without the prefix, e.g. `NAV_WAYPOINT`; `None` for a
/// number neither dialect defines.
pub fn command_name(command: u16) -> Option<String> {
    MavCmd::from_u16(command).map(|c| short(format!("{c:?}"), "MAV_CMD_"))
}

/// The `MAV_FRAME` name without the prefix, e.g. `GLOBAL_RELATIVE_ALT`.
pub fn frame_name(f: u8) -> Option<String> {
    MavFrame::from_u8(f).map(|x| short(format!("{x:?}"), "MAV_FRAME_"))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_command_the_builder_emits_keeps_its_short_name() {
        for (c, name) in [
            (16, "NAV_WAYPOINT"),
            (19, "NAV_LOITER_TIME"),
            (20, "NAV_RETURN_TO_LAUNCH"),
            (21, "NAV_LAND"),
            (22, "NAV_TAKEOFF"),
            (178, "DO_CHANGE_SPEED"),
            (181, "DO_SET_RELAY"),
            (183, "DO_SET_SERVO"),
            (187, "DO_SET_ACTUATOR"),
            (216, "DO_SPRAYER"),
            (5001, "NAV_FENCE_POLYGON_VERTEX_INCLUSION"),
            (5002, "NAV_FENCE_POLYGON_VERTEX_EXCLUSION"),
            (5003, "NAV_FENCE_CIRCLE_INCLUSION"),
            (5004, "NAV_FENCE_CIRCLE_EXCLUSION"),
            (5100, "NAV_RALLY_POINT"),
        ] {
            assert_eq!(command_name(c).as_deref(), Some(name), "{c}");
        }
    }

    #[test]
    fn commands_other_tools_write_are_named_from_the_dialects() {
        // common and ardupilotmega commands seen in real mission files
        for (c, name) in [
            (189, "DO_LAND_START"),
            (31, "NAV_LOITER_TO_ALT"),
            (84, "NAV_VTOL_TAKEOFF"),
            (211, "DO_GRIPPER"),
            (115, "CONDITION_YAW"),
            (93, "NAV_DELAY"),
            (177, "DO_JUMP"),
            (206, "DO_SET_CAM_TRIGG_DIST"),
            (42600, "DO_WINCH"),
            (218, "DO_AUX_FUNCTION"),
        ] {
            assert_eq!(command_name(c).as_deref(), Some(name), "{c}");
        }
        assert_eq!(command_name(4242), None);
        assert_eq!(command_name(0), None);
    }

    #[test]
    fn frames_are_named_from_the_dialect() {
        assert_eq!(frame_name(0).as_deref(), Some("GLOBAL"));
        assert_eq!(frame_name(2).as_deref(), Some("MISSION"));
        assert_eq!(frame_name(3).as_deref(), Some("GLOBAL_RELATIVE_ALT"));
        assert_eq!(frame_name(8).as_deref(), Some("BODY_NED"));
        assert_eq!(frame_name(11).as_deref(), Some("GLOBAL_TERRAIN_ALT_INT"));
        assert_eq!(frame_name(21).as_deref(), Some("LOCAL_FLU"));
        assert_eq!(frame_name(200), None);
    }
}
