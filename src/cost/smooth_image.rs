//! A colour frame's luminance smoothed over a window and sampled with the cubic B-spline
//! through its pixels (value and gradient): what the appearance term ([`super::appearance`])
//! reads its images through.

use crate::io::color::ColorFrame;

/// A luminance image (8-bit levels) smoothed over a rectangle of interest; outside it, nothing.
#[derive(Debug, Clone)]
pub struct SmoothImage {
    /// Full image width and height, pixels.
    pub size: [usize; 2],
    /// Top-left pixel of the stored window.
    pub origin: [usize; 2],
    /// Window width and height.
    pub window: [usize; 2],
    /// Window values, row-major.
    pub data: Vec<f32>,
}

impl SmoothImage {
    /// The luminance of `frame` inside `[x0, x1) x [y0, y1)` (clamped to the image), smoothed
    /// with a Gaussian of `sigma` pixels (borders of the window clamped).
    pub fn new(frame: &ColorFrame, bounds: [f64; 4], sigma: f64) -> SmoothImage {
        let (w, h) = (frame.image.width, frame.image.height);
        let clamp = |v: f64, n: usize| (v.max(0.0) as usize).min(n);
        let (x0, y0) = (clamp(bounds[0].floor(), w), clamp(bounds[1].floor(), h));
        let (x1, y1) = (clamp(bounds[2].ceil(), w), clamp(bounds[3].ceil(), h));
        let (ww, wh) = (x1.saturating_sub(x0), y1.saturating_sub(y0));
        let rgb = &frame.image.rgb;
        let mut data = vec![0f32; ww * wh];
        if ww > 0 {
            for (y, out) in data.chunks_exact_mut(ww).enumerate() {
                let row = &rgb[3 * ((y0 + y) * w + x0)..][..3 * ww];
                for (o, p) in out.iter_mut().zip(row.chunks_exact(3)) {
                    *o = 0.299 * p[0] as f32 + 0.587 * p[1] as f32 + 0.114 * p[2] as f32;
                }
            }
        }
        if sigma > 0.0 && ww > 0 && wh > 0 {
            blur(&mut data, ww, wh, sigma);
        }
        SmoothImage {
            size: [w, h],
            origin: [x0, y0],
            window: [ww, wh],
            data,
        }
    }

    /// Value and gradient (levels, levels per pixel) of the cubic B-spline through the window's
    /// pixels at pixel `(x, y)` of the full image, or `None` where its 4x4 support leaves the
    /// window. The B-spline is twice continuously differentiable (a bilinear interpolant's
    /// gradient jumps at every pixel edge, which spoils the Gauss-Newton model of the steps near
    /// convergence and made LM reject steps); it smooths a little more, like a Gaussian of 0.58 px.
    #[inline]
    pub fn sample(&self, x: f64, y: f64) -> Option<(f64, [f64; 2])> {
        let (lx, ly) = (x - self.origin[0] as f64, y - self.origin[1] as f64);
        if !(lx >= 1.0 && ly >= 1.0) {
            return None;
        }
        // lx, ly >= 1: truncation is the floor (and no call to libm's floor).
        let (ix, iy) = (lx as usize, ly as usize);
        if ix >= self.window[0].saturating_sub(2) || iy >= self.window[1].saturating_sub(2) {
            return None;
        }
        let (wx, dx) = bspline(lx - ix as f64);
        let (wy, dy) = bspline(ly - iy as f64);
        let ww = self.window[0];
        let (mut value, mut gx, mut gy) = (0.0, 0.0, 0.0);
        for j in 0..4 {
            let row = &self.data[(iy + j - 1) * ww + ix - 1..][..4];
            let (mut v, mut d) = (0.0, 0.0);
            for i in 0..4 {
                v += wx[i] * row[i] as f64;
                d += dx[i] * row[i] as f64;
            }
            value += wy[j] * v;
            gx += wy[j] * d;
            gy += dy[j] * v;
        }
        Some((value, [gx, gy]))
    }
}

/// Weights of the uniform cubic B-spline at fraction `f` in [0, 1) of the way from tap 1 to tap
/// 2 of four taps, and their derivatives.
#[inline]
fn bspline(f: f64) -> ([f64; 4], [f64; 4]) {
    let (f2, g) = (f * f, 1.0 - f);
    let f3 = f2 * f;
    (
        [
            g * g * g / 6.0,
            (3.0 * f3 - 6.0 * f2 + 4.0) / 6.0,
            (-3.0 * f3 + 3.0 * f2 + 3.0 * f + 1.0) / 6.0,
            f3 / 6.0,
        ],
        [
            -0.5 * g * g,
            1.5 * f2 - 2.0 * f,
            -1.5 * f2 + f + 0.5,
            0.5 * f2,
        ],
    )
}

/// Separable Gaussian blur of a single-channel image in place (borders clamped). Each pass
/// runs over whole rows (the vertical one adds scaled rows), so that it vectorises.
fn blur(data: &mut [f32], w: usize, h: usize, sigma: f64) {
    let radius = (3.0 * sigma).ceil() as usize;
    let mut kernel: Vec<f32> = (0..=2 * radius)
        .map(|k| {
            let x = k as f64 - radius as f64;
            (-(x * x) / (2.0 * sigma * sigma)).exp() as f32
        })
        .collect();
    let total: f32 = kernel.iter().sum();
    kernel.iter_mut().for_each(|k| *k /= total);
    // Horizontal: each row padded by its end values.
    let mut padded = vec![0f32; w + 2 * radius];
    for row in data.chunks_exact_mut(w) {
        padded[..radius].fill(row[0]);
        padded[radius..radius + w].copy_from_slice(row);
        padded[radius + w..].fill(row[w - 1]);
        row.fill(0.0);
        for (k, &kw) in kernel.iter().enumerate() {
            for (o, &p) in row.iter_mut().zip(&padded[k..k + w]) {
                *o += kw * p;
            }
        }
    }
    // Vertical: output row y sums the rows y - radius ..= y + radius (clamped).
    let source = data.to_vec();
    for (y, out) in data.chunks_exact_mut(w).enumerate() {
        out.fill(0.0);
        for (k, &kw) in kernel.iter().enumerate() {
            let yy = (y + k).saturating_sub(radius).min(h - 1);
            for (o, &p) in out.iter_mut().zip(&source[yy * w..(yy + 1) * w]) {
                *o += kw * p;
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn row_wise_blur_matches_a_direct_convolution() {
        let (w, h, sigma) = (23, 17, 1.3);
        let image: Vec<f32> = (0..w * h)
            .map(|i| ((i * 7919) % 251) as f32 + 0.5 * (i % w) as f32)
            .collect();
        let mut fast = image.clone();
        blur(&mut fast, w, h, sigma);
        let radius = (3.0 * sigma).ceil() as isize;
        let weight = |d: isize| (-((d * d) as f64) / (2.0 * sigma * sigma)).exp();
        let total: f64 = (-radius..=radius).map(weight).sum();
        for y in 0..h as isize {
            for x in 0..w as isize {
                let mut direct = 0.0;
                for dy in -radius..=radius {
                    for dx in -radius..=radius {
                        let xx = (x + dx).clamp(0, w as isize - 1) as usize;
                        let yy = (y + dy).clamp(0, h as isize - 1) as usize;
                        direct += weight(dx) * weight(dy) * image[yy * w + xx] as f64;
                    }
                }
                direct /= total * total;
                let got = fast[y as usize * w + x as usize] as f64;
                assert!(
                    (got - direct).abs() < 1e-3,
                    "({x}, {y}): {got} against {direct}"
                );
            }
        }
    }
}
