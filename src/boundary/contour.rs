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
//! 3. **Mixed** (a flying pixel): the pixel lies behind the plane fitted to the other sheet
//!    pixels of that window, along its ray, and behind the depth extrapolated linearly from the
//!    two sheet pixels inwards (in a direction whose first neighbour is not sheet), each by
//!    more than [`OCCLUSION_RATIO`] of its depth and more than [`MIXED_NOISE`] times the
//!    window's robust spread about the plane (a surface curving away, as a roll's end, is not behind its extrapolation). Range sensors return, at a depth
//!    edge, pixels whose depth mixes the sheet's and the background's; those within the
//!    depth-jump ratio join the sheet's component and would pull the grid's border backwards
//!    (measured: a corner 11 mm behind the sheet on a first frame). Isolated mixed pixels are
//!    found; a run of them along the edge longer than the window can tilt the window's plane
//!    towards itself and is then kept as edge.
//! 4. **Edge** otherwise: beyond it is background (farther, or no measurement) and the surface
//!    faces the sensor.
//!
//! Occlusion and grazing contour points remain data points of the surface (e_g); mixed pixels
//! are neither boundary nor data points.

use crate::geometry::plane::principal_axes;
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
/// A mixed pixel lies behind its window's plane by more than this many times the robust spread
/// of the window's pixels about the plane (so that noisier sensors are not read as mixed), and
/// by more than [`OCCLUSION_RATIO`].
pub const MIXED_NOISE: f64 = 4.0;
/// The mixed-pixel test compares depths along the ray only with a plane whose normal is within
/// this angle of the ray, degrees (beyond it the plane nearly contains the ray).
pub const RAY_PLANE_DEGREES: f64 = 85.0;
/// Fewest other sheet pixels in the window for the mixed-pixel test (a sheet's corner leaves
/// about a quarter of the window).
pub const MIXED_MIN_PIXELS: usize = 6;

/// The class of a contour point.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ContourClass {
    /// The sheet's physical edge: a boundary point E_D.
    Edge = 0,
    /// Something nearer hides the sheet beyond this point.
    Occlusion = 1,
    /// The sheet turns away from the sensor here (roll or fold seen edge-on).
    Grazing = 2,
    /// A flying pixel between the sheet and what is behind it.
    Mixed = 3,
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
    /// Whether pixel `(u, v)` is a sheet pixel.
    pub(crate) fn is_surface(&self, u: usize, v: usize) -> bool {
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
        if self.mixed(u, v) {
            return ContourClass::Mixed;
        }
        ContourClass::Edge
    }

    /// The sheet pixels of the window around `(u, v)` (module docs), in metres, without the
    /// centre when `centre` is false, into `pts`; returns how many.
    fn window(&self, u: usize, v: usize, centre: bool, pts: &mut Window) -> usize {
        let r = NORMAL_RADIUS;
        let mut n = 0;
        for y in v.saturating_sub(r)..(v + r + 1).min(self.h) {
            for x in u.saturating_sub(r)..(u + r + 1).min(self.w) {
                let d = self.z[y * self.w + x];
                if d == 0 || !self.is_surface(x, y) || (!centre && (x, y) == (u, v)) {
                    continue;
                }
                pts[n] = self
                    .k
                    .back_project(x as f64, y as f64, d as f64 / self.scale);
                n += 1;
            }
        }
        n
    }

    fn grazing(&self, u: usize, v: usize) -> bool {
        let mut pts = [[0.0; 3]; WINDOW];
        let n = self.window(u, v, true, &mut pts);
        let Some((c, normal)) = least_squares_plane(&pts[..n], 8) else {
            return false;
        };
        if (self.z[v * self.w + u] as f64 / self.scale) <= c[2] {
            return false;
        }
        let ray = vec3::normalize(self.k.back_project(u as f64, v as f64, 1.0));
        vec3::dot(normal, ray).abs() < GRAZING_DEGREES.to_radians().cos()
    }

    fn mixed(&self, u: usize, v: usize) -> bool {
        let z = self.z[v * self.w + u] as f64 / self.scale;
        // Behind the depth extrapolated from the two sheet pixels inwards, in a direction where
        // the contour faces out (a surface curving away, a roll's end, is not): the largest
        // excess, tested first as it is cheap; the limit is at least OCCLUSION_RATIO * z.
        let Some(excess) = self.excess_over_inward_extrapolation(u, v, z) else {
            return false;
        };
        if excess <= OCCLUSION_RATIO * z {
            return false;
        }
        // ... and behind the window's robust plane, where the pixel's ray (z = 1 at unit depth)
        // meets it, each by more than the limit.
        let mut pts = [[0.0; 3]; WINDOW];
        let n = self.window(u, v, false, &mut pts);
        let Some((c, normal, spread)) = fit_plane(&pts[..n], MIXED_MIN_PIXELS) else {
            return false;
        };
        let limit = (OCCLUSION_RATIO * z).max(MIXED_NOISE * spread);
        let ray = self.k.back_project(u as f64, v as f64, 1.0);
        if vec3::dot(vec3::normalize(ray), normal).abs() < RAY_PLANE_DEGREES.to_radians().cos() {
            return false; // the plane nearly contains the ray: no depth to compare with
        }
        let plane_depth = vec3::dot(c, normal) / vec3::dot(ray, normal);
        plane_depth > 0.0 && z - plane_depth > limit && excess > limit
    }

    /// The largest excess of depth `z` at `(u, v)` over the depth extrapolated linearly from
    /// the two sheet pixels inwards, over the directions whose first neighbour is in the image
    /// and not sheet; `None` when there is no such direction with two sheet pixels inwards.
    fn excess_over_inward_extrapolation(&self, u: usize, v: usize, z: f64) -> Option<f64> {
        let depth = |x: isize, y: isize| {
            let inside = x >= 0 && y >= 0 && (x as usize) < self.w && (y as usize) < self.h;
            (inside && self.is_surface(x as usize, y as usize))
                .then(|| self.z[y as usize * self.w + x as usize] as f64 / self.scale)
                .filter(|&d| d > 0.0)
        };
        let (u, v) = (u as isize, v as isize);
        let in_image =
            |x: isize, y: isize| x >= 0 && y >= 0 && x < self.w as isize && y < self.h as isize;
        [(1isize, 0isize), (-1, 0), (0, 1), (0, -1)]
            .into_iter()
            .filter(|&(du, dv)| in_image(u + du, v + dv) && depth(u + du, v + dv).is_none())
            .filter_map(
                |(du, dv)| match (depth(u - du, v - dv), depth(u - 2 * du, v - 2 * dv)) {
                    (Some(z1), Some(z2)) => Some(z - (2.0 * z1 - z2)),
                    _ => None,
                },
            )
            .reduce(f64::max)
    }
}

/// Points of a contour pixel's window, at most (2 [`NORMAL_RADIUS`] + 1)^2.
const WINDOW: usize = (2 * NORMAL_RADIUS + 1) * (2 * NORMAL_RADIUS + 1);
type Window = [[f64; 3]; WINDOW];

/// The plane of `pts` (at least `min`), robustly: the least-squares plane, then again without
/// the points farther from it than 3 times the spread. Returns the centroid, the unit normal
/// (the covariance's smallest principal direction) and the spread of the points it was fitted
/// to: 1.4826 times their median absolute distance to the plane (so flying pixels in the window
/// do not inflate it).
fn fit_plane(pts: &[[f64; 3]], min: usize) -> Option<([f64; 3], [f64; 3], f64)> {
    let (c, normal) = least_squares_plane(pts, min)?;
    let first = spread(pts, c, normal);
    let mut kept = [[0.0; 3]; WINDOW];
    let mut n = 0;
    for p in pts {
        if vec3::dot(vec3::sub(*p, c), normal).abs() <= 3.0 * first {
            kept[n] = *p;
            n += 1;
        }
    }
    match least_squares_plane(&kept[..n], min) {
        Some((c, normal)) => Some((c, normal, spread(&kept[..n], c, normal))),
        None => Some((c, normal, first)),
    }
}

/// The least-squares plane of `pts` (at least `min`): centroid and unit normal.
fn least_squares_plane(pts: &[[f64; 3]], min: usize) -> Option<([f64; 3], [f64; 3])> {
    if pts.len() < min {
        return None;
    }
    let (c, _, vecs) = principal_axes(pts.iter())?;
    Some((c, vecs[0]))
}

/// 1.4826 times the median absolute distance of `pts` (at most [`WINDOW`]) to the plane
/// through `c` with unit normal `normal`.
fn spread(pts: &[[f64; 3]], c: [f64; 3], normal: [f64; 3]) -> f64 {
    let mut r = [0.0; WINDOW];
    for (ri, p) in r.iter_mut().zip(pts) {
        *ri = vec3::dot(vec3::sub(*p, c), normal).abs();
    }
    1.4826 * crate::stats::median_in_place(&mut r[..pts.len()]).unwrap_or(0.0)
}
