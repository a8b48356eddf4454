//! The decoded sentence: one of the typed sentences, or a passthrough
//! (platforms spec §3).
//!
//! Dispatch is by the address: `P…` is proprietary; a `$` sentence whose
//! five-letter address ends in one of the typed sentence types is decoded
//! whatever its talker (GP, GN, GL, GA, GB, BD, HE, HC, IN, ...); anything
//! else (another type, a longer type such as the Heron's `CPTIME`, or `!`
//! encapsulation) passes through as [`Unknown`].

use super::checksum::ChecksumPolicy;
use super::passthrough::{Proprietary, Unknown};
use super::raw::RawSentence;
use super::reader::FieldCount;
use super::talker::Talker;
use super::{Error, Gga, Gns, Gsa, Hdg, Hdt, Rmc, Rot, Ths, Vtg, Zda};

/// One decoded sentence, borrowing the line for the passthrough kinds.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Sentence<'a> {
    /// Fix data.
    Gga(Gga),
    /// Recommended minimum data.
    Rmc(Rmc),
    /// Course and speed over ground.
    Vtg(Vtg),
    /// True heading.
    Hdt(Hdt),
    /// Magnetic heading, deviation, variation.
    Hdg(Hdg),
    /// DOP and satellites used.
    Gsa(Gsa),
    /// Multi-constellation fix data.
    Gns(Gns),
    /// Time and date.
    Zda(Zda),
    /// True heading and status.
    Ths(Ths),
    /// Rate of turn.
    Rot(Rot),
    /// A proprietary `$P…` sentence.
    Proprietary(Proprietary<'a>),
    /// A standard-shaped sentence with no typed decoder.
    Unknown(Unknown<'a>),
}

impl<'a> Sentence<'a> {
    /// Decode a line (start byte to before the line ending).
    pub fn parse(
        line: &'a [u8],
        checksum: ChecksumPolicy,
        count: FieldCount,
    ) -> Result<Sentence<'a>, Error> {
        Sentence::from_raw(&RawSentence::parse(line, checksum)?, count)
    }

    /// Interpret a line already taken apart.
    pub fn from_raw(raw: &RawSentence<'a>, count: FieldCount) -> Result<Sentence<'a>, Error> {
        if raw.is_proprietary() {
            return Ok(Sentence::Proprietary(Proprietary::from_raw(raw)));
        }
        let talker = raw.talker().ok_or(Error::BadAddress)?;
        if raw.start() == b'$' && raw.address_bytes().len() == 5 {
            let d = raw.data_bytes();
            let s = match raw.kind_bytes() {
                b"GGA" => Sentence::Gga(Gga::decode(talker, d, count)?),
                b"RMC" => Sentence::Rmc(Rmc::decode(talker, d, count)?),
                b"VTG" => Sentence::Vtg(Vtg::decode(talker, d, count)?),
                b"HDT" => Sentence::Hdt(Hdt::decode(talker, d, count)?),
                b"HDG" => Sentence::Hdg(Hdg::decode(talker, d, count)?),
                b"GSA" => Sentence::Gsa(Gsa::decode(talker, d, count)?),
                b"GNS" => Sentence::Gns(Gns::decode(talker, d, count)?),
                b"ZDA" => Sentence::Zda(Zda::decode(talker, d, count)?),
                b"THS" => Sentence::Ths(Ths::decode(talker, d, count)?),
                b"ROT" => Sentence::Rot(Rot::decode(talker, d, count)?),
                _ => Sentence::Unknown(Unknown::from_raw(raw, talker)),
            };
            return Ok(s);
        }
        Ok(Sentence::Unknown(Unknown::from_raw(raw, talker)))
    }

    /// Append the sentence (checksum and CRLF included).
    pub fn encode(&self, out: &mut Vec<u8>) {
        match self {
            Sentence::Gga(s) => s.encode(out),
            Sentence::Rmc(s) => s.encode(out),
            Sentence::Vtg(s) => s.encode(out),
            Sentence::Hdt(s) => s.encode(out),
            Sentence::Hdg(s) => s.encode(out),
            Sentence::Gsa(s) => s.encode(out),
            Sentence::Gns(s) => s.encode(out),
            Sentence::Zda(s) => s.encode(out),
            Sentence::Ths(s) => s.encode(out),
            Sentence::Rot(s) => s.encode(out),
            Sentence::Proprietary(s) => s.encode(out),
            Sentence::Unknown(s) => s.encode(out),
        }
    }

    /// The sentence as a `String` (checksum and CRLF included), for tests and logs.
    pub fn to_line(&self) -> String {
        let mut out = Vec::new();
        self.encode(&mut out);
        // Everything the encoders write is ASCII.
        String::from_utf8_lossy(&out).into_owned()
    }

    /// The talker (`None` for a proprietary sentence).
    pub fn talker(&self) -> Option<Talker> {
        Some(match self {
            Sentence::Gga(s) => s.talker,
            Sentence::Rmc(s) => s.talker,
            Sentence::Vtg(s) => s.talker,
            Sentence::Hdt(s) => s.talker,
            Sentence::Hdg(s) => s.talker,
            Sentence::Gsa(s) => s.talker,
            Sentence::Gns(s) => s.talker,
            Sentence::Zda(s) => s.talker,
            Sentence::Ths(s) => s.talker,
            Sentence::Rot(s) => s.talker,
            Sentence::Proprietary(_) => return None,
            Sentence::Unknown(s) => s.talker(),
        })
    }

    /// The sentence type (`"GGA"`; a proprietary sentence's whole key, `"PYDIR"`).
    pub fn kind(&self) -> &'a str {
        match self {
            Sentence::Gga(_) => "GGA",
            Sentence::Rmc(_) => "RMC",
            Sentence::Vtg(_) => "VTG",
            Sentence::Hdt(_) => "HDT",
            Sentence::Hdg(_) => "HDG",
            Sentence::Gsa(_) => "GSA",
            Sentence::Gns(_) => "GNS",
            Sentence::Zda(_) => "ZDA",
            Sentence::Ths(_) => "THS",
            Sentence::Rot(_) => "ROT",
            Sentence::Proprietary(s) => s.key(),
            Sentence::Unknown(s) => s.kind(),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::super::testutil::{decode, line};
    use super::*;

    #[test]
    fn any_talker() {
        for t in [
            "GP", "GN", "GL", "GA", "GB", "BD", "HE", "HC", "IN", "QZ", "II",
        ] {
            let s = line(&format!("{t}HDT,1.5,T"));
            let got = decode(&s);
            assert_eq!(got.talker().unwrap().as_str(), t);
            assert_eq!(got.kind(), "HDT");
            assert!(matches!(got, Sentence::Hdt(_)));
        }
    }

    #[test]
    fn unknown_standard_and_proprietary() {
        let g = decode(&line("GPGSV,1,1,01,05,40,083,46"));
        assert!(matches!(g, Sentence::Unknown(_)));
        assert_eq!((g.talker(), g.kind()), (Some(Talker::GP), "GSV"));
        let p = decode(&line("PGRMZ,246,f,3"));
        assert_eq!((p.talker(), p.kind()), (None, "PGRMZ"));
        // A typed type with a longer address is not that type.
        assert!(matches!(decode(&line("GPGGAX,1")), Sentence::Unknown(_)));
    }

    #[test]
    fn field_count_switch() {
        let short = line("GPRMC,123519,A,4807.038,N,01131.000,E,022.4,084.4,230394");
        let long = line("GPHDT,1.0,T,extra");
        for s in [&short, &long] {
            assert!(matches!(
                Sentence::parse(
                    s.trim_end().as_bytes(),
                    ChecksumPolicy::Require,
                    FieldCount::Strict
                ),
                Err(Error::FieldCount { .. })
            ));
        }
        let Ok(Sentence::Rmc(r)) = Sentence::parse(
            short.trim_end().as_bytes(),
            ChecksumPolicy::Require,
            FieldCount::Lenient,
        ) else {
            panic!("lenient RMC")
        };
        assert_eq!(
            (r.date.map(|d| d.year), r.magnetic_variation_deg),
            (Some(1994), None)
        );
        assert!(matches!(
            Sentence::parse(
                long.trim_end().as_bytes(),
                ChecksumPolicy::Require,
                FieldCount::Lenient
            ),
            Ok(Sentence::Hdt(_))
        ));
    }
}
