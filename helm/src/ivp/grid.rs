//! A uniform spatial grid over one function's pieces (spec §2.3).
//!
//! The grid cuts index space into equal cells and lists, per cell, the pieces that
//! overlap it together with the exact maximum of the function inside the cell. It
//! answers the two questions the solver asks many times per solve: "which pieces
//! overlap this box?" and "what is the most this function can contribute inside this
//! box?". The reference keeps a single cell for most functions, whose bound is then the
//! global maximum; here the cell size follows the average piece extent, so bounds stay
//! tight and neighbourhood lookups touch few pieces. Any bound that is at least the true
//! maximum over the query keeps the solver exact; this one is usually much closer.
//!
//! Building is on the helm's per-tick path (every fresh function gets a grid when it is
//! solved), so the build has a fast path for the common shape: when every piece lies
//! inside one cell, as in the Reflector's uniform tilings whose piece size becomes the
//! cell size, the cells are filled directly in one pass over the pieces. It builds the
//! same grid as the general fill (a proptest compares both against the build as it
//! was, kept under `cfg(test)`).

use super::piece::PieceRef;
use super::MAX_DIMS;

/// Upper limit on the number of cells of one grid.
const MAX_CELLS: u64 = 1 << 16;

/// Cells of a function, each with its overlapping pieces and its maximum value.
#[derive(Debug, Clone, PartialEq)]
pub struct Grid {
    /// Points per cell along each dimension.
    cell_size: Vec<u32>,
    /// Cell coordinate of point index `p` along `d` at `p·dim + d` (indices past a
    /// dimension's end map to its last cell).
    coord: Vec<u32>,
    /// Cells along each dimension.
    cells: Vec<u32>,
    /// Highest point index per dimension.
    max_index: Vec<u32>,
    /// Linear-index stride per dimension (last dimension fastest).
    stride: Vec<usize>,
    /// CSR offsets into `members`, one more than there are cells.
    start: Vec<u32>,
    /// Piece indices per cell, in ascending piece order.
    members: Vec<u32>,
    /// Per entry of `members`: that piece's maximum inside the cell. Within a cell the
    /// entries are sorted by it, highest first (ties: lower piece first).
    member_max: Vec<f64>,
    /// Exact maximum of the function over each cell (−∞ for an empty cell).
    cell_max: Vec<f64>,
}

impl Grid {
    /// Builds the grid for the pieces of flat `bounds` (per piece `lo[0..dim]` then
    /// `hi[0..dim]`) and `coefs` (per piece `slope[0..dim]` then the intercept) over a
    /// domain whose dimensions have `points[d]` points (`dim = points.len()`);
    /// `piece_max` holds each piece's maximum over its own box (the function's cached
    /// `piece_max`, the value `PieceRef::max_val` gives).
    ///
    /// Two ways to fill the cells, giving the same grid: when every piece lies inside
    /// a single cell (the uniform tilings the Reflector makes, whose piece size is the
    /// cell size: one piece per cell), a direct fill; otherwise the general two-pass
    /// fill over every cell each piece overlaps.
    pub(crate) fn build(points: &[u32], bounds: &[u32], coefs: &[f64], piece_max: &[f64]) -> Grid {
        // Written out for the common dimension counts, so that the loops over
        // dimensions unroll and the per-piece slices have constant lengths.
        match points.len() {
            1 => Grid::build_n::<1>(points, bounds, coefs, piece_max),
            2 => Grid::build_n::<2>(points, bounds, coefs, piece_max),
            3 => Grid::build_n::<3>(points, bounds, coefs, piece_max),
            _ => Grid::build_n::<0>(points, bounds, coefs, piece_max),
        }
    }

    /// [`build`](Self::build) for `D` dimensions (`D = 0`: any count).
    #[inline(always)]
    fn build_n<const D: usize>(
        points: &[u32],
        bounds: &[u32],
        coefs: &[f64],
        piece_max: &[f64],
    ) -> Grid {
        let dim = if D == 0 { points.len() } else { D };
        let n = coefs.len() / (dim + 1);
        let piece = |i: usize| {
            let b = &bounds[i * 2 * dim..(i + 1) * 2 * dim];
            let c = &coefs[i * (dim + 1)..(i + 1) * (dim + 1)];
            PieceRef {
                lo: &b[..dim],
                hi: &b[dim..],
                slopes: &c[..dim],
                intercept: c[dim],
            }
        };
        if dim == 0 {
            // No bounds to walk: every piece is in the one cell.
            let mut grid = Grid::layout(points, Vec::new(), n);
            grid.fill_general(n, &piece);
            return grid;
        }
        let cell_size = cell_sizes::<D>(points, &bounds[..n * 2 * dim]);
        let mut grid = Grid::layout(points, cell_size, n);
        if !grid.fill_single_cell::<D>(&bounds[..n * 2 * dim], &piece_max[..n]) {
            grid.fill_general(n, &piece);
        }
        grid
    }

    /// An empty grid (no members, every cell maximum −∞) with cells of `cell_size`,
    /// enlarged where the cell count would exceed the pieces (`n`) or [`MAX_CELLS`].
    fn layout(points: &[u32], mut cell_size: Vec<u32>, n: usize) -> Grid {
        let dim = points.len();
        let cells_along = |d: usize, cs: &[u32]| points[d].max(1).div_ceil(cs[d]);
        // No more cells than pieces: finer grids cost more to build than they save.
        let cell_cap = (n as u64).clamp(1, MAX_CELLS);
        while (0..dim)
            .map(|d| u64::from(cells_along(d, &cell_size)))
            .product::<u64>()
            > cell_cap
        {
            // Double the cells of the dimension that has the most.
            let d = (0..dim)
                .max_by_key(|&d| cells_along(d, &cell_size))
                .unwrap_or(0);
            cell_size[d] = (cell_size[d] * 2).min(points[d].max(1));
        }
        let cells: Vec<u32> = (0..dim).map(|d| cells_along(d, &cell_size)).collect();
        // Cell coordinate of every point index (interleaved by dimension), so lookups
        // need no division.
        let longest = points.iter().copied().max().unwrap_or(1).max(1) as usize;
        let mut coord = vec![0u32; longest * dim];
        for d in 0..dim {
            // Cell by cell instead of dividing at every point: point `p` of the
            // dimension is in cell `p / size`, and indices past its end (up to the
            // longest dimension's) are in its last cell.
            let (pts, size) = (points[d].max(1) as usize, cell_size[d] as usize);
            let mut p = 0;
            for k in 0..cells[d] {
                let end = (p + size).min(pts);
                while p < end {
                    coord[p * dim + d] = k;
                    p += 1;
                }
            }
            while p < longest {
                coord[p * dim + d] = cells[d] - 1;
                p += 1;
            }
        }
        let mut stride = vec![1usize; dim];
        for d in (0..dim.saturating_sub(1)).rev() {
            stride[d] = stride[d + 1] * cells[d + 1] as usize;
        }
        let total = cells.iter().map(|&c| c as usize).product::<usize>().max(1);
        let max_index: Vec<u32> = points.iter().map(|&p| p.saturating_sub(1)).collect();
        Grid {
            cell_size,
            coord,
            cells,
            max_index,
            stride,
            start: vec![0; total + 1],
            members: Vec::new(),
            member_max: Vec::new(),
            cell_max: vec![f64::NEG_INFINITY; total],
        }
    }

    /// The direct fill, for when every piece lies inside one cell; returns `false`,
    /// leaving the grid untouched, when some piece does not (or has `lo > hi`).
    ///
    /// Why it builds the general fill's grid: each piece then belongs to exactly its
    /// one cell, visited in piece order, so the members of a cell are in ascending
    /// piece order as the general fill leaves them. Its in-cell maximum is
    /// `max_within` over the cell's extent, and since the cell contains the piece
    /// (`cell lo ≤ lo`, `hi ≤ cell hi`), the clamped bounds inside `max_within` are the
    /// piece's own: its maximum over its own box, `piece_max`, which `max_val` computed
    /// by the same operations (the high end for a slope ≥ 0 or −0, the low end for a
    /// negative one; a NaN slope makes both NaN), so it is taken from there. The cell
    /// maximum takes the same `>` updates in the same
    /// order, and the same sort follows (skipped when no cell holds two pieces: a
    /// one-entry cell is already sorted).
    fn fill_single_cell<const D: usize>(&mut self, bounds: &[u32], piece_max: &[f64]) -> bool {
        let dim = if D == 0 { self.dim() } else { D };
        let total = self.cell_max.len();
        let n = piece_max.len();
        // Per piece: its cell and its maximum there (−∞ for none, which is what an
        // entry without a maximum keeps and can never raise a cell's maximum).
        let mut cell_of: Vec<(u32, f64)> = Vec::with_capacity(n);
        for (b, &v) in bounds.chunks_exact(2 * dim).zip(piece_max) {
            let (lo, hi) = b.split_at(dim);
            let mut cell = 0usize;
            for d in 0..dim {
                let (l, h) = (lo[d], hi[d]);
                // Indices past the end share the last cell without lying inside its
                // extent: those pieces take the general fill.
                if l > h || h > self.max_index[d] {
                    return false;
                }
                // Both ends are inside the domain, so inside the coordinate table.
                let k = self.coord[l as usize * dim + d];
                if self.coord[h as usize * dim + d] != k {
                    return false;
                }
                cell += k as usize * self.stride[d];
            }
            cell_of.push((cell as u32, v));
        }
        // Count into `start[c + 1]`, then accumulate: `start[c]` becomes the offset.
        let mut crowded = false;
        for &(c, _) in &cell_of {
            let slot = &mut self.start[c as usize + 1];
            *slot += 1;
            crowded |= *slot > 1;
        }
        for c in 0..total {
            self.start[c + 1] += self.start[c];
        }
        let mut members = vec![0u32; n];
        let mut member_max = vec![f64::NEG_INFINITY; n];
        // The next free slot per cell: with one piece per cell, the offset itself.
        let mut fill: Vec<u32> = if crowded {
            self.start[..total].to_vec()
        } else {
            Vec::new()
        };
        for (i, &(c, v)) in cell_of.iter().enumerate() {
            let c = c as usize;
            let at = if crowded {
                let at = fill[c];
                fill[c] += 1;
                at as usize
            } else {
                self.start[c] as usize
            };
            members[at] = i as u32;
            member_max[at] = v;
            if v > self.cell_max[c] {
                self.cell_max[c] = v;
            }
        }
        self.members = members;
        self.member_max = member_max;
        if crowded {
            self.sort_members();
        }
        true
    }

    /// The general fill: every piece is listed in every cell it overlaps.
    fn fill_general<'a>(&mut self, n: usize, piece: &impl Fn(usize) -> PieceRef<'a>) {
        let dim = self.dim();
        let total = self.cell_max.len();
        // Two passes: count, then fill, so the member list is one exact allocation.
        let mut lo = [0u32; MAX_DIMS];
        let mut hi = [0u32; MAX_DIMS];
        let mut counts = vec![0u32; total];
        for i in 0..n {
            let p = piece(i);
            self.cell_span(p.lo, p.hi, &mut lo, &mut hi);
            self.for_each_cell(&lo[..dim], &hi[..dim], |c| counts[c] += 1);
        }
        let mut acc = 0u32;
        for (start, &count) in self.start.iter_mut().zip(&counts) {
            *start = acc;
            acc += count;
        }
        self.start[total] = acc;
        let mut members = vec![0u32; acc as usize];
        let mut member_max = vec![f64::NEG_INFINITY; acc as usize];
        let mut fill: Vec<u32> = self.start[..total].to_vec();
        // The second pass also takes each piece's maximum within each of its cells.
        let mut cell_max = std::mem::take(&mut self.cell_max);
        let mut clo = [0u32; MAX_DIMS];
        let mut chi = [0u32; MAX_DIMS];
        for i in 0..n {
            let p = piece(i);
            self.cell_span(p.lo, p.hi, &mut lo, &mut hi);
            self.for_each_cell_at(&lo[..dim], &hi[..dim], |c, k| {
                let at = fill[c] as usize;
                fill[c] += 1;
                members[at] = i as u32;
                for d in 0..dim {
                    (clo[d], chi[d]) = self.cell_extent(d, k[d]);
                }
                if let Some(v) = p.max_within(&clo[..dim], &chi[..dim]) {
                    member_max[at] = v;
                    if v > cell_max[c] {
                        cell_max[c] = v;
                    }
                }
            });
        }
        self.members = members;
        self.member_max = member_max;
        self.cell_max = cell_max;
        self.sort_members();
    }

    /// Orders each cell's entries by their in-cell maximum, highest first (an
    /// insertion sort: cells hold a handful of pieces).
    fn sort_members(&mut self) {
        for c in 0..self.cell_max.len() {
            let (a, b) = (self.start[c] as usize, self.start[c + 1] as usize);
            for k in a + 1..b {
                let (m, i) = (self.member_max[k], self.members[k]);
                let mut at = k;
                while at > a && self.member_max[at - 1] < m {
                    self.member_max[at] = self.member_max[at - 1];
                    self.members[at] = self.members[at - 1];
                    at -= 1;
                }
                self.member_max[at] = m;
                self.members[at] = i;
            }
        }
    }

    /// Recomputes every cell's maximum from the pieces (after the pieces changed).
    pub(crate) fn refresh<'a>(&mut self, piece: impl Fn(usize) -> PieceRef<'a>) {
        let dim = self.cells.len();
        let total = self.cell_max.len();
        let mut clo = [0u32; MAX_DIMS];
        let mut chi = [0u32; MAX_DIMS];
        for c in 0..total {
            self.cell_bounds(c, &mut clo[..dim], &mut chi[..dim]);
            let mut m = f64::NEG_INFINITY;
            for k in self.start[c] as usize..self.start[c + 1] as usize {
                let i = self.members[k] as usize;
                let v = piece(i)
                    .max_within(&clo[..dim], &chi[..dim])
                    .unwrap_or(f64::NEG_INFINITY);
                self.member_max[k] = v;
                m = m.max(v);
            }
            self.cell_max[c] = m;
        }
        self.sort_members();
    }

    /// Applies `v ↦ (v + shift)·scale` to every cell maximum, for `scale ≥ 0`.
    pub(crate) fn transform(&mut self, shift: f64, scale: f64) {
        debug_assert!(scale >= 0.0);
        for m in self.cell_max.iter_mut().chain(self.member_max.iter_mut()) {
            if m.is_finite() {
                *m = (*m + shift) * scale;
            }
        }
    }

    /// `true` when `other` cuts the same index space into the same cells, so a cell
    /// index means the same box in both.
    pub fn same_layout(&self, other: &Grid) -> bool {
        self.cell_size == other.cell_size
            && self.cells == other.cells
            && self.max_index == other.max_index
    }

    /// The number of dimensions.
    pub fn dim(&self) -> usize {
        self.cells.len()
    }

    /// The number of cells.
    pub fn cell_count(&self) -> usize {
        self.cell_max.len()
    }

    /// Cells along each dimension.
    pub fn cells(&self) -> &[u32] {
        &self.cells
    }

    /// Points per cell along each dimension.
    pub fn cell_size(&self) -> &[u32] {
        &self.cell_size
    }

    /// The pieces overlapping cell `c`, highest in-cell maximum first.
    #[inline]
    pub fn cell_members(&self, c: usize) -> &[u32] {
        &self.members[self.start[c] as usize..self.start[c + 1] as usize]
    }

    /// The in-cell maxima of cell `c`'s pieces, in the order of
    /// [`cell_members`](Self::cell_members) (descending).
    #[inline]
    pub fn cell_member_max(&self, c: usize) -> &[f64] {
        &self.member_max[self.start[c] as usize..self.start[c + 1] as usize]
    }

    /// The exact maximum of the function inside cell `c`.
    #[inline]
    pub fn cell_max(&self, c: usize) -> f64 {
        self.cell_max[c]
    }

    /// The linear index of the cell with coordinates `k`.
    #[inline]
    pub(crate) fn cell_index(&self, k: &[u32]) -> usize {
        k.iter()
            .zip(&self.stride)
            .map(|(&k, &s)| k as usize * s)
            .sum()
    }

    /// The linear index of the cell holding point `p`.
    #[inline]
    pub fn cell_of(&self, p: &[u32]) -> usize {
        (0..self.dim())
            .map(|d| self.coord_of(d, p[d]) as usize * self.stride[d])
            .sum()
    }

    /// The cell coordinate range covering the index box `qlo..=qhi`.
    #[inline]
    pub(crate) fn cell_span(&self, qlo: &[u32], qhi: &[u32], lo: &mut [u32], hi: &mut [u32]) {
        for d in 0..self.dim() {
            lo[d] = self.coord_of(d, qlo[d]);
            hi[d] = self.coord_of(d, qhi[d]);
        }
    }

    /// The cell coordinate along `d` of point index `p` (clamped to the domain).
    #[inline]
    pub(crate) fn coord_of(&self, d: usize, p: u32) -> u32 {
        let dim = self.cells.len();
        match self.coord.get(p as usize * dim + d) {
            Some(&c) => c,
            None => self.cells[d] - 1,
        }
    }

    /// The range of cell coordinates along `d` whose cells lie wholly inside
    /// `qlo..=qhi`; empty (`lo > hi`) when there is none.
    #[inline]
    pub(crate) fn inner_cells(&self, d: usize, qlo: u32, qhi: u32) -> (u32, u32) {
        let cs = self.cell_size[d];
        let c = self.coord_of(d, qlo);
        let first = if c * cs < qlo { c + 1 } else { c };
        // The last cell may be short: it is inside when the query reaches the top.
        let last = if qhi >= self.max_index[d] {
            self.coord_of(d, self.max_index[d])
        } else {
            match self.coord_of(d, qhi + 1) {
                0 => return (1, 0),
                n => n - 1,
            }
        };
        (first, last)
    }

    /// The point range of cell coordinate `k` along `d`.
    #[inline]
    pub(crate) fn cell_extent(&self, d: usize, k: u32) -> (u32, u32) {
        let lo = k * self.cell_size[d];
        (lo, (lo + self.cell_size[d] - 1).min(self.max_index[d]))
    }

    /// The point bounds of cell `c`.
    pub(crate) fn cell_bounds(&self, c: usize, lo: &mut [u32], hi: &mut [u32]) {
        let mut rest = c;
        for d in 0..self.dim() {
            let k = (rest / self.stride[d]) as u32;
            rest %= self.stride[d];
            lo[d] = k * self.cell_size[d];
            hi[d] = (lo[d] + self.cell_size[d] - 1).min(self.max_index[d]);
        }
    }

    /// Calls `f(linear index)` for every cell in the coordinate box `lo..=hi`
    /// (last dimension fastest).
    #[inline]
    pub(crate) fn for_each_cell(&self, lo: &[u32], hi: &[u32], mut f: impl FnMut(usize)) {
        self.for_each_cell_at(lo, hi, |c, _| f(c));
    }

    /// [`for_each_cell_at`](Self::for_each_cell_at) for a grid whose dimension count
    /// `F` the caller knows at compile time (`F = MAX_DIMS`: any count). The same cells
    /// in the same order; for `F = 2` the course × speed loop alone is compiled, so `f`
    /// has a single call site and can be inlined into it.
    #[inline(always)]
    pub(crate) fn for_each_cell_in<const F: usize>(
        &self,
        lo: &[u32],
        hi: &[u32],
        mut f: impl FnMut(usize, &[u32]),
    ) {
        if F == 2 {
            let (s0, s1) = (self.stride[0], self.stride[1]);
            for k0 in lo[0]..=hi[0] {
                for k1 in lo[1]..=hi[1] {
                    f(k0 as usize * s0 + k1 as usize * s1, &[k0, k1]);
                }
            }
        } else {
            self.for_each_cell_at(lo, hi, f);
        }
    }

    /// Like [`for_each_cell`](Self::for_each_cell), also passing the cell's coordinates.
    #[inline]
    pub(crate) fn for_each_cell_at(
        &self,
        lo: &[u32],
        hi: &[u32],
        mut f: impl FnMut(usize, &[u32]),
    ) {
        let dim = self.dim();
        if dim == 0 {
            f(0, &[]);
            return;
        }
        if dim == 2 {
            // The course × speed case, written out: the same cells in the same order
            // (last dimension fastest) without the odometer below, whose copy of a
            // run-time-length slice costs a `memmove` call per piece.
            let (s0, s1) = (self.stride[0], self.stride[1]);
            for k0 in lo[0]..=hi[0] {
                for k1 in lo[1]..=hi[1] {
                    f(k0 as usize * s0 + k1 as usize * s1, &[k0, k1]);
                }
            }
            return;
        }
        let mut k = [0u32; MAX_DIMS];
        k[..dim].copy_from_slice(lo);
        loop {
            let c: usize = (0..dim).map(|d| k[d] as usize * self.stride[d]).sum();
            f(c, &k[..dim]);
            let mut d = dim;
            loop {
                if d == 0 {
                    return;
                }
                d -= 1;
                if k[d] < hi[d] {
                    k[d] += 1;
                    break;
                }
                k[d] = lo[d];
            }
        }
    }
}

/// Cell edge per dimension for `n` pieces: the most common piece extent when at least
/// half the pieces share it (uniform tilings then get one piece per cell), otherwise
/// the mean extent (before [`Grid::layout`] enlarges cells where there are too many).
///
/// A strict majority extent (found by a majority vote, then counted) is the most
/// common one whatever the tie rule, so that case needs no table; any other case
/// counts every extent in a table, and picks the smaller of tied extents. Every
/// dimension is voted and counted in the same two passes over the pieces.
fn cell_sizes<const D: usize>(points: &[u32], bounds: &[u32]) -> Vec<u32> {
    let dim = if D == 0 { points.len() } else { D };
    let n = bounds.len() / (2 * dim);
    let top = |d: usize| points[d].max(1);
    if n == 0 {
        return (0..dim).map(top).collect();
    }
    // Extents are at most `points[d]`.
    let extent = |b: &[u32], d: usize| (b[dim + d] - b[d] + 1).min(top(d));
    // Boyer–Moore vote: per dimension, the only extent that can hold a strict majority.
    let mut cand = [0u32; MAX_DIMS];
    let mut votes = [0usize; MAX_DIMS];
    for b in bounds.chunks_exact(2 * dim) {
        for d in 0..dim {
            let e = extent(b, d);
            if votes[d] == 0 {
                cand[d] = e;
            }
            votes[d] = if e == cand[d] {
                votes[d] + 1
            } else {
                votes[d] - 1
            };
        }
    }
    let mut held = [0usize; MAX_DIMS];
    for b in bounds.chunks_exact(2 * dim) {
        for d in 0..dim {
            held[d] += usize::from(extent(b, d) == cand[d]);
        }
    }
    (0..dim)
        .map(|d| {
            if 2 * held[d] > n {
                return cand[d].clamp(1, top(d));
            }
            let mut count = vec![0u32; top(d) as usize + 1];
            let mut total = 0u64;
            for b in bounds.chunks_exact(2 * dim) {
                let e = extent(b, d);
                count[e as usize] += 1;
                total += u64::from(e);
            }
            let mean = total as f64 / n as f64;
            // The most common extent; the smaller one on a tie.
            let (mode, best) = count
                .iter()
                .enumerate()
                .max_by_key(|&(e, &c)| (c, std::cmp::Reverse(e)))
                .map(|(e, &c)| (e as u32, c as usize))
                .unwrap_or((1, 0));
            let size = if 2 * best >= n {
                mode
            } else {
                mean.round() as u32
            };
            size.clamp(1, top(d))
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::ivp::Piece;
    use proptest::prelude::*;

    /// The build before the single-cell fill and the majority vote (kept verbatim
    /// as the reference the new build must equal).
    fn build_reference<'a>(
        points: &[u32],
        n: usize,
        piece: impl Fn(usize) -> PieceRef<'a>,
    ) -> Grid {
        let dim = points.len();
        // Cell edge per dimension: the most common piece extent when at least half the
        // pieces share it (uniform tilings then get one piece per cell), otherwise the
        // mean extent; then doubled where the cell count would be excessive.
        let mut cell_size: Vec<u32> = (0..dim)
            .map(|d| {
                if n == 0 {
                    return points[d].max(1);
                }
                // Extents are at most `points[d]`: count them in a table.
                let mut count = vec![0u32; points[d].max(1) as usize + 1];
                let mut total = 0u64;
                for i in 0..n {
                    let p = piece(i);
                    let e = (p.hi[d] - p.lo[d] + 1).min(points[d].max(1));
                    count[e as usize] += 1;
                    total += u64::from(e);
                }
                let mean = total as f64 / n as f64;
                // The most common extent; the smaller one on a tie.
                let (mode, best) = count
                    .iter()
                    .enumerate()
                    .max_by_key(|&(e, &c)| (c, std::cmp::Reverse(e)))
                    .map(|(e, &c)| (e as u32, c as usize))
                    .unwrap_or((1, 0));
                let size = if 2 * best >= n {
                    mode
                } else {
                    mean.round() as u32
                };
                size.clamp(1, points[d].max(1))
            })
            .collect();
        let cells_along = |d: usize, cs: &[u32]| points[d].max(1).div_ceil(cs[d]);
        // No more cells than pieces: finer grids cost more to build than they save.
        let cell_cap = (n as u64).clamp(1, MAX_CELLS);
        while (0..dim)
            .map(|d| u64::from(cells_along(d, &cell_size)))
            .product::<u64>()
            > cell_cap
        {
            // Double the cells of the dimension that has the most.
            let d = (0..dim)
                .max_by_key(|&d| cells_along(d, &cell_size))
                .unwrap_or(0);
            cell_size[d] = (cell_size[d] * 2).min(points[d].max(1));
        }
        let cells: Vec<u32> = (0..dim).map(|d| cells_along(d, &cell_size)).collect();
        // Cell coordinate of every point index (interleaved by dimension), so lookups
        // need no division.
        let longest = points.iter().copied().max().unwrap_or(1).max(1) as usize;
        let mut coord = vec![0u32; longest * dim];
        for d in 0..dim {
            // Cell by cell instead of dividing at every point: point `p` of the
            // dimension is in cell `p / size`, and indices past its end (up to the
            // longest dimension's) are in its last cell.
            let (pts, size) = (points[d].max(1) as usize, cell_size[d] as usize);
            let mut p = 0;
            for k in 0..cells[d] {
                let end = (p + size).min(pts);
                while p < end {
                    coord[p * dim + d] = k;
                    p += 1;
                }
            }
            while p < longest {
                coord[p * dim + d] = cells[d] - 1;
                p += 1;
            }
        }
        let mut stride = vec![1usize; dim];
        for d in (0..dim.saturating_sub(1)).rev() {
            stride[d] = stride[d + 1] * cells[d + 1] as usize;
        }
        let total = cells.iter().map(|&c| c as usize).product::<usize>().max(1);
        let max_index: Vec<u32> = points.iter().map(|&p| p.saturating_sub(1)).collect();
        let mut grid = Grid {
            cell_size,
            coord,
            cells,
            max_index,
            stride,
            start: vec![0; total + 1],
            members: Vec::new(),
            member_max: Vec::new(),
            cell_max: vec![f64::NEG_INFINITY; total],
        };
        // Two passes: count, then fill, so the member list is one exact allocation.
        let mut lo = [0u32; MAX_DIMS];
        let mut hi = [0u32; MAX_DIMS];
        let mut counts = vec![0u32; total];
        for i in 0..n {
            let p = piece(i);
            grid.cell_span(p.lo, p.hi, &mut lo, &mut hi);
            grid.for_each_cell(&lo[..dim], &hi[..dim], |c| counts[c] += 1);
        }
        let mut acc = 0u32;
        for (start, &count) in grid.start.iter_mut().zip(&counts) {
            *start = acc;
            acc += count;
        }
        grid.start[total] = acc;
        let mut members = vec![0u32; acc as usize];
        let mut member_max = vec![f64::NEG_INFINITY; acc as usize];
        let mut fill: Vec<u32> = grid.start[..total].to_vec();
        // The second pass also takes each piece's maximum within each of its cells.
        let mut cell_max = std::mem::take(&mut grid.cell_max);
        let mut clo = [0u32; MAX_DIMS];
        let mut chi = [0u32; MAX_DIMS];
        for i in 0..n {
            let p = piece(i);
            grid.cell_span(p.lo, p.hi, &mut lo, &mut hi);
            grid.for_each_cell_at(&lo[..dim], &hi[..dim], |c, k| {
                let at = fill[c] as usize;
                fill[c] += 1;
                members[at] = i as u32;
                for d in 0..dim {
                    (clo[d], chi[d]) = grid.cell_extent(d, k[d]);
                }
                if let Some(v) = p.max_within(&clo[..dim], &chi[..dim]) {
                    member_max[at] = v;
                    if v > cell_max[c] {
                        cell_max[c] = v;
                    }
                }
            });
        }
        grid.members = members;
        grid.member_max = member_max;
        grid.cell_max = cell_max;
        grid.sort_members();
        grid
    }

    /// Builds both grids over `pieces` and checks they are equal.
    fn same_grid(points: &[u32], pieces: &[Piece]) -> Result<(), TestCaseError> {
        let (mut bounds, mut coefs) = (Vec::new(), Vec::new());
        for p in pieces {
            bounds.extend(p.lo.iter().chain(&p.hi));
            coefs.extend(p.slopes.iter().chain([&p.intercept]));
        }
        let piece_max: Vec<f64> = pieces.iter().map(|p| p.as_ref().max_val()).collect();
        let new = Grid::build(points, &bounds, &coefs, &piece_max);
        let old = build_reference(points, pieces.len(), |i| pieces[i].as_ref());
        prop_assert_eq!(new, old);
        Ok(())
    }

    /// A piece over `lo..=hi` with a linear function from small integers (so values
    /// tie often, which exercises the sort's tie rule).
    fn piece(lo: Vec<u32>, hi: Vec<u32>, coefs: &[(i8, i8)], at: usize) -> Piece {
        let (s, c) = coefs[at % coefs.len()];
        let slopes = (0..lo.len())
            .map(|d| f64::from(s) * 0.5 * (d as f64 + 1.0))
            .collect();
        Piece::new(lo, hi, slopes, f64::from(c))
    }

    /// Tiles of `size` over `points` per dimension (the last tile of a dimension may
    /// be short), in the order given by `perm`.
    fn tiling(points: &[u32], size: &[u32], coefs: &[(i8, i8)], perm: u64) -> Vec<Piece> {
        let mut starts: Vec<Vec<u32>> = vec![vec![]];
        for (d, &p) in points.iter().enumerate() {
            let s = size[d].clamp(1, p);
            starts = starts
                .into_iter()
                .flat_map(|pre| {
                    (0..p).step_by(s as usize).map(move |x| {
                        let mut v = pre.clone();
                        v.push(x);
                        v
                    })
                })
                .collect();
        }
        let mut out: Vec<Piece> = starts
            .into_iter()
            .enumerate()
            .map(|(i, lo)| {
                let hi = lo
                    .iter()
                    .enumerate()
                    .map(|(d, &l)| (l + size[d].clamp(1, points[d]) - 1).min(points[d] - 1))
                    .collect();
                piece(lo, hi, coefs, i)
            })
            .collect();
        // A seeded shuffle: pieces need not come in cell order.
        let mut x = perm;
        for i in (1..out.len()).rev() {
            x = x
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            out.swap(i, (x >> 33) as usize % (i + 1));
        }
        out
    }

    #[test]
    fn default_layout_is_one_piece_per_cell() {
        // course 360 × speed 21 in 3 × 3 pieces: the Reflector's default 840 pieces.
        let pieces = tiling(&[360, 21], &[3, 3], &[(1, 2), (-1, 5), (0, 0)], 0);
        let f = crate::ivp::IvpFunction::new(
            "course:0:359:360 speed:0:4:21".parse().unwrap(),
            pieces.clone(),
        )
        .unwrap();
        let g = f.grid();
        assert_eq!((g.cells(), g.cell_size()), (&[120, 7][..], &[3, 3][..]));
        assert!((0..g.cell_count()).all(|c| g.cell_members(c).len() == 1));
        same_grid(&[360, 21], &pieces).unwrap();
    }

    proptest! {
        #[test]
        fn uniform_tilings_build_the_reference_grid(
            shape in proptest::prop_oneof![
                proptest::collection::vec((1u32..40, 1u32..12), 1..4),
                // Four or five dimensions: the build for any dimension count.
                proptest::collection::vec((1u32..8, 1u32..4), 4..6),
            ],
            coefs in proptest::collection::vec((-3i8..4, -5i8..6), 1..6),
            perm in any::<u64>(),
        ) {
            let points: Vec<u32> = shape.iter().map(|s| s.0).collect();
            let size: Vec<u32> = shape.iter().map(|s| s.1).collect();
            same_grid(&points, &tiling(&points, &size, &coefs, perm))?;
        }

        #[test]
        fn uneven_tilings_build_the_reference_grid(
            cuts in proptest::collection::vec((1u32..40, proptest::collection::vec(1u32..40, 0..6)), 1..4),
            coefs in proptest::collection::vec((-3i8..4, -5i8..6), 1..6),
            perm in any::<u64>(),
        ) {
            // A product partition with cuts at random places per dimension.
            let points: Vec<u32> = cuts.iter().map(|c| c.0).collect();
            let mut ranges: Vec<Vec<(u32, u32)>> = Vec::new();
            for (p, at) in &cuts {
                let mut at: Vec<u32> = at.iter().map(|&a| a % p).filter(|&a| a > 0).collect();
                at.sort_unstable();
                at.dedup();
                let mut r = Vec::new();
                let mut from = 0;
                for &a in at.iter().chain(std::iter::once(p)) {
                    r.push((from, a - 1));
                    from = a;
                }
                ranges.push(r);
            }
            let mut boxes: Vec<(Vec<u32>, Vec<u32>)> = vec![(vec![], vec![])];
            for r in &ranges {
                boxes = boxes
                    .into_iter()
                    .flat_map(|(l, h)| {
                        r.iter().map(move |&(a, b)| {
                            let (mut l, mut h) = (l.clone(), h.clone());
                            l.push(a);
                            h.push(b);
                            (l, h)
                        })
                    })
                    .collect();
            }
            let mut pieces: Vec<Piece> = boxes
                .into_iter()
                .enumerate()
                .map(|(i, (l, h))| piece(l, h, &coefs, i))
                .collect();
            let mut x = perm;
            for i in (1..pieces.len()).rev() {
                x = x.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
                pieces.swap(i, (x >> 33) as usize % (i + 1));
            }
            same_grid(&points, &pieces)?;
        }

        #[test]
        fn overlapping_boxes_build_the_reference_grid(
            points in proptest::collection::vec(1u32..30, 1..6),
            raw in proptest::collection::vec(proptest::collection::vec((any::<u32>(), any::<u32>()), 5), 0..40),
            coefs in proptest::collection::vec((-3i8..4, -5i8..6), 1..6),
            small in any::<bool>(),
        ) {
            // Arbitrary boxes (overlaps, gaps, pieces spanning cells); with `small`,
            // boxes of at most 3 points per dimension, so many fit in one cell.
            let pieces: Vec<Piece> = raw
                .iter()
                .enumerate()
                .map(|(i, r)| {
                    let (lo, hi) = points
                        .iter()
                        .zip(r)
                        .map(|(&p, &(a, b))| {
                            let l = a % p;
                            let h = if small { (l + b % 3).min(p - 1) } else { l.max(b % p) };
                            (l, h)
                        })
                        .unzip();
                    piece(lo, hi, &coefs, i)
                })
                .collect();
            same_grid(&points, &pieces)?;
        }
    }
}
