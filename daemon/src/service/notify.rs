//! systemd's notification protocol (platforms spec §6; STYLE §3): `READY=1` once the
//! configuration is loaded and the sockets are bound, `STATUS=` with the platform state,
//! the helm state and mode whenever it changes, `WATCHDOG=1` from the helm loop only (so
//! a stalled helm trips the watchdog, not just a dead process; a shoreside, which has no
//! helm, kicks it from pShare's tick), `STOPPING=1` on shutdown.
//!
//! Sent with the `sd-notify` crate (plain `KEY=VALUE` datagrams to `$NOTIFY_SOCKET`);
//! without a notify socket every call does nothing, so the same daemon runs outside
//! systemd unchanged. The datagrams go out from a thread of their own: a notify socket
//! that nobody reads blocks its sender once its queue is full, and that must never be
//! the helm loop. A watchdog kick that finds the queue full is dropped (the next one
//! follows half an interval later).

use std::sync::mpsc::{sync_channel, SyncSender, TrySendError};
use std::sync::Mutex;
use std::time::{Duration, Instant};

use sd_notify::NotifyState;

/// One notification for the sender thread.
#[derive(Debug)]
enum Note {
    Ready,
    Stopping,
    Status(String),
    Watchdog,
}

/// The daemon's notifier. Cheap to share (`Arc`).
#[derive(Debug)]
pub struct Notifier {
    enabled: bool,
    watchdog_every: Option<Duration>,
    last_watchdog: Mutex<Option<Instant>>,
    last_status: Mutex<String>,
    tx: Option<SyncSender<Note>>,
}

fn sender_thread() -> Option<SyncSender<Note>> {
    let (tx, rx) = sync_channel::<Note>(64);
    let spawned = std::thread::Builder::new()
        .name("sd-notify".into())
        .spawn(move || {
            for n in rx {
                let r = match &n {
                    Note::Ready => sd_notify::notify(&[NotifyState::Ready]),
                    Note::Stopping => sd_notify::notify(&[NotifyState::Stopping]),
                    Note::Status(s) => sd_notify::notify(&[NotifyState::Status(s)]),
                    Note::Watchdog => sd_notify::notify(&[NotifyState::Watchdog]),
                };
                if let Err(e) = r {
                    tracing::warn!(error = %e, "sd_notify failed");
                }
            }
        });
    match spawned {
        Ok(_) => Some(tx),
        Err(e) => {
            tracing::warn!(error = %e, "no sd_notify thread; notifications are off");
            None
        }
    }
}

impl Notifier {
    /// From the environment systemd gives a service: `NOTIFY_SOCKET`, and
    /// `WATCHDOG_USEC`/`WATCHDOG_PID` for the watchdog (kicked at half its interval).
    pub fn from_env() -> Notifier {
        let enabled = std::env::var_os("NOTIFY_SOCKET").is_some();
        Notifier {
            enabled,
            watchdog_every: sd_notify::watchdog_enabled().map(|d| d / 2),
            last_watchdog: Mutex::new(None),
            last_status: Mutex::new(String::new()),
            tx: if enabled { sender_thread() } else { None },
        }
    }

    /// A notifier that sends nothing (tests, `backseat sim`).
    pub fn disabled() -> Notifier {
        Notifier {
            enabled: false,
            watchdog_every: None,
            last_watchdog: Mutex::new(None),
            last_status: Mutex::new(String::new()),
            tx: None,
        }
    }

    /// Whether a notify socket is configured.
    pub fn enabled(&self) -> bool {
        self.enabled
    }

    /// The watchdog kick interval (half of `WATCHDOG_USEC`), if the watchdog is on.
    pub fn watchdog_every(&self) -> Option<Duration> {
        self.watchdog_every
    }

    /// Queue `n` for the sender thread: waits for room only when `wait` (READY,
    /// STOPPING); otherwise a full queue drops it.
    fn send(&self, n: Note, wait: bool) {
        let Some(tx) = &self.tx else {
            return;
        };
        if wait {
            let _ = tx.send(n);
        } else if let Err(TrySendError::Full(n)) = tx.try_send(n) {
            tracing::debug!(note = ?n, "notify queue full; dropped");
        }
    }

    /// `READY=1`.
    pub fn ready(&self) {
        self.send(Note::Ready, true);
    }

    /// `STOPPING=1`.
    pub fn stopping(&self) {
        self.send(Note::Stopping, true);
    }

    /// `STATUS=<s>`, when it differs from the last one sent.
    pub fn status(&self, s: &str) {
        let mut last = self.last_status.lock().unwrap_or_else(|e| e.into_inner());
        if *last != s {
            last.clear();
            last.push_str(s);
            drop(last);
            self.send(Note::Status(s.to_string()), false);
        }
    }

    /// Called from the helm loop after each tick: `WATCHDOG=1` when half the watchdog
    /// interval has passed since the last one.
    pub fn helm_alive(&self) {
        let Some(every) = self.watchdog_every else {
            return;
        };
        let mut last = self.last_watchdog.lock().unwrap_or_else(|e| e.into_inner());
        let due = last.is_none_or(|t| t.elapsed() >= every);
        if due {
            *last = Some(Instant::now());
            drop(last);
            self.send(Note::Watchdog, false);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_disabled_notifier_sends_nothing_and_dedups_status() {
        let n = Notifier::disabled();
        assert!(!n.enabled());
        n.ready();
        n.status("STANDBY");
        n.status("STANDBY");
        n.helm_alive();
        n.stopping();
        assert_eq!(*n.last_status.lock().unwrap(), "STANDBY");
    }
}
