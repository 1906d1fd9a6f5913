//! Rigid pre-alignment: before the non-rigid fit of a frame, the previous frame's mesh is moved
//! rigidly onto the new data by a few iterations ([`PREALIGN_ITERATIONS`]) of robust point-to-point ICP (closest points of
//! both data terms, X84 outliers left out, border vertices weighted by lambda_b, and on range
//! images by the grazing factor of `cost::grazing`, so that a roll's limb does not turn the roll
//! about its axis). Fast motion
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
    border_factors: Option<&[f64]>,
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
        for (m, weight, factors) in [
            (&corr.global, 1.0, None),
            (&corr.boundary, boundary_weight, border_factors),
        ] {
            for k in 0..m.vertices.len() {
                if m.inlier[k] {
                    let v = m.vertices[k];
                    src.push(x[v]);
                    dst.push(m.target[k]);
                    w.push(weight * factors.and_then(|f| f.get(v)).copied().unwrap_or(1.0));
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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::frame::Frame;
    use crate::grid::Grid;

    /// A flat 6x6 grid at 1 m on its interior data, whose boundary points lie 6 mm to the side
    /// of the border: only the border's matches move it.
    fn moved_with(factors: Option<&[f64]>) -> f64 {
        let mut g = Grid::zeros(6, 6);
        for (i, p) in g.positions.iter_mut().enumerate() {
            *p = [(i % 6) as f64 * 0.02, (i / 6) as f64 * 0.02, 1.0];
        }
        let inner = g.inner_vertices();
        let border = g.border_vertices();
        let data = DataIndex::new(&Frame {
            flagged_boundary: false,
            interior: inner.iter().map(|&v| g.positions[v]).collect(),
            boundary: border
                .iter()
                .map(|&v| vec3::add(g.positions[v], [0.006, 0.0, 0.0]))
                .collect(),
            camera: None,
            observed: None,
        });
        let mut corr = Correspondences::new(inner, border, 0.05);
        let mut x = g.positions.clone();
        prealign(&mut x, &data, &mut corr, 1.5, factors, 0.02)
    }

    #[test]
    fn border_matches_weigh_by_their_factors() {
        let plain = moved_with(None);
        assert!(plain > 0.002, "{plain}");
        assert_eq!(moved_with(Some(&[1.0; 36])), plain);
        // With every border match at 0 the interior's exact matches keep the mesh in place.
        assert!(moved_with(Some(&[0.0; 36])) < 1e-9);
    }
}
