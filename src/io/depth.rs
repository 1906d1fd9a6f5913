//! 16-bit depth PNGs, as written by Open3D, RealSense and Kinect tools.
//!
//! A depth image holds one unsigned 16-bit value per pixel; `value / depth_scale` is the depth in
//! metres along the optical axis (Open3D's default `depth_scale` is 1000: millimetres), and 0
//! means "no measurement". Only single-channel 16-bit PNGs are accepted: an 8-bit or colour PNG
//! is almost always a visualisation of the depth, not the depth itself, and is refused with a
//! message saying what was found.

use crate::error::{DrapeError, Result};
use crate::io::intrinsics::Intrinsics;
use image::{ColorType, DynamicImage, ImageBuffer, ImageFormat, Luma};
use std::io::Cursor;
use std::path::Path;

/// A depth image: `data` is row-major, shape (height, width), raw sensor units (0 = no data).
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct DepthImage {
    /// Width in pixels (number of columns, u).
    pub width: usize,
    /// Height in pixels (number of rows, v).
    pub height: usize,
    /// Raw depth values, `data[v * width + u]`, length `width * height`.
    pub data: Vec<u16>,
}

impl DepthImage {
    /// An image of the given size filled with 0 (no measurement).
    pub fn new(width: usize, height: usize) -> DepthImage {
        DepthImage {
            width,
            height,
            data: vec![0; width * height],
        }
    }

    /// The raw value at column `u`, row `v`; `None` outside the image.
    pub fn get(&self, u: usize, v: usize) -> Option<u16> {
        if u < self.width && v < self.height {
            self.data.get(v * self.width + u).copied()
        } else {
            None
        }
    }

    /// Decodes a 16-bit single-channel PNG held in memory. The error is a message for the user.
    pub fn decode_png(bytes: &[u8]) -> std::result::Result<DepthImage, String> {
        let img = image::load_from_memory_with_format(bytes, ImageFormat::Png)
            .map_err(|e| format!("not a readable PNG: {e}"))?;
        match img {
            DynamicImage::ImageLuma16(buf) => {
                let (width, height) = (buf.width() as usize, buf.height() as usize);
                Ok(DepthImage {
                    width,
                    height,
                    data: buf.into_raw(),
                })
            }
            other => Err(format!(
                "depth PNG must be 16-bit single-channel, found {}",
                describe_color(other.color())
            )),
        }
    }

    /// Reads a depth PNG from `path` (any size).
    pub fn read(path: &Path) -> Result<DepthImage> {
        let bytes = std::fs::read(path).map_err(|e| DrapeError::io(path, e))?;
        DepthImage::decode_png(&bytes).map_err(|m| DrapeError::format(path, None, m))
    }

    /// Encodes the image as a 16-bit grayscale PNG.
    pub fn encode_png(&self) -> std::result::Result<Vec<u8>, String> {
        let (w, h) = dimensions_u32(self.width, self.height)?;
        let buf: ImageBuffer<Luma<u16>, Vec<u16>> = ImageBuffer::from_raw(w, h, self.data.clone())
            .ok_or_else(|| {
                format!(
                    "{} depth values do not fill a {}x{} image",
                    self.data.len(),
                    self.width,
                    self.height
                )
            })?;
        let mut out = Cursor::new(Vec::new());
        DynamicImage::ImageLuma16(buf)
            .write_to(&mut out, ImageFormat::Png)
            .map_err(|e| format!("PNG encoding failed: {e}"))?;
        Ok(out.into_inner())
    }

    /// Writes the image to `path` as a 16-bit grayscale PNG, atomically.
    pub fn write(&self, path: &Path) -> Result<()> {
        let bytes = self
            .encode_png()
            .map_err(|m| DrapeError::format(path, None, m))?;
        crate::io::atomic::write_atomic(path, &bytes)
    }
}

/// Reads a depth PNG and checks that its size is the one of the camera `intrinsics`.
pub fn read_depth(path: &Path, intrinsics: &Intrinsics) -> Result<DepthImage> {
    let depth = DepthImage::read(path)?;
    if depth.width != intrinsics.width || depth.height != intrinsics.height {
        return Err(DrapeError::format(
            path,
            None,
            format!(
                "depth image is {}x{} but intrinsics.json says {}x{}",
                depth.width, depth.height, intrinsics.width, intrinsics.height
            ),
        ));
    }
    Ok(depth)
}

pub(crate) fn dimensions_u32(
    width: usize,
    height: usize,
) -> std::result::Result<(u32, u32), String> {
    match (u32::try_from(width), u32::try_from(height)) {
        (Ok(w), Ok(h)) if w > 0 && h > 0 => Ok((w, h)),
        _ => Err(format!("image size {width}x{height} cannot be written")),
    }
}

/// Words for a PNG's pixel format, for error messages.
pub(crate) fn describe_color(c: ColorType) -> &'static str {
    match c {
        ColorType::L8 => "8-bit grayscale",
        ColorType::La8 => "8-bit grayscale with alpha",
        ColorType::Rgb8 => "8-bit RGB",
        ColorType::Rgba8 => "8-bit RGBA",
        ColorType::L16 => "16-bit grayscale",
        ColorType::La16 => "16-bit grayscale with alpha",
        ColorType::Rgb16 => "16-bit RGB",
        ColorType::Rgba16 => "16-bit RGBA",
        ColorType::Rgb32F => "32-bit float RGB",
        ColorType::Rgba32F => "32-bit float RGBA",
        _ => "an unsupported pixel format",
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use image::{GrayImage, RgbImage};

    fn png_bytes(img: DynamicImage) -> Vec<u8> {
        let mut out = Cursor::new(Vec::new());
        img.write_to(&mut out, ImageFormat::Png).unwrap();
        out.into_inner()
    }

    #[test]
    fn round_trip_keeps_values() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("d.png");
        let mut d = DepthImage::new(7, 5);
        for (i, x) in d.data.iter_mut().enumerate() {
            *x = (i as u16).wrapping_mul(2749);
        }
        d.data[3] = u16::MAX;
        d.write(&path).unwrap();
        let back = DepthImage::read(&path).unwrap();
        assert_eq!(back, d);
        assert_eq!(back.get(3, 0), Some(u16::MAX));
        assert_eq!(back.get(7, 0), None);
    }

    #[test]
    fn size_must_match_intrinsics() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("d.png");
        DepthImage::new(8, 6).write(&path).unwrap();
        let k = Intrinsics {
            width: 8,
            height: 6,
            fx: 5.0,
            fy: 5.0,
            cx: 4.0,
            cy: 3.0,
        };
        assert!(read_depth(&path, &k).is_ok());
        let k2 = Intrinsics { width: 640, ..k };
        let msg = read_depth(&path, &k2).unwrap_err().to_string();
        assert!(msg.contains("8x6") && msg.contains("640x6"), "{msg}");
    }

    #[test]
    fn eight_bit_and_rgb_are_refused() {
        let gray = png_bytes(DynamicImage::ImageLuma8(GrayImage::new(4, 3)));
        let msg = DepthImage::decode_png(&gray).unwrap_err();
        assert!(msg.contains("8-bit grayscale"), "{msg}");
        let rgb = png_bytes(DynamicImage::ImageRgb8(RgbImage::new(4, 3)));
        let msg = DepthImage::decode_png(&rgb).unwrap_err();
        assert!(msg.contains("8-bit RGB"), "{msg}");
    }

    #[test]
    fn truncated_and_garbage_are_errors() {
        let d = DepthImage {
            width: 40,
            height: 30,
            data: (0..1200).map(|i| i as u16 * 37).collect(),
        };
        let bytes = d.encode_png().unwrap();
        for cut in [0, 8, 20, bytes.len() / 2, bytes.len() - 13] {
            assert!(DepthImage::decode_png(&bytes[..cut]).is_err(), "cut {cut}");
        }
        assert!(DepthImage::decode_png(b"this is not a png at all").is_err());
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("bad.png");
        std::fs::write(&path, b"garbage").unwrap();
        let err = DepthImage::read(&path).unwrap_err();
        assert!(matches!(err, DrapeError::Format { .. }));
        assert!(err.to_string().contains("bad.png"));
        let missing = DepthImage::read(&dir.path().join("none.png")).unwrap_err();
        assert!(matches!(missing, DrapeError::Io { .. }));
    }
}
