//! UTC time of day (`hhmmss.sss`) and date (`ddmmyy`) fields (platforms spec §3).
//!
//! ```text
//!   time  hhmmss[.s…]   123519.00  = 12:35:19.00   (also hmmss: 93000 = 09:30:00)
//!   date  ddmmyy        230394     = 23 March 1994 (two-digit year, pivot 1980)
//! ```
//! Reading is tolerant: any number of fraction digits (nanosecond resolution),
//! an unpadded hour or day (the digits are split from the right), a leap
//! second (`60`). Writing is canonical: padded, and as many fraction digits as
//! the value needs but at least two, so a time we write reads back exactly.

use super::number::{parse_u32, write_u64};

/// A UTC time of day.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash, Default)]
pub struct Time {
    /// Hour, 0–23.
    pub hour: u8,
    /// Minute, 0–59.
    pub minute: u8,
    /// Second, 0–60 (60 during a leap second).
    pub second: u8,
    /// Nanoseconds, below 1e9.
    pub nanos: u32,
}

impl Time {
    /// A time from its parts, if they are in range.
    pub fn new(hour: u8, minute: u8, second: u8, nanos: u32) -> Option<Time> {
        (hour < 24 && minute < 60 && second <= 60 && nanos < 1_000_000_000).then_some(Time {
            hour,
            minute,
            second,
            nanos,
        })
    }

    /// Seconds since midnight.
    pub fn seconds_of_day(&self) -> f64 {
        f64::from(
            u32::from(self.hour) * 3600 + u32::from(self.minute) * 60 + u32::from(self.second),
        ) + f64::from(self.nanos) * 1e-9
    }

    /// Read `hhmmss[.f…]` (or `hmmss[.f…]`).
    pub fn parse(s: &[u8]) -> Option<Time> {
        match Time::parse_prefix(s) {
            (t, n) if n == s.len() => t,
            _ => None,
        }
    }

    /// [`Time::parse`] of the digits and point at the start of `s`: the
    /// time and how many bytes were taken.
    #[inline]
    pub(crate) fn parse_prefix(s: &[u8]) -> (Option<Time>, usize) {
        let mut hms: u32 = 0;
        let mut i = 0;
        while i < s.len() {
            let c = s[i].wrapping_sub(b'0');
            if c > 9 {
                break;
            }
            hms = hms.wrapping_mul(10).wrapping_add(u32::from(c));
            i += 1;
        }
        let int_len = i;
        let mut nanos: u32 = 0;
        if i < s.len() && s[i] == b'.' {
            i += 1;
            let mut scale = 100_000_000;
            while i < s.len() {
                let c = s[i].wrapping_sub(b'0');
                if c > 9 {
                    break;
                }
                nanos += u32::from(c) * scale;
                scale /= 10;
                i += 1;
            }
        }
        if !(5..=6).contains(&int_len) {
            return (None, i);
        }
        let t = Time::new(
            (hms / 10_000) as u8,
            (hms / 100 % 100) as u8,
            (hms % 100) as u8,
            nanos,
        );
        (t, i)
    }

    /// Append `hhmmss.ff…` (without a comma).
    pub fn write(&self, out: &mut Vec<u8>) {
        write_u64(out, u64::from(self.hour), 2);
        write_u64(out, u64::from(self.minute), 2);
        write_u64(out, u64::from(self.second), 2);
        out.push(b'.');
        let mut digits = 9;
        let mut n = self.nanos;
        while digits > 2 && n % 10 == 0 {
            n /= 10;
            digits -= 1;
        }
        write_u64(out, u64::from(n), digits);
    }
}

/// A calendar date.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub struct Date {
    /// Full year.
    pub year: u16,
    /// Month, 1–12.
    pub month: u8,
    /// Day of the month, 1–31.
    pub day: u8,
}

impl Date {
    /// A date from its parts, if month and day are in range (the day is not
    /// checked against the month's length).
    pub fn new(year: u16, month: u8, day: u8) -> Option<Date> {
        ((1..=12).contains(&month) && (1..=31).contains(&day)).then_some(Date { year, month, day })
    }

    /// Read `ddmmyy` (or `dmmyy`); two-digit years 80–99 are 1980–1999 and
    /// 00–79 are 2000–2079 (the GPS epoch is 1980). The all-zero date
    /// `000000`, which some receivers send before they know the date, reads
    /// as `Ok(None)`.
    pub(crate) fn parse_ddmmyy(s: &[u8]) -> Result<Option<Date>, ()> {
        if !(5..=6).contains(&s.len()) {
            return Err(());
        }
        let v = parse_u32(s).ok_or(())?;
        if v == 0 {
            return Ok(None);
        }
        let yy = (v % 100) as u16;
        let year = if yy >= 80 { 1900 + yy } else { 2000 + yy };
        Date::new(year, (v / 100 % 100) as u8, (v / 10_000) as u8)
            .map(Some)
            .ok_or(())
    }

    /// Append `ddmmyy` (the year modulo 100).
    pub fn write_ddmmyy(&self, out: &mut Vec<u8>) {
        write_u64(out, u64::from(self.day), 2);
        write_u64(out, u64::from(self.month), 2);
        write_u64(out, u64::from(self.year % 100), 2);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn t(s: &str) -> Option<Time> {
        Time::parse(s.as_bytes())
    }

    fn w(x: Time) -> String {
        let mut v = Vec::new();
        x.write(&mut v);
        String::from_utf8(v).unwrap()
    }

    #[test]
    fn times() {
        assert_eq!(t("123519"), Time::new(12, 35, 19, 0));
        assert_eq!(t("123519."), Time::new(12, 35, 19, 0));
        assert_eq!(t("123519.5"), Time::new(12, 35, 19, 500_000_000));
        assert_eq!(t("000000.000"), Time::new(0, 0, 0, 0));
        assert_eq!(t("235960.25"), Time::new(23, 59, 60, 250_000_000));
        assert_eq!(t("93000.1"), Time::new(9, 30, 0, 100_000_000));
        assert_eq!(t("120000.1234567891234"), Time::new(12, 0, 0, 123_456_789));
        for bad in [
            "", "1234", "1234567", "246000", "126000", "123561", "12:35:19", "123519.x", "1235.19",
        ] {
            assert_eq!(t(bad), None, "{bad}");
        }
        assert_eq!(t("123519.25").unwrap().seconds_of_day(), 45319.25);
    }

    #[test]
    fn writes_times() {
        assert_eq!(w(Time::new(1, 2, 3, 0).unwrap()), "010203.00");
        assert_eq!(w(Time::new(1, 2, 3, 500_000_000).unwrap()), "010203.50");
        assert_eq!(w(Time::new(1, 2, 3, 123_000_000).unwrap()), "010203.123");
        assert_eq!(w(Time::new(1, 2, 3, 1).unwrap()), "010203.000000001");
        for n in [0, 1, 10, 120_000_000, 999_999_999] {
            let x = Time::new(23, 59, 60, n).unwrap();
            assert_eq!(t(&w(x)), Some(x));
        }
    }

    #[test]
    fn dates() {
        let d = |s: &str| Date::parse_ddmmyy(s.as_bytes());
        assert_eq!(d("230394"), Ok(Date::new(1994, 3, 23)));
        assert_eq!(d("010125"), Ok(Date::new(2025, 1, 1)));
        assert_eq!(d("10125"), Ok(Date::new(2025, 1, 1)));
        assert_eq!(d("311279"), Ok(Date::new(2079, 12, 31)));
        assert_eq!(d("000000"), Ok(None));
        for bad in [
            "", "0101", "3213 5", "011325", "000125", "320125", "1a0125", "0101250",
        ] {
            assert_eq!(d(bad), Err(()), "{bad}");
        }
        let mut v = Vec::new();
        Date::new(2007, 6, 5).unwrap().write_ddmmyy(&mut v);
        assert_eq!(v, b"050607");
    }
}
