//! BHV_Trail: follow a contact at a set range and angle (spec §8.13; MOOS-IvP
//! `BHV_Trail`).
//!
//! A contact behaviour over course and speed. The trail point is the contact's position
//! moved `trail_range` (50 m) along `trail_angle` (180°) — relative to the contact's
//! heading unless `trail_angle_type = absolute`. Relevance is 1, or 0 at or beyond
//! `pwt_outer_dist` when that is set (non-zero). The objective depends on ownship's
//! distance to the trail point:
//! * beyond `nm_radius` (20 m): [`AofCutRangeCpa`] closing on the trail point as it
//!   moves with the contact (patience 0: pure rate of closure), Reflector with
//!   `uniform_piece=discrete@course:3,speed:2`;
//! * between `radius` (5 m) and `nm_radius`: a course ZAIC_PEAK toward a point
//!   `nm_radius` ahead of the trail point along the contact's heading (peak 30, base
//!   150, summit delta 50) coupled with a speed ZAIC_PEAK at `cnv·(1 − 0.5·ahead/nm_radius)`
//!   (peak 0.1, base 2, delta 50; `ahead` = how far ownship is ahead of the trail point
//!   along the contact's heading);
//! * inside `radius`: the contact's heading and speed.
//!
//! Normalised, weight = relevance × priority. Quirk kept from the reference: inside
//! `nm_radius` the speed summit is 0 unless `extrapolate` is on (its default). With
//! `extrapolate`, a contact whose report is older than the end of the decay window
//! (default 30 s) gets no function.
//!
//! Posts: `TRAIL_RELEVANCE` and `TRAIL_CTR` (repeatable), `PURSUIT` (1/0), `REGION`,
//! `TRAIL_HEADING`, `TRAIL_SPEED` (0.1 steps), `TRAIL_DISTANCE` and `TRAIL_RANGE` (whole
//! metres), the trail point as `VIEW_POINT` (label `<us>_trailpoint`). As a template with
//! `no_alert_request = false` it asks for alerts at `pwt_outer_dist` (CPA range 5 m more).

use super::contact_base::{post_int, ContactBase};
use super::cut_range::AofCutRangeCpa;
use super::reflect::{build_info, reflect};
use super::{parse_bool, parse_num, Behavior, BehaviorCore, BhvCtx, BhvPost, RunState};
use crate::build::{couple, ZaicPeak};
use crate::geometry::angle::{
    angle180, angle360, heading_to_radians, project_point, radians_to_heading,
};
use crate::geometry::{snap_to_step, XYPoint};
use crate::ivp::IvpFunction;
use crate::logic::Value;

const BUILD_DEFAULTS: [&str; 2] = [
    "uniform_piece=discrete@course:3,speed:2",
    "uniform_grid =discrete@course:9,speed:6",
];

/// The smallest trail range `mod_trail_range*` may leave.
const MIN_TRAIL_RANGE: f64 = 10.0;

/// Which objective the last run built.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum TrailRegion {
    /// Beyond `nm_radius`: closing on the trail point.
    Outside,
    /// Between `radius` and `nm_radius`: steering ahead of the trail point.
    Near,
    /// Inside `radius`: matching the contact.
    Inside,
}

/// BHV_Trail.
#[derive(Debug, Clone)]
pub struct Trail {
    /// The contact state.
    pub base: ContactBase,
    trail_range: f64,
    trail_angle: f64,
    angle_relative: bool,
    radius: f64,
    nm_radius: f64,
    pwt_outer_dist: f64,
    no_alert_request: bool,
    post_trail_dist_on_idle: bool,
    trail_pt: (f64, f64),
    region: Option<TrailRegion>,
    speed_summit: f64,
}

impl Default for Trail {
    fn default() -> Self {
        Self::new()
    }
}

/// A one-component ZAIC_PEAK over `var` (components combined by max).
fn peak(
    core: &BehaviorCore,
    var: &str,
    p: (f64, f64, f64, f64, f64, f64),
    wrap: bool,
) -> Option<IvpFunction> {
    let mut z = ZaicPeak::new(&core.domain, var).ok()?;
    z.set_params(p.0, p.1, p.2, p.3, p.4, p.5, 0).ok()?;
    z.set_value_wrap(wrap);
    z.extract(true).ok()
}

impl Trail {
    /// Defaults of §8.13.
    pub fn new() -> Self {
        Trail {
            base: ContactBase::new(60.0),
            trail_range: 50.0,
            trail_angle: 180.0,
            angle_relative: true,
            radius: 5.0,
            nm_radius: 20.0,
            pwt_outer_dist: 0.0,
            no_alert_request: true,
            post_trail_dist_on_idle: true,
            trail_pt: (0.0, 0.0),
            region: None,
            speed_summit: 0.0,
        }
    }

    /// The trail point of the last update.
    pub fn trail_point(&self) -> (f64, f64) {
        self.trail_pt
    }

    /// The objective the last run built.
    pub fn region(&self) -> Option<TrailRegion> {
        self.region
    }

    /// The speed the last near/inside objective peaked at.
    pub fn speed_summit(&self) -> f64 {
        self.speed_summit
    }

    fn calc_trail_point(&mut self) {
        let cn = &self.base.cn;
        self.trail_pt = if self.angle_relative {
            let a = heading_to_radians(angle360(cn.h + self.trail_angle));
            (
                cn.x + self.trail_range * a.cos(),
                cn.y + self.trail_range * a.sin(),
            )
        } else {
            project_point(self.trail_angle, self.trail_range, cn.x, cn.y)
        };
    }

    fn trail_distance(&self, core: &mut BehaviorCore) -> f64 {
        let os = self.base.os;
        let d = (os.x - self.trail_pt.0).hypot(os.y - self.trail_pt.1);
        post_int(core, "TRAIL_DISTANCE", d);
        d
    }

    fn relevance(&self, core: &mut BehaviorCore) -> f64 {
        if self.pwt_outer_dist == 0.0 {
            return 1.0;
        }
        post_int(core, "TRAIL_RANGE", self.base.range);
        if self.base.range < self.pwt_outer_dist {
            1.0
        } else {
            0.0
        }
    }

    fn post_trail_point(&self, core: &mut BehaviorCore, now: f64) {
        let mut p = XYPoint::new(self.trail_pt.0, self.trail_pt.1);
        p.obj.label = format!("{}_trailpoint", core.us);
        p.obj.active = Some(true);
        p.obj.vertex_size = Some(8.0);
        p.obj.vertex_color = Some("gray50".into());
        p.obj.time = Some(now);
        core.post("VIEW_POINT", p.spec());
    }

    fn speed_peak(&mut self, core: &BehaviorCore, modv: f64) -> Option<IvpFunction> {
        let modv = if modv < 0.0 || !self.base.extrapolate {
            0.0
        } else {
            modv
        };
        self.speed_summit = modv;
        peak(core, "speed", (modv, 0.1, 2.0, 50.0, 0.0, 100.0), false)
    }
}

impl Behavior for Trail {
    fn kind(&self) -> &'static str {
        "BHV_Trail"
    }
    fn sub_domain_vars(&self) -> &'static [&'static str] {
        &["course", "speed"]
    }
    fn info_vars(&self) -> &'static [&'static str] {
        &["NAV_X", "NAV_Y", "NAV_SPEED", "NAV_HEADING"]
    }

    fn set_param(&mut self, _core: &mut BehaviorCore, param: &str, value: &str) -> bool {
        let v = value.trim();
        if let Some(ok) = self.base.set_param(param, v) {
            return ok;
        }
        let nonneg = |slot: &mut f64| match parse_num(v) {
            Some(d) if d >= 0.0 => {
                *slot = d;
                true
            }
            _ => false,
        };
        match param {
            "nm_radius" => nonneg(&mut self.nm_radius),
            "radius" => nonneg(&mut self.radius),
            "pwt_outer_dist" => nonneg(&mut self.pwt_outer_dist),
            "trail_range" => nonneg(&mut self.trail_range),
            "no_alert_request" | "post_trail_dist_on_idle" => match parse_bool(v) {
                Some(b) => {
                    if param == "no_alert_request" {
                        self.no_alert_request = b;
                    } else {
                        self.post_trail_dist_on_idle = b;
                    }
                    true
                }
                None => false,
            },
            "mod_trail_range" => match parse_num(v) {
                Some(m) => {
                    self.trail_range = (self.trail_range + m).max(MIN_TRAIL_RANGE);
                    true
                }
                None => false,
            },
            "mod_trail_range_pct" => match parse_num(v) {
                Some(p) if p > 0.0 => {
                    self.trail_range = (self.trail_range * p / 100.0).max(MIN_TRAIL_RANGE);
                    true
                }
                _ => false,
            },
            "trail_angle" => match parse_num(v) {
                Some(a) => {
                    self.trail_angle = angle180(a);
                    true
                }
                None => false,
            },
            "trail_angle_type" => match v.to_ascii_lowercase().as_str() {
                "absolute" => {
                    self.angle_relative = false;
                    true
                }
                "relative" => {
                    self.angle_relative = true;
                    true
                }
                _ => false,
            },
            _ => false,
        }
    }

    fn on_set_param_complete(&mut self, core: &mut BehaviorCore) {
        self.base.on_set_param_complete(core);
    }

    fn on_helm_start(&mut self, core: &mut BehaviorCore) {
        if self.no_alert_request {
            return;
        }
        let outer = self.pwt_outer_dist;
        if let Some(req) = ContactBase::alert_request(core, &self.base, outer, outer + 5.0) {
            core.start_msgs.push(BhvPost {
                var: "BCM_ALERT_REQUEST".into(),
                value: Value::Str(req),
                key: None,
            });
        }
    }

    fn on_every_state(&mut self, core: &mut BehaviorCore, ctx: &BhvCtx, state: RunState) {
        self.base.update(core, ctx);
        if state == RunState::Running {
            let b = &self.base;
            b.post_contact_flags(core, ctx, &|n| b.macro_value(n));
        }
    }

    fn on_idle_state(&mut self, core: &mut BehaviorCore, _ctx: &BhvCtx) {
        if !self.base.update_ok {
            return;
        }
        self.calc_trail_point();
        if self.post_trail_dist_on_idle {
            self.trail_distance(core);
        }
    }

    fn on_run_to_idle(&mut self, core: &mut BehaviorCore, _ctx: &BhvCtx) {
        core.post("PURSUIT", 0.0);
    }

    fn on_run_state(&mut self, core: &mut BehaviorCore, ctx: &BhvCtx) -> Option<IvpFunction> {
        self.region = None;
        if !self.base.update_ok || self.base.decay_maxed() {
            return None;
        }
        self.calc_trail_point();
        self.post_trail_point(core, ctx.now);
        let relevance = self.relevance(core);
        self.base.relevance = relevance;
        core.post_repeatable("TRAIL_RELEVANCE", relevance);
        core.post_repeatable("TRAIL_CTR", 1.0);
        if relevance <= 0.0 {
            core.post("PURSUIT", 0.0);
            return None;
        }
        core.post("PURSUIT", 1.0);
        let (os, cn) = (self.base.os, self.base.cn.clone());
        let (tx, ty) = self.trail_pt;
        let a = heading_to_radians(cn.h);
        let (head_x, head_y) = (a.cos(), a.sin());
        let distance = self.trail_distance(core);
        let f = if distance > self.nm_radius {
            core.post("REGION", "Outside nm_radius");
            self.region = Some(TrailRegion::Outside);
            let Some(aof) = AofCutRangeCpa::new(
                &core.domain,
                (os.x, os.y),
                (tx, ty, cn.h, cn.v),
                self.base.time_on_leg,
                0.0,
            ) else {
                core.post_wmessage("Error in initializing AOF_CutRangeCPA.");
                return None;
            };
            let create = build_info(core, &BUILD_DEFAULTS);
            match reflect(&aof, &create, |_| {}, false) {
                Ok((f, _)) => f,
                Err(e) => {
                    core.post_wmessage(&e);
                    return None;
                }
            }
        } else if distance > self.radius {
            core.post("REGION", "Inside nm_radius");
            self.region = Some(TrailRegion::Near);
            let ahead = head_x * (os.x - tx) + head_y * (os.y - ty);
            let ppx = head_x * self.nm_radius + tx;
            let ppy = head_y * self.nm_radius + ty;
            let distp = (ppx - os.x).hypot(ppy - os.y);
            let (bx, by) = ((ppx - os.x) / distp, (ppy - os.y) / distp);
            let modh = radians_to_heading(by.atan2(bx));
            post_int(core, "TRAIL_HEADING", modh);
            let hdg = peak(core, "course", (modh, 30.0, 150.0, 50.0, 0.0, 100.0), true)?;
            let modv = cn.v * (1.0 - 0.5 * ahead / self.nm_radius);
            let spd = self.speed_peak(core, modv)?;
            core.post("TRAIL_SPEED", snap_to_step(self.speed_summit, 0.1));
            couple(&hdg, &spd, 50.0, 50.0).ok()?
        } else {
            core.post("REGION", "Inside radius");
            self.region = Some(TrailRegion::Inside);
            let hdg = peak(core, "course", (cn.h, 30.0, 150.0, 50.0, 0.0, 100.0), true)?;
            let spd = self.speed_peak(core, cn.v)?;
            core.post("TRAIL_SPEED", self.speed_summit);
            couple(&hdg, &spd, 50.0, 50.0).ok()?
        };
        let mut f = f;
        f.normalize(0.0, 100.0);
        f.set_pwt(relevance * core.pwt);
        Some(f)
    }

    fn contact_name(&self) -> Option<&str> {
        (!self.base.contact.is_empty()).then_some(self.base.contact.as_str())
    }

    fn can_disable(&self) -> bool {
        self.base.can_disable
    }

    fn post_mortem(&self) -> String {
        self.base.post_mortem()
    }

    fn macro_value(&self, name: &str) -> Option<String> {
        self.base.macro_value(name)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::engine::ContactLedger;
    use crate::ivp::Domain;
    use crate::logic::InfoBuffer;

    fn dom() -> Domain {
        "course:0:359:360 speed:0:4:21".parse().unwrap()
    }

    fn build(lines: &[(&str, &str)]) -> (Trail, BehaviorCore) {
        let mut b = Trail::new();
        let mut c = BehaviorCore::new("BHV_Trail", &dom(), &["course", "speed"]);
        c.name = "trail".into();
        c.us = "abe".into();
        for (p, v) in [("contact", "ben")].iter().chain(lines) {
            if !matches!(c.set_generic(p, v), Ok(true)) {
                assert!(b.set_param(&mut c, p, v), "{p}={v}");
            }
        }
        b.on_set_param_complete(&mut c);
        (b, c)
    }

    fn run(b: &mut Trail, c: &mut BehaviorCore, os: (f64, f64), cn: &str) -> Option<IvpFunction> {
        let mut info = InfoBuffer::new(1.0);
        for (v, x) in [
            ("NAV_X", os.0),
            ("NAV_Y", os.1),
            ("NAV_HEADING", 0.0),
            ("NAV_SPEED", 1.0),
        ] {
            info.set_double(v, x, 1.0);
        }
        let mut led = ContactLedger::new();
        led.process(cn, "abe", 1.0).unwrap();
        let d = dom();
        let ctx = BhvCtx {
            info: &info,
            helm_domain: &d,
            now: 1.0,
            iteration: 1,
            contacts: &led,
        };
        c.posts.clear();
        b.on_every_state(c, &ctx, RunState::Running);
        b.on_run_state(c, &ctx)
    }

    fn argmax(f: &IvpFunction) -> (u32, u32) {
        let mut best = (0, 0, f64::MIN);
        for c in 0..360 {
            for s in 0..21 {
                let v = f.eval(&[c, s]).unwrap();
                if v > best.2 {
                    best = (c, s, v);
                }
            }
        }
        (best.0, best.1)
    }

    const BEN: &str = "NAME=ben,X=0,Y=100,HDG=0,SPD=1.5,TIME=1";

    #[test]
    fn trail_point_relative_and_absolute() {
        let (mut b, mut c) = build(&[]);
        run(&mut b, &mut c, (0.0, 0.0), BEN);
        let (x, y) = b.trail_point();
        assert!(x.abs() < 1e-9 && (y - 50.0).abs() < 1e-9, "50 m astern");
        let (mut b, mut c) = build(&[
            ("trail_angle", "90"),
            ("trail_angle_type", "absolute"),
            ("trail_range", "20"),
        ]);
        run(&mut b, &mut c, (0.0, 0.0), BEN);
        let (x, y) = b.trail_point();
        assert!((x - 20.0).abs() < 1e-9 && (y - 100.0).abs() < 1e-9);
        assert!(b.set_param(&mut c, "mod_trail_range", "-100"));
        assert_eq!(b.trail_range, MIN_TRAIL_RANGE);
    }

    #[test]
    fn regions_and_objectives() {
        // Far (trail point 50 m away): close on it, heading north.
        let (mut b, mut c) = build(&[]);
        let f = run(&mut b, &mut c, (0.0, 0.0), BEN).unwrap();
        assert_eq!(b.region(), Some(TrailRegion::Outside));
        let (crs, spd) = argmax(&f);
        assert!(crs <= 2 || crs >= 358, "{crs}");
        assert_eq!(spd, 20, "full speed to close");
        assert_eq!(f.pwt(), 100.0);
        // Near: 10 m behind the trail point; steer ahead of it, at more than the
        // contact's speed (ownship is behind).
        let f = run(&mut b, &mut c, (0.0, 40.0), BEN).unwrap();
        assert_eq!(b.region(), Some(TrailRegion::Near));
        assert!((b.speed_summit() - 1.5 * 1.25).abs() < 1e-9);
        let (crs, _) = argmax(&f);
        assert!(crs <= 1 || crs >= 359, "{crs}");
        // Inside the radius: match the contact.
        run(&mut b, &mut c, (1.0, 49.0), BEN).unwrap();
        assert_eq!(b.region(), Some(TrailRegion::Inside));
        assert_eq!(b.speed_summit(), 1.5);
        assert!(c
            .posts
            .iter()
            .any(|p| p.var == "REGION" && p.value == Value::Str("Inside radius".into())));
        // Quirk: without extrapolation the near/inside speed summit is 0.
        let (mut b, mut c) = build(&[("extrapolate", "false")]);
        run(&mut b, &mut c, (1.0, 49.0), BEN).unwrap();
        assert_eq!(b.speed_summit(), 0.0);
    }

    #[test]
    fn out_of_relevance_range() {
        let (mut b, mut c) = build(&[("pwt_outer_dist", "80")]);
        assert!(run(&mut b, &mut c, (0.0, 0.0), BEN).is_none());
        assert!(c
            .posts
            .iter()
            .any(|p| p.var == "PURSUIT" && p.value == Value::Double(0.0)));
        assert!(c
            .posts
            .iter()
            .any(|p| p.var == "TRAIL_RANGE" && p.value == Value::Double(100.0)));
    }
}
