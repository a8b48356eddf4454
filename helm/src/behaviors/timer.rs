//! BHV_Timer: no objective, only time (spec §8.10). It uses the generic `duration`
//! (completion posts the endflags) and posts, every iteration, the time it has spent
//! idle and running: `var_status_idle` (default `TIMER_IDLE`) and `var_status_running`
//! (default `TIMER_RUNNING`), each with the optional `status_suffix` (a leading `_` is
//! added when missing). Typical use: `duration = 60`, `endflag = DELAY = false`.
//!
//! The times are the behaviour's accumulated idle and running time (the same values as
//! the `DUR_IDLE_TIME` / `DUR_RUN_TIME` macros).

use super::{Behavior, BehaviorCore, BhvCtx};
use crate::ivp::IvpFunction;

/// BHV_Timer.
#[derive(Debug, Clone)]
pub struct Timer {
    var_idle: String,
    var_running: String,
    suffix: String,
}

impl Timer {
    /// Defaults of §8.10.
    pub fn new() -> Self {
        Timer {
            var_idle: "TIMER_IDLE".into(),
            var_running: "TIMER_RUNNING".into(),
            suffix: String::new(),
        }
    }

    fn post_times(&self, core: &mut BehaviorCore) {
        let idle = format!("{}{}", self.var_idle, self.suffix);
        let running = format!("{}{}", self.var_running, self.suffix);
        let (i, r) = (core.idle_time, core.run_time);
        core.post(&idle, i);
        core.post(&running, r);
    }
}

impl Default for Timer {
    fn default() -> Self {
        Self::new()
    }
}

impl Behavior for Timer {
    fn kind(&self) -> &'static str {
        "BHV_Timer"
    }
    fn sub_domain_vars(&self) -> &'static [&'static str] {
        &[]
    }
    fn set_param(&mut self, _core: &mut BehaviorCore, param: &str, value: &str) -> bool {
        let v = value.trim();
        if v.is_empty() || v.contains(char::is_whitespace) {
            return false;
        }
        match param {
            "var_status_idle" => self.var_idle = v.to_string(),
            "var_status_running" => self.var_running = v.to_string(),
            "status_suffix" => {
                self.suffix = if v.starts_with('_') {
                    v.to_string()
                } else {
                    format!("_{v}")
                }
            }
            _ => return false,
        }
        true
    }
    fn on_idle_state(&mut self, core: &mut BehaviorCore, _ctx: &BhvCtx) {
        self.post_times(core);
    }
    fn on_run_state(&mut self, core: &mut BehaviorCore, _ctx: &BhvCtx) -> Option<IvpFunction> {
        self.post_times(core);
        None
    }
}

#[cfg(test)]
mod tests {
    use super::super::test_support::{Driver, Nav};
    use super::super::RunState;
    use crate::logic::Value;

    #[test]
    fn times_accumulate_and_duration_ends_it() {
        let mut d = Driver::new(
            "BHV_Timer",
            "course:0:359:360 speed:0:4:41",
            &[
                ("duration", "3"),
                ("endflag", "DELAY = false"),
                ("condition", "GO = true"),
                ("status_suffix", "T1"),
            ],
        );
        let go = |v: &str| Nav::default().var("GO", v);
        let o = d.step(0.0, &go("false"));
        assert_eq!(o.state, RunState::Idle);
        assert_eq!(o.last("TIMER_IDLE_T1"), Some(&Value::Double(0.0)));
        // Times are accounted after the state hooks ran (§4.7), so each post shows
        // the time up to the previous iteration.
        d.step(1.0, &go("false"));
        let o = d.step(2.0, &go("true"));
        assert_eq!(o.state, RunState::Running, "never a function");
        assert!(o.f.is_none());
        assert_eq!(o.last("TIMER_IDLE_T1"), Some(&Value::Double(1.0)));
        d.step(3.0, &go("true"));
        let o = d.step(4.0, &go("true"));
        assert_eq!(o.last("TIMER_RUNNING_T1"), Some(&Value::Double(1.0)));
        let o = d.step(5.0, &go("true"));
        assert_eq!(o.state, RunState::Completed);
        assert_eq!(o.last("DELAY"), Some(&Value::Str("false".into())));
    }

    #[test]
    fn bad_names_are_rejected() {
        let (mut b, mut core) = super::super::test_support::bhv("BHV_Timer", "speed:0:4:41", &[]);
        assert!(!b.set_param(&mut core, "var_status_idle", "A B"));
        assert!(!b.set_param(&mut core, "bogus", "x"));
    }
}
