//! Benchmark of the MOOS server over loopback TCP (spec §12; reference
//! figures in shared/bench/REFERENCE.md, "MOOSDB"): one publisher → the
//! server → 1 or 10 subscribers, 100-byte string messages. Prints a table of
//! offered load, delivered messages/s, loss and latency percentiles.
//!
//! The server runs in-process on a 2-worker tokio runtime; publishers and
//! subscribers are plain threads with blocking sockets speaking the wire
//! protocol through `backseat-protocols` (handshake, packets), so the client
//! side costs little. Latency = receive time − the message's `time` field,
//! which the publisher sets when it builds the packet (one clock, one process).
//!
//! Run: `cargo run --release -p backseat --example moos-bench [-- --quick] [--server-threads N]
//! [--scenario I]` (I = row index, 0-based, to run one row only).

use std::io::{Read, Write};
use std::net::{SocketAddr, TcpStream};
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::{Arc, Barrier, OnceLock};
use std::thread;
use std::time::{Duration, Instant};

use backseat::bus::{Bus, BusConfig};
use backseat::clock::Clock;
use backseat::moos::server::{self, ServerConfig};
use backseat_protocols::moos::handshake::{self, ClientHello};
use backseat_protocols::moos::wire::HEADER_LEN;
use backseat_protocols::moos::{
    encode_packet, DataType, Frame, Message, MessageRef, MsgType, PacketBuilder, PacketFramer,
};
use bytes::BytesMut;

static START: OnceLock<Instant> = OnceLock::new();
static RUN: AtomicU64 = AtomicU64::new(0);

fn now() -> f64 {
    START.get_or_init(Instant::now).elapsed().as_secs_f64()
}

fn connect(addr: SocketAddr, name: &str) -> (TcpStream, PacketFramer) {
    let mut s = TcpStream::connect(addr).expect("connect");
    s.set_nodelay(true).expect("nodelay");
    s.write_all(&handshake::preamble()).expect("preamble");
    let mut b = BytesMut::new();
    let hello = ClientHello {
        name: name.into(),
        asynchronous: true,
        time: now(),
    };
    encode_packet(&[hello.to_message()], &mut b);
    s.write_all(&b).expect("hello");
    let mut f = PacketFramer::new();
    let w = read_packet(&mut s, &mut f).expect("welcome");
    assert_eq!(w[0].kind, MsgType::Welcome, "no welcome");
    (s, f)
}

fn read_packet(s: &mut TcpStream, f: &mut PacketFramer) -> Option<Vec<Message>> {
    let mut chunk = vec![0u8; 256 * 1024];
    loop {
        if let Some(Frame::Packet(p)) = f.next_frame() {
            return Some(p.messages);
        }
        match s.read(&mut chunk) {
            Ok(0) | Err(_) => return None,
            Ok(n) => f.push(&chunk[..n]),
        }
    }
}

fn send(s: &mut TcpStream, msgs: &[Message]) {
    let mut b = BytesMut::new();
    encode_packet(msgs, &mut b);
    s.write_all(&b).expect("send");
}

/// Register for `key` and wait until the server has processed it (a server
/// request after it on the same connection is answered after it). Every row
/// uses its own key, so no row sees another's messages or a current value.
fn subscribe(addr: SocketAddr, name: &str, key: &str) -> (TcpStream, PacketFramer) {
    let (mut s, mut f) = connect(addr, name);
    let mut r = Message::new(MsgType::Register, key);
    r.dval = 0.0;
    r.source = name.into();
    let mut q = Message::new(MsgType::ServerRequest, "VAR_SUMMARY");
    q.id = -2;
    q.source = name.into();
    send(&mut s, &[r, q]);
    loop {
        let msgs = read_packet(&mut s, &mut f).expect("reply");
        if msgs.iter().any(|m| m.key == "VAR_SUMMARY") {
            return (s, f);
        }
    }
}

struct SubResult {
    received: u64,
    latencies: Vec<f64>,
    first: f64,
    last: f64,
}

fn run_subscriber(
    mut s: TcpStream,
    f: PacketFramer,
    key: &str,
    expected: u64,
    done: Arc<AtomicBool>,
) -> SubResult {
    s.set_read_timeout(Some(Duration::from_millis(200))).ok();
    let mut r = SubResult {
        received: 0,
        latencies: Vec::with_capacity(expected as usize),
        first: 0.0,
        last: 0.0,
    };
    // A minimal zero-copy reader: length-prefixed packets, borrowed messages.
    let mut buf: Vec<u8> = Vec::with_capacity(1 << 20);
    let mut chunk = vec![0u8; 256 * 1024];
    let mut idle_since: Option<Instant> = None;
    // Bytes the framer held after the handshake (normally none).
    let _ = f;
    while r.received < expected {
        let mut at = 0;
        while buf.len() - at >= 4 {
            let len = i32::from_le_bytes([buf[at], buf[at + 1], buf[at + 2], buf[at + 3]]) as usize;
            if buf.len() - at < len {
                break;
            }
            let t = now();
            let pkt = &buf[at..at + len];
            let count = i32::from_le_bytes([pkt[4], pkt[5], pkt[6], pkt[7]]) as usize;
            let mut off = HEADER_LEN;
            for _ in 0..count {
                let (m, used) = MessageRef::decode(&pkt[off..], off).expect("valid message");
                off += used;
                if m.key == key {
                    if r.received == 0 {
                        r.first = t;
                    }
                    r.received += 1;
                    r.last = t;
                    r.latencies.push(t - m.time);
                }
            }
            at += len;
        }
        buf.drain(..at);
        match s.read(&mut chunk) {
            Ok(0) => break,
            Ok(n) => {
                buf.extend_from_slice(&chunk[..n]);
                idle_since = None;
            }
            Err(_) => {
                // Timeout: stop once the publisher is done and nothing comes.
                if done.load(Ordering::Acquire) {
                    let since = *idle_since.get_or_insert_with(Instant::now);
                    if since.elapsed() > Duration::from_secs(2) {
                        break;
                    }
                }
            }
        }
    }
    r
}

/// Publish `total` messages: paced at `rate` Hz (all messages due are sent as
/// one packet, as the MOOS async client's outbox does), or as fast as TCP
/// takes them in packets of `batch` when `rate` is `None`.
fn run_publisher(
    addr: SocketAddr,
    name: &str,
    key: &str,
    total: u64,
    rate: Option<f64>,
    batch: usize,
) -> (f64, f64) {
    let (mut s, _f) = connect(addr, name);
    let payload = "p".repeat(100);
    let mut buf = BytesMut::with_capacity(1 << 20);
    let t0 = now();
    let mut sent = 0u64;
    while sent < total {
        let due = match rate {
            Some(hz) => {
                let target = t0 + sent as f64 / hz;
                let wait = target - now();
                if wait > 0.0 {
                    thread::sleep(Duration::from_secs_f64(wait));
                }
                (((now() - t0) * hz) as u64 + 1).min(total) - sent
            }
            None => (batch as u64).min(total - sent),
        };
        let due = due.max(1);
        buf.clear();
        let mut b = PacketBuilder::new(&mut buf);
        let t = now();
        for i in 0..due {
            b.push(MessageRef {
                id: (sent + i) as i32,
                kind: MsgType::Notify,
                data_type: DataType::String,
                source: name,
                source_aux: "",
                community: "",
                key,
                time: t,
                dval: -1.0,
                dval2: -1.0,
                sval: payload.as_bytes(),
            });
        }
        b.finish();
        s.write_all(&buf).expect("publish");
        sent += due;
    }
    (t0, now())
}

/// Several paced publishers driven by one thread (so that the load generator
/// does not need one wake-up per message per publisher): every ~50 µs each
/// connection gets the messages due on it, as one packet.
fn run_publishers_multiplexed(
    addr: SocketAddr,
    names: &[String],
    key: &str,
    per_pub: u64,
    hz: f64,
) {
    let mut socks: Vec<TcpStream> = names.iter().map(|n| connect(addr, n).0).collect();
    let payload = "p".repeat(100);
    let mut buf = BytesMut::with_capacity(1 << 16);
    let mut sent = vec![0u64; names.len()];
    let t0 = now();
    while sent.iter().any(|&s| s < per_pub) {
        let due_total = (((now() - t0) * hz) as u64 + 1).min(per_pub);
        for (i, s) in socks.iter_mut().enumerate() {
            let due = due_total.saturating_sub(sent[i]);
            if due == 0 {
                continue;
            }
            buf.clear();
            let mut b = PacketBuilder::new(&mut buf);
            let t = now();
            for k in 0..due {
                b.push(MessageRef {
                    id: (sent[i] + k) as i32,
                    kind: MsgType::Notify,
                    data_type: DataType::String,
                    source: &names[i],
                    source_aux: "",
                    community: "",
                    key,
                    time: t,
                    dval: -1.0,
                    dval2: -1.0,
                    sval: payload.as_bytes(),
                });
            }
            b.finish();
            s.write_all(&buf).expect("publish");
            sent[i] += due;
        }
        thread::sleep(Duration::from_micros(50));
    }
}

fn pct(sorted: &[f64], p: f64) -> f64 {
    if sorted.is_empty() {
        return f64::NAN;
    }
    let i = ((sorted.len() - 1) as f64 * p).round() as usize;
    sorted[i.min(sorted.len() - 1)] * 1e3
}

struct Row {
    name: String,
    offered: String,
    delivered_per_s: f64,
    loss: u64,
    extra: u64,
    expected: u64,
    lat: [f64; 4],
}

/// One row: `pubs` publishers each sending `total / pubs` messages at `rate`
/// Hz each (or unthrottled), `subs` subscribers each expecting all of them.
fn scenario(
    addr: SocketAddr,
    name: &str,
    pubs: usize,
    subs: usize,
    total: u64,
    rate: Option<f64>,
) -> Row {
    let run = RUN.fetch_add(1, Ordering::Relaxed);
    let done = Arc::new(AtomicBool::new(false));
    let barrier = Arc::new(Barrier::new(subs + 1));
    let mut handles = Vec::new();
    for i in 0..subs {
        let done = done.clone();
        let barrier = barrier.clone();
        let sub_name = format!("bench{run}_sub{i}");
        let key = format!("BENCH_{run}");
        handles.push(thread::spawn(move || {
            let (s, f) = subscribe(addr, &sub_name, &key);
            barrier.wait();
            run_subscriber(s, f, &key, total / pubs as u64 * pubs as u64, done)
        }));
    }
    barrier.wait();
    let t0 = now();
    let key = format!("BENCH_{run}");
    let per_pub = total / pubs as u64;
    if pubs == 1 {
        run_publisher(addr, &format!("bench{run}_pub0"), &key, per_pub, rate, 100);
    } else {
        let names: Vec<String> = (0..pubs).map(|p| format!("bench{run}_pub{p}")).collect();
        run_publishers_multiplexed(addr, &names, &key, per_pub, rate.unwrap_or(10_000.0));
    }
    done.store(true, Ordering::Release);
    let results: Vec<SubResult> = handles
        .into_iter()
        .map(|h| h.join().expect("subscriber thread"))
        .collect();
    let received: u64 = results.iter().map(|r| r.received).sum();
    let last = results.iter().map(|r| r.last).fold(t0, f64::max);
    let mut lat: Vec<f64> = results
        .iter()
        .flat_map(|r| r.latencies.iter().copied())
        .collect();
    lat.sort_by(f64::total_cmp);
    let expected = per_pub * pubs as u64 * subs as u64;
    Row {
        name: name.into(),
        offered: match (rate, pubs) {
            (Some(hz), 1) => format!("{:.0} Hz", hz),
            (Some(hz), n) => format!("{n} × {:.0} Hz", hz),
            (None, _) => "unthrottled".into(),
        },
        delivered_per_s: received as f64 / (last - t0).max(1e-9),
        loss: expected.saturating_sub(received),
        extra: received.saturating_sub(expected),
        expected,
        lat: [
            pct(&lat, 0.10),
            pct(&lat, 0.50),
            pct(&lat, 0.90),
            pct(&lat, 0.99),
        ],
    }
}

fn main() {
    let quick = std::env::args().any(|a| a == "--quick");
    let scale = if quick { 0.2 } else { 1.0 };
    let _ = now();
    let workers: usize = std::env::args()
        .skip_while(|a| a != "--server-threads")
        .nth(1)
        .and_then(|v| v.parse().ok())
        .unwrap_or(2);
    let rt = tokio::runtime::Builder::new_multi_thread()
        .worker_threads(workers)
        .enable_all()
        .build()
        .expect("runtime");
    let listener = rt
        .block_on(tokio::net::TcpListener::bind("127.0.0.1:0"))
        .expect("bind");
    let addr = listener.local_addr().expect("addr");
    let bus = Bus::new(Clock::wall(), BusConfig::default());
    let cfg = ServerConfig {
        client_timeout: None,
        queue_capacity: 1 << 20,
        ..ServerConfig::default()
    };
    let server_bus = bus.clone();
    rt.spawn(async move { server::serve(listener, server_bus, cfg, std::future::pending()).await });

    let n = |x: f64| (x * scale) as u64;
    let only: Option<usize> = std::env::args()
        .skip_while(|a| a != "--scenario")
        .nth(1)
        .and_then(|v| v.parse().ok());
    let plan: Vec<(&str, usize, usize, u64, Option<f64>)> = vec![
        ("1 pub → 1 sub", 1, 1, n(2_000.0), Some(1_000.0)),
        ("1 pub → 1 sub", 1, 1, n(30_000.0), Some(10_000.0)),
        ("1 pub → 10 subs", 1, 10, n(30_000.0), Some(10_000.0)),
        ("1 pub → 1 sub", 1, 1, n(1_000_000.0), Some(100_000.0)),
        ("1 pub → 1 sub", 1, 1, n(2_500_000.0), Some(500_000.0)),
        ("1 pub → 10 subs", 1, 10, n(500_000.0), Some(50_000.0)),
        ("1 pub → 1 sub", 1, 1, n(2_000_000.0), None),
        ("1 pub → 10 subs", 1, 10, n(300_000.0), None),
        ("4 pubs → 1 sub", 4, 1, n(120_000.0), Some(10_000.0)),
        ("8 pubs → 1 sub", 8, 1, n(480_000.0), Some(20_000.0)),
    ];
    let rows: Vec<Row> = plan
        .into_iter()
        .enumerate()
        .filter(|(i, _)| only.is_none_or(|o| o == *i))
        .map(|(_, (name, pubs, subs, total, rate))| scenario(addr, name, pubs, subs, total, rate))
        .collect();
    let st = bus.stats();
    println!("| scenario | offered | delivered msg/s | loss | latency ms p10/median/p90/p99 |");
    println!("|---|---|---|---|---|");
    for r in &rows {
        println!(
            "| {} | {} | {:.0} | {} of {}{} | {:.3}/{:.3}/{:.3}/{:.3} |",
            r.name,
            r.offered,
            r.delivered_per_s,
            r.loss,
            r.expected,
            if r.extra > 0 {
                format!(" ({} unexpected extra)", r.extra)
            } else {
                String::new()
            },
            r.lat[0],
            r.lat[1],
            r.lat[2],
            r.lat[3]
        );
    }
    println!();
    println!(
        "bus: published={} delivered={} dropped={} overflow_disconnects={}",
        st.published, st.delivered, st.dropped, st.overflow_disconnects
    );
}
