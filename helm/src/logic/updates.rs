//! Parsing of dynamic `updates` strings: `param=value # param=value ...` (spec §7.1,
//! quirk §14.6).
//!
//! The string is split on every `#` (a plain split: not quote-aware, exactly as the
//! original), each part at its first `=`, both sides trimmed. Parameter names are **not**
//! lower-cased (§14.6). Blank parts (e.g. a trailing `#`) are skipped. A `name=<n>` part
//! selects the behaviour the update is for ([`ParsedUpdate::name`]) and is never applied
//! as a parameter. Applying the pairs, counting good/bad updates and posting results is
//! the engine's job; this module supplies the parsing and the two small predicates the
//! engine needs (duplicate bypass, name filter).

/// One `param=value` part of an update string.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct UpdatePair {
    /// Parameter name as written (not lower-cased).
    pub param: String,
    /// Value (trimmed; may be empty).
    pub value: String,
}

/// An update string split into its optional target name and its pairs.
#[derive(Debug, Clone, PartialEq, Eq, Default)]
pub struct ParsedUpdate {
    /// Value of the `name=` part, if any (the last one wins).
    pub name: Option<String>,
    /// All other pairs in order.
    pub pairs: Vec<UpdatePair>,
}

/// Splits an update string into `param=value` pairs (including any `name` pair).
pub fn parse_updates(s: &str) -> Vec<UpdatePair> {
    s.split('#')
        .map(str::trim)
        .filter(|p| !p.is_empty())
        .map(|p| match p.find('=') {
            Some(i) => UpdatePair {
                param: p[..i].trim().to_string(),
                value: p[i + 1..].trim().to_string(),
            },
            None => UpdatePair {
                param: p.to_string(),
                value: String::new(),
            },
        })
        .collect()
}

/// Splits an update string and separates the `name=` part (§7.1).
pub fn parse_update_string(s: &str) -> ParsedUpdate {
    let mut out = ParsedUpdate::default();
    for p in parse_updates(s) {
        if p.param == "name" {
            out.name = Some(p.value);
        } else {
            out.pairs.push(p);
        }
    }
    out
}

/// True if the string must be applied even when equal to the last applied one: it
/// contains (case-insensitive) `toggle`, `engage` or `mod` (§7.1).
pub fn bypasses_duplicate_check(s: &str) -> bool {
    let l = s.to_ascii_lowercase();
    l.contains("toggle") || l.contains("engage") || l.contains("mod")
}

/// The name filter of §7.1: with no `name=` part every behaviour accepts the update; a
/// spawned behaviour (with `spawn_prefix`) accepts `name=n` iff `prefix + n` is its name,
/// a normal one iff `n` is its name.
pub fn name_accepts(update_name: Option<&str>, bhv_name: &str, spawn_prefix: Option<&str>) -> bool {
    match (update_name, spawn_prefix) {
        (None, _) => true,
        (Some(n), Some(prefix)) => format!("{prefix}{n}") == bhv_name,
        (Some(n), None) => n == bhv_name,
    }
}

/// True if a string on a template's updates variable is a spawn request: it contains
/// the substring `name` anywhere (quirk §14.7).
pub fn is_spawn_request(s: &str) -> bool {
    s.contains("name")
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    fn pair(p: &str, v: &str) -> UpdatePair {
        UpdatePair {
            param: p.into(),
            value: v.into(),
        }
    }

    #[test]
    fn splits_pairs() {
        assert_eq!(
            parse_updates("speed=1.5 # points=0,0:50,50"),
            vec![pair("speed", "1.5"), pair("points", "0,0:50,50")]
        );
        assert_eq!(
            parse_updates(" Speed = 2 # # x=a=b # bare "),
            vec![pair("Speed", "2"), pair("x", "a=b"), pair("bare", "")]
        );
        // '#' inside quotes still splits (plain split)
        assert_eq!(
            parse_updates("label=\"a#b\""),
            vec![pair("label", "\"a"), pair("b\"", "")]
        );
    }

    #[test]
    fn name_part() {
        let u = parse_update_string("name=gilda # contact=gilda");
        assert_eq!(u.name.as_deref(), Some("gilda"));
        assert_eq!(u.pairs, vec![pair("contact", "gilda")]);
        assert!(name_accepts(None, "x", None));
        assert!(name_accepts(Some("gilda"), "avdcol_gilda", Some("avdcol_")));
        assert!(!name_accepts(Some("gilda"), "gilda", Some("avdcol_")));
        assert!(name_accepts(Some("loiter"), "loiter", None));
        assert!(!name_accepts(Some("loit"), "loiter", None));
        assert!(is_spawn_request("name=abc"));
        assert!(is_spawn_request("rename=1"));
        assert!(!is_spawn_request("speed=1"));
    }

    #[test]
    fn duplicate_bypass() {
        assert!(bypasses_duplicate_check("action=TOGGLE"));
        assert!(bypasses_duplicate_check("mode=x"));
        assert!(!bypasses_duplicate_check("speed=1"));
    }

    proptest! {
        #[test]
        fn never_panics(s in "\\PC{0,40}") {
            let _ = parse_update_string(&s);
        }
    }
}
