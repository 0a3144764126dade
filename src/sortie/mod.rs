//! Sorties: a job cut into flights that fit the tank, the battery and the
//! autopilot's mission capacity (issue 8). Pure: no I/O, no clock.
//!
//! - [`time`]: the flight-time model (how long the autopilot takes to fly
//!   a mission, item by item), calibrated on real ArduPilot flights;
//! - [`vrp`]: the split of a giant tour into sorties and the local search
//!   on sorties (a vehicle-routing solver on a cost matrix).

pub mod time;
pub mod vrp;
