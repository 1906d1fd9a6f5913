//! Per-frame summaries, as written to `report.json`.

use super::problem::StageTimes;
use super::quality::FitQuality;
use super::term_costs::TermCosts;
use crate::solver::lm::Termination;
use serde::{Deserialize, Serialize};

/// What happened to a frame.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum FrameStatus {
    /// The grid was fitted to this frame's data.
    Fitted,
    /// The frame could not be fitted; the previous frame's mesh was carried over.
    Carried,
    /// The frame could not be fitted and there was no previous mesh: no output for it.
    Skipped,
}

/// Everything the report says about one frame.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct FrameSummary {
    /// Position in the sequence, from 0.
    pub index: usize,
    /// Input file stem.
    pub name: String,
    /// Fitted, carried or skipped.
    pub status: FrameStatus,
    /// Why the frame was carried or skipped.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub reason: Option<String>,
    /// Set when tracking was lost and the grid was placed anew on this frame: why.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub reinitialised: Option<String>,
    /// Set when the frame was placed anew (after lost tracking, a gap or a jump) and its fit is
    /// still lost by the tracking-health rule: why. Its mesh may be off the sheet.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub still_lost: Option<String>,
    /// Data points used: non-boundary and boundary.
    pub points: [usize; 2],
    /// LM termination reason (fitted frames).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub termination: Option<Termination>,
    /// Accepted LM steps (on the first frame: both stages of initialisation).
    pub iterations: usize,
    /// Numeric Cholesky factorizations, rejected steps included (on a dense grid, the
    /// multigrid solves on the grid: each one factorizes only its coarsest level).
    pub factorizations: usize,
    /// CG iterations of those solves on the grid (multigrid, `solver::multigrid`; 0 on the
    /// Cholesky path): a count of the linear-solve work that does not depend on the machine.
    #[serde(default)]
    pub cg_iterations: usize,
    /// Accepted LM steps on the coarse grids of a coarse-to-fine fit (`fit::coarse`; 0 when
    /// the grid is fitted alone), not counted in `iterations`.
    #[serde(default)]
    pub coarse_iterations: usize,
    /// Border vertices whose boundary target the full fit moved out at an edge turned past 60
    /// degrees from the sensor (`cost::turned_edge`: dense grids on range images); absent when
    /// none was.
    #[serde(default, skip_serializing_if = "is_zero")]
    pub turned_edge_vertices: usize,
    /// Cost per term before the fit, in data units squared (in JSON, `[name, value]` pairs).
    pub cost_before: TermCosts,
    /// Cost per term after the fit.
    pub cost_after: TermCosts,
    /// Share of inner vertices with a corresponding data point (X84 outcome), in [0, 1].
    pub inlier_share: f64,
    /// Share of border vertices with a corresponding boundary point, in [0, 1].
    pub boundary_inlier_share: f64,
    /// Indices of vertices without a corresponding data point.
    pub outlier_vertices: Vec<usize>,
    /// RMS distance of the inlier vertices to their closest data *points* (inner vertices to
    /// non-boundary points, border vertices to boundary points), data units: what the fit's data
    /// terms see, and what the tracking-health rule watches. It includes the gaps between data
    /// points and the boundary's jagged contour, so it is larger than the data's distance to the
    /// mesh surface; see `fit_quality.data_to_mesh_rms` for that.
    pub rms_residual: f64,
    /// Time per stage, seconds.
    pub times: StageTimes,
    /// How well the mesh explains the frame's data, without ground truth (fitted frames; see
    /// [`super::quality`]).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub fit_quality: Option<FitQuality>,
    /// Points of the input file dropped because a coordinate was NaN or infinite (invalid
    /// pixels of a real camera's export); counted in no other field.
    #[serde(default)]
    pub non_finite_points: usize,
    /// Fingerprint of the frame's input files (16 hex digits, see `io::fingerprint`), which
    /// `--resume` compares; `None` when they could not be read.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub input_fingerprint: Option<String>,
    /// The region of the frame taken as the sheet: size, distance, share of the frame, contour
    /// classes, and whether another candidate came close.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub region: Option<crate::boundary::region::Region>,
}

/// Whether a count is zero (a field left out of the report then).
fn is_zero(n: &usize) -> bool {
    *n == 0
}
