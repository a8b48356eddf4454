//! `backseat sim --platform NAME`: which twins and real drivers stand in for the vehicle.
//! Each entry builds, from the shared simulated vehicle, the twin of a driver family (a
//! simulated device speaking the real bytes, on a pty, a socket or an in-process CAN bus)
//! and the real driver connected to it; the daemon then runs exactly as on a boat.
//!
//! * `sim`: no transport; the in-process [`SimDriver`] reads and commands the world (the
//!   platform framework, the safety core and the adapter are all in the loop).
//! * `nmea`: the NMEA twin writes GGA/RMC/VTG/HDT at 10 Hz of simulated time to a pty;
//!   the real `nmea` driver (`gps`) reads the pty like a serial port and provides all the
//!   navigation; a nav-less [`SimDriver`] (`sim`) takes the mixer's thrust.

use std::sync::Arc;

use backseat_drivers::Accepts;

use super::sim::{SimDriver, SimWorld};
use crate::service::daemon::{TwinContext, TwinPlatform, TwinSetup};

/// Builds a twin platform.
type Setup = fn() -> TwinSetup;

/// The known platforms, in the order `--platform` lists them.
const PLATFORMS: &[(&str, Setup)] = &[("sim", sim), ("nmea", nmea)];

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

fn nmea() -> TwinSetup {
    use backseat_drivers::gps::{run_twin, NmeaDriver, NmeaSettings, NmeaTwin, NmeaTwinConfig};
    use backseat_drivers::link::{LinkConfig, Parity, SerialConfig};
    use backseat_drivers::pty::PtyPair;
    Box::new(|world: Arc<SimWorld>, ctx: TwinContext| {
        let path = ctx.dir.join("gps");
        let (master, guard) = PtyPair::open(Some(&path))
            .map_err(|e| format!("pty for the NMEA twin: {e}"))?
            .into_parts();
        let twin = NmeaTwin::new(&NmeaTwinConfig::default()).map_err(|e| e.to_string())?;
        let poll = std::time::Duration::from_secs_f64(twin.poll_period() / ctx.warp.max(1e-3));
        let vehicle: Arc<dyn backseat_drivers::twin::SimVehicle> = world.clone();
        let shutdown = ctx.shutdown.clone();
        let task = tokio::spawn(async move {
            if let Err(e) = run_twin(twin, vehicle, master, poll, shutdown).await {
                tracing::warn!(error = %e, "NMEA twin stopped");
            }
        });
        let link = LinkConfig::Serial(SerialConfig {
            path,
            baud: 4800,
            data_bits: 8,
            parity: Parity::None,
            stop_bits: 1,
            rtscts: false,
        });
        Ok(TwinPlatform {
            drivers: vec![
                (
                    "gps".into(),
                    Arc::new(NmeaDriver::new(NmeaSettings::new(link))),
                ),
                (
                    "sim".into(),
                    Arc::new(SimDriver {
                        world,
                        nav_hz: None,
                        warp: ctx.warp,
                        accepts: Accepts::Thrust,
                    }),
                ),
            ],
            tasks: vec![task],
            guards: vec![Box::new(guard)],
        })
    })
}
