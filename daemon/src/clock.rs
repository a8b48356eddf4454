//! Time as an input (STYLE §2.4, §5.5): a [`Timestamp`] newtype of integer
//! nanoseconds and a [`Clock`] that is either the wall clock (optionally
//! warped, as `MOOSTimeWarp`, spec §12.7) or a mock whose clones share one
//! simulated time, advanced by a [`MockClock`] handle.
//!
//! MOOS time appears as `f64` seconds only at the wire, through
//! [`Timestamp::as_secs_f64`] and [`Timestamp::from_secs_f64`].
//!
//! **Range and exactness (issue 9).** MOOS warps absolute time: its clock is
//! Unix time × warp (`MOOSLocalTime`), about 1.75e11 s at warp 100, past the
//! 9.2e9 s that i64 nanoseconds hold. A [`Timestamp`] is therefore an `i128`
//! of nanoseconds (±5.4e21 years). Both conversions are correctly rounded
//! (nearest, ties to even), computed from the exact binary value of the
//! double (integer arithmetic, no `s * 1e9` in floating point), so a time
//! read from the wire goes back out as the same `f64`: always when
//! |t| ≥ 2²³ s (every absolute MOOS time, whatever the warp: there one step of
//! the double is more than a nanosecond), and for smaller times whenever the
//! double is the nearest one to a whole number of nanoseconds (as every time
//! written with at most 9 decimals is). The property tests below check both
//! directions over the whole range.
//!
//! A warped wall [`Clock`] is MOOSDB's: Unix time × warp, so the skew a MOOS
//! client computes against backseat is the one it computes against MOOSDB.

use std::fmt;
use std::ops::{Add, Sub};
use std::sync::{Arc, Mutex};
use std::time::{Duration, SystemTime, UNIX_EPOCH};

const NS_PER_S: u128 = 1_000_000_000;

/// A point in (MOOS) time: nanoseconds since the Unix epoch, possibly warped.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash, Default)]
pub struct Timestamp(i128);

/// `m · 2^e` = the finite double `x` (sign apart): `None` for NaN and
/// infinities, `(0, 0)` for zeros.
fn decompose(x: f64) -> Option<(u64, i32)> {
    let bits = x.to_bits();
    let exp = ((bits >> 52) & 0x7ff) as i32;
    let frac = bits & ((1u64 << 52) - 1);
    match exp {
        0x7ff => None,
        0 => Some((frac, -1074)),
        _ => Some((frac | (1u64 << 52), exp - 1075)),
    }
}

/// `n / 2^k` rounded to nearest, ties to even (`k` ≥ 1).
fn shr_round_even(n: u128, k: u32) -> u128 {
    if k >= 128 {
        // n < 2^128 ≤ half of 2^k only when k > 128; at k = 128 n/2^k < 1
        // and rounds to 1 only above one half.
        return u128::from(k == 128 && n > 1u128 << 127);
    }
    let q = n >> k;
    let rem = n & ((1u128 << k) - 1);
    let half = 1u128 << (k - 1);
    if rem > half || (rem == half && q & 1 == 1) {
        q + 1
    } else {
        q
    }
}

/// `2^e` as a double, for `e` in the normal range.
fn pow2(e: i32) -> f64 {
    debug_assert!((-1022..=1023).contains(&e));
    f64::from_bits(((e + 1023) as u64) << 52)
}

/// The double nearest to `n / 1e9` (ties to even), `n` > 0.
fn nanos_to_secs(n: u128) -> f64 {
    if n < 1 << 53 {
        // Both operands exact: one correctly rounded division.
        return n as f64 / 1e9;
    }
    if n < 1 << 73 {
        // Whole seconds and the fraction (every time below 9.4e12 s, i.e. Unix time
        // × 5000): 1e9 = 2^9 · 1953125, so one 64-bit division does the split.
        let hi = (n >> 9) as u64;
        let (s, r) = (hi / 1_953_125, hi % 1_953_125);
        let r = (r << 9) | (n & 511) as u64;
        // s < 2^53 and r < 1e9: both exact; `lo` is the correctly rounded fraction.
        let (whole, lo) = (s as f64, r as f64 / 1e9);
        let c = whole + lo;
        // Fast2Sum (whole ≥ 2^23 > lo): c + err = whole + lo exactly. The true value
        // differs from whole + lo by at most 2^-54 (half an ulp of lo < 1), so c is
        // its correct rounding unless err sits within 2^-54 of the rounding boundary.
        let err = lo - (c - whole);
        let binade = f64::from_bits(c.to_bits() & 0x7ff0_0000_0000_0000);
        let mut half_gap = binade * pow2(-53);
        if err < 0.0 && c == binade {
            // Below a power of two the doubles are twice as dense.
            half_gap *= 0.5;
        }
        if half_gap - err.abs() > pow2(-54) {
            return c;
        }
    }
    nanos_to_secs_exact(n)
}

/// [`nanos_to_secs`] by integer division alone (`n` ≥ 2^53).
fn nanos_to_secs_exact(n: u128) -> f64 {
    // Find e with q = n / (1e9 · 2^e) in [2^52, 2^53], then round q. With
    // L = bit length of n, e = L − 83 puts q in [2^52.1, 2^53.1).
    let l = 128 - n.leading_zeros() as i32;
    let mut e = l - 83;
    loop {
        let (num, den) = if e >= 0 {
            (n, NS_PER_S << e)
        } else {
            (n << (-e), NS_PER_S)
        };
        let q = num / den;
        if q >= 1 << 53 {
            e += 1;
            continue;
        }
        let r = num - q * den;
        let up = 2 * r > den || (2 * r == den && q & 1 == 1);
        let q = q + u128::from(up);
        // q ≤ 2^53 is exact as a double; the scale is a power of two.
        return q as f64 * pow2(e);
    }
}

impl Timestamp {
    /// The epoch.
    pub const ZERO: Timestamp = Timestamp(0);
    /// The latest representable time (for "never").
    pub const MAX: Timestamp = Timestamp(i128::MAX);
    /// The earliest representable time.
    pub const MIN: Timestamp = Timestamp(i128::MIN);

    /// From nanoseconds since the epoch.
    pub const fn from_nanos(ns: i128) -> Timestamp {
        Timestamp(ns)
    }

    /// Nanoseconds since the epoch.
    pub const fn as_nanos(self) -> i128 {
        self.0
    }

    /// From MOOS seconds: the nearest nanosecond (ties to even). NaN maps to
    /// the epoch; beyond ±1.7e29 s (and infinities) saturates.
    pub fn from_secs_f64(s: f64) -> Timestamp {
        let Some((m, e)) = decompose(s) else {
            return if s.is_nan() {
                Timestamp::ZERO
            } else if s > 0.0 {
                Timestamp::MAX
            } else {
                Timestamp::MIN
            };
        };
        // |s| · 1e9 = m · 1e9 · 2^e with m · 1e9 < 2^83.
        let p = u128::from(m) * NS_PER_S;
        let mag = if e >= 0 {
            // Fits while p · 2^e < 2^127.
            if p != 0 && p.leading_zeros() <= e as u32 {
                return if s > 0.0 {
                    Timestamp::MAX
                } else {
                    Timestamp::MIN
                };
            }
            p << e
        } else {
            shr_round_even(p, e.unsigned_abs())
        };
        // mag < 2^127 here, so the cast is exact.
        let v = mag as i128;
        Timestamp(if s.is_sign_negative() { -v } else { v })
    }

    /// As MOOS seconds: the double nearest to this time (ties to even).
    pub fn as_secs_f64(self) -> f64 {
        let mag = nanos_to_secs_abs(self.0);
        if self.0 < 0 {
            -mag
        } else {
            mag
        }
    }

    /// Seconds from `earlier` to `self` (negative if `earlier` is later),
    /// from the exact difference.
    pub fn secs_since(self, earlier: Timestamp) -> f64 {
        Timestamp(self.0.saturating_sub(earlier.0)).as_secs_f64()
    }

    /// Time elapsed since `earlier`, zero if `earlier` is later.
    pub fn saturating_since(self, earlier: Timestamp) -> Duration {
        let d = self.0.saturating_sub(earlier.0);
        if d <= 0 {
            return Duration::ZERO;
        }
        let d = d as u128;
        let secs = u64::try_from(d / NS_PER_S).unwrap_or(u64::MAX);
        // The remainder is below 1e9.
        Duration::new(secs, (d % NS_PER_S) as u32)
    }

    /// This time multiplied by `factor` (a MOOS time warp), rounded to the
    /// nearest nanosecond from the exact product; saturates. A non-finite
    /// factor gives the epoch.
    pub fn scaled(self, factor: f64) -> Timestamp {
        if factor == 1.0 {
            return self;
        }
        let Some((m, e)) = decompose(factor) else {
            return Timestamp::ZERO;
        };
        let neg = (self.0 < 0) != factor.is_sign_negative();
        let a = self.0.unsigned_abs();
        // a · m · 2^e, saturating where it leaves i128.
        let Some(p) = a.checked_mul(u128::from(m)) else {
            return if neg { Timestamp::MIN } else { Timestamp::MAX };
        };
        let mag = if e >= 0 {
            if p != 0 && p.leading_zeros() <= e as u32 {
                return if neg { Timestamp::MIN } else { Timestamp::MAX };
            }
            p << e
        } else {
            shr_round_even(p, e.unsigned_abs())
        };
        let Ok(v) = i128::try_from(mag) else {
            return if neg { Timestamp::MIN } else { Timestamp::MAX };
        };
        Timestamp(if neg { -v } else { v })
    }
}

fn nanos_to_secs_abs(ns: i128) -> f64 {
    match ns.unsigned_abs() {
        0 => 0.0,
        n => nanos_to_secs(n),
    }
}

fn dur_ns(d: Duration) -> i128 {
    // A Duration holds < 2^64 s · 1e9 < 2^94 ns.
    d.as_nanos() as i128
}

impl Add<Duration> for Timestamp {
    type Output = Timestamp;
    fn add(self, d: Duration) -> Timestamp {
        Timestamp(self.0.saturating_add(dur_ns(d)))
    }
}

impl Sub<Duration> for Timestamp {
    type Output = Timestamp;
    fn sub(self, d: Duration) -> Timestamp {
        Timestamp(self.0.saturating_sub(dur_ns(d)))
    }
}

impl fmt::Display for Timestamp {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{:.3}", self.as_secs_f64())
    }
}

/// Unix time now, in nanoseconds (zero before 1970).
fn unix_now() -> Timestamp {
    Timestamp(dur_ns(
        SystemTime::now()
            .duration_since(UNIX_EPOCH)
            .unwrap_or(Duration::ZERO),
    ))
}

/// MOOSDB's clock now: Unix time × `warp` (`MOOSLocalTime`). A non-finite or
/// non-positive warp is 1.
pub fn moos_time_now(warp: f64) -> Timestamp {
    unix_now().scaled(sane_warp(warp))
}

fn sane_warp(warp: f64) -> f64 {
    if warp.is_finite() && warp > 0.0 {
        warp
    } else {
        1.0
    }
}

#[derive(Debug, Clone)]
enum Source {
    Wall { warp: f64 },
    Mock(Arc<Mutex<Timestamp>>),
}

/// A source of [`Timestamp`]s. Cheap to clone; mock clones share their time.
#[derive(Debug, Clone)]
pub struct Clock(Source);

fn read(t: &Mutex<Timestamp>) -> Timestamp {
    // A Timestamp is Copy and always valid: a poisoned lock still holds one.
    *t.lock().unwrap_or_else(|e| e.into_inner())
}

impl Clock {
    /// The system wall clock, unwarped.
    pub fn wall() -> Clock {
        Clock(Source::Wall { warp: 1.0 })
    }

    /// The wall clock with MOOS time warp, as MOOSDB keeps it: Unix time ×
    /// `warp` (a non-finite or non-positive warp is 1).
    pub fn wall_warped(warp: f64) -> Clock {
        Clock(Source::Wall {
            warp: sane_warp(warp),
        })
    }

    /// A simulated clock starting at `start`, and the handle that moves it.
    pub fn mock(start: Timestamp) -> (Clock, MockClock) {
        let t = Arc::new(Mutex::new(start));
        (Clock(Source::Mock(t.clone())), MockClock(t))
    }

    /// The current time.
    pub fn now(&self) -> Timestamp {
        match &self.0 {
            Source::Wall { warp } => unix_now().scaled(*warp),
            Source::Mock(t) => read(t),
        }
    }

    /// The warp factor (1 for a mock clock).
    pub fn warp(&self) -> f64 {
        match &self.0 {
            Source::Wall { warp, .. } => *warp,
            Source::Mock(_) => 1.0,
        }
    }

    /// Whether this is a simulated clock.
    pub fn is_mock(&self) -> bool {
        matches!(self.0, Source::Mock(_))
    }
}

/// Moves a mock [`Clock`] (and all its clones). Cloneable.
#[derive(Debug, Clone)]
pub struct MockClock(Arc<Mutex<Timestamp>>);

impl MockClock {
    /// Advance the simulated time by `d`.
    pub fn advance(&self, d: Duration) {
        let mut t = self.0.lock().unwrap_or_else(|e| e.into_inner());
        *t = *t + d;
    }

    /// Set the simulated time.
    pub fn set(&self, t: Timestamp) {
        *self.0.lock().unwrap_or_else(|e| e.into_inner()) = t;
    }

    /// The simulated time.
    pub fn now(&self) -> Timestamp {
        read(&self.0)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    #[test]
    fn mock_clones_share_time() {
        let (clock, mock) = Clock::mock(Timestamp::from_secs_f64(100.0));
        let c2 = clock.clone();
        mock.advance(Duration::from_millis(1500));
        assert_eq!(clock.now(), Timestamp::from_nanos(101_500_000_000));
        assert_eq!(c2.now(), clock.now());
        mock.set(Timestamp::ZERO);
        assert_eq!(c2.now(), Timestamp::ZERO);
        assert!(clock.is_mock());
    }

    #[test]
    fn secs_conversions() {
        let t = Timestamp::from_secs_f64(1.25);
        assert_eq!(t.as_nanos(), 1_250_000_000);
        assert_eq!(t.as_secs_f64(), 1.25);
        assert_eq!(Timestamp::from_secs_f64(f64::NAN), Timestamp::ZERO);
        assert_eq!(Timestamp::from_secs_f64(1e300), Timestamp::MAX);
        assert_eq!(Timestamp::from_secs_f64(f64::NEG_INFINITY), Timestamp::MIN);
        assert_eq!(Timestamp::from_secs_f64(-0.0), Timestamp::ZERO);
        assert_eq!(Timestamp::from_secs_f64(5e-324), Timestamp::ZERO);
        assert_eq!(Timestamp::from_secs_f64(-1.25).as_nanos(), -1_250_000_000);
        assert_eq!(Timestamp::from_secs_f64(-1.25).as_secs_f64(), -1.25);
        // Ties go to even: 2^-10 s = 976562.5 ns.
        assert_eq!(Timestamp::from_secs_f64(0.0009765625).as_nanos(), 976_562);
        assert_eq!(Timestamp::from_secs_f64(0.0029296875).as_nanos(), 2_929_688);
        assert_eq!(
            (t + Duration::from_secs(1)).saturating_since(t),
            Duration::from_secs(1)
        );
        assert_eq!(
            t.saturating_since(t + Duration::from_secs(1)),
            Duration::ZERO
        );
        assert_eq!(t.secs_since(t + Duration::from_millis(500)), -0.5);
    }

    /// The numbers: warp 10 and 100 absolute times survive, where
    /// i64 nanoseconds clamped them to 9.22e9 s.
    #[test]
    fn r9_warped_moos_times_do_not_saturate() {
        for s in [17_971_232_189.071_94, 1.8e10, 1.75e11, 1.8e11 + 0.25] {
            assert_eq!(Timestamp::from_secs_f64(s).as_secs_f64(), s);
        }
        let t = Timestamp::from_secs_f64(1.75e11);
        assert_eq!((t + Duration::from_millis(1)).secs_since(t), 0.001);
    }

    #[test]
    fn scaled_is_exact() {
        let t = Timestamp::from_nanos(1_750_000_000_123_456_789);
        assert_eq!(t.scaled(10.0).as_nanos(), 17_500_000_001_234_567_890);
        assert_eq!(t.scaled(100.0).as_nanos(), 175_000_000_012_345_678_900);
        assert_eq!(t.scaled(0.5).as_nanos(), 875_000_000_061_728_394);
        assert_eq!(t.scaled(1.0), t);
        assert_eq!(t.scaled(f64::NAN), Timestamp::ZERO);
        assert_eq!(Timestamp::MAX.scaled(2.0), Timestamp::MAX);
        assert_eq!(Timestamp::MAX.scaled(-2.0), Timestamp::MIN);
    }

    #[test]
    fn warped_wall_is_unix_time_times_warp() {
        let plain = Clock::wall();
        let warped = Clock::wall_warped(100.0);
        let a0 = plain.now();
        let w = warped.now();
        let a1 = plain.now();
        assert!(
            w >= a0.scaled(100.0) && w <= a1.scaled(100.0),
            "{w} vs {a0}"
        );
        assert!(w.as_secs_f64() > 1.0e11);
        assert_eq!(Clock::wall_warped(-3.0).warp(), 1.0);
        let m = moos_time_now(10.0);
        assert!((m.as_secs_f64() / 10.0 - a1.as_secs_f64()).abs() < 5.0);
    }

    /// The nearest nanosecond to `x` from its exact decimal expansion (an
    /// oracle independent of the integer arithmetic above).
    fn oracle_nanos(x: f64) -> i128 {
        let s = format!("{:.40}", x.abs());
        let (int, frac) = s.split_once('.').unwrap();
        let digits: Vec<u8> = frac.bytes().map(|b| b - b'0').collect();
        let head: i128 = frac[..9].parse().unwrap();
        let mut ns = int.parse::<i128>().unwrap() * 1_000_000_000 + head;
        let rest = &digits[9..];
        let first = rest[0];
        let tail_nonzero = rest[1..].iter().any(|&d| d != 0);
        let up = first > 5 || (first == 5 && (tail_nonzero || head % 2 == 1));
        if up {
            ns += 1;
        }
        if x.is_sign_negative() {
            -ns
        } else {
            ns
        }
    }

    fn any_time() -> impl Strategy<Value = f64> {
        prop_oneof![
            // Absolute MOOS times from 2^23 s to past Unix time × 100, by bits
            // (every binade equally) and by value.
            (0x4160_0000_0000_0000u64..0x4250_0000_0000_0000u64).prop_map(f64::from_bits),
            1.0e9f64..2.0e11,
            // Warp 1, 10, 50, 100 magnitudes around today.
            (
                1.7e9f64..1.9e9,
                prop::sample::select(vec![1.0, 10.0, 50.0, 100.0])
            )
                .prop_map(|(t, w)| t * w),
        ]
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(4000))]

        /// f64 → Timestamp → f64 gives back the same double over the whole
        /// MOOS range, and both directions are correctly rounded.
        #[test]
        fn wire_times_round_trip(t in any_time(), neg in any::<bool>()) {
            let t = if neg { -t } else { t };
            let ts = Timestamp::from_secs_f64(t);
            prop_assert_eq!(ts.as_nanos(), oracle_nanos(t));
            prop_assert_eq!(ts.as_secs_f64().to_bits(), t.to_bits());
        }

        /// Nanoseconds → f64 is the correctly rounded quotient (Rust's
        /// decimal parser is correctly rounded), over all of i128's MOOS-ish
        /// range including warp-100 magnitudes.
        #[test]
        fn nanos_to_f64_correctly_rounded(
            ns in prop_oneof![
                0i128..(1i128 << 60),
                (1i128 << 60)..(1i128 << 90),
                any::<i64>().prop_map(i128::from),
                (1.7e20f64..1.9e20).prop_map(|x| x as i128),
            ],
        ) {
            let n = ns.unsigned_abs();
            let text = format!("{}{}.{:09}", if ns < 0 { "-" } else { "" }, n / 1_000_000_000, n % 1_000_000_000);
            let want: f64 = text.parse().unwrap();
            prop_assert_eq!(Timestamp::from_nanos(ns).as_secs_f64().to_bits(), want.to_bits());
        }

        /// The split fast path agrees with the integer-only conversion.
        #[test]
        fn fast_path_matches_exact(n in (1u128 << 53)..(1u128 << 73)) {
            prop_assert_eq!(nanos_to_secs(n).to_bits(), nanos_to_secs_exact(n).to_bits());
        }

        /// Small times written with at most 9 decimals round-trip too.
        #[test]
        fn decimal_times_round_trip(ns in -(1i128 << 62)..(1i128 << 62)) {
            let n = ns.unsigned_abs();
            let text = format!("{}{}.{:09}", if ns < 0 { "-" } else { "" }, n / 1_000_000_000, n % 1_000_000_000);
            let x: f64 = text.parse().unwrap();
            prop_assert_eq!(Timestamp::from_secs_f64(x).as_secs_f64().to_bits(), x.to_bits());
        }

        /// Arithmetic with durations never panics and is exact in range.
        #[test]
        fn duration_arithmetic(t in any_time(), ms in 0u64..10_000_000) {
            let ts = Timestamp::from_secs_f64(t);
            let d = Duration::from_millis(ms);
            prop_assert_eq!((ts + d).saturating_since(ts), d);
            prop_assert_eq!((ts + d) - d, ts);
        }
    }
}
