//! MAVLink benchmarks for the ArduPilot Rover platform (issue 13; platforms spec §4, §1d),
//! both in one run, printed as tables:
//!
//! 1. **Decode throughput.** A stream of MAVLink 2 frames with the telemetry mix a Rover
//!    sends the back seat (HEARTBEAT, GLOBAL_POSITION_INT, ATTITUDE, VFR_HUD,
//!    GPS_RAW_INT, SYS_STATUS, BATTERY_STATUS, EKF_STATUS_REPORT, with changing values)
//!    is decoded by ours (`protocols::mavlink::decode_datagram`: the `mavlink` crate's
//!    reader with CRC checks, then the dialect's parser to typed messages) and, on the
//!    same bytes written to a temp file, by pymavlink 2.4.50 (`parse_buffer` of its
//!    ardupilotmega v2.0 dialect, through `tests/peers/mavlink_peer.py bench`). Best of 3
//!    each; messages per second. pymavlink is skipped with a message when the peer venv
//!    is absent (`BACKSEAT_PEERS_PYTHON` / `BACKSEAT_PEERS_VENV`, as the tests find it).
//! 2. **Bus-to-wire latency of a target.** The daemon's bus and platform adapter with
//!    one `mavlink` driver (udpout, 10 Hz targets), a Rover twin (GUIDED, armed) behind
//!    a UDP tap on 127.0.0.1. Once the safety core is in COMMAND (and 200 ms more),
//!    `DESIRED_HEADING` is published on the bus every 120 ms with a new value (more than
//!    the driver's 100 ms minimum gap between change-driven targets, so no change waits
//!    out the gap); the latency is the tap's receive time of the first
//!    SET_POSITION_TARGET_LOCAL_NED carrying that heading minus the time just before
//!    the publish. Median, p90, p99, max.
//!
//! Run: `cargo run --release -p backseat-e2e --example mavlink-bench [-- --frames N]
//! [--samples N]`.

use std::path::PathBuf;
use std::process::Command;
use std::sync::Arc;
use std::time::{Duration, Instant};

use backseat::bus::{Bus, BusConfig, ClientOptions};
use backseat::clock::Clock;
use backseat::config::PlatformKind;
use backseat::geodesy::Geodesy;
use backseat::platform::adapter::{self, AdapterConfig, AdapterIo, DriverInfo};
use backseat::platform::mixer::MixerConfig;
use backseat::platform::safety::SafetyConfig;
use backseat_drivers::driver::{readings_channel, readings_for, setpoint_channel, DriverId};
use backseat_drivers::mavlink::{
    KinematicBoat, MavlinkConfig, MavlinkDriver, RoverTwin, TwinConfig,
};
use backseat_drivers::{Accepts, Driver, DriverIo};
use backseat_protocols::mavlink::{
    decode_datagram, encode, mode, raw_bytes, read_velocity_target, MavHeader, MavMessage,
    MavlinkVersion,
};
use mavlink::dialects::ardupilotmega as apm;
use tokio::net::UdpSocket;
use tokio::sync::{mpsc, watch};

fn arg<T: std::str::FromStr>(name: &str) -> Option<T> {
    std::env::args()
        .skip_while(|a| a != name)
        .nth(1)
        .and_then(|v| v.parse().ok())
}

fn pct(sorted: &[f64], p: f64) -> f64 {
    if sorted.is_empty() {
        return f64::NAN;
    }
    let i = ((sorted.len() as f64 - 1.0) * p).round() as usize;
    sorted[i.min(sorted.len() - 1)]
}

/// Message `i` of the telemetry mix (values change with `i`, as a moving boat's do).
fn telemetry(i: u32) -> MavMessage {
    let t = i as f64 * 0.01;
    let boot = i.wrapping_mul(10);
    let lat = ((43.8253 + t * 1e-5) * 1e7).round() as i32;
    let lon = ((-70.3304 + t * 1.3e-5) * 1e7).round() as i32;
    let hdg = (t * 3.0).rem_euclid(360.0);
    match i % 8 {
        0 => MavMessage::HEARTBEAT(apm::HEARTBEAT_DATA {
            custom_mode: mode::GUIDED,
            mavtype: apm::MavType::MAV_TYPE_SURFACE_BOAT,
            autopilot: apm::MavAutopilot::MAV_AUTOPILOT_ARDUPILOTMEGA,
            base_mode: apm::MavModeFlag::from_bits_retain(0x81),
            system_status: apm::MavState::MAV_STATE_ACTIVE,
            mavlink_version: 3,
        }),
        1 => MavMessage::GLOBAL_POSITION_INT(apm::GLOBAL_POSITION_INT_DATA {
            time_boot_ms: boot,
            lat,
            lon,
            alt: 1200,
            relative_alt: 35,
            vx: 120 + (i % 17) as i16,
            vy: -80 + (i % 13) as i16,
            vz: 1,
            hdg: (hdg * 100.0) as u16,
        }),
        2 => MavMessage::ATTITUDE(apm::ATTITUDE_DATA {
            time_boot_ms: boot,
            roll: 0.01 * (t.sin() as f32),
            pitch: -0.02 * (t.cos() as f32),
            yaw: (hdg - 180.0).to_radians() as f32,
            rollspeed: 0.001,
            pitchspeed: -0.002,
            yawspeed: 0.05,
        }),
        3 => MavMessage::VFR_HUD(apm::VFR_HUD_DATA {
            airspeed: 1.5 + (t.sin() as f32) * 0.1,
            groundspeed: 1.45,
            alt: 12.0,
            climb: 0.01,
            heading: hdg as i16,
            throttle: 35,
        }),
        4 => MavMessage::GPS_RAW_INT(apm::GPS_RAW_INT_DATA {
            time_usec: u64::from(boot) * 1000,
            lat,
            lon,
            alt: 12_000,
            eph: 80,
            epv: 120,
            vel: 145,
            cog: (hdg * 100.0) as u16,
            fix_type: apm::GpsFixType::GPS_FIX_TYPE_3D_FIX,
            satellites_visible: 12,
        }),
        5 => {
            let sensors = apm::MavSysStatusSensor::from_bits_retain(0x0020_fc2f);
            MavMessage::SYS_STATUS(apm::SYS_STATUS_DATA {
                onboard_control_sensors_present: sensors,
                onboard_control_sensors_enabled: sensors,
                onboard_control_sensors_health: sensors,
                load: 200 + (i % 50) as u16,
                voltage_battery: 15_900 - (i % 100) as u16,
                current_battery: 420,
                drop_rate_comm: 0,
                errors_comm: 0,
                errors_count1: 0,
                errors_count2: 0,
                errors_count3: 0,
                errors_count4: 0,
                battery_remaining: 80,
            })
        }
        6 => {
            let mut voltages = [u16::MAX; 10];
            voltages[0] = 15_900 - (i % 100) as u16;
            MavMessage::BATTERY_STATUS(apm::BATTERY_STATUS_DATA {
                current_consumed: 1200,
                energy_consumed: -1,
                temperature: 2500,
                voltages,
                current_battery: 420,
                id: 0,
                battery_function: apm::MavBatteryFunction::MAV_BATTERY_FUNCTION_ALL,
                mavtype: apm::MavBatteryType::MAV_BATTERY_TYPE_LIPO,
                battery_remaining: 80,
            })
        }
        _ => MavMessage::EKF_STATUS_REPORT(apm::EKF_STATUS_REPORT_DATA {
            velocity_variance: 0.05,
            pos_horiz_variance: 0.04,
            pos_vert_variance: 0.1,
            compass_variance: 0.02,
            terrain_alt_variance: 0.0,
            flags: apm::EkfStatusFlags::from_bits_retain(0x037f),
        }),
    }
}

/// The peers' Python, found as the tests find it.
fn peer_python() -> Option<PathBuf> {
    let p = match std::env::var_os("BACKSEAT_PEERS_PYTHON") {
        Some(p) => PathBuf::from(p),
        None => std::env::var_os("BACKSEAT_PEERS_VENV")
            .map(PathBuf::from)
            .unwrap_or_else(|| PathBuf::from("/var/tmp/backseat-peers-venv"))
            .join("bin/python"),
    };
    p.exists().then_some(p)
}

fn decode_bench(frames: u32) {
    let mut buf = Vec::new();
    for i in 0..frames {
        let header = MavHeader {
            system_id: 1,
            component_id: 1,
            sequence: (i % 256) as u8,
        };
        let raw = encode(MavlinkVersion::V2, header, &telemetry(i)).expect("v2 encodes");
        buf.extend_from_slice(raw_bytes(&raw));
    }
    let mut best = f64::INFINITY;
    let mut n = 0;
    for _ in 0..3 {
        let t0 = Instant::now();
        let d = decode_datagram(std::hint::black_box(&buf));
        best = best.min(t0.elapsed().as_secs_f64());
        n = d.frames.len();
        assert!(d.rejected.is_empty(), "{:?}", d.rejected.first());
    }
    assert_eq!(n, frames as usize, "every frame decodes");
    println!(
        "decode: {frames} MAVLink 2 frames, {} bytes ({:.1} bytes/frame), best of 3",
        buf.len(),
        buf.len() as f64 / f64::from(frames)
    );
    println!("| decoder | messages | best s | messages/s |");
    println!("|---|---|---|---|");
    println!(
        "| ours (mavlink 0.21 crate + protocols::mavlink) | {n} | {best:.4} | {:.0} |",
        n as f64 / best
    );
    let Some(py) = peer_python() else {
        println!("| pymavlink | skipped: no peer venv (run tests/peers/setup.sh) | | |");
        return;
    };
    let path = std::env::temp_dir().join(format!("backseat-mavbench-{}.bin", std::process::id()));
    std::fs::write(&path, &buf).expect("temp file");
    let script = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("peers/mavlink_peer.py");
    let out = Command::new(py)
        .arg(script)
        .arg("bench")
        .arg(&path)
        .output()
        .expect("pymavlink bench runs");
    let _ = std::fs::remove_file(&path);
    let text = String::from_utf8_lossy(&out.stdout);
    let f: Vec<f64> = text
        .split_whitespace()
        .filter_map(|x| x.parse().ok())
        .collect();
    if !out.status.success() || f.len() != 2 {
        println!(
            "| pymavlink | failed: {} | | |",
            String::from_utf8_lossy(&out.stderr).trim()
        );
        return;
    }
    println!(
        "| pymavlink 2.4.50 (parse_buffer) | {} | {:.4} | {:.0} |",
        f[0],
        f[1],
        f[0] / f[1]
    );
    println!(
        "ours / pymavlink: {:.1}x",
        (n as f64 / best) / (f[0] / f[1])
    );
}

/// A UDP tap between the driver and the twin: forwards both ways, and reports every
/// velocity target from the driver with the time it arrived.
async fn tap(
    front: UdpSocket,
    back: UdpSocket,
    twin: std::net::SocketAddr,
    targets: mpsc::UnboundedSender<(f64, Instant)>,
) {
    let mut driver = None;
    let mut a = [0u8; 2048];
    let mut b = [0u8; 2048];
    loop {
        tokio::select! {
            r = front.recv_from(&mut a) => {
                let Ok((n, from)) = r else { return };
                let at = Instant::now();
                driver = Some(from);
                for f in decode_datagram(&a[..n]).frames {
                    if let MavMessage::SET_POSITION_TARGET_LOCAL_NED(t) = &f.msg {
                        if let Some((h, _)) = read_velocity_target(t) {
                            let _ = targets.send((h, at));
                        }
                    }
                }
                let _ = back.send_to(&a[..n], twin).await;
            }
            r = back.recv_from(&mut b) => {
                let Ok((n, _)) = r else { return };
                if let Some(d) = driver {
                    let _ = front.send_to(&b[..n], d).await;
                }
            }
        }
    }
}

async fn latency_bench(samples: usize) {
    let origin = (43.8253, -70.3304);
    let boat = Arc::new(KinematicBoat::new(origin));
    let (twin, handle) = RoverTwin::bind(
        TwinConfig {
            start_mode: mode::GUIDED,
            start_armed: true,
            ..TwinConfig::default()
        },
        boat,
    )
    .await
    .expect("twin");
    let (stop, stop_rx) = watch::channel(false);
    tokio::spawn(twin.run(stop_rx.clone()));
    let front = UdpSocket::bind("127.0.0.1:0").await.expect("tap");
    let back = UdpSocket::bind("127.0.0.1:0").await.expect("tap");
    let tap_addr = front.local_addr().expect("tap addr");
    let (ttx, mut targets) = mpsc::unbounded_channel();
    tokio::spawn(tap(front, back, handle.addr(), ttx));

    let mut cfg = MavlinkConfig::for_connection(format!("udpout:{tap_addr}"));
    cfg.rate_hz = 10.0;
    let driver = MavlinkDriver::new(&cfg).expect("config");
    let (rtx, readings) = readings_channel(1024);
    let (sp_tx, sp_rx) = setpoint_channel();
    let (rq_tx, rq_rx) = mpsc::channel(16);
    tokio::spawn(driver.start(DriverIo {
        name: "autopilot".into(),
        readings: readings_for(&rtx, DriverId(0)),
        setpoint: sp_rx,
        requests: rq_rx,
        shutdown: stop_rx.clone(),
    }));
    drop(rtx);

    let bus = Bus::new(Clock::wall(), BusConfig::default());
    let adapter_cfg = AdapterConfig {
        kind: PlatformKind::Drivers,
        nav_stale_after: Duration::from_secs(5),
        command_stale_after: Duration::from_secs(5),
        status_period: Duration::from_secs(1),
        control_rate_hz: 10.0,
        safety: SafetyConfig::default(),
        mixer: MixerConfig::default(),
        geodesy: Some(Geodesy::new(origin.0, origin.1).expect("datum")),
        takeover_on_deploy: false,
        release_on_stop: false,
        drivers: vec![DriverInfo {
            name: "autopilot".into(),
            accepts: Accepts::Course,
            navigation: true,
        }],
    };
    let adapter_task = tokio::spawn(adapter::run(
        bus.clone(),
        adapter_cfg,
        AdapterIo {
            readings,
            setpoints: vec![Arc::new(sp_tx)],
            requests: vec![rq_tx],
            shutdown: stop_rx,
        },
        None,
    ));
    let helm = bus
        .connect("bench_helm", ClientOptions::default())
        .expect("bus client");
    helm.publish_string("IVPHELM_STATE", "DRIVE").expect("post");
    helm.publish_double("DESIRED_SPEED", 1.0).expect("post");
    helm.publish_double("DESIRED_HEADING", 0.0).expect("post");
    // Wait for COMMAND (the twin's heartbeat and first fix), polling the bus.
    let t0 = Instant::now();
    loop {
        let state = bus
            .get("BACKSEAT_STATE")
            .and_then(|v| v.value.as_str().map(str::to_string));
        if state.as_deref() == Some("COMMAND") {
            break;
        }
        assert!(
            t0.elapsed() < Duration::from_secs(20),
            "no COMMAND in 20 s: {state:?}"
        );
        tokio::time::sleep(Duration::from_millis(20)).await;
    }
    // The Stop → course change at COMMAND was a change: let its 100 ms gap pass, or the
    // first sample would measure the gap instead of the path.
    tokio::time::sleep(Duration::from_millis(200)).await;
    let mut lat_us = Vec::with_capacity(samples);
    let mut lost = 0;
    let mut slow = Vec::new();
    for i in 0..samples {
        // A heading unlike the previous one (and exactly representable enough that
        // the target's vx, vy give it back within 0.01°).
        let h = ((i as f64 + 1.0) * 7.3).rem_euclid(360.0);
        helm.publish_double("DESIRED_SPEED", 1.0).expect("post");
        while targets.try_recv().is_ok() {}
        let sent = Instant::now();
        helm.publish_double("DESIRED_HEADING", h).expect("post");
        let deadline = tokio::time::Instant::now() + Duration::from_millis(500);
        let mut got = None;
        while let Ok(Some((th, at))) = tokio::time::timeout_at(deadline, targets.recv()).await {
            let d = (th - h + 540.0).rem_euclid(360.0) - 180.0;
            if d.abs() < 0.01 && at >= sent {
                got = Some(at.duration_since(sent));
                break;
            }
        }
        match got {
            Some(d) => {
                if d > Duration::from_millis(1) {
                    slow.push(format!("#{i} {:.1}", d.as_secs_f64() * 1e3));
                }
                lat_us.push(d.as_secs_f64() * 1e6)
            }
            None => lost += 1,
        }
        tokio::time::sleep(Duration::from_millis(120)).await;
    }
    let _ = stop.send(true);
    let _ = adapter_task.await;
    lat_us.sort_by(f64::total_cmp);
    println!();
    println!(
        "bus-to-wire latency of a target: {} course changes on the bus ({} without a target in 500 ms)",
        lat_us.len(),
        lost
    );
    println!("| samples | median µs | p90 µs | p99 µs | max µs |");
    println!("|---|---|---|---|---|");
    println!(
        "| {} | {:.0} | {:.0} | {:.0} | {:.0} |",
        lat_us.len(),
        pct(&lat_us, 0.5),
        pct(&lat_us, 0.9),
        pct(&lat_us, 0.99),
        lat_us.last().copied().unwrap_or(f64::NAN)
    );
    println!(
        "over 1 ms: {} of {} (sample ms: {})",
        slow.len(),
        lat_us.len(),
        slow.join(", ")
    );
}

fn main() {
    let frames = arg("--frames").unwrap_or(200_000u32);
    let samples = arg("--samples").unwrap_or(400usize);
    decode_bench(frames);
    let rt = tokio::runtime::Builder::new_multi_thread()
        .worker_threads(2)
        .enable_all()
        .build()
        .expect("runtime");
    rt.block_on(latency_bench(samples));
}
