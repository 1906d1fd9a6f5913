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
use drape::fit::bench_support::DampedSystem;
use std::time::Duration;

/// Grid sizes measured.
const GRIDS: [(usize, usize); 3] = [(32, 32), (64, 64), (128, 128)];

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
        let label = format!("{rows}x{cols}");
        let mut system = DampedSystem::new(rows, cols, rows * cols <= 64 * 64).expect("the system");
        let rhs = system.rhs.clone();
        let mut x = rhs.clone();
        assert!(system.solve_multigrid(&mut x), "positive definite");
        let (levels, iterations, residual) = system.multigrid_summary();
        println!(
            "{label}: multigrid levels {levels:?}, {iterations} CG iterations to {residual:.1e}"
        );
        group.bench_function(BenchmarkId::new("multigrid", &label), |b| {
            b.iter(|| {
                x.copy_from_slice(&rhs);
                assert!(system.solve_multigrid(&mut x), "positive definite")
            })
        });
        if system.solve_cholesky(&mut x.clone()).is_some() {
            group.bench_function(BenchmarkId::new("cholesky", &label), |b| {
                b.iter(|| {
                    x.copy_from_slice(&rhs);
                    assert_eq!(
                        system.solve_cholesky(&mut x),
                        Some(true),
                        "positive definite"
                    )
                })
            });
        }
    }
    group.finish();
    c.final_summary();
}
