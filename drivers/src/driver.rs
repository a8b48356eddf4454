//! What every driver is (STYLE §2.3, §2.5, §3): a task that owns one device's link, decodes
//! what the device says into [`Reading`]s and turns the latest [`Setpoint`] (and one-off
//! [`Request`]s) into the device's protocol. It takes plain channel ends ([`DriverIo`]) and
//! never sees the daemon's bus, so a unit test can drive it with channels and a twin.
//!
//! The contract a driver keeps:
//! * it reports its link with [`Reading::Link`] when the link changes state (and may
//!   report it periodically with its counters);
//! * it sends the **latest** setpoint at its own rate, and at once when it changes
//!   ([`SetpointRx::changed`]); a setpoint older than the driver's command timeout is
//!   treated as [`Setpoint::Stop`] (so a stalled daemon stops the thrusters even where the
//!   device has no timeout of its own);
//! * when shutdown is signalled it sends the device the safe state (stop) once, best
//!   effort, and returns `Ok(())`;
//! * it never panics on device input; a lost link is retried with backoff inside the
//!   driver ([`crate::backoff::reconnecting`]), so the daemon restarts a driver task only
//!   when it returned an error or panicked.

use std::future::Future;
use std::pin::Pin;
use std::sync::Arc;
use std::time::Duration;

use backseat_protocols::msg::{Reading, Request, Setpoint};
use thiserror::Error;
use tokio::sync::{mpsc, watch};
use tokio::time::Instant;

/// Which driver a reading came from: its index in the platform's driver list.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub struct DriverId(pub u16);

/// A reading and the driver that made it.
#[derive(Debug, Clone, PartialEq)]
pub struct Tagged {
    /// The driver.
    pub driver: DriverId,
    /// What it read.
    pub reading: Reading,
}

/// The sending end of the readings channel, tagging each reading with its driver.
#[derive(Debug, Clone)]
pub struct ReadingTx {
    driver: DriverId,
    tx: mpsc::Sender<Tagged>,
}

/// The daemon side stopped listening (it is shutting down).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Error)]
#[error("the readings channel is closed")]
pub struct Closed;

impl ReadingTx {
    /// Send one reading (waits when the channel is full: the adapter drains it quickly).
    pub async fn send(&self, reading: Reading) -> Result<(), Closed> {
        self.tx
            .send(Tagged {
                driver: self.driver,
                reading,
            })
            .await
            .map_err(|_| Closed)
    }

    /// The driver this sender tags readings with.
    pub fn driver(&self) -> DriverId {
        self.driver
    }
}

/// The setpoint as the adapter last issued it.
#[derive(Debug, Clone, PartialEq)]
pub struct Command {
    /// What to do.
    pub setpoint: Setpoint,
    /// When it was issued (tokio time, so tests can pause and advance it).
    pub issued: Instant,
}

impl Command {
    /// A stop issued now.
    pub fn stop_now() -> Command {
        Command {
            setpoint: Setpoint::Stop,
            issued: Instant::now(),
        }
    }
}

/// The receiving end of the setpoint: always the latest one.
#[derive(Debug, Clone)]
pub struct SetpointRx(watch::Receiver<Command>);

impl SetpointRx {
    /// The setpoint to send now: the latest, or [`Setpoint::Stop`] when it is older than
    /// `timeout` (the daemon stopped issuing).
    pub fn current(&self, timeout: Duration) -> Setpoint {
        let c = self.0.borrow();
        if c.issued.elapsed() > timeout {
            Setpoint::Stop
        } else {
            c.setpoint.clone()
        }
    }

    /// The latest command with its issue time.
    pub fn latest(&self) -> Command {
        self.0.borrow().clone()
    }

    /// Wait for a new setpoint; `Err` when the adapter is gone.
    pub async fn changed(&mut self) -> Result<(), Closed> {
        self.0.changed().await.map_err(|_| Closed)
    }
}

/// The sending end of the setpoint (held by the daemon's platform adapter).
#[derive(Debug)]
pub struct SetpointTx(watch::Sender<Command>);

impl SetpointTx {
    /// Issue a setpoint now. Drivers wake at once if it differs from the last one;
    /// re-issuing the same setpoint only refreshes its time (keeps it from going stale).
    pub fn issue(&self, setpoint: Setpoint) {
        let now = Instant::now();
        self.0.send_if_modified(|c| {
            let changed = c.setpoint != setpoint;
            c.setpoint = setpoint;
            c.issued = now;
            changed
        });
    }

    /// A new receiver (for a driver, or a restarted one).
    pub fn subscribe(&self) -> SetpointRx {
        SetpointRx(self.0.subscribe())
    }
}

/// A setpoint channel starting at [`Setpoint::Stop`].
pub fn setpoint_channel() -> (SetpointTx, SetpointRx) {
    let (tx, rx) = watch::channel(Command::stop_now());
    (SetpointTx(tx), SetpointRx(rx))
}

/// A readings channel for the drivers of one platform; [`readings_for`] makes each
/// driver's tagged sender.
pub fn readings_channel(capacity: usize) -> (mpsc::Sender<Tagged>, mpsc::Receiver<Tagged>) {
    mpsc::channel(capacity.max(1))
}

/// The sender for driver `id` on `tx`.
pub fn readings_for(tx: &mpsc::Sender<Tagged>, id: DriverId) -> ReadingTx {
    ReadingTx {
        driver: id,
        tx: tx.clone(),
    }
}

/// Everything a running driver is given.
#[derive(Debug)]
pub struct DriverIo {
    /// The driver's configured name (for logs).
    pub name: Arc<str>,
    /// Where readings go.
    pub readings: ReadingTx,
    /// The latest setpoint.
    pub setpoint: SetpointRx,
    /// One-off requests.
    pub requests: mpsc::Receiver<Request>,
    /// Becomes `true` when the daemon shuts down.
    pub shutdown: watch::Receiver<bool>,
}

impl DriverIo {
    /// Whether shutdown has been signalled.
    pub fn is_shutting_down(&self) -> bool {
        *self.shutdown.borrow()
    }

    /// Resolves when shutdown is signalled (or the daemon side is gone). Inside a
    /// `select!` that also uses other fields of the [`DriverIo`], call
    /// [`shutdown_signalled`] on `&mut io.shutdown` instead.
    pub async fn shutdown_signalled(&mut self) {
        shutdown_signalled(&mut self.shutdown).await
    }
}

/// Resolves when `rx` says shutdown (or its sender is gone).
pub async fn shutdown_signalled(rx: &mut watch::Receiver<bool>) {
    while !*rx.borrow() {
        if rx.changed().await.is_err() {
            return;
        }
    }
}

/// How a driver failed, for the supervisor's choice between restarting and giving up.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
#[non_exhaustive]
pub enum ErrorKind {
    /// The link is gone and could not be restored.
    Disconnected,
    /// The device stopped answering.
    Timeout,
    /// The device sends what cannot be understood.
    Malformed,
    /// The configuration cannot work (a bad path, an impossible baud rate): restarting
    /// will not help.
    Config,
    /// Any other IO failure.
    Io,
}

/// A driver's error.
#[derive(Debug, Clone, Error)]
#[error("{kind:?}: {message}")]
pub struct DriverError {
    /// What kind of failure.
    pub kind: ErrorKind,
    /// In words.
    pub message: String,
}

impl DriverError {
    /// An error of `kind`.
    pub fn new(kind: ErrorKind, message: impl Into<String>) -> DriverError {
        DriverError {
            kind,
            message: message.into(),
        }
    }

    /// A configuration error (not worth restarting for).
    pub fn config(message: impl Into<String>) -> DriverError {
        DriverError::new(ErrorKind::Config, message)
    }

    /// The kind, for the supervisor.
    pub fn kind(&self) -> ErrorKind {
        self.kind
    }
}

impl From<std::io::Error> for DriverError {
    fn from(e: std::io::Error) -> DriverError {
        let kind = match e.kind() {
            std::io::ErrorKind::TimedOut => ErrorKind::Timeout,
            std::io::ErrorKind::InvalidData => ErrorKind::Malformed,
            std::io::ErrorKind::NotFound | std::io::ErrorKind::PermissionDenied => {
                ErrorKind::Disconnected
            }
            _ => ErrorKind::Io,
        };
        DriverError::new(kind, e.to_string())
    }
}

impl From<Closed> for DriverError {
    fn from(_: Closed) -> DriverError {
        DriverError::new(ErrorKind::Disconnected, "the daemon side closed")
    }
}

/// Which setpoints a driver turns into commands.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Accepts {
    /// None: a sensor (GPS, compass).
    Nothing,
    /// [`Setpoint::Thrust`]: the driver drives thrusters itself (ESCs, a front seat taking
    /// per-thruster commands such as the Heron's `$PYDIR`).
    Thrust,
    /// [`Setpoint::Course`]: the vehicle runs its own loops (an autopilot, most front seats).
    Course,
}

/// A driver's running task.
pub type DriverTask = Pin<Box<dyn Future<Output = Result<(), DriverError>> + Send>>;

/// A configured driver: the supervisor calls [`Driver::start`] for the first run and for
/// every restart, with fresh channel ends each time.
pub trait Driver: Send + Sync {
    /// The family (`nmea`, `dronecan`, `mavlink`, `heron`, ...), for logs and health names.
    fn kind(&self) -> &'static str;
    /// A one-line description of the link (`serial:/dev/ttyUSB0:4800`).
    fn describe(&self) -> String;
    /// Which setpoints it takes. The platform adapter gives every driver that accepts
    /// something the matching form of the current command ([`Setpoint::Stop`] whenever the
    /// back seat may not command).
    fn accepts(&self) -> Accepts;
    /// Start the driver.
    fn start(&self, io: DriverIo) -> DriverTask;
}

#[cfg(test)]
mod tests {
    use super::*;
    use backseat_protocols::msg::{CourseCommand, LinkHealth, LinkState};

    #[tokio::test(start_paused = true)]
    async fn setpoints_go_stale_and_wake_drivers() {
        let (tx, mut rx) = setpoint_channel();
        assert_eq!(rx.current(Duration::from_secs(1)), Setpoint::Stop);
        let course = Setpoint::Course(CourseCommand {
            heading_deg: 90.0,
            speed_mps: 1.5,
            depth_m: None,
        });
        tx.issue(course.clone());
        tokio::time::timeout(Duration::from_millis(10), rx.changed())
            .await
            .expect("woken")
            .expect("open");
        assert_eq!(rx.current(Duration::from_secs(1)), course);
        tokio::time::advance(Duration::from_millis(1500)).await;
        assert_eq!(rx.current(Duration::from_secs(1)), Setpoint::Stop);
        // The same setpoint refreshes the time without waking anyone.
        tx.issue(course.clone());
        assert_eq!(rx.current(Duration::from_secs(1)), course);
        assert!(
            tokio::time::timeout(Duration::from_millis(10), rx.changed())
                .await
                .is_err(),
            "an unchanged setpoint must not wake the driver"
        );
        drop(tx);
        assert_eq!(rx.changed().await, Err(Closed));
    }

    #[tokio::test]
    async fn readings_are_tagged() {
        let (tx, mut rx) = readings_channel(4);
        let a = readings_for(&tx, DriverId(3));
        a.send(Reading::Link(LinkHealth::new(LinkState::Up)))
            .await
            .unwrap();
        let t = rx.recv().await.unwrap();
        assert_eq!(t.driver, DriverId(3));
        drop(rx);
        assert_eq!(
            a.send(Reading::Link(LinkHealth::new(LinkState::Down)))
                .await,
            Err(Closed)
        );
    }

    #[test]
    fn io_errors_map_to_kinds() {
        let e: DriverError = std::io::Error::new(std::io::ErrorKind::TimedOut, "t").into();
        assert_eq!(e.kind(), ErrorKind::Timeout);
        let e: DriverError = std::io::Error::new(std::io::ErrorKind::NotFound, "gone").into();
        assert_eq!(e.kind(), ErrorKind::Disconnected);
        assert_eq!(DriverError::config("x").kind(), ErrorKind::Config);
    }
}
