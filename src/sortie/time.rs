//! The flight-time model (issue 8).
