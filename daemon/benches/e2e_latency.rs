//! End-to-end latency (issue 17, BENCHMARKS.md "End-to-end latency"): a position from the
//! GPS on a pty to the actuator frame it causes on the CAN side of an SLCAN adapter on
//! another pty, through a real `backseat run` process with the bundled mission: NMEA
//! driver → adapter (NAV_X/NAV_Y) → helm tick (waypoint bearing) → PID tick
//! (DESIRED_RUDDER) → mixer → `dronecan` driver → SLCAN bytes → adapter twin → CAN frame.
//!
//! ```text
//! cargo bench -p backseat --bench e2e_latency [-- --samples 100]
//! ```
//!
//! The bench is the GPS (NMEA sentences at 10 Hz on the pty, as a receiver writes them)
//! and the SLCAN adapter with an ESC and a rudder servo behind it. The boat is made to
//! jump between two positions 1 km apart on either side of the survey (west of it, then
//! east), heading north, every 1.0–1.25 s (so the jumps fall at every phase of the apps'
//! ticks): from the west the waypoint lies east, from the
//! east it lies west, so every jump flips the sign of the rudder. For each jump it takes
//! the times of
//!
//! * t0: the bench writes the first sentence of the new position (wall clock),
//! * t1: `NAV_X` with the new position posted on the daemon's bus (the post's own time,
//!   read over MOOS),
//! * t2: the helm's next `DESIRED_HEADING` (its post time),
//! * t3: the controller's first `DESIRED_RUDDER` of the new sign,
//! * t4: the first `actuator.ArrayCommand` frame of the new sign on the CAN bus (wall).
//!
//! and prints the stages: nav in (t1−t0) and actuation (t4−t3) are the processing path
//! of the gateway; helm (t2−t1) and controller (t3−t2) are dominated by the wait for the
//! apps' next tick (the mission's helm runs at AppTick 4, its PID at 20).

use std::process::Stdio;
use std::sync::{Arc, Mutex};
use std::time::{Duration, SystemTime, UNIX_EPOCH};

use backseat::geodesy::Geodesy;
use backseat::moos::client::{self, register};
use backseat::moos::tools::{poke, Assignment};
use backseat_drivers::can::bus::CanBus;
use backseat_drivers::can::dronecan_twin::{self, EscTwinConfig, EscTwinControl};
use backseat_drivers::can::{slcan_twin, CanLink};
use backseat_drivers::gps::{NmeaTwin, NmeaTwinConfig};
use backseat_drivers::pty::PtyPair;
use backseat_drivers::twin::{SimVehicle, VehicleState};
use backseat_protocols::dronecan::types::actuator::ArrayCommand;
use backseat_protocols::dronecan::DataType;
use backseat_protocols::msg::{CourseCommand, ThrustCommand};
use tokio::io::{AsyncBufReadExt, AsyncWriteExt, BufReader};
use tokio::sync::watch;

/// The bundled mission's datum.
const LAT0: f64 = 42.3584;
const LON0: f64 = -71.0876;
/// The two positions (local x, y): west and east of the survey box (x 30…110).
const WEST: (f64, f64) = (-930.0, -20.0);
const EAST: (f64, f64) = (1070.0, -20.0);

fn wall() -> f64 {
    SystemTime::now()
        .duration_since(UNIX_EPOCH)
        .map(|d| d.as_secs_f64())
        .unwrap_or(0.0)
}

/// The ESC twin's vehicle: it takes the thrust and goes nowhere (the bench says where
/// the boat is).
struct Nowhere;

impl SimVehicle for Nowhere {
    fn state(&self) -> VehicleState {
        VehicleState::default()
    }
    fn set_thrust(&self, _cmd: &ThrustCommand) {}
    fn set_course(&self, _cmd: Option<CourseCommand>) {}
}

fn pct(sorted: &[f64], p: f64) -> f64 {
    if sorted.is_empty() {
        return f64::NAN;
    }
    let i = ((sorted.len() as f64 - 1.0) * p).round() as usize;
    sorted[i.min(sorted.len() - 1)]
}

type Log = Arc<Mutex<Vec<(f64, String, f64)>>>;

#[tokio::main(flavor = "multi_thread", worker_threads = 2)]
async fn main() {
    let mut samples = 60usize;
    let mut args = std::env::args().skip(1);
    while let Some(a) = args.next() {
        match a.as_str() {
            "--samples" => {
                samples = args
                    .next()
                    .and_then(|v| v.parse().ok())
                    .expect("--samples N")
            }
            // `cargo bench` passes `--bench`.
            "--bench" => {}
            other => panic!("unknown argument {other} (expected --samples N)"),
        }
    }
    let dir = std::env::temp_dir().join(format!("backseat-e2e-latency-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(dir.join("logs")).expect("scratch directory");
    let (stop_tx, stop) = watch::channel(false);

    // The SLCAN adapter, the ESC and the rudder servo, and an observer on their bus.
    let can = CanBus::named("e2e-latency");
    let (slcan_master, _slcan_guard) = PtyPair::open(Some(&dir.join("slcan")))
        .expect("a pty for the SLCAN adapter")
        .into_parts();
    tokio::spawn(slcan_twin::run(slcan_master, can.node(), stop.clone()));
    tokio::spawn(dronecan_twin::run(
        can.node(),
        EscTwinConfig::new(&[0], &[0]),
        Arc::new(Nowhere),
        EscTwinControl::default(),
        stop.clone(),
    ));
    let frames: Arc<Mutex<Vec<(f64, f32)>>> = Arc::default();
    {
        let mut obs = can.node();
        let frames = frames.clone();
        tokio::spawn(async move {
            let id = u32::from(ArrayCommand::TYPE_ID) << 8;
            while let Ok(f) = obs.receive().await {
                let d = f.data();
                if f.id().as_raw() & 0x00FF_FF80 != id || d.len() < 2 {
                    continue;
                }
                if let Ok(c) = ArrayCommand::decode(&d[..d.len() - 1]) {
                    if let Some(cmd) = c.commands.iter().find(|c| c.actuator_id == 0) {
                        frames.lock().unwrap().push((wall(), cmd.command_value));
                    }
                }
            }
        });
    }

    // The GPS: the twin's sentences for the position the bench chooses.
    let (mut gps, _gps_guard) = PtyPair::open(Some(&dir.join("gps")))
        .expect("a pty for the GPS")
        .into_parts();
    let geo = Geodesy::new(LAT0, LON0).expect("the datum");
    let east = Arc::new(std::sync::atomic::AtomicBool::new(false));
    let jumps: Arc<Mutex<Vec<(f64, bool)>>> = Arc::default();
    {
        let east = east.clone();
        let jumps = jumps.clone();
        let mut stop = stop.clone();
        tokio::spawn(async move {
            let mut twin = NmeaTwin::new(&NmeaTwinConfig::default()).expect("the NMEA twin");
            let mut iv = tokio::time::interval(Duration::from_millis(100));
            let mut was = None;
            loop {
                tokio::select! {
                    _ = stop.changed() => return,
                    _ = iv.tick() => {}
                }
                let e = east.load(std::sync::atomic::Ordering::Relaxed);
                let (x, y) = if e { EAST } else { WEST };
                let (lat, lon) = geo.local_to_latlon(x, y);
                let s = VehicleState {
                    time_s: wall(),
                    lat_deg: lat,
                    lon_deg: lon,
                    x_m: x,
                    y_m: y,
                    heading_deg: 0.0,
                    cog_deg: 0.0,
                    speed_mps: 1.0,
                    sog_mps: 1.0,
                    ..VehicleState::default()
                };
                let bytes = twin.step(&s).to_vec();
                if bytes.is_empty() {
                    continue;
                }
                let t0 = wall();
                if gps.write_all(&bytes).await.is_err() {
                    return;
                }
                if was != Some(e) {
                    jumps.lock().unwrap().push((t0, e));
                    was = Some(e);
                }
            }
        });
    }

    // The daemon.
    let config = dir.join("vehicle.toml");
    std::fs::write(
        &config,
        format!(
            "[platform]\ntype = \"drivers\"\n[moos]\nport = 0\n\
             [logging]\ndir = \"{logs}\"\n\
             [[driver]]\nname = \"gps\"\nkind = \"nmea\"\nlink = \"serial:{gps}:4800\"\n\
             [[driver]]\nname = \"escs\"\nkind = \"dronecan\"\nlink = \"slcan:{slcan}:115200\"\n\
             esc_indices = [0]\nactuator_ids = [0]\nrate_hz = 50\n",
            logs = dir.join("logs").display(),
            gps = dir.join("gps").display(),
            slcan = dir.join("slcan").display(),
        ),
    )
    .expect("the config");
    let mut child = tokio::process::Command::new(env!("CARGO_BIN_EXE_backseat"))
        .args(["run", "-c"])
        .arg(&config)
        .env_remove("NOTIFY_SOCKET")
        .env("RUST_LOG", "warn")
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .kill_on_drop(true)
        .spawn()
        .expect("backseat runs");
    let mut err = BufReader::new(child.stderr.take().expect("stderr")).lines();
    let moos = loop {
        let line = err
            .next_line()
            .await
            .expect("the daemon's stderr")
            .expect("the daemon reports its MOOS address");
        if let Some(a) = line.strip_prefix("backseat: serving MOOS on ") {
            break a.trim().to_string();
        }
    };
    tokio::spawn(async move { while let Ok(Some(_)) = err.next_line().await {} });

    // A MOOS watcher keeping each post's own time.
    let log: Log = Arc::default();
    {
        let (mut tx, mut rx, _) =
            client::connect(&moos, "e2e_latency_watch", 0.0, Duration::from_secs(10))
                .await
                .expect("the watcher connects");
        let mut regs: Vec<_> = [
            "NAV_X",
            "DESIRED_HEADING",
            "DESIRED_RUDDER",
            "BACKSEAT_STATE",
        ]
        .iter()
        .map(|v| register(v, 0.0))
        .collect();
        tx.send(&mut regs).await.expect("the watcher registers");
        let log = log.clone();
        tokio::spawn(async move {
            let mut beat = tokio::time::interval(Duration::from_secs(1));
            loop {
                tokio::select! {
                    r = rx.recv() => {
                        let Ok(msgs) = r else { return };
                        let mut l = log.lock().unwrap();
                        for m in msgs {
                            let s = String::from_utf8_lossy(&m.sval).into_owned();
                            l.push((m.time, m.key.clone(), if s.is_empty() { m.dval } else { f64::NAN }));
                            if m.key == "BACKSEAT_STATE" {
                                l.push((m.time, format!("STATE={s}"), 0.0));
                            }
                        }
                    }
                    _ = beat.tick() => {
                        if tx.send_timing(0.0).await.is_err() {
                            return;
                        }
                    }
                }
            }
        });
    }
    let assign: Vec<Assignment> = ["DEPLOY=true", "MOOS_MANUAL_OVERRIDE=false"]
        .iter()
        .map(|a| Assignment::parse(a).expect("an assignment"))
        .collect();
    poke(&moos, &assign, Duration::from_secs(10))
        .await
        .expect("deploy");
    let command = tokio::time::timeout(Duration::from_secs(30), async {
        loop {
            if log
                .lock()
                .unwrap()
                .iter()
                .any(|(_, k, _)| k == "STATE=COMMAND")
            {
                return;
            }
            tokio::time::sleep(Duration::from_millis(20)).await;
        }
    })
    .await;
    if command.is_err() {
        panic!("no COMMAND within 30 s: {:?}", log.lock().unwrap());
    }
    tokio::time::sleep(Duration::from_secs(2)).await;

    // The jumps.
    jumps.lock().unwrap().clear();
    for i in 0..samples {
        east.store(i % 2 == 0, std::sync::atomic::Ordering::Relaxed);
        // A second and a varying part of the helm's 250 ms period, so that the jumps land
        // at every phase of the apps' ticks (a whole second would always hit the same one).
        let phase = (i as u64 * 97) % 250;
        tokio::time::sleep(Duration::from_millis(1000 + phase)).await;
    }
    let _ = stop_tx.send(true);
    let _ = child.start_kill();

    // The stages of each jump.
    let log = log.lock().unwrap().clone();
    let frames = frames.lock().unwrap().clone();
    let jumps = jumps.lock().unwrap().clone();
    let mut st: [Vec<f64>; 5] = Default::default();
    let mut missed = 0;
    for (t0, e) in &jumps {
        let x_new = if *e { EAST.0 } else { WEST.0 };
        let first = |from: f64, key: &str, ok: &dyn Fn(f64) -> bool| {
            log.iter()
                .find(|(t, k, v)| *t >= from && k == key && ok(*v))
                .map(|(t, _, v)| (*t, *v))
        };
        let Some((t1, _)) = first(*t0, "NAV_X", &|v| (v - x_new).abs() < 1.0) else {
            missed += 1;
            continue;
        };
        let Some((t2, _)) = first(t1, "DESIRED_HEADING", &|_| true) else {
            missed += 1;
            continue;
        };
        let before = log
            .iter()
            .rev()
            .find(|(t, k, _)| *t < *t0 && k == "DESIRED_RUDDER")
            .map(|(_, _, v)| v.signum())
            .unwrap_or(0.0);
        let Some((t3, r)) = first(t2, "DESIRED_RUDDER", &|v| v != 0.0 && v.signum() != before)
        else {
            missed += 1;
            continue;
        };
        let Some((t4, _)) = frames
            .iter()
            .find(|(t, v)| *t >= t3 && f64::from(*v).signum() == r.signum() && *v != 0.0)
        else {
            missed += 1;
            continue;
        };
        st[0].push((t1 - t0) * 1e3);
        st[1].push((t2 - t1) * 1e3);
        st[2].push((t3 - t2) * 1e3);
        st[3].push((t4 - t3) * 1e3);
        st[4].push((t4 - t0) * 1e3);
    }
    let mut path: Vec<f64> = st[0].iter().zip(&st[3]).map(|(a, b)| a + b).collect();
    path.sort_by(f64::total_cmp);
    for s in &mut st {
        s.sort_by(f64::total_cmp);
    }
    println!(
        "end-to-end latency, GPS pty to CAN frame ({} jumps measured, {missed} not traced)",
        st[4].len()
    );
    println!("| stage | median ms | p99 ms | max ms |");
    println!("|---|---:|---:|---:|");
    let names = [
        "nav in: sentence written → NAV_X posted",
        "helm: NAV_X → DESIRED_HEADING (waits for the helm tick)",
        "controller: DESIRED_HEADING → DESIRED_RUDDER (waits for the PID tick)",
        "actuation: DESIRED_RUDDER → ArrayCommand on the CAN bus",
        "total: sentence written → frame",
    ];
    for (n, s) in names.iter().zip(&st) {
        println!(
            "| {n} | {:.2} | {:.2} | {:.2} |",
            pct(s, 0.5),
            pct(s, 0.99),
            s.last().copied().unwrap_or(f64::NAN)
        );
    }
    println!(
        "| processing path (nav in + actuation) | {:.2} | {:.2} | {:.2} |",
        pct(&path, 0.5),
        pct(&path, 0.99),
        path.last().copied().unwrap_or(f64::NAN)
    );
    let _ = child.wait().await;
    let _ = std::fs::remove_dir_all(&dir);
}
