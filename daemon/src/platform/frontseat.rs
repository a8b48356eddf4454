//! The vendor front seats as driver kinds and as `backseat sim --platform` platforms
//! (platforms spec §1a–§1e; issue 14): the `[[driver]] kind = "heron" | "bluefin" | "iver"
//! | "blueboat"` builders for the registry, and each front seat's twin wired to its real
//! driver over the real transport (TCP on 127.0.0.1, a pty, UDP on 127.0.0.1) for the
//! simulated vehicle.
//!
//! Each `*_setup` takes the twin's [`TwinControl`], so a test can run the whole daemon
//! on a twin and revoke control, stop nav or drop the link on cue; the `--platform`
//! entries pass a fresh one. Vehicle-time periods of both sides (nav rates, command
//! rates, heartbeats, nav timeouts) run at the sim's warp.

use std::sync::Arc;

use backseat_drivers::frontseat::blueboat::{BlueBoatConfig, BlueBoatDriver};
use backseat_drivers::frontseat::blueboat_twin::{BlueBoatTwin, BlueBoatTwinConfig};
use backseat_drivers::frontseat::bluefin::{BluefinConfig, BluefinDriver};
use backseat_drivers::frontseat::bluefin_twin::{BluefinTwin, BluefinTwinConfig};
use backseat_drivers::frontseat::control::TwinControl;
use backseat_drivers::frontseat::heron::{HeronConfig, HeronDriver};
use backseat_drivers::frontseat::heron_twin::{HeronTwin, HeronTwinConfig};
use backseat_drivers::frontseat::iver::{IverConfig, IverDriver};
use backseat_drivers::frontseat::iver_twin::{IverTwin, IverTwinConfig};
use backseat_drivers::{Driver, DriverError};

use super::sim::SimWorld;
use crate::config::{ConfigError, DriverSpec};
use crate::service::daemon::{TwinContext, TwinPlatform, TwinSetup};

fn config_error(spec: &DriverSpec, e: DriverError) -> ConfigError {
    ConfigError::invalid(&format!("driver[{}]", spec.index), &spec.name, e.message)
}

/// `kind = "heron"`.
pub fn build_heron(spec: &DriverSpec) -> Result<Arc<dyn Driver>, ConfigError> {
    let cfg: HeronConfig = super::registry::parse(spec)?;
    let d = HeronDriver::new(cfg).map_err(|e| config_error(spec, e))?;
    Ok(Arc::new(d))
}

/// `--platform heron`: the Heron's twin (a TCP server on 127.0.0.1) and the real driver,
/// commanding `$PYDIR` thrust from the mixer (or `$PYDEV` with `cfg.command = course`).
pub fn heron_setup(control: TwinControl, cfg: HeronConfig) -> TwinSetup {
    Box::new(move |world: Arc<SimWorld>, ctx: TwinContext| {
        let twin = HeronTwin::bind(
            world,
            control,
            HeronTwinConfig {
                time_scale: ctx.warp,
                ..HeronTwinConfig::default()
            },
        )
        .map_err(|e| format!("heron twin: {e}"))?;
        let driver = HeronDriver::new(HeronConfig {
            link: format!("tcp:{}", twin.local_addr()),
            reconnect_initial: 0.2,
            reconnect_max: 2.0,
            ..cfg
        })
        .map_err(|e| e.message)?
        .with_time_scale(ctx.warp);
        let task = tokio::spawn(twin.run(ctx.shutdown.clone()));
        Ok(TwinPlatform {
            drivers: vec![("heron".into(), Arc::new(driver))],
            tasks: vec![task],
            guards: Vec::new(),
        })
    })
}

/// `--platform heron` with a fresh control.
pub fn heron() -> TwinSetup {
    heron_setup(TwinControl::default(), HeronConfig::default())
}

/// `kind = "bluefin"`.
pub fn build_bluefin(spec: &DriverSpec) -> Result<Arc<dyn Driver>, ConfigError> {
    let cfg: BluefinConfig = super::registry::parse(spec)?;
    let d = BluefinDriver::new(cfg).map_err(|e| config_error(spec, e))?;
    Ok(Arc::new(d))
}

/// `--platform bluefin`: a simulated Huxley (TCP on 127.0.0.1) granting payload control
/// by `cfg`'s hook, and the real driver (`$BPRMB` heading/speed while granted; the
/// battery asked for with `extra_bplog = ["RBS"]`).
pub fn bluefin_setup(control: TwinControl, cfg: BluefinConfig) -> TwinSetup {
    Box::new(move |world: Arc<SimWorld>, ctx: TwinContext| {
        let twin = BluefinTwin::bind(
            world,
            control,
            BluefinTwinConfig {
                hook: cfg.accepting_commands_hook,
                time_scale: ctx.warp,
                ..BluefinTwinConfig::default()
            },
        )
        .map_err(|e| format!("bluefin twin: {e}"))?;
        let mut extra = cfg.extra_bplog.clone();
        if !extra.iter().any(|e| e.eq_ignore_ascii_case("RBS")) {
            extra.push("RBS".into());
        }
        let driver = BluefinDriver::new(BluefinConfig {
            link: format!("tcp:{}", twin.local_addr()),
            extra_bplog: extra,
            reconnect_initial: 0.2,
            reconnect_max: 2.0,
            ..cfg
        })
        .map_err(|e| e.message)?
        .with_time_scale(ctx.warp);
        let task = tokio::spawn(twin.run(ctx.shutdown.clone()));
        Ok(TwinPlatform {
            drivers: vec![("bluefin".into(), Arc::new(driver))],
            tasks: vec![task],
            guards: Vec::new(),
        })
    })
}

/// `--platform bluefin` with a fresh control (control granted).
pub fn bluefin() -> TwinSetup {
    bluefin_setup(TwinControl::default(), BluefinConfig::default())
}

/// `kind = "iver"`.
pub fn build_iver(spec: &DriverSpec) -> Result<Arc<dyn Driver>, ConfigError> {
    let cfg: IverConfig = super::registry::parse(spec)?;
    let d = IverDriver::new(cfg).map_err(|e| config_error(spec, e))?;
    Ok(Arc::new(d))
}

/// `--platform iver`: a simulated Iver on a pty (its symlink in the twins' directory) and
/// the real driver opening it as a serial port (`$OSD` requests, `$OMS` courses).
pub fn iver_setup(control: TwinControl, cfg: IverConfig) -> TwinSetup {
    Box::new(move |world: Arc<SimWorld>, ctx: TwinContext| {
        let link = ctx.dir.join("iver");
        let (twin, pair) = IverTwin::open(
            world,
            control,
            IverTwinConfig {
                depth_in_metres: cfg.remote_helm_version >= 5,
                time_scale: ctx.warp,
            },
            link.clone(),
        )
        .map_err(|e| format!("iver twin: {e}"))?;
        let driver = IverDriver::new(IverConfig {
            link: format!("serial:{}:19200", link.display()),
            // Five requests a second of vehicle time: a warped sim's scheduling jitter
            // stays well inside the adapter's nav staleness.
            request_period: cfg.request_period.min(0.2),
            reconnect_initial: 0.2,
            reconnect_max: 2.0,
            ..cfg
        })
        .map_err(|e| e.message)?
        .with_time_scale(ctx.warp);
        let task = tokio::spawn(twin.run(pair, ctx.shutdown.clone()));
        Ok(TwinPlatform {
            drivers: vec![("iver".into(), Arc::new(driver))],
            tasks: vec![task],
            guards: Vec::new(),
        })
    })
}

/// `--platform iver` with a fresh control (Remote Helm accepted).
pub fn iver() -> TwinSetup {
    iver_setup(TwinControl::default(), IverConfig::default())
}

/// `kind = "blueboat"`.
pub fn build_blueboat(spec: &DriverSpec) -> Result<Arc<dyn Driver>, ConfigError> {
    let cfg: BlueBoatConfig = super::registry::parse(spec)?;
    let d = BlueBoatDriver::new(cfg).map_err(|e| config_error(spec, e))?;
    Ok(Arc::new(d))
}

/// `--platform blueboat`: a simulated BlueBoat front seat on UDP 127.0.0.1 and the real
/// driver trading broker v2 frames with it (`DESIRED_THRUST_L/R` from the mixer).
pub fn blueboat_setup(control: TwinControl, cfg: BlueBoatConfig) -> TwinSetup {
    Box::new(move |world: Arc<SimWorld>, ctx: TwinContext| {
        let sock = std::net::UdpSocket::bind(("127.0.0.1", 0))
            .map_err(|e| format!("blueboat twin: {e}"))?;
        let twin = BlueBoatTwin::from_std(
            world,
            control,
            BlueBoatTwinConfig {
                time_scale: ctx.warp,
                ..BlueBoatTwinConfig::default()
            },
            sock,
        )
        .map_err(|e| format!("blueboat twin: {e}"))?;
        let driver = BlueBoatDriver::new(BlueBoatConfig {
            link: format!("udp:127.0.0.1:0>{}", twin.local_addr()),
            ..cfg
        })
        .map_err(|e| e.message)?
        .with_time_scale(ctx.warp);
        let task = tokio::spawn(twin.run(ctx.shutdown.clone()));
        Ok(TwinPlatform {
            drivers: vec![("blueboat".into(), Arc::new(driver))],
            tasks: vec![task],
            guards: Vec::new(),
        })
    })
}

/// `--platform blueboat` with a fresh control.
pub fn blueboat() -> TwinSetup {
    blueboat_setup(TwinControl::default(), BlueBoatConfig::default())
}
