//! The VESC driver (platforms spec §2.2, §1e): kind `vesc`, VESC motor controllers in
//! their own ("VESC") CAN mode, through [`backseat_protocols::vesc_can`].
//!
//! ```toml
//! [[driver]]
//! name = "vescs"
//! kind = "vesc"
//! link = "socketcan:can0"      # or "slcan:PATH:BAUD", "bus:NAME"
//! bitrate = 500000             # SLCAN links (VESC's default CAN rate)
//! vesc_ids = [10, 11]          # thruster i is the VESC with CAN id vesc_ids[i]
//! command = "current_rel"      # current_rel | duty | current | rpm
//! max_current = 20.0           # A at full thrust (command = "current")
//! max_erpm = 20000             # ERPM at full thrust (command = "rpm")
//! rate_hz = 50
//! timeout = 1.0                # s: a VESC whose status stops this long is a fault
//! stop_on_silent = true
//! reversible = true
//! command_timeout = 0.5
//! report_hz = 10
//! ```
//!
//! Out: at `rate_hz` (and at once on a setpoint change) one command frame per VESC,
//! addressed to its id, with the thruster's −1…1 scaled as `command` says
//! (SET_CURRENT_REL and SET_DUTY take it as is). A stop is the same command with 0
//! (a released motor, not a brake). Rudders are not VESC's business and are ignored.
//!
//! In: the STATUS broadcasts a VESC sends under its own id (set up in VESC Tool):
//! STATUS (ERPM, motor current), STATUS_4 (FET temperature) and STATUS_5 (input
//! voltage) make up each thruster's [`Reading::Thruster`]; any status frame from a VESC
//! counts as it being alive for [`super::esc::EscHealth`].

use std::sync::Arc;
use std::time::Duration;

use backseat_protocols::can::CanFrame;
use backseat_protocols::msg::{LinkHealth, Reading, Setpoint, ThrusterStatus};
use backseat_protocols::slcan::Bitrate;
use backseat_protocols::vesc_can::{self, Command, StatusFrame, VescFrame};
use serde::Deserialize;
use tokio::time::{Instant, MissedTickBehavior};

use super::esc::{rate, scale, seconds, EscConfigError, EscHealth};
use super::{open, AnyCanLink, CanError, CanLink, CanLinkConfig};
use crate::backoff::{reconnecting, BackoffConfig, Session, SessionEnd};
use crate::driver::{shutdown_signalled, Accepts, Driver, DriverError, DriverIo, DriverTask};

/// Which VESC command carries the thrust.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum VescCommand {
    /// SET_CURRENT_REL, −1…1 of the motor's current limits.
    CurrentRel,
    /// SET_DUTY, −1…1.
    Duty,
    /// SET_CURRENT, ±`max` A.
    Current {
        /// A at full thrust.
        max: f64,
    },
    /// SET_RPM, ±`max` ERPM.
    Rpm {
        /// ERPM at full thrust.
        max: f64,
    },
}

impl VescCommand {
    /// The command for a normalised thrust `v` (already limited to −1…1).
    pub fn frame(&self, v: f64, target: u8) -> CanFrame {
        let c = match *self {
            VescCommand::CurrentRel => Command::current_rel(v),
            VescCommand::Duty => Command::duty(v),
            VescCommand::Current { max } => Command::current_amps(v * max),
            VescCommand::Rpm { max } => Command::rpm((v * max).round() as i32),
        };
        c.to_frame(target)
    }

    /// The normalised thrust a command carries (what a twin makes of it).
    pub fn thrust_of(&self, c: &Command) -> Option<f64> {
        use vesc_can::CommandKind as K;
        let v = match (*self, c.kind) {
            (VescCommand::CurrentRel, K::SetCurrentRel) | (VescCommand::Duty, K::SetDuty) => {
                c.physical()
            }
            (VescCommand::Current { max }, K::SetCurrent) => c.physical() / max,
            (VescCommand::Rpm { max }, K::SetRpm) => c.physical() / max,
            _ => return None,
        };
        Some(v.clamp(-1.0, 1.0))
    }
}

/// The `[[driver]]` table of kind `vesc`, as written.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawVescConfig {
    /// The CAN link.
    pub link: String,
    /// CAN bitrate, bit/s (SLCAN links).
    #[serde(default = "default_bitrate")]
    pub bitrate: u32,
    /// VESC id of each thruster.
    pub vesc_ids: Vec<u8>,
    /// `current_rel`, `duty`, `current` or `rpm`.
    #[serde(default = "default_command")]
    pub command: String,
    /// A at full thrust (`current`).
    #[serde(default)]
    pub max_current: Option<f64>,
    /// ERPM at full thrust (`rpm`).
    #[serde(default)]
    pub max_erpm: Option<f64>,
    /// Command rate, Hz.
    #[serde(default = "default_rate")]
    pub rate_hz: f64,
    /// Silence timeout, s.
    #[serde(default = "default_timeout")]
    pub timeout: f64,
    /// Leave COMMAND while a VESC is silent.
    #[serde(default = "yes")]
    pub stop_on_silent: bool,
    /// Allow reverse.
    #[serde(default = "yes")]
    pub reversible: bool,
    /// Setpoint staleness, s.
    #[serde(default = "default_command_timeout")]
    pub command_timeout: f64,
    /// Thruster readings rate, Hz.
    #[serde(default = "default_report")]
    pub report_hz: f64,
}

fn default_bitrate() -> u32 {
    500_000
}
fn default_command() -> String {
    "current_rel".into()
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

/// The validated config.
#[derive(Debug, Clone)]
pub struct VescConfig {
    /// The CAN link.
    pub link: CanLinkConfig,
    /// SLCAN bitrate.
    pub bitrate: Bitrate,
    /// VESC id of each thruster.
    pub vesc_ids: Vec<u8>,
    /// The thrust command.
    pub command: VescCommand,
    /// Between commands.
    pub period: Duration,
    /// Silence timeout.
    pub timeout: Duration,
    /// Leave COMMAND while a VESC is silent.
    pub stop_on_silent: bool,
    /// Allow reverse.
    pub reversible: bool,
    /// Setpoint staleness.
    pub command_timeout: Duration,
    /// Between thruster readings of one thruster.
    pub report_period: Duration,
    /// Reconnect backoff.
    pub backoff: BackoffConfig,
}

impl RawVescConfig {
    /// Validate.
    pub fn validate(self) -> Result<VescConfig, EscConfigError> {
        let link = self
            .link
            .parse::<CanLinkConfig>()
            .map_err(|e| EscConfigError::new("link", &self.link, e.reason))?;
        let bitrate = Bitrate::from_bps(self.bitrate).ok_or_else(|| {
            EscConfigError::new("bitrate", self.bitrate, "not an SLCAN bitrate (10k…1M)")
        })?;
        if self.vesc_ids.is_empty() {
            return Err(EscConfigError::new("vesc_ids", "[]", "no VESC to drive"));
        }
        for (i, &id) in self.vesc_ids.iter().enumerate() {
            if id == vesc_can::BROADCAST || self.vesc_ids[..i].contains(&id) {
                return Err(EscConfigError::new(
                    "vesc_ids",
                    id,
                    "ids are 0…254, each once",
                ));
            }
        }
        let positive = |key: &'static str, v: Option<f64>| match v {
            Some(v) if v.is_finite() && v > 0.0 => Ok(v),
            Some(v) => Err(EscConfigError::new(key, v, "must be > 0")),
            None => Err(EscConfigError::new(
                key,
                "(missing)",
                "needed by this command",
            )),
        };
        let command = match self.command.as_str() {
            "current_rel" => VescCommand::CurrentRel,
            "duty" => VescCommand::Duty,
            "current" => VescCommand::Current {
                max: positive("max_current", self.max_current)?,
            },
            "rpm" => VescCommand::Rpm {
                max: positive("max_erpm", self.max_erpm)?,
            },
            other => {
                return Err(EscConfigError::new(
                    "command",
                    other,
                    "expected current_rel, duty, current or rpm",
                ))
            }
        };
        Ok(VescConfig {
            link,
            bitrate,
            vesc_ids: self.vesc_ids,
            command,
            period: rate("rate_hz", self.rate_hz, 1.0, 400.0)?,
            timeout: seconds("timeout", self.timeout)?,
            stop_on_silent: self.stop_on_silent,
            reversible: self.reversible,
            command_timeout: seconds("command_timeout", self.command_timeout)?,
            report_period: rate("report_hz", self.report_hz, 0.1, 1000.0)?,
            backoff: BackoffConfig::default(),
        })
    }
}

/// The `vesc` driver.
#[derive(Debug, Clone)]
pub struct Vesc {
    cfg: Arc<VescConfig>,
}

impl Vesc {
    /// A driver with `cfg`.
    pub fn new(cfg: VescConfig) -> Vesc {
        Vesc { cfg: Arc::new(cfg) }
    }
}

impl Driver for Vesc {
    fn kind(&self) -> &'static str {
        "vesc"
    }

    fn describe(&self) -> String {
        format!("{} vescs {:?}", self.cfg.link, self.cfg.vesc_ids)
    }

    fn accepts(&self) -> Accepts {
        Accepts::Thrust
    }

    fn start(&self, io: DriverIo) -> DriverTask {
        let cfg = self.cfg.clone();
        Box::pin(async move {
            let mut io = io;
            let mut s = VescSession::new(cfg.clone(), &io.name);
            s.escs.starting(&io).await?;
            reconnecting(&mut io, cfg.backoff, &mut s).await
        })
    }
}

/// The latest status of one VESC.
#[derive(Debug, Clone, Copy, Default)]
struct Latest {
    erpm: Option<f64>,
    current: Option<f64>,
    temp: Option<f64>,
    volts: Option<f64>,
    reported: Option<Instant>,
}

/// One driver's connect-and-run cycle.
#[derive(Debug)]
pub struct VescSession {
    cfg: Arc<VescConfig>,
    escs: EscHealth,
    latest: Vec<Latest>,
}

impl VescSession {
    /// A session for the driver called `name`.
    pub fn new(cfg: Arc<VescConfig>, name: &str) -> VescSession {
        let labels = cfg
            .vesc_ids
            .iter()
            .enumerate()
            .map(|(i, id)| format!("vesc {id} (thruster {i})"))
            .collect();
        VescSession {
            escs: EscHealth::new(name, labels, cfg.timeout, cfg.stop_on_silent),
            latest: vec![Latest::default(); cfg.vesc_ids.len()],
            cfg,
        }
    }

    async fn send(
        &mut self,
        link: &mut impl CanLink,
        sp: &Setpoint,
        health: &mut LinkHealth,
    ) -> Result<(), CanError> {
        for (i, &id) in self.cfg.vesc_ids.iter().enumerate() {
            let v = match sp {
                Setpoint::Thrust(t) => t.thrusters.get(i).copied().unwrap_or(0.0),
                _ => 0.0,
            };
            let v = scale(v, 1e5, self.cfg.reversible) / 1e5;
            link.transmit(&self.cfg.command.frame(v, id)).await?;
            health.tx += 1;
        }
        Ok(())
    }

    async fn on_frame(&mut self, f: &CanFrame, io: &DriverIo, health: &mut LinkHealth) {
        let Ok(VescFrame::Status { sender, status }) = vesc_can::decode(f) else {
            // Commands (ours, another controller's) and other protocols' frames.
            return;
        };
        let Some(i) = self.cfg.vesc_ids.iter().position(|&id| id == sender) else {
            return;
        };
        health.rx_ok += 1;
        self.escs.seen(i);
        let l = &mut self.latest[i];
        match status {
            StatusFrame::Status1(s) => {
                l.erpm = Some(f64::from(s.erpm));
                l.current = Some(s.current_a());
            }
            StatusFrame::Status4(s) => l.temp = Some(s.temp_fet_c()),
            StatusFrame::Status5(s) => l.volts = Some(s.volts_in()),
            _ => {}
        }
        let now = Instant::now();
        if l.erpm.is_none()
            || l.reported
                .is_some_and(|t| now.duration_since(t) < self.cfg.report_period)
        {
            return;
        }
        l.reported = Some(now);
        let t = ThrusterStatus {
            index: u8::try_from(i).unwrap_or(u8::MAX),
            rpm: l.erpm,
            voltage_v: l.volts,
            current_a: l.current,
            temp_c: l.temp,
            error_count: None,
            power_pct: None,
        };
        let _ = io.readings.send(Reading::Thruster(t)).await;
    }

    /// Run on an open link until it fails or shutdown.
    pub async fn run_on(
        &mut self,
        mut link: impl CanLink,
        io: &mut DriverIo,
        health: &mut LinkHealth,
    ) -> SessionEnd {
        self.escs.reset();
        let every = |d: Duration| {
            let mut i = tokio::time::interval(d);
            i.set_missed_tick_behavior(MissedTickBehavior::Delay);
            i
        };
        let mut cmd = every(self.cfg.period);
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
                    self.send(&mut link, &sp, health).await
                }
                _ = cmd.tick() => {
                    let sp = io.setpoint.current(self.cfg.command_timeout);
                    self.send(&mut link, &sp, health).await
                }
                _ = check.tick() => {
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
                        self.on_frame(&f, io, health).await;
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
        let _ = self.send(&mut link, &Setpoint::Stop, health).await;
        SessionEnd::Shutdown
    }
}

impl Session for VescSession {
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

    #[test]
    fn commands_scale_and_read_back() {
        for (c, v) in [
            (VescCommand::CurrentRel, 0.5),
            (VescCommand::Duty, -0.25),
            (VescCommand::Current { max: 20.0 }, 0.75),
            (VescCommand::Rpm { max: 10000.0 }, -1.0),
        ] {
            let f = c.frame(v, 10);
            assert_eq!(f.id().as_raw() & 0xFF, 10);
            let Ok(VescFrame::Command { target, command }) = vesc_can::decode(&f) else {
                panic!("{f}");
            };
            assert_eq!(target, 10);
            assert!((c.thrust_of(&command).unwrap() - v).abs() < 1e-4, "{c:?}");
        }
        // 51 A to VESC 23 is the doc's example.
        let f = VescCommand::Current { max: 51.0 }.frame(1.0, 23);
        assert_eq!(f.id().as_raw(), 0x0117);
        assert_eq!(f.data(), &[0x00, 0x00, 0xC7, 0x38]);
    }

    #[test]
    fn configs_validate_with_the_key_at_fault() {
        let c: RawVescConfig = toml::from_str("link = \"bus:x\"\nvesc_ids = [10, 11]\n").unwrap();
        let c = c.validate().unwrap();
        assert_eq!(c.command, VescCommand::CurrentRel);
        for (t, key) in [
            ("link = \"bus:x\"\nvesc_ids = []\n", "vesc_ids"),
            ("link = \"bus:x\"\nvesc_ids = [255]\n", "vesc_ids"),
            (
                "link = \"bus:x\"\nvesc_ids = [1]\ncommand = \"current\"\n",
                "max_current",
            ),
            (
                "link = \"bus:x\"\nvesc_ids = [1]\ncommand = \"brake\"\n",
                "command",
            ),
            ("link = \"bus:x\"\nvesc_ids = [1]\nbitrate = 3\n", "bitrate"),
        ] {
            let raw: RawVescConfig = toml::from_str(t).unwrap();
            assert_eq!(raw.validate().unwrap_err().key, key, "{t}");
        }
    }
}
