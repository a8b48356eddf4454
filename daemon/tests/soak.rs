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
//! The vehicle is the sim platform, so the soak exercises the daemon (apps, adapter,
//! safety core, supervision, MOOS server, logger) rather than a device transport.

mod rig;

use std::time::{Duration, Instant};

use rig::{Rig, RigSpec};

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

/// Resident set size of `pid` in KiB.
fn rss_kib(pid: u32) -> Option<u64> {
    let s = std::fs::read_to_string(format!("/proc/{pid}/status")).ok()?;
    s.lines()
        .find_map(|l| l.strip_prefix("VmRSS:"))
        .and_then(|v| v.split_whitespace().next())
        .and_then(|v| v.parse().ok())
}

/// `dropped=N` of a `BUS_STATUS` value.
fn bus_dropped(status: &str) -> Option<u64> {
    status
        .split(',')
        .find_map(|kv| kv.strip_prefix("dropped="))
        .and_then(|v| v.parse().ok())
}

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
    // Every log line parses (a header line or a record).
    let mut lines = 0usize;
    for p in rig::alogs(&rig.logs) {
        let text = std::fs::read_to_string(&p).unwrap();
        for l in text.lines() {
            lines += 1;
            assert!(
                l.starts_with('%') || backseat::alog::parse_record(l).is_some(),
                "{}: unparseable line {l:?}",
                p.display()
            );
        }
    }
    assert!(lines > 1000, "{lines} log lines");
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
