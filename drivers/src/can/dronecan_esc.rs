//! The DroneCAN ESC driver (platforms spec §2.1, §1e): kind `dronecan`. It drives the
//! vehicle's thrusters through DroneCAN ESCs (VESCs in "UAVCAN" mode included) and
//! reports what they say.
//!
//! ```toml
//! [[driver]]
//! name = "escs"
//! kind = "dronecan"
//! link = "socketcan:can0"      # or "slcan:/dev/ttyACM0:115200", "bus:NAME"
//! bitrate = 1000000            # the CAN bitrate an SLCAN adapter is set to
//! node_id = 100                # our node id, 1–127
//! esc_indices = [0, 1]         # thruster i is ESC index esc_indices[i]
//! actuator_ids = []            # rudder i is actuator actuator_ids[i] (ArrayCommand)
//! rate_hz = 50                 # RawCommand refresh
//! timeout = 1.0                # s: an ESC silent this long is a fault
//! stop_on_silent = true        # ... and the safety core leaves COMMAND (see `esc`)
//! arming = false               # broadcast safety.ArmingStatus (armed while commanding)
//! reversible = true            # negative thrust is reverse (else 0)
//! command_timeout = 0.5        # s: an older setpoint is a stop
//! report_hz = 10               # THRUSTER_<i>_* at most this often per thruster
//! ```
//!
//! Out: one `esc.RawCommand` at `rate_hz`, and at once whenever the setpoint changes,
//! covering ESC indices 0…max(`esc_indices`) (unconfigured indices get 0), with the
//! thruster's −1…1 as −8191…8191; an `actuator.ArrayCommand` (unitless, −1…1) for the
//! rudders when `actuator_ids` is set; our `protocol.NodeStatus` at 1 Hz (health WARNING
//! while an ESC is silent); with `arming`, `safety.ArmingStatus` at 5 Hz (FULLY_ARMED
//! while the setpoint is thrust, DISARMED otherwise). A stop is all zeros. At shutdown
//! the driver sends one last zero command (and DISARMED).
//!
//! In: `esc.Status` from any node, matched to a thruster by its `esc_index`, becomes
//! [`Reading::Thruster`] (RPM, V, A, °C, error count, power %); ESC nodes' NodeStatus is
//! counted. Silent ESCs are handled by [`super::esc::EscHealth`]. Link failures end the
//! session and [`reconnecting`] reopens the link with backoff.

use std::sync::Arc;
use std::time::Duration;

use arrayvec::ArrayVec;
use backseat_protocols::can::CanFrame;
use backseat_protocols::dronecan::types::actuator::Command as ActuatorCommand;
use backseat_protocols::dronecan::types::{
    ArmingStatus, ArrayCommand, EscStatus, Health, Mode, NodeStatus, RawCommand,
};
use backseat_protocols::dronecan::{
    encode_message, DataType, NodeId, Priority, Reassembler, Received, RxConfig, RxReject,
    TransferId,
};
use backseat_protocols::msg::{LinkHealth, Reading, Setpoint, ThrusterStatus};
use backseat_protocols::slcan::Bitrate;
use serde::Deserialize;
use tokio::time::{Instant, MissedTickBehavior};

use super::esc::{rate, scale, seconds, EscConfigError, EscHealth};
use super::{open, AnyCanLink, CanError, CanLink, CanLinkConfig};
use crate::backoff::{reconnecting, BackoffConfig, Session, SessionEnd};
use crate::driver::{shutdown_signalled, Accepts, Driver, DriverError, DriverIo, DriverTask};

/// The `[[driver]]` table of kind `dronecan`, as written.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawDroneCanConfig {
    /// The CAN link.
    pub link: String,
    /// CAN bitrate, bit/s (SLCAN links).
    #[serde(default = "default_bitrate")]
    pub bitrate: u32,
    /// Our node id.
    #[serde(default = "default_node_id")]
    pub node_id: u8,
    /// ESC index of each thruster.
    #[serde(default = "default_escs")]
    pub esc_indices: Vec<u8>,
    /// Actuator id of each rudder.
    #[serde(default)]
    pub actuator_ids: Vec<u8>,
    /// Command rate, Hz.
    #[serde(default = "default_rate")]
    pub rate_hz: f64,
    /// ESC silence timeout, s.
    #[serde(default = "default_timeout")]
    pub timeout: f64,
    /// Leave COMMAND while an ESC is silent.
    #[serde(default = "yes")]
    pub stop_on_silent: bool,
    /// Broadcast ArmingStatus.
    #[serde(default)]
    pub arming: bool,
    /// Allow reverse.
    #[serde(default = "yes")]
    pub reversible: bool,
    /// Setpoint staleness, s.
    #[serde(default = "default_command_timeout")]
    pub command_timeout: f64,
    /// Thruster readings rate, Hz.
    #[serde(default = "default_report")]
    pub report_hz: f64,
    /// Transfer priority, 0 (highest) – 31.
    #[serde(default = "default_priority")]
    pub priority: u8,
}

fn default_bitrate() -> u32 {
    1_000_000
}
fn default_node_id() -> u8 {
    100
}
fn default_escs() -> Vec<u8> {
    vec![0, 1]
}
fn default_rate() -> f64 {
    50.0
}
fn default_timeout() -> f64 {
    1.0
}
fn yes() -> bool {
    true
}
fn default_command_timeout() -> f64 {
    0.5
}
fn default_report() -> f64 {
    10.0
}
fn default_priority() -> u8 {
    Priority::DEFAULT.get()
}

/// The validated config.
#[derive(Debug, Clone)]
pub struct DroneCanConfig {
    /// The CAN link.
    pub link: CanLinkConfig,
    /// SLCAN bitrate.
    pub bitrate: Bitrate,
    /// Our node id.
    pub node_id: NodeId,
    /// Transfer priority.
    pub priority: Priority,
    /// ESC index of each thruster.
    pub esc_indices: Vec<u8>,
    /// Actuator id of each rudder.
    pub actuator_ids: Vec<u8>,
    /// Between commands.
    pub period: Duration,
    /// ESC silence timeout.
    pub timeout: Duration,
    /// Leave COMMAND while an ESC is silent.
    pub stop_on_silent: bool,
    /// Broadcast ArmingStatus.
    pub arming: bool,
    /// Allow reverse.
    pub reversible: bool,
    /// Setpoint staleness.
    pub command_timeout: Duration,
    /// Between thruster readings of one thruster.
    pub report_period: Duration,
    /// Reconnect backoff.
    pub backoff: BackoffConfig,
}

impl RawDroneCanConfig {
    /// Validate.
    pub fn validate(self) -> Result<DroneCanConfig, EscConfigError> {
        let link = self
            .link
            .parse::<CanLinkConfig>()
            .map_err(|e| EscConfigError::new("link", &self.link, e.reason))?;
        let bitrate = Bitrate::from_bps(self.bitrate).ok_or_else(|| {
            EscConfigError::new("bitrate", self.bitrate, "not an SLCAN bitrate (10k…1M)")
        })?;
        let node_id = NodeId::new(self.node_id)
            .ok_or_else(|| EscConfigError::new("node_id", self.node_id, "must be 1…127"))?;
        let priority = Priority::new(self.priority)
            .ok_or_else(|| EscConfigError::new("priority", self.priority, "must be 0…31"))?;
        if self.esc_indices.is_empty() && self.actuator_ids.is_empty() {
            return Err(EscConfigError::new(
                "esc_indices",
                "[]",
                "no ESC and no actuator to drive",
            ));
        }
        for (i, &e) in self.esc_indices.iter().enumerate() {
            if usize::from(e) >= backseat_protocols::dronecan::types::esc::MAX_ESCS {
                return Err(EscConfigError::new(
                    "esc_indices",
                    e,
                    "ESC indices are 0…19",
                ));
            }
            if self.esc_indices[..i].contains(&e) {
                return Err(EscConfigError::new("esc_indices", e, "listed twice"));
            }
        }
        if self.actuator_ids.len() > backseat_protocols::dronecan::types::actuator::MAX_COMMANDS {
            return Err(EscConfigError::new(
                "actuator_ids",
                self.actuator_ids.len(),
                "at most 15 actuators",
            ));
        }
        Ok(DroneCanConfig {
            link,
            bitrate,
            node_id,
            priority,
            esc_indices: self.esc_indices,
            actuator_ids: self.actuator_ids,
            period: rate("rate_hz", self.rate_hz, 1.0, 400.0)?,
            timeout: seconds("timeout", self.timeout)?,
            stop_on_silent: self.stop_on_silent,
            arming: self.arming,
            reversible: self.reversible,
            command_timeout: seconds("command_timeout", self.command_timeout)?,
            report_period: rate("report_hz", self.report_hz, 0.1, 1000.0)?,
            backoff: BackoffConfig::default(),
        })
    }
}

impl DroneCanConfig {
    /// A config for `link` with every default (tests, twins).
    pub fn new(link: CanLinkConfig) -> DroneCanConfig {
        RawDroneCanConfig {
            link: link.to_string(),
            bitrate: default_bitrate(),
            node_id: default_node_id(),
            esc_indices: default_escs(),
            actuator_ids: Vec::new(),
            rate_hz: default_rate(),
            timeout: default_timeout(),
            stop_on_silent: true,
            arming: false,
            reversible: true,
            command_timeout: default_command_timeout(),
            report_hz: default_report(),
            priority: default_priority(),
        }
        .validate()
        // The defaults are valid, and `link` came from a valid config.
        .unwrap_or_else(|e| unreachable!("default DroneCAN config: {e}"))
    }
}

/// Encodes our transfers, keeping one transfer id per data type.
#[derive(Debug)]
pub struct Encoder {
    node: NodeId,
    priority: Priority,
    tids: Vec<(u16, TransferId)>,
    buf: Vec<u8>,
}

impl Encoder {
    /// An encoder for transfers from `node`.
    pub fn new(node: NodeId, priority: Priority) -> Encoder {
        Encoder {
            node,
            priority,
            tids: Vec::new(),
            buf: vec![0; 128],
        }
    }

    /// Append the frames of one message transfer of `msg` to `out`.
    pub fn encode<T: DataType>(&mut self, msg: &T, out: &mut Vec<CanFrame>) {
        let tid = match self.tids.iter_mut().find(|(t, _)| *t == T::TYPE_ID) {
            Some((_, tid)) => {
                let now = *tid;
                *tid = tid.next();
                now
            }
            None => {
                self.tids.push((T::TYPE_ID, TransferId::ZERO.next()));
                TransferId::ZERO
            }
        };
        if self.buf.len() < T::MAX_BYTES {
            self.buf.resize(T::MAX_BYTES, 0);
        }
        // Our messages always serialise (bounded arrays, saturating fields) and are
        // never anonymous, so encoding cannot fail; a failure would only drop a frame.
        match encode_message(msg, self.priority, self.node, tid, &mut self.buf) {
            Ok(frames) => out.extend(frames),
            Err(e) => tracing::error!(error = %e, "{} did not encode", T::NAME),
        }
    }
}

/// The RawCommand for `sp`: ESC `esc_indices[i]` gets thruster `i`.
pub fn raw_command(sp: &Setpoint, esc_indices: &[u8], reversible: bool) -> RawCommand {
    let n = esc_indices
        .iter()
        .map(|&e| usize::from(e) + 1)
        .max()
        .unwrap_or(0);
    let mut cmd: ArrayVec<i16, 20> = (0..n).map(|_| 0).collect();
    if let Setpoint::Thrust(t) = sp {
        for (i, &e) in esc_indices.iter().enumerate() {
            let v = t.thrusters.get(i).copied().unwrap_or(0.0);
            // scale() bounds the value to ±8191, which fits i16.
            cmd[usize::from(e)] = scale(v, f64::from(RawCommand::MAX), reversible) as i16;
        }
    }
    RawCommand { cmd }
}

/// The ArrayCommand for `sp`'s rudders: actuator `actuator_ids[i]` gets rudder `i`.
pub fn rudder_command(sp: &Setpoint, actuator_ids: &[u8]) -> ArrayCommand {
    let mut commands = ArrayVec::new();
    for (i, &id) in actuator_ids.iter().take(commands.capacity()).enumerate() {
        let v = match sp {
            Setpoint::Thrust(t) => t.rudders.get(i).copied().unwrap_or(0.0),
            _ => 0.0,
        };
        commands.push(ActuatorCommand {
            actuator_id: id,
            command_type: ActuatorCommand::COMMAND_TYPE_UNITLESS,
            command_value: scale(v, 1e4, true) as f32 / 1e4,
        });
    }
    ArrayCommand { commands }
}

/// The `dronecan` driver.
#[derive(Debug, Clone)]
pub struct DroneCanEsc {
    cfg: Arc<DroneCanConfig>,
}

impl DroneCanEsc {
    /// A driver with `cfg`.
    pub fn new(cfg: DroneCanConfig) -> DroneCanEsc {
        DroneCanEsc { cfg: Arc::new(cfg) }
    }

    /// Its config.
    pub fn config(&self) -> &DroneCanConfig {
        &self.cfg
    }
}

impl Driver for DroneCanEsc {
    fn kind(&self) -> &'static str {
        "dronecan"
    }

    fn describe(&self) -> String {
        format!(
            "{} node {} escs {:?}",
            self.cfg.link, self.cfg.node_id, self.cfg.esc_indices
        )
    }

    fn accepts(&self) -> Accepts {
        Accepts::Thrust
    }

    fn start(&self, io: DriverIo) -> DriverTask {
        let cfg = self.cfg.clone();
        Box::pin(async move {
            let mut io = io;
            let mut s = EscSession::new(cfg.clone(), &io.name);
            s.escs.starting(&io).await?;
            reconnecting(&mut io, cfg.backoff, &mut s).await
        })
    }
}

/// One driver's connect-and-run cycle.
#[derive(Debug)]
pub struct EscSession {
    cfg: Arc<DroneCanConfig>,
    escs: EscHealth,
    enc: Encoder,
    started: Instant,
    out: Vec<CanFrame>,
    last_report: Vec<Option<Instant>>,
}

impl EscSession {
    /// A session for the driver called `name`.
    pub fn new(cfg: Arc<DroneCanConfig>, name: &str) -> EscSession {
        let labels = cfg
            .esc_indices
            .iter()
            .enumerate()
            .map(|(i, e)| format!("esc {e} (thruster {i})"))
            .collect();
        EscSession {
            escs: EscHealth::new(name, labels, cfg.timeout, cfg.stop_on_silent),
            enc: Encoder::new(cfg.node_id, cfg.priority),
            started: Instant::now(),
            out: Vec::new(),
            last_report: vec![None; cfg.esc_indices.len()],
            cfg,
        }
    }

    async fn flush(
        &mut self,
        link: &mut impl CanLink,
        health: &mut LinkHealth,
    ) -> Result<(), CanError> {
        for f in self.out.drain(..) {
            link.transmit(&f).await?;
            health.tx += 1;
        }
        Ok(())
    }

    async fn send_command(
        &mut self,
        link: &mut impl CanLink,
        sp: &Setpoint,
        health: &mut LinkHealth,
    ) -> Result<(), CanError> {
        if !self.cfg.esc_indices.is_empty() {
            let raw = raw_command(sp, &self.cfg.esc_indices, self.cfg.reversible);
            self.enc.encode(&raw, &mut self.out);
        }
        if !self.cfg.actuator_ids.is_empty() {
            let a = rudder_command(sp, &self.cfg.actuator_ids);
            self.enc.encode(&a, &mut self.out);
        }
        self.flush(link, health).await
    }

    async fn send_arming(
        &mut self,
        link: &mut impl CanLink,
        sp: &Setpoint,
        health: &mut LinkHealth,
    ) -> Result<(), CanError> {
        let s = match sp {
            Setpoint::Thrust(_) => ArmingStatus::FULLY_ARMED,
            _ => ArmingStatus::DISARMED,
        };
        self.enc.encode(&s, &mut self.out);
        self.flush(link, health).await
    }

    async fn send_node_status(
        &mut self,
        link: &mut impl CanLink,
        health: &mut LinkHealth,
    ) -> Result<(), CanError> {
        let fresh = self.escs.status().0;
        let s = NodeStatus {
            uptime_sec: u32::try_from(self.started.elapsed().as_secs()).unwrap_or(u32::MAX),
            health: if fresh { Health::Ok } else { Health::Warning },
            mode: Mode::Operational,
            sub_mode: 0,
            vendor_specific_status_code: 0,
        };
        self.enc.encode(&s, &mut self.out);
        self.flush(link, health).await
    }

    async fn on_status(&mut self, s: EscStatus, io: &DriverIo) {
        let Some(i) = self.cfg.esc_indices.iter().position(|&e| e == s.esc_index) else {
            return;
        };
        self.escs.seen(i);
        let now = Instant::now();
        if self.last_report[i].is_some_and(|t| now.duration_since(t) < self.cfg.report_period) {
            return;
        }
        self.last_report[i] = Some(now);
        let t = ThrusterStatus {
            index: u8::try_from(i).unwrap_or(u8::MAX),
            rpm: Some(f64::from(s.rpm)),
            voltage_v: Some(f64::from(s.voltage)),
            current_a: Some(f64::from(s.current)),
            temp_c: Some(f64::from(s.temperature) - 273.15),
            error_count: Some(s.error_count),
            power_pct: Some(f64::from(s.power_rating_pct)),
        };
        let _ = io.readings.send(Reading::Thruster(t)).await;
    }

    /// Stop the ESCs (best effort) on the way out.
    async fn send_stop(&mut self, link: &mut impl CanLink, health: &mut LinkHealth) {
        let _ = self.send_command(link, &Setpoint::Stop, health).await;
        if self.cfg.arming {
            let _ = self.send_arming(link, &Setpoint::Stop, health).await;
        }
    }

    /// Run on an open link until it fails or shutdown (generic over the link, so tests
    /// and benchmarks may hand it any [`CanLink`]).
    pub async fn run_on(
        &mut self,
        mut link: impl CanLink,
        io: &mut DriverIo,
        health: &mut LinkHealth,
    ) -> SessionEnd {
        let t0 = Instant::now();
        let mut rx = Reassembler::new(RxConfig::default());
        rx.accept::<EscStatus>();
        rx.accept::<NodeStatus>();
        self.escs.reset();
        let every = |d: Duration| {
            let mut i = tokio::time::interval(d);
            i.set_missed_tick_behavior(MissedTickBehavior::Delay);
            i
        };
        let mut cmd = every(self.cfg.period);
        let mut node = every(Duration::from_secs(1));
        let mut arm = every(Duration::from_millis(200));
        let mut check = every(Duration::from_millis(100));
        let mut link_report = every(Duration::from_secs(1));
        // Shutdown, signalled or seen as the daemon's end of a channel gone, leaves the
        // loop to the stop below; only a lost link returns from inside it.
        'session: loop {
            let r: Result<(), CanError> = tokio::select! {
                biased;
                _ = shutdown_signalled(&mut io.shutdown) => break 'session,
                r = io.setpoint.changed() => {
                    if r.is_err() {
                        break 'session;
                    }
                    let sp = io.setpoint.current(self.cfg.command_timeout);
                    self.send_command(&mut link, &sp, health).await
                }
                _ = cmd.tick() => {
                    let sp = io.setpoint.current(self.cfg.command_timeout);
                    self.send_command(&mut link, &sp, health).await
                }
                _ = node.tick() => self.send_node_status(&mut link, health).await,
                _ = arm.tick(), if self.cfg.arming => {
                    let sp = io.setpoint.current(self.cfg.command_timeout);
                    self.send_arming(&mut link, &sp, health).await
                }
                _ = check.tick() => {
                    rx.expire(t0.elapsed());
                    if self.escs.report(io).await.is_err() {
                        break 'session;
                    }
                    Ok(())
                }
                _ = link_report.tick() => {
                    health.rx_errors += link.take_rx_errors();
                    if io.readings.send(Reading::Link(health.clone())).await.is_err() {
                        break 'session;
                    }
                    Ok(())
                }
                f = link.receive() => match f {
                    Ok(f) => {
                        let status = match rx.push(&f, t0.elapsed()) {
                            Received::Transfer(t) => {
                                health.rx_ok += 1;
                                if t.is::<EscStatus>() {
                                    match t.decode::<EscStatus>() {
                                        Ok(s) => Some(s),
                                        Err(_) => {
                                            health.rx_errors += 1;
                                            None
                                        }
                                    }
                                } else {
                                    None
                                }
                            }
                            Received::Pending => None,
                            Received::Dropped(
                                RxReject::NotAccepted { .. }
                                | RxReject::NotForUs { .. }
                                | RxReject::StandardId
                                | RxReject::RemoteFrame,
                            ) => None,
                            Received::Dropped(_) => {
                                health.rx_errors += 1;
                                None
                            }
                        };
                        if let Some(s) = status {
                            self.on_status(s, io).await;
                        }
                        Ok(())
                    }
                    Err(e) => Err(e),
                },
                Some(_) = io.requests.recv() => Ok(()),
            };
            if let Err(e) = r {
                let why = e.to_string();
                let _ = self.escs.link_down(io, &why).await;
                return SessionEnd::Lost(why);
            }
        }
        self.send_stop(&mut link, health).await;
        SessionEnd::Shutdown
    }
}

impl Session for EscSession {
    type Link = AnyCanLink;

    async fn open(&mut self) -> Result<AnyCanLink, DriverError> {
        open(&self.cfg.link, self.cfg.bitrate).await
    }

    async fn run(
        &mut self,
        link: AnyCanLink,
        io: &mut DriverIo,
        health: &mut LinkHealth,
    ) -> SessionEnd {
        self.run_on(link, io, health).await
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use backseat_protocols::msg::ThrustCommand;

    fn thrust(t: &[f64], r: &[f64]) -> Setpoint {
        Setpoint::Thrust(ThrustCommand {
            thrusters: t.to_vec(),
            rudders: r.to_vec(),
        })
    }

    #[test]
    fn raw_commands_cover_every_index_up_to_the_highest() {
        let c = raw_command(&thrust(&[0.5, -1.0], &[]), &[3, 1], true);
        assert_eq!(&c.cmd[..], &[0, -8191, 0, 4096]);
        let c = raw_command(&thrust(&[0.5, -1.0], &[]), &[3, 1], false);
        assert_eq!(&c.cmd[..], &[0, 0, 0, 4096]);
        let c = raw_command(&Setpoint::Stop, &[0, 1], true);
        assert_eq!(&c.cmd[..], &[0, 0]);
        // Fewer thrusters in the setpoint than ESCs: the rest get zero.
        let c = raw_command(&thrust(&[1.0], &[]), &[0, 1], true);
        assert_eq!(&c.cmd[..], &[8191, 0]);
    }

    #[test]
    fn rudders_go_out_as_unitless_actuator_commands() {
        let a = rudder_command(&thrust(&[0.2], &[-0.25]), &[7]);
        assert_eq!(a.commands.len(), 1);
        assert_eq!(a.commands[0].actuator_id, 7);
        assert_eq!(a.commands[0].command_value, -0.25);
        let a = rudder_command(&Setpoint::Stop, &[7, 8]);
        assert!(a.commands.iter().all(|c| c.command_value == 0.0));
    }

    #[test]
    fn transfer_ids_count_per_type() {
        let mut e = Encoder::new(NodeId::new(10).unwrap(), Priority::DEFAULT);
        let mut out = Vec::new();
        let raw = RawCommand::new(&[0, 4096, -2000, 8191]).unwrap();
        e.encode(&raw, &mut out);
        // The spec's vector: node 10, priority 20, tid 0.
        assert_eq!(out[0].id().as_raw(), 0x1404_060A);
        assert_eq!(
            out[0].data(),
            &[0x00, 0x00, 0x01, 0x03, 0x0e, 0x3f, 0xdf, 0xc0]
        );
        e.encode(&NodeStatus::default(), &mut out);
        e.encode(&raw, &mut out);
        assert_eq!(*out[1].data().last().unwrap() & 0x1F, 0);
        assert_eq!(*out[2].data().last().unwrap() & 0x1F, 1);
    }

    #[test]
    fn configs_validate_with_the_key_at_fault() {
        let ok: RawDroneCanConfig = toml::from_str("link = \"bus:x\"\n").unwrap_or_else(|_| {
            panic!("defaults");
        });
        let c = ok.validate().unwrap();
        assert_eq!(c.esc_indices, [0, 1]);
        assert_eq!(c.period, Duration::from_millis(20));
        for (t, key) in [
            ("link = \"can0\"\n", "link"),
            ("link = \"bus:x\"\nnode_id = 0\n", "node_id"),
            ("link = \"bus:x\"\nbitrate = 42\n", "bitrate"),
            ("link = \"bus:x\"\nesc_indices = [1, 1]\n", "esc_indices"),
            ("link = \"bus:x\"\nesc_indices = [20]\n", "esc_indices"),
            ("link = \"bus:x\"\nrate_hz = 0\n", "rate_hz"),
            ("link = \"bus:x\"\ntimeout = -1\n", "timeout"),
        ] {
            let raw: RawDroneCanConfig = toml::from_str(t).unwrap();
            assert_eq!(raw.validate().unwrap_err().key, key, "{t}");
        }
        assert!(toml::from_str::<RawDroneCanConfig>("link = \"bus:x\"\nfoo = 1\n").is_err());
    }
    /// The RawCommand of a frame on the test bus (one-frame transfer), if it is one.
    fn raw_of(f: &CanFrame) -> Option<Vec<i16>> {
        let d = f.data();
        let is_raw = f.id().as_raw() & 0x00FF_FF80 == u32::from(RawCommand::TYPE_ID) << 8;
        (is_raw && !d.is_empty())
            .then(|| RawCommand::decode(&d[..d.len() - 1]).ok())
            .flatten()
            .map(|c| c.cmd.to_vec())
    }

    /// One ESC session on an in-process bus (refresh 1 Hz, no timeouts that could stop
    /// it on their own), with a node that sees every frame it sends.
    struct BusSession {
        observer: crate::can::bus::BusNode,
        stop_tx: tokio::sync::watch::Sender<bool>,
        readings: tokio::sync::mpsc::Receiver<crate::driver::Tagged>,
        sp: crate::driver::SetpointTx,
        _rq: tokio::sync::mpsc::Sender<backseat_protocols::msg::Request>,
        task: tokio::task::JoinHandle<SessionEnd>,
    }

    fn bus_session(name: &str) -> BusSession {
        use crate::can::bus::CanBus;
        use crate::driver::{readings_channel, readings_for, setpoint_channel, DriverId};

        let bus = CanBus::new(name);
        let observer = bus.node();
        let mut cfg = DroneCanConfig::new(CanLinkConfig::Bus(name.into()));
        cfg.esc_indices = vec![0];
        cfg.period = Duration::from_secs(1);
        cfg.command_timeout = Duration::from_secs(60);
        cfg.timeout = Duration::from_secs(60);
        cfg.stop_on_silent = false;
        let cfg = Arc::new(cfg);
        let (stop_tx, stop) = tokio::sync::watch::channel(false);
        let (rtx, readings) = readings_channel(64);
        let (sp, sp_rx) = setpoint_channel();
        let (_rq, rq_rx) = tokio::sync::mpsc::channel(1);
        let mut io = DriverIo {
            name: "escs".into(),
            readings: readings_for(&rtx, DriverId(0)),
            setpoint: sp_rx,
            requests: rq_rx,
            shutdown: stop,
        };
        let link = bus.node();
        let task = tokio::spawn(async move {
            let mut s = EscSession::new(cfg, "escs");
            let mut health = LinkHealth {
                state: backseat_protocols::msg::LinkState::Up,
                rx_ok: 0,
                rx_errors: 0,
                tx: 0,
                reconnects: 0,
                detail: String::new(),
            };
            s.run_on(link, &mut io, &mut health).await
        });
        BusSession {
            observer,
            stop_tx,
            readings,
            sp,
            _rq,
            task,
        }
    }

    /// The daemon's end gone without a shutdown signal (its readings receiver dropped, as
    /// when the platform adapter ends first): the session notices within its 1 s link
    /// report and ends with a stop, not with the last thrust standing.
    #[tokio::test(start_paused = true)]
    async fn a_vanished_daemon_leaves_the_escs_stopped() {
        let BusSession {
            mut observer,
            stop_tx,
            readings,
            sp,
            _rq,
            task,
        } = bus_session("vanish");
        sp.issue(thrust(&[0.5], &[]));
        let half = vec![(0.5 * 8191.0_f64).round() as i16];
        while raw_of(&observer.receive().await.unwrap()).as_ref() != Some(&half) {}
        drop(readings);
        let end = tokio::time::timeout(Duration::from_secs(5), task)
            .await
            .expect("the session ends")
            .unwrap();
        assert!(matches!(end, SessionEnd::Shutdown));
        let mut last = None;
        while let Ok(Ok(f)) =
            tokio::time::timeout(Duration::from_millis(10), observer.receive()).await
        {
            if let Some(r) = raw_of(&f) {
                last = Some(r);
            }
        }
        assert_eq!(last, Some(vec![0]), "the last command is a stop");
        drop((sp, stop_tx));
    }

    /// A changed setpoint goes out at once, not on the next refresh tick: with the
    /// refresh at 1 Hz and tokio's clock paused, the frame carrying the new value is
    /// sent with no time passed (issue 12's latency depends on it).
    #[tokio::test(start_paused = true)]
    async fn a_changed_setpoint_is_sent_without_waiting_for_the_refresh() {
        let BusSession {
            mut observer,
            stop_tx,
            readings: _readings,
            sp,
            _rq,
            task,
        } = bus_session("on-change");
        // The first refresh (a stop) goes out when the session starts.
        loop {
            let f = observer.receive().await.unwrap();
            if raw_of(&f) == Some(vec![0]) {
                break;
            }
        }
        for (i, value) in [0.5, -0.25, 1.0].into_iter().enumerate() {
            // Half-way between two refreshes.
            tokio::time::sleep(Duration::from_millis(500)).await;
            let t0 = Instant::now();
            sp.issue(thrust(&[value], &[]));
            let want = vec![(value * 8191.0_f64).round() as i16];
            loop {
                let f = observer.receive().await.unwrap();
                if raw_of(&f).as_ref() == Some(&want) {
                    break;
                }
            }
            assert_eq!(
                t0.elapsed(),
                Duration::ZERO,
                "change {i} waited for the refresh tick"
            );
        }
        stop_tx.send(true).unwrap();
        assert!(matches!(task.await.unwrap(), SessionEnd::Shutdown));
    }
}
