//! The exact branch-and-bound IvP solver (spec §2.2–2.5, MOOS-IvP `IvPProblem`).
//!
//! The search tree has one level per function. A node at depth `k` is the
//! intersection of one piece from each of `F[0..k]`; its interior function is the sum
//! of theirs, so its maximum is exact and cheap. A leaf's maximum is therefore the
//! exact maximum of the whole objective `Σ wᵢ·fᵢ` over that box, and the best leaf is
//! the global argmax over the discrete domain.
//!
//! How this differs from the reference, and why the answer does not:
//!
//! * **Bounds.** A child is explored only if `max(child) + Σ_{i>k} maxᵢ(child)` can beat
//!   the incumbent, where `maxᵢ(child)` is the *exact* maximum of `fᵢ` inside the child
//!   box, found through `fᵢ`'s grid (cells wholly inside the box contribute their cell
//!   maximum, boundary cells are scanned piece by piece, highest in-cell maximum first,
//!   and cells or pieces that cannot raise the running value are skipped). A child
//!   starts from its parent's bounds (valid, since its box is inside the parent's) and
//!   replaces them one function at a time, the one that pruned last at that level
//!   first, dropping the child as soon as the partial bound fails. Before any of that,
//!   a candidate piece is dropped when the parent's maximum plus the piece's own
//!   maximum plus the parent's bounds cannot beat the incumbent. Shortcuts that give the
//!   same exact values: an unchanged box keeps its parent's bounds, and functions with
//!   the same grid layout share the answer when the box is exactly one of their cells.
//!   The reference uses per-cell maxima of one-cell grids, i.e. global maxima; any bound
//!   ≥ the true maximum keeps the search exact.
//! * **Level 0 in blocks.** With many pieces in `F[0]` and three or more functions, the
//!   cells of `F[0]`'s grid are first tested in blocks (the block's maximum of `F[0]`
//!   plus every other function's exact maximum over the block); pieces in failed blocks
//!   are skipped, and pieces inside a surviving block start from its bounds.
//! * **A starting threshold.** Before the search, from the argmax of the three heaviest
//!   functions (and from a caller's hint, see [`Solver::solve_from`]) a climb over leaf
//!   boxes finds a good point; its value, less a relative 1e-12 so rounding can never
//!   hide the true optimum, becomes the pruning threshold. It is a threshold only, never
//!   a result: the answer is always a leaf.
//! * **Order.** Functions are searched in the order given (the helm passes them in
//!   behavior-name order), `F[0]`'s pieces in storage order, and the candidates at each
//!   deeper level in ascending piece order, which is the reference's order for its
//!   one-cell grids. A leaf replaces the incumbent only when strictly better, and with a
//!   valid threshold the first leaf reaching the optimum is the one the reference's
//!   depth-first order reaches first; so ties resolve as in the reference except for
//!   reflector-built functions, whose multi-cell grids the reference walks in a
//!   different order (spec §2.5).
//! * **Decision.** Within the winning box, a dimension whose summed slope is negative
//!   takes its low end, otherwise its high end (zero slope → highest index).
//!
//! All scratch space lives in [`Solver`] and is reused: once warmed up on problems of a
//! given size, a solve performs no heap allocation.

use crate::ivp::{Domain, IvpFunction, MAX_DIMS};

use super::SolveError;

const NONE: usize = usize::MAX;

/// Level 0 is pruned block by block only with at least this many pieces in `F[0]` and
/// this many functions: below that, the per-piece tests are cheaper than the blocks'
/// (measured on the benchmark problems).
const BLOCK_MIN_PIECES: usize = 200;
const BLOCK_MIN_FUNCTIONS: usize = 3;

/// Search statistics of one solve.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct Stats {
    /// Tree nodes created (non-empty intersections examined).
    pub nodes: u64,
    /// Leaves reached.
    pub leaves: u64,
    /// Nodes discarded because their bound could not beat the incumbent.
    pub pruned: u64,
    /// Per-function box bounds computed.
    pub bound_queries: u64,
    /// The starting threshold from the argmax points (−∞ if none).
    pub seed: f64,
}

/// The result of a solve: the optimum and where it is reached.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Solution {
    /// The optimum of `Σ wᵢ·fᵢ`.
    pub value: f64,
    /// The decision as an index per problem dimension.
    pub indices: Vec<u32>,
    /// The decision as a native value per problem dimension.
    pub values: Vec<f64>,
    /// How the search went.
    pub stats: Stats,
}

/// Per-function data of the current problem.
#[derive(Debug, Clone, Copy, Default)]
struct FnInfo {
    /// Coefficients become `scale·c` and intercepts `scale·(c + shift)`.
    scale: f64,
    shift: f64,
    /// Weighted global maximum.
    gmax: f64,
}

/// A reusable IvP solver. Create one and call [`solve`](Self::solve) every iteration.
#[derive(Debug, Default)]
pub struct Solver {
    dim: usize,
    info: Vec<FnInfo>,
    /// `fdim[j·MAX_DIMS + pd]`: function `j`'s dimension for problem dimension `pd`.
    fdim: Vec<usize>,
    /// `bound[level·n + j]`: the weighted maximum of function `j ≥ level` over the node
    /// box at `level` (row 0: global maxima). A child starts from its parent's row.
    bound: Vec<f64>,
    /// Node boxes per level: `(n+1)·dim` bounds and `(n+1)·(dim+1)` coefficients.
    lo: Vec<u32>,
    hi: Vec<u32>,
    w: Vec<f64>,
    /// Candidate pieces per level.
    cand: Vec<Vec<u32>>,
    /// Per level, the function whose bound last pruned a node there.
    killer: Vec<usize>,
    /// Per function: the first function with the same grid layout and dimension map
    /// (so the same cell index denotes the same box for both).
    layout: Vec<usize>,
    /// Per layout, during one bound computation: the cell the node box covers exactly,
    /// if a function of that layout found one.
    layout_cell: Vec<usize>,
    /// Per cell of `F[0]`'s grid: no leaf above the threshold meets it.
    cell_pruned: Vec<bool>,
    /// Per cell of `F[0]`'s grid: its block in `block_rows`.
    cell_block: Vec<u32>,
    /// Per block of `F[0]`'s grid: bounds (row layout) of every function over it.
    block_rows: Vec<f64>,
    /// Per level-0 candidate: the block holding the whole piece, or `u32::MAX`.
    cand_block: Vec<u32>,
    best_lo: Vec<u32>,
    best_hi: Vec<u32>,
    best_w: Vec<f64>,
    have_best: bool,
    thresh: f64,
    stats: Stats,
    solution: Solution,
}

impl Solver {
    /// A solver with empty scratch space.
    pub fn new() -> Self {
        Solver::default()
    }

    /// Finds the exact maximum of `Σ wᵢ·fᵢ` over `domain`, where `wᵢ` is each
    /// function's priority weight and each `fᵢ` is first normalised to `[0,100]` if its
    /// range exceeds 100 (spec §1.5). Every function's dimensions must be in `domain`
    /// with the same range and resolution; dimensions a function lacks are neutral.
    pub fn solve(
        &mut self,
        domain: &Domain,
        functions: &[&IvpFunction],
    ) -> Result<&Solution, SolveError> {
        self.solve_from(domain, functions, None)
    }

    /// Like [`solve`](Self::solve), with a point (an index per dimension of `domain`)
    /// where a good solution is expected, such as the previous helm iteration's
    /// decision. It only speeds the search up: the result is the same with or without
    /// it, and a hint of the wrong length is ignored.
    pub fn solve_from(
        &mut self,
        domain: &Domain,
        functions: &[&IvpFunction],
        hint: Option<&[u32]>,
    ) -> Result<&Solution, SolveError> {
        let n = functions.len();
        let dim = domain.len();
        if n == 0 {
            return Err(SolveError::NoFunctions);
        }
        if dim == 0 || dim > MAX_DIMS {
            return Err(SolveError::BadDomain(dim));
        }
        self.prepare(domain, functions)?;
        self.seed_threshold(domain, functions, hint);
        let mut search = Search {
            s: self,
            fns: functions,
        };
        search.level0();
        if !self.have_best {
            return Err(SolveError::NoSolution);
        }
        self.extract(domain);
        Ok(&self.solution)
    }

    /// Validates the problem and fills the per-function data and level-0 node.
    fn prepare(&mut self, domain: &Domain, functions: &[&IvpFunction]) -> Result<(), SolveError> {
        let n = functions.len();
        let dim = domain.len();
        self.dim = dim;
        self.info.clear();
        self.fdim.clear();
        self.fdim.resize(n * MAX_DIMS, NONE);
        for (j, f) in functions.iter().enumerate() {
            for (fd, d) in f.domain().dims().iter().enumerate() {
                let pd = (0..dim)
                    .find(|&pd| domain.dim(pd).name() == d.name())
                    .ok_or_else(|| SolveError::UnknownVariable(d.name().to_string()))?;
                if domain.dim(pd) != d {
                    return Err(SolveError::DomainMismatch(d.name().to_string()));
                }
                self.fdim[j * MAX_DIMS + pd] = fd;
            }
            if f.is_empty() {
                return Err(SolveError::EmptyFunction(j));
            }
            if !f.is_free_of_nan() || f.pwt().is_nan() {
                return Err(SolveError::NotANumber(j));
            }
            let (lo, hi) = (f.min_wt(), f.max_wt());
            let (shift, norm) = if hi - lo > 100.0 {
                (-lo, 100.0 / (hi - lo))
            } else {
                (0.0, 1.0)
            };
            let scale = norm * f.pwt().max(0.0);
            self.info.push(FnInfo {
                scale,
                shift,
                gmax: (hi + shift) * scale,
            });
        }
        self.bound.clear();
        self.bound.resize((n + 1) * n, 0.0);
        for j in 0..n {
            self.bound[j] = self.info[j].gmax;
        }
        self.lo.clear();
        self.lo.resize((n + 1) * dim, 0);
        self.hi.clear();
        self.hi.resize((n + 1) * dim, 0);
        self.w.clear();
        self.w.resize((n + 1) * (dim + 1), 0.0);
        for d in 0..dim {
            self.hi[d] = domain.dim(d).max_index();
        }
        if self.cand.len() < n {
            self.cand.resize_with(n, Vec::new);
        }
        self.killer.clear();
        self.killer.resize(n + 1, 0);
        self.layout.clear();
        for (j, f) in functions.iter().enumerate() {
            let row = &self.fdim[j * MAX_DIMS..(j + 1) * MAX_DIMS];
            let same = (0..j).find(|&i| {
                self.fdim[i * MAX_DIMS..(i + 1) * MAX_DIMS] == *row
                    && functions[i].grid().same_layout(f.grid())
            });
            self.layout.push(same.map_or(j, |i| self.layout[i]));
        }
        self.layout_cell.clear();
        self.layout_cell.resize(n, NONE);
        self.best_lo.resize(dim, 0);
        self.best_hi.resize(dim, 0);
        self.best_w.resize(dim + 1, 0.0);
        self.have_best = false;
        self.stats = Stats::default();
        Ok(())
    }

    /// Sets the pruning threshold: from each function's own argmax (and from `start`,
    /// if given), climb over leaf boxes (the intersection of the pieces holding the
    /// current point, whose summed linear function is maximised at one of its corners)
    /// until the point stops moving, and keep the best value seen.
    fn seed_threshold(
        &mut self,
        domain: &Domain,
        functions: &[&IvpFunction],
        start: Option<&[u32]>,
    ) {
        let dim = self.dim;
        let mut best = f64::NEG_INFINITY;
        let mut point = [0u32; MAX_DIMS];
        let mut fpoint = [0u32; MAX_DIMS];
        if let Some(start) = start.filter(|s| s.len() == dim) {
            for pd in 0..dim {
                point[pd] = start[pd].min(domain.dim(pd).max_index());
            }
            best = best.max(self.climb(domain, functions, &mut point[..dim]));
        }
        // Start from the argmax of the few functions that weigh most: the others' peaks
        // rarely lead higher, and every climb costs a lookup per function per step.
        const MAX_STARTS: usize = 3;
        for (j, f) in functions.iter().enumerate() {
            let g = self.info[j].gmax;
            let heavier = self
                .info
                .iter()
                .enumerate()
                .filter(|&(i, o)| o.gmax > g || (o.gmax == g && i < j))
                .count();
            if heavier >= MAX_STARTS {
                continue;
            }
            f.piece(f.top_piece()).max_pt(&mut fpoint[..f.dim()]);
            for pd in 0..dim {
                point[pd] = match self.fdim[j * MAX_DIMS + pd] {
                    NONE => domain.dim(pd).max_index(),
                    fd => fpoint[fd],
                };
            }
            best = best.max(self.climb(domain, functions, &mut point[..dim]));
        }
        self.thresh = if best.is_finite() {
            best - 1e-12 * best.abs().max(1.0)
        } else {
            f64::NEG_INFINITY
        };
    }

    /// Climbs from `point` over leaf boxes; returns the best objective value reached
    /// (−∞ if some function does not cover the point).
    fn climb(&self, domain: &Domain, functions: &[&IvpFunction], point: &mut [u32]) -> f64 {
        const MAX_CLIMB: usize = 12;
        let dim = self.dim;
        let mut best = f64::NEG_INFINITY;
        let mut fpoint = [0u32; MAX_DIMS];
        let mut lo = [0u32; MAX_DIMS];
        let mut hi = [0u32; MAX_DIMS];
        let mut w = [0f64; MAX_DIMS + 1];
        for _ in 0..MAX_CLIMB {
            for pd in 0..dim {
                lo[pd] = 0;
                hi[pd] = domain.dim(pd).max_index();
            }
            w[..=dim].fill(0.0);
            for (i, g) in functions.iter().enumerate() {
                let map = &self.fdim[i * MAX_DIMS..i * MAX_DIMS + dim];
                for pd in 0..dim {
                    if map[pd] != NONE {
                        fpoint[map[pd]] = point[pd];
                    }
                }
                let Some(pi) = g.piece_index_at(&fpoint[..g.dim()]) else {
                    return best;
                };
                let p = g.piece(pi);
                let info = self.info[i];
                for pd in 0..dim {
                    let fd = map[pd];
                    if fd != NONE {
                        lo[pd] = lo[pd].max(p.lo[fd]);
                        hi[pd] = hi[pd].min(p.hi[fd]);
                        w[pd] += p.slopes[fd] * info.scale;
                    }
                }
                w[dim] += (p.intercept + info.shift) * info.scale;
            }
            let mut v = w[dim];
            let mut moved = false;
            for pd in 0..dim {
                let to = if w[pd] < 0.0 { lo[pd] } else { hi[pd] };
                v += w[pd] * f64::from(to);
                moved |= to != point[pd];
                point[pd] = to;
            }
            best = best.max(v);
            if !moved {
                break;
            }
        }
        best
    }

    /// Reads the decision out of the best leaf.
    fn extract(&mut self, domain: &Domain) {
        let dim = self.dim;
        let sol = &mut self.solution;
        sol.indices.clear();
        sol.values.clear();
        let mut v = self.best_w[dim];
        for d in 0..dim {
            let s = self.best_w[d];
            let idx = if s < 0.0 {
                self.best_lo[d]
            } else {
                self.best_hi[d]
            };
            v += s * f64::from(idx);
            sol.indices.push(idx);
            sol.values.push(domain.dim(d).value(idx));
        }
        sol.value = v;
        sol.stats = self.stats;
    }
}

/// One solve in progress: the solver's scratch plus the functions.
struct Search<'s, 'f> {
    s: &'s mut Solver,
    fns: &'s [&'f IvpFunction],
}

impl Search<'_, '_> {
    fn level0(&mut self) {
        let f0 = self.fns[0];
        self.s.stats.seed = self.s.thresh;
        let mut c = std::mem::take(&mut self.s.cand[0]);
        c.clear();
        self.s.cand_block.clear();
        if self.fns.len() >= BLOCK_MIN_FUNCTIONS && f0.len() >= BLOCK_MIN_PIECES {
            self.prune_blocks();
            let g = f0.grid();
            let fdims = f0.dim();
            let mut clo = [0u32; MAX_DIMS];
            let mut chi = [0u32; MAX_DIMS];
            for i in 0..f0.len() {
                let p = f0.piece(i);
                g.cell_span(p.lo, p.hi, &mut clo[..fdims], &mut chi[..fdims]);
                let mut live = false;
                g.for_each_cell(&clo[..fdims], &chi[..fdims], |cell| {
                    live |= !self.s.cell_pruned[cell];
                });
                if live {
                    c.push(i as u32);
                    // The piece's block, if one block holds all its cells.
                    let first = self.s.cell_block[g.cell_of(p.lo)];
                    let last = self.s.cell_block[g.cell_of(p.hi)];
                    self.s
                        .cand_block
                        .push(if first == last { first } else { u32::MAX });
                } else {
                    self.s.stats.pruned += 1;
                }
            }
        } else {
            c.extend(0..f0.len() as u32);
        }
        self.s.cand[0] = c;
        self.expand(0);
    }

    /// Marks the cells of `F[0]`'s grid that no leaf above the threshold can touch,
    /// testing blocks of about √cells cells per dimension at once: the block's maximum
    /// of `F[0]` plus every other function's exact maximum over the block's box. The
    /// level-1 scratch box holds the block while it is tested.
    fn prune_blocks(&mut self) {
        let n = self.fns.len();
        let dim = self.s.dim;
        let f0 = self.fns[0];
        let g = f0.grid();
        let fdims = f0.dim();
        let info = self.s.info[0];
        let rest: f64 = self.s.info[1..].iter().map(|i| i.gmax).sum();
        self.s.cell_pruned.clear();
        self.s.cell_pruned.resize(g.cell_count(), false);
        self.s.cell_block.clear();
        self.s.cell_block.resize(g.cell_count(), u32::MAX);
        self.s.block_rows.clear();
        let mut bf = [1u32; MAX_DIMS];
        let mut nb = [1u32; MAX_DIMS];
        for d in 0..fdims {
            let cells = g.cells()[d];
            bf[d] = (f64::from(cells).sqrt().ceil() as u32).max(1);
            nb[d] = cells.div_ceil(bf[d]);
        }
        let mut b = [0u32; MAX_DIMS];
        let mut clo = [0u32; MAX_DIMS];
        let mut chi = [0u32; MAX_DIMS];
        loop {
            for d in 0..fdims {
                clo[d] = b[d] * bf[d];
                chi[d] = (clo[d] + bf[d] - 1).min(g.cells()[d] - 1);
            }
            let mut top = f64::NEG_INFINITY;
            g.for_each_cell(&clo[..fdims], &chi[..fdims], |c| {
                top = top.max(g.cell_max(c))
            });
            let top = (top + info.shift) * info.scale;
            let mut ub = top + rest;
            let block = (self.s.block_rows.len() / n) as u32;
            let row = self.s.block_rows.len();
            self.s.block_rows.extend(self.s.info.iter().map(|i| i.gmax));
            {
                let cell_block = &mut self.s.cell_block;
                g.for_each_cell(&clo[..fdims], &chi[..fdims], |c| cell_block[c] = block);
            }
            if ub > self.s.thresh {
                // The block's box in problem dimensions, into the level-1 scratch.
                for pd in 0..dim {
                    let (l, h) = match self.s.fdim[pd] {
                        NONE => (0, self.s.hi[pd]),
                        fd => {
                            let cs = g.cell_size()[fd];
                            (clo[fd] * cs, (chi[fd] * cs + cs - 1).min(self.s.hi[pd]))
                        }
                    };
                    self.s.lo[dim + pd] = l;
                    self.s.hi[dim + pd] = h;
                }
                for j in 1..n {
                    self.s.stats.bound_queries += 1;
                    match self.box_max(j, 1).0 {
                        Some(m) => {
                            ub += m - self.s.info[j].gmax;
                            self.s.block_rows[row + j] = m;
                        }
                        None => ub = f64::NEG_INFINITY,
                    }
                    if ub <= self.s.thresh {
                        break;
                    }
                }
            }
            if ub <= self.s.thresh {
                let pruned = &mut self.s.cell_pruned;
                g.for_each_cell(&clo[..fdims], &chi[..fdims], |c| pruned[c] = true);
            }
            // Next block (odometer, last dimension fastest).
            let mut d = fdims;
            loop {
                if d == 0 {
                    return;
                }
                d -= 1;
                if b[d] + 1 < nb[d] {
                    b[d] += 1;
                    break;
                }
                b[d] = 0;
            }
        }
    }

    /// Explores the children of the node at depth `k` (its candidates are in `cand[k]`).
    fn expand(&mut self, k: usize) {
        let n = self.fns.len();
        let dim = self.s.dim;
        let f = self.fns[k];
        let info = self.s.info[k];
        let cands = std::mem::take(&mut self.s.cand[k]);
        // The parent's bounds on the functions after the child's level.
        let mut rest: f64 = self.s.bound[k * n + k + 1..(k + 1) * n].iter().sum();
        // At level 0 a piece inside a block starts from the block's bounds instead.
        let blocks = k == 0 && !self.s.cand_block.is_empty();
        // No child can exceed the parent's own maximum plus the piece's maximum plus
        // the rest: a test that costs nothing and discards most candidates.
        let parent_max = if k == 0 { 0.0 } else { self.node_max(k) };
        for (at, &ci) in cands.iter().enumerate() {
            if blocks {
                let b = self.s.cand_block[at];
                let src = if b == u32::MAX {
                    None
                } else {
                    Some(b as usize * n)
                };
                for j in 1..n {
                    self.s.bound[j] = match src {
                        Some(r) => self.s.block_rows[r + j],
                        None => self.s.info[j].gmax,
                    };
                }
                rest = self.s.bound[1..n].iter().sum();
            }
            let piece_top = (f.piece_max(ci as usize) + info.shift) * info.scale;
            if parent_max + piece_top + rest <= self.s.thresh {
                self.s.stats.pruned += 1;
                continue;
            }
            if !self.make_child(k, ci as usize) {
                continue;
            }
            self.s.stats.nodes += 1;
            let here = self.node_max(k + 1);
            if k + 1 == n {
                let (child, wc) = ((k + 1) * dim, (k + 1) * (dim + 1));
                self.s.stats.leaves += 1;
                if here > self.s.thresh {
                    self.s.thresh = here;
                    self.s.have_best = true;
                    self.s
                        .best_lo
                        .copy_from_slice(&self.s.lo[child..child + dim]);
                    self.s
                        .best_hi
                        .copy_from_slice(&self.s.hi[child..child + dim]);
                    self.s.best_w.copy_from_slice(&self.s.w[wc..wc + dim + 1]);
                }
                continue;
            }
            if !self.bound_beats(k + 1, here, rest) {
                self.s.stats.pruned += 1;
                continue;
            }
            self.collect(k + 1);
            self.expand(k + 1);
        }
        self.s.cand[k] = cands;
    }

    /// Writes `node(k) ∩ piece ci of F[k]` (weights summed) to level `k+1`; `false` if
    /// the intersection is empty.
    #[inline]
    fn make_child(&mut self, k: usize, ci: usize) -> bool {
        match self.s.dim {
            1 => self.make_child_n::<1>(k, ci),
            2 => self.make_child_n::<2>(k, ci),
            3 => self.make_child_n::<3>(k, ci),
            4 => self.make_child_n::<4>(k, ci),
            _ => self.make_child_n::<MAX_DIMS>(k, ci),
        }
    }

    /// [`make_child`](Self::make_child) for a problem of `D` dimensions.
    #[inline(always)]
    fn make_child_n<const D: usize>(&mut self, k: usize, ci: usize) -> bool {
        // `D == MAX_DIMS` is the catch-all for any dimension count.
        let dim = if D == MAX_DIMS { self.s.dim } else { D };
        let p = self.fns[k].piece(ci);
        let info = self.s.info[k];
        let (parent, child) = (k * dim, (k + 1) * dim);
        let (wp, wc) = (k * (dim + 1), (k + 1) * (dim + 1));
        let map = &self.s.fdim[k * MAX_DIMS..k * MAX_DIMS + dim];
        for pd in 0..dim {
            let (mut l, mut h) = (self.s.lo[parent + pd], self.s.hi[parent + pd]);
            let mut slope = 0.0;
            let fd = map[pd];
            if fd != NONE {
                l = l.max(p.lo[fd]);
                h = h.min(p.hi[fd]);
                slope = p.slopes[fd] * info.scale;
            }
            if l > h {
                return false;
            }
            self.s.lo[child + pd] = l;
            self.s.hi[child + pd] = h;
            self.s.w[wc + pd] = self.s.w[wp + pd] + slope;
        }
        self.s.w[wc + dim] = self.s.w[wp + dim] + (p.intercept + info.shift) * info.scale;
        true
    }

    /// The maximum of the node at `level`'s summed linear function over its box.
    fn node_max(&self, level: usize) -> f64 {
        let dim = self.s.dim;
        let (b, w) = (level * dim, level * (dim + 1));
        let mut v = self.s.w[w + dim];
        for d in 0..dim {
            let s = self.s.w[w + d];
            v += s * f64::from(if s < 0.0 {
                self.s.lo[b + d]
            } else {
                self.s.hi[b + d]
            });
        }
        v
    }

    /// `true` if the node at `level` (value `here`) may still hold a leaf above the
    /// threshold. Starts from the parent's bounds (`rest` is their sum over the
    /// functions still to come), replaces them with exact maxima over the node's box
    /// one function at a time, and gives up as soon as the bound fails. When
    /// the node survives, its row of `bound` is complete for its children.
    fn bound_beats(&mut self, level: usize, here: f64, rest: f64) -> bool {
        let n = self.fns.len();
        let thresh = self.s.thresh;
        let parent = (level - 1) * n;
        let row = level * n;
        let mut ub = here + rest;
        if ub <= thresh {
            return false;
        }
        self.s
            .bound
            .copy_within(parent + level..parent + n, row + level);
        // When the piece contains the parent's box the box is unchanged, and so are
        // the parent's (exact) bounds.
        let dim = self.s.dim;
        let (pb, cb) = ((level - 1) * dim, level * dim);
        if self.s.lo[pb..pb + dim] == self.s.lo[cb..cb + dim]
            && self.s.hi[pb..pb + dim] == self.s.hi[cb..cb + dim]
        {
            return true;
        }
        self.s.layout_cell.fill(NONE);
        // The function that pruned last at this level goes first: it often does again.
        let first = self.s.killer[level].clamp(level, n - 1);
        for j in std::iter::once(first).chain((level..n).filter(|&j| j != first)) {
            let old = self.s.bound[row + j];
            self.s.stats.bound_queries += 1;
            let lay = self.s.layout[j];
            let known = self.s.layout_cell[lay];
            let m = if known != NONE {
                // Another function of this layout found the box to be exactly this
                // cell: the cell's maximum is the exact answer here too.
                let info = self.s.info[j];
                let cm = self.fns[j].grid().cell_max(known);
                (cm != f64::NEG_INFINITY).then_some((cm + info.shift) * info.scale)
            } else {
                let (m, cell) = self.box_max(j, level);
                self.s.layout_cell[lay] = cell;
                m
            };
            let Some(m) = m else {
                self.s.killer[level] = j;
                return false;
            };
            if m < old {
                ub += m - old;
                self.s.bound[row + j] = m;
                if ub <= thresh {
                    self.s.killer[level] = j;
                    return false;
                }
            }
        }
        true
    }

    /// The exact weighted maximum of function `j` over the node box at `level`, or
    /// `None` if no piece meets it: cells wholly inside the box give their maximum,
    /// boundary cells are scanned piece by piece, and cells or pieces whose maximum
    /// cannot raise the value found so far are skipped. Also returns the cell the box
    /// is exactly covered by, when it is one whole cell (else `NONE`).
    fn box_max(&self, j: usize, level: usize) -> (Option<f64>, usize) {
        match self.fns[j].dim() {
            1 => self.box_max_n::<1>(j, level),
            2 => self.box_max_n::<2>(j, level),
            3 => self.box_max_n::<3>(j, level),
            4 => self.box_max_n::<4>(j, level),
            _ => self.box_max_n::<MAX_DIMS>(j, level),
        }
    }

    /// [`box_max`](Self::box_max) for a function of `F` dimensions (`MAX_DIMS`: any).
    #[inline(always)]
    fn box_max_n<const F: usize>(&self, j: usize, level: usize) -> (Option<f64>, usize) {
        let f = self.fns[j];
        let g = f.grid();
        let info = self.s.info[j];
        // `F == MAX_DIMS` is the catch-all for any dimension count.
        let fdims = if F == MAX_DIMS { f.dim() } else { F };
        let dim = self.s.dim;
        let mut qlo = [0u32; F];
        let mut qhi = [0u32; F];
        let fdim = &self.s.fdim[j * MAX_DIMS..j * MAX_DIMS + dim];
        let (lo, hi) = (
            &self.s.lo[level * dim..(level + 1) * dim],
            &self.s.hi[level * dim..(level + 1) * dim],
        );
        for pd in 0..dim {
            let fd = fdim[pd];
            if fd != NONE {
                qlo[fd] = lo[pd];
                qhi[fd] = hi[pd];
            }
        }
        let (qlo, qhi) = (&qlo[..fdims], &qhi[..fdims]);
        let mut clo = [0u32; F];
        let mut chi = [0u32; F];
        g.cell_span(qlo, qhi, &mut clo[..fdims], &mut chi[..fdims]);
        if clo[..fdims] == chi[..fdims] {
            // One cell (the usual case deep in the tree): its maximum if the box
            // covers it, otherwise a scan of its pieces.
            let c = g.cell_index(&clo[..fdims]);
            let cm = g.cell_max(c);
            if cm == f64::NEG_INFINITY {
                return (None, NONE);
            }
            let covered = (0..fdims).all(|d| {
                let (l, h) = g.cell_extent(d, clo[d]);
                qlo[d] <= l && h <= qhi[d]
            });
            if covered {
                return (Some((cm + info.shift) * info.scale), c);
            }
            let best = {
                let mut best = f64::NEG_INFINITY;
                for (&i, &mm) in g.cell_members(c).iter().zip(g.cell_member_max(c)) {
                    if mm <= best {
                        break;
                    }
                    if let Some(v) = f.piece(i as usize).max_within(qlo, qhi) {
                        best = best.max(v);
                    }
                }
                if best == f64::NEG_INFINITY {
                    // Only pieces no higher than −∞ (or none) meet the box.
                    if !g
                        .cell_members(c)
                        .iter()
                        .any(|&i| f.piece(i as usize).overlaps(qlo, qhi))
                    {
                        return (None, NONE);
                    }
                }
                best
            };
            return (Some((best + info.shift) * info.scale), NONE);
        }
        let mut ilo = [0u32; F];
        let mut ihi = [0u32; F];
        for d in 0..fdims {
            (ilo[d], ihi[d]) = g.inner_cells(d, qlo[d], qhi[d]);
        }
        let mut best = f64::NEG_INFINITY;
        let mut any = false;
        g.for_each_cell_in::<F>(&clo[..fdims], &chi[..fdims], |c, k| {
            let cm = g.cell_max(c);
            if cm == f64::NEG_INFINITY {
                return;
            }
            if (0..fdims).all(|d| ilo[d] <= k[d] && k[d] <= ihi[d]) {
                any = true;
                best = best.max(cm);
                return;
            }
            if cm <= best {
                any = true;
                return;
            }
            for (&i, &mm) in g.cell_members(c).iter().zip(g.cell_member_max(c)) {
                if mm <= best {
                    // Nothing later in this cell can raise the maximum; what is
                    // found so far already proves the box is met.
                    if !any {
                        any = g
                            .cell_members(c)
                            .iter()
                            .any(|&i| f.piece(i as usize).overlaps(qlo, qhi));
                    }
                    break;
                }
                if let Some(v) = f.piece(i as usize).max_within(qlo, qhi) {
                    any = true;
                    best = best.max(v);
                }
            }
        });
        if !any {
            return (None, NONE);
        }
        (Some((best + info.shift) * info.scale), NONE)
    }

    /// Fills `cand[level]` with the pieces of `F[level]` overlapping the node box at
    /// `level`, each once, in ascending piece order.
    fn collect(&mut self, level: usize) {
        match self.fns[level].dim() {
            1 => self.collect_n::<1>(level),
            2 => self.collect_n::<2>(level),
            3 => self.collect_n::<3>(level),
            4 => self.collect_n::<4>(level),
            _ => self.collect_n::<MAX_DIMS>(level),
        }
    }

    /// [`collect`](Self::collect) for a function of `F` dimensions.
    #[inline(always)]
    fn collect_n<const F: usize>(&mut self, level: usize) {
        let f = self.fns[level];
        let g = f.grid();
        // `F == MAX_DIMS` is the catch-all for any dimension count.
        let fdims = if F == MAX_DIMS { f.dim() } else { F };
        let dim = self.s.dim;
        let mut qlo = [0u32; F];
        let mut qhi = [0u32; F];
        for pd in 0..dim {
            let fd = self.s.fdim[level * MAX_DIMS + pd];
            if fd != NONE {
                qlo[fd] = self.s.lo[level * dim + pd];
                qhi[fd] = self.s.hi[level * dim + pd];
            }
        }
        let (qlo, qhi) = (&qlo[..fdims], &qhi[..fdims]);
        let mut clo = [0u32; F];
        let mut chi = [0u32; F];
        g.cell_span(qlo, qhi, &mut clo[..fdims], &mut chi[..fdims]);
        let mut cand = std::mem::take(&mut self.s.cand[level]);
        cand.clear();
        g.for_each_cell_in::<F>(&clo[..fdims], &chi[..fdims], |c, k| {
            for &i in g.cell_members(c) {
                let p = f.piece(i as usize);
                if !p.overlaps(qlo, qhi) {
                    continue;
                }
                // A piece spanning several cells is taken only in the cell holding the
                // low corner of its overlap with the query. That corner cannot lie
                // above this cell (piece and query both reach into it), so it is here
                // unless it lies below the cell's start in some dimension.
                if (0..fdims).all(|d| p.lo[d].max(qlo[d]) >= g.cell_extent(d, k[d]).0) {
                    cand.push(i);
                }
            }
        });
        cand.sort_unstable();
        self.s.cand[level] = cand;
    }
}
