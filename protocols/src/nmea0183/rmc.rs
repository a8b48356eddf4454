//! RMC: recommended minimum GNSS data — time, status, position, speed,
//! course, date (platforms spec §3).
//!
//! ```text
//!        1         2 3       4 5        6 7   8   9      10  11 12 13
//!        |         | |       | |        | |   |   |      |   |  |  |
//! $--RMC,hhmmss.ss,A,ddmm.mm,a,dddmm.mm,a,x.x,x.x,ddmmyy,x.x,a,m,s*hh
//!
//!  1 UTC time           7 speed over ground, knots     10,11 magnetic variation, E/W
//!  2 status A/V         8 course over ground, ° true   12 FAA mode (NMEA 2.3+)
//!  3,4 latitude, N/S    9 date                         13 navigational status (4.1+)
//!  5,6 longitude, E/W
//! ```
//! 11 fields before NMEA 2.3, 12 from 2.3, 13 from 4.1; the encoder writes
//! as many as the optional fields need.
//! Reference: <https://gpsd.gitlab.io/gpsd/NMEA.html#_rmc_recommended_minimum_navigation_information>.

use super::coords::Axis;
use super::modes::{FaaMode, NavStatus, Status};
use super::reader::{FieldCount, Reader};
use super::talker::Talker;
use super::time::{Date, Time};
use super::writer::SentenceWriter;
use super::Error;

/// An RMC sentence.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Rmc {
    /// Who sent it.
    pub talker: Talker,
    /// Field 1.
    pub time: Option<Time>,
    /// Field 2.
    pub status: Option<Status>,
    /// Fields 3–4, degrees, north positive.
    pub lat_deg: Option<f64>,
    /// Fields 5–6, degrees, east positive.
    pub lon_deg: Option<f64>,
    /// Field 7.
    pub sog_kn: Option<f64>,
    /// Field 8, degrees true.
    pub cog_deg: Option<f64>,
    /// Field 9.
    pub date: Option<Date>,
    /// Fields 10–11, degrees, east positive.
    pub magnetic_variation_deg: Option<f64>,
    /// Field 12 (NMEA 2.3+).
    pub mode: Option<FaaMode>,
    /// Field 13 (NMEA 4.1+).
    pub nav_status: Option<NavStatus>,
}

impl Rmc {
    /// Fewest and most fields accepted under [`FieldCount::Strict`].
    pub const FIELDS: (usize, usize) = (11, 13);

    /// An empty RMC from `talker` (every field `None`).
    pub fn new(talker: Talker) -> Rmc {
        Rmc {
            talker,
            time: None,
            status: None,
            lat_deg: None,
            lon_deg: None,
            sog_kn: None,
            cog_deg: None,
            date: None,
            magnetic_variation_deg: None,
            mode: None,
            nav_status: None,
        }
    }

    pub(crate) fn decode(
        talker: Talker,
        data: Option<&[u8]>,
        count: FieldCount,
    ) -> Result<Rmc, Error> {
        let mut r = Reader::new("RMC", data);
        let m = Rmc {
            talker,
            time: r.time(),
            status: r.letter("status", Status::from_byte),
            lat_deg: r.coord("latitude", Axis::Lat),
            lon_deg: r.coord("longitude", Axis::Lon),
            sog_kn: r.f64("speed over ground"),
            cog_deg: r.f64("course over ground"),
            date: r.date(),
            magnetic_variation_deg: r.signed("magnetic variation", b'E', b'W'),
            mode: r.letter("mode", FaaMode::from_byte),
            nav_status: r.letter("navigational status", NavStatus::from_byte),
        };
        r.finish(count, Self::FIELDS.0, Self::FIELDS.1)?;
        Ok(m)
    }

    /// Append the sentence (checksum and CRLF included).
    pub fn encode(&self, out: &mut Vec<u8>) {
        let mut w = SentenceWriter::standard(out, self.talker, "RMC");
        w.time(self.time);
        w.letter(self.status.map(Status::as_byte));
        w.coord(self.lat_deg, Axis::Lat);
        w.coord(self.lon_deg, Axis::Lon);
        w.f64(self.sog_kn);
        w.f64(self.cog_deg);
        w.date(self.date);
        w.signed(self.magnetic_variation_deg, b'E', b'W');
        if self.mode.is_some() || self.nav_status.is_some() {
            w.letter(self.mode.map(FaaMode::as_byte));
        }
        if self.nav_status.is_some() {
            w.letter(self.nav_status.map(NavStatus::as_byte));
        }
        w.finish();
    }

    /// Whether this is a navigation fix: status `A`, a position, and no mode
    /// that says otherwise (`N`, `E`, `M`, `S`).
    pub fn is_fix(&self) -> bool {
        self.status == Some(Status::Valid)
            && self.mode.is_none_or(FaaMode::is_valid)
            && self.lat_deg.is_some()
            && self.lon_deg.is_some()
    }
}

#[cfg(test)]
mod tests {
    use super::super::testutil::{decode, encode, line, reject};
    use super::super::Sentence;
    use super::*;

    #[test]
    fn golden_nmea_2_2() {
        let Sentence::Rmc(m) =
            decode("$GPRMC,123519,A,4807.038,N,01131.000,E,022.4,084.4,230394,003.1,W*6A")
        else {
            panic!("not RMC")
        };
        assert_eq!(m.time, Time::new(12, 35, 19, 0));
        assert_eq!(m.status, Some(Status::Valid));
        assert_eq!((m.sog_kn, m.cog_deg), (Some(22.4), Some(84.4)));
        assert_eq!(m.date, Date::new(1994, 3, 23));
        assert_eq!(m.magnetic_variation_deg, Some(-3.1));
        assert_eq!((m.mode, m.nav_status), (None, None));
        assert!(m.is_fix());
        assert_eq!(
            encode(&Sentence::Rmc(m)),
            line("GPRMC,123519.00,A,4807.038000,N,01131.000000,E,22.4,84.4,230394,3.1,W")
        );
    }

    #[test]
    fn golden_nmea_2_3_and_4_1() {
        let Sentence::Rmc(m) =
            decode("$GNRMC,001031.00,A,4404.13993,N,12118.86023,W,0.146,,100117,,,A*7B")
        else {
            panic!("not RMC")
        };
        assert_eq!((m.cog_deg, m.magnetic_variation_deg), (None, None));
        assert_eq!(m.mode, Some(FaaMode::Autonomous));
        assert_eq!(m.date, Date::new(2017, 1, 10));
        let s = line("GNRMC,001031.00,A,4404.13993,N,12118.86023,W,0.146,,100117,,,D,S");
        let Sentence::Rmc(m) = decode(&s) else {
            panic!("not RMC")
        };
        assert_eq!(
            (m.mode, m.nav_status),
            (Some(FaaMode::Differential), Some(NavStatus::Safe))
        );
        let again = encode(&Sentence::Rmc(m));
        assert!(again.ends_with(&format!(",,100117,,,D,S*{}", &again[again.len() - 4..])));
    }

    #[test]
    fn void_and_not_a_fix() {
        let Sentence::Rmc(m) = decode(&line("GPRMC,,V,,,,,,,,,,N")) else {
            panic!("not RMC")
        };
        assert_eq!(m.status, Some(Status::Invalid));
        assert!(!m.is_fix());
        let Sentence::Rmc(m) = decode(&line("GPRMC,010203,A,4807.038,N,01131.000,E,,,,,,E")) else {
            panic!("not RMC")
        };
        assert!(!m.is_fix(), "dead reckoning is not a fix");
        assert_eq!(
            reject(&line("GPRMC,123519,X,4807.038,N,01131.000,E,,,,,")),
            Error::BadField {
                sentence: "RMC",
                index: 2,
                name: "status"
            }
        );
        assert_eq!(
            reject(&line("GPRMC,123519,A,4807.038,N,01131.000,E,,,320394,,")),
            Error::BadField {
                sentence: "RMC",
                index: 9,
                name: "date"
            }
        );
    }
}
