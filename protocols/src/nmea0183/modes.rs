//! The one-letter status and mode fields shared by several sentences
//! (platforms spec §3), and GGA's fix quality digit.
//!
//! The validity rules follow the `nmea` crate's fix-state logic
//! (`FixType::is_valid`, `Nmea::parse_for_fix`): a GGA quality of 0 or 6–8,
//! an RMC status `V`, or a GNS mode string whose letters are all invalid is
//! not a navigation fix. `protocols/tests/nmea0183_oracle.rs` checks that our
//! classification agrees with that crate.

/// Declares a one-character enum with its wire letter.
macro_rules! letter_enum {
    ($(#[$m:meta])* $name:ident { $($(#[$vm:meta])* $var:ident = $ch:literal),+ $(,)? }) => {
        $(#[$m])*
        #[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
        pub enum $name {
            $($(#[$vm])* $var),+
        }

        impl $name {
            /// Every value, in declaration order.
            pub const ALL: &'static [$name] = &[$($name::$var),+];

            /// The value written as `b`.
            pub fn from_byte(b: u8) -> Option<$name> {
                match b {
                    $($ch => Some($name::$var),)+
                    _ => None,
                }
            }

            /// The letter on the wire.
            pub fn as_byte(self) -> u8 {
                match self {
                    $($name::$var => $ch),+
                }
            }
        }
    };
}

letter_enum! {
    /// Data status (RMC field 2, ROT field 2).
    Status {
        /// `A`: data valid.
        Valid = b'A',
        /// `V`: data not valid (navigation receiver warning).
        Invalid = b'V',
    }
}

letter_enum! {
    /// Positioning mode (the FAA mode of RMC/VTG, NMEA 2.3+, and each letter of
    /// the GNS mode string).
    FaaMode {
        /// `A`: autonomous.
        Autonomous = b'A',
        /// `D`: differential.
        Differential = b'D',
        /// `E`: estimated (dead reckoning).
        Estimated = b'E',
        /// `F`: RTK float.
        FloatRtk = b'F',
        /// `M`: manual input.
        Manual = b'M',
        /// `N`: no fix.
        NoFix = b'N',
        /// `P`: precise (no degradation).
        Precise = b'P',
        /// `R`: RTK fixed.
        FixedRtk = b'R',
        /// `S`: simulator.
        Simulator = b'S',
    }
}

impl FaaMode {
    /// Whether this mode is a real navigation fix (as the `nmea` crate's
    /// `FixType::is_valid`: estimated, manual, simulated and none are not).
    pub fn is_valid(self) -> bool {
        matches!(
            self,
            FaaMode::Autonomous
                | FaaMode::Differential
                | FaaMode::FloatRtk
                | FaaMode::Precise
                | FaaMode::FixedRtk
        )
    }
}

letter_enum! {
    /// Navigational status (RMC field 13, GNS field 13; NMEA 4.1+).
    NavStatus {
        /// `S`: safe.
        Safe = b'S',
        /// `C`: caution.
        Caution = b'C',
        /// `U`: unsafe.
        Unsafe = b'U',
        /// `V`: not valid.
        NotValid = b'V',
    }
}

letter_enum! {
    /// GSA selection mode.
    SelectionMode {
        /// `M`: manual, forced 2D or 3D.
        Manual = b'M',
        /// `A`: automatic 2D/3D.
        Automatic = b'A',
    }
}

letter_enum! {
    /// GSA fix type.
    GsaFix {
        /// `1`: no fix.
        NoFix = b'1',
        /// `2`: 2D fix.
        Fix2D = b'2',
        /// `3`: 3D fix.
        Fix3D = b'3',
    }
}

letter_enum! {
    /// THS mode indicator.
    ThsMode {
        /// `A`: autonomous.
        Autonomous = b'A',
        /// `E`: estimated (dead reckoning).
        Estimated = b'E',
        /// `M`: manual input.
        Manual = b'M',
        /// `S`: simulator.
        Simulator = b'S',
        /// `V`: data not valid.
        NotValid = b'V',
    }
}

letter_enum! {
    /// GGA fix quality (field 6), the same table as the `nmea` crate's `FixType`.
    GgaQuality {
        /// `0`: no fix.
        Invalid = b'0',
        /// `1`: GPS (SPS) fix.
        Gps = b'1',
        /// `2`: differential GPS.
        DGps = b'2',
        /// `3`: PPS fix.
        Pps = b'3',
        /// `4`: RTK fixed integers.
        FixedRtk = b'4',
        /// `5`: RTK float.
        FloatRtk = b'5',
        /// `6`: estimated (dead reckoning).
        Estimated = b'6',
        /// `7`: manual input.
        Manual = b'7',
        /// `8`: simulation.
        Simulation = b'8',
    }
}

impl GgaQuality {
    /// Whether this quality is a real navigation fix (1–5).
    pub fn is_valid(self) -> bool {
        matches!(
            self,
            GgaQuality::Gps
                | GgaQuality::DGps
                | GgaQuality::Pps
                | GgaQuality::FixedRtk
                | GgaQuality::FloatRtk
        )
    }

    /// The digit as a number.
    pub fn as_u8(self) -> u8 {
        self.as_byte() - b'0'
    }
}

/// Most letters a GNS mode string may hold (NMEA 4.11 has six constellations).
pub const MAX_MODES: usize = 8;

/// The GNS mode string: one [`FaaMode`] letter per constellation, in the
/// order GPS, GLONASS, Galileo, BeiDou, QZSS, NavIC (e.g. `AAN`: GPS and
/// GLONASS autonomous, Galileo no fix). Never empty.
#[derive(Clone, Copy, PartialEq, Eq, Hash)]
pub struct ModeString {
    modes: [u8; MAX_MODES],
    len: u8,
}

impl ModeString {
    /// A mode string from its letters (1 to [`MAX_MODES`] of them).
    pub fn new(modes: &[FaaMode]) -> Option<ModeString> {
        if modes.is_empty() || modes.len() > MAX_MODES {
            return None;
        }
        let mut m = [0u8; MAX_MODES];
        for (slot, mode) in m.iter_mut().zip(modes) {
            *slot = mode.as_byte();
        }
        Some(ModeString {
            modes: m,
            len: modes.len() as u8,
        })
    }

    /// Read the field's letters.
    pub fn parse(s: &[u8]) -> Option<ModeString> {
        if s.is_empty() || s.len() > MAX_MODES {
            return None;
        }
        let mut m = [0u8; MAX_MODES];
        for (slot, &b) in m.iter_mut().zip(s) {
            FaaMode::from_byte(b)?;
            *slot = b;
        }
        Some(ModeString {
            modes: m,
            len: s.len() as u8,
        })
    }

    /// The letters as written.
    pub fn as_bytes(&self) -> &[u8] {
        &self.modes[..usize::from(self.len)]
    }

    /// The letters as a string.
    pub fn as_str(&self) -> &str {
        // Only FaaMode letters are stored, all ASCII.
        std::str::from_utf8(self.as_bytes()).unwrap_or("")
    }

    /// Each constellation's mode.
    pub fn modes(&self) -> impl Iterator<Item = FaaMode> + '_ {
        self.as_bytes()
            .iter()
            .filter_map(|&b| FaaMode::from_byte(b))
    }

    /// Whether any constellation has a real fix (the `nmea` crate's rule for GNS).
    pub fn is_valid(&self) -> bool {
        self.modes().any(FaaMode::is_valid)
    }
}

impl std::fmt::Debug for ModeString {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "ModeString({})", self.as_str())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn letters_round_trip() {
        for m in FaaMode::ALL {
            assert_eq!(FaaMode::from_byte(m.as_byte()), Some(*m));
        }
        for q in GgaQuality::ALL {
            assert_eq!(GgaQuality::from_byte(q.as_byte()), Some(*q));
        }
        assert_eq!(GgaQuality::from_byte(b'9'), None);
        assert_eq!(GgaQuality::FixedRtk.as_u8(), 4);
        assert!(GgaQuality::FloatRtk.is_valid() && !GgaQuality::Estimated.is_valid());
    }

    #[test]
    fn mode_strings() {
        let aan = ModeString::parse(b"AAN").unwrap();
        assert_eq!(aan.as_str(), "AAN");
        assert!(aan.is_valid());
        assert_eq!(
            aan.modes().collect::<Vec<_>>(),
            [FaaMode::Autonomous, FaaMode::Autonomous, FaaMode::NoFix]
        );
        assert!(!ModeString::parse(b"NNN").unwrap().is_valid());
        assert!(!ModeString::parse(b"EN").unwrap().is_valid());
        assert_eq!(ModeString::parse(b""), None);
        assert_eq!(ModeString::parse(b"AAX"), None);
        assert_eq!(ModeString::parse(b"AAAAAAAAA"), None);
        assert_eq!(
            ModeString::new(&[FaaMode::Differential]).unwrap().as_str(),
            "D"
        );
        assert_eq!(format!("{aan:?}"), "ModeString(AAN)");
    }
}
