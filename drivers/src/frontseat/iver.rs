//! The OceanServer Iver front seat through its Remote Helm interface (platforms spec §1c,
//! the Iver notes; §1e), as Goby3's Iver driver speaks it: a serial line (19200 baud by
//! default; a TCP serial server works too).
//!
//! * **Request/reply loop:** every `request_period` (0.5 s) the driver sends
//!   `$OSD,G,C,S,P,,,,` (GPS, compass, state, power); the Iver answers with `$OSI` (mode,
//!   position in decimal degrees, speed in knots, true heading, depth in feet) and the
//!   compass line `$C…P…R…T…D…` (pitch and roll). No `$OSI` for `reply_timeout` (3
//!   s of vehicle time) is IDLE.
//! * **Mode table:** the `$OSI` mode character becomes the front-seat state through
//!   `modes` (Goby's `mode_assignments`). By default N (normal: the Iver runs its mission
//!   with Remote Helm) accepts commands, S (stopped) and P (parking) are IDLE, and M/m
//!   (manual override / manual parking), A (servo) and W (mission mode) are IN_CONTROL.
//! * **Commands:** `$OMS,<heading>,<depth>,<max_pitch>,<speed kn>,<timeout s>` every
//!   `command_period` (1 s) while the mode accepts commands and the setpoint is a course;
//!   depth is in feet before Remote Helm v5 and in metres from v5 (`remote_helm_version`).
//!   The Iver drops a command after `oms_timeout` s without a new one (its own safety).
//!   When the setpoint becomes a stop after a motion, one zero-speed `$OMS` at the last
//!   heading; nothing at all while the mode does not accept commands. `Request::Deploy`
//!   sends nothing (the Iver's own mission must be running); `Request::Abort` sends
//!   `$OMSTOP,0`; `Request::Release` the zero-speed `$OMS`.
//!
//! ```toml
//! [[driver]]
//! name = "iver"
//! kind = "iver"
//! link = "serial:/dev/ttyUSB1:19200"
//! remote_helm_version = 5
//! modes = { N = "accepting_commands", W = "in_control" }   # changes to the default table
//! ```

use std::collections::BTreeMap;
use std::time::Duration;

use backseat_protocols::frontseat::iver::{
    standard_request, Decoder, Item, IverSentence, Oms, Osi,
};
use backseat_protocols::msg::{
    Attitude, CourseCommand, CourseSpeed, Depth, FixQuality, FrontSeatState, FrontSeatStatus,
    Heading, HeadingSource, LinkHealth, NavFix, Reading, Request, Setpoint,
};
use serde::Deserialize;
use tokio::io::{AsyncReadExt, AsyncWriteExt};
use tokio::time::Instant;

use super::common::{scaled, secs, ChecksumSetting, FieldCountSetting, FrontSeatReporter};
use super::common::{FOOT_M, KNOT_MPS};
use crate::backoff::{reconnecting, BackoffConfig, Session, SessionEnd};
use crate::driver::{shutdown_signalled, Accepts, Driver, DriverError, DriverIo, DriverTask};
use crate::link::{open_stream, ByteStream, LinkConfig};

/// A front-seat state as written in the `modes` table.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ModeState {
    /// The back seat may command.
    AcceptingCommands,
    /// The Iver drives itself.
    InControl,
    /// Neither.
    Idle,
}

impl From<ModeState> for FrontSeatState {
    fn from(m: ModeState) -> FrontSeatState {
        match m {
            ModeState::AcceptingCommands => FrontSeatState::AcceptingCommands,
            ModeState::InControl => FrontSeatState::InControl,
            ModeState::Idle => FrontSeatState::Idle,
        }
    }
}

/// The default mode table (Goby's default assignments).
pub fn default_modes() -> BTreeMap<char, FrontSeatState> {
    use FrontSeatState::*;
    [
        ('N', AcceptingCommands),
        ('S', Idle),
        ('P', Idle),
        ('M', InControl),
        ('m', InControl),
        ('A', InControl),
        ('W', InControl),
    ]
    .into_iter()
    .collect()
}

/// `[[driver]] kind = "iver"` as written.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct IverConfig {
    /// `serial:PATH:19200` (or `tcp:HOST:PORT` to a serial server).
    pub link: String,
    /// Seconds between `$OSD` requests.
    pub request_period: f64,
    /// No `$OSI` for this long (s): IDLE.
    pub reply_timeout: f64,
    /// Seconds between `$OMS` commands.
    pub command_period: f64,
    /// A setpoint older than this (s) is a stop.
    pub command_timeout: f64,
    /// The `$OMS` timeout field: the Iver drops the command after it (s).
    pub oms_timeout: u32,
    /// The `$OMS` largest pitch, degrees.
    pub max_pitch_deg: f64,
    /// Remote Helm version: depth in feet before 5, metres from 5.
    pub remote_helm_version: u32,
    /// Changes to the mode table: mode character → `accepting_commands` | `in_control`
    /// | `idle`.
    pub modes: BTreeMap<char, ModeState>,
    /// Checksum policy.
    pub checksum: ChecksumSetting,
    /// Field-count strictness.
    pub field_count: FieldCountSetting,
    /// First reconnect wait, s.
    pub reconnect_initial: f64,
    /// Longest reconnect wait, s.
    pub reconnect_max: f64,
}

impl Default for IverConfig {
    fn default() -> Self {
        IverConfig {
            link: String::new(),
            request_period: 0.5,
            reply_timeout: 3.0,
            command_period: 1.0,
            command_timeout: 2.0,
            oms_timeout: 5,
            max_pitch_deg: 20.0,
            remote_helm_version: 5,
            modes: BTreeMap::new(),
            checksum: ChecksumSetting::Validate,
            field_count: FieldCountSetting::Lenient,
            reconnect_initial: 1.0,
            reconnect_max: 10.0,
        }
    }
}

#[derive(Debug, Clone)]
struct Settings {
    link: LinkConfig,
    request_period: Duration,
    reply_timeout: Duration,
    command_period: Duration,
    command_timeout: Duration,
    oms_timeout: u32,
    max_pitch_deg: f64,
    depth_in_feet: bool,
    modes: BTreeMap<char, FrontSeatState>,
    checksum: ChecksumSetting,
    field_count: FieldCountSetting,
    backoff: BackoffConfig,
}

/// The Iver driver.
#[derive(Debug, Clone)]
pub struct IverDriver {
    s: Settings,
    scale: f64,
}

impl IverDriver {
    /// Validate a config (opens nothing).
    pub fn new(cfg: IverConfig) -> Result<IverDriver, DriverError> {
        if cfg.link.is_empty() {
            return Err(DriverError::config(
                "link is required (serial:/dev/ttyUSB1:19200)",
            ));
        }
        let link: LinkConfig = cfg
            .link
            .parse()
            .map_err(|e: crate::link::LinkParseError| DriverError::config(e.to_string()))?;
        if !link.is_stream() {
            return Err(DriverError::config(format!(
                "{link}: Remote Helm is a serial line (or a TCP serial server)"
            )));
        }
        if !(cfg.max_pitch_deg.is_finite() && (0.0..=90.0).contains(&cfg.max_pitch_deg)) {
            return Err(DriverError::config("max_pitch_deg must be 0..90"));
        }
        if cfg.oms_timeout == 0 {
            return Err(DriverError::config("oms_timeout must be >= 1 s"));
        }
        let mut modes = default_modes();
        for (c, m) in &cfg.modes {
            modes.insert(*c, (*m).into());
        }
        Ok(IverDriver {
            s: Settings {
                link,
                request_period: secs("request_period", cfg.request_period)?,
                reply_timeout: secs("reply_timeout", cfg.reply_timeout)?,
                command_period: secs("command_period", cfg.command_period)?,
                command_timeout: secs("command_timeout", cfg.command_timeout)?,
                oms_timeout: cfg.oms_timeout,
                max_pitch_deg: cfg.max_pitch_deg,
                depth_in_feet: cfg.remote_helm_version < 5,
                modes,
                checksum: cfg.checksum,
                field_count: cfg.field_count,
                backoff: BackoffConfig {
                    initial: secs("reconnect_initial", cfg.reconnect_initial)?,
                    max: secs("reconnect_max", cfg.reconnect_max)?,
                    stable_after: Duration::from_secs(10),
                },
            },
            scale: 1.0,
        })
    }

    /// Run the vehicle-time periods `scale` times faster than the wall clock (`backseat
    /// sim --warp`).
    pub fn with_time_scale(mut self, scale: f64) -> IverDriver {
        self.scale = scale;
        self
    }
}

impl Driver for IverDriver {
    fn kind(&self) -> &'static str {
        "iver"
    }

    fn describe(&self) -> String {
        format!("{} (Remote Helm $OSD/$OMS)", self.s.link)
    }

    fn accepts(&self) -> Accepts {
        Accepts::Course
    }

    fn start(&self, mut io: DriverIo) -> DriverTask {
        let me = self.clone();
        Box::pin(async move {
            let mut s = me.s.clone();
            s.request_period = scaled(s.request_period, me.scale);
            s.reply_timeout = scaled(s.reply_timeout, me.scale);
            s.command_period = scaled(s.command_period, me.scale);
            let decoder = Decoder::new(s.checksum.into(), s.field_count.into());
            let mut session = IverSession {
                s,
                decoder,
                fs: FrontSeatReporter::new(),
                last_osi: None,
                mode: None,
                moving: false,
                last_heading: 0.0,
            };
            session.fs.not_connected(&io, "connecting").await?;
            let backoff = session.s.backoff;
            reconnecting(&mut io, backoff, &mut session).await
        })
    }
}

struct IverSession {
    s: Settings,
    decoder: Decoder,
    fs: FrontSeatReporter,
    last_osi: Option<Instant>,
    mode: Option<char>,
    moving: bool,
    last_heading: f64,
}

impl IverSession {
    fn status(&self) -> FrontSeatStatus {
        let answering = self
            .last_osi
            .is_some_and(|t| t.elapsed() <= self.s.reply_timeout);
        let (state, detail) = match (answering, self.mode) {
            (false, _) => (
                FrontSeatState::Idle,
                format!(
                    "connected, no $OSI reply for {:.1} s",
                    self.s.reply_timeout.as_secs_f64()
                ),
            ),
            (true, None) => (FrontSeatState::Idle, "$OSI without a mode".to_string()),
            (true, Some(m)) => match self.s.modes.get(&m) {
                Some(st) => (*st, format!("Iver mode {m}")),
                None => (
                    FrontSeatState::Idle,
                    format!("Iver mode {m} (not in the table)"),
                ),
            },
        };
        FrontSeatStatus {
            state,
            ignoring_commands: false,
            detail,
        }
    }

    fn accepting(&self) -> bool {
        self.status().state == FrontSeatState::AcceptingCommands
    }

    fn oms(&self, c: &CourseCommand) -> IverSentence {
        let depth_m = c.depth_m.filter(|d| d.is_finite()).unwrap_or(0.0).max(0.0);
        IverSentence::Oms(Oms {
            heading_deg: c.heading_deg.rem_euclid(360.0),
            depth: if self.s.depth_in_feet {
                depth_m / FOOT_M
            } else {
                depth_m
            },
            max_pitch_deg: self.s.max_pitch_deg,
            speed_kn: c.speed_mps.max(0.0) / KNOT_MPS,
            timeout_s: self.s.oms_timeout,
        })
    }

    fn stop_oms(&self) -> IverSentence {
        self.oms(&CourseCommand {
            heading_deg: self.last_heading,
            speed_mps: 0.0,
            depth_m: None,
        })
    }

    async fn send(
        w: &mut (impl tokio::io::AsyncWrite + Unpin),
        s: &IverSentence,
        health: &mut LinkHealth,
    ) -> Result<(), String> {
        let mut out = Vec::with_capacity(48);
        s.encode(&mut out);
        w.write_all(&out).await.map_err(|e| format!("write: {e}"))?;
        health.tx += 1;
        Ok(())
    }

    /// What to send for the setpoint now (a course while accepting; one stop after a
    /// motion; else nothing).
    fn command(&mut self, sp: &Setpoint) -> Option<IverSentence> {
        if !self.accepting() {
            self.moving = false;
            return None;
        }
        match sp {
            Setpoint::Course(c) if c.heading_deg.is_finite() && c.speed_mps.is_finite() => {
                self.last_heading = c.heading_deg.rem_euclid(360.0);
                self.moving = c.speed_mps > 0.0;
                Some(self.oms(c))
            }
            _ if self.moving => {
                self.moving = false;
                Some(self.stop_oms())
            }
            _ => None,
        }
    }
}

fn osi_readings(o: &Osi, out: &mut Vec<Reading>) {
    if let (Some(lat), Some(lon)) = (o.lat_deg, o.lon_deg) {
        out.push(Reading::Fix(NavFix {
            lat_deg: lat,
            lon_deg: lon,
            alt_m: None,
            quality: FixQuality::Gps,
            sats: None,
            hdop: None,
            utc_secs_of_day: None,
        }));
    }
    if let Some(kn) = o.speed_kn {
        out.push(Reading::CourseSpeed(CourseSpeed {
            cog_deg: None,
            sog_mps: kn * KNOT_MPS,
        }));
    }
    if let Some(h) = o.heading_deg {
        out.push(Reading::Heading(Heading {
            heading_deg: h.rem_euclid(360.0),
            source: HeadingSource::FrontSeat,
        }));
    }
    if let Some(ft) = o.depth_ft {
        out.push(Reading::Depth(Depth {
            depth_m: ft * FOOT_M,
        }));
    }
}

impl Session for IverSession {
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

impl IverSession {
    async fn session(
        &mut self,
        link: Box<dyn ByteStream>,
        io: &mut DriverIo,
        health: &mut LinkHealth,
    ) -> SessionEnd {
        let (mut rd, mut wr) = tokio::io::split(link);
        self.decoder.clear();
        self.last_osi = None;
        self.mode = None;
        self.moving = false;
        let mut buf = vec![0u8; 2048];
        let mut req = tokio::time::interval(self.s.request_period);
        req.set_missed_tick_behavior(tokio::time::MissedTickBehavior::Delay);
        let mut cmd = tokio::time::interval(self.s.command_period);
        cmd.set_missed_tick_behavior(tokio::time::MissedTickBehavior::Delay);
        let mut report = tokio::time::interval(Duration::from_secs(1));
        let mut readings = Vec::new();
        let mut was_stop = true;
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
                        Ok(0) => return SessionEnd::Lost("the Iver's line closed".into()),
                        Ok(n) => n,
                        Err(e) => return SessionEnd::Lost(format!("read: {e}")),
                    };
                    self.decoder.push(&buf[..n]);
                    while let Some(item) = self.decoder.next_item() {
                        match item {
                            Item::Sentence(IverSentence::Osi(o)) => {
                                health.rx_ok += 1;
                                self.last_osi = Some(Instant::now());
                                self.mode = o.mode;
                                osi_readings(&o, &mut readings);
                            }
                            Item::Sentence(IverSentence::Compass(c)) => {
                                health.rx_ok += 1;
                                if let (Some(roll), Some(pitch)) = (c.roll_deg, c.pitch_deg) {
                                    readings.push(Reading::Attitude(Attitude {
                                        roll_deg: roll,
                                        pitch_deg: pitch,
                                        yaw_rate_dps: None,
                                    }));
                                }
                            }
                            Item::Sentence(_) => health.rx_ok += 1,
                            Item::Rejected { reason, .. } => {
                                health.rx_errors += 1;
                                health.detail = reason.to_string();
                                tracing::debug!(driver = %io.name, %reason, "rejected line");
                            }
                        }
                    }
                    for r in readings.drain(..) {
                        if io.readings.send(r).await.is_err() {
                            break 'session;
                        }
                    }
                    if self.fs.report(io, self.status()).await.is_err() {
                        break 'session;
                    }
                }
                _ = req.tick() => {
                    if let Err(e) = Self::send(&mut wr, &standard_request(), health).await {
                        return SessionEnd::Lost(e);
                    }
                    // The reply timeout is judged at every request.
                    if self.fs.report(io, self.status()).await.is_err() {
                        break 'session;
                    }
                }
                _ = cmd.tick() => {
                    let sp = io.setpoint.current(self.s.command_timeout);
                    was_stop = sp.is_stop();
                    if let Some(line) = self.command(&sp) {
                        if let Err(e) = Self::send(&mut wr, &line, health).await {
                            return SessionEnd::Lost(e);
                        }
                    }
                }
                r = io.setpoint.changed() => {
                    if r.is_err() {
                        break 'session;
                    }
                    let sp = io.setpoint.current(self.s.command_timeout);
                    if sp.is_stop() && !was_stop {
                        was_stop = true;
                        if let Some(line) = self.command(&sp) {
                            if let Err(e) = Self::send(&mut wr, &line, health).await {
                                return SessionEnd::Lost(e);
                            }
                        }
                    }
                }
                Some(rq) = io.requests.recv() => {
                    let line = match rq {
                        Request::Deploy => None,
                        Request::Abort { .. } => Some(IverSentence::OmStop(0)),
                        Request::Release { .. } => {
                            let was = self.moving;
                            self.moving = false;
                            (was && self.accepting()).then(|| self.stop_oms())
                        }
                    };
                    if let Some(line) = line {
                        tracing::info!(driver = %io.name, line = %line.to_line().trim_end(), "request");
                        if let Err(e) = Self::send(&mut wr, &line, health).await {
                            return SessionEnd::Lost(e);
                        }
                    }
                }
                _ = report.tick() => {
                    if io.readings.send(Reading::Link(health.clone())).await.is_err() {
                        break 'session;
                    }
                }
            }
        }
        if self.moving && self.accepting() {
            let _ = Self::send(&mut wr, &self.stop_oms(), health).await;
            let _ = wr.flush().await;
        }
        SessionEnd::Shutdown
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn config_is_checked_without_opening() {
        assert!(IverDriver::new(IverConfig::default()).is_err());
        let bad = IverConfig {
            link: "udp:127.0.0.1:1".into(),
            ..IverConfig::default()
        };
        assert!(IverDriver::new(bad).is_err());
        let d = IverDriver::new(IverConfig {
            link: "serial:/dev/ttyUSB1:19200".into(),
            ..IverConfig::default()
        })
        .unwrap();
        assert_eq!(d.accepts(), Accepts::Course);
        assert_eq!(d.kind(), "iver");
    }

    #[test]
    fn mode_table_overrides_the_default() {
        let d = IverDriver::new(IverConfig {
            link: "serial:/dev/ttyUSB1:19200".into(),
            modes: [('W', ModeState::AcceptingCommands)].into_iter().collect(),
            ..IverConfig::default()
        })
        .unwrap();
        assert_eq!(d.s.modes[&'W'], FrontSeatState::AcceptingCommands);
        assert_eq!(d.s.modes[&'N'], FrontSeatState::AcceptingCommands);
        assert_eq!(d.s.modes[&'M'], FrontSeatState::InControl);
        assert_eq!(d.s.modes[&'P'], FrontSeatState::Idle);
    }
}
