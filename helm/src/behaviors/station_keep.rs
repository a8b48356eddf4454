//! BHV_StationKeep: hold position near a station point (spec §8.3, quirk §14.21,
//! MOOS-IvP `BHV_StationKeep`).
//!
//! Desired speed: 0 inside `inner_radius` (or while hibernating), rising linearly to
//! `outer_speed` at `outer_radius`, `extra_speed` beyond it; the course peaks at the
//! bearing to the station (at the current heading while the centre is still being
//! re-set during `swing_time`). The station is `station_pt`, or with
//! `center_activate` the position where the behaviour becomes active, re-taken every
//! iteration for `swing_time` seconds after activation.
//!
//! Hibernation ("PSKEEP", `hibernation_radius`): idle (speed 0) until the vehicle drifts
//! beyond the radius, then seek the station until inside `inner_radius`, or until a
//! 10-s distance history shows the approach has stalled while within the radius.
//!
//! Quirk §14.21, reproduced (see `helm/QUIRKS.md`): every iteration on which the
//! station is (re)set outputs speed 0 and forces the state to `hibernating`, even with
//! hibernation disabled; the distance is then not re-measured (`DIST_TO_STATION` keeps
//! its previous value, −1 before the first measurement), and with hibernation off the
//! next measured iteration moves to `seeking_station` — close to the station the state
//! then alternates every iteration, as the reference's `PSKEEP_MODE` does.

use super::{parse_num, Behavior, BehaviorCore, BhvCtx};
use crate::build::couple;
use crate::geometry::angle::rel_ang;
use crate::geometry::fmt_num;
use crate::ivp::IvpFunction;
use std::collections::VecDeque;

/// The hibernation state machine's states.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum PskeepState {
    /// Hibernation off (no `hibernation_radius`).
    Disabled,
    /// Not acting (speed 0).
    Hibernating,
    /// Heading for the station.
    SeekingStation,
}

impl PskeepState {
    /// Upper-case name, as posted in `PSKEEP_MODE`.
    pub fn as_str(self) -> &'static str {
        match self {
            PskeepState::Disabled => "DISABLED",
            PskeepState::Hibernating => "HIBERNATING",
            PskeepState::SeekingStation => "SEEKING_STATION",
        }
    }
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Transit {
    Disabled,
    Hibernating,
    PendingProgressStart,
    NotedProgressStart,
    NotedProgressEnd,
}

/// BHV_StationKeep.
#[derive(Debug, Clone)]
pub struct StationKeep {
    station: Option<(f64, f64)>,
    static_station: Option<(f64, f64)>,
    center_activate: bool,
    center_pending: bool,
    inner_radius: f64,
    outer_radius: f64,
    outer_speed: f64,
    extra_speed: f64,
    swing_time: f64,
    pskeep_radius: f64,
    pskeep_var: String,
    state: PskeepState,
    transit: Transit,
    dist: f64,
    mark_time: Option<f64>,
    history: VecDeque<(f64, f64)>,
    hint_vertex_color: String,
    hint_edge_color: String,
    hint_label_color: String,
    hint_vertex_size: f64,
    hint_edge_size: f64,
    last_speed: f64,
}

impl Default for StationKeep {
    fn default() -> Self {
        Self::new()
    }
}

impl StationKeep {
    /// Defaults of §8.3.
    pub fn new() -> Self {
        StationKeep {
            station: None,
            static_station: None,
            center_activate: false,
            center_pending: false,
            inner_radius: 4.0,
            outer_radius: 15.0,
            outer_speed: 1.2,
            extra_speed: 2.5,
            swing_time: 0.0,
            pskeep_radius: -1.0,
            pskeep_var: "PSKEEP_MODE".into(),
            state: PskeepState::Disabled,
            transit: Transit::Disabled,
            dist: -1.0,
            mark_time: None,
            history: VecDeque::new(),
            hint_vertex_color: "red".into(),
            hint_edge_color: "light_blue".into(),
            hint_label_color: "white".into(),
            hint_vertex_size: 1.0,
            hint_edge_size: 1.0,
            last_speed: 0.0,
        }
    }

    /// The hibernation state.
    pub fn pskeep_state(&self) -> PskeepState {
        self.state
    }

    /// The station, once set.
    pub fn station(&self) -> Option<(f64, f64)> {
        self.station
    }

    /// The desired speed of the last function built.
    pub fn last_speed(&self) -> f64 {
        self.last_speed
    }

    /// Desired speed at distance `d` from the station (not hibernating).
    pub fn speed_at(&self, d: f64) -> f64 {
        if d <= self.inner_radius {
            0.0
        } else if d < self.outer_radius {
            let range = self.outer_radius - self.inner_radius;
            self.outer_speed * (d - self.inner_radius) / range
        } else {
            self.extra_speed
        }
    }

    fn history_clear(&mut self) {
        self.history.clear();
    }

    /// Rate of change of the distance over the history (m/s), `None` if it spans ≤ 5 s.
    fn history_rate(&self) -> Option<f64> {
        let (newest_d, newest_t) = *self.history.front()?;
        let (oldest_d, oldest_t) = *self.history.back()?;
        let dt = newest_t - oldest_t;
        (dt > 5.0).then(|| (newest_d - oldest_d) / dt)
    }

    fn update_hibernation(&mut self) {
        if self.state == PskeepState::Disabled {
            return;
        }
        let d = self.dist;
        let rate = self.history_rate();
        if self.transit == Transit::PendingProgressStart
            && d <= self.pskeep_radius
            && rate.is_some_and(|r| r <= 0.0)
        {
            self.history_clear();
            self.transit = Transit::NotedProgressStart;
        } else if self.transit == Transit::NotedProgressStart && rate.is_some_and(|r| r >= 0.0) {
            self.transit = Transit::NotedProgressEnd;
        }
        match self.state {
            PskeepState::Hibernating => {
                if d > self.pskeep_radius {
                    self.state = PskeepState::SeekingStation;
                    self.history_clear();
                    self.transit = Transit::PendingProgressStart;
                }
            }
            PskeepState::SeekingStation => {
                if d <= self.inner_radius
                    || (self.transit == Transit::NotedProgressEnd && d <= self.pskeep_radius)
                {
                    self.state = PskeepState::Hibernating;
                    self.transit = Transit::Hibernating;
                    self.history_clear();
                }
            }
            PskeepState::Disabled => {}
        }
    }

    fn post_circles(&self, core: &mut BehaviorCore, active: bool) {
        let (x, y) = self.station.unwrap_or((0.0, 0.0));
        let mut base = format!(
            "radial:: x={x:.1},y={y:.1},source={}:{},pts=32",
            core.us, core.name
        );
        if self.hint_edge_size >= 0.0 {
            base.push_str(&format!(",edge_size={}", fmt_num(self.hint_edge_size, 5)));
        }
        if self.hint_vertex_size >= 0.0 {
            base.push_str(&format!(
                ",vertex_size={}",
                fmt_num(self.hint_vertex_size, 5)
            ));
        }
        for (k, v) in [
            ("edge_color", &self.hint_edge_color),
            ("label_color", &self.hint_label_color),
            ("vertex_color", &self.hint_vertex_color),
        ] {
            if !v.is_empty() {
                base.push_str(&format!(",{k}={v}"));
            }
        }
        let circle = |tag: &str, r: f64| {
            let mut s = format!(
                "{base},label={}:station-keep-{tag},radius={:.1}",
                core.us, r
            );
            if !active {
                s.push_str(",active=false");
            }
            s
        };
        let outer = circle("out", self.outer_radius);
        let inner = circle("in", self.inner_radius);
        let hiber = circle("hiber", self.pskeep_radius);
        core.post_keyed("VIEW_POLYGON", outer, "outer");
        if self.inner_radius < self.outer_radius || !active {
            core.post_keyed("VIEW_POLYGON", inner, "inner");
        }
        if self.pskeep_radius > self.outer_radius || !active {
            core.post_keyed("VIEW_POLYGON", hiber, "hiber");
        }
    }

    fn handle_visual_hint(&mut self, hint: &str) {
        let Some((k, v)) = hint.split_once('=') else {
            return;
        };
        let (k, v) = (k.trim().to_ascii_lowercase(), v.trim().to_string());
        match k.as_str() {
            "vertex_color" => self.hint_vertex_color = v,
            "edge_color" => self.hint_edge_color = v,
            "label_color" => self.hint_label_color = v,
            "edge_size" => {
                if let Some(n) = parse_num(&v) {
                    self.hint_edge_size = n;
                }
            }
            "vertex_size" => {
                if let Some(n) = parse_num(&v) {
                    self.hint_vertex_size = n;
                }
            }
            _ => {}
        }
    }

    fn settings(&self, core: &BehaviorCore) -> String {
        let (x, y) = self.static_station.unwrap_or((0.0, 0.0));
        format!(
            "type=BHV_StationKeep,name={},x={x:.2},y={y:.2},inner_radius={:.1},outer_radius={:.1},\
             hibernation_radius={:.1},outer_speed={:.1},center_activate={}",
            core.name,
            self.inner_radius,
            self.outer_radius,
            self.pskeep_radius,
            self.outer_speed,
            self.center_activate
        )
    }
}

fn positive(v: &str) -> Option<f64> {
    parse_num(v).filter(|d| *d > 0.0)
}

impl Behavior for StationKeep {
    fn kind(&self) -> &'static str {
        "BHV_StationKeep"
    }
    fn sub_domain_vars(&self) -> &'static [&'static str] {
        &["course", "speed"]
    }
    fn info_vars(&self) -> &'static [&'static str] {
        &["NAV_X", "NAV_Y", "NAV_HEADING"]
    }

    fn set_param(&mut self, core: &mut BehaviorCore, param: &str, value: &str) -> bool {
        let _ = core;
        let v = value.trim();
        match param.to_ascii_lowercase().as_str() {
            "station_pt" | "point" => {
                let Some((a, b)) = v.split_once(',') else {
                    return false;
                };
                match (parse_num(a), parse_num(b)) {
                    (Some(x), Some(y)) => {
                        self.static_station = Some((x, y));
                        self.center_pending = true;
                    }
                    _ => return false,
                }
            }
            "hibernation_radius" => {
                if v.eq_ignore_ascii_case("off") || v == "-1" {
                    self.state = PskeepState::Disabled;
                    self.pskeep_radius = -1.0;
                    return true;
                }
                let Some(d) = positive(v) else {
                    return false;
                };
                self.pskeep_radius = d;
                if self.state == PskeepState::Disabled {
                    self.state = PskeepState::Hibernating;
                }
            }
            "center_activate" => {
                match v.to_ascii_lowercase().as_str() {
                    "true" => self.center_activate = true,
                    "false" => self.center_activate = false,
                    _ => return false,
                }
                self.center_pending = true;
            }
            "outer_radius" => match positive(v) {
                Some(d) => self.outer_radius = d,
                None => return false,
            },
            "inner_radius" => match positive(v) {
                Some(d) => self.inner_radius = d,
                None => return false,
            },
            "outer_speed" => match positive(v) {
                Some(d) => {
                    self.outer_speed = d;
                    if self.extra_speed < d {
                        self.extra_speed = d;
                    }
                }
                None => return false,
            },
            "extra_speed" | "transit_speed" => match positive(v) {
                Some(d) => self.extra_speed = d,
                None => return false,
            },
            "swing_time" => match parse_num(v) {
                Some(d) => self.swing_time = d.clamp(0.0, 60.0),
                None => return false,
            },
            "pskeep_var" | "pskeep_variable" => {
                if v.is_empty() || v.contains(char::is_whitespace) {
                    return false;
                }
                self.pskeep_var = v.to_string();
            }
            "visual_hints" => {
                for h in v.split(',') {
                    self.handle_visual_hint(h);
                }
            }
            _ => return false,
        }
        true
    }

    fn on_idle_to_run(&mut self, core: &mut BehaviorCore, _ctx: &BhvCtx) {
        let s = self.settings(core);
        core.post_repeatable("BHV_SETTINGS", s);
    }

    fn on_run_to_idle(&mut self, core: &mut BehaviorCore, _ctx: &BhvCtx) {
        self.history_clear();
        self.post_circles(core, false);
        if self.center_activate {
            self.center_pending = true;
        }
        self.mark_time = None;
    }

    fn on_run_state(&mut self, core: &mut BehaviorCore, ctx: &BhvCtx) -> Option<IvpFunction> {
        let now = ctx.now;
        let (x, y) = (ctx.info.double_val("NAV_X"), ctx.info.double_val("NAV_Y"));
        if self.mark_time.is_none() {
            self.mark_time = Some(now);
        }
        let (Some(x), Some(y)) = (x, y) else {
            core.post_emessage("No ownship X/Y info in info_buffer.");
            return None;
        };
        // Station (re)setting.
        let mut changed = false;
        if self.center_pending {
            if self.center_activate {
                self.station = Some((x, y));
                changed = true;
                let mark = self.mark_time.unwrap_or(now);
                if now >= mark + self.swing_time {
                    self.center_pending = false;
                }
            } else if let Some(s) = self.static_station {
                self.station = Some(s);
                self.center_pending = false;
                changed = true;
            }
        }
        if changed {
            // Quirk §14.21: forced even when hibernation is disabled.
            self.state = PskeepState::Hibernating;
            self.transit = Transit::Hibernating;
        } else if let Some((sx, sy)) = self.station {
            self.dist = (x - sx).hypot(y - sy);
            self.history.push_front((self.dist, now));
            while self.history.back().is_some_and(|&(_, t)| now - t > 10.0) {
                self.history.pop_back();
            }
        }
        core.post("DIST_TO_STATION", self.dist);
        let Some((sx, sy)) = self.station else {
            core.post_wmessage("STATION_POINT_NOT_SET");
            self.post_circles(core, false);
            return None;
        };
        if self.inner_radius > self.outer_radius {
            self.outer_radius = self.inner_radius;
        }
        self.update_hibernation();
        let var = self.pskeep_var.clone();
        core.post(&var, self.state.as_str());
        self.post_circles(core, true);
        let summit = if self.center_pending {
            ctx.info.double_val("NAV_HEADING").unwrap_or(0.0)
        } else {
            rel_ang(x, y, sx, sy)
        };
        let speed = if self.state == PskeepState::Hibernating {
            0.0
        } else {
            self.speed_at(self.dist)
        };
        self.last_speed = speed;
        let spd = super::zaic_peak(
            &core.domain,
            "speed",
            speed,
            0.0,
            0.4,
            0.0,
            0.0,
            25.0,
            false,
        )?;
        let crs = super::zaic_peak(
            &core.domain,
            "course",
            summit,
            0.0,
            180.0,
            0.0,
            0.0,
            100.0,
            true,
        )?;
        let mut f = couple(&crs, &spd, 50.0, 50.0).ok()?;
        f.set_pwt(core.pwt);
        Some(f)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::ivp::Domain;
    use crate::logic::{InfoBuffer, Value};

    fn dom() -> Domain {
        "speed:0:4:21 course:0:359:360".parse().unwrap()
    }

    fn build(lines: &[(&str, &str)]) -> (StationKeep, BehaviorCore) {
        let d = dom();
        let mut core = BehaviorCore::new("BHV_StationKeep", &d, &["course", "speed"]);
        core.name = "sk".into();
        core.us = "abe".into();
        let mut s = StationKeep::new();
        for (p, v) in lines {
            assert!(s.set_param(&mut core, p, v), "{p}={v}");
        }
        (s, core)
    }

    fn run(
        s: &mut StationKeep,
        core: &mut BehaviorCore,
        t: f64,
        x: f64,
        y: f64,
    ) -> Option<IvpFunction> {
        let mut i = InfoBuffer::new(t);
        i.set_double("NAV_X", x, t);
        i.set_double("NAV_Y", y, t);
        i.set_double("NAV_HEADING", 45.0, t);
        let c = crate::engine::ContactLedger::default();
        let d = dom();
        let ctx = BhvCtx {
            info: &i,
            helm_domain: &d,
            now: t,
            iteration: 1,
            contacts: &c,
        };
        core.posts.clear();
        s.on_run_state(core, &ctx)
    }

    fn last(core: &BehaviorCore, var: &str) -> Option<Value> {
        core.posts
            .iter()
            .rev()
            .find(|p| p.var == var)
            .map(|p| p.value.clone())
    }

    #[test]
    fn speeds_by_radius() {
        let (s, _) = build(&[
            ("inner_radius", "5"),
            ("outer_radius", "10"),
            ("outer_speed", "1.0"),
            ("extra_speed", "2.0"),
        ]);
        assert_eq!(s.speed_at(3.0), 0.0);
        assert_eq!(s.speed_at(5.0), 0.0);
        assert!((s.speed_at(7.5) - 0.5).abs() < 1e-12);
        assert_eq!(s.speed_at(10.0), 2.0);
        assert_eq!(s.speed_at(50.0), 2.0);
        // extra_speed is raised to outer_speed.
        let (s, _) = build(&[("outer_speed", "3")]);
        assert_eq!(s.speed_at(100.0), 3.0);
    }

    #[test]
    fn station_set_iteration_is_speed_zero_then_seeks() {
        let (mut s, mut core) = build(&[("station_pt", "0,0")]);
        // Quirk §14.21: the setting iteration hibernates (speed 0) though hibernation
        // is off, and the distance is not measured yet.
        assert!(run(&mut s, &mut core, 0.0, 100.0, 0.0).is_some());
        assert_eq!(s.pskeep_state(), PskeepState::Hibernating);
        assert_eq!(s.last_speed(), 0.0);
        assert_eq!(last(&core, "DIST_TO_STATION"), Some(Value::Double(-1.0)));
        assert_eq!(
            last(&core, "PSKEEP_MODE"),
            Some(Value::Str("HIBERNATING".into()))
        );
        // Next iteration: seeking at transit speed.
        assert!(run(&mut s, &mut core, 1.0, 100.0, 0.0).is_some());
        assert_eq!(s.pskeep_state(), PskeepState::SeekingStation);
        assert_eq!(s.last_speed(), 2.5);
        assert_eq!(last(&core, "DIST_TO_STATION"), Some(Value::Double(100.0)));
    }

    #[test]
    fn no_station_warns() {
        let (mut s, mut core) = build(&[]);
        assert!(run(&mut s, &mut core, 0.0, 1.0, 1.0).is_none());
        assert_eq!(
            last(&core, "BHV_WARNING"),
            Some(Value::Str("sk: STATION_POINT_NOT_SET".into()))
        );
    }

    #[test]
    fn center_activate_with_swing_time() {
        let (mut s, mut core) = build(&[("center_activate", "true"), ("swing_time", "2")]);
        // During the swing the station follows the vehicle; course = heading.
        for (k, t) in [0.0, 0.5, 1.0, 1.5].iter().enumerate() {
            let _ = run(&mut s, &mut core, *t, k as f64, 0.0);
            assert_eq!(s.station(), Some((k as f64, 0.0)));
        }
        // At the end of the swing it is taken one last time, then stays.
        let _ = run(&mut s, &mut core, 2.0, 10.0, 0.0);
        assert_eq!(s.station(), Some((10.0, 0.0)));
        let _ = run(&mut s, &mut core, 2.5, 30.0, 0.0);
        assert_eq!(s.station(), Some((10.0, 0.0)));
        assert_eq!(last(&core, "DIST_TO_STATION"), Some(Value::Double(20.0)));
        assert_eq!(s.pskeep_state(), PskeepState::SeekingStation);
        // Going idle re-arms the centring for the next activation.
        let c = crate::engine::ContactLedger::default();
        let d = dom();
        let i = InfoBuffer::new(3.0);
        let ctx = BhvCtx {
            info: &i,
            helm_domain: &d,
            now: 3.0,
            iteration: 1,
            contacts: &c,
        };
        s.on_run_to_idle(&mut core, &ctx);
        assert!(core
            .posts
            .iter()
            .any(|p| matches!(&p.value, Value::Str(v) if v.contains("active=false"))));
        let _ = run(&mut s, &mut core, 10.0, -5.0, -5.0);
        assert_eq!(s.station(), Some((-5.0, -5.0)));
    }

    #[test]
    fn alternates_near_station_without_hibernation() {
        // The reference's PSKEEP_MODE flips each iteration inside the inner radius.
        let (mut s, mut core) = build(&[("station_pt", "0,0")]);
        let _ = run(&mut s, &mut core, 0.0, 1.0, 0.0);
        let mut seen = Vec::new();
        for k in 1..5 {
            let _ = run(&mut s, &mut core, k as f64, 1.0, 0.0);
            seen.push(s.pskeep_state());
            assert_eq!(s.last_speed(), 0.0);
        }
        use PskeepState::*;
        assert_eq!(
            seen,
            [SeekingStation, Hibernating, SeekingStation, Hibernating]
        );
    }

    #[test]
    fn hibernation_wakes_beyond_radius_and_sleeps_inside() {
        let (mut s, mut core) = build(&[
            ("station_pt", "0,0"),
            ("hibernation_radius", "20"),
            ("inner_radius", "4"),
            ("outer_radius", "10"),
        ]);
        let _ = run(&mut s, &mut core, 0.0, 5.0, 0.0);
        let _ = run(&mut s, &mut core, 1.0, 15.0, 0.0);
        // Within the hibernation radius: stays hibernating, speed 0.
        assert_eq!(s.pskeep_state(), PskeepState::Hibernating);
        assert_eq!(s.last_speed(), 0.0);
        // Drifted beyond: seeks at transit speed.
        let _ = run(&mut s, &mut core, 2.0, 25.0, 0.0);
        assert_eq!(s.pskeep_state(), PskeepState::SeekingStation);
        assert_eq!(s.last_speed(), 2.5);
        // Arrived inside the inner radius: back to sleep.
        let _ = run(&mut s, &mut core, 3.0, 3.0, 0.0);
        assert_eq!(s.pskeep_state(), PskeepState::Hibernating);
        let Some(Value::Str(p)) = last(&core, "VIEW_POLYGON") else {
            panic!()
        };
        assert!(p.contains("station-keep-hiber,radius=20.0"), "{p}");
    }

    #[test]
    fn bad_params() {
        let (mut s, mut core) = build(&[]);
        for (p, v) in [
            ("station_pt", "1"),
            ("station_pt", "a,b"),
            ("inner_radius", "0"),
            ("outer_radius", "-1"),
            ("center_activate", "yes"),
            ("hibernation_radius", "x"),
            ("swing_time", "x"),
            ("bogus", "1"),
        ] {
            assert!(!s.set_param(&mut core, p, v), "{p}={v}");
        }
        assert!(s.set_param(&mut core, "swing_time", "100"));
        assert_eq!(s.swing_time, 60.0);
    }
}
