//! BHV_TestFailure: simulates a helm failure when it completes (spec §8.22), for
//! exercising standby helms (s11_kilo).
//!
//! `failure_type = crash` (default) aborts the helm; `burn[,secs]` or `hang[,secs]`
//! stalls the iteration for `secs` (default 3). The trigger is completion, normally
//! through `duration`. No objective function.
//!
//! The helm is pure, so the behaviour cannot stop a process or busy-wait: on completion
//! it hands the helm a [`HelmDirective`] ([`Behavior::take_helm_directive`]). On
//! `Abort` the helm stops posting anything from then on (no `IVPHELM_STATE`
//! heartbeat, so a standby helm takes over, as after the reference's `assert(0)`);
//! `Stall` is reported in the tick's output for the caller to honour.
//!
//! Deviation: an unknown `failure_type` is rejected (the reference accepts the line
//! and keeps the previous type).

use super::{Behavior, BehaviorCore, BhvCtx, HelmDirective};
use crate::ivp::IvpFunction;

/// BHV_TestFailure.
#[derive(Debug, Clone)]
pub struct TestFailure {
    crash: bool,
    burn_secs: f64,
    pending: Option<HelmDirective>,
    fired: bool,
}

impl TestFailure {
    /// Defaults of §8.22: crash.
    pub fn new() -> Self {
        TestFailure {
            crash: true,
            burn_secs: 3.0,
            pending: None,
            fired: false,
        }
    }
}

impl Default for TestFailure {
    fn default() -> Self {
        Self::new()
    }
}

impl Behavior for TestFailure {
    fn kind(&self) -> &'static str {
        "BHV_TestFailure"
    }
    fn sub_domain_vars(&self) -> &'static [&'static str] {
        &[]
    }
    fn set_param(&mut self, _core: &mut BehaviorCore, param: &str, value: &str) -> bool {
        if param != "failure_type" {
            return false;
        }
        let v = value.trim().to_ascii_lowercase();
        if v == "crash" {
            self.crash = true;
            return true;
        }
        if v.starts_with("burn") || v.starts_with("hang") {
            let (kind, secs) = v.split_once(',').unwrap_or((v.as_str(), ""));
            if kind != "burn" && kind != "hang" {
                return false;
            }
            if !secs.trim().is_empty() {
                match super::parse_num(secs) {
                    Some(s) if s >= 0.0 => self.burn_secs = s,
                    _ => return false,
                }
            }
            self.crash = false;
            return true;
        }
        false
    }
    fn on_complete_state(&mut self, _core: &mut BehaviorCore, _ctx: &BhvCtx) {
        if self.fired {
            return;
        }
        self.fired = true;
        self.pending = Some(if self.crash {
            HelmDirective::Abort
        } else {
            HelmDirective::Stall(self.burn_secs)
        });
    }
    fn on_run_state(&mut self, _core: &mut BehaviorCore, _ctx: &BhvCtx) -> Option<IvpFunction> {
        None
    }
    fn take_helm_directive(&mut self) -> Option<HelmDirective> {
        self.pending.take()
    }
}

#[cfg(test)]
mod tests {
    use super::super::test_support::{bhv, Driver, Nav};
    use super::super::{HelmDirective, RunState};

    #[test]
    fn completion_requests_the_failure() {
        let mut d = Driver::new("BHV_TestFailure", "speed:0:4:41", &[("duration", "2")]);
        d.step(0.0, &Nav::default());
        assert_eq!(d.slot.bhv.take_helm_directive(), None);
        d.step(1.0, &Nav::default());
        let o = d.step(2.0, &Nav::default());
        assert_eq!(o.state, RunState::Completed);
        assert_eq!(d.slot.bhv.take_helm_directive(), Some(HelmDirective::Abort));
        assert_eq!(d.slot.bhv.take_helm_directive(), None, "taken once");

        let mut d = Driver::new(
            "BHV_TestFailure",
            "speed:0:4:41",
            &[("duration", "0"), ("failure_type", "hang,5")],
        );
        d.step(0.0, &Nav::default());
        assert_eq!(
            d.slot.bhv.take_helm_directive(),
            Some(HelmDirective::Stall(5.0))
        );
    }

    #[test]
    fn failure_types_parse() {
        let (mut b, mut core) = bhv("BHV_TestFailure", "speed:0:4:41", &[]);
        assert!(b.set_param(&mut core, "failure_type", "burn"));
        assert!(b.set_param(&mut core, "failure_type", "BURN,2.5"));
        assert!(!b.set_param(&mut core, "failure_type", "burn,x"));
        assert!(!b.set_param(&mut core, "failure_type", "explode"));
        assert!(!b.set_param(&mut core, "failure_type", "burnt"));
    }
}
