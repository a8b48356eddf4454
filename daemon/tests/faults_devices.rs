//! The device rows of the fault matrix (issue 17, FAULTS.md): one `backseat run` process
//! with the twins of every driver kind at once over their real transports ([`twin_host`]:
//! NMEA on a pty, DroneCAN through an SLCAN adapter on a pty, MAVLink over UDP, a Heron
//! and a Bluefin over TCP, a BlueBoat over UDP), watched over MOOS and its notify socket ([`rig`]).
//! Each test is one row: deploy, inject one device fault on cue, assert what the platform
//! did (state, posts, what the actuators were told), how long until it was back in
//! COMMAND once the fault cleared, that no driver or app was restarted, the daemon kept
//! its process, and the invariant: no thrust outside COMMAND for longer than one control
//! period.
//!
//! Real time (MOOS warp 1): the twins' devices keep wall-clock rates, as on a boat.
//! Thresholds: `nav_stale_after` 2 s, the ESC's `timeout` its default.

mod rig;
mod twin_host;

use std::time::{Duration, Instant};

use backseat_protocols::mavlink::mode;
use rig::{assert_no_thrust_outside_command, report, restarts_since, scratch, Rig, RigSpec};
use twin_host::{GpsMode, TwinHost};

/// A daemon on every twin, deployed and in COMMAND.
struct Bench {
    twins: TwinHost,
    rig: Rig,
    /// When the platform reached COMMAND.
    deployed: Instant,
}

impl Bench {
    async fn start(name: &str) -> Bench {
        let dir = scratch(&format!("{name}-twins"));
        let twins = TwinHost::start(&dir).await;
        let rig = Rig::start(RigSpec {
            name: name.into(),
            config: twins.config(),
            faults: String::new(),
            log_tmpfs_kib: None,
        })
        .await;
        let deployed = rig.deploy().await;
        // Settle in COMMAND: every driver's link up, the vehicle moving.
        tokio::time::sleep(Duration::from_secs(2)).await;
        assert_eq!(
            rig.watch.last("BACKSEAT_STATE").as_deref(),
            Some("COMMAND"),
            "not settled in COMMAND: {:?}",
            rig.watch.all()
        );
        Bench {
            twins,
            rig,
            deployed,
        }
    }

    /// Wait for `BACKSEAT_STATE` other than COMMAND since `t`: when, and which.
    async fn left_command(&self, t: Instant, within: Duration) -> (Instant, String) {
        let at = self
            .rig
            .watch
            .until(t, within, |k, v| k == "BACKSEAT_STATE" && v != "COMMAND")
            .await
            .unwrap_or_else(|| {
                panic!(
                    "still in COMMAND {within:?} after the fault: {:?}",
                    self.rig.watch.all()
                )
            });
        let state = self
            .rig
            .watch
            .all()
            .into_iter()
            .find(|s| s.at >= at && s.key == "BACKSEAT_STATE")
            .map(|s| s.value)
            .unwrap_or_default();
        (at, state)
    }

    /// Wait for COMMAND since `t`; how long it took.
    async fn back_in_command(&self, t: Instant, within: Duration) -> Duration {
        let at = self
            .rig
            .watch
            .until_is(t, within, "BACKSEAT_STATE", "COMMAND")
            .await
            .unwrap_or_else(|| {
                panic!(
                    "not back in COMMAND {within:?} after the fault cleared: {:?}",
                    self.rig.watch.all()
                )
            });
        at - t
    }

    /// A stop was commanded at or after `t`.
    fn stopped_since(&self, t: Instant) -> bool {
        self.rig
            .watch
            .values_since(t, "BACKSEAT_SETPOINT")
            .iter()
            .any(|v| v == "stop")
    }

    /// What every row asserts at its end: nothing restarted, the same process, the
    /// invariant over the logs.
    fn finish(mut self, row: &str) {
        let restarts = restarts_since(&self.rig, self.deployed);
        assert!(restarts.is_empty(), "{row}: restarted: {restarts:?}");
        let child = self.rig.child.as_mut().expect("the daemon");
        assert!(
            child.try_wait().expect("the daemon's status").is_none(),
            "{row}: the daemon exited"
        );
        self.rig.signal("TERM");
        let st = self.rig.wait_exit(Duration::from_secs(10));
        assert!(st.is_some_and(|s| s.success()), "{row}: exit {st:?}");
        assert_no_thrust_outside_command(&self.rig);
        self.twins.stop();
    }
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn gps_unplugged_and_back() {
    let mut b = Bench::start("dev-gps-unplug").await;
    let t = Instant::now();
    b.twins.unplug_gps();
    let (left, state) = b.left_command(t, Duration::from_secs(8)).await;
    assert_eq!(state, "FS_ERROR:FS_NOT_PROVIDING_DATA");
    assert!(b.stopped_since(t), "no stop commanded");
    let detect = left - t;
    // Navigation is stale after 2 s; the adapter checks every control period.
    assert!(detect <= Duration::from_millis(3500), "{detect:?}");
    tokio::time::sleep(Duration::from_secs(2)).await;
    let t2 = Instant::now();
    b.twins.plug_gps();
    let rec = b.back_in_command(t2, Duration::from_secs(30)).await;
    report(
        "GPS unplugged and back (pty closed, path gone)",
        &format!(
            "FS_ERROR after {:.1} s (nav stale), stop; back in COMMAND once plugged in",
            detect.as_secs_f64()
        ),
        Some(rec),
    );
    b.finish("gps unplugged");
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn gps_garbage_burst() {
    let b = Bench::start("dev-gps-garbage").await;
    let errors = |b: &Bench| -> u64 {
        b.rig
            .watch
            .last("GPS_HEALTH")
            .and_then(|h| {
                h.split(',')
                    .find_map(|kv| kv.strip_prefix("errors=").map(str::to_string))
            })
            .and_then(|e| e.parse().ok())
            .unwrap_or(0)
    };
    let e0 = errors(&b);
    let t = Instant::now();
    b.twins.gps_mode(GpsMode::Garbage);
    tokio::time::sleep(Duration::from_millis(1000)).await;
    b.twins.gps_mode(GpsMode::Normal);
    // The driver counts what it threw away; health is posted every status period.
    let counted = b
        .rig
        .watch
        .until(t, Duration::from_secs(15), |k, v| {
            k == "GPS_HEALTH"
                && v.split(',')
                    .find_map(|kv| kv.strip_prefix("errors="))
                    .and_then(|e| e.parse::<u64>().ok())
                    .is_some_and(|e| e > e0)
        })
        .await;
    assert!(
        counted.is_some(),
        "no GPS errors counted: {:?}",
        b.rig.watch.all()
    );
    let rec = b.rig.watch.command_recovery(t);
    assert_eq!(
        rec,
        Some(Duration::ZERO),
        "a 1 s burst (shorter than nav_stale_after) left COMMAND: {:?}",
        b.rig.watch.values_since(t, "BACKSEAT_STATE")
    );
    report(
        "GPS garbage burst (1 s of random bytes)",
        &format!(
            "errors counted ({} → {}), stayed in COMMAND",
            e0,
            errors(&b)
        ),
        rec,
    );
    b.finish("gps garbage");
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn stale_nav() {
    let b = Bench::start("dev-stale-nav").await;
    let t = Instant::now();
    b.twins.gps_mode(GpsMode::Silent);
    let (left, state) = b.left_command(t, Duration::from_secs(8)).await;
    assert_eq!(state, "FS_ERROR:FS_NOT_PROVIDING_DATA");
    let detect = left - t;
    assert!(detect <= Duration::from_millis(3500), "{detect:?}");
    let stale = b
        .rig
        .watch
        .until_is(t, Duration::from_secs(5), "GPS_STALE", "true")
        .await;
    assert!(stale.is_some(), "no GPS_STALE=true");
    tokio::time::sleep(Duration::from_secs(1)).await;
    let t2 = Instant::now();
    b.twins.gps_mode(GpsMode::Normal);
    let rec = b.back_in_command(t2, Duration::from_secs(20)).await;
    report(
        "stale nav (GPS silent, port open)",
        &format!(
            "FS_ERROR after {:.1} s, GPS_STALE=true, stop; back in COMMAND when fixes resume",
            detect.as_secs_f64()
        ),
        Some(rec),
    );
    b.finish("stale nav");
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn can_esc_silent() {
    let b = Bench::start("dev-esc-silent").await;
    let t = Instant::now();
    b.twins.esc.silence(0, true);
    let (left, state) = b.left_command(t, Duration::from_secs(10)).await;
    assert_eq!(state, "FS_ERROR:FS_NOT_CONNECTED");
    assert!(b.stopped_since(t), "no stop commanded");
    tokio::time::sleep(Duration::from_secs(1)).await;
    let t2 = Instant::now();
    b.twins.esc.silence(0, false);
    let rec = b.back_in_command(t2, Duration::from_secs(20)).await;
    report(
        "CAN ESC silent (esc.Status stops)",
        &format!(
            "{state} after {:.1} s, stop; back in COMMAND when it reports again",
            (left - t).as_secs_f64()
        ),
        Some(rec),
    );
    b.finish("esc silent");
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn can_bus_off() {
    let b = Bench::start("dev-bus-off").await;
    let t = Instant::now();
    b.twins.can.set_down(true);
    let (left, state) = b.left_command(t, Duration::from_secs(10)).await;
    assert_eq!(state, "FS_ERROR:FS_NOT_CONNECTED");
    assert!(b.stopped_since(t), "no stop commanded");
    tokio::time::sleep(Duration::from_secs(1)).await;
    let t2 = Instant::now();
    b.twins.can.set_down(false);
    let rec = b.back_in_command(t2, Duration::from_secs(30)).await;
    report(
        "CAN bus down behind the SLCAN adapter",
        &format!(
            "{state} after {:.1} s, stop; back in COMMAND when the bus is up",
            (left - t).as_secs_f64()
        ),
        Some(rec),
    );
    b.finish("bus off");
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn slcan_adapter_unplugged() {
    let mut b = Bench::start("dev-slcan-unplug").await;
    let t = Instant::now();
    b.twins.unplug_slcan();
    let (left, state) = b.left_command(t, Duration::from_secs(10)).await;
    assert_eq!(state, "FS_ERROR:FS_NOT_CONNECTED");
    assert!(b.stopped_since(t), "no stop commanded");
    tokio::time::sleep(Duration::from_secs(1)).await;
    let t2 = Instant::now();
    b.twins.plug_slcan();
    let rec = b.back_in_command(t2, Duration::from_secs(30)).await;
    report(
        "SLCAN adapter unplugged and back",
        &format!(
            "{state} after {:.1} s, stop; back in COMMAND once plugged in",
            (left - t).as_secs_f64()
        ),
        Some(rec),
    );
    b.finish("slcan unplugged");
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn mavlink_heartbeat_loss() {
    let b = Bench::start("dev-mavlink-hb").await;
    let t = Instant::now();
    b.twins.rover.silence(true);
    let (left, state) = b.left_command(t, Duration::from_secs(10)).await;
    assert_eq!(state, "FS_ERROR:FS_NOT_CONNECTED");
    assert!(b.stopped_since(t), "no stop commanded");
    tokio::time::sleep(Duration::from_secs(1)).await;
    let t2 = Instant::now();
    b.twins.rover.silence(false);
    let rec = b.back_in_command(t2, Duration::from_secs(30)).await;
    report(
        "MAVLink heartbeat loss",
        &format!(
            "{state} after {:.1} s, stop; back in COMMAND when heartbeats resume",
            (left - t).as_secs_f64()
        ),
        Some(rec),
    );
    b.finish("heartbeat loss");
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn pilot_takes_the_autopilot_out_of_guided() {
    let b = Bench::start("dev-pilot-hold").await;
    let t = Instant::now();
    b.twins.pilot_mode(mode::HOLD);
    let (left, state) = b.left_command(t, Duration::from_secs(10)).await;
    assert_eq!(
        state, "LISTEN",
        "the pilot has the boat: listen, do not fault"
    );
    assert!(b.stopped_since(t), "no stop commanded");
    tokio::time::sleep(Duration::from_secs(1)).await;
    let t2 = Instant::now();
    b.twins.pilot_mode(mode::GUIDED);
    let rec = b.back_in_command(t2, Duration::from_secs(20)).await;
    report(
        "pilot switches the autopilot to HOLD, then back to GUIDED",
        &format!(
            "LISTEN after {:.2} s, stop; COMMAND again in GUIDED",
            (left - t).as_secs_f64()
        ),
        Some(rec),
    );
    b.finish("pilot hold");
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn front_seat_revokes_control() {
    let b = Bench::start("dev-heron-revoke").await;
    let t = Instant::now();
    b.twins.heron.set_control(false);
    let (left, state) = b.left_command(t, Duration::from_secs(10)).await;
    assert_eq!(state, "LISTEN");
    assert!(b.stopped_since(t), "no stop commanded");
    tokio::time::sleep(Duration::from_secs(1)).await;
    let t2 = Instant::now();
    b.twins.heron.set_control(true);
    let rec = b.back_in_command(t2, Duration::from_secs(20)).await;
    report(
        "front seat (Heron) revokes control, then grants it",
        &format!(
            "LISTEN after {:.2} s, stop; COMMAND again on the grant",
            (left - t).as_secs_f64()
        ),
        Some(rec),
    );
    b.finish("heron revokes");
}

/// Of the front seats only the Bluefin acknowledges commands (`$BFACK`), so only there is
/// a front seat that ignores them visible on the wire (a Heron or BlueBoat that drops our
/// commands looks like one that obeys them).
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn front_seat_ignores_commands() {
    let b = Bench::start("dev-bluefin-ignore").await;
    let t = Instant::now();
    b.twins.bluefin.set_acting(false);
    let (left, state) = b.left_command(t, Duration::from_secs(30)).await;
    assert_eq!(state, "FS_ERROR:FS_IGNORING_COMMANDS");
    assert!(b.stopped_since(t), "no stop commanded");
    tokio::time::sleep(Duration::from_secs(1)).await;
    let t2 = Instant::now();
    b.twins.bluefin.set_acting(true);
    let rec = b.back_in_command(t2, Duration::from_secs(30)).await;
    report(
        "front seat (Bluefin) ignores commands (no $BFACK), then acts again",
        &format!(
            "FS_ERROR after {:.1} s, stop; back in COMMAND when it acknowledges again",
            (left - t).as_secs_f64()
        ),
        Some(rec),
    );
    b.finish("bluefin ignores");
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn blueboat_pilot_takes_over() {
    let b = Bench::start("dev-blueboat-rc").await;
    let t = Instant::now();
    b.twins.blueboat.set_control(false);
    let (left, state) = b.left_command(t, Duration::from_secs(10)).await;
    assert_eq!(state, "LISTEN");
    assert!(b.stopped_since(t), "no stop commanded");
    tokio::time::sleep(Duration::from_secs(1)).await;
    let t2 = Instant::now();
    b.twins.blueboat.set_control(true);
    let rec = b.back_in_command(t2, Duration::from_secs(20)).await;
    report(
        "front seat (BlueBoat) RC takes over, then hands back",
        &format!(
            "LISTEN after {:.2} s, stop; COMMAND again on hand-back",
            (left - t).as_secs_f64()
        ),
        Some(rec),
    );
    b.finish("blueboat rc");
}

/// SIGKILL mid-mission, then a restart as systemd would: the ESC hears nothing while the
/// daemon is dead, and from the new incarnation only zero setpoints (on the wire, at the
/// CAN bus) until a new deploy; every twin's link comes back without help.
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn sigkill_and_restart_on_every_twin() {
    let mut b = Bench::start("dev-sigkill").await;
    let moving = b.twins.raw_commands_since(b.deployed);
    assert!(
        moving.iter().any(|(_, v)| *v != 0),
        "no thrust on the wire while in COMMAND"
    );
    b.rig.signal("KILL");
    let _ = b.rig.wait_exit(Duration::from_secs(5)).expect("killed");
    let killed = Instant::now();
    tokio::time::sleep(Duration::from_secs(1)).await;
    assert!(
        b.twins.raw_commands_since(killed).is_empty(),
        "frames on the bus with the daemon dead"
    );
    let restarted = Instant::now();
    b.rig.launch().await;
    let up = b.rig.started;
    // Not deployed: every driver reconnects, nothing commands thrust.
    tokio::time::sleep(Duration::from_secs(4)).await;
    let first = b.rig.watch.values_since(up, "BACKSEAT_STATE");
    assert!(
        !first.iter().any(|s| s == "COMMAND"),
        "COMMAND without a deploy: {first:?}"
    );
    let wire = b.twins.raw_commands_since(restarted);
    assert!(!wire.is_empty(), "the new daemon sends no setpoints");
    assert!(
        wire.iter().all(|(_, v)| *v == 0),
        "thrust on the wire before a deploy: {:?}",
        wire.iter().find(|(_, v)| *v != 0)
    );
    let ready = b
        .rig
        .notes
        .until(up, Duration::from_secs(1), |n| n.contains("READY=1"))
        .await
        .expect("READY=1 from the new incarnation");
    let t = Instant::now();
    let back = b.rig.deploy().await;
    let rec = ready - restarted;
    tokio::time::sleep(Duration::from_secs(1)).await;
    assert!(
        b.twins.raw_commands_since(t).iter().any(|(_, v)| *v != 0),
        "no thrust after the new deploy"
    );
    report(
        "SIGKILL mid-mission and restart, every twin",
        &format!(
            "no frames while dead; READY, then {} zero setpoints and no COMMAND until the new deploy; COMMAND {:.1} s after it (every link back without help)",
            wire.len(),
            (back - t).as_secs_f64()
        ),
        Some(rec),
    );
    b.deployed = back;
    b.finish("sigkill");
}
