//! The parameters shared by ZAIC_LEQ and ZAIC_HEQ (spec §3.2, the reference's
//! `ZAIC_HLEQ` base class): a summit, a base width, an optional summit spike and the
//! utility range, plus the index arithmetic both builders use.
//!
//! Compatibility quirk kept on purpose (spec §14 item 16): indices are computed as
//! `round(value/δ)` **without** subtracting the domain's low value, which is right only
//! for domains that start at 0 (speed, depth). The reference divides by zero when a ramp
//! exists but the base width rounds to zero grid steps; we return
//! [`BuildError::ZeroWidthRamp`] instead.

use super::{finite, one_var, round_index, BuildError};
use crate::ivp::Domain;

/// The tie-breaking slope (utility per index) the LEQ/HEQ plateaus and tails carry.
pub const BREAK_TIES: f64 = 0.00001;

/// Summit, base width, summit delta and utility range of a LEQ/HEQ ZAIC.
#[derive(Debug, Clone, PartialEq)]
pub struct Hleq {
    domain: Domain,
    summit: f64,
    basewidth: f64,
    summit_delta: f64,
    minutil: f64,
    maxutil: f64,
    warnings: Vec<String>,
}

impl Hleq {
    /// Parameters for variable `var` of `domain`: summit 0, base width 0, no spike,
    /// utilities 0..100. The variable needs at least two points.
    pub fn new(domain: &Domain, var: &str) -> Result<Self, BuildError> {
        let domain = one_var(domain, var)?;
        if domain.dim(0).delta() <= 0.0 {
            return Err(BuildError::BadDomain {
                domain: domain.to_string(),
                why: "LEQ/HEQ ZAICs need at least two points",
            });
        }
        Ok(Hleq {
            domain,
            summit: 0.0,
            basewidth: 0.0,
            summit_delta: 0.0,
            minutil: 0.0,
            maxutil: 100.0,
            warnings: Vec::new(),
        })
    }

    /// Sets the summit; a summit outside the domain is allowed but noted in
    /// [`warnings`](Self::warnings).
    pub fn set_summit(&mut self, v: f64) -> Result<(), BuildError> {
        self.summit = finite("summit", v)?;
        let d = self.domain.dim(0);
        if v < d.low() || v > d.high() {
            self.warnings
                .push(format!("summit {v} is outside the domain (suspicious)"));
        }
        Ok(())
    }

    /// Sets the base width; a negative width is an error.
    pub fn set_basewidth(&mut self, v: f64) -> Result<(), BuildError> {
        let v = finite("basewidth", v)?;
        if v < 0.0 {
            return Err(BuildError::BadParam {
                param: "basewidth",
                value: v,
                why: "it must not be negative",
            });
        }
        self.basewidth = v;
        Ok(())
    }

    /// Sets the summit spike height (negative becomes 0).
    pub fn set_summit_delta(&mut self, v: f64) -> Result<(), BuildError> {
        self.summit_delta = finite("summit_delta", v)?.max(0.0);
        Ok(())
    }

    /// Sets the utility range; `minutil ≥ maxutil` is an error.
    pub fn set_min_max_util(&mut self, minutil: f64, maxutil: f64) -> Result<(), BuildError> {
        let minutil = finite("minutil", minutil)?;
        let maxutil = finite("maxutil", maxutil)?;
        if minutil >= maxutil {
            return Err(BuildError::BadUtilityRange { minutil, maxutil });
        }
        self.minutil = minutil;
        self.maxutil = maxutil;
        Ok(())
    }

    /// Sets everything at once.
    pub fn set_params(
        &mut self,
        summit: f64,
        basewidth: f64,
        summit_delta: f64,
        minutil: f64,
        maxutil: f64,
    ) -> Result<(), BuildError> {
        self.set_summit(summit)?;
        self.set_basewidth(basewidth)?;
        self.set_summit_delta(summit_delta)?;
        self.set_min_max_util(minutil, maxutil)
    }

    /// The one-variable domain.
    pub fn domain(&self) -> &Domain {
        &self.domain
    }

    /// The summit.
    pub fn summit(&self) -> f64 {
        self.summit
    }

    /// The base width.
    pub fn basewidth(&self) -> f64 {
        self.basewidth
    }

    /// The summit spike height.
    pub fn summit_delta(&self) -> f64 {
        self.summit_delta
    }

    /// The minimum utility.
    pub fn minutil(&self) -> f64 {
        self.minutil
    }

    /// The maximum utility.
    pub fn maxutil(&self) -> f64 {
        self.maxutil
    }

    /// Notes about suspicious but accepted parameters.
    pub fn warnings(&self) -> &[String] {
        &self.warnings
    }

    /// The highest index.
    pub(crate) fn max_index(&self) -> u32 {
        self.domain.dim(0).max_index()
    }

    /// `round(v/δ)` clamped to the domain (no low subtracted: the quirk).
    pub(crate) fn index(&self, v: f64) -> u32 {
        round_index(v / self.domain.dim(0).delta(), self.max_index())
    }

    /// The base width in grid steps, `floor((basewidth + δ/2)/δ)`.
    pub(crate) fn i_basewidth(&self) -> f64 {
        let d = self.domain.dim(0).delta();
        ((self.basewidth + d / 2.0) / d).floor()
    }

    /// The ramp's slope magnitude, or the division-by-zero error.
    pub(crate) fn ramp_slope(&self, builder: &'static str) -> Result<f64, BuildError> {
        let ib = self.i_basewidth();
        if ib <= 0.0 {
            return Err(BuildError::ZeroWidthRamp {
                builder,
                basewidth: self.basewidth,
            });
        }
        Ok((self.maxutil - self.minutil) / ib)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn parameter_checks() {
        let d: Domain = "depth:0:100:101".parse().unwrap();
        let mut h = Hleq::new(&d, "depth").unwrap();
        assert!(matches!(
            h.set_basewidth(-1.0),
            Err(BuildError::BadParam {
                param: "basewidth",
                ..
            })
        ));
        assert!(h.set_min_max_util(5.0, 5.0).is_err());
        h.set_summit_delta(-3.0).unwrap();
        assert_eq!(h.summit_delta(), 0.0);
        h.set_summit(150.0).unwrap();
        assert_eq!(h.warnings().len(), 1);
        assert_eq!(h.index(150.0), 100);
        assert_eq!(h.index(-4.0), 0);
        h.set_basewidth(0.4).unwrap();
        assert!(h.ramp_slope("test").is_err());
        h.set_basewidth(10.0).unwrap();
        assert_eq!(h.ramp_slope("test").unwrap(), 10.0);
        assert!(Hleq::new(&d, "speed").is_err());
        let one: Domain = "x:1:1:1".parse().unwrap();
        assert!(Hleq::new(&one, "x").is_err());
    }
}
