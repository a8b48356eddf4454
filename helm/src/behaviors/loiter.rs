//! BHV_Loiter: circle a convex polygon forever (spec §8.2, MOOS-IvP `BHV_Loiter`).
//!
//! The polygon lives in a [`LoiterEngine`] (travel direction, vertex acquisition); a
//! perpetual, endless [`WaypointEngine`] walks its vertices with the capture and slip
//! radii of BHV_Waypoint. Each run: distance to the polygon (negative inside), the loiter
//! mode (`stable` within ±`acquire_dist`, else `acquiring_`/`recovering_`
//! `external|internal`), re-acquisition of the entry vertex while farther than
//! `acquire_dist`, the engine step, the reports (`LOITER_REPORT`, `LOITER_INDEX`,
//! `LOITER_MODE`, `LOITER_ACQUIRE`, `LOITER_DIST_TO_POLY`, `LOITER_ETA_TO_POLY`,
//! `LOITER_DIST_TO_VERT`, `VIEW_POLYGON`, `VIEW_POINT`) and the objective: a course
//! ZAIC toward the current vertex coupled (patience, 100 − patience) with a speed ZAIC.
//!
//! Also built: `clockwise = best`, `center_assign` (also `xcenter_assign` /
//! `ycenter_assign`), `center_activate`, `mod_poly_rad`, `slingshot` (complete after
//! that many degrees of accumulated bearing change around the centre, posting
//! `LOITER_COMPLETE = true` and the endflags), `spiral_factor`, `ipf_type = zaic_spd`,
//! `post_suffix`, `visual_hints`.

use super::loiter_engine::LoiterEngine;
use super::waypoint::{Step, WaypointEngine};
use super::{parse_bool, parse_num, Behavior, BehaviorCore, BhvCtx};
use crate::build::{couple, ZaicPeak, ZaicSpd};
use crate::geometry::angle::{angle180, rel_ang};
use crate::geometry::format::parse_polygon;
use crate::geometry::point::dist_point_to_point;
use crate::geometry::{XYPoint, XYPolygon};
use crate::ivp::IvpFunction;
use crate::logic::format_double;

/// Value of a report that the reference posts rounded when above 10 (and as C's
/// `(int)` of a non-finite value, `INT_MIN`, when it cannot be rounded).
pub(crate) fn report_value(v: f64) -> f64 {
    if !v.is_finite() {
        return f64::from(i32::MIN);
    }
    if v > 10.0 {
        let r = v.round();
        if r > f64::from(i32::MAX) {
            return f64::from(i32::MIN);
        }
        return r;
    }
    v
}

/// BHV_Loiter.
#[derive(Debug, Clone)]
pub struct Loiter {
    loiter: LoiterEngine,
    engine: WaypointEngine,
    speed: f64,
    speed_alt: f64,
    use_alt_speed: bool,
    acquire_dist: f64,
    patience: f64,
    zaic_spd: bool,
    clockwise: bool,
    dynamic_clockwise: bool,
    center_assign: String,
    center_pending: bool,
    center_activate: bool,
    acquire_mode: bool,
    loiter_mode: String,
    slingshot: Option<f64>,
    sling_accum: f64,
    sling_last: Option<f64>,
    var_suffix: String,
    osx: f64,
    osy: f64,
    osh: f64,
    osv: f64,
    ptx: f64,
    pty: f64,
    dist_to_poly: f64,
    starting: bool,
    hint_nextpt_color: String,
    hint_nextpt_lcolor: String,
    hint_nextpt_vsize: Option<f64>,
    hint_vertex_color: Option<String>,
    hint_edge_color: Option<String>,
    hint_vertex_size: f64,
    hint_edge_size: f64,
    hint_label: String,
}

impl Default for Loiter {
    fn default() -> Self {
        Self::new()
    }
}

impl Loiter {
    /// Defaults of §8.2.
    pub fn new() -> Self {
        let engine = WaypointEngine {
            perpetual: true,
            endless: true,
            ..Default::default()
        };
        Loiter {
            loiter: LoiterEngine::default(),
            engine,
            speed: 0.0,
            speed_alt: -1.0,
            use_alt_speed: false,
            acquire_dist: 10.0,
            patience: 50.0,
            zaic_spd: false,
            clockwise: true,
            dynamic_clockwise: false,
            center_assign: String::new(),
            center_pending: false,
            center_activate: false,
            acquire_mode: true,
            loiter_mode: "idle".into(),
            slingshot: None,
            sling_accum: 0.0,
            sling_last: None,
            var_suffix: String::new(),
            osx: 0.0,
            osy: 0.0,
            osh: 0.0,
            osv: 0.0,
            ptx: 0.0,
            pty: 0.0,
            dist_to_poly: 0.0,
            starting: true,
            hint_nextpt_color: "yellow".into(),
            hint_nextpt_lcolor: "aqua".into(),
            hint_nextpt_vsize: None,
            hint_vertex_color: None,
            hint_edge_color: None,
            hint_vertex_size: 1.0,
            hint_edge_size: 1.0,
            hint_label: String::new(),
        }
    }

    /// The loiter engine (read-only).
    pub fn loiter_engine(&self) -> &LoiterEngine {
        &self.loiter
    }

    /// The waypoint engine walking the polygon (read-only).
    pub fn waypoint_engine(&self) -> &WaypointEngine {
        &self.engine
    }

    /// Current loiter mode (`idle`, `stable`, `acquiring_external`, ...).
    pub fn loiter_mode(&self) -> &str {
        &self.loiter_mode
    }

    /// True while re-acquiring a vertex.
    pub fn acquire_mode(&self) -> bool {
        self.acquire_mode
    }

    fn poly_points(&self) -> Vec<(f64, f64)> {
        self.loiter
            .polygon()
            .vertices()
            .iter()
            .map(|v| (v.x, v.y))
            .collect()
    }

    /// Reloads the waypoint list from the polygon; `keep_index` keeps the position.
    fn sync_points(&mut self, keep_index: bool) {
        let pts = self.poly_points();
        if keep_index && pts.len() == self.engine.points.len() {
            self.engine.points = pts;
        } else {
            self.engine.set_points(pts);
        }
    }

    fn set_index(&mut self, ix: usize) {
        if ix < self.engine.points.len() && ix != self.engine.index {
            self.engine.index = ix;
            self.engine.cpa = -1.0;
        }
    }

    fn acquire(&mut self) {
        if let Some(ix) = self.loiter.acquire_vertex(self.osh, self.osx, self.osy) {
            self.set_index(ix);
        }
    }

    fn cruise_speed(&self) -> f64 {
        if self.use_alt_speed && self.speed_alt >= 0.0 {
            self.speed_alt
        } else {
            self.speed
        }
    }

    fn update_center(&mut self) {
        if !self.center_pending {
            return;
        }
        self.center_pending = false;
        let a = std::mem::take(&mut self.center_assign).to_ascii_lowercase();
        let a = a.trim();
        let target = if a == "present_position" {
            Some((self.osx, self.osy))
        } else if a.contains('=') {
            let (mut x, mut y) = self.loiter.center();
            let mut any = false;
            for part in a.split(',') {
                let Some((k, v)) = part.split_once('=') else {
                    continue;
                };
                match (k.trim(), parse_num(v)) {
                    ("x", Some(n)) => {
                        x = n;
                        any = true;
                    }
                    ("y", Some(n)) => {
                        y = n;
                        any = true;
                    }
                    _ => {}
                }
            }
            any.then_some((x, y))
        } else {
            let parts: Vec<&str> = a.split(',').collect();
            match parts.as_slice() {
                [x, y] => parse_num(x).zip(parse_num(y)),
                _ => None,
            }
        };
        if let Some((x, y)) = target {
            self.loiter.set_center(x, y);
            self.sync_points(true);
        }
    }

    fn update_loiter_mode(&mut self) {
        let d = self.dist_to_poly;
        let m = self.loiter_mode.as_str();
        let next = if d > self.acquire_dist {
            match m {
                "stable" | "recovering_external" => "recovering_external",
                _ => "acquiring_external",
            }
        } else if d < -self.acquire_dist {
            match m {
                "stable" | "recovering_internal" => "recovering_internal",
                _ => "acquiring_internal",
            }
        } else {
            "stable"
        };
        self.loiter_mode = next.to_string();
    }

    fn var(&self, base: &str) -> String {
        format!("{base}{}", self.var_suffix)
    }

    fn post_status(&self, core: &mut BehaviorCore) {
        let e = &self.engine;
        let report = format!(
            "index={},capture_hits={},nonmono_hits={},acquire_mode={}",
            e.index,
            e.capture_hits,
            e.total_hits.saturating_sub(e.capture_hits),
            self.acquire_mode
        );
        core.post(&self.var("LOITER_REPORT"), report);
        core.post(&self.var("LOITER_INDEX"), e.index as f64);
        core.post(&self.var("LOITER_MODE"), self.loiter_mode.clone());
        core.post(
            &self.var("LOITER_ACQUIRE"),
            if self.acquire_mode { 1.0 } else { 0.0 },
        );
        core.post(
            &self.var("LOITER_DIST_TO_POLY"),
            report_value(self.dist_to_poly),
        );
        core.post(
            &self.var("LOITER_ETA_TO_POLY"),
            report_value(self.dist_to_poly / self.osv),
        );
    }

    fn poly_label(&self, core: &BehaviorCore) -> String {
        if self.hint_label.is_empty() {
            format!("{}_{}", core.us, core.name.to_ascii_lowercase())
        } else {
            self.hint_label.clone()
        }
    }

    fn polygon_spec(&self, core: &BehaviorCore, active: bool) -> String {
        let mut p = XYPolygon::new(
            self.loiter.polygon().vertices().to_vec(),
            Default::default(),
        );
        p.obj.label = self.poly_label(core);
        if !active {
            p.obj.active = Some(false);
            return p.spec();
        }
        p.obj.edge_color = self.hint_edge_color.clone();
        p.obj.vertex_color = self.hint_vertex_color.clone();
        p.obj.vertex_size = Some(self.hint_vertex_size);
        p.obj.edge_size = Some(self.hint_edge_size);
        p.spec()
    }

    fn point_spec(&self, core: &BehaviorCore, active: bool) -> String {
        let mut p = XYPoint::new(self.ptx, self.pty);
        p.obj.label = format!("{}_waypoint", core.us);
        if !active {
            p.obj.active = Some(false);
            return p.spec();
        }
        p.obj.label_color = Some(self.hint_nextpt_lcolor.clone());
        p.obj.vertex_color = Some(self.hint_nextpt_color.clone());
        p.obj.vertex_size = self.hint_nextpt_vsize;
        p.spec()
    }

    fn handle_visual_hint(&mut self, hint: &str) {
        let Some((k, v)) = hint.split_once('=') else {
            return;
        };
        let (k, v) = (k.trim().to_ascii_lowercase(), v.trim().to_string());
        match k.as_str() {
            "nextpt_color" => self.hint_nextpt_color = v,
            "nextpt_lcolor" => self.hint_nextpt_lcolor = v,
            "nextpt_vertex_size" => {
                if let Some(n) = parse_num(&v).filter(|n| *n >= 0.0) {
                    self.hint_nextpt_vsize = Some(n);
                }
            }
            "vertex_color" => self.hint_vertex_color = Some(v),
            "edge_color" => self.hint_edge_color = Some(v),
            "edge_size" => {
                if let Some(n) = parse_num(&v).filter(|n| *n >= 0.0) {
                    self.hint_edge_size = n;
                }
            }
            "vertex_size" => {
                if let Some(n) = parse_num(&v).filter(|n| *n >= 0.0) {
                    self.hint_vertex_size = n;
                }
            }
            "label" => self.hint_label = v,
            _ => {}
        }
    }

    /// Accumulates the bearing change around the centre; true once past `slingshot`.
    fn slingshot_done(&mut self) -> bool {
        let Some(limit) = self.slingshot else {
            return false;
        };
        let (cx, cy) = self.loiter.center();
        let b = rel_ang(cx, cy, self.osx, self.osy);
        if let Some(last) = self.sling_last {
            self.sling_accum += angle180(b - last).abs();
        }
        self.sling_last = Some(b);
        self.sling_accum >= limit
    }

    fn build_of(&self, core: &BehaviorCore) -> Option<IvpFunction> {
        let max = core
            .domain
            .get("speed")
            .map(|d| d.high())
            .unwrap_or(f64::MAX);
        let speed = self.cruise_speed().min(max);
        let spd = if self.zaic_spd {
            let mut z = ZaicSpd::new(&core.domain, "speed").ok()?;
            z.set_params(speed, 0.1, speed + 0.4, 85.0, 20.0, 0.0, 0.0, 100.0)
                .ok()?;
            z.extract().ok()?
        } else {
            let mut z = ZaicPeak::new(&core.domain, "speed").ok()?;
            z.set_params(speed, 0.0, 0.3, 0.0, 0.0, 100.0, 0).ok()?;
            z.extract(true).ok()?
        };
        let bearing = rel_ang(self.osx, self.osy, self.ptx, self.pty);
        let mut cz = ZaicPeak::new(&core.domain, "course").ok()?;
        cz.set_value_wrap(true);
        cz.set_params(bearing, 0.0, 180.0, 0.0, 0.0, 100.0, 0)
            .ok()?;
        let crs = cz.extract(true).ok()?;
        let mut f = couple(&crs, &spd, self.patience, 100.0 - self.patience).ok()?;
        f.set_pwt(core.pwt);
        Some(f)
    }

    fn settings(&self, core: &BehaviorCore) -> String {
        let (cx, cy) = self.loiter.center();
        format!(
            "type=BHV_Loiter,name={},x={cx:.2},y={cy:.2},clockwise={},dynamic_clockwise={},\
             center_activate={},desired_speed={:.1},polygon=\"{}\"",
            core.name,
            self.clockwise,
            self.dynamic_clockwise,
            self.center_activate,
            self.speed,
            self.loiter.polygon().spec()
        )
    }
}

impl Behavior for Loiter {
    fn kind(&self) -> &'static str {
        "BHV_Loiter"
    }
    fn sub_domain_vars(&self) -> &'static [&'static str] {
        &["course", "speed"]
    }
    fn info_vars(&self) -> &'static [&'static str] {
        &["NAV_X", "NAV_Y", "NAV_HEADING", "NAV_SPEED"]
    }

    fn set_param(&mut self, core: &mut BehaviorCore, param: &str, value: &str) -> bool {
        let _ = core;
        let v = value.trim();
        let n = parse_num(v);
        match param {
            "polygon" | "points" => {
                let Ok(mut poly) = parse_polygon(v) else {
                    return false;
                };
                if !poly.is_convex() {
                    return false;
                }
                poly.apply_snap(0.1);
                self.loiter.set_poly(poly);
                self.loiter.set_clockwise(self.clockwise);
                self.sync_points(false);
                self.acquire_mode = true;
                self.sling_accum = 0.0;
                self.sling_last = None;
            }
            "center_assign" => {
                self.center_assign = v.to_string();
                self.center_pending = true;
                self.update_center();
            }
            "xcenter_assign" | "ycenter_assign" => {
                if n.is_none() {
                    return false;
                }
                let k = if param == "xcenter_assign" { "x" } else { "y" };
                self.center_assign.push_str(&format!(",{k}={v}"));
                self.center_pending = true;
            }
            "center_activate" => match v.to_ascii_lowercase().as_str() {
                "true" => self.center_activate = true,
                "false" => self.center_activate = false,
                _ => return false,
            },
            "clockwise" => {
                if v.eq_ignore_ascii_case("best") {
                    self.dynamic_clockwise = true;
                    return true;
                }
                let Some(b) = parse_bool(v) else {
                    return false;
                };
                self.clockwise = b;
                self.dynamic_clockwise = false;
                self.loiter.set_clockwise(b);
                self.sync_points(false);
            }
            "speed" => match n {
                Some(s) if s >= 0.0 => self.speed = s,
                _ => return false,
            },
            "speed_alt" => match n {
                Some(s) => self.speed_alt = s,
                None => return false,
            },
            "use_alt_speed" | "use_speed_alt" => match parse_bool(v) {
                Some(b) => self.use_alt_speed = b,
                None => return false,
            },
            "radius" | "capture_radius" => match n {
                Some(r) if r >= 0.0 => self.engine.capture_radius = r,
                _ => return false,
            },
            "nm_radius" | "slip_radius" => match n {
                Some(r) if r >= 0.0 => self.engine.slip_radius = r,
                _ => return false,
            },
            "acquire_dist" | "acquire_distance" => match n {
                Some(d) if d >= 0.0 => self.acquire_dist = d,
                _ => return false,
            },
            "patience" => match n {
                Some(p) if (1.0..=99.0).contains(&p) => self.patience = p,
                _ => return false,
            },
            "ipf_type" | "ipf-type" => match v.to_ascii_lowercase().as_str() {
                "zaic" => self.zaic_spd = false,
                "zaic_spd" => self.zaic_spd = true,
                _ => return false,
            },
            "mod_poly_rad" => match n {
                Some(d) => {
                    self.loiter.modify_radius(d);
                    self.sync_points(true);
                }
                None => return false,
            },
            "slingshot" => match n {
                Some(d) if d > 0.0 => {
                    self.slingshot = Some(d);
                    self.sling_accum = 0.0;
                    self.sling_last = None;
                }
                _ => return false,
            },
            "spiral_factor" => match n {
                Some(s) => self.loiter.set_spiral_factor(s),
                None => return false,
            },
            "post_suffix" => {
                if v.is_empty() || v.contains(char::is_whitespace) {
                    return false;
                }
                self.var_suffix = format!("_{}", v.to_ascii_uppercase());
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

    fn on_idle_state(&mut self, core: &mut BehaviorCore, _ctx: &BhvCtx) {
        let p = self.point_spec(core, false);
        core.post("VIEW_POINT", p);
        let poly = self.polygon_spec(core, false);
        core.post("VIEW_POLYGON", poly);
        self.loiter_mode = "idle".into();
        self.post_status(core);
        self.starting = true;
        if self.center_activate {
            self.center_pending = true;
            self.center_assign = "present_position".into();
        }
    }

    fn on_complete_state(&mut self, core: &mut BehaviorCore, _ctx: &BhvCtx) {
        let p = self.point_spec(core, false);
        core.post("VIEW_POINT", p);
        let poly = self.polygon_spec(core, false);
        core.post("VIEW_POLYGON", poly);
    }

    fn on_run_state(&mut self, core: &mut BehaviorCore, ctx: &BhvCtx) -> Option<IvpFunction> {
        if self.loiter.polygon().is_empty() {
            core.post_wmessage("Empty/NULL Loiter Specification.");
            return None;
        }
        let info = ctx.info;
        let (x, y, h, v) = (
            info.double_val("NAV_X"),
            info.double_val("NAV_Y"),
            info.double_val("NAV_HEADING"),
            info.double_val("NAV_SPEED"),
        );
        if x.is_none() || y.is_none() {
            core.post_emessage("No ownship X/Y info in info_buffer.");
        }
        if h.is_none() {
            core.post_emessage("No ownship HEADING info in info_buffer.");
        }
        if v.is_none() {
            core.post_emessage("No ownship SPEED info in info_buffer.");
        }
        let (Some(x), Some(y), Some(h), Some(v)) = (x, y, h, v) else {
            let p = self.point_spec(core, false);
            core.post("VIEW_POINT", p);
            return None;
        };
        (self.osx, self.osy, self.osh, self.osv) = (x, y, h, v);
        self.engine.perpetual = true;
        if self.starting {
            self.starting = false;
            self.acquire();
            if self.dynamic_clockwise {
                self.loiter.reset_clockwise_best(h, x, y);
                self.clockwise = self.loiter.clockwise();
                self.sync_points(false);
            }
            core.post_repeatable("BHV_SETTINGS", self.settings(core));
        }
        let poly = self.loiter.polygon();
        let d = poly.dist_to_poly(x, y).unwrap_or(0.0);
        self.dist_to_poly = if poly.contains(x, y) { -d } else { d };
        self.update_loiter_mode();
        self.update_center();
        self.acquire_mode = self.dist_to_poly > self.acquire_dist;
        if self.acquire_mode {
            self.acquire();
        }
        let step = self.engine.step(x, y);
        if matches!(step, Step::Advanced | Step::Cycled) {
            self.acquire_mode = false;
        }
        if let Some((px, py)) = self.engine.point() {
            (self.ptx, self.pty) = (px, py);
        }
        if self.slingshot_done() {
            core.post("LOITER_COMPLETE", "true");
            core.set_complete(ctx.info, &|n| self.macro_value(n));
            self.sling_accum = 0.0;
            self.sling_last = None;
            return None;
        }
        core.post(
            &self.var("LOITER_DIST_TO_VERT"),
            dist_point_to_point(x, y, self.ptx, self.pty),
        );
        let f = self.build_of(core);
        let poly = self.polygon_spec(core, true);
        core.post("VIEW_POLYGON", poly);
        let p = self.point_spec(core, true);
        core.post("VIEW_POINT", p);
        self.post_status(core);
        f
    }

    fn macro_value(&self, name: &str) -> Option<String> {
        let (cx, cy) = self.loiter.center();
        Some(match name {
            "SPEED" => format_double(self.speed),
            "NI" | "IX" => self.engine.index.to_string(),
            "NX" => format_double(self.ptx),
            "NY" => format_double(self.pty),
            "CX" => format_double(cx),
            "CY" => format_double(cy),
            "MODE" => self.loiter_mode.clone(),
            _ => return None,
        })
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

    fn build(lines: &[(&str, &str)]) -> (Box<dyn Behavior>, BehaviorCore) {
        let mut l: Vec<(&str, &str)> = vec![("name", "loiter")];
        l.extend_from_slice(lines);
        super::super::build_behavior("BHV_Loiter", &dom(), "charlie", l).unwrap()
    }

    fn info(x: f64, y: f64, h: f64, v: f64) -> InfoBuffer {
        let mut i = InfoBuffer::new(0.0);
        i.set_double("NAV_X", x, 0.0);
        i.set_double("NAV_Y", y, 0.0);
        i.set_double("NAV_HEADING", h, 0.0);
        i.set_double("NAV_SPEED", v, 0.0);
        i
    }

    fn run(b: &mut dyn Behavior, core: &mut BehaviorCore, i: &InfoBuffer) -> Option<IvpFunction> {
        let c = crate::engine::ContactLedger::default();
        let d = dom();
        let ctx = BhvCtx {
            info: i,
            helm_domain: &d,
            now: 0.0,
            iteration: 1,
            contacts: &c,
        };
        b.on_run_state(core, &ctx)
    }

    fn last(core: &BehaviorCore, var: &str) -> Option<Value> {
        core.posts
            .iter()
            .rev()
            .find(|p| p.var == var)
            .map(|p| p.value.clone())
    }

    const CHARLIE: &str = "format=radial, x=0, y=-75, radius=40, pts=6, snap=1";

    #[test]
    fn charlie_polygon_counter_clockwise_and_entry_vertex() {
        let (mut b, mut core) = build(&[
            ("speed", "1.3"),
            ("clockwise", "false"),
            ("radius", "4.0"),
            ("nm_radius", "25.0"),
            ("polygon", CHARLIE),
            ("visual_hints", "label=LOITER_POLYGON, edge_color=white"),
        ]);
        let f = run(b.as_mut(), &mut core, &info(0.0, -10.0, 0.0, 0.0));
        assert!(f.is_some());
        // As the reference run (s3_charlie): first vertex (-20,-40), 30 m off, acquiring.
        assert_eq!(
            last(&core, "VIEW_POINT"),
            Some(Value::Str(
                "x=-20,y=-40,label=charlie_waypoint,label_color=aqua,vertex_color=yellow".into()
            ))
        );
        assert_eq!(
            last(&core, "LOITER_DIST_TO_POLY"),
            Some(Value::Double(30.0))
        );
        assert_eq!(
            last(&core, "LOITER_MODE"),
            Some(Value::Str("acquiring_external".into()))
        );
        assert_eq!(
            last(&core, "LOITER_ETA_TO_POLY"),
            Some(Value::Double(f64::from(i32::MIN)))
        );
        let Some(Value::Str(poly)) = last(&core, "VIEW_POLYGON") else {
            panic!("no polygon");
        };
        assert!(
            poly.starts_with(
                "pts={-20,-40:-40,-75:-20,-110:20,-110:40,-75:20,-40},label=LOITER_POLYGON"
            ),
            "{poly}"
        );
    }

    #[test]
    fn non_convex_polygon_is_rejected() {
        let mut l = Loiter::new();
        let d = dom();
        let mut core = BehaviorCore::new("BHV_Loiter", &d, &["course", "speed"]);
        assert!(!l.set_param(&mut core, "polygon", "0,0:10,0:5,2:10,10:0,10"));
        assert!(l.set_param(&mut core, "polygon", "0,0:10,0:10,10:0,10"));
        assert!(!l.set_param(&mut core, "patience", "0"));
        assert!(!l.set_param(&mut core, "clockwise", "maybe"));
        assert!(l.set_param(&mut core, "clockwise", "best"));
    }

    #[test]
    fn capture_advances_and_cycles_forever() {
        let (mut b, mut core) = build(&[
            ("speed", "1"),
            ("polygon", "0,0:0,100:100,100:100,0"),
            ("radius", "3"),
            ("nm_radius", "0"),
        ]);
        // Start on the boundary near (0,0), heading north.
        let mut hits = 0;
        let mut idx = Vec::new();
        for k in 0..12 {
            let i = info(0.0, 1.0, 0.0, 1.0);
            let _ = run(b.as_mut(), &mut core, &i);
            let Some(Value::Double(ix)) = last(&core, "LOITER_INDEX") else {
                panic!("no index");
            };
            idx.push(ix);
            // Jump onto the current vertex to capture it.
            let Some(Value::Str(p)) = last(&core, "VIEW_POINT") else {
                panic!("no point")
            };
            let xy: Vec<f64> = p
                .split(',')
                .take(2)
                .map(|s| s[2..].parse().unwrap())
                .collect();
            let i = info(xy[0], xy[1], 0.0, 1.0);
            let _ = run(b.as_mut(), &mut core, &i);
            hits += 1;
            let _ = k;
        }
        assert!(hits > 0);
        let Some(Value::Str(r)) = last(&core, "LOITER_REPORT") else {
            panic!()
        };
        assert!(r.contains("nonmono_hits=0"), "{r}");
        // Vertex 0 is captured at once from (0,1); the others in turn, cycle after cycle.
        assert_eq!(idx.len(), 12);
        for (k, ix) in idx.iter().enumerate() {
            assert_eq!(*ix, (k % 3 + 1) as f64, "{idx:?}");
        }
        assert!(!core.completed);
    }

    #[test]
    fn slingshot_completes_after_turning() {
        let (mut b, mut core) = build(&[
            ("speed", "1"),
            ("polygon", "format=radial, x=0, y=0, radius=20, pts=8"),
            ("slingshot", "180"),
            ("endflag", "DONE=1"),
        ]);
        let mut done_at = None;
        for k in 0..40 {
            let a = (k as f64 * 10.0).to_radians();
            let i = info(20.0 * a.sin(), 20.0 * a.cos(), 90.0, 1.0);
            core.posts.clear();
            let f = run(b.as_mut(), &mut core, &i);
            if core.completed {
                assert!(f.is_none());
                assert_eq!(
                    last(&core, "LOITER_COMPLETE"),
                    Some(Value::Str("true".into()))
                );
                assert_eq!(last(&core, "DONE"), Some(Value::Double(1.0)));
                done_at = Some(k);
                break;
            }
        }
        assert_eq!(done_at, Some(18));
    }

    #[test]
    fn center_activate_moves_polygon_on_next_activation() {
        let (mut b, mut core) = build(&[
            ("speed", "1"),
            ("polygon", "format=radial, x=0, y=0, radius=20, pts=8"),
            ("center_activate", "true"),
        ]);
        let c = crate::engine::ContactLedger::default();
        let d = dom();
        let i = info(500.0, 500.0, 0.0, 1.0);
        let ctx = BhvCtx {
            info: &i,
            helm_domain: &d,
            now: 0.0,
            iteration: 1,
            contacts: &c,
        };
        b.on_idle_state(&mut core, &ctx);
        // The centre moves during this run (after the distance was measured) ...
        let _ = b.on_run_state(&mut core, &ctx);
        let _ = b.on_run_state(&mut core, &ctx);
        let Some(Value::Double(dist)) = last(&core, "LOITER_DIST_TO_POLY") else {
            panic!()
        };
        // ... so the vehicle is now at the polygon's centre: inside, ~18.5 m from an edge.
        assert!(dist < -18.0 && dist > -20.0, "{dist}");
        assert_eq!(
            last(&core, "LOITER_MODE"),
            Some(Value::Str("acquiring_internal".into()))
        );
    }

    #[test]
    fn report_value_rounds_above_ten() {
        assert_eq!(report_value(29.6), 30.0);
        assert_eq!(report_value(9.6), 9.6);
        assert_eq!(report_value(-3.4), -3.4);
        assert_eq!(report_value(f64::INFINITY), f64::from(i32::MIN));
        assert_eq!(report_value(f64::NAN), f64::from(i32::MIN));
    }
}
