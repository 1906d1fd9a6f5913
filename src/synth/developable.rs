//! Isometric shapes beyond the constant-curvature bend: the sheet's lines across a fold axis are
//! bent into one plane curve given by its tangent angle as a function of arc length, and lines
//! along the axis stay straight (a generalised cylinder, developable, so the map from the flat
//! sheet is an isometry up to the quadrature's error, below 1e-9 m).
//!
//! - [`Profile::Curl`]: a page curling up from its middle towards one edge; the tangent angle
//!   rises from 0 at the middle to `angle` at the edge (0 to 60 degrees over the sequence) as a
//!   smoothstep, so the curvature is continuous and largest half way (radius about 10 cm at the
//!   strongest curl).
//! - [`Profile::Wave`]: a travelling wave whose tangent angle is `slope * sin(k a - phase)`; the
//!   developed length stays that of the sheet, so the projected width breathes as it travels.

use std::f64::consts::PI;

/// Simpson panels per metre of arc when integrating a profile.
const PANELS_PER_METRE: f64 = 2000.0;

/// A plane profile by its tangent angle along arc length `a`, measured from the sheet's centre.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Profile {
    /// Flat for `a <= 0`, then curling up to tangent angle `angle` (radians) at `a = half`.
    Curl {
        /// Tangent angle at the curled edge, radians.
        angle: f64,
        /// Half the sheet's width across the axis, metres.
        half: f64,
    },
    /// Tangent angle `slope * sin(wavenumber * a - phase)`.
    Wave {
        /// Largest tangent angle, radians.
        slope: f64,
        /// Radians per metre.
        wavenumber: f64,
        /// Radians.
        phase: f64,
    },
}

impl Profile {
    /// Tangent angle at arc length `a`, radians.
    pub fn angle(&self, a: f64) -> f64 {
        match *self {
            Profile::Curl { angle, half } => {
                let x = (a / half).clamp(0.0, 1.0);
                angle * x * x * (3.0 - 2.0 * x)
            }
            Profile::Wave {
                slope,
                wavenumber,
                phase,
            } => slope * (wavenumber * a - phase).sin(),
        }
    }

    /// The profile's point at arc length `a` from the centre: `[across, normal]`, with the
    /// centre at the origin and the tangent there at angle `angle(0)` (composite Simpson).
    pub fn point(&self, a: f64) -> [f64; 2] {
        let n = (((a.abs() * PANELS_PER_METRE).ceil() as usize).max(1)) * 2;
        let h = a / n as f64;
        let (mut x, mut z) = (0.0, 0.0);
        for i in 0..=n {
            let w = if i == 0 || i == n {
                1.0
            } else if i % 2 == 1 {
                4.0
            } else {
                2.0
            };
            let (s, c) = self.angle(i as f64 * h).sin_cos();
            x += w * c;
            z += w * s;
        }
        [x * h / 3.0, z * h / 3.0]
    }
}

/// The curl of frame `k` on a sheet `width` wide: the edge's tangent angle cycles between 0 (flat,
/// at frame 0) and 60 degrees over 50 frames. Beyond about 70 degrees the curled edge turns away
/// from the sensor and the image's contour is the fold, not the sheet's edge (measured with a
/// 100 degree curl: completeness fell to 66-78% from 80 degrees on). The first frame is flat
/// because drape's plane-based first-frame placement fails on a sheet curled on one side only
/// (the README's "What is not there yet"; measured: starting at 20 degrees, the developed width
/// came out 0.251 m of 0.32).
pub fn curl(k: f64, width: f64) -> Profile {
    let phase = 0.5 * (1.0 - (2.0 * PI * k / 50.0).cos());
    Profile::Curl {
        angle: (60.0 * phase).to_radians(),
        half: 0.5 * width,
    }
}

/// The isometric wave of frame `k`: wavelength 0.25 m, largest slope between 20 and 30 degrees
/// (about 1.4 to 2.1 cm amplitude), travelling 0.35 rad per frame.
pub fn wave(k: f64) -> Profile {
    let swell = 0.5 * (1.0 - (2.0 * PI * k / 30.0).cos());
    Profile::Wave {
        slope: (20.0 + 10.0 * swell).to_radians(),
        wavenumber: 2.0 * PI / 0.25,
        phase: 0.35 * k,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn profiles_have_unit_speed() {
        for p in [curl(25.0, 0.32), wave(7.0)] {
            for &a in &[-0.15, -0.03, 0.0, 0.04, 0.11, 0.16] {
                let h = 1e-5;
                let (p0, p1) = (p.point(a - h), p.point(a + h));
                let speed = ((p1[0] - p0[0]).powi(2) + (p1[1] - p0[1]).powi(2)).sqrt() / (2.0 * h);
                assert!((speed - 1.0).abs() < 1e-6, "{p:?} at {a}: speed {speed}");
            }
        }
    }

    #[test]
    fn curl_rises_at_one_edge_only() {
        let p = curl(25.0, 0.32);
        assert_eq!(p.point(-0.16)[1], 0.0);
        assert!(p.point(0.16)[1] > 0.04, "{:?}", p.point(0.16));
    }
}
