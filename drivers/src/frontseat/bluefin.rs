//! The Bluefin Standard Payload Interface front seat ("Huxley"; platforms spec §1b, §1c,
//! §1e), as Goby3's Bluefin driver speaks it, over TCP (port 29500) or a serial line.
//!
//! * **Start-up handshake** (on every connection): the queues are cleared and the
//!   demerits reset, then `$BPLOG,ACK,ON` goes first (so everything after it is
//!   acknowledged), then `$BPLOG,<id>,ON` for NVG, MIS, MSC, NVR, SVS, RVL, SHT, TOP, MBS,
//!   MBE, CTD, DVL, BOY, TRM (CTL too with the `bfctl` hook) and any `extra_bplog`.
//! * **Stop-and-wait queue:** one sentence in flight at a time, waiting for its `$BFACK`;
//!   resent after `resend_after` (5 s), given up after `resend_attempts` (3) writes. Each
//!   give-up is a demerit; more than `allowed_demerits` (3) and the front seat is
//!   *ignoring commands*, which the safety core treats as an error. Unlike Goby the count
//!   clears when the vehicle acknowledges again, or on reconnection, so the back seat
//!   recovers without a restart. A "pending" ACK moves the sentence to a pending list
//!   until its final ACK; an ACK for neither clears both (as Goby does). The heartbeat and
//!   the course command each keep at most one copy queued (the newest). `disable_ack`
//!   sends without waiting, for vehicles that never acknowledge.
//! * **Heartbeat:** `$BPSTS,<time>,1,<status_text>` every `heartbeat_period` (1 s); 0
//!   while the vehicle is ignoring us.
//! * **Payload control** by `accepting_commands_hook`: `bfmsc` (Goby's default: any
//!   `$BFMSC` grants; a `$BFMIS` "Running" is the vehicle's own mission unless we were
//!   granted; any other `$BFMIS` is idle), `bfmis_running` (`$BFMIS` "Running" grants, any
//!   other is idle) or `bfctl` (SPI 1.10+: `$BFCTL,<time>,1` grants, `0` revokes to the
//!   vehicle's control). Granted = ACCEPTING_COMMANDS, the vehicle's own mission =
//!   IN_CONTROL, otherwise IDLE; no link = NOT_CONNECTED.
//! * **Commands:** `$BPRMB` heading, depth (0 without one), speed (m/s, or RPM through
//!   `rpm_table`) only while granted: at once when the course changes noticeably, and every
//!   `command_period` (1 s). When the setpoint becomes a stop after a motion, one stop
//!   `$BPRMB` (`0,0,2,0,0,1`); nothing at all while not granted. `Request::Deploy` sends
//!   the mission-start confirm `$BPSMC,<time>,1`; `Request::Abort` sends
//!   `$BPABT,<time>,backseat abort,<reason>` ahead of everything queued;
//!   `Request::Release` the stop command. At shutdown a stop goes out if we were moving.
//! * **Navigation:** `$BFNVG` gives the fix (quality 1 = GPS, otherwise dead reckoning,
//!   as an AUV under water reports), heading, depth, roll and pitch; `$BFNVR` speed over
//!   ground √(vN²+vE²), course, yaw rate; `$BFRBS` (with `extra_bplog = ["RBS"]`) the
//!   battery. No `$BFNVG` for `nav_timeout` (5 s) is said in the status.

use std::collections::VecDeque;
use std::time::Duration;

use backseat_protocols::frontseat::spi::{
    AckStatus, Config as SpiConfig, Decoder, FromVehicle, Item, Parsed, Rmb, ToVehicle,
};
use backseat_protocols::msg::{
    Attitude, Battery, CourseCommand, CourseSpeed, Depth, FixQuality, FrontSeatState,
    FrontSeatStatus, Heading, HeadingSource, LinkHealth, NavFix, Reading, Request, Setpoint,
};
use backseat_protocols::nmea0183::DEFAULT_MAX_LINE;
use serde::Deserialize;
use tokio::io::{AsyncReadExt, AsyncWriteExt};
use tokio::time::Instant;

use super::common::{scaled, secs, utc_now, ChecksumSetting, FieldCountSetting, FrontSeatReporter};
use crate::backoff::{reconnecting, BackoffConfig, Session, SessionEnd};
use crate::driver::{shutdown_signalled, Accepts, Driver, DriverError, DriverIo, DriverTask};
use crate::link::{open_stream, ByteStream, LinkConfig};

/// How the vehicle signals that the payload may command (Goby's `accepting_commands_hook`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum Hook {
    /// Any `$BFMSC` grants.
    #[default]
    Bfmsc,
    /// `$BFMIS` "Running" grants.
    BfmisRunning,
    /// `$BFCTL` (SPI 1.10+).
    Bfctl,
}

/// `[[driver]] kind = "bluefin"` as written.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct BluefinConfig {
    /// `tcp:HOST:29500` or `serial:PATH:BAUD`.
    pub link: String,
    /// `bfmsc`, `bfmis_running` or `bfctl`.
    pub accepting_commands_hook: Hook,
    /// Do not wait for `$BFACK`.
    pub disable_ack: bool,
    /// Resend an unacknowledged sentence after this many seconds.
    pub resend_after: f64,
    /// Writes of one sentence before giving up on it.
    pub resend_attempts: u32,
    /// Give-ups tolerated before the vehicle counts as ignoring commands.
    pub allowed_demerits: u32,
    /// Seconds between `$BPSTS` heartbeats.
    pub heartbeat_period: f64,
    /// The heartbeat's text.
    pub status_text: String,
    /// No `$BFNVG` for this long (s) is reported.
    pub nav_timeout: f64,
    /// Seconds between `$BPRMB` refreshes while granted.
    pub command_period: f64,
    /// A setpoint older than this (s) is a stop.
    pub command_timeout: f64,
    /// More sentence ids to ask for (`RBS`, `RCM`, ...).
    pub extra_bplog: Vec<String>,
    /// `[[speed m/s, rpm], ...]`: send RPM interpolated from speed instead of m/s.
    pub rpm_table: Vec<[f64; 2]>,
    /// Send `$BPSMC` on deploy.
    pub confirm_mission_start: bool,
    /// Checksum policy.
    pub checksum: ChecksumSetting,
    /// Field-count strictness.
    pub field_count: FieldCountSetting,
    /// Longest line, bytes.
    pub max_line: usize,
    /// First reconnect wait, s.
    pub reconnect_initial: f64,
    /// Longest reconnect wait, s (Goby: 10).
    pub reconnect_max: f64,
}

impl Default for BluefinConfig {
    fn default() -> Self {
        BluefinConfig {
            link: String::new(),
            accepting_commands_hook: Hook::Bfmsc,
            disable_ack: false,
            resend_after: 5.0,
            resend_attempts: 3,
            allowed_demerits: 3,
            heartbeat_period: 1.0,
            status_text: "Deploy".into(),
            nav_timeout: 5.0,
            command_period: 1.0,
            command_timeout: 2.0,
            extra_bplog: Vec::new(),
            rpm_table: Vec::new(),
            confirm_mission_start: true,
            checksum: ChecksumSetting::Validate,
            field_count: FieldCountSetting::Strict,
            max_line: DEFAULT_MAX_LINE,
            reconnect_initial: 1.0,
            reconnect_max: 10.0,
        }
    }
}

/// The sentence ids asked for after `ACK`, as Goby asks.
pub const STANDARD_LOGS: &[&str] = &[
    "NVG", "MIS", "MSC", "NVR", "SVS", "RVL", "SHT", "TOP", "MBS", "MBE", "CTD", "DVL", "BOY",
    "TRM",
];

#[derive(Debug, Clone)]
struct Settings {
    link: LinkConfig,
    hook: Hook,
    disable_ack: bool,
    resend_after: Duration,
    resend_attempts: u32,
    allowed_demerits: u32,
    heartbeat_period: Duration,
    status_text: String,
    nav_timeout: Duration,
    command_period: Duration,
    command_timeout: Duration,
    logs: Vec<String>,
    rpm_table: Vec<(f64, f64)>,
    confirm_mission_start: bool,
    spi: SpiConfig,
    backoff: BackoffConfig,
}

/// The Bluefin driver.
#[derive(Debug, Clone)]
pub struct BluefinDriver {
    s: Settings,
    scale: f64,
}

impl BluefinDriver {
    /// Validate a config (opens nothing).
    pub fn new(cfg: BluefinConfig) -> Result<BluefinDriver, DriverError> {
        if cfg.link.is_empty() {
            return Err(DriverError::config(
                "link is required (tcp:HOST:29500 or serial:PATH:BAUD)",
            ));
        }
        let link: LinkConfig = cfg
            .link
            .parse()
            .map_err(|e: crate::link::LinkParseError| DriverError::config(e.to_string()))?;
        if !link.is_stream() {
            return Err(DriverError::config(format!(
                "{link}: the Bluefin needs TCP or serial"
            )));
        }
        if cfg.resend_attempts == 0 {
            return Err(DriverError::config("resend_attempts must be at least 1"));
        }
        let mut table: Vec<(f64, f64)> = cfg.rpm_table.iter().map(|p| (p[0], p[1])).collect();
        if !table.is_empty() {
            if table.len() < 2 || table.iter().any(|(s, r)| !s.is_finite() || !r.is_finite()) {
                return Err(DriverError::config(
                    "rpm_table needs at least two finite [speed, rpm] pairs",
                ));
            }
            table.sort_by(|a, b| a.0.total_cmp(&b.0));
        }
        let mut logs = Vec::new();
        if !cfg.disable_ack {
            logs.push("ACK".to_string());
        }
        logs.extend(STANDARD_LOGS.iter().map(|s| s.to_string()));
        if cfg.accepting_commands_hook == Hook::Bfctl {
            logs.push("CTL".into());
        }
        for e in &cfg.extra_bplog {
            let id = e.trim().to_ascii_uppercase();
            if id.is_empty() || !id.bytes().all(|b| b.is_ascii_alphanumeric()) {
                return Err(DriverError::config(format!(
                    "extra_bplog: `{e}` is not a sentence id"
                )));
            }
            if !logs.contains(&id) {
                logs.push(id);
            }
        }
        let mut spi = SpiConfig::bluefin();
        spi.checksum = cfg.checksum.into();
        spi.field_count = cfg.field_count.into();
        spi.max_line = cfg.max_line.max(16);
        Ok(BluefinDriver {
            s: Settings {
                link,
                hook: cfg.accepting_commands_hook,
                disable_ack: cfg.disable_ack,
                resend_after: secs("resend_after", cfg.resend_after)?,
                resend_attempts: cfg.resend_attempts,
                allowed_demerits: cfg.allowed_demerits,
                heartbeat_period: secs("heartbeat_period", cfg.heartbeat_period)?,
                status_text: cfg.status_text,
                nav_timeout: secs("nav_timeout", cfg.nav_timeout)?,
                command_period: secs("command_period", cfg.command_period)?,
                command_timeout: secs("command_timeout", cfg.command_timeout)?,
                logs,
                rpm_table: table,
                confirm_mission_start: cfg.confirm_mission_start,
                spi,
                backoff: BackoffConfig {
                    initial: secs("reconnect_initial", cfg.reconnect_initial)?,
                    max: secs("reconnect_max", cfg.reconnect_max)?,
                    stable_after: Duration::from_secs(10),
                },
            },
            scale: 1.0,
        })
    }

    /// Run the vehicle-time periods (resend, heartbeat, command refresh, nav timeout)
    /// `scale` times faster than the wall clock, for `backseat sim --warp`.
    pub fn with_time_scale(mut self, scale: f64) -> BluefinDriver {
        self.scale = scale;
        self
    }
}

impl Driver for BluefinDriver {
    fn kind(&self) -> &'static str {
        "bluefin"
    }

    fn describe(&self) -> String {
        format!("{} (SPI, hook {:?})", self.s.link, self.s.hook)
    }

    fn accepts(&self) -> Accepts {
        Accepts::Course
    }

    fn start(&self, mut io: DriverIo) -> DriverTask {
        let me = self.clone();
        Box::pin(async move {
            let mut s = me.s.clone();
            for d in [
                &mut s.resend_after,
                &mut s.heartbeat_period,
                &mut s.nav_timeout,
                &mut s.command_period,
            ] {
                *d = scaled(*d, me.scale);
            }
            let mut session = BluefinSession {
                decoder: Decoder::new(s.spi),
                s,
                fs: FrontSeatReporter::new(),
                st: State::default(),
            };
            session.fs.not_connected(&io, "connecting").await?;
            let backoff = session.s.backoff;
            reconnecting(&mut io, backoff, &mut session).await
        })
    }
}

/// What one queued sentence is, for coalescing.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Slot {
    Heartbeat,
    Command,
    Other,
}

#[derive(Debug, Clone)]
struct InFlight {
    sentence: ToVehicle,
    sent: Instant,
    writes: u32,
}

#[derive(Debug)]
struct State {
    queue: VecDeque<(Slot, ToVehicle)>,
    in_flight: Option<InFlight>,
    pending: VecDeque<&'static str>,
    demerits: u32,
    state: FrontSeatState,
    why: String,
    last_nav: Option<Instant>,
    roll_pitch: Option<(f64, f64)>,
    /// The last course sent (heading, depth, speed) and when.
    last_course: Option<(CourseCommand, Instant)>,
    moving: bool,
    last_heartbeat: Option<Instant>,
    last_ack_problem: String,
    /// The id of the sentence acknowledged last (a resent sentence may be acked twice).
    last_done: Option<&'static str>,
}

impl Default for State {
    fn default() -> Self {
        State {
            queue: VecDeque::new(),
            in_flight: None,
            pending: VecDeque::new(),
            demerits: 0,
            state: FrontSeatState::Idle,
            why: "connected, no payload control yet".into(),
            last_nav: None,
            roll_pitch: None,
            last_course: None,
            moving: false,
            last_heartbeat: None,
            last_ack_problem: String::new(),
            last_done: None,
        }
    }
}

struct BluefinSession {
    s: Settings,
    decoder: Decoder,
    fs: FrontSeatReporter,
    st: State,
}

fn interpolate(table: &[(f64, f64)], x: f64) -> f64 {
    match table {
        [] => x,
        [only] => only.1,
        _ => {
            let i = table
                .windows(2)
                .position(|w| x <= w[1].0)
                .unwrap_or(table.len() - 2);
            let (a, b) = (table[i], table[i + 1]);
            if b.0 == a.0 {
                return a.1;
            }
            let t = ((x - a.0) / (b.0 - a.0)).clamp(0.0, 1.0);
            a.1 + t * (b.1 - a.1)
        }
    }
}

impl BluefinSession {
    fn ignoring(&self) -> bool {
        self.st.demerits > self.s.allowed_demerits
    }

    fn status(&self) -> FrontSeatStatus {
        let mut detail = self.st.why.clone();
        if self.ignoring() {
            detail = format!(
                "ignoring commands: no $BFACK after {} writes, {} times; {detail}",
                self.s.resend_attempts, self.st.demerits
            );
        }
        if self
            .st
            .last_nav
            .is_none_or(|t| t.elapsed() > self.s.nav_timeout)
        {
            detail.push_str(&format!(
                "; no $BFNVG for {:.1} s",
                self.s.nav_timeout.as_secs_f64()
            ));
        }
        FrontSeatStatus {
            state: self.st.state,
            ignoring_commands: self.ignoring(),
            detail,
        }
    }

    fn enqueue(&mut self, slot: Slot, s: ToVehicle) {
        if slot != Slot::Other {
            if let Some(q) = self.st.queue.iter_mut().find(|(k, _)| *k == slot) {
                q.1 = s;
                return;
            }
        }
        self.st.queue.push_back((slot, s));
    }

    fn granted(&self) -> bool {
        self.st.state == FrontSeatState::AcceptingCommands
    }

    fn set_state(&mut self, state: FrontSeatState, why: String) {
        if state != FrontSeatState::AcceptingCommands {
            // Control left us: nothing of ours steers any more.
            self.st.queue.retain(|(k, _)| *k != Slot::Command);
            self.st.moving = false;
            self.st.last_course = None;
        }
        self.st.state = state;
        self.st.why = why;
    }

    fn on_control(&mut self, v: &FromVehicle) {
        let hook = self.s.hook;
        match v {
            FromVehicle::Msc { text, .. } if hook == Hook::Bfmsc => self.set_state(
                FrontSeatState::AcceptingCommands,
                format!("payload control granted ($BFMSC {text})"),
            ),
            FromVehicle::Mis(m) => {
                if m.running() {
                    match hook {
                        Hook::BfmisRunning => self.set_state(
                            FrontSeatState::AcceptingCommands,
                            format!("payload control granted ($BFMIS {})", m.status),
                        ),
                        Hook::Bfmsc | Hook::Bfctl
                            if !self.granted() && self.st.state != FrontSeatState::InControl =>
                        {
                            self.set_state(
                                FrontSeatState::InControl,
                                format!("the vehicle runs its own mission ($BFMIS {})", m.status),
                            )
                        }
                        _ => {}
                    }
                } else {
                    self.set_state(
                        FrontSeatState::Idle,
                        format!("mission not running ($BFMIS {})", m.status),
                    );
                }
            }
            FromVehicle::Ctl { control, .. } if hook == Hook::Bfctl => {
                if *control {
                    self.set_state(
                        FrontSeatState::AcceptingCommands,
                        "payload control granted ($BFCTL 1)".into(),
                    );
                } else if self.granted() {
                    self.set_state(
                        FrontSeatState::InControl,
                        "payload control revoked ($BFCTL 0)".into(),
                    );
                }
            }
            _ => {}
        }
    }

    fn on_ack(&mut self, a: &backseat_protocols::frontseat::spi::Ack, io: &DriverIo) {
        let id = a.acked.to_ascii_uppercase();
        match a.status {
            AckStatus::Invalid | AckStatus::Failed => {
                self.st.last_ack_problem = format!(
                    "$BFACK: {id} {}: {}",
                    if a.status == AckStatus::Invalid {
                        "invalid"
                    } else {
                        "failed"
                    },
                    a.description
                );
                tracing::warn!(driver = %io.name, problem = %self.st.last_ack_problem, "front seat refused");
            }
            _ => {}
        }
        // The vehicle is listening again.
        self.st.demerits = 0;
        if self
            .st
            .in_flight
            .as_ref()
            .is_some_and(|f| f.sentence.kind() == id)
        {
            if let Some(f) = self.st.in_flight.take() {
                if a.status == AckStatus::Pending {
                    self.st.pending.push_back(f.sentence.kind());
                } else {
                    self.st.last_done = Some(f.sentence.kind());
                }
            }
        } else if self.st.pending.front().is_some_and(|p| *p == id) {
            if a.status != AckStatus::Pending {
                self.st.last_done = self.st.pending.pop_front();
            }
        } else if self.st.last_done.is_some_and(|d| d == id) {
            // A second ACK for what was just acknowledged (we resent it): harmless.
        } else {
            tracing::debug!(driver = %io.name, acked = %id, "ACK for neither the sentence in flight nor a pending one: clearing the queues");
            self.st.queue.clear();
            self.st.pending.clear();
            self.st.in_flight = None;
        }
    }

    fn nav(&mut self, v: &FromVehicle, out: &mut Vec<Reading>) {
        match v {
            FromVehicle::Nvg(n) => {
                if let (Some(lat), Some(lon)) = (n.lat_deg, n.lon_deg) {
                    self.st.last_nav = Some(Instant::now());
                    out.push(Reading::Fix(NavFix {
                        lat_deg: lat,
                        lon_deg: lon,
                        alt_m: None,
                        quality: if n.quality == Some(1) {
                            FixQuality::Gps
                        } else {
                            FixQuality::DeadReckoning
                        },
                        sats: None,
                        hdop: None,
                        utc_secs_of_day: n.time.map(|t| t.seconds_of_day()),
                    }));
                }
                if let Some(h) = n.heading_deg {
                    out.push(Reading::Heading(Heading {
                        heading_deg: h.rem_euclid(360.0),
                        source: HeadingSource::FrontSeat,
                    }));
                }
                if let Some(d) = n.depth_m {
                    out.push(Reading::Depth(Depth { depth_m: d }));
                }
                if let (Some(r), Some(p)) = (n.roll_deg, n.pitch_deg) {
                    self.st.roll_pitch = Some((r, p));
                }
            }
            FromVehicle::Nvr(v) => {
                if let Some(sog) = v.speed_mps() {
                    let cog = match (v.east_mps, v.north_mps) {
                        (Some(e), Some(n)) if sog > 0.0 => {
                            Some(e.atan2(n).to_degrees().rem_euclid(360.0))
                        }
                        _ => None,
                    };
                    out.push(Reading::CourseSpeed(CourseSpeed {
                        cog_deg: cog,
                        sog_mps: sog,
                    }));
                }
                if let Some((r, p)) = self.st.roll_pitch {
                    out.push(Reading::Attitude(Attitude {
                        roll_deg: r,
                        pitch_deg: p,
                        yaw_rate_dps: v.yaw_rate_dps,
                    }));
                }
            }
            FromVehicle::Rbs(r) => {
                if let Some(v) = r.voltage() {
                    out.push(Reading::Battery(Battery {
                        voltage_v: v,
                        current_a: None,
                        remaining_pct: None,
                    }));
                }
            }
            _ => {}
        }
    }

    fn rmb_for(&self, c: &CourseCommand) -> Rmb {
        let depth = c.depth_m.filter(|d| d.is_finite()).unwrap_or(0.0);
        let heading = c.heading_deg.rem_euclid(360.0);
        if c.speed_mps < 0.01 {
            return Rmb::stop(utc_now());
        }
        let mut m = Rmb::course(utc_now(), heading, depth, c.speed_mps);
        if !self.s.rpm_table.is_empty() {
            m.speed = interpolate(&self.s.rpm_table, c.speed_mps);
            m.speed_kind = backseat_protocols::frontseat::spi::RmbSpeed::Rpm;
        }
        m
    }

    /// Queue a course command if one is due.
    fn command(&mut self, sp: &Setpoint, now: Instant) {
        if !self.granted() {
            return;
        }
        match sp {
            Setpoint::Course(c)
                if c.heading_deg.is_finite() && c.speed_mps.is_finite() && c.speed_mps >= 0.01 =>
            {
                let due = match &self.st.last_course {
                    None => true,
                    Some((last, at)) => {
                        let dh = ((c.heading_deg - last.heading_deg + 540.0).rem_euclid(360.0)
                            - 180.0)
                            .abs();
                        let dd = (c.depth_m.unwrap_or(0.0) - last.depth_m.unwrap_or(0.0)).abs();
                        let ds = (c.speed_mps - last.speed_mps).abs();
                        now.duration_since(*at) >= self.s.command_period
                            || dh >= 2.0
                            || dd >= 0.5
                            || ds >= 0.1
                    }
                };
                if due {
                    let m = self.rmb_for(c);
                    self.enqueue(Slot::Command, ToVehicle::Rmb(m));
                    self.st.last_course = Some((*c, now));
                    self.st.moving = true;
                }
            }
            _ => {
                if self.st.moving {
                    self.enqueue(Slot::Command, ToVehicle::Rmb(Rmb::stop(utc_now())));
                    self.st.moving = false;
                    self.st.last_course = None;
                }
            }
        }
    }

    async fn write(
        &self,
        w: &mut (impl tokio::io::AsyncWrite + Unpin),
        s: &ToVehicle,
        health: &mut LinkHealth,
    ) -> Result<(), String> {
        let mut out = Vec::with_capacity(64);
        s.encode(&self.s.spi.talkers, &mut out);
        w.write_all(&out).await.map_err(|e| format!("write: {e}"))?;
        health.tx += 1;
        Ok(())
    }

    /// Send the next queued sentence, resend or give up on the one in flight.
    async fn pump(
        &mut self,
        w: &mut (impl tokio::io::AsyncWrite + Unpin),
        io: &DriverIo,
        health: &mut LinkHealth,
    ) -> Result<(), String> {
        let now = Instant::now();
        if let Some(f) = &self.st.in_flight {
            if now.duration_since(f.sent) < self.s.resend_after {
                return Ok(());
            }
            if f.writes >= self.s.resend_attempts {
                let kind = f.sentence.kind();
                self.st.in_flight = None;
                self.st.demerits += 1;
                tracing::warn!(driver = %io.name, sentence = kind, demerits = self.st.demerits, "no $BFACK: giving up on it");
            } else {
                let s = f.sentence.clone();
                self.write(w, &s, health).await?;
                if let Some(f) = &mut self.st.in_flight {
                    f.writes += 1;
                    f.sent = now;
                }
                return Ok(());
            }
        }
        while let Some((_, s)) = self.st.queue.pop_front() {
            self.write(w, &s, health).await?;
            if self.s.disable_ack {
                continue;
            }
            self.st.in_flight = Some(InFlight {
                sentence: s,
                sent: now,
                writes: 1,
            });
            break;
        }
        Ok(())
    }

    fn handshake(&mut self) {
        self.st = State::default();
        for id in self.s.logs.clone() {
            self.enqueue(Slot::Other, ToVehicle::Log { id, on: true });
        }
    }

    fn heartbeat(&mut self) {
        let ok = !self.ignoring();
        self.enqueue(
            Slot::Heartbeat,
            ToVehicle::Sts {
                time: utc_now(),
                ok,
                text: self.s.status_text.clone(),
            },
        );
        self.st.last_heartbeat = Some(Instant::now());
    }

    async fn session(
        &mut self,
        link: Box<dyn ByteStream>,
        io: &mut DriverIo,
        health: &mut LinkHealth,
    ) -> SessionEnd {
        let (mut rd, mut wr) = tokio::io::split(link);
        self.decoder.clear();
        self.handshake();
        let mut buf = vec![0u8; 4096];
        let tick_every = (self.s.resend_after / 10)
            .min(self.s.heartbeat_period / 4)
            .min(Duration::from_millis(100))
            .max(Duration::from_millis(1));
        let mut tick = tokio::time::interval(tick_every);
        tick.set_missed_tick_behavior(tokio::time::MissedTickBehavior::Delay);
        let mut report = tokio::time::interval(Duration::from_secs(1));
        let mut readings = Vec::new();
        macro_rules! or_lost {
            ($e:expr) => {
                if let Err(e) = $e {
                    return SessionEnd::Lost(e);
                }
            };
        }
        // The daemon's end of a channel gone is a shutdown: leave the loop for the stop
        // below (a label passed in, as macro labels are hygienic).
        macro_rules! or_stop {
            ($l:lifetime, $e:expr) => {
                if $e.is_err() {
                    break $l;
                }
            };
        }
        or_lost!(self.pump(&mut wr, io, health).await);
        if self.fs.report(io, self.status()).await.is_err() {
            return SessionEnd::Shutdown;
        }
        // Shutdown, signalled or seen as the daemon's end of a channel gone, leaves the
        // loop to the stop below; only a lost link returns from inside it.
        'session: loop {
            tokio::select! {
                _ = shutdown_signalled(&mut io.shutdown) => break 'session,
                r = rd.read(&mut buf) => {
                    let n = match r {
                        Ok(0) => return SessionEnd::Lost("the vehicle closed the connection".into()),
                        Ok(n) => n,
                        Err(e) => return SessionEnd::Lost(format!("read: {e}")),
                    };
                    self.decoder.push(&buf[..n]);
                    let mut got = Vec::new();
                    while let Some(item) = self.decoder.next_item() {
                        match item {
                            Item::Parsed(Parsed::Vehicle(v)) => {
                                health.rx_ok += 1;
                                got.push(v);
                            }
                            Item::Parsed(_) => health.rx_ok += 1,
                            Item::Rejected { reason, .. } => {
                                health.rx_errors += 1;
                                health.detail = reason.to_string();
                            }
                        }
                    }
                    for v in &got {
                        match v {
                            FromVehicle::Ack(a) => self.on_ack(a, io),
                            FromVehicle::Msc { .. } | FromVehicle::Mis(_) | FromVehicle::Ctl { .. } => self.on_control(v),
                            FromVehicle::Sht(_) => {
                                tracing::warn!(driver = %io.name, "the vehicle says it is shutting down ($BFSHT)");
                                self.st.why = "the vehicle is shutting down ($BFSHT)".into();
                            }
                            _ => self.nav(v, &mut readings),
                        }
                    }
                    for r in readings.drain(..) {
                        or_stop!('session, io.readings.send(r).await);
                    }
                    let sp = io.setpoint.current(self.s.command_timeout);
                    self.command(&sp, Instant::now());
                    or_lost!(self.pump(&mut wr, io, health).await);
                    or_stop!('session, self.fs.report(io, self.status()).await);
                }
                r = io.setpoint.changed() => {
                    or_stop!('session, r);
                    let sp = io.setpoint.current(self.s.command_timeout);
                    self.command(&sp, Instant::now());
                    or_lost!(self.pump(&mut wr, io, health).await);
                }
                Some(req) = io.requests.recv() => {
                    match req {
                        Request::Deploy if self.s.confirm_mission_start => {
                            self.enqueue(Slot::Other, ToVehicle::Smc { time: utc_now(), value: 1 });
                        }
                        Request::Deploy => {}
                        Request::Abort { reason } => {
                            tracing::warn!(driver = %io.name, %reason, "abort: $BPABT");
                            self.st.queue.push_front((Slot::Other, ToVehicle::Abt {
                                time: utc_now(),
                                what: "backseat abort".into(),
                                reason,
                            }));
                        }
                        Request::Release { .. } => {
                            if self.granted() && self.st.moving {
                                self.enqueue(Slot::Command, ToVehicle::Rmb(Rmb::stop(utc_now())));
                                self.st.moving = false;
                                self.st.last_course = None;
                            }
                        }
                    }
                    or_lost!(self.pump(&mut wr, io, health).await);
                }
                _ = tick.tick() => {
                    let now = Instant::now();
                    if self.st.last_heartbeat.is_none_or(|t| now.duration_since(t) >= self.s.heartbeat_period) {
                        self.heartbeat();
                    }
                    let sp = io.setpoint.current(self.s.command_timeout);
                    self.command(&sp, now);
                    or_lost!(self.pump(&mut wr, io, health).await);
                    or_stop!('session, self.fs.report(io, self.status()).await);
                }
                _ = report.tick() => {
                    if !self.st.last_ack_problem.is_empty() {
                        health.detail = std::mem::take(&mut self.st.last_ack_problem);
                    }
                    or_stop!('session, io.readings.send(Reading::Link(health.clone())).await);
                }
            }
        }
        if self.granted() && self.st.moving {
            let _ = self
                .write(&mut wr, &ToVehicle::Rmb(Rmb::stop(utc_now())), health)
                .await;
            let _ = wr.flush().await;
        }
        SessionEnd::Shutdown
    }
}

impl Session for BluefinSession {
    type Link = Box<dyn ByteStream>;

    async fn open(&mut self) -> Result<Self::Link, DriverError> {
        open_stream(&self.s.link).await
    }

    async fn run(
        &mut self,
        link: Self::Link,
        io: &mut DriverIo,
        health: &mut LinkHealth,
    ) -> SessionEnd {
        let end = self.session(link, io, health).await;
        if let SessionEnd::Lost(why) = &end {
            let _ = self
                .fs
                .not_connected(io, &format!("link lost: {why}"))
                .await;
        }
        end
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rpm_table_interpolates() {
        let t = [(0.0, 0.0), (1.0, 600.0), (2.0, 1000.0)];
        assert_eq!(interpolate(&t, 0.5), 300.0);
        assert_eq!(interpolate(&t, 1.5), 800.0);
        assert_eq!(interpolate(&t, 5.0), 1000.0);
        assert_eq!(interpolate(&t, -1.0), 0.0);
    }

    #[test]
    fn config_is_checked() {
        assert!(BluefinDriver::new(BluefinConfig::default()).is_err());
        let ok = BluefinConfig {
            link: "tcp:10.0.0.2:29500".into(),
            accepting_commands_hook: Hook::Bfctl,
            extra_bplog: vec!["rbs".into()],
            ..BluefinConfig::default()
        };
        let d = BluefinDriver::new(ok.clone()).unwrap();
        assert_eq!(d.s.logs.first().map(String::as_str), Some("ACK"));
        assert!(d.s.logs.iter().any(|l| l == "CTL") && d.s.logs.iter().any(|l| l == "RBS"));
        let bad = BluefinConfig {
            rpm_table: vec![[1.0, 100.0]],
            ..ok.clone()
        };
        assert!(BluefinDriver::new(bad).is_err());
        let bad = BluefinConfig {
            extra_bplog: vec!["N,VG".into()],
            ..ok
        };
        assert!(BluefinDriver::new(bad).is_err());
    }
}

#[cfg(test)]
mod rig_tests {
    use super::*;
    use crate::frontseat::bluefin_twin::{BluefinTwin, BluefinTwinConfig};
    use crate::frontseat::control::TwinControl;
    use crate::frontseat::testkit::Rig;
    use crate::frontseat::twin_util::KinematicVehicle;
    use std::sync::Arc;

    fn setup(
        hook: Hook,
        granted: bool,
    ) -> (
        Rig,
        TwinControl,
        Arc<KinematicVehicle>,
        tokio::sync::watch::Sender<bool>,
    ) {
        let world = Arc::new(KinematicVehicle::new(
            42.358456,
            -71.087589,
            1_797_517_825.0,
        ));
        let control = TwinControl::new(crate::frontseat::control::Flags {
            control: granted,
            ..Default::default()
        });
        let twin = BluefinTwin::bind(
            world.clone(),
            control.clone(),
            BluefinTwinConfig {
                hook,
                nav_hz: 20.0,
                time_scale: 10.0,
                ..BluefinTwinConfig::default()
            },
        )
        .unwrap();
        let addr = twin.local_addr();
        let (stop, stop_rx) = tokio::sync::watch::channel(false);
        tokio::spawn(twin.run(stop_rx));
        let d = BluefinDriver::new(BluefinConfig {
            link: format!("tcp:{addr}"),
            accepting_commands_hook: hook,
            resend_after: 0.5,
            heartbeat_period: 1.0,
            command_period: 1.0,
            nav_timeout: 5.0,
            extra_bplog: vec!["RBS".into()],
            reconnect_initial: 0.05,
            reconnect_max: 0.2,
            ..BluefinConfig::default()
        })
        .unwrap()
        .with_time_scale(10.0);
        (Rig::start(&d), control, world, stop)
    }

    fn course(h: f64, s: f64) -> Setpoint {
        Setpoint::Course(CourseCommand {
            heading_deg: h,
            speed_mps: s,
            depth_m: None,
        })
    }

    fn count(lines: &[String], prefix: &str) -> usize {
        lines.iter().filter(|l| l.starts_with(prefix)).count()
    }

    /// The daemon's end gone without a shutdown signal (the adapter ended first): the
    /// driver still ends with the stop RMB it sends at shutdown.
    #[tokio::test]
    async fn a_vanished_daemon_leaves_the_vehicle_stopped() {
        let (rig, control, _world, _stop) = setup(Hook::Bfmsc, true);
        rig.wait_state(0, FrontSeatState::AcceptingCommands).await;
        let m = control.mark();
        rig.issue(course(90.0, 1.5));
        control
            .wait_for(m, Duration::from_secs(5), |l| {
                l.iter()
                    .any(|s| s.starts_with("$BPRMB,") && s.contains(",90,0,0,1.5,1,0*"))
            })
            .await
            .expect("RMB");
        let m = control.mark();
        rig.abandon().await.unwrap();
        control
            .wait_for(m, Duration::from_secs(5), |l| {
                l.last()
                    .is_some_and(|s| s.starts_with("$BPRMB,") && s.contains(",0,0,2,0,0,1*"))
            })
            .await
            .expect("a last stop RMB when the daemon's end is gone");
    }

    #[tokio::test]
    async fn handshake_grant_commands_revoke_and_recover() {
        let (rig, control, world, _stop) = setup(Hook::Bfmsc, true);
        let fs = rig.wait_state(0, FrontSeatState::AcceptingCommands).await;
        assert!(fs.detail.contains("$BFMSC"), "{fs:?}");
        let lines = control
            .wait_for(0, Duration::from_secs(5), |l| {
                l.iter().any(|s| s.starts_with("$BPLOG,RBS"))
            })
            .await
            .expect("the whole handshake");
        // ACK first, then the standard logs, stop-and-wait (one at a time: the twin
        // answers each before the next is written).
        assert_eq!(lines[0], "$BPLOG,ACK,ON*1E", "{lines:?}");
        let logs: Vec<&String> = lines.iter().filter(|l| l.starts_with("$BPLOG")).collect();
        assert_eq!(logs.len(), 1 + STANDARD_LOGS.len() + 1, "{logs:?}");
        rig.wait(
            0,
            |r| matches!(r, Reading::Fix(f) if f.quality == FixQuality::Gps),
        )
        .await;
        rig.wait(
            0,
            |r| matches!(r, Reading::Battery(b) if (b.voltage_v - 16.2).abs() < 1e-9),
        )
        .await;
        // A heartbeat every second (vehicle time).
        control
            .wait_for(0, Duration::from_secs(5), |l| count(l, "$BPSTS,") >= 2)
            .await
            .expect("heartbeats");
        // Commands while granted.
        let m = control.mark();
        rig.issue(course(90.0, 1.5));
        let got = control
            .wait_for(m, Duration::from_secs(5), |l| {
                l.iter()
                    .any(|s| s.starts_with("$BPRMB,") && s.contains(",90,0,0,1.5,1,0*"))
            })
            .await
            .expect("RMB");
        assert!(got.iter().all(|l| !l.contains(",0,0,2,0,0,1*")), "{got:?}");
        assert_eq!(world.course().map(|c| c.heading_deg), Some(90.0));
        // Stop after motion: one stop RMB.
        let m = control.mark();
        rig.issue(Setpoint::Stop);
        control
            .wait_for(m, Duration::from_secs(5), |l| {
                l.iter()
                    .any(|s| s.starts_with("$BPRMB,") && s.contains(",0,0,2,0,0,1*"))
            })
            .await
            .expect("stop RMB");
        assert_eq!(world.course(), None);
        // Revoked: IDLE, and no RMB while revoked.
        rig.issue(course(180.0, 1.0));
        let mark = rig.mark();
        control.set_control(false);
        let fs = rig.wait_state(mark, FrontSeatState::Idle).await;
        assert!(fs.detail.contains("BFMIS"), "{fs:?}");
        let m = control.mark();
        control
            .wait_for(m, Duration::from_secs(5), |l| count(l, "$BPSTS,") >= 2)
            .await
            .unwrap();
        assert_eq!(count(&control.received_since(m), "$BPRMB"), 0);
        // Granted again: accepting and commanding.
        let mark = rig.mark();
        let m = control.mark();
        control.set_control(true);
        rig.wait_state(mark, FrontSeatState::AcceptingCommands)
            .await;
        control
            .wait_for(m, Duration::from_secs(5), |l| {
                l.iter()
                    .any(|s| s.starts_with("$BPRMB,") && s.contains(",180,0,0,1,1,0*"))
            })
            .await
            .expect("RMB again");
        // Deploy and abort.
        let m = control.mark();
        rig.requests.send(Request::Deploy).await.unwrap();
        rig.requests
            .send(Request::Abort {
                reason: "FS_ERROR".into(),
            })
            .await
            .unwrap();
        let got = control
            .wait_for(m, Duration::from_secs(5), |l| {
                count(l, "$BPSMC,") == 1 && count(l, "$BPABT,") == 1
            })
            .await
            .expect("SMC and ABT");
        assert!(
            got.iter().any(|l| l.contains(",backseat abort,FS_ERROR*")),
            "{got:?}"
        );
        rig.shutdown().await.unwrap();
    }

    #[tokio::test]
    async fn ignored_commands_raise_demerits_and_clear_when_acked_again() {
        let (rig, control, _world, _stop) = setup(Hook::Bfctl, true);
        rig.wait_state(0, FrontSeatState::AcceptingCommands).await;
        let mark = rig.mark();
        let m = control.mark();
        control.set_acting(false);
        let f = rig
            .wait(
                mark,
                |r| matches!(r, Reading::FrontSeat(f) if f.ignoring_commands),
            )
            .await;
        let Reading::FrontSeat(f) = f else {
            unreachable!()
        };
        assert!(f.detail.contains("no $BFACK"), "{f:?}");
        // Stop-and-wait: each sentence written three times, then given up; never two
        // different ones outstanding.
        let sent = control.received_since(m);
        let mut runs: Vec<(String, usize)> = Vec::new();
        for l in &sent {
            match runs.last_mut() {
                Some((last, n)) if last == l => *n += 1,
                _ => runs.push((l.clone(), 1)),
            }
        }
        assert!(runs.len() >= 4, "{sent:?}");
        // Every sentence but the one still in flight was written exactly three times.
        assert!(
            runs[..runs.len() - 1].iter().all(|(_, n)| *n == 3),
            "{runs:?}"
        );
        let mark = rig.mark();
        control.set_acting(true);
        rig.wait(mark, |r| matches!(r, Reading::FrontSeat(f) if !f.ignoring_commands && f.state == FrontSeatState::AcceptingCommands)).await;
        // Revoked by BFCTL 0: IN_CONTROL.
        let mark = rig.mark();
        control.set_control(false);
        let fs = rig.wait_state(mark, FrontSeatState::InControl).await;
        assert!(fs.detail.contains("BFCTL 0"), "{fs:?}");
        // The link drops and comes back: the handshake again, from ACK.
        let mark = rig.mark();
        control.set_link(false);
        rig.wait_state(mark, FrontSeatState::NotConnected).await;
        let m = control.mark();
        control.set_link(true);
        let got = control
            .wait_for(m, Duration::from_secs(5), |l| {
                l.iter().any(|s| s.starts_with("$BPLOG,CTL"))
            })
            .await
            .expect("handshake again");
        assert_eq!(got[0], "$BPLOG,ACK,ON*1E");
        rig.shutdown().await.unwrap();
    }
}
