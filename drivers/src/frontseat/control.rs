//! The control handle of a front-seat twin (platforms spec §1c; the tests' side of a
//! simulated front seat): flags a test flips to make the twin revoke control, stop its
//! navigation, stop acknowledging or drop its link, and the log of every line (or frame)
//! the twin received, so a test can assert what went out on the wire and what did not.
//!
//! One handle serves every twin: each reads the flags it has a use for. Clones share the
//! state. Waiting is event driven ([`TwinControl::wait_for`] wakes on every new line).

use std::sync::{Arc, Mutex, MutexGuard};
use std::time::Duration;

use tokio::sync::{watch, Notify};

/// What a test can switch on a twin.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Flags {
    /// The link is up: the twin accepts connections (or answers, or sends frames). Off:
    /// it closes what is open and refuses new ones.
    pub link: bool,
    /// The back seat has control (a grant, an RC transmitter that is not driving, an Iver
    /// mode that accepts commands). Off: the twin revokes it.
    pub control: bool,
    /// The twin sends navigation.
    pub nav: bool,
    /// The twin acts on (and acknowledges) commands. Off: it ignores them.
    pub acting: bool,
    /// The Iver's mode character while `control` is off (`P` parking, `S` stopped, ...).
    pub revoked_mode: char,
}

impl Default for Flags {
    fn default() -> Self {
        Flags {
            link: true,
            control: true,
            nav: true,
            acting: true,
            revoked_mode: 'P',
        }
    }
}

#[derive(Debug, Default)]
struct Log {
    lines: Vec<String>,
    connections: u64,
}

/// A twin's control handle.
#[derive(Debug, Clone)]
pub struct TwinControl {
    flags: Arc<watch::Sender<Flags>>,
    log: Arc<Mutex<Log>>,
    new_line: Arc<Notify>,
}

impl Default for TwinControl {
    fn default() -> Self {
        TwinControl::new(Flags::default())
    }
}

impl TwinControl {
    /// A handle starting with `flags`.
    pub fn new(flags: Flags) -> TwinControl {
        TwinControl {
            flags: Arc::new(watch::channel(flags).0),
            log: Arc::new(Mutex::new(Log::default())),
            new_line: Arc::new(Notify::new()),
        }
    }

    fn log(&self) -> MutexGuard<'_, Log> {
        // The log is appended to in short sections that leave it consistent.
        self.log.lock().unwrap_or_else(|e| e.into_inner())
    }

    /// The flags now.
    pub fn flags(&self) -> Flags {
        self.flags.borrow().clone()
    }

    /// Change the flags.
    pub fn update(&self, f: impl FnOnce(&mut Flags)) {
        self.flags.send_modify(f);
    }

    /// Bring the link up or drop it.
    pub fn set_link(&self, up: bool) {
        self.update(|f| f.link = up);
    }

    /// Grant or revoke control.
    pub fn set_control(&self, granted: bool) {
        self.update(|f| f.control = granted);
    }

    /// Send navigation or stop.
    pub fn set_nav(&self, on: bool) {
        self.update(|f| f.nav = on);
    }

    /// Act on commands or ignore them.
    pub fn set_acting(&self, on: bool) {
        self.update(|f| f.acting = on);
    }

    /// For the twin: a receiver that wakes on every change.
    pub fn subscribe(&self) -> watch::Receiver<Flags> {
        self.flags.subscribe()
    }

    /// For the twin: record a line received from the back seat.
    pub fn record(&self, line: impl Into<String>) {
        self.log().lines.push(line.into());
        self.new_line.notify_waiters();
    }

    /// For the twin: count a connection (or a new peer).
    pub fn connected(&self) {
        self.log().connections += 1;
        self.new_line.notify_waiters();
    }

    /// Connections accepted so far.
    pub fn connections(&self) -> u64 {
        self.log().connections
    }

    /// Every line received so far.
    pub fn received(&self) -> Vec<String> {
        self.log().lines.clone()
    }

    /// How many lines have been received (a mark for [`Self::received_since`]).
    pub fn mark(&self) -> usize {
        self.log().lines.len()
    }

    /// The lines received after `mark`.
    pub fn received_since(&self, mark: usize) -> Vec<String> {
        let l = self.log();
        l.lines
            .get(mark..)
            .map(<[String]>::to_vec)
            .unwrap_or_default()
    }

    /// Wait until `pred` holds for the lines received after `mark` (checked at once and on
    /// every new line or connection), for at most `timeout`; the lines, or `None` on
    /// timeout.
    pub async fn wait_for(
        &self,
        mark: usize,
        timeout: Duration,
        mut pred: impl FnMut(&[String]) -> bool,
    ) -> Option<Vec<String>> {
        let deadline = tokio::time::Instant::now() + timeout;
        loop {
            let notified = self.new_line.notified();
            tokio::pin!(notified);
            notified.as_mut().enable();
            let lines = self.received_since(mark);
            if pred(&lines) {
                return Some(lines);
            }
            if tokio::time::timeout_at(deadline, notified).await.is_err() {
                return None;
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[tokio::test]
    async fn records_and_waits() {
        let c = TwinControl::default();
        let c2 = c.clone();
        let m = c.mark();
        let t = tokio::spawn(async move {
            c2.wait_for(m, Duration::from_secs(5), |l| l.iter().any(|s| s == "b"))
                .await
        });
        tokio::task::yield_now().await;
        c.record("a");
        c.record("b");
        assert_eq!(t.await.unwrap().unwrap(), ["a", "b"]);
        assert!(c
            .wait_for(c.mark(), Duration::from_millis(10), |l| !l.is_empty())
            .await
            .is_none());
        let mut rx = c.subscribe();
        c.set_control(false);
        rx.changed().await.unwrap();
        assert!(!rx.borrow().control);
    }
}
