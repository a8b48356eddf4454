//! The Heron's twin (platforms spec §1a): a simulated Clearpath Heron, a TCP server on
//! 127.0.0.1 speaking what `heron_nmea` speaks, driven by the simulated vehicle.
//!
//! * It writes `$CPNVG` and `$CPNVR` at `nav_hz` (5 Hz), the GPS's `$GPRMC` and `$GPGGA`
//!   beside them, `$CPRBS` at `battery_hz` (0.5 Hz, heron_nmea's five-field layout) and
//!   `$CPRCS` at 1 Hz and on every change, with unpadded degrees as heron_nmea's
//!   formatter writes them. Every client that connects gets the full stream.
//! * It reads `$PYDIR` (thrust to the vehicle's two thrusters, the vehicle's own loops
//!   off) and `$PYDEV` (a course for the vehicle's own loops), checksums ignored as the
//!   Heron's parser ignores them. With no command for `command_timeout` the thrusters
//!   stop.
//! * Its [`TwinControl`]: `link` off closes every connection and the listening socket
//!   (the driver is refused until it is back, on the same port); `control` off puts the
//!   RC transmitter in charge (`$CPRCS` mode 3; commands are then ignored and the vehicle
//!   held); `nav` off stops the nav and GPS sentences; `acting` off ignores commands.
//!   Every line received is recorded.

use std::net::SocketAddr;
use std::sync::Arc;
use std::time::Duration;

use backseat_protocols::frontseat::spi::{
    Config as SpiConfig, Decoder, FromVehicle, Item, Nvg, Nvr, Parsed, Rbs, Rcs, Style, ToVehicle,
};
use backseat_protocols::msg::{CourseCommand, ThrustCommand};
use backseat_protocols::nmea0183::{ChecksumPolicy, FaaMode, Gga, GgaQuality, Rmc, Status, Talker};
use tokio::io::{AsyncReadExt, AsyncWriteExt};
use tokio::net::{TcpListener, TcpStream};
use tokio::sync::watch;
use tokio::time::Instant;

use super::common::KNOT_MPS;
use super::control::TwinControl;
use super::twin_util::{date_of, listen, period, time_of_day};
use crate::driver::shutdown_signalled;
use crate::twin::{SimVehicle, VehicleState};

/// The twin's settings.
#[derive(Debug, Clone)]
pub struct HeronTwinConfig {
    /// Nav (and GPS) sentences per second of vehicle time.
    pub nav_hz: f64,
    /// Battery sentences per second.
    pub battery_hz: f64,
    /// Write the GPS's RMC and GGA too.
    pub gps: bool,
    /// Stop the thrusters when no command came for this long (vehicle time).
    pub command_timeout: Duration,
    /// Vehicle seconds per wall second (`backseat sim --warp`).
    pub time_scale: f64,
}

impl Default for HeronTwinConfig {
    fn default() -> Self {
        HeronTwinConfig {
            nav_hz: 5.0,
            battery_hz: 0.5,
            gps: true,
            command_timeout: Duration::from_secs(1),
            time_scale: 1.0,
        }
    }
}

/// The simulated Heron.
pub struct HeronTwin {
    world: Arc<dyn SimVehicle>,
    control: TwinControl,
    cfg: HeronTwinConfig,
    addr: SocketAddr,
    listener: Option<TcpListener>,
}

impl std::fmt::Debug for HeronTwin {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("HeronTwin")
            .field("addr", &self.addr)
            .finish_non_exhaustive()
    }
}

impl HeronTwin {
    /// A twin listening on 127.0.0.1 (a free port).
    pub fn bind(
        world: Arc<dyn SimVehicle>,
        control: TwinControl,
        cfg: HeronTwinConfig,
    ) -> std::io::Result<HeronTwin> {
        let listener = listen(SocketAddr::from(([127, 0, 0, 1], 0)))?;
        let addr = listener.local_addr()?;
        Ok(HeronTwin {
            world,
            control,
            cfg,
            addr,
            listener: Some(listener),
        })
    }

    /// Where the driver connects (`tcp:ADDR`).
    pub fn local_addr(&self) -> SocketAddr {
        self.addr
    }

    /// Serve until `shutdown`.
    pub async fn run(mut self, mut shutdown: watch::Receiver<bool>) {
        let mut flags = self.control.subscribe();
        let (close_tx, _) = watch::channel(0u64);
        let mut generation = 0u64;
        loop {
            let link = flags.borrow_and_update().link;
            if link && self.listener.is_none() {
                match listen(self.addr) {
                    Ok(l) => self.listener = Some(l),
                    Err(e) => {
                        tracing::warn!(addr = %self.addr, error = %e, "heron twin cannot listen again")
                    }
                }
            }
            if !link {
                self.listener = None;
                generation += 1;
                close_tx.send_replace(generation);
            }
            tokio::select! {
                _ = shutdown_signalled(&mut shutdown) => return,
                r = flags.changed() => if r.is_err() { return },
                Ok((stream, _)) = accept(self.listener.as_ref()) => {
                    let _ = stream.set_nodelay(true);
                    self.control.connected();
                    tokio::spawn(connection(
                        stream,
                        self.world.clone(),
                        self.control.clone(),
                        self.cfg.clone(),
                        shutdown.clone(),
                        close_tx.subscribe(),
                    ));
                }
            }
        }
    }
}

async fn accept(l: Option<&TcpListener>) -> std::io::Result<(TcpStream, SocketAddr)> {
    match l {
        Some(l) => l.accept().await,
        None => std::future::pending().await,
    }
}

fn nav_lines(s: &VehicleState, gps: bool, out: &mut Vec<u8>) {
    let t = time_of_day(s.time_s);
    let talkers = SpiConfig::heron().talkers;
    let style = Style { pad_coords: false };
    FromVehicle::Nvg(Nvg {
        time: t,
        lat_deg: Some(s.lat_deg),
        lon_deg: Some(s.lon_deg),
        quality: Some(1),
        altitude_m: None,
        depth_m: None,
        heading_deg: Some(s.heading_deg),
        roll_deg: Some(0.0),
        pitch_deg: Some(0.0),
        nav_time: t,
    })
    .encode(&talkers, style, out);
    let (sin, cos) = s.cog_deg.to_radians().sin_cos();
    FromVehicle::Nvr(Nvr {
        time: t,
        east_mps: Some(s.sog_mps * sin),
        north_mps: Some(s.sog_mps * cos),
        down_mps: Some(0.0),
        pitch_rate_dps: Some(0.0),
        roll_rate_dps: Some(0.0),
        yaw_rate_dps: Some(s.yaw_rate_dps),
    })
    .encode(&talkers, style, out);
    if gps {
        let mut r = Rmc::new(Talker::GP);
        r.time = t;
        r.status = Some(Status::Valid);
        r.lat_deg = Some(s.lat_deg);
        r.lon_deg = Some(s.lon_deg);
        r.sog_kn = Some(s.sog_mps / KNOT_MPS);
        r.cog_deg = Some(s.cog_deg);
        r.date = date_of(s.time_s);
        r.mode = Some(FaaMode::Autonomous);
        r.encode(out);
        let mut g = Gga::new(Talker::GP);
        g.time = t;
        g.lat_deg = Some(s.lat_deg);
        g.lon_deg = Some(s.lon_deg);
        g.quality = Some(GgaQuality::Gps);
        g.satellites = Some(12);
        g.hdop = Some(0.8);
        g.altitude_m = Some(0.0);
        g.geoid_separation_m = Some(0.0);
        g.encode(out);
    }
}

async fn connection(
    mut stream: TcpStream,
    world: Arc<dyn SimVehicle>,
    control: TwinControl,
    cfg: HeronTwinConfig,
    mut shutdown: watch::Receiver<bool>,
    mut close: watch::Receiver<u64>,
) {
    let talkers = SpiConfig::heron().talkers;
    let mut decoder = Decoder::new(SpiConfig {
        checksum: ChecksumPolicy::Ignore,
        ..SpiConfig::heron()
    });
    let mut flags = control.subscribe();
    let mut nav = tokio::time::interval(period(cfg.nav_hz, cfg.time_scale));
    let mut battery = tokio::time::interval(period(cfg.battery_hz, cfg.time_scale));
    let mut rc = tokio::time::interval(period(1.0, cfg.time_scale));
    let timeout = cfg.command_timeout.div_f64(cfg.time_scale.max(1e-6));
    let mut check = tokio::time::interval(timeout / 4);
    let mut last_cmd: Option<Instant> = None;
    let mut buf = vec![0u8; 4096];
    let mut out = Vec::with_capacity(1024);
    let mut rc_active = !flags.borrow().control;
    close.borrow_and_update();
    loop {
        out.clear();
        tokio::select! {
            _ = shutdown_signalled(&mut shutdown) => return,
            _ = close.changed() => return,
            r = flags.changed() => {
                if r.is_err() {
                    return;
                }
                let f = flags.borrow_and_update().clone();
                if !f.link {
                    return;
                }
                if rc_active == f.control {
                    rc_active = !f.control;
                    if rc_active {
                        // The person with the transmitter holds the vehicle.
                        world.set_thrust(&ThrustCommand::default());
                        last_cmd = None;
                    }
                    rcs(&world.state(), rc_active, &mut out);
                }
            }
            _ = nav.tick() => {
                if flags.borrow().nav {
                    nav_lines(&world.state(), cfg.gps, &mut out);
                }
            }
            _ = battery.tick() => {
                let s = world.state();
                let v = Some(s.battery_v);
                FromVehicle::Rbs(Rbs::Short { time: time_of_day(s.time_s), volts: [v, v, v], spare: Some(0.0) })
                    .encode(&talkers, Style { pad_coords: false }, &mut out);
            }
            _ = rc.tick() => rcs(&world.state(), rc_active, &mut out),
            _ = check.tick() => {
                if last_cmd.is_some_and(|t| t.elapsed() > timeout) {
                    world.set_thrust(&ThrustCommand::default());
                    last_cmd = None;
                }
            }
            r = stream.read(&mut buf) => {
                let n = match r {
                    Ok(0) | Err(_) => return,
                    Ok(n) => n,
                };
                decoder.push(&buf[..n]);
                let f = flags.borrow().clone();
                while let Some(item) = decoder.next_item() {
                    let (raw, parsed) = match item {
                        Item::Parsed(p) => (None, Some(p)),
                        Item::Rejected { raw, .. } => (Some(raw), None),
                    };
                    if let Some(raw) = raw {
                        control.record(String::from_utf8_lossy(raw).into_owned());
                        continue;
                    }
                    let Some(p) = parsed else { continue };
                    let mut line = Vec::new();
                    match &p {
                        Parsed::Payload(c) => c.encode(&talkers, &mut line),
                        Parsed::Vehicle(v) => v.encode(&talkers, Style::default(), &mut line),
                        Parsed::Nmea(s) => s.encode(&mut line),
                    }
                    control.record(String::from_utf8_lossy(line.trim_ascii_end()).into_owned());
                    if !f.acting || rc_active {
                        continue;
                    }
                    match p {
                        Parsed::Payload(ToVehicle::Dir { left_pct, right_pct }) => {
                            world.set_thrust(&ThrustCommand {
                                thrusters: vec![left_pct / 100.0, right_pct / 100.0],
                                rudders: Vec::new(),
                            });
                            last_cmd = Some(Instant::now());
                        }
                        Parsed::Payload(ToVehicle::Dev { heading_deg, speed_mps }) => {
                            world.set_course(Some(CourseCommand { heading_deg, speed_mps, depth_m: None }));
                            last_cmd = Some(Instant::now());
                        }
                        _ => {}
                    }
                }
            }
        }
        if !out.is_empty() && stream.write_all(&out).await.is_err() {
            return;
        }
    }
}

fn rcs(s: &VehicleState, rc_active: bool, out: &mut Vec<u8>) {
    FromVehicle::Rcs(Rcs {
        time: time_of_day(s.time_s),
        mode: Some(if rc_active { 3 } else { 0 }),
        throttle_pwm: Some(1500.0),
        rotation_pwm: Some(1500.0),
        enable: Some(u32::from(rc_active)),
    })
    .encode(
        &SpiConfig::heron().talkers,
        Style { pad_coords: false },
        out,
    );
}
