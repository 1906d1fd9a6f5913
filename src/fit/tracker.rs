//! The sequence tracker: initialises on the first usable frame, then fits every frame starting
//! from the previous frame's result. Holds the per-sequence precomputation (sparsity pattern,
//! symbolic Cholesky, rest lengths).

use super::init::{developed_size, place_grid, regular_rest_lengths};
use super::options::CaptureOptions;
use super::problem::{build_cost, FrameProblem, StageTimes};
use super::summary::{FrameStatus, FrameSummary};
use crate::cost::{Correspondences, DataIndex};
use crate::error::{DrapeError, Result};
use crate::frame::Frame;
use crate::grid::Grid;
use crate::solver::lm::{Problem, Workspace};
use std::time::Instant;

/// The outcome of one frame.
#[derive(Debug, Clone)]
pub struct FrameResult {
    /// The fitted (or carried) grid; `None` for a skipped frame.
    pub grid: Option<Grid>,
    /// Per vertex: has a corresponding data point (X84 outcome). Length R*C, empty when skipped.
    pub inlier: Vec<bool>,
    /// Per vertex: distance to its closest data point, data units. Length R*C, empty when skipped.
    pub distance: Vec<f64>,
    /// The report entry.
    pub summary: FrameSummary,
}

/// Sequence state after initialisation.
#[derive(Debug, Clone)]
struct Tracked {
    grid: Grid,
    edges: Vec<(usize, usize)>,
    rest: Vec<f64>,
    size: [f64; 2],
    spacing: f64,
}

/// Fits a grid to a sequence of frames, one at a time.
#[derive(Debug)]
pub struct Tracker {
    options: CaptureOptions,
    workspace: Workspace,
    pattern: crate::solver::pattern::Pattern,
    state: Option<Tracked>,
}

impl Tracker {
    /// Validates the options and does the per-sequence symbolic work.
    pub fn new(options: CaptureOptions) -> Result<Tracker> {
        options.validate()?;
        let workspace = Workspace::new(options.rows, options.cols)?;
        let pattern = workspace.pattern.clone();
        Ok(Tracker {
            options,
            workspace,
            pattern,
            state: None,
        })
    }

    /// The options in use.
    pub fn options(&self) -> &CaptureOptions {
        &self.options
    }

    /// The last fitted grid, if any.
    pub fn current(&self) -> Option<&Grid> {
        self.state.as_ref().map(|s| &s.grid)
    }

    /// Rest lengths per edge of `Grid::edges()`, once initialised.
    pub fn rest_lengths(&self) -> Option<(&[(usize, usize)], &[f64])> {
        self.state
            .as_ref()
            .map(|s| (s.edges.as_slice(), s.rest.as_slice()))
    }

    /// The sheet's developed size `[width, height]` (along the grid's columns and rows, data
    /// units) measured on the first frame, from which the rest lengths were set.
    pub fn developed_size(&self) -> Option<[f64; 2]> {
        self.state.as_ref().map(|s| s.size)
    }

    /// Forgets the sequence state: the next frame initialises again.
    pub fn reset(&mut self) {
        self.state = None;
    }

    /// Fits frame `index` (file stem `name`). `times` carries the read and boundary times.
    /// Fails only when the frame cannot be fitted at all (no plane, no area); the caller then
    /// treats it as unusable.
    pub fn track(
        &mut self,
        index: usize,
        name: &str,
        frame: &Frame,
        mut times: StageTimes,
    ) -> Result<FrameResult> {
        let start = Instant::now();
        let unusable = |message: String| DrapeError::Unusable {
            path: name.into(),
            frame: index,
            message,
        };
        if frame.interior.len() < 10 || frame.boundary.len() < 3 {
            return Err(unusable(format!(
                "too few points to fit ({} surface, {} boundary)",
                frame.interior.len(),
                frame.boundary.len()
            )));
        }
        let t = Instant::now();
        let data = DataIndex::new(frame);
        let index_seconds = t.elapsed().as_secs_f64();
        let (rows, cols) = (self.options.rows, self.options.cols);
        let mut iterations = 0;
        let mut factorizations = 0;
        let mut lm_factorization = 0.0;
        let (mut x, previous, tracked) = match self.state.take() {
            Some(s) => {
                let mut x = s.grid.positions.clone();
                let t = Instant::now();
                let mut corr = self.correspondences(s.spacing);
                super::prealign::prealign(
                    &mut x,
                    &data,
                    &mut corr,
                    self.options.weights.boundary,
                    s.spacing,
                );
                times.closest_points += t.elapsed().as_secs_f64();
                (x, Some(s.grid.positions.clone()), s)
            }
            None => {
                let placement = place_grid(frame, rows, cols).map_err(|m| unusable(m))?;
                let mut x = placement.grid.positions.clone();
                let spacing = 0.5
                    * (placement.rectangle.long / (cols - 1) as f64
                        + placement.rectangle.short / (rows - 1) as f64);
                // Stage A: fit without inextensibility to measure the developed size.
                let cost = build_cost(rows, cols, &self.options.weights, None, None);
                let corr = self.correspondences(spacing);
                let mut problem = FrameProblem::new(cost, &data, corr, &self.pattern);
                let s = self
                    .workspace
                    .minimize(&mut problem, &mut x, &self.options.lm, spacing);
                iterations += s.iterations;
                factorizations += s.factorizations;
                lm_factorization += s.factorization_seconds;
                times.closest_points += problem.closest_seconds;
                times.assembly += problem.assembly_seconds;
                let mut fitted = placement.grid.clone();
                fitted.positions.clone_from(&x);
                problem.evaluate(&x, None);
                let inlier = problem.correspondences.vertex_inliers(rows * cols);
                let size = developed_size(&fitted, &inlier);
                let rest = regular_rest_lengths(&fitted, size);
                let spacing = 0.5 * (size[0] / (cols - 1) as f64 + size[1] / (rows - 1) as f64);
                let tracked = Tracked {
                    grid: placement.grid.clone(),
                    edges: fitted.edges(),
                    rest,
                    size,
                    spacing,
                };
                (x, None, tracked)
            }
        };
        let cost = build_cost(
            rows,
            cols,
            &self.options.weights,
            previous.as_deref(),
            Some((&tracked.edges, &tracked.rest)),
        );
        let corr = self.correspondences(tracked.spacing);
        let mut problem = FrameProblem::new(cost, &data, corr, &self.pattern);
        problem.evaluate(&x, None);
        let cost_before = problem.named_costs();
        let s = self
            .workspace
            .minimize(&mut problem, &mut x, &self.options.lm, tracked.spacing);
        iterations += s.iterations;
        factorizations += s.factorizations;
        lm_factorization += s.factorization_seconds;
        problem.evaluate(&x, None);
        let cost_after = problem.named_costs();
        times.closest_points += problem.closest_seconds + index_seconds;
        times.assembly += problem.assembly_seconds;
        times.factorization += lm_factorization;
        if x.iter().any(|p| p.iter().any(|v| !v.is_finite())) {
            return Err(DrapeError::Solver(format!(
                "frame {index}: the fit produced non-finite coordinates"
            )));
        }
        let n = rows * cols;
        let corr = &problem.correspondences;
        let inlier = corr.vertex_inliers(n);
        let distance = corr.vertex_distances(n);
        let (mut sum, mut count) = (0.0, 0usize);
        for (d, &k) in distance.iter().zip(&inlier) {
            if k {
                sum += d * d;
                count += 1;
            }
        }
        let grid = Grid {
            rows,
            cols,
            positions: x,
        };
        times.total += start.elapsed().as_secs_f64();
        let summary = FrameSummary {
            index,
            name: name.to_string(),
            status: FrameStatus::Fitted,
            reason: None,
            points: [frame.interior.len(), frame.boundary.len()],
            termination: Some(s.termination),
            iterations,
            factorizations,
            cost_before,
            cost_after,
            inlier_share: corr.global.inlier_share(),
            boundary_inlier_share: corr.boundary.inlier_share(),
            outlier_vertices: (0..n).filter(|&v| !inlier[v]).collect(),
            rms_residual: if count > 0 {
                (sum / count as f64).sqrt()
            } else {
                0.0
            },
            times,
        };
        self.state = Some(Tracked {
            grid: grid.clone(),
            ..tracked
        });
        Ok(FrameResult {
            grid: Some(grid),
            inlier,
            distance,
            summary,
        })
    }

    /// The result for a frame that could not be fitted: the previous mesh carried over, or
    /// nothing when there is none yet.
    pub fn carry(
        &self,
        index: usize,
        name: &str,
        reason: String,
        times: StageTimes,
    ) -> FrameResult {
        let grid = self.current().cloned();
        let status = if grid.is_some() {
            FrameStatus::Carried
        } else {
            FrameStatus::Skipped
        };
        FrameResult {
            grid,
            inlier: Vec::new(),
            distance: Vec::new(),
            summary: FrameSummary {
                index,
                name: name.to_string(),
                status,
                reason: Some(reason),
                points: [0, 0],
                termination: None,
                iterations: 0,
                factorizations: 0,
                cost_before: Vec::new(),
                cost_after: Vec::new(),
                inlier_share: 0.0,
                boundary_inlier_share: 0.0,
                outlier_vertices: Vec::new(),
                rms_residual: 0.0,
                times,
            },
        }
    }

    fn correspondences(&self, spacing: f64) -> Correspondences {
        let g = Grid::zeros(self.options.rows, self.options.cols);
        Correspondences::new(
            g.inner_vertices(),
            g.border_vertices(),
            self.options.x84_floor * spacing,
        )
    }
}
