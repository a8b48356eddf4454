//! Linear extrapolation of a contact's last reported position with speed decay (spec
//! §10.4 item 2, MOOS-IvP `LinearExtrapolator`).
//!
//! A report gives a position, heading, speed and time. At a later time the contact is
//! assumed to have moved along its heading: at full speed for the first `decay_start`
//! seconds of the report's age, then with a speed falling linearly to zero at
//! `decay_end` (the distance of that stretch is the mean speed times its duration), and
//! not at all after that ("decay maxed"). With both decay values −1 there is no decay.
//! A time more than 0.1 s before the report (clock skew) or a decay range that ends
//! before it starts is a failure that leaves the position where it was reported.

use crate::geometry::angle::project_point;

/// Why an extrapolation could not be made (the position returned is the reported one).
#[derive(Debug, Clone, Copy, PartialEq, thiserror::Error)]
pub enum ExtrapolationError {
    /// No position was ever set.
    #[error("unknown contact position")]
    NoPosition,
    /// The decay range ends before it starts.
    #[error("invalid decay range")]
    BadDecay,
    /// The requested time is more than 0.1 s before the report.
    #[error("negative delta time, possible clock skew, delta_time={0:.5}")]
    NegativeAge(f64),
}

/// A contact's last report and the decay policy used to move it forward in time.
#[derive(Debug, Clone, PartialEq)]
pub struct LinearExtrapolator {
    decay_start: f64,
    decay_end: f64,
    pos: Option<(f64, f64, f64, f64, f64)>,
    decay_maxed: bool,
}

impl Default for LinearExtrapolator {
    fn default() -> Self {
        LinearExtrapolator {
            decay_start: -1.0,
            decay_end: -1.0,
            pos: None,
            decay_maxed: false,
        }
    }
}

impl LinearExtrapolator {
    /// An extrapolator without a position, decaying from `start` to `end` seconds.
    pub fn with_decay(start: f64, end: f64) -> Self {
        let mut e = LinearExtrapolator::default();
        e.set_decay(start, end);
        e
    }

    /// Sets the decay window; `(-1, -1)` turns decay off. Returns false (and keeps the
    /// old window) for other negative values or `start > end`.
    pub fn set_decay(&mut self, start: f64, end: f64) -> bool {
        if start == -1.0 && end == -1.0 {
        } else if start < 0.0 || end < 0.0 || start > end || !start.is_finite() || !end.is_finite()
        {
            return false;
        }
        self.decay_start = start;
        self.decay_end = end;
        true
    }

    /// The decay window `(start, end)`.
    pub fn decay(&self) -> (f64, f64) {
        (self.decay_start, self.decay_end)
    }

    /// Records a report: position, speed (m/s), heading (degrees) and report time.
    pub fn set_position(&mut self, x: f64, y: f64, spd: f64, hdg: f64, time: f64) {
        self.pos = Some((x, y, spd, hdg, time));
    }

    /// True if the last successful extrapolation was past the end of the decay window.
    pub fn is_decay_maxed(&self) -> bool {
        self.decay_maxed
    }

    /// The extrapolated position at `time`. On error the reported position (or (0,0)
    /// without one) is returned alongside the reason.
    pub fn position(&mut self, time: f64) -> Result<(f64, f64), ((f64, f64), ExtrapolationError)> {
        let Some((x, y, spd, hdg, t0)) = self.pos else {
            return Err(((0.0, 0.0), ExtrapolationError::NoPosition));
        };
        let decay_on = self.decay_start >= 0.0 || self.decay_end >= 0.0;
        if decay_on && self.decay_end < self.decay_start {
            return Err(((x, y), ExtrapolationError::BadDecay));
        }
        let age = time - t0;
        if age < -0.1 || age.is_nan() {
            return Err(((x, y), ExtrapolationError::NegativeAge(age)));
        }
        if age == 0.0 {
            return Ok((x, y));
        }
        self.decay_maxed = false;
        let dist = if !decay_on || age <= self.decay_start {
            spd * age
        } else {
            let mut d = spd * self.decay_start;
            let range = self.decay_end - self.decay_start;
            if age <= self.decay_end {
                let decay_time = age - self.decay_start;
                let curr = spd - (spd / range) * decay_time;
                d += (spd + curr) / 2.0 * decay_time;
            } else {
                self.decay_maxed = true;
                d += spd / 2.0 * range;
            }
            d
        };
        Ok(project_point(hdg, dist, x, y))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn close(a: (f64, f64), b: (f64, f64)) -> bool {
        (a.0 - b.0).abs() < 1e-9 && (a.1 - b.1).abs() < 1e-9
    }

    #[test]
    fn full_speed_then_decay_then_stopped() {
        let mut e = LinearExtrapolator::with_decay(10.0, 20.0);
        e.set_position(0.0, 0.0, 2.0, 0.0, 100.0);
        assert!(close(e.position(100.0).unwrap(), (0.0, 0.0)));
        assert!(close(e.position(105.0).unwrap(), (0.0, 10.0)));
        assert!(close(e.position(110.0).unwrap(), (0.0, 20.0)));
        // Half-way through the decay: speed 1, mean 1.5 over 5 s.
        assert!(close(e.position(115.0).unwrap(), (0.0, 27.5)));
        assert!(!e.is_decay_maxed());
        // After the window: 20 + 2/2·10 = 30, and stays there.
        assert!(close(e.position(120.5).unwrap(), (0.0, 30.0)));
        assert!(e.is_decay_maxed());
        assert!(close(e.position(500.0).unwrap(), (0.0, 30.0)));
    }

    #[test]
    fn no_decay_and_errors() {
        let mut e = LinearExtrapolator::default();
        assert_eq!(
            e.position(1.0).unwrap_err().1,
            ExtrapolationError::NoPosition
        );
        e.set_position(5.0, 5.0, 1.0, 90.0, 10.0);
        assert!(close(e.position(110.0).unwrap(), (105.0, 5.0)));
        let (p, why) = e.position(9.0).unwrap_err();
        assert_eq!(p, (5.0, 5.0));
        assert!(matches!(why, ExtrapolationError::NegativeAge(_)));
        assert!(
            close(e.position(9.95).unwrap(), (4.95, 5.0)),
            "small skew tolerated"
        );
        assert!(!e.set_decay(5.0, 1.0));
        assert!(!e.set_decay(-2.0, 1.0));
        assert_eq!(e.decay(), (-1.0, -1.0));
    }
}
