//! BHV_PeriodicSpeed: alternates lazy periods (no function) and busy periods (a speed
//! preference) (spec §8.16).
//!
//! `period_lazy` / `period_busy` (s, > 0), `period_speed` (≥ 0), `basewidth`,
//! `peakwidth`, `summit_delta` (25) shape the busy function ZAIC_PEAK over `speed`
//! (normalised to 0..100, pwt = priority); the deprecated `zaic_*` / `period_*width`
//! spellings are accepted. `initially_busy` starts in the busy mode; with
//! `reset_upon_running` (default true) every idle → running transition restarts a lazy
//! period. Built-in flags, as the reference's constructor sets them: `activeflag =
//! PERIODIC_SPEED=1`, `inactiveflag = PERIODIC_SPEED=0`. Posts `PS_PENDING_ACTIVE`
//! (seconds to the next busy period), `PS_PENDING_INACTIVE` (to the end of the busy
//! one; both rounded above 1 s) and `PS_BUSY_COUNT` (lazy → busy transitions, 0 after
//! each configuration).

use super::nav::post_time_or_int;
use super::{parse_bool, parse_num, zaic_peak, Behavior, BehaviorCore, BhvCtx};
use crate::ivp::IvpFunction;

/// BHV_PeriodicSpeed.
#[derive(Debug, Clone)]
pub struct PeriodicSpeed {
    period_lazy: f64,
    period_busy: f64,
    speed: f64,
    basewidth: f64,
    peakwidth: f64,
    summit_delta: f64,
    reset_upon_running: bool,
    busy: bool,
    mark_needed: bool,
    mark_time: f64,
    busy_count: u32,
    time_to_busy: f64,
    time_to_lazy: f64,
}

impl PeriodicSpeed {
    /// Defaults of §8.16.
    pub fn new() -> Self {
        PeriodicSpeed {
            period_lazy: 0.0,
            period_busy: 0.0,
            speed: 0.0,
            basewidth: 0.0,
            peakwidth: 0.0,
            summit_delta: 25.0,
            reset_upon_running: true,
            busy: false,
            mark_needed: true,
            mark_time: 0.0,
            busy_count: 0,
            time_to_busy: 0.0,
            time_to_lazy: 0.0,
        }
    }

    fn update(&mut self, core: &mut BehaviorCore, now: f64) {
        if self.mark_needed {
            self.mark_needed = false;
            self.mark_time = now;
        }
        let since = now - self.mark_time;
        if self.busy {
            self.time_to_lazy = self.period_busy - since;
            if self.time_to_lazy <= 0.0 {
                self.busy = false;
                self.mark_time = now;
                self.time_to_lazy = 0.0;
            }
        } else {
            self.time_to_busy = self.period_lazy - since;
            if self.time_to_busy <= 0.0 {
                self.busy = true;
                self.mark_time = now;
                self.time_to_busy = 0.0;
                self.busy_count += 1;
                core.post("PS_BUSY_COUNT", f64::from(self.busy_count));
            }
        }
    }

    fn post_status(&self, core: &mut BehaviorCore) {
        post_time_or_int(core, "PS_PENDING_INACTIVE", self.time_to_lazy);
        post_time_or_int(core, "PS_PENDING_ACTIVE", self.time_to_busy);
    }
}

impl Default for PeriodicSpeed {
    fn default() -> Self {
        Self::new()
    }
}

impl Behavior for PeriodicSpeed {
    fn kind(&self) -> &'static str {
        "BHV_PeriodicSpeed"
    }
    fn sub_domain_vars(&self) -> &'static [&'static str] {
        &["speed"]
    }
    fn init_core(&mut self, core: &mut BehaviorCore) {
        // Both are valid flag specs, so these cannot fail.
        let _ = core.set_generic("activeflag", "PERIODIC_SPEED=1");
        let _ = core.set_generic("inactiveflag", "PERIODIC_SPEED=0");
    }
    fn set_param(&mut self, _core: &mut BehaviorCore, param: &str, value: &str) -> bool {
        let n = parse_num(value);
        match (param, n) {
            ("period_busy", Some(v)) if v > 0.0 => self.period_busy = v,
            ("period_lazy", Some(v)) if v > 0.0 => self.period_lazy = v,
            ("period_speed", Some(v)) if v >= 0.0 => self.speed = v,
            ("basewidth" | "zaic_basewidth" | "period_basewidth", Some(v)) if v >= 0.0 => {
                self.basewidth = v
            }
            ("peakwidth" | "zaic_peakwidth" | "period_peakwidth", Some(v)) if v >= 0.0 => {
                self.peakwidth = v
            }
            ("summit_delta" | "zaic_summit_delta", Some(v)) if v >= 0.0 => self.summit_delta = v,
            ("reset_upon_running", _) => match parse_bool(value) {
                Some(b) => self.reset_upon_running = b,
                None => return false,
            },
            ("initially_busy", _) => match value.trim().to_ascii_lowercase().as_str() {
                "true" => {
                    self.busy = true;
                    self.mark_needed = true;
                }
                "false" => {
                    self.busy = false;
                    self.mark_needed = true;
                }
                _ => return false,
            },
            _ => return false,
        }
        true
    }
    fn on_set_param_complete(&mut self, core: &mut BehaviorCore) {
        core.post("PS_BUSY_COUNT", 0.0);
    }
    fn on_idle_state(&mut self, core: &mut BehaviorCore, ctx: &BhvCtx) {
        if self.reset_upon_running {
            self.time_to_busy = self.period_lazy;
            self.time_to_lazy = 0.0;
        } else {
            self.update(core, ctx.info.time());
        }
        self.post_status(core);
    }
    fn on_idle_to_run(&mut self, _core: &mut BehaviorCore, ctx: &BhvCtx) {
        if self.reset_upon_running {
            self.mark_time = ctx.info.time();
            self.busy = false;
        }
    }
    fn on_run_state(&mut self, core: &mut BehaviorCore, ctx: &BhvCtx) -> Option<IvpFunction> {
        self.update(core, ctx.info.time());
        self.post_status(core);
        if !self.busy {
            return None;
        }
        let mut f = zaic_peak(
            &core.domain,
            "speed",
            self.speed,
            self.peakwidth,
            self.basewidth,
            self.summit_delta,
            0.0,
            100.0,
            false,
        )?;
        f.normalize(0.0, 100.0);
        f.set_pwt(core.pwt);
        Some(f)
    }
}

#[cfg(test)]
mod tests {
    use super::super::test_support::{argmax1, Driver, Nav};
    use super::super::RunState;
    use crate::logic::Value;

    #[test]
    fn lazy_busy_cycle_with_flags() {
        let mut d = Driver::new(
            "BHV_PeriodicSpeed",
            "speed:0:4:41",
            &[
                ("period_lazy", "10"),
                ("period_busy", "5"),
                ("period_speed", "2"),
                ("basewidth", "1"),
            ],
        );
        let n = Nav::default();
        let o = d.step(0.0, &n);
        assert_eq!(o.last("PS_BUSY_COUNT"), Some(&Value::Double(0.0)));
        assert_eq!(o.last("PS_PENDING_ACTIVE"), Some(&Value::Double(10.0)));
        assert_eq!(o.state, RunState::Running);
        let o = d.step(4.6, &n);
        assert_eq!(
            o.last("PS_PENDING_ACTIVE"),
            Some(&Value::Double(5.0)),
            "rounded"
        );
        let o = d.step(10.0, &n);
        assert_eq!(o.state, RunState::Active);
        assert_eq!(o.last("PS_BUSY_COUNT"), Some(&Value::Double(1.0)));
        assert_eq!(
            o.last("PERIODIC_SPEED"),
            Some(&Value::Double(1.0)),
            "activeflag"
        );
        let f = o.f.unwrap();
        assert_eq!(argmax1(&f), 20);
        assert!(f.eval(&[25]).unwrap() < f.eval(&[22]).unwrap());
        let o = d.step(14.5, &n);
        assert_eq!(o.last("PS_PENDING_INACTIVE"), Some(&Value::Double(0.5)));
        let o = d.step(15.0, &n);
        assert_eq!(o.state, RunState::Running);
        assert_eq!(
            o.last("PERIODIC_SPEED"),
            Some(&Value::Double(0.0)),
            "inactiveflag"
        );
    }

    #[test]
    fn idle_resets_to_a_lazy_period() {
        let mut d = Driver::new(
            "BHV_PeriodicSpeed",
            "speed:0:4:41",
            &[
                ("period_lazy", "4"),
                ("period_busy", "4"),
                ("initially_busy", "true"),
                ("condition", "GO = true"),
            ],
        );
        let go = |v: &str| Nav::default().var("GO", v);
        let o = d.step(0.0, &go("true"));
        assert_eq!(o.state, RunState::Active, "initially busy");
        let o = d.step(1.0, &go("false"));
        assert_eq!(o.last("PS_PENDING_ACTIVE"), Some(&Value::Double(4.0)));
        let o = d.step(2.0, &go("true"));
        assert_eq!(o.state, RunState::Running, "lazy again after idle");
        let o = d.step(6.0, &go("true"));
        assert_eq!(o.state, RunState::Active);
    }
}
