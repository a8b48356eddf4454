//! `[share]` of the vehicle config: the daemon's part in a fleet (spec §12.9–§12.10):
//! pShare over UDP, and the uField brokers that find the shoreside (on a vehicle) or the
//! vehicles (on the shoreside, `backseat run --shoreside`).
//!
//! ```toml
//! [share]
//! enabled = true              # run pShare, pHostInfo and the broker (default false)
//! role = "vehicle"            # or "shoreside" (what --shoreside sets)
//! listen = "127.0.0.1:9201"   # pShare's UDP input; port 0 = any free port
//! shore = ["127.0.0.1:9200"]  # vehicle: the shoreside pShare input(s) to ping
//! ignore_white_list = false   # accept every variable whatever the mission's white lists
//! comms_range = 500           # shoreside: uFldNodeComms' range, metres (else the mission's)
//! test_loss = 0.0             # test fault: drop this share of sent datagrams (seeded)
//! test_duplicate = 0.0        # test fault: send this share twice
//! test_seed = 1
//! ```
//! The mission's own blocks (`pShare`, `uFldNodeBroker`, `uFldShoreBroker`, `pHostInfo`,
//! `uFldNodeComms` in its Antler list) are used when it has them; `listen` and `shore`
//! override their input route and `try_shore_host`s; apps the mission lacks are started
//! with defaults (the node broker bridges NODE_REPORT_LOCAL and NODE_MESSAGE_LOCAL).

use serde::Deserialize;

use super::ConfigError;
use crate::fleet::link::{resolve_host, LinkFaults};
use crate::fleet::share::Route;

/// `[share]` as written.
#[derive(Debug, Clone, Default, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct RawShare {
    /// Run the fleet apps.
    pub enabled: bool,
    /// `vehicle` or `shoreside`.
    pub role: Option<String>,
    /// pShare input, `host:port`.
    pub listen: Option<String>,
    /// Shoreside routes.
    pub shore: Vec<String>,
    /// Ignore white lists.
    pub ignore_white_list: bool,
    /// uFldNodeComms range.
    pub comms_range: Option<f64>,
    /// Test loss.
    pub test_loss: f64,
    /// Test duplication.
    pub test_duplicate: f64,
    /// Test seed.
    pub test_seed: u64,
}

/// Which side of the fleet.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Role {
    /// A vehicle (uFldNodeBroker).
    #[default]
    Vehicle,
    /// The shoreside (uFldShoreBroker, uFldNodeComms; no platform).
    Shoreside,
}

/// Validated `[share]`.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct ShareConfig {
    /// Run the fleet apps.
    pub enabled: bool,
    /// Which side.
    pub role: Role,
    /// pShare input override.
    pub listen: Option<Route>,
    /// Shoreside routes (`host:port`).
    pub shore: Vec<String>,
    /// Ignore white lists.
    pub ignore_white_list: bool,
    /// uFldNodeComms range override.
    pub comms_range: Option<f64>,
    /// Injected faults.
    pub faults: LinkFaults,
}

fn route(key: &str, s: &str) -> Result<Route, ConfigError> {
    let r = Route::parse(s).map_err(|e| ConfigError::invalid(key, s, e.to_string()))?;
    resolve_host(&r.host).map_err(|e| ConfigError::invalid(key, s, e.to_string()))?;
    Ok(r)
}

impl RawShare {
    /// Validate.
    pub fn validate(&self) -> Result<ShareConfig, ConfigError> {
        let role = match self.role.as_deref() {
            None | Some("vehicle") => Role::Vehicle,
            Some("shoreside") => Role::Shoreside,
            Some(o) => {
                return Err(ConfigError::invalid(
                    "share.role",
                    o,
                    "must be \"vehicle\" or \"shoreside\"",
                ))
            }
        };
        let listen = self
            .listen
            .as_deref()
            .map(|l| route("share.listen", l))
            .transpose()?;
        let mut shore = Vec::new();
        for (i, s) in self.shore.iter().enumerate() {
            let r = route(&format!("share.shore[{i}]"), s)?;
            if r.port == 0 {
                return Err(ConfigError::invalid(
                    &format!("share.shore[{i}]"),
                    s,
                    "the shoreside's port cannot be 0",
                ));
            }
            shore.push(format!("{}:{}", r.host, r.port));
        }
        if let Some(r) = self.comms_range {
            if !(r.is_finite() && r > 0.0) {
                return Err(ConfigError::invalid(
                    "share.comms_range",
                    r,
                    "must be > 0 m",
                ));
            }
        }
        for (k, p) in [
            ("share.test_loss", self.test_loss),
            ("share.test_duplicate", self.test_duplicate),
        ] {
            if !(0.0..1.0).contains(&p) {
                return Err(ConfigError::invalid(k, p, "a probability in 0..1"));
            }
        }
        Ok(ShareConfig {
            enabled: self.enabled,
            role,
            listen,
            shore,
            ignore_white_list: self.ignore_white_list,
            comms_range: self.comms_range,
            faults: LinkFaults {
                loss: self.test_loss,
                duplicate: self.test_duplicate,
                seed: self.test_seed,
                ..Default::default()
            },
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn validates() {
        let raw: RawShare = toml::from_str(
            r#"
enabled = true
listen = "127.0.0.1:0"
shore = ["localhost:9200"]
test_loss = 0.05
"#,
        )
        .unwrap();
        let c = raw.validate().unwrap();
        assert!(c.enabled);
        assert_eq!(c.role, Role::Vehicle);
        assert_eq!(c.listen.unwrap().port, 0);
        assert_eq!(c.shore, ["localhost:9200"]);
        assert_eq!(c.faults.loss, 0.05);
        let bad = |t: &str| {
            toml::from_str::<RawShare>(t)
                .unwrap()
                .validate()
                .unwrap_err()
        };
        assert_eq!(bad("listen = \"nowhere\"").key(), Some("share.listen"));
        assert_eq!(
            bad("listen = \"example.org:9\"").key(),
            Some("share.listen")
        );
        assert_eq!(
            bad("shore = [\"127.0.0.1:0\"]").key(),
            Some("share.shore[0]")
        );
        assert_eq!(bad("role = \"boat\"").key(), Some("share.role"));
        assert_eq!(bad("test_loss = 1.5").key(), Some("share.test_loss"));
        assert!(toml::from_str::<RawShare>("bogus = 1").is_err());
    }
}
