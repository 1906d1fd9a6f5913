//! What the tracker carries from one frame to the next: the state saved for `--resume`
//! ([`TrackerState`]) and its restoration, and the appearance reference with its keyframes.

use super::Sheet;
use super::{Tracker, KEYFRAME_BORDER_INLIERS, KEYFRAME_INLIERS};
use crate::cost::appearance::AppearanceReference;
use crate::error::{DrapeError, Result};
use crate::fit::density::Density;
use crate::fit::summary::FrameSummary;
use crate::grid::Grid;
use crate::io::color::ColorFrame;
use std::time::Instant;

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
    /// The first frame's placement warning, if any ([`crate::fit::placement::Placed::warning`]).
    #[serde(default)]
    pub placement_warning: Option<String>,
    /// The first frame's placement, once initialised.
    #[serde(default)]
    pub placement: Option<crate::fit::placement::PlacementSummary>,
    /// The factor on the bending weight the first frame set (`fit::folds`; 1 when not
    /// lowered).
    #[serde(default = "one")]
    pub bending_factor: f64,
    /// The first frame's note when it lowered the bending weight.
    #[serde(default)]
    pub folds_note: Option<String>,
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

fn one() -> f64 {
    1.0
}

impl Tracker {
    /// The state to save for a later [`Tracker::restore`].
    pub fn state(&self) -> TrackerState {
        TrackerState {
            current: self.current.as_ref().map(|g| g.positions.clone()),
            before: self.before.clone(),
            density: self.density,
            placement_warning: self.placement_warning.clone(),
            placement: self.placement,
            developed_size: self.sheet.as_ref().map(|s| s.size),
            bending_factor: self.bending_factor,
            folds_note: self.folds_note.clone(),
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
        let factor = state.bending_factor;
        if factor.is_nan() || factor <= 0.0 || factor > 1.0 {
            return Err(bad(format!(
                "saved bending factor {factor} is not in (0, 1]"
            )));
        }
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
        self.bending_factor = state.bending_factor;
        self.folds_note = state.folds_note.clone();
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

    /// The appearance reference after an accepted frame `index` fitted at `x`: taken from the
    /// first frame with colour, then refreshed at keyframes (every `keyframe_interval` frames, on
    /// a frame tracked well); never on a re-initialised frame (`tracked` false). Returns the
    /// seconds spent.
    pub(super) fn update_reference(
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
}
