//! `.bhv` behaviour files: lexer and parser into a typed, behaviour-agnostic
//! [`MissionSpec`] (spec §5.1–§5.4, §6.1; quirks §14.17–§14.19).
//!
//! Lexical rules, as in MOOS-IvP's `Populator_BehaviorSet`:
//! * a line whose last non-blank character is `\` is joined with the next line;
//! * lines are trimmed; a line starting with `#` is skipped entirely (so un-preprocessed
//!   `#include`/`#define` lines vanish); `//` starts a comment anywhere, and a line that is
//!   only a `//` comment counts as a **blank line**; `#` inside a line is data (it is the
//!   `updates` separator);
//! * brace splitting: a leading `{` or `}` on a longer line is handled first as its own
//!   line, a trailing `{` after the rest. A trailing `}` is **not** split (§14.17): it stays
//!   in the value and the block stays open. Where the original would then fail on the next
//!   declaration, we report it with a hint.
//! * keywords (case-insensitive) `initialize `, `initialize_ `, `set ` need a following
//!   blank; `behavior` is matched as a prefix.
//! * a top-level `{ ... }` block not preceded by a declaration is ignored (this is how
//!   `//Behavior = BHV_X` comments out a whole behaviour); after it, the next non-blank
//!   line must be a declaration or the file is rejected (§14.17).
//! * a `set` entry's ELSE value is the first non-blank line after its `}`; a blank line
//!   or a declaration ends the entry without ELSE.
//!
//! Every behaviour parameter line is kept, in order, as a [`Param`] (name lower-cased,
//! value verbatim, line, column). The generic parameters of §5.4 are additionally typed in
//! [`GenericParams`]; behaviour-specific ones are left for the behaviour to validate.
//! [`GenericParams::apply`] is public so the engine can reuse it for `updates` (§7.1).
//!
//! Checked here (the original checks them at helm start): behaviour names unique by prefix
//! (§5.3, §14.18), among behaviours instantiated at startup (spawn-only templates are
//! exempt; spawned names are checked exactly by the engine). Behaviour types are not
//! checked: any `BHV_*` word is accepted and left to the behaviour registry. Reproduced: a template without `name` inherits the previous spec's
//! spawn prefix and `max_spawnings` (§14.19).

use super::error::{Error, ErrorKind};
use crate::logic::flags::add_flag_spec;
use crate::logic::{is_number, Condition, FlagSpec, InfoBuffer, ModeEntry, ModeSet, Value};

/// One `initialize` / `initialize_` assignment (§5.2).
#[derive(Debug, Clone, PartialEq)]
pub struct InitVar {
    /// Variable name.
    pub var: String,
    /// Value typed `auto` (numeric → double, quotes removed).
    pub value: Value,
    /// `initialize_`: post only if no other app provided the variable (deferred).
    pub deferred: bool,
    /// Source line.
    pub line: usize,
}

/// One parameter line of a behaviour block.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Param {
    /// Parameter name, lower-cased, as written otherwise (a leading `_` is kept).
    pub name: String,
    /// Value, trimmed, case preserved.
    pub value: String,
    /// Source line.
    pub line: usize,
    /// Column of the value.
    pub col: usize,
    /// Column of the parameter name.
    pub name_col: usize,
}

/// `duration` (§5.4).
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum DurationLimit {
    /// `no-time-limit` or a negative number.
    NoTimeLimit,
    /// A limit in seconds.
    Seconds(f64),
}

/// `templating` (§7.2).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Templating {
    /// Not a template (default).
    #[default]
    Disallow,
    /// Only instantiated by spawn requests.
    Spawn,
    /// Instantiated at startup and spawnable.
    Clone,
}

/// `comms_policy` ceiling (§5.4).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum CommsPolicy {
    /// `open`
    Open,
    /// `lean`
    Lean,
    /// `dire`
    Dire,
}

/// A behaviour condition with its raw text.
#[derive(Debug, Clone, PartialEq)]
pub struct RawCondition {
    /// The text as written (before the comma quirk).
    pub raw: String,
    /// The parsed condition.
    pub cond: Condition,
}

/// The generic parameters every behaviour accepts (§5.4), typed. `None`/empty means "not
/// given" (the behaviour's default applies).
#[derive(Debug, Clone, PartialEq, Default)]
pub struct GenericParams {
    /// `name` / `descriptor`.
    pub name: Option<String>,
    /// `pwt` / `priwt` / `priority`.
    pub pwt: Option<f64>,
    /// `condition` lines (all must hold).
    pub conditions: Vec<RawCondition>,
    /// `duration`.
    pub duration: Option<DurationLimit>,
    /// `duration_status` variable.
    pub duration_status: Option<String>,
    /// `duration_reset` `VAR=VAL` (VAL may be empty).
    pub duration_reset: Option<(String, String)>,
    /// `duration_idle_decay`.
    pub duration_idle_decay: Option<bool>,
    /// `perpetual`.
    pub perpetual: Option<bool>,
    /// `updates` variable.
    pub updates: Option<String>,
    /// `nostarve` / `no_starve`: variables and max age in seconds.
    pub nostarve: Option<(Vec<String>, f64)>,
    /// `post_mapping` pairs `(from, to)`; `to = silent` suppresses.
    pub post_mappings: Vec<(String, String)>,
    /// `runflag`
    pub runflags: Vec<FlagSpec>,
    /// `runxflag`
    pub runxflags: Vec<FlagSpec>,
    /// `idleflag`
    pub idleflags: Vec<FlagSpec>,
    /// `activeflag`
    pub activeflags: Vec<FlagSpec>,
    /// `inactiveflag`
    pub inactiveflags: Vec<FlagSpec>,
    /// `endflag`
    pub endflags: Vec<FlagSpec>,
    /// `spawnflag`
    pub spawnflags: Vec<FlagSpec>,
    /// `spawnxflag`
    pub spawnxflags: Vec<FlagSpec>,
    /// `configflag`
    pub configflags: Vec<FlagSpec>,
    /// `comms_policy`.
    pub comms_policy: Option<CommsPolicy>,
    /// `build_info` entries (and `precision` as `precision=<v>`); a `clear` empties the
    /// list and stays as its first entry (see `behaviors::reflect::build_info`).
    pub build_info: Vec<String>,
    /// `us` (ownship; normally set by the helm).
    pub us: Option<String>,
}

/// Every parameter name [`GenericParams::apply`] handles, plus the spec-level
/// `templating` and `max_spawnings`.
pub const GENERIC_PARAMS: &[&str] = &[
    "name",
    "descriptor",
    "pwt",
    "priwt",
    "priority",
    "condition",
    "duration",
    "duration_status",
    "duration_reset",
    "duration_idle_decay",
    "perpetual",
    "updates",
    "nostarve",
    "no_starve",
    "post_mapping",
    "runflag",
    "run_flag",
    "runxflag",
    "runx_flag",
    "idleflag",
    "idle_flag",
    "activeflag",
    "active_flag",
    "inactiveflag",
    "inactive_flag",
    "endflag",
    "end_flag",
    "spawnflag",
    "spawn_flag",
    "spawnxflag",
    "spawnx_flag",
    "configflag",
    "config_flag",
    "comms_policy",
    "build_info",
    "precision",
    "us",
    "templating",
    "max_spawnings",
];

fn bad(param: &str, value: &str, expected: &str) -> ErrorKind {
    ErrorKind::BadParam {
        param: param.to_string(),
        value: value.to_string(),
        expected: expected.to_string(),
    }
}

fn parse_bool(param: &str, v: &str) -> Result<bool, ErrorKind> {
    match v.to_ascii_lowercase().as_str() {
        "true" => Ok(true),
        "false" => Ok(false),
        _ => Err(bad(param, v, "true or false")),
    }
}

fn valid_name(n: &str) -> bool {
    !n.is_empty()
        && n.chars()
            .all(|c| c.is_ascii_alphanumeric() || "_-[]()#@+".contains(c))
}

fn single_var(param: &str, v: &str) -> Result<String, ErrorKind> {
    if v.is_empty() || v.contains(char::is_whitespace) {
        Err(bad(param, v, "a variable name without blanks"))
    } else {
        Ok(v.to_string())
    }
}

impl GenericParams {
    /// Applies one generic parameter. `Ok(true)`: handled; `Ok(false)`: not a generic
    /// parameter (the behaviour's own `setParam` decides); `Err`: generic but invalid.
    ///
    /// Names are compared exactly (case-sensitive, as for `updates`, §14.6); a leading `_`
    /// is ignored. `.bhv` lines arrive lower-cased from the parser.
    pub fn apply(&mut self, name: &str, value: &str) -> Result<bool, ErrorKind> {
        let p = name.strip_prefix('_').unwrap_or(name);
        let v = value.trim();
        let flag_list = match p {
            "runflag" | "run_flag" => Some(&mut self.runflags),
            "runxflag" | "runx_flag" => Some(&mut self.runxflags),
            "idleflag" | "idle_flag" => Some(&mut self.idleflags),
            "activeflag" | "active_flag" => Some(&mut self.activeflags),
            "inactiveflag" | "inactive_flag" => Some(&mut self.inactiveflags),
            "endflag" | "end_flag" => Some(&mut self.endflags),
            "spawnflag" | "spawn_flag" => Some(&mut self.spawnflags),
            "spawnxflag" | "spawnx_flag" => Some(&mut self.spawnxflags),
            "configflag" | "config_flag" => Some(&mut self.configflags),
            _ => None,
        };
        if let Some(list) = flag_list {
            add_flag_spec(list, v)?;
            return Ok(true);
        }
        match p {
            "name" | "descriptor" => {
                if !valid_name(v) {
                    return Err(bad(p, v, "a name of [A-Za-z0-9_-[]()#@+]"));
                }
                self.name = Some(v.to_string());
            }
            "pwt" | "priwt" | "priority" => match v.parse::<f64>() {
                Ok(w) if is_number(v) && w >= 0.0 => self.pwt = Some(w),
                _ => return Err(bad(p, v, "a number >= 0")),
            },
            "condition" => {
                let cond = Condition::parse_behavior(v)?;
                self.conditions.push(RawCondition {
                    raw: v.to_string(),
                    cond,
                });
            }
            "duration" => {
                if v.eq_ignore_ascii_case("no-time-limit") {
                    self.duration = Some(DurationLimit::NoTimeLimit);
                } else {
                    match v.parse::<f64>() {
                        Ok(d) if is_number(v) => {
                            self.duration = Some(if d < 0.0 {
                                DurationLimit::NoTimeLimit
                            } else {
                                DurationLimit::Seconds(d)
                            })
                        }
                        _ => return Err(bad(p, v, "seconds or no-time-limit")),
                    }
                }
            }
            "duration_status" => self.duration_status = Some(single_var(p, v)?),
            "duration_reset" => {
                let (var, val) = match v.find('=') {
                    Some(i) => (v[..i].trim(), v[i + 1..].trim()),
                    None => (v, ""),
                };
                if var.is_empty() || var.contains(char::is_whitespace) {
                    return Err(bad(p, v, "VAR=VALUE"));
                }
                self.duration_reset = Some((var.to_string(), val.to_string()));
            }
            "duration_idle_decay" => self.duration_idle_decay = Some(parse_bool(p, v)?),
            // The original treats anything but `true` as false.
            "perpetual" => self.perpetual = Some(v.eq_ignore_ascii_case("true")),
            "updates" => self.updates = Some(single_var(p, v)?),
            "nostarve" | "no_starve" => {
                let parts: Vec<&str> = v.split(',').map(str::trim).collect();
                let secs = parts.last().and_then(|s| {
                    if is_number(s) {
                        s.parse::<f64>().ok()
                    } else {
                        None
                    }
                });
                match secs {
                    Some(secs) if parts.len() >= 2 && parts.iter().all(|s| !s.is_empty()) => {
                        let vars = parts[..parts.len() - 1]
                            .iter()
                            .map(|s| s.to_string())
                            .collect();
                        self.nostarve = Some((vars, secs));
                    }
                    _ => return Err(bad(p, v, "VAR1,VAR2,...,seconds")),
                }
            }
            "post_mapping" => {
                let parts: Vec<&str> = v.split(',').map(str::trim).collect();
                if parts.len() != 2 || parts[0].is_empty() || parts[1].is_empty() {
                    return Err(bad(p, v, "FROM,TO"));
                }
                self.post_mappings
                    .push((parts[0].to_string(), parts[1].to_string()));
            }
            "comms_policy" => {
                self.comms_policy = Some(match v.to_ascii_lowercase().as_str() {
                    "open" => CommsPolicy::Open,
                    "lean" => CommsPolicy::Lean,
                    "dire" => CommsPolicy::Dire,
                    _ => return Err(bad(p, v, "open, lean or dire")),
                })
            }
            "build_info" => {
                if v.eq_ignore_ascii_case("clear") {
                    // Kept as an entry: it also empties the behaviour's own defaults,
                    // which are set before the mission's lines (reference semantics).
                    self.build_info.clear();
                    self.build_info.push("clear".into());
                } else if v.contains('=') {
                    self.build_info.push(v.to_string());
                } else {
                    return Err(bad(p, v, "key=value or clear"));
                }
            }
            "precision" => {
                if v.is_empty() {
                    return Err(bad(p, v, "a value"));
                }
                self.build_info.push(format!("precision={v}"));
            }
            "us" => self.us = Some(single_var(p, v)?),
            _ => return Ok(false),
        }
        Ok(true)
    }

    /// True if `name` (as [`GenericParams::apply`] sees it) is a generic parameter or
    /// one of the spec-level ones (`templating`, `max_spawnings`).
    pub fn is_generic(name: &str) -> bool {
        let p = name.strip_prefix('_').unwrap_or(name);
        GENERIC_PARAMS.contains(&p)
    }

    /// `duration_reset`: does a fresh posting `posted` of the reset variable match the
    /// configured value? Empty configured value: any posting matches; otherwise string
    /// equality, or numeric equality when both sides are numeric (§5.4).
    pub fn duration_reset_matches(&self, posted: &Value) -> bool {
        let Some((_, want)) = &self.duration_reset else {
            return false;
        };
        if want.is_empty() {
            return true;
        }
        match posted {
            Value::Str(s) => s == want,
            Value::Double(d) => {
                is_number(want) && want.trim().parse::<f64>().is_ok_and(|w| w == *d)
            }
        }
    }

    /// `nostarve`: true if the behaviour must be kept idle because one of the listed
    /// variables is unknown or older than the configured age (§5.4).
    pub fn starved(&self, buffer: &InfoBuffer) -> bool {
        match &self.nostarve {
            None => false,
            Some((vars, secs)) => vars.iter().any(|v| {
                let age = buffer.t_query(v);
                age < 0.0 || age > *secs
            }),
        }
    }

    /// Every flag list with its parameter name, for listing what a behaviour posts.
    pub fn all_flags(&self) -> [(&'static str, &[FlagSpec]); 9] {
        [
            ("runflag", &self.runflags),
            ("runxflag", &self.runxflags),
            ("idleflag", &self.idleflags),
            ("activeflag", &self.activeflags),
            ("inactiveflag", &self.inactiveflags),
            ("endflag", &self.endflags),
            ("spawnflag", &self.spawnflags),
            ("spawnxflag", &self.spawnxflags),
            ("configflag", &self.configflags),
        ]
    }
}

/// One `Behavior = BHV_Type { ... }` block.
#[derive(Debug, Clone, PartialEq)]
pub struct BehaviorSpec {
    /// Behaviour type as written, e.g. `BHV_Waypoint`.
    pub kind: String,
    /// Line of the `Behavior =` declaration.
    pub line: usize,
    /// Column of the type in that line.
    pub kind_col: usize,
    /// Every parameter line in file order (including generic ones, `templating` and
    /// `max_spawnings`).
    pub params: Vec<Param>,
    /// The generic parameters, typed.
    pub generic: GenericParams,
    /// `templating`.
    pub templating: Templating,
    /// `max_spawnings` (0 = unlimited); inherited from the previous spec if unset (§14.19).
    pub max_spawnings: u32,
    /// Spawn name prefix: the last `name` seen in this or, if none, a previous spec (§14.19).
    pub spawn_prefix: String,
}

impl BehaviorSpec {
    /// The behaviour's name, if configured.
    pub fn name(&self) -> Option<&str> {
        self.generic.name.as_deref()
    }

    /// The parameter lines the behaviour itself must validate (not generic, §5.4).
    pub fn specific_params(&self) -> impl Iterator<Item = &Param> {
        self.params
            .iter()
            .filter(|p| !GenericParams::is_generic(&p.name))
    }

    /// The config lines to apply when building the behaviour (all but `templating` and
    /// `max_spawnings`, which the spec itself consumes, §5.3).
    pub fn config_lines(&self) -> impl Iterator<Item = &Param> {
        self.params.iter().filter(|p| {
            let n = p.name.strip_prefix('_').unwrap_or(&p.name);
            n != "templating" && n != "max_spawnings"
        })
    }

    /// All values of parameter `name` in order.
    pub fn param_values<'a>(&'a self, name: &'a str) -> impl Iterator<Item = &'a str> + 'a {
        self.params
            .iter()
            .filter(move |p| p.name == name)
            .map(|p| p.value.as_str())
    }
}

/// Everything a set of `.bhv` files declares.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct MissionSpec {
    /// `initialize` / `initialize_` assignments in order.
    pub initialize: Vec<InitVar>,
    /// Mode declarations in order.
    pub modes: ModeSet,
    /// Line of each mode declaration (parallel to `modes.entries`).
    pub mode_lines: Vec<usize>,
    /// Behaviour blocks in order.
    pub behaviors: Vec<BehaviorSpec>,
}

impl MissionSpec {
    /// Appends another file's declarations (the helm accepts several `.bhv` files).
    pub fn extend(&mut self, other: MissionSpec) {
        self.initialize.extend(other.initialize);
        self.modes.entries.extend(other.modes.entries);
        self.mode_lines.extend(other.mode_lines);
        self.behaviors.extend(other.behaviors);
    }
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum State {
    Top,
    BhvDeclared,
    BhvDefining,
    SetDeclared,
    SetDefining,
    SetDefinedIsh,
    MiscDefining,
    MiscDefinedIsh,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Keyword {
    Init,
    InitDeferred,
    Set,
    Behavior,
}

fn keyword(line: &str) -> Option<Keyword> {
    let b = line.as_bytes();
    let kw_blank = |kw: &str| {
        b.len() > kw.len()
            && b[..kw.len()].eq_ignore_ascii_case(kw.as_bytes())
            && (b[kw.len()] == b' ' || b[kw.len()] == b'\t')
    };
    if kw_blank("initialize_") {
        Some(Keyword::InitDeferred)
    } else if kw_blank("initialize") {
        Some(Keyword::Init)
    } else if kw_blank("set") {
        Some(Keyword::Set)
    } else if b.len() >= 8 && b[..8].eq_ignore_ascii_case(b"behavior") {
        Some(Keyword::Behavior)
    } else {
        None
    }
}

/// Splits on commas outside double quotes, returning (byte offset, piece).
fn split_commas_quoted(s: &str) -> Vec<(usize, &str)> {
    let mut out = Vec::new();
    let mut in_q = false;
    let mut start = 0;
    for (i, c) in s.char_indices() {
        match c {
            '"' => in_q = !in_q,
            ',' if !in_q => {
                out.push((start, &s[start..i]));
                start = i + 1;
            }
            _ => {}
        }
    }
    out.push((start, &s[start..]));
    out
}

fn char_col(s: &str, byte: usize) -> usize {
    s.get(..byte).map_or(1, |p| p.chars().count() + 1)
}

struct Parser<'a> {
    file: &'a str,
    state: State,
    spec: MissionSpec,
    mode: Option<(ModeEntry, usize)>,
    bhv_open_line: usize,
    misc_open_line: usize,
    carry_prefix: String,
    carry_max: u32,
    names: Vec<(String, usize)>,
}

impl<'a> Parser<'a> {
    fn err(&self, line: usize, col: usize, kind: ErrorKind) -> Error {
        Error::new(self.file, line, col, kind)
    }

    fn finish_mode(&mut self) {
        if let Some((entry, line)) = self.mode.take() {
            self.spec.modes.entries.push(entry);
            self.spec.mode_lines.push(line);
        }
    }

    fn finish_behavior(&mut self, line: usize) -> Result<(), Error> {
        let Some(b) = self.spec.behaviors.last() else {
            return Ok(());
        };
        // Spawn-only templates are not instantiated at startup, so they do not take part
        // in the startup uniqueness check (§14.18).
        let checked = b.templating != Templating::Spawn;
        if let Some(name) = b.generic.name.clone().filter(|_| checked) {
            for (other, other_line) in &self.names {
                if other.starts_with(&name) || name.starts_with(other.as_str()) {
                    let name_line = b
                        .params
                        .iter()
                        .rev()
                        .find(|p| p.name == "name" || p.name == "descriptor")
                        .map_or(line, |p| p.line);
                    return Err(self.err(
                        name_line,
                        1,
                        ErrorKind::NameConflict {
                            name: name.clone(),
                            other: other.clone(),
                            other_line: *other_line,
                        },
                    ));
                }
            }
            let name_line = b
                .params
                .iter()
                .rev()
                .find(|p| p.name == "name" || p.name == "descriptor")
                .map_or(line, |p| p.line);
            self.names.push((name, name_line));
        }
        Ok(())
    }

    /// Handles one (brace-split) piece of a line. `col` is the piece's 1-based column.
    fn handle(&mut self, piece: &str, line: usize, col: usize) -> Result<(), Error> {
        let no_comment = match piece.find("//") {
            Some(i) => &piece[..i],
            None => piece,
        };
        let lead = no_comment.len() - no_comment.trim_start().len();
        let col = col + no_comment[..lead].chars().count();
        let text = no_comment.trim();

        if text.is_empty() {
            match self.state {
                State::MiscDefinedIsh => self.state = State::Top,
                State::SetDefinedIsh => {
                    self.finish_mode();
                    self.state = State::Top;
                }
                _ => {}
            }
            return Ok(());
        }
        if text == "{" {
            self.state = match self.state {
                State::Top => {
                    self.misc_open_line = line;
                    State::MiscDefining
                }
                State::BhvDeclared => State::BhvDefining,
                State::SetDeclared => State::SetDefining,
                _ => {
                    return Err(Error::expected(
                        self.file,
                        line,
                        col,
                        "a parameter line or `}` (unexpected `{`)",
                        text,
                    ))
                }
            };
            return Ok(());
        }
        if text == "}" {
            self.state = match self.state {
                State::MiscDefining => State::MiscDefinedIsh,
                State::BhvDefining => {
                    self.finish_behavior(line)?;
                    State::Top
                }
                State::SetDefining => State::SetDefinedIsh,
                _ => {
                    return Err(Error::expected(
                        self.file,
                        line,
                        col,
                        "a declaration (unexpected `}`)",
                        text,
                    ))
                }
            };
            return Ok(());
        }
        let kw = keyword(text);
        match self.state {
            State::MiscDefining => Ok(()),
            State::MiscDefinedIsh => {
                if kw.is_some() {
                    self.state = State::Top;
                    self.handle_top(text, kw, line, col)
                } else {
                    Err(Error::expected(
                        self.file,
                        line,
                        col,
                        "a blank line or a declaration after an ignored `{...}` block",
                        text,
                    ))
                }
            }
            State::SetDefinedIsh => {
                if kw.is_some() {
                    self.finish_mode();
                    self.state = State::Top;
                    return self.handle_top(text, kw, line, col);
                }
                if let Some((entry, _)) = self.mode.as_mut() {
                    if let Err(e) = entry.set_else(text) {
                        return Err(self.err(line, col, e.into()));
                    }
                }
                self.finish_mode();
                self.state = State::Top;
                Ok(())
            }
            State::Top => self.handle_top(text, kw, line, col),
            State::BhvDeclared | State::SetDeclared => Err(Error::expected(
                self.file,
                line,
                col,
                "`{` opening the block",
                text,
            )),
            State::SetDefining => {
                if kw.is_some() {
                    return Err(self.unclosed(line, col, text, "set"));
                }
                let res = match self.mode.as_mut() {
                    Some((entry, _)) => entry.add_condition(text),
                    None => Ok(()),
                };
                res.map_err(|e| self.err(line, col, e.into()))
            }
            State::BhvDefining => self.handle_param(text, line, col),
        }
    }

    fn unclosed(&self, line: usize, col: usize, text: &str, what: &str) -> Error {
        let opened = if what == "set" {
            self.mode.as_ref().map_or(0, |m| m.1)
        } else {
            self.bhv_open_line
        };
        Error::expected(
            self.file,
            line,
            col,
            &format!(
                "`}}` closing the {what} block of line {opened} before a new declaration \
                 (a `}}` at the end of a content line does not close a block)"
            ),
            text,
        )
    }

    fn handle_param(&mut self, text: &str, line: usize, col: usize) -> Result<(), Error> {
        let Some(eq) = text.find('=') else {
            return Err(Error::expected(
                self.file,
                line,
                col,
                "`param = value`",
                text,
            ));
        };
        let name = text[..eq].trim().to_ascii_lowercase();
        let raw_val = &text[eq + 1..];
        let value = raw_val.trim();
        let vcol =
            col + text[..eq + 1].chars().count() + (raw_val.len() - raw_val.trim_start().len());
        if name.is_empty() {
            return Err(Error::expected(
                self.file,
                line,
                col,
                "a parameter name before `=`",
                text,
            ));
        }
        if name == "behavior" || keyword(text).is_some_and(|k| k != Keyword::Behavior) {
            return Err(self.unclosed(line, col, text, "Behavior"));
        }
        let bare = name.strip_prefix('_').unwrap_or(&name).to_string();
        let file = self.file;
        let carry_prefix = &mut self.carry_prefix;
        let carry_max = &mut self.carry_max;
        let Some(b) = self.spec.behaviors.last_mut() else {
            return Ok(());
        };
        b.params.push(Param {
            name: name.clone(),
            value: value.to_string(),
            line,
            col: vcol,
            name_col: col + text.chars().take_while(|c| c.is_whitespace()).count(),
        });
        match bare.as_str() {
            "templating" => {
                b.templating = match value.to_ascii_lowercase().as_str() {
                    "spawn" => Templating::Spawn,
                    "clone" => Templating::Clone,
                    "disallow" => Templating::Disallow,
                    _ => {
                        return Err(Error::new(
                            file,
                            line,
                            vcol,
                            bad("templating", value, "spawn, clone or disallow"),
                        ))
                    }
                };
                return Ok(());
            }
            "max_spawnings" => {
                match value.parse::<u32>() {
                    Ok(n) => {
                        b.max_spawnings = n;
                        *carry_max = n;
                    }
                    Err(_) => {
                        return Err(Error::new(
                            file,
                            line,
                            vcol,
                            bad("max_spawnings", value, "an unsigned integer"),
                        ))
                    }
                }
                return Ok(());
            }
            _ => {}
        }
        match b.generic.apply(&name, value) {
            Ok(_) => {
                if bare == "name" {
                    b.spawn_prefix = value.to_string();
                    *carry_prefix = value.to_string();
                }
                Ok(())
            }
            Err(kind) => Err(Error::new(file, line, vcol, kind)),
        }
    }

    fn handle_top(
        &mut self,
        text: &str,
        kw: Option<Keyword>,
        line: usize,
        col: usize,
    ) -> Result<(), Error> {
        match kw {
            None => Err(Error::expected(
                self.file,
                line,
                col,
                "`initialize`, `set` or `Behavior =`",
                text,
            )),
            Some(k @ (Keyword::Init | Keyword::InitDeferred)) => {
                let skip = if k == Keyword::Init { 10 } else { 11 };
                let rest = &text[skip..];
                let base = col + skip;
                for (off, piece) in split_commas_quoted(rest) {
                    let pcol = base + char_col(rest, off) - 1;
                    let pcol = pcol + (piece.len() - piece.trim_start().len());
                    let piece = piece.trim();
                    let Some(eq) = piece.find('=') else {
                        return Err(Error::expected(
                            self.file,
                            line,
                            pcol,
                            "`VAR = value`",
                            piece,
                        ));
                    };
                    let var = piece[..eq].trim();
                    let val = piece[eq + 1..].trim();
                    if var.is_empty() || var.contains(char::is_whitespace) || val.is_empty() {
                        return Err(Error::expected(
                            self.file,
                            line,
                            pcol,
                            "`VAR = value` (VAR without blanks, non-empty value)",
                            piece,
                        ));
                    }
                    self.spec.initialize.push(InitVar {
                        var: var.to_string(),
                        value: Value::auto(val),
                        deferred: k == Keyword::InitDeferred,
                        line,
                    });
                }
                Ok(())
            }
            Some(Keyword::Set) => {
                let rest = &text[3..];
                let Some(eq) = rest.find('=') else {
                    return Err(Error::expected(
                        self.file,
                        line,
                        col + 4,
                        "`set VAR = VALUE`",
                        text,
                    ));
                };
                let entry = ModeEntry::new(&rest[..eq], &rest[eq + 1..])
                    .map_err(|e| self.err(line, col + 4, e.into()))?;
                self.mode = Some((entry, line));
                self.state = State::SetDeclared;
                Ok(())
            }
            Some(Keyword::Behavior) => {
                let Some(eq) = text.find('=') else {
                    return Err(Error::expected(
                        self.file,
                        line,
                        col,
                        "`Behavior = BHV_Type`",
                        text,
                    ));
                };
                let kind = text[eq + 1..].trim();
                let word = text[..eq].trim();
                if !word.eq_ignore_ascii_case("behavior") {
                    return Err(Error::expected(
                        self.file,
                        line,
                        col,
                        "`Behavior = BHV_Type`",
                        text,
                    ));
                }
                if kind.is_empty() || kind.contains(char::is_whitespace) {
                    return Err(Error::expected(
                        self.file,
                        line,
                        col + text[..eq + 1].chars().count(),
                        "a behavior type such as BHV_Waypoint",
                        kind,
                    ));
                }
                let raw = &text[eq + 1..];
                let kind_col = col
                    + text[..eq + 1].chars().count()
                    + raw[..raw.len() - raw.trim_start().len()].chars().count();
                self.spec.behaviors.push(BehaviorSpec {
                    kind: kind.to_string(),
                    line,
                    kind_col,
                    params: Vec::new(),
                    generic: GenericParams::default(),
                    templating: Templating::Disallow,
                    max_spawnings: self.carry_max,
                    spawn_prefix: self.carry_prefix.clone(),
                });
                self.bhv_open_line = line;
                self.state = State::BhvDeclared;
                Ok(())
            }
        }
    }
}

/// Joins `\`-continued lines; returns (1-based first line number, column offset, text).
fn logical_lines(text: &str) -> Vec<(usize, String)> {
    let mut out: Vec<(usize, String)> = Vec::new();
    let mut pending: Option<(usize, String)> = None;
    for (i, raw) in text.lines().enumerate() {
        let raw = raw.strip_suffix('\r').unwrap_or(raw);
        let (start, mut acc) = match pending.take() {
            Some((s, mut acc)) => {
                acc.push_str(raw.trim_start());
                (s, acc)
            }
            None => (i + 1, raw.to_string()),
        };
        let trimmed_end = acc.trim_end();
        if trimmed_end.ends_with('\\') {
            let cut = trimmed_end.len() - 1;
            acc.truncate(cut);
            pending = Some((start, acc));
        } else {
            out.push((start, acc));
        }
    }
    if let Some(p) = pending {
        out.push(p);
    }
    out
}

/// Parses the text of one `.bhv` file. `file` names it in errors.
pub fn parse_bhv(text: &str, file: &str) -> Result<MissionSpec, Error> {
    let mut p = Parser {
        file,
        state: State::Top,
        spec: MissionSpec::default(),
        mode: None,
        bhv_open_line: 0,
        misc_open_line: 0,
        carry_prefix: String::new(),
        carry_max: 0,
        names: Vec::new(),
    };
    for (line_no, raw) in logical_lines(text) {
        let lead = raw.len() - raw.trim_start().len();
        let col = raw[..lead].chars().count() + 1;
        let line = raw.trim();
        if line.is_empty() {
            p.handle("", line_no, col)?;
            continue;
        }
        if line.starts_with('#') {
            continue;
        }
        let mut rest = line;
        let mut rest_col = col;
        if rest.len() > 1 && (rest.starts_with('{') || rest.starts_with('}')) {
            p.handle(&rest[..1], line_no, col)?;
            rest = &rest[1..];
            rest_col += 1;
        }
        if rest.len() > 1 && rest.ends_with('{') {
            let body = &rest[..rest.len() - 1];
            p.handle(body, line_no, rest_col)?;
            p.handle("{", line_no, rest_col + body.chars().count())?;
        } else {
            p.handle(rest, line_no, rest_col)?;
        }
    }
    let end_line = text.lines().count().max(1);
    match p.state {
        State::BhvDeclared | State::BhvDefining => Err(p.err(
            end_line,
            1,
            ErrorKind::Unterminated {
                what: "Behavior block".into(),
                opened: p.bhv_open_line,
            },
        )),
        State::SetDeclared | State::SetDefining => Err(p.err(
            end_line,
            1,
            ErrorKind::Unterminated {
                what: "set block".into(),
                opened: p.mode.as_ref().map_or(0, |m| m.1),
            },
        )),
        State::MiscDefining => Err(p.err(
            end_line,
            1,
            ErrorKind::Unterminated {
                what: "`{` block".into(),
                opened: p.misc_open_line,
            },
        )),
        State::SetDefinedIsh => {
            p.finish_mode();
            Ok(p.spec)
        }
        State::Top | State::MiscDefinedIsh => Ok(p.spec),
    }
}

/// Reads and parses a `.bhv` file (the only IO in this module).
pub fn parse_bhv_file(path: &std::path::Path) -> Result<MissionSpec, Error> {
    let name = path.display().to_string();
    let text = std::fs::read_to_string(path)
        .map_err(|e| Error::new(&name, 0, 0, ErrorKind::Io(e.to_string())))?;
    parse_bhv(&text, &name)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::logic::{ModeSet, RelOp};
    use proptest::prelude::*;
    use std::collections::HashMap;

    const SMALL: &str = r#"
// a comment
initialize DEPLOY = false, RETURN=false, LABEL="a,b"
initialize_ LATE = 3
#include something.bhv

set MODE = ACTIVE {
  DEPLOY = true
} INACTIVE

set MODE = SURVEY {
  MODE = ACTIVE
  RETURN != true
}

Behavior = BHV_Waypoint
{
  name      = survey
  pwt       = 100
  condition = MODE == SURVEY
  endflag   = RETURN = true
  updates   = WPT_UPDATE
  points    = 0,0 : \
              10,10
  speed = 2   // m/s
}

//Behavior = BHV_Loiter
{
  name = ghost
}

Behavior = BHV_ConstantSpeed {
  _name = cs
  duration = no-time-limit
}
"#;

    #[test]
    fn parses_small_mission() {
        let m = parse_bhv(SMALL, "small.bhv").unwrap();
        assert_eq!(m.initialize.len(), 4);
        assert_eq!(m.initialize[0].var, "DEPLOY");
        assert_eq!(m.initialize[2].value, Value::Str("a,b".into()));
        assert!(m.initialize[3].deferred);
        assert_eq!(m.initialize[3].value, Value::Double(3.0));
        assert_eq!(m.modes.entries.len(), 2);
        assert_eq!(m.modes.entries[0].else_value, "INACTIVE");
        assert_eq!(m.modes.entries[1].prefix, "ACTIVE");
        assert_eq!(m.mode_lines, vec![7, 11]);
        assert_eq!(m.behaviors.len(), 2);
        let w = &m.behaviors[0];
        assert_eq!(
            (w.kind.as_str(), w.name()),
            ("BHV_Waypoint", Some("survey"))
        );
        assert_eq!(w.line, 16);
        assert_eq!(w.generic.pwt, Some(100.0));
        assert_eq!(w.generic.updates.as_deref(), Some("WPT_UPDATE"));
        assert_eq!(w.generic.endflags[0].var, "RETURN");
        let points = w.params.iter().find(|p| p.name == "points").unwrap();
        assert_eq!(points.value, "0,0 : 10,10");
        assert_eq!(points.line, 23);
        let speed: Vec<_> = w.param_values("speed").collect();
        assert_eq!(speed, ["2"]);
        let specific: Vec<_> = w.specific_params().map(|p| p.name.as_str()).collect();
        assert_eq!(specific, ["points", "speed"]);
        let c = &m.behaviors[1];
        assert_eq!(c.name(), Some("cs"));
        assert_eq!(c.generic.duration, Some(DurationLimit::NoTimeLimit));
        assert!(matches!(
            w.generic.conditions[0].cond,
            Condition::Rel {
                op: RelOp::FieldEq,
                ..
            }
        ));
    }

    #[test]
    fn mode_eval_from_parsed() {
        let m = parse_bhv(SMALL, "small.bhv").unwrap();
        let mut v: HashMap<String, Value> = HashMap::new();
        v.insert("DEPLOY".into(), Value::Str("true".into()));
        v.insert("RETURN".into(), Value::Str("false".into()));
        let out = m.modes.evaluate(&v);
        assert_eq!(ModeSet::summary_string(&out), "MODE@ACTIVE:SURVEY");
    }

    #[test]
    fn set_entry_ends_on_declaration_or_blank() {
        let t = "set M = A {\nX = 1\n}\nset M = B {\nM = A\n}\n\nset N = C {\nY=2\n}";
        let m = parse_bhv(t, "t").unwrap();
        assert_eq!(m.modes.entries.len(), 3);
        assert!(m.modes.entries.iter().all(|e| e.else_value.is_empty()));
    }

    #[test]
    fn comment_line_acts_as_blank_after_set() {
        // A `//` line terminates the set entry, so the next word is not its ELSE.
        let t = "set M = A {\nX = 1\n}\n// note\nOFF\n";
        let e = parse_bhv(t, "t.bhv").unwrap_err();
        assert_eq!((e.line, e.col), (5, 1));
    }

    fn err(t: &str) -> Error {
        parse_bhv(t, "e.bhv").unwrap_err()
    }

    #[test]
    fn errors_with_positions() {
        let e = err("Behavior = BHV_X\n{\n  pwt = -3\n}\n");
        assert_eq!((e.line, e.col), (3, 9));
        assert!(e
            .to_string()
            .starts_with("e.bhv:3:9: invalid value `-3` for `pwt`"));
        let e = err("foo = bar\n");
        assert_eq!(
            e.to_string(),
            "e.bhv:1:1: expected `initialize`, `set` or `Behavior =`, found `foo = bar`"
        );
        let e = err("Behavior = BHV_X\n  name = a\n");
        assert_eq!((e.line, e.col), (2, 3));
        let e = err("Behavior = BHV_X\n{\n  speed = 3 }\nBehavior = BHV_Y\n{\n}\n");
        assert_eq!(e.line, 4);
        assert!(e.to_string().contains("does not close a block"), "{e}");
        let e = err("Behavior = BHV_X\n{\n  name = a\n");
        assert!(matches!(e.kind, ErrorKind::Unterminated { opened: 1, .. }));
        let e = err("{\n ignored\n}\nnot a keyword\n");
        assert_eq!(e.line, 4);
        let e = err("set MODE = A {\n  MODE == B\n}\n");
        assert_eq!((e.line, e.col), (2, 3));
        let e = err("Behavior = BHV_X\n{\n  condition = (A=1) and B=2\n}\n");
        assert_eq!((e.line, e.col), (3, 15));
        let e = err(
            "Behavior = BHV_X\n{\n name = wpt\n}\nBehavior = BHV_X\n{\n name = wpt_return\n}\n",
        );
        assert!(matches!(e.kind, ErrorKind::NameConflict { .. }));
        assert_eq!(e.line, 7);
        let e = err("initialize A = 1, B\n");
        assert_eq!((e.line, e.col), (1, 19));
        let e = err("}\n");
        assert_eq!((e.line, e.col), (1, 1));
        let e = err("Behavior = BHV_X\n{\n endflag = #bogus X=1\n}\n");
        assert!(matches!(e.kind, ErrorKind::Flag(_)));
    }

    #[test]
    fn spawn_prefix_inherits() {
        let t = "Behavior = BHV_A\n{\n name = avd_\n templating = spawn\n max_spawnings = 4\n}\n\
                 Behavior = BHV_B\n{\n templating = spawn\n}\n";
        let m = parse_bhv(t, "t").unwrap();
        assert_eq!(m.behaviors[1].spawn_prefix, "avd_");
        assert_eq!(m.behaviors[1].max_spawnings, 4);
        assert_eq!(m.behaviors[1].templating, Templating::Spawn);
        assert_eq!(m.behaviors[1].name(), None);
        assert_eq!(m.behaviors[0].config_lines().count(), 1);
    }

    #[test]
    fn generic_apply_for_updates() {
        let mut g = GenericParams::default();
        assert_eq!(g.apply("pwt", "50"), Ok(true));
        assert_eq!(g.apply("speed", "2"), Ok(false));
        assert_eq!(
            g.apply("PWT", "50"),
            Ok(false),
            "update names are case-sensitive"
        );
        assert!(g.apply("duration_idle_decay", "maybe").is_err());
        assert_eq!(g.apply("nostarve", "NAV_X,NAV_Y,5"), Ok(true));
        assert_eq!(
            g.nostarve,
            Some((vec!["NAV_X".into(), "NAV_Y".into()], 5.0))
        );
        assert_eq!(g.apply("endflag", "A=1"), Ok(true));
        assert_eq!(g.apply("endflag", "clearall"), Ok(true));
        assert!(g.endflags.is_empty());
        assert_eq!(g.apply("precision", "0.5"), Ok(true));
        assert_eq!(g.build_info, ["precision=0.5"]);
        assert!(GenericParams::is_generic("condition"));
        assert!(GenericParams::is_generic("_endflag"));
        assert!(GenericParams::is_generic("templating"));
        assert!(!GenericParams::is_generic("points"));
    }

    #[test]
    fn generic_list_matches_apply() {
        for name in GENERIC_PARAMS {
            let mut g = GenericParams::default();
            let handled = !matches!(g.apply(name, "\u{1}"), Ok(false));
            let spec_level = matches!(*name, "templating" | "max_spawnings");
            assert!(handled || spec_level, "{name}");
        }
        let mut g = GenericParams::default();
        assert_eq!(g.apply("contact", "x"), Ok(false));
    }

    #[test]
    fn duration_reset_and_nostarve_helpers() {
        let mut g = GenericParams::default();
        assert!(!g.duration_reset_matches(&Value::Str("x".into())));
        g.apply("duration_reset", "RESET=1").unwrap();
        assert!(g.duration_reset_matches(&Value::Double(1.0)));
        assert!(g.duration_reset_matches(&Value::Str("1".into())));
        assert!(!g.duration_reset_matches(&Value::Str("true".into())));
        g.apply("duration_reset", "RESET=").unwrap();
        assert!(g.duration_reset_matches(&Value::Str("anything".into())));

        g.apply("nostarve", "NAV_X,2").unwrap();
        let mut b = InfoBuffer::new(10.0);
        assert!(g.starved(&b), "unknown => starved");
        b.set_double("NAV_X", 1.0, 10.0);
        b.set_time(11.5);
        assert!(!g.starved(&b));
        b.set_time(12.5);
        assert!(g.starved(&b));
    }

    #[test]
    fn spawn_templates_skip_prefix_check() {
        let t = "Behavior = BHV_A\n{\n name = avd_\n templating = spawn\n}\n\
                 Behavior = BHV_A\n{\n name = avd_static\n}\n";
        assert_eq!(parse_bhv(t, "t").unwrap().behaviors.len(), 2);
    }

    proptest! {
        #[test]
        fn never_panics(s in "\\PC{0,200}") {
            let _ = parse_bhv(&s, "p");
        }

        #[test]
        fn never_panics_on_bhv_like_text(
            lines in proptest::collection::vec(
                prop_oneof![
                    Just("{".to_string()), Just("}".to_string()), Just(String::new()),
                    Just("Behavior = BHV_X".to_string()), Just("set M = A {".to_string()),
                    Just("} ELSE".to_string()), Just("initialize A=1".to_string()),
                    "[a-z_]{1,6} ?= ?[A-Za-z0-9=,$\\[\\]#(){}\\\\ ]{0,12}",
                ],
                0..20)
        ) {
            let _ = parse_bhv(&lines.join("\n"), "p");
        }
    }
}
