//! Benchmark (issue 12, BENCHMARKS.md "CAN drivers"): latency from a `DESIRED_THRUST`
//! write on the daemon's bus to the RawCommand frame carrying it on the CAN link, through
//! the real path: bus → platform adapter (safety core in COMMAND, mixer) → setpoint →
//! `dronecan` driver → link → an observer socket on the same bus.
//!
//! ```text
//! cargo run --release -p backseat-e2e --example can_latency [-- --link bus|socketcan:vcan0] [--n 2000]
//! ```
//!
//! Each sample writes a new thrust value and waits for the first frame whose RawCommand
//! carries it (the driver also refreshes at 50 Hz, with the old value), timing with the
//! monotonic clock on both ends in this one process. On SocketCAN (inside
//! `../shared/tools/vcan-vm`) the observer is a second raw socket on the interface, so the
//! time includes the kernel's delivery. Prints a table: median, p90, p99 and max.

use std::sync::Arc;
use std::time::{Duration, Instant};

use backseat::bus::{Bus, BusConfig, ClientOptions, Value, Var};
use backseat::clock::Clock;
use backseat::config::PlatformKind;
use backseat::platform::adapter::{self, AdapterConfig, AdapterIo, DriverInfo};
use backseat::platform::mixer::MixerConfig;
use backseat::platform::safety::SafetyConfig;
use backseat_drivers::can::bus::CanBus;
use backseat_drivers::can::dronecan_esc::{DroneCanConfig, DroneCanEsc};
use backseat_drivers::can::socketcan_link::SocketCanLink;
use backseat_drivers::can::{AnyCanLink, CanLink, CanLinkConfig};
use backseat_drivers::driver::{readings_channel, readings_for, setpoint_channel};
use backseat_drivers::{Accepts, Driver, DriverId, DriverIo};
use backseat_protocols::dronecan::types::RawCommand;
use backseat_protocols::dronecan::DataType;
use backseat_protocols::msg::{FixQuality, NavFix, Reading};
use tokio::sync::{mpsc, watch};

fn pct(sorted: &[f64], p: f64) -> f64 {
    let i = ((sorted.len() as f64 - 1.0) * p).round() as usize;
    sorted[i.min(sorted.len() - 1)]
}

#[tokio::main]
async fn main() {
    let mut link = "bus".to_string();
    let mut n = 2000usize;
    let mut args = std::env::args().skip(1);
    while let Some(a) = args.next() {
        match a.as_str() {
            "--link" => link = args.next().expect("--link VALUE"),
            "--n" => n = args.next().and_then(|v| v.parse().ok()).expect("--n N"),
            other => panic!("unknown argument {other}"),
        }
    }
    let (driver_link, mut observer) = if link == "bus" {
        let bus = CanBus::named("latency-bench");
        (
            CanLinkConfig::Bus("latency-bench".into()),
            AnyCanLink::Bus(bus.node()),
        )
    } else {
        let cfg: CanLinkConfig = link.parse().expect("a CAN link");
        let CanLinkConfig::SocketCan(iface) = &cfg else {
            panic!("--link bus or socketcan:IFACE");
        };
        let obs = SocketCanLink::open(iface).expect("observer socket");
        (cfg.clone(), AnyCanLink::SocketCan(obs))
    };

    let bus = Bus::new(
        Clock::wall(),
        BusConfig {
            community: "bench".into(),
        },
    );
    let (stop_tx, stop) = watch::channel(false);
    let (rtx, rrx) = readings_channel(4096);
    let (sp0, sp0_rx) = setpoint_channel();
    let (sp1, _sp1_rx) = setpoint_channel();
    let (rq0, rq0_rx) = mpsc::channel(4);
    let (rq1, _rq1_rx) = mpsc::channel(4);
    let mut cfg = DroneCanConfig::new(driver_link);
    cfg.esc_indices = vec![0];
    cfg.stop_on_silent = false;
    let driver = DroneCanEsc::new(cfg);
    let task = tokio::spawn(driver.start(DriverIo {
        name: "escs".into(),
        readings: readings_for(&rtx, DriverId(0)),
        setpoint: sp0_rx,
        requests: rq0_rx,
        shutdown: stop.clone(),
    }));
    // A navigation source, so that the safety core may command.
    let nav = readings_for(&rtx, DriverId(1));
    let mut nav_stop = stop.clone();
    tokio::spawn(async move {
        let mut t = tokio::time::interval(Duration::from_millis(100));
        loop {
            tokio::select! {
                _ = t.tick() => {
                    let fix = NavFix { lat_deg: 43.8, lon_deg: -70.3, quality: FixQuality::Gps, ..NavFix::default() };
                    if nav.send(Reading::Fix(fix)).await.is_err() { break; }
                }
                _ = nav_stop.changed() => break,
            }
        }
    });
    let acfg = AdapterConfig {
        kind: PlatformKind::Drivers,
        nav_stale_after: Duration::from_secs(2),
        command_stale_after: Duration::from_secs(60),
        status_period: Duration::from_secs(5),
        control_rate_hz: 10.0,
        safety: SafetyConfig {
            require_helm: false,
            ..SafetyConfig::default()
        },
        mixer: MixerConfig::default(),
        geodesy: None,
        takeover_on_deploy: false,
        release_on_stop: false,
        drivers: vec![
            DriverInfo {
                name: "escs".into(),
                accepts: Accepts::Thrust,
                navigation: true,
            },
            DriverInfo {
                name: "nav".into(),
                accepts: Accepts::Nothing,
                navigation: true,
            },
        ],
    };
    let adapter_task = tokio::spawn(adapter::run(
        bus.clone(),
        acfg,
        AdapterIo {
            readings: rrx,
            setpoints: vec![Arc::new(sp0), Arc::new(sp1)],
            requests: vec![rq0, rq1],
            shutdown: stop.clone(),
        },
        None,
    ));
    let writer = bus
        .connect("bench_writer", ClientOptions::default())
        .expect("bus client");
    let state = bus
        .connect("bench_state", ClientOptions::default())
        .expect("bus client");
    state.subscribe("BACKSEAT_STATE", Duration::ZERO);
    // Wait for COMMAND.
    let mut mail = Vec::new();
    tokio::time::timeout(Duration::from_secs(10), async {
        loop {
            state.recv_many(&mut mail, 16).await;
            if mail.iter().any(|v| v.value.as_str() == Some("COMMAND")) {
                return;
            }
            mail.clear();
        }
    })
    .await
    .expect("the safety core reaches COMMAND");

    let mut lat = Vec::with_capacity(n);
    let mut last_raw = i16::MIN;
    for i in 0..n {
        let v = 0.1 + 0.8 * ((i * 37 % 101) as f64 / 101.0);
        let raw = (v * 8191.0).round() as i16;
        if raw == last_raw {
            continue;
        }
        last_raw = raw;
        let t0 = Instant::now();
        writer
            .publish(Var::new(
                "DESIRED_THRUST",
                Value::Double(v * 100.0),
                "",
                bus.now(),
            ))
            .expect("publish");
        loop {
            let f = tokio::time::timeout(Duration::from_secs(2), observer.receive())
                .await
                .expect("a frame within 2 s")
                .expect("the observer link");
            let d = f.data();
            if d.len() == 3 && f.id().as_raw() & 0x00FF_FF80 == u32::from(RawCommand::TYPE_ID) << 8
            {
                if let Ok(c) = RawCommand::decode(&d[..2]) {
                    if c.cmd.first() == Some(&raw) {
                        lat.push(t0.elapsed().as_secs_f64() * 1e6);
                        break;
                    }
                }
            }
        }
        // Land at a random phase of the 50 Hz refresh.
        tokio::time::sleep(Duration::from_micros(1000 + (i as u64 * 7919) % 9000)).await;
    }
    stop_tx.send(true).unwrap();
    let _ = task.await;
    let _ = adapter_task.await;
    lat.sort_by(f64::total_cmp);
    println!("| link | samples | median µs | p90 µs | p99 µs | max µs |");
    println!("|---|---|---|---|---|---|");
    println!(
        "| {link} | {} | {:.0} | {:.0} | {:.0} | {:.0} |",
        lat.len(),
        pct(&lat, 0.5),
        pct(&lat, 0.9),
        pct(&lat, 0.99),
        lat.last().copied().unwrap_or(0.0)
    );
}
