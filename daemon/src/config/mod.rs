//! The vehicle configuration (`backseat run -c vehicle.toml`), in two stages (STYLE §3,
//! §5.7): a [`RawConfig`] mirroring the file (`deny_unknown_fields`, defaults), then a
//! validated [`Config`] with real types. Every error names the file, the line and the
//! key at fault: syntax, unknown keys and wrong types come from the TOML parser with
//! their line and column; values that parse but cannot work are located afterwards
//! ([`locate`]) from the key's position in the document.
//!
//! Sections (each in its own module; `systemd/vehicle.toml.example` documents every key):
//! * [`vehicle`]: `[vehicle]`, `[mission]`, `[helm]`: who the vehicle is, its datum, its
//!   mission (`.moos` + `.bhv`, or the bundled one) and helm overrides.
//! * [`platform`]: `[platform]`, `[[driver]]`, `[mixer]`, `[controller]`, `[sim]`: the
//!   vehicle side, the safety thresholds, the drivers and their links.
//! * [`moos`]: `[moos]`: the MOOS server or the bridge to a MOOSDB.
//! * [`logging`]: `[logging]`, `[faults]`: logs, their rotation, test-only fault hooks.
//! * [`web`]: `[web]`: the live map in the browser (off by default).
//! * [`share`]: `[share]`: pShare and the uField brokers (fleets).
//!
//! With no file at all, [`RawConfig::default`] is the embedded default: the bundled
//! mission on the simulated vehicle, MOOS served on 127.0.0.1:9000.

pub mod logging;
pub mod moos;
pub mod platform;
pub mod share;
pub mod vehicle;
pub mod web;

use std::path::{Path, PathBuf};

use serde::Deserialize;
use thiserror::Error;

pub use logging::{FaultsConfig, LoggingConfig, RawFaults, RawLogging};
pub use moos::{parse_host_port, MoosConfig, MoosMode, RawMoosConfig};
pub use platform::{DriverSpec, PlatformConfig, PlatformKind, RawMixer, RawPlatform};
pub use vehicle::{HelmOverrides, MissionConfig, RawHelm, RawMission, RawVehicle, VehicleConfig};
pub use web::{RawWeb, WebConfig};

/// Configuration errors, naming the key at fault.
#[derive(Debug, Error)]
pub enum ConfigError {
    /// The file could not be read.
    #[error("{path}: {source}")]
    Io {
        /// The file.
        path: PathBuf,
        /// Why.
        source: std::io::Error,
    },
    /// TOML syntax, an unknown key or a wrong type (toml's message gives line,
    /// column and key).
    #[error("{0}")]
    Toml(#[from] toml::de::Error),
    /// A value that parses but is not acceptable.
    #[error("invalid `{key}` = {value}: {reason}")]
    Invalid {
        /// Dotted key, e.g. `moos.port` or `driver[1].link`.
        key: String,
        /// The value given.
        value: String,
        /// What is wrong.
        reason: String,
    },
    /// An error located in a file.
    #[error("{}{}: {source}", file.display(), line.map(|l| format!(": line {l}")).unwrap_or_default())]
    InFile {
        /// The file.
        file: PathBuf,
        /// The line of the key at fault, when found.
        line: Option<usize>,
        /// The error.
        source: Box<ConfigError>,
    },
}

impl ConfigError {
    /// An invalid value of `key`.
    pub fn invalid(key: &str, value: impl ToString, reason: impl Into<String>) -> ConfigError {
        ConfigError::Invalid {
            key: key.to_string(),
            value: value.to_string(),
            reason: reason.into(),
        }
    }

    /// The dotted key at fault, for an [`ConfigError::Invalid`] (through any location).
    pub fn key(&self) -> Option<&str> {
        match self {
            ConfigError::Invalid { key, .. } => Some(key),
            ConfigError::InFile { source, .. } => source.key(),
            _ => None,
        }
    }
}

/// The file as written.
#[derive(Debug, Clone, Default, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawConfig {
    /// `[vehicle]`.
    #[serde(default)]
    pub vehicle: RawVehicle,
    /// `[mission]`.
    #[serde(default)]
    pub mission: RawMission,
    /// `[helm]`.
    #[serde(default)]
    pub helm: RawHelm,
    /// `[platform]`.
    #[serde(default)]
    pub platform: RawPlatform,
    /// `[[driver]]`: each table is checked by its driver kind's own config.
    #[serde(default)]
    pub driver: Vec<toml::Table>,
    /// `[mixer]`.
    #[serde(default)]
    pub mixer: RawMixer,
    /// `[controller]`: pMarinePIDV22 parameters over the mission's block.
    #[serde(default)]
    pub controller: toml::Table,
    /// `[sim]`: uSimMarineV22 parameters over the mission's block (platform `sim`).
    #[serde(default)]
    pub sim: toml::Table,
    /// `[moos]`.
    #[serde(default)]
    pub moos: RawMoosConfig,
    /// `[logging]`.
    #[serde(default)]
    pub logging: RawLogging,
    /// `[faults]`.
    #[serde(default)]
    pub faults: RawFaults,
    /// `[web]`.
    #[serde(default)]
    pub web: RawWeb,
    /// `[share]`.
    #[serde(default)]
    pub share: share::RawShare,
}

/// The validated configuration.
#[derive(Debug, Clone)]
pub struct Config {
    /// `[vehicle]`.
    pub vehicle: VehicleConfig,
    /// `[mission]`.
    pub mission: MissionConfig,
    /// `[helm]`.
    pub helm: HelmOverrides,
    /// `[platform]`, `[[driver]]`, `[mixer]`, `[controller]`, `[sim]`.
    pub platform: PlatformConfig,
    /// `[moos]`.
    pub moos: MoosConfig,
    /// `[logging]`.
    pub logging: LoggingConfig,
    /// `[faults]`.
    pub faults: FaultsConfig,
    /// `[web]`.
    pub web: WebConfig,
    /// `[share]`.
    pub share: share::ShareConfig,
}

/// A configuration file as read: its text (for locating errors) and where it is.
#[derive(Debug, Clone)]
pub struct ConfigFile {
    /// The file (`None`: the embedded default).
    pub path: Option<PathBuf>,
    /// Its text.
    pub text: String,
    /// Parsed.
    pub raw: RawConfig,
}

impl RawConfig {
    /// Parse TOML text.
    pub fn from_toml(s: &str) -> Result<RawConfig, ConfigError> {
        Ok(toml::from_str(s)?)
    }

    /// Read and parse a file.
    pub fn load(path: &Path) -> Result<RawConfig, ConfigError> {
        Ok(ConfigFile::load(path)?.raw)
    }

    /// Validate into a [`Config`]; relative paths are taken from `base` (the config
    /// file's directory).
    pub fn validate_in(self, base: &Path) -> Result<Config, ConfigError> {
        Ok(Config {
            vehicle: self.vehicle.validate()?,
            mission: self.mission.validate(base)?,
            helm: self.helm.validate()?,
            platform: platform::validate(
                self.platform,
                self.driver,
                self.mixer,
                &self.controller,
                &self.sim,
            )?,
            moos: self.moos.validate()?,
            logging: self.logging.validate(base)?,
            faults: self.faults.validate(),
            web: self.web.validate(base)?,
            share: self.share.validate()?,
        })
    }

    /// Validate, with relative paths taken from the current directory.
    pub fn validate(self) -> Result<Config, ConfigError> {
        self.validate_in(Path::new("."))
    }
}

impl ConfigFile {
    /// The embedded default (no file).
    pub fn embedded() -> ConfigFile {
        ConfigFile {
            path: None,
            text: String::new(),
            raw: RawConfig::default(),
        }
    }

    /// Read and parse `path`; a syntax or schema error names the file, line and key.
    pub fn load(path: &Path) -> Result<ConfigFile, ConfigError> {
        let text = std::fs::read_to_string(path).map_err(|source| ConfigError::Io {
            path: path.to_owned(),
            source,
        })?;
        let raw = RawConfig::from_toml(&text).map_err(|e| ConfigError::InFile {
            file: path.to_owned(),
            line: None,
            source: Box::new(e),
        })?;
        Ok(ConfigFile {
            path: Some(path.to_owned()),
            text,
            raw,
        })
    }

    /// The directory relative paths are read from.
    pub fn base_dir(&self) -> PathBuf {
        match self.path.as_ref().and_then(|p| p.parent()) {
            Some(d) if !d.as_os_str().is_empty() => d.to_path_buf(),
            _ => PathBuf::from("."),
        }
    }

    /// Validate; an error names the file and the line of the key at fault.
    pub fn validate(&self) -> Result<Config, ConfigError> {
        self.raw
            .clone()
            .validate_in(&self.base_dir())
            .map_err(|e| self.locate_error(e))
    }

    /// Attach the file and the line of `e`'s key (where it has one) to `e`.
    pub fn locate_error(&self, e: ConfigError) -> ConfigError {
        let Some(file) = self.path.clone() else {
            return e;
        };
        if matches!(e, ConfigError::InFile { .. }) {
            return e;
        }
        let line = e.key().and_then(|k| locate(&self.text, k));
        ConfigError::InFile {
            file,
            line,
            source: Box::new(e),
        }
    }
}

/// The 1-based line of dotted `key` (`platform.nav_stale_after`, `driver[1].link`,
/// `driver[0]`) in TOML `text`: the key itself when present, else the closest table
/// above it that is.
pub fn locate(text: &str, key: &str) -> Option<usize> {
    let doc = text.parse::<toml_edit::ImDocument<String>>().ok()?;
    let mut table: &dyn toml_edit::TableLike = doc.as_table();
    let mut best: Option<std::ops::Range<usize>> = None;
    let mut parts = key.split('.').peekable();
    while let Some(part) = parts.next() {
        let (name, index) = match part.split_once('[') {
            Some((n, rest)) => (n, rest.trim_end_matches(']').parse::<usize>().ok()),
            None => (part, None),
        };
        let Some((k, item)) = table.get_key_value(name) else {
            break;
        };
        best = k.span().or(best);
        let item = match (index, item) {
            (Some(i), toml_edit::Item::ArrayOfTables(a)) => match a.get(i) {
                Some(t) => {
                    best = t.span().or(best);
                    if parts.peek().is_none() {
                        break;
                    }
                    table = t;
                    continue;
                }
                None => break,
            },
            (_, item) => item,
        };
        match item.as_table_like() {
            Some(t) if parts.peek().is_some() => table = t,
            _ => break,
        }
    }
    let span = best?;
    Some(text[..span.start.min(text.len())].matches('\n').count() + 1)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn locates_keys_tables_and_driver_entries() {
        let text = "\
# comment
[vehicle]
name = \"abe\"

[platform]
type = \"drivers\"
nav_stale_after = -1.0

[[driver]]
name = \"gps\"

[[driver]]
name = \"esc\"
link = \"serial:/dev/ttyACM0:115200\"
";
        assert_eq!(locate(text, "vehicle.name"), Some(3));
        assert_eq!(locate(text, "platform.nav_stale_after"), Some(7));
        assert_eq!(locate(text, "platform.missing"), Some(5));
        assert_eq!(locate(text, "driver[1].link"), Some(14));
        assert_eq!(locate(text, "driver[1]"), Some(12));
        assert_eq!(locate(text, "driver[0].name"), Some(10));
        assert_eq!(locate(text, "nothing.here"), None);
        assert_eq!(locate("not = [toml", "x"), None);
    }

    #[test]
    fn errors_name_file_line_and_key() {
        let dir = std::env::temp_dir().join(format!("backseat-cfg-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let p = dir.join("vehicle.toml");
        std::fs::write(&p, "[platform]\ntype = \"sim\"\nnav_stale_after = 0.0\n").unwrap();
        let e = ConfigFile::load(&p)
            .unwrap()
            .validate()
            .unwrap_err()
            .to_string();
        assert!(e.contains("vehicle.toml: line 3"), "{e}");
        assert!(e.contains("platform.nav_stale_after"), "{e}");
        std::fs::write(&p, "[platfrom]\ntype = \"sim\"\n").unwrap();
        let e = ConfigFile::load(&p).unwrap_err().to_string();
        assert!(
            e.contains("vehicle.toml") && e.contains("line 1") && e.contains("platfrom"),
            "{e}"
        );
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn the_embedded_default_is_valid() {
        let c = ConfigFile::embedded().validate().unwrap();
        assert_eq!(c.platform.kind, PlatformKind::Sim);
        assert!(matches!(c.moos.mode, MoosMode::Serve(a) if a.to_string() == "127.0.0.1:9000"));
    }
}
