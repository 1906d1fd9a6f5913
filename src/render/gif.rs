//! Animated GIFs of a rendered sequence, for a quick look in a browser or a README.
//!
//! Frames are scaled down to a width limit (default 320 px), quantised to a 256-colour palette
//! each, and looped forever. GIF delays are whole centiseconds, so the frame rate is rounded:
//! 25 fps is exact (4 cs), 30 fps plays at 33.3 fps (3 cs).

use super::sheet::fit_width;
use crate::error::{DrapeError, Result};
use image::codecs::gif::{GifEncoder, Repeat};
use image::{Delay, Frame, RgbImage};
use std::path::Path;

/// Widest GIF frame by default, pixels.
pub const DEFAULT_GIF_WIDTH: u32 = 320;

/// Speed of the colour quantiser, 1 (best, slowest) to 30; 10 is the usual compromise.
const QUANTISER_SPEED: i32 = 10;

/// Frame delay for `fps` frames per second, in centiseconds (at least 1).
pub fn delay_centiseconds(fps: f64) -> u32 {
    (100.0 / fps).round().clamp(1.0, 65535.0) as u32
}

/// Encodes `frames` as a looping GIF at `fps` frames per second, every frame scaled down to at
/// most `max_width` pixels wide. Errors: no frame, a frame rate that is not positive.
pub fn encode_gif(frames: &[RgbImage], fps: f64, max_width: u32) -> Result<Vec<u8>> {
    if frames.is_empty() {
        return Err(DrapeError::InvalidOption {
            field: "gif",
            message: "no frame to animate".into(),
        });
    }
    if !(fps.is_finite() && fps > 0.0) {
        return Err(DrapeError::InvalidOption {
            field: "fps",
            message: format!("{fps} must be a positive number of frames per second"),
        });
    }
    let delay = Delay::from_numer_denom_ms(delay_centiseconds(fps) * 10, 1);
    let mut bytes = Vec::new();
    {
        let mut encoder = GifEncoder::new_with_speed(&mut bytes, QUANTISER_SPEED);
        let to_error = |e: image::ImageError| DrapeError::InvalidOption {
            field: "gif",
            message: format!("GIF encoding failed: {e}"),
        };
        encoder.set_repeat(Repeat::Infinite).map_err(to_error)?;
        for f in frames {
            let small = fit_width(f, max_width.min(u16::MAX as u32));
            let rgba = image::DynamicImage::ImageRgb8(small).to_rgba8();
            encoder
                .encode_frame(Frame::from_parts(rgba, 0, 0, delay))
                .map_err(to_error)?;
        }
    }
    Ok(bytes)
}

/// [`encode_gif`], written atomically to `path`.
pub fn write_gif(path: &Path, frames: &[RgbImage], fps: f64, max_width: u32) -> Result<()> {
    let bytes = encode_gif(frames, fps, max_width)?;
    crate::io::atomic::write_atomic(path, &bytes)
}

#[cfg(test)]
mod tests {
    use super::*;
    use image::AnimationDecoder;

    #[test]
    fn decodes_with_its_frames_and_delay() {
        let frames: Vec<RgbImage> = (0..3)
            .map(|k| RgbImage::from_pixel(640, 480, image::Rgb([k * 100, 50, 0])))
            .collect();
        let bytes = encode_gif(&frames, 25.0, 320).unwrap();
        let dec = image::codecs::gif::GifDecoder::new(std::io::Cursor::new(bytes)).unwrap();
        let back = dec.into_frames().collect_frames().unwrap();
        assert_eq!(back.len(), 3);
        assert_eq!(back[0].buffer().dimensions(), (320, 240));
        assert_eq!(back[1].delay().numer_denom_ms(), (40, 1));
        assert_eq!(delay_centiseconds(30.0), 3);
        assert!(encode_gif(&[], 25.0, 320).is_err());
        assert!(encode_gif(&frames, 0.0, 320).is_err());
    }
}
