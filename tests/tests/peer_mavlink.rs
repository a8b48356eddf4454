//! The `mavlink` driver against an independent peer (issue 13; platforms spec §1d, §4):
//! `tests/peers/mavlink_peer.py`, a fake ArduPilot Rover and a ground station written on
//! pymavlink 2.4.50 from the spec's description (not from our twin), over UDP on
//! 127.0.0.1:
//!
//! * the whole daemon (in-process, simulated time at warp 10, a vehicle config with
//!   `[platform] type = "drivers"`, `takeover_on_deploy = true` and one
//!   `[[driver]] kind = "mavlink"`) takes the pymavlink rover over (GUIDED, armed),
//!   streams targets it follows with its own kinematic model, and drives s1_alpha to
//!   `MISSION=complete`; every NAV_X/NAV_Y the adapter made from the rover's
//!   GLOBAL_POSITION_INT is within 0.1 m of the rover's own position in the local grid
//!   (UTM, computed in Python independently of our geodesy);
//! * fault tests, mid-mission through the daemon: a pilot switching to HOLD drops the
//!   back seat to LISTEN at once with the reason posted and no target follows; a radio
//!   outage (heartbeat loss) leaves COMMAND, posts `MAVLINK_LINK=lost`, and after it the
//!   streams are asked again, COMMAND comes back and the mission completes;
//! * fault tests against the driver alone: heartbeat loss and recovery, a UDP rover
//!   restarted on the same port (found again, streams asked again), Rover's guided
//!   timeout when we stop sending (the back seat dies mid-course: the rover holds still
//!   3 s after the last target), a MAVLink 1 rover (pymavlink without MAVLINK20), a
//!   refused arm (COMMAND_ACK DENIED) and a pilot's mode change;
//! * our twin checked by pymavlink's decoder (every message it sends decodes with a good
//!   CRC, with the fields Rover would give).
//!
//! Skips with a message where the peer venv is absent.

use std::io::{BufRead, BufReader};
use std::path::PathBuf;
use std::process::{Child, ChildStdin, Command, Stdio};
use std::sync::{mpsc as std_mpsc, Arc, Mutex};
use std::time::{Duration, Instant};

use backseat::alog::parse_record;
use backseat_drivers::driver::{readings_channel, readings_for, setpoint_channel, DriverId};
use backseat_drivers::mavlink::{
    KinematicBoat, MavlinkConfig, MavlinkDriver, RoverTwin, TwinConfig,
};
use backseat_drivers::{Driver, DriverIo};
use backseat_e2e::{peer_python, peers_dir, shared_dir};
use backseat_protocols::msg::{
    CourseCommand, FrontSeatState, Reading, Request, Setpoint, VarValue,
};
use tokio::sync::{mpsc, watch};

/// A running peer: its output lines arrive on `lines`; closing stdin ends it.
struct Peer {
    child: Child,
    stdin: Option<ChildStdin>,
    lines: std_mpsc::Receiver<String>,
    all: Vec<String>,
}

impl Drop for Peer {
    fn drop(&mut self) {
        self.stdin.take();
        let _ = self.child.kill();
        let _ = self.child.wait();
    }
}

impl Peer {
    fn start(py: &PathBuf, args: &[&str]) -> Peer {
        let mut child = Command::new(py)
            .arg(peers_dir().join("mavlink_peer.py"))
            .args(args)
            .stdin(Stdio::piped())
            .stdout(Stdio::piped())
            .stderr(Stdio::inherit())
            .spawn()
            .expect("the peer starts");
        let out = child.stdout.take().expect("stdout");
        let (tx, lines) = std_mpsc::channel();
        std::thread::spawn(move || {
            for l in BufReader::new(out).lines().map_while(Result::ok) {
                if tx.send(l).is_err() {
                    break;
                }
            }
        });
        let stdin = child.stdin.take();
        Peer {
            child,
            stdin,
            lines,
            all: Vec::new(),
        }
    }

    /// Lines until one starts with `prefix` (returned), or panic after `secs`.
    fn until(&mut self, secs: f64, prefix: &str) -> String {
        let deadline = Instant::now() + Duration::from_secs_f64(secs);
        loop {
            let left = deadline.saturating_duration_since(Instant::now());
            match self.lines.recv_timeout(left) {
                Ok(l) => {
                    self.all.push(l.clone());
                    if l.starts_with(prefix) {
                        return l;
                    }
                }
                Err(_) => panic!(
                    "peer: no `{prefix}` within {secs} s; last lines: {:?}",
                    self.all.iter().rev().take(20).collect::<Vec<_>>()
                ),
            }
        }
    }

    fn port(&mut self) -> u16 {
        self.until(20.0, "PORT")
            .split_whitespace()
            .nth(1)
            .and_then(|p| p.parse().ok())
            .expect("PORT n")
    }

    /// Every line printed in the next `secs` (wall) seconds.
    fn lines_for(&mut self, secs: f64) -> Vec<String> {
        let deadline = Instant::now() + Duration::from_secs_f64(secs);
        let mut out = Vec::new();
        while let Ok(l) = self
            .lines
            .recv_timeout(deadline.saturating_duration_since(Instant::now()))
        {
            self.all.push(l.clone());
            out.push(l);
        }
        out
    }

    /// Everything printed so far (and whatever is queued).
    fn drain(&mut self) -> &[String] {
        while let Ok(l) = self.lines.try_recv() {
            self.all.push(l);
        }
        &self.all
    }
}

/// The driver alone, on channels, with the setpoint re-issued at 10 Hz as the adapter
/// does.
struct Alone {
    readings: mpsc::Receiver<backseat_drivers::driver::Tagged>,
    seen: Vec<Reading>,
    desired: Arc<Mutex<Setpoint>>,
    requests: mpsc::Sender<Request>,
    stop: watch::Sender<bool>,
    task: tokio::task::JoinHandle<Result<(), backseat_drivers::DriverError>>,
}

fn alone(port: u16) -> Alone {
    alone_with(port, |_| {})
}

fn alone_with(port: u16, tweak: impl FnOnce(&mut MavlinkConfig)) -> Alone {
    let mut cfg = MavlinkConfig::for_connection(format!("udpout:127.0.0.1:{port}"));
    cfg.rate_hz = 10.0;
    cfg.command_timeout = 0.5;
    tweak(&mut cfg);
    let d = MavlinkDriver::new(&cfg).unwrap();
    let (tx, readings) = readings_channel(4096);
    let (sp, sp_rx) = setpoint_channel();
    let (requests, rq_rx) = mpsc::channel(8);
    let (stop, stop_rx) = watch::channel(false);
    let io = DriverIo {
        name: "autopilot".into(),
        readings: readings_for(&tx, DriverId(0)),
        setpoint: sp_rx,
        requests: rq_rx,
        shutdown: stop_rx,
    };
    let task = tokio::spawn(d.start(io));
    let desired = Arc::new(Mutex::new(Setpoint::Stop));
    let want = desired.clone();
    let mut stopping = stop.subscribe();
    tokio::spawn(async move {
        let mut tick = tokio::time::interval(Duration::from_millis(100));
        loop {
            tokio::select! {
                _ = tick.tick() => {
                    let s = want.lock().unwrap().clone();
                    sp.issue(s);
                }
                _ = stopping.changed() => break,
            }
        }
    });
    Alone {
        readings,
        seen: Vec::new(),
        desired,
        requests,
        stop,
        task,
    }
}

fn var_is(r: &Reading, name: &str, has: &str) -> bool {
    matches!(r, Reading::Var { name: n, value: VarValue::Text(v) } if n == name && v.contains(has))
}

impl Alone {
    async fn until(&mut self, secs: f64, what: &str, pred: impl Fn(&Reading) -> bool) {
        let deadline = tokio::time::Instant::now() + Duration::from_secs_f64(secs);
        loop {
            match tokio::time::timeout_at(deadline, self.readings.recv()).await {
                Ok(Some(t)) => {
                    let hit = pred(&t.reading);
                    self.seen.push(t.reading);
                    if hit {
                        return;
                    }
                }
                _ => panic!(
                    "no {what} within {secs} s; saw {:?}",
                    self.seen
                        .iter()
                        .filter(|r| matches!(r, Reading::Var { .. } | Reading::FrontSeat(_)))
                        .rev()
                        .take(20)
                        .collect::<Vec<_>>()
                ),
            }
        }
    }

    fn course(&self, heading_deg: f64, speed_mps: f64) {
        *self.desired.lock().unwrap() = Setpoint::Course(CourseCommand {
            heading_deg,
            speed_mps,
            depth_m: None,
        });
    }

    async fn finish(self) {
        self.stop.send(true).unwrap();
        self.task.await.unwrap().unwrap();
    }
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_mavlink1_rover_is_answered_in_mavlink1() {
    let Some(py) = peer_python("mavlink v1 peer") else {
        return;
    };
    let mut peer = Peer::start(&py, &["rover", "--v1", "--mode", "15", "--armed"]);
    let mut d = alone(peer.port());
    d.until(10.0, "MAVLINK_VERSION=1", |r| {
        var_is(r, "MAVLINK_VERSION", "1")
    })
    .await;
    d.until(
        5.0,
        "accepting",
        |r| matches!(r, Reading::FrontSeat(f) if f.state == FrontSeatState::AcceptingCommands),
    )
    .await;
    d.until(5.0, "a fix", |r| matches!(r, Reading::Fix(_)))
        .await;
    d.course(200.0, 1.2);
    let t = peer.until(5.0, "TARGET");
    let v: Vec<f64> = t
        .split_whitespace()
        .skip(1)
        .map(|x| x.parse().unwrap())
        .collect();
    assert!(
        (v[0] - 200.0).abs() < 0.01 && (v[1] - 1.2).abs() < 1e-3,
        "{t}"
    );
    // Each fix, through the adapter's geodesy, is the rover's own grid position (matched
    // by the exact latitude/longitude it sent).
    tokio::time::sleep(Duration::from_secs(3)).await;
    while let Ok(t) = d.readings.try_recv() {
        d.seen.push(t.reading);
    }
    let g = backseat::geodesy::Geodesy::new(43.8253, -70.3304).unwrap();
    let sent: std::collections::HashMap<(i64, i64), (f64, f64)> = peer
        .drain()
        .iter()
        .filter(|l| l.starts_with("POS "))
        .map(|l| {
            let f: Vec<&str> = l.split_whitespace().collect();
            (
                (f[1].parse().unwrap(), f[2].parse().unwrap()),
                (f[3].parse().unwrap(), f[4].parse().unwrap()),
            )
        })
        .collect();
    let mut matched = 0;
    for r in &d.seen {
        if let Reading::Fix(f) = r {
            let key = (
                (f.lat_deg * 1e7).round() as i64,
                (f.lon_deg * 1e7).round() as i64,
            );
            if let Some((px, py)) = sent.get(&key) {
                let (x, y) = g.latlon_to_local(f.lat_deg, f.lon_deg);
                assert!(
                    (x - px).abs() < 0.1 && (y - py).abs() < 0.1,
                    "NAV ({x:.3}, {y:.3}) vs rover ({px}, {py})"
                );
                matched += 1;
            }
        }
    }
    assert!(matched >= 10, "{matched} fixes matched");
    let moved = sent.values().any(|(x, y)| x.hypot(*y) > 1.0);
    assert!(moved, "the rover did not move: {sent:?}");
    // Our first heartbeat may go out as MAVLink 2 (the peer's receiver reads both);
    // once the vehicle is heard in MAVLink 1, everything is MAVLink 1.
    let versions: Vec<&String> = peer
        .drain()
        .iter()
        .filter(|l| l.starts_with("VERSION"))
        .collect();
    assert_eq!(
        versions.last().map(|s| s.as_str()),
        Some("VERSION 1"),
        "{versions:?}"
    );
    assert!(versions.len() <= 2, "{versions:?}");
    d.finish().await;
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_refused_arm_is_posted() {
    let Some(py) = peer_python("mavlink refused-arm peer") else {
        return;
    };
    let mut peer = Peer::start(&py, &["rover", "--refuse-arm"]);
    let mut d = alone(peer.port());
    d.until(10.0, "the vehicle", |r| var_is(r, "MAVLINK_MODE", "MANUAL"))
        .await;
    d.requests.send(Request::Deploy).await.unwrap();
    d.until(5.0, "the refusal", |r| {
        var_is(r, "MAVLINK_ERROR", "arm refused: DENIED")
    })
    .await;
    d.until(5.0, "the front seat saying why", |r| {
        matches!(r, Reading::FrontSeat(f) if f.state == FrontSeatState::Idle && f.detail.contains("arm refused"))
    })
    .await;
    // The peer prints each command as it handles it; its lines can reach us after the
    // driver has seen the refusal, so wait for them (the peer panics the test if not).
    for want in ["CMD 176 0", "CMD 400 2"] {
        if !peer.drain().iter().any(|l| l == want) {
            peer.until(10.0, want);
        }
    }
    d.finish().await;
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_pilot_mode_change_stops_the_targets() {
    let Some(py) = peer_python("mavlink pilot peer") else {
        return;
    };
    let mut peer = Peer::start(&py, &["rover", "--mode", "15", "--armed", "--pilot", "4:4"]);
    let mut d = alone(peer.port());
    d.course(90.0, 1.0);
    peer.until(10.0, "TARGET");
    d.until(10.0, "the pilot's HOLD", |r| {
        matches!(r, Reading::FrontSeat(f) if f.state == FrontSeatState::Idle && f.detail == "pilot switched to HOLD")
    })
    .await;
    // Once the rover's heartbeat told HOLD, nothing more reaches it (neither followed
    // nor ignored targets). Before that heartbeat (Rover sends one a second) the driver
    // cannot know, and the rover ignores what comes.
    peer.until(2.0, "HB 4");
    tokio::time::sleep(Duration::from_millis(800)).await;
    let all = peer.drain().to_vec();
    let i = all.iter().position(|l| l.starts_with("HB 4")).unwrap();
    let after: Vec<&String> = all[i..]
        .iter()
        .filter(|l| l.starts_with("TARGET") || l.starts_with("IGNORED"))
        .collect();
    // One target may have been in flight when the mode changed.
    assert!(after.len() <= 1, "targets after HOLD: {after:?}");
    d.finish().await;
}

/// The numbers after the first word of a peer line.
fn fields(line: &str) -> Vec<f64> {
    line.split_whitespace()
        .skip(1)
        .map(|x| x.parse().unwrap_or_else(|_| panic!("a number in {line}")))
        .collect()
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn heartbeat_loss_and_recovery() {
    let Some(py) = peer_python("mavlink heartbeat-loss peer") else {
        return;
    };
    // Six seconds of radio silence both ways from the rover's t = 4 s.
    let mut peer = Peer::start(
        &py,
        &["rover", "--mode", "15", "--armed", "--silent", "4:6"],
    );
    let mut d = alone_with(peer.port(), |c| c.timeout = 2.0);
    d.course(90.0, 1.0);
    d.until(
        10.0,
        "accepting",
        |r| matches!(r, Reading::FrontSeat(f) if f.state == FrontSeatState::AcceptingCommands),
    )
    .await;
    peer.until(5.0, "TARGET");
    let silent = fields(&peer.until(8.0, "SILENT"))[0];
    d.until(4.0, "MAVLINK_LINK=lost", |r| {
        var_is(r, "MAVLINK_LINK", "lost")
    })
    .await;
    d.until(
        1.0,
        "the front seat gone",
        |r| matches!(r, Reading::FrontSeat(f) if f.state == FrontSeatState::NotConnected && f.detail.contains("heartbeat lost")),
    )
    .await;
    // The rover, hearing no target, held itself still after its GUID_TIMEOUT.
    let timeout = fields(&peer.until(5.0, "TIMEOUT"));
    assert!(timeout[0] - silent < 3.5, "{timeout:?} silent at {silent}");
    let resumed = fields(&peer.until(6.0, "RESUMED"))[0];
    assert!(resumed - silent >= 5.9, "{silent} → {resumed}");
    d.until(4.0, "MAVLINK_LINK=up", |r| var_is(r, "MAVLINK_LINK", "up"))
        .await;
    d.until(
        3.0,
        "accepting again",
        |r| matches!(r, Reading::FrontSeat(f) if f.state == FrontSeatState::AcceptingCommands),
    )
    .await;
    d.until(3.0, "the streams asked again", |r| {
        var_is(r, "MAVLINK_STREAMS", "accepted 7")
    })
    .await;
    let t = fields(&peer.until(3.0, "TARGET"));
    assert!(t[2] >= resumed, "a target after the outage: {t:?}");
    let all = peer.drain().to_vec();
    let i = all.iter().position(|l| l.starts_with("RESUMED")).unwrap();
    let asked = all[i..].iter().filter(|l| *l == "CMD 511 0").count();
    assert!(asked >= 7, "streams re-requested after the outage: {asked}");
    // Nothing from the vehicle while it was silent means no fix in that time either:
    // the readings between `lost` and `up` hold no position.
    let lost = d
        .seen
        .iter()
        .position(|r| var_is(r, "MAVLINK_LINK", "lost"))
        .unwrap();
    let up = lost
        + d.seen[lost..]
            .iter()
            .position(|r| var_is(r, "MAVLINK_LINK", "up"))
            .unwrap();
    assert!(
        !d.seen[lost..up]
            .iter()
            .any(|r| matches!(r, Reading::Fix(_))),
        "a fix while the vehicle was silent"
    );
    d.finish().await;
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_restarted_udp_rover_is_found_again() {
    let Some(py) = peer_python("mavlink restarted peer") else {
        return;
    };
    let mut peer = Peer::start(&py, &["rover", "--mode", "15", "--armed"]);
    let port = peer.port();
    let mut d = alone_with(port, |c| c.timeout = 1.5);
    d.course(45.0, 1.0);
    d.until(
        10.0,
        "accepting",
        |r| matches!(r, Reading::FrontSeat(f) if f.state == FrontSeatState::AcceptingCommands),
    )
    .await;
    peer.until(5.0, "TARGET");
    // The rover's process dies; a new one comes up on the same port, knowing nothing
    // of us (no streams asked, no peer address).
    drop(peer);
    d.until(5.0, "MAVLINK_LINK=lost", |r| {
        var_is(r, "MAVLINK_LINK", "lost")
    })
    .await;
    let port_s = port.to_string();
    let mut peer = Peer::start(
        &py,
        &["rover", "--mode", "15", "--armed", "--port", &port_s],
    );
    assert_eq!(peer.port(), port);
    d.until(10.0, "MAVLINK_LINK=up", |r| var_is(r, "MAVLINK_LINK", "up"))
        .await;
    d.until(
        5.0,
        "accepting again",
        |r| matches!(r, Reading::FrontSeat(f) if f.state == FrontSeatState::AcceptingCommands),
    )
    .await;
    peer.until(5.0, "CMD 511 0");
    let t = fields(&peer.until(5.0, "TARGET"));
    assert!((t[0] - 45.0).abs() < 0.01, "{t:?}");
    d.until(5.0, "a fix from the new rover", |r| {
        matches!(r, Reading::Fix(_))
    })
    .await;
    d.finish().await;
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn the_guided_timeout_stops_the_rover_when_we_stop_sending() {
    let Some(py) = peer_python("mavlink guided-timeout peer") else {
        return;
    };
    let mut peer = Peer::start(&py, &["rover", "--mode", "15", "--armed"]);
    let d = alone(peer.port());
    d.course(0.0, 1.5);
    for _ in 0..15 {
        peer.until(5.0, "TARGET");
    }
    // Up to speed before we go.
    let mut fast = false;
    for _ in 0..50 {
        let p = fields(&peer.until(2.0, "POS "));
        if p[4] > 1.2 {
            fast = true;
            break;
        }
    }
    assert!(fast, "the rover never reached speed");
    // The back seat dies: no stop, no HOLD, nothing more on the wire.
    d.task.abort();
    let _ = d.stop.send(true);
    let t = fields(&peer.until(6.0, "TIMEOUT"));
    // The peer prints its times in milliseconds (three decimals), so the gap is compared
    // in whole milliseconds: 5.523 − 2.523 is 2.9999999999999996 as doubles.
    let gap_ms = ((t[0] - t[1]) * 1000.0).round();
    assert!(
        (3000.0..3500.0).contains(&gap_ms),
        "GUID_TIMEOUT after {gap_ms} ms: {t:?}"
    );
    // Three seconds later the rover has all but stopped, and no target came after.
    let after = peer.lines_for(3.2);
    assert!(
        !after.iter().any(|l| l.starts_with("TARGET")),
        "a target after the timeout: {after:?}"
    );
    let v = after
        .iter()
        .rev()
        .find(|l| l.starts_with("POS "))
        .map(|l| fields(l)[4])
        .expect("positions after the timeout");
    assert!(
        v < 0.1,
        "still moving at {v} m/s three seconds after the timeout"
    );
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn our_twin_decodes_in_pymavlink() {
    let Some(py) = peer_python("mavlink twin check") else {
        return;
    };
    let boat = Arc::new(KinematicBoat::new((43.8253, -70.3304)));
    let (twin, handle) = RoverTwin::bind(TwinConfig::default(), boat.clone())
        .await
        .unwrap();
    let (_stop, stop_rx) = watch::channel(false);
    tokio::spawn(twin.run(stop_rx));
    let port = handle.addr().port().to_string();
    let out = tokio::task::spawn_blocking(move || {
        Command::new(py)
            .arg(peers_dir().join("mavlink_peer.py"))
            .args(["monitor", &port, "7"])
            .output()
            .expect("the monitor runs")
    })
    .await
    .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let text = String::from_utf8_lossy(&out.stdout);
    let line = text.lines().last().unwrap_or_default();
    let num = |key: &str| -> f64 {
        let i = line
            .find(&format!("\"{key}\": "))
            .unwrap_or_else(|| panic!("{key} in {line}"));
        line[i + key.len() + 4..]
            .chars()
            .take_while(|c| c.is_ascii_digit() || *c == '-' || *c == '.')
            .collect::<String>()
            .parse()
            .unwrap_or_else(|_| panic!("{key} in {line}"))
    };
    assert_eq!(num("crc_errors"), 0.0, "{line}");
    assert_eq!(num("bad"), 0.0, "{line}");
    assert_eq!(num("type"), 11.0, "{line}");
    assert_eq!(num("autopilot"), 3.0, "{line}");
    assert_eq!(num("custom_mode"), 15.0, "{line}");
    assert!(num("base_mode") as u32 & 128 != 0, "armed: {line}");
    for t in [
        "HEARTBEAT",
        "GLOBAL_POSITION_INT",
        "ATTITUDE",
        "VFR_HUD",
        "GPS_RAW_INT",
        "SYS_STATUS",
        "BATTERY_STATUS",
        "EKF_STATUS_REPORT",
        "COMMAND_ACK",
        "SYSTEM_TIME",
    ] {
        assert!(num(t) >= 1.0, "{t}: {line}");
    }
    assert!(
        line.contains("[511, 0]") && line.contains("[176, 0]") && line.contains("[400, 0]"),
        "{line}"
    );
    // The targets it sent (north-east velocity 0, 1: east) were followed.
    let s = handle.status();
    assert!(s.targets > 5, "{s:?}");
    let (h, v) = s.last_target.unwrap();
    assert!((h - 90.0).abs() < 1e-3 && (v - 1.0).abs() < 1e-6, "{s:?}");
    assert!((num("lat") / 1e7 - 43.8253).abs() < 1e-3, "{line}");
    assert!(num("vy") > 10.0, "moving east in cm/s: {line}");
}

/// The datum from the mission's `LatOrigin`/`LongOrigin`.
fn datum(moos: &str) -> (f64, f64) {
    let get = |k: &str| {
        moos.lines()
            .map(str::trim)
            .filter(|l| !l.starts_with("//"))
            .find_map(|l| {
                let (a, b) = l.split_once('=')?;
                (a.trim() == k).then(|| b.trim().parse::<f64>().ok())?
            })
            .unwrap_or_else(|| panic!("{k}"))
    };
    (get("LatOrigin"), get("LongOrigin"))
}

/// One daemon run of s1_alpha against the pymavlink rover (takeover on deploy).
struct Mission {
    recs: Vec<backseat::alog::AlogRecord>,
    lines: Vec<String>,
    stop_reason: String,
}

impl Mission {
    fn has(&self, var: &str, val: &str) -> bool {
        self.recs
            .iter()
            .any(|r| r.var == var && r.value.contains(val))
    }

    /// The index of the first record of `var` containing `val` at or after `from`.
    fn find(&self, from: usize, var: &str, val: &str) -> Option<usize> {
        self.recs[from..]
            .iter()
            .position(|r| r.var == var && r.value.contains(val))
            .map(|i| i + from)
    }
}

/// Run s1_alpha in the daemon (in-process, simulated time at warp 10) against a rover
/// started with `extra` arguments, for at most `duration_s` simulated seconds; `None`
/// (skipped with a message) without the venv or the fixtures.
fn peer_mission(what: &str, extra: &[&str], duration_s: u64) -> Option<Mission> {
    let py = peer_python(what)?;
    let shared = shared_dir(what)?;
    let moos = shared.join("fixtures/missions/s1_alpha/alpha.moos");
    let (lat0, lon0) = datum(&std::fs::read_to_string(&moos).unwrap());
    let warp = 10.0;
    let origin = format!("{lat0},{lon0}");
    let mut args = vec![
        "rover", "--warp", "10", "--mode", "0", "--origin", &origin, "--start", "0,-20",
    ];
    args.extend_from_slice(extra);
    let mut peer = Peer::start(&py, &args);
    let port = peer.port();
    let dir = std::env::temp_dir().join(format!(
        "backseat-mavpeer-{}-{}",
        std::process::id(),
        what.replace(' ', "-")
    ));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    let toml = format!(
        "[mission]\nmoos = \"{}\"\n\
         [platform]\ntype = \"drivers\"\ntakeover_on_deploy = true\n\
         nav_stale_after = 5.0\ncommand_stale_after = 5.0\n\
         [[driver]]\nname = \"autopilot\"\nkind = \"mavlink\"\n\
         connection = \"udpout:127.0.0.1:{port}\"\nrate_hz = 10.0\n\
         [driver.streams]\nposition = 5.0\nattitude = 2.0\nvfr_hud = 1.0\ngps = 1.0\n\
         sys_status = 0.5\nbattery = 0.5\nekf = 1.0\n\
         [logging]\ndir = \"{}\"\n",
        moos.display(),
        dir.display()
    );
    let raw = backseat::config::RawConfig::from_toml(&toml).unwrap();
    let mut config = raw.validate_in(&dir).unwrap();
    config.moos.mode = backseat::config::MoosMode::Off;
    let deploy = ["DEPLOY=true", "MOOS_MANUAL_OVERRIDE=false"]
        .iter()
        .map(|p| backseat::sim::Poke::parse(p, backseat::sim::PokeWhen::Deploy).unwrap())
        .collect();
    let spec = backseat::service::daemon::DaemonSpec {
        config,
        clock: backseat::service::daemon::DaemonClock::Simulated {
            start_epoch: 1.7e9,
            warp,
        },
        helm: backseat::cli::sim_helm(),
        seed: 1,
        stop: backseat::sim::StopRule {
            until: None,
            duration: Some(Duration::from_secs(duration_s)),
            on_mission_end: true,
            linger: Duration::from_secs(2),
        },
        deploy,
        pokes: Vec::new(),
        twins: None,
        notifier: Arc::new(backseat::service::notify::Notifier::disabled()),
        on_bound: None,
    };
    let rt = tokio::runtime::Builder::new_multi_thread()
        .worker_threads(2)
        .enable_all()
        .build()
        .unwrap();
    let report = rt
        .block_on(backseat::service::daemon::run(spec, std::future::pending()))
        .expect("the daemon runs");
    let outcome = report.outcome.expect("the app loop ended");
    let alog = report
        .logs
        .iter()
        .find(|p| p.extension().is_some_and(|e| e == "alog"))
        .expect("an alog");
    let text = std::fs::read_to_string(alog).unwrap();
    let recs: Vec<_> = text.lines().filter_map(parse_record).collect();
    let lines = peer.drain().to_vec();
    let _ = std::fs::remove_dir_all(&dir);
    Some(Mission {
        recs,
        lines,
        stop_reason: outcome.stop_reason,
    })
}

#[test]
fn the_pymavlink_rover_is_taken_over_and_drives_s1_alpha() {
    let Some(m) = peer_mission("mavlink s1_alpha peer", &[], 700) else {
        return;
    };
    assert_eq!(m.stop_reason, "mission ended");
    let (recs, lines) = (&m.recs, &m.lines);
    assert!(m.has("MISSION", "complete"));
    assert!(m.has("MAVLINK_COMMAND", "set mode GUIDED accepted"));
    assert!(m.has("MAVLINK_COMMAND", "arm accepted"));
    assert!(m.has("BACKSEAT_STATE", "COMMAND"));
    assert!(m.has("MAVLINK_STREAMS", "accepted 7"));
    assert!(
        lines.iter().any(|l| l == "MODE 15 ARMED 1"),
        "never GUIDED and armed"
    );
    let targets = lines.iter().filter(|l| l.starts_with("TARGET")).count();
    assert!(targets > 200, "{targets} targets followed");

    // Every NAV_X/NAV_Y pair the adapter posted is one of the rover's own grid positions
    // (the alog keeps 5 decimals; positions are 0.4 m apart along the track at 2 m/s
    // and 5 Hz, so a conversion error of more than 0.1 m would find no partner).
    let sent: Vec<(f64, f64)> = lines
        .iter()
        .filter(|l| l.starts_with("POS "))
        .map(|l| {
            let f: Vec<&str> = l.split_whitespace().collect();
            (f[3].parse::<f64>().unwrap(), f[4].parse::<f64>().unwrap())
        })
        .collect();
    let num = |r: &backseat::alog::AlogRecord| r.value.parse::<f64>().unwrap();
    let mut matched = 0;
    let mut worst: f64 = 0.0;
    for (i, r) in recs.iter().enumerate() {
        if r.var != "NAV_X" {
            continue;
        }
        let Some(y) = recs[i..(i + 3).min(recs.len())]
            .iter()
            .find(|n| n.var == "NAV_Y" && n.time == r.time)
            .map(num)
        else {
            continue;
        };
        let x = num(r);
        let d = sent
            .iter()
            .map(|(px, py)| (x - px).hypot(y - py))
            .fold(f64::INFINITY, f64::min);
        matched += 1;
        worst = worst.max(d);
    }
    assert!(
        matched > 500,
        "{matched} NAV_X/NAV_Y of {} positions",
        sent.len()
    );
    assert!(
        worst < 0.1,
        "a NAV_X/NAV_Y is {worst:.3} m from every rover position"
    );
    println!("s1_alpha via pymavlink: {targets} targets, {matched} positions, worst {worst:.4} m");
}

#[test]
fn a_pilot_switching_to_hold_mid_mission_drops_the_backseat_to_listen() {
    // At the rover's t = 80 s (mid-way along the first leg) the pilot flips to HOLD (4).
    let Some(m) = peer_mission("mavlink pilot mid-mission", &["--pilot", "80:4"], 140) else {
        return;
    };
    assert_ne!(m.stop_reason, "mission ended");
    assert!(!m.has("MISSION", "complete"));
    let c = m.find(0, "BACKSEAT_STATE", "COMMAND").expect("COMMAND");
    let hold = m.find(c, "MAVLINK_MODE", "HOLD").expect("the pilot's HOLD");
    let listen = m.find(c, "BACKSEAT_STATE", "LISTEN").expect("LISTEN");
    let dt = m.recs[listen].time - m.recs[hold].time;
    assert!(
        (0.0..0.5).contains(&dt),
        "LISTEN {dt} s after the HOLD heartbeat"
    );
    assert!(
        m.find(c, "FRONTSEAT_STATE", "IDLE,pilot switched to HOLD")
            .is_some(),
        "the why is posted"
    );
    assert!(m.find(listen, "BACKSEAT_SETPOINT", "stop").is_some());
    assert!(
        m.find(listen, "BACKSEAT_STATE", "COMMAND").is_none(),
        "the back seat took control back from the pilot"
    );
    // The rover heard at most one target (in flight) once its heartbeat told HOLD.
    let i = m
        .lines
        .iter()
        .position(|l| l == "HB 4 1")
        .expect("the peer's HOLD heartbeat");
    let after: Vec<&String> = m.lines[i..]
        .iter()
        .filter(|l| l.starts_with("TARGET") || l.starts_with("IGNORED"))
        .collect();
    assert!(after.len() <= 1, "targets after HOLD: {after:?}");
}

#[test]
fn heartbeat_loss_mid_mission_and_recovery() {
    // From the rover's t = 80 s, 60 vehicle seconds (6 s wall at warp 10, twice the
    // driver's 3 s heartbeat timeout) of radio silence both ways.
    let Some(m) = peer_mission("mavlink outage mid-mission", &["--silent", "80:60"], 900) else {
        return;
    };
    let c = m.find(0, "BACKSEAT_STATE", "COMMAND").expect("COMMAND");
    let lost = m
        .find(c, "MAVLINK_LINK", "lost")
        .expect("MAVLINK_LINK=lost");
    // Navigation went stale first (5 s) and the back seat left COMMAND for it.
    let left = (c..m.recs.len())
        .find(|&i| m.recs[i].var == "BACKSEAT_STATE" && m.recs[i].value != "COMMAND")
        .expect("left COMMAND");
    assert!(left < lost, "left COMMAND only after the heartbeat loss");
    assert!(
        m.find(c, "AUTOPILOT_STALE", "").is_some(),
        "nav stale posted"
    );
    assert!(m.find(lost, "FRONTSEAT_STATE", "NOT_CONNECTED").is_some());
    let up = m.find(lost, "MAVLINK_LINK", "up").expect("MAVLINK_LINK=up");
    let back = m
        .find(up, "BACKSEAT_STATE", "COMMAND")
        .expect("COMMAND again");
    assert!(m.find(up, "MAVLINK_STREAMS", "accepted 7").is_some());
    // Only stops were commanded while out of COMMAND.
    for r in &m.recs[left..back] {
        if r.var == "BACKSEAT_SETPOINT" {
            assert_eq!(r.value, "stop", "{r:?}");
        }
    }
    // The rover stopped itself (GUID_TIMEOUT) during the outage and followed again after.
    let s = m
        .lines
        .iter()
        .position(|l| l.starts_with("SILENT"))
        .unwrap();
    let e = m
        .lines
        .iter()
        .position(|l| l.starts_with("RESUMED"))
        .unwrap();
    assert!(
        m.lines[s..e].iter().any(|l| l.starts_with("TIMEOUT")),
        "no guided timeout during the outage"
    );
    assert!(m.lines[e..].iter().any(|l| l.starts_with("TARGET")));
    assert!(m.has("MISSION", "complete"), "the mission did not resume");
    assert_eq!(m.stop_reason, "mission ended");
}
