//! ZDA: UTC time and date, and the local time zone (platforms spec §3).
//!
//! ```text
//!        1         2  3  4    5   6
//!        |         |  |  |    |   |
//! $--ZDA,hhmmss.ss,xx,xx,xxxx,xx,xx*hh
//!
//!  1 UTC time   2 day   3 month   4 year (four digits)
//!  5 local zone hours (-13..13)   6 local zone minutes (the sign of the hours applies)
//! ```
//! Reference: <https://gpsd.gitlab.io/gpsd/NMEA.html#_zda_time_date_utc_day_month_year_and_local_time_zone>.

use super::reader::{FieldCount, Reader};
use super::talker::Talker;
use super::time::{Date, Time};
use super::writer::SentenceWriter;
use super::Error;

/// A ZDA sentence.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Zda {
    /// Who sent it.
    pub talker: Talker,
    /// Field 1.
    pub time: Option<Time>,
    /// Field 2, 1–31.
    pub day: Option<u8>,
    /// Field 3, 1–12.
    pub month: Option<u8>,
    /// Field 4.
    pub year: Option<u16>,
    /// Field 5: local time = UTC + this many hours (read within ±14).
    pub zone_hours: Option<i8>,
    /// Field 6: and this many minutes (read within ±59).
    pub zone_minutes: Option<i8>,
}

impl Zda {
    /// Fewest and most fields accepted under [`FieldCount::Strict`].
    pub const FIELDS: (usize, usize) = (6, 6);

    pub(crate) fn decode(
        talker: Talker,
        data: Option<&[u8]>,
        count: FieldCount,
    ) -> Result<Zda, Error> {
        let mut r = Reader::new("ZDA", data);
        let z = Zda {
            talker,
            time: r.time(),
            day: r.int("day", 1..=31).map(|v| v as u8),
            month: r.int("month", 1..=12).map(|v| v as u8),
            year: r.uint("year", 9999).map(|v| v as u16),
            zone_hours: r.int("local zone hours", -14..=14).map(|v| v as i8),
            zone_minutes: r.int("local zone minutes", -59..=59).map(|v| v as i8),
        };
        r.finish(count, Self::FIELDS.0, Self::FIELDS.1)?;
        Ok(z)
    }

    /// Append the sentence (checksum and CRLF included).
    pub fn encode(&self, out: &mut Vec<u8>) {
        let mut w = SentenceWriter::standard(out, self.talker, "ZDA");
        w.time(self.time);
        w.uint(self.day.map(u64::from), 2);
        w.uint(self.month.map(u64::from), 2);
        w.uint(self.year.map(u64::from), 4);
        w.int(self.zone_hours.map(i64::from), 2);
        w.int(self.zone_minutes.map(i64::from), 2);
        w.finish();
    }

    /// The local zone as minutes east of UTC: the minutes take the sign of
    /// the hours (`-05,30` is UTC−5:30, as the `nmea` crate reads it); `None`
    /// if both fields are empty.
    pub fn zone_offset_min(&self) -> Option<i32> {
        if self.zone_hours.is_none() && self.zone_minutes.is_none() {
            return None;
        }
        let h = i32::from(self.zone_hours.unwrap_or(0));
        let m = i32::from(self.zone_minutes.unwrap_or(0));
        Some(match h.signum() {
            -1 => h * 60 - m.abs(),
            1 => h * 60 + m.abs(),
            _ => m,
        })
    }

    /// The date, when all three parts are present and in range.
    pub fn date(&self) -> Option<Date> {
        Date::new(self.year?, self.month?, self.day?)
    }
}

#[cfg(test)]
mod tests {
    use super::super::testutil::{decode, encode, line, reject};
    use super::super::Sentence;
    use super::*;

    #[test]
    fn golden() {
        let Sentence::Zda(z) = decode("$GPZDA,201530.00,04,07,2002,00,00*60") else {
            panic!("not ZDA")
        };
        assert_eq!(z.time, Time::new(20, 15, 30, 0));
        assert_eq!(z.date(), Date::new(2002, 7, 4));
        assert_eq!((z.zone_hours, z.zone_minutes), (Some(0), Some(0)));
        assert_eq!(
            encode(&Sentence::Zda(z)),
            "$GPZDA,201530.00,04,07,2002,00,00*60\r\n"
        );
        let Sentence::Zda(z) = decode(&line("GNZDA,010203.5,1,1,2026,-05,30")) else {
            panic!("not ZDA")
        };
        assert_eq!(
            (z.day, z.zone_hours, z.zone_minutes),
            (Some(1), Some(-5), Some(30))
        );
        assert_eq!(
            encode(&Sentence::Zda(z)),
            line("GNZDA,010203.50,01,01,2026,-05,30")
        );
        let Sentence::Zda(z) = decode(&line("GNZDA,,,,,,")) else {
            panic!("not ZDA")
        };
        assert_eq!((z.time, z.date(), z.zone_offset_min()), (None, None, None));
        assert_eq!(
            reject(&line("GNZDA,010203,1,13,2026,,")),
            Error::BadField {
                sentence: "ZDA",
                index: 3,
                name: "month"
            }
        );
    }
}
