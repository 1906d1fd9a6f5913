//! Viewpoints as the user writes them after `--view`: `sensor`, `orbit:AZIMUTH,ELEVATION,DISTANCE`
//! and `lookat:EX,EY,EZ,TX,TY,TZ`, each turned into a [`Camera`].

use super::camera::Camera;
use crate::error::{DrapeError, Result};
use crate::grid::vec3;
use crate::io::intrinsics::Intrinsics;
use std::str::FromStr;

/// Vertical field of view of a non-sensor view when none is given, degrees.
pub const DEFAULT_FOV_DEG: f64 = 50.0;

/// Image size of a non-sensor view when neither `--size` nor the sensor gives one, pixels.
pub const DEFAULT_SIZE: (usize, usize) = (640, 480);

/// A viewpoint as the user writes it after `--view`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum View {
    /// `sensor`: the sequence's own camera and image size.
    Sensor,
    /// `orbit:AZIMUTH,ELEVATION,DISTANCE`: degrees, degrees, data units, around the centre of
    /// the first mesh and looking at it. `orbit:0,0,D` looks from the sensor's side along +z;
    /// a positive azimuth moves the eye to the right (+x), a positive elevation moves it up (-y).
    Orbit {
        /// Degrees around the vertical (y) axis.
        azimuth: f64,
        /// Degrees above the horizontal, in [-90, 90].
        elevation: f64,
        /// Distance from the centre, data units.
        distance: f64,
    },
    /// `lookat:EX,EY,EZ,TX,TY,TZ`: eye and target in capture coordinates (y down), data units.
    LookAt {
        /// The camera centre.
        eye: [f64; 3],
        /// The point looked at.
        target: [f64; 3],
    },
}

/// The forms `--view` accepts, for error messages.
const VIEW_FORMS: &str =
    "expected 'sensor', 'orbit:AZIMUTH,ELEVATION,DISTANCE' or 'lookat:EX,EY,EZ,TX,TY,TZ'";

impl FromStr for View {
    type Err = DrapeError;

    fn from_str(s: &str) -> Result<View> {
        let bad = |message: String| DrapeError::InvalidOption {
            field: "view",
            message,
        };
        let s = s.trim();
        let (kind, rest) = s.split_once(':').unwrap_or((s, ""));
        let numbers = |n: usize, form: &str| -> Result<Vec<f64>> {
            let values: Vec<&str> = rest.split(',').map(str::trim).collect();
            if values.len() != n {
                return Err(bad(format!(
                    "'{s}': {form} needs {n} comma-separated numbers, got {}",
                    values.iter().filter(|v| !v.is_empty()).count()
                )));
            }
            values
                .iter()
                .map(|v| {
                    v.parse::<f64>()
                        .ok()
                        .filter(|x| x.is_finite())
                        .ok_or_else(|| bad(format!("'{s}': '{v}' is not a number")))
                })
                .collect()
        };
        match kind.to_ascii_lowercase().as_str() {
            "sensor" if rest.is_empty() => Ok(View::Sensor),
            "orbit" => {
                let v = numbers(3, "orbit:AZIMUTH,ELEVATION,DISTANCE")?;
                if !(-90.0..=90.0).contains(&v[1]) {
                    return Err(bad(format!(
                        "'{s}': elevation {} is not in [-90, 90]",
                        v[1]
                    )));
                }
                if v[2] <= 0.0 {
                    return Err(bad(format!("'{s}': distance {} must be positive", v[2])));
                }
                Ok(View::Orbit {
                    azimuth: v[0],
                    elevation: v[1],
                    distance: v[2],
                })
            }
            "lookat" => {
                let v = numbers(6, "lookat:EX,EY,EZ,TX,TY,TZ")?;
                let (eye, target) = ([v[0], v[1], v[2]], [v[3], v[4], v[5]]);
                if vec3::dist(eye, target) <= 1e-12 {
                    return Err(bad(format!("'{s}': the eye and the target coincide")));
                }
                Ok(View::LookAt { eye, target })
            }
            _ => Err(bad(format!("'{s}': {VIEW_FORMS}"))),
        }
    }
}

impl View {
    /// The camera of this view. `sensor` is the sequence's camera (needed for [`View::Sensor`];
    /// its image size is also the default size of the other views), `centre` the point an orbit
    /// turns around, `size` (width, height) in pixels and `fov_deg` (vertical field of view,
    /// degrees) apply to orbit and look-at views only.
    pub fn camera(
        &self,
        sensor: Option<&Intrinsics>,
        centre: [f64; 3],
        size: Option<(usize, usize)>,
        fov_deg: f64,
    ) -> Result<Camera> {
        let size = size
            .or(sensor.map(|k| (k.width, k.height)))
            .unwrap_or(DEFAULT_SIZE);
        match *self {
            View::Sensor => sensor
                .map(Camera::sensor)
                .ok_or_else(|| DrapeError::InvalidOption {
                    field: "view",
                    message: "the sensor view needs the sequence's intrinsics.json; \
                          give --view orbit:... or lookat:... instead"
                        .into(),
                }),
            View::Orbit {
                azimuth,
                elevation,
                distance,
            } => {
                let (a, e) = (azimuth.to_radians(), elevation.to_radians());
                let offset = [a.sin() * e.cos(), -e.sin(), -a.cos() * e.cos()];
                let eye = vec3::add(centre, vec3::scale(offset, distance));
                Camera::look_at(eye, centre, size, fov_deg)
            }
            View::LookAt { eye, target } => Camera::look_at(eye, target, size, fov_deg),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn parses_the_documented_forms() {
        assert_eq!("sensor".parse::<View>().unwrap(), View::Sensor);
        let v: View = "orbit:30, -20 ,0.8".parse().unwrap();
        assert_eq!(
            v,
            View::Orbit {
                azimuth: 30.0,
                elevation: -20.0,
                distance: 0.8
            }
        );
        let v: View = "LookAt:0,0,0,0,0,1".parse().unwrap();
        assert!(matches!(v, View::LookAt { .. }));
        for bad in [
            "orbit:1,2",
            "orbit:a,2,3",
            "orbit:0,95,1",
            "orbit:0,0,-1",
            "lookat:1,1,1,1,1,1",
            "lookat:1,2,3",
            "top",
            "",
        ] {
            assert!(bad.parse::<View>().is_err(), "{bad}");
        }
    }

    #[test]
    fn orbit_zero_matches_the_sensor_axes() {
        let centre = [0.1, -0.05, 1.0];
        let v: View = "orbit:0,0,1".parse().unwrap();
        let cam = v.camera(None, centre, Some((64, 48)), 50.0).unwrap();
        let p = cam.to_camera(centre);
        assert!(p[0].abs() < 1e-12 && p[1].abs() < 1e-12 && (p[2] - 1.0).abs() < 1e-12);
        let right = cam.to_camera(vec3::add(centre, [0.1, 0.0, 0.0]));
        assert!(right[0] > 0.09, "capture +x is image right");
        let down = cam.to_camera(vec3::add(centre, [0.0, 0.1, 0.0]));
        assert!(down[1] > 0.09, "capture +y is image down");
        // Straight from above: still a valid rotation.
        let top: View = "orbit:0,90,1".parse().unwrap();
        let cam = top.camera(None, centre, None, 50.0).unwrap();
        let p = cam.to_camera(centre);
        assert!((p[2] - 1.0).abs() < 1e-9 && cam.intrinsics.width == 640);
        for r in cam.rotation {
            assert!((vec3::norm(r) - 1.0).abs() < 1e-9);
        }
    }
}
