//! Issue 12 acceptance on real SocketCAN (platforms spec §2.5): this machine's kernel has
//! no AF_CAN, so [`vcan_vm_suite`] re-runs this test binary inside
//! `../shared/tools/vcan-vm` (a QEMU guest with vcan0/vcan1, can-utils and the kernel's
//! `slcan`), where the `vm_*` tests (ignored on the host) run one after another:
//!
//! * `vm_candump_and_cansend`: `candump` shows our RawCommand and NodeStatus frames on
//!   vcan0; the spec's esc.Status vector sent with `cansend` reaches the driver;
//! * `vm_pydronecan_on_vcan0`: PyPI `dronecan` on vcan0 decodes our RawCommand and
//!   NodeStatus, and we decode its esc.Status;
//! * `vm_interface_down_is_retried`: `ip link set vcan1 down` is a posted link loss,
//!   retried with backoff, and `up` brings the driver back without a restart;
//! * `vm_kernel_slcan_reads_our_twin`: `slcand` attaches our SLCAN adapter twin's pty as
//!   `slcan0`, so the kernel's SLCAN driver reads and writes our SLCAN bytes; the
//!   driver on `socketcan:slcan0` drives twin ESCs behind the adapter twin.
//!
//! The suite skips with a visible message when vcan-vm exits 77 (no VM possible here)
//! or is absent with `../shared`.

mod can_common;

use std::path::Path;
use std::process::{Command, Stdio};
use std::sync::{Arc, Mutex};
use std::time::Duration;

use backseat_drivers::can::bus::CanBus;
use backseat_drivers::can::dronecan_esc::{DroneCanConfig, DroneCanEsc};
use backseat_drivers::can::dronecan_twin::{self, EscTwinConfig, EscTwinControl};
use backseat_drivers::can::{slcan_twin, CanLinkConfig};
use backseat_drivers::pty::PtyPair;
use backseat_drivers::twin::{SimVehicle, VehicleState};
use backseat_protocols::msg::{CourseCommand, LinkState, Reading, Setpoint, ThrustCommand};
use can_common::{esc_peer, peer_output, Harness};
use tokio::sync::watch;

const IN_VM: &str = "BACKSEAT_IN_VCAN_VM";

fn in_vm() -> bool {
    std::env::var_os(IN_VM).is_some() && Path::new("/sys/class/net/vcan0").exists()
}

/// Run the `vm_*` tests inside vcan-vm.
#[test]
fn vcan_vm_suite() {
    if std::env::var_os(IN_VM).is_some() {
        return;
    }
    let Some(shared) = backseat_e2e::shared_dir("the vcan VM CAN tests") else {
        return;
    };
    let vm = shared.join("tools/vcan-vm");
    let exe = std::env::current_exe().unwrap();
    let t0 = std::time::Instant::now();
    let out = Command::new("bash")
        .arg(&vm)
        .arg("--")
        .arg("env")
        .arg(format!("{IN_VM}=1"))
        .arg(&exe)
        .args(["--ignored", "--test-threads=1", "--nocapture", "vm_"])
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .stdin(Stdio::null())
        .output()
        .expect("bash runs vcan-vm");
    let stdout = String::from_utf8_lossy(&out.stdout);
    let stderr = String::from_utf8_lossy(&out.stderr);
    if out.status.code() == Some(77) {
        println!("skipping the vcan VM CAN tests: vcan-vm exited 77 (no VM here)\n{stderr}");
        return;
    }
    println!("{stdout}");
    eprintln!("{stderr}");
    println!("vcan-vm run took {:.1} s", t0.elapsed().as_secs_f64());
    assert!(
        out.status.success(),
        "the CAN tests in the VM failed ({})",
        out.status
    );
    assert!(
        stdout.contains("test result: ok. 4 passed"),
        "the VM did not run the 4 CAN tests"
    );
}

fn thrust(t: &[f64]) -> Setpoint {
    Setpoint::Thrust(ThrustCommand {
        thrusters: t.to_vec(),
        rudders: vec![],
    })
}

fn driver(link: &str, escs: &[u8]) -> DroneCanEsc {
    let mut cfg = DroneCanConfig::new(link.parse::<CanLinkConfig>().unwrap());
    cfg.esc_indices = escs.to_vec();
    cfg.stop_on_silent = false;
    cfg.backoff.initial = Duration::from_millis(50);
    cfg.backoff.max = Duration::from_millis(200);
    DroneCanEsc::new(cfg)
}

fn sh(cmd: &str) {
    let s = Command::new("sh").arg("-c").arg(cmd).status().unwrap();
    assert!(s.success(), "{cmd}: {s}");
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
#[ignore = "runs inside vcan-vm (vcan_vm_suite)"]
async fn vm_candump_and_cansend() {
    if !in_vm() {
        return;
    }
    let mut h = Harness::start(&driver("socketcan:vcan0", &[0, 3]), "escs");
    h.sp.issue(thrust(&[0.25, 0.5]));
    h.until(
        "link up",
        10,
        |r| matches!(r, Reading::Link(l) if l.state == LinkState::Up),
    )
    .await;
    let dump = Command::new("candump")
        .args(["-L", "-n", "100", "vcan0"])
        .stdout(Stdio::piped())
        .spawn()
        .unwrap();
    let keep = async {
        loop {
            h.sp.issue(thrust(&[0.25, 0.5]));
            tokio::time::sleep(Duration::from_millis(50)).await;
        }
    };
    let out = tokio::select! {
        o = tokio::task::spawn_blocking(move || dump.wait_with_output()) => o.unwrap().unwrap(),
        _ = keep => unreachable!(),
    };
    let text = String::from_utf8_lossy(&out.stdout);
    // RawCommand (type 1030) from node 100, priority 20: ESC 0 = 2048, ESC 3 = 4096.
    let want = {
        let mut out = Vec::new();
        let mut e = backseat_drivers::can::dronecan_esc::Encoder::new(
            backseat_protocols::dronecan::NodeId::new(100).unwrap(),
            backseat_protocols::dronecan::Priority::DEFAULT,
        );
        let raw =
            backseat_protocols::dronecan::types::RawCommand::new(&[2048, 0, 0, 4096]).unwrap();
        e.encode(&raw, &mut out);
        out[0].data()[..out[0].data().len() - 1]
            .iter()
            .map(|b| format!("{b:02X}"))
            .collect::<String>()
    };
    assert!(
        text.lines()
            .any(|l| l.contains(&format!("vcan0 14040664#{want}"))),
        "candump shows no RawCommand 2048,0,0,4096 from node 100:\n{text}"
    );
    // cansend: the spec's esc.Status vector (node 10, ESC index 3) reaches the driver.
    for f in [
        "14040A0A#A262010000000080",
        "14040A0A#4C0041B05CB00420",
        "14040A0A#190C40",
    ] {
        sh(&format!("cansend vcan0 {f}"));
    }
    let r = h
        .until(
            "the cansend esc.Status",
            10,
            |r| matches!(r, Reading::Thruster(t) if t.index == 1),
        )
        .await;
    let Reading::Thruster(t) = r else {
        unreachable!()
    };
    assert_eq!(t.rpm, Some(1200.0));
    assert_eq!(t.voltage_v, Some(16.0));
    assert_eq!(t.error_count, Some(1));
    h.stop().await;
    // NodeStatus (type 341 = 0x155) too; candump ran for 100 frames (2 s at 50 Hz).
    assert!(
        text.lines().any(|l| l.contains("vcan0 14015564#")),
        "candump shows no NodeStatus from node 100:\n{text}"
    );
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
#[ignore = "runs inside vcan-vm (vcan_vm_suite)"]
async fn vm_pydronecan_on_vcan0() {
    if !in_vm() {
        return;
    }
    let Some(peer) = esc_peer("vcan0", 30, 1, 30.0) else {
        return;
    };
    let mut h = Harness::start(&driver("socketcan:vcan0", &[0, 1]), "escs");
    let keep = async {
        loop {
            h.sp.issue(thrust(&[0.25, 0.5]));
            tokio::time::sleep(Duration::from_millis(50)).await;
        }
    };
    let text = tokio::select! {
        t = peer_output(peer) => t,
        _ = keep => unreachable!(),
    };
    let r = h
        .until(
            "the peer's esc.Status",
            5,
            |r| matches!(r, Reading::Thruster(t) if t.index == 1),
        )
        .await;
    let Reading::Thruster(t) = r else {
        unreachable!()
    };
    assert_eq!(
        (t.rpm, t.voltage_v, t.current_a, t.error_count),
        (Some(1200.0), Some(16.0), Some(2.5), Some(7))
    );
    h.stop().await;
    assert!(
        text.lines()
            .any(|l| l == "RawCommand src=100 cmd=2048,4096"),
        "pydronecan did not decode our RawCommand:\n{text}"
    );
    assert!(
        text.lines().any(|l| l.starts_with("NodeStatus src=100 ")),
        "pydronecan did not decode our NodeStatus:\n{text}"
    );
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
#[ignore = "runs inside vcan-vm (vcan_vm_suite)"]
async fn vm_interface_down_is_retried() {
    if !in_vm() {
        return;
    }
    let mut h = Harness::start(&driver("socketcan:vcan1", &[0]), "escs");
    h.until(
        "link up",
        10,
        |r| matches!(r, Reading::Link(l) if l.state == LinkState::Up),
    )
    .await;
    sh("ip link set vcan1 down");
    let r = h
        .until(
            "link down",
            10,
            |r| matches!(r, Reading::Link(l) if l.state == LinkState::Down),
        )
        .await;
    println!("after `ip link set vcan1 down`: {r:?}");
    sh("ip link set vcan1 up");
    let r = h
        .until(
            "link up again",
            10,
            |r| matches!(r, Reading::Link(l) if l.state == LinkState::Up),
        )
        .await;
    assert!(matches!(&r, Reading::Link(l) if l.reconnects >= 1), "{r:?}");
    h.stop().await;
}

#[derive(Default)]
struct Vehicle(Mutex<Vec<f64>>);

impl SimVehicle for Vehicle {
    fn state(&self) -> VehicleState {
        VehicleState {
            battery_v: 14.8,
            ..VehicleState::default()
        }
    }
    fn set_thrust(&self, cmd: &ThrustCommand) {
        *self.0.lock().unwrap() = cmd.thrusters.clone();
    }
    fn set_course(&self, _: Option<CourseCommand>) {}
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
#[ignore = "runs inside vcan-vm (vcan_vm_suite)"]
async fn vm_kernel_slcan_reads_our_twin() {
    if !in_vm() {
        return;
    }
    // Our SLCAN adapter twin on a pty, bridged to twin ESCs on an in-process bus.
    let bus = CanBus::new("vm-slcan");
    let vehicle = Arc::new(Vehicle::default());
    let (stop_tx, stop) = watch::channel(false);
    let pty = PtyPair::open(None).unwrap();
    let slave = pty.slave_path().to_path_buf();
    let (master, guard) = pty.into_parts();
    let adapter = tokio::spawn(slcan_twin::run(master, bus.node(), stop.clone()));
    let escs = tokio::spawn(dronecan_twin::run(
        bus.node(),
        EscTwinConfig::new(&[0, 1], &[]),
        vehicle.clone(),
        EscTwinControl::default(),
        stop.clone(),
    ));
    // The kernel's SLCAN driver on the pty's other end (spec §2.5).
    let mut slcand = Command::new("slcand")
        .args(["-o", "-c", "-s8", "-F"])
        .arg(&slave)
        .arg("slcan0")
        .spawn()
        .unwrap();
    let appeared = tokio::time::timeout(Duration::from_secs(10), async {
        while !Path::new("/sys/class/net/slcan0").exists() {
            tokio::time::sleep(Duration::from_millis(20)).await;
        }
    })
    .await;
    assert!(appeared.is_ok(), "slcand made no slcan0");
    sh("ip link set slcan0 up");
    let mut h = Harness::start(&driver("socketcan:slcan0", &[0, 1]), "escs");
    h.sp.issue(thrust(&[0.5, -0.25]));
    let r = h
        .until(
            "twin esc.Status through the kernel's slcan",
            15,
            |r| matches!(r, Reading::Thruster(t) if t.index == 1 && t.rpm == Some(-750.0)),
        )
        .await;
    // esc.Status carries float16: 14.8 V arrives as 14.796875.
    assert!(
        matches!(&r, Reading::Thruster(t) if t.voltage_v.is_some_and(|v| (v - 14.8).abs() < 0.01)),
        "{r:?}"
    );
    let v = vehicle.0.lock().unwrap().clone();
    assert!(
        (v[0] - 0.5).abs() < 1e-3 && (v[1] + 0.25).abs() < 1e-3,
        "{v:?}"
    );
    h.stop().await;
    let _ = slcand.kill();
    let _ = slcand.wait();
    stop_tx.send(true).unwrap();
    let stats = adapter.await.unwrap().unwrap();
    escs.await.unwrap();
    drop(guard);
    println!("SLCAN adapter twin under the kernel's slcan: {stats:?}");
    // Frames went both ways through the kernel's slcan (the commanded thrust reaching
    // the twin ESCs above is the proof; how many depends on the machine's load).
    assert!(stats.to_bus > 0 && stats.to_host > 0, "{stats:?}");
}
