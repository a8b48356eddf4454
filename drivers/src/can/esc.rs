//! What the CAN thruster drivers share (platforms spec §2.1 "Operation", §1c): the watch
//! over ESCs that stop reporting, the fault it posts, and the config errors of the
//! driver tables.
//!
//! An ESC is *fresh* while its status (DroneCAN esc.Status, VESC STATUS frames) keeps
//! arriving within `timeout`. Whenever the set of silent ESCs changes the driver posts
//! `<NAME>_FAULT` (a [`Reading::Var`]): `ok`, or e.g. `esc 3 (thruster 1) silent for
//! 1.2 s`. With `stop_on_silent` (the default) the driver also reports its vehicle
//! side as a front seat ([`Reading::FrontSeat`]): `AcceptingCommands` while every ESC
//! is fresh, `NotConnected` (with the fault as the detail) once an ESC has been silent
//! for `timeout` (or never heard for `timeout` after the link opened), and whenever the
//! link is lost. The daemon's safety core then leaves COMMAND for
//! FS_ERROR:FS_NOT_CONNECTED (so every driver gets a stop: zero thrust everywhere) and
//! comes back through STANDBY and LISTEN to COMMAND on its own once the ESC reports
//! again. We use the front-seat state rather than `ignoring_commands` because a silent
//! ESC is an unreachable actuator, which is what NOT_CONNECTED means; FS_ERROR's way
//! back is the same. While the driver starts and during the first `timeout` of a
//! session, before every ESC has reported, the state is `Idle` ("waiting for ..."): the
//! safety core does not command then, but it is no error either (a vehicle whose GPS
//! comes up before its ESCs does not flash FS_ERROR at start-up).
//!
//! The adapter takes the front-seat state from the first driver in the config that
//! reports one, so a vehicle with one CAN thruster driver and sensors is covered; two
//! CAN thruster drivers on one vehicle would need the adapter to combine their states.

use std::time::Duration;

use backseat_protocols::msg::{FrontSeatState, FrontSeatStatus, Reading, VarValue};
use thiserror::Error;
use tokio::time::Instant;

use crate::driver::{Closed, DriverIo};

/// A driver table value that cannot work.
#[derive(Debug, Clone, PartialEq, Eq, Error)]
#[error("{key} = {value}: {reason}")]
pub struct EscConfigError {
    /// The key at fault (within the driver's table).
    pub key: &'static str,
    /// Its value.
    pub value: String,
    /// Why.
    pub reason: String,
}

impl EscConfigError {
    /// An error for `key`.
    pub fn new(key: &'static str, value: impl ToString, reason: impl Into<String>) -> Self {
        EscConfigError {
            key,
            value: value.to_string(),
            reason: reason.into(),
        }
    }
}

/// A positive number of seconds as a duration.
pub fn seconds(key: &'static str, v: f64) -> Result<Duration, EscConfigError> {
    if v.is_finite() && v > 0.0 && v < 1e6 {
        Ok(Duration::from_secs_f64(v))
    } else {
        Err(EscConfigError::new(key, v, "must be > 0 seconds"))
    }
}

/// A rate in Hz within `lo..=hi`, as its period.
pub fn rate(key: &'static str, hz: f64, lo: f64, hi: f64) -> Result<Duration, EscConfigError> {
    if hz.is_finite() && (lo..=hi).contains(&hz) {
        Ok(Duration::from_secs_f64(1.0 / hz))
    } else {
        Err(EscConfigError::new(
            key,
            hz,
            format!("must be {lo}…{hi} Hz"),
        ))
    }
}

/// The watch over a driver's ESCs (see the module doc).
#[derive(Debug)]
pub struct EscHealth {
    labels: Vec<String>,
    timeout: Duration,
    stop_on_silent: bool,
    var: String,
    last: Vec<Option<Instant>>,
    since: Instant,
    posted_text: Option<String>,
    posted_state: Option<FrontSeatState>,
}

impl EscHealth {
    /// A watch over ESCs named by `labels` (by thruster index), posting
    /// `<DRIVER>_FAULT`.
    pub fn new(driver: &str, labels: Vec<String>, timeout: Duration, stop_on_silent: bool) -> Self {
        let n = labels.len();
        EscHealth {
            labels,
            timeout,
            stop_on_silent,
            var: format!("{}_FAULT", driver.to_ascii_uppercase()),
            last: vec![None; n],
            since: Instant::now(),
            posted_text: None,
            posted_state: None,
        }
    }

    /// The fault variable's name.
    pub fn var_name(&self) -> &str {
        &self.var
    }

    /// ESC `i` (thruster index) reported now.
    pub fn seen(&mut self, i: usize) {
        if let Some(t) = self.last.get_mut(i) {
            *t = Some(Instant::now());
        }
    }

    /// Forget every ESC (a new session): each has `timeout` to report.
    pub fn reset(&mut self) {
        self.last.iter_mut().for_each(|t| *t = None);
        self.since = Instant::now();
    }

    /// Whether an ESC is overdue: silent for `timeout`, or never heard `timeout` after
    /// the session began.
    fn overdue(&self, t: Option<Instant>, now: Instant) -> bool {
        now.duration_since(t.unwrap_or(self.since)) > self.timeout
    }

    /// Whether every ESC is fresh, and the fault text (`ok` when none).
    pub fn status(&self) -> (bool, String) {
        let now = Instant::now();
        let mut faults = Vec::new();
        for (label, t) in self.labels.iter().zip(&self.last) {
            match t {
                None if self.overdue(None, now) => faults.push(format!(
                    "{label} not heard for {:.1} s",
                    now.duration_since(self.since).as_secs_f64()
                )),
                None => faults.push(format!("{label} not heard yet")),
                Some(t) if now.duration_since(*t) > self.timeout => faults.push(format!(
                    "{label} silent for {:.1} s",
                    now.duration_since(*t).as_secs_f64()
                )),
                Some(_) => {}
            }
        }
        if faults.is_empty() {
            (true, "ok".into())
        } else {
            (false, faults.join("; "))
        }
    }

    /// Post what changed: the fault variable when the set of silent ESCs changes, and
    /// (with `stop_on_silent`) the front-seat state.
    pub async fn report(&mut self, io: &DriverIo) -> Result<(), Closed> {
        let (fresh, text) = self.status();
        let now = Instant::now();
        let overdue: Vec<&str> = self
            .labels
            .iter()
            .zip(&self.last)
            .filter(|(_, t)| self.overdue(**t, now))
            .map(|(l, _)| l.as_str())
            .collect();
        // Post the set of silent ESCs, not the growing silence (that would post every
        // tick).
        let key = if fresh {
            text.clone()
        } else if overdue.is_empty() {
            "waiting".to_string()
        } else {
            overdue.join(",")
        };
        let waiting = overdue.is_empty();
        if self.posted_text.as_deref() != Some(key.as_str()) {
            if fresh {
                tracing::info!(driver = %io.name, "every ESC reports");
            } else {
                tracing::warn!(driver = %io.name, fault = %text, "ESC fault");
            }
            io.readings
                .send(Reading::Var {
                    name: self.var.clone(),
                    value: VarValue::Text(text.clone()),
                })
                .await?;
            self.posted_text = Some(key);
        }
        if self.stop_on_silent {
            let state = if fresh {
                FrontSeatState::AcceptingCommands
            } else if waiting {
                FrontSeatState::Idle
            } else {
                FrontSeatState::NotConnected
            };
            if self.posted_state != Some(state) {
                self.front_seat(io, state, if fresh { String::new() } else { text })
                    .await?;
            }
        }
        Ok(())
    }

    /// The driver is starting: with `stop_on_silent`, report `Idle` (no commands until
    /// the ESCs report; replaces whatever an earlier run of the driver reported).
    pub async fn starting(&mut self, io: &DriverIo) -> Result<(), Closed> {
        self.reset();
        if self.stop_on_silent {
            self.front_seat(io, FrontSeatState::Idle, "starting".into())
                .await?;
        }
        Ok(())
    }

    /// The link is gone: with `stop_on_silent`, report `NotConnected` with `why`.
    pub async fn link_down(&mut self, io: &DriverIo, why: &str) -> Result<(), Closed> {
        self.reset();
        self.posted_text = None;
        if self.stop_on_silent {
            self.front_seat(io, FrontSeatState::NotConnected, why.to_string())
                .await?;
        }
        Ok(())
    }

    async fn front_seat(
        &mut self,
        io: &DriverIo,
        state: FrontSeatState,
        detail: String,
    ) -> Result<(), Closed> {
        io.readings
            .send(Reading::FrontSeat(FrontSeatStatus {
                state,
                ignoring_commands: false,
                detail,
            }))
            .await?;
        self.posted_state = Some(state);
        Ok(())
    }
}

/// Quantise a normalised command (−1…1) to `±full`, with reverse only when allowed;
/// non-finite values are 0.
pub fn scale(v: f64, full: f64, reversible: bool) -> f64 {
    let v = if v.is_finite() {
        v.clamp(-1.0, 1.0)
    } else {
        0.0
    };
    let v = if reversible { v } else { v.max(0.0) };
    (v * full).round()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::driver::{readings_channel, readings_for, setpoint_channel, DriverId};
    use tokio::sync::{mpsc, watch};

    #[tokio::test(start_paused = true)]
    async fn silent_escs_are_posted_and_stop_the_vehicle_until_they_report() {
        let (tx, mut rx) = readings_channel(64);
        let (_sp, sp_rx) = setpoint_channel();
        let (_rq, rq_rx) = mpsc::channel(1);
        let (_stop, stop_rx) = watch::channel(false);
        let io = DriverIo {
            name: "escs".into(),
            readings: readings_for(&tx, DriverId(0)),
            setpoint: sp_rx,
            requests: rq_rx,
            shutdown: stop_rx,
        };
        let mut h = EscHealth::new(
            "escs",
            vec!["esc 0".into(), "esc 1".into()],
            Duration::from_secs(1),
            true,
        );
        let mut drain = || {
            let mut v = Vec::new();
            while let Ok(t) = rx.try_recv() {
                v.push(t.reading);
            }
            v
        };
        h.report(&io).await.unwrap();
        let r = drain();
        assert!(
            matches!(&r[..], [Reading::Var { .. }, Reading::FrontSeat(f)] if f.state == FrontSeatState::Idle),
            "{r:?}"
        );
        // Never heard within the timeout: a fault.
        tokio::time::advance(Duration::from_millis(1100)).await;
        h.report(&io).await.unwrap();
        let r = drain();
        assert!(
            matches!(&r[..], [Reading::Var { value: VarValue::Text(t), .. }, Reading::FrontSeat(f)]
                if t.contains("esc 0 not heard for 1.1 s") && f.state == FrontSeatState::NotConnected),
            "{r:?}"
        );
        h.seen(0);
        h.seen(1);
        h.report(&io).await.unwrap();
        let r = drain();
        assert!(
            matches!(&r[..], [Reading::Var { value: VarValue::Text(t), .. }, Reading::FrontSeat(f)]
                if t == "ok" && f.state == FrontSeatState::AcceptingCommands),
            "{r:?}"
        );
        // Nothing changes: nothing posted.
        tokio::time::advance(Duration::from_millis(500)).await;
        h.seen(0);
        h.report(&io).await.unwrap();
        assert!(drain().is_empty());
        // ESC 1 goes silent.
        tokio::time::advance(Duration::from_millis(700)).await;
        h.seen(0);
        h.report(&io).await.unwrap();
        let r = drain();
        assert!(
            matches!(&r[..], [Reading::Var { value: VarValue::Text(t), .. }, Reading::FrontSeat(f)]
                if t.starts_with("esc 1 silent for 1.2") && f.state == FrontSeatState::NotConnected),
            "{r:?}"
        );
        // Its silence growing posts nothing new.
        tokio::time::advance(Duration::from_millis(300)).await;
        h.seen(0);
        h.report(&io).await.unwrap();
        assert!(drain().is_empty());
        h.seen(1);
        h.report(&io).await.unwrap();
        assert_eq!(drain().len(), 2);
        assert_eq!(h.var_name(), "ESCS_FAULT");
    }

    #[test]
    fn commands_scale_and_saturate() {
        assert_eq!(scale(0.5, 8191.0, true), 4096.0);
        assert_eq!(scale(-2.0, 8191.0, true), -8191.0);
        assert_eq!(scale(-0.5, 8191.0, false), 0.0);
        assert_eq!(scale(f64::NAN, 8191.0, true), 0.0);
    }
}
