//! The guard on the grid size: is the grid denser than the data?
//!
//! Each surface data point (D \ E_D) is given to its nearest grid vertex; a vertex's *own points*
//! are those it receives. The grid is **denser than the data** when the median number of own
//! points over the inner vertices is below 1, that is when more than half of the inner vertices
//! have no data point nearer to them than to any other vertex. Such a grid still fits (bending
//! and inextensibility fill in between the points), but it cannot show detail finer than the
//! data's spacing and it costs more time. Measured on the first fitted frame.

use crate::geometry::closest::PointIndex;
use crate::grid::Grid;
use serde::{Deserialize, Serialize};

/// Data points per grid vertex on one frame (module docs).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Density {
    /// Median over the inner vertices of their own points.
    pub median: f64,
    /// Mean over the inner vertices of their own points.
    pub mean: f64,
    /// Share of the inner vertices without any own point, in [0, 1].
    pub empty_share: f64,
}

impl Density {
    /// Counts the own points of `grid`'s inner vertices among `points` (shape (N, 3)).
    pub fn measure(grid: &Grid, points: &[[f64; 3]]) -> Density {
        let index = PointIndex::new(grid.positions.clone());
        let mut count = vec![0usize; grid.len()];
        for p in points {
            if let Some((v, _)) = index.nearest(p) {
                count[v] += 1;
            }
        }
        let mut inner: Vec<f64> = grid
            .inner_vertices()
            .into_iter()
            .map(|v| count[v] as f64)
            .collect();
        let n = inner.len().max(1) as f64;
        let mean = inner.iter().sum::<f64>() / n;
        let empty_share = inner.iter().filter(|&&c| c == 0.0).count() as f64 / n;
        let median = crate::cost::x84::median_in_place(&mut inner).unwrap_or(0.0);
        Density {
            median,
            mean,
            empty_share,
        }
    }

    /// True when the grid is denser than the data (median below one own point).
    pub fn too_dense(&self) -> bool {
        self.median < 1.0
    }

    /// The warning for a `rows x cols` grid measured on frame `frame`, when it is too dense.
    pub fn warning(&self, rows: usize, cols: usize, frame: usize) -> Option<String> {
        self.too_dense().then(|| {
            format!(
                "the {rows}x{cols} grid is denser than the data: on frame {frame}, {:.0}% of the \
                 inner vertices have no data point nearer to them than to another vertex \
                 ({:.2} points per vertex on average); detail finer than the data's spacing \
                 cannot be recovered: use a smaller --grid, or for range images \
                 --stride 1 --min-smoothing-radius 1 (every pixel, averaged over 3x3; \
                 --stride 1 alone makes the fit noisier)",
                100.0 * self.empty_share,
                self.mean
            )
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn flat_grid(rows: usize, cols: usize, h: f64) -> Grid {
        let mut g = Grid::zeros(rows, cols);
        for r in 0..rows {
            for c in 0..cols {
                g.positions[r * cols + c] = [c as f64 * h, r as f64 * h, 1.0];
            }
        }
        g
    }

    /// Points on the plane z = 1 every `step` over [0, w] x [0, h].
    fn points(w: f64, h: f64, step: f64) -> Vec<[f64; 3]> {
        let (nx, ny) = ((w / step) as usize, (h / step) as usize);
        (0..=ny)
            .flat_map(|i| (0..=nx).map(move |j| [j as f64 * step, i as f64 * step, 1.0]))
            .collect()
    }

    #[test]
    fn a_grid_coarser_than_the_data_is_not_too_dense() {
        // 1 cm grid over 2.5 mm data: about 16 points per vertex.
        let d = Density::measure(&flat_grid(11, 15, 0.01), &points(0.14, 0.10, 0.0025));
        assert!(d.median >= 15.0 && d.mean >= 15.0, "{d:?}");
        assert_eq!(d.empty_share, 0.0);
        assert!(d.warning(11, 15, 0).is_none());
    }

    #[test]
    fn a_grid_finer_than_the_data_is_too_dense() {
        // 2 mm grid over 5 mm data: about 0.16 points per vertex.
        let d = Density::measure(&flat_grid(51, 71, 0.002), &points(0.14, 0.10, 0.005));
        assert!(
            d.too_dense() && d.mean < 0.3 && d.empty_share > 0.7,
            "{d:?}"
        );
        let w = d.warning(51, 71, 3).unwrap();
        assert!(w.contains("51x71") && w.contains("frame 3"), "{w}");
    }
}
