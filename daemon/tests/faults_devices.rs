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

mod common;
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

/// One fault row: what it is and what it must lead to.
struct Row {
    /// Scratch name.
    name: &'static str,
    /// The FAULTS.md label.
    label: &'static str,
    /// The `BACKSEAT_STATE` the fault must lead to.
    state: &'static str,
    /// How long the fault may take to show.
    detect_within: Duration,
    /// How long the fault is held once it showed.
    held: Duration,
    /// How long the return to COMMAND may take once it cleared.
    recover_within: Duration,
}

/// Deploy, inject, see the expected state and a stop, hold, clear, see COMMAND again;
/// report the row and hand the bench back for the row's own checks and [`Bench::finish`].
async fn fault_row(
    row: &Row,
    inject: impl FnOnce(&mut TwinHost),
    clear: impl FnOnce(&mut TwinHost),
) -> (Bench, Instant) {
    let mut b = Bench::start(row.name).await;
    let t = Instant::now();
    inject(&mut b.twins);
    let (left, state) = b.left_command(t, row.detect_within).await;
    assert_eq!(state, row.state, "{}", row.label);
    assert!(b.stopped_since(t), "{}: no stop commanded", row.label);
    tokio::time::sleep(row.held).await;
    let cleared = Instant::now();
    clear(&mut b.twins);
    let rec = b.back_in_command(cleared, row.recover_within).await;
    report(
        row.label,
        &format!(
            "{state} after {:.2} s, stop; back in COMMAND once it cleared",
            (left - t).as_secs_f64()
        ),
        Some(rec),
    );
    (b, t)
}

const NO_DATA: &str = "FS_ERROR:FS_NOT_PROVIDING_DATA";
const NOT_CONNECTED: &str = "FS_ERROR:FS_NOT_CONNECTED";

fn secs(s: u64) -> Duration {
    Duration::from_secs(s)
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn gps_unplugged_and_back() {
    let row = Row {
        name: "dev-gps-unplug",
        label: "GPS unplugged and back (pty closed, path gone)",
        state: NO_DATA,
        // Navigation is stale after 2 s; the adapter checks every control period.
        detect_within: Duration::from_millis(3500),
        held: secs(2),
        recover_within: secs(30),
    };
    let (b, _) = fault_row(&row, TwinHost::unplug_gps, TwinHost::plug_gps).await;
    b.finish(row.label);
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
    let row = Row {
        name: "dev-stale-nav",
        label: "stale nav (GPS silent, port open)",
        state: NO_DATA,
        detect_within: Duration::from_millis(3500),
        held: secs(1),
        recover_within: secs(20),
    };
    let (b, t) = fault_row(
        &row,
        |h| h.gps_mode(GpsMode::Silent),
        |h| h.gps_mode(GpsMode::Normal),
    )
    .await;
    let stale = b.rig.watch.values_since(t, "GPS_STALE");
    assert!(
        stale.iter().any(|v| v == "true"),
        "no GPS_STALE=true: {stale:?}"
    );
    b.finish(row.label);
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn can_esc_silent() {
    let row = Row {
        name: "dev-esc-silent",
        label: "CAN ESC silent (esc.Status stops)",
        state: NOT_CONNECTED,
        detect_within: secs(10),
        held: secs(1),
        recover_within: secs(20),
    };
    let (b, _) = fault_row(
        &row,
        |h| h.esc.silence(0, true),
        |h| h.esc.silence(0, false),
    )
    .await;
    b.finish(row.label);
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn can_bus_off() {
    let row = Row {
        name: "dev-bus-off",
        label: "CAN bus down behind the SLCAN adapter",
        state: NOT_CONNECTED,
        detect_within: secs(10),
        held: secs(1),
        recover_within: secs(30),
    };
    let (b, _) = fault_row(&row, |h| h.can.set_down(true), |h| h.can.set_down(false)).await;
    b.finish(row.label);
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn slcan_adapter_unplugged() {
    let row = Row {
        name: "dev-slcan-unplug",
        label: "SLCAN adapter unplugged and back",
        state: NOT_CONNECTED,
        detect_within: secs(10),
        held: secs(1),
        recover_within: secs(30),
    };
    let (b, _) = fault_row(&row, TwinHost::unplug_slcan, TwinHost::plug_slcan).await;
    b.finish(row.label);
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn mavlink_heartbeat_loss() {
    let row = Row {
        name: "dev-mavlink-hb",
        label: "MAVLink heartbeat loss",
        state: NOT_CONNECTED,
        detect_within: secs(10),
        held: secs(1),
        recover_within: secs(30),
    };
    let (b, _) = fault_row(&row, |h| h.rover.silence(true), |h| h.rover.silence(false)).await;
    b.finish(row.label);
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn pilot_takes_the_autopilot_out_of_guided() {
    let row = Row {
        name: "dev-pilot-hold",
        label: "pilot switches the autopilot to HOLD, then back to GUIDED",
        // The pilot has the boat: listen, do not fault.
        state: "LISTEN",
        detect_within: secs(10),
        held: secs(1),
        recover_within: secs(20),
    };
    let (b, _) = fault_row(
        &row,
        |h| h.pilot_mode(mode::HOLD),
        |h| h.pilot_mode(mode::GUIDED),
    )
    .await;
    b.finish(row.label);
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn front_seat_revokes_control() {
    let row = Row {
        name: "dev-heron-revoke",
        label: "front seat (Heron) revokes control, then grants it",
        state: "LISTEN",
        detect_within: secs(10),
        held: secs(1),
        recover_within: secs(20),
    };
    let (b, _) = fault_row(
        &row,
        |h| h.heron.set_control(false),
        |h| h.heron.set_control(true),
    )
    .await;
    b.finish(row.label);
}

/// Of the front seats only the Bluefin acknowledges commands (`$BFACK`), so only there is
/// a front seat that ignores them visible on the wire (a Heron or BlueBoat that drops our
/// commands looks like one that obeys them).
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn front_seat_ignores_commands() {
    let row = Row {
        name: "dev-bluefin-ignore",
        label: "front seat (Bluefin) ignores commands (no $BFACK), then acts again",
        state: "FS_ERROR:FS_IGNORING_COMMANDS",
        detect_within: secs(30),
        held: secs(1),
        recover_within: secs(30),
    };
    let (b, _) = fault_row(
        &row,
        |h| h.bluefin.set_acting(false),
        |h| h.bluefin.set_acting(true),
    )
    .await;
    b.finish(row.label);
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn blueboat_pilot_takes_over() {
    let row = Row {
        name: "dev-blueboat-rc",
        label: "front seat (BlueBoat) RC takes over, then hands back",
        state: "LISTEN",
        detect_within: secs(10),
        held: secs(1),
        recover_within: secs(20),
    };
    let (b, _) = fault_row(
        &row,
        |h| h.blueboat.set_control(false),
        |h| h.blueboat.set_control(true),
    )
    .await;
    b.finish(row.label);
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
