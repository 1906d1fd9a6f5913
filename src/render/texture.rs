//! Textures: an RGB image sampled bilinearly at the grid's texture coordinates.
//!
//! Texture coordinates follow the grid ([`crate::Grid::uvs`]): `u = c/(C-1)` runs along the
//! image's width from its left edge, `v = r/(R-1)` along its height from its top row (as in
//! glTF), so grid vertex (0, 0) takes the image's top-left corner. Coordinates outside [0, 1]
//! are clamped to the edge. [`Texture::checkerboard`] draws the built-in test texture.

use crate::error::{DrapeError, Result};
use image::RgbImage;
use std::path::Path;

/// An RGB texture, 8 bits per channel.
#[derive(Debug, Clone, PartialEq)]
pub struct Texture {
    image: RgbImage,
}

impl Texture {
    /// Wraps an image; errors for an empty one.
    pub fn from_image(image: RgbImage) -> Result<Texture> {
        if image.width() == 0 || image.height() == 0 {
            return Err(DrapeError::InvalidOption {
                field: "texture",
                message: "the texture image is empty".into(),
            });
        }
        Ok(Texture { image })
    }

    /// Reads a PNG or GIF image (any colour type; alpha is dropped). The error names the file.
    pub fn load(path: &Path) -> Result<Texture> {
        Ok(Texture {
            image: read_rgb(path)?,
        })
    }

    /// The image.
    pub fn image(&self) -> &RgbImage {
        &self.image
    }

    /// The built-in texture: a `width` x `height` checkerboard of `cells_x` x `cells_y` cells
    /// whose hue runs with the column and saturation with the row, light and dark cells
    /// alternating, with a white cell at the top-left (grid vertex (0, 0)) so that the
    /// orientation shows.
    pub fn checkerboard(width: u32, height: u32, cells_x: u32, cells_y: u32) -> Texture {
        let (w, h) = (width.max(1), height.max(1));
        let (cx, cy) = (cells_x.clamp(1, w), cells_y.clamp(1, h));
        let image = RgbImage::from_fn(w, h, |x, y| {
            let (i, j) = (x * cx / w, y * cy / h);
            if i == 0 && j == 0 {
                return image::Rgb([250, 250, 250]);
            }
            let hue = 360.0 * i as f64 / cx as f64;
            let saturation = 0.45 + 0.5 * j as f64 / (cy.max(2) - 1) as f64;
            let value = if (i + j) % 2 == 0 { 0.95 } else { 0.45 };
            image::Rgb(hsv_to_rgb(hue, saturation, value))
        });
        Texture { image }
    }

    /// The colour at texture coordinates `(u, v)`, bilinear between texel centres, channels in
    /// [0, 255].
    #[inline]
    pub fn sample(&self, u: f64, v: f64) -> [f64; 3] {
        let (w, h) = (self.image.width(), self.image.height());
        let x = (u.clamp(0.0, 1.0) * w as f64 - 0.5).clamp(0.0, (w - 1) as f64);
        let y = (v.clamp(0.0, 1.0) * h as f64 - 0.5).clamp(0.0, (h - 1) as f64);
        let (x0, y0) = (x.floor() as u32, y.floor() as u32);
        let (x1, y1) = ((x0 + 1).min(w - 1), (y0 + 1).min(h - 1));
        let (fx, fy) = (x - x0 as f64, y - y0 as f64);
        let px = |x, y| self.image.get_pixel(x, y).0.map(f64::from);
        let (a, b, c, d) = (px(x0, y0), px(x1, y0), px(x0, y1), px(x1, y1));
        std::array::from_fn(|k| {
            let top = a[k] + (b[k] - a[k]) * fx;
            let bottom = c[k] + (d[k] - c[k]) * fx;
            top + (bottom - top) * fy
        })
    }
}

/// Reads a PNG or GIF file as 8-bit RGB; the error names the file and says what is supported.
pub fn read_rgb(path: &Path) -> Result<RgbImage> {
    let bytes = std::fs::read(path).map_err(|e| DrapeError::io(path, e))?;
    let image = image::load_from_memory(&bytes).map_err(|e| {
        DrapeError::format(
            path,
            None,
            format!("not a readable image (PNG and GIF are supported): {e}"),
        )
    })?;
    if image.width() == 0 || image.height() == 0 {
        return Err(DrapeError::format(path, None, "the image is empty"));
    }
    Ok(image.to_rgb8())
}

/// HSV (hue in degrees, saturation and value in [0, 1]) to 8-bit RGB.
fn hsv_to_rgb(hue: f64, s: f64, v: f64) -> [u8; 3] {
    let h = hue.rem_euclid(360.0) / 60.0;
    let c = v * s;
    let x = c * (1.0 - (h % 2.0 - 1.0).abs());
    let (r, g, b) = match h as u32 {
        0 => (c, x, 0.0),
        1 => (x, c, 0.0),
        2 => (0.0, c, x),
        3 => (0.0, x, c),
        4 => (x, 0.0, c),
        _ => (c, 0.0, x),
    };
    let m = v - c;
    [r, g, b].map(|t| ((t + m) * 255.0).round().clamp(0.0, 255.0) as u8)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn bilinear_between_texel_centres() {
        let img = RgbImage::from_fn(2, 1, |x, _| image::Rgb([x as u8 * 200, 0, 0]));
        let t = Texture::from_image(img).unwrap();
        assert_eq!(t.sample(0.25, 0.5)[0], 0.0);
        assert_eq!(t.sample(0.75, 0.5)[0], 200.0);
        assert!((t.sample(0.5, 0.5)[0] - 100.0).abs() < 1e-9);
        assert_eq!(t.sample(-3.0, 7.0)[0], 0.0);
        assert_eq!(t.sample(1.0, 1.0)[0], 200.0);
    }

    #[test]
    fn checkerboard_marks_its_origin() {
        let t = Texture::checkerboard(80, 60, 8, 6);
        assert_eq!(t.image().get_pixel(2, 2).0, [250, 250, 250]);
        let (a, b) = (t.image().get_pixel(15, 2).0, t.image().get_pixel(25, 2).0);
        assert_ne!(a, b);
        assert!(Texture::from_image(RgbImage::new(0, 0)).is_err());
    }

    #[test]
    fn unreadable_files_are_errors() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("x.png");
        std::fs::write(&p, b"not an image").unwrap();
        let e = Texture::load(&p).unwrap_err().to_string();
        assert!(
            e.contains("x.png") && e.contains("not a readable image"),
            "{e}"
        );
        assert!(Texture::load(&dir.path().join("missing.png")).is_err());
    }
}
