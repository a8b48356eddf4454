//! A MOOSDB-compatible TCP server over the daemon's bus (spec §12.4–12.6), so
//! MOOS tools (uXMS, pMarineViewer, uPokeDB, any libMOOS app) can join it.
//!
//! Per connection: the handshake (protocol string, name message within the
//! handshake timeout, unique name or `K` poison, `W` welcome with the skew),
//! then a reader and a writer running concurrently:
//! * the reader frames packets; a leading `T` timing message is echoed with
//!   `dval` = server time and `dval2` = 0; `N` writes go to the bus (batched,
//!   in order), `R`/`U`/`*`/`/` change subscriptions, `Q` server requests
//!   (`ALL`, `VAR_SUMMARY`, `PROC_SUMMARY`, `DB_CLEAR`) are answered; a client
//!   silent for longer than the client timeout is disconnected;
//! * the writer sends, in one packet: the timing echo (asynchronous client)
//!   or a `.` null message with the server time (synchronous client), then
//!   queued mail (FIFO), then server-request replies. Mail of asynchronous
//!   clients is pushed as soon as it is queued, so latency is the network's.
//! * a read that follows a write to the client is acknowledged at once
//!   (`TCP_QUICKACK`, see `ack_now`): libMOOS clients keep Nagle on and would
//!   otherwise wait up to 40 ms on a delayed ACK after each timing echo (issue 9).
//!
//! Each client's bus queue is bounded ([`ServerConfig::queue_capacity`]); a
//! client that does not read fills it, its drops are counted and it is then
//! disconnected (bus [`Overflow::Disconnect`]), so it never blocks the bus or
//! other clients. Counters are published in `BUS_STATUS` with the DB's own
//! variables every [`ServerConfig::db_vars_period`].

use std::future::Future;
use std::io;
use std::net::SocketAddr;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::time::Duration;

use backseat_protocols::moos::handshake::{self, ClientHello, Welcome, PREAMBLE_LEN};
use backseat_protocols::moos::wire::{PacketBuilder, DEFAULT_MAX_PACKET_LEN};
use backseat_protocols::moos::{
    DataType, Frame, Message, MessageRef, MsgType, PacketFramer, WildcardSpec,
};
use bytes::BytesMut;
use thiserror::Error;
use tokio::io::{AsyncReadExt, AsyncWriteExt};
use tokio::net::tcp::{OwnedReadHalf, OwnedWriteHalf};
use tokio::net::{TcpListener, TcpStream};
use tokio::sync::{mpsc, watch};
use tokio::task::JoinSet;
use tracing::{debug, info, warn};

use super::{hostname, message_ref_to_var, var_as_message};
use crate::bus::{Bus, BusError, Client, ClientOptions, Overflow, ValueType, Var};

/// Server settings (from `[moos]`, see config.rs).
#[derive(Debug, Clone)]
pub struct ServerConfig {
    /// Disconnect a client silent this long (`ClientTimeout`, MOOS default 5 s);
    /// `None` never.
    pub client_timeout: Option<Duration>,
    /// Time allowed for the protocol string and the name message (5 s).
    pub handshake_timeout: Duration,
    /// Bound of each client's queue, in messages.
    pub queue_capacity: usize,
    /// Largest packet accepted from a client.
    pub max_packet_len: usize,
    /// At most this many messages per packet sent.
    pub max_batch: usize,
    /// Period of the DB's own variables (`DB_TIME`, ... `BUS_STATUS`), 2 s.
    pub db_vars_period: Duration,
    /// Host name given in the welcome.
    pub hostname: String,
}

impl Default for ServerConfig {
    fn default() -> Self {
        ServerConfig {
            client_timeout: Some(Duration::from_secs(5)),
            handshake_timeout: Duration::from_secs(5),
            queue_capacity: 65536,
            max_packet_len: DEFAULT_MAX_PACKET_LEN,
            max_batch: 4096,
            db_vars_period: Duration::from_secs(2),
            hostname: hostname(),
        }
    }
}

/// Why a connection ended.
#[derive(Debug, Error)]
pub enum ConnError {
    /// Socket error.
    #[error("io: {0}")]
    Io(#[from] io::Error),
    /// Handshake failed.
    #[error("handshake: {0}")]
    Handshake(#[from] handshake::HandshakeError),
    /// Nothing received for the timeout.
    #[error("timed out after {0:?} of silence")]
    Timeout(Duration),
    /// The name was taken (the client was poisoned).
    #[error("{0}")]
    Bus(#[from] BusError),
    /// The client's queue overflowed.
    #[error("queue overflow: client disconnected")]
    Overflow,
    /// The peer closed the connection.
    #[error("closed by peer")]
    Eof,
    /// The server is shutting down.
    #[error("server shutdown")]
    Shutdown,
}

/// Serve the bus on `listener` until `shutdown` resolves; then close every
/// connection and return once all have ended.
pub async fn serve(
    listener: TcpListener,
    bus: Bus,
    cfg: ServerConfig,
    shutdown: impl Future<Output = ()>,
) -> io::Result<()> {
    let cfg = Arc::new(cfg);
    let (stop_tx, stop_rx) = watch::channel(false);
    let mut conns = JoinSet::new();
    let local = listener.local_addr()?;
    info!(addr = %local, community = bus.community(), "MOOS server listening");
    {
        let bus = bus.clone();
        let period = cfg.db_vars_period;
        let mut stop = stop_rx.clone();
        conns.spawn(async move {
            let mut tick = tokio::time::interval(period);
            loop {
                tokio::select! {
                    _ = tick.tick() => bus.publish_db_vars(),
                    _ = stop.changed() => break,
                }
            }
        });
    }
    tokio::pin!(shutdown);
    loop {
        tokio::select! {
            _ = &mut shutdown => break,
            acc = listener.accept() => match acc {
                Ok((stream, peer)) => {
                    let bus = bus.clone();
                    let cfg = cfg.clone();
                    let stop = stop_rx.clone();
                    conns.spawn(async move {
                        match handle(stream, peer, bus, cfg, stop).await {
                            Ok(()) | Err(ConnError::Eof) | Err(ConnError::Shutdown) => {}
                            Err(e) => info!(%peer, error = %e, "MOOS connection ended"),
                        }
                    });
                }
                Err(e) => {
                    // Out of file descriptors and the like: keep serving.
                    warn!(error = %e, "accept failed");
                    tokio::time::sleep(Duration::from_millis(50)).await;
                }
            },
            Some(_) = conns.join_next(), if !conns.is_empty() => {}
        }
    }
    let _ = stop_tx.send(true);
    while conns.join_next().await.is_some() {}
    info!(addr = %local, "MOOS server stopped");
    Ok(())
}

/// Read one packet during the handshake.
async fn read_packet(
    rd: &mut OwnedReadHalf,
    framer: &mut PacketFramer,
) -> Result<Vec<Message>, ConnError> {
    loop {
        while let Some(f) = framer.next_frame() {
            match f {
                Frame::Packet(p) => return Ok(p.messages),
                Frame::Rejected { reason, .. } => warn!(%reason, "malformed packet in handshake"),
            }
        }
        if rd.read_buf(framer.buffer_mut()).await? == 0 {
            return Err(ConnError::Eof);
        }
    }
}

async fn send_one(wr: &mut OwnedWriteHalf, m: &Message) -> io::Result<()> {
    let mut buf = BytesMut::new();
    let mut b = PacketBuilder::new(&mut buf);
    b.push(m.as_ref());
    b.finish();
    wr.write_all(&buf).await
}

/// Control from the reader to the writer: a reply to one received packet.
struct Reply {
    lead: Option<Message>,
    replies: Vec<Message>,
}

#[tracing::instrument(name = "moos_conn", skip_all, fields(%peer))]
async fn handle(
    stream: TcpStream,
    peer: SocketAddr,
    bus: Bus,
    cfg: Arc<ServerConfig>,
    mut stop: watch::Receiver<bool>,
) -> Result<(), ConnError> {
    stream.set_nodelay(true)?;
    let (mut rd, mut wr) = stream.into_split();
    let mut framer = PacketFramer::with_max_len(cfg.max_packet_len);
    let hello = tokio::time::timeout(cfg.handshake_timeout, async {
        let mut pre = [0u8; PREAMBLE_LEN];
        rd.read_exact(&mut pre).await?;
        handshake::check_preamble(&pre)?;
        let msgs = read_packet(&mut rd, &mut framer).await?;
        let first = msgs.first().ok_or(handshake::HandshakeError::EmptyPacket)?;
        Ok::<_, ConnError>(ClientHello::from_message(first)?)
    })
    .await
    .map_err(|_| ConnError::Timeout(cfg.handshake_timeout))??;
    let opts = ClientOptions {
        queue_capacity: cfg.queue_capacity,
        overflow: Overflow::Disconnect,
        echo: true,
    };
    let client = match bus.connect(&hello.name, opts) {
        Ok(c) => c,
        Err(e) => {
            let reason = match &e {
                BusError::NameTaken(n) => handshake::duplicate_name_reason(n),
                other => other.to_string(),
            };
            let _ = send_one(&mut wr, &handshake::poison(&reason)).await;
            return Err(e.into());
        }
    };
    let now = bus.now().as_secs_f64();
    let welcome = Welcome::new(now, hello.time, bus.community(), &cfg.hostname);
    send_one(&mut wr, &welcome.to_message()).await?;
    info!(client = %hello.name, %peer, asynchronous = hello.asynchronous, "MOOS client connected");

    let (ctrl_tx, ctrl_rx) = mpsc::channel::<Reply>(64);
    let client = Arc::new(client);
    // Set by the writer after each write, cleared by the reader's quick ACK.
    let wrote = AtomicBool::new(true);
    let reader = read_loop(
        &mut rd,
        &mut framer,
        &client,
        &cfg,
        hello.asynchronous,
        ctrl_tx,
        &wrote,
    );
    let writer = write_loop(&mut wr, &client, &cfg, hello.asynchronous, ctrl_rx, &wrote);
    let result = tokio::select! {
        r = reader => r,
        r = writer => r,
        _ = stop.changed() => Err(ConnError::Shutdown),
    };
    info!(client = %hello.name, reason = %match &result { Ok(()) => "ok".to_string(), Err(e) => e.to_string() }, "MOOS client disconnected");
    result
}

async fn read_loop(
    rd: &mut OwnedReadHalf,
    framer: &mut PacketFramer,
    client: &Client,
    cfg: &ServerConfig,
    asynchronous: bool,
    ctrl: mpsc::Sender<Reply>,
    wrote: &AtomicBool,
) -> Result<(), ConnError> {
    let bus = client.bus();
    let mut pending: Vec<Var> = Vec::new();
    loop {
        while let Some(r) =
            framer.next_packet_with(|msgs| process_packet(msgs, client, bus, &mut pending))
        {
            match r {
                Ok(reply) => {
                    let send = if asynchronous {
                        reply.lead.is_some() || !reply.replies.is_empty()
                    } else {
                        true
                    };
                    if send && ctrl.send(reply).await.is_err() {
                        return Ok(());
                    }
                }
                Err(Frame::Rejected { reason, raw }) => {
                    warn!(client = client.name(), %reason, len = raw.len(), "malformed packet skipped");
                }
                Err(Frame::Packet(_)) => {}
            }
        }
        let n = match cfg.client_timeout {
            Some(t) => tokio::time::timeout(t, rd.read_buf(framer.buffer_mut()))
                .await
                .map_err(|_| ConnError::Timeout(t))??,
            None => rd.read_buf(framer.buffer_mut()).await?,
        };
        if n == 0 {
            return Err(ConnError::Eof);
        }
        if wrote.swap(false, Ordering::Relaxed) {
            ack_now(rd);
        }
    }
}

/// Acknowledge what was just read at once (Linux `TCP_QUICKACK`), after the
/// server has written to this client since its last such read.
///
/// Why: libMOOS clients keep Nagle on, so a client's next small packet waits
/// until its previous one is acknowledged. Once the server has written to a
/// client soon after reading from it (the timing echo, once a second; mail),
/// Linux takes the connection for an interactive one and delays its ACKs by
/// up to 40 ms, hoping to piggyback them on a reply; a client publishing at
/// 100 Hz or more then stalls for that long once a second (issue 9: the extra
/// half millisecond of mean delivery delay). The option takes the socket out
/// of that mode and sends the pending ACK; the kernel puts it back only at the
/// next write, hence the `wrote` flag: a client the server never writes to
/// costs no system call.
fn ack_now(rd: &OwnedReadHalf) {
    #[cfg(any(target_os = "linux", target_os = "android"))]
    if let Err(e) = socket2::SockRef::from(rd.as_ref()).set_tcp_quickack(true) {
        debug!(error = %e, "TCP_QUICKACK not set");
    }
    #[cfg(not(any(target_os = "linux", target_os = "android")))]
    let _ = rd;
}

fn flush(client: &Client, pending: &mut Vec<Var>) {
    if pending.is_empty() {
        return;
    }
    for e in client.publish_many(pending.drain(..)) {
        debug!(client = client.name(), error = %e, "write rejected");
    }
}

fn interval(secs: f64) -> Duration {
    if secs.is_finite() && secs > 0.0 {
        Duration::try_from_secs_f64(secs).unwrap_or(Duration::MAX)
    } else {
        Duration::ZERO
    }
}

/// Apply one packet from a client (spec §12.6 steps 1–2) and build its reply.
fn process_packet(
    msgs: &[MessageRef<'_>],
    client: &Client,
    bus: &Bus,
    pending: &mut Vec<Var>,
) -> Reply {
    let now = bus.now().as_secs_f64();
    let mut lead = None;
    let mut rest = msgs;
    if let Some((first, tail)) = msgs.split_first() {
        if first.kind == MsgType::Timing {
            let mut t = first.to_owned_message();
            t.dval = now;
            t.dval2 = 0.0;
            t.data_type = DataType::Double;
            lead = Some(t);
            rest = tail;
        }
    }
    let mut replies = Vec::new();
    for m in rest {
        if m.kind == MsgType::Notify {
            if let Some(v) = message_ref_to_var(m) {
                pending.push(v);
            }
            continue;
        }
        flush(client, pending);
        let sval = std::str::from_utf8(m.sval).unwrap_or("");
        match m.kind {
            MsgType::Register => client.subscribe(m.key, interval(m.dval)),
            MsgType::Unregister => client.unsubscribe(m.key),
            MsgType::WildcardRegister => {
                let spec = WildcardSpec::parse(sval);
                client.subscribe_pattern(
                    &spec.app_pattern,
                    &spec.var_pattern,
                    interval(spec.interval),
                );
            }
            MsgType::WildcardUnregister => {
                let spec = WildcardSpec::parse(sval);
                client.unsubscribe_pattern(&spec.app_pattern, &spec.var_pattern);
            }
            MsgType::ServerRequest => server_request(m, bus, now, &mut replies),
            _ => {}
        }
    }
    flush(client, pending);
    Reply { lead, replies }
}

/// Answer a `Q` message (`CMOOSDB::DoServerRequest`).
fn server_request(q: &MessageRef<'_>, bus: &Bus, now: f64, out: &mut Vec<Message>) {
    let db = bus.db_name().to_owned();
    if q.key == "ALL" {
        let start = bus.start_time();
        for v in bus.snapshot() {
            let mut m = match &v.last {
                Some(last) => super::var_to_message(last, bus.community()),
                None => {
                    let mut m = Message::new(MsgType::Notify, v.name.clone());
                    m.data_type = DataType::NotSet;
                    m
                }
            };
            m.id = q.id;
            m.data_type = match v.value_type {
                Some(ValueType::Double) => DataType::Double,
                Some(ValueType::String) => DataType::String,
                Some(ValueType::Binary) => DataType::Binary,
                None => DataType::NotSet,
            };
            let rel = v.written_at.secs_since(start);
            m.time = if v.last.is_some() && rel >= 0.0 {
                rel
            } else {
                -1.0
            };
            m.dval2 = v.write_freq;
            out.push(m);
        }
    } else if q.key.contains("PROC_SUMMARY") {
        for (who, subs, pubs) in bus.proc_summary() {
            let subs: String = subs.iter().map(|s| format!(",{s}")).collect();
            let pubs: String = pubs.iter().map(|s| format!(",{s}")).collect();
            let mut m = Message::notify_string(
                "PROC_SUMMARY",
                format!("{who}:SUBSCRIBED={subs},PUBLISHED={pubs}"),
                now - bus.start_time().as_secs_f64(),
            );
            m.id = q.id;
            m.source = db.clone();
            out.push(m);
        }
    } else if q.key.contains("VAR_SUMMARY") {
        let names: Vec<String> = bus.snapshot().into_iter().map(|v| v.name).collect();
        let mut m = Message::notify_string("VAR_SUMMARY", names.join(","), now);
        m.id = q.id;
        m.source = db;
        out.push(m);
    } else if q.key.contains("DB_CLEAR") {
        bus.clear();
    }
}

async fn write_loop(
    wr: &mut OwnedWriteHalf,
    client: &Client,
    cfg: &ServerConfig,
    asynchronous: bool,
    mut ctrl: mpsc::Receiver<Reply>,
    wrote: &AtomicBool,
) -> Result<(), ConnError> {
    let mut mail = Vec::with_capacity(cfg.max_batch);
    let mut buf = BytesMut::with_capacity(64 * 1024);
    loop {
        let mut reply: Option<Reply> = None;
        if asynchronous {
            tokio::select! {
                biased;
                r = ctrl.recv() => match r {
                    Some(r) => reply = Some(r),
                    None => return Ok(()),
                },
                n = client.recv_many(&mut mail, cfg.max_batch) => {
                    if n == 0 {
                        return Err(ConnError::Overflow);
                    }
                }
            }
        } else {
            tokio::select! {
                r = ctrl.recv() => match r {
                    Some(r) => reply = Some(r),
                    None => return Ok(()),
                },
                _ = client.wait_closed() => return Err(ConnError::Overflow),
            }
        }
        if reply.is_some() || !asynchronous {
            // Held mail goes out with the reply.
            let room = cfg.max_batch.saturating_sub(mail.len());
            client.try_recv_many(&mut mail, room);
        }
        buf.clear();
        {
            let mut b = PacketBuilder::new(&mut buf);
            let mut null = None;
            if let Some(r) = &reply {
                match (&r.lead, asynchronous) {
                    (Some(t), true) => b.push(t.as_ref()),
                    (_, false) => {
                        let mut n = Message::new(MsgType::Null, "");
                        n.dval = client.bus().now().as_secs_f64();
                        null = Some(n);
                    }
                    _ => {}
                }
            }
            if let Some(n) = &null {
                b.push(n.as_ref());
            }
            for v in &mail {
                b.push(var_as_message(v, client.bus().community()));
            }
            if let Some(r) = &reply {
                for m in &r.replies {
                    b.push(m.as_ref());
                }
            }
            if b.is_empty() {
                continue;
            }
            b.finish();
        }
        mail.clear();
        tokio::select! {
            r = wr.write_all(&buf) => r?,
            _ = client.wait_closed() => return Err(ConnError::Overflow),
        }
        wrote.store(true, Ordering::Relaxed);
    }
}

/// Bind `addr` and serve (a convenience over [`serve`]).
pub async fn bind_and_serve(
    addr: SocketAddr,
    bus: Bus,
    cfg: ServerConfig,
    shutdown: impl Future<Output = ()>,
) -> io::Result<()> {
    let listener = TcpListener::bind(addr).await?;
    serve(listener, bus, cfg, shutdown).await
}
