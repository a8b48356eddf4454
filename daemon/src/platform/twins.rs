//! `backseat sim --platform NAME`: which twins and real drivers stand in for the vehicle.
//! Each entry builds, from the shared simulated vehicle, the twin of a driver family (a
//! simulated device speaking the real bytes, on a pty, a socket or an in-process CAN bus)
//! and the real driver connected to it; the daemon then runs exactly as on a boat.
//!
//! * `sim`: no transport; the in-process [`SimDriver`] reads and commands the world (the
//!   platform framework, the safety core and the adapter are all in the loop).
//! * `mavlink`: the Rover twin ([`backseat_drivers::mavlink::RoverTwin`]) on a UDP socket
//!   on 127.0.0.1 and the real `mavlink` driver sending to it. The twin starts in GUIDED
//!   and armed, as a pilot would hand the boat over (so the default `[platform]`, with
//!   `takeover_on_deploy = false`, commands it once deployed); it keeps vehicle time at
//!   the warp, and its GUID_TIMEOUT is 3 s or three of the driver's 10 Hz target periods
//!   in vehicle seconds, whichever is longer (so a high warp does not starve it).

use std::sync::Arc;

use backseat_drivers::Accepts;

use super::sim::{SimDriver, SimWorld};
use crate::service::daemon::{TwinContext, TwinPlatform, TwinSetup};

/// Builds a twin platform.
type Setup = fn() -> TwinSetup;

/// The known platforms, in the order `--platform` lists them.
const PLATFORMS: &[(&str, Setup)] = &[("sim", sim), ("mavlink", mavlink)];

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

fn mavlink() -> TwinSetup {
    use backseat_drivers::mavlink::{MavlinkConfig, MavlinkDriver, RoverTwin, TwinConfig};
    use backseat_protocols::mavlink::mode;
    Box::new(|world: Arc<SimWorld>, ctx: TwinContext| {
        let socket = std::net::UdpSocket::bind("127.0.0.1:0").map_err(|e| e.to_string())?;
        let warp = if ctx.warp.is_finite() && ctx.warp > 0.0 {
            ctx.warp
        } else {
            1.0
        };
        let cfg = TwinConfig {
            start_mode: mode::GUIDED,
            start_armed: true,
            warp,
            guid_timeout: std::time::Duration::from_secs_f64((0.3 * warp).max(3.0)),
            ..TwinConfig::default()
        };
        let (twin, handle) = RoverTwin::from_std(socket, cfg, world).map_err(|e| e.to_string())?;
        let mut dc = MavlinkConfig::for_connection(format!("udpout:{}", handle.addr()));
        dc.rate_hz = 10.0;
        let driver = MavlinkDriver::new(&dc).map_err(|e| e.to_string())?;
        let task = tokio::spawn(twin.run(ctx.shutdown.clone()));
        Ok(TwinPlatform {
            drivers: vec![("autopilot".into(), Arc::new(driver))],
            tasks: vec![task],
            guards: vec![Box::new(handle)],
        })
    })
}
