//! The helm: [`Helm::tick`] runs one `OnNewMail` + `Iterate` of pHelmIvP
//! (spec §4.2–§4.12) on explicit time and mail, and returns everything it would post.
//!
//! Order inside a tick is the normative order of §4.5: state report, the gates (not
//! enabled / waiting for nav / no control / first second), then the decision
//! (§4.6: spawnings, modes, behaviours in set order with halt on `BHV_ERROR`, solve over
//! the §2.1 sub-domain with functions in behaviour-name order), update results, mode
//! posts, behaviour posts through the dedup filter (§4.8), removal of completed
//! behaviours with life events (§7.3–§7.4), reports, all-stop (§4.9) and `DESIRED_*`.
//!
//! Contacts: `NODE_REPORT`/`AIS_REPORT` mail feeds the [`ContactLedger`] (§4.13),
//! cleared of stale contacts and summarised (`IVPHELM_LEDGER_SUMMARY`) every iteration
//! once nav is known; spawned contact behaviours complete when their contact leaves it.
//!
//! Cost: the solve takes the behaviours' functions where they are kept (each slot's
//! last function) rather than copies; the subscription set is kept between calls and
//! rebuilt only when a behaviour is added or removed or an update reaches a
//! behaviour's parameters; report strings are built in one buffer each
//! ([`push_fixed`] gives `{:.N}`'s text). None of this changes what is posted.
//!
//! Not built here: standby helms (`standby`, `DisabledByStandbyHelm`), `RESTART_HELM`,
//! disable/enable flags, the platform model (`TURN_RATE`),
//! `IVPHELM_REGISTER`, the `nav_grace` warning, and CPU/timing report values (the helm
//! reads no clock, so `IVPHELM_CPU`/`*_CPU` are not posted and the summary has no timing
//! fields). `goals_mandatory` treats every behaviour as a goal behaviour (no behaviour
//! here is a constraint).

use std::cell::RefCell;
use std::collections::{BTreeMap, BTreeSet};

use super::behavior_set::{build_from_spec, produce, spawn_from_template, Slot, UpdateResult};
use super::config::HelmConfig;
use super::ledger::ContactLedger;
use super::posts::{Dedup, LifeEvent, LifeKind, Post};
use super::{BehaviorReport, Decision, Error, HelmState, Mail, Output};
use crate::behaviors::{BhvCtx, RunState};
use crate::geometry::{push_fixed, push_uint};
use crate::ivp::{Domain, IvpFunction};
use crate::logic::updates::{is_spawn_request, parse_update_string};
use crate::logic::{InfoBuffer, ModeSet, Value};
use crate::mission::{BehaviorSpec, InitVar, MissionSpec, Templating};
use crate::solver::{problem_domain, Solver};

/// How many completed behaviours the summary remembers.
const COMPLETED_KEEP: usize = 20;

/// A running helm (pHelmIvP equivalent). Pure: time and mail are inputs.
#[derive(Debug)]
pub struct Helm {
    cfg: HelmConfig,
    domain: Domain,
    info: InfoBuffer,
    malconfig: Vec<String>,
    has_control: bool,
    slots: Vec<Slot>,
    templates: Vec<(BehaviorSpec, u32)>,
    modes: ModeSet,
    init_vars: Vec<InitVar>,
    started: bool,
    start_time: f64,
    iteration: u64,
    nav_started: bool,
    init_vars_ready: bool,
    deferred_done: bool,
    allstop_msg: String,
    no_decision_count: u32,
    dedup: Dedup,
    mode_last: Option<String>,
    solver: Solver,
    ledger: ContactLedger,
    disabled_contacts: Vec<String>,
    apps_seen: Vec<String>,
    last_solution: Option<(Vec<String>, Vec<u32>)>,
    life: Vec<LifeEvent>,
    bhv_cnt_ever: u64,
    completed: Vec<String>,
    last_lists: [Option<String>; 4],
    last_counts: BTreeMap<&'static str, f64>,
    last_statevars: Option<String>,
    statevars_slots: usize,
    last_updatevars: Option<String>,
    last_summary: Vec<String>,
    summary_keys: Vec<String>,
    summary_domain: String,
    rejournal: bool,
    template_start_msgs: Vec<crate::behaviors::BhvPost>,
    map_clear_pending: bool,
    last_map_clear: Option<f64>,
    state: HelmState,
    /// Bumped whenever the subscriptions may change: a behaviour added or removed, or
    /// an update that reached a behaviour's parameters.
    subs_generation: u64,
    /// The last [`Helm::subscriptions`] result and the generation it was made at.
    subs_cache: RefCell<Option<(u64, BTreeSet<String>)>>,
}

/// `DESIRED_*` name of a decision variable (course is renamed heading, §4.5 step 21).
pub fn desired_var(name: &str) -> String {
    let mut s = String::new();
    push_desired_var(&mut s, name);
    s
}

/// Appends [`desired_var`]`(name)` to `out`.
fn push_desired_var(out: &mut String, name: &str) {
    if name == "course" {
        out.push_str("DESIRED_HEADING");
    } else {
        out.push_str("DESIRED_");
        out.extend(name.chars().map(|c| c.to_ascii_uppercase()));
    }
}

impl Helm {
    /// Builds a helm from its configuration and the parsed mission. Every non-template
    /// behaviour is instantiated and every template trial-built; any configuration
    /// problem is an error (the reference would go MALCONFIG, see
    /// [`Helm::malconfigured`]).
    pub fn new(config: HelmConfig, mission: MissionSpec) -> Result<Helm, Error> {
        if let Some(w) = config.warnings.first() {
            return Err(Error::Config(w.clone()));
        }
        if config.domain.is_empty() {
            return Err(Error::Config("no decision domain configured".into()));
        }
        let mut h = Helm::empty(config, mission.modes.clone(), mission.initialize.clone());
        let mut names: Vec<String> = Vec::new();
        for spec in &mission.behaviors {
            let built =
                build_from_spec(spec, &h.domain, &h.cfg.ownship).map_err(|e| Error::Behavior {
                    line: spec.line,
                    kind: spec.kind.clone(),
                    msg: e.to_string(),
                })?;
            if spec.templating != Templating::Disallow {
                if spec.generic.updates.is_none() {
                    return Err(Error::Behavior {
                        line: spec.line,
                        kind: spec.kind.clone(),
                        msg: "a template needs `updates = VAR`".into(),
                    });
                }
                h.templates.push((spec.clone(), 0));
            }
            let (bhv, mut core) = built;
            if spec.templating == Templating::Spawn {
                // Trial build only; its helm-start messages are still posted (§7.2).
                h.template_start_msgs.append(&mut core.start_msgs);
                continue;
            }
            if names.iter().any(|n| n == &core.name) {
                return Err(Error::Behavior {
                    line: spec.line,
                    kind: spec.kind.clone(),
                    msg: format!("duplicate behavior name `{}`", core.name),
                });
            }
            names.push(core.name.clone());
            core.macros = crate::logic::macros::BehaviorMacros::new(
                &h.cfg.ownship,
                &core.name,
                &core.kind,
                h.slots.len() as u64 + 1,
            );
            h.slots.push(Slot {
                bhv,
                core,
                last_fn: None,
                seed: "helm_startup".into(),
            });
        }
        h.bhv_cnt_ever = h.slots.len() as u64;
        for s in &h.slots {
            h.life.push(LifeEvent {
                time: f64::NAN,
                bname: s.core.name.clone(),
                btype: s.core.kind.clone(),
                kind: LifeKind::Spawn,
                seed: "helm_startup".into(),
                post_mortem: String::new(),
            });
        }
        Ok(h)
    }

    /// [`Helm::new`], or on error a helm in state MALCONFIG carrying the error text (what
    /// the reference does with a bad configuration).
    pub fn new_or_malconfig(config: HelmConfig, mission: MissionSpec) -> Helm {
        match Helm::new(config.clone(), mission) {
            Ok(h) => h,
            Err(e) => Helm::malconfigured(config, vec![e.to_string()]),
        }
    }

    /// Why the helm is MALCONFIG (empty otherwise).
    pub fn malconfig_reasons(&self) -> &[String] {
        &self.malconfig
    }

    /// A helm in state MALCONFIG: it only ever posts `IVPHELM_STATE=MALCONFIG` (§4.2).
    pub fn malconfigured(config: HelmConfig, reasons: Vec<String>) -> Helm {
        let mut h = Helm::empty(config, ModeSet::default(), Vec::new());
        h.malconfig = if reasons.is_empty() {
            vec!["malconfigured".into()]
        } else {
            reasons
        };
        h.state = HelmState::Malconfig;
        h
    }

    fn empty(config: HelmConfig, modes: ModeSet, init_vars: Vec<InitVar>) -> Helm {
        Helm {
            domain: config.domain.clone(),
            has_control: config.start_engaged,
            cfg: config,
            info: InfoBuffer::new(0.0),
            malconfig: Vec::new(),
            slots: Vec::new(),
            templates: Vec::new(),
            modes,
            init_vars,
            started: false,
            start_time: 0.0,
            iteration: 0,
            nav_started: false,
            init_vars_ready: false,
            deferred_done: false,
            allstop_msg: String::new(),
            no_decision_count: 0,
            dedup: Dedup::default(),
            mode_last: None,
            solver: Solver::new(),
            ledger: ContactLedger::new(),
            disabled_contacts: Vec::new(),
            apps_seen: Vec::new(),
            last_solution: None,
            life: Vec::new(),
            bhv_cnt_ever: 0,
            completed: Vec::new(),
            last_lists: [None, None, None, None],
            last_counts: BTreeMap::new(),
            last_statevars: None,
            statevars_slots: 0,
            last_updatevars: None,
            last_summary: Vec::new(),
            summary_keys: Vec::new(),
            summary_domain: String::new(),
            rejournal: true,
            template_start_msgs: Vec::new(),
            map_clear_pending: false,
            last_map_clear: None,
            state: HelmState::Park,
            subs_generation: 0,
            subs_cache: RefCell::new(None),
        }
    }

    /// The helm's decision domain (helm order).
    pub fn domain(&self) -> &Domain {
        &self.domain
    }

    /// The InfoBuffer (read-only), for tools and tests.
    pub fn info(&self) -> &InfoBuffer {
        &self.info
    }

    /// Current state.
    pub fn state(&self) -> HelmState {
        self.state
    }

    /// Deciding iterations so far.
    pub fn iteration(&self) -> u64 {
        self.iteration
    }

    /// Names of the live behaviours in set order.
    pub fn behavior_names(&self) -> Vec<String> {
        self.slots.iter().map(|s| s.core.name.clone()).collect()
    }

    /// Variables the helm subscribes to (§4.11): standard set, behaviour info and
    /// condition variables, mode condition variables, template update variables.
    ///
    /// The set is kept between calls and rebuilt only after a behaviour was added or
    /// removed or an update reached a behaviour's parameters (the only ways it
    /// changes); the daemon asks every few ticks.
    pub fn subscriptions(&self) -> BTreeSet<String> {
        let gen = self.subs_generation;
        let mut cache = self.subs_cache.borrow_mut();
        if let Some((g, set)) = cache.as_ref() {
            if *g == gen {
                return set.clone();
            }
        }
        let set = self.build_subscriptions();
        *cache = Some((gen, set.clone()));
        set
    }

    fn build_subscriptions(&self) -> BTreeSet<String> {
        let mut s: BTreeSet<String> = [
            "DB_CLIENTS",
            "MOOS_MANUAL_OVERIDE",
            "MOOS_MANUAL_OVERRIDE",
            "RESTART_HELM",
            "IVPHELM_REJOURNAL",
            "BHV_ABLE_FILTER",
            "NAV_X",
            "NAV_Y",
            "NAV_SPEED",
            "NAV_HEADING",
            "NAV_DEPTH",
            "HELM_MAP_CLEAR",
            "IVPHELM_STATE",
            "AIS_REPORT",
            "NODE_REPORT",
            "AIS_REPORT_LOCAL",
            "NODE_REPORT_LOCAL",
        ]
        .iter()
        .map(|v| v.to_string())
        .collect();
        if let Some(v) = &self.cfg.other_override_var {
            s.insert(v.clone());
        }
        for slot in &self.slots {
            let g = &slot.core.params;
            for c in &g.conditions {
                s.extend(c.cond.vars());
            }
            s.extend(g.updates.iter().cloned());
            s.extend(g.duration_reset.iter().map(|(v, _)| v.clone()));
            if let Some((vars, _)) = &g.nostarve {
                s.extend(vars.iter().cloned());
            }
            s.extend(slot.bhv.info_vars().iter().map(|v| v.to_string()));
        }
        s.extend(self.modes.condition_vars());
        for (t, _) in &self.templates {
            s.extend(t.generic.updates.iter().cloned());
        }
        s
    }

    /// Startup (§4.2 steps 6–8): posts the `initialize` variables and the static
    /// reports. Called by the first [`tick`](Self::tick) if not called before.
    pub fn startup(&mut self, now: f64) -> Vec<Post> {
        let mut posts = Vec::new();
        if self.started {
            return posts;
        }
        self.started = true;
        self.start_time = now;
        self.info = InfoBuffer::new(now);
        if self.state == HelmState::Malconfig {
            return posts;
        }
        for iv in &self.init_vars {
            if iv.deferred {
                continue;
            }
            self.info.set_value(&iv.var, &iv.value, now);
            posts.push(Post {
                var: iv.var.clone(),
                value: iv.value.clone(),
                src_aux: "HELM_VAR_INIT".into(),
            });
        }
        for f in &self.cfg.behavior_files {
            posts.push(Post::new("PLOGGER_CMD", format!("COPY_FILE_REQUEST = {f}")));
        }
        let dom: Vec<String> = self.domain.dims().iter().map(|d| d.to_string()).collect();
        posts.push(Post::new("IVPHELM_DOMAIN", dom.join(":")));
        posts.push(Post::new("IVPHELM_MODESET", self.modes.modeset_string()));
        if let Some(a) = &self.cfg.helm_alias {
            posts.push(Post::new("IVPHELM_ALIAS", a.clone()));
        }
        for v in ["ACTIVE", "IDLE", "RUNNING", "DISABLED"] {
            posts.push(Post::new(&format!("IVPHELM_BHV_{v}_CNT"), 0.0));
        }
        for s in &mut self.slots {
            self.template_start_msgs.append(&mut s.core.start_msgs);
        }
        self.post_start_msgs(&mut posts);
        posts
    }

    /// Posts the behaviours' helm-start messages once every `hold_on_apps` app has
    /// appeared in `DB_CLIENTS` (§4.2 step 7, §4.5 step 1).
    fn post_start_msgs(&mut self, posts: &mut Vec<Post>) {
        if self.template_start_msgs.is_empty() {
            return;
        }
        let ready = self
            .cfg
            .hold_on_apps
            .iter()
            .all(|a| self.apps_seen.iter().any(|s| s == a));
        if !ready {
            return;
        }
        for p in std::mem::take(&mut self.template_start_msgs) {
            posts.push(Post {
                var: p.var,
                value: p.value,
                src_aux: "HELM_STARTUP_MSG".into(),
            });
        }
    }

    /// One helm cycle: handle `mail` (OnNewMail), then Iterate at time `now` (seconds).
    pub fn tick(&mut self, now: f64, mail: &[Mail]) -> Output {
        let mut out = Output::default();
        if !self.started {
            out.posts = self.startup(now);
        }
        self.on_new_mail(now, mail, &mut out.posts);
        self.post_start_msgs(&mut out.posts);
        self.iterate(now, &mut out);
        out.state = self.state;
        out.allstop = match self.allstop_msg.as_str() {
            "" | "clear" => None,
            "IncompleteOrEmptyDecision" | "NoActiveGoalBehavior" => None,
            m => Some(m.to_string()),
        };
        out
    }

    fn on_new_mail(&mut self, now: f64, mail: &[Mail], posts: &mut Vec<Post>) {
        if self.state == HelmState::Disabled {
            return;
        }
        self.info.set_time(now);
        for m in mail {
            let own = m.src == "pHelmIvP";
            if let Some(ok) = self.cfg.ok_skew {
                // As the reference: the skew is at most the time since we registered
                // for the variable (here: helm start), so registration re-sends of old
                // values are accepted.
                let skew = (now - m.time).abs().min(now - self.start_time);
                if skew > ok && !own && m.var != "HELM_MAP_CLEAR" {
                    posts.push(Post::new(
                        "IVPHELM_SKEW",
                        format!("var={},src={},skew={skew:.2}", m.var, m.src),
                    ));
                    continue;
                }
            }
            let is_override = m.var == "MOOS_MANUAL_OVERRIDE"
                || m.var == "MOOS_MANUAL_OVERIDE"
                || self.cfg.other_override_var.as_deref() == Some(m.var.as_str());
            if is_override {
                if let Value::Str(s) = &m.value {
                    if s.trim().eq_ignore_ascii_case("false") {
                        self.has_control = true;
                    } else if s.trim().eq_ignore_ascii_case("true") && self.cfg.allow_park {
                        self.has_control = false;
                    }
                }
            }
            if m.var == "IVPHELM_STATE" {
                self.init_vars_ready = true;
            }
            if m.var == "IVPHELM_REJOURNAL" {
                self.rejournal = true;
            }
            if m.var == "HELM_MAP_CLEAR" {
                self.map_clear_pending = true;
            }
            if m.var == "DB_CLIENTS" {
                if let Value::Str(list) = &m.value {
                    for a in list.split(',').map(str::trim).filter(|a| !a.is_empty()) {
                        if !self.apps_seen.iter().any(|s| s == a) {
                            self.apps_seen.push(a.to_string());
                        }
                    }
                }
            }
            if m.var == "BHV_ABLE_FILTER" {
                if let Value::Str(f) = &m.value {
                    self.able_filter(f);
                }
            }
            if matches!(
                m.var.as_str(),
                "NODE_REPORT" | "AIS_REPORT" | "AIS_REPORT_LOCAL" | "NODE_REPORT_LOCAL"
            ) {
                if let Value::Str(text) = &m.value {
                    self.node_report(&m.var, text, now);
                }
            }
            if m.src_aux == "HELM_VAR_INIT" {
                continue;
            }
            self.info.set_value(&m.var, &m.value, m.time);
        }
    }

    /// Records a node report: contacts go to the ledger, and every report sets
    /// `<VNAME>_NAV_GROUP` / `_NAV_TYPE` (the ownship report also `_NAV_COLOR` and
    /// `_NAV_LENGTH`) in the InfoBuffer (§4.3).
    fn node_report(&mut self, var: &str, text: &str, now: f64) {
        let Ok(r) = crate::geometry::NodeReport::parse(text) else {
            return;
        };
        if r.name.is_empty() {
            return;
        }
        let up = r.name.to_ascii_uppercase();
        if !r.group.is_empty() {
            self.info.set_str(&format!("{up}_NAV_GROUP"), &r.group, now);
        }
        if !r.vtype.is_empty() {
            self.info.set_str(&format!("{up}_NAV_TYPE"), &r.vtype, now);
        }
        if var == "NODE_REPORT_LOCAL" {
            if !r.color.is_empty() {
                self.info.set_str(&format!("{up}_NAV_COLOR"), &r.color, now);
            }
            if let Some(l) = r.length {
                self.info.set_double(&format!("{up}_NAV_LENGTH"), l, now);
            }
        } else {
            // A rejected report is dropped, as in the reference.
            let _ = self.ledger.process_report(&r, &self.cfg.ownship, now);
        }
    }

    /// `BHV_ABLE_FILTER = action=disable|enable|expunge, contact=<n> | bhv_type=<t> |
    /// vsource=<s>` (§8.12), applied to behaviours that allow it. Disabled contact
    /// names (up to 200) are remembered and applied to later spawns.
    fn able_filter(&mut self, text: &str) {
        let mut action = "";
        let (mut contact, mut btype, mut vsource) = (None, None, None);
        let mut obstacle: Option<String> = None;
        for part in text.split(',') {
            let Some((k, v)) = part.split_once('=') else {
                return;
            };
            let v = v.trim();
            match k.trim().to_ascii_lowercase().as_str() {
                "action" => action = v,
                "contact" => contact = Some(v.to_string()),
                "bhv_type" => btype = Some(v.to_string()),
                "vsource" => vsource = Some(v.to_string()),
                "obstacle_id" => obstacle = Some(v.to_string()),
                _ => return,
            }
        }
        let action = action.to_ascii_lowercase();
        if !matches!(action.as_str(), "disable" | "enable" | "expunge") {
            return;
        }
        if let Some(c) = &contact {
            self.disabled_contacts.retain(|x| x != c);
            if action == "disable" {
                self.disabled_contacts.push(c.clone());
                if self.disabled_contacts.len() > 200 {
                    self.disabled_contacts.remove(0);
                }
            }
        }
        for slot in &mut self.slots {
            if !slot.bhv.can_disable() {
                continue;
            }
            let cn = slot.bhv.contact_name().map(str::to_string);
            // Obstacle behaviours match by obstacle id (§8.8).
            let hit = match &obstacle {
                Some(o) => slot.bhv.obstacle_id() == Some(o.as_str()),
                None => match (&contact, &btype, &vsource) {
                    (Some(c), _, _) => cn.as_deref() == Some(c.as_str()),
                    (_, Some(t), _) => slot.core.kind.eq_ignore_ascii_case(t),
                    (_, _, Some(v)) => cn
                        .as_deref()
                        .and_then(|c| self.ledger.get(c))
                        .is_some_and(|r| r.vsource == *v),
                    _ => false,
                },
            };
            if !hit {
                continue;
            }
            match action.as_str() {
                "disable" => slot.core.disabled = true,
                "enable" => slot.core.disabled = false,
                _ => {
                    let bhv = &slot.bhv;
                    slot.core.set_complete(&self.info, &|n| bhv.macro_value(n));
                    slot.core.completed = true;
                }
            }
        }
    }

    /// The contact ledger.
    pub fn contacts(&self) -> &ContactLedger {
        &self.ledger
    }

    fn post_allstop(&mut self, msg: &str, posts: &mut Vec<Post>) {
        if !matches!(self.state, HelmState::Park | HelmState::Drive) {
            return;
        }
        if msg == self.allstop_msg {
            return;
        }
        self.allstop_msg = msg.to_string();
        posts.push(Post::new("IVPHELM_ALLSTOP", msg));
        if msg == "clear" {
            self.no_decision_count = 0;
            return;
        }
        let no_decision = msg == "NothingToDo" || msg.starts_with("MissingDecVars");
        let no_goal = msg == "NoGoalBehavior";
        if no_decision || no_goal {
            self.no_decision_count += 1;
            if self.no_decision_count == 1 {
                self.allstop_msg = if no_goal {
                    "NoActiveGoalBehavior".into()
                } else {
                    "IncompleteOrEmptyDecision".into()
                };
                return;
            }
        } else {
            self.no_decision_count = 0;
        }
        for d in self.domain.dims() {
            posts.push(Post::new(&desired_var(d.name()), 0.0));
        }
    }

    fn iterate(&mut self, now: f64, out: &mut Output) {
        let posts = &mut out.posts;
        // Step 3: state.
        if self.state != HelmState::Malconfig && self.state != HelmState::Disabled {
            self.state = if self.has_control {
                HelmState::Drive
            } else {
                HelmState::Park
            };
        }
        posts.push(Post::new("IVPHELM_STATE", self.state.as_str()));
        if !matches!(self.state, HelmState::Drive | HelmState::Park) {
            self.info.clear_delta_vectors();
            return;
        }
        // Step 5: nav gate.
        if !self.nav_started {
            let mut need = vec!["NAV_X", "NAV_Y", "NAV_HEADING", "NAV_SPEED"];
            if self.domain.get("depth").is_some() {
                need.push("NAV_DEPTH");
            }
            if need.iter().all(|v| self.info.is_known(v)) {
                self.nav_started = true;
            } else {
                return;
            }
        }
        // Step 6: deferred initialize_ variables.
        if self.init_vars_ready && !self.deferred_done {
            self.deferred_done = true;
            for iv in &self.init_vars {
                if iv.deferred && !self.info.is_known(&iv.var) {
                    self.info.set_value(&iv.var, &iv.value, now);
                    posts.push(Post {
                        var: iv.var.clone(),
                        value: iv.value.clone(),
                        src_aux: "HELM_VAR_INIT".into(),
                    });
                }
            }
        }
        self.info.set_time(now);
        // Step 7: ledger upkeep and summary.
        let keep: Vec<String> = self
            .slots
            .iter()
            .filter_map(|s| s.bhv.contact_name().map(str::to_string))
            .collect();
        self.ledger
            .clear_stale(now, self.cfg.contact_max_age, &keep);
        posts.push(Post::new(
            "IVPHELM_LEDGER_SUMMARY",
            self.ledger.summary_cached(),
        ));
        // Step 8: control.
        if !self.has_control {
            self.post_allstop("ManualOverride", posts);
            self.info.clear_delta_vectors();
            return;
        }
        // Step 9: first second.
        if now - self.start_time < 1.0 {
            return;
        }
        self.decide(now, out);
        if !self.allstop_msg.is_empty()
            && self.allstop_msg != "clear"
            && self.cfg.allow_park
            && self.cfg.park_on_allstop
        {
            self.has_control = false;
        }
        self.info.clear_delta_vectors();
    }

    fn rel(&self, now: f64) -> f64 {
        now - self.start_time
    }

    fn handle_spawnings(&mut self, now: f64) {
        let rel = self.rel(now);
        for ti in 0..self.templates.len() {
            let Some(var) = self.templates[ti].0.generic.updates.clone() else {
                continue;
            };
            let strings: Vec<String> = self.info.s_deltas(&var).to_vec();
            for s in strings {
                if !is_spawn_request(&s) {
                    continue;
                }
                let Some(u) = parse_update_string(&s).name else {
                    continue;
                };
                let (spec, count) = &self.templates[ti];
                let full = format!("{}{}", spec.spawn_prefix, u);
                if self
                    .slots
                    .iter()
                    .any(|x| x.core.name == full || x.core.name == u)
                {
                    continue;
                }
                if spec.max_spawnings > 0 && *count >= spec.max_spawnings {
                    continue;
                }
                match spawn_from_template(spec, &s, &u, &self.domain, &self.cfg.ownship, &self.info)
                {
                    Ok(mut slot) => {
                        slot.core.macros = crate::logic::macros::BehaviorMacros::new(
                            &self.cfg.ownship,
                            &slot.core.name,
                            &slot.core.kind,
                            self.bhv_cnt_ever + 1,
                        );
                        if let Some(c) = slot.bhv.contact_name() {
                            if slot.bhv.can_disable()
                                && self.disabled_contacts.iter().any(|d| d == c)
                            {
                                slot.core.disabled = true;
                            }
                        }
                        self.templates[ti].1 += 1;
                        self.bhv_cnt_ever += 1;
                        self.life.push(LifeEvent {
                            time: rel,
                            bname: slot.core.name.clone(),
                            btype: slot.core.kind.clone(),
                            kind: LifeKind::Spawn,
                            seed: s.clone(),
                            post_mortem: String::new(),
                        });
                        self.slots.push(slot);
                        self.subs_generation += 1;
                    }
                    Err(why) => {
                        self.life.push(LifeEvent {
                            time: rel,
                            bname: full.clone(),
                            btype: spec.kind.clone(),
                            kind: LifeKind::Abort,
                            seed: s.clone(),
                            post_mortem: why,
                        });
                    }
                }
            }
        }
    }

    fn decide(&mut self, now: f64, out: &mut Output) {
        self.iteration += 1;
        let iter = self.iteration;
        let rel = self.rel(now);
        // part1: spawnings, modes.
        self.handle_spawnings(now);
        let mode_vals = self.modes.evaluate(&self.info);
        for (k, v) in &mode_vals {
            self.info.set_str(k, v, now);
        }
        // part2: behaviours.
        let mut updates: Vec<UpdateResult> = Vec::new();
        // The slots that produced a function; it stays in the slot (`last_fn`).
        let mut fn_slots: Vec<usize> = Vec::new();
        let mut halted: Option<String> = None;
        let mut lists: [Vec<String>; 4] = Default::default(); // active, running, idle, disabled
        let mut completed_now: Vec<usize> = Vec::new();
        for (i, slot) in self.slots.iter_mut().enumerate() {
            let ctx = BhvCtx {
                info: &self.info,
                helm_domain: &self.domain,
                now,
                iteration: iter,
                contacts: &self.ledger,
            };
            let produced = produce(slot, &ctx, rel, &mut updates);
            let f = slot.last_fn.as_ref().filter(|_| produced);
            match slot.core.state {
                RunState::Active => lists[0].push(slot.core.name.clone()),
                RunState::Running => lists[1].push(slot.core.name.clone()),
                RunState::Idle => lists[2].push(slot.core.name.clone()),
                RunState::Disabled => lists[3].push(slot.core.name.clone()),
                RunState::Completed => completed_now.push(i),
                RunState::Unset => {}
            }
            out.reports.push(BehaviorReport {
                name: slot.core.name.clone(),
                kind: slot.core.kind.clone(),
                state: slot.core.state,
                pwt: slot.core.pwt,
                pieces: f.map(|f| f.len()).unwrap_or(0),
                updates: slot.core.update_summary(),
            });
            if produced {
                fn_slots.push(i);
            }
            if !slot.core.state_ok {
                let prev = self.info.s_query("BHV_ERROR").unwrap_or("").to_string();
                halted = Some(format!("BHV_ERROR: {prev}"));
                break;
            }
        }
        // Parameters applied (fully or not) may change the variables behaviours read.
        if updates
            .iter()
            .any(|u| matches!(u.result, "success" | "param_error"))
        {
            self.subs_generation += 1;
        }
        // part3/4: solve.
        let mut decision: Option<Decision> = None;
        let ofnum = if halted.is_some() { 0 } else { fn_slots.len() };
        if halted.is_none() && !fn_slots.is_empty() {
            // In behaviour-name order (a stable sort, as before; names are unique).
            let mut fns: Vec<(&str, &IvpFunction)> = fn_slots
                .iter()
                .filter_map(|&i| {
                    let s = &self.slots[i];
                    s.last_fn.as_ref().map(|f| (s.core.name.as_str(), f))
                })
                .collect();
            fns.sort_by(|a, b| a.0.cmp(b.0));
            let refs: Vec<&IvpFunction> = fns.iter().map(|&(_, f)| f).collect();
            match problem_domain(&self.domain, &refs) {
                Ok(pd) => {
                    // Seed the search with the previous decision when it was over the
                    // same variables (a speed-up only; the optimum is unchanged).
                    let hint = match &self.last_solution {
                        Some((names, idx))
                            if names.len() == pd.len()
                                && names.iter().zip(pd.dims()).all(|(n, d)| n == d.name()) =>
                        {
                            Some(idx.as_slice())
                        }
                        _ => None,
                    };
                    let same_vars = hint.is_some();
                    match self.solver.solve_from(&pd, &refs, hint) {
                        Ok(sol) => {
                            match &mut self.last_solution {
                                // Same variables as last time: only the indices change.
                                Some((_, idx)) if same_vars => {
                                    idx.clear();
                                    idx.extend_from_slice(&sol.indices);
                                }
                                _ => {
                                    let names =
                                        pd.dims().iter().map(|d| d.name().to_string()).collect();
                                    self.last_solution = Some((names, sol.indices.clone()));
                                }
                            }
                            let values = pd
                                .dims()
                                .iter()
                                .zip(sol.values.iter())
                                .map(|(d, v)| (d.name().to_string(), *v))
                                .collect();
                            decision = Some(Decision { values });
                        }
                        Err(e) => halted = Some(format!("solver: {e}")),
                    }
                }
                Err(e) => halted = Some(format!("{e}")),
            }
        }
        let posts = &mut out.posts;
        // Step 12: update results.
        for u in &updates {
            posts.push(Post::new("IVPHELM_UPDATE_RESULT", u.to_post()));
        }
        // Step 13: HELM_MAP_CLEAR empties the dedup maps, at most every 2 s.
        if self.map_clear_pending && self.last_map_clear.is_none_or(|t| now - t >= 2.0) {
            self.map_clear_pending = false;
            self.last_map_clear = Some(now);
            self.dedup.clear();
            self.mode_last = None;
        }
        // Step 15: mode posts (one dedup key for all mode variables, quirk §14.12).
        for (k, v) in &mode_vals {
            let text = format!("{k}={v}");
            if self.mode_last.as_deref() != Some(text.as_str()) || mode_vals.len() > 1 {
                posts.push(Post {
                    var: k.clone(),
                    value: Value::auto(v),
                    src_aux: "HELM_MODE".into(),
                });
            }
            self.mode_last = Some(text);
        }
        // Step 16: behaviour posts.
        self.count_post("IVPHELM_BHV_CNT", self.slots.len() as f64, posts);
        self.count_post("IVPHELM_BHV_CNT_EVER", self.bhv_cnt_ever as f64, posts);
        posts.push(Post::new("IVPHELM_ITER", iter as f64));
        for slot in &mut self.slots {
            let mut aux = String::with_capacity(24 + slot.core.name.len());
            push_uint(&mut aux, iter);
            aux.push(':');
            aux.push_str(&slot.core.name);
            for p in std::mem::take(&mut slot.core.posts) {
                self.info.set_value(&p.var, &p.value, now);
                let admit = match &p.key {
                    None => true,
                    Some(k) => self.dedup.admit(k, &p.value),
                };
                if admit {
                    posts.push(Post {
                        var: p.var,
                        value: p.value,
                        src_aux: aux.clone(),
                    });
                }
            }
        }
        // The variable list changes only with the behaviour set or a successful update.
        let dirty = self.last_statevars.is_none()
            || self.slots.len() != self.statevars_slots
            || updates.iter().any(|u| u.result == "success");
        if dirty {
            self.statevars_slots = self.slots.len();
            let statevars = self.statevars();
            if self.last_statevars.as_deref() != Some(statevars.as_str()) {
                posts.push(Post::new("IVPHELM_STATEVARS", statevars.clone()));
                self.last_statevars = Some(statevars);
            }
        }
        let pending = if completed_now.is_empty() {
            "false"
        } else {
            "true"
        };
        let key = "IVPHELM_COMPLETED_PENDING";
        if self.dedup.admit(key, &Value::Str(pending.into())) {
            posts.push(Post::new(key, pending));
        }
        // Remove completed behaviours (§7.3).
        for &i in completed_now.iter().rev() {
            let slot = self.slots.remove(i);
            self.subs_generation += 1;
            self.completed.push(slot.core.name.clone());
            if self.completed.len() > COMPLETED_KEEP {
                self.completed.remove(0);
            }
            self.life.push(LifeEvent {
                time: rel,
                bname: slot.core.name.clone(),
                btype: slot.core.kind.clone(),
                kind: LifeKind::Death,
                seed: String::new(),
                post_mortem: slot.bhv.post_mortem(),
            });
        }
        // Step 17: life events.
        for mut e in std::mem::take(&mut self.life) {
            if e.time.is_nan() {
                e.time = rel;
            }
            posts.push(Post::new("IVPHELM_LIFE_EVENT", e.to_post(iter)));
        }
        // Step 19: summary and lists.
        self.post_summary(
            now, iter, ofnum, &decision, &halted, &mode_vals, &lists, posts,
        );
        posts.push(Post::new("IVPHELM_IPF_CNT", ofnum as f64));
        let names = ["ACTIVE", "RUNNING", "IDLE", "DISABLED"];
        for (i, l) in lists.iter().enumerate() {
            let text = l.join(",");
            // The reference posts only after the list changed; at the first report it
            // posts the non-empty lists.
            let changed = match &self.last_lists[i] {
                Some(prev) => *prev != text,
                None => !text.is_empty(),
            };
            if changed {
                posts.push(Post::new(
                    &format!("IVPHELM_BHV_{}", names[i]),
                    text.clone(),
                ));
                posts.push(Post::new(
                    &format!("IVPHELM_BHV_{}_CNT", names[i]),
                    l.len() as f64,
                ));
            }
            self.last_lists[i] = Some(text);
        }
        // Step 20: all-stop decision.
        let mut missing: Vec<String> = Vec::new();
        if let Some(d) = &decision {
            for dim in self.domain.dims() {
                let have = d.values.iter().any(|(n, _)| n == dim.name());
                if !have && !self.cfg.optional_vars.iter().any(|o| o == dim.name()) {
                    missing.push(dim.name().to_string());
                }
            }
        }
        let goal_active = !fn_slots.is_empty();
        let allstop = if halted.is_some() {
            Some("BehaviorError".to_string())
        } else if ofnum == 0 {
            Some("NothingToDo".to_string())
        } else if self.cfg.goals_mandatory && !goal_active {
            Some("NoGoalBehavior".to_string())
        } else if !missing.is_empty() {
            let m = format!("MissingDecVars:{}", missing.join(","));
            posts.push(Post::new("BHV_ERROR", m.clone()));
            Some(m)
        } else {
            None
        };
        match allstop {
            Some(msg) => {
                self.post_allstop(&msg, posts);
                out.decision = None;
            }
            None => {
                self.post_allstop("clear", posts);
                if let Some(d) = &decision {
                    for dim in self.domain.dims() {
                        if let Some((_, v)) = d.values.iter().find(|(n, _)| n == dim.name()) {
                            let mut var = self.cfg.helm_prefix.clone();
                            push_desired_var(&mut var, dim.name());
                            posts.push(Post {
                                var,
                                value: Value::Double(*v),
                                src_aux: String::new(),
                            });
                        }
                    }
                }
                out.decision = decision;
            }
        }
        // Step 22: update-variable map (recomputed with the state variables).
        if !dirty && completed_now.is_empty() {
            out.iteration = Some(iter);
            return;
        }
        let mut uv: Vec<String> = self
            .slots
            .iter()
            .filter_map(|s| {
                s.core
                    .params
                    .updates
                    .as_ref()
                    .map(|u| format!("{}={}", s.core.name, u))
            })
            .collect();
        uv.sort();
        let uv = uv.join(",");
        if self.last_updatevars.as_deref() != Some(uv.as_str()) {
            posts.push(Post::new("IVPHELM_UPDATEVARS", uv.clone()));
            self.last_updatevars = Some(uv);
        }
        out.iteration = Some(iter);
    }

    fn count_post(&mut self, var: &'static str, v: f64, posts: &mut Vec<Post>) {
        if self.last_counts.get(var) != Some(&v) {
            posts.push(Post::new(var, v));
            self.last_counts.insert(var, v);
        }
    }

    fn statevars(&self) -> String {
        let mut set: BTreeSet<String> = BTreeSet::new();
        for s in &self.slots {
            let g = &s.core.params;
            for c in &g.conditions {
                set.extend(c.cond.vars());
            }
            // Condition and generic flag variables; the reference leaves configflags
            // out (s1_alpha: `DEPLOY,INFO,MISSION,RETURN,SPD,SUMMARY`, no CRUISE_SPD).
            for (kind, list) in g.all_flags() {
                if kind == "configflag" {
                    continue;
                }
                for f in list {
                    set.insert(f.var.clone());
                }
            }
        }
        set.into_iter().collect::<Vec<_>>().join(",")
    }

    fn summary_keys(&self) -> Vec<String> {
        let mut k = vec!["ofnum".to_string()];
        k.extend(
            self.domain
                .dims()
                .iter()
                .map(|d| format!("var={}", d.name())),
        );
        for x in [
            "halted",
            "active_goal",
            "modes",
            "active_bhvs",
            "running_bhvs",
            "idle_bhvs",
            "disabled_bhvs",
            "completed_bhvs",
            "ivpdomain",
            "halt_msg",
        ] {
            k.push(x.to_string());
        }
        k
    }

    /// `IVPHELM_SUMMARY` (§4.10): `iter`, `utc_time`, then the fields that changed since
    /// the previous report (all of them in a full report). Timing fields are omitted.
    #[allow(clippy::too_many_arguments)]
    fn post_summary(
        &mut self,
        now: f64,
        iter: u64,
        ofnum: usize,
        decision: &Option<Decision>,
        halted: &Option<String>,
        modes: &[(String, String)],
        lists: &[Vec<String>; 4],
        posts: &mut Vec<Post>,
    ) {
        if self.summary_keys.is_empty() {
            self.summary_keys = self.summary_keys();
            let dom: Vec<String> = self.domain.dims().iter().map(|d| d.to_string()).collect();
            self.summary_domain = format!("\"{}\"", dom.join(":"));
        }
        let mut values: Vec<String> = Vec::with_capacity(self.summary_keys.len());
        values.push(ofnum.to_string());
        for d in self.domain.dims() {
            let v = decision
                .as_ref()
                .and_then(|dec| dec.values.iter().find(|(n, _)| n == d.name()))
                .map(|(_, v)| crate::logic::format_double(*v))
                .unwrap_or_else(|| "varbalk".into());
            values.push(v);
        }
        values.push(halted.is_some().to_string());
        values.push((ofnum > 0).to_string());
        values.push(if modes.is_empty() {
            "none".to_string()
        } else {
            ModeSet::summary_string(modes)
        });
        for list in lists {
            let mut v = String::new();
            for n in list {
                if let Some(s) = self.slots.iter().find(|s| &s.core.name == n) {
                    if !v.is_empty() {
                        v.push(':');
                    }
                    // `<name>$<entered:.2>$<updates>`.
                    v.push_str(&s.core.name);
                    v.push('$');
                    push_fixed(&mut v, s.core.state_time_entered, 2);
                    v.push('$');
                    s.core.push_update_summary(&mut v);
                }
            }
            if v.is_empty() {
                v.push_str("none");
            }
            values.push(v);
        }
        values.push(if self.completed.is_empty() {
            "none".into()
        } else {
            self.completed.join(":")
        });
        values.push(self.summary_domain.clone());
        values.push(halted.clone().unwrap_or_else(|| "none".into()));
        let mut s = String::with_capacity(256);
        s.push_str("iter=");
        push_uint(&mut s, iter);
        s.push_str(",utc_time=");
        push_fixed(&mut s, now, 2);
        let full = self.rejournal || self.last_summary.len() != values.len();
        self.rejournal = false;
        for (i, v) in values.iter().enumerate() {
            if full || self.last_summary[i] != *v {
                let k = &self.summary_keys[i];
                s.push(',');
                s.push_str(k);
                s.push(if k.starts_with("var=") { ':' } else { '=' });
                s.push_str(v);
            }
        }
        self.last_summary = values;
        posts.push(Post::new("IVPHELM_SUMMARY", s));
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::mission::parse_bhv;

    fn cfg() -> HelmConfig {
        HelmConfig::from_params(
            "alpha",
            &[
                ("domain".into(), "course:0:359:360".into()),
                ("domain".into(), "speed:0:4:41".into()),
            ],
        )
    }

    const WPT: &str = "Behavior = BHV_Waypoint\n{\n name = w\n speed = 2\n points = 0,100\n}\n";

    fn nav(t: f64) -> Vec<Mail> {
        vec![
            Mail::new("NAV_X", 0.0, t),
            Mail::new("NAV_Y", 0.0, t),
            Mail::new("NAV_HEADING", 0.0, t),
            Mail::new("NAV_SPEED", 0.0, t),
        ]
    }

    fn var<'a>(o: &'a Output, v: &str) -> Vec<&'a Value> {
        o.posts
            .iter()
            .filter(|p| p.var == v)
            .map(|p| &p.value)
            .collect()
    }

    #[test]
    fn helm_is_send() {
        fn send<T: Send>() {}
        send::<Helm>();
        send::<Output>();
    }

    #[test]
    fn gates_nav_control_and_first_second() {
        let mut h = Helm::new(cfg(), parse_bhv(WPT, "t").unwrap()).unwrap();
        let o = h.tick(0.0, &[]);
        assert_eq!(o.state, HelmState::Park);
        assert!(var(&o, "IVPHELM_ALLSTOP").is_empty(), "waiting for nav");
        let o = h.tick(0.25, &nav(0.2));
        assert_eq!(
            var(&o, "IVPHELM_ALLSTOP"),
            [&Value::Str("ManualOverride".into())]
        );
        let mut m = nav(0.4);
        m.push(Mail::new("MOOS_MANUAL_OVERRIDE", "false", 0.4));
        let o = h.tick(0.5, &m);
        assert_eq!(o.state, HelmState::Drive);
        assert!(o.iteration.is_none(), "no decision in the first second");
        let o = h.tick(1.0, &[]);
        assert_eq!(o.iteration, Some(1));
        assert_eq!(o.decision.as_ref().and_then(|d| d.heading()), Some(0.0));
        assert_eq!(o.decision.as_ref().and_then(|d| d.speed()), Some(2.0));
        assert_eq!(var(&o, "DESIRED_SPEED"), [&Value::Double(2.0)]);
    }

    #[test]
    fn kept_subscriptions_follow_updates_and_completions() {
        let bhv = "Behavior = BHV_Waypoint\n{\n name = w\n speed = 2\n points = 0,100\n \
                   updates = WUP\n}\n";
        let mut h = Helm::new(cfg(), parse_bhv(bhv, "t").unwrap()).unwrap();
        assert!(h.subscriptions().contains("WUP"));
        assert!(!h.subscriptions().contains("GO"));
        let mut m = nav(0.0);
        m.push(Mail::new("MOOS_MANUAL_OVERRIDE", "false", 0.0));
        h.tick(0.0, &m);
        h.tick(1.0, &[Mail::new("WUP", "condition = GO = true", 1.0)]);
        assert!(h.subscriptions().contains("GO"), "an update's condition");
        assert_eq!(h.subscriptions(), h.build_subscriptions());
        // A partly bad update may still have applied a condition.
        h.tick(
            2.0,
            &[Mail::new("WUP", "condition = GONE = 1 # bogus = 3", 2.0)],
        );
        assert!(h.subscriptions().contains("GONE"));
        assert_eq!(h.subscriptions(), h.build_subscriptions());
    }

    #[test]
    fn skewed_mail_is_dropped_and_errors_halt() {
        let mut h = Helm::new(cfg(), parse_bhv(WPT, "t").unwrap()).unwrap();
        let mut m = nav(0.0);
        m.push(Mail::new("MOOS_MANUAL_OVERRIDE", "false", 0.0));
        h.tick(0.0, &m);
        let o = h.tick(100.0, &[Mail::new("NAV_X", 5.0, 0.0)]);
        assert_eq!(var(&o, "IVPHELM_SKEW").len(), 1);
        assert_eq!(h.info().double_val("NAV_X"), Some(0.0));
        assert!(var(&o, "DESIRED_HEADING").len() == 1);
        // A depth behaviour in a helm without depth: BHV_ERROR, the helm halts before
        // running the waypoint (later in set order) and all-stops.
        let text = format!(
            "Behavior = BHV_ConstantDepth\n{{\n name = d\n duration = no-time-limit\n}}\n{WPT}"
        );
        let mut h = Helm::new(cfg(), parse_bhv(&text, "t").unwrap()).unwrap();
        h.tick(0.0, &m);
        let o = h.tick(1.0, &[]);
        assert_eq!(
            var(&o, "IVPHELM_ALLSTOP"),
            [&Value::Str("BehaviorError".into())]
        );
        assert!(o.decision.is_none());
        assert_eq!(
            var(&o, "BHV_ERROR"),
            [&Value::Str("d: Null IvPDomain given to Behavior".into())]
        );
        assert_eq!(o.reports.len(), 1, "the waypoint did not run");
        assert_eq!(var(&o, "DESIRED_HEADING"), [&Value::Double(0.0)]);
    }

    /// A contact behaviour stand-in that can be disabled.
    #[derive(Debug)]
    struct Contacty;

    impl crate::behaviors::Behavior for Contacty {
        fn kind(&self) -> &'static str {
            "BHV_Contacty"
        }
        fn sub_domain_vars(&self) -> &'static [&'static str] {
            &["speed"]
        }
        fn set_param(
            &mut self,
            _c: &mut crate::behaviors::BehaviorCore,
            _p: &str,
            _v: &str,
        ) -> bool {
            false
        }
        fn on_run_state(
            &mut self,
            core: &mut crate::behaviors::BehaviorCore,
            _ctx: &BhvCtx,
        ) -> Option<IvpFunction> {
            crate::behaviors::zaic_peak(
                &core.domain,
                "speed",
                1.0,
                0.0,
                1.0,
                0.0,
                0.0,
                100.0,
                false,
            )
        }
        fn contact_name(&self) -> Option<&str> {
            Some("gilda")
        }
        fn can_disable(&self) -> bool {
            true
        }
    }

    #[test]
    fn able_filter_disables_enables_and_expunges() {
        let mut h = Helm::new(cfg(), parse_bhv(WPT, "t").unwrap()).unwrap();
        let mut core = crate::behaviors::BehaviorCore::new("BHV_Contacty", &h.domain, &["speed"]);
        core.name = "c".into();
        h.slots.push(Slot {
            bhv: Box::new(Contacty),
            core,
            last_fn: None,
            seed: String::new(),
        });
        let mut m = nav(0.0);
        m.push(Mail::new("MOOS_MANUAL_OVERRIDE", "false", 0.0));
        h.tick(0.0, &m);
        let state = |o: &Output| o.reports.iter().find(|r| r.name == "c").map(|r| r.state);
        let o = h.tick(1.0, &[]);
        assert_eq!(state(&o), Some(RunState::Active));
        let f = |a: &str| Mail::new("BHV_ABLE_FILTER", format!("action={a},contact=gilda"), 1.0);
        let o = h.tick(1.25, &[f("disable")]);
        assert_eq!(state(&o), Some(RunState::Disabled));
        let o = h.tick(1.5, &[f("enable")]);
        assert_eq!(state(&o), Some(RunState::Active));
        let o = h.tick(1.75, &[f("expunge")]);
        assert_eq!(state(&o), Some(RunState::Completed));
        assert!(var(&o, "IVPHELM_LIFE_EVENT")
            .iter()
            .any(|v| matches!(v, Value::Str(s) if s.contains("bname=c,") && s.contains("death"))));
        assert_eq!(h.behavior_names(), ["w"]);
        // Bad filters are ignored.
        h.tick(2.0, &[Mail::new("BHV_ABLE_FILTER", "action=boom", 2.0)]);
    }

    #[test]
    fn start_messages_wait_for_hold_on_apps() {
        let mut c = cfg();
        c.hold_on_apps = vec!["pContactMgr".into()];
        let mut h = Helm::new(c, parse_bhv(WPT, "t").unwrap()).unwrap();
        h.slots[0].core.start_msgs.push(crate::behaviors::BhvPost {
            var: "BCM_ALERT_REQUEST".into(),
            value: Value::Str("id=a".into()),
            key: None,
        });
        let o = h.tick(0.0, &[Mail::new("DB_CLIENTS", "pLogger,", 0.0)]);
        assert!(var(&o, "BCM_ALERT_REQUEST").is_empty());
        let o = h.tick(
            0.25,
            &[Mail::new("DB_CLIENTS", "pLogger,pContactMgr,", 0.2)],
        );
        assert_eq!(var(&o, "BCM_ALERT_REQUEST"), [&Value::Str("id=a".into())]);
        let o = h.tick(0.5, &[]);
        assert!(var(&o, "BCM_ALERT_REQUEST").is_empty(), "posted once");
    }

    #[test]
    fn map_clear_reposts_deduplicated_values() {
        let mut h = Helm::new(cfg(), parse_bhv(WPT, "t").unwrap()).unwrap();
        let mut m = nav(0.0);
        m.push(Mail::new("MOOS_MANUAL_OVERRIDE", "false", 0.0));
        h.tick(0.0, &m);
        let o = h.tick(1.0, &nav(0.9));
        assert_eq!(var(&o, "WPT_INDEX").len(), 1);
        let o = h.tick(1.25, &[Mail::new("NAV_X", 0.1, 1.2)]);
        assert!(var(&o, "WPT_INDEX").is_empty(), "deduplicated");
        let o = h.tick(
            1.5,
            &[
                Mail::new("HELM_MAP_CLEAR", 1.0, 1.4),
                Mail::new("NAV_X", 0.2, 1.4),
            ],
        );
        assert_eq!(
            var(&o, "WPT_INDEX").len(),
            1,
            "re-posted after HELM_MAP_CLEAR"
        );
        assert_eq!(desired_var("course"), "DESIRED_HEADING");
        assert_eq!(desired_var("depth"), "DESIRED_DEPTH");
    }
}
