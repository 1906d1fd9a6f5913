//! Levenberg-Marquardt with Marquardt's diagonal scaling and Nielsen's damping update.
//!
//! Each iteration solves `(H + mu D) delta = -g` with `H = J^T W J`, `g = J^T W r` and
//! `D = diag(H)` (floored at [`MIN_SCALING`] of its largest entry), with the linear solver of
//! [`super::linear`] on the fixed pattern. A step is accepted when the gain ratio
//! `rho = (F - F(x + delta)) / (predicted reduction)` exceeds [`MIN_GAIN_RATIO`]; then
//! `mu *= max(1/3, 1 - (2 rho - 1)^3)`, otherwise `mu` grows by a doubling factor.
//!
//! Stopping rules (first met wins): the largest gradient component falls under
//! `gradient_tolerance * length_scale`; the largest step component under
//! `step_tolerance * length_scale`; an accepted step lowers the cost by less than
//! `cost_tolerance` relative; the cost reaches zero; `max_iterations` accepted steps; the damping
//! exceeds [`MAX_DAMPING`] without an acceptable step. `length_scale` is a length of the problem (the
//! capture passes the reference spacing of `cost::scale`, fixed by the sheet's size and not by
//! the grid), so every rule is independent of the data's units and of the grid size.

use super::linear::{LinearSolver, LinearSolverKind};
use super::normal::NormalEquations;
use super::pattern::Pattern;
use crate::error::Result;
use serde::{Deserialize, Serialize};
use std::time::Instant;

/// Something LM can minimise: a cost at vertex positions, with its normal equations.
pub trait Problem {
    /// Evaluates the cost at `x` (shape (R*C, 3)) and, when given, fills `normal` (which arrives
    /// cleared) with H, g and the cost. Returns the cost.
    fn evaluate(&mut self, x: &[[f64; 3]], normal: Option<&mut NormalEquations>) -> f64;
}

/// Options of the minimiser.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct LmOptions {
    /// Maximum number of accepted steps.
    pub max_iterations: usize,
    /// Initial damping mu (relative to diag(H)).
    pub initial_damping: f64,
    /// Stop when an accepted step lowers the cost by less than this fraction.
    pub cost_tolerance: f64,
    /// Stop when the largest step component is below this many length scales (reference
    /// spacings in a capture).
    pub step_tolerance: f64,
    /// Stop when the largest gradient component is below this many length scales.
    pub gradient_tolerance: f64,
    /// Linear solver of each step (`auto`: Cholesky on small grids, multigrid on dense ones).
    #[serde(default)]
    pub linear_solver: LinearSolverKind,
}

impl Default for LmOptions {
    fn default() -> Self {
        LmOptions {
            max_iterations: 50,
            initial_damping: 1e-3,
            cost_tolerance: 1e-3,
            step_tolerance: 1e-5,
            gradient_tolerance: 1e-12,
            linear_solver: LinearSolverKind::Auto,
        }
    }
}

impl LmOptions {
    /// Checks the options' ranges, naming the offending field.
    pub fn validate(&self) -> Result<()> {
        let bad = |field: &'static str, message: &str| {
            Err(crate::DrapeError::InvalidOption {
                field,
                message: message.into(),
            })
        };
        if self.max_iterations == 0 {
            return bad("max-iterations", "must be at least 1");
        }
        if !(self.initial_damping > 0.0 && self.initial_damping.is_finite()) {
            return bad("initial-damping", "must be a positive finite number");
        }
        for (f, v) in [
            ("cost-tolerance", self.cost_tolerance),
            ("step-tolerance", self.step_tolerance),
            ("gradient-tolerance", self.gradient_tolerance),
        ] {
            if !(v >= 0.0 && v.is_finite()) {
                return bad(f, "must be a finite number >= 0");
            }
        }
        Ok(())
    }
}

/// Why the minimiser stopped.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Termination {
    /// The gradient vanished.
    GradientTolerance,
    /// The step became negligible.
    StepTolerance,
    /// The relative cost decrease became negligible.
    CostTolerance,
    /// The cost is exactly zero.
    ZeroCost,
    /// The iteration limit was reached.
    MaxIterations,
    /// No acceptable step even with very large damping (a local minimum of a non-smooth cost).
    DampingLimit,
}

/// What one minimisation did.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct LmSummary {
    /// Why it stopped.
    pub termination: Termination,
    /// Accepted steps.
    pub iterations: usize,
    /// Cost evaluations (including rejected trial steps).
    pub evaluations: usize,
    /// Numeric Cholesky factorizations.
    pub factorizations: usize,
    /// CG iterations of the multigrid solves (0 on the Cholesky path), rejected steps included.
    #[serde(default)]
    pub cg_iterations: usize,
    /// Cost at the start.
    pub cost_before: f64,
    /// Cost at the end.
    pub cost_after: f64,
    /// Seconds in numeric factorization and solve.
    pub factorization_seconds: f64,
    /// Whether the problem's last evaluation was at the returned point (false when the last
    /// trial step was rejected): then the problem's state (correspondences, per-term costs) is
    /// the result's, and need not be evaluated again.
    #[serde(default)]
    pub evaluated_at_result: bool,
}

/// Buffers reused across frames: the pattern, its symbolic factorization and the LM vectors.
pub struct Workspace {
    /// The grid's fixed pattern.
    pub pattern: Pattern,
    linear: LinearSolver,
    normal: NormalEquations,
    trial: NormalEquations,
    /// `diag(H)` saved while the damping is added to `normal.h` in place for a solve.
    diagonal: Vec<f64>,
    step: Vec<f64>,
    x_trial: Vec<[f64; 3]>,
}

impl std::fmt::Debug for Workspace {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "Workspace({}x{})", self.pattern.rows, self.pattern.cols)
    }
}

impl Workspace {
    /// Builds the pattern and its symbolic Cholesky for an R x C grid.
    pub fn new(rows: usize, cols: usize) -> Result<Workspace> {
        Self::with_solver(rows, cols, LinearSolverKind::Auto)
    }

    /// Builds the pattern and the linear solver `kind` (resolved by the grid's size).
    pub fn with_solver(rows: usize, cols: usize, kind: LinearSolverKind) -> Result<Workspace> {
        let pattern = Pattern::new(rows, cols);
        let linear = LinearSolver::new(&pattern, kind)?;
        let normal = NormalEquations::new(&pattern);
        Ok(Workspace {
            trial: normal.clone(),
            diagonal: vec![0.0; pattern.dim()],
            step: vec![0.0; pattern.dim()],
            x_trial: vec![[0.0; 3]; rows * cols],
            linear,
            normal,
            pattern,
        })
    }

    /// Sets the relative residual at which the multigrid-preconditioned CG stops (no effect on
    /// the Cholesky path, which is exact).
    pub fn set_cg_tolerance(&mut self, tolerance: f64) {
        self.linear.set_cg_tolerance(tolerance);
    }

    /// With a Cholesky solver: keep its factorization across solves as CG's preconditioner
    /// (`super::reused`; the coarse grid of coarse-to-fine fitting). Other solvers are kept.
    pub fn reuse_factorization(&mut self) -> Result<()> {
        self.linear.reuse_factorization(&self.pattern)
    }

    /// Drops a reused factorization ([`Workspace::reuse_factorization`]): the next solve
    /// factorizes.
    pub fn forget_factorization(&mut self) {
        self.linear.forget_factorization();
    }

    /// The multigrid CG's relative residual tolerance; `None` on the Cholesky path.
    pub fn cg_tolerance(&self) -> Option<f64> {
        self.linear.cg_tolerance()
    }

    /// Evaluates `problem` at `x` with its normal equations (into the buffer the next
    /// [`Workspace::minimize`] starts by overwriting); returns the cost. Their gradient is then
    /// [`Workspace::gradient`].
    pub fn evaluate(&mut self, problem: &mut dyn Problem, x: &[[f64; 3]]) -> f64 {
        self.normal.clear();
        problem.evaluate(x, Some(&mut self.normal))
    }

    /// The half-gradient `g` of the normal equations at the last point evaluated by
    /// [`Workspace::evaluate`] or accepted by [`Workspace::minimize`] (length 3 R C).
    pub fn gradient(&self) -> &[f64] {
        &self.normal.g
    }

    /// Minimises `problem` from `x` (updated in place). `length_scale` is a length of the
    /// problem in data units (the capture's reference spacing), used by the stopping rules.
    pub fn minimize(
        &mut self,
        problem: &mut dyn Problem,
        x: &mut [[f64; 3]],
        opts: &LmOptions,
        length_scale: f64,
    ) -> LmSummary {
        self.normal.clear();
        let cost = problem.evaluate(x, Some(&mut self.normal));
        let mut summary = LmSummary {
            termination: Termination::MaxIterations,
            iterations: 0,
            evaluations: 1,
            factorizations: 0,
            cg_iterations: 0,
            cost_before: cost,
            cost_after: cost,
            factorization_seconds: 0.0,
            evaluated_at_result: true,
        };
        let mut damping = Damping::new(opts.initial_damping);
        summary.termination = loop {
            if summary.iterations >= opts.max_iterations {
                break Termination::MaxIterations;
            }
            if summary.cost_after == 0.0 {
                break Termination::ZeroCost;
            }
            if self.gradient_max() <= opts.gradient_tolerance * length_scale {
                break Termination::GradientTolerance;
            }
            let step =
                self.accepted_step(problem, x, opts, length_scale, &mut damping, &mut summary);
            if let Some(termination) = step {
                break termination;
            }
        };
        summary
    }

    /// One accepted step from `x` (at cost `summary.cost_after`, normal equations in
    /// `self.normal`): damped solves with rising damping until a trial point passes the gain
    /// ratio test, then `x`, the normal equations and the summary move there. Returns the
    /// termination when a stopping rule is met on the way or by the accepted step.
    fn accepted_step(
        &mut self,
        problem: &mut dyn Problem,
        x: &mut [[f64; 3]],
        opts: &LmOptions,
        length_scale: f64,
        damping: &mut Damping,
        summary: &mut LmSummary,
    ) -> Option<Termination> {
        let floor = self.scaling_floor();
        loop {
            let Some(leftover) = self.damped_step(damping.mu, floor, summary) else {
                if !damping.raise() {
                    return Some(Termination::DampingLimit);
                }
                continue;
            };
            let step_max = self.step.iter().fold(0.0f64, |m, v| m.max(v.abs()));
            if step_max <= opts.step_tolerance * length_scale {
                return Some(Termination::StepTolerance);
            }
            let predicted = self.predicted_reduction(damping.mu, floor, leftover);
            let cost = summary.cost_after;
            let new_cost = self.evaluate_trial(problem, x);
            summary.evaluations += 1;
            summary.evaluated_at_result = false;
            let rho = if predicted > 0.0 {
                (cost - new_cost) / predicted
            } else {
                -1.0
            };
            if new_cost.is_finite() && rho > MIN_GAIN_RATIO {
                x.copy_from_slice(&self.x_trial);
                std::mem::swap(&mut self.normal, &mut self.trial);
                let relative = (cost - new_cost) / cost;
                summary.cost_after = new_cost;
                summary.iterations += 1;
                summary.evaluated_at_result = true;
                damping.accepted(rho);
                return (relative < opts.cost_tolerance).then_some(Termination::CostTolerance);
            }
            if !damping.raise() {
                return Some(Termination::DampingLimit);
            }
        }
    }

    /// The largest gradient component at the current point.
    fn gradient_max(&self) -> f64 {
        self.normal.g.iter().fold(0.0f64, |m, v| m.max(v.abs()))
    }

    /// The floor of the Marquardt scaling `D = diag(H)` at the current point:
    /// [`MIN_SCALING`] times the largest diagonal entry.
    fn scaling_floor(&self) -> f64 {
        let n = self.pattern.dim();
        let d_max = (0..n).fold(0.0f64, |m, k| m.max(self.normal.h[self.pattern.col_ptr[k]]));
        MIN_SCALING * d_max.max(f64::MIN_POSITIVE)
    }

    /// The Marquardt scaling of unknown `k`: `diag(H)_k`, at least `floor`.
    fn scaling(&self, k: usize, floor: f64) -> f64 {
        self.normal.h[self.pattern.col_ptr[k]].max(floor)
    }

    /// Solves `(H + mu D) step = -g` into `self.step`. Returns what the solve left over
    /// (`step . r`, 0 for an exact solve; see [`LinearSolver::solve`]), or `None` when the
    /// damped matrix is not positive definite or the step is not finite.
    fn damped_step(&mut self, mu: f64, floor: f64, summary: &mut LmSummary) -> Option<f64> {
        // The damping goes onto H's diagonal in place and comes off again by restoring the
        // saved entries, bit for bit: no copy of H (a matrix of `pattern.nnz()` values) per solve.
        for k in 0..self.pattern.dim() {
            let at = self.pattern.col_ptr[k];
            let h = self.normal.h[at];
            self.diagonal[k] = h;
            self.normal.h[at] = h + mu * h.max(floor);
        }
        for (s, g) in self.step.iter_mut().zip(&self.normal.g) {
            *s = -g;
        }
        let t = Instant::now();
        let solved = self
            .linear
            .solve(&self.pattern, &self.normal.h, &mut self.step);
        for (k, &h) in self.diagonal.iter().enumerate() {
            self.normal.h[self.pattern.col_ptr[k]] = h;
        }
        summary.factorization_seconds += t.elapsed().as_secs_f64();
        summary.factorizations += 1;
        summary.cg_iterations += self.linear.last_iterations();
        match solved {
            Ok(leftover) if self.step.iter().all(|v| v.is_finite()) => Some(leftover),
            _ => None,
        }
    }

    /// The cost reduction the linear model predicts for `self.step`: `-2 g.s - s.H s`, which
    /// with `(H + mu D) s = -g - r` is `-g.s + mu s.D s + s.r`, `s.r` being the solve's
    /// `leftover`.
    fn predicted_reduction(&self, mu: f64, floor: f64, leftover: f64) -> f64 {
        let mut predicted = leftover;
        for k in 0..self.pattern.dim() {
            let dk = self.scaling(k, floor);
            predicted += -self.normal.g[k] * self.step[k] + mu * dk * self.step[k] * self.step[k];
        }
        predicted
    }

    /// Evaluates the problem at `x + step` (into `self.x_trial` and `self.trial`); returns its
    /// cost.
    fn evaluate_trial(&mut self, problem: &mut dyn Problem, x: &[[f64; 3]]) -> f64 {
        for (v, (xt, xv)) in self.x_trial.iter_mut().zip(x.iter()).enumerate() {
            for d in 0..3 {
                xt[d] = xv[d] + self.step[3 * v + d];
            }
        }
        self.trial.clear();
        problem.evaluate(&self.x_trial, Some(&mut self.trial))
    }
}

/// A step is accepted when its gain ratio (actual over predicted cost reduction) exceeds this:
/// any decrease of the cost that the model also predicts, however small the ratio (the usual
/// choice of a small positive threshold; Madsen, Nielsen and Tingleff, *Methods for non-linear
/// least squares problems*, 2004, Algorithm 3.16).
pub const MIN_GAIN_RATIO: f64 = 1e-4;

/// Damping beyond which no acceptable step is looked for ([`Termination::DampingLimit`]): at
/// `mu = 1e12` the step is about `-g / (mu diag(H))`, 1e-12 of a diagonally scaled Newton step,
/// so no decrease is left to find (a local minimum of a non-smooth cost).
pub const MAX_DAMPING: f64 = 1e12;

/// Floor of the Marquardt scaling `D = diag(H)`, relative to its largest entry: an unknown
/// with no curvature of its own (a vertex no term touches) is still damped.
pub const MIN_SCALING: f64 = 1e-9;

/// Nielsen's damping schedule: `mu` and the factor `nu` it grows by after a rejection.
struct Damping {
    mu: f64,
    nu: f64,
}

impl Damping {
    fn new(mu: f64) -> Damping {
        Damping { mu, nu: 2.0 }
    }

    /// After an accepted step of gain ratio `rho`: `mu *= max(1/3, 1 - (2 rho - 1)^3)`.
    fn accepted(&mut self, rho: f64) {
        self.mu *= (1.0f64 / 3.0).max(1.0 - (2.0 * rho - 1.0).powi(3));
        self.nu = 2.0;
    }

    /// After a rejected step or a failed solve: `mu *= nu`, `nu *= 2`. False once `mu` is
    /// beyond [`MAX_DAMPING`].
    fn raise(&mut self) -> bool {
        self.mu *= self.nu;
        self.nu *= 2.0;
        self.mu <= MAX_DAMPING
    }
}
