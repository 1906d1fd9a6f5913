//! Pinhole intrinsics in Open3D's `PinholeCameraIntrinsic` JSON format, OpenCV pixel convention.
//!
//! `{"width": W, "height": H, "intrinsic_matrix": [fx, 0, 0, 0, fy, 0, cx, cy, 1]}` (column-major).
//! Pixel centres are at integer coordinates; x right, y down, z forward. A matrix whose last
//! entry is not 1 is divided by it (the same projection); the entries below the diagonal must be
//! 0; the camera has no skew, so a skew (entry 3) is refused unless it moves pixels by less than
//! [`MAX_IGNORED_SKEW_SHIFT`] at the image's top and bottom, where it is ignored. `W` and `H` may
//! be written as whole floats (`640.0`).

use crate::error::{DrapeError, Result};
use serde::{Deserialize, Serialize};
use std::path::Path;

/// The widest field of view accepted, degrees, horizontally or vertically: a pinhole camera
/// (undistorted images) stays well under it; focal lengths that give more are not in pixels.
pub const MAX_FIELD_OF_VIEW: f64 = 170.0;

/// A pinhole camera: image size in pixels, focal lengths and principal point in pixels.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Intrinsics {
    /// Image width in pixels.
    pub width: usize,
    /// Image height in pixels.
    pub height: usize,
    /// Focal length along x, pixels.
    pub fx: f64,
    /// Focal length along y, pixels.
    pub fy: f64,
    /// Principal point x, pixels.
    pub cx: f64,
    /// Principal point y, pixels.
    pub cy: f64,
}

/// Largest skew (`K[0][1]`, entry 3 of `intrinsic_matrix`) accepted, as the shift it gives a
/// pixel at the image's top or bottom edge: drape's camera has no skew, so a skew is ignored
/// only while what it moves stays under half a pixel (a calibration's rounding residue).
pub const MAX_IGNORED_SKEW_SHIFT: f64 = 0.5;

/// The file as read: the size a number, so that a whole one written as a float (`640.0`, as
/// some tools write JSON) is a size too.
#[derive(Deserialize)]
struct Open3dIntrinsics {
    width: f64,
    height: f64,
    intrinsic_matrix: Vec<f64>,
}

/// The file as written: the size in integers, as Open3D writes it.
#[derive(Serialize)]
struct Open3dIntrinsicsOut {
    width: i64,
    height: i64,
    intrinsic_matrix: Vec<f64>,
}

impl Intrinsics {
    /// Reads and validates an Open3D intrinsics file.
    pub fn load(path: &Path) -> Result<Intrinsics> {
        let text = std::fs::read_to_string(path).map_err(|e| DrapeError::io(path, e))?;
        Self::parse(&text).map_err(|m| DrapeError::format(path, None, m))
    }

    /// Parses Open3D intrinsics JSON; the error is a message for the user.
    pub fn parse(text: &str) -> std::result::Result<Intrinsics, String> {
        let raw: Open3dIntrinsics =
            serde_json::from_str(text).map_err(|e| format!("not Open3D intrinsics JSON: {e}"))?;
        if raw.width.fract() != 0.0 || raw.height.fract() != 0.0 {
            return Err(format!(
                "image size {}x{} is not a whole number of pixels",
                raw.width, raw.height
            ));
        }
        let limit = (1u32 << 16) as f64;
        if raw.width <= 0.0 || raw.height <= 0.0 || raw.width > limit || raw.height > limit {
            return Err(format!(
                "image size {}x{} out of range",
                raw.width, raw.height
            ));
        }
        let m = &raw.intrinsic_matrix;
        if m.len() != 9 {
            return Err(format!(
                "intrinsic_matrix has {} entries, expected 9",
                m.len()
            ));
        }
        if m.iter().any(|x| !x.is_finite()) {
            return Err("intrinsic_matrix holds a non-finite number".into());
        }
        if m[2] != 0.0 && m[5] != 0.0 && m[6] == 0.0 && m[7] == 0.0 {
            return Err(format!(
                "intrinsic_matrix is laid out row-major ([fx, 0, cx, 0, fy, cy, 0, 0, 1]: cx and \
                 cy in entries 2 and 5); Open3D's layout is column-major, write \
                 [{fx}, 0, 0, 0, {fy}, 0, {cx}, {cy}, 1]",
                fx = m[0],
                fy = m[4],
                cx = m[2],
                cy = m[5]
            ));
        }
        // K = [[fx, s, cx], [0, fy, cy], [0, 0, k22]] column-major: entries 1, 2 and 5 are the
        // zeros under the diagonal.
        if m[1] != 0.0 || m[2] != 0.0 || m[5] != 0.0 {
            return Err(format!(
                "intrinsic_matrix [{}] is not a pinhole camera's: entries 1, 2 and 5 (below the \
                 diagonal of K, column-major) must be 0",
                m.iter()
                    .map(|v| v.to_string())
                    .collect::<Vec<_>>()
                    .join(", ")
            ));
        }
        // K is used up to its scale: the projection divides by the third coordinate.
        if m[8] <= 0.0 {
            return Err(format!(
                "intrinsic_matrix entry 8 (K[2][2]) is {}; it must be positive (usually 1)",
                m[8]
            ));
        }
        let m: Vec<f64> = m.iter().map(|v| v / m[8]).collect();
        let (width, height) = (raw.width as usize, raw.height as usize);
        if m[4] > 0.0 {
            let shift = (m[3] / m[4]).abs() * height as f64 / 2.0;
            if shift > MAX_IGNORED_SKEW_SHIFT {
                return Err(format!(
                    "intrinsic_matrix has a skew of {} (entry 3, K[0][1]), which shifts pixels by \
                     up to {shift:.1} px at the image's top and bottom; drape's camera has no skew: \
                     resample the images to a camera without it, or set it to 0 if it is a \
                     calibration's residue",
                    m[3]
                ));
            }
        }
        let k = Intrinsics {
            width,
            height,
            fx: m[0],
            fy: m[4],
            cx: m[6],
            cy: m[7],
        };
        if k.fx <= 0.0 || k.fy <= 0.0 {
            return Err(format!(
                "focal lengths must be positive (fx {}, fy {})",
                k.fx, k.fy
            ));
        }
        let (fov_x, fov_y) = k.field_of_view();
        if fov_x > MAX_FIELD_OF_VIEW || fov_y > MAX_FIELD_OF_VIEW {
            return Err(format!(
                "fx {} and fy {} pixels give a {fov_x:.1} x {fov_y:.1} degree field of view over \
                 the {}x{} image, beyond any pinhole camera's: the entries must be in pixels \
                 (normalised intrinsics, divided by the image size, are multiplied by the width \
                 for fx and cx and by the height for fy and cy)",
                k.fx, k.fy, k.width, k.height
            ));
        }
        Ok(k)
    }

    /// The horizontal and vertical fields of view, degrees.
    pub fn field_of_view(&self) -> (f64, f64) {
        let fov = |size: usize, f: f64| 2.0 * (size as f64 / (2.0 * f)).atan().to_degrees();
        (fov(self.width, self.fx), fov(self.height, self.fy))
    }

    /// A doubt about these intrinsics that does not make them unusable, for a warning: a
    /// principal point at (0, 0) or outside the image (legitimate for a crop, but usually
    /// entries missing or in the wrong place).
    pub fn doubt(&self) -> Option<String> {
        let (w, h) = (self.width as f64, self.height as f64);
        let outside = self.cx < -0.5 || self.cy < -0.5 || self.cx > w - 0.5 || self.cy > h - 0.5;
        let corner = self.cx == 0.0 && self.cy == 0.0;
        (outside || corner).then(|| {
            format!(
                "the principal point (cx {}, cy {}) is {} the {}x{} image; usually it is near \
                 the centre ({:.1}, {:.1}): check cx and cy (entries 6 and 7 of intrinsic_matrix)",
                self.cx,
                self.cy,
                if outside {
                    "outside"
                } else {
                    "at the top-left corner of"
                },
                self.width,
                self.height,
                (w - 1.0) / 2.0,
                (h - 1.0) / 2.0
            )
        })
    }

    /// Open3D JSON for these intrinsics.
    pub fn to_json(&self) -> String {
        let raw = Open3dIntrinsicsOut {
            width: self.width as i64,
            height: self.height as i64,
            intrinsic_matrix: vec![self.fx, 0.0, 0.0, 0.0, self.fy, 0.0, self.cx, self.cy, 1.0],
        };
        serde_json::to_string_pretty(&raw).expect("serialising plain numbers cannot fail")
    }

    /// The same camera (same field of view) for an image of `width` x `height` pixels: each
    /// pixel's cell maps onto the cells of the new pixels, with centres at integer coordinates.
    pub fn resized(&self, width: usize, height: usize) -> Intrinsics {
        let (sx, sy) = (
            width as f64 / self.width as f64,
            height as f64 / self.height as f64,
        );
        Intrinsics {
            width,
            height,
            fx: self.fx * sx,
            fy: self.fy * sy,
            cx: (self.cx + 0.5) * sx - 0.5,
            cy: (self.cy + 0.5) * sy - 0.5,
        }
    }

    /// Back-projects pixel `(u, v)` (column, row) at depth `z` to a camera-frame point.
    #[inline]
    pub fn back_project(&self, u: f64, v: f64, z: f64) -> [f64; 3] {
        [(u - self.cx) * z / self.fx, (v - self.cy) * z / self.fy, z]
    }

    /// Projects a camera-frame point to pixel coordinates `(u, v)`; `None` behind the camera.
    #[inline]
    pub fn project(&self, p: [f64; 3]) -> Option<[f64; 2]> {
        if p[2] <= 0.0 {
            return None;
        }
        Some([
            self.fx * p[0] / p[2] + self.cx,
            self.fy * p[1] / p[2] + self.cy,
        ])
    }

    /// The pixel `(u, v)` whose centre is nearest to `p`'s projection; `None` behind the camera
    /// or outside the image.
    #[inline]
    pub fn pixel(&self, p: [f64; 3]) -> Option<(usize, usize)> {
        let [u, v] = self.project(p)?;
        let (u, v) = (round(u), round(v));
        (u >= 0.0 && v >= 0.0 && u < self.width as f64 && v < self.height as f64)
            .then_some((u as usize, v as usize))
    }
}

/// `x.round()` (half away from zero) without a call into the C library: the x86-64 baseline
/// has no rounding instruction, so `f64::round` is a function call, which was 2.3 % of a
/// dense capture's CPU time in the pixel lookups of the closest-point and visibility
/// searches. The same value for every input, except that a negative number that rounds to
/// zero gives `+0.0` rather than `-0.0`.
#[inline]
pub fn round(x: f64) -> f64 {
    // From 2^52 on every f64 is an integer; NaN and the infinities are returned as they are.
    if x.is_nan() || x.abs() >= 4_503_599_627_370_496.0 {
        return x;
    }
    let t = x as i64 as f64; // truncated, exactly
    let f = x - t; // exact: |x| < 2^52
    if f >= 0.5 {
        t + 1.0
    } else if f <= -0.5 {
        t - 1.0
    } else {
        t
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn round_agrees_with_the_standard_library() {
        let mut s = 99u64;
        let mut values = vec![
            0.5,
            -0.5,
            1.5,
            -1.5,
            2.5,
            0.49999999999999994,
            -0.49999999999999994,
            1e300,
            -1e300,
            4_503_599_627_370_495.5,
            4_503_599_627_370_497.0,
            f64::INFINITY,
            f64::NEG_INFINITY,
            f64::MAX,
            f64::MIN_POSITIVE,
            1e-320,
            0.0,
        ];
        for _ in 0..100_000 {
            s = s
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            let x = ((s >> 11) as f64 / (1u64 << 53) as f64 - 0.5) * 4000.0;
            values.extend([x, x.trunc() + 0.5, x.trunc() - 0.5]);
        }
        for x in values {
            let (a, b) = (round(x), x.round());
            assert!(a == b, "{x}: {a} against {b}");
        }
        assert!(round(f64::NAN).is_nan());
        assert_eq!(round(-0.3), 0.0);
    }

    #[test]
    fn round_trip_and_projection() {
        let k = Intrinsics {
            width: 640,
            height: 480,
            fx: 525.0,
            fy: 520.0,
            cx: 319.5,
            cy: 239.5,
        };
        let k2 = Intrinsics::parse(&k.to_json()).unwrap();
        assert_eq!(k, k2);
        let p = k.back_project(100.0, 50.0, 1.5);
        let uv = k.project(p).unwrap();
        assert!((uv[0] - 100.0).abs() < 1e-9 && (uv[1] - 50.0).abs() < 1e-9);
    }

    #[test]
    fn rejects_bad_matrix() {
        assert!(
            Intrinsics::parse(r#"{"width":640,"height":480,"intrinsic_matrix":[1,2]}"#).is_err()
        );
        assert!(Intrinsics::parse(
            r#"{"width":0,"height":480,"intrinsic_matrix":[1,0,0,0,1,0,0,0,1]}"#
        )
        .is_err());
        assert!(Intrinsics::parse("not json").is_err());
        let row_major =
            r#"{"width":640,"height":480,"intrinsic_matrix":[525,0,319.5,0,525,239.5,0,0,1]}"#;
        let e = Intrinsics::parse(row_major).unwrap_err();
        assert!(
            e.contains("intrinsic_matrix")
                && e.contains("row-major")
                && e.contains("[525, 0, 0, 0, 525, 0, 319.5, 239.5, 1]"),
            "{e}"
        );
    }

    #[test]
    fn sizes_written_as_floats_a_scaled_matrix_and_skew() {
        let k = |w: &str, m: &str| {
            Intrinsics::parse(&format!(
                r#"{{"width":{w},"height":480,"intrinsic_matrix":[{m}]}}"#
            ))
        };
        let plain = k("640", "525,0,0,0,520,0,319.5,239.5,1").unwrap();
        assert_eq!(k("640.0", "525,0,0,0,520,0,319.5,239.5,1").unwrap(), plain);
        let e = k("640.5", "525,0,0,0,520,0,319.5,239.5,1").unwrap_err();
        assert!(e.contains("whole number"), "{e}");
        // The same camera with K scaled by 2.
        let scaled = k("640", "1050,0,0,0,1040,0,639,479,2").unwrap();
        assert!((scaled.fx - plain.fx).abs() < 1e-12 && (scaled.cy - plain.cy).abs() < 1e-12);
        for bad in [
            "525,0,0,0,520,0,319.5,239.5,0",
            "525,0,0,0,520,0,319.5,239.5,-1",
        ] {
            let e = k("640", bad).unwrap_err();
            assert!(e.contains("entry 8"), "{e}");
        }
        // Non-zero entries below the diagonal are not a pinhole camera's.
        for bad in [
            "525,3,0,0,520,0,319.5,239.5,1",
            "525,0,0.1,0,520,0,319.5,0,1",
        ] {
            let e = k("640", bad).unwrap_err();
            assert!(e.contains("not a pinhole"), "{e}");
        }
        // A skew's residue (0.2 px at the edges) is ignored; one that moves pixels is refused.
        assert_eq!(k("640", "525,0,0,0.4,520,0,319.5,239.5,1").unwrap(), plain);
        let e = k("640", "525,0,0,5,520,0,319.5,239.5,1").unwrap_err();
        assert!(e.contains("skew") && e.contains("2.3"), "{e}");
    }

    #[test]
    fn normalised_focal_lengths_are_refused_and_an_odd_principal_point_doubted() {
        // fx / width and fy / height, as some calibration tools write them.
        let normalised =
            r#"{"width":640,"height":480,"intrinsic_matrix":[0.82,0,0,0,1.09,0,0.5,0.5,1]}"#;
        let e = Intrinsics::parse(normalised).unwrap_err();
        assert!(e.contains("field of view") && e.contains("pixels"), "{e}");
        // A wide but real lens (a 120 degree horizontal field of view) is accepted.
        let wide =
            r#"{"width":640,"height":480,"intrinsic_matrix":[185,0,0,0,185,0,319.5,239.5,1]}"#;
        let k = Intrinsics::parse(wide).unwrap();
        assert!(
            (k.field_of_view().0 - 119.9).abs() < 0.1,
            "{:?}",
            k.field_of_view()
        );
        assert_eq!(k.doubt(), None);
        for (cx, cy) in [(0.0, 0.0), (-300.0, 239.5), (319.5, 900.0)] {
            let odd = Intrinsics { cx, cy, ..k };
            let d = odd.doubt().expect("doubted");
            assert!(d.contains("principal point") && d.contains("cx"), "{d}");
        }
        // A crop that keeps the principal point inside the image is not doubted.
        assert_eq!(Intrinsics { cx: 139.5, ..k }.doubt(), None);
    }
}
