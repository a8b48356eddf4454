//! pShare's UDP datagrams and the uField host records they carry (spec §12.9.6,
//! §12.10.1), sans-IO: bytes in, typed values out.
//!
//! * A datagram is exactly one `CMOOSMsg` serialised as in §12.2 ([`crate::moos::Message`]),
//!   with no packet header: its length field equals the datagram's length. pShare does not
//!   send a message whose serialised size exceeds [`MAX_SEND_LEN`]; a receiver reads up to
//!   [`RECV_BUF_LEN`] bytes. [`decode_datagram`] is stricter than pShare (which posts a
//!   partly filled message on a bad datagram): a datagram that is not one whole notify
//!   message is an error here, so garbage never reaches the bus.
//! * A host record ([`HostRecord`]) is the `key=value` list pHostInfo posts as
//!   `PHI_HOST_INFO` and the brokers exchange in `NODE_BROKER_PING` / `NODE_BROKER_ACK`.
//!
//! The message codec itself is the MOOS one; this module adds the datagram rules on top.

use bytes::BytesMut;
use thiserror::Error;

use crate::moos::{DecodeError, Message, MsgType};

/// Largest serialised message pShare sends (48 KiB).
pub const MAX_SEND_LEN: usize = 49_152;
/// pShare's receive buffer: a datagram is read into this many bytes.
pub const RECV_BUF_LEN: usize = 131_072;

/// Why a datagram could not be made or read.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum PshareError {
    /// The message does not decode.
    #[error("datagram of {len} bytes: {source}")]
    Decode {
        /// Datagram length.
        len: usize,
        /// Cause.
        source: DecodeError,
    },
    /// The message's length field is not the datagram's length.
    #[error("datagram of {len} bytes holds a message of {declared} bytes")]
    LengthMismatch {
        /// Datagram length.
        len: usize,
        /// The message's declared length.
        declared: usize,
    },
    /// Not a notification.
    #[error("datagram holds a {kind:?} message, pShare sends only notifications")]
    NotNotify {
        /// The kind found.
        kind: MsgType,
    },
    /// Too big to send.
    #[error("message `{key}` is {len} bytes, more than pShare's {MAX_SEND_LEN}")]
    TooBig {
        /// The variable.
        key: String,
        /// Its serialised size.
        len: usize,
    },
}

/// Serialise `m` as one datagram (its kind is set to notify).
pub fn encode_datagram(m: &Message) -> Result<Vec<u8>, PshareError> {
    let len = m.encoded_len();
    if len > MAX_SEND_LEN {
        return Err(PshareError::TooBig {
            key: m.key.clone(),
            len,
        });
    }
    let mut out = BytesMut::with_capacity(len);
    if m.kind == MsgType::Notify {
        m.encode(&mut out);
    } else {
        let mut n = m.clone();
        n.kind = MsgType::Notify;
        n.encode(&mut out);
    }
    Ok(out.to_vec())
}

/// Read one datagram: exactly one notify message filling it.
pub fn decode_datagram(buf: &[u8]) -> Result<Message, PshareError> {
    let (m, used) = Message::decode(buf, 0).map_err(|source| PshareError::Decode {
        len: buf.len(),
        source,
    })?;
    if used != buf.len() {
        return Err(PshareError::LengthMismatch {
            len: buf.len(),
            declared: used,
        });
    }
    if m.kind != MsgType::Notify {
        return Err(PshareError::NotNotify { kind: m.kind });
    }
    Ok(m)
}

/// A uField host record (spec §12.10.1): who a community is and where its pShare listens.
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct HostRecord {
    /// Community (vehicle name, or `shoreside`).
    pub community: String,
    /// Its IP (`localhost` or a dotted quad).
    pub hostip: String,
    /// Its MOOSDB port.
    pub port_db: String,
    /// Its pShare input port.
    pub port_udp: String,
    /// Its pShare input routes, `&`-joined (`ip:port` or `multicast_N`).
    pub pshare_iroutes: String,
    /// Keyword.
    pub keyword: String,
    /// Alternative IPs.
    pub hostip_alts: String,
    /// Time warp as text.
    pub timewarp: String,
    /// Status (acks).
    pub status: String,
    /// Time stamp (pings).
    pub time: String,
    /// Try-host index (pings and acks).
    pub key: String,
    /// Ack counter (acks; written after `key`).
    pub id: String,
}

fn valid_ip(s: &str) -> bool {
    if s.eq_ignore_ascii_case("localhost") {
        return true;
    }
    let parts: Vec<&str> = s.split('.').collect();
    parts.len() == 4
        && parts.iter().all(|p| {
            !p.is_empty() && p.len() <= 3 && p.bytes().all(|b| b.is_ascii_digit()) && {
                p.parse::<u16>().is_ok_and(|n| n <= 255)
            }
        })
}

impl HostRecord {
    /// Parse a record; `None` when it is not valid (no community, a bad hostip or a
    /// non-numeric `port_db`), as the reference then holds an empty record.
    pub fn parse(s: &str) -> Option<HostRecord> {
        let mut r = HostRecord::default();
        for field in s.split(',') {
            let Some((k, v)) = field.split_once('=') else {
                continue;
            };
            let v = v.trim().to_string();
            match k.trim().to_ascii_lowercase().as_str() {
                "community" | "vname" => r.community = v,
                "hostip" => r.hostip = v,
                "port_db" => r.port_db = v,
                "port_udp" => r.port_udp = v,
                "pshare_iroutes" => r.pshare_iroutes = v,
                "keyword" => r.keyword = v,
                "key" => r.key = v,
                "hostip_alts" => r.hostip_alts = v,
                "timewarp" => r.timewarp = v,
                "status" => r.status = v,
                "time" => r.time = v,
                "id" => r.id = v,
                _ => {}
            }
        }
        let numeric = |s: &str| !s.is_empty() && s.parse::<f64>().is_ok();
        if r.community.is_empty() || !valid_ip(&r.hostip) || !numeric(&r.port_db) {
            return None;
        }
        if r.port_udp.is_empty() {
            if let Some((_, port)) = r.pshare_iroutes.split_once(':') {
                if port.parse::<u16>().is_ok() {
                    r.port_udp = port.to_string();
                }
            }
        }
        Some(r)
    }

    /// The record as the reference writes it (empty fields left out; `status` is
    /// written with its own value, not the reference's timewarp quirk, since no broker
    /// posts a record with a status through that path).
    pub fn to_spec(&self) -> String {
        let mut out = format!("community={}", self.community);
        let mut add = |k: &str, v: &str| {
            if !v.is_empty() {
                out.push_str(&format!(",{k}={v}"));
            }
        };
        add("hostip", &self.hostip);
        add("port_db", &self.port_db);
        add("port_udp", &self.port_udp);
        add("pshare_iroutes", &self.pshare_iroutes);
        add("keyword", &self.keyword);
        add("hostip_alts", &self.hostip_alts);
        add("timewarp", &self.timewarp);
        add("status", &self.status);
        add("time", &self.time);
        add("key", &self.key);
        add("id", &self.id);
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::moos::DataType;
    use proptest::prelude::*;

    fn report() -> Message {
        let mut m = Message::notify_string(
            "NODE_REPORT",
            "NAME=abe,X=1,Y=2,SPD=2,HDG=180,TIME=17971232195.42",
            17_971_232_195.42,
        );
        m.source = "pNodeReporter".into();
        m.community = "abe".into();
        m.id = 7;
        m
    }

    #[test]
    fn a_datagram_is_one_message() {
        let m = report();
        let d = encode_datagram(&m).unwrap();
        assert_eq!(d.len(), 54 + 11 + 13 + 3 + m.sval.len());
        assert_eq!(
            i32::from_le_bytes([d[0], d[1], d[2], d[3]]) as usize,
            d.len()
        );
        assert_eq!(d[8], b'N');
        assert_eq!(d[9], b'S');
        assert_eq!(decode_datagram(&d).unwrap(), m);
        // A byte more or less is an error, not a guess.
        let mut longer = d.clone();
        longer.push(0);
        assert!(matches!(
            decode_datagram(&longer),
            Err(PshareError::LengthMismatch { .. })
        ));
        assert!(decode_datagram(&d[..d.len() - 1]).is_err());
        assert!(decode_datagram(&[]).is_err());
    }

    #[test]
    fn too_big_is_not_sent() {
        let m = Message::notify_string("BIG", "x".repeat(MAX_SEND_LEN), 1.0);
        assert!(matches!(
            encode_datagram(&m),
            Err(PshareError::TooBig { .. })
        ));
        let ok = Message::notify_string("OK", "x".repeat(MAX_SEND_LEN - 54 - 2), 1.0);
        assert_eq!(encode_datagram(&ok).unwrap().len(), MAX_SEND_LEN);
    }

    #[test]
    fn other_kinds_are_refused_and_sent_as_notify() {
        let mut m = report();
        m.kind = MsgType::Register;
        let d = encode_datagram(&m).unwrap();
        assert_eq!(decode_datagram(&d).unwrap().kind, MsgType::Notify);
        let mut raw = BytesMut::new();
        m.encode(&mut raw);
        assert!(matches!(
            decode_datagram(&raw),
            Err(PshareError::NotNotify { .. })
        ));
    }

    #[test]
    fn host_records() {
        let s = "community=abe,hostip=localhost,port_db=9001,port_udp=9201,\
                 pshare_iroutes=localhost:9201,timewarp=10,time=17971232195.42,key=0";
        let r = HostRecord::parse(s).unwrap();
        assert_eq!(r.community, "abe");
        assert_eq!(r.port_udp, "9201");
        assert_eq!(r.key, "0");
        assert_eq!(r.to_spec(), s);
        // port_udp from a single iroute.
        let r = HostRecord::parse(
            "community=shoreside,hostip=127.0.0.1,port_db=9000,pshare_iroutes=127.0.0.1:9200",
        )
        .unwrap();
        assert_eq!(r.port_udp, "9200");
        assert!(HostRecord::parse("hostip=localhost,port_db=9000").is_none());
        assert!(HostRecord::parse("community=a,hostip=256.0.0.1,port_db=9000").is_none());
        assert!(HostRecord::parse("community=a,hostip=localhost,port_db=x").is_none());
        assert!(HostRecord::parse("").is_none());
    }

    fn any_message() -> impl Strategy<Value = Message> {
        (
            any::<i32>(),
            "[a-zA-Z_]{0,12}",
            "[a-z]{0,8}",
            "[A-Z_]{1,20}",
            any::<f64>(),
            any::<f64>(),
            prop_oneof![
                Just(DataType::Double),
                Just(DataType::String),
                Just(DataType::Binary)
            ],
            "\\PC{0,80}",
        )
            .prop_map(|(id, src, community, key, time, dval, dt, sval)| {
                let mut m = Message::new(MsgType::Notify, key);
                m.id = id;
                m.source = src;
                m.community = community;
                m.time = time;
                m.dval = dval;
                m.data_type = dt;
                m.sval = sval.into_bytes().into();
                m
            })
    }

    proptest! {
        #[test]
        fn round_trip(m in any_message()) {
            let d = encode_datagram(&m).unwrap();
            let back = decode_datagram(&d).unwrap();
            prop_assert_eq!(back.key, m.key.clone());
            prop_assert_eq!(back.sval, m.sval.clone());
            prop_assert_eq!(back.community, m.community.clone());
            prop_assert_eq!(back.time.to_bits(), m.time.to_bits());
            prop_assert_eq!(back.dval.to_bits(), m.dval.to_bits());
        }

        #[test]
        fn garbage_never_panics(bytes in proptest::collection::vec(any::<u8>(), 0..300)) {
            let _ = decode_datagram(&bytes);
        }

        #[test]
        fn every_prefix_and_chunk_is_refused_or_whole(m in any_message(), cut in 0usize..400) {
            // A datagram arrives whole or not at all; every truncation is an error.
            let d = encode_datagram(&m).unwrap();
            let cut = cut % (d.len() + 1);
            let r = decode_datagram(&d[..cut]);
            prop_assert_eq!(r.is_ok(), cut == d.len());
            // Two datagrams glued together are not one.
            let mut two = d.clone();
            two.extend_from_slice(&d);
            prop_assert!(decode_datagram(&two).is_err());
        }

        #[test]
        fn host_record_text_never_panics(s in "\\PC{0,120}") {
            if let Some(r) = HostRecord::parse(&s) {
                let again = HostRecord::parse(&r.to_spec());
                prop_assert!(again.is_some());
            }
        }
    }
}
