//! Rigid pre-alignment: before the non-rigid fit of a frame, the previous frame's mesh is moved
//! rigidly onto the new data by a few iterations ([`PREALIGN_ITERATIONS`]) of robust point-to-point ICP (closest points of
//! both data terms, X84 outliers left out, border vertices weighted by lambda_b, and on range
//! images by the grazing factor of `cost::grazing`, so that a roll's limb does not turn the roll
//! about its axis). Fast motion
//! (centimetres and degrees between frames) is then taken out before Levenberg-Marquardt starts,
//! so the mesh neither lags behind the data nor slides along it.
//!
//! A grid of more than [`PREALIGN_VERTICES`] vertices (the paper's 15x20) is aligned on a
//! regular subgrid of its vertices ([`subgrid`]: every k-th row and column and the last, 17x17
//! of 64x64 or of 128x128), and each rigid motion moves the whole grid. Six degrees of freedom
//! need no more points, and at 64x64 the closest points of every vertex, 18 times a frame,
//! were a fifth of the frame's time. The subgrid also keeps the paper's grid's share of border
//! matches (64 of 289 at 17x17, 66 of 300 at 15x20; 252 of 4096 on the whole 64x64 grid), so
//! the data's boundary weighs in the rigid motion as it does at 15x20. Measured on 60-frame
//! `bend` at 64x64: 6.7 LM steps a frame after the whole grid's pre-alignment, 6.0 after the
//! subgrid's, and 8.8 when the subgrid's matches were weighted to stand for the whole grid's
//! (border matches weighing 4.5 times less), which also drifted more (0.83 against 0.73 mm).

use crate::cost::{Correspondences, DataIndex};
use crate::geometry::rigid::align;
use crate::grid::{vec3, Grid};

/// The most ICP iterations of one pre-alignment: the fast motion between two frames is taken out
/// in a few; the non-rigid fit does the rest.
pub const PREALIGN_ITERATIONS: usize = 20;

/// The pre-alignment stops when an iteration moves no vertex farther than this share of the
/// reference spacing: the rigid motion has converged.
pub const PREALIGN_STOP_STEP: f64 = 1e-3;

/// Grids of more vertices are aligned on a subgrid of at most this many (module docs): the
/// paper's 15x20 grid.
pub const PREALIGN_VERTICES: usize = 300;

/// The rows (or columns) `0, k, 2k, ...` and the last of `n`, for the smallest step `k` with
/// which `rows x cols` keeps at most `limit` vertices: `(row indices, column indices)`; `None`
/// when the whole grid is within the limit.
pub fn subgrid(rows: usize, cols: usize, limit: usize) -> Option<(Vec<usize>, Vec<usize>)> {
    if rows * cols <= limit {
        return None;
    }
    let pick = |n: usize, k: usize| -> Vec<usize> {
        let mut v: Vec<usize> = (0..n).step_by(k).collect();
        if v.last() != Some(&(n - 1)) {
            v.push(n - 1);
        }
        v
    };
    (2..rows.max(cols)).find_map(|k| {
        let (r, c) = (pick(rows, k), pick(cols, k));
        (r.len() * c.len() <= limit).then_some((r, c))
    })
}

/// What a pre-alignment did, in data units.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Alignment {
    /// The largest distance a vertex moved.
    pub moved: f64,
    /// The largest distance a vertex moved in the last ICP iteration: under
    /// [`PREALIGN_STOP_STEP`] reference spacings when the motion converged, more when the
    /// iterations ran out first (a motion much larger than the data's spacing, which
    /// point-to-point ICP takes out a little at a time).
    pub last_step: f64,
}

/// Moves `x` (shape (R*C, 3)) rigidly onto the data.
pub fn prealign(
    x: &mut [[f64; 3]],
    data: &DataIndex,
    corr: &mut Correspondences,
    boundary_weight: f64,
    border_factors: Option<&[f64]>,
    spacing: f64,
) -> Alignment {
    let layout = corr.layout.filter(|&(r, c)| r * c == x.len());
    let Some((cols, (sub_rows, sub_cols))) = layout
        .and_then(|(rows, cols)| subgrid(rows, cols, PREALIGN_VERTICES).map(|sub| (cols, sub)))
    else {
        return align_rigidly(
            x,
            None,
            data,
            corr,
            boundary_weight,
            border_factors,
            spacing,
        );
    };
    let picked: Vec<usize> = sub_rows
        .iter()
        .flat_map(|&r| sub_cols.iter().map(move |&c| r * cols + c))
        .collect();
    let mut sub: Vec<[f64; 3]> = picked.iter().map(|&v| x[v]).collect();
    let factors: Option<Vec<f64>> = border_factors.map(|f| {
        picked
            .iter()
            .map(|&v| f.get(v).copied().unwrap_or(1.0))
            .collect()
    });
    let shape = Grid::zeros(sub_rows.len(), sub_cols.len());
    let mut sub_corr =
        Correspondences::new(shape.inner_vertices(), shape.border_vertices(), corr.floor)
            .with_layout(shape.rows, shape.cols);
    align_rigidly(
        &mut sub,
        Some(x),
        data,
        &mut sub_corr,
        boundary_weight,
        factors.as_deref(),
        spacing,
    )
}

/// The ICP of [`prealign`] on `x`, each motion also applied to `all` when given (the whole grid
/// of a subgrid `x`); the distances are those of `all` (else `x`).
fn align_rigidly(
    x: &mut [[f64; 3]],
    mut all: Option<&mut [[f64; 3]]>,
    data: &DataIndex,
    corr: &mut Correspondences,
    boundary_weight: f64,
    border_factors: Option<&[f64]>,
    spacing: f64,
) -> Alignment {
    let start = all.as_deref().unwrap_or(x).to_vec();
    let moved_most = |x: &[[f64; 3]]| {
        x.iter()
            .zip(&start)
            .map(|(p, q)| vec3::dist(*p, *q))
            .fold(0.0, f64::max)
    };
    let mut src = Vec::with_capacity(x.len());
    let mut dst = Vec::with_capacity(x.len());
    let mut w = Vec::with_capacity(x.len());
    let mut last_step = 0.0;
    for _ in 0..PREALIGN_ITERATIONS {
        corr.refresh(x, data);
        src.clear();
        dst.clear();
        w.clear();
        for (m, weight, factors) in [
            (&corr.global, 1.0, None),
            (&corr.boundary, boundary_weight, border_factors),
        ] {
            for k in 0..m.vertices.len() {
                if m.inlier[k] {
                    let v = m.vertices[k];
                    src.push(x[v]);
                    dst.push(m.target[k]);
                    w.push(weight * factors.and_then(|f| f.get(v)).copied().unwrap_or(1.0));
                }
            }
        }
        if src.len() < 3 {
            break;
        }
        let Some(motion) = align(&src, &dst, &w) else {
            break;
        };
        // Moves `points` by the motion; returns the farthest any of them moved.
        let apply = |points: &mut [[f64; 3]]| {
            let mut moved = 0.0f64;
            for p in points.iter_mut() {
                let q = motion.apply(*p);
                moved = moved.max(vec3::dist(q, *p));
                *p = q;
            }
            moved
        };
        let moved_here = apply(x);
        let moved = match all.as_deref_mut() {
            Some(all) => apply(all),
            None => moved_here,
        };
        last_step = moved;
        if moved < PREALIGN_STOP_STEP * spacing {
            break;
        }
    }
    Alignment {
        moved: moved_most(all.as_deref().unwrap_or(x)),
        last_step,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::frame::Frame;
    use crate::grid::Grid;

    /// A flat 6x6 grid at 1 m on its interior data, whose boundary points lie 6 mm to the side
    /// of the border: only the border's matches move it.
    fn moved_with(factors: Option<&[f64]>) -> f64 {
        let mut g = Grid::zeros(6, 6);
        for (i, p) in g.positions.iter_mut().enumerate() {
            *p = [(i % 6) as f64 * 0.02, (i / 6) as f64 * 0.02, 1.0];
        }
        let inner = g.inner_vertices();
        let border = g.border_vertices();
        let data = DataIndex::new(&Frame {
            flagged_boundary: false,
            noise: None,
            interior: inner.iter().map(|&v| g.positions[v]).collect(),
            boundary: border
                .iter()
                .map(|&v| vec3::add(g.positions[v], [0.006, 0.0, 0.0]))
                .collect(),
            camera: None,
            observed: None,
        });
        let mut corr = Correspondences::new(inner, border, 0.05);
        let mut x = g.positions.clone();
        prealign(&mut x, &data, &mut corr, 1.5, factors, 0.02).moved
    }

    #[test]
    fn dense_grids_have_a_subgrid_of_at_most_the_limit() {
        assert_eq!(subgrid(15, 20, 300), None);
        let (r, c) = subgrid(64, 64, 300).unwrap();
        let expected: Vec<usize> = (0..64).step_by(4).chain([63]).collect();
        assert_eq!((r.clone(), c), (expected.clone(), expected));
        let (r, c) = subgrid(128, 96, 300).unwrap();
        assert!(r.len() * c.len() <= 300, "{} x {}", r.len(), c.len());
        assert_eq!((r[0], *r.last().unwrap(), *c.last().unwrap()), (0, 127, 95));
        // A long thin grid: its short side keeps its ends.
        let (r, c) = subgrid(2, 400, 300).unwrap();
        assert_eq!(r, [0, 1]);
        assert!(2 * c.len() <= 300 && c.len() > 100);
    }

    /// A 40x40 grid (on a subgrid of 14x14) whose data are its own vertices moved rigidly by
    /// less than half a spacing: every vertex of the grid, not only the subgrid's, lands on its
    /// moved copy.
    #[test]
    fn a_dense_grid_moves_whole_with_its_subgrid() {
        let n = 40;
        let mut g = Grid::zeros(n, n);
        for (i, p) in g.positions.iter_mut().enumerate() {
            *p = [(i % n) as f64 * 0.01, (i / n) as f64 * 0.01, 1.0];
        }
        let (a, t) = (0.01f64, [0.003, -0.002, 0.004]);
        let moved = |p: [f64; 3]| {
            let (x, y) = (
                p[0] * a.cos() - p[1] * a.sin(),
                p[0] * a.sin() + p[1] * a.cos(),
            );
            vec3::add([x, y, p[2]], t)
        };
        let (inner, border) = (g.inner_vertices(), g.border_vertices());
        let data = DataIndex::new(&Frame {
            flagged_boundary: false,
            noise: None,
            interior: inner.iter().map(|&v| moved(g.positions[v])).collect(),
            boundary: border.iter().map(|&v| moved(g.positions[v])).collect(),
            camera: None,
            observed: None,
        });
        let mut corr = Correspondences::new(inner, border, 0.05).with_layout(n, n);
        let mut x = g.positions.clone();
        prealign(&mut x, &data, &mut corr, 1.5, None, 0.02);
        for (p, q) in x.iter().zip(&g.positions) {
            assert!(vec3::dist(*p, moved(*q)) < 1e-9, "{p:?}");
        }
    }

    #[test]
    fn border_matches_weigh_by_their_factors() {
        let plain = moved_with(None);
        assert!(plain > 0.002, "{plain}");
        assert_eq!(moved_with(Some(&[1.0; 36])), plain);
        // With every border match at 0 the interior's exact matches keep the mesh in place.
        assert!(moved_with(Some(&[0.0; 36])) < 1e-9);
    }
}
