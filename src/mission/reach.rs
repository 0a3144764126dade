//! Which waypoints the firmware counts reached, as modelled (pure).
//!
//! # PX4 (multicopter navigator, `MissionBlock::is_mission_item_reached_or_completed`)
//! A position item is reached only once the vehicle is within its
//! horizontal acceptance radius: param2 when above 0, else `NAV_ACC_RAD`
//! (2 m on a multicopter, `rc.mc_defaults`). There is no "passed the point"
//! rule on a multicopter: a waypoint flown by outside its radius is never
//! reached and the mission stops there (the vehicle creeps on the way it
//! was going: the SIH record `px4-sih-area-lfield-stall`).
//!
//! The flight, as modelled here and in the mock's PX4 personality
//! (`sitl_tests/mock_flight.py`, the same rules and constants):
//! - the trajectory setpoint heads for the current waypoint; its speed is
//!   at most the leg's speed and at most what lets it brake at
//!   `MPC_ACC_HOR` to the waypoint's exit speed; it changes by at most
//!   `MPC_ACC_HOR` per second, and the braking for a waypoint only starts
//!   when that waypoint becomes current (the navigator hands the
//!   controller one target at a time);
//! - the exit speed: 0 where the vehicle stops (a hold time, or no waypoint
//!   after it); else PX4's corner speed `sqrt(a r tan(alpha / 2))` (alpha the
//!   angle at the waypoint between the way in and the way out, `r` its
//!   acceptance radius), at most the next leg's speed and what lets it stop
//!   at the next waypoint;
//! - the vehicle flies beside the setpoint's line by [`PX4_TRACK_S`] s ×
//!   its recent ground speed (a low-pass over [`PX4_TRACK_TAU_S`]): the SIH
//!   record flew its swaths 0.6-1.0 m beside the line at 2.5-3.3 m/s, and
//!   passed its stalled lead-out 0.44 m away while braking through 1.1 m/s;
//!   that error builds up again over the first [`PX4_TRACK_BUILD_M`] of
//!   each new line (after a turn over 30°): the record took its 0.3 m
//!   starts, a few metres after the turns, at 0.3-0.9 m/s.
//!
//! # ArduPilot (`AC_WPNav`)
//! The target runs along the S-curve of the leg; a waypoint is reached once
//! the target has finished the leg: at once when the next leg is joined
//! without a stop ("fast waypoint"), else once the vehicle is within
//! `WPNAV_RADIUS`, where it stops. Every waypoint is reached along the
//! track: nothing to refuse.

use super::item::{cmd, MissionItem};
use crate::geom;
use crate::scenario::model::{Autopilot, Pt, Vehicle};
pub use crate::scurve::{
    px4_reach_radius, PX4_REACH_MARGIN_M, PX4_TRACK_BUILD_M, PX4_TRACK_S, PX4_TRACK_TAU_S,
};

/// PX4 multicopter default `NAV_ACC_RAD`, m.
pub const PX4_NAV_ACC_RAD_M: f64 = 2.0;
/// A turn sharper than 30° starts a new line (cos 30°).
const NEW_LINE_COS: f64 = 0.866_025_403_784_438_6;
/// Simulation step, s.
const DT: f64 = 0.01;

/// How long a PX4 multicopter takes to come to rest after taking a stop
/// waypoint's acceptance radius `r`: it arrives braking at `accel`
/// (`MPC_ACC_HOR`), at `sqrt(2 accel r)`, and the jerk-limited stop
/// (`MPC_JERK_AUTO`) adds `accel / jerk`; rounded up to 0.1 s.
pub fn px4_settle_s(r: f64, accel: f64, jerk: f64) -> f64 {
    if !(r > 0.0 && accel > 0.0 && jerk > 0.0) {
        return 0.0;
    }
    let v = (2.0 * accel * r).sqrt();
    ((v / accel + accel / jerk) * 10.0).ceil() / 10.0
}

/// The hold (param1) of a PX4 spray point's waypoint: the settle before
/// the pump ON ([`px4_settle_s`] for `vehicle.point_accept_radius` and the
/// vehicle's `accel` / `jerk`, as an f32 keeps it); 0 on ArduPilot, which
/// stops on the point before it counts it reached.
pub fn spot_settle_s(v: &Vehicle) -> f64 {
    match v.autopilot {
        Autopilot::Px4 => {
            f64::from(
                px4_settle_s(v.point_accept_radius, v.kinematics.accel, v.kinematics.jerk) as f32,
            )
        }
        Autopilot::ArduPilot => 0.0,
    }
}

/// A waypoint the modelled PX4 never counts reached.
#[derive(Clone, Debug, PartialEq)]
pub struct Unreached {
    /// Its seq.
    pub seq: usize,
    /// Its acceptance radius, m.
    pub radius_m: f64,
    /// How far beside it the vehicle passes, m.
    pub miss_m: f64,
    /// The vehicle's speed there, m/s.
    pub speed: f64,
}

/// One position target of the flight.
#[derive(Clone, Copy, Debug)]
struct Target {
    seq: usize,
    at: Pt,
    radius: f64,
    stop: bool,
    speed: f64,
}

/// The flight's runs between a takeoff and a return or landing.
fn runs(items: &[MissionItem], enu: &[Option<Pt>], first_speed: f64) -> Vec<(Pt, Vec<Target>)> {
    let mut out: Vec<(Pt, Vec<Target>)> = Vec::new();
    let mut speed = first_speed;
    let mut open = false;
    for (seq, it) in items.iter().enumerate().skip(1) {
        let at = enu.get(seq).copied().flatten();
        match it.command {
            cmd::DO_CHANGE_SPEED if it.param2 > 0.0 => speed = f64::from(it.param2),
            cmd::NAV_TAKEOFF => {
                if let Some(p) = at {
                    out.push((p, Vec::new()));
                    open = true;
                }
            }
            cmd::NAV_WAYPOINT | cmd::NAV_LOITER_TIME if open => {
                let Some(p) = at else { continue };
                let r = if it.command == cmd::NAV_WAYPOINT && it.param2 > 0.0 {
                    f64::from(it.param2)
                } else {
                    PX4_NAV_ACC_RAD_M
                };
                let stop = it.command == cmd::NAV_LOITER_TIME || it.param1 > 0.0;
                if let Some((_, run)) = out.last_mut() {
                    run.push(Target {
                        seq,
                        at: p,
                        radius: r,
                        stop,
                        speed,
                    });
                }
            }
            cmd::NAV_RETURN_TO_LAUNCH | cmd::NAV_LAND => open = false,
            _ => {}
        }
    }
    out
}

/// The modelled cross-track error, m, at the recent speed `w` after
/// `line` metres of the current line.
fn track_error(w: f64, line: f64) -> f64 {
    PX4_TRACK_S * w * (line / PX4_TRACK_BUILD_M).min(1.0)
}

/// PX4's corner speed at `at` (way in from `from`, way out to `next`).
fn corner_speed(from: Pt, at: Pt, next: Pt, r: f64, accel: f64) -> f64 {
    let a = geom::sub(from, at);
    let b = geom::sub(next, at);
    let (la, lb) = (geom::dist(from, at), geom::dist(next, at));
    if la < 1e-9 || lb < 1e-9 {
        return f64::INFINITY;
    }
    let cos = ((a.x * b.x + a.y * b.y) / (la * lb)).clamp(-1.0, 1.0);
    let alpha = cos.acos();
    if alpha >= std::f64::consts::PI - 1e-9 {
        return f64::INFINITY;
    }
    (accel * r * (alpha / 2.0).tan()).sqrt()
}

/// The first waypoint of the mission the modelled PX4 multicopter never
/// counts reached (see the module docs), or `None`. `first_speed`: the
/// speed before any `DO_CHANGE_SPEED` (`MPC_XY_CRUISE`); `accel`:
/// `MPC_ACC_HOR`.
pub fn px4_unreached(
    items: &[MissionItem],
    enu: &[Option<Pt>],
    first_speed: f64,
    accel: f64,
) -> Option<Unreached> {
    let accel = accel.max(0.1);
    for (start, run) in runs(items, enu, first_speed) {
        let mut p = start;
        let mut v: f64 = 0.0;
        let mut w: f64 = 0.0;
        // the direction flown (kept over a point reached on the spot)
        let mut dir = geom::pt(0.0, 0.0);
        // metres flown along the current line
        let mut line: f64 = 0.0;
        for (k, t) in run.iter().enumerate() {
            let exit = match run.get(k + 1) {
                Some(n) if !t.stop => corner_speed(p, t.at, n.at, t.radius, accel)
                    .min(n.speed)
                    .min((2.0 * accel * geom::dist(t.at, n.at)).sqrt()),
                _ => 0.0,
            };
            // a new line: the cross-track error builds up again along it
            let d0 = geom::dist(p, t.at);
            if d0 > 1e-12 {
                let nd = geom::scale(geom::sub(t.at, p), 1.0 / d0);
                if nd.x * dir.x + nd.y * dir.y < NEW_LINE_COS {
                    line = 0.0;
                }
            }
            let mut steps = 0usize;
            loop {
                let d = geom::dist(p, t.at);
                if d > 1e-12 {
                    dir = geom::scale(geom::sub(t.at, p), 1.0 / d);
                }
                let right = geom::pt(dir.y, -dir.x);
                let vehicle = geom::add(p, geom::scale(right, track_error(w, line)));
                let miss = geom::dist(vehicle, t.at);
                if miss <= t.radius {
                    break;
                }
                // a stop settles onto its point; a pass-through flies on
                if (d <= 1e-12 && exit > 0.0) || steps > 1_000_000 {
                    return Some(Unreached {
                        seq: t.seq,
                        radius_m: t.radius,
                        miss_m: miss,
                        speed: v,
                    });
                }
                let want = t.speed.min((exit * exit + 2.0 * accel * d).sqrt());
                v += (want - v).clamp(-accel * DT, accel * DT);
                v = v.max(0.0);
                let step = (v * DT).max(1e-4);
                p = if step >= d {
                    t.at
                } else {
                    geom::add(p, geom::scale(dir, step))
                };
                line += step.min(d);
                w += (v - w) * DT / PX4_TRACK_TAU_S;
                steps += 1;
            }
            if t.stop {
                // it stops on the point
                p = t.at;
                v = 0.0;
                w = 0.0;
            }
        }
    }
    None
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geom::pt;

    fn wp(x: f64, y: f64, r: f32, hold: f32) -> (MissionItem, Option<Pt>) {
        let it = MissionItem {
            param1: hold,
            param2: r,
            ..MissionItem::new(3, cmd::NAV_WAYPOINT)
        };
        (it, Some(pt(x, y)))
    }

    fn mission(
        rows: Vec<(MissionItem, Option<Pt>)>,
        speed: f32,
    ) -> (Vec<MissionItem>, Vec<Option<Pt>>) {
        let mut items = vec![MissionItem::new(0, cmd::NAV_WAYPOINT)];
        let mut enu = vec![Some(pt(0.0, 0.0))];
        items.push(MissionItem::new(3, cmd::NAV_TAKEOFF));
        enu.push(Some(pt(0.0, 0.0)));
        items.push(MissionItem {
            param2: speed,
            ..MissionItem::new(2, cmd::DO_CHANGE_SPEED)
        });
        enu.push(None);
        for (it, p) in rows {
            items.push(it);
            enu.push(p);
        }
        items.push(MissionItem::new(2, cmd::NAV_RETURN_TO_LAUNCH));
        enu.push(None);
        (items, enu)
    }

    /// A swath's end at NAV_ACC_RAD, then a lead-out 0.3 m past it with a
    /// 0.3 m radius and a turn: the vehicle is still braking there and
    /// passes beside it (the SIH stall).
    #[test]
    fn a_small_radius_lead_out_after_a_default_radius_end_is_never_reached() {
        let swath = |out_r: f32, out_d: f64| {
            mission(
                vec![
                    // the start, turned into from beside it after a stop
                    wp(-4.0, 1.0, 0.3, 1.0),
                    wp(0.0, 5.0, 0.3, 0.0),
                    wp(0.0, 45.0, 0.0, 0.0),
                    wp(0.0, 45.0 + out_d, out_r, 0.0),
                    wp(5.0, 45.0 + out_d, 0.0, 0.0),
                ],
                3.333,
            )
        };
        let (items, enu) = swath(0.3, 0.3);
        let u = px4_unreached(&items, &enu, 5.0, 3.0).expect("the lead-out is never reached");
        assert_eq!(u.seq, 6, "{u:?}");
        assert!(u.miss_m > 0.4 && u.speed > 0.5, "{u:?}");
        // the radius for the spraying speed, that far past the end: reached
        let r = px4_reach_radius(3.333);
        let (items, enu) = swath(r as f32, r);
        assert_eq!(px4_unreached(&items, &enu, 5.0, 3.0), None);
    }

    /// A stop (hold time) with a small radius is reached: the vehicle comes
    /// to rest on it.
    #[test]
    fn a_stop_with_a_small_radius_is_reached() {
        let (items, enu) = mission(vec![wp(0.0, 30.0, 0.3, 1.2), wp(20.0, 30.0, 0.3, 1.0)], 8.0);
        assert_eq!(px4_unreached(&items, &enu, 5.0, 3.0), None);
        // flown through at 8 m/s, the same radius is missed
        let (items, enu) = mission(vec![wp(0.0, 30.0, 0.3, 0.0), wp(0.0, 60.0, 0.0, 0.0)], 8.0);
        assert_eq!(
            px4_unreached(&items, &enu, 5.0, 3.0).map(|u| u.seq),
            Some(3)
        );
    }

    #[test]
    fn the_settle_covers_the_braking_from_the_radius() {
        // 0.3 m at 3 m/s²: taken at 1.34 m/s, 0.45 s to brake, 0.75 s of jerk
        assert_eq!(px4_settle_s(0.3, 3.0, 4.0), 1.2);
        assert_eq!(px4_settle_s(0.0, 3.0, 4.0), 0.0);
        assert!(px4_settle_s(1.0, 3.0, 4.0) > px4_settle_s(0.3, 3.0, 4.0));
    }
}
