//! The sensor's depth noise, measured on each range image, and the averaging of the points'
//! depths that keeps it from setting the fit's accuracy (drape's choice; the paper uses the raw
//! points).
//!
//! **Why.** The data term attracts each vertex to its *closest* data point. Inside the band of
//! noisy points around the true surface, some point lies close to the vertex wherever the vertex
//! is in the band, so the term barely pulls within it: the fit's error grows with the noise, and
//! more points (a smaller `--stride`) or a stiffer sheet make it worse, not better. Measured on
//! `drape synth bend S --frames 30 --noise-mm N` with the raw points (mean / worst frame RMS to
//! the true surface): 1 mm 0.38 / 0.44 mm, 3 mm 0.95 / 1.42 mm, 5 mm 1.88 / 2.56 mm; at 5 mm,
//! `--stride 1` 2.18 / 3.60 mm and `--bending-weight 10` 2.21 / 3.12 mm.
//!
//! **Noise.** [`noise_estimate`]: over the sheet's pixels on the stride whose 3x3 neighbourhood
//! is all sheet and depth-continuous, the difference between the pixel's depth and the mean of
//! its eight neighbours; the noise is `1.4826 * median |difference| / sqrt(9/8)` (the robust
//! standard deviation of independent pixel noise; a smooth surface's slope cancels in the
//! difference and its curvature adds a negligible amount at one pixel's distance).
//!
//! **Averaging.** [`smoothing_radius`]: the interior points' depths are averaged over
//! `(2r + 1)^2` pixels, `r` the smallest radius that brings the noise of the mean under
//! [`TARGET_NOISE`] (at most [`MAX_RADIUS`]); `r = 0` (the raw depths) at this project's default
//! 1 mm noise. [`smoothed_depth`]: a pixel whose window is not all sheet pixels within the
//! depth-jump ratio of it (near the border, a fold or a hole) keeps its raw depth, so the mean
//! never mixes surfaces and is never lopsided. The boundary points (contour pixels, whose
//! windows are lopsided by nature) take their depth from the plane fitted to the sheet pixels of
//! the same window ([`plane_depth`]); measured at 5 mm noise, this halved the error left by the
//! interior averaging alone (1.09 -> 0.55 mm RMS), and fitting planes for the interior points
//! too (partial windows included) moved the figures both ways, so they keep the mean.

use super::contour::ContourContext;

/// The averaging brings the depth noise of the interior points under this, metres (the noise
/// above which depths are averaged at all).
pub const TARGET_NOISE: f64 = 1.5e-3;

/// The largest averaging radius, pixels ([`crate::io::sequence::MOST_SMOOTHING_RADIUS`]).
pub const MAX_RADIUS: usize = crate::io::sequence::MOST_SMOOTHING_RADIUS;

/// The averaging radius for a depth noise of `sigma` metres (module docs).
pub fn smoothing_radius(sigma: f64) -> usize {
    (0..MAX_RADIUS)
        .find(|&r| sigma / (2 * r + 1) as f64 <= TARGET_NOISE)
        .unwrap_or(MAX_RADIUS)
}

/// The robust standard deviation of the per-pixel depth noise on the sheet, in raw depth units
/// (module docs), from every `stride`-th pixel in x and y; 0 when no pixel qualifies.
pub fn noise_estimate(c: &ContourContext<'_>, stride: usize) -> f64 {
    let stride = stride.max(1);
    let mut differences = Vec::new();
    for v in (1..c.h.saturating_sub(1)).step_by(stride) {
        for u in (1..c.w.saturating_sub(1)).step_by(stride) {
            if let Some(sum) = window_sum(c, u, v, 1) {
                let centre = c.z[v * c.w + u] as f64;
                differences.push((centre - (sum - centre) / 8.0).abs());
            }
        }
    }
    noise_of_differences(&mut differences)
}

/// The noise behind `differences`, each `|z - mean of its 8 neighbours|` of independent
/// noise: `1.4826 * median / sqrt(9/8)`; 0 when there is none. Reorders `differences`.
pub fn noise_of_differences(differences: &mut [f64]) -> f64 {
    if differences.is_empty() {
        return 0.0;
    }
    let m = differences.len() / 2;
    let (_, median, _) = differences.select_nth_unstable_by(m, f64::total_cmp);
    1.4826 * *median / (9.0f64 / 8.0).sqrt()
}

/// The raw depth of sheet pixel `(u, v)` averaged over the `(2r + 1)^2` pixels around it, or its
/// own depth when that window leaves the sheet, the image or the pixel's depth-jump ratio.
pub fn smoothed_depth(c: &ContourContext<'_>, u: usize, v: usize, r: usize) -> f64 {
    let own = c.z[v * c.w + u] as f64;
    match window_sum(c, u, v, r) {
        Some(sum) if r > 0 => sum / ((2 * r + 1) * (2 * r + 1)) as f64,
        _ => own,
    }
}

/// For a contour pixel: the depth at `(u, v)` of the least-squares plane `z = a + b du + c dv`
/// through the sheet pixels of the `(2r + 1)^2` window within the depth-jump ratio of `(u, v)`
/// (a lopsided window, as at the sheet's edge, does not bias a plane the way it biases a mean
/// on a tilted surface); its own depth when fewer than 6 qualify or they are nearly collinear.
pub fn plane_depth(c: &ContourContext<'_>, u: usize, v: usize, r: usize) -> f64 {
    let own = c.z[v * c.w + u] as f64;
    plane_through(c, (u, v, r), own, |x, y| continuous_depth(c, x, y, own))
}

/// For a boundary point moved out of the mask to the sheet's depth edge
/// ([`super::mask_edge`]): the depth at `(u, v)` of the same plane through the valid pixels of
/// the window, in the mask or not, within the depth-jump ratio of `(u, v)`'s own valid depth.
pub fn plane_depth_unmasked(c: &ContourContext<'_>, u: usize, v: usize, r: usize) -> f64 {
    let own = c.valid[v * c.w + u] as f64;
    plane_through(c, (u, v, r), own, |x, y| {
        let d = c.valid[y * c.w + x] as f64;
        (d > 0.0 && (d - own).abs() <= c.jump * d.min(own)).then_some(d)
    })
}

/// The depth at `(u, v)` of the least-squares plane through the window's samples (`sample` of
/// each pixel of the `(2r + 1)^2` window), or `own` when fewer than 6 or nearly collinear.
fn plane_through(
    c: &ContourContext<'_>,
    (u, v, r): (usize, usize, usize),
    own: f64,
    sample: impl Fn(usize, usize) -> Option<f64>,
) -> f64 {
    let mut plane = PlaneSums::default();
    for y in v.saturating_sub(r)..=(v + r).min(c.h - 1) {
        for x in u.saturating_sub(r)..=(u + r).min(c.w - 1) {
            if let Some(d) = sample(x, y) {
                plane.add(x as f64 - u as f64, y as f64 - v as f64, d);
            }
        }
    }
    plane.at_origin().unwrap_or(own)
}

/// The sums of the least-squares plane `t = a + b du + c dv` through samples `(du, dv, t)`,
/// whose offsets `du`, `dv` are of the order of 1 (pixels; for clouds, directions over the
/// window's angular spacing). Shared by the range images' and the clouds' boundary points.
#[derive(Debug, Clone, Copy, Default)]
pub struct PlaneSums {
    n: f64,
    su: f64,
    sv: f64,
    suu: f64,
    suv: f64,
    svv: f64,
    sz: f64,
    szu: f64,
    szv: f64,
}

impl PlaneSums {
    /// Adds the sample `t` at offsets `(du, dv)`.
    pub fn add(&mut self, du: f64, dv: f64, t: f64) {
        self.n += 1.0;
        self.su += du;
        self.sv += dv;
        self.suu += du * du;
        self.suv += du * dv;
        self.svv += dv * dv;
        self.sz += t;
        self.szu += t * du;
        self.szv += t * dv;
    }

    /// The plane's value at offset zero; `None` with fewer than 6 samples or when they are
    /// nearly collinear (the normal equations' determinant under `1e-6 n^3`).
    pub fn at_origin(&self) -> Option<f64> {
        let PlaneSums {
            n,
            su,
            sv,
            suu,
            suv,
            svv,
            sz,
            szu,
            szv,
        } = *self;
        if n < 6.0 {
            return None;
        }
        let det =
            n * (suu * svv - suv * suv) - su * (su * svv - suv * sv) + sv * (su * suv - suu * sv);
        if det.abs() < 1e-6 * n * n * n {
            return None;
        }
        let det_a = sz * (suu * svv - suv * suv) - su * (szu * svv - suv * szv)
            + sv * (szu * suv - suu * szv);
        Some(det_a / det)
    }
}

/// The sum of the raw depths of the `(2r + 1)^2` pixels around `(u, v)` when all are sheet
/// pixels within the depth-jump ratio of `(u, v)`.
fn window_sum(c: &ContourContext<'_>, u: usize, v: usize, r: usize) -> Option<f64> {
    if u < r || v < r || u + r >= c.w || v + r >= c.h {
        return None;
    }
    let own = c.z[v * c.w + u] as f64;
    let mut sum = 0.0;
    for y in v - r..=v + r {
        for x in u - r..=u + r {
            sum += continuous_depth(c, x, y, own)?;
        }
    }
    Some(sum)
}

/// The raw depth of pixel `(x, y)` when it is a sheet pixel within the depth-jump ratio of
/// `own`, the depth of the window's centre.
fn continuous_depth(c: &ContourContext<'_>, x: usize, y: usize, own: f64) -> Option<f64> {
    let d = c.z[y * c.w + x] as f64;
    (c.is_surface(x, y) && (d - own).abs() <= c.jump * d.min(own)).then_some(d)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::io::intrinsics::Intrinsics;

    /// A tilted plane of raw depths around 1000 with Gaussian noise of standard deviation `a`
    /// (Box-Muller on a deterministic sequence), every pixel sheet but a hole at (20..24, 20..24).
    fn plane(a: f64) -> (Vec<u16>, Vec<u8>, usize, usize) {
        let (w, h) = (60, 50);
        let mut state = 12345u64;
        let mut uniform = move || {
            state = state
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            ((state >> 11) as f64 + 0.5) / (1u64 << 53) as f64
        };
        let mut z = vec![0u16; w * h];
        let mut surface = vec![0u8; (w + 2) * (h + 2)];
        for v in 0..h {
            for u in 0..w {
                let (a1, a2) = (uniform(), uniform());
                let noise = a * (-2.0 * a1.ln()).sqrt() * (std::f64::consts::TAU * a2).cos();
                let hole = (20..24).contains(&u) && (20..24).contains(&v);
                if !hole {
                    z[v * w + u] = (1000.0 + 2.0 * u as f64 + v as f64 + noise).round() as u16;
                    surface[(v + 1) * (w + 2) + u + 1] = 1;
                }
            }
        }
        (z, surface, w, h)
    }

    fn context<'a>(
        z: &'a [u16],
        surface: &'a [u8],
        w: usize,
        h: usize,
        k: &'a Intrinsics,
    ) -> ContourContext<'a> {
        ContourContext {
            valid: z,
            surface,
            z,
            w,
            h,
            k,
            scale: 1000.0,
            jump: 0.03,
        }
    }

    fn camera() -> Intrinsics {
        Intrinsics {
            width: 60,
            height: 50,
            fx: 50.0,
            fy: 50.0,
            cx: 29.5,
            cy: 24.5,
        }
    }

    #[test]
    fn the_noise_of_a_tilted_plane_is_measured() {
        let k = camera();
        // Rounding to whole raw units adds 1/12 to the variance. Tolerance 10 % (about 700
        // differences on the stride).
        for a in [3.0, 8.0] {
            let (z, s, w, h) = plane(a);
            let sigma = noise_estimate(&context(&z, &s, w, h, &k), 2);
            let want = (a * a + 1.0 / 12.0).sqrt();
            assert!(
                (sigma / want - 1.0).abs() < 0.10,
                "a {a}: {sigma} vs {want}"
            );
        }
        // No noise: the slope cancels.
        let (z, s, w, h) = plane(0.0);
        assert_eq!(noise_estimate(&context(&z, &s, w, h, &k), 1), 0.0);
    }

    #[test]
    fn windows_average_inside_the_sheet_only() {
        let k = camera();
        let (z, s, w, h) = plane(3.0);
        let c = context(&z, &s, w, h, &k);
        let at = |u: usize, v: usize| z[v * w + u] as f64;
        // A full 3x3 window: its mean.
        let mean: f64 = (9..12)
            .flat_map(|v| (29..32).map(move |u| (u, v)))
            .map(|(u, v)| at(u, v))
            .sum::<f64>()
            / 9.0;
        assert!((smoothed_depth(&c, 30, 10, 1) - mean).abs() < 1e-9);
        // Beside the hole, at the image's border, and with r = 0: the pixel's own depth.
        assert_eq!(smoothed_depth(&c, 19, 21, 1), at(19, 21));
        assert_eq!(smoothed_depth(&c, 0, 10, 1), at(0, 10));
        assert_eq!(smoothed_depth(&c, 30, 10, 0), at(30, 10));
        // Across a depth jump (a fold seen in front of the rest): its own depth.
        let mut folded = z.clone();
        folded[10 * w + 31] = 1500;
        let c = context(&folded, &s, w, h, &k);
        assert_eq!(smoothed_depth(&c, 30, 10, 1), at(30, 10));
    }

    #[test]
    fn a_plane_through_a_lopsided_window_gives_the_depth_at_the_pixel() {
        let k = camera();
        // Noiseless tilted plane: the fit is exact, beside the hole (a lopsided window) and at
        // the image's corner too.
        let (z, s, w, h) = plane(0.0);
        let c = context(&z, &s, w, h, &k);
        let at = |u: usize, v: usize| z[v * w + u] as f64;
        for (u, v) in [(19, 21), (0, 0), (30, 10), (59, 49)] {
            assert!(
                (plane_depth(&c, u, v, 2) - at(u, v)).abs() < 1e-6,
                "({u}, {v})"
            );
        }
        // Noisy: over the sheet, the planes' depths scatter less about the true plane than the
        // raw depths (5x5 windows: about a fifth; asserted under half).
        let (z, s, w, h) = plane(8.0);
        let c = context(&z, &s, w, h, &k);
        let truth = |u: usize, v: usize| 1000.0 + 2.0 * u as f64 + v as f64;
        let (mut raw, mut fitted) = (0.0, 0.0);
        for v in (0..h).step_by(3) {
            for u in (0..w).step_by(3) {
                if s[(v + 1) * (w + 2) + u + 1] != 0 {
                    raw += (z[v * w + u] as f64 - truth(u, v)).powi(2);
                    fitted += (plane_depth(&c, u, v, 2) - truth(u, v)).powi(2);
                }
            }
        }
        assert!(fitted < 0.25 * raw, "{fitted} against {raw}");
    }

    #[test]
    fn the_radius_brings_the_noise_under_the_target() {
        assert_eq!(smoothing_radius(0.0), 0);
        assert_eq!(smoothing_radius(1.0e-3), 0);
        assert_eq!(smoothing_radius(TARGET_NOISE), 0);
        assert_eq!(smoothing_radius(2.0e-3), 1);
        assert_eq!(smoothing_radius(2.9 * TARGET_NOISE), 1);
        assert_eq!(smoothing_radius(5.0e-3), 2);
        assert_eq!(smoothing_radius(1.0), MAX_RADIUS);
    }
}
