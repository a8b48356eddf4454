//! HDT: true heading, from a gyro or a dual-antenna GNSS (platforms spec §3).
//!
//! ```text
//!        1   2
//!        |   |
//! $--HDT,x.x,T*hh
//!
//!  1 heading, degrees true    2 the letter T
//! ```
//! Reference: <https://gpsd.gitlab.io/gpsd/NMEA.html#_hdt_heading_true>.

use super::reader::{FieldCount, Reader};
use super::talker::Talker;
use super::writer::SentenceWriter;
use super::Error;

/// An HDT sentence.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Hdt {
    /// Who sent it (`HE` gyro, `GP`/`GN` dual-antenna GNSS, ...).
    pub talker: Talker,
    /// Field 1, degrees true.
    pub heading_deg: Option<f64>,
}

impl Hdt {
    /// Fewest and most fields accepted under [`FieldCount::Strict`].
    pub const FIELDS: (usize, usize) = (2, 2);

    pub(crate) fn decode(
        talker: Talker,
        data: Option<&[u8]>,
        count: FieldCount,
    ) -> Result<Hdt, Error> {
        let mut r = Reader::new("HDT", data);
        let h = Hdt {
            talker,
            heading_deg: r.f64("heading"),
        };
        r.skip();
        r.finish(count, Self::FIELDS.0, Self::FIELDS.1)?;
        Ok(h)
    }

    /// Append the sentence (checksum and CRLF included).
    pub fn encode(&self, out: &mut Vec<u8>) {
        let mut w = SentenceWriter::standard(out, self.talker, "HDT");
        w.f64(self.heading_deg);
        w.letter(Some(b'T'));
        w.finish();
    }
}

#[cfg(test)]
mod tests {
    use super::super::testutil::{decode, encode, line, reject};
    use super::super::Sentence;
    use super::*;

    #[test]
    fn golden() {
        let Sentence::Hdt(h) = decode("$GPHDT,274.07,T*03") else {
            panic!("not HDT")
        };
        assert_eq!((h.talker, h.heading_deg), (Talker::GP, Some(274.07)));
        assert_eq!(encode(&Sentence::Hdt(h)), "$GPHDT,274.07,T*03\r\n");
        let Sentence::Hdt(h) = decode(&line("HEHDT,,T")) else {
            panic!("not HDT")
        };
        assert_eq!((h.talker, h.heading_deg), (Talker::HE, None));
        assert_eq!(
            reject(&line("HEHDT,1.0")),
            Error::FieldCount {
                sentence: "HDT",
                found: 1,
                min: 2,
                max: 2
            }
        );
    }
}
