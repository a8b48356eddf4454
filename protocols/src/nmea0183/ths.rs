//! THS: true heading and its status (platforms spec §3).
//!
//! ```text
//!        1   2
//!        |   |
//! $--THS,x.x,a*hh
//!
//!  1 heading, degrees true    2 mode: A autonomous, E estimated, M manual, S simulator, V not valid
//! ```
//! Reference: <https://gpsd.gitlab.io/gpsd/NMEA.html#_ths_true_heading_and_status>.

use super::modes::ThsMode;
use super::reader::{FieldCount, Reader};
use super::talker::Talker;
use super::writer::SentenceWriter;
use super::Error;

/// A THS sentence.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Ths {
    /// Who sent it.
    pub talker: Talker,
    /// Field 1, degrees true.
    pub heading_deg: Option<f64>,
    /// Field 2.
    pub mode: Option<ThsMode>,
}

impl Ths {
    /// Fewest and most fields accepted under [`FieldCount::Strict`].
    pub const FIELDS: (usize, usize) = (2, 2);

    pub(crate) fn decode(
        talker: Talker,
        data: Option<&[u8]>,
        count: FieldCount,
    ) -> Result<Ths, Error> {
        let mut r = Reader::new("THS", data);
        let t = Ths {
            talker,
            heading_deg: r.f64("heading"),
            mode: r.letter("mode", ThsMode::from_byte),
        };
        r.finish(count, Self::FIELDS.0, Self::FIELDS.1)?;
        Ok(t)
    }

    /// Append the sentence (checksum and CRLF included).
    pub fn encode(&self, out: &mut Vec<u8>) {
        let mut w = SentenceWriter::standard(out, self.talker, "THS");
        w.f64(self.heading_deg);
        w.letter(self.mode.map(ThsMode::as_byte));
        w.finish();
    }

    /// Whether the heading can be used (mode `A`; a heading with no mode is
    /// taken as usable).
    pub fn is_valid(&self) -> bool {
        self.heading_deg.is_some() && self.mode.is_none_or(|m| m == ThsMode::Autonomous)
    }
}

#[cfg(test)]
mod tests {
    use super::super::testutil::{decode, encode, line, reject};
    use super::super::Sentence;
    use super::*;

    #[test]
    fn golden() {
        let Sentence::Ths(t) = decode(&line("INTHS,123.45,A")) else {
            panic!("not THS")
        };
        assert_eq!(
            (t.talker, t.heading_deg, t.mode),
            (Talker::IN, Some(123.45), Some(ThsMode::Autonomous))
        );
        assert!(t.is_valid());
        assert_eq!(encode(&Sentence::Ths(t)), line("INTHS,123.45,A"));
        let Sentence::Ths(t) = decode(&line("GPTHS,,V")) else {
            panic!("not THS")
        };
        assert!(!t.is_valid());
        assert_eq!(
            reject(&line("GPTHS,1,D")),
            Error::BadField {
                sentence: "THS",
                index: 2,
                name: "mode"
            }
        );
    }
}
