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

use super::piece::PieceRef;
use super::MAX_DIMS;

/// Upper limit on the number of cells of one grid.
const MAX_CELLS: u64 = 1 << 16;

/// Cells of a function, each with its overlapping pieces and its maximum value.
#[derive(Debug, Clone, PartialEq)]
pub struct Grid {
    /// Points per cell along each dimension.
    cell_size: Vec<u32>,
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
    /// Exact maximum of the function over each cell (−∞ for an empty cell).
    cell_max: Vec<f64>,
}

impl Grid {
    /// Builds the grid for `n` pieces given by `piece(i)` over a domain whose
    /// dimensions have `points[d]` points.
    pub(crate) fn build<'a>(
        points: &[u32],
        n: usize,
        piece: impl Fn(usize) -> PieceRef<'a>,
    ) -> Grid {
        let dim = points.len();
        // Cell edge = the mean piece extent per dimension, then doubled where the
        // cell count would be excessive.
        let mut cell_size: Vec<u32> = (0..dim)
            .map(|d| {
                if n == 0 {
                    return points[d].max(1);
                }
                let total: u64 = (0..n)
                    .map(|i| {
                        let p = piece(i);
                        u64::from(p.hi[d] - p.lo[d] + 1)
                    })
                    .sum();
                let mean = (total as f64 / n as f64).round() as u32;
                mean.clamp(1, points[d].max(1))
            })
            .collect();
        let count = |cs: &[u32]| -> u64 {
            (0..dim)
                .map(|d| u64::from(points[d].div_ceil(cs[d])))
                .product::<u64>()
        };
        while count(&cell_size) > MAX_CELLS {
            // Double the dimension with the most cells.
            let d = (0..dim)
                .max_by_key(|&d| points[d].div_ceil(cell_size[d]))
                .unwrap_or(0);
            cell_size[d] = (cell_size[d] * 2).min(points[d]);
        }
        let cells: Vec<u32> = (0..dim).map(|d| points[d].div_ceil(cell_size[d])).collect();
        let mut stride = vec![1usize; dim];
        for d in (0..dim.saturating_sub(1)).rev() {
            stride[d] = stride[d + 1] * cells[d + 1] as usize;
        }
        let total = cells.iter().map(|&c| c as usize).product::<usize>().max(1);
        let max_index: Vec<u32> = points.iter().map(|&p| p.saturating_sub(1)).collect();
        let mut grid = Grid {
            cell_size,
            cells,
            max_index,
            stride,
            start: vec![0; total + 1],
            members: Vec::new(),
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
        let mut fill: Vec<u32> = grid.start[..total].to_vec();
        for i in 0..n {
            let p = piece(i);
            grid.cell_span(p.lo, p.hi, &mut lo, &mut hi);
            grid.for_each_cell(&lo[..dim], &hi[..dim], |c| {
                members[fill[c] as usize] = i as u32;
                fill[c] += 1;
            });
        }
        grid.members = members;
        grid.refresh(piece);
        grid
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
            for &i in self.cell_members(c) {
                if let Some(v) = piece(i as usize).max_within(&clo[..dim], &chi[..dim]) {
                    m = m.max(v);
                }
            }
            self.cell_max[c] = m;
        }
    }

    /// Applies `v ↦ (v + shift)·scale` to every cell maximum, for `scale ≥ 0`.
    pub(crate) fn transform(&mut self, shift: f64, scale: f64) {
        debug_assert!(scale >= 0.0);
        for m in &mut self.cell_max {
            if m.is_finite() {
                *m = (*m + shift) * scale;
            }
        }
    }

    /// The number of dimensions.
    pub fn dim(&self) -> usize {
        self.cells.len()
    }

    /// The number of cells.
    pub fn cell_count(&self) -> usize {
        self.cell_max.len()
    }

    /// Points per cell along each dimension.
    pub fn cell_size(&self) -> &[u32] {
        &self.cell_size
    }

    /// The pieces overlapping cell `c`, in ascending order.
    pub fn cell_members(&self, c: usize) -> &[u32] {
        &self.members[self.start[c] as usize..self.start[c + 1] as usize]
    }

    /// The exact maximum of the function inside cell `c`.
    pub fn cell_max(&self, c: usize) -> f64 {
        self.cell_max[c]
    }

    /// The linear index of the cell holding point `p`.
    pub fn cell_of(&self, p: &[u32]) -> usize {
        (0..self.dim())
            .map(|d| (p[d].min(self.max_index[d]) / self.cell_size[d]) as usize * self.stride[d])
            .sum()
    }

    /// The cell coordinate range covering the index box `qlo..=qhi`.
    pub(crate) fn cell_span(&self, qlo: &[u32], qhi: &[u32], lo: &mut [u32], hi: &mut [u32]) {
        for d in 0..self.dim() {
            lo[d] = qlo[d].min(self.max_index[d]) / self.cell_size[d];
            hi[d] = qhi[d].min(self.max_index[d]) / self.cell_size[d];
        }
    }

    /// The range of cell coordinates along `d` whose cells lie wholly inside
    /// `qlo..=qhi`; empty (`lo > hi`) when there is none.
    pub(crate) fn inner_cells(&self, d: usize, qlo: u32, qhi: u32) -> (u32, u32) {
        let cs = self.cell_size[d];
        let first = qlo.div_ceil(cs);
        // The last cell may be short: it is inside when the query reaches the top.
        let last = if qhi >= self.max_index[d] {
            self.max_index[d] / cs
        } else {
            match (qhi + 1) / cs {
                0 => return (1, 0),
                n => n - 1,
            }
        };
        (first, last)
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
    pub(crate) fn for_each_cell(&self, lo: &[u32], hi: &[u32], mut f: impl FnMut(usize)) {
        self.for_each_cell_at(lo, hi, |c, _| f(c));
    }

    /// Like [`for_each_cell`](Self::for_each_cell), also passing the cell's coordinates.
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
