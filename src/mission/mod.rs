//! Plan -> MAVLink mission items with per-autopilot pump commands, and the
//! checks every mission passes before it is written (pure: no I/O, no clock,
//! never prints).
//!
//! - [`item`]: the mission model (shared).
//! - [`build`]: plan -> mission, fence and rally ([`build()`]).
//! - [`pump`]: pump commands per autopilot, the vehicle parameters they need.
//! - [`check`]: the pre-write checks (a walk of the items as an autopilot runs them).
//! - [`names`]: command and frame names for tables.
//! - [`rate`]: variable rate, an area's rate zones along its sprayed stretches.

pub mod area;
pub mod build;
pub mod check;
pub mod error;
pub mod fence;
pub mod item;
pub mod names;
pub mod pump;
pub mod rate;
pub mod reach;

pub use build::{build, item_limit, BuiltMission, ARDUPILOT_MAX_ITEMS, PX4_MAX_ITEMS};
pub use check::{
    check_built, check_file, file_findings, file_sprays_while_moving, Finding, Findings,
};
pub use error::MissionError;
pub use item::*;
pub use pump::{required_params, required_params_for_items};

use crate::scenario::model::Problem;

/// Runs the pre-write checks: against the problem when one is given (a
/// built mission), otherwise the file-only checks on `set`.
pub fn check(
    set: &MissionSet,
    context: Option<(&Problem, &BuiltMission)>,
) -> Result<(), MissionError> {
    match context {
        Some((problem, built)) => check_built(problem, built),
        None => check_file(set),
    }
}

#[cfg(test)]
pub(crate) mod fixture;
#[cfg(test)]
mod tests;
