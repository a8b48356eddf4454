//! HDG: magnetic compass heading with deviation and variation (platforms spec §3).
//!
//! ```text
//!        1   2   3 4   5
//!        |   |   | |   |
//! $--HDG,x.x,x.x,a,x.x,a*hh
//!
//!  1 magnetic sensor heading, °     4,5 magnetic variation, °, E/W
//!  2,3 magnetic deviation, °, E/W
//!
//!  magnetic heading = sensor + deviation;  true heading = magnetic + variation  (E positive)
//! ```
//! Neither the `nmea` crate nor `nmea-parser` reads this sentence's fields (§3).
//! Reference: <https://gpsd.gitlab.io/gpsd/NMEA.html#_hdg_heading_deviation_variation>.

use super::reader::{FieldCount, Reader};
use super::talker::Talker;
use super::writer::SentenceWriter;
use super::Error;

/// An HDG sentence.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Hdg {
    /// Who sent it (usually `HC`, a magnetic compass).
    pub talker: Talker,
    /// Field 1: the sensor's reading, degrees.
    pub sensor_heading_deg: Option<f64>,
    /// Fields 2–3, degrees, east positive.
    pub deviation_deg: Option<f64>,
    /// Fields 4–5, degrees, east positive.
    pub variation_deg: Option<f64>,
}

impl Hdg {
    /// Fewest and most fields accepted under [`FieldCount::Strict`].
    pub const FIELDS: (usize, usize) = (5, 5);

    pub(crate) fn decode(
        talker: Talker,
        data: Option<&[u8]>,
        count: FieldCount,
    ) -> Result<Hdg, Error> {
        let mut r = Reader::new("HDG", data);
        let h = Hdg {
            talker,
            sensor_heading_deg: r.f64("heading"),
            deviation_deg: r.signed("deviation", b'E', b'W'),
            variation_deg: r.signed("variation", b'E', b'W'),
        };
        r.finish(count, Self::FIELDS.0, Self::FIELDS.1)?;
        Ok(h)
    }

    /// Append the sentence (checksum and CRLF included).
    pub fn encode(&self, out: &mut Vec<u8>) {
        let mut w = SentenceWriter::standard(out, self.talker, "HDG");
        w.f64(self.sensor_heading_deg);
        w.signed(self.deviation_deg, b'E', b'W');
        w.signed(self.variation_deg, b'E', b'W');
        w.finish();
    }

    /// Magnetic heading: the sensor's reading plus deviation (none given: 0),
    /// in [0, 360).
    pub fn magnetic_heading_deg(&self) -> Option<f64> {
        self.sensor_heading_deg
            .map(|h| wrap_deg(h + self.deviation_deg.unwrap_or(0.0)))
    }

    /// True heading: magnetic heading plus the variation given here, or
    /// `fallback_variation_deg` (e.g. from RMC or a configured value) when the
    /// sentence has none; `None` if neither is known. In [0, 360).
    pub fn true_heading_deg(&self, fallback_variation_deg: Option<f64>) -> Option<f64> {
        let var = self.variation_deg.or(fallback_variation_deg)?;
        self.magnetic_heading_deg().map(|m| wrap_deg(m + var))
    }
}

/// `d` in [0, 360): `rem_euclid` alone gives 360 for a tiny negative angle (the sum
/// rounds up), which is 0.
fn wrap_deg(d: f64) -> f64 {
    let w = d.rem_euclid(360.0);
    if w >= 360.0 {
        0.0
    } else {
        w
    }
}

#[cfg(test)]
mod tests {
    use super::super::testutil::{decode, encode, line};
    use super::super::Sentence;
    use super::*;

    #[test]
    fn golden() {
        let Sentence::Hdg(h) = decode("$HCHDG,98.3,0.0,E,12.6,W*57") else {
            panic!("not HDG")
        };
        assert_eq!(h.talker, Talker::HC);
        assert_eq!(
            (h.sensor_heading_deg, h.deviation_deg, h.variation_deg),
            (Some(98.3), Some(0.0), Some(-12.6))
        );
        assert!((h.true_heading_deg(None).unwrap() - 85.7).abs() < 1e-9);
        assert_eq!(encode(&Sentence::Hdg(h)), line("HCHDG,98.3,0,E,12.6,W"));
    }

    #[test]
    fn missing_corrections() {
        let Sentence::Hdg(h) = decode(&line("HCHDG,359.5,1.0,E,,")) else {
            panic!("not HDG")
        };
        assert_eq!(h.variation_deg, None);
        assert_eq!(h.magnetic_heading_deg(), Some(0.5));
        assert_eq!(h.true_heading_deg(None), None);
        assert_eq!(h.true_heading_deg(Some(-1.5)), Some(359.0));
        assert_eq!(encode(&Sentence::Hdg(h)), line("HCHDG,359.5,1,E,,"));
    }

    #[test]
    fn a_tiny_negative_sum_is_zero_not_360() {
        let Sentence::Hdg(h) = decode(&line("HCHDG,0,0.00000000000000000001,W,0,E")) else {
            panic!("not HDG")
        };
        assert_eq!(h.magnetic_heading_deg(), Some(0.0));
        assert_eq!(h.true_heading_deg(None), Some(0.0));
    }
}
