//! `backseat run` as a real process, as systemd runs it (issue: the gateway daemon): a
//! vehicle config on the sim platform with MOOS time warp, a notify socket of the test's
//! own standing in for systemd. It must say READY=1 once its sockets are bound, send
//! WATCHDOG=1 at half of WATCHDOG_USEC while the helm loop runs, change STATUS= on deploy,
//! complete the bundled mission, survive a panicking app (restarted, the others keep
//! going), stop the watchdog when the helm loop stalls, and on SIGTERM say STOPPING=1,
//! log zero commands and exit 0 within 2 s.

mod common;

use std::path::{Path, PathBuf};
use std::process::Command;
use std::time::{Duration, Instant};

use backseat::alog::parse_record;
use backseat::moos::tools::{poke, Assignment};
use common::daemon::Daemon;
use common::notify::Notes;
use common::watch::watch_for;
use tokio::net::UnixDatagram;

fn tmp(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("backseat-run-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

async fn poke_one(addr: &str, assign: &str) {
    let a = [Assignment::parse(assign).unwrap()];
    let r = poke(addr, &a, Duration::from_secs(5)).await.expect("poke");
    assert!(r.iter().all(|r| r.accepted), "{assign}: {r:?}");
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn run_serves_notifies_completes_survives_faults_and_stops_cleanly() {
    let dir = tmp("svc");
    let notify = dir.join("notify.sock");
    let notes = Notes::listen(UnixDatagram::bind(&notify).unwrap());
    let cfg = dir.join("vehicle.toml");
    let logs = dir.join("logs");
    std::fs::write(
        &cfg,
        format!(
            // Thresholds are in (warped) mission time: at warp 10, 5 s is half a second of
            // wall time, which a loaded test machine's scheduler can still meet.
            "[platform]\ntype = \"sim\"\nnav_stale_after = 5.0\ncommand_stale_after = 5.0\n\
             [moos]\nport = 0\ntime_warp = 10\n\
             [logging]\ndir = \"{}\"\n\
             [faults]\ntest_hooks = true\n",
            logs.display()
        ),
    )
    .unwrap();
    let mut d = Daemon::run(&cfg, &[], Some(&notify));

    let t_start = Instant::now();
    // READY once the sockets are bound, and STATUS= with the platform state.
    let ready = notes
        .until(t_start, Duration::from_secs(20), |s| s.contains("READY=1"))
        .await;
    assert!(ready.is_some(), "no READY=1: {:?}", notes.since(t_start));
    // The helm loop runs (parked): WATCHDOG=1 about every 0.5 s.
    let t = Instant::now();
    tokio::time::sleep(Duration::from_millis(2200)).await;
    let early = notes.since(t);
    let kicks = early.iter().filter(|s| s.contains("WATCHDOG=1")).count();
    assert!(
        (3..=6).contains(&kicks),
        "{kicks} watchdog kicks in 2.2 s: {early:?}"
    );

    // Deploy: STATUS= reaches COMMAND.
    poke_one(&d.moos, "DEPLOY=true").await;
    poke_one(&d.moos, "MOOS_MANUAL_OVERRIDE=false").await;
    let cmd = notes
        .until(t_start, Duration::from_secs(10), |s| {
            s.contains("STATUS=COMMAND") && s.contains("helm=DRIVE")
        })
        .await;
    assert!(
        cmd.is_some(),
        "no STATUS=COMMAND after deploy: {:?}",
        notes.since(t_start)
    );

    // A panicking app is reported and restarted; the helm (and its watchdog) keeps going.
    poke_one(&d.moos, "BACKSEAT_TEST_FAULT=panic:pNodeReporter").await;
    let restarted = watch_for(
        &d.moos,
        &["BACKSEAT_FAULT"],
        Duration::from_secs(15),
        |k, v| k == "BACKSEAT_FAULT" && v.contains("task=pNodeReporter,event=restarted"),
    )
    .await;
    assert!(restarted, "pNodeReporter was not restarted");

    // The bundled mission completes (400 s of mission time at warp 10).
    let done = watch_for(&d.moos, &["MISSION"], Duration::from_secs(120), |k, v| {
        k == "MISSION" && v.eq_ignore_ascii_case("complete")
    })
    .await;
    assert!(done, "the mission did not complete");

    // A stalled helm loop: no more WATCHDOG=1.
    poke_one(&d.moos, "BACKSEAT_TEST_FAULT=helm_stall").await;
    tokio::time::sleep(Duration::from_millis(700)).await;
    let t = Instant::now();
    tokio::time::sleep(Duration::from_millis(2500)).await;
    let stalled = notes.since(t);
    assert!(
        !stalled.iter().any(|s| s.contains("WATCHDOG=1")),
        "watchdog still kicked while the helm stalled: {stalled:?}"
    );

    // SIGTERM: STOPPING=1, exit 0 within 2 s.
    let t0 = Instant::now();
    let pid = d.child.id().to_string();
    assert!(Command::new("kill")
        .args(["-TERM", &pid])
        .status()
        .unwrap()
        .success());
    let stopping = notes
        .until(t0, Duration::from_secs(2), |s| s.contains("STOPPING=1"))
        .await;
    assert!(stopping.is_some(), "no STOPPING=1: {:?}", notes.since(t0));
    let status = loop {
        if let Some(s) = d.child.try_wait().unwrap() {
            break s;
        }
        assert!(
            t0.elapsed() < Duration::from_secs(2),
            "did not exit within 2 s"
        );
        std::thread::sleep(Duration::from_millis(20));
    };
    assert!(status.success(), "exit status {status:?}");
    assert!(t0.elapsed() < Duration::from_secs(2));

    // The log holds the whole run and ends with the stop.
    let files: Vec<PathBuf> = std::fs::read_dir(&logs)
        .unwrap()
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.extension().is_some_and(|e| e == "alog"))
        .collect();
    assert_eq!(files.len(), 1, "{files:?}");
    let text = std::fs::read_to_string(&files[0]).unwrap();
    let recs: Vec<_> = text.lines().filter_map(parse_record).collect();
    let setpoints: Vec<&str> = recs
        .iter()
        .filter(|r| r.var == "BACKSEAT_SETPOINT")
        .map(|r| r.value.as_str())
        .collect();
    assert!(
        setpoints.iter().any(|s| s.starts_with("thrust=")),
        "{setpoints:?}"
    );
    assert_eq!(setpoints.last(), Some(&"stop"), "{setpoints:?}");
    assert!(recs
        .iter()
        .any(|r| r.var == "BACKSEAT_STATE" && r.value == "STOPPED"));
    assert!(recs
        .iter()
        .any(|r| r.var == "MISSION" && r.value == "complete"));
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn a_bad_config_stops_start_up_naming_file_line_and_key() {
    let dir = tmp("bad");
    let cfg = dir.join("vehicle.toml");
    std::fs::write(&cfg, "[platform]\ntype = \"sim\"\nnav_stale_after = -3\n").unwrap();
    let out = Command::new(env!("CARGO_BIN_EXE_backseat"))
        .args(["run", "-c"])
        .arg(&cfg)
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(1));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains("vehicle.toml: line 3") && err.contains("platform.nav_stale_after"),
        "{err}"
    );
    // `check` reports the same without starting anything.
    let out = Command::new(env!("CARGO_BIN_EXE_backseat"))
        .arg("check")
        .arg(&cfg)
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(1));
    std::fs::write(&cfg, "[platform]\ntype = \"sim\"\n[moos]\nport = 0\n").unwrap();
    let out = Command::new(env!("CARGO_BIN_EXE_backseat"))
        .arg("check")
        .arg(&cfg)
        .output()
        .unwrap();
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(
        out.status.success(),
        "{text} {}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert!(
        text.contains("apps: ") && text.contains("pHelmIvP"),
        "{text}"
    );
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn the_example_config_is_valid_and_is_the_embedded_default() {
    let p = Path::new(env!("CARGO_MANIFEST_DIR")).join("../systemd/vehicle.toml.example");
    let file = backseat::config::ConfigFile::load(&p).expect("the example parses");
    let c = file.validate().expect("the example validates");
    let d = backseat::config::ConfigFile::embedded().validate().unwrap();
    assert_eq!(c.platform.kind, d.platform.kind);
    assert_eq!(c.platform.nav_stale_after, d.platform.nav_stale_after);
    assert_eq!(c.platform.mixer, d.platform.mixer);
    assert_eq!(c.moos.time_warp, d.moos.time_warp);
    assert_eq!(c.logging.max_files, d.logging.max_files);
    assert_eq!(c.faults, d.faults);
    assert_eq!(c.share, d.share);
    // Every key the loader accepts is written out (commented where it has no default).
    let text = std::fs::read_to_string(&p).unwrap();
    for key in [
        "name =",
        "type =",
        "length =",
        "lat_origin =",
        "lon_origin =",
        "moos =",
        "bhv =",
        "macros =",
        "tick_hz =",
        "domain =",
        "nav_stale_after =",
        "command_stale_after =",
        "require_helm =",
        "helm_running_timeout =",
        "frontseat_connected_timeout =",
        "status_period =",
        "control_rate_hz =",
        "takeover_on_deploy =",
        "release_on_stop =",
        "[[driver]]",
        "kind =",
        "link =",
        "mode =",
        "max_rudder =",
        "max_thrust =",
        "reverse_factor =",
        "rotate_below =",
        "rotate_thrust =",
        "[[mixer.thruster]]",
        "reverse =",
        "deadband =",
        "min =",
        "max =",
        "slew_per_s =",
        "[controller]",
        "[sim]",
        "host =",
        "port =",
        "community =",
        "connect =",
        "client_timeout =",
        "queue_capacity =",
        "time_warp =",
        "subscribe =",
        "publish =",
        "dir =",
        "max_file_mb =",
        "max_files =",
        "level =",
        "test_hooks =",
        "[share]",
        "enabled =",
        "role =",
        "listen =",
        "shore =",
        "ignore_white_list =",
        "multicast_address =",
        "multicast_base_port =",
        "multicast_interface =",
        "comms_range =",
        "test_loss =",
        "test_duplicate =",
        "test_seed =",
    ] {
        assert!(
            text.contains(key),
            "vehicle.toml.example does not document `{key}`"
        );
    }
}
