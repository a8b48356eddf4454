//! GSA: DOP and the satellites used in the fix (platforms spec §3).
//!
//! ```text
//!        1 2 3                        14 15  16  17  18
//!        | | |                         | |   |   |   |
//! $--GSA,a,x,x,x,x,x,x,x,x,x,x,x,x,x,x,x.x,x.x,x.x,h*hh
//!
//!  1 selection mode M/A     3–14 ids of the satellites used (empty when unused)
//!  2 fix: 1 none, 2 2D, 3 3D     15 PDOP  16 HDOP  17 VDOP
//!                           18 GNSS system id (NMEA 4.1+, one hex digit)
//! ```
//! Satellite ids are read without a width: nmeasim writes `…,3,6,7,8,…` (§3).
//! Reference: <https://gpsd.gitlab.io/gpsd/NMEA.html#_gsa_gps_dop_and_active_satellites>.

use super::checksum::{hex_value, HEX_UPPER};
use super::modes::{GsaFix, SelectionMode};
use super::reader::{FieldCount, Reader};
use super::talker::Talker;
use super::writer::SentenceWriter;
use super::Error;

/// Satellite id slots in a GSA sentence.
pub const GSA_SLOTS: usize = 12;

/// A GSA sentence.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Gsa {
    /// Who sent it.
    pub talker: Talker,
    /// Field 1.
    pub selection: Option<SelectionMode>,
    /// Field 2.
    pub fix: Option<GsaFix>,
    /// Fields 3–14, in order (a slot may be empty between used ones).
    pub satellites: [Option<u16>; GSA_SLOTS],
    /// Field 15.
    pub pdop: Option<f64>,
    /// Field 16.
    pub hdop: Option<f64>,
    /// Field 17.
    pub vdop: Option<f64>,
    /// Field 18 (NMEA 4.1+): 1 GPS, 2 GLONASS, 3 Galileo, 4 BeiDou, 5 QZSS, 6 NavIC.
    pub system_id: Option<u8>,
}

impl Gsa {
    /// Fewest and most fields accepted under [`FieldCount::Strict`].
    pub const FIELDS: (usize, usize) = (17, 18);

    /// An empty GSA from `talker` (every field `None`).
    pub fn new(talker: Talker) -> Gsa {
        Gsa {
            talker,
            selection: None,
            fix: None,
            satellites: [None; GSA_SLOTS],
            pdop: None,
            hdop: None,
            vdop: None,
            system_id: None,
        }
    }

    pub(crate) fn decode(
        talker: Talker,
        data: Option<&[u8]>,
        count: FieldCount,
    ) -> Result<Gsa, Error> {
        let mut r = Reader::new("GSA", data);
        let selection = r.letter("selection mode", SelectionMode::from_byte);
        let fix = r.letter("fix type", GsaFix::from_byte);
        let mut satellites = [None; GSA_SLOTS];
        for slot in &mut satellites {
            *slot = r.uint("satellite id", 9999).map(|v| v as u16);
        }
        let g = Gsa {
            talker,
            selection,
            fix,
            satellites,
            pdop: r.f64("PDOP"),
            hdop: r.f64("HDOP"),
            vdop: r.f64("VDOP"),
            system_id: r.letter("system id", hex_value),
        };
        r.finish(count, Self::FIELDS.0, Self::FIELDS.1)?;
        Ok(g)
    }

    /// Append the sentence (checksum and CRLF included); satellite ids are
    /// written with two digits.
    pub fn encode(&self, out: &mut Vec<u8>) {
        let mut w = SentenceWriter::standard(out, self.talker, "GSA");
        w.letter(self.selection.map(SelectionMode::as_byte));
        w.letter(self.fix.map(GsaFix::as_byte));
        for s in self.satellites {
            w.uint(s.map(u64::from), 2);
        }
        w.f64(self.pdop);
        w.f64(self.hdop);
        w.f64(self.vdop);
        if let Some(id) = self.system_id {
            w.letter(HEX_UPPER.get(usize::from(id)).copied());
        }
        w.finish();
    }

    /// The ids in use, skipping empty slots.
    pub fn used(&self) -> impl Iterator<Item = u16> + '_ {
        self.satellites.iter().flatten().copied()
    }
}

#[cfg(test)]
mod tests {
    use super::super::testutil::{decode, encode, line};
    use super::super::Sentence;
    use super::*;

    #[test]
    fn golden() {
        let Sentence::Gsa(g) = decode("$GPGSA,A,3,04,05,,09,12,,,24,,,,,2.5,1.3,2.1*39") else {
            panic!("not GSA")
        };
        assert_eq!(
            (g.selection, g.fix),
            (Some(SelectionMode::Automatic), Some(GsaFix::Fix3D))
        );
        assert_eq!(g.used().collect::<Vec<_>>(), [4, 5, 9, 12, 24]);
        assert_eq!(g.satellites[2], None);
        assert_eq!(
            (g.pdop, g.hdop, g.vdop, g.system_id),
            (Some(2.5), Some(1.3), Some(2.1), None)
        );
        assert_eq!(
            encode(&Sentence::Gsa(g)),
            "$GPGSA,A,3,04,05,,09,12,,,24,,,,,2.5,1.3,2.1*39\r\n"
        );
    }

    #[test]
    fn unpadded_ids_and_system_id() {
        // nmeasim's form (§3).
        let Sentence::Gsa(g) = decode(&line("GPGSA,A,3,3,6,7,8,10,12,,,,,,,1.6,0.9,1.3")) else {
            panic!("not GSA")
        };
        assert_eq!(g.used().collect::<Vec<_>>(), [3, 6, 7, 8, 10, 12]);
        let Sentence::Gsa(g) = decode(&line("GNGSA,A,3,65,66,,,,,,,,,,,1.2,0.7,1.0,2")) else {
            panic!("not GSA")
        };
        assert_eq!((g.used().count(), g.system_id), (2, Some(2)));
        assert_eq!(
            encode(&Sentence::Gsa(g)),
            line("GNGSA,A,3,65,66,,,,,,,,,,,1.2,0.7,1,2")
        );
    }
}
