//! Options of a capture: grid size, weights, solver settings.

use crate::cost::Weights;
use crate::error::{DrapeError, Result};
use crate::solver::lm::LmOptions;
use serde::{Deserialize, Serialize};

/// Everything that controls how frames are fitted.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct CaptureOptions {
    /// Grid rows R (along the sheet's short side). Default 15 as in the paper.
    pub rows: usize,
    /// Grid columns C (along the long side). Default 20.
    pub cols: usize,
    /// Weights of eq. (1): pure numbers, each multiplying a continuous energy (see
    /// `cost::scale`), so the same weights give the same surface at any grid size.
    pub weights: Weights,
    /// Levenberg-Marquardt settings.
    pub lm: LmOptions,
    /// Floor of the X84 threshold, as a multiple of the reference spacing `h0` (the spacing of
    /// the paper's 15x20 grid on the sheet, a length fixed by the sheet's developed size and not
    /// by the grid; see `cost::scale` and `cost::x84`). Default 1.
    pub x84_floor: f64,
    /// The appearance (colour) term, used on frames that have a colour image.
    #[serde(default)]
    pub appearance: crate::cost::appearance::AppearanceOptions,
    /// Whether dense grids are fitted coarse-to-fine (`fit::coarse`). Default `auto`.
    #[serde(default)]
    pub coarse_to_fine: super::coarse::CoarseToFine,
    /// How the first frame's grid is placed (`fit::placement`). Default `grown`.
    #[serde(default)]
    pub placement: super::placement::Placement,
    /// Whether the first frame may lower the bending weight for folds smaller than the sheet
    /// (`fit::folds`). Default true; setting the bending weight by name (`bending-weight`, as
    /// the command line does) turns it off.
    #[serde(default = "yes")]
    pub fold_bending: bool,
}

fn yes() -> bool {
    true
}

impl Default for CaptureOptions {
    fn default() -> Self {
        CaptureOptions {
            rows: 15,
            cols: 20,
            weights: Weights::default(),
            lm: LmOptions::default(),
            x84_floor: 1.0,
            appearance: Default::default(),
            coarse_to_fine: Default::default(),
            placement: Default::default(),
            fold_bending: true,
        }
    }
}

impl CaptureOptions {
    /// Checks every option, naming the first broken one.
    pub fn validate(&self) -> Result<()> {
        if self.rows < 3 || self.cols < 3 || self.rows > 512 || self.cols > 512 {
            return Err(DrapeError::InvalidOption {
                field: "grid",
                message: format!(
                    "{}x{}: each side must be between 3 and 512",
                    self.rows, self.cols
                ),
            });
        }
        if !(self.x84_floor >= 0.0 && self.x84_floor.is_finite()) {
            return Err(DrapeError::InvalidOption {
                field: "x84-floor",
                message: "must be a finite number >= 0".into(),
            });
        }
        self.weights.validate()?;
        self.appearance.validate()?;
        self.lm.validate()
    }
}
