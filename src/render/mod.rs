//! Pictures of a capture: textured renders, wireframe overlays, contact sheets and GIFs.
//!
//! The paper's use of a capture (its figures 2-4, 7 and 8): any texture laid on the captured
//! surface and seen from the sensor or from a new viewpoint, a movie played on the deforming
//! sheet, and the grid projected over the input to check the capture by eye. Everything here
//! runs on the CPU: a grid mesh is a few hundred triangles.
//!
//! - [`camera`], [`view`]: the sensor's pinhole, orbit and look-at viewpoints.
//! - `raster`: triangle rasteriser (near-plane clipping, depth buffer, perspective-correct
//!   texture coordinates) into a `raster::GBuffer`.
//! - [`shade`], [`texture`]: vertex normals, Lambert-plus-ambient light, bilinear sampling.
//! - [`render()`]: the three together, with supersampling, into an RGB image.
//! - [`overlay`], [`sheet`], [`gif`]: the wireframe over the input, contact sheets, animations.
//! - [`folder`], [`glob`]: reading a capture folder, and image sequences for `--video`.
//!
//! ```
//! use drape::render::{camera::Camera, render, texture::Texture, RenderOptions};
//! use drape::io::intrinsics::Intrinsics;
//! let k = Intrinsics { width: 64, height: 48, fx: 60.0, fy: 60.0, cx: 31.5, cy: 23.5 };
//! let mut grid = drape::Grid::zeros(2, 2);
//! grid.positions = vec![[-0.2, -0.1, 1.0], [0.2, -0.1, 1.0], [-0.2, 0.1, 1.0], [0.2, 0.1, 1.0]];
//! let image = render(&grid, &Camera::sensor(&k), &Texture::checkerboard(64, 64, 2, 2),
//!                    &RenderOptions::default());
//! assert_eq!(image.dimensions(), (64, 48));
//! assert_ne!(image.get_pixel(32, 24).0, RenderOptions::default().background);
//! ```

pub mod atlas;
pub mod camera;
pub mod folder;
pub mod gif;
pub mod glob;
pub mod overlay;
pub(crate) mod raster;
pub mod shade;
pub mod sheet;
pub mod texture;
pub mod view;

use crate::error::{DrapeError, Result};
use crate::grid::Grid;
use camera::Camera;
use image::codecs::png::{CompressionType, FilterType, PngEncoder};
use image::{ImageEncoder, RgbImage};
use raster::{rasterise, MeshRef};
use shade::{vertex_normals, Lighting};
use std::path::Path;
use texture::Texture;

/// Default background colour, 8-bit RGB: dark grey.
pub const DEFAULT_BACKGROUND: [u8; 3] = [40, 40, 40];

/// How [`render()`] draws.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RenderOptions {
    /// Colour where no surface is, 8-bit RGB (default dark grey).
    pub background: [u8; 3],
    /// Sub-pixels per pixel along each axis, 1 to 4 (default 2: 2x2 samples, smooth edges).
    pub supersample: usize,
    /// Light and shading.
    pub lighting: Lighting,
    /// Surface closer to the camera than this is clipped away, data units (default 1 mm).
    pub near: f64,
    /// Turn the normals of [`shade::vertex_normals`] around, so that the other side of the
    /// sheet is its front (the dimmed back face is the other one). Default false; drape's
    /// command line sets it so that the front is the side the sensor sees in the first frame
    /// ([`shade::normals_face`]).
    pub flip_normals: bool,
}

impl Default for RenderOptions {
    fn default() -> Self {
        RenderOptions {
            background: DEFAULT_BACKGROUND,
            supersample: 2,
            lighting: Lighting::default(),
            near: raster::DEFAULT_NEAR,
            flip_normals: false,
        }
    }
}

impl RenderOptions {
    /// Checks every field; the error names the field.
    pub fn validate(&self) -> Result<()> {
        if !(1..=4).contains(&self.supersample) {
            return Err(DrapeError::InvalidOption {
                field: "supersample",
                message: format!("{} is not in 1..=4", self.supersample),
            });
        }
        if !(self.near.is_finite() && self.near > 0.0) {
            return Err(DrapeError::InvalidOption {
                field: "near",
                message: format!("{} must be a positive distance", self.near),
            });
        }
        Ok(())
    }
}

/// Renders `grid` (capture coordinates) with `texture` laid on it by its texture coordinates,
/// seen by `camera`: an RGB image of the camera's size. Both sides of the sheet are drawn.
/// Options out of range are clamped (see [`RenderOptions::validate`] to reject them instead).
pub fn render(
    grid: &Grid,
    camera: &Camera,
    texture: &Texture,
    options: &RenderOptions,
) -> RgbImage {
    let s = options.supersample.clamp(1, 4);
    let cam = camera.supersampled(s);
    let mut normals = vertex_normals(grid);
    if options.flip_normals {
        for n in &mut normals {
            *n = n.map(|x| -x);
        }
    }
    let uvs = grid.uvs();
    let faces = grid.faces();
    let mesh = MeshRef {
        positions: &grid.positions,
        normals: &normals,
        uvs: &uvs,
        faces: &faces,
    };
    let near = if options.near > 0.0 {
        options.near
    } else {
        raster::DEFAULT_NEAR
    };
    let buf = rasterise(&cam, mesh, near);
    let background = options.background.map(f64::from);
    let (w, h) = (camera.intrinsics.width, camera.intrinsics.height);
    let mut out = Vec::with_capacity(w * h * 3);
    let weight = 1.0 / (s * s) as f64;
    for y in 0..h {
        for x in 0..w {
            let first = (y * s) * buf.width + x * s;
            let any = (0..s).any(|sy| (0..s).any(|sx| buf.covered(first + sy * buf.width + sx)));
            if !any {
                out.extend_from_slice(&options.background);
                continue;
            }
            let mut sum = [0.0; 3];
            for sy in 0..s {
                for sx in 0..s {
                    let (px, py) = (x * s + sx, y * s + sy);
                    let i = py * buf.width + px;
                    let c = if buf.covered(i) {
                        let n = buf.normal[i].map(f64::from);
                        // Towards the eye: minus the pixel's ray (only its side matters).
                        let to_eye = [
                            (cam.intrinsics.cx - px as f64) / cam.intrinsics.fx,
                            (cam.intrinsics.cy - py as f64) / cam.intrinsics.fy,
                            -1.0,
                        ];
                        let light = options.lighting.intensity(n, to_eye);
                        let [u, v] = buf.uv[i];
                        texture.sample(u as f64, v as f64).map(|t| t * light)
                    } else {
                        background
                    };
                    for k in 0..3 {
                        sum[k] += c[k];
                    }
                }
            }
            out.extend(sum.map(|t| (t * weight + 0.5).clamp(0.0, 255.0) as u8));
        }
    }
    RgbImage::from_raw(w as u32, h as u32, out).expect("w * h RGB pixels")
}

/// Encodes an RGB image as PNG with fast compression (for frame sequences) and writes it
/// atomically to `path`.
pub fn write_png(path: &Path, image: &RgbImage) -> Result<()> {
    write_png_with(path, image, CompressionType::Fast)
}

/// [`write_png`] with zlib's default compression: about half the bytes on noisy images, 20
/// times slower (for single pictures such as contact sheets).
pub fn write_png_compact(path: &Path, image: &RgbImage) -> Result<()> {
    write_png_with(path, image, CompressionType::Default)
}

fn write_png_with(path: &Path, image: &RgbImage, level: CompressionType) -> Result<()> {
    let mut bytes = Vec::new();
    PngEncoder::new_with_quality(&mut bytes, level, FilterType::Adaptive)
        .write_image(
            image.as_raw(),
            image.width(),
            image.height(),
            image::ExtendedColorType::Rgb8,
        )
        .map_err(|e| DrapeError::io(path, std::io::Error::other(e)))?;
    crate::io::atomic::write_atomic(path, &bytes)
}

/// Parses a colour `R,G,B` (three integers in 0..=255) for the option `field`.
pub fn parse_rgb(s: &str, field: &'static str) -> Result<[u8; 3]> {
    let bad = || DrapeError::InvalidOption {
        field,
        message: format!("'{s}' is not R,G,B with three integers in 0..=255, e.g. 40,40,40"),
    };
    let parts: Vec<&str> = s.split(',').map(str::trim).collect();
    if parts.len() != 3 {
        return Err(bad());
    }
    let mut rgb = [0u8; 3];
    for (c, p) in rgb.iter_mut().zip(parts) {
        *c = p.parse::<u8>().map_err(|_| bad())?;
    }
    Ok(rgb)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn colours_parse() {
        assert_eq!(parse_rgb("1, 2,255", "background").unwrap(), [1, 2, 255]);
        for bad in ["1,2", "1,2,256", "a,b,c", "", "1,2,3,4"] {
            let e = parse_rgb(bad, "background").unwrap_err().to_string();
            assert!(e.contains("background"), "{e}");
        }
        let mut o = RenderOptions::default();
        assert!(o.validate().is_ok());
        o.supersample = 0;
        assert!(o.validate().is_err());
    }
}
