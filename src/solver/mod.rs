//! Levenberg-Marquardt on the grid's sparse normal equations.
//!
//! The sparsity pattern of J^T J is fixed by the grid (a 13-point stencil of 3x3 blocks), so it is
//! built and analysed (symbolic Cholesky, or the multigrid hierarchy) once per grid size; every
//! iteration only refills values and refactors numerically ([`linear`] chooses the solver).

pub mod block;
pub mod cholesky;
pub mod linear;
pub mod lm;
pub mod multigrid;
pub mod normal;
pub mod pattern;

#[cfg(test)]
mod tests;

#[cfg(test)]
mod multigrid_tests;
