//! Time measured inside a helm iteration, for `IVPHELM_CPU`, `IVPHELM_CREATE_CPU`,
//! `IVPHELM_LOOP_CPU` and the timing fields of `IVPHELM_SUMMARY` (spec §4.5 steps 2,
//! 19, 22; §4.10).
//!
//! The helm reads no clock: a caller that wants real figures passes a [`TickClock`] to
//! [`Helm::tick_timed`](super::Helm::tick_timed) — the daemon wraps a monotonic clock,
//! a test or a replay passes [`NoClock`] (what [`Helm::tick`](super::Helm::tick)
//! uses), so every value is 0 and outputs stay deterministic. The helm asks the clock
//! for the time at the phase boundaries of the decision (behaviours, solve) and for
//! the process's CPU load (the AppCasting `GetCPULoad()` the reference posts as
//! `IVPHELM_CPU`).

/// A source of elapsed time and CPU load, owned by the caller.
pub trait TickClock {
    /// Seconds since an arbitrary origin, non-decreasing.
    fn seconds(&mut self) -> f64;
    /// The process's CPU load (percent), as posted in `IVPHELM_CPU`.
    fn cpu_load(&mut self) -> f64 {
        0.0
    }
}

/// The clock of deterministic runs: time stands still, the load is 0.
#[derive(Debug, Clone, Copy, Default)]
pub struct NoClock;

impl TickClock for NoClock {
    fn seconds(&mut self) -> f64 {
        0.0
    }
}

/// Timing of one deciding iteration: create (behaviours), solve, and per-behaviour
/// time, in seconds; the maxima over the helm's life.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct IterTiming {
    /// Time in the behaviours' run-state machines this iteration.
    pub create: f64,
    /// Time in the solver this iteration.
    pub solve: f64,
    /// Largest `create` so far.
    pub max_create: f64,
    /// Largest `solve` so far.
    pub max_solve: f64,
    /// Largest `create + solve` so far.
    pub max_loop: f64,
}

impl IterTiming {
    /// Records one iteration's times and updates the maxima.
    pub fn record(&mut self, create: f64, solve: f64) {
        self.create = create.max(0.0);
        self.solve = solve.max(0.0);
        self.max_create = self.max_create.max(self.create);
        self.max_solve = self.max_solve.max(self.solve);
        self.max_loop = self.max_loop.max(self.create + self.solve);
    }

    /// `create + solve`, the reference's loop time.
    pub fn loop_time(&self) -> f64 {
        self.create + self.solve
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn maxima_follow_the_largest_iteration() {
        let mut t = IterTiming::default();
        t.record(0.02, 0.01);
        t.record(0.01, 0.03);
        assert_eq!((t.create, t.solve), (0.01, 0.03));
        assert_eq!((t.max_create, t.max_solve), (0.02, 0.03));
        assert!((t.max_loop - 0.04).abs() < 1e-12);
        assert!((t.loop_time() - 0.04).abs() < 1e-12);
        assert_eq!(NoClock.seconds(), 0.0);
        assert_eq!(NoClock.cpu_load(), 0.0);
    }
}
