//! BHV_OpRegion: the operating-region safety monitor (spec §8.9). It never produces a
//! function; a breach posts `BHV_ERROR`, which halts the helm (all-stop
//! `BehaviorError`, `DESIRED_*` = 0) every iteration the breach persists.
//!
//! Checks, each running iteration, in the reference's order:
//! * **polygon** (`polygon`, convex): the vehicle must stay inside. The time inside and
//!   outside is accumulated; a breach is declared after `trigger_exit_time` (0.5 s)
//!   outside — and, with `trigger_entry_time > 0`, only once the vehicle has been
//!   inside that long. A breach posts the `breached_poly_flag`s (once until re-armed)
//!   and `BHV_ERROR = ...Polygon containment failure:  x=.. y=..`; with
//!   `soft_poly_breach` it instead posts `MOOS_MANUAL_OVERRIDE = true` (parking the
//!   helm) and a warning, retracted once the override is lifted;
//! * status posts `OPREG_TRAJECTORY_PERIM_DIST/ETA` (distance along the current
//!   heading to the perimeter, and time at the current speed), `OPREG_ABSOLUTE_PERIM_
//!   DIST/ETA` (nearest perimeter, at the domain's top speed), `OPREG_TIME_REMAINING`
//!   (with `max_time`): distances rounded above 1 m;
//! * **depth** (`max_depth` > 0), **altitude** (`min_altitude` > 0, `NAV_ALTITUDE`) and
//!   **time** (`max_time` > 0, seconds since the first running iteration): a breach
//!   posts its flags once and a `BHV_ERROR`.
//!
//! Also `SECS_IN_POLY`, `time_remaining_var` (rounded above 10 s), `opregion_poly_var`
//! (the polygon's points, at configuration), `VIEW_POLYGON` (label
//! `<us>:<name>:opreg` unless the polygon has one; erased while idle) with
//! `visual_hints` (`vertex_color` brown, `edge_color` aqua, `label_color` aqua,
//! `edge_size` 1, `vertex_size` 3). A fresh post of `reset_var` re-arms: `poly`,
//! `time`, `altitude` (which, as in the reference, also re-arms the depth flags) or
//! `true` (everything).
//!
//! Deviation: with `time_remaining_var` but no `max_time` the reference posts −1 and
//! then 0 to the variable every iteration; here only −1 is posted.

use super::nav::{int_round, post_time_or_int};
use super::{parse_bool, parse_num, Behavior, BehaviorCore, BhvCtx};
use crate::geometry::format::parse_polygon;
use crate::geometry::XYPolygon;
use crate::ivp::IvpFunction;
use crate::logic::flags::add_flag_spec;
use crate::logic::FlagSpec;

/// BHV_OpRegion.
#[derive(Debug, Clone)]
pub struct OpRegion {
    polygon: Option<XYPolygon>,
    max_depth: f64,
    min_altitude: f64,
    max_time: f64,
    trigger_entry_time: f64,
    trigger_exit_time: f64,
    trigger_on_entry: bool,
    soft_poly_breach: bool,
    reset_var: Option<String>,
    time_remaining_var: Option<String>,
    poly_var: Option<String>,
    flags_poly: Vec<FlagSpec>,
    flags_time: Vec<FlagSpec>,
    flags_depth: Vec<FlagSpec>,
    flags_altitude: Vec<FlagSpec>,
    posted_poly: bool,
    posted_time: bool,
    posted_depth: bool,
    posted_altitude: bool,
    soft_posted: bool,
    hint_vertex_color: String,
    hint_edge_color: String,
    hint_label_color: String,
    hint_edge_size: f64,
    hint_vertex_size: f64,
    first_time: bool,
    previous_time: f64,
    start_time: f64,
    delta_time: f64,
    elapsed: f64,
    secs_in: f64,
    secs_out: f64,
    previously_in: bool,
    entry_made: bool,
}

impl OpRegion {
    /// Defaults of §8.9.
    pub fn new() -> Self {
        OpRegion {
            polygon: None,
            max_depth: 0.0,
            min_altitude: 0.0,
            max_time: 0.0,
            trigger_entry_time: 1.0,
            trigger_exit_time: 0.5,
            trigger_on_entry: false,
            soft_poly_breach: false,
            reset_var: None,
            time_remaining_var: None,
            poly_var: None,
            flags_poly: Vec::new(),
            flags_time: Vec::new(),
            flags_depth: Vec::new(),
            flags_altitude: Vec::new(),
            posted_poly: false,
            posted_time: false,
            posted_depth: false,
            posted_altitude: false,
            soft_posted: false,
            hint_vertex_color: "brown".into(),
            hint_edge_color: "aqua".into(),
            hint_label_color: "aqua".into(),
            hint_edge_size: 1.0,
            hint_vertex_size: 3.0,
            first_time: true,
            previous_time: 0.0,
            start_time: 0.0,
            delta_time: 0.0,
            elapsed: 0.0,
            secs_in: 0.0,
            secs_out: 0.0,
            previously_in: false,
            entry_made: false,
        }
    }

    fn check_for_reset(&mut self, ctx: &BhvCtx) {
        let Some(var) = &self.reset_var else {
            return;
        };
        if ctx.info.t_query(var) != 0.0 {
            return;
        }
        let Some(s) = ctx.info.s_query(var) else {
            return;
        };
        let s = s.to_ascii_lowercase();
        let all = s == "true";
        if all || s == "poly" {
            self.posted_poly = false;
            self.secs_in = 0.0;
            self.previously_in = false;
            self.entry_made = false;
        }
        if all || s == "time" {
            self.first_time = true;
            self.posted_time = false;
        }
        if all || s == "altitude" {
            self.posted_altitude = false;
            self.posted_depth = false;
        }
    }

    fn set_time_stamps(&mut self, now: f64) {
        if self.first_time {
            self.start_time = now;
            self.delta_time = 0.0;
            self.first_time = false;
        } else {
            self.delta_time = now - self.previous_time;
        }
        self.previous_time = now;
        self.elapsed = now - self.start_time;
    }

    fn post_breach_flags(&mut self, core: &mut BehaviorCore, ctx: &BhvCtx, which: Breach) {
        let (posted, flags) = match which {
            Breach::Poly => (&mut self.posted_poly, &self.flags_poly),
            Breach::Time => (&mut self.posted_time, &self.flags_time),
            Breach::Depth => (&mut self.posted_depth, &self.flags_depth),
            Breach::Altitude => (&mut self.posted_altitude, &self.flags_altitude),
        };
        if !*posted {
            *posted = true;
            core.post_flags(flags, false, ctx.info, &|_| None);
        }
    }

    fn polygon_verify(&mut self, core: &mut BehaviorCore, ctx: &BhvCtx) {
        let Some(poly) = &self.polygon else {
            return;
        };
        let (Some(x), Some(y)) = (ctx.info.double_val("NAV_X"), ctx.info.double_val("NAV_Y"))
        else {
            core.post_emessage("No ownship info in info_buffer");
            return;
        };
        let contained = poly.contains(x, y);
        if contained {
            self.secs_out = 0.0;
            self.secs_in = if self.previously_in {
                self.secs_in + self.delta_time
            } else {
                0.0
            };
            self.previously_in = true;
            if self.secs_in >= self.trigger_entry_time {
                self.entry_made = true;
            }
            return;
        }
        self.secs_in = 0.0;
        self.secs_out = if self.previously_in {
            0.0
        } else {
            self.secs_out + self.delta_time
        };
        self.previously_in = false;
        if self.trigger_on_entry && !self.entry_made {
            return;
        }
        if self.secs_out < self.trigger_exit_time {
            return;
        }
        self.post_breach_flags(core, ctx, Breach::Poly);
        if self.soft_poly_breach {
            core.post_repeatable("MOOS_MANUAL_OVERRIDE", "true");
            core.post_wmessage("Soft polygon containment breach");
            self.soft_posted = true;
            self.posted_poly = false;
            self.secs_in = 0.0;
            self.previously_in = false;
            self.entry_made = false;
        } else {
            core.post_emessage(&format!(
                "BHV_OpRegion Polygon containment failure:  x={x:.1} y={y:.1}"
            ));
        }
    }

    fn check_for_soft_poly_reset(&mut self, core: &mut BehaviorCore, ctx: &BhvCtx) {
        if !self.soft_poly_breach || !self.soft_posted {
            return;
        }
        let Some(v) = ctx.info.s_query("MOOS_MANUAL_OVERRIDE") else {
            return;
        };
        if v.eq_ignore_ascii_case("false") {
            // The retraction of the warning (a `retract`-keyed post in the reference).
            let msg = format!("{}: Soft polygon containment breach", core.name);
            core.post_keyed("BHV_WARNING", msg, "retract");
            self.soft_posted = false;
        }
    }

    fn post_poly_status(&mut self, core: &mut BehaviorCore, ctx: &BhvCtx) {
        let i = ctx.info;
        let (x, y, spd, hdg) = match (
            i.double_val("NAV_X"),
            i.double_val("NAV_Y"),
            i.double_val("NAV_SPEED"),
            i.double_val("NAV_HEADING"),
        ) {
            (Some(x), Some(y), Some(s), Some(h)) => (x, y, s, h),
            (x, y, s, _) => {
                let missing = if x.is_none() {
                    "NAV_X"
                } else if y.is_none() {
                    "NAV_Y"
                } else if s.is_none() {
                    "NAV_SPEED"
                } else {
                    "NAV_HEADING"
                };
                core.post_emessage(&format!(
                    "No ownship {missing} ({}) in info_buffer",
                    core.us
                ));
                return;
            }
        };
        let Some(top) = core.domain.get("speed").map(|d| d.high()) else {
            core.post_emessage("No Top-Speed info found in the decision domain");
            return;
        };
        let Some(poly) = &self.polygon else {
            return;
        };
        let traj = ray_dist_to_poly(poly, x, y, hdg);
        let traj_eta = if spd > 0.0 { traj / spd } else { 0.0 };
        let abs = poly.dist_to_poly(x, y).unwrap_or(0.0);
        let abs_eta = if top > 0.0 { abs / top } else { 0.0 };
        post_dist(core, "OPREG_TRAJECTORY_PERIM_DIST", traj);
        core.post("OPREG_TRAJECTORY_PERIM_ETA", int_round(traj_eta));
        post_dist(core, "OPREG_ABSOLUTE_PERIM_DIST", abs);
        core.post("OPREG_ABSOLUTE_PERIM_ETA", int_round(abs_eta));
        if self.max_time > 0.0 {
            core.post(
                "OPREG_TIME_REMAINING",
                (self.max_time - self.elapsed).max(0.0),
            );
        }
    }

    fn depth_verify(&mut self, core: &mut BehaviorCore, ctx: &BhvCtx) {
        if self.max_depth <= 0.0 {
            return;
        }
        let Some(d) = ctx.info.double_val("NAV_DEPTH") else {
            core.post_emessage("No ownship depth in info_buffer.");
            return;
        };
        if d > self.max_depth {
            self.post_breach_flags(core, ctx, Breach::Depth);
            core.post_emessage(&format!(
                "OpRegion Depth failure: max:{:.2} detected:{d:.2}",
                self.max_depth
            ));
        }
    }

    fn altitude_verify(&mut self, core: &mut BehaviorCore, ctx: &BhvCtx) {
        if self.min_altitude <= 0.0 {
            return;
        }
        let Some(a) = ctx.info.double_val("NAV_ALTITUDE") else {
            core.post_emessage("No ownship altitude in info_buffer.");
            return;
        };
        if a < self.min_altitude {
            self.post_breach_flags(core, ctx, Breach::Altitude);
            core.post_emessage(&format!(
                "OpRegion Altitude failure: Min-Altitude:{:.2}  Detected Altitude: {a:.2}",
                self.min_altitude
            ));
        }
    }

    fn timeout_verify(&mut self, core: &mut BehaviorCore, ctx: &BhvCtx) {
        if self.max_time <= 0.0 || self.elapsed <= self.max_time {
            return;
        }
        self.post_breach_flags(core, ctx, Breach::Time);
        core.post_emessage(&format!(
            "OpRegion timeout failure: MaxTime:{:.2}  Elapsed Time: {:.2}",
            self.max_time, self.elapsed
        ));
    }

    fn post_time_remaining(&self, core: &mut BehaviorCore) {
        let Some(var) = &self.time_remaining_var else {
            return;
        };
        if self.max_time <= 0.0 {
            core.post(var, -1.0);
            return;
        }
        let rem = (self.max_time - self.elapsed).max(0.0);
        if rem > 10.0 {
            core.post(var, int_round(rem));
        } else {
            core.post(var, rem);
        }
    }

    fn view_polygon(&self, core: &BehaviorCore, active: bool) -> Option<String> {
        let mut p = self.polygon.clone()?;
        if p.is_empty() || core.us.is_empty() {
            return None;
        }
        if p.obj.label.is_empty() {
            p.obj.label = format!("{}:{}:opreg", core.us, core.name);
        }
        if !active {
            p.obj.active = Some(false);
            return Some(p.spec());
        }
        p.obj.vertex_color = Some(self.hint_vertex_color.clone());
        p.obj.edge_color = Some(self.hint_edge_color.clone());
        p.obj.label_color = Some(self.hint_label_color.clone());
        p.obj.edge_size = Some(self.hint_edge_size);
        p.obj.vertex_size = Some(self.hint_vertex_size);
        Some(p.spec())
    }

    fn visual_hint(&mut self, hint: &str) {
        let Some((k, v)) = hint.split_once('=') else {
            return;
        };
        let (k, v) = (k.trim().to_ascii_lowercase(), v.trim());
        let n = parse_num(v).filter(|n| *n >= 0.0);
        match (k.as_str(), n) {
            ("vertex_color", _) if !v.is_empty() => self.hint_vertex_color = v.to_string(),
            ("edge_color", _) if !v.is_empty() => self.hint_edge_color = v.to_string(),
            ("label_color", _) if !v.is_empty() => self.hint_label_color = v.to_string(),
            ("edge_size", Some(s)) => self.hint_edge_size = s,
            ("vertex_size", Some(s)) => self.hint_vertex_size = s,
            _ => {}
        }
    }
}

#[derive(Debug, Clone, Copy)]
enum Breach {
    Poly,
    Time,
    Depth,
    Altitude,
}

/// Posts a distance as is when at most 1 m, rounded otherwise.
fn post_dist(core: &mut BehaviorCore, var: &str, d: f64) {
    post_time_or_int(core, var, d);
}

/// Distance from `(x, y)` along heading `hdg` to the polygon's boundary, −1 if the ray
/// meets no edge (the reference's `dist_to_poly(x, y, angle)`).
pub fn ray_dist_to_poly(poly: &XYPolygon, x: f64, y: f64, hdg: f64) -> f64 {
    let v = poly.vertices();
    let n = v.len();
    if n < 2 {
        return -1.0;
    }
    let (dx, dy) = (hdg.to_radians().sin(), hdg.to_radians().cos());
    let mut best = f64::INFINITY;
    for i in 0..n {
        let (a, b) = (&v[i], &v[(i + 1) % n]);
        let (ex, ey) = (b.x - a.x, b.y - a.y);
        let den = dx * ey - dy * ex;
        if den.abs() < 1e-12 {
            continue;
        }
        let (wx, wy) = (a.x - x, a.y - y);
        let t = (wx * ey - wy * ex) / den;
        let s = (wx * dy - wy * dx) / den;
        if t >= 0.0 && (-1e-9..=1.0 + 1e-9).contains(&s) && t < best {
            best = t;
        }
    }
    if best.is_finite() {
        best
    } else {
        -1.0
    }
}

impl Default for OpRegion {
    fn default() -> Self {
        Self::new()
    }
}

fn var_name(v: &str) -> Option<String> {
    (!v.is_empty() && !v.contains(char::is_whitespace)).then(|| v.to_string())
}

impl Behavior for OpRegion {
    fn kind(&self) -> &'static str {
        "BHV_OpRegion"
    }
    fn sub_domain_vars(&self) -> &'static [&'static str] {
        &[]
    }
    fn info_vars(&self) -> &'static [&'static str] {
        &[
            "NAV_X",
            "NAV_Y",
            "NAV_HEADING",
            "NAV_SPEED",
            "NAV_DEPTH",
            "NAV_ALTITUDE",
            "MOOS_MANUAL_OVERRIDE",
        ]
    }
    fn dynamic_info_vars(&self) -> Vec<String> {
        self.reset_var.iter().cloned().collect()
    }
    fn set_param(&mut self, _core: &mut BehaviorCore, param: &str, value: &str) -> bool {
        let v = value.trim();
        let nonneg = parse_num(v).filter(|n| *n >= 0.0);
        match param {
            "polygon" => match parse_polygon(v) {
                Ok(p) if p.is_convex() => self.polygon = Some(p),
                _ => return false,
            },
            "max_depth" => match nonneg {
                Some(d) => self.max_depth = d,
                None => return false,
            },
            "min_altitude" => match nonneg {
                Some(a) => self.min_altitude = a,
                None => return false,
            },
            "max_time" => match nonneg {
                Some(t) => self.max_time = t,
                None => return false,
            },
            "trigger_exit_time" => match nonneg {
                Some(t) => self.trigger_exit_time = t,
                None => return false,
            },
            "trigger_entry_time" => match nonneg {
                Some(t) => {
                    self.trigger_entry_time = t;
                    if t > 0.0 {
                        self.trigger_on_entry = true;
                    }
                }
                None => return false,
            },
            "reset_var" => match var_name(v) {
                Some(n) => self.reset_var = Some(n),
                None => return false,
            },
            "time_remaining_var" => match var_name(v) {
                Some(n) => self.time_remaining_var = Some(n),
                None => return false,
            },
            "opregion_poly_var" => match var_name(v) {
                Some(n) => self.poly_var = Some(n),
                None => return false,
            },
            "soft_poly_breach" => match parse_bool(v) {
                Some(b) => self.soft_poly_breach = b,
                None => return false,
            },
            "breached_poly_flag"
            | "breached_time_flag"
            | "breached_depth_flag"
            | "breached_altitude_flag" => {
                let list = match param {
                    "breached_poly_flag" => &mut self.flags_poly,
                    "breached_time_flag" => &mut self.flags_time,
                    "breached_depth_flag" => &mut self.flags_depth,
                    _ => &mut self.flags_altitude,
                };
                if add_flag_spec(list, v).is_err() {
                    return false;
                }
            }
            "visual_hints" => {
                for h in v.split(',') {
                    self.visual_hint(h);
                }
            }
            _ => return false,
        }
        true
    }
    fn on_set_param_complete(&mut self, core: &mut BehaviorCore) {
        if let (Some(var), Some(p)) = (&self.poly_var, &self.polygon) {
            if !p.is_empty() {
                let spec = p.to_seglist().spec_pts(2);
                core.post(var, spec);
            }
        }
    }
    fn on_idle_state(&mut self, core: &mut BehaviorCore, ctx: &BhvCtx) {
        self.check_for_reset(ctx);
        self.post_time_remaining(core);
        if let Some(spec) = self.view_polygon(core, false) {
            core.post("VIEW_POLYGON", spec);
        }
    }
    fn on_run_state(&mut self, core: &mut BehaviorCore, ctx: &BhvCtx) -> Option<IvpFunction> {
        self.check_for_reset(ctx);
        self.set_time_stamps(ctx.info.time());
        self.check_for_soft_poly_reset(core, ctx);
        self.polygon_verify(core, ctx);
        self.post_poly_status(core, ctx);
        self.depth_verify(core, ctx);
        self.altitude_verify(core, ctx);
        self.timeout_verify(core, ctx);
        self.post_time_remaining(core);
        core.post("SECS_IN_POLY", self.secs_in);
        if let Some(spec) = self.view_polygon(core, true) {
            core.post("VIEW_POLYGON", spec);
        }
        None
    }
}

#[cfg(test)]
mod tests {
    use super::super::test_support::{bhv, Driver, Nav};
    use super::super::RunState;
    use super::*;
    use crate::logic::Value;

    const DOM: &str = "course:0:359:360 speed:0:4:41";
    const SQUARE: &str = "pts={-50,-50:50,-50:50,50:-50,50}";

    fn is_error(o: &super::super::test_support::StepOut) -> bool {
        o.posts.iter().any(|(v, _)| v == "BHV_ERROR")
    }

    #[test]
    fn polygon_breach_after_exit_time_and_flags_once() {
        let mut d = Driver::new(
            "BHV_OpRegion",
            DOM,
            &[
                ("polygon", SQUARE),
                ("trigger_exit_time", "1"),
                ("breached_poly_flag", "BREACH = true"),
            ],
        );
        let at = |x: f64| Nav::at(x, 0.0, 90.0, 2.0);
        let o = d.step(0.0, &at(0.0));
        assert_eq!(o.state, RunState::Running);
        assert!(o.f.is_none() && !is_error(&o));
        assert_eq!(
            o.last("OPREG_TRAJECTORY_PERIM_DIST"),
            Some(&Value::Double(50.0))
        );
        assert_eq!(
            o.last("OPREG_TRAJECTORY_PERIM_ETA"),
            Some(&Value::Double(25.0))
        );
        assert_eq!(
            o.last("OPREG_ABSOLUTE_PERIM_ETA"),
            Some(&Value::Double(13.0))
        );
        assert!(
            matches!(o.last("VIEW_POLYGON"), Some(Value::Str(s)) if s.contains("label=abe:b:opreg"))
        );
        // Outside: tolerated for 1 s.
        let o = d.step(1.0, &at(60.0));
        assert!(!is_error(&o));
        let o = d.step(1.5, &at(60.0));
        assert!(!is_error(&o));
        let o = d.step(2.0, &at(60.0));
        assert!(is_error(&o));
        assert!(!d.slot.core.state_ok, "the helm halts");
        assert_eq!(o.count("BREACH"), 1);
        assert!(matches!(
            o.last("BHV_ERROR"),
            Some(Value::Str(s)) if s == "b: BHV_OpRegion Polygon containment failure:  x=60.0 y=0.0"
        ));
        // The breach persists: an error every iteration, the flag not again.
        let o = d.step(2.5, &at(60.0));
        assert!(is_error(&o));
        assert_eq!(o.count("BREACH"), 0);
        // Back inside: fine again.
        let o = d.step(3.0, &at(10.0));
        assert!(!is_error(&o));
    }

    #[test]
    fn soft_breach_parks_and_entry_trigger_waits() {
        let mut d = Driver::new(
            "BHV_OpRegion",
            DOM,
            &[
                ("polygon", SQUARE),
                ("soft_poly_breach", "true"),
                ("trigger_exit_time", "0"),
                ("trigger_entry_time", "2"),
            ],
        );
        let at = |x: f64| Nav::at(x, 0.0, 90.0, 2.0);
        // Starts outside: no breach before an entry of 2 s was made.
        let o = d.step(0.0, &at(80.0));
        assert!(o.count("MOOS_MANUAL_OVERRIDE") == 0);
        d.step(1.0, &at(0.0));
        d.step(2.0, &at(0.0));
        d.step(3.0, &at(0.0));
        let o = d.step(4.0, &at(80.0));
        assert_eq!(
            o.last("MOOS_MANUAL_OVERRIDE"),
            Some(&Value::Str("true".into()))
        );
        assert!(!is_error(&o));
        assert!(d.slot.core.state_ok);
    }

    #[test]
    fn depth_time_and_reset() {
        let mut d = Driver::new(
            "BHV_OpRegion",
            "course:0:359:360 speed:0:4:41 depth:0:100:101",
            &[
                ("max_depth", "10"),
                ("max_time", "5"),
                ("time_remaining_var", "LEFT"),
                ("breached_time_flag", "TIMEOUT = true"),
                ("reset_var", "OPREG_RESET"),
            ],
        );
        let at = |z: f64| Nav::at(0.0, 0.0, 0.0, 1.0).depth(z);
        let o = d.step(0.0, &at(5.0));
        assert_eq!(o.last("LEFT"), Some(&Value::Double(5.0)));
        assert!(!is_error(&o));
        let o = d.step(1.0, &at(12.0));
        assert!(matches!(o.last("BHV_ERROR"), Some(Value::Str(s)) if s.contains("Depth failure")));
        let o = d.step(6.0, &at(5.0));
        assert!(matches!(o.last("BHV_ERROR"), Some(Value::Str(s)) if s.contains("timeout")));
        assert_eq!(o.count("TIMEOUT"), 1);
        // A reset restarts the clock.
        let o = d.step(7.0, &at(5.0).var("OPREG_RESET", "time"));
        assert!(!is_error(&o), "{:?}", o.posts);
        assert_eq!(o.last("LEFT"), Some(&Value::Double(5.0)));
    }

    #[test]
    fn configuration_rules() {
        let (mut b, mut core) = bhv("BHV_OpRegion", DOM, &[]);
        assert!(
            !b.set_param(&mut core, "polygon", "0,0:10,10:0,10:10,0"),
            "not convex"
        );
        assert!(!b.set_param(&mut core, "max_depth", "-1"));
        assert!(!b.set_param(&mut core, "soft_poly_breach", "maybe"));
        assert!(b.set_param(&mut core, "visual_hints", "edge_color=red,bogus=1"));
        let p = parse_polygon(SQUARE).unwrap();
        assert_eq!(ray_dist_to_poly(&p, 0.0, 0.0, 45.0), 50.0 * 2f64.sqrt());
        assert_eq!(ray_dist_to_poly(&p, 100.0, 0.0, 0.0), -1.0);
        let (_, mut core) = bhv(
            "BHV_OpRegion",
            DOM,
            &[("polygon", SQUARE), ("opregion_poly_var", "OPREG_POLY")],
        );
        let posts: Vec<_> = std::mem::take(&mut core.posts);
        assert!(posts.iter().any(|p| p.var == "OPREG_POLY"
            && p.value == Value::Str("pts={-50,-50:50,-50:50,50:-50,50}".into())));
    }
}
