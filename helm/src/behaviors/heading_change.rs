//! BHV_HeadingChange: turn by a fixed number of degrees, then complete (spec §8.24).
//!
//! Domain `course,speed`. `heading_delta` (20; 1 ≤ x < 360), `turn_type` (`starboard`
//! default, or `port`), `turn_speed` (> 0, or `current`: the speed at the first start,
//! then kept). Needs `NAV_HEADING`, `NAV_SPEED`, `DESIRED_SPEED`, `NAV_X`, `NAV_Y`
//! (a warning and no function otherwise). On the first running iteration of a turn the
//! goal is the heading ± delta and the side of the goal is noted (heading > goal,
//! compared on raw 0..360 values); later iterations post `CURR_HDG_DELTA`,
//! `M_SIGN_POS`, `CURR_SIGN_POS` and complete when that side flips or the heading is
//! within 1° of the goal — posting `TURNS`, `HEADING_TREND_1` (`t,delta:…`),
//! `HEADING_TREND_2` (`t,turned:…`) and `POS_TREND` (`x,y:…`), no function.
//! Objective: speed ZAIC_PEAK(turn speed, peak 0.4, base 0.6, delta 50) and course
//! ZAIC_PEAK(goal, peak 20, base 160, delta 50, wrap), coupled 50/50; as in the
//! reference the function's priority weight is never set, so it keeps the IvPFunction
//! default of 10 whatever `pwt` says. Posts `HEADING_GOAL`.
//!
//! Reproduced: `CURR_SIGN_POS` posts the *start* side (as `M_SIGN_POS`), not the
//! current one; both are posted as `true`/`false` strings.

use super::course_speed::{couple_weighted, course_peak, speed_peak};
use super::{parse_num, Behavior, BehaviorCore, BhvCtx};
use crate::geometry::angle::{angle180, angle360};
use crate::ivp::IvpFunction;

/// BHV_HeadingChange.
#[derive(Debug, Clone)]
pub struct HeadingChange {
    delta: f64,
    port: bool,
    turn_speed: f64,
    running: bool,
    goal: f64,
    sign_positive: bool,
    commenced: f64,
    completions: u32,
    trend: Vec<(f64, f64, f64, f64)>,
}

impl HeadingChange {
    /// Defaults of §8.24.
    pub fn new() -> Self {
        HeadingChange {
            delta: 20.0,
            port: false,
            turn_speed: -1.0,
            running: false,
            goal: 0.0,
            sign_positive: false,
            commenced: 0.0,
            completions: 0,
            trend: Vec::new(),
        }
    }

    fn post_trend(&mut self, core: &mut BehaviorCore) {
        self.completions += 1;
        core.post("TURNS", f64::from(self.completions));
        let mut t1 = Vec::with_capacity(self.trend.len());
        let mut t2 = Vec::with_capacity(self.trend.len());
        let mut t3 = Vec::with_capacity(self.trend.len());
        for (t, d, x, y) in &self.trend {
            t1.push(format!("{t:.2},{d:.2}"));
            t2.push(format!("{t:.2},{:.2}", self.delta - d));
            t3.push(format!("{x:.2},{y:.2}"));
        }
        let (t1, t2, t3) = (t1.join(":"), t2.join(":"), t3.join(":"));
        core.post("HEADING_TREND_1", t1);
        core.post("HEADING_TREND_2", t2);
        core.post("POS_TREND", t3);
        self.trend.clear();
    }
}

impl Default for HeadingChange {
    fn default() -> Self {
        Self::new()
    }
}

impl Behavior for HeadingChange {
    fn kind(&self) -> &'static str {
        "BHV_HeadingChange"
    }
    fn sub_domain_vars(&self) -> &'static [&'static str] {
        &["course", "speed"]
    }
    fn info_vars(&self) -> &'static [&'static str] {
        &[
            "NAV_HEADING",
            "NAV_X",
            "NAV_Y",
            "DESIRED_HEADING",
            "DESIRED_SPEED",
            "NAV_SPEED",
        ]
    }
    fn set_param(&mut self, _core: &mut BehaviorCore, param: &str, value: &str) -> bool {
        let v = value.trim();
        match param {
            "heading_delta" => match parse_num(v) {
                Some(d) if (1.0..360.0).contains(&d) => self.delta = d,
                _ => return false,
            },
            "turn_speed" => {
                if v.eq_ignore_ascii_case("current") {
                    self.turn_speed = -1.0;
                } else {
                    match parse_num(v) {
                        Some(s) if s > 0.0 => self.turn_speed = s,
                        _ => return false,
                    }
                }
            }
            "turn_type" => match v.to_ascii_lowercase().as_str() {
                "port" => self.port = true,
                "starboard" => self.port = false,
                _ => return false,
            },
            _ => return false,
        }
        true
    }
    fn on_idle_state(&mut self, _core: &mut BehaviorCore, _ctx: &BhvCtx) {
        self.running = false;
    }
    fn on_run_state(&mut self, core: &mut BehaviorCore, ctx: &BhvCtx) -> Option<IvpFunction> {
        let i = ctx.info;
        let (Some(h), Some(v), Some(_), Some(x), Some(y)) = (
            i.double_val("NAV_HEADING"),
            i.double_val("NAV_SPEED"),
            i.double_val("DESIRED_SPEED"),
            i.double_val("NAV_X"),
            i.double_val("NAV_Y"),
        ) else {
            core.post_wmessage("Problem retrieving info from info_buffer.");
            return None;
        };
        let now = i.time();
        if !self.running {
            if self.turn_speed < 0.0 {
                self.turn_speed = v;
            }
            self.running = true;
            self.goal = angle360(if self.port {
                h - self.delta
            } else {
                h + self.delta
            });
            self.sign_positive = h > self.goal;
            self.commenced = now;
        } else {
            let curr_positive = h > self.goal;
            let d = angle180(h - self.goal).abs();
            self.trend.push((now - self.commenced, d, x, y));
            core.post("CURR_HDG_DELTA", d);
            let sign = self.sign_positive.to_string();
            core.post("M_SIGN_POS", sign.clone());
            core.post("CURR_SIGN_POS", sign);
            if curr_positive != self.sign_positive || d <= 1.0 {
                self.post_trend(core);
                core.set_complete(ctx.info, &|_| None);
                self.running = false;
                return None;
            }
        }
        let spd = speed_peak(core, self.turn_speed, 0.4, 0.6, 50.0)?;
        let crs = course_peak(core, self.goal, 20.0, 160.0, 50.0)?;
        let f = couple_weighted(&crs, &spd, 50.0, None)?;
        core.post("HEADING_GOAL", self.goal);
        Some(f)
    }
}

#[cfg(test)]
mod tests {
    use super::super::test_support::{argmax2, Driver, Nav};
    use super::super::RunState;
    use crate::logic::Value;

    fn nav(h: f64) -> Nav {
        Nav::at(0.0, 0.0, h, 1.5).var("DESIRED_SPEED", 1.5)
    }

    #[test]
    fn turns_to_the_goal_then_completes() {
        let mut d = Driver::new(
            "BHV_HeadingChange",
            "course:0:359:360 speed:0:4:41",
            &[
                ("heading_delta", "30"),
                ("turn_type", "port"),
                ("pwt", "300"),
            ],
        );
        let o = d.step(0.0, &nav(10.0));
        assert_eq!(o.last("HEADING_GOAL"), Some(&Value::Double(340.0)));
        let f = o.f.unwrap();
        assert_eq!(argmax2(&f), (340, 15), "goal and the current speed");
        assert_eq!(f.pwt(), 10.0, "pwt never set");
        let o = d.step(1.0, &nav(0.0));
        assert_eq!(o.last("CURR_HDG_DELTA"), Some(&Value::Double(20.0)));
        assert_eq!(o.state, RunState::Active);
        // 10 -> 340 wraps: "heading > goal" flips from false to true at 345.
        let o = d.step(2.0, &nav(345.0));
        assert_eq!(o.state, RunState::Completed);
        assert!(o.f.is_none());
        assert_eq!(o.last("TURNS"), Some(&Value::Double(1.0)));
        assert_eq!(
            o.last("HEADING_TREND_1"),
            Some(&Value::Str("1.00,20.00:2.00,5.00".into()))
        );
        assert_eq!(
            o.last("POS_TREND"),
            Some(&Value::Str("0.00,0.00:0.00,0.00".into()))
        );
    }

    #[test]
    fn missing_desired_speed_only_warns() {
        let mut d = Driver::new("BHV_HeadingChange", "course:0:359:360 speed:0:4:41", &[]);
        let o = d.step(0.0, &Nav::at(0.0, 0.0, 0.0, 1.0));
        assert!(o.f.is_none());
        assert_eq!(o.count("BHV_WARNING"), 1);
        assert!(d.slot.core.state_ok);
    }
}
