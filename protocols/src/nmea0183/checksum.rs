//! The NMEA 0183 checksum and the per-device policy for it (platforms spec §3, §1a).
//!
//! The checksum is the XOR of every byte between the start byte (`$` or `!`)
//! and `*`, written as two hex digits. Devices differ: GNSS receivers always
//! send it, the Clearpath Heron treats it as optional and its command parser
//! never checks it (§1a), so the policy is chosen per device.

/// How a decoder treats the `*hh` checksum.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum ChecksumPolicy {
    /// Every sentence must carry a correct checksum (the default: what GNSS
    /// receivers and compasses send, and the best guard against line noise).
    #[default]
    Require,
    /// A sentence without `*` is accepted; one with `*` must be correct.
    ValidateIfPresent,
    /// Never checked: whatever follows `*` is dropped (the Heron's own parser).
    Ignore,
}

/// XOR of `bytes` (pass the bytes between the start byte and `*`).
pub fn checksum(bytes: &[u8]) -> u8 {
    bytes.iter().fold(0, |acc, &b| acc ^ b)
}

/// Upper-case hex digits, as written after `*`.
pub(crate) const HEX_UPPER: &[u8; 16] = b"0123456789ABCDEF";

/// The value of one hex digit (either case).
pub(crate) fn hex_value(b: u8) -> Option<u8> {
    match b {
        b'0'..=b'9' => Some(b - b'0'),
        b'A'..=b'F' => Some(b - b'A' + 10),
        b'a'..=b'f' => Some(b - b'a' + 10),
        _ => None,
    }
}

/// The byte written as exactly two hex digits in `t`, or `None`.
pub(crate) fn parse_hex2(t: &[u8]) -> Option<u8> {
    match t {
        [hi, lo] => Some(hex_value(*hi)? << 4 | hex_value(*lo)?),
        _ => None,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn known_checksums() {
        // The classic GGA example: *47.
        let body = b"GPGGA,123519,4807.038,N,01131.000,E,1,08,0.9,545.4,M,46.9,M,,";
        assert_eq!(checksum(body), 0x47);
        assert_eq!(checksum(b""), 0);
    }

    #[test]
    fn hex_pairs() {
        assert_eq!(parse_hex2(b"4F"), Some(0x4F));
        assert_eq!(parse_hex2(b"4f"), Some(0x4F));
        assert_eq!(parse_hex2(b"4"), None);
        assert_eq!(parse_hex2(b"4G"), None);
        assert_eq!(parse_hex2(b"4F0"), None);
    }
}
