//! From depth images and point clouds to frames: the one conversion that the folder reader
//! ([`crate::io::sequence::Sequence::load`]) and the live tracker ([`crate::Tracker`]) share.
//!
//! A depth image becomes a [`Frame`] by [`crate::boundary::range::range_frame`] (surface and
//! outer contour, back-projected to metres); a cloud keeps its boundary flags when it has them,
//! else the sheet's 3D cluster is chosen ([`crate::boundary::cluster`]) and its outline found on
//! the surface ([`crate::boundary::surface_edge`]). A frame with fewer than
//! [`MIN_POINTS`] points or no boundary point is unusable (see [`unusable_reason`]).
//!
//! [`Sequence::load`] is defined here, not in `io`: `io` reads and writes formats only, and this
//! stage, which turns files into frames, owns the boundary detection.

use crate::boundary::cloud_noise;
use crate::boundary::cloud_occluder::cloud_occluders;
use crate::boundary::cluster::sheet_cluster;
use crate::boundary::depth_levels::{self, DepthLevels};
use crate::boundary::range::range_frame;
use crate::boundary::surface_edge::surface_edges;
use crate::error::{DrapeError, Result};
use crate::frame::{Frame, ObservedDepth};
use crate::io::color::{ColorFrame, ColorImage};
use crate::io::depth::read_depth;
use crate::io::depth::DepthImage;
use crate::io::intrinsics::Intrinsics;
use crate::io::mask::read_mask;
use crate::io::ply::read_cloud;
use crate::io::sequence::{FrameSource, LayoutKind, ReadOptions, Sequence, MIN_POINTS};
use std::sync::Arc;
use std::time::Instant;

/// One frame, read and split into interior and boundary points.
#[derive(Debug, Clone)]
pub struct LoadedFrame {
    /// The points: metres for range images, the file's units for clouds.
    pub frame: Frame,
    /// Time spent reading and decoding the files, seconds.
    pub read_seconds: f64,
    /// Time spent finding the surface and its boundary, seconds.
    pub boundary_seconds: f64,
    /// For range images, pixel `(u, v)` of each boundary point, same order as `frame.boundary`;
    /// empty for clouds.
    pub boundary_pixels: Vec<[u32; 2]>,
    /// Points of a cloud dropped because a coordinate was NaN or infinite.
    pub non_finite_points: usize,
    /// The registered colour image with its depth, for range images with `color/`.
    pub color: Option<crate::io::color::ColorFrame>,
    /// The region taken as the sheet (see [`crate::boundary::region`]); `None` for clouds whose
    /// file gives the boundary.
    pub region: Option<crate::boundary::region::Region>,
    /// Why the frame cannot be fitted (fewer than [`MIN_POINTS`] points, or no boundary point),
    /// naming the frame and its file: an outcome of reading, which the capture and the live
    /// tracker turn into a carried frame with this reason; `None` for a fittable frame.
    pub unusable: Option<String>,
}

/// Splits range image `depth` (raw units, `opts.depth_scale` per metre) into interior and
/// boundary points in metres. `mask`: row-major `width * height`, non-zero = surface of interest.
/// `read_seconds` is recorded as the frame's read time; `color` is the frame's registered colour
/// image, if any. Returns the frame and a short account of the pixels found, for the message of
/// an unusable frame.
pub fn range_image_frame(
    depth: &DepthImage,
    mask: Option<&[u8]>,
    k: &Intrinsics,
    opts: &ReadOptions,
    read_seconds: f64,
    color: Option<crate::io::color::ColorFrame>,
) -> (LoadedFrame, String) {
    let t = Instant::now();
    let mut seg = range_frame(depth, mask, k, opts);
    let observed = ObservedDepth::new(
        &depth.data,
        depth.width,
        depth.height,
        opts.depth_scale,
        k,
        seg.stride.max(1),
        crate::boundary::range::view_window(opts, depth.width, depth.height),
        seg.frame.all_points().copied(),
    );
    seg.frame.observed = Some(Arc::new(observed));
    seg.frame.noise = seg.region.as_ref().and_then(|r| r.delivered_noise());
    let mut color = color;
    if let Some(c) = color.as_mut() {
        keep_rows(c, color_rows(&seg.frame, k, depth.height));
    }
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
        non_finite_points: 0,
        color,
        region: seg.region,
        unusable: None,
    };
    (loaded, detail)
}

/// The colour image `image` registered to `depth` (raw units, `opts.depth_scale` per metre),
/// with that depth in metres: what the appearance term looks the sheet up in. `image` may hold
/// only the first rows of the camera's image ([`color_rows`]); the depth is then taken for the
/// same rows.
pub fn color_frame(
    depth: &DepthImage,
    image: ColorImage,
    k: &Intrinsics,
    opts: &ReadOptions,
) -> ColorFrame {
    let metres_per_unit = (1.0 / opts.depth_scale) as f32;
    let pixels = (image.width * image.height).min(depth.data.len());
    ColorFrame {
        image,
        depth: depth.data[..pixels]
            .iter()
            .map(|&d| d as f32 * metres_per_unit)
            .collect(),
        intrinsics: *k,
    }
}

/// Rows of slack kept in a frame's colour image below the lowest pixel of its sheet: more
/// than the appearance term's window around the mesh (8 pixels plus three smoothing widths, at
/// most 38) and the mesh's few pixels of offset from the data at the start of a fit.
pub const COLOR_ROWS_MARGIN: usize = 48;

/// How many rows of a frame's colour image the appearance term can need: those down to the
/// lowest pixel of the frame's sheet points (`frame`, camera `k`) plus [`COLOR_ROWS_MARGIN`],
/// at most `height`. The rows below are neither decoded nor kept (a PNG's rows can only be
/// decoded in order, so those above are).
pub fn color_rows(frame: &Frame, k: &Intrinsics, height: usize) -> usize {
    let lowest = frame
        .all_points()
        .filter_map(|&p| k.project(p))
        .map(|q| q[1].ceil())
        .fold(0.0f64, f64::max);
    ((lowest.max(0.0) as usize).saturating_add(COLOR_ROWS_MARGIN + 1)).min(height)
}

/// Keeps the first `rows` rows of `color` (image and depth).
fn keep_rows(color: &mut ColorFrame, rows: usize) {
    let w = color.image.width;
    color.image.height = color.image.height.min(rows);
    color.image.rgb.truncate(3 * w * color.image.height);
    color.depth.truncate(w * color.image.height);
}

/// Splits a cloud into interior and boundary points: points outside `opts`' depth range (or not
/// finite) are dropped; then by `boundary` (one flag per point) when given, else the sheet's
/// cluster is chosen ([`sheet_cluster`]) and its outline found on the surface
/// ([`surface_edges`]). `non_finite` is the count of points the reader already dropped.
pub fn cloud_frame(
    points: &[[f64; 3]],
    boundary: Option<&[bool]>,
    opts: &ReadOptions,
    read_seconds: f64,
    non_finite: usize,
) -> (LoadedFrame, String) {
    let t = Instant::now();
    let mut frame = Frame::default();
    let (near, far) = (
        opts.min_depth.unwrap_or(f64::NEG_INFINITY),
        opts.max_depth.unwrap_or(f64::INFINITY),
    );
    let in_range = |p: &[f64; 3]| p.iter().all(|c| c.is_finite()) && p[2] >= near && p[2] <= far;
    let mut region = None;
    let mut levels = DepthLevels::default();
    let detail = match boundary {
        Some(flags) => {
            for (p, &b) in points.iter().zip(flags).filter(|(p, _)| in_range(p)) {
                if b {
                    frame.boundary.push(*p)
                } else {
                    frame.interior.push(*p)
                }
            }
            frame.flagged_boundary = true;
            format!("{} points, boundary from the file", points.len())
        }
        None => {
            let kept: Vec<[f64; 3]> = points.iter().copied().filter(in_range).collect();
            let sheet: Vec<[f64; 3]> = match sheet_cluster(&kept, opts.jump_ratio) {
                Some((keep, r)) => {
                    region = Some(r);
                    kept.iter()
                        .zip(&keep)
                        .filter(|(_, &k)| k)
                        .map(|(p, _)| *p)
                        .collect()
                }
                None => kept,
            };
            levels = depth_levels::measure_cloud(&sheet);
            // Objects held against the sheet (a hand) leave it; the outline next to them is an
            // occlusion, not the sheet's edge.
            let (sheet, near_occluder) = match cloud_occluders(&sheet, opts.jump_ratio, levels) {
                Some(mut o) => {
                    if let Some(r) = region.as_mut() {
                        r.occluder = o.removed;
                        r.size -= o.removed;
                    }
                    frame.observed = Some(Arc::new(std::mem::take(&mut o.observed)));
                    let kept = |v: &[bool]| -> Vec<bool> {
                        v.iter()
                            .zip(&o.keep)
                            .filter(|(_, &k)| k)
                            .map(|(&x, _)| x)
                            .collect()
                    };
                    let points = sheet.iter().zip(&o.keep).filter(|(_, &k)| k);
                    (points.map(|(p, _)| *p).collect(), kept(&o.near_occluder))
                }
                None => {
                    let n = sheet.len();
                    (sheet, vec![false; n])
                }
            };
            let (flags, outline) = surface_edges(&sheet);
            let mut occlusion = 0;
            for (((p, &b), q), &near) in sheet.iter().zip(&flags).zip(&outline).zip(&near_occluder)
            {
                if b && !near {
                    frame.boundary.push(*q)
                } else {
                    occlusion += (b && near) as usize;
                    frame.interior.push(*p)
                }
            }
            if let Some(r) = region.as_mut() {
                r.contour = [frame.boundary.len(), occlusion, 0];
            }
            format!(
                "{} points read, {} outside the depth range or not on the sheet",
                points.len(),
                points.len() - frame.len()
            )
        }
    };
    if boundary.is_none() {
        // Only clouds whose sheet is chosen: they are in the sensor's frame already (the choice
        // sees them from the origin), and flagged clouds may be in any frame.
        average_cloud_noise(&mut frame, region.as_mut(), opts, levels);
        frame.noise = region.as_ref().and_then(|r| r.delivered_noise());
    }
    let loaded = LoadedFrame {
        frame,
        read_seconds,
        boundary_seconds: t.elapsed().as_secs_f64(),
        boundary_pixels: Vec::new(),
        non_finite_points: non_finite,
        color: None,
        region,
        unusable: None,
    };
    let detail = match non_finite {
        0 => detail,
        n => format!("{detail}, {n} non-finite points dropped"),
    };
    (loaded, detail)
}

/// Measures the depth noise on a cloud's sheet and, above the target (or its depth `levels`'
/// spacing above it, as on range images: [`depth_levels`]) and unless `--no-depth-smoothing`,
/// averages its points along their rays ([`cloud_noise`]); the noise, the levels' spacing and
/// the window go into `region` when there is one (the region's `smoothing_radius` is the range
/// images' window radius: 1 for 9 points, 2 for 25; 0 when nothing is averaged).
fn average_cloud_noise(
    frame: &mut Frame,
    region: Option<&mut crate::boundary::region::Region>,
    opts: &ReadOptions,
    levels: DepthLevels,
) {
    let sheet: Vec<[f64; 3]> = frame
        .interior
        .iter()
        .chain(&frame.boundary)
        .copied()
        .collect();
    let Some(windows) = cloud_noise::CloudWindows::new(&sheet, opts.jump_ratio) else {
        return;
    };
    let noise = cloud_noise::noise_estimate(&windows);
    let spacing = levels.typical_spacing();
    let window = cloud_noise::window_size(noise.max(spacing.unwrap_or(0.0)))
        .filter(|_| opts.depth_smoothing);
    if let Some(n) = window {
        cloud_noise::smooth(&windows, &mut frame.interior, &mut frame.boundary, n);
    }
    if let Some(r) = region {
        r.depth_noise = Some(noise);
        r.depth_levels = spacing;
        r.smoothing_radius = window.map_or(0, |n| ((n as f64).sqrt() as usize - 1) / 2);
    }
}

/// Why `frame` cannot be fitted (fewer than [`MIN_POINTS`] points, or no boundary point), with
/// `detail` from the conversion; `None` when it can.
pub(crate) fn unusable_reason(frame: &Frame, detail: &str) -> Option<String> {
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

/// The carried frame's reason: `frame K (PATH): REASON`.
pub(crate) fn unusable_message(k: usize, path: &std::path::Path, reason: &str) -> String {
    format!("frame {k} ({}): {reason}", path.display())
}

impl Sequence {
    /// Reads frame `k` and finds its surface and boundary points.
    ///
    /// A file that cannot be read is a [`DrapeError::Io`] or [`DrapeError::Format`] naming the
    /// file and frame; a frame with fewer than [`MIN_POINTS`] points or no boundary point is read
    /// all the same, with the reason in `LoadedFrame::unusable`.
    pub fn load(&self, k: usize) -> Result<LoadedFrame> {
        let src = self.frames.get(k).ok_or_else(|| DrapeError::Sequence {
            path: self.root.clone(),
            message: format!("frame {k} out of range ({} frames)", self.frames.len()),
        })?;
        let start = Instant::now();
        let (loaded, detail) = match self.kind {
            LayoutKind::Range => self.load_range(src, start)?,
            LayoutKind::Clouds => load_cloud(src, start, &self.options)?,
        };
        let mut loaded = loaded;
        loaded.unusable = unusable_reason(&loaded.frame, &detail)
            .map(|reason| unusable_message(k, &src.path, &reason));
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
        let (mut loaded, detail) = range_image_frame(
            &depth,
            mask.as_deref(),
            k,
            &self.options,
            start.elapsed().as_secs_f64(),
            None,
        );
        // The colour image after the sheet is found: only its rows down to the sheet are
        // decoded (`color_rows`); the time counts as reading.
        if let Some(p) = &src.color {
            let t = Instant::now();
            let rows = color_rows(&loaded.frame, k, depth.height);
            let image = crate::io::color::read_color_rows(p, depth.width, depth.height, rows)
                .map_err(|e| with_frame(e, src.index))?;
            loaded.color = Some(color_frame(&depth, image, k, &self.options));
            loaded.read_seconds += t.elapsed().as_secs_f64();
        }
        Ok((loaded, detail))
    }
}

fn load_cloud(
    src: &FrameSource,
    start: Instant,
    opts: &ReadOptions,
) -> Result<(LoadedFrame, String)> {
    let cloud = read_cloud(&src.path).map_err(|e| with_frame(e, src.index))?;
    Ok(cloud_frame(
        &cloud.points,
        cloud.boundary.as_deref(),
        opts,
        start.elapsed().as_secs_f64(),
        cloud.non_finite,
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

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn colour_rows_reach_below_the_sheet_by_the_margin() {
        let k = Intrinsics {
            width: 640,
            height: 480,
            fx: 500.0,
            fy: 500.0,
            cx: 319.5,
            cy: 239.5,
        };
        // The lowest point projects to row 239.5 + 500 * 0.1 / 1 = 289.5: rows 0..=290 and the
        // margin.
        let frame = Frame {
            flagged_boundary: false,
            noise: None,
            interior: vec![[0.0, 0.1, 1.0], [0.0, -0.2, 1.0]],
            boundary: vec![[0.05, 0.05, 2.0]],
            camera: None,
            observed: None,
        };
        assert_eq!(color_rows(&frame, &k, 480), 290 + COLOR_ROWS_MARGIN + 1);
        // Never more than the image.
        let low = Frame {
            interior: vec![[0.0, 0.4, 1.0]],
            ..frame.clone()
        };
        assert_eq!(color_rows(&low, &k, 480), 480);
        // A colour frame cut to those rows keeps its image and depth rows together.
        let depth = DepthImage {
            width: 4,
            height: 3,
            data: (0..12).map(|v| v * 1000).collect(),
        };
        let image = ColorImage {
            width: 4,
            height: 2,
            rgb: vec![7; 24],
        };
        let mut c = color_frame(&depth, image, &k, &ReadOptions::default());
        assert_eq!(c.depth.len(), 8, "the depth of the image's two rows");
        assert!(c
            .depth
            .iter()
            .enumerate()
            .all(|(i, &d)| (d - i as f32).abs() < 1e-5));
        keep_rows(&mut c, 1);
        assert_eq!(
            (c.image.height, c.image.rgb.len(), c.depth.len()),
            (1, 12, 4)
        );
    }
}
