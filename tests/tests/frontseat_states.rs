//! The §1c state machine end to end with a vendor front seat (issue 14; platforms spec
//! §1a–§1c): the whole daemon runs s1_alpha on simulated time with the Heron's or the
//! Bluefin's twin and real driver, and a scenario flips the twin's [`TwinControl`] or
//! pokes the bus (over the daemon's MOOS server) mid-mission. Each step asserts what went
//! out on the wire — commands stop when the cause appears and nothing but a stop goes out
//! while it lasts, and commands resume when it clears, without a restart — and afterwards
//! the `BACKSEAT_STATE` posts in the alog show the transitions of the table:
//!
//! * Heron: control revoked (the RC transmitter drives: COMMAND → LISTEN), nav loss
//!   (→ FS_ERROR:FS_NOT_PROVIDING_DATA → STANDBY → LISTEN → COMMAND), link loss and
//!   reconnection (→ FS_ERROR:FS_NOT_CONNECTED → ...), helm PARK (manual override:
//!   → HELM_ERROR:HELM_PARK → STANDBY ...), all-stop (DEPLOY=false: the helm's
//!   `IVPHELM_ALLSTOP` stops the thrusters while the state stays COMMAND);
//! * Bluefin: control revoked (no `$BPRMB` at all while not granted), the vehicle
//!   ignoring commands (no `$BFACK`: demerits → FS_ERROR:FS_IGNORING_COMMANDS, the
//!   heartbeat says failed) and recovering when it acknowledges again (Goby's gap), link
//!   loss with the handshake repeated on reconnection;
//! * Iver: parking (the mode table: COMMAND → LISTEN, no `$OMS` at all), unplugging and
//!   replugging the serial line (a new pty on the same path);
//! * BlueBoat: RC mixing selected (IN_CONTROL), frames without nav, no frames at all
//!   (NOT_CONNECTED), each with all-stop frames while it lasts.
//!
//! Skips with a message where `../shared/fixtures` is absent.

use std::future::Future;
use std::net::SocketAddr;
use std::path::Path;
use std::sync::Arc;
use std::time::Duration;

use backseat::alog::parse_record;
use backseat::config::{MoosMode, RawConfig};
use backseat::moos::tools::{poke, Assignment};
use backseat::platform::frontseat::{blueboat_setup, bluefin_setup, heron_setup, iver_setup};
use backseat::service::daemon::{self, DaemonClock, DaemonSpec, TwinSetup};
use backseat::sim::{Poke, PokeWhen, StopRule};
use backseat_drivers::frontseat::blueboat::BlueBoatConfig;
use backseat_drivers::frontseat::bluefin::BluefinConfig;
use backseat_drivers::frontseat::control::TwinControl;
use backseat_drivers::frontseat::heron::HeronConfig;
use backseat_drivers::frontseat::iver::IverConfig;
use backseat_e2e::shared_dir;
use backseat_protocols::frontseat::broker::Frame;
use tokio::sync::oneshot;

const WARP: f64 = 10.0;
/// Generous wall-clock bound of any one wait (a loaded machine).
const WAIT: Duration = Duration::from_secs(60);

/// Run s1_alpha on the daemon with `twins`, serving MOOS on 127.0.0.1, while
/// `scenario(addr)` runs; the daemon stops when the scenario ends. The
/// `BACKSEAT_STATE` posts of the run, in order.
fn run<F, Fut>(shared: &Path, what: &str, twins: TwinSetup, scenario: F) -> Vec<String>
where
    F: FnOnce(SocketAddr) -> Fut + Send + 'static,
    Fut: Future<Output = ()> + Send + 'static,
{
    let out = std::env::temp_dir().join(format!("backseat-states-{what}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&out);
    let mut raw = RawConfig::default();
    raw.mission.moos = Some(shared.join("fixtures/missions/s1_alpha/alpha.moos"));
    raw.logging.dir = Some(out.display().to_string());
    let mut config = raw.validate().expect("config");
    config.moos.mode = MoosMode::Serve(SocketAddr::from(([127, 0, 0, 1], 0)));
    let deploy = ["DEPLOY=true", "MOOS_MANUAL_OVERRIDE=false"]
        .iter()
        .map(|p| Poke::parse(p, PokeWhen::Deploy).unwrap())
        .collect();
    let (addr_tx, addr_rx) = oneshot::channel();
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
            duration: Some(Duration::from_secs(3000)),
            on_mission_end: false,
            linger: Duration::ZERO,
        },
        deploy,
        pokes: Vec::new(),
        twins: Some(twins),
        notifier: Arc::new(backseat::service::notify::Notifier::disabled()),
        on_bound: Some(Box::new(move |a| {
            let _ = addr_tx.send(a);
        })),
    };
    let rt = tokio::runtime::Builder::new_multi_thread()
        .worker_threads(2)
        .enable_all()
        .build()
        .unwrap();
    let report = rt.block_on(async move {
        let (done_tx, done_rx) = oneshot::channel::<()>();
        let sc = tokio::spawn(async move {
            let addr = addr_rx.await.expect("the MOOS server is bound");
            scenario(addr).await;
            let _ = done_tx.send(());
        });
        let report = daemon::run(spec, async move {
            let _ = done_rx.await;
        })
        .await
        .expect("the daemon runs");
        // A failed step panics the scenario: report that, not a missing state.
        sc.await.expect("the scenario");
        report
    });
    let states: Vec<String> = report
        .logs
        .iter()
        .filter(|p| p.extension().is_some_and(|e| e == "alog"))
        .flat_map(|p| {
            std::fs::read_to_string(p)
                .unwrap()
                .lines()
                .filter_map(parse_record)
                .filter(|r| r.var == "BACKSEAT_STATE")
                .map(|r| r.value)
                .collect::<Vec<_>>()
        })
        .collect();
    let _ = std::fs::remove_dir_all(&out);
    println!("BACKSEAT_STATE: {states:?}");
    states
}

/// `want` appears in `states` in this order (not necessarily adjacent).
fn assert_in_order(states: &[String], want: &[&str]) {
    let mut it = states.iter();
    for w in want {
        assert!(
            it.any(|s| s == w),
            "BACKSEAT_STATE never went to {w} in order {want:?}: {states:?}"
        );
    }
}

async fn set(addr: SocketAddr, assign: &str) {
    let a = Assignment::parse(assign).unwrap();
    let r = poke(&addr.to_string(), &[a], Duration::from_secs(5))
        .await
        .expect("poke");
    assert!(r.iter().all(|p| p.accepted), "{assign}: {r:?}");
}

/// The fields of `$KEY,...*hh` after the key, if `line` is a `key` sentence.
fn fields<'a>(line: &'a str, key: &str) -> Option<Vec<&'a str>> {
    let body = line.strip_prefix('$')?;
    let body = body.split_once('*').map_or(body, |(b, _)| b);
    let mut it = body.split(',');
    (it.next()? == key).then(|| it.collect())
}

// ---------- Heron ----------

/// A `$PYDIR` with any thrust.
fn pydir_moving(line: &str) -> bool {
    fields(line, "PYDIR").is_some_and(|f| {
        f.iter()
            .take(2)
            .any(|v| v.parse::<f64>().is_ok_and(|x| x != 0.0))
    })
}

fn pydir_stop(line: &str) -> bool {
    fields(line, "PYDIR").is_some_and(|f| {
        f.len() >= 2
            && f[..2]
                .iter()
                .all(|v| v.parse::<f64>().is_ok_and(|x| x == 0.0))
    })
}

async fn wait_moving(c: &TwinControl, what: &str) {
    let m = c.mark();
    c.wait_for(m, WAIT, |l| l.iter().any(|s| pydir_moving(s)))
        .await
        .unwrap_or_else(|| panic!("{what}: the thrusters never moved"));
}

/// After the cause: a stop goes out, then `n` more PYDIRs (10 Hz: n/10 vehicle seconds),
/// every one a stop.
async fn assert_stopped(c: &TwinControl, m: usize, n: usize, what: &str) {
    let lines = c
        .wait_for(m, WAIT, |l| {
            l.iter()
                .position(|s| pydir_stop(s))
                .is_some_and(|i| l[i..].iter().filter(|s| s.starts_with("$PYDIR")).count() > n)
        })
        .await
        .unwrap_or_else(|| panic!("{what}: no stop, or no PYDIR after it"));
    let first = lines.iter().position(|s| pydir_stop(s)).unwrap();
    let moving: Vec<&String> = lines[first..].iter().filter(|s| pydir_moving(s)).collect();
    assert!(
        moving.is_empty(),
        "{what}: thrust after the stop: {moving:?}"
    );
}

/// The Heron through every cause (the link-down window is the one timed wait: no lines
/// can arrive to count).
#[test]
fn heron_leaves_command_for_each_cause_and_comes_back() {
    let Some(shared) = shared_dir("heron state machine") else {
        return;
    };
    let c = TwinControl::default();
    let sc = c.clone();
    let states = run(
        &shared,
        "heron",
        heron_setup(c, HeronConfig::default()),
        move |addr| async move {
            let c = sc;
            wait_moving(&c, "start").await;

            // Control revoked mid-mission: the RC transmitter drives.
            let m = c.mark();
            c.set_control(false);
            assert_stopped(&c, m, 30, "control revoked").await;
            c.set_control(true);
            wait_moving(&c, "control back").await;

            // Nav loss: the Heron stops sending nav.
            let m = c.mark();
            c.set_nav(false);
            assert_stopped(&c, m, 40, "nav lost").await;
            c.set_nav(true);
            wait_moving(&c, "nav back").await;

            // Link loss and reconnection.
            let before = c.connections();
            c.set_link(false);
            // Down for five vehicle seconds (half a second of wall time).
            tokio::time::sleep(Duration::from_millis(500)).await;
            c.set_link(true);
            let m = c.mark();
            c.wait_for(m, WAIT, |l| l.iter().any(|s| pydir_moving(s)))
                .await
                .expect("thrust after the reconnection");
            assert_eq!(c.connections(), before + 1, "one reconnection");

            // Helm PARK (manual override), then DRIVE again.
            let m = c.mark();
            set(addr, "MOOS_MANUAL_OVERRIDE:=true").await;
            assert_stopped(&c, m, 30, "helm parked").await;
            set(addr, "MOOS_MANUAL_OVERRIDE:=false").await;
            wait_moving(&c, "helm driving").await;

            // All-stop: nothing to do while DEPLOY is false.
            let m = c.mark();
            set(addr, "DEPLOY:=false").await;
            assert_stopped(&c, m, 30, "all-stop").await;
            set(addr, "DEPLOY:=true").await;
            wait_moving(&c, "deployed again").await;
        },
    );
    assert_in_order(
        &states,
        &[
            "STANDBY",
            "LISTEN",
            "COMMAND",
            // control revoked
            "LISTEN",
            "COMMAND",
            // nav lost
            "FS_ERROR:FS_NOT_PROVIDING_DATA",
            "STANDBY",
            "LISTEN",
            "COMMAND",
            // link lost
            "FS_ERROR:FS_NOT_CONNECTED",
            "STANDBY",
            "LISTEN",
            "COMMAND",
            // helm parked
            "HELM_ERROR:HELM_PARK",
            "STANDBY",
            "LISTEN",
            "COMMAND",
        ],
    );
    // The all-stop is not a state change: COMMAND is the last state before the stop.
    assert_eq!(
        states.last().map(String::as_str),
        Some("STOPPED"),
        "{states:?}"
    );
    assert_eq!(
        states.get(states.len().wrapping_sub(2)).map(String::as_str),
        Some("COMMAND"),
        "{states:?}"
    );
}

// ---------- Bluefin ----------

/// A `$BPRMB` with a speed (not the stop `0,0,2,0,0,1`).
fn rmb_moving(line: &str) -> bool {
    fields(line, "BPRMB").is_some_and(|f| {
        f.get(4)
            .and_then(|v| v.parse::<f64>().ok())
            .is_some_and(|s| s > 0.0)
    })
}

fn bpsts(line: &str) -> Option<String> {
    fields(line, "BPSTS").and_then(|f| f.get(1).map(|s| s.to_string()))
}

async fn wait_rmb_moving(c: &TwinControl, what: &str) {
    let m = c.mark();
    c.wait_for(m, WAIT, |l| l.iter().any(|s| rmb_moving(s)))
        .await
        .unwrap_or_else(|| panic!("{what}: no course command"));
}

/// `n` heartbeats after `m` (n vehicle seconds); no course command after the second.
async fn assert_no_course(c: &TwinControl, m: usize, n: usize, what: &str) {
    let lines = c
        .wait_for(m, WAIT, |l| {
            l.iter().filter(|s| bpsts(s).is_some()).count() >= n
        })
        .await
        .unwrap_or_else(|| panic!("{what}: no heartbeats"));
    let second = lines
        .iter()
        .enumerate()
        .filter(|(_, s)| bpsts(s).is_some())
        .nth(1)
        .map(|(i, _)| i)
        .unwrap();
    let moving: Vec<&String> = lines[second..].iter().filter(|s| rmb_moving(s)).collect();
    assert!(moving.is_empty(), "{what}: course commands: {moving:?}");
}

#[test]
fn bluefin_stops_commanding_when_revoked_or_ignored_and_recovers() {
    let Some(shared) = shared_dir("bluefin state machine") else {
        return;
    };
    let c = TwinControl::default();
    let sc = c.clone();
    let states = run(
        &shared,
        "bluefin",
        bluefin_setup(c, BluefinConfig::default()),
        move |_addr| async move {
            let c = sc;
            wait_rmb_moving(&c, "start").await;

            // Control revoked: not one course command until it is granted again.
            let m = c.mark();
            c.set_control(false);
            assert_no_course(&c, m, 5, "control revoked").await;
            c.set_control(true);
            wait_rmb_moving(&c, "control back").await;

            // The vehicle ignores us: after more than three give-ups the heartbeat says
            // failed and the course commands stop; they come back once it acknowledges.
            let m = c.mark();
            c.set_acting(false);
            let lines = c
                .wait_for(m, WAIT, |l| {
                    l.iter().any(|s| bpsts(s).as_deref() == Some("0"))
                })
                .await
                .expect("the heartbeat never said failed");
            let failed_at = lines
                .iter()
                .position(|s| bpsts(s).as_deref() == Some("0"))
                .unwrap();
            let m2 = m + failed_at + 1;
            c.set_acting(true);
            c.wait_for(m2, WAIT, |l| l.iter().any(|s| rmb_moving(s)))
                .await
                .expect("no course command after the vehicle acknowledged again");
            // The heartbeat says OK again (a failed one queued before the ACK may go
            // out first).
            c.wait_for(m2, WAIT, |l| {
                l.iter().any(|s| bpsts(s).as_deref() == Some("1"))
            })
            .await
            .expect("the heartbeat never said OK again");

            // Link loss: the handshake again on the new connection, then courses.
            let before = c.connections();
            c.set_link(false);
            tokio::time::sleep(Duration::from_millis(500)).await;
            c.set_link(true);
            let m = c.mark();
            let lines = c
                .wait_for(m, WAIT, |l| l.iter().any(|s| rmb_moving(s)))
                .await
                .expect("courses after the reconnection");
            assert_eq!(c.connections(), before + 1);
            assert!(lines[0].starts_with("$BPLOG,ACK,ON"), "{lines:?}");
        },
    );
    assert_in_order(
        &states,
        &[
            "COMMAND",
            // revoked
            "LISTEN",
            "COMMAND",
            // ignored
            "FS_ERROR:FS_IGNORING_COMMANDS",
            "STANDBY",
            "LISTEN",
            "COMMAND",
            // link lost
            "FS_ERROR:FS_NOT_CONNECTED",
            "STANDBY",
            "LISTEN",
            "COMMAND",
        ],
    );
}

// ---------- Iver ----------

/// An `$OMS` with a speed.
fn oms_moving(line: &str) -> bool {
    fields(line, "OMS").is_some_and(|f| {
        f.get(3)
            .and_then(|v| v.parse::<f64>().ok())
            .is_some_and(|s| s > 0.0)
    })
}

async fn wait_oms_moving(c: &TwinControl, what: &str) {
    let m = c.mark();
    c.wait_for(m, WAIT, |l| l.iter().any(|s| oms_moving(s)))
        .await
        .unwrap_or_else(|| panic!("{what}: no $OMS course"));
}

#[test]
fn iver_stops_commanding_in_parking_and_after_unplugging_and_recovers() {
    let Some(shared) = shared_dir("iver state machine") else {
        return;
    };
    let c = TwinControl::default();
    let sc = c.clone();
    let states = run(
        &shared,
        "iver",
        iver_setup(c, IverConfig::default()),
        move |_addr| async move {
            let c = sc;
            wait_oms_moving(&c, "start").await;

            // Parking: not one course after the next request, until Remote Helm is back.
            let m = c.mark();
            c.set_control(false);
            let lines = c
                .wait_for(m, WAIT, |l| {
                    l.iter().filter(|s| s.starts_with("$OSD")).count() >= 20
                })
                .await
                .expect("requests while parked");
            let second = lines
                .iter()
                .enumerate()
                .filter(|(_, s)| s.starts_with("$OSD"))
                .nth(1)
                .map(|(i, _)| i)
                .unwrap();
            let moving: Vec<&String> = lines[second..].iter().filter(|s| oms_moving(s)).collect();
            assert!(moving.is_empty(), "courses while parked: {moving:?}");
            c.set_control(true);
            wait_oms_moving(&c, "Remote Helm back").await;

            // Unplugged: a new pty on the same path, the driver reopens it.
            let before = c.connections();
            c.set_link(false);
            tokio::time::sleep(Duration::from_millis(500)).await;
            c.set_link(true);
            wait_oms_moving(&c, "plugged back").await;
            assert_eq!(c.connections(), before + 1);
        },
    );
    assert_in_order(
        &states,
        &[
            "COMMAND",
            // parked
            "LISTEN",
            "COMMAND",
            // unplugged
            "FS_ERROR:FS_NOT_CONNECTED",
            "STANDBY",
            "LISTEN",
            "COMMAND",
        ],
    );
}

// ---------- BlueBoat ----------

fn frame_thrust(line: &str) -> Option<(f64, f64, f64)> {
    let f = Frame::decode(line.as_bytes()).ok()?;
    Some((
        f.get_f64("DESIRED_THRUST_L")?,
        f.get_f64("DESIRED_THRUST_R")?,
        f.get_f64("ALL_STOP")?,
    ))
}

fn frame_moving(line: &str) -> bool {
    frame_thrust(line).is_some_and(|(l, r, _)| l != 0.0 || r != 0.0)
}

fn frame_stop(line: &str) -> bool {
    frame_thrust(line).is_some_and(|(l, r, s)| l == 0.0 && r == 0.0 && s == 1.0)
}

async fn wait_frame_moving(c: &TwinControl, what: &str) {
    let m = c.mark();
    c.wait_for(m, WAIT, |l| l.iter().any(|s| frame_moving(s)))
        .await
        .unwrap_or_else(|| panic!("{what}: no thrust"));
}

/// An all-stop frame, then `n` more frames (10 Hz), every one an all-stop.
async fn assert_frames_stopped(c: &TwinControl, m: usize, n: usize, what: &str) {
    let lines = c
        .wait_for(m, WAIT, |l| {
            l.iter()
                .position(|s| frame_stop(s))
                .is_some_and(|i| l.len() - i > n)
        })
        .await
        .unwrap_or_else(|| panic!("{what}: no all-stop"));
    let first = lines.iter().position(|s| frame_stop(s)).unwrap();
    let moving: Vec<&String> = lines[first..].iter().filter(|s| frame_moving(s)).collect();
    assert!(
        moving.is_empty(),
        "{what}: thrust after the all-stop: {moving:?}"
    );
}

#[test]
fn blueboat_stops_on_rc_mixing_nav_loss_and_link_loss_and_recovers() {
    let Some(shared) = shared_dir("blueboat state machine") else {
        return;
    };
    let c = TwinControl::default();
    let sc = c.clone();
    let states = run(
        &shared,
        "blueboat",
        blueboat_setup(c, BlueBoatConfig::default()),
        move |_addr| async move {
            let c = sc;
            wait_frame_moving(&c, "start").await;

            // RC mixing selected on the boat.
            let m = c.mark();
            c.set_control(false);
            assert_frames_stopped(&c, m, 30, "RC mixing").await;
            c.set_control(true);
            wait_frame_moving(&c, "RC mixing off").await;

            // Frames without nav.
            let m = c.mark();
            c.set_nav(false);
            assert_frames_stopped(&c, m, 40, "nav lost").await;
            c.set_nav(true);
            wait_frame_moving(&c, "nav back").await;

            // No frames either way.
            c.set_link(false);
            tokio::time::sleep(Duration::from_millis(500)).await;
            c.set_link(true);
            let m = c.mark();
            // Thrust comes back once the state machine has gone round to COMMAND again
            // (the order of states is checked below). Whether a stop frame reaches the
            // twin first depends on how the driver's 10 ms tick falls against that
            // round trip, so it is not asserted.
            c.wait_for(m, WAIT, |l| l.iter().any(|s| frame_moving(s)))
                .await
                .expect("thrust after the link came back");
        },
    );
    assert_in_order(
        &states,
        &[
            "COMMAND",
            // RC mixing
            "LISTEN",
            "COMMAND",
            // nav lost
            "FS_ERROR:FS_NOT_PROVIDING_DATA",
            "STANDBY",
            "LISTEN",
            "COMMAND",
            // link lost
            "FS_ERROR:FS_NOT_CONNECTED",
            "STANDBY",
            "LISTEN",
            "COMMAND",
        ],
    );
}
