//! A sparse Cholesky factorization reused across the LM steps of one fit, as the preconditioner
//! of conjugate gradients: the linear solver of the coarse grid of coarse-to-fine fitting
//! (`crate::fit::coarse`: 22x22 under 64x64 and 128x128, 17x17 under 32x32) under
//! `--solver auto`.
//!
//! **Why.** That grid takes about 8 LM steps a frame, and a fresh factorization of each step's
//! matrix was a tenth of the whole 64x64 capture's time (22x22: 1452 unknowns, 1.7 ms a
//! factorization against 0.13 ms a solve with it, on a 2-core machine). The matrix changes
//! little from one step to the next: the data and boundary terms add the identity on matched
//! vertices (changing where a vertex's X84 outcome does), bending and the temporal term are
//! constant, and only inextensibility's edge directions and the damping move.
//!
//! **What.** The first solve after [`Reused::forget`] factorizes and solves exactly. Every
//! later one runs CG on its own matrix, preconditioned by that factorization, until the
//! residual is under [`REUSE_TOLERANCE`] of the right-hand side's norm (the LM model reduction
//! accounts for what is left, as on the multigrid path); a solve that has not converged after
//! [`REUSE_MAX_ITERATIONS`] factorizes its matrix anew and solves exactly. The tracker forgets
//! the factorization at the start of every frame's coarse fit, so each frame's result depends
//! on that frame alone, and a resumed capture gives the same meshes.

use super::cg;
use super::cholesky::{NotPositiveDefinite, SparseCholesky};
use super::pattern::Pattern;
use crate::error::Result;

/// CG stops at this relative residual.
pub const REUSE_TOLERANCE: f64 = 1e-6;

/// A solve whose CG has not converged after this many iterations factorizes anew.
pub const REUSE_MAX_ITERATIONS: usize = 20;

/// The factorization and CG's vectors.
#[derive(Debug)]
pub struct Reused {
    cholesky: SparseCholesky,
    factored: bool,
    x: Vec<f64>,
    cg: cg::Vectors,
    /// CG iterations of the last solve (0 when it factorized at once).
    pub last_iterations: usize,
    /// Factorizations so far.
    pub factorizations: usize,
}

impl Reused {
    /// Analyses `pattern` (the symbolic factorization, once).
    pub fn new(pattern: &Pattern) -> Result<Reused> {
        let n = pattern.dim();
        Ok(Reused {
            cholesky: SparseCholesky::analyse(pattern)?,
            factored: false,
            x: vec![0.0; n],
            cg: cg::Vectors::new(n),
            last_iterations: 0,
            factorizations: 0,
        })
    }

    /// Drops the factorization: the next solve factorizes.
    pub fn forget(&mut self) {
        self.factored = false;
    }

    /// Solves `A x = rhs` in place (`values`: lower triangle in `pattern` order). Returns
    /// `x . (rhs - A x)`, zero for an exact solve.
    pub fn solve(
        &mut self,
        pattern: &Pattern,
        values: &[f64],
        rhs: &mut [f64],
    ) -> std::result::Result<f64, NotPositiveDefinite> {
        self.last_iterations = 0;
        if self.factored {
            if let Some(leftover) = self.preconditioned_cg(pattern, values, rhs) {
                return Ok(leftover);
            }
        }
        self.factored = false;
        self.factorizations += 1;
        self.cholesky
            .factorize(&pattern.col_ptr, &pattern.row_idx, values)?;
        self.factored = true;
        self.cholesky.solve_factored(rhs);
        Ok(0.0)
    }

    /// CG on `A x = rhs` preconditioned by the kept factorization; the solution into `rhs`
    /// and `x . r`, or `None` (and `rhs` untouched) when it has not converged in
    /// [`REUSE_MAX_ITERATIONS`] or `A` is not positive definite along a search direction.
    fn preconditioned_cg(
        &mut self,
        pattern: &Pattern,
        values: &[f64],
        rhs: &mut [f64],
    ) -> Option<f64> {
        self.cg.r.copy_from_slice(rhs);
        let mut system = OlderFactor {
            pattern,
            values,
            cholesky: &mut self.cholesky,
        };
        let run = cg::solve(
            &mut system,
            &mut self.x,
            &mut self.cg,
            REUSE_TOLERANCE,
            REUSE_MAX_ITERATIONS,
        );
        self.last_iterations = run.iterations;
        (run.end == cg::End::Converged).then(|| {
            rhs.copy_from_slice(&self.x);
            cg::dot(&self.x, &self.cg.r)
        })
    }
}

/// A step's matrix with an earlier step's factor as its preconditioner.
struct OlderFactor<'a> {
    pattern: &'a Pattern,
    values: &'a [f64],
    cholesky: &'a mut SparseCholesky,
}

impl cg::System for OlderFactor<'_> {
    fn multiply(&mut self, p: &[f64], q: &mut [f64]) {
        self.pattern.multiply_symmetric(self.values, p, q);
    }

    fn precondition(&mut self, r: &[f64], z: &mut [f64]) {
        z.copy_from_slice(r);
        self.cholesky.solve_factored(z);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// `|b - A x| / |b|`.
    fn relative_residual(pattern: &Pattern, values: &[f64], b: &[f64], x: &[f64]) -> f64 {
        let mut ax = vec![0.0; b.len()];
        pattern.multiply_symmetric(values, x, &mut ax);
        let r: f64 = b.iter().zip(&ax).map(|(p, q)| (p - q).powi(2)).sum();
        (r / cg::dot(b, b)).sqrt()
    }

    /// The first solve factorizes and is exact; a nearby matrix is solved by CG on the kept
    /// factorization to the tolerance, with what is left over returned; a far one, on which CG
    /// does not converge in time, is factorized anew and solved exactly; `forget` factorizes
    /// again; a matrix that is not positive definite is reported.
    #[test]
    fn the_factorization_is_reused_while_cg_converges_on_it() {
        let pattern = Pattern::new(6, 7);
        let n = pattern.dim();
        let b: Vec<f64> = (0..n).map(|k| ((k * 37 % 11) as f64 - 5.0) * 0.1).collect();
        let mut solver = Reused::new(&pattern).unwrap();
        let a = pattern.diagonally_dominant(|_| 1.0);
        let mut x = b.clone();
        assert_eq!(solver.solve(&pattern, &a, &mut x), Ok(0.0));
        assert_eq!((solver.factorizations, solver.last_iterations), (1, 0));
        assert!(relative_residual(&pattern, &a, &b, &x) < 1e-12);

        // A few per cent off the factorized matrix (as one LM step from the next).
        let near = pattern.diagonally_dominant(|j| 1.0 + 0.05 * ((j % 3) as f64 - 1.0));
        let mut x = b.clone();
        let leftover = solver.solve(&pattern, &near, &mut x).unwrap();
        assert_eq!(solver.factorizations, 1, "the factorization was reused");
        assert!((1..=REUSE_MAX_ITERATIONS).contains(&solver.last_iterations));
        let residual = relative_residual(&pattern, &near, &b, &x);
        assert!(residual <= REUSE_TOLERANCE && residual > 0.0, "{residual}");
        let mut ax = vec![0.0; n];
        pattern.multiply_symmetric(&near, &x, &mut ax);
        let want: f64 = x
            .iter()
            .zip(b.iter().zip(&ax))
            .map(|(x, (b, a))| x * (b - a))
            .sum();
        assert!(
            (leftover - want).abs() <= 1e-12 * cg::dot(&b, &b),
            "{leftover} against {want}"
        );

        // Diagonal entries spread evenly in logarithm over three orders of magnitude: CG on the
        // old factorization would need far more than REUSE_MAX_ITERATIONS.
        let far = pattern.diagonally_dominant(|j| 1000f64.powf(j as f64 / n as f64));
        let mut x = b.clone();
        assert_eq!(solver.solve(&pattern, &far, &mut x), Ok(0.0));
        assert_eq!(solver.factorizations, 2);
        assert_eq!(solver.last_iterations, REUSE_MAX_ITERATIONS);
        assert!(relative_residual(&pattern, &far, &b, &x) < 1e-12);

        solver.forget();
        let mut x = b.clone();
        assert_eq!(solver.solve(&pattern, &far, &mut x), Ok(0.0));
        assert_eq!((solver.factorizations, solver.last_iterations), (3, 0));

        let mut indefinite = a.clone();
        indefinite[pattern.col_ptr[5]] = -40.0;
        solver.forget();
        let mut x = b.clone();
        assert_eq!(
            solver.solve(&pattern, &indefinite, &mut x),
            Err(NotPositiveDefinite)
        );
    }
}
