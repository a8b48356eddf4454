//! The backseat daemon as a library: message bus, supervision, configuration
//! and the command-line front end, so end-to-end tests can run it in-process.
//! The binary in `main.rs` is a thin wrapper around this crate.
#![warn(missing_docs)]
#![deny(unsafe_code)]

pub mod alog;
pub mod apps;
pub mod bus;
pub mod cli;
pub mod clock;
pub mod config;
pub mod control;
pub mod fleet;
pub mod geodesy;
pub mod mission;
pub mod moos;
pub mod platform;
pub mod service;
pub mod sim;
pub mod vehicle;
pub mod web;
