//! Time of one damped LM linear solve at dense grid sizes: the multigrid-preconditioned CG
//! (`--solver multigrid`, what `auto` uses from 700 vertices on) against the sparse Cholesky
//! reference.
//!
//! Run with `cargo bench --bench solver` (about a minute). Setup builds, per grid size, the
//! damped normal equations `(H + 1e-3 diag(H)) s = -g` of the capture's cost (default weights,
//! inextensibility included) on a bent sheet of 0.32 x 0.24 m sampled every 3 mm, from a start a
//! few millimetres off it; each iteration then solves that system once, from scratch, as an LM
//! step does (multigrid: gather, Galerkin products, CG; Cholesky: numeric factorization and
//! solve). The closest points and the assembly are not measured.

use criterion::{BenchmarkId, Criterion};
use drape::cost::scale::Discretisation;
use drape::cost::{Correspondences, DataIndex, Weights};
use drape::fit::problem::build_cost;
use drape::solver::cholesky::SparseCholesky;
use drape::solver::multigrid::{Multigrid, MultigridOptions};
use drape::solver::normal::{NormalEquations, NormalSink};
use drape::solver::pattern::Pattern;
use drape::{Frame, Grid};
use std::time::Duration;

/// Grid sizes measured.
const GRIDS: [(usize, usize); 3] = [(32, 32), (64, 64), (128, 128)];

/// A point of the bent sheet at material coordinates `(s, t)` (metres from its centre).
fn sheet(s: f64, t: f64) -> [f64; 3] {
    let radius = 0.2;
    let angle = s / radius;
    [radius * angle.sin(), t, 1.0 + radius * (1.0 - angle.cos())]
}

/// The lower-triangular values and the right-hand side of one damped LM system.
fn damped_system(rows: usize, cols: usize) -> (Pattern, Vec<f64>, Vec<f64>) {
    let (w, h) = (0.32, 0.24);
    let mut frame = Frame::default();
    let (n, m) = ((w / 0.003) as usize, (h / 0.003) as usize);
    for i in 0..=n {
        for j in 0..=m {
            let (s, t) = (
                w * (i as f64 / n as f64 - 0.5),
                h * (j as f64 / m as f64 - 0.5),
            );
            let p = sheet(s, t);
            if i == 0 || j == 0 || i == n || j == m {
                frame.boundary.push(p);
            } else {
                frame.interior.push(p);
            }
        }
    }
    let data = DataIndex::new(&frame);
    let mut grid = Grid::zeros(rows, cols);
    for r in 0..rows {
        for c in 0..cols {
            let (s, t) = (c as f64 / (cols - 1) as f64, r as f64 / (rows - 1) as f64);
            let mut p = sheet(w * (s - 0.5) * 0.97, h * (t - 0.5) * 0.97);
            p[2] += 0.004 * (7.0 * s).sin() * (5.0 * t).cos();
            grid.positions[r * cols + c] = p;
        }
    }
    let edges = grid.edges();
    let disc = Discretisation::new(rows, cols, [w, h]);
    let rest: Vec<f64> = edges
        .iter()
        .map(|&(a, b)| {
            let (ra, ca) = (a / cols, a % cols);
            let (rb, cb) = (b / cols, b % cols);
            let dr = (ra as f64 - rb as f64) * h / (rows - 1) as f64;
            let dc = (ca as f64 - cb as f64) * w / (cols - 1) as f64;
            (dr * dr + dc * dc).sqrt()
        })
        .collect();
    let cost = build_cost(&disc, &Weights::default(), None, Some((&edges, &rest)));
    let mut corr = Correspondences::new(
        grid.inner_vertices(),
        grid.border_vertices(),
        disc.reference,
    );
    corr.refresh(&grid.positions, &data);
    let pattern = Pattern::new(rows, cols);
    let mut normal = NormalEquations::new(&pattern);
    cost.evaluate_into(
        &grid.positions,
        &corr,
        &mut NormalSink {
            pattern: &pattern,
            normal: &mut normal,
        },
        &mut Vec::new(),
    );
    let mut values = normal.h.clone();
    for k in 0..pattern.dim() {
        values[pattern.col_ptr[k]] *= 1.0 + 1e-3;
    }
    let rhs: Vec<f64> = normal.g.iter().map(|g| -g).collect();
    (pattern, values, rhs)
}

fn main() {
    rayon::ThreadPoolBuilder::new()
        .num_threads(1)
        .build_global()
        .expect("one-thread rayon pool");
    let mut c = Criterion::default()
        .measurement_time(Duration::from_secs(5))
        .warm_up_time(Duration::from_secs(1))
        .sample_size(20)
        .configure_from_args();
    let mut group = c.benchmark_group("damped_solve");
    for &(rows, cols) in &GRIDS {
        let (pattern, values, rhs) = damped_system(rows, cols);
        let label = format!("{rows}x{cols}");
        let mut mg = Multigrid::new(&pattern, MultigridOptions::default()).expect("hierarchy");
        let mut x = rhs.clone();
        mg.solve(&values, &mut x).expect("positive definite");
        println!(
            "{label}: multigrid levels {:?}, {} CG iterations to {:.1e}",
            mg.level_sizes(),
            mg.last.iterations,
            mg.last.relative_residual
        );
        group.bench_function(BenchmarkId::new("multigrid", &label), |b| {
            b.iter(|| {
                x.copy_from_slice(&rhs);
                mg.solve(&values, &mut x).expect("positive definite")
            })
        });
        if rows * cols <= 64 * 64 {
            let mut chol = SparseCholesky::analyse(&pattern).expect("symbolic");
            group.bench_function(BenchmarkId::new("cholesky", &label), |b| {
                b.iter(|| {
                    x.copy_from_slice(&rhs);
                    chol.solve(&pattern, &values, &mut x)
                        .expect("positive definite")
                })
            });
        }
    }
    group.finish();
    c.final_summary();
}
