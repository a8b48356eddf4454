//! Delivery delay of backseat's MOOS server as a libMOOS app sees it (issue 9,
//! spec §12.5–12.7), measured the way `umm` measures it: a publisher posts
//! one double at 10, 100 or 1000 Hz, a subscriber receives it through the
//! server, and the delay of each message is the subscriber's receive time
//! (MOOS time when its reader thread had read the packet) minus the
//! message's `time` field (the publisher's MOOS time at `Notify`). Both
//! clients are [`LibMoosClient`]s: threads, Nagle and timing messages as
//! libMOOS's asynchronous client has them.
//!
//! Run: `cargo run --release -p backseat --example moos-delay [-- --seconds S]
//! [--warp W] [--server-threads N] [--nodelay]`. Prints one table row per rate.

use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::thread;
use std::time::{Duration, Instant};

use backseat::bus::{Bus, BusConfig};
use backseat::clock::Clock;
use backseat::moos::libmoos::{LibMoosClient, LibMoosConfig};
use backseat::moos::server::{self, ServerConfig};

fn arg<T: std::str::FromStr>(name: &str) -> Option<T> {
    std::env::args()
        .skip_while(|a| a != name)
        .nth(1)
        .and_then(|v| v.parse().ok())
}

struct Row {
    hz: f64,
    sent: u64,
    got: usize,
    delays_ms: Vec<f64>,
}

fn pct(sorted: &[f64], p: f64) -> f64 {
    if sorted.is_empty() {
        return f64::NAN;
    }
    sorted[((sorted.len() - 1) as f64 * p).round() as usize]
}

fn run_rate(
    addr: std::net::SocketAddr,
    bus: &Bus,
    hz: f64,
    seconds: f64,
    cfg: &LibMoosConfig,
    i: usize,
) -> Row {
    let key = format!("UMM_DELAY_{i}");
    let mut scfg = cfg.clone();
    scfg.name = format!("umm_sub_{i}");
    let sub = LibMoosClient::connect(addr, &scfg).expect("subscriber connects");
    sub.register(&key, 0.0);
    // Wait until the server holds the registration.
    let t0 = Instant::now();
    while !bus
        .snapshot()
        .iter()
        .any(|v| v.name == key && v.subscribers.iter().any(|s| s == sub.name()))
    {
        assert!(
            t0.elapsed() < Duration::from_secs(10),
            "registration never arrived"
        );
        thread::sleep(Duration::from_millis(1));
    }
    let mut pcfg = cfg.clone();
    pcfg.name = format!("umm_pub_{i}");
    let publisher = LibMoosClient::connect(addr, &pcfg).expect("publisher connects");
    let n = (hz * seconds).round().max(1.0) as u64;
    let done = Arc::new(AtomicBool::new(false));
    let collector = {
        let done = done.clone();
        let key = key.clone();
        let warp = cfg.warp;
        thread::spawn(move || {
            let mut d = Vec::new();
            let mut idle_since: Option<Instant> = None;
            // Until every message came, or 5 s without mail once all were sent.
            while (d.len() as u64) < n {
                let mail = sub.wait_mail(Duration::from_millis(100));
                if mail.is_empty() {
                    if done.load(Ordering::Acquire)
                        && idle_since.get_or_insert_with(Instant::now).elapsed()
                            > Duration::from_secs(5)
                    {
                        break;
                    }
                    continue;
                }
                idle_since = None;
                for r in mail {
                    if r.msg.key == key {
                        // MOOS seconds / warp = wall seconds.
                        d.push((r.moos_rx - r.msg.time) * 1e3 / warp);
                    }
                }
            }
            d
        })
    };
    let start = Instant::now();
    for k in 0..n {
        let due = start + Duration::from_secs_f64(k as f64 / hz);
        let now = Instant::now();
        if due > now {
            thread::sleep(due - now);
        }
        publisher.notify_double(&key, k as f64, None);
    }
    done.store(true, Ordering::Release);
    let mut delays_ms = collector.join().expect("collector");
    let got = delays_ms.len();
    delays_ms.sort_by(f64::total_cmp);
    Row {
        hz,
        sent: n,
        got,
        delays_ms,
    }
}

fn main() {
    let seconds: f64 = arg("--seconds").unwrap_or(20.0);
    let warp: f64 = arg("--warp").unwrap_or(1.0);
    let workers: usize = arg("--server-threads").unwrap_or(2);
    let nodelay = std::env::args().any(|a| a == "--nodelay");
    let rt = tokio::runtime::Builder::new_multi_thread()
        .worker_threads(workers)
        .enable_all()
        .build()
        .expect("runtime");
    let listener = rt
        .block_on(tokio::net::TcpListener::bind("127.0.0.1:0"))
        .expect("bind");
    let addr = listener.local_addr().expect("addr");
    let bus = Bus::new(Clock::wall_warped(warp), BusConfig::default());
    let server_bus = bus.clone();
    rt.spawn(async move {
        server::serve(
            listener,
            server_bus,
            ServerConfig::default(),
            std::future::pending(),
        )
        .await
    });
    let mut cfg = LibMoosConfig::new("umm", warp);
    cfg.tcp_nodelay = nodelay;
    println!(
        "warp {warp}, {seconds} s per rate, clients: libMOOS-like asynchronous, TCP_NODELAY {}",
        if nodelay {
            "on"
        } else {
            "off (libMOOS default)"
        }
    );
    println!();
    println!("| rate | received | delay ms mean | p10 | median | p90 | p99 | max | > 5 ms |");
    println!("|---|---|---|---|---|---|---|---|---|");
    for (i, hz) in [10.0, 100.0, 1000.0].into_iter().enumerate() {
        let r = run_rate(addr, &bus, hz, seconds, &cfg, i);
        let mean = r.delays_ms.iter().sum::<f64>() / r.delays_ms.len().max(1) as f64;
        println!(
            "| {:.0} Hz | {} of {} | {:.3} | {:.3} | {:.3} | {:.3} | {:.3} | {:.3} | {} |",
            r.hz,
            r.got,
            r.sent,
            mean,
            pct(&r.delays_ms, 0.10),
            pct(&r.delays_ms, 0.5),
            pct(&r.delays_ms, 0.9),
            pct(&r.delays_ms, 0.99),
            r.delays_ms.last().copied().unwrap_or(f64::NAN),
            r.delays_ms.iter().filter(|&&d| d > 5.0).count()
        );
    }
}
