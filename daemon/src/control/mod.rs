//! Low-level control: the marine PID of pMarinePIDV22 (spec §11.1) as a pure,
//! deterministic state machine. Time is an input; no tokio, no clock. The daemon task that
//! feeds it bus mail and publishes its `DESIRED_*` outputs lives elsewhere.
//!
//! * [`pid`]: the scalar PID with the reference's integral-limit and output-limit rules.
//! * [`marine_pid`]: yaw, speed and depth loops, override and staleness handling.
//! * [`config`]: building the controller from `ProcessConfig = pMarinePIDV22` pairs.

pub mod config;
pub mod marine_pid;
pub mod pid;

pub use config::{ConfigError, MarinePidConfig, PidGains};
pub use marine_pid::{Actuators, MailValue, MarinePid, PidInput, PidOutput, Post, PostValue};
pub use pid::ScalarPid;
