//! Boundary points E_D of a point cloud that carries no `boundary` property.
//!
//! The rules:
//!
//! 1. Fit a robust plane to the points (`fit_plane_robust`) and project every point to its
//!    in-plane coordinates `(u, v)`.
//! 2. Estimate the point spacing as the median distance, in the plane, from a sample of up to
//!    2000 points to their nearest other point (a kd-tree over all points). The cell size of the
//!    occupancy grid is twice that spacing, so a regularly sampled surface leaves no empty cell.
//! 3. Rasterise the projected points into the grid. Points far outside the bulk of the cloud
//!    (beyond one cloud extent past the 1st and 99th percentiles, per axis) are outliers. This
//!    bounds the grid's size whatever the outliers; it would only cut into the sheet if 98% of
//!    the points were packed into a small part of it.
//! 4. Keep the 8-connected component of occupied cells holding the most points; the points of
//!    every other component, and the outliers, are dropped from the frame (`keep == false`).
//! 5. Flood-fill the cells that are not kept from the grid's border (4-connectivity): that is the
//!    outside. Points in kept cells with a 4-neighbour cell outside are boundary points. Empty
//!    cells enclosed by the surface (holes, gaps in the sampling) are not outside, so holes are
//!    not boundary.
//!
//! Limitation: the sheet must project onto its best plane without folding over itself. A sheet
//! bent by more than about 90 degrees, or folded, overlaps itself in the projection and its
//! outer contour in 3D is not the contour of the projection. Boundary points are located to
//! within about one cell (twice the spacing) of the true contour.

use crate::geometry::plane::fit_plane_robust;
use kiddo::{ImmutableKdTree, SquaredEuclidean};
use std::num::NonZeroUsize;

/// The surface found in a point cloud, one flag per input point.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct CloudSegmentation {
    /// False for outliers and non-finite points, dropped from the frame; length n.
    pub keep: Vec<bool>,
    /// True for kept points on the surface's outer contour; length n.
    pub boundary: Vec<bool>,
    /// Occupancy grid cell size, in the points' units; 0 when no grid could be built.
    pub cell_size: f64,
}

/// Points sampled to estimate the spacing.
const SPACING_SAMPLES: usize = 2000;
/// Largest occupancy grid, in cells.
const MAX_CELLS: usize = 1 << 25;

/// Boundary flags of `points` (shape (n, 3)) by the rules in the module docs; false for dropped
/// outliers too. See [`cloud_segmentation`] for which points to keep.
pub fn cloud_boundary(points: &[[f64; 3]]) -> Vec<bool> {
    cloud_segmentation(points).boundary
}

/// Splits `points` (shape (n, 3)) into kept and dropped points and flags the boundary (rules in
/// the module docs). With fewer than 3 finite points, or when no plane fits (all points on a
/// line), every finite point is kept and none is boundary.
pub fn cloud_segmentation(points: &[[f64; 3]]) -> CloudSegmentation {
    let finite: Vec<bool> = points
        .iter()
        .map(|p| p.iter().all(|c| c.is_finite()))
        .collect();
    let fallback = CloudSegmentation {
        keep: finite.clone(),
        boundary: vec![false; points.len()],
        cell_size: 0.0,
    };
    let finite_points: Vec<[f64; 3]> = points
        .iter()
        .copied()
        .filter(|p| p.iter().all(|c| c.is_finite()))
        .collect();
    let Some((plane, _)) = fit_plane_robust(&finite_points) else {
        return fallback;
    };
    let uv: Vec<[f64; 2]> = finite_points.iter().map(|&p| plane.to_plane(p)).collect();
    let Some(spacing) = median_spacing(&uv) else {
        return fallback;
    };
    let Some(grid) = Grid::build(&uv, 2.0 * spacing) else {
        return fallback;
    };
    let (kept_cells, boundary_cells) = grid.classify();

    let mut seg = CloudSegmentation {
        keep: vec![false; points.len()],
        boundary: vec![false; points.len()],
        cell_size: grid.cell,
    };
    let original = finite
        .iter()
        .enumerate()
        .filter(|(_, &f)| f)
        .map(|(i, _)| i);
    for (j, i) in original.enumerate() {
        if let Some(c) = grid.cell_of.get(j).copied().flatten() {
            seg.keep[i] = kept_cells[c];
            seg.boundary[i] = boundary_cells[c];
        }
    }
    seg
}

/// Median distance from a sample of the points to their nearest other point; `None` when no
/// sampled point has a neighbour at a positive distance.
pub fn median_spacing(uv: &[[f64; 2]]) -> Option<f64> {
    median_spacing_in(uv)
}

/// Median distance from a sample of up to 2000 of `points` (shape (n, 3)) to their nearest
/// other point; `None` when no sampled point has a neighbour at a positive distance.
pub fn median_spacing_3d(points: &[[f64; 3]]) -> Option<f64> {
    median_spacing_in(points)
}

/// [`median_spacing`] in `D` dimensions.
fn median_spacing_in<const D: usize>(points: &[[f64; D]]) -> Option<f64> {
    if points.len() < 2 {
        return None;
    }
    let tree: ImmutableKdTree<f64, D> = ImmutableKdTree::new_from_slice(points).ok()?;
    let step = points.len().div_ceil(SPACING_SAMPLES);
    let four = NonZeroUsize::new(4)?;
    let mut d: Vec<f64> = points
        .iter()
        .step_by(step)
        .filter_map(|q| {
            let near = tree
                .query(q)
                .nearest_n::<SquaredEuclidean<f64>>(four)
                .execute();
            near.iter().map(|r| r.distance).find(|&d| d > 0.0)
        })
        .collect();
    if d.is_empty() {
        return None;
    }
    let mid = d.len() / 2;
    let median = *d.select_nth_unstable_by(mid, f64::total_cmp).1;
    Some(median.sqrt()).filter(|s| s.is_finite() && *s > 0.0)
}

/// An occupancy grid padded by one empty cell on every side, row-major, `nx * ny` cells.
struct Grid {
    nx: usize,
    ny: usize,
    cell: f64,
    /// Points per cell.
    count: Vec<u32>,
    /// Cell of each projected point; `None` for points outside the grid's window (outliers).
    cell_of: Vec<Option<usize>>,
}

impl Grid {
    fn build(uv: &[[f64; 2]], cell: f64) -> Option<Grid> {
        let mut lo = [0.0; 2];
        let mut hi = [0.0; 2];
        for axis in 0..2 {
            let mut x: Vec<f64> = uv.iter().map(|p| p[axis]).collect();
            let (p1, p99) = (percentile(&mut x, 0.01)?, percentile(&mut x, 0.99)?);
            let extent = (p99 - p1).max(cell);
            lo[axis] = p1 - extent;
            hi[axis] = p99 + extent;
        }
        let mut cell = cell;
        let cells = |c: f64| ((hi[0] - lo[0]) / c + 3.0) * ((hi[1] - lo[1]) / c + 3.0);
        if cells(cell) > MAX_CELLS as f64 {
            cell *= (cells(cell) / MAX_CELLS as f64).sqrt() * 1.01;
        }
        let nx = ((hi[0] - lo[0]) / cell).ceil() as usize + 3;
        let ny = ((hi[1] - lo[1]) / cell).ceil() as usize + 3;
        if !(cell.is_finite() && cell > 0.0) || nx.saturating_mul(ny) > 2 * MAX_CELLS {
            return None;
        }
        let mut count = vec![0u32; nx * ny];
        let cell_of = uv
            .iter()
            .map(|p| {
                let inside = (0..2).all(|a| p[a] >= lo[a] && p[a] <= hi[a]);
                if !inside {
                    return None;
                }
                let cx = ((p[0] - lo[0]) / cell) as usize + 1;
                let cy = ((p[1] - lo[1]) / cell) as usize + 1;
                let c = (cy.min(ny - 2)) * nx + cx.min(nx - 2);
                count[c] += 1;
                Some(c)
            })
            .collect();
        Some(Grid {
            nx,
            ny,
            cell,
            count,
            cell_of,
        })
    }

    /// Kept cells (largest 8-connected occupied component, by points) and boundary cells.
    fn classify(&self) -> (Vec<bool>, Vec<bool>) {
        let (nx, n) = (self.nx, self.nx * self.ny);
        let mut label = vec![0u32; n];
        let mut stack = Vec::new();
        let (mut best, mut best_points, mut next) = (0u32, 0u64, 1u32);
        for start in 0..n {
            if self.count[start] == 0 || label[start] != 0 {
                continue;
            }
            let mut points = 0u64;
            label[start] = next;
            stack.push(start);
            while let Some(c) = stack.pop() {
                points += self.count[c] as u64;
                // Occupied cells never lie on the padding ring, so all 8 neighbours exist.
                for q in [
                    c - nx - 1,
                    c - nx,
                    c - nx + 1,
                    c - 1,
                    c + 1,
                    c + nx - 1,
                    c + nx,
                    c + nx + 1,
                ] {
                    if self.count[q] > 0 && label[q] == 0 {
                        label[q] = next;
                        stack.push(q);
                    }
                }
            }
            if points > best_points {
                (best, best_points) = (next, points);
            }
            next += 1;
        }
        let kept: Vec<bool> = label.iter().map(|&l| l == best && best > 0).collect();

        let mut outside = vec![false; n];
        outside[0] = true;
        stack.push(0);
        while let Some(c) = stack.pop() {
            for q in [c.wrapping_sub(1), c + 1, c.wrapping_sub(nx), c + nx] {
                if q < n && !outside[q] && !kept[q] {
                    outside[q] = true;
                    stack.push(q);
                }
            }
        }
        let boundary = (0..n)
            .map(|c| {
                kept[c] && (outside[c - 1] || outside[c + 1] || outside[c - nx] || outside[c + nx])
            })
            .collect();
        (kept, boundary)
    }
}

/// The `q`-quantile (0..=1) of `x` (reorders `x`); `None` when empty.
fn percentile(x: &mut [f64], q: f64) -> Option<f64> {
    if x.is_empty() {
        return None;
    }
    let k = ((x.len() - 1) as f64 * q).round() as usize;
    Some(
        *x.select_nth_unstable_by(k.min(x.len() - 1), f64::total_cmp)
            .1,
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A 1.0 x 0.6 rectangle sampled every 0.01, bent around a cylinder of radius 0.6, with a
    /// hole of radius 0.08 at (0.2, 0.3) and outliers far away in the plane and off it.
    /// Returns the points and their (arc-length x, y) coordinates on the sheet.
    fn bent_sheet() -> (Vec<[f64; 3]>, Vec<[f64; 2]>, usize) {
        let r = 0.6;
        let (mut pts, mut st) = (Vec::new(), Vec::new());
        for i in 0..=100 {
            for j in 0..=60 {
                let (s, t) = (i as f64 * 0.01 - 0.5, j as f64 * 0.01);
                if (s - 0.2).hypot(t - 0.3) < 0.08 {
                    continue;
                }
                let a = s / r;
                pts.push([r * a.sin() + 0.1 * t, t, r * (1.0 - a.cos()) + 2.0]);
                st.push([s, t]);
            }
        }
        let sheet = pts.len();
        for p in [
            [3.0, 0.2, 2.0],
            [-2.5, 1.0, 2.1],
            [0.1, 2.5, 2.0],
            [0.3, -1.5, 2.3],
            [1.9, 1.9, 2.5],
        ] {
            pts.push(p);
        }
        (pts, st, sheet)
    }

    fn border_distance(st: [f64; 2]) -> f64 {
        (st[0] + 0.5).min(0.5 - st[0]).min(st[1]).min(0.6 - st[1])
    }

    #[test]
    fn bent_sheet_with_hole_and_outliers() {
        let (pts, st, sheet) = bent_sheet();
        let seg = cloud_segmentation(&pts);
        assert!(
            seg.cell_size > 0.012 && seg.cell_size < 0.021,
            "cell {}",
            seg.cell_size
        );
        assert!(
            seg.keep[..sheet].iter().all(|&k| k),
            "a sheet point was dropped"
        );
        assert!(seg.keep[sheet..].iter().all(|&k| !k), "an outlier was kept");
        assert!(seg.boundary[sheet..].iter().all(|&b| !b));
        let mut count = 0;
        for (i, &b) in seg.boundary[..sheet].iter().enumerate() {
            if b {
                count += 1;
                let d = border_distance(st[i]);
                assert!(
                    d <= 0.045,
                    "boundary point {:?} at {d} from the border",
                    st[i]
                );
                let hole = (st[i][0] - 0.2).hypot(st[i][1] - 0.3);
                assert!(hole > 0.15, "boundary point {:?} near the hole", st[i]);
            }
        }
        // The contour is covered: every sample on the border has a boundary point within about
        // one cell (on an exact lattice some border samples share a cell with inner ones).
        let flagged: Vec<[f64; 2]> = (0..sheet)
            .filter(|&i| seg.boundary[i])
            .map(|i| st[i])
            .collect();
        for s in st.iter().filter(|s| border_distance(**s) < 1e-9) {
            let near = flagged
                .iter()
                .any(|f| (f[0] - s[0]).hypot(f[1] - s[1]) <= 0.03);
            assert!(near, "no boundary point near the border sample {s:?}");
        }
        let ring = 2 * (101 + 61) - 4;
        assert!(
            count >= ring && count < 4 * ring,
            "{count} boundary points, ring of {ring}"
        );
        assert_eq!(cloud_boundary(&pts), seg.boundary);
    }

    #[test]
    fn spacing_agrees_with_brute_force() {
        let mut state = 0x9E37_79B9_7F4A_7C15u64;
        let mut next = || {
            state ^= state << 13;
            state ^= state >> 7;
            state ^= state << 17;
            (state >> 11) as f64 / (1u64 << 53) as f64
        };
        let uv: Vec<[f64; 2]> = (0..500).map(|_| [next(), next()]).collect();
        let mut brute: Vec<f64> = uv
            .iter()
            .enumerate()
            .map(|(i, p)| {
                uv.iter()
                    .enumerate()
                    .filter(|&(j, _)| j != i)
                    .map(|(_, q)| (p[0] - q[0]).hypot(p[1] - q[1]))
                    .fold(f64::INFINITY, f64::min)
            })
            .collect();
        brute.sort_by(f64::total_cmp);
        let expected = brute[brute.len() / 2];
        let got = median_spacing(&uv).unwrap();
        assert!((got - expected).abs() < 1e-12, "{got} vs {expected}");
    }

    #[test]
    fn degenerate_inputs_do_not_panic() {
        assert!(cloud_segmentation(&[]).keep.is_empty());
        let line: Vec<[f64; 3]> = (0..20).map(|i| [i as f64, 0.0, 0.0]).collect();
        let seg = cloud_segmentation(&line);
        assert!(seg.keep.iter().all(|&k| k) && seg.boundary.iter().all(|&b| !b));
        let same = vec![[1.0, 2.0, 3.0]; 10];
        assert!(cloud_boundary(&same).iter().all(|&b| !b));
        let mut with_nan = line.clone();
        with_nan.push([f64::NAN, 0.0, 0.0]);
        with_nan.push([0.0, 1.0, f64::INFINITY]);
        let seg = cloud_segmentation(&with_nan);
        assert!(!seg.keep[20] && !seg.keep[21]);
        // Many copies of one point next to a small sheet.
        let mut piled: Vec<[f64; 3]> = (0..100)
            .map(|i| [(i % 10) as f64, (i / 10) as f64, 0.0])
            .collect();
        piled.extend(std::iter::repeat_n([4.0, 4.0, 0.0], 300));
        let seg = cloud_segmentation(&piled);
        assert!(seg.keep.iter().all(|&k| k));
        assert!(!seg.boundary[300] && seg.boundary[0]);
    }
}
