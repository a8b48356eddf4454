//! BHV_AvoidObstacleV24: the current obstacle-avoidance behaviour (spec §8.8.3;
//! MOOS-IvP `BHV_AvoidObstacleV24`, `ObShipModelV24`, `AOF_AvoidObstacleV24`).
//!
//! Same spawning, alert, resolution, range and CPA flag protocol as
//! [`super::avoid_obstacle_v21`] (descriptor default `avdobs`; the id via `id` or
//! `obid`). The model's inner polygon is "mid" and its outer one "rim" (corner arcs
//! every 30°); the obstacle itself is the "gut".
//!
//! * Relevance: the range relevance (0 / linear / 1) times cos θ, θ the smaller angle
//!   between the current heading and the two bearing extremes of the gut polygon
//!   (clipped at 0; 0.01 when that makes it 0 while in range; no discount when the
//!   extent wraps through north). The discount also applies when the heading points
//!   inside the extent, as in the reference.
//! * Side lock: once the relevance exceeds 0.6, headings that would put the obstacle
//!   on the other side than the passing side of that moment are locked out; the lock
//!   clears when the relevance falls below 0.1.
//! * Utility of a heading θ (speed not used): 0 when locked out; else the distance `c`
//!   between the gut polygon and the heading ray from ownship: 100 at or beyond the
//!   (flex) max util distance, 0 at or below the (flex) min util distance, linear
//!   between. Reflector with `uniform_piece=discrete@course:3,speed:3` unless
//!   `build_info` is given; normalised; weight = relevance × priority.
//! * Breach: with ownship inside the gut polygon, or whenever the objective cannot be
//!   built (e.g. min/max util distances or `allowable_ttc` never set explicitly),
//!   `BHV_ERROR "Allstop: Obstacle Breached"` halts the helm (a warning with
//!   `allstop_on_breach = false`); a function whose best utility is 0 posts
//!   `BHV_ERROR "Allstop: obstacle unavoidable"`.
//!
//! The platform model is holonomic (the heading ray): the helm builds no turn model, so
//! the reference's dubins turn paths are not built, and each iteration warns `holo
//! plat_model not best` unless `holonomic_ok = true`. The refinery is accepted but not
//! built. Posts `VIEW_POLYGON` gut/mid/rim (gut filled pink while side-locked),
//! `BHV_SETTINGS`, `NOTED_RESOLVED`, `OS_DIST_TO_POLY`; macros `RNG`, `BNG`, `SIDE`,
//! `OID`, `OIDX`, `CPA`, `SLOCK`, `MINU_CPA`, `MAXU_CPA` (not `RBNG`, a reference bug
//! kept).

use super::obstacle_model::{Hints, ObstacleFlags, ObstacleModel, Side};
use super::{parse_bool, Behavior, BehaviorCore, BhvCtx, BhvPost, RunState};
use crate::build::Aof;
use crate::contacts::polygon_ops::ray_poly_cpa;
use crate::geometry::angle::{angle360, angle_diff};
use crate::geometry::fmt_num;
use crate::ivp::{Domain, IvpFunction};
use crate::logic::macros::format_double;
use crate::logic::Value;

/// The V24 objective (see the module doc). The utility depends on the heading only,
/// so each domain heading is evaluated once and remembered for the other speeds.
#[derive(Debug)]
pub struct AofAvoidObstacleV24<'a> {
    domain: &'a Domain,
    model: &'a ObstacleModel,
    lock: Side,
    crs: usize,
    memo: std::cell::RefCell<Vec<f64>>,
}

impl<'a> AofAvoidObstacleV24<'a> {
    /// The objective with side lock `lock` (`Side::None`: no lock).
    pub fn new(domain: &'a Domain, model: &'a ObstacleModel, lock: Side) -> Result<Self, String> {
        let crs = domain.index("course").ok_or("crs_ix is not set")?;
        domain.index("speed").ok_or("spd_ix is not set")?;
        model.explicit()?;
        if model.ownship_in_obstacle() {
            return Err("ownship is inside the obstacle".into());
        }
        let n = domain.dim(crs).points() as usize;
        Ok(AofAvoidObstacleV24 {
            domain,
            model,
            lock,
            crs,
            memo: std::cell::RefCell::new(vec![f64::NAN; n]),
        })
    }

    /// The utility of heading `h`.
    pub fn utility(&self, h: f64) -> f64 {
        let m = self.model;
        if self.lock != Side::None {
            // Which side the obstacle centre would be on when heading `h`.
            let rb = angle360(m.obcent_bng() - h);
            let side = if rb > 0.0 && rb < 180.0 {
                Side::Star
            } else if rb > 180.0 {
                Side::Port
            } else {
                Side::None
            };
            // The lock keeps the obstacle on the side it was on when locking.
            let keep = if self.lock == Side::Port {
                Side::Star
            } else {
                Side::Port
            };
            if side != keep {
                return 0.0;
            }
        }
        let (x, y, _) = m.pose();
        let c = ray_poly_cpa(m.gut(), x, y, h);
        let (lo, hi) = m.flex();
        if c >= hi {
            100.0
        } else if c <= lo {
            0.0
        } else {
            100.0 * (c - lo) / (hi - lo)
        }
    }
}

impl Aof for AofAvoidObstacleV24<'_> {
    fn domain(&self) -> &Domain {
        self.domain
    }
    fn eval_point(&self, vals: &[f64]) -> f64 {
        let h = vals[self.crs];
        let d = self.domain.dim(self.crs);
        let i = ((h - d.low()) / d.delta()).round();
        let mut memo = self.memo.borrow_mut();
        match memo.get_mut(i as usize).filter(|_| i >= 0.0) {
            Some(m) if !m.is_nan() => *m,
            Some(m) => {
                *m = self.utility(h);
                *m
            }
            None => self.utility(h),
        }
    }
}

/// BHV_AvoidObstacleV24.
#[derive(Debug, Clone)]
pub struct AvoidObstacleV24 {
    /// The ownship/obstacle model.
    pub model: ObstacleModel,
    flags: ObstacleFlags,
    hints: Hints,
    obstacle_id: String,
    use_refinery: bool,
    holonomic_ok: bool,
    draw_buff_min: bool,
    draw_buff_max: bool,
    can_disable: bool,
    allstop_on_breach: bool,
    resolved_pending: bool,
    valid: bool,
    relevance: f64,
    lock: Side,
}

impl Default for AvoidObstacleV24 {
    fn default() -> Self {
        Self::new()
    }
}

impl AvoidObstacleV24 {
    /// Defaults of §8.8.3.
    pub fn new() -> Self {
        AvoidObstacleV24 {
            model: ObstacleModel::new(30.0),
            flags: ObstacleFlags::default(),
            hints: Hints::with(&[
                ("gut_edge_color", "white"),
                ("gut_vertex_color", "white"),
                ("gut_fill_transparency", "0.7"),
                ("mid_edge_color", "gray60"),
                ("mid_vertex_color", "dodger_blue"),
                ("mid_fill_transparency", "0.25"),
                ("rim_edge_color", "gray60"),
                ("rim_vertex_color", "dodger_blue"),
                ("rim_fill_transparency", "0.1"),
            ]),
            obstacle_id: String::new(),
            use_refinery: false,
            holonomic_ok: false,
            draw_buff_min: true,
            draw_buff_max: true,
            can_disable: false,
            allstop_on_breach: true,
            resolved_pending: false,
            valid: false,
            relevance: 0.0,
            lock: Side::None,
        }
    }

    /// The side lock (`Side::None` when unlocked; otherwise the side of the lock).
    pub fn side_lock(&self) -> Side {
        self.lock
    }

    /// The relevance at the current pose (range relevance with the heading discount).
    pub fn relevance(&self) -> f64 {
        let r = self.model.range_relevance();
        if r <= 0.0 {
            return 0.0;
        }
        let Some((bmin, bmax, _, _)) = self.model.gut_extent() else {
            return r;
        };
        if bmin > bmax {
            return r;
        }
        let (_, _, h) = self.model.pose();
        let theta = angle_diff(h, bmin).min(angle_diff(h, bmax));
        let v = r * theta.to_radians().cos().max(0.0);
        if v <= 0.0 {
            0.01
        } else {
            v
        }
    }

    fn settings(&self, core: &BehaviorCore) -> String {
        let m = &self.model;
        format!(
            "type=BHV_AvoidObstacleV24,name={},allowable_ttc={:.2},min_util_cpa={:.2},\
             max_util_cpa={:.2},pwt_outer_dist={:.2},pwt_inner_dist={:.2},completed_dist={:.2}",
            core.name,
            m.allowable_ttc,
            m.min_util_cpa,
            m.max_util_cpa,
            m.pwt_outer_dist,
            m.pwt_inner_dist,
            m.completed_dist
        )
    }

    fn macros(&self, name: &str, cpa: f64) -> Option<String> {
        let m = &self.model;
        match name {
            "CPA" => Some(format_double(cpa)),
            "RNG" => Some(format_double(m.range())),
            "BNG" => Some(format_double(m.obcent_bng())),
            "SIDE" => Some(m.side().as_str().to_string()),
            "OID" => Some(self.obstacle_id.clone()),
            "OIDX" => Some(
                self.obstacle_id
                    .rsplit('_')
                    .next()
                    .unwrap_or_default()
                    .to_string(),
            ),
            "SLOCK" => Some(match self.lock {
                Side::None => String::new(),
                s => s.as_str().to_string(),
            }),
            "MINU_CPA" => Some(format_double(m.min_util_cpa)),
            "MAXU_CPA" => Some(format_double(m.max_util_cpa)),
            _ => None,
        }
    }

    fn post_polygons(&self, core: &mut BehaviorCore, active: bool) {
        let mut parts = vec![("gut", self.model.gut().clone())];
        if self.draw_buff_min {
            parts.push(("mid", self.model.buff_min().clone()));
        }
        if self.draw_buff_max {
            parts.push(("rim", self.model.buff_max().clone()));
        }
        for (key, mut p) in parts {
            if p.obj.label.is_empty() {
                p.obj.label = format!("{}_{key}", core.name);
            } else if key != "gut" {
                p.obj.label = format!("{}_{key}", self.model.label());
            }
            let spec = if active {
                self.hints.apply(&mut p, &format!("{key}_"));
                p.obj.fill_color = match (key, self.relevance > 0.0, self.lock) {
                    (_, false, _) => None,
                    ("gut", true, Side::None) => Some("gray60".into()),
                    ("gut", true, _) => Some("pink".into()),
                    (_, true, _) => Some("gray70".into()),
                };
                p.spec_prec(5)
            } else {
                p.spec_inactive()
            };
            core.post_keyed("VIEW_POLYGON", spec, key);
        }
    }

    fn breach(&self, core: &mut BehaviorCore, text: &str) {
        if self.allstop_on_breach {
            core.post_emessage(text);
        } else {
            core.post_wmessage(text);
        }
    }
}

impl Behavior for AvoidObstacleV24 {
    fn kind(&self) -> &'static str {
        "BHV_AvoidObstacleV24"
    }
    fn sub_domain_vars(&self) -> &'static [&'static str] {
        &["course", "speed"]
    }
    fn info_vars(&self) -> &'static [&'static str] {
        &["NAV_X", "NAV_Y", "NAV_HEADING", "OBM_RESOLVED"]
    }

    fn set_param(&mut self, core: &mut BehaviorCore, param: &str, value: &str) -> bool {
        let v = value.trim();
        if let Some(r) = self.model.set_param(param, v) {
            return match r {
                Ok(()) => true,
                Err(e) => {
                    core.post("BHV_CONFIG_WARNING", format!("{}: {e}", core.name));
                    false
                }
            };
        }
        let boolean = |slot: &mut bool| parse_bool(v).map(|b| *slot = b).is_some();
        match param {
            "rng_flag" => self.flags.add_range_flag(v),
            "cpa_flag" => self.flags.add_cpa_flag(v),
            "visual_hints" => self.hints.set(v),
            "use_refinery" => boolean(&mut self.use_refinery),
            "holonomic_ok" => boolean(&mut self.holonomic_ok),
            "draw_buff_min_poly" => boolean(&mut self.draw_buff_min),
            "draw_buff_max_poly" => boolean(&mut self.draw_buff_max),
            "can_disable" => boolean(&mut self.can_disable),
            "allstop_on_breach" => boolean(&mut self.allstop_on_breach),
            "id" | "obid" => {
                if v.is_empty() || v.contains(char::is_whitespace) {
                    return false;
                }
                if !self.obstacle_id.is_empty() && self.obstacle_id != v {
                    return false;
                }
                self.obstacle_id = v.to_string();
                true
            }
            _ => false,
        }
    }

    fn on_set_param_complete(&mut self, core: &mut BehaviorCore) {
        let s = self.settings(core);
        core.post_repeatable("BHV_SETTINGS", s);
    }

    fn on_helm_start(&mut self, core: &mut BehaviorCore) {
        let Some(upd) = core.params.updates.clone() else {
            return;
        };
        if !core.spawnable {
            return;
        }
        let req = format!(
            "name={},update_var={upd},alert_range={}",
            core.name,
            fmt_num(self.model.pwt_outer_dist, 1)
        );
        core.start_msgs.push(BhvPost {
            var: "OBM_ALERT_REQUEST".into(),
            value: Value::Str(req),
            key: None,
        });
    }

    fn on_every_state(&mut self, core: &mut BehaviorCore, ctx: &BhvCtx, _state: RunState) {
        for id in ctx.info.s_deltas("OBM_RESOLVED") {
            core.post_repeatable("NOTED_RESOLVED", id.clone());
            if *id == self.obstacle_id {
                self.resolved_pending = true;
            }
        }
        let nav = |v: &str| ctx.info.double_val(v);
        let (Some(x), Some(y), Some(h)) = (nav("NAV_X"), nav("NAV_Y"), nav("NAV_HEADING")) else {
            core.post_wmessage("Invalid update of ownship position");
            self.valid = false;
            return;
        };
        if !self.holonomic_ok {
            core.post_wmessage("holo plat_model not best");
        }
        self.model.update(x, y, h);
        self.valid = self.model.is_valid();
        if self.model.expand_failed() {
            core.post_wmessage(&format!("Failed Expand: {}", self.model.gut().spec()));
        }
        if !self.valid {
            core.post_wmessage("Invalid update of ownship/obship model");
            return;
        }
        let range = self.model.range();
        let me: &Self = self;
        let mut flags = me.flags.clone();
        flags.handle(core, ctx.info, range, me.model.pwt_outer_dist, &|n, c| {
            me.macros(n, c)
        });
        self.flags = flags;
        core.post("OS_DIST_TO_POLY", range);
        if range > self.model.completed_dist {
            self.resolved_pending = true;
        }
    }

    fn on_idle_state(&mut self, core: &mut BehaviorCore, ctx: &BhvCtx) {
        self.post_polygons(core, false);
        if self.resolved_pending {
            let me: &Self = self;
            let c = me.flags.cpa_reported;
            core.set_complete(ctx.info, &|n| me.macros(n, c));
        }
    }

    fn on_idle_to_run(&mut self, core: &mut BehaviorCore, _ctx: &BhvCtx) {
        let s = self.settings(core);
        core.post_repeatable("BHV_SETTINGS", s);
    }

    fn on_run_state(&mut self, core: &mut BehaviorCore, ctx: &BhvCtx) -> Option<IvpFunction> {
        if self.resolved_pending {
            let me: &Self = self;
            let c = me.flags.cpa_reported;
            core.set_complete(ctx.info, &|n| me.macros(n, c));
            return None;
        }
        if !self.valid || self.model.obstacle_aft() {
            return None;
        }
        let rel = self.relevance();
        if rel > 0.6 && self.lock == Side::None {
            self.lock = match self.model.side() {
                Side::Star => Side::Port,
                Side::Port => Side::Star,
                Side::None => Side::None,
            };
        } else if rel < 0.1 {
            self.lock = Side::None;
        }
        self.relevance = rel;
        if rel <= 0.0 {
            return None;
        }
        if self.model.ownship_in_obstacle() {
            self.breach(core, "Allstop: Obstacle Breached");
            return None;
        }
        let aof = match AofAvoidObstacleV24::new(&core.domain, &self.model, self.lock) {
            Ok(a) => a,
            Err(e) => {
                core.post_wmessage(&format!("Unable to init AOF_AvoidObstacleV24:{e}"));
                self.breach(core, "Allstop: Obstacle Breached");
                return None;
            }
        };
        // The defaults unless the mission gave a layout (`build_info = clear` alone
        // leaves none, which is the defaults again, as in the reference).
        let mut create = super::reflect::build_info(core, &[]);
        if create.is_empty() {
            create =
                "uniform_piece=discrete@course:3,speed:3 # uniform_grid=discrete@course:9,speed:9"
                    .to_string();
        }
        let mut f = match super::reflect::reflect(&aof, &create, |_| {}, false) {
            Ok((f, _)) => f,
            Err(e) => {
                core.post_wmessage(&e);
                self.breach(core, "Allstop: Obstacle Breached");
                return None;
            }
        };
        if f.max_wt() <= 0.0 {
            self.breach(core, "Allstop: obstacle unavoidable");
            return None;
        }
        f.normalize(0.0, 100.0);
        f.set_pwt(rel * core.pwt);
        self.post_polygons(core, true);
        Some(f)
    }

    fn obstacle_id(&self) -> Option<&str> {
        (!self.obstacle_id.is_empty()).then_some(self.obstacle_id.as_str())
    }

    fn can_disable(&self) -> bool {
        self.can_disable
    }

    fn macro_value(&self, name: &str) -> Option<String> {
        self.macros(name, self.flags.cpa_reported)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::engine::ContactLedger;
    use crate::logic::InfoBuffer;

    fn dom() -> Domain {
        "course:0:359:360 speed:0:4:21".parse().unwrap()
    }

    fn build(lines: &[(&str, &str)]) -> (AvoidObstacleV24, BehaviorCore) {
        let mut b = AvoidObstacleV24::new();
        let mut c = BehaviorCore::new("BHV_AvoidObstacleV24", &dom(), &["course", "speed"]);
        c.name = "avdobs_one".into();
        c.us = "abe".into();
        for (p, v) in lines {
            if !matches!(c.set_generic(p, v), Ok(true)) {
                assert!(b.set_param(&mut c, p, v), "{p}={v}");
            }
        }
        b.on_set_param_complete(&mut c);
        (b, c)
    }

    const LINES: [(&str, &str); 9] = [
        ("poly", "pts={50,-100:50,-120:80,-120:80,-100},label=one"),
        ("obid", "one"),
        ("min_util_cpa_dist", "8"),
        ("max_util_cpa_dist", "16"),
        ("allowable_ttc", "20"),
        ("pwt_outer_dist", "40"),
        ("pwt_inner_dist", "10"),
        ("completed_dist", "60"),
        ("holonomic_ok", "true"),
    ];

    fn run(
        b: &mut AvoidObstacleV24,
        c: &mut BehaviorCore,
        os: (f64, f64, f64),
    ) -> Option<IvpFunction> {
        let mut info = InfoBuffer::new(1.0);
        for (v, x) in [
            ("NAV_X", os.0),
            ("NAV_Y", os.1),
            ("NAV_HEADING", os.2),
            ("NAV_SPEED", 2.0),
        ] {
            info.set_double(v, x, 1.0);
        }
        let led = ContactLedger::new();
        let d = dom();
        let ctx = BhvCtx {
            info: &info,
            helm_domain: &d,
            now: 1.0,
            iteration: 1,
            contacts: &led,
        };
        c.posts.clear();
        c.state_ok = true;
        b.on_every_state(c, &ctx, RunState::Running);
        b.on_run_state(c, &ctx)
    }

    #[test]
    fn heading_utility_and_relevance() {
        let (mut b, mut c) = build(&LINES);
        // 25 m west, heading straight at the obstacle (centre slightly south).
        let f = run(&mut b, &mut c, (25.0, -108.0, 90.0)).unwrap();
        assert!(b.relevance() > 0.0 && b.relevance() <= 0.5);
        assert!(f.eval(&[90, 5]).unwrap() < 1e-6, "straight into it");
        assert!(f.eval(&[0, 5]).unwrap() > 99.0);
        assert_eq!(b.side_lock(), Side::None, "relevance ≤ 0.6");
        assert!(c.state_ok);
        // Closer: relevance above 0.6 locks the side.
        let _ = run(&mut b, &mut c, (42.0, -110.5, 80.0));
        assert_ne!(b.side_lock(), Side::None);
        // Inside the obstacle: breach halts the helm.
        let (mut b, mut c) = build(&LINES);
        assert!(run(&mut b, &mut c, (60.0, -110.0, 90.0)).is_none());
        assert!(!c.state_ok);
        assert!(c
            .posts
            .iter()
            .any(|p| p.value == Value::Str("avdobs_one: Allstop: Obstacle Breached".into())));
    }

    #[test]
    fn missing_explicit_settings_are_a_breach_and_holonomic_warns() {
        let lines: Vec<(&str, &str)> = LINES
            .iter()
            .copied()
            .filter(|(p, _)| *p != "max_util_cpa_dist" && *p != "holonomic_ok")
            .collect();
        let (mut b, mut c) = build(&lines);
        assert!(run(&mut b, &mut c, (25.0, -108.0, 90.0)).is_none());
        assert!(!c.state_ok);
        assert!(c
            .posts
            .iter()
            .any(|p| matches!(&p.value, Value::Str(s) if s.contains("holo plat_model"))));
        assert_eq!(b.macros("OIDX", 0.0).as_deref(), Some("one"));
    }
}
