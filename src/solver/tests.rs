//! The sparse normal equations and Cholesky solve agree with a dense J^T J and a dense solve.

use super::cholesky::SparseCholesky;
use super::normal::{NormalEquations, NormalSink};
use super::pattern::Pattern;
use crate::cost::testing::DenseSink;
use crate::cost::{Correspondences, DataIndex, Weights};
use crate::fit::problem::build_cost;
use crate::frame::Frame;
use crate::grid::Grid;

fn dense_solve(mut a: Vec<Vec<f64>>, mut b: Vec<f64>) -> Vec<f64> {
    let n = b.len();
    for k in 0..n {
        let p = (k..n)
            .max_by(|&i, &j| a[i][k].abs().total_cmp(&a[j][k].abs()))
            .unwrap();
        a.swap(k, p);
        b.swap(k, p);
        for i in k + 1..n {
            let f = a[i][k] / a[k][k];
            for j in k..n {
                a[i][j] -= f * a[k][j];
            }
            b[i] -= f * b[k];
        }
    }
    let mut x = vec![0.0; n];
    for k in (0..n).rev() {
        let s: f64 = (k + 1..n).map(|j| a[k][j] * x[j]).sum();
        x[k] = (b[k] - s) / a[k][k];
    }
    x
}

#[test]
fn sparse_and_dense_agree() {
    let (rows, cols) = (5, 7);
    let mut grid = Grid::zeros(rows, cols);
    for r in 0..rows {
        for c in 0..cols {
            grid.positions[r * cols + c] = [
                c as f64 * 0.02,
                r as f64 * 0.02 + 0.001 * c as f64,
                1.0 + 0.01 * ((r * c) as f64).sin(),
            ];
        }
    }
    let mut interior = Vec::new();
    for i in 0..60 {
        for j in 0..40 {
            interior.push([
                i as f64 * 0.002,
                j as f64 * 0.002,
                1.0 + 0.003 * (i as f64 * 0.3).cos(),
            ]);
        }
    }
    let boundary = (0..60).map(|i| [i as f64 * 0.002, -0.001, 1.0]).collect();
    let data = DataIndex::new(&Frame {
        flagged_boundary: false,
        noise: None,
        interior,
        boundary,
        camera: None,
        observed: None,
    });
    let edges = grid.edges();
    let rest: Vec<f64> = edges.iter().map(|_| 0.019).collect();
    let prev: Vec<[f64; 3]> = grid
        .positions
        .iter()
        .map(|p| [p[0], p[1], p[2] + 0.004])
        .collect();
    let disc = crate::cost::scale::Discretisation::new(rows, cols, [0.12, 0.09]);
    let cost = build_cost(
        &disc,
        &Weights::default(),
        Some(&prev),
        Some((&edges, &rest)),
    );
    let mut corr = Correspondences::new(grid.inner_vertices(), grid.border_vertices(), 0.0);
    corr.refresh(&grid.positions, &data);

    let pattern = Pattern::new(rows, cols);
    let mut normal = NormalEquations::new(&pattern);
    let mut per_term = Vec::new();
    cost.evaluate_into(
        &grid.positions,
        &corr,
        &mut NormalSink {
            pattern: &pattern,
            normal: &mut normal,
        },
        &mut per_term,
    );
    let mut dense = DenseSink {
        n: grid.len(),
        ..Default::default()
    };
    cost.evaluate_into(&grid.positions, &corr, &mut dense, &mut per_term);

    let n = pattern.dim();
    let mut h = vec![vec![0.0; n]; n];
    let mut g = vec![0.0; n];
    for (row, r) in dense.jacobian.iter().zip(&dense.residuals) {
        for i in 0..n {
            if row[i] == 0.0 {
                continue;
            }
            g[i] += row[i] * r;
            for j in 0..n {
                h[i][j] += row[i] * row[j];
            }
        }
    }
    // Same H and g.
    let mut sparse_full = vec![vec![0.0; n]; n];
    for col in 0..n {
        for k in pattern.col_ptr[col]..pattern.col_ptr[col + 1] {
            let row = pattern.row_idx[k];
            sparse_full[row][col] = normal.h[k];
            sparse_full[col][row] = normal.h[k];
        }
    }
    for i in 0..n {
        assert!((g[i] - normal.g[i]).abs() < 1e-12);
        for j in 0..n {
            assert!(
                (h[i][j] - sparse_full[i][j]).abs() < 1e-9,
                "H[{i}][{j}] {} vs {}",
                h[i][j],
                sparse_full[i][j]
            );
        }
    }
    let cost_dense: f64 = dense.residuals.iter().map(|r| r * r).sum();
    assert!((cost_dense - normal.cost).abs() < 1e-12 * cost_dense.max(1.0));
    // Same solve of the damped system.
    let mut values = normal.h.clone();
    for k in 0..n {
        values[pattern.col_ptr[k]] *= 1.01;
        h[k][k] *= 1.01;
    }
    let mut x = g.clone();
    SparseCholesky::analyse(&pattern)
        .unwrap()
        .solve(&pattern, &values, &mut x)
        .unwrap();
    let y = dense_solve(h, g);
    let scale = y.iter().fold(0.0f64, |m, v| m.max(v.abs()));
    for (a, b) in x.iter().zip(&y) {
        assert!((a - b).abs() < 1e-9 * scale, "sparse {a} vs dense {b}");
    }
}

/// `scalars_at_points` of [`NormalSink`] sums a batch's blocks before writing them; at a cell's
/// four vertices and at four that are not a cell's (its other path), over batches longer than
/// its chunk, it must give what the residuals give one at a time.
#[test]
fn batched_scalars_at_points_match_one_at_a_time() {
    use crate::cost::ResidualSink;
    let pattern = Pattern::new(4, 5);
    let (mut coeffs, mut grads, mut r) = (Vec::new(), Vec::new(), Vec::new());
    for i in 0..11 {
        let t = i as f64;
        let (a, b) = ((0.1 + 0.07 * t) % 1.0, (0.3 + 0.11 * t) % 1.0);
        coeffs.push([(1.0 - a) * (1.0 - b), a * (1.0 - b), (1.0 - a) * b, a * b]);
        grads.push([(0.3 * t).sin(), (0.7 * t).cos(), 0.2 - 0.05 * t]);
        r.push(0.01 * (t - 4.5));
    }
    for vertices in [[6, 7, 11, 12], [0, 1, 2, 6]] {
        let mut batched = NormalEquations::new(&pattern);
        NormalSink {
            pattern: &pattern,
            normal: &mut batched,
        }
        .scalars_at_points(2.5, &vertices, &coeffs, &grads, &r);
        let mut single = NormalEquations::new(&pattern);
        let mut sink = NormalSink {
            pattern: &pattern,
            normal: &mut single,
        };
        for ((c, g), &ri) in coeffs.iter().zip(&grads).zip(&r) {
            sink.scalar_at_point(2.5, &vertices, c, *g, ri);
        }
        assert!(single.h.iter().any(|&v| v != 0.0));
        for (a, b) in batched
            .h
            .iter()
            .zip(&single.h)
            .chain(batched.g.iter().zip(&single.g))
        {
            assert!((a - b).abs() <= 1e-12, "{vertices:?}: {a} against {b}");
        }
        assert!((batched.cost - single.cost).abs() <= 1e-12 * single.cost);
    }
}
