//! Integration tests of the MOOS server over loopback (port 0): our client
//! against our server, many clients, wildcards, a client killed mid-stream, a
//! client that never reads, handshake refusals, legacy synchronous clients,
//! server requests, the bridge and the poke tool (spec §12.4–12.7).

use std::net::SocketAddr;
use std::time::Duration;

use backseat::bus::{Bus, BusConfig, ClientOptions, Value};
use backseat::clock::Clock;
use backseat::moos::client::{self, Receiver, Sender};
use backseat::moos::server::{self, ServerConfig};
use backseat_protocols::moos::handshake::{self, ClientHello, Welcome};
use backseat_protocols::moos::{
    encode_packet, DataType, Frame, Message, MsgType, PacketFramer, WildcardSpec,
};
use bytes::BytesMut;
use tokio::io::{AsyncReadExt, AsyncWriteExt};
use tokio::net::{TcpListener, TcpStream};
use tokio::sync::oneshot;
use tokio::task::JoinHandle;

const T: Duration = Duration::from_secs(10);

struct Server {
    addr: SocketAddr,
    bus: Bus,
    stop: Option<oneshot::Sender<()>>,
    task: JoinHandle<std::io::Result<()>>,
}

impl Server {
    async fn stop(mut self) {
        if let Some(s) = self.stop.take() {
            let _ = s.send(());
        }
        tokio::time::timeout(T, self.task)
            .await
            .unwrap()
            .unwrap()
            .unwrap();
    }
}

async fn start(cfg: ServerConfig) -> Server {
    let listener = TcpListener::bind("127.0.0.1:0").await.unwrap();
    let addr = listener.local_addr().unwrap();
    let bus = Bus::new(
        Clock::wall(),
        BusConfig {
            community: "test".into(),
        },
    );
    let (stop, rx) = oneshot::channel();
    let task = tokio::spawn(server::serve(listener, bus.clone(), cfg, async {
        let _ = rx.await;
    }));
    Server {
        addr,
        bus,
        stop: Some(stop),
        task,
    }
}

fn cfg() -> ServerConfig {
    ServerConfig {
        hostname: "testhost".into(),
        ..ServerConfig::default()
    }
}

async fn join(addr: SocketAddr, name: &str) -> (Sender, Receiver, Welcome) {
    client::connect(addr, name, Clock::wall().now().as_secs_f64(), T)
        .await
        .unwrap()
}

/// Receive until `n` notifications of `key` arrived (ignoring other keys).
async fn collect(rx: &mut Receiver, key: &str, n: usize) -> Vec<Message> {
    let mut got = Vec::new();
    while got.len() < n {
        let msgs = tokio::time::timeout(T, rx.recv())
            .await
            .expect("timed out waiting for mail")
            .unwrap();
        got.extend(msgs.into_iter().filter(|m| m.key == key));
    }
    got
}

async fn read_packet(raw: &mut TcpStream, framer: &mut PacketFramer) -> Vec<Message> {
    loop {
        if let Some(Frame::Packet(p)) = framer.next_frame() {
            return p.messages;
        }
        let n = tokio::time::timeout(T, raw.read_buf(framer.buffer_mut()))
            .await
            .unwrap()
            .unwrap();
        assert!(n > 0, "server closed");
    }
}

#[tokio::test]
async fn handshake_publish_subscribe() {
    let s = start(cfg()).await;
    let (mut tx_a, _rx_a, w) = join(s.addr, "alpha").await;
    assert_eq!(w.community, "test");
    assert!(w.asynchronous);
    assert_eq!(w.hostname.as_deref(), Some("testhost"));
    assert!(w.skew.abs() < 5.0, "skew {}", w.skew);
    let (mut tx_b, mut rx_b, _) = join(s.addr, "bravo").await;
    tx_a.send(&mut [Message::notify_double("NAV_X", 1.0, 5.0)])
        .await
        .unwrap();
    // Registering for a variable already written delivers its value at once.
    tx_b.send(&mut [
        client::register("NAV_X", 0.0),
        client::register("DEPLOY", 0.0),
    ])
    .await
    .unwrap();
    let first = collect(&mut rx_b, "NAV_X", 1).await;
    assert_eq!(first[0].dval, 1.0);
    assert_eq!(first[0].source, "alpha");
    assert_eq!(first[0].community, "test");
    assert_eq!(first[0].time, 5.0);
    tx_a.send(&mut [
        Message::notify_double("NAV_X", 2.0, 6.0),
        Message::notify_string("DEPLOY", "true", 6.0),
    ])
    .await
    .unwrap();
    let more = collect(&mut rx_b, "DEPLOY", 1).await;
    assert_eq!(more[0].sval_str(), Some("true"));
    assert_eq!(more[0].data_type, DataType::String);
    // First write fixed DEPLOY as a string: a double write is rejected.
    tx_a.send(&mut [Message::notify_double("DEPLOY", 1.0, 7.0)])
        .await
        .unwrap();
    tx_a.send(&mut [Message::notify_string("DEPLOY", "false", 8.0)])
        .await
        .unwrap();
    let after = collect(&mut rx_b, "DEPLOY", 1).await;
    assert_eq!(after[0].sval_str(), Some("false"));
    assert!(s.bus.stats().rejected >= 1);
    s.stop().await;
}

#[tokio::test]
async fn duplicate_name_is_poisoned_and_bad_protocol_closed() {
    let s = start(cfg()).await;
    let _a = join(s.addr, "same").await;
    let err = client::connect(s.addr, "same", 0.0, T)
        .await
        .err()
        .expect("second client with the same name must be refused");
    assert!(
        err.to_string()
            .contains("A client of this name (\"same\") already exists"),
        "{err}"
    );
    let mut raw = TcpStream::connect(s.addr).await.unwrap();
    let mut bad = [0u8; 32];
    bad[..24].copy_from_slice(b"ELKS CAN'T DANCE 30/7/10");
    raw.write_all(&bad).await.unwrap();
    let mut buf = [0u8; 16];
    let n = tokio::time::timeout(T, raw.read(&mut buf))
        .await
        .unwrap()
        .unwrap_or(0);
    assert_eq!(n, 0, "server must close on a protocol mismatch");
    s.stop().await;
}

#[tokio::test]
async fn many_clients_and_wildcards() {
    let s = start(cfg()).await;
    let (mut tx_w, mut rx_w, _) = join(s.addr, "watcher").await;
    // Only variables named VEH_*_X written by clients named veh*.
    tx_w.send(&mut [client::wildcard_register(&WildcardSpec {
        app_pattern: "veh*".into(),
        var_pattern: "VEH_?_X".into(),
        interval: 0.0,
    })])
    .await
    .unwrap();
    let (mut tx_o, mut rx_o, _) = join(s.addr, "other").await;
    // Write, then wait for a server-request reply so the write is known done.
    tx_o.send(&mut [
        Message::notify_double("VEH_0_X", -1.0, 0.0),
        client::server_request("VAR_SUMMARY"),
    ])
    .await
    .unwrap();
    collect(&mut rx_o, "VAR_SUMMARY", 1).await;
    let mut senders = Vec::new();
    for i in 0..8 {
        let (tx, rx, _) = join(s.addr, &format!("veh{i}")).await;
        senders.push((tx, rx));
    }
    for round in 0..5 {
        for (i, (tx, _)) in senders.iter_mut().enumerate() {
            tx.send(&mut [
                Message::notify_double(format!("VEH_{i}_X"), round as f64, 0.0),
                Message::notify_double(format!("VEH_{i}_Y"), round as f64, 0.0),
            ])
            .await
            .unwrap();
        }
    }
    let mut got = Vec::new();
    while got.len() < 7 * 5 {
        let msgs = tokio::time::timeout(T, rx_w.recv()).await.unwrap().unwrap();
        got.extend(msgs.into_iter().filter(|m| m.key.starts_with("VEH_")));
    }
    assert!(got.iter().all(|m| m.key.ends_with("_X")));
    assert!(got.iter().all(|m| m.source.starts_with("veh")), "{got:?}");
    // VEH_0_X was first written by "other": the wildcard applied then (no
    // match), and later writes by veh0 are not caught (MOOSDB semantics).
    assert_eq!(got.iter().filter(|m| m.key == "VEH_0_X").count(), 0);
    for i in 1..8 {
        let vals: Vec<f64> = got
            .iter()
            .filter(|m| m.key == format!("VEH_{i}_X"))
            .map(|m| m.dval)
            .collect();
        assert_eq!(vals, vec![0.0, 1.0, 2.0, 3.0, 4.0]);
    }
    assert_eq!(s.bus.client_names().len(), 10);
    s.stop().await;
}

#[tokio::test]
async fn client_killed_mid_stream() {
    let s = start(cfg()).await;
    let (mut tx_w, mut rx_w, _) = join(s.addr, "watcher").await;
    tx_w.send(&mut [
        client::register("DB_EVENT", 0.0),
        client::register("X", 0.0),
    ])
    .await
    .unwrap();
    // A raw client: handshake, a good packet, then half a packet, then gone.
    let mut raw = TcpStream::connect(s.addr).await.unwrap();
    raw.write_all(&handshake::preamble()).await.unwrap();
    let mut b = BytesMut::new();
    let hello = ClientHello {
        name: "victim".into(),
        asynchronous: true,
        time: 0.0,
    };
    encode_packet(&[hello.to_message()], &mut b);
    raw.write_all(&b).await.unwrap();
    let mut framer = PacketFramer::new();
    let w = read_packet(&mut raw, &mut framer).await;
    assert_eq!(w[0].kind, MsgType::Welcome);
    b.clear();
    let mut m = Message::notify_double("X", 1.0, 0.0);
    m.source = "victim".into();
    encode_packet(&[m.clone()], &mut b);
    let good = b.split().freeze();
    encode_packet(&[m], &mut b);
    raw.write_all(&good).await.unwrap();
    raw.write_all(&b[..b.len() / 2]).await.unwrap();
    drop(raw);
    let mut events = Vec::new();
    let mut xs = 0;
    while !events.iter().any(|e: &String| e == "disconnected=victim") {
        for m in tokio::time::timeout(T, rx_w.recv()).await.unwrap().unwrap() {
            if m.key == "DB_EVENT" {
                events.push(m.sval_str().unwrap_or("").to_owned());
            } else if m.key == "X" {
                xs += 1;
            }
        }
    }
    assert_eq!(xs, 1, "only the complete packet counts");
    assert!(!s.bus.client_names().contains(&"victim".to_string()));
    // The bus goes on.
    tx_w.send(&mut [Message::notify_double("X", 2.0, 0.0)])
        .await
        .unwrap();
    let x = collect(&mut rx_w, "X", 1).await;
    assert_eq!(x[0].dval, 2.0);
    s.stop().await;
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn client_that_never_reads_is_disconnected_others_lose_nothing() {
    let s = start(ServerConfig {
        queue_capacity: 8192,
        ..cfg()
    })
    .await;
    let (mut tx_p, _rx_p, _) = join(s.addr, "pub").await;
    let (mut tx_f, mut rx_f, _) = join(s.addr, "fast").await;
    let (mut tx_s, rx_s, _) = join(s.addr, "sleeper").await;
    let big = "x".repeat(1000);
    tx_f.send(&mut [client::register("BLOB", 0.0)])
        .await
        .unwrap();
    tx_s.send(&mut [client::register("BLOB", 0.0)])
        .await
        .unwrap();
    // Wait until both registrations are in place.
    while s
        .bus
        .snapshot()
        .iter()
        .find(|v| v.name == "BLOB")
        .is_none_or(|v| v.subscribers.len() < 2)
    {
        tokio::task::yield_now().await;
    }
    let n = 40_000;
    // The fast subscriber reads each batch before the next is sent (so it can
    // never be the one falling behind); the sleeper never reads at all.
    let mut got = Vec::new();
    for i in 0..n / 100 {
        let mut batch: Vec<Message> = (0..100)
            .map(|j| {
                let mut m = Message::notify_string("BLOB", big.clone(), 0.0);
                m.dval2 = (i * 100 + j) as f64;
                m
            })
            .collect();
        tx_p.send(&mut batch).await.unwrap();
        got.extend(collect(&mut rx_f, "BLOB", 100).await);
    }
    assert_eq!(got.len(), n);
    // 40 MB to a reader that never reads: its queue overflowed, it was dropped.
    let st = s.bus.stats();
    assert_eq!(st.overflow_disconnects, 1, "{st:?}");
    assert!(st.dropped >= 1);
    assert!(!s.bus.client_names().contains(&"sleeper".to_string()));
    let status = s.bus.get("BUS_STATUS");
    drop(rx_s);
    s.bus.publish_db_vars();
    let status2 = s.bus.get("BUS_STATUS").unwrap();
    assert!(
        status2.value.to_string().contains("overflow_disconnects=1"),
        "{status:?} {status2:?}"
    );
    s.stop().await;
}

#[tokio::test]
async fn timing_echo_and_server_requests() {
    let s = start(cfg()).await;
    let (mut tx, mut rx, _) = join(s.addr, "alpha").await;
    tx.send(&mut [
        client::timing(123.0),
        Message::notify_double("A", 1.0, 1.0),
        Message::notify_string("B", "b", 1.0),
        client::register("C", 0.5),
        client::server_request("VAR_SUMMARY"),
        client::server_request("ALL"),
        client::server_request("PROC_SUMMARY"),
    ])
    .await
    .unwrap();
    let mut replies = Vec::new();
    let mut timing = None;
    while replies.len() < 1 + 3 + 1 {
        let msgs = tokio::time::timeout(T, rx.recv_raw())
            .await
            .unwrap()
            .unwrap();
        for m in msgs {
            match m.kind {
                MsgType::Timing => timing = Some(m),
                _ if m.id == -2 => replies.push(m),
                _ => {}
            }
        }
    }
    let t = timing.expect("timing echoed");
    assert_eq!(t.key, "_async_timing");
    assert_eq!(t.time, 123.0);
    assert!(t.dval > 1.0e9, "dval = server time, {}", t.dval);
    let vs = replies.iter().find(|m| m.key == "VAR_SUMMARY").unwrap();
    let names = vs.sval_str().unwrap();
    assert!(names.split(',').any(|n| n == "A") && names.split(',').any(|n| n == "C"));
    let a = replies.iter().find(|m| m.key == "A").unwrap();
    assert_eq!(
        (a.data_type, a.dval, a.source.as_str()),
        (DataType::Double, 1.0, "alpha")
    );
    let c = replies.iter().find(|m| m.key == "C").unwrap();
    assert_eq!(c.data_type, DataType::NotSet);
    let ps = replies.iter().find(|m| m.key == "PROC_SUMMARY").unwrap();
    assert_eq!(ps.sval_str(), Some("alpha:SUBSCRIBED=,C,PUBLISHED=,A,B"));
    tx.send(&mut [client::server_request("DB_CLEAR")])
        .await
        .unwrap();
    tx.send(&mut [client::server_request("ALL")]).await.unwrap();
    loop {
        let msgs = tokio::time::timeout(T, rx.recv()).await.unwrap().unwrap();
        if let Some(a) = msgs.iter().find(|m| m.key == "A") {
            assert_eq!(a.data_type, DataType::NotSet, "cleared");
            break;
        }
    }
    s.stop().await;
}

#[tokio::test]
async fn legacy_synchronous_client_gets_null_lead() {
    let s = start(cfg()).await;
    let mut raw = TcpStream::connect(s.addr).await.unwrap();
    raw.write_all(&handshake::preamble()).await.unwrap();
    let mut b = BytesMut::new();
    let hello = ClientHello {
        name: "legacy".into(),
        asynchronous: false,
        time: 0.0,
    };
    encode_packet(&[hello.to_message()], &mut b);
    raw.write_all(&b).await.unwrap();
    let mut framer = PacketFramer::new();
    let w = read_packet(&mut raw, &mut framer).await;
    assert_eq!(w[0].kind, MsgType::Welcome);
    b.clear();
    let mut r = client::register("Q", 0.0);
    r.source = "legacy".into();
    let mut n = Message::notify_double("Q", 4.0, 0.0);
    n.source = "legacy".into();
    encode_packet(&[r, n], &mut b);
    raw.write_all(&b).await.unwrap();
    let reply = read_packet(&mut raw, &mut framer).await;
    assert_eq!(reply[0].kind, MsgType::Null);
    assert!(reply[0].dval > 1.0e9);
    assert_eq!(reply[1].key, "Q");
    assert_eq!(reply[1].dval, 4.0);
    s.stop().await;
}

#[tokio::test]
async fn silent_client_times_out() {
    let s = start(ServerConfig {
        client_timeout: Some(Duration::from_millis(300)),
        ..cfg()
    })
    .await;
    let (_tx, mut rx, _) = join(s.addr, "mute").await;
    let end = tokio::time::timeout(T, async {
        loop {
            if let Err(e) = rx.recv_raw().await {
                return e;
            }
        }
    })
    .await
    .unwrap();
    assert!(matches!(
        end,
        client::ClientError::Closed | client::ClientError::Io(_)
    ));
    s.stop().await;
}

/// Golden bytes of what our client sends: the 32-byte protocol string, then
/// the name packet of §12.4 (i/S, key "asynchronous", sval = name).
#[tokio::test]
async fn client_handshake_golden_bytes() {
    let listener = TcpListener::bind("127.0.0.1:0").await.unwrap();
    let addr = listener.local_addr().unwrap();
    let srv = tokio::spawn(async move {
        let (mut s, _) = listener.accept().await.unwrap();
        let mut pre = [0u8; 32];
        s.read_exact(&mut pre).await.unwrap();
        let mut len = [0u8; 4];
        s.read_exact(&mut len).await.unwrap();
        let mut rest = vec![0u8; i32::from_le_bytes(len) as usize - 4];
        s.read_exact(&mut rest).await.unwrap();
        let mut out = BytesMut::new();
        encode_packet(&[Welcome::new(10.0, 2.5, "c", "h").to_message()], &mut out);
        s.write_all(&out).await.unwrap();
        let mut pkt = len.to_vec();
        pkt.extend(rest);
        (pre, pkt)
    });
    let (_tx, _rx, w) = client::connect(addr, "ab", 2.5, T).await.unwrap();
    assert_eq!(w.skew, 7.5);
    let (pre, pkt) = srv.await.unwrap();
    let mut want_pre = [0u8; 32];
    want_pre[..23].copy_from_slice(b"ELKS CAN'T DANCE 2/8/10");
    assert_eq!(pre, want_pre);
    let mut msg = Vec::new();
    let mlen: i32 = 54 + 12 + 2;
    msg.extend(mlen.to_le_bytes());
    msg.extend((-1i32).to_le_bytes());
    msg.extend(b"iS");
    msg.extend(0i32.to_le_bytes()); // src
    msg.extend(0i32.to_le_bytes()); // src_aux
    msg.extend(0i32.to_le_bytes()); // community
    msg.extend(12i32.to_le_bytes());
    msg.extend(b"asynchronous");
    msg.extend(2.5f64.to_le_bytes()); // time
    msg.extend((-1.0f64).to_le_bytes()); // dval
    msg.extend((-1.0f64).to_le_bytes()); // dval2
    msg.extend(2i32.to_le_bytes());
    msg.extend(b"ab");
    let mut want = Vec::new();
    want.extend((9 + mlen).to_le_bytes());
    want.extend(1i32.to_le_bytes());
    want.push(0);
    want.extend(msg);
    assert_eq!(pkt, want);
}

#[tokio::test]
async fn bridge_mirrors_both_ways() {
    let s = start(cfg()).await;
    let local = Bus::new(
        Clock::wall(),
        BusConfig {
            community: "boat".into(),
        },
    );
    let helm = local.connect("pHelmIvP", ClientOptions::default()).unwrap();
    helm.subscribe("DEPLOY", Duration::ZERO);
    let (stop, rx) = oneshot::channel::<()>();
    let bridge = tokio::spawn(backseat::moos::bridge::run(
        local.clone(),
        backseat::moos::bridge::BridgeConfig {
            addr: s.addr.to_string(),
            name: "backseat".into(),
            subscribe: vec!["*".into()],
            publish: vec!["*".into()],
            queue_capacity: 1024,
            reconnect_delay: Duration::from_millis(50),
        },
        async {
            let _ = rx.await;
        },
    ));
    let (mut tx, mut rx_v, _) = join(s.addr, "pMarineViewer").await;
    tx.send(&mut [client::register("DESIRED_SPEED", 0.0)])
        .await
        .unwrap();
    // Wait until the bridge is connected on both sides.
    while !s.bus.client_names().contains(&"backseat".to_string())
        || !local
            .client_names()
            .contains(&"backseat@bridge".to_string())
    {
        tokio::task::yield_now().await;
    }
    helm.publish_double("DESIRED_SPEED", 1.5).unwrap();
    let got = collect(&mut rx_v, "DESIRED_SPEED", 1).await;
    assert_eq!(got[0].dval, 1.5);
    assert_eq!(got[0].source, "backseat");
    tx.send(&mut [Message::notify_string("DEPLOY", "true", 0.0)])
        .await
        .unwrap();
    let v = tokio::time::timeout(T, async {
        loop {
            let v = helm.recv().await.unwrap();
            if v.name == "DEPLOY" {
                return v;
            }
        }
    })
    .await
    .unwrap();
    assert_eq!(v.value, Value::String("true".into()));
    assert_eq!(v.source, "pMarineViewer");
    // No echo loop: DESIRED_SPEED was written once locally and stays once.
    assert_eq!(
        local
            .snapshot()
            .iter()
            .find(|v| v.name == "DESIRED_SPEED")
            .unwrap()
            .write_count,
        1
    );
    let _ = stop.send(());
    tokio::time::timeout(T, bridge).await.unwrap().unwrap();
    s.stop().await;
}

#[tokio::test]
async fn poke_tool_writes_and_reports() {
    let s = start(cfg()).await;
    use backseat::moos::tools::{poke, Assignment};
    let a = [
        Assignment::parse("DEPLOY=true").unwrap(),
        Assignment::parse("SPEED=2").unwrap(),
    ];
    let r = poke(&s.addr.to_string(), &a, T).await.unwrap();
    assert!(r.iter().all(|r| r.accepted), "{r:?}");
    assert_eq!(s.bus.get("SPEED").unwrap().value, Value::Double(2.0));
    let bad = [Assignment::parse("SPEED:=fast").unwrap()];
    let r = poke(&s.addr.to_string(), &bad, T).await.unwrap();
    assert!(!r[0].accepted);
    assert_eq!(r[0].value.as_deref(), Some("2"));
    s.stop().await;
}

/// A client whose bytes arrive one at a time (handshake included) is framed
/// exactly like one that sends whole packets.
#[tokio::test]
async fn byte_at_a_time_client() {
    let s = start(cfg()).await;
    let (mut tx_w, mut rx_w, _) = join(s.addr, "watcher").await;
    tx_w.send(&mut [client::register("TRICKLE", 0.0)])
        .await
        .unwrap();
    let mut raw = TcpStream::connect(s.addr).await.unwrap();
    raw.set_nodelay(true).unwrap();
    let mut b = BytesMut::new();
    b.extend_from_slice(&handshake::preamble());
    let hello = ClientHello {
        name: "slowpoke".into(),
        asynchronous: true,
        time: 0.0,
    };
    encode_packet(&[hello.to_message()], &mut b);
    for byte in b.iter() {
        raw.write_all(&[*byte]).await.unwrap();
        raw.flush().await.unwrap();
    }
    let mut framer = PacketFramer::new();
    let w = read_packet(&mut raw, &mut framer).await;
    assert_eq!(w[0].kind, MsgType::Welcome);
    b.clear();
    let msgs: Vec<Message> = (0..3)
        .map(|i| {
            let mut m = Message::notify_double("TRICKLE", i as f64, 0.0);
            m.source = "slowpoke".into();
            m
        })
        .collect();
    encode_packet(&msgs[..1], &mut b);
    encode_packet(&msgs[1..], &mut b);
    for byte in b.iter() {
        raw.write_all(&[*byte]).await.unwrap();
        tokio::task::yield_now().await;
    }
    let got = collect(&mut rx_w, "TRICKLE", 3).await;
    assert_eq!(
        got.iter().map(|m| m.dval).collect::<Vec<_>>(),
        vec![0.0, 1.0, 2.0]
    );
    s.stop().await;
}

/// Connect raw and handshake as `name` (async client), returning the stream.
async fn raw_join(addr: SocketAddr, name: &str) -> (TcpStream, PacketFramer) {
    let mut raw = TcpStream::connect(addr).await.unwrap();
    raw.write_all(&handshake::preamble()).await.unwrap();
    let mut b = BytesMut::new();
    let hello = ClientHello {
        name: name.into(),
        asynchronous: true,
        time: 0.0,
    };
    encode_packet(&[hello.to_message()], &mut b);
    raw.write_all(&b).await.unwrap();
    let mut framer = PacketFramer::new();
    let w = read_packet(&mut raw, &mut framer).await;
    assert_eq!(w[0].kind, MsgType::Welcome);
    (raw, framer)
}

/// Wait until the bus has exactly `n` clients (connections cleaned up).
async fn wait_clients(bus: &Bus, n: usize) {
    tokio::time::timeout(T, async {
        while bus.client_names().len() != n {
            tokio::time::sleep(Duration::from_millis(5)).await;
        }
    })
    .await
    .unwrap_or_else(|_| panic!("clients {:?}, want {n}", bus.client_names()));
}

/// Issue 9's robustness list: garbage instead of a handshake, garbage and
/// packet lengths 0, −1 and 2³¹−1 after one, and a socket that never says
/// anything. Each bad connection is closed or its bytes skipped; the server
/// keeps serving everyone else, loses nothing for them, and leaks no client.
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn r9_garbage_bad_lengths_and_silent_sockets_hurt_no_one() {
    let s = start(ServerConfig {
        handshake_timeout: Duration::from_millis(300),
        ..cfg()
    })
    .await;
    let (mut tx_w, mut rx_w, _) = join(s.addr, "watcher").await;
    tx_w.send(&mut [client::register("OK", 0.0)]).await.unwrap();
    let (mut tx_p, _rx_p, _) = join(s.addr, "pub").await;
    // Garbage instead of the protocol string: closed.
    let mut junk = TcpStream::connect(s.addr).await.unwrap();
    let garbage: Vec<u8> = (0..4096u32)
        .map(|i| (i.wrapping_mul(2_654_435_761) >> 13) as u8)
        .collect();
    let _ = junk.write_all(&garbage).await;
    // A socket that never sends anything: closed after the handshake timeout.
    let mut silent = TcpStream::connect(s.addr).await.unwrap();
    // After a good handshake: packets declaring lengths 0, −1 and 2³¹−1, and
    // garbage, then one good packet on the same connection.
    let (mut bad, _f) = raw_join(s.addr, "bad").await;
    for len in [0i32, -1, i32::MAX] {
        let mut p = len.to_le_bytes().to_vec();
        p.extend_from_slice(&[1, 0, 0, 0, 0]);
        bad.write_all(&p).await.unwrap();
    }
    bad.write_all(&garbage).await.unwrap();
    let mut b = BytesMut::new();
    let mut m = Message::notify_double("OK", 7.0, 0.0);
    m.source = "bad".into();
    encode_packet(&[m], &mut b);
    bad.write_all(&b).await.unwrap();
    // Everyone else is served meanwhile.
    for i in 0..50 {
        tx_p.send(&mut [Message::notify_double("OK", f64::from(i), 0.0)])
            .await
            .unwrap();
    }
    let got = collect(&mut rx_w, "OK", 51).await;
    let from_pub: Vec<f64> = got
        .iter()
        .filter(|m| m.source == "pub")
        .map(|m| m.dval)
        .collect();
    assert_eq!(from_pub, (0..50).map(f64::from).collect::<Vec<_>>());
    assert!(
        got.iter().any(|m| m.source == "bad" && m.dval == 7.0),
        "the good packet after the garbage was framed"
    );
    // The bad connections end; the silent one after its timeout.
    for sock in [&mut junk, &mut silent] {
        let mut buf = [0u8; 64];
        let end = tokio::time::timeout(T, async {
            loop {
                match sock.read(&mut buf).await {
                    Ok(0) | Err(_) => break,
                    Ok(_) => {}
                }
            }
        })
        .await;
        assert!(end.is_ok(), "server kept a bad connection open");
    }
    drop(bad);
    wait_clients(&s.bus, 2).await;
    s.stop().await;
}

/// 200 clients handshaking at once are all welcomed, and all cleaned up.
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn r9_two_hundred_simultaneous_handshakes() {
    let s = start(cfg()).await;
    let addr = s.addr;
    let tasks: Vec<_> = (0..200)
        .map(|i| tokio::spawn(async move { join(addr, &format!("c{i}")).await }))
        .collect();
    let mut conns = Vec::new();
    for t in tasks {
        let (tx, rx, w) = t.await.unwrap();
        assert_eq!(w.community, "test");
        conns.push((tx, rx));
    }
    wait_clients(&s.bus, 200).await;
    // They all work: one write reaches a subscriber among them.
    conns[0]
        .0
        .send(&mut [client::register("ROLL", 0.0)])
        .await
        .unwrap();
    while s
        .bus
        .snapshot()
        .iter()
        .find(|v| v.name == "ROLL")
        .is_none_or(|v| v.subscribers.is_empty())
    {
        tokio::task::yield_now().await;
    }
    conns[199]
        .0
        .send(&mut [Message::notify_double("ROLL", 1.0, 0.0)])
        .await
        .unwrap();
    let got = collect(&mut conns[0].1, "ROLL", 1).await;
    assert_eq!(got[0].source, "c199");
    drop(conns);
    wait_clients(&s.bus, 0).await;
    s.stop().await;
}
