//! The Bluefin's twin (platforms spec §1b): a simulated Huxley, a TCP server on 127.0.0.1
//! driven by the simulated vehicle, written from the spec's description of the SPI.
//!
//! * It acknowledges every payload sentence with `$BFACK` (status 2; 1 for a `$BPRMB`
//!   while the payload has no control), and sends only what was asked for with
//!   `$BPLOG,<id>,ON`: `$BFNVG` and `$BFNVR` at `nav_hz` (5 Hz), `$BFRBS` at 0.5 Hz,
//!   `$BFMIS` every second.
//! * Payload control by the configured hook: with `bfmsc` a `$BFMSC` when control is
//!   granted and `$BFMIS` "Running" while it lasts ("Stopped" when revoked); with
//!   `bfmis_running` only the `$BFMIS` status; with `bfctl` `$BFCTL,<time>,1|0` on every
//!   change and every second.
//! * While the payload has control, a `$BPRMB` heading/depth/speed is handed to the
//!   vehicle's own loops (a stop `$BPRMB` stops it); with no `$BPRMB` for
//!   `command_timeout` the vehicle stops. `$BPABT` stops the vehicle and ends the mission
//!   (`$BFMIS` "Aborted": the payload loses control).
//! * Its [`TwinControl`]: `link` off closes connections and the listening socket;
//!   `control` grants and revokes; `nav` stops the nav sentences; `acting` off ignores
//!   every payload sentence (no ACK, no effect). Every line received is recorded.

use std::collections::HashSet;
use std::net::SocketAddr;
use std::sync::Arc;
use std::time::Duration;

use backseat_protocols::frontseat::spi::{
    Ack, AckStatus, Config as SpiConfig, Decoder, FromVehicle, Item, Mis, Nvg, Nvr, Parsed, Rbs,
    RmbSpeed, RmbSteer, Style, ToVehicle,
};
use backseat_protocols::msg::CourseCommand;
use tokio::io::{AsyncReadExt, AsyncWriteExt};
use tokio::net::{TcpListener, TcpStream};
use tokio::sync::watch;
use tokio::time::Instant;

use super::bluefin::Hook;
use super::control::TwinControl;
use super::twin_util::{listen, period, time_of_day};
use crate::driver::shutdown_signalled;
use crate::twin::{SimVehicle, VehicleState};

/// The twin's settings.
#[derive(Debug, Clone)]
pub struct BluefinTwinConfig {
    /// How the twin grants payload control.
    pub hook: Hook,
    /// Nav sentences per second of vehicle time.
    pub nav_hz: f64,
    /// Stop the vehicle after this long without a `$BPRMB` (vehicle time).
    pub command_timeout: Duration,
    /// Vehicle seconds per wall second.
    pub time_scale: f64,
}

impl Default for BluefinTwinConfig {
    fn default() -> Self {
        BluefinTwinConfig {
            hook: Hook::Bfmsc,
            nav_hz: 5.0,
            command_timeout: Duration::from_secs(5),
            time_scale: 1.0,
        }
    }
}

/// The simulated Huxley.
pub struct BluefinTwin {
    world: Arc<dyn SimVehicle>,
    control: TwinControl,
    cfg: BluefinTwinConfig,
    addr: SocketAddr,
    listener: Option<TcpListener>,
}

impl std::fmt::Debug for BluefinTwin {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("BluefinTwin")
            .field("addr", &self.addr)
            .finish_non_exhaustive()
    }
}

async fn accept(l: Option<&TcpListener>) -> std::io::Result<(TcpStream, SocketAddr)> {
    match l {
        Some(l) => l.accept().await,
        None => std::future::pending().await,
    }
}

impl BluefinTwin {
    /// A twin listening on 127.0.0.1 (a free port).
    pub fn bind(
        world: Arc<dyn SimVehicle>,
        control: TwinControl,
        cfg: BluefinTwinConfig,
    ) -> std::io::Result<BluefinTwin> {
        let listener = listen(SocketAddr::from(([127, 0, 0, 1], 0)))?;
        let addr = listener.local_addr()?;
        Ok(BluefinTwin {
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
                        tracing::warn!(addr = %self.addr, error = %e, "bluefin twin cannot listen again")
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
                    let c = Connection {
                        world: self.world.clone(),
                        control: self.control.clone(),
                        cfg: self.cfg.clone(),
                        logged: HashSet::new(),
                        granted: false,
                        aborted: false,
                        last_rmb: None,
                    };
                    tokio::spawn(c.run(stream, shutdown.clone(), close_tx.subscribe()));
                }
            }
        }
    }
}

struct Connection {
    world: Arc<dyn SimVehicle>,
    control: TwinControl,
    cfg: BluefinTwinConfig,
    logged: HashSet<String>,
    granted: bool,
    aborted: bool,
    last_rmb: Option<Instant>,
}

fn talkers() -> backseat_protocols::frontseat::spi::Talkers {
    SpiConfig::bluefin().talkers
}

fn put(v: FromVehicle, out: &mut Vec<u8>) {
    v.encode(&talkers(), Style::default(), out);
}

impl Connection {
    fn logs(&self, id: &str) -> bool {
        self.logged.contains(id)
    }

    fn nav(&self, s: &VehicleState, out: &mut Vec<u8>) {
        let t = time_of_day(s.time_s);
        if self.logs("NVG") {
            put(
                FromVehicle::Nvg(Nvg {
                    time: t,
                    lat_deg: Some(s.lat_deg),
                    lon_deg: Some(s.lon_deg),
                    quality: Some(1),
                    altitude_m: Some(0.0),
                    depth_m: Some(s.depth_m),
                    heading_deg: Some(s.heading_deg),
                    roll_deg: Some(0.0),
                    pitch_deg: Some(0.0),
                    nav_time: t,
                }),
                out,
            );
        }
        if self.logs("NVR") {
            let (sin, cos) = s.cog_deg.to_radians().sin_cos();
            put(
                FromVehicle::Nvr(Nvr {
                    time: t,
                    east_mps: Some(s.sog_mps * sin),
                    north_mps: Some(s.sog_mps * cos),
                    down_mps: Some(0.0),
                    pitch_rate_dps: Some(0.0),
                    roll_rate_dps: Some(0.0),
                    yaw_rate_dps: Some(s.yaw_rate_dps),
                }),
                out,
            );
        }
    }

    /// The grant sentences for the current state (`announce`: the state just changed).
    fn grant(&self, s: &VehicleState, announce: bool, out: &mut Vec<u8>) {
        let t = time_of_day(s.time_s);
        let status = if self.aborted {
            "Aborted"
        } else if self.granted || self.cfg.hook == Hook::Bfctl {
            // With BFCTL a revoked payload leaves the vehicle running its own mission.
            "Running"
        } else {
            "Stopped"
        };
        if self.cfg.hook == Hook::Bfmsc && self.granted && announce && self.logs("MSC") {
            put(
                FromVehicle::Msc {
                    time: t,
                    text: "payload control".into(),
                },
                out,
            );
        }
        if self.cfg.hook == Hook::Bfctl && self.logs("CTL") {
            put(
                FromVehicle::Ctl {
                    time: t,
                    control: self.granted,
                },
                out,
            );
        }
        if self.logs("MIS") {
            put(
                FromVehicle::Mis(Mis {
                    time: t,
                    mission: "twin.mis".into(),
                    status: status.into(),
                    rest: Vec::new(),
                }),
                out,
            );
        }
    }

    /// Handle one payload sentence; append the replies.
    fn on_payload(&mut self, p: &ToVehicle, out: &mut Vec<u8>) {
        let s = self.world.state();
        let t = time_of_day(s.time_s);
        let mut status = AckStatus::Done;
        let mut description = String::new();
        let mut announce = false;
        match p {
            ToVehicle::Log { id, on } => {
                let was = self.logs("MSC") || self.logs("CTL");
                if *on {
                    self.logged.insert(id.clone());
                } else {
                    self.logged.remove(id);
                }
                announce = !was && (self.logs("MSC") || self.logs("CTL") || self.logs("MIS"));
            }
            ToVehicle::Rmb(m) => {
                if !self.granted {
                    status = AckStatus::Failed;
                    description = "payload does not have control".into();
                } else if m.is_stop() || m.speed_kind == RmbSpeed::Rpm && m.speed == 0.0 {
                    self.world.set_course(None);
                    self.last_rmb = Some(Instant::now());
                } else if m.steer_kind == RmbSteer::Heading && m.speed_kind == RmbSpeed::Speed {
                    self.world.set_course(Some(CourseCommand {
                        heading_deg: m.steer,
                        speed_mps: m.speed,
                        depth_m: Some(m.vertical),
                    }));
                    self.last_rmb = Some(Instant::now());
                } else {
                    status = AckStatus::Invalid;
                    description = "only heading, depth and speed are simulated".into();
                }
            }
            ToVehicle::Abt { .. } => {
                self.world.set_course(None);
                self.aborted = true;
                self.granted = false;
                announce = true;
            }
            _ => {}
        }
        if self.logs("ACK") {
            put(
                FromVehicle::Ack(Ack {
                    time: t,
                    acked: p.kind().into(),
                    acked_time: payload_time(p),
                    behavior_id: None,
                    status,
                    future: String::new(),
                    description,
                }),
                out,
            );
        }
        if announce {
            self.grant(&s, true, out);
        }
    }

    async fn run(
        mut self,
        mut stream: TcpStream,
        mut shutdown: watch::Receiver<bool>,
        mut close: watch::Receiver<u64>,
    ) {
        let mut decoder = Decoder::new(SpiConfig::bluefin());
        let mut flags = self.control.subscribe();
        let scale = self.cfg.time_scale;
        let mut nav = tokio::time::interval(period(self.cfg.nav_hz, scale));
        let mut slow = tokio::time::interval(period(1.0, scale));
        let mut battery = tokio::time::interval(period(0.5, scale));
        let timeout = self.cfg.command_timeout.div_f64(scale.max(1e-6));
        let mut buf = vec![0u8; 4096];
        let mut out = Vec::with_capacity(1024);
        self.granted = flags.borrow().control;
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
                    if f.control != self.granted {
                        self.granted = f.control;
                        if self.granted {
                            self.aborted = false;
                        } else {
                            // The vehicle takes its mission back and holds still.
                            self.world.set_course(None);
                        }
                        self.grant(&self.world.state(), true, &mut out);
                    }
                }
                _ = nav.tick() => {
                    if flags.borrow().nav {
                        self.nav(&self.world.state(), &mut out);
                    }
                }
                _ = battery.tick() => {
                    if self.logs("RBS") {
                        let s = self.world.state();
                        let v = Some(s.battery_v);
                        put(FromVehicle::Rbs(Rbs::Short { time: time_of_day(s.time_s), volts: [v, v, v], spare: Some(0.0) }), &mut out);
                    }
                }
                _ = slow.tick() => {
                    self.grant(&self.world.state(), false, &mut out);
                    if self.last_rmb.is_some_and(|t| t.elapsed() > timeout) {
                        self.world.set_course(None);
                        self.last_rmb = None;
                    }
                }
                r = stream.read(&mut buf) => {
                    let n = match r {
                        Ok(0) | Err(_) => return,
                        Ok(n) => n,
                    };
                    decoder.push(&buf[..n]);
                    let acting = flags.borrow().acting;
                    let mut got = Vec::new();
                    while let Some(item) = decoder.next_item() {
                        match item {
                            Item::Parsed(Parsed::Payload(p)) => got.push(p),
                            Item::Parsed(other) => self.control.record(format!("{other:?}")),
                            Item::Rejected { raw, .. } => self.control.record(String::from_utf8_lossy(raw).into_owned()),
                        }
                    }
                    for p in got {
                        let mut line = Vec::new();
                        p.encode(&talkers(), &mut line);
                        self.control.record(String::from_utf8_lossy(line.trim_ascii_end()).into_owned());
                        if acting {
                            self.on_payload(&p, &mut out);
                        }
                    }
                }
            }
            if !out.is_empty() && stream.write_all(&out).await.is_err() {
                return;
            }
        }
    }
}

fn payload_time(p: &ToVehicle) -> Option<backseat_protocols::nmea0183::Time> {
    match p {
        ToVehicle::Sts { time, .. }
        | ToVehicle::Trm { time }
        | ToVehicle::Boy { time }
        | ToVehicle::Sil { time, .. }
        | ToVehicle::Rce { time, .. }
        | ToVehicle::Abt { time, .. }
        | ToVehicle::Smc { time, .. }
        | ToVehicle::Dcl { time, .. }
        | ToVehicle::Tmr { time, .. } => *time,
        ToVehicle::Rmb(m) => m.time,
        ToVehicle::Ctd(c) => c.time,
        _ => None,
    }
}
