//! ZAIC_LEQ: "less than or equal to the summit is good" (spec §3.2), used by
//! BHV_MaxDepth and BHV_MaxSpeed.
//!
//! Pieces, low to high index: a plateau `[0, i1]` at `maxutil` rising by
//! [`BREAK_TIES`] per index (so values nearer the summit win ties);
//! optionally a one-point spike at the summit of `maxutil + summit_delta` (then the
//! plateau ends at `i1 − 1`); a ramp `[i1 + 1, i2]` down to `minutil` over the base
//! width; a tail `[i2 + 1, N − 1]` at `minutil` falling by the tie-break slope.
//! `i1 = round(summit/δ)`, `i2 = round((summit + basewidth)/δ)` (see
//! [`Hleq`] for the index quirk).

use super::zaic_hleq::{Hleq, BREAK_TIES};
use super::BuildError;
use crate::ivp::{Domain, IvpFunction, Piece};

/// The ZAIC_LEQ builder.
#[derive(Debug, Clone, PartialEq)]
pub struct ZaicLeq {
    hleq: Hleq,
}

impl ZaicLeq {
    /// A builder for variable `var` of `domain` (defaults as [`Hleq::new`]).
    pub fn new(domain: &Domain, var: &str) -> Result<Self, BuildError> {
        Ok(ZaicLeq {
            hleq: Hleq::new(domain, var)?,
        })
    }

    /// The shared parameters.
    pub fn hleq(&self) -> &Hleq {
        &self.hleq
    }

    /// The shared parameters, for setting.
    pub fn hleq_mut(&mut self) -> &mut Hleq {
        &mut self.hleq
    }

    /// Sets summit, base width, summit delta and utility range.
    pub fn set_params(
        &mut self,
        summit: f64,
        basewidth: f64,
        summit_delta: f64,
        minutil: f64,
        maxutil: f64,
    ) -> Result<(), BuildError> {
        self.hleq
            .set_params(summit, basewidth, summit_delta, minutil, maxutil)
    }

    /// The pieces, low index first.
    pub fn pieces(&self) -> Result<Vec<Piece>, BuildError> {
        let h = &self.hleq;
        let last = h.max_index();
        let i2 = h.index(h.summit() + h.basewidth());
        let i1 = h.index(h.summit()).min(i2);
        let (max, min) = (h.maxutil(), h.minutil());
        let f = f64::from;
        let mut out = Vec::with_capacity(4);
        let seg =
            |lo: u32, hi: u32, slope: f64, b: f64| Piece::new(vec![lo], vec![hi], vec![slope], b);
        let plateau_b = max - BREAK_TIES * f(i1);
        if h.summit_delta() > 0.0 && i1 > 1 {
            out.push(seg(0, i1 - 1, BREAK_TIES, plateau_b));
            out.push(seg(i1, i1, 0.0, max + h.summit_delta()));
        } else {
            out.push(seg(0, i1, BREAK_TIES, plateau_b));
        }
        if i1 < i2 {
            let slope = -h.ramp_slope("ZAIC_LEQ")?;
            let b = if i1 > 0 {
                max - slope * f(i1)
            } else {
                min - slope * f(i2)
            };
            out.push(seg(i1 + 1, i2, slope, b));
        }
        if i2 < last {
            out.push(seg(i2 + 1, last, -BREAK_TIES, min + BREAK_TIES * f(i2)));
        }
        Ok(out)
    }

    /// The IvP function over the one-variable domain.
    pub fn extract(&self) -> Result<IvpFunction, BuildError> {
        Ok(IvpFunction::new(
            self.hleq.domain().clone(),
            self.pieces()?,
        )?)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn depth() -> Domain {
        "depth:0:100:101".parse().unwrap()
    }

    #[test]
    fn plateau_ramp_tail() {
        let mut z = ZaicLeq::new(&depth(), "depth").unwrap();
        z.set_params(40.0, 20.0, 0.0, 0.0, 100.0).unwrap();
        let f = z.extract().unwrap();
        f.check_partition().unwrap();
        assert_eq!(f.len(), 3);
        let close = |a: f64, b: f64| (a - b).abs() < 1e-6;
        assert!(close(f.eval(&[40]).unwrap(), 100.0));
        assert!(
            f.eval(&[39]).unwrap() < f.eval(&[40]).unwrap(),
            "ties favour the summit"
        );
        assert!(close(f.eval(&[50]).unwrap(), 50.0));
        assert!(close(f.eval(&[60]).unwrap(), 0.0));
        assert!(f.eval(&[61]).unwrap() < 0.0 && f.eval(&[61]).unwrap() > -0.001);
        assert!(f.eval(&[70]).unwrap() < f.eval(&[61]).unwrap());
    }

    #[test]
    fn spike_edges_and_errors() {
        let mut z = ZaicLeq::new(&depth(), "depth").unwrap();
        z.set_params(40.0, 20.0, 15.0, 0.0, 100.0).unwrap();
        let f = z.extract().unwrap();
        f.check_partition().unwrap();
        assert_eq!(f.len(), 4);
        assert_eq!(f.eval(&[40]), Some(115.0));
        // Summit at the top: a single plateau.
        z.set_params(100.0, 20.0, 0.0, 0.0, 100.0).unwrap();
        let f = z.extract().unwrap();
        f.check_partition().unwrap();
        assert_eq!(f.len(), 1);
        // Summit at 0.
        z.set_params(0.0, 10.0, 0.0, 0.0, 100.0).unwrap();
        let f = z.extract().unwrap();
        f.check_partition().unwrap();
        assert!((f.eval(&[10]).unwrap()).abs() < 1e-9);
        // Ramp narrower than a grid step: the reference divides by zero.
        let speed: Domain = "speed:0:4:41".parse().unwrap();
        let mut z = ZaicLeq::new(&speed, "speed").unwrap();
        z.set_params(1.0, 0.04, 0.0, 0.0, 100.0).unwrap();
        assert!(z.extract().is_ok(), "rounds to no ramp");
        z.set_params(1.02, 0.04, 0.0, 0.0, 100.0).unwrap();
        assert!(matches!(z.extract(), Err(BuildError::ZeroWidthRamp { .. })));
        assert!(z.set_params(1.0, -1.0, 0.0, 0.0, 100.0).is_err());
        assert!(z.set_params(1.0, 1.0, 0.0, 100.0, 0.0).is_err());
    }
}
