//! Boundary attraction weighted across the edge by the pixel footprint: it replaces the plain
//! boundary attraction (eq. 4, [`super::attraction`]) on frames fitted with the appearance term
//! when [`crate::cost::appearance::AppearanceOptions::footprint_boundary`] is set (the `paper`
//! preset; drape's addition, not in the paper).
//!
//! **Why.** The boundary points of a range image are the last pixels that see the sheet. The
//! true edge lies somewhere in the next pixel's footprint, so the points sit inside the edge by
//! about half a footprint, across the edge. Measured on the surface along the edge's outward
//! direction `o` (in the sheet, perpendicular to the edge), that footprint is `z / (f |o_perp|)`
//! with `o_perp` the part of `o` perpendicular to the viewing ray: one pixel (2 mm at 1 m) where
//! the sheet faces the camera, 6 mm where the edge turns away at 70 degrees (a page curl). The
//! grid's rest lengths absorb the first frame's offset; when an edge later turns away, its
//! boundary points move inwards on the material by the growing half footprint. Without colour
//! the mesh follows them (it slides a little, as a whole). With colour, the appearance term holds
//! each material point where it is seen, so the two terms disagree across that edge: the border
//! is pulled inwards, inextensibility keeps the lengths, and the curled part buckles out of the
//! surface (measured on the page curl: the border 1.7 mm inside its material point, the curled
//! part 1 mm in front of the surface; README, Colour).
//!
//! **What.** For border vertex `m` with closest boundary point `d`, the residual `m - d` is split
//! along an orthonormal basis: the outward direction `o`, the edge's direction (or, at a corner,
//! the other side's outward direction) and their normal. The outward components are weighted
//! by `|o_perp|^2`, the inverse square of the footprint in pixels (1 facing the camera, 0.12 at
//! 70 degrees: the weight of a measurement whose spread grows with the footprint); the others
//! keep the boundary weight, so the border stays on the surface and along its edge. The basis
//! comes from the mesh at the start of the frame's fit and is held fixed while LM runs (as the
//! appearance term's exposure and visibility are); the residuals stay lengths, and each
//! component's Jacobian is its direction. With every factor 1 the term is the plain boundary
//! attraction (tested).

use super::{Correspondences, ResidualSink, Term};
use crate::grid::vec3;

/// The boundary attraction of one frame, with per-vertex directions and weights.
#[derive(Debug, Clone)]
pub struct FootprintBoundary {
    /// The boundary weight `lb` (times the factor common to all its residuals).
    pub weight: f64,
    /// Per-vertex factor on `weight` (each border vertex's share of the border), length R*C.
    pub vertex_weights: Vec<f64>,
    /// Per vertex: an orthonormal basis, each direction with its factor on the weight, length
    /// R*C (only border vertices are read).
    pub axes: Vec<[([f64; 3], f64); 3]>,
}

/// `|o_perp|^2` for the unit direction `o` at point `p` (camera at the origin): 1 when `o` is
/// perpendicular to the ray, 0 along it.
pub(super) fn across_factor(o: [f64; 3], p: [f64; 3]) -> f64 {
    let along = vec3::dot(o, vec3::normalize(p));
    (1.0 - along * along).clamp(0.0, 1.0)
}

/// The identity basis with unit factors (the plain boundary attraction).
const PLAIN: [([f64; 3], f64); 3] = [
    ([1.0, 0.0, 0.0], 1.0),
    ([0.0, 1.0, 0.0], 1.0),
    ([0.0, 0.0, 1.0], 1.0),
];

impl FootprintBoundary {
    /// The term for a `rows x cols` grid (row-major) whose border vertices are at positions `x`
    /// (the frame's starting mesh, camera coordinates); `weight` and `vertex_weights` as for
    /// the plain boundary attraction.
    pub fn new(
        x: &[[f64; 3]],
        rows: usize,
        cols: usize,
        weight: f64,
        vertex_weights: Vec<f64>,
    ) -> FootprintBoundary {
        let mut axes = vec![PLAIN; rows * cols];
        for r in 0..rows {
            for c in 0..cols {
                let (row_side, col_side) = (r == 0 || r + 1 == rows, c == 0 || c + 1 == cols);
                if row_side || col_side {
                    let i = r * cols + c;
                    axes[i] = border_axes(x, rows, cols, r, c, across_factor).unwrap_or(PLAIN);
                }
            }
        }
        FootprintBoundary {
            weight,
            vertex_weights,
            axes,
        }
    }
}

/// Per vertex of the `rows x cols` grid at `x`, the grazing factor of its edge
/// ([`super::grazing::edge_factor`] of its outward directions, the smaller at a corner; 1 for
/// inner vertices and where the mesh is degenerate): what the rigid pre-alignment weights a
/// border match by (`fit::prealign`).
pub fn grazing_factors(x: &[[f64; 3]], rows: usize, cols: usize) -> Vec<f64> {
    (0..rows * cols)
        .map(|i| {
            let (r, c) = (i / cols, i % cols);
            if r == 0 || r + 1 == rows || c == 0 || c + 1 == cols {
                border_axes(x, rows, cols, r, c, super::grazing::edge_factor)
                    .map_or(1.0, |[(_, a), (_, b), _]| a.min(b))
            } else {
                1.0
            }
        })
        .collect()
}

/// The weighted basis of border vertex `(r, c)`, each outward direction `o` weighted by
/// `factor(o, x)`, or `None` where the mesh is degenerate.
pub(super) fn border_axes(
    x: &[[f64; 3]],
    rows: usize,
    cols: usize,
    r: usize,
    c: usize,
    factor: fn([f64; 3], [f64; 3]) -> f64,
) -> Option<[([f64; 3], f64); 3]> {
    let i = r * cols + c;
    let (row_side, col_side) = (r == 0 || r + 1 == rows, c == 0 || c + 1 == cols);
    let unit = |v: [f64; 3]| (vec3::norm(v) > 0.0).then(|| vec3::normalize(v));
    // Outward across a left or right side (along the rows) and across the top or bottom (along
    // the columns), from the inner neighbour.
    let across_cols = col_side.then(|| vec3::sub(x[i], x[if c == 0 { i + 1 } else { i - 1 }]));
    let across_rows =
        row_side.then(|| vec3::sub(x[i], x[if r == 0 { i + cols } else { i - cols }]));
    let (first, corner) = match (across_cols, across_rows) {
        (Some(a), Some(b)) => (a, Some(b)),
        (Some(a), None) | (None, Some(a)) => (a, None),
        (None, None) => return None,
    };
    let o1 = unit(first)?;
    // The second direction: the other side's outward one at a corner, else the edge's own.
    let second = corner.unwrap_or_else(|| {
        if col_side {
            vec3::sub(x[i + cols], x[i - cols])
        } else {
            vec3::sub(x[i + 1], x[i - 1])
        }
    });
    let o2 = unit(vec3::sub(second, vec3::scale(o1, vec3::dot(second, o1))))?;
    let n = vec3::cross(o1, o2);
    let f2 = if corner.is_some() {
        factor(o2, x[i])
    } else {
        1.0
    };
    Some([(o1, factor(o1, x[i])), (o2, f2), (n, 1.0)])
}

impl Term for FootprintBoundary {
    fn name(&self) -> &'static str {
        "boundary"
    }

    fn evaluate(&self, x: &[[f64; 3]], c: &Correspondences, sink: &mut dyn ResidualSink) {
        let m = &c.boundary;
        for k in 0..m.vertices.len() {
            if !m.inlier[k] {
                continue;
            }
            let v = m.vertices[k];
            let r = vec3::sub(x[v], m.target[k]);
            let w = self.weight * self.vertex_weights.get(v).copied().unwrap_or(1.0);
            for &(axis, factor) in &self.axes[v] {
                sink.scalar_at_point(w * factor, &[v], &[1.0], axis, vec3::dot(r, axis));
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::cost::attraction::{Attraction, AttractionTerm};
    use crate::cost::testing::{dense, max_jacobian_error};
    use crate::cost::DataIndex;
    use crate::frame::Frame;
    use crate::grid::Grid;

    /// A 5x6 grid at about 1 m whose last two columns turn away from the camera by
    /// `angle_degrees` (a curl), boundary points a little off its border.
    fn curled(angle_degrees: f64) -> (Grid, DataIndex) {
        let (rows, cols, h) = (5, 6, 0.02);
        let a = angle_degrees.to_radians();
        let mut g = Grid::zeros(rows, cols);
        for r in 0..rows {
            for c in 0..cols {
                let (mut x, mut z) = (c as f64 * h, 1.0);
                if c >= 4 {
                    let k = (c - 3) as f64 * h;
                    (x, z) = (3.0 * h + k * a.cos(), 1.0 + k * a.sin());
                }
                g.positions[r * cols + c] = [x - 0.05, r as f64 * h - 0.04, z];
            }
        }
        let boundary = g
            .border_vertices()
            .iter()
            .map(|&v| {
                let p = g.positions[v];
                [p[0] - 0.002, p[1] + 0.001, p[2] + 0.0015]
            })
            .collect();
        let data = DataIndex::new(&Frame {
            flagged_boundary: false,
            noise: None,
            interior: g.inner_vertices().iter().map(|&v| g.positions[v]).collect(),
            boundary,
            camera: None,
            observed: None,
        });
        (g, data)
    }

    #[test]
    fn jacobian_matches_finite_differences() {
        let (g, data) = curled(60.0);
        let weights: Vec<f64> = (0..g.len()).map(|v| 0.5 + 0.1 * v as f64).collect();
        let term = FootprintBoundary::new(&g.positions, g.rows, g.cols, 1.5, weights);
        // An X84 floor of 1 m: every vertex keeps its match under the perturbations.
        let mut corr = Correspondences::new(g.inner_vertices(), g.border_vertices(), 1.0);
        let mut x = g.positions.clone();
        x.iter_mut().for_each(|p| p[2] += 0.003);
        let err = max_jacobian_error(&term, &x, &mut corr, &data, 1e-6);
        assert!(err < 1e-6, "Jacobian off by {err}");
    }

    #[test]
    fn facing_the_camera_it_is_the_plain_boundary_attraction() {
        // A sheet in the plane z = 1 seen from far away: every outward direction is (nearly)
        // perpendicular to its ray, so the cost is the plain term's.
        let (mut g, _) = curled(0.0);
        g.positions.iter_mut().for_each(|p| p[2] += 99.0);
        let boundary: Vec<[f64; 3]> = g
            .border_vertices()
            .iter()
            .map(|&v| crate::grid::vec3::add(g.positions[v], [0.003, -0.002, 0.001]))
            .collect();
        let data = DataIndex::new(&Frame {
            flagged_boundary: false,
            noise: None,
            interior: vec![[0.0, 0.0, 100.0]],
            boundary,
            camera: None,
            observed: None,
        });
        let weights: Vec<f64> = (0..g.len()).map(|v| 1.0 + 0.1 * v as f64).collect();
        let term = FootprintBoundary::new(&g.positions, g.rows, g.cols, 1.5, weights.clone());
        let plain = AttractionTerm {
            kind: Attraction::Boundary,
            weight: 1.5,
            vertex_weights: weights,
            target_offsets: Vec::new(),
        };
        let mut corr = Correspondences::new(g.inner_vertices(), g.border_vertices(), 0.0);
        let cost = |t: &dyn Term, corr: &mut Correspondences| {
            let r = dense(t, &g.positions, corr, &data).residuals;
            r.iter().map(|v| v * v).sum::<f64>()
        };
        let (a, b) = (cost(&term, &mut corr), cost(&plain, &mut corr));
        assert!(b > 0.0 && (a - b).abs() < 1e-6 * b, "{a} against {b}");
    }

    #[test]
    fn an_edge_turned_away_pulls_less_across_itself_only() {
        let (g, _) = curled(70.0);
        let term = FootprintBoundary::new(&g.positions, g.rows, g.cols, 1.0, Vec::new());
        // The curled side's middle vertex: outward along the curl, factor about cos^2(70 deg)
        // (the ray is near the optical axis); the edge's own direction and the normal keep 1.
        let v = g.index(2, g.cols - 1);
        let [(o, f), (_, f_edge), (_, f_normal)] = term.axes[v];
        assert!(o[0] > 0.3 && o[2] > 0.9, "{o:?}");
        assert!((0.08..0.2).contains(&f), "{f}");
        assert_eq!((f_edge, f_normal), (1.0, 1.0));
        // The flat side facing the camera keeps nearly the full weight; inner vertices are
        // untouched.
        let [(_, f_flat), ..] = term.axes[g.index(2, 0)];
        assert!(f_flat > 0.99, "{f_flat}");
        assert_eq!(term.axes[g.index(2, 2)], PLAIN);
        // A corner of the curled side is weighted along both of its outward directions.
        let [(_, a), (_, b), (_, n)] = term.axes[g.index(0, g.cols - 1)];
        assert!(a < 0.2 && b > 0.95 && n == 1.0, "{a} {b} {n}");
    }

    #[test]
    fn grazing_factors_free_only_an_edge_seen_edge_on() {
        // Curled by 55 degrees every factor is 1 (the pre-alignment is the plain one there); by
        // 85 degrees the curled side's are 0, the flat side's and the inner vertices' 1.
        let (g, _) = curled(55.0);
        assert!(grazing_factors(&g.positions, g.rows, g.cols)
            .iter()
            .all(|&f| f == 1.0));
        let (g, _) = curled(85.0);
        let f = grazing_factors(&g.positions, g.rows, g.cols);
        assert_eq!(f[g.index(2, g.cols - 1)], 0.0);
        assert_eq!(f[g.index(0, g.cols - 1)], 0.0);
        assert_eq!(f[g.index(2, 0)], 1.0);
        assert_eq!(f[g.index(2, 2)], 1.0);
    }
}
