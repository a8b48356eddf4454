//! VTG: course and speed over ground (platforms spec §3).
//!
//! ```text
//!        1   2 3   4 5   6 7   8 9
//!        |   | |   | |   | |   | |
//! $--VTG,x.x,T,x.x,M,x.x,N,x.x,K,m*hh
//!
//!  1 course over ground, ° true       5 speed, knots        9 FAA mode (NMEA 2.3+)
//!  3 course over ground, ° magnetic   7 speed, km/h
//!  2, 4, 6, 8: the unit letters T, M, N, K (written, not checked on reading)
//! ```
//! Reference: <https://gpsd.gitlab.io/gpsd/NMEA.html#_vtg_track_made_good_and_ground_speed>.

use super::modes::FaaMode;
use super::reader::{FieldCount, Reader};
use super::talker::Talker;
use super::writer::SentenceWriter;
use super::Error;

/// A VTG sentence.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Vtg {
    /// Who sent it.
    pub talker: Talker,
    /// Field 1, degrees true.
    pub cog_true_deg: Option<f64>,
    /// Field 3, degrees magnetic.
    pub cog_magnetic_deg: Option<f64>,
    /// Field 5.
    pub sog_kn: Option<f64>,
    /// Field 7.
    pub sog_kmh: Option<f64>,
    /// Field 9 (NMEA 2.3+).
    pub mode: Option<FaaMode>,
}

impl Vtg {
    /// Fewest and most fields accepted under [`FieldCount::Strict`].
    pub const FIELDS: (usize, usize) = (8, 9);

    /// An empty VTG from `talker` (every field `None`).
    pub fn new(talker: Talker) -> Vtg {
        Vtg {
            talker,
            cog_true_deg: None,
            cog_magnetic_deg: None,
            sog_kn: None,
            sog_kmh: None,
            mode: None,
        }
    }

    pub(crate) fn decode(
        talker: Talker,
        data: Option<&[u8]>,
        count: FieldCount,
    ) -> Result<Vtg, Error> {
        let mut r = Reader::new("VTG", data);
        fn unit(r: &mut Reader<'_>, name: &'static str) -> Option<f64> {
            let v = r.f64(name);
            r.skip();
            v
        }
        let v = Vtg {
            talker,
            cog_true_deg: unit(&mut r, "course true"),
            cog_magnetic_deg: unit(&mut r, "course magnetic"),
            sog_kn: unit(&mut r, "speed, knots"),
            sog_kmh: unit(&mut r, "speed, km/h"),
            mode: r.letter("mode", FaaMode::from_byte),
        };
        r.finish(count, Self::FIELDS.0, Self::FIELDS.1)?;
        Ok(v)
    }

    /// Append the sentence (checksum and CRLF included).
    pub fn encode(&self, out: &mut Vec<u8>) {
        let mut w = SentenceWriter::standard(out, self.talker, "VTG");
        w.f64(self.cog_true_deg);
        w.letter(Some(b'T'));
        w.f64(self.cog_magnetic_deg);
        w.letter(Some(b'M'));
        w.f64(self.sog_kn);
        w.letter(Some(b'N'));
        w.f64(self.sog_kmh);
        w.letter(Some(b'K'));
        if let Some(m) = self.mode {
            w.letter(Some(m.as_byte()));
        }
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
        let Sentence::Vtg(v) = decode("$GPVTG,054.7,T,034.4,M,005.5,N,010.2,K*48") else {
            panic!("not VTG")
        };
        assert_eq!(
            (
                v.cog_true_deg,
                v.cog_magnetic_deg,
                v.sog_kn,
                v.sog_kmh,
                v.mode
            ),
            (Some(54.7), Some(34.4), Some(5.5), Some(10.2), None)
        );
        assert_eq!(
            encode(&Sentence::Vtg(v)),
            line("GPVTG,54.7,T,34.4,M,5.5,N,10.2,K")
        );
        let Sentence::Vtg(v) = decode(&line("GNVTG,,T,,M,0.021,N,0.039,K,A")) else {
            panic!("not VTG")
        };
        assert_eq!(
            (v.cog_true_deg, v.sog_kn, v.mode),
            (None, Some(0.021), Some(FaaMode::Autonomous))
        );
        assert_eq!(
            encode(&Sentence::Vtg(v)),
            line("GNVTG,,T,,M,0.021,N,0.039,K,A")
        );
        assert_eq!(
            reject(&line("GNVTG,,T,,M,0.021,N,0.039,K,Q")),
            Error::BadField {
                sentence: "VTG",
                index: 9,
                name: "mode"
            }
        );
    }
}
