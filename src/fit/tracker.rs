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

use super::density::Density;
use super::init::{place_grid, regular_rest_lengths};
use super::options::CaptureOptions;
use super::problem::{build_cost, FrameProblem, StageTimes};
use super::summary::{FrameStatus, FrameSummary};
use super::term_costs::TermCosts;
use crate::cost::appearance::{Appearance, AppearanceReference};
use crate::cost::bending::{Bending, CurvatureReference};
use crate::cost::correspondences::Hole;
use crate::cost::scale::Discretisation;
use crate::cost::{Correspondences, DataIndex};
use crate::error::{DrapeError, Result};
use crate::frame::Frame;
use crate::geometry::closest::PointIndex;
use crate::grid::Grid;
use crate::io::color::ColorFrame;
use crate::solver::lm::{Problem, Termination, Workspace};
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

/// Everything the tracker carries from one frame to the next, in full precision, so that a
/// capture can stop after any frame and resume with the same result (see `capture::run_with`).
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct TrackerState {
    /// The last fitted grid's positions (R*C, row-major), if any.
    pub current: Option<Vec<[f64; 3]>>,
    /// The sheet's developed size, once initialised.
    pub developed_size: Option<[f64; 2]>,
    /// The fitted grid before `current`, when the two come from consecutive frames tracked
    /// without a re-initialisation (the prediction's second mesh).
    #[serde(default)]
    pub before: Option<Vec<[f64; 3]>>,
    /// Data points per vertex on the first fitted frame, and that frame's index.
    #[serde(default)]
    pub density: Option<(Density, usize)>,
    /// The first frame's placement warning, if any ([`super::placement::Placed::warning`]).
    #[serde(default)]
    pub placement_warning: Option<String>,
    /// The first frame's placement, once initialised.
    #[serde(default)]
    pub placement: Option<super::placement::PlacementSummary>,
    /// Consecutive frames without usable data.
    pub missed: usize,
    /// RMS residuals of the last good frames, oldest first.
    pub residuals: Vec<f64>,
    /// The frame and fitted mesh the reference appearance was taken from, if any (the
    /// reference is taken again from that frame's colour image on resume).
    #[serde(default)]
    pub appearance_from: Option<(usize, Vec<[f64; 3]>)>,
    /// The frame of the last keyframe (or of the reference), if any.
    #[serde(default)]
    pub appearance_keyframe: Option<usize>,
    /// The reference appearance once a keyframe has sampled cells anew (it can then no longer
    /// be taken again from one image).
    #[serde(default)]
    pub appearance_reference: Option<AppearanceReference>,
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

/// The free-space term of a range image's frame (`cost::free_space`) when some vertex of the
/// starting mesh `x` is grazing (turned past `cost::grazing::START_DEGREES`): none otherwise.
fn free_space(
    x: &[[f64; 3]],
    sheet: &Sheet,
    data: &DataIndex,
) -> Option<Box<dyn crate::cost::Term>> {
    use crate::cost::free_space::{FreeSpace, FreeSpaceMap, FREE_SPACE_WEIGHT};
    use crate::cost::grazing::{vertex_turned_beyond, START_DEGREES};
    let (rows, cols) = (sheet.disc.rows, sheet.disc.cols);
    let (camera, observed) = data.observed.as_ref().filter(|_| data.is_range_image())?;
    if x.len() != rows * cols
        || !(0..x.len()).any(|i| vertex_turned_beyond(x, rows, cols, i, START_DEGREES))
    {
        return None;
    }
    let map = FreeSpaceMap::new(observed)?;
    Some(Box::new(FreeSpace {
        map: Arc::new(map),
        camera: *camera,
        weight: FREE_SPACE_WEIGHT * sheet.disc.area_weight(),
        layout: (rows, cols),
    }))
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

    /// The first frame's placement ([`super::placement`]), once initialised.
    pub fn placement(&self) -> Option<super::placement::PlacementSummary> {
        self.placement
    }

    /// The state to save for a later [`Tracker::restore`].
    pub fn state(&self) -> TrackerState {
        TrackerState {
            current: self.current.as_ref().map(|g| g.positions.clone()),
            before: self.before.clone(),
            density: self.density,
            placement_warning: self.placement_warning.clone(),
            placement: self.placement,
            developed_size: self.sheet.as_ref().map(|s| s.size),
            missed: self.missed,
            residuals: self.residuals.iter().copied().collect(),
            appearance_from: self.reference_from.clone(),
            appearance_keyframe: self.keyframe,
            appearance_reference: self.reference.clone().filter(|_| self.refreshed),
        }
    }

    /// Restores a saved state (from a tracker with the same options). Errors when the state
    /// does not fit the grid size.
    pub fn restore(&mut self, state: &TrackerState) -> Result<()> {
        let (rows, cols) = (self.options.rows, self.options.cols);
        let bad = |message: String| DrapeError::InvalidOption {
            field: "resume",
            message,
        };
        if let Some(c) = &state.current {
            if c.len() != rows * cols || c.iter().any(|p| p.iter().any(|v| !v.is_finite())) {
                return Err(bad(format!("saved mesh does not fit a {rows}x{cols} grid")));
            }
        }
        self.current = state.current.as_ref().map(|p| Grid {
            rows,
            cols,
            positions: p.clone(),
        });
        self.sheet = match state.developed_size {
            Some(size) if size.iter().all(|v| v.is_finite() && *v > 0.0) => {
                Some(Sheet::new(rows, cols, size))
            }
            Some(size) => return Err(bad(format!("saved sheet size {size:?} is not positive"))),
            None => None,
        };
        self.before = match &state.before {
            Some(b) if b.len() != rows * cols => {
                return Err(bad(format!("saved mesh does not fit a {rows}x{cols} grid")))
            }
            b => b.clone(),
        };
        self.density = state.density;
        self.placement_warning = state.placement_warning.clone();
        self.placement = state.placement;
        self.missed = state.missed;
        self.residuals = state.residuals.iter().copied().collect();
        if let Some((_, p)) = &state.appearance_from {
            if p.len() != rows * cols {
                return Err(bad(format!(
                    "saved reference mesh does not fit a {rows}x{cols} grid"
                )));
            }
        }
        if let Some(r) = &state.appearance_reference {
            if r.samples
                .iter()
                .any(|s| s.vertices.iter().any(|&v| v >= rows * cols))
            {
                return Err(bad(format!(
                    "saved reference appearance does not fit a {rows}x{cols} grid"
                )));
            }
        }
        self.reference_from = state.appearance_from.clone();
        self.keyframe = state.appearance_keyframe;
        self.refreshed = state.appearance_reference.is_some();
        self.reference = state.appearance_reference.clone();
        Ok(())
    }

    /// After [`Tracker::restore`]: the frame whose colour image the reference appearance must
    /// be taken from again with [`Tracker::restore_appearance`], if any.
    pub fn appearance_frame(&self) -> Option<usize> {
        match (&self.reference, &self.reference_from) {
            (None, Some((k, _))) => Some(k).copied(),
            _ => None,
        }
    }

    /// Takes the reference appearance again from `color`, the colour image of
    /// [`Tracker::appearance_frame`], with the saved mesh: the same reference as before the
    /// interruption.
    pub fn restore_appearance(&mut self, color: Option<&ColorFrame>) {
        if let (Some((_, x)), Some(c)) = (&self.reference_from, color) {
            let (rows, cols) = (self.options.rows, self.options.cols);
            self.reference = AppearanceReference::new(x, rows, cols, c, &self.options.appearance);
        }
    }

    /// Forgets the sequence state: the next frame initialises again, rest lengths included.
    pub fn reset(&mut self) {
        self.sheet = None;
        self.current = None;
        self.before = None;
        self.missed = 0;
        self.residuals.clear();
        self.reference = None;
        self.reference_from = None;
        self.keyframe = None;
        self.refreshed = false;
    }

    /// The sheet's reference appearance, once taken.
    pub fn appearance_reference(&self) -> Option<&AppearanceReference> {
        self.reference.as_ref()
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
        );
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
        let (x, sheet) = self.initialise(frame, data, work, times)?;
        // The first frame is fitted on the grid alone (`super::coarse`): it starts from the
        // converged size-measuring fit, and a coarse correction there moved the mesh along the
        // sheet (64x64 against 15x20 on one `bend` frame: 0.90 mm RMS apart, against 0.74).
        let coarse = self.coarse.take();
        let fit = self.fit(x, None, &sheet, data, None, work, times);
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
        let mut summary = FrameSummary {
            index,
            name: name.to_string(),
            status: FrameStatus::Fitted,
            reason: None,
            reinitialised,
            points: [frame.interior.len(), frame.boundary.len()],
            termination: Some(fit.termination),
            iterations: work.iterations,
            factorizations: work.factorizations,
            cg_iterations: work.cg_iterations,
            coarse_iterations: work.coarse_iterations,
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

    /// The appearance reference after an accepted frame `index` fitted at `x`: taken from the
    /// first frame with colour, then refreshed at keyframes (every `keyframe_interval` frames, on
    /// a frame tracked well); never on a re-initialised frame (`tracked` false). Returns the
    /// seconds spent.
    fn update_reference(
        &mut self,
        index: usize,
        x: &[[f64; 3]],
        color: Option<&ColorFrame>,
        tracked: bool,
        summary: &FrameSummary,
    ) -> f64 {
        let (Some(c), true) = (color, tracked) else {
            return 0.0;
        };
        let t = Instant::now();
        let (rows, cols) = (self.options.rows, self.options.cols);
        let opts = &self.options.appearance;
        match (&mut self.reference, self.keyframe) {
            (None, _) => {
                self.reference = AppearanceReference::new(x, rows, cols, c, opts);
                self.reference_from = self.reference.as_ref().map(|_| (index, x.to_vec()));
                self.keyframe = self.reference.as_ref().map(|_| index);
            }
            (Some(r), Some(last)) => {
                let every = opts.keyframe_interval;
                if every > 0
                    && index >= last + every
                    && summary.inlier_share >= KEYFRAME_INLIERS
                    && summary.boundary_inlier_share >= KEYFRAME_BORDER_INLIERS
                {
                    if r.refresh(x, rows, cols, c, opts) > 0 {
                        self.refreshed = true;
                    }
                    self.keyframe = Some(index);
                }
            }
            (Some(_), None) => return 0.0,
        }
        t.elapsed().as_secs_f64()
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
                points: [0, 0],
                termination: None,
                iterations: 0,
                factorizations: 0,
                cg_iterations: 0,
                coarse_iterations: 0,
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

    /// First-frame placement and rest lengths (see [`super::init`] and [`super::placement`]):
    /// fits without inextensibility measure the developed size. Returns the start of the full
    /// fit.
    fn initialise(
        &mut self,
        frame: &Frame,
        data: &DataIndex,
        work: &mut Work,
        times: &mut StageTimes,
    ) -> std::result::Result<(Vec<[f64; 3]>, Sheet), String> {
        let (rows, cols) = (self.options.rows, self.options.cols);
        let mode = self.options.placement;
        // Fitted on the grid alone, also when dense: a coarse-to-fine start changes the
        // developed size this fit measures (and on 64x64 `bend` raised the mean drift from 0.92
        // to 1.06 mm).
        let boundary = super::extent::on_sheet(data.boundary.points(), &data.interior);
        let placed = super::placement::place(frame, &boundary, rows, cols, mode, |x, extent| {
            self.measuring_fit(x, extent, data, work, times)
        })?;
        self.placement_warning = placed.warning(mode);
        self.placement = Some(placed.summary(mode));
        Ok((placed.x, Sheet::new(rows, cols, placed.size)))
    }

    /// The size-measuring fit of the placement: without inextensibility, from `x`, with weights
    /// for a sheet of `extent`. Returns the fitted grid and its vertices' inlier flags.
    fn measuring_fit(
        &mut self,
        x: &mut [[f64; 3]],
        extent: [f64; 2],
        data: &DataIndex,
        work: &mut Work,
        times: &mut StageTimes,
    ) -> (Grid, Vec<bool>) {
        let (rows, cols) = (self.options.rows, self.options.cols);
        let disc = Discretisation::new(rows, cols, extent);
        let spacing = disc.reference;
        let cost = build_cost(&disc, &self.options.weights, None, None);
        let corr = self.correspondences(spacing);
        let mut problem = FrameProblem::new(cost, data, corr, &self.pattern);
        let s = self
            .workspace
            .minimize(&mut problem, x, &self.options.lm, spacing);
        work.iterations += s.iterations;
        work.factorizations += s.factorizations;
        work.cg_iterations += s.cg_iterations;
        times.factorization += s.factorization_seconds;
        if !s.evaluated_at_result {
            problem.evaluate(x, None);
        }
        times.closest_points += problem.closest_seconds;
        times.assembly += problem.assembly_seconds;
        let inlier = problem.correspondences.vertex_inliers(rows * cols);
        let fitted = Grid {
            rows,
            cols,
            positions: x.to_vec(),
        };
        (fitted, inlier)
    }

    /// The full fit of eq. (1) from `x`, with the temporal term against `previous` if given
    /// and the appearance term when `color` is given and a reference exists.
    #[allow(clippy::too_many_arguments)]
    fn fit(
        &mut self,
        mut x: Vec<[f64; 3]>,
        previous: Option<&[[f64; 3]]>,
        sheet: &Sheet,
        data: &DataIndex,
        color: Option<&ColorFrame>,
        work: &mut Work,
        times: &mut StageTimes,
    ) -> Fit {
        let appearance = match (&self.reference, color) {
            (Some(r), Some(c)) => {
                let t = Instant::now();
                let term = Appearance::new(r, &x, c, &self.options.appearance);
                times.appearance += t.elapsed().as_secs_f64();
                term
            }
            _ => None,
        };
        let mut cost = build_cost(
            &sheet.disc,
            &self.options.weights,
            previous,
            Some((&sheet.edges, &sheet.rest)),
        );
        // The visible sheet's curvature carried under a hand (`cost::bending`;
        // `Correspondences::occluded` says where).
        if data.is_range_image() {
            let (rows, cols) = (sheet.disc.rows, sheet.disc.cols);
            let reference = Arc::new(CurvatureReference::new(&x, rows, cols));
            if let Some(t) = cost.terms.iter_mut().find(|t| t.name() == "bending") {
                *t = Box::new(Bending {
                    reference: Some(reference),
                    ..super::problem::bending_term(&sheet.disc, &self.options.weights)
                });
            }
        }
        if appearance.is_some() && self.options.appearance.footprint_boundary {
            let (rows, cols) = (sheet.disc.rows, sheet.disc.cols);
            let boundary = crate::cost::footprint::FootprintBoundary::new(
                &x,
                rows,
                cols,
                self.options.weights.boundary,
                sheet.disc.border_weights(),
            );
            if let Some(t) = cost.terms.iter_mut().find(|t| t.name() == "boundary") {
                *t = Box::new(boundary);
            }
        }
        cost.terms.extend(free_space(&x, sheet, data));
        cost.terms
            .extend(appearance.map(|a| Box::new(a) as Box<dyn crate::cost::Term>));
        let corr = self.correspondences(sheet.spacing);
        let mut problem = FrameProblem::new(cost, data, corr, &self.pattern);
        // Coarse-to-fine starts from the fine normal equations at `x` (`super::coarse`).
        match self.coarse {
            Some(_) => self.workspace.evaluate(&mut problem, &x),
            None => problem.evaluate(&x, None),
        };
        let cost_before = problem.term_costs();
        let s = match self.coarse.as_mut() {
            Some(coarse) => {
                let (s, w) = coarse.minimize(
                    &mut self.workspace,
                    &mut problem,
                    &mut x,
                    previous,
                    sheet.size,
                    &self.options.weights,
                    &self.options.lm,
                    self.options.x84_floor,
                    sheet.spacing,
                    data,
                    times,
                );
                work.coarse_iterations += w.iterations;
                s
            }
            None => self
                .workspace
                .minimize(&mut problem, &mut x, &self.options.lm, sheet.spacing),
        };
        if !s.evaluated_at_result {
            problem.evaluate(&x, None);
        }
        work.iterations += s.iterations;
        work.factorizations += s.factorizations;
        work.cg_iterations += s.cg_iterations;
        times.factorization += s.factorization_seconds;
        times.closest_points += problem.closest_seconds;
        times.assembly += problem.assembly_seconds;
        Fit {
            x,
            termination: s.termination,
            cost_before,
            cost_after: problem.term_costs(),
            correspondences: problem.correspondences,
        }
    }

    /// Why a tracked fit counts as lost, or `None` when it looks healthy (module docs).
    fn lost(&self, fit: &Fit) -> Option<String> {
        let c = &fit.correspondences;
        if c.global.inlier_share() < MIN_INNER_INLIER_SHARE {
            return Some(format!(
                "{:.0}% of inner vertices matched",
                100.0 * c.global.inlier_share()
            ));
        }
        if c.boundary.inlier_share() < MIN_BORDER_INLIER_SHARE {
            return Some(format!(
                "{:.0}% of border vertices matched",
                100.0 * c.boundary.inlier_share()
            ));
        }
        if self.residuals.len() >= MIN_RESIDUAL_HISTORY {
            let mut recent: Vec<f64> = self.residuals.iter().copied().collect();
            let typical = crate::cost::x84::median_in_place(&mut recent).unwrap_or(0.0);
            let n = self.options.rows * self.options.cols;
            let rms = rms_of_inliers(&c.vertex_distances(n), &c.vertex_inliers(n));
            if typical > 0.0 && rms > LOST_RESIDUAL_RATIO * typical {
                return Some(format!(
                    "residual {rms:.3e} is {:.1} times the recent median",
                    rms / typical
                ));
            }
        }
        None
    }

    /// The last good mesh `shape` placed rigidly on the frame with a wide basin
    /// ([`super::reinit::place_shape`]): the start of a re-initialised fit.
    fn place_last_shape(
        &self,
        frame: &Frame,
        data: &DataIndex,
        shape: &[[f64; 3]],
        sheet: &Sheet,
    ) -> Vec<[f64; 3]> {
        // The wide-basin placement caps and stops in the grid's own spacing (its cells are what
        // must land on the data), not in the reference spacing of the fit's thresholds.
        let spacing = sheet
            .disc
            .row_step
            .max(sheet.disc.col_step)
            .max(sheet.spacing);
        let mut corr = self.correspondences(spacing);
        super::reinit::place_shape(
            shape,
            frame,
            data,
            &mut corr,
            self.options.weights.boundary,
            spacing,
        )
    }

    /// For a cloud with flagged boundary points (no camera, no observed depths): the flagged
    /// points that the starting mesh `x` places inside the sheet leave `data`'s boundary points
    /// for a hole's rim ([`super::inner_outline`]).
    fn split_holes(&self, frame: &Frame, x: &[[f64; 3]], sheet: &Sheet, data: &mut DataIndex) {
        if !frame.flagged_boundary || frame.camera.is_some() || frame.observed.is_some() {
            return;
        }
        // The data spacing (2000 nearest-neighbour queries) only when some point seeds a rim.
        let mut spacing = None;
        let link = || {
            spacing = data.interior.spacing();
            spacing.map(|s| HOLE_REACH_SPACINGS * s)
        };
        let (rows, cols) = (self.options.rows, self.options.cols);
        let steps = [sheet.disc.row_step, sheet.disc.col_step];
        let split = super::inner_outline::split_inner_outline(
            x,
            rows,
            cols,
            steps,
            sheet.spacing,
            link,
            frame,
        );
        let (Some(outline), Some(spacing)) = (split, spacing) else {
            return;
        };
        data.boundary = PointIndex::new(outline.edge);
        data.hole = Some(Hole {
            rim: PointIndex::new(outline.rim),
            reach: HOLE_REACH_SPACINGS * spacing,
        });
    }

    fn correspondences(&self, spacing: f64) -> Correspondences {
        Correspondences::new(
            self.inner.clone(),
            self.border.clone(),
            self.options.x84_floor * spacing,
        )
        .with_layout(self.options.rows, self.options.cols)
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
