//! How well a fitted mesh explains its frame, measured without ground truth (`fit_quality` in
//! `report.json`).
//!
//! * **Data-to-mesh distances.** For every point of the frame (the selected sheet's points: the
//!   non-boundary points D \ E_D and the boundary points E_D), the distance to the fitted mesh's
//!   *surface* (its two triangles per grid cell), not to its vertices.
//! * **Inlier sheet points** are the points whose data-to-mesh distance passes the X84 rule
//!   used by the fit (`median + max(5.2 MAD, floor)`, one-sided, see `crate::cost::x84`) with a
//!   floor of [`QUALITY_X84_FLOOR`] grid spacings (the fit's floor of one spacing would keep
//!   points a centimetre off the sheet). `data_to_mesh_rms` and `data_to_mesh_p95` are the RMS
//!   and the 95th percentile (nearest rank) of the inliers' distances.
//! * **Coverage** is the share of *all* the frame's points within `3 * data_to_mesh_rms` of the
//!   mesh: a mesh that is too small, misplaced or on the wrong surface leaves sheet points far
//!   from it.
//! * **Sampling.** The figures are computed on every k-th point of the frame, k the smallest
//!   that leaves at most [`QUALITY_MAX_POINTS`] (all points for smaller frames): estimates of
//!   the whole set's figures (the unit tests compare both).
//! * **Stretch** of every 8-neighbour edge: `length / rest length - 1`, against the sequence's
//!   rest lengths.
//! * **Ends turned away**: both end columns, or both end rows, of the grid turned more than
//!   [`ENDS_TURNED_DEGREES`] from the rays from the origin (the sensor) at a majority of their
//!   vertices (`cost::grazing::vertex_turned_beyond`), as on a roll seen from its side. Between
//!   two such ends, depth shows a surface the sheet can slide along unseen (on a cylinder, its
//!   turn about its own axis), so where the mesh lies along it is not measured: the generated
//!   roll's depth-only mesh slid up to 15 mm of arc there (README, "The roll's slide is the
//!   mesh's own"), on frames 11-33 and 59 of its 60, while no frame of the other generated
//!   kinds is flagged.
//!
//! The distance query ([`SurfaceDistance`]) finds the point's nearest grid vertex with a k-d
//! tree and tests the (up to 8) triangles of the cells around it. This is exact whenever the
//! closest point of the surface lies in a cell that has the nearest vertex as a corner, which
//! holds for a grid mesh of near-regular cells close to its data; the unit tests check it
//! against a scan of every triangle.

use crate::cost::x84::{median_in_place, x84_threshold};
use crate::frame::Frame;
use crate::geometry::closest::PointIndex;
use crate::geometry::triangle::closest_point_on_triangle;
use crate::grid::{vec3, Grid};
use serde::{Deserialize, Serialize};

/// Floor of the X84 threshold that selects the inlier sheet points, in grid spacings.
pub const QUALITY_X84_FLOOR: f64 = 0.01;

/// Coverage counts a point as covered within this many `data_to_mesh_rms` of the mesh.
pub const COVERAGE_RMS_FACTOR: f64 = 3.0;

/// [`measure`] uses at most this many of a frame's points: every k-th point, evenly spaced in
/// the frame's order (interior then boundary), so that measuring stays cheap beside the fit.
pub const QUALITY_MAX_POINTS: usize = 3000;

/// A grid end turned more than this many degrees from the rays counts as turned away (the
/// angle from which the fit's grazing rules start, `cost::grazing::START_DEGREES`).
pub const ENDS_TURNED_DEGREES: f64 = crate::cost::grazing::START_DEGREES;

/// Quality figures of one fitted frame (see the module docs). Lengths are in data units.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct FitQuality {
    /// RMS distance of the inlier sheet points to the mesh surface.
    pub data_to_mesh_rms: f64,
    /// 95th percentile of the inlier sheet points' distances to the mesh surface.
    pub data_to_mesh_p95: f64,
    /// Share of the frame's points within `3 * data_to_mesh_rms` of the mesh, in [0, 1].
    pub data_coverage: f64,
    /// Mean over the grid's edges of `|length / rest length - 1|`.
    pub stretch_mean_abs: f64,
    /// Largest `|length / rest length - 1|` over the grid's edges.
    pub stretch_max_abs: f64,
    /// Number of inlier sheet points (of `points` in the frame summary).
    pub inlier_points: usize,
    /// The fitted mesh's own developed size `[width, height]`: the median arc length of its rows
    /// and of its columns.
    pub mesh_size: [f64; 2],
    /// Distance from the origin (the sensor, for range images) to the mesh's centroid.
    pub distance: f64,
    /// Both end columns, or both end rows, turned away from the sensor (module docs): the
    /// mesh's place along its surface between them is not measured by depth.
    #[serde(default)]
    pub ends_turned_away: bool,
}

/// Exact-enough point-to-surface distances to a grid mesh (see the module docs).
#[derive(Debug)]
pub struct SurfaceDistance<'a> {
    grid: &'a Grid,
    vertices: PointIndex,
}

impl<'a> SurfaceDistance<'a> {
    /// Indexes the grid's vertices (a k-d tree of R*C points).
    pub fn new(grid: &'a Grid) -> SurfaceDistance<'a> {
        SurfaceDistance {
            grid,
            vertices: PointIndex::new(grid.positions.clone()),
        }
    }

    /// Distance from `p` to the mesh surface; +inf for a grid without cells.
    pub fn distance(&self, p: [f64; 3]) -> f64 {
        let g = self.grid;
        let Some((v, _)) = self.vertices.nearest(&p) else {
            return f64::INFINITY;
        };
        if g.rows < 2 || g.cols < 2 {
            return f64::INFINITY;
        }
        let (r, c) = (v / g.cols, v % g.cols);
        let mut best = f64::INFINITY;
        for cr in r.saturating_sub(1)..=r.min(g.rows - 2) {
            for cc in c.saturating_sub(1)..=c.min(g.cols - 2) {
                let (a, b) = (g.at(cr, cc), g.at(cr, cc + 1));
                let (d, e) = (g.at(cr + 1, cc), g.at(cr + 1, cc + 1));
                // The cell's two triangles, as in `Grid::faces`.
                for [x, y, z] in [[a, b, e], [a, e, d]] {
                    let (q, _) = closest_point_on_triangle(p, x, y, z);
                    best = best.min(vec3::dist(p, q));
                }
            }
        }
        best
    }
}

/// Distance from each of `points` to the surface of `grid`, by scanning every triangle: the
/// reference for [`SurfaceDistance`] in tests.
pub fn distances_brute_force(grid: &Grid, points: &[[f64; 3]]) -> Vec<f64> {
    let faces = grid.faces();
    points
        .iter()
        .map(|&p| {
            faces
                .iter()
                .map(|f| {
                    let [a, b, c] = f.map(|i| grid.positions[i]);
                    vec3::dist(p, closest_point_on_triangle(p, a, b, c).0)
                })
                .fold(f64::INFINITY, f64::min)
        })
        .collect()
}

/// The quality figures of `grid` fitted to `frame`, from the data-to-mesh `distances` of the
/// frame's points (interior then boundary, as [`Frame::all_points`]), the edges and their rest
/// lengths, and the grid spacing (data units).
pub fn quality_from_distances(
    grid: &Grid,
    distances: &[f64],
    edges: &[(usize, usize)],
    rest: &[f64],
    spacing: f64,
) -> FitQuality {
    let finite: Vec<f64> = distances
        .iter()
        .copied()
        .filter(|d| d.is_finite())
        .collect();
    let threshold = x84_threshold(&finite, QUALITY_X84_FLOOR * spacing, &mut Vec::new());
    let mut inliers: Vec<f64> = finite.into_iter().filter(|&d| d <= threshold).collect();
    let rms = if inliers.is_empty() {
        0.0
    } else {
        (inliers.iter().map(|d| d * d).sum::<f64>() / inliers.len() as f64).sqrt()
    };
    inliers.sort_by(f64::total_cmp);
    let p95 = match inliers.len() {
        0 => 0.0,
        n => inliers[((0.95 * n as f64).ceil() as usize).clamp(1, n) - 1],
    };
    let reach = COVERAGE_RMS_FACTOR * rms;
    let covered = distances.iter().filter(|&&d| d <= reach).count();
    let coverage = if distances.is_empty() {
        0.0
    } else {
        covered as f64 / distances.len() as f64
    };
    let (mut sum, mut max) = (0.0, 0.0f64);
    for (&(a, b), &l) in edges.iter().zip(rest) {
        let s = (vec3::dist(grid.positions[a], grid.positions[b]) / l - 1.0).abs();
        sum += s;
        max = max.max(s);
    }
    let n = grid.len().max(1) as f64;
    let centroid = grid
        .positions
        .iter()
        .fold([0.0; 3], |acc, p| vec3::add(acc, vec3::scale(*p, 1.0 / n)));
    FitQuality {
        data_to_mesh_rms: rms,
        data_to_mesh_p95: p95,
        data_coverage: coverage,
        stretch_mean_abs: if edges.is_empty() {
            0.0
        } else {
            sum / edges.len() as f64
        },
        stretch_max_abs: max,
        inlier_points: inliers.len(),
        mesh_size: super::init::developed_size(grid, &[]),
        distance: vec3::norm(centroid),
        ends_turned_away: ends_turned_away(grid),
    }
}

/// Whether both end columns, or both end rows, of `grid` have a majority of their vertices
/// turned more than [`ENDS_TURNED_DEGREES`] from their rays (module docs).
pub fn ends_turned_away(grid: &Grid) -> bool {
    let (rows, cols, x) = (grid.rows, grid.cols, &grid.positions);
    if rows < 2 || cols < 2 || x.len() != rows * cols {
        return false;
    }
    let turned = |side: &mut dyn Iterator<Item = usize>, n: usize| {
        let k = side
            .filter(|&i| {
                crate::cost::grazing::vertex_turned_beyond(x, rows, cols, i, ENDS_TURNED_DEGREES)
            })
            .count();
        2 * k > n
    };
    let column = |c: usize| turned(&mut (0..rows).map(|r| grid.index(r, c)), rows);
    let row = |r: usize| turned(&mut (0..cols).map(|c| grid.index(r, c)), cols);
    (column(0) && column(cols - 1)) || (row(0) && row(rows - 1))
}

/// The quality figures of `grid` fitted to `frame` (see the module docs), with the rest lengths
/// `rest` of `edges` and the grid spacing `spacing` (data units), on at most
/// [`QUALITY_MAX_POINTS`] of the frame's points.
pub fn measure(
    grid: &Grid,
    frame: &Frame,
    edges: &[(usize, usize)],
    rest: &[f64],
    spacing: f64,
) -> FitQuality {
    measure_sampled(grid, frame, edges, rest, spacing, QUALITY_MAX_POINTS)
}

/// [`measure`] on at most `max_points` of the frame's points (every k-th point).
pub fn measure_sampled(
    grid: &Grid,
    frame: &Frame,
    edges: &[(usize, usize)],
    rest: &[f64],
    spacing: f64,
    max_points: usize,
) -> FitQuality {
    let index = SurfaceDistance::new(grid);
    let step = frame.len().div_ceil(max_points.max(1)).max(1);
    let distances: Vec<f64> = frame
        .all_points()
        .step_by(step)
        .map(|&p| index.distance(p))
        .collect();
    quality_from_distances(grid, &distances, edges, rest, spacing)
}

/// Median of `values` (0 when empty); for summaries over frames.
pub fn median(values: &[f64]) -> f64 {
    median_in_place(&mut values.to_vec()).unwrap_or(0.0)
}

#[cfg(test)]
mod tests;
