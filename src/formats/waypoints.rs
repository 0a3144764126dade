//! QGC WPL 110 (`.waypoints`), as Mission Planner, QGroundControl and
//! pymavlink's `mavwp` read it: the header line `QGC WPL 110`, then one line
//! per mission item with 12 TAB-separated columns:
//! `seq current frame command p1 p2 p3 p4 x y z autocontinue`.
//!
//! Home is row 0 (current 1). Latitude/longitude have 8 decimals, enough for
//! the degree × 1e7 integers to read back exactly. The file holds the
//! mission; fence and rally items are not written with it.
//!
//! Two things other tools write are read as they mean it:
//! - a seq column that skips numbers or is out of order: the rows are
//!   numbered in file order (as pymavlink's `mavwp` and Mission Planner load
//!   them), with a note naming the first renumbered line;
//! - a file of fence rows only (`5000`-`5004`, no home row, as MAVProxy saves
//!   a fence): read as the fence of a set with no mission. A set with no
//!   mission beyond home and a fence is written back the same way: the fence
//!   rows alone, seq from 0, current 0, autocontinue 0.

use super::num::{f32_text, param_to_xy, xy_text};
use super::FormatError;
use crate::mission::{cmd, MissionItem, MissionSet};
use std::fmt::Write as _;

pub const HEADER: &str = "QGC WPL 110";

const COLUMNS: [&str; 12] = [
    "seq",
    "current",
    "frame",
    "command",
    "param1",
    "param2",
    "param3",
    "param4",
    "lat",
    "lon",
    "alt",
    "autocontinue",
];

/// `MAV_CMD_NAV_FENCE_RETURN_POINT`: the fence's breach return point.
pub const FENCE_RETURN_POINT: u16 = 5000;

/// True for the commands of fence items (`5000`-`5004`).
pub fn is_fence_command(command: u16) -> bool {
    (FENCE_RETURN_POINT..=cmd::NAV_FENCE_CIRCLE_EXCLUSION).contains(&command)
}

/// True when `set` is a fence file: a fence and no mission item beyond home.
pub fn is_fence_file(set: &MissionSet) -> bool {
    set.mission.len() <= 1 && !set.fence.is_empty()
}

/// The rows a `.waypoints` file of `set` holds: the mission, or for a fence
/// file ([`is_fence_file`]) the fence rows as MAVProxy saves them.
fn rows(set: &MissionSet) -> Vec<MissionItem> {
    if !is_fence_file(set) {
        return set.mission.clone();
    }
    set.fence
        .iter()
        .enumerate()
        .map(|(i, it)| MissionItem {
            seq: u16::try_from(i).unwrap_or(u16::MAX),
            current: 0,
            autocontinue: 0,
            ..*it
        })
        .collect()
}

/// Writes the mission items of `set` (or its fence, for a fence file).
pub fn write(set: &MissionSet) -> String {
    write_noted(set).0
}

/// [`write`], with a note when a fence file drops a home row that is not
/// its first fence vertex (the file has no place for it).
pub fn write_noted(set: &MissionSet) -> (String, Vec<String>) {
    let mut notes = Vec::new();
    if is_fence_file(set) {
        if let (Some(home), Some(first)) = (set.mission.first(), set.fence.first()) {
            if (home.x, home.y) != (first.x, first.y) {
                notes.push(format!(
                    "the file holds the fence only (as MAVProxy saves one): home ({}, {}) is not written",
                    xy_text(home.frame, home.x),
                    xy_text(home.frame, home.y)
                ));
            }
        }
    }
    let rows = rows(set);
    let mut s = String::with_capacity(64 + rows.len() * 96);
    s.push_str(HEADER);
    s.push('\n');
    for it in &rows {
        // writing to a String cannot fail
        let _ = writeln!(
            s,
            "{}\t{}\t{}\t{}\t{}\t{}\t{}\t{}\t{}\t{}\t{}\t{}",
            it.seq,
            it.current,
            it.frame,
            it.command,
            f32_text(it.param1),
            f32_text(it.param2),
            f32_text(it.param3),
            f32_text(it.param4),
            xy_text(it.frame, it.x),
            xy_text(it.frame, it.y),
            f32_text(it.z),
            it.autocontinue
        );
    }
    (s, notes)
}

fn field(line: usize, col: usize, msg: String) -> FormatError {
    FormatError::Field {
        line,
        column: col + 1,
        name: COLUMNS.get(col).copied().unwrap_or("?"),
        msg,
    }
}

fn int<T: std::str::FromStr>(line: usize, col: usize, text: &str) -> Result<T, FormatError> {
    text.parse::<T>().map_err(|_| {
        field(
            line,
            col,
            format!("not an integer in range: `{}`", super::clip(text)),
        )
    })
}

fn float(line: usize, col: usize, text: &str) -> Result<f64, FormatError> {
    text.parse::<f64>()
        .map_err(|_| field(line, col, format!("not a number: `{}`", super::clip(text))))
}

fn float32(line: usize, col: usize, text: &str) -> Result<f32, FormatError> {
    // parse as f32 directly: one rounding, so the shortest f32 text reads back exactly
    text.parse::<f32>()
        .or_else(|_| float(line, col, text).map(|v| v as f32))
}

/// Reads a `.waypoints` file. Blank lines and lines starting with `#` are skipped.
pub fn read(text: &str) -> Result<MissionSet, FormatError> {
    read_noted(text).map(|(set, _)| set)
}

/// [`read`], with what it had to assume: one note for a renumbered seq
/// column (naming the first renumbered line), and one for each `DO_JUMP`
/// whose target row moved.
pub fn read_noted(text: &str) -> Result<(MissionSet, Vec<String>), FormatError> {
    let mut lines = text
        .lines()
        .enumerate()
        .map(|(i, l)| (i + 1, l.trim_end_matches('\r')))
        .filter(|(_, l)| !l.trim().is_empty() && !l.trim_start().starts_with('#'));
    match lines.next() {
        Some((_, l)) if l.split_whitespace().eq(HEADER.split_whitespace()) => {}
        Some((n, l)) => {
            return Err(FormatError::Line {
                line: n,
                msg: format!(
                    "bad header `{}`: expected `{HEADER}`",
                    super::clip(l.trim())
                ),
            })
        }
        None => {
            return Err(FormatError::Line {
                line: 1,
                msg: format!("empty file: expected the header `{HEADER}`"),
            })
        }
    }
    // (line, seq label in the file, item numbered in file order)
    let mut rows: Vec<(usize, u16, MissionItem)> = Vec::new();
    for (n, l) in lines {
        let mut cols: Vec<&str> = l.split('\t').map(str::trim).collect();
        if cols.len() != 12 {
            let ws: Vec<&str> = l.split_whitespace().collect();
            if ws.len() == 12 {
                cols = ws;
            } else {
                return Err(FormatError::Line {
                    line: n,
                    msg: format!("expected 12 tab-separated columns, got {}", cols.len()),
                });
            }
        }
        let c = |i: usize| cols.get(i).copied().unwrap_or("");
        let label: u16 = int(n, 0, c(0))?;
        let seq = u16::try_from(rows.len()).map_err(|_| FormatError::Line {
            line: n,
            msg: "more than 65535 items".to_string(),
        })?;
        let frame: u8 = int(n, 2, c(2))?;
        let xy = |col: usize| -> Result<i32, FormatError> {
            let v = float(n, col, c(col))?;
            param_to_xy(frame, v).map_err(|m| field(n, col, m))
        };
        let item = MissionItem {
            seq,
            current: int(n, 1, c(1))?,
            frame,
            command: int(n, 3, c(3))?,
            param1: float32(n, 4, c(4))?,
            param2: float32(n, 5, c(5))?,
            param3: float32(n, 6, c(6))?,
            param4: float32(n, 7, c(7))?,
            x: xy(8)?,
            y: xy(9)?,
            z: float32(n, 10, c(10))?,
            autocontinue: int(n, 11, c(11))?,
        };
        rows.push((n, label, item));
    }
    let notes = renumbering_notes(&rows);
    let fence_only = !rows.is_empty() && rows.iter().all(|(_, _, it)| is_fence_command(it.command));
    let items: Vec<MissionItem> = rows.into_iter().map(|(_, _, it)| it).collect();
    let (mission, fence) = if fence_only {
        (Vec::new(), items)
    } else {
        (items, Vec::new())
    };
    Ok((
        MissionSet {
            autopilot: None,
            mission,
            fence,
            rally: Vec::new(),
        },
        notes,
    ))
}

/// `MAV_CMD_DO_JUMP`: param1 is the item to jump to.
const DO_JUMP: u16 = 177;

/// What renumbering the rows in file order changed: the first row whose seq
/// label was not its place, and every `DO_JUMP` whose target label now
/// names another row (the jump keeps its number, as other tools load it).
fn renumbering_notes(rows: &[(usize, u16, MissionItem)]) -> Vec<String> {
    let Some((line, label, it)) = rows.iter().find(|(_, label, it)| *label != it.seq) else {
        return Vec::new();
    };
    let mut notes = vec![format!(
        "line {line}: seq {label} renumbered to {}: the seq column is not 0, 1, 2, ... in file order, so every row is numbered by its place in the file",
        it.seq
    )];
    for (n, _, jump) in rows.iter().filter(|(_, _, it)| it.command == DO_JUMP) {
        let target = jump.param1;
        if !(target.is_finite() && target >= 0.0 && target.fract() == 0.0) {
            continue;
        }
        let by_label = rows
            .iter()
            .find(|(_, label, _)| f32::from(*label) == target);
        if let Some((tn, _, t)) = by_label {
            if f32::from(t.seq) != target {
                notes.push(format!(
                    "line {n}: DO_JUMP to {target} now jumps to item {target}, not to the row labelled {target} (line {tn}, now item {}): check the jump",
                    t.seq
                ));
            }
        }
    }
    notes
}
