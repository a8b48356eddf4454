//! The behaviour set: instances, the per-behaviour run-state machine, dynamic updates,
//! duration handling, spawning from templates and life events (spec §4.7, §7).
//!
//! [`Slot`] pairs a behaviour type with its generic state. [`produce_of`] runs one
//! behaviour for one iteration exactly in the order of §4.7 (updates, duration reset,
//! `isRunnable`, state hooks, flags, `onRunState`, status) and returns its function;
//! [`produce`] does the same but leaves the function in the slot, so the helm solves
//! with it there instead of with a copy.

use crate::behaviors::{
    apply_param, build_behavior_spawnable, Behavior, BehaviorCore, BhvCtx, BuildBhvError, RunState,
};
use crate::geometry::{push_fixed, push_uint};
use crate::ivp::{Domain, IvpFunction};
use crate::logic::updates::{bypasses_duplicate_check, name_accepts, parse_update_string};
use crate::logic::{InfoBuffer, Value};
use crate::mission::BehaviorSpec;

/// One behaviour instance in the set.
#[derive(Debug)]
pub struct Slot {
    /// The behaviour type.
    pub bhv: Box<dyn Behavior>,
    /// Its generic state.
    pub core: BehaviorCore,
    /// Last iteration's function (reused when `on_run_state_prior` says so).
    pub last_fn: Option<IvpFunction>,
    /// Spawn seed (`helm_startup` or the update string).
    pub seed: String,
}

/// One `IVPHELM_UPDATE_RESULT` record.
#[derive(Debug, Clone, PartialEq)]
pub struct UpdateResult {
    /// Behaviour name.
    pub bhv: String,
    /// Updates variable.
    pub var: String,
    /// Helm-relative time.
    pub time: f64,
    /// `success`, `param_error`, `duplicate` or `name_mismatch`.
    pub result: &'static str,
    /// The update string.
    pub val: String,
}

impl UpdateResult {
    /// The posted text.
    pub fn to_post(&self) -> String {
        format!(
            "bhv={},var={},time={:.2},result={},val={}",
            self.bhv, self.var, self.time, self.result, self.val
        )
    }
}

/// Builds a behaviour from a spec's config lines (§5.3, §7.2).
pub fn build_from_spec(
    spec: &BehaviorSpec,
    domain: &Domain,
    us: &str,
) -> Result<(Box<dyn Behavior>, BehaviorCore), BuildBhvError> {
    build_behavior_spawnable(
        &spec.kind,
        domain,
        us,
        spec.config_lines()
            .map(|p| (p.name.as_str(), p.value.as_str())),
        spec.templating != crate::mission::Templating::Disallow,
    )
}

/// Applies pending update strings from the behaviour's `updates` variable (§7.1).
/// Returns true if any update succeeded.
pub fn check_updates(
    slot: &mut Slot,
    info: &InfoBuffer,
    rel_time: f64,
    out: &mut Vec<UpdateResult>,
) -> bool {
    let Some(var) = slot.core.params.updates.clone() else {
        return false;
    };
    let strings: Vec<String> = info.s_deltas(&var).to_vec();
    let mut made = false;
    for s in strings {
        let mut rec = UpdateResult {
            bhv: slot.core.name.clone(),
            var: var.clone(),
            time: rel_time,
            result: "duplicate",
            val: s.clone(),
        };
        let dup = s.is_empty() || slot.core.last_update.as_deref() == Some(s.as_str());
        if dup && !bypasses_duplicate_check(&s) {
            out.push(rec);
            continue;
        }
        let parsed = parse_update_string(&s);
        if !name_accepts(
            parsed.name.as_deref(),
            &slot.core.name,
            slot.core.spawn_prefix.as_deref(),
        ) {
            rec.result = "name_mismatch";
            out.push(rec);
            continue;
        }
        let mut bad: Vec<String> = Vec::new();
        for p in &parsed.pairs {
            // Own parameters first, then the generic ones (§7.1); names not lower-cased.
            let ok = if slot.bhv.set_param(&mut slot.core, &p.param, &p.value) {
                true
            } else {
                matches!(slot.core.set_generic(&p.param, &p.value), Ok(true))
            };
            if !ok {
                bad.push(p.param.clone());
            }
        }
        if bad.is_empty() {
            slot.core.good_updates += 1;
            slot.core.last_update = Some(s.clone());
            rec.result = "success";
            made = true;
        } else {
            slot.core.bad_updates += 1;
            let msg = format!(
                "Faulty update for behavior: {}. Bad parameter(s): {}",
                slot.core.name,
                bad.join(",")
            );
            slot.core.post("BHV_WARNING", msg.clone());
            slot.core.post("BHV_CONFIG_WARNING", msg);
            rec.result = "param_error";
        }
        out.push(rec);
    }
    made
}

fn check_duration_reset(core: &mut BehaviorCore, info: &InfoBuffer) {
    let Some((var, _)) = core.params.duration_reset.clone() else {
        return;
    };
    let Some(t) = info.update_time(&var) else {
        return;
    };
    if core.duration_reset_seen.is_some_and(|seen| t <= seen) {
        return;
    }
    core.duration_reset_seen = Some(t);
    let value = match (info.s_query(&var), info.d_query(&var)) {
        (Some(s), _) => Value::Str(s.to_string()),
        (None, Some(d)) => Value::Double(d),
        _ => return,
    };
    if core.params.duration_reset_matches(&value) {
        core.duration_reset_pending = true;
    }
}

fn duration_exceeded(core: &mut BehaviorCore, now: f64) -> bool {
    let Some(limit) = core.duration else {
        return false;
    };
    let mut elapsed = 0.0;
    if !core.duration_started {
        core.duration_started = true;
        core.duration_start_time = now;
        core.duration_idle_time = 0.0;
    } else {
        elapsed = now - core.duration_start_time;
    }
    if core.params.duration_idle_decay == Some(false) {
        elapsed -= core.duration_idle_time;
    }
    elapsed >= limit
}

/// `isRunnable()` (§4.7).
fn is_runnable(slot: &mut Slot, ctx: &BhvCtx) -> RunState {
    let core = &mut slot.core;
    if core.spawn_prefix.is_some() && !core.completed {
        if let Some(c) = slot.bhv.contact_name() {
            if ctx.contacts.get(c).is_none() {
                let bhv = &slot.bhv;
                core.set_complete(ctx.info, &|n| bhv.macro_value(n));
            }
        }
    }
    if core.completed {
        return RunState::Completed;
    }
    if core.disabled {
        return RunState::Disabled;
    }
    core.failed_condition = None;
    for c in &core.params.conditions {
        if !c.cond.eval(ctx.info) {
            core.failed_condition = Some(c.raw.clone());
            return RunState::Idle;
        }
    }
    if core.duration_reset_pending {
        core.duration_reset_pending = false;
        core.duration_started = false;
        core.duration_idle_time = 0.0;
    }
    if duration_exceeded(core, ctx.now) {
        let bhv = &slot.bhv;
        core.set_complete(ctx.info, &|n| bhv.macro_value(n));
        if !core.perpetual {
            return RunState::Completed;
        }
        core.duration_reset_pending = true;
    }
    if core.domain.is_empty() {
        core.post_emessage("Null IvPDomain given to Behavior");
        return RunState::Idle;
    }
    if core.params.starved(ctx.info) {
        return RunState::Idle;
    }
    RunState::Running
}

/// Runs one behaviour for one iteration (§4.7). Returns its function, if any; `reuse`
/// is set when the previous function is kept.
pub fn produce_of(
    slot: &mut Slot,
    ctx: &BhvCtx,
    rel_time: f64,
    updates_out: &mut Vec<UpdateResult>,
) -> Option<IvpFunction> {
    if produce(slot, ctx, rel_time, updates_out) {
        slot.last_fn.clone()
    } else {
        None
    }
}

/// Runs one behaviour for one iteration as [`produce_of`] does; `true` when it
/// produced a function this iteration, which is then `slot.last_fn` (with `false`,
/// `last_fn` may still hold an earlier function, kept for reuse).
pub fn produce(
    slot: &mut Slot,
    ctx: &BhvCtx,
    rel_time: f64,
    updates_out: &mut Vec<UpdateResult>,
) -> bool {
    let old = slot.core.state;
    slot.core.bhv_iter += 1;
    slot.core.state_ok = true;
    if check_updates(slot, ctx.info, rel_time, updates_out) {
        slot.core.config_posted = false;
        slot.bhv.on_set_param_complete(&mut slot.core);
    }
    check_duration_reset(&mut slot.core, ctx.info);
    let mut new = is_runnable(slot, ctx);
    let bhv = &mut slot.bhv;
    let core = &mut slot.core;
    bhv.on_every_state(core, ctx, new);
    if new == RunState::Completed {
        bhv.on_complete_state(core, ctx);
    }
    macro_rules! flags {
        ($list:ident, $rep:expr) => {{
            let list = std::mem::take(&mut core.params.$list);
            {
                let b: &dyn Behavior = bhv.as_ref();
                core.post_flags(&list, $rep, ctx.info, &|n| b.macro_value(n));
            }
            core.params.$list = list;
        }};
    }
    if !core.config_posted {
        flags!(configflags, false);
        core.config_posted = true;
    }
    let dt = core.last_tick.map(|t| ctx.now - t).unwrap_or(0.0).max(0.0);
    let mut produced = false;
    if new == RunState::Disabled {
        // disableflags are not part of the generic set here; nothing else to do.
    } else if new == RunState::Idle {
        if old != RunState::Idle {
            flags!(idleflags, true);
            flags!(inactiveflags, true);
        }
        if matches!(old, RunState::Running | RunState::Active) {
            bhv.on_run_to_idle(core, ctx);
        }
        bhv.on_idle_state(core, ctx);
        if matches!(old, RunState::Idle) {
            core.idle_time += dt;
            if core.duration_started {
                core.duration_idle_time += dt;
            }
        }
    } else if new == RunState::Running {
        if let Some(var) = core.params.duration_status.clone() {
            if let (Some(limit), true) = (core.duration, core.duration_started) {
                let mut rem = (limit - (ctx.now - core.duration_start_time)).max(0.0);
                if core.params.duration_idle_decay == Some(false) {
                    rem = (rem + core.duration_idle_time).max(0.0);
                }
                let v = if rem > 10.0 { rem.round() } else { rem };
                core.post(&var, v);
            }
        }
        if old == RunState::Idle {
            bhv.on_idle_to_run(core, ctx);
        }
        let need = bhv.on_run_state_prior(core, ctx);
        // The function of this iteration: a new one, or the last one reused. It stays
        // in `last_fn`; a new one that fails the checks below is not kept, a reused
        // one is kept even then.
        if need {
            slot.last_fn = bhv.on_run_state(core, ctx);
        }
        let mut usable = slot.last_fn.is_some();
        if matches!(old, RunState::Idle | RunState::Unset) {
            flags!(runflags, true);
        }
        flags!(runxflags, true);
        if usable && slot.last_fn.as_ref().is_some_and(|f| !f.is_free_of_nan()) {
            core.post_emessage("NaN detected in IvP Function");
            usable = false;
        }
        if usable && slot.last_fn.as_ref().is_some_and(|f| f.pwt() <= 0.0) {
            usable = false;
        }
        if let Some(func_ref) = slot.last_fn.as_ref().filter(|_| usable) {
            core.last_pieces = func_ref.len();
            if need {
                // BHV_IPF (§3.8): every function made this iteration, serialised with
                // the context `<iter>:<name>`; the helm chunks it when posting.
                let mut ctx_str = String::with_capacity(21 + core.name.len());
                push_uint(&mut ctx_str, ctx.iteration);
                ctx_str.push(':');
                ctx_str.push_str(&core.name);
                let text = crate::ivp::encode::encode(func_ref, &ctx_str);
                core.posts.push(crate::behaviors::BhvPost {
                    var: "BHV_IPF".into(),
                    value: Value::Str(text),
                    key: None,
                });
            }
            if old != RunState::Active {
                flags!(activeflags, true);
            }
            new = RunState::Active;
        } else if need && old == RunState::Active {
            flags!(inactiveflags, true);
            bhv.on_inactive_state(core, ctx);
        }
        if matches!(old, RunState::Running | RunState::Active) {
            core.run_time += dt;
        }
        if need && !usable {
            slot.last_fn = None;
        }
        produced = usable;
    }
    if core.completed && new != RunState::Completed {
        new = RunState::Completed;
        bhv.on_complete_state(core, ctx);
        produced = false;
    }
    // Status report (deduplicated per behaviour).
    // `name=<n>[,pc=<c>,pc=<c>][,pwt=<w:.5>,pcs=<n>],state=<s>,updates=<u>`, built in
    // one buffer (this is posted by every behaviour at every iteration).
    let mut status = String::with_capacity(96);
    status.push_str("name=");
    status.push_str(&core.name);
    if let (RunState::Idle, Some(pc)) = (new, &core.failed_condition) {
        for _ in 0..2 {
            status.push_str(",pc=");
            status.push_str(pc);
        }
    }
    if new == RunState::Active {
        status.push_str(",pwt=");
        push_fixed(&mut status, core.pwt, 5);
        status.push_str(",pcs=");
        push_uint(&mut status, core.last_pieces as u64);
    }
    status.push_str(",state=");
    status.push_str(new.as_str());
    status.push_str(",updates=");
    core.push_update_summary(&mut status);
    core.post("BHV_STATUS", status);
    if old != new {
        core.state_time_entered = ctx.now;
    }
    core.last_tick = Some(ctx.now);
    core.state = new;
    if core.bhv_iter == 1 {
        flags!(spawnxflags, true);
    }
    produced
}

/// Spawns a behaviour from `spec` for update string `s` whose name field is `u`
/// (§7.2). On success returns the slot (not yet added).
pub fn spawn_from_template(
    spec: &BehaviorSpec,
    s: &str,
    u: &str,
    domain: &Domain,
    us: &str,
    info: &InfoBuffer,
) -> Result<Slot, String> {
    let (mut bhv, mut core) = build_from_spec(spec, domain, us).map_err(|e| e.to_string())?;
    let prefix = spec.spawn_prefix.clone();
    let full = if u.starts_with(&prefix) {
        u.to_string()
    } else {
        format!("{prefix}{u}")
    };
    // Through the generic handler, so an invalid name aborts the spawn.
    match core.set_generic("name", &full) {
        Ok(true) => {}
        Ok(false) => return Err(format!("bad name `{full}`")),
        Err(e) => return Err(e),
    }
    core.spawn_prefix = Some(prefix);
    let parsed = parse_update_string(s);
    for p in &parsed.pairs {
        apply_param(bhv.as_mut(), &mut core, &p.param, &p.value)
            .map_err(|why| format!("bad parameter `{}`{}", p.param, why))?;
    }
    bhv.on_set_param_complete(&mut core);
    {
        let flags = std::mem::take(&mut core.params.spawnflags);
        let b: &dyn Behavior = bhv.as_ref();
        core.post_flags(&flags, true, info, &|n| b.macro_value(n));
        core.params.spawnflags = flags;
    }
    Ok(Slot {
        bhv,
        core,
        last_fn: None,
        seed: s.to_string(),
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::behaviors::BehaviorCore;
    use crate::engine::ContactLedger;
    use crate::ivp::{Domain, Piece};

    /// A behaviour that produces a flat speed function and may name a contact.
    #[derive(Debug)]
    struct Probe {
        contact: Option<String>,
    }

    impl Behavior for Probe {
        fn kind(&self) -> &'static str {
            "BHV_Probe"
        }
        fn sub_domain_vars(&self) -> &'static [&'static str] {
            &["speed"]
        }
        fn set_param(&mut self, _c: &mut BehaviorCore, p: &str, v: &str) -> bool {
            if p == "contact" {
                self.contact = Some(v.to_string());
                return true;
            }
            false
        }
        fn on_run_state(&mut self, core: &mut BehaviorCore, _ctx: &BhvCtx) -> Option<IvpFunction> {
            let mut f = IvpFunction::new(
                core.domain.clone(),
                [Piece::constant(vec![0], vec![4], 1.0)],
            )
            .ok()?;
            f.set_pwt(core.pwt);
            Some(f)
        }
        fn contact_name(&self) -> Option<&str> {
            self.contact.as_deref()
        }
    }

    fn domain() -> Domain {
        "speed:0:4:5".parse().unwrap()
    }

    fn slot(lines: &[(&str, &str)]) -> Slot {
        let d = domain();
        let mut bhv: Box<dyn Behavior> = Box::new(Probe { contact: None });
        let mut core = BehaviorCore::new("BHV_Probe", &d, &["speed"]);
        core.name = "p".into();
        for (k, v) in lines {
            apply_param(bhv.as_mut(), &mut core, k, v).unwrap();
        }
        Slot {
            bhv,
            core,
            last_fn: None,
            seed: String::new(),
        }
    }

    fn run(
        s: &mut Slot,
        info: &InfoBuffer,
        now: f64,
    ) -> (Option<IvpFunction>, Vec<(String, Value)>) {
        let d = domain();
        let ledger = ContactLedger::new();
        let ctx = BhvCtx {
            info,
            helm_domain: &d,
            now,
            iteration: 1,
            contacts: &ledger,
        };
        let mut upd = Vec::new();
        let f = produce_of(s, &ctx, now, &mut upd);
        let posts = std::mem::take(&mut s.core.posts)
            .into_iter()
            .filter(|p| p.var != "BHV_STATUS" && p.var != "BHV_IPF")
            .map(|p| (p.var, p.value))
            .collect();
        (f, posts)
    }

    fn s(v: &str) -> Value {
        Value::Str(v.into())
    }

    #[test]
    fn flags_follow_the_state_machine() {
        let mut sl = slot(&[
            ("condition", "GO = true"),
            ("runflag", "R = 1"),
            ("idleflag", "I = 1"),
            ("activeflag", "A = 1"),
            ("inactiveflag", "N = 1"),
            ("configflag", "C = 1"),
            ("spawnxflag", "X = 1"),
        ]);
        let mut info = InfoBuffer::new(0.0);
        let (f, p) = run(&mut sl, &info, 0.0);
        assert!(f.is_none());
        assert_eq!(sl.core.state, RunState::Idle);
        let vars: Vec<&str> = p.iter().map(|(v, _)| v.as_str()).collect();
        assert_eq!(vars, ["C", "I", "N", "X"]);
        info.set_str("GO", "true", 1.0);
        let (f, p) = run(&mut sl, &info, 1.0);
        assert!(f.is_some());
        assert_eq!(sl.core.state, RunState::Active);
        let vars: Vec<&str> = p.iter().map(|(v, _)| v.as_str()).collect();
        assert_eq!(vars, ["R", "A"]);
        let (_, p) = run(&mut sl, &info, 2.0);
        assert!(p.is_empty(), "{p:?}");
        info.set_str("GO", "false", 3.0);
        let (_, p) = run(&mut sl, &info, 3.0);
        let vars: Vec<&str> = p.iter().map(|(v, _)| v.as_str()).collect();
        assert_eq!(vars, ["I", "N"]);
    }

    #[test]
    fn duration_completes_and_reset_restarts() {
        let mut sl = slot(&[
            ("duration", "2"),
            ("endflag", "DONE = $[BHVNAME]"),
            ("perpetual", "true"),
            ("duration_reset", "RST = go"),
            ("duration_status", "LEFT"),
        ]);
        let mut info = InfoBuffer::new(0.0);
        let (f, _) = run(&mut sl, &info, 0.0);
        assert!(f.is_some());
        let (_, p) = run(&mut sl, &info, 1.0);
        assert!(p.contains(&("LEFT".into(), Value::Double(1.0))), "{p:?}");
        let (_, p) = run(&mut sl, &info, 2.0);
        assert!(p.contains(&("DONE".into(), s("p"))), "{p:?}");
        assert!(!sl.core.completed, "perpetual");
        // The clock restarts at once for a perpetual behaviour.
        let (f, p) = run(&mut sl, &info, 2.5);
        assert!(f.is_some());
        assert!(!p.iter().any(|(v, _)| v == "DONE"), "{p:?}");
        info.set_time(3.0);
        info.set_str("RST", "go", 3.0);
        let (_, _) = run(&mut sl, &info, 3.0);
        let (_, p) = run(&mut sl, &info, 4.9);
        assert!(!p.iter().any(|(v, _)| v == "DONE"), "reset at 3.0: {p:?}");
        let (_, p) = run(&mut sl, &info, 5.0);
        assert!(p.iter().any(|(v, _)| v == "DONE"), "{p:?}");
    }

    #[test]
    fn nostarve_idles_and_spawned_contact_behaviour_completes() {
        let mut sl = slot(&[("nostarve", "FEED,1")]);
        let mut info = InfoBuffer::new(0.0);
        run(&mut sl, &info, 0.0);
        assert_eq!(sl.core.state, RunState::Idle);
        info.set_double("FEED", 1.0, 0.0);
        run(&mut sl, &info, 0.5);
        assert_eq!(sl.core.state, RunState::Active);
        info.set_time(2.0);
        run(&mut sl, &info, 2.0);
        assert_eq!(sl.core.state, RunState::Idle, "FEED older than 1 s");

        let mut c = slot(&[("contact", "gilda"), ("endflag", "GONE = 1")]);
        c.core.spawn_prefix = Some("p".into());
        let (f, p) = run(&mut c, &info, 3.0);
        assert!(f.is_none());
        assert_eq!(c.core.state, RunState::Completed);
        assert!(p.contains(&("GONE".into(), Value::Double(1.0))));
    }
}
