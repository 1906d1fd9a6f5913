//! A cloud seen from the origin as a range image: a grid of directions `(x/z, y/z)`, each cell
//! keeping its nearest point. The cloud rules that need a sensor's view (which cluster is in
//! front, objects held against the sheet) work on it.

use super::spacing::median_spacing_3d;
use crate::io::intrinsics::Intrinsics;

/// Largest direction grid, in cells.
const MAX_CELLS: usize = 1 << 22;

/// The direction grid of a cloud (module docs).
#[derive(Debug, Clone)]
pub struct DirectionGrid {
    /// Smallest direction `(x/z, y/z)` of the points.
    lo: [f64; 2],
    /// Cell edge, in direction units.
    step: f64,
    /// Columns.
    pub nx: usize,
    /// Rows.
    pub ny: usize,
    /// Per cell (row-major), the index of its nearest point (smallest z), or `usize::MAX`.
    pub nearest: Vec<usize>,
}

impl DirectionGrid {
    /// The grid of `points` whose cell is `cells` times the median angular spacing of the points
    /// in front of the origin (`z > 0`; the others fall in no cell). `None` when the spacing
    /// cannot be measured or the grid would exceed 2^22 cells.
    pub fn new(points: &[[f64; 3]], cells: f64) -> Option<DirectionGrid> {
        let dirs: Vec<(usize, [f64; 2])> = points
            .iter()
            .enumerate()
            .filter(|(_, p)| p[2] > 0.0)
            .map(|(i, p)| (i, [p[0] / p[2], p[1] / p[2]]))
            .collect();
        let flat: Vec<[f64; 3]> = dirs.iter().map(|(_, d)| [d[0], d[1], 0.0]).collect();
        let step = median_spacing_3d(&flat).map(|s| cells * s)?;
        let (mut lo, mut hi) = ([f64::INFINITY; 2], [f64::NEG_INFINITY; 2]);
        for (_, d) in &dirs {
            for a in 0..2 {
                lo[a] = lo[a].min(d[a]);
                hi[a] = hi[a].max(d[a]);
            }
        }
        let nx = ((hi[0] - lo[0]) / step).floor() as usize + 1;
        let ny = ((hi[1] - lo[1]) / step).floor() as usize + 1;
        if nx.saturating_mul(ny) > MAX_CELLS {
            return None;
        }
        let mut grid = DirectionGrid {
            lo,
            step,
            nx,
            ny,
            nearest: vec![usize::MAX; nx * ny],
        };
        for &(i, d) in &dirs {
            let c = grid.cell_of(d);
            let n = &mut grid.nearest[c];
            if *n == usize::MAX || points[i][2] < points[*n][2] {
                *n = i;
            }
        }
        Some(grid)
    }

    /// The cell of direction `d` (clamped into the grid).
    fn cell_of(&self, d: [f64; 2]) -> usize {
        let cx = ((d[0] - self.lo[0]) / self.step) as usize;
        let cy = ((d[1] - self.lo[1]) / self.step) as usize;
        cy.min(self.ny - 1) * self.nx + cx.min(self.nx - 1)
    }

    /// The pinhole camera whose pixel `(x + margin, y + margin)` is cell `(x, y)` (its centre
    /// projects to the cell's centre), on an image of `nx + 2 margin` by `ny + 2 margin`.
    pub fn camera(&self, margin: usize) -> Intrinsics {
        let f = 1.0 / self.step;
        Intrinsics {
            width: self.nx + 2 * margin,
            height: self.ny + 2 * margin,
            fx: f,
            fy: f,
            cx: margin as f64 - 0.5 - self.lo[0] * f,
            cy: margin as f64 - 0.5 - self.lo[1] * f,
        }
    }

    /// The cell of point `p`, or `None` when it is not in front of the origin.
    pub fn cell(&self, p: &[f64; 3]) -> Option<usize> {
        (p[2] > 0.0).then(|| self.cell_of([p[0] / p[2], p[1] / p[2]]))
    }
}
