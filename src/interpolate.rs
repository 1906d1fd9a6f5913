//! In-between meshes: blends of two captured meshes.
//!
//! Every captured mesh is the same R x C grid of material points, so any two frames are in
//! correspondence vertex by vertex and a mesh between them is a blend of the two (the paper's
//! figure 4). [`linear`] blends vertex positions; [`Isometric`] is the "more sophisticated scheme"
//! the paper leaves open: it starts from the linear blend and minimises inextensibility and
//! bending with the blend as a soft target, so edges keep their rest lengths where the linear
//! blend shortens them (a sheet turning through 90 degrees loses 29% of its width half-way).
//!
//! Missing frames (gaps in the numbering, carried or skipped frames) are filled with the same
//! blends between their nearest fitted neighbours: see [`Timeline`] ([`timeline`]). The files of
//! an interpolated sequence are written by [`crate::export::write_interpolated`].

use crate::cost::bending::Bending;
use crate::cost::inextensibility::Inextensibility;
use crate::cost::scale::Discretisation;
use crate::cost::temporal::Temporal;
use crate::cost::{Correspondences, Cost, DataIndex};
use crate::error::{DrapeError, Result};
pub mod timeline;

use crate::fit::init::regular_rest_lengths;
use crate::fit::problem::FrameProblem;
use crate::frame::Frame;
use crate::grid::Grid;
use crate::solver::lm::{LmOptions, LmSummary, Workspace};
use serde::{Deserialize, Serialize};
pub use timeline::{time_steps, Sample, SampleKind, Timeline};

/// The linear blend `(1 - t) a + t b` of two grids of the same size, vertex by vertex.
///
/// # Panics
/// When the grids differ in size (a programming error: a [`Timeline`] checks sizes on input).
pub fn linear(a: &Grid, b: &Grid, t: f64) -> Grid {
    assert_eq!(
        (a.rows, a.cols),
        (b.rows, b.cols),
        "grids of different sizes"
    );
    let positions = a
        .positions
        .iter()
        .zip(&b.positions)
        .map(|(p, q)| [0, 1, 2].map(|k| (1.0 - t) * p[k] + t * q[k]))
        .collect();
    Grid {
        rows: a.rows,
        cols: a.cols,
        positions,
    }
}

/// Weights and solver settings of the isometric interpolation. Every residual is a length, so
/// the weights are pure numbers, as in the capture's cost.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct IsometricOptions {
    /// Weight of the bending energy (the capture's lambda_s).
    pub bending: f64,
    /// Weight of the inextensibility against the rest lengths (the capture's lambda_x).
    pub inextensibility: f64,
    /// Weight of the soft target `|M - blend|^2`. Small, so that it fixes the rigid motion and
    /// the overall shape while the edge lengths are kept.
    pub target: f64,
    /// Levenberg-Marquardt settings.
    pub lm: LmOptions,
}

impl Default for IsometricOptions {
    fn default() -> Self {
        IsometricOptions {
            bending: 1.0,
            inextensibility: 10.0,
            target: 1e-3,
            lm: LmOptions {
                max_iterations: 100,
                ..LmOptions::default()
            },
        }
    }
}

/// The isometric interpolation for one grid size and one set of rest lengths: the solver's
/// pattern and symbolic factorization are built once, then [`Isometric::blend`] runs per mesh.
#[derive(Debug)]
pub struct Isometric {
    options: IsometricOptions,
    edges: Vec<(usize, usize)>,
    rest: Vec<f64>,
    disc: Discretisation,
    spacing: f64,
    workspace: Workspace,
    no_data: DataIndex,
    rows: usize,
    cols: usize,
}

impl Isometric {
    /// Precomputes for `rows x cols` grids of developed size `[width, height]` (data units; the
    /// rest lengths are `width/(C-1)` along rows, `height/(R-1)` along columns, as in the capture).
    pub fn new(
        rows: usize,
        cols: usize,
        size: [f64; 2],
        options: IsometricOptions,
    ) -> Result<Self> {
        let bad = |field, message: String| Err(DrapeError::InvalidOption { field, message });
        if rows < 2 || cols < 2 {
            return bad("grid", format!("{rows}x{cols}: each side needs 2 vertices"));
        }
        if !size.iter().all(|s| s.is_finite() && *s > 0.0) {
            return bad("developed-size", format!("{size:?} must be positive"));
        }
        for (field, w) in [
            ("bending-weight", options.bending),
            ("inextensibility-weight", options.inextensibility),
            ("target-weight", options.target),
        ] {
            if !(w.is_finite() && w >= 0.0) {
                return bad(field, format!("must be a finite number >= 0, got {w}"));
            }
        }
        options.lm.validate()?;
        let grid = Grid::zeros(rows, cols);
        Ok(Isometric {
            options,
            edges: grid.edges(),
            rest: regular_rest_lengths(&grid, size),
            disc: Discretisation::new(rows, cols, size),
            spacing: Discretisation::new(rows, cols, size).reference,
            workspace: Workspace::with_solver(rows, cols, options.lm.linear_solver)?,
            no_data: DataIndex::new(&Frame::default()),
            rows,
            cols,
        })
    }

    /// The mesh at `t` in [0, 1] between `a` and `b`: the inputs themselves at `t = 0` and
    /// `t = 1`, otherwise the minimiser of
    /// `ls*e_s + lx*e_x + target*|M - linear(a, b, t)|^2` started from the linear blend.
    pub fn blend(&mut self, a: &Grid, b: &Grid, t: f64) -> Result<(Grid, Option<LmSummary>)> {
        for g in [a, b] {
            if (g.rows, g.cols) != (self.rows, self.cols) {
                return Err(DrapeError::InvalidOption {
                    field: "grid",
                    message: format!(
                        "a {}x{} mesh given to an interpolation set up for {}x{}",
                        g.rows, g.cols, self.rows, self.cols
                    ),
                });
            }
        }
        if t <= 0.0 {
            return Ok((a.clone(), None));
        }
        if t >= 1.0 {
            return Ok((b.clone(), None));
        }
        let mut grid = linear(a, b, t);
        let o = &self.options;
        let cost = Cost {
            terms: vec![
                Box::new(Bending {
                    rows: self.rows,
                    cols: self.cols,
                    weight: o.bending,
                    metric: self.disc.bending_weights(),
                    reference: None,
                }),
                Box::new(Inextensibility {
                    edges: self.edges.clone(),
                    rest: self.rest.clone(),
                    weight: o.inextensibility,
                    edge_weights: self.disc.edge_weights(&self.edges, &self.rest),
                }),
                Box::new(Temporal {
                    previous: grid.positions.clone(),
                    weight: o.target * self.disc.area_weight(),
                }),
            ],
        };
        let corr = Correspondences::new(Vec::new(), Vec::new(), 0.0);
        let pattern = self.workspace.pattern.clone();
        let mut problem = FrameProblem::new(cost, &self.no_data, corr, &pattern);
        let summary =
            self.workspace
                .minimize(&mut problem, &mut grid.positions, &o.lm, self.spacing);
        if !grid.is_finite() {
            return Err(DrapeError::Solver(format!(
                "isometric interpolation at t = {t} produced non-finite coordinates"
            )));
        }
        Ok((grid, Some(summary)))
    }
}

/// How a mesh between captured frames is computed.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Method {
    /// Vertex positions blended linearly (the paper's figure 4).
    Linear,
    /// The linear blend made isometric ([`Isometric`]).
    Isometric,
}
