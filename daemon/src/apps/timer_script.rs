//! A uTimerScript subset on the bus: timed posts, optionally gated by a condition,
//! used by missions for mid-run changes.

use std::time::Duration;

use backseat_helm::logic::{Condition, Value as HValue};

use super::{post, App, AppIo, VarTable};
use crate::bus::{Client, Value};
use crate::clock::Timestamp;

/// One timed post of a [`TimerScriptApp`].
#[derive(Debug, Clone, PartialEq)]
pub struct TimerEvent {
    /// Variable.
    pub var: String,
    /// Value (numeric text posts a double; quotes force a string).
    pub value: HValue,
    /// Seconds after the script starts.
    pub time: f64,
}

/// Errors in a uTimerScript block.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum TimerScriptError {
    /// An `event` line lacks `var` or `time`, or has a bad time.
    #[error("uTimerScript: bad event `{0}`")]
    BadEvent(String),
    /// The `condition` does not parse.
    #[error("uTimerScript: bad condition `{0}`")]
    BadCondition(String),
    /// A parameter this subset does not implement (so the mission would not run as
    /// written).
    #[error("uTimerScript: parameter `{0}` is not supported by backseat sim")]
    Unsupported(String),
}

/// A uTimerScript subset: `event = var=V, val=X, time=T` lines, `condition`,
/// `delay_start`, `paused`. The script starts (clock 0) when the condition first holds
/// (at once without one) and posts each event when its time is reached. Not built:
/// resets, random variables and time warps of the script.
pub struct TimerScriptApp {
    io: AppIo,
    events: Vec<TimerEvent>,
    condition: Option<Condition>,
    delay_start: f64,
    paused: bool,
    vars: VarTable,
    started_at: Option<f64>,
    next: usize,
}

impl TimerScriptApp {
    /// Parse the block's (key, value) pairs (file order).
    pub fn from_pairs(
        name: &str,
        client: Client,
        period: Duration,
        pairs: &[(String, String)],
    ) -> Result<Self, TimerScriptError> {
        let mut events = Vec::new();
        let mut condition = None;
        let mut delay_start = 0.0;
        let mut paused = false;
        for (k, v) in pairs {
            match k.trim().to_ascii_lowercase().as_str() {
                "event" => events.push(parse_event(v)?),
                "condition" => {
                    let c = Condition::parse(v)
                        .map_err(|_| TimerScriptError::BadCondition(v.clone()))?;
                    condition = Some(c);
                }
                "delay_start" => {
                    delay_start = v
                        .trim()
                        .parse::<f64>()
                        .ok()
                        .filter(|d| d.is_finite() && *d >= 0.0)
                        .ok_or_else(|| TimerScriptError::BadEvent(v.clone()))?
                }
                "paused" => paused = v.trim().eq_ignore_ascii_case("true"),
                "apptick" | "commstick" | "reset_max" | "reset_time" | "verbose" => {}
                other => return Err(TimerScriptError::Unsupported(other.to_string())),
            }
        }
        events.sort_by(|a: &TimerEvent, b| a.time.total_cmp(&b.time));
        let vars = condition.iter().flat_map(|c| c.vars());
        Ok(TimerScriptApp {
            io: AppIo::new(name, client, period, vars),
            events,
            condition,
            delay_start,
            paused,
            vars: VarTable::default(),
            started_at: None,
            next: 0,
        })
    }

    /// The events, sorted by time.
    pub fn events(&self) -> &[TimerEvent] {
        &self.events
    }
}

fn parse_event(spec: &str) -> Result<TimerEvent, TimerScriptError> {
    let mut var = None;
    let mut value = None;
    let mut time = None;
    let bad = || TimerScriptError::BadEvent(spec.to_string());
    let mut rest = spec.trim();
    while !rest.is_empty() {
        let (key, after) = rest.split_once('=').ok_or_else(bad)?;
        let after = after.trim_start();
        let (val, tail) = if let Some(q) = after.strip_prefix('"') {
            let end = q.find('"').ok_or_else(bad)?;
            (format!("\"{}\"", &q[..end]), q[end + 1..].trim_start())
        } else {
            match after.find(',') {
                Some(i) => (after[..i].trim().to_string(), &after[i..]),
                None => (after.trim().to_string(), ""),
            }
        };
        rest = tail.trim_start_matches(',').trim_start();
        match key.trim().to_ascii_lowercase().as_str() {
            "var" => var = Some(val),
            "val" => value = Some(HValue::auto(&val)),
            "time" => time = Some(val.parse::<f64>().map_err(|_| bad())?),
            _ => return Err(bad()),
        }
    }
    match (var, time) {
        (Some(var), Some(time)) if time.is_finite() && time >= 0.0 && !var.is_empty() => {
            Ok(TimerEvent {
                var,
                value: value.unwrap_or(HValue::Str(String::new())),
                time,
            })
        }
        _ => Err(bad()),
    }
}

impl App for TimerScriptApp {
    fn name(&self) -> &str {
        self.io.name()
    }
    fn period(&self) -> Duration {
        self.io.period()
    }
    fn tick(&mut self, now: Timestamp) {
        let t = now.as_secs_f64();
        for m in self.io.drain() {
            self.vars.set(&m.name, &m.value);
        }
        if self.paused {
            return;
        }
        if self.started_at.is_none() {
            let ok = self.condition.as_ref().is_none_or(|c| c.eval(&self.vars));
            if !ok {
                return;
            }
            self.started_at = Some(t + self.delay_start);
        }
        let Some(start) = self.started_at else {
            return;
        };
        while let Some(e) = self.events.get(self.next) {
            if t - start + 1e-9 < e.time {
                break;
            }
            let value = match &e.value {
                HValue::Double(d) => Value::Double(*d),
                HValue::Str(s) => Value::String(s.clone()),
            };
            post(&self.io.client, &e.var, value, "", now);
            self.next += 1;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    proptest! {
        #[test]
        fn timer_event_parse_never_panics(s in "\\PC{0,60}") {
            let _ = parse_event(&s);
        }

        #[test]
        fn timer_event_round_trip(var in "[A-Z_]{1,12}", val in "[a-z=0-9.]{0,12}", t in 0u32..10_000) {
            let e = parse_event(&format!("var={var}, val=\"{val}\", time={t}")).unwrap();
            prop_assert_eq!(e.var, var);
            prop_assert_eq!(e.value, HValue::Str(val));
            prop_assert_eq!(e.time, f64::from(t));
        }
    }

    #[test]
    fn timer_events_parse() {
        let e = parse_event("var=WPT_UPDATE, val=\"speed=2.0\", time=120").unwrap();
        assert_eq!(e.var, "WPT_UPDATE");
        assert_eq!(e.value, HValue::Str("speed=2.0".into()));
        assert_eq!(e.time, 120.0);
        let e = parse_event("var=X,val=3.5,time=0").unwrap();
        assert_eq!(e.value, HValue::Double(3.5));
        assert!(parse_event("val=1,time=2").is_err());
        assert!(parse_event("var=X,time=abc").is_err());
        assert!(parse_event("var=X,val=\"open,time=1").is_err());
    }
}
