//! A flat, allocation-light list of pieces used while building (spec §1.2–1.3 on a
//! builder's working set): bounds in one vector, coefficients in another, like the
//! [`IvpFunction`](crate::ivp::IvpFunction) storage. Builders that make hundreds of
//! pieces (the Reflector, the coupler's cross product) work here and convert to owned
//! [`Piece`]s only once, when the function is made.

use crate::ivp::{Extremes, Piece, PieceRef};

/// Pieces of one dimension count, stored flat.
///
/// Equality compares the pieces, not the cached extremes.
#[derive(Debug, Clone, Default)]
pub(crate) struct FlatPieces {
    dim: usize,
    /// Per piece: `lo[0..dim]` then `hi[0..dim]`.
    bounds: Vec<u32>,
    /// Per piece: `slope[0..dim]` then the intercept.
    coefs: Vec<f64>,
    /// The pieces' extremes as [`normalize`](Self::normalize) left them, handed to the
    /// function by [`into_function`](Self::into_function) so it need not recompute
    /// them; every method that changes a piece drops them.
    extremes: Option<Extremes>,
}

impl PartialEq for FlatPieces {
    fn eq(&self, other: &Self) -> bool {
        self.dim == other.dim && self.bounds == other.bounds && self.coefs == other.coefs
    }
}

impl FlatPieces {
    /// An empty list for `dim` dimensions with room for `cap` pieces.
    pub(crate) fn with_capacity(dim: usize, cap: usize) -> Self {
        FlatPieces {
            dim,
            bounds: Vec::with_capacity(cap * 2 * dim),
            coefs: Vec::with_capacity(cap * (dim + 1)),
            extremes: None,
        }
    }

    /// Empties the list and sets its dimension count, keeping the storage.
    pub(crate) fn reset(&mut self, dim: usize) {
        self.dim = dim;
        self.extremes = None;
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
    #[inline]
    pub(crate) fn dim(&self) -> usize {
        self.dim
    }

    /// The number of pieces.
    #[inline]
    pub(crate) fn len(&self) -> usize {
        self.coefs.len() / (self.dim + 1)
    }

    /// Appends a piece; `lo`, `hi` and `slopes` must have `dim` entries.
    #[inline]
    pub(crate) fn push(&mut self, lo: &[u32], hi: &[u32], slopes: &[f64], intercept: f64) {
        self.extremes = None;
        self.bounds.extend_from_slice(lo);
        self.bounds.extend_from_slice(hi);
        self.coefs.extend_from_slice(slopes);
        self.coefs.push(intercept);
    }

    /// Appends a box with a zero function.
    #[inline]
    pub(crate) fn push_box(&mut self, lo: &[u32], hi: &[u32]) {
        self.extremes = None;
        let done = match self.dim {
            1 => self.push_box_n::<1>(lo, hi),
            2 => self.push_box_n::<2>(lo, hi),
            3 => self.push_box_n::<3>(lo, hi),
            _ => false,
        };
        if !done {
            self.bounds.extend_from_slice(lo);
            self.bounds.extend_from_slice(hi);
            self.coefs.resize(self.coefs.len() + self.dim + 1, 0.0);
        }
    }

    /// [`push_box`](Self::push_box) for boxes of `D` dimensions, copied as fixed-size
    /// arrays (moves, where slices of run-time length cost a `memcpy` call each);
    /// `false`, appending nothing, if `lo` or `hi` has another length.
    #[inline(always)]
    fn push_box_n<const D: usize>(&mut self, lo: &[u32], hi: &[u32]) -> bool {
        let (Ok(lo), Ok(hi)) = (<&[u32; D]>::try_from(lo), <&[u32; D]>::try_from(hi)) else {
            return false;
        };
        self.bounds.extend_from_slice(lo);
        self.bounds.extend_from_slice(hi);
        // A constant-length slice of zeros: one copy of `D + 1` values.
        const ZEROS: [f64; 5] = [0.0; 5];
        self.coefs.extend_from_slice(&ZEROS[..D + 1]);
        true
    }

    /// Piece `i` as a borrowed view.
    #[inline]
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
    #[inline]
    pub(crate) fn split_mut(&mut self, i: usize) -> (&[u32], &[u32], &mut [f64]) {
        self.extremes = None;
        let d = self.dim;
        let b = &self.bounds[i * 2 * d..(i + 1) * 2 * d];
        let c = &mut self.coefs[i * (d + 1)..(i + 1) * (d + 1)];
        (&b[..d], &b[d..], c)
    }

    /// Piece `i`'s bounds, mutable.
    #[inline]
    pub(crate) fn bounds_mut(&mut self, i: usize) -> (&mut [u32], &mut [u32]) {
        self.extremes = None;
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
    ///
    /// The pass that scales a piece also takes its new extremes for the function (see
    /// [`Extremes`]): the values the function would compute from the same
    /// coefficients later, with the piece's data still in cache.
    pub(crate) fn normalize(&mut self, base: f64, range: f64) {
        // Written out per dimension count, so the loops over dimensions unroll.
        match self.dim {
            1 => self.normalize_n::<1>(base, range),
            2 => self.normalize_n::<2>(base, range),
            3 => self.normalize_n::<3>(base, range),
            4 => self.normalize_n::<4>(base, range),
            _ => self.normalize_n::<0>(base, range),
        }
    }

    /// [`normalize`](Self::normalize) for `D` dimensions (`D = 0`: any count).
    #[inline(always)]
    fn normalize_n<const D: usize>(&mut self, base: f64, range: f64) {
        self.extremes = None;
        let d = if D == 0 { self.dim } else { D };
        let n = self.len();
        if n == 0 {
            return;
        }
        // The range of values: the first piece starts it, the others widen it.
        let (mut lo, mut hi) = (0.0, 0.0);
        let mut widen = |i: usize, (mn, mx): (f64, f64)| {
            if i == 0 {
                (lo, hi) = (mn, mx);
            } else {
                lo = f64::min(lo, mn);
                hi = f64::max(hi, mx);
            }
        };
        if d == 0 {
            // A piece without dimensions is its intercept.
            for (i, &c) in self.coefs.iter().enumerate() {
                widen(i, (c, c));
            }
        } else {
            let pieces = self
                .bounds
                .chunks_exact(2 * d)
                .zip(self.coefs.chunks_exact(d + 1));
            for (i, (b, c)) in pieces.enumerate() {
                widen(i, extremes_of::<D>(d, b, c));
            }
        }
        if hi - lo <= 0.0 {
            return;
        }
        let k = range / (hi - lo);
        let mut e = Extremes::start(Vec::with_capacity(n));
        let scale = |c: &mut [f64]| {
            c[d] += base - lo;
            for v in c.iter_mut() {
                *v *= k;
            }
        };
        if d == 0 {
            for c in self.coefs.chunks_exact_mut(1) {
                scale(c);
                e.add(c[0], c[0]);
            }
        } else {
            let pieces = self
                .coefs
                .chunks_exact_mut(d + 1)
                .zip(self.bounds.chunks_exact(2 * d));
            for (c, b) in pieces {
                scale(c);
                let (mn, mx) = extremes_of::<D>(d, b, c);
                e.add(mn, mx);
            }
        }
        self.extremes = Some(e);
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
        crate::ivp::IvpFunction::from_flat_with(domain, self.bounds, self.coefs, self.extremes)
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
    /// without a per-piece split. Drops the cached extremes, as every change does.
    pub(crate) fn bounds_and_coefs_mut(&mut self) -> (&[u32], &mut [f64]) {
        self.extremes = None;
        (&self.bounds, &mut self.coefs)
    }
}

/// A piece's minimum and maximum over its box, from its bounds `b` (`lo` then `hi`)
/// and coefficients `c` (slopes then intercept) in `d` dimensions (`D`, if not 0):
/// the values [`PieceRef::min_val`] and [`PieceRef::max_val`] compute, by the same
/// operations in the same order (from the intercept, dimension by dimension, the
/// slope times the low end where `ivp::piece::box_extreme` picks it, else the high
/// end).
#[inline(always)]
fn extremes_of<const D: usize>(d: usize, b: &[u32], c: &[f64]) -> (f64, f64) {
    let d = if D == 0 { d } else { D };
    let (lo, hi) = b.split_at(d);
    let (mut mn, mut mx) = (c[d], c[d]);
    for j in 0..d {
        let s = c[j];
        let (l, h) = (f64::from(lo[j]), f64::from(hi[j]));
        // `box_extreme` takes the high end for the maximum exactly when `s ≥ 0`
        // (not for NaN), and the other end for the minimum.
        if s >= 0.0 {
            mn += s * l;
            mx += s * h;
        } else {
            mn += s * h;
            mx += s * l;
        }
    }
    (mn, mx)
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

    /// The normalisation before it took the extremes along (verbatim), followed by
    /// a function that computes them itself.
    fn normalize_reference(f: &mut FlatPieces, base: f64, range: f64) {
        let mut it = f.iter().map(|p| (p.min_val(), p.max_val()));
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
        let d = f.dim;
        for c in f.coefs.chunks_exact_mut(d + 1) {
            c[d] += base - lo;
            for v in c.iter_mut() {
                *v *= k;
            }
        }
    }

    /// Every value of `f` that a function's users see, as bits.
    fn bits(f: &crate::ivp::IvpFunction) -> Vec<u64> {
        let mut out = vec![
            f.min_wt().to_bits(),
            f.max_wt().to_bits(),
            f.top_piece() as u64,
        ];
        for (i, p) in f.pieces().enumerate() {
            out.extend(p.lo.iter().chain(p.hi).map(|&b| u64::from(b)));
            out.extend(p.slopes.iter().map(|s| s.to_bits()));
            out.push(p.intercept.to_bits());
            out.push(f.piece_max(i).to_bits());
        }
        out
    }

    fn domain(points: &[u32]) -> crate::ivp::Domain {
        let spec: Vec<String> = points
            .iter()
            .enumerate()
            .map(|(d, &p)| format!("x{d}:0:{}:{p}", p - 1))
            .collect();
        spec.join(" ").parse().unwrap()
    }

    proptest::proptest! {
        #[test]
        fn normalize_with_extremes_matches_the_two_passes(
            // Up to 6 dimensions: the written-out counts 1 to 4 and the general one.
            points in proptest::collection::vec(1u32..30, 1..7),
            raw in proptest::collection::vec(
                (proptest::collection::vec((0u32..1000, 0u32..1000), 6),
                 proptest::collection::vec(-1e3f64..1e3, 7)),
                1..40,
            ),
            base in -50.0f64..50.0,
            range in proptest::prop_oneof![0.0f64..200.0, proptest::strategy::Just(100.0)],
            flat in proptest::bool::ANY,
        ) {
            let dim = points.len();
            let mut f = FlatPieces::with_capacity(dim, raw.len());
            for (b, c) in &raw {
                let (lo, hi): (Vec<u32>, Vec<u32>) = points
                    .iter()
                    .zip(b)
                    .map(|(&p, &(x, y))| ((x % p).min(y % p), (x % p).max(y % p)))
                    .unzip();
                // `flat`: a constant function, which normalisation leaves alone.
                let c: Vec<f64> = c.iter().map(|&v| if flat { 7.5 } else { v }).collect();
                let slopes = if flat { vec![0.0; dim] } else { c[..dim].to_vec() };
                f.push(&lo, &hi, &slopes, c[6]);
            }
            let mut old = f.clone();
            normalize_reference(&mut old, base, range);
            let old = crate::ivp::IvpFunction::from_flat(domain(&points), old.bounds, old.coefs).unwrap();
            f.normalize(base, range);
            let new = f.into_function(domain(&points)).unwrap();
            proptest::prop_assert_eq!(bits(&new), bits(&old));
        }
    }

    #[test]
    fn normalises_pieces_without_dimensions() {
        let mut a = FlatPieces::with_capacity(0, 3);
        for v in [3.0, -1.0, 0.5] {
            a.push(&[], &[], &[], v);
        }
        let mut b = a.clone();
        normalize_reference(&mut b, 2.0, 100.0);
        a.normalize(2.0, 100.0);
        let bits = |f: &FlatPieces| f.coefs.iter().map(|c| c.to_bits()).collect::<Vec<_>>();
        assert_eq!(bits(&a), bits(&b));
        let e = a.extremes.as_ref().unwrap();
        assert_eq!((e.top(), e.max()), (0, a.coefs[0]));
    }

    #[test]
    fn a_change_after_normalising_drops_the_extremes() {
        let mut a = FlatPieces::with_capacity(1, 2);
        a.push(&[0], &[4], &[2.0], 0.0);
        a.push(&[5], &[9], &[-2.0], 18.0);
        a.normalize(0.0, 100.0);
        assert!(a.extremes.is_some());
        let (_, _, coefs) = a.split_mut(1);
        coefs[1] = 500.0;
        assert!(a.extremes.is_none());
        let f = a.into_function(domain(&[10])).unwrap();
        assert_eq!(f.max_wt(), 500.0 - 25.0 * 5.0);
        assert_eq!(f.top_piece(), 1);
    }
}
