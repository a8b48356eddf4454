//! The simulator's thrust → speed map (spec §11.2; reference `ThrustMap.cpp`).
//!
//! Positive and negative thrust each have a piecewise-linear map of `(thrust, speed)`
//! pairs in [-100, 100], anchored at (0, 0). Thrust at or beyond the last pair's thrust
//! gives the last pair's speed. Without positive pairs the legacy `thrust_factor` applies
//! (`speed = thrust / factor`, 20 in uSimMarineV22). Without negative pairs negative thrust
//! gives speed 0, or the mirrored positive map when `reflect` is set. Pairs must keep speed
//! non-decreasing in thrust; positive thrust maps to non-negative speed and vice versa.

/// Why a thrust-map pair or specification was rejected.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ThrustMapError {
    /// Thrust outside [-100, 100].
    #[error("thrust {thrust} is outside [-100, 100]")]
    ThrustOutOfRange {
        /// The thrust given.
        thrust: f64,
    },
    /// The sign of the speed does not match the sign of the thrust.
    #[error("thrust {thrust} cannot map to speed {speed} (signs differ)")]
    SignMismatch {
        /// The thrust given.
        thrust: f64,
        /// The speed given.
        speed: f64,
    },
    /// Adding the pair would make speed decrease with thrust.
    #[error("pair {thrust}:{speed} makes the map non-ascending")]
    NotAscending {
        /// The thrust given.
        thrust: f64,
        /// The speed given.
        speed: f64,
    },
    /// A `thrust:speed` item of the specification is malformed.
    #[error("item {index} `{item}` is not thrust:speed")]
    Malformed {
        /// 0-based index of the comma-separated item.
        index: usize,
        /// The item text.
        item: String,
    },
}

/// The thrust map.
#[derive(Debug, Clone, PartialEq)]
pub struct ThrustMap {
    pos: Vec<(f64, f64)>,
    neg: Vec<(f64, f64)>,
    min_thrust: f64,
    max_thrust: f64,
    reflect: bool,
    thrust_factor: f64,
}

impl Default for ThrustMap {
    /// An empty map with the uSimMarineV22 default thrust factor of 20.
    fn default() -> Self {
        ThrustMap {
            pos: Vec::new(),
            neg: Vec::new(),
            min_thrust: -100.0,
            max_thrust: 100.0,
            reflect: false,
            thrust_factor: 20.0,
        }
    }
}

fn ascending(m: &[(f64, f64)]) -> bool {
    m.windows(2).all(|w| w[1].1 >= w[0].1)
}

fn insert(m: &mut Vec<(f64, f64)>, thrust: f64, speed: f64) -> bool {
    let mut new = m.clone();
    match new.iter().position(|p| p.0 >= thrust) {
        Some(i) if new[i].0 == thrust => new[i].1 = speed,
        Some(i) => new.insert(i, (thrust, speed)),
        None => new.push((thrust, speed)),
    }
    if ascending(&new) {
        *m = new;
        true
    } else {
        false
    }
}

impl ThrustMap {
    /// Parse a `thrust_map` value such as `0:0, 20:1, 40:2, 60:3, 80:4, 100:5` (optional
    /// negative pairs), on top of the default map.
    pub fn parse(spec: &str) -> Result<ThrustMap, ThrustMapError> {
        let mut m = ThrustMap::default();
        m.add_spec(spec)?;
        Ok(m)
    }

    /// Add every `thrust:speed` pair of a specification.
    pub fn add_spec(&mut self, spec: &str) -> Result<(), ThrustMapError> {
        for (index, item) in spec.split(',').enumerate() {
            let bad = || ThrustMapError::Malformed {
                index,
                item: item.trim().to_string(),
            };
            let (t, s) = item.split_once(':').ok_or_else(bad)?;
            let t: f64 = t.trim().parse().map_err(|_| bad())?;
            let s: f64 = s.trim().parse().map_err(|_| bad())?;
            if !t.is_finite() || !s.is_finite() {
                return Err(bad());
            }
            self.add_pair(t, s)?;
        }
        Ok(())
    }

    /// Add one pair (the reference's `addPair`).
    pub fn add_pair(&mut self, thrust: f64, speed: f64) -> Result<(), ThrustMapError> {
        if thrust < self.min_thrust || thrust > self.max_thrust || thrust.is_nan() {
            return Err(ThrustMapError::ThrustOutOfRange { thrust });
        }
        let sign_ok = (thrust > 0.0 && speed >= 0.0)
            || (thrust < 0.0 && speed <= 0.0)
            || (thrust == 0.0 && speed == 0.0);
        if !sign_ok {
            return Err(ThrustMapError::SignMismatch { thrust, speed });
        }
        let ok = if thrust > 0.0 {
            insert(&mut self.pos, thrust, speed)
        } else if thrust < 0.0 {
            insert(&mut self.neg, thrust, speed)
        } else {
            true
        };
        if ok {
            Ok(())
        } else {
            Err(ThrustMapError::NotAscending { thrust, speed })
        }
    }

    /// Set the legacy thrust factor (ignored when negative).
    pub fn set_thrust_factor(&mut self, factor: f64) {
        if factor >= 0.0 {
            self.thrust_factor = factor;
        }
    }

    /// Mirror the positive map for negative thrust when no negative pairs are given.
    pub fn set_reflect(&mut self, reflect: bool) {
        self.reflect = reflect;
    }

    /// True when the legacy thrust factor is in use (no positive pairs).
    pub fn using_thrust_factor(&self) -> bool {
        self.pos.is_empty()
    }

    /// The speed (m/s) the vehicle settles at for `thrust` (percent).
    pub fn speed(&self, thrust: f64) -> f64 {
        if thrust > 0.0 {
            self.speed_pos(thrust)
        } else if thrust < 0.0 {
            self.speed_neg(thrust)
        } else {
            0.0
        }
    }

    fn speed_pos(&self, thrust: f64) -> f64 {
        let Some(&(_, last)) = self.pos.last() else {
            return if self.thrust_factor == 0.0 {
                0.0
            } else {
                thrust / self.thrust_factor
            };
        };
        if thrust >= self.max_thrust {
            return last;
        }
        let (mut l, mut r) = ((0.0, 0.0), (self.max_thrust, last));
        for &p in self.pos.iter().rev() {
            if thrust >= p.0 {
                l = p;
                break;
            }
            r = p;
        }
        interp(l, r, thrust)
    }

    fn speed_neg(&self, thrust: f64) -> f64 {
        let Some(&(_, first)) = self.neg.first() else {
            return if self.reflect {
                -self.speed_pos(-thrust)
            } else {
                0.0
            };
        };
        if thrust <= self.min_thrust {
            return first;
        }
        let (mut l, mut r) = ((self.min_thrust, first), (0.0, 0.0));
        for &p in &self.neg {
            if thrust <= p.0 {
                r = p;
                break;
            }
            l = p;
        }
        interp(l, r, thrust)
    }
}

fn interp(l: (f64, f64), r: (f64, f64), t: f64) -> f64 {
    let run = r.0 - l.0;
    if run <= 0.0 {
        return 0.0;
    }
    (t - l.0) * (r.1 - l.1) / run + l.1
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn mission_map() {
        let m = ThrustMap::parse("0:0, 20:1, 40:2, 60:3, 80:4, 100:5").unwrap();
        assert_eq!(m.speed(0.0), 0.0);
        assert_eq!(m.speed(10.0), 0.5);
        assert_eq!(m.speed(50.0), 2.5);
        assert_eq!(m.speed(100.0), 5.0);
        assert_eq!(m.speed(150.0), 5.0);
        assert_eq!(m.speed(-50.0), 0.0);
        assert!(!m.using_thrust_factor());
    }

    #[test]
    fn factor_reflect_and_negative_map() {
        let mut m = ThrustMap::default();
        assert_eq!(m.speed(40.0), 2.0); // factor 20
        m.set_reflect(true);
        assert_eq!(m.speed(-40.0), -2.0);
        let m = ThrustMap::parse("-100:-2, 0:0, 20:1, 40:2, 60:3, 80:5, 100:5").unwrap();
        assert_eq!(m.speed(-50.0), -1.0);
        assert_eq!(m.speed(-100.0), -2.0);
        assert_eq!(m.speed(70.0), 4.0);
        // Only the top pair at 80: flat from there to 100.
        let m = ThrustMap::parse("40:2, 80:4").unwrap();
        assert_eq!(m.speed(90.0), 4.0);
        assert_eq!(m.speed(20.0), 1.0);
    }

    #[test]
    fn rejects_bad_pairs() {
        assert_eq!(
            ThrustMap::parse("20:2, 40:1"),
            Err(ThrustMapError::NotAscending {
                thrust: 40.0,
                speed: 1.0
            })
        );
        assert!(matches!(
            ThrustMap::parse("120:5"),
            Err(ThrustMapError::ThrustOutOfRange { .. })
        ));
        assert!(matches!(
            ThrustMap::parse("20:-1"),
            Err(ThrustMapError::SignMismatch { .. })
        ));
        assert!(matches!(
            ThrustMap::parse("0:1"),
            Err(ThrustMapError::SignMismatch { .. })
        ));
        assert_eq!(
            ThrustMap::parse("20:1, x"),
            Err(ThrustMapError::Malformed {
                index: 1,
                item: "x".into()
            })
        );
    }
}
