//! Issue 12 acceptance outside the VM (platforms spec §2.1, §2.5, §7): our `dronecan`
//! driver against an independent DroneCAN node, PyPI `dronecan` with its `slcan:`
//! driver, over ptys:
//!
//! ```text
//!  dronecan driver ─SLCAN─ pty ─ adapter twin ─┐ in-process ┌─ adapter twin ─ pty ─SLCAN─ pydronecan ESC
//!  (our SlcanLink host)                        └── CAN bus ─┘               (its own slcan host driver)
//! ```
//!
//! pydronecan must decode our RawCommand and NodeStatus, and we must decode its
//! esc.Status (and see its NodeStatus). Then the adapter on our side is unplugged (its
//! pty closed): the driver posts the link down and, when a new adapter appears on the
//! same path, reconnects by itself. Skips with a message without the peer venv.

mod can_common;

use std::time::Duration;

use backseat_drivers::can::bus::CanBus;
use backseat_drivers::can::dronecan_esc::{DroneCanConfig, DroneCanEsc};
use backseat_drivers::can::{slcan_twin, CanLinkConfig};
use backseat_drivers::pty::PtyPair;
use backseat_protocols::msg::{LinkState, Reading, Setpoint, ThrustCommand};
use can_common::{esc_peer, peer_output, Harness};
use tokio::sync::watch;

/// An SLCAN adapter twin on a new pty at `link`, bridged to `bus`.
fn adapter(
    link: &std::path::Path,
    bus: &CanBus,
    stop: watch::Receiver<bool>,
) -> (
    backseat_drivers::pty::SlaveGuard,
    tokio::task::JoinHandle<std::io::Result<slcan_twin::AdapterStats>>,
) {
    let (master, guard) = PtyPair::open(Some(link)).unwrap().into_parts();
    (
        guard,
        tokio::spawn(slcan_twin::run(master, bus.node(), stop)),
    )
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn pydronecan_over_slcan_ptys_and_an_unplugged_adapter() {
    let dir = std::env::temp_dir().join(format!("backseat-can-peer-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let bus = CanBus::new("peer-slcan");
    let (stop_tx, stop) = watch::channel(false);
    let peer_tty = dir.join("peer");
    let ours_tty = dir.join("ours");
    let (peer_guard, peer_adapter) = adapter(&peer_tty, &bus, stop.clone());
    let Some(peer) = esc_peer(&format!("slcan:{}", peer_tty.display()), 30, 1, 30.0) else {
        return;
    };
    let (ours_guard, ours_adapter) = adapter(&ours_tty, &bus, stop.clone());

    let mut cfg = DroneCanConfig::new(CanLinkConfig::slcan_at(&ours_tty));
    cfg.esc_indices = vec![0, 1];
    cfg.stop_on_silent = false;
    cfg.backoff.initial = Duration::from_millis(50);
    cfg.backoff.max = Duration::from_millis(200);
    let mut h = Harness::start(&DroneCanEsc::new(cfg), "escs");
    h.sp.issue(Setpoint::Thrust(ThrustCommand {
        thrusters: vec![0.25, 0.5],
        rudders: vec![],
    }));
    // pydronecan's esc.Status, decoded by us (thruster 1 is ESC index 1).
    let r = h
        .until(
            "the peer's esc.Status",
            20,
            |r| matches!(r, Reading::Thruster(t) if t.index == 1),
        )
        .await;
    let Reading::Thruster(t) = r else {
        unreachable!()
    };
    assert_eq!(t.rpm, Some(1200.0));
    assert_eq!(t.voltage_v, Some(16.0));
    assert_eq!(t.current_a, Some(2.5));
    assert!((t.temp_c.unwrap() - 26.85).abs() < 1e-3, "{t:?}");
    assert_eq!(t.error_count, Some(7));
    assert_eq!(t.power_pct, Some(50.0));
    // Keep the setpoint fresh while the peer listens.
    let text = {
        let refresh = async {
            loop {
                h.sp.issue(Setpoint::Thrust(ThrustCommand {
                    thrusters: vec![0.25, 0.5],
                    rudders: vec![],
                }));
                tokio::time::sleep(Duration::from_millis(100)).await;
            }
        };
        tokio::select! {
            t = peer_output(peer) => t,
            _ = refresh => unreachable!(),
        }
    };
    assert!(
        text.lines()
            .any(|l| l == "RawCommand src=100 cmd=2048,4096"),
        "pydronecan did not decode our RawCommand:\n{text}"
    );
    assert!(
        text.lines()
            // WARNING: ESC 0 has no node here, so it is silent.
            .any(|l| l.starts_with("NodeStatus src=100 ") && l.ends_with("health=1 mode=0")),
        "pydronecan did not decode our NodeStatus:\n{text}"
    );

    // Unplug our adapter: the driver reports the link down and retries; a new adapter
    // on the same path is picked up.
    drop(ours_guard);
    ours_adapter.abort();
    h.until(
        "link down after the unplug",
        10,
        |r| matches!(r, Reading::Link(l) if l.state == LinkState::Down),
    )
    .await;
    let (ours_guard, _ours_adapter) = adapter(&ours_tty, &bus, stop.clone());
    let r = h
        .until(
            "link up again",
            10,
            |r| matches!(r, Reading::Link(l) if l.state == LinkState::Up),
        )
        .await;
    assert!(matches!(&r, Reading::Link(l) if l.reconnects >= 1), "{r:?}");
    h.stop().await;
    stop_tx.send(true).unwrap();
    let _ = peer_adapter.await;
    drop((peer_guard, ours_guard));
    let _ = std::fs::remove_dir_all(&dir);
}
