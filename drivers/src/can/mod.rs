//! CAN links and the CAN thruster drivers (platforms spec §2, §2.5; STYLE §2.5, §5.4).
//!
//! One link trait, [`CanLink`], shaped like embedded-can's `Can` (transmit and receive
//! of [`CanFrame`]s, here async), with three implementations:
//!
//! | link string | implementation | notes |
//! |---|---|---|
//! | `socketcan:can0` | [`socketcan_link::SocketCanLink`] (the `socketcan` crate, tokio) | Linux only; this machine's kernel has no AF_CAN, so it is tested in `vcan-vm` |
//! | `slcan:/dev/ttyACM0:115200` | [`slcan::SlcanLink`] (tokio-serial, the host side of [`backseat_protocols::slcan`]) | CANable-style USB adapters; the CAN bitrate is the driver's `bitrate` key |
//! | `bus:NAME` | [`bus::BusNode`] (an in-process bus) | tests and twins: every node hears every other node |
//!
//! The drivers: [`dronecan_esc`] (DroneCAN ESCs: RawCommand out, esc.Status in) and
//! [`vesc`] (VESC's own CAN protocol). Their twins sit beside them
//! ([`dronecan_twin`], [`vesc_twin`]), and [`slcan_twin`] is a simulated SLCAN adapter
//! on a pty that bridges to an in-process bus. [`esc`] holds what both drivers share:
//! the watch over silent ESCs and the fault they post.
//!
//! A link error ([`CanError`]) means the link is unusable: the interface went down,
//! the controller is bus-off, the adapter was unplugged or stopped answering. The
//! drivers then end their session, and [`crate::backoff::reconnecting`] reopens the
//! link with backoff (no daemon restart). Problems that do not make the link unusable
//! (a malformed SLCAN line, an adapter NACK for one frame, frames lost to a full
//! receive queue) are counted ([`CanLink::take_rx_errors`]) and reported in the
//! driver's link health.
//!
//! The link set is closed (the config string picks one), so [`AnyCanLink`] is an enum
//! whose two methods dispatch with one `match` each; drivers take `impl CanLink`, so
//! tests and benchmarks can hand them any one of them.

pub mod bus;
pub mod dronecan_esc;
pub mod dronecan_twin;
pub mod esc;
pub mod slcan;
pub mod slcan_twin;
pub mod socketcan_link;
pub mod vesc;
pub mod vesc_twin;

use std::fmt;
use std::future::Future;
use std::path::PathBuf;
use std::str::FromStr;
use std::time::Duration;

use backseat_protocols::can::CanFrame;
use backseat_protocols::slcan::Bitrate;
use thiserror::Error;

use crate::driver::{DriverError, ErrorKind};
use crate::link::{LinkConfig, SerialConfig};

/// Why a CAN link is unusable (the session ends and the link is reopened).
#[derive(Debug, Clone, PartialEq, Eq, Error)]
pub enum CanError {
    /// The interface is down (`ip link set can0 down`, or the in-process bus was taken
    /// down).
    #[error("{iface}: interface down")]
    Down {
        /// The interface.
        iface: String,
    },
    /// The controller went bus-off (too many transmit errors), or an SLCAN adapter
    /// refuses every frame.
    #[error("{iface}: bus-off ({detail})")]
    BusOff {
        /// The interface.
        iface: String,
        /// What said so.
        detail: String,
    },
    /// The device is gone: an unplugged adapter (EOF, EIO), a removed interface.
    #[error("{iface}: unplugged ({detail})")]
    Unplugged {
        /// The interface or device.
        iface: String,
        /// What happened.
        detail: String,
    },
    /// The adapter stopped taking our bytes or answering.
    #[error("{iface}: {detail}")]
    Stalled {
        /// The interface or device.
        iface: String,
        /// What happened.
        detail: String,
    },
    /// Any other IO error.
    #[error("{iface}: {detail}")]
    Io {
        /// The interface or device.
        iface: String,
        /// The error.
        detail: String,
    },
}

impl From<CanError> for DriverError {
    fn from(e: CanError) -> DriverError {
        DriverError::new(ErrorKind::Disconnected, e.to_string())
    }
}

/// A CAN link: send and receive classic frames.
///
/// `receive` must be cancel-safe (dropping its future loses no frame), because drivers
/// wait on it inside `select!` beside their timers.
pub trait CanLink: Send {
    /// Queue one frame for sending.
    fn transmit(&mut self, frame: &CanFrame) -> impl Future<Output = Result<(), CanError>> + Send;
    /// The next frame from another node.
    fn receive(&mut self) -> impl Future<Output = Result<CanFrame, CanError>> + Send;
    /// Problems counted since the last call that did not break the link (malformed
    /// lines, NACKed frames, frames lost to a full queue).
    fn take_rx_errors(&mut self) -> u64;
}

/// How to reach a CAN bus.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum CanLinkConfig {
    /// A SocketCAN interface (`can0`, `vcan0`, `slcan0`).
    SocketCan(String),
    /// An SLCAN adapter on a serial port (or a pty).
    Slcan(SerialConfig),
    /// A named in-process bus ([`bus::CanBus::named`]).
    Bus(String),
}

/// A CAN link string that does not parse.
#[derive(Debug, Clone, PartialEq, Eq, Error)]
#[error("CAN link `{text}`: {reason} (expected socketcan:IFACE, slcan:PATH:BAUD or bus:NAME)")]
pub struct CanLinkParseError {
    /// The text given.
    pub text: String,
    /// What is wrong.
    pub reason: String,
}

impl FromStr for CanLinkConfig {
    type Err = CanLinkParseError;

    fn from_str(text: &str) -> Result<CanLinkConfig, CanLinkParseError> {
        let bad = |reason: &str| CanLinkParseError {
            text: text.to_string(),
            reason: reason.to_string(),
        };
        let (scheme, rest) = text.split_once(':').ok_or_else(|| bad("no scheme"))?;
        match scheme {
            "socketcan" => {
                // Linux interface names: 1–15 bytes, no '/', no whitespace.
                if rest.is_empty()
                    || rest.len() > 15
                    || rest.contains(|c: char| c == '/' || c == ':' || c.is_whitespace())
                {
                    return Err(bad("not an interface name"));
                }
                Ok(CanLinkConfig::SocketCan(rest.to_string()))
            }
            "slcan" => match format!("serial:{rest}").parse::<LinkConfig>() {
                Ok(LinkConfig::Serial(s)) => Ok(CanLinkConfig::Slcan(s)),
                Ok(_) => Err(bad("expected slcan:PATH:BAUD")),
                Err(e) => Err(bad(&e.reason)),
            },
            "bus" => {
                if rest.is_empty() {
                    return Err(bad("no bus name"));
                }
                Ok(CanLinkConfig::Bus(rest.to_string()))
            }
            other => Err(bad(&format!("unknown scheme `{other}`"))),
        }
    }
}

impl fmt::Display for CanLinkConfig {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            CanLinkConfig::SocketCan(i) => write!(f, "socketcan:{i}"),
            CanLinkConfig::Slcan(s) => {
                let l = LinkConfig::Serial(s.clone()).to_string();
                write!(f, "slcan:{}", l.strip_prefix("serial:").unwrap_or(&l))
            }
            CanLinkConfig::Bus(n) => write!(f, "bus:{n}"),
        }
    }
}

impl CanLinkConfig {
    /// The serial device, for an SLCAN link (for systemd's `DeviceAllow=`).
    pub fn serial_path(&self) -> Option<&std::path::Path> {
        match self {
            CanLinkConfig::Slcan(s) => Some(&s.path),
            _ => None,
        }
    }

    /// A pty or serial path as an SLCAN link at 115200 baud (twins, tests).
    pub fn slcan_at(path: impl Into<PathBuf>) -> CanLinkConfig {
        CanLinkConfig::Slcan(SerialConfig {
            path: path.into(),
            baud: 115_200,
            data_bits: 8,
            parity: crate::link::Parity::None,
            stop_bits: 1,
            rtscts: false,
        })
    }
}

/// How long an SLCAN adapter may take to answer a command while opening.
pub const SLCAN_ANSWER_TIMEOUT: Duration = Duration::from_millis(500);

/// Any of the three links, as opened from a [`CanLinkConfig`].
#[derive(Debug)]
pub enum AnyCanLink {
    /// SocketCAN.
    SocketCan(socketcan_link::SocketCanLink),
    /// SLCAN over a serial port.
    Slcan(slcan::SlcanLink<tokio_serial::SerialStream>),
    /// In-process.
    Bus(bus::BusNode),
}

impl CanLink for AnyCanLink {
    async fn transmit(&mut self, frame: &CanFrame) -> Result<(), CanError> {
        match self {
            AnyCanLink::SocketCan(l) => l.transmit(frame).await,
            AnyCanLink::Slcan(l) => l.transmit(frame).await,
            AnyCanLink::Bus(l) => l.transmit(frame).await,
        }
    }

    async fn receive(&mut self) -> Result<CanFrame, CanError> {
        match self {
            AnyCanLink::SocketCan(l) => l.receive().await,
            AnyCanLink::Slcan(l) => l.receive().await,
            AnyCanLink::Bus(l) => l.receive().await,
        }
    }

    fn take_rx_errors(&mut self) -> u64 {
        match self {
            AnyCanLink::SocketCan(l) => l.take_rx_errors(),
            AnyCanLink::Slcan(l) => l.take_rx_errors(),
            AnyCanLink::Bus(l) => l.take_rx_errors(),
        }
    }
}

/// Open a CAN link; `bitrate` is what an SLCAN adapter is set to (SocketCAN
/// interfaces get theirs from `ip link`). Failures are retryable
/// ([`ErrorKind::Disconnected`]) except an SLCAN port setting that cannot work.
pub async fn open(cfg: &CanLinkConfig, bitrate: Bitrate) -> Result<AnyCanLink, DriverError> {
    match cfg {
        CanLinkConfig::SocketCan(iface) => Ok(AnyCanLink::SocketCan(
            socketcan_link::SocketCanLink::open(iface)?,
        )),
        CanLinkConfig::Slcan(s) => {
            let port = tokio_serial::SerialPortBuilderExt::open_native_async(tokio_serial::new(
                s.path.to_string_lossy(),
                s.baud,
            ))
            .map_err(|e| {
                DriverError::new(
                    ErrorKind::Disconnected,
                    format!("{}: {e}", s.path.display()),
                )
            })?;
            let name = s.path.display().to_string();
            let link = slcan::SlcanLink::open(port, name, bitrate, SLCAN_ANSWER_TIMEOUT).await?;
            Ok(AnyCanLink::Slcan(link))
        }
        CanLinkConfig::Bus(name) => Ok(AnyCanLink::Bus(bus::CanBus::named(name).node())),
    }
}

/// Parse a CAN bitrate in bit/s (one of SLCAN's S0–S8 rates).
pub fn bitrate_from_bps(bps: u32) -> Option<Bitrate> {
    Bitrate::from_bps(bps)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn link_strings_round_trip() {
        for s in [
            "socketcan:vcan0",
            "socketcan:can0",
            "slcan:/dev/ttyACM0:115200",
            "slcan:/tmp/x/slcan:921600:rtscts",
            "bus:sim",
        ] {
            let l: CanLinkConfig = s.parse().unwrap();
            assert_eq!(l.to_string(), s);
        }
        let l: CanLinkConfig = "slcan:/dev/ttyACM0:115200".parse().unwrap();
        assert_eq!(l.serial_path(), Some(std::path::Path::new("/dev/ttyACM0")));
    }

    #[test]
    fn bad_link_strings_say_why() {
        for (s, why) in [
            ("vcan0", "no scheme"),
            ("socketcan:", "interface"),
            ("socketcan:a/b", "interface"),
            ("socketcan:averyveryverylongname", "interface"),
            ("slcan:/dev/x", "baud"),
            ("bus:", "no bus name"),
            ("can:vcan0", "unknown scheme"),
        ] {
            let e = s.parse::<CanLinkConfig>().unwrap_err().to_string();
            assert!(e.contains(why), "{s}: {e}");
        }
    }
}
