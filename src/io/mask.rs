//! Segmentation masks: which pixels of a depth image show the surface of interest.
//!
//! A mask is a PNG of the depth image's size; a pixel whose colour channels are not all zero marks
//! the surface (alpha is ignored). 8-bit grayscale is the expected format, but grayscale with
//! alpha, RGB, RGBA and their 16-bit variants are accepted too, since segmentation tools write
//! all of these. The mask is treated as coarse: the boundary extraction
//! (`crate::boundary::range`) tolerates masks that spill over onto the background.

use crate::error::{DrapeError, Result};
use crate::io::depth::{describe_color, dimensions_u32};
use image::{ColorType, DynamicImage, GrayImage, ImageFormat};
use std::io::Cursor;
use std::path::Path;

/// Decodes a mask PNG held in memory into one byte per pixel, row-major, shape (height, width):
/// 1 = surface of interest, 0 = not. Returns `(width, height, flags)`; the error is a message for
/// the user.
pub fn decode_mask_png(bytes: &[u8]) -> std::result::Result<(usize, usize, Vec<u8>), String> {
    let img = image::load_from_memory_with_format(bytes, ImageFormat::Png)
        .map_err(|e| format!("not a readable PNG: {e}"))?;
    let color = img.color();
    let (color_bytes, pixel_bytes) = match color {
        ColorType::L8 => (1, 1),
        ColorType::La8 => (1, 2),
        ColorType::Rgb8 => (3, 3),
        ColorType::Rgba8 => (3, 4),
        ColorType::L16 => (2, 2),
        ColorType::La16 => (2, 4),
        ColorType::Rgb16 => (6, 6),
        ColorType::Rgba16 => (6, 8),
        other => {
            return Err(format!(
                "mask PNG must be grayscale or RGB, found {}",
                describe_color(other)
            ))
        }
    };
    let (width, height) = (img.width() as usize, img.height() as usize);
    let raw = img.as_bytes();
    if raw.len() != width * height * pixel_bytes {
        return Err(format!(
            "mask pixel data does not fill its {width}x{height} size"
        ));
    }
    let flags = match pixel_bytes {
        // The common 8-bit grey mask: a plain loop over the bytes (it vectorises).
        1 => raw.iter().map(|&b| (b != 0) as u8).collect(),
        _ => raw
            .chunks_exact(pixel_bytes)
            .map(|px| px[..color_bytes].iter().any(|&b| b != 0) as u8)
            .collect(),
    };
    Ok((width, height, flags))
}

/// Reads the mask at `path` and checks it has the depth image's size (`width` x `height`
/// pixels). Returns one byte per pixel, row-major, length `width * height`: 1 = surface, 0 = not.
pub fn read_mask(path: &Path, width: usize, height: usize) -> Result<Vec<u8>> {
    let bytes = std::fs::read(path).map_err(|e| DrapeError::io(path, e))?;
    let (w, h, flags) = decode_mask_png(&bytes).map_err(|m| DrapeError::format(path, None, m))?;
    if w != width || h != height {
        return Err(DrapeError::format(
            path,
            None,
            format!("mask is {w}x{h} but the depth image is {width}x{height}"),
        ));
    }
    Ok(flags)
}

/// Writes `flags` (row-major, length `width * height`, non-zero = surface) as an 8-bit PNG
/// with values 0 and 255, atomically.
pub fn write_mask(path: &Path, width: usize, height: usize, flags: &[u8]) -> Result<()> {
    let (w, h) = dimensions_u32(width, height).map_err(|m| DrapeError::format(path, None, m))?;
    let data: Vec<u8> = flags
        .iter()
        .map(|&f| if f != 0 { 255 } else { 0 })
        .collect();
    let img = GrayImage::from_raw(w, h, data).ok_or_else(|| {
        DrapeError::format(
            path,
            None,
            format!(
                "{} mask values do not fill a {width}x{height} image",
                flags.len()
            ),
        )
    })?;
    let mut out = Cursor::new(Vec::new());
    DynamicImage::ImageLuma8(img)
        .write_to(&mut out, ImageFormat::Png)
        .map_err(|e| DrapeError::format(path, None, format!("PNG encoding failed: {e}")))?;
    crate::io::atomic::write_atomic(path, &out.into_inner())
}

#[cfg(test)]
mod tests {
    use super::*;
    use image::{Rgb, RgbImage, Rgba, RgbaImage};

    #[test]
    fn round_trip_and_size_check() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("m.png");
        let flags: Vec<u8> = (0..12).map(|i| (i % 3 == 0) as u8).collect();
        write_mask(&path, 4, 3, &flags).unwrap();
        assert_eq!(read_mask(&path, 4, 3).unwrap(), flags);
        let err = read_mask(&path, 640, 480).unwrap_err();
        let msg = err.to_string();
        assert!(matches!(err, DrapeError::Format { .. }));
        assert!(
            msg.contains("4x3") && msg.contains("640x480") && msg.contains("m.png"),
            "{msg}"
        );
        assert!(write_mask(&path, 5, 3, &flags).is_err());
    }

    #[test]
    fn colour_masks_use_any_channel_and_ignore_alpha() {
        let mut rgb = RgbImage::new(3, 1);
        rgb.put_pixel(1, 0, Rgb([0, 0, 1]));
        let mut bytes = Cursor::new(Vec::new());
        DynamicImage::ImageRgb8(rgb)
            .write_to(&mut bytes, ImageFormat::Png)
            .unwrap();
        let (w, h, f) = decode_mask_png(bytes.get_ref()).unwrap();
        assert_eq!((w, h, f), (3, 1, vec![0, 1, 0]));

        let mut rgba = RgbaImage::new(2, 1);
        rgba.put_pixel(0, 0, Rgba([0, 0, 0, 255]));
        rgba.put_pixel(1, 0, Rgba([9, 0, 0, 0]));
        let mut bytes = Cursor::new(Vec::new());
        DynamicImage::ImageRgba8(rgba)
            .write_to(&mut bytes, ImageFormat::Png)
            .unwrap();
        assert_eq!(decode_mask_png(bytes.get_ref()).unwrap().2, vec![0, 1]);
    }

    #[test]
    fn garbage_is_an_error() {
        assert!(decode_mask_png(b"\x89PNG\r\n\x1a\nnope").is_err());
        let dir = tempfile::tempdir().unwrap();
        assert!(matches!(
            read_mask(&dir.path().join("none.png"), 1, 1),
            Err(DrapeError::Io { .. })
        ));
    }
}
