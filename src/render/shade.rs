//! Surface normals of a grid and the simple Lambert-plus-ambient shading that makes its shape read.
//!
//! Both sides of the sheet are lit the same way (`|n . l|`, so a sheet seen from behind is not
//! black); the side facing away from the normals' orientation is dimmed by
//! [`Lighting::back_factor`] so the two sides can be told apart.

use crate::grid::{vec3, Grid};

/// A directional light fixed to the camera, and the mix of ambient and diffuse light.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Lighting {
    /// Unit direction from the surface towards the light, camera frame (x right, y down,
    /// z forward). Default: from above-left of the camera.
    pub direction: [f64; 3],
    /// Share of light reaching every point, in [0, 1] (default 0.3).
    pub ambient: f64,
    /// Weight of the Lambert term `|n . l|` (default 0.7).
    pub diffuse: f64,
    /// Factor on the side of the sheet facing away from its normals, in [0, 1] (default 0.75).
    pub back_factor: f64,
}

impl Default for Lighting {
    fn default() -> Self {
        Lighting {
            direction: vec3::normalize([-0.35, -0.5, -1.0]),
            ambient: 0.3,
            diffuse: 0.7,
            back_factor: 0.75,
        }
    }
}

impl Lighting {
    /// Brightness factor, in [0, 1], of a point with unit normal `normal` seen along the
    /// direction `to_eye` (from the point towards the camera, any length), both in the camera
    /// frame.
    #[inline]
    pub fn intensity(&self, normal: [f64; 3], to_eye: [f64; 3]) -> f64 {
        let lambert = vec3::dot(normal, self.direction).abs();
        let side = if vec3::dot(normal, to_eye) >= 0.0 {
            1.0
        } else {
            self.back_factor
        };
        ((self.ambient + self.diffuse * lambert) * side).clamp(0.0, 1.0)
    }
}

/// Unit vertex normals of a grid, shape (R*C, 3): the area-weighted sum of the normals of the
/// triangles around each vertex, oriented as the faces of [`Grid::faces`] (the normal of the
/// flat grid `(c, r, 0)` is +z). A vertex whose triangles are all degenerate gets `[0, 0, 0]`.
pub fn vertex_normals(grid: &Grid) -> Vec<[f64; 3]> {
    let mut normals = vec![[0.0; 3]; grid.len()];
    for f in grid.faces() {
        let [a, b, c] = f.map(|i| grid.positions[i]);
        let n = vec3::cross(vec3::sub(b, a), vec3::sub(c, a));
        for i in f {
            normals[i] = vec3::add(normals[i], n);
        }
    }
    normals.into_iter().map(vec3::normalize).collect()
}

/// True when the normals of [`vertex_normals`] face `point` on the whole (the sum over vertices
/// of `n . (point - p)` is positive): with `point` the sensor's centre (the origin), whether
/// the sensor sees the side the normals point to.
pub fn normals_face(grid: &Grid, point: [f64; 3]) -> bool {
    let normals = vertex_normals(grid);
    let s: f64 = grid
        .positions
        .iter()
        .zip(&normals)
        .map(|(&p, &n)| vec3::dot(n, vec3::normalize(vec3::sub(point, p))))
        .sum();
    s > 0.0
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn flat_grid_normals_and_both_sides_lit() {
        let mut g = Grid::zeros(3, 4);
        for r in 0..3 {
            for c in 0..4 {
                let i = g.index(r, c);
                g.positions[i] = [c as f64, r as f64, 0.0];
            }
        }
        for n in vertex_normals(&g) {
            assert!((n[2] - 1.0).abs() < 1e-12, "{n:?}");
        }
        assert!(normals_face(&g, [1.0, 1.0, 5.0]));
        assert!(!normals_face(&g, [1.0, 1.0, -5.0]));
        let l = Lighting::default();
        let toward = l.intensity([0.0, 0.0, -1.0], [0.0, 0.0, -1.0]);
        let away = l.intensity([0.0, 0.0, 1.0], [0.0, 0.0, -1.0]);
        assert!(toward > 0.8 && toward <= 1.0);
        assert!((away - toward * l.back_factor).abs() < 1e-12);
        let grazing = l.intensity(vec3::normalize([1.0, -0.7, 0.0]), [0.0, 0.0, -1.0]);
        assert!(grazing < toward);
    }
}
