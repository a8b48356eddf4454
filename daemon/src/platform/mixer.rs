//! The thrust mixer (platforms spec §1e): the controller's `DESIRED_THRUST` (percent,
//! −100…100) and `DESIRED_RUDDER` (degrees, ±`max_rudder`) become per-thruster commands
//! (normalised −1…1) for every platform that has no autopilot of its own: CAN ESCs, the
//! Heron's `$PYDIR`, the BlueBoat broker, the simulated vehicle. Pure: time is an input
//! (for the slew limit).
//!
//! Kinds:
//! * **Differential** (two thrusters, 0 = left, 1 = right), in three modes, as iM300's
//!   thruster mixing describes them:
//!   * *normal*: `L = T + (T/max_rudder)·R`, `R = T − (T/max_rudder)·R`, each clipped to
//!     0…max_thrust (no reverse; no turn without thrust);
//!   * *aggressive*: reverse allowed down to −reverse_factor·max_thrust, and when one
//!     side saturates both are shifted so the difference (the turn) is kept;
//!   * *rotate*: as aggressive, but below `rotate_below` percent of thrust the vehicle
//!     turns in place, `L = −R = rotate_thrust·rudder/max_rudder`.
//! * **Vectored**: one thruster and a rudder (or steerable drive): thruster 0 = T, rudder
//!   0 = R / max_rudder.
//!
//! Then, per thruster: reverse (the motor is mounted backwards), a deadband (commands
//! smaller than it are 0), limits, and a slew-rate limit (the most a command may change
//! per second; 0 = none). The zero on all-stop, manual override, stale commands or when
//! the safety core is not in COMMAND is applied by the platform adapter, which then sends
//! a stop instead of calling the mixer; [`Mixer::reset`] clears the slew state so the
//! next start ramps up from zero.

use backseat_protocols::msg::ThrustCommand;

/// The mixer's kind.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum MixerKind {
    /// Two thrusters, steering by their difference.
    Differential(DifferentialMode),
    /// One thruster and a rudder.
    Vectored,
}

/// How a differential mixer turns.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum DifferentialMode {
    /// No reverse; no turn without thrust.
    Normal,
    /// Reverse allowed; the turn is kept when a side saturates.
    Aggressive,
    /// As aggressive, and turning in place at low thrust.
    Rotate,
}

/// One thruster's output stage.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ThrusterStage {
    /// Invert the command.
    pub reverse: bool,
    /// Commands with magnitude below this are 0 (normalised).
    pub deadband: f64,
    /// Lowest command (−1…1).
    pub min: f64,
    /// Highest command (−1…1).
    pub max: f64,
    /// Largest change per second (normalised units); 0 = unlimited.
    pub slew_per_s: f64,
}

impl Default for ThrusterStage {
    fn default() -> Self {
        ThrusterStage {
            reverse: false,
            deadband: 0.0,
            min: -1.0,
            max: 1.0,
            slew_per_s: 0.0,
        }
    }
}

/// Mixer settings (`[mixer]` in the vehicle config).
#[derive(Debug, Clone, PartialEq)]
pub struct MixerConfig {
    /// Kind and mode.
    pub kind: MixerKind,
    /// The `DESIRED_RUDDER` magnitude, degrees, that means a full turn (pMarinePIDV22's
    /// `maxrudder`, 100 by default).
    pub max_rudder: f64,
    /// The `DESIRED_THRUST` that means full thrust, percent (100).
    pub max_thrust: f64,
    /// Aggressive and rotate modes: how far into reverse, as a fraction of `max_thrust`.
    pub reverse_factor: f64,
    /// Rotate mode: below this thrust magnitude (percent) the vehicle turns in place.
    pub rotate_below: f64,
    /// Rotate mode: the thrust (percent) of each side when turning in place at full rudder.
    pub rotate_thrust: f64,
    /// Output stages, by thruster index (missing ones use the defaults).
    pub thrusters: Vec<ThrusterStage>,
}

impl Default for MixerConfig {
    fn default() -> Self {
        MixerConfig {
            kind: MixerKind::Vectored,
            max_rudder: 100.0,
            max_thrust: 100.0,
            reverse_factor: 0.5,
            rotate_below: 5.0,
            rotate_thrust: 30.0,
            thrusters: Vec::new(),
        }
    }
}

/// The mixer and its slew state.
#[derive(Debug, Clone)]
pub struct Mixer {
    cfg: MixerConfig,
    last: Vec<f64>,
    last_t: Option<f64>,
}

fn finite_or_zero(v: f64) -> f64 {
    if v.is_finite() {
        v
    } else {
        0.0
    }
}

impl Mixer {
    /// A mixer starting from zero.
    pub fn new(cfg: MixerConfig) -> Mixer {
        Mixer {
            cfg,
            last: Vec::new(),
            last_t: None,
        }
    }

    /// The settings.
    pub fn config(&self) -> &MixerConfig {
        &self.cfg
    }

    /// Forget the slew state (after a stop: the next command ramps from zero).
    pub fn reset(&mut self) {
        self.last.clear();
        self.last_t = None;
    }

    /// Mix `thrust_pct` and `rudder_deg` at time `t` (seconds). Non-finite inputs count
    /// as 0, so nothing non-finite is ever commanded.
    pub fn mix(&mut self, t: f64, thrust_pct: f64, rudder_deg: f64) -> ThrustCommand {
        let c = &self.cfg;
        let max_t = if c.max_thrust > 0.0 {
            c.max_thrust
        } else {
            100.0
        };
        let max_r = if c.max_rudder > 0.0 {
            c.max_rudder
        } else {
            100.0
        };
        let th = finite_or_zero(thrust_pct).clamp(-max_t, max_t);
        let ru = finite_or_zero(rudder_deg).clamp(-max_r, max_r);
        let (raw, rudders): (Vec<f64>, Vec<f64>) = match c.kind {
            MixerKind::Vectored => (vec![th / max_t], vec![ru / max_r]),
            MixerKind::Differential(mode) => {
                let (l, r) = differential(mode, c, th, ru, max_t, max_r);
                (vec![l / max_t, r / max_t], Vec::new())
            }
        };
        let dt = self.last_t.map(|t0| (t - t0).max(0.0));
        self.last_t = Some(t);
        let mut out = Vec::with_capacity(raw.len());
        for (i, v) in raw.into_iter().enumerate() {
            let stage = c.thrusters.get(i).copied().unwrap_or_default();
            let mut v = if v.abs() < stage.deadband { 0.0 } else { v };
            v = v.clamp(stage.min.min(stage.max), stage.max.max(stage.min));
            if stage.reverse {
                v = -v;
            }
            let prev = self.last.get(i).copied().unwrap_or(0.0);
            if stage.slew_per_s > 0.0 {
                let step = stage.slew_per_s * dt.unwrap_or(0.0);
                v = v.clamp(prev - step, prev + step);
            }
            out.push(v);
        }
        self.last.clone_from(&out);
        ThrustCommand {
            thrusters: out,
            rudders,
        }
    }
}

fn differential(
    mode: DifferentialMode,
    c: &MixerConfig,
    th: f64,
    ru: f64,
    max_t: f64,
    max_r: f64,
) -> (f64, f64) {
    match mode {
        DifferentialMode::Normal => {
            let k = th / max_r;
            (
                (th + k * ru).clamp(0.0, max_t),
                (th - k * ru).clamp(0.0, max_t),
            )
        }
        DifferentialMode::Aggressive | DifferentialMode::Rotate => {
            if mode == DifferentialMode::Rotate && th.abs() < c.rotate_below {
                let s = c.rotate_thrust.clamp(0.0, max_t) * ru / max_r;
                return (s, -s);
            }
            let low = -c.reverse_factor.clamp(0.0, 1.0) * max_t;
            let turn = (th.abs() / max_r) * ru;
            let (mut l, mut r) = (th + turn, th - turn);
            // Keep the difference when one side saturates, as far as the other allows.
            let over = l.max(r) - max_t;
            if over > 0.0 {
                l -= over;
                r -= over;
            }
            let under = low - l.min(r);
            if under > 0.0 {
                l += under;
                r += under;
            }
            (l.clamp(low, max_t), r.clamp(low, max_t))
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    fn diff(mode: DifferentialMode) -> Mixer {
        Mixer::new(MixerConfig {
            kind: MixerKind::Differential(mode),
            ..MixerConfig::default()
        })
    }

    #[test]
    fn vectored_passes_thrust_and_rudder() {
        let mut m = Mixer::new(MixerConfig::default());
        let c = m.mix(0.0, 50.0, -25.0);
        assert_eq!(c.thrusters, [0.5]);
        assert_eq!(c.rudders, [-0.25]);
        let c = m.mix(0.1, 500.0, 1e9);
        assert_eq!(c.thrusters, [1.0]);
        assert_eq!(c.rudders, [1.0]);
    }

    #[test]
    fn normal_mode_is_im300s() {
        let mut m = diff(DifferentialMode::Normal);
        // Straight.
        assert_eq!(m.mix(0.0, 40.0, 0.0).thrusters, [0.4, 0.4]);
        // Turn to starboard: more on the left.
        let c = m.mix(0.1, 40.0, 50.0);
        assert_eq!(c.thrusters, [0.6, 0.2]);
        // No reverse: a hard turn clips the inner side at 0.
        let c = m.mix(0.2, 40.0, 100.0);
        assert_eq!(c.thrusters, [0.8, 0.0]);
        // No thrust, no turn.
        assert_eq!(m.mix(0.3, 0.0, 100.0).thrusters, [0.0, 0.0]);
    }

    #[test]
    fn aggressive_keeps_the_turn_when_saturated() {
        let mut m = diff(DifferentialMode::Aggressive);
        let c = m.mix(0.0, 90.0, 50.0);
        // Ideal 135/45: shifted down by 35 keeps the 90 % difference.
        assert!((c.thrusters[0] - 1.0).abs() < 1e-12);
        assert!((c.thrusters[1] - 0.1).abs() < 1e-12);
        // Reverse allowed to −reverse_factor.
        let c = m.mix(0.1, 20.0, 100.0);
        assert!((c.thrusters[0] - 0.4).abs() < 1e-12, "{c:?}");
        assert!((c.thrusters[1] - 0.0).abs() < 1e-12, "{c:?}");
        let c = m.mix(0.2, -40.0, 100.0);
        assert!(c.thrusters.iter().all(|v| *v >= -0.5 - 1e-12), "{c:?}");
    }

    #[test]
    fn rotate_turns_in_place_at_low_thrust() {
        let mut m = diff(DifferentialMode::Rotate);
        let c = m.mix(0.0, 0.0, 100.0);
        assert_eq!(c.thrusters, [0.3, -0.3]);
        let c = m.mix(0.1, 0.0, -50.0);
        assert_eq!(c.thrusters, [-0.15, 0.15]);
        // Above the threshold it mixes as aggressive.
        let c = m.mix(0.2, 50.0, 0.0);
        assert_eq!(c.thrusters, [0.5, 0.5]);
    }

    #[test]
    fn stages_reverse_deadband_limits_and_slew() {
        let mut m = Mixer::new(MixerConfig {
            kind: MixerKind::Differential(DifferentialMode::Aggressive),
            thrusters: vec![
                ThrusterStage {
                    reverse: true,
                    ..Default::default()
                },
                ThrusterStage {
                    deadband: 0.1,
                    max: 0.5,
                    slew_per_s: 1.0,
                    ..Default::default()
                },
            ],
            ..MixerConfig::default()
        });
        let c = m.mix(0.0, 5.0, 0.0);
        assert_eq!(c.thrusters[0], -0.05);
        assert_eq!(c.thrusters[1], 0.0, "inside the deadband");
        // A step to full: the limit is 0.5, reached at 1/s.
        let c = m.mix(0.1, 100.0, 0.0);
        assert!((c.thrusters[1] - 0.1).abs() < 1e-12, "{c:?}");
        let c = m.mix(0.3, 100.0, 0.0);
        assert!((c.thrusters[1] - 0.3).abs() < 1e-12, "{c:?}");
        let c = m.mix(2.0, 100.0, 0.0);
        assert_eq!(c.thrusters[1], 0.5);
        // After a reset a slewed thruster ramps up from zero again.
        m.reset();
        assert_eq!(m.mix(2.1, 100.0, 0.0).thrusters[1], 0.0);
        let c = m.mix(2.2, 100.0, 0.0);
        assert!((c.thrusters[1] - 0.1).abs() < 1e-12, "{c:?}");
    }

    proptest! {
        /// Whatever comes in, outputs are finite and within the stage limits.
        #[test]
        fn outputs_are_finite_and_bounded(
            t in proptest::num::f64::ANY,
            r in proptest::num::f64::ANY,
            mode in 0u8..4,
        ) {
            let kind = match mode {
                0 => MixerKind::Vectored,
                1 => MixerKind::Differential(DifferentialMode::Normal),
                2 => MixerKind::Differential(DifferentialMode::Aggressive),
                _ => MixerKind::Differential(DifferentialMode::Rotate),
            };
            let mut m = Mixer::new(MixerConfig { kind, ..MixerConfig::default() });
            let c = m.mix(0.0, t, r);
            for v in c.thrusters.iter().chain(c.rudders.iter()) {
                prop_assert!(v.is_finite() && (-1.0..=1.0).contains(v), "{v}");
            }
        }
    }
}
