//! Appearance (colour) term `e_c`: the sheet must look, in each frame's colour image, as it
//! looked in the reference frame. This is the term that pins tangential motion, which the
//! closest-point data terms leave free (drape's addition; not in the paper).
//!
//! **Samples.** The reference ([`AppearanceReference`]) is taken on the first fitted frame that
//! has a colour image: a lattice of `k x k` material points inside every grid cell (bilinear in
//! the cell's four vertices, `k` chosen so that samples are about `sample_spacing` pixels apart
//! in that frame, 1 to 8), each with the luminance seen there (8-bit levels, after a Gaussian
//! smoothing of `smoothing` pixels). A sample is kept only where the sheet is seen (its depth
//! agrees with the depth image in a 3x3 neighbourhood, so the border's samples do not catch the
//! background) and where the image has a gradient of at least `min_gradient` levels per pixel:
//! **texture-less regions give no sample and so no pull**.
//!
//! **Residual.** For sample `i` at material point `X_i = sum_k w_k x_k`,
//! `r_i = s_i * (g * I(pi(X_i)) + o - A_i)`: `I` is the frame's smoothed luminance sampled with
//! the cubic B-spline through its pixels (twice continuously differentiable, so the
//! Gauss-Newton model holds near convergence; a bilinear interpolant's gradient jumps at every
//! pixel edge), `pi` the pinhole projection, `A_i` the reference value, `g, o` the frame's
//! **gain and offset** and `s_i = z_i / (f G)` converts levels to a length, with `G` the median
//! of the reference samples' gradient norms (metres at the sheet for range images: for a sample
//! of the median gradient, the displacement along the image gradient that explains the
//! difference; a sample with a stronger gradient, whose displacement is better determined,
//! weighs more, as in Lucas-Kanade). So `r_i` is a length like every other residual of the
//! cost, and `e_c = lc / N * sum_i r_i^2` with `N` the number of reference samples: a mean over
//! the sheet's area, the same whatever the grid size. Its Jacobian is
//! `s_i g grad I . d pi / dX * w_k` for vertex `k`, exact for the interpolant (checked against
//! finite differences). The samples of one cell go to the sink together
//! (`ResidualSink::scalars_at_points`).
//!
//! **Per frame** ([`Appearance::new`], at the start of the frame's fit, from the rigidly
//! pre-aligned mesh): the gain and offset by matching the mean and standard deviation of the
//! visible samples' values to those samples' reference values (robust to the small
//! misalignment the fit is there to remove, unlike a regression; hidden samples bias neither
//! side); then the samples that are hidden (the depth image sees something more than 2% of the
//! depth in front of the sample: **an occluder**), seen edge-on, out of the image, or whose
//! residual is an X84 outlier (`|r - median| > 5.2 MAD`) are dropped for this frame. All of
//! this is held fixed while the frame's LM runs, so the term is a fixed smooth function of the
//! vertices.
//!
//! **Blur.** Both images are smoothed with the same Gaussian before sampling, which widens the
//! basin (a few pixels) and makes a blurred frame and a sharp reference comparable. There is no
//! image pyramid: the fit starts from the pre-aligned previous mesh, whose sliding per frame is
//! well inside that basin on the generated sequences.
//!
//! **Keyframes** ([`AppearanceReference::refresh`], every `keyframe_interval` frames; off by
//! default): only the cells the reference no longer explains are sampled anew; the rest keep
//! the first frame's samples, so what the reference still explains does not drift.

use super::smooth_image::SmoothImage;
use super::{Correspondences, ResidualSink, Term};
use crate::io::color::ColorFrame;
use crate::io::intrinsics::Intrinsics;
use serde::{Deserialize, Serialize};

/// The default weight `lambda_c` (the `paper` and `cloth` presets', `fit::material`).
pub const DEFAULT_WEIGHT: f64 = 1000.0;

/// Settings of the appearance term.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct AppearanceOptions {
    /// lc, the weight of `e_c` (0 turns the term off; default
    /// [`DEFAULT_WEIGHT`], the `paper` preset's).
    pub weight: f64,
    /// Standard deviation of the Gaussian smoothing of both images, pixels (default 1).
    pub smoothing: f64,
    /// Target distance between samples in the reference frame, pixels (default 4).
    pub sample_spacing: f64,
    /// Smallest reference gradient for a sample, 8-bit levels per pixel (default 2).
    pub min_gradient: f64,
    /// Frames between keyframes, at which cells the reference no longer explains are sampled
    /// anew ([`AppearanceReference::refresh`]); 0 = never (default: it made the measured drift
    /// worse, see the README's Colour section).
    #[serde(default = "default_keyframe_interval")]
    pub keyframe_interval: usize,
    /// On frames fitted with this term, the boundary attraction's pull across each edge is
    /// weighted by the square of the edge's pixel footprint's inverse
    /// (the crate's `cost::footprint` module), so that an edge turning away from the camera, whose
    /// boundary points then lie inside it by half a growing footprint, does not pull the border
    /// off the material points this term holds (default true, the `paper` preset; the `cloth`
    /// preset sets false: a stretching sheet's border is held out to its edge by that pull only).
    #[serde(default = "default_footprint_boundary")]
    pub footprint_boundary: bool,
}

fn default_keyframe_interval() -> usize {
    AppearanceOptions::default().keyframe_interval
}

fn default_footprint_boundary() -> bool {
    AppearanceOptions::default().footprint_boundary
}

impl Default for AppearanceOptions {
    fn default() -> Self {
        AppearanceOptions {
            weight: DEFAULT_WEIGHT,
            smoothing: 1.0,
            sample_spacing: 4.0,
            min_gradient: 2.0,
            keyframe_interval: 0,
            footprint_boundary: true,
        }
    }
}

impl AppearanceOptions {
    /// Checks every field, naming the broken one.
    pub fn validate(&self) -> crate::Result<()> {
        for (field, v, lo, hi) in [
            ("color-weight", self.weight, 0.0, f64::MAX),
            ("color-smoothing", self.smoothing, 0.0, 10.0),
            ("color-sample-spacing", self.sample_spacing, 0.25, 100.0),
            ("color-min-gradient", self.min_gradient, 0.0, 255.0),
        ] {
            if !(v.is_finite() && v >= lo && v <= hi) {
                return Err(crate::DrapeError::InvalidOption {
                    field,
                    message: format!("must be a finite number in [{lo}, {hi}], got {v}"),
                });
            }
        }
        Ok(())
    }
}

/// Relative depth difference beyond which a sample is hidden behind something else.
const OCCLUSION_RATIO: f64 = 0.02;
/// Pixels kept between a sample and the image border.
const BORDER: f64 = 2.0;
/// The X84 rule's multiple of the MAD.
const X84_MADS: f64 = 5.2;
/// At a keyframe, a cell is sampled anew when fewer than this share of its reference samples
/// are still visible and X84 inliers (or when it has none).
pub const REFRESH_BELOW: f64 = 0.5;
/// A keyframe needs at least this share of all reference samples still active: enough of the
/// reference holds the mesh for the new samples to be taken where it belongs.
pub const KEYFRAME_ACTIVE: f64 = 0.5;
/// Most samples written to the sink in one batch (8 x 8, the densest lattice of a cell).
const MAX_RUN: usize = 64;

/// One reference sample: a material point of a cell and how it looked.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Sample {
    /// The cell's vertices (top-left, top-right, bottom-left, bottom-right).
    pub vertices: [usize; 4],
    /// Bilinear weights of the material point, same order.
    pub coeffs: [f64; 4],
    /// Reference luminance, 8-bit levels.
    pub value: f64,
    /// `s_i`: data units per level (depth over focal length over the reference's median
    /// gradient `G`).
    pub scale: f64,
}

/// The sheet's reference appearance: samples at material points of the grid.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct AppearanceReference {
    /// The samples kept (visible and with a gradient), cell by cell (cells in row-major order,
    /// the samples of a cell together).
    pub samples: Vec<Sample>,
    /// `G`, the median of the samples' gradient norms, reference levels per pixel.
    pub gradient: f64,
}

/// The position of a sample given vertex positions.
#[inline]
fn point(s: &Sample, x: &[[f64; 3]]) -> [f64; 3] {
    let mut p = [0.0; 3];
    for (&v, &c) in s.vertices.iter().zip(&s.coeffs) {
        for d in 0..3 {
            p[d] += c * x[v][d];
        }
    }
    p
}

/// The pixel window around the projection of `x`, with `margin` pixels of slack.
fn bounds(x: &[[f64; 3]], k: &Intrinsics, margin: f64) -> Option<[f64; 4]> {
    let mut b = [
        f64::INFINITY,
        f64::INFINITY,
        f64::NEG_INFINITY,
        f64::NEG_INFINITY,
    ];
    for p in x {
        let q = k.project(*p)?;
        b = [
            b[0].min(q[0]),
            b[1].min(q[1]),
            b[2].max(q[0]),
            b[3].max(q[1]),
        ];
    }
    Some([b[0] - margin, b[1] - margin, b[2] + margin, b[3] + margin])
}

/// The depth image's value at the nearest pixel, if any.
fn depth_at(frame: &ColorFrame, u: f64, v: f64) -> Option<f64> {
    let (w, h) = (frame.image.width as isize, frame.image.height as isize);
    let (iu, iv) = (u.round() as isize, v.round() as isize);
    if iu < 0 || iv < 0 || iu >= w || iv >= h {
        return None;
    }
    let d = frame.depth[(iv * w + iu) as usize] as f64;
    (d > 0.0).then_some(d)
}

/// True when the cell's surface normal at `p` faces the camera.
fn faces_camera(s: &Sample, x: &[[f64; 3]], p: [f64; 3]) -> bool {
    let [a, b, c, d] = s.vertices.map(|v| x[v]);
    let du = crate::grid::vec3::sub(crate::grid::vec3::add(b, d), crate::grid::vec3::add(a, c));
    let dv = crate::grid::vec3::sub(crate::grid::vec3::add(c, d), crate::grid::vec3::add(a, b));
    let n = crate::grid::vec3::cross(du, dv);
    crate::grid::vec3::dot(n, p).abs()
        > 1e-3 * crate::grid::vec3::norm(n) * crate::grid::vec3::norm(p)
}

fn mean_sd(v: impl Iterator<Item = f64> + Clone) -> [f64; 2] {
    let n = v.clone().count().max(1) as f64;
    let m = v.clone().sum::<f64>() / n;
    let var = v.map(|x| (x - m) * (x - m)).sum::<f64>() / n;
    [m, var.sqrt()]
}

impl AppearanceReference {
    /// Samples the appearance of the fitted grid `x` (`rows x cols`, row-major, data units of
    /// `frame`'s depth) in `frame`. `None` when no sample is usable (sheet out of view, no
    /// texture).
    pub fn new(
        x: &[[f64; 3]],
        rows: usize,
        cols: usize,
        frame: &ColorFrame,
        opts: &AppearanceOptions,
    ) -> Option<AppearanceReference> {
        let k = &frame.intrinsics;
        let win = bounds(x, k, 4.0 + 3.0 * opts.smoothing)?;
        let image = SmoothImage::new(frame, win, opts.smoothing);
        // Mean cell size in pixels, from the projected edges.
        let mut px = 0.0f64;
        let mut n = 0.0f64;
        for r in 0..rows {
            for c in 0..cols {
                let i = r * cols + c;
                for j in [
                    (c + 1 < cols).then(|| i + 1),
                    (r + 1 < rows).then(|| i + cols),
                ]
                .into_iter()
                .flatten()
                {
                    if let (Some(a), Some(b)) = (k.project(x[i]), k.project(x[j])) {
                        px += ((a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2)).sqrt();
                        n += 1.0;
                    }
                }
            }
        }
        let per_cell = ((px / n.max(1.0)) / opts.sample_spacing)
            .round()
            .clamp(1.0, 8.0) as usize;
        let focal = 0.5 * (k.fx + k.fy);
        // Samples with their gradient's norm in `scale` until the median is known.
        let mut samples = Vec::new();
        let mut depths = Vec::new();
        for r in 0..rows - 1 {
            for c in 0..cols - 1 {
                let v = [
                    r * cols + c,
                    r * cols + c + 1,
                    (r + 1) * cols + c,
                    (r + 1) * cols + c + 1,
                ];
                for i in 0..per_cell {
                    for j in 0..per_cell {
                        let (a, b) = (
                            (j as f64 + 0.5) / per_cell as f64,
                            (i as f64 + 0.5) / per_cell as f64,
                        );
                        let mut s = Sample {
                            vertices: v,
                            coeffs: [(1.0 - a) * (1.0 - b), a * (1.0 - b), (1.0 - a) * b, a * b],
                            value: 0.0,
                            scale: 0.0,
                        };
                        let p = point(&s, x);
                        let Some(q) = k.project(p) else { continue };
                        if !faces_camera(&s, x, p) || !seen_around(frame, q, p[2]) {
                            continue;
                        }
                        let Some((value, g)) = image.sample(q[0], q[1]) else {
                            continue;
                        };
                        let norm = (g[0] * g[0] + g[1] * g[1]).sqrt();
                        if norm < opts.min_gradient.max(1e-6) {
                            continue;
                        }
                        s.value = value;
                        s.scale = norm;
                        samples.push(s);
                        depths.push(p[2]);
                    }
                }
            }
        }
        if samples.is_empty() {
            return None;
        }
        // s_i = z_i / (f G): the median gradient G, not each sample's own (module docs).
        let mut norms: Vec<f64> = samples.iter().map(|s| s.scale).collect();
        let gradient = crate::cost::x84::median_in_place(&mut norms).unwrap_or(1.0);
        for (s, z) in samples.iter_mut().zip(&depths) {
            s.scale = z / (focal * gradient);
        }
        Some(AppearanceReference { samples, gradient })
    }

    /// The keyframe refresh, at the fitted grid `x` of a frame tracked well: the cells whose
    /// reference samples are mostly no longer visible or X84 inliers here (fewer than
    /// [`REFRESH_BELOW`] of them), and the cells without any, take the samples of this frame,
    /// their values brought to the reference's exposure by this frame's gain and offset. Every
    /// other cell keeps its samples: what the reference still explains is never sampled again, so
    /// the material points it pins do not drift from keyframe to keyframe. Nothing is done when
    /// fewer than [`KEYFRAME_ACTIVE`] of all samples are active (too little of the reference
    /// holds the mesh). Returns the number of cells sampled anew.
    pub fn refresh(
        &mut self,
        x: &[[f64; 3]],
        rows: usize,
        cols: usize,
        frame: &ColorFrame,
        opts: &AppearanceOptions,
    ) -> usize {
        let Some(now) = Appearance::new(self, x, frame, opts) else {
            return 0;
        };
        if (now.samples.len() as f64) < KEYFRAME_ACTIVE * self.samples.len() as f64 {
            return 0;
        }
        let Some(fresh) = AppearanceReference::new(x, rows, cols, frame, opts) else {
            return 0;
        };
        let cell = |s: &Sample| {
            let v = s.vertices[0];
            (v / cols) * (cols - 1) + v % cols
        };
        let cells = (rows - 1) * (cols - 1);
        let (mut kept, mut active) = (vec![0usize; cells], vec![0usize; cells]);
        self.samples.iter().for_each(|s| kept[cell(s)] += 1);
        now.samples.iter().for_each(|s| active[cell(s)] += 1);
        let stale: Vec<bool> = (0..cells)
            .map(|c| kept[c] == 0 || (active[c] as f64) < REFRESH_BELOW * kept[c] as f64)
            .collect();
        let (gain, offset) = now.exposure();
        let mut refreshed = vec![false; cells];
        let mut samples: Vec<Sample> = Vec::with_capacity(self.samples.len());
        samples.extend(self.samples.iter().filter(|s| !stale[cell(s)]));
        for s in fresh.samples.iter().filter(|s| stale[cell(s)]) {
            refreshed[cell(s)] = true;
            samples.push(Sample {
                value: gain * s.value + offset,
                // z / (f G) with this reference's G (fresh.scale is z / (f G_fresh)).
                scale: s.scale * fresh.gradient / self.gradient,
                ..*s
            });
        }
        let count = refreshed.iter().filter(|&&r| r).count();
        if count == 0 {
            return 0;
        }
        // A stale cell that this frame gives no sample for keeps its old samples.
        samples.extend(
            self.samples
                .iter()
                .filter(|s| stale[cell(s)] && !refreshed[cell(s)]),
        );
        samples.sort_by_key(|s| cell(s));
        self.samples = samples;
        count
    }
}

/// True when the depth image sees depth `z` (within [`OCCLUSION_RATIO`]) at every pixel of the
/// 3x3 neighbourhood of `q`.
fn seen_around(frame: &ColorFrame, q: [f64; 2], z: f64) -> bool {
    let (w, h) = (frame.image.width as f64, frame.image.height as f64);
    if q[0] < BORDER || q[1] < BORDER || q[0] > w - 1.0 - BORDER || q[1] > h - 1.0 - BORDER {
        return false;
    }
    for dv in [-1.0, 0.0, 1.0] {
        for du in [-1.0, 0.0, 1.0] {
            match depth_at(frame, q[0] + du, q[1] + dv) {
                Some(d) if (d - z).abs() <= OCCLUSION_RATIO * z => {}
                _ => return false,
            }
        }
    }
    true
}

/// The appearance term of one frame: the reference's samples active in this frame, the frame's
/// smoothed image, gain and offset, all fixed for the frame's fit.
#[derive(Debug, Clone)]
pub struct Appearance {
    samples: Vec<Sample>,
    /// Runs of `samples` in the same cell (at most [`MAX_RUN`] each), written to the sink
    /// together.
    cells: Vec<std::ops::Range<usize>>,
    image: SmoothImage,
    intrinsics: Intrinsics,
    gain: f64,
    offset: f64,
    /// `lc / N`, the weight of one sample.
    weight: f64,
}

impl Appearance {
    /// The term for `frame` with the fit starting at `x`, or `None` when no sample is usable.
    pub fn new(
        reference: &AppearanceReference,
        x: &[[f64; 3]],
        frame: &ColorFrame,
        opts: &AppearanceOptions,
    ) -> Option<Appearance> {
        let k = frame.intrinsics;
        let win = bounds(x, &k, 8.0 + 3.0 * opts.smoothing)?;
        let image = SmoothImage::new(frame, win, opts.smoothing);
        // Visible samples and their values at the start.
        let mut seen: Vec<(Sample, f64)> = Vec::new();
        for s in &reference.samples {
            let p = point(s, x);
            let Some(q) = k.project(p) else { continue };
            if !faces_camera(s, x, p) {
                continue;
            }
            match depth_at(frame, q[0], q[1]) {
                Some(d) if d >= p[2] * (1.0 - OCCLUSION_RATIO) => {}
                _ => continue,
            }
            if let Some((value, _)) = image.sample(q[0], q[1]) {
                seen.push((*s, value));
            }
        }
        if seen.len() < 10 {
            return None;
        }
        // The same samples' statistics on both sides, so that hidden ones bias neither.
        let stats = mean_sd(seen.iter().map(|s| s.1));
        let reference_stats = mean_sd(seen.iter().map(|s| s.0.value));
        let gain = if stats[1] > 1e-9 {
            reference_stats[1] / stats[1]
        } else {
            1.0
        };
        let offset = reference_stats[0] - gain * stats[0];
        let mut r: Vec<f64> = seen
            .iter()
            .map(|(s, v)| gain * v + offset - s.value)
            .collect();
        let keep = x84_keep(&mut r);
        let samples: Vec<Sample> = seen
            .iter()
            .zip(&r)
            .filter(|(_, ri)| keep.contains(*ri))
            .map(|(s, _)| s.0)
            .collect();
        let mut cells: Vec<std::ops::Range<usize>> = Vec::new();
        for (i, s) in samples.iter().enumerate() {
            match cells.last_mut() {
                Some(c) if samples[c.start].vertices == s.vertices && c.len() < MAX_RUN => {
                    c.end = i + 1
                }
                _ => cells.push(i..i + 1),
            }
        }
        Some(Appearance {
            samples,
            cells,
            image,
            intrinsics: k,
            gain,
            offset,
            weight: opts.weight / reference.samples.len() as f64,
        })
    }

    /// Number of samples active in this frame.
    pub fn active_samples(&self) -> usize {
        self.samples.len()
    }

    /// The frame's gain and offset (reference levels = gain * frame levels + offset).
    pub fn exposure(&self) -> (f64, f64) {
        (self.gain, self.offset)
    }
}

/// The range of residuals the X84 rule keeps: median +- 5.2 MAD (all when the MAD is 0).
fn x84_keep(r: &mut [f64]) -> std::ops::RangeInclusive<f64> {
    let mut sorted = r.to_vec();
    let med = crate::cost::x84::median_in_place(&mut sorted).unwrap_or(0.0);
    let mut dev: Vec<f64> = r.iter().map(|v| (v - med).abs()).collect();
    let mad = crate::cost::x84::median_in_place(&mut dev).unwrap_or(0.0);
    if mad <= 0.0 {
        return f64::NEG_INFINITY..=f64::INFINITY;
    }
    (med - X84_MADS * mad)..=(med + X84_MADS * mad)
}

impl Term for Appearance {
    fn name(&self) -> &'static str {
        "appearance"
    }

    fn evaluate(&self, x: &[[f64; 3]], _: &Correspondences, sink: &mut dyn ResidualSink) {
        let k = &self.intrinsics;
        let mut coeffs = [[0.0; 4]; MAX_RUN];
        let mut grads = [[0.0; 3]; MAX_RUN];
        let mut residuals = [0.0; MAX_RUN];
        for cell in &self.cells {
            let mut n = 0;
            for s in &self.samples[cell.clone()] {
                let p = point(s, x);
                if p[2] <= 0.0 {
                    continue;
                }
                let q = [k.fx * p[0] / p[2] + k.cx, k.fy * p[1] / p[2] + k.cy];
                let (value, g) = match self.image.sample(q[0], q[1]) {
                    Some(v) => v,
                    // Left the window: a constant residual at the reference value, no pull.
                    None => ((s.value - self.offset) / self.gain, [0.0, 0.0]),
                };
                let c = s.scale * self.gain;
                let (iz, gx, gy) = (1.0 / p[2], g[0] * k.fx, g[1] * k.fy);
                coeffs[n] = s.coeffs;
                grads[n] = [
                    c * gx * iz,
                    c * gy * iz,
                    -c * (gx * p[0] + gy * p[1]) * iz * iz,
                ];
                residuals[n] = s.scale * (self.gain * value + self.offset - s.value);
                n += 1;
            }
            if n > 0 {
                sink.scalars_at_points(
                    self.weight,
                    &self.samples[cell.start].vertices,
                    &coeffs[..n],
                    &grads[..n],
                    &residuals[..n],
                );
            }
        }
    }
}
