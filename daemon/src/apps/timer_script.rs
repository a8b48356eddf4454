//! uTimerScript on the bus: a script of timed posts, started, paused, reset and
//! restarted as the reference app does, with its random variables and macros — what
//! the acceptance missions use (s3_charlie's gusts, s4_delta's GPS marks after a random
//! delay, s5_echo's endless BEARING_POINT spawn requests with random values).
//!
//! The script ([`Script`]) is a pure state machine on explicit time, seeded; the app
//! ([`TimerScriptApp`]) feeds it bus mail and posts what it returns. Semantics (settled
//! from the reference source, MOOS-IvP `uTimerScript`):
//!
//! * **Events** `event = var=V, val=X, time=T` or `time=A:B` (each (re)start draws the
//!   time uniformly in `[A, B]`), `amt=N` for N copies. Values are typed as the reference's
//!   "auto" pairs: numeric → double, quoted → string.
//! * **Clock.** The script starts at its first tick; its elapsed time is
//!   `(now − start + forward skips − paused time) × time_warp`, where time counts as
//!   paused while `paused`, while a `condition` fails, or while a `block_on` app has not
//!   shown up in `DB_CLIENTS`. An event is posted once `elapsed − delay ≥ its time`
//!   (`delay` = `delay_start` before the first reset, `delay_reset` after; both, and
//!   `time_warp`, may be ranges `A:B` drawn at each (re)start).
//! * **Conditions** (all must hold). A script configured with one starts "not ok"; a
//!   change from not ok to ok is an *awakening*: `upon_awake = restart` restarts the
//!   script (reset count back to 0), `upon_awake = reset` resets it if it had made
//!   progress.
//! * **Resets.** `reset_time = end` resets once every event is posted, `reset_time = T`
//!   at elapsed time T (events after T are never posted); `reset_max = N|any|nolimit`
//!   bounds them; `reset_var` (default `UTS_RESET`) `= reset|true` resets on demand. A
//!   reset draws new times, delays, warp and `at_reset` random values and marks every
//!   event unposted.
//! * **Other mail**: `pause_var` (`UTS_PAUSE` = true/false/toggle), `forward_var`
//!   (`UTS_FORWARD` = secs to skip ahead, ≤ 0 jumps to the next event).
//! * **Random variables** `randvar = varname=N, min=A, max=B, key=at_start|at_reset|
//!   at_post` (uniform, the reference's `rand() % 10000` resolution, printed with up to
//!   3 decimals).
//! * **Macros** in string values: `$(COUNT)`/`$[COUNT]` (events posted since the last
//!   (re)start, before this one), `$(TCOUNT)`/`$[TCOUNT]` (in all), `$(DBTIME)`,
//!   `$(UTCTIME)`, `$(NAV_X)`/`$(NAV_Y)` (2 decimals), `$[VNAME]`, `$(1)`…`$(20)`
//!   (random digit strings), the random variables, then `{a*b}`-style arithmetic. A
//!   value that is exactly `$(COUNT)`, `$(TCOUNT)` or `$(DBTIME)` posts the number.
//! * **Status**: `UTS_STATUS` (`status_var`) after a post, a reset or a change of the
//!   conditions, and at least every 5 s.
//!
//! Not built (an error naming the parameter, so a mission never runs differently from
//! what it says): `rand_pair`, non-uniform random variables, `script_atomic`,
//! `time_zero = db_start`. The reference seeds `rand()` from the clock and pid; this
//! one is seeded by the run (`backseat sim --seed`).

use std::time::Duration;

use backseat_helm::build::SplitMix64;
use backseat_helm::logic::{Condition, Value as HValue};

use super::{post, App, AppIo, VarTable};
use crate::bus::{Client, Value};
use crate::clock::Timestamp;

/// One timed post of a [`Script`].
#[derive(Debug, Clone, PartialEq)]
pub struct TimerEvent {
    /// Variable.
    pub var: String,
    /// Value (numeric text posts a double; quotes force a string).
    pub value: HValue,
    /// Earliest time after the script starts (seconds).
    pub time_min: f64,
    /// Latest time; equal to `time_min` for a fixed time.
    pub time_max: f64,
}

/// Errors in a uTimerScript block.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum TimerScriptError {
    /// An `event` line lacks `var` or `val`, or has a bad time or field.
    #[error("uTimerScript: bad event `{0}`")]
    BadEvent(String),
    /// The `condition` does not parse.
    #[error("uTimerScript: bad condition `{0}`")]
    BadCondition(String),
    /// A parameter has a value the reference would refuse.
    #[error("uTimerScript: bad value `{value}` for `{param}`")]
    BadValue {
        /// Parameter.
        param: String,
        /// Value.
        value: String,
    },
    /// A parameter this subset does not implement (so the mission would not run as
    /// written).
    #[error("uTimerScript: parameter `{0}` is not supported by backseat sim")]
    Unsupported(String),
}

/// A value drawn uniformly from `[min, max]` at each (re)start.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Range {
    min: f64,
    max: f64,
    value: f64,
}

impl Range {
    fn fixed(v: f64) -> Self {
        Range {
            min: v,
            max: v,
            value: v,
        }
    }

    /// `A` or `A:B` with `lo ≤ A ≤ B`.
    fn parse(param: &str, v: &str, lo: f64) -> Result<Self, TimerScriptError> {
        let bad = || TimerScriptError::BadValue {
            param: param.to_string(),
            value: v.to_string(),
        };
        let (a, b) = v.split_once(':').unwrap_or((v, v));
        let a = number(a).ok_or_else(bad)?;
        let b = number(b).ok_or_else(bad)?;
        if a < lo || a > b {
            return Err(bad());
        }
        Ok(Range {
            min: a,
            max: b,
            value: a,
        })
    }

    fn draw(&mut self, rng: &mut SplitMix64) {
        self.value = uniform(rng, self.min, self.max);
    }
}

/// The reference's `min + (max − min) × (rand() % 10000) / 10000`.
fn uniform(rng: &mut SplitMix64, min: f64, max: f64) -> f64 {
    if min >= max {
        return min;
    }
    let pct = (rng.next_u64() % 10_000) as f64 / 10_000.0;
    min + (max - min) * pct
}

fn number(s: &str) -> Option<f64> {
    let t = s.trim();
    backseat_helm::logic::is_number(t)
        .then(|| t.parse::<f64>().ok())
        .flatten()
        .filter(|x| x.is_finite())
}

/// When a random variable gets a new value.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum RandKey {
    Start,
    Reset,
    Post,
}

/// A uniform random variable (`randvar`).
#[derive(Debug, Clone, PartialEq)]
struct RandVar {
    name: String,
    min: f64,
    max: f64,
    key: RandKey,
    text: String,
}

impl RandVar {
    fn parse(spec: &str) -> Result<Self, TimerScriptError> {
        let bad = || TimerScriptError::BadValue {
            param: "randvar".into(),
            value: spec.to_string(),
        };
        let (mut name, mut min, mut max, mut key) = (None, 0.0, 1.0, RandKey::Start);
        for part in spec.split(',') {
            let (k, v) = part.split_once('=').ok_or_else(bad)?;
            let v = v.trim();
            match k.trim().to_ascii_lowercase().as_str() {
                "varname" => name = Some(v.to_string()),
                "min" => min = number(v).ok_or_else(bad)?,
                "max" => max = number(v).ok_or_else(bad)?,
                "key" => {
                    key = match v.to_ascii_lowercase().as_str() {
                        "at_start" => RandKey::Start,
                        "at_reset" => RandKey::Reset,
                        "at_post" => RandKey::Post,
                        _ => return Err(bad()),
                    }
                }
                "type" if v.eq_ignore_ascii_case("uniform") => {}
                "type" => return Err(TimerScriptError::Unsupported(format!("randvar type={v}"))),
                _ => return Err(bad()),
            }
        }
        let name = name.filter(|n| !n.is_empty()).ok_or_else(bad)?;
        if max < min {
            return Err(bad());
        }
        Ok(RandVar {
            name,
            min,
            max,
            key,
            text: fmt_x(min, 3),
        })
    }

    fn draw(&mut self, rng: &mut SplitMix64) {
        self.text = fmt_x(uniform(rng, self.min, self.max), 3);
    }
}

/// `doubleToStringX(v, places)`: fixed decimals with trailing zeros (and a trailing
/// point) removed.
fn fmt_x(v: f64, places: usize) -> String {
    let mut s = format!("{v:.places$}");
    if s.contains('.') {
        while s.ends_with('0') {
            s.pop();
        }
        if s.ends_with('.') {
            s.pop();
        }
    }
    if s == "-0" {
        s = "0".into();
    }
    s
}

/// When the script resets by itself.
#[derive(Debug, Clone, Copy, PartialEq)]
enum ResetTime {
    None,
    End,
    At(f64),
}

/// One post the script makes.
#[derive(Debug, Clone, PartialEq)]
pub struct ScriptPost {
    /// Variable.
    pub var: String,
    /// Value.
    pub value: HValue,
}

/// The uTimerScript state machine (see the module doc), on explicit time.
#[derive(Debug, Clone)]
pub struct Script {
    // Configuration.
    events: Vec<TimerEvent>,
    conditions: Vec<Condition>,
    paused: bool,
    shuffle: bool,
    upon_awake: Option<bool>, // Some(true): restart, Some(false): reset
    reset_max: Option<u32>,   // None: no limit
    reset_time: ResetTime,
    script_name: String,
    forward_var: String,
    reset_var: String,
    pause_var: String,
    status_var: String,
    block_on: Vec<String>,
    warp: Range,
    delay_start: Range,
    delay_reset: Range,
    rand_vars: Vec<RandVar>,
    community: String,
    // State.
    rng: SplitMix64,
    vars: VarTable,
    times: Vec<f64>,
    poked: Vec<bool>,
    conditions_ok: bool,
    start: Option<f64>,
    previous: Option<f64>,
    elapsed: f64,
    skip: f64,
    pause_time: f64,
    posted_local: u64,
    posted_total: u64,
    reset_count: u32,
    status_needed: bool,
    status_time: Option<f64>,
    db_start: Option<f64>,
    nav: (f64, f64),
}

impl Script {
    /// The script of a block's (key, value) pairs (file order), for vehicle
    /// `community`, seeded with `seed`.
    pub fn from_pairs(
        community: &str,
        pairs: &[(String, String)],
        seed: u64,
    ) -> Result<Self, TimerScriptError> {
        let mut s = Script {
            events: Vec::new(),
            conditions: Vec::new(),
            paused: false,
            shuffle: true,
            upon_awake: None,
            reset_max: None,
            reset_time: ResetTime::None,
            script_name: "unnamed".into(),
            forward_var: "UTS_FORWARD".into(),
            reset_var: "UTS_RESET".into(),
            pause_var: "UTS_PAUSE".into(),
            status_var: "UTS_STATUS".into(),
            block_on: Vec::new(),
            warp: Range::fixed(1.0),
            delay_start: Range::fixed(0.0),
            delay_reset: Range::fixed(0.0),
            rand_vars: Vec::new(),
            community: community.to_string(),
            rng: SplitMix64::new(seed),
            vars: VarTable::default(),
            times: Vec::new(),
            poked: Vec::new(),
            conditions_ok: true,
            start: None,
            previous: None,
            elapsed: 0.0,
            skip: 0.0,
            pause_time: 0.0,
            posted_local: 0,
            posted_total: 0,
            reset_count: 0,
            status_needed: false,
            status_time: None,
            db_start: None,
            nav: (0.0, 0.0),
        };
        for (k, v) in pairs {
            s.apply(&k.trim().to_ascii_lowercase(), v.trim())?;
        }
        for r in &mut s.rand_vars {
            r.draw(&mut s.rng);
        }
        Ok(s)
    }

    fn apply(&mut self, key: &str, v: &str) -> Result<(), TimerScriptError> {
        let bad = || TimerScriptError::BadValue {
            param: key.to_string(),
            value: v.to_string(),
        };
        let boolean = |v: &str| match v.to_ascii_lowercase().as_str() {
            "true" | "yes" | "on" | "1" => Some(true),
            "false" | "no" | "off" | "0" => Some(false),
            _ => None,
        };
        let var_name = |v: &str| {
            if v.is_empty() || v.contains(char::is_whitespace) {
                Err(bad())
            } else {
                Ok(v.to_string())
            }
        };
        match key {
            "event" => {
                let (e, amt) = parse_event(v)?;
                for _ in 0..amt {
                    self.events.push(e.clone());
                }
            }
            "condition" => {
                let c =
                    Condition::parse(v).map_err(|_| TimerScriptError::BadCondition(v.into()))?;
                self.conditions.push(c);
                self.conditions_ok = false;
            }
            "paused" => self.paused = boolean(v).ok_or_else(bad)?,
            "shuffle" => self.shuffle = boolean(v).ok_or_else(bad)?,
            "verbose" => {
                boolean(v).ok_or_else(bad)?;
            }
            "upon_awake" => {
                self.upon_awake = match v.to_ascii_lowercase().as_str() {
                    "restart" => Some(true),
                    "reset" => Some(false),
                    "n/a" => None,
                    _ => return Err(bad()),
                }
            }
            "reset_max" => {
                self.reset_max = match v.to_ascii_lowercase().as_str() {
                    "any" | "unlimited" | "nolimit" => None,
                    _ => Some(v.parse::<u32>().map_err(|_| bad())?),
                }
            }
            "reset_time" => {
                self.reset_time = match v.to_ascii_lowercase().as_str() {
                    "end" | "all-posted" => ResetTime::End,
                    "none" => ResetTime::None,
                    _ => match number(v) {
                        Some(t) if t > 0.0 => ResetTime::At(t),
                        _ => return Err(bad()),
                    },
                }
            }
            "script_name" => self.script_name = v.to_string(),
            "forward_var" | "forward_variable" => self.forward_var = var_name(v)?,
            "reset_var" | "reset_variable" => self.reset_var = var_name(v)?,
            "pause_var" | "pause_variable" => self.pause_var = var_name(v)?,
            "status_var" => self.status_var = var_name(v)?,
            "block_on" => {
                for a in v.split(',').map(str::trim).filter(|a| !a.is_empty()) {
                    if a.contains(char::is_whitespace) || self.block_on.iter().any(|b| b == a) {
                        return Err(bad());
                    }
                    self.block_on.push(a.to_string());
                }
            }
            "time_warp" => {
                let r = Range::parse(key, v, 0.0)?;
                if r.min <= 0.0 {
                    return Err(bad());
                }
                self.warp = r;
            }
            "delay_start" => self.delay_start = Range::parse(key, v, 0.0)?,
            "delay_reset" => self.delay_reset = Range::parse(key, v, 0.0)?,
            "randvar" | "rand_var" => self.rand_vars.push(RandVar::parse(v)?),
            "time_zero" if v.eq_ignore_ascii_case("script_start") => {}
            "apptick" | "commstick" | "maxappticks" => {}
            "time_zero" | "rand_pair" | "randpair" | "script_atomic" => {
                return Err(TimerScriptError::Unsupported(key.to_string()))
            }
            other => return Err(TimerScriptError::Unsupported(other.to_string())),
        }
        Ok(())
    }

    /// The variables the script reads from the bus.
    pub fn subscriptions(&self) -> Vec<String> {
        let mut v = vec![
            self.forward_var.clone(),
            self.pause_var.clone(),
            self.reset_var.clone(),
            "DB_UPTIME".to_string(),
            "DB_CLIENTS".to_string(),
        ];
        for c in &self.conditions {
            v.extend(c.vars());
        }
        let nav = |m: &str| {
            self.events
                .iter()
                .any(|e| matches!(&e.value, HValue::Str(s) if s.contains(&format!("$[{m}]")) || s.contains(&format!("$({m})"))))
        };
        for m in ["NAV_X", "NAV_Y"] {
            if nav(m) {
                v.push(m.to_string());
            }
        }
        v.sort();
        v.dedup();
        v
    }

    /// The events, in configuration order.
    pub fn events(&self) -> &[TimerEvent] {
        &self.events
    }

    /// Takes one bus write.
    pub fn on_mail(&mut self, now: f64, var: &str, value: &HValue) {
        let s = match value {
            HValue::Str(s) => Some(s.to_ascii_lowercase()),
            HValue::Double(_) => None,
        };
        if var == self.forward_var {
            if let HValue::Double(d) = value {
                if *d <= 0.0 {
                    self.jump_to_next();
                } else {
                    self.skip += d;
                }
            }
        } else if var == self.reset_var {
            if matches!(s.as_deref(), Some("reset" | "true")) {
                self.reset();
            }
        } else if var == "DB_UPTIME" {
            if let (HValue::Double(up), None) = (value, self.db_start) {
                self.db_start = Some(now - up);
            }
        } else if var == "DB_CLIENTS" {
            if let HValue::Str(list) = value {
                let seen: Vec<&str> = list.split(',').map(str::trim).collect();
                self.block_on.retain(|a| !seen.contains(&a.as_str()));
            }
        } else if var == self.pause_var {
            self.status_needed = true;
            match s.as_deref() {
                Some("true") => self.paused = true,
                Some("false") => self.paused = false,
                Some("toggle") => self.paused = !self.paused,
                _ => {}
            }
            self.vars.0.insert(var.to_string(), value.clone());
        } else {
            if let HValue::Double(d) = value {
                match var {
                    "NAV_X" => self.nav.0 = *d,
                    "NAV_Y" => self.nav.1 = *d,
                    _ => {}
                }
            }
            self.vars.0.insert(var.to_string(), value.clone());
        }
    }

    /// One iteration at `now` (seconds): what to post, in order.
    pub fn iterate(&mut self, now: f64) -> Vec<ScriptPost> {
        let mut out = Vec::new();
        self.status_needed = false;
        let ok = self.conditions.iter().all(|c| c.eval(&self.vars));
        if ok && !self.conditions_ok {
            match self.upon_awake {
                Some(false) if self.elapsed > 0.0 => self.reset(),
                Some(true) => self.restart(),
                _ => {}
            }
        }
        if ok != self.conditions_ok {
            self.status_needed = true;
        }
        self.conditions_ok = ok;
        if self.start.is_none() {
            self.start = Some(now);
            self.schedule();
        }
        let running = !self.paused && self.conditions_ok && self.block_on.is_empty();
        if !running {
            if let Some(p) = self.previous {
                self.pause_time += now - p;
            }
        }
        self.previous = Some(now);
        let start = self.start.unwrap_or(now);
        self.elapsed = ((now - start) + self.skip - self.pause_time) * self.warp.value;
        if self.status_time.is_none_or(|t| now - t > 5.0) {
            self.status_needed = true;
        }
        let all_posted = running && self.post_ready(now, &mut out);
        if all_posted && self.reset_time == ResetTime::End {
            self.reset();
        }
        if let ResetTime::At(t) = self.reset_time {
            if self.elapsed >= t {
                self.reset();
            }
        }
        if self.status_needed && !self.status_var.eq_ignore_ascii_case("silent") {
            out.push(ScriptPost {
                var: self.status_var.clone(),
                value: HValue::Str(self.status()),
            });
            self.status_time = Some(now);
        }
        out
    }

    /// (Re)start: new event times (sorted), delays, warp and random values; nothing
    /// posted yet.
    fn schedule(&mut self) {
        let n = self.events.len();
        if self.times.len() != n || self.shuffle {
            self.times = (0..n)
                .map(|i| {
                    uniform(
                        &mut self.rng,
                        self.events[i].time_min,
                        self.events[i].time_max,
                    )
                })
                .collect();
        }
        // The reference's order: by time, ties latest-configured first.
        let mut order: Vec<usize> = (0..n).collect();
        order.sort_by(|&a, &b| self.times[a].total_cmp(&self.times[b]).then(b.cmp(&a)));
        self.events = order.iter().map(|&i| self.events[i].clone()).collect();
        self.times = order.iter().map(|&i| self.times[i]).collect();
        self.warp.draw(&mut self.rng);
        self.delay_start.draw(&mut self.rng);
        self.delay_reset.draw(&mut self.rng);
        for r in &mut self.rand_vars {
            if matches!(r.key, RandKey::Reset | RandKey::Post) {
                r.draw(&mut self.rng);
            }
        }
        self.elapsed = 0.0;
        self.previous = None;
        self.skip = 0.0;
        self.pause_time = 0.0;
        self.posted_local = 0;
        self.poked = vec![false; n];
    }

    fn reset(&mut self) {
        if self.reset_max.is_some_and(|m| self.reset_count >= m) {
            return;
        }
        self.reset_count += 1;
        self.status_needed = true;
        self.start = None;
    }

    fn restart(&mut self) {
        self.reset_count = 0;
        self.status_needed = true;
        self.start = None;
    }

    fn jump_to_next(&mut self) {
        let next = (0..self.events.len())
            .filter(|&i| !self.poked.get(i).copied().unwrap_or(true))
            .map(|i| self.times[i] - self.elapsed)
            .reduce(f64::min);
        if let Some(d) = next {
            self.skip += d;
        }
    }

    /// Posts every due event; true if all are posted.
    fn post_ready(&mut self, now: f64, out: &mut Vec<ScriptPost>) -> bool {
        let delay = if self.reset_count == 0 {
            self.delay_start.value
        } else {
            self.delay_reset.value
        };
        let mut all = true;
        for i in 0..self.events.len() {
            let t = self.times[i];
            let in_window = match self.reset_time {
                ResetTime::At(r) => t <= r,
                _ => true,
            };
            if self.elapsed - delay >= t && !self.poked[i] && in_window {
                let e = self.events[i].clone();
                out.push(self.posting(now, &e));
                self.status_needed = true;
                self.posted_local += 1;
                self.posted_total += 1;
                self.poked[i] = true;
            }
            all &= self.poked[i];
        }
        all
    }

    fn posting(&mut self, now: f64, e: &TimerEvent) -> ScriptPost {
        for r in &mut self.rand_vars {
            if r.key == RandKey::Post {
                r.draw(&mut self.rng);
            }
        }
        let db_up = now - self.db_start.unwrap_or(0.0);
        let num = |var: &str, v: f64| ScriptPost {
            var: var.to_string(),
            value: HValue::Double(v),
        };
        let s = match &e.value {
            HValue::Double(_) => {
                return ScriptPost {
                    var: e.var.clone(),
                    value: e.value.clone(),
                }
            }
            HValue::Str(s) => s.clone(),
        };
        match s.as_str() {
            // As the reference: `$(UTCTIME)` alone posts the DB uptime.
            "$(DBTIME)" | "$[DBTIME]" | "$(UTCTIME)" | "$[UTCTIME]" => return num(&e.var, db_up),
            "$(COUNT)" | "$[COUNT]" => return num(&e.var, self.posted_local as f64),
            "$(TCOUNT)" | "$[TCOUNT]" => return num(&e.var, self.posted_total as f64),
            _ => {}
        }
        let mut v = s;
        for (m, text) in [
            ("DBTIME", format!("{db_up:.2}")),
            ("UTCTIME", format!("{now:.2}")),
            ("TCOUNT", self.posted_total.to_string()),
            ("COUNT", self.posted_local.to_string()),
            ("NAV_X", format!("{:.2}", self.nav.0)),
            ("NAV_Y", format!("{:.2}", self.nav.1)),
        ] {
            v = v.replace(&format!("$({m})"), &text);
            v = v.replace(&format!("$[{m}]"), &text);
        }
        v = v.replace("$[VNAME]", &self.community);
        for digits in 1..=20u32 {
            let m = format!("$({digits})");
            while let Some(at) = v.find(&m) {
                let r = self.digits(digits);
                v.replace_range(at..at + m.len(), &r);
            }
        }
        for r in &self.rand_vars {
            v = v.replace(&format!("$({})", r.name), &r.text);
            v = v.replace(&format!("$[{}]", r.name), &r.text);
        }
        for _ in 0..=10 {
            if !math_step(&mut v) {
                break;
            }
        }
        ScriptPost {
            var: e.var.clone(),
            value: HValue::Str(v),
        }
    }

    /// `digits` random decimal digits, no leading zero (the reference drops them, so
    /// the string may be shorter).
    fn digits(&mut self, digits: u32) -> String {
        let mut s = String::new();
        for _ in 0..digits {
            let d = (self.rng.next_u64() % 10) as u8;
            if d != 0 || !s.is_empty() {
                s.push(char::from(b'0' + d));
            }
        }
        s
    }

    fn status(&self) -> String {
        let resets = match self.reset_max {
            None => format!("{}/any", self.reset_count),
            Some(m) => format!("{}/{m}", self.reset_count),
        };
        let awake = match self.upon_awake {
            Some(true) => "restart",
            Some(false) => "reset",
            None => "n/a",
        };
        format!(
            "name={}, elapsed_time={:.2}, posted={}, pending={}, paused={}, \
             conditions_ok={}, time_warp={}, delay_start={}, delay_reset={}, shuffle={}, \
             upon_awake={awake}, resets={resets}",
            self.script_name,
            self.elapsed,
            self.posted_local,
            self.events.len() as u64 - self.posted_local.min(self.events.len() as u64),
            self.paused,
            self.conditions_ok,
            fmt_x(self.warp.value, 5),
            fmt_x(self.delay_start.value, 5),
            fmt_x(self.delay_reset.value, 5),
            self.shuffle,
        )
    }
}

/// One step of the reference's `{a op b}` arithmetic: the innermost braces holding one
/// `*`, `/`, `+` or `-` between two numbers are replaced by the result. False when
/// nothing (more) can be done.
fn math_step(s: &mut String) -> bool {
    let b = s.as_bytes();
    let mut depth = 0i32;
    let mut any = false;
    for &c in b {
        match c {
            b'{' => depth += 1,
            b'}' => depth -= 1,
            _ => {}
        }
        if depth < 0 {
            return false;
        }
        any |= depth > 0;
    }
    if depth != 0 || !any {
        return false;
    }
    // The first deepest `{` and its `}`.
    let (mut max_depth, mut l, mut r) = (0, 0, 0);
    depth = 0;
    for (i, &c) in b.iter().enumerate() {
        if c == b'{' {
            depth += 1;
            if depth > max_depth {
                max_depth = depth;
                l = i;
            }
        } else if c == b'}' {
            if depth == max_depth && r <= l {
                r = i;
            }
            depth -= 1;
        }
    }
    if l >= r {
        return false;
    }
    let inner = s[l + 1..r].trim();
    let (neg, expr) = match inner.strip_prefix('-') {
        Some(rest) => (true, rest),
        None => (false, inner.strip_prefix('+').unwrap_or(inner)),
    };
    let Some(op) = ['*', '/', '+', '-'].into_iter().find(|o| expr.contains(*o)) else {
        return false;
    };
    let Some((a, c)) = expr.split_once(op) else {
        return false;
    };
    let (Some(mut x), Some(y)) = (number(a), number(c)) else {
        return false;
    };
    if neg {
        x = -x;
    }
    let v = match op {
        '*' => x * y,
        '/' => x / y,
        '+' => x + y,
        _ => x - y,
    };
    let target = s[l..=r].to_string();
    *s = s.replace(&target, &fmt_x(v, 6));
    true
}

/// Parses `var=V, val=X, time=T|A:B[, amt=N]` (`val` may be quoted and hold commas).
fn parse_event(spec: &str) -> Result<(TimerEvent, usize), TimerScriptError> {
    let mut var = None;
    let mut value = None;
    let mut time = None;
    let mut amt = 1usize;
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
            "time" => {
                let r = Range::parse("time", &val, 0.0).map_err(|_| bad())?;
                time = Some((r.min, r.max));
            }
            "amt" => {
                amt = val
                    .parse::<usize>()
                    .ok()
                    .filter(|a| *a > 0)
                    .ok_or_else(bad)?
            }
            _ => return Err(bad()),
        }
    }
    let empty = value.is_none() || matches!(&value, Some(HValue::Str(s)) if s.is_empty());
    match (var, time) {
        (Some(var), Some((time_min, time_max)))
            if !var.is_empty() && !var.contains(char::is_whitespace) && !empty =>
        {
            Ok((
                TimerEvent {
                    var,
                    value: value.unwrap_or(HValue::Str(String::new())),
                    time_min,
                    time_max,
                },
                amt,
            ))
        }
        _ => Err(bad()),
    }
}

/// The uTimerScript app: a [`Script`] on the bus.
pub struct TimerScriptApp {
    io: AppIo,
    script: Script,
}

impl TimerScriptApp {
    /// The app of a block's (key, value) pairs (file order) on vehicle `community`,
    /// its randomness seeded with `seed`.
    pub fn from_pairs(
        name: &str,
        community: &str,
        client: Client,
        period: Duration,
        pairs: &[(String, String)],
        seed: u64,
    ) -> Result<Self, TimerScriptError> {
        let script = Script::from_pairs(community, pairs, seed)?;
        Ok(TimerScriptApp {
            io: AppIo::new(name, client, period, script.subscriptions()),
            script,
        })
    }

    /// The script.
    pub fn script(&self) -> &Script {
        &self.script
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
            let v = match &m.value {
                Value::Double(d) => HValue::Double(*d),
                Value::String(s) => HValue::Str(s.clone()),
                Value::Binary(_) => continue,
            };
            self.script.on_mail(t, &m.name, &v);
        }
        for p in self.script.iterate(t) {
            let value = match p.value {
                HValue::Double(d) => Value::Double(d),
                HValue::Str(s) => Value::String(s),
            };
            post(&self.io.client, &p.var, value, "", now);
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
        fn block_parse_never_panics(k in "[a-z_]{1,12}", v in "\\PC{0,40}") {
            let _ = Script::from_pairs("v", &[(k, v)], 1);
        }

        #[test]
        fn math_never_panics(s in "[{}0-9*/+. -]{0,30}") {
            let mut s = s;
            for _ in 0..12 {
                if !math_step(&mut s) {
                    break;
                }
            }
        }

        #[test]
        fn timer_event_round_trip(var in "[A-Z_]{1,12}", val in "[a-z=0-9.]{1,12}", t in 0u32..10_000) {
            let (e, amt) = parse_event(&format!("var={var}, val=\"{val}\", time={t}")).unwrap();
            prop_assert_eq!(amt, 1);
            prop_assert_eq!(e.var, var);
            prop_assert_eq!(e.value, HValue::Str(val));
            prop_assert_eq!(e.time_min, f64::from(t));
        }
    }

    fn pairs(lines: &[(&str, &str)]) -> Vec<(String, String)> {
        lines
            .iter()
            .map(|(k, v)| (k.to_string(), v.to_string()))
            .collect()
    }

    /// Runs `s` at 4 Hz from `from` to `to`, with `mail` (time, var, value) delivered
    /// before the tick at or after its time; returns (time, var, value text).
    fn run(
        s: &mut Script,
        from: f64,
        to: f64,
        mail: &[(f64, &str, HValue)],
    ) -> Vec<(f64, String, String)> {
        let mut out = Vec::new();
        let mut k = 0;
        let mut t = from;
        while t <= to + 1e-9 {
            while k < mail.len() && mail[k].0 <= t + 1e-9 {
                s.on_mail(t, mail[k].1, &mail[k].2);
                k += 1;
            }
            for p in s.iterate(t) {
                if p.var == "UTS_STATUS" {
                    continue;
                }
                let text = match p.value {
                    HValue::Double(d) => format!("{d}"),
                    HValue::Str(s) => s,
                };
                out.push((t, p.var, text));
            }
            t += 0.25;
        }
        out
    }

    #[test]
    fn timer_events_parse() {
        let (e, _) = parse_event("var=WPT_UPDATE, val=\"speed=2.0\", time=120").unwrap();
        assert_eq!(e.var, "WPT_UPDATE");
        assert_eq!(e.value, HValue::Str("speed=2.0".into()));
        assert_eq!((e.time_min, e.time_max), (120.0, 120.0));
        let (e, _) = parse_event("var=X,val=3.5,time=0").unwrap();
        assert_eq!(e.value, HValue::Double(3.5));
        let (e, amt) = parse_event("var=X, val=a, time=0.5:1.0, amt=3").unwrap();
        assert_eq!((e.time_min, e.time_max, amt), (0.5, 1.0, 3));
        assert!(parse_event("val=1,time=2").is_err());
        assert!(parse_event("var=X,time=abc").is_err());
        assert!(parse_event("var=X,val=1,time=3:2").is_err());
        assert!(parse_event("var=X,val=\"open,time=1").is_err());
        assert!(parse_event("var=X,time=1").is_err(), "no value");
    }

    #[test]
    fn a_plain_script_posts_once_at_its_times() {
        let mut s = Script::from_pairs(
            "v",
            &pairs(&[
                ("event", "var=A, val=1, time=1"),
                ("event", "var=B, val=two, time=0.5"),
            ]),
            1,
        )
        .unwrap();
        let out = run(&mut s, 10.0, 20.0, &[]);
        assert_eq!(
            out,
            [
                (10.5, "B".to_string(), "two".to_string()),
                (11.0, "A".to_string(), "1".to_string())
            ]
        );
    }

    #[test]
    fn conditions_pause_the_clock_and_restart_on_awakening() {
        // s4_delta's GPS script: restart on each awakening, a random start delay.
        let mut s = Script::from_pairs(
            "henry",
            &pairs(&[
                ("reset_max", "any"),
                ("reset_time", "end"),
                ("condition", "TIME_AT_SURFACE > 3"),
                ("upon_awake", "restart"),
                ("delay_start", "20:120"),
                ("script_name", "GPS_SCRIPT"),
                (
                    "event",
                    "var=GPS_UPDATE_RECEIVED, val=\"RCVD_$(COUNT)\", time=0.5:1.0",
                ),
            ]),
            7,
        )
        .unwrap();
        let surf = |t: f64, v: f64| (t, "TIME_AT_SURFACE", HValue::Double(v));
        let mail = [surf(5.0, 1.0), surf(10.0, 4.0), surf(200.0, 0.0)];
        let out = run(&mut s, 0.0, 300.0, &mail);
        // Nothing before the awakening at 10; then after 20..120 s + 0.5..1 s, once per
        // script run (reset at the end), each with the count of its run (0).
        assert!(!out.is_empty());
        assert!(
            out[0].0 >= 10.0 + 20.5 && out[0].0 <= 10.0 + 121.25,
            "{out:?}"
        );
        assert!(out
            .iter()
            .all(|(_, v, x)| v == "GPS_UPDATE_RECEIVED" && x == "RCVD_0"));
        assert!(
            out.iter().all(|(t, _, _)| *t < 200.0),
            "paused while not at surface"
        );
        // The reset delay (0) applies after the first run: posts about every 0.5–1 s.
        if out.len() > 2 {
            let gap = out[2].0 - out[1].0;
            assert!((0.25..=1.5).contains(&gap), "{out:?}");
        }
        // Surfacing again awakens it: restarted, so the start delay applies again.
        let mut again = run(&mut s, 300.25, 700.0, &[surf(400.0, 5.0)]);
        let first = again.remove(0);
        assert!(first.0 >= 400.0 + 20.5, "{first:?}");
    }

    #[test]
    fn random_variables_and_counters_fill_the_macros() {
        // s5_echo's spawner: endless resets, new values at each reset.
        let mut s = Script::from_pairs(
            "echo",
            &pairs(&[
                ("reset_max", "nolimit"),
                ("reset_time", "end"),
                ("condition", "AUTO_SPAWN=true"),
                ("randvar", "varname=DUR, min=25, max=50, key=at_reset"),
                ("randvar", "varname=X, min=0, max=150, key=at_reset"),
                (
                    "event",
                    "var=BEARING_POINT, val=\"name=B$[TCOUNT] # bearing_point=$[X],-1 # duration=$[DUR] # v=$[VNAME]\", time=0:2",
                ),
            ]),
            3,
        )
        .unwrap();
        let mail = [(30.0, "AUTO_SPAWN", HValue::Str("true".into()))];
        let out = run(&mut s, 0.0, 130.0, &mail);
        assert!(out.len() > 40, "about one per second: {}", out.len());
        assert!(out[0].0 >= 30.0);
        let mut xs = Vec::new();
        for (i, (_, var, v)) in out.iter().enumerate() {
            assert_eq!(var, "BEARING_POINT");
            assert!(v.starts_with(&format!("name=B{i} # bearing_point=")), "{v}");
            assert!(v.ends_with("# v=echo"), "{v}");
            let f: Vec<&str> = v.split(" # ").collect();
            let x: f64 = f[1]
                .trim_start_matches("bearing_point=")
                .split(',')
                .next()
                .unwrap()
                .parse()
                .unwrap();
            let d: f64 = f[2].trim_start_matches("duration=").parse().unwrap();
            assert!(
                (0.0..=150.0).contains(&x) && (25.0..=50.0).contains(&d),
                "{v}"
            );
            xs.push(x);
        }
        xs.dedup();
        assert!(xs.len() > out.len() / 2, "new values at each reset");
        // Deterministic for a seed.
        let mut s2 = Script::from_pairs("echo", &[], 3).unwrap();
        let _ = s2.iterate(0.0);
        let again = {
            let mut s = Script::from_pairs(
                "echo",
                &pairs(&[
                    ("randvar", "varname=X, min=0, max=150"),
                    ("event", "var=P, val=\"$(X)\", time=0"),
                ]),
                9,
            )
            .unwrap();
            run(&mut s, 0.0, 0.0, &[])
        };
        let again2 = {
            let mut s = Script::from_pairs(
                "echo",
                &pairs(&[
                    ("randvar", "varname=X, min=0, max=150"),
                    ("event", "var=P, val=\"$(X)\", time=0"),
                ]),
                9,
            )
            .unwrap();
            run(&mut s, 0.0, 0.0, &[])
        };
        assert_eq!(again, again2);
    }

    #[test]
    fn resets_are_bounded_and_reset_time_cuts_the_script() {
        let mut s = Script::from_pairs(
            "v",
            &pairs(&[
                ("reset_max", "2"),
                ("reset_time", "end"),
                ("event", "var=N, val=$(COUNT), time=1"),
                ("event", "var=T, val=$(TCOUNT), time=2"),
            ]),
            1,
        )
        .unwrap();
        let out = run(&mut s, 0.0, 30.0, &[]);
        let vals: Vec<(&str, &str)> = out
            .iter()
            .map(|(_, v, x)| (v.as_str(), x.as_str()))
            .collect();
        assert_eq!(
            vals,
            [
                ("N", "0"),
                ("T", "1"),
                ("N", "0"),
                ("T", "3"),
                ("N", "0"),
                ("T", "5")
            ],
            "three runs: the first and two resets"
        );
        let mut s = Script::from_pairs(
            "v",
            &pairs(&[
                ("reset_time", "3"),
                ("reset_max", "1"),
                ("event", "var=A, val=1, time=1"),
                ("event", "var=B, val=1, time=5"),
            ]),
            1,
        )
        .unwrap();
        let out = run(&mut s, 0.0, 20.0, &[]);
        let vars: Vec<&str> = out.iter().map(|(_, v, _)| v.as_str()).collect();
        assert_eq!(vars, ["A", "A"], "B lies after the reset time");
    }

    #[test]
    fn pause_forward_reset_and_math() {
        let mut s = Script::from_pairs(
            "v",
            &pairs(&[
                ("paused", "true"),
                ("event", "var=A, val=\"x={2*{3+4}}\", time=10"),
                ("event", "var=B, val=1, time=20"),
            ]),
            1,
        )
        .unwrap();
        let mail = [
            (5.0, "UTS_PAUSE", HValue::Str("false".into())),
            (6.0, "UTS_FORWARD", HValue::Double(8.0)),
            (8.0, "UTS_FORWARD", HValue::Double(0.0)),
        ];
        let out = run(&mut s, 0.0, 12.0, &mail);
        // Paused from the tick at 0 s to the one at 4.75 s (the tick at 5 s reads the
        // unpause first): elapsed at 6 s is 6 − 4.75 + 8 = 9.25, 10 at 6.75 s: A. At 8 s
        // the jump to B.
        assert_eq!(
            out,
            [
                (6.75, "A".to_string(), "x=14".to_string()),
                (8.0, "B".to_string(), "1".to_string())
            ]
        );
        let mut m = "{10/4}".to_string();
        assert!(math_step(&mut m));
        assert_eq!(m, "2.5");
        let mut m = "{-3-4} and {x*2}".to_string();
        assert!(math_step(&mut m));
        assert_eq!(m, "-7 and {x*2}");
        assert!(!math_step(&mut m));
    }

    #[test]
    fn unsupported_and_bad_parameters_are_errors() {
        let e = |k: &str, v: &str| Script::from_pairs("v", &pairs(&[(k, v)]), 1).err();
        assert!(matches!(
            e("rand_pair", "x"),
            Some(TimerScriptError::Unsupported(_))
        ));
        assert!(matches!(
            e("script_atomic", "true"),
            Some(TimerScriptError::Unsupported(_))
        ));
        assert!(matches!(
            e("bogus", "1"),
            Some(TimerScriptError::Unsupported(_))
        ));
        assert!(matches!(
            e("randvar", "varname=X, type=gaussian"),
            Some(TimerScriptError::Unsupported(_))
        ));
        assert!(matches!(
            e("reset_max", "-2"),
            Some(TimerScriptError::BadValue { .. })
        ));
        assert!(matches!(
            e("delay_start", "9:3"),
            Some(TimerScriptError::BadValue { .. })
        ));
        assert!(matches!(
            e("upon_awake", "later"),
            Some(TimerScriptError::BadValue { .. })
        ));
        assert!(e("time_zero", "script_start").is_none());
        assert_eq!(fmt_x(12.3400, 3), "12.34");
        assert_eq!(fmt_x(5.0, 3), "5");
        assert_eq!(fmt_x(-0.0001, 3), "0");
    }
}
