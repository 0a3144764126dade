//! The flown-spray model: a built mission flown by the flight-time model
//! ([`crate::sortie::time::flown`]: its S-curves, corner blends and
//! waypoint completion), and the pump output along it, when each pump item
//! acts, by pump method:
//! - `servo`, `relay`, `actuator`: full flow from the ON item to the OFF
//!   item (a constant-flow pump);
//! - `sprayer`: ArduPilot's `AC_Sprayer` at 10 Hz: once `DO_SPRAYER` runs
//!   it, the output is `SPRAY_PUMP_RATE` % per m/s of ground speed (at
//!   least `SPRAY_PUMP_MIN` %, at most full), from 0.1 s above
//!   `SPRAY_SPEED_MIN` to 1 s below it.
//!
//! On ArduPilot a DO item acts when the NAV item before it is complete: a
//! pass-through waypoint when the next leg starts, a stop when the vehicle
//! has settled there. On PX4 it acts when the vehicle is within the
//! waypoint's acceptance radius (param2, else `vehicle.waypoint_radius`).

use super::Sample;
use crate::mission::item::{cmd, MissionItem};
use crate::mission::pump::{PumpEffect, PumpModel};
use crate::mission::BuiltMission;
use crate::scenario::model::{Autopilot, Problem, Pump, SprayerParams};
use crate::sortie::time::{flown, Flown, TimeModel};

/// The sample period of the predicted track (and ArduPilot's sprayer
/// update), s.
pub const DT_S: f64 = 0.1;
/// `AC_Sprayer`: above `SPRAY_SPEED_MIN` this long before the pump starts, s.
pub const SPRAYER_ON_DELAY_S: f64 = 0.1;
/// `AC_Sprayer`: below `SPRAY_SPEED_MIN` this long before the pump stops, s.
pub const SPRAYER_OFF_DELAY_S: f64 = 1.0;
/// The sprayer's output follows the ground speed this late, s (measured on
/// the L-field sprayer flight: the output fits `SPRAY_PUMP_RATE` × the
/// track's speed 0.2 s before best, RMS 2 % of full output; the EKF's
/// velocity, the 10 Hz update and the servo output).
pub const SPRAYER_LAG_S: f64 = 0.2;

/// The predicted track of `built` with the pump output along it, sampled
/// every [`DT_S`] from the mission start to the return (or landing).
pub fn predict(problem: &Problem, built: &BuiltMission, spray_speed: f64) -> Vec<Sample> {
    let v = &problem.vehicle;
    let model = TimeModel::new(v);
    let items = &built.set.mission;
    let track = flown(&model, items, &built.enu);
    let events = pump_events(problem, items, &built.enu, &track);
    let sprayer = sprayer_params(&v.sprayer, spray_speed);
    let mut out = Vec::new();
    let mut k = 0;
    let mut on = false;
    // the output the last pump item set, share of `vehicle.flow_lpm`
    let mut share = 0.0;
    // AC_Sprayer's state
    let (mut spraying, mut over_since, mut under_since) = (false, None::<f64>, None::<f64>);
    let samples = track.samples(DT_S);
    let lag = (SPRAYER_LAG_S / DT_S).round() as usize;
    for (i, &(t, p, _)) in samples.iter().enumerate() {
        // the speed the sprayer acts on
        let speed = samples[i.saturating_sub(lag)].2;
        while k < events.len() && events[k].0 <= t + 1e-9 {
            share = events[k].1;
            on = share > 0.0;
            k += 1;
        }
        let level = match v.pump {
            Pump::Sprayer if on => sprayer_level(
                &sprayer,
                speed,
                t,
                &mut spraying,
                &mut over_since,
                &mut under_since,
            ),
            Pump::Sprayer => {
                (spraying, over_since, under_since) = (false, None, None);
                0.0
            }
            _ if on => share,
            _ => 0.0,
        };
        out.push(Sample { t, at: p, level });
    }
    out
}

/// The sprayer's parameters as the vehicle has them: the scenario's, else
/// what sprayplan advises for `spray_speed` ([`advised_sprayer`]).
pub fn sprayer_params(given: &SprayerParams, spray_speed: f64) -> SprayerParams {
    let a = advised_sprayer(spray_speed);
    SprayerParams {
        pump_rate: given.pump_rate.or(a.pump_rate),
        pump_min: given.pump_min.or(a.pump_min),
        speed_min_cms: given.speed_min_cms.or(a.speed_min_cms),
    }
}

/// The `DO_SPRAYER` parameters sprayplan advises for an area job sprayed at
/// `spray_speed` m/s: full output at that speed (`SPRAY_PUMP_RATE` = 100 /
/// speed, rounded to 0.1), no floor (`SPRAY_PUMP_MIN` 0: a slower vehicle
/// lays less, so the dose per square metre stays the plan's), and
/// `SPRAY_SPEED_MIN` 50 cm/s (hovering sprays nothing).
pub fn advised_sprayer(spray_speed: f64) -> SprayerParams {
    let rate = if spray_speed > 0.0 && spray_speed.is_finite() {
        ((1000.0 / spray_speed).round() / 10.0).clamp(0.0, 100.0)
    } else {
        100.0
    };
    SprayerParams {
        pump_rate: Some(rate),
        pump_min: Some(0.0),
        speed_min_cms: Some(50.0),
    }
}

/// One 10 Hz update of ArduPilot's `AC_Sprayer` while it runs: the pump
/// output (share of full) at ground speed `speed` m/s.
fn sprayer_level(
    p: &SprayerParams,
    speed: f64,
    t: f64,
    spraying: &mut bool,
    over_since: &mut Option<f64>,
    under_since: &mut Option<f64>,
) -> f64 {
    let speed_min = p.speed_min_cms.unwrap_or(100.0) / 100.0;
    if speed >= speed_min {
        if !*spraying {
            match over_since {
                None => *over_since = Some(t),
                Some(s) if t - *s > SPRAYER_ON_DELAY_S - 1e-9 => {
                    *spraying = true;
                    *over_since = None;
                }
                Some(_) => {}
            }
        }
        *under_since = None;
    } else {
        if *spraying {
            match under_since {
                None => *under_since = Some(t),
                Some(s) if t - *s > SPRAYER_OFF_DELAY_S - 1e-9 => {
                    *spraying = false;
                    *under_since = None;
                }
                Some(_) => {}
            }
        }
        *over_since = None;
    }
    if !*spraying {
        return 0.0;
    }
    let rate = p.pump_rate.unwrap_or(10.0);
    let min = p.pump_min.unwrap_or(0.0);
    ((speed * rate).max(min) / 100.0).clamp(0.0, 1.0)
}

/// The output a pump ON item sets, share of `vehicle.flow_lpm`: with a
/// `flow_curve` its level's flow (variable rate), else full flow.
fn on_share(v: &crate::scenario::model::Vehicle, it: &MissionItem) -> f64 {
    let (Some(curve), Some(flow)) = (v.flow_curve.as_deref(), v.flow_lpm) else {
        return 1.0;
    };
    crate::mission::pump::level_value(&v.pump, it)
        .and_then(|l| crate::scenario::model::flow_at_level(curve, f64::from(l)))
        .filter(|_| flow > 0.0)
        .map_or(1.0, |f| f / flow)
}

/// When the pump items act: (s from the mission start, the output set:
/// 0 off, else the share of `vehicle.flow_lpm`).
fn pump_events(
    problem: &Problem,
    items: &[MissionItem],
    enu: &[Option<crate::scenario::model::Pt>],
    track: &Flown,
) -> Vec<(f64, f64)> {
    let v = &problem.vehicle;
    let model = PumpModel::of_vehicle(v);
    let mut out = Vec::new();
    let mut last_nav: Option<usize> = None;
    for (i, it) in items.iter().enumerate() {
        if crate::mission::check::is_nav(it.command) {
            last_nav = Some(i);
            continue;
        }
        let on = match model.effect(it) {
            PumpEffect::On => on_share(v, it),
            PumpEffect::Off => 0.0,
            _ => continue,
        };
        let t = last_nav.map_or(0.0, |n| acts_at(v, items, enu, track, n));
        out.push((t, on));
    }
    out.sort_by(|a, b| a.0.total_cmp(&b.0));
    out
}

/// When a DO item after NAV item `n` acts on `track`, s from the mission
/// start: on ArduPilot when `n` is complete, on PX4 when the vehicle is
/// within the waypoint's acceptance radius (param2, else
/// `vehicle.waypoint_radius`).
pub fn acts_at(
    v: &crate::scenario::model::Vehicle,
    items: &[MissionItem],
    enu: &[Option<crate::scenario::model::Pt>],
    track: &Flown,
    n: usize,
) -> f64 {
    match v.autopilot {
        Autopilot::Px4 if items[n].command == cmd::NAV_WAYPOINT => {
            let r = if items[n].param2 > 0.0 {
                f64::from(items[n].param2)
            } else {
                v.waypoint_radius
            };
            px4_accept_s(track, n, enu.get(n).copied().flatten(), r).unwrap_or(track.done_s[n])
        }
        _ => track.done_s[n],
    }
}

/// PX4: when the vehicle flying to NAV item `n` first comes within `r` m
/// of it (searched on [`DT_S`] steps over its leg), s.
fn px4_accept_s(
    track: &Flown,
    n: usize,
    at: Option<crate::scenario::model::Pt>,
    r: f64,
) -> Option<f64> {
    let at = at?;
    let leg = track.legs.iter().find(|l| l.seq == n)?;
    let end = track.done_s[n].max(leg.start_s);
    let mut t = leg.start_s;
    while t <= end + 1e-9 {
        if crate::geom::dist(track.at(t).0, at) <= r {
            return Some(t);
        }
        t += DT_S / 4.0;
    }
    Some(end)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geom;

    /// Where each pump OFF acts, metres past its strip's end along the
    /// strip's last side, whether the stretch is a straight swath flown as
    /// one leg (no waypoint at its end) and the speed there.
    fn offs_past_end(p: &Problem) -> Vec<(f64, bool, f64)> {
        let cov = crate::coverage::plan_area(p).unwrap();
        let built = crate::mission::area::build_area(p, &cov, None).unwrap();
        let items = &built.set.mission;
        let track = flown(&TimeModel::new(&p.vehicle), items, &built.enu);
        let offs: Vec<f64> = pump_events(p, items, &built.enu, &track)
            .iter()
            .filter(|e| e.1 == 0.0)
            .map(|e| e.0)
            .collect();
        let sprayed: Vec<_> = cov.stretches.iter().filter(|s| s.spray).collect();
        assert_eq!(offs.len(), sprayed.len());
        sprayed
            .iter()
            .zip(offs)
            .map(|(s, t)| {
                let n = s.path.len();
                let (a, end) = (s.path[n - 2], s.path[n - 1]);
                let (at, v) = track.at(t);
                let past = geom::dot(geom::sub(at, end), geom::sub(end, a)) / geom::dist(a, end);
                let one_leg = n == 2
                    && !built
                        .enu
                        .iter()
                        .flatten()
                        .any(|q| geom::dist(*q, end) < 1e-6);
                (past, one_leg, v)
            })
            .collect()
    }

    /// A swath flown as one leg to its lead-out: the lead-out lies where the
    /// firmware completes it (ArduPilot at its blend into the turn, PX4 at
    /// its acceptance radius) just past the strip's end, so the OFF acts
    /// there, neither before the end (a gap) nor metres after it.
    #[test]
    fn the_pump_off_after_a_one_leg_swath_acts_just_past_its_strip_end() {
        for ap in [Autopilot::ArduPilot, Autopilot::Px4] {
            let pump = match ap {
                Autopilot::Px4 => Some(Pump::Actuator {
                    index: 1,
                    on_value: 1.0,
                    off_value: -1.0,
                }),
                Autopilot::ArduPilot => None,
            };
            let o = crate::scenario::Overrides {
                autopilot: Some(ap),
                pump,
                ..Default::default()
            };
            let p = crate::scenario::parse(
                include_str!("../../missions/area-field.json"),
                crate::scenario::SourceKind::Json,
                &o,
            )
            .unwrap();
            let offs = offs_past_end(&p);
            // moving on into the turn (a stop at the lead-out before the
            // way home acts there)
            let one_leg: Vec<f64> = offs
                .iter()
                .filter(|o| o.1 && o.2 > 0.5)
                .map(|o| o.0)
                .collect();
            assert!(one_leg.len() >= 10, "{ap:?}: {offs:?}");
            for &past in &one_leg {
                assert!(
                    (-0.05..=1.0).contains(&past),
                    "{ap:?}: OFF {past:.2} m past the end; {offs:?}"
                );
            }
            // and no OFF before a strip's end
            assert!(offs.iter().all(|o| o.0 > -0.05), "{ap:?}: {offs:?}");
        }
    }
}
