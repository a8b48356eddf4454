//! NMEA 0183, sans-IO: line framing, checksums, fields and typed sentences,
//! decode and encode (platforms spec §3; §1a for the Heron's quirks; STYLE
//! §2.1–2.2, §5.1).
//!
//! ```text
//! bytes ─▶ LineFramer ─▶ RawSentence ─▶ Sentence ─▶ Item::Sentence
//!          (framer.rs)   (raw.rs:       (sentence.rs: GGA RMC VTG HDT HDG
//!          resync on      checksum       GSA GNS ZDA THS ROT, proprietary,
//!          '$' / '!',     policy,        unknown)
//!          capped line)   address,     any problem ─▶ Item::Rejected { reason, raw }
//!                         fields)
//! ```
//! * [`Decoder`] is the whole pipeline for a device: [`Config`] chooses the
//!   [`ChecksumPolicy`] (require / validate if present / ignore), the
//!   [`FieldCount`] switch (strict / lenient; separate from the checksum, as
//!   the front seats need) and the line limit (default 256 bytes).
//! * [`LineFramer`] alone is the framing the front-seat codecs reuse;
//!   [`RawSentence`] and [`SentenceWriter`] are the layers above it.
//! * Typed sentences are plain `Copy` structs with units in their field
//!   names; [`Proprietary`] and [`Unknown`] borrow the line's key and fields.
//!   Every type encodes (checksum and CRLF included) and what it writes reads
//!   back to the same value (latitude/longitude to within 1e-6 minute).
//!
//! # What comes from the `nmea` crate, and what is ours
//!
//! `nmea` 0.8 (AeroRust) was evaluated for this module and is used as a
//! dev-dependency: the oracle test (`protocols/tests/nmea0183_oracle.rs`)
//! checks our decoding of GGA, RMC, VTG, HDT, GSA, GNS and ZDA against it,
//! and `examples/nmea-bench.rs` measures it beside this codec. It is not
//! used at run time, because on the hot path and on the devices we must
//! read it falls short (spec §3, and what the oracle test found): no framing
//! (it parses one `&str` line, without resync or a line cap); a mandatory
//! checksum (the Heron sends none, §1a); no proprietary sentences (`$PYDIR`,
//! `$CPNVG` fail, the key being forced into talker + three letters); HDG
//! recognised but without its fields; GNS mode strings of more than two
//! letters rejected (so the common "AAN"), and GNS validity judged on the
//! first two letters only; a GSA with an empty DOP field or a whole-number
//! PDOP (`…,3,1.46,2.13`) rejected; no
//! field-count switch; no encoder at all (the simulated GPS and the front
//! seats write sentences); and about a third of this codec's speed. Its
//! fix-state machine (`Nmea::parse_for_fix`) is reachable only through its
//! own string parser, so it cannot sit on top of ours; what we kept from it
//! is its validity rules: the GGA quality table and `FixType::is_valid`
//! ([`GgaQuality::is_valid`]), the RMC status, and "a GNS fix is valid if a
//! constellation's mode is" ([`ModeString::is_valid`]), checked against the
//! crate in the oracle test, plus its reading of ZDA's zone minutes
//! ([`Zda::zone_offset_min`]). Fusing fixes, course and heading over several
//! sentences belongs to the GPS driver.
//!
//! Written here instead: the framer (rust-mavlink's `FrameDecoder` shape),
//! the checksum and byte check eight bytes at a time (`swar.rs`), borrowed
//! fields with each value parsed where it stands (no copy, no allocation, no
//! separate split), exact fast number parsing, the tolerant DDMM reader (two
//! digits left of the point are minutes, whatever the width: the Heron's
//! unpadded `7105.28`), tolerant times and dates, and the encoders
//! (BENCHMARKS.md, "NMEA 0183 codec", has the speeds side by side).

mod checksum;
mod coords;
mod decoder;
mod error;
mod framer;
mod gga;
mod gns;
mod gsa;
mod hdg;
mod hdt;
mod modes;
mod number;
mod passthrough;
mod raw;
mod reader;
mod rmc;
mod rot;
mod sentence;
mod swar;
mod talker;
mod ths;
mod time;
mod vtg;
mod writer;
mod zda;

pub use checksum::{checksum, ChecksumPolicy};
pub use coords::{Axis, MINUTE_DECIMALS};
pub use decoder::{Config, Decoder, Item, Stats};
pub use error::Error;
pub use framer::{FramerStats, Line, LineFramer, DEFAULT_MAX_LINE, MIN_MAX_LINE};
pub use gga::Gga;
pub use gns::Gns;
pub use gsa::{Gsa, GSA_SLOTS};
pub use hdg::Hdg;
pub use hdt::Hdt;
pub use modes::{
    FaaMode, GgaQuality, GsaFix, ModeString, NavStatus, SelectionMode, Status, ThsMode, MAX_MODES,
};
pub use passthrough::{Proprietary, Unknown};
pub use raw::{Fields, RawSentence, MAX_ADDRESS_LEN};
pub use reader::FieldCount;
/// The field reader, for the front-seat codecs built on this framing (`crate::frontseat`).
pub(crate) use reader::Reader;
pub use rmc::Rmc;
pub use rot::Rot;
pub use sentence::Sentence;
pub use talker::Talker;
pub use ths::Ths;
pub use time::{Date, Time};
pub use vtg::Vtg;
pub use writer::SentenceWriter;
pub use zda::Zda;

/// Parse one line (start byte to before the line ending) with `config`'s
/// checksum policy and field-count switch (its line limit does not apply).
pub fn parse_line<'a>(line: &'a [u8], config: &Config) -> Result<Sentence<'a>, Error> {
    Sentence::parse(line, config.checksum, config.field_count)
}

#[cfg(test)]
pub(crate) mod testutil {
    //! Helpers for the sentence tests.
    use super::*;

    /// `$` + body + `*hh` + CRLF.
    pub(crate) fn line(body: &str) -> String {
        format!("${body}*{:02X}\r\n", checksum(body.as_bytes()))
    }

    /// Decode a line (CRLF optional) under the default config; panics on
    /// error. The text is leaked so the sentence can outlive a temporary.
    pub(crate) fn decode(s: &str) -> Sentence<'static> {
        let s: &'static str = Box::leak(s.to_string().into_boxed_str());
        match parse_line(s.trim_end().as_bytes(), &Config::default()) {
            Ok(x) => x,
            Err(e) => panic!("{s:?}: {e}"),
        }
    }

    /// The error decoding a line under the default config; panics if it decodes.
    pub(crate) fn reject(s: &str) -> Error {
        match parse_line(s.trim_end().as_bytes(), &Config::default()) {
            Ok(x) => panic!("{s:?} decoded as {x:?}"),
            Err(e) => e,
        }
    }

    /// Encode to a string.
    pub(crate) fn encode(s: &Sentence<'_>) -> String {
        s.to_line()
    }
}
