//! The link layer (STYLE §2.5, platforms spec §7): how a driver reaches its device.
//! A [`LinkConfig`] is written in the vehicle config as one string and shown the same way:
//!
//! | form | meaning |
//! |---|---|
//! | `serial:/dev/ttyUSB0:4800` | a serial port (8N1); `:8E1`, `:7O2`... after the baud set the framing; `:rtscts` adds hardware flow control |
//! | `tcp:10.0.0.5:29500` | a TCP client (the device listens: Heron, many NMEA gateways) |
//! | `tcp-listen:127.0.0.1:10110` | a TCP server that accepts one peer at a time |
//! | `udp:127.0.0.1:9445` / `udp:0.0.0.0:9445>10.0.0.2:9444` | a UDP socket bound there, optionally sending to a fixed peer |
//!
//! Byte-stream links open as a [`ByteStream`] (serial ports, ptys, TCP, and
//! `tokio::io::duplex` in tests), datagram links as a [`tokio::net::UdpSocket`]. CAN
//! interfaces have their own link type in the CAN module. Drivers are written over the
//! stream traits, never over a concrete transport, so their twins can sit on the other end
//! of a pty, a socket or an in-memory duplex.

use std::fmt;
use std::net::SocketAddr;
use std::path::PathBuf;
use std::str::FromStr;

use thiserror::Error;
use tokio::io::{AsyncRead, AsyncWrite};
use tokio_serial::SerialPortBuilderExt;

use crate::driver::DriverError;

/// Anything a stream driver can run over.
pub trait ByteStream: AsyncRead + AsyncWrite + Unpin + Send {}
impl<T: AsyncRead + AsyncWrite + Unpin + Send> ByteStream for T {}

/// Serial parity.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Parity {
    /// None.
    None,
    /// Even.
    Even,
    /// Odd.
    Odd,
}

/// A serial port's settings.
#[derive(Debug, Clone, PartialEq, Eq, Hash)]
pub struct SerialConfig {
    /// Device path (prefer `/dev/serial/by-id/...` on a vehicle).
    pub path: PathBuf,
    /// Baud rate.
    pub baud: u32,
    /// Data bits, 5–8.
    pub data_bits: u8,
    /// Parity.
    pub parity: Parity,
    /// Stop bits, 1 or 2.
    pub stop_bits: u8,
    /// RTS/CTS flow control.
    pub rtscts: bool,
}

/// How to reach a device.
#[derive(Debug, Clone, PartialEq, Eq, Hash)]
pub enum LinkConfig {
    /// A serial port (or a pty).
    Serial(SerialConfig),
    /// A TCP connection to `host:port`.
    TcpClient(String),
    /// A TCP listener; one peer at a time.
    TcpServer(SocketAddr),
    /// A UDP socket bound at `bind`, sending to `peer` when given (else to whoever last
    /// sent to it).
    Udp {
        /// Local address.
        bind: SocketAddr,
        /// Fixed peer.
        peer: Option<SocketAddr>,
    },
}

/// A link string that does not parse.
#[derive(Debug, Clone, PartialEq, Eq, Error)]
#[error("link `{text}`: {reason} (expected serial:PATH:BAUD[:8N1][:rtscts], tcp:HOST:PORT, tcp-listen:ADDR:PORT or udp:ADDR:PORT[>PEER:PORT])")]
pub struct LinkParseError {
    /// The text given.
    pub text: String,
    /// What is wrong.
    pub reason: String,
}

fn bad(text: &str, reason: impl Into<String>) -> LinkParseError {
    LinkParseError {
        text: text.to_string(),
        reason: reason.into(),
    }
}

fn parse_framing(s: &str) -> Option<(u8, Parity, u8)> {
    let b = s.as_bytes();
    if b.len() != 3 {
        return None;
    }
    let data = match b[0] {
        b'5'..=b'8' => b[0] - b'0',
        _ => return None,
    };
    let parity = match b[1].to_ascii_uppercase() {
        b'N' => Parity::None,
        b'E' => Parity::Even,
        b'O' => Parity::Odd,
        _ => return None,
    };
    let stop = match b[2] {
        b'1' => 1,
        b'2' => 2,
        _ => return None,
    };
    Some((data, parity, stop))
}

impl FromStr for LinkConfig {
    type Err = LinkParseError;

    fn from_str(text: &str) -> Result<LinkConfig, LinkParseError> {
        let (scheme, rest) = text.split_once(':').ok_or_else(|| bad(text, "no scheme"))?;
        match scheme {
            "serial" => {
                let mut parts = rest.split(':');
                let path = parts.next().filter(|p| !p.is_empty());
                let path = path.ok_or_else(|| bad(text, "no device path"))?;
                let baud = parts
                    .next()
                    .ok_or_else(|| bad(text, "no baud rate"))?
                    .parse::<u32>()
                    .ok()
                    .filter(|b| *b > 0)
                    .ok_or_else(|| bad(text, "the baud rate is not a positive number"))?;
                let mut cfg = SerialConfig {
                    path: PathBuf::from(path),
                    baud,
                    data_bits: 8,
                    parity: Parity::None,
                    stop_bits: 1,
                    rtscts: false,
                };
                for p in parts {
                    if p == "rtscts" {
                        cfg.rtscts = true;
                    } else if let Some((d, par, s)) = parse_framing(p) {
                        cfg.data_bits = d;
                        cfg.parity = par;
                        cfg.stop_bits = s;
                    } else {
                        return Err(bad(text, format!("unknown serial option `{p}`")));
                    }
                }
                Ok(LinkConfig::Serial(cfg))
            }
            "tcp" => {
                let (h, p) = rest
                    .rsplit_once(':')
                    .ok_or_else(|| bad(text, "expected HOST:PORT"))?;
                if h.is_empty() || p.parse::<u16>().is_err() {
                    return Err(bad(text, "expected HOST:PORT"));
                }
                Ok(LinkConfig::TcpClient(rest.to_string()))
            }
            "tcp-listen" => rest
                .parse::<SocketAddr>()
                .map(LinkConfig::TcpServer)
                .map_err(|_| bad(text, "expected IP:PORT")),
            "udp" => {
                let (b, p) = match rest.split_once('>') {
                    Some((b, p)) => (b, Some(p)),
                    None => (rest, None),
                };
                let bind = b
                    .parse::<SocketAddr>()
                    .map_err(|_| bad(text, "expected a local IP:PORT"))?;
                let peer = match p {
                    Some(p) => Some(
                        p.parse::<SocketAddr>()
                            .map_err(|_| bad(text, "expected a peer IP:PORT after `>`"))?,
                    ),
                    None => None,
                };
                Ok(LinkConfig::Udp { bind, peer })
            }
            other => Err(bad(text, format!("unknown scheme `{other}`"))),
        }
    }
}

impl fmt::Display for LinkConfig {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            LinkConfig::Serial(s) => {
                write!(f, "serial:{}:{}", s.path.display(), s.baud)?;
                if (s.data_bits, s.parity, s.stop_bits) != (8, Parity::None, 1) {
                    let p = match s.parity {
                        Parity::None => 'N',
                        Parity::Even => 'E',
                        Parity::Odd => 'O',
                    };
                    write!(f, ":{}{p}{}", s.data_bits, s.stop_bits)?;
                }
                if s.rtscts {
                    f.write_str(":rtscts")?;
                }
                Ok(())
            }
            LinkConfig::TcpClient(a) => write!(f, "tcp:{a}"),
            LinkConfig::TcpServer(a) => write!(f, "tcp-listen:{a}"),
            LinkConfig::Udp { bind, peer } => {
                write!(f, "udp:{bind}")?;
                if let Some(p) = peer {
                    write!(f, ">{p}")?;
                }
                Ok(())
            }
        }
    }
}

impl LinkConfig {
    /// Whether this is a byte-stream link (serial or TCP).
    pub fn is_stream(&self) -> bool {
        !matches!(self, LinkConfig::Udp { .. })
    }

    /// The serial device path, if this is a serial link (for systemd's `DeviceAllow=`).
    pub fn serial_path(&self) -> Option<&std::path::Path> {
        match self {
            LinkConfig::Serial(s) => Some(&s.path),
            _ => None,
        }
    }
}

/// Open a byte-stream link. A TCP listener waits for its (next) peer.
pub async fn open_stream(cfg: &LinkConfig) -> Result<Box<dyn ByteStream>, DriverError> {
    match cfg {
        LinkConfig::Serial(s) => {
            let data_bits = match s.data_bits {
                5 => tokio_serial::DataBits::Five,
                6 => tokio_serial::DataBits::Six,
                7 => tokio_serial::DataBits::Seven,
                8 => tokio_serial::DataBits::Eight,
                d => return Err(DriverError::config(format!("{d} data bits"))),
            };
            let parity = match s.parity {
                Parity::None => tokio_serial::Parity::None,
                Parity::Even => tokio_serial::Parity::Even,
                Parity::Odd => tokio_serial::Parity::Odd,
            };
            let stop = if s.stop_bits == 2 {
                tokio_serial::StopBits::Two
            } else {
                tokio_serial::StopBits::One
            };
            let flow = if s.rtscts {
                tokio_serial::FlowControl::Hardware
            } else {
                tokio_serial::FlowControl::None
            };
            let port = tokio_serial::new(s.path.to_string_lossy(), s.baud)
                .data_bits(data_bits)
                .parity(parity)
                .stop_bits(stop)
                .flow_control(flow)
                .open_native_async()
                .map_err(|e| {
                    DriverError::new(
                        crate::driver::ErrorKind::Disconnected,
                        format!("{}: {e}", s.path.display()),
                    )
                })?;
            Ok(Box::new(port))
        }
        LinkConfig::TcpClient(addr) => {
            let s = tokio::net::TcpStream::connect(addr.as_str())
                .await
                .map_err(|e| {
                    DriverError::new(
                        crate::driver::ErrorKind::Disconnected,
                        format!("{addr}: {e}"),
                    )
                })?;
            let _ = s.set_nodelay(true);
            Ok(Box::new(s))
        }
        LinkConfig::TcpServer(addr) => {
            let l = tokio::net::TcpListener::bind(addr)
                .await
                .map_err(|e| DriverError::config(format!("cannot listen on {addr}: {e}")))?;
            let (s, _) = l.accept().await?;
            let _ = s.set_nodelay(true);
            Ok(Box::new(s))
        }
        LinkConfig::Udp { .. } => Err(DriverError::config(format!(
            "{cfg}: a datagram link, not a byte stream"
        ))),
    }
}

/// Open a datagram link: the socket and its fixed peer, if any.
pub async fn open_datagram(
    cfg: &LinkConfig,
) -> Result<(tokio::net::UdpSocket, Option<SocketAddr>), DriverError> {
    match cfg {
        LinkConfig::Udp { bind, peer } => {
            let s = tokio::net::UdpSocket::bind(bind)
                .await
                .map_err(|e| DriverError::config(format!("cannot bind {bind}: {e}")))?;
            Ok((s, *peer))
        }
        other => Err(DriverError::config(format!(
            "{other}: a byte-stream link, not a datagram one"
        ))),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn link_strings_round_trip() {
        for s in [
            "serial:/dev/ttyUSB0:4800",
            "serial:/dev/serial/by-id/usb-u-blox:115200:7E2:rtscts",
            "tcp:10.0.0.5:29500",
            "tcp:heron.local:29500",
            "tcp-listen:127.0.0.1:10110",
            "udp:127.0.0.1:9445",
            "udp:0.0.0.0:9445>10.0.0.2:9444",
        ] {
            let l: LinkConfig = s.parse().unwrap();
            assert_eq!(l.to_string(), s);
        }
        let l: LinkConfig = "serial:/dev/ttyS0:9600:8N1".parse().unwrap();
        assert_eq!(l.to_string(), "serial:/dev/ttyS0:9600");
        assert_eq!(l.serial_path(), Some(std::path::Path::new("/dev/ttyS0")));
    }

    #[test]
    fn bad_links_say_why() {
        for (s, why) in [
            ("ttyUSB0", "no scheme"),
            ("serial::4800", "no device path"),
            ("serial:/dev/x", "no baud"),
            ("serial:/dev/x:fast", "baud"),
            ("serial:/dev/x:4800:9Q1", "unknown serial option"),
            ("tcp:nohost", "HOST:PORT"),
            ("tcp-listen:localhost:1", "IP:PORT"),
            ("udp:1.2.3.4:5>x", "peer"),
            ("can:vcan0", "unknown scheme"),
        ] {
            let e = s.parse::<LinkConfig>().unwrap_err().to_string();
            assert!(e.contains(why), "{s}: {e}");
        }
    }

    #[tokio::test]
    async fn tcp_links_connect_on_loopback() {
        use tokio::io::{AsyncReadExt, AsyncWriteExt};
        let l = tokio::net::TcpListener::bind("127.0.0.1:0").await.unwrap();
        let addr = l.local_addr().unwrap();
        let cfg: LinkConfig = format!("tcp:{addr}").parse().unwrap();
        let (client, server) = tokio::join!(open_stream(&cfg), l.accept());
        let mut client = client.unwrap();
        let (mut server, _) = server.unwrap();
        client.write_all(b"$GPHDT,1.0,T*00\r\n").await.unwrap();
        let mut buf = [0u8; 17];
        server.read_exact(&mut buf).await.unwrap();
        assert_eq!(&buf, b"$GPHDT,1.0,T*00\r\n");
        let e = open_stream(&"udp:127.0.0.1:0".parse().unwrap())
            .await
            .err()
            .unwrap();
        assert_eq!(e.kind(), crate::driver::ErrorKind::Config);
    }
}
