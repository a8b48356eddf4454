//! A browser that stops reading never slows the bus (issue 18). The map's feed is served
//! to two WebSocket clients while a publisher writes ~3000 variables (with 20 changing
//! 8 kB strings both pages watch) over six seconds: one page reads everything, the other
//! reads its hello and then never reads again, through a 4 kB receive window.
//!
//! * every publish returns at once and the publisher keeps its 2 ms pace (one that waited
//!   for the stalled page would wait its whole `send_timeout`, 1 s);
//! * an ordinary bus subscriber gets every write, and the bus counts no drop for any
//!   client but the web feed's own (`backseat_web`; normally none at all);
//! * the stalled page is dropped once a frame waits past `send_timeout` (counted in
//!   `dropped_slow`), and its connection is closed;
//! * the reading page keeps getting frames and sees the last value written (latest
//!   value per variable: it may skip values, never the last one).

use std::sync::Arc;
use std::time::{Duration, Instant};

use backseat::bus::{Bus, BusConfig, ClientOptions, Overflow};
use backseat::clock::Clock;
use backseat::config::WebConfig;
use backseat::web::{self, CommandSet, Feed, WebSetup};
use futures_util::{SinkExt, StreamExt};
use tokio::sync::watch;
use tokio_tungstenite::tungstenite::Message;

const N: usize = 3000;
const BLOBS: usize = 20;

fn watch_msg() -> String {
    let mut vars: Vec<String> = (0..BLOBS).map(|i| format!("BLOB{i}")).collect();
    vars.push("COUNT".into());
    serde_json::json!({"type": "watch", "vars": vars}).to_string()
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_browser_that_stops_reading_never_slows_the_bus() {
    let bus = Bus::new(
        Clock::wall(),
        BusConfig {
            community: "abe".into(),
        },
    );
    let (stop_tx, stop) = watch::channel(false);
    let setup = WebSetup {
        config: WebConfig {
            listen: Some("127.0.0.1:0".parse().unwrap()),
            frame_hz: 20.0,
            send_timeout: Duration::from_secs(1),
            ..WebConfig::default()
        },
        commands: CommandSet::default(),
        datum: None,
        title: "slow".into(),
    };
    let h = web::start(setup, Feed::Live(vec![("abe".into(), bus.clone())]), stop)
        .await
        .unwrap();
    let url = format!("ws://{}/ws", h.addr);

    // The page that stops reading: a 4 kB receive window, its hello, a watch, then nothing.
    let sock = tokio::net::TcpSocket::new_v4().unwrap();
    sock.set_recv_buffer_size(4096).unwrap();
    let stream = sock.connect(h.addr).await.unwrap();
    let (mut stalled, _) = tokio_tungstenite::client_async(url.as_str(), stream)
        .await
        .unwrap();
    let hello = stalled.next().await.unwrap().unwrap();
    assert!(hello.to_text().unwrap().contains("\"hello\""));
    stalled.send(Message::text(watch_msg())).await.unwrap();

    // The page that reads: counts frames and reports the last COUNT it saw.
    let (mut reader, _) = tokio_tungstenite::connect_async(url.as_str())
        .await
        .unwrap();
    reader.next().await.unwrap().unwrap();
    reader.send(Message::text(watch_msg())).await.unwrap();
    let (count_tx, mut count_rx) = watch::channel((0u64, -1.0f64));
    let reader_task = tokio::spawn(async move {
        let mut frames = 0u64;
        while let Some(Ok(m)) = reader.next().await {
            let Ok(t) = m.to_text() else { continue };
            let Ok(v) = serde_json::from_str::<serde_json::Value>(t) else {
                continue;
            };
            if v["type"] != "frame" {
                continue;
            }
            frames += 1;
            let mut last = count_tx.borrow().1;
            for var in v["vars"].as_array().unwrap() {
                if var["name"] == "COUNT" {
                    last = var["val"].as_f64().unwrap();
                }
            }
            count_tx.send_replace((frames, last));
        }
    });

    // An ordinary subscriber, and the publisher.
    let other = bus
        .connect(
            "other",
            ClientOptions {
                queue_capacity: 1 << 20,
                overflow: Overflow::DropNewest,
                echo: true,
            },
        )
        .unwrap();
    other.subscribe_pattern("pub", "*", Duration::ZERO);
    let publisher = Arc::new(bus.connect("pub", ClientOptions::default()).unwrap());
    let blob = "x".repeat(8000);
    let mut tick = tokio::time::interval(Duration::from_millis(2));
    let mut slowest = Duration::ZERO;
    let started = Instant::now();
    for i in 0..N {
        tick.tick().await;
        let t = Instant::now();
        publisher.publish_double("COUNT", i as f64).unwrap();
        publisher
            .publish_string(&format!("BLOB{}", i % BLOBS), format!("{i}:{blob}"))
            .unwrap();
        slowest = slowest.max(t.elapsed());
    }
    let took = started.elapsed();
    println!(
        "published {} writes in {took:?}; slowest publish {slowest:?}",
        2 * N
    );
    // A publisher that waited for the stalled page would wait at least its send_timeout
    // (1 s) and fall behind its 2 ms pace; scheduling noise on a shared machine is far
    // below either bound.
    assert!(
        slowest < Duration::from_millis(500),
        "a publish waited {slowest:?}"
    );
    assert!(
        took < Duration::from_millis(2 * N as u64) + Duration::from_secs(2),
        "the publisher fell behind: {took:?}"
    );

    // The reading page sees the last value.
    let seen = tokio::time::timeout(
        Duration::from_secs(30),
        count_rx.wait_for(|(_, c)| *c == (N - 1) as f64),
    )
    .await
    .expect("the reading page saw the last COUNT")
    .unwrap()
    .0;
    println!("the reading page got {seen} frames");
    assert!(seen >= 20, "{seen} frames");

    // The stalled page was dropped: reading it now ends (after what was buffered).
    let ended = tokio::time::timeout(Duration::from_secs(30), async {
        while let Some(Ok(_)) = stalled.next().await {}
    })
    .await;
    assert!(ended.is_ok(), "the stalled page is still connected");
    let stats = &h.state.stats;
    let dropped = stats
        .dropped_slow
        .load(std::sync::atomic::Ordering::Relaxed);
    assert_eq!(dropped, 1, "exactly the stalled page was dropped");

    // Every write reached the ordinary subscriber; no drop but the web feed's own.
    let mut got = Vec::new();
    other.try_recv_many(&mut got, usize::MAX);
    assert_eq!(got.len(), 2 * N);
    assert_eq!(other.dropped(), 0);
    let s = bus.stats();
    println!("bus: {s}");
    for (name, n) in &s.drops_by_client {
        assert_eq!(name, web::feed::CLIENT_NAME, "{name} lost {n} messages");
    }

    stop_tx.send(true).unwrap();
    h.join(Duration::from_secs(2)).await;
    reader_task.abort();
}
