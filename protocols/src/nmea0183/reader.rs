//! Reading the fields of a typed sentence one by one, with the field-count
//! switch (platforms spec §3, §1a).
//!
//! Sentence versions differ in length (RMC has 11 fields in NMEA 2.2, 12 in
//! 2.3 and 13 in 4.1), so each typed sentence declares the fewest and most
//! fields it accepts. [`FieldCount::Strict`] rejects a line outside that
//! range; [`FieldCount::Lenient`] reads missing trailing fields as empty and
//! ignores extra ones. This is a separate switch from the checksum policy:
//! iM300 ties the two together, and the spec asks for them apart (§1a).

use super::coords::{apply_hemisphere, parse_dm_prefix, Axis};
use super::number::{parse_f64, parse_f64_prefix, parse_i32, parse_u32_prefix};
use super::swar::find_byte;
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
///
/// A field that cannot be read yields `None` and records the error (the
/// first one wins); [`Reader::finish`] returns it. Sentences read every field
/// without a branch on errors, which keeps the hot path short.
pub(crate) struct Reader<'a> {
    /// The fields not taken yet (`None`: no field is left).
    rest: Option<&'a [u8]>,
    /// Fields taken so far, present or not (1-based index of the last one).
    index: usize,
    /// Fields taken that were on the line.
    present: usize,
    sentence: &'static str,
    error: Option<Error>,
}

impl<'a> Reader<'a> {
    pub(crate) fn new(sentence: &'static str, data: Option<&'a [u8]>) -> Reader<'a> {
        Reader {
            rest: data,
            index: 0,
            present: 0,
            sentence,
            error: None,
        }
    }

    /// The next field's bytes (empty past the end).
    pub(crate) fn raw(&mut self) -> &'a [u8] {
        self.index += 1;
        let Some(r) = self.rest else {
            return b"";
        };
        self.present += 1;
        match find_byte(r, b',') {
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

    /// Start the next field: the text from it to the end (`None` past the end).
    #[inline(always)]
    fn begin(&mut self) -> Option<&'a [u8]> {
        self.index += 1;
        let r = self.rest?;
        self.present += 1;
        Some(r)
    }

    /// End the field begun as `r` after a value parser took its first `n`
    /// bytes: `true` if the field ends there (comma or end of data);
    /// otherwise it holds more, which is skipped, and `false`.
    #[inline(always)]
    fn end(&mut self, r: &'a [u8], n: usize) -> bool {
        match r.get(n) {
            None => {
                self.rest = None;
                true
            }
            Some(b',') => {
                self.rest = Some(&r[n + 1..]);
                true
            }
            Some(_) => {
                self.rest = find_byte(&r[n..], b',').map(|j| &r[n + j + 1..]);
                false
            }
        }
    }

    /// The next field when it is empty or one byte long (unit letters,
    /// statuses, modes) without a search; longer fields take the general path.
    #[inline(always)]
    fn short(&mut self) -> &'a [u8] {
        let Some(r) = self.rest else {
            self.index += 1;
            return b"";
        };
        match r {
            [] | [_] => {
                self.index += 1;
                self.present += 1;
                self.rest = None;
                r
            }
            [b',', rest @ ..] => {
                self.index += 1;
                self.present += 1;
                self.rest = Some(rest);
                &r[..0]
            }
            [_, b',', rest @ ..] => {
                self.index += 1;
                self.present += 1;
                self.rest = Some(rest);
                &r[..1]
            }
            _ => self.raw(),
        }
    }

    /// Record that field `index` (`name`) is bad, unless an earlier one was.
    #[cold]
    fn fail_at(&mut self, index: usize, name: &'static str) {
        if self.error.is_none() {
            self.error = Some(Error::BadField {
                sentence: self.sentence,
                index,
                name,
            });
        }
    }

    /// Record that the last field taken (`name`) is bad.
    pub(crate) fn fail(&mut self, name: &'static str) {
        self.fail_at(self.index, name);
    }

    /// `Some(v)`, or record the field as bad. (Empty fields never get here.)
    fn check<T>(&mut self, v: Option<T>, name: &'static str) -> Option<T> {
        if v.is_none() {
            self.fail(name);
        }
        v
    }

    /// A field that is read past without interpretation (unit letters).
    pub(crate) fn skip(&mut self) {
        self.short();
    }

    /// A decimal number, parsed where it stands (no separate comma search).
    #[inline]
    pub(crate) fn f64(&mut self, name: &'static str) -> Option<f64> {
        let r = self.begin()?;
        let (v, n) = parse_f64_prefix(r);
        if !self.end(r, n) || (n > 0 && v.is_none()) {
            self.fail(name);
            return None;
        }
        v
    }

    /// An unsigned integer no larger than `max`.
    #[inline]
    pub(crate) fn uint(&mut self, name: &'static str, max: u32) -> Option<u32> {
        let r = self.begin()?;
        let (v, n) = parse_u32_prefix(r);
        let v = v.filter(|v| *v <= max);
        if !self.end(r, n) || (n > 0 && v.is_none()) {
            self.fail(name);
            return None;
        }
        v
    }

    /// A signed integer within `range`.
    pub(crate) fn int(
        &mut self,
        name: &'static str,
        range: std::ops::RangeInclusive<i32>,
    ) -> Option<i32> {
        let f = self.raw();
        if f.is_empty() {
            return None;
        }
        let v = parse_i32(f).filter(|v| range.contains(v));
        self.check(v, name)
    }

    /// A one-letter field.
    #[inline]
    pub(crate) fn letter<T>(&mut self, name: &'static str, from: fn(u8) -> Option<T>) -> Option<T> {
        let v = match self.short() {
            [] => return None,
            [b] => from(*b),
            _ => None,
        };
        self.check(v, name)
    }

    /// A coordinate and its hemisphere (two fields); errors name the value field.
    #[inline]
    pub(crate) fn coord(&mut self, name: &'static str, axis: Axis) -> Option<f64> {
        let Some(r) = self.begin() else {
            self.index += 1;
            return None;
        };
        let at = self.index;
        let (deg, n) = parse_dm_prefix(r, axis);
        let clean = self.end(r, n) && (n == 0 || deg.is_some());
        let hemi = self.short();
        match apply_hemisphere(deg, hemi, axis) {
            Ok(v) if clean => v,
            _ => {
                self.fail_at(at, name);
                None
            }
        }
    }

    /// A magnitude and its direction letter (two fields), `pos` positive and
    /// `neg` negative. A magnitude of zero needs no direction.
    pub(crate) fn signed(&mut self, name: &'static str, pos: u8, neg: u8) -> Option<f64> {
        let value = self.raw();
        let at = self.index;
        let dir = self.raw();
        let v = if value.is_empty() {
            if dir.len() <= 1 {
                return None;
            }
            None
        } else {
            match (parse_f64(value).filter(|v| *v >= 0.0), dir) {
                (Some(v), [d]) if *d == pos => Some(v),
                (Some(v), [d]) if *d == neg => Some(-v),
                (Some(v), []) if v == 0.0 => Some(v),
                _ => None,
            }
        };
        if v.is_none() {
            self.fail_at(at, name);
        }
        v
    }

    /// A `hhmmss.ss` UTC time.
    #[inline]
    pub(crate) fn time(&mut self) -> Option<Time> {
        let r = self.begin()?;
        let (t, n) = Time::parse_prefix(r);
        if !self.end(r, n) || (n > 0 && t.is_none()) {
            self.fail("UTC time");
            return None;
        }
        t
    }

    /// A `ddmmyy` date.
    pub(crate) fn date(&mut self) -> Option<Date> {
        let f = self.raw();
        if f.is_empty() {
            return None;
        }
        match Date::parse_ddmmyy(f) {
            Ok(d) => d,
            Err(()) => {
                self.fail("date");
                None
            }
        }
    }

    /// The first bad field, else the field count check (see [`FieldCount`]).
    pub(crate) fn finish(self, count: FieldCount, min: usize, max: usize) -> Result<(), Error> {
        if let Some(e) = self.error {
            return Err(e);
        }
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
        let mut r = Reader::new("XYZ", Some(b"1,2"));
        assert_eq!(r.uint("a", 9), Some(1));
        assert_eq!(r.uint("b", 9), Some(2));
        assert_eq!(r.uint("c", 9), None);
        assert_eq!(
            r.finish(FieldCount::Strict, 3, 3),
            Err(Error::FieldCount {
                sentence: "XYZ",
                found: 2,
                min: 3,
                max: 3
            })
        );
        let mut r = Reader::new("XYZ", Some(b"1,2,3,4"));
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
        let mut r = Reader::new("XYZ", Some(b"1,2,3,4"));
        r.skip();
        assert!(r.finish(FieldCount::Lenient, 1, 2).is_ok());
        assert!(Reader::new("XYZ", None)
            .finish(FieldCount::Strict, 0, 0)
            .is_ok());
    }

    #[test]
    fn short_and_long_data_split_alike() {
        for n in [0usize, 1, 5, 40, 127, 128, 129, 300] {
            let text: String = (0..n).map(|i| if i % 3 == 2 { ',' } else { 'x' }).collect();
            let want: Vec<&str> = text.split(',').collect();
            let mut r = Reader::new("T", Some(text.as_bytes()));
            let got: Vec<&[u8]> = (0..want.len() + 2).map(|_| r.raw()).collect();
            for (i, w) in want.iter().enumerate() {
                assert_eq!(got[i], w.as_bytes(), "n {n} field {i}");
            }
            assert!(got[want.len()..].iter().all(|f| f.is_empty()));
            assert_eq!(r.present, want.len());
        }
    }

    #[test]
    fn field_errors_name_the_field() {
        let mut r = Reader::new("GGA", Some(b"x,4807.0,Q,7"));
        assert_eq!(r.f64("hdop"), None);
        assert_eq!(r.coord("latitude", Axis::Lat), None);
        assert_eq!(r.uint("n", 9), Some(7));
        // The first bad field is the one reported.
        assert_eq!(
            r.finish(FieldCount::Strict, 4, 4),
            Err(Error::BadField {
                sentence: "GGA",
                index: 1,
                name: "hdop"
            })
        );
        let mut r = Reader::new("GGA", Some(b"1,4807.0,Q"));
        r.f64("hdop");
        r.coord("latitude", Axis::Lat);
        assert_eq!(
            r.finish(FieldCount::Lenient, 0, 0),
            Err(Error::BadField {
                sentence: "GGA",
                index: 2,
                name: "latitude"
            })
        );
    }

    #[test]
    fn signed_values() {
        let s = |t: &'static str| {
            let mut r = Reader::new("T", Some(t.as_bytes()));
            let v = r.signed("v", b'E', b'W');
            r.finish(FieldCount::Lenient, 0, 0).map(|()| v)
        };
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
