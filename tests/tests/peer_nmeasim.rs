//! The NMEA driver against an independent GNSS receiver (issue 11; platforms spec §3,
//! §7, §8): PyPI `nmeasim` 1.1.1.0 (`tests/peers/nmeasim_peer.py`) writes its receiver
//! model's sentences (GGA, GLL, GSA with unpadded PRNs, GSV, RMC, VTG, ZDA, HDT) through
//! a socat pty pair; our `nmea` driver reads the other end through the platform adapter,
//! and NAV_LAT/NAV_LONG on the bus match the position nmeasim says it wrote, epoch by
//! epoch, within its rounding (6 decimals of minutes); NAV_SPEED and NAV_HEADING (from
//! HDT) match too, and no line is rejected. Skips with a message where the peer venv or
//! socat is absent.

mod gps_rig;

use std::io::{BufRead, BufReader, Write};
use std::process::{Command, Stdio};
use std::sync::Arc;
use std::time::Duration;

use backseat_drivers::gps::{NmeaDriver, NmeaSettings};
use backseat_e2e::{peer_python, peers_dir};
use gps_rig::{Rig, RigOptions, Socat, TempDir};

const EPOCHS: usize = 20;

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn nmeasim_drives_our_driver_through_a_socat_pty_pair() {
    let Some(py) = peer_python("nmeasim peer") else {
        return;
    };
    let dir = TempDir::new("nmeasim");
    let Some(socat) = Socat::start(&dir.0.join("gps"), &dir.0.join("peer")) else {
        return;
    };
    let link = format!("serial:{}:4800", socat.a.display());
    let driver = NmeaDriver::new(NmeaSettings::new(link.parse().unwrap()));
    let rig = Rig::start(
        Arc::new(driver),
        RigOptions::default(),
        &[
            "NAV_LAT",
            "NAV_LONG",
            "NAV_SPEED",
            "NAV_HEADING",
            "NAV_HEADING_SOURCE",
            "GPS_HEALTH",
            "GPS_SATS",
        ],
    )
    .await;
    rig.wait_for(Duration::from_secs(10), |v| {
        v.name == "GPS_HEALTH" && v.value.as_str().is_some_and(|s| s.starts_with("state=up"))
    })
    .await
    .expect("the driver opened the pty");

    let mut peer = Command::new(&py)
        .arg(peers_dir().join("nmeasim_peer.py"))
        .arg(&socat.b)
        .arg(EPOCHS.to_string())
        .args(["43.8253", "-70.3304", "18.0", "135.0"])
        .stdin(Stdio::piped())
        .stdout(Stdio::piped())
        .spawn()
        .expect("python runs");
    let stdout = peer.stdout.take().unwrap();
    let (tx, mut rx) = tokio::sync::mpsc::unbounded_channel();
    std::thread::spawn(move || {
        for l in BufReader::new(stdout).lines() {
            if tx.send(l.unwrap_or_default()).is_err() {
                break;
            }
        }
    });
    writeln!(peer.stdin.as_mut().unwrap(), "go").unwrap();

    let mut truth: Vec<[f64; 4]> = Vec::new();
    let (mut lats, mut lons, mut speeds, mut headings) = (vec![], vec![], vec![], vec![]);
    let mut sources = Vec::new();
    let mut sats = Vec::new();
    let mut done = false;
    let end = tokio::time::Instant::now() + Duration::from_secs(60);
    while !(done && lats.len() >= EPOCHS) {
        assert!(
            tokio::time::Instant::now() < end,
            "timed out: {} fixes",
            lats.len()
        );
        tokio::select! {
            l = rx.recv() => {
                let l = l.expect("the peer's output");
                if l == "done" {
                    done = true;
                } else {
                    let f: Vec<f64> = l.split('\t').skip(1).map(|x| x.parse().unwrap()).collect();
                    truth.push([f[0], f[1], f[2], f[3]]);
                }
            }
            v = rig.next(Duration::from_secs(5)) => {
                let Some(v) = v else { continue };
                let x = v.value.as_f64();
                match v.name.as_str() {
                    "NAV_LAT" => lats.push(x.unwrap()),
                    "NAV_LONG" => lons.push(x.unwrap()),
                    "NAV_SPEED" => speeds.push(x.unwrap()),
                    "NAV_HEADING" => headings.push(x.unwrap()),
                    "NAV_HEADING_SOURCE" => sources.push(v.value.as_str().unwrap().to_string()),
                    "GPS_SATS" => sats.push(x.unwrap()),
                    _ => {}
                }
            }
        }
    }
    assert!(peer.wait().unwrap().success());
    assert_eq!(truth.len(), EPOCHS);
    assert_eq!(
        lats.len(),
        EPOCHS,
        "one fix per epoch (GGA; RMC and GLL do not repeat it)"
    );
    assert_eq!(lons.len(), EPOCHS);
    // 6 decimals of minutes: within 1e-6 / 60 degrees (and a margin for float output).
    for (i, t) in truth.iter().enumerate() {
        assert!(
            (lats[i] - t[0]).abs() < 2e-8,
            "epoch {i}: lat {} vs {}",
            lats[i],
            t[0]
        );
        assert!(
            (lons[i] - t[1]).abs() < 2e-8,
            "epoch {i}: lon {} vs {}",
            lons[i],
            t[1]
        );
    }
    // One speed per epoch (RMC's; VTG's repeats it) and one heading (HDT's).
    assert_eq!(speeds.len(), EPOCHS);
    for (i, t) in truth.iter().enumerate() {
        assert!(
            (speeds[i] - t[2]).abs() < 1e-3,
            "epoch {i}: speed {} vs {}",
            speeds[i],
            t[2]
        );
    }
    // NAV_HEADING and NAV_HEADING_SOURCE are posted in pairs. Before the first HDT the
    // first epoch's RMC course stood in (source cog); from then on HDT speaks.
    assert_eq!(headings.len(), sources.len());
    let hdt: Vec<f64> = headings
        .iter()
        .zip(&sources)
        .filter(|(_, s)| *s == "hdt")
        .map(|(h, _)| *h)
        .collect();
    assert!(
        sources.iter().all(|s| s == "hdt" || s == "cog") && sources.len() <= EPOCHS + 1,
        "{sources:?}"
    );
    assert_eq!(hdt.len(), EPOCHS, "{sources:?}");
    for (i, t) in truth.iter().enumerate() {
        assert!(
            (hdt[i] - t[3]).abs() < 0.006,
            "epoch {i}: heading {} vs {}",
            hdt[i],
            t[3]
        );
    }
    assert!(sats.iter().all(|s| *s == 12.0), "{sats:?}");
    // Every nmeasim sentence was accepted (GSV and GLL pass through as known-unknown).
    let h = rig
        .wait_for(Duration::from_secs(5), |v| v.name == "GPS_HEALTH")
        .await
        .unwrap();
    let h = h.value.as_str().unwrap().to_string();
    assert!(h.contains(",errors=0,"), "{h}");
    rig.stop().await;
    socat.kill();
}
