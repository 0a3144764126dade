//! QGroundControl `.plan` complex items in the mission commands (`show`,
//! `convert`, `upload`).
//!
//! QGroundControl saves the mission items it generated for a transect-style
//! complex item inside it, as `TransectStyleComplexItem.Items`: simple items
//! (`autoContinue`, `command`, `doJumpId`, `frame`, `params`, `type`), the
//! same rows it sends to the vehicle. They are read in place of the complex
//! item, as MAVSDK's QGC plan importer reads them:
//!
//! | `complexItemType` | `version` | `TransectStyleComplexItem.version` |
//! | --- | --- | --- |
//! | `survey` | 4, 5 | 1, 2 (none: 1, as QGroundControl reads it) |
//! | `CorridorScan` | 2 | 1, 2 |
//!
//! Refused, naming the item (its index, kind and version):
//! - a survey of version 2 or 3 (QGroundControl 3.x: a `grid`, no saved
//!   items), or of a version QGroundControl does not know either;
//! - a `StructureScan` and the landing patterns (`fwLandingPattern`,
//!   `vtolLandingPattern`): QGroundControl saves only their settings and
//!   rebuilds their items when it opens the plan, so the file holds no item
//!   to fly;
//! - an item list that is missing, not a list, or empty (QGroundControl would
//!   rebuild it from the polygon; sprayplan flies only what was saved);
//! - any other kind.

use super::qgc_plan::{read_item, Cursor};
use super::FormatError;
use crate::mission::MissionItem;
use serde_json::Value;

/// The `type` of a complex item.
pub(super) const COMPLEX_ITEM: &str = "ComplexItem";

/// Kinds whose generated items QGroundControl saves, and the versions read.
const TRANSECT_KINDS: [(&str, &[u64]); 2] = [("survey", &[4, 5]), ("CorridorScan", &[2])];
/// `TransectStyleComplexItem` versions QGroundControl reads (1 upgraded to 2).
const TRANSECT_VERSIONS: [u64; 2] = [1, 2];
/// Kinds QGroundControl saves without their items.
const SETTINGS_ONLY_KINDS: [&str; 3] = ["StructureScan", "fwLandingPattern", "vtolLandingPattern"];

/// How a complex item reads: the rows QGroundControl generated, numbered
/// from `first_seq`, and a note saying where they came from.
pub(super) fn read(
    c: &Cursor,
    first_seq: usize,
) -> Result<(Vec<MissionItem>, String), FormatError> {
    let kind_c = c.key("complexItemType")?;
    let kind = match kind_c.v.as_str() {
        Some(k) => k,
        None => return Err(kind_c.bad(format!("expected a string, got {}", kind_c.v))),
    };
    let shown = super::clip(kind);
    let version_c = c.key("version")?;
    let version = version_c.v.as_u64().ok_or_else(|| {
        version_c.bad(format!(
            "{shown}: expected a whole version number, got {}",
            super::clip(&version_c.v.to_string())
        ))
    })?;
    let refuse = |why: String| c.bad(format!("{shown} version {version}: {why}"));
    let Some((_, versions)) = TRANSECT_KINDS.iter().find(|(k, _)| *k == kind) else {
        if SETTINGS_ONLY_KINDS.contains(&kind) {
            return Err(refuse(
                "QGroundControl saves only its settings and rebuilds its items when it opens the plan, so the file holds no item to fly (open the plan in QGroundControl and upload it from there, or save it as a .waypoints mission)".to_string(),
            ));
        }
        return Err(refuse(format!(
            "not a complex item sprayplan reads (it reads {})",
            kinds_read()
        )));
    };
    if !versions.contains(&version) {
        let why = if kind == "survey" && (2..=3).contains(&version) {
            "a QGroundControl 3.x survey keeps no generated items (open and save the plan in a current QGroundControl)".to_string()
        } else {
            format!("this version cannot be read (it reads {})", kinds_read())
        };
        return Err(refuse(why));
    }
    let inner = c.opt("TransectStyleComplexItem").ok_or_else(|| {
        refuse(
            "has no `TransectStyleComplexItem` (where QGroundControl keeps the items it generated)"
                .to_string(),
        )
    })?;
    if !inner.v.is_object() {
        return Err(inner.bad(format!(
            "{shown} version {version}: expected an object, got {}",
            super::clip(&inner.v.to_string())
        )));
    }
    // QGroundControl reads a missing version as 1
    let inner_version = match inner.opt("version") {
        None => 1,
        Some(vc) => vc.v.as_u64().ok_or_else(|| {
            vc.bad(format!(
                "expected a whole version number, got {}",
                super::clip(&vc.v.to_string())
            ))
        })?,
    };
    if !TRANSECT_VERSIONS.contains(&inner_version) {
        return Err(inner.bad(format!(
            "{shown} version {version}: TransectStyleComplexItem version {inner_version} cannot be read (it reads versions 1 and 2)"
        )));
    }
    let items_c = inner.opt("Items").ok_or_else(|| {
        inner.bad(format!(
            "{shown} version {version}: no `Items` (the items QGroundControl generated)"
        ))
    })?;
    let list = match &items_c.v {
        Value::Array(_) => items_c.array()?,
        other => {
            return Err(items_c.bad(format!(
                "{shown} version {version}: expected the list of generated items, got {}",
                super::clip(&other.to_string())
            )))
        }
    };
    if list.is_empty() {
        return Err(items_c.bad(format!(
            "{shown} version {version} holds no generated items (QGroundControl rebuilds them when it opens the plan: open and save it there first)"
        )));
    }
    let mut out = Vec::with_capacity(list.len());
    for (k, ic) in list.iter().enumerate() {
        out.push(read_item(ic, first_seq + k)?);
    }
    let note = format!(
        "{} ({kind} version {version}): its {} generated items (TransectStyleComplexItem.Items) read as rows {}-{}",
        c.path,
        out.len(),
        first_seq,
        first_seq + out.len() - 1
    );
    Ok((out, note))
}

fn kinds_read() -> String {
    TRANSECT_KINDS
        .iter()
        .map(|(k, vs)| {
            let vs: Vec<String> = vs.iter().map(u64::to_string).collect();
            format!("{k} version {}", vs.join(" or "))
        })
        .collect::<Vec<_>>()
        .join(", ")
}
