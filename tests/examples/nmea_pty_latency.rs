//! Benchmark (issue 11, BENCHMARKS.md "NMEA driver: pty-to-bus latency"): of the NMEA
//! driver, the time from writing a sentence on a pty master to the NAV_LAT write on the
//! bus, measured on the bus side in-process with wall timestamps: the write time is the
//! bus clock read just before `write_all` on the master, the arrival time is the time the
//! platform adapter stamped on its NAV_LAT post (the same wall clock). The path is the
//! whole real one: pty → tokio-serial → the `nmea` driver (decode, fuse) → readings
//! channel → adapter (geodesy, NAV_* batch) → bus.
//!
//! Two cases, one sentence (or epoch) in flight at a time:
//! * `GGA alone`: a single GGA every 5 ms;
//! * `10 Hz epoch`: GGA, RMC, VTG and HDT written together every 100 ms (a real
//!   receiver's burst), timed from the start of the burst.
//!
//! `cargo run --release -p backseat-e2e --example nmea_pty_latency [-- SAMPLES]`

#[path = "../tests/gps_rig/mod.rs"]
mod gps_rig;

use std::sync::Arc;
use std::time::Duration;

use backseat_drivers::gps::{NmeaDriver, NmeaSettings};
use backseat_drivers::pty::PtyPair;
use gps_rig::{gga, line, Rig, RigOptions, TempDir, LAT0, LON0};
use tokio::io::AsyncWriteExt;

fn percentile(sorted: &[f64], p: f64) -> f64 {
    let i = ((sorted.len() as f64 - 1.0) * p).round() as usize;
    sorted[i.min(sorted.len() - 1)]
}

async fn measure(
    rig: &Rig,
    master: &mut backseat_drivers::pty::PtyMaster,
    samples: usize,
    epoch: bool,
    first: u32,
) -> Vec<f64> {
    let mut out = Vec::with_capacity(samples);
    for k in 0..samples as u32 {
        let i = first + k;
        let lat = LAT0 + f64::from(i) * 1e-7;
        let mut bytes = gga(lat, LON0);
        if epoch {
            bytes.push_str(&line(
                "GPRMC,123519.00,A,4349.518000,N,07019.824000,W,2.916,90.00,171226,,,A",
            ));
            bytes.push_str(&line("GPVTG,90.00,T,,M,2.916,N,5.400,K,A"));
            bytes.push_str(&line("HEHDT,90.00,T"));
        }
        let t0 = rig.bus.now();
        master.write_all(bytes.as_bytes()).await.unwrap();
        let v = rig
            .wait_for(Duration::from_secs(5), |v| {
                v.name == "NAV_LAT" && v.value.as_f64().is_some_and(|x| (x - lat).abs() < 1e-10)
            })
            .await
            .expect("the fix reaches the bus");
        out.push(v.time.secs_since(t0) * 1e6);
        tokio::time::sleep(Duration::from_millis(if epoch { 100 } else { 5 })).await;
    }
    out
}

#[tokio::main(flavor = "multi_thread", worker_threads = 2)]
async fn main() {
    let samples: usize = std::env::args()
        .nth(1)
        .and_then(|s| s.parse().ok())
        .unwrap_or(2000);
    let dir = TempDir::new("nmea-latency");
    let path = dir.0.join("gps");
    let (mut master, _guard) = PtyPair::open(Some(&path)).unwrap().into_parts();
    let driver = NmeaDriver::new(NmeaSettings::new(
        format!("serial:{}:4800", path.display()).parse().unwrap(),
    ));
    let rig = Rig::start(
        Arc::new(driver),
        RigOptions::default(),
        &["NAV_LAT", "GPS_HEALTH"],
    )
    .await;
    rig.wait_for(Duration::from_secs(10), |v| {
        v.name == "GPS_HEALTH" && v.value.as_str().is_some_and(|s| s.starts_with("state=up"))
    })
    .await
    .expect("the driver opened the pty");
    // Warm up.
    let _ = measure(&rig, &mut master, 50, false, 0).await;
    let alone = measure(&rig, &mut master, samples, false, 100).await;
    let epochs = measure(&rig, &mut master, samples / 4, true, 100 + samples as u32).await;
    println!("pty-to-bus latency (write on the pty master → NAV_LAT on the bus), µs");
    println!("| case | samples | median | p90 | p99 | max |\n|---|---|---|---|---|---|");
    for (name, mut v) in [
        ("GGA alone", alone),
        ("10 Hz epoch (GGA RMC VTG HDT)", epochs),
    ] {
        v.sort_by(f64::total_cmp);
        println!(
            "| {name} | {} | {:.0} | {:.0} | {:.0} | {:.0} |",
            v.len(),
            percentile(&v, 0.5),
            percentile(&v, 0.9),
            percentile(&v, 0.99),
            v[v.len() - 1]
        );
    }
    rig.stop().await;
}
