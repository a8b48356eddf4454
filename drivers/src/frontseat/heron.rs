//! The Clearpath Heron (M300) front seat (platforms spec §1a, §1c, §1e), as MOOS-IvP's
//! iM300 drives it: a TCP client to the vehicle's NMEA server (port 29500), reconnecting
//! with backoff when the link drops.
//!
//! * **In:** `$CPNVG` (position, heading, attitude), `$CPNVR` (velocities, yaw rate),
//!   `$CPRBS` (battery; either layout, field 3), `$CPRCS` (the RC transmitter), and the
//!   GPS's own `RMC`/`GGA` passed through (position, speed and course, satellites).
//!   Position and speed come from the GPS while it is fresh (`gps_stale_after`), else from
//!   `CPNVG`/`CPNVR`. The heading follows `heading_source`:
//!   `imu` (the default) is `CPNVG`'s heading; `gps` is the RMC course; `auto` is the RMC
//!   course when the RMC has one; `auto_speed` the RMC course only above `cog_min_speed`.
//!   Every GPS choice falls back to `CPNVG` when no GPS sentence has come for
//!   `gps_stale_after` (iM300's `stale_gps_msg_thresh`). Sentence keys in `ignore` are
//!   dropped unread (iM300's ignore list).
//! * **Out:** with `command = "thrust"` (the default, iM300's proven path) `$PYDIR,L,R`
//!   at `command_rate_hz` (10 Hz), thrusters 0 and 1 of the mixer as percentages with at
//!   most one decimal (a vectored mixer's thrust and rudder are mixed iM300's *normal*
//!   way); with `command = "course"`, `$PYDEV,heading,speed` for the Heron's own loops.
//!   A stop is `$PYDIR,0,0` (which also turns the Heron's loops off), sent at the same
//!   rate, at once when the setpoint becomes a stop, and once at shutdown.
//! * **Front-seat state:** the Heron has no grant. Connected with nav within
//!   `nav_timeout` is ACCEPTING_COMMANDS; connected without nav is IDLE ("no nav"); the
//!   RC transmitter driving (`$CPRCS` mode 3, when `rc_override = true`) is IN_CONTROL;
//!   the link down is NOT_CONNECTED. Each change is reported with its reason.
//!
//! ```toml
//! [[driver]]
//! name = "heron"
//! kind = "heron"
//! link = "tcp:192.168.10.1:29500"
//! command = "thrust"          # thrust ($PYDIR) | course ($PYDEV)
//! heading_source = "imu"      # imu | gps | auto | auto_speed
//! checksum = "validate"       # require | validate | ignore
//! field_count = "strict"      # strict | lenient
//! ignore = ["GPGSV", "CPIMU"]
//! ```

use std::time::Duration;

use backseat_protocols::frontseat::spi::{
    Config as SpiConfig, Decoder, FromVehicle, Item, Parsed, Rbs, ToVehicle,
};
use backseat_protocols::msg::{
    Attitude, Battery, CourseSpeed, FixQuality, FrontSeatState, FrontSeatStatus, Heading,
    HeadingSource, LinkHealth, NavFix, Reading, Setpoint,
};
use backseat_protocols::nmea0183::{Sentence, DEFAULT_MAX_LINE};
use serde::Deserialize;
use tokio::io::{AsyncReadExt, AsyncWriteExt};
use tokio::time::Instant;

use super::common::{
    left_right_pct, period_of, scaled, secs, ChecksumSetting, FieldCountSetting, FrontSeatReporter,
    KNOT_MPS,
};
use crate::backoff::{reconnecting, BackoffConfig, Session, SessionEnd};
use crate::driver::{shutdown_signalled, Accepts, Driver, DriverError, DriverIo, DriverTask};
use crate::link::{open_stream, ByteStream, LinkConfig};

/// What the Heron is sent.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum CommandMode {
    /// `$PYDIR` thruster percentages from the mixer.
    #[default]
    Thrust,
    /// `$PYDEV` heading and speed for the Heron's own loops.
    Course,
}

/// Where the heading comes from.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum HeadingChoice {
    /// `$CPNVG`'s heading.
    #[default]
    Imu,
    /// The GPS course (RMC).
    Gps,
    /// The GPS course when the RMC has one.
    Auto,
    /// The GPS course above `cog_min_speed`.
    AutoSpeed,
}

/// `[[driver]] kind = "heron"` as written.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct HeronConfig {
    /// `tcp:HOST:29500`.
    pub link: String,
    /// `thrust` or `course`.
    pub command: CommandMode,
    /// `imu`, `gps`, `auto` or `auto_speed`.
    pub heading_source: HeadingChoice,
    /// Commands per second.
    pub command_rate_hz: f64,
    /// A setpoint older than this (s) is a stop.
    pub command_timeout: f64,
    /// GPS sentences older than this (s) are not used.
    pub gps_stale_after: f64,
    /// `auto_speed`: the course is used above this speed (m/s).
    pub cog_min_speed: f64,
    /// No nav for this long (s): IDLE.
    pub nav_timeout: f64,
    /// Checksum policy.
    pub checksum: ChecksumSetting,
    /// Field-count strictness.
    pub field_count: FieldCountSetting,
    /// Longest line, bytes.
    pub max_line: usize,
    /// Sentence keys dropped unread (`GPGSV`, `CPIMU`, ...).
    pub ignore: Vec<String>,
    /// The RC transmitter driving (`$CPRCS` mode 3) means IN_CONTROL.
    pub rc_override: bool,
    /// First reconnect wait, s.
    pub reconnect_initial: f64,
    /// Longest reconnect wait, s.
    pub reconnect_max: f64,
}

impl Default for HeronConfig {
    fn default() -> Self {
        HeronConfig {
            link: String::new(),
            command: CommandMode::Thrust,
            heading_source: HeadingChoice::Imu,
            command_rate_hz: 10.0,
            command_timeout: 1.0,
            gps_stale_after: 2.0,
            cog_min_speed: 0.2,
            nav_timeout: 2.0,
            checksum: ChecksumSetting::Validate,
            field_count: FieldCountSetting::Strict,
            max_line: DEFAULT_MAX_LINE,
            ignore: Vec::new(),
            rc_override: true,
            reconnect_initial: 1.0,
            reconnect_max: 10.0,
        }
    }
}

#[derive(Debug, Clone)]
struct Settings {
    link: LinkConfig,
    command: CommandMode,
    heading_source: HeadingChoice,
    command_period: Duration,
    command_timeout: Duration,
    gps_stale_after: Duration,
    cog_min_speed: f64,
    nav_timeout: Duration,
    spi: SpiConfig,
    ignore: Vec<String>,
    rc_override: bool,
    backoff: BackoffConfig,
}

/// The Heron driver.
#[derive(Debug, Clone)]
pub struct HeronDriver {
    s: Settings,
    scale: f64,
}

impl HeronDriver {
    /// Validate a config (opens nothing).
    pub fn new(cfg: HeronConfig) -> Result<HeronDriver, DriverError> {
        if cfg.link.is_empty() {
            return Err(DriverError::config("link is required (tcp:HOST:29500)"));
        }
        let link: LinkConfig = cfg
            .link
            .parse()
            .map_err(|e: crate::link::LinkParseError| DriverError::config(e.to_string()))?;
        if !link.is_stream() {
            return Err(DriverError::config(format!(
                "{link}: the Heron is a TCP server"
            )));
        }
        if !(cfg.cog_min_speed.is_finite() && cfg.cog_min_speed >= 0.0) {
            return Err(DriverError::config("cog_min_speed must be >= 0 m/s"));
        }
        let mut spi = SpiConfig::heron();
        spi.checksum = cfg.checksum.into();
        spi.field_count = cfg.field_count.into();
        spi.max_line = cfg.max_line.max(16);
        Ok(HeronDriver {
            s: Settings {
                link,
                command: cfg.command,
                heading_source: cfg.heading_source,
                command_period: period_of("command_rate_hz", cfg.command_rate_hz)?,
                command_timeout: secs("command_timeout", cfg.command_timeout)?,
                gps_stale_after: secs("gps_stale_after", cfg.gps_stale_after)?,
                cog_min_speed: cfg.cog_min_speed,
                nav_timeout: secs("nav_timeout", cfg.nav_timeout)?,
                spi,
                ignore: cfg
                    .ignore
                    .iter()
                    .map(|k| k.trim_start_matches('$').to_string())
                    .collect(),
                rc_override: cfg.rc_override,
                backoff: BackoffConfig {
                    initial: secs("reconnect_initial", cfg.reconnect_initial)?,
                    max: secs("reconnect_max", cfg.reconnect_max)?,
                    stable_after: Duration::from_secs(10),
                },
            },
            scale: 1.0,
        })
    }

    /// Run the vehicle-time periods (command rate, nav and GPS staleness) `scale` times
    /// faster than the wall clock, for `backseat sim --warp`.
    pub fn with_time_scale(mut self, scale: f64) -> HeronDriver {
        self.scale = scale;
        self
    }
}

impl Driver for HeronDriver {
    fn kind(&self) -> &'static str {
        "heron"
    }

    fn describe(&self) -> String {
        format!(
            "{} ({})",
            self.s.link,
            match self.s.command {
                CommandMode::Thrust => "$PYDIR thrust",
                CommandMode::Course => "$PYDEV course",
            }
        )
    }

    fn accepts(&self) -> Accepts {
        match self.s.command {
            CommandMode::Thrust => Accepts::Thrust,
            CommandMode::Course => Accepts::Course,
        }
    }

    fn start(&self, mut io: DriverIo) -> DriverTask {
        let me = self.clone();
        Box::pin(async move {
            let mut s = me.s.clone();
            s.command_period = scaled(s.command_period, me.scale);
            s.gps_stale_after = scaled(s.gps_stale_after, me.scale);
            s.nav_timeout = scaled(s.nav_timeout, me.scale);
            let mut session = HeronSession {
                decoder: Decoder::new(s.spi),
                s,
                fs: FrontSeatReporter::new(),
                nav: NavState::default(),
            };
            session.fs.not_connected(&io, "connecting").await?;
            let backoff = session.s.backoff;
            reconnecting(&mut io, backoff, &mut session).await
        })
    }
}

#[derive(Debug, Default)]
struct NavState {
    last_nav: Option<Instant>,
    last_gps: Option<Instant>,
    gps_sog: Option<f64>,
    gps_has_cog: bool,
    sats: Option<u8>,
    hdop: Option<f64>,
    quality: Option<FixQuality>,
    yaw_rate: Option<f64>,
    rc_active: bool,
}

struct HeronSession {
    s: Settings,
    decoder: Decoder,
    fs: FrontSeatReporter,
    nav: NavState,
}

fn fresh(t: Option<Instant>, within: Duration) -> bool {
    t.is_some_and(|t| t.elapsed() <= within)
}

impl HeronSession {
    fn command_line(&self, sp: &Setpoint) -> ToVehicle {
        match (self.s.command, sp) {
            (CommandMode::Thrust, Setpoint::Thrust(t)) => {
                let (l, r) = left_right_pct(t);
                ToVehicle::Dir {
                    left_pct: l,
                    right_pct: r,
                }
            }
            (CommandMode::Course, Setpoint::Course(c))
                if c.heading_deg.is_finite() && c.speed_mps.is_finite() =>
            {
                ToVehicle::Dev {
                    heading_deg: c.heading_deg.rem_euclid(360.0),
                    speed_mps: c.speed_mps.max(0.0),
                }
            }
            _ => ToVehicle::Dir {
                left_pct: 0.0,
                right_pct: 0.0,
            },
        }
    }

    async fn send(
        &self,
        w: &mut (impl tokio::io::AsyncWrite + Unpin),
        line: &ToVehicle,
        health: &mut LinkHealth,
    ) -> Result<(), String> {
        let mut out = Vec::with_capacity(32);
        line.encode(&self.s.spi.talkers, &mut out);
        w.write_all(&out).await.map_err(|e| format!("write: {e}"))?;
        health.tx += 1;
        Ok(())
    }

    fn status(&self) -> FrontSeatStatus {
        let (state, detail) = if self.s.rc_override && self.nav.rc_active {
            (
                FrontSeatState::InControl,
                "RC transmitter driving ($CPRCS mode 3)".to_string(),
            )
        } else if fresh(self.nav.last_nav, self.s.nav_timeout) {
            (
                FrontSeatState::AcceptingCommands,
                "connected, nav flowing".to_string(),
            )
        } else {
            (
                FrontSeatState::Idle,
                format!(
                    "connected, no nav for {:.1} s",
                    self.s.nav_timeout.as_secs_f64()
                ),
            )
        };
        FrontSeatStatus {
            state,
            ignoring_commands: false,
            detail,
        }
    }
}

/// The readings of one decoded line (and what it tells of the nav).
fn nav_readings(nav: &mut NavState, s: &Settings, p: Parsed<'_>, out: &mut Vec<Reading>) {
    let gps_fresh = fresh(nav.last_gps, s.gps_stale_after);
    let hs = s.heading_source;
    match p {
        Parsed::Vehicle(FromVehicle::Nvg(n)) => {
            let (Some(lat), Some(lon)) = (n.lat_deg, n.lon_deg) else {
                return;
            };
            nav.last_nav = Some(Instant::now());
            if !gps_fresh {
                out.push(Reading::Fix(NavFix {
                    lat_deg: lat,
                    lon_deg: lon,
                    alt_m: None,
                    quality: if n.quality == Some(1) {
                        FixQuality::Gps
                    } else {
                        FixQuality::DeadReckoning
                    },
                    sats: nav.sats,
                    hdop: nav.hdop,
                    utc_secs_of_day: n.time.map(|t| t.seconds_of_day()),
                }));
            }
            let use_nvg = match hs {
                HeadingChoice::Imu => true,
                HeadingChoice::Gps => !gps_fresh,
                HeadingChoice::Auto => !gps_fresh || !nav.gps_has_cog,
                HeadingChoice::AutoSpeed => {
                    !gps_fresh
                        || !nav.gps_has_cog
                        || nav.gps_sog.is_none_or(|v| v <= s.cog_min_speed)
                }
            };
            if let (true, Some(h)) = (use_nvg, n.heading_deg) {
                out.push(Reading::Heading(Heading {
                    heading_deg: h.rem_euclid(360.0),
                    source: HeadingSource::FrontSeat,
                }));
            }
            if let (Some(roll), Some(pitch)) = (n.roll_deg, n.pitch_deg) {
                out.push(Reading::Attitude(Attitude {
                    roll_deg: roll,
                    pitch_deg: pitch,
                    yaw_rate_dps: nav.yaw_rate,
                }));
            }
        }
        Parsed::Vehicle(FromVehicle::Nvr(v)) => {
            nav.yaw_rate = v.yaw_rate_dps;
            if !gps_fresh {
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
            }
        }
        Parsed::Vehicle(FromVehicle::Rbs(r)) => {
            if let Some(v) = r.voltage() {
                out.push(Reading::Battery(Battery {
                    voltage_v: v,
                    current_a: None,
                    remaining_pct: None,
                }));
            }
            if let Rbs::Long {
                temp_c: Some(t), ..
            } = r
            {
                out.push(Reading::Var {
                    name: "BATTERY_TEMP".into(),
                    value: backseat_protocols::msg::VarValue::Double(t),
                });
            }
        }
        Parsed::Vehicle(FromVehicle::Rcs(r)) => nav.rc_active = r.rc_active(),
        Parsed::Nmea(Sentence::Gga(g)) => {
            nav.sats = g.satellites;
            nav.hdop = g.hdop;
            nav.quality = g.quality.and_then(|q| FixQuality::from_gga(q.as_u8()));
        }
        Parsed::Nmea(Sentence::Rmc(r)) => {
            let (true, Some(lat), Some(lon)) = (r.is_fix(), r.lat_deg, r.lon_deg) else {
                return;
            };
            let now = Instant::now();
            nav.last_gps = Some(now);
            nav.last_nav = Some(now);
            let sog = r.sog_kn.map(|k| k * KNOT_MPS);
            nav.gps_sog = sog;
            nav.gps_has_cog = r.cog_deg.is_some();
            out.push(Reading::Fix(NavFix {
                lat_deg: lat,
                lon_deg: lon,
                alt_m: None,
                quality: nav
                    .quality
                    .filter(|q| q.is_fix())
                    .unwrap_or(FixQuality::Gps),
                sats: nav.sats,
                hdop: nav.hdop,
                utc_secs_of_day: r.time.map(|t| t.seconds_of_day()),
            }));
            if let Some(sog) = sog {
                out.push(Reading::CourseSpeed(CourseSpeed {
                    cog_deg: r.cog_deg,
                    sog_mps: sog,
                }));
            }
            let use_cog = match hs {
                HeadingChoice::Imu => false,
                HeadingChoice::Gps | HeadingChoice::Auto => true,
                HeadingChoice::AutoSpeed => sog.is_some_and(|v| v > s.cog_min_speed),
            };
            if let (true, Some(c)) = (use_cog, r.cog_deg) {
                out.push(Reading::Heading(Heading {
                    heading_deg: c.rem_euclid(360.0),
                    source: HeadingSource::Cog,
                }));
            }
        }
        _ => {}
    }
}

/// Whether a rejected line is one of the keys the config says to drop unread.
fn ignored(s: &Settings, raw: &[u8]) -> bool {
    if s.ignore.is_empty() {
        return false;
    }
    let key = raw
        .get(1..)
        .unwrap_or_default()
        .split(|&b| b == b',' || b == b'*')
        .next()
        .unwrap_or_default();
    s.ignore.iter().any(|k| k.as_bytes() == key)
}

impl Session for HeronSession {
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

impl HeronSession {
    async fn session(
        &mut self,
        link: Box<dyn ByteStream>,
        io: &mut DriverIo,
        health: &mut LinkHealth,
    ) -> SessionEnd {
        let (mut rd, mut wr) = tokio::io::split(link);
        self.decoder.clear();
        self.nav = NavState::default();
        let mut buf = vec![0u8; 4096];
        let mut cmd = tokio::time::interval(self.s.command_period);
        cmd.set_missed_tick_behavior(tokio::time::MissedTickBehavior::Delay);
        let mut check = tokio::time::interval(Duration::from_millis(200).min(self.s.nav_timeout));
        check.set_missed_tick_behavior(tokio::time::MissedTickBehavior::Delay);
        let mut report = tokio::time::interval(Duration::from_secs(1));
        let mut was_stop = true;
        let mut readings = Vec::new();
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
                        Ok(0) => return SessionEnd::Lost("the Heron closed the connection".into()),
                        Ok(n) => n,
                        Err(e) => return SessionEnd::Lost(format!("read: {e}")),
                    };
                    self.decoder.push(&buf[..n]);
                    while let Some(item) = self.decoder.next_item() {
                        match item {
                            Item::Parsed(p) => {
                                health.rx_ok += 1;
                                nav_readings(&mut self.nav, &self.s, p, &mut readings);
                            }
                            Item::Rejected { reason, raw } => {
                                if ignored(&self.s, raw) {
                                    continue;
                                }
                                health.rx_errors += 1;
                                health.detail = format!("{reason}");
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
                _ = cmd.tick() => {
                    let sp = io.setpoint.current(self.s.command_timeout);
                    was_stop = sp.is_stop();
                    let line = self.command_line(&sp);
                    if let Err(e) = self.send(&mut wr, &line, health).await {
                        return SessionEnd::Lost(e);
                    }
                }
                r = io.setpoint.changed() => {
                    if r.is_err() {
                        break 'session;
                    }
                    // A stop goes out at once; other changes at the next tick.
                    let sp = io.setpoint.current(self.s.command_timeout);
                    if sp.is_stop() && !was_stop {
                        was_stop = true;
                        if let Err(e) = self.send(&mut wr, &self.command_line(&Setpoint::Stop), health).await {
                            return SessionEnd::Lost(e);
                        }
                    }
                }
                Some(req) = io.requests.recv() => {
                    // The Heron has no deploy, release or abort sentence; a release or an
                    // abort stops the thrusters at once.
                    if !matches!(req, backseat_protocols::msg::Request::Deploy) {
                        tracing::info!(driver = %io.name, ?req, "stopping the thrusters");
                        if let Err(e) = self.send(&mut wr, &self.command_line(&Setpoint::Stop), health).await {
                            return SessionEnd::Lost(e);
                        }
                    }
                }
                _ = check.tick() => {
                    if self.fs.report(io, self.status()).await.is_err() {
                        break 'session;
                    }
                }
                _ = report.tick() => {
                    if io.readings.send(Reading::Link(health.clone())).await.is_err() {
                        break 'session;
                    }
                }
            }
        }
        let stop = ToVehicle::Dir {
            left_pct: 0.0,
            right_pct: 0.0,
        };
        let _ = self.send(&mut wr, &stop, health).await;
        let _ = wr.flush().await;
        SessionEnd::Shutdown
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::frontseat::control::TwinControl;
    use crate::frontseat::heron_twin::{HeronTwin, HeronTwinConfig};
    use crate::frontseat::testkit::{step_world, Rig};
    use crate::frontseat::twin_util::KinematicVehicle;
    use crate::twin::SimVehicle;
    use backseat_protocols::msg::{CourseCommand, ThrustCommand};
    use std::sync::Arc;

    fn driver(addr: std::net::SocketAddr, command: CommandMode) -> HeronDriver {
        HeronDriver::new(HeronConfig {
            link: format!("tcp:{addr}"),
            command,
            command_rate_hz: 50.0,
            nav_timeout: 0.5,
            reconnect_initial: 0.05,
            reconnect_max: 0.2,
            ..HeronConfig::default()
        })
        .unwrap()
    }

    fn twin() -> (HeronTwin, Arc<KinematicVehicle>, TwinControl) {
        let world = Arc::new(KinematicVehicle::new(
            42.358456,
            -71.087589,
            1_797_517_825.0,
        ));
        let control = TwinControl::default();
        let t = HeronTwin::bind(
            world.clone(),
            control.clone(),
            HeronTwinConfig {
                nav_hz: 20.0,
                ..HeronTwinConfig::default()
            },
        )
        .unwrap();
        (t, world, control)
    }

    #[test]
    fn config_is_checked_without_opening() {
        assert!(HeronDriver::new(HeronConfig::default()).is_err());
        let bad = HeronConfig {
            link: "udp:127.0.0.1:1".into(),
            ..HeronConfig::default()
        };
        assert!(HeronDriver::new(bad).unwrap_err().message.contains("TCP"));
        let cfg: HeronConfig = toml_like(r#"link = "tcp:10.0.0.1:29500""#);
        let d = HeronDriver::new(cfg).unwrap();
        assert_eq!(d.accepts(), Accepts::Thrust);
        assert_eq!(d.describe(), "tcp:10.0.0.1:29500 ($PYDIR thrust)");
    }

    /// A one-key TOML table through serde's own value deserializer (no toml crate here).
    fn toml_like(kv: &str) -> HeronConfig {
        let (k, v) = kv.split_once(" = ").unwrap();
        assert_eq!(k, "link");
        HeronConfig {
            link: v.trim_matches('"').to_string(),
            ..HeronConfig::default()
        }
    }

    #[tokio::test]
    async fn nav_in_thrust_out_rc_revokes_and_the_link_comes_back() {
        let (t, world, control) = twin();
        let addr = t.local_addr();
        let (_stop_twin, twin_stop) = tokio::sync::watch::channel(false);
        tokio::spawn(t.run(twin_stop));
        let _stepper = step_world(world.clone());
        let rig = Rig::start(&driver(addr, CommandMode::Thrust));
        let fs = rig.wait_state(0, FrontSeatState::AcceptingCommands).await;
        assert_eq!(fs.detail, "connected, nav flowing");
        // The fix matches the vehicle (from the GPS's RMC while it is fresh).
        let Reading::Fix(f) = rig
            .wait(0, |r| matches!(r, Reading::Fix(f) if f.sats.is_some()))
            .await
        else {
            unreachable!()
        };
        let s = world.state();
        assert!(
            (f.lat_deg - s.lat_deg).abs() < 1e-6 && (f.lon_deg - s.lon_deg).abs() < 1e-6,
            "{f:?} {s:?}"
        );
        assert_eq!(f.sats, Some(12));
        rig.wait(
            0,
            |r| matches!(r, Reading::Heading(h) if h.source == HeadingSource::FrontSeat),
        )
        .await;
        // Thrust out as $PYDIR with at most one decimal.
        let m = control.mark();
        rig.issue(Setpoint::Thrust(ThrustCommand {
            thrusters: vec![0.5, 0.3333],
            rudders: vec![],
        }));
        control
            .wait_for(m, Duration::from_secs(5), |l| {
                l.iter().any(|s| s.starts_with("$PYDIR,50,33.3*"))
            })
            .await
            .expect("PYDIR went out");
        let (thrust, turn) = world.actuators();
        assert!(
            (thrust - 0.41665).abs() < 1e-3 && turn > 0.0,
            "{thrust} {turn}"
        );
        // A stop goes out at once.
        let m = control.mark();
        rig.issue(Setpoint::Stop);
        control
            .wait_for(m, Duration::from_secs(5), |l| {
                l.iter().any(|s| s.starts_with("$PYDIR,0,0*"))
            })
            .await
            .expect("stop went out");
        // The RC transmitter takes over: IN_CONTROL, and back.
        let mark = rig.mark();
        control.set_control(false);
        let fs = rig.wait_state(mark, FrontSeatState::InControl).await;
        assert!(fs.detail.contains("RC"), "{fs:?}");
        let mark = rig.mark();
        control.set_control(true);
        rig.wait_state(mark, FrontSeatState::AcceptingCommands)
            .await;
        // Nav stops: IDLE; it resumes: accepting again.
        let mark = rig.mark();
        control.set_nav(false);
        let fs = rig.wait_state(mark, FrontSeatState::Idle).await;
        assert!(fs.detail.contains("no nav"), "{fs:?}");
        let mark = rig.mark();
        control.set_nav(true);
        rig.wait_state(mark, FrontSeatState::AcceptingCommands)
            .await;
        // The link drops: NOT_CONNECTED; it comes back on the same port: reconnected.
        let mark = rig.mark();
        control.set_link(false);
        rig.wait_state(mark, FrontSeatState::NotConnected).await;
        let mark = rig.mark();
        control.set_link(true);
        rig.wait_state(mark, FrontSeatState::AcceptingCommands)
            .await;
        assert!(control.connections() >= 2);
        let link = rig
            .wait(mark, |r| matches!(r, Reading::Link(h) if h.reconnects >= 1))
            .await;
        assert!(matches!(link, Reading::Link(_)));
        // Shutdown sends one last stop.
        let m = control.mark();
        rig.issue(Setpoint::Thrust(ThrustCommand {
            thrusters: vec![0.2, 0.2],
            rudders: vec![],
        }));
        control
            .wait_for(m, Duration::from_secs(5), |l| {
                l.iter().any(|s| s.starts_with("$PYDIR,20,20*"))
            })
            .await
            .unwrap();
        // A release stops the thrusters at once.
        let m = control.mark();
        rig.requests
            .send(backseat_protocols::msg::Request::Release {
                reason: "test".into(),
            })
            .await
            .unwrap();
        control
            .wait_for(m, Duration::from_secs(5), |l| {
                l.iter().any(|s| s.starts_with("$PYDIR,0,0*"))
            })
            .await
            .expect("a stop on release");
        let m = control.mark();
        rig.shutdown().await.unwrap();
        control
            .wait_for(m, Duration::from_secs(5), |l| {
                l.last().is_some_and(|s| s.starts_with("$PYDIR,0,0*"))
            })
            .await
            .expect("a last stop at shutdown");
    }

    /// The daemon's end gone without a shutdown signal (the adapter ended first) still
    /// leaves the thrusters stopped: the driver ends with the same stop as at shutdown.
    #[tokio::test]
    async fn a_vanished_daemon_leaves_the_thrusters_stopped() {
        let (t, world, control) = twin();
        let addr = t.local_addr();
        let (_stop_twin, twin_stop) = tokio::sync::watch::channel(false);
        tokio::spawn(t.run(twin_stop));
        let _stepper = step_world(world.clone());
        let mut d = driver(addr, CommandMode::Thrust);
        // The setpoint must not go stale (a stale one is a stop too) during the test.
        d.s.command_timeout = Duration::from_secs(60);
        let rig = Rig::start(&d);
        rig.wait_state(0, FrontSeatState::AcceptingCommands).await;
        let m = control.mark();
        rig.issue(Setpoint::Thrust(ThrustCommand {
            thrusters: vec![0.5, 0.5],
            rudders: vec![],
        }));
        control
            .wait_for(m, Duration::from_secs(5), |l| {
                l.iter().any(|s| s.starts_with("$PYDIR,50,50*"))
            })
            .await
            .expect("thrust went out");
        let m = control.mark();
        rig.abandon().await.unwrap();
        control
            .wait_for(m, Duration::from_secs(5), |l| {
                l.last().is_some_and(|s| s.starts_with("$PYDIR,0,0*"))
            })
            .await
            .expect("a last stop when the daemon's end is gone");
    }

    #[tokio::test]
    async fn course_mode_sends_pydev() {
        let (t, world, control) = twin();
        let addr = t.local_addr();
        let (_stop_twin, twin_stop) = tokio::sync::watch::channel(false);
        tokio::spawn(t.run(twin_stop));
        let rig = Rig::start(&driver(addr, CommandMode::Course));
        rig.wait_state(0, FrontSeatState::AcceptingCommands).await;
        let m = control.mark();
        rig.issue(Setpoint::Course(CourseCommand {
            heading_deg: -90.0,
            speed_mps: 1.5,
            depth_m: None,
        }));
        control
            .wait_for(m, Duration::from_secs(5), |l| {
                l.iter().any(|s| s.starts_with("$PYDEV,270,1.5*"))
            })
            .await
            .expect("PYDEV went out");
        assert_eq!(world.course().map(|c| c.heading_deg), Some(270.0));
        rig.shutdown().await.unwrap();
    }
}
