//! Output side of the helm: the post list an iteration produces, the per-key dedup
//! filter of behaviour posts, and the formats of the helm's own report variables
//! (`IVPHELM_LIFE_EVENT`, `IVPHELM_SUMMARY`, behaviour lists; spec §4.8, §4.10, §7.4).

use crate::logic::Value;
use rustc_hash::FxHashMap;

/// One variable the helm publishes.
#[derive(Debug, Clone, PartialEq)]
pub struct Post {
    /// Variable name.
    pub var: String,
    /// Value.
    pub value: Value,
    /// MOOS source auxiliary (`<iter>:<bhvname>`, `HELM_VAR_INIT`, `HELM_MODE`, or empty).
    pub src_aux: String,
}

impl Post {
    /// A post with no src-aux.
    pub fn new(var: &str, value: impl Into<Value>) -> Post {
        Post {
            var: var.to_string(),
            value: value.into(),
            src_aux: String::new(),
        }
    }
}

/// The dedup filter of behaviour posts: last value posted under each key, separately
/// for strings and doubles (§4.8).
///
/// The maps use the fixed `rustc-hash` hash (every behaviour post is looked up at
/// every iteration; SipHash's cost per key was most of the lookup) — nothing iterates
/// them, so their order does not matter.
#[derive(Debug, Clone, Default)]
pub struct Dedup {
    strings: FxHashMap<String, String>,
    doubles: FxHashMap<String, f64>,
}

impl Dedup {
    /// True if `value` must be posted under `key` (and records it).
    pub fn admit(&mut self, key: &str, value: &Value) -> bool {
        // A known key's value is replaced in place: the key is copied only when new.
        match value {
            Value::Str(s) => match self.strings.get_mut(key) {
                Some(old) if old == s => return false,
                Some(old) => old.clone_from(s),
                None => {
                    self.strings.insert(key.to_string(), s.clone());
                }
            },
            Value::Double(d) => match self.doubles.get_mut(key) {
                Some(old) if old == d => return false,
                Some(old) => *old = *d,
                None => {
                    self.doubles.insert(key.to_string(), *d);
                }
            },
        }
        true
    }

    /// Forgets everything (`HELM_MAP_CLEAR`).
    pub fn clear(&mut self) {
        self.strings.clear();
        self.doubles.clear();
    }
}

/// Kind of life event (§7.4).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum LifeKind {
    /// Instantiated at startup or spawned.
    Spawn,
    /// Removed after completing.
    Death,
    /// A spawn that failed.
    Abort,
}

/// One `IVPHELM_LIFE_EVENT`.
#[derive(Debug, Clone, PartialEq)]
pub struct LifeEvent {
    /// Helm-relative time.
    pub time: f64,
    /// Behaviour name.
    pub bname: String,
    /// Behaviour type.
    pub btype: String,
    /// Kind.
    pub kind: LifeKind,
    /// Spawn seed (`helm_startup` or the update string).
    pub seed: String,
    /// Post-mortem text (deaths).
    pub post_mortem: String,
}

impl LifeEvent {
    /// The posted text, with the leading `iter=0` of quirk §14.11.
    pub fn to_post(&self, iter: u64) -> String {
        let mut s = String::from("iter=0");
        if self.time != 0.0 {
            s.push_str(&format!(",time={:.2}", self.time));
        }
        let ev = match self.kind {
            LifeKind::Spawn => "spawn",
            LifeKind::Death => "death",
            LifeKind::Abort => "abort",
        };
        s.push_str(&format!(
            ", bname={}, btype={}, event={ev}",
            self.bname, self.btype
        ));
        if !self.seed.is_empty() {
            s.push_str(&format!(", seed={}", self.seed));
        }
        if !self.post_mortem.is_empty() {
            s.push_str(&format!(", post_mortem={}", self.post_mortem));
        }
        s.push_str(&format!(",iter={iter}"));
        s
    }
}

/// Renders a value the way pLogger would print it in a trace (doubles with 5 decimals).
pub fn value_text(v: &Value) -> String {
    match v {
        Value::Double(d) => format!("{d:.5}"),
        Value::Str(s) => s.clone(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn dedup_per_key_and_type() {
        let mut d = Dedup::default();
        assert!(d.admit("k", &Value::Str("a".into())));
        assert!(!d.admit("k", &Value::Str("a".into())));
        assert!(d.admit("k", &Value::Double(1.0)));
        assert!(!d.admit("k", &Value::Double(1.0)));
        assert!(d.admit("k", &Value::Str("b".into())));
        d.clear();
        assert!(d.admit("k", &Value::Str("b".into())));
    }

    #[test]
    fn life_event_format() {
        let e = LifeEvent {
            time: 76.049,
            bname: "w".into(),
            btype: "BHV_Waypoint".into(),
            kind: LifeKind::Spawn,
            seed: "helm_startup".into(),
            post_mortem: String::new(),
        };
        assert_eq!(
            e.to_post(1),
            "iter=0,time=76.05, bname=w, btype=BHV_Waypoint, event=spawn, seed=helm_startup,iter=1"
        );
    }
}
