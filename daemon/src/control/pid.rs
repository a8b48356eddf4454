//! A scalar PID with the semantics of MOOS-IvP's `ScalarPID` (spec §11.1):
//! `out = kp·e + kd·ė + I`, where `ė` is the mean of the last ≤ 9 finite-difference
//! derivatives, `I += ki·e·dt` clamped to ±integral_limit (and reset to 0 when `ki ≤ 0`),
//! and the output clamped to ±output_limit. The first call has no derivative and `dt = 0`;
//! a call with `dt = 0` returns the previous output; a call with time running backwards
//! returns 0 and changes nothing but the input error (as the reference, whose caller then
//! keeps its zero-initialised output).

use std::collections::VecDeque;

use super::config::PidGains;

/// Derivative history length of the reference (`m_nHistorySize`); it keeps one fewer.
const HISTORY_SIZE: usize = 10;

/// Clamp `v` to ±|limit| the reference's way: `|v| >= |limit|` gives `sign(v)·|limit|`.
fn abs_limit(v: f64, limit: f64) -> f64 {
    let l = limit.abs();
    if v.abs() >= l {
        if v < 0.0 {
            -l
        } else {
            l
        }
    } else {
        v
    }
}

/// One PID loop.
#[derive(Debug, Clone, PartialEq)]
pub struct ScalarPid {
    gains: PidGains,
    output_limit: f64,
    e_old: f64,
    old_time: f64,
    out: f64,
    iterations: u64,
    diff_history: VecDeque<f64>,
    e_sum: f64,
    dt: f64,
}

impl ScalarPid {
    /// A loop with the given gains and integral limit, clamping its output to
    /// ±`output_limit`.
    pub fn new(gains: PidGains, output_limit: f64) -> Self {
        ScalarPid {
            gains,
            output_limit,
            e_old: 0.0,
            old_time: 0.0,
            out: 0.0,
            iterations: 0,
            diff_history: VecDeque::with_capacity(HISTORY_SIZE),
            e_sum: 0.0,
            dt: 0.0,
        }
    }

    /// The gains.
    pub fn gains(&self) -> PidGains {
        self.gains
    }

    /// The current integral term.
    pub fn integral(&self) -> f64 {
        self.e_sum
    }

    /// Forget all history (as a freshly constructed loop).
    pub fn reset(&mut self) {
        *self = ScalarPid::new(self.gains, self.output_limit);
    }

    /// Run the loop on error `e` measured at time `t` (seconds) and return the output.
    pub fn run(&mut self, e: f64, t: f64) -> f64 {
        let first = self.iterations == 0;
        self.iterations = self.iterations.saturating_add(1);
        let diff = if first {
            0.0
        } else {
            self.dt = t - self.old_time;
            if self.dt < 0.0 || self.dt.is_nan() {
                return 0.0;
            }
            if self.dt == 0.0 {
                return self.out;
            }
            let now = (e - self.e_old) / self.dt;
            self.diff_history.push_front(now);
            while self.diff_history.len() >= HISTORY_SIZE {
                self.diff_history.pop_back();
            }
            self.diff_history.iter().sum::<f64>() / self.diff_history.len() as f64
        };
        if self.gains.ki > 0.0 {
            self.e_sum += self.gains.ki * e * self.dt;
            self.e_sum = abs_limit(self.e_sum, self.gains.integral_limit);
        } else {
            self.e_sum = 0.0;
        }
        let out = self.gains.kp * e + self.gains.kd * diff + self.e_sum;
        self.out = abs_limit(out, self.output_limit);
        self.e_old = e;
        self.old_time = t;
        self.out
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn gains(kp: f64, kd: f64, ki: f64, il: f64) -> PidGains {
        PidGains {
            kp,
            kd,
            ki,
            integral_limit: il,
        }
    }

    #[test]
    fn proportional_and_output_limit() {
        let mut p = ScalarPid::new(gains(2.0, 0.0, 0.0, 0.0), 100.0);
        assert_eq!(p.run(10.0, 0.0), 20.0);
        assert_eq!(p.run(80.0, 1.0), 100.0);
        assert_eq!(p.run(-80.0, 2.0), -100.0);
    }

    #[test]
    fn integral_is_clamped_and_first_call_has_no_dt() {
        let mut p = ScalarPid::new(gains(0.0, 0.0, 0.5, 0.07), 100.0);
        assert_eq!(p.run(1.0, 10.0), 0.0); // dt = 0 on the first call
        assert!((p.run(0.1, 11.0) - 0.05).abs() < 1e-12);
        assert_eq!(p.run(10.0, 12.0), 0.07);
        assert_eq!(p.run(-100.0, 13.0), -0.07);
        // ki <= 0 resets the integral.
        let mut q = ScalarPid::new(gains(1.0, 0.0, 0.0, 5.0), 100.0);
        q.run(1.0, 0.0);
        q.run(1.0, 1.0);
        assert_eq!(q.integral(), 0.0);
    }

    #[test]
    fn derivative_is_mean_of_last_nine() {
        let mut p = ScalarPid::new(gains(0.0, 1.0, 0.0, 0.0), 1e9);
        assert_eq!(p.run(0.0, 0.0), 0.0);
        // Error grows by 1 per second: derivative 1.
        for k in 1..=5 {
            assert!((p.run(f64::from(k), f64::from(k)) - 1.0).abs() < 1e-12);
        }
        // Then constant: history mean decays; after 9 constant steps it is 0.
        let mut last = 1.0;
        for k in 6..=14 {
            last = p.run(5.0, f64::from(k));
        }
        assert_eq!(last, 0.0);
    }

    #[test]
    fn zero_and_negative_dt() {
        let mut p = ScalarPid::new(gains(1.0, 0.0, 0.0, 0.0), 100.0);
        assert_eq!(p.run(3.0, 5.0), 3.0);
        assert_eq!(p.run(7.0, 5.0), 3.0); // dt = 0: previous output
        assert_eq!(p.run(7.0, 4.0), 0.0); // time backwards
        assert_eq!(p.run(7.0, 6.0), 7.0);
    }
}
