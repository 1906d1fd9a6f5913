//! The grid's wireframe projected over the input image, with the boundary points marked: how a
//! user checks a capture by eye (the paper's figure 7).
//!
//! The input image is `SEQ/color/<stem>.*` when the sequence has one for the frame (same size as
//! the depth images), else the depth image shown in grey: near is light, far is dark, scaled
//! between the 1st and 99th percentiles of the frame's valid depths (so a few outliers do not
//! flatten it), missing depth black. The grid lines (rows and columns, 1 px) are drawn in
//! [`WIREFRAME`], the boundary pixels E_D on top in [`BOUNDARY`].

use super::camera::Camera;
use super::texture::read_rgb;
use crate::error::{DrapeError, Result};
use crate::grid::Grid;
use crate::io::depth::DepthImage;
use crate::io::sequence::Sequence;
use image::{Rgb, RgbImage};
use std::path::PathBuf;

/// Colour of the grid lines: blue.
pub const WIREFRAME: [u8; 3] = [20, 120, 255];
/// Colour of the boundary points: orange-red.
pub const BOUNDARY: [u8; 3] = [255, 70, 0];

/// Closest camera depth at which grid lines are drawn, data units.
const NEAR: f64 = 1e-3;

/// A depth image in grey, near light (210) and far dark (50) between the 1st and 99th
/// percentiles of its non-zero values; 0 (no measurement) is black.
pub fn depth_to_grey(depth: &DepthImage) -> RgbImage {
    let mut valid: Vec<u16> = depth.data.iter().copied().filter(|&d| d > 0).collect();
    let (lo, hi) = if valid.is_empty() {
        (0.0, 1.0)
    } else {
        let n = valid.len();
        let lo = *valid.select_nth_unstable(n / 100).1 as f64;
        let hi = *valid.select_nth_unstable(n - 1 - n / 100).1 as f64;
        (lo, hi.max(lo + 1.0))
    };
    RgbImage::from_fn(depth.width as u32, depth.height as u32, |x, y| {
        let d = depth.data[y as usize * depth.width + x as usize];
        if d == 0 {
            return Rgb([0, 0, 0]);
        }
        let s = ((d as f64 - lo) / (hi - lo)).clamp(0.0, 1.0);
        let g = (210.0 - 160.0 * s).round() as u8;
        Rgb([g, g, g])
    })
}

/// The input image of frame `k` of a range sequence, as described in the module docs. Errors
/// name the file and the frame.
pub fn input_image(seq: &Sequence, k: usize) -> Result<RgbImage> {
    let src = seq.frames.get(k).ok_or_else(|| DrapeError::Sequence {
        path: seq.root.clone(),
        message: format!("frame {k} out of range ({} frames)", seq.frames.len()),
    })?;
    let with_frame = |e: DrapeError| match e {
        DrapeError::Format { path, message, .. } => DrapeError::Format {
            path,
            frame: Some(k),
            message,
        },
        other => other,
    };
    if let Some(path) = color_file(seq, &src.name) {
        let img = read_rgb(&path).map_err(with_frame)?;
        if let Some(cam) = &seq.intrinsics {
            if (img.width() as usize, img.height() as usize) != (cam.width, cam.height) {
                return Err(DrapeError::format(
                    &path,
                    Some(k),
                    format!(
                        "colour image is {}x{}, the depth images are {}x{}",
                        img.width(),
                        img.height(),
                        cam.width,
                        cam.height
                    ),
                ));
            }
        }
        return Ok(img);
    }
    Ok(depth_to_grey(
        &DepthImage::read(&src.path).map_err(with_frame)?,
    ))
}

/// `SEQ/color/<stem>.*`, the first in natural order, when there is one.
fn color_file(seq: &Sequence, stem: &str) -> Option<PathBuf> {
    let dir = seq.root.join("color");
    let mut found: Vec<PathBuf> = std::fs::read_dir(&dir)
        .ok()?
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.is_file() && p.file_stem().is_some_and(|s| s.to_string_lossy() == stem))
        .collect();
    crate::io::natural_sort::sort_paths(&mut found);
    found.into_iter().next()
}

/// Draws the grid lines (every row and column) of `grid` seen by `camera` in `colour`; the
/// parts of lines closer than 1 mm to the camera or outside the image are left out.
pub fn draw_wireframe(image: &mut RgbImage, grid: &Grid, camera: &Camera, colour: [u8; 3]) {
    let p: Vec<[f64; 3]> = grid
        .positions
        .iter()
        .map(|&q| camera.to_camera(q))
        .collect();
    for r in 0..grid.rows {
        for c in 0..grid.cols {
            let a = grid.index(r, c);
            if c + 1 < grid.cols {
                draw_segment(image, camera, p[a], p[grid.index(r, c + 1)], colour);
            }
            if r + 1 < grid.rows {
                draw_segment(image, camera, p[a], p[grid.index(r + 1, c)], colour);
            }
        }
    }
}

/// Paints each pixel `(u, v)` of `pixels` inside the image in `colour`.
pub fn draw_points(image: &mut RgbImage, pixels: &[[u32; 2]], colour: [u8; 3]) {
    for &[u, v] in pixels {
        if u < image.width() && v < image.height() {
            image.put_pixel(u, v, Rgb(colour));
        }
    }
}

/// The overlay of one frame: `input` (the camera's size) with the wireframe of `grid` (when the
/// frame has a mesh) and the boundary pixels on top.
pub fn overlay(
    mut input: RgbImage,
    grid: Option<&Grid>,
    camera: &Camera,
    boundary_pixels: &[[u32; 2]],
) -> RgbImage {
    if let Some(g) = grid {
        draw_wireframe(&mut input, g, camera, WIREFRAME);
    }
    draw_points(&mut input, boundary_pixels, BOUNDARY);
    input
}

/// A camera-frame segment: clipped to `z >= NEAR`, projected, clipped to the image, drawn 1 px.
fn draw_segment(image: &mut RgbImage, cam: &Camera, mut a: [f64; 3], mut b: [f64; 3], c: [u8; 3]) {
    if a[2] < NEAR && b[2] < NEAR {
        return;
    }
    let cut = |p: [f64; 3], q: [f64; 3]| {
        let s = (NEAR - p[2]) / (q[2] - p[2]);
        [p[0] + s * (q[0] - p[0]), p[1] + s * (q[1] - p[1]), NEAR]
    };
    if a[2] < NEAR {
        a = cut(a, b);
    } else if b[2] < NEAR {
        b = cut(b, a);
    }
    let (Some(pa), Some(pb)) = (cam.project(a), cam.project(b)) else {
        return;
    };
    let (w, h) = (image.width() as f64, image.height() as f64);
    let Some((pa, pb)) = clip_to_box(pa, pb, [0.0, 0.0], [w - 1.0, h - 1.0]) else {
        return;
    };
    let steps = (pb[0] - pa[0])
        .abs()
        .max((pb[1] - pa[1]).abs())
        .ceil()
        .max(1.0) as usize;
    for i in 0..=steps {
        let s = i as f64 / steps as f64;
        let (x, y) = (pa[0] + s * (pb[0] - pa[0]), pa[1] + s * (pb[1] - pa[1]));
        let (x, y) = (x.round(), y.round());
        if x >= 0.0 && y >= 0.0 && x < w && y < h {
            image.put_pixel(x as u32, y as u32, Rgb(c));
        }
    }
}

/// Liang-Barsky: the part of segment a-b inside the box [lo, hi], if any.
fn clip_to_box(
    a: [f64; 2],
    b: [f64; 2],
    lo: [f64; 2],
    hi: [f64; 2],
) -> Option<([f64; 2], [f64; 2])> {
    let d = [b[0] - a[0], b[1] - a[1]];
    let (mut t0, mut t1) = (0.0f64, 1.0f64);
    for k in 0..2 {
        for (p, q) in [(-d[k], a[k] - lo[k]), (d[k], hi[k] - a[k])] {
            if p == 0.0 {
                if q < 0.0 {
                    return None;
                }
            } else {
                let t = q / p;
                if p < 0.0 {
                    t0 = t0.max(t);
                } else {
                    t1 = t1.min(t);
                }
            }
        }
    }
    (t0 <= t1 && t0.is_finite() && t1.is_finite()).then(|| {
        let at = |t: f64| [a[0] + t * d[0], a[1] + t * d[1]];
        (at(t0), at(t1))
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn grey_depth_and_clipped_lines() {
        let mut d = DepthImage::new(4, 1);
        d.data = vec![0, 1000, 1500, 2000];
        let g = depth_to_grey(&d);
        let v: Vec<u8> = (0..4).map(|x| g.get_pixel(x, 0).0[0]).collect();
        assert_eq!(v[0], 0);
        assert!(v[1] > v[2] && v[2] > v[3] && v[3] > 0, "{v:?}");
        assert_eq!(
            clip_to_box([-10.0, 5.0], [20.0, 5.0], [0.0; 2], [9.0; 2])
                .unwrap()
                .0,
            [0.0, 5.0]
        );
        assert!(clip_to_box([-10.0, -5.0], [20.0, -5.0], [0.0; 2], [9.0; 2]).is_none());
        // A segment from behind the camera to far off-screen draws without panicking.
        let cam = Camera::look_at([0.0; 3], [0.0, 0.0, 1.0], (20, 10), 60.0).unwrap();
        let mut img = RgbImage::new(20, 10);
        draw_segment(
            &mut img,
            &cam,
            [0.0, 0.0, -1.0],
            [0.01, 0.0, 1.0],
            [255, 0, 0],
        );
        draw_segment(
            &mut img,
            &cam,
            [-1e9, 0.0, 1.0],
            [1e9, 0.0, 1.0],
            [255, 0, 0],
        );
        assert!((0..20)
            .all(|x| img.get_pixel(x, 5).0 == [255, 0, 0] || img.get_pixel(x, 4).0 == [255, 0, 0]));
    }
}
