//! The `.alog` log format of pLogger (spec §12.8), so existing alog tools
//! (aloggrep, alogsplit, alogview, aloghelm) read the logs `backseat sim` writes.
//!
//! A header of `%%` lines framed by `%` rules (`LOG FILE`, `FILE OPENED ON`, `LOGSTART`),
//! then one record per line: time relative to LOGSTART (5 decimals, padded to 16), the
//! variable (padded to 21), the source with `:<src_aux>` when there is one (padded to
//! 16), and the value: a double in fixed notation with 5 decimals or a string verbatim.
//!
//! Everything written is derived from the records themselves (the header date comes from
//! LOGSTART, the file is named without its directory), so the same run writes the same
//! bytes. [`parse_record`] reads a record line back (used by the tests).

use std::io::{self, Write};

use crate::bus::{Value, Var};

/// Writes `.alog` text to any [`Write`].
#[derive(Debug)]
pub struct AlogWriter<W: Write> {
    out: W,
    log_start: f64,
    records: u64,
    /// The record being built (bytes: every piece is ASCII or already UTF-8).
    line: Vec<u8>,
}

/// The time of day and date of `secs` since the Unix epoch (UTC), formatted as
/// `Sun Dec 13 02:42:08 2026` (the `ctime` shape pLogger prints).
pub fn format_ctime(secs: f64) -> String {
    let s = if secs.is_finite() { secs.floor() } else { 0.0 };
    // i64 range covers every finite f64 we can meet here once clamped.
    let s = s.clamp(-1e15, 1e15) as i64;
    let days = s.div_euclid(86_400);
    let tod = s.rem_euclid(86_400);
    let (y, m, d) = civil_from_days(days);
    const WD: [&str; 7] = ["Thu", "Fri", "Sat", "Sun", "Mon", "Tue", "Wed"];
    const MON: [&str; 12] = [
        "Jan", "Feb", "Mar", "Apr", "May", "Jun", "Jul", "Aug", "Sep", "Oct", "Nov", "Dec",
    ];
    let wd = WD[days.rem_euclid(7) as usize];
    let mon = MON[(m - 1).clamp(0, 11) as usize];
    format!(
        "{wd} {mon} {d:2} {:02}:{:02}:{:02} {y}",
        tod / 3600,
        (tod / 60) % 60,
        tod % 60
    )
}

/// Days since 1970-01-01 → (year, month 1..12, day 1..31), proleptic Gregorian.
fn civil_from_days(z: i64) -> (i64, i64, i64) {
    let z = z + 719_468;
    let era = z.div_euclid(146_097);
    let doe = z.rem_euclid(146_097);
    let yoe = (doe - doe / 1460 + doe / 36_524 - doe / 146_096) / 365;
    let y = yoe + era * 400;
    let doy = doe - (365 * yoe + yoe / 4 - yoe / 100);
    let mp = (5 * doy + 2) / 153;
    let d = doy - (153 * mp + 2) / 5 + 1;
    let m = if mp < 10 { mp + 3 } else { mp - 9 };
    (if m <= 2 { y + 1 } else { y }, m, d)
}

const RULE: &str =
    "%%%%%%%%%%%%%%%%%%%%%%%%%%%%%%%%%%%%%%%%%%%%%%%%%%%%%%%%%%%%%%%%%%%%%%%%%%%%%%%%";

impl<W: Write> AlogWriter<W> {
    /// Start a log: writes the header. `file_name` is printed as `LOG FILE`;
    /// `log_start` (MOOS seconds) is the time origin of the records.
    pub fn new(mut out: W, file_name: &str, log_start: f64) -> io::Result<Self> {
        writeln!(out, "{RULE}")?;
        writeln!(out, "%% LOG FILE:       {file_name}")?;
        writeln!(out, "%% FILE OPENED ON  {}", format_ctime(log_start))?;
        writeln!(out, "%% LOGSTART           {log_start:.5}")?;
        writeln!(out, "{RULE}")?;
        Ok(AlogWriter {
            out,
            log_start,
            records: 0,
            line: Vec::with_capacity(128),
        })
    }

    /// The time origin.
    pub fn log_start(&self) -> f64 {
        self.log_start
    }

    /// Records written.
    pub fn records(&self) -> u64 {
        self.records
    }

    /// Write one record for `var` (its own time stamp, relative to LOGSTART).
    pub fn record(&mut self, var: &Var) -> io::Result<()> {
        let line = &mut self.line;
        line.clear();
        let t = var.time.as_secs_f64() - self.log_start;
        // Columns padded by hand: cheaper than the formatter's padding.
        push_fixed5(line, t);
        pad_to(line, 16);
        let col = line.len();
        line.extend_from_slice(var.name.as_bytes());
        pad_to(line, col + 21);
        let col = line.len();
        line.extend_from_slice(var.source.as_bytes());
        if !var.source_aux.is_empty() {
            line.push(b':');
            line.extend_from_slice(var.source_aux.as_bytes());
        }
        pad_to(line, col + 16);
        match &var.value {
            Value::Double(d) => push_fixed5(line, *d),
            // A record is one line: line breaks inside a string are escaped.
            Value::String(s) => push_one_line(line, s),
            Value::Binary(b) => {
                write!(line, "*binary* {} bytes", b.len())?;
            }
        }
        line.push(b'\n');
        self.records += 1;
        self.out.write_all(line)
    }

    /// Flush the underlying writer.
    pub fn flush(&mut self) -> io::Result<()> {
        self.out.flush()
    }

    /// Flush and give back the writer.
    pub fn into_inner(mut self) -> io::Result<W> {
        self.out.flush()?;
        Ok(self.out)
    }
}

/// Append `d` in fixed notation with 5 decimals (as `{:.5}` prints it, rounding the
/// scaled value to the nearest integer, halves away from zero; exact halves of the
/// decimal value may round the other way). Large or non-finite values go through the
/// formatter. Digits are written by hand, two at a time: this runs twice per record
/// and the formatter's machinery cost more than the rest of the record.
pub fn push_fixed5(line: &mut Vec<u8>, d: f64) {
    if !(d.is_finite() && d.abs() < 1e13) {
        // Writing into a Vec cannot fail.
        let _ = write!(line, "{d:.5}");
        return;
    }
    // |x| < 1e18 < 2^63: the truncating cast is exact and `x - n` is exact too, so
    // this is `x.round()` without the libm call.
    let x = d.abs() * 1e5;
    let mut n = x as u64;
    if x - n as f64 >= 0.5 {
        n += 1;
    }
    if d.is_sign_negative() {
        line.push(b'-');
    }
    // At most 13 integer digits, the point and 5 decimals, written from the right.
    let mut buf = [b'0'; 20];
    let mut i = buf.len();
    let mut frac = n % 100_000;
    n /= 100_000;
    i -= 1;
    buf[i] = b'0' + (frac % 10) as u8;
    frac /= 10;
    for _ in 0..2 {
        i -= 2;
        buf[i..i + 2].copy_from_slice(pair(frac % 100));
        frac /= 100;
    }
    i -= 1;
    buf[i] = b'.';
    while n >= 100 {
        i -= 2;
        buf[i..i + 2].copy_from_slice(pair(n % 100));
        n /= 100;
    }
    if n >= 10 {
        i -= 2;
        buf[i..i + 2].copy_from_slice(pair(n));
    } else {
        i -= 1;
        buf[i] = b'0' + n as u8;
    }
    line.extend_from_slice(&buf[i..]);
}

/// The two decimal digits of `v` (< 100).
fn pair(v: u64) -> &'static [u8] {
    const DIGITS: &[u8; 200] = b"0001020304050607080910111213141516171819\
        2021222324252627282930313233343536373839\
        4041424344454647484950515253545556575859\
        6061626364656667686970717273747576777879\
        8081828384858687888990919293949596979899";
    let k = (v as usize % 100) * 2;
    &DIGITS[k..k + 2]
}

/// Pad with blanks to `width` bytes, always leaving at least one blank.
fn pad_to(line: &mut Vec<u8>, width: usize) {
    let need = width.saturating_sub(line.len()).max(1);
    line.resize(line.len() + need, b' ');
}

fn push_one_line(line: &mut Vec<u8>, s: &str) {
    if !s.contains(['\n', '\r']) {
        line.extend_from_slice(s.as_bytes());
        return;
    }
    // `\n` and `\r` are ASCII, never part of a multi-byte character.
    for &b in s.as_bytes() {
        match b {
            b'\n' => line.extend_from_slice(b"\\n"),
            b'\r' => line.extend_from_slice(b"\\r"),
            b => line.push(b),
        }
    }
}

/// One record read back from an alog line.
#[derive(Debug, Clone, PartialEq)]
pub struct AlogRecord {
    /// Seconds since LOGSTART.
    pub time: f64,
    /// Variable name.
    pub var: String,
    /// Source (with `:src_aux` when present).
    pub source: String,
    /// The value text (a double is printed with 5 decimals).
    pub value: String,
}

impl AlogRecord {
    /// The value as a double, if the text is one (the alog type rule:
    /// `-?digits.digits`).
    pub fn as_f64(&self) -> Option<f64> {
        let v = self.value.strip_prefix('-').unwrap_or(&self.value);
        let (a, b) = v.split_once('.')?;
        if a.is_empty() || b.is_empty() || !a.bytes().chain(b.bytes()).all(|c| c.is_ascii_digit()) {
            return None;
        }
        self.value.parse().ok()
    }
}

/// Parse one record line (`None` for header lines, blank lines and lines with fewer than
/// three columns or a non-numeric time).
pub fn parse_record(line: &str) -> Option<AlogRecord> {
    if line.starts_with('%') {
        return None;
    }
    let mut rest = line.trim_start_matches(' ');
    let mut cols = [""; 3];
    for c in &mut cols {
        let end = rest.find(' ').unwrap_or(rest.len());
        *c = &rest[..end];
        if c.is_empty() {
            return None;
        }
        rest = rest[end..].trim_start_matches(' ');
    }
    let time: f64 = cols[0].parse().ok()?;
    Some(AlogRecord {
        time,
        var: cols[1].to_string(),
        source: cols[2].to_string(),
        value: rest.to_string(),
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::clock::Timestamp;
    use proptest::prelude::*;

    fn var(name: &str, value: Value, src: &str, aux: &str, t: f64) -> Var {
        let mut v = Var::new(name, value, src, Timestamp::from_secs_f64(t));
        v.source_aux = aux.into();
        v
    }

    #[test]
    fn writes_reference_shape() {
        let mut w = AlogWriter::new(Vec::new(), "alpha.alog", 1000.0).unwrap();
        w.record(&var(
            "DB_TIME",
            Value::Double(17.5),
            "MOOSDB_alpha",
            "",
            1000.1121,
        ))
        .unwrap();
        w.record(&var(
            "DEPLOY",
            Value::String("false".into()),
            "pHelmIvP",
            "HELM_VAR_INIT",
            1006.68502,
        ))
        .unwrap();
        let text = String::from_utf8(w.into_inner().unwrap()).unwrap();
        let lines: Vec<&str> = text.lines().collect();
        assert_eq!(lines[1], "%% LOG FILE:       alpha.alog");
        assert_eq!(lines[2], "%% FILE OPENED ON  Thu Jan  1 00:16:40 1970");
        assert_eq!(lines[3], "%% LOGSTART           1000.00000");
        assert!(lines[0].starts_with("%%%") && lines[4] == lines[0]);
        assert_eq!(
            lines[5],
            "0.11210         DB_TIME              MOOSDB_alpha    17.50000"
        );
        assert_eq!(
            lines[6],
            "6.68502         DEPLOY               pHelmIvP:HELM_VAR_INIT false"
        );
        let r = parse_record(lines[6]).unwrap();
        assert_eq!(r.var, "DEPLOY");
        assert_eq!(r.source, "pHelmIvP:HELM_VAR_INIT");
        assert_eq!(r.value, "false");
        assert_eq!(parse_record(lines[5]).unwrap().as_f64(), Some(17.5));
        assert!(parse_record(lines[0]).is_none());
    }

    /// Issue 9: at warp 100 MOOS times are ~1.75e11 s; records stay relative to
    /// LOGSTART (the reference log's DB_TIME line is a warp-10 time) and LOGSTART
    /// prints in full.
    #[test]
    fn r9_warped_times_relative_to_logstart() {
        let start = 1.75e11 + 0.5;
        let mut w = AlogWriter::new(Vec::new(), "w.alog", start).unwrap();
        let db_time = 17_971_232_189.071_94;
        w.record(&var(
            "DB_TIME",
            Value::Double(db_time),
            "MOOSDB_alpha",
            "",
            start + 12.25,
        ))
        .unwrap();
        let text = String::from_utf8(w.into_inner().unwrap()).unwrap();
        let lines: Vec<&str> = text.lines().collect();
        assert_eq!(lines[3], "%% LOGSTART           175000000000.50000");
        assert_eq!(
            lines[5],
            "12.25000        DB_TIME              MOOSDB_alpha    17971232189.07194"
        );
    }

    #[test]
    fn line_breaks_are_escaped() {
        let mut w = AlogWriter::new(Vec::new(), "x.alog", 0.0).unwrap();
        w.record(&var("A", Value::String("one\ntwo\r".into()), "s", "", 1.0))
            .unwrap();
        let text = String::from_utf8(w.into_inner().unwrap()).unwrap();
        let r = parse_record(text.lines().last().unwrap()).unwrap();
        assert_eq!(r.value, "one\\ntwo\\r");
    }

    #[test]
    fn ctime_dates() {
        assert_eq!(format_ctime(0.0), "Thu Jan  1 00:00:00 1970");
        assert_eq!(format_ctime(1_797_129_728.0), "Sun Dec 13 02:42:08 2026");
        assert_eq!(format_ctime(951_782_400.0), "Tue Feb 29 00:00:00 2000");
        assert_eq!(format_ctime(f64::NAN), "Thu Jan  1 00:00:00 1970");
    }

    #[test]
    fn fixed5_matches_the_formatter() {
        for d in [
            0.0,
            -0.0,
            1.0,
            -1.0,
            0.5,
            17.5,
            123.456789,
            -20.000004,
            359.99999,
            1e-7,
            1750000448.4,
            0.112104,
            99999.999996,
            -0.000001,
            4.2e12,
        ] {
            assert_eq!(fixed5(d), format!("{d:.5}"), "{d}");
        }
        assert_eq!(fixed5(f64::NAN), "NaN");
        assert_eq!(fixed5(-0.0), "-0.00000");
        assert_eq!(fixed5(9.999995), "10.00000");
        assert_eq!(fixed5(0.000005), format!("{:.5}", 0.000005f64));
    }

    fn fixed5(d: f64) -> String {
        let mut v = Vec::new();
        push_fixed5(&mut v, d);
        String::from_utf8(v).unwrap()
    }

    /// The rule `push_fixed5` implements, written the slow way.
    fn fixed5_by_round(d: f64) -> String {
        let n = (d * 1e5).round().abs() as u64;
        let sign = if d.is_sign_negative() { "-" } else { "" };
        format!("{sign}{}.{:05}", n / 100_000, n % 100_000)
    }

    proptest! {
        #[test]
        fn fixed5_is_the_rounded_scaled_value(d in -9.9e12f64..9.9e12, small in -2e3f64..2e3) {
            prop_assert_eq!(fixed5(d), fixed5_by_round(d));
            prop_assert_eq!(fixed5(small), fixed5_by_round(small));
        }

        #[test]
        fn fixed5_within_half_unit(d in -1e9f64..1e9) {
            let s = fixed5(d);
            let back: f64 = s.parse().unwrap();
            prop_assert!((back - d).abs() <= 0.5e-5 + d.abs() * 1e-15, "{} -> {}", d, s);
        }

        #[test]
        fn parse_never_panics(s in "\\PC{0,80}") {
            let _ = parse_record(&s);
        }

        #[test]
        fn round_trip(
            name in "[A-Z_]{1,30}",
            src in "[a-zA-Z]{1,20}",
            aux in "[0-9a-z_:]{0,12}",
            text in "([!-~][ -~]{0,59})?",
            d in -1e6f64..1e6,
            t in 0.0f64..1e5,
            is_str in any::<bool>(),
        ) {
            let value = if is_str { Value::String(text.clone()) } else { Value::Double(d) };
            let mut w = AlogWriter::new(Vec::new(), "x.alog", 0.0).unwrap();
            w.record(&var(&name, value, &src, &aux, t)).unwrap();
            let out = String::from_utf8(w.into_inner().unwrap()).unwrap();
            let line = out.lines().last().unwrap();
            let r = parse_record(line).unwrap();
            prop_assert_eq!(&r.var, &name);
            let want_src = if aux.is_empty() { src.clone() } else { format!("{src}:{aux}") };
            prop_assert_eq!(&r.source, &want_src);
            prop_assert!((r.time - t).abs() < 1e-5 + t * 1e-12);
            if is_str {
                prop_assert_eq!(r.value, text);
            } else {
                prop_assert!((r.as_f64().unwrap() - d).abs() < 1e-5);
            }
        }
    }
}
