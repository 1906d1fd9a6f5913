//! Inextensibility (eq. 7): `sum_m sum_{k in N(m)} (|m - k|^2 - L_mk^2)^2` over the
//! 8-neighbourhood, with rest lengths L fixed after the first frame.
//!
//! drape divides each residual by `2 L_mk`, so it is a length (to first order the edge's change
//! of length `|m - k| - L`) and the weight does not depend on the data's units. The paper's double
//! sum visits each undirected edge twice; drape stores each edge once with weight `2 lambda_x`,
//! which is the same cost. Each edge's weight is further multiplied by its entry of
//! `edge_weights` (`w/L^2`, see [`super::scale`]): the sum is then the area integral of the
//! squared edge strains, the same at any grid size.

use super::{Correspondences, ResidualSink, Term};

/// e_x over undirected edges `(a, b)` with rest lengths (data units) and weight lambda_x.
#[derive(Debug, Clone)]
pub struct Inextensibility {
    /// Undirected 8-neighbour edges, as from [`crate::grid::Grid::edges`].
    pub edges: Vec<(usize, usize)>,
    /// Rest length per edge, > 0.
    pub rest: Vec<f64>,
    /// lambda_x.
    pub weight: f64,
    /// Per-edge factor on the weight, from
    /// [`super::scale::Discretisation::edge_weights`]; empty means 1 for every edge.
    pub edge_weights: Vec<f64>,
}

impl Term for Inextensibility {
    fn name(&self) -> &'static str {
        "inextensibility"
    }

    fn evaluate(&self, x: &[[f64; 3]], _: &Correspondences, sink: &mut dyn ResidualSink) {
        for (e, (&(a, b), &l)) in self.edges.iter().zip(&self.rest).enumerate() {
            let w = self.edge_weights.get(e).copied().unwrap_or(1.0);
            let d = [x[a][0] - x[b][0], x[a][1] - x[b][1], x[a][2] - x[b][2]];
            let len2 = d[0] * d[0] + d[1] * d[1] + d[2] * d[2];
            let r = (len2 - l * l) / (2.0 * l);
            let g = [d[0] / l, d[1] / l, d[2] / l];
            sink.scalar(2.0 * self.weight * w, [a, b], [g, [-g[0], -g[1], -g[2]]], r);
        }
    }
}
