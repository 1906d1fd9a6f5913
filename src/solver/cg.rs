//! Preconditioned conjugate gradients, the loop shared by the multigrid solver (one V-cycle as
//! the preconditioner, `super::multigrid`) and the coarse grid's reused factorization (an
//! earlier step's Cholesky factor, `super::reused`).

/// A system CG runs on: the matrix `A` and the preconditioner `M^-1`, both symmetric positive
/// definite.
pub(crate) trait System {
    /// `q = A p`.
    fn multiply(&mut self, p: &[f64], q: &mut [f64]);
    /// `z = M^-1 r`.
    fn precondition(&mut self, r: &[f64], z: &mut [f64]);
}

/// CG's work vectors, each of the system's dimension: `r` holds the right-hand side on entry
/// to [`solve`] and the residual `b - A x` on exit.
#[derive(Debug, Clone)]
pub(crate) struct Vectors {
    pub r: Vec<f64>,
    pub z: Vec<f64>,
    pub p: Vec<f64>,
    pub q: Vec<f64>,
}

impl Vectors {
    /// Zero vectors of dimension `n`.
    pub fn new(n: usize) -> Vectors {
        Vectors {
            r: vec![0.0; n],
            z: vec![0.0; n],
            p: vec![0.0; n],
            q: vec![0.0; n],
        }
    }
}

/// How a run of [`solve`] ended.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum End {
    /// `|r| <= tolerance |b|` (also when `b` is zero).
    Converged,
    /// `max_iterations` done without converging.
    IterationLimit,
    /// `p . A p` was not positive (or not a number) along a search direction.
    NotPositive,
}

/// What a run of [`solve`] did.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct Run {
    /// Iterations completed.
    pub iterations: usize,
    /// `|r| / |b|` at the end (0 for a zero `b`).
    pub relative_residual: f64,
    /// How it ended.
    pub end: End,
}

/// `a . b`, summed in order.
pub(crate) fn dot(a: &[f64], b: &[f64]) -> f64 {
    a.iter().zip(b).map(|(x, y)| x * y).sum()
}

/// CG on `A x = b` from `x = 0`, with `b` in `v.r` (the residual there on return) and `x`
/// overwritten, until `|r| <= tolerance |b|` or `max_iterations`.
pub(crate) fn solve(
    system: &mut impl System,
    x: &mut [f64],
    v: &mut Vectors,
    tolerance: f64,
    max_iterations: usize,
) -> Run {
    x.fill(0.0);
    let b_norm = dot(&v.r, &v.r).sqrt();
    let mut run = Run {
        iterations: 0,
        relative_residual: 0.0,
        end: End::Converged,
    };
    if b_norm == 0.0 {
        return run;
    }
    let goal = tolerance * b_norm;
    system.precondition(&v.r, &mut v.z);
    v.p.copy_from_slice(&v.z);
    let mut rz = dot(&v.r, &v.z);
    let mut r_norm = b_norm;
    run.end = End::IterationLimit;
    while run.iterations < max_iterations {
        system.multiply(&v.p, &mut v.q);
        let pq = dot(&v.p, &v.q);
        if !(pq > 0.0) {
            run.end = End::NotPositive;
            return run;
        }
        let alpha = rz / pq;
        for k in 0..x.len() {
            x[k] += alpha * v.p[k];
            v.r[k] -= alpha * v.q[k];
        }
        run.iterations += 1;
        r_norm = dot(&v.r, &v.r).sqrt();
        if r_norm <= goal {
            run.end = End::Converged;
            break;
        }
        system.precondition(&v.r, &mut v.z);
        let rz_new = dot(&v.r, &v.z);
        let beta = rz_new / rz;
        rz = rz_new;
        for (p, z) in v.p.iter_mut().zip(&v.z) {
            *p = z + beta * *p;
        }
    }
    run.relative_residual = r_norm / b_norm;
    run
}
