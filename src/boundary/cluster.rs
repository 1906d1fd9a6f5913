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
//!    cluster.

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
    let (front, back, border) = front_and_back(points, grid.as_ref(), &labels, count, jump_ratio);
    let cands: Vec<Candidate> = (0..count)
        .map(|c| Candidate {
            size: sizes[c],
            front: front[c],
            back: back[c],
            border: border[c],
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

/// Contour steps in front and behind, and the share of the direction grid's rim, per cluster.
fn front_and_back(
    points: &[[f64; 3]],
    grid: Option<&DirectionGrid>,
    labels: &[usize],
    count: usize,
    jump_ratio: f64,
) -> (Vec<usize>, Vec<usize>, Vec<f64>) {
    let (mut front, mut back, mut border) =
        (vec![0usize; count], vec![0usize; count], vec![0.0; count]);
    let Some(grid) = grid else {
        return (front, back, border);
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
    for y in 0..ny {
        for x in 0..nx {
            let on_rim = x == 0 || y == 0 || x + 1 == nx || y + 1 == ny;
            let i = nearest[y * nx + x];
            if on_rim && i != usize::MAX {
                border[labels[i]] += 1.0 / rim;
            }
        }
    }
    (front, back, border)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_sheet_not_the_wall_nor_a_smaller_box() {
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
        // A box face at 0.7 m, 0.1 x 0.1, 4 mm apart.
        for i in 0..25 {
            for j in 0..25 {
                pts.push([-0.3 + i as f64 * 0.004, 0.1 + j as f64 * 0.004, 0.7]);
            }
        }
        let (keep, region) = sheet_cluster(&pts, 0.03).unwrap();
        assert_eq!(region.size, 80 * 60);
        assert!(keep[30_000] && !keep[0] && !keep[pts.len() - 1]);
        assert!((region.distance - 1.0).abs() < 1e-9 && region.foreground);
        assert!(region
            .runner_up
            .is_some_and(|r| (r - 625.0 / 4800.0).abs() < 1e-9));
    }
}
