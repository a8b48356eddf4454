//! BHV_MemoryTurnLimit: limits how fast the vehicle turns away from where it has been
//! heading lately (spec §8.11), a constraint behaviour.
//!
//! `memory_time` (s, ≥ 0) and `turn_range` (degrees, 0..180) are both required: while
//! one is unset the behaviour warns and produces nothing. Each run it remembers
//! `NAV_HEADING` with the time, forgets entries older than `memory_time`, takes the
//! circular mean of what is left (`MEM_HDG_AVG`, rounded) and builds ZAIC_PEAK over
//! `course` with value wrap: summit = the mean, summit delta 0.2, base width 0, peak
//! width = `turn_range` scaled by the speed (× speed/1.5 for 0.3 ≤ speed < 1.5, × 0.2
//! below 0.3, × 1 from 1.5 m/s). pwt = priority. Missing heading or speed is a
//! `BHV_ERROR`.

use super::nav::post_int;
use super::{parse_num, zaic_peak, Behavior, BehaviorCore, BhvCtx};
use crate::ivp::IvpFunction;
use std::collections::VecDeque;

/// BHV_MemoryTurnLimit.
#[derive(Debug, Clone)]
pub struct MemoryTurnLimit {
    memory_time: f64,
    turn_range: f64,
    memory: VecDeque<(f64, f64)>,
}

impl MemoryTurnLimit {
    /// Both parameters unset.
    pub fn new() -> Self {
        MemoryTurnLimit {
            memory_time: -1.0,
            turn_range: -1.0,
            memory: VecDeque::new(),
        }
    }

    /// Circular mean of the remembered headings, in [0, 360).
    fn mean_heading(&self) -> f64 {
        let (s, c) = self.memory.iter().fold((0.0, 0.0), |(s, c), (h, _)| {
            let r = h.to_radians();
            (s + r.sin(), c + r.cos())
        });
        let a = s.atan2(c).to_degrees();
        if a < 0.0 {
            a + 360.0
        } else {
            a
        }
    }
}

impl Default for MemoryTurnLimit {
    fn default() -> Self {
        Self::new()
    }
}

/// The speed scaling of the peak width.
fn speed_factor(speed: f64) -> f64 {
    if speed < 0.3 {
        0.2
    } else if speed < 1.5 {
        speed / 1.5
    } else {
        1.0
    }
}

impl Behavior for MemoryTurnLimit {
    fn kind(&self) -> &'static str {
        "BHV_MemoryTurnLimit"
    }
    fn sub_domain_vars(&self) -> &'static [&'static str] {
        &["course"]
    }
    fn info_vars(&self) -> &'static [&'static str] {
        &["NAV_HEADING", "NAV_SPEED"]
    }
    fn is_constraint(&self) -> bool {
        true
    }
    fn set_param(&mut self, _core: &mut BehaviorCore, param: &str, value: &str) -> bool {
        match (param, parse_num(value)) {
            ("memory_time", Some(t)) if t >= 0.0 => self.memory_time = t,
            ("turn_range", Some(r)) if (0.0..=180.0).contains(&r) => self.turn_range = r,
            _ => return false,
        }
        true
    }
    fn on_run_state(&mut self, core: &mut BehaviorCore, ctx: &BhvCtx) -> Option<IvpFunction> {
        if self.memory_time < 0.0 {
            core.post_wmessage("Variable memory_time not specified");
            return None;
        }
        if self.turn_range < 0.0 {
            core.post_wmessage("Variable turn_range not specified");
            return None;
        }
        let Some(heading) = ctx.info.double_val("NAV_HEADING") else {
            core.post_emessage("No Ownship NAV_HEADING in info_buffer");
            return None;
        };
        let Some(speed) = ctx.info.double_val("NAV_SPEED") else {
            core.post_emessage("No Ownship NAV_SPEED in info_buffer");
            return None;
        };
        let now = ctx.info.time();
        self.memory.push_back((heading, now));
        while self
            .memory
            .front()
            .is_some_and(|(_, t)| now - t > self.memory_time)
        {
            self.memory.pop_front();
        }
        let avg = self.mean_heading();
        post_int(core, "MEM_HDG_AVG", avg);
        let peak = self.turn_range * speed_factor(speed);
        let mut f = zaic_peak(
            &core.domain,
            "course",
            avg,
            peak,
            0.0,
            0.2,
            0.0,
            100.0,
            true,
        )?;
        f.set_pwt(core.pwt);
        Some(f)
    }
}

#[cfg(test)]
mod tests {
    use super::super::test_support::{argmax1, Driver, Nav};
    use super::*;
    use crate::logic::Value;

    #[test]
    fn window_mean_and_scaled_peak() {
        let mut d = Driver::new(
            "BHV_MemoryTurnLimit",
            "course:0:359:360 speed:0:4:41",
            &[("memory_time", "10"), ("turn_range", "45")],
        );
        // Headings 350 and 30 average to 10, across the wrap.
        d.step(0.0, &Nav::at(0.0, 0.0, 350.0, 2.0));
        let o = d.step(5.0, &Nav::at(0.0, 0.0, 30.0, 2.0));
        assert_eq!(o.last("MEM_HDG_AVG"), Some(&Value::Double(10.0)));
        let f = o.f.unwrap();
        assert_eq!(argmax1(&f), 10);
        // Full speed: +-45 degrees are within the plateau, 70 is not.
        assert!(f.eval(&[50]).unwrap() > 99.0);
        assert!(f.eval(&[330]).unwrap() > 99.0);
        assert!(f.eval(&[70]).unwrap() < 1.0);
        // Twelve seconds later the 350 entry is forgotten.
        let o = d.step(12.0, &Nav::at(0.0, 0.0, 40.0, 2.0));
        assert_eq!(o.last("MEM_HDG_AVG"), Some(&Value::Double(35.0)));
        assert_eq!(speed_factor(0.1), 0.2);
        assert_eq!(speed_factor(0.75), 0.5);
        assert_eq!(speed_factor(3.0), 1.0);
    }

    #[test]
    fn unset_parameters_only_warn() {
        let mut d = Driver::new("BHV_MemoryTurnLimit", "course:0:359:360", &[]);
        let o = d.step(0.0, &Nav::at(0.0, 0.0, 0.0, 1.0));
        assert!(o.f.is_none());
        assert!(o.count("BHV_WARNING") == 1);
        assert!(d.slot.core.state_ok);
        assert!(d.slot.bhv.is_constraint());
    }
}
