//! Spray-pump commands per autopilot, the vehicle parameters each method
//! relies on, and a reader that tells what a mission item does to the pump.
//!
//! | method | autopilot | item |
//! | --- | --- | --- |
//! | servo | ArduPilot | `DO_SET_SERVO` (183): param1 channel, param2 PWM |
//! | relay | ArduPilot | `DO_SET_RELAY` (181): param1 relay instance (0 = `RELAY1`), param2 1/0 |
//! | sprayer | ArduPilot | `DO_SPRAYER` (216): param1 1/0 |
//! | actuator | PX4 | `DO_SET_ACTUATOR` (187): param1-4 and x/y are actuators 1-6, z the set index 0 |
//!
//! `DO_SET_ACTUATOR` wants NaN ("no change") in the five actuators it does
//! not set. A mission item holds actuators 5 and 6 in `x`/`y`, integers in
//! this model: there [`INT_UNSET`] (`INT32_MAX`, MAVLink's "unset" for
//! integer params) stands for NaN, written as NaN in `.waypoints` and `null`
//! in `.plan`. PX4 keeps `x`/`y` of a `MAV_FRAME_MISSION` item in a float
//! (`mavlink_mission.cpp`): through `MISSION_ITEM_INT` an `INT32_MAX` would be
//! stored as 2.1e9 and drive actuators 5 and 6 to their maximum, so the link
//! sends these items to PX4 as float `MISSION_ITEM`s with NaN x/y
//! (`link::wire::needs_float_item`), and outputs on "Peripheral via Actuator
//! Set 5/6" stay untouched. A PX4 actuator value of -1 is 1000 µs, 0 the
//! centre (1500 µs, not "off"), +1 is 2000 µs.

use super::error::MissionError;
use super::item::{cmd, frame, MissionItem, ParamRequirement, ParamRule};
use crate::scenario::model::{Autopilot, Pump};
use std::collections::BTreeMap;

/// The integer `x`/`y` value that stands for NaN ("unset") in a non-position item.
pub const INT_UNSET: i32 = i32::MAX;

/// Highest ArduPilot servo output (`SERVO32_FUNCTION`).
const MAX_SERVO: u8 = 32;
/// Highest ArduPilot relay instance (0-based; `RELAY16_FUNCTION`).
const MAX_RELAY: u8 = 15;

/// The method's name as the scenario spells it.
pub fn method_name(pump: &Pump) -> &'static str {
    match pump {
        Pump::Servo { .. } => "servo",
        Pump::Relay { .. } => "relay",
        Pump::Sprayer => "sprayer",
        Pump::Actuator { .. } => "actuator",
    }
}

fn autopilot_name(a: Autopilot) -> &'static str {
    match a {
        Autopilot::ArduPilot => "ardupilot",
        Autopilot::Px4 => "px4",
    }
}

/// Checks that `pump` can be used in a mission on `autopilot` and that its
/// settings are in range.
pub fn validate(pump: &Pump, autopilot: Autopilot) -> Result<(), MissionError> {
    let unsupported = |reason: &str| MissionError::PumpUnsupported {
        method: method_name(pump).to_string(),
        autopilot: autopilot_name(autopilot).to_string(),
        reason: reason.to_string(),
    };
    match (pump, autopilot) {
        (Pump::Servo { .. } | Pump::Relay { .. } | Pump::Sprayer, Autopilot::Px4) => {
            return Err(unsupported(
                "px4 rejects DO_SET_SERVO, DO_SET_RELAY and DO_SPRAYER in missions; use method `actuator`",
            ))
        }
        (Pump::Actuator { .. }, Autopilot::ArduPilot) => {
            return Err(unsupported(
                "ardupilot does not run DO_SET_ACTUATOR in missions; use `servo`, `relay` or `sprayer`",
            ))
        }
        _ => {}
    }
    let bad = |key: &str, reason: String| MissionError::BadPump {
        key: key.to_string(),
        reason,
    };
    match *pump {
        Pump::Servo {
            channel,
            on_pwm,
            off_pwm,
        } => {
            if !(1..=MAX_SERVO).contains(&channel) {
                return Err(bad(
                    "channel",
                    format!("{channel} is not a servo output 1-{MAX_SERVO}"),
                ));
            }
            for (key, pwm) in [("on_pwm", on_pwm), ("off_pwm", off_pwm)] {
                if !(500..=2500).contains(&pwm) {
                    return Err(bad(key, format!("{pwm} us is outside 500-2500 us")));
                }
            }
            if on_pwm == off_pwm {
                return Err(bad(
                    "on_pwm",
                    format!("equals off_pwm ({off_pwm} us): the pump could never switch"),
                ));
            }
        }
        Pump::Relay { relay } => {
            if relay > MAX_RELAY {
                return Err(bad(
                    "relay",
                    format!("{relay} is not a relay instance 0-{MAX_RELAY}"),
                ));
            }
        }
        Pump::Sprayer => {}
        Pump::Actuator {
            index,
            on_value,
            off_value,
        } => {
            if !(1..=6).contains(&index) {
                return Err(bad("index", format!("{index} is not an actuator 1-6")));
            }
            for (key, v) in [("on_value", on_value), ("off_value", off_value)] {
                if !v.is_finite() || !(-1.0..=1.0).contains(&v) {
                    return Err(bad(key, format!("{v} is outside -1..1")));
                }
                if index >= 5 && v.fract() != 0.0 {
                    return Err(bad(
                        key,
                        format!("{v} is not whole: actuator {index} is kept in the item's x/y, which a mission file holds as a whole number; use -1, 0 or 1"),
                    ));
                }
            }
            if on_value == off_value {
                return Err(bad(
                    "on_value",
                    format!("equals off_value ({off_value}): the pump could never switch"),
                ));
            }
        }
    }
    Ok(())
}

fn do_item(command: u16) -> MissionItem {
    MissionItem::new(frame::MISSION, command)
}

/// The item that switches the pump on (`on = true`) or off. `seq` is 0; the
/// caller numbers it. Call [`validate`] first.
pub fn switch_item(pump: &Pump, on: bool) -> MissionItem {
    match *pump {
        Pump::Servo {
            channel,
            on_pwm,
            off_pwm,
        } => MissionItem {
            param1: f32::from(channel),
            param2: f32::from(if on { on_pwm } else { off_pwm }),
            ..do_item(cmd::DO_SET_SERVO)
        },
        Pump::Relay { relay } => MissionItem {
            param1: f32::from(relay),
            param2: if on { 1.0 } else { 0.0 },
            ..do_item(cmd::DO_SET_RELAY)
        },
        Pump::Sprayer => MissionItem {
            param1: if on { 1.0 } else { 0.0 },
            ..do_item(cmd::DO_SPRAYER)
        },
        Pump::Actuator {
            index,
            on_value,
            off_value,
        } => {
            let v = if on { on_value } else { off_value };
            let mut it = MissionItem {
                param1: f32::NAN,
                param2: f32::NAN,
                param3: f32::NAN,
                param4: f32::NAN,
                x: INT_UNSET,
                y: INT_UNSET,
                ..do_item(cmd::DO_SET_ACTUATOR)
            };
            match index {
                1 => it.param1 = v,
                2 => it.param2 = v,
                3 => it.param3 = v,
                4 => it.param4 = v,
                // validate() made v whole and within -1..=1
                5 => it.x = v as i32,
                _ => it.y = v as i32,
            }
            it
        }
    }
}

fn servo_function_names() -> Vec<String> {
    (1..=MAX_SERVO)
        .map(|n| format!("SERVO{n}_FUNCTION"))
        .collect()
}

fn servo_req(channel: u8) -> ParamRequirement {
    ParamRequirement {
        names: vec![format!("SERVO{channel}_FUNCTION")],
        rule: ParamRule::Eq(0.0),
        text: format!("SERVO{channel}_FUNCTION = 0 (output {channel} driven by DO_SET_SERVO)"),
    }
}

fn relay_req(relay: u8) -> ParamRequirement {
    let n = u16::from(relay) + 1;
    ParamRequirement {
        names: vec![format!("RELAY{n}_FUNCTION")],
        rule: ParamRule::Eq(1.0),
        text: format!("RELAY{n}_FUNCTION = 1 (relay instance {relay} is a plain relay)"),
    }
}

fn sprayer_reqs() -> Vec<ParamRequirement> {
    vec![
        ParamRequirement {
            names: vec!["SPRAY_ENABLE".to_string()],
            rule: ParamRule::Eq(1.0),
            text: "SPRAY_ENABLE = 1".to_string(),
        },
        ParamRequirement {
            names: servo_function_names(),
            rule: ParamRule::Eq(22.0),
            text: "some SERVOn_FUNCTION = 22 (sprayer pump output)".to_string(),
        },
        ParamRequirement {
            names: vec!["SPRAY_SPEED_MIN".to_string()],
            rule: ParamRule::Eq(0.0),
            text: "SPRAY_SPEED_MIN = 0 (spray while hovering)".to_string(),
        },
        ParamRequirement {
            names: vec!["SPRAY_PUMP_MIN".to_string()],
            rule: ParamRule::Gt(0.0),
            text: "SPRAY_PUMP_MIN > 0 (the pump rate at a hover, %)".to_string(),
        },
    ]
}

/// A requirement over every PX4 output function parameter
/// (`PWM_MAIN_FUNC1-16`, `PWM_AUX_FUNC1-8`).
fn px4_outputs_req(rule: ParamRule, text: String) -> ParamRequirement {
    let mut names: Vec<String> = (1..=16).map(|n| format!("PWM_MAIN_FUNC{n}")).collect();
    names.extend((1..=8).map(|n| format!("PWM_AUX_FUNC{n}")));
    ParamRequirement { names, rule, text }
}

fn actuator_req(set: u32) -> ParamRequirement {
    px4_outputs_req(
        ParamRule::Eq(300.0 + set as f32),
        format!(
            "some PWM_MAIN_FUNCn or PWM_AUX_FUNCn = {} (\"Peripheral via Actuator Set {set}\")",
            300 + set
        ),
    )
}

/// The vehicle parameters the pump method relies on.
pub fn required_params(pump: &Pump) -> Vec<ParamRequirement> {
    match *pump {
        Pump::Servo { channel, .. } => vec![servo_req(channel)],
        Pump::Relay { relay } => vec![relay_req(relay)],
        Pump::Sprayer => sprayer_reqs(),
        Pump::Actuator { index, .. } => vec![actuator_req(u32::from(index))],
    }
}

/// The vehicle parameters a mission file relies on, inferred from its pump
/// items (183 on channel n: `SERVOn_FUNCTION = 0`, and so on). In order of
/// first appearance, without duplicates.
pub fn required_params_for_items(items: &[MissionItem]) -> Vec<ParamRequirement> {
    let mut out: Vec<ParamRequirement> = Vec::new();
    let push = |r: ParamRequirement, out: &mut Vec<ParamRequirement>| {
        if !out.contains(&r) {
            out.push(r);
        }
    };
    for it in items {
        match it.command {
            cmd::DO_SET_SERVO => {
                if let Some(ch) = whole_in(it.param1, 1, u32::from(MAX_SERVO)) {
                    push(servo_req(ch as u8), &mut out);
                }
            }
            cmd::DO_SET_RELAY => {
                if let Some(r) = whole_in(it.param1, 0, u32::from(MAX_RELAY)) {
                    push(relay_req(r as u8), &mut out);
                }
            }
            cmd::DO_SPRAYER => {
                for r in sprayer_reqs() {
                    push(r, &mut out);
                }
            }
            cmd::DO_SET_ACTUATOR => {
                let set = if it.z.is_finite() { it.z.round() } else { 0.0 };
                if (0.0..=1000.0).contains(&set) {
                    let base = set as u32 * 6;
                    for (i, set_param) in actuator_values(it).iter().enumerate() {
                        if set_param.is_some() {
                            push(actuator_req(base + i as u32 + 1), &mut out);
                        }
                    }
                }
            }
            _ => {}
        }
    }
    out
}

fn whole_in(v: f32, lo: u32, hi: u32) -> Option<u32> {
    if v.is_finite() && v.fract() == 0.0 && v >= lo as f32 && v <= hi as f32 {
        Some(v as u32)
    } else {
        None
    }
}

/// The six actuator values of a `DO_SET_ACTUATOR` item (`None` = no change).
pub fn actuator_values(it: &MissionItem) -> [Option<f32>; 6] {
    let f = |v: f32| if v.is_nan() { None } else { Some(v) };
    let i = |v: i32| if v == INT_UNSET { None } else { Some(v as f32) };
    [
        f(it.param1),
        f(it.param2),
        f(it.param3),
        f(it.param4),
        i(it.x),
        i(it.y),
    ]
}

/// One pump output a mission item can switch: (command, channel/relay/actuator).
type SwitchKey = (u16, i64);

/// Every switch value an item sets, if it is a pump command.
fn switches(it: &MissionItem) -> Vec<(SwitchKey, f32)> {
    match it.command {
        cmd::DO_SET_SERVO | cmd::DO_SET_RELAY => {
            let ch = if it.param1.is_finite() {
                it.param1.round() as i64
            } else {
                -1
            };
            vec![((it.command, ch), it.param2)]
        }
        cmd::DO_SPRAYER => vec![((it.command, 0), it.param1)],
        cmd::DO_SET_ACTUATOR => actuator_values(it)
            .iter()
            .enumerate()
            .filter_map(|(i, v)| v.map(|v| ((it.command, i as i64 + 1), v)))
            .collect(),
        _ => Vec::new(),
    }
}

/// How to tell pump ON from OFF in a mission.
#[derive(Clone, Debug, PartialEq)]
pub enum PumpModel {
    /// The scenario's pump: exact.
    Known(Pump),
    /// The scenario's pump with a flow curve (variable rate): its on and off
    /// values, and any level within `lo..=hi` is on too.
    Levels { pump: Pump, lo: f32, hi: f32 },
    /// From a mission file alone: for each switch (servo channel, relay,
    /// sprayer, actuator), the value its last command sets is "off" (a
    /// mission ends with the pump off); any other value is "on". Relays and
    /// the sprayer are on at 1 and off at 0.
    Inferred(BTreeMap<SwitchKey, u32>),
}

/// What one item does to the pump.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum PumpEffect {
    /// Not a pump command (or a servo/relay/actuator the pump is not on).
    None,
    On,
    Off,
    /// A pump command whose value is neither the pump's on nor off value.
    Unknown,
}

impl PumpModel {
    /// Infers the pump's off values from the items of a mission file.
    pub fn infer(items: &[MissionItem]) -> PumpModel {
        let mut off = BTreeMap::new();
        for it in items {
            for (key, v) in switches(it) {
                off.insert(key, v.to_bits());
            }
        }
        PumpModel::Inferred(off)
    }

    /// The scenario vehicle's pump: [`PumpModel::Known`], or with a
    /// `vehicle.pump.flow_curve` [`PumpModel::Levels`] over the curve.
    pub fn of_vehicle(v: &crate::scenario::model::Vehicle) -> PumpModel {
        match v.flow_curve.as_deref() {
            Some([first, .., last]) => PumpModel::Levels {
                pump: v.pump.clone(),
                lo: first.0 as f32,
                hi: last.0 as f32,
            },
            _ => PumpModel::Known(v.pump.clone()),
        }
    }

    /// What `it` does to the pump.
    pub fn effect(&self, it: &MissionItem) -> PumpEffect {
        match self {
            PumpModel::Known(pump) => known_effect(pump, it),
            PumpModel::Levels { pump, lo, hi } => match known_effect(pump, it) {
                PumpEffect::Unknown => match level_value(pump, it) {
                    Some(v) if (*lo..=*hi).contains(&v) => PumpEffect::On,
                    _ => PumpEffect::Unknown,
                },
                e => e,
            },
            PumpModel::Inferred(off) => {
                let sw = switches(it);
                if sw.is_empty() {
                    return PumpEffect::None;
                }
                let mut any_on = false;
                for (key, v) in sw {
                    let on = match key.0 {
                        cmd::DO_SET_RELAY | cmd::DO_SPRAYER => {
                            if v == 1.0 {
                                true
                            } else if v == 0.0 {
                                false
                            } else {
                                return PumpEffect::Unknown;
                            }
                        }
                        _ => off.get(&key) != Some(&v.to_bits()),
                    };
                    any_on |= on;
                }
                if any_on {
                    PumpEffect::On
                } else {
                    PumpEffect::Off
                }
            }
        }
    }
}

/// The value a servo or actuator pump item sets (its PWM, its actuator's value).
pub fn level_value(pump: &Pump, it: &MissionItem) -> Option<f32> {
    match (pump, it.command) {
        (&Pump::Servo { channel, .. }, cmd::DO_SET_SERVO) if it.param1 == f32::from(channel) => {
            Some(it.param2)
        }
        (&Pump::Actuator { index, .. }, cmd::DO_SET_ACTUATOR) if it.z == 0.0 => actuator_values(it)
            .get(usize::from(index).wrapping_sub(1))
            .copied()
            .flatten(),
        _ => None,
    }
}

fn known_effect(pump: &Pump, it: &MissionItem) -> PumpEffect {
    let pick = |v: f32, on: f32, off: f32| {
        if v == on {
            PumpEffect::On
        } else if v == off {
            PumpEffect::Off
        } else {
            PumpEffect::Unknown
        }
    };
    match (pump, it.command) {
        (
            &Pump::Servo {
                channel,
                on_pwm,
                off_pwm,
            },
            cmd::DO_SET_SERVO,
        ) if it.param1 == f32::from(channel) => {
            pick(it.param2, f32::from(on_pwm), f32::from(off_pwm))
        }
        (&Pump::Relay { relay }, cmd::DO_SET_RELAY) if it.param1 == f32::from(relay) => {
            pick(it.param2, 1.0, 0.0)
        }
        (Pump::Sprayer, cmd::DO_SPRAYER) => pick(it.param1, 1.0, 0.0),
        (
            &Pump::Actuator {
                index,
                on_value,
                off_value,
            },
            cmd::DO_SET_ACTUATOR,
        ) if it.z == 0.0 => {
            let vals = actuator_values(it);
            match vals
                .get(usize::from(index).wrapping_sub(1))
                .copied()
                .flatten()
            {
                Some(v) => pick(v, on_value, off_value),
                None => PumpEffect::None,
            }
        }
        _ => PumpEffect::None,
    }
}
