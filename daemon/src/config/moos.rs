//! The `[moos]` section of the vehicle config (spec §12: MOOSDB port, community, time
//! warp, client timeout; plus the bridge to an existing MOOSDB).
//!
//! ```toml
//! [moos]
//! host = "127.0.0.1"      # serve here (never 0.0.0.0 unless written here)
//! port = 9000             # the MOOS default; 0 = any free port
//! community = "backseat"
//! # connect = "10.0.0.2:9000"   # be a client of that MOOSDB instead of serving
//! name = "backseat"       # client name when connecting
//! client_timeout = 5.0    # seconds; 0 = never time out
//! queue_capacity = 65536  # messages per client
//! time_warp = 1.0
//! subscribe = ["*"]       # bridge: remote variables mirrored locally
//! publish = ["*"]         # bridge: local variables posted remotely
//! ```

use std::net::{IpAddr, Ipv4Addr, SocketAddr};
use std::time::Duration;

use serde::Deserialize;

use super::ConfigError;

use crate::moos::bridge::BridgeConfig;
use crate::moos::server::ServerConfig;

/// `[moos]` as written.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct RawMoosConfig {
    /// Listen address (IP, or `localhost`).
    pub host: String,
    /// Listen port.
    pub port: u16,
    /// Community name.
    pub community: String,
    /// `host:port` of a MOOSDB to join instead of serving.
    pub connect: Option<String>,
    /// Our client name when connecting.
    pub name: String,
    /// Client timeout, seconds (0 = none).
    pub client_timeout: f64,
    /// Per-client queue bound, messages.
    pub queue_capacity: usize,
    /// MOOS time warp.
    pub time_warp: f64,
    /// Bridge: remote patterns mirrored locally.
    pub subscribe: Vec<String>,
    /// Bridge: local patterns posted remotely.
    pub publish: Vec<String>,
}

/// The community when none is configured (then the mission's Community names the vehicle).
pub const DEFAULT_COMMUNITY: &str = "backseat";

impl Default for RawMoosConfig {
    fn default() -> Self {
        RawMoosConfig {
            host: "127.0.0.1".into(),
            port: crate::moos::DEFAULT_PORT,
            community: DEFAULT_COMMUNITY.into(),
            connect: None,
            name: "backseat".into(),
            client_timeout: 5.0,
            queue_capacity: 65536,
            time_warp: 1.0,
            subscribe: vec!["*".into()],
            publish: vec!["*".into()],
        }
    }
}

/// How the bus meets MOOS.
#[derive(Debug, Clone)]
pub enum MoosMode {
    /// Serve the bus as a MOOSDB on this address.
    Serve(SocketAddr),
    /// Join an existing MOOSDB.
    Connect(BridgeConfig),
    /// Neither (a `backseat sim --platform` run nobody attaches to).
    Off,
}

/// Validated `[moos]`.
#[derive(Debug, Clone)]
pub struct MoosConfig {
    /// Serve or connect.
    pub mode: MoosMode,
    /// Community name.
    pub community: String,
    /// MOOS time warp (> 0).
    pub time_warp: f64,
    /// Server settings (used when serving).
    pub server: ServerConfig,
}

fn invalid(key: &str, value: impl ToString, reason: &str) -> ConfigError {
    ConfigError::invalid(key, value, reason)
}

/// Parse a `host:port` string (IP or name, port required).
pub fn parse_host_port(s: &str) -> Option<(String, u16)> {
    let (h, p) = s.rsplit_once(':')?;
    let h = h.trim_start_matches('[').trim_end_matches(']');
    if h.is_empty() {
        return None;
    }
    Some((h.to_owned(), p.parse().ok()?))
}

impl RawMoosConfig {
    /// Validate.
    pub fn validate(self) -> Result<MoosConfig, ConfigError> {
        let ip: IpAddr = if self.host == "localhost" {
            IpAddr::V4(Ipv4Addr::LOCALHOST)
        } else {
            self.host
                .parse()
                .map_err(|_| invalid("moos.host", &self.host, "not an IP address"))?
        };
        if self.community.is_empty() || self.community.contains(char::is_whitespace) {
            return Err(invalid(
                "moos.community",
                &self.community,
                "must be a non-empty word",
            ));
        }
        if !(self.time_warp.is_finite() && self.time_warp > 0.0) {
            return Err(invalid("moos.time_warp", self.time_warp, "must be > 0"));
        }
        if !(self.client_timeout.is_finite() && self.client_timeout >= 0.0) {
            return Err(invalid(
                "moos.client_timeout",
                self.client_timeout,
                "must be >= 0 seconds",
            ));
        }
        if self.queue_capacity == 0 {
            return Err(invalid("moos.queue_capacity", 0, "must be at least 1"));
        }
        let server = ServerConfig {
            client_timeout: (self.client_timeout > 0.0)
                .then(|| Duration::try_from_secs_f64(self.client_timeout).unwrap_or(Duration::MAX)),
            queue_capacity: self.queue_capacity,
            ..ServerConfig::default()
        };
        let mode = match self.connect {
            Some(c) => {
                if parse_host_port(&c).is_none() {
                    return Err(invalid("moos.connect", c, "expected host:port"));
                }
                if self.name.is_empty() {
                    return Err(invalid("moos.name", "", "must not be empty"));
                }
                MoosMode::Connect(BridgeConfig {
                    addr: c,
                    name: self.name,
                    subscribe: self.subscribe,
                    publish: self.publish,
                    queue_capacity: self.queue_capacity,
                    reconnect_delay: Duration::from_secs(1),
                })
            }
            None => MoosMode::Serve(SocketAddr::new(ip, self.port)),
        };
        Ok(MoosConfig {
            mode,
            community: self.community,
            time_warp: self.time_warp,
            server,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::super::RawConfig;
    use super::*;

    #[test]
    fn defaults_serve_on_loopback_9000() {
        let c = RawConfig::from_toml("").unwrap().validate().unwrap();
        match c.moos.mode {
            MoosMode::Serve(a) => assert_eq!(a, "127.0.0.1:9000".parse().unwrap()),
            other => panic!("{other:?}"),
        }
        assert_eq!(c.moos.server.client_timeout, Some(Duration::from_secs(5)));
    }

    #[test]
    fn connect_mode() {
        let c = RawConfig::from_toml("[moos]\nconnect = \"127.0.0.1:9001\"\nname = \"bs\"\n")
            .unwrap()
            .validate()
            .unwrap();
        match c.moos.mode {
            MoosMode::Connect(b) => {
                assert_eq!(b.addr, "127.0.0.1:9001");
                assert_eq!(b.name, "bs");
            }
            other => panic!("{other:?}"),
        }
    }

    #[test]
    fn unknown_key_names_key_and_line() {
        let e = RawConfig::from_toml("[moos]\nport = 9000\nprot = 1\n").unwrap_err();
        let s = e.to_string();
        assert!(s.contains("prot") && s.contains("line 3"), "{s}");
    }

    #[test]
    fn invalid_values_name_key() {
        for (toml, key) in [
            ("[moos]\nhost = \"boat\"\n", "moos.host"),
            ("[moos]\nconnect = \"nohost\"\n", "moos.connect"),
            ("[moos]\ntime_warp = 0.0\n", "moos.time_warp"),
            ("[moos]\nqueue_capacity = 0\n", "moos.queue_capacity"),
            ("[moos]\ncommunity = \"\"\n", "moos.community"),
        ] {
            let e = RawConfig::from_toml(toml).unwrap().validate().unwrap_err();
            assert!(e.to_string().contains(key), "{e}");
        }
        // Huge but finite numbers are accepted without panicking.
        let c = RawConfig::from_toml("[moos]\nclient_timeout = 1e300\ntime_warp = 1e300\n")
            .unwrap()
            .validate()
            .unwrap();
        assert_eq!(c.moos.server.client_timeout, Some(Duration::MAX));
        let _ = crate::clock::Clock::wall_warped(c.moos.time_warp).now();
        let e = RawConfig::from_toml("[moos]\nport = 70000\n").unwrap_err();
        assert!(e.to_string().contains("port"), "{e}");
    }

    proptest::proptest! {
        #[test]
        fn arbitrary_text_never_panics(s in "(\\[moos\\]\n)?[a-z_ =\"0-9.:\n]{0,80}") {
            if let Ok(raw) = RawConfig::from_toml(&s) {
                let _ = raw.validate();
            }
        }

        #[test]
        fn host_port_never_panics(s in ".{0,30}") {
            let _ = parse_host_port(&s);
        }
    }

    #[test]
    fn host_port() {
        assert_eq!(parse_host_port("a:1"), Some(("a".into(), 1)));
        assert_eq!(parse_host_port("[::1]:9000"), Some(("::1".into(), 9000)));
        assert_eq!(parse_host_port(":1"), None);
        assert_eq!(parse_host_port("a"), None);
    }
}
