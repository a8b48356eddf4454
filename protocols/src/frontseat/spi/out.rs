//! Writing SPI fields (platforms spec §1a, §1b): times as `hhmmss.sss` with exactly
//! three decimals (Goby notes the Bluefin needs exactly three), numbers in the shortest
//! form that reads back exactly, and free text cleaned of the bytes an NMEA field cannot
//! carry, so encoding never fails.

use super::{Side, Talkers};
use crate::nmea0183::{Axis, SentenceWriter, Time};

/// Append `hhmmss.sss` (three decimals, truncated to the millisecond).
pub(crate) fn time_text(t: Time, out: &mut String) {
    use std::fmt::Write as _;
    // Writing into a String cannot fail.
    let _ = write!(
        out,
        "{:02}{:02}{:02}.{:03}",
        t.hour,
        t.minute,
        t.second,
        t.nanos / 1_000_000
    );
}

/// Whether `b` may stand in a field (printable ASCII without `$ ! * ,`); `,` too when
/// `commas` (text spanning several fields).
fn allowed(b: u8, commas: bool) -> bool {
    (0x20..=0x7e).contains(&b) && !matches!(b, b'$' | b'!' | b'*') && (commas || b != b',')
}

/// `s` with every byte a field cannot carry replaced by `_` (and every non-ASCII
/// character by one `_`).
pub fn clean_text(s: &str, commas: bool) -> String {
    s.chars()
        .map(|c| {
            if c.is_ascii() && allowed(c as u8, commas) {
                c
            } else {
                '_'
            }
        })
        .collect()
}

/// Whether `s` is already clean (encodes as it is).
pub fn is_clean(s: &str, commas: bool) -> bool {
    s.bytes().all(|b| allowed(b, commas))
}

/// A sentence being written: the NMEA writer with the SPI field forms.
pub(crate) struct Out<'a> {
    w: SentenceWriter<'a>,
}

impl<'a> Out<'a> {
    /// Begin `$` + `talker` + `kind`.
    pub(crate) fn begin(out: &'a mut Vec<u8>, talker: &Talkers, side: Side, kind: &str) -> Out<'a> {
        let t = talker.of(side);
        let mut address = String::with_capacity(2 + kind.len());
        address.push_str(t);
        address.push_str(kind);
        // The talker was checked to be two upper-case letters or digits
        // (`Talkers::new`) and every kind is one of this module's upper-case
        // constants, so the address is valid and `$` is a start byte.
        let w = SentenceWriter::new(out, b'$', &address).expect("a checked SPI address");
        Out { w }
    }

    pub(crate) fn time(&mut self, t: Option<Time>) {
        let mut s = String::with_capacity(10);
        if let Some(t) = t {
            time_text(t, &mut s);
        }
        self.w.raw_fields(s.as_bytes());
    }

    pub(crate) fn num(&mut self, v: Option<f64>) {
        self.w.f64(v.filter(|v| v.is_finite()));
    }

    /// At most `decimals` places, trailing zeros cut (`12.5`, `10`, `-3`).
    pub(crate) fn short(&mut self, v: Option<f64>, decimals: i32) {
        let mut s = String::new();
        if let Some(v) = v.filter(|v| v.is_finite()) {
            s = short_number(v, decimals);
        }
        self.w.raw_fields(s.as_bytes());
    }

    pub(crate) fn uint(&mut self, v: Option<u64>) {
        self.w.uint(v, 0);
    }

    pub(crate) fn int(&mut self, v: Option<i64>) {
        self.w.int(v, 0);
    }

    /// Free text (cleaned); `commas` lets it span fields.
    pub(crate) fn text(&mut self, s: &str, commas: bool) {
        if is_clean(s, commas) {
            self.w.raw_fields(s.as_bytes());
        } else {
            self.w.raw_fields(clean_text(s, commas).as_bytes());
        }
    }

    /// A coordinate and its hemisphere, with 6 decimals of minutes, degrees padded only
    /// if `pad` (the Heron's own formatter does not pad, §1a).
    pub(crate) fn coord(&mut self, v: Option<f64>, axis: Axis, pad: bool) {
        self.w.coord_with(v, axis, 6, pad);
    }

    pub(crate) fn finish(self) -> usize {
        self.w.finish()
    }
}

/// `v` rounded to `decimals` places with trailing zeros (and a bare point) cut; no
/// negative zero.
pub fn short_number(v: f64, decimals: i32) -> String {
    let scale = 10f64.powi(decimals.clamp(0, 9));
    let r = (v * scale).round() / scale;
    let r = if r == 0.0 { 0.0 } else { r };
    let mut s = format!("{r:.prec$}", prec = decimals.clamp(0, 9) as usize);
    if s.contains('.') {
        while s.ends_with('0') {
            s.pop();
        }
        if s.ends_with('.') {
            s.pop();
        }
    }
    s
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn short_numbers() {
        assert_eq!(short_number(12.5, 1), "12.5");
        assert_eq!(short_number(10.0, 1), "10");
        assert_eq!(short_number(-19.96, 1), "-20");
        assert_eq!(short_number(-0.04, 1), "0");
        assert_eq!(short_number(0.3, 1), "0.3");
        assert_eq!(short_number(99.95, 1), "100");
    }

    #[test]
    fn text_is_cleaned() {
        assert_eq!(clean_text("a,b*c$d!e\r\né", false), "a_b_c_d_e___");
        assert_eq!(clean_text("a,b", true), "a,b");
        assert!(is_clean("Deploy", false));
        assert!(!is_clean("x,y", false));
    }

    #[test]
    fn times_have_three_decimals() {
        let mut s = String::new();
        time_text(Time::new(9, 5, 7, 123_456_789).unwrap(), &mut s);
        assert_eq!(s, "090507.123");
    }
}
