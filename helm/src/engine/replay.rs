//! Replay harness: time-stamped mail scripts in, helm posts out (acceptance 2), and
//! replay of reference pHelmIvP traces with match rates (acceptance 3).
//!
//! **Scripts** ([`parse_script`], [`run_script`]): one event per line, `<t> VAR=VALUE`
//! (value typed `auto`: numeric → double, `"quoted"` → string); `#` lines and blank lines
//! are ignored. The helm ticks every `period` seconds from the first tick time; mail
//! with `t` before a tick's time is delivered at that tick. A closure may add mail after
//! every tick (a kinematic stepper closing the loop in tests). Output lines are
//! `<t> VAR=VALUE` with doubles printed with 5 decimals, like the traces.
//!
//! **Traces** ([`parse_trace`], [`replay_trace`]): the format of
//! `shared/fixtures/traces/README.md`. The replay follows its rule: each `Iterate()`
//! call opens with an `OUT IVPHELM_CPU` line at time s_n; IN/ECHO/ECHO_INIT events with
//! `t < s_n − 4 ms` are fed before ticking at s_n (relayed and batched mail, whose
//! arrival the trace cannot time, by the rules of [`replay_events`]: NODE_REPORTs as the
//! reference's ledger summary counts them); the reference posts of that call are
//! the OUT events in `[s_n, s_{n+1})`. The [`ReplayReport`] gives match rates for the
//! event sequences (IVPHELM_STATE changes, IVPHELM_ALLSTOP, WPT_INDEX, WPT_STAT,
//! endflag variables, IVPHELM_LIFE_EVENT without `time=`, and the others of
//! [`compared_vars`]), each element matched when the same value occurs within one call
//! of the reference's, and the share of the reference's deciding calls whose
//! DESIRED_HEADING (±1°, wrapping) and DESIRED_SPEED (±0.01 m/s) we reproduce.
//!
//! "The same value" is exact, except: numbers in BHV_IPF and WPT_EFF_* that the
//! reference computes from NAV values and times the trace keeps to 5 decimals may
//! differ by 1.5 units of their last printed digit; IVPHELM_SUMMARY times are absolute
//! in the reference (shifted by the header's `# time origin:`), and its CPU-time fields
//! (which a replay cannot measure) are left out of the comparison.

use std::collections::BTreeSet;
use std::fmt;
use std::path::Path;

use super::config::HelmConfig;
use super::posts::{value_text, Post};
use super::{Error, Helm, Mail, Output};
use crate::logic::Value;
use crate::mission::{parse_bhv_file, parse_moos_file, MissionSpec};

/// Delivery margin of the replay rule (README: feed events with t < s_n − 4 ms).
pub const DELIVERY_MARGIN: f64 = 0.004;

/// Margin for re-timed ("late") IN events, whose trace time is only a lower bound of
/// their arrival: one MOOS comms batching window at warp 10 (README: 4 ms wall =
/// 40 ms MOOS).
pub const LATE_MARGIN: f64 = 0.040;

/// Margin for inputs relayed from another community by pShare (m2_berta's shoreside
/// pokes): the README finds relayed mail read best with δ = 50–75 ms.
pub const RELAY_MARGIN: f64 = 0.075;

/// The variables a trace header says were relayed to the vehicle from elsewhere:
/// the `# poke schedule:` line's `(relayed by ... to each vehicle as A, B, C)`.
pub fn relayed_vars(text: &str) -> Vec<String> {
    let Some(line) = text
        .lines()
        .take_while(|l| l.starts_with('#'))
        .find_map(|l| l.strip_prefix("# poke schedule:"))
    else {
        return Vec::new();
    };
    let Some((_, rest)) = line.split_once("relayed by") else {
        return Vec::new();
    };
    let Some((_, list)) = rest.split_once(" as ") else {
        return Vec::new();
    };
    let list = list.split(')').next().unwrap_or("");
    list.split(',')
        .map(str::trim)
        .filter(|v| !v.is_empty() && v.chars().all(|c| c.is_ascii_uppercase() || c == '_'))
        .map(str::to_string)
        .collect()
}

/// The `updates` variables of a mission's spawn templates (m2_berta's
/// `CONTACT_INFO`): the contact manager's spawn requests.
pub fn spawn_update_vars(mission: &MissionSpec) -> Vec<String> {
    let mut v: Vec<String> = mission
        .behaviors
        .iter()
        .filter(|b| b.templating != crate::mission::bhv::Templating::Disallow)
        .filter_map(|b| b.generic.updates.clone())
        .collect();
    v.sort();
    v.dedup();
    v
}

/// The `reps:N` of an `IVPHELM_LEDGER_SUMMARY` (`now:1, reps:278, who:ben`).
fn ledger_reps(v: &Value) -> Option<usize> {
    let Value::Str(s) = v else { return None };
    let rest = s.split("reps:").nth(1)?;
    rest.split(',').next()?.trim().parse().ok()
}

/// The `(var, t)` of every re-timed IN event listed in a trace header
/// (`# late: VAR=value from APP: ... IN event placed at T ...`).
pub fn late_events(text: &str) -> Vec<(String, f64)> {
    let mut out = Vec::new();
    for line in text.lines().take_while(|l| l.starts_with('#')) {
        let Some(rest) = line.strip_prefix("# late: ") else {
            continue;
        };
        let Some((var, _)) = rest.split_once('=') else {
            continue;
        };
        let Some(pos) = rest.find("placed at ") else {
            continue;
        };
        let num: String = rest[pos + 10..]
            .chars()
            .take_while(|c| c.is_ascii_digit() || *c == '.' || *c == '-')
            .collect();
        if let Ok(t) = num.parse::<f64>() {
            out.push((var.trim().to_string(), t));
        }
    }
    out
}

/// One scripted mail event.
#[derive(Debug, Clone, PartialEq)]
pub struct ScriptEvent {
    /// Time, seconds.
    pub t: f64,
    /// Mail.
    pub mail: Mail,
}

/// Why a script line was rejected.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("script line {line}: {msg}")]
pub struct ScriptError {
    /// 1-based line.
    pub line: usize,
    /// What is wrong.
    pub msg: String,
}

/// Parses a `t VAR=VALUE` script.
pub fn parse_script(text: &str) -> Result<Vec<ScriptEvent>, ScriptError> {
    let mut out = Vec::new();
    for (i, raw) in text.lines().enumerate() {
        let line = raw.trim();
        if line.is_empty() || line.starts_with('#') {
            continue;
        }
        let err = |msg: &str| ScriptError {
            line: i + 1,
            msg: msg.to_string(),
        };
        let (t, rest) = line
            .split_once(char::is_whitespace)
            .ok_or_else(|| err("expected `<t> VAR=VALUE`"))?;
        let t: f64 = t
            .parse()
            .ok()
            .filter(|t: &f64| t.is_finite())
            .ok_or_else(|| err("bad time"))?;
        let (var, val) = rest
            .trim()
            .split_once('=')
            .ok_or_else(|| err("expected VAR=VALUE"))?;
        let var = var.trim();
        if var.is_empty() || var.contains(char::is_whitespace) {
            return Err(err("bad variable name"));
        }
        out.push(ScriptEvent {
            t,
            mail: Mail::new(var, Value::auto(val), t),
        });
    }
    out.sort_by(|a, b| a.t.total_cmp(&b.t));
    Ok(out)
}

/// Renders posts as `<t> VAR=VALUE` lines.
pub fn format_posts(t: f64, posts: &[Post], out: &mut String) {
    for p in posts {
        out.push_str(&format!("{t:.2} {}={}\n", p.var, value_text(&p.value)));
    }
}

/// Runs a script: ticks at `start, start+period, ...` up to `end`, delivering due
/// events, and calls `feedback(t, output)` after each tick for extra mail (delivered at
/// the next tick). Returns every tick's time and output.
pub fn run_script(
    helm: &mut Helm,
    events: &[ScriptEvent],
    start: f64,
    period: f64,
    end: f64,
    feedback: &mut dyn FnMut(f64, &Output) -> Vec<Mail>,
) -> Vec<(f64, Output)> {
    let mut outs = Vec::new();
    if !start.is_finite() || !end.is_finite() {
        return outs;
    }
    let mut next = 0;
    let mut extra: Vec<Mail> = Vec::new();
    let period = if period.is_finite() && period > 0.0 {
        period
    } else {
        0.25
    };
    let mut k: u64 = 0;
    loop {
        let t = start + period * k as f64;
        if t > end {
            break;
        }
        let mut mail = std::mem::take(&mut extra);
        while next < events.len() && events[next].t < t {
            mail.push(events[next].mail.clone());
            next += 1;
        }
        let out = helm.tick(t, &mail);
        extra = feedback(t, &out);
        outs.push((t, out));
        k += 1;
    }
    outs
}

/// Kind of a trace event.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum TraceKind {
    /// Mail from another process.
    In,
    /// The DB's copy of a helm post.
    Echo,
    /// Same for an `initialize` post.
    EchoInit,
    /// `IVPHELM_ITER = n`.
    Iter,
    /// A helm post.
    Out,
}

/// One trace line.
#[derive(Debug, Clone, PartialEq)]
pub struct TraceEvent {
    /// Time.
    pub t: f64,
    /// Kind.
    pub kind: TraceKind,
    /// Variable (`IVPHELM_ITER` for ITER lines).
    pub var: String,
    /// Value (doubles per the type rule).
    pub value: Value,
}

/// A value is a double iff it matches `^-?[0-9]+\.[0-9]{5}$` (README type rule).
pub fn trace_value(s: &str) -> Value {
    let b = s.as_bytes();
    let digits = |x: &[u8]| !x.is_empty() && x.iter().all(u8::is_ascii_digit);
    let body = s.strip_prefix('-').unwrap_or(s);
    if let Some((a, f)) = body.split_once('.') {
        if digits(a.as_bytes()) && f.len() == 5 && digits(f.as_bytes()) && !b.is_empty() {
            if let Ok(d) = s.parse::<f64>() {
                return Value::Double(d);
            }
        }
    }
    Value::Str(s.to_string())
}

/// Parses a trace (header lines skipped; malformed lines skipped and counted).
pub fn parse_trace(text: &str) -> (Vec<TraceEvent>, usize) {
    let mut out = Vec::new();
    let mut bad = 0;
    for line in text.lines() {
        if line.starts_with('#') || line.trim().is_empty() {
            continue;
        }
        let mut it = line.splitn(3, ' ');
        let (Some(t), Some(kind), Some(rest)) = (it.next(), it.next(), it.next()) else {
            bad += 1;
            continue;
        };
        let Ok(t) = t.parse::<f64>() else {
            bad += 1;
            continue;
        };
        let kind = match kind {
            "IN" => TraceKind::In,
            "ECHO" => TraceKind::Echo,
            "ECHO_INIT" => TraceKind::EchoInit,
            "ITER" => TraceKind::Iter,
            "OUT" => TraceKind::Out,
            _ => {
                bad += 1;
                continue;
            }
        };
        let (var, value) = if kind == TraceKind::Iter {
            ("IVPHELM_ITER".to_string(), trace_value(rest.trim()))
        } else {
            match rest.split_once(' ') {
                Some((v, val)) => (v.to_string(), trace_value(val)),
                None => (rest.to_string(), Value::Str(String::new())),
            }
        };
        out.push(TraceEvent {
            t,
            kind,
            var,
            value,
        });
    }
    (out, bad)
}

/// Match statistics of one event variable.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct EventMatch {
    /// Variable.
    pub var: String,
    /// Elements in the reference sequence.
    pub reference: usize,
    /// Elements in ours.
    pub ours: usize,
    /// Reference elements matched by one of ours (same value, within one call).
    pub matched: usize,
}

impl EventMatch {
    /// matched / max(reference, ours), 1 when both are empty.
    pub fn rate(&self) -> f64 {
        let n = self.reference.max(self.ours);
        if n == 0 {
            1.0
        } else {
            self.matched as f64 / n as f64
        }
    }
}

/// Outcome of a trace replay.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct ReplayReport {
    /// `Iterate()` calls replayed.
    pub calls: usize,
    /// Reference deciding calls (with an ITER).
    pub deciding: usize,
    /// Our deciding calls.
    pub our_deciding: usize,
    /// Reference deciding calls with DESIRED_HEADING that we matched within 1°.
    pub heading_ok: usize,
    /// Reference deciding calls with a DESIRED_HEADING post.
    pub heading_total: usize,
    /// Same for DESIRED_SPEED within 0.01 m/s.
    pub speed_ok: usize,
    /// Reference deciding calls with a DESIRED_SPEED post.
    pub speed_total: usize,
    /// Event sequences.
    pub events: Vec<EventMatch>,
    /// First mismatches, for diagnosis.
    pub mismatches: Vec<String>,
}

impl ReplayReport {
    /// Share of heading matches.
    pub fn heading_rate(&self) -> f64 {
        ratio(self.heading_ok, self.heading_total)
    }
    /// Share of speed matches.
    pub fn speed_rate(&self) -> f64 {
        ratio(self.speed_ok, self.speed_total)
    }
    /// The lowest event-sequence rate.
    pub fn min_event_rate(&self) -> f64 {
        self.events.iter().map(EventMatch::rate).fold(1.0, f64::min)
    }
}

fn ratio(a: usize, b: usize) -> f64 {
    if b == 0 {
        1.0
    } else {
        a as f64 / b as f64
    }
}

impl fmt::Display for ReplayReport {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        writeln!(
            f,
            "calls {}  deciding: reference {} ours {}",
            self.calls, self.deciding, self.our_deciding
        )?;
        writeln!(
            f,
            "DESIRED_HEADING ±1°:      {}/{} ({:.2}%)",
            self.heading_ok,
            self.heading_total,
            100.0 * self.heading_rate()
        )?;
        writeln!(
            f,
            "DESIRED_SPEED ±0.01 m/s:  {}/{} ({:.2}%)",
            self.speed_ok,
            self.speed_total,
            100.0 * self.speed_rate()
        )?;
        for e in &self.events {
            writeln!(
                f,
                "{:<22} reference {:>4} ours {:>4} matched {:>4} ({:.1}%)",
                e.var,
                e.reference,
                e.ours,
                e.matched,
                100.0 * e.rate()
            )?;
        }
        for m in &self.mismatches {
            writeln!(f, "  mismatch: {m}")?;
        }
        Ok(())
    }
}

fn angle_close(a: f64, b: f64, tol: f64) -> bool {
    let d = (a - b).rem_euclid(360.0);
    d.min(360.0 - d) <= tol + 1e-9
}

fn strip_time(s: &str) -> String {
    s.split(',')
        .filter(|p| !p.trim_start().starts_with("time="))
        .collect::<Vec<_>>()
        .join(",")
}

/// Matches sequence `ours` against `reference` (elements: call index, value text).
fn match_seq(
    var: &str,
    reference: &[(usize, String)],
    ours: &[(usize, String)],
    same: &dyn Fn(&str, &str) -> bool,
    mism: &mut Vec<String>,
) -> EventMatch {
    let mut used = vec![false; ours.len()];
    let mut matched = 0;
    let mut start = 0;
    for (ci, v) in reference {
        let mut found = None;
        for (j, (cj, w)) in ours.iter().enumerate().skip(start) {
            if used[j] {
                continue;
            }
            if *cj + 1 < *ci {
                continue;
            }
            if *cj > ci + 1 {
                break;
            }
            if same(v, w) {
                found = Some(j);
                break;
            }
        }
        match found {
            Some(j) => {
                used[j] = true;
                matched += 1;
                start = j;
            }
            None => {
                if mism.len() < 20 {
                    mism.push(format!(
                        "{var}: reference `{v}` at call {ci} not reproduced"
                    ));
                }
            }
        }
    }
    for (j, (cj, w)) in ours.iter().enumerate() {
        if !used[j] && mism.len() < 20 {
            mism.push(format!("{var}: extra `{w}` at call {cj}"));
        }
    }
    EventMatch {
        var: var.to_string(),
        reference: reference.len(),
        ours: ours.len(),
        matched,
    }
}

/// The MOOS time of trace time 0, from the header line
/// `# time origin: t = MOOS time - LOGSTART (<origin>, ...`.
pub fn time_origin(text: &str) -> Option<f64> {
    let line = text
        .lines()
        .take_while(|l| l.starts_with('#'))
        .find_map(|l| l.strip_prefix("# time origin:"))?;
    let inner = line.split_once('(')?.1;
    let num: String = inner
        .chars()
        .take_while(|c| c.is_ascii_digit() || *c == '.' || *c == '-')
        .collect();
    num.parse().ok()
}

/// Whether our post `o` reproduces the reference's `r` of variable `var`. Most
/// variables must match exactly. Numbers the reference computes from NAV values or
/// times that the trace keeps to 5 decimals only (BHV_IPF pieces, WPT_EFF_* ratios) may
/// differ in their last printed digit; IVPHELM_SUMMARY times are absolute in the
/// reference (`time_origin` + ours) and printed with 2 decimals.
fn post_matches(var: &str, r: &str, o: &str, time_origin: f64) -> bool {
    if r == o {
        return true;
    }
    match var {
        "BHV_IPF" => tokens_close(r, o),
        v if v.starts_with("WPT_EFF_") => tokens_close(r, o),
        "IVPHELM_SUMMARY" => summary_close(r, o, time_origin),
        _ => false,
    }
}

/// Splits `s` into tokens at the separators of helm reports (`,:;$=`), keeping them.
fn report_tokens(s: &str) -> Vec<&str> {
    let mut out = Vec::new();
    let mut start = 0;
    for (i, c) in s.char_indices() {
        if matches!(c, ',' | ':' | ';' | '$' | '=') {
            if start < i {
                out.push(&s[start..i]);
            }
            out.push(&s[i..i + 1]);
            start = i + 1;
        }
    }
    if start < s.len() {
        out.push(&s[start..]);
    }
    out
}

/// Decimal places of a number as printed.
fn decimals(s: &str) -> i32 {
    s.split_once('.').map_or(0, |(_, f)| f.len() as i32)
}

/// Token by token equal, except that decimal numbers may differ by up to 1.5 units of
/// their last printed place.
fn tokens_close(r: &str, o: &str) -> bool {
    let (a, b) = (report_tokens(r), report_tokens(o));
    a.len() == b.len()
        && a.iter().zip(&b).all(|(x, y)| {
            if x == y {
                return true;
            }
            if !x.contains('.') && !y.contains('.') {
                return false;
            }
            match (x.parse::<f64>(), y.parse::<f64>()) {
                (Ok(p), Ok(q)) => {
                    let tol = 1.5 * 10f64.powi(-decimals(x).max(decimals(y)));
                    (p - q).abs() <= tol
                }
                _ => false,
            }
        })
}

/// The IVPHELM_SUMMARY fields that report measured CPU time, which a replay cannot
/// reproduce (the replay's helm measures nothing, so they stay 0.00).
const TIMING_FIELDS: &[&str] = &[
    "solve_time=",
    "create_time=",
    "max_create_time=",
    "max_solve_time=",
    "max_loop_time=",
    "loop_time=",
];

/// IVPHELM_SUMMARY: equal field by field, with `utc_time` and the entry times of the
/// behaviour lists shifted by `origin` and compared within 0.011 s (2 decimals). The
/// timing fields and the CPU time of active behaviours are not compared.
fn summary_close<'a>(r: &'a str, o: &'a str, origin: f64) -> bool {
    let time_ok = |x: &str, y: &str| match (x.parse::<f64>(), y.parse::<f64>()) {
        (Ok(p), Ok(q)) => (p - (q + origin)).abs() <= 0.011,
        _ => false,
    };
    let fields = |s: &'a str| -> Vec<&'a str> {
        s.split(',')
            .filter(|f| !TIMING_FIELDS.iter().any(|t| f.starts_with(t)))
            .collect()
    };
    let (fa, fb) = (fields(r), fields(o));
    fa.len() == fb.len()
        && fa.iter().zip(&fb).all(|(x, y)| {
            if x == y {
                return true;
            }
            let (Some((kx, vx)), Some((ky, vy))) = (x.split_once('='), y.split_once('=')) else {
                return false;
            };
            if kx != ky {
                return false;
            }
            if kx == "utc_time" {
                return time_ok(vx, vy);
            }
            if !kx.ends_with("_bhvs") {
                return false;
            }
            let (ea, eb): (Vec<&str>, Vec<&str>) =
                (vx.split(':').collect(), vy.split(':').collect());
            ea.len() == eb.len()
                && ea.iter().zip(&eb).all(|(p, q)| {
                    let (pa, pb): (Vec<&str>, Vec<&str>) =
                        (p.split('$').collect(), q.split('$').collect());
                    pa.len() == pb.len()
                        && pa.iter().zip(&pb).enumerate().all(|(i, (u, w))| {
                            // 1: time entered; 4 (active entries): CPU time.
                            u == w || (i == 1 && time_ok(u, w)) || (i == 4 && kx == "active_bhvs")
                        })
                })
        })
}

/// Variables posted only from inside an `Iterate()` call (never at startup).
const ITERATE_VARS: &[&str] = &[
    "PHELMIVP_STATUS",
    "MOOS_DEBUG",
    "IVPHELM_ALLSTOP",
    "DESIRED_SPEED",
    "DESIRED_HEADING",
    "APPCAST",
];

/// When pLogger connected after the helm (s3_charlie), the helm's first `Iterate()`
/// call has no logged IVPHELM_CPU line, but its posts are in the trace before the first
/// one. Returns the index of that call's first post, which then opens a call of its own.
fn unlogged_first_call(events: &[TraceEvent], first_open: Option<usize>) -> Option<usize> {
    let end = first_open.unwrap_or(events.len());
    events[..end]
        .iter()
        .position(|e| e.kind == TraceKind::Out && ITERATE_VARS.contains(&e.var.as_str()))
}

/// Replays a parsed trace through `helm`. `event_vars` are the variables whose post
/// sequences are compared (besides IVPHELM_STATE changes and IVPHELM_LIFE_EVENT).
///
/// `time_origin` is the MOOS time of trace time 0 (see [`time_origin`]): the reference's
/// IVPHELM_SUMMARY reports absolute times, ours the trace's.
///
/// Relayed inputs, whose arrival the trace cannot time (README "How ambiguous the
/// inputs are"): the `relayed` variables are fed with [`RELAY_MARGIN`] instead of
/// [`DELIVERY_MARGIN`]; `NODE_REPORT`s are fed, in order, as many as the reference's
/// `IVPHELM_LEDGER_SUMMARY` of the call says it had processed (`reps:N`, the README's
/// observable of which reports an iteration read), and by the ordinary rule in calls
/// without one. The `batched` variables (the contact manager's spawn requests, see
/// [`spawn_update_vars`]) are fed with [`LATE_MARGIN`], one comms batching window:
/// in m2_berta a `CONTACT_INFO` posted 34.8 ms before a call was not read by it and
/// one posted 40.2 ms before was (all 12 spawns of both traces fit this window).
pub fn replay_events(
    helm: &mut Helm,
    events: &[TraceEvent],
    late: &[(String, f64)],
    relayed: &[String],
    batched: &[String],
    event_vars: &[String],
    time_origin: f64,
) -> ReplayReport {
    let opens: Vec<usize> = events
        .iter()
        .enumerate()
        .filter(|(_, e)| e.kind == TraceKind::Out && e.var == "IVPHELM_CPU")
        .map(|(i, _)| i)
        .collect();
    let mut opens = opens;
    if let Some(i) = unlogged_first_call(events, opens.first().copied()) {
        opens.insert(0, i);
    }
    let mut report = ReplayReport::default();
    // Startup at the helm's first static post.
    let start_t = events
        .iter()
        .find(|e| {
            e.kind == TraceKind::Out && (e.var == "IVPHELM_DOMAIN" || e.var == "PHELMIVP_PID")
        })
        .map(|e| e.t)
        .or_else(|| opens.first().map(|&i| events[i].t))
        .unwrap_or(0.0);
    let _ = helm.startup(start_t);
    let mut seq_vars: Vec<String> = vec!["IVPHELM_STATE".into(), "IVPHELM_ALLSTOP".into()];
    for v in event_vars {
        if !seq_vars.contains(v) {
            seq_vars.push(v.clone());
        }
    }
    seq_vars.push("IVPHELM_LIFE_EVENT".into());
    let mut refs: Vec<Vec<(usize, String)>> = vec![Vec::new(); seq_vars.len()];
    let mut ours: Vec<Vec<(usize, String)>> = vec![Vec::new(); seq_vars.len()];
    let mut last_state = [String::new(), String::new()];
    let mut fed = 0;
    let mut pending: Vec<&TraceEvent> = Vec::new();
    let is_report = |e: &TraceEvent| e.kind == TraceKind::In && e.var == "NODE_REPORT";
    let reports: Vec<usize> = (0..events.len())
        .filter(|&i| is_report(&events[i]))
        .collect();
    let calibrate = events
        .iter()
        .any(|e| e.kind == TraceKind::Out && e.var == "IVPHELM_LEDGER_SUMMARY");
    let mut reports_fed = 0;
    let mut relay_pending: Vec<&TraceEvent> = Vec::new();
    for (ci, &oi) in opens.iter().enumerate() {
        let s_n = events[oi].t;
        let end_i = opens.get(ci + 1).copied().unwrap_or(events.len());
        let mut mail = Vec::new();
        let mut held: Vec<&TraceEvent> = Vec::new();
        for e in std::mem::take(&mut relay_pending) {
            if e.t < s_n - RELAY_MARGIN {
                held.push(e);
            } else {
                relay_pending.push(e);
            }
        }
        // Re-timed events not yet due are held back, keeping their order.
        for e in std::mem::take(&mut pending) {
            if e.t < s_n - LATE_MARGIN {
                held.push(e);
            } else {
                pending.push(e);
            }
        }
        while fed < events.len() && events[fed].t < s_n - DELIVERY_MARGIN {
            let e = &events[fed];
            fed += 1;
            if calibrate && is_report(e) {
                continue;
            }
            if e.kind == TraceKind::In && relayed.contains(&e.var) && e.t >= s_n - RELAY_MARGIN {
                relay_pending.push(e);
                continue;
            }
            if e.kind == TraceKind::In && batched.contains(&e.var) && e.t >= s_n - LATE_MARGIN {
                pending.push(e);
                continue;
            }
            let is_late = e.kind == TraceKind::In
                && late
                    .iter()
                    .any(|(v, t)| *v == e.var && (*t - e.t).abs() < 1e-6);
            if is_late && e.t >= s_n - LATE_MARGIN {
                pending.push(e);
                continue;
            }
            held.push(e);
        }
        if calibrate {
            let target = events[oi..end_i]
                .iter()
                .find(|e| e.kind == TraceKind::Out && e.var == "IVPHELM_LEDGER_SUMMARY")
                .and_then(|e| ledger_reps(&e.value))
                .unwrap_or_else(|| {
                    reports
                        .iter()
                        .filter(|&&i| events[i].t < s_n - DELIVERY_MARGIN)
                        .count()
                });
            while reports_fed < target.min(reports.len()) && events[reports[reports_fed]].t < s_n {
                held.push(&events[reports[reports_fed]]);
                reports_fed += 1;
            }
        }
        for e in held {
            match e.kind {
                TraceKind::In => mail.push(Mail {
                    var: e.var.clone(),
                    value: e.value.clone(),
                    src: "other".into(),
                    src_aux: String::new(),
                    time: e.t,
                }),
                TraceKind::Echo | TraceKind::EchoInit => mail.push(Mail {
                    var: e.var.clone(),
                    value: e.value.clone(),
                    src: "pHelmIvP".into(),
                    src_aux: if e.kind == TraceKind::EchoInit {
                        "HELM_VAR_INIT".into()
                    } else {
                        String::new()
                    },
                    time: e.t,
                }),
                _ => {}
            }
        }
        let out = helm.tick(s_n, &mail);
        report.calls += 1;
        if out.iteration.is_some() {
            report.our_deciding += 1;
        }
        // Reference posts of this call: OUT events in [s_n, s_{n+1}).
        let ref_posts: Vec<&TraceEvent> = events[oi..end_i]
            .iter()
            .filter(|e| e.kind == TraceKind::Out || e.kind == TraceKind::Iter)
            .collect();
        let deciding = ref_posts.iter().any(|e| e.kind == TraceKind::Iter);
        if deciding {
            report.deciding += 1;
        }
        let find_ref = |var: &str| {
            ref_posts
                .iter()
                .filter(|e| e.kind == TraceKind::Out && e.var == var)
                .filter_map(|e| match e.value {
                    Value::Double(d) => Some(d),
                    _ => None,
                })
                .next_back()
        };
        let find_ours = |var: &str| {
            out.posts
                .iter()
                .filter(|p| p.var == var)
                .filter_map(|p| match p.value {
                    Value::Double(d) => Some(d),
                    _ => None,
                })
                .next_back()
        };
        if deciding {
            if let Some(h) = find_ref("DESIRED_HEADING") {
                report.heading_total += 1;
                match find_ours("DESIRED_HEADING") {
                    Some(o) if angle_close(h, o, 1.0) => report.heading_ok += 1,
                    o => {
                        if report.mismatches.len() < 20 {
                            report.mismatches.push(format!(
                                "DESIRED_HEADING at call {ci} (t={s_n:.2}): reference {h}, ours {o:?}"
                            ));
                        }
                    }
                }
            }
            if let Some(s) = find_ref("DESIRED_SPEED") {
                report.speed_total += 1;
                match find_ours("DESIRED_SPEED") {
                    Some(o) if (o - s).abs() <= 0.01 + 1e-9 => report.speed_ok += 1,
                    o => {
                        if report.mismatches.len() < 20 {
                            report.mismatches.push(format!(
                                "DESIRED_SPEED at call {ci} (t={s_n:.2}): reference {s}, ours {o:?}"
                            ));
                        }
                    }
                }
            }
        }
        for (k, var) in seq_vars.iter().enumerate() {
            let norm = |v: &Value| {
                let t = value_text(v);
                if var == "IVPHELM_LIFE_EVENT" {
                    strip_time(&t)
                } else {
                    t
                }
            };
            let rv: Vec<String> = ref_posts
                .iter()
                .filter(|e| e.kind == TraceKind::Out && &e.var == var)
                .map(|e| norm(&e.value))
                .collect();
            let ov: Vec<String> = out
                .posts
                .iter()
                .filter(|p| &p.var == var)
                .map(|p| norm(&p.value))
                .collect();
            if k == 0 {
                // IVPHELM_STATE: compare changes only.
                for (slot, vals, dst) in [(0usize, &rv, &mut refs[0]), (1, &ov, &mut ours[0])] {
                    for v in vals {
                        if *v != last_state[slot] {
                            last_state[slot] = v.clone();
                            dst.push((ci, v.clone()));
                        }
                    }
                }
            } else {
                refs[k].extend(rv.into_iter().map(|v| (ci, v)));
                ours[k].extend(ov.into_iter().map(|v| (ci, v)));
            }
        }
    }
    let mut mism = Vec::new();
    for (k, var) in seq_vars.iter().enumerate() {
        let same = |r: &str, o: &str| post_matches(var, r, o, time_origin);
        report
            .events
            .push(match_seq(var, &refs[k], &ours[k], &same, &mut mism));
    }
    report.mismatches.extend(mism);
    report
}

/// Endflag variables of a mission (compared as event sequences).
pub fn endflag_vars(mission: &MissionSpec) -> Vec<String> {
    let mut set = BTreeSet::new();
    for b in &mission.behaviors {
        for f in &b.generic.endflags {
            set.insert(f.var.clone());
        }
    }
    set.into_iter().collect()
}

/// The variables whose post sequences a trace replay compares: WPT_INDEX, WPT_STAT,
/// IVPHELM_BHV_ACTIVE, BHV_WARNING, BHV_ERROR, IVPHELM_LEDGER_SUMMARY, IVPHELM_REGISTER,
/// BHV_IPF, the WPT_EFF_* reports, IVPHELM_TOTAL_PCS_FORMED/CACHED, IVPHELM_SUMMARY
/// (some with tolerances, see the module doc), then the endflag variables, then
/// every other variable the mission writes (flags of all kinds, mode variables,
/// initialize).
pub fn compared_vars(mission: &MissionSpec) -> Vec<String> {
    let mut v: Vec<String> = [
        "WPT_INDEX",
        "WPT_STAT",
        "IVPHELM_BHV_ACTIVE",
        "BHV_WARNING",
        "BHV_ERROR",
        "IVPHELM_LEDGER_SUMMARY",
        "IVPHELM_REGISTER",
        "BHV_IPF",
        "WPT_EFF_SUMM_LEG",
        "WPT_EFF_SUMM_ALL",
        "WPT_EFF_DIST_ALL",
        "WPT_EFF_TIME_ALL",
        "WPT_EFF_DIST_LEG",
        "WPT_EFF_TIME_LEG",
        "IVPHELM_TOTAL_PCS_FORMED",
        "IVPHELM_TOTAL_PCS_CACHED",
        "IVPHELM_SUMMARY",
    ]
    .iter()
    .map(|s| s.to_string())
    .collect();
    for x in endflag_vars(mission)
        .into_iter()
        .chain(crate::mission::summarize(mission).writes)
    {
        if !v.contains(&x) {
            v.push(x);
        }
    }
    v
}

/// Loads a mission from its `.moos` file: the pHelmIvP block gives the config (ownship
/// = `Community`), its `behaviors` files (relative to the `.moos` file) the mission.
pub fn load_mission(moos_path: &Path) -> Result<(HelmConfig, MissionSpec), Error> {
    let moos = parse_moos_file(moos_path)?;
    let ownship = moos.community().unwrap_or("").to_string();
    let block = moos
        .block("pHelmIvP")
        .ok_or_else(|| Error::Config("no ProcessConfig = pHelmIvP block".into()))?;
    let cfg = HelmConfig::from_process_config(&ownship, block);
    let dir = moos_path.parent().unwrap_or(Path::new("."));
    let mut mission = MissionSpec::default();
    for f in &cfg.behavior_files {
        mission.extend(parse_bhv_file(&dir.join(f))?);
    }
    Ok((cfg, mission))
}

/// Replays trace file `trace` against the mission of `.moos` file `moos`: the entry
/// point behind `backseat replay TRACE`.
pub fn replay_trace(trace: &Path, moos: &Path) -> Result<ReplayReport, Error> {
    let text = std::fs::read_to_string(trace)
        .map_err(|e| Error::Config(format!("{}: {e}", trace.display())))?;
    let (cfg, mission) = load_mission(moos)?;
    let vars = compared_vars(&mission);
    let batched = spawn_update_vars(&mission);
    let mut helm = Helm::new(cfg, mission)?;
    let (events, _) = parse_trace(&text);
    let late = late_events(&text);
    let relayed = relayed_vars(&text);
    let origin = time_origin(&text).unwrap_or(0.0);
    Ok(replay_events(
        &mut helm, &events, &late, &relayed, &batched, &vars, origin,
    ))
}

/// The `.moos` file a trace was made from, located beside the traces: the header line
/// `# mission: ivp/missions/<name>: <file>.moos + ...` names it, and it is looked up as
/// `<trace dir>/../missions/<name>/<file>.moos` (the layout of `shared/fixtures`).
pub fn mission_of_trace(trace: &Path, text: &str) -> Option<std::path::PathBuf> {
    let line = text
        .lines()
        .take_while(|l| l.starts_with('#'))
        .find_map(|l| l.strip_prefix("# mission: "))?;
    let (dir, files) = line.split_once(": ")?;
    let name = dir.trim().rsplit('/').next()?;
    let moos = files
        .split('+')
        .map(str::trim)
        .find(|f| f.ends_with(".moos"))?;
    let base = trace.parent()?.parent()?;
    Some(base.join("missions").join(name).join(moos))
}

/// Replays `trace` against the mission named in its header (see [`mission_of_trace`]):
/// `backseat replay TRACE`.
pub fn replay_trace_auto(trace: &Path) -> Result<ReplayReport, Error> {
    let text = std::fs::read_to_string(trace)
        .map_err(|e| Error::Config(format!("{}: {e}", trace.display())))?;
    let moos = mission_of_trace(trace, &text)
        .ok_or_else(|| Error::Config(format!("{}: no `# mission:` header", trace.display())))?;
    replay_trace(trace, &moos)
}

#[cfg(test)]
mod tests {
    #[test]
    fn finds_mission_from_header() {
        let text = "# mission: ivp/missions/s1_alpha: alpha.moos + alpha.bhv\n1.0 IN X 1.00000\n";
        let p = mission_of_trace(Path::new("/x/fixtures/traces/s1_alpha.trace"), text).unwrap();
        assert_eq!(p, Path::new("/x/fixtures/missions/s1_alpha/alpha.moos"));
        assert!(mission_of_trace(Path::new("/a/b/t.trace"), "1 IN X 1\n").is_none());
    }

    use super::*;

    #[test]
    fn script_parses_and_types() {
        let ev = parse_script("# c\n1.5 DEPLOY=true\n0.5 X=3\n2 S=\"7\"\n").unwrap();
        assert_eq!(ev.len(), 3);
        assert_eq!(ev[0].mail.value, Value::Double(3.0));
        assert_eq!(ev[1].mail.value, Value::Str("true".into()));
        assert_eq!(ev[2].mail.value, Value::Str("7".into()));
        assert!(parse_script("x Y=1").is_err());
        assert!(parse_script("1 Y").is_err());
    }

    #[test]
    fn trace_type_rule() {
        assert_eq!(trace_value("1.00000"), Value::Double(1.0));
        assert_eq!(trace_value("-20.28072"), Value::Double(-20.28072));
        assert_eq!(trace_value("1.0000"), Value::Str("1.0000".into()));
        assert_eq!(trace_value("true"), Value::Str("true".into()));
        let (ev, bad) = parse_trace("# h\n1.0 IN X 2.00000\n1.1 ITER 3\n1.2 OUT S \nbogus\n");
        assert_eq!(bad, 1);
        assert_eq!(ev.len(), 3);
        assert_eq!(ev[2].value, Value::Str(String::new()));
    }

    use proptest::prelude::*;

    proptest! {
        #[test]
        fn text_decoders_never_panic(text in "\\PC{0,300}", lines in prop::collection::vec("[ -~]{0,60}", 0..8)) {
            let joined = lines.join("\n");
            for t in [text.as_str(), joined.as_str()] {
                let _ = parse_script(t);
                let _ = parse_trace(t);
                let _ = late_events(t);
                let _ = relayed_vars(t);
                let _ = ledger_reps(&Value::Str(t.to_string()));
                let _ = mission_of_trace(Path::new("/a/b/c.trace"), t);
                let _ = trace_value(t);
            }
        }

        #[test]
        fn script_round_trip(
            ev in prop::collection::vec(("[A-Z][A-Z_]{0,8}", -1000i32..1000, "[a-z]{1,6}", any::<bool>()), 1..10)
        ) {
            let mut text = String::new();
            let mut want = Vec::new();
            for (i, (var, n, s, numeric)) in ev.iter().enumerate() {
                let value = if *numeric {
                    Value::Double(f64::from(*n) / 4.0)
                } else {
                    Value::Str(s.clone())
                };
                let t = i as f64 * 0.25;
                format_posts(t, &[Post::new(var, value.clone())], &mut text);
                want.push((var.clone(), value, t));
            }
            let got = parse_script(&text).unwrap();
            let got: Vec<(String, Value, f64)> =
                got.into_iter().map(|e| (e.mail.var, e.mail.value, e.t)).collect();
            prop_assert_eq!(got, want);
        }
    }

    #[test]
    fn relayed_vars_and_ledger_reps_from_the_header() {
        let text = "# poke schedule: shoreside uPokeDB DEPLOY_ALL=true after X (relayed by \
                    uFldShoreBroker/pShare to each vehicle as DEPLOY, MOOS_MANUAL_OVERRIDE, AVOID); run\n\
                    1.0 IN X 1.00000\n";
        assert_eq!(
            relayed_vars(text),
            ["DEPLOY", "MOOS_MANUAL_OVERRIDE", "AVOID"]
        );
        assert!(relayed_vars("# poke schedule: uPokeDB DEPLOY=true\n").is_empty());
        let v = Value::Str("now:1, reps:278, who:ben".into());
        assert_eq!(ledger_reps(&v), Some(278));
        assert_eq!(ledger_reps(&Value::Str("now:1".into())), None);
    }

    #[test]
    fn angle_tolerance_wraps() {
        assert!(angle_close(359.5, 0.2, 1.0));
        assert!(!angle_close(10.0, 12.0, 1.0));
    }
}
