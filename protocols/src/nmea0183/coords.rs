//! Latitude and longitude in NMEA's degrees-and-minutes form (platforms spec §3, §1a).
//!
//! ```text
//!   latitude   DDMM.mmmm   4807.038,N   = 48° 07.038' N
//!   longitude  DDDMM.mmmm  01131.000,E  = 11° 31.000' E
//!   unpadded               7105.28,W    = 71° 05.28' W (Clearpath Heron, §1a)
//! ```
//! Reading splits the minutes off as the **two digits left of the decimal
//! point** and takes everything before them as degrees, with no fixed width:
//! the Heron writes `7105.28` for 71°05.28' W, which a fixed-width reader
//! (Goby's Bluefin parser) would take as 7°10.528'. Writing always pads to
//! the standard widths.

use super::number::{parse_f64, parse_u32, write_u64, EXACT_DIGITS};

/// Decimal places of minutes written by the encoder (1e-6 minute ≈ 1.9 mm).
pub const MINUTE_DECIMALS: usize = 6;

/// Which coordinate a field holds.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Axis {
    /// Latitude: `DDMM.m`, hemisphere N/S, at most 90°.
    Lat,
    /// Longitude: `DDDMM.m`, hemisphere E/W, at most 180°.
    Lon,
}

impl Axis {
    fn max_degrees(self) -> u32 {
        match self {
            Axis::Lat => 90,
            Axis::Lon => 180,
        }
    }

    fn width(self) -> usize {
        match self {
            Axis::Lat => 2,
            Axis::Lon => 3,
        }
    }

    fn hemispheres(self) -> (u8, u8) {
        match self {
            Axis::Lat => (b'N', b'S'),
            Axis::Lon => (b'E', b'W'),
        }
    }
}

/// Read a whole `D…DMM[.m…]` field as degrees (no sign, no hemisphere); the
/// reference form of [`parse_dm_prefix`], kept for the tests.
#[cfg(test)]
pub(crate) fn parse_dm(s: &[u8], axis: Axis) -> Option<f64> {
    match parse_dm_prefix(s, axis) {
        (v, n) if n == s.len() => v,
        _ => None,
    }
}

/// Read the `D…DMM[.m…]` digits and point at the start of `s` as degrees (no
/// sign, no hemisphere): the value and how many bytes were taken (up to the
/// first byte that is neither).
///
/// One pass collects every digit into an integer mantissa; degrees are its
/// integer part divided by 100, minutes the rest, divided once by an exact
/// power of ten (so the minutes are the correctly rounded decimal value).
#[inline]
pub(crate) fn parse_dm_prefix(s: &[u8], axis: Axis) -> (Option<f64>, usize) {
    let mut mant: u64 = 0;
    let mut i = 0;
    while i < s.len() {
        let c = s[i].wrapping_sub(b'0');
        if c > 9 {
            break;
        }
        mant = mant.wrapping_mul(10).wrapping_add(u64::from(c));
        i += 1;
    }
    let int_len = i;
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
    if int_len == 0 {
        return (None, i);
    }
    if int_len + frac > EXACT_DIGITS {
        return (parse_dm_long(&s[..i], int_len, axis), i);
    }
    let scale = POW10_U64[frac];
    let degrees = mant / scale / 100;
    let minutes = (mant - degrees * 100 * scale) as f64 / scale as f64;
    (finish_dm(degrees, minutes, axis), i)
}

/// Degrees and minutes to degrees, if the minutes and the total are in range.
fn finish_dm(degrees: u64, minutes: f64, axis: Axis) -> Option<f64> {
    if minutes >= 60.0 {
        return None;
    }
    let value = degrees as f64 + minutes / 60.0;
    (value <= f64::from(axis.max_degrees())).then_some(value)
}

/// More than 15 digits (the syntax was checked): split the text instead.
#[cold]
fn parse_dm_long(s: &[u8], int_len: usize, axis: Axis) -> Option<f64> {
    let split = int_len.saturating_sub(2);
    let degrees = if split == 0 {
        0
    } else {
        parse_u32(&s[..split])?
    };
    finish_dm(u64::from(degrees), parse_f64(&s[split..])?, axis)
}

/// Exact powers of ten as integers.
const POW10_U64: [u64; EXACT_DIGITS + 1] = {
    let mut p = [1u64; EXACT_DIGITS + 1];
    let mut i = 1;
    while i < p.len() {
        p[i] = p[i - 1] * 10;
        i += 1;
    }
    p
};

/// Read a coordinate and its hemisphere field into signed degrees (north and
/// east positive). Both empty reads as `None`; a value without a valid
/// hemisphere (or the reverse) is an error (`Err(())`, the caller names the field).
#[cfg(test)]
pub(crate) fn parse_coord(value: &[u8], hemi: &[u8], axis: Axis) -> Result<Option<f64>, ()> {
    let deg = if value.is_empty() {
        None
    } else {
        Some(parse_dm(value, axis).ok_or(())?)
    };
    apply_hemisphere(deg, hemi, axis)
}

/// Sign `degrees` (`None`: the value field was empty) by its hemisphere field.
#[inline]
pub(crate) fn apply_hemisphere(
    degrees: Option<f64>,
    hemi: &[u8],
    axis: Axis,
) -> Result<Option<f64>, ()> {
    let Some(deg) = degrees else {
        return if hemi.len() <= 1 { Ok(None) } else { Err(()) };
    };
    let (pos, neg) = axis.hemispheres();
    match hemi {
        [h] if *h == pos => Ok(Some(deg)),
        [h] if *h == neg => Ok(Some(-deg)),
        _ => Err(()),
    }
}

/// Append `value,H` (two fields' worth, without a leading comma) in the
/// standard padded form with [`MINUTE_DECIMALS`] places; `None`, a
/// non-finite or an out-of-range value writes two empty fields (`,`).
pub(crate) fn write_coord(out: &mut Vec<u8>, value: Option<f64>, axis: Axis) {
    write_coord_with(out, value, axis, MINUTE_DECIMALS, true);
}

/// Append `value,H` with `decimals` places of minutes, padding the degrees
/// to the standard width when `pad` (the Heron's own formatter does not pad,
/// §1a; its fake writes that form through this).
pub fn write_coord_with(
    out: &mut Vec<u8>,
    value: Option<f64>,
    axis: Axis,
    decimals: usize,
    pad: bool,
) {
    let max = f64::from(axis.max_degrees());
    let Some(v) = value.filter(|v| v.is_finite() && v.abs() <= max) else {
        out.push(b',');
        return;
    };
    let decimals = decimals.min(9);
    let scale = 10u64.pow(decimals as u32);
    let abs = v.abs();
    let mut degrees = abs.trunc() as u64;
    // Minutes as an integer count of 10^-decimals minutes, rounded once.
    let mut units = ((abs - degrees as f64) * 60.0 * scale as f64).round() as u64;
    if units >= 60 * scale {
        degrees += 1;
        units -= 60 * scale;
    }
    write_u64(out, degrees, if pad { axis.width() } else { 0 });
    write_u64(out, units / scale, 2);
    if decimals > 0 {
        out.push(b'.');
        write_u64(out, units % scale, decimals);
    }
    out.push(b',');
    let (pos, neg) = axis.hemispheres();
    out.push(if v < 0.0 { neg } else { pos });
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    fn close(a: f64, b: f64) -> bool {
        (a - b).abs() < 1e-12
    }

    #[test]
    fn padded_and_unpadded() {
        assert!(close(
            parse_dm(b"4807.038", Axis::Lat).unwrap(),
            48.0 + 7.038 / 60.0
        ));
        assert!(close(
            parse_dm(b"01131.000", Axis::Lon).unwrap(),
            11.0 + 31.0 / 60.0
        ));
        // The Heron's unpadded longitude: 71°05.28', not 7°10.528'.
        assert!(close(
            parse_dm(b"7105.28", Axis::Lon).unwrap(),
            71.0 + 5.28 / 60.0
        ));
        assert!(close(
            parse_dm(b"12319.943281", Axis::Lon).unwrap(),
            123.0 + 19.943281 / 60.0
        ));
        // Less than a degree, with or without the degree digits.
        assert!(close(parse_dm(b"0030.5", Axis::Lat).unwrap(), 30.5 / 60.0));
        assert!(close(parse_dm(b"30.5", Axis::Lat).unwrap(), 30.5 / 60.0));
        assert!(close(parse_dm(b"5.5", Axis::Lat).unwrap(), 5.5 / 60.0));
        // No decimal point at all.
        assert!(close(
            parse_dm(b"4807", Axis::Lat).unwrap(),
            48.0 + 7.0 / 60.0
        ));
        assert!(close(parse_dm(b"9000.0", Axis::Lat).unwrap(), 90.0));
        assert!(close(parse_dm(b"18000", Axis::Lon).unwrap(), 180.0));
    }

    #[test]
    fn rejects() {
        for (s, axis) in [
            (&b"4860.0"[..], Axis::Lat),
            (b"9100.0", Axis::Lat),
            (b"9000.1", Axis::Lat),
            (b"18000.01", Axis::Lon),
            (b"", Axis::Lat),
            (b".5", Axis::Lat),
            (b"-4807.0", Axis::Lat),
            (b"48-7.0", Axis::Lat),
            (b"4807.0.1", Axis::Lat),
            (b"48a7.0", Axis::Lat),
            (b"4807.x", Axis::Lat),
            (b"99999999999907.0", Axis::Lon),
        ] {
            assert_eq!(parse_dm(s, axis), None, "{:?}", String::from_utf8_lossy(s));
        }
    }

    #[test]
    fn hemispheres() {
        assert_eq!(parse_coord(b"", b"", Axis::Lat), Ok(None));
        assert_eq!(parse_coord(b"", b"N", Axis::Lat), Ok(None));
        assert!(parse_coord(b"4807.0", b"", Axis::Lat).is_err());
        assert!(parse_coord(b"4807.0", b"E", Axis::Lat).is_err());
        assert!(parse_coord(b"4807.0", b"n", Axis::Lat).is_err());
        assert!(parse_coord(b"4807.0", b"S", Axis::Lat).unwrap().unwrap() < 0.0);
        assert!(parse_coord(b"07105.28", b"W", Axis::Lon).unwrap().unwrap() < 0.0);
    }

    #[test]
    fn writes_standard_form() {
        let mut out = Vec::new();
        write_coord(&mut out, Some(48.0 + 7.038 / 60.0), Axis::Lat);
        out.push(b'|');
        write_coord(&mut out, Some(-(71.0 + 5.28 / 60.0)), Axis::Lon);
        out.push(b'|');
        write_coord(&mut out, None, Axis::Lon);
        out.push(b'|');
        write_coord(&mut out, Some(f64::NAN), Axis::Lon);
        out.push(b'|');
        write_coord_with(&mut out, Some(-(71.0 + 5.28 / 60.0)), Axis::Lon, 2, false);
        out.push(b'|');
        // 59.9999999' rounds up into the next degree.
        write_coord(&mut out, Some(10.0 + 59.999_999_9 / 60.0), Axis::Lat);
        assert_eq!(
            String::from_utf8(out).unwrap(),
            "4807.038000,N|07105.280000,W|,|,|7105.28,W|1100.000000,N"
        );
    }

    proptest! {
        #[test]
        fn round_trip(v in -180.0f64..=180.0, pad: bool, lat: bool) {
            let axis = if lat { Axis::Lat } else { Axis::Lon };
            let v = if lat { v / 2.0 } else { v };
            let mut out = Vec::new();
            write_coord_with(&mut out, Some(v), axis, MINUTE_DECIMALS, pad);
            let comma = out.iter().position(|&b| b == b',').unwrap();
            let back = parse_coord(&out[..comma], &out[comma + 1..], axis).unwrap().unwrap();
            // Half a unit of the last minute decimal, in degrees.
            prop_assert!((back - v).abs() <= 0.5e-6 / 60.0 + 1e-12, "{} -> {:?} -> {}", v, String::from_utf8_lossy(&out), back);
        }
    }
}
