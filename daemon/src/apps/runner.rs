//! The app scheduler over simulated time (spec §4.12): every app ticks at its own
//! `AppTick` on one shared mock [`Clock`], in a fixed order, so a run is deterministic.
//!
//! * Events are `(time_ns, vehicle, app)` in a min-heap; ties go to the lower vehicle and
//!   app index (registration order). App `k`'s `n`-th tick is at `start + n·period`
//!   exactly (integer nanoseconds, no drift).
//! * After every tick the runner drains each vehicle's logger client (a wildcard
//!   subscriber, like pLogger): every write goes to the `.alog`, the
//!   [`VehicleRecord`] and the stop/poke checks, in
//!   arrival order (a sink that drops records, as `run`'s log on a full disk does, has
//!   its count posted as `BACKSEAT_LOG_DROPPED`). Without a shoreside community,
//!   `NODE_REPORT_LOCAL` writes are relayed to the other vehicles' buses as
//!   `NODE_REPORT` (what a shoreside with pShare/uFldNodeBroker does); with one
//!   ([`VehicleRun::set_shoreside`]), its own pShare and brokers do it ([`crate::fleet`]).
//! * Pokes (as uPokeDB): the deploy pokes go out once every vehicle's helm has reported a
//!   state and nav is flowing (and at least `deploy_after` has passed); further pokes at
//!   a delay after deploy or after a condition first holds.
//! * Pacing: as fast as possible, or `warp` × real time (sleeping on the wall clock, which
//!   affects nothing but the pace) — or, in `backseat run`, on the wall clock itself
//!   ([`RunnerClock::Wall`]): apps tick when their time comes on the (warped) wall clock,
//!   and a tick that is late is not caught up in a burst (the next one is a period later).
//! * Supervision: every tick runs under `catch_unwind`. An app that panics is reported
//!   (`BACKSEAT_FAULT`, `BACKSEAT_TASKS`) and dropped, and rebuilt from its factory after a
//!   backoff (1 s, doubling to 30 s of clock time; back to 1 s once an incarnation has
//!   run for a minute); the other apps keep ticking. A helm
//!   that is down makes the platform's safety core leave COMMAND (no `IVPHELM_STATE`).
//! * The helm heartbeat ([`Runner::on_helm_tick`]) is called after every helm tick: the
//!   service sends systemd's `WATCHDOG=1` from it, so a stalled helm trips the watchdog.
//! * Test fault hooks ([`Runner::enable_test_faults`]): `BACKSEAT_TEST_FAULT=helm_stall`
//!   stalls the app loop inside the helm's tick (until shutdown);
//!   `BACKSEAT_TEST_FAULT=panic:APP` makes that app panic on its next tick.

use std::cmp::Reverse;
use std::collections::BinaryHeap;
use std::panic::{catch_unwind, AssertUnwindSafe};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::time::{Duration, Instant};

use backseat_helm::logic::{Condition, Value as HValue};

use super::logger::LogSink;
use super::{App, VarTable};
use crate::bus::{Bus, Client, Value, Var};
use crate::clock::{Clock, MockClock, Timestamp};
use crate::sim::summary::VehicleRecord;

/// When a poke is made.
#[derive(Debug, Clone)]
pub enum PokeWhen {
    /// With the deploy pokes.
    Deploy,
    /// This long after the deploy.
    AfterDeploy(Duration),
    /// This long after the condition first holds on the vehicle (after deploy).
    AfterCondition(Condition, Duration),
}

/// One poke.
#[derive(Debug, Clone)]
pub struct Poke {
    /// When.
    pub when: PokeWhen,
    /// Variable.
    pub var: String,
    /// Value (numeric text is a double, as uPokeDB types it).
    pub value: HValue,
    /// Only this vehicle (`None`: all).
    pub vehicle: Option<String>,
}

impl Poke {
    /// Parse `VAR=VALUE` (uPokeDB typing: a number is a double, else a string).
    pub fn parse(assign: &str, when: PokeWhen) -> Option<Poke> {
        let (var, val) = assign.split_once('=')?;
        let var = var.trim();
        if var.is_empty() {
            return None;
        }
        Some(Poke {
            when,
            var: var.to_string(),
            value: HValue::auto(val),
            vehicle: None,
        })
    }
}

/// What ends a run.
#[derive(Debug, Clone, Default)]
pub struct StopRule {
    /// Stop when this condition holds on any vehicle (checked as variables change).
    pub until: Option<Condition>,
    /// Stop after this much simulated time.
    pub duration: Option<Duration>,
    /// Stop when every vehicle's mission ended (`MISSION=complete`, or the helm went
    /// back to PARK after driving), plus `linger`.
    pub on_mission_end: bool,
    /// Simulated time to keep running after the end (to log the all-stop and coasting).
    pub linger: Duration,
}

/// Pacing.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Pace {
    /// As fast as possible.
    Fast,
    /// `warp` simulated seconds per wall second.
    Warp(f64),
}

/// One vehicle in a [`Progress`] report.
#[derive(Debug, Clone)]
pub struct VehicleProgress<'a> {
    /// Name.
    pub name: &'a str,
    /// Last nav position.
    pub position: Option<(f64, f64)>,
    /// Helm state.
    pub state: &'a str,
    /// Helm mode (`MODE`).
    pub mode: &'a str,
}

/// A progress report, made about once per simulated second.
#[derive(Debug, Clone)]
pub struct Progress<'a> {
    /// Simulated seconds since start.
    pub t: f64,
    /// Per vehicle.
    pub vehicles: Vec<VehicleProgress<'a>>,
}

/// One vehicle's community.
pub struct VehicleRun {
    /// Name.
    pub name: String,
    /// Its bus.
    pub bus: Bus,
    /// Its apps, in tick-tie order.
    apps: Vec<AppSlot>,
    offsets: Vec<Duration>,
    logger: Client,
    relay: Option<Client>,
    faults: Option<Client>,
    alog: Option<Box<dyn LogSink>>,
    fatal_log_errors: bool,
    /// The sink's dropped-record count last posted as `BACKSEAT_LOG_DROPPED`.
    log_dropped: u64,
    /// What happened.
    pub record: VehicleRecord,
    cond_vars: VarTable,
    drove: bool,
    helm_seen: bool,
    nav_seen: bool,
    has_helm: bool,
    state: String,
    mode: String,
    mail: Vec<Arc<Var>>,
    shoreside: bool,
}

impl VehicleRun {
    /// A vehicle on `bus`; `alog` receives every write. Connect it before the apps so
    /// the logger sees their first writes.
    pub fn new(
        name: &str,
        bus: Bus,
        alog: Option<Box<dyn LogSink>>,
    ) -> Result<Self, crate::bus::BusError> {
        let logger = bus.connect(
            "pLogger",
            crate::bus::ClientOptions {
                queue_capacity: 1 << 20,
                ..Default::default()
            },
        )?;
        logger.subscribe_pattern("*", "*", Duration::ZERO);
        Ok(VehicleRun {
            name: name.to_string(),
            bus,
            apps: Vec::new(),
            offsets: Vec::new(),
            logger,
            relay: None,
            faults: None,
            alog,
            fatal_log_errors: true,
            log_dropped: 0,
            record: VehicleRecord::new(name),
            cond_vars: VarTable::default(),
            drove: false,
            helm_seen: false,
            nav_seen: false,
            has_helm: false,
            state: String::new(),
            mode: String::new(),
            mail: Vec::new(),
            shoreside: false,
        })
    }

    /// Add an app (ticked after the ones added before it at equal times), first ticking
    /// `offset` after the start (pAntler's launch gap).
    pub fn add_app(&mut self, app: Box<dyn App>, is_helm: bool, offset: Duration) {
        self.has_helm |= is_helm;
        self.apps.push(AppSlot {
            name: app.name().to_string(),
            period: app.period(),
            app: Some(app),
            factory: None,
            is_helm,
            restarts: 0,
            backoff_level: 0,
            up_since: None,
            restart_at: None,
            panic_next: false,
        });
        self.offsets.push(offset);
    }

    /// Add an app built by `factory`, which is called again to rebuild it after a panic.
    pub fn add_supervised(
        &mut self,
        mut factory: AppFactory,
        is_helm: bool,
        offset: Duration,
    ) -> Result<(), String> {
        let app = factory()?;
        self.add_app(app, is_helm, offset);
        if let Some(slot) = self.apps.last_mut() {
            slot.factory = Some(factory);
        }
        Ok(())
    }

    /// Treat a failing log as a fault to report, not as the end of the run (`run`).
    pub fn set_log_errors_fatal(&mut self, fatal: bool) {
        self.fatal_log_errors = fatal;
    }

    /// Make this community a shoreside: it is not waited for before the deploy, not
    /// counted for the mission's end, and its presence turns off the runner's own
    /// node-report relay (the shoreside's brokers carry the reports).
    pub fn set_shoreside(&mut self) {
        self.shoreside = true;
    }

    /// True for a shoreside community.
    pub fn is_shoreside(&self) -> bool {
        self.shoreside
    }

    /// The names of the apps, in tick-tie order.
    pub fn app_names(&self) -> Vec<String> {
        self.apps.iter().map(|a| a.name.clone()).collect()
    }
}

/// Builds (and after a panic rebuilds) an app.
pub type AppFactory = Box<dyn FnMut() -> Result<Box<dyn App>, String> + Send>;

/// One app of a vehicle and its supervision state.
struct AppSlot {
    name: String,
    period: Duration,
    /// `None` while it is down after a panic.
    app: Option<Box<dyn App>>,
    factory: Option<AppFactory>,
    is_helm: bool,
    restarts: u32,
    /// Position in the backoff (1 = the first wait); back to 1 after a stable run.
    backoff_level: u32,
    /// When the running incarnation was rebuilt (`None`: the first one).
    up_since: Option<Timestamp>,
    restart_at: Option<Timestamp>,
    panic_next: bool,
}

/// An app that ran this long (clock time) since its last rebuild is restarted after the
/// first backoff step again, so a rare fault does not accumulate into long outages.
const STABLE_RUN: Duration = Duration::from_secs(60);

/// The clock a [`Runner`] ticks on.
#[derive(Debug, Clone)]
pub enum RunnerClock {
    /// Simulated time: the runner sets it to each event's time (`backseat sim`).
    Mock(MockClock),
    /// The (warped) wall clock: the runner waits for each event's time (`backseat run`).
    Wall(Clock),
}

impl RunnerClock {
    fn now(&self) -> Timestamp {
        match self {
            RunnerClock::Mock(m) => m.now(),
            RunnerClock::Wall(c) => c.now(),
        }
    }
}

/// A panic payload as text.
fn panic_text(p: &(dyn std::any::Any + Send)) -> String {
    if let Some(s) = p.downcast_ref::<&str>() {
        (*s).to_string()
    } else if let Some(s) = p.downcast_ref::<String>() {
        s.clone()
    } else {
        "panic".to_string()
    }
}

/// Errors of a run.
#[derive(Debug, thiserror::Error)]
pub enum RunError {
    /// Writing a log failed.
    #[error("writing the log of {vehicle}: {source}")]
    Log {
        /// Vehicle.
        vehicle: String,
        /// Cause.
        source: std::io::Error,
    },
    /// A bus operation failed while setting up.
    #[error("bus: {0}")]
    Bus(#[from] crate::bus::BusError),
}

/// How a run ended.
#[derive(Debug, Clone)]
pub struct RunOutcome {
    /// Simulated seconds run.
    pub sim_secs: f64,
    /// Wall seconds taken.
    pub wall_secs: f64,
    /// Deploy time (seconds since start).
    pub deploy_at: Option<f64>,
    /// Why it stopped.
    pub stop_reason: String,
    /// Closest approach `(a, b, metres, t)`.
    pub closest: Option<(String, String, f64, f64)>,
    /// Ticks run.
    pub ticks: u64,
}

/// The scheduler.
pub struct Runner {
    clock: RunnerClock,
    start: Timestamp,
    /// The vehicles.
    pub vehicles: Vec<VehicleRun>,
    pokes: Vec<(Poke, Vec<Option<Timestamp>>, Vec<bool>)>,
    deploy_pokes: Vec<Poke>,
    deploy_after: Duration,
    stop: StopRule,
    pace: Pace,
    cancel: Arc<AtomicBool>,
    helm_tick: Option<Box<dyn FnMut() + Send>>,
    test_faults: bool,
    wall_origin: Option<Instant>,
}

impl Runner {
    /// A runner over `mock` (shared by every vehicle's bus clock), starting now.
    pub fn new(mock: MockClock, stop: StopRule, pace: Pace) -> Self {
        Runner::with_clock(RunnerClock::Mock(mock), stop, pace)
    }

    /// A runner on `clock`, starting now. On [`RunnerClock::Wall`] the pace is the clock's.
    pub fn with_clock(clock: RunnerClock, stop: StopRule, pace: Pace) -> Self {
        let start = clock.now();
        Runner {
            clock,
            start,
            vehicles: Vec::new(),
            pokes: Vec::new(),
            deploy_pokes: Vec::new(),
            deploy_after: Duration::from_secs(2),
            stop,
            pace,
            cancel: Arc::new(AtomicBool::new(false)),
            helm_tick: None,
            test_faults: false,
            wall_origin: None,
        }
    }

    /// The log files every vehicle's sink has written.
    pub fn log_files(&self) -> Vec<std::path::PathBuf> {
        self.vehicles
            .iter()
            .filter_map(|v| v.alog.as_ref())
            .flat_map(|a| a.files())
            .collect()
    }

    /// Call `f` after every tick of a helm (the service's watchdog heartbeat).
    pub fn on_helm_tick(&mut self, f: impl FnMut() + Send + 'static) {
        self.helm_tick = Some(Box::new(f));
    }

    /// Honour `BACKSEAT_TEST_FAULT` on every vehicle's bus (tests only).
    pub fn enable_test_faults(&mut self) {
        self.test_faults = true;
    }

    /// Pace from `at`, the wall instant at which the simulated clock read its start
    /// (e.g. MOOS time taken from the wall clock), instead of from the start of
    /// [`Runner::run`]: a warped run then stays on the wall clock × warp.
    pub fn set_wall_origin(&mut self, at: Instant) {
        self.wall_origin = Some(at);
    }

    /// The simulated start time.
    pub fn start(&self) -> Timestamp {
        self.start
    }

    /// Add a vehicle.
    pub fn add_vehicle(&mut self, v: VehicleRun) {
        self.vehicles.push(v);
    }

    /// Set the deploy pokes (made together once the vehicles are ready).
    pub fn set_deploy(&mut self, pokes: Vec<Poke>, not_before: Duration) {
        self.deploy_pokes = pokes;
        self.deploy_after = not_before;
    }

    /// Add a later poke.
    pub fn add_poke(&mut self, p: Poke) {
        self.pokes.push((p, Vec::new(), Vec::new()));
    }

    /// A flag that stops the run at the next tick when set (e.g. on Ctrl-C).
    pub fn cancel_flag(&self) -> Arc<AtomicBool> {
        self.cancel.clone()
    }

    fn secs(&self, t: Timestamp) -> f64 {
        t.saturating_since(self.start).as_secs_f64()
    }

    /// Run until the stop rule fires; `progress` is called about once per simulated
    /// second.
    pub fn run(&mut self, mut progress: impl FnMut(&Progress<'_>)) -> Result<RunOutcome, RunError> {
        let wall0 = self.wall_origin.unwrap_or_else(Instant::now);
        let n = self.vehicles.len();
        if n > 1 && !self.vehicles.iter().any(|v| v.shoreside) {
            for v in &mut self.vehicles {
                let relay = v.bus.connect("pShare", Default::default())?;
                relay.subscribe("NODE_REPORT_LOCAL", Duration::ZERO);
                v.relay = Some(relay);
            }
        }
        for (_, fired_at, done) in &mut self.pokes {
            *fired_at = vec![None; n];
            *done = vec![false; n];
        }
        let mut heap: BinaryHeap<Reverse<(i128, usize, usize, u64)>> = BinaryHeap::new();
        let mut first_ns: Vec<Vec<i128>> = Vec::new();
        for (vi, v) in self.vehicles.iter().enumerate() {
            let mut f = Vec::new();
            for ai in 0..v.apps.len() {
                let t0 = (self.start + v.offsets.get(ai).copied().unwrap_or_default()).as_nanos();
                f.push(t0);
                heap.push(Reverse((t0, vi, ai, 0)));
            }
            first_ns.push(f);
        }
        let watched = self.stop.until.is_some()
            || self
                .pokes
                .iter()
                .any(|(p, _, _)| matches!(p.when, PokeWhen::AfterCondition(..)));
        let mut deploy_at: Option<Timestamp> = None;
        let mut ended_all_at: Option<Timestamp> = None;
        let mut stop_reason = String::from("no apps to run");
        let mut closest: Option<(String, String, f64, f64)> = None;
        let mut next_progress = 0.0;
        let mut ticks = 0u64;
        let mut relay_buf: Vec<Arc<Var>> = Vec::new();
        let mut stall = false;
        if self.test_faults {
            for v in &mut self.vehicles {
                let f = v.bus.connect("backseat_faults", Default::default())?;
                f.subscribe(TEST_FAULT_VAR, Duration::ZERO);
                v.faults = Some(f);
            }
        }
        let max_end = self
            .stop
            .duration
            .map(|d| self.start + d)
            .unwrap_or(Timestamp::MAX);
        while let Some(Reverse((t_ns, vi, ai, k))) = heap.pop() {
            let now = Timestamp::from_nanos(t_ns);
            if now > max_end {
                stop_reason = format!(
                    "duration {:.0} s reached",
                    self.stop.duration.unwrap_or_default().as_secs_f64()
                );
                break;
            }
            if self.cancel.load(Ordering::Relaxed) {
                stop_reason = "interrupted".into();
                break;
            }
            let now = match &self.clock {
                RunnerClock::Mock(m) => {
                    if let Pace::Warp(w) = self.pace {
                        let due = Duration::from_secs_f64((self.secs(now) / w).max(0.0));
                        let el = wall0.elapsed();
                        if due > el {
                            std::thread::sleep(due - el);
                        }
                    }
                    m.set(now);
                    now
                }
                RunnerClock::Wall(c) => {
                    if !wait_until(c, now, &self.cancel) {
                        stop_reason = "interrupted".into();
                        break;
                    }
                    c.now()
                }
            };
            ticks += 1;
            if self.test_faults {
                poll_test_faults(&mut self.vehicles, &mut stall);
            }
            // Indexing invariant for this loop: every (vi, ai) in the heap was pushed from
            // `self.vehicles[vi].apps[ai]` / `first_ns[vi][ai]` above, the vehicle list is not
            // changed while running, and i, j, a, b range over 0..n = self.vehicles.len();
            // `fired_at` and `done` were sized n at the start of the run.
            let period = tick_app(
                &mut self.vehicles[vi],
                ai,
                now,
                stall,
                &self.cancel,
                &mut self.helm_tick,
            );
            let period_ns = i128::try_from(period.as_nanos())
                .unwrap_or(i128::MAX)
                .max(1);
            let mut k_next = i128::from(k) + 1;
            if matches!(self.clock, RunnerClock::Wall(_)) {
                // Late on the wall clock: the next tick is the first slot still ahead.
                let behind = now.as_nanos().saturating_sub(first_ns[vi][ai]) / period_ns + 1;
                k_next = k_next.max(behind);
            }
            heap.push(Reverse((
                first_ns[vi][ai].saturating_add(period_ns.saturating_mul(k_next)),
                vi,
                ai,
                k_next as u64,
            )));

            let t = self.secs(now);
            // Drain every vehicle's log stream, relaying node reports.
            let mut stop_now: Option<String> = None;
            for i in 0..n {
                let v = &mut self.vehicles[i];
                v.mail.clear();
                v.logger.try_recv_many(&mut v.mail, usize::MAX);
                let mail = std::mem::take(&mut v.mail);
                // Records the log disk could not take are counted on the bus, so an
                // operator sees a full log disk in `backseat scope`.
                let dropped = v.alog.as_ref().map_or(0, |a| a.dropped());
                if dropped != v.log_dropped {
                    v.log_dropped = dropped;
                    let _ = v.bus.publish(Var::new(
                        "BACKSEAT_LOG_DROPPED",
                        Value::Double(dropped as f64),
                        "pLogger",
                        now,
                    ));
                }
                for m in &mail {
                    let mt = m.time.saturating_since(self.start).as_secs_f64().max(0.0);
                    v.record.observe(mt, m);
                    if let Some(a) = v.alog.as_mut() {
                        if let Err(source) = a.record(m) {
                            if v.fatal_log_errors {
                                return Err(RunError::Log {
                                    vehicle: v.name.clone(),
                                    source,
                                });
                            }
                            tracing::error!(vehicle = %v.name, error = %source, "log write failed; logging stopped");
                            v.alog = None;
                        }
                    }
                    match m.name.as_str() {
                        "IVPHELM_STATE" => {
                            v.helm_seen = true;
                            if let Value::String(s) = &m.value {
                                let s = s.trim_end_matches('+');
                                if s == "DRIVE" {
                                    v.drove = true;
                                } else if s == "PARK" && v.drove && v.record.ended.is_none() {
                                    v.record.ended = Some((t, "helm parked".into()));
                                    v.record.distance_at_end = Some(v.record.distance_since_deploy);
                                }
                                v.state = s.to_string();
                            }
                        }
                        "NAV_X" => v.nav_seen = true,
                        "MODE" => {
                            if let Value::String(s) = &m.value {
                                v.mode.clone_from(s);
                            }
                        }
                        "MISSION" => {
                            let complete = matches!(&m.value, Value::String(s) if s.eq_ignore_ascii_case("complete"));
                            if complete && v.record.ended.is_none() {
                                v.record.ended = Some((t, "MISSION=complete".into()));
                                v.record.distance_at_end = Some(v.record.distance_since_deploy);
                            }
                        }
                        _ => {}
                    }
                    if watched {
                        v.cond_vars.set(&m.name, &m.value);
                        if let Some(c) = &self.stop.until {
                            if stop_now.is_none()
                                && c.vars().contains(&m.name)
                                && c.eval(&v.cond_vars)
                            {
                                stop_now = Some(format!("--until condition held on {}", v.name));
                            }
                        }
                    }
                }
                v.mail = mail;
                if let Some(r) = &v.relay {
                    relay_buf.clear();
                    r.try_recv_many(&mut relay_buf, usize::MAX);
                    if !relay_buf.is_empty() {
                        for j in 0..n {
                            if j == i {
                                continue;
                            }
                            for m in &relay_buf {
                                let mut fw =
                                    Var::new("NODE_REPORT", m.value.clone(), "pShare", m.time);
                                fw.community = self.vehicles[i].name.clone();
                                let _ = self.vehicles[j].bus.publish(fw);
                            }
                        }
                    }
                }
            }
            // Closest approach.
            if n > 1 {
                for a in 0..n {
                    for b in a + 1..n {
                        if let (Some(pa), Some(pb)) = (
                            self.vehicles[a].record.position,
                            self.vehicles[b].record.position,
                        ) {
                            let d = ((pa.0 - pb.0).powi(2) + (pa.1 - pb.1).powi(2)).sqrt();
                            if closest.as_ref().is_none_or(|c| d < c.2) {
                                closest = Some((
                                    self.vehicles[a].name.clone(),
                                    self.vehicles[b].name.clone(),
                                    d,
                                    t,
                                ));
                            }
                        }
                    }
                }
            }
            // Deploy.
            if deploy_at.is_none()
                && now.saturating_since(self.start) >= self.deploy_after
                && self
                    .vehicles
                    .iter()
                    .filter(|v| !v.shoreside)
                    .all(|v| v.nav_seen && (v.helm_seen || !v.has_helm))
            {
                deploy_at = Some(now);
                let pokes = self.deploy_pokes.clone();
                for v in &mut self.vehicles {
                    v.record.deployed();
                    for p in &pokes {
                        poke(v, p, now);
                    }
                }
            }
            // Later pokes.
            if let Some(d0) = deploy_at {
                for (p, fired_at, done) in &mut self.pokes {
                    for (i, v) in self.vehicles.iter_mut().enumerate() {
                        if done[i] {
                            continue;
                        }
                        let due = match &p.when {
                            PokeWhen::Deploy => true,
                            PokeWhen::AfterDeploy(d) => now >= d0 + *d,
                            PokeWhen::AfterCondition(c, d) => {
                                if fired_at[i].is_none() && c.eval(&v.cond_vars) {
                                    fired_at[i] = Some(now);
                                }
                                fired_at[i].is_some_and(|f| now >= f + *d)
                            }
                        };
                        if due {
                            done[i] = true;
                            poke(v, p, now);
                        }
                    }
                }
            }
            if let Some(r) = stop_now {
                stop_reason = r;
                break;
            }
            if self.stop.on_mission_end
                && ended_all_at.is_none()
                && self
                    .vehicles
                    .iter()
                    .filter(|v| !v.shoreside)
                    .all(|v| v.record.ended.is_some())
            {
                ended_all_at = Some(now);
            }
            if let Some(e) = ended_all_at {
                if now >= e + self.stop.linger {
                    stop_reason = "mission ended".into();
                    break;
                }
            }
            if t >= next_progress {
                next_progress = t.floor() + 1.0;
                let p = Progress {
                    t,
                    vehicles: self
                        .vehicles
                        .iter()
                        .filter(|v| !v.shoreside)
                        .map(|v| VehicleProgress {
                            name: v.name.as_str(),
                            position: v.record.position,
                            state: v.state.as_str(),
                            mode: v.mode.as_str(),
                        })
                        .collect(),
                };
                progress(&p);
            }
        }
        for v in &mut self.vehicles {
            if let Some(a) = v.alog.as_mut() {
                // Whatever was written since the last tick (the shutdown's own posts).
                v.mail.clear();
                v.logger.try_recv_many(&mut v.mail, usize::MAX);
                for m in &v.mail {
                    if let Err(e) = a.record(m) {
                        tracing::error!(vehicle = %v.name, error = %e, "log write failed");
                        break;
                    }
                }
                if let Err(source) = a.flush() {
                    if v.fatal_log_errors {
                        return Err(RunError::Log {
                            vehicle: v.name.clone(),
                            source,
                        });
                    }
                    tracing::error!(vehicle = %v.name, error = %source, "log flush failed");
                }
            }
        }
        let end = self.clock.now();
        Ok(RunOutcome {
            sim_secs: self.secs(end),
            wall_secs: wall0.elapsed().as_secs_f64(),
            deploy_at: deploy_at.map(|d| self.secs(d)),
            stop_reason,
            closest,
            ticks,
        })
    }
}

/// The test-only fault variable.
pub const TEST_FAULT_VAR: &str = "BACKSEAT_TEST_FAULT";

/// Wait on the wall clock until `due` (in steps, so a cancel is seen within 50 ms);
/// false if cancelled.
fn wait_until(clock: &Clock, due: Timestamp, cancel: &AtomicBool) -> bool {
    loop {
        if cancel.load(Ordering::Relaxed) {
            return false;
        }
        let now = clock.now();
        if now >= due {
            return true;
        }
        let wall = due.saturating_since(now).as_secs_f64() / clock.warp().max(1e-9);
        std::thread::sleep(Duration::from_secs_f64(wall.min(0.05)));
    }
}

fn poll_test_faults(vehicles: &mut [VehicleRun], stall: &mut bool) {
    for v in vehicles {
        let Some(f) = &v.faults else { continue };
        let mut mail = Vec::new();
        f.try_recv_many(&mut mail, usize::MAX);
        for m in mail {
            let Some(s) = m.value.as_str() else { continue };
            let s = s.trim();
            if s == "helm_stall" {
                tracing::warn!("test fault: stalling the helm loop");
                *stall = true;
            } else if let Some(app) = s.strip_prefix("panic:") {
                if let Some(slot) = v.apps.iter_mut().find(|a| a.name == app) {
                    tracing::warn!(app, "test fault: the app panics on its next tick");
                    slot.panic_next = true;
                }
            }
        }
    }
}

fn post_fault(v: &VehicleRun, now: Timestamp, text: String) {
    tracing::error!(vehicle = %v.name, fault = %text, "task fault");
    let _ = v.bus.publish(Var::new(
        "BACKSEAT_FAULT",
        Value::String(text),
        "backseat",
        now,
    ));
    let tasks: Vec<String> = v
        .apps
        .iter()
        .map(|a| match (&a.app, a.restarts) {
            (Some(_), 0) => format!("{}=ok", a.name),
            (Some(_), n) => format!("{}=ok(restarts={n})", a.name),
            (None, n) => format!("{}=down(restarts={n})", a.name),
        })
        .collect();
    let _ = v.bus.publish(Var::new(
        "BACKSEAT_TASKS",
        Value::String(tasks.join(",")),
        "backseat",
        now,
    ));
}

/// Tick app `ai` of `v` under supervision; its period.
fn tick_app(
    v: &mut VehicleRun,
    ai: usize,
    now: Timestamp,
    stall: bool,
    cancel: &AtomicBool,
    helm_tick: &mut Option<Box<dyn FnMut() + Send>>,
) -> Duration {
    let Some(slot) = v.apps.get_mut(ai) else {
        return Duration::from_secs(1);
    };
    let period = slot.period;
    if slot.app.is_none() {
        if slot.restart_at.is_some_and(|t| now >= t) {
            let rebuilt = slot.factory.as_mut().map(|f| f());
            let text = match rebuilt {
                Some(Ok(app)) => {
                    slot.app = Some(app);
                    slot.restart_at = None;
                    slot.up_since = Some(now);
                    format!(
                        "task={},event=restarted,restarts={}",
                        slot.name, slot.restarts
                    )
                }
                Some(Err(e)) => {
                    slot.restarts += 1;
                    slot.backoff_level += 1;
                    slot.restart_at = Some(now + restart_delay(slot.backoff_level));
                    format!("task={},event=restart_failed,error={e}", slot.name)
                }
                None => {
                    slot.restart_at = None;
                    format!("task={},event=not_restartable", slot.name)
                }
            };
            post_fault(v, now, text);
        }
        return period;
    }
    if stall && slot.is_helm {
        // The test hook: a helm loop that never returns (until shutdown).
        while !cancel.load(Ordering::Relaxed) {
            std::thread::sleep(Duration::from_millis(50));
        }
        return period;
    }
    let inject = std::mem::take(&mut slot.panic_next);
    let r = match slot.app.as_mut() {
        Some(app) => catch_unwind(AssertUnwindSafe(|| {
            if inject {
                panic!("test fault: injected panic");
            }
            app.tick(now);
        })),
        None => Ok(()),
    };
    match r {
        Ok(()) => {
            if slot.is_helm {
                if let Some(f) = helm_tick.as_mut() {
                    f();
                }
            }
        }
        Err(p) => {
            let msg = panic_text(&*p);
            // Dropping the app closes its bus client, so a rebuilt one can take the name.
            slot.app = None;
            slot.restarts += 1;
            let stable = slot
                .up_since
                .is_none_or(|t| now.saturating_since(t) >= STABLE_RUN);
            slot.backoff_level = if stable { 1 } else { slot.backoff_level + 1 };
            let level = slot.backoff_level;
            slot.restart_at = slot.factory.is_some().then(|| now + restart_delay(level));
            let text = format!(
                "task={},event=panic,restarts={},message={}",
                slot.name,
                slot.restarts,
                msg.replace(',', ";")
            );
            post_fault(v, now, text);
        }
    }
    period
}

/// Backoff before restart `n` (1-based): 1 s doubling, at most 30 s.
fn restart_delay(n: u32) -> Duration {
    Duration::from_secs(1u64 << n.saturating_sub(1).min(5)).min(Duration::from_secs(30))
}

fn poke(v: &mut VehicleRun, p: &Poke, now: Timestamp) {
    if p.vehicle.as_ref().is_some_and(|n| *n != v.name) {
        return;
    }
    let value = match &p.value {
        HValue::Double(d) => Value::Double(*d),
        HValue::Str(s) => Value::String(s.clone()),
    };
    let var = Var::new(p.var.clone(), value, "uPokeDB", now);
    if let Err(e) = v.bus.publish(var) {
        tracing::warn!(vehicle = %v.name, error = %e, "poke rejected");
    }
}
