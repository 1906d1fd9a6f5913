//! First-frame initialisation: robust plane fit, projection onto the plane, and the
//! minimum-area rectangle of the projected boundary, which gives the grid's placement and size;
//! then the rest lengths of the inextensibility term.
//!
//! **Rest lengths.** A plane-projected rectangle of a bent sheet is too small, so drape does not
//! take rest lengths from it. The grid is first fitted to the first frame without the
//! inextensibility term (data, boundary and bending only), which lets it follow the bent surface
//! out to the data's boundary. The sheet's true width and height are then measured along that
//! fitted grid as the mean arc length of its rows and of its columns, and the rest lengths are
//! those of a flat, regular grid of that size: `W/(C-1)` along rows, `H/(R-1)` along columns and
//! `sqrt` of the sum of squares on the diagonals. A flat first frame gives the rectangle's size
//! back; a bent one gives the developed (unbent) size.

use crate::cost::x84::x84_threshold;
use crate::frame::Frame;
use crate::geometry::plane::{fit_plane_robust, Plane};
use crate::geometry::rectangle::{min_area_rectangle, Rectangle};
use crate::grid::{vec3, Grid};

/// Where the flat grid was placed on the first frame.
#[derive(Debug, Clone)]
pub struct Placement {
    /// The flat grid, rows along the rectangle's short side.
    pub grid: Grid,
    /// The robust plane of the first frame.
    pub plane: Plane,
    /// The minimum-area rectangle of the projected boundary, in plane coordinates.
    pub rectangle: Rectangle,
}

/// Places a flat `rows x cols` grid on a frame. The error is a message for the user.
///
/// Orientation: columns run along the rectangle's long side, in the direction of increasing x
/// (the image's right for range data), and the grid normal `(c+1 - c) x (r+1 - r)` points away
/// from the origin (the sensor), so a texture reads upright as seen from the sensor.
pub fn place_grid(frame: &Frame, rows: usize, cols: usize) -> Result<Placement, String> {
    place_grid_turned(frame, rows, cols, false)
}

/// As [`place_grid`]; when `turned`, the grid's columns run along the rectangle's *short* side
/// (for a sheet whose projection onto the plane has its sides the other way round: one bent
/// along its long side; `super::placement`). The returned rectangle is then given with its sides
/// exchanged: `long_axis` along the grid's columns, `long` and `short` the grid's extents.
pub fn place_grid_turned(
    frame: &Frame,
    rows: usize,
    cols: usize,
    turned: bool,
) -> Result<Placement, String> {
    let all: Vec<[f64; 3]> = frame.all_points().copied().collect();
    let step = all.len().div_ceil(20_000).max(1);
    let sample: Vec<[f64; 3]> = all.iter().step_by(step).copied().collect();
    let (plane, _) = fit_plane_robust(&sample).ok_or("the points do not span a plane")?;
    // Boundary points off the surface (flying pixels, a mask spilling onto the background) lie far
    // from the plane: keep those within the X84 threshold of the surface's own plane distances.
    let spread: Vec<f64> = sample
        .iter()
        .map(|p| plane.signed_distance(*p).abs())
        .collect();
    let limit = x84_threshold(&spread, 0.0, &mut Vec::new());
    let near: Vec<[f64; 3]> = frame
        .boundary
        .iter()
        .copied()
        .filter(|p| plane.signed_distance(*p).abs() <= limit)
        .collect();
    let source = if near.len() >= 10 { &near } else { &all };
    let projected: Vec<[f64; 2]> = source.iter().map(|p| plane.to_plane(*p)).collect();
    let kept = trim_far_points(&projected);
    let mut rectangle = min_area_rectangle(&kept).ok_or("the boundary points span no area")?;
    if turned {
        let [a, b] = rectangle.long_axis;
        rectangle.long_axis = [-b, a];
        std::mem::swap(&mut rectangle.long, &mut rectangle.short);
    }
    let e1 = rectangle.long_axis;
    let mut long = plane.from_plane(e1);
    long = vec3::sub(long, plane.centroid);
    let mut short = vec3::cross(plane.normal, long);
    // Columns towards +x (or +y when the long side is vertical in x).
    let flip_long = if long[0].abs() > 1e-3 {
        long[0] < 0.0
    } else {
        long[1] < 0.0
    };
    if flip_long {
        long = vec3::scale(long, -1.0);
    }
    let center = plane.from_plane(rectangle.center);
    if vec3::dot(vec3::cross(long, short), center) < 0.0 {
        short = vec3::scale(short, -1.0);
    }
    let mut grid = Grid::zeros(rows, cols);
    for r in 0..rows {
        for c in 0..cols {
            let a = (c as f64 / (cols - 1) as f64 - 0.5) * rectangle.long;
            let b = (r as f64 / (rows - 1) as f64 - 0.5) * rectangle.short;
            grid.positions[r * cols + c] = vec3::add(
                center,
                vec3::add(vec3::scale(long, a), vec3::scale(short, b)),
            );
        }
    }
    Ok(Placement {
        grid,
        plane,
        rectangle,
    })
}

/// Drops points far from the others (X84 on the distance to the median point).
fn trim_far_points(points: &[[f64; 2]]) -> Vec<[f64; 2]> {
    let mut xs: Vec<f64> = points.iter().map(|p| p[0]).collect();
    let mut ys: Vec<f64> = points.iter().map(|p| p[1]).collect();
    let mx = crate::cost::x84::median_in_place(&mut xs).unwrap_or(0.0);
    let my = crate::cost::x84::median_in_place(&mut ys).unwrap_or(0.0);
    let radius: Vec<f64> = points
        .iter()
        .map(|p| ((p[0] - mx).powi(2) + (p[1] - my).powi(2)).sqrt())
        .collect();
    let t = x84_threshold(&radius, 0.0, &mut Vec::new());
    points
        .iter()
        .zip(&radius)
        .filter(|(_, &r)| r <= t)
        .map(|(p, _)| *p)
        .collect()
}

/// The developed size `[width, height]` of a fitted grid, in data units: the median arc length
/// of the rows whose two end vertices both have a corresponding boundary point (`inlier`, one
/// flag per vertex), and likewise of the columns. Rows or columns whose ends did not reach the
/// data's boundary (typically near corners) are left out; when none qualifies, all are used.
pub fn developed_size(grid: &Grid, inlier: &[bool]) -> [f64; 2] {
    let row_length = |r: usize| {
        (0..grid.cols - 1)
            .map(|c| vec3::dist(grid.at(r, c), grid.at(r, c + 1)))
            .sum::<f64>()
    };
    let col_length = |c: usize| {
        (0..grid.rows - 1)
            .map(|r| vec3::dist(grid.at(r, c), grid.at(r + 1, c)))
            .sum::<f64>()
    };
    let ok = |r: usize, c: usize| inlier.get(grid.index(r, c)).copied().unwrap_or(true);
    let robust = |mut good: Vec<f64>, all: Vec<f64>| {
        let mut v = if good.is_empty() {
            all
        } else {
            std::mem::take(&mut good)
        };
        crate::cost::x84::median_in_place(&mut v).unwrap_or(0.0)
    };
    let rows_ok = (0..grid.rows)
        .filter(|&r| ok(r, 0) && ok(r, grid.cols - 1))
        .map(row_length)
        .collect();
    let cols_ok = (0..grid.cols)
        .filter(|&c| ok(0, c) && ok(grid.rows - 1, c))
        .map(col_length)
        .collect();
    [
        robust(rows_ok, (0..grid.rows).map(row_length).collect()),
        robust(cols_ok, (0..grid.cols).map(col_length).collect()),
    ]
}

/// Rest lengths of a flat regular grid of developed size `[width, height]`, per edge of
/// `grid.edges()`.
pub fn regular_rest_lengths(grid: &Grid, size: [f64; 2]) -> Vec<f64> {
    let lu = size[0] / (grid.cols - 1) as f64;
    let lv = size[1] / (grid.rows - 1) as f64;
    grid.edges()
        .into_iter()
        .map(|(a, b)| {
            let (dr, dc) = (
                (b / grid.cols) as isize - (a / grid.cols) as isize,
                (b % grid.cols) as isize - (a % grid.cols) as isize,
            );
            match (dr != 0, dc != 0) {
                (false, _) => lu,
                (true, false) => lv,
                (true, true) => (lu * lu + lv * lv).sqrt(),
            }
        })
        .collect()
}
