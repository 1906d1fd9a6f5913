//! Conjugate gradients preconditioned by one geometric multigrid V-cycle, on the damped normal
//! equations of an R x C grid: the linear solver for dense grids, whose cost per iteration grows
//! linearly with the number of vertices.
//!
//! **Hierarchy.** The grid is its own hierarchy: a coarser level keeps every second row and
//! column (and the last one), so a 128x128 grid has levels 65x65, 33x33, 17x17, 9x9. Coarsening
//! stops at [`COARSEST_VERTICES`] vertices. Prolongation `P` is bilinear interpolation on the
//! grid (the same weights for x, y and z); the coarse matrices are the Galerkin products
//! `A_c = P^T A P`, computed per solve in two passes (`A P`, then `P^T (A P)`) from index lists
//! built once per grid size, so the coarse levels see the frame's data, damping included.
//! Each level's smoother reads a single-precision copy of its strict lower triangle and of its
//! inverted diagonal blocks; the finest matrix is gathered from the normal equations' values
//! together with those copies, and every level's copies are made, in one pass over its blocks
//! on both cores ([`BlockMatrix::gather`], [`BlockMatrix::smoother_copies`]).
//!
//! **V-cycle.** One forward block Gauss-Seidel sweep (3x3 vertex blocks) before the coarse
//! correction, one backward sweep after it, a sparse Cholesky solve on the coarsest level: a
//! symmetric positive definite preconditioner, so CG applies. The sweeps run on the calling
//! thread: sweeping on both cores as a wavefront, bit for bit the same, was built three times
//! (sessions 19, 25 and 27) and was never faster in a capture on this project's 2-core
//! machines (docs/speed-history.md, "The V-cycle's Gauss-Seidel sweeps on two threads as a
//! wavefront"; read it before a fourth try).
//!
//! **Stopping.** CG stops when the residual's norm falls under [`MultigridOptions::tolerance`]
//! times the right-hand side's (1e-3 by default: an inexact Newton step; 1e-2 to 1e-6 gave the
//! same accuracy on the generated sequences at 64x64, 1e-6 took 2-3 times as long), or after
//! [`MultigridOptions::max_iterations`]. The LM model
//! reduction accounts for the remaining residual (see [`Multigrid::solve`]), so the gain ratio
//! stays exact for the step actually taken.

use super::block::{gather_map, Block, Block32, BlockMatrix, Lower32};
use super::cg;
use super::cholesky::{NotPositiveDefinite, SparseCholesky};
use super::pattern::Pattern;
use crate::error::Result;
use rayon::prelude::*;
use serde::{Deserialize, Serialize};

/// Levels stop coarsening once they hold at most this many vertices.
pub const COARSEST_VERTICES: usize = 150;

/// Stopping rules of the preconditioned CG.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct MultigridOptions {
    /// Stop when `|r| <= tolerance * |b|`.
    pub tolerance: f64,
    /// Most CG iterations per solve.
    pub max_iterations: usize,
}

impl Default for MultigridOptions {
    fn default() -> Self {
        MultigridOptions {
            tolerance: 1e-3,
            max_iterations: 200,
        }
    }
}

/// Bilinear prolongation from a coarse level onto a fine one and the Galerkin index lists.
#[derive(Debug)]
struct Transfer {
    /// Per fine vertex `i`: its coarse parents and weights, `parents[parent_ptr[i]..]`.
    parent_ptr: Vec<usize>,
    parents: Vec<(u32, f64)>,
    /// `A P` blocks: `ap[d]` is the sum of `w * a[s]` over `first`'s sources of `d`.
    ap: Vec<Block>,
    first: Gather,
    /// `P^T (A P)`: `coarse[d]` is the sum of `w * ap[s]` over `second`'s sources of `d`.
    second: Gather,
}

/// Weighted sums of source blocks into destination blocks: destination `d` sums `w * src[s]`
/// over its terms `(s, w)`, `terms[start[d]..start[d + 1]]`, in that order. A term holds its
/// weight as an index into `weights`, the distinct weights (the prolongation's: six on a
/// 128x128 grid's finest transfer): 8 bytes a term instead of 16, on the solver's largest
/// index lists (peak memory of a 128x128 capture 174 -> 164 MB).
#[derive(Debug)]
struct Gather {
    start: Vec<usize>,
    terms: Vec<(u32, u32)>,
    weights: Vec<f64>,
}

/// Gathers over at least this many destination blocks run on the rayon pool.
const PARALLEL_GATHER: usize = 16384;

impl Gather {
    /// From `(d, s, w)` triples: each destination's terms in the triples' order (a stable
    /// grouping, so every sum adds the same terms in the same order as the triples).
    fn new(destinations: usize, triples: &[(u32, u32, f64)]) -> Gather {
        let mut start = vec![0usize; destinations + 1];
        for &(d, _, _) in triples {
            start[d as usize + 1] += 1;
        }
        for d in 0..destinations {
            start[d + 1] += start[d];
        }
        let mut weights = Vec::new();
        let mut index = std::collections::HashMap::new();
        let mut fill = start.clone();
        let mut terms = vec![(0u32, 0u32); triples.len()];
        for &(d, s, w) in triples {
            let k = *index.entry(w.to_bits()).or_insert_with(|| {
                weights.push(w);
                (weights.len() - 1) as u32
            });
            terms[fill[d as usize]] = (s, k);
            fill[d as usize] += 1;
        }
        Gather {
            start,
            terms,
            weights,
        }
    }

    /// `out[d] = sum of w * src[s]` over each destination's terms, from zero.
    fn apply(&self, src: &[Block], out: &mut [Block]) {
        let sums = |first: usize, part: &mut [Block]| {
            for (k, dst) in part.iter_mut().enumerate() {
                let d = first + k;
                let mut acc = [0.0; 9];
                for &(s, k) in &self.terms[self.start[d]..self.start[d + 1]] {
                    let (b, w) = (&src[s as usize], self.weights[k as usize]);
                    for e in 0..9 {
                        acc[e] += w * b[e];
                    }
                }
                *dst = acc;
            }
        };
        if out.len() < PARALLEL_GATHER {
            sums(0, out);
        } else {
            let chunk = out.len().div_ceil(rayon::current_num_threads().max(1) * 4);
            out.par_chunks_mut(chunk)
                .enumerate()
                .for_each(|(c, part)| sums(c * chunk, part));
        }
    }
}

/// One level: its matrix, the smoother's single-precision copy of its strict lower triangle
/// and of its inverted diagonal blocks, and vectors.
#[derive(Debug)]
struct Level {
    a: BlockMatrix,
    single: Lower32,
    inv: Vec<Block32>,
    x: Vec<f64>,
    b: Vec<f64>,
    t: Vec<f64>,
    /// Transfer to the next coarser level (absent on the coarsest).
    down: Option<Transfer>,
}

/// The coarsest level's direct solver: its lower-triangular CSC pattern and the block entries
/// the values come from.
struct Coarsest {
    col_ptr: Vec<usize>,
    row_idx: Vec<usize>,
    source: Vec<(u32, u8)>,
    values: Vec<f64>,
    cholesky: SparseCholesky,
}

/// What the last solve did.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct CgSummary {
    /// CG iterations.
    pub iterations: usize,
    /// Final `|r| / |b|`.
    pub relative_residual: f64,
}

/// The multigrid-preconditioned CG solver of one grid size (see the module docs).
pub struct Multigrid {
    map: Vec<[u32; 9]>,
    levels: Vec<Level>,
    coarsest: Coarsest,
    options: MultigridOptions,
    cg: cg::Vectors,
    /// The last solve's summary.
    pub last: CgSummary,
}

impl std::fmt::Debug for Multigrid {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let sizes: Vec<usize> = self.levels.iter().map(|l| l.a.n).collect();
        write!(f, "Multigrid(levels of {sizes:?} vertices)")
    }
}

/// Fine indices kept by the coarser level along one axis of `n` vertices: every second one and
/// the last.
fn coarse_points(n: usize) -> Vec<usize> {
    let mut c: Vec<usize> = (0..n).step_by(2).collect();
    if *c.last().unwrap() != n - 1 {
        c.push(n - 1);
    }
    c
}

/// Linear interpolation weights along one axis: per fine index, `(coarse index, weight)`.
fn weights_1d(n: usize, coarse: &[usize]) -> Vec<Vec<(usize, f64)>> {
    let mut out = vec![Vec::new(); n];
    for k in 0..coarse.len() {
        let c = coarse[k];
        out[c].push((k, 1.0));
        if k + 1 < coarse.len() {
            let d = coarse[k + 1];
            for (i, w) in out.iter_mut().enumerate().take(d).skip(c + 1) {
                let t = (i - c) as f64 / (d - c) as f64;
                w.push((k, 1.0 - t));
                w.push((k + 1, t));
            }
        }
    }
    out
}

impl Transfer {
    /// Prolongation from the coarse grid of `(rows, cols)` and the Galerkin lists for `fine`.
    /// Returns the transfer, the coarse matrix (zero values) and the coarse grid size.
    fn new(fine: &BlockMatrix, rows: usize, cols: usize) -> (Transfer, BlockMatrix, usize, usize) {
        let cr = if rows >= 5 {
            coarse_points(rows)
        } else {
            (0..rows).collect()
        };
        let cc = if cols >= 5 {
            coarse_points(cols)
        } else {
            (0..cols).collect()
        };
        let (wr, wc) = (weights_1d(rows, &cr), weights_1d(cols, &cc));
        let ncols = cc.len();
        let mut parent_ptr = vec![0];
        let mut parents = Vec::new();
        for r in 0..rows {
            for c in 0..cols {
                for &(kr, a) in &wr[r] {
                    for &(kc, b) in &wc[c] {
                        parents.push(((kr * ncols + kc) as u32, a * b));
                    }
                }
                parent_ptr.push(parents.len());
            }
        }
        let par = |i: usize| &parents[parent_ptr[i]..parent_ptr[i + 1]];
        // A P: fine rows, coarse columns.
        let n = rows * cols;
        let mut ap_rows: Vec<Vec<u32>> = Vec::with_capacity(n);
        for i in 0..n {
            let mut list: Vec<u32> = (fine.row_ptr[i]..fine.row_ptr[i + 1])
                .flat_map(|k| par(fine.col[k] as usize).iter().map(|&(jc, _)| jc))
                .collect();
            list.sort_unstable();
            list.dedup();
            ap_rows.push(list);
        }
        let mut ap_ptr = vec![0usize];
        for r in &ap_rows {
            ap_ptr.push(ap_ptr.last().unwrap() + r.len());
        }
        let ap_at = |i: usize, jc: u32| ap_ptr[i] + ap_rows[i].binary_search(&jc).unwrap();
        let mut first = Vec::new();
        for i in 0..n {
            for k in fine.row_ptr[i]..fine.row_ptr[i + 1] {
                for &(jc, w) in par(fine.col[k] as usize) {
                    first.push((ap_at(i, jc) as u32, k as u32, w));
                }
            }
        }
        // P^T (A P): coarse rows and columns.
        let nc = cr.len() * ncols;
        let mut c_rows: Vec<Vec<u32>> = vec![Vec::new(); nc];
        for i in 0..n {
            for &(ic, _) in par(i) {
                c_rows[ic as usize].extend_from_slice(&ap_rows[i]);
            }
        }
        for r in &mut c_rows {
            r.sort_unstable();
            r.dedup();
        }
        let coarse = BlockMatrix::from_rows(&c_rows);
        let mut second = Vec::new();
        for i in 0..n {
            for &(ic, w) in par(i) {
                for (k, &jc) in ap_rows[i].iter().enumerate() {
                    let d = coarse.find(ic as usize, jc as usize).unwrap();
                    second.push((d as u32, (ap_ptr[i] + k) as u32, w));
                }
            }
        }
        let n_ap = *ap_ptr.last().unwrap();
        let transfer = Transfer {
            parent_ptr,
            parents,
            ap: vec![[0.0; 9]; n_ap],
            first: Gather::new(n_ap, &first),
            second: Gather::new(coarse.blocks.len(), &second),
        };
        (transfer, coarse, cr.len(), ncols)
    }

    /// Fills `coarse` with `P^T fine P`.
    fn galerkin(&mut self, fine: &BlockMatrix, coarse: &mut BlockMatrix) {
        self.first.apply(&fine.blocks, &mut self.ap);
        self.second.apply(&self.ap, &mut coarse.blocks);
    }

    /// `coarse = P^T fine` (restriction of a residual).
    fn restrict(&self, fine: &[f64], coarse: &mut [f64]) {
        coarse.fill(0.0);
        for i in 0..self.parent_ptr.len() - 1 {
            for &(ic, w) in &self.parents[self.parent_ptr[i]..self.parent_ptr[i + 1]] {
                let ic = ic as usize;
                for d in 0..3 {
                    coarse[3 * ic + d] += w * fine[3 * i + d];
                }
            }
        }
    }

    /// `fine += P coarse` (prolongation of a correction).
    fn prolong_add(&self, coarse: &[f64], fine: &mut [f64]) {
        for i in 0..self.parent_ptr.len() - 1 {
            for &(ic, w) in &self.parents[self.parent_ptr[i]..self.parent_ptr[i + 1]] {
                let ic = ic as usize;
                for d in 0..3 {
                    fine[3 * i + d] += w * coarse[3 * ic + d];
                }
            }
        }
    }
}

impl Coarsest {
    fn new(a: &BlockMatrix) -> Result<Coarsest> {
        let mut col_ptr = vec![0];
        let mut row_idx = Vec::new();
        let mut source = Vec::new();
        for j in 0..a.n {
            for b in 0..3 {
                for k in a.row_ptr[j]..a.row_ptr[j + 1] {
                    let i = a.col[k] as usize;
                    if i < j {
                        continue;
                    }
                    for r in if i == j { b } else { 0 }..3 {
                        row_idx.push(3 * i + r);
                        // Entry (3i+r, 3j+b) = block (j, i) entry (b, r).
                        source.push((k as u32, (3 * b + r) as u8));
                    }
                }
                col_ptr.push(row_idx.len());
            }
        }
        let cholesky = SparseCholesky::analyse_lower(3 * a.n, &col_ptr, &row_idx)?;
        Ok(Coarsest {
            values: vec![0.0; row_idx.len()],
            col_ptr,
            row_idx,
            source,
            cholesky,
        })
    }

    /// Factorizes the coarsest matrix `a` (once per solve: it is the same in every V-cycle).
    fn factorize(&mut self, a: &BlockMatrix) -> std::result::Result<(), NotPositiveDefinite> {
        for (v, &(k, e)) in self.values.iter_mut().zip(&self.source) {
            *v = a.blocks[k as usize][e as usize];
        }
        self.cholesky
            .factorize(&self.col_ptr, &self.row_idx, &self.values)
    }

    /// Solves with the last factorization, in place.
    fn solve(&mut self, x: &mut [f64]) {
        self.cholesky.solve_factored(x);
    }
}

impl Multigrid {
    /// Builds the hierarchy and the Galerkin index lists for `pattern`'s grid.
    pub fn new(pattern: &Pattern, options: MultigridOptions) -> Result<Multigrid> {
        let (fine, map) = gather_map(pattern);
        let (mut rows, mut cols) = (pattern.rows, pattern.cols);
        let mut levels = Vec::new();
        let mut a = fine;
        while rows * cols > COARSEST_VERTICES && (rows >= 5 || cols >= 5) {
            let (down, coarse, r2, c2) = Transfer::new(&a, rows, cols);
            levels.push(Level::new(a, Some(down)));
            a = coarse;
            (rows, cols) = (r2, c2);
        }
        let coarsest = Coarsest::new(&a)?;
        levels.push(Level::new(a, None));
        // Every level with a smoother, and the finest even when it is the coarsest too (its
        // gather writes the copies; a grid of at most COARSEST_VERTICES has no other level).
        let smoothed = (levels.len() - 1).max(1);
        for level in &mut levels[..smoothed] {
            level.single = Lower32::structure(&level.a);
            level.inv = vec![[0.0; 9]; level.a.n];
        }
        let n = pattern.dim();
        Ok(Multigrid {
            map,
            levels,
            coarsest,
            options,
            cg: cg::Vectors::new(n),
            last: CgSummary::default(),
        })
    }

    /// Sets the relative residual at which CG stops ([`MultigridOptions::tolerance`]).
    pub fn set_tolerance(&mut self, tolerance: f64) {
        self.options.tolerance = tolerance;
    }

    /// The relative residual at which CG stops.
    pub fn tolerance(&self) -> f64 {
        self.options.tolerance
    }

    /// Vertices per level, finest first.
    pub fn level_sizes(&self) -> Vec<usize> {
        self.levels.iter().map(|l| l.a.n).collect()
    }

    /// Solves `A x = rhs` in place, `A` given by its lower-triangular values in `pattern`
    /// order (the pattern given to [`Multigrid::new`]). Returns `x . r` with `r = rhs - A x`
    /// the residual left by CG, which the LM model reduction adds (exact steps give 0).
    pub fn solve(
        &mut self,
        values: &[f64],
        rhs: &mut [f64],
    ) -> std::result::Result<f64, NotPositiveDefinite> {
        self.prepare(values)?;
        self.cg.r.copy_from_slice(rhs);
        let mut system = VCycle {
            levels: &mut self.levels,
            coarsest: &mut self.coarsest,
        };
        let run = cg::solve(
            &mut system,
            rhs,
            &mut self.cg,
            self.options.tolerance,
            self.options.max_iterations,
        );
        self.last = CgSummary {
            iterations: run.iterations,
            relative_residual: run.relative_residual,
        };
        if run.end == cg::End::NotPositive {
            return Err(NotPositiveDefinite);
        }
        Ok(cg::dot(rhs, &self.cg.r))
    }

    /// Gathers the fine matrix with its smoother's copies (one pass), forms the coarse
    /// matrices and their smoothers' copies, and factorizes the coarsest matrix.
    fn prepare(&mut self, values: &[f64]) -> std::result::Result<(), NotPositiveDefinite> {
        let fine = &mut self.levels[0];
        if !fine
            .a
            .gather(values, &self.map, &mut fine.single, &mut fine.inv)
        {
            return Err(NotPositiveDefinite);
        }
        for l in 0..self.levels.len() - 1 {
            let (head, tail) = self.levels.split_at_mut(l + 1);
            let fine = &mut head[l];
            let down = fine.down.as_mut().unwrap();
            down.galerkin(&fine.a, &mut tail[0].a);
        }
        let last = self.levels.len() - 1;
        for level in self.levels.iter_mut().take(last).skip(1) {
            if !level.a.smoother_copies(&mut level.single, &mut level.inv) {
                return Err(NotPositiveDefinite);
            }
        }
        self.coarsest.factorize(&self.levels[last].a)
    }
}

/// The grid's matrix and its V-cycle, the system of the multigrid's CG.
struct VCycle<'a> {
    levels: &'a mut Vec<Level>,
    coarsest: &'a mut Coarsest,
}

impl cg::System for VCycle<'_> {
    fn multiply(&mut self, p: &[f64], q: &mut [f64]) {
        self.levels[0].a.multiply(p, q);
    }

    /// `z = M^-1 r`, one V-cycle.
    fn precondition(&mut self, r: &[f64], z: &mut [f64]) {
        self.levels[0].b.copy_from_slice(r);
        let last = self.levels.len() - 1;
        for l in 0..last {
            let level = &mut self.levels[l];
            level
                .single
                .forward_from_zero(&level.inv, &level.b, &mut level.x, &mut level.t);
            let (head, tail) = self.levels.split_at_mut(l + 1);
            let down = head[l].down.as_ref().unwrap();
            down.restrict(&head[l].t, &mut tail[0].b);
        }
        {
            let level = &mut self.levels[last];
            level.x.copy_from_slice(&level.b);
            self.coarsest.solve(&mut level.x);
        }
        for l in (0..last).rev() {
            let (head, tail) = self.levels.split_at_mut(l + 1);
            let level = &mut head[l];
            level
                .down
                .as_ref()
                .unwrap()
                .prolong_add(&tail[0].x, &mut level.x);
            // The residual `t` is not needed on the way up: the sweep's scratch.
            level
                .single
                .backward(&level.inv, &level.b, &mut level.x, &mut level.t);
        }
        z.copy_from_slice(&self.levels[0].x);
    }
}

impl Level {
    fn new(a: BlockMatrix, down: Option<Transfer>) -> Level {
        let n = 3 * a.n;
        Level {
            a,
            single: Lower32::default(),
            inv: Vec::new(),
            x: vec![0.0; n],
            b: vec![0.0; n],
            t: vec![0.0; n],
            down,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn gather_sums_each_destinations_terms_in_order_with_their_own_weights() {
        let src: Vec<Block> = (0..4)
            .map(|s| std::array::from_fn(|e| (s * 9 + e) as f64 + 0.5))
            .collect();
        let third = 1.0 / 3.0;
        let triples = [(1, 0, third), (0, 2, 0.25), (1, 3, 0.75), (1, 2, third)];
        let gather = Gather::new(3, &triples);
        assert_eq!(gather.weights, vec![third, 0.25, 0.75]);
        let mut out = vec![[f64::NAN; 9]; 3];
        gather.apply(&src, &mut out);
        for e in 0..9 {
            assert_eq!(out[0][e], 0.0 + 0.25 * src[2][e]);
            assert_eq!(
                out[1][e],
                0.0 + third * src[0][e] + 0.75 * src[3][e] + third * src[2][e]
            );
            assert_eq!(out[2][e], 0.0);
        }
    }

    #[test]
    fn a_dense_grids_transfers_have_few_distinct_weights() {
        let pattern = Pattern::new(128, 128);
        let multigrid = Multigrid::new(&pattern, MultigridOptions::default()).unwrap();
        for level in &multigrid.levels {
            if let Some(down) = &level.down {
                let terms = down.first.terms.len() + down.second.terms.len();
                let weights = down.first.weights.len() + down.second.weights.len();
                assert!(weights > 0 && weights <= 64, "{weights} weights");
                assert!(terms > 100 * weights, "{terms} terms, {weights} weights");
            }
        }
    }
}
