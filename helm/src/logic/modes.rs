//! Hierarchical modes: `set MODE = VALUE { conditions } ELSE` entries and their
//! once-per-iteration evaluation (spec §6; quirk §14.12).
//!
//! An entry's *parent prefix* is the text of its first condition of the form
//! `<same VAR> = <text>` (found textually by splitting the raw condition at its first `=`);
//! that one condition is the entry's *mode-var condition*. Evaluation ([`ModeSet::evaluate`])
//! walks the entries in file order, starting from the variables' current values (so the
//! mode variable starts from last iteration's value):
//!
//! * all conditions true → the entry's value;
//! * else, if its mode-var condition holds (vacuously if it has none) → its ELSE value
//!   (possibly empty);
//! * a non-empty result gets `prefix:` prepended, is recorded (later entries overwrite
//!   earlier ones) and is immediately visible to the following entries, as a string —
//!   except to a variable whose current value is a double, which keeps that double for
//!   the rest of the iteration (the original's typed condition slots; only numeric mode
//!   values are affected).
//!
//! The result lists each recorded variable once, alphabetically. The engine writes them
//! into the InfoBuffer and posts them (all under one dedup key, §14.12). Reports:
//! [`ModeSet::modeset_string`] (`IVPHELM_MODESET`) and [`ModeSet::summary_string`]
//! (`MODE@ACTIVE:LOITERING` pairs joined by `#`).

use super::condition::{Condition, ConditionError};
use super::{Value, VarLookup};
use std::collections::BTreeMap;

/// Why a mode declaration is invalid.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum ModeError {
    /// The mode variable is empty or contains blanks.
    #[error("invalid mode variable `{0}`")]
    BadVariable(String),
    /// The mode value is empty.
    #[error("empty mode value")]
    EmptyValue,
    /// The ELSE value is not a single blank-free token.
    #[error("ELSE value must be one word without blanks, got `{0}`")]
    BadElse(String),
    /// A condition line does not parse.
    #[error("bad mode condition: {0}")]
    Condition(#[from] ConditionError),
}

/// One `set VAR = VALUE { ... } ELSE` declaration.
#[derive(Debug, Clone, PartialEq)]
pub struct ModeEntry {
    /// The mode variable (e.g. `MODE`).
    pub var: String,
    /// The value set when all conditions hold.
    pub value: String,
    /// The ELSE value (empty if none).
    pub else_value: String,
    /// Parent prefix (text of the first `VAR = text` condition), empty if none.
    pub prefix: String,
    /// Conditions, each with its raw text.
    pub conditions: Vec<(String, Condition)>,
    /// Index of the mode-var condition, if any.
    pub mode_var_condition: Option<usize>,
}

impl ModeEntry {
    /// Starts an entry `set var = value`.
    pub fn new(var: &str, value: &str) -> Result<ModeEntry, ModeError> {
        let var = var.trim();
        let value = value.trim();
        if var.is_empty() || var.contains([' ', '\t']) {
            return Err(ModeError::BadVariable(var.to_string()));
        }
        if value.is_empty() {
            return Err(ModeError::EmptyValue);
        }
        Ok(ModeEntry {
            var: var.to_string(),
            value: value.to_string(),
            else_value: String::new(),
            prefix: String::new(),
            conditions: Vec::new(),
            mode_var_condition: None,
        })
    }

    /// Adds a condition line (`==` at the top level is rejected, §5.6).
    pub fn add_condition(&mut self, raw: &str) -> Result<(), ModeError> {
        let raw = raw.trim();
        let cond = Condition::parse_mode(raw)?;
        if self.prefix.is_empty() {
            if let Some(i) = raw.find('=') {
                let (left, right) = (raw[..i].trim(), raw[i + 1..].trim());
                if left == self.var && !right.is_empty() {
                    self.prefix = right.to_string();
                    self.mode_var_condition = Some(self.conditions.len());
                }
            }
        }
        self.conditions.push((raw.to_string(), cond));
        Ok(())
    }

    /// Sets the ELSE value (one token without blanks).
    pub fn set_else(&mut self, raw: &str) -> Result<(), ModeError> {
        let raw = raw.trim();
        if raw.is_empty() || raw.contains([' ', '\t']) {
            return Err(ModeError::BadElse(raw.to_string()));
        }
        self.else_value = raw.to_string();
        Ok(())
    }

    /// Parses the one-line form `VAR = VALUE { cond [@#!#@ cond ...] } [ELSE]` (the
    /// original's `ModeEntry::setEntry`; `@#!#@` or a newline separates conditions).
    pub fn parse_inline(text: &str) -> Result<ModeEntry, ModeError> {
        let (var, rest) = text
            .split_once('=')
            .ok_or_else(|| ModeError::BadVariable(text.trim().to_string()))?;
        let open = rest.find('{');
        let close = rest.find('}');
        let (Some(o), Some(c)) = (open, close) else {
            return Err(ModeError::BadElse(rest.trim().to_string()));
        };
        if o > c || rest.matches('{').count() != 1 || rest.matches('}').count() != 1 {
            return Err(ModeError::BadElse(rest.trim().to_string()));
        }
        let mut e = ModeEntry::new(var, &rest[..o])?;
        for cond in rest[o + 1..c].split("@#!#@").flat_map(str::lines) {
            if !cond.trim().is_empty() {
                e.add_condition(cond)?;
            }
        }
        let els = rest[c + 1..].trim();
        if !els.is_empty() {
            e.set_else(els)?;
        }
        Ok(e)
    }

    /// Variables read by this entry's conditions (no duplicates).
    pub fn condition_vars(&self) -> Vec<String> {
        let mut out: Vec<String> = Vec::new();
        for (_, c) in &self.conditions {
            for v in c.vars() {
                if !out.contains(&v) {
                    out.push(v);
                }
            }
        }
        out
    }

    /// The entry's result under `vars` (before the prefix is applied): `Some(value)`,
    /// `Some(else)` (possibly empty), or `None`.
    fn result(&self, vars: &dyn VarLookup) -> Option<&str> {
        if self.conditions.iter().all(|(_, c)| c.eval(vars)) {
            return Some(&self.value);
        }
        let mode_var_ok = match self.mode_var_condition {
            Some(i) => self.conditions.get(i).is_some_and(|(_, c)| c.eval(vars)),
            None => true,
        };
        if mode_var_ok {
            Some(&self.else_value)
        } else {
            None
        }
    }

    fn parent(&self) -> &str {
        if self.prefix.is_empty() {
            "---"
        } else {
            self.prefix.rsplit(':').next().unwrap_or("---")
        }
    }
}

/// The ordered set of mode declarations of a mission.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct ModeSet {
    /// Entries in file order.
    pub entries: Vec<ModeEntry>,
}

/// A lookup that sees values set during mode evaluation on top of the base values.
struct Overlay<'a> {
    base: &'a dyn VarLookup,
    set: &'a BTreeMap<String, String>,
}

impl VarLookup for Overlay<'_> {
    fn lookup(&self, name: &str) -> Option<Value> {
        let base = self.base.lookup(name);
        // As in the original, a value propagated during evaluation is a string, and a
        // condition variable already loaded with a double cannot take a string: it keeps
        // the double (only matters for numeric mode values).
        if let Some(Value::Double(d)) = base {
            return Some(Value::Double(d));
        }
        match self.set.get(name) {
            Some(v) => Some(Value::Str(v.clone())),
            None => base,
        }
    }
}

impl ModeSet {
    /// Wraps entries (in file order).
    pub fn new(entries: Vec<ModeEntry>) -> Self {
        ModeSet { entries }
    }

    /// True if there are no mode declarations.
    pub fn is_empty(&self) -> bool {
        self.entries.is_empty()
    }

    /// Evaluates all entries once (§6.2) and returns the mode variable values to write
    /// and post, one per variable, sorted by variable name.
    pub fn evaluate(&self, vars: &dyn VarLookup) -> Vec<(String, String)> {
        let mut set: BTreeMap<String, String> = BTreeMap::new();
        for e in &self.entries {
            let result = {
                let overlay = Overlay {
                    base: vars,
                    set: &set,
                };
                e.result(&overlay).map(str::to_string)
            };
            if let Some(v) = result.filter(|v| !v.is_empty()) {
                let full = if e.prefix.is_empty() {
                    v
                } else {
                    format!("{}:{}", e.prefix, v)
                };
                set.insert(e.var.clone(), full);
            }
        }
        set.into_iter().collect()
    }

    /// Distinct mode variables in order of first declaration.
    pub fn mode_vars(&self) -> Vec<String> {
        let mut out: Vec<String> = Vec::new();
        for e in &self.entries {
            if !out.contains(&e.var) {
                out.push(e.var.clone());
            }
        }
        out
    }

    /// Variables read by any entry's conditions (no duplicates, first-seen order).
    pub fn condition_vars(&self) -> Vec<String> {
        let mut out: Vec<String> = Vec::new();
        for e in &self.entries {
            for v in e.condition_vars() {
                if !out.contains(&v) {
                    out.push(v);
                }
            }
        }
        out
    }

    /// The `IVPHELM_MODESET` string (§6.4), e.g.
    /// `MODE#---,ACTIVE#---,INACTIVE#ACTIVE,SURVEYING#ACTIVE,RETURNING`.
    pub fn modeset_string(&self) -> String {
        let mut parts: Vec<String> = Vec::new();
        let mut prev: Option<&str> = None;
        for e in &self.entries {
            if prev != Some(e.var.as_str()) {
                parts.push(e.var.clone());
                prev = Some(&e.var);
            }
            parts.push(format!("{},{}", e.parent(), e.value));
            if !e.else_value.is_empty() {
                parts.push(format!("{},{}", e.parent(), e.else_value));
            }
        }
        parts.join("#")
    }

    /// The `modes=` summary: `VAR@value` pairs joined by `#` (§6.4), from the output of
    /// [`ModeSet::evaluate`].
    pub fn summary_string(values: &[(String, String)]) -> String {
        values
            .iter()
            .map(|(k, v)| format!("{k}@{v}"))
            .collect::<Vec<_>>()
            .join("#")
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::collections::HashMap;

    fn entry(var: &str, val: &str, conds: &[&str], els: Option<&str>) -> ModeEntry {
        let mut e = ModeEntry::new(var, val).unwrap();
        for c in conds {
            e.add_condition(c).unwrap();
        }
        if let Some(x) = els {
            e.set_else(x).unwrap();
        }
        e
    }

    /// The hierarchy of the s3_charlie example, written out here (not read from fixtures).
    fn charlie() -> ModeSet {
        ModeSet::new(vec![
            entry("MODE", "ACTIVE", &["DEPLOY = true"], Some("INACTIVE")),
            entry(
                "MODE",
                "LOITERING",
                &[
                    "MODE = ACTIVE",
                    "(LOITER = true) and (RETURN != true)",
                    "STATION_KEEP != true",
                ],
                None,
            ),
            entry(
                "MODE",
                "RETURNING",
                &["MODE = ACTIVE", "RETURN = true", "STATION_KEEP != true"],
                Some("STATION-KEEPING"),
            ),
        ])
    }

    fn vars(p: &[(&str, &str)]) -> HashMap<String, Value> {
        p.iter()
            .map(|(k, v)| (k.to_string(), Value::Str(v.to_string())))
            .collect()
    }

    #[test]
    fn prefix_detection() {
        let m = charlie();
        assert_eq!(m.entries[0].prefix, "");
        assert_eq!(m.entries[1].prefix, "ACTIVE");
        assert_eq!(m.entries[1].mode_var_condition, Some(0));
        assert_eq!(
            m.condition_vars(),
            vec!["DEPLOY", "MODE", "LOITER", "RETURN", "STATION_KEEP"]
        );
        assert_eq!(m.mode_vars(), vec!["MODE"]);
    }

    #[test]
    fn evaluation_sequence() {
        let m = charlie();
        let base = [
            ("DEPLOY", "false"),
            ("RETURN", "false"),
            ("LOITER", "true"),
            ("STATION_KEEP", "false"),
        ];
        let mut v = vars(&base);
        let out = m.evaluate(&v);
        assert_eq!(out, vec![("MODE".to_string(), "INACTIVE".to_string())]);
        v.insert("MODE".into(), Value::Str(out[0].1.clone()));
        v.insert("DEPLOY".into(), Value::Str("true".into()));
        let out = m.evaluate(&v);
        // LOITERING set => sibling RETURNING sees MODE=ACTIVE:LOITERING, no ELSE.
        assert_eq!(out[0].1, "ACTIVE:LOITERING");
        assert_eq!(ModeSet::summary_string(&out), "MODE@ACTIVE:LOITERING");
        v.insert("RETURN".into(), Value::Str("true".into()));
        assert_eq!(m.evaluate(&v)[0].1, "ACTIVE:RETURNING");
        v.insert("STATION_KEEP".into(), Value::Str("true".into()));
        assert_eq!(m.evaluate(&v)[0].1, "ACTIVE:STATION-KEEPING");
        v.insert("DEPLOY".into(), Value::Str("false".into()));
        assert_eq!(m.evaluate(&v)[0].1, "INACTIVE");
    }

    #[test]
    fn unknown_vars_and_empty_else() {
        let m = charlie();
        // Nothing known: top entry fails, ELSE applies (no mode-var condition).
        assert_eq!(m.evaluate(&vars(&[]))[0].1, "INACTIVE");
        let single = ModeSet::new(vec![entry("M", "ON", &["X = 1"], None)]);
        assert!(single.evaluate(&vars(&[])).is_empty());
    }

    #[test]
    fn several_mode_vars_sorted() {
        let m = ModeSet::new(vec![
            entry("ZMODE", "Z", &["A = 1"], None),
            entry("AMODE", "A", &["A = 1"], None),
        ]);
        let mut v = HashMap::new();
        v.insert("A".to_string(), Value::Double(1.0));
        let out = m.evaluate(&v);
        assert_eq!(out[0].0, "AMODE");
        assert_eq!(out[1].0, "ZMODE");
        assert_eq!(m.modeset_string(), "ZMODE#---,Z#AMODE#---,A");
    }

    #[test]
    fn numeric_mode_value_is_not_propagated_over_a_double() {
        let m = ModeSet::new(vec![
            entry("LEVEL", "2", &["GO = yes"], None),
            entry("SEEN", "two", &["LEVEL = 2"], Some("other")),
        ]);
        let mut v = vars(&[("GO", "yes")]);
        // LEVEL unknown before: the propagated string "2" is seen.
        assert_eq!(
            m.evaluate(&v),
            vec![("LEVEL".into(), "2".into()), ("SEEN".into(), "two".into())]
        );
        // LEVEL was posted as a double 1 last iteration: SEEN still sees 1.
        v.insert("LEVEL".into(), Value::Double(1.0));
        assert_eq!(m.evaluate(&v)[1].1, "other");
    }

    #[test]
    fn modeset_string_like_bravo() {
        let m = ModeSet::new(vec![
            entry("MODE", "ACTIVE", &["DEPLOY = true"], Some("INACTIVE")),
            entry(
                "MODE",
                "SURVEYING",
                &["MODE = ACTIVE", "RETURN != true"],
                None,
            ),
            entry(
                "MODE",
                "RETURNING",
                &["MODE = ACTIVE", "RETURN = true"],
                None,
            ),
        ]);
        assert_eq!(
            m.modeset_string(),
            "MODE#---,ACTIVE#---,INACTIVE#ACTIVE,SURVEYING#ACTIVE,RETURNING"
        );
    }

    #[test]
    fn inline_form() {
        let e = ModeEntry::parse_inline("MODE = ACTIVE { DEPLOY = true } INACTIVE").unwrap();
        assert_eq!(
            e,
            entry("MODE", "ACTIVE", &["DEPLOY = true"], Some("INACTIVE"))
        );
        let e = ModeEntry::parse_inline("MODE = SUB {MODE = ACTIVE@#!#@X < 3}").unwrap();
        assert_eq!(e.prefix, "ACTIVE");
        assert_eq!(e.conditions.len(), 2);
        assert!(ModeEntry::parse_inline("MODE = A } B {").is_err());
        assert!(ModeEntry::parse_inline("MODE A").is_err());
    }

    #[test]
    fn declaration_errors() {
        assert!(matches!(
            ModeEntry::new("MY MODE", "X"),
            Err(ModeError::BadVariable(_))
        ));
        assert!(matches!(
            ModeEntry::new("M", " "),
            Err(ModeError::EmptyValue)
        ));
        let mut e = ModeEntry::new("M", "X").unwrap();
        assert!(matches!(
            e.add_condition("M == X"),
            Err(ModeError::Condition(_))
        ));
        assert!(matches!(e.set_else("A B"), Err(ModeError::BadElse(_))));
    }
}
