//! Test helpers: a dense Jacobian sink and finite-difference checks of terms, and a small camera.

use super::{Correspondences, DataIndex, ResidualSink, Term};

/// Collects residuals and dense Jacobian rows, each scaled by sqrt(weight).
#[derive(Default)]
pub struct DenseSink {
    pub n: usize,
    pub residuals: Vec<f64>,
    pub jacobian: Vec<Vec<f64>>,
}

impl ResidualSink for DenseSink {
    fn linear(&mut self, weight: f64, vertices: &[usize], coeffs: &[f64], r: [f64; 3]) {
        let s = weight.sqrt();
        for d in 0..3 {
            let mut row = vec![0.0; 3 * self.n];
            for (&v, &c) in vertices.iter().zip(coeffs) {
                row[3 * v + d] += s * c;
            }
            self.residuals.push(s * r[d]);
            self.jacobian.push(row);
        }
    }
    fn scalar(&mut self, weight: f64, vertices: [usize; 2], grads: [[f64; 3]; 2], r: f64) {
        let s = weight.sqrt();
        let mut row = vec![0.0; 3 * self.n];
        for (k, &v) in vertices.iter().enumerate() {
            for d in 0..3 {
                row[3 * v + d] += s * grads[k][d];
            }
        }
        self.residuals.push(s * r);
        self.jacobian.push(row);
    }
    fn scalar_at_point(
        &mut self,
        weight: f64,
        vertices: &[usize],
        coeffs: &[f64],
        grad: [f64; 3],
        r: f64,
    ) {
        let s = weight.sqrt();
        let mut row = vec![0.0; 3 * self.n];
        for (&v, &c) in vertices.iter().zip(coeffs) {
            for d in 0..3 {
                row[3 * v + d] += s * c * grad[d];
            }
        }
        self.residuals.push(s * r);
        self.jacobian.push(row);
    }
}

/// Residuals and Jacobian of `term` at `x`, with correspondences refreshed at `x`.
pub fn dense(
    term: &dyn Term,
    x: &[[f64; 3]],
    corr: &mut Correspondences,
    data: &DataIndex,
) -> DenseSink {
    corr.refresh(x, data);
    let mut sink = DenseSink {
        n: x.len(),
        ..Default::default()
    };
    term.evaluate(x, corr, &mut sink);
    sink
}

/// Largest absolute difference between the analytic Jacobian and central finite differences.
pub fn max_jacobian_error(
    term: &dyn Term,
    x: &[[f64; 3]],
    corr: &mut Correspondences,
    data: &DataIndex,
    h: f64,
) -> f64 {
    let base = dense(term, x, corr, data);
    let mut worst: f64 = 0.0;
    for v in 0..x.len() {
        for d in 0..3 {
            let mut xp = x.to_vec();
            let mut xm = x.to_vec();
            xp[v][d] += h;
            xm[v][d] -= h;
            let rp = dense(term, &xp, corr, data).residuals;
            let rm = dense(term, &xm, corr, data).residuals;
            assert_eq!(
                rp.len(),
                base.residuals.len(),
                "residual count changed under perturbation"
            );
            for i in 0..rp.len() {
                let fd = (rp[i] - rm[i]) / (2.0 * h);
                worst = worst.max((fd - base.jacobian[i][3 * v + d]).abs());
            }
        }
    }
    worst
}

/// A 64x48-pixel camera with a 60-pixel focal length (about 56 degrees across).
pub fn camera_64x48() -> crate::io::intrinsics::Intrinsics {
    crate::io::intrinsics::Intrinsics {
        width: 64,
        height: 48,
        fx: 60.0,
        fy: 60.0,
        cx: 31.5,
        cy: 23.5,
    }
}
