//! Behaviours: the [`Behavior`] trait every behaviour type implements, the generic
//! per-behaviour state they all share ([`BehaviorCore`], MOOS-IvP's `IvPBehavior`), and
//! the factory from `BHV_*` type names (spec §5.3, §5.4, §5.7, §8).
//!
//! The split mirrors the reference: everything a `.bhv` file can say about *any*
//! behaviour (name, priority, conditions, duration, flags, updates, post mappings) lives
//! in [`BehaviorCore`] and is handled by the engine's run-state machine
//! (`engine::behavior_set`, §4.7); a behaviour type only validates its own parameters
//! and turns the situation into an IvP function in [`Behavior::on_run_state`].
//!
//! Behaviour posts are buffered in the core ([`BehaviorCore::posts`]) and flushed by the
//! engine after all behaviours ran (§4.6, quirk §14.8).

pub mod avd_colregs;
pub mod avd_colregs_v22;
pub mod avoid_collision;
pub mod avoid_obstacle_v21;
pub mod avoid_obstacle_v24;
pub mod constant_depth;
pub mod constant_heading;
pub mod constant_speed;
pub mod contact_base;
pub mod convoy;
pub mod cut_range;
pub mod loiter;
pub mod loiter_engine;
pub mod obstacle_model;
pub mod reflect;
pub mod shadow;
pub mod station_keep;
pub mod trail;
pub mod waypoint;

// Issue 15, part A: the non-contact behaviours and their shared helpers.
pub mod bearing_line;
pub mod course_speed;
pub mod fixed_turn;
pub mod full_stop;
pub mod go_to_depth;
pub mod heading_change;
pub mod hs_line;
pub mod leg_run;
pub mod max_depth;
pub mod max_speed;
pub mod memory_turn_limit;
pub mod nav;
pub mod op_region;
pub mod periodic_speed;
pub mod periodic_surface;
pub mod pmodel_view;
pub mod test_failure;
#[cfg(test)]
mod test_support;
pub mod timer;
pub mod turn_gen;
pub mod zig_zag;

use crate::geometry::push_uint;
use crate::ivp::{Domain, IvpFunction};
use crate::logic::macros::BehaviorMacros;
use crate::logic::{expand_macros, FlagDest, FlagSpec, InfoBuffer, MacroLookup, Value};
use crate::mission::bhv::DurationLimit;
use crate::mission::GenericParams;

/// What the engine hands a behaviour each time it runs.
#[derive(Debug, Clone, Copy)]
pub struct BhvCtx<'a> {
    /// The helm's InfoBuffer (current values of every variable).
    pub info: &'a InfoBuffer,
    /// The helm's decision domain.
    pub helm_domain: &'a Domain,
    /// Current time, seconds.
    pub now: f64,
    /// Helm iteration number.
    pub iteration: u64,
    /// The contact ledger (other vehicles' latest reports, §4.13).
    pub contacts: &'a crate::engine::ContactLedger,
}

/// One buffered behaviour post.
#[derive(Debug, Clone, PartialEq)]
pub struct BhvPost {
    /// Variable (after `post_mapping`).
    pub var: String,
    /// Value.
    pub value: Value,
    /// Dedup key; `None` = repeatable (always posted, §4.8).
    pub key: Option<String>,
}

/// Run states of §4.7.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum RunState {
    /// Before the first iteration.
    #[default]
    Unset,
    /// Conditions false (or starved).
    Idle,
    /// Conditions true, no function this iteration.
    Running,
    /// Running and produced a function.
    Active,
    /// Disabled (`BHV_ABLE_FILTER`).
    Disabled,
    /// Completed (removed at the end of the iteration).
    Completed,
}

impl RunState {
    /// The reference's state names.
    pub fn as_str(self) -> &'static str {
        match self {
            RunState::Unset => "",
            RunState::Idle => "idle",
            RunState::Running => "running",
            RunState::Active => "active",
            RunState::Disabled => "disabled",
            RunState::Completed => "completed",
        }
    }
}

/// A behaviour type (§8). Implementations keep their own parameters and state; the
/// generic state is passed in as `core`.
pub trait Behavior: std::fmt::Debug + Send {
    /// Registered type name, e.g. `BHV_Waypoint`.
    fn kind(&self) -> &'static str;
    /// Names of the decision variables the behaviour's functions use, in order.
    fn sub_domain_vars(&self) -> &'static [&'static str];
    /// Handles a behaviour-specific parameter; `false` = unknown or invalid.
    fn set_param(&mut self, core: &mut BehaviorCore, param: &str, value: &str) -> bool;
    /// Called once on the fresh core, before any configuration line: the reference's
    /// constructor-time generic settings (e.g. BHV_PeriodicSpeed's default flags).
    fn init_core(&mut self, _core: &mut BehaviorCore) {}
    /// Called after configuration and after every successful update.
    fn on_set_param_complete(&mut self, _core: &mut BehaviorCore) {}
    /// Called once after the initial configuration (also for template trial builds):
    /// messages pushed to `core.start_msgs` are posted once at helm start (§4.2 step 7,
    /// e.g. a contact behaviour's `BCM_ALERT_REQUEST`).
    fn on_helm_start(&mut self, _core: &mut BehaviorCore) {}
    /// The type's default for `duration` when none is configured (§8.4).
    fn default_duration(&self) -> Option<f64> {
        None
    }
    /// Extra InfoBuffer variables the behaviour reads (registered by the helm).
    fn info_vars(&self) -> &'static [&'static str] {
        &[]
    }
    /// InfoBuffer variables named by the configuration (e.g. a `mark_variable`),
    /// registered like [`info_vars`](Self::info_vars).
    fn dynamic_info_vars(&self) -> Vec<String> {
        Vec::new()
    }
    /// Called every iteration with the new state.
    fn on_every_state(&mut self, _core: &mut BehaviorCore, _ctx: &BhvCtx, _state: RunState) {}
    /// Called every idle iteration.
    fn on_idle_state(&mut self, _core: &mut BehaviorCore, _ctx: &BhvCtx) {}
    /// Called on a running/active → idle transition.
    fn on_run_to_idle(&mut self, _core: &mut BehaviorCore, _ctx: &BhvCtx) {}
    /// Called on an idle → running transition.
    fn on_idle_to_run(&mut self, _core: &mut BehaviorCore, _ctx: &BhvCtx) {}
    /// Called on active → running without a function.
    fn on_inactive_state(&mut self, _core: &mut BehaviorCore, _ctx: &BhvCtx) {}
    /// Called when the behaviour completes.
    fn on_complete_state(&mut self, _core: &mut BehaviorCore, _ctx: &BhvCtx) {}
    /// `false`: reuse last iteration's function instead of calling `on_run_state`.
    fn on_run_state_prior(&mut self, _core: &mut BehaviorCore, _ctx: &BhvCtx) -> bool {
        true
    }
    /// Produces this iteration's objective function, if any.
    fn on_run_state(&mut self, core: &mut BehaviorCore, ctx: &BhvCtx) -> Option<IvpFunction>;
    /// The contact this behaviour is about (contact behaviours, §5.4 `contact`). A
    /// dynamically spawned behaviour whose contact has left the ledger completes
    /// (§4.7), and the ledger keeps named contacts twice as long (§4.13).
    fn contact_name(&self) -> Option<&str> {
        None
    }
    /// True if `BHV_ABLE_FILTER` may disable/enable/expunge this behaviour (contact
    /// behaviours with `can_disable = true`, §8.12).
    fn can_disable(&self) -> bool {
        false
    }
    /// The obstacle this behaviour avoids, matched by `BHV_ABLE_FILTER =
    /// obstacle_id=<id>,...` (obstacle behaviours, §8.8).
    fn obstacle_id(&self) -> Option<&str> {
        None
    }
    /// Text for the `post_mortem=` field of the behaviour's death life event (§7.3).
    fn post_mortem(&self) -> String {
        String::new()
    }
    /// Behaviour-specific macro (§5.7), consulted before the generic ones.
    fn macro_value(&self, _name: &str) -> Option<String> {
        None
    }
    /// Checks the parameters as a whole after every line was applied (the reference's
    /// `checkParamCollective`); an error refuses the behaviour.
    fn check_params(&self) -> Result<(), String> {
        Ok(())
    }
    /// True for constraint behaviours (MaxDepth, MaxSpeed, MemoryTurnLimit): their
    /// functions do not count as goals for `goals_mandatory` (§4.1, §8.5).
    fn is_constraint(&self) -> bool {
        false
    }
    /// A request to the helm process itself, taken once after the behaviour ran
    /// (BHV_TestFailure's simulated crash or stall, §8.22).
    fn take_helm_directive(&mut self) -> Option<HelmDirective> {
        None
    }
}

/// What a behaviour may ask of the helm process (§8.22).
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum HelmDirective {
    /// Abort: the helm stops posting anything, as a crashed pHelmIvP would.
    Abort,
    /// Stall the iteration for this many seconds (busy-wait in the reference).
    Stall(f64),
}

/// The generic state of one behaviour instance (MOOS-IvP `IvPBehavior`).
#[derive(Debug, Clone)]
pub struct BehaviorCore {
    /// Instance name.
    pub name: String,
    /// Type name.
    pub kind: String,
    /// Ownship name (`us`).
    pub us: String,
    /// Generic parameters (conditions, flags, duration settings, ...).
    pub params: GenericParams,
    /// Priority weight.
    pub pwt: f64,
    /// The behaviour's sub-domain of the helm domain (empty if a variable is missing).
    pub domain: Domain,
    /// Perpetual: never removed on completion.
    pub perpetual: bool,
    /// Completed (set by `set_complete` when not perpetual).
    pub completed: bool,
    /// Disabled by `BHV_ABLE_FILTER`.
    pub disabled: bool,
    /// `false` after a `BHV_ERROR` this iteration (the helm halts).
    pub state_ok: bool,
    /// Duration limit in seconds (`None` = unlimited).
    pub duration: Option<f64>,
    /// Duration clock.
    pub duration_started: bool,
    /// When the duration clock started.
    pub duration_start_time: f64,
    /// Idle time accumulated since the duration clock started.
    pub duration_idle_time: f64,
    /// A duration reset was requested.
    pub duration_reset_pending: bool,
    /// Message time of the last `duration_reset` variable posting seen.
    pub duration_reset_seen: Option<f64>,
    /// Buffered posts of this iteration.
    pub posts: Vec<BhvPost>,
    /// Generic and behaviour-specific macros.
    pub macros: BehaviorMacros,
    /// Good and total update counts.
    pub good_updates: u32,
    /// Bad update count.
    pub bad_updates: u32,
    /// Last successfully applied update string.
    pub last_update: Option<String>,
    /// Spawn base name if dynamically spawned.
    pub spawn_prefix: Option<String>,
    /// Iterations this behaviour has been run.
    pub bhv_iter: u64,
    /// Current run state.
    pub state: RunState,
    /// Time the current state was entered.
    pub state_time_entered: f64,
    /// Configflags posted since the last configuration change.
    pub config_posted: bool,
    /// Last failed condition (for the status `pc=` field).
    pub failed_condition: Option<String>,
    /// Accumulated running time (for `DUR_RUN_TIME`).
    pub run_time: f64,
    /// Accumulated idle time (for `DUR_IDLE_TIME`).
    pub idle_time: f64,
    /// Time of the last run/idle accounting.
    pub last_tick: Option<f64>,
    /// Pieces in the last function (for status reports).
    pub last_pieces: usize,
    /// Helm-start messages collected at configuration time.
    pub start_msgs: Vec<BhvPost>,
    /// Built from a spec with `templating = spawn|clone` (MOOS-IvP
    /// `isDynamicallySpawnable`): contact and obstacle templates then post their alert
    /// requests at helm start.
    pub spawnable: bool,
}

/// Lookup chain: behaviour-specific macros, then the generic ones.
struct Chain<'a> {
    specific: &'a dyn Fn(&str) -> Option<String>,
    generic: &'a mut BehaviorMacros,
}

impl MacroLookup for Chain<'_> {
    fn macro_value(&mut self, name: &str) -> Option<String> {
        (self.specific)(name).or_else(|| self.generic.macro_value(name))
    }
}

impl BehaviorCore {
    /// A fresh core for a behaviour of type `kind` over `helm_domain`.
    /// With no `sub_vars` the behaviour keeps the whole helm domain, as the reference's
    /// behaviours that never call `subDomain` do (Timer, OpRegion, HSLine, ...).
    pub fn new(kind: &str, helm_domain: &Domain, sub_vars: &[&str]) -> Self {
        let domain = if sub_vars.is_empty() {
            helm_domain.clone()
        } else {
            helm_domain.sub_domain(sub_vars).unwrap_or_default()
        };
        BehaviorCore {
            name: String::new(),
            kind: kind.to_string(),
            us: String::new(),
            params: GenericParams::default(),
            pwt: 100.0,
            domain,
            perpetual: false,
            completed: false,
            disabled: false,
            state_ok: true,
            duration: None,
            duration_started: false,
            duration_start_time: 0.0,
            duration_idle_time: 0.0,
            duration_reset_pending: false,
            duration_reset_seen: None,
            posts: Vec::new(),
            macros: BehaviorMacros::new("", "", kind, 1),
            good_updates: 0,
            bad_updates: 0,
            last_update: None,
            spawn_prefix: None,
            bhv_iter: 0,
            state: RunState::Unset,
            state_time_entered: 0.0,
            config_posted: false,
            failed_condition: None,
            run_time: 0.0,
            idle_time: 0.0,
            last_tick: None,
            last_pieces: 0,
            start_msgs: Vec::new(),
            spawnable: false,
        }
    }

    /// Applies a generic parameter (§5.4) and refreshes the derived fields.
    /// `Ok(true)` handled, `Ok(false)` not generic, `Err` generic but invalid.
    pub fn set_generic(&mut self, param: &str, value: &str) -> Result<bool, String> {
        let handled = self.params.apply(param, value).map_err(|e| e.to_string())?;
        if handled {
            self.sync_generic();
        }
        Ok(handled)
    }

    /// Copies typed generic parameters into the working fields.
    pub fn sync_generic(&mut self) {
        if let Some(n) = &self.params.name {
            self.name = n.clone();
        }
        if let Some(w) = self.params.pwt {
            self.pwt = w;
        }
        if let Some(p) = self.params.perpetual {
            self.perpetual = p;
        }
        if let Some(d) = self.params.duration {
            self.duration = match d {
                DurationLimit::NoTimeLimit => None,
                DurationLimit::Seconds(s) => Some(s),
            };
        }
        if let Some(us) = &self.params.us {
            self.us = us.clone();
        }
    }

    /// Key of a non-repeatable post of `var` (`<name><var><suffix>`).
    fn key(&self, var: &str, suffix: &str) -> String {
        let mut k = String::with_capacity(self.name.len() + var.len() + suffix.len());
        k.push_str(&self.name);
        k.push_str(var);
        k.push_str(suffix);
        k
    }

    fn push(&mut self, var: &str, value: Value, key: Option<String>) {
        let mut var = var.to_string();
        for (from, to) in &self.params.post_mappings {
            if *from == var {
                if to.eq_ignore_ascii_case("silent") {
                    return;
                }
                var = to.clone();
            }
        }
        self.posts.push(BhvPost { var, value, key });
    }

    /// Posts `var = value` deduplicated under the behaviour's key.
    pub fn post(&mut self, var: &str, value: impl Into<Value>) {
        let k = self.key(var, "");
        self.push(var, value.into(), Some(k));
    }

    /// Posts deduplicated under a key with a suffix (e.g. one per VIEW_POINT kind).
    pub fn post_keyed(&mut self, var: &str, value: impl Into<Value>, suffix: &str) {
        let k = self.key(var, suffix);
        self.push(var, value.into(), Some(k));
    }

    /// Posts bypassing dedup.
    pub fn post_repeatable(&mut self, var: &str, value: impl Into<Value>) {
        self.push(var, value.into(), None);
    }

    /// Posts `BHV_ERROR = <name>: <text>` and marks the state not ok (the helm halts).
    pub fn post_emessage(&mut self, text: &str) {
        let msg = format!("{}: {}", self.name, text);
        self.push("BHV_ERROR", Value::Str(msg), None);
        self.state_ok = false;
    }

    /// Posts `BHV_WARNING = <name>: <text>` (deduplicated).
    pub fn post_wmessage(&mut self, text: &str) {
        let msg = format!("{}: {}", self.name, text);
        self.post("BHV_WARNING", Value::Str(msg));
    }

    /// Posts a list of flags (conditions evaluated, macros expanded). `repeatable`
    /// selects whether they bypass the dedup filter (§4.7).
    pub fn post_flags(
        &mut self,
        flags: &[FlagSpec],
        repeatable: bool,
        info: &InfoBuffer,
        specific: &dyn Fn(&str) -> Option<String>,
    ) {
        if flags.is_empty() {
            return;
        }
        self.refresh_macros(info);
        for f in flags {
            if !f.condition_holds(info) {
                continue;
            }
            let value = {
                let mut chain = Chain {
                    specific,
                    generic: &mut self.macros,
                };
                f.render(&mut chain)
            };
            match f.dest {
                FlagDest::Local => self.flag_post(&f.var, value, repeatable),
                FlagDest::All | FlagDest::Group | FlagDest::AllPlus | FlagDest::GroupPlus => {
                    let group = matches!(f.dest, FlagDest::Group | FlagDest::GroupPlus);
                    let dest = if group {
                        "dest_group="
                    } else {
                        "dest_node=all"
                    };
                    let mut msg = format!("src_node={}", self.us);
                    if group {
                        let g = info
                            .string_val(&format!("{}_NAV_GROUP", self.us.to_uppercase()))
                            .unwrap_or_default();
                        msg.push_str(&format!(",dest_node=all,{dest}{g}"));
                    } else {
                        msg.push_str(&format!(",{dest}"));
                    }
                    msg.push_str(&format!(
                        ",src_app=pHelmIvP,src_bhv={},var_name={}",
                        self.name, f.var
                    ));
                    match &value {
                        Value::Double(d) => msg.push_str(&format!(",double_val={d}")),
                        Value::Str(s) if s.contains(',') => {
                            msg.push_str(&format!(",string_val=\"{s}\",string_val_quoted=true"))
                        }
                        Value::Str(s) => msg.push_str(&format!(",string_val={s}")),
                    }
                    self.push("NODE_MESSAGE_LOCAL", Value::Str(msg), None);
                    if matches!(f.dest, FlagDest::AllPlus | FlagDest::GroupPlus) {
                        self.flag_post(&f.var, value, repeatable);
                    }
                }
            }
        }
    }

    fn flag_post(&mut self, var: &str, value: Value, repeatable: bool) {
        if repeatable {
            self.push(var, value, None);
        } else {
            let k = self.key(var, "");
            self.push(var, value, Some(k));
        }
    }

    /// Expands macros in `text` with the generic and `specific` macros.
    pub fn expand(
        &mut self,
        text: &str,
        info: &InfoBuffer,
        specific: &dyn Fn(&str) -> Option<String>,
    ) -> String {
        self.refresh_macros(info);
        let mut chain = Chain {
            specific,
            generic: &mut self.macros,
        };
        expand_macros(text, &mut chain)
    }

    fn refresh_macros(&mut self, info: &InfoBuffer) {
        let m = &mut self.macros;
        m.ownship = self.us.clone();
        m.bhv_name = self.name.clone();
        m.pwt = self.pwt;
        m.utc = info.time();
        m.dur_run_time = self.run_time;
        m.dur_idle_time = self.idle_time;
        let get = |v: &str| info.double_val(v);
        m.os = match (get("NAV_X"), get("NAV_Y")) {
            (Some(x), Some(y)) => Some((
                x,
                y,
                get("NAV_HEADING").unwrap_or(0.0),
                get("NAV_SPEED").unwrap_or(0.0),
            )),
            _ => None,
        };
    }

    /// `setComplete()`: posts the endflags (repeatable) and, unless perpetual, marks the
    /// behaviour completed (§4.7).
    pub fn set_complete(&mut self, info: &InfoBuffer, specific: &dyn Fn(&str) -> Option<String>) {
        let flags = std::mem::take(&mut self.params.endflags);
        self.post_flags(&flags, true, info, specific);
        self.params.endflags = flags;
        if !self.perpetual {
            self.completed = true;
        }
    }

    /// Status text of the current state (the `pc=` part of `BHV_STATUS`).
    pub fn update_summary(&self) -> String {
        let mut s = String::new();
        self.push_update_summary(&mut s);
        s
    }

    /// Appends [`update_summary`](Self::update_summary) to `out`.
    /// `n/a` for a behaviour without an `updates` variable.
    pub fn push_update_summary(&self, out: &mut String) {
        if self.params.updates.as_deref().is_none_or(str::is_empty) {
            out.push_str("n/a");
            return;
        }
        push_uint(out, u64::from(self.good_updates));
        out.push('/');
        push_uint(out, u64::from(self.good_updates + self.bad_updates));
    }
}

/// Why a behaviour could not be built from its configuration.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum BuildBhvError {
    /// No behaviour type of that name is registered.
    #[error("unknown behavior type `{0}` (known types: {known})", known = KNOWN_TYPES.join(", "))]
    UnknownType(String),
    /// A parameter was rejected by both the generic and the specific handler.
    #[error("behavior {name} ({kind}): bad parameter `{param} = {value}`{why}")]
    BadParam {
        /// Behaviour name.
        name: String,
        /// Type.
        kind: String,
        /// Parameter.
        param: String,
        /// Value.
        value: String,
        /// Extra detail.
        why: String,
    },
    /// The parameters are individually valid but not together (`checkParamCollective`).
    #[error("behavior {name} ({kind}): {why}")]
    BadConfig {
        /// Behaviour name.
        name: String,
        /// Type.
        kind: String,
        /// What is wrong.
        why: String,
    },
}

/// Registered behaviour type names (the factory, like `BFactoryStatic`).
pub const KNOWN_TYPES: &[&str] = &[
    "BHV_Waypoint",
    "BHV_ConstantHeading",
    "BHV_ConstantSpeed",
    "BHV_ConstantDepth",
    "BHV_Loiter",
    "BHV_StationKeep",
    // Issue 15, part A.
    "BHV_BearingLine",
    "BHV_FixedTurn",
    "BHV_FullStop",
    "BHV_GoToDepth",
    "BHV_HeadingChange",
    "BHV_HSLine",
    "BHV_LegRun",
    "BHV_MaxDepth",
    "BHV_MaxSpeed",
    "BHV_MemoryTurnLimit",
    "BHV_OpRegion",
    "BHV_PeriodicSpeed",
    "BHV_PeriodicSurface",
    "BHV_PModelView",
    "BHV_TestFailure",
    "BHV_Timer",
    "BHV_ZigZag",
    // Contact and obstacle behaviours.
    "BHV_AvoidCollision",
    "BHV_CutRange",
    "BHV_Trail",
    "BHV_Shadow",
    "BHV_Convoy",
    "BHV_AvoidObstacle",
    "BHV_AvoidObstacleV21",
    "BHV_AvoidObstacleV24",
    // COLREGS (issue 16).
    "BHV_AvdColregsV22",
];

/// A default-configured behaviour of registered type `kind` (case-sensitive, as the
/// reference's factory).
pub fn new_behavior(kind: &str) -> Option<Box<dyn Behavior>> {
    match kind {
        "BHV_Waypoint" => Some(Box::new(waypoint::Waypoint::new())),
        "BHV_ConstantHeading" => Some(Box::new(constant_heading::ConstantHeading::new())),
        "BHV_ConstantSpeed" => Some(Box::new(constant_speed::ConstantSpeed::new())),
        "BHV_ConstantDepth" => Some(Box::new(constant_depth::ConstantDepth::new())),
        "BHV_Loiter" => Some(Box::new(loiter::Loiter::new())),
        "BHV_StationKeep" => Some(Box::new(station_keep::StationKeep::new())),
        // Issue 15, part A.
        "BHV_BearingLine" => Some(Box::new(bearing_line::BearingLine::new())),
        "BHV_FixedTurn" => Some(Box::new(fixed_turn::FixedTurn::new())),
        "BHV_FullStop" => Some(Box::new(full_stop::FullStop::new())),
        "BHV_GoToDepth" => Some(Box::new(go_to_depth::GoToDepth::new())),
        "BHV_HeadingChange" => Some(Box::new(heading_change::HeadingChange::new())),
        "BHV_HSLine" => Some(Box::new(hs_line::HsLine::new())),
        "BHV_LegRun" => Some(Box::new(leg_run::LegRun::new())),
        "BHV_MaxDepth" => Some(Box::new(max_depth::MaxDepth::new())),
        "BHV_MaxSpeed" => Some(Box::new(max_speed::MaxSpeed::new())),
        "BHV_MemoryTurnLimit" => Some(Box::new(memory_turn_limit::MemoryTurnLimit::new())),
        "BHV_OpRegion" => Some(Box::new(op_region::OpRegion::new())),
        "BHV_PeriodicSpeed" => Some(Box::new(periodic_speed::PeriodicSpeed::new())),
        "BHV_PeriodicSurface" => Some(Box::new(periodic_surface::PeriodicSurface::new())),
        "BHV_PModelView" => Some(Box::new(pmodel_view::PModelView::new())),
        "BHV_TestFailure" => Some(Box::new(test_failure::TestFailure::new())),
        "BHV_Timer" => Some(Box::new(timer::Timer::new())),
        "BHV_ZigZag" => Some(Box::new(zig_zag::ZigZag::new())),
        // Contact and obstacle behaviours.
        "BHV_AvoidCollision" => Some(Box::new(avoid_collision::AvoidCollision::new())),
        "BHV_CutRange" => Some(Box::new(cut_range::CutRange::new())),
        "BHV_Trail" => Some(Box::new(trail::Trail::new())),
        "BHV_Shadow" => Some(Box::new(shadow::Shadow::new())),
        "BHV_Convoy" => Some(Box::new(convoy::Convoy::new())),
        "BHV_AvoidObstacle" => Some(Box::new(avoid_obstacle_v21::AvoidObstacleV21::new(
            "BHV_AvoidObstacle",
        ))),
        "BHV_AvoidObstacleV21" => Some(Box::new(avoid_obstacle_v21::AvoidObstacleV21::default())),
        "BHV_AvoidObstacleV24" => Some(Box::new(avoid_obstacle_v24::AvoidObstacleV24::new())),
        "BHV_AvdColregsV22" => Some(Box::new(avd_colregs_v22::AvdColregsV22::new())),
        _ => None,
    }
}

/// Applies one parameter line: the generic handler first, then the behaviour's own
/// (§5.3). Returns a description of the failure.
pub fn apply_param(
    bhv: &mut dyn Behavior,
    core: &mut BehaviorCore,
    param: &str,
    value: &str,
) -> Result<(), String> {
    match core.set_generic(param, value) {
        Ok(true) => return Ok(()),
        Ok(false) => {}
        Err(e) => return Err(format!(": {e}")),
    }
    if bhv.set_param(core, param, value) {
        Ok(())
    } else {
        Err(String::new())
    }
}

/// Builds a behaviour instance: default-constructs type `kind`, applies `lines`
/// (param, value) in order, and runs `on_set_param_complete`.
pub fn build_behavior<'a>(
    kind: &str,
    helm_domain: &Domain,
    us: &str,
    lines: impl IntoIterator<Item = (&'a str, &'a str)>,
) -> Result<(Box<dyn Behavior>, BehaviorCore), BuildBhvError> {
    build_behavior_spawnable(kind, helm_domain, us, lines, false)
}

/// [`build_behavior`] for a spec that may be spawnable (`templating = spawn|clone`):
/// [`BehaviorCore::spawnable`] is set before `on_helm_start` runs.
pub fn build_behavior_spawnable<'a>(
    kind: &str,
    helm_domain: &Domain,
    us: &str,
    lines: impl IntoIterator<Item = (&'a str, &'a str)>,
    spawnable: bool,
) -> Result<(Box<dyn Behavior>, BehaviorCore), BuildBhvError> {
    let mut bhv = new_behavior(kind).ok_or_else(|| BuildBhvError::UnknownType(kind.to_string()))?;
    let mut core = BehaviorCore::new(kind, helm_domain, bhv.sub_domain_vars());
    core.us = us.to_string();
    core.name = "???".to_string();
    core.duration = bhv.default_duration();
    bhv.init_core(&mut core);
    for (p, v) in lines {
        if let Err(why) = apply_param(bhv.as_mut(), &mut core, p, v) {
            return Err(BuildBhvError::BadParam {
                name: core.name.clone(),
                kind: kind.to_string(),
                param: p.to_string(),
                value: v.to_string(),
                why,
            });
        }
    }
    core.us = us.to_string();
    if let Err(why) = bhv.check_params() {
        return Err(BuildBhvError::BadConfig {
            name: core.name.clone(),
            kind: kind.to_string(),
            why,
        });
    }
    core.spawnable = spawnable;
    bhv.on_set_param_complete(&mut core);
    bhv.on_helm_start(&mut core);
    Ok((bhv, core))
}

/// Parses a boolean parameter value the way MOOS-IvP's `setBooleanOnString` does.
pub fn parse_bool(v: &str) -> Option<bool> {
    match v.trim().to_ascii_lowercase().as_str() {
        "true" | "yes" | "on" | "1" => Some(true),
        "false" | "no" | "off" | "0" => Some(false),
        _ => None,
    }
}

/// Parses a finite number.
pub fn parse_num(v: &str) -> Option<f64> {
    let t = v.trim();
    if crate::logic::is_number(t) {
        t.parse::<f64>().ok().filter(|x| x.is_finite())
    } else {
        None
    }
}

/// Builds a one-variable ZAIC_PEAK function over `var` of `domain` with one component.
#[allow(clippy::too_many_arguments)]
pub fn zaic_peak(
    domain: &Domain,
    var: &str,
    summit: f64,
    peakwidth: f64,
    basewidth: f64,
    summitdelta: f64,
    minutil: f64,
    maxutil: f64,
    wrap: bool,
) -> Option<IvpFunction> {
    let mut z = crate::build::ZaicPeak::new(domain, var).ok()?;
    z.set_params(
        summit,
        peakwidth,
        basewidth,
        summitdelta,
        minutil,
        maxutil,
        0,
    )
    .ok()?;
    z.set_value_wrap(wrap);
    z.extract(true).ok()
}

/// The ZAIC_PEAK shape of the Constant* behaviours (§8.4): `peakwidth`, `basewidth`
/// and `summitdelta`, with their parameter rules, and the objective built from them.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PeakShape {
    /// Half-width of the plateau around the summit.
    pub peakwidth: f64,
    /// Width of the slope from the plateau's edge to the minimum.
    pub basewidth: f64,
    /// Utility drop across the plateau (0..100).
    pub summitdelta: f64,
}

impl PeakShape {
    /// Sets `peakwidth`/`basewidth` (negative → 0) or `summitdelta` (clamped to
    /// 0..100) from the number `n`; `false` for any other parameter or no number.
    pub fn set_param(&mut self, param: &str, n: Option<f64>) -> bool {
        match (param, n) {
            ("peakwidth", Some(v)) => self.peakwidth = v.max(0.0),
            ("basewidth", Some(v)) => self.basewidth = v.max(0.0),
            ("summitdelta", Some(v)) => self.summitdelta = v.clamp(0.0, 100.0),
            _ => return false,
        }
        true
    }

    /// The objective over `var` peaking at `summit` (utilities 0..100, `wrap` for
    /// course), with the behaviour's priority weight.
    pub fn objective(
        &self,
        core: &BehaviorCore,
        var: &str,
        summit: f64,
        wrap: bool,
    ) -> Option<IvpFunction> {
        let mut f = zaic_peak(
            &core.domain,
            var,
            summit,
            self.peakwidth,
            self.basewidth,
            self.summitdelta,
            0.0,
            100.0,
            wrap,
        )?;
        f.set_pwt(core.pwt);
        Some(f)
    }
}

impl From<f64> for Value {
    fn from(d: f64) -> Value {
        Value::Double(d)
    }
}

impl From<String> for Value {
    fn from(s: String) -> Value {
        Value::Str(s)
    }
}

impl From<&str> for Value {
    fn from(s: &str) -> Value {
        Value::Str(s.to_string())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn dom() -> Domain {
        let mut d = Domain::new();
        d.add("speed", 0.0, 4.0, 41).unwrap();
        d.add("course", 0.0, 359.0, 360).unwrap();
        d
    }

    #[test]
    fn unknown_param_is_rejected() {
        let e = build_behavior("BHV_ConstantSpeed", &dom(), "a", [("bogus", "1")]).unwrap_err();
        assert!(matches!(e, BuildBhvError::BadParam { .. }), "{e}");
        let e = build_behavior("BHV_Nope", &dom(), "a", []).unwrap_err();
        assert_eq!(e, BuildBhvError::UnknownType("BHV_Nope".into()));
    }

    #[test]
    fn post_mapping_and_silent() {
        let (_, mut core) = build_behavior(
            "BHV_ConstantSpeed",
            &dom(),
            "a",
            [
                ("name", "c"),
                ("post_mapping", "FOO,BAR"),
                ("post_mapping", "X,silent"),
            ],
        )
        .unwrap();
        core.post("FOO", 1.0);
        core.post("X", 1.0);
        assert_eq!(core.posts.len(), 1);
        assert_eq!(core.posts[0].var, "BAR");
        assert_eq!(core.posts[0].key.as_deref(), Some("cFOO"));
    }

    #[test]
    fn offboard_flags_become_node_messages() {
        let (_, mut core) =
            build_behavior("BHV_ConstantSpeed", &dom(), "abe", [("name", "cs")]).unwrap();
        let info = InfoBuffer::new(0.0);
        let flags = vec![
            FlagSpec::parse("#all SAY = hi, there").unwrap(),
            FlagSpec::parse("#all+ N = 2").unwrap(),
        ];
        core.post_flags(&flags, true, &info, &|_| None);
        let v: Vec<(String, Value)> = core
            .posts
            .iter()
            .map(|p| (p.var.clone(), p.value.clone()))
            .collect();
        assert_eq!(
            v,
            [
                (
                    "NODE_MESSAGE_LOCAL".to_string(),
                    Value::Str(
                        "src_node=abe,dest_node=all,src_app=pHelmIvP,src_bhv=cs,var_name=SAY,\
                         string_val=\"hi, there\",string_val_quoted=true"
                            .into()
                    )
                ),
                (
                    "NODE_MESSAGE_LOCAL".to_string(),
                    Value::Str(
                        "src_node=abe,dest_node=all,src_app=pHelmIvP,src_bhv=cs,var_name=N,double_val=2"
                            .into()
                    )
                ),
                ("N".to_string(), Value::Double(2.0)),
            ]
        );
    }

    #[test]
    fn flags_expand_macros_and_conditions() {
        let (_, mut core) =
            build_behavior("BHV_ConstantSpeed", &dom(), "alpha", [("name", "cs")]).unwrap();
        let mut info = InfoBuffer::new(0.0);
        info.set_double("NAV_X", 3.5, 0.0);
        info.set_double("NAV_Y", 1.0, 0.0);
        let flags = vec![
            FlagSpec::parse("A = $[OWNSHIP]-$[BHVNAME]-$[OSX]-$[FOO]").unwrap(),
            FlagSpec::parse("B = 1 [if] (Z = 2)").unwrap(),
        ];
        core.post_flags(&flags, true, &info, &|n| (n == "FOO").then(|| "foo".into()));
        assert_eq!(core.posts.len(), 1);
        assert_eq!(core.posts[0].value, Value::Str("alpha-cs-3.5-foo".into()));
        assert_eq!(core.posts[0].key, None);
    }
}
