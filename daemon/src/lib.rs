//! The backseat daemon as a library: message bus, supervision, configuration
//! and the command-line front end, so end-to-end tests can run it in-process.
//! The binary in `main.rs` is a thin wrapper around this crate.
#![warn(missing_docs)]
#![deny(unsafe_code)]

/// Low-level control: the pMarinePIDV22 marine PID (spec §11.1).
pub mod control;
/// The uSimMarineV22 vehicle simulator model (spec §11.2).
pub mod vehicle;
