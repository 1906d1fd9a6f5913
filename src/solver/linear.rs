//! The linear solver of each LM step: the sparse Cholesky reference path or the
//! multigrid-preconditioned CG for dense grids, chosen by [`LinearSolverKind`].

use super::cholesky::{NotPositiveDefinite, SparseCholesky};
use super::multigrid::{Multigrid, MultigridOptions};
use super::pattern::Pattern;
use super::reused::Reused;
use crate::error::Result;
use serde::{Deserialize, Serialize};

/// Under `auto`, grids with at least this many vertices use multigrid, smaller ones Cholesky.
/// Measured on 20 `bend` frames (CPU seconds of the whole capture, loaded 2-core machine):
/// multigrid 0.39 s against Cholesky 0.50 s at 24x32, 0.6 against 0.8 at 32x32, 3.4 against 6.4
/// at 64x64. The paper's 15x20 stays on the exact reference path.
pub const AUTO_MULTIGRID_VERTICES: usize = 700;

/// Which linear solver LM uses.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum LinearSolverKind {
    /// Cholesky below [`AUTO_MULTIGRID_VERTICES`] vertices, multigrid from there on.
    #[default]
    Auto,
    /// Sparse Cholesky (supernodal, AMD ordering): exact, the reference path.
    Cholesky,
    /// CG preconditioned by a geometric multigrid V-cycle (`super::multigrid`).
    Multigrid,
}

impl LinearSolverKind {
    /// The solver actually used on a grid of `vertices` vertices.
    pub fn resolve(self, vertices: usize) -> LinearSolverKind {
        match self {
            LinearSolverKind::Auto if vertices >= AUTO_MULTIGRID_VERTICES => {
                LinearSolverKind::Multigrid
            }
            LinearSolverKind::Auto => LinearSolverKind::Cholesky,
            other => other,
        }
    }
}

/// A linear solver set up for one pattern.
#[derive(Debug)]
pub enum LinearSolver {
    /// Exact sparse Cholesky.
    Cholesky(SparseCholesky),
    /// Multigrid-preconditioned CG.
    Multigrid(Box<Multigrid>),
    /// Cholesky reused across a fit's LM steps as CG's preconditioner (`super::reused`): the
    /// coarse grid's solver under `auto`.
    Reused(Box<Reused>),
}

impl LinearSolver {
    /// Does the per-pattern (symbolic) work for `kind` (resolved by the grid's size).
    pub fn new(pattern: &Pattern, kind: LinearSolverKind) -> Result<LinearSolver> {
        Ok(match kind.resolve(pattern.rows * pattern.cols) {
            LinearSolverKind::Multigrid => LinearSolver::Multigrid(Box::new(Multigrid::new(
                pattern,
                MultigridOptions::default(),
            )?)),
            _ => LinearSolver::Cholesky(SparseCholesky::analyse(pattern)?),
        })
    }

    /// The kind in use (the reused factorization is a Cholesky).
    pub fn kind(&self) -> LinearSolverKind {
        match self {
            LinearSolver::Cholesky(_) | LinearSolver::Reused(_) => LinearSolverKind::Cholesky,
            LinearSolver::Multigrid(_) => LinearSolverKind::Multigrid,
        }
    }

    /// A Cholesky solver becomes one that reuses its factorization
    /// ([`LinearSolver::Reused`], for `pattern`); other solvers are kept.
    pub fn reuse_factorization(&mut self, pattern: &Pattern) -> Result<()> {
        if let LinearSolver::Cholesky(_) = self {
            *self = LinearSolver::Reused(Box::new(Reused::new(pattern)?));
        }
        Ok(())
    }

    /// Drops a reused factorization (the next solve factorizes); no effect on other solvers.
    pub fn forget_factorization(&mut self) {
        if let LinearSolver::Reused(r) = self {
            r.forget();
        }
    }

    /// Sets the multigrid CG's relative residual tolerance (the Cholesky path is exact).
    pub fn set_cg_tolerance(&mut self, tolerance: f64) {
        if let LinearSolver::Multigrid(m) = self {
            m.set_tolerance(tolerance);
        }
    }

    /// The multigrid CG's relative residual tolerance; `None` for Cholesky.
    pub fn cg_tolerance(&self) -> Option<f64> {
        match self {
            LinearSolver::Multigrid(m) => Some(m.tolerance()),
            LinearSolver::Cholesky(_) | LinearSolver::Reused(_) => None,
        }
    }

    /// CG iterations of the last solve; 0 for Cholesky.
    pub fn last_iterations(&self) -> usize {
        match self {
            LinearSolver::Multigrid(m) => m.last.iterations,
            LinearSolver::Reused(r) => r.last_iterations,
            LinearSolver::Cholesky(_) => 0,
        }
    }

    /// Solves `A x = rhs` in place (`values`: lower triangle in `pattern` order). Returns
    /// `x . (rhs - A x)`, zero for an exact solve.
    pub fn solve(
        &mut self,
        pattern: &Pattern,
        values: &[f64],
        rhs: &mut [f64],
    ) -> std::result::Result<f64, NotPositiveDefinite> {
        match self {
            LinearSolver::Cholesky(c) => c.solve(pattern, values, rhs).map(|()| 0.0),
            LinearSolver::Multigrid(m) => m.solve(values, rhs),
            LinearSolver::Reused(r) => r.solve(pattern, values, rhs),
        }
    }
}
