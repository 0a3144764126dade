//! sprayplan: plan crop-spraying routes with PSO-A*, build MAVLink missions
//! with real spray-pump commands, export them for ground stations, and upload
//! them to PX4 and ArduPilot over the MAVLink mission protocol.
//!
//! Map of the crate (see ARCHITECTURE.md):
//! - [`scenario`]: scenario files (JSON, TOML, GeoJSON) to a validated [`scenario::Problem`]. Pure.
//! - [`geodesy`]: exact WGS84 <-> local ENU. Pure.
//! - [`geom`]: planar geometry primitives shared by the layers (rings, segments, hulls). Pure.
//! - [`scurve`]: jerk-limited moves as the autopilots fly them (time model, mission speed changes). Pure.
//! - [`plan`]: obstacles, leg costs (visibility graph, grid A*), order (improved PSO + local search),
//!   fitness, smoothing. Pure.
//! - [`dose`]: the flown-spray model: the predicted track, the pump output along it, the application map. Pure.
//! - [`mission`]: plan -> MAVLink mission items with per-autopilot pump commands, checks. Pure.
//! - [`report`]: a problem's whole job planned (sorties, missions, dose) and what is told of it:
//!   summary lines, sortie table, report JSON, job file. Pure.
//! - [`formats`]: `.waypoints`, `.plan`, GeoJSON, SVG: text in, text out. Pure.
//! - [`link`]: the mission-transfer protocol engine (pure, simulated time) and its tokio driver.

pub mod coverage;
pub mod dose;
pub mod fields;
pub mod formats;
pub mod geodesy;
pub mod geom;
pub mod job;
pub mod link;
pub mod mission;
pub mod plan;
pub mod report;
pub mod scenario;
pub mod scurve;
pub mod sortie;
pub mod terrain;
