//! What the front-seat drivers share (platforms spec §1a–§1e): the codec switches as
//! config values, seconds in config, the front-seat status reported on change, the UTC
//! time of day the SPI sentences carry, a stream reader into a sans-IO decoder, and the
//! mixer's per-thruster commands as left/right percentages.

use std::time::Duration;

use backseat_protocols::msg::{FrontSeatState, FrontSeatStatus, Reading, ThrustCommand};
use backseat_protocols::nmea0183::{ChecksumPolicy, FieldCount, Time};
use serde::Deserialize;

use crate::driver::{DriverError, DriverIo};

/// `checksum = "require" | "validate" | "ignore"` in a driver's config.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum ChecksumSetting {
    /// Every sentence must carry a correct checksum.
    Require,
    /// A checksum is checked when present (the default: the Heron and Goby's Bluefin).
    #[default]
    Validate,
    /// Never checked.
    Ignore,
}

impl From<ChecksumSetting> for ChecksumPolicy {
    fn from(s: ChecksumSetting) -> ChecksumPolicy {
        match s {
            ChecksumSetting::Require => ChecksumPolicy::Require,
            ChecksumSetting::Validate => ChecksumPolicy::ValidateIfPresent,
            ChecksumSetting::Ignore => ChecksumPolicy::Ignore,
        }
    }
}

/// `field_count = "strict" | "lenient"` (separate from the checksum, §1a).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum FieldCountSetting {
    /// Each sentence must have its number of fields.
    #[default]
    Strict,
    /// Missing fields read as empty, extra ones are ignored.
    Lenient,
}

impl From<FieldCountSetting> for FieldCount {
    fn from(s: FieldCountSetting) -> FieldCount {
        match s {
            FieldCountSetting::Strict => FieldCount::Strict,
            FieldCountSetting::Lenient => FieldCount::Lenient,
        }
    }
}

/// A positive number of seconds from the config, or an error naming the key.
pub fn secs(key: &str, v: f64) -> Result<Duration, DriverError> {
    if v.is_finite() && v > 0.0 {
        Ok(Duration::try_from_secs_f64(v).unwrap_or(Duration::MAX))
    } else {
        Err(DriverError::config(format!(
            "{key} = {v}: must be > 0 seconds"
        )))
    }
}

/// A positive rate from the config as a period.
pub fn period_of(key: &str, hz: f64) -> Result<Duration, DriverError> {
    if hz.is_finite() && hz > 0.0 {
        secs(key, 1.0 / hz)
    } else {
        Err(DriverError::config(format!("{key} = {hz}: must be > 0 Hz")))
    }
}

/// `d` on a clock running `scale` times faster than the wall (`backseat sim --warp`): a
/// vehicle-time period becomes a shorter wall period.
pub fn scaled(d: Duration, scale: f64) -> Duration {
    if scale.is_finite() && scale > 0.0 {
        Duration::from_secs_f64((d.as_secs_f64() / scale).max(1e-4))
    } else {
        d
    }
}

/// Sends the front seat's status whenever it changes (and once at the start).
#[derive(Debug, Default)]
pub struct FrontSeatReporter {
    last: Option<FrontSeatStatus>,
}

impl FrontSeatReporter {
    /// A reporter that has sent nothing yet.
    pub fn new() -> FrontSeatReporter {
        FrontSeatReporter::default()
    }

    /// Report `status` if it differs from the last one sent.
    pub async fn report(
        &mut self,
        io: &DriverIo,
        status: FrontSeatStatus,
    ) -> Result<(), DriverError> {
        if self.last.as_ref() != Some(&status) {
            tracing::info!(
                driver = %io.name,
                state = %status.state,
                ignoring = status.ignoring_commands,
                detail = %status.detail,
                "front seat"
            );
            io.readings.send(Reading::FrontSeat(status.clone())).await?;
            self.last = Some(status);
        }
        Ok(())
    }

    /// The last status sent.
    pub fn last(&self) -> Option<&FrontSeatStatus> {
        self.last.as_ref()
    }

    /// Report that the link is down.
    pub async fn not_connected(&mut self, io: &DriverIo, why: &str) -> Result<(), DriverError> {
        self.report(
            io,
            FrontSeatStatus {
                state: FrontSeatState::NotConnected,
                ignoring_commands: false,
                detail: why.to_string(),
            },
        )
        .await
    }
}

/// The UTC time of day now, to the millisecond.
pub fn utc_now() -> Option<Time> {
    let d = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .ok()?;
    let s = d.as_secs() % 86_400;
    Time::new(
        (s / 3600) as u8,
        (s / 60 % 60) as u8,
        (s % 60) as u8,
        d.subsec_millis() * 1_000_000,
    )
}

/// The mixer's command as left/right percentages (−100…100). Two thrusters or more:
/// thrusters 0 and 1. One thruster and a rudder (a vectored mixer): iM300's *normal*
/// mixing here, `L = T + T·R`, `R = T − T·R`, clipped to 0…100, so a twin-hull vehicle
/// still steers. Nothing, or anything non-finite: 0.
pub fn left_right_pct(t: &ThrustCommand) -> (f64, f64) {
    let fin = |v: f64| {
        if v.is_finite() {
            v.clamp(-1.0, 1.0)
        } else {
            0.0
        }
    };
    match t.thrusters.as_slice() {
        [l, r, ..] => (fin(*l) * 100.0, fin(*r) * 100.0),
        [th] => {
            let th = fin(*th);
            let ru = fin(t.rudders.first().copied().unwrap_or(0.0));
            let l = (th + th * ru).clamp(0.0, 1.0);
            let r = (th - th * ru).clamp(0.0, 1.0);
            (l * 100.0, r * 100.0)
        }
        [] => (0.0, 0.0),
    }
}

/// Knots to m/s.
pub const KNOT_MPS: f64 = 1852.0 / 3600.0;

/// Feet to metres.
pub const FOOT_M: f64 = 0.3048;

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn left_right() {
        let two = ThrustCommand {
            thrusters: vec![0.5, -0.25],
            rudders: vec![],
        };
        assert_eq!(left_right_pct(&two), (50.0, -25.0));
        let vectored = ThrustCommand {
            thrusters: vec![0.4],
            rudders: vec![0.5],
        };
        let (l, r) = left_right_pct(&vectored);
        assert!(
            (l - 60.0).abs() < 1e-9 && (r - 20.0).abs() < 1e-9,
            "{l} {r}"
        );
        let nan = ThrustCommand {
            thrusters: vec![f64::NAN, 2.0],
            rudders: vec![],
        };
        assert_eq!(left_right_pct(&nan), (0.0, 100.0));
        assert_eq!(left_right_pct(&ThrustCommand::default()), (0.0, 0.0));
    }

    #[test]
    fn config_seconds() {
        assert_eq!(secs("x", 1.5).unwrap(), Duration::from_millis(1500));
        assert!(secs("x", 0.0).is_err());
        assert!(period_of("x", f64::NAN).is_err());
        assert_eq!(period_of("x", 10.0).unwrap(), Duration::from_millis(100));
        assert_eq!(
            scaled(Duration::from_secs(1), 10.0),
            Duration::from_millis(100)
        );
        assert!(utc_now().is_some());
    }
}
