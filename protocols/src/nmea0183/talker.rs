//! Talker identifiers: the two characters before the sentence type (platforms spec §3).
//!
//! Any two upper-case letters or digits are accepted; the common ones have
//! constants. `GN` is a multi-constellation receiver, `HE` a gyro, `HC` a
//! magnetic compass, `IN` an integrated navigation system.

use std::fmt;

/// A talker identifier such as `GP` or `GN`.
#[derive(Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub struct Talker([u8; 2]);

impl Talker {
    /// GPS.
    pub const GP: Talker = Talker(*b"GP");
    /// Multi-GNSS (combined solution).
    pub const GN: Talker = Talker(*b"GN");
    /// GLONASS.
    pub const GL: Talker = Talker(*b"GL");
    /// Galileo.
    pub const GA: Talker = Talker(*b"GA");
    /// BeiDou (NMEA 4.x).
    pub const GB: Talker = Talker(*b"GB");
    /// BeiDou (older receivers).
    pub const BD: Talker = Talker(*b"BD");
    /// QZSS.
    pub const GQ: Talker = Talker(*b"GQ");
    /// NavIC (IRNSS).
    pub const GI: Talker = Talker(*b"GI");
    /// North-seeking gyro.
    pub const HE: Talker = Talker(*b"HE");
    /// Magnetic compass.
    pub const HC: Talker = Talker(*b"HC");
    /// Integrated navigation.
    pub const IN: Talker = Talker(*b"IN");
    /// Clearpath Heron vehicle (its `$CPxxx` sentences, §1a).
    pub const CP: Talker = Talker(*b"CP");

    /// A talker from two upper-case ASCII letters or digits, not starting
    /// with `P` (an address starting with `P` is proprietary).
    pub fn new(s: &str) -> Option<Talker> {
        Talker::from_bytes(s.as_bytes())
    }

    /// The same from bytes.
    pub fn from_bytes(s: &[u8]) -> Option<Talker> {
        match s {
            &[a, b] if a != b'P' && is_address_byte(a) && is_address_byte(b) => {
                Some(Talker([a, b]))
            }
            _ => None,
        }
    }

    /// Two bytes already checked by the caller (a parsed address).
    pub(crate) fn from_checked(b: [u8; 2]) -> Talker {
        debug_assert!(Talker::from_bytes(&b).is_some());
        Talker(b)
    }

    /// The two bytes.
    pub fn as_bytes(&self) -> &[u8; 2] {
        &self.0
    }

    /// The two characters.
    pub fn as_str(&self) -> &str {
        // Both bytes are ASCII (checked in `new`), so this never fails.
        std::str::from_utf8(&self.0).unwrap_or("??")
    }
}

impl fmt::Debug for Talker {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "Talker({})", self.as_str())
    }
}

impl fmt::Display for Talker {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.as_str())
    }
}

/// Whether `b` may appear in an address field (upper-case letter or digit).
pub(crate) fn is_address_byte(b: u8) -> bool {
    matches!(b, b'A'..=b'Z' | b'0'..=b'9')
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn talkers() {
        assert_eq!(Talker::new("GN"), Some(Talker::GN));
        assert_eq!(Talker::new("Q1").unwrap().as_str(), "Q1");
        assert_eq!(Talker::new("PY"), None);
        assert_eq!(Talker::new("gp"), None);
        assert_eq!(Talker::new("G"), None);
        assert_eq!(Talker::new("GPS"), None);
        assert_eq!(format!("{} {:?}", Talker::HE, Talker::HE), "HE Talker(HE)");
    }
}
