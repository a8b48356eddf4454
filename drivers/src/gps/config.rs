//! The `nmea` and `gpsd` driver kinds' config tables (STYLE §3, two stages: the raw
//! table as written, then validated settings), platforms spec §3.
//!
//! ```toml
//! [[driver]]
//! name = "gps"                      # health: GPS_HEALTH, stale: GPS_STALE
//! kind = "nmea"
//! link = "serial:/dev/ttyUSB0:4800" # or serial:PATH:BAUD:8E1, tcp:HOST:PORT (a gateway)
//! checksum = "require"              # require | if-present | ignore
//! field_count = "strict"            # strict | lenient
//! max_line = 256                    # bytes; longer lines are counted and skipped
//! heading = ["hdt", "ths", "hdg", "cog"]   # heading sources, best first
//! cog_min_speed = 0.5               # m/s: COG is a heading only at or above this
//! source_timeout = 2.0              # s: a better source this recent keeps worse ones quiet
//! deviation = 0.0                   # degrees E+, for HDG without a deviation (optional)
//! variation = -15.2                 # degrees E+, for HDG when neither it nor RMC has one
//! accept_estimated = false          # dead-reckoning/manual/simulated fixes as navigation
//! reopen_after = 10.0               # s without a sentence ⇒ reopen the link (0 = never)
//! health_period = 1.0               # s between link-health reports
//! reconnect_min = 0.25              # s: first wait before reopening; doubles to
//! reconnect_max = 5.0               # s
//!
//! [[driver]]
//! name = "gpsd"
//! kind = "gpsd"
//! link = "tcp:127.0.0.1:2947"       # the default
//! device = "/dev/ttyUSB0"           # watch only this device (optional)
//! accept_estimated = false
//! reopen_after = 10.0
//! health_period = 1.0
//! ```

use std::time::Duration;

use arrayvec::ArrayVec;
use backseat_protocols::nmea0183::{self, ChecksumPolicy, FieldCount, MIN_MAX_LINE};
use serde::Deserialize;

use super::fusion::{FusionConfig, HeadingKind, MAX_HEADING_SOURCES};
use crate::backoff::BackoffConfig;
use crate::link::LinkConfig;

/// A key of a driver table that does not validate.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("{key} = {value}: {reason}")]
pub struct FieldError {
    /// The key at fault.
    pub key: &'static str,
    /// Its value as written.
    pub value: String,
    /// What is wrong.
    pub reason: String,
}

fn field(key: &'static str, value: impl ToString, reason: impl Into<String>) -> FieldError {
    FieldError {
        key,
        value: value.to_string(),
        reason: reason.into(),
    }
}

/// `kind = "nmea"`, as written.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct NmeaConfig {
    /// The link string.
    pub link: String,
    /// `require`, `if-present` or `ignore`.
    #[serde(default = "default_checksum")]
    pub checksum: String,
    /// `strict` or `lenient`.
    #[serde(default = "default_field_count")]
    pub field_count: String,
    /// Longest line, bytes.
    #[serde(default = "default_max_line")]
    pub max_line: usize,
    /// Heading sources, best first.
    #[serde(default = "default_heading")]
    pub heading: Vec<String>,
    /// m/s.
    #[serde(default = "default_cog_min_speed")]
    pub cog_min_speed: f64,
    /// s.
    #[serde(default = "default_source_timeout")]
    pub source_timeout: f64,
    /// Degrees, east positive.
    #[serde(default)]
    pub deviation: Option<f64>,
    /// Degrees, east positive.
    #[serde(default)]
    pub variation: Option<f64>,
    /// Estimated fixes count as navigation.
    #[serde(default)]
    pub accept_estimated: bool,
    /// s; 0 = never.
    #[serde(default = "default_reopen_after")]
    pub reopen_after: f64,
    /// s.
    #[serde(default = "default_health_period")]
    pub health_period: f64,
    /// s.
    #[serde(default = "default_reconnect_min")]
    pub reconnect_min: f64,
    /// s.
    #[serde(default = "default_reconnect_max")]
    pub reconnect_max: f64,
}

fn default_checksum() -> String {
    "require".into()
}
fn default_field_count() -> String {
    "strict".into()
}
fn default_max_line() -> usize {
    nmea0183::DEFAULT_MAX_LINE
}
fn default_heading() -> Vec<String> {
    ["hdt", "ths", "hdg", "cog"].map(String::from).to_vec()
}
fn default_cog_min_speed() -> f64 {
    0.5
}
fn default_source_timeout() -> f64 {
    2.0
}
fn default_reopen_after() -> f64 {
    10.0
}
fn default_health_period() -> f64 {
    1.0
}
fn default_reconnect_min() -> f64 {
    0.25
}
fn default_reconnect_max() -> f64 {
    5.0
}
fn default_gpsd_link() -> String {
    "tcp:127.0.0.1:2947".into()
}

/// Validated `nmea` settings.
#[derive(Debug, Clone, PartialEq)]
pub struct NmeaSettings {
    /// Where the device is.
    pub link: LinkConfig,
    /// Framing and checksum policy.
    pub decoder: nmea0183::Config,
    /// How sentences become readings.
    pub fusion: FusionConfig,
    /// Reopen the link after this long without a sentence.
    pub reopen_after: Option<Duration>,
    /// Between link-health reports.
    pub health_period: Duration,
    /// Reopening.
    pub backoff: BackoffConfig,
}

impl NmeaSettings {
    /// Defaults for `link` (what an empty table but the link gives).
    pub fn new(link: LinkConfig) -> NmeaSettings {
        NmeaSettings {
            link,
            decoder: nmea0183::Config::default(),
            fusion: FusionConfig::default(),
            reopen_after: Some(Duration::from_secs(10)),
            health_period: Duration::from_secs(1),
            backoff: backoff(0.25, 5.0),
        }
    }
}

fn seconds(key: &'static str, v: f64, allow_zero: bool) -> Result<Duration, FieldError> {
    if v.is_finite() && (v > 0.0 || (allow_zero && v == 0.0)) && v < 1e9 {
        Ok(Duration::from_secs_f64(v))
    } else {
        Err(field(
            key,
            v,
            if allow_zero {
                "expected seconds ≥ 0"
            } else {
                "expected seconds > 0"
            },
        ))
    }
}

fn backoff(min: f64, max: f64) -> BackoffConfig {
    BackoffConfig {
        initial: Duration::from_secs_f64(min),
        max: Duration::from_secs_f64(max.max(min)),
        stable_after: Duration::from_secs(10),
    }
}

fn link(text: &str) -> Result<LinkConfig, FieldError> {
    let l: LinkConfig = text
        .parse()
        .map_err(|e| field("link", text, format!("{e}")))?;
    if !l.is_stream() {
        return Err(field(
            "link",
            text,
            "a byte stream is needed (serial or tcp)",
        ));
    }
    Ok(l)
}

impl NmeaConfig {
    /// Validate.
    pub fn validate(&self) -> Result<NmeaSettings, FieldError> {
        let checksum = match self.checksum.as_str() {
            "require" => ChecksumPolicy::Require,
            "if-present" => ChecksumPolicy::ValidateIfPresent,
            "ignore" => ChecksumPolicy::Ignore,
            other => {
                return Err(field(
                    "checksum",
                    other,
                    "expected require, if-present or ignore",
                ))
            }
        };
        let field_count = match self.field_count.as_str() {
            "strict" => FieldCount::Strict,
            "lenient" => FieldCount::Lenient,
            other => return Err(field("field_count", other, "expected strict or lenient")),
        };
        if !(MIN_MAX_LINE..=65536).contains(&self.max_line) {
            return Err(field(
                "max_line",
                self.max_line,
                format!("expected {MIN_MAX_LINE} to 65536 bytes"),
            ));
        }
        let mut heading: ArrayVec<HeadingKind, MAX_HEADING_SOURCES> = ArrayVec::new();
        for h in &self.heading {
            let k = HeadingKind::from_name(h)
                .ok_or_else(|| field("heading", h, "expected hdt, ths, hdg or cog"))?;
            if heading.contains(&k) {
                return Err(field("heading", h, "listed twice"));
            }
            heading.push(k);
        }
        if !(self.cog_min_speed.is_finite() && self.cog_min_speed >= 0.0) {
            return Err(field(
                "cog_min_speed",
                self.cog_min_speed,
                "expected m/s ≥ 0",
            ));
        }
        for (key, v) in [("deviation", self.deviation), ("variation", self.variation)] {
            if let Some(v) = v {
                if !(v.is_finite() && v.abs() <= 180.0) {
                    return Err(field(key, v, "expected degrees in [-180, 180]"));
                }
            }
        }
        let reopen = seconds("reopen_after", self.reopen_after, true)?;
        let min = seconds("reconnect_min", self.reconnect_min, false)?;
        let max = seconds("reconnect_max", self.reconnect_max, false)?;
        Ok(NmeaSettings {
            link: link(&self.link)?,
            decoder: nmea0183::Config {
                checksum,
                field_count,
                max_line: self.max_line,
            },
            fusion: FusionConfig {
                heading,
                cog_min_speed_mps: self.cog_min_speed,
                source_timeout: seconds("source_timeout", self.source_timeout, false)?,
                deviation_deg: self.deviation,
                variation_deg: self.variation,
                accept_estimated: self.accept_estimated,
            },
            reopen_after: (!reopen.is_zero()).then_some(reopen),
            health_period: seconds("health_period", self.health_period, false)?,
            backoff: backoff(min.as_secs_f64(), max.as_secs_f64()),
        })
    }
}

/// `kind = "gpsd"`, as written.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct GpsdConfig {
    /// gpsd's address (`tcp:HOST:PORT`).
    #[serde(default = "default_gpsd_link")]
    pub link: String,
    /// Watch only this device.
    #[serde(default)]
    pub device: Option<String>,
    /// Estimated fixes count as navigation.
    #[serde(default)]
    pub accept_estimated: bool,
    /// s; 0 = never.
    #[serde(default = "default_reopen_after")]
    pub reopen_after: f64,
    /// s.
    #[serde(default = "default_health_period")]
    pub health_period: f64,
    /// s.
    #[serde(default = "default_reconnect_min")]
    pub reconnect_min: f64,
    /// s.
    #[serde(default = "default_reconnect_max")]
    pub reconnect_max: f64,
}

/// Validated `gpsd` settings.
#[derive(Debug, Clone, PartialEq)]
pub struct GpsdSettings {
    /// gpsd's address.
    pub link: LinkConfig,
    /// Watch only this device.
    pub device: Option<String>,
    /// Estimated fixes count as navigation.
    pub accept_estimated: bool,
    /// Reopen after this long without a report.
    pub reopen_after: Option<Duration>,
    /// Between link-health reports.
    pub health_period: Duration,
    /// Reopening.
    pub backoff: BackoffConfig,
}

impl GpsdConfig {
    /// Validate.
    pub fn validate(&self) -> Result<GpsdSettings, FieldError> {
        let l = link(&self.link)?;
        if !matches!(l, LinkConfig::TcpClient(_)) {
            return Err(field(
                "link",
                &self.link,
                "gpsd is reached over tcp:HOST:PORT",
            ));
        }
        let reopen = seconds("reopen_after", self.reopen_after, true)?;
        let min = seconds("reconnect_min", self.reconnect_min, false)?;
        let max = seconds("reconnect_max", self.reconnect_max, false)?;
        Ok(GpsdSettings {
            link: l,
            device: self.device.clone(),
            accept_estimated: self.accept_estimated,
            reopen_after: (!reopen.is_zero()).then_some(reopen),
            health_period: seconds("health_period", self.health_period, false)?,
            backoff: backoff(min.as_secs_f64(), max.as_secs_f64()),
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn nmea(toml_text: &str) -> Result<NmeaSettings, String> {
        let c: NmeaConfig = toml::from_str(toml_text).map_err(|e| e.to_string())?;
        c.validate().map_err(|e| e.to_string())
    }

    #[test]
    fn defaults_and_overrides() {
        let s = nmea("link = \"serial:/dev/ttyUSB0:4800\"").unwrap();
        assert_eq!(s.link.to_string(), "serial:/dev/ttyUSB0:4800");
        assert_eq!(s.decoder, nmea0183::Config::default());
        assert_eq!(s.fusion, FusionConfig::default());
        assert_eq!(s.reopen_after, Some(Duration::from_secs(10)));
        let s = nmea(
            "link = \"tcp:127.0.0.1:10110\"\nchecksum = \"if-present\"\nfield_count = \"lenient\"\n\
             heading = [\"HDG\", \"cog\"]\nvariation = -15.2\nreopen_after = 0\nmax_line = 82",
        )
        .unwrap();
        assert_eq!(s.decoder.checksum, ChecksumPolicy::ValidateIfPresent);
        assert_eq!(s.decoder.field_count, FieldCount::Lenient);
        assert_eq!(s.decoder.max_line, 82);
        assert_eq!(
            s.fusion.heading.as_slice(),
            [HeadingKind::Hdg, HeadingKind::Cog]
        );
        assert_eq!(s.fusion.variation_deg, Some(-15.2));
        assert_eq!(s.reopen_after, None);
    }

    #[test]
    fn errors_name_the_key() {
        for (t, key) in [
            ("link = \"udp:127.0.0.1:5\"", "link"),
            ("link = \"ttyUSB0\"", "link"),
            ("link = \"tcp:a:1\"\nchecksum = \"maybe\"", "checksum"),
            ("link = \"tcp:a:1\"\nheading = [\"gyro\"]", "heading"),
            (
                "link = \"tcp:a:1\"\nheading = [\"hdt\", \"hdt\"]",
                "heading",
            ),
            ("link = \"tcp:a:1\"\nmax_line = 2", "max_line"),
            ("link = \"tcp:a:1\"\nvariation = 400", "variation"),
            ("link = \"tcp:a:1\"\nhealth_period = 0", "health_period"),
        ] {
            let e = nmea(t).unwrap_err();
            assert!(e.starts_with(key), "{t}: {e}");
        }
        assert!(nmea("link = \"tcp:a:1\"\nbaud = 4800")
            .unwrap_err()
            .contains("unknown field"));
    }

    #[test]
    fn gpsd_tables() {
        let c: GpsdConfig = toml::from_str("device = \"/dev/ttyACM0\"").unwrap();
        let s = c.validate().unwrap();
        assert_eq!(s.link.to_string(), "tcp:127.0.0.1:2947");
        assert_eq!(s.device.as_deref(), Some("/dev/ttyACM0"));
        let c: GpsdConfig = toml::from_str("link = \"serial:/dev/x:9600\"").unwrap();
        assert_eq!(c.validate().unwrap_err().key, "link");
    }
}
