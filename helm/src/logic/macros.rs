//! Behaviour macro expansion in flag values: `$[NAME]` and `$(NAME)` (spec §5.7).
//!
//! [`expand_macros`] walks a string once, left to right, and replaces every `$[NAME]` /
//! `$(NAME)` whose name the [`MacroLookup`] knows; unknown macros are left as written (so
//! a behaviour's own macros can be expanded in a second pass, and text that merely looks
//! like a macro survives). Substituted text is not rescanned, so expansion always ends.
//!
//! [`BehaviorMacros`] provides the generic macros every behaviour supports (`OWNSHIP`,
//! `BHVNAME`, `BHVTYPE`, `PWT`, `CONTACT`, `UTC`, `OSX`, `OSY`, `OSH`, `OSV`,
//! `DUR_RUN_TIME`, `DUR_IDLE_TIME`, `NOW`, `HASH`/`HASH2..9`, `CTR`/`CTR1..5`) from values
//! the behaviour hands it, plus any behaviour-specific ones (`SPEED`, `NX`, ...) put in
//! [`BehaviorMacros::extra`]. Numbers render with at most 3 decimals, trailing zeros
//! removed ([`format_double`]). `HASH` is drawn from a seeded generator (the helm is
//! deterministic); `CTR*` yield 0 on first use and count up (a choice: the spec only says
//! "incremented each time"); `NOW` is seconds since this behaviour first used `NOW`.

use std::collections::{BTreeMap, HashMap};

/// Source of macro values. `&mut` because some macros are stateful (`CTR`, `HASH`, `NOW`).
pub trait MacroLookup {
    /// The expansion of macro `name`, or `None` to leave it unexpanded.
    fn macro_value(&mut self, name: &str) -> Option<String>;
}

impl MacroLookup for HashMap<String, String> {
    fn macro_value(&mut self, name: &str) -> Option<String> {
        self.get(name).cloned()
    }
}

impl MacroLookup for BTreeMap<String, String> {
    fn macro_value(&mut self, name: &str) -> Option<String> {
        self.get(name).cloned()
    }
}

/// Renders a double with at most 3 decimals and no trailing zeros (`1.5`, `2`, `0.333`).
pub fn format_double(x: f64) -> String {
    crate::geometry::fmt_num(x, 3)
}

/// Expands `$[NAME]` and `$(NAME)` macros in `text` (one left-to-right pass).
pub fn expand_macros(text: &str, lookup: &mut dyn MacroLookup) -> String {
    let mut out = String::with_capacity(text.len());
    let mut rest = text;
    while let Some(pos) = rest.find('$') {
        out.push_str(&rest[..pos]);
        let after = &rest[pos + 1..];
        let close = match after.chars().next() {
            Some('[') => Some(']'),
            Some('(') => Some(')'),
            _ => None,
        };
        if let Some(close) = close {
            // after[0] is an ASCII bracket, so slicing at 1 is a char boundary.
            let body = &after[1..];
            if let Some(end) = body.find(close) {
                let name = &body[..end];
                let plausible = !name.is_empty() && !name.contains(['$', '[', '(', ' ']);
                if plausible {
                    if let Some(v) = lookup.macro_value(name) {
                        out.push_str(&v);
                        rest = &body[end + 1..];
                        continue;
                    }
                }
            }
        }
        out.push('$');
        rest = after;
    }
    out.push_str(rest);
    out
}

/// The generic behaviour macros of §5.7, filled in by the behaviour before posting.
#[derive(Debug, Clone, Default)]
pub struct BehaviorMacros {
    /// `OWNSHIP`
    pub ownship: String,
    /// `BHVNAME`
    pub bhv_name: String,
    /// `BHVTYPE`
    pub bhv_type: String,
    /// `PWT`
    pub pwt: f64,
    /// `CONTACT` (also `contact` lower-cased, `Contact` verbatim... all give the name).
    pub contact: Option<String>,
    /// Current time (seconds) for `UTC` and `NOW`.
    pub utc: f64,
    /// Ownship x, y, heading, speed (`OSX`, `OSY`, `OSH`, `OSV`).
    pub os: Option<(f64, f64, f64, f64)>,
    /// `DUR_RUN_TIME` seconds.
    pub dur_run_time: f64,
    /// `DUR_IDLE_TIME` seconds.
    pub dur_idle_time: f64,
    /// Behaviour-specific macros (e.g. `SPEED`, `NX`), consulted before the generic ones.
    pub extra: BTreeMap<String, String>,
    now_start: Option<f64>,
    counters: [u64; 6],
    rng: u64,
}

impl BehaviorMacros {
    /// Generic macros for behaviour `bhv_name` of type `bhv_type`; `seed` seeds `HASH`.
    pub fn new(ownship: &str, bhv_name: &str, bhv_type: &str, seed: u64) -> Self {
        BehaviorMacros {
            ownship: ownship.to_string(),
            bhv_name: bhv_name.to_string(),
            bhv_type: bhv_type.to_string(),
            pwt: 100.0,
            rng: seed | 1,
            ..Default::default()
        }
    }

    fn next_rand(&mut self) -> u64 {
        // xorshift64: deterministic, good enough for labels.
        let mut x = self.rng;
        x ^= x << 13;
        x ^= x >> 7;
        x ^= x << 17;
        self.rng = x;
        x
    }

    fn hash(&mut self, len: usize) -> String {
        const ALPHA: &[u8] = b"abcdefghijklmnopqrstuvwxyzABCDEFGHIJKLMNOPQRSTUVWXYZ0123456789";
        (0..len)
            .map(|_| {
                let i = (self.next_rand() % ALPHA.len() as u64) as usize;
                ALPHA[i] as char
            })
            .collect()
    }
}

impl MacroLookup for BehaviorMacros {
    fn macro_value(&mut self, name: &str) -> Option<String> {
        if let Some(v) = self.extra.get(name) {
            return Some(v.clone());
        }
        let os = self.os;
        let v = match name {
            "OWNSHIP" => self.ownship.clone(),
            "BHVNAME" => self.bhv_name.clone(),
            "BHVTYPE" => self.bhv_type.clone(),
            "PWT" => format_double(self.pwt),
            "CONTACT" => self.contact.as_ref()?.to_uppercase(),
            "contact" => self.contact.as_ref()?.to_lowercase(),
            "Contact" => self.contact.clone()?,
            "UTC" => format_double(self.utc),
            "OSX" => format_double(os?.0),
            "OSY" => format_double(os?.1),
            "OSH" => format_double(os?.2),
            "OSV" => format_double(os?.3),
            // Durations render with 2 decimals (reference trace: `time=368.22`).
            "DUR_RUN_TIME" => format_double((self.dur_run_time * 100.0).round() / 100.0),
            "DUR_IDLE_TIME" => format_double((self.dur_idle_time * 100.0).round() / 100.0),
            "NOW" => {
                let start = *self.now_start.get_or_insert(self.utc);
                format_double(self.utc - start)
            }
            "HASH" => self.hash(6),
            _ => {
                if let Some(d) = name.strip_prefix("HASH") {
                    match d.parse::<usize>() {
                        Ok(n @ 2..=9) => self.hash(n),
                        _ => return None,
                    }
                } else if let Some(d) = name.strip_prefix("CTR") {
                    let idx = match d {
                        "" => 0,
                        "1" => 1,
                        "2" => 2,
                        "3" => 3,
                        "4" => 4,
                        "5" => 5,
                        _ => return None,
                    };
                    let v = self.counters[idx];
                    self.counters[idx] += 1;
                    v.to_string()
                } else {
                    return None;
                }
            }
        };
        Some(v)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    #[test]
    fn formats_doubles() {
        assert_eq!(format_double(1.5), "1.5");
        assert_eq!(format_double(2.0), "2");
        assert_eq!(format_double(1.0 / 3.0), "0.333");
        assert_eq!(format_double(-0.0001), "0");
        assert_eq!(format_double(-12.25), "-12.25");
    }

    #[test]
    fn expands_both_forms_and_keeps_unknown() {
        let mut m: HashMap<String, String> = HashMap::new();
        m.insert("A".into(), "1".into());
        m.insert("B".into(), "x".into());
        assert_eq!(expand_macros("$[A],$(B)", &mut m), "1,x");
        assert_eq!(expand_macros("$[C] and $[A", &mut m), "$[C] and $[A");
        assert_eq!(expand_macros("cost $5 $", &mut m), "cost $5 $");
        // no rescanning of substituted text
        m.insert("LOOP".into(), "$[LOOP]".into());
        assert_eq!(expand_macros("$[LOOP]", &mut m), "$[LOOP]");
    }

    #[test]
    fn generic_behavior_macros() {
        let mut m = BehaviorMacros::new("abe", "waypt_survey", "BHV_Waypoint", 7);
        m.extra.insert("SPEED".into(), "3".into());
        m.os = Some((10.0, -20.5, 90.0, 1.25));
        m.contact = Some("Gilda".into());
        m.utc = 1000.0;
        let s = expand_macros(
            "$[OWNSHIP]/$[BHVNAME]/$[BHVTYPE]/$[SPEED]/$[OSX],$[OSY]/$[CONTACT]/$[contact]",
            &mut m,
        );
        assert_eq!(s, "abe/waypt_survey/BHV_Waypoint/3/10,-20.5/GILDA/gilda");
        assert_eq!(expand_macros("$[CTR] $[CTR] $[CTR2]", &mut m), "0 1 0");
        assert_eq!(expand_macros("$[NOW]", &mut m), "0");
        m.utc = 1002.5;
        assert_eq!(expand_macros("$[NOW]", &mut m), "2.5");
        let h = expand_macros("$[HASH]", &mut m);
        assert_eq!(h.len(), 6);
        assert_eq!(expand_macros("$[HASH3]", &mut m).len(), 3);
        let mut m2 = BehaviorMacros::new("abe", "w", "t", 7);
        assert_eq!(
            expand_macros("$[HASH]", &mut m2),
            h,
            "seeded => deterministic"
        );
        let mut none = BehaviorMacros::default();
        assert_eq!(
            expand_macros("$[OSX] $[CONTACT]", &mut none),
            "$[OSX] $[CONTACT]"
        );
    }

    proptest! {
        #[test]
        fn expand_never_panics(s in "\\PC{0,40}") {
            let mut m = BehaviorMacros::new("a", "b", "c", 1);
            let _ = expand_macros(&s, &mut m);
        }
    }
}
