//! The sequence tracker: initialises on the first usable frame, then fits every frame starting
//! from the previous frame's result, extrapolated at constant velocity from the last two fits
//! when there are two (`super::predict`), and moved rigidly onto the new data. Holds the
//! per-sequence precomputation (sparsity pattern, symbolic Cholesky, rest lengths).
//!
//! **Tracking health.** Every fitted frame is checked: it is *lost* when fewer than 80% of the
//! inner vertices ([`MIN_INNER_INLIER_SHARE`]) or 60% of the border vertices
//! ([`MIN_BORDER_INLIER_SHARE`]) have a corresponding data point, or when its RMS residual
//! exceeds three times ([`LOST_RESIDUAL_RATIO`]) the median of the last 20 good frames
//! ([`RESIDUAL_HISTORY`]), once 3 are known ([`MIN_RESIDUAL_HISTORY`]). After
//! [`MAX_MISSED`] consecutive frames without usable data, the stale mesh is not trusted either.
//! In both cases the last good mesh is placed anew on the frame, rigidly with a wide basin
//! (`super::reinit`), and fitted from there with the sequence's rest lengths and without the
//! temporal term, so a bent sheet is re-found bent; the frame's summary says so. A *jump*
//! (the rigid pre-alignment moves a vertex more than [`JUMP_SPACINGS`] reference spacings, those
//! of the paper's 15x20 grid on the sheet, see `crate::cost::scale`) is fitted
//! from the moved mesh without the temporal term, which would otherwise hold the mesh back
//! towards where the sheet was (by lambda_t / (1 + lambda_t) of the jump).
//!
//! **Appearance keyframes.** With colour, the reference appearance is taken on the first fitted
//! frame; then every `keyframe_interval` frames, on a frame tracked without re-initialisation
//! with [`KEYFRAME_INLIERS`] of the inner and [`KEYFRAME_BORDER_INLIERS`] of the border
//! vertices matched, the cells the reference no longer explains are sampled anew
//! ([`AppearanceReference::refresh`]).
//!
//! **Files.** This one holds the tracker and a frame's path through it (follow the track,
//! place anew after a gap, start the sequence, accept or carry the result); `fitting.rs` the
//! fits themselves (placement and size-measuring fits, the full fit, the lost-fit rule, the
//! re-placement, the holes of flagged clouds); `state.rs` what is carried between frames (the
//! state saved for `--resume`, and the appearance reference with its keyframes).

mod fitting;
mod state;

pub use state::TrackerState;

use super::density::Density;
use super::init::{place_grid, regular_rest_lengths};
use super::options::CaptureOptions;
use super::problem::StageTimes;
use super::summary::{FrameStatus, FrameSummary};
use super::term_costs::TermCosts;
use crate::cost::appearance::AppearanceReference;
use crate::cost::scale::Discretisation;
use crate::cost::{Correspondences, DataIndex};
use crate::error::{DrapeError, Result};
use crate::frame::Frame;
use crate::grid::Grid;
use crate::io::color::ColorFrame;
use crate::solver::lm::{Termination, Workspace};
use std::collections::VecDeque;
use std::sync::Arc;
use std::time::Instant;

/// A keyframe of the appearance reference needs this share of inner vertices matched...
pub const KEYFRAME_INLIERS: f64 = 0.9;
/// ... and this share of border vertices.
pub const KEYFRAME_BORDER_INLIERS: f64 = 0.8;

/// Consecutive frames without usable data after which the tracker re-initialises.
pub const MAX_MISSED: usize = 3;

/// A tracked fit is lost when fewer than this share of the inner vertices (M \ E_M) have a
/// corresponding data point (X84 inliers): the sheet has slid off most of the mesh.
pub const MIN_INNER_INLIER_SHARE: f64 = 0.8;

/// A tracked fit is lost when fewer than this share of the border vertices (E_M) have a
/// corresponding boundary point: the mesh's border no longer follows the sheet's contour. Lower
/// than [`MIN_INNER_INLIER_SHARE`] because boundary detection misses parts of the contour.
pub const MIN_BORDER_INLIER_SHARE: f64 = 0.6;

/// A tracked fit is lost when its RMS residual exceeds this many times the median RMS residual
/// of the recent good frames ([`RESIDUAL_HISTORY`]).
pub const LOST_RESIDUAL_RATIO: f64 = 3.0;

/// How many of the last good frames' RMS residuals the residual rule takes the median of.
pub const RESIDUAL_HISTORY: usize = 20;

/// The residual rule ([`LOST_RESIDUAL_RATIO`]) applies once this many good frames are known.
pub const MIN_RESIDUAL_HISTORY: usize = 3;

/// Data spacings of the hole rule (`cost::correspondences::Hole`): a vertex whose nearest data
/// point is farther than this along the mesh's tangent plane has no data under it, and outline
/// points this near each other belong to one rim (`super::inner_outline`).
const HOLE_REACH_SPACINGS: f64 = 2.0;

/// A rigid pre-alignment moving some vertex farther than this many reference spacings (of a
/// 15x20 grid on the sheet, whatever the grid) is a jump.
pub const JUMP_SPACINGS: f64 = 5.0;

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

/// The sheet's rest lengths and spacing, which the fit quality is measured against
/// ([`Tracker::quality_inputs`]).
#[derive(Debug, Clone)]
pub(crate) struct QualityInputs {
    edges: Arc<[(usize, usize)]>,
    rest: Arc<[f64]>,
    spacing: f64,
}

impl QualityInputs {
    /// The quality figures of `grid` fitted to `frame` (`super::quality::measure`).
    pub(crate) fn measure(&self, grid: &Grid, frame: &Frame) -> super::quality::FitQuality {
        super::quality::measure(grid, frame, &self.edges, &self.rest, self.spacing)
    }
}

/// What survives a re-initialisation: the sheet's size and rest lengths.
#[derive(Debug, Clone)]
struct Sheet {
    /// Shared (frames in flight in a folder capture hold them, [`QualityInputs`]).
    edges: Arc<[(usize, usize)]>,
    rest: Arc<[f64]>,
    size: [f64; 2],
    disc: Discretisation,
    /// The reference spacing `disc.reference`: the length scale of every threshold.
    spacing: f64,
}

impl Sheet {
    /// The rest lengths of a flat regular `rows x cols` grid of developed size `size`.
    fn new(rows: usize, cols: usize, size: [f64; 2]) -> Sheet {
        let g = Grid::zeros(rows, cols);
        let disc = Discretisation::new(rows, cols, size);
        Sheet {
            edges: g.edges().into(),
            rest: regular_rest_lengths(&g, size).into(),
            size,
            disc,
            spacing: disc.reference,
        }
    }

    /// What a fit's quality is measured against ([`QualityInputs`]; shared, not copied).
    fn quality_inputs(&self) -> QualityInputs {
        QualityInputs {
            edges: Arc::clone(&self.edges),
            rest: Arc::clone(&self.rest),
            spacing: self.spacing,
        }
    }
}

/// One fit of a frame: positions, LM outcome, costs and correspondences at the end.
struct Fit {
    x: Vec<[f64; 3]>,
    termination: Termination,
    cost_before: TermCosts,
    cost_after: TermCosts,
    correspondences: Correspondences,
}

/// How a frame was fitted: the fit, the sheet it used, and why the mesh was placed anew or
/// the temporal term dropped, if so (the summary's `reinitialised`).
struct Step {
    fit: Fit,
    sheet: Sheet,
    reinitialised: Option<String>,
}

/// Work counters of one frame.
#[derive(Default)]
struct Work {
    iterations: usize,
    factorizations: usize,
    cg_iterations: usize,
    coarse_iterations: usize,
    /// Border vertices whose boundary target the last full fit moved (`cost::turned_edge`).
    turned_edge_vertices: usize,
}

/// Fits a grid to a sequence of frames, one at a time.
#[derive(Debug)]
pub struct Tracker {
    options: CaptureOptions,
    workspace: Workspace,
    pattern: crate::solver::pattern::Pattern,
    /// The coarse grid of coarse-to-fine fitting, when used (`super::coarse`).
    coarse: Option<super::coarse::CoarseLevel>,
    /// Inner vertices M \ E_M and border vertices E_M of the grid.
    inner: Vec<usize>,
    border: Vec<usize>,
    sheet: Option<Sheet>,
    current: Option<Grid>,
    /// The fit before `current` (see [`TrackerState::before`]).
    before: Option<Vec<[f64; 3]>>,
    density: Option<(Density, usize)>,
    placement_warning: Option<String>,
    placement: Option<super::placement::PlacementSummary>,
    missed: usize,
    residuals: VecDeque<f64>,
    /// The sheet's reference appearance, from the first fitted frame with a colour image.
    reference: Option<AppearanceReference>,
    /// The frame index and mesh `reference` was taken from.
    reference_from: Option<(usize, Vec<[f64; 3]>)>,
    /// The frame of the last keyframe (or of the reference).
    keyframe: Option<usize>,
    /// Whether a keyframe has changed `reference`.
    refreshed: bool,
    /// Leave `fit_quality` out of fitted frames' summaries, for the caller to measure
    /// ([`Tracker::quality_inputs`]; the folder capture does it on another thread).
    defer_quality: bool,
    /// The factor on the bending weight set by the first frame ([`super::folds`]; 1 when not
    /// lowered), and the note on it for the report.
    bending_factor: f64,
    folds_note: Option<String>,
}

impl Tracker {
    /// Validates the options and does the per-sequence symbolic work.
    pub fn new(options: CaptureOptions) -> Result<Tracker> {
        options.validate()?;
        let workspace =
            Workspace::with_solver(options.rows, options.cols, options.lm.linear_solver)?;
        let pattern = workspace.pattern.clone();
        let grid = Grid::zeros(options.rows, options.cols);
        let coarse = match options.coarse_to_fine {
            super::coarse::CoarseToFine::Auto => {
                super::coarse::CoarseLevel::new(options.rows, options.cols, &options.lm)?
            }
            super::coarse::CoarseToFine::Off => None,
        };
        Ok(Tracker {
            options,
            workspace,
            pattern,
            coarse,
            inner: grid.inner_vertices(),
            border: grid.border_vertices(),
            sheet: None,
            current: None,
            before: None,
            density: None,
            placement_warning: None,
            placement: None,
            missed: 0,
            residuals: VecDeque::new(),
            reference: None,
            reference_from: None,
            keyframe: None,
            refreshed: false,
            defer_quality: false,
            bending_factor: 1.0,
            folds_note: None,
        })
    }

    /// The options in use.
    pub fn options(&self) -> &CaptureOptions {
        &self.options
    }

    /// The last fitted grid, if any.
    pub fn current(&self) -> Option<&Grid> {
        self.current.as_ref()
    }

    /// Rest lengths per edge of `Grid::edges()`, once initialised.
    pub fn rest_lengths(&self) -> Option<(&[(usize, usize)], &[f64])> {
        self.sheet.as_ref().map(|s| (&s.edges[..], &s.rest[..]))
    }

    /// With `on`, fitted frames' summaries come without `fit_quality`, which the caller
    /// measures with [`Tracker::quality_inputs`] (`crate::capture` does, on another thread,
    /// while the next frame is fitted).
    pub(crate) fn defer_quality(&mut self, on: bool) {
        self.defer_quality = on;
    }

    /// What the fit quality of the last fitted frame is measured against: the rest lengths
    /// and the grid spacing.
    pub(crate) fn quality_inputs(&self) -> Option<QualityInputs> {
        self.sheet.as_ref().map(Sheet::quality_inputs)
    }

    /// The sheet's developed size `[width, height]` (along the grid's columns and rows, data
    /// units) measured on the first frame, from which the rest lengths were set.
    pub fn developed_size(&self) -> Option<[f64; 2]> {
        self.sheet.as_ref().map(|s| s.size)
    }

    /// Data points per vertex on the first fitted frame ([`super::density`]) and that frame.
    pub fn density(&self) -> Option<(Density, usize)> {
        self.density
    }

    /// The warning when the grid is denser than the data ([`super::density`]).
    pub fn density_warning(&self) -> Option<String> {
        let (d, frame) = self.density?;
        d.warning(self.options.rows, self.options.cols, frame)
    }

    /// The first frame's placement warning ([`super::placement`]): a plane placement that left
    /// the data's boundary well beyond the grid.
    pub fn placement_warning(&self) -> Option<String> {
        self.placement_warning.clone()
    }

    /// The weights the fit uses: the options', the bending times the factor the first frame
    /// set ([`super::folds`]).
    pub(crate) fn weights(&self) -> crate::cost::Weights {
        crate::cost::Weights {
            bending: self.options.weights.bending * self.bending_factor,
            ..self.options.weights
        }
    }

    /// The factor on the bending weight the first frame set ([`super::folds`]; 1 when not
    /// lowered).
    pub fn bending_factor(&self) -> f64 {
        self.bending_factor
    }

    /// The first frame's note when it lowered the bending weight for folds smaller than the
    /// sheet ([`super::folds`]).
    pub fn folds_note(&self) -> Option<String> {
        self.folds_note.clone()
    }

    /// The first frame's placement ([`super::placement`]), once initialised.
    pub fn placement(&self) -> Option<super::placement::PlacementSummary> {
        self.placement
    }

    /// Fits frame `index` (file stem `name`). `times` carries the read and boundary times.
    /// A frame that cannot be fitted (too few points, no plane, no area, a fit that is not
    /// finite) is an outcome, not an error: the previous mesh is carried (see
    /// [`Tracker::carry`]) with the reason in the summary.
    pub fn track(
        &mut self,
        index: usize,
        name: &str,
        frame: &Frame,
        times: StageTimes,
    ) -> FrameResult {
        self.track_with_color(index, name, frame, None, times)
    }

    /// [`Tracker::track`] with the frame's registered colour image, if any: the appearance
    /// term ([`crate::cost::appearance`]) joins the cost when its weight is positive, once a
    /// reference appearance has been taken (after the first fitted frame with colour). Frames
    /// placed anew are fitted without it.
    pub fn track_with_color(
        &mut self,
        index: usize,
        name: &str,
        frame: &Frame,
        color: Option<&ColorFrame>,
        times: StageTimes,
    ) -> FrameResult {
        match self.fit_frame(index, name, frame, color, times) {
            Ok(result) => result,
            Err(reason) => {
                let mut r = self.carry(index, name, reason, times);
                r.summary.points = [frame.interior.len(), frame.boundary.len()];
                r
            }
        }
    }

    /// The fitted frame, or why it cannot be fitted (the carried frame's reason, naming the
    /// frame).
    fn fit_frame(
        &mut self,
        index: usize,
        name: &str,
        frame: &Frame,
        color: Option<&ColorFrame>,
        mut times: StageTimes,
    ) -> std::result::Result<FrameResult, String> {
        let color = color.filter(|_| self.options.appearance.weight > 0.0);
        let start = Instant::now();
        let unusable = |reason: String| {
            crate::input::unusable_message(index, std::path::Path::new(name), &reason)
        };
        enough_points(frame).map_err(unusable)?;
        let t = Instant::now();
        let mut data = DataIndex::new(frame);
        times.closest_points += t.elapsed().as_secs_f64();
        let mut work = Work::default();
        let step = match (self.sheet.clone(), self.current.clone()) {
            (Some(sheet), Some(grid)) if self.missed < MAX_MISSED => {
                self.follow(frame, &mut data, sheet, &grid, color, &mut work, &mut times)
            }
            (Some(sheet), current) => self
                .place_after_gap(frame, &data, sheet, current, &mut work, &mut times)
                .map_err(unusable)?,
            (None, _) => self
                .start_sequence(index, frame, &data, &mut work, &mut times)
                .map_err(unusable)?,
        };
        if step.fit.x.iter().any(|p| p.iter().any(|v| !v.is_finite())) {
            return Err(DrapeError::Solver(format!(
                "frame {index}: the fit produced non-finite coordinates"
            ))
            .to_string());
        }
        Ok(self.accept(index, name, frame, color, step, work, times, start))
    }

    /// A frame of an ongoing track: the last fits extrapolated ([`super::predict`]), moved
    /// rigidly onto the data ([`super::prealign`]) and fitted; without the temporal term after
    /// a jump; placed anew and fitted again when the fit is lost ([`Tracker::lost`]).
    #[allow(clippy::too_many_arguments)]
    fn follow(
        &mut self,
        frame: &Frame,
        data: &mut DataIndex,
        sheet: Sheet,
        grid: &Grid,
        color: Option<&ColorFrame>,
        work: &mut Work,
        times: &mut StageTimes,
    ) -> Step {
        // Constant velocity from the last two fits (module docs of `predict`): the start of
        // the pre-alignment and the temporal term's target.
        let predicted = match &self.before {
            Some(before) => super::predict::constant_velocity(&grid.positions, before),
            None => grid.positions.clone(),
        };
        let mut x = predicted.clone();
        let t = Instant::now();
        let mut corr = self.correspondences(sheet.spacing);
        // A border match where the edge is grazing (a roll's limb) weighs less
        // (`cost::grazing`); on frames with colour the pre-alignment stays the plain one (README).
        let border_factors = (data.is_range_image() && color.is_none()).then(|| {
            let (rows, cols) = (sheet.disc.rows, sheet.disc.cols);
            crate::cost::footprint::grazing_factors(&x, rows, cols)
        });
        let moved = super::prealign::prealign(
            &mut x,
            data,
            &mut corr,
            self.options.weights.boundary,
            border_factors.as_deref(),
            sheet.spacing,
        )
        .moved;
        times.closest_points += t.elapsed().as_secs_f64();
        let t = Instant::now();
        self.split_holes(frame, &x, &sheet, data);
        times.closest_points += t.elapsed().as_secs_f64();
        // A jump: the temporal term would hold the mesh back towards where the sheet
        // was, so this frame is fitted without it, from the rigidly moved mesh.
        let mut reinitialised = None;
        let previous = if moved > JUMP_SPACINGS * sheet.spacing {
            reinitialised = Some(format!(
                "jump of {moved:.3} ({:.1} reference spacings); temporal term dropped for this frame",
                moved / sheet.spacing
            ));
            None
        } else {
            Some(predicted.as_slice())
        };
        let fit = self.fit(x, previous, &sheet, data, color, work, times);
        match self.lost(&fit) {
            None => Step {
                fit,
                sheet,
                reinitialised,
            },
            Some(why) => {
                let x = self.place_last_shape(frame, data, &grid.positions, &sheet);
                Step {
                    fit: self.fit(x, None, &sheet, data, None, work, times),
                    sheet,
                    reinitialised: Some(format!(
                        "tracking lost ({why}); the last good mesh placed anew"
                    )),
                }
            }
        }
    }

    /// The first usable frame after [`MAX_MISSED`] frames without usable data: the last good
    /// mesh placed anew ([`Tracker::place_last_shape`]), or a fresh placement when there is
    /// none, fitted with the sheet's rest lengths and without the temporal term.
    fn place_after_gap(
        &mut self,
        frame: &Frame,
        data: &DataIndex,
        sheet: Sheet,
        current: Option<Grid>,
        work: &mut Work,
        times: &mut StageTimes,
    ) -> std::result::Result<Step, String> {
        let x = match current {
            Some(g) => self.place_last_shape(frame, data, &g.positions, &sheet),
            None => {
                place_grid(frame, self.options.rows, self.options.cols)?
                    .grid
                    .positions
            }
        };
        let reinitialised = Some(format!(
            "{} frames without usable data; the last good mesh placed anew",
            self.missed
        ));
        Ok(Step {
            fit: self.fit(x, None, &sheet, data, None, work, times),
            sheet,
            reinitialised,
        })
    }

    /// The first fitted frame of the sequence: placement and rest lengths
    /// ([`Tracker::initialise`]), the full fit, and the data density on the fitted mesh.
    fn start_sequence(
        &mut self,
        index: usize,
        frame: &Frame,
        data: &DataIndex,
        work: &mut Work,
        times: &mut StageTimes,
    ) -> std::result::Result<Step, String> {
        let (x, mut sheet) = self.initialise(frame, data, work, times)?;
        // The first frame is fitted on the grid alone (`super::coarse`): it starts from the
        // converged size-measuring fit, and a coarse correction there moved the mesh along the
        // sheet (64x64 against 15x20 on one `bend` frame: 0.90 mm RMS apart, against 0.74).
        let mut coarse = self.coarse.take();
        let mut fit = self.fit(x, None, &sheet, data, None, work, times);
        if let Some(note) = self.lower_bending_for_folds(frame, &sheet, &fit.x) {
            // Placed and sized again with the lowered bending: the stiffer fits had flattened
            // the folds, and a flattened fold is shorter (0.6 x 0.45 m wave over 60 frames:
            // 0.83 -> 0.67 mm RMS, 99.59 -> 99.92 % completeness, against the size measured
            // with the given bending).
            self.coarse = coarse;
            let x;
            (x, sheet) = self.initialise(frame, data, work, times)?;
            coarse = self.coarse.take();
            fit = self.fit(x, None, &sheet, data, None, work, times);
            self.folds_note = Some(note);
        }
        self.coarse = coarse;
        let (rows, cols) = (self.options.rows, self.options.cols);
        let fitted = Grid {
            rows,
            cols,
            positions: fit.x.clone(),
        };
        self.density = Some((Density::measure(&fitted, &frame.interior), index));
        Ok(Step {
            fit,
            sheet,
            reinitialised: None,
        })
    }

    /// On the first frame, fitted at `x`: lowers the bending weight for folds smaller than the
    /// sheet when the rule of [`super::folds`] says so, and returns the note on it.
    fn lower_bending_for_folds(
        &mut self,
        frame: &Frame,
        sheet: &Sheet,
        x: &[[f64; 3]],
    ) -> Option<String> {
        let noise = frame
            .noise
            .filter(|&n| self.options.fold_bending && n < super::folds::MAX_NOISE)?;
        let factor = super::folds::bending_factor(sheet.disc.reference)?;
        let (rows, cols) = (self.options.rows, self.options.cols);
        let grid = Grid {
            rows,
            cols,
            positions: x.to_vec(),
        };
        let distance = sheet
            .quality_inputs()
            .measure(&grid, frame)
            .data_to_mesh_rms;
        if !super::folds::unexplained(distance, noise) {
            return None;
        }
        self.bending_factor = factor;
        Some(format!(
            "the first frame's data lay {:.2} mm RMS from the mesh, {:.1}x the depth noise \
             ({:.2} mm): folds smaller than this {:.2} x {:.2} m sheet, so the bending weight \
             is lowered {} -> {:.3}, the bending of the default 0.32 x 0.24 m sheet (README, \
             \"Sheet size and the bending weight\"; --bending-weight keeps a weight as given)",
            1e3 * distance,
            distance / noise,
            1e3 * noise,
            sheet.size[0],
            sheet.size[1],
            self.options.weights.bending,
            self.weights().bending,
        ))
    }

    /// Takes a finite fit as the frame's result: its summary (with the fit's quality), the
    /// residual history, the reference appearance when none is taken yet, and the meshes the
    /// next frame starts from.
    #[allow(clippy::too_many_arguments)]
    fn accept(
        &mut self,
        index: usize,
        name: &str,
        frame: &Frame,
        color: Option<&ColorFrame>,
        step: Step,
        work: Work,
        mut times: StageTimes,
        start: Instant,
    ) -> FrameResult {
        let Step {
            fit,
            sheet,
            reinitialised,
        } = step;
        let (rows, cols) = (self.options.rows, self.options.cols);
        let n = rows * cols;
        let corr = &fit.correspondences;
        let inlier = corr.vertex_inliers(n);
        let distance = corr.vertex_distances(n);
        let rms_residual = rms_of_inliers(&distance, &inlier);
        let grid = Grid {
            rows,
            cols,
            positions: fit.x.clone(),
        };
        let t = Instant::now();
        let quality = (!self.defer_quality).then(|| sheet.quality_inputs().measure(&grid, frame));
        times.quality += t.elapsed().as_secs_f64();
        times.total += start.elapsed().as_secs_f64();
        let tracked = reinitialised.is_none() && self.missed == 0;
        // A frame placed anew is checked again: the placement may not have found the sheet.
        let still_lost = reinitialised.as_ref().and_then(|_| self.lost(&fit));
        let mut summary = FrameSummary {
            index,
            name: name.to_string(),
            status: FrameStatus::Fitted,
            reason: None,
            reinitialised,
            still_lost,
            points: [frame.interior.len(), frame.boundary.len()],
            termination: Some(fit.termination),
            iterations: work.iterations,
            factorizations: work.factorizations,
            cg_iterations: work.cg_iterations,
            coarse_iterations: work.coarse_iterations,
            turned_edge_vertices: work.turned_edge_vertices,
            cost_before: fit.cost_before,
            cost_after: fit.cost_after,
            inlier_share: corr.global.inlier_share(),
            boundary_inlier_share: corr.boundary.inlier_share(),
            outlier_vertices: (0..n).filter(|&v| !inlier[v]).collect(),
            rms_residual,
            times,
            fit_quality: quality,
            non_finite_points: 0,
            input_fingerprint: None,
            region: None,
        };
        self.residuals.push_back(rms_residual);
        if self.residuals.len() > RESIDUAL_HISTORY {
            self.residuals.pop_front();
        }
        summary.times.appearance += self.update_reference(
            index,
            &fit.x,
            color,
            summary.reinitialised.is_none(),
            &summary,
        );
        self.sheet = Some(sheet);
        let last = self.current.replace(grid.clone());
        self.before = last.filter(|_| tracked).map(|g| g.positions);
        self.missed = 0;
        FrameResult {
            grid: Some(grid),
            inlier,
            distance,
            summary,
        }
    }

    /// The result for a frame that could not be fitted (or read): the previous mesh carried
    /// over, or nothing when there is none yet. Counts towards [`MAX_MISSED`].
    pub fn carry(
        &mut self,
        index: usize,
        name: &str,
        reason: String,
        times: StageTimes,
    ) -> FrameResult {
        self.missed += 1;
        self.before = None;
        let grid = self.current.clone();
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
                reinitialised: None,
                still_lost: None,
                points: [0, 0],
                termination: None,
                iterations: 0,
                factorizations: 0,
                cg_iterations: 0,
                coarse_iterations: 0,
                turned_edge_vertices: 0,
                cost_before: TermCosts::default(),
                cost_after: TermCosts::default(),
                inlier_share: 0.0,
                boundary_inlier_share: 0.0,
                outlier_vertices: Vec::new(),
                rms_residual: 0.0,
                times,
                fit_quality: None,
                non_finite_points: 0,
                input_fingerprint: None,
                region: None,
            },
        }
    }
}

/// Why `frame` has too few points to fit, if it has.
fn enough_points(frame: &Frame) -> std::result::Result<(), String> {
    if frame.interior.len() < 10 || frame.boundary.len() < 3 {
        return Err(format!(
            "too few points to fit ({} surface, {} boundary)",
            frame.interior.len(),
            frame.boundary.len()
        ));
    }
    Ok(())
}

/// RMS of `distance` over the vertices flagged in `inlier` (0 when none).
fn rms_of_inliers(distance: &[f64], inlier: &[bool]) -> f64 {
    let (mut sum, mut count) = (0.0, 0usize);
    for (d, &k) in distance.iter().zip(inlier) {
        if k {
            sum += d * d;
            count += 1;
        }
    }
    if count > 0 {
        (sum / count as f64).sqrt()
    } else {
        0.0
    }
}
