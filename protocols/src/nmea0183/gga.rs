//! GGA: GNSS fix data — time, position, fix quality (platforms spec §3).
//!
//! ```text
//!        1         2       3 4        5 6 7  8   9   10 11  12 13  14
//!        |         |       | |        | | |  |   |   |  |   |  |   |
//! $--GGA,hhmmss.ss,ddmm.mm,a,dddmm.mm,a,x,xx,x.x,x.x,M,x.x,M,x.x,xxxx*hh
//!
//!  1 UTC time            6 fix quality (0 none, 1 GPS, 2 DGPS, 4 RTK fixed, 5 RTK float, 6 DR)
//!  2,3 latitude, N/S     7 satellites used          10, 12 unit M (metres)
//!  4,5 longitude, E/W    8 HDOP                     13 age of DGPS data, s
//!                        9 altitude above MSL, m    14 DGPS station id
//!                       11 geoid separation, m
//! ```
//! Reference: gpsd's "NMEA 0183 revealed", GGA
//! (<https://gpsd.gitlab.io/gpsd/NMEA.html#_gga_global_positioning_system_fix_data>).

use super::coords::Axis;
use super::modes::GgaQuality;
use super::reader::{FieldCount, Reader};
use super::talker::Talker;
use super::time::Time;
use super::writer::SentenceWriter;
use super::Error;

/// A GGA sentence.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Gga {
    /// Who sent it.
    pub talker: Talker,
    /// Field 1.
    pub time: Option<Time>,
    /// Fields 2–3, degrees, north positive.
    pub lat_deg: Option<f64>,
    /// Fields 4–5, degrees, east positive.
    pub lon_deg: Option<f64>,
    /// Field 6.
    pub quality: Option<GgaQuality>,
    /// Field 7.
    pub satellites: Option<u8>,
    /// Field 8.
    pub hdop: Option<f64>,
    /// Field 9 (unit in field 10).
    pub altitude_m: Option<f64>,
    /// Field 11 (unit in field 12): geoid height above the WGS-84 ellipsoid.
    pub geoid_separation_m: Option<f64>,
    /// Field 13.
    pub dgps_age_s: Option<f64>,
    /// Field 14.
    pub dgps_station: Option<u16>,
}

impl Gga {
    /// Fewest and most fields accepted under [`FieldCount::Strict`].
    pub const FIELDS: (usize, usize) = (14, 14);

    /// An empty GGA from `talker` (every field `None`).
    pub fn new(talker: Talker) -> Gga {
        Gga {
            talker,
            time: None,
            lat_deg: None,
            lon_deg: None,
            quality: None,
            satellites: None,
            hdop: None,
            altitude_m: None,
            geoid_separation_m: None,
            dgps_age_s: None,
            dgps_station: None,
        }
    }

    pub(crate) fn decode(
        talker: Talker,
        data: Option<&[u8]>,
        count: FieldCount,
    ) -> Result<Gga, Error> {
        let mut r = Reader::new("GGA", data);
        let g = Gga {
            talker,
            time: r.time(),
            lat_deg: r.coord("latitude", Axis::Lat),
            lon_deg: r.coord("longitude", Axis::Lon),
            quality: r.letter("fix quality", GgaQuality::from_byte),
            satellites: r.uint("satellites used", 255).map(|v| v as u8),
            hdop: r.f64("HDOP"),
            altitude_m: {
                let v = r.f64("altitude");
                r.skip();
                v
            },
            geoid_separation_m: {
                let v = r.f64("geoid separation");
                r.skip();
                v
            },
            dgps_age_s: r.f64("DGPS age"),
            dgps_station: r.uint("DGPS station", 9999).map(|v| v as u16),
        };
        r.finish(count, Self::FIELDS.0, Self::FIELDS.1)?;
        Ok(g)
    }

    /// Append the sentence (checksum and CRLF included).
    pub fn encode(&self, out: &mut Vec<u8>) {
        let mut w = SentenceWriter::standard(out, self.talker, "GGA");
        w.time(self.time);
        w.coord(self.lat_deg, Axis::Lat);
        w.coord(self.lon_deg, Axis::Lon);
        w.letter(self.quality.map(GgaQuality::as_byte));
        w.uint(self.satellites.map(u64::from), 2);
        w.f64(self.hdop);
        w.f64(self.altitude_m);
        w.letter(self.altitude_m.map(|_| b'M'));
        w.f64(self.geoid_separation_m);
        w.letter(self.geoid_separation_m.map(|_| b'M'));
        w.f64(self.dgps_age_s);
        w.uint(self.dgps_station.map(u64::from), 4);
        w.finish();
    }

    /// Whether this is a navigation fix: a valid quality (1–5) and a position.
    pub fn is_fix(&self) -> bool {
        self.quality.is_some_and(GgaQuality::is_valid)
            && self.lat_deg.is_some()
            && self.lon_deg.is_some()
    }
}

#[cfg(test)]
mod tests {
    use super::super::testutil::{decode, encode, line};
    use super::super::Sentence;
    use super::*;

    #[test]
    fn golden() {
        let Sentence::Gga(g) =
            decode("$GPGGA,123519,4807.038,N,01131.000,E,1,08,0.9,545.4,M,46.9,M,,*47")
        else {
            panic!("not GGA")
        };
        assert_eq!(g.talker, Talker::GP);
        assert_eq!(g.time, Time::new(12, 35, 19, 0));
        assert!((g.lat_deg.unwrap() - (48.0 + 7.038 / 60.0)).abs() < 1e-12);
        assert!((g.lon_deg.unwrap() - (11.0 + 31.0 / 60.0)).abs() < 1e-12);
        assert_eq!(g.quality, Some(GgaQuality::Gps));
        assert_eq!((g.satellites, g.hdop), (Some(8), Some(0.9)));
        assert_eq!(
            (g.altitude_m, g.geoid_separation_m),
            (Some(545.4), Some(46.9))
        );
        assert_eq!((g.dgps_age_s, g.dgps_station), (None, None));
        assert!(g.is_fix());
        assert_eq!(
            encode(&Sentence::Gga(g)),
            line("GPGGA,123519.00,4807.038000,N,01131.000000,E,1,08,0.9,545.4,M,46.9,M,,")
        );
    }

    #[test]
    fn no_fix_and_empty_fields() {
        let Sentence::Gga(g) = decode(&line("GNGGA,,,,,,0,00,99.99,,,,,,")) else {
            panic!("not GGA")
        };
        assert_eq!((g.time, g.lat_deg, g.lon_deg), (None, None, None));
        assert_eq!(g.quality, Some(GgaQuality::Invalid));
        assert_eq!(
            (g.satellites, g.hdop, g.altitude_m),
            (Some(0), Some(99.99), None)
        );
        assert!(!g.is_fix());
        assert_eq!(
            encode(&Sentence::Gga(g)),
            line("GNGGA,,,,,,0,00,99.99,,,,,,")
        );
    }

    #[test]
    fn rtk_with_station_and_unpadded_sats() {
        let Sentence::Gga(g) =
            decode("$GPGGA,092750.000,5321.6802,N,00630.3372,W,1,8,1.03,61.7,M,55.2,M,,*76")
        else {
            panic!("not GGA")
        };
        assert!(g.lon_deg.unwrap() < 0.0);
        assert_eq!(g.satellites, Some(8));
        let Sentence::Gga(g) = decode(&line(
            "GPGGA,120000.00,4807.038,N,01131.000,E,4,12,0.6,545.4,M,46.9,M,1.2,0031",
        )) else {
            panic!("not GGA")
        };
        assert_eq!(
            (g.quality, g.dgps_age_s, g.dgps_station),
            (Some(GgaQuality::FixedRtk), Some(1.2), Some(31))
        );
    }

    #[test]
    fn bad_fields() {
        use super::super::testutil::reject;
        assert_eq!(
            reject(&line(
                "GPGGA,123519,4807.038,N,01131.000,E,9,08,0.9,545.4,M,46.9,M,,"
            )),
            Error::BadField {
                sentence: "GGA",
                index: 6,
                name: "fix quality"
            }
        );
        assert_eq!(
            reject(&line(
                "GPGGA,123519,4807.038,X,01131.000,E,1,08,0.9,545.4,M,46.9,M,,"
            )),
            Error::BadField {
                sentence: "GGA",
                index: 2,
                name: "latitude"
            }
        );
        assert_eq!(
            reject(&line(
                "GPGGA,123519,4807.038,N,01131.000,E,1,08,0.9,545.4,M,46.9,M"
            )),
            Error::FieldCount {
                sentence: "GGA",
                found: 12,
                min: 14,
                max: 14
            }
        );
    }
}
