//! Classes of the points on the outer contour of the sheet in a range image.
//!
//! Only the sheet's **physical edge** attracts the grid's border (the boundary term e_b). A
//! contour pixel is classified, in this order:
//!
//! 1. **Occlusion**: something nearer hides the sheet. Walking outwards from the pixel, in each
//!    of the four directions whose first neighbour is not sheet, over up to
//!    [`OCCLUSION_REACH`] pixels, some valid pixel (the mask is not consulted: a hand the mask
//!    leaves out still counts) is nearer than the sheet's depth extrapolated linearly from the
//!    contour pixel and the sheet pixel two steps inwards, by more than [`OCCLUSION_RATIO`] of
//!    its depth. A finger lying on the sheet is not a depth jump of the components' rule, but
//!    it is nearer than that.
//! 2. **Grazing** (a roll or fold seen edge-on, self-occlusion): the sheet's normal, fitted to
//!    the sheet pixels in the (2 [`NORMAL_RADIUS`] + 1)^2 window around the pixel, makes more
//!    than [`GRAZING_DEGREES`] with the pixel's ray, and the pixel is farther than the window's
//!    centroid (the surface recedes towards the contour). There the surface turns away from the
//!    sensor and continues behind what is seen.
//! 3. **Edge** otherwise: beyond it is background (farther, or no measurement) and the surface
//!    faces the sensor.
//!
//! Occlusion and grazing contour points remain data points of the surface (e_g).

use crate::geometry::plane::symmetric_eigen3;
use crate::grid::vec3;
use crate::io::intrinsics::Intrinsics;

/// Pixels walked outwards from a contour pixel to look for a nearer occluder.
pub const OCCLUSION_REACH: usize = 4;
/// An occluder is nearer than the sheet's extrapolated depth by more than this share of its
/// depth (8 mm at 1 m: fingers lying on a sheet are nearer by more, sensor noise is less).
pub const OCCLUSION_RATIO: f64 = 0.008;
/// Half size of the window in which a contour pixel's normal is fitted, pixels.
pub const NORMAL_RADIUS: usize = 2;
/// A contour pixel whose normal makes more than this angle with its ray is grazing, degrees.
pub const GRAZING_DEGREES: f64 = 78.0;

/// The class of a contour point.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ContourClass {
    /// The sheet's physical edge: a boundary point E_D.
    Edge = 0,
    /// Something nearer hides the sheet beyond this point.
    Occlusion = 1,
    /// The sheet turns away from the sensor here (roll or fold seen edge-on).
    Grazing = 2,
}

/// What the classification looks at. Images are row-major `h` rows of `w` pixels, raw depths.
pub struct ContourContext<'a> {
    /// Valid raw depths (0 = none), mask not applied.
    pub valid: &'a [u16],
    /// The sheet, padded by one pixel: `(h + 2) * (w + 2)`, 1 = sheet pixel.
    pub surface: &'a [u8],
    /// Raw depths of the candidates (what the sheet pixels' depths are read from).
    pub z: &'a [u16],
    /// Image width.
    pub w: usize,
    /// Image height.
    pub h: usize,
    /// The camera.
    pub k: &'a Intrinsics,
    /// Raw depth units per metre.
    pub scale: f64,
    /// The depth-jump ratio.
    pub jump: f64,
}

impl ContourContext<'_> {
    fn is_surface(&self, u: usize, v: usize) -> bool {
        self.surface[(v + 1) * (self.w + 2) + u + 1] != 0
    }

    /// The class of contour pixel `(u, v)` (module docs).
    pub fn classify(&self, u: usize, v: usize) -> ContourClass {
        let zb = self.z[v * self.w + u] as f64;
        for (du, dv) in [(1isize, 0isize), (-1, 0), (0, 1), (0, -1)] {
            let step = |s: usize| {
                let (x, y) = (u as isize + du * s as isize, v as isize + dv * s as isize);
                (x >= 0 && y >= 0 && (x as usize) < self.w && (y as usize) < self.h)
                    .then_some((x as usize, y as usize))
            };
            match step(1) {
                Some((x, y)) if !self.is_surface(x, y) => {}
                _ => continue,
            }
            let (bx, by) = (u as isize - 2 * du, v as isize - 2 * dv);
            let slope = if bx >= 0 && by >= 0 && (bx as usize) < self.w && (by as usize) < self.h {
                let zi = self.z[by as usize * self.w + bx as usize] as f64;
                if zi > 0.0 && self.is_surface(bx as usize, by as usize) {
                    0.5 * (zb - zi)
                } else {
                    0.0
                }
            } else {
                0.0
            };
            for s in 1..=OCCLUSION_REACH {
                let Some((x, y)) = step(s) else { break };
                if self.is_surface(x, y) {
                    break;
                }
                let d = self.valid[y * self.w + x] as f64;
                let expected = zb + s as f64 * slope;
                if d > 0.0 && expected - d > OCCLUSION_RATIO * d {
                    return ContourClass::Occlusion;
                }
            }
        }
        if self.grazing(u, v) {
            return ContourClass::Grazing;
        }
        ContourClass::Edge
    }

    fn grazing(&self, u: usize, v: usize) -> bool {
        let r = NORMAL_RADIUS;
        let (mut n, mut sum) = (0usize, [0.0; 3]);
        let mut pts = [[0.0; 3]; (2 * NORMAL_RADIUS + 1) * (2 * NORMAL_RADIUS + 1)];
        for y in v.saturating_sub(r)..(v + r + 1).min(self.h) {
            for x in u.saturating_sub(r)..(u + r + 1).min(self.w) {
                let d = self.z[y * self.w + x];
                if d == 0 || !self.is_surface(x, y) {
                    continue;
                }
                let p = self
                    .k
                    .back_project(x as f64, y as f64, d as f64 / self.scale);
                pts[n] = p;
                sum = vec3::add(sum, p);
                n += 1;
            }
        }
        if n < 8 {
            return false;
        }
        let c = vec3::scale(sum, 1.0 / n as f64);
        let mut m = [[0.0; 3]; 3];
        for p in &pts[..n] {
            let d = vec3::sub(*p, c);
            for i in 0..3 {
                for j in 0..3 {
                    m[i][j] += d[i] * d[j];
                }
            }
        }
        if (self.z[v * self.w + u] as f64 / self.scale) <= c[2] {
            return false;
        }
        let (_, vecs) = symmetric_eigen3(m);
        let ray = vec3::normalize(self.k.back_project(u as f64, v as f64, 1.0));
        vec3::dot(vecs[0], ray).abs() < GRAZING_DEGREES.to_radians().cos()
    }
}
