//! Flag specifications: the `VAR = VALUE` postings of `runflag`, `endflag`, `cnflag`, ...
//! (spec §5.5; MOOS-IvP `VarDataPair` / `setVarDataPairOnString`).
//!
//! Syntax: `[<posttag> ][#<dest> ]VAR = VALUE[ [if] <logic condition>]`.
//! * a post tag starts with `@`, `<` or `>` and runs to the first blank (`@cpa`, `@<20`,
//!   `>39`, ...; contact flags only);
//! * a destination tag is `#all`, `#group`, `#all+`, `#group+` (default: local);
//! * `[if]` (literal, last occurrence) introduces a condition evaluated at post time;
//! * VALUE is typed `auto`: numeric → double, `"quoted"` → string without quotes, else
//!   string. Macros in the value (§5.7) are expanded when the flag is posted
//!   ([`FlagSpec::render`]); a value that is exactly one `$[MACRO]` expanding to a number
//!   posts as a double.
//!
//! `clearall` as a flag value empties the flag list ([`add_flag_spec`]).

use super::condition::{Condition, ConditionError};
use super::macros::{expand_macros, MacroLookup};
use super::{is_number, is_quoted, strip_quotes, Value, VarLookup};

/// A post tag of a contact flag (§5.5).
#[derive(Debug, Clone, PartialEq)]
pub enum PostTag {
    /// `@<R`: post once when the range drops below R.
    CrossBelow(f64),
    /// `@>R`: post once when the range rises above R.
    CrossAbove(f64),
    /// `<R`: post every iteration while range ≤ R.
    Within(f64),
    /// `>R`: post every iteration while range ≥ R.
    Beyond(f64),
    /// A named event such as `@cpa` or `@os_passed_cn` (stored lower-case, without `@`).
    Event(String),
}

/// Where a flag is posted (§5.5).
#[derive(Debug, Clone, PartialEq, Eq, Default)]
pub enum FlagDest {
    /// Locally (default).
    #[default]
    Local,
    /// `#all`: off-board to all vehicles.
    All,
    /// `#group`: off-board to the group.
    Group,
    /// `#all+`: off-board to all and locally.
    AllPlus,
    /// `#group+`: off-board to the group and locally.
    GroupPlus,
}

/// The value of a flag: its text as written and its `auto` type.
#[derive(Debug, Clone, PartialEq)]
pub struct FlagValue {
    /// The value text as written (trimmed, quotes kept).
    pub raw: String,
    /// Typed value: double if numeric, else the string without surrounding quotes.
    pub typed: Value,
}

/// One parsed flag specification.
#[derive(Debug, Clone, PartialEq)]
pub struct FlagSpec {
    /// Optional contact post tag.
    pub post_tag: Option<PostTag>,
    /// Destination.
    pub dest: FlagDest,
    /// Variable to post.
    pub var: String,
    /// Value to post.
    pub value: FlagValue,
    /// Optional `[if]` condition, evaluated at post time.
    pub condition: Option<Condition>,
}

/// Why a flag specification was rejected.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum FlagError {
    /// Nothing but tags, or an empty variable or value.
    #[error("expected `VAR = VALUE` in flag `{text}`")]
    ExpectedPair {
        /// The flag text.
        text: String,
    },
    /// A post tag that is not understood.
    #[error("unknown post tag `{tag}`")]
    BadPostTag {
        /// The tag.
        tag: String,
    },
    /// A destination tag that is not understood.
    #[error("unknown destination tag `#{tag}` (expected all, group, all+, group+)")]
    BadDest {
        /// The tag.
        tag: String,
    },
    /// The `[if]` condition does not parse.
    #[error("bad flag condition: {0}")]
    Condition(#[from] ConditionError),
}

/// Splits off the first blank-separated word.
fn bite_word(s: &str) -> (&str, &str) {
    match s.find([' ', '\t']) {
        Some(i) => (&s[..i], s[i..].trim_start()),
        None => (s, ""),
    }
}

fn parse_post_tag(tag: &str) -> Result<PostTag, FlagError> {
    let bad = || FlagError::BadPostTag {
        tag: tag.to_string(),
    };
    let num = |t: &str| -> Result<f64, FlagError> {
        if is_number(t) {
            t.trim().parse().map_err(|_| bad())
        } else {
            Err(bad())
        }
    };
    if let Some(r) = tag.strip_prefix("@<") {
        return Ok(PostTag::CrossBelow(num(r)?));
    }
    if let Some(r) = tag.strip_prefix("@>") {
        return Ok(PostTag::CrossAbove(num(r)?));
    }
    if let Some(r) = tag.strip_prefix('<') {
        return Ok(PostTag::Within(num(r)?));
    }
    if let Some(r) = tag.strip_prefix('>') {
        return Ok(PostTag::Beyond(num(r)?));
    }
    match tag.strip_prefix('@') {
        Some(name) if !name.is_empty() => Ok(PostTag::Event(name.to_string())),
        _ => Err(bad()),
    }
}

impl FlagSpec {
    /// Parses a flag specification (§5.5).
    pub fn parse(text: &str) -> Result<FlagSpec, FlagError> {
        let mut s = text.trim();
        let pair_err = || FlagError::ExpectedPair {
            text: text.trim().to_string(),
        };
        if s.is_empty() {
            return Err(pair_err());
        }
        let mut post_tag = None;
        if s.starts_with(['@', '<', '>']) {
            let (tag, rest) = bite_word(s);
            post_tag = Some(parse_post_tag(&tag.to_ascii_lowercase())?);
            s = rest;
        }
        let mut dest = FlagDest::Local;
        if let Some(rest) = s.strip_prefix('#') {
            let (tag, rest) = bite_word(rest);
            dest = match tag.to_ascii_lowercase().as_str() {
                "all" => FlagDest::All,
                "group" => FlagDest::Group,
                "all+" => FlagDest::AllPlus,
                "group+" => FlagDest::GroupPlus,
                other => {
                    return Err(FlagError::BadDest {
                        tag: other.to_string(),
                    })
                }
            };
            s = rest;
        }
        let mut condition = None;
        let owned;
        if let Some(i) = s.rfind("[if]") {
            let cond_text = s[i + 4..].trim();
            if !cond_text.is_empty() {
                condition = Some(Condition::parse(cond_text)?);
            }
            // Any earlier "[if]" stays in the value text, as in the original.
            owned = s[..i].to_string();
            s = &owned;
        }
        let (var, val) = match s.find('=') {
            Some(i) => (s[..i].trim(), s[i + 1..].trim()),
            None => (s.trim(), ""),
        };
        if var.is_empty() || val.is_empty() {
            return Err(pair_err());
        }
        Ok(FlagSpec {
            post_tag,
            dest,
            var: var.to_string(),
            value: FlagValue {
                raw: val.to_string(),
                typed: Value::auto(val),
            },
            condition,
        })
    }

    /// True if the flag should be posted now: no condition, or the condition holds.
    pub fn condition_holds(&self, vars: &dyn VarLookup) -> bool {
        self.condition.as_ref().is_none_or(|c| c.eval(vars))
    }

    /// The value to post, with macros expanded (§5.5, §5.7). A string value that is
    /// exactly one `$[MACRO]` (or `$(MACRO)`) whose expansion is numeric becomes a double.
    pub fn render(&self, macros: &mut dyn MacroLookup) -> Value {
        match &self.value.typed {
            Value::Double(d) => Value::Double(*d),
            Value::Str(s) => {
                let expanded = expand_macros(s, macros);
                let single = is_single_macro(s);
                if single && is_number(&expanded) {
                    if let Ok(d) = expanded.trim().parse::<f64>() {
                        return Value::Double(d);
                    }
                }
                Value::Str(expanded)
            }
        }
    }

    /// Variables the `[if]` condition reads.
    pub fn condition_vars(&self) -> Vec<String> {
        self.condition
            .as_ref()
            .map(|c| c.vars())
            .unwrap_or_default()
    }
}

fn is_single_macro(s: &str) -> bool {
    let s = if is_quoted(s) {
        strip_quotes(s)
    } else {
        s.trim()
    };
    let inner = if let Some(r) = s.strip_prefix("$[") {
        r.strip_suffix(']')
    } else if let Some(r) = s.strip_prefix("$(") {
        r.strip_suffix(')')
    } else {
        None
    };
    inner.is_some_and(|m| !m.is_empty() && !m.contains(['[', ']', '(', ')', '$']))
}

/// Adds a flag to a flag list, honouring `clearall` (which empties the list).
pub fn add_flag_spec(list: &mut Vec<FlagSpec>, text: &str) -> Result<(), FlagError> {
    if text.trim() == "clearall" {
        list.clear();
        return Ok(());
    }
    list.push(FlagSpec::parse(text)?);
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;
    use std::collections::HashMap;

    #[test]
    fn plain_and_typed() {
        let f = FlagSpec::parse("STATION_KEEP = true").unwrap();
        assert_eq!(f.var, "STATION_KEEP");
        assert_eq!(f.value.typed, Value::Str("true".into()));
        assert_eq!(f.dest, FlagDest::Local);
        let f = FlagSpec::parse("SPD=1.5").unwrap();
        assert_eq!(f.value.typed, Value::Double(1.5));
        let f = FlagSpec::parse("MSG = \"4\"").unwrap();
        assert_eq!(f.value.typed, Value::Str("4".into()));
        assert_eq!(f.value.raw, "\"4\"");
        // value keeps everything after the first '='
        let f = FlagSpec::parse("RETURN_UPDATES=point=$[OSX],$[OSY]").unwrap();
        assert_eq!(f.var, "RETURN_UPDATES");
        assert_eq!(f.value.raw, "point=$[OSX],$[OSY]");
    }

    #[test]
    fn tags_and_condition() {
        let f = FlagSpec::parse("@<20 #group+ ROC=$[ROC] [if] MODE == ACTIVE").unwrap();
        assert_eq!(f.post_tag, Some(PostTag::CrossBelow(20.0)));
        assert_eq!(f.dest, FlagDest::GroupPlus);
        assert_eq!(f.var, "ROC");
        assert_eq!(f.condition_vars(), vec!["MODE"]);
        let f = FlagSpec::parse("@cpa HIT = 1").unwrap();
        assert_eq!(f.post_tag, Some(PostTag::Event("cpa".into())));
        let f = FlagSpec::parse(">39 FAR = yes").unwrap();
        assert_eq!(f.post_tag, Some(PostTag::Beyond(39.0)));
        assert!(matches!(
            FlagSpec::parse("#nowhere X=1"),
            Err(FlagError::BadDest { .. })
        ));
        assert!(matches!(
            FlagSpec::parse("@<abc X=1"),
            Err(FlagError::BadPostTag { .. })
        ));
        assert!(matches!(
            FlagSpec::parse("X ="),
            Err(FlagError::ExpectedPair { .. })
        ));
        assert!(matches!(
            FlagSpec::parse("@cpa"),
            Err(FlagError::ExpectedPair { .. })
        ));
    }

    #[test]
    fn condition_gates_posting() {
        let f = FlagSpec::parse("X = 1 [if] (A = on)").unwrap();
        let mut vars = HashMap::new();
        assert!(!f.condition_holds(&vars));
        vars.insert("A".to_string(), Value::Str("on".into()));
        assert!(f.condition_holds(&vars));
        assert!(FlagSpec::parse("X = 1").unwrap().condition_holds(&vars));
    }

    #[test]
    fn render_expands_and_types() {
        let mut m: HashMap<String, String> = HashMap::new();
        m.insert("SPEED".into(), "1.5".into());
        m.insert("OWNSHIP".into(), "abe".into());
        let f = FlagSpec::parse("CRUISE = $[SPEED]").unwrap();
        assert_eq!(f.render(&mut m), Value::Double(1.5));
        let f = FlagSpec::parse("INFO = spd=$[SPEED],os=$[OWNSHIP]").unwrap();
        assert_eq!(f.render(&mut m), Value::Str("spd=1.5,os=abe".into()));
        let f = FlagSpec::parse("WHO = $[OWNSHIP]").unwrap();
        assert_eq!(f.render(&mut m), Value::Str("abe".into()));
    }

    #[test]
    fn clearall() {
        let mut v = Vec::new();
        add_flag_spec(&mut v, "A=1").unwrap();
        add_flag_spec(&mut v, "B=2").unwrap();
        add_flag_spec(&mut v, "clearall").unwrap();
        assert!(v.is_empty());
    }

    proptest! {
        #[test]
        fn parse_never_panics(s in "\\PC{0,50}") {
            let _ = FlagSpec::parse(&s);
        }
    }
}
