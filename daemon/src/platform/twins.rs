//! `backseat sim --platform NAME`: which twins and real drivers stand in for the vehicle.
//! Each entry builds, from the shared simulated vehicle, the twin of a driver family (a
//! simulated device speaking the real bytes, on a pty, a socket or an in-process CAN bus)
//! and the real driver connected to it; the daemon then runs exactly as on a boat.
//!
//! * `sim`: no transport; the in-process [`SimDriver`] reads and commands the world (the
//!   platform framework, the safety core and the adapter are all in the loop).
//! * `heron`, `bluefin`, `iver`, `blueboat`: a vendor front seat's twin and real driver
//!   ([`super::frontseat`]).

use std::sync::Arc;

use backseat_drivers::Accepts;

use super::sim::{SimDriver, SimWorld};
use crate::service::daemon::{TwinContext, TwinPlatform, TwinSetup};

/// Builds a twin platform.
type Setup = fn() -> TwinSetup;

/// The known platforms, in the order `--platform` lists them.
const PLATFORMS: &[(&str, Setup)] = &[
    ("sim", sim),
    // Vendor front seats (issue 14).
    ("heron", super::frontseat::heron),
    ("bluefin", super::frontseat::bluefin),
    ("iver", super::frontseat::iver),
    ("blueboat", super::frontseat::blueboat),
];

/// The twin setup for `name`, or an error listing the known ones.
pub fn setup(name: &str) -> Result<TwinSetup, String> {
    PLATFORMS
        .iter()
        .find(|(n, _)| *n == name)
        .map(|(_, s)| s())
        .ok_or_else(|| {
            format!(
                "--platform {name}: unknown platform; known: {}",
                PLATFORMS
                    .iter()
                    .map(|(n, _)| *n)
                    .collect::<Vec<_>>()
                    .join(", ")
            )
        })
}

fn sim() -> TwinSetup {
    Box::new(|world: Arc<SimWorld>, ctx: TwinContext| {
        Ok(TwinPlatform {
            drivers: vec![(
                "sim".into(),
                Arc::new(SimDriver {
                    world,
                    nav_hz: Some(10.0),
                    warp: ctx.warp,
                    accepts: Accepts::Thrust,
                }),
            )],
            tasks: Vec::new(),
            guards: Vec::new(),
        })
    })
}
