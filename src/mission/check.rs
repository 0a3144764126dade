//! Checks a mission before any file is written (pure).
//!
//! A tiny interpreter walks the mission items as an autopilot runs them: a
//! DO item takes effect when the NAV item before it completes, i.e. before
//! the next NAV item starts, so walking the list in order and applying each
//! DO item as it comes gives the pump state during every NAV item. It then
//! proves:
//! - every item position is inside the field and outside every grown
//!   obstacle, and no leg between consecutive positions crosses one (the
//!   path as flown, with pass-through waypoints rounded within the
//!   vehicle's waypoint radius, see [`World::flown_path_clear`]);
//! - the pump is off on every move (takeoff, landing, RTL, and every NAV
//!   item that goes somewhere else) and at the end;
//! - every spray point has exactly one dwell with the pump on (a NAV item
//!   that stays where the vehicle is), lasting at least its `hover_s`, and
//!   the pump is never on anywhere else.
//!
//! [`check_file`] runs the same walk on a mission file alone (`show`): the
//! pump's on/off values are inferred ([`PumpModel::infer`]) and positions are
//! checked against the file's fence when it has one.

use super::build::BuiltMission;
use super::error::MissionError;
use super::item::{cmd, frame, MissionItem, MissionSet};
use super::pump::{PumpEffect, PumpModel, INT_UNSET};
use crate::geodesy::LocalFrame;
use crate::geom;
use crate::plan::world::World;
use crate::scenario::model::{Geodetic, Obstacle, Problem, Pt, Shape};

/// Two positions closer than this (metres) are the same place.
const SAME_PLACE_M: f64 = 0.05;

fn fail(seq: usize, reason: impl Into<String>) -> MissionError {
    MissionError::Check {
        seq,
        reason: reason.into(),
    }
}

/// True for MAVLink NAV commands (they move the vehicle or hold it).
pub fn is_nav(command: u16) -> bool {
    (16..=95).contains(&command)
}

/// True for frames whose x/y are latitude/longitude × 1e7.
pub fn is_global_frame(f: u8) -> bool {
    matches!(
        f,
        frame::GLOBAL
            | frame::GLOBAL_RELATIVE_ALT
            | frame::GLOBAL_INT
            | frame::GLOBAL_RELATIVE_ALT_INT
            | 10
            | 11
    )
}

/// One stationary NAV item run with the pump on.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Dwell {
    pub seq: usize,
    pub at: Pt,
    /// Seconds the item holds (loiter time, or a waypoint's hold time).
    pub seconds: f64,
}

/// What the walk found.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Walk {
    /// Flown polylines between stops (a stop: home, a stationary NAV item).
    pub paths: Vec<(usize, Vec<Pt>)>,
    /// Every positioned item: (seq, position).
    pub positions: Vec<(usize, Pt)>,
    pub dwells: Vec<Dwell>,
}

fn close(a: Pt, b: Pt) -> bool {
    (a.x - b.x).hypot(a.y - b.y) <= SAME_PLACE_M
}

/// Walks `items` (row 0 = home at `home`), with `pos_of(seq)` giving each
/// item's position (`None`: no position: stays where it is, except RTL,
/// which goes home).
pub fn walk(
    items: &[MissionItem],
    pos: &[Option<Pt>],
    home: Pt,
    pump: &PumpModel,
) -> Result<Walk, MissionError> {
    let mut out = Walk::default();
    let mut here = home;
    let mut on = false;
    let mut path: Vec<Pt> = vec![home];
    let mut path_start = 0usize;
    out.positions.push((0, home));
    let last = items.len().saturating_sub(1);
    for (seq, it) in items.iter().enumerate().skip(1) {
        if !is_nav(it.command) {
            match pump.effect(it) {
                PumpEffect::None => {}
                PumpEffect::On => on = true,
                PumpEffect::Off => on = false,
                PumpEffect::Unknown => {
                    return Err(fail(
                        seq,
                        "pump command sets a value that is neither the pump's on nor its off value",
                    ))
                }
            }
            continue;
        }
        let target = match (it.command, pos.get(seq).copied().flatten()) {
            (cmd::NAV_RETURN_TO_LAUNCH, _) => home,
            (_, Some(p)) => p,
            (_, None) => here,
        };
        if let Some(p) = pos.get(seq).copied().flatten() {
            out.positions.push((seq, p));
        }
        let vertical = matches!(
            it.command,
            cmd::NAV_TAKEOFF | cmd::NAV_LAND | cmd::NAV_RETURN_TO_LAUNCH
        );
        let moves = !close(here, target);
        if on && (moves || vertical) {
            return Err(fail(
                seq,
                format!(
                    "the pump is on while the vehicle flies (command {})",
                    it.command
                ),
            ));
        }
        if moves {
            path.push(target);
            here = target;
        }
        let next_stays = items
            .iter()
            .enumerate()
            .skip(seq + 1)
            .find(|(_, n)| is_nav(n.command))
            .map(|(s, n)| {
                n.command != cmd::NAV_RETURN_TO_LAUNCH
                    && pos.get(s).copied().flatten().is_none_or(|p| close(p, here))
            })
            .unwrap_or(true);
        if !moves || vertical || next_stays {
            // a stop: the vehicle comes to rest here
            if path.len() > 1 {
                out.paths
                    .push((path_start, std::mem::replace(&mut path, vec![here])));
            }
            path = vec![here];
            path_start = seq;
        }
        if !moves && on {
            let seconds = match it.command {
                cmd::NAV_LOITER_TIME | cmd::NAV_WAYPOINT => f64::from(it.param1),
                _ => 0.0,
            };
            out.dwells.push(Dwell {
                seq,
                at: here,
                seconds,
            });
        }
    }
    if path.len() > 1 {
        out.paths.push((path_start, path));
    }
    if on {
        return Err(fail(last, "the pump is still on when the mission ends"));
    }
    Ok(out)
}

fn check_geometry(world: &World, w: &Walk, radius: f64) -> Result<(), MissionError> {
    for &(seq, p) in &w.positions {
        if !world.point_free(p) {
            return Err(fail(
                seq,
                format!(
                    "position ({:.2}, {:.2}) m is outside the field or inside a grown obstacle",
                    p.x, p.y
                ),
            ));
        }
    }
    for (start, path) in &w.paths {
        for (k, pair) in path.windows(2).enumerate() {
            if let [a, b] = pair {
                if !world.segment_clear(*a, *b) {
                    return Err(fail(
                        *start,
                        format!(
                            "segment {} of the path from here, ({:.2}, {:.2}) -> ({:.2}, {:.2}) m, leaves the field or crosses a grown obstacle",
                            k + 1,
                            a.x,
                            a.y,
                            b.x,
                            b.y
                        ),
                    ));
                }
            }
        }
        if !world.flown_path_clear(path, radius) {
            return Err(fail(
                *start,
                format!(
                    "the path flown from here, rounding waypoints within {radius} m, touches a grown obstacle or the field edge"
                ),
            ));
        }
    }
    Ok(())
}

/// Checks a built mission against its problem (see the module docs).
pub fn check_built(problem: &Problem, built: &BuiltMission) -> Result<(), MissionError> {
    if problem.area.is_some() {
        return super::area::check_area(problem, built, None);
    }
    let world = World::new(problem).map_err(|e| fail(0, e.to_string()))?;
    let model = PumpModel::Known(problem.vehicle.pump.clone());
    let items = &built.set.mission;
    if built.enu.len() != items.len() {
        return Err(fail(0, "positions do not match the items"));
    }
    let w = walk(items, &built.enu, problem.home, &model)?;
    check_geometry(&world, &w, problem.vehicle.waypoint_radius)?;
    for sp in &problem.spray_points {
        let here: Vec<&Dwell> = w.dwells.iter().filter(|d| close(d.at, sp.at)).collect();
        match here.as_slice() {
            [d] => {
                if d.seconds + 1e-6 < sp.hover_s {
                    return Err(fail(
                        d.seq,
                        format!(
                            "spray point {} gets {} s of spray, not {} s",
                            sp.id, d.seconds, sp.hover_s
                        ),
                    ));
                }
            }
            [] => {
                return Err(fail(
                    items.len().saturating_sub(1),
                    format!("spray point {} has no dwell with the pump on", sp.id),
                ))
            }
            [_, second, ..] => {
                return Err(fail(
                    second.seq,
                    format!("spray point {} has a second dwell with the pump on", sp.id),
                ))
            }
        }
    }
    if let Some(d) = w
        .dwells
        .iter()
        .find(|d| !problem.spray_points.iter().any(|sp| close(d.at, sp.at)))
    {
        return Err(fail(
            d.seq,
            format!(
                "the pump is on at ({:.2}, {:.2}) m, which is no spray point",
                d.at.x, d.at.y
            ),
        ));
    }
    Ok(())
}

fn e7_pt(frame: &LocalFrame, x: i32, y: i32) -> Pt {
    frame.latlon_to_pt(f64::from(x) / 1e7, f64::from(y) / 1e7)
}

/// The ENU position of a positioned NAV item of a mission file, in `frame`.
/// Items with x = y = 0 ("here", as ArduPilot reads a takeoff or land) or
/// unset have none.
fn file_position(frame: &LocalFrame, it: &MissionItem) -> Option<Pt> {
    if !is_nav(it.command) || !is_global_frame(it.frame) {
        return None;
    }
    if (it.x == 0 && it.y == 0) || it.x == INT_UNSET || it.y == INT_UNSET {
        return None;
    }
    Some(e7_pt(frame, it.x, it.y))
}

/// Checks a mission file alone (no problem): the pump walk with inferred
/// on/off values, and, when the set has a fence, that every position is
/// inside its first inclusion polygon and outside its exclusion polygons and
/// circles, and no leg crosses them.
pub fn check_file(set: &MissionSet) -> Result<(), MissionError> {
    let items = &set.mission;
    let Some(home_item) = items.first() else {
        return Err(fail(0, "the mission has no items (row 0 must be home)"));
    };
    if !is_global_frame(home_item.frame) || home_item.x == INT_UNSET || home_item.y == INT_UNSET {
        return Err(fail(0, "row 0 (home) has no latitude/longitude"));
    }
    let frame = LocalFrame::new(Geodetic {
        lat: f64::from(home_item.x) / 1e7,
        lon: f64::from(home_item.y) / 1e7,
        alt: 0.0,
    });
    let home = Pt { x: 0.0, y: 0.0 };
    let mut pos: Vec<Option<Pt>> = items.iter().map(|it| file_position(&frame, it)).collect();
    if let Some(p0) = pos.first_mut() {
        *p0 = Some(home);
    }
    let model = PumpModel::infer(items);
    let w = walk(items, &pos, home, &model)?;
    if set.fence.is_empty() {
        return Ok(());
    }
    let (field, obstacles) = fence_shapes(&frame, &set.fence)?;
    let field = match field {
        Some(f) => f,
        None => bounding_square(&w),
    };
    let world = World::build(&field, &obstacles, 0.0, 0.0, 0.0);
    if !world.point_free(home) {
        return Err(fail(0, home_outside_fence(home_item, &field)));
    }
    check_geometry(&world, &w, 0.0)
}

/// Why row 0 is not inside the fence, in the operator's terms: a mission
/// read back from a vehicle carries the vehicle's own home.
fn home_outside_fence(home_item: &MissionItem, field: &[Pt]) -> String {
    let (lat, lon) = (f64::from(home_item.x) / 1e7, f64::from(home_item.y) / 1e7);
    let home = Pt { x: 0.0, y: 0.0 };
    let place = if geom::point_in_ring(home, field) {
        "is inside an exclusion zone of the fence".to_string()
    } else {
        let d = geom::dist_to_ring(home, field);
        let d = if d >= 1000.0 {
            format!("{:.1} km", d / 1000.0)
        } else {
            format!("{d:.1} m")
        };
        format!("lies {d} outside the fence's inclusion polygon")
    };
    format!(
        "home ({lat:.7}, {lon:.7}) {place}; a mission downloaded from a vehicle carries the vehicle's own home (where it armed or got its first fix): arm it inside the field"
    )
}

fn bounding_square(w: &Walk) -> Vec<Pt> {
    let r = w
        .positions
        .iter()
        .map(|(_, p)| p.x.abs().max(p.y.abs()))
        .fold(0.0f64, f64::max)
        + 1000.0;
    vec![
        Pt { x: -r, y: -r },
        Pt { x: r, y: -r },
        Pt { x: r, y: r },
        Pt { x: -r, y: r },
    ]
}

type FenceShapes = (Option<Vec<Pt>>, Vec<Obstacle>);

/// The first inclusion polygon and every exclusion (as infinitely high
/// obstacles) of a fence item list.
pub fn fence_shapes(
    frame: &LocalFrame,
    fence: &[MissionItem],
) -> Result<FenceShapes, MissionError> {
    let mut field: Option<Vec<Pt>> = None;
    let mut obstacles = Vec::new();
    let mut i = 0usize;
    while let Some(it) = fence.get(i) {
        match it.command {
            cmd::NAV_FENCE_POLYGON_VERTEX_INCLUSION | cmd::NAV_FENCE_POLYGON_VERTEX_EXCLUSION => {
                let n = it.param1;
                if !(n.is_finite() && n >= 3.0 && n.fract() == 0.0) {
                    return Err(fail(
                        i,
                        format!(
                            "fence polygon vertex count {n} is not a whole number of at least 3"
                        ),
                    ));
                }
                let n = n as usize;
                let verts = fence.get(i..i.saturating_add(n)).ok_or_else(|| {
                    fail(
                        i,
                        format!(
                            "fence polygon of {n} vertices has only {} items",
                            fence.len() - i
                        ),
                    )
                })?;
                if let Some((k, _)) = verts
                    .iter()
                    .enumerate()
                    .find(|(_, v)| v.command != it.command || v.param1 != it.param1)
                {
                    return Err(fail(
                        i + k,
                        "fence polygon vertex does not match the polygon's first vertex",
                    ));
                }
                let ring: Vec<Pt> = verts.iter().map(|v| e7_pt(frame, v.x, v.y)).collect();
                if it.command == cmd::NAV_FENCE_POLYGON_VERTEX_INCLUSION {
                    if field.is_none() {
                        field = Some(ring);
                    }
                } else {
                    obstacles.push(Obstacle {
                        id: format!("fence item {i}"),
                        shape: Shape::Polygon(ring),
                        height: f64::INFINITY,
                    });
                }
                i += n;
            }
            cmd::NAV_FENCE_CIRCLE_EXCLUSION => {
                obstacles.push(Obstacle {
                    id: format!("fence item {i}"),
                    shape: Shape::Circle {
                        center: e7_pt(frame, it.x, it.y),
                        radius: f64::from(it.param1),
                    },
                    height: f64::INFINITY,
                });
                i += 1;
            }
            _ => i += 1,
        }
    }
    Ok((field, obstacles))
}
