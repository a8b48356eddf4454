//! The `mavlink` driver's `[[driver]]` keys (platforms spec §4, §1d), validated into
//! [`Settings`] without opening anything (so `backseat check` works on a bench):
//!
//! ```toml
//! [[driver]]
//! name = "autopilot"
//! kind = "mavlink"
//! connection = "udpin:0.0.0.0:14550"   # udpin/udpout/tcpin/tcpout:IP:PORT, serial:PATH:BAUD
//! system_id = 1              # ours (the vehicle's own id with a companion component id)
//! component_id = 191         # MAV_COMP_ID_ONBOARD_COMPUTER
//! target_system = 0          # the vehicle's; 0 = the first autopilot heard
//! timeout = 3.0              # s without the vehicle's heartbeat = link lost
//! rate_hz = 5.0              # velocity targets per second, 2..=10 (GUID_TIMEOUT is 3 s)
//! max_speed = 3.0            # m/s; a faster (or NaN, or negative) target is never sent
//! hold_on_stop = false       # after a stop's zero-velocity targets, switch to HOLD
//! version = "auto"           # send MAVLink 2, or 1 to a vehicle that speaks 1; "1", "2"
//! command_retries = 3        # COMMAND_LONG tries before the failure is posted
//! command_timeout = 1.0      # s to wait for each COMMAND_ACK
//! setpoint_timeout = 1.0     # s: an older setpoint from the daemon is a stop
//! [driver.streams]           # Hz asked with MAV_CMD_SET_MESSAGE_INTERVAL; 0 = leave as is
//! position = 10.0            # GLOBAL_POSITION_INT
//! attitude = 10.0            # ATTITUDE
//! vfr_hud = 4.0              # VFR_HUD
//! gps = 2.0                  # GPS_RAW_INT
//! sys_status = 1.0           # SYS_STATUS
//! battery = 1.0              # BATTERY_STATUS
//! ekf = 2.0                  # EKF_STATUS_REPORT
//! ```

use std::fmt;
use std::time::Duration;

use backseat_protocols::mavlink::ids;
use serde::Deserialize;

/// The keys as written.
#[derive(Debug, Clone, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct MavlinkConfig {
    /// The crate's connection string.
    pub connection: String,
    /// Our system id.
    #[serde(default = "d_system")]
    pub system_id: u8,
    /// Our component id.
    #[serde(default = "d_component")]
    pub component_id: u8,
    /// The vehicle's system id (0: the first autopilot heard).
    #[serde(default)]
    pub target_system: u8,
    /// Seconds without a vehicle heartbeat before the link counts as lost.
    #[serde(default = "d_timeout")]
    pub timeout: f64,
    /// Targets per second.
    #[serde(default = "d_rate")]
    pub rate_hz: f64,
    /// Fastest target, m/s.
    #[serde(default = "d_max_speed")]
    pub max_speed: f64,
    /// Switch to HOLD after stopping.
    #[serde(default)]
    pub hold_on_stop: bool,
    /// `auto`, `1` or `2`.
    #[serde(default = "d_version")]
    pub version: String,
    /// COMMAND_LONG tries.
    #[serde(default = "d_retries")]
    pub command_retries: u32,
    /// Seconds per COMMAND_ACK.
    #[serde(default = "d_command_timeout")]
    pub command_timeout: f64,
    /// Seconds after which the daemon's setpoint is stale.
    #[serde(default = "d_setpoint_timeout")]
    pub setpoint_timeout: f64,
    /// Telemetry rates.
    #[serde(default)]
    pub streams: StreamRates,
}

fn d_system() -> u8 {
    1
}
fn d_component() -> u8 {
    191
}
fn d_timeout() -> f64 {
    3.0
}
fn d_rate() -> f64 {
    5.0
}
fn d_max_speed() -> f64 {
    3.0
}
fn d_version() -> String {
    "auto".into()
}
fn d_retries() -> u32 {
    3
}
fn d_command_timeout() -> f64 {
    1.0
}
fn d_setpoint_timeout() -> f64 {
    1.0
}

/// Telemetry rates (Hz) asked of the vehicle.
#[derive(Debug, Clone, Deserialize, PartialEq)]
#[serde(deny_unknown_fields, default)]
pub struct StreamRates {
    /// GLOBAL_POSITION_INT.
    pub position: f64,
    /// ATTITUDE.
    pub attitude: f64,
    /// VFR_HUD.
    pub vfr_hud: f64,
    /// GPS_RAW_INT.
    pub gps: f64,
    /// SYS_STATUS.
    pub sys_status: f64,
    /// BATTERY_STATUS.
    pub battery: f64,
    /// EKF_STATUS_REPORT.
    pub ekf: f64,
}

impl Default for StreamRates {
    fn default() -> Self {
        StreamRates {
            position: 10.0,
            attitude: 10.0,
            vfr_hud: 4.0,
            gps: 2.0,
            sys_status: 1.0,
            battery: 1.0,
            ekf: 2.0,
        }
    }
}

/// Which version to send.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum VersionPolicy {
    /// MAVLink 2, or 1 once the vehicle is heard speaking 1.
    Auto,
    /// Always 1.
    V1,
    /// Always 2.
    V2,
}

/// A config that cannot work, naming the key.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("{key}: {reason}")]
pub struct ConfigError {
    /// The key at fault.
    pub key: &'static str,
    /// Why.
    pub reason: String,
}

fn bad(key: &'static str, reason: impl Into<String>) -> ConfigError {
    ConfigError {
        key,
        reason: reason.into(),
    }
}

/// The validated driver settings.
#[derive(Debug, Clone, PartialEq)]
pub struct Settings {
    /// The connection string (checked by the crate's parser).
    pub connection: String,
    /// Ours.
    pub system_id: u8,
    /// Ours.
    pub component_id: u8,
    /// The vehicle's (None: the first autopilot heard).
    pub target_system: Option<u8>,
    /// Heartbeat loss.
    pub timeout: Duration,
    /// Between targets.
    pub target_period: Duration,
    /// Fastest target.
    pub max_speed_mps: f64,
    /// HOLD after a stop.
    pub hold_on_stop: bool,
    /// Which version to send.
    pub version: VersionPolicy,
    /// COMMAND_LONG tries.
    pub command_retries: u32,
    /// Per COMMAND_ACK.
    pub command_timeout: Duration,
    /// Setpoint staleness.
    pub setpoint_timeout: Duration,
    /// (message id, interval µs) to request.
    pub streams: Vec<(u32, i64)>,
}

fn secs(key: &'static str, v: f64, lo: f64, hi: f64) -> Result<Duration, ConfigError> {
    if !(lo..=hi).contains(&v) {
        return Err(bad(key, format!("{v} s is outside {lo}..={hi} s")));
    }
    Ok(Duration::from_secs_f64(v))
}

impl MavlinkConfig {
    /// A config with defaults for `connection`.
    pub fn for_connection(connection: impl Into<String>) -> MavlinkConfig {
        MavlinkConfig {
            connection: connection.into(),
            system_id: d_system(),
            component_id: d_component(),
            target_system: 0,
            timeout: d_timeout(),
            rate_hz: d_rate(),
            max_speed: d_max_speed(),
            hold_on_stop: false,
            version: d_version(),
            command_retries: d_retries(),
            command_timeout: d_command_timeout(),
            setpoint_timeout: d_setpoint_timeout(),
            streams: StreamRates::default(),
        }
    }

    /// Check every key; opens nothing.
    pub fn validate(&self) -> Result<Settings, ConfigError> {
        let scheme = self.connection.split(':').next().unwrap_or_default();
        if !matches!(scheme, "udpin" | "udpout" | "tcpin" | "tcpout" | "serial") {
            return Err(bad(
                "connection",
                format!(
                    "`{}`: expected udpin:IP:PORT, udpout:IP:PORT, tcpin:IP:PORT, \
                     tcpout:HOST:PORT or serial:PATH:BAUD",
                    self.connection
                ),
            ));
        }
        mavlink::ConnectionAddress::parse_address(&self.connection)
            .map_err(|e| bad("connection", format!("`{}`: {e}", self.connection)))?;
        if scheme != "serial" {
            // The crate resolves addresses only when it connects; check the form now.
            let addr = &self.connection[scheme.len() + 1..];
            let ok = match addr.rsplit_once(':') {
                Some((host, port)) => !host.is_empty() && port.parse::<u16>().is_ok(),
                None => false,
            };
            if !ok || (scheme.ends_with("in") && addr.parse::<std::net::SocketAddr>().is_err()) {
                return Err(bad(
                    "connection",
                    format!(
                        "`{}`: expected {scheme}:IP:PORT{}",
                        self.connection,
                        if scheme.ends_with("out") {
                            " (or HOST:PORT)"
                        } else {
                            ""
                        }
                    ),
                ));
            }
        }
        if !(2.0..=10.0).contains(&self.rate_hz) {
            return Err(bad(
                "rate_hz",
                format!("{} Hz is outside 2..=10 Hz", self.rate_hz),
            ));
        }
        if !(self.max_speed.is_finite() && self.max_speed > 0.0 && self.max_speed <= 20.0) {
            return Err(bad(
                "max_speed",
                format!("{} m/s is outside (0, 20] m/s", self.max_speed),
            ));
        }
        let version = match self.version.as_str() {
            "auto" => VersionPolicy::Auto,
            "1" => VersionPolicy::V1,
            "2" => VersionPolicy::V2,
            v => return Err(bad("version", format!("`{v}`: expected auto, 1 or 2"))),
        };
        if self.command_retries == 0 || self.command_retries > 10 {
            return Err(bad("command_retries", "expected 1..=10"));
        }
        let s = &self.streams;
        let mut streams = Vec::new();
        for (key, id, hz) in [
            ("streams.position", ids::GLOBAL_POSITION_INT, s.position),
            ("streams.attitude", ids::ATTITUDE, s.attitude),
            ("streams.vfr_hud", ids::VFR_HUD, s.vfr_hud),
            ("streams.gps", ids::GPS_RAW_INT, s.gps),
            ("streams.sys_status", ids::SYS_STATUS, s.sys_status),
            ("streams.battery", ids::BATTERY_STATUS, s.battery),
            ("streams.ekf", ids::EKF_STATUS_REPORT, s.ekf),
        ] {
            if !(0.0..=50.0).contains(&hz) {
                return Err(bad(key, format!("{hz} Hz is outside 0..=50 Hz")));
            }
            if hz > 0.0 {
                streams.push((id, (1e6 / hz).round() as i64));
            }
        }
        Ok(Settings {
            connection: self.connection.clone(),
            system_id: self.system_id,
            component_id: self.component_id,
            target_system: (self.target_system != 0).then_some(self.target_system),
            timeout: secs("timeout", self.timeout, 0.5, 60.0)?,
            target_period: Duration::from_secs_f64(1.0 / self.rate_hz),
            max_speed_mps: self.max_speed,
            hold_on_stop: self.hold_on_stop,
            version,
            command_retries: self.command_retries,
            command_timeout: secs("command_timeout", self.command_timeout, 0.05, 10.0)?,
            setpoint_timeout: secs("setpoint_timeout", self.setpoint_timeout, 0.1, 10.0)?,
            streams,
        })
    }
}

impl fmt::Display for Settings {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(
            f,
            "{} (sysid {}/{})",
            self.connection, self.system_id, self.component_id
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn parse(extra: &str) -> Result<Settings, String> {
        let text = format!("connection = \"udpout:127.0.0.1:14550\"\n{extra}");
        let c: MavlinkConfig = toml::from_str(&text).map_err(|e| e.to_string())?;
        c.validate().map_err(|e| e.to_string())
    }

    #[test]
    fn defaults_and_streams() {
        let s = parse("").unwrap();
        assert_eq!(s.target_period, Duration::from_millis(200));
        assert_eq!(s.version, VersionPolicy::Auto);
        assert_eq!(s.target_system, None);
        assert!(s.streams.contains(&(33, 100_000)));
        assert_eq!(s.streams.len(), 7);
        let s = parse("target_system = 3\n[streams]\nbattery = 0\n").unwrap();
        assert_eq!(s.target_system, Some(3));
        assert_eq!(s.streams.len(), 6);
    }

    #[test]
    fn bad_keys_are_named() {
        for (extra, key) in [
            ("rate_hz = 1.0", "rate_hz"),
            ("rate_hz = 11.0", "rate_hz"),
            ("max_speed = -1.0", "max_speed"),
            ("version = \"3\"", "version"),
            ("timeout = 0.0", "timeout"),
            ("[streams]\nposition = 100.0", "streams.position"),
        ] {
            let e = parse(extra).unwrap_err();
            assert!(e.starts_with(key), "{extra}: {e}");
        }
        assert!(parse("colour = 1").unwrap_err().contains("unknown field"));
        for c in ["udpbcast:127.0.0.1:1", "file:/tmp/x", "bogus", "udpin:nope"] {
            let e = MavlinkConfig::for_connection(c).validate().unwrap_err();
            assert_eq!(e.key, "connection", "{c}: {e}");
        }
        for c in [
            "udpin:0.0.0.0:14550",
            "tcpout:127.0.0.1:5760",
            "tcpin:127.0.0.1:5760",
            "serial:/dev/ttyUSB0:57600",
        ] {
            MavlinkConfig::for_connection(c).validate().unwrap();
        }
    }
}
