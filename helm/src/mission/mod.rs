//! Mission files: `.bhv` behaviour files, the nsplug preprocessor and `.moos` files
//! (spec §5.1–§5.4, §5.8, §5.9, §6.1), plus the summary `backseat check` prints.
//!
//! The parsers work on `&str` and are pure; the `*_file` front ends are the only
//! functions that read files.

pub mod bhv;
pub mod check;
pub mod error;
pub mod moos_file;
pub mod nsplug;

pub use bhv::{
    parse_bhv, parse_bhv_file, BehaviorSpec, GenericParams, InitVar, MissionSpec, Param, Templating,
};
pub use check::{check_file, CheckError, CheckReport};
pub use error::{Error, ErrorKind};
pub use moos_file::{parse_moos, parse_moos_file, MoosFile, MoosParam, ProcessConfig};

use crate::logic::FlagSpec;
use std::collections::BTreeSet;
use std::fmt;

/// One behaviour in a [`MissionSummary`].
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct BehaviorSummary {
    /// Configured name (`None`: the behaviour's default applies).
    pub name: Option<String>,
    /// Behaviour type.
    pub kind: String,
    /// Declaration line.
    pub line: usize,
    /// Templating mode.
    pub templating: Templating,
}

/// One mode declaration in a [`MissionSummary`].
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct ModeSummary {
    /// Mode variable.
    pub var: String,
    /// Parent prefix (empty for top-level entries).
    pub prefix: String,
    /// Value.
    pub value: String,
    /// ELSE value (empty if none).
    pub else_value: String,
    /// Declaration line.
    pub line: usize,
}

/// What a mission declares, reads and writes: the report of `backseat check FILE.bhv`.
#[derive(Debug, Clone, PartialEq, Eq, Default)]
pub struct MissionSummary {
    /// Behaviours in file order.
    pub behaviors: Vec<BehaviorSummary>,
    /// Mode declarations in file order.
    pub modes: Vec<ModeSummary>,
    /// Variables set by `initialize` / `initialize_`.
    pub initialized: BTreeSet<String>,
    /// Variables read: conditions (behaviours, modes, flag `[if]`s), `updates`,
    /// `duration_reset`, `nostarve`.
    pub reads: BTreeSet<String>,
    /// Variables written: flags (generic and behaviour-specific `*flag` parameters that
    /// parse as flags), `duration_status`, mode variables, `initialize`.
    pub writes: BTreeSet<String>,
}

/// Builds the [`MissionSummary`] of a parsed mission.
pub fn summarize(spec: &MissionSpec) -> MissionSummary {
    let mut s = MissionSummary::default();
    for iv in &spec.initialize {
        s.initialized.insert(iv.var.clone());
        s.writes.insert(iv.var.clone());
    }
    for (i, e) in spec.modes.entries.iter().enumerate() {
        s.modes.push(ModeSummary {
            var: e.var.clone(),
            prefix: e.prefix.clone(),
            value: e.value.clone(),
            else_value: e.else_value.clone(),
            line: spec.mode_lines.get(i).copied().unwrap_or(0),
        });
        s.writes.insert(e.var.clone());
        s.reads.extend(e.condition_vars());
    }
    for b in &spec.behaviors {
        s.behaviors.push(BehaviorSummary {
            name: b.generic.name.clone(),
            kind: b.kind.clone(),
            line: b.line,
            templating: b.templating,
        });
        let g = &b.generic;
        for c in &g.conditions {
            s.reads.extend(c.cond.vars());
        }
        s.reads.extend(g.updates.iter().cloned());
        s.reads
            .extend(g.duration_reset.iter().map(|(v, _)| v.clone()));
        if let Some((vars, _)) = &g.nostarve {
            s.reads.extend(vars.iter().cloned());
        }
        s.writes.extend(g.duration_status.iter().cloned());
        let mut note_flag = |f: &FlagSpec| {
            s.writes.insert(f.var.clone());
            s.reads.extend(f.condition_vars());
        };
        for (_, list) in g.all_flags() {
            list.iter().for_each(&mut note_flag);
        }
        for p in b.specific_params() {
            if p.name.ends_with("flag") {
                if let Ok(f) = FlagSpec::parse(&p.value) {
                    note_flag(&f);
                }
            }
        }
    }
    s
}

/// Parses a `.bhv` file and summarises it: what `backseat check FILE.bhv` prints.
pub fn check_bhv_file(path: &std::path::Path) -> Result<MissionSummary, Error> {
    Ok(summarize(&parse_bhv_file(path)?))
}

fn list(f: &mut fmt::Formatter<'_>, title: &str, set: &BTreeSet<String>) -> fmt::Result {
    let items: Vec<&str> = set.iter().map(String::as_str).collect();
    writeln!(f, "{title} ({}): {}", items.len(), items.join(", "))
}

impl fmt::Display for MissionSummary {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        writeln!(f, "behaviors ({}):", self.behaviors.len())?;
        for b in &self.behaviors {
            let t = match b.templating {
                Templating::Disallow => "",
                Templating::Spawn => " [template: spawn]",
                Templating::Clone => " [template: clone]",
            };
            writeln!(
                f,
                "  line {:>4}  {:<20} {}{}",
                b.line,
                b.kind,
                b.name.as_deref().unwrap_or("(unnamed)"),
                t
            )?;
        }
        writeln!(f, "modes ({}):", self.modes.len())?;
        for m in &self.modes {
            let full = if m.prefix.is_empty() {
                m.value.clone()
            } else {
                format!("{}:{}", m.prefix, m.value)
            };
            write!(f, "  line {:>4}  {} = {}", m.line, m.var, full)?;
            if !m.else_value.is_empty() {
                write!(f, " else {}", m.else_value)?;
            }
            writeln!(f)?;
        }
        list(f, "initialized", &self.initialized)?;
        list(f, "reads", &self.reads)?;
        list(f, "writes", &self.writes)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn summary_lists_reads_and_writes() {
        let t = "initialize DEPLOY=false\nset MODE = ACTIVE {\n DEPLOY = true\n} INACTIVE\n\n\
                 Behavior = BHV_Waypoint\n{\n name = w\n condition = MODE == ACTIVE\n updates = WPT_UP\n\
                 endflag = DONE = true [if] (X = 1)\n wptflag = NEXT=$[NX]\n duration_status = LEFT\n\
                 nostarve = NAV_X,3\n templating = clone\n}\n";
        let m = parse_bhv(t, "t.bhv").unwrap();
        let s = summarize(&m);
        let v = |x: &[&str]| x.iter().map(|s| s.to_string()).collect::<BTreeSet<_>>();
        assert_eq!(s.reads, v(&["DEPLOY", "MODE", "NAV_X", "WPT_UP", "X"]));
        assert_eq!(s.writes, v(&["DEPLOY", "DONE", "LEFT", "MODE", "NEXT"]));
        assert_eq!(s.behaviors[0].templating, Templating::Clone);
        let text = s.to_string();
        assert!(
            text.contains("line    6  BHV_Waypoint         w [template: clone]"),
            "{text}"
        );
        assert!(
            text.contains("line    2  MODE = ACTIVE else INACTIVE"),
            "{text}"
        );
    }
}
