//! Colour images registered to the depth images: `SEQ/color/<stem>.png`, the same size as the
//! depth image of the same stem, pixel (u, v) seeing the same ray.
//!
//! 8-bit or 16-bit grey, grey with alpha, RGB or RGBA PNGs are read (alpha ignored, 16-bit
//! scaled to 8 bits). What the fit uses is the luminance (Rec. 601: 0.299 R + 0.587 G + 0.114 B)
//! in 8-bit levels as `f32`; the RGB bytes are kept for texture atlases.

use crate::error::{DrapeError, Result};
use crate::io::depth::describe_color;
use image::{ColorType, ImageFormat};
use std::path::Path;

/// A decoded colour image. Row-major, `height` rows of `width` pixels.
#[derive(Debug, Clone, PartialEq)]
pub struct ColorImage {
    /// Width, pixels.
    pub width: usize,
    /// Height, pixels.
    pub height: usize,
    /// RGB bytes, `rgb[3 * (v * width + u) + channel]`, length `3 * width * height` (grey
    /// images repeat their value in the three channels).
    pub rgb: Vec<u8>,
}

impl ColorImage {
    /// Luminance per pixel in 8-bit levels, length `width * height`.
    pub fn luminance(&self) -> Vec<f32> {
        self.rgb
            .chunks_exact(3)
            .map(|p| 0.299 * p[0] as f32 + 0.587 * p[1] as f32 + 0.114 * p[2] as f32)
            .collect()
    }
}

/// A frame's colour image with what is needed to look up the sheet in it: the depth image it is
/// registered to and the camera.
#[derive(Debug, Clone, PartialEq)]
pub struct ColorFrame {
    /// The colour image.
    pub image: ColorImage,
    /// The registered depth, metres, 0 = no measurement; length `width * height`.
    pub depth: Vec<f32>,
    /// The camera of both images.
    pub intrinsics: crate::io::intrinsics::Intrinsics,
}

/// Decodes a colour PNG held in memory; the error is a message for the user.
pub fn decode_color_png(bytes: &[u8]) -> std::result::Result<ColorImage, String> {
    let img = image::load_from_memory_with_format(bytes, ImageFormat::Png)
        .map_err(|e| format!("not a readable PNG: {e}"))?;
    match img.color() {
        ColorType::L8
        | ColorType::La8
        | ColorType::Rgb8
        | ColorType::Rgba8
        | ColorType::L16
        | ColorType::La16
        | ColorType::Rgb16
        | ColorType::Rgba16 => {}
        other => {
            return Err(format!(
                "colour PNG must be grey or RGB, found {}",
                describe_color(other)
            ))
        }
    }
    let (width, height) = (img.width() as usize, img.height() as usize);
    let rgb = img.into_rgb8().into_raw();
    if rgb.len() != 3 * width * height {
        return Err(format!(
            "colour pixel data does not fill its {width}x{height} size"
        ));
    }
    Ok(ColorImage { width, height, rgb })
}

/// Reads the colour image at `path` and checks it has the depth image's size (`width` x
/// `height` pixels); a mismatch is a format error naming the file.
pub fn read_color(path: &Path, width: usize, height: usize) -> Result<ColorImage> {
    let bytes = std::fs::read(path).map_err(|e| DrapeError::io(path, e))?;
    let img = decode_color_png(&bytes).map_err(|m| DrapeError::format(path, None, m))?;
    if img.width != width || img.height != height {
        return Err(DrapeError::format(
            path,
            None,
            format!(
                "colour image is {}x{} but the depth image is {width}x{height}",
                img.width, img.height
            ),
        ));
    }
    Ok(img)
}

#[cfg(test)]
mod tests {
    use super::*;
    use image::{GrayImage, RgbImage};
    use std::io::Cursor;

    fn png(img: image::DynamicImage) -> Vec<u8> {
        let mut bytes = Vec::new();
        img.write_to(&mut Cursor::new(&mut bytes), ImageFormat::Png)
            .unwrap();
        bytes
    }

    #[test]
    fn reads_rgb_and_grey_and_checks_the_size() {
        let dir = tempfile::tempdir().unwrap();
        let rgb = RgbImage::from_fn(4, 3, |u, v| image::Rgb([u as u8 * 10, v as u8 * 20, 200]));
        let p = dir.path().join("a.png");
        std::fs::write(&p, png(rgb.into())).unwrap();
        let c = read_color(&p, 4, 3).unwrap();
        assert_eq!(&c.rgb[3 * 5..3 * 6], &[10, 20, 200]);
        let l = c.luminance();
        assert!((l[5] - (0.299 * 10.0 + 0.587 * 20.0 + 0.114 * 200.0)).abs() < 1e-3);
        let grey = GrayImage::from_fn(4, 3, |u, _| image::Luma([u as u8 * 50]));
        std::fs::write(&p, png(grey.into())).unwrap();
        let c = read_color(&p, 4, 3).unwrap();
        assert_eq!(&c.rgb[3..6], &[50, 50, 50]);
        match read_color(&p, 5, 3) {
            Err(DrapeError::Format { path, message, .. }) => {
                assert!(path.ends_with("a.png"));
                assert!(
                    message.contains("4x3") && message.contains("5x3"),
                    "{message}"
                );
            }
            other => panic!("expected a size error, got {other:?}"),
        }
        std::fs::write(&p, b"not a png").unwrap();
        assert!(read_color(&p, 4, 3).is_err());
    }
}
