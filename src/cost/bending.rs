//! Spatial smoothness (eq. 5): the bending energy of the geometry image by finite differences,
//! `sum (M_uu)^2 + 2 (M_uv)^2 + (M_vv)^2` with u along rows, v along columns. The paper writes
//! it in grid-index units (du = dv = 1); drape weights each kind of difference by `metric` so
//! that the sum is the area integral of the squared second derivatives in the sheet's rest
//! metric (see [`super::scale`]); `metric = [1, 1, 1]` is the paper's form.
//!
//! `M_uu` and `M_vv` are central second differences at the vertices where they are defined;
//! `M_uv` is the cell-centred mixed difference `m(r+1,c+1) - m(r+1,c) - m(r,c+1) + m(r,c)`. The
//! energy is `vect(M)^T K vect(M)` with K fixed and sparse (a 13-point stencil).

use super::{Correspondences, ResidualSink, Term};

/// e_s on an R x C grid, with weight lambda_s.
#[derive(Debug, Clone, Copy)]
pub struct Bending {
    /// Grid rows R.
    pub rows: usize,
    /// Grid columns C.
    pub cols: usize,
    /// lambda_s.
    pub weight: f64,
    /// Factors of the second differences across rows (`M_uu`), across columns (`M_vv`) and of
    /// the mixed one (`M_uv`), from [`super::scale::Discretisation::bending_weights`].
    pub metric: [f64; 3],
}

impl Term for Bending {
    fn name(&self) -> &'static str {
        "bending"
    }

    fn evaluate(&self, x: &[[f64; 3]], _: &Correspondences, sink: &mut dyn ResidualSink) {
        let (rows, cols) = (self.rows, self.cols);
        let id = |r: usize, c: usize| r * cols + c;
        let combo = |vs: &[usize], cs: &[f64]| {
            let mut r = [0.0; 3];
            for (&v, &k) in vs.iter().zip(cs) {
                for d in 0..3 {
                    r[d] += k * x[v][d];
                }
            }
            r
        };
        const SECOND: [f64; 3] = [1.0, -2.0, 1.0];
        const MIXED: [f64; 4] = [1.0, -1.0, -1.0, 1.0];
        for r in 0..rows {
            for c in 0..cols {
                if r > 0 && r + 1 < rows {
                    let vs = [id(r - 1, c), id(r, c), id(r + 1, c)];
                    sink.linear(
                        self.weight * self.metric[0],
                        &vs,
                        &SECOND,
                        combo(&vs, &SECOND),
                    );
                }
                if c > 0 && c + 1 < cols {
                    let vs = [id(r, c - 1), id(r, c), id(r, c + 1)];
                    sink.linear(
                        self.weight * self.metric[1],
                        &vs,
                        &SECOND,
                        combo(&vs, &SECOND),
                    );
                }
                if r + 1 < rows && c + 1 < cols {
                    let vs = [id(r + 1, c + 1), id(r + 1, c), id(r, c + 1), id(r, c)];
                    sink.linear(
                        2.0 * self.weight * self.metric[2],
                        &vs,
                        &MIXED,
                        combo(&vs, &MIXED),
                    );
                }
            }
        }
    }
}
