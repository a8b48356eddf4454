//! BHV_FixedTurn: turn by a fixed accumulated heading change (spec §8.23, with
//! MOOS-IvP's `FixedTurnSet`/`FixedTurn` schedule).
//!
//! Domain `course,speed`. Parameters: `fix_turn` (degrees to turn, ≥ 0, default 0),
//! `mod_hdg` (20: the requested heading is the current heading ∓ this, every
//! iteration), `turn_dir` (`port` default, `star`/`starboard`), `speed` (≥ 0, default
//! 1; `auto` = the speed at the turn start), `timeout` (−1 off), `turn_delay` (−1 off:
//! hold the heading that long first, state `delay`), `turn_spec` (a schedule entry
//! `spd=..,mhdg=..,fhdg|fix=..,tdir|turn=port|star|auto,key=..,timeout=..,flag=VAR=VAL`,
//! or `clear`; an entry with a known `key` modifies that entry), `schedule_repeat`,
//! `stale_nav_thresh` (5 s: older nav ⇒ no function), `radius_rep_var`,
//! `visual_hints` (accepted). A scheduled value overrides the default of the same kind
//! while the schedule lasts.
//!
//! The accumulated change counts heading deltas in the turn direction (deltas the
//! other way subtract). The turn is done when it reaches the fix value, or on timeout:
//! then `FT_REPORT = spd=..,mod_hdg=..,rudder_avg=..[,avg_rad=..,min_rad=..,max_rad=..]`
//! (the radii from positions half a turn apart; `DESIRED_RUDDER` or `DESIRED_RUDDERX`
//! give the rudder), `VIEW_SEGLIST` diameters (label `<us>ft<i>`, 60 s), the
//! behaviour completes (endflags; a perpetual one starts over), the scheduled turn's
//! flags post and the schedule moves on. Objective: ZAIC_SPD(spd, 0.1, spd + 0.4, 85,
//! 20) coupled 50/50 with course ZAIC_PEAK(requested heading, base 180, wrap),
//! normalised, pwt = priority. Macros `TURN_DIST`, `TURN_TIME`, `TURN_RAD`.
//!
//! A schedule direction `rand` is accepted and treated as `auto` (the default
//! direction).

use super::course_speed::{couple_weighted, course_peak, speed_spd};
use super::nav::OwnNav;
use super::{parse_bool, parse_num, Behavior, BehaviorCore, BhvCtx};
use crate::geometry::angle::{angle360, angle_diff};
use crate::geometry::fmt_num;
use crate::geometry::point::dist_point_to_point;
use crate::geometry::XYSegList;
use crate::ivp::IvpFunction;
use crate::logic::{format_double, FlagSpec};

/// One scheduled turn; negative numbers and `None` direction defer to the defaults.
#[derive(Debug, Clone, PartialEq)]
struct ScheduledTurn {
    spd: f64,
    mod_hdg: f64,
    fix_hdg: f64,
    timeout: f64,
    port: Option<bool>,
    key: String,
    flags: Vec<FlagSpec>,
}

impl Default for ScheduledTurn {
    fn default() -> Self {
        ScheduledTurn {
            spd: -1.0,
            mod_hdg: -1.0,
            fix_hdg: -1.0,
            timeout: -1.0,
            port: None,
            key: String::new(),
            flags: Vec::new(),
        }
    }
}

impl ScheduledTurn {
    /// Applies `spd=..,mhdg=..,...`; `false` (nothing applied) on any bad part or a
    /// key that differs from this turn's.
    fn set_params(&mut self, s: &str) -> bool {
        let (mut spd, mut mhdg, mut fix, mut timeout) = (None, None, None, None);
        let (mut dir, mut key) = (None, None);
        let mut flags = Vec::new();
        for part in crate::geometry::split_top(s, ',') {
            let part = part.1.trim();
            let (p, v) = part.split_once('=').unwrap_or((part, ""));
            let (p, v) = (p.trim(), v.trim());
            match p {
                "spd" => spd = Some(v),
                "mhdg" => mhdg = Some(v),
                "fhdg" | "fix" => fix = Some(v),
                "tdir" | "turn" => dir = Some(v.to_ascii_lowercase()),
                "key" => key = Some(v.to_string()),
                "timeout" => timeout = Some(v),
                "flag" => match FlagSpec::parse(v) {
                    Ok(f) => flags.push(f),
                    Err(_) => return false,
                },
                _ => return false,
            }
        }
        if let Some(k) = &key {
            if !k.is_empty() && !self.key.is_empty() && *k != self.key {
                return false;
            }
        }
        let num = |v: Option<&str>| -> Result<Option<f64>, ()> {
            match v {
                None | Some("") => Ok(None),
                Some(x) if x.eq_ignore_ascii_case("auto") => Ok(Some(-1.0)),
                Some(x) => parse_num(x).map(Some).ok_or(()),
            }
        };
        let (Ok(spd), Ok(mhdg), Ok(fix), Ok(timeout)) =
            (num(spd), num(mhdg), num(fix), num(timeout))
        else {
            return false;
        };
        let port = match dir.as_deref() {
            None | Some("") => None,
            Some("port") => Some(Some(true)),
            Some("star" | "starboard") => Some(Some(false)),
            Some("auto" | "rand") => Some(None),
            Some(_) => return false,
        };
        if let Some(v) = spd {
            self.spd = v;
        }
        if let Some(v) = mhdg {
            self.mod_hdg = v;
        }
        if let Some(v) = fix {
            self.fix_hdg = v;
        }
        if let Some(v) = timeout {
            self.timeout = v;
        }
        if let Some(p) = port {
            self.port = p;
        }
        if let Some(k) = key.filter(|k| !k.is_empty()) {
            self.key = k;
        }
        self.flags.extend(flags);
        true
    }
}

/// Turn state.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum State {
    Stem,
    Delay,
    Turning,
}

/// BHV_FixedTurn.
#[derive(Debug, Clone)]
pub struct FixedTurn {
    fix_turn: f64,
    mod_hdg: f64,
    port: bool,
    timeout: f64,
    cruise_spd: f64,
    turn_delay: f64,
    stale: f64,
    radius_rep_var: Option<String>,
    schedule: Vec<ScheduledTurn>,
    schedule_ix: usize,
    schedule_repeat: bool,
    state: State,
    delay_utc: f64,
    osh_prev: f64,
    stem_spd: f64,
    stem_utc: f64,
    sofar: f64,
    rudder: f64,
    marks: Vec<Option<(f64, f64)>>,
    rudders: Vec<f64>,
    radial_labels: Vec<String>,
    last_turn_rad: f64,
    turn_dist: f64,
    turn_start: Option<f64>,
    odo_last: Option<(f64, f64)>,
    nav: OwnNav,
    now: f64,
}

impl FixedTurn {
    /// Defaults of §8.23.
    pub fn new() -> Self {
        FixedTurn {
            fix_turn: 0.0,
            mod_hdg: 20.0,
            port: true,
            timeout: -1.0,
            cruise_spd: 1.0,
            turn_delay: -1.0,
            stale: 5.0,
            radius_rep_var: None,
            schedule: Vec::new(),
            schedule_ix: 0,
            schedule_repeat: false,
            state: State::Stem,
            delay_utc: -1.0,
            osh_prev: 0.0,
            stem_spd: 0.0,
            stem_utc: 0.0,
            sofar: 0.0,
            rudder: 0.0,
            marks: vec![None; 360],
            rudders: Vec::new(),
            radial_labels: Vec::new(),
            last_turn_rad: -1.0,
            turn_dist: 0.0,
            turn_start: None,
            odo_last: None,
            nav: OwnNav::default(),
            now: 0.0,
        }
    }

    fn reset_state(&mut self) {
        self.state = State::Stem;
        self.turn_dist = 0.0;
        self.turn_start = None;
        self.odo_last = None;
        self.osh_prev = 0.0;
        self.stem_spd = 0.0;
        self.stem_utc = 0.0;
        self.sofar = 0.0;
        self.rudder = 0.0;
        self.last_turn_rad = -1.0;
        self.marks = vec![None; 360];
        self.rudders.clear();
    }

    fn turn(&self) -> Option<&ScheduledTurn> {
        self.schedule.get(self.schedule_ix)
    }

    fn curr_spd(&self) -> f64 {
        let mut s = if self.cruise_spd < 0.0 {
            self.stem_spd
        } else {
            self.cruise_spd
        };
        if let Some(t) = self.turn().filter(|t| t.spd > 0.0) {
            s = t.spd;
        }
        s
    }

    fn curr_mod_hdg(&self) -> f64 {
        if self.state == State::Delay {
            return 0.0;
        }
        match self.turn().filter(|t| t.mod_hdg > 0.0) {
            Some(t) => t.mod_hdg,
            None => self.mod_hdg,
        }
    }

    fn curr_fix(&self) -> f64 {
        match self.turn().filter(|t| t.fix_hdg > 0.0) {
            Some(t) => t.fix_hdg,
            None => self.fix_turn,
        }
    }

    fn curr_port(&self) -> bool {
        self.turn().and_then(|t| t.port).unwrap_or(self.port)
    }

    fn curr_timeout(&self) -> f64 {
        match self.turn().filter(|t| t.timeout > 0.0) {
            Some(t) => t.timeout,
            None => self.timeout,
        }
    }

    fn clear_turn_visuals(&mut self, core: &mut BehaviorCore) {
        for label in std::mem::take(&mut self.radial_labels) {
            let mut s = XYSegList::default();
            s.obj.label = label.clone();
            core.post_keyed("VIEW_SEGLIST", s.spec_inactive(), &label);
        }
    }

    /// `handleNewHdg`: true once the turn is accomplished.
    fn handle_new_hdg(&mut self, core: &mut BehaviorCore) -> bool {
        let now = self.now;
        let h = self.nav.heading;
        if self.state == State::Stem && self.turn_delay > 0.0 {
            self.state = State::Delay;
            self.delay_utc = now;
            return false;
        }
        if self.state == State::Delay && now - self.delay_utc < self.turn_delay {
            return false;
        }
        if matches!(self.state, State::Stem | State::Delay) {
            self.state = State::Turning;
            self.osh_prev = h;
            self.stem_spd = self.nav.speed;
            self.stem_utc = now;
            self.sofar = 0.0;
            self.turn_dist = 0.0;
            self.turn_start = Some(now);
            self.odo_last = Some((self.nav.x, self.nav.y));
            self.clear_turn_visuals(core);
        }
        let mut delta = angle_diff(self.osh_prev, h);
        if delta > 0.0 {
            let delta_port = !(h > self.osh_prev || (self.osh_prev - h) > 180.0);
            if self.curr_port() != delta_port {
                delta = -delta;
            }
            self.sofar += delta;
            let slot = angle360(self.sofar) as usize;
            if let Some(m) = self.marks.get_mut(slot) {
                let p = (self.nav.x, self.nav.y);
                *m = Some(match *m {
                    Some(q) => ((q.0 + p.0) / 2.0, (q.1 + p.1) / 2.0),
                    None => p,
                });
            }
            self.rudders.push(self.rudder);
        }
        self.osh_prev = h;
        if self.sofar < self.curr_fix() {
            return false;
        }
        self.state = State::Stem;
        true
    }

    fn post_report(&mut self, core: &mut BehaviorCore) {
        let (mut min_r, mut max_r, mut total, mut count) = (-1.0f64, -1.0f64, 0.0, 0);
        for i in 0..180 {
            let (Some(a), Some(b)) = (self.marks[i], self.marks[i + 180]) else {
                continue;
            };
            let r = dist_point_to_point(a.0, a.1, b.0, b.1) / 2.0;
            if min_r < 0.0 || r < min_r {
                min_r = r;
            }
            if max_r < 0.0 || r > max_r {
                max_r = r;
            }
            total += r;
            count += 1;
            let label = format!("{}ft{}", core.us, count - 1);
            let mut s = XYSegList::from_points(&[a, b]);
            s.obj.label = label.clone();
            s.obj.label_color = Some("off".into());
            s.obj.edge_color = Some("gray70".into());
            s.obj.vertex_color = Some("light_green".into());
            s.obj.vertex_size = Some(5.0);
            s.obj.duration = Some(60.0);
            core.post_keyed("VIEW_SEGLIST", s.spec(), &label);
            self.radial_labels.push(label);
        }
        let rudder_avg = if self.rudders.is_empty() {
            0.0
        } else {
            self.rudders.iter().sum::<f64>() / self.rudders.len() as f64
        };
        let mut r = format!(
            "spd={},mod_hdg={},rudder_avg={}",
            fmt_num(self.curr_spd(), 6),
            fmt_num(self.curr_mod_hdg(), 6),
            fmt_num(rudder_avg, 1)
        );
        if total > 0.0 {
            let avg = total / f64::from(count);
            self.last_turn_rad = avg;
            r.push_str(&format!(
                ",avg_rad={},min_rad={},max_rad={}",
                fmt_num(avg, 2),
                fmt_num(min_r, 2),
                fmt_num(max_r, 2)
            ));
            if let Some(var) = self.radius_rep_var.clone() {
                core.post(&var, avg);
            }
        }
        core.post("FT_REPORT", r);
    }
}

impl Default for FixedTurn {
    fn default() -> Self {
        Self::new()
    }
}

impl Behavior for FixedTurn {
    fn kind(&self) -> &'static str {
        "BHV_FixedTurn"
    }
    fn sub_domain_vars(&self) -> &'static [&'static str] {
        &["course", "speed"]
    }
    fn info_vars(&self) -> &'static [&'static str] {
        &[
            "NAV_X",
            "NAV_Y",
            "NAV_SPEED",
            "NAV_HEADING",
            "DESIRED_RUDDER",
            "DESIRED_RUDDERX",
        ]
    }
    fn set_param(&mut self, _core: &mut BehaviorCore, param: &str, value: &str) -> bool {
        let v = value.trim();
        let n = parse_num(v);
        match param.to_ascii_lowercase().as_str() {
            "fix_turn" => match n {
                Some(x) if x >= 0.0 => self.fix_turn = x,
                _ => return false,
            },
            "mod_hdg" => match n {
                Some(x) => self.mod_hdg = x,
                None => return false,
            },
            "turn_dir" => match v.to_ascii_lowercase().as_str() {
                "port" => self.port = true,
                "star" | "starboard" => self.port = false,
                _ => return false,
            },
            "speed" if v == "auto" => self.cruise_spd = -1.0,
            "speed" => match n {
                Some(x) if x >= 0.0 => self.cruise_spd = x,
                _ => return false,
            },
            "timeout" => match n {
                Some(x) => self.timeout = x,
                None => return false,
            },
            "turn_delay" => match n {
                Some(x) => self.turn_delay = x,
                None => return false,
            },
            "turn_spec" => {
                let lower = v.to_ascii_lowercase();
                if lower == "clear" || lower == "clearall" {
                    self.schedule.clear();
                    self.schedule_ix = 0;
                    return true;
                }
                let mut rest = v;
                if lower.starts_with("clear,") || lower.starts_with("clearall,") {
                    self.schedule.clear();
                    self.schedule_ix = 0;
                    rest = v.split_once(',').map(|x| x.1).unwrap_or("");
                }
                let mut turn = ScheduledTurn::default();
                if !turn.set_params(rest) {
                    return false;
                }
                if !turn.key.is_empty() {
                    for t in &mut self.schedule {
                        if t.key == turn.key {
                            return t.set_params(rest);
                        }
                    }
                }
                self.schedule.push(turn);
            }
            "stale_nav_thresh" => match n {
                Some(x) if x > 0.0 => self.stale = x,
                _ => return false,
            },
            "radius_rep_var" if !v.is_empty() && !v.contains(char::is_whitespace) => {
                self.radius_rep_var = Some(v.to_string())
            }
            "schedule_repeat" => match parse_bool(v) {
                Some(b) => self.schedule_repeat = b,
                None => return false,
            },
            "visual_hints" => {}
            _ => return false,
        }
        true
    }
    fn on_run_to_idle(&mut self, _core: &mut BehaviorCore, _ctx: &BhvCtx) {
        self.state = State::Stem;
    }
    fn on_idle_to_run(&mut self, _core: &mut BehaviorCore, _ctx: &BhvCtx) {
        self.state = State::Stem;
    }
    fn on_run_state(&mut self, core: &mut BehaviorCore, ctx: &BhvCtx) -> Option<IvpFunction> {
        self.nav = OwnNav::read_fresh(ctx, self.stale)?;
        self.now = ctx.info.time();
        if ctx.info.is_known("DESIRED_RUDDER") {
            self.rudder = ctx.info.double_val("DESIRED_RUDDER").unwrap_or(0.0);
        } else if ctx.info.is_known("DESIRED_RUDDERX") {
            self.rudder = ctx.info.double_val("DESIRED_RUDDERX").unwrap_or(0.0);
        }
        if let Some((lx, ly)) = self.odo_last {
            self.turn_dist += dist_point_to_point(lx, ly, self.nav.x, self.nav.y);
            self.odo_last = Some((self.nav.x, self.nav.y));
        }
        let elapsed = self.turn_start.map(|s| self.now - s).unwrap_or(0.0);
        let timeout = self.curr_timeout();
        let timed_out = timeout > 0.0 && elapsed > timeout;
        let turned = self.handle_new_hdg(core);
        if timed_out || turned {
            self.post_report(core);
            core.set_complete(ctx.info, &|n| self.macro_value(n));
            if let Some(t) = self.turn().cloned() {
                core.post_flags(&t.flags, true, ctx.info, &|n| self.macro_value(n));
            }
            self.schedule_ix += 1;
            if self.schedule_repeat && self.schedule_ix >= self.schedule.len() {
                self.schedule_ix = 0;
            }
            if core.perpetual {
                self.reset_state();
            }
            return None;
        }
        let spd = speed_spd(core, self.curr_spd(), 85.0, 20.0)?;
        let m = self.curr_mod_hdg();
        let hdg = angle360(if self.curr_port() {
            self.nav.heading - m
        } else {
            self.nav.heading + m
        });
        let crs = course_peak(core, hdg, 0.0, 180.0, 0.0)?;
        couple_weighted(&crs, &spd, 50.0, Some(core.pwt))
    }
    fn macro_value(&self, name: &str) -> Option<String> {
        match name {
            "TURN_DIST" => Some(fmt_num(self.turn_dist, 1)),
            "TURN_TIME" => Some(format_double(
                self.turn_start.map(|s| self.now - s).unwrap_or(0.0),
            )),
            "TURN_RAD" => Some(format_double(self.last_turn_rad)),
            _ => None,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::super::test_support::{argmax2, bhv, Driver, Nav};
    use super::super::RunState;
    use crate::logic::Value;

    const DOM: &str = "course:0:359:360 speed:0:4:41";

    #[test]
    fn turns_until_the_fixed_change_is_made() {
        let mut d = Driver::new(
            "BHV_FixedTurn",
            DOM,
            &[
                ("fix_turn", "90"),
                ("mod_hdg", "30"),
                ("turn_dir", "star"),
                ("speed", "1.5"),
                ("endflag", "DONE = $[TURN_TIME]"),
            ],
        );
        let o = d.step(0.0, &Nav::at(0.0, 0.0, 0.0, 2.0));
        assert_eq!(
            argmax2(o.f.as_ref().unwrap()),
            (30, 15),
            "heading + 30, 1.5 m/s"
        );
        let o = d.step(1.0, &Nav::at(5.0, 5.0, 40.0, 2.0));
        assert_eq!(argmax2(o.f.as_ref().unwrap()).0, 70);
        // A 10-degree step back to port subtracts.
        d.step(2.0, &Nav::at(6.0, 5.0, 30.0, 2.0));
        let o = d.step(3.0, &Nav::at(8.0, 6.0, 80.0, 2.0));
        assert!(o.f.is_some(), "70 so far");
        let o = d.step(4.0, &Nav::at(9.0, 4.0, 101.0, 2.0));
        assert_eq!(o.state, RunState::Completed);
        assert_eq!(
            o.last("FT_REPORT"),
            Some(&Value::Str("spd=1.5,mod_hdg=30,rudder_avg=0".into()))
        );
        assert_eq!(o.last("DONE"), Some(&Value::Double(4.0)));
    }

    #[test]
    fn schedule_overrides_defaults_and_timeout_ends_a_turn() {
        let mut d = Driver::new(
            "BHV_FixedTurn",
            DOM,
            &[
                ("fix_turn", "360"),
                ("turn_spec", "spd=2,mhdg=45,fix=30,tdir=port,key=a,flag=T=1"),
                ("turn_spec", "key=a,timeout=3"),
                ("perpetual", "true"),
            ],
        );
        let o = d.step(0.0, &Nav::at(0.0, 0.0, 90.0, 1.0));
        assert_eq!(argmax2(o.f.as_ref().unwrap()), (45, 20));
        let o = d.step(4.0, &Nav::at(0.0, 0.0, 85.0, 1.0));
        assert!(o.f.is_none(), "timed out");
        assert_eq!(o.last("T"), Some(&Value::Double(1.0)));
        // Schedule exhausted: back to the defaults (starts a new turn, port, 20).
        let o = d.step(5.0, &Nav::at(0.0, 0.0, 85.0, 1.0));
        assert_eq!(argmax2(o.f.as_ref().unwrap()), (65, 10));
        let (mut b, mut core) = bhv("BHV_FixedTurn", DOM, &[]);
        assert!(!b.set_param(&mut core, "turn_spec", "spd=fast"));
        assert!(!b.set_param(&mut core, "turn_spec", "wobble=1"));
        assert!(b.set_param(&mut core, "turn_spec", "clear"));
        assert!(!b.set_param(&mut core, "turn_dir", "up"));
    }
}
