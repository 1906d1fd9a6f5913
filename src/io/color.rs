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
    /// The registered depth, metres, 0 = no measurement; length `width * height` of `image`
    /// (a frame read from a folder keeps only the rows down to its sheet,
    /// `input::color_rows`: `image.height` is then less than the camera's).
    pub depth: Vec<f32>,
    /// The camera of both images.
    pub intrinsics: crate::io::intrinsics::Intrinsics,
}

/// Decodes a colour PNG held in memory; the error is a message for the user.
pub fn decode_color_png(bytes: &[u8]) -> std::result::Result<ColorImage, String> {
    decode_color_png_rows(bytes, usize::MAX).map(|(img, _)| img)
}

/// Decodes the first `rows` rows of a colour PNG held in memory (all of them when it has
/// fewer) and returns them with the image's full width and height. A PNG's rows can only be
/// inflated in order, so stopping after the last row needed saves the rest's decoding (the
/// appearance term needs the rows down to the sheet, `input::color_rows`); damage in
/// the rows after them is then not seen.
///
/// 8-bit images (and palette or low-bit grey ones, expanded to 8 bits) that are not interlaced
/// are decoded row by row with the `png` crate (the decoder under `image`); the others through
/// `image` whole (16-bit ones scaled to 8 bits), then cut. Both give the same bytes (tested).
pub fn decode_color_png_rows(
    bytes: &[u8],
    rows: usize,
) -> std::result::Result<(ColorImage, [usize; 2]), String> {
    let unreadable = |e: &dyn std::fmt::Display| format!("not a readable PNG: {e}");
    if let Some(decoded) = decode_8bit_rows(bytes, rows).map_err(|e| unreadable(&e))? {
        return Ok(decoded);
    }
    let mut img = decode_with_image(bytes)?;
    let size = [img.width, img.height];
    img.height = img.height.min(rows);
    img.rgb.truncate(3 * img.width * img.height);
    Ok((img, size))
}

/// The `png` crate's row-by-row decoding to RGB bytes of the first `rows` rows of an image
/// with 8-bit samples after expansion, with the full size; `None` for a 16-bit or interlaced
/// image (whose rows do not come in order).
fn decode_8bit_rows(
    bytes: &[u8],
    rows: usize,
) -> std::result::Result<Option<(ColorImage, [usize; 2])>, png::DecodingError> {
    let mut decoder = png::Decoder::new(std::io::Cursor::new(bytes));
    decoder.set_transformations(png::Transformations::EXPAND);
    let mut reader = decoder.read_info()?;
    let (color, depth) = reader.output_color_type();
    let (width, full_height) = (reader.info().width as usize, reader.info().height as usize);
    if depth != png::BitDepth::Eight || reader.info().interlaced {
        return Ok(None);
    }
    let channels = color.samples();
    let height = full_height.min(rows);
    let mut rgb = Vec::with_capacity(3 * width * height);
    for _ in 0..height {
        let Some(row) = reader.next_row()? else {
            break;
        };
        let row = row.data();
        if row.len() < channels * width {
            break;
        }
        let row = &row[..channels * width];
        match channels {
            3 => rgb.extend_from_slice(row),
            4 => row
                .chunks_exact(4)
                .for_each(|p| rgb.extend_from_slice(&p[..3])),
            _ => row
                .chunks_exact(channels)
                .for_each(|p| rgb.extend_from_slice(&[p[0]; 3])),
        }
    }
    if rgb.len() != 3 * width * height {
        return Err(png::DecodingError::IoError(std::io::Error::new(
            std::io::ErrorKind::UnexpectedEof,
            "fewer rows than its height",
        )));
    }
    Ok(Some((
        ColorImage { width, height, rgb },
        [width, full_height],
    )))
}

/// Decoding through `image` (16-bit images, scaled to 8 bits).
fn decode_with_image(bytes: &[u8]) -> std::result::Result<ColorImage, String> {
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
    read_color_rows(path, width, height, height)
}

/// [`read_color`] for the first `rows` rows only ([`decode_color_png_rows`]): the image's
/// `height` is then `rows` (at most the full height, which is checked).
pub fn read_color_rows(
    path: &Path,
    width: usize,
    height: usize,
    rows: usize,
) -> Result<ColorImage> {
    let bytes = std::fs::read(path).map_err(|e| DrapeError::io(path, e))?;
    let (img, [w, h]) =
        decode_color_png_rows(&bytes, rows).map_err(|m| DrapeError::format(path, None, m))?;
    if w != width || h != height {
        return Err(DrapeError::format(
            path,
            None,
            format!("colour image is {w}x{h} but the depth image is {width}x{height}"),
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

    /// `c` as a 16-bit image (each level times 257), which goes through `image`.
    fn whole_16(c: &ColorImage) -> image::ImageBuffer<image::Rgb<u16>, Vec<u16>> {
        image::ImageBuffer::from_fn(c.width as u32, c.height as u32, |u, v| {
            let p = 3 * (v as usize * c.width + u as usize);
            image::Rgb([0, 1, 2].map(|d| c.rgb[p + d] as u16 * 257))
        })
    }

    #[test]
    fn the_row_decoder_gives_the_bytes_image_gives() {
        use image::{DynamicImage, GrayAlphaImage, Rgb, RgbaImage};
        let rgb = RgbImage::from_fn(7, 5, |u, v| {
            Rgb([u as u8 * 30, v as u8 * 40, 7 * (u + v) as u8])
        });
        let rgba = RgbaImage::from_fn(7, 5, |u, v| image::Rgba([u as u8 * 9, 200, v as u8, 13]));
        let grey = GrayImage::from_fn(7, 5, |u, v| image::Luma([(u * 11 + v * 17) as u8]));
        let grey_alpha = GrayAlphaImage::from_fn(7, 5, |u, v| image::LumaA([(u * v) as u8, 99]));
        let wide = image::ImageBuffer::<image::Rgb<u16>, _>::from_fn(7, 5, |u, v| {
            image::Rgb([u as u16 * 9000, v as u16 * 13000, 65535])
        });
        for img in [
            DynamicImage::from(rgb),
            rgba.into(),
            grey.into(),
            grey_alpha.into(),
            wide.into(),
        ] {
            let bytes = png(img);
            let fast = decode_color_png(&bytes).unwrap();
            assert_eq!(fast, decode_with_image(&bytes).unwrap());
            assert_eq!((fast.width, fast.height, fast.rgb.len()), (7, 5, 105));
        }
        // The first rows only: the same bytes as the whole image's first rows, the full size.
        let tall = RgbImage::from_fn(6, 40, |u, v| Rgb([u as u8, v as u8 * 5, 9]));
        let whole = decode_color_png(&png(tall.clone().into())).unwrap();
        for bytes in [png(tall.into()), png(DynamicImage::from(whole_16(&whole)))] {
            let (top, size) = decode_color_png_rows(&bytes, 13).unwrap();
            assert_eq!(size, [6, 40]);
            assert_eq!((top.width, top.height), (6, 13));
            assert_eq!(top.rgb[..], whole.rgb[..3 * 6 * 13]);
            assert_eq!(decode_color_png_rows(&bytes, 99).unwrap().0, whole);
        }
        // A palette image (indexed colour) is expanded to its colours.
        let mut encoded = Vec::new();
        {
            let mut e = png::Encoder::new(&mut encoded, 2, 1);
            e.set_color(png::ColorType::Indexed);
            e.set_depth(png::BitDepth::Eight);
            e.set_palette(vec![10, 20, 30, 40, 50, 60]);
            e.write_header().unwrap().write_image_data(&[1, 0]).unwrap();
        }
        let c = decode_color_png(&encoded).unwrap();
        assert_eq!(c.rgb, vec![40, 50, 60, 10, 20, 30]);
        assert_eq!(c, decode_with_image(&encoded).unwrap());
        // Truncated data is an error, not a panic.
        let bytes = png(DynamicImage::from(RgbImage::new(64, 64)));
        let e = decode_color_png(&bytes[..bytes.len() / 2]).unwrap_err();
        assert!(e.contains("not a readable PNG"), "{e}");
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
