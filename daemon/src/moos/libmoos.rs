//! A MOOS client that behaves on the wire as libMOOS's asynchronous client
//! (`MOOSAsyncCommClient`, spec §12.4, §12.5, §12.7), so that tests and the
//! delivery-delay benchmark see backseat's server the way a real MOOS app
//! (pHelmIvP, uSimMarineV22, umm) sees it. It is deliberately not the tokio
//! client of [`super::client`]: it copies libMOOS's threads, clocks and
//! socket settings, which are what decide skew and latency.
//!
//! What it does as libMOOS does:
//! * **Time.** Local time is the wall clock at microsecond resolution
//!   (`gettimeofday`) times the warp (`MOOSLocalTime`); MOOS time is local
//!   time plus the skew (`MOOSTime`). The skew is set to 0 before the
//!   handshake.
//! * **Handshake.** The 32-byte protocol string, then one packet with the `i`
//!   name message (key `asynchronous`, `time` = MOOS time), then the welcome:
//!   its `dval` becomes the skew and correction stays on for the connection
//!   only when the welcome's `hostname=` differs from this host's name
//!   (libMOOS compares it with `gethostname()`); a `K` poison is an error.
//! * **Writer thread.** Waits at most 333 ms for a post, then sends everything
//!   queued as one packet with one `send`, prepending a `T` timing message
//!   (key `_async_timing`, `dval` 0, `time` = local time) when more than one
//!   (warped) second has passed since the last one. Nagle stays on (libMOOS
//!   sets `TCP_NODELAY` only when configured).
//! * **Reader thread.** Reads a packet as `CMOOSCommObject::ReadPkt` does (the
//!   4-byte length, then the rest in reads of at most 8192 bytes), stamps it
//!   with the local time, and, with correction on, uses a leading `T` echo to
//!   update the skew (`UpdateMOOSSkew`: measured = echo `dval` − mean of the
//!   send and receive times; filtered 0.9/0.1 once non-zero), or a leading `.`
//!   as an old DB's time. The app's `Fetch` drops `T` and `.` messages.
//! * **Post.** `src` = client name, ids counting up from 0, server requests
//!   id −2; a notification without a time gets the MOOS time of the call.

use std::collections::VecDeque;
use std::io::{self, Read, Write};
use std::net::{Shutdown, SocketAddr, TcpStream};
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::{Arc, Condvar, Mutex, MutexGuard};
use std::thread::{self, JoinHandle};
use std::time::{Duration, Instant, SystemTime, UNIX_EPOCH};

use backseat_protocols::moos::handshake::{self, ClientHello, HandshakeError, Welcome};
use backseat_protocols::moos::wire::HEADER_LEN;
use backseat_protocols::moos::{
    decode_packet, encode_packet, DataType, DecodeError, Message, MsgType, WildcardSpec,
};
use bytes::{Bytes, BytesMut};
use thiserror::Error;

/// How long the writer waits for a post before looking at the timing message
/// again (`MOOSAsyncCommClient::WritingLoop`).
const WRITER_WAIT: Duration = Duration::from_millis(333);
/// Warped seconds between timing messages (`TIMING_MESSAGE_PERIOD`).
const TIMING_PERIOD: f64 = 1.0;
/// Largest single read (`CHUNK_READ`).
const CHUNK_READ: usize = 8192;
/// Largest packet this client accepts from a server.
const MAX_PACKET: usize = 64 << 20;

/// Errors of the libMOOS-like client.
#[derive(Debug, Error)]
pub enum LibMoosError {
    /// Socket error.
    #[error("io: {0}")]
    Io(#[from] io::Error),
    /// The handshake failed (including a `K` poison).
    #[error("handshake: {0}")]
    Handshake(#[from] HandshakeError),
    /// The server sent bytes that are not a packet.
    #[error("bad packet from the server: {0}")]
    Decode(#[from] DecodeError),
    /// The server's reply to the name message held no message.
    #[error("empty welcome packet")]
    EmptyWelcome,
}

/// Settings of a connection.
#[derive(Debug, Clone)]
pub struct LibMoosConfig {
    /// The client's name.
    pub name: String,
    /// `MOOSTimeWarp` (positive; 1 = real time).
    pub warp: f64,
    /// Set `TCP_NODELAY` (libMOOS default: off).
    pub tcp_nodelay: bool,
    /// This host's name as `gethostname()` gives it (the welcome's
    /// `hostname=` is compared with it to decide on skew correction).
    pub local_hostname: String,
}

impl LibMoosConfig {
    /// A client named `name` at warp `warp`, Nagle on, this host's name.
    pub fn new(name: &str, warp: f64) -> LibMoosConfig {
        LibMoosConfig {
            name: name.to_owned(),
            warp,
            tcp_nodelay: false,
            local_hostname: super::hostname(),
        }
    }
}

/// A message as the app receives it.
#[derive(Debug, Clone)]
pub struct Received {
    /// The message.
    pub msg: Message,
    /// Local (warped) time when its packet had been read.
    pub local_rx: f64,
    /// MOOS time (local + skew) at the same moment.
    pub moos_rx: f64,
}

/// The wall clock of libMOOS: `gettimeofday` seconds with microseconds,
/// times the warp.
pub fn moos_local_time(warp: f64) -> f64 {
    let d = SystemTime::now()
        .duration_since(UNIX_EPOCH)
        .unwrap_or(Duration::ZERO);
    (d.as_secs() as f64 + f64::from(d.subsec_micros()) / 1_000_000.0) * warp
}

struct Shared {
    warp: f64,
    /// The skew as f64 bits.
    skew: AtomicU64,
    correct_time: bool,
    outbox: Mutex<VecDeque<Message>>,
    outbox_cv: Condvar,
    inbox: Mutex<VecDeque<Received>>,
    inbox_cv: Condvar,
    quit: AtomicBool,
    connected: AtomicBool,
    next_id: Mutex<i32>,
    timing_sent: AtomicU64,
    timing_echoes: AtomicU64,
}

fn lock<T>(m: &Mutex<T>) -> MutexGuard<'_, T> {
    // The protected data (queues) stays valid if a thread panicked mid-push.
    m.lock().unwrap_or_else(|e| e.into_inner())
}

impl Shared {
    fn skew(&self) -> f64 {
        f64::from_bits(self.skew.load(Ordering::Acquire))
    }

    fn set_skew(&self, s: f64) {
        self.skew.store(s.to_bits(), Ordering::Release);
    }

    fn local_time(&self) -> f64 {
        moos_local_time(self.warp)
    }

    fn moos_time(&self) -> f64 {
        self.local_time() + self.skew()
    }

    /// `CMOOSCommClient::UpdateMOOSSkew(request, server, reply)`.
    fn update_skew(&self, rq: f64, tx: f64, rx: f64) {
        let measured = 0.5 * ((tx - rx) + (tx - rq));
        let old = self.skew();
        self.set_skew(if old != 0.0 {
            0.9 * old + 0.1 * measured
        } else {
            measured
        });
    }
}

/// A connected libMOOS-like asynchronous client; dropping it closes the
/// connection and joins its threads.
pub struct LibMoosClient {
    name: String,
    community: String,
    welcome: Welcome,
    shared: Arc<Shared>,
    socket: TcpStream,
    threads: Vec<JoinHandle<()>>,
}

impl std::fmt::Debug for LibMoosClient {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("LibMoosClient")
            .field("name", &self.name)
            .field("community", &self.community)
            .finish_non_exhaustive()
    }
}

fn read_exact_chunked(s: &mut TcpStream, out: &mut [u8]) -> io::Result<()> {
    let mut at = 0;
    while at < out.len() {
        let end = (at + CHUNK_READ).min(out.len());
        match s.read(&mut out[at..end]) {
            Ok(0) => return Err(io::ErrorKind::UnexpectedEof.into()),
            Ok(n) => at += n,
            Err(e) if e.kind() == io::ErrorKind::Interrupted => {}
            Err(e) => return Err(e),
        }
    }
    Ok(())
}

/// Read one packet as `ReadPkt` does: the length, then the rest.
fn read_packet(s: &mut TcpStream) -> Result<Vec<Message>, LibMoosError> {
    let mut len = [0u8; 4];
    read_exact_chunked(s, &mut len)?;
    let n = i32::from_le_bytes(len);
    let total = usize::try_from(n)
        .ok()
        .filter(|&l| (HEADER_LEN..=MAX_PACKET).contains(&l))
        .ok_or(LibMoosError::Decode(DecodeError::BadPacketLength {
            declared: n,
            min: HEADER_LEN,
            max: MAX_PACKET,
        }))?;
    let mut buf = vec![0u8; total];
    buf[..4].copy_from_slice(&len);
    read_exact_chunked(s, &mut buf[4..])?;
    Ok(decode_packet(&buf, MAX_PACKET)?.messages)
}

fn send_packet(s: &mut TcpStream, msgs: &[Message]) -> io::Result<()> {
    let mut b = BytesMut::new();
    encode_packet(msgs, &mut b);
    // One send per packet, as `SendPkt`.
    s.write_all(&b)
}

impl LibMoosClient {
    /// Connect to the server at `addr` and handshake; then start the reader
    /// and writer threads.
    pub fn connect(addr: SocketAddr, cfg: &LibMoosConfig) -> Result<LibMoosClient, LibMoosError> {
        let warp = if cfg.warp.is_finite() && cfg.warp > 0.0 {
            cfg.warp
        } else {
            1.0
        };
        let mut socket = TcpStream::connect(addr)?;
        socket.set_nodelay(cfg.tcp_nodelay)?;
        let mut shared = Shared {
            warp,
            skew: AtomicU64::new(0f64.to_bits()),
            correct_time: true,
            outbox: Mutex::new(VecDeque::new()),
            outbox_cv: Condvar::new(),
            inbox: Mutex::new(VecDeque::new()),
            inbox_cv: Condvar::new(),
            quit: AtomicBool::new(false),
            connected: AtomicBool::new(true),
            next_id: Mutex::new(0),
            timing_sent: AtomicU64::new(0),
            timing_echoes: AtomicU64::new(0),
        };
        socket.write_all(&handshake::preamble())?;
        let hello = ClientHello {
            name: cfg.name.clone(),
            asynchronous: true,
            time: shared.moos_time(),
        };
        send_packet(&mut socket, &[hello.to_message()])?;
        let reply = read_packet(&mut socket)?;
        let first = reply.first().ok_or(LibMoosError::EmptyWelcome)?;
        let welcome = Welcome::from_message(first)?;
        shared.correct_time = welcome
            .hostname
            .as_deref()
            .is_none_or(|h| h != cfg.local_hostname);
        if shared.correct_time {
            shared.set_skew(welcome.skew);
        }
        let shared = Arc::new(shared);
        let mut threads = Vec::new();
        {
            let sh = shared.clone();
            let mut s = socket.try_clone()?;
            threads.push(thread::spawn(move || writer(&sh, &mut s)));
        }
        {
            let sh = shared.clone();
            let mut s = socket.try_clone()?;
            threads.push(thread::spawn(move || reader(&sh, &mut s)));
        }
        Ok(LibMoosClient {
            name: cfg.name.clone(),
            community: welcome.community.clone(),
            welcome,
            shared,
            socket,
            threads,
        })
    }

    /// The client name.
    pub fn name(&self) -> &str {
        &self.name
    }

    /// The community named in the welcome.
    pub fn community(&self) -> &str {
        &self.community
    }

    /// The welcome as received.
    pub fn welcome(&self) -> &Welcome {
        &self.welcome
    }

    /// Whether this connection corrects its clock (the DB is on another host).
    pub fn corrects_time(&self) -> bool {
        self.shared.correct_time
    }

    /// The current skew estimate, seconds.
    pub fn skew(&self) -> f64 {
        self.shared.skew()
    }

    /// `MOOSLocalTime()`: warped wall time.
    pub fn local_time(&self) -> f64 {
        self.shared.local_time()
    }

    /// `MOOSTime()`: local time plus skew.
    pub fn moos_time(&self) -> f64 {
        self.shared.moos_time()
    }

    /// Timing messages sent so far.
    pub fn timing_sent(&self) -> u64 {
        self.shared.timing_sent.load(Ordering::Relaxed)
    }

    /// Timing echoes received so far.
    pub fn timing_echoes(&self) -> u64 {
        self.shared.timing_echoes.load(Ordering::Relaxed)
    }

    /// Whether both threads still run on a live connection.
    pub fn is_connected(&self) -> bool {
        self.shared.connected.load(Ordering::Acquire)
    }

    /// `Post`: fill in source and id and queue `m` for the writer.
    pub fn post(&self, mut m: Message) {
        m.source.clone_from(&self.name);
        m.id = if m.kind == MsgType::ServerRequest {
            -2
        } else {
            let mut id = lock(&self.shared.next_id);
            let v = *id;
            *id = id.wrapping_add(1);
            v
        };
        lock(&self.shared.outbox).push_back(m);
        self.shared.outbox_cv.notify_one();
    }

    /// `Notify(key, double[, time])`: time = MOOS time now unless given.
    pub fn notify_double(&self, key: &str, value: f64, time: Option<f64>) {
        let t = time.unwrap_or_else(|| self.moos_time());
        self.post(Message::notify_double(key, value, t));
    }

    /// `Notify(key, string[, time])`.
    pub fn notify_string(&self, key: &str, value: &str, time: Option<f64>) {
        let t = time.unwrap_or_else(|| self.moos_time());
        self.post(Message::notify_string(key, value, t));
    }

    /// `Register(key, interval)`.
    pub fn register(&self, key: &str, interval: f64) {
        let mut m = Message::new(MsgType::Register, key);
        m.dval = interval;
        m.time = self.moos_time();
        self.post(m);
    }

    /// `Register(var_pattern, app_pattern, interval)` (wildcard).
    pub fn register_wildcard(&self, var_pattern: &str, app_pattern: &str, interval: f64) {
        let spec = WildcardSpec {
            app_pattern: app_pattern.into(),
            var_pattern: var_pattern.into(),
            interval,
        };
        let mut m = Message::new(MsgType::WildcardRegister, self.name.clone());
        m.data_type = DataType::String;
        m.sval = Bytes::from(spec.to_sval().into_bytes());
        m.time = self.moos_time();
        self.post(m);
    }

    /// `Fetch`: every message received so far, without the `T`/`.` leads and
    /// `_async_timing` messages.
    pub fn fetch(&self) -> Vec<Received> {
        lock(&self.shared.inbox).drain(..).collect()
    }

    /// Wait up to `timeout` for mail, then fetch it all.
    pub fn wait_mail(&self, timeout: Duration) -> Vec<Received> {
        let deadline = Instant::now() + timeout;
        let mut inbox = lock(&self.shared.inbox);
        while inbox.is_empty() && self.is_connected() {
            let left = deadline.saturating_duration_since(Instant::now());
            if left.is_zero() {
                break;
            }
            inbox = self
                .shared
                .inbox_cv
                .wait_timeout(inbox, left)
                .unwrap_or_else(|e| e.into_inner())
                .0;
        }
        inbox.drain(..).collect()
    }
}

impl Drop for LibMoosClient {
    fn drop(&mut self) {
        self.shared.quit.store(true, Ordering::Release);
        self.shared.outbox_cv.notify_all();
        let _ = self.socket.shutdown(Shutdown::Both);
        for t in self.threads.drain(..) {
            let _ = t.join();
        }
    }
}

fn writer(sh: &Shared, s: &mut TcpStream) {
    let mut last_timing = 0.0f64;
    while !sh.quit.load(Ordering::Acquire) && sh.connected.load(Ordering::Acquire) {
        let mut batch: Vec<Message> = {
            let mut q = lock(&sh.outbox);
            if q.is_empty() {
                q = sh
                    .outbox_cv
                    .wait_timeout(q, WRITER_WAIT)
                    .unwrap_or_else(|e| e.into_inner())
                    .0;
            }
            q.drain(..).collect()
        };
        if sh.quit.load(Ordering::Acquire) {
            break;
        }
        let now = sh.local_time();
        if now - last_timing > TIMING_PERIOD {
            let mut t = Message::new(MsgType::Timing, "_async_timing");
            t.dval = 0.0;
            t.time = now;
            batch.insert(0, t);
            last_timing = now;
            sh.timing_sent.fetch_add(1, Ordering::Relaxed);
        }
        if batch.is_empty() {
            continue;
        }
        if send_packet(s, &batch).is_err() {
            break;
        }
    }
    sh.connected.store(false, Ordering::Release);
    sh.inbox_cv.notify_all();
}

fn reader(sh: &Shared, s: &mut TcpStream) {
    while !sh.quit.load(Ordering::Acquire) {
        let Ok(mut msgs) = read_packet(s) else { break };
        let local_rx = sh.local_time();
        if let Some(first) = msgs.first() {
            match first.kind {
                MsgType::Timing => {
                    sh.timing_echoes.fetch_add(1, Ordering::Relaxed);
                    if sh.correct_time {
                        sh.update_skew(first.time, first.dval, local_rx);
                    }
                }
                MsgType::Null if sh.correct_time => {
                    let from_db = first.dval;
                    let approx_sent = from_db + (from_db - local_rx);
                    sh.update_skew(approx_sent, from_db, local_rx);
                }
                _ => {}
            }
        }
        msgs.retain(|m| {
            !matches!(m.kind, MsgType::Timing | MsgType::Null) && m.key != "_async_timing"
        });
        if msgs.is_empty() {
            continue;
        }
        let moos_rx = local_rx + sh.skew();
        lock(&sh.inbox).extend(msgs.into_iter().map(|msg| Received {
            msg,
            local_rx,
            moos_rx,
        }));
        sh.inbox_cv.notify_all();
    }
    sh.connected.store(false, Ordering::Release);
    sh.outbox_cv.notify_all();
    sh.inbox_cv.notify_all();
}
