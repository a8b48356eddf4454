//! The state every contact behaviour shares (MOOS-IvP `IvPContactBehavior`, spec §5.4,
//! §8.7.2, §8.12): the contact parameters, ownship and contact pose from the InfoBuffer
//! and the helm's contact ledger (§4.13), the CPA engines in both directions, the
//! derived relative state and its short history, contact flags, contact macros,
//! filters, the bearing line and the contact manager alert request.
//!
//! A behaviour embeds a [`ContactBase`], offers each parameter to
//! [`ContactBase::set_param`] after its own, and calls [`ContactBase::update`] once per
//! iteration (normally from `on_every_state`), which refreshes:
//! * ownship `NAV_X/Y/HEADING/SPEED` (missing ⇒ `BHV_ERROR`);
//! * the contact from the ledger (missing ⇒ warning `<c> x/y/heading/speed info not
//!   found`, or an error with `on_no_contact_ok = false`);
//! * [`CpaEngine`]s *E* (ownship relative to the contact) and *Rv* (roles swapped);
//! * the [`ContactState`]: range, bearings, sides, rates, passing and crossing tests at
//!   the current headings and speeds, the current CPA over 120 s; the previous state
//!   goes to a 5-deep history, which the contact flags (`cnflag`, §5.5) read.
//!
//! Extrapolation: `extrapolate` and `decay` are accepted and validated, and the
//! extrapolator tracks the report's age on the helm clock for
//! [`ContactBase::decay_maxed`] (BHV_Trail's stale-contact test). The contact's
//! *position* is the last reported one: the reference compiles the behaviour-level
//! extrapolation out and the helm's ledger does not extrapolate by default (§8.7.1), so
//! missions that say `extrapolate = true` (m2_berta) see the reported positions, as in
//! the reference.
//!
//! Colours in `bearing_line_config` are accepted when they are words (letters, digits,
//! `_`), not numbers, or `hex:` values; the reference checks a colour table instead.

use std::collections::VecDeque;

use super::{parse_bool, parse_num, BehaviorCore, BhvCtx};
use crate::contacts::cpa_engine::rel_bearing;
use crate::contacts::{CpaEngine, ExFilterSet, LinearExtrapolator};
use crate::engine::ContactRecord;
use crate::geometry::{fmt_num, XYSegList};
use crate::logic::macros::format_double;
use crate::logic::{FlagSpec, PostTag, Value};

/// How many previous contact states are kept.
pub const HISTORY: usize = 5;

/// The relative state of ownship and the contact at one update (MOOS-IvP
/// `ContactState`). `os_*_of_cn` place ownship relative to the contact, `cn_*_of_os`
/// the contact relative to ownship.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct ContactState {
    /// Helm iteration of the update.
    pub helm_iter: u64,
    /// Report time of the contact.
    pub cnutc: f64,
    /// Range, m.
    pub range: f64,
    /// Bearing of the contact relative to ownship's heading.
    pub os_cn_rel_bng: f64,
    /// Bearing of ownship relative to the contact's heading (contact angle).
    pub cn_os_rel_bng: f64,
    /// Compass bearing from ownship to the contact.
    pub os_cn_abs_bng: f64,
    /// Rate of closure at the current heading and speed (positive = closing).
    pub rate_of_closure: f64,
    /// Bearing rate from ownship (deg/s).
    pub bearing_rate: f64,
    /// Bearing rate seen from the contact (deg/s).
    pub contact_rate: f64,
    /// The contact's speed toward ownship.
    pub cn_spd_in_os_pos: f64,
    /// γ: ownship's distance from the contact's track line.
    pub range_gamma: f64,
    /// ε: ownship's distance from the contact's beam line.
    pub range_epsilon: f64,
    /// Ownship is ahead of the contact's beam.
    pub os_fore_of_cn: bool,
    /// Ownship is behind the contact's beam.
    pub os_aft_of_cn: bool,
    /// Ownship is on the contact's port side.
    pub os_port_of_cn: bool,
    /// Ownship is on the contact's starboard side.
    pub os_star_of_cn: bool,
    /// The contact is ahead of ownship's beam.
    pub cn_fore_of_os: bool,
    /// The contact is behind ownship's beam.
    pub cn_aft_of_os: bool,
    /// The contact is on ownship's port side.
    pub cn_port_of_os: bool,
    /// The contact is on ownship's starboard side.
    pub cn_star_of_os: bool,
    /// Ownship will cross the contact's beam.
    pub os_passes_cn: bool,
    /// ... on the contact's port side.
    pub os_passes_cn_port: bool,
    /// ... on the contact's starboard side.
    pub os_passes_cn_star: bool,
    /// The contact will cross ownship's beam.
    pub cn_passes_os: bool,
    /// ... on ownship's port side.
    pub cn_passes_os_port: bool,
    /// ... on ownship's starboard side.
    pub cn_passes_os_star: bool,
    /// Ownship will reach the contact's track line.
    pub os_crosses_cn: bool,
    /// ... behind the contact.
    pub os_crosses_cn_stern: bool,
    /// ... ahead of the contact.
    pub os_crosses_cn_bow: bool,
    /// Distance ahead of the contact where ownship crosses (−1: not ahead).
    pub os_crosses_cn_bow_dist: f64,
    /// The contact will reach ownship's track line.
    pub cn_crosses_os: bool,
    /// ... behind ownship.
    pub cn_crosses_os_stern: bool,
    /// ... ahead of ownship.
    pub cn_crosses_os_bow: bool,
    /// Distance ahead of ownship where the contact crosses (−1: not ahead).
    pub cn_crosses_os_bow_dist: f64,
    /// CPA over 120 s at the current heading and speed.
    pub os_curr_cpa_dist: f64,
}

/// What `bearing_line_config = info:...` indexes the colour by.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum BearingInfo {
    /// The behaviour's relevance (default).
    #[default]
    Relevance,
    /// The range to the contact.
    Range,
}

/// The bearing line drawn from ownship to the contact (`VIEW_SEGLIST`).
#[derive(Debug, Clone, Default, PartialEq)]
pub struct BearingLine {
    /// Draw it.
    pub show: bool,
    /// White label instead of an invisible one.
    pub label_show: bool,
    /// Colour index.
    pub info: BearingInfo,
    /// `(colour, threshold)`: the first colour whose threshold ≥ the index value.
    pub colors: Vec<(String, f64)>,
    /// A line has been drawn (so an erase is meaningful).
    drawn: bool,
}

fn looks_like_color(s: &str) -> bool {
    let s = s.trim();
    if s.starts_with("hex:") {
        return s.len() > 4;
    }
    !s.is_empty()
        && parse_num(s).is_none()
        && s.chars().all(|c| c.is_ascii_alphanumeric() || c == '_')
}

/// Ownship pose.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct OwnPose {
    /// East.
    pub x: f64,
    /// North.
    pub y: f64,
    /// Heading, `[0,360)`.
    pub h: f64,
    /// Speed.
    pub v: f64,
}

/// The contact as last reported.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct ContactPose {
    /// East.
    pub x: f64,
    /// North.
    pub y: f64,
    /// Heading, `[0,360)`.
    pub h: f64,
    /// Speed (≥ 0).
    pub v: f64,
    /// Report time.
    pub utc: f64,
    /// Group as reported.
    pub group: String,
    /// Type as reported (normalised by the ledger).
    pub vtype: String,
    /// Source.
    pub vsource: String,
}

/// The shared contact-behaviour state (see the module doc).
#[derive(Debug, Clone)]
pub struct ContactBase {
    /// Contact name as configured (`unset_ok` allowed).
    pub contact: String,
    /// `extrapolate` (see the module doc for what it does here).
    pub extrapolate: bool,
    /// `on_no_contact_ok`: a missing contact is a warning, not an error.
    pub on_no_contact_ok: bool,
    /// `time_on_leg`, s.
    pub time_on_leg: f64,
    /// `post_per_contact_info`.
    pub post_per_contact_info: bool,
    /// Contact filters.
    pub filter: ExFilterSet,
    /// `exit_on_filter_vtype`.
    pub exit_on_filter_vtype: bool,
    /// `exit_on_filter_group`.
    pub exit_on_filter_group: bool,
    /// `exit_on_filter_region`.
    pub exit_on_filter_region: bool,
    /// `cnflag` entries (each has a post tag).
    pub cnflags: Vec<FlagSpec>,
    /// Bearing line settings.
    pub bearing_line: BearingLine,
    /// `can_disable`: `BHV_ABLE_FILTER` may act on this behaviour.
    pub can_disable: bool,
    /// `use_plat_model` (accepted; the helm has no platform model).
    pub use_plat_model: bool,
    /// Ownship pose at the last update.
    pub os: OwnPose,
    /// Contact at the last successful update.
    pub cn: ContactPose,
    /// Range at the last successful update.
    pub range: f64,
    /// Relevance as the behaviour last set it (bearing line colour index).
    pub relevance: f64,
    /// Engine with ownship relative to the contact.
    pub engine: CpaEngine,
    /// Engine with the roles swapped.
    pub rengine: CpaEngine,
    /// Current relative state.
    pub state: ContactState,
    /// Previous states, newest first.
    pub history: VecDeque<ContactState>,
    /// The last update succeeded (ownship and contact known).
    pub update_ok: bool,
    extrapolator: LinearExtrapolator,
}

impl ContactBase {
    /// Defaults of §5.4 with the given `time_on_leg` (60 in the base class; 120 for
    /// AvoidCollision and the COLREGS behaviours, 15 for CutRange).
    pub fn new(time_on_leg: f64) -> Self {
        ContactBase {
            contact: String::new(),
            extrapolate: true,
            on_no_contact_ok: true,
            time_on_leg,
            post_per_contact_info: false,
            filter: ExFilterSet::new(),
            exit_on_filter_vtype: false,
            exit_on_filter_group: false,
            exit_on_filter_region: false,
            cnflags: Vec::new(),
            bearing_line: BearingLine::default(),
            can_disable: false,
            use_plat_model: false,
            os: OwnPose::default(),
            cn: ContactPose::default(),
            range: 0.0,
            relevance: 0.0,
            engine: CpaEngine::default(),
            rengine: CpaEngine::default(),
            state: ContactState::default(),
            history: VecDeque::new(),
            update_ok: false,
            extrapolator: LinearExtrapolator::with_decay(15.0, 30.0),
        }
    }

    /// The decay window `(start, end)`.
    pub fn decay(&self) -> (f64, f64) {
        self.extrapolator.decay()
    }

    /// Handles a contact parameter. `None`: not a contact parameter; `Some(ok)`.
    pub fn set_param(&mut self, param: &str, value: &str) -> Option<bool> {
        let v = value.trim();
        let boolean = |slot: &mut bool| match parse_bool(v) {
            Some(b) => {
                *slot = b;
                true
            }
            None => false,
        };
        if let Some(ok) = self.filter.set_param(param, v) {
            return Some(ok);
        }
        Some(match param {
            "contact" => {
                if v.is_empty() {
                    return Some(false);
                }
                self.contact = v.to_string();
                true
            }
            "extrapolate" => boolean(&mut self.extrapolate),
            "on_no_contact_ok" => boolean(&mut self.on_no_contact_ok),
            "post_per_contact_info" => boolean(&mut self.post_per_contact_info),
            "exit_on_filter_vtype" => boolean(&mut self.exit_on_filter_vtype),
            "exit_on_filter_group" => boolean(&mut self.exit_on_filter_group),
            "exit_on_filter_region" => boolean(&mut self.exit_on_filter_region),
            "can_disable" => boolean(&mut self.can_disable),
            "use_plat_model" => boolean(&mut self.use_plat_model),
            "bearing_line_show" => boolean(&mut self.bearing_line.show),
            "bearing_line_label_show" => boolean(&mut self.bearing_line.label_show),
            "decay" => {
                let Some((a, b)) = v.split_once(',') else {
                    return Some(false);
                };
                match (parse_num(a), parse_num(b)) {
                    (Some(s), Some(e)) if s >= 0.0 && s <= e => self.extrapolator.set_decay(s, e),
                    _ => false,
                }
            }
            "decay_end" => match parse_num(v) {
                Some(e) => {
                    let (s, _) = self.extrapolator.decay();
                    self.extrapolator.set_decay(s.max(0.0).min(e), e)
                }
                None => false,
            },
            "time_on_leg" => match parse_num(v) {
                Some(t) if t >= 0.0 => {
                    self.time_on_leg = t;
                    true
                }
                _ => false,
            },
            "cnflag" => self.add_contact_flag(v),
            "bearing_line_config" | "bearing_lines" => {
                let bl = &mut self.bearing_line;
                bl.show = false;
                let mut valid = true;
                for part in v.split(',') {
                    let (left, right) = match part.split_once(':') {
                        Some((l, r)) => (l.trim().to_lowercase(), r.trim()),
                        None => (part.trim().to_lowercase(), ""),
                    };
                    match (left.as_str(), right) {
                        ("info", "range") => bl.info = BearingInfo::Range,
                        ("info", "relevance") => bl.info = BearingInfo::Relevance,
                        (c, r) if valid && looks_like_color(c) && parse_num(r).is_some() => {
                            bl.colors.push((c.to_string(), parse_num(r).unwrap_or(0.0)));
                            bl.show = true;
                        }
                        _ => valid = false,
                    }
                }
                true
            }
            _ => return None,
        })
    }

    /// Adds a `cnflag`: it must carry a contact post tag (`@<R`, `@>R`, `<R`, `>R` with
    /// R ≥ 0, or one of the event tags).
    pub fn add_contact_flag(&mut self, text: &str) -> bool {
        let Ok(f) = FlagSpec::parse(text) else {
            return false;
        };
        let ok = match &f.post_tag {
            Some(
                PostTag::CrossBelow(r)
                | PostTag::CrossAbove(r)
                | PostTag::Within(r)
                | PostTag::Beyond(r),
            ) => *r >= 0.0,
            Some(PostTag::Event(e)) => {
                let e = e.as_str();
                e == "cpa"
                    || e.starts_with("os_passed_cn")
                    || e.starts_with("cn_passed_os")
                    || e.starts_with("os_crossed_cn")
                    || e.starts_with("cn_crossed_os")
            }
            None => false,
        };
        if ok {
            self.cnflags.push(f);
        }
        ok
    }

    /// After configuration: `$[CONTACT]`, `$[contact]` and `$[Contact]` in the
    /// behaviour's conditions become the upper-case, lower-case and verbatim contact
    /// name; the generic `CONTACT` macro is set.
    pub fn on_set_param_complete(&self, core: &mut BehaviorCore) {
        let name = &self.contact;
        for c in &mut core.params.conditions {
            if !c.raw.contains("$[CONTACT]")
                && !c.raw.contains("$[contact]")
                && !c.raw.contains("$[Contact]")
            {
                continue;
            }
            let raw = c
                .raw
                .replace("$[CONTACT]", &name.to_uppercase())
                .replace("$[contact]", &name.to_lowercase())
                .replace("$[Contact]", name);
            if let Ok(cond) = crate::logic::Condition::parse_behavior(&raw) {
                c.raw = raw;
                c.cond = cond;
            }
        }
        if !name.is_empty() {
            core.macros.contact = Some(name.clone());
        }
    }

    /// The contact's ledger record (exact name first, then case-insensitively).
    pub fn record<'a>(&self, ctx: &BhvCtx<'a>) -> Option<&'a ContactRecord> {
        let led = ctx.contacts;
        led.get(&self.contact).or_else(|| {
            led.names()
                .find(|n| n.eq_ignore_ascii_case(&self.contact))
                .and_then(|n| led.get(n))
        })
    }

    /// Refreshes ownship, the contact, both engines and the contact state (see the
    /// module doc). Returns whether the contact is known; `update_ok` keeps the answer.
    pub fn update(&mut self, core: &mut BehaviorCore, ctx: &BhvCtx) -> bool {
        self.update_ok = false;
        if !self.contact.is_empty() {
            core.macros.contact = Some(self.contact.clone());
        }
        let info = ctx.info;
        let nav = |v: &str| info.double_val(v);
        let (Some(x), Some(y), Some(h), Some(v)) = (
            nav("NAV_X"),
            nav("NAV_Y"),
            nav("NAV_HEADING"),
            nav("NAV_SPEED"),
        ) else {
            core.post_emessage("ownship x,y,heading, or speed info not found.");
            return false;
        };
        self.os = OwnPose {
            x,
            y,
            h: crate::geometry::angle::angle360(h),
            v,
        };
        if self.contact.is_empty() {
            if !self.on_no_contact_ok {
                core.post_emessage("contact IDX not set.");
            }
            return false;
        }
        if self.contact.eq_ignore_ascii_case("unset_ok") {
            return false;
        }
        let Some(r) = self.record(ctx) else {
            let msg = format!("{} x/y/heading/speed info not found", self.contact);
            if self.on_no_contact_ok {
                core.post_wmessage(&msg);
            } else {
                core.post_emessage(&msg);
            }
            return false;
        };
        self.cn = ContactPose {
            x: r.x,
            y: r.y,
            h: crate::geometry::angle::angle360(r.hdg),
            v: r.spd.max(0.0),
            utc: r.utc,
            group: r.group.clone(),
            vtype: r.vtype.clone(),
            vsource: r.vsource.clone(),
        };
        // The report's age on the helm clock (the report TIME may be on another clock).
        self.extrapolator
            .set_position(r.x, r.y, self.cn.v, self.cn.h, r.received);
        let _ = self.extrapolator.position(ctx.now);
        let (os, cn) = (self.os, &self.cn);
        self.engine = CpaEngine::new(os.x, os.y, cn.x, cn.y, cn.h, cn.v);
        self.rengine = CpaEngine::new(cn.x, cn.y, os.x, os.y, os.h, os.v);
        self.range = (os.x - cn.x).hypot(os.y - cn.y);
        let e = &self.engine;
        let rv = &self.rengine;
        let st = ContactState {
            helm_iter: ctx.iteration,
            cnutc: cn.utc,
            range: self.range,
            os_cn_rel_bng: rel_bearing(os.x, os.y, os.h, cn.x, cn.y),
            cn_os_rel_bng: rel_bearing(cn.x, cn.y, cn.h, os.x, os.y),
            os_cn_abs_bng: e.os_cn_abs_bng(),
            rate_of_closure: e.eval_roc(os.h, os.v),
            bearing_rate: e.bearing_rate(os.h, os.v),
            contact_rate: rv.bearing_rate(cn.h, cn.v),
            cn_spd_in_os_pos: e.cn_spd_in_os_pos(),
            range_gamma: e.range_gamma(),
            range_epsilon: e.range_epsilon(),
            os_fore_of_cn: e.fore_of_contact(),
            os_aft_of_cn: e.aft_of_contact(),
            os_port_of_cn: e.port_of_contact(),
            os_star_of_cn: e.starboard_of_contact(),
            cn_fore_of_os: rv.fore_of_contact(),
            cn_aft_of_os: rv.aft_of_contact(),
            cn_port_of_os: rv.port_of_contact(),
            cn_star_of_os: rv.starboard_of_contact(),
            os_passes_cn: e.passes_port_or_star(os.h, os.v),
            os_passes_cn_port: e.passes_port(os.h, os.v),
            os_passes_cn_star: e.passes_star(os.h, os.v),
            cn_passes_os: rv.passes_port_or_star(cn.h, cn.v),
            cn_passes_os_port: rv.passes_port(cn.h, cn.v),
            cn_passes_os_star: rv.passes_star(cn.h, cn.v),
            os_crosses_cn: e.crosses_bow_or_stern(os.h, os.v),
            os_crosses_cn_stern: e.crosses_stern(os.h, os.v),
            os_crosses_cn_bow: e.crosses_bow(os.h, os.v),
            os_crosses_cn_bow_dist: e.crosses_bow_dist(os.h, os.v),
            cn_crosses_os: rv.crosses_bow_or_stern(cn.h, cn.v),
            cn_crosses_os_stern: rv.crosses_stern(cn.h, cn.v),
            cn_crosses_os_bow: rv.crosses_bow(cn.h, cn.v),
            cn_crosses_os_bow_dist: rv.crosses_bow_dist(cn.h, cn.v),
            os_curr_cpa_dist: e.eval_cpa(os.h, os.v, 120.0),
        };
        let prev = std::mem::replace(&mut self.state, st);
        if prev.helm_iter != 0 || prev.range != 0.0 {
            self.history.push_front(prev);
            self.history.truncate(HISTORY);
        }
        self.update_ok = true;
        true
    }

    /// True with `extrapolate` when the contact's report is older than the end of the
    /// decay window (a stale contact).
    pub fn decay_maxed(&self) -> bool {
        self.extrapolate && self.extrapolator.is_decay_maxed()
    }

    /// The `exit_on_filter_*` tests: false if an enabled test now fails.
    pub fn filter_check_holds(&self) -> bool {
        if self.exit_on_filter_vtype && !self.filter.check_type(&self.cn.vtype) {
            return false;
        }
        if self.exit_on_filter_group && !self.filter.check_group(&self.cn.group) {
            return false;
        }
        if self.exit_on_filter_region && !self.filter.check_region(self.cn.x, self.cn.y) {
            return false;
        }
        true
    }

    /// The previous state (index 1 of the reference's state set).
    fn prev(&self) -> Option<&ContactState> {
        self.history.front()
    }

    /// The range entered `r` (from above) at this update.
    pub fn range_entered(&self, r: f64) -> bool {
        self.prev()
            .is_some_and(|p| self.state.range <= r && p.range > r)
    }

    /// The range left `r` (upward) at this update.
    pub fn range_exited(&self, r: f64) -> bool {
        self.prev()
            .is_some_and(|p| self.state.range >= r && p.range < r)
    }

    /// The closest point of approach was just passed: the range had been falling over
    /// the history and now rose above the previous one.
    pub fn cpa_reached(&self) -> bool {
        if self.history.len() < 2 {
            return false;
        }
        let h = &self.history;
        if (0..h.len() - 1).any(|i| h[i].range > h[i + 1].range) {
            return false;
        }
        // The reference also fires on an equal range (threshold 0), which repeats the
        // flag every iteration while both vessels are still; a strict rise is asked.
        self.state.range > h[0].range
    }

    /// A contact-flag event (`@os_passed_cn_port`, ...) happened at this update.
    pub fn event(&self, name: &str) -> bool {
        let Some(p) = self.prev() else {
            return false;
        };
        let s = &self.state;
        let os_passed = s.os_aft_of_cn != p.os_aft_of_cn;
        let cn_passed = s.cn_aft_of_os != p.cn_aft_of_os;
        let os_crossed = s.os_port_of_cn != p.os_port_of_cn;
        let cn_crossed = s.cn_port_of_os != p.cn_port_of_os;
        match name {
            "cpa" => self.cpa_reached(),
            "os_passed_cn" => os_passed,
            "os_passed_cn_port" => os_passed && s.os_port_of_cn,
            "os_passed_cn_star" => os_passed && s.os_star_of_cn,
            "cn_passed_os" => cn_passed,
            "cn_passed_os_port" => cn_passed && s.cn_port_of_os,
            "cn_passed_os_star" => cn_passed && s.cn_star_of_os,
            "os_crossed_cn" => os_crossed,
            "os_crossed_cn_bow" => os_crossed && s.os_fore_of_cn,
            "os_crossed_cn_stern" => os_crossed && s.os_aft_of_cn,
            "cn_crossed_os" => cn_crossed,
            "cn_crossed_os_bow" => cn_crossed && s.cn_fore_of_os,
            "cn_crossed_os_stern" => cn_crossed && s.cn_aft_of_os,
            _ => false,
        }
    }

    /// Posts the contact flags whose tag holds at this update (repeatable), with the
    /// behaviour's macros; call in the running state after [`update`](Self::update).
    pub fn post_contact_flags(
        &self,
        core: &mut BehaviorCore,
        ctx: &BhvCtx,
        specific: &dyn Fn(&str) -> Option<String>,
    ) {
        if !self.update_ok || self.cnflags.is_empty() {
            return;
        }
        let r = self.range;
        let due: Vec<FlagSpec> = self
            .cnflags
            .iter()
            .filter(|f| match &f.post_tag {
                Some(PostTag::CrossBelow(t)) => self.range_entered(*t),
                Some(PostTag::CrossAbove(t)) => self.range_exited(*t),
                Some(PostTag::Within(t)) => r <= *t,
                Some(PostTag::Beyond(t)) => r >= *t,
                Some(PostTag::Event(e)) => self.event(e),
                None => false,
            })
            .cloned()
            .collect();
        core.post_flags(&due, true, ctx.info, specific);
    }

    /// Contact macros (§5.7): `CNX`, `CNY`, `CNH`, `CNV`, `CN_NAME`, `CN_VTYPE`,
    /// `CN_GROUP`, `CN_RANGE`/`RANGE` (1 decimal), `ROC`, `OS_CN_REL_BNG`,
    /// `CN_OS_REL_BNG`, `BNG_RATE`, `CN_SPD_IN_OS_POS` and the side booleans.
    pub fn macro_value(&self, name: &str) -> Option<String> {
        let s = &self.state;
        let b = |v: bool| Some(v.to_string());
        match name {
            "CNX" => Some(format_double(self.cn.x)),
            "CNY" => Some(format_double(self.cn.y)),
            "CNH" => Some(format_double(self.cn.h)),
            "CNV" => Some(format_double(self.cn.v)),
            "CN_NAME" => Some(self.contact.clone()),
            "CN_VTYPE" => Some(self.cn.vtype.clone()),
            "CN_GROUP" => Some(self.cn.group.clone()),
            "CN_RANGE" | "RANGE" => Some(fmt_num(self.range, 1)),
            "ROC" => Some(format_double(s.rate_of_closure)),
            // One decimal, as the reference prints them (m2_berta's INFO spawnxflag).
            "OS_CN_REL_BNG" => Some(fmt_num(s.os_cn_rel_bng, 1)),
            "CN_OS_REL_BNG" => Some(fmt_num(s.cn_os_rel_bng, 1)),
            "BNG_RATE" => Some(format_double(s.bearing_rate)),
            "CN_SPD_IN_OS_POS" => Some(format_double(s.cn_spd_in_os_pos)),
            "OS_FORE_OF_CN" => b(s.os_fore_of_cn),
            "OS_AFT_OF_CN" => b(s.os_aft_of_cn),
            "OS_PORT_OF_CN" => b(s.os_port_of_cn),
            "OS_STAR_OF_CN" => b(s.os_star_of_cn),
            "CN_FORE_OF_OS" => b(s.cn_fore_of_os),
            "CN_AFT_OF_OS" => b(s.cn_aft_of_os),
            "CN_PORT_OF_OS" => b(s.cn_port_of_os),
            "CN_STAR_OF_OS" => b(s.cn_star_of_os),
            _ => None,
        }
    }

    /// Posts the bearing line (`VIEW_SEGLIST`, label `<us>_<bhvname>`), or its erase
    /// spec when `active` is false. Only when configured and the comms policy (the
    /// InfoBuffer's `COMMS_POLICY`, default open) is `open`.
    pub fn post_bearing_line(&mut self, core: &mut BehaviorCore, ctx: &BhvCtx, active: bool) {
        if !self.bearing_line.show {
            return;
        }
        let policy = ctx.info.s_query("COMMS_POLICY").unwrap_or("open");
        if !policy.eq_ignore_ascii_case("open") {
            return;
        }
        if !active && !self.bearing_line.drawn {
            return;
        }
        let index = match self.bearing_line.info {
            BearingInfo::Range => self.range,
            BearingInfo::Relevance => self.relevance,
        };
        let color = self
            .bearing_line
            .colors
            .iter()
            .find(|(_, t)| index <= *t)
            .map(|(c, _)| c.clone())
            .unwrap_or_else(|| "blank".into());
        let mut seg = XYSegList::from_points(&[(self.os.x, self.os.y), (self.cn.x, self.cn.y)]);
        seg.obj.label = format!("{}_{}", core.us, core.name);
        let label_color = if self.bearing_line.label_show {
            "white"
        } else {
            "invisible"
        };
        seg.obj.label_color = Some(label_color.into());
        seg.obj.edge_color = Some(color);
        seg.obj.duration = Some(1.0);
        seg.obj.time = Some(ctx.now);
        let spec = if active {
            self.bearing_line.drawn = true;
            seg.spec()
        } else {
            seg.spec_inactive()
        };
        core.post("VIEW_SEGLIST", spec);
    }

    /// The `BCM_ALERT_REQUEST` a spawnable template posts at helm start:
    /// `id=<name>, on_flag=<UPDVAR>=name=$[VNAME] # contact=$[VNAME],alert_range=<a>,
    /// cpa_range=<c>[,<filter summary>]` (ranges with ≤ 1 decimal). `None` unless the
    /// behaviour is a template with an updates variable.
    pub fn alert_request(
        core: &BehaviorCore,
        base: &ContactBase,
        alert: f64,
        cpa: f64,
    ) -> Option<String> {
        let upd = core.params.updates.as_ref()?;
        if !core.spawnable {
            return None;
        }
        let mut s = format!(
            "id={}, on_flag={upd}=name=$[VNAME] # contact=$[VNAME],alert_range={}, cpa_range={}",
            core.name,
            fmt_num(alert, 1),
            fmt_num(cpa, 1)
        );
        let f = base.filter.summary();
        if !f.is_empty() {
            s.push(',');
            s.push_str(&f);
        }
        Some(s)
    }

    /// The completion post-mortem suffix `rng=<r>#bng=<b>` (1 decimal each).
    pub fn post_mortem(&self) -> String {
        format!(
            "rng={}#bng={}",
            fmt_num(self.range, 1),
            fmt_num(self.engine.os_cn_abs_bng(), 1)
        )
    }

    /// Post of a per-contact variable name `<prefix><CONTACT>` (upper-case contact).
    pub fn per_contact(&self, prefix: &str) -> String {
        format!("{prefix}{}", self.contact.to_uppercase())
    }
}

/// Posts `value` rounded to the nearest integer as the reference's `postIntMessage`
/// (`(int)(v + 0.5)`).
pub fn post_int(core: &mut BehaviorCore, var: &str, v: f64) {
    let i = (v + 0.5).trunc();
    core.post(var, Value::Double(if i == 0.0 { 0.0 } else { i }));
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

    fn ctx_run(
        base: &mut ContactBase,
        core: &mut BehaviorCore,
        now: f64,
        os: (f64, f64, f64, f64),
        cn: Option<&str>,
    ) -> bool {
        let mut info = InfoBuffer::new(now);
        info.set_double("NAV_X", os.0, now);
        info.set_double("NAV_Y", os.1, now);
        info.set_double("NAV_HEADING", os.2, now);
        info.set_double("NAV_SPEED", os.3, now);
        let mut led = ContactLedger::new();
        if let Some(r) = cn {
            led.process(r, "abe", now).unwrap();
        }
        let d = dom();
        let ctx = BhvCtx {
            info: &info,
            helm_domain: &d,
            now,
            iteration: now as u64 + 1,
            contacts: &led,
        };
        base.update(core, &ctx)
    }

    fn core() -> BehaviorCore {
        let mut c = BehaviorCore::new("BHV_X", &dom(), &["course", "speed"]);
        c.name = "x".into();
        c.us = "abe".into();
        c
    }

    #[test]
    fn params() {
        let mut b = ContactBase::new(60.0);
        assert_eq!(b.set_param("contact", "Ben"), Some(true));
        assert_eq!(b.set_param("decay", "30,60"), Some(true));
        assert_eq!(b.decay(), (30.0, 60.0));
        assert_eq!(b.set_param("decay", "60,30"), Some(false));
        assert_eq!(b.set_param("time_on_leg", "-1"), Some(false));
        assert_eq!(b.set_param("match_group", "alpha"), Some(true));
        assert_eq!(
            b.set_param("cnflag", "X=1"),
            Some(false),
            "needs a post tag"
        );
        assert_eq!(b.set_param("cnflag", "@<20 ROC=$[ROC]"), Some(true));
        assert_eq!(b.set_param("cnflag", "@bogus X=1"), Some(false));
        assert_eq!(
            b.set_param(
                "bearing_line_config",
                "white:0, green:0.65, yellow:0.8, red:1.0"
            ),
            Some(true)
        );
        assert!(b.bearing_line.show);
        assert_eq!(b.bearing_line.colors.len(), 4);
        assert_eq!(b.set_param("speed", "2"), None);
    }

    #[test]
    fn update_from_ledger_and_flags() {
        let mut b = ContactBase::new(60.0);
        b.set_param("contact", "ben");
        b.set_param("cnflag", "@<20 NEAR=$[RANGE]");
        b.set_param("cnflag", "@cpa CPA=$[RANGE]");
        b.set_param("cnflag", ">100 FAR=1");
        let mut c = core();
        // Missing contact: a warning, not an error.
        assert!(!ctx_run(&mut b, &mut c, 1.0, (0.0, 0.0, 0.0, 2.0), None));
        assert!(c.state_ok);
        assert!(c.posts.iter().any(|p| p.var == "BHV_WARNING"
            && p.value == Value::Str("x: ben x/y/heading/speed info not found".into())));
        // Head-on, closing.
        let rep = |y: f64| format!("NAME=ben,X=0,Y={y},HDG=180,SPD=2,TIME=1,TYPE=kayak");
        let ys = [30.0, 22.0, 14.0, 6.0, 4.0, 10.0];
        let mut near_at = None;
        let mut cpa_at = None;
        for (k, y) in ys.iter().enumerate() {
            c.posts.clear();
            assert!(ctx_run(
                &mut b,
                &mut c,
                k as f64 + 2.0,
                (0.0, 0.0, 0.0, 1.0),
                Some(&rep(*y))
            ));
            b.post_contact_flags(&mut c, &dummy_ctx(), &|n| b.macro_value(n));
            for p in &c.posts {
                if p.var == "NEAR" {
                    near_at = Some((k, p.value.clone()));
                }
                if p.var == "CPA" {
                    cpa_at = Some(k);
                }
            }
        }
        assert_eq!(near_at, Some((2, Value::Double(14.0))));
        assert_eq!(cpa_at, Some(5), "range rose after falling");
        assert!(b.state.os_fore_of_cn && b.state.cn_fore_of_os);
        assert_eq!(b.history.len(), HISTORY);
        assert_eq!(b.macro_value("CN_RANGE").as_deref(), Some("10"));
        assert_eq!(b.post_mortem(), "rng=10#bng=0");
    }

    fn dummy_ctx() -> BhvCtx<'static> {
        static INFO: std::sync::OnceLock<InfoBuffer> = std::sync::OnceLock::new();
        static LED: std::sync::OnceLock<ContactLedger> = std::sync::OnceLock::new();
        static DOM: std::sync::OnceLock<Domain> = std::sync::OnceLock::new();
        BhvCtx {
            info: INFO.get_or_init(|| InfoBuffer::new(0.0)),
            helm_domain: DOM.get_or_init(dom),
            now: 0.0,
            iteration: 1,
            contacts: LED.get_or_init(ContactLedger::new),
        }
    }

    #[test]
    fn condition_macros_and_filters() {
        let mut b = ContactBase::new(60.0);
        b.set_param("contact", "Gilda");
        b.set_param("match_group", "blue");
        b.set_param("exit_on_filter_group", "true");
        let mut c = core();
        c.set_generic("condition", "$[CONTACT]_OK = true").unwrap();
        b.on_set_param_complete(&mut c);
        assert_eq!(c.params.conditions[0].raw, "GILDA_OK = true");
        assert!(ctx_run(
            &mut b,
            &mut c,
            1.0,
            (0.0, 0.0, 0.0, 1.0),
            Some("NAME=Gilda,X=50,Y=0,HDG=0,SPD=1,TIME=1,GROUP=red")
        ));
        assert!(!b.filter_check_holds());
        let req = ContactBase::alert_request(&c, &b, 80.0, 85.0);
        assert_eq!(req, None, "not a template");
    }
}
