//! Sparse Cholesky of the damped normal matrix with faer: symbolic analysis once per pattern
//! (AMD ordering, supernodal), numeric factorization per iteration into reused buffers.

use super::pattern::Pattern;
use crate::error::{DrapeError, Result};
use faer::dyn_stack::{MemBuffer, MemStack, StackReq};
use faer::linalg::cholesky::llt::factor::{LltParams, LltRegularization};
use faer::sparse::linalg::cholesky::{
    factorize_symbolic_cholesky, CholeskySymbolicParams, LltRef, SymbolicCholesky,
    SymmetricOrdering,
};
use faer::sparse::{SparseColMatRef, SymbolicSparseColMatRef};
use faer::{Conj, MatMut, Par, Side, Spec};

/// A symbolic factorization plus the buffers for numeric factorizations and solves.
pub struct SparseCholesky {
    symbolic: SymbolicCholesky<usize>,
    l_values: Vec<f64>,
    buffer: MemBuffer,
}

impl std::fmt::Debug for SparseCholesky {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "SparseCholesky(n = {}, factor nnz = {})",
            self.symbolic.nrows(),
            self.l_values.len()
        )
    }
}

/// The matrix was not numerically positive definite (raise the damping and retry).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct NotPositiveDefinite;

impl SparseCholesky {
    /// Analyses the pattern once (fill-reducing ordering and symbolic factor).
    pub fn analyse(pattern: &Pattern) -> Result<SparseCholesky> {
        Self::analyse_lower(pattern.dim(), &pattern.col_ptr, &pattern.row_idx)
    }

    /// Analyses any `n x n` lower-triangular CSC pattern (row indices sorted per column).
    pub fn analyse_lower(n: usize, col_ptr: &[usize], row_idx: &[usize]) -> Result<SparseCholesky> {
        let a = SymbolicSparseColMatRef::new_checked(n, n, col_ptr, None, row_idx);
        let symbolic = factorize_symbolic_cholesky(
            a,
            Side::Lower,
            SymmetricOrdering::Amd,
            CholeskySymbolicParams::default(),
        )
        .map_err(|e| DrapeError::Solver(format!("symbolic Cholesky failed: {e:?}")))?;
        let req = StackReq::any_of(&[
            symbolic
                .factorize_numeric_llt_scratch::<f64>(Par::Seq, Spec::<LltParams, f64>::default()),
            symbolic.solve_in_place_scratch::<f64>(1, Par::Seq),
        ]);
        let l_values = vec![0.0; symbolic.len_val()];
        Ok(SparseCholesky {
            symbolic,
            l_values,
            buffer: MemBuffer::new(req),
        })
    }

    /// Factorizes the lower-triangular matrix with `values` (in `pattern` order) and solves
    /// `A x = rhs` in place.
    pub fn solve(
        &mut self,
        pattern: &Pattern,
        values: &[f64],
        rhs: &mut [f64],
    ) -> std::result::Result<(), NotPositiveDefinite> {
        self.solve_lower(&pattern.col_ptr, &pattern.row_idx, values, rhs)
    }

    /// As [`SparseCholesky::solve`], for the pattern given to [`SparseCholesky::analyse_lower`].
    pub fn solve_lower(
        &mut self,
        col_ptr: &[usize],
        row_idx: &[usize],
        values: &[f64],
        rhs: &mut [f64],
    ) -> std::result::Result<(), NotPositiveDefinite> {
        self.factorize(col_ptr, row_idx, values)?;
        self.solve_factored(rhs);
        Ok(())
    }

    /// Numeric factorization of the lower-triangular matrix with `values` on the pattern given
    /// to [`SparseCholesky::analyse_lower`], kept for [`SparseCholesky::solve_factored`].
    pub fn factorize(
        &mut self,
        col_ptr: &[usize],
        row_idx: &[usize],
        values: &[f64],
    ) -> std::result::Result<(), NotPositiveDefinite> {
        let n = col_ptr.len() - 1;
        let sym = SymbolicSparseColMatRef::new_checked(n, n, col_ptr, None, row_idx);
        let a = SparseColMatRef::new(sym, values);
        let stack = MemStack::new(&mut self.buffer);
        self.symbolic
            .factorize_numeric_llt::<f64>(
                &mut self.l_values,
                a,
                Side::Lower,
                LltRegularization::default(),
                Par::Seq,
                stack,
                Spec::default(),
            )
            .map_err(|_| NotPositiveDefinite)?;
        Ok(())
    }

    /// Solves `A x = rhs` in place with the last factorization of
    /// [`SparseCholesky::factorize`] (which must have succeeded).
    pub fn solve_factored(&mut self, rhs: &mut [f64]) {
        let n = self.symbolic.nrows();
        let llt = LltRef::new(&self.symbolic, &self.l_values);
        let stack = MemStack::new(&mut self.buffer);
        let rhs_mat = MatMut::from_column_major_slice_mut(rhs, n, 1);
        llt.solve_in_place_with_conj(Conj::No, rhs_mat, Par::Seq, stack);
    }
}
