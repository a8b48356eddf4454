//! BHV_AvdColregsV22: COLREGS-aware avoidance of one contact (spec §8.7; MOOS-IvP
//! `BHV_AvdColregsV22`).
//!
//! A contact behaviour ([`super::contact_base`]) and a constraint over course and
//! speed, normally a spawn template: with `updates` and `templating = spawn` it posts
//! a `BCM_ALERT_REQUEST` at helm start (alert range `pwt_outer_dist`, CPA range
//! `completed_dist`) and the contact manager's `name=<c> # contact=<c>` spawns
//! `<prefix><c>` (m2_berta's `avdcol_ben`).
//!
//! Each running iteration: refresh the contact state (twice, as the reference does,
//! so the "contact crossed ownship's bow line" test is always false, §8.7.8 item 1),
//! complete when the filters fail or the range reaches 1.1 × `completed_dist`, keep
//! a 5-s contact heading history, classify the encounter
//! ([`super::avd_colregs::modes`]), compute the relevance (0 beyond `pwt_outer_dist`,
//! 1 inside `pwt_inner_dist`, graded and clipped between) and build the mode's
//! objective ([`super::avd_colregs::aof`]): head-on R14, overtaking R13, give-way R16,
//! stand-on a hold-course-and-speed ZAIC (CPA in extremis), cpa AOF_CPA. The weight
//! is relevance × priority; the function is normalised to 0..100.
//!
//! Posts (with `post_per_contact_info`, `<CN>` the contact upper-case):
//! `COL22_RELEVANCE_<CN>`, `COL22_AVOID_MODE_<CN>`, the status set
//! (`CN_FORE_OF_OS_`, `CN_PORT_OF_OS__` (sic), `CN_CROSSED_OS_PORT_STAR_`,
//! `AVDCOL_RANGE_`, `COLREGS_AVOID_MODE_`, `COLREGS_SUMMARY_`, `COLREGS_AVOID_IX_`,
//! `COLREGS_AVOID_PWT_`, `COLREGS_CONTACT_HDG_`), `XCN_BOW_DIST_`,
//! `XCN_BOW_TURN_GAP_`; `HEADON_DEBUG_<OWNSHIP>`; the bearing line. Macros:
//! `AVD_MODE`, `AVD_SMODE`, `APWT`, `MODE_ID`, `FULL_MODE` and the contact macros.
//! Completion post-mortems: `filtera|b|c` / `rng1p1a|b|c` + `#rng=..#bng=..`.
//!
//! Not built (documented in helm/QUIRKS.md): the RefineryCPA plateau boxes of
//! `use_refinery` (accepted; the spec leaves their construction open), the
//! plateau/validity diagnostics (`check_plateaus`, `check_validity`, accepted). The
//! velocity filter's factor is fixed knowingly ([`super::avd_colregs::velocity_filter`]).

use std::collections::VecDeque;

use super::avd_colregs::aof::{self, AofCpa, AofR13, AofR14, AofR16, InitError};
use super::avd_colregs::modes::{self, Mode, ModeParams, ModeState, Situation, Submode};
use super::avd_colregs::velocity_filter::VelocityFilter;
use super::avoid_collision::{set_max_of_pair, set_min_of_pair, Grade};
use super::contact_base::ContactBase;
use super::reflect::{build_info, reflect};
use super::{parse_bool, parse_num, Behavior, BehaviorCore, BhvCtx, BhvPost, RunState};
use crate::build::Aof;
use crate::geometry::angle::{angle360, deg_to_rad};
use crate::ivp::IvpFunction;
use crate::logic::macros::format_double;
use crate::logic::Value;

/// The default Reflector settings (constructor order; the second is prepended).
const BUILD_DEFAULTS: [&str; 2] = [
    "uniform_piece=discrete@course:3,speed:3",
    "uniform_grid=course:9,speed:6",
];

/// How long the contact heading history reaches back, s.
const MEMORY_TIME: f64 = 5.0;
/// The shortest history span that gives a turn rate, s.
const TURN_RATE_MIN_SECS: f64 = 4.0;

/// BHV_AvdColregsV22.
#[derive(Debug, Clone)]
pub struct AvdColregsV22 {
    /// The contact state.
    pub base: ContactBase,
    pwt_outer_dist: f64,
    pwt_inner_dist: f64,
    completed_dist: f64,
    min_util_cpa_dist: f64,
    max_util_cpa_dist: f64,
    giveway_bow_dist: f64,
    turn_radius: f64,
    grade: Grade,
    headon_only: bool,
    vfilter: Option<VelocityFilter>,
    pts_port_turns_ok: bool,
    use_refinery: bool,
    post_status_info_on_idle: bool,
    no_alert_request: bool,
    contact_type_required: String,
    check_plateaus: bool,
    check_validity: bool,
    pcheck_thresh: f64,
    verbose: bool,
    // Run state.
    modes: ModeState,
    iterations: u64,
    crossed: bool,
    cn_headings: VecDeque<(f64, f64)>,
    actual_pwt: f64,
    osh_orig: f64,
    spd_orig: f64,
    standon_set: bool,
    mode_start_time: f64,
    submode_start_time: f64,
    post_mortem: String,
}

impl Default for AvdColregsV22 {
    fn default() -> Self {
        Self::new()
    }
}

impl AvdColregsV22 {
    /// Defaults of §8.7.1.
    pub fn new() -> Self {
        AvdColregsV22 {
            base: ContactBase::new(120.0),
            pwt_outer_dist: 100.0,
            pwt_inner_dist: 90.0,
            completed_dist: 100.0,
            min_util_cpa_dist: 10.0,
            max_util_cpa_dist: 75.0,
            giveway_bow_dist: -1.0,
            turn_radius: 0.0,
            grade: Grade::Linear,
            headon_only: false,
            vfilter: None,
            pts_port_turns_ok: true,
            use_refinery: false,
            post_status_info_on_idle: false,
            no_alert_request: false,
            contact_type_required: String::new(),
            check_plateaus: false,
            check_validity: false,
            pcheck_thresh: 0.001,
            verbose: false,
            modes: ModeState::default(),
            iterations: 0,
            crossed: false,
            cn_headings: VecDeque::new(),
            actual_pwt: 0.0,
            osh_orig: 0.0,
            spd_orig: 0.0,
            standon_set: false,
            mode_start_time: 0.0,
            submode_start_time: 0.0,
            post_mortem: String::new(),
        }
    }

    /// The current mode and submode.
    pub fn mode(&self) -> (Mode, Submode) {
        (self.modes.mode, self.modes.sub)
    }

    /// The weight of the last function built (0 before the first).
    pub fn actual_pwt(&self) -> f64 {
        self.actual_pwt
    }

    /// The relevance at `range` (§8.7.5): 0 at `range ≥ pwt_outer_dist`, 1 at
    /// `range ≤ pwt_inner_dist`, graded and clipped between.
    pub fn relevance_at(&self, range: f64) -> f64 {
        let (outer, inner) = (self.pwt_outer_dist, self.pwt_inner_dist);
        if range >= outer {
            return 0.0;
        }
        if range <= inner {
            return 1.0;
        }
        let p = ((outer - range) / (outer - inner)).clamp(0.0, 1.0);
        self.grade.apply(p).clamp(0.0, 1.0)
    }

    fn mode_params(&self) -> ModeParams {
        ModeParams {
            outer: self.pwt_outer_dist,
            min_util: self.min_util_cpa_dist,
            max_util: self.max_util_cpa_dist,
            giveway_bow_dist: self.giveway_bow_dist,
        }
    }

    fn full_mode(&self) -> String {
        format!("{}:{}", self.modes.mode.as_str(), self.modes.sub.as_str())
    }

    /// "raise completed_dist to pwt_outer_dist if smaller" (only some parameters end
    /// with it, §8.7.1 interplay quirk).
    fn raise_completed(&mut self) {
        if self.completed_dist < self.pwt_outer_dist {
            self.completed_dist = self.pwt_outer_dist;
        }
    }

    /// Sets the forced mode (and resets the submode), validated as the reference's
    /// `resetAvoidModes`.
    fn force_mode(&mut self, mode: &str, sub: &str) -> bool {
        let Some(m) = Mode::parse_forced(mode) else {
            return false;
        };
        let Some(s) = Submode::parse_for(m, sub) else {
            return false;
        };
        self.modes = ModeState { mode: m, sub: s };
        true
    }

    /// Completes with post-mortem `<tag>#rng=..#bng=..`.
    fn complete(&mut self, core: &mut BehaviorCore, ctx: &BhvCtx, tag: &str) {
        if self.post_mortem.is_empty() {
            self.post_mortem = format!("{tag}#{}", self.base.post_mortem());
        }
        let me = &*self;
        core.set_complete(ctx.info, &|n| me.macro_value(n));
    }

    /// The filter and range completion tests (both run; each completion posts the
    /// endflags). Returns whether the behaviour completed.
    fn completion_tests(&mut self, core: &mut BehaviorCore, ctx: &BhvCtx, suffix: char) -> bool {
        let mut done = false;
        if !self.base.filter_check_holds() {
            self.complete(core, ctx, &format!("filter{suffix}"));
            done = true;
        }
        if self.base.range >= self.completed_dist * 1.1 {
            self.complete(core, ctx, &format!("rng1p1{suffix}"));
            done = true;
        }
        done
    }

    /// The turn gap of the give-way bow/stern choice: the distance from ownship's
    /// starboard turn circle (radius `turn_radius`) to the contact's track line.
    fn turn_gap(&self) -> f64 {
        let (os, cn) = (self.base.os, &self.base.cn);
        let r = self.turn_radius;
        let (cx, cy) = if r > 0.0 {
            crate::geometry::angle::project_point(angle360(os.h + 90.0), r, os.x, os.y)
        } else {
            (os.x, os.y)
        };
        // Distance from (cx, cy) to the infinite line through the contact along ch.
        let (ux, uy) = (deg_to_rad(cn.h).sin(), deg_to_rad(cn.h).cos());
        let d = ((cx - cn.x) * uy - (cy - cn.y) * ux).abs();
        (d - r).max(0.0)
    }

    /// `speedInHeading(osh, osv, cnh)`: ownship's speed along the contact's heading
    /// (exactly 0 at 90° apart).
    fn os_spd_in_cn_hdg(&self) -> f64 {
        let (os, cn) = (self.base.os, &self.base.cn);
        let d = angle360(os.h - cn.h);
        if d == 90.0 || d == 270.0 {
            0.0
        } else {
            os.v * deg_to_rad(d).cos()
        }
    }

    fn add_heading(&mut self, h: f64, now: f64) {
        self.cn_headings.push_back((h, now));
        while let Some(&(_, t)) = self.cn_headings.front() {
            if now - t < MEMORY_TIME {
                break;
            }
            self.cn_headings.pop_front();
        }
    }

    /// Mode determination and what follows it (§8.7.4, after the checks).
    fn update_avoid_mode(&mut self, core: &mut BehaviorCore, now: f64) {
        let prev = self.modes;
        let situation = Situation {
            st: &self.base.state,
            crossed: self.crossed,
            turn_gap: self.turn_gap(),
            os_spd_in_cn_hdg: self.os_spd_in_cn_hdg(),
            cn_turn_rate: modes::heading_rate(&self.cn_headings, TURN_RATE_MIN_SECS),
        };
        let params = self.mode_params();
        let notes = self.modes.update(&params, &situation);
        let per_contact = self.base.post_per_contact_info;
        for reason in &notes.headon {
            let var = format!("HEADON_DEBUG_{}", core.us.to_uppercase());
            core.post(&var, format!("contact={},{reason}", self.base.contact));
        }
        if per_contact {
            if let Some(d) = notes.xcn_bow_dist {
                core.post(&self.base.per_contact("XCN_BOW_DIST_"), d);
            }
            if let Some(g) = notes.xcn_bow_turn_gap {
                core.post(&self.base.per_contact("XCN_BOW_TURN_GAP_"), g);
            }
        }
        if prev.mode != self.modes.mode {
            self.mode_start_time = now;
        }
        if prev != self.modes {
            self.submode_start_time = now;
        }
        let stand = |m: Mode| matches!(m, Mode::StandOn | Mode::StandOnOt);
        if !stand(prev.mode) && stand(self.modes.mode) {
            if !self.standon_set {
                self.osh_orig = self.base.os.h;
                self.spd_orig = self.base.os.v;
                self.standon_set = true;
            }
        } else {
            self.standon_set = false;
        }
        if self.headon_only
            && matches!(
                self.modes.mode,
                Mode::Overtaking | Mode::GiveWay | Mode::StandOnOt | Mode::StandOn
            )
        {
            self.modes = ModeState {
                mode: Mode::Cpa,
                sub: Submode::None,
            };
        }
    }

    /// The objective of the current mode (None for mode none). An AOF that cannot
    /// be initialised is a `BHV_ERROR`, as in the reference.
    fn build(&self, core: &mut BehaviorCore, min_util: f64, max_util: f64) -> Option<IvpFunction> {
        let r = self.base.range;
        let c = if r <= min_util { r / 2.0 } else { min_util };
        let a = max_util;
        let e = &self.base.engine;
        let dom = core.domain.clone();
        let tol = self.base.time_on_leg;
        let (os, cn) = (self.base.os, &self.base.cn);
        let result: Result<IvpFunction, String> = match self.modes.mode {
            Mode::HeadOn => AofR14::new(&dom, e, (os.x, os.y), (cn.x, cn.y), cn.v, tol, c, a)
                .map_err(err)
                .and_then(|f| self.reflect(core, &f)),
            Mode::Overtaking => AofR13::new(&dom, e, tol, c, a, self.modes.sub.as_str())
                .map_err(err)
                .and_then(|f| self.reflect(core, &f)),
            Mode::GiveWay => AofR16::new(
                &dom,
                e,
                os.h,
                c,
                a,
                self.modes.sub.as_str(),
                self.pts_port_turns_ok,
            )
            .map_err(|e| format!("Unable to init AOF_R16:{}", e.aof))
            .and_then(|f| self.reflect(core, &f)),
            Mode::StandOn | Mode::StandOnOt if self.modes.sub == Submode::InExtremis => {
                self.build_cpa(core, c, a)
            }
            Mode::StandOn | Mode::StandOnOt => {
                match aof::stand_on(core, self.osh_orig, self.spd_orig) {
                    Ok(f) => Ok(f),
                    Err(w) => {
                        core.post_wmessage(w);
                        return None;
                    }
                }
            }
            Mode::Cpa => self.build_cpa(core, c, a),
            Mode::None | Mode::Complete => return None,
        };
        match result {
            Ok(f) => Some(f),
            Err(msg) => {
                core.post_emessage(&msg);
                None
            }
        }
    }

    fn build_cpa(&self, core: &BehaviorCore, c: f64, a: f64) -> Result<IvpFunction, String> {
        let dom = core.domain.clone();
        let f = AofCpa::new(&dom, &self.base.engine, c, a)
            .map_err(|_| "Unable to init AOF_AvoidCollision.".to_string())?;
        self.reflect(core, &f)
    }

    fn reflect(&self, core: &BehaviorCore, f: &dyn Aof) -> Result<IvpFunction, String> {
        let create = build_info(core, &BUILD_DEFAULTS);
        reflect(f, &create, |_| {}, true).map(|(f, _)| f)
    }

    /// `postStatusInfo` (per-contact info only).
    fn post_status(&self, core: &mut BehaviorCore) {
        if !self.base.post_per_contact_info {
            return;
        }
        let b = &self.base;
        let st = &b.state;
        let flag = |x: bool| if x { 1.0 } else { 0.0 };
        core.post(&b.per_contact("CN_FORE_OF_OS_"), flag(st.cn_fore_of_os));
        core.post(&b.per_contact("CN_PORT_OF_OS__"), flag(st.cn_port_of_os));
        core.post(
            &b.per_contact("CN_CROSSED_OS_PORT_STAR_"),
            flag(self.crossed),
        );
        core.post(&b.per_contact("AVDCOL_RANGE_"), b.range);
        let (m, s) = (self.modes.mode, self.modes.sub);
        let full = if s == Submode::None {
            m.as_str().to_string()
        } else {
            format!("{}:{}", m.as_str(), s.as_str())
        };
        core.post(&b.per_contact("COLREGS_AVOID_MODE_"), full);
        core.post(
            &b.per_contact("COLREGS_SUMMARY_"),
            format!("mode={}:{}", m.as_str(), s.as_str()),
        );
        core.post_repeatable(
            &b.per_contact("COLREGS_AVOID_IX_"),
            f64::from(modes::mode_id(m, s)),
        );
        core.post_repeatable(&b.per_contact("COLREGS_AVOID_PWT_"), self.actual_pwt);
        core.post(&b.per_contact("COLREGS_CONTACT_HDG_"), b.cn.h);
    }
}

fn err(e: InitError) -> String {
    e.to_string()
}

impl Behavior for AvdColregsV22 {
    fn kind(&self) -> &'static str {
        "BHV_AvdColregsV22"
    }
    fn sub_domain_vars(&self) -> &'static [&'static str] {
        &["course", "speed"]
    }
    fn info_vars(&self) -> &'static [&'static str] {
        &["NAV_X", "NAV_Y", "NAV_SPEED", "NAV_HEADING"]
    }
    fn is_constraint(&self) -> bool {
        true
    }

    fn set_param(&mut self, _core: &mut BehaviorCore, param: &str, value: &str) -> bool {
        let v = value.trim();
        if let Some(ok) = self.base.set_param(param, v) {
            return ok;
        }
        let non_neg = parse_num(v).filter(|d| *d >= 0.0);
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
            "completed_dist" => match non_neg {
                Some(d) => {
                    self.completed_dist = d;
                    self.pwt_outer_dist = self.pwt_outer_dist.min(d);
                    self.pwt_inner_dist = self.pwt_inner_dist.min(d);
                    self.raise_completed();
                    true
                }
                None => false,
            },
            "giveway_bow_dist" => match non_neg {
                Some(d) => {
                    let hi = 2.0 * self.max_util_cpa_dist;
                    self.giveway_bow_dist = d.max(self.min_util_cpa_dist).min(hi);
                    self.raise_completed();
                    true
                }
                None => false,
            },
            "turn_radius" => match non_neg {
                Some(d) => {
                    self.turn_radius = d;
                    self.raise_completed();
                    true
                }
                None => false,
            },
            "eval_tol" => match parse_num(v) {
                Some(t) if (5.0..=300.0).contains(&t) => {
                    self.base.time_on_leg = t;
                    true
                }
                _ => false,
            },
            "avoid_mode" => self.force_mode(&v.to_ascii_lowercase(), "none"),
            "avoid_submode" => {
                let m = self.modes.mode.as_str();
                self.force_mode(m, &v.to_ascii_lowercase())
            }
            "velocity_filter" => match VelocityFilter::parse(v) {
                Some(f) => {
                    self.vfilter = Some(f);
                    true
                }
                None => false,
            },
            "pwt_grade" => match Grade::parse(v) {
                Some(g) => {
                    self.grade = g;
                    true
                }
                None => false,
            },
            "contact_type_required" if !v.is_empty() => {
                self.contact_type_required = v.to_lowercase();
                true
            }
            "headon_only" => boolean(&mut self.headon_only),
            "pts_port_turns_ok" => boolean(&mut self.pts_port_turns_ok),
            "use_refinery" => boolean(&mut self.use_refinery),
            "post_status_info_on_idle" => boolean(&mut self.post_status_info_on_idle),
            "no_alert_request" => boolean(&mut self.no_alert_request),
            "check_plateaus" => boolean(&mut self.check_plateaus),
            "check_validity" => boolean(&mut self.check_validity),
            "verbose" => boolean(&mut self.verbose),
            "pcheck_thresh" => match non_neg {
                Some(d) => {
                    self.pcheck_thresh = d;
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
                if self.base.update_ok {
                    self.completion_tests(core, ctx, 'b');
                }
            }
            _ => {}
        }
    }

    fn on_idle_state(&mut self, core: &mut BehaviorCore, ctx: &BhvCtx) {
        if !self.base.update_ok {
            return;
        }
        if self.post_status_info_on_idle {
            self.post_status(core);
        }
        self.completion_tests(core, ctx, 'a');
    }

    fn on_inactive_state(&mut self, core: &mut BehaviorCore, ctx: &BhvCtx) {
        self.base.post_bearing_line(core, ctx, false);
    }

    fn on_run_to_idle(&mut self, core: &mut BehaviorCore, ctx: &BhvCtx) {
        self.base.post_bearing_line(core, ctx, false);
    }

    fn on_complete_state(&mut self, core: &mut BehaviorCore, _ctx: &BhvCtx) {
        self.modes.mode = Mode::Complete;
        self.post_status(core);
    }

    fn on_run_state(&mut self, core: &mut BehaviorCore, ctx: &BhvCtx) -> Option<IvpFunction> {
        self.iterations += 1;
        let prev_cn_port_of_os = self.base.state.cn_port_of_os;
        if !self.base.update(core, ctx) {
            return None;
        }
        if let Some(f) = self.vfilter.as_mut() {
            f.set_speeds(self.base.os.v, self.base.cn.v);
        }
        // The state was refreshed in on_every_state with the same inputs, so this is
        // always false, as in the reference (§8.7.8 item 1).
        self.crossed = self.iterations > 1 && self.base.state.cn_port_of_os != prev_cn_port_of_os;
        if self.completion_tests(core, ctx, 'c') {
            return None;
        }
        self.add_heading(self.base.cn.h, ctx.now);
        self.update_avoid_mode(core, ctx.now);
        let relevance = self.relevance_at(self.base.range);
        let per_contact = self.base.post_per_contact_info;
        if per_contact {
            core.post(&self.base.per_contact("COL22_RELEVANCE_"), relevance);
        }
        let scale = self.vfilter.map_or(1.0, |f| f.factor());
        let (min_u, max_u) = (
            self.min_util_cpa_dist * scale,
            self.max_util_cpa_dist * scale,
        );
        let f = if relevance > 0.0 {
            self.build(core, min_u, max_u)
        } else {
            None
        };
        if per_contact {
            core.post(
                &self.base.per_contact("COL22_AVOID_MODE_"),
                self.modes.mode.as_str(),
            );
        }
        let f = f.map(|mut f| {
            self.actual_pwt = relevance * core.pwt;
            f.set_pwt(self.actual_pwt);
            f
        });
        self.post_status(core);
        if f.is_some() {
            self.base.post_bearing_line(core, ctx, true);
        }
        f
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
        match name {
            "AVD_MODE" => Some(self.modes.mode.as_str().to_string()),
            "AVD_SMODE" => Some(self.modes.sub.as_str().to_string()),
            "APWT" => Some(format_double(self.actual_pwt)),
            "MODE_ID" => Some(modes::mode_id(self.modes.mode, self.modes.sub).to_string()),
            "FULL_MODE" => Some(self.full_mode()),
            _ => self.base.macro_value(name),
        }
    }
}

/// `getInfo("full_avoid_mode")`: `mode#[submode]`.
pub fn full_avoid_mode(b: &AvdColregsV22) -> String {
    format!("{}#[{}]", b.modes.mode.as_str(), b.modes.sub.as_str())
}

/// `rng=<r>#bng=<b>` with 1 decimal, for tests.
#[cfg(test)]
fn rng_bng(r: f64, b: f64) -> String {
    use crate::geometry::fmt_num;
    format!("rng={}#bng={}", fmt_num(r, 1), fmt_num(b, 1))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::engine::ContactLedger;
    use crate::ivp::Domain;
    use crate::logic::InfoBuffer;

    fn dom() -> Domain {
        "course:0:359:360 speed:0:2:21".parse().unwrap()
    }

    /// m2_berta's configuration.
    const M2: &[(&str, &str)] = &[
        ("name", "avdcol_"),
        ("pwt", "150"),
        ("contact", "ben"),
        ("on_no_contact_ok", "true"),
        ("extrapolate", "true"),
        ("decay", "30,60"),
        ("can_disable", "true"),
        ("exit_on_filter_group", "true"),
        ("post_per_contact_info", "true"),
        ("use_refinery", "true"),
        ("pwt_outer_dist", "80"),
        ("pwt_inner_dist", "50"),
        ("completed_dist", "85"),
        ("min_util_cpa_dist", "10"),
        ("max_util_cpa_dist", "18"),
        ("pwt_grade", "linear"),
        (
            "bearing_line_config",
            "white:0, green:0.65, yellow:0.8, red:1.0",
        ),
    ];

    fn build(extra: &[(&str, &str)], spawnable: bool) -> (AvdColregsV22, BehaviorCore) {
        let mut b = AvdColregsV22::new();
        let mut c = BehaviorCore::new("BHV_AvdColregsV22", &dom(), &["course", "speed"]);
        c.us = "abe".into();
        c.spawnable = spawnable;
        for (p, v) in M2.iter().chain(extra) {
            if !matches!(c.set_generic(p, v), Ok(true)) {
                assert!(b.set_param(&mut c, p, v), "{p}={v}");
            }
        }
        b.on_set_param_complete(&mut c);
        b.on_helm_start(&mut c);
        (b, c)
    }

    /// One running iteration with ownship (x, y, h, v) and contact report `cn`.
    fn run(
        b: &mut AvdColregsV22,
        core: &mut BehaviorCore,
        now: f64,
        os: (f64, f64, f64, f64),
        cn: &str,
    ) -> Option<IvpFunction> {
        let mut info = InfoBuffer::new(now);
        for (v, x) in [
            ("NAV_X", os.0),
            ("NAV_Y", os.1),
            ("NAV_HEADING", os.2),
            ("NAV_SPEED", os.3),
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
            iteration: now as u64,
            contacts: &led,
        };
        core.posts.clear();
        b.on_every_state(core, &ctx, RunState::Running);
        b.on_run_state(core, &ctx)
    }

    fn post<'a>(c: &'a BehaviorCore, var: &str) -> Option<&'a Value> {
        c.posts
            .iter()
            .rev()
            .find(|p| p.var == var)
            .map(|p| &p.value)
    }

    #[test]
    fn m2_berta_parameters_and_alert_request() {
        let (b, c) = build(&[("updates", "CONTACT_INFO")], true);
        assert_eq!(
            (b.pwt_outer_dist, b.pwt_inner_dist, b.completed_dist),
            (80.0, 50.0, 85.0)
        );
        assert_eq!(
            c.start_msgs[0].value,
            Value::Str(
                "id=avdcol_, on_flag=CONTACT_INFO=name=$[VNAME] # contact=$[VNAME],alert_range=80, cpa_range=85"
                    .into()
            )
        );
        assert!(b.is_constraint());
        let (mut b, mut c) = build(&[], false);
        assert!(!b.set_param(&mut c, "eval_tol", "2"));
        assert!(b.set_param(&mut c, "eval_tol", "60"));
        assert!(!b.set_param(&mut c, "avoid_mode", "bogus"));
        assert!(b.set_param(&mut c, "avoid_mode", "giveway"));
        assert!(!b.set_param(&mut c, "avoid_submode", "port"));
        assert!(b.set_param(&mut c, "avoid_submode", "bow"));
        assert_eq!(full_avoid_mode(&b), "giveway#[bow]");
        assert!(b.set_param(&mut c, "giveway_bow_dist", "100"));
        assert_eq!(b.giveway_bow_dist, 36.0, "clamped to 2·max_util");
        assert!(b.set_param(&mut c, "velocity_filter", "min_spd=0.5,max_spd=1,pct=50"));
        assert!(!b.set_param(&mut c, "velocity_filter", "min_spd=0.5"));
    }

    #[test]
    fn relevance_is_clipped() {
        let (b, _) = build(&[], false);
        assert_eq!(b.relevance_at(80.0), 0.0);
        assert_eq!(b.relevance_at(65.0), 0.5);
        assert_eq!(
            b.relevance_at(20.0),
            1.0,
            "clipped inside the inner distance"
        );
    }

    #[test]
    fn head_on_posts_macros_and_function() {
        let (mut b, mut c) = build(&[], false);
        let f = run(
            &mut b,
            &mut c,
            10.0,
            (0.0, 0.0, 0.0, 2.0),
            "NAME=ben,X=1,Y=60,HDG=180,SPD=2,TIME=10,TYPE=kayak",
        )
        .expect("a function");
        assert_eq!(b.mode(), (Mode::HeadOn, Submode::None));
        assert!((f.pwt() - 150.0 * b.relevance_at(b.base.range)).abs() < 1e-9);
        assert_eq!(
            post(&c, "HEADON_DEBUG_ABE"),
            Some(&Value::Str("contact=ben,entered head-on mode".into()))
        );
        assert_eq!(
            post(&c, "COL22_AVOID_MODE_BEN"),
            Some(&Value::Str("headon".into()))
        );
        assert_eq!(post(&c, "COLREGS_AVOID_IX_BEN"), Some(&Value::Double(10.0)));
        assert_eq!(b.macro_value("FULL_MODE").as_deref(), Some("headon:none"));
        assert_eq!(b.macro_value("MODE_ID").as_deref(), Some("10"));
        assert_eq!(b.macro_value("APWT"), Some(format_double(f.pwt())));
        // Starboard turns beat port turns and holding course.
        let v = |crs: u32| f.eval(&[crs, 20]).unwrap();
        assert!(
            v(60) > v(300) && v(60) > v(0),
            "{} {} {}",
            v(60),
            v(300),
            v(0)
        );
    }

    #[test]
    fn completes_beyond_range_with_post_mortem() {
        let (mut b, mut c) = build(&[("endflag", "GONE = $[CN_NAME]")], false);
        assert!(run(
            &mut b,
            &mut c,
            1.0,
            (0.0, 0.0, 0.0, 2.0),
            "NAME=ben,X=0,Y=94,HDG=0,SPD=2,TIME=1"
        )
        .is_none());
        assert!(c.completed);
        assert_eq!(b.post_mortem(), format!("rng1p1c#{}", rng_bng(94.0, 0.0)));
        assert_eq!(post(&c, "GONE"), Some(&Value::Str("ben".into())));
    }

    #[test]
    fn stand_on_holds_course_and_speed_until_in_extremis() {
        let (mut b, mut c) = build(&[], false);
        // Contact on the port bow crossing from port to starboard.
        let f = run(
            &mut b,
            &mut c,
            1.0,
            (0.0, 0.0, 30.0, 1.5),
            "NAME=ben,X=-30,Y=40,HDG=100,SPD=1.5,TIME=1",
        )
        .expect("a function");
        assert_eq!(b.mode().0, Mode::StandOn);
        // The peak is at the held course and speed.
        let best = (0..360u32)
            .flat_map(|h| (0..21u32).map(move |s| (h, s)))
            .max_by(|x, y| {
                f.eval(&[x.0, x.1])
                    .unwrap()
                    .total_cmp(&f.eval(&[y.0, y.1]).unwrap())
            })
            .unwrap();
        assert_eq!(best, (30, 15));
        // Later, on a new heading, the held values stay the original ones.
        let f = run(
            &mut b,
            &mut c,
            2.0,
            (0.0, 2.0, 45.0, 1.0),
            "NAME=ben,X=-28,Y=40,HDG=100,SPD=1.5,TIME=2",
        )
        .unwrap();
        assert_eq!(b.mode().0, Mode::StandOn);
        assert!(f.eval(&[30, 15]).unwrap() > f.eval(&[45, 10]).unwrap());
        // Very close on a collision course: in extremis, plain CPA avoidance.
        let f = run(
            &mut b,
            &mut c,
            3.0,
            (0.0, 0.0, 0.0, 1.5),
            "NAME=ben,X=-8,Y=8,HDG=90,SPD=1.5,TIME=3",
        )
        .unwrap();
        assert_eq!(b.mode(), (Mode::StandOn, Submode::InExtremis));
        assert!(f.eval(&[0, 15]).unwrap() < f.eval(&[180, 15]).unwrap());
    }

    #[test]
    fn headon_only_turns_give_way_into_cpa() {
        let (mut b, mut c) = build(&[("headon_only", "true")], false);
        run(
            &mut b,
            &mut c,
            1.0,
            (0.0, 0.0, 0.0, 2.0),
            "NAME=ben,X=35,Y=35,HDG=270,SPD=2,TIME=1",
        );
        assert_eq!(b.mode(), (Mode::Cpa, Submode::None));
    }
}
