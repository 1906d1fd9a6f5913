//! Accumulation of the Gauss-Newton normal equations `H = J^T W J`, `g = J^T W r` straight into the
//! fixed pattern, without forming J.

use super::pattern::Pattern;
use crate::cost::ResidualSink;

/// Values of `H` (lower triangle, in the pattern's CSC order), `g`, and the cost `sum w r^2`.
#[derive(Debug, Clone)]
pub struct NormalEquations {
    /// CSC values of the lower triangle of H, same order as `Pattern::row_idx`.
    pub h: Vec<f64>,
    /// Gradient half `J^T W r`, length 3*R*C, vertex-major (x, y, z per vertex).
    pub g: Vec<f64>,
    /// Cost accumulated so far.
    pub cost: f64,
}

impl NormalEquations {
    /// Zeroed buffers for `pattern`.
    pub fn new(pattern: &Pattern) -> NormalEquations {
        NormalEquations {
            h: vec![0.0; pattern.nnz()],
            g: vec![0.0; pattern.dim()],
            cost: 0.0,
        }
    }

    /// Resets to zero without reallocating.
    pub fn clear(&mut self) {
        self.h.fill(0.0);
        self.g.fill(0.0);
        self.cost = 0.0;
    }

    /// The diagonal of H, length 3*R*C.
    pub fn diagonal(&self, pattern: &Pattern) -> Vec<f64> {
        (0..pattern.dim())
            .map(|k| self.h[pattern.col_ptr[k]])
            .collect()
    }

    /// `y = H x` using the stored lower triangle ([`Pattern::multiply_symmetric`]).
    pub fn multiply(&self, pattern: &Pattern, x: &[f64], y: &mut [f64]) {
        pattern.multiply_symmetric(&self.h, x, y);
    }
}

/// A [`ResidualSink`] writing into [`NormalEquations`] over a [`Pattern`]: the cost, the
/// gradient `g` and, when `HESSIAN`, `H`. Used through its two names, [`NormalSink`] and
/// [`GradientSink`].
pub struct Sink<'a, const HESSIAN: bool> {
    /// The pattern the values follow.
    pub pattern: &'a Pattern,
    /// The buffers being filled.
    pub normal: &'a mut NormalEquations,
}

/// The sink of the whole normal equations: cost, `g` and `H`.
pub type NormalSink<'a> = Sink<'a, true>;

/// The sink of the cost and `g` alone, for a term whose part of `H` is already known
/// ([`crate::cost::Term::constant_hessian`]): the same code as [`NormalSink`] without the
/// writes to `H`, so the same sums in the same order, bit for bit; `H` is left as it is.
pub type GradientSink<'a> = Sink<'a, false>;

impl<const HESSIAN: bool> Sink<'_, HESSIAN> {
    #[inline]
    fn add_scaled_identity(&mut self, p: usize, q: usize, s: f64) {
        let slot = self
            .pattern
            .slot(p, q)
            .expect("terms couple only stencil neighbours");
        for a in 0..3 {
            let k = self.pattern.value_index(slot, a, a);
            self.normal.h[k] += s;
        }
    }

    /// Adds the symmetric 3x3 matrix `m` (entries 00, 10, 20, 11, 21, 22) to block (p, q) of
    /// the full symmetric H (to the stored lower block; symmetric, so either order).
    #[inline]
    fn add_symmetric(&mut self, p: usize, q: usize, m: &[f64; 6]) {
        let slot = self
            .pattern
            .slot(p, q)
            .expect("terms couple only stencil neighbours");
        self.add_symmetric_at(slot, m);
    }

    /// [`NormalSink::add_symmetric`] at a slot already looked up.
    #[inline]
    fn add_symmetric_at(&mut self, slot: crate::solver::pattern::BlockSlot, m: &[f64; 6]) {
        let h = &mut self.normal.h;
        let col = |b: usize| self.pattern.value_index(slot, b, b);
        if slot.i == slot.j {
            // Column b holds rows b..3 of the lower block, contiguously.
            let (c0, c1, c2) = (col(0), col(1), col(2));
            h[c0] += m[0];
            h[c0 + 1] += m[1];
            h[c0 + 2] += m[2];
            h[c1] += m[3];
            h[c1 + 1] += m[4];
            h[c2] += m[5];
        } else {
            // Column b holds rows 0..3 of the block, contiguously; the block is symmetric.
            let start = |b: usize| self.pattern.value_index(slot, 0, b);
            let (c0, c1, c2) = (start(0), start(1), start(2));
            h[c0] += m[0];
            h[c0 + 1] += m[1];
            h[c0 + 2] += m[2];
            h[c1] += m[1];
            h[c1 + 1] += m[3];
            h[c1 + 2] += m[4];
            h[c2] += m[2];
            h[c2 + 1] += m[4];
            h[c2 + 2] += m[5];
        }
    }

    #[inline]
    fn add_outer(&mut self, p: usize, q: usize, u: [f64; 3], v: [f64; 3], s: f64) {
        // Adds s * u v^T to block (p, q) of the full symmetric H, i.e. to the stored lower block.
        let slot = self
            .pattern
            .slot(p, q)
            .expect("terms couple only stencil neighbours");
        let (u, v) = if p >= q { (u, v) } else { (v, u) };
        for b in 0..3 {
            let first = if slot.i == slot.j { b } else { 0 };
            for a in first..3 {
                let k = self.pattern.value_index(slot, a, b);
                self.normal.h[k] += s * u[a] * v[b];
            }
        }
    }
}

impl<const HESSIAN: bool> ResidualSink for Sink<'_, HESSIAN> {
    fn linear(&mut self, weight: f64, vertices: &[usize], coeffs: &[f64], r: [f64; 3]) {
        self.normal.cost += weight * (r[0] * r[0] + r[1] * r[1] + r[2] * r[2]);
        for (x, (&p, &cp)) in vertices.iter().zip(coeffs).enumerate() {
            for k in 0..3 {
                self.normal.g[3 * p + k] += weight * cp * r[k];
            }
            if !HESSIAN {
                continue;
            }
            for (&q, &cq) in vertices[..=x].iter().zip(&coeffs[..=x]) {
                // Off-diagonal pairs appear once here; the lower block holds them once.
                self.add_scaled_identity(p, q, weight * cp * cq);
            }
        }
    }

    fn scalar(&mut self, weight: f64, vertices: [usize; 2], grads: [[f64; 3]; 2], r: f64) {
        self.normal.cost += weight * r * r;
        for (x, &p) in vertices.iter().enumerate() {
            for k in 0..3 {
                self.normal.g[3 * p + k] += weight * grads[x][k] * r;
            }
        }
        if !HESSIAN {
            return;
        }
        let [p, q] = vertices;
        self.add_outer(p, p, grads[0], grads[0], weight);
        self.add_outer(q, q, grads[1], grads[1], weight);
        self.add_outer(p, q, grads[0], grads[1], weight);
    }

    fn scalar_at_point(
        &mut self,
        weight: f64,
        vertices: &[usize],
        coeffs: &[f64],
        grad: [f64; 3],
        r: f64,
    ) {
        self.normal.cost += weight * r * r;
        for (x, (&p, &cp)) in vertices.iter().zip(coeffs).enumerate() {
            for k in 0..3 {
                self.normal.g[3 * p + k] += weight * cp * grad[k] * r;
            }
            if !HESSIAN {
                continue;
            }
            for (&q, &cq) in vertices[..=x].iter().zip(&coeffs[..=x]) {
                self.add_outer(p, q, grad, grad, weight * cp * cq);
            }
        }
    }

    fn scalars_at_points(
        &mut self,
        weight: f64,
        vertices: &[usize; 4],
        coeffs: &[[f64; 4]],
        grads: &[[f64; 3]],
        r: &[f64],
    ) {
        // Per residual: the six entries of g g^T and the ten w c_a c_b of the vertex pairs
        // (a, b), a >= b; then per pair the sum over residuals of w c_a c_b g g^T, written once.
        // Residuals go through in chunks of CHUNK, each pair's sum running over them in order.
        const CHUNK: usize = 8;
        let mut blocks = [[0.0f64; 6]; 10];
        let mut grad = [[0.0f64; 3]; 4];
        let mut outer = [[0.0f64; 6]; CHUNK];
        let mut scales = [[0.0f64; 10]; CHUNK];
        let n = r.len().min(coeffs.len()).min(grads.len());
        for start in (0..n).step_by(CHUNK) {
            let m = CHUNK.min(n - start);
            for i in 0..m {
                let (c, g, ri) = (&coeffs[start + i], &grads[start + i], r[start + i]);
                self.normal.cost += weight * ri * ri;
                let wc = [weight * c[0], weight * c[1], weight * c[2], weight * c[3]];
                for (ga, &wa) in grad.iter_mut().zip(&wc) {
                    for (gk, &dk) in ga.iter_mut().zip(g) {
                        *gk += wa * dk * ri;
                    }
                }
                if !HESSIAN {
                    continue;
                }
                outer[i] = [
                    g[0] * g[0],
                    g[1] * g[0],
                    g[2] * g[0],
                    g[1] * g[1],
                    g[2] * g[1],
                    g[2] * g[2],
                ];
                let mut pair = 0;
                for (a, &wa) in wc.iter().enumerate() {
                    for &cb in &c[..=a] {
                        scales[i][pair] = wa * cb;
                        pair += 1;
                    }
                }
            }
            if !HESSIAN {
                continue;
            }
            for (pair, block) in blocks.iter_mut().enumerate() {
                for (o, sc) in outer[..m].iter().zip(&scales[..m]) {
                    let sp = sc[pair];
                    for (e, &v) in block.iter_mut().zip(o) {
                        *e += sp * v;
                    }
                }
            }
        }
        for a in 0..4 {
            for k in 0..3 {
                self.normal.g[3 * vertices[a] + k] += grad[a][k];
            }
        }
        if !HESSIAN {
            return;
        }
        match self.pattern.cell_slots(vertices) {
            Some(slots) => {
                for (pair, slot) in slots.into_iter().enumerate() {
                    self.add_symmetric_at(slot, &blocks[pair]);
                }
            }
            None => {
                let mut pair = 0;
                for a in 0..4 {
                    for b in 0..=a {
                        self.add_symmetric(vertices[a], vertices[b], &blocks[pair]);
                        pair += 1;
                    }
                }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Residuals of every kind a term writes, on a 4x5 grid (neighbours within the stencil).
    fn write_all(sink: &mut dyn ResidualSink) {
        let mut v = 0.37f64;
        let mut next = || {
            v = (v * 3.7 + 0.11).fract();
            v - 0.5
        };
        for (p, q) in [(0usize, 1usize), (6, 7), (13, 14), (19, 18)] {
            let r = [next(), next(), next()];
            sink.linear(0.7, &[p], &[1.0], r);
            sink.linear(1.3, &[p, q], &[1.0, -1.0], r);
        }
        sink.linear(0.4, &[5, 6, 7], &[1.0, -2.0, 1.0], [next(), next(), next()]);
        let grads = [[next(), next(), next()], [next(), next(), next()]];
        sink.scalar(2.1, [6, 12], grads, next());
        sink.scalar_at_point(
            0.9,
            &[1, 2, 6],
            &[0.2, 0.5, 0.3],
            [next(), 0.4, next()],
            next(),
        );
        let coeffs = [
            [0.1, 0.2, 0.3, 0.4],
            [0.25, 0.25, 0.25, 0.25],
            [0.7, 0.1, 0.1, 0.1],
        ];
        let gs = [
            [next(), next(), next()],
            [next(), next(), next()],
            [0.3, next(), 0.1],
        ];
        sink.scalars_at_points(
            1.7,
            &[6, 7, 11, 12],
            &coeffs,
            &gs,
            &[next(), next(), next()],
        );
    }

    #[test]
    fn gradient_sink_sums_the_normal_sinks_cost_and_gradient_bit_for_bit() {
        let pattern = Pattern::new(4, 5);
        let mut full = NormalEquations::new(&pattern);
        write_all(&mut NormalSink {
            pattern: &pattern,
            normal: &mut full,
        });
        let mut only = NormalEquations::new(&pattern);
        only.h.iter_mut().for_each(|h| *h = 5.0);
        write_all(&mut GradientSink {
            pattern: &pattern,
            normal: &mut only,
        });
        assert_eq!(only.cost.to_bits(), full.cost.to_bits());
        assert!(full.g.iter().any(|&g| g != 0.0));
        for (a, b) in only.g.iter().zip(&full.g) {
            assert_eq!(a.to_bits(), b.to_bits(), "{a} {b}");
        }
        assert!(only.h.iter().all(|&h| h == 5.0), "H is left as it was");
    }
}
