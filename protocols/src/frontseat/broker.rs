//! The BlueBoat "broker v2" frame (platforms spec §1d), sans-IO: one frame per UDP
//! datagram, both ways (front seat → back seat on port 9445, back seat → front seat on
//! 9444, 10 Hz each way).
//!
//! ```text
//! <BS_BROKER_RX_COUNT=D:118|BS_BROKER_TX_COUNT=D:120|DESIRED_THRUST_L=D:42.5|NOTE=S:a%20b>\n
//!  ^ fields sorted by key, separated by '|'                                          ^ '>' LF
//!  KEY=D:<double, 16 significant digits (C's %.16g)>
//!  KEY=S:<string, every byte outside [A-Za-z0-9_.:-] written as %HH>
//! ```
//! [`Frame`] keeps its fields in a sorted map, so encoding always writes them in key
//! order. Decoding is tolerant where it can be (fields in any order, a missing line feed,
//! a CRLF, raw bytes other than `|` in strings) and an error names the field at fault
//! where it cannot. Sixteen significant digits do not keep every `f64` exactly: a value
//! reads back within one unit in the 16th digit, and re-encoding what was read gives the
//! same text.

use std::collections::BTreeMap;

/// Why a datagram is not a frame.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[non_exhaustive]
pub enum Error {
    /// It does not start with `<`.
    #[error("frame does not start with '<'")]
    NoStart,
    /// It does not end with `>` (before an optional line feed).
    #[error("frame does not end with '>'")]
    NoEnd,
    /// A field is not `KEY=T:VALUE`.
    #[error("field {index} is not KEY=D:number or KEY=S:text")]
    BadField {
        /// 1-based field number.
        index: usize,
    },
    /// A key is empty or holds a byte outside `[A-Za-z0-9_.-]`.
    #[error("field {index}: bad key")]
    BadKey {
        /// 1-based field number.
        index: usize,
    },
    /// A `D:` value that is not a number.
    #[error("{key}: not a number")]
    BadNumber {
        /// The key.
        key: String,
    },
    /// A `%` not followed by two hex digits, or a string that is not UTF-8.
    #[error("{key}: bad percent-encoding")]
    BadText {
        /// The key.
        key: String,
    },
    /// A key given twice.
    #[error("{key}: given twice")]
    Duplicate {
        /// The key.
        key: String,
    },
}

/// A field's value.
#[derive(Debug, Clone, PartialEq)]
pub enum Value {
    /// `D:` a number.
    Double(f64),
    /// `S:` a string.
    Text(String),
}

/// One frame: keys to values, in key order.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Frame {
    fields: BTreeMap<String, Value>,
}

/// Whether `k` is a usable key.
pub fn is_key(k: &str) -> bool {
    !k.is_empty()
        && k.bytes()
            .all(|b| b.is_ascii_alphanumeric() || matches!(b, b'_' | b'.' | b'-'))
}

fn unreserved(b: u8) -> bool {
    b.is_ascii_alphanumeric() || matches!(b, b'_' | b'.' | b':' | b'-')
}

/// C's `%.16g`: 16 significant digits, trailing zeros cut, exponent form below 1e-4 and
/// from 1e16.
pub fn format_g16(v: f64) -> String {
    if v.is_nan() {
        return "nan".into();
    }
    if v.is_infinite() {
        return if v > 0.0 { "inf".into() } else { "-inf".into() };
    }
    if v == 0.0 {
        return if v.is_sign_negative() { "-0" } else { "0" }.into();
    }
    let e = format!("{v:.15e}");
    let (mant, exp) = e.split_once('e').unwrap_or((&e, "0"));
    let x: i32 = exp.parse().unwrap_or(0);
    if !(-4..16).contains(&x) {
        let mut m = mant.to_string();
        if m.contains('.') {
            while m.ends_with('0') {
                m.pop();
            }
            if m.ends_with('.') {
                m.pop();
            }
        }
        return format!("{m}e{}{:02}", if x < 0 { '-' } else { '+' }, x.abs());
    }
    let decimals = (15 - x) as usize;
    let mut s = format!("{v:.decimals$}");
    if s.contains('.') {
        while s.ends_with('0') {
            s.pop();
        }
        if s.ends_with('.') {
            s.pop();
        }
    }
    s
}

fn hex(b: u8) -> Option<u8> {
    (b as char).to_digit(16).map(|d| d as u8)
}

impl Frame {
    /// An empty frame.
    pub fn new() -> Frame {
        Frame::default()
    }

    /// Set a number; `false` (and nothing set) if the key is not usable.
    pub fn set_f64(&mut self, key: &str, v: f64) -> bool {
        self.set(key, Value::Double(v))
    }

    /// Set a string; `false` (and nothing set) if the key is not usable.
    pub fn set_str(&mut self, key: &str, v: &str) -> bool {
        self.set(key, Value::Text(v.to_string()))
    }

    /// Set a value; `false` (and nothing set) if the key is not usable.
    pub fn set(&mut self, key: &str, v: Value) -> bool {
        if !is_key(key) {
            return false;
        }
        self.fields.insert(key.to_string(), v);
        true
    }

    /// A value.
    pub fn get(&self, key: &str) -> Option<&Value> {
        self.fields.get(key)
    }

    /// A number (`D:`), or a string (`S:`) that reads as one.
    pub fn get_f64(&self, key: &str) -> Option<f64> {
        match self.fields.get(key)? {
            Value::Double(d) => Some(*d),
            Value::Text(s) => s.trim().parse().ok(),
        }
    }

    /// A string (`S:`), or a number written as `%.16g`.
    pub fn get_str(&self, key: &str) -> Option<String> {
        match self.fields.get(key)? {
            Value::Text(s) => Some(s.clone()),
            Value::Double(d) => Some(format_g16(*d)),
        }
    }

    /// The fields, in key order.
    pub fn iter(&self) -> impl Iterator<Item = (&str, &Value)> {
        self.fields.iter().map(|(k, v)| (k.as_str(), v))
    }

    /// Number of fields.
    pub fn len(&self) -> usize {
        self.fields.len()
    }

    /// Whether there are none.
    pub fn is_empty(&self) -> bool {
        self.fields.is_empty()
    }

    /// Append the frame and its line feed.
    pub fn encode(&self, out: &mut Vec<u8>) {
        out.push(b'<');
        for (i, (k, v)) in self.fields.iter().enumerate() {
            if i > 0 {
                out.push(b'|');
            }
            out.extend_from_slice(k.as_bytes());
            match v {
                Value::Double(d) => {
                    out.extend_from_slice(b"=D:");
                    out.extend_from_slice(format_g16(*d).as_bytes());
                }
                Value::Text(s) => {
                    out.extend_from_slice(b"=S:");
                    for &b in s.as_bytes() {
                        if unreserved(b) {
                            out.push(b);
                        } else {
                            const H: &[u8; 16] = b"0123456789ABCDEF";
                            out.extend_from_slice(&[
                                b'%',
                                H[usize::from(b >> 4)],
                                H[usize::from(b & 15)],
                            ]);
                        }
                    }
                }
            }
        }
        out.extend_from_slice(b">\n");
    }

    /// The frame as bytes.
    pub fn to_bytes(&self) -> Vec<u8> {
        let mut v = Vec::new();
        self.encode(&mut v);
        v
    }

    /// Decode one datagram.
    pub fn decode(datagram: &[u8]) -> Result<Frame, Error> {
        let mut d = datagram;
        for end in [&b"\r\n"[..], b"\n"] {
            if let Some(s) = d.strip_suffix(end) {
                d = s;
                break;
            }
        }
        let d = d.strip_prefix(b"<").ok_or(Error::NoStart)?;
        let d = d.strip_suffix(b">").ok_or(Error::NoEnd)?;
        let mut frame = Frame::new();
        if d.is_empty() {
            return Ok(frame);
        }
        for (i, field) in d.split(|&b| b == b'|').enumerate() {
            let index = i + 1;
            let eq = field
                .iter()
                .position(|&b| b == b'=')
                .ok_or(Error::BadField { index })?;
            let key = std::str::from_utf8(&field[..eq]).map_err(|_| Error::BadKey { index })?;
            if !is_key(key) {
                return Err(Error::BadKey { index });
            }
            let rest = &field[eq + 1..];
            let value = match rest {
                [b'D', b':', num @ ..] => {
                    let t = std::str::from_utf8(num).ok().map(str::trim);
                    let v = t
                        .filter(|t| !t.is_empty())
                        .and_then(|t| t.parse::<f64>().ok())
                        .ok_or_else(|| Error::BadNumber { key: key.into() })?;
                    Value::Double(v)
                }
                [b'S', b':', text @ ..] => {
                    Value::Text(unescape(text).ok_or_else(|| Error::BadText { key: key.into() })?)
                }
                _ => return Err(Error::BadField { index }),
            };
            if frame.fields.insert(key.to_string(), value).is_some() {
                return Err(Error::Duplicate { key: key.into() });
            }
        }
        Ok(frame)
    }
}

fn unescape(t: &[u8]) -> Option<String> {
    let mut out = Vec::with_capacity(t.len());
    let mut i = 0;
    while i < t.len() {
        if t[i] == b'%' {
            let h = hex(*t.get(i + 1)?)?;
            let l = hex(*t.get(i + 2)?)?;
            out.push(h << 4 | l);
            i += 3;
        } else {
            out.push(t[i]);
            i += 1;
        }
    }
    String::from_utf8(out).ok()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn g16_matches_c() {
        // Values checked against printf("%.16g") by hand.
        for (v, s) in [
            (0.1, "0.1"),
            (42.358456, "42.358456"),
            (-71.08758900000001, "-71.08758900000001"),
            (1.0 / 3.0, "0.3333333333333333"),
            (100.0, "100"),
            (1e16, "1e+16"),
            (1.5e-5, "1.5e-05"),
            (0.0001, "0.0001"),
            (123456789012345678.0, "1.234567890123457e+17"),
            (9_999_999_999_999_998.0, "9999999999999998"),
            (-0.0, "-0"),
        ] {
            assert_eq!(format_g16(v), s, "{v:e}");
        }
    }
}
