//! The DroneCAN tail byte and transfer ids (spec §2.1 "Tail byte").
//!
//! ```text
//!  bit  7                  6                5        4 .. 0
//!       start of transfer  end of transfer  toggle   transfer id (mod 32)
//! ```
//!
//! The tail is the last data byte of every frame. The toggle is 0 in the first
//! frame of a transfer and alternates after that (DroneCAN v0; Cyphal v1 starts
//! at 1). The transfer id counts mod 32 per session, a session being one data
//! type from one source (and, for services, to one destination).

/// A 5-bit transfer id.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, Default)]
pub struct TransferId(u8);

impl TransferId {
    /// Transfer id 0, where a sender starts.
    pub const ZERO: TransferId = TransferId(0);

    /// `n`, or `None` above 31.
    pub const fn new(n: u8) -> Option<TransferId> {
        if n < 32 {
            Some(TransferId(n))
        } else {
            None
        }
    }

    /// The low 5 bits of `n`.
    pub const fn wrapping(n: u8) -> TransferId {
        TransferId(n & 0x1F)
    }

    /// The numeric value.
    pub const fn get(self) -> u8 {
        self.0
    }

    /// The next id (31 wraps to 0).
    #[must_use]
    pub const fn next(self) -> TransferId {
        TransferId((self.0 + 1) & 0x1F)
    }

    /// How many steps forward from `self` to `to`, mod 32 (0..=31).
    pub const fn forward_distance(self, to: TransferId) -> u8 {
        to.0.wrapping_sub(self.0) & 0x1F
    }
}

/// A decoded tail byte.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub struct TailByte {
    /// First frame of the transfer.
    pub start: bool,
    /// Last frame of the transfer.
    pub end: bool,
    /// Toggle bit: 0 in the first frame, alternating after it.
    pub toggle: bool,
    /// The transfer id.
    pub transfer_id: TransferId,
}

impl TailByte {
    /// The tail of a single-frame transfer.
    pub const fn single(transfer_id: TransferId) -> TailByte {
        TailByte {
            start: true,
            end: true,
            toggle: false,
            transfer_id,
        }
    }

    /// Decode a tail byte (every byte is one).
    pub const fn from_byte(b: u8) -> TailByte {
        TailByte {
            start: b & 0x80 != 0,
            end: b & 0x40 != 0,
            toggle: b & 0x20 != 0,
            transfer_id: TransferId(b & 0x1F),
        }
    }

    /// The byte on the wire.
    pub const fn to_byte(self) -> u8 {
        ((self.start as u8) << 7)
            | ((self.end as u8) << 6)
            | ((self.toggle as u8) << 5)
            | self.transfer_id.0
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn spec_tails() {
        // The three frames of the spec's esc.Status vector (tid 0).
        assert_eq!(
            TailByte::from_byte(0x80),
            TailByte {
                start: true,
                end: false,
                toggle: false,
                transfer_id: TransferId::ZERO
            }
        );
        assert_eq!(
            TailByte::from_byte(0x20),
            TailByte {
                start: false,
                end: false,
                toggle: true,
                transfer_id: TransferId::ZERO
            }
        );
        assert_eq!(
            TailByte::from_byte(0x40),
            TailByte {
                start: false,
                end: true,
                toggle: false,
                transfer_id: TransferId::ZERO
            }
        );
        // Single-frame RawCommand, tid 0.
        assert_eq!(TailByte::single(TransferId::ZERO).to_byte(), 0xC0);
    }

    #[test]
    fn every_byte_round_trips() {
        for b in 0..=255u8 {
            assert_eq!(TailByte::from_byte(b).to_byte(), b);
        }
    }

    #[test]
    fn transfer_id_arithmetic() {
        let t31 = TransferId::new(31).unwrap();
        assert_eq!(t31.next(), TransferId::ZERO);
        assert_eq!(TransferId::new(32), None);
        assert_eq!(TransferId::wrapping(33).get(), 1);
        assert_eq!(t31.forward_distance(TransferId::ZERO), 1);
        assert_eq!(TransferId::ZERO.forward_distance(t31), 31);
        assert_eq!(t31.forward_distance(t31), 0);
    }
}
