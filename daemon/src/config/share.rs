//! `[share]` of the vehicle config: the daemon's part in a fleet (spec §12.9–§12.10):
//! pShare over UDP, and the uField brokers that find the shoreside (on a vehicle) or the
//! vehicles (on the shoreside, `backseat run --shoreside`).
//!
//! ```toml
//! [share]
//! enabled = true              # run pShare, pHostInfo and the broker (default false)
//! role = "vehicle"            # or "shoreside" (what --shoreside sets)
//! listen = "127.0.0.1:9201"   # pShare's UDP input; port 0 = any free port; or "multicast_N"
//! shore = ["127.0.0.1:9200"]  # vehicle: the shoreside pShare input(s) to ping (or "multicast_N")
//! multicast_address = "224.1.1.11"  # the group of every multicast_N (else the mission's)
//! multicast_base_port = 24460       # channel N's port is this + N (else the mission's)
//! multicast_interface = "0.0.0.0"   # join and send multicast here (0.0.0.0: the system's
//!                                   # default); "127.0.0.1" keeps it on the host (TTL 0)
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
//!
//! With multicast, a fleet on one LAN needs no per-host addresses: e.g. the shoreside
//! listens on `multicast_0`, each vehicle on a channel of its own (`multicast_1`, …) and
//! pings `shore = ["multicast_0"]`. Vehicles sharing one channel hear each other's
//! traffic from the shoreside too (acks, per-vehicle bridges), as MOOS vehicles do.

use std::net::Ipv4Addr;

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
    /// The multicast group.
    pub multicast_address: Option<String>,
    /// The port of multicast channel 0.
    pub multicast_base_port: Option<u16>,
    /// The multicast interface's address.
    pub multicast_interface: Option<String>,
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
    /// Replaces the mission's `multicast_address`.
    pub multicast_address: Option<Ipv4Addr>,
    /// Replaces the mission's `multicast_base_port`.
    pub multicast_base_port: Option<u16>,
    /// The interface multicast is joined and sent on (`None`: the system's default).
    pub multicast_interface: Option<Ipv4Addr>,
    /// uFldNodeComms range override.
    pub comms_range: Option<f64>,
    /// Injected faults.
    pub faults: LinkFaults,
}

fn route(key: &str, s: &str) -> Result<Route, ConfigError> {
    let r = Route::parse(s).map_err(|e| ConfigError::invalid(key, s, e.to_string()))?;
    if let Route::Unicast { host, .. } = &r {
        resolve_host(host).map_err(|e| ConfigError::invalid(key, s, e.to_string()))?;
    }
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
            if matches!(r, Route::Unicast { port: 0, .. }) {
                return Err(ConfigError::invalid(
                    &format!("share.shore[{i}]"),
                    s,
                    "the shoreside's port cannot be 0",
                ));
            }
            shore.push(r.to_string());
        }
        let multicast_address = match self.multicast_address.as_deref() {
            None => None,
            Some(a) => match a.trim().parse::<Ipv4Addr>() {
                Ok(ip) if ip.is_multicast() => Some(ip),
                _ => {
                    return Err(ConfigError::invalid(
                        "share.multicast_address",
                        a,
                        "an IPv4 multicast address (224.0.0.0 to 239.255.255.255)",
                    ))
                }
            },
        };
        let multicast_interface = match self.multicast_interface.as_deref() {
            None => None,
            Some(a) => Some(resolve_host(a.trim()).map_err(|_| {
                ConfigError::invalid(
                    "share.multicast_interface",
                    a,
                    "the IPv4 address of an interface (or localhost, or 0.0.0.0 for the default)",
                )
            })?)
            .filter(|ip| !ip.is_unspecified()),
        };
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
            multicast_address,
            multicast_base_port: self.multicast_base_port,
            multicast_interface,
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
        assert_eq!(c.listen, Some(Route::unicast("127.0.0.1", 0)));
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
        assert!(toml::from_str::<RawShare>("multicast_base_port = 70000").is_err());
        assert_eq!(
            bad("multicast_address = \"10.0.0.1\"").key(),
            Some("share.multicast_address")
        );
        assert_eq!(
            bad("multicast_interface = \"eth0\"").key(),
            Some("share.multicast_interface")
        );
        assert_eq!(bad("listen = \"multicast_x\"").key(), Some("share.listen"));
    }

    #[test]
    fn multicast_routes() {
        let raw: RawShare = toml::from_str(
            r#"
enabled = true
listen = "multicast_3"
shore = ["multicast_0", "localhost:9200"]
multicast_address = "239.255.10.1"
multicast_base_port = 30000
multicast_interface = "127.0.0.1"
"#,
        )
        .unwrap();
        let c = raw.validate().unwrap();
        assert_eq!(c.listen, Some(Route::Multicast(3)));
        assert_eq!(c.shore, ["multicast_0", "localhost:9200"]);
        assert_eq!(c.multicast_address, Some(Ipv4Addr::new(239, 255, 10, 1)));
        assert_eq!(c.multicast_base_port, Some(30000));
        assert_eq!(c.multicast_interface, Some(Ipv4Addr::LOCALHOST));
        let d = RawShare::default().validate().unwrap();
        assert_eq!(d.multicast_interface, None);
        assert_eq!(d.multicast_address, None);
    }
}
