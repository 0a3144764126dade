//! The MAVLink mission-transfer protocol: a pure engine and a tokio driver.
//!
//! - [`engine`]: the protocol state machine (no I/O, no clock): events and
//!   the current time in, messages and the next deadline out.
//! - [`verify`]: compares what a vehicle holds with what was sent, knowing
//!   what each autopilot normalises or drops (pure).
//! - [`sim`]: a simulated vehicle (ArduPilot or PX4 habits) and a lossy link
//!   on simulated time, for tests and benchmarks (pure, seeded).
//! - [`follow`]: following a sortie in flight (pump OFF on an interruption,
//!   points done) as a pure state machine.
//! - [`terrain`]: terrain data for ArduPilot (`TERRAIN_REQUEST` answered
//!   from a DEM, a terrain-frame mission's ground loaded) as a pure state machine.
//! - [`driver`]: the tokio loop that moves the engine's messages over a
//!   `mavlink` connection (the only part here that does I/O).

pub mod engine;
pub mod follow;
pub mod items;
pub mod sim;
pub mod terrain;
pub mod verify;
pub mod wire;

pub mod driver;
#[cfg(test)]
mod engine_tests;
#[cfg(test)]
mod terrain_tests;
