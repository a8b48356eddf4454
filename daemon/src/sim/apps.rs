//! The applications `backseat sim` starts on a vehicle's bus, each a thin adapter that
//! turns bus mail into calls of a pure core and the core's output into bus writes
//! (spec §4.11–§4.12, §9.6, §11):
//!
//! * [`SimApp`]: uSimMarineV22 / uSimMarine over [`VehicleModel`] (`NAV_*` out).
//! * [`PidApp`]: pMarinePIDV22 / pMarinePID over [`MarinePid`] (`DESIRED_RUDDER/THRUST`).
//! * [`NodeReporterApp`]: pNodeReporter over [`NodeReporter`] (`NODE_REPORT_LOCAL`).
//! * [`HelmApp`]: pHelmIvP over any [`HelmCore`]. The helm engine implements it; so does
//!   [`ScriptedHelm`], a fixed `DESIRED_HEADING/SPEED` schedule used to exercise the
//!   loop without a helm.
//! * [`TimerScriptApp`]: a uTimerScript subset (timed `event = var=..,val=..,time=..`
//!   posts, optionally gated by a `condition`), used by missions for mid-run changes.
//!
//! Each app is ticked by the [`runner`](super::runner) at its `AppTick` in simulated time:
//! a tick reads all queued mail (MOOS `OnNewMail`), then iterates (MOOS `Iterate`).

use std::collections::BTreeSet;
use std::sync::Arc;
use std::time::Duration;

use backseat_helm::logic::{Condition, Value as HValue, VarLookup};

use crate::bus::{Client, Value, Var};
use crate::clock::Timestamp;
use crate::control::{MailValue, MarinePid, PidInput, PostValue};
use crate::node_reporter::NodeReporter;
use crate::vehicle::{NavNames, VehicleModel};

/// One application ticked by the runner.
pub trait App: Send {
    /// Process name (the source of its posts).
    fn name(&self) -> &str;
    /// Time between ticks (1 / AppTick).
    fn period(&self) -> Duration;
    /// Read mail and iterate at `now`.
    fn tick(&mut self, now: Timestamp);
}

/// The period of an `AppTick` (Hz); non-positive or absurd values fall back to 4 Hz, as
/// MOOS apps default to.
pub fn app_period(apptick: Option<f64>) -> Duration {
    let hz = apptick.filter(|h| h.is_finite() && *h > 0.0 && *h <= 1000.0);
    Duration::from_nanos((1e9 / hz.unwrap_or(4.0)).round() as u64)
}

fn mail_value(v: &Value) -> Option<MailValue<'_>> {
    match v {
        Value::Double(d) => Some(MailValue::Num(*d)),
        Value::String(s) => Some(MailValue::Str(s)),
        Value::Binary(_) => None,
    }
}

/// Publishes a batch as `client`, logging (not failing on) rejected writes.
fn post_many(client: &Client, batch: impl IntoIterator<Item = Var>) {
    for e in client.publish_many(batch) {
        tracing::debug!(app = client.name(), error = %e, "post rejected");
    }
}

fn post(client: &Client, name: &str, value: Value, aux: &str, now: Timestamp) {
    let mut v = Var::new(name, value, "", now);
    v.source_aux = aux.to_string();
    if let Err(e) = client.publish(v) {
        tracing::debug!(app = client.name(), error = %e, "post rejected");
    }
}

/// What every app on a bus client has: its process name, the client, its tick period
/// and the buffer its mail is drained into (kept from tick to tick).
pub struct AppIo {
    name: String,
    client: Client,
    period: Duration,
    mail: Vec<Arc<Var>>,
}

impl AppIo {
    /// `name` on `client`, ticking every `period`, subscribed to every write of `vars`.
    pub fn new<S: AsRef<str>>(
        name: &str,
        client: Client,
        period: Duration,
        vars: impl IntoIterator<Item = S>,
    ) -> Self {
        for v in vars {
            client.subscribe(v.as_ref(), Duration::ZERO);
        }
        AppIo {
            name: name.to_string(),
            client,
            period,
            mail: Vec::new(),
        }
    }

    /// The process name.
    pub fn name(&self) -> &str {
        &self.name
    }

    /// The tick period.
    pub fn period(&self) -> Duration {
        self.period
    }

    /// Takes the mail queued since the last call, in arrival order.
    fn drain(&mut self) -> &[Arc<Var>] {
        self.mail.clear();
        self.client.try_recv_many(&mut self.mail, usize::MAX);
        &self.mail
    }
}

/// The variables uSimMarineV22 reads.
pub const SIM_INPUTS: &[&str] = &[
    "DESIRED_THRUST",
    "DESIRED_RUDDER",
    "DESIRED_ELEVATOR",
    "DESIRED_THRUST_L",
    "DESIRED_THRUST_R",
    "DRIFT_X",
    "DRIFT_Y",
    "CURRENT_X",
    "CURRENT_Y",
    "DRIFT_VECTOR",
    "DRIFT_VECTOR_ADD",
    "DRIFT_VECTOR_MULT",
    "ROTATE_SPEED",
    "BUOYANCY_RATE",
    "WATER_DEPTH",
    "USM_TURN_RATE",
    "USM_SIM_PAUSED",
    "THRUST_MODE_REVERSE",
    "THRUST_MODE_DIFFERENTIAL",
    "USM_RESET",
    "USM_ENABLED",
    "OBSTACLE_HIT",
];

/// The vehicle simulator app.
pub struct SimApp {
    io: AppIo,
    model: VehicleModel,
    pid: Option<MarinePid>,
    /// The posted names of the model's prefix and of its ground truth (`<P>_GT`); the
    /// prefix is fixed when the model is built.
    names: NavNames,
    gt_names: NavNames,
}

impl SimApp {
    /// A simulator app over `model`; `pid` is the embedded controller when the sim's block
    /// has PID gains.
    pub fn new(
        name: &str,
        client: Client,
        model: VehicleModel,
        pid: Option<MarinePid>,
        period: Duration,
    ) -> Self {
        let pid_inputs = pid.iter().flat_map(|p| p.subscriptions());
        let vars = SIM_INPUTS.iter().copied().chain(pid_inputs);
        let prefix = model.prefix();
        SimApp {
            io: AppIo::new(name, client, period, vars),
            names: NavNames::new(prefix),
            gt_names: NavNames::new(&format!("{prefix}_GT")),
            model,
            pid,
        }
    }

    /// The model.
    pub fn model(&self) -> &VehicleModel {
        &self.model
    }
}

impl App for SimApp {
    fn name(&self) -> &str {
        self.io.name()
    }
    fn period(&self) -> Duration {
        self.io.period()
    }
    fn tick(&mut self, now: Timestamp) {
        let t = now.as_secs_f64();
        for m in self.io.drain() {
            let Some(v) = mail_value(&m.value) else {
                continue;
            };
            if let Some(pid) = self.pid.as_mut() {
                if let Some(input) = PidInput::from_var(&m.name, v) {
                    if !m.name.starts_with("NAV_") {
                        pid.on_mail(t, m.time.as_secs_f64(), input);
                        continue;
                    }
                }
            }
            self.model.handle_mail(t, &m.name, v);
        }
        if let Some(pid) = self.pid.as_mut() {
            self.model.feed_pid(pid, t);
            let out = pid.iterate(t);
            if let Some(a) = out.actuators {
                self.model.set_thrust(a.thrust);
                self.model.set_rudder(a.rudder, t);
                if let Some(e) = a.elevator {
                    self.model.set_elevator(e);
                }
            }
        }
        let Some(nav) = self.model.iterate(t) else {
            return;
        };
        let extras = self.model.posts_depth_extras();
        let mut batch: Vec<Var> = Vec::with_capacity(20);
        for (name, v) in nav.variables(&self.names, extras) {
            batch.push(Var::new(name, Value::Double(v), "", now));
        }
        if extras {
            batch.push(Var::new(
                "SIMULATION_MODE",
                Value::String("TRUE".into()),
                "",
                now,
            ));
        }
        if let Some(gt) = self.model.nav_gt() {
            for (name, v) in gt.variables(&self.gt_names, false) {
                batch.push(Var::new(name, Value::Double(v), "", now));
            }
        }
        post_many(&self.io.client, batch);
    }
}

/// The marine PID app.
pub struct PidApp {
    io: AppIo,
    pid: MarinePid,
}

impl PidApp {
    /// A PID app over `pid`.
    pub fn new(name: &str, client: Client, pid: MarinePid, period: Duration) -> Self {
        PidApp {
            io: AppIo::new(name, client, period, pid.subscriptions()),
            pid,
        }
    }
}

impl App for PidApp {
    fn name(&self) -> &str {
        self.io.name()
    }
    fn period(&self) -> Duration {
        self.io.period()
    }
    fn tick(&mut self, now: Timestamp) {
        let t = now.as_secs_f64();
        for m in self.io.drain() {
            if let Some(input) = mail_value(&m.value).and_then(|v| PidInput::from_var(&m.name, v)) {
                self.pid.on_mail(t, m.time.as_secs_f64(), input);
            }
        }
        let out = self.pid.iterate(t);
        let batch = out.posts.into_iter().map(|p| {
            let value = match p.value {
                PostValue::Num(d) => Value::Double(d),
                PostValue::Str(s) => Value::String(s),
            };
            Var::new(p.name, value, "", now)
        });
        post_many(&self.io.client, batch);
    }
}

/// The node reporter app.
pub struct NodeReporterApp {
    io: AppIo,
    core: NodeReporter,
}

impl NodeReporterApp {
    /// A reporter app over `core`.
    pub fn new(name: &str, client: Client, core: NodeReporter, period: Duration) -> Self {
        NodeReporterApp {
            io: AppIo::new(name, client, period, core.subscriptions()),
            core,
        }
    }
}

impl App for NodeReporterApp {
    fn name(&self) -> &str {
        self.io.name()
    }
    fn period(&self) -> Duration {
        self.io.period()
    }
    fn tick(&mut self, now: Timestamp) {
        for m in self.io.drain() {
            if let Some(v) = mail_value(&m.value) {
                self.core.on_mail(&m.name, v);
            }
        }
        for (var, report) in self.core.iterate(now.as_secs_f64()) {
            post(&self.io.client, &var, Value::String(report), "", now);
        }
    }
}

/// One post a helm makes.
#[derive(Debug, Clone, PartialEq)]
pub struct HelmPost {
    /// Variable.
    pub var: String,
    /// Value.
    pub value: HValue,
    /// Source auxiliary (`HELM_VAR_INIT`, `<iter>:<bhv>`, ...).
    pub src_aux: String,
}

/// What the sim needs from a helm: its registrations and one tick (OnNewMail + Iterate).
pub trait HelmCore: Send {
    /// Variables the helm reads now (may grow after ticks).
    fn subscriptions(&self) -> BTreeSet<String>;
    /// Handle `mail` (the bus writes delivered since the last tick, in order) and
    /// iterate at `now` (seconds); returns the posts in order.
    fn tick(&mut self, now: f64, mail: &[Arc<Var>]) -> Vec<HelmPost>;
}

/// A bus value as the helm sees it (`None` for binary values, which it ignores).
pub fn helm_value(v: &Value) -> Option<HValue> {
    match v {
        Value::Double(d) => Some(HValue::Double(*d)),
        Value::String(s) => Some(HValue::Str(s.clone())),
        Value::Binary(_) => None,
    }
}

/// pHelmIvP on the bus, over a [`HelmCore`].
pub struct HelmApp {
    io: AppIo,
    core: Box<dyn HelmCore>,
    subscribed: BTreeSet<String>,
    ticks: u64,
}

impl HelmApp {
    /// A helm app (process name usually `pHelmIvP`).
    pub fn new(name: &str, client: Client, core: Box<dyn HelmCore>, period: Duration) -> Self {
        let mut app = HelmApp {
            io: AppIo::new(name, client, period, [] as [&str; 0]),
            core,
            subscribed: BTreeSet::new(),
            ticks: 0,
        };
        app.update_subscriptions();
        app
    }

    fn update_subscriptions(&mut self) {
        let want = self.core.subscriptions();
        if want.len() == self.subscribed.len() {
            return;
        }
        for v in want.difference(&self.subscribed) {
            self.io.client.subscribe(v, Duration::ZERO);
        }
        self.subscribed = want;
    }
}

impl App for HelmApp {
    fn name(&self) -> &str {
        self.io.name()
    }
    fn period(&self) -> Duration {
        self.io.period()
    }
    fn tick(&mut self, now: Timestamp) {
        let posts = self.core.tick(now.as_secs_f64(), self.io.drain());
        let batch = posts.into_iter().map(|p| {
            let value = match p.value {
                HValue::Double(d) => Value::Double(d),
                HValue::Str(s) => Value::String(s),
            };
            let mut v = Var::new(p.var, value, "", now);
            v.source_aux = p.src_aux;
            v
        });
        post_many(&self.io.client, batch);
        // New registrations (behaviours' variables) are picked up on the first ticks,
        // then every 4th tick: asking the helm costs a set build per call.
        self.ticks += 1;
        if self.ticks <= 8 || self.ticks % 4 == 0 {
            self.update_subscriptions();
        }
    }
}

/// A stand-in helm: posts `IVPHELM_STATE` (PARK until `MOOS_MANUAL_OVERRIDE=false`,
/// then DRIVE) and, in DRIVE, `DESIRED_HEADING`/`DESIRED_SPEED` from a schedule of
/// `(seconds since DRIVE, heading, speed)` legs; after the last leg it posts
/// `MISSION=complete` once and zeros. For exercising the sim loop without a helm.
#[derive(Debug, Clone)]
pub struct ScriptedHelm {
    legs: Vec<(f64, f64, f64)>,
    drive_since: Option<f64>,
    overridden: bool,
    iter: u64,
    done: bool,
}

impl ScriptedHelm {
    /// A schedule of `(start_secs, heading_deg, speed_mps)` legs, sorted by start.
    pub fn new(mut legs: Vec<(f64, f64, f64)>) -> Self {
        legs.sort_by(|a, b| a.0.total_cmp(&b.0));
        ScriptedHelm {
            legs,
            drive_since: None,
            overridden: true,
            iter: 0,
            done: false,
        }
    }
}

impl HelmCore for ScriptedHelm {
    fn subscriptions(&self) -> BTreeSet<String> {
        ["MOOS_MANUAL_OVERRIDE", "NAV_X", "NAV_Y"]
            .iter()
            .map(|s| s.to_string())
            .collect()
    }

    fn tick(&mut self, now: f64, mail: &[Arc<Var>]) -> Vec<HelmPost> {
        for m in mail {
            if m.name == "MOOS_MANUAL_OVERRIDE" {
                if let Value::String(s) = &m.value {
                    self.overridden = !s.eq_ignore_ascii_case("false");
                }
            }
        }
        let p = |var: &str, value: HValue| HelmPost {
            var: var.to_string(),
            value,
            src_aux: String::new(),
        };
        if self.overridden {
            self.drive_since = None;
            return vec![p("IVPHELM_STATE", HValue::Str("PARK".into()))];
        }
        let since = *self.drive_since.get_or_insert(now);
        self.iter += 1;
        let mut out = vec![
            p("IVPHELM_STATE", HValue::Str("DRIVE".into())),
            p("IVPHELM_ITER", HValue::Double(self.iter as f64)),
        ];
        let elapsed = now - since;
        let leg = self.legs.iter().rev().find(|l| l.0 <= elapsed);
        let last_start = self.legs.last().map(|l| l.0).unwrap_or(0.0);
        let finished =
            self.legs.is_empty() || elapsed >= last_start && leg.is_some_and(|l| l.2 == 0.0);
        match leg {
            Some(&(_, hdg, spd)) if !finished => {
                out.push(p("DESIRED_HEADING", HValue::Double(hdg)));
                out.push(p("DESIRED_SPEED", HValue::Double(spd)));
            }
            _ => {
                if !self.done {
                    self.done = true;
                    out.push(p("MISSION", HValue::Str("complete".into())));
                    out.push(p("DESIRED_HEADING", HValue::Double(0.0)));
                    out.push(p("DESIRED_SPEED", HValue::Double(0.0)));
                }
            }
        }
        out
    }
}

/// The MOOSDB's own periodic posts, as far as apps use them: `DB_TIME`, `DB_UPTIME`
/// and `DB_CLIENTS` (`a,b,c,`, e.g. for the helm's `hold_on_apps`), once per period.
/// The summaries (`DB_VARSUMMARY`, `DB_RWSUMMARY`, `DB_QOS`) are not posted.
pub struct DbApp {
    name: String,
    bus: crate::bus::Bus,
    period: Duration,
}

impl DbApp {
    /// The DB of `bus`, posting every `period`.
    pub fn new(bus: crate::bus::Bus, period: Duration) -> Self {
        DbApp {
            name: bus.db_name().to_string(),
            bus,
            period,
        }
    }
}

impl App for DbApp {
    fn name(&self) -> &str {
        &self.name
    }
    fn period(&self) -> Duration {
        self.period
    }
    fn tick(&mut self, now: Timestamp) {
        let clients: String = self
            .bus
            .client_names()
            .iter()
            .map(|n| format!("{n},"))
            .collect();
        let up = now.saturating_since(self.bus.start_time()).as_secs_f64();
        for (n, v) in [
            ("DB_TIME", Value::Double(now.as_secs_f64())),
            ("DB_UPTIME", Value::Double(up)),
            ("DB_CLIENTS", Value::String(clients)),
        ] {
            let _ = self.bus.publish(Var::new(n, v, self.name.clone(), now));
        }
    }
}

/// Bus values as a condition lookup (the numeric/string typing the helm uses).
#[derive(Debug, Default, Clone)]
pub struct VarTable(pub std::collections::BTreeMap<String, HValue>);

impl VarTable {
    /// Record a bus write.
    pub fn set(&mut self, name: &str, v: &Value) {
        let hv = match v {
            Value::Double(d) => HValue::Double(*d),
            Value::String(s) => HValue::Str(s.clone()),
            Value::Binary(_) => return,
        };
        self.0.insert(name.to_string(), hv);
    }
}

impl VarLookup for VarTable {
    fn lookup(&self, name: &str) -> Option<HValue> {
        self.0.get(name).cloned()
    }
}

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

    #[test]
    fn app_periods() {
        assert_eq!(helm_value(&Value::Binary(Default::default())), None);
        assert_eq!(app_period(Some(4.0)), Duration::from_millis(250));
        assert_eq!(app_period(Some(20.0)), Duration::from_millis(50));
        assert_eq!(app_period(None), Duration::from_millis(250));
        assert_eq!(app_period(Some(-1.0)), Duration::from_millis(250));
    }

    #[test]
    fn scripted_helm_parks_then_drives() {
        let mut h = ScriptedHelm::new(vec![(0.0, 90.0, 2.0), (10.0, 0.0, 0.0)]);
        let out = h.tick(1.0, &[]);
        assert_eq!(out[0].value, HValue::Str("PARK".into()));
        let m = Var::new(
            "MOOS_MANUAL_OVERRIDE",
            Value::String("false".into()),
            "x",
            Timestamp::ZERO,
        );
        let out = h.tick(2.0, &[Arc::new(m)]);
        assert!(out
            .iter()
            .any(|p| p.var == "DESIRED_SPEED" && p.value == HValue::Double(2.0)));
        let out = h.tick(12.5, &[]);
        assert!(out.iter().any(|p| p.var == "MISSION"));
        let out = h.tick(13.0, &[]);
        assert!(!out.iter().any(|p| p.var == "MISSION"));
    }
}
