//! BHV_ConstantSpeed: a fixed preferred speed (spec §8.4).
//!
//! Objective: ZAIC_PEAK over `speed` with summit `speed`, `peakwidth` (default 0),
//! `basewidth` (0.2) and `summitdelta` (0), utilities 0..100; pwt = priority. Like the
//! reference the type's default `duration` is 0 (quirk §14.3): without an explicit
//! `duration` it completes on its first running iteration. `speed_mismatch_var` names a
//! variable that receives |speed − NAV_SPEED| every running iteration.

use super::{parse_num, Behavior, BehaviorCore, BhvCtx, PeakShape};
use crate::ivp::IvpFunction;

/// BHV_ConstantSpeed.
#[derive(Debug, Clone)]
pub struct ConstantSpeed {
    speed: f64,
    shape: PeakShape,
    mismatch_var: Option<String>,
}

impl ConstantSpeed {
    /// Defaults of §8.4.
    pub fn new() -> Self {
        ConstantSpeed {
            speed: 0.0,
            shape: PeakShape {
                peakwidth: 0.0,
                basewidth: 0.2,
                summitdelta: 0.0,
            },
            mismatch_var: None,
        }
    }
}

impl Default for ConstantSpeed {
    fn default() -> Self {
        Self::new()
    }
}

impl Behavior for ConstantSpeed {
    fn kind(&self) -> &'static str {
        "BHV_ConstantSpeed"
    }
    fn sub_domain_vars(&self) -> &'static [&'static str] {
        &["speed"]
    }
    fn default_duration(&self) -> Option<f64> {
        Some(0.0)
    }
    fn info_vars(&self) -> &'static [&'static str] {
        &["NAV_SPEED"]
    }
    fn set_param(&mut self, core: &mut BehaviorCore, param: &str, value: &str) -> bool {
        let n = parse_num(value);
        match (param, n) {
            ("speed", Some(v)) => {
                let max = core.domain.get("speed").map(|d| d.high()).unwrap_or(v);
                self.speed = v.max(0.0).min(max);
            }
            ("speed_mismatch_var", _) if !value.trim().is_empty() => {
                self.mismatch_var = Some(value.trim().to_string())
            }
            _ => return self.shape.set_param(param, n),
        }
        true
    }
    fn on_run_state(&mut self, core: &mut BehaviorCore, ctx: &BhvCtx) -> Option<IvpFunction> {
        if let Some(var) = &self.mismatch_var {
            if let Some(v) = ctx.info.double_val("NAV_SPEED") {
                let var = var.clone();
                core.post(&var, (self.speed - v).abs());
            }
        }
        self.shape.objective(core, "speed", self.speed, false)
    }
    fn macro_value(&self, name: &str) -> Option<String> {
        (name == "SPEED").then(|| crate::logic::format_double(self.speed))
    }
}
