//! The vendor front-seat drivers against independent peers (issue 14; platforms spec §1a,
//! §1b, §1c): `tests/peers/fake_heron.py` and `tests/peers/fake_bluefin.py`, fake
//! vehicles written in Python from the spec's tables (not from our codecs or twins), each
//! a TCP server on 127.0.0.1 with its own kinematic vehicle.
//!
//! The whole daemon runs the unmodified s1_alpha mission on simulated time at warp 10
//! with the real driver connected to the peer (the peer runs its vehicle at the same
//! warp). Each test checks that
//! * the mission completes (`MISSION=complete`) with the survey points passed in order —
//!   judged on the **peer's** own track, so it is our commands that steered its vehicle;
//! * every NAV_LAT/NAV_LONG, NAV_HEADING and NAV_SPEED the daemon posted is a value the
//!   peer sent (within the alog's 5 decimals and the sentences' resolution);
//! * what went out on the wire: the Heron got checksummed `$PYDIR` at 10 Hz and a stop
//!   at the end; the Bluefin got `$BPLOG,ACK,ON` first, the nav subscriptions, a 1 s
//!   `$BPSTS` heartbeat, no `$BPRMB` before its grant and a zero-speed `$BPRMB` at the end.
//!
//! Skips with a message where the peer venv or `../shared/fixtures` is absent.

use std::collections::BTreeMap;
use std::io::{BufRead, BufReader};
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::sync::Arc;
use std::time::Duration;

use backseat::alog::{parse_record, AlogRecord};
use backseat::config::{MoosMode, RawConfig};
use backseat::geodesy::Geodesy;
use backseat::service::daemon::{self, DaemonClock, DaemonReport, DaemonSpec, TwinPlatform};
use backseat::sim::{Poke, PokeWhen, StopRule};
use backseat_drivers::frontseat::bluefin::{BluefinConfig, BluefinDriver};
use backseat_drivers::frontseat::heron::{HeronConfig, HeronDriver};
use backseat_drivers::Driver;
use backseat_e2e::{peer_python, peers_dir, shared_dir};

const WARP: f64 = 10.0;
const LAT_ORIGIN: f64 = 43.8253;
const LON_ORIGIN: f64 = -70.3304;
/// The s1_alpha survey points, in order, and the return point.
const SURVEY: [(f64, f64); 5] = [
    (60.0, -40.0),
    (60.0, -160.0),
    (150.0, -160.0),
    (180.0, -100.0),
    (150.0, -40.0),
];

/// One line of a peer's log: `t=...` and `key=value` pairs.
type Entry = BTreeMap<String, String>;

fn num(e: &Entry, k: &str) -> f64 {
    e.get(k)
        .and_then(|v| v.parse().ok())
        .unwrap_or_else(|| panic!("{k} in {e:?}"))
}

/// A running peer process.
struct PeerProc {
    child: Child,
    port: u16,
    log: PathBuf,
}

impl PeerProc {
    fn spawn(python: &Path, script: &str, dir: &Path, start: (f64, f64)) -> PeerProc {
        let log = dir.join(format!("{script}.log"));
        let mut child = Command::new(python)
            .arg("-B") // no __pycache__ in the checkout
            .arg(peers_dir().join(script))
            .args(["--port", "0", "--warp", &WARP.to_string()])
            .args(["--lat", &start.0.to_string(), "--lon", &start.1.to_string()])
            .args(["--heading", "180"])
            .arg("--log")
            .arg(&log)
            .stdin(Stdio::piped())
            .stdout(Stdio::piped())
            .spawn()
            .expect("the peer starts");
        let mut first = String::new();
        BufReader::new(child.stdout.take().unwrap())
            .read_line(&mut first)
            .unwrap();
        let port = first
            .trim()
            .strip_prefix("LISTENING ")
            .and_then(|p| p.parse().ok())
            .unwrap_or_else(|| panic!("peer said {first:?}"));
        PeerProc { child, port, log }
    }

    /// Close its stdin (it ends), wait, and read its log.
    fn finish(mut self) -> Vec<Entry> {
        drop(self.child.stdin.take());
        let st = self.child.wait().unwrap();
        assert!(st.success(), "peer exit {st}");
        std::fs::read_to_string(&self.log)
            .unwrap()
            .lines()
            .map(|l| {
                l.split(' ')
                    .filter_map(|kv| kv.split_once('='))
                    .map(|(k, v)| (k.to_string(), v.to_string()))
                    .collect()
            })
            .collect()
    }
}

impl Drop for PeerProc {
    fn drop(&mut self) {
        drop(self.child.stdin.take());
        let _ = self.child.wait();
    }
}

/// Run s1_alpha on the daemon with `driver` (connected to a peer) as the platform.
fn run_mission(shared: &Path, out: &Path, driver: Arc<dyn Driver>, name: &str) -> DaemonReport {
    let mut raw = RawConfig::default();
    raw.mission.moos = Some(shared.join("fixtures/missions/s1_alpha/alpha.moos"));
    raw.logging.dir = Some(out.display().to_string());
    let mut config = raw.validate().expect("config");
    config.moos.mode = MoosMode::Off;
    let deploy = ["DEPLOY=true", "MOOS_MANUAL_OVERRIDE=false"]
        .iter()
        .map(|p| Poke::parse(p, PokeWhen::Deploy).unwrap())
        .collect();
    let name = name.to_string();
    let spec = DaemonSpec {
        config,
        clock: DaemonClock::Simulated {
            start_epoch: 1.7e9,
            warp: WARP,
        },
        helm: backseat::cli::sim_helm(),
        seed: 1,
        stop: StopRule {
            until: None,
            duration: Some(Duration::from_secs(900)),
            on_mission_end: true,
            linger: Duration::from_secs(5),
        },
        deploy,
        pokes: Vec::new(),
        // The simulated world the daemon builds is not used: the peer has the vehicle.
        twins: Some(Box::new(move |_world, _ctx| {
            Ok(TwinPlatform {
                drivers: vec![(name, driver)],
                tasks: Vec::new(),
                guards: Vec::new(),
            })
        })),
        notifier: Arc::new(backseat::service::notify::Notifier::disabled()),
        on_bound: None,
    };
    let rt = tokio::runtime::Builder::new_multi_thread()
        .worker_threads(2)
        .enable_all()
        .build()
        .unwrap();
    rt.block_on(daemon::run(spec, std::future::pending()))
        .expect("the daemon runs")
}

/// The alog records of the run.
fn alog(report: &DaemonReport) -> Vec<AlogRecord> {
    let path = report
        .logs
        .iter()
        .find(|p| p.extension().is_some_and(|e| e == "alog"))
        .expect("an alog");
    std::fs::read_to_string(path)
        .unwrap()
        .lines()
        .filter_map(parse_record)
        .collect()
}

fn values(recs: &[AlogRecord], var: &str) -> Vec<f64> {
    recs.iter()
        .filter(|r| r.var == var)
        .filter_map(|r| r.as_f64())
        .collect()
}

/// The nearest of `sorted` to `v`.
fn nearest(sorted: &[f64], v: f64) -> f64 {
    let i = sorted.partition_point(|x| *x < v);
    let mut best = f64::INFINITY;
    for j in [i.saturating_sub(1), i] {
        if let Some(x) = sorted.get(j) {
            best = best.min((x - v).abs());
        }
    }
    best
}

/// Every posted value of `var` is within `tol` of one of the peer's `sent`.
fn assert_all_sent(recs: &[AlogRecord], var: &str, mut sent: Vec<f64>, tol: f64) {
    sent.sort_by(f64::total_cmp);
    let posted = values(recs, var);
    assert!(posted.len() > 100, "{var}: only {} posts", posted.len());
    let worst = posted
        .iter()
        .map(|v| nearest(&sent, *v))
        .fold(0.0, f64::max);
    assert!(
        worst <= tol,
        "{var}: a posted value is {worst} from everything the peer sent"
    );
}

/// The mission ended, and the peer's own track passed the survey points in order.
fn assert_mission_done(report: &DaemonReport, peer: &[Entry]) {
    let outcome = report.outcome.as_ref().expect("the app loop ran");
    assert_eq!(outcome.stop_reason, "mission ended");
    let v = &report.records[0];
    let (_, why) = v.ended.clone().expect("the mission ended");
    assert_eq!(why, "MISSION=complete");
    let survey: Vec<f64> = v
        .wpt_index
        .iter()
        .filter(|(_, b, _)| b == "waypt_survey")
        .map(|(_, _, i)| *i)
        .collect();
    assert_eq!(survey, [0.0, 1.0, 2.0, 3.0, 4.0]);
    let geo = Geodesy::new(LAT_ORIGIN, LON_ORIGIN).unwrap();
    let track: Vec<(f64, f64, f64)> = peer
        .iter()
        .filter(|e| e.get("sent").is_some_and(|s| s == "nav"))
        .map(|e| {
            let (x, y) = geo.latlon_to_local(num(e, "lat"), num(e, "lon"));
            (num(e, "t"), x, y)
        })
        .collect();
    let mut t_prev = 0.0;
    for (px, py) in SURVEY {
        let (t, d) = track
            .iter()
            .filter(|(t, _, _)| *t >= t_prev)
            .map(|(t, x, y)| (*t, ((x - px).powi(2) + (y - py).powi(2)).sqrt()))
            .min_by(|a, b| a.1.total_cmp(&b.1))
            .expect("a track");
        assert!(
            d <= 15.0,
            "the peer's vehicle came within {d:.1} m of ({px},{py})"
        );
        t_prev = t;
    }
    let (_, x, y) = *track.last().unwrap();
    let home = (x.powi(2) + (y + 20.0).powi(2)).sqrt();
    assert!(
        home <= 12.0,
        "the peer's vehicle ended {home:.1} m from (0,-20)"
    );
}

fn sent_nav(peer: &[Entry]) -> impl Iterator<Item = &Entry> {
    peer.iter()
        .filter(|e| e.get("sent").is_some_and(|s| s == "nav"))
}

fn received<'a>(peer: &'a [Entry], key: &'a str) -> impl Iterator<Item = &'a Entry> + 'a {
    peer.iter()
        .filter(move |e| e.get("rx").is_some_and(|s| s == key))
}

fn start() -> (f64, f64) {
    Geodesy::new(LAT_ORIGIN, LON_ORIGIN)
        .unwrap()
        .local_to_latlon(0.0, -20.0)
}

fn out_dir(what: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("backseat-peer-{what}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

#[test]
fn heron_driver_flies_s1_alpha_through_the_fake_heron() {
    let Some(shared) = shared_dir("heron peer") else {
        return;
    };
    let Some(python) = peer_python("heron peer") else {
        return;
    };
    let out = out_dir("heron");
    let peer = PeerProc::spawn(&python, "fake_heron.py", &out, start());
    let driver = HeronDriver::new(HeronConfig {
        link: format!("tcp:127.0.0.1:{}", peer.port),
        reconnect_initial: 0.2,
        reconnect_max: 1.0,
        ..HeronConfig::default()
    })
    .unwrap()
    .with_time_scale(WARP);
    let report = run_mission(&shared, &out, Arc::new(driver), "heron");
    let log = peer.finish();
    assert_mission_done(&report, &log);

    // NAV_* are what the Heron sent: position from the GPS (RMC, 5 decimals of minutes),
    // heading from CPNVG (heading_source = imu), speed from the RMC (knots, 3 decimals).
    let recs = alog(&report);
    let nav: Vec<&Entry> = sent_nav(&log).collect();
    assert_all_sent(
        &recs,
        "NAV_LAT",
        nav.iter().map(|e| num(e, "lat")).collect(),
        1.2e-5,
    );
    assert_all_sent(
        &recs,
        "NAV_LONG",
        nav.iter().map(|e| num(e, "lon")).collect(),
        1.2e-5,
    );
    assert_all_sent(
        &recs,
        "NAV_HEADING",
        nav.iter().map(|e| num(e, "heading")).collect(),
        1e-4,
    );
    let mut speeds: Vec<f64> = nav.iter().map(|e| num(e, "sog_mps")).collect();
    speeds.extend(nav.iter().map(|e| num(e, "ve").hypot(num(e, "vn"))));
    assert_all_sent(&recs, "NAV_SPEED", speeds, 1e-3);
    let volts: Vec<f64> = log
        .iter()
        .filter(|e| e.get("sent").is_some_and(|s| s == "CPRBS"))
        .map(|e| num(e, "volts"))
        .collect();
    let posted = values(&recs, "BATTERY_VOLTAGE");
    assert!(!posted.is_empty(), "no BATTERY_VOLTAGE");
    for v in posted {
        assert!(
            volts.iter().any(|s| (s - v).abs() < 1e-6),
            "BATTERY_VOLTAGE {v}"
        );
    }

    // The commands: every PYDIR checksummed and correct, about 10 Hz while driving, and
    // the thrusters stopped at the end.
    let end = log.last().unwrap();
    assert_eq!(end.get("event").map(String::as_str), Some("end"));
    assert_eq!(
        num(end, "bad_checksums"),
        0.0,
        "the Heron saw bad checksums"
    );
    let dirs: Vec<&Entry> = received(&log, "PYDIR").collect();
    assert!(dirs
        .iter()
        .all(|e| e.get("checksum").is_some_and(|c| c == "True")));
    let driving: Vec<&&Entry> = dirs
        .iter()
        .filter(|e| num(e, "left") != 0.0 || num(e, "right") != 0.0)
        .collect();
    let span = num(driving.last().unwrap(), "t") - num(driving[0], "t");
    let rate = driving.len() as f64 / span;
    assert!(span > 300.0, "drove for {span:.0} s");
    assert!((8.0..=12.5).contains(&rate), "PYDIR at {rate:.1} Hz");
    assert!(dirs
        .iter()
        .all(|e| (-100.0..=100.0).contains(&num(e, "left"))
            && (-100.0..=100.0).contains(&num(e, "right"))));
    let last = dirs.last().unwrap();
    assert_eq!(
        (num(last, "left"), num(last, "right")),
        (0.0, 0.0),
        "{last:?}"
    );
    let _ = std::fs::remove_dir_all(&out);
}

#[test]
fn bluefin_driver_flies_s1_alpha_through_the_fake_bluefin() {
    let Some(shared) = shared_dir("bluefin peer") else {
        return;
    };
    let Some(python) = peer_python("bluefin peer") else {
        return;
    };
    let out = out_dir("bluefin");
    let peer = PeerProc::spawn(&python, "fake_bluefin.py", &out, start());
    let driver = BluefinDriver::new(BluefinConfig {
        link: format!("tcp:127.0.0.1:{}", peer.port),
        extra_bplog: vec!["RBS".into()],
        reconnect_initial: 0.2,
        reconnect_max: 1.0,
        ..BluefinConfig::default()
    })
    .unwrap()
    .with_time_scale(WARP);
    let report = run_mission(&shared, &out, Arc::new(driver), "bluefin");
    let log = peer.finish();
    assert_mission_done(&report, &log);

    // NAV_* are what Huxley sent: BFNVG position (5 decimals of minutes) and heading
    // (2 decimals), BFNVR speed (√(vE²+vN²) of 3-decimal velocities).
    let recs = alog(&report);
    let nav: Vec<&Entry> = sent_nav(&log).collect();
    assert_all_sent(
        &recs,
        "NAV_LAT",
        nav.iter().map(|e| num(e, "lat")).collect(),
        1.2e-5,
    );
    assert_all_sent(
        &recs,
        "NAV_LONG",
        nav.iter().map(|e| num(e, "lon")).collect(),
        1.2e-5,
    );
    assert_all_sent(
        &recs,
        "NAV_HEADING",
        nav.iter().map(|e| num(e, "heading")).collect(),
        1e-4,
    );
    assert_all_sent(
        &recs,
        "NAV_SPEED",
        nav.iter().map(|e| num(e, "speed")).collect(),
        1e-4,
    );
    assert!(
        !values(&recs, "BATTERY_VOLTAGE").is_empty(),
        "no BATTERY_VOLTAGE"
    );

    // The handshake: ACK on first, then the subscriptions (NVG and NVR among them).
    let rx: Vec<&Entry> = log.iter().filter(|e| e.contains_key("rx")).collect();
    assert_eq!(rx[0].get("rx").map(String::as_str), Some("BPLOG"));
    assert_eq!(rx[0].get("fields").map(String::as_str), Some("ACK,ON"));
    for id in ["NVG", "NVR", "MIS", "MSC", "RBS"] {
        let want = format!("{id},ON");
        assert!(
            received(&log, "BPLOG").any(|e| e.get("fields") == Some(&want)),
            "no $BPLOG,{id},ON"
        );
    }
    // Nothing commanded before the grant; courses after it, and a stop at the end.
    let end = log.last().unwrap();
    assert_eq!(num(end, "bad_checksums"), 0.0);
    assert_eq!(num(end, "rmb_before_grant"), 0.0, "BPRMB before the grant");
    let rmbs: Vec<&Entry> = received(&log, "BPRMB").collect();
    assert!(rmbs.len() > 300, "{} BPRMB", rmbs.len());
    assert!(rmbs
        .iter()
        .all(|e| e.get("checksum").is_some_and(|c| c == "True")));
    let last = rmbs.last().unwrap();
    assert_eq!(
        num(last, "speed"),
        0.0,
        "the last BPRMB is not a stop: {last:?}"
    );
    // The heartbeat: one BPSTS a second (vehicle time), none more than 2.5 s apart.
    let sts: Vec<f64> = received(&log, "BPSTS").map(|e| num(e, "t")).collect();
    assert!(sts.len() > 300, "{} BPSTS", sts.len());
    let gap = sts.windows(2).map(|w| w[1] - w[0]).fold(0.0, f64::max);
    let rate = (sts.len() - 1) as f64 / (sts[sts.len() - 1] - sts[0]);
    assert!(gap <= 2.5, "BPSTS gap {gap:.1} s");
    assert!((0.8..=1.2).contains(&rate), "BPSTS at {rate:.2} Hz");
    assert!(
        received(&log, "BPSTS").all(|e| e
            .get("fields")
            .is_some_and(|f| f.split(',').nth(1) == Some("1"))),
        "a BPSTS reported a failure"
    );
    let _ = std::fs::remove_dir_all(&out);
}
