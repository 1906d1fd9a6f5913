//! The fixed sparsity pattern of J^T J for an R x C grid with 3 unknowns per vertex.
//!
//! Every term couples a vertex with vertices of its 13-point stencil (the 3x3 neighbourhood plus
//! the four vertices two steps away along a row or a column). The lower triangle is stored in
//! compressed sparse columns; [`Pattern::slot`] gives where the 3x3 block of a vertex pair lives.

/// Stencil offsets `(dr, dc)` of the vertices `i >= j` coupled with vertex `j` (self first).
pub const HALF_STENCIL: [(isize, isize); 7] =
    [(0, 0), (0, 1), (0, 2), (1, -1), (1, 0), (1, 1), (2, 0)];

/// Lower-triangular CSC pattern of the 3*R*C square normal matrix.
#[derive(Debug, Clone)]
pub struct Pattern {
    /// Grid rows.
    pub rows: usize,
    /// Grid columns.
    pub cols: usize,
    /// CSC column pointers, length 3*R*C + 1.
    pub col_ptr: Vec<usize>,
    /// CSC row indices, sorted within each column.
    pub row_idx: Vec<usize>,
    /// For vertex j and half-stencil entry o: position of that neighbour in j's block column,
    /// or `usize::MAX` when it falls outside the grid. Shape (R*C, 7).
    block_pos: Vec<usize>,
    /// Index offset `dr * cols + dc` of each half-stencil entry; `None` when two coincide
    /// (fewer than 4 columns).
    deltas: Option<[usize; 7]>,
}

impl Pattern {
    /// Builds the pattern of a `rows x cols` grid.
    pub fn new(rows: usize, cols: usize) -> Pattern {
        let n = rows * cols;
        let mut block_pos = vec![usize::MAX; n * HALF_STENCIL.len()];
        let mut neighbours: Vec<Vec<usize>> = Vec::with_capacity(n);
        for j in 0..n {
            let (r, c) = ((j / cols) as isize, (j % cols) as isize);
            let mut list: Vec<(usize, usize)> = Vec::new();
            for (o, (dr, dc)) in HALF_STENCIL.iter().enumerate() {
                let (r2, c2) = (r + dr, c + dc);
                if r2 < 0 || c2 < 0 || r2 >= rows as isize || c2 >= cols as isize {
                    continue;
                }
                list.push(((r2 as usize) * cols + c2 as usize, o));
            }
            list.sort();
            for (pos, (_, o)) in list.iter().enumerate() {
                block_pos[j * HALF_STENCIL.len() + o] = pos;
            }
            neighbours.push(list.into_iter().map(|(i, _)| i).collect());
        }
        let mut col_ptr = Vec::with_capacity(3 * n + 1);
        let mut row_idx = Vec::new();
        col_ptr.push(0);
        for (j, list) in neighbours.iter().enumerate() {
            for b in 0..3 {
                for &i in list {
                    let first = if i == j { b } else { 0 };
                    for a in first..3 {
                        row_idx.push(3 * i + a);
                    }
                }
                col_ptr.push(row_idx.len());
            }
        }
        let deltas = HALF_STENCIL.map(|(dr, dc)| (dr * cols as isize + dc) as usize);
        let distinct = (0..7).all(|a| (0..a).all(|b| deltas[a] != deltas[b]));
        Pattern {
            rows,
            cols,
            col_ptr,
            row_idx,
            block_pos,
            deltas: distinct.then_some(deltas),
        }
    }

    /// Number of unknowns, 3*R*C.
    pub fn dim(&self) -> usize {
        3 * self.rows * self.cols
    }

    /// Number of stored (lower-triangle) entries.
    pub fn nnz(&self) -> usize {
        self.row_idx.len()
    }

    /// `y = A x` for the symmetric `A` whose lower triangle is `values` in this pattern's
    /// order.
    pub fn multiply_symmetric(&self, values: &[f64], x: &[f64], y: &mut [f64]) {
        y.fill(0.0);
        for j in 0..self.dim() {
            let xj = x[j];
            let mut sj = 0.0;
            let column = self.col_ptr[j]..self.col_ptr[j + 1];
            for (&i, &v) in self.row_idx[column.clone()].iter().zip(&values[column]) {
                if i == j {
                    sj += v * xj;
                } else {
                    y[i] += v * xj;
                    sj += v * x[i];
                }
            }
            y[j] += sj;
        }
    }

    /// The block slot of the vertex pair `(p, q)` (any order), or `None` when the two vertices are
    /// not in each other's stencil.
    #[inline]
    pub fn slot(&self, p: usize, q: usize) -> Option<BlockSlot> {
        let (i, j) = if p >= q { (p, q) } else { (q, p) };
        // The index offset `i - j` names the stencil entry when the entries' offsets differ:
        // where that neighbour of `j` is in the grid, it is `j + (i - j)` itself, and where it
        // is not (`j` on the last column, `i` on the next row's first), they are not coupled.
        // This saves the four divisions of the row and column arithmetic, which assembly runs
        // for every block it adds.
        let o = match &self.deltas {
            Some(deltas) => deltas.iter().position(|&d| d == i - j)?,
            None => {
                let (ri, ci) = ((i / self.cols) as isize, (i % self.cols) as isize);
                let (rj, cj) = ((j / self.cols) as isize, (j % self.cols) as isize);
                HALF_STENCIL
                    .iter()
                    .position(|&(dr, dc)| dr == ri - rj && dc == ci - cj)?
            }
        };
        let pos = self.block_pos[j * HALF_STENCIL.len() + o];
        if pos == usize::MAX {
            return None;
        }
        Some(BlockSlot { i, j, pos })
    }

    /// The block slots of the ten vertex pairs of the grid cell whose vertices are
    /// `[tl, tl + 1, tl + cols, tl + cols + 1]`, in the order (0,0), (1,0), (1,1), (2,0), (2,1),
    /// (2,2), (3,0), (3,1), (3,2), (3,3) of those four; `None` when they are not a cell's
    /// (what [`Pattern::slot`] gives for each pair, without its row and column arithmetic).
    #[inline]
    pub fn cell_slots(&self, vertices: &[usize; 4]) -> Option<[BlockSlot; 10]> {
        let [tl, tr, bl, br] = *vertices;
        let cols = self.cols;
        if tr != tl + 1
            || bl != tl + cols
            || br != bl + 1
            || tr % cols == 0
            || br >= self.rows * cols
        {
            return None;
        }
        let h = HALF_STENCIL.len();
        // Half-stencil entries: 0 = self, 1 = (0, 1), 3 = (1, -1), 4 = (1, 0), 5 = (1, 1).
        let at = |i: usize, j: usize, o: usize| BlockSlot {
            i,
            j,
            pos: self.block_pos[j * h + o],
        };
        Some([
            at(tl, tl, 0),
            at(tr, tl, 1),
            at(tr, tr, 0),
            at(bl, tl, 4),
            at(bl, tr, 3),
            at(bl, bl, 0),
            at(br, tl, 5),
            at(br, tr, 4),
            at(br, bl, 1),
            at(br, br, 0),
        ])
    }

    /// Index into the CSC value array of entry (3i+a, 3j+b) of the block `s`; for a diagonal
    /// block only `a >= b` is stored.
    #[inline]
    pub fn value_index(&self, s: BlockSlot, a: usize, b: usize) -> usize {
        let start = self.col_ptr[3 * s.j + b];
        if s.i == s.j {
            debug_assert!(a >= b);
            start + (a - b)
        } else {
            start + (3 - b) + 3 * (s.pos - 1) + a
        }
    }
}

/// Where the 3x3 block of a vertex pair `i >= j` lives in the pattern.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct BlockSlot {
    /// The larger vertex index (block row).
    pub i: usize,
    /// The smaller vertex index (block column).
    pub j: usize,
    /// Position of `i` among the neighbours of `j` (0 is `j` itself).
    pos: usize,
}

#[cfg(test)]
impl Pattern {
    /// Lower-triangular values of a symmetric positive definite matrix on this pattern for the
    /// solvers' tests: diagonally dominant, `40 diagonal(k)` on the `k`-th diagonal entry and
    /// off-diagonal entries of at most 0.2.
    pub(crate) fn diagonally_dominant(&self, diagonal: impl Fn(usize) -> f64) -> Vec<f64> {
        let mut values = vec![0.0; self.row_idx.len()];
        for j in 0..self.dim() {
            for k in self.col_ptr[j]..self.col_ptr[j + 1] {
                values[k] = if self.row_idx[k] == j {
                    40.0 * diagonal(j)
                } else {
                    0.1 * (((k * 7) % 5) as f64 - 2.0)
                };
            }
        }
        values
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn value_index_matches_row_idx() {
        let p = Pattern::new(4, 5);
        let n = 20;
        for q in 0..n {
            for r in 0..n {
                let Some(s) = p.slot(q, r) else { continue };
                for a in 0..3 {
                    for b in 0..3 {
                        if s.i == s.j && a < b {
                            continue;
                        }
                        let k = p.value_index(s, a, b);
                        assert_eq!(p.row_idx[k], 3 * s.i + a);
                        assert!(k >= p.col_ptr[3 * s.j + b] && k < p.col_ptr[3 * s.j + b + 1]);
                    }
                }
            }
        }
        // Both ways of finding a slot (index offsets from 4 columns on, rows and columns below)
        // agree with the stencil itself on every pair.
        for (rows, cols) in [(4, 5), (5, 4), (6, 3), (3, 2), (2, 7), (1, 6)] {
            let p = Pattern::new(rows, cols);
            assert_eq!(p.deltas.is_some(), cols >= 4);
            for i in 0..rows * cols {
                for j in 0..rows * cols {
                    let (a, b) = (i.max(j), i.min(j));
                    let (dr, dc) = (
                        (a / cols) as isize - (b / cols) as isize,
                        (a % cols) as isize - (b % cols) as isize,
                    );
                    let coupled = HALF_STENCIL.contains(&(dr, dc));
                    assert_eq!(p.slot(i, j).is_some(), coupled, "{rows}x{cols} {i} {j}");
                    if let Some(s) = p.slot(i, j) {
                        assert_eq!((s.i, s.j), (a, b));
                    }
                }
            }
        }
        // 13-point stencil: interior vertex couples with 12 others.
        let p = Pattern::new(5, 5);
        let mid = 2 * 5 + 2;
        assert_eq!((0..25).filter(|&q| p.slot(mid, q).is_some()).count(), 13);
    }

    #[test]
    fn cell_slots_are_the_slots_of_the_cells_vertex_pairs() {
        let (rows, cols) = (4, 5);
        let p = Pattern::new(rows, cols);
        for tl in 0..rows * cols {
            let v = [tl, tl + 1, tl + cols, tl + cols + 1];
            let is_cell = tl % cols + 1 < cols && tl / cols + 1 < rows;
            match p.cell_slots(&v) {
                Some(slots) => {
                    assert!(is_cell, "{tl}");
                    let mut pair = 0;
                    for a in 0..4 {
                        for b in 0..=a {
                            assert_eq!(Some(slots[pair]), p.slot(v[a], v[b]), "{tl} {a} {b}");
                            pair += 1;
                        }
                    }
                }
                None => assert!(!is_cell, "{tl}"),
            }
        }
        // Four vertices that are not a cell's.
        assert_eq!(p.cell_slots(&[0, 1, 6, 7]), None);
        assert_eq!(p.cell_slots(&[0, 2, 5, 7]), None);
    }

    #[test]
    fn the_product_from_the_lower_triangle_is_the_symmetric_matrix_product() {
        let pattern = Pattern::new(4, 5);
        let values: Vec<f64> = (0..pattern.nnz())
            .map(|k| ((k * 7) % 5) as f64 - 2.0)
            .collect();
        let n = pattern.dim();
        let mut dense = vec![vec![0.0; n]; n];
        for j in 0..n {
            for k in pattern.col_ptr[j]..pattern.col_ptr[j + 1] {
                let i = pattern.row_idx[k];
                dense[i][j] = values[k];
                dense[j][i] = values[k];
            }
        }
        let x: Vec<f64> = (0..n).map(|k| (k % 7) as f64 - 3.0).collect();
        let mut y = vec![1.0; n];
        pattern.multiply_symmetric(&values, &x, &mut y);
        for i in 0..n {
            let want: f64 = (0..n).map(|j| dense[i][j] * x[j]).sum();
            assert!(
                (y[i] - want).abs() < 1e-12,
                "row {i}: {} against {want}",
                y[i]
            );
        }
    }
}
