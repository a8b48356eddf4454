//! BHV_AvoidCollision: keep the closest point of approach to one contact above a
//! collision distance (spec §8.6, quirk §14.13; MOOS-IvP `BHV_AvoidCollision`,
//! `AOF_AvoidCollision`).
//!
//! A contact behaviour (see [`super::contact_base`]) over course and speed, usually
//! spawned per contact by the contact manager: as a template with `updates` it posts a
//! `BCM_ALERT_REQUEST` at helm start (alert range `pwt_outer_dist`, CPA range
//! `completed_dist`), and the manager's `name=<c> # contact=<c>` spawns
//! `<prefix><c>`.
//!
//! * Relevance: 0 at `range ≥ pwt_outer_dist`, else `p = (outer − range)/(outer −
//!   inner)` graded `p`, `p²` or `p^1.5` (`pwt_grade`, default quasi). `p` is **not
//!   clipped** (quirk §14.13, reproduced): inside `pwt_inner_dist` it exceeds 1 and the
//!   weight grows beyond the priority. With inner = outer the reference divides by zero
//!   (an infinite weight); here the relevance is then 1.
//! * Objective (Reflector over [`AofAvoidCollision`]): for each (course, speed) the CPA
//!   over `time_on_leg` (120 s) is mapped to 0 below `min_util_cpa_dist` (replaced by
//!   half the range once closer than it), 100 above `max_util_cpa_dist`, 25..100
//!   between; normalised to 0..100, weight = relevance × priority.
//! * Completion: in the idle, disabled and running states, when the filters of
//!   `exit_on_filter_*` fail or the range reaches 1.1 × `completed_dist`; the death
//!   post-mortem carries `rng=..#bng=..`. A spawned instance also dies when its contact
//!   leaves the helm's ledger (engine, §7.3).
//! * Posts with `post_per_contact_info`: `CLSG_SPD_AVD_<C>` (rate of closure, 0.1
//!   steps) and `RANGE_AVD_<C>` (whole metres beyond 10 m); the bearing line.
//!
//! Not built: `use_refinery` (RefineryCPA only shapes the piece layout; the spec leaves
//! its boxes unspecified), the depth-aware objective of `collision_depth` (accepted and
//! validated, the function stays over course and speed), the plateau/validity checks
//! (accepted), and the reference's per-iteration `AVD_DEBUG = In getRelevance: ..` debug
//! post.

use super::avd_colregs::aof::m25_select;
use super::contact_base::{post_int, ContactBase};
use super::reflect::{build_info, reflect};
use super::{parse_bool, parse_num, Behavior, BehaviorCore, BhvCtx, BhvPost, RunState};
use crate::build::Aof;
use crate::contacts::{cpa_lanes, heading_index, CpaEngine, CpaTables};
use crate::geometry::snap_to_step;
use crate::ivp::{Domain, IvpFunction};
use crate::logic::Value;

/// The default Reflector settings (constructor order).
const BUILD_DEFAULTS: [&str; 2] = [
    "uniform_piece = discrete @ course:3,speed:3",
    "uniform_grid  = discrete @ course:9,speed:6",
];

/// Relevance grade.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Grade {
    /// `p`.
    Linear,
    /// `p²`.
    Quadratic,
    /// `p^1.5`.
    Quasi,
}

impl Grade {
    /// Parses `linear`, `quadratic` or `quasi` (case-insensitive).
    pub fn parse(v: &str) -> Option<Grade> {
        match v.trim().to_ascii_lowercase().as_str() {
            "linear" => Some(Grade::Linear),
            "quadratic" => Some(Grade::Quadratic),
            "quasi" => Some(Grade::Quasi),
            _ => None,
        }
    }

    /// Applies the grade to `p`.
    pub fn apply(self, p: f64) -> f64 {
        match self {
            Grade::Linear => p,
            Grade::Quadratic => p * p,
            Grade::Quasi => p.powf(1.5),
        }
    }
}

/// `setMinPartOfPairOnString`: sets `lo` to a non-negative number, raising `hi` to it.
pub fn set_min_of_pair(lo: &mut f64, hi: &mut f64, v: &str) -> bool {
    match parse_num(v) {
        Some(x) if x >= 0.0 => {
            *lo = x;
            if *hi < x {
                *hi = x;
            }
            true
        }
        _ => false,
    }
}

/// `setMaxPartOfPairOnString`: sets `hi` to a non-negative number, lowering `lo` to it.
pub fn set_max_of_pair(lo: &mut f64, hi: &mut f64, v: &str) -> bool {
    match parse_num(v) {
        Some(x) if x >= 0.0 => {
            *hi = x;
            if *lo > x {
                *lo = x;
            }
            true
        }
        _ => false,
    }
}

/// The CPA utility of §8.6 over course and speed.
#[derive(Debug)]
pub struct AofAvoidCollision<'a> {
    domain: &'a Domain,
    engine: CpaTables<'a>,
    tol: f64,
    min_util: f64,
    max_util: f64,
}

impl<'a> AofAvoidCollision<'a> {
    /// The objective over `domain` (course, speed) for the engine's geometry. The
    /// engine's CPA tables are built here.
    pub fn new(
        domain: &'a Domain,
        engine: &'a CpaEngine,
        tol: f64,
        min_util: f64,
        max_util: f64,
    ) -> Self {
        AofAvoidCollision {
            domain,
            engine: engine.cpa_tables(),
            tol,
            min_util,
            max_util,
        }
    }

    /// 0 below the collision distance, 100 beyond the all-clear distance, 25..100 between.
    pub fn metric(&self, cpa: f64) -> f64 {
        let (lo, hi) = (self.min_util, self.max_util);
        if cpa < lo {
            0.0
        } else if cpa > hi || hi <= lo {
            100.0
        } else {
            25.0 + 75.0 * (cpa - lo) / (hi - lo)
        }
    }
}

impl Aof for AofAvoidCollision<'_> {
    fn domain(&self) -> &Domain {
        self.domain
    }
    fn eval_point(&self, vals: &[f64]) -> f64 {
        self.metric(self.engine.eval_cpa(vals[0], vals[1], self.tol))
    }
    fn eval_corners(&self, course: [f64; 2], speed: [f64; 2]) -> [f64; 4] {
        let (a, b) = (self.engine.row(course[0]), self.engine.row(course[1]));
        let cpa = cpa_lanes(
            [a, b, a, b],
            [speed[0], speed[0], speed[1], speed[1]],
            self.tol,
        );
        // `metric` is M25 with the util distances: its select form, per lane.
        let (lo, hi) = (self.min_util, self.max_util);
        [
            m25_select(cpa[0], lo, hi),
            m25_select(cpa[1], lo, hi),
            m25_select(cpa[2], lo, hi),
            m25_select(cpa[3], lo, hi),
        ]
    }
    fn batched(&self) -> bool {
        true
    }
    fn eval_grid2(&self, i0: &[u32], i1: &[u32], out: &mut [f64]) {
        const RUN: usize = 64;
        let dims = self.domain.dims();
        let (l0, d0) = (dims[0].low(), dims[0].delta());
        let (l1, d1) = (dims[1].low(), dims[1].delta());
        // On a whole-degree course axis from 0 the index is the heading and its table
        // index (`0 + 1 × i` is exactly `i`).
        let whole_degrees = l0 == 0.0 && d0 == 1.0 && dims[0].max_index() < 360;
        let (lo, hi) = (self.min_util, self.max_util);
        let mut hix = [0u16; RUN];
        let mut spd = [0.0; RUN];
        let runs = i0.chunks(RUN).zip(i1.chunks(RUN)).zip(out.chunks_mut(RUN));
        for ((a, b), o) in runs {
            let n = o.len();
            for (k, (&x0, &x1)) in a.iter().zip(b).enumerate() {
                hix[k] = if whole_degrees {
                    x0 as u16
                } else {
                    heading_index(l0 + d0 * f64::from(x0))
                };
                spd[k] = l1 + d1 * f64::from(x1);
            }
            self.engine.cpa_many(&hix[..n], &spd[..n], self.tol, o);
            for x in o.iter_mut() {
                *x = m25_select(*x, lo, hi);
            }
        }
    }
}

/// BHV_AvoidCollision.
#[derive(Debug, Clone)]
pub struct AvoidCollision {
    /// The contact state.
    pub base: ContactBase,
    pwt_outer_dist: f64,
    pwt_inner_dist: f64,
    min_util_cpa_dist: f64,
    max_util_cpa_dist: f64,
    completed_dist: f64,
    grade: Grade,
    roc_max_heighten: f64,
    roc_max_dampen: f64,
    collision_depth: f64,
    no_alert_request: bool,
    use_refinery: bool,
    check_plateaus: bool,
    check_validity: bool,
    pcheck_thresh: f64,
    verbose: bool,
    post_mortem: String,
}

impl Default for AvoidCollision {
    fn default() -> Self {
        Self::new()
    }
}

impl AvoidCollision {
    /// Defaults of §8.6.
    pub fn new() -> Self {
        AvoidCollision {
            base: ContactBase::new(120.0),
            pwt_outer_dist: 200.0,
            pwt_inner_dist: 50.0,
            min_util_cpa_dist: 10.0,
            max_util_cpa_dist: 75.0,
            completed_dist: 500.0,
            grade: Grade::Quasi,
            roc_max_heighten: 2.0,
            roc_max_dampen: -2.0,
            collision_depth: 0.0,
            no_alert_request: false,
            use_refinery: false,
            check_plateaus: false,
            check_validity: false,
            pcheck_thresh: 0.001,
            verbose: false,
            post_mortem: String::new(),
        }
    }

    /// The relevance at `range` (see the module doc; not clipped above 1).
    pub fn relevance_at(&self, range: f64) -> f64 {
        if range >= self.pwt_outer_dist {
            return 0.0;
        }
        let drange = self.pwt_outer_dist - self.pwt_inner_dist;
        if drange <= 0.0 {
            return 1.0;
        }
        self.grade.apply((self.pwt_outer_dist - range) / drange)
    }

    /// The completion range (1.1 × `completed_dist`).
    pub fn completion_range(&self) -> f64 {
        self.completed_dist * 1.1
    }

    fn post_range(&self, core: &mut BehaviorCore) {
        if !self.base.post_per_contact_info {
            return;
        }
        let roc = snap_to_step(self.base.state.rate_of_closure, 0.1);
        core.post(&self.base.per_contact("CLSG_SPD_AVD_"), roc);
        let var = self.base.per_contact("RANGE_AVD_");
        if self.base.range <= 10.0 {
            core.post(&var, self.base.range);
        } else {
            post_int(core, &var, self.base.range);
        }
    }

    /// Completes when the filters fail or the contact is beyond the completion range.
    fn check_completion(&mut self, core: &mut BehaviorCore, ctx: &BhvCtx) -> bool {
        if !self.base.update_ok {
            return false;
        }
        if !self.base.filter_check_holds() || self.base.range >= self.completion_range() {
            self.post_mortem = self.base.post_mortem();
            let b = &self.base;
            core.set_complete(ctx.info, &|n| b.macro_value(n));
            return true;
        }
        false
    }

    /// The objective for the current geometry (no relevance or weight applied).
    pub fn objective(&self, domain: &Domain, create: &str) -> Result<IvpFunction, String> {
        let range = self.base.range;
        let min_util = if range <= self.min_util_cpa_dist {
            range / 2.0
        } else {
            self.min_util_cpa_dist
        };
        let aof = AofAvoidCollision::new(
            domain,
            &self.base.engine,
            self.base.time_on_leg,
            min_util,
            self.max_util_cpa_dist,
        );
        reflect(&aof, create, |_| {}, true).map(|(f, _)| f)
    }
}

impl Behavior for AvoidCollision {
    fn kind(&self) -> &'static str {
        "BHV_AvoidCollision"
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
            "AVOIDING",
            "COMMS_POLICY",
        ]
    }

    fn set_param(&mut self, _core: &mut BehaviorCore, param: &str, value: &str) -> bool {
        let v = value.trim();
        if let Some(ok) = self.base.set_param(param, v) {
            return ok;
        }
        let boolean = |slot: &mut bool| match parse_bool(v) {
            Some(b) => {
                *slot = b;
                true
            }
            None => false,
        };
        match param {
            "pwt_inner_dist" => {
                set_min_of_pair(&mut self.pwt_inner_dist, &mut self.pwt_outer_dist, v)
            }
            "pwt_outer_dist" => {
                set_max_of_pair(&mut self.pwt_inner_dist, &mut self.pwt_outer_dist, v)
            }
            "min_util_cpa_dist" => {
                set_min_of_pair(&mut self.min_util_cpa_dist, &mut self.max_util_cpa_dist, v)
            }
            "max_util_cpa_dist" => {
                set_max_of_pair(&mut self.min_util_cpa_dist, &mut self.max_util_cpa_dist, v)
            }
            "completed_dist" => match parse_num(v) {
                Some(d) if d >= 0.0 => {
                    self.completed_dist = d;
                    true
                }
                _ => false,
            },
            "contact_type_required" if !v.is_empty() => {
                self.base.set_param("match_type", v) == Some(true)
            }
            "collision_depth" => match parse_num(v) {
                Some(d) if d > 0.0 => {
                    self.collision_depth = d;
                    true
                }
                _ => false,
            },
            "pwt_grade" => match Grade::parse(v) {
                Some(g) => {
                    self.grade = g;
                    true
                }
                None => false,
            },
            "roc_max_heighten" => match parse_num(v) {
                Some(d) if d >= 0.0 => {
                    self.roc_max_heighten = d;
                    self.roc_max_dampen = self.roc_max_dampen.min(d);
                    true
                }
                _ => false,
            },
            "roc_max_dampen" => match parse_num(v) {
                Some(d) if d >= 0.0 => {
                    self.roc_max_dampen = d;
                    true
                }
                _ => false,
            },
            "no_alert_request" => boolean(&mut self.no_alert_request),
            "use_refinery" => boolean(&mut self.use_refinery),
            "check_plateaus" => boolean(&mut self.check_plateaus),
            "check_validity" => boolean(&mut self.check_validity),
            "verbose" => boolean(&mut self.verbose),
            "pcheck_thresh" => match parse_num(v) {
                Some(d) if d >= 0.0 => {
                    self.pcheck_thresh = d;
                    true
                }
                _ => false,
            },
            _ => false,
        }
    }

    fn on_set_param_complete(&mut self, core: &mut BehaviorCore) {
        if self.completed_dist < self.pwt_outer_dist {
            self.completed_dist = self.pwt_outer_dist;
        }
        self.base.on_set_param_complete(core);
    }

    fn on_helm_start(&mut self, core: &mut BehaviorCore) {
        if self.no_alert_request {
            return;
        }
        if let Some(req) =
            ContactBase::alert_request(core, &self.base, self.pwt_outer_dist, self.completed_dist)
        {
            core.start_msgs.push(BhvPost {
                var: "BCM_ALERT_REQUEST".into(),
                value: Value::Str(req),
                key: None,
            });
        }
    }

    fn on_every_state(&mut self, core: &mut BehaviorCore, ctx: &BhvCtx, state: RunState) {
        self.base.update(core, ctx);
        match state {
            RunState::Running => {
                let b = &self.base;
                b.post_contact_flags(core, ctx, &|n| b.macro_value(n));
            }
            RunState::Disabled => {
                self.base.post_bearing_line(core, ctx, false);
                self.check_completion(core, ctx);
            }
            _ => {}
        }
    }

    fn on_idle_state(&mut self, core: &mut BehaviorCore, ctx: &BhvCtx) {
        if !self.base.update_ok {
            return;
        }
        self.post_range(core);
        self.check_completion(core, ctx);
    }

    fn on_inactive_state(&mut self, core: &mut BehaviorCore, ctx: &BhvCtx) {
        self.base.post_bearing_line(core, ctx, false);
    }

    fn on_run_to_idle(&mut self, core: &mut BehaviorCore, ctx: &BhvCtx) {
        self.base.post_bearing_line(core, ctx, false);
    }

    fn on_run_state(&mut self, core: &mut BehaviorCore, ctx: &BhvCtx) -> Option<IvpFunction> {
        if !self.base.update_ok {
            return None;
        }
        self.post_range(core);
        if self.check_completion(core, ctx) {
            return None;
        }
        let relevance = self.relevance_at(self.base.range);
        self.base.relevance = relevance;
        if relevance <= 0.0 {
            return None;
        }
        let create = build_info(core, &BUILD_DEFAULTS);
        let mut f = match self.objective(&core.domain, &create) {
            Ok(f) => f,
            Err(e) => {
                core.post("AVD_DEBUG", e);
                return None;
            }
        };
        f.set_pwt(relevance * core.pwt);
        self.base.post_bearing_line(core, ctx, true);
        Some(f)
    }

    fn contact_name(&self) -> Option<&str> {
        (!self.base.contact.is_empty()).then_some(self.base.contact.as_str())
    }

    fn can_disable(&self) -> bool {
        self.base.can_disable
    }

    fn post_mortem(&self) -> String {
        if self.post_mortem.is_empty() {
            self.base.post_mortem()
        } else {
            self.post_mortem.clone()
        }
    }

    fn macro_value(&self, name: &str) -> Option<String> {
        self.base.macro_value(name)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::build::corner_mismatch;
    use crate::engine::ContactLedger;
    use crate::logic::InfoBuffer;

    fn dom() -> Domain {
        "course:0:359:360 speed:0:4:21".parse().unwrap()
    }

    proptest::proptest! {
        /// The four-corner evaluation the Reflector uses gives `eval_point`'s values bit
        /// for bit (the utility's edges included: the CPA below, at and above the two
        /// distances, and a degenerate pair of distances).
        #[test]
        fn corners_match_eval_point(
            os in (-200.0f64..200.0, -200.0f64..200.0),
            cn in (-200.0f64..200.0, -200.0f64..200.0, 0.0f64..360.0, 0.0f64..4.0),
            crs in (0u32..360, 0u32..360),
            spd in (0u32..21, 0u32..21),
            util in (0.0f64..60.0, 0.0f64..60.0),
            tol in 1.0f64..200.0,
        ) {
            let d = dom();
            let e = CpaEngine::new(os.0, os.1, cn.0, cn.1, cn.2, cn.3);
            let aof = AofAvoidCollision::new(&d, &e, tol, util.0, util.1);
            let c = [f64::from(crs.0), f64::from(crs.1)];
            let v = [f64::from(spd.0) * 0.2, f64::from(spd.1) * 0.2];
            let bad = corner_mismatch(&aof, c, v);
            proptest::prop_assert!(bad.is_none(), "corner, lanes, point: {:?}", bad);
        }
    }

    /// An objective with the AvoidCollision utility that does not sample in batches,
    /// so the Reflector takes its one-box-at-a-time path.
    struct Unbatched<'a>(AofAvoidCollision<'a>);

    impl Aof for Unbatched<'_> {
        fn domain(&self) -> &Domain {
            self.0.domain()
        }
        fn eval_point(&self, vals: &[f64]) -> f64 {
            self.0.eval_point(vals)
        }
        fn eval_corners(&self, course: [f64; 2], speed: [f64; 2]) -> [f64; 4] {
            self.0.eval_corners(course, speed)
        }
    }

    proptest::proptest! {
        /// The batched grid evaluation gives `eval_point`'s values bit for bit, on the
        /// whole-degree course axis (where the index is the table index) and on coarser
        /// or shifted ones (where it is not), runs of any length included.
        #[test]
        fn grid_batch_matches_eval_point(
            os in (-200.0f64..200.0, -200.0f64..200.0),
            cn in (-200.0f64..200.0, -200.0f64..200.0, 0.0f64..360.0, 0.0f64..4.0),
            pts in proptest::collection::vec((0u32..360, 0u32..21), 0..200),
            util in (0.0f64..60.0, 0.0f64..60.0),
            tol in 1.0f64..200.0,
            axis in 0usize..3,
        ) {
            let d: Domain = [
                "course:0:359:360 speed:0:4:21",
                "course:0:358:180 speed:0:4:21",
                "course:-90:269:360 speed:0.5:4.5:21",
            ][axis]
                .parse()
                .unwrap();
            let e = CpaEngine::new(os.0, os.1, cn.0, cn.1, cn.2, cn.3);
            let aof = AofAvoidCollision::new(&d, &e, tol, util.0, util.1);
            let top = d.dims()[0].max_index();
            let i0: Vec<u32> = pts.iter().map(|p| p.0.min(top)).collect();
            let i1: Vec<u32> = pts.iter().map(|p| p.1).collect();
            let mut got = vec![f64::NAN; pts.len()];
            aof.eval_grid2(&i0, &i1, &mut got);
            for k in 0..pts.len() {
                let want = aof.eval_point(&[d.dims()[0].value(i0[k]), d.dims()[1].value(i1[k])]);
                proptest::prop_assert_eq!(got[k].to_bits(), want.to_bits(), "point {}", k);
            }
        }

        /// A function built through the batched samples is the one built a box at a
        /// time, piece for piece and bit for bit (default and coarser pieces).
        #[test]
        fn batched_build_is_the_unbatched_build(
            os in (-200.0f64..200.0, -200.0f64..200.0),
            cn in (-200.0f64..200.0, -200.0f64..200.0, 0.0f64..360.0, 0.0f64..4.0),
            util in (0.0f64..60.0, 0.0f64..60.0),
            tol in 1.0f64..200.0,
            piece in 0usize..3,
        ) {
            let d = dom();
            let e = CpaEngine::new(os.0, os.1, cn.0, cn.1, cn.2, cn.3);
            let aof = AofAvoidCollision::new(&d, &e, tol, util.0, util.1);
            let create = [
                "uniform_piece=discrete@course:3,speed:3",
                "uniform_piece=discrete@course:7,speed:4",
                "uniform_piece=discrete@course:2,speed:21",
            ][piece];
            let fast = reflect(&aof, create, |_| {}, true).map(|r| r.0);
            let slow = reflect(&Unbatched(aof), create, |_| {}, true).map(|r| r.0);
            let (fast, slow) = (fast.unwrap(), slow.unwrap());
            proptest::prop_assert_eq!(fast.len(), slow.len());
            for i in 0..fast.len() {
                let (a, b) = (fast.piece(i), slow.piece(i));
                proptest::prop_assert_eq!(a.lo, b.lo);
                proptest::prop_assert_eq!(a.hi, b.hi);
                let bits = |p: &crate::ivp::PieceRef<'_>| {
                    p.slopes.iter().chain([&p.intercept]).map(|x| x.to_bits()).collect::<Vec<_>>()
                };
                proptest::prop_assert_eq!(bits(&a), bits(&b), "piece {}", i);
            }
        }
    }

    fn build(lines: &[(&str, &str)], spawnable: bool) -> (AvoidCollision, BehaviorCore) {
        let mut ac = AvoidCollision::new();
        let mut c = BehaviorCore::new("BHV_AvoidCollision", &dom(), &["course", "speed"]);
        c.us = "abe".into();
        c.spawnable = spawnable;
        for (p, v) in [("name", "avd_"), ("contact", "ben")].iter().chain(lines) {
            if !matches!(c.set_generic(p, v), Ok(true)) {
                assert!(ac.set_param(&mut c, p, v), "{p}={v}");
            }
        }
        ac.on_set_param_complete(&mut c);
        ac.on_helm_start(&mut c);
        (ac, c)
    }

    /// Runs one running iteration with ownship at the origin heading north at 2 m/s and
    /// the contact report `cn`.
    fn run(
        ac: &mut AvoidCollision,
        core: &mut BehaviorCore,
        now: f64,
        cn: &str,
    ) -> Option<IvpFunction> {
        let mut info = InfoBuffer::new(now);
        for (v, x) in [
            ("NAV_X", 0.0),
            ("NAV_Y", 0.0),
            ("NAV_HEADING", 0.0),
            ("NAV_SPEED", 2.0),
        ] {
            info.set_double(v, x, now);
        }
        let mut led = ContactLedger::new();
        led.process(cn, "abe", now).unwrap();
        let d = dom();
        let ctx = BhvCtx {
            info: &info,
            helm_domain: &d,
            now,
            iteration: 1,
            contacts: &led,
        };
        core.posts.clear();
        ac.on_every_state(core, &ctx, RunState::Running);
        ac.on_run_state(core, &ctx)
    }

    fn val(f: &IvpFunction, course: u32, speed_ix: u32) -> f64 {
        f.eval(&[course, speed_ix]).unwrap()
    }

    #[test]
    fn alert_request_from_a_template() {
        let (_, c) = build(
            &[
                ("updates", "CONTACT_INFO"),
                ("pwt_outer_dist", "80"),
                ("completed_dist", "85"),
            ],
            true,
        );
        assert_eq!(
            c.start_msgs[0].value,
            Value::Str(
                "id=avd_, on_flag=CONTACT_INFO=name=$[VNAME] # contact=$[VNAME],alert_range=80, cpa_range=85"
                    .into()
            )
        );
        let (_, c) = build(
            &[("updates", "CONTACT_INFO"), ("no_alert_request", "true")],
            true,
        );
        assert!(c.start_msgs.is_empty());
        let (_, c) = build(&[("updates", "CONTACT_INFO")], false);
        assert!(c.start_msgs.is_empty(), "not a template");
        // completed_dist is raised to pwt_outer_dist.
        let (ac, _) = build(&[("pwt_outer_dist", "600")], false);
        assert_eq!(ac.completed_dist, 600.0);
    }

    #[test]
    fn relevance_grades_and_is_not_clipped() {
        let (ac, _) = build(
            &[
                ("pwt_outer_dist", "100"),
                ("pwt_inner_dist", "50"),
                ("pwt_grade", "linear"),
            ],
            false,
        );
        assert_eq!(ac.relevance_at(100.0), 0.0);
        assert_eq!(ac.relevance_at(75.0), 0.5);
        assert_eq!(ac.relevance_at(50.0), 1.0);
        assert_eq!(ac.relevance_at(25.0), 1.5, "quirk §14.13");
        let (ac, _) = build(
            &[("pwt_outer_dist", "100"), ("pwt_inner_dist", "50")],
            false,
        );
        assert!(
            (ac.relevance_at(75.0) - 0.5f64.powf(1.5)).abs() < 1e-12,
            "quasi default"
        );
        let (mut ac, mut c) = build(&[], false);
        assert!(!ac.set_param(&mut c, "pwt_grade", "cubic"));
        assert!(ac.set_param(&mut c, "pwt_inner_dist", "300"));
        assert_eq!(ac.pwt_outer_dist, 300.0, "outer raised to inner");
    }

    #[test]
    fn head_on_function_prefers_turning_away() {
        // Contact 60 m ahead heading south at 2 m/s: head-on.
        let (mut ac, mut c) = build(
            &[("pwt_outer_dist", "100"), ("pwt_inner_dist", "20")],
            false,
        );
        let f = run(
            &mut ac,
            &mut c,
            1.0,
            "NAME=ben,X=0,Y=60,HDG=180,SPD=2,TIME=1",
        )
        .unwrap();
        let rel = ac.relevance_at(60.0);
        assert!((f.pwt() - 100.0 * rel).abs() < 1e-9);
        // Straight ahead at speed: collision course, the minimum utility.
        assert!(val(&f, 0, 10) < 1.0, "{}", val(&f, 0, 10));
        // Turning 90° to starboard at full speed clears the contact.
        assert!(val(&f, 90, 20) > 90.0, "{}", val(&f, 90, 20));
        assert!(val(&f, 270, 20) > 90.0);
        assert!(f.max_wt() <= 100.0 + 1e-9 && f.min_wt() >= -1e-9);
        // Out of range: no function.
        assert!(run(
            &mut ac,
            &mut c,
            2.0,
            "NAME=ben,X=0,Y=150,HDG=180,SPD=2,TIME=2"
        )
        .is_none());
        assert!(!c.completed);
    }

    #[test]
    fn build_info_layout_and_clear() {
        let cn = "NAME=ben,X=0,Y=60,HDG=180,SPD=2,TIME=1";
        let lines = [("pwt_outer_dist", "100"), ("pwt_inner_dist", "20")];
        // The default layout: 3×3 pieces over 360×21 points.
        let (mut ac, mut c) = build(&lines, false);
        assert_eq!(run(&mut ac, &mut c, 1.0, cn).unwrap().len(), 120 * 7);
        // A user's uniform_piece alone does not override the default one...
        let mut l = lines.to_vec();
        l.push(("build_info", "uniform_piece=discrete@course:6,speed:3"));
        let (mut ac, mut c) = build(&l, false);
        assert_eq!(run(&mut ac, &mut c, 1.0, cn).unwrap().len(), 120 * 7);
        // ...but after a clear it is the layout.
        l.insert(2, ("build_info", "clear"));
        let (mut ac, mut c) = build(&l, false);
        assert_eq!(run(&mut ac, &mut c, 1.0, cn).unwrap().len(), 60 * 7);
    }

    #[test]
    fn completes_beyond_range_or_filter() {
        let (mut ac, mut c) = build(
            &[
                ("pwt_outer_dist", "50"),
                ("completed_dist", "60"),
                ("endflag", "DONE = $[CN_NAME]"),
            ],
            false,
        );
        assert!(run(&mut ac, &mut c, 1.0, "NAME=ben,X=0,Y=65,HDG=0,SPD=2,TIME=1").is_none());
        assert!(!c.completed, "65 < 1.1 x 60");
        assert!(run(
            &mut ac,
            &mut c,
            2.0,
            "NAME=ben,X=0,Y=66.5,HDG=0,SPD=2,TIME=2"
        )
        .is_none());
        assert!(c.completed);
        assert!(c
            .posts
            .iter()
            .any(|p| p.var == "DONE" && p.value == Value::Str("ben".into())));
        assert_eq!(ac.post_mortem(), "rng=66.5#bng=0");
        let (mut ac, mut c) = build(
            &[("match_type", "kayak"), ("exit_on_filter_vtype", "true")],
            false,
        );
        assert!(run(
            &mut ac,
            &mut c,
            1.0,
            "NAME=ben,X=0,Y=65,HDG=0,SPD=2,TIME=1,TYPE=ship"
        )
        .is_none());
        assert!(c.completed, "type filter no longer holds");
    }

    #[test]
    fn per_contact_posts_and_close_range_min_util() {
        let (mut ac, mut c) = build(
            &[
                ("post_per_contact_info", "true"),
                ("min_util_cpa_dist", "10"),
            ],
            false,
        );
        let f = run(&mut ac, &mut c, 1.0, "NAME=ben,X=6,Y=0,HDG=0,SPD=0,TIME=1").unwrap();
        let get = |v: &str| c.posts.iter().find(|p| p.var == v).map(|p| p.value.clone());
        assert_eq!(get("RANGE_AVD_BEN"), Some(Value::Double(6.0)));
        assert_eq!(get("CLSG_SPD_AVD_BEN"), Some(Value::Double(0.0)));
        // Closer than min_util: the collision distance becomes range/2 = 3, so moving
        // away (west) keeps the full utility and moving into the contact does not.
        assert!(val(&f, 270, 10) > val(&f, 90, 10));
    }
}
