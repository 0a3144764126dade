//! A readable table of a mission set, for `sprayplan show` (text out).
//!
//! One row per item: seq, command name, frame name, the four params, lat,
//! lon, alt, and what the item does to the pump (inferred as in
//! [`crate::mission::check::check_file`]).

use super::num::{f32_text, xy_text};
use crate::mission::names::{command_name, frame_name};
use crate::mission::pump::{PumpEffect, PumpModel};
use crate::mission::{MissionItem, MissionSet};
use crate::scenario::model::Autopilot;
use std::fmt::Write as _;

fn row(out: &mut String, it: &MissionItem, note: &str) {
    let name = command_name(it.command).unwrap_or_else(|| format!("CMD_{}", it.command));
    let frame = frame_name(it.frame).unwrap_or_else(|| format!("FRAME_{}", it.frame));
    let _ = writeln!(
        out,
        "{:>4}  {:<34} {:<20} {:>8} {:>8} {:>8} {:>8} {:>13} {:>13} {:>8}  {}",
        it.seq,
        name,
        frame,
        f32_text(it.param1),
        f32_text(it.param2),
        f32_text(it.param3),
        f32_text(it.param4),
        xy_text(it.frame, it.x),
        xy_text(it.frame, it.y),
        f32_text(it.z),
        note
    );
}

fn header(out: &mut String, title: &str, count: usize) {
    let _ = writeln!(out, "{title} ({count} items)");
    let _ = writeln!(
        out,
        "{:>4}  {:<34} {:<20} {:>8} {:>8} {:>8} {:>8} {:>13} {:>13} {:>8}",
        "seq", "command", "frame", "p1", "p2", "p3", "p4", "lat/x", "lon/y", "alt/z"
    );
}

/// The table (ends with a newline).
pub fn mission_table(set: &MissionSet) -> String {
    let mut out = String::new();
    let ap = match set.autopilot {
        Some(Autopilot::ArduPilot) => "ardupilot",
        Some(Autopilot::Px4) => "px4",
        None => "unknown (a .waypoints file does not say)",
    };
    let _ = writeln!(out, "autopilot: {ap}");
    let model = PumpModel::infer(&set.mission);
    header(&mut out, "mission", set.mission.len());
    for (i, it) in set.mission.iter().enumerate() {
        let note = match (i, model.effect(it)) {
            (0, _) => "home",
            (_, PumpEffect::On) => "pump ON",
            (_, PumpEffect::Off) => "pump OFF",
            (_, PumpEffect::Unknown) => "pump ?",
            (_, PumpEffect::None) => "",
        };
        row(&mut out, it, note);
    }
    if !set.fence.is_empty() {
        out.push('\n');
        header(&mut out, "fence", set.fence.len());
        for it in &set.fence {
            row(&mut out, it, "");
        }
    }
    if !set.rally.is_empty() {
        out.push('\n');
        header(&mut out, "rally", set.rally.len());
        for it in &set.rally {
            row(&mut out, it, "");
        }
    }
    out
}
