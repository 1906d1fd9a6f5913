//! The first frame's placement and developed size (`--placement`): the paper's plane, or the
//! plane's grid grown out to the data's boundary along the surface.
//!
//! **Plane** (the paper's): the grid is placed on the robust plane's
//! minimum-area rectangle ([`super::init`]), fitted once without inextensibility, and the
//! developed size is the median arc length of that fit's rows and columns.
//!
//! **Grown** (the default): on a bent first frame that fit stops short of the sheet's edge:
//! the rectangle is the chord, not the arc, and a boundary point centimetres beyond the grid's
//! border is an X84 outlier of the boundary term that pulls nothing (measured: a page curled on
//! one side comes out 0.244 m of 0.32). After each fit, the gap on each side of the grid is measured from the
//! boundary points ([`super::extent::side_gaps`]); while a gap beyond the border exceeds
//! [`GROW_TOLERANCE`] of the sheet's extent along it, the grid is resampled evenly along its own
//! surface and grown by the gaps ([`super::extent::extend`]) and fitted again, for at most
//! [`MAX_FITS`] fits. It is never shrunk: a border a little past the boundary points is what
//! the boundary term leaves on a noisy outline. When
//! the grown sheet is taller than wide (the plane's rectangle had its sides the wrong way round,
//! as for a sheet bent along its long side), it is placed again turned by a quarter turn.
//! A first frame that is flat, or bent by less, needs no second fit and gives the plane's result
//! exactly.
//!
//! With the plane placement the gaps are measured too: one over [`WARN_GAP`] of the sheet's
//! extent is reported ([`Placed::warning`]).

use super::extent::{extend, side_gaps};
use super::init::{developed_size, place_grid_turned};
use crate::frame::Frame;
use crate::grid::Grid;
use serde::{Deserialize, Serialize};

/// How the first frame's grid is placed (module docs).
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Placement {
    /// The robust plane's rectangle, one fit (the paper's).
    Plane,
    /// The plane's grid grown out to the data's boundary along the surface (the default).
    #[default]
    Grown,
}

/// A side's gap larger than this share of the sheet's extent along it grows the grid.
pub const GROW_TOLERANCE: f64 = 0.005;

/// Most fits of a grown placement.
pub const MAX_FITS: usize = 5;

/// A gap larger than this share of the sheet's extent left by the plane placement is warned
/// about.
pub const WARN_GAP: f64 = 0.02;

/// What `report.json` records of the first frame's placement (`placement`).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct PlacementSummary {
    /// The placement asked for.
    pub mode: Placement,
    /// Size-measuring fits run (1 with `plane`).
    pub fits: usize,
    /// Whether the grid was turned by a quarter turn against the plane's rectangle.
    pub turned: bool,
    /// The gaps the last fit left between the grid's sides and the data's boundary (first
    /// column, last column, first row, last row; data units, negative where the grid
    /// overshoots; `null` for a side with too few boundary points): [`side_gaps`].
    pub gaps: [Option<f64>; 4],
}

/// The first frame's grid and developed size.
#[derive(Debug, Clone)]
pub struct Placed {
    /// The fitted grid's positions, the start of the frame's full fit.
    pub x: Vec<[f64; 3]>,
    /// The developed size `[width, height]`.
    pub size: [f64; 2],
    /// The gaps left on the grid's four sides (first column, last column, first row, last row;
    /// [`side_gaps`]).
    pub gaps: [Option<f64>; 4],
    /// Size-measuring fits run.
    pub fits: usize,
    /// Whether the grid was turned by a quarter turn against the plane's rectangle.
    pub turned: bool,
}

impl Placed {
    /// The summary for `report.json`, for a placement made with `mode`.
    pub fn summary(&self, mode: Placement) -> PlacementSummary {
        PlacementSummary {
            mode,
            fits: self.fits,
            turned: self.turned,
            gaps: self.gaps,
        }
    }

    /// For a plane placement that left a gap over [`WARN_GAP`]: what to tell the user.
    pub fn warning(&self, mode: Placement) -> Option<String> {
        if mode != Placement::Plane {
            return None;
        }
        let (side, gap, extent) = widest_gap(self.gaps, self.size)?;
        (gap > WARN_GAP * extent).then(|| {
            format!(
                "the first frame's boundary lies {:.0} mm beyond the grid's {side} (a bent first \
                 frame?): the developed size {:.3} x {:.3} m may be short; --placement grown \
                 grows the grid out to the boundary",
                gap * 1000.0,
                self.size[0],
                self.size[1]
            )
        })
    }
}

/// The side with the largest gap beyond the grid: its name, the gap and the sheet's extent
/// along it.
fn widest_gap(gaps: [Option<f64>; 4], size: [f64; 2]) -> Option<(&'static str, f64, f64)> {
    const NAMES: [&str; 4] = ["first column", "last column", "first row", "last row"];
    (0..4)
        .filter_map(|i| gaps[i].map(|g| (NAMES[i], g, size[i / 2])))
        .max_by(|a, b| (a.1 / a.2).total_cmp(&(b.1 / b.2)))
}

/// Places a `rows x cols` grid on `frame` (module docs), growing it to the `boundary` points
/// ([`super::extent::on_sheet`]). `fit` runs the size-measuring fit
/// (without inextensibility) from the positions it is given, with weights for a sheet of the
/// given extent, and returns the fitted grid and its vertices' inlier flags.
pub fn place(
    frame: &Frame,
    boundary: &[[f64; 3]],
    rows: usize,
    cols: usize,
    mode: Placement,
    mut fit: impl FnMut(&mut [[f64; 3]], [f64; 2]) -> (Grid, Vec<bool>),
) -> Result<Placed, String> {
    let first = grow(frame, boundary, rows, cols, mode, false, &mut fit)?;
    if mode == Placement::Grown && first.size[1] > first.size[0] {
        let turned = grow(frame, boundary, rows, cols, mode, true, &mut fit)?;
        if turned.size[1] <= turned.size[0] {
            return Ok(turned);
        }
    }
    Ok(first)
}

fn grow(
    frame: &Frame,
    boundary: &[[f64; 3]],
    rows: usize,
    cols: usize,
    mode: Placement,
    turned: bool,
    fit: &mut impl FnMut(&mut [[f64; 3]], [f64; 2]) -> (Grid, Vec<bool>),
) -> Result<Placed, String> {
    let placement = place_grid_turned(frame, rows, cols, turned)?;
    let mut x = placement.grid.positions;
    let mut extent = [placement.rectangle.long, placement.rectangle.short];
    let mut fits = 0;
    loop {
        let (fitted, inlier) = fit(&mut x, extent);
        fits += 1;
        let size = developed_size(&fitted, &inlier);
        let gaps = side_gaps(&fitted, boundary);
        // Only gaps beyond the border grow the grid: a border a little past the boundary points
        // is what the boundary term leaves on a noisy outline (measured: 1.5 mm on unflagged
        // sparse clouds), and shrinking it there made their drift worse (2.46 -> 2.89 mm).
        let wide = |i: usize| gaps[i].is_some_and(|g| g > GROW_TOLERANCE * size[i / 2]);
        if mode == Placement::Plane || fits == MAX_FITS || !(0..4).any(wide) {
            return Ok(Placed {
                x,
                size,
                gaps,
                fits,
                turned,
            });
        }
        let grown = extend(&fitted, gaps.map(|g| g.unwrap_or(0.0).max(0.0)));
        extent = developed_size(&grown, &vec![true; rows * cols]);
        x = grown.positions;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn only_a_plane_placement_with_a_wide_gap_is_warned_about() {
        let placed = |gaps| Placed {
            x: Vec::new(),
            size: [0.3, 0.2],
            gaps,
            fits: 1,
            turned: false,
        };
        let wide = placed([Some(0.011), Some(0.004), None, Some(-0.001)]);
        let w = wide
            .warning(Placement::Plane)
            .expect("an 11 mm gap is warned about");
        assert!(w.contains("11 mm beyond the grid's first column"), "{w}");
        assert_eq!(wide.warning(Placement::Grown), None);
        // 5 mm of 0.3 m (1.7 %) and 3 mm of 0.2 m (1.5 %): under the 2 % limit.
        let narrow = placed([Some(0.005), None, Some(0.003), None]);
        assert_eq!(narrow.warning(Placement::Plane), None);
        assert_eq!(placed([None; 4]).warning(Placement::Plane), None);
    }
}
