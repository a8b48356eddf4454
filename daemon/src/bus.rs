//! The in-process publish/subscribe bus of MOOS-style variables (STYLE §2.3,
//! spec §12.6): the single place where every daemon task meets (helm, PID,
//! simulator, drivers, loggers, and the MOOS server that lets MOOS tools join).
//!
//! It keeps the MOOSDB's semantics:
//! * a variable has a name, a value (f64, string or bytes), a source, an
//!   auxiliary source, a community and a time; the first write fixes its type
//!   and writes of another type are rejected ([`BusError::TypeMismatch`]);
//! * a [`Client`] (a named participant, unique name) subscribes to exact names
//!   with a minimum interval (0 = every write; else a write is delivered only
//!   if `now − last_sent ≥ interval`), or with wildcard patterns over the
//!   writer's name and the variable name (`*`, `?`) that also catch variables
//!   created later; subscribing to a variable already written delivers its
//!   current value at once;
//! * the DB's own variables (`DB_TIME`, `DB_UPTIME`, `DB_CLIENTS`,
//!   `DB_VARSUMMARY`, `DB_QOS`, `DB_RWSUMMARY`, `DB_EVENT`) and `BUS_STATUS`
//!   (delivery counters) are written by [`Bus::publish_db_vars`] and on
//!   connect/disconnect, with source `MOOSDB_<community>`.
//!
//! A slow subscriber never blocks a publisher: each client has a bounded
//! queue; when it is full the new message is dropped and counted, and with
//! [`Overflow::Disconnect`] the client is also disconnected (its queue is
//! closed, subscriptions removed) so it costs the bus nothing more.
//!
//! Time is an input: the bus reads its [`Clock`] (wall or mock) for write
//! times, intervals and the DB variables. All state sits behind one
//! `std::sync::Mutex` held only for short, non-blocking work, so the bus can be
//! used from any tokio task or thread; receiving is async (`tokio::sync::Notify`).

use std::collections::{BTreeMap, BTreeSet, HashMap, VecDeque};
use std::fmt;
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::{Arc, Mutex, MutexGuard};
use std::time::Duration;

use backseat_protocols::moos::WildcardSpec;
use bytes::Bytes;
use rustc_hash::FxHashMap;
use thiserror::Error;
use tokio::sync::Notify;

use crate::clock::{Clock, Timestamp};

/// The value of a variable.
#[derive(Debug, Clone, PartialEq)]
pub enum Value {
    /// A double (MOOS `D`).
    Double(f64),
    /// A string (MOOS `S`).
    String(String),
    /// A binary string (MOOS `B`).
    Binary(Bytes),
}

/// The type of a value, fixed by a variable's first write.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum ValueType {
    /// f64.
    Double,
    /// UTF-8 text.
    String,
    /// Bytes.
    Binary,
}

impl fmt::Display for ValueType {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(match self {
            ValueType::Double => "double",
            ValueType::String => "string",
            ValueType::Binary => "binary",
        })
    }
}

impl Value {
    /// The value's type.
    pub fn value_type(&self) -> ValueType {
        match self {
            Value::Double(_) => ValueType::Double,
            Value::String(_) => ValueType::String,
            Value::Binary(_) => ValueType::Binary,
        }
    }

    /// The double, if this is one.
    pub fn as_f64(&self) -> Option<f64> {
        match self {
            Value::Double(d) => Some(*d),
            _ => None,
        }
    }

    /// The text, if this is a string.
    pub fn as_str(&self) -> Option<&str> {
        match self {
            Value::String(s) => Some(s),
            _ => None,
        }
    }
}

impl fmt::Display for Value {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Value::Double(d) => write!(f, "{d}"),
            Value::String(s) => f.write_str(s),
            Value::Binary(b) => write!(f, "*binary* {} B", b.len()),
        }
    }
}

/// One write of a variable, as delivered to subscribers.
#[derive(Debug, Clone, PartialEq)]
pub struct Var {
    /// Variable name (`NAV_X`).
    pub name: String,
    /// The value.
    pub value: Value,
    /// The writer's name (a [`Client::publish`] with an empty source gets the
    /// client's name).
    pub source: String,
    /// Auxiliary source text (MOOS `src_aux`, e.g. `12:waypt_survey`).
    pub source_aux: String,
    /// Originating community; empty for a write made on this bus, whose community
    /// is [`Bus::community`] (the bus does not copy its name into every write).
    pub community: String,
    /// The writer's time.
    pub time: Timestamp,
}

impl Var {
    /// A write of `name` = `value` by `source` at `time` (no aux, no community).
    pub fn new(
        name: impl Into<String>,
        value: Value,
        source: impl Into<String>,
        time: Timestamp,
    ) -> Var {
        Var {
            name: name.into(),
            value,
            source: source.into(),
            source_aux: String::new(),
            community: String::new(),
            time,
        }
    }
}

/// Errors of bus operations.
#[derive(Debug, Clone, PartialEq, Eq, Error)]
pub enum BusError {
    /// The variable's type was fixed by its first write.
    #[error("variable {name}: is {expected}, write of {found} by {source_name} rejected")]
    TypeMismatch {
        /// Variable name.
        name: String,
        /// Its fixed type.
        expected: ValueType,
        /// The rejected write's type.
        found: ValueType,
        /// The rejected writer.
        source_name: String,
    },
    /// Another connected client already has this name.
    #[error("a client named {0:?} is already connected")]
    NameTaken(String),
    /// Names must not be empty.
    #[error("empty client name")]
    EmptyName,
    /// The client was disconnected from the bus.
    #[error("client {name} is disconnected: {reason}")]
    Disconnected {
        /// Client name.
        name: String,
        /// Why.
        reason: CloseReason,
    },
}

/// Why a client's queue was closed.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum CloseReason {
    /// Its queue overflowed under [`Overflow::Disconnect`].
    Overflow,
}

impl fmt::Display for CloseReason {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            CloseReason::Overflow => f.write_str("queue overflow"),
        }
    }
}

/// What happens when a client's queue is full.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Overflow {
    /// Drop the new message and count it; the client stays.
    DropNewest,
    /// Drop and count, then disconnect the client.
    Disconnect,
}

/// Per-client options.
#[derive(Debug, Clone)]
pub struct ClientOptions {
    /// Queue bound, in messages (at least 1).
    pub queue_capacity: usize,
    /// Overflow policy.
    pub overflow: Overflow,
    /// Whether the client receives its own writes when subscribed (MOOS: yes).
    pub echo: bool,
}

impl Default for ClientOptions {
    fn default() -> Self {
        ClientOptions {
            queue_capacity: 8192,
            overflow: Overflow::DropNewest,
            echo: true,
        }
    }
}

/// Bus-wide settings.
#[derive(Debug, Clone)]
pub struct BusConfig {
    /// Community name (MOOS `Community`); the DB's name is `MOOSDB_<community>`.
    pub community: String,
}

impl Default for BusConfig {
    fn default() -> Self {
        BusConfig {
            community: "backseat".into(),
        }
    }
}

/// One variable as the DB holds it (for `ALL` replies and summaries).
#[derive(Debug, Clone)]
pub struct VarInfo {
    /// Name.
    pub name: String,
    /// Fixed type, `None` if registered for but never written.
    pub value_type: Option<ValueType>,
    /// Last write, `None` if never written.
    pub last: Option<Arc<Var>>,
    /// Bus time of the last write.
    pub written_at: Timestamp,
    /// Writes so far.
    pub write_count: u64,
    /// Smoothed write frequency, Hz.
    pub write_freq: f64,
    /// Every client that wrote it.
    pub writers: Vec<String>,
    /// Every client subscribed to it.
    pub subscribers: Vec<String>,
}

/// Delivery counters (also published as `BUS_STATUS`).
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct BusStats {
    /// Connected clients.
    pub clients: usize,
    /// Variables known.
    pub variables: usize,
    /// Accepted writes.
    pub published: u64,
    /// Writes rejected for a type mismatch.
    pub rejected: u64,
    /// Messages queued to subscribers.
    pub delivered: u64,
    /// Messages dropped on full queues.
    pub dropped: u64,
    /// Clients disconnected because their queue overflowed.
    pub overflow_disconnects: u64,
    /// Clients with drops and their drop counts (current clients only).
    pub drops_by_client: Vec<(String, u64)>,
}

impl fmt::Display for BusStats {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(
            f,
            "clients={},vars={},published={},rejected={},delivered={},dropped={},overflow_disconnects={}",
            self.clients,
            self.variables,
            self.published,
            self.rejected,
            self.delivered,
            self.dropped,
            self.overflow_disconnects
        )?;
        for (n, d) in &self.drops_by_client {
            write!(f, ",drops:{n}={d}")?;
        }
        Ok(())
    }
}

type ClientId = u64;

struct QueueState {
    items: VecDeque<Arc<Var>>,
    closed: Option<CloseReason>,
}

struct Queue {
    state: Mutex<QueueState>,
    notify: Notify,
    closed_notify: Notify,
    capacity: usize,
    dropped: AtomicU64,
}

enum Push {
    Queued,
    Dropped,
}

impl Queue {
    fn lock(&self) -> MutexGuard<'_, QueueState> {
        // A poisoned lock only means a panic elsewhere mid-push; the deque is
        // still structurally valid, so keep going.
        self.state.lock().unwrap_or_else(|e| e.into_inner())
    }

    fn push(&self, v: Arc<Var>) -> Push {
        let mut q = self.lock();
        if q.closed.is_some() {
            return Push::Dropped;
        }
        if q.items.len() >= self.capacity {
            drop(q);
            self.dropped.fetch_add(1, Ordering::Relaxed);
            return Push::Dropped;
        }
        let was_empty = q.items.is_empty();
        q.items.push_back(v);
        drop(q);
        if was_empty {
            self.notify.notify_one();
        }
        Push::Queued
    }

    fn close(&self, reason: CloseReason) {
        self.lock().closed = Some(reason);
        self.notify.notify_one();
        self.closed_notify.notify_waiters();
    }
}

struct Sub {
    client: ClientId,
    queue: Arc<Queue>,
    echo: bool,
    interval_ns: i128,
    last_sent: Option<Timestamp>,
}

impl Sub {
    fn expired(&self, now: Timestamp) -> bool {
        self.interval_ns <= 0
            || self
                .last_sent
                .is_none_or(|l| now.as_nanos().saturating_sub(l.as_nanos()) >= self.interval_ns)
    }
}

#[derive(Default)]
struct Entry {
    vtype: Option<ValueType>,
    last: Option<Arc<Var>>,
    written_at: Timestamp,
    write_count: u64,
    writers: BTreeSet<String>,
    subs: Vec<Sub>,
    freq: f64,
    stats_time: Timestamp,
    stats_writes: u64,
}

#[derive(Default)]
struct Latency {
    recent_ms: f64,
    max_ms: f64,
    min_ms: f64,
    avg_ms: f64,
    n: u64,
}

struct ClientEntry {
    name: String,
    queue: Arc<Queue>,
    opts: ClientOptions,
    filters: Vec<(WildcardSpec, i128)>,
    latency: Latency,
}

struct State {
    /// Hashed for the publish path; every listing sorts by name.
    vars: FxHashMap<String, Entry>,
    clients: BTreeMap<ClientId, ClientEntry>,
    names: HashMap<String, ClientId>,
    next_id: ClientId,
    start: Timestamp,
    published: u64,
    rejected: u64,
    delivered: u64,
    dropped_gone: u64,
    overflow_disconnects: u64,
}

struct Shared {
    state: Mutex<State>,
    clock: Clock,
    community: String,
    db_name: String,
}

/// The bus. Cheap to clone (a handle); all clones are the same bus.
#[derive(Clone)]
pub struct Bus {
    shared: Arc<Shared>,
}

impl fmt::Debug for Bus {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.debug_struct("Bus")
            .field("community", &self.shared.community)
            .finish_non_exhaustive()
    }
}

fn secs_ns(d: Duration) -> i128 {
    i128::try_from(d.as_nanos()).unwrap_or(i128::MAX)
}

impl Bus {
    /// A new, empty bus reading `clock`.
    pub fn new(clock: Clock, config: BusConfig) -> Bus {
        let start = clock.now();
        Bus {
            shared: Arc::new(Shared {
                state: Mutex::new(State {
                    vars: FxHashMap::default(),
                    clients: BTreeMap::new(),
                    names: HashMap::new(),
                    next_id: 1,
                    start,
                    published: 0,
                    rejected: 0,
                    delivered: 0,
                    dropped_gone: 0,
                    overflow_disconnects: 0,
                }),
                db_name: format!("MOOSDB_{}", config.community),
                community: config.community,
                clock,
            }),
        }
    }

    fn lock(&self) -> MutexGuard<'_, State> {
        // Every critical section leaves the state consistent before any call
        // that could panic, so a poisoned lock is safe to reuse.
        self.shared.state.lock().unwrap_or_else(|e| e.into_inner())
    }

    /// The bus's clock.
    pub fn clock(&self) -> &Clock {
        &self.shared.clock
    }

    /// The bus's current time.
    pub fn now(&self) -> Timestamp {
        self.shared.clock.now()
    }

    /// Community name.
    pub fn community(&self) -> &str {
        &self.shared.community
    }

    /// The DB's own name, `MOOSDB_<community>`, source of the `DB_*` variables.
    pub fn db_name(&self) -> &str {
        &self.shared.db_name
    }

    /// When the bus started (or was last cleared).
    pub fn start_time(&self) -> Timestamp {
        self.lock().start
    }

    /// Join the bus as `name` (unique among connected clients). Publishes
    /// `DB_EVENT = connected=<name>`.
    pub fn connect(&self, name: &str, opts: ClientOptions) -> Result<Client, BusError> {
        if name.is_empty() {
            return Err(BusError::EmptyName);
        }
        let queue = Arc::new(Queue {
            state: Mutex::new(QueueState {
                items: VecDeque::new(),
                closed: None,
            }),
            notify: Notify::new(),
            closed_notify: Notify::new(),
            capacity: opts.queue_capacity.max(1),
            dropped: AtomicU64::new(0),
        });
        let id = {
            let mut st = self.lock();
            if st.names.contains_key(name) {
                return Err(BusError::NameTaken(name.to_owned()));
            }
            let id = st.next_id;
            st.next_id += 1;
            st.names.insert(name.to_owned(), id);
            st.clients.insert(
                id,
                ClientEntry {
                    name: name.to_owned(),
                    queue: queue.clone(),
                    opts,
                    filters: Vec::new(),
                    latency: Latency::default(),
                },
            );
            id
        };
        self.db_event(format!("connected={name}"));
        Ok(Client {
            id,
            name: name.to_owned(),
            bus: self.clone(),
            queue,
        })
    }

    fn db_event(&self, text: String) {
        let now = self.now();
        let v = Var::new(
            "DB_EVENT",
            Value::String(text),
            self.shared.db_name.clone(),
            now,
        );
        let mut st = self.lock();
        // DB_EVENT is a string by construction; a client that first wrote it
        // as another type just makes these writes rejected, as in the MOOSDB.
        let _ = self.publish_locked(&mut st, None, v, now);
    }

    /// Publish as the bus itself (no client; e.g. internal tasks that do not
    /// subscribe). An empty source becomes the DB name.
    pub fn publish(&self, mut var: Var) -> Result<(), BusError> {
        if var.source.is_empty() {
            var.source = self.shared.db_name.clone();
        }
        let now = self.now();
        let mut st = self.lock();
        self.publish_locked(&mut st, None, var, now)
    }

    /// The last write of `name`, if any.
    pub fn get(&self, name: &str) -> Option<Arc<Var>> {
        self.lock().vars.get(name).and_then(|e| e.last.clone())
    }

    /// Every variable with its bookkeeping, sorted by name.
    pub fn snapshot(&self) -> Vec<VarInfo> {
        let st = self.lock();
        let mut vars: Vec<(&String, &Entry)> = st.vars.iter().collect();
        vars.sort_unstable_by(|a, b| a.0.cmp(b.0));
        vars.into_iter()
            .map(|(name, e)| VarInfo {
                name: name.clone(),
                value_type: e.vtype,
                last: e.last.clone(),
                written_at: e.written_at,
                write_count: e.write_count,
                write_freq: e.freq,
                writers: e.writers.iter().cloned().collect(),
                subscribers: e
                    .subs
                    .iter()
                    .filter_map(|s| st.clients.get(&s.client).map(|c| c.name.clone()))
                    .collect(),
            })
            .collect()
    }

    /// Names of connected clients, in connection order.
    pub fn client_names(&self) -> Vec<String> {
        self.lock()
            .clients
            .values()
            .map(|c| c.name.clone())
            .collect()
    }

    /// Current counters.
    pub fn stats(&self) -> BusStats {
        let st = self.lock();
        let mut dropped = st.dropped_gone;
        let mut drops_by_client = Vec::new();
        for c in st.clients.values() {
            let d = c.queue.dropped.load(Ordering::Relaxed);
            dropped += d;
            if d > 0 {
                drops_by_client.push((c.name.clone(), d));
            }
        }
        BusStats {
            clients: st.clients.len(),
            variables: st.vars.len(),
            published: st.published,
            rejected: st.rejected,
            delivered: st.delivered,
            dropped,
            overflow_disconnects: st.overflow_disconnects,
            drops_by_client,
        }
    }

    /// MOOS `DB_CLEAR`: forget every value, type and writer (subscriptions
    /// stay), empty every queue, restart the uptime.
    pub fn clear(&self) {
        let now = self.now();
        let mut st = self.lock();
        for e in st.vars.values_mut() {
            e.vtype = None;
            e.last = None;
            e.write_count = 0;
            e.writers.clear();
            e.freq = 0.0;
            e.stats_writes = 0;
            for s in &mut e.subs {
                s.last_sent = None;
            }
        }
        for c in st.clients.values() {
            c.queue.lock().items.clear();
        }
        st.start = now;
    }

    /// Write the DB's own variables, as the MOOSDB does every 2 s: `DB_TIME`,
    /// `DB_UPTIME`, `DB_CLIENTS` (`a,b,c,`), `DB_VARSUMMARY`, `DB_QOS`
    /// (`client=recent:max:min:avg,` latency ms), `DB_RWSUMMARY`
    /// (`client=sub1:sub2&pub1:pub2,...`) and `BUS_STATUS` ([`BusStats`]).
    pub fn publish_db_vars(&self) {
        let now = self.now();
        let start = self.start_time();
        let db = self.shared.db_name.clone();
        let snapshot = self.snapshot();
        let names = self.client_names();
        let mut vars = vec![
            ("DB_TIME", Value::Double(now.as_secs_f64())),
            (
                "DB_UPTIME",
                Value::Double(now.saturating_since(start).as_secs_f64()),
            ),
            (
                "DB_CLIENTS",
                Value::String(names.iter().map(|n| format!("{n},")).collect()),
            ),
        ];
        let mut summary = String::new();
        for v in &snapshot {
            let src = v
                .last
                .as_ref()
                .map(|l| l.source.clone())
                .unwrap_or_else(|| "(write pending)".into());
            let t = match v.value_type {
                Some(ValueType::Double) => 'D',
                Some(ValueType::String) => 'S',
                Some(ValueType::Binary) => 'B',
                None => '~',
            };
            let val = match v.last.as_ref().map(|l| &l.value) {
                Some(Value::String(s)) if s.chars().count() > 25 => {
                    format!("{}...", s.chars().take(22).collect::<String>())
                }
                Some(val) => val.to_string(),
                None => String::new(),
            };
            summary.push_str(&format!(
                "{:<20} {:<20} {:>4.1}Hz {:<2} {}\n",
                v.name, src, v.write_freq, t, val
            ));
        }
        vars.push(("DB_VARSUMMARY", Value::String(summary)));
        let qos = {
            let st = self.lock();
            st.clients
                .values()
                .filter(|c| c.latency.n > 0)
                .map(|c| {
                    let l = &c.latency;
                    format!(
                        "{}={:.3}:{:.3}:{:.3}:{:.3},",
                        c.name, l.recent_ms, l.max_ms, l.min_ms, l.avg_ms
                    )
                })
                .collect::<String>()
        };
        vars.push(("DB_QOS", Value::String(qos)));
        let mut rw = Vec::new();
        for n in &names {
            let subs: Vec<&str> = snapshot
                .iter()
                .filter(|v| v.subscribers.contains(n))
                .map(|v| v.name.as_str())
                .collect();
            let pubs: Vec<&str> = snapshot
                .iter()
                .filter(|v| v.writers.contains(n))
                .map(|v| v.name.as_str())
                .collect();
            rw.push(format!("{n}={}&{}", subs.join(":"), pubs.join(":")));
        }
        vars.push(("DB_RWSUMMARY", Value::String(rw.join(","))));
        vars.push(("BUS_STATUS", Value::String(self.stats().to_string())));
        let mut st = self.lock();
        for (name, value) in vars {
            let v = Var::new(name, value, db.clone(), now);
            let _ = self.publish_locked(&mut st, None, v, now);
        }
    }

    /// Per-client `(name, subscribed, published)` lists (MOOS `PROC_SUMMARY`).
    pub fn proc_summary(&self) -> Vec<(String, Vec<String>, Vec<String>)> {
        let snapshot = self.snapshot();
        self.client_names()
            .into_iter()
            .map(|n| {
                let subs = snapshot
                    .iter()
                    .filter(|v| v.subscribers.contains(&n))
                    .map(|v| v.name.clone())
                    .collect();
                let pubs = snapshot
                    .iter()
                    .filter(|v| v.writers.contains(&n))
                    .map(|v| v.name.clone())
                    .collect();
                (n, subs, pubs)
            })
            .collect()
    }

    fn publish_locked(
        &self,
        st: &mut State,
        from: Option<ClientId>,
        var: Var,
        now: Timestamp,
    ) -> Result<(), BusError> {
        let vt = var.value.value_type();
        let State { vars, clients, .. } = st;
        let e = match vars.get_mut(var.name.as_str()) {
            Some(e) => e,
            None => vars.entry(var.name.clone()).or_default(),
        };
        if e.write_count == 0 {
            // Wildcard filters apply when a variable is first written.
            e.vtype = Some(vt);
            for (id, c) in clients.iter() {
                let Some((_, iv)) = c
                    .filters
                    .iter()
                    .find(|(f, _)| f.matches(&var.source, &var.name))
                else {
                    continue;
                };
                if !e.subs.iter().any(|s| s.client == *id) {
                    e.subs.push(Sub {
                        client: *id,
                        queue: c.queue.clone(),
                        echo: c.opts.echo,
                        interval_ns: *iv,
                        last_sent: None,
                    });
                }
            }
        }
        if e.vtype != Some(vt) {
            st.rejected += 1;
            return Err(BusError::TypeMismatch {
                name: var.name,
                expected: e.vtype.unwrap_or(vt),
                found: vt,
                source_name: var.source,
            });
        }
        e.written_at = now;
        // Most writes come from the variable's previous writer: skip the set then.
        let same_writer = e.last.as_ref().is_some_and(|l| l.source == var.source);
        if !same_writer && !e.writers.contains(&var.source) {
            e.writers.insert(var.source.clone());
        }
        e.write_count += 1;
        // Write frequency, smoothed as the MOOSDB does (IIR over >0.5 s windows).
        let dt = now.saturating_since(e.stats_time).as_secs_f64();
        if dt > 0.5 {
            let writes = (e.write_count - e.stats_writes) as f64;
            e.freq = if dt > 10.0 {
                0.0
            } else {
                0.5 * e.freq + 0.5 * writes / dt
            };
            e.stats_writes = e.write_count;
            e.stats_time = now;
        }
        let latency_ms = now.as_nanos().saturating_sub(var.time.as_nanos()) as f64 / 1e6;
        let var = Arc::new(var);
        e.last = Some(var.clone());
        let mut delivered = 0u64;
        let mut overflowed: Vec<ClientId> = Vec::new();
        for s in &mut e.subs {
            if (!s.echo && Some(s.client) == from) || !s.expired(now) {
                continue;
            }
            match s.queue.push(var.clone()) {
                Push::Queued => {
                    delivered += 1;
                    s.last_sent = Some(now);
                }
                Push::Dropped => overflowed.push(s.client),
            }
        }
        st.published += 1;
        st.delivered += delivered;
        if let Some(c) = from.and_then(|id| st.clients.get_mut(&id)) {
            let l = &mut c.latency;
            l.recent_ms = latency_ms;
            if l.n == 0 {
                l.max_ms = latency_ms;
                l.min_ms = latency_ms;
                l.avg_ms = latency_ms;
            } else {
                l.max_ms = l.max_ms.max(latency_ms);
                l.min_ms = l.min_ms.min(latency_ms);
                l.avg_ms = 0.9 * l.avg_ms + 0.1 * latency_ms;
            }
            l.n += 1;
        }
        for id in overflowed {
            let disconnect = st
                .clients
                .get(&id)
                .is_some_and(|c| c.opts.overflow == Overflow::Disconnect);
            if disconnect {
                if let Some(c) = remove_client(st, id) {
                    st.overflow_disconnects += 1;
                    c.queue.close(CloseReason::Overflow);
                    tracing::warn!(client = %c.name, "bus queue overflow: client disconnected");
                }
            }
        }
        Ok(())
    }

    fn subscribe(&self, id: ClientId, name: &str, interval: Duration) {
        let now = self.now();
        let mut st = self.lock();
        let Some(c) = st.clients.get(&id) else { return };
        let (queue, echo) = (c.queue.clone(), c.opts.echo);
        subscribe_locked(&mut st, id, queue, echo, name, secs_ns(interval), now);
    }

    fn unsubscribe(&self, id: ClientId, name: &str) {
        let mut st = self.lock();
        if let Some(e) = st.vars.get_mut(name) {
            e.subs.retain(|s| s.client != id);
        }
    }

    fn subscribe_wildcard(&self, id: ClientId, spec: WildcardSpec, interval: Duration) {
        let now = self.now();
        let iv = secs_ns(interval);
        let mut st = self.lock();
        let Some(c) = st.clients.get_mut(&id) else {
            return;
        };
        let (queue, echo) = (c.queue.clone(), c.opts.echo);
        let mut matching: Vec<String> = st
            .vars
            .iter()
            .filter(|(n, e)| {
                let src = e.last.as_ref().map(|l| l.source.as_str()).unwrap_or("");
                spec.matches(src, n)
            })
            .map(|(n, _)| n.clone())
            .collect();
        // Current values are queued in name order, as they were from a sorted map.
        matching.sort_unstable();
        if let Some(c) = st.clients.get_mut(&id) {
            c.filters.retain(|(f, _)| {
                !(f.app_pattern == spec.app_pattern && f.var_pattern == spec.var_pattern)
            });
            c.filters.push((spec, iv));
        }
        for n in matching {
            subscribe_locked(&mut st, id, queue.clone(), echo, &n, iv, now);
        }
    }

    fn unsubscribe_wildcard(&self, id: ClientId, app_pattern: &str, var_pattern: &str) {
        let spec = WildcardSpec {
            app_pattern: app_pattern.to_owned(),
            var_pattern: var_pattern.to_owned(),
            interval: 0.0,
        };
        let mut st = self.lock();
        if let Some(c) = st.clients.get_mut(&id) {
            c.filters
                .retain(|(f, _)| !(f.app_pattern == app_pattern && f.var_pattern == var_pattern));
        }
        for (n, e) in st.vars.iter_mut() {
            let src = e.last.as_ref().map(|l| l.source.as_str()).unwrap_or("");
            if spec.matches(src, n) {
                e.subs.retain(|s| s.client != id);
            }
        }
    }

    fn disconnect(&self, id: ClientId) {
        let removed = {
            let mut st = self.lock();
            remove_client(&mut st, id)
        };
        if let Some(c) = removed {
            self.db_event(format!("disconnected={}", c.name));
        }
    }

    fn publish_from(
        &self,
        id: ClientId,
        name: &str,
        vars: &mut dyn Iterator<Item = Var>,
    ) -> Vec<BusError> {
        let now = self.now();
        let mut errors = Vec::new();
        let mut st = self.lock();
        if !st.clients.contains_key(&id) {
            return vec![BusError::Disconnected {
                name: name.to_owned(),
                reason: CloseReason::Overflow,
            }];
        }
        for mut v in vars {
            if v.source.is_empty() {
                v.source = name.to_owned();
            }
            if let Err(e) = self.publish_locked(&mut st, Some(id), v, now) {
                errors.push(e);
            }
        }
        errors
    }
}

fn subscribe_locked(
    st: &mut State,
    id: ClientId,
    queue: Arc<Queue>,
    echo: bool,
    name: &str,
    interval_ns: i128,
    now: Timestamp,
) {
    let e = st.vars.entry(name.to_owned()).or_default();
    let idx = match e.subs.iter().position(|s| s.client == id) {
        Some(i) => {
            e.subs[i].interval_ns = interval_ns;
            i
        }
        None => {
            e.subs.push(Sub {
                client: id,
                queue: queue.clone(),
                echo,
                interval_ns,
                last_sent: None,
            });
            e.subs.len() - 1
        }
    };
    if let Some(last) = e.last.clone() {
        if let Push::Queued = queue.push(last) {
            st.delivered += 1;
            if let Some(s) = e.subs.get_mut(idx) {
                s.last_sent = Some(now);
            }
        }
    }
}

fn remove_client(st: &mut State, id: ClientId) -> Option<ClientEntry> {
    let c = st.clients.remove(&id)?;
    st.names.remove(&c.name);
    for e in st.vars.values_mut() {
        e.subs.retain(|s| s.client != id);
    }
    st.dropped_gone += c.queue.dropped.load(Ordering::Relaxed);
    Some(c)
}

/// A named participant of the bus: publishes, subscribes, receives. Dropping
/// it disconnects (subscriptions and queue removed, `DB_EVENT` written).
pub struct Client {
    id: ClientId,
    name: String,
    bus: Bus,
    queue: Arc<Queue>,
}

impl fmt::Debug for Client {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.debug_struct("Client").field("name", &self.name).finish()
    }
}

impl Client {
    /// This client's name.
    pub fn name(&self) -> &str {
        &self.name
    }

    /// The bus it belongs to.
    pub fn bus(&self) -> &Bus {
        &self.bus
    }

    /// Publish one write (empty source = this client's name).
    pub fn publish(&self, var: Var) -> Result<(), BusError> {
        match self
            .bus
            .publish_from(self.id, &self.name, &mut std::iter::once(var))
            .into_iter()
            .next()
        {
            Some(e) => Err(e),
            None => Ok(()),
        }
    }

    /// Publish a double now.
    pub fn publish_double(&self, name: &str, value: f64) -> Result<(), BusError> {
        let now = self.bus.now();
        self.publish(Var::new(name, Value::Double(value), "", now))
    }

    /// Publish a string now.
    pub fn publish_string(&self, name: &str, value: impl Into<String>) -> Result<(), BusError> {
        let now = self.bus.now();
        self.publish(Var::new(name, Value::String(value.into()), "", now))
    }

    /// Publish many writes under one lock; returns the rejected ones' errors.
    pub fn publish_many(&self, vars: impl IntoIterator<Item = Var>) -> Vec<BusError> {
        self.bus
            .publish_from(self.id, &self.name, &mut vars.into_iter())
    }

    /// Subscribe to `name` with a minimum `interval` between deliveries
    /// (zero = every write); re-subscribing changes the interval. The current
    /// value, if any, is queued at once.
    pub fn subscribe(&self, name: &str, interval: Duration) {
        self.bus.subscribe(self.id, name, interval)
    }

    /// Stop receiving `name`.
    pub fn unsubscribe(&self, name: &str) {
        self.bus.unsubscribe(self.id, name)
    }

    /// Subscribe to every variable whose writer matches `app_pattern` and
    /// whose name matches `var_pattern` (globs with `*` and `?`), now and as
    /// new variables are first written.
    pub fn subscribe_pattern(&self, app_pattern: &str, var_pattern: &str, interval: Duration) {
        let spec = WildcardSpec {
            app_pattern: app_pattern.to_owned(),
            var_pattern: var_pattern.to_owned(),
            interval: interval.as_secs_f64(),
        };
        self.bus.subscribe_wildcard(self.id, spec, interval)
    }

    /// Remove a pattern subscription and the subscriptions it made.
    pub fn unsubscribe_pattern(&self, app_pattern: &str, var_pattern: &str) {
        self.bus
            .unsubscribe_wildcard(self.id, app_pattern, var_pattern)
    }

    /// Move up to `max` queued messages into `out` without waiting; returns
    /// how many were moved.
    pub fn try_recv_many(&self, out: &mut Vec<Arc<Var>>, max: usize) -> usize {
        let mut q = self.queue.lock();
        let n = q.items.len().min(max);
        out.extend(q.items.drain(..n));
        n
    }

    /// Wait for mail, then move up to `max` messages into `out`. Returns the
    /// count, or 0 once the client was disconnected and its queue is empty.
    pub async fn recv_many(&self, out: &mut Vec<Arc<Var>>, max: usize) -> usize {
        loop {
            let notified = self.queue.notify.notified();
            {
                let mut q = self.queue.lock();
                if !q.items.is_empty() {
                    let n = q.items.len().min(max.max(1));
                    out.extend(q.items.drain(..n));
                    return n;
                }
                if q.closed.is_some() {
                    return 0;
                }
            }
            notified.await;
        }
    }

    /// Wait for the next message; `None` once disconnected and drained.
    pub async fn recv(&self) -> Option<Arc<Var>> {
        let mut v = Vec::with_capacity(1);
        self.recv_many(&mut v, 1).await;
        v.pop()
    }

    /// Messages waiting in the queue.
    pub fn queued(&self) -> usize {
        self.queue.lock().items.len()
    }

    /// Messages dropped because the queue was full.
    pub fn dropped(&self) -> u64 {
        self.queue.dropped.load(Ordering::Relaxed)
    }

    /// Resolve once the bus has disconnected this client (e.g. on overflow),
    /// to abort work such as a blocked socket write.
    pub async fn wait_closed(&self) -> CloseReason {
        loop {
            let notified = self.queue.closed_notify.notified();
            if let Some(r) = self.closed() {
                return r;
            }
            notified.await;
        }
    }

    /// Why the bus disconnected this client, if it did.
    pub fn closed(&self) -> Option<CloseReason> {
        self.queue.lock().closed
    }
}

impl Drop for Client {
    fn drop(&mut self) {
        self.bus.disconnect(self.id);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn bus() -> (Bus, crate::clock::MockClock) {
        let (clock, mock) = Clock::mock(Timestamp::from_secs_f64(1000.0));
        (Bus::new(clock, BusConfig::default()), mock)
    }

    fn names(out: &[Arc<Var>]) -> Vec<(String, String)> {
        out.iter()
            .map(|v| (v.name.clone(), v.value.to_string()))
            .collect()
    }

    #[test]
    fn exact_subscription_and_current_value() {
        let (bus, _m) = bus();
        let a = bus.connect("a", ClientOptions::default()).unwrap();
        let b = bus.connect("b", ClientOptions::default()).unwrap();
        a.publish_double("X", 1.0).unwrap();
        b.subscribe("X", Duration::ZERO);
        a.publish_double("X", 2.0).unwrap();
        let mut out = Vec::new();
        b.try_recv_many(&mut out, 10);
        assert_eq!(
            names(&out),
            vec![("X".into(), "1".into()), ("X".into(), "2".into())]
        );
        assert_eq!(out[1].source, "a");
        assert_eq!(out[1].community, "", "a local write names no community");
        assert_eq!(bus.community(), "backseat");
    }

    #[test]
    fn first_write_fixes_type() {
        let (bus, _m) = bus();
        let a = bus.connect("a", ClientOptions::default()).unwrap();
        a.publish_string("S", "x").unwrap();
        let e = a.publish_double("S", 1.0).unwrap_err();
        assert_eq!(
            e,
            BusError::TypeMismatch {
                name: "S".into(),
                expected: ValueType::String,
                found: ValueType::Double,
                source_name: "a".into()
            }
        );
        assert_eq!(bus.stats().rejected, 1);
        // A variable created by a subscription takes the type of its first write.
        a.subscribe("T", Duration::ZERO);
        a.publish_double("T", 3.0).unwrap();
        assert!(a.publish_string("T", "no").is_err());
    }

    #[test]
    fn interval_throttles() {
        let (bus, m) = bus();
        let a = bus.connect("a", ClientOptions::default()).unwrap();
        let b = bus.connect("b", ClientOptions::default()).unwrap();
        b.subscribe("X", Duration::from_secs(1));
        for i in 0..10 {
            a.publish_double("X", i as f64).unwrap();
            m.advance(Duration::from_millis(250));
        }
        let mut out = Vec::new();
        b.try_recv_many(&mut out, 100);
        assert_eq!(
            out.iter()
                .map(|v| v.value.as_f64().unwrap())
                .collect::<Vec<_>>(),
            vec![0.0, 4.0, 8.0]
        );
    }

    #[test]
    fn wildcard_existing_and_new() {
        let (bus, _m) = bus();
        let helm = bus.connect("pHelm", ClientOptions::default()).unwrap();
        let sim = bus.connect("uSim", ClientOptions::default()).unwrap();
        let w = bus.connect("w", ClientOptions::default()).unwrap();
        sim.publish_double("NAV_X", 1.0).unwrap();
        helm.publish_double("DESIRED_SPEED", 1.0).unwrap();
        w.subscribe_pattern("u*", "NAV_?", Duration::ZERO);
        sim.publish_double("NAV_Y", 2.0).unwrap();
        sim.publish_double("NAV_XY", 2.0).unwrap();
        helm.publish_double("NAV_Z", 3.0).unwrap();
        let mut out = Vec::new();
        w.try_recv_many(&mut out, 100);
        assert_eq!(
            names(&out),
            vec![("NAV_X".into(), "1".into()), ("NAV_Y".into(), "2".into())]
        );
        w.unsubscribe_pattern("u*", "NAV_?");
        sim.publish_double("NAV_X", 5.0).unwrap();
        out.clear();
        assert_eq!(w.try_recv_many(&mut out, 100), 0);
    }

    #[test]
    fn overflow_drop_and_disconnect() {
        let (bus, _m) = bus();
        let p = bus.connect("p", ClientOptions::default()).unwrap();
        let slow = bus
            .connect(
                "slow",
                ClientOptions {
                    queue_capacity: 3,
                    overflow: Overflow::DropNewest,
                    echo: true,
                },
            )
            .unwrap();
        let dead = bus
            .connect(
                "dead",
                ClientOptions {
                    queue_capacity: 3,
                    overflow: Overflow::Disconnect,
                    echo: true,
                },
            )
            .unwrap();
        slow.subscribe("X", Duration::ZERO);
        dead.subscribe("X", Duration::ZERO);
        for i in 0..10 {
            p.publish_double("X", i as f64).unwrap();
        }
        assert_eq!(slow.queued(), 3);
        assert_eq!(slow.dropped(), 7);
        assert_eq!(dead.closed(), Some(CloseReason::Overflow));
        assert_eq!(dead.dropped(), 1);
        let s = bus.stats();
        assert_eq!(s.overflow_disconnects, 1);
        assert_eq!(s.dropped, 8);
        assert_eq!(bus.client_names(), vec!["p", "slow"]);
        assert!(p.publish_double("X", 1.0).is_ok());
        let rt = tokio::runtime::Builder::new_current_thread()
            .build()
            .unwrap();
        let mut out = Vec::new();
        assert_eq!(rt.block_on(dead.recv_many(&mut out, 10)), 3);
        assert_eq!(rt.block_on(dead.recv_many(&mut out, 10)), 0);
    }

    #[test]
    fn names_unique_and_events() {
        let (bus, _m) = bus();
        let obs = bus.connect("obs", ClientOptions::default()).unwrap();
        obs.subscribe("DB_EVENT", Duration::ZERO);
        let a = bus.connect("a", ClientOptions::default()).unwrap();
        assert_eq!(
            bus.connect("a", ClientOptions::default()).unwrap_err(),
            BusError::NameTaken("a".into())
        );
        drop(a);
        assert!(bus.connect("a", ClientOptions::default()).is_ok());
        let mut out = Vec::new();
        obs.try_recv_many(&mut out, 10);
        let ev: Vec<String> = out.iter().map(|v| v.value.to_string()).collect();
        assert_eq!(
            ev,
            vec![
                "connected=obs",
                "connected=a",
                "disconnected=a",
                "connected=a",
                "disconnected=a"
            ]
        );
        assert_eq!(out[0].source, "MOOSDB_backseat");
    }

    #[test]
    fn echo_option() {
        let (bus, _m) = bus();
        let me = bus
            .connect(
                "bridge",
                ClientOptions {
                    echo: false,
                    ..ClientOptions::default()
                },
            )
            .unwrap();
        let other = bus.connect("o", ClientOptions::default()).unwrap();
        me.subscribe_pattern("o", "*", Duration::ZERO);
        me.subscribe("A", Duration::ZERO);
        me.publish_double("A", 1.0).unwrap();
        other.publish_double("B", 1.0).unwrap();
        let mut out = Vec::new();
        me.try_recv_many(&mut out, 10);
        assert_eq!(names(&out), vec![("B".into(), "1".into())]);
    }

    #[test]
    fn db_vars() {
        let (bus, m) = bus();
        let a = bus.connect("a", ClientOptions::default()).unwrap();
        a.subscribe("Y", Duration::ZERO);
        a.publish_double("X", 1.0).unwrap();
        m.advance(Duration::from_secs(3));
        bus.publish_db_vars();
        assert_eq!(
            bus.get("DB_CLIENTS").unwrap().value,
            Value::String("a,".into())
        );
        assert_eq!(bus.get("DB_UPTIME").unwrap().value, Value::Double(3.0));
        assert_eq!(bus.get("DB_TIME").unwrap().value, Value::Double(1003.0));
        assert_eq!(
            bus.get("DB_RWSUMMARY").unwrap().value,
            Value::String("a=Y&X".into())
        );
        let st = bus.get("BUS_STATUS").unwrap();
        assert!(
            st.value.to_string().starts_with("clients=1,"),
            "{}",
            st.value
        );
        assert!(bus
            .get("DB_VARSUMMARY")
            .unwrap()
            .value
            .to_string()
            .contains("X "));
        assert!(bus
            .get("DB_QOS")
            .unwrap()
            .value
            .to_string()
            .starts_with("a="));
        bus.clear();
        assert!(bus.get("X").is_none());
        assert_eq!(bus.proc_summary()[0].1, vec!["Y".to_string()]);
    }

    #[derive(Debug, Clone)]
    enum Op {
        Publish {
            client: usize,
            var: usize,
            double: bool,
        },
        Subscribe {
            client: usize,
            var: usize,
        },
        Unsubscribe {
            client: usize,
            var: usize,
        },
    }

    fn op() -> impl proptest::strategy::Strategy<Value = Op> {
        use proptest::prelude::*;
        prop_oneof![
            (0..3usize, 0..3usize, any::<bool>()).prop_map(|(client, var, double)| Op::Publish {
                client,
                var,
                double
            }),
            (0..3usize, 0..3usize).prop_map(|(client, var)| Op::Subscribe { client, var }),
            (0..3usize, 0..3usize).prop_map(|(client, var)| Op::Unsubscribe { client, var }),
        ]
    }

    proptest::proptest! {
        /// The bus against a plain model: first write fixes the type, every
        /// accepted write reaches every current subscriber (interval 0, echo
        /// on), subscribing delivers the current value.
        #[test]
        fn matches_model(ops in proptest::collection::vec(op(), 0..60)) {
            let (bus, _m) = bus();
            let clients: Vec<Client> = (0..3)
                .map(|i| bus.connect(&format!("c{i}"), ClientOptions::default()).unwrap())
                .collect();
            let mut types: [Option<bool>; 3] = [None; 3];
            let mut last: [Option<String>; 3] = [None, None, None];
            let mut subs = [[false; 3]; 3];
            let mut want: Vec<Vec<String>> = vec![Vec::new(); 3];
            for (n, op) in ops.into_iter().enumerate() {
                match op {
                    Op::Publish { client, var, double } => {
                        let name = format!("V{var}");
                        let text = format!("{n}");
                        let value = if double {
                            Value::Double(n as f64)
                        } else {
                            Value::String(text.clone())
                        };
                        let r = clients[client].publish(Var::new(&name, value, "", Timestamp::ZERO));
                        let ok = types[var].is_none_or(|t| t == double);
                        proptest::prop_assert_eq!(r.is_ok(), ok);
                        if ok {
                            types[var] = Some(double);
                            last[var] = Some(text.clone());
                            for (c, w) in want.iter_mut().enumerate() {
                                if subs[c][var] {
                                    w.push(format!("{name}={text}"));
                                }
                            }
                        }
                    }
                    Op::Subscribe { client, var } => {
                        clients[client].subscribe(&format!("V{var}"), Duration::ZERO);
                        subs[client][var] = true;
                        if let Some(t) = &last[var] {
                            want[client].push(format!("V{var}={t}"));
                        }
                    }
                    Op::Unsubscribe { client, var } => {
                        clients[client].unsubscribe(&format!("V{var}"));
                        subs[client][var] = false;
                    }
                }
            }
            for (c, w) in want.iter().enumerate() {
                let mut out = Vec::new();
                clients[c].try_recv_many(&mut out, usize::MAX);
                let got: Vec<String> = out.iter().map(|v| format!("{}={}", v.name, v.value)).collect();
                proptest::prop_assert_eq!(&got, w);
            }
        }
    }

    #[tokio::test]
    async fn recv_wakes_up() {
        let (bus, _m) = bus();
        let a = bus.connect("a", ClientOptions::default()).unwrap();
        let b = bus.connect("b", ClientOptions::default()).unwrap();
        b.subscribe("X", Duration::ZERO);
        let h = tokio::spawn(async move { b.recv().await.map(|v| v.value.clone()) });
        tokio::task::yield_now().await;
        a.publish_double("X", 9.0).unwrap();
        assert_eq!(h.await.unwrap(), Some(Value::Double(9.0)));
    }
}
