//! Reading the fields of a typed sentence one by one, with the field-count
//! switch (platforms spec §3, §1a).
//!
//! Sentence versions differ in length (RMC has 11 fields in NMEA 2.2, 12 in
//! 2.3 and 13 in 4.1), so each typed sentence declares the fewest and most
//! fields it accepts. [`FieldCount::Strict`] rejects a line outside that
//! range; [`FieldCount::Lenient`] reads missing trailing fields as empty and
//! ignores extra ones. This is a separate switch from the checksum policy:
//! iM300 ties the two together, and the spec asks for them apart (§1a).

use super::coords::{parse_coord, Axis};
use super::number::{parse_f64, parse_i32, parse_u32};
use super::time::{Date, Time};
use super::Error;

/// How strictly a typed sentence's number of fields is checked.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum FieldCount {
    /// The line must have between the sentence's fewest and most fields.
    #[default]
    Strict,
    /// Missing trailing fields read as empty; extra fields are ignored.
    Lenient,
}

/// A cursor over a sentence's fields that turns each into a typed value.
pub(crate) struct Reader<'a> {
    rest: Option<&'a [u8]>,
    /// Fields taken so far, present or not (1-based index of the last one).
    index: usize,
    /// Fields taken that were on the line.
    present: usize,
    sentence: &'static str,
}

impl<'a> Reader<'a> {
    pub(crate) fn new(sentence: &'static str, data: Option<&'a str>) -> Reader<'a> {
        Reader {
            rest: data.map(str::as_bytes),
            index: 0,
            present: 0,
            sentence,
        }
    }

    /// The next field's bytes (empty past the end).
    pub(crate) fn raw(&mut self) -> &'a [u8] {
        self.index += 1;
        let Some(r) = self.rest else {
            return b"";
        };
        self.present += 1;
        match r.iter().position(|&b| b == b',') {
            Some(i) => {
                self.rest = Some(&r[i + 1..]);
                &r[..i]
            }
            None => {
                self.rest = None;
                r
            }
        }
    }

    fn bad(&self, name: &'static str) -> Error {
        self.bad_at(self.index, name)
    }

    fn bad_at(&self, index: usize, name: &'static str) -> Error {
        Error::BadField {
            sentence: self.sentence,
            index,
            name,
        }
    }

    /// A field that is read past without interpretation (unit letters).
    pub(crate) fn skip(&mut self) {
        self.raw();
    }

    /// A decimal number.
    pub(crate) fn f64(&mut self, name: &'static str) -> Result<Option<f64>, Error> {
        let f = self.raw();
        if f.is_empty() {
            return Ok(None);
        }
        parse_f64(f).map(Some).ok_or_else(|| self.bad(name))
    }

    /// An unsigned integer no larger than `max`.
    pub(crate) fn uint(&mut self, name: &'static str, max: u32) -> Result<Option<u32>, Error> {
        let f = self.raw();
        if f.is_empty() {
            return Ok(None);
        }
        match parse_u32(f) {
            Some(v) if v <= max => Ok(Some(v)),
            _ => Err(self.bad(name)),
        }
    }

    /// A signed integer within `range`.
    pub(crate) fn int(
        &mut self,
        name: &'static str,
        range: std::ops::RangeInclusive<i32>,
    ) -> Result<Option<i32>, Error> {
        let f = self.raw();
        if f.is_empty() {
            return Ok(None);
        }
        match parse_i32(f) {
            Some(v) if range.contains(&v) => Ok(Some(v)),
            _ => Err(self.bad(name)),
        }
    }

    /// A one-letter field.
    pub(crate) fn letter<T>(
        &mut self,
        name: &'static str,
        from: fn(u8) -> Option<T>,
    ) -> Result<Option<T>, Error> {
        match self.raw() {
            [] => Ok(None),
            [b] => from(*b).map(Some).ok_or_else(|| self.bad(name)),
            _ => Err(self.bad(name)),
        }
    }

    /// A coordinate and its hemisphere (two fields); errors name the value field.
    pub(crate) fn coord(&mut self, name: &'static str, axis: Axis) -> Result<Option<f64>, Error> {
        let value = self.raw();
        let at = self.index;
        let hemi = self.raw();
        parse_coord(value, hemi, axis).map_err(|()| self.bad_at(at, name))
    }

    /// A magnitude and its direction letter (two fields), `pos` positive and
    /// `neg` negative. A magnitude of zero needs no direction.
    pub(crate) fn signed(
        &mut self,
        name: &'static str,
        pos: u8,
        neg: u8,
    ) -> Result<Option<f64>, Error> {
        let value = self.raw();
        let at = self.index;
        let dir = self.raw();
        if value.is_empty() {
            return if dir.len() <= 1 {
                Ok(None)
            } else {
                Err(self.bad_at(at, name))
            };
        }
        let v = parse_f64(value)
            .filter(|v| *v >= 0.0)
            .ok_or_else(|| self.bad_at(at, name))?;
        match dir {
            [d] if *d == pos => Ok(Some(v)),
            [d] if *d == neg => Ok(Some(-v)),
            [] if v == 0.0 => Ok(Some(v)),
            _ => Err(self.bad_at(at, name)),
        }
    }

    /// A `hhmmss.ss` UTC time.
    pub(crate) fn time(&mut self) -> Result<Option<Time>, Error> {
        let f = self.raw();
        if f.is_empty() {
            return Ok(None);
        }
        Time::parse(f).map(Some).ok_or_else(|| self.bad("UTC time"))
    }

    /// A `ddmmyy` date.
    pub(crate) fn date(&mut self) -> Result<Option<Date>, Error> {
        let f = self.raw();
        if f.is_empty() {
            return Ok(None);
        }
        Date::parse_ddmmyy(f).map_err(|()| self.bad("date"))
    }

    /// Check the number of fields (see [`FieldCount`]).
    pub(crate) fn finish(self, count: FieldCount, min: usize, max: usize) -> Result<(), Error> {
        if count == FieldCount::Lenient {
            return Ok(());
        }
        let extra = self
            .rest
            .map_or(0, |r| 1 + r.iter().filter(|&&b| b == b',').count());
        let found = self.present + extra;
        if found < min || found > max {
            return Err(Error::FieldCount {
                sentence: self.sentence,
                found,
                min,
                max,
            });
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn counts() {
        let mut r = Reader::new("XYZ", Some("1,2"));
        assert_eq!(r.uint("a", 9).unwrap(), Some(1));
        assert_eq!(r.uint("b", 9).unwrap(), Some(2));
        assert_eq!(r.uint("c", 9).unwrap(), None);
        assert_eq!(
            r.finish(FieldCount::Strict, 3, 3),
            Err(Error::FieldCount {
                sentence: "XYZ",
                found: 2,
                min: 3,
                max: 3
            })
        );
        let mut r = Reader::new("XYZ", Some("1,2,3,4"));
        r.skip();
        assert_eq!(
            r.finish(FieldCount::Strict, 1, 2),
            Err(Error::FieldCount {
                sentence: "XYZ",
                found: 4,
                min: 1,
                max: 2
            })
        );
        let mut r = Reader::new("XYZ", Some("1,2,3,4"));
        r.skip();
        assert!(r.finish(FieldCount::Lenient, 1, 2).is_ok());
        assert!(Reader::new("XYZ", None)
            .finish(FieldCount::Strict, 0, 0)
            .is_ok());
    }

    #[test]
    fn field_errors_name_the_field() {
        let mut r = Reader::new("GGA", Some("x,4807.0,Q"));
        assert_eq!(
            r.f64("hdop"),
            Err(Error::BadField {
                sentence: "GGA",
                index: 1,
                name: "hdop"
            })
        );
        assert_eq!(
            r.coord("latitude", Axis::Lat),
            Err(Error::BadField {
                sentence: "GGA",
                index: 2,
                name: "latitude"
            })
        );
    }

    #[test]
    fn signed_values() {
        let s = |t: &'static str| Reader::new("T", Some(t)).signed("v", b'E', b'W');
        assert_eq!(s("3.1,E"), Ok(Some(3.1)));
        assert_eq!(s("3.1,W"), Ok(Some(-3.1)));
        assert_eq!(s(","), Ok(None));
        assert_eq!(s(",E"), Ok(None));
        assert_eq!(s("0.0,"), Ok(Some(0.0)));
        assert!(s("3.1,").is_err());
        assert!(s("3.1,N").is_err());
        assert!(s("-3.1,E").is_err());
        assert!(s(",EW").is_err());
    }
}
