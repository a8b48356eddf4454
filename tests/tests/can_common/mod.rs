//! What the CAN driver tests share (`can_peer_slcan.rs`, `can_vcan.rs`): a driver run
//! on plain channels, waiting for readings, and the independent pydronecan ESC peer
//! (`tests/peers/dronecan_esc_peer.py`).
#![allow(dead_code)]

use std::process::{Child, Command, Stdio};
use std::time::Duration;

use backseat_drivers::driver::{
    readings_channel, readings_for, setpoint_channel, SetpointTx, Tagged,
};
use backseat_drivers::{Driver, DriverError, DriverId, DriverIo};
use backseat_protocols::msg::Reading;
use tokio::sync::{mpsc, watch};

/// A driver running on channels.
pub struct Harness {
    /// Its readings.
    pub rx: mpsc::Receiver<Tagged>,
    /// Its setpoint.
    pub sp: SetpointTx,
    stop: watch::Sender<bool>,
    task: tokio::task::JoinHandle<Result<(), DriverError>>,
}

impl Harness {
    /// Start `driver` as `name`.
    pub fn start(driver: &dyn Driver, name: &str) -> Harness {
        let (tx, rx) = readings_channel(4096);
        let (sp, sp_rx) = setpoint_channel();
        let (_rq_tx, rq_rx) = mpsc::channel(1);
        let (stop, stop_rx) = watch::channel(false);
        let task = tokio::spawn(driver.start(DriverIo {
            name: name.into(),
            readings: readings_for(&tx, DriverId(0)),
            setpoint: sp_rx,
            requests: rq_rx,
            shutdown: stop_rx,
        }));
        Harness { rx, sp, stop, task }
    }

    /// The first reading within `secs` for which `what` holds (panics otherwise,
    /// naming `label`).
    pub async fn until(
        &mut self,
        label: &str,
        secs: u64,
        what: impl Fn(&Reading) -> bool,
    ) -> Reading {
        let wait = async {
            loop {
                match self.rx.recv().await {
                    Some(t) if what(&t.reading) => return t.reading,
                    Some(_) => {}
                    None => panic!("{label}: the driver ended"),
                }
            }
        };
        match tokio::time::timeout(Duration::from_secs(secs), wait).await {
            Ok(r) => r,
            Err(_) => panic!("{label}: not within {secs} s"),
        }
    }

    /// Stop the driver and check it ended cleanly.
    pub async fn stop(self) {
        self.stop.send(true).unwrap();
        self.task.await.unwrap().unwrap();
    }
}

/// Start the pydronecan ESC peer on `iface` (node `node`, ESC index `esc`) for `secs`
/// seconds; `None` (after a skip message) without the peer venv.
pub fn esc_peer(iface: &str, node: u8, esc: u8, secs: f64) -> Option<Child> {
    let py = backseat_e2e::peer_python("pydronecan ESC peer")?;
    let child = Command::new(py)
        .arg(backseat_e2e::peers_dir().join("dronecan_esc_peer.py"))
        .args([
            iface,
            &node.to_string(),
            &esc.to_string(),
            &secs.to_string(),
        ])
        .stdin(Stdio::null())
        .stdout(Stdio::piped())
        .stderr(if std::env::var_os("BACKSEAT_PEER_STDERR").is_some() {
            Stdio::inherit()
        } else {
            Stdio::piped()
        })
        .spawn()
        .expect("python starts");
    Some(child)
}

/// The peer's output once it ended (it runs for the seconds it was given).
pub async fn peer_output(child: Child) -> String {
    let out = tokio::task::spawn_blocking(move || child.wait_with_output())
        .await
        .unwrap()
        .unwrap();
    let text = String::from_utf8_lossy(&out.stdout).to_string();
    assert!(
        out.status.success() && text.contains("END"),
        "the peer failed: {}\n{text}\n{}",
        out.status,
        String::from_utf8_lossy(&out.stderr)
    );
    text
}
