//! The helm's InfoBuffer: the latest value of every variable the helm has heard of, plus
//! the per-iteration delta vectors (spec §4.4).
//!
//! For every variable it keeps the last string value and/or the last double value (a
//! variable posted with both types keeps both), the buffer time of the last update, the
//! message's own time, and every value set since the last [`InfoBuffer::clear_delta_vectors`]
//! in arrival order. `updates` strings and spawn requests are read from the delta vectors,
//! so each posting is seen in exactly one deciding iteration (§4.4, §7.1).
//!
//! Variables are kept in a hash map with a fixed hash (`rustc-hash`), since the helm looks
//! them up by name dozens of times per iteration; nothing depends on the map's order
//! ([`InfoBuffer::var_names`] sorts).
//!
//! Time is an input: the owner sets the buffer's current time (`f64` seconds, the MOOS
//! time scale) with [`InfoBuffer::set_time`]; nothing here reads a clock.

use super::{is_number, Value, VarLookup};
use rustc_hash::FxHashMap;

type VarMap = FxHashMap<String, Entry>;

#[derive(Debug, Clone, Default, PartialEq)]
struct Entry {
    string: Option<String>,
    double: Option<f64>,
    updated: f64,
    msg_time: f64,
    string_deltas: Vec<String>,
    double_deltas: Vec<f64>,
}

/// Latest values of the variables the helm knows, with delta vectors (§4.4).
#[derive(Debug, Clone, Default, PartialEq)]
pub struct InfoBuffer {
    now: f64,
    start: f64,
    vars: VarMap,
}

impl InfoBuffer {
    /// An empty buffer whose current time and start time are `now` (seconds).
    pub fn new(now: f64) -> Self {
        InfoBuffer {
            now,
            start: now,
            vars: VarMap::default(),
        }
    }

    /// Sets the buffer's current time (seconds).
    pub fn set_time(&mut self, now: f64) {
        self.now = now;
    }

    /// The buffer's current time.
    pub fn time(&self) -> f64 {
        self.now
    }

    /// The time the buffer was created.
    pub fn start_time(&self) -> f64 {
        self.start
    }

    /// Stores a string value (message time `msg_time`) and appends it to the delta vector.
    pub fn set_str(&mut self, var: &str, value: &str, msg_time: f64) {
        let now = self.now;
        self.with_entry(var, |e| {
            match &mut e.string {
                // Reuse the old value's storage.
                Some(s) => {
                    s.clear();
                    s.push_str(value);
                }
                None => e.string = Some(value.to_string()),
            }
            e.updated = now;
            e.msg_time = msg_time;
            e.string_deltas.push(value.to_string());
        });
    }

    /// Stores a double value and appends it to the delta vector.
    pub fn set_double(&mut self, var: &str, value: f64, msg_time: f64) {
        let now = self.now;
        self.with_entry(var, |e| {
            e.double = Some(value);
            e.updated = now;
            e.msg_time = msg_time;
            e.double_deltas.push(value);
        });
    }

    /// Applies `f` to the entry of `var`, created empty if new. One lookup for a known
    /// variable, and the name is copied only for a new one (`HashMap::entry` would
    /// copy it at every call).
    fn with_entry(&mut self, var: &str, f: impl FnOnce(&mut Entry)) {
        if let Some(e) = self.vars.get_mut(var) {
            f(e);
            return;
        }
        let mut e = Entry::default();
        f(&mut e);
        self.vars.insert(var.to_string(), e);
    }

    /// Stores a [`Value`] of either type.
    pub fn set_value(&mut self, var: &str, value: &Value, msg_time: f64) {
        match value {
            Value::Double(d) => self.set_double(var, *d, msg_time),
            Value::Str(s) => self.set_str(var, s, msg_time),
        }
    }

    /// True if `var` was ever set.
    pub fn is_known(&self, var: &str) -> bool {
        self.vars.contains_key(var)
    }

    /// Seconds since `var` was last updated, or −1 if unknown (`tQuery`).
    pub fn t_query(&self, var: &str) -> f64 {
        match self.vars.get(var) {
            Some(e) => self.now - e.updated,
            None => -1.0,
        }
    }

    /// Buffer time of the last update of `var` (`tQuery` with `elapsed = false`).
    pub fn update_time(&self, var: &str) -> Option<f64> {
        self.vars.get(var).map(|e| e.updated)
    }

    /// The message time of the last posting to `var`.
    pub fn msg_time(&self, var: &str) -> Option<f64> {
        self.vars.get(var).map(|e| e.msg_time)
    }

    /// The last double value of `var` (`dQuery`). If `var` is unknown and ends in
    /// `_DELTA`, and the base variable `FOO` holds a double or numeric string, returns
    /// `now − FOO` (FOO read as a time stamp).
    pub fn d_query(&self, var: &str) -> Option<f64> {
        if let Some(e) = self.vars.get(var) {
            return e.double;
        }
        let base = var.strip_suffix("_DELTA")?;
        let e = self.vars.get(base)?;
        let stamp = match (e.double, &e.string) {
            (Some(d), _) => d,
            (None, Some(s)) if is_number(s) => s.trim().parse::<f64>().ok()?,
            _ => return None,
        };
        Some(self.now - stamp)
    }

    /// The last string value of `var` (`sQuery`).
    pub fn s_query(&self, var: &str) -> Option<&str> {
        self.vars.get(var).and_then(|e| e.string.as_deref())
    }

    /// A double, falling back to a numeric string value (behaviours'
    /// `getBufferDoubleVal`).
    pub fn double_val(&self, var: &str) -> Option<f64> {
        if let Some(d) = self.d_query(var) {
            return Some(d);
        }
        let s = self.s_query(var)?;
        if is_number(s) {
            s.trim().parse().ok()
        } else {
            None
        }
    }

    /// A string, falling back to a double rendered with 6 decimals (behaviours'
    /// `getBufferStringVal`).
    pub fn string_val(&self, var: &str) -> Option<String> {
        if let Some(s) = self.s_query(var) {
            return Some(s.to_string());
        }
        self.vars
            .get(var)
            .and_then(|e| e.double)
            .map(|d| format!("{d:.6}"))
    }

    /// String values posted to `var` since the last clear, in arrival order.
    pub fn s_deltas(&self, var: &str) -> &[String] {
        self.vars
            .get(var)
            .map(|e| e.string_deltas.as_slice())
            .unwrap_or(&[])
    }

    /// Double values posted to `var` since the last clear, in arrival order.
    pub fn d_deltas(&self, var: &str) -> &[f64] {
        self.vars
            .get(var)
            .map(|e| e.double_deltas.as_slice())
            .unwrap_or(&[])
    }

    /// Forgets all delta vectors (end of a deciding iteration, §4.4).
    pub fn clear_delta_vectors(&mut self) {
        for e in self.vars.values_mut() {
            e.string_deltas.clear();
            e.double_deltas.clear();
        }
    }

    /// Names of all known variables, sorted.
    pub fn var_names(&self) -> impl Iterator<Item = &str> {
        let mut names: Vec<&str> = self.vars.keys().map(String::as_str).collect();
        names.sort_unstable();
        names.into_iter()
    }
}

impl VarLookup for InfoBuffer {
    /// String values take precedence over doubles (§5.6).
    fn lookup(&self, name: &str) -> Option<Value> {
        let e = self.vars.get(name)?;
        if let Some(s) = &e.string {
            return Some(Value::Str(s.clone()));
        }
        e.double.map(Value::Double)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn var_names_are_sorted() {
        let mut b = InfoBuffer::new(0.0);
        for v in ["NAV_Y", "A", "ZED", "NAV_X", "a"] {
            b.set_double(v, 1.0, 0.0);
        }
        let names: Vec<&str> = b.var_names().collect();
        assert_eq!(names, ["A", "NAV_X", "NAV_Y", "ZED", "a"]);
    }

    #[test]
    fn values_times_and_deltas() {
        let mut b = InfoBuffer::new(100.0);
        assert!(!b.is_known("X"));
        assert_eq!(b.t_query("X"), -1.0);
        b.set_str("X", "a", 99.0);
        b.set_time(101.5);
        b.set_str("X", "b", 101.0);
        b.set_double("X", 2.0, 101.0);
        b.set_time(103.0);
        assert_eq!(b.t_query("X"), 1.5);
        assert_eq!(b.s_query("X"), Some("b"));
        assert_eq!(b.d_query("X"), Some(2.0));
        assert_eq!(b.s_deltas("X"), ["a", "b"]);
        assert_eq!(b.d_deltas("X"), [2.0]);
        assert_eq!(b.lookup("X"), Some(Value::Str("b".into())));
        assert_eq!(b.msg_time("X"), Some(101.0));
        assert_eq!(b.update_time("X"), Some(101.5));
        b.clear_delta_vectors();
        assert!(b.s_deltas("X").is_empty());
        assert_eq!(b.s_query("X"), Some("b"));
    }

    #[test]
    fn delta_query_and_fallbacks() {
        let mut b = InfoBuffer::new(50.0);
        b.set_str("STAMP", "40", 50.0);
        b.set_double("N", 1.25, 50.0);
        assert_eq!(b.d_query("STAMP_DELTA"), Some(10.0));
        assert_eq!(b.d_query("N_DELTA"), Some(48.75));
        assert_eq!(b.d_query("NOPE_DELTA"), None);
        assert_eq!(b.double_val("STAMP"), Some(40.0));
        assert_eq!(b.string_val("N"), Some("1.250000".into()));
        assert_eq!(b.lookup("N"), Some(Value::Double(1.25)));
        b.set_double("STAMP_DELTA", 7.0, 50.0);
        assert_eq!(b.d_query("STAMP_DELTA"), Some(7.0));
    }
}
