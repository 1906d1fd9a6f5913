//! Cameras for rendering: the sensor's pinhole, or a pinhole placed anywhere.
//!
//! Every camera works in the capture's frame (the sensor's camera frame, OpenCV convention:
//! x right, y down, z forward, the data's units, metres for range images). A [`Camera`] is a
//! pinhole (focal lengths and principal point in pixels, pixel centres at integer coordinates)
//! placed at `eye` with a rotation from capture-frame to camera-frame coordinates.
//! [`crate::render::view::View`] is the viewpoint as a user writes it.

use crate::error::{DrapeError, Result};
use crate::grid::vec3;
use crate::io::intrinsics::Intrinsics;

/// A pinhole camera placed in the capture's frame.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Camera {
    /// Image size, focal lengths and principal point (pixel centres at integer coordinates).
    pub intrinsics: Intrinsics,
    /// Rows are the camera's x (right), y (down) and z (forward) axes in capture coordinates:
    /// `p_camera = rotation * (p - eye)`.
    pub rotation: [[f64; 3]; 3],
    /// The camera centre in capture coordinates (data units).
    pub eye: [f64; 3],
}

impl Camera {
    /// The sensor itself: its intrinsics, at the origin, looking along +z.
    pub fn sensor(k: &Intrinsics) -> Camera {
        Camera {
            intrinsics: *k,
            rotation: [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]],
            eye: [0.0; 3],
        }
    }

    /// A camera at `eye` looking at `target` (capture coordinates), image "down" as close to the
    /// capture's +y as the direction allows, square pixels, vertical field of view `fov_deg`
    /// degrees, image `width` x `height` pixels. Errors when `eye` and `target` coincide, the
    /// size is zero or the field of view is outside (0, 180).
    pub fn look_at(
        eye: [f64; 3],
        target: [f64; 3],
        (width, height): (usize, usize),
        fov_deg: f64,
    ) -> Result<Camera> {
        let bad = |field, message: String| DrapeError::InvalidOption { field, message };
        if width == 0 || height == 0 || width > 1 << 15 || height > 1 << 15 {
            return Err(bad("size", format!("{width}x{height} is not in 1..=32768")));
        }
        if !(fov_deg.is_finite() && fov_deg > 0.0 && fov_deg < 180.0) {
            return Err(bad("fov", format!("{fov_deg} degrees is not in (0, 180)")));
        }
        let forward = vec3::sub(target, eye);
        let length = vec3::norm(forward);
        if !(length.is_finite() && length > 1e-12) {
            return Err(bad("view", "the eye and the target coincide".into()));
        }
        let z = vec3::scale(forward, 1.0 / length);
        // Image down follows the capture's +y unless the camera looks (nearly) along it.
        let mut x = [0.0; 3];
        for down in [[0.0, 1.0, 0.0], [0.0, 0.0, -z[1].signum()], [1.0, 0.0, 0.0]] {
            x = vec3::cross(down, z);
            if vec3::norm(x) > 1e-6 {
                break;
            }
        }
        let x = vec3::normalize(x);
        let y = vec3::cross(z, x);
        let f = 0.5 * height as f64 / (0.5 * fov_deg.to_radians()).tan();
        Ok(Camera {
            intrinsics: Intrinsics {
                width,
                height,
                fx: f,
                fy: f,
                cx: (width as f64 - 1.0) / 2.0,
                cy: (height as f64 - 1.0) / 2.0,
            },
            rotation: [x, y, z],
            eye,
        })
    }

    /// A capture-frame point in camera coordinates.
    #[inline]
    pub fn to_camera(&self, p: [f64; 3]) -> [f64; 3] {
        self.rotate(vec3::sub(p, self.eye))
    }

    /// A capture-frame direction (a normal) in camera coordinates.
    #[inline]
    pub fn rotate(&self, d: [f64; 3]) -> [f64; 3] {
        self.rotation.map(|row| vec3::dot(row, d))
    }

    /// Pixel coordinates `(u, v)` of a camera-frame point; `None` at or behind the camera.
    #[inline]
    pub fn project(&self, p: [f64; 3]) -> Option<[f64; 2]> {
        self.intrinsics.project(p)
    }

    /// The same view with every pixel split into `s` x `s` sub-pixels (for supersampling):
    /// sub-pixel centres land at the centres of the sub-pixel cells of the original pixels.
    pub fn supersampled(&self, s: usize) -> Camera {
        let k = &self.intrinsics;
        Camera {
            intrinsics: k.resized(k.width * s, k.height * s),
            ..*self
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn supersampling_keeps_pixel_cells() {
        let k = Intrinsics {
            width: 40,
            height: 30,
            fx: 30.0,
            fy: 30.0,
            cx: 19.5,
            cy: 14.5,
        };
        let cam = Camera::sensor(&k);
        let s = cam.supersampled(2);
        let p = [0.2, -0.1, 1.0];
        let (a, b) = (cam.project(p).unwrap(), s.project(p).unwrap());
        for i in 0..2 {
            assert!(((b[i] + 0.5) / 2.0 - 0.5 - a[i]).abs() < 1e-12);
        }
        assert!(Camera::look_at([0.0; 3], [0.0, 0.0, 1.0], (0, 10), 40.0).is_err());
        assert!(Camera::look_at([0.0; 3], [0.0, 0.0, 1.0], (10, 10), 180.0).is_err());
    }
}
