//! OF_Reflector: approximates an arbitrary objective function by linear pieces
//! (spec §3.6, §14 item 23; `shared/bench/PROBLEMS.md` §5 "refl").
//!
//! An [`Aof`] (the reference's "abstract objective function") gives a utility at any
//! grid point. The [`Reflector`] tiles the domain with equal boxes, cuts out plateau and
//! basin regions, re-tiles `refine_region`s finer, fits each box with the corner +
//! centre [`Regressor`] and, if asked, repeatedly halves the worst-fitting boxes (smart
//! refinement). Behaviours such as AvoidCollision describe their objective this way.
//!
//! Compatibility notes:
//! * Uniform boxes are generated with dimension 0 fastest and stored in **reverse**
//!   order, as the reference's `BoxSet` does, so the pieces match its dumps one for one.
//! * The reference's bounded priority queue replaces a `rand()`-chosen leaf when full
//!   (and duplicates its first entry). Ours is a clean bounded max-heap whose full-queue
//!   replacement leaf is drawn from a [`SplitMix64`] seeded with [`DEFAULT_SEED`] or
//!   [`Reflector::set_seed`], so a build is deterministic for a seed.
//! * Box subtraction (directed refinement, plateau/basin regions) yields a true
//!   partition of the remainder.
//! * Auto-peak refinement splits the piece with the highest maximum about 3:1 (the
//!   reference's `quarterBox`) as its comment table intends: the reference code keeps
//!   the whole box and makes an empty one for edges of 3 or 4 points; ours always makes
//!   two non-empty halves. It is off by default.
//! * `refine_point`, `uniform_grid` and `pcheck_thresh` are parsed and kept but have no
//!   effect (our IvP functions build their own grids).
//!
//! Speed: two-dimensional (course × speed) domains, nearly every function the helm builds
//! per iteration, are fitted by a written-out copy of the general fit
//! (`Regressor::fit2`) that performs the same operations in the same order, so the pieces
//! are the same bit for bit (a proptest compares the two). An objective that can evaluate
//! many points faster than one at a time says so ([`Aof::batched`]); the uniform stage then
//! gathers the five sample points of 64 boxes and evaluates them in one call
//! ([`Aof::eval_grid2`]) before fitting each box from its samples.

use super::flat::FlatPieces;
use super::rng::SplitMix64;
use super::BuildError;
use crate::ivp::{Domain, IvpFunction, Piece, PieceRef, Snap};

/// The seed of the smart-refinement queue's replacement choices unless set.
pub const DEFAULT_SEED: u64 = 0x5EED_1DEA_2005_0829;

/// An objective function the Reflector can sample.
pub trait Aof {
    /// The domain the function is defined over.
    fn domain(&self) -> &Domain;
    /// The utility at a point given in native values (one per dimension, in order).
    fn eval_point(&self, vals: &[f64]) -> f64;
    /// The utility at a point given by indices; consulted only when
    /// [`eval_point`](Self::eval_point) returns exactly 0 (as the reference does).
    fn eval_box(&self, _index: &[u32]) -> f64 {
        0.0
    }
    /// The function's known minimum and maximum, if any (for basins and plateaus).
    fn min_max_known(&self) -> Option<(f64, f64)> {
        None
    }
    /// The utilities at the four corners of a two-dimensional box with sides `x0` and
    /// `x1` (low, high), in the order `(x0[0], x1[0])`, `(x0[1], x1[0])`, `(x0[0],
    /// x1[1])`, `(x0[1], x1[1])`: each the value [`eval_point`](Self::eval_point) gives,
    /// bit for bit. The Reflector fits every piece of a two-dimensional layout from its
    /// corners through it; an objective can override it to share the work of the two
    /// corners on one first value and evaluate several corners at once.
    fn eval_corners(&self, x0: [f64; 2], x1: [f64; 2]) -> [f64; 4] {
        [
            self.eval_point(&[x0[0], x1[0]]),
            self.eval_point(&[x0[1], x1[0]]),
            self.eval_point(&[x0[0], x1[1]]),
            self.eval_point(&[x0[1], x1[1]]),
        ]
    }
    /// Whether [`eval_grid2`](Self::eval_grid2) beats one
    /// [`eval_point`](Self::eval_point) per point; the Reflector then samples the boxes
    /// of a two-dimensional uniform layout in batches.
    fn batched(&self) -> bool {
        false
    }
    /// The utilities at the grid points `(i0[k], i1[k])` of a two-dimensional domain
    /// into `out[k]` (the three have one length): each the value
    /// [`eval_point`](Self::eval_point) gives at the point's values `low + delta ×
    /// index` per dimension, bit for bit. A long run of independent points lets an
    /// objective keep several divisions and square roots in flight at once.
    fn eval_grid2(&self, i0: &[u32], i1: &[u32], out: &mut [f64]) {
        let dims = self.domain().dims();
        let (l0, d0) = (dims[0].low(), dims[0].delta());
        let (l1, d1) = (dims[1].low(), dims[1].delta());
        for ((o, &a), &b) in out.iter_mut().zip(i0).zip(i1) {
            *o = self.eval_point(&[l0 + d0 * f64::from(a), l1 + d1 * f64::from(b)]);
        }
    }
}

/// The first corner, in [`Aof::eval_corners`]' order, where its value differs in any
/// bit from the [`Aof::eval_point`] of that corner, with the two values; `None` when all
/// four agree. The proptests of the objectives that override `eval_corners` share it.
#[cfg(test)]
pub(crate) fn corner_mismatch<A: Aof + ?Sized>(
    aof: &A,
    x0: [f64; 2],
    x1: [f64; 2],
) -> Option<(usize, f64, f64)> {
    let got = aof.eval_corners(x0, x1);
    (0..4).find_map(|k| {
        let want = aof.eval_point(&[x0[k & 1], x1[k >> 1]]);
        (got[k].to_bits() != want.to_bits()).then_some((k, got[k], want))
    })
}

/// An index-space box: `lo[d]..=hi[d]` per dimension.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct IndexBox {
    /// Lowest index per dimension.
    pub lo: Vec<u32>,
    /// Highest index per dimension.
    pub hi: Vec<u32>,
}

impl IndexBox {
    fn intersects(&self, lo: &[u32], hi: &[u32]) -> bool {
        (0..lo.len()).all(|d| self.lo[d] <= hi[d] && lo[d] <= self.hi[d])
    }

    fn contains_box(&self, lo: &[u32], hi: &[u32]) -> bool {
        (0..lo.len()).all(|d| self.lo[d] <= lo[d] && hi[d] <= self.hi[d])
    }
}

/// The Reflector's settings, as set by a create string or directly.
#[derive(Debug, Clone, PartialEq)]
pub struct ReflectorParams {
    /// Requested number of uniform pieces (≥ 1; used when no uniform piece is given).
    pub uniform_amount: u32,
    /// Uniform piece edge lengths in points per dimension (overrides the amount).
    pub uniform_piece: Option<Vec<u32>>,
    /// Requested grid cell size (kept for compatibility, no effect).
    pub uniform_grid: Option<Vec<u32>>,
    /// Regions to re-tile finer, each paired with `refine_pieces[i]`.
    pub refine_regions: Vec<IndexBox>,
    /// Piece edge lengths for each refine region.
    pub refine_pieces: Vec<Vec<u32>>,
    /// Points of interest (kept for compatibility, no effect).
    pub refine_points: Vec<Vec<u32>>,
    /// Regions that become one constant piece at the known maximum.
    pub plateau_regions: Vec<IndexBox>,
    /// Regions that become one constant piece at the known minimum.
    pub basin_regions: Vec<IndexBox>,
    /// Pieces to add by smart refinement.
    pub smart_amount: u32,
    /// Pieces to add by smart refinement, as a percentage of the pieces so far.
    pub smart_percent: u32,
    /// Stop smart refinement when the worst fit error is at most this.
    pub smart_thresh: f64,
    /// Priority-queue levels: the queue holds `2^(levels-1) - 1` pieces (0 disables).
    pub queue_levels: u32,
    /// Auto-peak refinement: after smart refinement, repeatedly split the piece with
    /// the highest maximum until it is a single point (or the budget is spent).
    pub auto_peak: bool,
    /// Auto-peak piece budget (`None`, or `-1` in a create string: unlimited).
    pub auto_peak_max_pcs: Option<u32>,
    /// Clamp each piece's intercept so it stays within its sampled range.
    pub strict_range: bool,
    /// Partition-check threshold (accepted, no effect).
    pub pcheck_thresh: f64,
}

impl Default for ReflectorParams {
    fn default() -> Self {
        ReflectorParams {
            uniform_amount: 1,
            uniform_piece: None,
            uniform_grid: None,
            refine_regions: Vec::new(),
            refine_pieces: Vec::new(),
            refine_points: Vec::new(),
            plateau_regions: Vec::new(),
            basin_regions: Vec::new(),
            smart_amount: 0,
            smart_percent: 0,
            smart_thresh: 0.0,
            queue_levels: 8,
            auto_peak: false,
            auto_peak_max_pcs: None,
            strict_range: true,
            pcheck_thresh: 0.0,
        }
    }
}

impl ReflectorParams {
    /// Checks that every box and piece size fits `domain` (they may have been set
    /// directly rather than parsed).
    pub fn validate(&self, domain: &Domain) -> Result<(), BuildError> {
        let dim = domain.len();
        let bad = |what: &str, why: &str| BuildError::ReflectorParam {
            param: what.to_string(),
            value: String::new(),
            why: why.to_string(),
        };
        let sizes = self
            .uniform_piece
            .iter()
            .map(|e| ("uniform_piece", e))
            .chain(self.refine_pieces.iter().map(|e| ("refine_piece", e)));
        for (what, e) in sizes {
            if e.len() != dim || e.contains(&0) {
                return Err(bad(what, "needs one positive edge length per dimension"));
            }
        }
        let regions = self
            .refine_regions
            .iter()
            .map(|r| ("refine_region", r))
            .chain(self.plateau_regions.iter().map(|r| ("plateau_region", r)))
            .chain(self.basin_regions.iter().map(|r| ("basin_region", r)));
        for (what, r) in regions {
            let ok = r.lo.len() == dim
                && r.hi.len() == dim
                && (0..dim).all(|d| r.lo[d] <= r.hi[d] && r.hi[d] <= domain.dim(d).max_index());
            if !ok {
                return Err(bad(what, "the box does not lie within the domain"));
            }
        }
        if self.uniform_amount == 0 {
            return Err(bad("uniform_amount", "the value must be >= 1"));
        }
        Ok(())
    }
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Kind {
    Fitted,
    Plateau,
    Basin,
}

/// `sum / 2.0 / run` for a box side of `run ≥ 1` index steps, the slope of the fit.
///
/// Division by a power of two is exact scaling, the same as multiplying by its
/// reciprocal (also a power of two, so exact): both are the correctly rounded value of
/// the same real number, subnormal results included. The uniform layouts' sides are
/// nearly always 2 or 4 steps, so this saves a divide per slope there and divides
/// otherwise; `tests::div_run_is_the_division` checks it.
#[inline]
fn div_run(sum: f64, run: u32) -> f64 {
    let half = sum * 0.5;
    if run.is_power_of_two() {
        half * (1.0 / f64::from(run))
    } else {
        half / f64::from(run)
    }
}

/// Boxes sampled per batch in the batched uniform stage: enough independent points
/// to keep the objective's arithmetic busy, few enough to stay in the L1 cache.
const BATCH_BOXES: usize = 64;

/// The samples of a run of two-dimensional boxes, five per box in [`Regressor::fit2`]'s
/// order (the four corners, then the centre), as grid indices. A box of zero width on a
/// side, or too narrow to have a centre, still gets five points: its coinciding corners
/// are the same point and so get the same value as `fit2`'s reuse gives, and an unused
/// centre is evaluated and ignored, so every box has one layout.
#[derive(Default)]
struct Batch2 {
    i0: Vec<u32>,
    i1: Vec<u32>,
    vals: Vec<f64>,
}

impl Batch2 {
    /// The five sample points of box `b` (`lo0, lo1, hi0, hi1`).
    #[inline]
    fn points(b: &[u32]) -> [(u32, u32); 5] {
        let (lo0, lo1, hi0, hi1) = (b[0], b[1], b[2], b[3]);
        let (m0, m1) = (lo0 + (hi0 - lo0) / 2, lo1 + (hi1 - lo1) / 2);
        [(lo0, lo1), (hi0, lo1), (lo0, hi1), (hi0, hi1), (m0, m1)]
    }

    /// Samples the boxes of `bounds` (four numbers per box) through the objective's
    /// [`Aof::eval_grid2`], with `eval2`'s fallback to [`Aof::eval_box`] for a value of
    /// exactly 0.
    fn sample<A: Aof + ?Sized>(&mut self, aof: &A, bounds: &[u32]) {
        // Sized once per run length; every entry is written below before it is read.
        let n = 5 * (bounds.len() / 4);
        if self.vals.len() != n {
            self.i0.resize(n, 0);
            self.i1.resize(n, 0);
            self.vals.resize(n, 0.0);
        }
        let slots = self.i0.chunks_exact_mut(5).zip(self.i1.chunks_exact_mut(5));
        for (b, (i0, i1)) in bounds.chunks_exact(4).zip(slots) {
            for (k, (a, c)) in Self::points(b).into_iter().enumerate() {
                i0[k] = a;
                i1[k] = c;
            }
        }
        aof.eval_grid2(&self.i0, &self.i1, &mut self.vals);
        for (b, v) in bounds.chunks_exact(4).zip(self.vals.chunks_exact_mut(5)) {
            for (x, (a, c)) in v.iter_mut().zip(Self::points(b)) {
                if *x == 0.0 {
                    *x = aof.eval_box(&[a, c]);
                }
            }
        }
    }
}

/// The reference's degree-1 `Regressor`: fits a linear function to a box from its
/// corners and centre (spec §3.6).
pub(crate) struct Regressor<'a, A: Aof + ?Sized> {
    aof: &'a A,
    strict_range: bool,
    corner_val: Vec<f64>,
    corner_pt: Vec<u32>,
    native: Vec<f64>,
    pt: Vec<u32>,
    /// Per dimension: (low, delta).
    grid: Vec<(f64, f64)>,
}

impl<'a, A: Aof + ?Sized> Regressor<'a, A> {
    /// A regressor over `aof`.
    pub(crate) fn new(aof: &'a A, strict_range: bool) -> Self {
        let dim = aof.domain().len();
        let corners = 1usize << dim.min(20);
        Regressor {
            aof,
            strict_range,
            corner_val: vec![0.0; corners],
            corner_pt: vec![0; corners * dim],
            native: vec![0.0; dim],
            pt: vec![0; dim],
            grid: aof
                .domain()
                .dims()
                .iter()
                .map(|d| (d.low(), d.delta()))
                .collect(),
        }
    }

    fn eval_at(&mut self) -> f64 {
        for ((v, &(low, delta)), &i) in self.native.iter_mut().zip(&self.grid).zip(&self.pt) {
            // The same arithmetic as `Dim::value`, with the spacing precomputed.
            *v = low + delta * f64::from(i);
        }
        let v = self.aof.eval_point(&self.native);
        if v == 0.0 {
            self.aof.eval_box(&self.pt)
        } else {
            v
        }
    }

    /// Fits box `lo..=hi`: writes the slopes, returns `(intercept, fit error)` where
    /// the error is `sqrt(Σ residual²)` over the samples divided by their count.
    pub(crate) fn fit(&mut self, lo: &[u32], hi: &[u32], slopes: &mut [f64]) -> (f64, f64) {
        self.fit_with(lo, hi, slopes, true)
    }

    /// [`fit`](Self::fit), computing the fit error only when `want_error` (it is 0
    /// otherwise): the uniform and directed stages never look at it.
    pub(crate) fn fit_with(
        &mut self,
        lo: &[u32],
        hi: &[u32],
        slopes: &mut [f64],
        want_error: bool,
    ) -> (f64, f64) {
        if lo.len() == 2 {
            return self.fit2(lo, hi, slopes, want_error);
        }
        self.fit_general(lo, hi, slopes, want_error)
    }

    /// The point `(x0, x1)` in native values, evaluated as [`eval_at`](Self::eval_at)
    /// does (two-dimensional domains only).
    #[inline]
    fn eval2(&self, x0: u32, x1: u32) -> f64 {
        let (l0, d0) = self.grid[0];
        let (l1, d1) = self.grid[1];
        let v = self
            .aof
            .eval_point(&[l0 + d0 * f64::from(x0), l1 + d1 * f64::from(x1)]);
        if v == 0.0 {
            self.aof.eval_box(&[x0, x1])
        } else {
            v
        }
    }

    /// The four corners of a box with distinct sides, as four [`eval2`](Self::eval2)
    /// calls would give them, through [`Aof::eval_corners`].
    #[inline]
    fn corners2(&self, lo0: u32, lo1: u32, hi0: u32, hi1: u32) -> (f64, f64, f64, f64) {
        let (l0, d0) = self.grid[0];
        let (l1, d1) = self.grid[1];
        let v = self.aof.eval_corners(
            [l0 + d0 * f64::from(lo0), l0 + d0 * f64::from(hi0)],
            [l1 + d1 * f64::from(lo1), l1 + d1 * f64::from(hi1)],
        );
        let or_box = |v: f64, x0: u32, x1: u32| {
            if v == 0.0 {
                self.aof.eval_box(&[x0, x1])
            } else {
                v
            }
        };
        (
            or_box(v[0], lo0, lo1),
            or_box(v[1], hi0, lo1),
            or_box(v[2], lo0, hi1),
            or_box(v[3], hi0, hi1),
        )
    }

    /// [`fit_general`](Self::fit_general) written out for two dimensions, the case of
    /// every course × speed behaviour and most of the helm's time.
    ///
    /// Why it is the same fit bit for bit: it evaluates the same points in the same
    /// order (corner `i` has bit 0 for course high, bit 1 for speed high; corners that
    /// coincide on a zero-width side reuse the value), and performs the same floating-point
    /// operations in the same order — every `Iterator::sum` of the general path becomes
    /// the same left-to-right chain of additions (its starting `-0.0` is the identity of
    /// `+`, so it drops out), the loops over corners become the four statements in corner
    /// order. What it saves is the per-corner index bookkeeping, the copies of corner
    /// points and the bit-mask loops. `tests::fit2_matches_the_general_fit` checks it
    /// against the general path on random functions and boxes.
    fn fit2(&mut self, lo: &[u32], hi: &[u32], slopes: &mut [f64], want_error: bool) -> (f64, f64) {
        let (lo0, lo1, hi0, hi1) = (lo[0], lo[1], hi[0], hi[1]);
        let (flat0, flat1) = (lo0 == hi0, lo1 == hi1);
        let corners = if !flat0 && !flat1 {
            let (c0, c1, c2, c3) = self.corners2(lo0, lo1, hi0, hi1);
            [c0, c1, c2, c3]
        } else {
            let c0 = self.eval2(lo0, lo1);
            let c1 = if flat0 { c0 } else { self.eval2(hi0, lo1) };
            let c2 = if flat1 { c0 } else { self.eval2(lo0, hi1) };
            let c3 = match (flat0, flat1) {
                (false, false) => self.eval2(hi0, hi1),
                (true, false) => c2,
                (_, true) => c1,
            };
            [c0, c1, c2, c3]
        };
        let (diff0, diff1) = (hi0 - lo0, hi1 - lo1);
        let center = diff0 > 1 || diff1 > 1;
        let center_val = if center {
            self.eval2(lo0 + diff0 / 2, lo1 + diff1 / 2)
        } else {
            0.0
        };
        self.fit2_from(lo, hi, corners, center_val, slopes, want_error)
    }

    /// The arithmetic of [`fit2`](Self::fit2) once its samples are known: the four
    /// corners in its corner order and the centre value (read only when the box is
    /// wider than 2 points on some side). The batched uniform stage samples many boxes
    /// at once and fits each through this.
    #[inline]
    fn fit2_from(
        &self,
        lo: &[u32],
        hi: &[u32],
        corners: [f64; 4],
        center_val: f64,
        slopes: &mut [f64],
        want_error: bool,
    ) -> (f64, f64) {
        let (lo0, lo1, hi0, hi1) = (lo[0], lo[1], hi[0], hi[1]);
        let [c0, c1, c2, c3] = corners;
        let (diff0, diff1) = (hi0 - lo0, hi1 - lo1);
        let center = diff0 > 1 || diff1 > 1;
        let (m0, m1) = (lo0 + diff0 / 2, lo1 + diff1 / 2);

        let run0 = f64::from(diff0);
        let run1 = f64::from(diff1);
        let s0 = if run0 == 0.0 {
            0.0
        } else {
            div_run((c1 - c0) + (c3 - c2), diff0)
        };
        let s1 = if run1 == 0.0 {
            0.0
        } else {
            div_run((c2 - c0) + (c3 - c1), diff1)
        };
        slopes[0] = s0;
        slopes[1] = s1;
        let plane = |x0: u32, x1: u32| s0 * f64::from(x0) + s1 * f64::from(x1);
        let pv = [
            plane(lo0, lo1),
            plane(hi0, lo1),
            plane(lo0, hi1),
            plane(hi0, hi1),
        ];
        let cv = [c0, c1, c2, c3];
        let mut total = 0.0;
        let center_plane = if center { plane(m0, m1) } else { 0.0 };
        for k in 0..4 {
            total += cv[k] - pv[k];
        }
        if center {
            total += center_val - center_plane;
        }
        // `total / 4` is `total * 0.25` exactly (a power of two); 5 needs the divide.
        let mut intercept = if center { total / 5.0 } else { total * 0.25 };
        let count = 4 + usize::from(center);
        if self.strict_range {
            // The sampled range and the intercepts that keep the plane inside it at
            // every sample (only this clamp reads them).
            let mut low = c0;
            let mut high = c0;
            for v in [c1, c2, c3] {
                low = low.min(v);
                high = high.max(v);
            }
            if center {
                high = high.max(center_val);
                low = low.min(center_val);
            }
            let mut max_i = f64::INFINITY;
            let mut min_i = f64::NEG_INFINITY;
            for p in pv {
                max_i = max_i.min(high - p);
                min_i = min_i.max(low - p);
            }
            if center {
                max_i = max_i.min(high - center_plane);
                min_i = min_i.max(low - center_plane);
            }
            if intercept > max_i {
                intercept = max_i;
            }
            if intercept < min_i {
                intercept = min_i;
            }
        }
        if !want_error {
            return (intercept, 0.0);
        }
        let mut err = 0.0;
        for k in 0..4 {
            let r = intercept + pv[k] - cv[k];
            err += r * r;
        }
        if center {
            let r = intercept + center_plane - center_val;
            err += r * r;
        }
        (intercept, err.sqrt() / count as f64)
    }

    /// The fit for any number of dimensions (see [`fit_with`](Self::fit_with)).
    pub(crate) fn fit_general(
        &mut self,
        lo: &[u32],
        hi: &[u32],
        slopes: &mut [f64],
        want_error: bool,
    ) -> (f64, f64) {
        let dim = lo.len();
        let corners = 1usize << dim;
        // Dimensions of zero width: corners differing only there share a value.
        let mut emask = 0usize;
        for d in 0..dim {
            if lo[d] == hi[d] {
                emask |= 1 << d;
            }
        }
        for i in 0..corners {
            let pt = &mut self.corner_pt[i * dim..(i + 1) * dim];
            for d in 0..dim {
                pt[d] = if i & (1 << d) != 0 { hi[d] } else { lo[d] };
            }
            self.corner_val[i] = if i & emask != 0 {
                self.corner_val[i & !emask]
            } else {
                self.pt
                    .copy_from_slice(&self.corner_pt[i * dim..(i + 1) * dim]);
                self.eval_at()
            };
        }
        let mut center = false;
        for d in 0..dim {
            let diff = hi[d] - lo[d];
            center |= diff > 1;
            self.pt[d] = lo[d] + diff / 2;
        }
        let center_val = if center { self.eval_at() } else { 0.0 };

        let cv = &self.corner_val[..corners];
        let (mut low, mut high) = (cv[0], cv[0]);
        for &v in &cv[1..] {
            low = low.min(v);
            high = high.max(v);
        }
        if center {
            high = high.max(center_val);
            low = low.min(center_val);
        }
        // Slope along d: the mean rise over the corner pairs that differ only in d.
        let pairs = (corners / 2) as f64;
        for d in 0..dim {
            let run = f64::from(hi[d] - lo[d]);
            slopes[d] = if run == 0.0 {
                0.0
            } else {
                let mask = 1usize << d;
                let rise: f64 = (0..corners)
                    .filter(|i| i & mask != 0)
                    .map(|i| cv[i] - cv[i ^ mask])
                    .sum();
                rise / pairs / run
            };
        }
        let plane = |p: &[u32]| -> f64 {
            p.iter()
                .zip(slopes.iter())
                .map(|(&x, &s)| s * f64::from(x))
                .sum::<f64>()
        };
        let mut total = 0.0;
        let mut max_i = f64::INFINITY;
        let mut min_i = f64::NEG_INFINITY;
        let center_plane = if center { plane(&self.pt) } else { 0.0 };
        for (i, &v) in cv.iter().enumerate() {
            let pv = plane(&self.corner_pt[i * dim..(i + 1) * dim]);
            total += v - pv;
            max_i = max_i.min(high - pv);
            min_i = min_i.max(low - pv);
        }
        if center {
            total += center_val - center_plane;
            max_i = max_i.min(high - center_plane);
            min_i = min_i.max(low - center_plane);
        }
        let count = corners + usize::from(center);
        let mut intercept = total / count as f64;
        if self.strict_range {
            if intercept > max_i {
                intercept = max_i;
            }
            if intercept < min_i {
                intercept = min_i;
            }
        }
        if !want_error {
            return (intercept, 0.0);
        }
        let mut err = 0.0;
        for (i, &v) in cv.iter().enumerate() {
            let r = intercept + plane(&self.corner_pt[i * dim..(i + 1) * dim]) - v;
            err += r * r;
        }
        if center {
            let r = intercept + center_plane - center_val;
            err += r * r;
        }
        (intercept, err.sqrt() / count as f64)
    }
}

/// A bounded max-priority queue of piece indices keyed by fit error. When full, a new
/// entry replaces a leaf chosen by the seeded generator if it is at least as bad.
struct PQueue {
    cap: usize,
    keys: Vec<usize>,
    vals: Vec<f64>,
    rng: SplitMix64,
}

impl PQueue {
    fn new(levels: u32, seed: u64) -> Option<Self> {
        if levels == 0 {
            return None;
        }
        let cap = (1usize << (levels.min(21) - 1)).saturating_sub(1).max(1);
        Some(PQueue {
            cap,
            keys: Vec::with_capacity(cap),
            vals: Vec::with_capacity(cap),
            rng: SplitMix64::new(seed),
        })
    }

    fn insert(&mut self, key: usize, val: f64) {
        let mut ix = if self.keys.len() < self.cap {
            self.keys.push(key);
            self.vals.push(val);
            self.keys.len() - 1
        } else {
            let n = self.keys.len();
            let first_leaf = n / 2;
            let leaf = first_leaf + self.rng.below(n - first_leaf);
            if val < self.vals[leaf] {
                return;
            }
            self.keys[leaf] = key;
            self.vals[leaf] = val;
            leaf
        };
        while ix > 0 {
            let parent = (ix - 1) / 2;
            if self.vals[parent] >= self.vals[ix] {
                break;
            }
            self.keys.swap(ix, parent);
            self.vals.swap(ix, parent);
            ix = parent;
        }
    }

    fn pop(&mut self) -> Option<(usize, f64)> {
        if self.keys.is_empty() {
            return None;
        }
        let top = (self.keys[0], self.vals[0]);
        let last = self.keys.len() - 1;
        self.keys.swap(0, last);
        self.vals.swap(0, last);
        self.keys.pop();
        self.vals.pop();
        let n = self.keys.len();
        let mut ix = 0;
        loop {
            let (l, r) = (2 * ix + 1, 2 * ix + 2);
            let mut big = ix;
            if l < n && self.vals[l] > self.vals[big] {
                big = l;
            }
            if r < n && self.vals[r] > self.vals[big] {
                big = r;
            }
            if big == ix {
                break;
            }
            self.keys.swap(ix, big);
            self.vals.swap(ix, big);
            ix = big;
        }
        Some(top)
    }

    fn drain(&mut self) -> Vec<(usize, f64)> {
        let mut out = Vec::with_capacity(self.keys.len());
        while let Some(e) = self.pop() {
            out.push(e);
        }
        out
    }
}

/// The uniform piece size for at most `amount` pieces (the reference's `genUnifBox`):
/// edge lengths in points per dimension. Repeatedly adds a split to the not-yet-maxed
/// dimension with the largest current edge (first on ties) while the piece count stays
/// within `amount`.
pub fn gen_unif_box(domain: &Domain, amount: u32) -> Vec<u32> {
    let dim = domain.len();
    let pts: Vec<f64> = domain
        .dims()
        .iter()
        .map(|d| f64::from(d.points()))
        .collect();
    let max_split: Vec<f64> = pts.iter().map(|&p| ((p + 1.0) / 2.0).ceil()).collect();
    let mut split = vec![1.0f64; dim];
    let mut maxed = vec![false; dim];
    let mut size = pts.clone();
    let amount = f64::from(amount.max(1));
    while maxed.iter().any(|m| !m) {
        let mut bd = usize::MAX;
        let mut best = 0.0;
        for d in 0..dim {
            if !maxed[d] && size[d] > best {
                best = size[d];
                bd = d;
            }
        }
        if bd == usize::MAX {
            break;
        }
        let mut amt = 1.0;
        for d in 0..dim {
            let s = if d == bd { split[d] + 1.0 } else { split[d] };
            let edge = (pts[d] / s).ceil();
            amt *= (pts[d] / edge).ceil();
        }
        if amt > amount {
            maxed[bd] = true;
        } else {
            split[bd] += 1.0;
            size[bd] = pts[bd] / split[bd];
        }
        if split[bd] >= max_split[bd] {
            maxed[bd] = true;
        }
    }
    (0..dim)
        .map(|d| (pts[d] / split[d]).ceil() as u32)
        .collect()
}

/// Tiles `outer` with boxes of `edge` points per dimension (truncated at the high
/// edge), dimension 0 fastest, and appends them to `out` in **reverse** order (the
/// reference's `BoxSet` order), with zero functions.
fn tile_reversed(outer: &IndexBox, edge: &[u32], out: &mut FlatPieces) {
    let dim = outer.lo.len();
    let mut tiles = Vec::with_capacity(dim);
    let mut count = 1usize;
    for d in 0..dim {
        let e = edge.get(d).copied().unwrap_or(1).max(1);
        let n = (outer.hi[d] - outer.lo[d]) / e + 1;
        tiles.push((e, n));
        count = count.saturating_mul(n as usize);
    }
    if count == 0 {
        return;
    }
    out.reserve(count);
    if let [(e0, n0), (e1, n1)] = tiles[..] {
        // Two dimensions (course × speed, nearly every tiling): the same boxes in the
        // same order — tile numbers from the last down, dimension 0 fastest — as two
        // nested loops, without the general counter's per-tile bookkeeping.
        for k1 in (0..n1).rev() {
            let lo1 = outer.lo[1] + k1 * e1;
            let hi1 = lo1.saturating_add(e1 - 1).min(outer.hi[1]);
            for k0 in (0..n0).rev() {
                let lo0 = outer.lo[0] + k0 * e0;
                let hi0 = lo0.saturating_add(e0 - 1).min(outer.hi[0]);
                out.push_box(&[lo0, lo1], &[hi0, hi1]);
            }
        }
        return;
    }
    let mut lo = vec![0u32; dim];
    let mut hi = vec![0u32; dim];
    // Tile number t (dimension 0 fastest) in reverse: from count-1 down to 0. Its tile
    // coordinates `k` (t = k[0] + n[0]·(k[1] + n[1]·…)) are kept as a counter that
    // steps down one tile at a time, dimension 0 fastest — the same coordinates as
    // dividing t out, without two integer divisions per dimension and tile.
    let mut k: Vec<u32> = tiles.iter().map(|&(_, n)| n - 1).collect();
    for _ in 0..count {
        for d in 0..dim {
            let e = tiles[d].0;
            lo[d] = outer.lo[d] + k[d] * e;
            hi[d] = lo[d].saturating_add(e - 1).min(outer.hi[d]);
        }
        out.push_box(&lo, &hi);
        for d in 0..dim {
            if k[d] > 0 {
                k[d] -= 1;
                break;
            }
            k[d] = tiles[d].1 - 1;
        }
    }
}

/// `lo..=hi` minus `sub` as disjoint boxes, appended to `out` in reverse order of
/// generation (as the reference's `BoxSet`); nothing if `sub` covers the box.
fn subtract_into(lo: &[u32], hi: &[u32], sub: &IndexBox, out: &mut FlatPieces) {
    if sub.contains_box(lo, hi) {
        return;
    }
    if !sub.intersects(lo, hi) {
        out.push_box(lo, hi);
        return;
    }
    let mut parts: Vec<(Vec<u32>, Vec<u32>)> = Vec::new();
    let mut wlo = lo.to_vec();
    let mut whi = hi.to_vec();
    for d in 0..lo.len() {
        if sub.hi[d] < whi[d] {
            let mut l = wlo.clone();
            l[d] = sub.hi[d] + 1;
            parts.push((l, whi.clone()));
            whi[d] = sub.hi[d];
        }
        if sub.lo[d] > wlo[d] {
            let mut h = whi.clone();
            h[d] = sub.lo[d] - 1;
            parts.push((wlo.clone(), h));
            wlo[d] = sub.lo[d];
        }
    }
    for (l, h) in parts.iter().rev() {
        out.push_box(l, h);
    }
}

/// Builds a piecewise-linear approximation of an [`Aof`].
pub struct Reflector<'a, A: Aof + ?Sized> {
    aof: &'a A,
    params: ReflectorParams,
    seed: u64,
    pieces: FlatPieces,
    kinds: Vec<Kind>,
    warnings: Vec<String>,
}

impl<'a, A: Aof + ?Sized> Reflector<'a, A> {
    /// A reflector over `aof` with default parameters (one uniform piece).
    pub fn new(aof: &'a A) -> Self {
        Reflector {
            aof,
            params: ReflectorParams::default(),
            seed: DEFAULT_SEED,
            pieces: FlatPieces::with_capacity(aof.domain().len(), 0),
            kinds: Vec::new(),
            warnings: Vec::new(),
        }
    }

    /// The current parameters.
    pub fn params(&self) -> &ReflectorParams {
        &self.params
    }

    /// The parameters, for direct editing.
    pub fn params_mut(&mut self) -> &mut ReflectorParams {
        &mut self.params
    }

    /// Seeds the smart-refinement queue's replacement choices.
    pub fn set_seed(&mut self, seed: u64) {
        self.seed = seed;
    }

    /// Notes about requests that were ignored during the last build.
    pub fn warnings(&self) -> &[String] {
        &self.warnings
    }

    /// Applies a create string `param=value # param=value ...` (lower-cased; entries
    /// that do not split into exactly two parts on `=` are ignored, as in the
    /// reference). Stops at the first bad parameter.
    pub fn set_params_str(&mut self, s: &str) -> Result<(), BuildError> {
        let s = s.trim().to_lowercase();
        for entry in s.split('#') {
            let parts: Vec<&str> = entry.trim().split('=').collect();
            if parts.len() == 2 {
                self.set_param(parts[0], parts[1])?;
            }
        }
        Ok(())
    }

    /// Sets one parameter by name (see spec §3.6 for the list).
    pub fn set_param(&mut self, param: &str, value: &str) -> Result<(), BuildError> {
        let param = param.trim().to_lowercase();
        let value = value.trim().to_lowercase();
        let bad = |why: &str| BuildError::ReflectorParam {
            param: param.clone(),
            value: value.clone(),
            why: why.to_string(),
        };
        let int = |min: i64| -> Result<u32, BuildError> {
            let v: i64 = value
                .parse()
                .map_err(|_| bad("the value must be an integer"))?;
            if v < min {
                return Err(bad(&format!("the value must be >= {min}")));
            }
            u32::try_from(v).map_err(|_| bad("the value is too large"))
        };
        let boolean = || -> Result<bool, BuildError> {
            match value.as_str() {
                "true" => Ok(true),
                "false" => Ok(false),
                _ => Err(bad("the value must be true or false")),
            }
        };
        let dom = self.aof.domain();
        let p = &mut self.params;
        match param.as_str() {
            "strict_range" => p.strict_range = boolean()?,
            "uniform_amount" | "uniform_amt" => p.uniform_amount = int(1)?,
            "uniform_piece" | "uniform_box" => {
                p.uniform_piece = Some(parse_point_box(&value, dom)?)
            }
            "uniform_grid" => p.uniform_grid = Some(parse_point_box(&value, dom)?),
            "refine_region" | "focus_region" => {
                if p.refine_regions.len() != p.refine_pieces.len() {
                    return Err(bad("refine_region and refine_piece must come in pairs"));
                }
                p.refine_regions.push(parse_region_box(&value, dom)?);
            }
            "refine_piece" | "focus_box" => {
                if p.refine_regions.len() != p.refine_pieces.len() + 1 {
                    return Err(bad("a refine_piece must follow a refine_region"));
                }
                match parse_point_box(&value, dom) {
                    Ok(b) => p.refine_pieces.push(b),
                    Err(e) => {
                        p.refine_regions.pop();
                        return Err(e);
                    }
                }
            }
            "refine_clear" => {
                p.refine_regions.clear();
                p.refine_pieces.clear();
            }
            "refine_point" => p.refine_points.push(parse_point_box(&value, dom)?),
            "plateau_region" => p.plateau_regions.push(parse_region_box(&value, dom)?),
            "basin_region" => p.basin_regions.push(parse_region_box(&value, dom)?),
            "smart_amount" | "priority_amt" => p.smart_amount = int(0)?,
            "smart_percent" => p.smart_percent = int(0)?,
            "smart_thresh" | "priority_thresh" => {
                let v: f64 = value
                    .parse()
                    .map_err(|_| bad("the value must be a number"))?;
                if !(v >= 0.0 && v.is_finite()) {
                    return Err(bad("the value must be >= 0"));
                }
                p.smart_thresh = v;
            }
            "queue_levels" => p.queue_levels = int(0)?.min(21),
            "auto_peak" => p.auto_peak = boolean()?,
            "auto_peak_max_pcs" => {
                p.auto_peak_max_pcs = if value == "-1" { None } else { Some(int(0)?) };
            }
            "pcheck_thresh" => {
                p.pcheck_thresh = value
                    .parse()
                    .map_err(|_| bad("the value must be a number"))?;
            }
            _ => return Err(bad("unknown parameter")),
        }
        Ok(())
    }

    /// Parses a create string and builds; returns the number of pieces.
    pub fn create(&mut self, s: &str) -> Result<usize, BuildError> {
        self.set_params_str(s)?;
        self.build()
    }

    /// Overrides the uniform amount, smart amount and smart threshold (negative values
    /// keep the current setting) and builds; returns the number of pieces.
    pub fn create_with(
        &mut self,
        uniform_amount: i64,
        smart_amount: i64,
        smart_thresh: f64,
    ) -> Result<usize, BuildError> {
        if uniform_amount == 0 {
            return Err(BuildError::ReflectorParam {
                param: "uniform_amount".into(),
                value: "0".into(),
                why: "the value must be >= 1".into(),
            });
        }
        if uniform_amount > 0 {
            self.params.uniform_amount = u32::try_from(uniform_amount).unwrap_or(u32::MAX);
        }
        if smart_amount >= 0 {
            self.params.smart_amount = u32::try_from(smart_amount).unwrap_or(u32::MAX);
        }
        if smart_thresh >= 0.0 {
            self.params.smart_thresh = smart_thresh;
        }
        self.build()
    }

    /// Builds the pieces with the current parameters; returns their number.
    pub fn build(&mut self) -> Result<usize, BuildError> {
        let dom = self.aof.domain();
        let dim = dom.len();
        if dim == 0 {
            return Err(BuildError::Ivp(crate::ivp::IvpError::EmptyDomain));
        }
        if dim > crate::ivp::MAX_DIMS {
            return Err(BuildError::Ivp(crate::ivp::IvpError::TooManyDimensions(
                dim,
            )));
        }
        self.pieces = FlatPieces::with_capacity(dim, 0);
        self.kinds.clear();
        self.warnings.clear();
        let p = &self.params;
        let universe = IndexBox {
            lo: vec![0; dim],
            hi: dom.dims().iter().map(|d| d.max_index()).collect(),
        };
        p.validate(dom)?;
        let edge = match &p.uniform_piece {
            Some(e) => e.clone(),
            None => gen_unif_box(dom, p.uniform_amount),
        };
        let smart = p.smart_amount > 0 || p.smart_percent > 0;
        let mut queue = if smart {
            PQueue::new(p.queue_levels, self.seed)
        } else {
            None
        };
        let mut reg = Regressor::new(self.aof, p.strict_range);

        // Stage 1: uniform pieces, then plateau and basin cut-outs.
        tile_reversed(&universe, &edge, &mut self.pieces);
        self.kinds.resize(self.pieces.len(), Kind::Fitted);
        let known = self.aof.min_max_known();
        let cuts: Vec<(IndexBox, Kind)> = p
            .plateau_regions
            .iter()
            .map(|r| (r.clone(), Kind::Plateau))
            .chain(p.basin_regions.iter().map(|r| (r.clone(), Kind::Basin)))
            .collect();
        for (region, kind) in &cuts {
            if known.is_none() {
                self.warnings.push(format!(
                    "{kind:?} region ignored: the objective has no known min/max"
                ));
                continue;
            }
            self.cut_region(region, *kind);
        }
        if dim == 2 && known.is_none() && queue.is_none() {
            // The common case (every piece fitted, no error queue): the same fits as
            // `fit_piece` makes, over the flat storage in piece order.
            let (bounds, coefs) = self.pieces.bounds_and_coefs_mut();
            if self.aof.batched() {
                let mut batch = Batch2::default();
                for (bs, cs) in bounds
                    .chunks(4 * BATCH_BOXES)
                    .zip(coefs.chunks_mut(3 * BATCH_BOXES))
                {
                    batch.sample(self.aof, bs);
                    let boxes = bs.chunks_exact(4).zip(cs.chunks_exact_mut(3));
                    for ((b, c), v) in boxes.zip(batch.vals.chunks_exact(5)) {
                        let (slopes, rest) = c.split_at_mut(2);
                        let corners = [v[0], v[1], v[2], v[3]];
                        rest[0] = reg
                            .fit2_from(&b[0..2], &b[2..4], corners, v[4], slopes, false)
                            .0;
                    }
                }
            } else {
                for (b, c) in bounds.chunks_exact(4).zip(coefs.chunks_exact_mut(3)) {
                    let (slopes, rest) = c.split_at_mut(2);
                    rest[0] = reg.fit2(&b[0..2], &b[2..4], slopes, false).0;
                }
            }
        } else {
            for i in 0..self.pieces.len() {
                self.fit_piece(&mut reg, i, known, queue.as_mut());
            }
        }

        // Stage 2: directed refinement.
        let pairs: Vec<(IndexBox, Vec<u32>)> = self
            .params
            .refine_regions
            .iter()
            .cloned()
            .zip(self.params.refine_pieces.iter().cloned())
            .collect();
        for (region, piece) in &pairs {
            self.refine(&mut reg, region, piece, known, queue.as_mut());
        }

        // Stage 3: smart refinement.
        if let Some(q) = queue.as_mut() {
            let (amount, percent, thresh) = (
                self.params.smart_amount,
                self.params.smart_percent,
                self.params.smart_thresh,
            );
            let pct = (self.pieces.len() as u64 * u64::from(percent) / 100) as usize;
            let amt = (amount as usize).max(pct);
            self.smart_refine(&mut reg, q, amt, thresh);
        }

        // Stage 4: auto-peak refinement.
        if self.params.auto_peak {
            let budget = self.params.auto_peak_max_pcs;
            self.auto_peak(&mut reg, budget);
        }
        Ok(self.pieces.len())
    }

    fn fit_piece(
        &mut self,
        reg: &mut Regressor<'_, A>,
        i: usize,
        known: Option<(f64, f64)>,
        queue: Option<&mut PQueue>,
    ) {
        let (lo, hi, coefs) = self.pieces.split_mut(i);
        let (slopes, rest) = coefs.split_at_mut(lo.len());
        let constant = match (self.kinds[i], known) {
            (Kind::Plateau, Some((_, max))) => Some(max),
            (Kind::Basin, Some((min, _))) => Some(min),
            _ => None,
        };
        match constant {
            Some(v) => {
                slopes.iter_mut().for_each(|s| *s = 0.0);
                rest[0] = v;
            }
            None => {
                let (b, err) = reg.fit_with(lo, hi, slopes, queue.is_some());
                rest[0] = b;
                if let Some(q) = queue {
                    q.insert(i, err);
                }
            }
        }
    }

    /// Replaces the part of every piece inside `region` by one piece of `kind`
    /// (pieces outside first, in order, then the remnants, then the region).
    fn cut_region(&mut self, region: &IndexBox, kind: Kind) {
        let dim = region.lo.len();
        let old = std::mem::replace(&mut self.pieces, FlatPieces::with_capacity(dim, 0));
        let old_k = std::mem::take(&mut self.kinds);
        let mut rest = FlatPieces::with_capacity(dim, 0);
        for (pc, k) in old.iter().zip(old_k) {
            if region.intersects(pc.lo, pc.hi) {
                subtract_into(pc.lo, pc.hi, region, &mut rest);
            } else {
                self.pieces.push(pc.lo, pc.hi, pc.slopes, pc.intercept);
                self.kinds.push(k);
            }
        }
        for pc in rest.iter() {
            self.pieces.push_box(pc.lo, pc.hi);
            self.kinds.push(Kind::Fitted);
        }
        self.pieces.push_box(&region.lo, &region.hi);
        self.kinds.push(kind);
    }

    /// Directed refinement (the reference's `RT_Focus`): pieces outside the region
    /// keep their place and fit; the rest are cut away and the region re-tiled.
    fn refine(
        &mut self,
        reg: &mut Regressor<'_, A>,
        region: &IndexBox,
        piece: &[u32],
        known: Option<(f64, f64)>,
        mut queue: Option<&mut PQueue>,
    ) {
        let dim = region.lo.len();
        let old = std::mem::replace(&mut self.pieces, FlatPieces::with_capacity(dim, 0));
        let old_k = std::mem::take(&mut self.kinds);
        let mut map = vec![usize::MAX; old.len()];
        let mut fresh = FlatPieces::with_capacity(dim, 0);
        for (i, (pc, k)) in old.iter().zip(old_k).enumerate() {
            if region.intersects(pc.lo, pc.hi) {
                subtract_into(pc.lo, pc.hi, region, &mut fresh);
            } else {
                map[i] = self.pieces.len();
                self.pieces.push(pc.lo, pc.hi, pc.slopes, pc.intercept);
                self.kinds.push(k);
            }
        }
        if let Some(q) = queue.as_deref_mut() {
            for (key, val) in q.drain() {
                if let Some(&nk) = map.get(key) {
                    if nk != usize::MAX {
                        q.insert(nk, val);
                    }
                }
            }
        }
        tile_reversed(region, piece, &mut fresh);
        for pc in fresh.iter() {
            self.pieces.push_box(pc.lo, pc.hi);
            self.kinds.push(Kind::Fitted);
            let i = self.pieces.len() - 1;
            self.fit_piece(reg, i, known, queue.as_deref_mut());
        }
    }

    /// Smart refinement (the reference's `RT_Priority`): halve the worst-fitting piece
    /// along its longest edge, refit both halves, repeat `amt` times or until the worst
    /// error is at most `thresh`.
    fn smart_refine(
        &mut self,
        reg: &mut Regressor<'_, A>,
        q: &mut PQueue,
        mut amt: usize,
        thresh: f64,
    ) {
        let dim = self.pieces.dim();
        let mut new_lo = vec![0u32; dim];
        let mut new_hi = vec![0u32; dim];
        while amt > 0 {
            let (worst, err) = match q.pop() {
                Some(e) => e,
                None => break,
            };
            if err <= thresh {
                break;
            }
            let (lo, hi) = self.pieces.bounds_mut(worst);
            let mut sd = 0;
            let mut sz = hi[0] - lo[0] + 1;
            for d in 1..dim {
                let s = hi[d] - lo[d] + 1;
                if s > sz {
                    sz = s;
                    sd = d;
                }
            }
            if sz <= 1 {
                continue;
            }
            let cut = lo[sd] + sz.div_ceil(2);
            new_lo.copy_from_slice(lo);
            new_hi.copy_from_slice(hi);
            new_lo[sd] = cut;
            hi[sd] = cut - 1;
            self.pieces.push_box(&new_lo, &new_hi);
            self.kinds.push(Kind::Fitted);
            let newix = self.pieces.len() - 1;
            for ix in [worst, newix] {
                let (lo, hi, coefs) = self.pieces.split_mut(ix);
                let (slopes, rest) = coefs.split_at_mut(dim);
                let (b, e) = reg.fit(lo, hi, slopes);
                rest[0] = b;
                if lo != hi {
                    q.insert(ix, e);
                }
            }
            amt -= 1;
        }
    }

    /// Auto-peak refinement (the reference's `RT_AutoPeak`): split the fitted piece
    /// with the highest maximum near its high (slope ≥ 1) or low end, refit both parts,
    /// until the best piece is a single point or `budget` new pieces were made.
    fn auto_peak(&mut self, reg: &mut Regressor<'_, A>, budget: Option<u32>) {
        let Some(mut q) = PQueue::new(8, self.seed ^ 0xA5A5_A5A5) else {
            return;
        };
        for i in 0..self.pieces.len() {
            if self.kinds[i] == Kind::Fitted {
                q.insert(i, self.pieces.get(i).max_val());
            }
        }
        let dim = self.pieces.dim();
        let mut new_lo = vec![0u32; dim];
        let mut new_hi = vec![0u32; dim];
        let mut made = 0u32;
        while budget.is_none_or(|b| made < b) {
            let Some((best, _)) = q.pop() else { break };
            let p = self.pieces.get(best);
            let mut sd = 0;
            let mut sz = p.hi[0] - p.lo[0] + 1;
            for d in 1..dim {
                let s = p.hi[d] - p.lo[d] + 1;
                if s > sz {
                    sz = s;
                    sd = d;
                }
            }
            if sz <= 1 {
                break;
            }
            let share = if p.slopes[sd] < 1.0 { 0.25 } else { 0.75 };
            let delta = ((f64::from(sz) * share) as u32).clamp(1, sz - 1);
            let (lo, hi) = self.pieces.bounds_mut(best);
            new_lo.copy_from_slice(lo);
            new_hi.copy_from_slice(hi);
            new_lo[sd] = lo[sd] + delta;
            hi[sd] = lo[sd] + delta - 1;
            self.pieces.push_box(&new_lo, &new_hi);
            self.kinds.push(Kind::Fitted);
            let newix = self.pieces.len() - 1;
            for ix in [best, newix] {
                let (lo, hi, coefs) = self.pieces.split_mut(ix);
                let (slopes, rest) = coefs.split_at_mut(dim);
                let (b, _) = reg.fit(lo, hi, slopes);
                rest[0] = b;
                q.insert(ix, self.pieces.get(ix).max_val());
            }
            made += 1;
        }
    }

    /// The number of pieces built so far.
    pub fn len(&self) -> usize {
        self.pieces.len()
    }

    /// `true` before a build (or if a build made nothing).
    pub fn is_empty(&self) -> bool {
        self.pieces.len() == 0
    }

    /// The pieces built so far (before normalisation), as views.
    pub fn pieces(&self) -> impl Iterator<Item = PieceRef<'_>> + '_ {
        self.pieces.iter()
    }

    /// The pieces built so far (before normalisation), owned.
    pub fn to_pieces(&self) -> Vec<Piece> {
        self.pieces.to_pieces()
    }

    /// The largest fit error over the fitted pieces (0 when there are none), using
    /// the same error measure as smart refinement.
    pub fn max_fit_error(&self) -> f64 {
        let mut reg = Regressor::new(self.aof, self.params.strict_range);
        let mut slopes = vec![0.0; self.pieces.dim()];
        self.pieces
            .iter()
            .zip(&self.kinds)
            .filter(|(_, k)| **k == Kind::Fitted)
            .map(|(p, _)| reg.fit(p.lo, p.hi, &mut slopes).1)
            .fold(0.0, f64::max)
    }

    /// The IvP function, normalised to `[0, 100]` when `normalize` is set (the
    /// reference's default). Fails if nothing was built.
    pub fn extract(&self, normalize: bool) -> Result<IvpFunction, BuildError> {
        self.clone_flat().finish(self.aof.domain(), normalize)
    }

    /// Like [`extract`](Self::extract) but consumes the reflector, saving a copy.
    pub fn into_function(self, normalize: bool) -> Result<IvpFunction, BuildError> {
        self.pieces.finish(self.aof.domain(), normalize)
    }

    fn clone_flat(&self) -> FlatPieces {
        self.pieces.clone()
    }
}

impl FlatPieces {
    /// Normalises (if asked) and makes the function.
    fn finish(mut self, domain: &Domain, normalize: bool) -> Result<IvpFunction, BuildError> {
        if self.len() == 0 {
            return Err(BuildError::NoPieces);
        }
        if normalize {
            self.normalize(0.0, 100.0);
        }
        Ok(self.into_function(domain.clone())?)
    }
}

/// Splits `text` into an optional `prefix @` and the remainder.
fn split_prefix(text: &str) -> Result<(Option<String>, &str), BuildError> {
    let parts: Vec<&str> = text.split('@').collect();
    let bad = |why: &str| BuildError::BadBox {
        text: text.to_string(),
        why: why.to_string(),
    };
    match parts.len() {
        1 => Ok((None, parts[0].trim())),
        2 => Ok((Some(parts[0].trim().to_lowercase()), parts[1].trim())),
        _ => Err(bad("more than one `@`")),
    }
}

/// The `var:...` fields of a box string, keyed by lower-cased variable name; fails on a
/// variable that is not in the domain or that is missing.
fn box_fields<'t>(
    text: &str,
    body: &'t str,
    domain: &Domain,
) -> Result<Vec<Vec<&'t str>>, BuildError> {
    let bad = |why: String| BuildError::BadBox {
        text: text.to_string(),
        why,
    };
    let mut out: Vec<Option<Vec<&str>>> = vec![None; domain.len()];
    for field in body.split(',').map(str::trim).filter(|f| !f.is_empty()) {
        let parts: Vec<&str> = field.split(':').map(str::trim).collect();
        let name = parts[0].to_lowercase();
        let ix = domain
            .dims()
            .iter()
            .position(|d| d.name().to_lowercase() == name)
            .ok_or_else(|| bad(format!("`{}` is not a domain variable", parts[0])))?;
        // The first mention wins, as in the reference.
        if out[ix].is_none() {
            out[ix] = Some(parts[1..].to_vec());
        }
    }
    out.into_iter()
        .enumerate()
        .map(|(i, f)| {
            f.ok_or_else(|| bad(format!("variable `{}` is missing", domain.dim(i).name())))
        })
        .collect()
}

/// Parses a point-box string giving piece edge lengths (spec §3.6):
/// `discrete @ course:3, speed:2` (points per edge, clipped to the domain) or
/// `native @ course:9, speed:0.6` / no prefix (native lengths, `floor(v/δ + 0.5)`
/// points; `all` = the domain's high value). Returns points per edge per dimension.
pub fn parse_point_box(text: &str, domain: &Domain) -> Result<Vec<u32>, BuildError> {
    let (prefix, body) = split_prefix(text)?;
    let bad = |why: String| BuildError::BadBox {
        text: text.to_string(),
        why,
    };
    let native = match prefix.as_deref() {
        None | Some("native") | Some("float") => true,
        Some("discrete") => false,
        Some(p) => return Err(bad(format!("unknown prefix `{p}`"))),
    };
    let fields = box_fields(text, body, domain)?;
    let mut out = Vec::with_capacity(domain.len());
    for (i, f) in fields.iter().enumerate() {
        let dim = domain.dim(i);
        if f.len() != 1 {
            return Err(bad(format!("`{}` needs exactly one value", dim.name())));
        }
        let v = f[0];
        let points = if native {
            let val = if v == "all" {
                dim.high()
            } else {
                v.parse::<f64>()
                    .ok()
                    .filter(|x| x.is_finite())
                    .ok_or_else(|| bad(format!("`{v}` is not a number")))?
            };
            let val = val.clamp(dim.low(), dim.high());
            let delta = dim.delta();
            if delta > 0.0 {
                ((val / delta + 0.5).floor().max(1.0) as u32).min(dim.points())
            } else {
                1
            }
        } else {
            let n: i64 = v
                .parse()
                .map_err(|_| bad(format!("`{v}` is not an integer")))?;
            if n <= 0 {
                return Err(bad(format!("extent {n} must be positive")));
            }
            n.min(i64::from(dim.points())) as u32
        };
        out.push(points);
    }
    Ok(out)
}

/// Parses a region-box string (spec §3.6): `discrete @ x:4:32, y:5:95` (indices) or
/// `native @ x:4.2:6, y:all` (values; low snapped down, high up); the prefix is
/// mandatory and every domain variable must appear. Bounds are clipped to the domain.
pub fn parse_region_box(text: &str, domain: &Domain) -> Result<IndexBox, BuildError> {
    let (prefix, body) = split_prefix(text)?;
    let bad = |why: String| BuildError::BadBox {
        text: text.to_string(),
        why,
    };
    let native = match prefix.as_deref() {
        Some("native") | Some("float") => true,
        Some("discrete") => false,
        Some(p) => return Err(bad(format!("unknown prefix `{p}`"))),
        None => {
            return Err(bad(
                "a region needs a `discrete @` or `native @` prefix".into()
            ))
        }
    };
    let fields = box_fields(text, body, domain)?;
    let mut lo = Vec::with_capacity(domain.len());
    let mut hi = Vec::with_capacity(domain.len());
    for (i, f) in fields.iter().enumerate() {
        let dim = domain.dim(i);
        if f.len() == 1 && f[0] == "all" {
            lo.push(0);
            hi.push(dim.max_index());
            continue;
        }
        if f.len() != 2 {
            return Err(bad(format!("`{}` needs low:high or all", dim.name())));
        }
        let (l, h) = if native {
            let num = |s: &str| {
                s.parse::<f64>()
                    .ok()
                    .filter(|x| x.is_finite())
                    .ok_or_else(|| bad(format!("`{s}` is not a number")))
            };
            let (a, b) = (num(f[0])?, num(f[1])?);
            if a > b {
                return Err(bad(format!("low {a} is above high {b}")));
            }
            (dim.index_of(a, Snap::Floor), dim.index_of(b, Snap::Ceil))
        } else {
            let num = |s: &str| {
                s.parse::<i64>()
                    .map_err(|_| bad(format!("`{s}` is not an integer")))
            };
            let (a, b) = (num(f[0])?, num(f[1])?);
            if a > b {
                return Err(bad(format!("low {a} is above high {b}")));
            }
            let clip = |x: i64| x.clamp(0, i64::from(dim.max_index())) as u32;
            (clip(a), clip(b))
        };
        lo.push(l);
        hi.push(h);
    }
    Ok(IndexBox { lo, hi })
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    struct Bump {
        dom: Domain,
        known: bool,
    }

    impl Aof for Bump {
        fn domain(&self) -> &Domain {
            &self.dom
        }
        fn eval_point(&self, v: &[f64]) -> f64 {
            let x = (v[0] - 20.0) / 8.0;
            let y = (v[1] - 2.0) / 1.0;
            100.0 * (-0.5 * (x * x + y * y)).exp()
        }
        fn min_max_known(&self) -> Option<(f64, f64)> {
            self.known.then_some((0.0, 100.0))
        }
    }

    /// A function given by a table of values over a small 2-D domain (zeros send the
    /// Regressor to `eval_box`, which answers from a second table).
    struct Table2 {
        dom: Domain,
        vals: Vec<f64>,
        boxed: Vec<f64>,
    }

    impl Aof for Table2 {
        fn domain(&self) -> &Domain {
            &self.dom
        }
        fn eval_point(&self, v: &[f64]) -> f64 {
            // x:0:23:24 (delta 1), y:0:5:11 (delta 0.5): back to indices.
            let (i, j) = (v[0] as usize, (v[1] * 2.0).round() as usize);
            self.vals[i * 11 + j]
        }
        fn eval_box(&self, ix: &[u32]) -> f64 {
            self.boxed[ix[0] as usize * 11 + ix[1] as usize]
        }
    }

    proptest! {
        /// The counting tiler yields the boxes of the first version, which divided each
        /// tile number out (same boxes, same reverse order), in one to three dimensions.
        #[test]
        fn tiling_matches_division(
            dims in proptest::collection::vec((0u32..30, 0u32..30, 1u32..9), 1..4),
        ) {
            let outer = IndexBox {
                lo: dims.iter().map(|&(a, b, _)| a.min(b)).collect(),
                hi: dims.iter().map(|&(a, b, _)| a.max(b)).collect(),
            };
            let edge: Vec<u32> = dims.iter().map(|&(_, _, e)| e).collect();
            let dim = edge.len();
            let mut got = FlatPieces::with_capacity(dim, 0);
            tile_reversed(&outer, &edge, &mut got);
            let tiles: Vec<(u32, u32)> = (0..dim)
                .map(|d| (edge[d], (outer.hi[d] - outer.lo[d]) / edge[d] + 1))
                .collect();
            let count: usize = tiles.iter().map(|&(_, n)| n as usize).product();
            let mut want = FlatPieces::with_capacity(dim, 0);
            let (mut lo, mut hi) = (vec![0u32; dim], vec![0u32; dim]);
            for t in (0..count).rev() {
                let mut rest = t;
                for d in 0..dim {
                    let (e, n) = tiles[d];
                    let k = (rest % n as usize) as u32;
                    rest /= n as usize;
                    lo[d] = outer.lo[d] + k * e;
                    hi[d] = lo[d].saturating_add(e - 1).min(outer.hi[d]);
                }
                want.push_box(&lo, &hi);
            }
            prop_assert_eq!(got.to_pieces(), want.to_pieces());
        }
    }

    fn table_value() -> impl Strategy<Value = f64> {
        prop_oneof![
            4 => -100.0..100.0f64,
            1 => Just(0.0),
            1 => Just(-0.0),
            1 => Just(100.0),
            1 => (-3i32..3).prop_map(f64::from),
        ]
    }

    proptest! {
        /// The two-dimensional fast path fits every box exactly as the general fit does
        /// (bit for bit: slopes, intercept and fit error), with and without the range
        /// clamp, on random functions with zeros, negative zeros and repeated values.
        #[test]
        fn div_run_is_the_division(
            sum in proptest::num::f64::ANY,
            run in 1u32..100_000,
            scale in -1074i32..1024,
        ) {
            // Random doubles and values scaled toward the subnormal range.
            // Random doubles and values scaled toward the subnormal range, over any side
            // and over the powers of two (the multiplied path).
            for v in [sum, sum.abs().max(1.0) * 2f64.powi(scale.min(0))] {
                for r in [run, 1 << (run % 20)] {
                    let want = v / 2.0 / f64::from(r);
                    let got = div_run(v, r);
                    prop_assert!(
                        got.to_bits() == want.to_bits() || (got.is_nan() && want.is_nan()),
                        "{} / 2 / {}: {} vs {}", v, r, got, want
                    );
                }
            }
        }

        #[test]
        fn fit2_matches_the_general_fit(
            vals in proptest::collection::vec(table_value(), 24 * 11),
            boxed in proptest::collection::vec(table_value(), 24 * 11),
            boxes in proptest::collection::vec((0u32..24, 0u32..24, 0u32..11, 0u32..11), 1..40),
            strict in any::<bool>(),
        ) {
            let aof = Table2 { dom: "x:0:23:24 y:0:5:11".parse().unwrap(), vals, boxed };
            let mut reg = Regressor::new(&aof, strict);
            for (a, b, c, d) in boxes {
                let lo = [a.min(b), c.min(d)];
                let hi = [a.max(b), c.max(d)];
                for want in [false, true] {
                    let mut s_fast = [f64::NAN; 2];
                    let mut s_gen = [f64::NAN; 2];
                    let fast = reg.fit2(&lo, &hi, &mut s_fast, want);
                    let gen = reg.fit_general(&lo, &hi, &mut s_gen, want);
                    let bits = |x: [f64; 2]| x.map(f64::to_bits);
                    prop_assert_eq!(bits(s_fast), bits(s_gen), "slopes of {:?}..{:?}", lo, hi);
                    prop_assert_eq!(fast.0.to_bits(), gen.0.to_bits(), "intercept of {:?}..{:?}", lo, hi);
                    prop_assert_eq!(fast.1.to_bits(), gen.1.to_bits(), "error of {:?}..{:?}", lo, hi);
                }
            }
        }
    }

    fn bump() -> Bump {
        Bump {
            dom: "x:0:49:50 y:0:5:26".parse().unwrap(),
            known: true,
        }
    }

    #[test]
    fn gen_unif_box_matches_the_documented_sizes() {
        let d2: Domain = "course:0:359:360 speed:0:5:26".parse().unwrap();
        let d3: Domain = "course:0:359:360 speed:0:5:26 depth:0:100:101"
            .parse()
            .unwrap();
        assert_eq!(gen_unif_box(&d2, 100), vec![11, 9]);
        assert_eq!(gen_unif_box(&d2, 1000), vec![4, 3]);
        assert_eq!(gen_unif_box(&d3, 100), vec![18, 26, 21]);
        assert_eq!(gen_unif_box(&d3, 1000), vec![11, 9, 11]);
        assert_eq!(gen_unif_box(&d2, 1), vec![360, 26]);
    }

    #[test]
    fn uniform_tiling_is_a_reversed_partition() {
        let a = bump();
        let mut r = Reflector::new(&a);
        let n = r.create("uniform_piece = discrete @ x:7, y:4").unwrap();
        assert_eq!(n, 8 * 7);
        let f = r.extract(true).unwrap();
        f.check_partition().unwrap();
        let first = f.piece(0);
        assert_eq!(
            (first.lo[0], first.hi[0], first.lo[1], first.hi[1]),
            (49, 49, 24, 25)
        );
        let last = f.piece(n - 1);
        assert_eq!((last.lo[0], last.hi[0]), (0, 6));
        assert!((f.max_wt() - 100.0).abs() < 1e-9 && f.min_wt().abs() < 1e-9);
    }

    #[test]
    fn regressor_is_exact_on_a_plane_and_clamps() {
        struct Plane(Domain);
        impl Aof for Plane {
            fn domain(&self) -> &Domain {
                &self.0
            }
            fn eval_point(&self, v: &[f64]) -> f64 {
                3.0 * v[0] - 2.0 * v[1] + 7.0
            }
        }
        let p = Plane("x:0:9:10 y:0:9:10".parse().unwrap());
        let mut reg = Regressor::new(&p, true);
        let mut s = [0.0; 2];
        let (b, e) = reg.fit(&[2, 3], &[8, 9], &mut s);
        assert!((s[0] - 3.0).abs() < 1e-12 && (s[1] + 2.0).abs() < 1e-12);
        assert!((b - 7.0).abs() < 1e-12 && e < 1e-12);
        let (b, _) = reg.fit(&[4, 4], &[4, 4], &mut s);
        assert_eq!((s, b), ([0.0, 0.0], 12.0 - 8.0 + 7.0));
    }

    #[test]
    fn directed_refinement_keeps_a_partition() {
        let a = bump();
        let mut r = Reflector::new(&a);
        let n0 = r.create("uniform_amount=20").unwrap();
        let n = r
            .create(
                "refine_region = discrete @ x:10:30, y:5:15 # refine_piece = discrete @ x:2, y:2",
            )
            .unwrap();
        assert!(n > n0);
        let f = r.extract(true).unwrap();
        f.check_partition().unwrap();
        let inside = r
            .pieces()
            .filter(|p| p.lo[0] >= 10 && p.hi[0] <= 30 && p.lo[1] >= 5 && p.hi[1] <= 15)
            .count();
        assert_eq!(inside, 11 * 6);
    }

    #[test]
    fn plateau_and_basin_regions() {
        let a = bump();
        let mut r = Reflector::new(&a);
        r.create("uniform_amount=30 # plateau_region = native @ x:18:22, y:1.8:2.2 # basin_region = discrete @ x:0:3, y:all")
            .unwrap();
        let f = r.extract(false).unwrap();
        f.check_partition().unwrap();
        assert_eq!(f.eval(&[20, 10]), Some(100.0));
        assert_eq!(f.eval(&[2, 20]), Some(0.0));
        let unknown = Bump {
            known: false,
            ..bump()
        };
        let mut r = Reflector::new(&unknown);
        r.create("uniform_amount=30 # plateau_region = discrete @ x:1:2, y:1:2")
            .unwrap();
        assert_eq!(r.warnings().len(), 1);
        r.extract(true).unwrap().check_partition().unwrap();
    }

    #[test]
    fn smart_refinement_reduces_error_and_is_deterministic() {
        let a = bump();
        let mut r = Reflector::new(&a);
        r.create("uniform_amount=12").unwrap();
        let before = r.max_fit_error();
        let n0 = r.len();
        let mut r1 = Reflector::new(&a);
        let n1 = r1.create("uniform_amount=12 # smart_amount=60").unwrap();
        assert_eq!(n1, n0 + 60);
        assert!(
            r1.max_fit_error() < before,
            "{} !< {before}",
            r1.max_fit_error()
        );
        r1.extract(true).unwrap().check_partition().unwrap();
        let mut r2 = Reflector::new(&a);
        r2.create("uniform_amount=12 # smart_amount=60").unwrap();
        assert_eq!(r1.to_pieces(), r2.to_pieces());
        // A tiny queue forces seeded replacements; same seed, same pieces.
        let run = |seed| {
            let mut r = Reflector::new(&a);
            r.set_seed(seed);
            r.create("uniform_amount=200 # smart_percent=50 # queue_levels=4")
                .unwrap();
            r.to_pieces()
        };
        assert_eq!(run(3), run(3));
        let mut r3 = Reflector::new(&a);
        r3.create("uniform_amount=12 # smart_amount=500 # smart_thresh=0.5")
            .unwrap();
        assert!(r3.len() < n0 + 500, "the threshold stops refinement");
        r3.extract(true).unwrap().check_partition().unwrap();
    }

    #[test]
    fn auto_peak_isolates_the_maximum() {
        let a = bump();
        let mut r = Reflector::new(&a);
        let n0 = r.create("uniform_amount=20").unwrap();
        let mut p = Reflector::new(&a);
        let n = p
            .create("uniform_amount=20 # auto_peak=true # auto_peak_max_pcs=1")
            .unwrap();
        assert_eq!(n, n0 + 1, "the budget bounds the new pieces");
        p.extract(true).unwrap().check_partition().unwrap();
        let mut u = Reflector::new(&a);
        u.create("uniform_amount=20 # auto_peak=true # auto_peak_max_pcs=-1")
            .unwrap();
        let f = u.extract(false).unwrap();
        f.check_partition().unwrap();
        // Unlimited: it stops once the best piece is a single point, the peak (20, 2.0).
        let best = f
            .pieces()
            .max_by(|x, y| x.max_val().total_cmp(&y.max_val()))
            .unwrap();
        assert_eq!(best.lo, best.hi);
        assert!((f.max_wt() - 100.0).abs() < 1.0, "{}", f.max_wt());
        assert!(r.create("auto_peak=maybe").is_err());
    }

    #[test]
    fn create_string_errors() {
        let a = bump();
        let mut r = Reflector::new(&a);
        assert!(r.create("uniform_amount=0").is_err());
        assert!(r.create("uniform_amount=x").is_err());
        assert!(r.create("bogus=3").is_err());
        assert!(r.create("smart_amount=-1").is_err());
        assert!(r.create("strict_range=maybe").is_err());
        assert!(r.create("uniform_piece = discrete @ x:0, y:2").is_err());
        assert!(
            r.create("uniform_piece = discrete @ x:3").is_err(),
            "y missing"
        );
        assert!(r
            .create("uniform_piece = discrete @ x:3, z:1, y:1")
            .is_err());
        assert!(r.create("uniform_piece = weird @ x:3, y:1").is_err());
        assert!(
            r.create("refine_region = x:1:2, y:1:2").is_err(),
            "prefix needed"
        );
        assert!(r.create("refine_region = discrete @ x:5:2, y:1:2").is_err());
        assert!(
            r.create("refine_piece = discrete @ x:1, y:1").is_err(),
            "unpaired"
        );
        assert!(r.create_with(0, 0, 0.0).is_err());
        let mut direct = Reflector::new(&a);
        direct.params_mut().uniform_piece = Some(vec![3]);
        assert!(direct.build().is_err(), "wrong dimension count");
        direct.params_mut().uniform_piece = None;
        direct.params_mut().refine_regions.push(IndexBox {
            lo: vec![0, 0],
            hi: vec![50, 3],
        });
        direct.params_mut().refine_pieces.push(vec![1, 1]);
        assert!(direct.build().is_err(), "region outside the domain");
        // Entries that do not split in two are ignored, and case does not matter.
        assert_eq!(r.create("UNIFORM_AMOUNT=4 # junk # a=b=c").unwrap(), 4);
        assert_eq!(
            parse_point_box("native @ x:9, y:0.6", a.domain()).unwrap(),
            vec![9, 3]
        );
        assert_eq!(
            parse_point_box("x:all, y:all", a.domain()).unwrap(),
            vec![49, 25]
        );
        let b = parse_region_box("native @ x:4.2:6.5, y:all", a.domain()).unwrap();
        assert_eq!((b.lo, b.hi), (vec![4, 0], vec![7, 25]));
    }

    proptest! {
        #[test]
        fn random_reflector_params_partition(
            amount in 1u32..150, smart in 0u32..60, pct in 0u32..40,
            rx in (0u32..49, 0u32..49), ry in (0u32..25, 0u32..25),
            px in 1u32..10, py in 1u32..6, levels in 0u32..9, seed in any::<u64>(),
            plateau in any::<bool>(), peak in proptest::option::of(-1i32..40),
        ) {
            let a = bump();
            let mut r = Reflector::new(&a);
            r.set_seed(seed);
            let (x0, x1) = (rx.0.min(rx.1), rx.0.max(rx.1));
            let (y0, y1) = (ry.0.min(ry.1), ry.0.max(ry.1));
            let mut s = format!(
                "uniform_amount={amount} # smart_amount={smart} # smart_percent={pct} \
                 # queue_levels={levels} # refine_region = discrete @ x:{x0}:{x1}, y:{y0}:{y1} \
                 # refine_piece = discrete @ x:{px}, y:{py}"
            );
            if plateau {
                s.push_str(" # plateau_region = discrete @ x:30:40, y:3:9");
            }
            if let Some(m) = peak {
                s.push_str(&format!(" # auto_peak=true # auto_peak_max_pcs={m}"));
            }
            r.create(&s).unwrap();
            let f = r.extract(true).unwrap();
            prop_assert!(f.check_partition().is_ok());
            prop_assert!(f.is_free_of_nan());
        }

        #[test]
        fn box_parsers_never_panic(s in "[a-z@:, .0-9-]{0,40}") {
            let a = bump();
            let _ = parse_point_box(&s, a.domain());
            let _ = parse_region_box(&s, a.domain());
            let mut r = Reflector::new(&a);
            let _ = r.set_params_str(&s);
        }
    }
}
