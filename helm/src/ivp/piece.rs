//! Pieces: integer boxes with a linear interior function (spec §1.2).
//!
//! A piece covers `lo[d]..=hi[d]` in every dimension `d` of its function's domain
//! (index space, both ends inclusive) and has the value
//! `Σ_d slope[d]·p[d] + intercept` at integer point `p`. Slopes are per index step.
//! [`Piece`] is the owned form builders produce; [`PieceRef`] is a borrowed view into
//! an [`IvpFunction`](super::IvpFunction)'s flat storage, used on hot paths.

/// An owned piece, as builders and tests create them.
#[derive(Debug, Clone, PartialEq)]
pub struct Piece {
    /// Lowest index per dimension (inclusive).
    pub lo: Vec<u32>,
    /// Highest index per dimension (inclusive).
    pub hi: Vec<u32>,
    /// Slope per dimension, in utility per index step.
    pub slopes: Vec<f64>,
    /// Value at the origin of index space.
    pub intercept: f64,
}

impl Piece {
    /// A piece from its bounds and linear function.
    pub fn new(lo: Vec<u32>, hi: Vec<u32>, slopes: Vec<f64>, intercept: f64) -> Self {
        Piece {
            lo,
            hi,
            slopes,
            intercept,
        }
    }

    /// A constant piece.
    pub fn constant(lo: Vec<u32>, hi: Vec<u32>, value: f64) -> Self {
        let n = lo.len();
        Piece::new(lo, hi, vec![0.0; n], value)
    }

    /// A borrowed view of this piece.
    pub fn as_ref(&self) -> PieceRef<'_> {
        PieceRef {
            lo: &self.lo,
            hi: &self.hi,
            slopes: &self.slopes,
            intercept: self.intercept,
        }
    }
}

/// A borrowed piece.
#[derive(Debug, Clone, Copy)]
pub struct PieceRef<'a> {
    /// Lowest index per dimension (inclusive).
    pub lo: &'a [u32],
    /// Highest index per dimension (inclusive).
    pub hi: &'a [u32],
    /// Slope per dimension.
    pub slopes: &'a [f64],
    /// Value at the origin of index space.
    pub intercept: f64,
}

impl PieceRef<'_> {
    /// The number of dimensions.
    pub fn dim(&self) -> usize {
        self.lo.len()
    }

    /// `true` when integer point `p` lies in the box.
    pub fn contains(&self, p: &[u32]) -> bool {
        p.iter()
            .zip(self.lo.iter().zip(self.hi))
            .all(|(&v, (&l, &h))| l <= v && v <= h)
    }

    /// The linear function at `p` (whether or not `p` is inside the box).
    pub fn eval(&self, p: &[u32]) -> f64 {
        linear_at(self.slopes, self.intercept, p)
    }

    /// The maximum over the box (the reference's `maxVal`).
    pub fn max_val(&self) -> f64 {
        box_extreme(self.slopes, self.intercept, self.lo, self.hi, true)
    }

    /// The minimum over the box (the reference's `minVal`).
    pub fn min_val(&self) -> f64 {
        box_extreme(self.slopes, self.intercept, self.lo, self.hi, false)
    }

    /// The point where the maximum is reached, with the reference's rule: the low end
    /// where the slope is negative, otherwise (zero slope too) the high end.
    pub fn max_pt(&self, out: &mut [u32]) {
        max_point(self.slopes, self.lo, self.hi, out);
    }

    /// The maximum over the part of the box inside `qlo..=qhi`, or `None` if they do
    /// not overlap.
    #[inline]
    pub fn max_within(&self, qlo: &[u32], qhi: &[u32]) -> Option<f64> {
        let mut v = self.intercept;
        for d in 0..self.lo.len() {
            let l = self.lo[d].max(qlo[d]);
            let h = self.hi[d].min(qhi[d]);
            if l > h {
                return None;
            }
            let s = self.slopes[d];
            v += if s < 0.0 {
                s * f64::from(l)
            } else {
                s * f64::from(h)
            };
        }
        Some(v)
    }

    /// `true` when the box overlaps `qlo..=qhi`.
    #[inline]
    pub fn overlaps(&self, qlo: &[u32], qhi: &[u32]) -> bool {
        (0..self.lo.len()).all(|d| self.lo[d] <= qhi[d] && qlo[d] <= self.hi[d])
    }

    /// An owned copy.
    pub fn to_piece(&self) -> Piece {
        Piece::new(
            self.lo.to_vec(),
            self.hi.to_vec(),
            self.slopes.to_vec(),
            self.intercept,
        )
    }
}

/// `Σ slope[d]·p[d] + intercept`.
pub(crate) fn linear_at(slopes: &[f64], intercept: f64, p: &[u32]) -> f64 {
    slopes
        .iter()
        .zip(p)
        .fold(intercept, |acc, (&s, &x)| acc + s * f64::from(x))
}

/// The maximum (`max = true`) or minimum of a linear function over an integer box.
pub(crate) fn box_extreme(
    slopes: &[f64],
    intercept: f64,
    lo: &[u32],
    hi: &[u32],
    max: bool,
) -> f64 {
    let mut v = intercept;
    for d in 0..slopes.len() {
        let s = slopes[d];
        let take_hi = (s >= 0.0) == max;
        v += s * f64::from(if take_hi { hi[d] } else { lo[d] });
    }
    v
}

/// The reference's `maxPt`: low end for a negative slope, high end otherwise.
pub(crate) fn max_point(slopes: &[f64], lo: &[u32], hi: &[u32], out: &mut [u32]) {
    for d in 0..slopes.len() {
        out[d] = if slopes[d] < 0.0 { lo[d] } else { hi[d] };
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn extremes_of_a_linear_box() {
        let p = Piece::new(vec![2, 0], vec![5, 10], vec![1.0, -0.5], 3.0);
        let r = p.as_ref();
        assert_eq!(r.max_val(), 3.0 + 5.0);
        assert_eq!(r.min_val(), 3.0 + 2.0 - 5.0);
        let mut pt = [0; 2];
        r.max_pt(&mut pt);
        assert_eq!(pt, [5, 0]);
        assert_eq!(r.max_within(&[0, 4], &[3, 6]), Some(3.0 + 3.0 - 2.0));
        assert_eq!(r.max_within(&[6, 0], &[9, 9]), None);
        assert!(r.contains(&[2, 10]));
        assert!(!r.contains(&[1, 10]));
        let flat = Piece::constant(vec![0], vec![9], 1.0);
        flat.as_ref().max_pt(&mut pt[..1]);
        assert_eq!(pt[0], 9, "zero slope selects the high end");
    }
}
