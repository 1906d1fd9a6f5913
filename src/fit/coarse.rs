//! Coarse-to-fine fitting of dense grids: each frame's fine fit starts from a correction
//! computed on a coarse grid over the same sheet.
//!
//! **Why.** On a fine grid, Levenberg-Marquardt took more steps (5 at 15x20, 8 at 64x64, 12 at
//! 128x128) and each step costs in proportion to the vertex count or more. The steps that move
//! the sheet as a whole and slide it along itself are as well made on a coarse grid, at a
//! fraction of the cost.
//!
//! **The coarse grids** ([`coarse_size`]). A coarse grid has `(R-1)/k` rows of cells (rounded,
//! at least 2) and as many columns in proportion, over the fine grid's parameter domain (its
//! vertices need not be fine vertices): `k = 2` when that gives at most [`MAX_COARSE_VERTICES`]
//! vertices, else `k = 3` ([`MAX_COARSENING`]), and a coarse grid of [`MIN_FINE_VERTICES`] or
//! more has its own coarse grid: 64x64 -> 22x22, 128x128 -> 43x43 -> 22x22, 32x32 -> 17x17.
//! Its cost is the same continuous energy discretised on the coarse grid
//! (`crate::cost::scale`: the weights are resolution-independent), with the rest lengths of a
//! regular grid of the sheet's developed size, its own closest points, X84 and hidden vertices,
//! and the temporal target restricted from the fine one; it has no appearance term of its own
//! (with colour, that term's gradient reaches the coarse grid through the linear term below).
//!
//! **Its solver.** Under `--solver auto` the coarse grid's sparse Cholesky is factorized once
//! per frame's coarse fit and then serves as the preconditioner of CG on each later LM step's
//! matrix, to a relative residual of 1e-6 (`crate::solver::reused`; README, Speed: 64x64 about
//! 10 % faster, the meshes the same to 0.1 um).
//!
//! **Transfer.** Restriction `R` samples a fine mesh bilinearly (in grid parameters) at the
//! coarse vertices; prolongation `P` samples a coarse field bilinearly at the fine vertices.
//!
//! **The coarse correction** (first-order coherent, as in Nash's MG/OPT; the full approximation
//! scheme of nonlinear multigrid). From the fine start `x` with fine half-gradient `g`, the
//! coarse start is `y0 = R x`, and the coarse grid minimises
//! `F_c(y) + 2 (P^T g - g_c(y0)) . (y - y0)`: its own cost plus a linear term that makes its
//! gradient at `y0` the restricted fine gradient `P^T g`, so that its minimiser is a correction
//! of the fine problem and not the coarse grid's own (coarser) answer. Then
//! `x <- x + P (y - y0)`: the fine mesh keeps its own detail and takes the coarse correction,
//! and LM runs on the fine grid with its usual stopping rules (`crate::solver::lm`). A coarse
//! grid with a coarse grid of its own does the same one level down before its own LM.
//!
//! **The fine steps.** After a coarse correction, the multigrid CG of each LM step stops at
//! a relative residual of [`FINE_CG_TOLERANCE`] instead of 1e-3 (on 60 `bend` frames at 64x64:
//! the solve stage 99 -> 56 ms a frame, RMS 0.181 -> 0.185 mm, mean drift 0.94 -> 0.92 mm), and
//! the fine LM at half the cost tolerance ([`FINE_COST_TOLERANCE`]), its initial damping scaled
//! by [`fine_damping`].
//!
//! **The fine LM's damping.** LM damps each vertex's step by `mu` times its diagonal of the
//! normal equations (`crate::solver::lm`). The terms' discretisation (`crate::cost::scale`)
//! makes that diagonal resolution-dependent: relative to a vertex's data weight (`a/h0^2`),
//! the inextensibility's grows as `(h0/h)^2` and the bending's as `(h0/h)^4`, where `h` is the
//! grid's spacing and `h0` the 15x20 grid's. The damping of the default `mu` (1e-3, chosen at
//! 15x20) therefore stiffens the smooth parts of the step, which only the data and temporal
//! terms resist, more and more as the grid refines: LM then takes many short steps. After a
//! coarse correction the fine start is near the minimum, so the fine LM starts from
//! `mu * (h/h0)^3` ([`FINE_DAMPING_EXPONENT`], between the two growth rates; never above `mu`):
//! 1.7e-2 of `mu` at 64x64, 2.1e-3 at 128x128.
//!
//! Measured (README, Speed): on 60 `bend` frames at 64x64 the fine LM steps fall from 8.1 to
//! 6.4 a frame (4.2 at the full cost tolerance, with a larger worst drift), with 8 coarse steps;
//! a plain coarse start (without the linear term) left 5.9 steps at the full tolerance; two
//! cycles of coarse correction and fine steps did not lower the fine steps further; a 33x33
//! coarse grid for 64x64 was slower and less accurate; and coarse-to-fine on the first frame
//! moved the mesh along the sheet (its size-measuring fit: mean drift 0.92 -> 1.06 mm at 64x64;
//! its full fit: 0.74 -> 0.90 mm RMS from the 15x20 fit of `tests/grid_resolution.rs`), so the
//! tracker fits the first frame on the grid alone.

use super::init::regular_rest_lengths;
use super::problem::{build_cost, FrameProblem, StageTimes};
use crate::cost::scale::{Discretisation, REFERENCE_GRID};
use crate::cost::{Correspondences, DataIndex, Weights};
use crate::error::Result;
use crate::grid::Grid;
use crate::solver::linear::LinearSolverKind;
use crate::solver::lm::{LmOptions, LmSummary, Problem, Workspace};
use crate::solver::normal::NormalEquations;
use crate::solver::pattern::Pattern;

/// Grids with at least this many vertices are fitted coarse-to-fine (when enabled): the same
/// switch as the multigrid solver's (`crate::solver::linear::AUTO_MULTIGRID_VERTICES`).
pub const MIN_FINE_VERTICES: usize = 700;

/// The coarsest grid has at most this many vertices.
pub const MAX_COARSE_VERTICES: usize = 500;

/// A coarse grid has at least `1/MAX_COARSENING` of the fine grid's cells along each side.
pub const MAX_COARSENING: usize = 3;

/// CG's relative residual (`crate::solver::multigrid`) in the LM steps of a grid that has a
/// coarse level: the coarse fit has already removed the smooth part of the correction.
pub const FINE_CG_TOLERANCE: f64 = 3e-2;

/// The fine LM after a coarse correction stops at this fraction of the cost tolerance
/// (`LmOptions::cost_tolerance`): its steps are cheaper, and the extra ones lower the drift.
pub const FINE_COST_TOLERANCE: f64 = 0.5;

/// The fine LM after a coarse correction starts at its initial damping times `(h/h0)^e` with
/// this `e` ([`fine_damping`]). Measured in README, Speed ("The fine LM's damping").
pub const FINE_DAMPING_EXPONENT: f64 = 3.0;

/// The factor on the initial damping of the fine LM of a `rows x cols` grid after a coarse
/// correction: `(h/h0)^FINE_DAMPING_EXPONENT`, `h` the grid's spacing and `h0` that of the
/// 15x20 reference grid on the same sheet (`crate::cost::scale`; the ratio depends only on the
/// grid sizes), at most 1.
pub fn fine_damping(rows: usize, cols: usize) -> f64 {
    let (r0, c0) = REFERENCE_GRID;
    let h_squared = ((r0 - 1) * (c0 - 1)) as f64 / ((rows - 1) * (cols - 1)) as f64;
    h_squared.powf(0.5 * FINE_DAMPING_EXPONENT).min(1.0)
}

/// Whether dense grids are fitted coarse-to-fine.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum CoarseToFine {
    /// Coarse-to-fine from [`MIN_FINE_VERTICES`] vertices on.
    #[default]
    Auto,
    /// Every frame fitted on the grid alone.
    Off,
}

/// The coarse grid of a `rows x cols` fine grid, or `None` when the fine grid is fitted alone
/// (fewer than [`MIN_FINE_VERTICES`] vertices). See the module docs.
pub fn coarse_size(rows: usize, cols: usize) -> Option<(usize, usize)> {
    if rows * cols < MIN_FINE_VERTICES {
        return None;
    }
    let side = |n: usize, k: usize| (((n - 1) as f64 / k as f64).round() as usize).max(2) + 1;
    let by = |k: usize| (side(rows, k), side(cols, k));
    let (r, c) = by(2);
    Some(if r * c <= MAX_COARSE_VERTICES {
        (r, c)
    } else {
        by(MAX_COARSENING)
    })
}

/// Per target vertex, its four source vertices and bilinear weights.
type Stencil = Vec<[(u32, f64); 4]>;

/// The bilinear samples of a `from` grid at the vertices of a `to` grid over the same parameter
/// domain (corners onto corners).
fn bilinear(from: (usize, usize), to: (usize, usize)) -> Stencil {
    let axis = |n_from: usize, n_to: usize, i: usize| -> (usize, f64) {
        let s = i as f64 * (n_from - 1) as f64 / (n_to - 1) as f64;
        let k = (s.floor() as usize).min(n_from - 2);
        (k, s - k as f64)
    };
    let mut out = Vec::with_capacity(to.0 * to.1);
    for r in 0..to.0 {
        let (kr, tr) = axis(from.0, to.0, r);
        for c in 0..to.1 {
            let (kc, tc) = axis(from.1, to.1, c);
            let at = |dr: usize, dc: usize| ((kr + dr) * from.1 + kc + dc) as u32;
            out.push([
                (at(0, 0), (1.0 - tr) * (1.0 - tc)),
                (at(0, 1), (1.0 - tr) * tc),
                (at(1, 0), tr * (1.0 - tc)),
                (at(1, 1), tr * tc),
            ]);
        }
    }
    out
}

/// `stencil` applied to `x`: one sampled point per target vertex.
fn sample(stencil: &Stencil, x: &[[f64; 3]]) -> Vec<[f64; 3]> {
    stencil
        .iter()
        .map(|s| {
            let mut p = [0.0; 3];
            for &(v, w) in s {
                for d in 0..3 {
                    p[d] += w * x[v as usize][d];
                }
            }
            p
        })
        .collect()
}

/// What a coarse fit did.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct CoarseWork {
    /// Accepted LM steps on the coarse grid.
    pub iterations: usize,
    /// Linear solves on the coarse grid.
    pub factorizations: usize,
}

/// The rest lengths and discretisation of the coarse grid on one sheet size.
#[derive(Debug, Clone)]
struct CoarseSheet {
    size: [f64; 2],
    edges: Vec<(usize, usize)>,
    rest: Vec<f64>,
    disc: Discretisation,
}

/// A coarse problem with a linear term `2 shift . (y - origin)` added to its cost (so
/// `shift` to its half-gradient `g`): the first-order correction of the module docs.
struct Shifted<'a, 'b> {
    inner: &'a mut FrameProblem<'b>,
    shift: &'a [f64],
    origin: &'a [[f64; 3]],
}

impl Problem for Shifted<'_, '_> {
    fn evaluate(&mut self, y: &[[f64; 3]], normal: Option<&mut NormalEquations>) -> f64 {
        let mut linear = 0.0;
        for (v, (p, o)) in y.iter().zip(self.origin).enumerate() {
            for d in 0..3 {
                linear += 2.0 * self.shift[3 * v + d] * (p[d] - o[d]);
            }
        }
        match normal {
            Some(n) => {
                let cost = self.inner.evaluate(y, Some(&mut *n));
                for (g, s) in n.g.iter_mut().zip(self.shift) {
                    *g += s;
                }
                n.cost += linear;
                cost + linear
            }
            None => self.inner.evaluate(y, None) + linear,
        }
    }
}

/// The coarse grid of one fine grid size: its LM workspace, vertex lists and transfers.
#[derive(Debug)]
pub struct CoarseLevel {
    rows: usize,
    cols: usize,
    workspace: Workspace,
    pattern: Pattern,
    inner: Vec<usize>,
    border: Vec<usize>,
    /// Fine to coarse (sampling the fine mesh at the coarse vertices).
    restrict: Stencil,
    /// Coarse to fine (sampling a coarse field at the fine vertices).
    prolong: Stencil,
    sheet: Option<CoarseSheet>,
    /// The coarse problem's normal equations at the coarse start.
    coarse: NormalEquations,
    /// The next coarser level, when this one is itself dense.
    coarser: Option<Box<CoarseLevel>>,
}

impl CoarseLevel {
    /// The coarse level of a `rows x cols` fine grid (`None` below [`MIN_FINE_VERTICES`]), its
    /// linear solver chosen by `lm.linear_solver` for the coarse size.
    pub fn new(rows: usize, cols: usize, lm: &LmOptions) -> Result<Option<CoarseLevel>> {
        let Some((cr, cc)) = coarse_size(rows, cols) else {
            return Ok(None);
        };
        let mut workspace = Workspace::with_solver(cr, cc, lm.linear_solver)?;
        // Under `auto` the coarse grid's Cholesky keeps its factorization across the LM steps
        // of a frame's coarse fit (`crate::solver::reused`); `--solver cholesky` stays exact.
        if lm.linear_solver == LinearSolverKind::Auto {
            workspace.reuse_factorization()?;
        }
        let coarser = CoarseLevel::new(cr, cc, lm)?.map(Box::new);
        if coarser.is_some() {
            workspace.set_cg_tolerance(FINE_CG_TOLERANCE);
        }
        let grid = Grid::zeros(cr, cc);
        Ok(Some(CoarseLevel {
            rows: cr,
            cols: cc,
            coarse: NormalEquations::new(&workspace.pattern),
            pattern: workspace.pattern.clone(),
            workspace,
            inner: grid.inner_vertices(),
            border: grid.border_vertices(),
            restrict: bilinear((rows, cols), (cr, cc)),
            prolong: bilinear((cr, cc), (rows, cols)),
            sheet: None,
            coarser,
        }))
    }

    /// The coarse grid's size.
    pub fn size(&self) -> (usize, usize) {
        (self.rows, self.cols)
    }

    fn sheet(&mut self, size: [f64; 2]) -> CoarseSheet {
        match &self.sheet {
            Some(s) if s.size == size => s.clone(),
            _ => {
                let g = Grid::zeros(self.rows, self.cols);
                let s = CoarseSheet {
                    size,
                    edges: g.edges(),
                    rest: regular_rest_lengths(&g, size),
                    disc: Discretisation::new(self.rows, self.cols, size),
                };
                self.sheet = Some(s.clone());
                s
            }
        }
    }

    /// Minimises the fine `problem` from `x` coarse-to-fine: a coarse correction of `x`
    /// ([`CoarseLevel::fit_from`]) from the fine gradient at `x`, which
    /// [`Workspace::evaluate`] must have just computed, then LM on the fine grid with its usual
    /// stopping rules but [`FINE_COST_TOLERANCE`]. Returns the fine LM's summary and the coarse
    /// work.
    #[allow(clippy::too_many_arguments)]
    pub(crate) fn minimize(
        &mut self,
        workspace: &mut Workspace,
        problem: &mut dyn Problem,
        x: &mut [[f64; 3]],
        previous: Option<&[[f64; 3]]>,
        size: [f64; 2],
        weights: &Weights,
        lm: &LmOptions,
        x84_floor: f64,
        spacing: f64,
        data: &DataIndex,
        times: &mut StageTimes,
    ) -> (LmSummary, CoarseWork) {
        let gradient = workspace.gradient().to_vec();
        let work = self.fit_from(
            x, &gradient, previous, size, weights, lm, x84_floor, data, times,
        );
        let mut fine = *lm;
        fine.cost_tolerance *= FINE_COST_TOLERANCE;
        fine.initial_damping *= fine_damping(workspace.pattern.rows, workspace.pattern.cols);
        let tolerance = workspace.cg_tolerance();
        workspace.set_cg_tolerance(FINE_CG_TOLERANCE);
        let s = workspace.minimize(problem, x, &fine, spacing);
        if let Some(t) = tolerance {
            workspace.set_cg_tolerance(t);
        }
        (s, work)
    }

    /// Moves the fine start `x` by the prolongated displacement of a coarse fit (module docs),
    /// given the fine problem's half-gradient at `x` (length 3 R C). `size` is the sheet's
    /// developed size; `previous` the fine temporal target, if any. Stage times are added to
    /// `times`.
    #[allow(clippy::too_many_arguments)]
    fn fit_from(
        &mut self,
        x: &mut [[f64; 3]],
        gradient: &[f64],
        previous: Option<&[[f64; 3]]>,
        size: [f64; 2],
        weights: &Weights,
        lm: &LmOptions,
        x84_floor: f64,
        data: &DataIndex,
        times: &mut StageTimes,
    ) -> CoarseWork {
        // Each frame's coarse fit factorizes afresh: its result depends on the frame alone
        // (a resumed capture gives the same meshes).
        self.workspace.forget_factorization();
        let start = sample(&self.restrict, x);
        let previous = previous.map(|p| sample(&self.restrict, p));
        let mut y = start.clone();
        let sheet = self.sheet(size);
        let spacing = sheet.disc.reference;
        let cost = build_cost(
            &sheet.disc,
            weights,
            previous.as_deref(),
            Some((sheet.edges.as_slice(), sheet.rest.as_slice())),
        );
        let corr =
            Correspondences::new(self.inner.clone(), self.border.clone(), x84_floor * spacing)
                .with_layout(self.rows, self.cols);
        let mut problem = FrameProblem::new(cost, data, corr, &self.pattern);
        // The restricted fine gradient P^T g, and shift = P^T g - g_coarse(start): the coarse
        // gradient at the start becomes the restricted fine one.
        let mut restricted = vec![0.0; 3 * self.rows * self.cols];
        for (i, st) in self.prolong.iter().enumerate() {
            for &(c, w) in st {
                for d in 0..3 {
                    restricted[3 * c as usize + d] += w * gradient[3 * i + d];
                }
            }
        }
        self.coarse.clear();
        problem.evaluate(&start, Some(&mut self.coarse));
        let shift: Vec<f64> = restricted
            .iter()
            .zip(&self.coarse.g)
            .map(|(r, g)| r - g)
            .collect();
        let mut work = CoarseWork::default();
        if let Some(coarser) = self.coarser.as_mut() {
            let w = coarser.fit_from(
                &mut y,
                &restricted,
                previous.as_deref(),
                size,
                weights,
                lm,
                x84_floor,
                data,
                times,
            );
            work.iterations += w.iterations;
            work.factorizations += w.factorizations;
        }
        let mut shifted = Shifted {
            inner: &mut problem,
            shift: &shift,
            origin: &start,
        };
        let s = self.workspace.minimize(&mut shifted, &mut y, lm, spacing);
        work.iterations += s.iterations;
        work.factorizations += s.factorizations;
        times.factorization += s.factorization_seconds;
        times.closest_points += problem.closest_seconds;
        times.assembly += problem.assembly_seconds;
        if y.iter().all(|p| p.iter().all(|v| v.is_finite())) {
            let moved: Vec<[f64; 3]> = y
                .iter()
                .zip(&start)
                .map(|(a, b)| [a[0] - b[0], a[1] - b[1], a[2] - b[2]])
                .collect();
            for (p, d) in x.iter_mut().zip(sample(&self.prolong, &moved)) {
                for k in 0..3 {
                    p[k] += d[k];
                }
            }
        }
        work
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn coarse_sizes() {
        assert_eq!(coarse_size(15, 20), None);
        assert_eq!(coarse_size(64, 64), Some((22, 22)));
        // 128x128 -> 43x43 (k = 3) -> 22x22.
        assert_eq!(coarse_size(128, 128), Some((43, 43)));
        assert_eq!(coarse_size(43, 43), Some((22, 22)));
        assert_eq!(coarse_size(22, 22), None);
        let (r, c) = coarse_size(24, 32).unwrap();
        assert!(r * c <= MAX_COARSE_VERTICES && r < c, "{r}x{c}");
    }

    #[test]
    fn fine_damping_follows_the_spacing() {
        // (h/h0)^2 = (14 * 19) / ((R - 1) (C - 1)).
        assert_eq!(fine_damping(15, 20), 1.0);
        assert_eq!(fine_damping(10, 12), 1.0);
        let expected =
            |rows: usize, cols: usize| (266.0 / ((rows - 1) * (cols - 1)) as f64).powf(1.5);
        for (rows, cols) in [(32, 32), (64, 64), (96, 128), (128, 128)] {
            let f = fine_damping(rows, cols);
            assert!(
                (f / expected(rows, cols) - 1.0).abs() < 1e-12,
                "{rows}x{cols}: {f}"
            );
        }
        assert!((fine_damping(64, 64) - 1.735e-2).abs() < 1e-5);
        assert!((fine_damping(128, 128) - 2.118e-3).abs() < 1e-6);
        // Halving the spacing divides it by 2^3.
        let ratio = fine_damping(65, 65) / fine_damping(129, 129);
        assert!((ratio - 8.0).abs() < 1e-9, "{ratio}");
    }

    #[test]
    fn transfers_reproduce_affine_fields() {
        // Bilinear sampling is exact on fields affine in the grid parameters, both ways.
        let (fine, coarse) = ((37, 45), coarse_size(37, 45).unwrap());
        let field = |n: (usize, usize)| -> Vec<[f64; 3]> {
            (0..n.0 * n.1)
                .map(|v| {
                    let (s, t) = (
                        (v / n.1) as f64 / (n.0 - 1) as f64,
                        (v % n.1) as f64 / (n.1 - 1) as f64,
                    );
                    [
                        0.3 * s - 0.1 * t + 0.2,
                        0.25 * t,
                        1.0 + 0.05 * s * t * 0.0 + 0.1 * s,
                    ]
                })
                .collect()
        };
        for (from, to) in [(fine, coarse), (coarse, fine)] {
            let got = sample(&bilinear(from, to), &field(from));
            for (a, b) in got.iter().zip(field(to)) {
                assert!((0..3).all(|d| (a[d] - b[d]).abs() < 1e-12), "{a:?} {b:?}");
            }
        }
    }
}
