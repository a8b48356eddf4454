//! Reading and writing the plain numbers of NMEA fields (platforms spec §3).
//!
//! Fields hold decimal numbers `[+-]digits[.digits]`, never exponents. The
//! reader takes the exact fast path (an integer mantissa below 2^53 divided
//! once by an exact power of ten, so correctly rounded, the same `f64` that
//! `str::parse` gives) and falls back to `str::parse` only for more than 15
//! significant digits; that is most of why this codec is several times faster
//! than general-purpose parsers. The writer prints integers by hand and
//! floats in Rust's shortest round-trip form, so a value read back from our own
//! sentence is the value written.

use std::io::Write as _;

/// Exact powers of ten representable in `f64`.
const POW10: [f64; EXACT_DIGITS + 1] = [
    1e0, 1e1, 1e2, 1e3, 1e4, 1e5, 1e6, 1e7, 1e8, 1e9, 1e10, 1e11, 1e12, 1e13, 1e14, 1e15,
];

/// Most digits whose value is always below 2^53 (so exact in an `f64`).
pub(crate) const EXACT_DIGITS: usize = 15;

/// Parse `[+-]?digits[.digits]` (at least one digit; `5.` and `.5` allowed).
pub(crate) fn parse_f64(s: &[u8]) -> Option<f64> {
    match parse_f64_prefix(s) {
        (v, n) if n == s.len() => v,
        _ => None,
    }
}

/// Parse the number at the start of `s`, stopping at the first byte that
/// cannot continue `[+-]digits[.digits]`: the value (`None` if the bytes
/// taken are not a number, such as `-` or `.`) and how many bytes were taken.
#[inline]
pub(crate) fn parse_f64_prefix(s: &[u8]) -> (Option<f64>, usize) {
    let (neg, start) = match s.first() {
        Some(b'-') => (true, 1),
        Some(b'+') => (false, 1),
        _ => (false, 0),
    };
    let mut mant: u64 = 0;
    let mut i = start;
    while i < s.len() {
        let c = s[i].wrapping_sub(b'0');
        if c > 9 {
            break;
        }
        mant = mant.wrapping_mul(10).wrapping_add(u64::from(c));
        i += 1;
    }
    let int_digits = i - start;
    let mut frac = 0;
    if i < s.len() && s[i] == b'.' {
        i += 1;
        let from = i;
        while i < s.len() {
            let c = s[i].wrapping_sub(b'0');
            if c > 9 {
                break;
            }
            mant = mant.wrapping_mul(10).wrapping_add(u64::from(c));
            i += 1;
        }
        frac = i - from;
    }
    let digits = int_digits + frac;
    if digits == 0 {
        return (None, i);
    }
    if digits > EXACT_DIGITS {
        return (parse_slow(&s[..i]), i);
    }
    // Both operands are exact, so the one division is correctly rounded.
    let v = if frac == 0 {
        mant as f64
    } else {
        mant as f64 / POW10[frac]
    };
    (Some(if neg { -v } else { v }), i)
}

/// Parse the unsigned integer at the start of `s` (digits only): the value
/// (`None` if there are no digits or more than 9) and how many bytes were taken.
#[inline]
pub(crate) fn parse_u32_prefix(s: &[u8]) -> (Option<u32>, usize) {
    let mut v: u32 = 0;
    let mut i = 0;
    while i < s.len() {
        let c = s[i].wrapping_sub(b'0');
        if c > 9 {
            break;
        }
        v = v.wrapping_mul(10).wrapping_add(u32::from(c));
        i += 1;
    }
    ((1..=9).contains(&i).then_some(v), i)
}

/// The rare long numbers (the syntax was checked): let the standard library round.
#[cold]
fn parse_slow(s: &[u8]) -> Option<f64> {
    std::str::from_utf8(s).ok()?.parse().ok()
}

/// Parse an unsigned decimal integer (digits only, at most 9 of them).
pub(crate) fn parse_u32(s: &[u8]) -> Option<u32> {
    if s.is_empty() || s.len() > 9 {
        return None;
    }
    let mut v: u32 = 0;
    for &b in s {
        if !b.is_ascii_digit() {
            return None;
        }
        v = v * 10 + u32::from(b - b'0');
    }
    Some(v)
}

/// Parse a signed decimal integer (`[+-]?digits`, at most 9 digits).
pub(crate) fn parse_i32(s: &[u8]) -> Option<i32> {
    let (neg, d) = match s.first() {
        Some(b'-') => (true, &s[1..]),
        Some(b'+') => (false, &s[1..]),
        _ => (false, s),
    };
    // At most 9 digits, so the value fits in i32 (proof for the cast).
    let v = parse_u32(d)? as i32;
    Some(if neg { -v } else { v })
}

/// Append `v` in decimal, left-padded with zeros to `width` digits.
pub(crate) fn write_u64(out: &mut Vec<u8>, v: u64, width: usize) {
    let mut buf = [0u8; 20];
    let mut i = buf.len();
    let mut x = v;
    loop {
        i -= 1;
        buf[i] = b'0' + (x % 10) as u8;
        x /= 10;
        if x == 0 {
            break;
        }
    }
    let digits = buf.len() - i;
    for _ in digits..width {
        out.push(b'0');
    }
    out.extend_from_slice(&buf[i..]);
}

/// Append `v` in Rust's shortest round-trip decimal form (never an
/// exponent), or nothing if it is not finite.
pub(crate) fn write_f64(out: &mut Vec<u8>, v: f64) {
    if v.is_finite() {
        // Writing into a Vec cannot fail.
        let _ = write!(out, "{v}");
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    #[test]
    fn plain_numbers() {
        assert_eq!(parse_f64(b"545.4"), Some(545.4));
        assert_eq!(parse_f64(b"-33.9"), Some(-33.9));
        assert_eq!(parse_f64(b"+1"), Some(1.0));
        assert_eq!(parse_f64(b"5."), Some(5.0));
        assert_eq!(parse_f64(b".5"), Some(0.5));
        assert_eq!(parse_f64(b"007"), Some(7.0));
        assert_eq!(parse_f64(b"0.000000000000000000000000001"), Some(1e-27));
        assert_eq!(
            parse_f64(b"123456789012345678901234567890"),
            Some(123456789012345678901234567890.0)
        );
    }

    #[test]
    fn not_numbers() {
        for s in [
            &b""[..],
            b"-",
            b".",
            b"1.2.3",
            b"1e5",
            b"inf",
            b"NaN",
            b" 1",
            b"1,",
            b"--1",
            b"1-",
            b"12345678901234567890.1.2",
        ] {
            assert_eq!(parse_f64(s), None, "{:?}", String::from_utf8_lossy(s));
        }
    }

    #[test]
    fn integers() {
        assert_eq!(parse_u32(b"08"), Some(8));
        assert_eq!(parse_u32(b"999999999"), Some(999_999_999));
        assert_eq!(parse_u32(b"1234567890"), None);
        assert_eq!(parse_u32(b""), None);
        assert_eq!(parse_u32(b"1.0"), None);
        assert_eq!(parse_i32(b"-05"), Some(-5));
        assert_eq!(parse_i32(b"+13"), Some(13));
        assert_eq!(parse_i32(b"-"), None);
    }

    #[test]
    fn writes_padded_integers() {
        let mut v = Vec::new();
        write_u64(&mut v, 7, 3);
        v.push(b' ');
        write_u64(&mut v, 0, 0);
        v.push(b' ');
        write_u64(&mut v, 12345, 2);
        assert_eq!(v, b"007 0 12345");
    }

    proptest! {
        /// Same value as the standard library for every decimal string we accept.
        #[test]
        fn matches_std(int in 0u64..10_000_000_000, frac in proptest::option::of("[0-9]{0,25}"), neg: bool) {
            let mut s = String::new();
            if neg { s.push('-'); }
            s.push_str(&int.to_string());
            if let Some(f) = &frac { s.push('.'); s.push_str(f); }
            let ours = parse_f64(s.as_bytes()).unwrap();
            let std: f64 = s.parse().unwrap();
            prop_assert_eq!(ours.to_bits(), std.to_bits(), "{}", s);
        }

        /// What we write reads back bit for bit.
        #[test]
        fn write_read(v in -1e12f64..1e12) {
            let mut out = Vec::new();
            write_f64(&mut out, v);
            prop_assert_eq!(parse_f64(&out).map(f64::to_bits), Some(v.to_bits()));
        }
    }
}
