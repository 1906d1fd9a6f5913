//! From depth images and point clouds to frames: the one conversion that the folder reader
//! ([`crate::io::sequence::Sequence::load`]) and the live tracker ([`crate::Tracker`]) share.
//!
//! A depth image becomes a [`Frame`] by [`crate::boundary::range::range_frame`] (surface and
//! outer contour, back-projected to metres); a cloud keeps its boundary flags when it has them,
//! else [`crate::boundary::cloud::cloud_segmentation`] finds them. A frame with fewer than
//! [`MIN_POINTS`] points or no boundary point is unusable (see [`unusable_reason`]).
//!
//! [`Sequence::load`] is defined here, not in `io`: `io` reads and writes formats only, and this
//! stage, which turns files into frames, owns the boundary detection.

use crate::boundary::cloud::cloud_segmentation;
use crate::boundary::range::range_frame;
use crate::error::{DrapeError, Result};
use crate::frame::Frame;
use crate::io::depth::read_depth;
use crate::io::depth::DepthImage;
use crate::io::intrinsics::Intrinsics;
use crate::io::mask::read_mask;
use crate::io::ply::read_cloud;
use crate::io::sequence::{
    FrameSource, LayoutKind, LoadedFrame, ReadOptions, Sequence, MIN_POINTS,
};
use std::time::Instant;

/// Splits range image `depth` (raw units, `opts.depth_scale` per metre) into interior and
/// boundary points in metres. `mask`: row-major `width * height`, non-zero = surface of interest.
/// `read_seconds` is recorded as the frame's read time. Returns the frame and a short account
/// of the pixels found, for the message of an unusable frame.
pub fn range_image_frame(
    depth: &DepthImage,
    mask: Option<&[u8]>,
    k: &Intrinsics,
    opts: &ReadOptions,
    read_seconds: f64,
) -> (LoadedFrame, String) {
    let t = Instant::now();
    let seg = range_frame(depth, mask, k, opts);
    let boundary_seconds = t.elapsed().as_secs_f64();
    let detail = format!(
        "{} candidate pixels, {} surface pixels",
        seg.candidate_pixels, seg.surface_pixels
    );
    let loaded = LoadedFrame {
        frame: seg.frame,
        read_seconds,
        boundary_seconds,
        boundary_pixels: seg.boundary_pixels,
    };
    (loaded, detail)
}

/// Splits a cloud into interior and boundary points: by `boundary` (one flag per point) when
/// given, else by [`cloud_segmentation`], which also drops outliers.
pub fn cloud_frame(
    points: &[[f64; 3]],
    boundary: Option<&[bool]>,
    read_seconds: f64,
) -> (LoadedFrame, String) {
    let t = Instant::now();
    let mut frame = Frame::default();
    let detail = match boundary {
        Some(flags) => {
            for (p, &b) in points.iter().zip(flags) {
                if b {
                    frame.boundary.push(*p)
                } else {
                    frame.interior.push(*p)
                }
            }
            format!("{} points, boundary from the file", points.len())
        }
        None => {
            let seg = cloud_segmentation(points);
            for ((p, &keep), &b) in points.iter().zip(&seg.keep).zip(&seg.boundary) {
                match (keep, b) {
                    (true, true) => frame.boundary.push(*p),
                    (true, false) => frame.interior.push(*p),
                    _ => {}
                }
            }
            format!(
                "{} points read, {} outliers dropped",
                points.len(),
                points.len() - frame.len()
            )
        }
    };
    let loaded = LoadedFrame {
        frame,
        read_seconds,
        boundary_seconds: t.elapsed().as_secs_f64(),
        boundary_pixels: Vec::new(),
    };
    (loaded, detail)
}

/// Why `frame` cannot be fitted (fewer than [`MIN_POINTS`] points, or no boundary point), with
/// `detail` from the conversion; `None` when it can.
pub fn unusable_reason(frame: &Frame, detail: &str) -> Option<String> {
    if frame.len() < MIN_POINTS {
        return Some(format!(
            "only {} surface points, at least {MIN_POINTS} needed ({detail})",
            frame.len()
        ));
    }
    if frame.boundary.is_empty() {
        return Some(format!(
            "no boundary point: the surface's outer contour is not visible ({detail})"
        ));
    }
    None
}

impl Sequence {
    /// Reads frame `k` and finds its surface and boundary points.
    ///
    /// A file that cannot be read is a [`DrapeError::Io`] or [`DrapeError::Format`] naming the
    /// file and frame; a frame with fewer than [`MIN_POINTS`] points or no boundary point is
    /// [`DrapeError::Unusable`].
    pub fn load(&self, k: usize) -> Result<LoadedFrame> {
        let src = self.frames.get(k).ok_or_else(|| DrapeError::Sequence {
            path: self.root.clone(),
            message: format!("frame {k} out of range ({} frames)", self.frames.len()),
        })?;
        let start = Instant::now();
        let (loaded, detail) = match self.kind {
            LayoutKind::Range => self.load_range(src, start)?,
            LayoutKind::Clouds => load_cloud(src, start)?,
        };
        if let Some(message) = unusable_reason(&loaded.frame, &detail) {
            return Err(DrapeError::Unusable {
                path: src.path.clone(),
                frame: k,
                message,
            });
        }
        Ok(loaded)
    }

    fn load_range(&self, src: &FrameSource, start: Instant) -> Result<(LoadedFrame, String)> {
        let k = self
            .intrinsics
            .as_ref()
            .ok_or_else(|| DrapeError::Sequence {
                path: self.root.join("intrinsics.json"),
                message: "range images need the camera intrinsics".into(),
            })?;
        let depth = read_depth(&src.path, k).map_err(|e| with_frame(e, src.index))?;
        let mask = match &src.mask {
            Some(p) => Some(
                read_mask(p, depth.width, depth.height).map_err(|e| with_frame(e, src.index))?,
            ),
            None => None,
        };
        Ok(range_image_frame(
            &depth,
            mask.as_deref(),
            k,
            &self.options,
            start.elapsed().as_secs_f64(),
        ))
    }
}

fn load_cloud(src: &FrameSource, start: Instant) -> Result<(LoadedFrame, String)> {
    let cloud = read_cloud(&src.path).map_err(|e| with_frame(e, src.index))?;
    Ok(cloud_frame(
        &cloud.points,
        cloud.boundary.as_deref(),
        start.elapsed().as_secs_f64(),
    ))
}

/// Ties a format error to frame `k`.
fn with_frame(e: DrapeError, k: usize) -> DrapeError {
    match e {
        DrapeError::Format { path, message, .. } => DrapeError::Format {
            path,
            frame: Some(k),
            message,
        },
        other => other,
    }
}
