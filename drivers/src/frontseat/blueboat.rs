//! The BlueBoat front seat over "broker v2" (platforms spec §1d, §1e): the pavlab
//! BlueBoat's Raspberry Pi runs its own thruster, AHRS and GNSS apps, and trades one UDP
//! frame (`<KEY=D:..|KEY=S:..>`, [`backseat_protocols::frontseat::broker`]) each way at
//! 10 Hz with the back seat.
//!
//! * **Link:** `udp:BIND>FRONTSEAT` — the back seat's port (9445 on the vehicle) and the
//!   front seat's (9444). Without a fixed peer, frames go to whoever sent the last frame.
//! * **Out**, every `command_period` (0.1 s): `DESIRED_THRUST_L/R` (percent, −100…100,
//!   thrusters 0 and 1 of the mixer; a vectored mixer's thrust and rudder mixed iM300's
//!   normal way), `ALL_STOP` (1 while the setpoint is a stop, when both thrusts are 0),
//!   `BS_BROKER_TX_COUNT`/`BS_BROKER_RX_COUNT`, and `BS_BROKER_STARTUP_ID` in the first
//!   20 frames so the front seat can re-base its counters after our restart.
//! * **In:** `NAV_LAT_DGNSS`, `NAV_LONG_DGNSS` (fix), `NAV_SPEED_DGNSS`, `NAV_COG_DGNSS`,
//!   `NAV_HEADING_AHRS` (the heading), `NAV_ROLL_AHRS`, `NAV_PITCH_AHRS`, `GYRO_Z_LVL_IMU`
//!   (attitude, yaw rate), `GPS_SATS_DGNSS` and `GPS_HDOP_DGNSS`, `NAVIGATOR_VOLTAGE` and
//!   `NAVIGATOR_CURRENT` (battery), `RC_CONNECTED` and `RC_CH6`. The spec names the
//!   position, speed, course and heading keys; the satellite, DOP and power keys are this
//!   project's names for the "satellite count, DOPs, Navigator voltage/current" it lists.
//! * **Loss accounting:** the front seat's `FS_BROKER_TX_COUNT` against the frames we
//!   received, and our `BS_BROKER_TX_COUNT` against its `FS_BROKER_RX_COUNT`, re-based
//!   whenever its count goes backwards (a front-seat restart); posted as
//!   `BLUEBOAT_RX_LOSS_PCT` / `BLUEBOAT_TX_LOSS_PCT` and in the link's detail.
//! * **Front-seat state:** frames within `frame_timeout` (1 s) = ACCEPTING_COMMANDS;
//!   `RC_CH6 == 2` (RC mixing selected) = IN_CONTROL; no frame for `frame_timeout` =
//!   NOT_CONNECTED (UDP has no connection: the frames are the link).
//!
//! ```toml
//! [[driver]]
//! name = "blueboat"
//! kind = "blueboat"
//! link = "udp:0.0.0.0:9445>192.168.2.2:9444"
//! ```

use std::net::SocketAddr;
use std::time::Duration;

use backseat_protocols::frontseat::broker::Frame;
use backseat_protocols::msg::{
    Attitude, Battery, CourseSpeed, FixQuality, FrontSeatState, FrontSeatStatus, Heading,
    HeadingSource, LinkHealth, NavFix, Reading, Setpoint, VarValue,
};
use serde::Deserialize;
use tokio::net::UdpSocket;
use tokio::time::Instant;

use super::common::{left_right_pct, scaled, secs, FrontSeatReporter};
use crate::backoff::{reconnecting, BackoffConfig, Session, SessionEnd};
use crate::driver::{shutdown_signalled, Accepts, Driver, DriverError, DriverIo, DriverTask};
use crate::link::{open_datagram, LinkConfig};

/// Frames carrying the start-up id.
pub const STARTUP_FRAMES: u64 = 20;

/// `[[driver]] kind = "blueboat"` as written.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct BlueBoatConfig {
    /// `udp:BIND:9445>FRONTSEAT:9444`.
    pub link: String,
    /// Seconds between frames.
    pub command_period: f64,
    /// A setpoint older than this (s) is a stop.
    pub command_timeout: f64,
    /// No frame for this long (s): NOT_CONNECTED.
    pub frame_timeout: f64,
    /// `RC_CH6` value that selects RC mixing (IN_CONTROL).
    pub rc_mixing_ch6: f64,
}

impl Default for BlueBoatConfig {
    fn default() -> Self {
        BlueBoatConfig {
            link: String::new(),
            command_period: 0.1,
            command_timeout: 1.0,
            frame_timeout: 1.0,
            rc_mixing_ch6: 2.0,
        }
    }
}

#[derive(Debug, Clone)]
struct Settings {
    link: LinkConfig,
    command_period: Duration,
    command_timeout: Duration,
    frame_timeout: Duration,
    rc_mixing_ch6: f64,
}

/// The BlueBoat driver.
#[derive(Debug, Clone)]
pub struct BlueBoatDriver {
    s: Settings,
    scale: f64,
}

impl BlueBoatDriver {
    /// Validate a config (opens nothing).
    pub fn new(cfg: BlueBoatConfig) -> Result<BlueBoatDriver, DriverError> {
        if cfg.link.is_empty() {
            return Err(DriverError::config(
                "link is required (udp:0.0.0.0:9445>FRONTSEAT:9444)",
            ));
        }
        let link: LinkConfig = cfg
            .link
            .parse()
            .map_err(|e: crate::link::LinkParseError| DriverError::config(e.to_string()))?;
        if link.is_stream() {
            return Err(DriverError::config(format!(
                "{link}: broker v2 is UDP (udp:BIND>PEER)"
            )));
        }
        Ok(BlueBoatDriver {
            s: Settings {
                link,
                command_period: secs("command_period", cfg.command_period)?,
                command_timeout: secs("command_timeout", cfg.command_timeout)?,
                frame_timeout: secs("frame_timeout", cfg.frame_timeout)?,
                rc_mixing_ch6: cfg.rc_mixing_ch6,
            },
            scale: 1.0,
        })
    }

    /// Run the vehicle-time periods `scale` times faster than the wall clock.
    pub fn with_time_scale(mut self, scale: f64) -> BlueBoatDriver {
        self.scale = scale;
        self
    }
}

impl Driver for BlueBoatDriver {
    fn kind(&self) -> &'static str {
        "blueboat"
    }

    fn describe(&self) -> String {
        format!("{} (broker v2)", self.s.link)
    }

    fn accepts(&self) -> Accepts {
        Accepts::Thrust
    }

    fn start(&self, mut io: DriverIo) -> DriverTask {
        let me = self.clone();
        Box::pin(async move {
            let mut s = me.s.clone();
            s.command_period = scaled(s.command_period, me.scale);
            s.frame_timeout = scaled(s.frame_timeout, me.scale);
            let startup_id = std::time::SystemTime::now()
                .duration_since(std::time::UNIX_EPOCH)
                .map(|d| d.as_secs_f64())
                .unwrap_or(0.0);
            let mut session = BlueBoatSession {
                s,
                fs: FrontSeatReporter::new(),
                counts: Counts::default(),
                startup_id,
                last_frame: None,
                rc_mixing: false,
            };
            session.fs.not_connected(&io, "no broker frame yet").await?;
            reconnecting(
                &mut io,
                BackoffConfig {
                    initial: Duration::from_secs(1),
                    max: Duration::from_secs(10),
                    stable_after: Duration::from_secs(10),
                },
                &mut session,
            )
            .await
        })
    }
}

/// The two directions' counters.
#[derive(Debug, Default, Clone, Copy)]
struct Counts {
    tx: u64,
    rx: u64,
    /// (their first TX count, our RX count then) since the last re-basing.
    rx_base: Option<(f64, u64)>,
    /// (their first RX count, our TX count then).
    tx_base: Option<(f64, u64)>,
    rx_loss_pct: Option<f64>,
    tx_loss_pct: Option<f64>,
    /// The last counts the front seat sent (TX, RX).
    last_theirs: (Option<f64>, Option<f64>),
}

impl Counts {
    fn on_frame(&mut self, their_tx: Option<f64>, their_rx: Option<f64>) {
        let (last_tx, last_rx) = self.last_theirs;
        self.last_theirs = (their_tx.or(last_tx), their_rx.or(last_rx));
        if let Some(t) = their_tx {
            if self.rx_base.is_none() || last_tx.is_some_and(|l| t < l) {
                self.rx_base = Some((t - 1.0, self.rx.saturating_sub(1)));
            }
            if let Some((b, r0)) = self.rx_base {
                let sent = t - b;
                let got = (self.rx - r0) as f64;
                if sent >= 1.0 {
                    self.rx_loss_pct = Some(((sent - got) / sent * 100.0).clamp(0.0, 100.0));
                }
            }
        }
        if let Some(r) = their_rx {
            if self.tx_base.is_none() || last_rx.is_some_and(|l| r < l) {
                self.tx_base = Some((r, self.tx));
            }
            if let Some((b, t0)) = self.tx_base {
                let sent = (self.tx - t0) as f64;
                let got = r - b;
                // Frames in flight count as received; only a gap larger than a few frames
                // is loss.
                if sent >= 1.0 {
                    self.tx_loss_pct =
                        Some(((sent - got - 2.0).max(0.0) / sent * 100.0).clamp(0.0, 100.0));
                }
            }
        }
    }
}

struct BlueBoatSession {
    s: Settings,
    fs: FrontSeatReporter,
    counts: Counts,
    startup_id: f64,
    last_frame: Option<Instant>,
    rc_mixing: bool,
}

impl BlueBoatSession {
    fn status(&self) -> FrontSeatStatus {
        let flowing = self
            .last_frame
            .is_some_and(|t| t.elapsed() <= self.s.frame_timeout);
        let (state, detail) = if !flowing {
            (
                FrontSeatState::NotConnected,
                format!(
                    "no broker frame for {:.1} s",
                    self.s.frame_timeout.as_secs_f64()
                ),
            )
        } else if self.rc_mixing {
            (
                FrontSeatState::InControl,
                "RC mixing selected (RC_CH6)".to_string(),
            )
        } else {
            (
                FrontSeatState::AcceptingCommands,
                "broker frames flowing".to_string(),
            )
        };
        FrontSeatStatus {
            state,
            ignoring_commands: false,
            detail,
        }
    }

    fn frame(&mut self, sp: &Setpoint) -> Vec<u8> {
        let (l, r) = match sp {
            Setpoint::Thrust(t) => left_right_pct(t),
            _ => (0.0, 0.0),
        };
        self.counts.tx += 1;
        let mut f = Frame::new();
        f.set_f64("DESIRED_THRUST_L", l);
        f.set_f64("DESIRED_THRUST_R", r);
        f.set_f64("ALL_STOP", if sp.is_stop() { 1.0 } else { 0.0 });
        f.set_f64("BS_BROKER_TX_COUNT", self.counts.tx as f64);
        f.set_f64("BS_BROKER_RX_COUNT", self.counts.rx as f64);
        if self.counts.tx <= STARTUP_FRAMES {
            f.set_f64("BS_BROKER_STARTUP_ID", self.startup_id);
        }
        f.to_bytes()
    }

    fn readings(&mut self, f: &Frame, out: &mut Vec<Reading>) {
        if let (Some(lat), Some(lon)) = (f.get_f64("NAV_LAT_DGNSS"), f.get_f64("NAV_LONG_DGNSS")) {
            if lat.is_finite() && lon.is_finite() && lat.abs() <= 90.0 && lon.abs() <= 180.0 {
                out.push(Reading::Fix(NavFix {
                    lat_deg: lat,
                    lon_deg: lon,
                    alt_m: None,
                    quality: FixQuality::Gps,
                    sats: f
                        .get_f64("GPS_SATS_DGNSS")
                        .filter(|s| (0.0..=255.0).contains(s))
                        .map(|s| s as u8),
                    hdop: f.get_f64("GPS_HDOP_DGNSS").filter(|h| h.is_finite()),
                    utc_secs_of_day: None,
                }));
            }
        }
        if let Some(sog) = f.get_f64("NAV_SPEED_DGNSS").filter(|v| v.is_finite()) {
            out.push(Reading::CourseSpeed(CourseSpeed {
                cog_deg: f
                    .get_f64("NAV_COG_DGNSS")
                    .filter(|v| v.is_finite())
                    .map(|c| c.rem_euclid(360.0)),
                sog_mps: sog,
            }));
        }
        if let Some(h) = f.get_f64("NAV_HEADING_AHRS").filter(|v| v.is_finite()) {
            out.push(Reading::Heading(Heading {
                heading_deg: h.rem_euclid(360.0),
                source: HeadingSource::FrontSeat,
            }));
        }
        if let (Some(roll), Some(pitch)) = (f.get_f64("NAV_ROLL_AHRS"), f.get_f64("NAV_PITCH_AHRS"))
        {
            out.push(Reading::Attitude(Attitude {
                roll_deg: roll,
                pitch_deg: pitch,
                yaw_rate_dps: f.get_f64("GYRO_Z_LVL_IMU"),
            }));
        }
        if let Some(v) = f.get_f64("NAVIGATOR_VOLTAGE").filter(|v| v.is_finite()) {
            out.push(Reading::Battery(Battery {
                voltage_v: v,
                current_a: f.get_f64("NAVIGATOR_CURRENT").filter(|c| c.is_finite()),
                remaining_pct: None,
            }));
        }
        self.rc_mixing = f.get_f64("RC_CONNECTED").is_some_and(|c| c != 0.0)
            && f.get_f64("RC_CH6") == Some(self.s.rc_mixing_ch6);
        self.counts.on_frame(
            f.get_f64("FS_BROKER_TX_COUNT"),
            f.get_f64("FS_BROKER_RX_COUNT"),
        );
    }
}

impl Session for BlueBoatSession {
    type Link = (UdpSocket, Option<SocketAddr>);

    async fn open(&mut self) -> Result<Self::Link, DriverError> {
        open_datagram(&self.s.link).await
    }

    async fn run(
        &mut self,
        (sock, peer): Self::Link,
        io: &mut DriverIo,
        health: &mut LinkHealth,
    ) -> SessionEnd {
        let mut peer = peer;
        let mut buf = vec![0u8; 4096];
        let mut tick = tokio::time::interval(self.s.command_period);
        tick.set_missed_tick_behavior(tokio::time::MissedTickBehavior::Delay);
        let mut report = tokio::time::interval(Duration::from_secs(1));
        let mut readings = Vec::new();
        // Shutdown, signalled or seen as the daemon's end of a channel gone, leaves the
        // loop to the stop below; only a lost link returns from inside it.
        'session: loop {
            tokio::select! {
                _ = shutdown_signalled(&mut io.shutdown) => break 'session,
                r = sock.recv_from(&mut buf) => {
                    let (n, from) = match r {
                        Ok(x) => x,
                        // An ICMP "port unreachable" from an earlier send: the front seat
                        // is not up yet; keep going.
                        Err(e) if e.kind() == std::io::ErrorKind::ConnectionRefused => continue,
                        Err(e) => return SessionEnd::Lost(format!("recv: {e}")),
                    };
                    match Frame::decode(&buf[..n]) {
                        Ok(f) => {
                            health.rx_ok += 1;
                            self.counts.rx += 1;
                            self.last_frame = Some(Instant::now());
                            if self.s.link_peer_free() {
                                peer = Some(from);
                            }
                            self.readings(&f, &mut readings);
                        }
                        Err(e) => {
                            health.rx_errors += 1;
                            health.detail = format!("bad frame from {from}: {e}");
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
                _ = tick.tick() => {
                    let sp = io.setpoint.current(self.s.command_timeout);
                    if let Some(p) = peer {
                        let frame = self.frame(&sp);
                        match sock.send_to(&frame, p).await {
                            Ok(_) => health.tx += 1,
                            Err(e) if e.kind() == std::io::ErrorKind::ConnectionRefused => {}
                            Err(e) => return SessionEnd::Lost(format!("send: {e}")),
                        }
                    }
                    if self.fs.report(io, self.status()).await.is_err() {
                        break 'session;
                    }
                }
                _ = report.tick() => {
                    let c = self.counts;
                    for (name, v) in [("BLUEBOAT_RX_LOSS_PCT", c.rx_loss_pct), ("BLUEBOAT_TX_LOSS_PCT", c.tx_loss_pct)] {
                        if let Some(v) = v {
                            if io.readings.send(Reading::Var { name: name.into(), value: VarValue::Double(v) }).await.is_err() {
                                break 'session;
                            }
                        }
                    }
                    if c.rx_loss_pct.is_some() || c.tx_loss_pct.is_some() {
                        health.detail = format!(
                            "broker loss: from the front seat {:.1} %, to it {:.1} %",
                            c.rx_loss_pct.unwrap_or(0.0),
                            c.tx_loss_pct.unwrap_or(0.0)
                        );
                    }
                    if io.readings.send(Reading::Link(health.clone())).await.is_err() {
                        break 'session;
                    }
                }
            }
        }
        if let Some(p) = peer {
            let stop = self.frame(&Setpoint::Stop);
            let _ = sock.send_to(&stop, p).await;
        }
        SessionEnd::Shutdown
    }
}

impl Settings {
    /// No fixed peer: answer whoever sent the last frame.
    fn link_peer_free(&self) -> bool {
        matches!(self.link, LinkConfig::Udp { peer: None, .. })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn config_is_checked_without_opening() {
        assert!(BlueBoatDriver::new(BlueBoatConfig::default()).is_err());
        let bad = BlueBoatConfig {
            link: "tcp:127.0.0.1:1".into(),
            ..BlueBoatConfig::default()
        };
        assert!(BlueBoatDriver::new(bad)
            .unwrap_err()
            .message
            .contains("UDP"));
        let d = BlueBoatDriver::new(BlueBoatConfig {
            link: "udp:0.0.0.0:9445>192.168.2.2:9444".into(),
            ..BlueBoatConfig::default()
        })
        .unwrap();
        assert_eq!(d.accepts(), Accepts::Thrust);
    }

    #[test]
    fn loss_counts_rebase_after_a_front_seat_restart() {
        let mut c = Counts::default();
        // Ten frames sent by the front seat (counts 1..=10), eight received.
        for t in [1, 2, 3, 5, 6, 7, 9, 10] {
            c.rx += 1;
            c.on_frame(Some(f64::from(t)), None);
        }
        assert!((c.rx_loss_pct.unwrap() - 20.0).abs() < 1e-9, "{c:?}");
        // It restarts: its count starts again at 1, and no loss since.
        for t in 1..=10 {
            c.rx += 1;
            c.on_frame(Some(f64::from(t)), None);
        }
        assert_eq!(c.rx_loss_pct, Some(0.0), "{c:?}");
    }
}
