//! One MOOS message (`CMOOSMsg`): its fields, kinds and data types, and its
//! byte-exact serialisation (spec §12.1–12.2).
//!
//! ```text
//!  offset  size  field       notes
//!  0       4     length      i32 LE, bytes of this message including this field
//!  4       4     id          i32 LE, -1 default, -2 server requests
//!  8       1     msg_type    b'N' notify, b'R' register, ... (MsgType)
//!  9       1     data_type   b'D' double, b'S' string, b'B' binary, b'~' not set
//!  10      4+n   src         string = [i32 LE byte length][bytes], no terminator
//!  ..      4+n   src_aux
//!  ..      4+n   community
//!  ..      4+n   key         variable name
//!  ..      8     time        f64 LE, writer's (warped) MOOS time, seconds
//!  ..      8     dval        f64 LE
//!  ..      8     dval2       f64 LE
//!  ..      4+n   sval        string or binary payload
//! ```
//! The smallest message (all strings empty) is [`MIN_MESSAGE_LEN`] = 54 bytes.
//!
//! Encoding works from a borrowed [`MessageRef`] so that a server can serialise
//! values it holds elsewhere without building an owned [`Message`] first.
//! Decoding checks every length before reading and never panics.

use bytes::{BufMut, Bytes};
use thiserror::Error;

/// Size of a message whose five strings are all empty: 2 ints, 2 chars,
/// 5 string lengths and 3 doubles.
pub const MIN_MESSAGE_LEN: usize = 4 + 4 + 1 + 1 + 5 * 4 + 3 * 8;

/// The kind of a message (`m_cMsgType`), one ASCII byte on the wire.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum MsgType {
    /// `N`: a variable was written (publish, or a notification to a subscriber).
    Notify,
    /// `R`: register for a variable; `dval` is the minimum interval in seconds.
    Register,
    /// `U`: unregister from a variable.
    Unregister,
    /// `*`: wildcard register; `sval` = `AppPattern=..,VarPattern=..,Interval=..`.
    WildcardRegister,
    /// `/`: wildcard unregister, same `sval` format.
    WildcardUnregister,
    /// `Q`: server request (`ALL`, `VAR_SUMMARY`, `PROC_SUMMARY`, `DB_CLEAR`).
    ServerRequest,
    /// `T`: timing message of an asynchronous client (`_async_timing`).
    Timing,
    /// `.`: null message; a synchronous server's reply leads with one.
    Null,
    /// `W`: the server's welcome at the end of the handshake.
    Welcome,
    /// `K`: poison, the server rejects the client (`sval` = reason).
    Poison,
    /// `i`: data, the client's name message in the handshake.
    Data,
    /// `C`: command message (ignored by the DB).
    Command,
    /// `A`: anonymous.
    Anonymous,
    /// `~`: not set.
    NotSet,
    /// `^`: terminate (client-internal).
    Terminate,
}

impl MsgType {
    /// All message kinds, in the order of the spec's table.
    pub const ALL: [MsgType; 15] = [
        MsgType::Notify,
        MsgType::Register,
        MsgType::Unregister,
        MsgType::WildcardRegister,
        MsgType::WildcardUnregister,
        MsgType::ServerRequest,
        MsgType::Timing,
        MsgType::Null,
        MsgType::Welcome,
        MsgType::Poison,
        MsgType::Data,
        MsgType::Command,
        MsgType::Anonymous,
        MsgType::NotSet,
        MsgType::Terminate,
    ];

    /// The wire byte of this kind.
    pub fn as_byte(self) -> u8 {
        match self {
            MsgType::Notify => b'N',
            MsgType::Register => b'R',
            MsgType::Unregister => b'U',
            MsgType::WildcardRegister => b'*',
            MsgType::WildcardUnregister => b'/',
            MsgType::ServerRequest => b'Q',
            MsgType::Timing => b'T',
            MsgType::Null => b'.',
            MsgType::Welcome => b'W',
            MsgType::Poison => b'K',
            MsgType::Data => b'i',
            MsgType::Command => b'C',
            MsgType::Anonymous => b'A',
            MsgType::NotSet => b'~',
            MsgType::Terminate => b'^',
        }
    }

    /// The kind for a wire byte, `None` for a byte MOOS does not define.
    pub fn from_byte(b: u8) -> Option<MsgType> {
        MsgType::ALL.into_iter().find(|t| t.as_byte() == b)
    }
}

/// The data type of a message (`m_cDataType`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum DataType {
    /// `D`: the value is `dval`.
    Double,
    /// `S`: the value is `sval`, text.
    String,
    /// `B`: the value is `sval`, arbitrary bytes.
    Binary,
    /// `~`: not set (a variable registered for but never written, in `ALL` replies).
    NotSet,
}

impl DataType {
    /// The wire byte of this data type.
    pub fn as_byte(self) -> u8 {
        match self {
            DataType::Double => b'D',
            DataType::String => b'S',
            DataType::Binary => b'B',
            DataType::NotSet => b'~',
        }
    }

    /// The data type for a wire byte, `None` for an undefined byte.
    pub fn from_byte(b: u8) -> Option<DataType> {
        match b {
            b'D' => Some(DataType::Double),
            b'S' => Some(DataType::String),
            b'B' => Some(DataType::Binary),
            b'~' => Some(DataType::NotSet),
            _ => None,
        }
    }
}

/// Why bytes could not be decoded as a MOOS message or packet. Offsets count
/// from the start of the packet (or of the message when decoded alone).
#[derive(Debug, Clone, PartialEq, Eq, Error)]
pub enum DecodeError {
    /// A field runs past the end of the available bytes.
    #[error("truncated {field} at offset {offset}: need {needed} bytes, {available} available")]
    Truncated {
        /// The field being read.
        field: &'static str,
        /// Where the field starts.
        offset: usize,
        /// Bytes the field needs.
        needed: usize,
        /// Bytes left.
        available: usize,
    },
    /// A message's own length field is impossible.
    #[error("message at offset {offset} declares length {declared}, must be {min}..={available}")]
    BadMessageLength {
        /// Start of the message.
        offset: usize,
        /// The declared length.
        declared: i32,
        /// The smallest possible message.
        min: usize,
        /// Bytes left for the message.
        available: usize,
    },
    /// The fields of a message take more bytes than its length field says.
    #[error("message at offset {offset} declares length {declared} but its fields take {parsed}")]
    MessageLengthMismatch {
        /// Start of the message.
        offset: usize,
        /// The declared length.
        declared: usize,
        /// Bytes the fields take.
        parsed: usize,
    },
    /// A string length prefix is negative.
    #[error("{field} at offset {offset} has negative length {len}")]
    NegativeStringLength {
        /// The string field.
        field: &'static str,
        /// Where its length prefix is.
        offset: usize,
        /// The length read.
        len: i32,
    },
    /// The message type byte is not one MOOS defines.
    #[error("unknown message type byte 0x{byte:02x} at offset {offset}")]
    UnknownMsgType {
        /// Where the byte is.
        offset: usize,
        /// The byte.
        byte: u8,
    },
    /// The data type byte is not `D`, `S`, `B` or `~`.
    #[error("unknown data type byte 0x{byte:02x} at offset {offset}")]
    UnknownDataType {
        /// Where the byte is.
        offset: usize,
        /// The byte.
        byte: u8,
    },
    /// A text field (src, src_aux, community, key, or a `S` value) is not UTF-8.
    #[error("{field} at offset {offset} is not valid UTF-8")]
    InvalidUtf8 {
        /// The field.
        field: &'static str,
        /// Where its bytes start.
        offset: usize,
    },
    /// The packet length is outside the accepted range.
    #[error("packet length {declared} outside {min}..={max}")]
    BadPacketLength {
        /// The declared length.
        declared: i32,
        /// The smallest packet (the 9-byte header).
        min: usize,
        /// The largest packet this decoder accepts.
        max: usize,
    },
    /// The packet's message count is negative or cannot fit in its length.
    #[error("packet declares {count} messages, at most {max} fit")]
    BadMessageCount {
        /// The declared count.
        count: i32,
        /// How many minimal messages would fit.
        max: usize,
    },
    /// The compression flag is not 0 (MOOS never compresses).
    #[error("packet compression flag is {flag}, only 0 is defined")]
    Compressed {
        /// The flag byte.
        flag: u8,
    },
    /// Bytes are left in the packet after its last message.
    #[error("{count} trailing bytes after the last message at offset {offset}")]
    TrailingBytes {
        /// Where the trailing bytes start.
        offset: usize,
        /// How many there are.
        count: usize,
    },
}

/// An owned MOOS message, field for field as on the wire.
///
/// The value is `dval` for [`DataType::Double`] and `sval` for
/// [`DataType::String`] (valid UTF-8, checked on decode) and
/// [`DataType::Binary`]; the other fields are carried as they are.
#[derive(Debug, Clone, PartialEq)]
pub struct Message {
    /// Client-assigned id (-1 default, -2 server requests).
    pub id: i32,
    /// Message kind.
    pub kind: MsgType,
    /// Data type of the value.
    pub data_type: DataType,
    /// Publishing client's name.
    pub source: String,
    /// Free auxiliary source text (e.g. `12:waypt_survey`).
    pub source_aux: String,
    /// Originating community.
    pub community: String,
    /// Variable name.
    pub key: String,
    /// Writer's MOOS time, seconds.
    pub time: f64,
    /// Double value.
    pub dval: f64,
    /// Auxiliary double.
    pub dval2: f64,
    /// String or binary value.
    pub sval: Bytes,
}

impl Message {
    /// A message of `kind` with MOOS's defaults: id -1, data type double, empty
    /// strings, time, dval and dval2 -1 (as `CMOOSMsg`'s constructor).
    pub fn new(kind: MsgType, key: impl Into<String>) -> Message {
        Message {
            id: -1,
            kind,
            data_type: DataType::Double,
            source: String::new(),
            source_aux: String::new(),
            community: String::new(),
            key: key.into(),
            time: -1.0,
            dval: -1.0,
            dval2: -1.0,
            sval: Bytes::new(),
        }
    }

    /// A `N` notification of a double.
    pub fn notify_double(key: impl Into<String>, value: f64, time: f64) -> Message {
        let mut m = Message::new(MsgType::Notify, key);
        m.dval = value;
        m.time = time;
        m
    }

    /// A `N` notification of a string.
    pub fn notify_string(key: impl Into<String>, value: impl Into<String>, time: f64) -> Message {
        let mut m = Message::new(MsgType::Notify, key);
        m.data_type = DataType::String;
        m.sval = Bytes::from(value.into().into_bytes());
        m.time = time;
        m
    }

    /// A `N` notification of a binary string.
    pub fn notify_binary(key: impl Into<String>, value: impl Into<Bytes>, time: f64) -> Message {
        let mut m = Message::new(MsgType::Notify, key);
        m.data_type = DataType::Binary;
        m.sval = value.into();
        m.time = time;
        m
    }

    /// `sval` as text, `None` if it is not UTF-8.
    pub fn sval_str(&self) -> Option<&str> {
        std::str::from_utf8(&self.sval).ok()
    }

    /// A borrowed view for encoding.
    pub fn as_ref(&self) -> MessageRef<'_> {
        MessageRef {
            id: self.id,
            kind: self.kind,
            data_type: self.data_type,
            source: &self.source,
            source_aux: &self.source_aux,
            community: &self.community,
            key: &self.key,
            time: self.time,
            dval: self.dval,
            dval2: self.dval2,
            sval: &self.sval,
        }
    }

    /// Serialised size in bytes (`GetSizeInBytesWhenSerialised`).
    pub fn encoded_len(&self) -> usize {
        self.as_ref().encoded_len()
    }

    /// Append the serialised message to `out`.
    pub fn encode(&self, out: &mut impl BufMut) {
        self.as_ref().encode(out)
    }

    /// Decode one message from the start of `buf`, returning it and the number
    /// of bytes it occupies (its declared length, which may exceed its fields).
    /// `base` is added to error offsets (the message's offset in its packet).
    pub fn decode(buf: &[u8], base: usize) -> Result<(Message, usize), DecodeError> {
        decode_message(buf, base)
    }
}

/// A borrowed message, the input of the encoder.
#[derive(Debug, Clone, Copy)]
pub struct MessageRef<'a> {
    /// Client-assigned id.
    pub id: i32,
    /// Message kind.
    pub kind: MsgType,
    /// Data type of the value.
    pub data_type: DataType,
    /// Publishing client's name.
    pub source: &'a str,
    /// Auxiliary source text.
    pub source_aux: &'a str,
    /// Originating community.
    pub community: &'a str,
    /// Variable name.
    pub key: &'a str,
    /// Writer's MOOS time, seconds.
    pub time: f64,
    /// Double value.
    pub dval: f64,
    /// Auxiliary double.
    pub dval2: f64,
    /// String or binary value.
    pub sval: &'a [u8],
}

impl<'a> MessageRef<'a> {
    /// Decode one message from the start of `buf` without copying (the
    /// borrowed twin of [`Message::decode`], same checks and errors).
    pub fn decode(buf: &'a [u8], base: usize) -> Result<(MessageRef<'a>, usize), DecodeError> {
        decode_message_ref(buf, base)
    }

    /// An owned copy.
    pub fn to_owned_message(&self) -> Message {
        Message {
            id: self.id,
            kind: self.kind,
            data_type: self.data_type,
            source: self.source.to_owned(),
            source_aux: self.source_aux.to_owned(),
            community: self.community.to_owned(),
            key: self.key.to_owned(),
            time: self.time,
            dval: self.dval,
            dval2: self.dval2,
            sval: Bytes::copy_from_slice(self.sval),
        }
    }

    /// Serialised size in bytes.
    pub fn encoded_len(&self) -> usize {
        MIN_MESSAGE_LEN
            + self.source.len()
            + self.source_aux.len()
            + self.community.len()
            + self.key.len()
            + self.sval.len()
    }

    /// Append the serialised message to `out`.
    ///
    /// A message longer than `i32::MAX` bytes cannot be represented; its
    /// length field then saturates (callers bound sizes far below that).
    pub fn encode(&self, out: &mut impl BufMut) {
        out.put_i32_le(len_i32(self.encoded_len()));
        out.put_i32_le(self.id);
        out.put_u8(self.kind.as_byte());
        out.put_u8(self.data_type.as_byte());
        put_string(out, self.source.as_bytes());
        put_string(out, self.source_aux.as_bytes());
        put_string(out, self.community.as_bytes());
        put_string(out, self.key.as_bytes());
        out.put_f64_le(self.time);
        out.put_f64_le(self.dval);
        out.put_f64_le(self.dval2);
        put_string(out, self.sval);
    }
}

pub(crate) fn len_i32(n: usize) -> i32 {
    i32::try_from(n).unwrap_or(i32::MAX)
}

fn put_string(out: &mut impl BufMut, s: &[u8]) {
    out.put_i32_le(len_i32(s.len()));
    out.put_slice(s);
}

/// A bounds-checked little-endian reader over a message.
struct Reader<'a> {
    buf: &'a [u8],
    pos: usize,
    base: usize,
}

impl<'a> Reader<'a> {
    fn take(&mut self, field: &'static str, n: usize) -> Result<&'a [u8], DecodeError> {
        let available = self.buf.len() - self.pos;
        if n > available {
            return Err(DecodeError::Truncated {
                field,
                offset: self.base + self.pos,
                needed: n,
                available,
            });
        }
        let s = &self.buf[self.pos..self.pos + n];
        self.pos += n;
        Ok(s)
    }

    fn i32(&mut self, field: &'static str) -> Result<i32, DecodeError> {
        let b = self.take(field, 4)?;
        Ok(i32::from_le_bytes([b[0], b[1], b[2], b[3]]))
    }

    fn u8(&mut self, field: &'static str) -> Result<u8, DecodeError> {
        Ok(self.take(field, 1)?[0])
    }

    fn f64(&mut self, field: &'static str) -> Result<f64, DecodeError> {
        let b = self.take(field, 8)?;
        let mut a = [0u8; 8];
        a.copy_from_slice(b);
        Ok(f64::from_le_bytes(a))
    }

    fn bytes(&mut self, field: &'static str) -> Result<(&'a [u8], usize), DecodeError> {
        let at = self.base + self.pos;
        let len = self.i32(field)?;
        let n = usize::try_from(len).map_err(|_| DecodeError::NegativeStringLength {
            field,
            offset: at,
            len,
        })?;
        let start = self.base + self.pos;
        Ok((self.take(field, n)?, start))
    }

    fn string(&mut self, field: &'static str) -> Result<&'a str, DecodeError> {
        let (b, offset) = self.bytes(field)?;
        std::str::from_utf8(b).map_err(|_| DecodeError::InvalidUtf8 { field, offset })
    }
}

fn decode_message(buf: &[u8], base: usize) -> Result<(Message, usize), DecodeError> {
    let (r, used) = decode_message_ref(buf, base)?;
    Ok((r.to_owned_message(), used))
}

fn decode_message_ref(buf: &[u8], base: usize) -> Result<(MessageRef<'_>, usize), DecodeError> {
    let mut head = Reader { buf, pos: 0, base };
    let declared = head.i32("length")?;
    let len = usize::try_from(declared)
        .ok()
        .filter(|&l| (MIN_MESSAGE_LEN..=buf.len()).contains(&l))
        .ok_or(DecodeError::BadMessageLength {
            offset: base,
            declared,
            min: MIN_MESSAGE_LEN,
            available: buf.len(),
        })?;
    // Fields are read within the declared length only.
    let mut r = Reader {
        buf: &buf[..len],
        pos: 4,
        base,
    };
    let id = r.i32("id")?;
    let kind_at = base + r.pos;
    let kind_b = r.u8("msg_type")?;
    let kind = MsgType::from_byte(kind_b).ok_or(DecodeError::UnknownMsgType {
        offset: kind_at,
        byte: kind_b,
    })?;
    let dt_at = base + r.pos;
    let dt_b = r.u8("data_type")?;
    let data_type = DataType::from_byte(dt_b).ok_or(DecodeError::UnknownDataType {
        offset: dt_at,
        byte: dt_b,
    })?;
    let source = r.string("src")?;
    let source_aux = r.string("src_aux")?;
    let community = r.string("community")?;
    let key = r.string("key")?;
    let time = r.f64("time")?;
    let dval = r.f64("dval")?;
    let dval2 = r.f64("dval2")?;
    let (sval, sval_at) = r.bytes("sval")?;
    if data_type == DataType::String && std::str::from_utf8(sval).is_err() {
        return Err(DecodeError::InvalidUtf8 {
            field: "sval",
            offset: sval_at,
        });
    }
    let msg = MessageRef {
        id,
        kind,
        data_type,
        source,
        source_aux,
        community,
        key,
        time,
        dval,
        dval2,
        sval,
    };
    Ok((msg, len))
}

/// A wildcard subscription request, the `sval` of `*` and `/` messages:
/// `AppPattern=<glob>,VarPattern=<glob>,Interval=<seconds>`.
#[derive(Debug, Clone, PartialEq)]
pub struct WildcardSpec {
    /// Glob matched against the writer's name.
    pub app_pattern: String,
    /// Glob matched against the variable name.
    pub var_pattern: String,
    /// Minimum interval between notifications, seconds (0 = every write).
    pub interval: f64,
}

impl WildcardSpec {
    /// Format as the `sval` of a wildcard (un)register message.
    pub fn to_sval(&self) -> String {
        format!(
            "AppPattern={},VarPattern={},Interval={}",
            self.app_pattern, self.var_pattern, self.interval
        )
    }

    /// Parse an `sval`. Keys are case-insensitive and may come in any order;
    /// pairs are separated by commas (as libMOOS writes them) or, leniently,
    /// whitespace (as some third-party clients do); a missing pattern is empty
    /// (matches only the empty string, as in the MOOSDB), a missing or
    /// unparsable interval is 0.
    pub fn parse(sval: &str) -> WildcardSpec {
        let mut spec = WildcardSpec {
            app_pattern: String::new(),
            var_pattern: String::new(),
            interval: 0.0,
        };
        for part in sval.split(|c: char| c == ',' || c.is_whitespace()) {
            let Some((k, v)) = part.split_once('=') else {
                continue;
            };
            let k = k.trim();
            let v = v.trim();
            if k.eq_ignore_ascii_case("AppPattern") {
                spec.app_pattern = v.to_owned();
            } else if k.eq_ignore_ascii_case("VarPattern") {
                spec.var_pattern = v.to_owned();
            } else if k.eq_ignore_ascii_case("Interval") {
                spec.interval = v.parse().unwrap_or(0.0);
            }
        }
        spec
    }

    /// Whether a write of `key` by `source` matches both patterns.
    pub fn matches(&self, source: &str, key: &str) -> bool {
        glob_match(&self.app_pattern, source) && glob_match(&self.var_pattern, key)
    }
}

/// Glob match with `*` (any run, possibly empty) and `?` (any one character),
/// case-sensitive, over whole strings. Iterative with single backtracking, so
/// linear-ish and without recursion on any input.
pub fn glob_match(pattern: &str, text: &str) -> bool {
    let p: Vec<char> = pattern.chars().collect();
    let t: Vec<char> = text.chars().collect();
    let (mut pi, mut ti) = (0usize, 0usize);
    let mut star: Option<(usize, usize)> = None;
    while ti < t.len() {
        if pi < p.len() && (p[pi] == '?' || (p[pi] != '*' && p[pi] == t[ti])) {
            pi += 1;
            ti += 1;
        } else if pi < p.len() && p[pi] == '*' {
            star = Some((pi, ti));
            pi += 1;
        } else if let Some((sp, st)) = star {
            pi = sp + 1;
            ti = st + 1;
            star = Some((sp, st + 1));
        } else {
            return false;
        }
    }
    p[pi..].iter().all(|&c| c == '*')
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;
    use proptest::prelude::*;

    #[test]
    fn min_len_is_54() {
        let m = Message::new(MsgType::Null, "");
        assert_eq!(m.encoded_len(), 54);
        let mut v = Vec::new();
        m.encode(&mut v);
        assert_eq!(v.len(), 54);
    }

    /// Golden bytes of a `N` double message built by hand from the table of §12.2.
    #[test]
    fn golden_notify_double() {
        let mut m = Message::notify_double("X", 1.5, 2.0);
        m.id = 7;
        m.source = "ab".into();
        let mut v = Vec::new();
        m.encode(&mut v);
        let mut want = Vec::new();
        want.extend_from_slice(&57i32.to_le_bytes()); // 54 + "ab" + "X"
        want.extend_from_slice(&7i32.to_le_bytes());
        want.push(b'N');
        want.push(b'D');
        want.extend_from_slice(&2i32.to_le_bytes());
        want.extend_from_slice(b"ab");
        want.extend_from_slice(&0i32.to_le_bytes()); // src_aux
        want.extend_from_slice(&0i32.to_le_bytes()); // community
        want.extend_from_slice(&1i32.to_le_bytes());
        want.extend_from_slice(b"X");
        want.extend_from_slice(&2.0f64.to_le_bytes());
        want.extend_from_slice(&1.5f64.to_le_bytes());
        want.extend_from_slice(&(-1.0f64).to_le_bytes());
        want.extend_from_slice(&0i32.to_le_bytes()); // sval
        assert_eq!(v, want);
        let (back, used) = Message::decode(&v, 0).unwrap();
        assert_eq!(used, 57);
        assert_eq!(back, m);
    }

    #[test]
    fn rejects_negative_string() {
        let m = Message::notify_string("K", "v", 0.0);
        let mut v = Vec::new();
        m.encode(&mut v);
        // src length field at offset 10
        v[10..14].copy_from_slice(&(-5i32).to_le_bytes());
        assert_eq!(
            Message::decode(&v, 100).unwrap_err(),
            DecodeError::NegativeStringLength {
                field: "src",
                offset: 110,
                len: -5
            }
        );
    }

    #[test]
    fn rejects_bad_types_and_utf8() {
        let m = Message::notify_string("K", "v", 0.0);
        let mut v = Vec::new();
        m.encode(&mut v);
        let mut a = v.clone();
        a[8] = b'Z';
        assert_eq!(
            Message::decode(&a, 0).unwrap_err(),
            DecodeError::UnknownMsgType {
                offset: 8,
                byte: b'Z'
            }
        );
        let mut b = v.clone();
        b[9] = b'x';
        assert!(matches!(
            Message::decode(&b, 0),
            Err(DecodeError::UnknownDataType { offset: 9, .. })
        ));
        let mut c = v.clone();
        let n = c.len();
        c[n - 1] = 0xff;
        assert!(matches!(
            Message::decode(&c, 0),
            Err(DecodeError::InvalidUtf8 { field: "sval", .. })
        ));
        // the same bytes are fine as binary
        c[9] = b'B';
        assert!(Message::decode(&c, 0).is_ok());
    }

    #[test]
    fn rejects_length_mismatch() {
        let m = Message::notify_string("KEY", "value", 0.0);
        let mut v = Vec::new();
        m.encode(&mut v);
        let short = (v.len() - 2) as i32;
        v[0..4].copy_from_slice(&short.to_le_bytes());
        assert!(matches!(
            Message::decode(&v, 0),
            Err(DecodeError::Truncated { field: "sval", .. })
        ));
        v[0..4].copy_from_slice(&10i32.to_le_bytes());
        assert!(matches!(
            Message::decode(&v, 0),
            Err(DecodeError::BadMessageLength { declared: 10, .. })
        ));
    }

    #[test]
    fn wildcard_spec_parse_and_match() {
        let s = WildcardSpec::parse("AppPattern=p*,VarPattern=NAV_?,Interval=0.5");
        assert_eq!(s.app_pattern, "p*");
        assert_eq!(s.var_pattern, "NAV_?");
        assert_eq!(s.interval, 0.5);
        assert!(s.matches("pHelm", "NAV_X"));
        assert!(!s.matches("uSim", "NAV_X"));
        assert!(!s.matches("pHelm", "NAV_XY"));
        assert_eq!(WildcardSpec::parse(&s.to_sval()), s);
        let spaced = WildcardSpec::parse("AppPattern=* VarPattern=DB_* Interval=0.5");
        assert_eq!(spaced.var_pattern, "DB_*");
        assert_eq!(spaced.interval, 0.5);
        let e = WildcardSpec::parse("varpattern=*");
        assert!(e.matches("", "A"));
        assert!(!e.matches("x", "A"));
    }

    #[test]
    fn glob_cases() {
        assert!(glob_match("*", ""));
        assert!(glob_match("*", "abc"));
        assert!(glob_match("a*c", "abbbc"));
        assert!(glob_match("a*b*c", "aXbYc"));
        assert!(!glob_match("a*b*c", "aXbY"));
        assert!(glob_match("??", "ab"));
        assert!(!glob_match("??", "abc"));
        assert!(glob_match("*_X", "NAV_X"));
        assert!(!glob_match("", "a"));
    }

    pub(crate) fn arb_message() -> impl Strategy<Value = Message> {
        (
            any::<i32>(),
            prop::sample::select(MsgType::ALL.to_vec()),
            prop::sample::select(vec![
                DataType::Double,
                DataType::String,
                DataType::Binary,
                DataType::NotSet,
            ]),
            ".{0,8}",
            ".{0,8}",
            ".{0,8}",
            ".{0,12}",
            any::<(f64, f64, f64)>().prop_filter("no NaN", |(a, b, c)| {
                !a.is_nan() && !b.is_nan() && !c.is_nan()
            }),
            prop::collection::vec(any::<u8>(), 0..32),
            ".{0,16}",
        )
            .prop_map(
                |(id, kind, data_type, source, source_aux, community, key, d, bin, text)| {
                    let sval = if data_type == DataType::String {
                        Bytes::from(text.into_bytes())
                    } else {
                        Bytes::from(bin)
                    };
                    Message {
                        id,
                        kind,
                        data_type,
                        source,
                        source_aux,
                        community,
                        key,
                        time: d.0,
                        dval: d.1,
                        dval2: d.2,
                        sval,
                    }
                },
            )
    }

    proptest! {
        #[test]
        fn roundtrip(m in arb_message()) {
            let mut v = Vec::new();
            m.encode(&mut v);
            prop_assert_eq!(v.len(), m.encoded_len());
            let (back, used) = Message::decode(&v, 0).unwrap();
            prop_assert_eq!(used, v.len());
            prop_assert_eq!(back, m);
        }

        #[test]
        fn never_panics(bytes in prop::collection::vec(any::<u8>(), 0..200)) {
            let _ = Message::decode(&bytes, 0);
        }

        #[test]
        fn never_panics_mutated(m in arb_message(), at in any::<prop::sample::Index>(), b in any::<u8>()) {
            let mut v = Vec::new();
            m.encode(&mut v);
            let i = at.index(v.len());
            v[i] = b;
            let _ = Message::decode(&v, 0);
        }

        #[test]
        fn wildcard_spec_never_panics(s in ".{0,60}") {
            let w = WildcardSpec::parse(&s);
            let _ = w.matches("a", "b");
        }

        #[test]
        fn wildcard_spec_roundtrip(app in "[A-Za-z_*?]{0,10}", var in "[A-Za-z_*?]{0,10}", iv in 0.0f64..100.0) {
            let w = WildcardSpec { app_pattern: app, var_pattern: var, interval: iv };
            prop_assert_eq!(WildcardSpec::parse(&w.to_sval()), w);
        }

        #[test]
        fn glob_never_panics(p in "[a*?]{0,12}", t in "[ab]{0,12}") {
            let _ = glob_match(&p, &t);
        }
    }
}
