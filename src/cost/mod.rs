//! The cost of eq. (1), `e = e_g + lb*e_b + ls*e_s + lt*e_t + lx*e_x`: one type per term behind
//! the `Term` trait.
//!
//! A term writes its weighted residual blocks with their Jacobians to a `ResidualSink`: the
//! solver's sink accumulates the normal equations in place, a cost sink only sums, and the
//! tests' dense sink builds J for finite-difference checks. Closest points and the X84 outcome
//! live in `Correspondences`, refreshed once per evaluation point before the terms run.
//!
//! Units: every residual is a length, so the cost is in (data units)^2 and the weights are pure
//! numbers: the same sequence in metres and in millimetres gives the same mesh up to the scale.
//! Each term is the quadrature of one continuous energy over the sheet (`scale`), so the same
//! weights give the same surface at any grid size.

pub mod appearance;
#[cfg(test)]
mod appearance_tests;
pub(crate) mod attraction;
pub(crate) mod bending;
pub(crate) mod correspondences;
pub(crate) mod footprint;
pub(crate) mod free_space;
pub(crate) mod grazing;
pub(crate) mod inextensibility;
pub(crate) mod scale;
pub mod smooth_image;
pub(crate) mod temporal;
pub(crate) mod turned_edge;
pub(crate) mod visibility;
/// The X84 rule lives in [`crate::stats`], below both the cost and the geometry.
pub(crate) use crate::stats as x84;

pub(crate) use correspondences::{Correspondences, DataIndex};

/// Receives residual blocks and their Jacobians.
pub(crate) trait ResidualSink {
    /// A 3-vector residual `r = sum_k coeffs[k] * x[vertices[k]] + const`, whose Jacobian with
    /// respect to vertex `vertices[k]` is `coeffs[k] * I3`; contributes `weight * |r|^2`.
    fn linear(&mut self, weight: f64, vertices: &[usize], coeffs: &[f64], r: [f64; 3]);
    /// A scalar residual `r` of two vertices with gradients `grads[0]`, `grads[1]` (each a
    /// 3-vector); contributes `weight * r^2`.
    fn scalar(&mut self, weight: f64, vertices: [usize; 2], grads: [[f64; 3]; 2], r: f64);
    /// A scalar residual `r` of a point `sum_k coeffs[k] * x[vertices[k]]` with gradient `grad`
    /// (a 3-vector) with respect to that point, so that its Jacobian with respect to vertex
    /// `vertices[k]` is `coeffs[k] * grad`; contributes `weight * r^2`. `vertices` are distinct.
    fn scalar_at_point(
        &mut self,
        weight: f64,
        vertices: &[usize],
        coeffs: &[f64],
        grad: [f64; 3],
        r: f64,
    );
    /// Several residuals of [`ResidualSink::scalar_at_point`] at points inside one cell of four
    /// `vertices`: residual `i` has coefficients `coeffs[i]`, gradient `grads[i]` and value
    /// `r[i]`. The normal equations' sink sums their blocks before writing them (ten block
    /// writes per call instead of ten per residual); the default passes them on one by one.
    fn scalars_at_points(
        &mut self,
        weight: f64,
        vertices: &[usize; 4],
        coeffs: &[[f64; 4]],
        grads: &[[f64; 3]],
        r: &[f64],
    ) {
        for ((c, &g), &ri) in coeffs.iter().zip(grads).zip(r) {
            self.scalar_at_point(weight, vertices, c, g, ri);
        }
    }
}

/// One energy term of the cost.
pub(crate) trait Term: Send + Sync {
    /// The term's name as used in reports (`"global"`, `"boundary"`, `"bending"`, ...).
    fn name(&self) -> &'static str;
    /// Writes the term's weighted residuals at positions `x` (shape (R*C, 3)) to `sink`.
    fn evaluate(
        &self,
        x: &[[f64; 3]],
        correspondences: &Correspondences,
        sink: &mut dyn ResidualSink,
    );
    /// Whether the term's part of `H = J^T W J` is the same at every `x` and for every set of
    /// correspondences (a fixed quadratic, as bending is): the parallel assembly of dense grids
    /// (`crate::fit::problem`) then writes it once per problem and, at later evaluations, sums
    /// only the term's cost and gradient.
    fn constant_hessian(&self) -> bool {
        false
    }
}

/// A sink that only sums the cost.
#[derive(Debug, Default, Clone, Copy)]
pub(crate) struct CostSink {
    /// Sum of `weight * r^2` so far.
    pub cost: f64,
}

impl ResidualSink for CostSink {
    fn linear(&mut self, weight: f64, _: &[usize], _: &[f64], r: [f64; 3]) {
        self.cost += weight * (r[0] * r[0] + r[1] * r[1] + r[2] * r[2]);
    }
    fn scalar(&mut self, weight: f64, _: [usize; 2], _: [[f64; 3]; 2], r: f64) {
        self.cost += weight * r * r;
    }
    fn scalar_at_point(&mut self, weight: f64, _: &[usize], _: &[f64], _: [f64; 3], r: f64) {
        self.cost += weight * r * r;
    }
}

/// Weights of eq. (1), pure numbers. The global attraction term has weight 1 by definition. Each
/// multiplies a continuous energy written with the reference spacing `h0` of `scale` (a length
/// of the sheet), so a weight means the same at every grid size and in every unit of length.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Weights {
    /// lambda_b, boundary attraction: `(lb/h0) * integral of dist^2 along the border`.
    pub boundary: f64,
    /// lambda_s, bending (spatial smoothness): `ls * h0^2 * integral of the squared second
    /// derivatives dA`.
    pub bending: f64,
    /// lambda_t, temporal smoothness (not used on the first frame): `(lt/h0^2) * integral of
    /// abs(M - M_pred)^2 dA`.
    pub temporal: f64,
    /// lambda_x, inextensibility: `lx * integral of the squared edge strains dA`.
    pub inextensibility: f64,
}

impl Default for Weights {
    fn default() -> Self {
        Weights {
            boundary: 1.5,
            bending: 1.0,
            temporal: 0.01,
            inextensibility: 10.0,
        }
    }
}

impl Weights {
    /// Checks every weight is finite and non-negative.
    pub fn validate(&self) -> crate::Result<()> {
        for (field, w) in [
            ("boundary-weight", self.boundary),
            ("bending-weight", self.bending),
            ("temporal-weight", self.temporal),
            ("inextensibility-weight", self.inextensibility),
        ] {
            if !(w.is_finite() && w >= 0.0) {
                return Err(crate::DrapeError::InvalidOption {
                    field,
                    message: format!("must be a finite number >= 0, got {w}"),
                });
            }
        }
        Ok(())
    }
}

/// The cost function: a list of terms, each already weighted.
pub(crate) struct Cost {
    /// The terms, evaluated in order.
    pub terms: Vec<Box<dyn Term>>,
}

impl Cost {
    /// Evaluates every term into `sink`; returns each term's weighted cost, in term order.
    pub fn evaluate_into(
        &self,
        x: &[[f64; 3]],
        correspondences: &Correspondences,
        sink: &mut dyn ResidualSink,
        per_term: &mut Vec<f64>,
    ) {
        per_term.clear();
        for term in &self.terms {
            let mut tee = TeeSink {
                inner: &mut *sink,
                cost: 0.0,
            };
            term.evaluate(x, correspondences, &mut tee);
            per_term.push(tee.cost);
        }
    }

    /// Names of the terms, in order.
    pub fn names(&self) -> Vec<&'static str> {
        self.terms.iter().map(|t| t.name()).collect()
    }
}

/// Forwards to an inner sink while summing the cost of what passes through.
struct TeeSink<'a> {
    inner: &'a mut dyn ResidualSink,
    cost: f64,
}

impl ResidualSink for TeeSink<'_> {
    fn linear(&mut self, weight: f64, vertices: &[usize], coeffs: &[f64], r: [f64; 3]) {
        self.cost += weight * (r[0] * r[0] + r[1] * r[1] + r[2] * r[2]);
        self.inner.linear(weight, vertices, coeffs, r);
    }
    fn scalar(&mut self, weight: f64, vertices: [usize; 2], grads: [[f64; 3]; 2], r: f64) {
        self.cost += weight * r * r;
        self.inner.scalar(weight, vertices, grads, r);
    }
    fn scalar_at_point(
        &mut self,
        weight: f64,
        vertices: &[usize],
        coeffs: &[f64],
        grad: [f64; 3],
        r: f64,
    ) {
        self.cost += weight * r * r;
        self.inner
            .scalar_at_point(weight, vertices, coeffs, grad, r);
    }
    fn scalars_at_points(
        &mut self,
        weight: f64,
        vertices: &[usize; 4],
        coeffs: &[[f64; 4]],
        grads: &[[f64; 3]],
        r: &[f64],
    ) {
        self.cost += weight * r.iter().map(|v| v * v).sum::<f64>();
        self.inner
            .scalars_at_points(weight, vertices, coeffs, grads, r);
    }
}

#[cfg(test)]
pub(crate) mod testing;

#[cfg(test)]
mod tests;
