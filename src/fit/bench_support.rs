//! One damped LM linear system at any grid size, and the two solvers on it, for
//! `benches/solver.rs` (the solver's internals are not part of the public API).
//!
//! The system is the damped normal equations `(H + 1e-3 diag(H)) s = -g` of the capture's cost
//! (default weights, inextensibility included) on a bent sheet of 0.32 x 0.24 m sampled every
//! 3 mm, from a start a few millimetres off it.

use super::problem::build_cost;
use crate::cost::scale::Discretisation;
use crate::cost::{Correspondences, Cost, DataIndex, Weights};
use crate::error::Result;
use crate::solver::cholesky::SparseCholesky;
use crate::solver::multigrid::{Multigrid, MultigridOptions};
use crate::solver::normal::{NormalEquations, NormalSink};
use crate::solver::pattern::Pattern;
use crate::{Frame, Grid};

/// A damped system with both solvers set up for it.
pub struct DampedSystem {
    pattern: Pattern,
    values: Vec<f64>,
    /// The right-hand side `-g`.
    pub rhs: Vec<f64>,
    multigrid: Multigrid,
    cholesky: Option<SparseCholesky>,
}

impl DampedSystem {
    /// The system of a `rows x cols` grid (module docs); the Cholesky is analysed only when
    /// `with_cholesky`.
    pub fn new(rows: usize, cols: usize, with_cholesky: bool) -> Result<DampedSystem> {
        let (pattern, values, rhs) = damped_system(rows, cols);
        let multigrid = Multigrid::new(&pattern, MultigridOptions::default())?;
        let cholesky = if with_cholesky {
            Some(SparseCholesky::analyse(&pattern)?)
        } else {
            None
        };
        Ok(DampedSystem {
            pattern,
            values,
            rhs,
            multigrid,
            cholesky,
        })
    }

    /// Solves by multigrid-preconditioned CG; `x` holds the right-hand side on entry. `false`
    /// when the system was not positive definite.
    pub fn solve_multigrid(&mut self, x: &mut [f64]) -> bool {
        self.multigrid.solve(&self.values, x).is_ok()
    }

    /// Solves by sparse Cholesky (numeric factorization and solve), when analysed; `false` when
    /// the system was not positive definite.
    pub fn solve_cholesky(&mut self, x: &mut [f64]) -> Option<bool> {
        let chol = self.cholesky.as_mut()?;
        Some(chol.solve(&self.pattern, &self.values, x).is_ok())
    }

    /// The multigrid's level sizes, its last CG iteration count and relative residual.
    pub fn multigrid_summary(&self) -> (Vec<usize>, usize, f64) {
        (
            self.multigrid.level_sizes(),
            self.multigrid.last.iterations,
            self.multigrid.last.relative_residual,
        )
    }
}

/// A point of the bent sheet at material coordinates `(s, t)` (metres from its centre).
fn sheet(s: f64, t: f64) -> [f64; 3] {
    let radius = 0.2;
    let angle = s / radius;
    [radius * angle.sin(), t, 1.0 + radius * (1.0 - angle.cos())]
}

/// The lower-triangular values and the right-hand side of one damped LM system.
fn damped_system(rows: usize, cols: usize) -> (Pattern, Vec<f64>, Vec<f64>) {
    let (w, h) = (0.32, 0.24);
    let mut frame = Frame::default();
    let (n, m) = ((w / 0.003) as usize, (h / 0.003) as usize);
    for i in 0..=n {
        for j in 0..=m {
            let (s, t) = (
                w * (i as f64 / n as f64 - 0.5),
                h * (j as f64 / m as f64 - 0.5),
            );
            let p = sheet(s, t);
            if i == 0 || j == 0 || i == n || j == m {
                frame.boundary.push(p);
            } else {
                frame.interior.push(p);
            }
        }
    }
    let data = DataIndex::new(&frame);
    let mut grid = Grid::zeros(rows, cols);
    for r in 0..rows {
        for c in 0..cols {
            let (s, t) = (c as f64 / (cols - 1) as f64, r as f64 / (rows - 1) as f64);
            let mut p = sheet(w * (s - 0.5) * 0.97, h * (t - 0.5) * 0.97);
            p[2] += 0.004 * (7.0 * s).sin() * (5.0 * t).cos();
            grid.positions[r * cols + c] = p;
        }
    }
    let edges = grid.edges();
    let disc = Discretisation::new(rows, cols, [w, h]);
    let rest: Vec<f64> = edges
        .iter()
        .map(|&(a, b)| {
            let (ra, ca) = (a / cols, a % cols);
            let (rb, cb) = (b / cols, b % cols);
            let dr = (ra as f64 - rb as f64) * h / (rows - 1) as f64;
            let dc = (ca as f64 - cb as f64) * w / (cols - 1) as f64;
            (dr * dr + dc * dc).sqrt()
        })
        .collect();
    let cost = build_cost(&disc, &Weights::default(), None, Some((&edges, &rest)));
    let mut corr = Correspondences::new(
        grid.inner_vertices(),
        grid.border_vertices(),
        disc.reference,
    );
    corr.refresh(&grid.positions, &data);
    damped_normal_equations(&cost, &grid, &corr)
}

/// The damped normal equations `(H + 1e-3 diag(H)) s = -g` of `cost` at `grid`'s positions with
/// correspondences `corr`: the pattern, the damped lower-triangular values and `-g`.
pub(crate) fn damped_normal_equations(
    cost: &Cost,
    grid: &Grid,
    corr: &Correspondences,
) -> (Pattern, Vec<f64>, Vec<f64>) {
    let pattern = Pattern::new(grid.rows, grid.cols);
    let mut normal = NormalEquations::new(&pattern);
    cost.evaluate_into(
        &grid.positions,
        corr,
        &mut NormalSink {
            pattern: &pattern,
            normal: &mut normal,
        },
        &mut Vec::new(),
    );
    let mut values = normal.h.clone();
    for k in 0..pattern.dim() {
        values[pattern.col_ptr[k]] *= 1.0 + 1e-3;
    }
    let rhs: Vec<f64> = normal.g.iter().map(|g| -g).collect();
    (pattern, values, rhs)
}
