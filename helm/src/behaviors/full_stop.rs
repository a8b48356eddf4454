//! BHV_FullStop: bring the vehicle to a stop holding its heading (spec §8.25).
//!
//! Domain `course,speed`. `stop_thresh` (0.1 m/s), `mark_duration` (0 s),
//! `delay_complete` (0 s), `mark_flag`, `unmark_flag` (flags), `visual_hints`
//! (`vertex_size` 10, `vertex_color` pink, `label_color` off by default). Nav older
//! than 10 s (or missing) means no function this iteration. On idle → running it
//! remembers the heading and position (`VIEW_POINT fstop_<us>`). Each run: when mark
//! flags exist, the unmark flags post once `mark_duration` has passed since the start,
//! the mark flags before (both deduplicated); the stop is reached when `NAV_SPEED <
//! stop_thresh` — and, as the reference's second test does, as soon as the vehicle is
//! nearer the start point than the farthest it has been (in practice at once after
//! the start) — after which, `delay_complete` seconds later, the behaviour completes
//! (erasing the point; a perpetual one starts over). Objective: speed ZAIC_LEQ (summit
//! 0, base 0: utility 100 only at speed 0) coupled 50/50 with course ZAIC_PEAK (the
//! remembered heading, base 180, wrap), normalised, pwt = priority. Macros `STOP_DIST`
//! (distance travelled since the start) and `STOP_TIME`.

use super::course_speed::{couple_weighted, course_peak, leq};
use super::nav::OwnNav;
use super::{parse_num, Behavior, BehaviorCore, BhvCtx};
use crate::geometry::point::dist_point_to_point;
use crate::geometry::XYPoint;
use crate::ivp::IvpFunction;
use crate::logic::flags::add_flag_spec;
use crate::logic::{format_double, FlagSpec};

/// Nav older than this is stale (s).
const STALE_NAV: f64 = 10.0;

/// BHV_FullStop.
#[derive(Debug, Clone)]
pub struct FullStop {
    stop_thresh: f64,
    mark_duration: f64,
    delay_complete: f64,
    mark_flags: Vec<FlagSpec>,
    unmark_flags: Vec<FlagSpec>,
    vertex_size: f64,
    vertex_color: String,
    stem_hdg: f64,
    stem_utc: f64,
    begin: (f64, f64),
    max_dist: f64,
    completion_pending: bool,
    completed_utc: f64,
    odometer: f64,
    odo_last: Option<(f64, f64)>,
    now: f64,
}

impl FullStop {
    /// Defaults of §8.25.
    pub fn new() -> Self {
        FullStop {
            stop_thresh: 0.1,
            mark_duration: 0.0,
            delay_complete: 0.0,
            mark_flags: Vec::new(),
            unmark_flags: Vec::new(),
            vertex_size: 10.0,
            vertex_color: "pink".into(),
            stem_hdg: 0.0,
            stem_utc: 0.0,
            begin: (0.0, 0.0),
            max_dist: -1.0,
            completion_pending: false,
            completed_utc: 0.0,
            odometer: 0.0,
            odo_last: None,
            now: 0.0,
        }
    }

    fn reset_state(&mut self) {
        self.odometer = 0.0;
        self.odo_last = None;
        self.stem_hdg = 0.0;
        self.stem_utc = 0.0;
        self.max_dist = -1.0;
        self.completed_utc = 0.0;
        self.completion_pending = false;
    }

    fn begin_point(&self, core: &BehaviorCore, active: bool) -> String {
        let mut p = XYPoint::new(self.begin.0, self.begin.1);
        p.obj.label = format!("fstop_{}", core.us);
        if !active {
            return p.spec_inactive();
        }
        p.obj.vertex_size = Some(self.vertex_size);
        p.obj.vertex_color = Some(self.vertex_color.clone());
        p.obj.label_color = Some("off".into());
        p.spec()
    }

    fn full_stop_reached(&mut self, nav: &OwnNav) -> bool {
        if nav.speed < self.stop_thresh {
            return true;
        }
        let d = dist_point_to_point(nav.x, nav.y, self.begin.0, self.begin.1);
        if self.max_dist == -1.0 {
            self.max_dist = d;
        }
        d < self.max_dist
    }
}

impl Default for FullStop {
    fn default() -> Self {
        Self::new()
    }
}

impl Behavior for FullStop {
    fn kind(&self) -> &'static str {
        "BHV_FullStop"
    }
    fn sub_domain_vars(&self) -> &'static [&'static str] {
        &["course", "speed"]
    }
    fn info_vars(&self) -> &'static [&'static str] {
        &["NAV_X", "NAV_Y", "NAV_SPEED", "NAV_HEADING"]
    }
    fn set_param(&mut self, _core: &mut BehaviorCore, param: &str, value: &str) -> bool {
        let v = value.trim();
        let nonneg = parse_num(v).filter(|n| *n >= 0.0);
        match param {
            "stop_thresh" => match nonneg {
                Some(x) => self.stop_thresh = x,
                None => return false,
            },
            "mark_duration" => match nonneg {
                Some(x) => self.mark_duration = x,
                None => return false,
            },
            "delay_complete" => match nonneg {
                Some(x) => self.delay_complete = x,
                None => return false,
            },
            "mark_flag" => return add_flag_spec(&mut self.mark_flags, v).is_ok(),
            "unmark_flag" => return add_flag_spec(&mut self.unmark_flags, v).is_ok(),
            "visual_hints" => {
                for h in v.split(',') {
                    let Some((k, x)) = h.split_once('=') else {
                        return false;
                    };
                    match (k.trim(), x.trim()) {
                        ("vertex_size", x) => match parse_num(x) {
                            Some(s) if s >= 0.0 => self.vertex_size = s,
                            _ => return false,
                        },
                        ("vertex_color", c) if !c.is_empty() => self.vertex_color = c.into(),
                        _ => return false,
                    }
                }
            }
            _ => return false,
        }
        true
    }
    fn on_run_to_idle(&mut self, core: &mut BehaviorCore, _ctx: &BhvCtx) {
        self.reset_state();
        let spec = self.begin_point(core, false);
        core.post_keyed("VIEW_POINT", spec, "bpt1");
    }
    fn on_idle_to_run(&mut self, core: &mut BehaviorCore, ctx: &BhvCtx) {
        let Some(nav) = OwnNav::read_fresh(ctx, STALE_NAV) else {
            return;
        };
        self.stem_utc = ctx.info.time();
        self.stem_hdg = nav.heading;
        self.begin = (nav.x, nav.y);
        let spec = self.begin_point(core, true);
        core.post_keyed("VIEW_POINT", spec, "bpt1");
        self.odometer = 0.0;
        self.odo_last = None;
    }
    fn on_run_state(&mut self, core: &mut BehaviorCore, ctx: &BhvCtx) -> Option<IvpFunction> {
        let nav = OwnNav::read_fresh(ctx, STALE_NAV)?;
        self.now = ctx.info.time();
        if let Some((lx, ly)) = self.odo_last {
            self.odometer += dist_point_to_point(lx, ly, nav.x, nav.y);
        }
        self.odo_last = Some((nav.x, nav.y));
        if !self.mark_flags.is_empty() {
            let specific = |n: &str| self.macro_value(n);
            if self.now - self.stem_utc >= self.mark_duration {
                core.post_flags(&self.unmark_flags, false, ctx.info, &specific);
            } else {
                core.post_flags(&self.mark_flags, false, ctx.info, &specific);
            }
        }
        if !self.completion_pending && self.full_stop_reached(&nav) {
            self.completed_utc = self.now;
            self.completion_pending = true;
        }
        if self.completion_pending && self.now - self.completed_utc >= self.delay_complete {
            core.set_complete(ctx.info, &|n| self.macro_value(n));
            let spec = self.begin_point(core, false);
            core.post_keyed("VIEW_POINT", spec, "bpt1");
            if core.perpetual {
                self.reset_state();
            }
            self.completion_pending = false;
            return None;
        }
        let spd = leq(core, "speed", 0.0, 0.0, 0.0)?;
        let crs = course_peak(core, self.stem_hdg, 0.0, 180.0, 0.0)?;
        couple_weighted(&crs, &spd, 50.0, Some(core.pwt))
    }
    fn macro_value(&self, name: &str) -> Option<String> {
        match name {
            "STOP_DIST" => Some(format_double(self.odometer)),
            "STOP_TIME" => {
                let t = if self.stem_utc > 0.0 {
                    self.now - self.stem_utc
                } else {
                    0.0
                };
                Some(format_double(t))
            }
            _ => None,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::super::test_support::{argmax2, Driver, Nav};
    use super::super::RunState;
    use crate::logic::Value;

    #[test]
    fn stops_on_heading_then_completes_after_delay() {
        let mut d = Driver::new(
            "BHV_FullStop",
            "course:0:359:360 speed:0:4:41",
            &[
                ("condition", "STOP = true"),
                ("delay_complete", "2"),
                ("stop_thresh", "0.2"),
                ("endflag", "STOPPED = $[STOP_TIME]"),
            ],
        );
        let n = |spd: f64, stop: &str| Nav::at(0.0, 10.0, 45.0, spd).var("STOP", stop);
        d.step(0.0, &n(2.0, "false"));
        let o = d.step(1.0, &n(2.0, "true"));
        assert_eq!(o.state, RunState::Active);
        assert_eq!(
            argmax2(o.f.as_ref().unwrap()),
            (45, 0),
            "hold 45 at speed 0"
        );
        assert!(matches!(o.last("VIEW_POINT"), Some(Value::Str(s)) if s.contains("fstop_abe")));
        let o = d.step(2.0, &n(0.1, "true"));
        assert_eq!(o.state, RunState::Active, "stopped; waiting 2 s");
        let o = d.step(4.0, &n(0.1, "true"));
        assert_eq!(o.state, RunState::Completed);
        assert_eq!(o.last("STOPPED"), Some(&Value::Double(3.0)));
        // Stale nav: nothing.
        let mut d = Driver::new("BHV_FullStop", "course:0:359:360 speed:0:4:41", &[]);
        d.info.set_time(0.0);
        d.step(0.0, &Nav::at(0.0, 0.0, 0.0, 1.0));
        let o = d.step(20.0, &Nav::default());
        assert!(o.f.is_none());
    }

    #[test]
    fn mark_flags_switch_after_mark_duration() {
        let mut d = Driver::new(
            "BHV_FullStop",
            "course:0:359:360 speed:0:4:41",
            &[
                ("condition", "STOP = true"),
                ("mark_flag", "MARK = on"),
                ("unmark_flag", "MARK = off"),
                ("mark_duration", "3"),
                ("stop_thresh", "0"),
            ],
        );
        let n = |x: f64, stop: &str| Nav::at(x, 0.0, 90.0, 1.0).var("STOP", stop);
        d.step(0.0, &n(0.0, "false"));
        let o = d.step(1.0, &n(0.0, "true"));
        assert_eq!(o.last("MARK"), Some(&Value::Str("on".into())));
        let o = d.step(4.0, &n(1.0, "true"));
        assert_eq!(o.last("MARK"), Some(&Value::Str("off".into())));
    }
}
