//! The MOOS V10 connection handshake (spec §12.4), sans-IO: the 32-byte
//! protocol string, the client's name message, and the server's welcome or
//! poison reply, each built and checked here; the socket code lives in the
//! daemon.
//!
//! ```text
//! client                                   server
//!   "ELKS CAN'T DANCE 2/8/10" + NUL pad (32 raw bytes)  ->
//!   packet[ i/S key="asynchronous"|"" sval=<name> time=<client time> ] ->
//!                                 <-  packet[ W/D dval=skew sval="asynchronous"
//!                                             src_aux="hostname=<host>" community ]
//!                              or <-  packet[ K/S sval=<reason> ]  and close
//! ```

use bytes::Bytes;
use thiserror::Error;

use super::message::{DataType, Message, MsgType};

/// The V10 wire protocol name.
pub const PROTOCOL_STRING: &str = "ELKS CAN'T DANCE 2/8/10";

/// Size of the raw protocol-string preamble.
pub const PREAMBLE_LEN: usize = 32;

/// The key of the name message (and `sval` of the welcome) of an asynchronous
/// V10 client.
pub const ASYNCHRONOUS: &str = "asynchronous";

/// What can go wrong in a handshake.
#[derive(Debug, Clone, PartialEq, Eq, Error)]
pub enum HandshakeError {
    /// The peer speaks another protocol version (or not MOOS at all).
    #[error("wire protocol mismatch: expected {PROTOCOL_STRING:?}, got {got:?}")]
    ProtocolMismatch {
        /// The peer's protocol string, lossily decoded up to the first NUL.
        got: String,
    },
    /// The message is not the one this step expects.
    #[error("expected a {expected} message, got type {got:?}")]
    UnexpectedMessage {
        /// What the step expects.
        expected: &'static str,
        /// The kind received.
        got: MsgType,
    },
    /// The client's name is empty or not text.
    #[error("client name is empty or not UTF-8")]
    BadName,
    /// The server refused the client (`K` poison).
    #[error("server refused the connection: {reason}")]
    Poisoned {
        /// The server's reason.
        reason: String,
    },
    /// A packet with no message where one was expected.
    #[error("empty packet during handshake")]
    EmptyPacket,
}

/// The 32 bytes a client sends first.
pub fn preamble() -> [u8; PREAMBLE_LEN] {
    let mut b = [0u8; PREAMBLE_LEN];
    b[..PROTOCOL_STRING.len()].copy_from_slice(PROTOCOL_STRING.as_bytes());
    b
}

/// Check a received preamble: the text up to the first NUL must equal the
/// protocol string, ignoring ASCII case (as `MOOSStrCmp`).
pub fn check_preamble(b: &[u8; PREAMBLE_LEN]) -> Result<(), HandshakeError> {
    let end = b.iter().position(|&c| c == 0).unwrap_or(PREAMBLE_LEN);
    let got = &b[..end];
    if got.eq_ignore_ascii_case(PROTOCOL_STRING.as_bytes()) {
        Ok(())
    } else {
        Err(HandshakeError::ProtocolMismatch {
            got: String::from_utf8_lossy(got).into_owned(),
        })
    }
}

/// The client's name message, step 2.
#[derive(Debug, Clone, PartialEq)]
pub struct ClientHello {
    /// The client's (unique) name.
    pub name: String,
    /// A V10 asynchronous client (server pushes mail) or a legacy synchronous one.
    pub asynchronous: bool,
    /// The client's MOOS time when it sent the message.
    pub time: f64,
}

impl ClientHello {
    /// The wire message.
    pub fn to_message(&self) -> Message {
        let mut m = Message::new(
            MsgType::Data,
            if self.asynchronous { ASYNCHRONOUS } else { "" },
        );
        m.data_type = DataType::String;
        m.sval = Bytes::from(self.name.clone().into_bytes());
        m.time = self.time;
        m
    }

    /// Read a name message (the server accepts any data type, as MOOS does).
    pub fn from_message(m: &Message) -> Result<ClientHello, HandshakeError> {
        if m.kind != MsgType::Data {
            return Err(HandshakeError::UnexpectedMessage {
                expected: "name (i)",
                got: m.kind,
            });
        }
        let name = m
            .sval_str()
            .filter(|s| !s.is_empty())
            .ok_or(HandshakeError::BadName)?;
        Ok(ClientHello {
            name: name.to_owned(),
            asynchronous: m.key.eq_ignore_ascii_case(ASYNCHRONOUS),
            time: m.time,
        })
    }
}

/// The server's welcome, step 4.
#[derive(Debug, Clone, PartialEq)]
pub struct Welcome {
    /// Server MOOS time minus the client's time in its name message, seconds.
    pub skew: f64,
    /// The server supports asynchronous clients.
    pub asynchronous: bool,
    /// The server's community.
    pub community: String,
    /// The server's host name as it sees itself (from `hostname=`), if given.
    pub hostname: Option<String>,
    /// The server's MOOS time when it sent the welcome.
    pub time: f64,
}

impl Welcome {
    /// Build the welcome for a client whose name message carried `client_time`.
    pub fn new(server_time: f64, client_time: f64, community: &str, hostname: &str) -> Welcome {
        Welcome {
            skew: server_time - client_time,
            asynchronous: true,
            community: community.to_owned(),
            hostname: Some(hostname.to_owned()),
            time: server_time,
        }
    }

    /// The wire message.
    pub fn to_message(&self) -> Message {
        let mut m = Message::new(MsgType::Welcome, "");
        m.dval = self.skew;
        m.time = self.time;
        if self.asynchronous {
            m.sval = Bytes::from_static(ASYNCHRONOUS.as_bytes());
        }
        if let Some(h) = &self.hostname {
            m.source_aux = format!("hostname={h}");
        }
        m.community = self.community.clone();
        m
    }

    /// Read the server's reply: a welcome, or the reason of a poison.
    pub fn from_message(m: &Message) -> Result<Welcome, HandshakeError> {
        match m.kind {
            MsgType::Welcome => Ok(Welcome {
                skew: m.dval,
                asynchronous: m
                    .sval_str()
                    .is_some_and(|s| s.eq_ignore_ascii_case(ASYNCHRONOUS)),
                community: m.community.clone(),
                hostname: m
                    .source_aux
                    .split(',')
                    .find_map(|kv| kv.strip_prefix("hostname="))
                    .map(str::to_owned),
                time: m.time,
            }),
            MsgType::Poison => Err(HandshakeError::Poisoned {
                reason: String::from_utf8_lossy(&m.sval).into_owned(),
            }),
            other => Err(HandshakeError::UnexpectedMessage {
                expected: "welcome (W)",
                got: other,
            }),
        }
    }
}

/// The poison message refusing a client.
pub fn poison(reason: &str) -> Message {
    let mut m = Message::new(MsgType::Poison, "");
    m.data_type = DataType::String;
    m.sval = Bytes::from(reason.to_owned().into_bytes());
    m
}

/// The reason text the MOOSDB gives for a duplicate client name.
pub fn duplicate_name_reason(name: &str) -> String {
    format!("A client of this name (\"{name}\") already exists")
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn preamble_bytes() {
        let p = preamble();
        assert_eq!(&p[..23], b"ELKS CAN'T DANCE 2/8/10");
        assert!(p[23..].iter().all(|&b| b == 0));
        assert_eq!(check_preamble(&p), Ok(()));
        let mut lower = [0u8; 32];
        lower[..23].copy_from_slice(b"elks can't dance 2/8/10");
        assert_eq!(check_preamble(&lower), Ok(()));
        let mut old = [0u8; 32];
        old[..24].copy_from_slice(b"ELKS CAN'T DANCE 30/7/10");
        assert!(matches!(
            check_preamble(&old),
            Err(HandshakeError::ProtocolMismatch { got }) if got == "ELKS CAN'T DANCE 30/7/10"
        ));
    }

    #[test]
    fn hello_roundtrip() {
        let h = ClientHello {
            name: "uXMS_12".into(),
            asynchronous: true,
            time: 17.5,
        };
        let m = h.to_message();
        assert_eq!(m.kind, MsgType::Data);
        assert_eq!(m.data_type, DataType::String);
        assert_eq!(m.key, "asynchronous");
        assert_eq!(m.id, -1);
        assert_eq!(ClientHello::from_message(&m), Ok(h));
        let legacy = ClientHello {
            name: "old".into(),
            asynchronous: false,
            time: 1.0,
        };
        assert_eq!(legacy.to_message().key, "");
        assert_eq!(ClientHello::from_message(&legacy.to_message()), Ok(legacy));
        let mut empty = Message::new(MsgType::Data, "asynchronous");
        empty.data_type = DataType::String;
        assert_eq!(
            ClientHello::from_message(&empty),
            Err(HandshakeError::BadName)
        );
    }

    #[test]
    fn welcome_and_poison() {
        let w = Welcome::new(100.0, 99.5, "alpha", "boat");
        assert_eq!(w.skew, 0.5);
        let m = w.to_message();
        assert_eq!(m.sval_str(), Some("asynchronous"));
        assert_eq!(m.source_aux, "hostname=boat");
        assert_eq!(m.data_type, DataType::Double);
        assert_eq!(Welcome::from_message(&m), Ok(w));
        let k = poison(&duplicate_name_reason("x"));
        assert_eq!(
            Welcome::from_message(&k),
            Err(HandshakeError::Poisoned {
                reason: "A client of this name (\"x\") already exists".into()
            })
        );
    }
}
