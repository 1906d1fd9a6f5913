//! The live tracker: frames handed over in memory one at a time, as a camera SDK delivers them.
//!
//! [`Tracker`] turns each depth image (or point cloud) into a frame with the same function the
//! folder reader uses ([`crate::input`]), and fits it with the same step as a folder capture
//! (`capture::fit_loaded` over [`crate::fit::Tracker`]): fed the frames of a sequence folder, it
//! gives the meshes of `drape capture` on that folder. A depth image may come with its
//! registered colour image ([`Tracker::track_depth_with_color`]), which feeds the appearance
//! term as a folder's `SEQ/color/` does.

use crate::capture::fit_loaded;
use crate::error::{DrapeError, Result};
use crate::fit::{FrameResult, FrameSummary};
use crate::grid::Grid;
use crate::input::LoadedFrame;
use crate::input::{
    cloud_frame, color_frame, range_image_frame, unusable_message, unusable_reason,
};
use crate::io::color::ColorImage;
use crate::io::depth::DepthImage;
use crate::io::intrinsics::Intrinsics;
use crate::settings::Settings;
use std::time::Instant;

/// Fits a grid to frames handed over one at a time (see the module docs).
///
/// ```
/// # fn main() -> drape::Result<()> {
/// use drape::{Intrinsics, Settings, Tracker};
/// let camera = Intrinsics { width: 64, height: 48, fx: 60.0, fy: 60.0, cx: 31.5, cy: 23.5 };
/// let mut settings = Settings::default();
/// settings.set("grid", serde_json::json!([5, 7]))?;
/// settings.set("stride", serde_json::json!(1))?;
/// let mut tracker = Tracker::new(Some(camera), settings)?;
/// // A 30 x 20 px sheet at 1 m (depth in millimetres) in front of a wall at 2 m.
/// let depth: Vec<u16> = (0..64 * 48)
///     .map(|i| if (10..40).contains(&(i % 64)) && (14..34).contains(&(i / 64)) { 1000 } else { 2000 })
///     .collect();
/// let result = tracker.track_depth(&depth, None)?;
/// let mesh = result.grid.expect("fitted");
/// assert_eq!((mesh.rows, mesh.cols), (5, 7));
/// assert!(mesh.positions.iter().all(|p| (p[2] - 1.0).abs() < 0.01));
/// # Ok(())
/// # }
/// ```
#[derive(Debug)]
pub struct Tracker {
    fit: crate::fit::Tracker,
    settings: Settings,
    intrinsics: Option<Intrinsics>,
    next: usize,
    last: Option<FrameSummary>,
}

impl Tracker {
    /// A tracker for `settings` (validated here: the reading options, then the fitting options
    /// by the fit's own tracker). `intrinsics` is the camera, needed for depth
    /// images; point clouds need none.
    pub fn new(intrinsics: Option<Intrinsics>, settings: Settings) -> Result<Tracker> {
        settings.read.validate()?;
        Ok(Tracker {
            fit: crate::fit::Tracker::new(settings.fit)?,
            settings,
            intrinsics,
            next: 0,
            last: None,
        })
    }

    /// Fits the next frame from a depth image in raw units (`settings.read.depth_scale` per
    /// metre, 0 = no measurement), row-major `height x width` of the camera. `mask`, same
    /// shape, non-zero = surface of interest (used unless `no-mask` is set).
    ///
    /// A frame that cannot be fitted is not an error: the result is carried (or skipped) with
    /// the reason in its summary. Errors are for input that does not match the camera.
    pub fn track_depth(&mut self, depth: &[u16], mask: Option<&[u8]>) -> Result<FrameResult> {
        self.track_depth_with_color(depth, mask, None)
    }

    /// [`Tracker::track_depth`] with the frame's colour image, registered to the depth image
    /// (pixel (u, v) sees the same ray): row-major RGB, `3 * width * height` bytes, or grey,
    /// `width * height` bytes. It feeds the appearance term ([`crate::cost::appearance`]) as
    /// `SEQ/color/` does in a folder capture (unless `no-color` is set or `color-weight` is 0),
    /// so the same frames give the same meshes as `drape capture` on their folder.
    pub fn track_depth_with_color(
        &mut self,
        depth: &[u16],
        mask: Option<&[u8]>,
        color: Option<&[u8]>,
    ) -> Result<FrameResult> {
        let start = Instant::now();
        let (k, color) = self.depth_inputs(depth.len(), mask, color)?;
        let image = DepthImage {
            width: k.width,
            height: k.height,
            data: depth.to_vec(),
        };
        let read = self.settings.read;
        self.track_image(&image, mask, color, &read, start)
    }

    /// [`Tracker::track_depth`] for depths in metres (`NaN`, infinite or `<= 0` = no
    /// measurement). They are quantised to 16 bits at the finest scale that holds the frame's
    /// largest depth (65535 / max depth units per metre: 0.05 mm at 3 m), then go the same way.
    pub fn track_depth_metres<T: Copy + Into<f64>>(
        &mut self,
        depth: &[T],
        mask: Option<&[u8]>,
    ) -> Result<FrameResult> {
        self.track_depth_metres_with_color(depth, mask, None)
    }

    /// [`Tracker::track_depth_metres`] with the frame's registered colour image (as in
    /// [`Tracker::track_depth_with_color`]).
    pub fn track_depth_metres_with_color<T: Copy + Into<f64>>(
        &mut self,
        depth: &[T],
        mask: Option<&[u8]>,
        color: Option<&[u8]>,
    ) -> Result<FrameResult> {
        let start = Instant::now();
        let (k, color) = self.depth_inputs(depth.len(), mask, color)?;
        let valid = |z: f64| z.is_finite() && z > 0.0;
        let max = depth
            .iter()
            .map(|&z| z.into())
            .filter(|&z| valid(z))
            .fold(0.0, f64::max);
        let scale = if max > 0.0 { 65535.0 / max } else { 1000.0 };
        let data = depth
            .iter()
            .map(|&z| {
                let z: f64 = z.into();
                if valid(z) {
                    (z * scale).round().clamp(1.0, 65535.0) as u16
                } else {
                    0
                }
            })
            .collect();
        let image = DepthImage {
            width: k.width,
            height: k.height,
            data,
        };
        let mut read = self.settings.read;
        read.depth_scale = scale;
        self.track_image(&image, mask, color, &read, start)
    }

    /// Fits the next frame from a point cloud, shape (N, 3), in the units the settings assume
    /// (metres by default). `boundary`, one flag per point, marks the outer contour; without
    /// it, the contour is found (and outliers dropped) as for a PLY cloud without flags. Points
    /// with a NaN or infinite coordinate are dropped and counted (`non_finite_points`).
    pub fn track_points(
        &mut self,
        points: &[[f64; 3]],
        boundary: Option<&[bool]>,
    ) -> Result<FrameResult> {
        let start = Instant::now();
        if let Some(b) = boundary {
            if b.len() != points.len() {
                return Err(self.input(format!(
                    "{} boundary flags for {} points",
                    b.len(),
                    points.len()
                )));
            }
        }
        // Points with a NaN or infinite coordinate (a camera's invalid pixels) are dropped and
        // counted, as the PLY reader does.
        let non_finite = points
            .iter()
            .filter(|p| p.iter().any(|c| !c.is_finite()))
            .count();
        let read = self.settings.read;
        let (loaded, detail) = cloud_frame(
            points,
            boundary,
            &read,
            start.elapsed().as_secs_f64(),
            non_finite,
        );
        self.fit_next(loaded, &detail)
    }

    /// Frames handed over so far.
    pub fn frames(&self) -> usize {
        self.next
    }

    /// The last mesh fitted or carried.
    pub fn current(&self) -> Option<&Grid> {
        self.fit.current()
    }

    /// The last frame's summary.
    pub fn summary(&self) -> Option<&FrameSummary> {
        self.last.as_ref()
    }

    /// The settings in use.
    pub fn settings(&self) -> &Settings {
        &self.settings
    }

    /// The camera.
    pub fn intrinsics(&self) -> Option<&Intrinsics> {
        self.intrinsics.as_ref()
    }

    fn camera(&self) -> Result<Intrinsics> {
        self.intrinsics.ok_or_else(|| {
            self.input("depth images need the camera intrinsics (the tracker has none)".into())
        })
    }

    fn input(&self, message: String) -> DrapeError {
        DrapeError::Input {
            frame: self.next,
            message,
        }
    }

    /// The camera and the colour image of a depth frame of `depth_len` pixels, once the depth
    /// image, the mask and the colour image are checked against the camera.
    fn depth_inputs(
        &self,
        depth_len: usize,
        mask: Option<&[u8]>,
        color: Option<&[u8]>,
    ) -> Result<(Intrinsics, Option<ColorImage>)> {
        let k = self.camera()?;
        self.check_len("depth image", depth_len, k)?;
        if let Some(m) = mask {
            self.check_len("mask", m.len(), k)?;
        }
        Ok((k, self.color_image(color, k)?))
    }

    fn check_len(&self, what: &str, len: usize, k: Intrinsics) -> Result<()> {
        if len == k.width * k.height {
            return Ok(());
        }
        Err(self.input(format!(
            "the {what} has {len} pixels, the camera {}x{} = {}",
            k.width,
            k.height,
            k.width * k.height
        )))
    }

    /// The colour bytes as an image of the camera's size (RGB, or grey repeated), or `None`
    /// when none is given or colour is off (`no-color`, or a colour weight of 0).
    fn color_image(&self, color: Option<&[u8]>, k: Intrinsics) -> Result<Option<ColorImage>> {
        let Some(bytes) = color else { return Ok(None) };
        let n = k.width * k.height;
        let rgb = if bytes.len() == 3 * n {
            bytes.to_vec()
        } else if bytes.len() == n {
            bytes.iter().flat_map(|&l| [l; 3]).collect()
        } else {
            return Err(self.input(format!(
                "the colour image has {} bytes, the camera {}x{} needs {} (RGB) or {} (grey)",
                bytes.len(),
                k.width,
                k.height,
                3 * n,
                n
            )));
        };
        let on = self.settings.read.use_color && self.settings.fit.appearance.weight > 0.0;
        Ok(on.then_some(ColorImage {
            width: k.width,
            height: k.height,
            rgb,
        }))
    }

    fn track_image(
        &mut self,
        image: &DepthImage,
        mask: Option<&[u8]>,
        color: Option<ColorImage>,
        read: &crate::io::sequence::ReadOptions,
        start: Instant,
    ) -> Result<FrameResult> {
        let k = self.camera()?;
        let mask = mask.filter(|_| read.use_mask);
        let color = color.map(|c| color_frame(image, c, &k, read));
        let (loaded, detail) =
            range_image_frame(image, mask, &k, read, start.elapsed().as_secs_f64(), color);
        self.fit_next(loaded, &detail)
    }

    fn fit_next(&mut self, loaded: LoadedFrame, detail: &str) -> Result<FrameResult> {
        let k = self.next;
        let name = k.to_string();
        let mut loaded = loaded;
        loaded.unusable = unusable_reason(&loaded.frame, detail)
            .map(|reason| unusable_message(k, std::path::Path::new(""), &reason));
        let (mut result, _) = fit_loaded(&mut self.fit, k, &name, Ok(loaded), true)?;
        let times = &mut result.summary.times;
        times.total += times.read + times.boundary;
        self.next += 1;
        self.last = Some(result.summary.clone());
        Ok(result)
    }
}
