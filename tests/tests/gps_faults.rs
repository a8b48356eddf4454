//! Fault tests of the NMEA driver over ptys (issue 11; platforms spec §3, §7), each through
//! the real platform adapter and safety core:
//!
//! * unplug and replug: socat is killed (both ptys vanish, as an unplugged USB adapter)
//!   and restarted on the same links; the driver reports the link down, reopens it with
//!   backoff and navigation resumes, without a restart;
//! * stale data: the GPS goes silent while the platform is in COMMAND with thrust
//!   commanded; `GPS_STALE` is posted, `BACKSEAT_STATE` leaves COMMAND and the thruster is
//!   sent a stop, within `nav_stale_after` + one control tick of the last fix;
//! * one byte at a time: every fix arrives;
//! * 1 MB of seeded random bytes between good sentences: no good sentence is lost, and
//!   the noise is counted.

mod gps_rig;

use std::sync::Arc;
use std::time::Duration;

use backseat::bus::{Value, Var};
use backseat_drivers::gps::{NmeaDriver, NmeaSettings};
use backseat_drivers::pty::PtyPair;
use backseat_protocols::msg::Setpoint;
use gps_rig::{gga, Rig, RigOptions, Socat, TempDir, LAT0, LON0};
use rand::{RngExt, SeedableRng};
use tokio::io::AsyncWriteExt;

fn driver(path: &std::path::Path) -> NmeaDriver {
    let mut s = NmeaSettings::new(format!("serial:{}:4800", path.display()).parse().unwrap());
    s.backoff.initial = Duration::from_millis(50);
    s.backoff.max = Duration::from_millis(200);
    NmeaDriver::new(s)
}

fn health(v: &Var, prefix: &str) -> bool {
    v.name == "GPS_HEALTH" && v.value.as_str().is_some_and(|s| s.starts_with(prefix))
}

fn nav_lat(v: &Var, lat: f64) -> bool {
    v.name == "NAV_LAT" && v.value.as_f64().is_some_and(|x| (x - lat).abs() < 1e-9)
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn unplug_and_replug_the_socat_pair() {
    use std::io::Write;
    let dir = TempDir::new("gps-unplug");
    let (a, b) = (dir.0.join("gps"), dir.0.join("peer"));
    let Some(socat) = Socat::start(&a, &b) else {
        return;
    };
    let rig = Rig::start(
        Arc::new(driver(&a)),
        RigOptions::default(),
        &["NAV_LAT", "GPS_HEALTH"],
    )
    .await;
    rig.wait_for(Duration::from_secs(10), |v| health(v, "state=up"))
        .await
        .expect("up");
    let mut peer = std::fs::OpenOptions::new().write(true).open(&b).unwrap();
    let lat1 = LAT0 + 0.001;
    peer.write_all(gga(lat1, LON0).as_bytes()).unwrap();
    rig.wait_for(Duration::from_secs(5), |v| nav_lat(v, lat1))
        .await
        .expect("the first fix");

    // Unplug.
    drop(peer);
    socat.kill();
    assert!(!a.exists());
    let down = rig
        .wait_for(Duration::from_secs(5), |v| health(v, "state=down"))
        .await
        .expect("the link is reported down");
    println!("{}", down.value);
    // Replug on the same path: the driver reopens it by itself.
    let socat = Socat::start(&a, &b).unwrap();
    let up = rig
        .wait_for(Duration::from_secs(10), |v| health(v, "state=up"))
        .await
        .expect("the link is back");
    let up = up.value.as_str().unwrap().to_string();
    assert!(up.contains("reconnects=1"), "{up}");
    let mut peer = std::fs::OpenOptions::new().write(true).open(&b).unwrap();
    let lat2 = LAT0 + 0.002;
    peer.write_all(gga(lat2, LON0).as_bytes()).unwrap();
    rig.wait_for(Duration::from_secs(5), |v| nav_lat(v, lat2))
        .await
        .expect("navigation resumes after the replug");
    rig.stop().await;
    socat.kill();
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn stale_gps_data_all_stops_within_nav_stale_after_and_a_tick() {
    let dir = TempDir::new("gps-stale");
    let path = dir.0.join("gps");
    let (mut master, _guard) = PtyPair::open(Some(&path)).unwrap().into_parts();
    let nav_stale_after = Duration::from_millis(500);
    let control_rate_hz = 10.0;
    let rig = Rig::start(
        Arc::new(driver(&path)),
        RigOptions {
            nav_stale_after,
            control_rate_hz,
            thruster: true,
        },
        &[
            "NAV_LAT",
            "BACKSEAT_STATE",
            "BACKSEAT_SETPOINT",
            "GPS_STALE",
        ],
    )
    .await;
    rig.poke("DESIRED_THRUST", Value::Double(40.0));
    rig.poke("DESIRED_RUDDER", Value::Double(0.0));
    // A GPS at 10 Hz until the platform commands thrust.
    let mut i = 0u32;
    let mut commanding = false;
    let mut thrusting = false;
    while !(commanding && thrusting) {
        i += 1;
        assert!(i < 200, "never reached COMMAND with thrust");
        master
            .write_all(gga(LAT0 + f64::from(i) * 1e-6, LON0).as_bytes())
            .await
            .unwrap();
        let end = tokio::time::Instant::now() + Duration::from_millis(100);
        while let Some(v) = rig
            .next(end.saturating_duration_since(tokio::time::Instant::now()))
            .await
        {
            let s = v.value.as_str().unwrap_or("");
            match v.name.as_str() {
                "BACKSEAT_STATE" => commanding = s == "COMMAND",
                "BACKSEAT_SETPOINT" => {
                    thrusting = s.starts_with("thrust=") && !s.starts_with("thrust=0.000")
                }
                _ => {}
            }
        }
    }
    assert!(rig
        .thrust
        .lock()
        .unwrap()
        .iter()
        .any(|(_, s)| matches!(s, Setpoint::Thrust(t) if t.thrusters.iter().any(|x| *x > 0.1))));
    // Silence. The last fix's time is what the adapter stamped on its NAV_LAT.
    let last_lat = LAT0 + f64::from(i) * 1e-6;
    master
        .write_all(gga(last_lat, LON0).as_bytes())
        .await
        .unwrap();
    let fix = rig
        .wait_for(Duration::from_secs(2), |v| nav_lat(v, last_lat))
        .await
        .expect("the last fix");
    let fix_seen = tokio::time::Instant::now();
    let (mut left, mut stopped, mut stale) = (None, None, None);
    while left.is_none() || stopped.is_none() || stale.is_none() {
        let v = rig
            .next(Duration::from_secs(5))
            .await
            .expect("the safety core reacts");
        let s = v.value.as_str().unwrap_or("");
        match v.name.as_str() {
            "BACKSEAT_STATE" if s != "COMMAND" && left.is_none() => left = Some(v.clone()),
            "BACKSEAT_SETPOINT" if s == "stop" => stopped = Some(v.clone()),
            "GPS_STALE" if s == "true" => stale = Some(v.clone()),
            "NAV_LAT" => panic!("a NAV_LAT after the GPS went silent: {v:?}"),
            _ => {}
        }
    }
    let (left, stopped, stale) = (left.unwrap(), stopped.unwrap(), stale.unwrap());
    let after = |v: &Var| v.time.secs_since(fix.time);
    let tick = 1.0 / control_rate_hz;
    let limit = nav_stale_after.as_secs_f64() + tick;
    println!(
        "last fix → {} after {:.3} s, setpoint stop after {:.3} s, GPS_STALE after {:.3} s \
         (nav_stale_after {:.3} s + tick {tick:.3} s)",
        left.value,
        after(&left),
        after(&stopped),
        after(&stale),
        nav_stale_after.as_secs_f64()
    );
    assert!(
        left.value.as_str().unwrap().starts_with("FS_ERROR"),
        "{left:?}"
    );
    // Not before the data is stale; within nav_stale_after and one tick (plus 50 ms for
    // a busy test machine's timer and scheduling jitter).
    for v in [&left, &stopped, &stale] {
        assert!(after(v) > nav_stale_after.as_secs_f64(), "{v:?}");
        assert!(after(v) <= limit + 0.05, "{v:?} after {:.3} s", after(v));
    }
    // The thruster was sent the stop (its task records it as soon as it runs).
    let mut waited = 0;
    let stop_at = loop {
        let log = rig.thrust.lock().unwrap().clone();
        if let Some((t, Setpoint::Stop)) = log.last() {
            break *t;
        }
        waited += 1;
        assert!(waited < 100, "no stop reached the thruster: {log:?}");
        tokio::task::yield_now().await;
        tokio::time::sleep(Duration::from_millis(10)).await;
    };
    let to_stop = stop_at.saturating_duration_since(fix_seen).as_secs_f64();
    println!("the thruster got the stop {to_stop:.3} s after the test saw the last fix");
    assert!(to_stop <= limit + 0.05, "{to_stop}");
    rig.stop().await;
}

/// Write `sentences` and collect the NAV_LATs they produce (until all are seen or the
/// timeout).
async fn expect_fixes(rig: &Rig, want: &[f64], timeout: Duration) -> Vec<f64> {
    let mut got = Vec::new();
    let end = tokio::time::Instant::now() + timeout;
    while got.len() < want.len() {
        let Some(v) = rig
            .next(end.saturating_duration_since(tokio::time::Instant::now()))
            .await
        else {
            break;
        };
        if v.name == "NAV_LAT" {
            got.push(v.value.as_f64().unwrap());
        }
    }
    got
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn one_byte_at_a_time() {
    let dir = TempDir::new("gps-bytes");
    let path = dir.0.join("gps");
    let (mut master, _guard) = PtyPair::open(Some(&path)).unwrap().into_parts();
    let rig = Rig::start(
        Arc::new(driver(&path)),
        RigOptions::default(),
        &["NAV_LAT", "GPS_HEALTH"],
    )
    .await;
    rig.wait_for(Duration::from_secs(10), |v| health(v, "state=up"))
        .await
        .unwrap();
    let lats: Vec<f64> = (0..30).map(|i| LAT0 + f64::from(i) * 1e-5).collect();
    let text: String = lats.iter().map(|l| gga(*l, LON0)).collect();
    let writer = tokio::spawn(async move {
        for b in text.bytes() {
            master.write_all(&[b]).await.unwrap();
            master.flush().await.unwrap();
            // Let the driver read before the next byte arrives.
            tokio::task::yield_now().await;
        }
        master
    });
    let got = expect_fixes(&rig, &lats, Duration::from_secs(30)).await;
    let _master = writer.await.unwrap();
    assert_eq!(got.len(), lats.len());
    for (g, w) in got.iter().zip(&lats) {
        assert!((g - w).abs() < 1e-9, "{g} vs {w}");
    }
    rig.stop().await;
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_megabyte_of_noise_between_good_sentences_loses_none() {
    let dir = TempDir::new("gps-noise");
    let path = dir.0.join("gps");
    let (mut master, _guard) = PtyPair::open(Some(&path)).unwrap().into_parts();
    let rig = Rig::start(
        Arc::new(driver(&path)),
        RigOptions::default(),
        &["NAV_LAT", "GPS_HEALTH"],
    )
    .await;
    rig.wait_for(Duration::from_secs(10), |v| health(v, "state=up"))
        .await
        .unwrap();
    let n: u32 = 200;
    let lats: Vec<f64> = (0..n).map(|i| LAT0 + f64::from(i) * 1e-5).collect();
    let mut rng = rand::rngs::Xoshiro256PlusPlus::seed_from_u64(11);
    let mut stream = Vec::new();
    let noise_per_gap = (1 << 20) / n as usize;
    for l in &lats {
        stream.extend_from_slice(gga(*l, LON0).as_bytes());
        let start = stream.len();
        stream.resize(start + noise_per_gap, 0);
        rng.fill(&mut stream[start..]);
    }
    let total_noise = noise_per_gap * n as usize;
    assert!(total_noise >= 1_000_000);
    let writer = tokio::spawn(async move {
        for chunk in stream.chunks(4096) {
            master.write_all(chunk).await.unwrap();
        }
        master
    });
    let got = expect_fixes(&rig, &lats, Duration::from_secs(60)).await;
    let _master = writer.await.unwrap();
    assert_eq!(got.len(), lats.len(), "every good sentence survives");
    for (g, w) in got.iter().zip(&lats) {
        assert!((g - w).abs() < 1e-9, "{g} vs {w}");
    }
    // The garbage was counted, not fatal: the link never went down.
    let counted = |v: &Var| {
        health(v, "state=up,")
            && v.value
                .as_str()
                .and_then(|s| s.strip_prefix("state=up,rx="))
                .and_then(|s| s.split(',').next())
                .and_then(|s| s.parse::<u32>().ok())
                .is_some_and(|rx| rx >= n)
    };
    let h = rig
        .wait_for(Duration::from_secs(5), counted)
        .await
        .expect("a health report with every sentence counted");
    let h = h.value.as_str().unwrap().to_string();
    println!("{h}");
    assert!(h.contains("reconnects=0"), "{h}");
    let noise: u64 = h
        .split("noise_bytes=")
        .nth(1)
        .and_then(|s| s.split(|c: char| !c.is_ascii_digit()).next())
        .and_then(|s| s.parse().ok())
        .unwrap();
    assert!(noise > 500_000, "{h}");
    rig.stop().await;
}
