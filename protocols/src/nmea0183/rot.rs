//! ROT: rate of turn (platforms spec §3).
//!
//! ```text
//!        1   2
//!        |   |
//! $--ROT,x.x,A*hh
//!
//!  1 rate of turn, degrees per minute, negative: bow turns to port
//!  2 status A valid / V not valid
//! ```
//! Reference: <https://gpsd.gitlab.io/gpsd/NMEA.html#_rot_rate_of_turn>.

use super::modes::Status;
use super::reader::{FieldCount, Reader};
use super::talker::Talker;
use super::writer::SentenceWriter;
use super::Error;

/// An ROT sentence.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Rot {
    /// Who sent it.
    pub talker: Talker,
    /// Field 1, degrees per minute (negative to port).
    pub rate_deg_per_min: Option<f64>,
    /// Field 2.
    pub status: Option<Status>,
}

impl Rot {
    /// Fewest and most fields accepted under [`FieldCount::Strict`].
    pub const FIELDS: (usize, usize) = (2, 2);

    pub(crate) fn decode(
        talker: Talker,
        data: Option<&[u8]>,
        count: FieldCount,
    ) -> Result<Rot, Error> {
        let mut r = Reader::new("ROT", data);
        let t = Rot {
            talker,
            rate_deg_per_min: r.f64("rate of turn"),
            status: r.letter("status", Status::from_byte),
        };
        r.finish(count, Self::FIELDS.0, Self::FIELDS.1)?;
        Ok(t)
    }

    /// Append the sentence (checksum and CRLF included).
    pub fn encode(&self, out: &mut Vec<u8>) {
        let mut w = SentenceWriter::standard(out, self.talker, "ROT");
        w.f64(self.rate_deg_per_min);
        w.letter(self.status.map(Status::as_byte));
        w.finish();
    }

    /// The rate in degrees per second, when valid.
    pub fn rate_deg_per_s(&self) -> Option<f64> {
        if self.status == Some(Status::Invalid) {
            return None;
        }
        self.rate_deg_per_min.map(|r| r / 60.0)
    }
}

#[cfg(test)]
mod tests {
    use super::super::testutil::{decode, encode, line};
    use super::super::Sentence;
    use super::*;

    #[test]
    fn golden() {
        let Sentence::Rot(t) = decode(&line("HEROT,-3.6,A")) else {
            panic!("not ROT")
        };
        assert_eq!(
            (t.talker, t.rate_deg_per_min, t.status),
            (Talker::HE, Some(-3.6), Some(Status::Valid))
        );
        assert!((t.rate_deg_per_s().unwrap() + 0.06).abs() < 1e-12);
        assert_eq!(encode(&Sentence::Rot(t)), line("HEROT,-3.6,A"));
        let Sentence::Rot(t) = decode(&line("HEROT,1.0,V")) else {
            panic!("not ROT")
        };
        assert_eq!(t.rate_deg_per_s(), None);
    }
}
