//! BHV_MaxSpeed: a speed ceiling (spec §8.5), a constraint behaviour (not a goal for
//! `goals_mandatory`).
//!
//! Objective: ZAIC_LEQ over `speed` with summit `max_speed` (default 1) and base width
//! `basewidth` / `tolerance` (default 0.5), utilities 0..100; pwt = priority. Every run
//! posts `max_speed − NAV_SPEED` to `speed_slack_var` when one is named; a missing
//! `NAV_SPEED` only warns.

use super::course_speed::leq;
use super::max_depth::post_leq_warnings;
use super::{parse_num, Behavior, BehaviorCore, BhvCtx};
use crate::ivp::IvpFunction;

/// BHV_MaxSpeed.
#[derive(Debug, Clone)]
pub struct MaxSpeed {
    max_speed: f64,
    basewidth: f64,
    slack_var: Option<String>,
}

impl MaxSpeed {
    /// Defaults of §8.5.
    pub fn new() -> Self {
        MaxSpeed {
            max_speed: 1.0,
            basewidth: 0.5,
            slack_var: None,
        }
    }
}

impl Default for MaxSpeed {
    fn default() -> Self {
        Self::new()
    }
}

impl Behavior for MaxSpeed {
    fn kind(&self) -> &'static str {
        "BHV_MaxSpeed"
    }
    fn sub_domain_vars(&self) -> &'static [&'static str] {
        &["speed"]
    }
    fn info_vars(&self) -> &'static [&'static str] {
        &["NAV_SPEED"]
    }
    fn is_constraint(&self) -> bool {
        true
    }
    fn set_param(&mut self, _core: &mut BehaviorCore, param: &str, value: &str) -> bool {
        let v = value.trim();
        match (param, parse_num(v)) {
            ("max_speed", Some(s)) => self.max_speed = s.max(0.0),
            ("basewidth" | "tolerance", Some(w)) => self.basewidth = w.max(0.0),
            ("speed_slack_var", _) if !v.is_empty() && !v.contains(char::is_whitespace) => {
                self.slack_var = Some(v.to_string())
            }
            _ => return false,
        }
        true
    }
    fn on_run_state(&mut self, core: &mut BehaviorCore, ctx: &BhvCtx) -> Option<IvpFunction> {
        match ctx.info.double_val("NAV_SPEED") {
            Some(s) => {
                if let Some(var) = self.slack_var.clone() {
                    core.post(&var, self.max_speed - s);
                }
            }
            None => core.post_wmessage("No ownship SPEED info in info_buffer."),
        }
        if core.domain.get("speed").is_none() {
            core.post_emessage("No 'speed' variable in the helm domain");
            return None;
        }
        let Some(mut f) = leq(core, "speed", self.max_speed, self.basewidth, 0.0) else {
            core.post_emessage("Unable to generate max-speed IvP function");
            return None;
        };
        f.set_pwt(core.pwt);
        post_leq_warnings(core, "speed", self.max_speed, self.basewidth);
        Some(f)
    }
    fn macro_value(&self, name: &str) -> Option<String> {
        (name == "MAX_SPEED").then(|| crate::logic::format_double(self.max_speed))
    }
}

#[cfg(test)]
mod tests {
    use super::super::test_support::{bhv, run_once, Nav};
    use crate::logic::Value;

    #[test]
    fn objective_is_a_speed_ceiling() {
        let (mut b, mut core) = bhv(
            "BHV_MaxSpeed",
            "speed:0:4:41",
            &[
                ("max_speed", "1.5"),
                ("speed_slack_var", "SLACK"),
                ("pwt", "300"),
            ],
        );
        let (f, posts) = run_once(&mut b, &mut core, &Nav::at(0.0, 0.0, 0.0, 1.0));
        let f = f.expect("function");
        let at = |i: u32| f.eval(&[i]).unwrap();
        assert!(at(15) >= 99.9 && at(0) >= 99.9);
        assert!(at(20) < 1.0, "1.5 + basewidth 0.5 = 2.0: {}", at(20));
        assert!(at(17) < at(16) && at(16) < at(15));
        assert_eq!(f.pwt(), 300.0);
        assert!(posts.contains(&("SLACK".into(), Value::Double(0.5))));
        assert!(b.is_constraint());
        assert!(!b.set_param(&mut core, "max_speed", "fast"));
    }
}
