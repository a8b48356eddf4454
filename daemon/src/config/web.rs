//! The `[web]` section of the vehicle config: the live map served from the daemon
//! ([`crate::web`], issue 18). Off unless `listen` is set (or `backseat run --web ADDR`),
//! on loopback unless another address is written here.
//!
//! ```toml
//! [web]
//! listen = "127.0.0.1:8080"   # serve the map here; "" (the default) = no web server
//! view_only = false           # true: the page only watches (no buttons, no all-stop)
//! image = ""                  # background (PNG/JPEG) under the map, relative to this file
//! image_info = ""             # its corners, a pMarineViewer .info file (lat_north,
//!                             # lat_south, lon_east, lon_west); default: the image's
//!                             # name with `.info`
//! frame_hz = 10               # feed frames per second sent to each browser
//! send_timeout = 5.0          # seconds a browser may take to take a frame before it
//!                             # is dropped (it never slows the bus)
//! ```

use std::net::{IpAddr, Ipv4Addr, SocketAddr};
use std::path::{Path, PathBuf};
use std::time::Duration;

use serde::Deserialize;

use super::{parse_host_port, ConfigError};

/// `[web]` as written.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct RawWeb {
    /// `host:port` to serve on, or empty for none.
    pub listen: String,
    /// No writes from the page.
    pub view_only: bool,
    /// Background image.
    pub image: String,
    /// The image's `.info` file.
    pub image_info: String,
    /// Frames per second per browser.
    pub frame_hz: f64,
    /// Seconds before a browser that takes no frame is dropped.
    pub send_timeout: f64,
}

impl Default for RawWeb {
    fn default() -> Self {
        RawWeb {
            listen: String::new(),
            view_only: false,
            image: String::new(),
            image_info: String::new(),
            frame_hz: 10.0,
            send_timeout: 5.0,
        }
    }
}

/// Validated `[web]`.
#[derive(Debug, Clone, PartialEq)]
pub struct WebConfig {
    /// Where to serve (`None`: no web server).
    pub listen: Option<SocketAddr>,
    /// No writes from the page.
    pub view_only: bool,
    /// Background image and its `.info` file.
    pub image: Option<(PathBuf, PathBuf)>,
    /// Frames per second per browser.
    pub frame_hz: f64,
    /// A browser that takes no frame for this long is dropped.
    pub send_timeout: Duration,
}

impl Default for WebConfig {
    fn default() -> Self {
        WebConfig {
            listen: None,
            view_only: false,
            image: None,
            frame_hz: 10.0,
            send_timeout: Duration::from_secs(5),
        }
    }
}

/// Parse a listen address, `host:port` where host is an IP or `localhost`; a bare port
/// means loopback.
pub fn parse_listen(s: &str) -> Option<SocketAddr> {
    let s = s.trim();
    if let Ok(port) = s.parse::<u16>() {
        return Some(SocketAddr::new(IpAddr::V4(Ipv4Addr::LOCALHOST), port));
    }
    let (h, port) = parse_host_port(s)?;
    let ip: IpAddr = if h == "localhost" {
        IpAddr::V4(Ipv4Addr::LOCALHOST)
    } else {
        h.parse().ok()?
    };
    Some(SocketAddr::new(ip, port))
}

fn resolve(base: &Path, p: &str) -> PathBuf {
    let p = PathBuf::from(p);
    if p.is_absolute() {
        p
    } else {
        base.join(p)
    }
}

impl RawWeb {
    /// Validate; relative paths are taken from `base`.
    pub fn validate(self, base: &Path) -> Result<WebConfig, ConfigError> {
        let listen = if self.listen.trim().is_empty() {
            None
        } else {
            Some(parse_listen(&self.listen).ok_or_else(|| {
                ConfigError::invalid(
                    "web.listen",
                    &self.listen,
                    "expected HOST:PORT (an IP or localhost) or a port",
                )
            })?)
        };
        if !(self.frame_hz.is_finite() && (0.5..=60.0).contains(&self.frame_hz)) {
            return Err(ConfigError::invalid(
                "web.frame_hz",
                self.frame_hz,
                "must be within 0.5..60",
            ));
        }
        if !(self.send_timeout.is_finite() && self.send_timeout >= 0.1) {
            return Err(ConfigError::invalid(
                "web.send_timeout",
                self.send_timeout,
                "must be at least 0.1 s",
            ));
        }
        let image = if self.image.is_empty() {
            if !self.image_info.is_empty() {
                return Err(ConfigError::invalid(
                    "web.image_info",
                    &self.image_info,
                    "given without web.image",
                ));
            }
            None
        } else {
            let img = resolve(base, &self.image);
            let info = if self.image_info.is_empty() {
                img.with_extension("info")
            } else {
                resolve(base, &self.image_info)
            };
            Some((img, info))
        };
        Ok(WebConfig {
            listen,
            view_only: self.view_only,
            image,
            frame_hz: self.frame_hz,
            send_timeout: Duration::from_secs_f64(self.send_timeout),
        })
    }
}

#[cfg(test)]
mod tests {
    use super::super::RawConfig;
    use super::*;

    #[test]
    fn off_by_default_and_loopback() {
        let c = RawConfig::default().validate().unwrap();
        assert_eq!(c.web, WebConfig::default());
        assert!(c.web.listen.is_none());
        let c = RawConfig::from_toml(
            "[web]\nlisten = \"localhost:8080\"\nview_only = true\nimage = \"m/f.png\"\n",
        )
        .unwrap()
        .validate_in(Path::new("/srv"))
        .unwrap();
        assert_eq!(c.web.listen, Some("127.0.0.1:8080".parse().unwrap()));
        assert!(c.web.view_only);
        assert_eq!(
            c.web.image,
            Some((
                PathBuf::from("/srv/m/f.png"),
                PathBuf::from("/srv/m/f.info")
            ))
        );
        assert_eq!(parse_listen("0"), Some("127.0.0.1:0".parse().unwrap()));
        assert_eq!(parse_listen("[::1]:80"), Some("[::1]:80".parse().unwrap()));
    }

    #[test]
    fn errors_name_the_key() {
        for (t, k) in [
            ("[web]\nlisten = \"nowhere\"\n", "web.listen"),
            ("[web]\nlisten = \"example.org:80\"\n", "web.listen"),
            ("[web]\nframe_hz = 0\n", "web.frame_hz"),
            ("[web]\nsend_timeout = -1\n", "web.send_timeout"),
            ("[web]\nimage_info = \"a.info\"\n", "web.image_info"),
        ] {
            let e = RawConfig::from_toml(t).unwrap().validate().unwrap_err();
            assert_eq!(e.key(), Some(k), "{e}");
        }
        assert!(RawConfig::from_toml("[web]\nlisten_on = \"x\"\n").is_err());
    }
}
