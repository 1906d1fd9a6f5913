//! Rigid pre-alignment: before the non-rigid fit of a frame, the previous frame's mesh is moved
//! rigidly onto the new data by a few iterations ([`PREALIGN_ITERATIONS`]) of robust point-to-point ICP (closest points of
//! both data terms, X84 outliers left out, border vertices weighted by lambda_b). Fast motion
//! (centimetres and degrees between frames) is then taken out before Levenberg-Marquardt starts,
//! so the mesh neither lags behind the data nor slides along it.

use crate::cost::{Correspondences, DataIndex};
use crate::geometry::rigid::align;
use crate::grid::vec3;

/// The most ICP iterations of one pre-alignment: the fast motion between two frames is taken out
/// in a few; the non-rigid fit does the rest.
pub const PREALIGN_ITERATIONS: usize = 20;

/// The pre-alignment stops when an iteration moves no vertex farther than this share of the
/// reference spacing: the rigid motion has converged.
pub const PREALIGN_STOP_STEP: f64 = 1e-3;

/// Moves `x` (shape (R*C, 3)) rigidly onto the data; returns the largest distance a vertex
/// moved, in data units.
pub fn prealign(
    x: &mut [[f64; 3]],
    data: &DataIndex,
    corr: &mut Correspondences,
    boundary_weight: f64,
    spacing: f64,
) -> f64 {
    let start = x.to_vec();
    let moved_most = |x: &[[f64; 3]]| {
        x.iter()
            .zip(&start)
            .map(|(p, q)| vec3::dist(*p, *q))
            .fold(0.0, f64::max)
    };
    let mut src = Vec::with_capacity(x.len());
    let mut dst = Vec::with_capacity(x.len());
    let mut w = Vec::with_capacity(x.len());
    for _ in 0..PREALIGN_ITERATIONS {
        corr.refresh(x, data);
        src.clear();
        dst.clear();
        w.clear();
        for (m, weight) in [(&corr.global, 1.0), (&corr.boundary, boundary_weight)] {
            for k in 0..m.vertices.len() {
                if m.inlier[k] {
                    src.push(x[m.vertices[k]]);
                    dst.push(m.target[k]);
                    w.push(weight);
                }
            }
        }
        if src.len() < 3 {
            break;
        }
        let Some(motion) = align(&src, &dst, &w) else {
            break;
        };
        let mut moved = 0.0f64;
        for p in x.iter_mut() {
            let q = motion.apply(*p);
            moved = moved.max(vec3::dist(q, *p));
            *p = q;
        }
        if moved < PREALIGN_STOP_STEP * spacing {
            break;
        }
    }
    moved_most(x)
}
