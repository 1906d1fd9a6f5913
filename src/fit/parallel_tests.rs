//! The two-thread assembly of dense grids gives the sequential normal equations.

use super::problem::{build_cost, FrameProblem, PARALLEL_ASSEMBLY_VERTICES};
use super::tests::bent_sheet;
use crate::cost::{Correspondences, DataIndex, Weights};
use crate::grid::Grid;
use crate::solver::lm::Problem;
use crate::solver::normal::{NormalEquations, NormalSink};
use crate::solver::pattern::Pattern;

#[test]
fn parallel_assembly_matches_sequential() {
    let (rows, cols) = (48, 50);
    assert!(rows * cols >= PARALLEL_ASSEMBLY_VERTICES);
    let frame = bent_sheet(0.32, 0.24, 1.0, [0.0; 3], 0.004);
    let data = DataIndex::new(&frame);
    let mut grid = Grid::zeros(rows, cols);
    for r in 0..rows {
        for c in 0..cols {
            let (s, t) = (c as f64 / (cols - 1) as f64, r as f64 / (rows - 1) as f64);
            grid.positions[r * cols + c] = [0.3 * (s - 0.5), 0.24 * (t - 0.5), 0.97 + 0.01 * s];
        }
    }
    let edges = grid.edges();
    let rest: Vec<f64> = edges.iter().map(|_| 0.006).collect();
    let previous: Vec<[f64; 3]> = grid
        .positions
        .iter()
        .map(|p| [p[0], p[1], p[2] + 0.002])
        .collect();
    let make = || {
        build_cost(
            &crate::cost::scale::Discretisation::new(rows, cols, [0.3, 0.24]),
            &Weights::default(),
            Some(&previous),
            Some((&edges, &rest)),
        )
    };
    let pattern = Pattern::new(rows, cols);
    let corr = || Correspondences::new(grid.inner_vertices(), grid.border_vertices(), 0.0);
    // Parallel, through the problem.
    let mut problem = FrameProblem::new(make(), &data, corr(), &pattern);
    let mut parallel = NormalEquations::new(&pattern);
    problem.evaluate(&grid.positions, Some(&mut parallel));
    // Sequential, term after term into one sink.
    let mut c = corr();
    c.refresh(&grid.positions, &data);
    let mut sequential = NormalEquations::new(&pattern);
    let mut per_term = Vec::new();
    make().evaluate_into(
        &grid.positions,
        &c,
        &mut NormalSink {
            pattern: &pattern,
            normal: &mut sequential,
        },
        &mut per_term,
    );
    let close = |a: f64, b: f64| (a - b).abs() <= 1e-12 * a.abs().max(b.abs()).max(1e-300);
    assert!(parallel
        .h
        .iter()
        .zip(&sequential.h)
        .all(|(&a, &b)| (a - b).abs() <= 1e-12 * (1.0 + b.abs())));
    assert!(parallel
        .g
        .iter()
        .zip(&sequential.g)
        .all(|(&a, &b)| (a - b).abs() <= 1e-15 + 1e-12 * b.abs()));
    assert!(close(parallel.cost, sequential.cost));
    assert_eq!(problem.per_term.len(), per_term.len());
    for (a, b) in problem.per_term.iter().zip(&per_term) {
        assert!(close(*a, *b), "per-term cost {a} vs {b}");
    }
}
