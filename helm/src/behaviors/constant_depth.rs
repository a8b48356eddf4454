//! BHV_ConstantDepth: a fixed preferred depth (spec §8.4).
//!
//! Objective: ZAIC_PEAK over `depth` with summit `depth` (default 0), `peakwidth` 3,
//! `basewidth` 100, `summitdelta` 50, utilities 0..100; pwt = priority. Default
//! `duration` 0 (quirk §14.3). `depth_mismatch_var` receives |depth − NAV_DEPTH|.

use super::{parse_num, Behavior, BehaviorCore, BhvCtx, PeakShape};
use crate::ivp::IvpFunction;

/// BHV_ConstantDepth.
#[derive(Debug, Clone)]
pub struct ConstantDepth {
    depth: f64,
    shape: PeakShape,
    mismatch_var: Option<String>,
}

impl ConstantDepth {
    /// Defaults of §8.4.
    pub fn new() -> Self {
        ConstantDepth {
            depth: 0.0,
            shape: PeakShape {
                peakwidth: 3.0,
                basewidth: 100.0,
                summitdelta: 50.0,
            },
            mismatch_var: None,
        }
    }
}

impl Default for ConstantDepth {
    fn default() -> Self {
        Self::new()
    }
}

impl Behavior for ConstantDepth {
    fn kind(&self) -> &'static str {
        "BHV_ConstantDepth"
    }
    fn sub_domain_vars(&self) -> &'static [&'static str] {
        &["depth"]
    }
    fn default_duration(&self) -> Option<f64> {
        Some(0.0)
    }
    fn info_vars(&self) -> &'static [&'static str] {
        &["NAV_DEPTH"]
    }
    fn set_param(&mut self, _core: &mut BehaviorCore, param: &str, value: &str) -> bool {
        let n = parse_num(value);
        match (param, n) {
            ("depth", Some(v)) => self.depth = v.max(0.0),
            ("depth_mismatch_var", _) if !value.trim().is_empty() => {
                self.mismatch_var = Some(value.trim().to_string())
            }
            _ => return self.shape.set_param(param, n),
        }
        true
    }
    fn on_run_state(&mut self, core: &mut BehaviorCore, ctx: &BhvCtx) -> Option<IvpFunction> {
        if core.domain.is_empty() {
            core.post_emessage("No 'depth' variable in the helm domain");
            return None;
        }
        if let Some(var) = &self.mismatch_var {
            if let Some(v) = ctx.info.double_val("NAV_DEPTH") {
                let var = var.clone();
                core.post(&var, (self.depth - v).abs());
            }
        }
        self.shape.objective(core, "depth", self.depth, false)
    }
    fn macro_value(&self, name: &str) -> Option<String> {
        (name == "DEPTH").then(|| crate::logic::format_double(self.depth))
    }
}
