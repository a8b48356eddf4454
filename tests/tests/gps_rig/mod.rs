//! The rig the GPS end-to-end tests share (issue 11; platforms spec §3, §7): a bus on the
//! wall clock, the real platform adapter and safety core, the drivers under the real
//! supervisor, an optional recording thruster (a driver that takes thrust and reports a
//! front seat accepting commands, so the safety core can reach COMMAND), and socat pty
//! pairs. Loopback and ptys only.

#![allow(dead_code)]

use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::sync::{Arc, Mutex};
use std::time::Duration;

use backseat::bus::{Bus, BusConfig, Client, ClientOptions, Var};
use backseat::clock::Clock;
use backseat::config::PlatformKind;
use backseat::geodesy::Geodesy;
use backseat::platform::adapter::{self, AdapterConfig, AdapterIo, DriverInfo};
use backseat::platform::mixer::MixerConfig;
use backseat::platform::safety::SafetyConfig;
use backseat::service::supervisor::{self, SuperviseArgs};
use backseat_drivers::driver::{readings_channel, setpoint_channel, DriverIo, DriverTask};
use backseat_drivers::{Accepts, Driver, DriverId};
use backseat_protocols::msg::{
    FrontSeatState, FrontSeatStatus, LinkHealth, LinkState, Reading, Setpoint,
};
use tokio::sync::watch;
use tokio::time::Instant;

/// The mission datum the rig projects NAV_X/NAV_Y with (s1_alpha's).
pub const LAT0: f64 = 43.825300;
/// Its longitude.
pub const LON0: f64 = -70.330400;

/// A setpoint the recording thruster received, with when.
pub type Recorded = Arc<Mutex<Vec<(Instant, Setpoint)>>>;

/// A thruster driver that records every setpoint and says its front seat accepts
/// commands.
#[derive(Debug, Clone, Default)]
pub struct RecordingThruster {
    /// What it received.
    pub log: Recorded,
}

impl Driver for RecordingThruster {
    fn kind(&self) -> &'static str {
        "recorder"
    }
    fn describe(&self) -> String {
        "records setpoints".into()
    }
    fn accepts(&self) -> Accepts {
        Accepts::Thrust
    }
    fn start(&self, mut io: DriverIo) -> DriverTask {
        let log = self.log.clone();
        Box::pin(async move {
            io.readings
                .send(Reading::Link(LinkHealth::new(LinkState::Up)))
                .await?;
            io.readings
                .send(Reading::FrontSeat(FrontSeatStatus {
                    state: FrontSeatState::AcceptingCommands,
                    ignoring_commands: false,
                    detail: String::new(),
                }))
                .await?;
            loop {
                tokio::select! {
                    _ = backseat_drivers::driver::shutdown_signalled(&mut io.shutdown) => return Ok(()),
                    r = io.setpoint.changed() => {
                        r?;
                        let sp = io.setpoint.current(Duration::from_secs(5));
                        log.lock().unwrap().push((Instant::now(), sp));
                    }
                }
            }
        })
    }
}

/// Rig settings.
#[derive(Debug, Clone)]
pub struct RigOptions {
    /// The adapter's `nav_stale_after`.
    pub nav_stale_after: Duration,
    /// Setpoint refresh rate (one tick = 1 / this).
    pub control_rate_hz: f64,
    /// Add the recording thruster (driver 1, after the GPS).
    pub thruster: bool,
}

impl Default for RigOptions {
    fn default() -> Self {
        RigOptions {
            nav_stale_after: Duration::from_secs(2),
            control_rate_hz: 10.0,
            thruster: false,
        }
    }
}

/// A running rig.
pub struct Rig {
    /// The bus.
    pub bus: Bus,
    /// A client subscribed to what the test watches.
    pub client: Client,
    /// The thruster's record (empty without one).
    pub thrust: Recorded,
    stop: watch::Sender<bool>,
    tasks: Vec<tokio::task::JoinHandle<()>>,
}

impl Rig {
    /// Start the adapter with `gps` (named `gps`: GPS_HEALTH, GPS_STALE) and, if asked,
    /// the recording thruster; `watch` are the variables the test reads.
    pub async fn start(gps: Arc<dyn Driver>, opts: RigOptions, watch: &[&str]) -> Rig {
        let bus = Bus::new(Clock::wall(), BusConfig::default());
        let client = bus.connect("gps_test", ClientOptions::default()).unwrap();
        for v in watch {
            client.subscribe(v, Duration::ZERO);
        }
        let recorder = RecordingThruster::default();
        let thrust = recorder.log.clone();
        let mut drivers: Vec<(String, Arc<dyn Driver>)> = vec![("gps".into(), gps)];
        if opts.thruster {
            drivers.push(("thruster".into(), Arc::new(recorder)));
        }
        let (stop, stop_rx) = watch::channel(false);
        let (readings_tx, readings_rx) = readings_channel(1024);
        let mut setpoints = Vec::new();
        let mut requests = Vec::new();
        let mut tasks = Vec::new();
        for (i, (name, d)) in drivers.iter().enumerate() {
            let (sp, _) = setpoint_channel();
            let sp = Arc::new(sp);
            let (rq_tx, rq_rx) = tokio::sync::mpsc::channel(8);
            let (_h, task) = supervisor::spawn(SuperviseArgs {
                id: DriverId(i as u16),
                name: name.clone(),
                driver: d.clone(),
                readings: readings_tx.clone(),
                setpoint: sp.clone(),
                requests: rq_rx,
                shutdown: stop_rx.clone(),
                bus: bus.clone(),
            });
            tasks.push(task);
            setpoints.push(sp);
            requests.push(rq_tx);
        }
        drop(readings_tx);
        let cfg = AdapterConfig {
            kind: PlatformKind::Drivers,
            nav_stale_after: opts.nav_stale_after,
            command_stale_after: Duration::from_secs(60),
            status_period: Duration::from_secs(1),
            control_rate_hz: opts.control_rate_hz,
            safety: SafetyConfig {
                require_helm: false,
                ..SafetyConfig::default()
            },
            mixer: MixerConfig::default(),
            geodesy: Geodesy::new(LAT0, LON0).ok(),
            takeover_on_deploy: false,
            release_on_stop: false,
            drivers: drivers
                .iter()
                .map(|(n, d)| DriverInfo {
                    name: n.clone(),
                    accepts: d.accepts(),
                    navigation: true,
                })
                .collect(),
        };
        let b = bus.clone();
        tasks.push(tokio::spawn(async move {
            let _ = adapter::run(
                b,
                cfg,
                AdapterIo {
                    readings: readings_rx,
                    setpoints,
                    requests,
                    shutdown: stop_rx,
                },
                None,
            )
            .await;
        }));
        Rig {
            bus,
            client,
            thrust,
            stop,
            tasks,
        }
    }

    /// The next watched variable, or `None` after `timeout`.
    pub async fn next(&self, timeout: Duration) -> Option<Arc<Var>> {
        tokio::time::timeout(timeout, self.client.recv())
            .await
            .ok()
            .flatten()
    }

    /// Wait (up to `timeout`) for a watched variable that `pred` accepts.
    pub async fn wait_for(
        &self,
        timeout: Duration,
        mut pred: impl FnMut(&Var) -> bool,
    ) -> Option<Arc<Var>> {
        let end = Instant::now() + timeout;
        loop {
            let left = end.saturating_duration_since(Instant::now());
            let v = self.next(left).await?;
            if pred(&v) {
                return Some(v);
            }
        }
    }

    /// Publish a variable as another app would.
    pub fn poke(&self, name: &str, value: backseat::bus::Value) {
        self.bus
            .publish(Var::new(name, value, "gps_test", self.bus.now()))
            .unwrap();
    }

    /// Stop everything.
    pub async fn stop(self) {
        let _ = self.stop.send(true);
        for t in self.tasks {
            let _ = tokio::time::timeout(Duration::from_secs(5), t).await;
        }
    }
}

/// A private directory under the system temp dir, removed on drop.
pub struct TempDir(pub PathBuf);

impl TempDir {
    /// A fresh directory named after `what` and the process.
    pub fn new(what: &str) -> TempDir {
        static N: std::sync::atomic::AtomicU32 = std::sync::atomic::AtomicU32::new(0);
        let p = std::env::temp_dir().join(format!(
            "backseat-{what}-{}-{}",
            std::process::id(),
            N.fetch_add(1, std::sync::atomic::Ordering::Relaxed)
        ));
        let _ = std::fs::remove_dir_all(&p);
        std::fs::create_dir_all(&p).unwrap();
        TempDir(p)
    }
}

impl Drop for TempDir {
    fn drop(&mut self) {
        let _ = std::fs::remove_dir_all(&self.0);
    }
}

/// A socat pty pair (`socat -d -d pty,raw,echo=0,link=A pty,raw,echo=0,link=B`), ready
/// when socat has reported both ptys.
pub struct Socat {
    child: Child,
    /// One end.
    pub a: PathBuf,
    /// The other end.
    pub b: PathBuf,
}

impl Socat {
    /// Start socat with links `a` and `b`; `None` (after a skip message) when socat is
    /// not installed.
    pub fn start(a: &Path, b: &Path) -> Option<Socat> {
        use std::io::{BufRead, BufReader};
        let mut child = match Command::new("socat")
            .arg("-d")
            .arg("-d")
            .arg(format!("pty,raw,echo=0,link={}", a.display()))
            .arg(format!("pty,raw,echo=0,link={}", b.display()))
            .stdin(Stdio::null())
            .stdout(Stdio::null())
            .stderr(Stdio::piped())
            .spawn()
        {
            Ok(c) => c,
            Err(e) => {
                println!("skipping: socat not available ({e})");
                return None;
            }
        };
        let stderr = child.stderr.take().unwrap();
        let mut lines = BufReader::new(stderr).lines();
        let mut ptys = 0;
        // socat logs "PTY is /dev/pts/N" for each end, then "starting data transfer loop".
        for l in lines.by_ref() {
            let l = l.unwrap_or_default();
            if l.contains("PTY is") {
                ptys += 1;
            }
            if l.contains("starting data transfer loop") {
                break;
            }
        }
        assert_eq!(ptys, 2, "socat did not open two ptys");
        // Keep draining socat's log so it never blocks on a full pipe.
        std::thread::spawn(move || for _ in lines {});
        assert!(a.exists() && b.exists());
        Some(Socat {
            child,
            a: a.to_path_buf(),
            b: b.to_path_buf(),
        })
    }

    /// Kill socat (both ptys vanish: the device is unplugged).
    pub fn kill(mut self) {
        let _ = self.child.kill();
        let _ = self.child.wait();
    }
}

impl Drop for Socat {
    fn drop(&mut self) {
        let _ = self.child.kill();
        let _ = self.child.wait();
    }
}

/// `$body*hh\r\n`.
pub fn line(body: &str) -> String {
    format!(
        "${body}*{:02X}\r\n",
        backseat_protocols::nmea0183::checksum(body.as_bytes())
    )
}

/// A GGA at `lat`, `lon` (degrees), quality 1, written by our encoder.
pub fn gga(lat: f64, lon: f64) -> String {
    use backseat_protocols::nmea0183::{Gga, GgaQuality, Talker};
    let mut out = Vec::new();
    Gga {
        lat_deg: Some(lat),
        lon_deg: Some(lon),
        quality: Some(GgaQuality::Gps),
        satellites: Some(9),
        hdop: Some(0.8),
        ..Gga::new(Talker::GP)
    }
    .encode(&mut out);
    String::from_utf8(out).unwrap()
}
