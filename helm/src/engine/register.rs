//! The variables the helm registers for, in the order it registers them, for the
//! `IVPHELM_REGISTER` posts (spec §4.2 steps 6 and 8, §4.5 step 14, §4.10, §4.11).
//!
//! * [`STANDARD`]: registered at connection and again at startup.
//! * [`behavior_vars`]: one behaviour's variables in the reference's order — its
//!   condition variables, the `duration_reset` variable, its own information
//!   variables (constructor-time first, then configured ones), the `nostarve`
//!   variables and its `updates` variable.
//! * [`NewVars`]: the set already registered by deciding iterations, so each iteration
//!   registers only variables it has not registered before (`getNewInfoVars`); the
//!   first deciding iteration registers them all.

use super::behavior_set::Slot;
use std::collections::BTreeSet;

/// The standard registrations, in order (`OtherOverrideVar` follows `HELM_MAP_CLEAR`).
pub const STANDARD: &[&str] = &[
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
    "AIS_REPORT",
    "NODE_REPORT",
    "AIS_REPORT_LOCAL",
    "NODE_REPORT_LOCAL",
];

/// Appends `v` to `out` unless already there.
fn add(out: &mut Vec<String>, v: &str) {
    if !out.iter().any(|x| x == v) {
        out.push(v.to_string());
    }
}

/// One behaviour's registered variables, in order, appended to `out` (duplicates
/// skipped).
pub fn behavior_vars(slot: &Slot, out: &mut Vec<String>) {
    let g = &slot.core.params;
    for c in &g.conditions {
        for v in c.cond.vars() {
            add(out, &v);
        }
    }
    if let Some((v, _)) = &g.duration_reset {
        add(out, v);
    }
    for v in slot.bhv.info_vars() {
        add(out, v);
    }
    for v in slot.bhv.dynamic_info_vars() {
        add(out, &v);
    }
    if let Some((vars, _)) = &g.nostarve {
        for v in vars {
            add(out, v);
        }
    }
    if let Some(v) = &g.updates {
        add(out, v);
    }
}

/// Every behaviour's variables (set order) followed by the mode condition variables.
pub fn info_vars<'a>(
    slots: impl IntoIterator<Item = &'a Slot>,
    mode_vars: &[String],
) -> Vec<String> {
    let mut out = Vec::new();
    for s in slots {
        behavior_vars(s, &mut out);
    }
    for v in mode_vars {
        add(&mut out, v);
    }
    out
}

/// The variables registered by deciding iterations so far.
#[derive(Debug, Clone, Default)]
pub struct NewVars {
    seen: BTreeSet<String>,
}

impl NewVars {
    /// The variables of `all` not registered before, in order; they count as
    /// registered from now on.
    pub fn take_new(&mut self, all: Vec<String>) -> Vec<String> {
        // A name is copied only when new (nearly all are known after the first
        // deciding iteration).
        all.into_iter()
            .filter(|v| !self.seen.contains(v) && self.seen.insert(v.clone()))
            .collect()
    }

    /// Forgets everything (a restarted helm registers afresh).
    pub fn clear(&mut self) {
        self.seen.clear();
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::behaviors::build_behavior;
    use crate::ivp::Domain;

    fn slot(kind: &str, lines: &[(&str, &str)]) -> Slot {
        let d: Domain = "course:0:359:360 speed:0:4:41".parse().unwrap();
        let (bhv, core) = build_behavior(kind, &d, "a", lines.iter().copied()).unwrap();
        Slot {
            bhv,
            core,
            last_fn: None,
            seed: String::new(),
        }
    }

    #[test]
    fn reference_order_and_new_only() {
        let a = slot(
            "BHV_Waypoint",
            &[
                ("condition", "RETURN = false"),
                ("condition", "DEPLOY = true"),
                ("updates", "WPT_UPDATE"),
            ],
        );
        let b = slot(
            "BHV_ConstantSpeed",
            &[
                ("condition", "SPD=true"),
                ("condition", "DEPLOY = true"),
                ("updates", "SPEED_UPDATE"),
                ("duration_reset", "CONST_SPD_RESET=true"),
            ],
        );
        let all = info_vars([&a, &b], &["MODE".to_string(), "DEPLOY".to_string()]);
        assert_eq!(
            all,
            [
                "RETURN",
                "DEPLOY",
                "NAV_X",
                "NAV_Y",
                "NAV_SPEED",
                "WPT_UPDATE",
                "SPD",
                "CONST_SPD_RESET",
                "SPEED_UPDATE",
                "MODE"
            ]
        );
        let mut n = NewVars::default();
        assert_eq!(n.take_new(all.clone()).len(), all.len());
        assert!(n.take_new(all).is_empty());
        let mut more = vec!["NEW".to_string(), "MODE".to_string()];
        more.dedup();
        assert_eq!(n.take_new(more), ["NEW"]);
    }
}
