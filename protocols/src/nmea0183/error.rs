//! Why a line or a sentence was rejected, or why a value cannot be encoded
//! (platforms spec §3; STYLE §2.2 and §3).
//!
//! Every variant is `Copy` and carries the context a user needs to find the
//! fault (the byte offset, the sentence and field at fault, the two checksums);
//! the rejected line itself travels beside it in
//! [`Item::Rejected`](super::Item::Rejected), so nothing here allocates.

/// Everything that can go wrong reading or writing NMEA 0183.
///
/// Reading never stops on one of these: the decoder hands it out as a rejected
/// item, counts it and goes on with the next line.
#[derive(Debug, Clone, Copy, PartialEq, Eq, thiserror::Error)]
#[non_exhaustive]
pub enum Error {
    /// No line ending within the line limit; the line is skipped up to its end.
    #[error("line longer than the {max}-byte limit (skipped to its end)")]
    Overlong {
        /// The framer's line limit in bytes (start byte included, line ending excluded).
        max: usize,
    },
    /// A new `$` or `!` arrived before the line ended: the broken line is
    /// rejected and the start byte begins the next candidate.
    #[error("line cut short after {len} bytes by a new start byte")]
    Interrupted {
        /// Bytes of the broken line (from its start byte).
        len: usize,
    },
    /// A line handed to the sentence parser does not begin with `$` or `!`.
    #[error("line does not start with '$' or '!'")]
    NoStartByte,
    /// A byte that NMEA 0183 does not allow in a sentence (not printable
    /// ASCII, or a start byte inside the sentence).
    #[error("byte 0x{byte:02X} at offset {offset} is not allowed in a sentence")]
    BadByte {
        /// Offset of the byte from the start byte.
        offset: usize,
        /// The byte.
        byte: u8,
    },
    /// The address field (the sentence key after `$`) is not 2–16 upper-case
    /// letters or digits (3 or more unless proprietary).
    #[error("bad address field (expected a talker and sentence type, or P and a key)")]
    BadAddress,
    /// The policy requires a checksum and the line has none.
    #[error("checksum missing and the checksum policy requires one")]
    MissingChecksum,
    /// A `*` that is not followed by exactly two hex digits at the end of the line.
    #[error("checksum field after '*' is not two hex digits at the end of the line")]
    MalformedChecksum,
    /// The checksum on the line differs from the XOR of the sentence bytes.
    #[error("checksum mismatch: calculated {calculated:02X}, found {found:02X}")]
    ChecksumMismatch {
        /// XOR of the bytes between the start byte and `*`.
        calculated: u8,
        /// The two hex digits after `*`.
        found: u8,
    },
    /// Wrong number of fields for a typed sentence under the strict field-count switch.
    #[error("{sentence}: {found} fields, expected {min} to {max}")]
    FieldCount {
        /// Sentence type, e.g. `"GGA"`.
        sentence: &'static str,
        /// Fields on the line.
        found: usize,
        /// Fewest fields accepted (oldest NMEA version).
        min: usize,
        /// Most fields accepted (newest NMEA version).
        max: usize,
    },
    /// A field of a typed sentence that cannot be read or is out of range.
    #[error("{sentence}: field {index} ({name}) is malformed or out of range")]
    BadField {
        /// Sentence type, e.g. `"GGA"`.
        sentence: &'static str,
        /// 1-based field number after the address (as in the field diagrams).
        index: usize,
        /// What the field holds.
        name: &'static str,
    },
    /// Text given to the encoder contains a byte NMEA fields cannot carry
    /// (anything but printable ASCII, or one of `$ ! * , \r \n`), or an
    /// address that is not well formed.
    #[error("{what}: byte at offset {offset} cannot be written in an NMEA field")]
    BadText {
        /// Which argument (`"key"`, `"data"`, ...).
        what: &'static str,
        /// Offset of the bad byte in that argument.
        offset: usize,
    },
}

impl Error {
    /// Whether this is a checksum problem (missing, malformed or mismatched),
    /// as opposed to a framing or content problem.
    pub fn is_checksum(&self) -> bool {
        matches!(
            self,
            Error::MissingChecksum | Error::MalformedChecksum | Error::ChecksumMismatch { .. }
        )
    }
}
