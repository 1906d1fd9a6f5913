//! Data terms: global attraction of the inner vertices to D \ E_D (eq. 3) and boundary
//! attraction of the border vertices to E_D (eq. 4).
//!
//! The residual of vertex m is `m - d*` with `d*` its closest data point, so its squared norm is
//! `min_d |d - m|^2`. Away from the (measure-zero) places where the closest point switches, the
//! Jacobian of `m - d*(m)` is exactly the identity. X84 outliers contribute nothing.

use super::{Correspondences, ResidualSink, Term};
use crate::cost::correspondences::Matches;

/// Which data term.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Attraction {
    /// e_g: inner vertices to non-boundary data points.
    Global,
    /// e_b: border vertices to boundary data points.
    Boundary,
}

/// A data term with its weights.
#[derive(Debug, Clone)]
pub struct AttractionTerm {
    /// Which of the two data terms.
    pub kind: Attraction,
    /// Its weight (1 for the global term, lambda_b for the boundary term), times any factor
    /// common to all its residuals (see [`super::scale`]).
    pub weight: f64,
    /// Per-vertex factor on `weight`, length R*C (each border vertex's share of the border's
    /// length, see [`super::scale`]); empty means 1 for every vertex.
    pub vertex_weights: Vec<f64>,
    /// Per-vertex offset added to the closest data point, length R*C (the boundary targets of
    /// an edge turned away from the sensor, [`super::turned_edge`]); empty means none.
    pub target_offsets: Vec<[f64; 3]>,
}

impl AttractionTerm {
    fn matches<'a>(&self, c: &'a Correspondences) -> &'a Matches {
        match self.kind {
            Attraction::Global => &c.global,
            Attraction::Boundary => &c.boundary,
        }
    }
}

impl Term for AttractionTerm {
    fn name(&self) -> &'static str {
        match self.kind {
            Attraction::Global => "global",
            Attraction::Boundary => "boundary",
        }
    }

    fn evaluate(&self, x: &[[f64; 3]], c: &Correspondences, sink: &mut dyn ResidualSink) {
        let m = self.matches(c);
        for k in 0..m.vertices.len() {
            if !m.inlier[k] {
                continue;
            }
            let v = m.vertices[k];
            let (p, mut d) = (x[v], m.target[k]);
            if let Some(o) = self.target_offsets.get(v) {
                d = [d[0] + o[0], d[1] + o[1], d[2] + o[2]];
            }
            let w = self.vertex_weights.get(v).copied().unwrap_or(1.0);
            sink.linear(
                self.weight * w,
                &[v],
                &[1.0],
                [p[0] - d[0], p[1] - d[1], p[2] - d[2]],
            );
        }
    }
}
