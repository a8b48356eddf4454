//! BHV_ZigZag: zig-zag legs either side of a stem heading (spec §8.20, x1_legs).
//!
//! Domain `course,speed`. Parameters: `speed` (≥ 0), `mod_speed` (added, clipped to the
//! domain; `reset` restores the speed recorded by `speed_on_active`),
//! `speed_on_active`/`spd_on_active`, `stem_hdg`, `stem_on_active`, `zig_angle`
//! (1..75), `zig_first` (`port`/`left`, `star`/`starboard`/`right`; default port),
//! `max_zig_legs` (2) or `max_zig_zags` (N ⇒ 2N legs), `max_stem_odo` (> 0),
//! `hdg_thresh` (0), `fierce_zigging`, `zig_angle_fierce`/`delta_heading` (1..75),
//! flags `zigflag` (every leg), `zagflag` (every 2nd), `portflag`/`starflag` (entering
//! a side), `portflagx`/`starflagx` (leaving it), `visual_hints` (`draw_set_hdg`,
//! `draw_req_hdg`, `set_hdg_color` white, `req_hdg_color` yellow).
//!
//! Nav missing or older than 5 s ⇒ no function. Idle → running resets the counters and
//! odometers and records the stem line (the position, 5000 m along `stem_hdg`). Each
//! run: from `stem` switch to the first side with set heading = stem ∓ zig_angle (port
//! = minus); a leg is done when the heading is within `hdg_thresh` of the set heading
//! or the set heading is no longer in the 170° arc on the turning side; then the count
//! goes up, the flags post and the side switches. Requested heading = the set heading,
//! or with `fierce_zigging` the current heading ∓ (`zig_angle_fierce` or `zig_angle`).
//! The behaviour completes when the count exceeds `max_zig_legs` or the progress along
//! the stem reaches `max_stem_odo`. Objective: ZAIC_SPD(speed, 0.1, speed + 0.4, 85,
//! 20) coupled 50/50 with course ZAIC_PEAK(requested heading, base 180, wrap),
//! normalised, pwt = priority. Posts `VIEW_SEGLIST` lines `zig_set_<us>` and
//! `zig_req_<us>` (20 m, duration 5; erased on idle). Macros `ODO`, `ZIG_ODO`,
//! `ZAG_ODO`, `STEM_DIST`, `STEM_ODO`, `ZIGS`, `ZAGS`, `ZIGS_EVER`, `ZAGS_EVER`,
//! `STEM_HDG`, `STEM_SPD`, `ZIG_START_SPD` (holds a heading, as in the reference),
//! `ZIG_MIN_SPD`, `ZIG_SPD_DELTA`, `ZIGS_TOGO`, `ZAGS_TOGO`, `ZIG_PORT`, `ZIG_STAR`,
//! `ZIG_SIDE`.
//!
//! Deviation: a behaviour running from the helm's first iteration never sees an idle →
//! running transition, so the reference never records its stem line (`max_stem_odo`
//! and `STEM_*` stay 0) nor applies `stem_on_active`/`speed_on_active`; here the first
//! run records them.

use super::course_speed::{couple_weighted, course_peak, speed_spd};
use super::nav::OwnNav;
use super::{parse_bool, parse_num, Behavior, BehaviorCore, BhvCtx};
use crate::geometry::angle::{angle360, angle_diff, project_point};
use crate::geometry::point::{closest_point_on_seg, dist_point_to_point};
use crate::geometry::XYSegList;
use crate::ivp::IvpFunction;
use crate::logic::flags::add_flag_spec;
use crate::logic::{format_double, FlagSpec};

/// Nav older than this is stale (s).
const STALE_NAV: f64 = 5.0;

/// Which leg the behaviour is on.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Side {
    Stem,
    Port,
    Star,
}

impl Side {
    fn name(self) -> &'static str {
        match self {
            Side::Stem => "stem",
            Side::Port => "port",
            Side::Star => "star",
        }
    }
}

/// BHV_ZigZag.
#[derive(Debug, Clone)]
pub struct ZigZag {
    speed: f64,
    speed_orig: f64,
    speed_on_active: bool,
    stem_hdg: f64,
    stem_on_active: bool,
    zig_angle: f64,
    zig_angle_fierce: f64,
    first_port: bool,
    max_legs: u32,
    max_stem_odo: f64,
    hdg_thresh: f64,
    fierce: bool,
    zig_flags: Vec<FlagSpec>,
    zag_flags: Vec<FlagSpec>,
    port_flags: Vec<FlagSpec>,
    star_flags: Vec<FlagSpec>,
    portx_flags: Vec<FlagSpec>,
    starx_flags: Vec<FlagSpec>,
    draw_set: bool,
    draw_req: bool,
    set_color: String,
    req_color: String,
    side: Side,
    set_hdg: f64,
    req_hdg: f64,
    count: u32,
    count_ever: u32,
    stem: Option<((f64, f64), (f64, f64))>,
    stem_dist: f64,
    stem_odo: f64,
    odo: f64,
    zig_odo: f64,
    zag_odo: f64,
    odo_last: Option<(f64, f64)>,
    spd_start: f64,
    spd_min: f64,
    spd_delta: f64,
    nav: OwnNav,
}

impl ZigZag {
    /// Defaults of §8.20.
    pub fn new() -> Self {
        ZigZag {
            speed: 0.0,
            speed_orig: 0.0,
            speed_on_active: false,
            stem_hdg: 0.0,
            stem_on_active: false,
            zig_angle: 0.0,
            zig_angle_fierce: -1.0,
            first_port: true,
            max_legs: 2,
            max_stem_odo: -1.0,
            hdg_thresh: 0.0,
            fierce: false,
            zig_flags: Vec::new(),
            zag_flags: Vec::new(),
            port_flags: Vec::new(),
            star_flags: Vec::new(),
            portx_flags: Vec::new(),
            starx_flags: Vec::new(),
            draw_set: true,
            draw_req: true,
            set_color: "white".into(),
            req_color: "yellow".into(),
            side: Side::Stem,
            set_hdg: 0.0,
            req_hdg: 0.0,
            count: 0,
            count_ever: 0,
            stem: None,
            stem_dist: 0.0,
            stem_odo: 0.0,
            odo: 0.0,
            zig_odo: 0.0,
            zag_odo: 0.0,
            odo_last: None,
            spd_start: 0.0,
            spd_min: -1.0,
            spd_delta: 0.0,
            nav: OwnNav::default(),
        }
    }

    fn legs_complete(&self) -> bool {
        self.count > self.max_legs
    }

    fn set_side(&mut self, core: &mut BehaviorCore, ctx: &BhvCtx, side: Side) {
        if self.side == side {
            return;
        }
        if !self.legs_complete() {
            let flags = match side {
                Side::Port => Some(&self.port_flags),
                Side::Star => Some(&self.star_flags),
                Side::Stem => None,
            };
            if let Some(f) = flags {
                core.post_flags(f, true, ctx.info, &|n| self.macro_value(n));
            }
        }
        self.side = side;
    }

    fn reset_odometry(&mut self) {
        self.odo = 0.0;
        self.zig_odo = 0.0;
        self.zag_odo = 0.0;
        self.odo_last = None;
        self.stem_dist = 0.0;
        self.stem_odo = 0.0;
    }

    fn update_odometry(&mut self) {
        let (x, y) = (self.nav.x, self.nav.y);
        if let Some((lx, ly)) = self.odo_last {
            let d = dist_point_to_point(lx, ly, x, y);
            self.odo += d;
            self.zig_odo += d;
            self.zag_odo += d;
        }
        self.odo_last = Some((x, y));
        if let Some(((x1, y1), (x2, y2))) = self.stem {
            let (ix, iy) = closest_point_on_seg(x1, y1, x2, y2, x, y);
            self.stem_dist = dist_point_to_point(ix, iy, x, y);
            self.stem_odo = dist_point_to_point(x1, y1, ix, iy);
        }
    }

    fn update_set_hdg(&mut self, core: &mut BehaviorCore, ctx: &BhvCtx) {
        if self.side == Side::Stem {
            let (side, hdg) = if self.first_port {
                (Side::Port, self.stem_hdg - self.zig_angle)
            } else {
                (Side::Star, self.stem_hdg + self.zig_angle)
            };
            self.set_side(core, ctx, side);
            self.set_hdg = angle360(hdg);
            return;
        }
        let h = self.nav.heading;
        let diff = angle_diff(h, self.set_hdg);
        let turning_arc = if self.side == Side::Port {
            contains_angle(h, h - 170.0, self.set_hdg)
        } else {
            contains_angle(h, h + 170.0, self.set_hdg)
        };
        let done = diff < self.hdg_thresh || !turning_arc;
        if self.spd_min < 0.0 || self.nav.speed < self.spd_min {
            self.spd_min = self.nav.speed;
        }
        self.spd_delta = self.spd_start - self.spd_min;
        if !done {
            return;
        }
        self.count += 1;
        self.count_ever += 1;
        let specific = |n: &str| self.macro_value(n);
        core.post_flags(&self.zig_flags, true, ctx.info, &specific);
        if self.count % 2 == 0 {
            core.post_flags(&self.zag_flags, true, ctx.info, &specific);
        }
        if self.side == Side::Port {
            core.post_flags(&self.portx_flags, true, ctx.info, &specific);
            self.set_side(core, ctx, Side::Star);
            self.set_hdg = angle360(self.stem_hdg + self.zig_angle);
        } else {
            core.post_flags(&self.starx_flags, true, ctx.info, &specific);
            self.set_side(core, ctx, Side::Port);
            self.set_hdg = angle360(self.stem_hdg - self.zig_angle);
        }
        self.zig_odo = 0.0;
        if self.count % 2 == 0 {
            self.zag_odo = 0.0;
        }
        // Reproduced: the "start speed" holds the heading at the switch.
        self.spd_start = self.nav.heading;
        self.spd_min = -1.0;
        self.spd_delta = 0.0;
    }

    fn update_req_hdg(&mut self) {
        let delta = if self.zig_angle_fierce > 0.0 {
            self.zig_angle_fierce
        } else {
            self.zig_angle
        };
        self.req_hdg = angle360(if !self.fierce {
            self.set_hdg
        } else {
            match self.side {
                Side::Port => self.nav.heading - delta,
                Side::Star => self.nav.heading + delta,
                Side::Stem => self.stem_hdg,
            }
        });
    }

    fn hdg_line(&self, core: &BehaviorCore, set: bool) -> Option<String> {
        let (draw, hdg, which, color) = if set {
            (self.draw_set, self.set_hdg, "set", &self.set_color)
        } else {
            (self.draw_req, self.req_hdg, "req", &self.req_color)
        };
        if !draw {
            return None;
        }
        let (x, y) = (self.nav.x, self.nav.y);
        let mut s = XYSegList::from_points(&[(x, y), project_point(hdg, 20.0, x, y)]);
        s.obj.label = format!("zig_{which}_{}", core.us);
        s.obj.label_color = Some("off".into());
        s.obj.edge_color = Some(color.clone());
        s.obj.vertex_color = Some(color.clone());
        s.obj.edge_size = Some(1.0);
        s.obj.vertex_size = Some(2.0);
        s.obj.duration = Some(5.0);
        Some(s.spec())
    }

    fn erase_line(core: &BehaviorCore, which: &str) -> String {
        let mut s = XYSegList::default();
        s.obj.label = format!("zig_{which}_{}", core.us);
        s.spec_inactive()
    }
}

/// True if `a` lies on the clockwise arc from `from` to `to` when `to` is clockwise of
/// `from` (less than 360° apart), i.e. within the arc `[min, max]` swept between the
/// two, taken the way the two angles were given (the reference's `containsAngle`).
fn contains_angle(from: f64, to: f64, a: f64) -> bool {
    let (lo, hi) = if to >= from { (from, to) } else { (to, from) };
    let span = hi - lo;
    let rel = (a - lo).rem_euclid(360.0);
    rel <= span + 1e-9
}

impl Default for ZigZag {
    fn default() -> Self {
        Self::new()
    }
}

impl Behavior for ZigZag {
    fn kind(&self) -> &'static str {
        "BHV_ZigZag"
    }
    fn sub_domain_vars(&self) -> &'static [&'static str] {
        &["course", "speed"]
    }
    fn info_vars(&self) -> &'static [&'static str] {
        &["NAV_X", "NAV_Y", "NAV_SPEED", "NAV_HEADING"]
    }
    fn set_param(&mut self, core: &mut BehaviorCore, param: &str, value: &str) -> bool {
        let v = value.trim();
        let n = parse_num(v);
        let spd_max = core
            .domain
            .get("speed")
            .map(|d| d.high())
            .unwrap_or(f64::MAX);
        let flags = match param {
            "zigflag" => Some(&mut self.zig_flags),
            "zagflag" => Some(&mut self.zag_flags),
            "portflag" => Some(&mut self.port_flags),
            "starflag" => Some(&mut self.star_flags),
            "portflagx" => Some(&mut self.portx_flags),
            "starflagx" => Some(&mut self.starx_flags),
            _ => None,
        };
        if let Some(list) = flags {
            return add_flag_spec(list, v).is_ok();
        }
        match param {
            "speed" => match n {
                Some(s) if s >= 0.0 => self.speed = s,
                _ => return false,
            },
            "mod_speed" => {
                if v.eq_ignore_ascii_case("reset") {
                    self.speed = self.speed_orig;
                } else {
                    match n {
                        Some(m) => self.speed = (self.speed + m).clamp(0.0, spd_max),
                        None => return false,
                    }
                }
            }
            "spd_on_active" | "speed_on_active" => match parse_bool(v) {
                Some(b) => self.speed_on_active = b,
                None => return false,
            },
            "stem_hdg" => match n {
                Some(h) => self.stem_hdg = angle360(h),
                None => return false,
            },
            "stem_on_active" => match parse_bool(v) {
                Some(b) => self.stem_on_active = b,
                None => return false,
            },
            "hdg_thresh" => match n {
                Some(t) if t >= 0.0 => self.hdg_thresh = t,
                _ => return false,
            },
            "fierce_zigging" => match parse_bool(v) {
                Some(b) => self.fierce = b,
                None => return false,
            },
            "zig_angle" => match n {
                Some(a) if (1.0..=75.0).contains(&a) => self.zig_angle = a,
                _ => return false,
            },
            "zig_angle_fierce" | "delta_heading" => match n {
                Some(a) if (1.0..=75.0).contains(&a) => self.zig_angle_fierce = a,
                _ => return false,
            },
            "zig_first" => match v.to_ascii_lowercase().as_str() {
                "port" | "left" => self.first_port = true,
                "star" | "starboard" | "right" => self.first_port = false,
                _ => return false,
            },
            "max_zig_legs" => match n {
                Some(l) if l >= 0.0 && l.fract() == 0.0 && l <= f64::from(u32::MAX) => {
                    self.max_legs = l as u32
                }
                _ => return false,
            },
            "max_zig_zags" => match n {
                Some(z) if (1.0..=f64::from(u32::MAX / 2)).contains(&z) => {
                    self.max_legs = 2 * (z as u32)
                }
                _ => return false,
            },
            "max_stem_odo" => match n {
                Some(o) if o > 0.0 => self.max_stem_odo = o,
                _ => return false,
            },
            "visual_hints" => {
                for h in v.split(',') {
                    let Some((k, x)) = h.split_once('=') else {
                        return false;
                    };
                    let x = x.trim();
                    match k.trim().to_ascii_lowercase().as_str() {
                        "draw_set_hdg" => match parse_bool(x) {
                            Some(b) => self.draw_set = b,
                            None => return false,
                        },
                        "draw_req_hdg" => match parse_bool(x) {
                            Some(b) => self.draw_req = b,
                            None => return false,
                        },
                        "set_hdg_color" if !x.is_empty() => self.set_color = x.into(),
                        "req_hdg_color" if !x.is_empty() => self.req_color = x.into(),
                        _ => return false,
                    }
                }
            }
            _ => return false,
        }
        true
    }
    fn on_run_to_idle(&mut self, core: &mut BehaviorCore, _ctx: &BhvCtx) {
        core.post_keyed("VIEW_SEGLIST", Self::erase_line(core, "set"), "set");
        core.post_keyed("VIEW_SEGLIST", Self::erase_line(core, "req"), "req");
        self.reset_odometry();
        self.count = 0;
        self.side = Side::Stem;
    }
    fn on_idle_to_run(&mut self, core: &mut BehaviorCore, ctx: &BhvCtx) {
        if let Some(nav) = OwnNav::read_fresh(ctx, STALE_NAV) {
            if self.stem_on_active {
                self.stem_hdg = nav.heading;
            }
            if self.speed_on_active {
                self.speed = nav.speed;
                self.speed_orig = nav.speed;
            }
            self.nav = nav;
        }
        self.count = 0;
        self.reset_odometry();
        let (x, y) = (self.nav.x, self.nav.y);
        self.stem = Some(((x, y), project_point(self.stem_hdg, 5000.0, x, y)));
        self.set_side(core, ctx, Side::Stem);
    }
    fn on_run_state(&mut self, core: &mut BehaviorCore, ctx: &BhvCtx) -> Option<IvpFunction> {
        self.nav = OwnNav::read_fresh(ctx, STALE_NAV)?;
        if self.stem.is_none() {
            // First ever run without an idle → run transition: record the stem now.
            let (x, y) = (self.nav.x, self.nav.y);
            if self.stem_on_active {
                self.stem_hdg = self.nav.heading;
            }
            if self.speed_on_active {
                self.speed = self.nav.speed;
                self.speed_orig = self.nav.speed;
            }
            self.stem = Some(((x, y), project_point(self.stem_hdg, 5000.0, x, y)));
        }
        self.update_odometry();
        self.update_set_hdg(core, ctx);
        self.update_req_hdg();
        if let Some(s) = self.hdg_line(core, true) {
            core.post_keyed("VIEW_SEGLIST", s, "set");
        }
        if let Some(s) = self.hdg_line(core, false) {
            core.post_keyed("VIEW_SEGLIST", s, "req");
        }
        let odo_done = self.max_stem_odo > 0.0 && self.stem_odo >= self.max_stem_odo;
        if self.legs_complete() || odo_done {
            core.set_complete(ctx.info, &|n| self.macro_value(n));
            return None;
        }
        let spd = speed_spd(core, self.speed, 85.0, 20.0)?;
        let crs = course_peak(core, self.req_hdg, 0.0, 180.0, 0.0)?;
        couple_weighted(&crs, &spd, 50.0, Some(core.pwt))
    }
    fn macro_value(&self, name: &str) -> Option<String> {
        let f = format_double;
        let togo = self.max_legs.saturating_sub(self.count);
        Some(match name {
            "ODO" => f(self.odo),
            "ZIG_ODO" => f(self.zig_odo),
            "ZAG_ODO" => f(self.zag_odo),
            "STEM_DIST" => crate::geometry::fmt_num(self.stem_dist, 2),
            "STEM_ODO" => crate::geometry::fmt_num(self.stem_odo, 2),
            "ZIGS" => self.count.to_string(),
            "ZAGS" => (self.count / 2).to_string(),
            "ZIGS_EVER" => self.count_ever.to_string(),
            "ZAGS_EVER" => (self.count_ever / 2).to_string(),
            "STEM_HDG" => f(self.stem_hdg),
            "STEM_SPD" => f(self.speed_orig),
            "ZIG_START_SPD" => f(self.spd_start),
            "ZIG_MIN_SPD" => f(self.spd_min),
            "ZIG_SPD_DELTA" => f(self.spd_delta),
            // Reproduced: `zigs_togo + 1 / 2` in the reference is `zigs_togo` (integer
            // division binds first).
            "ZIGS_TOGO" | "ZAGS_TOGO" => togo.to_string(),
            "ZIG_PORT" => (self.side == Side::Port).to_string(),
            "ZIG_STAR" => (self.side == Side::Star).to_string(),
            "ZIG_SIDE" => self.side.name().to_string(),
            _ => return None,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::super::test_support::{argmax2, Driver, Nav};
    use super::super::RunState;
    use super::*;
    use crate::logic::Value;

    #[test]
    fn arc_membership() {
        assert!(contains_angle(10.0, -160.0, 300.0));
        assert!(!contains_angle(10.0, -160.0, 90.0));
        assert!(contains_angle(350.0, 520.0, 100.0));
        assert!(!contains_angle(350.0, 520.0, 270.0));
    }

    #[test]
    fn legs_alternate_then_complete() {
        let mut d = Driver::new(
            "BHV_ZigZag",
            "course:0:359:360 speed:0:4:41",
            &[
                ("speed", "2"),
                ("stem_hdg", "90"),
                ("zig_angle", "30"),
                ("hdg_thresh", "5"),
                ("max_zig_legs", "2"),
                ("zigflag", "ZIG = $[ZIGS]"),
                ("portflag", "SIDE = port"),
                ("starflag", "SIDE = star"),
            ],
        );
        let at = |h: f64| Nav::at(0.0, 0.0, h, 2.0);
        let o = d.step(0.0, &at(90.0));
        assert_eq!(o.state, RunState::Active);
        assert_eq!(
            argmax2(o.f.as_ref().unwrap()),
            (60, 20),
            "port first: 90 - 30"
        );
        assert_eq!(o.last("SIDE"), Some(&Value::Str("port".into())));
        // Still turning toward 60.
        let o = d.step(1.0, &at(75.0));
        assert_eq!(o.count("ZIG"), 0);
        // Within 5 degrees: leg done, switch to starboard (120).
        let o = d.step(2.0, &at(62.0));
        assert_eq!(o.last("ZIG"), Some(&Value::Double(1.0)));
        assert_eq!(o.last("SIDE"), Some(&Value::Str("star".into())));
        assert_eq!(argmax2(o.f.as_ref().unwrap()).0, 120);
        let o = d.step(3.0, &at(118.0));
        assert_eq!(o.last("ZIG"), Some(&Value::Double(2.0)));
        let o = d.step(4.0, &at(75.0));
        assert!(o.f.is_some());
        // The third leg ends past max_zig_legs = 2: complete.
        let o = d.step(5.0, &at(61.0));
        assert_eq!(o.state, RunState::Completed);
        assert!(o.f.is_none());
    }

    #[test]
    fn stem_odometer_and_bad_values() {
        let mut d = Driver::new(
            "BHV_ZigZag",
            "course:0:359:360 speed:0:4:41",
            &[
                ("zig_angle", "20"),
                ("max_stem_odo", "50"),
                ("stem_hdg", "0"),
            ],
        );
        d.step(0.0, &Nav::at(0.0, 0.0, 0.0, 1.0));
        let o = d.step(1.0, &Nav::at(3.0, 40.0, 340.0, 1.0));
        assert!(o.f.is_some());
        let o = d.step(2.0, &Nav::at(-3.0, 51.0, 340.0, 1.0));
        assert_eq!(o.state, RunState::Completed);
        let (mut b, mut core) =
            super::super::test_support::bhv("BHV_ZigZag", "course:0:359:360 speed:0:4:41", &[]);
        assert!(!b.set_param(&mut core, "zig_angle", "80"));
        assert!(!b.set_param(&mut core, "zig_first", "up"));
        assert!(b.set_param(&mut core, "max_zig_zags", "3"));
        assert!(b.set_param(&mut core, "speed", "3"));
        assert!(b.set_param(&mut core, "mod_speed", "5"), "clipped to 4");
        assert_eq!(b.macro_value("ZIGS_TOGO").as_deref(), Some("6"));
    }
}
