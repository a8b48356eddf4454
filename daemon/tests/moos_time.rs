//! MOOS time through backseat's MOOS server as libMOOS apps see it (issue 9,
//! spec §12.4–12.7, §4.3): at warps 1, 10, 50 and 100, libMOOS-like
//! asynchronous clients ([`LibMoosClient`]: its handshake, time fields, skew
//! rule, writer and reader threads) get the welcome skew, message times,
//! `DB_TIME` and timing echoes a MOOSDB would give them, and a helm-style skew
//! check (`ok_skew` 60 s) accepts every mail. Also `backseat sim --moos-port
//! --warp 10` serves MOOS time.

use std::net::SocketAddr;
use std::time::{Duration, Instant};

use backseat::bus::{Bus, BusConfig};
use backseat::clock::{moos_time_now, Clock};
use backseat::moos::client;
use backseat::moos::libmoos::{moos_local_time, LibMoosClient, LibMoosConfig, Received};
use backseat::moos::server::{self, ServerConfig};
use backseat_protocols::moos::MsgType;
use tokio::net::TcpListener;

/// The helm's `ok_skew` default (§4.3).
const OK_SKEW: f64 = 60.0;
const T: Duration = Duration::from_secs(10);

struct Db {
    addr: SocketAddr,
    bus: Bus,
    _rt: tokio::runtime::Runtime,
}

fn start_db(warp: f64, hostname: &str) -> Db {
    let rt = tokio::runtime::Builder::new_multi_thread()
        .worker_threads(2)
        .enable_all()
        .build()
        .unwrap();
    let listener = rt.block_on(TcpListener::bind("127.0.0.1:0")).unwrap();
    let addr = listener.local_addr().unwrap();
    let bus = Bus::new(
        Clock::wall_warped(warp),
        BusConfig {
            community: "warp".into(),
        },
    );
    let cfg = ServerConfig {
        hostname: hostname.into(),
        db_vars_period: Duration::from_millis(100),
        ..ServerConfig::default()
    };
    rt.spawn(server::serve(
        listener,
        bus.clone(),
        cfg,
        std::future::pending(),
    ));
    Db { addr, bus, _rt: rt }
}

fn wait_registered(bus: &Bus, var: &str, who: &str) {
    let t0 = Instant::now();
    while !bus
        .snapshot()
        .iter()
        .any(|v| v.name == var && v.subscribers.iter().any(|s| s == who))
    {
        assert!(t0.elapsed() < T, "{who} never registered for {var}");
        std::thread::yield_now();
    }
}

/// Collect mail until `pred` holds for what was received or `T` passes.
fn collect_until(c: &LibMoosClient, mut pred: impl FnMut(&[Received]) -> bool) -> Vec<Received> {
    let t0 = Instant::now();
    let mut got = Vec::new();
    while !pred(&got) {
        assert!(t0.elapsed() < T, "timed out; got {} messages", got.len());
        got.extend(c.wait_mail(Duration::from_millis(50)));
    }
    got
}

/// The helm's rule (§4.3): |now − msg.time| ≤ ok_skew, now = the app's MOOS time.
fn helm_accepts(r: &Received) -> bool {
    (r.moos_rx - r.msg.time).abs() <= OK_SKEW
}

fn check_warp(warp: f64) {
    // Same host: libMOOS keeps its clock uncorrected (the welcome names our host).
    let db = start_db(warp, &backseat::moos::hostname());
    let t0 = Instant::now();
    let before = moos_local_time(warp);
    let sub = LibMoosClient::connect(db.addr, &LibMoosConfig::new("sub", warp)).unwrap();
    let connect_wall = t0.elapsed().as_secs_f64();
    assert!(!sub.corrects_time(), "same host: no skew correction");
    assert_eq!(sub.skew(), 0.0);
    // The welcome's skew is server MOOS time − the client's time in its name
    // message: both Unix × warp, so it is the handshake's duration (× warp),
    // give or take the client's microsecond clock.
    let w = sub.welcome();
    assert!(
        w.skew >= -2e-6 * warp && w.skew <= (connect_wall + 2e-6) * warp,
        "warp {warp}: welcome skew {} for a {connect_wall} s handshake",
        w.skew
    );
    assert!(w.time >= before && w.time <= moos_local_time(warp) + 1e-6 * warp);
    assert!(
        w.time > 1.0e9 * warp,
        "MOOS time is Unix time × warp: {}",
        w.time
    );

    sub.register("NAV_X", 0.0);
    sub.register("DB_TIME", 0.0);
    sub.register("DB_UPTIME", 0.0);
    wait_registered(&db.bus, "NAV_X", "sub");
    let publisher = LibMoosClient::connect(db.addr, &LibMoosConfig::new("pub", warp)).unwrap();
    let mut posted = Vec::new();
    for i in 0..20 {
        let t = publisher.moos_time();
        publisher.notify_double("NAV_X", f64::from(i), Some(t));
        posted.push(t);
        std::thread::sleep(Duration::from_millis(5));
    }
    let got = collect_until(&sub, |g| {
        g.iter().filter(|r| r.msg.key == "NAV_X").count() == 20
            && g.iter().filter(|r| r.msg.key == "DB_TIME").count() >= 2
    });
    let nav: Vec<&Received> = got.iter().filter(|r| r.msg.key == "NAV_X").collect();
    for (r, t) in nav.iter().zip(&posted) {
        // The writer's time goes through the server bit for bit.
        assert_eq!(
            r.msg.time.to_bits(),
            t.to_bits(),
            "warp {warp}: time changed"
        );
        assert_eq!(r.msg.source, "pub");
        assert!(r.moos_rx >= r.msg.time, "received before it was sent?");
    }
    for r in &got {
        assert!(
            helm_accepts(r),
            "warp {warp}: helm would drop {} (skew {})",
            r.msg.key,
            r.moos_rx - r.msg.time
        );
    }
    // DB_TIME: the server's MOOS time when it wrote it, which is its time stamp
    // too, a moment before the subscriber read it.
    for r in got.iter().filter(|r| r.msg.key == "DB_TIME") {
        assert_eq!(r.msg.dval, r.msg.time);
        assert_eq!(r.msg.source, "MOOSDB_warp");
        let lag = r.moos_rx - r.msg.dval;
        assert!(
            lag >= -2e-6 * warp && lag < 1.0 * warp,
            "warp {warp}: DB_TIME {} read at {} (lag {lag})",
            r.msg.dval,
            r.moos_rx
        );
    }
    let up = got.iter().rfind(|r| r.msg.key == "DB_UPTIME").unwrap();
    assert!(
        up.msg.dval >= 0.0 && up.msg.dval < 60.0 * warp,
        "{}",
        up.msg.dval
    );
    // Timing messages went out (one at once, then once a warped second) and
    // every one came back echoed.
    assert!(sub.timing_sent() >= 1);
    let t0 = Instant::now();
    while sub.timing_echoes() < sub.timing_sent() {
        assert!(t0.elapsed() < T, "timing echo missing");
        std::thread::yield_now();
    }
}

#[test]
fn r9_libmoos_clients_see_moos_time_warp_1() {
    check_warp(1.0);
}

#[test]
fn r9_libmoos_clients_see_moos_time_warp_10() {
    check_warp(10.0);
}

#[test]
fn r9_libmoos_clients_see_moos_time_warp_50() {
    check_warp(50.0);
}

#[test]
fn r9_libmoos_clients_see_moos_time_warp_100() {
    check_warp(100.0);
}

/// A client on "another host" corrects its clock from the welcome and the
/// timing echoes; both clocks are the same here, so its skew must stay near 0
/// (MOOSDB's echo dval is its local warped time; a wrong echo would drag the
/// estimate away).
#[test]
fn r9_skew_correction_from_welcome_and_echoes_stays_near_zero() {
    for warp in [1.0, 10.0, 50.0, 100.0] {
        let db = start_db(warp, "some-other-host");
        let c = LibMoosClient::connect(db.addr, &LibMoosConfig::new("remote", warp)).unwrap();
        assert!(c.corrects_time());
        // Force several timing round trips: one goes out with each packet at most once a
        // warped second.
        let t0 = Instant::now();
        while c.timing_echoes() < 3 {
            assert!(t0.elapsed() < Duration::from_secs(20), "no echoes");
            c.notify_double("PING", 1.0, None);
            std::thread::sleep(Duration::from_millis(20));
        }
        // Loopback round trips are well under 50 ms of wall time.
        assert!(
            c.skew().abs() < 0.05 * warp,
            "warp {warp}: skew {} from echoes",
            c.skew()
        );
    }
}

/// The `T` echo as MOOSDB fills it: `dval` = the server's warped local time at
/// the packet, `dval2` = 0, the client's own `time` kept.
#[tokio::test]
async fn r9_timing_echo_carries_server_warped_time() {
    for warp in [1.0, 10.0, 50.0, 100.0] {
        let listener = TcpListener::bind("127.0.0.1:0").await.unwrap();
        let addr = listener.local_addr().unwrap();
        let bus = Bus::new(Clock::wall_warped(warp), BusConfig::default());
        let srv = tokio::spawn(server::serve(
            listener,
            bus,
            ServerConfig::default(),
            std::future::pending(),
        ));
        let (mut tx, mut rx, _) =
            client::connect(addr, "echo", moos_time_now(warp).as_secs_f64(), T)
                .await
                .unwrap();
        let mine = 1.234_567_890_123e9 * warp;
        let before = moos_time_now(warp).as_secs_f64();
        tx.send_timing(mine).await.unwrap();
        let echo = loop {
            let msgs = tokio::time::timeout(T, rx.recv_raw())
                .await
                .unwrap()
                .unwrap();
            if let Some(m) = msgs.into_iter().find(|m| m.kind == MsgType::Timing) {
                break m;
            }
        };
        let after = moos_time_now(warp).as_secs_f64();
        assert_eq!(echo.time, mine);
        assert!(
            echo.dval >= before && echo.dval <= after,
            "{before} {} {after}",
            echo.dval
        );
        assert_eq!(echo.dval2, 0.0);
        srv.abort();
    }
}

/// `backseat sim --moos-port P --warp 10`: what the sim serves is stamped in MOOS
/// time (Unix time × 10), so a libMOOS app at warp 10 accepts it.
#[test]
fn r9_sim_moos_port_serves_moos_time() {
    // A port the system just gave out (the CLI takes a number).
    let port = std::net::TcpListener::bind("127.0.0.1:0")
        .unwrap()
        .local_addr()
        .unwrap()
        .port();
    let cli = <backseat::cli::Cli as clap::Parser>::try_parse_from([
        "backseat",
        "sim",
        "--moos-port",
        &port.to_string(),
        "--warp",
        "10",
        "--duration",
        "40",
        "--no-log",
        "--quiet",
    ])
    .unwrap();
    // The CLI's future holds the sim's apps (not Send): its own thread and runtime.
    let sim = std::thread::spawn(move || {
        tokio::runtime::Builder::new_multi_thread()
            .worker_threads(2)
            .enable_all()
            .build()
            .unwrap()
            .block_on(backseat::cli::execute(cli, std::future::pending()))
    });
    let addr: SocketAddr = ([127, 0, 0, 1], port).into();
    let t0 = Instant::now();
    let c = loop {
        match LibMoosClient::connect(addr, &LibMoosConfig::new("uXMS_sim", 10.0)) {
            Ok(c) => break c,
            Err(e) => {
                assert!(t0.elapsed() < T, "sim never served: {e}");
                std::thread::sleep(Duration::from_millis(20));
            }
        }
    };
    let w = c.welcome().clone();
    assert!(
        w.time > 1.0e10 && w.skew.abs() < 20.0,
        "welcome at {} (skew {}): not MOOS time at warp 10",
        w.time,
        w.skew
    );
    c.register("NAV_X", 0.0);
    c.register("DB_TIME", 0.0);
    let got = collect_until(&c, |g| {
        g.iter().filter(|r| r.msg.key == "NAV_X").count() >= 5
            && g.iter().any(|r| r.msg.key == "DB_TIME")
    });
    for r in &got {
        assert!(r.msg.time > 1.0e10, "{} stamped {}", r.msg.key, r.msg.time);
        assert!(
            helm_accepts(r),
            "{} skew {}",
            r.msg.key,
            r.moos_rx - r.msg.time
        );
    }
    drop(c);
    // 40 simulated seconds at warp 10: the run ends by itself.
    let r = sim.join().unwrap();
    assert!(r.is_ok(), "{r:?}");
}

/// `backseat poke` at a warped DB stamps its writes with the DB's MOOS time
/// (as uPokeDB with the mission's warp would), so the helm takes `DEPLOY`.
#[tokio::test]
async fn r9_poke_stamps_with_the_db_moos_time() {
    let warp = 50.0;
    let listener = TcpListener::bind("127.0.0.1:0").await.unwrap();
    let addr = listener.local_addr().unwrap();
    let bus = Bus::new(Clock::wall_warped(warp), BusConfig::default());
    let srv = tokio::spawn(server::serve(
        listener,
        bus.clone(),
        ServerConfig::default(),
        std::future::pending(),
    ));
    use backseat::moos::tools::{poke, Assignment};
    let r = poke(
        &addr.to_string(),
        &[Assignment::parse("DEPLOY=true").unwrap()],
        T,
    )
    .await
    .unwrap();
    assert!(r[0].accepted, "{r:?}");
    let v = bus.get("DEPLOY").unwrap();
    let skew = bus.now().secs_since(v.time);
    assert!(
        (0.0..OK_SKEW).contains(&skew),
        "DEPLOY stamped {skew} s off"
    );
    srv.abort();
}
