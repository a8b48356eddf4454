//! BHV_ConstantHeading: a fixed preferred heading (spec §8.4).
//!
//! Objective: ZAIC_PEAK over `course` with value wrap, summit `heading` (snapped to the
//! nearest domain value), `peakwidth` 10, `basewidth` 170, `summitdelta` 25, utilities
//! 0..100; pwt = priority. Default `duration` 0 (quirk §14.3). With `complete_thresh`
//! ≥ 0 the behaviour completes once |heading error| < thresh. `heading_mismatch_var`
//! receives the absolute heading error each running iteration.

use super::{parse_num, Behavior, BehaviorCore, BhvCtx, PeakShape};
use crate::ivp::{IvpFunction, Snap};

/// BHV_ConstantHeading.
#[derive(Debug, Clone)]
pub struct ConstantHeading {
    heading: f64,
    shape: PeakShape,
    complete_thresh: f64,
    mismatch_var: Option<String>,
}

impl ConstantHeading {
    /// Defaults of §8.4.
    pub fn new() -> Self {
        ConstantHeading {
            heading: 0.0,
            shape: PeakShape {
                peakwidth: 10.0,
                basewidth: 170.0,
                summitdelta: 25.0,
            },
            complete_thresh: -1.0,
            mismatch_var: None,
        }
    }
}

impl Default for ConstantHeading {
    fn default() -> Self {
        Self::new()
    }
}

/// Absolute difference of two headings in [0, 180].
fn heading_error(a: f64, b: f64) -> f64 {
    let d = (a - b).rem_euclid(360.0);
    if d > 180.0 {
        360.0 - d
    } else {
        d
    }
}

impl Behavior for ConstantHeading {
    fn kind(&self) -> &'static str {
        "BHV_ConstantHeading"
    }
    fn sub_domain_vars(&self) -> &'static [&'static str] {
        &["course"]
    }
    fn default_duration(&self) -> Option<f64> {
        Some(0.0)
    }
    fn info_vars(&self) -> &'static [&'static str] {
        &["NAV_HEADING"]
    }
    fn set_param(&mut self, core: &mut BehaviorCore, param: &str, value: &str) -> bool {
        let n = parse_num(value);
        match (param, n) {
            ("heading", Some(v)) => {
                let v = v.rem_euclid(360.0);
                self.heading = match core.domain.get("course") {
                    Some(d) => d.value(d.index_of(v, Snap::Nearest)),
                    None => v,
                };
            }
            ("complete_thresh", Some(v)) => self.complete_thresh = v,
            ("heading_mismatch_var", _) if !value.trim().is_empty() => {
                self.mismatch_var = Some(value.trim().to_string())
            }
            _ => return self.shape.set_param(param, n),
        }
        true
    }
    fn on_run_state(&mut self, core: &mut BehaviorCore, ctx: &BhvCtx) -> Option<IvpFunction> {
        let nav = ctx.info.double_val("NAV_HEADING");
        if let (Some(var), Some(h)) = (&self.mismatch_var, nav) {
            let var = var.clone();
            core.post(&var, heading_error(self.heading, h));
        }
        if let Some(h) = nav {
            if self.complete_thresh >= 0.0 && heading_error(self.heading, h) < self.complete_thresh
            {
                core.set_complete(ctx.info, &|n| self.macro_value(n));
                return None;
            }
        }
        self.shape.objective(core, "course", self.heading, true)
    }
    fn macro_value(&self, name: &str) -> Option<String> {
        (name == "HEADING").then(|| crate::logic::format_double(self.heading))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn heading_error_wraps() {
        assert_eq!(heading_error(350.0, 10.0), 20.0);
        assert_eq!(heading_error(10.0, 350.0), 20.0);
        assert_eq!(heading_error(90.0, 270.0), 180.0);
    }
}
