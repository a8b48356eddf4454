//! Vendor front seats (platforms spec §1a–§1e): the drivers of the commercial vehicles'
//! own computers, each with its twin beside it, on the codecs of
//! `backseat_protocols::frontseat`.
//!
//! | kind | link | readings from | commands | front-seat state |
//! |---|---|---|---|---|
//! | [`heron`] | TCP client (port 29500) | `CPNVG`, `CPRBS`, `CPRCS`, GPS `RMC`/`GGA` | `PYDIR` L/R % at 10 Hz (thrust) or `PYDEV` (course) | connected with nav = accepting; RC driving = in control |
//! | [`bluefin`] | TCP or serial | `BFNVG`, `BFNVR`, `BFRBS` | `BPRMB`, ACK-gated, only while granted | the grant (`BFMSC`/`BFMIS`/`BFCTL`), demerits = ignoring |
//! | [`iver`] | serial (19200) | `$OSI`, compass | `$OMS` with a timeout | the `$OSI` mode through a table |
//! | [`blueboat`] | UDP (broker v2) | `NAV_*_DGNSS`, `NAV_HEADING_AHRS` | `DESIRED_THRUST_L/R` | frames flowing = accepting; RC mixing = in control |
//!
//! Every driver reports [`backseat_protocols::msg::Reading::FrontSeat`] whenever its
//! front seat's state changes, with the reason in `detail`, so the daemon's safety core
//! (§1c) leaves COMMAND when control is revoked, nav stops or commands are ignored, and
//! comes back when the cause clears. Each twin takes a [`control::TwinControl`] so tests
//! can revoke control, stop nav, ignore commands or drop the link on cue, and read what
//! went out on the wire.

pub mod blueboat;
pub mod blueboat_twin;
pub mod bluefin;
pub mod bluefin_twin;
pub mod common;
pub mod control;
pub mod heron;
pub mod heron_twin;
pub mod iver;
pub mod iver_twin;
pub mod twin_util;

#[cfg(test)]
mod testkit;
