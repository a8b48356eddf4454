//! The end-to-end fault rig (issue 17): `backseat run` as a real process with a vehicle
//! config of the test's choosing, watched the way an operator and systemd watch it.
//!
//! * A notify socket of the test's own stands in for systemd: every datagram is kept
//!   with its arrival time ([`Notes`]), so a test can count `WATCHDOG=1` kicks in a window
//!   or wait for `STOPPING=1`.
//! * A MOOS client subscribed to the variables a fault shows in ([`Watch`]) keeps every
//!   mail with its arrival time, so a test can wait for a state and measure how long a
//!   recovery took.
//! * The daemon's `.alog` files are read back after the run ([`Rig::records`]) for the
//!   invariant every fault row checks: thrust is never non-zero outside COMMAND for longer
//!   than one control period ([`thrust_outside_command`]).
//!
//! Each fault row of FAULTS.md is a test in `faults.rs` that starts a rig, injects its
//! fault (a test hook poked over MOOS, a signal, a flood, a full disk) and asserts the
//! outcome. Shared with nothing else; the rig lives beside the tests that use it.

#![allow(dead_code)]

use std::io::{BufRead, BufReader};
use std::path::{Path, PathBuf};
use std::process::{Child, Command, ExitStatus, Stdio};
use std::sync::{mpsc, Arc, Mutex};
use std::time::{Duration, Instant};

use backseat::alog::{parse_record, AlogRecord};
use backseat::moos::client::{self, register};
use backseat::moos::tools::{poke, Assignment};
use tokio::net::UnixDatagram;

/// A fresh scratch directory for one test.
pub fn scratch(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("backseat-rig-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).expect("scratch directory");
    d
}

use crate::common::notify::poll_for;
pub use crate::common::notify::Notes;

/// One mail seen by the watcher.
#[derive(Debug, Clone)]
pub struct Seen {
    /// When it arrived.
    pub at: Instant,
    /// Variable.
    pub key: String,
    /// Value as text.
    pub value: String,
}

/// A MOOS client that keeps every mail of its variables.
#[derive(Clone, Default)]
pub struct Watch(Arc<Mutex<Vec<Seen>>>);

/// The variables every rig watches.
pub const WATCHED: &[&str] = &[
    "BACKSEAT_STATE",
    "BACKSEAT_SETPOINT",
    "BACKSEAT_FAULT",
    "BACKSEAT_LOG_DROPPED",
    "FRONTSEAT_STATE",
    "IVPHELM_STATE",
    "MISSION",
    "NAV_X",
    "NAV_Y",
    "GPS_HEALTH",
    "GPS_STALE",
];

impl Watch {
    /// Connect to `addr` and watch `vars` in the background.
    pub async fn start(addr: &str, vars: &[&str]) -> Watch {
        static N: std::sync::atomic::AtomicU32 = std::sync::atomic::AtomicU32::new(0);
        let n = N.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
        let name = format!("rig_watch_{}_{n}", std::process::id());
        let (mut tx, mut rx, _) = client::connect(addr, &name, 0.0, Duration::from_secs(10))
            .await
            .expect("the watcher connects");
        let mut regs: Vec<_> = vars.iter().map(|v| register(v, 0.0)).collect();
        tx.send(&mut regs).await.expect("the watcher registers");
        let w = Watch::default();
        let log = w.0.clone();
        tokio::spawn(async move {
            // Like a libMOOS client, say something every second so the server keeps us.
            let mut beat = tokio::time::interval(Duration::from_secs(1));
            loop {
                tokio::select! {
                    r = rx.recv() => {
                        let Ok(msgs) = r else { return };
                        let at = Instant::now();
                        let mut log = log.lock().unwrap();
                        for m in msgs {
                            let value = if m.data_type == backseat_protocols::moos::DataType::Double {
                                m.dval.to_string()
                            } else {
                                String::from_utf8_lossy(&m.sval).into_owned()
                            };
                            log.push(Seen { at, key: m.key.clone(), value });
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
        w
    }

    /// Everything seen so far.
    pub fn all(&self) -> Vec<Seen> {
        self.0.lock().unwrap().clone()
    }

    /// The last value of `key` seen.
    pub fn last(&self, key: &str) -> Option<String> {
        self.0
            .lock()
            .unwrap()
            .iter()
            .rev()
            .find(|s| s.key == key)
            .map(|s| s.value.clone())
    }

    /// Wait up to `d` for a mail since `t` with `pred(key, value)`; when it came.
    pub async fn until(
        &self,
        t: Instant,
        d: Duration,
        pred: impl Fn(&str, &str) -> bool,
    ) -> Option<Instant> {
        poll_for(d, || {
            self.0
                .lock()
                .unwrap()
                .iter()
                .find(|s| s.at >= t && pred(&s.key, &s.value))
                .map(|s| s.at)
        })
        .await
    }

    /// Wait for `key` to be `value` (case-insensitive) since `t`.
    pub async fn until_is(
        &self,
        t: Instant,
        d: Duration,
        key: &str,
        value: &str,
    ) -> Option<Instant> {
        self.until(t, d, |k, v| k == key && v.eq_ignore_ascii_case(value))
            .await
    }

    /// How long after `t` the platform was back in COMMAND: zero if `BACKSEAT_STATE` never
    /// left COMMAND since `t`, `None` if it left and has not come back (yet).
    pub fn command_recovery(&self, t: Instant) -> Option<Duration> {
        let log = self.0.lock().unwrap();
        let mut states = log
            .iter()
            .filter(|s| s.at >= t && s.key == "BACKSEAT_STATE");
        if !states.by_ref().any(|s| s.value != "COMMAND") {
            return Some(Duration::ZERO);
        }
        states.find(|s| s.value == "COMMAND").map(|s| s.at - t)
    }

    /// The mails of `key` since `t`.
    pub fn values_since(&self, t: Instant, key: &str) -> Vec<String> {
        self.0
            .lock()
            .unwrap()
            .iter()
            .filter(|s| s.at >= t && s.key == key)
            .map(|s| s.value.clone())
            .collect()
    }
}

/// How to start a rig.
pub struct RigSpec {
    /// Scratch directory name.
    pub name: String,
    /// The vehicle config without `[logging]` and `[faults]` (the rig adds both).
    pub config: String,
    /// Extra `[faults]` lines.
    pub faults: String,
    /// Run the daemon in its own mount namespace with a tmpfs of this many KiB over the
    /// log directory (a real ENOSPC for the disk-full row).
    pub log_tmpfs_kib: Option<u32>,
}

impl RigSpec {
    /// The sim platform at MOOS warp `warp`, thresholds in mission seconds.
    pub fn sim(name: &str, warp: u32) -> RigSpec {
        RigSpec {
            name: name.into(),
            config: format!(
                "[platform]\ntype = \"sim\"\nnav_stale_after = 5.0\ncommand_stale_after = 5.0\n\
                 [moos]\nport = 0\ntime_warp = {warp}\n"
            ),
            faults: String::new(),
            log_tmpfs_kib: None,
        }
    }
}

/// A running daemon and its observers.
pub struct Rig {
    /// Scratch directory.
    pub dir: PathBuf,
    /// The config file.
    pub config: PathBuf,
    /// Log directory.
    pub logs: PathBuf,
    /// Notify socket path.
    notify_path: PathBuf,
    /// The process.
    pub child: Option<Child>,
    /// Its MOOS address.
    pub moos: String,
    /// Notify datagrams (kept across restarts).
    pub notes: Notes,
    /// The watcher of this incarnation.
    pub watch: Watch,
    /// When this incarnation was started.
    pub started: Instant,
    spec_tmpfs: Option<u32>,
}

impl Drop for Rig {
    fn drop(&mut self) {
        if let Some(c) = self.child.as_mut() {
            let _ = c.kill();
            let _ = c.wait();
        }
    }
}

/// Whether this machine lets an unprivileged process make a mount namespace with a tmpfs.
pub fn can_mount_tmpfs() -> bool {
    Command::new("unshare")
        .args(["-Urm", "sh", "-c", "mount -t tmpfs -o size=64k tmpfs /tmp"])
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .status()
        .is_ok_and(|s| s.success())
}

impl Rig {
    /// Write the config, start the daemon, wait for READY=1 and connect the watcher.
    pub async fn start(spec: RigSpec) -> Rig {
        let dir = scratch(&spec.name);
        let notify_path = dir.join("notify.sock");
        let notes = Notes::listen(UnixDatagram::bind(&notify_path).expect("notify socket"));
        let logs = dir.join("logs");
        std::fs::create_dir_all(&logs).unwrap();
        let config = dir.join("vehicle.toml");
        std::fs::write(
            &config,
            format!(
                "{}\n[logging]\ndir = \"{}\"\nlevel = \"info\"\n[faults]\ntest_hooks = true\n{}\n",
                spec.config,
                logs.display(),
                spec.faults
            ),
        )
        .unwrap();
        let mut rig = Rig {
            dir,
            config,
            logs,
            notify_path,
            child: None,
            moos: String::new(),
            notes,
            watch: Watch::default(),
            started: Instant::now(),
            spec_tmpfs: spec.log_tmpfs_kib,
        };
        rig.launch().await;
        rig
    }

    /// Start (or restart) the process with the same config.
    pub async fn launch(&mut self) {
        let bin = env!("CARGO_BIN_EXE_backseat");
        let mut cmd = match self.spec_tmpfs {
            Some(kib) => {
                let mut c = Command::new("unshare");
                c.args(["-Urm", "sh", "-c"]).arg(format!(
                    "mount -t tmpfs -o size={kib}k tmpfs '{}' && exec '{bin}' run -c '{}'",
                    self.logs.display(),
                    self.config.display()
                ));
                c
            }
            None => {
                let mut c = Command::new(bin);
                c.args(["run", "-c"]).arg(&self.config);
                c
            }
        };
        self.started = Instant::now();
        let mut child = cmd
            .env("NOTIFY_SOCKET", &self.notify_path)
            .env("WATCHDOG_USEC", "1000000")
            .env_remove("WATCHDOG_PID")
            // As under systemd: no backtraces. (With RUST_BACKTRACE=1 the first panic of
            // a debuginfo build symbolises its backtrace and keeps ~130 MB of DWARF
            // resident, which the soak's memory bound would see.)
            .env_remove("RUST_BACKTRACE")
            .env("RUST_LOG", "info")
            .stdout(Stdio::null())
            .stderr(Stdio::piped())
            .spawn()
            .expect("backseat runs");
        let err = child.stderr.take().expect("stderr");
        let (tx, rx) = mpsc::channel();
        let log_path = self.dir.join(format!(
            "stderr-{}.txt",
            self.started.elapsed().as_nanos() ^ u128::from(child.id())
        ));
        std::thread::spawn(move || {
            let mut keep = std::fs::File::create(log_path).ok();
            for line in BufReader::new(err).lines().map_while(Result::ok) {
                if let Some(f) = keep.as_mut() {
                    use std::io::Write;
                    let _ = writeln!(f, "{line}");
                }
                if let Some(a) = line.strip_prefix("backseat: serving MOOS on ") {
                    let _ = tx.send(a.trim().to_string());
                }
            }
        });
        self.child = Some(child);
        self.moos = rx
            .recv_timeout(Duration::from_secs(60))
            .expect("the daemon reports its MOOS address");
        let ready = self
            .notes
            .until(self.started, Duration::from_secs(60), |s| {
                s.contains("READY=1")
            })
            .await;
        assert!(ready.is_some(), "no READY=1");
        self.watch = Watch::start(&self.moos, WATCHED).await;
    }

    /// Poke one `VAR=VALUE` (as uPokeDB).
    pub async fn poke(&self, assign: &str) {
        let a = [Assignment::parse(assign).unwrap()];
        let r = poke(&self.moos, &a, Duration::from_secs(10))
            .await
            .expect("poke");
        assert!(r.iter().all(|r| r.accepted), "{assign}: {r:?}");
    }

    /// Deploy the helm and wait for the platform to reach COMMAND; when it did.
    pub async fn deploy(&self) -> Instant {
        let t = Instant::now();
        self.poke("DEPLOY=true").await;
        self.poke("MOOS_MANUAL_OVERRIDE=false").await;
        self.watch
            .until_is(t, Duration::from_secs(30), "BACKSEAT_STATE", "COMMAND")
            .await
            .unwrap_or_else(|| panic!("no COMMAND after deploy: {:?}", self.watch.all()))
    }

    /// Send `sig` (as `kill -SIG`).
    pub fn signal(&self, sig: &str) {
        let pid = self.child.as_ref().expect("running").id().to_string();
        assert!(Command::new("kill")
            .args([&format!("-{sig}"), &pid])
            .status()
            .unwrap()
            .success());
    }

    /// Wait up to `d` for the process to exit.
    pub fn wait_exit(&mut self, d: Duration) -> Option<ExitStatus> {
        let end = Instant::now() + d;
        let c = self.child.as_mut()?;
        loop {
            if let Some(s) = c.try_wait().unwrap() {
                return Some(s);
            }
            if Instant::now() >= end {
                return None;
            }
            std::thread::sleep(Duration::from_millis(10));
        }
    }

    /// Every record of every `.alog` in the log directory, file by file in name order.
    pub fn records(&self) -> Vec<Vec<AlogRecord>> {
        alogs(&self.logs)
            .iter()
            .map(|p| {
                std::fs::read_to_string(p)
                    .unwrap_or_default()
                    .lines()
                    .filter_map(parse_record)
                    .collect()
            })
            .collect()
    }

    /// The longest gap between watchdog kicks in `[from, to]`, with the window's ends
    /// counted as kicks.
    pub fn longest_watchdog_gap(&self, from: Instant, to: Instant) -> Duration {
        let mut at: Vec<Instant> = self
            .notes
            .kicks_since(from)
            .into_iter()
            .filter(|t| *t <= to)
            .collect();
        at.insert(0, from);
        at.push(to);
        at.windows(2)
            .map(|w| w[1].duration_since(w[0]))
            .max()
            .unwrap_or_default()
    }
}

/// The `.alog` files in `dir`, sorted by name.
pub fn alogs(dir: &Path) -> Vec<PathBuf> {
    let mut v: Vec<PathBuf> = std::fs::read_dir(dir)
        .map(|d| {
            d.filter_map(|e| e.ok().map(|e| e.path()))
                .filter(|p| p.extension().is_some_and(|e| e == "alog"))
                .collect()
        })
        .unwrap_or_default();
    v.sort();
    v
}

/// Whether a `BACKSEAT_SETPOINT` value commands any thrust (`thrust=a:b,rudder=...`; the
/// rudder is not thrust).
pub fn is_thrust(setpoint: &str) -> bool {
    let Some(rest) = setpoint.strip_prefix("thrust=") else {
        return false;
    };
    let thrusters = rest.split(',').next().unwrap_or("");
    thrusters
        .split(':')
        .any(|v| v.trim().parse::<f64>().is_ok_and(|x| x.abs() > 1e-9))
}

/// The longest time (log seconds) the commanded thrust was non-zero while the platform
/// state was not COMMAND, over one log's records.
pub fn thrust_outside_command(recs: &[AlogRecord]) -> f64 {
    let mut state = String::new();
    let mut thrust = false;
    let mut since: Option<f64> = None;
    let mut worst: f64 = 0.0;
    for r in recs {
        match r.var.as_str() {
            "BACKSEAT_STATE" => state = r.value.clone(),
            "BACKSEAT_SETPOINT" => thrust = is_thrust(&r.value),
            _ => continue,
        }
        let bad = thrust && state != "COMMAND";
        match (bad, since) {
            (true, None) => since = Some(r.time),
            (false, Some(t0)) => {
                worst = worst.max(r.time - t0);
                since = None;
            }
            _ => {}
        }
    }
    if let (Some(t0), Some(last)) = (since, recs.last()) {
        worst = worst.max(last.time - t0);
    }
    worst
}

/// One control period of the adapter (mission seconds), the bound of the invariant.
pub const CONTROL_PERIOD: f64 = 0.1;

/// The invariant, over the rig's logs read as one sequence: a rotated file continues the
/// one before it (same time origin, and the platform state carries over: a file opened
/// mid-mission starts without a `BACKSEAT_STATE` record of its own).
pub fn assert_no_thrust_outside_command(rig: &Rig) {
    let logs = rig.records();
    assert!(!logs.is_empty(), "no .alog in {}", rig.logs.display());
    let all: Vec<AlogRecord> = logs.into_iter().flatten().collect();
    let w = thrust_outside_command(&all);
    assert!(
        w <= CONTROL_PERIOD + 1e-6,
        "thrust non-zero outside COMMAND for {w:.3} s"
    );
}

/// The app and driver restarts reported since `t` (`task=NAME,event=restarted` or a
/// driver's `task=driver:NAME,event=...`).
pub fn restarts_since(rig: &Rig, t: Instant) -> Vec<String> {
    rig.watch
        .values_since(t, "BACKSEAT_FAULT")
        .into_iter()
        .filter(|v| v.contains("restarted") || v.contains("restarts="))
        .collect()
}

/// Resident set size of `pid` in KiB.
pub fn rss_kib(pid: u32) -> Option<u64> {
    let s = std::fs::read_to_string(format!("/proc/{pid}/status")).ok()?;
    s.lines()
        .find_map(|l| l.strip_prefix("VmRSS:"))
        .and_then(|v| v.split_whitespace().next())
        .and_then(|v| v.parse().ok())
}

/// `dropped=N` of a `BUS_STATUS` value.
pub fn bus_dropped(status: &str) -> Option<u64> {
    status
        .split(',')
        .find_map(|kv| kv.strip_prefix("dropped="))
        .and_then(|v| v.parse().ok())
}

/// Every line of every `.alog` of the rig parses (a header line or a record); how many.
pub fn assert_every_log_line_parses(rig: &Rig) -> usize {
    let mut lines = 0usize;
    for p in alogs(&rig.logs) {
        let text = std::fs::read_to_string(&p).unwrap();
        for l in text.lines() {
            lines += 1;
            assert!(
                l.starts_with('%') || parse_record(l).is_some(),
                "{}: unparseable line {l:?}",
                p.display()
            );
        }
    }
    assert!(lines > 1000, "{lines} log lines");
    lines
}

/// One FAULTS.md row as the tests print it: `FAULT-ROW | fault | outcome | recovery`.
pub fn report(fault: &str, outcome: &str, recovery: Option<Duration>) {
    let r = recovery.map_or("n/a".to_string(), |d| {
        format!("{:.0} ms", d.as_secs_f64() * 1e3)
    });
    eprintln!("FAULT-ROW | {fault} | {outcome} | {r}");
}

#[cfg(test)]
mod tests {
    use super::*;

    fn rec(time: f64, var: &str, value: &str) -> AlogRecord {
        AlogRecord {
            time,
            var: var.into(),
            source: "t".into(),
            value: value.into(),
        }
    }

    #[test]
    fn thrust_outside_command_measures_the_longest_window() {
        let r = vec![
            rec(0.0, "BACKSEAT_STATE", "STANDBY"),
            rec(1.0, "BACKSEAT_STATE", "COMMAND"),
            rec(1.1, "BACKSEAT_SETPOINT", "thrust=0.500,rudder=0.1"),
            rec(5.0, "BACKSEAT_STATE", "HELM_ERROR"),
            rec(5.3, "BACKSEAT_SETPOINT", "stop"),
            rec(6.0, "BACKSEAT_SETPOINT", "thrust=0.000,rudder=0.2"),
        ];
        assert!((thrust_outside_command(&r) - 0.3).abs() < 1e-9);
        assert!(!is_thrust("thrust=0.000:-0.000,rudder=1"));
        assert!(is_thrust("thrust=0.000:0.200"));
    }
}
