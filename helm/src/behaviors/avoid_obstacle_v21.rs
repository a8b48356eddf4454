//! BHV_AvoidObstacleV21 (also registered as BHV_AvoidObstacle): steer clear of one
//! convex obstacle (spec §8.8.2; MOOS-IvP `BHV_AvoidObstacleV21`, `AOF_AvoidObstacleX`).
//!
//! Not a contact behaviour; course and speed. Usually a template spawned by the
//! obstacle manager: with `updates` it posts `OBM_ALERT_REQUEST =
//! name=<bhv>,update_var=<VAR>,alert_range=<pwt_outer_dist>` at helm start, and the
//! manager's `name=<prefix><key>#poly=<spec>#id=<key>` spawns one instance per
//! obstacle. `OBM_RESOLVED = <id>` (noted back as `NOTED_RESOLVED`) or a range beyond
//! `completed_dist` completes it.
//!
//! Every state: the [`ObstacleModel`] is updated with ownship's pose; range flags and
//! CPA flags post ([`ObstacleFlags`]); `OS_DIST_TO_POLY`. Running: no function when
//! resolved, invalid, the obstacle is abaft the beam, or the relevance (linear, no
//! `pwt_grade`) is 0. The objective ([`AofAvoidObstacleV21`], known range 0..100) for
//! (θ, v), first match wins: θ in the basin-major arc → 20; θ outside the outer
//! buffer's bearing extent → 100; fast enough to reach the obstacle within the allowed
//! time-to-collision and aimed at it → 20; too slow to reach the outer buffer in that
//! time → 100; heading-ray CPA to the obstacle > max util → 100; time to the outer
//! buffer > allowed → 100; CPA ≤ min util → 0; else linear. Reflector with
//! `uniform_piece=discrete@course:3,speed:2` unless `build_info` is given; normalised;
//! weight = relevance × priority. The obstacle and its two buffers post as
//! `VIEW_POLYGON` (keys one/two/three), erased when idle.
//!
//! Differences from the reference, deliberate: the generic macros (`$[OWNSHIP]`, ...)
//! also expand in this behaviour's flags (the reference's override forgets them); the
//! refinery (`use_refinery`) is accepted but not built (it only changes the piece
//! layout); the deprecation notice is one `BHV_WARNING` instead of three configuration
//! warnings.

use super::obstacle_model::{Hints, ObstacleFlags, ObstacleModel};
use super::{parse_bool, Behavior, BehaviorCore, BhvCtx, BhvPost, RunState};
use crate::build::Aof;
use crate::contacts::polygon_ops::ray_poly_cpa;
use crate::geometry::fmt_num;
use crate::ivp::{Domain, IvpFunction};
use crate::logic::macros::format_double;
use crate::logic::Value;

/// The V21 objective (see the module doc). The heading-only parts (the arcs and the
/// ray CPA) are remembered per domain heading, and the distances to the outer buffer
/// are computed once per build.
#[derive(Debug)]
pub struct AofAvoidObstacleV21<'a> {
    domain: &'a Domain,
    model: &'a ObstacleModel,
    crs: usize,
    /// Distance to the outer buffer's edges without its closing edge (rule 4).
    open_dist: f64,
    /// Distance to the outer buffer (rule 6).
    buff_dist: f64,
    /// Per heading: (basin major, plat major, ray CPA); NaN CPA = not yet computed.
    memo: std::cell::RefCell<Vec<(bool, bool, f64)>>,
}

impl<'a> AofAvoidObstacleV21<'a> {
    /// The objective; `Err` with the reference's reason when it cannot initialise.
    pub fn new(domain: &'a Domain, model: &'a ObstacleModel) -> Result<Self, String> {
        let crs = domain.index("course").ok_or("crs_ix is not set")?;
        domain.index("speed").ok_or("spd_ix is not set")?;
        model.explicit()?;
        if !model.gut().is_convex() {
            return Err("m_obstacle is not convex".into());
        }
        if model.ownship_in_obstacle() {
            return Err("m_obstacle contains osx,osy".into());
        }
        let (x, y, _) = model.pose();
        let n = domain.dim(crs).points() as usize;
        Ok(AofAvoidObstacleV21 {
            domain,
            model,
            crs,
            open_dist: crate::contacts::polygon_ops::dist_to_open_edges(model.buff_max(), x, y),
            buff_dist: model.buff_max().dist_to_poly(x, y).unwrap_or(0.0),
            memo: std::cell::RefCell::new(vec![(false, false, f64::NAN); n]),
        })
    }

    fn heading_parts(&self, h: f64) -> (bool, bool, f64) {
        let m = self.model;
        let (x, y, _) = m.pose();
        let compute = || {
            (
                m.in_basin_major(h),
                m.in_plat_major(h),
                ray_poly_cpa(m.gut(), x, y, h),
            )
        };
        let d = self.domain.dim(self.crs);
        let i = ((h - d.low()) / d.delta()).round();
        let mut memo = self.memo.borrow_mut();
        match memo.get_mut(i as usize).filter(|_| i >= 0.0) {
            Some(e) if !e.2.is_nan() => *e,
            Some(e) => {
                *e = compute();
                *e
            }
            None => compute(),
        }
    }

    /// The utility of (course, speed).
    pub fn utility(&self, h: f64, v: f64) -> f64 {
        let m = self.model;
        let (basin_major, plat_major, cpa) = self.heading_parts(h);
        if basin_major {
            return 20.0;
        }
        if plat_major {
            return 100.0;
        }
        if m.in_basin_minor(h, v) {
            return 20.0;
        }
        // Too slow to reach the outer buffer within the allowed time (rule 4).
        if v < self.open_dist / m.allowable_ttc {
            return 100.0;
        }
        if cpa > m.max_util_cpa {
            return 100.0;
        }
        if self.buff_dist / v > m.allowable_ttc {
            return 100.0;
        }
        if cpa <= m.min_util_cpa {
            return 0.0;
        }
        let range = m.max_util_cpa - m.min_util_cpa;
        if range <= 0.0 {
            return 0.0;
        }
        100.0 * ((cpa - m.min_util_cpa) / range).clamp(0.0, 1.0)
    }
}

impl Aof for AofAvoidObstacleV21<'_> {
    fn domain(&self) -> &Domain {
        self.domain
    }
    fn eval_point(&self, vals: &[f64]) -> f64 {
        let (h, v) = if self.crs == 0 {
            (vals[0], vals[1])
        } else {
            (vals[1], vals[0])
        };
        self.utility(h, v)
    }
    fn min_max_known(&self) -> Option<(f64, f64)> {
        Some((0.0, 100.0))
    }
}

/// BHV_AvoidObstacleV21.
#[derive(Debug, Clone)]
pub struct AvoidObstacleV21 {
    kind: &'static str,
    /// The ownship/obstacle model.
    pub model: ObstacleModel,
    flags: ObstacleFlags,
    hints: Hints,
    obstacle_id: String,
    use_refinery: bool,
    acknowledged: bool,
    resolved_pending: bool,
    valid: bool,
    relevance: f64,
}

impl Default for AvoidObstacleV21 {
    fn default() -> Self {
        Self::new("BHV_AvoidObstacleV21")
    }
}

impl AvoidObstacleV21 {
    /// Defaults of §8.8.2 under the registered type name `kind`.
    pub fn new(kind: &'static str) -> Self {
        AvoidObstacleV21 {
            kind,
            model: ObstacleModel::new(10.0),
            flags: ObstacleFlags::default(),
            hints: Hints::with(&[
                ("obstacle_edge_color", "white"),
                ("obstacle_vertex_color", "white"),
                ("obstacle_fill_color", "gray60"),
                ("obstacle_fill_transparency", "0.7"),
                ("buffer_min_edge_color", "gray60"),
                ("buffer_min_vertex_color", "dodger_blue"),
                ("buffer_min_fill_color", "gray70"),
                ("buffer_min_fill_transparency", "0.25"),
                ("buffer_max_edge_color", "gray60"),
                ("buffer_max_vertex_color", "dodger_blue"),
                ("buffer_max_fill_color", "gray70"),
                ("buffer_max_fill_transparency", "0.1"),
            ]),
            obstacle_id: String::new(),
            use_refinery: false,
            acknowledged: false,
            resolved_pending: false,
            valid: false,
            relevance: 0.0,
        }
    }

    /// A resolution is pending (the behaviour completes next).
    pub fn resolved_pending(&self) -> bool {
        self.resolved_pending
    }

    /// The obstacle id.
    pub fn id(&self) -> &str {
        &self.obstacle_id
    }

    fn settings(&self, core: &BehaviorCore) -> String {
        let m = &self.model;
        format!(
            "type={},name={},allowable_ttc={:.2},min_util_cpa={:.2},max_util_cpa={:.2},\
             pwt_outer_dist={:.2},pwt_inner_dist={:.2},completed_dist={:.2}",
            self.kind,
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
        let (_, _, h) = m.pose();
        let _ = h;
        match name {
            "CPA" => Some(format_double(cpa)),
            "RNG" => Some(format_double(m.range())),
            "BNG" => Some(format_double(m.obcent_bng())),
            "RBNG" => Some(format_double(m.obcent_relbng())),
            "SIDE" => Some(m.side().as_str().to_string()),
            "OID" => Some(self.obstacle_id.clone()),
            _ => None,
        }
    }

    fn post_polygons(&self, core: &mut BehaviorCore, active: bool) {
        let parts = [
            ("one", self.model.gut().clone(), "obstacle_"),
            ("two", self.model.buff_min().clone(), "buffer_min_"),
            ("three", self.model.buff_max().clone(), "buffer_max_"),
        ];
        for (key, mut p, prefix) in parts {
            if p.obj.label.is_empty() {
                p.obj.label = format!("{}_{key}", core.name);
            }
            let spec = if active {
                self.hints.apply(&mut p, prefix);
                if self.relevance <= 0.0 {
                    p.obj.fill_color = None;
                }
                p.spec_prec(3)
            } else {
                p.spec_inactive()
            };
            core.post_keyed("VIEW_POLYGON", spec, key);
        }
    }
}

impl Behavior for AvoidObstacleV21 {
    fn kind(&self) -> &'static str {
        self.kind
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
        match param {
            "rng_flag" => self.flags.add_range_flag(v),
            "cpa_flag" => self.flags.add_cpa_flag(v),
            "visual_hints" => self.hints.set(v),
            "use_refinery" => parse_bool(v).map(|b| self.use_refinery = b).is_some(),
            "i_understand_this_behavior_is_deprecated" => {
                parse_bool(v).map(|b| self.acknowledged = b).is_some()
            }
            "id" => {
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
        if !self.acknowledged && self.kind == "BHV_AvoidObstacleV21" {
            core.post_wmessage(
                "BHV_AvoidObstacleV21 is deprecated (set i_understand_this_behavior_is_deprecated=true)",
            );
        }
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
            core.post_wmessage("No Ownship NAV_X, NAV_Y or NAV_HEADING in info_buffer");
            self.valid = false;
            return;
        };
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
        self.relevance = self.model.range_relevance();
        if self.relevance <= 0.0 {
            return None;
        }
        let aof = match AofAvoidObstacleV21::new(&core.domain, &self.model) {
            Ok(a) => a,
            Err(e) => {
                core.post_wmessage(&format!("Unable to init AOF_AvoidObstacleX:{e}"));
                return None;
            }
        };
        // The defaults unless the mission gave a layout (`build_info = clear` alone
        // leaves none, which is the defaults again, as in the reference).
        let mut create = super::reflect::build_info(core, &[]);
        if create.is_empty() {
            create =
                "uniform_piece=discrete@course:3,speed:2 # uniform_grid=discrete@course:6,speed:4"
                    .to_string();
        }
        let mut f = match super::reflect::reflect(&aof, &create, |_| {}, true) {
            Ok((f, _)) => f,
            Err(e) => {
                core.post_wmessage(&e);
                return None;
            }
        };
        f.set_pwt(self.relevance * core.pwt);
        self.post_polygons(core, true);
        Some(f)
    }

    fn obstacle_id(&self) -> Option<&str> {
        (!self.obstacle_id.is_empty()).then_some(self.obstacle_id.as_str())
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

    pub(super) fn build(lines: &[(&str, &str)]) -> (AvoidObstacleV21, BehaviorCore) {
        let mut b = AvoidObstacleV21::default();
        let mut c = BehaviorCore::new("BHV_AvoidObstacleV21", &dom(), &["course", "speed"]);
        c.name = "avd_obs".into();
        c.us = "abe".into();
        for (p, v) in lines {
            if !matches!(c.set_generic(p, v), Ok(true)) {
                assert!(b.set_param(&mut c, p, v), "{p}={v}");
            }
        }
        b.on_set_param_complete(&mut c);
        (b, c)
    }

    const LINES: [(&str, &str); 8] = [
        ("poly", "pts={50,-100:50,-120:80,-120:80,-100},label=one"),
        ("id", "one"),
        ("min_util_cpa_dist", "8"),
        ("max_util_cpa_dist", "16"),
        ("allowable_ttc", "20"),
        ("pwt_outer_dist", "40"),
        ("pwt_inner_dist", "10"),
        ("completed_dist", "60"),
    ];

    fn run(
        b: &mut AvoidObstacleV21,
        c: &mut BehaviorCore,
        os: (f64, f64, f64),
        resolved: Option<&str>,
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
        if let Some(r) = resolved {
            info.set_str("OBM_RESOLVED", r, 1.0);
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
        b.on_every_state(c, &ctx, RunState::Running);
        b.on_run_state(c, &ctx)
    }

    #[test]
    fn alert_request_and_settings() {
        let mut lines = LINES.to_vec();
        lines.push(("updates", "OBSTACLE_ALERT"));
        let (mut b, mut c) = build(&lines);
        c.spawnable = true;
        b.on_helm_start(&mut c);
        assert_eq!(
            c.start_msgs[0].value,
            Value::Str("name=avd_obs,update_var=OBSTACLE_ALERT,alert_range=40".into())
        );
        assert!(c.posts.iter().any(|p| p.var == "BHV_SETTINGS"
            && matches!(&p.value, Value::Str(s) if s.contains("allowable_ttc=20.00,min_util_cpa=8.00"))));
        assert!(c.posts.iter().any(|p| p.var == "BHV_WARNING"), "deprecated");
        let (mut b, mut c) = build(&LINES);
        assert!(!b.set_param(&mut c, "id", "two"), "id is set once");
        assert!(!b.set_param(&mut c, "pwt_grade", "linear"), "not accepted");
    }

    #[test]
    fn steers_around_and_resolves() {
        let (mut b, mut c) = build(&LINES);
        // 25 m west of the obstacle heading east at it.
        let f = run(&mut b, &mut c, (25.0, -110.0, 90.0), None).unwrap();
        assert!((f.pwt() - 100.0 * 0.5).abs() < 1e-9);
        let east = f.eval(&[90, 10]).unwrap();
        let north = f.eval(&[0, 10]).unwrap();
        let south = f.eval(&[180, 10]).unwrap();
        assert!(east < 25.0, "{east}");
        assert!(north > 90.0 && south > 90.0, "{north} {south}");
        assert!(c.posts.iter().any(|p| p.var == "VIEW_POLYGON"));
        // Beyond completed_dist: resolved, completes.
        assert!(run(&mut b, &mut c, (-20.0, -110.0, 90.0), None).is_none());
        assert!(c.completed);
        // Resolution from the obstacle manager.
        let (mut b, mut c) = build(&LINES);
        assert!(run(&mut b, &mut c, (25.0, -110.0, 90.0), Some("one")).is_none());
        assert!(c.completed);
        assert!(c.posts.iter().any(|p| p.var == "NOTED_RESOLVED"));
    }

    #[test]
    fn needs_explicit_util_distances() {
        let lines: Vec<(&str, &str)> = LINES
            .iter()
            .copied()
            .filter(|(p, _)| *p != "allowable_ttc")
            .collect();
        let (mut b, mut c) = build(&lines);
        assert!(run(&mut b, &mut c, (25.0, -110.0, 90.0), None).is_none());
        assert!(c
            .posts
            .iter()
            .any(|p| matches!(&p.value, Value::Str(s) if s.contains("allowable_ttc is not set"))));
        // Abaft the beam: no function.
        let (mut b, mut c) = build(&LINES);
        assert!(run(&mut b, &mut c, (100.0, -110.0, 90.0), None).is_none());
        assert!(!c.completed);
    }
}
