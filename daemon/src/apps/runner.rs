//! The app scheduler over simulated time (spec §4.12): every app ticks at its own
//! `AppTick` on one shared mock [`Clock`](crate::clock::Clock), in a fixed order, so a run is deterministic.
//!
//! * Events are `(time_ns, vehicle, app)` in a min-heap; ties go to the lower vehicle and
//!   app index (registration order). App `k`'s `n`-th tick is at `start + n·period`
//!   exactly (integer nanoseconds, no drift).
//! * After every tick the runner drains each vehicle's logger client (a wildcard
//!   subscriber, like pLogger): every write goes to the `.alog`, the
//!   [`VehicleRecord`] and the stop/poke checks, in
//!   arrival order. `NODE_REPORT_LOCAL` writes are relayed to the other vehicles' buses as
//!   `NODE_REPORT` (what a shoreside with pShare/uFldNodeBroker does).
//! * Pokes (as uPokeDB): the deploy pokes go out once every vehicle's helm has reported a
//!   state and nav is flowing (and at least `deploy_after` has passed); further pokes at
//!   a delay after deploy or after a condition first holds.
//! * Pacing: as fast as possible, or `warp` × real time (sleeping on the wall clock, which
//!   affects nothing but the pace).

use std::cmp::Reverse;
use std::collections::BinaryHeap;
use std::io::Write;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::time::{Duration, Instant};

use backseat_helm::logic::{Condition, Value as HValue};

use super::{App, VarTable};
use crate::alog::AlogWriter;
use crate::bus::{Bus, Client, Value, Var};
use crate::clock::{MockClock, Timestamp};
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
    pub apps: Vec<Box<dyn App>>,
    offsets: Vec<Duration>,
    logger: Client,
    relay: Option<Client>,
    alog: Option<AlogWriter<Box<dyn Write + Send>>>,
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
}

impl VehicleRun {
    /// A vehicle on `bus`; `alog` receives every write. Connect it before the apps so
    /// the logger sees their first writes.
    pub fn new(
        name: &str,
        bus: Bus,
        alog: Option<AlogWriter<Box<dyn Write + Send>>>,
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
            alog,
            record: VehicleRecord::new(name),
            cond_vars: VarTable::default(),
            drove: false,
            helm_seen: false,
            nav_seen: false,
            has_helm: false,
            state: String::new(),
            mode: String::new(),
            mail: Vec::new(),
        })
    }

    /// Add an app (ticked after the ones added before it at equal times), first ticking
    /// `offset` after the start (pAntler's launch gap).
    pub fn add_app(&mut self, app: Box<dyn App>, is_helm: bool, offset: Duration) {
        self.has_helm |= is_helm;
        self.apps.push(app);
        self.offsets.push(offset);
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
    mock: MockClock,
    start: Timestamp,
    /// The vehicles.
    pub vehicles: Vec<VehicleRun>,
    pokes: Vec<(Poke, Vec<Option<Timestamp>>, Vec<bool>)>,
    deploy_pokes: Vec<Poke>,
    deploy_after: Duration,
    stop: StopRule,
    pace: Pace,
    cancel: Arc<AtomicBool>,
}

impl Runner {
    /// A runner over `mock` (shared by every vehicle's bus clock), starting now.
    pub fn new(mock: MockClock, stop: StopRule, pace: Pace) -> Self {
        let start = mock.now();
        Runner {
            mock,
            start,
            vehicles: Vec::new(),
            pokes: Vec::new(),
            deploy_pokes: Vec::new(),
            deploy_after: Duration::from_secs(2),
            stop,
            pace,
            cancel: Arc::new(AtomicBool::new(false)),
        }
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
        let wall0 = Instant::now();
        let n = self.vehicles.len();
        if n > 1 {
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
        let mut heap: BinaryHeap<Reverse<(i64, usize, usize, u64)>> = BinaryHeap::new();
        let mut first_ns: Vec<Vec<i64>> = Vec::new();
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
        let max_end = self
            .stop
            .duration
            .map(|d| self.start + d)
            .unwrap_or(Timestamp::from_nanos(i64::MAX));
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
            if let Pace::Warp(w) = self.pace {
                let due = Duration::from_secs_f64((self.secs(now) / w).max(0.0));
                let el = wall0.elapsed();
                if due > el {
                    std::thread::sleep(due - el);
                }
            }
            self.mock.set(now);
            ticks += 1;
            // Indexing invariant for this loop: every (vi, ai) in the heap was pushed from
            // `self.vehicles[vi].apps[ai]` / `first_ns[vi][ai]` above, the vehicle list is not
            // changed while running, and i, j, a, b range over 0..n = self.vehicles.len();
            // `fired_at` and `done` were sized n at the start of the run.
            let app = &mut self.vehicles[vi].apps[ai];
            app.tick(now);
            let period_ns = i64::try_from(app.period().as_nanos())
                .unwrap_or(i64::MAX)
                .max(1);
            heap.push(Reverse((
                first_ns[vi][ai].saturating_add(period_ns.saturating_mul(k as i64 + 1)),
                vi,
                ai,
                k + 1,
            )));

            let t = self.secs(now);
            // Drain every vehicle's log stream, relaying node reports.
            let mut stop_now: Option<String> = None;
            for i in 0..n {
                let v = &mut self.vehicles[i];
                v.mail.clear();
                v.logger.try_recv_many(&mut v.mail, usize::MAX);
                let mail = std::mem::take(&mut v.mail);
                for m in &mail {
                    let mt = m.time.saturating_since(self.start).as_secs_f64().max(0.0);
                    v.record.observe(mt, m);
                    if let Some(a) = v.alog.as_mut() {
                        a.record(m).map_err(|source| RunError::Log {
                            vehicle: v.name.clone(),
                            source,
                        })?;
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
                && self.vehicles.iter().all(|v| v.record.ended.is_some())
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
                a.flush().map_err(|source| RunError::Log {
                    vehicle: v.name.clone(),
                    source,
                })?;
            }
        }
        let end = self.mock.now();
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
