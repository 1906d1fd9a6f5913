//! Generated range sequences of a deforming sheet with exact ground truth.
//!
//! Five kinds of motion ([`SynthKind`]): a flat sheet under rigid motion, an isometric bend, a
//! stretching wave, and an isometric curl and wave (`developable`). Each frame holds the dense true surface as a material grid
//! ([`surface::SurfaceFrame::grid`]), a 16-bit depth image rendered from it through a simulated
//! sensor (`sensor`), the sheet's mask and the back-projected point cloud. [`write()`] lays a
//! sequence out on disk in the layout the capture reads; [`crate::eval`] scores a capture
//! against the truth it wrote.
//!
//! ```
//! use drape::synth::{generate, SynthKind, SynthOptions};
//! use drape::Intrinsics;
//! let camera = Intrinsics { width: 160, height: 120, fx: 131.25, fy: 131.25, cx: 79.5, cy: 59.5 };
//! let opts = SynthOptions { frames: 2, camera, ..SynthOptions::default() };
//! let seq = generate(SynthKind::Bend, &opts).unwrap();
//! assert_eq!(seq.frames[1].depth.len(), 160 * 120);
//! ```

pub mod color;
pub(crate) mod developable;
pub(crate) mod mask;
pub mod named;
mod rng;
pub mod scene;
pub(crate) mod sensor;
pub mod surface;
pub mod write;

pub use write::{write, TruthInfo};

use crate::error::{DrapeError, Result};
use crate::grid::Grid;
use crate::io::intrinsics::Intrinsics;
use rayon::prelude::*;
use serde::{Deserialize, Serialize};
use std::fmt;
use std::str::FromStr;

/// Depth of the background wall (a plane facing the camera), metres, for a sheet at the default
/// [`SynthOptions::distance`]; a farther sheet has it [`WALL_GAP`] behind its nominal centre.
pub const WALL_DEPTH: f64 = 1.8;

/// Least distance from the sheet's nominal centre to the wall behind it, metres.
pub const WALL_GAP: f64 = 0.8;

/// Nominal distance of the sheet's centre from the camera, metres, that the motions are written
/// around ([`SynthOptions::distance`] moves them).
pub const NOMINAL_DISTANCE: f64 = 1.0;

/// Millimetres per metre: the depth images' scale (a pixel value of 1000 is 1 m).
pub const DEPTH_SCALE: f64 = 1000.0;

/// The motion of a generated sequence.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum SynthKind {
    /// A flat sheet under rigid motion (about 2.5 cm and 3 degrees between frames).
    Flat,
    /// The sheet rolled around a cylinder whose curvature varies smoothly (45 to 110 degrees of
    /// arc), with a slowly moving axis and moderate rigid motion. Exactly isometric.
    Bend,
    /// A travelling wave normal to the sheet (1.5 to 2.5 cm amplitude) over an in-plane stretch of
    /// up to 10%, with moderate rigid motion. Not isometric.
    Wave,
    /// A blanket sagging under its weight and stretched unevenly in its plane (up to 7% locally
    /// along `s`, 4% along `t`), with moderate rigid motion. Not isometric.
    Blanket,
    /// A page curling up from its middle towards one short edge (the edge's tangent turning from 0
    /// at the flat first frame to 60 degrees, `developable`), with moderate rigid motion.
    /// Exactly isometric.
    Curl,
    /// A travelling wave of 1.4 to 2.1 cm amplitude that keeps the sheet's lengths
    /// (`developable`), with moderate rigid motion. Exactly isometric.
    #[serde(rename = "isowave")]
    IsoWave,
    /// The sheet rolled convex towards the camera through 120 to 200 degrees of arc: past half a
    /// turn its ends turn away from the sensor and are hidden behind the roll. Exactly isometric.
    Roll,
}

impl SynthKind {
    /// Every kind, in the order of the documentation.
    pub const ALL: [SynthKind; 7] = [
        SynthKind::Flat,
        SynthKind::Bend,
        SynthKind::Wave,
        SynthKind::Curl,
        SynthKind::IsoWave,
        SynthKind::Blanket,
        SynthKind::Roll,
    ];

    /// The kind's name as on the command line and in `truth.json`.
    pub fn name(self) -> &'static str {
        match self {
            SynthKind::Flat => "flat",
            SynthKind::Bend => "bend",
            SynthKind::Wave => "wave",
            SynthKind::Blanket => "blanket",
            SynthKind::Curl => "curl",
            SynthKind::IsoWave => "isowave",
            SynthKind::Roll => "roll",
        }
    }
}

impl fmt::Display for SynthKind {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

impl FromStr for SynthKind {
    type Err = DrapeError;

    fn from_str(s: &str) -> Result<SynthKind> {
        SynthKind::ALL
            .into_iter()
            .find(|k| k.name().eq_ignore_ascii_case(s.trim()))
            .ok_or_else(|| DrapeError::InvalidOption {
                field: "kind",
                message: format!(
                    "unknown kind '{s}': expected one of {}",
                    SynthKind::ALL.map(SynthKind::name).join(", ")
                ),
            })
    }
}

/// Settings of a generated sequence. Lengths in metres, image quantities in pixels.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SynthOptions {
    /// Number of frames (default 30).
    pub frames: usize,
    /// Seed of the sensor artefacts (default 1); the same seed gives the same files.
    pub seed: u64,
    /// The simulated sensor's camera (default 640x480, focal lengths 525, principal point
    /// (319.5, 239.5)); in JSON and by name its fields are the options' own (`width`, `fx`, ...).
    #[serde(flatten)]
    pub camera: Intrinsics,
    /// Sheet size along `s`, the long side, metres (default 0.32).
    pub sheet_width: f64,
    /// Sheet size along `t`, the short side, metres (default 0.24).
    pub sheet_height: f64,
    /// Rows of the dense truth grid, along `t` (default 49: 5 mm spacing).
    pub truth_rows: usize,
    /// Columns of the dense truth grid, along `s` (default 65: 5 mm spacing).
    pub truth_cols: usize,
    /// Sensor artefacts on (default true): depth noise, holes, outliers, flying pixels, mask noise.
    pub noise: bool,
    /// Standard deviation of the depth noise at 1 m, millimetres (default 1.0); it grows with the
    /// square of the depth.
    pub depth_noise_mm: f64,
    /// Disparity quantisation, as a structured-light sensor's (a Kinect v1's levels are about
    /// 2.9 mm apart at 1 m): the spacing of the depth levels at 1 m, millimetres, growing with
    /// the square of the depth; applied after the noise. 0 (default): millimetres only.
    #[serde(default)]
    pub depth_step_mm: f64,
    /// Foreground widening at depth edges, as structured-light and stereo sensors show: each
    /// background pixel within this many pixels (4-connected steps) of the sheet takes the depth
    /// of the sheet next to it, before the other artefacts; the mask stays the sheet's own. 0
    /// (default): none.
    #[serde(default)]
    pub edge_widening_px: usize,
    /// A wall behind the sheet at [`WALL_DEPTH`] (default true).
    pub background: bool,
    /// Registered colour images of the printed sheet ([`color`]); `None` (default): none.
    #[serde(default)]
    pub color: Option<color::ColorOptions>,
    /// Hand, objects, rough mask, whole-scene or sparse clouds (default: none; see [`scene`]).
    #[serde(default)]
    pub scene: scene::Scene,
    /// Distance of the sheet's nominal centre from the camera, metres (default 1): the whole
    /// motion is moved along the optical axis by `distance - 1`; the depth noise grows with the
    /// square of the depth.
    #[serde(default = "nominal_distance")]
    pub distance: f64,
    /// The whole motion turned about the optical axis through the sheet's nominal centre,
    /// degrees (default 0; 90 stands the sheet on its short side).
    #[serde(default)]
    pub turn: f64,
}

pub(crate) fn nominal_distance() -> f64 {
    NOMINAL_DISTANCE
}

impl Default for SynthOptions {
    fn default() -> Self {
        SynthOptions {
            frames: 30,
            seed: 1,
            camera: Intrinsics {
                width: 640,
                height: 480,
                fx: 525.0,
                fy: 525.0,
                cx: 319.5,
                cy: 239.5,
            },
            sheet_width: 0.32,
            sheet_height: 0.24,
            truth_rows: 49,
            truth_cols: 65,
            noise: true,
            depth_noise_mm: 1.0,
            depth_step_mm: 0.0,
            edge_widening_px: 0,
            background: true,
            color: None,
            scene: scene::Scene::default(),
            distance: NOMINAL_DISTANCE,
            turn: 0.0,
        }
    }
}

fn invalid(field: &'static str, message: impl Into<String>) -> DrapeError {
    DrapeError::InvalidOption {
        field,
        message: message.into(),
    }
}

impl SynthOptions {
    /// Checks every field; the error names the field and the broken constraint.
    pub fn validate(&self) -> Result<()> {
        if self.frames == 0 || self.frames > 999_999 {
            return Err(invalid(
                "frames",
                format!("{} is not in 1..=999999", self.frames),
            ));
        }
        let k = &self.camera;
        for (field, v) in [("width", k.width), ("height", k.height)] {
            if !(8..=1 << 15).contains(&v) {
                return Err(invalid(field, format!("{v} pixels is not in 8..=32768")));
            }
        }
        for (field, v) in [("fx", k.fx), ("fy", k.fy)] {
            if !(v.is_finite() && v > 0.0) {
                return Err(invalid(field, format!("focal length {v} must be positive")));
            }
        }
        for (field, v) in [("cx", k.cx), ("cy", k.cy)] {
            if !v.is_finite() {
                return Err(invalid(field, "principal point must be finite"));
            }
        }
        for (field, v) in [
            ("sheet-width", self.sheet_width),
            ("sheet-height", self.sheet_height),
        ] {
            if !(v.is_finite() && v > 0.0 && v <= 1.0) {
                return Err(invalid(field, format!("{v} m is not in (0, 1] m")));
            }
        }
        for (field, v) in [
            ("truth-rows", self.truth_rows),
            ("truth-cols", self.truth_cols),
        ] {
            if !(2..=1025).contains(&v) {
                return Err(invalid(field, format!("{v} vertices is not in 2..=1025")));
            }
        }
        if let Err((field, message)) = self.scene.validate() {
            return Err(invalid(field, message));
        }
        if !(self.depth_noise_mm.is_finite() && (0.0..=100.0).contains(&self.depth_noise_mm)) {
            return Err(invalid(
                "depth-noise-mm",
                format!("{} mm is not in [0, 100] mm", self.depth_noise_mm),
            ));
        }
        if !(self.depth_step_mm.is_finite() && (0.0..=100.0).contains(&self.depth_step_mm)) {
            return Err(invalid(
                "depth-step-mm",
                format!("{} mm is not in [0, 100] mm", self.depth_step_mm),
            ));
        }
        if self.edge_widening_px > scene::MOST_MASK_SHIFT {
            return Err(invalid(
                "edge-widening",
                format!(
                    "{} pixels is more than {}",
                    self.edge_widening_px,
                    scene::MOST_MASK_SHIFT
                ),
            ));
        }
        if !(self.distance.is_finite() && (0.3..=5.0).contains(&self.distance)) {
            return Err(invalid(
                "distance",
                format!("{} m is not in [0.3, 5] m", self.distance),
            ));
        }
        if !(self.turn.is_finite() && (-360.0..=360.0).contains(&self.turn)) {
            return Err(invalid(
                "turn",
                format!("{} degrees is not in [-360, 360]", self.turn),
            ));
        }
        if let Some(c) = &self.color {
            c.validate()?;
        }
        Ok(())
    }

    /// Depth of the wall behind the sheet, metres, with [`SynthOptions::background`]:
    /// [`WALL_DEPTH`], or [`WALL_GAP`] behind a farther sheet's nominal centre.
    pub fn wall_depth(&self) -> Option<f64> {
        self.background
            .then_some(WALL_DEPTH.max(self.distance + WALL_GAP))
    }

    /// The true surface of one frame seen from the options' view ([`SynthOptions::distance`],
    /// [`SynthOptions::turn`]): the motion's grid turned about the optical axis through
    /// `(0, 0, 1)` and moved along it. The defaults leave it as it is, bit for bit.
    fn viewed(&self, mut grid: Grid) -> Grid {
        if self.turn == 0.0 && self.distance == NOMINAL_DISTANCE {
            return grid;
        }
        let (sin, cos) = self.turn.to_radians().sin_cos();
        let shift = self.distance - NOMINAL_DISTANCE;
        for p in &mut grid.positions {
            let (x, y) = (p[0], p[1]);
            *p = [cos * x - sin * y, sin * x + cos * y, p[2] + shift];
        }
        grid
    }

    /// The default scene seen by a quarter-resolution sensor (160x120, same field of view), with
    /// `frames` frames: small sequences for tests and long runs.
    pub fn quarter_resolution(frames: usize) -> SynthOptions {
        SynthOptions {
            frames,
            camera: Intrinsics {
                width: 160,
                height: 120,
                fx: 131.25,
                fy: 131.25,
                cx: 79.5,
                cy: 59.5,
            },
            ..SynthOptions::default()
        }
    }
}

/// One generated frame. Images are row-major, `height` rows of `width` pixels.
#[derive(Debug, Clone, PartialEq)]
pub struct SynthFrame {
    /// Frame index, from 0.
    pub index: usize,
    /// Depth image, millimetres, 0 = no measurement; length `width * height`.
    pub depth: Vec<u16>,
    /// The sheet's mask as the capture sees it (noisy when `noise` is on), 0 or 255; length
    /// `width * height`.
    pub mask: Vec<u8>,
    /// The true silhouette: 255 where the sheet is the nearest surface on the pixel's ray, else 0;
    /// length `width * height`.
    pub silhouette: Vec<u8>,
    /// The true surface: the dense material grid, `truth_rows x truth_cols`, camera frame, metres.
    pub truth: Grid,
    /// The point cloud: valid depth pixels inside `mask`, back-projected, metres; shape (N, 3).
    pub points: Vec<[f64; 3]>,
    /// Per point: true on the outer contour of the true silhouette; length N.
    pub boundary: Vec<bool>,
    /// The registered colour image (with [`SynthOptions::color`]): RGB, row-major, length
    /// `3 * width * height`.
    pub color: Option<Vec<u8>>,
}

/// A generated sequence: camera, options and frames.
#[derive(Debug, Clone, PartialEq)]
pub struct SynthSequence {
    /// The motion.
    pub kind: SynthKind,
    /// The options it was generated with.
    pub options: SynthOptions,
    /// The camera.
    pub intrinsics: Intrinsics,
    /// Frames 0 to `options.frames - 1`.
    pub frames: Vec<SynthFrame>,
}

/// Generates a whole sequence (frames in parallel; the output does not depend on the order).
pub fn generate(kind: SynthKind, opts: &SynthOptions) -> Result<SynthSequence> {
    opts.validate()?;
    let frames = (0..opts.frames)
        .into_par_iter()
        .map(|k| build_frame(kind, opts, k))
        .collect();
    Ok(SynthSequence {
        kind,
        options: opts.clone(),
        intrinsics: opts.camera,
        frames,
    })
}

/// Generates frame `index` alone; identical to frame `index` of [`generate`]. `index` may exceed
/// `opts.frames`.
pub fn generate_frame(kind: SynthKind, opts: &SynthOptions, index: usize) -> Result<SynthFrame> {
    opts.validate()?;
    Ok(build_frame(kind, opts, index))
}

fn build_frame(kind: SynthKind, opts: &SynthOptions, index: usize) -> SynthFrame {
    let k = opts.camera;
    let surface = surface::SurfaceFrame::new(kind, index, opts.sheet_width, opts.sheet_height);
    let truth = opts.viewed(surface.grid(opts.truth_rows, opts.truth_cols));
    let wall = opts.wall_depth();
    let mut render = sensor::render(&truth, &k, wall);
    scene::add_objects(&mut render, &truth, &k, &opts.scene);
    let stream_seed = opts.seed ^ ((kind as u64) << 56);
    let mut scan = if opts.noise {
        let noise = sensor::Noise {
            depth_mm: opts.depth_noise_mm,
            step_mm: opts.depth_step_mm,
            edge_widening_px: opts.edge_widening_px,
        };
        sensor::noisy_scan(&render, &k, noise, stream_seed, index as u64)
    } else {
        sensor::exact_scan(&render)
    };
    let color = opts.color.map(|c| {
        let seed = opts.seed ^ ((kind as u64) << 56);
        color::color_image(
            &render,
            opts.sheet_width,
            opts.sheet_height,
            &c,
            seed,
            index,
        )
    });
    scan.mask = scene::scene_mask(scan.mask, &scan.silhouette, k.width, k.height, &opts.scene);
    let contour = mask::outer_contour(&scan.silhouette, k.width, k.height);
    let (points, boundary) = sensor::point_cloud(&scan.depth, &scan.mask, &contour, &k);
    let (points, boundary) = scene::scene_cloud(
        points,
        boundary,
        &scan.depth,
        &k,
        &opts.scene,
        stream_seed,
        index as u64,
    );
    SynthFrame {
        index,
        depth: scan.depth,
        mask: scan.mask,
        silhouette: scan.silhouette,
        truth,
        points,
        boundary,
        color,
    }
}

#[cfg(test)]
mod pinned_tests;

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn kinds_parse_and_name() {
        for k in SynthKind::ALL {
            assert_eq!(k.name().parse::<SynthKind>().unwrap(), k);
        }
        assert_eq!("Bend".parse::<SynthKind>().unwrap(), SynthKind::Bend);
        let e = "twist".parse::<SynthKind>().unwrap_err().to_string();
        assert!(
            e.contains("flat, bend, wave, curl, isowave, blanket") && e.contains("twist"),
            "{e}"
        );
    }

    #[test]
    fn options_validate() {
        assert!(SynthOptions::default().validate().is_ok());
        let bad = [
            SynthOptions {
                frames: 0,
                ..Default::default()
            },
            SynthOptions {
                camera: Intrinsics {
                    fx: -1.0,
                    ..SynthOptions::default().camera
                },
                ..Default::default()
            },
            SynthOptions {
                sheet_width: f64::NAN,
                ..Default::default()
            },
            SynthOptions {
                truth_rows: 1,
                ..Default::default()
            },
            SynthOptions {
                depth_noise_mm: -0.5,
                ..Default::default()
            },
            SynthOptions {
                camera: Intrinsics {
                    width: 0,
                    ..SynthOptions::default().camera
                },
                ..Default::default()
            },
            SynthOptions {
                distance: 0.1,
                ..Default::default()
            },
            SynthOptions {
                turn: f64::INFINITY,
                ..Default::default()
            },
        ];
        let fields = [
            "frames",
            "fx",
            "sheet-width",
            "truth-rows",
            "depth-noise-mm",
            "width",
            "distance",
            "turn",
        ];
        for (o, f) in bad.iter().zip(fields) {
            match o.validate() {
                Err(DrapeError::InvalidOption { field, .. }) => assert_eq!(field, f),
                other => panic!("expected InvalidOption for {f}, got {other:?}"),
            }
        }
    }

    #[test]
    fn the_view_turns_and_moves_the_truth() {
        let at = |distance: f64, turn: f64| {
            let opts = SynthOptions {
                frames: 1,
                noise: false,
                distance,
                turn,
                ..Default::default()
            };
            generate_frame(SynthKind::Bend, &opts, 5).unwrap()
        };
        let base = at(1.0, 0.0);
        let moved = at(1.6, 90.0);
        for (p, q) in base.truth.positions.iter().zip(&moved.truth.positions) {
            // A quarter turn about the optical axis: (x, y) -> (-y, x); then 0.6 m farther.
            let want = [-p[1], p[0], p[2] + 0.6];
            for d in 0..3 {
                assert!((q[d] - want[d]).abs() < 1e-12, "{q:?} against {want:?}");
            }
        }
        // The wall stays behind the farther sheet: every depth pixel off the sheet reads it.
        let wall = SynthOptions {
            distance: 1.6,
            ..Default::default()
        }
        .wall_depth()
        .unwrap();
        assert!((wall - 2.4).abs() < 1e-12, "{wall}");
        let mut off_sheet = moved
            .silhouette
            .iter()
            .zip(&moved.depth)
            .filter(|(s, _)| **s == 0);
        assert!(off_sheet.clone().count() > 100_000);
        assert!(off_sheet.all(|(_, &d)| d == 2400));
        // Stood on its short side, the sheet spans more rows than columns of the image.
        let extent = |f: &SynthFrame, axis: usize| {
            let (lo, hi) = f.points.iter().fold((f64::MAX, f64::MIN), |(lo, hi), p| {
                (lo.min(p[axis] / p[2]), hi.max(p[axis] / p[2]))
            });
            hi - lo
        };
        assert!(extent(&base, 0) > extent(&base, 1));
        assert!(extent(&moved, 1) > extent(&moved, 0));
    }

    #[test]
    fn generate_is_deterministic_and_frames_match() {
        let opts = SynthOptions {
            frames: 3,
            ..Default::default()
        };
        let a = generate(SynthKind::Wave, &opts).unwrap();
        let b = generate(SynthKind::Wave, &opts).unwrap();
        assert_eq!(a, b);
        assert_eq!(
            generate_frame(SynthKind::Wave, &opts, 2).unwrap(),
            a.frames[2]
        );
        let c = generate(
            SynthKind::Wave,
            &SynthOptions {
                seed: 2,
                ..opts.clone()
            },
        )
        .unwrap();
        assert_ne!(a.frames[1].depth, c.frames[1].depth);
        assert_eq!(a.frames[1].truth, c.frames[1].truth);
        for f in &a.frames {
            assert_eq!(f.points.len(), f.boundary.len());
            assert!(f.points.len() > 10_000, "{} points", f.points.len());
            assert!(f.boundary.iter().filter(|&&b| b).count() > 300);
        }
    }
}
