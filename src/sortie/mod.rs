//! Sorties: a job cut into flights that fit the tank, the battery and the
//! autopilot's mission capacity (issue 8). Pure: no I/O, no clock.
//!
//! - [`time`]: the flight-time model (how long the autopilot takes to fly
//!   a mission, item by item), calibrated on real ArduPilot flights;
//! - [`vrp`]: the split of a giant tour into sorties and the local search
//!   on sorties (a vehicle-routing solver on a cost matrix);
//! - [`stage`]: the problem to its sorties: the leg table costed by the time
//!   model, the solver, one closed route and sub-problem per sortie.

pub mod area;
pub mod stage;
pub mod time;
pub mod vrp;

pub use area::{plan_area_sorties, AreaSortie, AreaSortieError, AreaSorties, PathPos};
pub use stage::{plan_sorties, Sortie, SortieError, SortiePlan};
