//! Platform `moos` (issue: the gateway daemon): the vehicle side is other MOOS programs,
//! as on a boat whose front seat already runs MOOS apps. Here the front seat is a
//! uSimMarineV22 of our own making (the vehicle model behind a MOOS client connection):
//! it reads DESIRED_THRUST/RUDDER from backseat's served bus and posts NAV_*. backseat runs
//! the helm, the PID and the safety core; the bundled mission must complete, with the
//! safety core reaching COMMAND once the external nav flows.

use std::time::Duration;

use backseat::clock::Clock;
use backseat::config::{ConfigFile, MoosMode};
use backseat::control::MailValue;
use backseat::moos::client::{self, register};
use backseat::moos::tools::{poke, Assignment};
use backseat::service::daemon::{self, DaemonClock, DaemonSpec};
use backseat::service::notify::Notifier;
use backseat::vehicle::{SimConfig, VehicleModel};
use backseat_protocols::moos::{DataType, Message};

const WARP: f64 = 10.0;

/// The external simulator: until `stop`, at 10 Hz of MOOS time.
async fn front_seat(addr: String, clock: Clock, mut stop: tokio::sync::watch::Receiver<bool>) {
    let (mut tx, mut rx, _) = client::connect(
        addr.as_str(),
        "uSimMarineV22",
        clock.now().as_secs_f64(),
        Duration::from_secs(5),
    )
    .await
    .expect("the front seat connects");
    let mut regs = vec![
        register("DESIRED_THRUST", 0.0),
        register("DESIRED_RUDDER", 0.0),
    ];
    tx.send(&mut regs).await.unwrap();
    let pairs: Vec<(String, String)> = [("start_pos", "x=0,y=-20,heading=180"), ("prefix", "NAV")]
        .iter()
        .map(|(k, v)| (k.to_string(), v.to_string()))
        .collect();
    let cfg = SimConfig::from_pairs(&pairs).unwrap();
    let geo = backseat::geodesy::Geodesy::new(43.825300, -70.330400).ok();
    let mut model = VehicleModel::new(&cfg, geo, clock.now().as_secs_f64());
    let mut tick = tokio::time::interval(Duration::from_secs_f64(0.1 / WARP));
    loop {
        tokio::select! {
            _ = stop.changed() => return,
            r = rx.recv() => {
                let Ok(msgs) = r else { return };
                let now = clock.now().as_secs_f64();
                for m in msgs {
                    if m.data_type == DataType::Double {
                        model.handle_mail(now, &m.key, MailValue::Num(m.dval));
                    }
                }
            }
            _ = tick.tick() => {
                let now = clock.now().as_secs_f64();
                if let Some(nav) = model.iterate(now) {
                    let mut out: Vec<Message> = vec![
                        Message::notify_double("NAV_X", nav.x, now),
                        Message::notify_double("NAV_Y", nav.y, now),
                        Message::notify_double("NAV_HEADING", nav.heading, now),
                        Message::notify_double("NAV_SPEED", nav.speed, now),
                        Message::notify_double("NAV_DEPTH", nav.depth, now),
                    ];
                    if let (Some(a), Some(b)) = (nav.lat, nav.lon) {
                        out.push(Message::notify_double("NAV_LAT", a, now));
                        out.push(Message::notify_double("NAV_LONG", b, now));
                    }
                    if tx.send(&mut out).await.is_err() {
                        return;
                    }
                }
            }
        }
    }
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn the_helm_drives_a_moos_front_seat_through_the_served_bus() {
    let mut file = ConfigFile::embedded();
    file.raw.platform.kind = "moos".into();
    // Thresholds in MOOS time; half a second of wall time at warp 10.
    file.raw.platform.nav_stale_after = 5.0;
    file.raw.platform.command_stale_after = 5.0;
    file.raw.logging.dir = String::new();
    file.raw.moos.port = 0;
    file.raw.moos.time_warp = WARP;
    let config = file.validate().unwrap();
    assert!(matches!(config.moos.mode, MoosMode::Serve(_)));
    let clock = Clock::wall_warped(WARP);
    let (addr_tx, addr_rx) = tokio::sync::oneshot::channel();
    let (stop_tx, stop_rx) = tokio::sync::watch::channel(false);
    let mut stop_daemon = stop_rx.clone();
    let spec = DaemonSpec {
        config,
        clock: DaemonClock::Wall(clock.clone()),
        helm: backseat::cli::sim_helm(),
        seed: 1,
        stop: Default::default(),
        deploy: Vec::new(),
        pokes: Vec::new(),
        twins: None,
        notifier: std::sync::Arc::new(Notifier::disabled()),
        on_bound: Some(Box::new(move |a| {
            let _ = addr_tx.send(a);
        })),
    };
    let d = tokio::spawn(daemon::run(spec, async move {
        let _ = stop_daemon.wait_for(|s| *s).await;
    }));
    let addr = addr_rx.await.expect("bound").to_string();
    let fs = tokio::spawn(front_seat(addr.clone(), clock.clone(), stop_rx.clone()));

    // A watcher of the states and the mission.
    let (mut wtx, mut wrx, _) = client::connect(
        addr.as_str(),
        "watcher",
        clock.now().as_secs_f64(),
        Duration::from_secs(5),
    )
    .await
    .unwrap();
    let mut regs = vec![register("BACKSEAT_STATE", 0.0), register("MISSION", 0.0)];
    wtx.send(&mut regs).await.unwrap();
    tokio::time::sleep(Duration::from_secs(1)).await;
    let deploy = [
        Assignment::parse("DEPLOY=true").unwrap(),
        Assignment::parse("MOOS_MANUAL_OVERRIDE=false").unwrap(),
    ];
    poke(&addr, &deploy, Duration::from_secs(5)).await.unwrap();
    let mut states = Vec::new();
    let mut done = false;
    let end = tokio::time::Instant::now() + Duration::from_secs(120);
    let mut beat = tokio::time::interval(Duration::from_secs(1));
    while !done {
        tokio::select! {
            r = tokio::time::timeout_at(end, wrx.recv()) => {
                let msgs = r.expect("the mission completes in time").expect("watcher connected");
                for m in msgs {
                    let v = String::from_utf8_lossy(&m.sval).into_owned();
                    match m.key.as_str() {
                        "BACKSEAT_STATE" => states.push(v),
                        "MISSION" if v == "complete" => done = true,
                        _ => {}
                    }
                }
            }
            _ = beat.tick() => { let _ = wtx.send_timing(clock.now().as_secs_f64()).await; }
        }
    }
    assert!(states.iter().any(|s| s == "COMMAND"), "{states:?}");
    let _ = stop_tx.send(true);
    let report = tokio::time::timeout(Duration::from_secs(5), d)
        .await
        .expect("the daemon stops")
        .unwrap()
        .unwrap();
    let _ = fs.await;
    assert!(report.outcome.is_some());
}
