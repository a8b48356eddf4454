//! ZAIC_HEQ: "greater than or equal to the summit is good" (spec §3.2), the mirror
//! image of [`ZaicLeq`](super::ZaicLeq).
//!
//! Pieces, low to high index: a tail `[0, i1 − 1]` at `minutil` with slope
//! `−BREAK_TIES`; a ramp `[i1, i2 − 1]` up to `maxutil` at the summit; a plateau
//! `[i2, N − 1]` at `maxutil` with slope `+BREAK_TIES`, optionally after a one-point
//! spike `maxutil + summit_delta` at `i2`. `i1 = round((summit − basewidth)/δ)`,
//! `i2 = round(summit/δ)`. The tie-break signs follow the spec's description of the
//! reference.

use super::zaic_hleq::{Hleq, BREAK_TIES};
use super::BuildError;
use crate::ivp::{Domain, IvpFunction, Piece};

/// The ZAIC_HEQ builder.
#[derive(Debug, Clone, PartialEq)]
pub struct ZaicHeq {
    hleq: Hleq,
}

impl ZaicHeq {
    /// A builder for variable `var` of `domain` (defaults as [`Hleq::new`]).
    pub fn new(domain: &Domain, var: &str) -> Result<Self, BuildError> {
        Ok(ZaicHeq {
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
        let i2 = h.index(h.summit());
        let i1 = h.index(h.summit() - h.basewidth()).min(i2);
        let (max, min) = (h.maxutil(), h.minutil());
        let f = f64::from;
        let seg =
            |lo: u32, hi: u32, slope: f64, b: f64| Piece::new(vec![lo], vec![hi], vec![slope], b);
        let mut out = Vec::with_capacity(4);
        if i1 > 0 {
            out.push(seg(0, i1 - 1, -BREAK_TIES, min + BREAK_TIES * f(i1)));
        }
        if i1 < i2 {
            let slope = h.ramp_slope("ZAIC_HEQ")?;
            let b = if i2 < last {
                max - slope * f(i2)
            } else {
                min - slope * f(i1)
            };
            out.push(seg(i1, i2 - 1, slope, b));
        }
        let plateau_b = max - BREAK_TIES * f(i2);
        if h.summit_delta() > 0.0 && i2 + 2 < last + 1 {
            out.push(seg(i2, i2, 0.0, max + h.summit_delta()));
            out.push(seg(i2 + 1, last, BREAK_TIES, plateau_b));
        } else {
            out.push(seg(i2, last, BREAK_TIES, plateau_b));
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

    #[test]
    fn tail_ramp_plateau() {
        let speed: Domain = "speed:0:4:41".parse().unwrap();
        let mut z = ZaicHeq::new(&speed, "speed").unwrap();
        z.set_params(2.0, 1.0, 0.0, 0.0, 100.0).unwrap();
        let f = z.extract().unwrap();
        f.check_partition().unwrap();
        assert_eq!(f.len(), 3);
        let close = |a: f64, b: f64| (a - b).abs() < 1e-6;
        assert!(close(f.eval(&[20]).unwrap(), 100.0));
        assert!(close(f.eval(&[15]).unwrap(), 50.0));
        assert!(close(f.eval(&[10]).unwrap(), 0.0));
        assert!(
            f.eval(&[3]).unwrap().abs() < 0.001,
            "tail within the tie-break"
        );
        assert!(f.eval(&[40]).unwrap() > 100.0 && f.eval(&[40]).unwrap() < 100.001);
    }

    #[test]
    fn spike_and_edges() {
        let depth: Domain = "depth:0:100:101".parse().unwrap();
        let mut z = ZaicHeq::new(&depth, "depth").unwrap();
        z.set_params(50.0, 30.0, 10.0, 10.0, 90.0).unwrap();
        let f = z.extract().unwrap();
        f.check_partition().unwrap();
        assert_eq!(f.len(), 4);
        assert_eq!(f.eval(&[50]), Some(100.0));
        assert!((f.eval(&[35]).unwrap() - 50.0).abs() < 1e-9);
        z.set_params(0.0, 30.0, 0.0, 0.0, 100.0).unwrap();
        let f = z.extract().unwrap();
        f.check_partition().unwrap();
        assert_eq!(f.len(), 1);
        z.set_params(100.0, 30.0, 5.0, 0.0, 100.0).unwrap();
        let f = z.extract().unwrap();
        f.check_partition().unwrap();
        assert!((f.eval(&[100]).unwrap() - 100.0).abs() < 1e-9);
        assert!((f.eval(&[70]).unwrap()).abs() < 1e-9);
        assert!(z.set_params(1.0, -2.0, 0.0, 0.0, 100.0).is_err());
    }
}
