//! ZAIC_HDG: an asymmetric heading preference on the 0..359 circle (spec §3.4).
//!
//! From the summit, the starboard (clockwise) side falls linearly from `maxutil` to
//! `hdelta_util` over `hdelta` degrees, then to `hminutil` at 180°; the port side does
//! the same with the `l*` parameters. A point is on the starboard side when its
//! clockwise distance from the summit is below 180°. The sampled values are fitted as
//! in ZAIC_PEAK.
//!
//! Deviation: the reference substitutes a default `course:0:359:360` domain when the
//! named variable is not a 0..360 circle with at least 4 points; we return
//! [`BuildError::BadDomain`] instead, since a function over a substitute domain would
//! not align with the helm's.

use super::fit::{fit_pieces_into, FIT_TOLERANCE};
use super::zaic_peak::segments_to_function;
use super::{finite, one_var, BuildError};
use crate::ivp::{Domain, IvpFunction};

/// The ZAIC_HDG builder.
#[derive(Debug, Clone, PartialEq)]
pub struct ZaicHdg {
    domain: Domain,
    summit: f64,
    ldelta: f64,
    hdelta: f64,
    ldelta_util: f64,
    hdelta_util: f64,
    lminutil: f64,
    hminutil: f64,
    maxutil: f64,
}

impl ZaicHdg {
    /// A builder for variable `var` of `domain`, which must lie within `[0, 360)` with
    /// at least 4 points. Defaults: summit 0, deltas 0, delta utilities 50, minimum
    /// utilities 0, maximum 100.
    pub fn new(domain: &Domain, var: &str) -> Result<Self, BuildError> {
        let domain = one_var(domain, var)?;
        let d = domain.dim(0);
        if d.low() < 0.0 || d.high() >= 360.0 || d.points() < 4 {
            return Err(BuildError::BadDomain {
                domain: domain.to_string(),
                why: "ZAIC_HDG needs a heading variable within [0,360) with at least 4 points",
            });
        }
        Ok(ZaicHdg {
            domain,
            summit: 0.0,
            ldelta: 0.0,
            hdelta: 0.0,
            ldelta_util: 50.0,
            hdelta_util: 50.0,
            lminutil: 0.0,
            hminutil: 0.0,
            maxutil: 100.0,
        })
    }

    /// Sets the summit (degrees, taken modulo 360) and the port (`l`) and starboard
    /// (`h`) falloffs. Deltas are clipped to `[0, 180]`; each side's utilities must
    /// satisfy `minutil ≤ delta_util ≤ maxutil` and `minutil < maxutil`.
    #[allow(clippy::too_many_arguments)]
    pub fn set_params(
        &mut self,
        summit: f64,
        ldelta: f64,
        hdelta: f64,
        ldelta_util: f64,
        hdelta_util: f64,
        lminutil: f64,
        hminutil: f64,
        maxutil: f64,
    ) -> Result<(), BuildError> {
        let summit = finite("summit", summit)?.rem_euclid(360.0);
        let ldelta = finite("ldelta", ldelta)?.clamp(0.0, 180.0);
        let hdelta = finite("hdelta", hdelta)?.clamp(0.0, 180.0);
        let maxutil = finite("maxutil", maxutil)?;
        for (min, du) in [(lminutil, ldelta_util), (hminutil, hdelta_util)] {
            let min = finite("minutil", min)?;
            let du = finite("delta_util", du)?;
            if min >= maxutil {
                return Err(BuildError::BadUtilityRange {
                    minutil: min,
                    maxutil,
                });
            }
            if du < min || du > maxutil {
                return Err(BuildError::BadParam {
                    param: "delta_util",
                    value: du,
                    why: "it must lie between the side's minutil and maxutil",
                });
            }
        }
        *self = ZaicHdg {
            domain: self.domain.clone(),
            summit,
            ldelta,
            hdelta,
            ldelta_util,
            hdelta_util,
            lminutil,
            hminutil,
            maxutil,
        };
        Ok(())
    }

    /// The utility at heading `v` (degrees).
    pub fn eval_value(&self, v: f64) -> f64 {
        let cw = (v - self.summit).rem_euclid(360.0);
        let (dist, delta, du, min) = if cw < 180.0 {
            (cw, self.hdelta, self.hdelta_util, self.hminutil)
        } else {
            (360.0 - cw, self.ldelta, self.ldelta_util, self.lminutil)
        };
        if dist <= 0.0 {
            self.maxutil
        } else if dist < delta {
            self.maxutil - (self.maxutil - du) * dist / delta
        } else if delta >= 180.0 {
            du
        } else {
            du - (du - min) * (dist - delta) / (180.0 - delta)
        }
    }

    /// The sampled values, one per index.
    pub fn values(&self) -> Vec<f64> {
        let d = self.domain.dim(0);
        (0..d.points())
            .map(|i| self.eval_value(d.value(i)))
            .collect()
    }

    /// The IvP function over the one-variable domain.
    pub fn extract(&self) -> Result<IvpFunction, BuildError> {
        let mut segs = Vec::new();
        fit_pieces_into(&self.values(), FIT_TOLERANCE, &mut segs);
        Ok(segments_to_function(&self.domain, &segs)?)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn course() -> Domain {
        "course:0:359:360".parse().unwrap()
    }

    #[test]
    fn asymmetric_sides() {
        let mut z = ZaicHdg::new(&course(), "course").unwrap();
        z.set_params(90.0, 20.0, 40.0, 60.0, 80.0, 10.0, 0.0, 100.0)
            .unwrap();
        let f = z.extract().unwrap();
        f.check_partition().unwrap();
        let at = |x: u32| f.eval(&[x]).unwrap();
        let close = |a: f64, b: f64| (a - b).abs() < 0.002;
        assert!(close(at(90), 100.0));
        assert!(close(at(130), 80.0), "starboard delta");
        assert!(close(at(110), 90.0));
        assert!(close(at(70), 60.0), "port delta");
        assert!(close(at(270), 10.0_f64.min(at(270))));
        assert!(close(at(269), 0.0 + 80.0 * (1.0 / 140.0)), "{}", at(269));
        for (i, v) in z.values().iter().enumerate() {
            assert!((at(i as u32) - v).abs() <= 0.001 + 1e-9);
        }
    }

    #[test]
    fn wraps_and_rejects() {
        let mut z = ZaicHdg::new(&course(), "course").unwrap();
        z.set_params(-10.0, 30.0, 30.0, 50.0, 50.0, 0.0, 0.0, 100.0)
            .unwrap();
        assert_eq!(z.eval_value(350.0), 100.0);
        assert!((z.eval_value(5.0) - 75.0).abs() < 1e-9);
        assert!((z.eval_value(335.0) - 75.0).abs() < 1e-9);
        z.extract().unwrap().check_partition().unwrap();
        assert!(z
            .set_params(0.0, 1.0, 1.0, 120.0, 50.0, 0.0, 0.0, 100.0)
            .is_err());
        assert!(z
            .set_params(0.0, 1.0, 1.0, 50.0, 50.0, 100.0, 0.0, 100.0)
            .is_err());
        let speed: Domain = "speed:0:4:41".parse().unwrap();
        assert!(
            ZaicHdg::new(&speed, "speed").is_ok(),
            "within [0,360) is accepted"
        );
        let wide: Domain = "course:0:720:721".parse().unwrap();
        assert!(ZaicHdg::new(&wide, "course").is_err());
    }
}
