//! `backseat sim --platform NAME`: which twins and real drivers stand in for the vehicle.
//! Each entry builds, from the shared simulated vehicle, the twin of a driver family (a
//! simulated device speaking the real bytes, on a pty, a socket or an in-process CAN bus)
//! and the real driver connected to it; the daemon then runs exactly as on a boat.
//!
//! * `sim`: no transport; the in-process [`SimDriver`] reads and commands the world (the
//!   platform framework, the safety core and the adapter are all in the loop).
//! * `can`: the `dronecan` driver on an in-process CAN bus, with twin DroneCAN nodes: an
//!   ESC (index 0, the thruster) and a rudder servo (actuator 0, `actuator.ArrayCommand`),
//!   i.e. the sim's default vectored mixer; helm → PID → mixer → RawCommand/ArrayCommand
//!   frames → twins → vehicle, and esc.Status back. The ESC driver comes first, so its
//!   ESC-silence fault speaks for the vehicle; navigation comes from an in-process
//!   [`SimDriver`] that takes no commands.
//! * `slcan`: as `can`, but the driver reaches the bus through an SLCAN adapter twin on
//!   a pty (the real SLCAN bytes both ways).
//! * `mavlink`: the Rover twin ([`backseat_drivers::mavlink::RoverTwin`]) on a UDP socket
//!   on 127.0.0.1 and the real `mavlink` driver sending to it. The twin starts in GUIDED
//!   and armed, as a pilot would hand the boat over (so the default `[platform]`, with
//!   `takeover_on_deploy = false`, commands it once deployed); it keeps vehicle time at
//!   the warp, and its GUID_TIMEOUT is 3 s or three of the driver's 10 Hz target periods
//!   in vehicle seconds, whichever is longer (so a high warp does not starve it).
//! * `nmea`: the NMEA twin writes GGA/RMC/VTG/HDT at 10 Hz of simulated time to a pty;
//!   the real `nmea` driver (`gps`) reads the pty like a serial port and provides all the
//!   navigation; a nav-less [`SimDriver`] (`sim`) takes the mixer's thrust.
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
    ("can", can),
    ("slcan", slcan),
    ("mavlink", mavlink),
    ("nmea", nmea),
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

/// Drivers with their names.
type NamedDrivers = Vec<(String, Arc<dyn backseat_drivers::Driver>)>;

/// The CAN twins on `bus` and the drivers of a CAN platform whose ESC driver uses `link`.
fn can_platform(
    world: Arc<SimWorld>,
    ctx: &TwinContext,
    bus: &backseat_drivers::can::bus::CanBus,
    link: backseat_drivers::can::CanLinkConfig,
) -> (NamedDrivers, Vec<tokio::task::JoinHandle<()>>) {
    use backseat_drivers::can::dronecan_esc::{DroneCanConfig, DroneCanEsc};
    use backseat_drivers::can::dronecan_twin::{self, EscTwinConfig, EscTwinControl};
    let twin = tokio::spawn(dronecan_twin::run(
        bus.node(),
        EscTwinConfig::new(&[0], &[0]),
        world.clone(),
        EscTwinControl::default(),
        ctx.shutdown.clone(),
    ));
    let mut cfg = DroneCanConfig::new(link);
    cfg.esc_indices = vec![0];
    cfg.actuator_ids = vec![0];
    let drivers: NamedDrivers = vec![
        ("escs".into(), Arc::new(DroneCanEsc::new(cfg))),
        (
            "nav".into(),
            Arc::new(SimDriver {
                world,
                nav_hz: Some(10.0),
                warp: ctx.warp,
                accepts: Accepts::Nothing,
            }),
        ),
    ];
    (drivers, vec![twin])
}

/// A bus name of this run's own (the twin directory is unique).
fn bus_name(ctx: &TwinContext) -> String {
    format!("twins:{}", ctx.dir.display())
}

fn can() -> TwinSetup {
    Box::new(|world: Arc<SimWorld>, ctx: TwinContext| {
        use backseat_drivers::can::bus::CanBus;
        let name = bus_name(&ctx);
        let bus = CanBus::named(&name);
        let (drivers, tasks) = can_platform(
            world,
            &ctx,
            &bus,
            backseat_drivers::can::CanLinkConfig::Bus(name),
        );
        Ok(TwinPlatform {
            drivers,
            tasks,
            guards: vec![Box::new(bus)],
        })
    })
}

fn slcan() -> TwinSetup {
    Box::new(|world: Arc<SimWorld>, ctx: TwinContext| {
        use backseat_drivers::can::bus::CanBus;
        use backseat_drivers::can::{slcan_twin, CanLinkConfig};
        use backseat_drivers::pty::PtyPair;
        let bus = CanBus::named(&bus_name(&ctx));
        let path = ctx.dir.join("slcan");
        let pty = PtyPair::open(Some(&path)).map_err(|e| format!("SLCAN pty: {e}"))?;
        let (master, guard) = pty.into_parts();
        let node = bus.node();
        let stop = ctx.shutdown.clone();
        let adapter = tokio::spawn(async move {
            if let Err(e) = slcan_twin::run(master, node, stop).await {
                tracing::warn!(error = %e, "SLCAN adapter twin ended");
            }
        });
        let (drivers, mut tasks) = can_platform(world, &ctx, &bus, CanLinkConfig::slcan_at(path));
        tasks.push(adapter);
        Ok(TwinPlatform {
            drivers,
            tasks,
            guards: vec![Box::new(bus), Box::new(guard)],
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
