//! The soak (issue 17): `backseat run` for a long stretch of mission time with a fault
//! injected every minute, cycling through the faults the daemon must absorb without a
//! restart (an app panics, a driver panics, garbage on the MOOS port, the operator's
//! manual override and release). It asserts that every fault is recovered (back in
//! COMMAND), that resident memory grows by less than 10 % from the first minute to the
//! end, that the bus counted no lost message (`BUS_STATUS` dropped=0), and that every
//! line of every `.alog` parses.
//!
//! CI runs the short form (`BACKSEAT_SOAK_MINUTES`, default 4 minutes of mission time at
//! MOOS warp 20); the full form is
//! `BACKSEAT_SOAK_MINUTES=30 cargo test -p backseat --test soak -- --nocapture`.
//! The vehicle is the sim platform, so this soak exercises the daemon (apps, adapter,
//! safety core, supervision, MOOS server, logger) rather than a device transport.
//!
//! The second soak ([`soak_on_every_twin`]) runs the daemon on the twins of every driver
//! kind over their real transports ([`twin_host`]), in real time (devices keep wall-clock
//! rates), with a device fault every period cycling through the device rows of
//! FAULTS.md. CI runs 2 minutes with a fault every 20 s
//! (`BACKSEAT_DEVICE_SOAK_MINUTES`, `BACKSEAT_DEVICE_SOAK_PERIOD_S`); the full form is
//! `BACKSEAT_DEVICE_SOAK_MINUTES=30 BACKSEAT_DEVICE_SOAK_PERIOD_S=60 cargo test -p backseat
//! --test soak soak_on_every_twin -- --nocapture`.

mod common;
mod rig;
mod twin_host;

use std::time::{Duration, Instant};

use rig::{assert_every_log_line_parses, bus_dropped, rss_kib, Rig, RigSpec};
use twin_host::{GpsMode, TwinHost};

/// A loiter that never completes, so the helm drives for the whole soak.
const SOAK_BHV: &str = "initialize DEPLOY = false
initialize RETURN = false

Behavior = BHV_Loiter
{
  name      = soak_loiter
  pwt       = 100
  condition = DEPLOY = true
  speed     = 1.5
  clockwise = false
  polygon   = radial:: x=0,y=-60,radius=40,pts=8
}
";

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn soak_with_a_fault_every_minute() {
    let minutes: u32 = std::env::var("BACKSEAT_SOAK_MINUTES")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(4);
    let warp = 20u32;
    let minute = Duration::from_secs_f64(60.0 / f64::from(warp));
    let mut spec = RigSpec::sim("soak", warp);
    spec.config.push_str("[mission]\nbhv = [\"soak.bhv\"]\n");
    let dir = rig::scratch("soak-bhv");
    std::fs::write(dir.join("soak.bhv"), SOAK_BHV).unwrap();
    // The rig writes the config into its own scratch directory; name the file absolutely.
    spec.config = spec.config.replace(
        "\"soak.bhv\"",
        &format!("\"{}\"", dir.join("soak.bhv").display()),
    );
    let mut rig = Rig::start(spec).await;
    let status_watch = rig::Watch::start(&rig.moos, &["BUS_STATUS"]).await;
    rig.deploy().await;
    let pid = rig.child.as_ref().unwrap().id();

    let faults = [
        "app panic (pNodeReporter)",
        "driver panic (sim)",
        "garbage on the MOOS port",
        "manual override and release",
        "app panic (pMarinePIDV22)",
    ];
    let mut rss_first = None;
    let mut recoveries = Vec::new();
    for m in 0..minutes {
        tokio::time::sleep(minute).await;
        if m == 0 {
            rss_first = rss_kib(pid);
        }
        let which = faults[m as usize % faults.len()];
        let t = Instant::now();
        match which {
            "app panic (pNodeReporter)" => {
                rig.poke("BACKSEAT_TEST_FAULT=panic:pNodeReporter").await
            }
            "app panic (pMarinePIDV22)" => {
                rig.poke("BACKSEAT_TEST_FAULT=panic:pMarinePIDV22").await
            }
            "driver panic (sim)" => rig.poke("BACKSEAT_TEST_FAULT=panic:driver:sim").await,
            "garbage on the MOOS port" => {
                use tokio::io::AsyncWriteExt;
                for i in 0..20u32 {
                    if let Ok(mut s) = tokio::net::TcpStream::connect(&rig.moos).await {
                        let junk: Vec<u8> = (0..2048u32)
                            .map(|k| (k.wrapping_mul(2_246_822_519).wrapping_add(i) >> 11) as u8)
                            .collect();
                        let _ = s.write_all(&junk).await;
                    }
                }
            }
            _ => {
                rig.poke("MOOS_MANUAL_OVERRIDE=true").await;
                tokio::time::sleep(minute / 6).await;
                rig.poke("MOOS_MANUAL_OVERRIDE=false").await;
            }
        }
        // Recovered: COMMAND again (or never left) and nav flowing, within 50 s of mission
        // time after the fault.
        // Let the fault take effect (a third of a minute of mission time: past the stale
        // thresholds and the first restart backoff) before judging the recovery.
        tokio::time::sleep(minute / 3).await;
        let back = loop {
            let state = rig.watch.last("BACKSEAT_STATE");
            let nav = rig
                .watch
                .values_since(Instant::now() - Duration::from_millis(500), "NAV_X");
            if state.as_deref() == Some("COMMAND") && !nav.is_empty() {
                // Recovery time: when COMMAND came back, or zero if it was never left.
                break Some(rig.watch.command_recovery(t).unwrap_or_else(|| t.elapsed()));
            }
            if t.elapsed() > minute * 5 / 6 {
                break None;
            }
            tokio::time::sleep(Duration::from_millis(20)).await;
        };
        let back = back.unwrap_or_else(|| {
            panic!(
                "minute {m}: {which} not recovered: state {:?}",
                rig.watch.last("BACKSEAT_STATE")
            )
        });
        recoveries.push((which, back));
    }
    let rss_end = rss_kib(pid);
    let status = status_watch.last("BUS_STATUS").unwrap_or_default();
    rig.signal("TERM");
    let exit = rig.wait_exit(Duration::from_secs(5)).expect("exits");
    assert!(exit.success(), "{exit:?}");

    // Memory.
    let (a, b) = (rss_first.unwrap(), rss_end.unwrap());
    let growth = (b as f64 - a as f64) / a as f64;
    eprintln!(
        "SOAK | {minutes} min of mission time at warp {warp} | RSS {a} KiB after the first minute, {b} KiB at the end ({:+.1} %)",
        growth * 100.0
    );
    for (f, d) in &recoveries {
        eprintln!("SOAK | {f} | recovered in {:.0} ms", d.as_secs_f64() * 1e3);
    }
    assert!(growth < 0.10, "memory grew {:.1} %", growth * 100.0);
    // Nothing lost on the bus.
    assert_eq!(bus_dropped(&status), Some(0), "BUS_STATUS {status}");
    let lines = assert_every_log_line_parses(&rig);
    eprintln!("SOAK | {lines} log lines, all parseable; BUS_STATUS {status}");
    // The invariant of the fault matrix holds over the whole soak.
    for recs in rig.records() {
        let w = rig::thrust_outside_command(&recs);
        assert!(
            w <= 0.1 + 1e-6,
            "thrust non-zero outside COMMAND for {w:.3} s"
        );
    }
}

/// The device faults the twin soak cycles through.
const DEVICE_FAULTS: &[&str] = &[
    "GPS unplugged",
    "CAN ESC silent",
    "MAVLink heartbeat loss",
    "GPS garbage burst",
    "SLCAN adapter unplugged",
    "pilot switches to HOLD",
    "stale nav",
    "CAN bus down",
    "Heron revokes control",
    "Bluefin ignores commands",
    "BlueBoat RC takes over",
];

/// Inject (`on`) or clear one of [`DEVICE_FAULTS`].
fn device_fault(twins: &mut TwinHost, which: &str, on: bool) {
    use backseat_protocols::mavlink::mode;
    match which {
        "GPS unplugged" if on => twins.unplug_gps(),
        "GPS unplugged" => twins.plug_gps(),
        "CAN ESC silent" => twins.esc.silence(0, on),
        "MAVLink heartbeat loss" => twins.rover.silence(on),
        "GPS garbage burst" => twins.gps_mode(if on {
            GpsMode::Garbage
        } else {
            GpsMode::Normal
        }),
        "SLCAN adapter unplugged" if on => twins.unplug_slcan(),
        "SLCAN adapter unplugged" => twins.plug_slcan(),
        "pilot switches to HOLD" => twins.pilot_mode(if on { mode::HOLD } else { mode::GUIDED }),
        "stale nav" => twins.gps_mode(if on { GpsMode::Silent } else { GpsMode::Normal }),
        "CAN bus down" => twins.can.set_down(on),
        "Heron revokes control" => twins.heron.set_control(!on),
        "Bluefin ignores commands" => twins.bluefin.set_acting(!on),
        "BlueBoat RC takes over" => twins.blueboat.set_control(!on),
        other => panic!("unknown device fault {other}"),
    }
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn soak_on_every_twin() {
    let env = |k: &str, d: u32| -> u32 {
        std::env::var(k)
            .ok()
            .and_then(|v| v.parse().ok())
            .unwrap_or(d)
    };
    let minutes = env("BACKSEAT_DEVICE_SOAK_MINUTES", 2);
    let period = Duration::from_secs(u64::from(env("BACKSEAT_DEVICE_SOAK_PERIOD_S", 20).max(15)));
    let mut twins = TwinHost::start(&rig::scratch("twin-soak-devices")).await;
    let mut rig = Rig::start(RigSpec {
        name: "twin-soak".into(),
        config: twins.config(),
        faults: String::new(),
        log_tmpfs_kib: None,
    })
    .await;
    let status_watch = rig::Watch::start(&rig.moos, &["BUS_STATUS"]).await;
    let deployed = rig.deploy().await;
    let pid = rig.child.as_ref().unwrap().id();
    let end = deployed + Duration::from_secs(u64::from(minutes) * 60);
    // Memory is compared from the end of the first period (every buffer warmed up).
    tokio::time::sleep(period).await;
    let rss_first = rss_kib(pid);
    let mut recoveries = Vec::new();
    let mut n = 0usize;
    while Instant::now() + period <= end + Duration::from_secs(1) {
        let which = DEVICE_FAULTS[n % DEVICE_FAULTS.len()];
        n += 1;
        let started = Instant::now();
        device_fault(&mut twins, which, true);
        // Held past every detection threshold (nav 2 s, the ESC's and the Bluefin's).
        tokio::time::sleep(Duration::from_secs(if which.starts_with("GPS garbage") {
            1
        } else {
            5
        }))
        .await;
        let cleared = Instant::now();
        device_fault(&mut twins, which, false);
        let left = rig.watch.command_recovery(started) != Some(Duration::ZERO);
        let back = rig
            .watch
            .until_is(
                cleared,
                period - Duration::from_secs(6),
                "BACKSEAT_STATE",
                "COMMAND",
            )
            .await;
        let rec = if left {
            back.map(|at| at - cleared)
        } else {
            Some(Duration::ZERO)
        };
        let rec = rec.unwrap_or_else(|| {
            panic!(
                "{which}: not back in COMMAND: {:?}",
                rig.watch.values_since(started, "BACKSEAT_STATE")
            )
        });
        recoveries.push((which, left, rec));
        let next = started + period;
        tokio::time::sleep(next.saturating_duration_since(Instant::now())).await;
    }
    let rss_end = rss_kib(pid);
    let status = status_watch.last("BUS_STATUS").unwrap_or_default();
    let restarts = rig::restarts_since(&rig, deployed);
    rig.signal("TERM");
    let exit = rig.wait_exit(Duration::from_secs(10)).expect("exits");
    assert!(exit.success(), "{exit:?}");
    twins.stop();
    let (a, b) = (rss_first.unwrap(), rss_end.unwrap());
    let growth = (b as f64 - a as f64) / a as f64;
    eprintln!(
        "TWIN-SOAK | {minutes} min real time, a device fault every {} s | RSS {a} KiB after the first period, {b} KiB at the end ({:+.1} %)",
        period.as_secs(),
        growth * 100.0
    );
    for (f, left, d) in &recoveries {
        eprintln!(
            "TWIN-SOAK | {f} | {} | back in COMMAND {:.0} ms after the fault cleared",
            if *left {
                "left COMMAND"
            } else {
                "stayed in COMMAND"
            },
            d.as_secs_f64() * 1e3
        );
    }
    assert!(!recoveries.is_empty(), "no fault injected");
    assert!(restarts.is_empty(), "restarted: {restarts:?}");
    assert!(growth < 0.10, "memory grew {:.1} %", growth * 100.0);
    assert_eq!(bus_dropped(&status), Some(0), "BUS_STATUS {status}");
    let lines = assert_every_log_line_parses(&rig);
    eprintln!("TWIN-SOAK | {lines} log lines, all parseable; BUS_STATUS {status}");
    rig::assert_no_thrust_outside_command(&rig);
}
