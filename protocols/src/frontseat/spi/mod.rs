//! The SPI-style NMEA codec of the Clearpath Heron (M300, talkers `CP`/`PY`) and the
//! Bluefin Standard Payload Interface (`BF`/`BP`) (platforms spec §1a, §1b): the two
//! share their sentences field for field with a different talker, so one codec takes the
//! talkers as a parameter ([`Talkers`]).
//!
//! ```text
//! bytes ─▶ LineFramer ─▶ RawSentence ─┬─ vehicle talker + known type ─▶ Item::Vehicle(FromVehicle)
//!          (nmea0183:    (checksum     ├─ payload talker + known type ─▶ Item::Payload(ToVehicle)
//!           resync,       policy)      ├─ anything else (the GPS's RMC, GGA, …, unknown
//!           capped line)               │  types) ─▶ Item::Nmea(nmea0183::Sentence)
//!                                      └─ any problem ─▶ Item::Rejected { reason, raw }
//! ```
//! The real-world quirks (§1a): degrees of DDMM are not padded (`7105.28` is 71°05.28'),
//! lines run past NMEA's 82 characters (the limit is 256 by default, configurable), both
//! `RBS` layouts are read, and the checksum policy ([`ChecksumPolicy`]: require, validate
//! if present, ignore) is a switch separate from field-count strictness
//! ([`FieldCount`]), which iM300 ties together. Errors are the NMEA module's
//! ([`crate::nmea0183::Error`]): they name the SPI sentence and the field at fault.
//!
//! Encoding ([`FromVehicle::encode`], [`ToVehicle::encode`]) writes the checksum and CRLF,
//! times as `hhmmss.sss` (three decimals, as the Bluefin wants), and coordinates padded or
//! not ([`Style`]); what is written decodes back to the same value (coordinates to 1e-6
//! minute).

mod out;
mod payload;
mod vehicle;

pub use out::{clean_text, is_clean, short_number};
pub use payload::{Rmb, RmbSpeed, RmbSteer, RmbVertical, ToVehicle, PAYLOAD_KINDS};
pub use vehicle::{
    Ack, AckStatus, Behavior, Ctd, DeviceStatus, Dvl, FromVehicle, Imu, Mis, Nvg, Nvr, Rbs, Rcm,
    Rcs, VEHICLE_KINDS,
};

use crate::nmea0183::{
    ChecksumPolicy, Error, FieldCount, Line, LineFramer, RawSentence, Sentence, DEFAULT_MAX_LINE,
};

/// Which end of the link a sentence comes from.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Side {
    /// The vehicle (front seat).
    Vehicle,
    /// The payload (back seat).
    Payload,
}

/// The two talkers of an SPI-style link.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub struct Talkers {
    vehicle: [u8; 2],
    payload: [u8; 2],
}

fn is_talker(s: &[u8]) -> bool {
    s.len() == 2
        && s.iter()
            .all(|b| b.is_ascii_uppercase() || b.is_ascii_digit())
}

impl Talkers {
    /// The Clearpath Heron: `CP` from the vehicle, `PY` from the payload.
    pub const HERON: Talkers = Talkers {
        vehicle: *b"CP",
        payload: *b"PY",
    };
    /// The Bluefin SPI: `BF` from the vehicle, `BP` from the payload.
    pub const BLUEFIN: Talkers = Talkers {
        vehicle: *b"BF",
        payload: *b"BP",
    };

    /// Talkers from two pairs of upper-case letters or digits, which must differ.
    pub fn new(vehicle: &str, payload: &str) -> Option<Talkers> {
        let (v, p) = (vehicle.as_bytes(), payload.as_bytes());
        if !is_talker(v) || !is_talker(p) || v == p {
            return None;
        }
        Some(Talkers {
            vehicle: [v[0], v[1]],
            payload: [p[0], p[1]],
        })
    }

    /// The talker of `side`.
    pub fn of(&self, side: Side) -> &str {
        let b = match side {
            Side::Vehicle => &self.vehicle,
            Side::Payload => &self.payload,
        };
        // Checked upper-case ASCII on construction.
        std::str::from_utf8(b).unwrap_or("XX")
    }

    /// Which side an address (`CPNVG`) belongs to, and its sentence type.
    pub fn split<'a>(&self, address: &'a [u8]) -> Option<(Side, &'a [u8])> {
        if address.len() < 5 {
            return None;
        }
        let (t, kind) = address.split_at(2);
        if t == self.vehicle {
            Some((Side::Vehicle, kind))
        } else if t == self.payload {
            Some((Side::Payload, kind))
        } else {
            None
        }
    }
}

/// How vehicle sentences are written.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub struct Style {
    /// Pad the degrees of coordinates to the standard widths (`07105.28`); the Heron's
    /// own formatter does not (`7105.28`).
    pub pad_coords: bool,
}

impl Default for Style {
    fn default() -> Self {
        Style { pad_coords: true }
    }
}

/// Decoding settings.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Config {
    /// The link's talkers.
    pub talkers: Talkers,
    /// The checksum policy.
    pub checksum: ChecksumPolicy,
    /// Field-count strictness (a separate switch).
    pub field_count: FieldCount,
    /// Longest line, start byte included (256 by default; the Heron's receiver keeps
    /// about 2000 bytes).
    pub max_line: usize,
}

impl Config {
    /// The Heron: a checksum is validated when present (the Heron's own receiver treats
    /// it as optional), field counts strict.
    pub fn heron() -> Config {
        Config {
            talkers: Talkers::HERON,
            checksum: ChecksumPolicy::ValidateIfPresent,
            field_count: FieldCount::Strict,
            max_line: DEFAULT_MAX_LINE,
        }
    }

    /// The Bluefin: as Goby, a checksum is validated when present; field counts strict.
    pub fn bluefin() -> Config {
        Config {
            talkers: Talkers::BLUEFIN,
            ..Config::heron()
        }
    }
}

/// A decoded line.
#[derive(Debug, Clone, PartialEq)]
pub enum Parsed<'a> {
    /// A sentence from the vehicle.
    Vehicle(FromVehicle),
    /// A sentence from the payload.
    Payload(ToVehicle),
    /// Any other sentence (the GPS's `RMC`, `GGA`, ..., or an SPI type with no decoder),
    /// as the NMEA module decodes it.
    Nmea(Sentence<'a>),
}

/// Decode one line (start byte to before the line ending).
pub fn parse_line<'a>(line: &'a [u8], config: &Config) -> Result<Parsed<'a>, Error> {
    let raw = RawSentence::parse(line, config.checksum)?;
    if raw.start() == b'$' {
        if let Some((side, kind)) = config.talkers.split(raw.address_bytes()) {
            let data = raw.data_bytes();
            let decoded = match side {
                Side::Vehicle => FromVehicle::decode(kind, data, config.field_count)
                    .map(|r| r.map(Parsed::Vehicle)),
                Side::Payload => ToVehicle::decode(kind, data, config.field_count)
                    .map(|r| r.map(Parsed::Payload)),
            };
            if let Some(r) = decoded {
                return r;
            }
        }
    }
    Sentence::from_raw(&raw, config.field_count).map(Parsed::Nmea)
}

/// One item out of the decoder.
#[derive(Debug, Clone, PartialEq)]
pub enum Item<'a> {
    /// A line that decoded.
    Parsed(Parsed<'a>),
    /// A line that did not: skipped and counted.
    Rejected {
        /// Why.
        reason: Error,
        /// Its bytes, from the start byte, without the line ending.
        raw: &'a [u8],
    },
}

/// What the decoder has seen.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct Stats {
    /// Lines decoded.
    pub decoded: u64,
    /// Lines rejected for any reason.
    pub rejected: u64,
    /// Of those, for the checksum.
    pub checksum_errors: u64,
    /// Bytes outside any line.
    pub noise_bytes: u64,
}

/// The sans-IO stream decoder: push bytes, take items.
#[derive(Debug, Clone)]
pub struct Decoder {
    framer: LineFramer,
    config: Config,
    decoded: u64,
    rejected: u64,
    checksum_errors: u64,
}

impl Decoder {
    /// A decoder with `config`.
    pub fn new(config: Config) -> Decoder {
        Decoder {
            framer: LineFramer::with_max_line(config.max_line),
            config,
            decoded: 0,
            rejected: 0,
            checksum_errors: 0,
        }
    }

    /// The settings.
    pub fn config(&self) -> &Config {
        &self.config
    }

    /// Append received bytes (any amount, any chunking).
    pub fn push(&mut self, bytes: &[u8]) {
        self.framer.push(bytes);
    }

    /// Room to read into directly; follow with [`Self::commit`].
    pub fn spare_capacity_mut(&mut self) -> &mut [u8] {
        self.framer.spare_capacity_mut()
    }

    /// Mark `n` bytes written into [`Self::spare_capacity_mut`] as received.
    pub fn commit(&mut self, n: usize) {
        self.framer.commit(n);
    }

    /// The stream ended: a last line without a line ending is handed out too.
    pub fn finish(&mut self) {
        self.framer.finish();
    }

    /// Drop everything buffered (after a reconnect); counters are kept.
    pub fn clear(&mut self) {
        self.framer.clear();
    }

    /// The counters so far.
    pub fn stats(&self) -> Stats {
        Stats {
            decoded: self.decoded,
            rejected: self.rejected,
            checksum_errors: self.checksum_errors,
            noise_bytes: self.framer.stats().noise_bytes,
        }
    }

    /// The next item, or `None` when more bytes are needed.
    pub fn next_item(&mut self) -> Option<Item<'_>> {
        let config = self.config;
        let item = match self.framer.next_line()? {
            Line::Complete(bytes) => match parse_line(bytes, &config) {
                Ok(p) => Item::Parsed(p),
                Err(reason) => Item::Rejected { reason, raw: bytes },
            },
            Line::Rejected { reason, raw } => Item::Rejected { reason, raw },
        };
        match &item {
            Item::Parsed(_) => self.decoded += 1,
            Item::Rejected { reason, .. } => {
                self.rejected += 1;
                if reason.is_checksum() {
                    self.checksum_errors += 1;
                }
            }
        }
        Some(item)
    }
}
