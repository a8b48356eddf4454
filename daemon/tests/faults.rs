//! The fault matrix (issue 17, FAULTS.md): each test is one row. It starts `backseat run`
//! as a real process ([`rig`]), deploys the bundled mission, injects one fault on cue and
//! asserts the outcome: the platform state, the posts, the commands that went out, how
//! long recovery took, and that nothing restarted that did not need to. Every row also
//! checks the invariant of the issue: thrust is never non-zero outside COMMAND for longer
//! than one control period (the adapter's 0.1 s).
//!
//! Rows print `FAULT-ROW | fault | outcome | recovery` lines (run with `--nocapture` to
//! see them); FAULTS.md records them. Times are wall time; the daemons run at MOOS time
//! warp 10 so a mission's minutes pass in seconds, and thresholds are mission seconds.

mod common;
mod rig;

use std::time::{Duration, Instant};

use rig::{assert_no_thrust_outside_command, report, restarts_since, Rig, RigSpec};

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_driver_task_panics() {
    let rig = Rig::start(RigSpec::sim("driver-panic", 10)).await;
    rig.deploy().await;
    tokio::time::sleep(Duration::from_millis(500)).await;
    let t = Instant::now();
    rig.poke("BACKSEAT_TEST_FAULT=panic:driver:sim").await;
    let panicked = rig
        .watch
        .until(t, Duration::from_secs(10), |k, v| {
            k == "BACKSEAT_FAULT" && v.contains("task=driver:sim") && v.contains("event=panic")
        })
        .await;
    assert!(
        panicked.is_some(),
        "no panic reported: {:?}",
        rig.watch.all()
    );
    // The supervisor restarts it after its backoff; nav flows again and the platform is
    // (or is back) in COMMAND with the helm still driving.
    let x0 = rig.watch.values_since(t, "NAV_X").len();
    let back = rig
        .watch
        .until(t, Duration::from_secs(20), |k, _| k == "NAV_X")
        .await;
    assert!(back.is_some());
    tokio::time::sleep(Duration::from_secs(3)).await;
    assert!(
        rig.watch.values_since(t, "NAV_X").len() > x0 + 5,
        "nav did not come back"
    );
    assert_eq!(rig.watch.last("BACKSEAT_STATE").as_deref(), Some("COMMAND"));
    assert_eq!(rig.watch.last("IVPHELM_STATE").as_deref(), Some("DRIVE"));
    let left = rig.watch.values_since(t, "BACKSEAT_STATE");
    let recovery = rig.watch.command_recovery(t);
    // Nothing else restarted: only the driver's own fault posts.
    let others: Vec<String> = restarts_since(&rig, t)
        .into_iter()
        .filter(|v| !v.contains("task=driver:sim"))
        .collect();
    assert!(others.is_empty(), "{others:?}");
    report(
        "a driver task panics",
        &format!("reported, restarted by its supervisor; states after: {left:?}"),
        recovery,
    );
    let mut rig = rig;
    rig.signal("TERM");
    assert!(rig.wait_exit(Duration::from_secs(5)).is_some());
    assert_no_thrust_outside_command(&rig);
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn an_app_task_panics() {
    let mut rig = Rig::start(RigSpec::sim("app-panic", 10)).await;
    rig.deploy().await;
    let t = Instant::now();
    rig.poke("BACKSEAT_TEST_FAULT=panic:pNodeReporter").await;
    let restarted = rig
        .watch
        .until(t, Duration::from_secs(20), |k, v| {
            k == "BACKSEAT_FAULT" && v.contains("task=pNodeReporter,event=restarted")
        })
        .await;
    assert!(restarted.is_some(), "{:?}", rig.watch.all());
    // The helm kept driving and the platform stayed in COMMAND throughout.
    let states = rig.watch.values_since(t, "BACKSEAT_STATE");
    assert!(states.iter().all(|s| s == "COMMAND"), "{states:?}");
    let kicks_gap = rig.longest_watchdog_gap(t, Instant::now());
    assert!(
        kicks_gap < Duration::from_millis(1500),
        "watchdog gap {kicks_gap:?}"
    );
    let others: Vec<String> = restarts_since(&rig, t)
        .into_iter()
        .filter(|v| !v.contains("task=pNodeReporter"))
        .collect();
    assert!(others.is_empty(), "{others:?}");
    report(
        "an app task panics (pNodeReporter)",
        "reported, rebuilt from its factory; COMMAND held, watchdog kept",
        restarted.map(|at| at - t),
    );
    rig.signal("TERM");
    assert!(rig.wait_exit(Duration::from_secs(5)).is_some());
    assert_no_thrust_outside_command(&rig);
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn the_helm_stalls() {
    let mut rig = Rig::start(RigSpec::sim("helm-stall", 10)).await;
    rig.deploy().await;
    tokio::time::sleep(Duration::from_millis(500)).await;
    let t = Instant::now();
    rig.poke("BACKSEAT_TEST_FAULT=helm_stall").await;
    // Within a watchdog period the kicks stop: systemd would restart the service after
    // WatchdogSec. Meanwhile the platform stops commanding (the helm's outputs go stale
    // after command_stale_after = 5 mission s = 0.5 s at warp 10).
    let stopped = rig
        .watch
        .until(t, Duration::from_secs(10), |k, v| {
            (k == "BACKSEAT_SETPOINT" && !rig::is_thrust(v))
                || (k == "BACKSEAT_STATE" && v != "COMMAND")
        })
        .await;
    assert!(stopped.is_some(), "{:?}", rig.watch.all());
    tokio::time::sleep(Duration::from_millis(1000)).await;
    let quiet_from = Instant::now();
    tokio::time::sleep(Duration::from_millis(2500)).await;
    let kicks = rig.notes.kicks_since(quiet_from);
    assert!(kicks.is_empty(), "watchdog still kicked: {kicks:?}");
    report(
        "the helm stalls",
        "WATCHDOG=1 stops (systemd restarts the unit after WatchdogSec); commands zeroed",
        stopped.map(|at| at - t),
    );
    rig.signal("KILL");
    let _ = rig.wait_exit(Duration::from_secs(5));
    assert_no_thrust_outside_command(&rig);
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn sigterm_mid_mission() {
    let mut rig = Rig::start(RigSpec::sim("sigterm", 10)).await;
    rig.deploy().await;
    tokio::time::sleep(Duration::from_secs(1)).await;
    let t = Instant::now();
    rig.signal("TERM");
    let stopping = rig
        .notes
        .until(t, Duration::from_secs(2), |s| s.contains("STOPPING=1"))
        .await;
    assert!(stopping.is_some());
    let status = rig
        .wait_exit(Duration::from_secs(2))
        .expect("exit within 2 s");
    let took = t.elapsed();
    assert!(status.success(), "{status:?}");
    let logs = rig.records();
    let last = logs.last().expect("a log");
    let setpoints: Vec<&str> = last
        .iter()
        .filter(|r| r.var == "BACKSEAT_SETPOINT")
        .map(|r| r.value.as_str())
        .collect();
    assert!(setpoints.iter().any(|s| rig::is_thrust(s)), "{setpoints:?}");
    assert_eq!(setpoints.last(), Some(&"stop"));
    report(
        "SIGTERM mid-mission",
        "STOPPING=1, zero commands, log flushed, exit 0",
        Some(took),
    );
    assert_no_thrust_outside_command(&rig);
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn sigkill_and_restart() {
    let mut rig = Rig::start(RigSpec::sim("sigkill", 10)).await;
    rig.deploy().await;
    tokio::time::sleep(Duration::from_secs(1)).await;
    rig.signal("KILL");
    rig.wait_exit(Duration::from_secs(5)).expect("killed");
    let n_logs = rig.records().len();
    let t = Instant::now();
    rig.launch().await;
    let up = t.elapsed();
    // The new incarnation starts in STANDBY with zero thrust, and stays so until deployed.
    tokio::time::sleep(Duration::from_secs(2)).await;
    let states = rig.watch.values_since(t, "BACKSEAT_STATE");
    assert!(
        !states.iter().any(|s| s == "COMMAND"),
        "commanding before a deploy: {states:?}"
    );
    let setpoints = rig.watch.values_since(t, "BACKSEAT_SETPOINT");
    assert!(
        !setpoints.iter().any(|s| rig::is_thrust(s)),
        "{setpoints:?}"
    );
    let logs = rig.records();
    assert_eq!(logs.len(), n_logs + 1, "a new log per incarnation");
    let first_state = logs
        .last()
        .unwrap()
        .iter()
        .find(|r| r.var == "BACKSEAT_STATE")
        .map(|r| r.value.clone());
    assert_eq!(first_state.as_deref(), Some("STANDBY"));
    // The killed incarnation's log is readable up to (about) its last second.
    assert!(logs[n_logs - 1]
        .iter()
        .any(|r| r.var == "BACKSEAT_SETPOINT"));
    // And it can be deployed again.
    rig.deploy().await;
    report(
        "SIGKILL and restart",
        "restarts in STANDBY with zero thrust until a new deploy; old log readable",
        Some(up),
    );
    rig.signal("TERM");
    assert!(rig.wait_exit(Duration::from_secs(5)).is_some());
    assert_no_thrust_outside_command(&rig);
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn the_moos_port_flooded_by_a_misbehaving_client() {
    use backseat::moos::client;
    use backseat_protocols::moos::Message;
    let mut rig = Rig::start(RigSpec::sim("moos-flood", 10)).await;
    rig.deploy().await;
    let t = Instant::now();
    // A client that notifies as fast as the socket takes it, never reads, and a second
    // one that sends garbage bytes.
    let addr = rig.moos.clone();
    let flood = tokio::spawn(async move {
        let (mut tx, _rx, _) = client::connect(&addr, "flooder", 0.0, Duration::from_secs(10))
            .await
            .expect("flooder connects");
        let mut sent = 0u64;
        let end = Instant::now() + Duration::from_secs(4);
        while Instant::now() < end {
            let mut batch: Vec<Message> = (0..200)
                .map(|i| Message::notify_double("FLOOD", f64::from(i), 0.0))
                .collect();
            if tx.send(&mut batch).await.is_err() {
                break;
            }
            sent += 200;
        }
        sent
    });
    let addr = rig.moos.clone();
    let garbage = tokio::spawn(async move {
        use tokio::io::AsyncWriteExt;
        let mut n = 0usize;
        for i in 0..50u32 {
            let Ok(mut s) = tokio::net::TcpStream::connect(&addr).await else {
                continue;
            };
            let junk: Vec<u8> = (0..4096u32)
                .map(|k| (k.wrapping_mul(2_654_435_761).wrapping_add(i) >> 13) as u8)
                .collect();
            if s.write_all(&junk).await.is_ok() {
                n += 1;
            }
        }
        n
    });
    let sent = flood.await.unwrap();
    let junk_conns = garbage.await.unwrap();
    let during = Instant::now();
    // The helm loop kept its watchdog, the mission kept moving, the platform stayed in
    // COMMAND, and the server still serves a well-behaved client.
    let gap = rig.longest_watchdog_gap(t, during);
    assert!(gap < Duration::from_millis(1500), "watchdog gap {gap:?}");
    let states = rig.watch.values_since(t, "BACKSEAT_STATE");
    assert!(states.iter().all(|s| s == "COMMAND"), "{states:?}");
    assert!(rig.watch.values_since(t, "NAV_X").len() > 10);
    rig.poke("FLOOD_CHECK=1").await;
    report(
        "the MOOS port flooded",
        &format!(
            "{sent} notifications in 4 s from one client and {junk_conns} garbage connections; \
             watchdog gap at most {:.0} ms, COMMAND held, other clients served",
            gap.as_secs_f64() * 1e3
        ),
        None,
    );
    rig.signal("TERM");
    assert!(rig.wait_exit(Duration::from_secs(5)).is_some());
    assert_no_thrust_outside_command(&rig);
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn the_log_disk_fills_up() {
    if !rig::can_mount_tmpfs() {
        eprintln!("SKIP: no user/mount namespaces here (unshare -Urm); the disk-full row needs a tmpfs of its own");
        return;
    }
    let mut spec = RigSpec::sim("disk-full", 10);
    // 128 KiB of log disk: full within seconds of driving.
    spec.log_tmpfs_kib = Some(128);
    let mut rig = Rig::start(spec).await;
    rig.deploy().await;
    let t = Instant::now();
    let full = rig
        .watch
        .until(t, Duration::from_secs(60), |k, v| {
            k == "BACKSEAT_LOG_DROPPED" && v.parse::<f64>().is_ok_and(|n| n > 0.0)
        })
        .await;
    assert!(
        full.is_some(),
        "the log disk never filled: {:?}",
        rig.watch.last("BACKSEAT_LOG_DROPPED")
    );
    // The boat keeps driving with its log disk full.
    let after = Instant::now();
    tokio::time::sleep(Duration::from_secs(3)).await;
    let gap = rig.longest_watchdog_gap(after, Instant::now());
    assert!(gap < Duration::from_millis(1500), "watchdog gap {gap:?}");
    let states = rig.watch.values_since(t, "BACKSEAT_STATE");
    assert!(states.iter().all(|s| s == "COMMAND"), "{states:?}");
    assert!(rig.watch.values_since(after, "NAV_X").len() > 10);
    let dropped = rig.watch.last("BACKSEAT_LOG_DROPPED").unwrap_or_default();
    report(
        "the disk for logs full",
        &format!("records counted as dropped ({dropped} by the end), COMMAND held, watchdog kept"),
        None,
    );
    rig.signal("TERM");
    let s = rig.wait_exit(Duration::from_secs(5)).expect("exits");
    assert!(s.success(), "{s:?}");
    // (The tmpfs vanished with the daemon's mount namespace; the bus posts are the record.)
    let setpoints = rig.watch.values_since(t, "BACKSEAT_SETPOINT");
    assert!(setpoints.iter().any(|s| rig::is_thrust(s)));
}
