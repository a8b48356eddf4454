//! systemd's notification protocol (platforms spec §6; STYLE §3): `READY=1` once the
//! configuration is loaded and the sockets are bound, `STATUS=` with the platform state,
//! the helm state and mode whenever it changes, `WATCHDOG=1` from the helm loop only (so
//! a stalled helm trips the watchdog, not just a dead process), `STOPPING=1` on shutdown.
//!
//! Sent with the `sd-notify` crate (plain `KEY=VALUE` datagrams to `$NOTIFY_SOCKET`);
//! without a notify socket every call does nothing, so the same daemon runs outside
//! systemd unchanged.

use std::sync::Mutex;
use std::time::{Duration, Instant};

use sd_notify::NotifyState;

/// The daemon's notifier. Cheap to share (`Arc`).
#[derive(Debug)]
pub struct Notifier {
    enabled: bool,
    watchdog_every: Option<Duration>,
    last_watchdog: Mutex<Option<Instant>>,
    last_status: Mutex<String>,
}

impl Notifier {
    /// From the environment systemd gives a service: `NOTIFY_SOCKET`, and
    /// `WATCHDOG_USEC`/`WATCHDOG_PID` for the watchdog (kicked at half its interval).
    pub fn from_env() -> Notifier {
        Notifier {
            enabled: std::env::var_os("NOTIFY_SOCKET").is_some(),
            watchdog_every: sd_notify::watchdog_enabled().map(|d| d / 2),
            last_watchdog: Mutex::new(None),
            last_status: Mutex::new(String::new()),
        }
    }

    /// A notifier that sends nothing (tests, `backseat sim`).
    pub fn disabled() -> Notifier {
        Notifier {
            enabled: false,
            watchdog_every: None,
            last_watchdog: Mutex::new(None),
            last_status: Mutex::new(String::new()),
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

    fn send(&self, states: &[NotifyState<'_>]) {
        if !self.enabled {
            return;
        }
        if let Err(e) = sd_notify::notify(states) {
            tracing::warn!(error = %e, "sd_notify failed");
        }
    }

    /// `READY=1`.
    pub fn ready(&self) {
        self.send(&[NotifyState::Ready]);
    }

    /// `STOPPING=1`.
    pub fn stopping(&self) {
        self.send(&[NotifyState::Stopping]);
    }

    /// `STATUS=<s>`, when it differs from the last one sent.
    pub fn status(&self, s: &str) {
        let mut last = self.last_status.lock().unwrap_or_else(|e| e.into_inner());
        if *last != s {
            last.clear();
            last.push_str(s);
            drop(last);
            self.send(&[NotifyState::Status(s)]);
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
            self.send(&[NotifyState::Watchdog]);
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
