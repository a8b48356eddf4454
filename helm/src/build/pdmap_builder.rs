//! PDMapBuilder: ordered control points `(index, utility)` to linear pieces (spec §3.3,
//! §14 item 16), used by ZAIC_SPD.
//!
//! The first piece spans `[d0, d1]`; each later segment spans `[d_i + 1, d_{i+1}]` on the
//! line through its two control points. The reference quirk is kept: when two control
//! points are adjacent (`d_{i+1} = d_i + 1`), a non-final segment is emitted as
//! `[d_i, d_{i+1}]`, overlapping the previous piece at `d_i`, and a final one as the
//! single point `[d_last, d_last]`. Such a function is not a strict partition (the
//! solver sees two values at `d_i`); [`PdMapBuilder::pieces`] reports the pieces
//! exactly as the reference builds them.

use super::{finite, one_var, BuildError};
use crate::ivp::{Domain, IvpFunction, Piece};

/// Builds one-variable pieces from control points.
#[derive(Debug, Clone, PartialEq)]
pub struct PdMapBuilder {
    domain: Domain,
    points: Vec<(u32, f64)>,
}

impl PdMapBuilder {
    /// A builder for variable `var` of `domain`, with no control points.
    pub fn new(domain: &Domain, var: &str) -> Result<Self, BuildError> {
        Ok(PdMapBuilder {
            domain: one_var(domain, var)?,
            points: Vec::new(),
        })
    }

    /// Appends a control point (index, utility).
    pub fn add_point(&mut self, index: u32, util: f64) {
        self.points.push((index, util));
    }

    /// Replaces all control points.
    pub fn set_points(&mut self, points: Vec<(u32, f64)>) {
        self.points = points;
    }

    /// The control points.
    pub fn points(&self) -> &[(u32, f64)] {
        &self.points
    }

    /// The pieces. The points must start at index 0, end at the last index, be strictly
    /// increasing and have finite utilities.
    pub fn pieces(&self) -> Result<Vec<Piece>, BuildError> {
        let last = self.domain.dim(0).max_index();
        let bad = |at: usize, why: &'static str| BuildError::BadControlPoints { at, why };
        let first = self
            .points
            .first()
            .ok_or(bad(0, "there are no control points"))?;
        if first.0 != 0 {
            return Err(bad(0, "the first point must be at index 0"));
        }
        for (i, &(ix, u)) in self.points.iter().enumerate() {
            finite("control point utility", u)?;
            if i > 0 && ix <= self.points[i - 1].0 {
                return Err(bad(i, "indices must be strictly increasing"));
            }
        }
        let n = self.points.len();
        if self.points[n - 1].0 != last {
            return Err(bad(
                n - 1,
                "the last point must be at the domain's last index",
            ));
        }
        if n == 1 {
            return Ok(vec![Piece::constant(vec![0], vec![0], first.1)]);
        }
        let line = |a: (u32, f64), b: (u32, f64)| {
            let slope = (b.1 - a.1) / f64::from(b.0 - a.0);
            (slope, a.1 - slope * f64::from(a.0))
        };
        let mut out = Vec::with_capacity(n - 1);
        for i in 0..n - 1 {
            let (a, b) = (self.points[i], self.points[i + 1]);
            let (m, c) = line(a, b);
            let piece = if i == 0 {
                Piece::new(vec![a.0], vec![b.0], vec![m], c)
            } else if b.0 == a.0 + 1 {
                if i + 1 < n - 1 {
                    Piece::new(vec![a.0], vec![b.0], vec![m], c)
                } else {
                    Piece::constant(vec![b.0], vec![b.0], b.1)
                }
            } else {
                Piece::new(vec![a.0 + 1], vec![b.0], vec![m], c)
            };
            out.push(piece);
        }
        Ok(out)
    }

    /// The IvP function over the one-variable domain.
    pub fn extract(&self) -> Result<IvpFunction, BuildError> {
        Ok(IvpFunction::new(self.domain.clone(), self.pieces()?)?)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::ivp::IvpError;

    fn builder() -> PdMapBuilder {
        let d: Domain = "speed:0:4:41".parse().unwrap();
        PdMapBuilder::new(&d, "speed").unwrap()
    }

    #[test]
    fn builds_lines_between_points() {
        let mut b = builder();
        b.set_points(vec![(0, 0.0), (10, 50.0), (20, 100.0), (40, 0.0)]);
        let f = b.extract().unwrap();
        f.check_partition().unwrap();
        assert_eq!(f.len(), 3);
        assert_eq!(f.eval(&[10]), Some(50.0));
        assert_eq!(f.eval(&[15]), Some(75.0));
        assert_eq!(f.eval(&[30]), Some(50.0));
    }

    #[test]
    fn adjacent_points_overlap_quirk() {
        let mut b = builder();
        b.set_points(vec![
            (0, 0.0),
            (10, 50.0),
            (11, 100.0),
            (39, 20.0),
            (40, 0.0),
        ]);
        let p = b.pieces().unwrap();
        assert_eq!(
            (p[1].lo[0], p[1].hi[0]),
            (10, 11),
            "overlaps the first piece at 10"
        );
        assert_eq!((p[3].lo[0], p[3].hi[0], p[3].intercept), (40, 40, 0.0));
        let f = b.extract().unwrap();
        assert!(matches!(
            f.check_partition(),
            Err(IvpError::NotAPartition { holders: 2, .. })
        ));
    }

    #[test]
    fn rejects_bad_points() {
        let mut b = builder();
        assert!(b.pieces().is_err());
        b.set_points(vec![(1, 0.0), (40, 1.0)]);
        assert!(b.pieces().is_err());
        b.set_points(vec![(0, 0.0), (20, 1.0), (20, 2.0), (40, 1.0)]);
        assert!(matches!(
            b.pieces(),
            Err(BuildError::BadControlPoints { at: 2, .. })
        ));
        b.set_points(vec![(0, 0.0), (39, 1.0)]);
        assert!(b.pieces().is_err());
        b.set_points(vec![(0, f64::NAN), (40, 1.0)]);
        assert!(b.pieces().is_err());
        b.add_point(41, 3.0);
        assert_eq!(b.points().len(), 3);
        assert!(PdMapBuilder::new(&"x:0:1:2".parse().unwrap(), "y").is_err());
    }
}
