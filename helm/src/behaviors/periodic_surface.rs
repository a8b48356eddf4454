//! BHV_PeriodicSurface: bring a UUV to the surface periodically for a GPS fix
//! (spec §8.17; s4_delta).
//!
//! Domain `speed,depth`. Every `period` (300 s) since the last *mark* — any new value
//! of `mark_variable` (default `GPS_UPDATE_RECEIVED`), or the first iteration — it
//! ascends: state `waiting` → `ascending` (posts `PERIODIC_ASCEND=true`, records the
//! depth and speed at the start) → `at_surface` once `NAV_DEPTH ≤ zero_speed_depth`
//! (posts `PERIODIC_ASCEND=false`) → back to `waiting` at the next mark, or after
//! `max_time_at_surface` (300 s) without one (posts `PSF_AT_SURFACE_TIMEOUT =
//! Timestamp=<t>`). While waiting (and on the marking iteration) no function. Speed
//! while ascending per `ascent_grade`: `linear` (default), `quadratic`, `quasi`
//! (exponent 1.5) or `fullspeed` fraction of the start speed (`ascent_speed`, or the
//! current speed with `current`), falling to 0 at `zero_speed_depth`; 0 at the
//! surface. Objective: ZAIC_PEAK speed (summit = that speed, base width 0.5, or 0 at
//! zero speed) coupled 50/50 with ZAIC_PEAK depth (summit 0, no width), pwt = priority.
//! Posts `PENDING_SURFACE` (seconds to the next ascent, rounded; also while idle) and
//! `TIME_AT_SURFACE` (0 unless at the surface). `acomms_mark_variable = VAR,interval,
//! max_time`: each new value of VAR extends the period by `interval`, at most by
//! `max_time`. Missing `NAV_DEPTH`/`NAV_SPEED` is a `BHV_ERROR` (also while idle, as
//! in the reference).

use super::course_speed::speed_peak;
use super::nav::post_int;
use super::{parse_num, zaic_peak, Behavior, BehaviorCore, BhvCtx};
use crate::build::couple;
use crate::ivp::IvpFunction;

/// Ascent speed profile.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Grade {
    Linear,
    Quadratic,
    Quasi,
    FullSpeed,
}

/// Cycle state.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum State {
    Waiting,
    Ascending,
    AtSurface,
}

/// BHV_PeriodicSurface.
#[derive(Debug, Clone)]
pub struct PeriodicSurface {
    period: f64,
    mark_var: String,
    acomms: Option<(String, f64, f64)>,
    pending_var: String,
    atsurface_var: String,
    max_time_at_surface: f64,
    ascent_speed: f64,
    zero_speed_depth: f64,
    grade: Grade,
    first: bool,
    first_double: bool,
    first_string: bool,
    mark_double: f64,
    mark_string: String,
    amark_string: String,
    extension: f64,
    mark_time: f64,
    surface_time: f64,
    depth_at_ascent: f64,
    speed_at_ascent: f64,
    state: State,
    depth: f64,
    speed: f64,
    now: f64,
}

impl PeriodicSurface {
    /// Defaults of §8.17.
    pub fn new() -> Self {
        PeriodicSurface {
            period: 300.0,
            mark_var: "GPS_UPDATE_RECEIVED".into(),
            acomms: None,
            pending_var: "PENDING_SURFACE".into(),
            atsurface_var: "TIME_AT_SURFACE".into(),
            max_time_at_surface: 300.0,
            ascent_speed: -1.0,
            zero_speed_depth: 0.0,
            grade: Grade::Linear,
            first: true,
            first_double: true,
            first_string: true,
            mark_double: 0.0,
            mark_string: String::new(),
            amark_string: String::new(),
            extension: 0.0,
            mark_time: 0.0,
            surface_time: 0.0,
            depth_at_ascent: 0.0,
            speed_at_ascent: 0.0,
            state: State::Waiting,
            depth: 0.0,
            speed: 0.0,
            now: 0.0,
        }
    }

    fn update_info(&mut self, core: &mut BehaviorCore, ctx: &BhvCtx) -> bool {
        self.now = ctx.info.time();
        match (
            ctx.info.double_val("NAV_DEPTH"),
            ctx.info.double_val("NAV_SPEED"),
        ) {
            (Some(d), Some(s)) => {
                self.depth = d;
                self.speed = s;
                true
            }
            _ => {
                core.post_emessage("No ownship NAV_DEPTH or NAV_SPEED in info_buffer");
                false
            }
        }
    }

    fn pending(&self) -> f64 {
        self.period - (self.now - self.mark_time) + self.extension
    }

    /// `checkForMarking`: true (and the period restarts) on a new mark.
    fn check_marking(&mut self, ctx: &BhvCtx) -> bool {
        let mut noted = false;
        if self.first {
            self.first = false;
            noted = true;
        } else {
            if let Some(d) = ctx.info.double_val(&self.mark_var) {
                if self.first_double || d != self.mark_double {
                    noted = true;
                    self.mark_double = d;
                    self.first_double = false;
                }
            }
            if let Some(s) = ctx.info.string_val(&self.mark_var) {
                if self.first_string || s != self.mark_string {
                    noted = true;
                    self.mark_string = s;
                    self.first_string = false;
                }
            }
        }
        if noted {
            self.mark_time = self.now;
            self.extension = 0.0;
        }
        noted
    }

    fn check_acomms_marking(&mut self, ctx: &BhvCtx) {
        let Some((var, interval, max_time)) = &self.acomms else {
            return;
        };
        if self.extension >= *max_time {
            return;
        }
        if let Some(s) = ctx.info.string_val(var) {
            if s != self.amark_string {
                self.amark_string = s;
                self.extension = (self.extension + interval).min(*max_time);
            }
        }
    }

    /// `setDesiredSpeed` while ascending.
    fn ascent_speed(&self) -> f64 {
        let z = self.zero_speed_depth;
        if self.depth_at_ascent <= z || self.depth <= z {
            return 0.0;
        }
        if self.depth > self.depth_at_ascent {
            return self.speed_at_ascent;
        }
        let pct = (self.depth - z) / (self.depth_at_ascent - z);
        self.speed_at_ascent
            * match self.grade {
                Grade::Linear => pct,
                Grade::Quadratic => pct * pct,
                Grade::Quasi => pct.powf(1.5),
                Grade::FullSpeed => 1.0,
            }
    }
}

impl Default for PeriodicSurface {
    fn default() -> Self {
        Self::new()
    }
}

fn var_name(v: &str) -> Option<String> {
    let v = v.trim();
    (!v.is_empty() && !v.contains(char::is_whitespace)).then(|| v.to_string())
}

impl Behavior for PeriodicSurface {
    fn kind(&self) -> &'static str {
        "BHV_PeriodicSurface"
    }
    fn sub_domain_vars(&self) -> &'static [&'static str] {
        &["speed", "depth"]
    }
    fn info_vars(&self) -> &'static [&'static str] {
        &["NAV_DEPTH", "NAV_SPEED"]
    }
    fn dynamic_info_vars(&self) -> Vec<String> {
        let mut v = vec![self.mark_var.clone()];
        if let Some((a, _, _)) = &self.acomms {
            v.push(a.clone());
        }
        v
    }
    fn set_param(&mut self, _core: &mut BehaviorCore, param: &str, value: &str) -> bool {
        let v = value.trim();
        let n = parse_num(v);
        match param {
            "period" => match n {
                Some(p) if p > 0.0 => self.period = p,
                _ => return false,
            },
            "mark_variable" => match var_name(v) {
                Some(name) => self.mark_var = name,
                None => return false,
            },
            "acomms_mark_variable" => {
                let parts: Vec<&str> = v.split(',').map(str::trim).collect();
                let [var, interval, max_time] = parts.as_slice() else {
                    return false;
                };
                let (Some(var), Some(i), Some(m)) =
                    (var_name(var), parse_num(interval), parse_num(max_time))
                else {
                    return false;
                };
                if i <= 0.0 || m < i {
                    return false;
                }
                self.acomms = Some((var, i, m));
                self.extension = 0.0;
            }
            "pending_status_variable" | "pending_status_var" => match var_name(v) {
                Some(name) => self.pending_var = name,
                None => return false,
            },
            "atsurface_status_variable" | "atsurface_status_var" => match var_name(v) {
                Some(name) => self.atsurface_var = name,
                None => return false,
            },
            "speed_to_surface" | "ascent_speed" => match n {
                Some(s) if s >= 0.0 => self.ascent_speed = s,
                None if v == "current" => self.ascent_speed = -1.0,
                _ => return false,
            },
            "zero_speed_depth" => match n {
                Some(d) if d >= 0.0 => self.zero_speed_depth = d,
                _ => return false,
            },
            "max_time_at_surface" => match n {
                Some(t) if t >= 0.0 => self.max_time_at_surface = t,
                _ => return false,
            },
            "ascent_grade" => {
                self.grade = match v.to_ascii_lowercase().as_str() {
                    "linear" => Grade::Linear,
                    "quadratic" => Grade::Quadratic,
                    "quasi" => Grade::Quasi,
                    "fullspeed" => Grade::FullSpeed,
                    _ => return false,
                }
            }
            _ => return false,
        }
        true
    }
    fn on_idle_state(&mut self, core: &mut BehaviorCore, ctx: &BhvCtx) {
        self.update_info(core, ctx);
        if self.depth >= self.zero_speed_depth && self.first {
            self.first = false;
            self.mark_time = self.now;
        }
        if !self.pending_var.is_empty() {
            let (var, p) = (self.pending_var.clone(), self.pending());
            post_int(core, &var, p);
        }
    }
    fn on_run_state(&mut self, core: &mut BehaviorCore, ctx: &BhvCtx) -> Option<IvpFunction> {
        if !self.update_info(core, ctx) {
            let var = self.pending_var.clone();
            core.post(&var, "ERROR");
            return None;
        }
        let pending = self.pending();
        let (pvar, svar) = (self.pending_var.clone(), self.atsurface_var.clone());
        post_int(core, &pvar, pending);
        if self.check_marking(ctx) {
            return None;
        }
        self.check_acomms_marking(ctx);
        if pending > 0.0 {
            self.state = State::Waiting;
            core.post(&svar, 0.0);
            return None;
        }
        if self.state == State::Waiting {
            self.state = State::Ascending;
            core.post("PERIODIC_ASCEND", "true");
            self.depth_at_ascent = self.depth;
            self.speed_at_ascent = if self.ascent_speed >= 0.0 {
                self.ascent_speed
            } else {
                self.speed
            };
        }
        if self.state == State::Ascending && self.depth <= self.zero_speed_depth {
            core.post("PERIODIC_ASCEND", "false");
            self.state = State::AtSurface;
            self.surface_time = self.now;
        }
        if self.state == State::AtSurface {
            let at = self.now - self.surface_time;
            post_int(core, &svar, at);
            if at >= self.max_time_at_surface {
                self.mark_time = self.now;
                self.state = State::Waiting;
                core.post(
                    "PSF_AT_SURFACE_TIMEOUT",
                    format!("Timestamp={:.2}", self.now),
                );
                return None;
            }
        } else {
            core.post(&svar, 0.0);
        }
        let desired = if self.state == State::Ascending {
            self.ascent_speed()
        } else {
            0.0
        };
        let base = if desired == 0.0 { 0.0 } else { 0.5 };
        let spd = speed_peak(core, desired, 0.0, base, 0.0)?;
        let dep = zaic_peak(&core.domain, "depth", 0.0, 0.0, 0.0, 0.0, 0.0, 100.0, false)?;
        let mut f = couple(&spd, &dep, 50.0, 50.0).ok()?;
        f.set_pwt(core.pwt);
        Some(f)
    }
}

#[cfg(test)]
mod tests {
    use super::super::test_support::{argmax2, Driver, Nav};
    use super::super::RunState;
    use crate::logic::Value;

    const DOM: &str = "speed:0:4:41 depth:0:199:200";

    #[test]
    fn waits_ascends_surfaces_and_is_marked() {
        let mut d = Driver::new(
            "BHV_PeriodicSurface",
            DOM,
            &[
                ("period", "100"),
                ("zero_speed_depth", "0.5"),
                ("max_time_at_surface", "60"),
                ("ascent_speed", "1"),
            ],
        );
        let at = |z: f64| Nav::at(0.0, 0.0, 0.0, 1.5).depth(z);
        // The first iteration is a mark: no function.
        let o = d.step(0.0, &at(20.0));
        assert!(o.f.is_none());
        assert_eq!(o.last("PENDING_SURFACE"), Some(&Value::Double(100.0)));
        let o = d.step(50.0, &at(20.0));
        assert_eq!(o.last("PENDING_SURFACE"), Some(&Value::Double(50.0)));
        assert_eq!(o.last("TIME_AT_SURFACE"), Some(&Value::Double(0.0)));
        assert_eq!(o.state, RunState::Running);
        // Period over: ascend, linear speed from 1 m/s at 20 m.
        let o = d.step(100.0, &at(20.0));
        assert_eq!(o.last("PERIODIC_ASCEND"), Some(&Value::Str("true".into())));
        let f = o.f.unwrap();
        assert_eq!(argmax2(&f), (10, 0), "1 m/s toward depth 0");
        let o = d.step(110.0, &at(10.25));
        assert_eq!(argmax2(o.f.as_ref().unwrap()).0, 5, "half way: half speed");
        let o = d.step(120.0, &at(0.4));
        assert_eq!(o.last("PERIODIC_ASCEND"), Some(&Value::Str("false".into())));
        assert_eq!(
            argmax2(o.f.as_ref().unwrap()),
            (0, 0),
            "stopped at the surface"
        );
        let o = d.step(125.0, &at(0.4));
        assert_eq!(o.last("TIME_AT_SURFACE"), Some(&Value::Double(5.0)));
        // A GPS mark ends it.
        let o = d.step(126.0, &at(0.4).var("GPS_UPDATE_RECEIVED", "RCVD_1"));
        assert!(o.f.is_none());
        assert_eq!(
            o.last("PENDING_SURFACE"),
            Some(&Value::Double(-25.0)),
            "(int)(v + 0.5)"
        );
        let o = d.step(127.0, &at(0.4));
        assert_eq!(o.last("PENDING_SURFACE"), Some(&Value::Double(99.0)));
        assert_eq!(o.last("TIME_AT_SURFACE"), Some(&Value::Double(0.0)));
    }

    #[test]
    fn surface_timeout_restarts_the_cycle() {
        let mut d = Driver::new(
            "BHV_PeriodicSurface",
            DOM,
            &[
                ("period", "10"),
                ("max_time_at_surface", "5"),
                ("ascent_grade", "fullspeed"),
            ],
        );
        let at = |z: f64| Nav::at(0.0, 0.0, 0.0, 2.0).depth(z);
        d.step(0.0, &at(0.0));
        let o = d.step(10.0, &at(0.0));
        assert_eq!(o.last("PERIODIC_ASCEND"), Some(&Value::Str("false".into())));
        let o = d.step(15.0, &at(0.0));
        assert_eq!(
            o.last("PSF_AT_SURFACE_TIMEOUT"),
            Some(&Value::Str("Timestamp=15.00".into()))
        );
        assert!(o.f.is_none());
        let (mut b, mut core) = super::super::test_support::bhv("BHV_PeriodicSurface", DOM, &[]);
        assert!(!b.set_param(&mut core, "ascent_grade", "steep"));
        assert!(!b.set_param(&mut core, "acomms_mark_variable", "A,5,2"));
        assert!(b.set_param(&mut core, "acomms_mark_variable", "A,5,20"));
        assert!(b.set_param(&mut core, "ascent_speed", "current"));
        assert_eq!(b.dynamic_info_vars(), ["GPS_UPDATE_RECEIVED", "A"]);
    }
}
