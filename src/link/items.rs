//! Between a mission file's rows and what goes on the wire (pure).
//!
//! A mission file's row 0 is home. ArduPilot takes row 0 (and keeps its own
//! home there); PX4 keeps no home item, so row 0 is left out on upload and put
//! back on download.

use super::engine::Flavour;
use crate::mission::pump::INT_UNSET;
use crate::mission::{cmd, frame, MissionItem, MissionType};

/// The items to upload for one type, seq renumbered from 0.
pub fn to_wire(
    flavour: Flavour,
    mission_type: MissionType,
    file: &[MissionItem],
) -> Vec<MissionItem> {
    let skip = usize::from(flavour == Flavour::Px4 && mission_type == MissionType::Mission);
    file.iter()
        .skip(skip)
        .enumerate()
        .map(|(i, it)| MissionItem {
            seq: u16::try_from(i).unwrap_or(u16::MAX),
            ..*it
        })
        .collect()
}

/// The rows of a file for what a vehicle holds: for a PX4 mission, `home`
/// (the file's, when known) is put back at row 0, else a home row at the
/// first located item with altitude 0 (no rows when it holds nothing). PX4 reads a NaN x/y of a
/// `MAV_FRAME_MISSION` item (an actuator left unchanged) back as
/// `INT32_MIN`: the file gets NaN there again ([`INT_UNSET`]), so uploading
/// it again does not drive actuators 5 and 6 to their minimum.
pub fn from_vehicle(
    flavour: Flavour,
    mission_type: MissionType,
    held: &[MissionItem],
    home: Option<&MissionItem>,
) -> Vec<MissionItem> {
    let mut rows = Vec::with_capacity(held.len() + 1);
    // An empty PX4 mission gives no rows: nothing tells where home is.
    if flavour == Flavour::Px4
        && mission_type == MissionType::Mission
        && (home.is_some() || !held.is_empty())
    {
        let home = home.copied().unwrap_or_else(|| {
            let at = held.iter().find(|h| h.x != 0 || h.y != 0);
            MissionItem {
                x: at.map_or(0, |h| h.x),
                y: at.map_or(0, |h| h.y),
                ..MissionItem::new(frame::GLOBAL, cmd::NAV_WAYPOINT)
            }
        });
        rows.push(home);
    }
    rows.extend_from_slice(held);
    if flavour == Flavour::Px4 {
        for r in rows.iter_mut().filter(|r| r.frame == frame::MISSION) {
            for v in [&mut r.x, &mut r.y] {
                if *v == i32::MIN {
                    *v = INT_UNSET;
                }
            }
        }
    }
    for (i, r) in rows.iter_mut().enumerate() {
        r.seq = u16::try_from(i).unwrap_or(u16::MAX);
    }
    rows
}

#[cfg(test)]
mod tests {
    use super::*;

    fn wp(seq: u16, x: i32) -> MissionItem {
        MissionItem {
            seq,
            x,
            y: 1,
            z: 10.0,
            ..MissionItem::new(3, 16)
        }
    }

    #[test]
    fn px4_upload_leaves_out_home_and_download_puts_it_back() {
        let file = vec![wp(0, 100), wp(1, 200), wp(2, 300)];
        let wire = to_wire(Flavour::Px4, MissionType::Mission, &file);
        assert_eq!(
            wire.iter().map(|w| (w.seq, w.x)).collect::<Vec<_>>(),
            vec![(0, 200), (1, 300)]
        );
        let back = from_vehicle(Flavour::Px4, MissionType::Mission, &wire, file.first());
        assert_eq!(back, file);
    }

    #[test]
    fn px4_int32_min_actuators_come_back_as_unset() {
        let act = MissionItem {
            x: i32::MIN,
            y: 1,
            ..MissionItem::new(frame::MISSION, cmd::DO_SET_ACTUATOR)
        };
        let rows = from_vehicle(Flavour::Px4, MissionType::Mission, &[act], None);
        assert_eq!(rows.get(1).map(|r| (r.x, r.y)), Some((INT_UNSET, 1)));
        let rows = from_vehicle(Flavour::ArduPilot, MissionType::Mission, &[act], None);
        assert_eq!(rows.first().map(|r| r.x), Some(i32::MIN));
    }

    #[test]
    fn ardupilot_and_fences_go_as_they_are() {
        let file = vec![wp(0, 100), wp(1, 200)];
        assert_eq!(
            to_wire(Flavour::ArduPilot, MissionType::Mission, &file),
            file
        );
        assert_eq!(to_wire(Flavour::Px4, MissionType::Fence, &file), file);
        assert_eq!(
            from_vehicle(Flavour::ArduPilot, MissionType::Mission, &file, None),
            file
        );
    }
}
