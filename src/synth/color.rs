//! The simulated colour camera: an 8-bit RGB image registered to the depth image (same camera,
//! same pixels), showing a printed pattern on the sheet.
//!
//! The pattern is a function of the material point `(s, t)` (metres on the sheet at rest), so it
//! moves and stretches with the material: it is what shows tangential sliding. It is a print of
//! two octaves of value noise (cells of 16 and 6 mm) through a steep contrast curve, tinted by a
//! third octave (40 mm), with two **texture-less** regions of one flat colour: a disk of 3.5 cm
//! radius and a 3 cm wide band across the sheet. The wall behind the sheet shows a coarse grey
//! pattern fixed in the image. Then, per frame, in this order: a **gain and offset** that change
//! from frame to frame (exposure: `gain = 1 + gain_amplitude * sin(0.7 k + 0.3)`, `offset =
//! offset_amplitude * sin(0.45 k + 1)` levels), an optional Gaussian **blur** (`blur` pixels of
//! standard deviation), Gaussian **pixel noise** (`noise` levels of standard deviation per
//! channel), rounding to 8 bits. Each pixel shows the material point at its centre (no
//! supersampling) and no shading.

use super::rng::Rng;
use super::sensor::Render;
use serde::{Deserialize, Serialize};

/// The colour image's random stream (see `sensor`'s streams 1-5).
const STREAM_COLOR: u64 = 6;

/// Centre and radius of the texture-less disk, metres on the sheet.
const PLAIN_DISK: ([f64; 2], f64) = ([0.235, 0.085], 0.035);
/// The texture-less band across the sheet: `s` in this range, metres.
const PLAIN_BAND: [f64; 2] = [0.085, 0.115];
/// The flat colour of the texture-less regions, 8-bit RGB levels.
const PLAIN_COLOR: [f64; 3] = [170.0, 150.0, 120.0];

/// Settings of the colour images.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct ColorOptions {
    /// Standard deviation of the pixel noise, 8-bit levels per channel (default 2).
    pub noise: f64,
    /// Standard deviation of the Gaussian blur, pixels (default 0: none).
    pub blur: f64,
    /// Amplitude of the per-frame gain change (default 0.2: gain between 0.8 and 1.2).
    pub gain_amplitude: f64,
    /// Amplitude of the per-frame offset change, 8-bit levels (default 12).
    pub offset_amplitude: f64,
}

impl Default for ColorOptions {
    fn default() -> Self {
        ColorOptions {
            noise: 2.0,
            blur: 0.0,
            gain_amplitude: 0.2,
            offset_amplitude: 12.0,
        }
    }
}

impl ColorOptions {
    /// Checks every field; the error names the field (as on the command line).
    pub fn validate(&self) -> crate::Result<()> {
        for (field, v, hi) in [
            ("color-noise", self.noise, 100.0),
            ("color-blur", self.blur, 20.0),
            ("color-gain", self.gain_amplitude, 0.9),
            ("color-offset", self.offset_amplitude, 100.0),
        ] {
            if !(v.is_finite() && (0.0..=hi).contains(&v)) {
                return Err(crate::DrapeError::InvalidOption {
                    field,
                    message: format!("{v} is not in [0, {hi}]"),
                });
            }
        }
        Ok(())
    }

    /// The gain and offset (levels) of frame `k`.
    pub fn exposure(&self, k: usize) -> (f64, f64) {
        let k = k as f64;
        (
            1.0 + self.gain_amplitude * (0.7 * k + 0.3).sin(),
            self.offset_amplitude * (0.45 * k + 1.0).sin(),
        )
    }
}

/// A hash of a lattice point to [0, 1).
fn lattice(i: i64, j: i64, octave: u64) -> f64 {
    let mut z = (i as u64).wrapping_mul(0x9E37_79B9_7F4A_7C15)
        ^ (j as u64).wrapping_mul(0xC2B2_AE3D_27D4_EB4F)
        ^ octave.wrapping_mul(0x1656_67B1_9E37_79F9);
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^= z >> 31;
    (z >> 11) as f64 / (1u64 << 53) as f64
}

/// Smooth value noise in [0, 1] at `(x, y)` in units of the lattice cell.
fn value_noise(x: f64, y: f64, octave: u64) -> f64 {
    let (i, j) = (x.floor(), y.floor());
    let (fx, fy) = (x - i, y - j);
    let s = |f: f64| f * f * (3.0 - 2.0 * f);
    let (sx, sy) = (s(fx), s(fy));
    let (i, j) = (i as i64, j as i64);
    let a = lattice(i, j, octave);
    let b = lattice(i + 1, j, octave);
    let c = lattice(i, j + 1, octave);
    let d = lattice(i + 1, j + 1, octave);
    let top = a + (b - a) * sx;
    let bottom = c + (d - c) * sx;
    top + (bottom - top) * sy
}

/// The printed pattern at material point `(s, t)` (metres), 8-bit RGB levels before exposure.
pub fn pattern(s: f64, t: f64) -> [f64; 3] {
    let (c, r) = PLAIN_DISK;
    let in_disk = (s - c[0]).powi(2) + (t - c[1]).powi(2) < r * r;
    if in_disk || (PLAIN_BAND[0]..PLAIN_BAND[1]).contains(&s) {
        return PLAIN_COLOR;
    }
    let n =
        0.65 * value_noise(s / 0.016, t / 0.016, 1) + 0.35 * value_noise(s / 0.006, t / 0.006, 2);
    let ink = 1.0 / (1.0 + (-(n - 0.5) * 14.0).exp());
    let tint = value_noise(s / 0.04, t / 0.04, 3);
    let lum = 35.0 + 190.0 * ink;
    [
        lum * (0.8 + 0.3 * tint),
        lum * (0.95 - 0.1 * tint),
        lum * (1.05 - 0.3 * tint),
    ]
}

/// The wall's pattern at pixel `(u, v)`, fixed in the image.
fn wall(u: f64, v: f64) -> [f64; 3] {
    let g = 60.0 + 50.0 * value_noise(u / 24.0, v / 24.0, 7);
    [g, g, g * 1.05]
}

/// The colour image of frame `frame` seen through `render` of a sheet `width` x `height` metres:
/// RGB, row-major, 3 bytes per pixel, length `3 * render.width * render.height`. `seed` selects
/// the noise; the same arguments give the same image.
pub fn color_image(
    render: &Render,
    width: f64,
    height: f64,
    opts: &ColorOptions,
    seed: u64,
    frame: usize,
) -> Vec<u8> {
    let (w, h) = (render.width, render.height);
    let (gain, offset) = opts.exposure(frame);
    let mut img = vec![0.0f64; 3 * w * h];
    for v in 0..h {
        for u in 0..w {
            let i = v * w + u;
            let c = if render.sheet[i] {
                let [a, b] = render.uv[i];
                pattern(a * width, b * height)
            } else if render.depth[i] > 0.0 {
                wall(u as f64, v as f64)
            } else {
                [0.0; 3]
            };
            for d in 0..3 {
                img[3 * i + d] = gain * c[d] + offset;
            }
        }
    }
    if opts.blur > 0.0 {
        gaussian_blur_rgb(&mut img, w, h, opts.blur);
    }
    let mut rng = Rng::for_stream(seed, STREAM_COLOR, frame as u64);
    img.iter()
        .map(|&x| {
            let x = x + opts.noise * rng.gaussian();
            x.round().clamp(0.0, 255.0) as u8
        })
        .collect()
}

/// Blurs an interleaved RGB float image in place with a separable Gaussian of `sigma` pixels
/// (borders clamped).
fn gaussian_blur_rgb(img: &mut [f64], w: usize, h: usize, sigma: f64) {
    let radius = (3.0 * sigma).ceil() as isize;
    let kernel: Vec<f64> = (-radius..=radius)
        .map(|x| (-(x * x) as f64 / (2.0 * sigma * sigma)).exp())
        .collect();
    let total: f64 = kernel.iter().sum();
    let kernel: Vec<f64> = kernel.iter().map(|k| k / total).collect();
    let mut tmp = vec![0.0; img.len()];
    for v in 0..h {
        for u in 0..w {
            for d in 0..3 {
                let mut acc = 0.0;
                for (k, &kw) in kernel.iter().enumerate() {
                    let x = (u as isize + k as isize - radius).clamp(0, w as isize - 1) as usize;
                    acc += kw * img[3 * (v * w + x) + d];
                }
                tmp[3 * (v * w + u) + d] = acc;
            }
        }
    }
    for v in 0..h {
        for u in 0..w {
            for d in 0..3 {
                let mut acc = 0.0;
                for (k, &kw) in kernel.iter().enumerate() {
                    let y = (v as isize + k as isize - radius).clamp(0, h as isize - 1) as usize;
                    acc += kw * tmp[3 * (y * w + u) + d];
                }
                img[3 * (v * w + u) + d] = acc;
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn pattern_has_texture_and_plain_regions() {
        // The plain disk is one colour; elsewhere neighbouring points 3 mm apart differ.
        let c = PLAIN_DISK.0;
        assert_eq!(pattern(c[0], c[1]), pattern(c[0] + 0.02, c[1] - 0.01));
        let mut differ = 0;
        let mut total = 0;
        for i in 0..40 {
            for j in 0..30 {
                let (s, t) = (0.15 + 0.004 * i as f64, 0.01 + 0.0025 * j as f64);
                if s > 0.19 {
                    continue;
                }
                total += 1;
                let (a, b) = (pattern(s, t), pattern(s + 0.003, t));
                differ += ((a[0] - b[0]).abs() > 5.0) as usize;
            }
        }
        assert!(differ * 3 > total, "{differ} of {total} pairs differ");
    }

    #[test]
    fn exposure_changes_per_frame_and_blur_keeps_the_mean() {
        let o = ColorOptions::default();
        assert_ne!(o.exposure(0), o.exposure(1));
        let (w, h) = (20, 10);
        let mut img: Vec<f64> = (0..3 * w * h).map(|i| ((i * 37) % 255) as f64).collect();
        let mean = img.iter().sum::<f64>() / img.len() as f64;
        gaussian_blur_rgb(&mut img, w, h, 1.5);
        let after = img.iter().sum::<f64>() / img.len() as f64;
        assert!((mean - after).abs() < 3.0, "{mean} {after}");
        assert!(ColorOptions { noise: -1.0, ..o }.validate().is_err());
    }
}
