//! Temporal smoothness (eq. 6): `|M - M_prev|^2`, each vertex against its position in the
//! previous frame's result. Not used on the first frame. Each vertex stands for one cell's area:
//! the weight is lambda_t times [`super::scale::Discretisation::area_weight`].

use super::{Correspondences, ResidualSink, Term};

/// e_t with the previous frame's vertex positions (shape (R*C, 3)) and its weight lambda_t.
#[derive(Debug, Clone)]
pub struct Temporal {
    /// The previous frame's fitted positions.
    pub previous: Vec<[f64; 3]>,
    /// lambda_t, times the area factor of [`super::scale`].
    pub weight: f64,
}

impl Term for Temporal {
    fn name(&self) -> &'static str {
        "temporal"
    }

    fn evaluate(&self, x: &[[f64; 3]], _: &Correspondences, sink: &mut dyn ResidualSink) {
        for (v, (p, q)) in x.iter().zip(&self.previous).enumerate() {
            sink.linear(
                self.weight,
                &[v],
                &[1.0],
                [p[0] - q[0], p[1] - q[1], p[2] - q[2]],
            );
        }
    }
}
