//! BHV_GoToDepth: a schedule of depth levels, each held for a time (spec §8.18,
//! s10_juliet).
//!
//! `depth = d1[,t1]:d2[,t2]:…` (depths ≥ 0 m, hold times ≥ 0 s, default 0; repeated
//! lines append levels), `repeat` (passes after the first, default 0),
//! `arrival_delta`/`capture_delta` (1 m), `arrival_flag`/`capture_flag` (the behaviour
//! posts `GTD_<name> = <arrivals>`). Each run needs `NAV_DEPTH` (`BHV_ERROR`
//! otherwise): while holding a level it waits out the level's time, then advances
//! (`LEVEL_DEPTH = <next depth>`; past the last level it starts over while repeats are
//! left, else it completes — a perpetual behaviour restarts at the first level — and
//! produces nothing); otherwise it declares arrival within `arrival_delta` of the
//! target or when the depth went past the target since the previous iteration (not on
//! the first one), which starts the hold. Objective: ZAIC_PEAK over `depth` with summit
//! the current level, peak width 0, base width 5, default summit delta; pwt = priority.
//!
//! A behaviour without levels is a configuration error (the reference indexes an
//! empty list, spec §8.18).

use super::{parse_num, zaic_peak, Behavior, BehaviorCore, BhvCtx};
use crate::ivp::IvpFunction;

/// BHV_GoToDepth.
#[derive(Debug, Clone)]
pub struct GoToDepth {
    levels: Vec<(f64, f64)>,
    repeat: u32,
    arrival_delta: f64,
    arrival_flag: Option<String>,
    index: usize,
    prior_depth: f64,
    plateau: bool,
    plateau_start: f64,
    arrivals: u32,
    first: bool,
}

impl GoToDepth {
    /// Defaults of §8.18, no levels.
    pub fn new() -> Self {
        GoToDepth {
            levels: Vec::new(),
            repeat: 0,
            arrival_delta: 1.0,
            arrival_flag: None,
            index: 0,
            prior_depth: 0.0,
            plateau: false,
            plateau_start: 0.0,
            arrivals: 0,
            first: true,
        }
    }

    fn parse_levels(v: &str) -> Option<Vec<(f64, f64)>> {
        let mut out = Vec::new();
        for level in v.split(':') {
            let parts: Vec<&str> = level.split(',').collect();
            if parts.is_empty() || parts.len() > 2 {
                return None;
            }
            let d = parse_num(parts[0])?;
            let t = match parts.get(1) {
                Some(t) => parse_num(t)?,
                None => 0.0,
            };
            if d < 0.0 || t < 0.0 {
                return None;
            }
            out.push((d, t));
        }
        Some(out)
    }

    /// Moves to the next level; `false` when the schedule is over (completed).
    fn increment(&mut self, core: &mut BehaviorCore, ctx: &BhvCtx) -> bool {
        self.index += 1;
        if self.index >= self.levels.len() && self.repeat == 0 {
            core.set_complete(ctx.info, &|_| None);
            if core.perpetual {
                self.index = 0;
                self.first = true;
                self.arrivals = 0;
            }
            return false;
        }
        if self.index >= self.levels.len() {
            self.repeat -= 1;
            self.index = 0;
        }
        core.post("LEVEL_DEPTH", self.levels[self.index].0);
        true
    }

    /// `setNextLevelDepth`: `false` when there is no level to go to this iteration.
    fn next_level(&mut self, core: &mut BehaviorCore, ctx: &BhvCtx) -> bool {
        let Some(depth) = ctx.info.double_val("NAV_DEPTH") else {
            core.post_emessage("No ownship Depth info in Helm info_buffer.");
            return false;
        };
        let now = ctx.info.time();
        if self.plateau {
            if now - self.plateau_start >= self.levels[self.index].1 {
                self.plateau = false;
                if !self.increment(core, ctx) {
                    return false;
                }
            } else {
                return true;
            }
        }
        let target = self.levels[self.index].0;
        let mut arrived = (depth - target).abs() <= self.arrival_delta;
        if !self.first {
            let down = depth >= target && target >= self.prior_depth;
            let up = depth <= target && target <= self.prior_depth;
            arrived |= down || up;
        }
        if arrived {
            self.arrivals += 1;
            if let Some(var) = self.arrival_flag.clone() {
                core.post(&var, f64::from(self.arrivals));
            }
            self.plateau = true;
            self.plateau_start = now;
        }
        self.prior_depth = depth;
        true
    }
}

impl Default for GoToDepth {
    fn default() -> Self {
        Self::new()
    }
}

impl Behavior for GoToDepth {
    fn kind(&self) -> &'static str {
        "BHV_GoToDepth"
    }
    fn sub_domain_vars(&self) -> &'static [&'static str] {
        &["depth"]
    }
    fn info_vars(&self) -> &'static [&'static str] {
        &["NAV_DEPTH"]
    }
    fn set_param(&mut self, _core: &mut BehaviorCore, param: &str, value: &str) -> bool {
        let v = value.trim();
        match param {
            "depth" => match Self::parse_levels(v) {
                Some(mut l) => self.levels.append(&mut l),
                None => return false,
            },
            "repeat" => match parse_num(v) {
                Some(r) if r >= 0.0 && r.fract() == 0.0 && r <= f64::from(u32::MAX) => {
                    self.repeat = r as u32
                }
                _ => return false,
            },
            "arrival_delta" | "capture_delta" => match parse_num(v) {
                Some(d) if d >= 0.0 => self.arrival_delta = d,
                _ => return false,
            },
            "arrival_flag" | "capture_flag"
                if !v.is_empty() && !v.contains(char::is_whitespace) =>
            {
                self.arrival_flag = Some(format!("GTD_{v}"))
            }
            _ => return false,
        }
        true
    }
    fn check_params(&self) -> Result<(), String> {
        if self.levels.is_empty() {
            Err("no `depth` levels configured".into())
        } else {
            Ok(())
        }
    }
    fn on_run_state(&mut self, core: &mut BehaviorCore, ctx: &BhvCtx) -> Option<IvpFunction> {
        if core.domain.get("depth").is_none() {
            core.post_emessage("No 'depth' variable in the helm domain");
            return None;
        }
        if self.levels.is_empty() {
            return None;
        }
        let ok = self.next_level(core, ctx);
        self.first = false;
        if !ok {
            return None;
        }
        let target = self.levels[self.index].0;
        let mut f = zaic_peak(
            &core.domain,
            "depth",
            target,
            0.0,
            5.0,
            0.0,
            0.0,
            100.0,
            false,
        )?;
        f.set_pwt(core.pwt);
        Some(f)
    }
}

#[cfg(test)]
mod tests {
    use super::super::test_support::{argmax1, bhv, Driver, Nav};
    use super::super::RunState;
    use crate::logic::Value;

    #[test]
    fn levels_are_reached_held_and_advanced() {
        let mut d = Driver::new(
            "BHV_GoToDepth",
            "depth:0:100:101",
            &[("depth", "10,5:20"), ("arrival_flag", "ARR")],
        );
        let at = |z: f64| Nav::default().depth(z);
        let o = d.step(0.0, &at(0.0));
        assert_eq!(argmax1(o.f.as_ref().unwrap()), 10);
        // Crossing 10 between iterations counts as arrival; then a 5 s hold.
        let o = d.step(1.0, &at(12.0));
        assert_eq!(o.last("GTD_ARR"), Some(&Value::Double(1.0)));
        let o = d.step(5.0, &at(11.0));
        assert_eq!(argmax1(o.f.as_ref().unwrap()), 10, "still holding");
        let o = d.step(6.0, &at(10.0));
        assert_eq!(o.last("LEVEL_DEPTH"), Some(&Value::Double(20.0)));
        assert_eq!(argmax1(o.f.as_ref().unwrap()), 20);
        let o = d.step(7.0, &at(19.5));
        assert_eq!(o.last("GTD_ARR"), Some(&Value::Double(2.0)));
        // Hold time 0: the next iteration ends the schedule.
        let o = d.step(8.0, &at(20.0));
        assert!(o.f.is_none());
        assert_eq!(o.state, RunState::Completed);
    }

    #[test]
    fn repeats_and_config_errors() {
        let mut d = Driver::new(
            "BHV_GoToDepth",
            "depth:0:100:101",
            &[("depth", "5"), ("repeat", "1")],
        );
        d.step(0.0, &Nav::default().depth(5.0));
        let o = d.step(1.0, &Nav::default().depth(5.0));
        assert_eq!(o.last("LEVEL_DEPTH"), Some(&Value::Double(5.0)), "repeat");
        let o = d.step(2.0, &Nav::default().depth(5.0));
        assert_eq!(o.state, RunState::Completed);
        let dom: crate::ivp::Domain = "depth:0:100:101".parse().unwrap();
        let e = super::super::build_behavior("BHV_GoToDepth", &dom, "abe", [("name", "g")])
            .unwrap_err();
        assert!(e.to_string().contains("no `depth` levels"), "{e}");
        let (mut b, mut core) = bhv("BHV_GoToDepth", "depth:0:100:101", &[("depth", "1")]);
        assert!(!b.set_param(&mut core, "depth", "-1"));
        assert!(!b.set_param(&mut core, "depth", "5,1,2"));
        assert!(!b.set_param(&mut core, "repeat", "1.5"));
        // Missing depth reading: BHV_ERROR.
        let mut d = Driver::new("BHV_GoToDepth", "depth:0:100:101", &[("depth", "5")]);
        d.step(0.0, &Nav::default());
        assert!(!d.slot.core.state_ok);
    }
}
