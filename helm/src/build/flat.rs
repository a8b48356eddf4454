//! A flat, allocation-light list of pieces used while building (spec §1.2–1.3 on a
//! builder's working set): bounds in one vector, coefficients in another, like the
//! [`IvpFunction`](crate::ivp::IvpFunction) storage. Builders that make hundreds of
//! pieces (the Reflector, the coupler's cross product) work here and convert to owned
//! [`Piece`]s only once, when the function is made.

use crate::ivp::{Piece, PieceRef};

/// Pieces of one dimension count, stored flat.
#[derive(Debug, Clone, PartialEq, Default)]
pub(crate) struct FlatPieces {
    dim: usize,
    /// Per piece: `lo[0..dim]` then `hi[0..dim]`.
    bounds: Vec<u32>,
    /// Per piece: `slope[0..dim]` then the intercept.
    coefs: Vec<f64>,
}

impl FlatPieces {
    /// An empty list for `dim` dimensions with room for `cap` pieces.
    pub(crate) fn with_capacity(dim: usize, cap: usize) -> Self {
        FlatPieces {
            dim,
            bounds: Vec::with_capacity(cap * 2 * dim),
            coefs: Vec::with_capacity(cap * (dim + 1)),
        }
    }

    /// Empties the list and sets its dimension count, keeping the storage.
    pub(crate) fn reset(&mut self, dim: usize) {
        self.dim = dim;
        self.bounds.clear();
        self.coefs.clear();
    }

    /// Fails as [`IvpFunction::from_flat`](crate::ivp::IvpFunction::from_flat) would
    /// on a piece outside `domain`.
    pub(crate) fn check_in(&self, domain: &crate::ivp::Domain) -> Result<(), crate::ivp::IvpError> {
        crate::ivp::check_piece_bounds(domain, &self.bounds)
    }

    /// Makes room for `n` more pieces.
    pub(crate) fn reserve(&mut self, n: usize) {
        self.bounds.reserve(n * 2 * self.dim);
        self.coefs.reserve(n * (self.dim + 1));
    }

    /// The dimension count.
    pub(crate) fn dim(&self) -> usize {
        self.dim
    }

    /// The number of pieces.
    pub(crate) fn len(&self) -> usize {
        self.coefs.len() / (self.dim + 1)
    }

    /// Appends a piece; `lo`, `hi` and `slopes` must have `dim` entries.
    pub(crate) fn push(&mut self, lo: &[u32], hi: &[u32], slopes: &[f64], intercept: f64) {
        self.bounds.extend_from_slice(lo);
        self.bounds.extend_from_slice(hi);
        self.coefs.extend_from_slice(slopes);
        self.coefs.push(intercept);
    }

    /// Appends a box with a zero function.
    pub(crate) fn push_box(&mut self, lo: &[u32], hi: &[u32]) {
        self.bounds.extend_from_slice(lo);
        self.bounds.extend_from_slice(hi);
        self.coefs.extend(std::iter::repeat_n(0.0, self.dim + 1));
    }

    /// Piece `i` as a borrowed view.
    pub(crate) fn get(&self, i: usize) -> PieceRef<'_> {
        let d = self.dim;
        let b = &self.bounds[i * 2 * d..(i + 1) * 2 * d];
        let c = &self.coefs[i * (d + 1)..(i + 1) * (d + 1)];
        PieceRef {
            lo: &b[..d],
            hi: &b[d..],
            slopes: &c[..d],
            intercept: c[d],
        }
    }

    /// Piece `i`'s bounds and mutable coefficients (slopes then intercept).
    pub(crate) fn split_mut(&mut self, i: usize) -> (&[u32], &[u32], &mut [f64]) {
        let d = self.dim;
        let b = &self.bounds[i * 2 * d..(i + 1) * 2 * d];
        let c = &mut self.coefs[i * (d + 1)..(i + 1) * (d + 1)];
        (&b[..d], &b[d..], c)
    }

    /// Piece `i`'s bounds, mutable.
    pub(crate) fn bounds_mut(&mut self, i: usize) -> (&mut [u32], &mut [u32]) {
        let d = self.dim;
        let b = &mut self.bounds[i * 2 * d..(i + 1) * 2 * d];
        b.split_at_mut(d)
    }

    /// All pieces as views.
    pub(crate) fn iter(&self) -> impl Iterator<Item = PieceRef<'_>> + '_ {
        (0..self.len()).map(|i| self.get(i))
    }

    /// The PDMap normalisation of spec §1.3: shift by `base − min`, then scale every
    /// coefficient by `range/(max − min)`; nothing for a flat function.
    pub(crate) fn normalize(&mut self, base: f64, range: f64) {
        let mut it = self.iter().map(|p| (p.min_val(), p.max_val()));
        let (mut lo, mut hi) = match it.next() {
            Some(v) => v,
            None => return,
        };
        for (mn, mx) in it {
            lo = lo.min(mn);
            hi = hi.max(mx);
        }
        if hi - lo <= 0.0 {
            return;
        }
        let k = range / (hi - lo);
        let d = self.dim;
        for c in self.coefs.chunks_exact_mut(d + 1) {
            c[d] += base - lo;
            for v in c.iter_mut() {
                *v *= k;
            }
        }
    }

    /// The coupler's raw product: every pair of `a` (outer) and `b` (inner) pieces,
    /// bounds and slopes concatenated, intercepts summed.
    pub(crate) fn cross(a: &FlatPieces, b: &FlatPieces) -> FlatPieces {
        let dim = a.dim + b.dim;
        let mut out = FlatPieces::with_capacity(dim, a.len() * b.len());
        for pa in a.iter() {
            for pb in b.iter() {
                out.bounds.extend_from_slice(pa.lo);
                out.bounds.extend_from_slice(pb.lo);
                out.bounds.extend_from_slice(pa.hi);
                out.bounds.extend_from_slice(pb.hi);
                out.coefs.extend_from_slice(pa.slopes);
                out.coefs.extend_from_slice(pb.slopes);
                out.coefs.push(pa.intercept + pb.intercept);
            }
        }
        out
    }

    /// The function over `domain` with these pieces, handing over the storage.
    pub(crate) fn into_function(
        self,
        domain: crate::ivp::Domain,
    ) -> Result<crate::ivp::IvpFunction, crate::ivp::IvpError> {
        crate::ivp::IvpFunction::from_flat(domain, self.bounds, self.coefs)
    }

    /// Owned pieces, in order.
    pub(crate) fn to_pieces(&self) -> Vec<Piece> {
        self.iter().map(|p| p.to_piece()).collect()
    }

    /// Flat pieces from views.
    pub(crate) fn from_refs<'a>(dim: usize, it: impl Iterator<Item = PieceRef<'a>>) -> Self {
        let mut out = FlatPieces::with_capacity(dim, 0);
        for p in it {
            out.push(p.lo, p.hi, p.slopes, p.intercept);
        }
        out
    }

    /// Every piece's bounds (`2·dim` per piece) and coefficients (`dim + 1` per
    /// piece), the coefficients writable: for a pass that fits all pieces in place
    /// without a per-piece split.
    pub(crate) fn bounds_and_coefs_mut(&mut self) -> (&[u32], &mut [f64]) {
        (&self.bounds, &mut self.coefs)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn push_normalise_cross() {
        let mut a = FlatPieces::with_capacity(1, 2);
        a.push(&[0], &[4], &[2.0], 0.0);
        a.push(&[5], &[9], &[-2.0], 18.0);
        a.normalize(0.0, 50.0);
        assert_eq!(a.get(0).max_val(), 50.0);
        let mut b = FlatPieces::with_capacity(1, 1);
        b.push_box(&[0], &[3]);
        let c = FlatPieces::cross(&a, &b);
        assert_eq!((c.dim(), c.len()), (2, 2));
        let p = c.get(1);
        assert_eq!((p.lo, p.hi), (&[5, 0][..], &[9, 3][..]));
        assert_eq!(c.to_pieces()[1].slopes, vec![-12.5, 0.0]);
        let mut e = c.clone();
        let (lo, hi) = e.bounds_mut(0);
        assert_eq!((lo.to_vec(), hi.to_vec()), (vec![0, 0], vec![4, 3]));
        lo[0] = 1;
        assert_eq!(e.get(0).lo, &[1, 0][..]);
        let (_, _, coefs) = e.split_mut(0);
        coefs[2] = 7.0;
        assert_eq!(e.get(0).intercept, 7.0);
        let d = FlatPieces::from_refs(2, c.iter());
        assert_eq!(d, c);
    }
}
