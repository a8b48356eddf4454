//! Our NMEA twin and our gpsd source against the real gpsd (issue 11; platforms spec §3
//! "gpsd as an integration point", §7, §8): Debian 12's gpsd 3.22 reads the twin's
//! sentences from a pty (`gpsd -N -n -b -S PORT DEVICE`, listening on loopback only) and
//!
//! * (a) its own JSON (read here as plain `serde_json` values, not through our codec)
//!   reports the position, speed and course the twin wrote, epoch by epoch;
//! * (b) our `gpsd` driver, connected to that gpsd, turns its reports into fixes equal to
//!   the simulated vehicle's position at each fix's time, with course and speed.
//!
//! The simulated vehicle moves east at 1 m/s on the wall clock; its state is a function
//! of the (centisecond) time the twin writes in the sentences, so every report can be
//! checked against the exact position for its time.
//!
//! * (c) gpsfake (from `gpsd-clients`, the spec's replay tool) replays a log the twin
//!   wrote for a fixed date through its own gpsd, in pipe mode (it is the client and prints
//!   gpsd's JSON); our gpsd codec and mapping turn that real JSON into a fix per epoch
//!   at the logged position.
//!
//! Skips with a message where gpsd (or, for (c), gpsfake) is not installed (`.ci/run`
//! installs both: gpsd from Debian, gpsfake extracted from `gpsd-clients`).

mod gps_rig;

use std::io::{BufRead, BufReader};
use std::process::{Child, Command, Stdio};
use std::sync::Arc;
use std::time::Duration;

use backseat_drivers::driver::{readings_channel, readings_for, setpoint_channel, DriverIo};
use backseat_drivers::gps::{run_twin, GpsdConfig, GpsdDriver, NmeaTwin, NmeaTwinConfig};
use backseat_drivers::pty::PtyPair;
use backseat_drivers::twin::{SimVehicle, VehicleState};
use backseat_drivers::{Driver, DriverId};
use backseat_protocols::msg::{CourseCommand, FixQuality, Reading, ThrustCommand};
use gps_rig::{TempDir, LAT0, LON0};
use tokio::io::{AsyncBufReadExt, AsyncWriteExt};

const SPEED_MPS: f64 = 1.0;
/// Metres per degree of latitude, and of longitude at LAT0, for the test vehicle (a
/// flat-earth track: what matters is that position is a function of time).
const M_PER_DEG: f64 = 111_320.0;

/// Moves east at 1 m/s from (LAT0, LON0) at `t0`.
struct EastBound {
    t0: f64,
}

impl EastBound {
    fn lon_at(&self, t: f64) -> f64 {
        LON0 + SPEED_MPS * (t - self.t0) / (M_PER_DEG * LAT0.to_radians().cos())
    }
}

impl SimVehicle for EastBound {
    fn state(&self) -> VehicleState {
        let now = std::time::SystemTime::now()
            .duration_since(std::time::UNIX_EPOCH)
            .unwrap()
            .as_secs_f64();
        // The twin writes time to 0.01 s: make the state that of the written time.
        let t = (now * 100.0).floor() / 100.0;
        VehicleState {
            time_s: t,
            lat_deg: LAT0,
            lon_deg: self.lon_at(t),
            heading_deg: 90.0,
            speed_mps: SPEED_MPS,
            cog_deg: 90.0,
            sog_mps: SPEED_MPS,
            ..VehicleState::default()
        }
    }
    fn set_thrust(&self, _: &ThrustCommand) {}
    fn set_course(&self, _: Option<CourseCommand>) {}
}

/// The Unix time of a UTC time of day today (the test runs within a few seconds, and
/// never across midnight by more than that).
fn unix_of_tod(tod: f64, near: f64) -> f64 {
    let day = (near / 86_400.0).floor() * 86_400.0;
    let mut t = day + tod;
    if t - near > 43_200.0 {
        t -= 86_400.0;
    } else if near - t > 43_200.0 {
        t += 86_400.0;
    }
    t
}

fn gpsd_binary() -> Option<std::path::PathBuf> {
    if let Some(p) = std::env::var_os("BACKSEAT_GPSD") {
        return Some(p.into());
    }
    ["/usr/sbin/gpsd", "/usr/bin/gpsd"]
        .iter()
        .map(std::path::PathBuf::from)
        .find(|p| p.exists())
}

/// gpsd on `device`, listening on 127.0.0.1:`port` only; ready once it says so.
struct Gpsd(Child);

impl Gpsd {
    fn start(
        bin: &std::path::Path,
        device: &std::path::Path,
        port: u16,
        dir: &std::path::Path,
    ) -> Gpsd {
        let mut child = Command::new(bin)
            .args(["-N", "-n", "-b", "-D", "3", "-S", &port.to_string(), "-P"])
            .arg(dir.join("gpsd.pid"))
            .arg(device)
            .stdin(Stdio::null())
            .stdout(Stdio::null())
            .stderr(Stdio::piped())
            .spawn()
            .expect("gpsd starts");
        let mut lines = BufReader::new(child.stderr.take().unwrap()).lines();
        let want = format!("listening on port {port}");
        let mut log = Vec::new();
        loop {
            match lines.next() {
                Some(Ok(l)) => {
                    let ready = l.contains(&want);
                    log.push(l);
                    if ready {
                        break;
                    }
                }
                _ => panic!("gpsd exited before listening: {log:#?}"),
            }
        }
        std::thread::spawn(move || for _ in lines {});
        Gpsd(child)
    }
}

impl Drop for Gpsd {
    fn drop(&mut self) {
        let _ = self.0.kill();
        let _ = self.0.wait();
    }
}

fn free_port() -> u16 {
    std::net::TcpListener::bind("127.0.0.1:0")
        .unwrap()
        .local_addr()
        .unwrap()
        .port()
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn gpsd_reads_our_twin_and_our_gpsd_source_reads_gpsd() {
    let Some(bin) = gpsd_binary() else {
        println!("skipping the gpsd peer: gpsd not installed");
        return;
    };
    let dir = TempDir::new("gpsd-peer");
    let link = dir.0.join("gps");
    let (master, guard) = PtyPair::open(Some(&link)).unwrap().into_parts();
    let now = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .unwrap()
        .as_secs_f64();
    let vehicle = Arc::new(EastBound { t0: now });
    let (stop, stop_rx) = tokio::sync::watch::channel(false);
    let twin = NmeaTwin::new(&NmeaTwinConfig {
        gga_hz: 5.0,
        rmc_hz: 5.0,
        vtg_hz: 5.0,
        hdt_hz: 5.0,
        ..NmeaTwinConfig::default()
    })
    .unwrap();
    let poll = Duration::from_secs_f64(twin.poll_period());
    let twin_task = tokio::spawn(run_twin(
        twin,
        vehicle.clone(),
        master,
        poll,
        stop_rx.clone(),
    ));

    let port = free_port();
    let _gpsd = Gpsd::start(&bin, &link, port, &dir.0);

    // (a) gpsd's own JSON.
    let s = tokio::net::TcpStream::connect(("127.0.0.1", port))
        .await
        .unwrap();
    let (r, mut w) = s.into_split();
    w.write_all(b"?WATCH={\"enable\":true,\"json\":true};\n")
        .await
        .unwrap();
    let mut lines = tokio::io::BufReader::new(r).lines();
    let mut tpvs = 0;
    let mut version = None;
    let end = tokio::time::Instant::now() + Duration::from_secs(20);
    while tpvs < 10 {
        let l = tokio::time::timeout_at(end, lines.next_line())
            .await
            .expect("gpsd reports in time")
            .unwrap()
            .expect("gpsd keeps the connection");
        let v: serde_json::Value = serde_json::from_str(&l).unwrap();
        match v["class"].as_str() {
            Some("VERSION") => version = v["release"].as_str().map(String::from),
            Some("TPV") if v["mode"].as_u64().unwrap_or(0) >= 2 => {
                let Some(time) = v["time"].as_str() else {
                    println!("a TPV without a time: {l}");
                    continue;
                };
                let tod: f64 = {
                    let c = time.split('T').nth(1).unwrap().trim_end_matches('Z');
                    let p: Vec<f64> = c.split(':').map(|x| x.parse().unwrap()).collect();
                    p[0] * 3600.0 + p[1] * 60.0 + p[2]
                };
                let t = unix_of_tod(tod, now);
                let (lat, lon) = (v["lat"].as_f64().unwrap(), v["lon"].as_f64().unwrap());
                assert!((lat - LAT0).abs() < 1e-7, "{l}");
                assert!(
                    (lon - vehicle.lon_at(t)).abs() < 1e-7,
                    "{l}: lon {lon} vs {} at {t}",
                    vehicle.lon_at(t)
                );
                if let Some(speed) = v["speed"].as_f64() {
                    assert!((speed - SPEED_MPS).abs() < 0.005, "{l}");
                }
                if let Some(track) = v["track"].as_f64() {
                    assert!((track - 90.0).abs() < 0.01, "{l}");
                }
                tpvs += 1;
            }
            _ => {}
        }
    }
    assert_eq!(version.as_deref(), Some("3.22"), "the Debian 12 gpsd");
    drop(lines);
    drop(w);

    // (b) our gpsd source on the same gpsd.
    let driver = GpsdDriver::new(
        GpsdConfig {
            link: format!("tcp:127.0.0.1:{port}"),
            device: None,
            accept_estimated: false,
            reopen_after: 10.0,
            health_period: 0.5,
            reconnect_min: 0.1,
            reconnect_max: 1.0,
        }
        .validate()
        .unwrap(),
    );
    let (tx, mut rx) = readings_channel(256);
    let (_sp, sp_rx) = setpoint_channel();
    let (_rq, rq_rx) = tokio::sync::mpsc::channel(1);
    let task = tokio::spawn(driver.start(DriverIo {
        name: "gpsd".into(),
        readings: readings_for(&tx, DriverId(0)),
        setpoint: sp_rx,
        requests: rq_rx,
        shutdown: stop_rx,
    }));
    let (mut fixes, mut speeds, mut healthy) = (0, 0, false);
    while fixes < 10 || speeds < 10 || !healthy {
        let t = tokio::time::timeout_at(end + Duration::from_secs(20), rx.recv())
            .await
            .expect("our driver reports in time")
            .unwrap();
        match t.reading {
            Reading::Fix(f) if f.quality != FixQuality::NoFix => {
                assert_eq!(f.quality, FixQuality::Gps);
                // gpsd's first TPV (from a GGA, before it knows the date) has no time.
                let Some(tod) = f.utc_secs_of_day else {
                    continue;
                };
                let t = unix_of_tod(tod, now);
                assert!((f.lat_deg - LAT0).abs() < 1e-7, "{f:?}");
                assert!((f.lon_deg - vehicle.lon_at(t)).abs() < 1e-7, "{f:?} at {t}");
                fixes += 1;
            }
            Reading::CourseSpeed(c) => {
                assert!((c.sog_mps - SPEED_MPS).abs() < 0.005, "{c:?}");
                // gpsd reports a TPV per sentence; the GGA one has no track.
                if let Some(cog) = c.cog_deg {
                    assert!((cog - 90.0).abs() < 0.01, "{c:?}");
                    speeds += 1;
                }
            }
            Reading::Link(h) => {
                healthy |= h.rx_ok > 0 && h.rx_errors == 0;
            }
            _ => {}
        }
    }
    stop.send(true).unwrap();
    task.await.unwrap().unwrap();
    let stats = twin_task.await.unwrap().unwrap();
    assert!(stats.sentences > 40, "{stats:?}");
    drop(guard);
}

fn gpsfake_script() -> Option<std::path::PathBuf> {
    if let Some(p) = std::env::var_os("BACKSEAT_GPSFAKE") {
        return Some(p.into());
    }
    [
        "/var/tmp/backseat-gpsd-clients/usr/bin/gpsfake",
        "/usr/bin/gpsfake",
    ]
    .iter()
    .map(std::path::PathBuf::from)
    .find(|p| p.exists())
}

#[test]
fn gpsfake_replays_a_twin_log_and_our_codec_reads_gpsds_json() {
    use backseat_drivers::gps::gpsd::GpsdMapper;
    use backseat_protocols::gpsd::{GpsdDecoder, GpsdItem};
    let (Some(gpsfake), Some(gpsd)) = (gpsfake_script(), gpsd_binary()) else {
        println!("skipping the gpsfake replay: gpsfake or gpsd not installed");
        return;
    };
    // 2026-12-17T16:54:09Z, one epoch a second for 15 s.
    let t0 = 1_797_526_449.0;
    let vehicle = EastBound { t0 };
    let mut twin = NmeaTwin::new(&NmeaTwinConfig {
        gga_hz: 1.0,
        rmc_hz: 1.0,
        vtg_hz: 1.0,
        hdt_hz: 1.0,
        ..NmeaTwinConfig::default()
    })
    .unwrap();
    let mut log = Vec::new();
    let epochs = 15;
    for i in 0..epochs {
        let t = t0 + f64::from(i);
        log.extend_from_slice(twin.step(&VehicleState {
            time_s: t,
            lat_deg: LAT0,
            lon_deg: vehicle.lon_at(t),
            heading_deg: 90.0,
            cog_deg: 90.0,
            sog_mps: SPEED_MPS,
            speed_mps: SPEED_MPS,
            ..VehicleState::default()
        }));
    }
    let dir = TempDir::new("gpsfake");
    let path = dir.0.join("twin.nmea");
    std::fs::write(&path, &log).unwrap();
    // gpsfake runs gpsd from PATH; it must run under Debian's python3 (python3-gps).
    let bin_dir = gpsd.parent().unwrap().to_path_buf();
    let path_var = format!(
        "{}:{}",
        bin_dir.display(),
        std::env::var("PATH").unwrap_or_default()
    );
    let out = Command::new("/usr/bin/python3")
        .arg(&gpsfake)
        .args([
            "-1",
            "-p",
            "-q",
            "-c",
            "0.02",
            "-P",
            &free_port().to_string(),
        ])
        .arg(&path)
        .env("PATH", path_var)
        .stdin(Stdio::null())
        .output()
        .expect("gpsfake runs");
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let mut d = GpsdDecoder::default();
    d.push(&out.stdout);
    let mut m = GpsdMapper::new(false, None);
    let mut readings = Vec::new();
    while let Some(item) = d.next_item() {
        if let GpsdItem::Report(r) = item {
            m.on_report(&r, &mut readings);
        }
    }
    let mut seen = std::collections::BTreeSet::new();
    for r in &readings {
        if let Reading::Fix(f) = r {
            let Some(tod) = f.utc_secs_of_day else {
                continue;
            };
            assert_eq!(f.quality, FixQuality::Gps, "{f:?}");
            let t = unix_of_tod(tod, t0);
            let i = (t - t0).round() as i64;
            assert!((0..i64::from(epochs)).contains(&i), "{f:?}");
            assert!((f.lat_deg - LAT0).abs() < 1e-7, "{f:?}");
            assert!((f.lon_deg - vehicle.lon_at(t)).abs() < 1e-7, "{f:?}");
            seen.insert(i);
        }
    }
    // Every epoch but possibly the last (gpsd may not report the final cycle before
    // gpsfake, run once through, closes).
    assert!(seen.len() >= epochs as usize - 1, "{seen:?}");
}
