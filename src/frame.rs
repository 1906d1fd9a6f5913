//! One frame of data as the fitter sees it: surface points split into boundary (E_D) and the rest.

use crate::io::intrinsics::Intrinsics;

/// The data of one frame, in the input's units (metres for range images).
///
/// `interior` is D \ E_D and `boundary` is E_D of the paper, both as (n, 3) arrays of points.
#[derive(Debug, Clone, Default)]
pub struct Frame {
    /// Surface points that are not boundary points, shape (n, 3).
    pub interior: Vec<[f64; 3]>,
    /// Boundary points of the surface's outer contour, shape (m, 3).
    pub boundary: Vec<[f64; 3]>,
    /// For a range image, the camera every point was back-projected with (pixel windows then
    /// answer closest-point queries, see `geometry::projective`); `None` for point clouds.
    pub camera: Option<Intrinsics>,
}

impl Frame {
    /// Number of points, boundary included.
    pub fn len(&self) -> usize {
        self.interior.len() + self.boundary.len()
    }

    /// True when the frame holds no point at all.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// All points, interior first then boundary.
    pub fn all_points(&self) -> impl Iterator<Item = &[f64; 3]> {
        self.interior.iter().chain(self.boundary.iter())
    }

    /// Multiplies every coordinate by `s` (used to change units).
    pub fn scaled(&self, s: f64) -> Frame {
        let f = |p: &[f64; 3]| [p[0] * s, p[1] * s, p[2] * s];
        Frame {
            interior: self.interior.iter().map(f).collect(),
            boundary: self.boundary.iter().map(f).collect(),
            camera: self.camera,
        }
    }
}
