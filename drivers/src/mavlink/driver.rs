//! The `mavlink` driver (platforms spec §4, §1d, §1e): an ArduPilot Rover (a stock
//! BlueBoat or any Rover boat) commanded in GUIDED over the `mavlink` crate's async
//! connections (`udpin`/`udpout`/`tcpin`/`tcpout`/`serial` connection strings), MAVLink 2
//! sent (MAVLink 1 to a vehicle that speaks only 1, with `version = "auto"`), both
//! accepted on receive (`set_allow_recv_any_version(true)`: pymavlink and older radios
//! send v1 unless told otherwise).
//!
//! What it does on a session (one open connection, kept by
//! [`crate::backoff::reconnecting`], so a TCP peer's restart or a serial unplug
//! reconnects with backoff):
//! * **Heartbeats.** Ours at 1 Hz (MAV_TYPE_ONBOARD_CONTROLLER, MAV_AUTOPILOT_INVALID);
//!   the vehicle's tracked by [`Vehicle`] (type, mode, armed, system status, version),
//!   posted as `MAVLINK_MODE`, `MAVLINK_ARMED`, `MAVLINK_SYSTEM_STATUS`,
//!   `MAVLINK_VERSION`; silence for `timeout` posts `MAVLINK_LINK=lost` and the front
//!   seat `NOT_CONNECTED` (the safety core leaves COMMAND; nav goes stale by itself).
//! * **Front seat.** `ACCEPTING_COMMANDS` only while GUIDED and armed; otherwise
//!   `IDLE`/`IN_CONTROL` with the reason (`pilot switched to HOLD`), so a pilot's mode
//!   change drops the safety core to LISTEN at once and no target follows.
//! * **Telemetry.** MAV_CMD_SET_MESSAGE_INTERVAL for each configured stream at the first
//!   heartbeat, after a heartbeat loss, and after an autopilot reboot (its boot clock
//!   going back), with the ACKs counted and the requests retried; the messages become
//!   readings through [`NavMapper`] (STATUSTEXT as `MAVLINK_STATUSTEXT`).
//! * **Targets.** While the vehicle accepts and the setpoint is a course:
//!   velocity-only SET_POSITION_TARGET_LOCAL_NED every `1/rate_hz`, and at once when the
//!   course changes (changes at most 10 Hz, on top of the refresh). A target that is
//!   NaN, infinite, negative or faster than `max_speed` is never sent
//!   (`MAVLINK_TARGET_REJECTED`, and a stop instead). A stop after a course sends
//!   zero-velocity targets for a second, then (with `hold_on_stop`)
//!   MAV_CMD_DO_SET_MODE HOLD; after that nothing is sent and Rover's own GUID_TIMEOUT
//!   (3 s) holds the vehicle still.
//! * **Requests.** `Deploy` (sent by the daemon with `[platform] takeover_on_deploy`):
//!   DO_SET_MODE GUIDED then COMPONENT_ARM_DISARM, each a COMMAND_LONG waiting for its
//!   COMMAND_ACK, resent `command_retries` times; a refusal or silence is posted
//!   (`MAVLINK_ERROR=arm refused: DENIED`) and shown in the front seat's detail.
//!   `Release`/`Abort`: the stop above (HOLD with `hold_on_stop`, always for Abort).
//! * **Shutdown:** a zero-velocity target once (and HOLD with `hold_on_stop`).

use std::collections::VecDeque;
use std::sync::Arc;
use std::time::Duration;

use backseat_protocols::mavlink::{
    self as glue, encode, mode, result_name, rover_mode_name, time_boot_ms, Heartbeat, MavHeader,
    MavMessage, MavlinkVersion, NavMapper,
};
use backseat_protocols::msg::{
    CourseCommand, FrontSeatState, FrontSeatStatus, LinkHealth, Reading, Request, Setpoint,
    VarValue,
};
use mavlink::dialects::ardupilotmega as apm;
use mavlink::{AsyncMavConnection, MAVLinkMessageRaw};
use tokio::sync::mpsc;
use tokio::time::Instant;

use super::config::{ConfigError, MavlinkConfig, Settings, VersionPolicy};
use super::vehicle::Vehicle;
use crate::backoff::{reconnecting, BackoffConfig, Session, SessionEnd};
use crate::driver::{shutdown_signalled, Accepts, Driver, DriverError, DriverIo, DriverTask};

/// The crate's async connection with our dialect.
type Conn = mavlink::AsyncConnection<MavMessage>;

/// A configured MAVLink driver.
#[derive(Debug, Clone)]
pub struct MavlinkDriver {
    settings: Settings,
}

impl MavlinkDriver {
    /// A driver from its config (validated here; nothing is opened).
    pub fn new(cfg: &MavlinkConfig) -> Result<MavlinkDriver, ConfigError> {
        Ok(MavlinkDriver {
            settings: cfg.validate()?,
        })
    }

    /// The validated settings.
    pub fn settings(&self) -> &Settings {
        &self.settings
    }
}

impl Driver for MavlinkDriver {
    fn kind(&self) -> &'static str {
        "mavlink"
    }

    fn describe(&self) -> String {
        self.settings.to_string()
    }

    fn accepts(&self) -> Accepts {
        Accepts::Course
    }

    fn start(&self, mut io: DriverIo) -> DriverTask {
        let settings = self.settings.clone();
        Box::pin(async move {
            let mut s = MavSession { settings };
            reconnecting(&mut io, BackoffConfig::default(), &mut s).await
        })
    }
}

struct MavSession {
    settings: Settings,
}

impl Session for MavSession {
    type Link = Arc<Conn>;

    async fn open(&mut self) -> Result<Arc<Conn>, DriverError> {
        let mut c = mavlink::connect_async::<MavMessage>(&self.settings.connection)
            .await
            .map_err(|e| {
                DriverError::new(
                    crate::ErrorKind::Disconnected,
                    format!("{}: {e}", self.settings.connection),
                )
            })?;
        c.set_protocol_version(MavlinkVersion::V2);
        c.set_allow_recv_any_version(true);
        Ok(Arc::new(c))
    }

    async fn run(
        &mut self,
        conn: Arc<Conn>,
        io: &mut DriverIo,
        health: &mut LinkHealth,
    ) -> SessionEnd {
        let (tx, rx) = mpsc::channel(512);
        let reader = conn.clone();
        let task = tokio::spawn(async move {
            loop {
                let r = reader.recv_raw().await;
                let end = r.is_err();
                if tx.send(r.map_err(|e| e.to_string())).await.is_err() || end {
                    break;
                }
            }
        });
        let _abort = AbortOnDrop(task);
        let mut run = Run::new(&self.settings, conn);
        let end = run.run(rx, io, health).await;
        if let SessionEnd::Lost(why) = &end {
            // The adapter keeps the last front-seat state: say the vehicle is gone.
            let _ = io
                .readings
                .send(Reading::FrontSeat(FrontSeatStatus {
                    state: FrontSeatState::NotConnected,
                    ignoring_commands: false,
                    detail: format!("link lost: {why}"),
                }))
                .await;
            let _ = io.readings.send(var_text("MAVLINK_LINK", "lost")).await;
        }
        end
    }
}

struct AbortOnDrop(tokio::task::JoinHandle<()>);

impl Drop for AbortOnDrop {
    fn drop(&mut self) {
        self.0.abort();
    }
}

fn var_text(name: &str, v: impl Into<String>) -> Reading {
    Reading::Var {
        name: name.to_string(),
        value: VarValue::Text(v.into()),
    }
}

fn var_num(name: &str, v: f64) -> Reading {
    Reading::Var {
        name: name.to_string(),
        value: VarValue::Double(v),
    }
}

async fn until(t: Option<Instant>) {
    match t {
        Some(t) => tokio::time::sleep_until(t).await,
        None => std::future::pending().await,
    }
}

/// A course change goes out at once unless the previous change went out less than this
/// long ago (then it goes out when the gap ends): at most 10 change-driven targets a
/// second on top of the `rate_hz` refresh, however fast the setpoint changes. The
/// periodic targets do not count, so a change right after one is not delayed.
const MIN_CHANGE_GAP: Duration = Duration::from_millis(100);
/// Zero-velocity targets are sent for this long after a stop.
const STOP_FOR: Duration = Duration::from_secs(1);

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum CmdKind {
    SetMode(u32),
    Arm,
}

impl CmdKind {
    fn what(self) -> String {
        match self {
            CmdKind::SetMode(m) => format!("set mode {}", rover_mode_name(m)),
            CmdKind::Arm => "arm".into(),
        }
    }

    fn command(self) -> apm::MavCmd {
        match self {
            CmdKind::SetMode(_) => apm::MavCmd::MAV_CMD_DO_SET_MODE,
            CmdKind::Arm => apm::MavCmd::MAV_CMD_COMPONENT_ARM_DISARM,
        }
    }
}

#[derive(Debug, Clone, Copy)]
struct Cmd {
    kind: CmdKind,
    takeover: bool,
}

#[derive(Debug)]
struct Pending {
    cmd: Cmd,
    attempt: u32,
    deadline: Instant,
}

#[derive(Debug)]
struct StreamRequest {
    attempt: u32,
    accepted: usize,
    refused: usize,
    deadline: Instant,
}

/// A session ends early (link lost, shutdown, the daemon gone).
type Step = Result<(), SessionEnd>;

fn closed<T>(_: T) -> SessionEnd {
    SessionEnd::Shutdown
}

struct Run<'a> {
    s: &'a Settings,
    conn: Arc<Conn>,
    seq: u8,
    t0: Instant,
    vehicle: Vehicle,
    nav: NavMapper,
    last_fs: Option<FrontSeatStatus>,
    course_active: bool,
    stop_left: u32,
    last_change_at: Option<Instant>,
    deferred_at: Option<Instant>,
    rejected: Option<String>,
    queue: VecDeque<Cmd>,
    pending: Option<Pending>,
    streams: Option<StreamRequest>,
}

impl<'a> Run<'a> {
    fn new(s: &'a Settings, conn: Arc<Conn>) -> Run<'a> {
        Run {
            s,
            conn,
            seq: 0,
            t0: Instant::now(),
            vehicle: Vehicle::new(s.target_system, s.timeout),
            nav: NavMapper::new(),
            last_fs: None,
            course_active: false,
            stop_left: 0,
            last_change_at: None,
            deferred_at: None,
            rejected: None,
            queue: VecDeque::new(),
            pending: None,
            streams: None,
        }
    }

    async fn run(
        &mut self,
        mut rx: mpsc::Receiver<Result<MAVLinkMessageRaw, String>>,
        io: &mut DriverIo,
        health: &mut LinkHealth,
    ) -> SessionEnd {
        let mut beat = tokio::time::interval(Duration::from_secs(1));
        beat.set_missed_tick_behavior(tokio::time::MissedTickBehavior::Delay);
        let mut targets = tokio::time::interval(self.s.target_period);
        targets.set_missed_tick_behavior(tokio::time::MissedTickBehavior::Delay);
        let end = loop {
            let step = self
                .step(&mut rx, io, health, &mut beat, &mut targets)
                .await;
            if let Err(end) = step {
                break end;
            }
            if let Err(end) = self.post_frontseat(io).await {
                break end;
            }
        };
        // Shutdown, signalled or seen as the daemon's end of a channel gone: the one
        // place the vehicle is told to stop.
        if matches!(end, SessionEnd::Shutdown) {
            self.safe_stop(health).await;
        }
        end
    }

    async fn step(
        &mut self,
        rx: &mut mpsc::Receiver<Result<MAVLinkMessageRaw, String>>,
        io: &mut DriverIo,
        health: &mut LinkHealth,
        beat: &mut tokio::time::Interval,
        targets: &mut tokio::time::Interval,
    ) -> Step {
        let lost_at = self.vehicle.lost_at();
        let cmd_at = self.pending.as_ref().map(|p| p.deadline);
        let streams_at = self.streams.as_ref().map(|s| s.deadline);
        let deferred_at = self.deferred_at;
        tokio::select! {
            biased;
            _ = shutdown_signalled(&mut io.shutdown) => Err(SessionEnd::Shutdown),
            f = rx.recv() => match f {
                Some(Ok(raw)) => self.on_raw(&raw, io, health).await,
                Some(Err(e)) => Err(SessionEnd::Lost(e)),
                None => Err(SessionEnd::Lost("the receiver ended".into())),
            },
            r = io.setpoint.changed() => {
                if r.is_err() {
                    return Err(SessionEnd::Shutdown);
                }
                match self.last_change_at.map(|t| t + MIN_CHANGE_GAP) {
                    Some(next) if next > Instant::now() => {
                        // Too soon after the last change: send it when the gap ends.
                        self.deferred_at = Some(next);
                        Ok(())
                    }
                    _ => self.change_target(io, health, targets).await,
                }
            }
            _ = until(deferred_at) => self.change_target(io, health, targets).await,
            Some(rq) = io.requests.recv() => self.on_request(rq, io, health).await,
            _ = beat.tick() => {
                self.send(&glue::our_heartbeat(), health).await?;
                io.readings.send(Reading::Link(health.clone())).await.map_err(closed)?;
                Ok(())
            }
            _ = targets.tick() => self.target(io, health).await,
            _ = until(lost_at) => {
                if self.vehicle.check_lost(Instant::now()) {
                    tracing::warn!(driver = %io.name, "vehicle heartbeat lost");
                    self.course_active = false;
                    self.stop_left = 0;
                    self.queue.clear();
                    self.pending = None;
                    self.streams = None;
                    io.readings.send(var_text("MAVLINK_LINK", "lost")).await.map_err(closed)?;
                }
                Ok(())
            }
            _ = until(cmd_at) => self.command_timed_out(io, health).await,
            _ = until(streams_at) => self.streams_timed_out(io, health).await,
        }
    }

    /// A target for a changed setpoint, now; the periodic ones restart from it.
    async fn change_target(
        &mut self,
        io: &DriverIo,
        health: &mut LinkHealth,
        targets: &mut tokio::time::Interval,
    ) -> Step {
        self.deferred_at = None;
        self.last_change_at = Some(Instant::now());
        targets.reset();
        self.target(io, health).await
    }

    async fn post(&self, io: &DriverIo, r: Reading) -> Step {
        io.readings.send(r).await.map_err(closed)
    }

    async fn post_frontseat(&mut self, io: &DriverIo) -> Step {
        let fs = self.vehicle.frontseat();
        if self.last_fs.as_ref() != Some(&fs) {
            tracing::info!(driver = %io.name, state = %fs.state, detail = %fs.detail, "front seat");
            self.last_fs = Some(fs.clone());
            self.post(io, Reading::FrontSeat(fs)).await?;
        }
        Ok(())
    }

    fn version(&self) -> MavlinkVersion {
        match self.s.version {
            VersionPolicy::Auto => self.vehicle.version(),
            VersionPolicy::V1 => MavlinkVersion::V1,
            VersionPolicy::V2 => MavlinkVersion::V2,
        }
    }

    async fn send(&mut self, msg: &MavMessage, health: &mut LinkHealth) -> Step {
        let header = MavHeader {
            system_id: u32::from(self.s.system_id),
            component_id: self.s.component_id,
            sequence: self.seq,
        };
        self.seq = self.seq.wrapping_add(1);
        let raw = match encode(self.version(), header, msg) {
            Ok(r) => r,
            Err(e) => {
                tracing::debug!(error = %e, "not sent");
                return Ok(());
            }
        };
        match self.conn.send_raw(&raw).await {
            // Nothing to send to yet (udpin before the vehicle's first datagram).
            Ok(0) => Ok(()),
            Ok(_) => {
                health.tx += 1;
                Ok(())
            }
            Err(e) => Err(SessionEnd::Lost(format!("send: {e}"))),
        }
    }

    fn boot_ms(&self) -> u32 {
        // Wraps after 49 days, as the field does.
        (self.t0.elapsed().as_millis() % (u128::from(u32::MAX) + 1)) as u32
    }

    async fn on_raw(
        &mut self,
        raw: &MAVLinkMessageRaw,
        io: &mut DriverIo,
        health: &mut LinkHealth,
    ) -> Step {
        let f = match glue::decode_raw(raw) {
            Ok(f) => f,
            Err(e) => {
                health.rx_errors += 1;
                tracing::debug!(driver = %io.name, error = %e, "frame rejected");
                return Ok(());
            }
        };
        health.rx_ok += 1;
        let (sys, comp) = (f.header.system_id, f.header.component_id);
        match &f.msg {
            MavMessage::HEARTBEAT(h) => {
                let hb = Heartbeat::from_data(h);
                let Some(ch) = self
                    .vehicle
                    .on_heartbeat(Instant::now(), sys, comp, f.version, hb)
                else {
                    return Ok(());
                };
                if ch.regained {
                    tracing::info!(driver = %io.name, system = sys, component = comp, "vehicle heard");
                    self.post(io, var_text("MAVLINK_LINK", "up")).await?;
                    self.post(io, var_num("MAVLINK_VEHICLE_TYPE", f64::from(hb.mav_type)))
                        .await?;
                    self.request_streams(health).await?;
                }
                if let Some((_, m)) = ch.mode {
                    self.post(io, var_text("MAVLINK_MODE", rover_mode_name(m)))
                        .await?;
                }
                if let Some(a) = ch.armed {
                    self.post(
                        io,
                        var_text("MAVLINK_ARMED", if a { "true" } else { "false" }),
                    )
                    .await?;
                }
                if ch.status.is_some() {
                    self.post(
                        io,
                        var_text("MAVLINK_SYSTEM_STATUS", hb.system_status_name()),
                    )
                    .await?;
                }
                if let Some(v) = ch.version {
                    let v = if v == MavlinkVersion::V1 { "1" } else { "2" };
                    self.post(io, var_text("MAVLINK_VERSION", v)).await?;
                }
                if !self.vehicle.accepting() {
                    // No more targets: the pilot (or the vehicle) has it.
                    self.course_active = false;
                    if !self.vehicle.guided() {
                        self.stop_left = 0;
                    }
                }
                Ok(())
            }
            MavMessage::COMMAND_ACK(a) if self.vehicle.is_vehicle(sys, comp) => {
                self.on_ack(a, io, health).await
            }
            MavMessage::STATUSTEXT(_)
                if self
                    .vehicle
                    .target()
                    .is_some_and(|t| u32::from(t.system) == sys) =>
            {
                for r in self.nav.readings(&f.msg) {
                    self.post(io, r).await?;
                }
                Ok(())
            }
            msg if self.vehicle.is_vehicle(sys, comp) => {
                if let Some(ms) = time_boot_ms(msg) {
                    if self.vehicle.on_boot_time(ms) {
                        tracing::warn!(driver = %io.name, "autopilot rebooted");
                        self.post(io, var_text("MAVLINK_EVENT", "autopilot rebooted"))
                            .await?;
                        self.request_streams(health).await?;
                    }
                }
                for r in self.nav.readings(msg) {
                    self.post(io, r).await?;
                }
                Ok(())
            }
            _ => Ok(()),
        }
    }

    async fn request_streams(&mut self, health: &mut LinkHealth) -> Step {
        let Some(to) = self.vehicle.target() else {
            return Ok(());
        };
        if self.s.streams.is_empty() {
            return Ok(());
        }
        let attempt = self.streams.as_ref().map_or(1, |r| r.attempt);
        for (id, us) in self.s.streams.clone() {
            let m = glue::set_message_interval(to, id, us, (attempt - 1) as u8);
            self.send(&m, health).await?;
        }
        self.streams = Some(StreamRequest {
            attempt,
            accepted: 0,
            refused: 0,
            deadline: Instant::now() + self.s.command_timeout * 2,
        });
        Ok(())
    }

    async fn streams_timed_out(&mut self, io: &DriverIo, health: &mut LinkHealth) -> Step {
        let Some(r) = self.streams.take() else {
            return Ok(());
        };
        if r.attempt < self.s.command_retries {
            self.streams = Some(StreamRequest {
                attempt: r.attempt + 1,
                ..r
            });
            return self.request_streams(health).await;
        }
        let why = format!(
            "message intervals: {} of {} acknowledged after {} tries",
            r.accepted + r.refused,
            self.s.streams.len(),
            r.attempt
        );
        tracing::warn!(driver = %io.name, "{why}");
        self.post(io, var_text("MAVLINK_STREAMS", why)).await
    }

    async fn on_ack(
        &mut self,
        a: &apm::COMMAND_ACK_DATA,
        io: &DriverIo,
        health: &mut LinkHealth,
    ) -> Step {
        if a.command == apm::MavCmd::MAV_CMD_SET_MESSAGE_INTERVAL {
            let n = self.s.streams.len();
            if let Some(r) = self.streams.as_mut() {
                if a.result == apm::MavResult::MAV_RESULT_ACCEPTED {
                    r.accepted += 1;
                } else {
                    r.refused += 1;
                }
                if r.accepted + r.refused >= n {
                    let text = if r.refused == 0 {
                        format!("accepted {n}")
                    } else {
                        format!("accepted {}, refused {}", r.accepted, r.refused)
                    };
                    self.streams = None;
                    self.post(io, var_text("MAVLINK_STREAMS", text)).await?;
                }
            }
            return Ok(());
        }
        let Some(p) = self.pending.as_mut() else {
            return Ok(());
        };
        if a.command != p.cmd.kind.command() {
            return Ok(());
        }
        match a.result {
            apm::MavResult::MAV_RESULT_ACCEPTED => {
                let cmd = p.cmd;
                self.pending = None;
                tracing::info!(driver = %io.name, "{} accepted", cmd.kind.what());
                self.post(
                    io,
                    var_text("MAVLINK_COMMAND", format!("{} accepted", cmd.kind.what())),
                )
                .await?;
                self.next_command(health).await
            }
            apm::MavResult::MAV_RESULT_IN_PROGRESS => {
                p.deadline = Instant::now() + self.s.command_timeout;
                Ok(())
            }
            other => {
                let cmd = p.cmd;
                let why = format!("{} refused: {}", cmd.kind.what(), result_name(other));
                self.command_failed(cmd, why, io, health).await
            }
        }
    }

    async fn command_failed(
        &mut self,
        cmd: Cmd,
        why: String,
        io: &DriverIo,
        health: &mut LinkHealth,
    ) -> Step {
        tracing::warn!(driver = %io.name, "{why}");
        self.pending = None;
        if cmd.takeover {
            self.vehicle.takeover_failed(why.clone());
            self.queue.retain(|c| !c.takeover);
        }
        self.post(io, var_text("MAVLINK_ERROR", why)).await?;
        self.next_command(health).await
    }

    async fn command_timed_out(&mut self, io: &DriverIo, health: &mut LinkHealth) -> Step {
        let Some(p) = self.pending.take() else {
            return Ok(());
        };
        if p.attempt < self.s.command_retries {
            self.send_command(p.cmd, p.attempt + 1, health).await
        } else {
            let why = format!(
                "{}: no COMMAND_ACK after {} tries",
                p.cmd.kind.what(),
                p.attempt
            );
            self.command_failed(p.cmd, why, io, health).await
        }
    }

    async fn send_command(&mut self, cmd: Cmd, attempt: u32, health: &mut LinkHealth) -> Step {
        let Some(to) = self.vehicle.target() else {
            return Ok(());
        };
        let confirmation = u8::try_from(attempt - 1).unwrap_or(u8::MAX);
        let msg = match cmd.kind {
            CmdKind::SetMode(m) => {
                self.vehicle.requested_mode(m);
                glue::set_mode(to, m, confirmation)
            }
            CmdKind::Arm => glue::arm(to, true, confirmation),
        };
        self.pending = Some(Pending {
            cmd,
            attempt,
            deadline: Instant::now() + self.s.command_timeout,
        });
        self.send(&msg, health).await
    }

    async fn next_command(&mut self, health: &mut LinkHealth) -> Step {
        if self.pending.is_some() {
            return Ok(());
        }
        match self.queue.pop_front() {
            Some(cmd) => self.send_command(cmd, 1, health).await,
            None => Ok(()),
        }
    }

    async fn queue_command(&mut self, cmd: Cmd, health: &mut LinkHealth) -> Step {
        self.queue.push_back(cmd);
        self.next_command(health).await
    }

    async fn on_request(&mut self, rq: Request, io: &DriverIo, health: &mut LinkHealth) -> Step {
        match rq {
            Request::Deploy => {
                let hb = self.vehicle.heartbeat().copied();
                match hb {
                    Some(h) if !self.vehicle.is_lost() => {
                        tracing::info!(driver = %io.name, mode = %h.mode_name(), armed = h.armed, "deploy: taking control");
                        self.queue.retain(|c| !c.takeover);
                        if h.custom_mode != mode::GUIDED {
                            self.queue.push_back(Cmd {
                                kind: CmdKind::SetMode(mode::GUIDED),
                                takeover: true,
                            });
                        }
                        if !h.armed {
                            self.queue.push_back(Cmd {
                                kind: CmdKind::Arm,
                                takeover: true,
                            });
                        }
                        self.next_command(health).await
                    }
                    _ => {
                        let why = "deploy: no heartbeat from the vehicle, cannot take control";
                        self.vehicle.takeover_failed(why.into());
                        self.post(io, var_text("MAVLINK_ERROR", why)).await
                    }
                }
            }
            Request::Release { reason } => {
                tracing::info!(driver = %io.name, %reason, "release");
                self.begin_stop();
                if self.s.hold_on_stop {
                    self.hold(health).await?;
                }
                Ok(())
            }
            Request::Abort { reason } => {
                tracing::warn!(driver = %io.name, %reason, "abort");
                self.begin_stop();
                self.hold(health).await
            }
        }
    }

    async fn hold(&mut self, health: &mut LinkHealth) -> Step {
        if self.vehicle.guided() {
            self.queue.retain(|c| !c.takeover);
            self.queue_command(
                Cmd {
                    kind: CmdKind::SetMode(mode::HOLD),
                    takeover: false,
                },
                health,
            )
            .await?;
        }
        Ok(())
    }

    fn begin_stop(&mut self) {
        if self.course_active {
            self.course_active = false;
            let ticks = (STOP_FOR.as_secs_f64() / self.s.target_period.as_secs_f64()).ceil();
            self.stop_left = (ticks as u32).max(3);
        }
    }

    /// The course to hold, if the setpoint is one.
    fn course(&self, io: &DriverIo) -> Option<CourseCommand> {
        match io.setpoint.current(self.s.setpoint_timeout) {
            Setpoint::Course(c) => Some(c),
            _ => None,
        }
    }

    /// Send what the setpoint asks now: a course target, a zero one, or nothing.
    async fn target(&mut self, io: &DriverIo, health: &mut LinkHealth) -> Step {
        let Some(to) = self.vehicle.target() else {
            return Ok(());
        };
        if self.vehicle.accepting() {
            if let Some(c) = self.course(io) {
                match glue::velocity_target(&c, self.s.max_speed_mps, to, self.boot_ms()) {
                    Ok(m) => {
                        self.send(&m, health).await?;
                        self.course_active = true;
                        self.stop_left = 0;
                        self.rejected = None;
                        return Ok(());
                    }
                    Err(e) => {
                        let why = e.to_string();
                        if self.rejected.as_deref() != Some(why.as_str()) {
                            tracing::warn!(driver = %io.name, "target not sent: {why}");
                            self.post(io, var_text("MAVLINK_TARGET_REJECTED", why.clone()))
                                .await?;
                            self.rejected = Some(why);
                        }
                    }
                }
            }
        }
        self.begin_stop();
        if self.stop_left > 0 && self.vehicle.guided() {
            self.stop_left -= 1;
            self.send(&glue::stop_target(to, self.boot_ms()), health)
                .await?;
            if self.stop_left == 0 && self.s.hold_on_stop {
                self.hold(health).await?;
            }
        } else if !self.vehicle.guided() {
            self.stop_left = 0;
        }
        Ok(())
    }

    /// Shutdown (or the daemon gone): one zero-velocity target, and HOLD if configured.
    async fn safe_stop(&mut self, health: &mut LinkHealth) {
        let Some(to) = self.vehicle.target() else {
            return;
        };
        if !self.vehicle.guided() {
            return;
        }
        let _ = self
            .send(&glue::stop_target(to, self.boot_ms()), health)
            .await;
        if self.s.hold_on_stop {
            self.vehicle.requested_mode(mode::HOLD);
            let _ = self.send(&glue::set_mode(to, mode::HOLD, 0), health).await;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::driver::{readings_channel, readings_for, setpoint_channel, DriverId};
    use crate::mavlink::twin::{KinematicBoat, RoverTwin, TwinConfig, TwinHandle};
    use crate::mavlink::MavlinkConfig;
    use backseat_protocols::msg::FrontSeatState;
    use tokio::sync::watch;

    struct Rig {
        twin: TwinHandle,
        boat: Arc<KinematicBoat>,
        readings: mpsc::Receiver<crate::driver::Tagged>,
        seen: Vec<Reading>,
        desired: Arc<std::sync::Mutex<Setpoint>>,
        /// Issues at once (the 10 Hz re-issue goes on from `desired`).
        now_tx: Arc<crate::driver::SetpointTx>,
        requests: mpsc::Sender<Request>,
        stop: watch::Sender<bool>,
        driver: tokio::task::JoinHandle<Result<(), DriverError>>,
    }

    async fn rig(twin_cfg: TwinConfig, tweak: impl FnOnce(&mut MavlinkConfig)) -> Rig {
        let boat = Arc::new(KinematicBoat::new((43.8253, -70.3304)));
        let (twin, handle) = RoverTwin::bind(twin_cfg, boat.clone()).await.unwrap();
        let (stop, stop_rx) = watch::channel(false);
        let (twin_stop, twin_rx) = watch::channel(false);
        tokio::spawn(async move {
            twin.run(twin_rx).await;
            drop(twin_stop);
        });
        let mut cfg = MavlinkConfig::for_connection(format!("udpout:{}", handle.addr()));
        cfg.command_timeout = 0.3;
        cfg.timeout = 2.0;
        cfg.rate_hz = 10.0;
        tweak(&mut cfg);
        let d = MavlinkDriver::new(&cfg).unwrap();
        let (tx, readings) = readings_channel(4096);
        let (setpoint, sp_rx) = setpoint_channel();
        let setpoint = Arc::new(setpoint);
        let now_tx = setpoint.clone();
        let (requests, rq_rx) = mpsc::channel(8);
        let io = DriverIo {
            name: "ap".into(),
            readings: readings_for(&tx, DriverId(0)),
            setpoint: sp_rx,
            requests: rq_rx,
            shutdown: stop_rx,
        };
        let driver = tokio::spawn(d.start(io));
        // Re-issue the setpoint at 10 Hz, as the daemon's adapter does.
        let desired = Arc::new(std::sync::Mutex::new(Setpoint::Stop));
        let want = desired.clone();
        let mut stopping = stop.subscribe();
        tokio::spawn(async move {
            let mut tick = tokio::time::interval(Duration::from_millis(100));
            loop {
                tokio::select! {
                    _ = tick.tick() => {
                        let sp = want.lock().unwrap().clone();
                        setpoint.issue(sp);
                    }
                    _ = stopping.changed() => break,
                }
            }
        });
        Rig {
            twin: handle,
            boat,
            readings,
            seen: Vec::new(),
            desired,
            now_tx,
            requests,
            stop,
            driver,
        }
    }

    fn is_var(r: &Reading, name: &str, value: &str) -> bool {
        matches!(r, Reading::Var { name: n, value: VarValue::Text(v) } if n == name && v.contains(value))
    }

    impl Rig {
        /// Readings until one matches (keeping them all), or panic after `secs`.
        async fn until(&mut self, secs: f64, what: &str, pred: impl Fn(&Reading) -> bool) {
            let deadline = Instant::now() + Duration::from_secs_f64(secs);
            loop {
                match tokio::time::timeout_at(deadline, self.readings.recv()).await {
                    Ok(Some(t)) => {
                        let hit = pred(&t.reading);
                        self.seen.push(t.reading);
                        if hit {
                            return;
                        }
                    }
                    _ => panic!("no {what} within {secs} s; saw {:#?}", self.tail()),
                }
            }
        }

        /// Like [`Rig::until`], but a match among the readings seen since `mark` counts.
        async fn since(
            &mut self,
            mark: usize,
            secs: f64,
            what: &str,
            pred: impl Fn(&Reading) -> bool,
        ) {
            if self.seen.iter().skip(mark).any(&pred) {
                return;
            }
            self.until(secs, what, pred).await
        }

        fn tail(&self) -> Vec<&Reading> {
            self.seen
                .iter()
                .filter(|r| !matches!(r, Reading::Attitude(_) | Reading::CourseSpeed(_)))
                .rev()
                .take(40)
                .collect()
        }

        async fn frontseat(&mut self, state: FrontSeatState, detail: &str) {
            let d = detail.to_string();
            self.until(5.0, &format!("front seat {state} ({detail})"), move |r| {
                matches!(r, Reading::FrontSeat(f) if f.state == state && f.detail.contains(&d))
            })
            .await
        }

        /// Wait (polling the twin's status) until `pred`, or panic after `secs`.
        async fn twin_until(
            &mut self,
            secs: f64,
            what: &str,
            pred: impl Fn(&TwinStatusView) -> bool,
        ) {
            let deadline = Instant::now() + Duration::from_secs_f64(secs);
            loop {
                // Keep draining readings so the driver never blocks on a full channel.
                while let Ok(t) = self.readings.try_recv() {
                    self.seen.push(t.reading);
                }
                let s = self.twin.status();
                if pred(&s) {
                    return;
                }
                assert!(
                    Instant::now() < deadline,
                    "twin: no {what} within {secs} s: {s:?}\nreadings: {:#?}",
                    self.seen
                        .iter()
                        .filter(|r| matches!(
                            r,
                            Reading::Link(_) | Reading::Var { .. } | Reading::FrontSeat(_)
                        ))
                        .rev()
                        .take(30)
                        .collect::<Vec<_>>()
                );
                tokio::time::sleep(Duration::from_millis(10)).await;
            }
        }

        fn course(&self, heading_deg: f64, speed_mps: f64) {
            self.set(Setpoint::Course(CourseCommand {
                heading_deg,
                speed_mps,
                depth_m: None,
            }));
        }

        fn set(&self, sp: Setpoint) {
            *self.desired.lock().unwrap() = sp;
        }

        async fn finish(self) {
            self.stop.send(true).unwrap();
            self.driver.await.unwrap().unwrap();
        }
    }

    type TwinStatusView = crate::mavlink::twin::TwinStatus;

    fn guided_armed() -> TwinConfig {
        TwinConfig {
            start_mode: mode::GUIDED,
            start_armed: true,
            ..TwinConfig::default()
        }
    }

    #[tokio::test]
    async fn streams_navigation_and_targets_in_guided() {
        let mut r = rig(guided_armed(), |_| {}).await;
        r.frontseat(FrontSeatState::AcceptingCommands, "GUIDED, armed")
            .await;
        // The driver asked for every stream at its configured rate, and they flow.
        r.until(3.0, "MAVLINK_STREAMS accepted", |x| {
            is_var(x, "MAVLINK_STREAMS", "accepted 7")
        })
        .await;
        r.twin_until(1.0, "intervals", |s| {
            s.intervals.get(&33) == Some(&100_000) && s.intervals.len() == 7
        })
        .await;
        r.until(
            3.0,
            "a fix",
            |x| matches!(x, Reading::Fix(f) if f.quality.is_fix()),
        )
        .await;
        r.until(3.0, "battery", |x| matches!(x, Reading::Battery(_)))
            .await;
        r.until(3.0, "EKF ok", |x| is_var(x, "MAVLINK_EKF", "ok"))
            .await;
        // A course: targets at 10 Hz, followed by the vehicle.
        r.course(90.0, 1.5);
        r.twin_until(3.0, "targets", |s| s.targets >= 10).await;
        let (h, s) = r.twin.status().last_target.unwrap();
        assert!((h - 90.0).abs() < 0.01 && (s - 1.5).abs() < 1e-6, "{h} {s}");
        assert_eq!(r.boat.course().map(|c| c.speed_mps), Some(1.5));
        r.until(5.0, "the vehicle moving east", |x| {
            matches!(x, Reading::CourseSpeed(c) if c.sog_mps > 0.3 && c.cog_deg.is_some_and(|d| (d - 90.0).abs() < 20.0))
        })
        .await;
        // Stop: zero-velocity targets for a second, then nothing; GUID_TIMEOUT then fires.
        r.set(Setpoint::Stop);
        r.twin_until(2.0, "a zero target", |s| {
            s.last_target.is_some_and(|(_, v)| v == 0.0)
        })
        .await;
        let n0 = r.twin.status().targets;
        r.twin_until(5.0, "the guided timeout", |s| s.guided_timeouts >= 1)
            .await;
        let n1 = r.twin.status().targets;
        assert!(n1 - n0 <= 12, "stop targets went on: {n0} → {n1}");
        assert_eq!(r.boat.course(), None);
        r.finish().await;
    }

    #[tokio::test]
    async fn deploy_sets_guided_and_arms() {
        let mut r = rig(TwinConfig::default(), |_| {}).await;
        r.frontseat(FrontSeatState::Idle, "mode MANUAL, disarmed")
            .await;
        r.course(0.0, 1.0);
        r.requests.send(Request::Deploy).await.unwrap();
        r.until(3.0, "GUIDED accepted", |x| {
            is_var(x, "MAVLINK_COMMAND", "set mode GUIDED accepted")
        })
        .await;
        r.until(3.0, "arm accepted", |x| {
            is_var(x, "MAVLINK_COMMAND", "arm accepted")
        })
        .await;
        r.frontseat(FrontSeatState::AcceptingCommands, "GUIDED, armed")
            .await;
        r.twin_until(3.0, "targets", |s| s.targets >= 3).await;
        let cmds = r.twin.status().commands;
        assert!(cmds.contains(&(176, "ACCEPTED".into())), "{cmds:?}");
        assert!(cmds.contains(&(400, "ACCEPTED".into())), "{cmds:?}");
        r.finish().await;
    }

    #[tokio::test]
    async fn a_refused_arm_is_posted() {
        let mut r = rig(TwinConfig::default(), |_| {}).await;
        r.twin.refuse_arm(true);
        r.frontseat(FrontSeatState::Idle, "MANUAL").await;
        r.requests.send(Request::Deploy).await.unwrap();
        r.until(3.0, "the refusal", |x| {
            is_var(x, "MAVLINK_ERROR", "arm refused: DENIED")
        })
        .await;
        r.frontseat(FrontSeatState::Idle, "arm refused: DENIED")
            .await;
        // GUIDED was accepted, arming once (a refusal is not retried).
        let cmds = r.twin.status().commands;
        assert_eq!(cmds.iter().filter(|c| c.0 == 400).count(), 1, "{cmds:?}");
        r.finish().await;
    }

    #[tokio::test]
    async fn the_pilot_takes_over_and_no_target_follows() {
        let mut r = rig(guided_armed(), |_| {}).await;
        r.frontseat(FrontSeatState::AcceptingCommands, "").await;
        r.course(45.0, 1.0);
        r.twin_until(3.0, "targets", |s| s.targets >= 5).await;
        r.twin.pilot_mode(mode::HOLD);
        r.until(2.0, "MAVLINK_MODE=HOLD", |x| {
            is_var(x, "MAVLINK_MODE", "HOLD")
        })
        .await;
        r.frontseat(FrontSeatState::Idle, "pilot switched to HOLD")
            .await;
        let s0 = r.twin.status();
        tokio::time::sleep(Duration::from_millis(600)).await;
        let s1 = r.twin.status();
        assert_eq!(s0.targets, s1.targets);
        assert_eq!(
            s0.targets_ignored, s1.targets_ignored,
            "targets were sent in HOLD"
        );
        r.twin.pilot_mode(mode::AUTO);
        r.frontseat(FrontSeatState::InControl, "pilot switched to HOLD")
            .await;
        r.finish().await;
    }

    #[tokio::test]
    async fn heartbeat_loss_recovery_and_reboot_rerequest_streams() {
        let mut r = rig(guided_armed(), |_| {}).await;
        r.until(3.0, "streams", |x| is_var(x, "MAVLINK_STREAMS", "accepted"))
            .await;
        r.twin.silence(true);
        r.until(3.0, "MAVLINK_LINK=lost", |x| {
            is_var(x, "MAVLINK_LINK", "lost")
        })
        .await;
        r.frontseat(FrontSeatState::NotConnected, "heartbeat lost")
            .await;
        r.twin.silence(false);
        r.until(3.0, "MAVLINK_LINK=up", |x| is_var(x, "MAVLINK_LINK", "up"))
            .await;
        r.frontseat(FrontSeatState::AcceptingCommands, "").await;
        r.until(3.0, "streams again", |x| {
            is_var(x, "MAVLINK_STREAMS", "accepted")
        })
        .await;
        // A reboot: streams fall back to nothing, the driver notices and asks again.
        let mark = r.seen.len();
        r.twin.reboot();
        r.until(3.0, "the reboot", |x| {
            is_var(x, "MAVLINK_EVENT", "rebooted")
        })
        .await;
        r.twin_until(3.0, "intervals again", |s| s.intervals.len() == 7)
            .await;
        r.since(mark, 3.0, "front seat IDLE after the reboot", |x| {
            matches!(x, Reading::FrontSeat(f) if f.state == FrontSeatState::Idle && f.detail.contains("disarmed"))
        })
        .await;
        r.finish().await;
    }

    #[tokio::test]
    async fn a_change_inside_the_gap_goes_out_when_the_gap_ends() {
        // At 2 Hz the periodic target is 500 ms away; a change 100 ms after the last one
        // must not wait for it.
        let mut r = rig(guided_armed(), |c| c.rate_hz = 2.0).await;
        r.frontseat(FrontSeatState::AcceptingCommands, "").await;
        r.course(10.0, 1.0);
        r.twin_until(3.0, "the first target", |s| {
            s.last_target.is_some_and(|(h, _)| (h - 10.0).abs() < 1e-3)
        })
        .await;
        tokio::time::sleep(Duration::from_millis(150)).await;
        let course = |h| {
            Setpoint::Course(CourseCommand {
                heading_deg: h,
                speed_mps: 1.0,
                depth_m: None,
            })
        };
        // Two changes 30 ms apart: the first goes out now, the second inside the gap.
        r.set(course(20.0));
        r.now_tx.issue(course(20.0));
        tokio::time::sleep(Duration::from_millis(30)).await;
        r.set(course(30.0));
        r.now_tx.issue(course(30.0));
        let t0 = Instant::now();
        r.twin_until(1.0, "the second change", |s| {
            s.last_target.is_some_and(|(h, _)| (h - 30.0).abs() < 1e-3)
        })
        .await;
        let took = t0.elapsed();
        assert!(
            took < Duration::from_millis(300),
            "the change waited {took:?} (the periodic target is 500 ms away)"
        );
        r.finish().await;
    }

    #[tokio::test]
    async fn nan_and_out_of_range_targets_are_never_sent() {
        let mut r = rig(guided_armed(), |c| c.max_speed = 2.0).await;
        r.frontseat(FrontSeatState::AcceptingCommands, "").await;
        r.course(10.0, 1.0);
        r.twin_until(3.0, "a target", |s| {
            s.last_target == Some((10.0, 1.0)) || s.targets > 0
        })
        .await;
        r.course(10.0, 2.5);
        r.until(2.0, "the rejection", |x| {
            is_var(x, "MAVLINK_TARGET_REJECTED", "outside")
        })
        .await;
        r.course(f64::NAN, 1.0);
        r.until(2.0, "the NaN rejection", |x| {
            is_var(x, "MAVLINK_TARGET_REJECTED", "non-finite")
        })
        .await;
        tokio::time::sleep(Duration::from_millis(300)).await;
        let s = r.twin.status();
        let (h, v) = s.last_target.unwrap();
        assert_eq!(v, 0.0, "after bad targets only stops: {h} {v}");
        r.finish().await;
    }

    #[tokio::test]
    async fn a_mavlink1_vehicle_is_answered_in_mavlink1() {
        let mut r = rig(
            TwinConfig {
                speak: Some(MavlinkVersion::V1),
                ..guided_armed()
            },
            |_| {},
        )
        .await;
        r.until(3.0, "MAVLINK_VERSION=1", |x| {
            is_var(x, "MAVLINK_VERSION", "1")
        })
        .await;
        r.course(180.0, 1.0);
        r.twin_until(3.0, "v1 targets", |s| {
            s.targets >= 3 && s.peer_version == Some(MavlinkVersion::V1)
        })
        .await;
        r.finish().await;
    }

    #[tokio::test]
    async fn shutdown_sends_a_stop_and_hold_when_configured() {
        let mut r = rig(guided_armed(), |c| c.hold_on_stop = true).await;
        r.frontseat(FrontSeatState::AcceptingCommands, "").await;
        r.course(0.0, 1.0);
        r.twin_until(3.0, "targets", |s| s.targets >= 3).await;
        r.stop.send(true).unwrap();
        r.twin_until(2.0, "stop then HOLD", |s| {
            s.last_target.is_some_and(|(_, v)| v == 0.0) && s.mode == mode::HOLD
        })
        .await;
        r.driver.await.unwrap().unwrap();
    }

    /// The daemon's end gone without a shutdown signal (the adapter ended first, its
    /// readings receiver dropped): the driver still ends with the zero-velocity target.
    #[tokio::test]
    async fn a_vanished_daemon_leaves_the_rover_stopped() {
        let mut r = rig(guided_armed(), |_| {}).await;
        r.frontseat(FrontSeatState::AcceptingCommands, "").await;
        r.course(0.0, 1.0);
        r.twin_until(3.0, "targets", |s| s.targets >= 3).await;
        // Replacing the receiver drops the one the driver sends to.
        r.readings = mpsc::channel(1).1;
        r.twin_until(2.0, "a stop target", |s| {
            s.last_target.is_some_and(|(_, v)| v == 0.0)
        })
        .await;
        tokio::time::timeout(Duration::from_secs(5), &mut r.driver)
            .await
            .expect("the driver ends")
            .unwrap()
            .unwrap();
    }
}
