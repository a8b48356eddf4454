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
//! Also here: standby helms (`standby = secs`: state STANDBY until the primary's
//! `IVPHELM_STATE` heartbeat is older than that, then `PARK+`/`DRIVE+`; a primary that
//! hears another helm not in STANDBY all-stops `DisabledByStandbyHelm` and goes
//! DISABLED), `RESTART_HELM = type1|type2` (the behaviour set rebuilt from the mission,
//! the InfoBuffer kept; type2 re-posts the `initialize` variables; `IVPHELM_RESTARTED`
//! at the next decision), `IVPHELM_REGISTER` for every registration (§4.11),
//! `BHV_IPF` for every new function (chunked, §3.8), `goals_mandatory` with constraint
//! behaviours not counting as goals, and the timing values (`IVPHELM_CPU`,
//! `IVPHELM_CREATE_CPU`, `IVPHELM_LOOP_CPU`, the summary's `*_time` fields) from the
//! caller's [`TickClock`] — all 0 with [`Helm::tick`], which uses [`NoClock`]; the
//! helm itself reads no clock.
//!
//! Not built: disable/enable flags, the platform model (`TURN_RATE`, `pmgen`), and the
//! `nav_grace` warning (an AppCasting run warning; nothing is posted for it). The
//! summary's `warnings=` field is always 0, as in every reference trace (the
//! reference's count is never filled in).

use std::cell::RefCell;
use std::collections::{BTreeMap, BTreeSet};

use super::behavior_set::{build_from_spec, produce, spawn_from_template, Slot, UpdateResult};
use super::config::HelmConfig;
use super::ledger::ContactLedger;
use super::posts::{Dedup, LifeEvent, LifeKind, Post};
use super::register::{self, NewVars};
use super::timing::{IterTiming, NoClock, TickClock};
use super::{BehaviorReport, Decision, Error, HelmState, Mail, Output};
use crate::behaviors::{BhvCtx, HelmDirective, RunState};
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
    /// The parsed mission, kept for `RESTART_HELM` (§4.3).
    mission: MissionSpec,
    /// Configured as a standby helm (`standby`, §4.1).
    standby_helm: bool,
    /// Time of the primary helm's last heartbeat while in STANDBY (0 = none heard).
    standby_heartbeat: f64,
    /// The last `IVPHELM_STATE` posted (DISABLED is posted on change only).
    last_state_post: Option<String>,
    /// Variables registered by deciding iterations (`getNewInfoVars`).
    registered: NewVars,
    /// `IVPHELM_RESTARTED` is due at the next deciding iteration.
    restart_post_pending: bool,
    /// A behaviour aborted the helm (BHV_TestFailure): it posts nothing any more.
    aborted: bool,
    /// Create/solve times of the last deciding iteration and their maxima.
    timing: IterTiming,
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
        h.mission = mission;
        h.populate()?;
        if h.cfg.standby.is_some() {
            h.standby_helm = true;
            h.state = HelmState::Standby;
        }
        Ok(h)
    }

    /// Instantiates the mission's behaviours and templates (startup, and again on
    /// `RESTART_HELM`), with a `spawn` life event (`seed=helm_startup`) for each.
    fn populate(&mut self) -> Result<(), Error> {
        let mut names: Vec<String> = Vec::new();
        let behaviors = self.mission.behaviors.clone();
        for spec in &behaviors {
            let built = build_from_spec(spec, &self.domain, &self.cfg.ownship).map_err(|e| {
                Error::Behavior {
                    line: spec.line,
                    kind: spec.kind.clone(),
                    msg: e.to_string(),
                }
            })?;
            if spec.templating != Templating::Disallow {
                if spec.generic.updates.is_none() {
                    return Err(Error::Behavior {
                        line: spec.line,
                        kind: spec.kind.clone(),
                        msg: "a template needs `updates = VAR`".into(),
                    });
                }
                self.templates.push((spec.clone(), 0));
            }
            let (bhv, mut core) = built;
            if spec.templating == Templating::Spawn {
                // Trial build only; its helm-start messages are still posted (§7.2).
                self.template_start_msgs.append(&mut core.start_msgs);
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
                &self.cfg.ownship,
                &core.name,
                &core.kind,
                self.slots.len() as u64 + 1,
            );
            self.slots.push(Slot {
                bhv,
                core,
                last_fn: None,
                seed: "helm_startup".into(),
            });
        }
        self.bhv_cnt_ever = self.slots.len() as u64;
        for s in &self.slots {
            self.life.push(LifeEvent {
                time: f64::NAN,
                bname: s.core.name.clone(),
                btype: s.core.kind.clone(),
                kind: LifeKind::Spawn,
                seed: "helm_startup".into(),
                post_mortem: String::new(),
            });
        }
        self.subs_generation += 1;
        Ok(())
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
            mission: MissionSpec::default(),
            standby_helm: false,
            standby_heartbeat: 0.0,
            last_state_post: None,
            registered: NewVars::default(),
            restart_post_pending: false,
            aborted: false,
            timing: IterTiming::default(),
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
            s.extend(slot.bhv.dynamic_info_vars());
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
        // The registrations made when the helm connects, before its behaviours exist.
        self.post_standard_registrations(&mut posts);
        self.post_initial_vars(now, &mut posts);
        self.post_all_registrations(&mut posts);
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

    /// `handleInitialVarsPhase1`: posts the `initialize` variables (src-aux
    /// `HELM_VAR_INIT`), registers the deferred ones and `IVPHELM_STATE`.
    fn post_initial_vars(&mut self, now: f64, posts: &mut Vec<Post>) {
        for iv in &self.init_vars {
            if iv.deferred {
                posts.push(Post::new("IVPHELM_REGISTER", iv.var.as_str()));
                continue;
            }
            self.info.set_value(&iv.var, &iv.value, now);
            posts.push(Post {
                var: iv.var.clone(),
                value: iv.value.clone(),
                src_aux: "HELM_VAR_INIT".into(),
            });
        }
        posts.push(Post::new("IVPHELM_REGISTER", "IVPHELM_STATE"));
    }

    /// `IVPHELM_REGISTER` for the standard variables and the override variable.
    fn post_standard_registrations(&self, posts: &mut Vec<Post>) {
        for v in register::STANDARD {
            posts.push(Post::new("IVPHELM_REGISTER", *v));
            if *v == "HELM_MAP_CLEAR" {
                if let Some(o) = &self.cfg.other_override_var {
                    posts.push(Post::new("IVPHELM_REGISTER", o.as_str()));
                }
            }
        }
    }

    /// `registerVariables`: the standard variables, every behaviour's and mode's
    /// variables, and the templates' update variables.
    fn post_all_registrations(&self, posts: &mut Vec<Post>) {
        self.post_standard_registrations(posts);
        for v in self.info_vars() {
            posts.push(Post::new("IVPHELM_REGISTER", v));
        }
        for (t, _) in &self.templates {
            if let Some(u) = &t.generic.updates {
                posts.push(Post::new("IVPHELM_REGISTER", u.as_str()));
            }
        }
    }

    /// The behaviours' and modes' variables in registration order (§4.11).
    fn info_vars(&self) -> Vec<String> {
        let modes: Vec<String> = self.modes.condition_vars().into_iter().collect();
        register::info_vars(&self.slots, &modes)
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
    /// Timing values are 0 ([`NoClock`]); see [`tick_timed`](Self::tick_timed).
    pub fn tick(&mut self, now: f64, mail: &[Mail]) -> Output {
        self.tick_timed(now, mail, &mut NoClock)
    }

    /// [`tick`](Self::tick) with the caller's clock for the CPU and timing reports
    /// (§4.5 steps 2, 19, 22). The decision does not depend on the clock.
    pub fn tick_timed(&mut self, now: f64, mail: &[Mail], clock: &mut dyn TickClock) -> Output {
        let mut out = Output::default();
        if self.aborted {
            out.state = self.state;
            out.aborted = true;
            return out;
        }
        if !self.started {
            out.posts = self.startup(now);
            // In the reference the MOOSDB's copies of the `initialize` posts arrive
            // before the first Iterate, one AppTick after startup (s1_alpha trace:
            // echoes at 6.691 s, first Iterate at 6.944 s), so an `initialize
            // MOOS_MANUAL_OVERRIDE = false` has the helm in DRIVE from its first
            // iteration (s5_echo). A caller that starts and first iterates in one tick
            // gets those echoes here; the bus's own copies later change nothing.
            let echoes: Vec<Mail> = out
                .posts
                .iter()
                .filter(|p| p.src_aux == "HELM_VAR_INIT")
                .map(|p| Mail {
                    var: p.var.clone(),
                    value: p.value.clone(),
                    src: self.cfg.app_name.clone(),
                    src_aux: p.src_aux.clone(),
                    time: now,
                })
                .collect();
            self.on_new_mail(now, &echoes, &mut out.posts);
        }
        self.on_new_mail(now, mail, &mut out.posts);
        self.post_start_msgs(&mut out.posts);
        self.iterate(now, &mut out, clock);
        out.state = self.state;
        out.aborted = self.aborted;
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
            let own = m.src == self.cfg.app_name;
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
                if !own {
                    let v = match &m.value {
                        Value::Str(v) => v.clone(),
                        Value::Double(_) => String::new(),
                    };
                    self.other_helm_state(now, &v, posts);
                }
            }
            if m.var == "RESTART_HELM" {
                if let Value::Str(v) = &m.value {
                    if v == "type1" || v == "type2" {
                        self.restart(now, v == "type2", posts);
                    }
                }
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
        // Standby take-over: the primary's heartbeat is too old (`checkForTakeOver`).
        if self.state == HelmState::Standby && self.standby_heartbeat != 0.0 {
            if let Some(threshold) = self.cfg.standby {
                if now - self.standby_heartbeat > threshold {
                    self.state = if self.has_control {
                        HelmState::Drive
                    } else {
                        HelmState::Park
                    };
                }
            }
        }
    }

    /// `IVPHELM_STATE` from another helm (§4.3): a standby helm in STANDBY notes the
    /// primary's heartbeat; one that already took over hears a tardy primary and
    /// re-posts everything (dedup maps cleared, full summary, the all-stop status
    /// again); a primary yields to a helm that is not in STANDBY.
    fn other_helm_state(&mut self, now: f64, value: &str, posts: &mut Vec<Post>) {
        if self.standby_helm {
            if self.state == HelmState::Standby {
                self.standby_heartbeat = now;
            } else {
                self.map_clear_pending = true;
                self.last_map_clear = None;
                self.rejournal = true;
                self.repost_allstop(posts);
            }
        } else if value != "STANDBY" {
            self.post_allstop("DisabledByStandbyHelm", posts);
            self.state = HelmState::Disabled;
        }
    }

    /// `postAllStop("")`: the current all-stop status posted again, with the zero
    /// decisions unless it is `clear`.
    fn repost_allstop(&mut self, posts: &mut Vec<Post>) {
        if !matches!(self.state, HelmState::Park | HelmState::Drive) {
            return;
        }
        self.no_decision_count = 0;
        posts.push(Post::new("IVPHELM_ALLSTOP", self.allstop_msg.as_str()));
        if self.allstop_msg.eq_ignore_ascii_case("clear") {
            return;
        }
        for d in self.domain.dims() {
            posts.push(Post::new(&desired_var(d.name()), 0.0));
        }
    }

    /// `RESTART_HELM` (§4.3): the behaviour set, modes and engine rebuilt from the
    /// mission, the InfoBuffer kept, dedup maps cleared, registrations and static
    /// reports posted again; `type2` also re-posts the `initialize` variables. The
    /// helm waits its first second again and posts `IVPHELM_RESTARTED = true` at its
    /// next decision. An error rebuilding (impossible for a mission that built once)
    /// leaves the helm MALCONFIG.
    fn restart(&mut self, now: f64, type2: bool, posts: &mut Vec<Post>) {
        self.slots.clear();
        self.templates.clear();
        self.template_start_msgs.clear();
        self.life.clear();
        self.dedup.clear();
        self.mode_last = None;
        self.modes = self.mission.modes.clone();
        self.iteration = 0;
        self.last_solution = None;
        self.completed.clear();
        self.registered.clear();
        self.deferred_done = false;
        self.start_time = now;
        self.restart_post_pending = true;
        if let Err(e) = self.populate() {
            self.malconfig = vec![e.to_string()];
            self.state = HelmState::Malconfig;
            return;
        }
        if type2 {
            self.post_initial_vars(now, posts);
        }
        self.post_all_registrations(posts);
        for f in &self.cfg.behavior_files {
            posts.push(Post::new("PLOGGER_CMD", format!("COPY_FILE_REQUEST = {f}")));
        }
        let dom: Vec<String> = self.domain.dims().iter().map(|d| d.to_string()).collect();
        posts.push(Post::new("IVPHELM_DOMAIN", dom.join(":")));
        posts.push(Post::new("IVPHELM_MODESET", self.modes.modeset_string()));
        // The helm-start messages were posted at the first start; not again.
        for s in &mut self.slots {
            s.core.start_msgs.clear();
        }
        self.template_start_msgs.clear();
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

    fn iterate(&mut self, now: f64, out: &mut Output, clock: &mut dyn TickClock) {
        let posts = &mut out.posts;
        // Step 2: CPU load.
        if self.state != HelmState::Malconfig {
            posts.push(Post::new("IVPHELM_CPU", clock.cpu_load()));
        }
        // Step 3: state (`helmStatusUpdate`): the enabled states follow `has_control`.
        if matches!(self.state, HelmState::Drive | HelmState::Park) {
            self.state = if self.has_control {
                HelmState::Drive
            } else {
                HelmState::Park
            };
        }
        let enabled = matches!(self.state, HelmState::Drive | HelmState::Park);
        let mut text = self.state.as_str().to_string();
        if enabled && self.standby_helm {
            text.push('+');
        }
        // Every iteration, except DISABLED: only when it changes.
        if self.state != HelmState::Disabled || self.last_state_post.as_deref() != Some(&text) {
            posts.push(Post::new("IVPHELM_STATE", text.as_str()));
        }
        self.last_state_post = Some(text);
        if !enabled {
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
        // Step 10: a restarted helm confirms once it decides again.
        if self.restart_post_pending {
            self.restart_post_pending = false;
            posts.push(Post::new("IVPHELM_RESTARTED", "true"));
        }
        self.decide(now, out, clock);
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

    fn decide(&mut self, now: f64, out: &mut Output, clock: &mut dyn TickClock) {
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
        // Per behaviour: its time in the run-state machine, and whether its function
        // was made this iteration (it posted BHV_IPF) rather than reused.
        let mut bhv_cpu: Vec<f64> = Vec::with_capacity(self.slots.len());
        let mut fresh: Vec<bool> = Vec::with_capacity(self.slots.len());
        let mut active_cpu: Vec<f64> = Vec::new();
        let t_create = clock.seconds();
        for (i, slot) in self.slots.iter_mut().enumerate() {
            let ctx = BhvCtx {
                info: &self.info,
                helm_domain: &self.domain,
                now,
                iteration: iter,
                contacts: &self.ledger,
            };
            let t0 = clock.seconds();
            let produced = produce(slot, &ctx, rel, &mut updates);
            bhv_cpu.push(clock.seconds() - t0);
            fresh.push(produced && slot.core.posts.iter().any(|p| p.var == "BHV_IPF"));
            match slot.bhv.take_helm_directive() {
                Some(HelmDirective::Abort) => {
                    // The reference's process dies inside the completion handler:
                    // nothing of this iteration is posted, and nothing after it.
                    self.aborted = true;
                    out.posts
                        .retain(|p| p.var == "IVPHELM_CPU" || p.var == "IVPHELM_STATE");
                    out.aborted = true;
                    return;
                }
                Some(HelmDirective::Stall(secs)) => {
                    out.stall = Some(out.stall.unwrap_or(0.0) + secs);
                }
                None => {}
            }
            let f = slot.last_fn.as_ref().filter(|_| produced);
            match slot.core.state {
                RunState::Active => {
                    lists[0].push(slot.core.name.clone());
                    active_cpu.push(bhv_cpu[i]);
                }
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
        let t_solve = clock.seconds();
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
        let t_end = clock.seconds();
        self.timing.record(t_solve - t_create, t_end - t_solve);
        // Pieces of the functions made this iteration and of the ones reused.
        let (mut pcs_formed, mut pcs_cached) = (0usize, 0usize);
        for &i in &fn_slots {
            let n = self.slots[i].last_fn.as_ref().map_or(0, |f| f.len());
            if fresh.get(i).copied().unwrap_or(false) {
                pcs_formed += n;
            } else {
                pcs_cached += n;
            }
        }
        let goal_active = fn_slots.iter().any(|&i| !self.slots[i].bhv.is_constraint());
        let new_vars = self.registered.take_new(self.info_vars());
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
        // Step 14: registrations of variables new behaviours (or updates) brought.
        for v in new_vars {
            posts.push(Post::new("IVPHELM_REGISTER", v));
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
                if p.var == "BHV_IPF" {
                    // Chunked, not stored, not deduplicated; src-aux = the behaviour.
                    if let Value::Str(whole) = &p.value {
                        let mut id = String::with_capacity(21 + slot.core.name.len());
                        id.push_str(&slot.core.name);
                        id.push('^');
                        push_uint(&mut id, iter);
                        for chunk in crate::ivp::encode::packets(whole, &id) {
                            posts.push(Post {
                                var: "BHV_IPF".into(),
                                value: Value::Str(chunk),
                                src_aux: slot.core.name.clone(),
                            });
                        }
                    }
                    continue;
                }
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
        let report = SummaryIn {
            now,
            iter,
            ofnum,
            pcs: (pcs_formed, pcs_cached),
            goal_active,
            decision: &decision,
            halted: &halted,
            modes: &mode_vals,
            lists: &lists,
            active_cpu: &active_cpu,
        };
        self.post_summary(&report, posts);
        posts.push(Post::new("IVPHELM_IPF_CNT", ofnum as f64));
        posts.push(Post::new("IVPHELM_TOTAL_PCS_FORMED", pcs_formed as f64));
        posts.push(Post::new("IVPHELM_TOTAL_PCS_CACHED", pcs_cached as f64));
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
        // Step 22: timing, then the update-variable map (recomputed with the state
        // variables).
        posts.push(Post::new("IVPHELM_CREATE_CPU", self.timing.create));
        posts.push(Post::new("IVPHELM_LOOP_CPU", self.timing.loop_time()));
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
        let mut k: Vec<String> = [
            "ofnum",
            "total_pcs_formed",
            "total_pcs_cached",
            "warnings",
            "solve_time",
            "create_time",
            "max_create_time",
            "max_solve_time",
            "max_loop_time",
            "loop_time",
        ]
        .iter()
        .map(|x| x.to_string())
        .collect();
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
            "running_bhvs",
            "active_bhvs",
            "disabled_bhvs",
            "idle_bhvs",
            "completed_bhvs",
            "ivpdomain",
            "halt_msg",
        ] {
            k.push(x.to_string());
        }
        k
    }

    /// `IVPHELM_SUMMARY` (§4.10): `iter`, `utc_time`, then the fields that changed since
    /// the previous report (all of them in a full report), in the reference's order.
    /// Active behaviours are listed as `name$entered$pwt$pcs$cpu$updates$ipfs$$`,
    /// the others as `name$entered$updates`.
    fn post_summary(&mut self, r: &SummaryIn, posts: &mut Vec<Post>) {
        if self.summary_keys.is_empty() {
            self.summary_keys = self.summary_keys();
            let dom: Vec<String> = self.domain.dims().iter().map(|d| d.to_string()).collect();
            self.summary_domain = format!("\"{}\"", dom.join(":"));
        }
        let fixed2 = |v: f64| {
            let mut s = String::new();
            push_fixed(&mut s, v, 2);
            s
        };
        let t = &self.timing;
        let mut values: Vec<String> = Vec::with_capacity(self.summary_keys.len());
        values.push(r.ofnum.to_string());
        values.push(r.pcs.0.to_string());
        values.push(r.pcs.1.to_string());
        values.push("0".to_string());
        values.push(fixed2(t.solve));
        values.push(fixed2(t.create));
        values.push(fixed2(t.max_create));
        values.push(fixed2(t.max_solve));
        values.push(fixed2(t.max_loop));
        values.push(fixed2(t.loop_time()));
        for d in self.domain.dims() {
            let v = r
                .decision
                .as_ref()
                .and_then(|dec| dec.values.iter().find(|(n, _)| n == d.name()))
                .map(|(_, v)| crate::logic::format_double(*v))
                .unwrap_or_else(|| "varbalk".into());
            values.push(v);
        }
        values.push(r.halted.is_some().to_string());
        values.push(r.goal_active.to_string());
        values.push(if r.modes.is_empty() {
            "none".to_string()
        } else {
            ModeSet::summary_string(r.modes)
        });
        // lists: active, running, idle, disabled; reported running, active, disabled, idle.
        for li in [1usize, 0, 3, 2] {
            let mut v = String::new();
            for (k, n) in r.lists[li].iter().enumerate() {
                let Some(s) = self.slots.iter().find(|s| &s.core.name == n) else {
                    continue;
                };
                if !v.is_empty() {
                    v.push(':');
                }
                v.push_str(&s.core.name);
                v.push('$');
                push_fixed(&mut v, s.core.state_time_entered, 2);
                if li == 0 {
                    v.push('$');
                    push_fixed(&mut v, s.core.pwt, 5);
                    v.push('$');
                    push_uint(&mut v, s.last_fn.as_ref().map_or(0, |f| f.len()) as u64);
                    v.push('$');
                    push_fixed(&mut v, r.active_cpu.get(k).copied().unwrap_or(0.0), 5);
                }
                v.push('$');
                s.core.push_update_summary(&mut v);
                if li == 0 {
                    v.push_str("$1$$");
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
        values.push(r.halted.clone().unwrap_or_else(|| "none".into()));
        let mut s = String::with_capacity(256);
        s.push_str("iter=");
        push_uint(&mut s, r.iter);
        s.push_str(",utc_time=");
        push_fixed(&mut s, r.now, 2);
        let full = self.rejournal || self.last_summary.len() != values.len();
        self.rejournal = false;
        // The decision is one field for the diff: any changed variable reposts them all.
        let is_var = |i: usize| self.summary_keys[i].starts_with("var=");
        let var_changed = full
            || values
                .iter()
                .enumerate()
                .any(|(i, v)| is_var(i) && self.last_summary[i] != *v);
        for (i, v) in values.iter().enumerate() {
            let changed = if is_var(i) {
                var_changed
            } else {
                full || self.last_summary[i] != *v
            };
            if changed {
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

/// What one iteration's `IVPHELM_SUMMARY` reports.
struct SummaryIn<'a> {
    now: f64,
    iter: u64,
    ofnum: usize,
    /// Pieces formed this iteration and reused from the previous one.
    pcs: (usize, usize),
    goal_active: bool,
    decision: &'a Option<Decision>,
    halted: &'a Option<String>,
    modes: &'a [(String, String)],
    /// Active, running, idle, disabled behaviour names.
    lists: &'a [Vec<String>; 4],
    /// CPU time of each active behaviour (order of `lists[0]`).
    active_cpu: &'a [f64],
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::engine::posts::value_text;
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

    fn cfg_with(k: &str, v: &str) -> HelmConfig {
        HelmConfig::from_params(
            "alpha",
            &[
                ("domain".into(), "course:0:359:360".into()),
                ("domain".into(), "speed:0:4:41".into()),
                (k.into(), v.into()),
            ],
        )
    }

    fn drive_mail(t: f64) -> Vec<Mail> {
        let mut m = nav(t);
        m.push(Mail::new("MOOS_MANUAL_OVERRIDE", "false", t));
        m
    }

    fn text(v: &[&Value]) -> Vec<String> {
        v.iter().map(|x| value_text(x)).collect()
    }

    fn from(var: &str, v: &str, t: f64, src: &str) -> Mail {
        let mut m = Mail::new(var, v, t);
        m.src = src.into();
        m
    }

    #[test]
    fn standby_helm_waits_for_the_primary_then_takes_over() {
        let c = cfg_with("standby", "2");
        let mut h = Helm::new(c, parse_bhv(WPT, "t").unwrap()).unwrap();
        let o = h.tick(0.0, &drive_mail(0.0));
        assert_eq!(o.state, HelmState::Standby);
        assert_eq!(text(&var(&o, "IVPHELM_STATE")), ["STANDBY"]);
        // Heartbeats of the primary keep it in standby, without decisions.
        for k in 1..=4 {
            let t = f64::from(k);
            let o = h.tick(t, &[from("IVPHELM_STATE", "DRIVE", t - 0.1, "pHelmIvP_A")]);
            assert_eq!(o.state, HelmState::Standby, "t={t}");
            assert!(o.decision.is_none());
            assert!(var(&o, "DESIRED_HEADING").is_empty());
        }
        // 2 s without a heartbeat: not yet (last one at 4).
        let o = h.tick(5.5, &[]);
        assert_eq!(o.state, HelmState::Standby);
        // More than 2 s: the standby helm drives (it has control) and says DRIVE+.
        let o = h.tick(6.25, &nav(6.2));
        assert_eq!(o.state, HelmState::Drive);
        assert_eq!(text(&var(&o, "IVPHELM_STATE")), ["DRIVE+"]);
        assert!(o.decision.is_some(), "the first second counts from start");
        assert_eq!(var(&o, "DESIRED_SPEED"), [&Value::Double(2.0)]);
        // A tardy primary: everything is posted again (the full summary).
        let o = h.tick(6.5, &[from("IVPHELM_STATE", "DRIVE", 6.4, "pHelmIvP_A")]);
        assert_eq!(o.state, HelmState::Drive);
        let summ = text(&var(&o, "IVPHELM_SUMMARY"));
        assert!(summ[0].contains("ivpdomain="), "{summ:?}");
    }

    #[test]
    fn standby_helm_without_control_parks_with_plus() {
        let c = cfg_with("standby", "1");
        let mut h = Helm::new(c, parse_bhv(WPT, "t").unwrap()).unwrap();
        h.tick(0.0, &nav(0.0));
        h.tick(0.5, &[from("IVPHELM_STATE", "PARK", 0.4, "pHelmIvP_A")]);
        let o = h.tick(2.0, &[]);
        assert_eq!(o.state, HelmState::Park);
        assert_eq!(text(&var(&o, "IVPHELM_STATE")), ["PARK+"]);
        assert_eq!(text(&var(&o, "IVPHELM_ALLSTOP")), ["ManualOverride"]);
    }

    #[test]
    fn primary_yields_to_a_standby_helm_that_took_over() {
        let mut h = Helm::new(cfg(), parse_bhv(WPT, "t").unwrap()).unwrap();
        h.tick(0.0, &drive_mail(0.0));
        let o = h.tick(1.0, &[]);
        assert!(o.decision.is_some());
        // Another helm's STANDBY heartbeat changes nothing.
        let o = h.tick(1.25, &[from("IVPHELM_STATE", "STANDBY", 1.2, "pHelmIvP_B")]);
        assert_eq!(o.state, HelmState::Drive);
        let o = h.tick(1.5, &[from("IVPHELM_STATE", "DRIVE+", 1.4, "pHelmIvP_B")]);
        assert_eq!(o.state, HelmState::Disabled);
        assert_eq!(text(&var(&o, "IVPHELM_ALLSTOP")), ["DisabledByStandbyHelm"]);
        assert_eq!(var(&o, "DESIRED_HEADING"), [&Value::Double(0.0)]);
        assert_eq!(text(&var(&o, "IVPHELM_STATE")), ["DISABLED"]);
        // DISABLED is posted only when it changes, and the helm decides no more.
        let o = h.tick(1.75, &nav(1.7));
        assert!(var(&o, "IVPHELM_STATE").is_empty());
        assert!(o.decision.is_none() && var(&o, "DESIRED_HEADING").is_empty());
        // Its own echo does not count as another helm.
        let mut h = Helm::new(cfg(), parse_bhv(WPT, "t").unwrap()).unwrap();
        h.tick(0.0, &drive_mail(0.0));
        let o = h.tick(1.0, &[from("IVPHELM_STATE", "DRIVE", 0.9, "pHelmIvP")]);
        assert_eq!(o.state, HelmState::Drive);
    }

    #[test]
    fn restart_helm_rebuilds_the_behaviours() {
        let bhv = "initialize GO = true\nBehavior = BHV_Waypoint\n{\n name = w\n \
                   speed = 2\n points = 0,100\n condition = GO = true\n endflag = GO = false\n}\n";
        let mut h = Helm::new(cfg(), parse_bhv(bhv, "t").unwrap()).unwrap();
        h.tick(0.0, &drive_mail(0.0));
        for k in 4..=8 {
            h.tick(f64::from(k) * 0.25, &nav(f64::from(k) * 0.25 - 0.1));
        }
        assert_eq!(h.iteration(), 5);
        let o = h.tick(2.25, &[Mail::new("RESTART_HELM", "type1", 2.2)]);
        let regs = text(&var(&o, "IVPHELM_REGISTER"));
        assert!(regs.contains(&"RESTART_HELM".to_string()) && regs.contains(&"GO".to_string()));
        assert_eq!(var(&o, "IVPHELM_DOMAIN").len(), 1);
        assert!(
            var(&o, "GO").is_empty(),
            "type1 keeps the initialize values"
        );
        assert!(o.decision.is_none(), "the first second again");
        let o = h.tick(3.25, &nav(3.2));
        assert_eq!(h.iteration(), 1);
        assert_eq!(text(&var(&o, "IVPHELM_RESTARTED")), ["true"]);
        assert!(o.decision.is_some());
        let o = h.tick(3.5, &nav(3.4));
        assert!(var(&o, "IVPHELM_RESTARTED").is_empty(), "once");
        // type2 posts the initialize variables again.
        let o = h.tick(3.75, &[Mail::new("RESTART_HELM", "type2", 3.7)]);
        assert_eq!(text(&var(&o, "GO")), ["true"]);
        // Anything else is ignored.
        let o = h.tick(4.0, &[Mail::new("RESTART_HELM", "now", 3.9)]);
        assert!(var(&o, "IVPHELM_REGISTER").is_empty());
    }

    #[test]
    fn goals_mandatory_needs_a_goal_behaviour() {
        let speed_only = |goals: &str| {
            HelmConfig::from_params(
                "alpha",
                &[
                    ("domain".into(), "speed:0:4:41".into()),
                    ("goals_mandatory".into(), goals.into()),
                ],
            )
        };
        let cap = "Behavior = BHV_MaxSpeed\n{\n name = ms\n max_speed = 1\n}\n";
        let mut h = Helm::new(speed_only("true"), parse_bhv(cap, "t").unwrap()).unwrap();
        h.tick(0.0, &drive_mail(0.0));
        let o = h.tick(1.0, &nav(0.9));
        assert!(o.decision.is_none());
        assert_eq!(text(&var(&o, "IVPHELM_ALLSTOP")), ["NoGoalBehavior"]);
        let summ = text(&var(&o, "IVPHELM_SUMMARY"));
        assert!(summ[0].contains("active_goal=false"), "{summ:?}");
        // Without goals_mandatory the constraint alone decides.
        let mut h = Helm::new(speed_only("false"), parse_bhv(cap, "t").unwrap()).unwrap();
        h.tick(0.0, &drive_mail(0.0));
        let o = h.tick(1.0, &nav(0.9));
        assert!(o.decision.is_some());
        // With a goal behaviour beside it, goals_mandatory is satisfied.
        let spd = "Behavior = BHV_ConstantSpeed\n{\n name = cs\n speed = 3\n \
                   duration = no-time-limit\n}\n";
        let both = format!("{cap}{spd}");
        let mut h = Helm::new(speed_only("true"), parse_bhv(&both, "t").unwrap()).unwrap();
        h.tick(0.0, &drive_mail(0.0));
        let o = h.tick(1.0, &nav(0.9));
        assert!(o.decision.is_some(), "{:?}", var(&o, "IVPHELM_ALLSTOP"));
        assert!(text(&var(&o, "IVPHELM_SUMMARY"))[0].contains("active_goal=true"));
    }

    #[test]
    fn test_failure_crash_silences_the_helm_and_hang_stalls() {
        let bhv = format!("Behavior = BHV_TestFailure\n{{\n name = tf\n duration = 1\n}}\n{WPT}");
        let mut h = Helm::new(cfg(), parse_bhv(&bhv, "t").unwrap()).unwrap();
        h.tick(0.0, &drive_mail(0.0));
        let o = h.tick(1.0, &nav(0.9));
        assert!(o.decision.is_some() && !o.aborted);
        let o = h.tick(2.25, &nav(2.2));
        assert!(o.aborted);
        assert!(o.decision.is_none());
        assert!(
            o.posts
                .iter()
                .all(|p| p.var == "IVPHELM_CPU" || p.var == "IVPHELM_STATE"),
            "{:?}",
            o.posts
        );
        let o = h.tick(2.5, &nav(2.4));
        assert!(o.aborted && o.posts.is_empty() && o.decision.is_none());

        let bhv = format!(
            "Behavior = BHV_TestFailure\n{{\n name = tf\n duration = 1\n \
             failure_type = hang,4\n}}\n{WPT}"
        );
        let mut h = Helm::new(cfg(), parse_bhv(&bhv, "t").unwrap()).unwrap();
        h.tick(0.0, &drive_mail(0.0));
        h.tick(1.0, &nav(0.9));
        let o = h.tick(2.25, &nav(2.2));
        assert_eq!(o.stall, Some(4.0));
        assert!(!o.aborted && o.decision.is_some());
        let o = h.tick(2.5, &nav(2.4));
        assert_eq!(o.stall, None, "once");
    }

    #[test]
    fn functions_are_posted_as_bhv_ipf_packets() {
        let mut h = Helm::new(cfg(), parse_bhv(WPT, "t").unwrap()).unwrap();
        h.tick(0.0, &drive_mail(0.0));
        let o = h.tick(1.0, &nav(0.9));
        let ipf: Vec<&Post> = o.posts.iter().filter(|p| p.var == "BHV_IPF").collect();
        assert!(!ipf.is_empty());
        let first = value_text(&ipf[0].value);
        assert!(first.starts_with("P,w^1,1,"), "{first}");
        assert!(first.contains("1:w,"), "context iteration:name: {first}");
        assert!(ipf.iter().all(|p| p.src_aux == "w"));
        // Every iteration with a function posts it again.
        let o = h.tick(1.25, &[]);
        let again = o.posts.iter().find(|p| p.var == "BHV_IPF").unwrap();
        assert!(value_text(&again.value).starts_with("P,w^2,1,"));
        assert_eq!(var(&o, "IVPHELM_TOTAL_PCS_CACHED"), [&Value::Double(0.0)]);
    }

    #[test]
    fn registrations_follow_the_reference_order() {
        let bhv = "Behavior = BHV_Waypoint\n{\n name = w\n speed = 2\n points = 0,100\n \
                   condition = DEPLOY = true\n updates = WUP\n}\n";
        let mut h = Helm::new(cfg(), parse_bhv(bhv, "t").unwrap()).unwrap();
        let o = h.tick(0.0, &[]);
        let regs = text(&var(&o, "IVPHELM_REGISTER"));
        assert_eq!(
            &regs[..6],
            [
                "DB_CLIENTS",
                "MOOS_MANUAL_OVERIDE",
                "MOOS_MANUAL_OVERRIDE",
                "RESTART_HELM",
                "IVPHELM_REJOURNAL",
                "BHV_ABLE_FILTER"
            ]
        );
        for v in ["DEPLOY", "WUP", "IVPHELM_STATE", "NAV_X"] {
            assert!(regs.contains(&v.to_string()), "{v}: {regs:?}");
        }
        let mut m = drive_mail(0.25);
        m.push(Mail::new("DEPLOY", "true", 0.25));
        h.tick(0.25, &m);
        // The first decision registers the behaviours' variables again (the
        // reference's first `getNewInfoVars`), in behaviour-set order.
        let o = h.tick(1.0, &[]);
        assert_eq!(
            text(&var(&o, "IVPHELM_REGISTER")),
            ["DEPLOY", "NAV_X", "NAV_Y", "NAV_SPEED", "WUP"]
        );
        // An update bringing a new condition variable registers it once.
        let o = h.tick(1.25, &[Mail::new("WUP", "condition = GO = true", 1.2)]);
        assert_eq!(text(&var(&o, "IVPHELM_REGISTER")), ["GO"]);
        let o = h.tick(1.5, &[]);
        assert!(var(&o, "IVPHELM_REGISTER").is_empty());
    }

    /// A clock that advances 10 ms per reading, with a fixed CPU load.
    struct StepClock(f64);

    impl TickClock for StepClock {
        fn seconds(&mut self) -> f64 {
            self.0 += 0.01;
            self.0
        }
        fn cpu_load(&mut self) -> f64 {
            12.5
        }
    }

    #[test]
    fn timed_ticks_report_the_callers_clock() {
        let mut h = Helm::new(cfg(), parse_bhv(WPT, "t").unwrap()).unwrap();
        let mut clock = StepClock(0.0);
        h.tick_timed(0.0, &drive_mail(0.0), &mut clock);
        let o = h.tick_timed(1.0, &nav(0.9), &mut clock);
        assert_eq!(var(&o, "IVPHELM_CPU"), [&Value::Double(12.5)]);
        assert_eq!(o.posts[0].var, "IVPHELM_CPU", "first post of the iteration");
        // One behaviour: create = its 10 ms + the reading before it; solve 10 ms.
        let create = match var(&o, "IVPHELM_CREATE_CPU")[..] {
            [Value::Double(c)] => *c,
            ref other => panic!("{other:?}"),
        };
        assert!((create - 0.03).abs() < 1e-9, "{create}");
        let summ = text(&var(&o, "IVPHELM_SUMMARY"));
        assert!(summ[0].contains("create_time=0.03,"), "{summ:?}");
        assert!(summ[0].contains("solve_time=0.01,"), "{summ:?}");
        assert!(summ[0].contains("w$1.00$100.00000$"), "{summ:?}");
        // The decision does not depend on the clock.
        let mut plain = Helm::new(cfg(), parse_bhv(WPT, "t").unwrap()).unwrap();
        plain.tick(0.0, &drive_mail(0.0));
        assert_eq!(plain.tick(1.0, &nav(0.9)).decision, o.decision);
    }

    #[test]
    fn an_initialized_override_drives_from_the_first_iteration() {
        let bhv = format!("initialize MOOS_MANUAL_OVERRIDE = false\n{WPT}");
        let mut h = Helm::new(cfg(), parse_bhv(&bhv, "t").unwrap()).unwrap();
        let o = h.tick(0.0, &nav(0.0));
        assert_eq!(text(&var(&o, "MOOS_MANUAL_OVERRIDE")), ["false"]);
        assert_eq!(o.state, HelmState::Drive);
        assert_eq!(text(&var(&o, "IVPHELM_STATE")), ["DRIVE"]);
        assert!(var(&o, "IVPHELM_ALLSTOP").is_empty(), "no ManualOverride");
    }
}
