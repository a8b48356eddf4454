//! GNS: multi-constellation fix data, with one mode letter per constellation
//! (platforms spec §3).
//!
//! ```text
//!        1         2       3 4        5 6    7  8   9   10  11  12   13
//!        |         |       | |        | |    |  |   |   |   |   |    |
//! $--GNS,hhmmss.ss,ddmm.mm,a,dddmm.mm,a,c--c,xx,x.x,x.x,x.x,x.x,xxxx,a*hh
//!
//!  1 UTC time            6 mode string, one letter per constellation:   9 altitude MSL, m
//!  2,3 latitude, N/S       GPS, GLONASS, Galileo, BeiDou, QZSS, NavIC   10 geoid separation, m
//!  4,5 longitude, E/W      (N A D P R F E M S), e.g. "AAN"              11 age of DGPS data, s
//!                        7 satellites used    8 HDOP                    12 DGPS station id
//!                                                                       13 nav status (4.1+)
//! ```
//! The `nmea` crate 0.8 rejects mode strings of more than two letters, such
//! as the common "AAN" (§3); this reads up to eight.
//! Reference: <https://gpsd.gitlab.io/gpsd/NMEA.html#_gns_fix_data>.

use super::coords::Axis;
use super::modes::{ModeString, NavStatus};
use super::reader::{FieldCount, Reader};
use super::talker::Talker;
use super::time::Time;
use super::writer::SentenceWriter;
use super::Error;

/// A GNS sentence.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Gns {
    /// Who sent it.
    pub talker: Talker,
    /// Field 1.
    pub time: Option<Time>,
    /// Fields 2–3, degrees, north positive.
    pub lat_deg: Option<f64>,
    /// Fields 4–5, degrees, east positive.
    pub lon_deg: Option<f64>,
    /// Field 6.
    pub mode: Option<ModeString>,
    /// Field 7.
    pub satellites: Option<u8>,
    /// Field 8.
    pub hdop: Option<f64>,
    /// Field 9.
    pub altitude_m: Option<f64>,
    /// Field 10.
    pub geoid_separation_m: Option<f64>,
    /// Field 11.
    pub dgps_age_s: Option<f64>,
    /// Field 12.
    pub dgps_station: Option<u16>,
    /// Field 13 (NMEA 4.1+).
    pub nav_status: Option<NavStatus>,
}

impl Gns {
    /// Fewest and most fields accepted under [`FieldCount::Strict`].
    pub const FIELDS: (usize, usize) = (12, 13);

    /// An empty GNS from `talker` (every field `None`).
    pub fn new(talker: Talker) -> Gns {
        Gns {
            talker,
            time: None,
            lat_deg: None,
            lon_deg: None,
            mode: None,
            satellites: None,
            hdop: None,
            altitude_m: None,
            geoid_separation_m: None,
            dgps_age_s: None,
            dgps_station: None,
            nav_status: None,
        }
    }

    pub(crate) fn decode(
        talker: Talker,
        data: Option<&[u8]>,
        count: FieldCount,
    ) -> Result<Gns, Error> {
        let mut r = Reader::new("GNS", data);
        let g = Gns {
            talker,
            time: r.time(),
            lat_deg: r.coord("latitude", Axis::Lat),
            lon_deg: r.coord("longitude", Axis::Lon),
            mode: {
                let f = r.raw();
                let m = ModeString::parse(f);
                if m.is_none() && !f.is_empty() {
                    r.fail("mode string");
                }
                m
            },
            satellites: r.uint("satellites used", 255).map(|v| v as u8),
            hdop: r.f64("HDOP"),
            altitude_m: r.f64("altitude"),
            geoid_separation_m: r.f64("geoid separation"),
            dgps_age_s: r.f64("DGPS age"),
            dgps_station: r.uint("DGPS station", 9999).map(|v| v as u16),
            nav_status: r.letter("navigational status", NavStatus::from_byte),
        };
        r.finish(count, Self::FIELDS.0, Self::FIELDS.1)?;
        Ok(g)
    }

    /// Append the sentence (checksum and CRLF included).
    pub fn encode(&self, out: &mut Vec<u8>) {
        let mut w = SentenceWriter::standard(out, self.talker, "GNS");
        w.time(self.time);
        w.coord(self.lat_deg, Axis::Lat);
        w.coord(self.lon_deg, Axis::Lon);
        w.raw_fields(self.mode.as_ref().map_or(&[], ModeString::as_bytes));
        w.uint(self.satellites.map(u64::from), 2);
        w.f64(self.hdop);
        w.f64(self.altitude_m);
        w.f64(self.geoid_separation_m);
        w.f64(self.dgps_age_s);
        w.uint(self.dgps_station.map(u64::from), 4);
        if let Some(s) = self.nav_status {
            w.letter(Some(s.as_byte()));
        }
        w.finish();
    }

    /// Whether this is a navigation fix: some constellation with a real fix
    /// (the `nmea` crate's rule) and a position.
    pub fn is_fix(&self) -> bool {
        self.mode.is_some_and(|m| m.is_valid()) && self.lat_deg.is_some() && self.lon_deg.is_some()
    }
}

#[cfg(test)]
mod tests {
    use super::super::modes::FaaMode;
    use super::super::testutil::{decode, encode, line, reject};
    use super::super::Sentence;
    use super::*;

    #[test]
    fn golden() {
        let Sentence::Gns(g) =
            decode("$GNGNS,014035.00,4332.69262,S,17235.48549,E,RR,13,0.9,25.63,11.24,,*70")
        else {
            panic!("not GNS")
        };
        assert!(g.lat_deg.unwrap() < 0.0 && g.lon_deg.unwrap() > 172.0);
        assert_eq!(g.mode.unwrap().as_str(), "RR");
        assert_eq!(
            (g.satellites, g.hdop, g.altitude_m),
            (Some(13), Some(0.9), Some(25.63))
        );
        assert_eq!(
            (g.dgps_age_s, g.dgps_station, g.nav_status),
            (None, None, None)
        );
        assert!(g.is_fix());
        assert_eq!(
            encode(&Sentence::Gns(g)),
            line("GNGNS,014035.00,4332.692620,S,17235.485490,E,RR,13,0.9,25.63,11.24,,")
        );
    }

    #[test]
    fn mode_string_with_no_fix_letters() {
        // The spec's real-world "AAN" (the `nmea` crate rejects it).
        let s = line("GNGNS,120000.00,4807.038,N,01131.000,E,AAN,08,0.9,545.4,46.9,,,V");
        let Sentence::Gns(g) = decode(&s) else {
            panic!("not GNS")
        };
        assert_eq!(
            g.mode.unwrap().modes().collect::<Vec<_>>(),
            [FaaMode::Autonomous, FaaMode::Autonomous, FaaMode::NoFix]
        );
        assert_eq!(g.nav_status, Some(NavStatus::NotValid));
        assert!(g.is_fix());
        let Sentence::Gns(g) = decode(&line("GNGNS,120000.00,,,,,NNN,00,,,,,")) else {
            panic!("not GNS")
        };
        assert!(!g.is_fix());
        assert_eq!(
            reject(&line("GNGNS,120000.00,,,,,AXN,00,,,,,")),
            Error::BadField {
                sentence: "GNS",
                index: 6,
                name: "mode string"
            }
        );
    }
}
