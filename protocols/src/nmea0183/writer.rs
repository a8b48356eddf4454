//! Writing sentences: `$`, address, comma-separated fields, `*hh`, CRLF
//! (platforms spec §3).
//!
//! [`SentenceWriter`] appends to a `Vec<u8>` and computes the checksum over
//! what it wrote when it finishes, so every sentence it writes is valid. The
//! typed sentences encode through it; the simulated GPS and the front-seat
//! codecs use it for their own sentences.

use std::io::Write as _;

use super::checksum::{checksum, HEX_UPPER};
use super::coords::{write_coord, write_coord_with, Axis};
use super::number::{write_f64, write_u64};
use super::raw::check_address;
use super::talker::Talker;
use super::time::{Date, Time};
use super::Error;

/// Appends one sentence to a buffer; [`SentenceWriter::finish`] ends it.
#[must_use = "a sentence is only complete after finish()"]
pub struct SentenceWriter<'a> {
    out: &'a mut Vec<u8>,
    start: usize,
}

impl<'a> SentenceWriter<'a> {
    /// Begin `$` + talker + sentence type (`kind` is one of our typed
    /// sentences' three letters).
    pub(crate) fn standard(out: &'a mut Vec<u8>, talker: Talker, kind: &'static str) -> Self {
        Self::begin(out, b'$', &[talker.as_bytes(), kind.as_bytes()])
    }

    /// Begin a sentence whose address is `parts` concatenated (checked by the caller).
    pub(crate) fn begin(out: &'a mut Vec<u8>, start_byte: u8, parts: &[&[u8]]) -> Self {
        let start = out.len();
        out.push(start_byte);
        for p in parts {
            out.extend_from_slice(p);
        }
        SentenceWriter { out, start }
    }

    /// Begin a sentence with any start byte (`$` or `!`) and address
    /// (`GPGGA`, `CPNVG`, `PYDIR`: 2–16 upper-case letters or digits, 3 or
    /// more unless it starts with `P`).
    pub fn new(out: &'a mut Vec<u8>, start: u8, address: &str) -> Result<Self, Error> {
        if start != b'$' && start != b'!' {
            return Err(Error::NoStartByte);
        }
        check_address(address.as_bytes()).map_err(|_| Error::BadText {
            what: "address",
            offset: 0,
        })?;
        let at = out.len();
        out.push(start);
        out.extend_from_slice(address.as_bytes());
        Ok(SentenceWriter { out, start: at })
    }

    /// Append fields' text as it is (`data` is several fields joined by
    /// commas; checked by the caller).
    pub(crate) fn raw_fields(&mut self, data: &[u8]) {
        self.out.push(b',');
        self.out.extend_from_slice(data);
    }

    /// A text field: printable ASCII without `$ ! * ,` (and so no line ending).
    pub fn text(&mut self, s: &str) -> Result<(), Error> {
        check_text(s, "field", false)?;
        self.raw_fields(s.as_bytes());
        Ok(())
    }

    /// A number in the shortest form that reads back exactly; `None` or a
    /// non-finite value writes an empty field.
    pub fn f64(&mut self, v: Option<f64>) {
        self.out.push(b',');
        if let Some(v) = v {
            write_f64(self.out, v);
        }
    }

    /// A number with exactly `decimals` places (`%.Nf`); `None` or a
    /// non-finite value writes an empty field.
    pub fn fixed(&mut self, v: Option<f64>, decimals: usize) {
        self.out.push(b',');
        if let Some(v) = v.filter(|v| v.is_finite()) {
            // Writing into a Vec cannot fail.
            let _ = write!(self.out, "{v:.decimals$}");
        }
    }

    /// An unsigned integer zero-padded to `width` digits.
    pub fn uint(&mut self, v: Option<u64>, width: usize) {
        self.out.push(b',');
        if let Some(v) = v {
            write_u64(self.out, v, width);
        }
    }

    /// A signed integer, its magnitude zero-padded to `width` digits.
    pub fn int(&mut self, v: Option<i64>, width: usize) {
        self.out.push(b',');
        if let Some(v) = v {
            if v < 0 {
                self.out.push(b'-');
            }
            write_u64(self.out, v.unsigned_abs(), width);
        }
    }

    /// A one-letter field (the caller passes a letter from our enums).
    pub fn letter(&mut self, b: Option<u8>) {
        self.out.push(b',');
        if let Some(b) = b.filter(|b| is_text_byte(*b)) {
            self.out.push(b);
        }
    }

    /// A coordinate and its hemisphere (two fields), padded, 6 decimals of minutes.
    pub fn coord(&mut self, v: Option<f64>, axis: Axis) {
        self.out.push(b',');
        write_coord(self.out, v, axis);
    }

    /// A coordinate with `decimals` places of minutes, degrees padded only if `pad`.
    pub fn coord_with(&mut self, v: Option<f64>, axis: Axis, decimals: usize, pad: bool) {
        self.out.push(b',');
        write_coord_with(self.out, v, axis, decimals, pad);
    }

    /// A magnitude and its direction letter (two fields): `pos` when
    /// `v >= 0`, else `neg`.
    pub fn signed(&mut self, v: Option<f64>, pos: u8, neg: u8) {
        match v.filter(|v| v.is_finite()) {
            Some(v) => {
                self.f64(Some(v.abs()));
                self.letter(Some(if v < 0.0 { neg } else { pos }));
            }
            None => {
                self.f64(None);
                self.letter(None);
            }
        }
    }

    /// A UTC time (`hhmmss.ss`).
    pub fn time(&mut self, t: Option<Time>) {
        self.out.push(b',');
        if let Some(t) = t {
            t.write(self.out);
        }
    }

    /// A date (`ddmmyy`).
    pub fn date(&mut self, d: Option<Date>) {
        self.out.push(b',');
        if let Some(d) = d {
            d.write_ddmmyy(self.out);
        }
    }

    /// Append `*hh` and CRLF; returns the sentence's length in bytes.
    pub fn finish(self) -> usize {
        let sum = checksum(&self.out[self.start + 1..]);
        self.out.push(b'*');
        self.out.push(HEX_UPPER[usize::from(sum >> 4)]);
        self.out.push(HEX_UPPER[usize::from(sum & 0xf)]);
        self.out.extend_from_slice(b"\r\n");
        self.out.len() - self.start
    }
}

/// Whether `b` may be written inside a field.
fn is_text_byte(b: u8) -> bool {
    (0x20..=0x7e).contains(&b) && !matches!(b, b'$' | b'!' | b'*' | b',')
}

/// Check text for fields: printable ASCII without `$ ! *`, and without `,`
/// unless `commas` (text holding several fields).
pub(crate) fn check_text(s: &str, what: &'static str, commas: bool) -> Result<(), Error> {
    match s
        .bytes()
        .position(|b| !(is_text_byte(b) || (commas && b == b',')))
    {
        Some(offset) => Err(Error::BadText { what, offset }),
        None => Ok(()),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn writes_valid_sentences() {
        let mut out = Vec::new();
        let mut w = SentenceWriter::new(&mut out, b'$', "PYDIR").unwrap();
        w.fixed(Some(10.0), 1);
        w.fixed(Some(-19.96), 1);
        let n = w.finish();
        assert_eq!(out, b"$PYDIR,10.0,-20.0*78\r\n");
        assert_eq!(n, out.len());
        out.clear();
        let mut w = SentenceWriter::standard(&mut out, Talker::GP, "XYZ");
        w.f64(Some(1.5));
        w.f64(None);
        w.uint(Some(7), 2);
        w.int(Some(-3), 2);
        w.letter(Some(b'A'));
        w.signed(Some(-2.5), b'E', b'W');
        w.signed(None, b'E', b'W');
        w.text("ab c").unwrap();
        assert!(w.text("a,b").is_err() && w.text("a*").is_err());
        w.finish();
        let s = String::from_utf8(out).unwrap();
        assert_eq!(&s[..s.len() - 5], "$GPXYZ,1.5,,07,-03,A,2.5,W,,,ab c");
        assert!(crate::nmea0183::RawSentence::parse(
            s.trim_end().as_bytes(),
            crate::nmea0183::ChecksumPolicy::Require
        )
        .is_ok());
    }

    #[test]
    fn rejects_bad_addresses() {
        let mut out = Vec::new();
        assert!(SentenceWriter::new(&mut out, b'#', "GPGGA").is_err());
        assert!(SentenceWriter::new(&mut out, b'$', "gpgga").is_err());
        assert!(SentenceWriter::new(&mut out, b'$', "GP,GGA").is_err());
        assert!(out.is_empty());
    }
}
