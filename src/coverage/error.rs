//! The coverage planner's error.

use crate::plan::PlanError;
use thiserror::Error;

#[derive(Clone, Debug, PartialEq, Error)]
pub enum CoverageError {
    /// The field minus obstacles, no-spray zones and headland leaves no room for a swath.
    #[error("area: nothing to spray: {0}")]
    NothingToSpray(String),
    /// A sprayed stretch the vehicle cannot fly to inside the field.
    #[error("area: {what} cannot be reached inside the field clear of the grown obstacles")]
    Unreachable { what: String },
    #[error(transparent)]
    Plan(#[from] PlanError),
}

impl CoverageError {
    /// True when the scenario is at fault (exit 2).
    pub fn is_input_error(&self) -> bool {
        match self {
            CoverageError::Plan(e) => e.is_input_error(),
            _ => true,
        }
    }
}
