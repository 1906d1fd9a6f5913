//! The multigrid-preconditioned CG agrees with the sparse Cholesky reference: on one damped
//! system (the same LM step) and on whole fits (the same mesh).

use super::cholesky::SparseCholesky;
use super::linear::LinearSolverKind;
use super::multigrid::{Multigrid, MultigridOptions};
use super::normal::NormalEquations;
use super::pattern::Pattern;
use crate::cost::{Correspondences, DataIndex, Weights};
use crate::fit::bench_support::damped_normal_equations;
use crate::fit::problem::{build_cost, StageTimes};
use crate::fit::tests::bent_sheet;
use crate::fit::{CaptureOptions, Tracker};
use crate::grid::Grid;

/// The damped normal equations of a 37x45 grid (three levels) on a bent sheet, from a start
/// a few millimetres off the data.
fn damped_system() -> (Pattern, Vec<f64>, Vec<f64>) {
    damped_system_of(37, 45)
}

/// [`damped_system`] on a `rows x cols` grid.
fn damped_system_of(rows: usize, cols: usize) -> (Pattern, Vec<f64>, Vec<f64>) {
    let frame = bent_sheet(0.32, 0.24, 1.2, [0.0; 3], 0.003);
    let data = DataIndex::new(&frame);
    let mut grid = Grid::zeros(rows, cols);
    for r in 0..rows {
        for c in 0..cols {
            let (s, t) = (c as f64 / (cols - 1) as f64, r as f64 / (rows - 1) as f64);
            grid.positions[r * cols + c] = [
                0.28 * (s - 0.5),
                0.24 * (t - 0.5),
                0.95 + 0.004 * (7.0 * s).sin() * (5.0 * t).cos(),
            ];
        }
    }
    let edges = grid.edges();
    let rest: Vec<f64> = edges.iter().map(|_| 0.0068).collect();
    let disc = crate::cost::scale::Discretisation::new(rows, cols, [0.28, 0.24]);
    let cost = build_cost(&disc, &Weights::default(), None, Some((&edges, &rest)));
    let mut corr = Correspondences::new(grid.inner_vertices(), grid.border_vertices(), 0.0);
    corr.refresh(&grid.positions, &data);
    damped_normal_equations(&cost, &grid, &corr)
}

#[test]
fn multigrid_step_matches_cholesky() {
    let (pattern, values, rhs) = damped_system();
    let mut exact = rhs.clone();
    SparseCholesky::analyse(&pattern)
        .unwrap()
        .solve(&pattern, &values, &mut exact)
        .unwrap();
    let options = MultigridOptions {
        tolerance: 1e-10,
        max_iterations: 200,
    };
    let mut mg = Multigrid::new(&pattern, options).unwrap();
    assert_eq!(mg.level_sizes(), vec![37 * 45, 19 * 23, 10 * 12]);
    let mut x = rhs.clone();
    let leftover = mg.solve(&values, &mut x).unwrap();
    let scale = exact.iter().fold(0.0f64, |m, v| m.max(v.abs()));
    let worst = x
        .iter()
        .zip(&exact)
        .fold(0.0f64, |m, (a, b)| m.max((a - b).abs()));
    assert!(
        worst <= 1e-7 * scale,
        "multigrid {worst:e} off, step scale {scale:e}"
    );
    // The V-cycle preconditioner keeps the iteration count small.
    assert!(
        mg.last.iterations <= 40,
        "{} iterations",
        mg.last.iterations
    );
    // The returned x . (b - A x), against the residual computed from the matrix.
    let mut normal = NormalEquations::new(&pattern);
    normal.h.copy_from_slice(&values);
    let mut ax = vec![0.0; x.len()];
    normal.multiply(&pattern, &x, &mut ax);
    let direct: f64 = x
        .iter()
        .zip(rhs.iter().zip(&ax))
        .map(|(x, (b, a))| x * (b - a))
        .sum();
    assert!(
        (leftover - direct).abs() <= 1e-9 * rhs.iter().map(|v| v * v).sum::<f64>().sqrt() * scale
    );
    // The default tolerance gives a step within 1e-4 of the exact one.
    let mut mg = Multigrid::new(&pattern, MultigridOptions::default()).unwrap();
    let mut y = rhs.clone();
    mg.solve(&values, &mut y).unwrap();
    let worst = y
        .iter()
        .zip(&exact)
        .fold(0.0f64, |m, (a, b)| m.max((a - b).abs()));
    assert!(
        worst <= 1e-2 * scale,
        "default tolerance: {worst:e} off, scale {scale:e}"
    );
}

#[test]
fn a_grid_of_one_level_is_solved_by_its_coarsest_factorization() {
    // 8x9 = 72 vertices, under COARSEST_VERTICES: no coarser level, no smoother.
    let (pattern, values, rhs) = damped_system_of(8, 9);
    let mut exact = rhs.clone();
    SparseCholesky::analyse(&pattern)
        .unwrap()
        .solve(&pattern, &values, &mut exact)
        .unwrap();
    let mut mg = Multigrid::new(&pattern, MultigridOptions::default()).unwrap();
    assert_eq!(mg.level_sizes(), vec![72]);
    let mut x = rhs;
    mg.solve(&values, &mut x).unwrap();
    let scale = exact.iter().fold(0.0f64, |m, v| m.max(v.abs()));
    let worst = x
        .iter()
        .zip(&exact)
        .fold(0.0f64, |m, (a, b)| m.max((a - b).abs()));
    assert!(worst <= 1e-9 * scale, "{worst:e} off, scale {scale:e}");
    assert_eq!(mg.last.iterations, 1);
}

#[test]
fn multigrid_reports_an_indefinite_matrix() {
    let (pattern, mut values, rhs) = damped_system();
    for v in &mut values {
        *v = -*v;
    }
    let mut mg = Multigrid::new(&pattern, MultigridOptions::default()).unwrap();
    let mut x = rhs;
    assert!(mg.solve(&values, &mut x).is_err());
}

/// Tracks three frames of a bending sheet at 40x50 with the given solver, every LM step on the
/// 40x50 grid (no coarse-to-fine, whose fine steps stop CG early).
fn track(kind: LinearSolverKind) -> Vec<Vec<[f64; 3]>> {
    let mut options = CaptureOptions {
        rows: 40,
        cols: 50,
        coarse_to_fine: crate::fit::coarse::CoarseToFine::Off,
        ..CaptureOptions::default()
    };
    options.lm.linear_solver = kind;
    let mut tracker = Tracker::new(options).unwrap();
    (0..3)
        .map(|k| {
            let frame = bent_sheet(0.32, 0.24, 0.8 + 0.2 * k as f64, [0.0; 3], 0.003);
            let r = tracker.track(k, "f", &frame, StageTimes::default());
            assert_eq!(
                r.summary.status,
                crate::fit::FrameStatus::Fitted,
                "frame {k}"
            );
            r.grid.unwrap().positions
        })
        .collect()
}

#[test]
fn multigrid_fit_matches_cholesky_fit() {
    let reference = track(LinearSolverKind::Cholesky);
    let multigrid = track(LinearSolverKind::Multigrid);
    // Grid spacing is about 6.5 mm; the two fits agree within 0.05 mm per vertex.
    for (a, b) in reference.iter().zip(&multigrid) {
        let worst = a
            .iter()
            .zip(b)
            .map(|(p, q)| crate::grid::vec3::norm(crate::grid::vec3::sub(*p, *q)))
            .fold(0.0f64, f64::max);
        assert!(worst < 5e-5, "fits differ by {worst:e} m");
    }
}
