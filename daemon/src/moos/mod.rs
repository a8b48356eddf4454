//! The bus over the MOOS V10 wire protocol (spec §12): a MOOSDB-compatible
//! server ([`server`]) that lets MOOS tools (uXMS, pMarineViewer, uPokeDB) join
//! the daemon's bus, and a client ([`client`]) used to join an existing MOOSDB
//! (the `[moos] connect` bridge, [`bridge`]) and by the `poke`/`scope` tools,
//! and a thread-based client that behaves as libMOOS's asynchronous client
//! ([`libmoos`]) for tests and benchmarks.
//!
//! This file holds the conversions between bus [`Var`]s and wire
//! [`Message`]s and the small helpers both sides share.

pub mod bridge;
pub mod client;
pub mod libmoos;
pub mod server;
pub mod tools;

use backseat_protocols::moos::{DataType, Message, MessageRef, MsgType};
use bytes::Bytes;

use crate::bus::{Value, Var};
use crate::clock::Timestamp;

/// The default MOOSDB port.
pub const DEFAULT_PORT: u16 = 9000;

/// A wire `N` view of a bus variable (id -1, dval2 -1), borrowing it. A local write
/// (empty community) is sent as from `local_community`, the bus's own.
pub fn var_as_message<'a>(v: &'a Var, local_community: &'a str) -> MessageRef<'a> {
    let (data_type, dval, sval): (DataType, f64, &[u8]) = match &v.value {
        Value::Double(d) => (DataType::Double, *d, &[]),
        Value::String(s) => (DataType::String, -1.0, s.as_bytes()),
        Value::Binary(b) => (DataType::Binary, -1.0, b),
    };
    MessageRef {
        id: -1,
        kind: MsgType::Notify,
        data_type,
        source: &v.source,
        source_aux: &v.source_aux,
        community: if v.community.is_empty() {
            local_community
        } else {
            &v.community
        },
        key: &v.name,
        time: v.time.as_secs_f64(),
        dval,
        dval2: -1.0,
        sval,
    }
}

/// An owned `N` message for a bus variable (see [`var_as_message`] for the community).
pub fn var_to_message(v: &Var, local_community: &str) -> Message {
    let r = var_as_message(v, local_community);
    Message {
        id: r.id,
        kind: r.kind,
        data_type: r.data_type,
        source: v.source.clone(),
        source_aux: v.source_aux.clone(),
        community: r.community.to_owned(),
        key: v.name.clone(),
        time: r.time,
        dval: r.dval,
        dval2: r.dval2,
        sval: Bytes::copy_from_slice(r.sval),
    }
}

/// The bus variable written by a `N` message, `None` for a message that
/// carries no value (data type not set).
pub fn message_to_var(m: Message) -> Option<Var> {
    let value = match m.data_type {
        DataType::Double => Value::Double(m.dval),
        // The decoder has checked that `S` values are UTF-8 (lossy is only a
        // fallback); converting the unique buffer reuses its allocation.
        DataType::String => Value::String(
            String::from_utf8(Vec::from(m.sval))
                .unwrap_or_else(|e| String::from_utf8_lossy(e.as_bytes()).into_owned()),
        ),
        DataType::Binary => Value::Binary(m.sval),
        DataType::NotSet => return None,
    };
    Some(Var {
        name: m.key,
        value,
        source: m.source,
        source_aux: m.source_aux,
        community: m.community,
        time: Timestamp::from_secs_f64(m.time),
    })
}

/// The bus variable written by a borrowed `N` message (one copy of each
/// field, no intermediate owned message); `None` without a value.
pub fn message_ref_to_var(m: &MessageRef<'_>) -> Option<Var> {
    let value = match m.data_type {
        DataType::Double => Value::Double(m.dval),
        DataType::String => Value::String(String::from_utf8_lossy(m.sval).into_owned()),
        DataType::Binary => Value::Binary(Bytes::copy_from_slice(m.sval)),
        DataType::NotSet => return None,
    };
    Some(Var {
        name: m.key.to_owned(),
        value,
        source: m.source.to_owned(),
        source_aux: m.source_aux.to_owned(),
        community: m.community.to_owned(),
        time: Timestamp::from_secs_f64(m.time),
    })
}

/// This host's name, for the welcome's `hostname=` (Linux `/proc`, else
/// `/etc/hostname`, else `localhost`).
pub fn hostname() -> String {
    ["/proc/sys/kernel/hostname", "/etc/hostname"]
        .iter()
        .find_map(|p| std::fs::read_to_string(p).ok())
        .map(|s| s.trim().to_owned())
        .filter(|s| !s.is_empty())
        .unwrap_or_else(|| "localhost".into())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn var_message_roundtrip() {
        for value in [
            Value::Double(2.5),
            Value::String("hi".into()),
            Value::Binary(Bytes::from_static(&[1, 2, 255])),
        ] {
            let mut v = Var::new("K", value, "src", Timestamp::from_secs_f64(12.5));
            v.source_aux = "aux".into();
            v.community = "c".into();
            let m = var_to_message(&v, "local");
            let mut buf = Vec::new();
            var_as_message(&v, "local").encode(&mut buf);
            let mut buf2 = Vec::new();
            m.encode(&mut buf2);
            assert_eq!(buf, buf2);
            assert_eq!(message_ref_to_var(&m.as_ref()), Some(v.clone()));
            assert_eq!(message_to_var(m), Some(v));
        }
        let mut n = Message::new(MsgType::Notify, "X");
        n.data_type = DataType::NotSet;
        assert_eq!(message_to_var(n), None);
    }

    #[test]
    fn local_write_goes_out_with_the_bus_community() {
        let v = Var::new(
            "K",
            Value::Double(1.0),
            "src",
            Timestamp::from_secs_f64(1.0),
        );
        assert_eq!(var_as_message(&v, "shore").community, "shore");
        assert_eq!(var_to_message(&v, "shore").community, "shore");
    }
}
