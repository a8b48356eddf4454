//! IvP functions: piecewise-linear utility over a domain, with a priority weight
//! (spec §1.3–1.5, MOOS-IvP's `PDMap` + `IvPFunction`).
//!
//! Pieces are stored flat (bounds in one vector, coefficients in another) so that the
//! solver's inner loops read contiguous memory and never allocate.
//!
//! Every function has a [`Grid`] over its pieces, built on first use (most functions a
//! behaviour builds are only coupled into another, or solved alone, and never need one).
//! It is the grid that construction would have built: operations that change values
//! (weighting, normalising) first build it from the pieces as they were, then keep its
//! cell maxima in step, exactly as an eagerly built grid would be.

use std::fmt;
use std::sync::OnceLock;

use super::grid::Grid;
use super::piece::{box_extreme, Piece, PieceRef};
use super::{Domain, IvpError, MAX_DIMS};

/// Functions with at most this many pieces answer point lookups
/// ([`IvpFunction::piece_index_at`]) by a scan of their pieces while their grid is not
/// built: cheaper than building it.
const SCAN_MAX_PIECES: usize = 64;

/// A piecewise-linear function over a [`Domain`] plus its priority weight.
///
/// Equality compares the domain, pieces, weight, context and cached extremes; the grid
/// is derived from the pieces and is not compared.
#[derive(Debug, Clone)]
pub struct IvpFunction {
    domain: Domain,
    /// Per piece: `lo[0..dim]` then `hi[0..dim]`.
    bounds: Vec<u32>,
    /// Per piece: `slope[0..dim]` then the intercept.
    coefs: Vec<f64>,
    pwt: f64,
    context: String,
    /// The grid over the pieces, built on first use (see the module docs).
    grid: OnceLock<Grid>,
    /// Cached `min_wt`, `max_wt` and the first piece reaching `max_wt`.
    min: f64,
    max: f64,
    top: usize,
    /// Each piece's maximum over its own box.
    piece_max: Vec<f64>,
}

/// Checks that every piece of flat `bounds` (per piece `lo[0..dim]` then `hi[0..dim]`,
/// `dim` the domain's size) lies inside `domain` with `lo ≤ hi`: the check
/// [`IvpFunction::from_flat`] makes, for builders that hold pieces before making a
/// function of them.
pub(crate) fn check_piece_bounds(domain: &Domain, bounds: &[u32]) -> Result<(), IvpError> {
    let dim = domain.len();
    // The highest index per dimension, read once rather than per piece (on the
    // stack for any domain a function can have).
    let mut on_stack = [0u32; MAX_DIMS];
    let on_heap: Vec<u32>;
    let top: &[u32] = if dim <= MAX_DIMS {
        for (d, t) in on_stack.iter_mut().enumerate().take(dim) {
            *t = domain.dim(d).max_index();
        }
        &on_stack[..dim]
    } else {
        on_heap = domain.dims().iter().map(|d| d.max_index()).collect();
        &on_heap
    };
    // Written out for the common dimension counts, so the loop over them unrolls.
    let bad = match dim {
        1 => first_out_of_domain::<1>(top, bounds),
        2 => first_out_of_domain::<2>(top, bounds),
        3 => first_out_of_domain::<3>(top, bounds),
        _ => first_out_of_domain::<0>(top, bounds),
    };
    match bad {
        None => Ok(()),
        Some((i, d)) => Err(IvpError::PieceOutOfDomain {
            piece: i,
            dim: domain.dim(d).name().to_string(),
            lo: bounds[i * 2 * dim + d],
            hi: bounds[i * 2 * dim + dim + d],
        }),
    }
}

/// The first piece and dimension (in that order) of flat `bounds` with `lo > hi` or
/// `hi > top`, for `top.len()` dimensions (`D`, if not 0).
#[inline(always)]
fn first_out_of_domain<const D: usize>(top: &[u32], bounds: &[u32]) -> Option<(usize, usize)> {
    let dim = if D == 0 { top.len() } else { D };
    for (i, b) in bounds.chunks_exact(2 * dim.max(1)).enumerate() {
        for d in 0..dim {
            let (lo, hi) = (b[d], b[dim + d]);
            if lo > hi || hi > top[d] {
                return Some((i, d));
            }
        }
    }
    None
}

/// The cached extremes of a function's pieces, accumulated piece by piece in order:
/// the smallest [`min_val`](PieceRef::min_val), the largest
/// [`max_val`](PieceRef::max_val), the first piece reaching it, and every piece's
/// `max_val`. [`IvpFunction`] computes them from its pieces; a builder that computes
/// the pieces' final coefficients can accumulate them in the same pass (with the same
/// [`add`](Self::add) on the same values, hence the same bits) and hand them over.
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct Extremes {
    min: f64,
    max: f64,
    top: usize,
    piece_max: Vec<f64>,
}

impl Extremes {
    /// No pieces yet; `buf` is reused (cleared) for the per-piece maxima.
    pub(crate) fn start(mut buf: Vec<f64>) -> Self {
        buf.clear();
        Extremes {
            min: f64::INFINITY,
            max: f64::NEG_INFINITY,
            top: 0,
            piece_max: buf,
        }
    }

    /// Takes in the next piece's minimum and maximum over its box.
    #[inline]
    pub(crate) fn add(&mut self, min: f64, max: f64) {
        self.min = self.min.min(min);
        if max > self.max {
            self.max = max;
            self.top = self.piece_max.len();
        }
        self.piece_max.push(max);
    }

    /// The first piece reaching the maximum.
    #[cfg(test)]
    pub(crate) fn top(&self) -> usize {
        self.top
    }

    /// The largest piece maximum.
    #[cfg(test)]
    pub(crate) fn max(&self) -> f64 {
        self.max
    }

    /// `true` when both hold the same bits.
    fn same_bits(&self, o: &Extremes) -> bool {
        self.min.to_bits() == o.min.to_bits()
            && self.max.to_bits() == o.max.to_bits()
            && self.top == o.top
            && self.piece_max.len() == o.piece_max.len()
            && self
                .piece_max
                .iter()
                .zip(&o.piece_max)
                .all(|(a, b)| a.to_bits() == b.to_bits())
    }
}

impl IvpFunction {
    /// A function from its pieces, which should partition the domain (every point in
    /// exactly one piece; see [`check_partition`](Self::check_partition)). The
    /// priority weight starts at 10, the reference's default.
    pub fn new(domain: Domain, pieces: impl IntoIterator<Item = Piece>) -> Result<Self, IvpError> {
        let dim = domain.len();
        let mut bounds = Vec::new();
        let mut coefs = Vec::new();
        for (i, p) in pieces.into_iter().enumerate() {
            if p.lo.len() != dim || p.hi.len() != dim || p.slopes.len() != dim {
                return Err(IvpError::PieceShape {
                    piece: i,
                    expected: dim,
                });
            }
            bounds.extend_from_slice(&p.lo);
            bounds.extend_from_slice(&p.hi);
            coefs.extend_from_slice(&p.slopes);
            coefs.push(p.intercept);
        }
        IvpFunction::from_flat(domain, bounds, coefs)
    }

    /// A function from flat storage, the layout builders work in: per piece
    /// `lo[0..dim]` then `hi[0..dim]` in `bounds`, and `slope[0..dim]` then the
    /// intercept in `coefs`. Checked like [`new`](Self::new).
    pub fn from_flat(domain: Domain, bounds: Vec<u32>, coefs: Vec<f64>) -> Result<Self, IvpError> {
        IvpFunction::from_flat_with(domain, bounds, coefs, None)
    }

    /// [`from_flat`](Self::from_flat) with the pieces' extremes when the builder has
    /// them already (taken from the coefficients as they are now, see
    /// [`Extremes`]); `None`, or extremes of another piece count, computes them here.
    pub(crate) fn from_flat_with(
        domain: Domain,
        bounds: Vec<u32>,
        coefs: Vec<f64>,
        extremes: Option<Extremes>,
    ) -> Result<Self, IvpError> {
        let dim = domain.len();
        if dim == 0 {
            return Err(IvpError::EmptyDomain);
        }
        if dim > MAX_DIMS {
            return Err(IvpError::TooManyDimensions(dim));
        }
        let n = coefs.len() / (dim + 1);
        if coefs.len() != n * (dim + 1) || bounds.len() != n * 2 * dim {
            return Err(IvpError::PieceShape {
                piece: n,
                expected: dim,
            });
        }
        check_piece_bounds(&domain, &bounds)?;
        let mut f = IvpFunction {
            domain,
            bounds,
            coefs,
            pwt: 10.0,
            context: String::new(),
            grid: OnceLock::new(),
            min: 0.0,
            max: 0.0,
            top: 0,
            piece_max: Vec::new(),
        };
        match extremes {
            Some(e) if e.piece_max.len() == n => {
                debug_assert!(
                    {
                        let mut g = f.clone();
                        g.recompute_extremes();
                        e.same_bits(&Extremes {
                            min: g.min,
                            max: g.max,
                            top: g.top,
                            piece_max: g.piece_max,
                        })
                    },
                    "a builder's extremes differ from the pieces'"
                );
                f.set_extremes(e);
            }
            _ => f.recompute_extremes(),
        }
        Ok(f)
    }

    /// The function's domain.
    pub fn domain(&self) -> &Domain {
        &self.domain
    }

    /// The number of dimensions.
    pub fn dim(&self) -> usize {
        self.domain.len()
    }

    /// The number of pieces.
    pub fn len(&self) -> usize {
        self.coefs.len() / (self.dim() + 1)
    }

    /// `true` when there are no pieces.
    pub fn is_empty(&self) -> bool {
        self.coefs.is_empty()
    }

    /// Piece `i`.
    #[inline]
    pub fn piece(&self, i: usize) -> PieceRef<'_> {
        piece_at(&self.bounds, &self.coefs, self.dim(), i)
    }

    /// All pieces in order.
    pub fn pieces(&self) -> impl ExactSizeIterator<Item = PieceRef<'_>> + '_ {
        (0..self.len()).map(|i| self.piece(i))
    }

    /// The grid over the pieces (built at the first call).
    pub fn grid(&self) -> &Grid {
        self.grid.get_or_init(|| {
            // A function has at most `MAX_DIMS` dimensions (checked at construction).
            let mut points = [0u32; MAX_DIMS];
            for (p, d) in points.iter_mut().zip(self.domain.dims()) {
                *p = d.points();
            }
            Grid::build(
                &points[..self.dim()],
                &self.bounds,
                &self.coefs,
                &self.piece_max,
            )
        })
    }

    /// Builds the grid if it is not built yet: called before the values change, so the
    /// grid starts from the pieces it would have been built from at construction.
    fn ensure_grid(&mut self) {
        self.grid();
    }

    /// The priority weight.
    pub fn pwt(&self) -> f64 {
        self.pwt
    }

    /// Sets the priority weight; negative values are ignored, as in the reference.
    pub fn set_pwt(&mut self, pwt: f64) {
        if pwt >= 0.0 {
            self.pwt = pwt;
        }
    }

    /// A free-form description (the producing behaviour, usually).
    pub fn context(&self) -> &str {
        &self.context
    }

    /// Sets the context string.
    pub fn set_context(&mut self, context: impl Into<String>) {
        self.context = context.into();
    }

    /// The index of the piece that holds point `p`, if any (of a function whose pieces
    /// overlap, the lowest such index). A small function whose grid is not built yet is
    /// scanned piece by piece; otherwise the lookup goes through the grid. Both give
    /// the same answer.
    pub fn piece_index_at(&self, p: &[u32]) -> Option<usize> {
        if p.len() != self.dim() {
            return None;
        }
        if self.grid.get().is_none() && self.len() <= SCAN_MAX_PIECES {
            return (0..self.len()).find(|&i| self.piece(i).contains(p));
        }
        let g = self.grid();
        g.cell_members(g.cell_of(p))
            .iter()
            .map(|&i| i as usize)
            .filter(|&i| self.piece(i).contains(p))
            .min()
    }

    /// The value at integer point `p`, or `None` if no piece holds it.
    pub fn eval(&self, p: &[u32]) -> Option<f64> {
        self.piece_index_at(p).map(|i| self.piece(i).eval(p))
    }

    /// The exact maximum over the index box `lo..=hi`, or `None` if no piece meets it.
    pub fn max_over(&self, lo: &[u32], hi: &[u32]) -> Option<f64> {
        let dim = self.dim();
        if lo.len() != dim || hi.len() != dim {
            return None;
        }
        let mut clo = [0u32; MAX_DIMS];
        let mut chi = [0u32; MAX_DIMS];
        let grid = self.grid();
        grid.cell_span(lo, hi, &mut clo[..dim], &mut chi[..dim]);
        let mut best: Option<f64> = None;
        grid.for_each_cell(&clo[..dim], &chi[..dim], |c| {
            if best.is_some_and(|b| grid.cell_max(c) <= b) {
                return;
            }
            for &i in grid.cell_members(c) {
                if let Some(v) = self.piece(i as usize).max_within(lo, hi) {
                    best = Some(best.map_or(v, |b: f64| b.max(v)));
                }
            }
        });
        best
    }

    /// The smallest value over all pieces (the reference's `getMinWT`; 0 if empty).
    pub fn min_wt(&self) -> f64 {
        self.min
    }

    /// The largest value over all pieces (the reference's `getMaxWT`; 0 if empty).
    pub fn max_wt(&self) -> f64 {
        self.max
    }

    /// The index of the first piece whose maximum is [`max_wt`](Self::max_wt)
    /// (0 if empty); its [`PieceRef::max_pt`] is an argmax of the function.
    pub fn top_piece(&self) -> usize {
        self.top
    }

    /// Piece `i`'s maximum over its own box (cached).
    #[inline]
    pub fn piece_max(&self, i: usize) -> f64 {
        self.piece_max[i]
    }

    /// Refreshes the cached extremes after the coefficients changed.
    fn recompute_extremes(&mut self) {
        let mut e = Extremes::start(std::mem::take(&mut self.piece_max));
        for p in self.pieces() {
            e.add(p.min_val(), p.max_val());
        }
        self.set_extremes(e);
    }

    /// Installs accumulated extremes (an empty function's are 0).
    fn set_extremes(&mut self, e: Extremes) {
        let (mut min, mut max) = (e.min, e.max);
        if e.piece_max.is_empty() {
            (min, max) = (0.0, 0.0);
        }
        (self.min, self.max, self.top) = (min, max, e.top);
        self.piece_max = e.piece_max;
    }

    /// Multiplies every slope and intercept by `k` (the reference's `applyWeight`).
    pub fn apply_weight(&mut self, k: f64) {
        self.ensure_grid();
        for c in &mut self.coefs {
            *c *= k;
        }
        if k >= 0.0 {
            if let Some(g) = self.grid.get_mut() {
                g.transform(0.0, k);
            }
        } else {
            self.refresh_grid();
        }
        self.recompute_extremes();
    }

    /// Adds `v` to every intercept.
    pub fn add_constant(&mut self, v: f64) {
        self.ensure_grid();
        let dim = self.dim();
        for i in 0..self.len() {
            self.coefs[i * (dim + 1) + dim] += v;
        }
        if let Some(g) = self.grid.get_mut() {
            g.transform(v, 1.0);
        }
        self.recompute_extremes();
    }

    /// Shifts and scales the function so it spans `[base·k, base·k + range]` where
    /// `k = range / (max − min)`; does nothing for a flat function (spec §1.3).
    pub fn normalize(&mut self, base: f64, range: f64) {
        let lo = self.min_wt();
        let hi = self.max_wt();
        if hi - lo <= 0.0 {
            return;
        }
        let k = range / (hi - lo);
        self.ensure_grid();
        let dim = self.dim();
        for i in 0..self.len() {
            self.coefs[i * (dim + 1) + dim] += base - lo;
        }
        for c in &mut self.coefs {
            *c *= k;
        }
        if k >= 0.0 {
            if let Some(g) = self.grid.get_mut() {
                g.transform(base - lo, k);
            }
        } else {
            self.refresh_grid();
        }
        self.recompute_extremes();
    }

    fn refresh_grid(&mut self) {
        let dim = self.dim();
        self.ensure_grid();
        let (bounds, coefs) = (&self.bounds, &self.coefs);
        if let Some(g) = self.grid.get_mut() {
            g.refresh(|i| piece_at(bounds, coefs, dim, i));
        }
    }

    /// `false` if any coefficient is NaN (the reference's `freeOfNan`).
    pub fn is_free_of_nan(&self) -> bool {
        !self.coefs.iter().any(|c| c.is_nan())
    }

    /// Re-expresses the function over a larger domain that contains its dimensions
    /// (with equal ranges); new dimensions are full-range with zero slope.
    pub fn expand(&self, to: &Domain) -> Result<IvpFunction, IvpError> {
        let map = self.dim_map(to)?;
        let dim = to.len();
        let pieces = self.pieces().map(|p| {
            let mut lo = vec![0u32; dim];
            let mut hi: Vec<u32> = to.dims().iter().map(|d| d.max_index()).collect();
            let mut slopes = vec![0.0; dim];
            for (fd, &pd) in map.iter().enumerate() {
                lo[pd] = p.lo[fd];
                hi[pd] = p.hi[fd];
                slopes[pd] = p.slopes[fd];
            }
            Piece::new(lo, hi, slopes, p.intercept)
        });
        let mut f = IvpFunction::new(to.clone(), pieces.collect::<Vec<_>>())?;
        f.pwt = self.pwt;
        f.context = self.context.clone();
        Ok(f)
    }

    /// For each of this function's dimensions, its position in `to`; fails if one is
    /// missing or differs in range or resolution.
    pub fn dim_map(&self, to: &Domain) -> Result<Vec<usize>, IvpError> {
        self.domain
            .dims()
            .iter()
            .map(|d| match to.index(d.name()) {
                Some(i) if to.dim(i) == d => Ok(i),
                Some(_) => Err(IvpError::DomainMismatch(d.name().to_string())),
                None => Err(IvpError::UnknownDimension(d.name().to_string())),
            })
            .collect()
    }

    /// Checks by brute force that every point of the domain lies in exactly one piece
    /// (the reference's `PDMap::valid`). Meant for tests: the cost is the domain size
    /// times the pieces per cell.
    pub fn check_partition(&self) -> Result<(), IvpError> {
        let dim = self.dim();
        let maxes: Vec<u32> = self.domain.dims().iter().map(|d| d.max_index()).collect();
        let mut p = vec![0u32; dim];
        let grid = self.grid();
        loop {
            let c = grid.cell_of(&p);
            let holders = grid
                .cell_members(c)
                .iter()
                .filter(|&&i| self.piece(i as usize).contains(&p))
                .count();
            if holders != 1 {
                return Err(IvpError::NotAPartition {
                    point: p.clone(),
                    holders,
                });
            }
            let mut d = dim;
            loop {
                if d == 0 {
                    return Ok(());
                }
                d -= 1;
                if p[d] < maxes[d] {
                    p[d] += 1;
                    break;
                }
                p[d] = 0;
            }
        }
    }
}

impl PartialEq for IvpFunction {
    fn eq(&self, other: &Self) -> bool {
        // The grid is a function of the pieces (and of the value changes applied since
        // construction, which the coefficients reflect): not compared.
        self.domain == other.domain
            && self.bounds == other.bounds
            && self.coefs == other.coefs
            && self.pwt == other.pwt
            && self.context == other.context
            && self.min == other.min
            && self.max == other.max
            && self.top == other.top
            && self.piece_max == other.piece_max
    }
}

#[inline]
fn piece_at<'a>(bounds: &'a [u32], coefs: &'a [f64], dim: usize, i: usize) -> PieceRef<'a> {
    let b = &bounds[i * 2 * dim..(i + 1) * 2 * dim];
    let c = &coefs[i * (dim + 1)..(i + 1) * (dim + 1)];
    PieceRef {
        lo: &b[..dim],
        hi: &b[dim..],
        slopes: &c[..dim],
        intercept: c[dim],
    }
}

impl fmt::Display for IvpFunction {
    /// A readable listing: domain, weight, then one line per piece with its box in
    /// native values and its linear function in index units.
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        writeln!(
            f,
            "IvP function over {} with {} pieces, pwt {}{}",
            self.domain,
            self.len(),
            self.pwt,
            if self.context.is_empty() {
                String::new()
            } else {
                format!(" ({})", self.context)
            }
        )?;
        for (i, p) in self.pieces().enumerate() {
            write!(f, "  [{i}]")?;
            for (d, dim) in self.domain.dims().iter().enumerate() {
                write!(
                    f,
                    " {}=[{}..{}]",
                    dim.name(),
                    dim.value(p.lo[d]),
                    dim.value(p.hi[d])
                )?;
            }
            write!(f, " y =")?;
            for (d, dim) in self.domain.dims().iter().enumerate() {
                write!(f, " {:+}·{}", p.slopes[d], dim.name())?;
            }
            writeln!(
                f,
                " {:+}  (max {})",
                p.intercept,
                box_extreme(p.slopes, p.intercept, p.lo, p.hi, true)
            )?;
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn course_speed() -> Domain {
        "course:0:359:360 speed:0:4:41".parse().unwrap()
    }

    fn tent() -> IvpFunction {
        let d: Domain = "x:0:9:10".parse().unwrap();
        IvpFunction::new(
            d,
            vec![
                Piece::new(vec![0], vec![4], vec![2.0], 0.0),
                Piece::new(vec![5], vec![9], vec![-2.0], 18.0),
            ],
        )
        .unwrap()
    }

    #[test]
    fn evaluates_and_bounds() {
        let f = tent();
        f.check_partition().unwrap();
        assert_eq!(f.eval(&[3]), Some(6.0));
        assert_eq!(f.eval(&[5]), Some(8.0));
        assert_eq!(f.eval(&[10]), None);
        assert_eq!(f.max_wt(), 8.0);
        assert_eq!(f.min_wt(), 0.0);
        assert_eq!(f.max_over(&[6], &[9]), Some(6.0));
        assert_eq!(f.max_over(&[0], &[2]), Some(4.0));
    }

    #[test]
    fn weight_and_normalise_keep_grid_in_step() {
        let mut f = tent();
        f.normalize(0.0, 100.0);
        assert_eq!(f.max_wt(), 100.0);
        assert_eq!(f.min_wt(), 0.0);
        f.apply_weight(3.0);
        assert_eq!(f.max_over(&[0], &[9]), Some(300.0));
        f.apply_weight(-1.0);
        assert_eq!(f.max_over(&[0], &[9]), Some(0.0));
    }

    #[test]
    fn lookups_agree_with_and_without_the_grid() {
        // Overlapping pieces: the lowest index holding the point, either way.
        let d: Domain = "x:0:9:10".parse().unwrap();
        let f = IvpFunction::new(
            d,
            vec![
                Piece::constant(vec![0], vec![4], 1.0),
                Piece::constant(vec![3], vec![9], 5.0),
                Piece::constant(vec![0], vec![9], 9.0),
            ],
        )
        .unwrap();
        let scanned: Vec<Option<usize>> = (0..11).map(|x| f.piece_index_at(&[x])).collect();
        let g = f.clone();
        g.grid();
        let gridded: Vec<Option<usize>> = (0..11).map(|x| g.piece_index_at(&[x])).collect();
        assert_eq!(scanned, gridded);
        assert_eq!(scanned[3], Some(0));
        assert_eq!(scanned[7], Some(1));
        assert_eq!(scanned[10], None);
        // Equality ignores whether the grid is built.
        assert_eq!(f, g);
        // A lazily built grid after a change equals one built before it.
        let mut a = tent();
        let mut b = tent();
        b.grid();
        a.normalize(0.0, 100.0);
        b.normalize(0.0, 100.0);
        assert_eq!(a.grid(), b.grid());
    }

    #[test]
    fn rejects_bad_pieces() {
        let d: Domain = "x:0:9:10".parse().unwrap();
        assert!(
            IvpFunction::new(d.clone(), vec![Piece::constant(vec![0], vec![10], 1.0)]).is_err()
        );
        assert!(IvpFunction::new(d.clone(), vec![Piece::constant(vec![3], vec![2], 1.0)]).is_err());
        assert!(IvpFunction::new(d, vec![Piece::constant(vec![0, 0], vec![1, 1], 1.0)]).is_err());
        let gap = IvpFunction::new(
            "x:0:9:10".parse().unwrap(),
            vec![
                Piece::constant(vec![0], vec![3], 1.0),
                Piece::constant(vec![5], vec![9], 1.0),
            ],
        )
        .unwrap();
        assert!(matches!(
            gap.check_partition(),
            Err(IvpError::NotAPartition { holders: 0, .. })
        ));
    }

    #[test]
    fn names_the_first_piece_out_of_the_domain() {
        // Piece 1 fails in speed (hi past the end), piece 2 in course (lo > hi):
        // the error names piece 1, in every dimension count's form of the check.
        for extra in 0..3 {
            let mut spec = "course:0:359:360 speed:0:4:41".to_string();
            for k in 0..extra {
                spec.push_str(&format!(" x{k}:0:9:10"));
            }
            let d: Domain = spec.parse().unwrap();
            let n = d.len();
            let with = |c: (u32, u32), s: (u32, u32)| {
                let (mut lo, mut hi) = (vec![0; n], vec![0; n]);
                (lo[0], hi[0], lo[1], hi[1]) = (c.0, c.1, s.0, s.1);
                Piece::constant(lo, hi, 0.0)
            };
            let pieces = vec![
                with((0, 9), (0, 40)),
                with((0, 9), (3, 41)),
                with((5, 4), (0, 1)),
            ];
            match IvpFunction::new(d, pieces) {
                Err(IvpError::PieceOutOfDomain { piece, dim, lo, hi }) => {
                    assert_eq!((piece, dim.as_str(), lo, hi), (1, "speed", 3, 41));
                }
                other => panic!("{other:?}"),
            }
        }
    }

    #[test]
    fn expands_into_a_larger_domain() {
        let speed: Domain = "speed:0:4:41".parse().unwrap();
        let mut f =
            IvpFunction::new(speed, vec![Piece::new(vec![0], vec![40], vec![1.0], 0.0)]).unwrap();
        f.set_pwt(50.0);
        let g = f.expand(&course_speed()).unwrap();
        g.check_partition().unwrap();
        assert_eq!(g.pwt(), 50.0);
        assert_eq!(g.eval(&[123, 7]), Some(7.0));
        let other: Domain = "speed:0:5:41".parse().unwrap();
        assert!(matches!(f.expand(&other), Err(IvpError::DomainMismatch(_))));
        assert!(g.to_string().contains("speed=[0..4]"));
    }
}
