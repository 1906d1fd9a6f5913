//! Which points of a cloud are the sheet: 3D clusters, scored like the components of a range
//! image ([`crate::boundary::region`]).
//!
//! 1. **Clusters**: points are binned into cubic voxels of [`VOXEL_SPACINGS`] times the cloud's
//!    median spacing; voxels sharing a face, edge or corner are joined (union-find), and a
//!    cluster is the points of one set of joined voxels. The wall, the sheet in front of it and
//!    a box nearer still are separate clusters.
//! 2. **Front and back**: the points are seen from the origin, as a sensor in the camera frame
//!    sees them: each point falls in a cell of a grid of directions `(x/z, y/z)` whose cell is
//!    [`DIRECTION_CELLS`] times the median angular spacing, and each cell keeps its nearest
//!    point. Neighbouring cells of two clusters whose depths differ by more than the jump ratio
//!    count as a contour step where the nearer cluster is in front. Points with `z <= 0` take no
//!    part in this.
//! 3. The sheet is chosen by [`crate::boundary::region::choose`]: the largest foreground
//!    cluster by projected area (the sum of `z^2` over the direction cells where it is the
//!    nearest point).

use super::direction_grid::DirectionGrid;
use super::region::{choose, Candidate, Region};
use super::spacing::median_spacing_3d;
use crate::geometry::cells::{Cells, NEIGHBOURS};

/// Voxel edge, in median point spacings.
pub const VOXEL_SPACINGS: f64 = 3.0;
/// Direction grid cell, in median angular spacings.
pub const DIRECTION_CELLS: f64 = 1.5;

/// The cluster taken as the sheet: one flag per input point (true = kept), and its description.
/// `None` when there are fewer than 3 points or no spacing can be measured.
pub fn sheet_cluster(points: &[[f64; 3]], jump_ratio: f64) -> Option<(Vec<bool>, Region)> {
    // The clusters and the grid of directions each pass over every point: one on each core.
    let (labels, grid) = rayon::join(
        || median_spacing_3d(points).map(|s| voxel_clusters(points, VOXEL_SPACINGS * s)),
        || DirectionGrid::new(points, DIRECTION_CELLS),
    );
    let labels = labels?;
    let count = labels.iter().copied().max().map_or(0, |m| m + 1);
    let mut sizes = vec![0usize; count];
    for &l in &labels {
        sizes[l] += 1;
    }
    let sides = cluster_sides(points, grid.as_ref(), &labels, count, jump_ratio);
    let cands: Vec<Candidate> = (0..count)
        .map(|c| Candidate {
            size: sizes[c],
            area: sides.area[c],
            offset: sides.offset[c],
            front: sides.front[c],
            back: sides.back[c],
            border: sides.border[c],
        })
        .collect();
    let (chosen, runner) = choose(&cands)?;
    let keep: Vec<bool> = labels.iter().map(|&l| l == chosen).collect();
    let mut z: Vec<f64> = points
        .iter()
        .zip(&keep)
        .filter(|(_, &k)| k)
        .map(|(p, _)| p[2])
        .collect();
    let distance = crate::stats::median_in_place(&mut z).unwrap_or(f64::NAN);
    let region = Region::of_choice(
        &cands,
        (chosen, runner),
        distance,
        points.len(),
        points.len(),
    );
    Some((keep, region))
}

/// Cluster label per point (from 0, in order of first appearance) by voxel connectivity.
fn voxel_clusters(points: &[[f64; 3]], voxel: f64) -> Vec<usize> {
    let cells = Cells::keys_only(points, voxel);
    let mut parent: Vec<usize> = (0..cells.keys.len()).collect();
    fn find(parent: &mut [usize], mut a: usize) -> usize {
        while parent[a] != a {
            parent[a] = parent[parent[a]];
            a = parent[a];
        }
        a
    }
    // Each pair of touching voxels once: the 13 neighbours after a voxel in (x, y, z) order.
    let after: Vec<[i64; 3]> = NEIGHBOURS.into_iter().filter(|d| *d > [0, 0, 0]).collect();
    for (a, k) in cells.keys.iter().enumerate() {
        for d in &after {
            if let Some(b) = cells.id_of(&[k[0] + d[0], k[1] + d[1], k[2] + d[2]]) {
                let (ra, rb) = (find(&mut parent, a), find(&mut parent, b));
                parent[ra.max(rb)] = ra.min(rb);
            }
        }
    }
    let mut label_of_root = vec![usize::MAX; cells.keys.len()];
    let mut next = 0;
    cells
        .cell_of_point
        .iter()
        .map(|&v| {
            let r = find(&mut parent, v);
            if label_of_root[r] == usize::MAX {
                label_of_root[r] = next;
                next += 1;
            }
            label_of_root[r]
        })
        .collect()
}

/// What the grid of directions says of each cluster.
struct Sides {
    /// Contour steps where the cluster is in front.
    front: Vec<usize>,
    /// Contour steps where it is behind.
    back: Vec<usize>,
    /// Share of the grid's rim.
    border: Vec<f64>,
    /// Projected area: the sum of `z^2` over the cells where it is the nearest point (the
    /// cells' solid angle the unit).
    area: Vec<f64>,
    /// How far the mean direction `(x/z, y/z)` of those cells' points lies from the optical
    /// axis.
    offset: Vec<f64>,
}

/// Contour steps in front and behind, the share of the direction grid's rim and the projected
/// area, per cluster. Without a grid (no point with `z > 0`), every area is the cluster's
/// points.
fn cluster_sides(
    points: &[[f64; 3]],
    grid: Option<&DirectionGrid>,
    labels: &[usize],
    count: usize,
    jump_ratio: f64,
) -> Sides {
    let (mut front, mut back, mut border) =
        (vec![0usize; count], vec![0usize; count], vec![0.0; count]);
    let mut area = vec![0.0; count];
    let Some(grid) = grid else {
        for &l in labels {
            area[l] += 1.0;
        }
        return Sides {
            front,
            back,
            border,
            area,
            offset: vec![0.0; count],
        };
    };
    let (nx, ny, nearest) = (grid.nx, grid.ny, &grid.nearest);
    let mut pair = |a: usize, b: usize| {
        let (i, j) = (nearest[a], nearest[b]);
        if i == usize::MAX || j == usize::MAX || labels[i] == labels[j] {
            return;
        }
        let (zi, zj) = (points[i][2], points[j][2]);
        if (zi - zj).abs() <= jump_ratio * zi.min(zj) {
            return;
        }
        let (near, far) = if zi < zj { (i, j) } else { (j, i) };
        front[labels[near]] += 1;
        back[labels[far]] += 1;
    };
    for y in 0..ny {
        for x in 0..nx {
            let c = y * nx + x;
            if x + 1 < nx {
                pair(c, c + 1);
            }
            if y + 1 < ny {
                pair(c, c + nx);
            }
        }
    }
    let rim = (2 * (nx + ny)) as f64;
    let mut direction = vec![[0.0f64; 3]; count];
    for y in 0..ny {
        for x in 0..nx {
            let on_rim = x == 0 || y == 0 || x + 1 == nx || y + 1 == ny;
            let i = nearest[y * nx + x];
            if i == usize::MAX {
                continue;
            }
            let p = points[i];
            area[labels[i]] += p[2] * p[2];
            direction[labels[i]][0] += p[0] / p[2];
            direction[labels[i]][1] += p[1] / p[2];
            direction[labels[i]][2] += 1.0;
            if on_rim {
                border[labels[i]] += 1.0 / rim;
            }
        }
    }
    let offset = direction
        .iter()
        .map(|d| (d[0] / d[2].max(1.0)).hypot(d[1] / d[2].max(1.0)))
        .collect();
    Sides {
        front,
        back,
        border,
        area,
        offset,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_sheet_not_the_wall_nor_a_nearer_box_of_more_points() {
        let mut pts = Vec::new();
        // Wall at 2 m, 2 x 1.5 m, 1 cm apart.
        for i in 0..200 {
            for j in 0..150 {
                pts.push([-1.0 + i as f64 * 0.01, -0.75 + j as f64 * 0.01, 2.0]);
            }
        }
        // Sheet at 1 m, 0.32 x 0.24, 4 mm apart.
        for i in 0..80 {
            for j in 0..60 {
                pts.push([-0.1 + i as f64 * 0.004, -0.1 + j as f64 * 0.004, 1.0]);
            }
        }
        // A box face at 0.5 m, 0.2 x 0.2, 2 mm apart (the sheet's angular spacing): more
        // points than the sheet, half its area.
        for i in 0..100 {
            for j in 0..100 {
                pts.push([-0.45 + i as f64 * 0.002, 0.1 + j as f64 * 0.002, 0.5]);
            }
        }
        let (keep, region) = sheet_cluster(&pts, 0.03).unwrap();
        assert_eq!(region.size, 80 * 60);
        assert!(keep[30_000] && !keep[0] && !keep[pts.len() - 1]);
        assert!((region.distance - 1.0).abs() < 1e-9 && region.foreground);
        // The box's projected area over the sheet's, 0.2^2 / (0.32 x 0.24), within the
        // direction cells' quantisation (by points it would be 10000 / 4800).
        let r = region.runner_up.unwrap();
        assert!((r / (0.04 / 0.0768) - 1.0).abs() < 0.15, "{r}");
    }
}
