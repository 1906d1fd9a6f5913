//! Symmetric matrices of 3x3 blocks (one block row per grid vertex) in full block-CSR storage,
//! for the multigrid solver: products, block Gauss-Seidel sweeps and the gather from the
//! lower-triangular CSC values of [`Pattern`].

use super::pattern::Pattern;
use rayon::prelude::*;

/// Products over at least this many block rows run on the rayon pool.
pub const PARALLEL_ROWS: usize = 4096;

/// Block rows per parallel task.
const PARALLEL_CHUNK: usize = 1024;

/// A 3x3 block, row-major.
pub type Block = [f64; 9];

/// A 3x3 block in single precision: the multigrid smoother's copy of a level's matrix and its
/// inverted diagonal blocks (half the memory traffic of the sweeps; the preconditioner only
/// shapes CG's steps, whose products and residuals stay in double precision).
pub type Block32 = [f32; 9];

/// A 3x3 block whose entries are read as `f64`, whatever their storage.
pub trait BlockEntries: Copy + Send + Sync {
    /// Entry `e` (row-major, 0..9).
    fn at(&self, e: usize) -> f64;
}

impl BlockEntries for Block {
    #[inline]
    fn at(&self, e: usize) -> f64 {
        self[e]
    }
}

/// `v` rounded to single precision, with values below the smallest normal `f32` flushed to
/// zero: subnormal operands make every product that reads them many times slower, and next to
/// the blocks' other entries they are nothing.
#[inline]
pub fn single(v: f64) -> f32 {
    if v.abs() < f32::MIN_POSITIVE as f64 {
        0.0
    } else {
        v as f32
    }
}

/// A block rounded to single precision ([`single`]).
#[inline]
pub fn single_block(b: &Block) -> Block32 {
    b.map(single)
}

impl BlockEntries for Block32 {
    #[inline]
    fn at(&self, e: usize) -> f64 {
        self[e] as f64
    }
}

/// Symmetric block matrix, both triangles stored. Block row `i` holds the blocks
/// `blocks[row_ptr[i]..row_ptr[i + 1]]` at block columns `col[..]`, sorted; `diag[i]` is the
/// position of the diagonal block.
#[derive(Debug, Clone)]
pub struct BlockMatrix {
    /// Block rows (= block columns).
    pub n: usize,
    /// Row pointers, length `n + 1`.
    pub row_ptr: Vec<usize>,
    /// Block column of each stored block.
    pub col: Vec<u32>,
    /// Position of each row's diagonal block in `blocks`.
    pub diag: Vec<usize>,
    /// Block values.
    pub blocks: Vec<Block>,
}

/// The strict lower triangle of a [`BlockMatrix`] in single precision, row by row: the
/// multigrid smoother's copy of a level. The upper triangle is its transpose, so a sweep reads
/// each stored block once and uses it twice (a row's sum, then its transpose's share of the
/// earlier rows): half the memory traffic of both triangles.
#[derive(Debug, Clone, Default)]
pub struct Lower32 {
    /// Row pointers, length `n + 1`.
    pub row_ptr: Vec<usize>,
    /// Block column of each stored block (sorted within a row, all below the diagonal).
    pub col: Vec<u32>,
    /// Block values.
    pub blocks: Vec<Block32>,
}

impl BlockMatrix {
    /// A zero matrix with the given sorted rows of block columns (each row must hold its
    /// diagonal).
    pub fn from_rows(rows: &[Vec<u32>]) -> BlockMatrix {
        let n = rows.len();
        let mut row_ptr = Vec::with_capacity(n + 1);
        let mut col = Vec::new();
        let mut diag = Vec::with_capacity(n);
        row_ptr.push(0);
        for (i, r) in rows.iter().enumerate() {
            let d = r
                .iter()
                .position(|&j| j as usize == i)
                .expect("every block row holds its diagonal");
            diag.push(col.len() + d);
            col.extend_from_slice(r);
            row_ptr.push(col.len());
        }
        let nnz = col.len();
        BlockMatrix {
            n,
            row_ptr,
            col,
            diag,
            blocks: vec![[0.0; 9]; nnz],
        }
    }

    /// Position of block `(i, j)`, if stored.
    pub fn find(&self, i: usize, j: usize) -> Option<usize> {
        let r = &self.col[self.row_ptr[i]..self.row_ptr[i + 1]];
        r.binary_search(&(j as u32))
            .ok()
            .map(|k| self.row_ptr[i] + k)
    }

    /// `y = A x` (vectors of length `3 n`, vertex-major). Rows are split over the rayon pool
    /// from [`PARALLEL_ROWS`] block rows on.
    pub fn multiply(&self, x: &[f64], y: &mut [f64]) {
        let xv = vertices(x);
        let rows = |first: usize, y: &mut [f64]| {
            for (d, out) in y.chunks_exact_mut(3).enumerate() {
                let i = first + d;
                let mut s = [0.0; 3];
                let range = self.row_ptr[i]..self.row_ptr[i + 1];
                self.row_sum(&self.blocks, i, range, xv, &mut s, add_mul);
                out.copy_from_slice(&s);
            }
        };
        if self.n < PARALLEL_ROWS {
            rows(0, y);
        } else {
            y.par_chunks_mut(3 * PARALLEL_CHUNK)
                .enumerate()
                .for_each(|(c, part)| rows(c * PARALLEL_CHUNK, part));
        }
    }

    /// Applies `op(s, block, x_j)` for the stored blocks `range` of block row `i` (a sub-range
    /// of its `row_ptr` range), in order.
    /// `blocks` are the matrix's values in `self.blocks` order (`self.blocks` itself or a copy).
    #[inline]
    #[allow(clippy::too_many_arguments)]
    fn row_sum<B: BlockEntries>(
        &self,
        blocks: &[B],
        i: usize,
        range: std::ops::Range<usize>,
        x: &[[f64; 3]],
        s: &mut [f64; 3],
        op: fn(&mut [f64; 3], &B, &[f64; 3]),
    ) {
        debug_assert!(range.start >= self.row_ptr[i] && range.end <= self.row_ptr[i + 1]);
        let (cols, blocks) = (&self.col[range.clone()], &blocks[range]);
        for (&j, m) in cols.iter().zip(blocks) {
            op(s, m, &x[j as usize]);
        }
    }

    /// (The reference for [`Lower32`]'s sweeps, in the tests.)
    /// A forward block Gauss-Seidel sweep on `A x = b` from `x = 0`, then the residual
    /// `t = b - A x` of its result: together the cost of one product, as the sweep only needs
    /// the lower triangle and the residual only the upper one. `blocks` are the matrix's values
    /// in `self.blocks` order (in any precision), `inv` its inverted diagonal blocks.
    #[cfg(test)]
    pub fn gauss_seidel_from_zero<B: BlockEntries>(
        &self,
        blocks: &[B],
        inv: &[B],
        b: &[f64],
        x: &mut [f64],
        t: &mut [f64],
    ) {
        let (xv, bv) = (vertices_mut(x), vertices(b));
        for i in 0..self.n {
            let mut s = bv[i];
            self.row_sum(
                blocks,
                i,
                self.row_ptr[i]..self.diag[i],
                xv,
                &mut s,
                sub_mul,
            );
            let mut xi = [0.0; 3];
            add_mul(&mut xi, &inv[i], &s);
            xv[i] = xi;
        }
        let tv = vertices_mut(t);
        for (i, ti) in tv.iter_mut().enumerate().take(self.n) {
            let mut s = [0.0; 3];
            let upper = self.diag[i] + 1..self.row_ptr[i + 1];
            self.row_sum(blocks, i, upper, xv, &mut s, sub_mul);
            *ti = s;
        }
    }

    /// (The reference for [`BlockMatrix::smoother_copies`], in the tests.)
    /// Inverses of the diagonal blocks, rounded to single precision, into `inv`; `false` when
    /// one is not positive definite.
    #[cfg(test)]
    pub fn invert_diagonal(&self, inv: &mut Vec<Block32>) -> bool {
        inv.resize(self.n, [0.0; 9]);
        for (i, out) in inv.iter_mut().enumerate() {
            match invert_spd(&self.blocks[self.diag[i]]) {
                Some(b) => *out = single_block(&b),
                None => return false,
            }
        }
        true
    }

    /// (The reference for [`Lower32`]'s sweeps, in the tests.)
    /// One block Gauss-Seidel sweep on `A x = b`, rows in increasing order when `forward`,
    /// else decreasing. `blocks` and `inv` as in [`BlockMatrix::gauss_seidel_from_zero`].
    #[cfg(test)]
    pub fn gauss_seidel<B: BlockEntries>(
        &self,
        blocks: &[B],
        inv: &[B],
        b: &[f64],
        x: &mut [f64],
        forward: bool,
    ) {
        let (xv, bv) = (vertices_mut(x), vertices(b));
        let mut row = |i: usize| {
            let mut s = bv[i];
            self.row_sum(
                blocks,
                i,
                self.row_ptr[i]..self.diag[i],
                xv,
                &mut s,
                sub_mul,
            );
            let upper = self.diag[i] + 1..self.row_ptr[i + 1];
            self.row_sum(blocks, i, upper, xv, &mut s, sub_mul);
            let mut xi = [0.0; 3];
            add_mul(&mut xi, &inv[i], &s);
            xv[i] = xi;
        };
        if forward {
            (0..self.n).for_each(&mut row);
        } else {
            (0..self.n).rev().for_each(&mut row);
        }
    }
}

impl BlockMatrix {
    /// (The reference for [`BlockMatrix::smoother_copies`], in the tests.)
    /// Its strict lower triangle in single precision ([`single`]) into `out`, whose
    /// structure is rebuilt only when it does not have this matrix's block count.
    #[cfg(test)]
    pub fn lower_single(&self, out: &mut Lower32) {
        let count: usize = (0..self.n).map(|i| self.diag[i] - self.row_ptr[i]).sum();
        if out.col.len() != count || out.row_ptr.len() != self.n + 1 {
            out.row_ptr.clear();
            out.col.clear();
            out.row_ptr.push(0);
            for i in 0..self.n {
                out.col
                    .extend_from_slice(&self.col[self.row_ptr[i]..self.diag[i]]);
                out.row_ptr.push(out.col.len());
            }
        }
        out.blocks.clear();
        for i in 0..self.n {
            out.blocks.extend(
                self.blocks[self.row_ptr[i]..self.diag[i]]
                    .iter()
                    .map(single_block),
            );
        }
    }
}

impl BlockMatrix {
    /// Sets block `p` to `values` at `map[p]` (the lower-triangular values of a [`Pattern`]
    /// and [`gather_map`]'s map) and, in the same pass, the smoother's copies (as
    /// [`BlockMatrix::smoother_copies`]); `false` when a diagonal block is not positive
    /// definite.
    pub fn gather(
        &mut self,
        values: &[f64],
        map: &[[u32; 9]],
        lower: &mut Lower32,
        inv: &mut [Block32],
    ) -> bool {
        let fetch = |p: usize| -> Block { std::array::from_fn(|e| values[map[p][e] as usize]) };
        let rows = Rows::of(self.n, &self.row_ptr, &self.diag);
        rows.pass(fetch, Some(&mut self.blocks), lower, inv)
    }

    /// The smoother's copies of the matrix: its strict lower triangle in single precision
    /// into `lower` (structure from [`Lower32::structure`]; as [`BlockMatrix::lower_single`])
    /// and its inverted diagonal blocks into `inv` (length `n`; as
    /// [`BlockMatrix::invert_diagonal`]), in
    /// one pass, on the rayon pool from [`PARALLEL_ROWS`] block rows on; `false` when a
    /// diagonal block is not positive definite.
    pub fn smoother_copies(&self, lower: &mut Lower32, inv: &mut [Block32]) -> bool {
        let rows = Rows::of(self.n, &self.row_ptr, &self.diag);
        rows.pass(|p| self.blocks[p], None, lower, inv)
    }
}

/// A matrix's block rows cut into tasks for one pass over its blocks.
struct Rows<'a> {
    row_ptr: &'a [usize],
    diag: &'a [usize],
    /// First block row of each task, then the row count.
    bounds: Vec<usize>,
}

impl<'a> Rows<'a> {
    fn of(n: usize, row_ptr: &'a [usize], diag: &'a [usize]) -> Rows<'a> {
        let tasks = if n < PARALLEL_ROWS {
            1
        } else {
            4 * rayon::current_num_threads().max(1)
        };
        let per = n.div_ceil(tasks);
        let bounds = (0..=tasks).map(|t| (t * per).min(n)).collect();
        Rows {
            row_ptr,
            diag,
            bounds,
        }
    }

    /// Block `p` is `fetch(p)`: stored into `full` when given, its strict lower triangle
    /// rounded into `lower`, its diagonal blocks inverted into `inv`.
    fn pass(
        &self,
        fetch: impl Fn(usize) -> Block + Sync,
        full: Option<&mut [Block]>,
        lower: &mut Lower32,
        inv: &mut [Block32],
    ) -> bool {
        let at = |ptr: &[usize]| -> Vec<usize> { self.bounds.iter().map(|&r| ptr[r]).collect() };
        let (full_at, lower_at) = (at(self.row_ptr), at(&lower.row_ptr));
        let tasks = self.bounds.len() - 1;
        let fulls: Vec<Option<&mut [Block]>> = match full {
            Some(full) => split_at_offsets(full, &full_at)
                .into_iter()
                .map(Some)
                .collect(),
            None => (0..tasks).map(|_| None).collect(),
        };
        let lower_ptr = &lower.row_ptr;
        let mut parts = fulls
            .into_iter()
            .zip(split_at_offsets(&mut lower.blocks, &lower_at))
            .zip(split_at_offsets(inv, &self.bounds))
            .enumerate();
        type Part<'p> = (
            usize,
            (
                (Option<&'p mut [Block]>, &'p mut [Block32]),
                &'p mut [Block32],
            ),
        );
        let task = |(t, ((mut full, low), inv)): Part| -> bool {
            for i in self.bounds[t]..self.bounds[t + 1] {
                let first_lower = lower_ptr[i] - lower_at[t];
                for p in self.row_ptr[i]..self.row_ptr[i + 1] {
                    let b = fetch(p);
                    if let Some(full) = full.as_deref_mut() {
                        full[p - full_at[t]] = b;
                    }
                    if p < self.diag[i] {
                        low[first_lower + p - self.row_ptr[i]] = single_block(&b);
                    } else if p == self.diag[i] {
                        match invert_spd(&b) {
                            Some(m) => inv[i - self.bounds[t]] = single_block(&m),
                            None => return false,
                        }
                    }
                }
            }
            true
        };
        if tasks == 1 {
            parts.all(task)
        } else {
            parts
                .collect::<Vec<_>>()
                .into_par_iter()
                .map(task)
                .all(|ok| ok)
        }
    }
}

/// `v` cut at the increasing `offsets` (the first 0, the last `v.len()`): `offsets.len() - 1`
/// consecutive parts.
fn split_at_offsets<'a, T>(mut v: &'a mut [T], offsets: &[usize]) -> Vec<&'a mut [T]> {
    let mut parts = Vec::with_capacity(offsets.len().saturating_sub(1));
    for w in offsets.windows(2) {
        let (head, tail) = std::mem::take(&mut v).split_at_mut(w[1] - w[0]);
        parts.push(head);
        v = tail;
    }
    parts
}

impl Lower32 {
    /// The structure of `a`'s strict lower triangle, its blocks zero.
    pub fn structure(a: &BlockMatrix) -> Lower32 {
        let mut out = Lower32::default();
        out.row_ptr.push(0);
        for i in 0..a.n {
            out.col.extend_from_slice(&a.col[a.row_ptr[i]..a.diag[i]]);
            out.row_ptr.push(out.col.len());
        }
        out.blocks = vec![[0.0; 9]; out.col.len()];
        out
    }

    /// Block rows.
    fn n(&self) -> usize {
        self.row_ptr.len() - 1
    }

    /// A forward block Gauss-Seidel sweep on `A x = b` from `x = 0`, and the residual
    /// `t = b - A x` of its result, reading each block once: row `i` solves for `x_i` from the
    /// earlier rows, then its blocks' transposes carry `x_i` into the residual of those rows
    /// (after the sweep a row's residual is minus its upper triangle times `x`). `inv` holds
    /// the inverted diagonal blocks. The same sums in the same order as
    /// [`BlockMatrix::gauss_seidel_from_zero`] on the full matrix.
    pub fn forward_from_zero(&self, inv: &[Block32], b: &[f64], x: &mut [f64], t: &mut [f64]) {
        let (xv, bv, tv) = (vertices_mut(x), vertices(b), vertices_mut(t));
        tv.fill([0.0; 3]);
        for i in 0..self.n() {
            let range = self.row_ptr[i]..self.row_ptr[i + 1];
            let (cols, blocks) = (&self.col[range.clone()], &self.blocks[range]);
            let mut s = bv[i];
            for (&j, m) in cols.iter().zip(blocks) {
                sub_mul(&mut s, m, &xv[j as usize]);
            }
            let mut xi = [0.0; 3];
            add_mul(&mut xi, &inv[i], &s);
            xv[i] = xi;
            for (&j, m) in cols.iter().zip(blocks) {
                sub_mul_transposed(&mut tv[j as usize], m, &xi);
            }
        }
    }

    /// A backward block Gauss-Seidel sweep on `A x = b` (rows in decreasing order), reading
    /// each block once: `upper` (length `3 n`, overwritten) gathers, for each row, its upper
    /// triangle times the rows already updated, carried by the later rows' transposed blocks.
    /// The same iterate as [`BlockMatrix::gauss_seidel`] backwards, summed in another order.
    pub fn backward(&self, inv: &[Block32], b: &[f64], x: &mut [f64], upper: &mut [f64]) {
        let (xv, bv, uv) = (vertices_mut(x), vertices(b), vertices_mut(upper));
        uv.fill([0.0; 3]);
        for i in (0..self.n()).rev() {
            let range = self.row_ptr[i]..self.row_ptr[i + 1];
            let (cols, blocks) = (&self.col[range.clone()], &self.blocks[range]);
            let mut s = bv[i];
            for (&j, m) in cols.iter().zip(blocks) {
                sub_mul(&mut s, m, &xv[j as usize]);
            }
            for d in 0..3 {
                s[d] -= uv[i][d];
            }
            let mut xi = [0.0; 3];
            add_mul(&mut xi, &inv[i], &s);
            xv[i] = xi;
            for (&j, m) in cols.iter().zip(blocks) {
                add_mul_transposed(&mut uv[j as usize], m, &xi);
            }
        }
    }
}

/// A vector of `3 n` values as `n` vertices.
#[inline]
fn vertices(x: &[f64]) -> &[[f64; 3]] {
    x.as_chunks::<3>().0
}

/// A vector of `3 n` values as `n` vertices, mutable.
#[inline]
fn vertices_mut(x: &mut [f64]) -> &mut [[f64; 3]] {
    x.as_chunks_mut::<3>().0
}

/// For every block of the full 13-point block matrix of `pattern`, the 9 indices (row-major)
/// of its entries in the pattern's lower-triangular CSC values.
pub fn gather_map(pattern: &Pattern) -> (BlockMatrix, Vec<[u32; 9]>) {
    let (rows, cols) = (pattern.rows, pattern.cols);
    let n = rows * cols;
    let mut lists = Vec::with_capacity(n);
    for i in 0..n {
        let (r, c) = ((i / cols) as isize, (i % cols) as isize);
        let mut list = Vec::with_capacity(13);
        for dr in -2..=2isize {
            for dc in -2..=2isize {
                if dr.abs() + dc.abs() > 2 {
                    continue;
                }
                let (r2, c2) = (r + dr, c + dc);
                if r2 < 0 || c2 < 0 || r2 >= rows as isize || c2 >= cols as isize {
                    continue;
                }
                let j = r2 as usize * cols + c2 as usize;
                if pattern.slot(i, j).is_some() {
                    list.push(j as u32);
                }
            }
        }
        list.sort_unstable();
        lists.push(list);
    }
    let m = BlockMatrix::from_rows(&lists);
    let mut map = vec![[0u32; 9]; m.col.len()];
    for i in 0..n {
        for k in m.row_ptr[i]..m.row_ptr[i + 1] {
            let j = m.col[k] as usize;
            let slot = pattern.slot(i, j).expect("stencil neighbour");
            for a in 0..3 {
                for b in 0..3 {
                    // Entry (3i+a, 3j+b) of the full matrix; the lower triangle stores
                    // (3 max + ., 3 min + .).
                    let (ra, cb) = if i > j || (i == j && a >= b) {
                        (a, b)
                    } else {
                        (b, a)
                    };
                    map[k][3 * a + b] = pattern.value_index(slot, ra, cb) as u32;
                }
            }
        }
    }
    (m, map)
}

#[inline]
fn add_mul<B: BlockEntries>(s: &mut [f64; 3], m: &B, x: &[f64; 3]) {
    s[0] += m.at(0) * x[0] + m.at(1) * x[1] + m.at(2) * x[2];
    s[1] += m.at(3) * x[0] + m.at(4) * x[1] + m.at(5) * x[2];
    s[2] += m.at(6) * x[0] + m.at(7) * x[1] + m.at(8) * x[2];
}

#[inline]
fn sub_mul<B: BlockEntries>(s: &mut [f64; 3], m: &B, x: &[f64; 3]) {
    s[0] -= m.at(0) * x[0] + m.at(1) * x[1] + m.at(2) * x[2];
    s[1] -= m.at(3) * x[0] + m.at(4) * x[1] + m.at(5) * x[2];
    s[2] -= m.at(6) * x[0] + m.at(7) * x[1] + m.at(8) * x[2];
}

/// `s -= m^T x`, each entry summed as [`sub_mul`] sums the transposed block's row.
#[inline]
fn sub_mul_transposed<B: BlockEntries>(s: &mut [f64; 3], m: &B, x: &[f64; 3]) {
    s[0] -= m.at(0) * x[0] + m.at(3) * x[1] + m.at(6) * x[2];
    s[1] -= m.at(1) * x[0] + m.at(4) * x[1] + m.at(7) * x[2];
    s[2] -= m.at(2) * x[0] + m.at(5) * x[1] + m.at(8) * x[2];
}

/// `s += m^T x`.
#[inline]
fn add_mul_transposed<B: BlockEntries>(s: &mut [f64; 3], m: &B, x: &[f64; 3]) {
    s[0] += m.at(0) * x[0] + m.at(3) * x[1] + m.at(6) * x[2];
    s[1] += m.at(1) * x[0] + m.at(4) * x[1] + m.at(7) * x[2];
    s[2] += m.at(2) * x[0] + m.at(5) * x[1] + m.at(8) * x[2];
}

/// Inverse of a symmetric 3x3 block, `None` unless positive definite (leading minors > 0).
fn invert_spd(m: &Block) -> Option<Block> {
    let (a, b, c, d, e, f) = (m[0], m[1], m[2], m[4], m[5], m[8]);
    let c00 = d * f - e * e;
    let c01 = c * e - b * f;
    let c02 = b * e - c * d;
    let det = a * c00 + b * c01 + c * c02;
    if !(a > 0.0 && a * d - b * b > 0.0 && det > 0.0) {
        return None;
    }
    let c11 = a * f - c * c;
    let c12 = b * c - a * e;
    let c22 = a * d - b * b;
    let s = 1.0 / det;
    Some([
        c00 * s,
        c01 * s,
        c02 * s,
        c01 * s,
        c11 * s,
        c12 * s,
        c02 * s,
        c12 * s,
        c22 * s,
    ])
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A symmetric positive definite matrix on the 13-point pattern of a `rows x cols` grid.
    fn spd(rows: usize, cols: usize) -> BlockMatrix {
        let (mut a, _) = gather_map(&Pattern::new(rows, cols));
        let mut v = 0.29f64;
        let mut next = || {
            v = (v * 7.3 + 0.17).fract();
            v - 0.5
        };
        for i in 0..a.n {
            for k in a.row_ptr[i]..a.row_ptr[i + 1] {
                let j = a.col[k] as usize;
                if j < i {
                    let m: Block = std::array::from_fn(|_| 0.3 * next());
                    a.blocks[k] = m;
                    let t = a.find(j, i).unwrap();
                    a.blocks[t] = std::array::from_fn(|e| m[3 * (e % 3) + e / 3]);
                }
            }
        }
        for i in 0..a.n {
            let d = a.diag[i];
            a.blocks[d] = [14.0, 0.5, 0.2, 0.5, 13.0, 0.1, 0.2, 0.1, 15.0];
        }
        a
    }

    #[test]
    fn lower_triangle_sweeps_match_the_full_matrix_sweeps() {
        let a = spd(6, 7);
        let mut inv = Vec::new();
        assert!(a.invert_diagonal(&mut inv));
        let single: Vec<Block32> = a.blocks.iter().map(single_block).collect();
        let mut lower = Lower32::default();
        a.lower_single(&mut lower);
        let n = 3 * a.n;
        let b: Vec<f64> = (0..n).map(|k| ((k * 37 % 11) as f64 - 5.0) * 0.1).collect();
        // Forward from zero: the same sums in the same order, bit for bit.
        let (mut x0, mut t0, mut x1, mut t1) =
            (vec![0.0; n], vec![0.0; n], vec![0.0; n], vec![0.0; n]);
        a.gauss_seidel_from_zero(&single, &inv, &b, &mut x0, &mut t0);
        lower.forward_from_zero(&inv, &b, &mut x1, &mut t1);
        assert!(x0.iter().zip(&x1).all(|(p, q)| p.to_bits() == q.to_bits()));
        assert!(t0.iter().zip(&t1).all(|(p, q)| p.to_bits() == q.to_bits()));
        assert!(t0.iter().any(|&v| v != 0.0));
        // Backward from the forward result: the same iterate, summed in another order.
        let mut scratch = vec![7.0; n];
        a.gauss_seidel(&single, &inv, &b, &mut x0, false);
        lower.backward(&inv, &b, &mut x1, &mut scratch);
        let scale = x0.iter().fold(0.0f64, |m, v| m.max(v.abs()));
        for (p, q) in x0.iter().zip(&x1) {
            assert!((p - q).abs() <= 1e-12 * scale, "{p} {q}");
        }
        // Rebuilt in place for new values of the same structure.
        let mut b2 = a.clone();
        b2.blocks.iter_mut().for_each(|m| m[0] *= 2.0);
        b2.lower_single(&mut lower);
        let first = (0..b2.n).find(|&i| b2.diag[i] > b2.row_ptr[i]).unwrap();
        assert_eq!(
            lower.blocks[lower.row_ptr[first]][0],
            single_block(&b2.blocks[b2.row_ptr[first]])[0]
        );
    }

    /// Lower-triangular values of `pattern` with diagonally dominant diagonal blocks, and the
    /// matrix they give in double precision.
    fn pattern_values(pattern: &Pattern) -> (Vec<f64>, BlockMatrix, Vec<[u32; 9]>) {
        let values = pattern.diagonally_dominant(|k| 1.0 + (k % 5) as f64 / 40.0);
        let (mut a, map) = gather_map(pattern);
        for (blk, idx) in a.blocks.iter_mut().zip(&map) {
            *blk = std::array::from_fn(|e| values[idx[e] as usize]);
        }
        (values, a, map)
    }

    #[test]
    fn the_one_pass_copies_are_the_reference_copies() {
        // 6x7 runs on the caller's thread, 70x70 (4900 block rows) on the rayon pool.
        for (rows, cols) in [(6, 7), (70, 70)] {
            let pattern = Pattern::new(rows, cols);
            let (values, a, map) = pattern_values(&pattern);
            let mut b = a.clone();
            b.blocks.iter_mut().for_each(|m| *m = [f64::NAN; 9]);
            let mut lower = Lower32::structure(&a);
            let mut inv = vec![[f32::NAN; 9]; a.n];
            assert!(b.gather(&values, &map, &mut lower, &mut inv));
            let bits64 = |m: &BlockMatrix| -> Vec<u64> {
                m.blocks.iter().flatten().map(|v| v.to_bits()).collect()
            };
            let bits =
                |b: &[Block32]| -> Vec<u32> { b.iter().flatten().map(|v| v.to_bits()).collect() };
            assert_eq!(bits64(&b), bits64(&a));
            let mut reference = Lower32::default();
            a.lower_single(&mut reference);
            assert_eq!(lower.row_ptr, reference.row_ptr);
            assert_eq!(lower.col, reference.col);
            assert_eq!(bits(&lower.blocks), bits(&reference.blocks));
            let mut inverted = Vec::new();
            assert!(a.invert_diagonal(&mut inverted));
            assert_eq!(bits(&inv), bits(&inverted));
            // The same copies from the stored blocks.
            let (mut lower2, mut inv2) = (Lower32::structure(&a), vec![[f32::NAN; 9]; a.n]);
            assert!(a.smoother_copies(&mut lower2, &mut inv2));
            assert_eq!(bits(&lower2.blocks), bits(&reference.blocks));
            assert_eq!(bits(&inv2), bits(&inverted));
            // A diagonal block that is not positive definite.
            let mut bad = values.clone();
            bad[pattern.col_ptr[3 * (a.n - 1) + 1]] = -1.0;
            assert!(!b.gather(&bad, &map, &mut lower, &mut inv));
            assert!(!b.smoother_copies(&mut lower, &mut inv));
        }
    }

    #[test]
    fn inverse_of_a_symmetric_block() {
        let m = [4.0, 1.0, 0.5, 1.0, 3.0, 0.2, 0.5, 0.2, 2.0];
        let inv = invert_spd(&m).unwrap();
        for r in 0..3 {
            for c in 0..3 {
                let v: f64 = (0..3).map(|k| m[3 * r + k] * inv[3 * k + c]).sum();
                assert!((v - if r == c { 1.0 } else { 0.0 }).abs() < 1e-12);
            }
        }
        assert!(invert_spd(&[1.0, 2.0, 0.0, 2.0, 1.0, 0.0, 0.0, 0.0, 1.0]).is_none());
    }
}
