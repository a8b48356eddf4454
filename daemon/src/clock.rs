//! Time as an input (STYLE §2.4, §5.5): a [`Timestamp`] newtype of integer
//! nanoseconds and a [`Clock`] that is either the wall clock (optionally
//! warped, as `MOOSTimeWarp`, spec §12.7) or a mock whose clones share one
//! simulated time, advanced by a [`MockClock`] handle.
//!
//! MOOS time appears as `f64` seconds only at the wire, through
//! [`Timestamp::as_secs_f64`] and [`Timestamp::from_secs_f64`].
//!
//! Deviation: MOOS warps absolute time (Unix time × warp, so warp 10 gives
//! ~1.8e10 s). That does not fit i64 nanoseconds beyond warp ≈ 5, so a warped
//! [`Clock`] here starts at the real Unix time when it is made and then runs
//! `warp` times faster: the same rate, a different absolute offset.

use std::fmt;
use std::ops::{Add, Sub};
use std::sync::atomic::{AtomicI64, Ordering};
use std::sync::Arc;
use std::time::{Duration, SystemTime, UNIX_EPOCH};

/// A point in (MOOS) time: nanoseconds since the Unix epoch, possibly warped.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash, Default)]
pub struct Timestamp(i64);

impl Timestamp {
    /// The epoch.
    pub const ZERO: Timestamp = Timestamp(0);

    /// From nanoseconds since the epoch.
    pub const fn from_nanos(ns: i64) -> Timestamp {
        Timestamp(ns)
    }

    /// Nanoseconds since the epoch.
    pub const fn as_nanos(self) -> i64 {
        self.0
    }

    /// From MOOS seconds (saturating; NaN maps to the epoch).
    pub fn from_secs_f64(s: f64) -> Timestamp {
        // `as` from f64 saturates and maps NaN to 0: no UB, no panic.
        Timestamp((s * 1e9) as i64)
    }

    /// As MOOS seconds.
    pub fn as_secs_f64(self) -> f64 {
        self.0 as f64 / 1e9
    }

    /// Time elapsed since `earlier`, zero if `earlier` is later.
    pub fn saturating_since(self, earlier: Timestamp) -> Duration {
        u64::try_from(self.0.saturating_sub(earlier.0))
            .map(Duration::from_nanos)
            .unwrap_or(Duration::ZERO)
    }
}

fn dur_ns(d: Duration) -> i64 {
    i64::try_from(d.as_nanos()).unwrap_or(i64::MAX)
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

fn unix_now() -> Duration {
    SystemTime::now()
        .duration_since(UNIX_EPOCH)
        .unwrap_or(Duration::ZERO)
}

#[derive(Debug, Clone)]
enum Source {
    Wall { warp: f64, origin: Duration },
    Mock(Arc<AtomicI64>),
}

/// A source of [`Timestamp`]s. Cheap to clone; mock clones share their time.
#[derive(Debug, Clone)]
pub struct Clock(Source);

impl Clock {
    /// The system wall clock, unwarped.
    pub fn wall() -> Clock {
        Clock(Source::Wall {
            warp: 1.0,
            origin: Duration::ZERO,
        })
    }

    /// The wall clock with MOOS time warp: from the Unix time of this call it
    /// runs `warp` times faster (a non-finite or non-positive warp is 1).
    pub fn wall_warped(warp: f64) -> Clock {
        let warp = if warp.is_finite() && warp > 0.0 {
            warp
        } else {
            1.0
        };
        Clock(Source::Wall {
            warp,
            origin: unix_now(),
        })
    }

    /// A simulated clock starting at `start`, and the handle that moves it.
    pub fn mock(start: Timestamp) -> (Clock, MockClock) {
        let t = Arc::new(AtomicI64::new(start.0));
        (Clock(Source::Mock(t.clone())), MockClock(t))
    }

    /// The current time.
    pub fn now(&self) -> Timestamp {
        match &self.0 {
            Source::Wall { warp, origin } => {
                let d = unix_now();
                if *warp == 1.0 {
                    Timestamp(dur_ns(d))
                } else {
                    let run = d.saturating_sub(*origin).as_secs_f64() * warp;
                    Timestamp(dur_ns(*origin))
                        + Duration::try_from_secs_f64(run).unwrap_or(Duration::MAX)
                }
            }
            Source::Mock(t) => Timestamp(t.load(Ordering::Acquire)),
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
pub struct MockClock(Arc<AtomicI64>);

impl MockClock {
    /// Advance the simulated time by `d`.
    pub fn advance(&self, d: Duration) {
        self.0.fetch_add(dur_ns(d), Ordering::AcqRel);
    }

    /// Set the simulated time.
    pub fn set(&self, t: Timestamp) {
        self.0.store(t.0, Ordering::Release);
    }

    /// The simulated time.
    pub fn now(&self) -> Timestamp {
        Timestamp(self.0.load(Ordering::Acquire))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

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
        assert_eq!(Timestamp::from_secs_f64(1e300).as_nanos(), i64::MAX);
        assert_eq!(
            (t + Duration::from_secs(1)).saturating_since(t),
            Duration::from_secs(1)
        );
        assert_eq!(
            t.saturating_since(t + Duration::from_secs(1)),
            Duration::ZERO
        );
    }

    #[test]
    fn warped_wall_runs_faster() {
        let plain = Clock::wall();
        let warped = Clock::wall_warped(1000.0);
        let (a0, w0) = (plain.now(), warped.now());
        std::thread::sleep(Duration::from_millis(20));
        let (a1, w1) = (plain.now(), warped.now());
        let da = a1.saturating_since(a0).as_secs_f64();
        let dw = w1.saturating_since(w0).as_secs_f64();
        assert!(dw > 100.0 * da, "{dw} vs {da}");
        assert!((w0.as_secs_f64() - a0.as_secs_f64()).abs() < 5.0);
        assert_eq!(Clock::wall_warped(-3.0).warp(), 1.0);
    }
}
