//! Reconnect with backoff: the one helper every driver uses to keep its link, so an
//! unplugged USB adapter, a restarted front seat or a vehicle that reboots comes back
//! without restarting the daemon (platforms spec §7: EOF and EIO both mean "disconnected,
//! retry").
//!
//! [`Backoff`] doubles the wait from `initial` up to `max` and resets once a session has
//! lasted `stable_after`; [`reconnecting`] runs open → session → wait in a loop, reporting
//! every link state change as a [`Reading::Link`], until shutdown or a configuration error.
//! No randomness: the schedule is the same every run (tests advance tokio's paused clock).

use std::time::Duration;

use backseat_protocols::msg::{LinkHealth, LinkState, Reading};
use tokio::time::Instant;

use crate::driver::{DriverError, DriverIo, ErrorKind};

/// Backoff settings.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BackoffConfig {
    /// First wait after a failure.
    pub initial: Duration,
    /// Longest wait.
    pub max: Duration,
    /// A session that lasted this long resets the wait to `initial`.
    pub stable_after: Duration,
}

impl Default for BackoffConfig {
    fn default() -> Self {
        BackoffConfig {
            initial: Duration::from_millis(250),
            max: Duration::from_secs(10),
            stable_after: Duration::from_secs(10),
        }
    }
}

/// The wait before the next attempt.
#[derive(Debug, Clone)]
pub struct Backoff {
    cfg: BackoffConfig,
    next: Duration,
}

impl Backoff {
    /// A backoff starting at `cfg.initial`.
    pub fn new(cfg: BackoffConfig) -> Backoff {
        Backoff {
            next: cfg.initial,
            cfg,
        }
    }

    /// The wait to use now; the one after it doubles, up to `max`.
    pub fn next_delay(&mut self) -> Duration {
        let d = self.next;
        self.next = (self.next * 2).min(self.cfg.max).max(self.cfg.initial);
        d
    }

    /// Back to `initial` (after a stable session).
    pub fn reset(&mut self) {
        self.next = self.cfg.initial;
    }

    /// Account for a session of length `lasted`: a stable one resets the wait.
    pub fn session_ended(&mut self, lasted: Duration) {
        if lasted >= self.cfg.stable_after {
            self.reset();
        }
    }
}

/// How a session ended.
#[derive(Debug)]
pub enum SessionEnd {
    /// The link was lost (EOF, EIO, reset): reconnect.
    Lost(String),
    /// Shutdown was signalled and the safe state was sent: stop.
    Shutdown,
}

/// A driver's connect-and-run cycle, for [`reconnecting`].
pub trait Session: Send {
    /// The open link (a stream, a socket, a CAN interface, ...).
    type Link: Send;
    /// Open the link. A [`ErrorKind::Config`] error ends the driver; any other is retried.
    fn open(&mut self)
        -> impl std::future::Future<Output = Result<Self::Link, DriverError>> + Send;
    /// Run on the open link until it is lost or shutdown comes, signalled or seen as the
    /// daemon's end of a channel gone; either way of shutdown sends the device the safe
    /// state before returning. `health` holds the counters reported with link changes.
    fn run(
        &mut self,
        link: Self::Link,
        io: &mut DriverIo,
        health: &mut LinkHealth,
    ) -> impl std::future::Future<Output = SessionEnd> + Send;
}

/// Keep a link: open it, run the session on it, and when the session reports the link
/// lost (or opening fails) wait with backoff and try again, until shutdown. Every state
/// change is reported as a [`Reading::Link`] carrying the session's counters. A
/// configuration error from [`Session::open`] (e.g. an impossible baud rate) ends the
/// driver with that error.
pub async fn reconnecting<T: Session>(
    io: &mut DriverIo,
    cfg: BackoffConfig,
    session: &mut T,
) -> Result<(), DriverError> {
    let mut backoff = Backoff::new(cfg);
    let mut health = LinkHealth::new(LinkState::Connecting);
    let mut first = true;
    loop {
        if io.is_shutting_down() {
            return Ok(());
        }
        report(io, &health).await?;
        let opened = tokio::select! {
            r = session.open() => r,
            _ = io.shutdown_signalled() => return Ok(()),
        };
        match opened {
            Ok(link) => {
                if !first {
                    health.reconnects += 1;
                }
                first = false;
                health.state = LinkState::Up;
                health.detail.clear();
                report(io, &health).await?;
                let t0 = Instant::now();
                let end = session.run(link, io, &mut health).await;
                backoff.session_ended(t0.elapsed());
                match end {
                    SessionEnd::Shutdown => return Ok(()),
                    SessionEnd::Lost(why) => {
                        tracing::warn!(driver = %io.name, reason = %why, "link lost");
                        health.state = LinkState::Down;
                        health.detail = why;
                    }
                }
            }
            Err(e) if e.kind == ErrorKind::Config => return Err(e),
            Err(e) => {
                tracing::debug!(driver = %io.name, error = %e, "open failed");
                health.state = LinkState::Down;
                health.detail = e.message;
            }
        }
        report(io, &health).await?;
        let wait = backoff.next_delay();
        tokio::select! {
            _ = tokio::time::sleep(wait) => {}
            _ = io.shutdown_signalled() => return Ok(()),
        }
        health.state = LinkState::Connecting;
    }
}

async fn report(io: &DriverIo, health: &LinkHealth) -> Result<(), DriverError> {
    io.readings.send(Reading::Link(health.clone())).await?;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::driver::{readings_channel, readings_for, setpoint_channel, DriverId};
    use std::sync::atomic::{AtomicU32, Ordering};
    use std::sync::Arc;
    use tokio::sync::{mpsc, watch};

    /// Fails to open on the second try, loses the link on the first three sessions, then
    /// runs until shutdown.
    struct Flaky(Arc<AtomicU32>);

    impl Session for Flaky {
        type Link = u32;
        async fn open(&mut self) -> Result<u32, DriverError> {
            let n = self.0.fetch_add(1, Ordering::SeqCst);
            if n == 1 {
                Err(DriverError::new(ErrorKind::Io, "busy"))
            } else {
                Ok(n)
            }
        }
        async fn run(&mut self, n: u32, io: &mut DriverIo, _h: &mut LinkHealth) -> SessionEnd {
            if n < 3 {
                SessionEnd::Lost(format!("eof {n}"))
            } else {
                io.shutdown_signalled().await;
                SessionEnd::Shutdown
            }
        }
    }

    struct BadConfig;

    impl Session for BadConfig {
        type Link = ();
        async fn open(&mut self) -> Result<(), DriverError> {
            Err(DriverError::config("no such baud rate"))
        }
        async fn run(&mut self, _: (), _: &mut DriverIo, _: &mut LinkHealth) -> SessionEnd {
            SessionEnd::Shutdown
        }
    }

    #[test]
    fn backoff_doubles_caps_and_resets() {
        let mut b = Backoff::new(BackoffConfig {
            initial: Duration::from_millis(100),
            max: Duration::from_millis(700),
            stable_after: Duration::from_secs(5),
        });
        let seq: Vec<u128> = (0..6).map(|_| b.next_delay().as_millis()).collect();
        assert_eq!(seq, [100, 200, 400, 700, 700, 700]);
        b.session_ended(Duration::from_secs(1));
        assert_eq!(b.next_delay().as_millis(), 700);
        b.session_ended(Duration::from_secs(6));
        assert_eq!(b.next_delay().as_millis(), 100);
    }

    #[tokio::test(start_paused = true)]
    async fn reconnects_until_shutdown_and_reports_states() {
        let (tx, mut rx) = readings_channel(64);
        let (_sp_tx, sp_rx) = setpoint_channel();
        let (_rq_tx, rq_rx) = mpsc::channel(1);
        let (stop_tx, stop_rx) = watch::channel(false);
        let mut io = DriverIo {
            name: "t".into(),
            readings: readings_for(&tx, DriverId(0)),
            setpoint: sp_rx,
            requests: rq_rx,
            shutdown: stop_rx,
        };
        let opens = Arc::new(AtomicU32::new(0));
        let mut s = Flaky(opens.clone());
        let task =
            tokio::spawn(
                async move { reconnecting(&mut io, BackoffConfig::default(), &mut s).await },
            );
        // Let it fail twice and connect a third time, then stop it.
        for _ in 0..10 {
            tokio::time::advance(Duration::from_secs(1)).await;
            tokio::task::yield_now().await;
        }
        stop_tx.send(true).unwrap();
        task.await.unwrap().unwrap();
        assert_eq!(opens.load(Ordering::SeqCst), 4);
        let mut states = Vec::new();
        while let Ok(t) = rx.try_recv() {
            if let Reading::Link(h) = t.reading {
                states.push((h.state, h.reconnects));
            }
        }
        assert!(states.contains(&(LinkState::Up, 0)), "{states:?}");
        assert!(states.contains(&(LinkState::Down, 0)), "{states:?}");
        assert_eq!(states.last().map(|s| s.1), Some(2), "{states:?}");
    }

    #[tokio::test]
    async fn config_errors_end_the_driver() {
        let (tx, _rx) = readings_channel(64);
        let (_sp_tx, sp_rx) = setpoint_channel();
        let (_rq_tx, rq_rx) = mpsc::channel(1);
        let (_stop_tx, stop_rx) = watch::channel(false);
        let mut io = DriverIo {
            name: "t".into(),
            readings: readings_for(&tx, DriverId(0)),
            setpoint: sp_rx,
            requests: rq_rx,
            shutdown: stop_rx,
        };
        let r = reconnecting(&mut io, BackoffConfig::default(), &mut BadConfig).await;
        assert_eq!(r.unwrap_err().kind(), ErrorKind::Config);
    }
}
