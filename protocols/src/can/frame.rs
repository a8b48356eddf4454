//! The classic CAN frame shared by every CAN codec here (DroneCAN, VESC, SLCAN)
//! and, later, by the CAN links in `backseat-drivers` (spec §2, STYLE §5.4).
//!
//! ```text
//!  field   width        notes
//!  id      11 or 29 bit  standard (CAN 2.0A) or extended (CAN 2.0B) identifier
//!  rtr     1 bit         remote transmission request: a frame that asks for data
//!  dlc     0..=8         data length code; for a remote frame, the length asked for
//!  data    dlc bytes     empty in a remote frame
//! ```
//!
//! The id newtypes follow embedded-can's `StandardId::new` / `ExtendedId::new`:
//! constructors return `None` for a value that does not fit, so a [`CanFrame`]
//! always holds a valid id, at most 8 data bytes, and a DLC that matches them.
//! Everything here is `Copy` and allocation-free. We define our own types rather
//! than depend on `embedded-can` because it offers only a `Frame` trait and no
//! concrete frame; its id types map one to one onto ours (`as_raw`), so a
//! conversion in the drivers is one line.
//!
//! CAN FD (up to 64 bytes) is out of scope: DroneCAN v0, VESC and SLCAN
//! adapters of the CANable kind all use classic CAN.

use core::fmt;

/// An 11-bit standard identifier (`0..=0x7FF`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub struct StandardId(u16);

impl StandardId {
    /// The largest standard id.
    pub const MAX: StandardId = StandardId(0x7FF);

    /// The id `raw`, or `None` if it does not fit in 11 bits.
    pub const fn new(raw: u16) -> Option<StandardId> {
        if raw <= Self::MAX.0 {
            Some(StandardId(raw))
        } else {
            None
        }
    }

    /// The numeric value.
    pub const fn as_raw(self) -> u16 {
        self.0
    }
}

/// A 29-bit extended identifier (`0..=0x1FFF_FFFF`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub struct ExtendedId(u32);

impl ExtendedId {
    /// The largest extended id.
    pub const MAX: ExtendedId = ExtendedId(0x1FFF_FFFF);

    /// The id `raw`, or `None` if it does not fit in 29 bits.
    pub const fn new(raw: u32) -> Option<ExtendedId> {
        if raw <= Self::MAX.0 {
            Some(ExtendedId(raw))
        } else {
            None
        }
    }

    /// The id made of the low 29 bits of `raw` (the top three are dropped).
    pub const fn masked(raw: u32) -> ExtendedId {
        ExtendedId(raw & Self::MAX.0)
    }

    /// The numeric value.
    pub const fn as_raw(self) -> u32 {
        self.0
    }
}

/// A standard or an extended identifier.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Id {
    /// 11-bit (CAN 2.0A).
    Standard(StandardId),
    /// 29-bit (CAN 2.0B).
    Extended(ExtendedId),
}

impl Id {
    /// The numeric value, whichever the width.
    pub const fn as_raw(self) -> u32 {
        match self {
            Id::Standard(s) => s.0 as u32,
            Id::Extended(e) => e.0,
        }
    }

    /// Whether this is a 29-bit id.
    pub const fn is_extended(self) -> bool {
        matches!(self, Id::Extended(_))
    }
}

impl From<StandardId> for Id {
    fn from(id: StandardId) -> Id {
        Id::Standard(id)
    }
}

impl From<ExtendedId> for Id {
    fn from(id: ExtendedId) -> Id {
        Id::Extended(id)
    }
}

impl fmt::Display for Id {
    /// `123` (3 hex digits) for a standard id, `1404060A` (8) for an
    /// extended one, as candump and SLCAN print them.
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Id::Standard(s) => write!(f, "{:03X}", s.0),
            Id::Extended(e) => write!(f, "{:08X}", e.0),
        }
    }
}

/// A classic-CAN data length code, `0..=8`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub struct Dlc(u8);

impl Dlc {
    /// The largest classic-CAN length.
    pub const MAX: Dlc = Dlc(8);

    /// The length `n`, or `None` above 8. (Classic CAN controllers read the
    /// codes 9–15 as 8; we reject them so that a frame's DLC is its length.)
    pub const fn new(n: u8) -> Option<Dlc> {
        if n <= 8 {
            Some(Dlc(n))
        } else {
            None
        }
    }

    /// The length in bytes.
    pub const fn get(self) -> u8 {
        self.0
    }
}

/// One classic CAN frame: id, data (≤ 8 bytes) or a remote request.
#[derive(Clone, Copy, PartialEq, Eq, Hash)]
pub struct CanFrame {
    id: Id,
    remote: bool,
    dlc: u8,
    data: [u8; 8],
}

impl CanFrame {
    /// A data frame, or `None` if `data` is longer than 8 bytes.
    pub fn new(id: impl Into<Id>, data: &[u8]) -> Option<CanFrame> {
        let dlc = Dlc::new(u8::try_from(data.len()).ok()?)?;
        let mut buf = [0u8; 8];
        buf[..data.len()].copy_from_slice(data);
        Some(CanFrame {
            id: id.into(),
            remote: false,
            dlc: dlc.get(),
            data: buf,
        })
    }

    /// A remote frame asking for `dlc` bytes.
    pub fn remote(id: impl Into<Id>, dlc: Dlc) -> CanFrame {
        CanFrame {
            id: id.into(),
            remote: true,
            dlc: dlc.get(),
            data: [0; 8],
        }
    }

    /// The identifier.
    pub const fn id(&self) -> Id {
        self.id
    }

    /// Whether this is a remote (RTR) frame.
    pub const fn is_remote(&self) -> bool {
        self.remote
    }

    /// Whether the id is 29-bit.
    pub const fn is_extended(&self) -> bool {
        self.id.is_extended()
    }

    /// The data length code (for a remote frame, the length requested).
    pub const fn dlc(&self) -> Dlc {
        Dlc(self.dlc)
    }

    /// The data bytes; empty for a remote frame.
    pub fn data(&self) -> &[u8] {
        if self.remote {
            &[]
        } else {
            // dlc <= 8 by construction (every constructor goes through Dlc).
            &self.data[..usize::from(self.dlc)]
        }
    }
}

impl fmt::Debug for CanFrame {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "CanFrame({self})")
    }
}

impl fmt::Display for CanFrame {
    /// candump style: `1404060A#0000010203` or `123#R2` for a remote frame.
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}#", self.id)?;
        if self.remote {
            return write!(f, "R{}", self.dlc);
        }
        for b in self.data() {
            write!(f, "{b:02X}")?;
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn id_ranges() {
        assert_eq!(StandardId::new(0x7FF).map(StandardId::as_raw), Some(0x7FF));
        assert_eq!(StandardId::new(0x800), None);
        assert_eq!(
            ExtendedId::new(0x1FFF_FFFF).map(ExtendedId::as_raw),
            Some(0x1FFF_FFFF)
        );
        assert_eq!(ExtendedId::new(0x2000_0000), None);
        assert_eq!(ExtendedId::masked(0xFFFF_FFFF), ExtendedId::MAX);
    }

    #[test]
    fn dlc_range() {
        assert!(Dlc::new(8).is_some());
        assert!(Dlc::new(9).is_none());
    }

    #[test]
    fn data_frame() {
        let id = ExtendedId::new(0x1404060A).unwrap();
        let f = CanFrame::new(id, &[1, 2, 3]).unwrap();
        assert_eq!(f.data(), &[1, 2, 3]);
        assert_eq!(f.dlc().get(), 3);
        assert!(f.is_extended());
        assert!(!f.is_remote());
        assert_eq!(f.to_string(), "1404060A#010203");
        assert!(CanFrame::new(id, &[0; 9]).is_none());
        assert!(CanFrame::new(id, &[0; 8]).is_some());
    }

    #[test]
    fn remote_frame() {
        let id = StandardId::new(0x123).unwrap();
        let f = CanFrame::remote(id, Dlc::new(2).unwrap());
        assert!(f.is_remote());
        assert_eq!(f.data(), &[] as &[u8]);
        assert_eq!(f.dlc().get(), 2);
        assert_eq!(f.to_string(), "123#R2");
    }

    #[test]
    fn equality_ignores_nothing_hidden() {
        // Two frames built from the same bytes are equal; the unused tail of
        // the data array is always zero, so it cannot make them differ.
        let id = StandardId::new(1).unwrap();
        assert_eq!(CanFrame::new(id, &[5]), CanFrame::new(id, &[5]));
        assert_ne!(CanFrame::new(id, &[5]), CanFrame::new(id, &[5, 0]));
    }
}
