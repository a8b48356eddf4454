//! BHV_CutRange: close the range to a contact (spec §8.15, quirk §14.14; MOOS-IvP
//! `BHV_CutRange`, `AOF_CutRangeCPA`).
//!
//! A contact behaviour over course and speed. The pursuit state is on while the range
//! is within `giveup_range` + 1 m (the 1 m keeps it from flickering); `pursueflag`s post
//! when it turns on and `giveupflag`s when it turns off. **With `giveup_range = 0` (the
//! default) the pursuit state is never set, so the behaviour never produces a function**
//! (quirk §14.14, reproduced: the reference returns before its first transition).
//!
//! Relevance: 0 out of pursuit, or when `pwt_inner_dist = pwt_outer_dist` (both 0 by
//! default); 1 beyond the outer distance; 0 inside the inner one; linear between — the
//! behaviour matters more the farther the contact is.
//!
//! Objective ([`AofCutRangeCpa`], shared with BHV_Trail): for each (course, speed) a
//! blend of the rate of closure, normalised over all headings at the domain's top speed,
//! and the CPA over `time_on_leg` (15 s) as a fraction of the current range
//! (`100·(1 − cpa/range)`), weighted by `patience` (0..100, capped by `max_patience`,
//! 85): 0 = pure closure rate, 100 = pure CPA. Reflector with
//! `uniform_piece = discrete@course:2,speed:3`, normalised, weight = relevance ×
//! priority. As a template it asks the contact manager for alerts at `pwt_outer_dist`
//! (CPA range one metre more).

use super::avoid_collision::{set_max_of_pair, set_min_of_pair};
use super::contact_base::ContactBase;
use super::reflect::{build_info, reflect};
use super::{parse_bool, parse_num, Behavior, BehaviorCore, BhvCtx, BhvPost, RunState};
use crate::build::Aof;
use crate::contacts::CpaEngine;
use crate::ivp::{Domain, IvpFunction};
use crate::logic::flags::add_flag_spec;
use crate::logic::{FlagSpec, Value};

const BUILD_DEFAULTS: [&str; 2] = [
    "uniform_piece=discrete@course:2,speed:3",
    "uniform_grid =discrete@course:8,speed:6",
];

/// The closure objective of BHV_CutRange and BHV_Trail (see the module doc).
#[derive(Debug)]
pub struct AofCutRangeCpa<'a> {
    domain: &'a Domain,
    engine: CpaEngine,
    tol: f64,
    patience: f64,
    distance: f64,
    min_roc: f64,
    range_roc: f64,
}

impl<'a> AofCutRangeCpa<'a> {
    /// The objective for ownship at `os` closing on a point at `cn` = (x, y, heading,
    /// speed). `None` (the reference's failed initialisation) when `tol < 1`, the domain
    /// has no course or speed, or the point is where ownship is.
    pub fn new(
        domain: &'a Domain,
        os: (f64, f64),
        cn: (f64, f64, f64, f64),
        tol: f64,
        patience: f64,
    ) -> Option<Self> {
        let speed = domain.get("speed")?;
        domain.get("course")?;
        if tol < 1.0 || !(0.0..=100.0).contains(&patience) {
            return None;
        }
        let distance = (os.0 - cn.0).hypot(os.1 - cn.1);
        if distance.is_nan() || distance <= 0.0 {
            return None;
        }
        let engine = CpaEngine::new(os.0, os.1, cn.0, cn.1, cn.2, cn.3);
        engine.prepare_cpa();
        engine.prepare_roc();
        let (min_roc, max_roc) = engine.min_max_roc(speed.high(), 360.0);
        Some(AofCutRangeCpa {
            domain,
            engine,
            tol,
            patience,
            distance,
            min_roc,
            range_roc: max_roc - min_roc,
        })
    }

    /// The CPA part: 100 at a CPA of 0, 0 at the current range (or beyond).
    pub fn metric(&self, cpa: f64) -> f64 {
        if cpa < 0.0 {
            return 100.0;
        }
        if cpa > self.distance {
            return 0.0;
        }
        100.0 - 100.0 * cpa / self.distance
    }

    /// The utility of (course, speed).
    pub fn utility(&self, course: f64, speed: f64) -> f64 {
        let cpa = self.engine.eval_cpa(course, speed, self.tol);
        let roc = self.engine.eval_roc(course, speed);
        let nroc = if self.range_roc > 0.0 {
            (roc - self.min_roc) / self.range_roc * 100.0
        } else {
            0.0
        };
        let pct = self.patience / 100.0;
        (1.0 - pct) * nroc + pct * self.metric(cpa)
    }
}

impl Aof for AofCutRangeCpa<'_> {
    fn domain(&self) -> &Domain {
        self.domain
    }
    fn eval_point(&self, vals: &[f64]) -> f64 {
        let (c, s) = match self.domain.index("course") {
            Some(0) => (vals[0], vals[1]),
            _ => (vals[1], vals[0]),
        };
        self.utility(c, s)
    }
}

/// BHV_CutRange.
#[derive(Debug, Clone)]
pub struct CutRange {
    /// The contact state.
    pub base: ContactBase,
    pwt_inner_dist: f64,
    pwt_outer_dist: f64,
    giveup_range: f64,
    patience: f64,
    max_patience: f64,
    pursue_flags: Vec<FlagSpec>,
    giveup_flags: Vec<FlagSpec>,
    no_alert_request: bool,
    in_pursuit: bool,
}

impl Default for CutRange {
    fn default() -> Self {
        Self::new()
    }
}

impl CutRange {
    /// Defaults of §8.15.
    pub fn new() -> Self {
        CutRange {
            base: ContactBase::new(15.0),
            pwt_inner_dist: 0.0,
            pwt_outer_dist: 0.0,
            giveup_range: 0.0,
            patience: 0.0,
            max_patience: 85.0,
            pursue_flags: Vec::new(),
            giveup_flags: Vec::new(),
            no_alert_request: false,
            in_pursuit: false,
        }
    }

    /// The pursuit state.
    pub fn in_pursuit(&self) -> bool {
        self.in_pursuit
    }

    /// The relevance at `range` in the current pursuit state.
    pub fn relevance_at(&self, range: f64) -> f64 {
        let total = self.pwt_outer_dist - self.pwt_inner_dist;
        if total <= 0.0 || !self.in_pursuit {
            return 0.0;
        }
        if range >= self.pwt_outer_dist {
            1.0
        } else if range < self.pwt_inner_dist {
            0.0
        } else {
            (range - self.pwt_inner_dist) / total
        }
    }

    fn check_pursuit(&mut self, core: &mut BehaviorCore, ctx: &BhvCtx) {
        if self.giveup_range <= 0.0 {
            return;
        }
        let now = self.base.range <= self.giveup_range + 1.0;
        let b = &self.base;
        if now && !self.in_pursuit {
            core.post_flags(&self.pursue_flags, false, ctx.info, &|n| b.macro_value(n));
        }
        if !now && self.in_pursuit {
            core.post_flags(&self.giveup_flags, false, ctx.info, &|n| b.macro_value(n));
        }
        self.in_pursuit = now;
    }
}

impl Behavior for CutRange {
    fn kind(&self) -> &'static str {
        "BHV_CutRange"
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
        match param {
            "pwt_inner_dist" => {
                set_min_of_pair(&mut self.pwt_inner_dist, &mut self.pwt_outer_dist, v)
            }
            "pwt_outer_dist" => {
                set_max_of_pair(&mut self.pwt_inner_dist, &mut self.pwt_outer_dist, v)
            }
            "dist_priority_interval" => {
                let Some((a, b)) = v.split_once(',') else {
                    return false;
                };
                match (parse_num(a), parse_num(b)) {
                    (Some(a), Some(b)) if a >= 0.0 && a <= b => {
                        self.pwt_inner_dist = a;
                        self.pwt_outer_dist = b;
                        true
                    }
                    _ => false,
                }
            }
            "giveup_dist" | "giveup_range" => match parse_num(v) {
                Some(d) if d >= 0.0 => {
                    self.giveup_range = d;
                    true
                }
                _ => false,
            },
            "patience" => match parse_num(v) {
                Some(p) if (0.0..=100.0).contains(&p) => {
                    self.patience = p;
                    true
                }
                _ => false,
            },
            "max_patience" => match parse_num(v) {
                Some(p) if (0.0..=100.0).contains(&p) => {
                    self.max_patience = p;
                    true
                }
                _ => false,
            },
            "pursueflag" | "pursue_flag" => add_flag_spec(&mut self.pursue_flags, v).is_ok(),
            "giveupflag" | "giveup_flag" => add_flag_spec(&mut self.giveup_flags, v).is_ok(),
            "no_alert_request" => match parse_bool(v) {
                Some(b) => {
                    self.no_alert_request = b;
                    true
                }
                None => false,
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
        if let Some(req) = ContactBase::alert_request(core, &self.base, outer, outer + 1.0) {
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

    fn on_run_state(&mut self, core: &mut BehaviorCore, ctx: &BhvCtx) -> Option<IvpFunction> {
        if !self.base.update_ok {
            return None;
        }
        self.check_pursuit(core, ctx);
        let relevance = self.relevance_at(self.base.range);
        self.base.relevance = relevance;
        if relevance <= 0.0 {
            return None;
        }
        let (os, cn) = (self.base.os, &self.base.cn);
        let patience = self.patience.min(self.max_patience);
        let Some(aof) = AofCutRangeCpa::new(
            &core.domain,
            (os.x, os.y),
            (cn.x, cn.y, cn.h, cn.v),
            self.base.time_on_leg,
            patience,
        ) else {
            core.post_wmessage("Error in initializing AOF_CutRangeCPA.");
            return None;
        };
        let create = build_info(core, &BUILD_DEFAULTS);
        match reflect(&aof, &create, |_| {}, true) {
            Ok((mut f, _)) => {
                f.set_pwt(relevance * core.pwt);
                Some(f)
            }
            Err(e) => {
                core.post_wmessage(&e);
                None
            }
        }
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
    use crate::logic::InfoBuffer;

    fn dom() -> Domain {
        "course:0:359:360 speed:0:4:21".parse().unwrap()
    }

    fn build(lines: &[(&str, &str)]) -> (CutRange, BehaviorCore) {
        let mut b = CutRange::new();
        let mut c = BehaviorCore::new("BHV_CutRange", &dom(), &["course", "speed"]);
        c.name = "cut".into();
        c.us = "abe".into();
        for (p, v) in [("contact", "ben")].iter().chain(lines) {
            if !matches!(c.set_generic(p, v), Ok(true)) {
                assert!(b.set_param(&mut c, p, v), "{p}={v}");
            }
        }
        b.on_set_param_complete(&mut c);
        (b, c)
    }

    fn run(b: &mut CutRange, c: &mut BehaviorCore, cn: &str) -> Option<IvpFunction> {
        let mut info = InfoBuffer::new(1.0);
        for (v, x) in [
            ("NAV_X", 0.0),
            ("NAV_Y", 0.0),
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

    #[test]
    fn no_giveup_range_never_pursues() {
        let (mut b, mut c) = build(&[("pwt_inner_dist", "50"), ("pwt_outer_dist", "200")]);
        assert!(run(&mut b, &mut c, "NAME=ben,X=100,Y=0,HDG=90,SPD=1,TIME=1").is_none());
        assert!(!b.in_pursuit(), "quirk §14.14");
    }

    #[test]
    fn pursuit_relevance_and_objective() {
        let (mut b, mut c) = build(&[
            ("pwt_inner_dist", "50"),
            ("pwt_outer_dist", "150"),
            ("giveup_range", "200"),
            ("pursueflag", "CUT=on"),
            ("giveupflag", "CUT=off"),
            ("priority", "80"),
        ]);
        // Contact 100 m east heading east at 1 m/s.
        let f = run(&mut b, &mut c, "NAME=ben,X=100,Y=0,HDG=90,SPD=1,TIME=1").unwrap();
        assert!(b.in_pursuit());
        assert!((f.pwt() - 40.0).abs() < 1e-9, "relevance 0.5 x 80");
        assert!(c
            .posts
            .iter()
            .any(|p| p.var == "CUT" && p.value == Value::Str("on".into())));
        // Patience 0: pure closure rate, best heading straight at the contact at full speed.
        let best = f.eval(&[90, 20]).unwrap();
        assert!(best > 99.0, "{best}");
        assert!(f.eval(&[270, 20]).unwrap() < 1.0);
        // Beyond giveup + 1: the pursuit ends, giveup flags post, no function.
        assert!(run(&mut b, &mut c, "NAME=ben,X=201.5,Y=0,HDG=90,SPD=1,TIME=1").is_none());
        assert!(!b.in_pursuit());
        assert!(c
            .posts
            .iter()
            .any(|p| p.var == "CUT" && p.value == Value::Str("off".into())));
    }

    #[test]
    fn patience_is_capped_and_shapes_the_objective() {
        let d = dom();
        let impatient =
            AofCutRangeCpa::new(&d, (0.0, 0.0), (100.0, 0.0, 0.0, 2.0), 15.0, 0.0).unwrap();
        let patient =
            AofCutRangeCpa::new(&d, (0.0, 0.0), (100.0, 0.0, 0.0, 2.0), 15.0, 100.0).unwrap();
        // The contact moves north: leading it (north-east) is a better CPA than aiming at
        // its current position, while the closure rate prefers due east.
        assert!(impatient.utility(90.0, 4.0) > impatient.utility(60.0, 4.0));
        assert!(patient.utility(60.0, 4.0) >= patient.utility(90.0, 4.0));
        assert!(AofCutRangeCpa::new(&d, (0.0, 0.0), (0.0, 0.0, 0.0, 1.0), 15.0, 0.0).is_none());
        assert!(AofCutRangeCpa::new(&d, (0.0, 0.0), (1.0, 0.0, 0.0, 1.0), 0.5, 0.0).is_none());
        let (mut b, mut c) = build(&[]);
        assert!(!b.set_param(&mut c, "patience", "101"));
        assert!(b.set_param(&mut c, "patience", "90"));
        assert_eq!(b.patience.min(b.max_patience), 85.0);
    }

    #[test]
    fn alert_request() {
        let (_, mut c) = build(&[("pwt_outer_dist", "175"), ("updates", "CUT_UPDATES")]);
        c.spawnable = true;
        let mut b = CutRange::new();
        b.set_param(&mut c, "pwt_outer_dist", "175");
        b.on_helm_start(&mut c);
        let Value::Str(s) = &c.start_msgs[0].value else {
            panic!()
        };
        assert!(
            s.contains("on_flag=CUT_UPDATES=name=$[VNAME] # contact=$[VNAME]"),
            "{s}"
        );
        assert!(s.contains("alert_range=175, cpa_range=176"), "{s}");
    }
}
