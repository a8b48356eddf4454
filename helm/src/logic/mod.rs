//! The helm's logic layer: conditions, the InfoBuffer, flags, modes, updates and
//! behaviour macros (spec §4.4, §5.5–§5.7, §6, §7.1).
//!
//! Everything here is pure: values come in through the [`VarLookup`] trait or as
//! explicit arguments (time is an `f64` seconds input, never read from a clock), so the
//! helm engine can drive it deterministically from its own InfoBuffer.

pub mod condition;
pub mod flags;
pub mod info_buffer;
pub mod macros;
pub mod modes;
pub mod updates;

pub use condition::{Condition, ConditionError, Operand, RelOp};
pub use flags::{FlagDest, FlagError, FlagSpec, FlagValue, PostTag};
pub use info_buffer::InfoBuffer;
pub use macros::{expand_macros, format_double, MacroLookup};
pub use modes::{ModeEntry, ModeError, ModeSet};
pub use updates::{parse_updates, UpdatePair};

use std::collections::{BTreeMap, HashMap};
use std::fmt;

/// A MOOS variable value as the helm sees it: a double or a string.
#[derive(Debug, Clone, PartialEq)]
pub enum Value {
    /// A numeric posting.
    Double(f64),
    /// A string posting.
    Str(String),
}

impl Value {
    /// Types a raw text value the way MOOS-IvP's `auto` typing does (§5.2, §5.5):
    /// numeric text becomes a double, `"quoted"` text a string without its quotes,
    /// anything else the string verbatim.
    pub fn auto(raw: &str) -> Value {
        let t = raw.trim();
        if is_number(t) {
            if let Ok(d) = t.parse::<f64>() {
                return Value::Double(d);
            }
        }
        Value::Str(strip_quotes(t).to_string())
    }
}

impl fmt::Display for Value {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Value::Double(d) => write!(f, "{d}"),
            Value::Str(s) => f.write_str(s),
        }
    }
}

/// Where conditions get their variables' current values from.
///
/// The InfoBuffer implements it (a variable that has ever been a string reports its
/// string value, §5.6); plain maps implement it for tests and tools.
pub trait VarLookup {
    /// The current value of `name`, or `None` if it was never posted.
    fn lookup(&self, name: &str) -> Option<Value>;
}

impl VarLookup for HashMap<String, Value> {
    fn lookup(&self, name: &str) -> Option<Value> {
        self.get(name).cloned()
    }
}

impl VarLookup for BTreeMap<String, Value> {
    fn lookup(&self, name: &str) -> Option<Value> {
        self.get(name).cloned()
    }
}

impl<T: VarLookup + ?Sized> VarLookup for &T {
    fn lookup(&self, name: &str) -> Option<Value> {
        (**self).lookup(name)
    }
}

/// MOOS-style numeric test (`isNumber`): optional sign, digits with at most one
/// decimal point (at least one digit), optional exponent. Surrounding blanks allowed.
pub fn is_number(s: &str) -> bool {
    let b = s.trim().as_bytes();
    let mut i = 0;
    if i < b.len() && (b[i] == b'+' || b[i] == b'-') {
        i += 1;
    }
    let mut digits = 0;
    let mut dots = 0;
    while i < b.len() && (b[i].is_ascii_digit() || b[i] == b'.') {
        if b[i] == b'.' {
            dots += 1;
        } else {
            digits += 1;
        }
        i += 1;
    }
    if digits == 0 || dots > 1 {
        return false;
    }
    if i < b.len() && (b[i] == b'e' || b[i] == b'E') {
        i += 1;
        if i < b.len() && (b[i] == b'+' || b[i] == b'-') {
            i += 1;
        }
        let start = i;
        while i < b.len() && b[i].is_ascii_digit() {
            i += 1;
        }
        if i == start {
            return false;
        }
    }
    i == b.len()
}

/// True if `s` (trimmed) starts and ends with a double quote and has length ≥ 2.
pub fn is_quoted(s: &str) -> bool {
    let t = s.trim();
    t.len() >= 2 && t.starts_with('"') && t.ends_with('"')
}

/// Removes one pair of surrounding double quotes (after trimming), if present.
pub fn strip_quotes(s: &str) -> &str {
    let t = s.trim();
    if is_quoted(t) {
        &t[1..t.len() - 1]
    } else {
        t
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn numbers() {
        for s in ["1", "-1", "+2.5", " 3 ", ".5", "5.", "1e3", "-2.5E-2"] {
            assert!(is_number(s), "{s}");
        }
        for s in [
            "", "-", ".", "1.2.3", "abc", "1e", "nan", "inf", "1 2", "0x10",
        ] {
            assert!(!is_number(s), "{s}");
        }
    }

    #[test]
    fn auto_typing() {
        assert_eq!(Value::auto(" 4.5 "), Value::Double(4.5));
        assert_eq!(Value::auto("\"4.5\""), Value::Str("4.5".into()));
        assert_eq!(Value::auto("true"), Value::Str("true".into()));
    }
}
