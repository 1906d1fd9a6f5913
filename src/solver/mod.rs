//! Levenberg-Marquardt on the grid's sparse normal equations.
//!
//! The sparsity pattern of J^T J is fixed by the grid (a 13-point stencil of 3x3 blocks), so it is
//! built and analysed (symbolic Cholesky, or the multigrid hierarchy) once per grid size; every
//! iteration only refills values and refactors numerically ([`linear`] chooses the solver; the
//! coarse grid of coarse-to-fine fitting keeps one numeric factorization through a frame's
//! coarse fit as CG's preconditioner, `reused`).

pub(crate) mod block;
pub(crate) mod cg;
pub(crate) mod cholesky;
pub mod linear;
pub mod lm;
pub(crate) mod multigrid;
pub(crate) mod normal;
pub(crate) mod pattern;
pub(crate) mod reused;

#[cfg(test)]
mod tests;

#[cfg(test)]
mod multigrid_tests;
