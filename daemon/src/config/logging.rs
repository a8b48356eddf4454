//! `[logging]` and `[faults]` of the vehicle config: where the per-run `.alog` files go
//! and how they rotate (spec §12.8), the tracing level, and the test-only fault hooks.
//!
//! ```toml
//! [logging]
//! dir = "/var/log/backseat"   # .alog directory, relative to this file; "" = no .alog
//! max_file_mb = 100           # start a new file past this size
//! max_files = 20              # keep at most this many .alog files (oldest removed)
//! level = "info"              # tracing filter; RUST_LOG overrides it
//!
//! [faults]
//! test_hooks = false          # honour BACKSEAT_TEST_FAULT (tests only; never on a boat)
//! ```

use std::path::{Path, PathBuf};

use serde::Deserialize;

use super::ConfigError;

/// `[logging]` as written.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct RawLogging {
    /// Directory.
    pub dir: String,
    /// MB per file.
    pub max_file_mb: f64,
    /// Files kept.
    pub max_files: usize,
    /// Tracing filter.
    pub level: String,
}

impl Default for RawLogging {
    fn default() -> Self {
        RawLogging {
            dir: "backseat-logs".into(),
            max_file_mb: 100.0,
            max_files: 20,
            level: "info".into(),
        }
    }
}

/// Validated `[logging]`.
#[derive(Debug, Clone, PartialEq)]
pub struct LoggingConfig {
    /// Where `.alog` files go (`None`: none are written).
    pub dir: Option<PathBuf>,
    /// Bytes per file before rotating.
    pub max_file_bytes: u64,
    /// Files kept.
    pub max_files: usize,
    /// Tracing filter.
    pub level: String,
}

impl RawLogging {
    /// Validate; a relative `dir` is taken from `base`.
    pub fn validate(self, base: &Path) -> Result<LoggingConfig, ConfigError> {
        if !(self.max_file_mb.is_finite() && self.max_file_mb >= 0.01) {
            return Err(ConfigError::invalid(
                "logging.max_file_mb",
                self.max_file_mb,
                "must be at least 0.01",
            ));
        }
        if self.max_files == 0 {
            return Err(ConfigError::invalid(
                "logging.max_files",
                0,
                "must be at least 1",
            ));
        }
        if tracing_subscriber::EnvFilter::try_new(&self.level).is_err() {
            return Err(ConfigError::invalid(
                "logging.level",
                &self.level,
                "not a tracing filter (e.g. info, debug, backseat=debug)",
            ));
        }
        let dir = (!self.dir.is_empty()).then(|| {
            let p = PathBuf::from(&self.dir);
            if p.is_absolute() {
                p
            } else {
                base.join(p)
            }
        });
        Ok(LoggingConfig {
            dir,
            max_file_bytes: (self.max_file_mb * 1e6) as u64,
            max_files: self.max_files,
            level: self.level,
        })
    }
}

/// `[faults]` as written.
#[derive(Debug, Clone, Default, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct RawFaults {
    /// Honour `BACKSEAT_TEST_FAULT`.
    pub test_hooks: bool,
}

/// Validated `[faults]`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct FaultsConfig {
    /// Honour `BACKSEAT_TEST_FAULT` (stall the helm, panic a task).
    pub test_hooks: bool,
}

impl RawFaults {
    /// Validate.
    pub fn validate(self) -> FaultsConfig {
        FaultsConfig {
            test_hooks: self.test_hooks,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::super::RawConfig;
    use super::*;

    #[test]
    fn logging_defaults_and_errors() {
        let c = RawConfig::default().validate_in(Path::new("/srv")).unwrap();
        assert_eq!(c.logging.dir, Some(PathBuf::from("/srv/backseat-logs")));
        assert_eq!(c.logging.max_file_bytes, 100_000_000);
        assert!(!c.faults.test_hooks);
        let c = RawConfig::from_toml("[logging]\ndir = \"\"\n[faults]\ntest_hooks = true\n")
            .unwrap()
            .validate()
            .unwrap();
        assert_eq!(c.logging.dir, None);
        assert!(c.faults.test_hooks);
        for (t, k) in [
            ("[logging]\nmax_files = 0\n", "logging.max_files"),
            ("[logging]\nmax_file_mb = 0\n", "logging.max_file_mb"),
            ("[logging]\nlevel = \"[[[\"\n", "logging.level"),
        ] {
            let e = RawConfig::from_toml(t).unwrap().validate().unwrap_err();
            assert_eq!(e.key(), Some(k), "{e}");
        }
    }
}
