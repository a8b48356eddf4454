//! ZAIC_Vector: an arbitrary one-dimensional piecewise-linear utility given by parallel
//! lists of domain values and utilities (spec §3.5).
//!
//! Values are snapped to the nearest index and sorted; the mapping is extended to both
//! ends of the domain with the nearest utility; points that land on the same index are
//! averaged; then one linear piece joins each pair of consecutive points (the first
//! piece includes its left point, later ones start one index after theirs). An
//! optional fitting tolerance re-fits the result with the ZAIC_PEAK rule, merging
//! nearly collinear pieces.

use super::fit::fit_pieces_into;
use super::zaic_peak::segments_to_function;
use super::{finite, one_var, BuildError};
use crate::ivp::{Domain, IvpFunction, Piece, Snap};

/// The ZAIC_Vector builder.
#[derive(Debug, Clone, PartialEq)]
pub struct ZaicVector {
    domain: Domain,
    domain_vals: Vec<f64>,
    range_vals: Vec<f64>,
    tolerance: Option<f64>,
}

impl ZaicVector {
    /// A builder for variable `var` of `domain` (at least two points).
    pub fn new(domain: &Domain, var: &str) -> Result<Self, BuildError> {
        let domain = one_var(domain, var)?;
        if domain.dim(0).points() < 2 {
            return Err(BuildError::BadDomain {
                domain: domain.to_string(),
                why: "ZAIC_Vector needs at least two points",
            });
        }
        Ok(ZaicVector {
            domain,
            domain_vals: Vec::new(),
            range_vals: Vec::new(),
            tolerance: None,
        })
    }

    /// Sets the domain values (native units; clipped to the domain when building).
    pub fn set_domain_vals(&mut self, vals: Vec<f64>) {
        self.domain_vals = vals;
    }

    /// Sets the utilities, one per domain value.
    pub fn set_range_vals(&mut self, vals: Vec<f64>) {
        self.range_vals = vals;
    }

    /// Re-fits the pieces with this tolerance (`None`: keep one piece per segment).
    pub fn set_tolerance(&mut self, tol: Option<f64>) {
        self.tolerance = tol;
    }

    /// The merged `(index, utility)` points the pieces join.
    pub fn index_points(&self) -> Result<Vec<(u32, f64)>, BuildError> {
        if self.domain_vals.len() != self.range_vals.len() {
            return Err(BuildError::BadControlPoints {
                at: self.domain_vals.len().min(self.range_vals.len()),
                why: "domain and range lists differ in length",
            });
        }
        if self.domain_vals.is_empty() {
            return Err(BuildError::BadControlPoints {
                at: 0,
                why: "there are no points",
            });
        }
        let dim = self.domain.dim(0);
        let mut pairs = Vec::with_capacity(self.domain_vals.len());
        for (&v, &u) in self.domain_vals.iter().zip(&self.range_vals) {
            let v = finite("domain value", v)?;
            let u = finite("utility", u)?;
            pairs.push((v, u));
        }
        // Stable sort by value keeps the given order among equal values.
        pairs.sort_by(|a, b| a.0.total_cmp(&b.0));
        let mut ix: Vec<(u32, f64)> = pairs
            .iter()
            .map(|&(v, u)| (dim.index_of(v, Snap::Nearest), u))
            .collect();
        if let Some(&(i0, u0)) = ix.first() {
            if i0 != 0 {
                ix.insert(0, (0, u0));
            }
        }
        let last = dim.max_index();
        if let Some(&(il, ul)) = ix.last() {
            if il != last {
                ix.push((last, ul));
            }
        }
        let mut out: Vec<(u32, f64)> = Vec::with_capacity(ix.len());
        let mut k = 0;
        while k < ix.len() {
            let (i, mut total) = ix[k];
            let mut count = 1.0;
            k += 1;
            while k < ix.len() && ix[k].0 == i {
                total += ix[k].1;
                count += 1.0;
                k += 1;
            }
            out.push((i, total / count));
        }
        Ok(out)
    }

    /// The pieces, low index first.
    pub fn pieces(&self) -> Result<Vec<Piece>, BuildError> {
        let pts = self.index_points()?;
        let mut out = Vec::with_capacity(pts.len());
        for (k, w) in pts.windows(2).enumerate() {
            let ((a, ua), (b, ub)) = (w[0], w[1]);
            let run = f64::from(b - a);
            let slope = if run > 0.0 { (ub - ua) / run } else { 0.0 };
            let lo = if k == 0 { a } else { a + 1 };
            out.push(Piece::new(
                vec![lo],
                vec![b],
                vec![slope],
                ua - slope * f64::from(a),
            ));
        }
        Ok(out)
    }

    /// The IvP function over the one-variable domain.
    pub fn extract(&self) -> Result<IvpFunction, BuildError> {
        let pieces = self.pieces()?;
        match self.tolerance {
            None => Ok(IvpFunction::new(self.domain.clone(), pieces)?),
            Some(tol) => {
                let tol = finite("tolerance", tol)?.max(0.0);
                let f = IvpFunction::new(self.domain.clone(), pieces)?;
                let n = self.domain.dim(0).points();
                let vals: Vec<f64> = (0..n).map(|i| f.eval(&[i]).unwrap_or(0.0)).collect();
                let mut segs = Vec::new();
                fit_pieces_into(&vals, tol, &mut segs);
                Ok(segments_to_function(&self.domain, &segs)?)
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn depth() -> Domain {
        "depth:0:100:101".parse().unwrap()
    }

    #[test]
    fn joins_sorted_points_and_extends_the_ends() {
        let mut z = ZaicVector::new(&depth(), "depth").unwrap();
        z.set_domain_vals(vec![60.0, 20.0, 40.0]);
        z.set_range_vals(vec![0.0, 50.0, 100.0]);
        assert_eq!(
            z.index_points().unwrap(),
            vec![(0, 50.0), (20, 50.0), (40, 100.0), (60, 0.0), (100, 0.0)]
        );
        let f = z.extract().unwrap();
        f.check_partition().unwrap();
        assert_eq!(f.len(), 4);
        assert_eq!(f.eval(&[30]), Some(75.0));
        assert_eq!(f.eval(&[50]), Some(50.0));
        assert_eq!(f.eval(&[10]), Some(50.0));
        z.set_tolerance(Some(0.001));
        let g = z.extract().unwrap();
        g.check_partition().unwrap();
        assert_eq!(g.eval(&[30]), Some(75.0));
    }

    #[test]
    fn averages_collisions_and_rejects_bad_input() {
        let mut z = ZaicVector::new(&depth(), "depth").unwrap();
        z.set_domain_vals(vec![0.0, 50.2, 49.9, 100.0]);
        z.set_range_vals(vec![0.0, 40.0, 60.0, 0.0]);
        assert_eq!(
            z.index_points().unwrap(),
            vec![(0, 0.0), (50, 50.0), (100, 0.0)]
        );
        z.extract().unwrap().check_partition().unwrap();
        z.set_range_vals(vec![1.0]);
        assert!(z.pieces().is_err());
        z.set_domain_vals(vec![]);
        z.set_range_vals(vec![]);
        assert!(z.pieces().is_err());
        z.set_domain_vals(vec![f64::NAN]);
        z.set_range_vals(vec![1.0]);
        assert!(z.pieces().is_err());
        assert!(ZaicVector::new(&"x:2:2:1".parse().unwrap(), "x").is_err());
    }
}
