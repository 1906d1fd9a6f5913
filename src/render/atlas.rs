//! The sheet's own appearance as a texture: the registered colour images (`SEQ/color/`)
//! unwrapped into the grid's texture space (`u = c/(C-1)` along the image's width, `v =
//! r/(R-1)` down its height, as every texture drape lays on the sheet).
//!
//! Each texel's material point is placed on a captured mesh (bilinear in its grid cell), projected
//! into that frame's colour image and sampled bilinearly, where the depth image sees the mesh
//! there (within 2% of the depth: not hidden, not off the sheet). [`AtlasSource::First`] takes
//! the first captured frame only; [`AtlasSource::All`] averages every captured frame that sees
//! the texel (fills what one view misses, and averages the noise and exposure changes away).
//! Texels seen in no frame are **filled** from their filled neighbours, ring by ring.

use crate::error::{DrapeError, Result};
use crate::grid::Grid;
use crate::io::color::ColorFrame;
use crate::render::folder::CaptureFolder;
use image::RgbImage;

/// Which frames the atlas is taken from.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum AtlasSource {
    /// The first frame with a mesh.
    #[default]
    First,
    /// Every frame with a mesh, averaged.
    All,
}

/// An unwrapped atlas and how it was made.
#[derive(Debug, Clone)]
pub struct Atlas {
    /// The texture, `width x height` RGB.
    pub image: RgbImage,
    /// Frames that contributed.
    pub frames: usize,
    /// Share of texels seen in at least one frame (the rest were filled).
    pub seen_share: f64,
}

/// Relative depth tolerance of the visibility test.
const DEPTH_RATIO: f64 = 0.02;

/// Adds the colour of `frame` seen on `grid` to the per-texel sums.
fn accumulate(grid: &Grid, frame: &ColorFrame, w: usize, h: usize, sum: &mut [[f64; 4]]) {
    let k = &frame.intrinsics;
    let (iw, ih) = (frame.image.width, frame.image.height);
    let rgb = &frame.image.rgb;
    for ty in 0..h {
        let r = (ty as f64 + 0.5) / h as f64 * (grid.rows - 1) as f64;
        let r0 = (r.floor() as usize).min(grid.rows - 2);
        let fr = r - r0 as f64;
        for tx in 0..w {
            let c = (tx as f64 + 0.5) / w as f64 * (grid.cols - 1) as f64;
            let c0 = (c.floor() as usize).min(grid.cols - 2);
            let fc = c - c0 as f64;
            let mut p = [0.0; 3];
            for (rr, cc, wgt) in [
                (r0, c0, (1.0 - fr) * (1.0 - fc)),
                (r0, c0 + 1, (1.0 - fr) * fc),
                (r0 + 1, c0, fr * (1.0 - fc)),
                (r0 + 1, c0 + 1, fr * fc),
            ] {
                let q = grid.at(rr, cc);
                for d in 0..3 {
                    p[d] += wgt * q[d];
                }
            }
            let Some([u, v]) = k.project(p) else { continue };
            if !(u >= 0.0 && v >= 0.0 && u <= (iw - 1) as f64 && v <= (ih - 1) as f64) {
                continue;
            }
            let (nu, nv) = (u.round() as usize, v.round() as usize);
            let z = frame.depth[nv * iw + nu] as f64;
            if !(z > 0.0 && (z - p[2]).abs() <= DEPTH_RATIO * p[2]) {
                continue;
            }
            let (x0, y0) = (
                (u.floor() as usize).min(iw - 2),
                (v.floor() as usize).min(ih - 2),
            );
            let (fx, fy) = (u - x0 as f64, v - y0 as f64);
            let s = &mut sum[ty * w + tx];
            for d in 0..3 {
                let at = |x: usize, y: usize| rgb[3 * (y * iw + x) + d] as f64;
                let top = at(x0, y0) * (1.0 - fx) + at(x0 + 1, y0) * fx;
                let bottom = at(x0, y0 + 1) * (1.0 - fx) + at(x0 + 1, y0 + 1) * fx;
                s[d] += top * (1.0 - fy) + bottom * fy;
            }
            s[3] += 1.0;
        }
    }
}

/// Fills the texels without a count from their filled 8-neighbours, ring by ring.
fn fill_holes(sum: &mut [[f64; 4]], w: usize, h: usize) {
    loop {
        let mut next = Vec::new();
        for y in 0..h {
            for x in 0..w {
                if sum[y * w + x][3] > 0.0 {
                    continue;
                }
                let mut acc = [0.0; 3];
                let mut n = 0.0;
                for dy in -1i64..=1 {
                    for dx in -1i64..=1 {
                        let (xx, yy) = (x as i64 + dx, y as i64 + dy);
                        if xx < 0 || yy < 0 || xx >= w as i64 || yy >= h as i64 {
                            continue;
                        }
                        let s = sum[yy as usize * w + xx as usize];
                        if s[3] > 0.0 {
                            for d in 0..3 {
                                acc[d] += s[d] / s[3];
                            }
                            n += 1.0;
                        }
                    }
                }
                if n > 0.0 {
                    next.push((y * w + x, [acc[0] / n, acc[1] / n, acc[2] / n, 1.0]));
                }
            }
        }
        if next.is_empty() {
            return;
        }
        for (i, v) in next {
            sum[i] = v;
        }
    }
}

/// An atlas size for `grid`: `width` texels along its columns and as many down its rows as keep
/// the mesh's aspect (mean row length over mean column length).
pub fn atlas_size(grid: &Grid, width: usize) -> (usize, usize) {
    let len = |a: (usize, usize), b: (usize, usize)| {
        crate::grid::vec3::dist(grid.at(a.0, a.1), grid.at(b.0, b.1))
    };
    let rows: f64 = (0..grid.rows)
        .map(|r| (1..grid.cols).map(|c| len((r, c - 1), (r, c))).sum::<f64>())
        .sum::<f64>()
        / grid.rows as f64;
    let cols: f64 = (0..grid.cols)
        .map(|c| (1..grid.rows).map(|r| len((r - 1, c), (r, c))).sum::<f64>())
        .sum::<f64>()
        / grid.cols as f64;
    let h = if rows > 0.0 {
        (width as f64 * cols / rows).round()
    } else {
        width as f64
    };
    (width, (h as usize).clamp(2, 8 * width))
}

/// Unwraps the colour of the capture in `folder` into a `width x height` atlas. Errors when the
/// capture is not of range images, its sequence has no `color/` folder, or no frame sees the
/// sheet.
pub fn unwrap_color(
    folder: &CaptureFolder,
    source: AtlasSource,
    width: usize,
    height: usize,
) -> Result<Atlas> {
    let seq = folder.open_range_sequence()?;
    if seq.frames.iter().all(|f| f.color.is_none()) {
        return Err(DrapeError::Sequence {
            path: seq.root.join("color"),
            message: "no colour images: --texture-from-color needs SEQ/color/<stem>.png".into(),
        });
    }
    let mut sum = vec![[0.0f64; 4]; width * height];
    let mut frames = 0;
    for f in folder.with_mesh() {
        let grid = folder.read_mesh(f)?;
        let Ok(loaded) = seq.load(f.index) else {
            continue;
        };
        if loaded.unusable.is_some() {
            continue;
        }
        let Some(color) = loaded.color else { continue };
        accumulate(&grid, &color, width, height, &mut sum);
        frames += 1;
        if source == AtlasSource::First {
            break;
        }
    }
    let seen = sum.iter().filter(|s| s[3] > 0.0).count();
    if seen == 0 {
        return Err(DrapeError::Sequence {
            path: seq.root.join("color"),
            message: "no colour image sees the captured sheet".into(),
        });
    }
    fill_holes(&mut sum, width, height);
    let mut image = RgbImage::new(width as u32, height as u32);
    for (i, px) in image.pixels_mut().enumerate() {
        let s = sum[i];
        *px = image::Rgb([0, 1, 2].map(|d| (s[d] / s[3]).round().clamp(0.0, 255.0) as u8));
    }
    Ok(Atlas {
        image,
        frames,
        seen_share: seen as f64 / (width * height) as f64,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn holes_are_filled_from_their_neighbours() {
        let (w, h) = (5, 4);
        let mut sum = vec![[0.0; 4]; w * h];
        sum[0] = [20.0, 40.0, 60.0, 2.0];
        fill_holes(&mut sum, w, h);
        for s in &sum {
            assert!(s[3] > 0.0);
            assert_eq!([s[0] / s[3], s[1] / s[3], s[2] / s[3]], [10.0, 20.0, 30.0]);
        }
    }
}
