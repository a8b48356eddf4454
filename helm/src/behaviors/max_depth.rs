//! BHV_MaxDepth: a depth ceiling (spec §8.5), a constraint behaviour (not a goal for
//! `goals_mandatory`).
//!
//! Objective: ZAIC_LEQ over `depth` with summit `max_depth` (default 0) and base width
//! `basewidth` / `tolerance` (default 100), utilities 0..100; pwt = priority. Every run
//! posts `max_depth − NAV_DEPTH` to `depth_slack_var` when one is named; a missing
//! `NAV_DEPTH` only warns. The builder's notes (e.g. a summit outside the domain) are
//! posted as warnings, as the reference posts `getWarnings()`.

use super::course_speed::leq;
use super::{parse_num, Behavior, BehaviorCore, BhvCtx};
use crate::build::ZaicLeq;
use crate::ivp::IvpFunction;

/// BHV_MaxDepth.
#[derive(Debug, Clone)]
pub struct MaxDepth {
    max_depth: f64,
    basewidth: f64,
    slack_var: Option<String>,
}

impl MaxDepth {
    /// Defaults of §8.5.
    pub fn new() -> Self {
        MaxDepth {
            max_depth: 0.0,
            basewidth: 100.0,
            slack_var: None,
        }
    }
}

impl Default for MaxDepth {
    fn default() -> Self {
        Self::new()
    }
}

/// Posts the builder's notes about suspicious parameters as one warning.
pub(crate) fn post_leq_warnings(core: &mut BehaviorCore, var: &str, summit: f64, base: f64) {
    if let Ok(mut z) = ZaicLeq::new(&core.domain, var) {
        if z.set_params(summit, base, 0.0, 0.0, 100.0).is_ok() && !z.hleq().warnings().is_empty() {
            let w = z.hleq().warnings().join(" # ");
            core.post_wmessage(&w);
        }
    }
}

impl Behavior for MaxDepth {
    fn kind(&self) -> &'static str {
        "BHV_MaxDepth"
    }
    fn sub_domain_vars(&self) -> &'static [&'static str] {
        &["depth"]
    }
    fn info_vars(&self) -> &'static [&'static str] {
        &["NAV_DEPTH"]
    }
    fn is_constraint(&self) -> bool {
        true
    }
    fn set_param(&mut self, _core: &mut BehaviorCore, param: &str, value: &str) -> bool {
        let v = value.trim();
        match (param, parse_num(v)) {
            ("max_depth", Some(d)) => self.max_depth = d.max(0.0),
            ("basewidth" | "tolerance", Some(w)) => self.basewidth = w.max(0.0),
            ("depth_slack_var", _) if !v.is_empty() && !v.contains(char::is_whitespace) => {
                self.slack_var = Some(v.to_string())
            }
            _ => return false,
        }
        true
    }
    fn on_run_state(&mut self, core: &mut BehaviorCore, ctx: &BhvCtx) -> Option<IvpFunction> {
        match ctx.info.double_val("NAV_DEPTH") {
            Some(d) => {
                if let Some(var) = self.slack_var.clone() {
                    core.post(&var, self.max_depth - d);
                }
            }
            None => core.post_wmessage("No ownship DEPTH info in info_buffer."),
        }
        if core.domain.get("depth").is_none() {
            core.post_emessage("No 'depth' variable in the helm domain");
            return None;
        }
        let Some(mut f) = leq(core, "depth", self.max_depth, self.basewidth, 0.0) else {
            core.post_emessage("Unable to generate constant-depth IvP function");
            return None;
        };
        f.set_pwt(core.pwt);
        post_leq_warnings(core, "depth", self.max_depth, self.basewidth);
        Some(f)
    }
    fn macro_value(&self, name: &str) -> Option<String> {
        (name == "MAX_DEPTH").then(|| crate::logic::format_double(self.max_depth))
    }
}

#[cfg(test)]
mod tests {
    use super::super::test_support::{bhv, run_once, Nav};
    use crate::logic::Value;

    #[test]
    fn objective_is_a_depth_ceiling() {
        let (mut b, mut core) = bhv(
            "BHV_MaxDepth",
            "depth:0:199:200",
            &[
                ("max_depth", "7"),
                ("tolerance", "1"),
                ("depth_slack_var", "SLACK"),
            ],
        );
        let (f, posts) = run_once(&mut b, &mut core, &Nav::default().depth(5.0));
        let f = f.expect("function");
        let at = |i: u32| f.eval(&[i]).unwrap();
        assert!(at(0) >= 99.9 && at(7) >= 99.9, "{} {}", at(0), at(7));
        assert!(at(8) < 1.0 && at(100) < 1.0);
        assert!(at(6) > at(10));
        assert_eq!(f.pwt(), 100.0);
        assert!(posts.contains(&("SLACK".into(), Value::Double(2.0))));
        assert!(b.is_constraint());
    }

    #[test]
    fn bad_values_are_rejected() {
        let (mut b, mut core) = bhv("BHV_MaxDepth", "depth:0:199:200", &[]);
        assert!(!b.set_param(&mut core, "max_depth", "deep"));
        assert!(!b.set_param(&mut core, "depth_slack_var", "A B"));
        assert!(b.set_param(&mut core, "max_depth", "-3"), "clipped to 0");
        // Missing depth: only a warning, the function is still built.
        let (f, posts) = run_once(&mut b, &mut core, &Nav::default());
        assert!(f.is_some());
        assert!(posts.iter().any(|(v, _)| v == "BHV_WARNING"));
    }
}
