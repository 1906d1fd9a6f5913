//! Levenberg-Marquardt on the grid's sparse normal equations.
//!
//! The sparsity pattern of J^T J is fixed by the grid (a 13-point stencil of 3x3 blocks), so it is
//! built and analysed (symbolic Cholesky) once per grid size; every iteration only refills values
//! and refactors numerically.

pub mod cholesky;
pub mod lm;
pub mod normal;
pub mod pattern;

#[cfg(test)]
mod tests;
