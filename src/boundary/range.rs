//! Boundary points E_D of a range image: the outer contour of the sheet, at its measured depth.
//!
//! The rules, in order (all neighbourhoods are on the pixel grid):
//!
//! 1. **Valid pixels**: depth > 0 and, with `max_depth`, depth <= `max_depth` metres.
//!    **Candidates**: valid pixels that are non-zero in the mask, when a mask is used.
//! 2. **Depth-continuous components**: candidates are split into 4-connected components in which
//!    two neighbours are connected only when `|z1 - z2| <= jump_ratio * min(z1, z2)`. Strong
//!    depth discontinuities separate the sheet from the background, so mask pixels that spill
//!    onto the background, and flying pixels whose depth is a mix of sheet and background, fall
//!    outside the sheet's component.
//! 3. **The surface** is, with a mask, the largest component. Without a mask, it is the component
//!    of smallest median depth among those holding at least 5% of the candidates (the sheet in
//!    front of a wall), or the largest component when none is that big.
//!    **Objects held against the sheet** (a hand 1-3 cm in front, within the jump ratio, so in
//!    the sheet's component when there is no mask or a rough one) are then taken out of it by
//!    the depth steps around them ([`super::occluder`]); they stay valid pixels, nearer than
//!    the sheet, so the contour next to them is occlusion (rule 6) and the mesh behind them is
//!    hidden.
//! 4. **Speckle removal**: a surface pixel whose 3x3 neighbourhood (itself included) holds fewer
//!    than 3 surface pixels is dropped (isolated pixels and one-pixel spurs).
//! 5. **Outer contour only**: the non-surface pixels are flood-filled from the image border
//!    (4-connectivity); a surface pixel with a 4-neighbour in that outside region is a boundary
//!    point. Holes inside the surface (missing data, background seen through the sheet) are not
//!    boundary, and neither are surface pixels on the image's own first or last row or column
//!    (the sheet continues beyond the view). Every boundary point is a surface pixel at its own
//!    measured depth.
//! 6. **Points**: boundary pixels are all kept; the other surface pixels are kept when
//!    `u % stride == 0 && v % stride == 0`, the stride lowered on a frame where it would keep
//!    fewer than [`MIN_THINNED_POINTS`] of the surface's pixels ([`thinned_stride`]: a small
//!    or distant sheet, a low-resolution sensor). Pixel (u, v) of raw depth d becomes
//!    `Intrinsics::back_project(u, v, d / depth_scale)`, in metres.
//!
//! Components are built from horizontal runs of pixels joined across rows by a union-find over
//! runs, which gives the same regions as flood fills; with a few passes over flat arrays and no
//! per-pixel allocation, a 640x480 frame takes about 2 ms (`cargo bench --bench boundary`).

use super::contour::{ContourClass, ContourContext};
use super::depth_noise;
use super::occluder;
use super::region::{choose, Candidate, Region};
use super::runs::{skip, Runs};
use crate::frame::Frame;
use crate::io::depth::DepthImage;
use crate::io::intrinsics::Intrinsics;
use crate::io::sequence::ReadOptions;

/// The surface found in one range image.
#[derive(Debug, Clone, Default)]
pub struct RangeSegmentation {
    /// Interior (D \ E_D) and boundary (E_D) points, metres, camera frame.
    pub frame: Frame,
    /// Pixel `(u, v)` (column, row) of each boundary point, same order as `frame.boundary`.
    pub boundary_pixels: Vec<[u32; 2]>,
    /// Number of candidate pixels (valid, and inside the mask when one is used).
    pub candidate_pixels: usize,
    /// Number of surface pixels after speckle removal (before the stride is applied).
    pub surface_pixels: usize,
    /// The region taken as the sheet, when there were candidates.
    pub region: Option<Region>,
    /// Contour pixels dropped as mixed (flying) pixels ([`ContourClass::Mixed`]).
    pub mixed_pixels: usize,
    /// The stride the interior points were kept on ([`thinned_stride`] of the options'); 0
    /// when there was no surface.
    pub stride: usize,
}

/// Finds the sheet in `depth` and returns its interior and boundary points (rules in the module
/// docs). `mask`, row-major of length `width * height`, non-zero = surface of interest; pixels
/// beyond its length count as outside the mask. Options are expected to be validated
/// ([`ReadOptions::validate`]); a stride of 0 is read as 1.
pub fn range_frame(
    depth: &DepthImage,
    mask: Option<&[u8]>,
    k: &Intrinsics,
    opts: &ReadOptions,
) -> RangeSegmentation {
    let (w, h) = (depth.width, depth.height);
    let mut out = RangeSegmentation::default();
    out.frame.camera = Some(*k);
    if w == 0 || h == 0 {
        return out;
    }
    // 1. Valid pixels and candidates.
    let (valid, z) = candidate_depths(depth, mask, opts);
    // 2. Depth-continuous components of the candidates.
    let candidates = depth_components(&z, w, h, opts.jump_ratio as f32);
    let sizes = candidates.root_sizes();
    out.candidate_pixels = sizes.iter().sum();
    if out.candidate_pixels == 0 {
        return out;
    }
    // 3. The surface component: the largest foreground component.
    let (chosen, region) = choose_component(&z, &valid, w, h, &candidates, &sizes, opts);
    // 4. The surface without speckle, and the sensor's noise on it (raw units).
    let images = (&valid[..], &z[..], w, h);
    let mut surface = surface_without_speckle(&candidates, chosen, w, h);
    let count = |surface: &[u8]| surface.iter().map(|&s| s as usize).sum();
    out.surface_pixels = count(&surface);
    let stride = thinned_stride(opts.stride, out.surface_pixels);
    out.stride = stride;
    let raw_noise = depth_noise::noise_estimate(&context(images, &surface, k, opts), stride);
    // 3b. Objects held against the sheet (a hand) leave its region; step 4 again without them.
    let (candidates, chosen, occluder_pixels) = without_attached_occluders(
        &z,
        w,
        h,
        (candidates, chosen),
        opts.jump_ratio as f32,
        occluder::Step {
            ratio: occluder::step_ratio(k.fx.min(k.fy)),
            noise: raw_noise,
        },
    );
    if occluder_pixels > 0 {
        // (The noise stays the one measured with the object: a robust figure that it barely
        // moves, and a second estimate would cost as much as the first.)
        surface = surface_without_speckle(&candidates, chosen, w, h);
        out.surface_pixels = count(&surface);
    }
    // 5. The region outside the surface.
    let outside = outside_region(&surface, w, h);
    // 6. Boundary and interior points.
    let classes = context(images, &surface, k, opts);
    // The sensor's noise, and the averaging of the interior depths it calls for.
    let noise = raw_noise / opts.depth_scale;
    let radius = if opts.depth_smoothing {
        depth_noise::smoothing_radius(noise)
    } else {
        0
    };
    let view = view_window(opts, w, h);
    let contour = collect_points(&mut out, &classes, &outside, stride, view, radius);
    out.region = region.map(|mut r| {
        if occluder_pixels > 0 {
            r.size = out.surface_pixels;
            r.share = r.size as f64 / (w * h) as f64;
        }
        r.occluder = occluder_pixels;
        r.contour = contour;
        r.mixed = out.mixed_pixels;
        r.depth_noise = Some(noise);
        r.smoothing_radius = radius;
        r
    });
    out
}

/// What the contour rules read: the valid and candidate depths `(valid, z, w, h)` and the
/// padded `surface`.
fn context<'a>(
    (valid, z, w, h): (&'a [u16], &'a [u16], usize, usize),
    surface: &'a [u8],
    k: &'a Intrinsics,
    opts: &ReadOptions,
) -> ContourContext<'a> {
    ContourContext {
        valid,
        surface,
        z,
        w,
        h,
        k,
        scale: opts.depth_scale,
        jump: opts.jump_ratio,
    }
}

/// Step 1: the valid raw depths (in the depth range and the region of interest; 0 = not valid)
/// and the candidates' (valid and inside the mask, when one is given; 0 = not a candidate),
/// both `h` x `w`. Mask pixels beyond the mask's length count as outside it.
fn candidate_depths(
    depth: &DepthImage,
    mask: Option<&[u8]>,
    opts: &ReadOptions,
) -> (Vec<u16>, Vec<u16>) {
    let (w, h) = (depth.width, depth.height);
    let (min_raw, max_raw) = (min_raw_depth(opts), max_raw_depth(opts));
    let [x0, y0, x1, y1] = opts.roi.unwrap_or([0, 0, w, h]);
    let mut valid = vec![0u16; w * h];
    for (v, dst) in valid.chunks_exact_mut(w).enumerate() {
        if v < y0 || v >= y1 {
            continue;
        }
        let src = depth.data.get(v * w..).unwrap_or(&[]);
        let src = &src[..src.len().min(w)];
        // Only the columns of the region of interest (a branch-free loop that vectorises).
        let (a, b) = (x0.min(src.len()), x1.min(src.len()));
        for (d, &s) in dst[a..b.max(a)].iter_mut().zip(&src[a..b.max(a)]) {
            *d = s & (((s >= min_raw) & (s <= max_raw)) as u16).wrapping_neg();
        }
    }
    let mut z = valid.clone();
    if let Some(m) = mask {
        // Branch-free (the loop vectorises): a zero mask byte clears all 16 bits.
        for (d, &mv) in z.iter_mut().zip(m) {
            *d &= ((mv != 0) as u16).wrapping_neg();
        }
        let covered = m.len().min(z.len());
        z[covered..].fill(0);
    }
    (valid, z)
}

/// Step 2: the 4-connected components of the candidates `z` (`h` x `w` raw depths, 0 = none) in
/// which neighbours are joined when their depths are continuous (`jump` is the depth-jump ratio),
/// as horizontal runs joined across rows.
fn depth_components(z: &[u16], w: usize, h: usize, jump: f32) -> Runs {
    let cont = |a: u16, b: u16| (a.abs_diff(b) as f32) <= jump * a.min(b) as f32;
    let mut code = vec![0u8; w];
    Runs::build(
        h,
        |v, spans| {
            run_codes(&z[v * w..(v + 1) * w], &mut code, jump);
            let mut u = skip(&code, 0, 0);
            while u < w {
                let start = u;
                u = skip(&code, u + 1, 2);
                spans.push((start as u32, u as u32));
                u = skip(&code, u, 0);
            }
        },
        |v, x0, x1| {
            let (above, row) = (&z[(v - 1) * w..v * w], &z[v * w..(v + 1) * w]);
            above[x0..x1]
                .iter()
                .zip(&row[x0..x1])
                .any(|(&a, &b)| cont(a, b))
        },
    )
}

/// Step 4: the pixels of component `chosen` (a root run of `candidates`), padded by one pixel
/// (`(h + 2) x (w + 2)`, 1 = surface), with speckle removal: a pixel whose 3x3 neighbourhood
/// holds fewer than 3 of them is dropped (3x3 counts from column sums).
fn surface_without_speckle(candidates: &Runs, chosen: usize, w: usize, h: usize) -> Vec<u8> {
    let pw = w + 2;
    let mut raw = vec![0u8; pw * (h + 2)];
    for (v, r, (s, e)) in candidates.iter() {
        if r == chosen {
            raw[(v + 1) * pw + 1 + s..(v + 1) * pw + 1 + e].fill(1);
        }
    }
    let mut surface = vec![0u8; pw * (h + 2)];
    let mut column = vec![0u8; pw];
    for v in 1..=h {
        let (above, row, below) = (
            &raw[(v - 1) * pw..v * pw],
            &raw[v * pw..(v + 1) * pw],
            &raw[(v + 1) * pw..(v + 2) * pw],
        );
        for (((c, &a), &b), &d) in column.iter_mut().zip(above).zip(row).zip(below) {
            *c = a.wrapping_add(b).wrapping_add(d);
        }
        let dst = &mut surface[v * pw + 1..(v + 1) * pw - 1];
        for (((d, &l), (&c, &r)), &centre) in dst
            .iter_mut()
            .zip(&column)
            .zip(column[1..].iter().zip(&column[2..]))
            .zip(&row[1..])
        {
            *d = centre & (l.wrapping_add(c).wrapping_add(r) >= 3) as u8;
        }
    }
    surface
}

/// Step 5: the outside region of the padded `surface` (`(h + 2) x (w + 2)`, 1 = outside): the
/// runs of non-surface pixels 4-connected to the padding ring (one run per padding row, joined to
/// every row through the padding columns).
fn outside_region(surface: &[u8], w: usize, h: usize) -> Vec<u8> {
    let pw = w + 2;
    let non_surface = Runs::of_byte(surface, pw, h + 2, 0);
    let mut outside = vec![0u8; pw * (h + 2)];
    let outside_root = non_surface.iter().next().map(|(_, r, _)| r);
    for (v, r, (s, e)) in non_surface.iter() {
        if Some(r) == outside_root {
            outside[v * pw + s..v * pw + e].fill(1);
        }
    }
    outside
}

/// The pixels a frame is read from, `[x0, y0, x1, y1]` (`x0 <= u < x1`, `y0 <= v < y1`): the
/// region of interest clipped to the `w` x `h` image, or the whole image.
pub fn view_window(opts: &ReadOptions, w: usize, h: usize) -> [usize; 4] {
    let [x0, y0, x1, y1] = opts.roi.unwrap_or([0, 0, w, h]);
    let (x1, y1) = (x1.min(w), y1.min(h));
    [x0.min(x1), y0.min(y1), x1, y1]
}

/// Step 6: the points into `out.frame`. Boundary flags are computed a row at a time
/// (branch-free), then the rare contour pixels are classified (physical edge, occlusion,
/// grazing) and collected with the interior pixels on the `stride`; only physical-edge pixels
/// are boundary points. Surface pixels on the first or last row or column of `view` (the image,
/// or the region of interest) are not boundary: the sheet may continue beyond the view. With
/// `radius > 0` the interior points' depths are averaged over `(2 radius + 1)^2` pixels
/// ([`depth_noise::smoothed_depth`]) and the contour pixels' taken from a plane fitted to the
/// sheet pixels around them ([`depth_noise::plane_depth`]). Returns the contour counts per
/// [`ContourClass`].
fn collect_points(
    out: &mut RangeSegmentation,
    classes: &ContourContext<'_>,
    outside: &[u8],
    stride: usize,
    view: [usize; 4],
    radius: usize,
) -> [usize; 3] {
    let [x0, y0, x1, y1] = view;
    let (w, h, k, z) = (classes.w, classes.h, classes.k, classes.z);
    let (pw, scale, surface) = (w + 2, classes.scale, classes.surface);
    out.frame
        .interior
        .reserve(out.surface_pixels / (stride * stride) + w + h);
    let mut flags = vec![0u8; w];
    let mut contour = [0usize; 3];
    for v in 0..h {
        let row = (v + 1) * pw;
        let s = &surface[row + 1..row + 1 + w];
        flags.fill(0);
        if v > 0 && v + 1 < h {
            let rows = &outside[row - pw..row + 2 * pw];
            boundary_flags(
                &mut flags,
                s,
                &rows[..pw],
                &rows[pw..2 * pw],
                &rows[2 * pw..],
            );
            if v == y0 || v + 1 == y1 {
                flags.fill(0);
            }
            for u in [x0, x1.wrapping_sub(1)] {
                if let Some(f) = flags.get_mut(u) {
                    *f = 0;
                }
            }
        }
        let zrow = &z[v * w..(v + 1) * w];
        for (u, _) in flags.iter().enumerate().filter(|(_, &f)| f != 0) {
            let class = classes.classify(u, v);
            if class == ContourClass::Mixed {
                // A flying pixel: neither boundary nor data point.
                out.mixed_pixels += 1;
                continue;
            }
            contour[class as usize] += 1;
            let on_stride = u % stride == 0 && v % stride == 0;
            if class != ContourClass::Edge && !on_stride {
                continue;
            }
            let z = match radius {
                0 => zrow[u] as f64,
                r => depth_noise::plane_depth(classes, u, v, r),
            };
            let point = k.back_project(u as f64, v as f64, z / scale);
            if class == ContourClass::Edge {
                out.frame.boundary.push(point);
                out.boundary_pixels.push([u as u32, v as u32]);
            } else {
                // On the stride: an interior point like its neighbours.
                out.frame.interior.push(point);
            }
        }
        if v % stride != 0 {
            continue;
        }
        for u in (0..w).step_by(stride) {
            if s[u] != 0 && flags[u] == 0 {
                let z = match radius {
                    0 => zrow[u] as f64,
                    r => depth_noise::smoothed_depth(classes, u, v, r),
                };
                out.frame
                    .interior
                    .push(k.back_project(u as f64, v as f64, z / scale));
            }
        }
    }
    contour
}

/// The smallest raw depth value within `min_depth` (1: 0 is no measurement).
fn min_raw_depth(opts: &ReadOptions) -> u16 {
    let Some(m) = opts.min_depth else {
        return 1;
    };
    let r = (m * opts.depth_scale).ceil();
    if r >= u16::MAX as f64 {
        u16::MAX
    } else {
        (r as u16).max(1)
    }
}

/// Step 3: the component taken as the sheet (a root run of `runs`) by the rules of
/// [`crate::boundary::region`], and its description (without contour counts). `z` holds the
/// candidates' raw depths, `valid` every valid pixel's (mask not applied), both `h` x `w`.
fn choose_component(
    z: &[u16],
    valid: &[u16],
    w: usize,
    h: usize,
    runs: &Runs,
    sizes: &[usize],
    opts: &ReadOptions,
) -> (usize, Option<Region>) {
    let label = component_labels(runs, w, h);
    let (front, back) = jump_sides(valid, &label, w, h, opts.jump_ratio as f32, sizes.len());
    let border = border_counts(&label, w, h, sizes.len());
    let roots: Vec<usize> = (0..sizes.len()).filter(|&r| sizes[r] > 0).collect();
    let rim = (2 * (w + h)) as f64;
    let cands: Vec<Candidate> = roots
        .iter()
        .map(|&r| Candidate {
            size: sizes[r],
            front: front[r],
            back: back[r],
            border: border[r] as f64 / rim,
        })
        .collect();
    let Some((ci, runner)) = choose(&cands) else {
        return (0, None);
    };
    let root = roots[ci];
    let total: usize = sizes.iter().sum();
    let min_size = ((super::region::MIN_SHARE * total as f64).ceil() as usize).max(1);
    let distance = median_depth(z, w, runs, root, sizes[root])
        .map_or(f64::NAN, |d| d as f64 / opts.depth_scale);
    let region = Region {
        size: sizes[root],
        distance,
        share: sizes[root] as f64 / (w * h) as f64,
        candidates: cands.iter().filter(|c| c.size >= min_size).count(),
        foreground: cands[ci].is_foreground(),
        runner_up: runner.map(|j| cands[j].size as f64 / cands[ci].size as f64),
        contour: [0; 3],
        mixed: 0,
        occluder: 0,
        depth_noise: None,
        smoothing_radius: 0,
        border: cands[ci].border,
    };
    (root, Some(region))
}

/// Step 3b: the component `chosen` of `runs` without the objects held against it
/// ([`occluder`]; `z` holds the candidates' raw depths, `step` the camera's step ratio and the
/// sensor's noise in raw units): the runs of what is left, the root of
/// its largest component, and the number of occluder pixels taken out. Unchanged (0) when there
/// is no such object.
fn without_attached_occluders(
    z: &[u16],
    w: usize,
    h: usize,
    (runs, chosen): (Runs, usize),
    jump: f32,
    step: occluder::Step,
) -> (Runs, usize, usize) {
    // The component's bounding box, as its own image.
    let spans = || runs.iter().filter(|&(_, r, _)| r == chosen);
    let (mut x0, mut y0, mut x1, mut y1) = (usize::MAX, usize::MAX, 0, 0);
    for (v, _, (s, e)) in spans() {
        (x0, y0, x1, y1) = (x0.min(s), y0.min(v), x1.max(e), y1.max(v + 1));
    }
    if x0 >= x1 || y0 >= y1 {
        return (runs, chosen, 0);
    }
    let bw = x1 - x0;
    let mut crop = vec![0u16; bw * (y1 - y0)];
    for (v, _, (s, e)) in spans() {
        let row = (v - y0) * bw;
        crop[row + s - x0..row + e - x0].copy_from_slice(&z[v * w + s..v * w + e]);
    }
    let Some(flags) = occluder::attached_occluders(&crop, bw, y1 - y0, step) else {
        return (runs, chosen, 0);
    };
    let mut region = vec![0u16; w * h];
    let mut removed = 0;
    for (v, (c, f)) in crop
        .chunks_exact(bw)
        .zip(flags.chunks_exact(bw))
        .enumerate()
    {
        let dst = &mut region[(y0 + v) * w + x0..(y0 + v) * w + x1];
        for ((d, &c), &f) in dst.iter_mut().zip(c).zip(f) {
            *d = if f != 0 { 0 } else { c };
            removed += (f != 0 && c != 0) as usize;
        }
    }
    let rest = depth_components(&region, w, h, jump);
    let sizes = rest.root_sizes();
    let root = (0..sizes.len()).max_by_key(|&r| (sizes[r], std::cmp::Reverse(r)));
    (rest, root.unwrap_or(0), removed)
}

/// A frame's interior keeps at least this many points: the stride is lowered on a frame whose
/// surface would keep fewer ([`thinned_stride`]). A 0.32 x 0.24 m sheet at 1 m on a 640x480
/// camera of 525 px covers 16,000-26,000 pixels, 4,000 and more at the default stride of 2,
/// and keeps it; the same sheet on a 320x240 camera (or at 2 m), about 5,000 pixels, or a
/// 0.16 x 0.12 m card at 1 m, keeps every pixel. Measured on generated 60-frame `bend`
/// sequences, seeds 1-3 (mean drift with the stride of 2 -> with every pixel): 320x240 2.24 ->
/// 1.58, 2.37 -> 1.78 and 2.72 -> 1.86 mm; with a hand at a corner 3.37 -> 2.76, 2.76 -> 2.20,
/// 3.20 -> 2.38 mm (RMS 0.89 -> 0.61, 0.96 -> 0.74, 0.79 -> 0.63 mm); the card 1.65 -> 1.51,
/// 1.52 -> 1.31, 1.48 -> 1.30 mm.
pub const MIN_THINNED_POINTS: usize = 2500;

/// The stride used on a surface of `pixels` pixels: `stride`, lowered (down to 1) while it
/// would keep fewer than [`MIN_THINNED_POINTS`] of them.
pub fn thinned_stride(stride: usize, pixels: usize) -> usize {
    let mut s = stride.max(1);
    while s > 1 && pixels / (s * s) < MIN_THINNED_POINTS {
        s -= 1;
    }
    s
}

/// Label of a pixel outside every component in [`component_labels`].
const NO_COMPONENT: u32 = u32::MAX;

/// Per pixel (`h` x `w`), the root run of its component, or [`NO_COMPONENT`].
fn component_labels(runs: &Runs, w: usize, h: usize) -> Vec<u32> {
    let mut label = vec![NO_COMPONENT; w * h];
    for (v, r, (s, e)) in runs.iter() {
        label[v * w + s..v * w + e].fill(r as u32);
    }
    label
}

/// Per root run (`roots` entries), the contour steps where its component is the nearer side of
/// a depth jump and those where it is the farther side. A step is a pair of 4-neighbours, both
/// valid, whose depths are not continuous (`jump` ratio). The jumps of a row are flagged first
/// by a branch-free loop over plain slices (it vectorises); only the rare flagged pairs are
/// then looked up.
fn jump_sides(
    valid: &[u16],
    label: &[u32],
    w: usize,
    h: usize,
    jump: f32,
    roots: usize,
) -> (Vec<usize>, Vec<usize>) {
    let (mut front, mut back) = (vec![0usize; roots], vec![0usize; roots]);
    let mut count = |i: usize, j: usize| {
        let (near, far) = if valid[i] < valid[j] { (i, j) } else { (j, i) };
        if label[near] != NO_COMPONENT {
            front[label[near] as usize] += 1;
        }
        if label[far] != NO_COMPONENT {
            back[label[far] as usize] += 1;
        }
    };
    let mut flags = vec![0u8; w];
    for v in 0..h {
        let row = &valid[v * w..(v + 1) * w];
        if w > 1 {
            jump_flags(&row[..w - 1], &row[1..], &mut flags[..w - 1], jump);
            for u in flagged(&flags[..w - 1]) {
                count(v * w + u, v * w + u + 1);
            }
        }
        if v + 1 < h {
            let below = &valid[(v + 1) * w..(v + 2) * w];
            jump_flags(row, below, &mut flags, jump);
            for u in flagged(&flags) {
                count(v * w + u, (v + 1) * w + u);
            }
        }
    }
    (front, back)
}

/// `flags[u]` = 1 when `a[u]` and `b[u]` are both valid (non-zero) and their depths jump:
/// `|a - b| > jump * min(a, b)`.
fn jump_flags(a: &[u16], b: &[u16], flags: &mut [u8], jump: f32) {
    for ((f, &x), &y) in flags.iter_mut().zip(a).zip(b) {
        let continuous = (x.abs_diff(y) as f32) <= jump * x.min(y) as f32;
        *f = ((x != 0) & (y != 0) & !continuous) as u8;
    }
}

/// Indices of the non-zero bytes of `flags`, skipping zeros 8 at a time.
fn flagged(flags: &[u8]) -> impl Iterator<Item = usize> + '_ {
    let mut u = 0;
    std::iter::from_fn(move || {
        u = skip(flags, u, 0);
        (u < flags.len()).then(|| {
            u += 1;
            u - 1
        })
    })
}

/// Per root run (`roots` entries), the number of its pixels on the image's border (each border
/// pixel counted once).
fn border_counts(label: &[u32], w: usize, h: usize, roots: usize) -> Vec<usize> {
    let mut border = vec![0usize; roots];
    let mut add = |i: usize| {
        if label[i] != NO_COMPONENT {
            border[label[i] as usize] += 1;
        }
    };
    for v in 0..h {
        if v == 0 || v + 1 == h {
            (v * w..(v + 1) * w).for_each(&mut add);
        } else {
            add(v * w);
            if w > 1 {
                add(v * w + w - 1);
            }
        }
    }
    border
}

/// The largest raw depth value within `max_depth`.
fn max_raw_depth(opts: &ReadOptions) -> u16 {
    let Some(m) = opts.max_depth else {
        return u16::MAX;
    };
    let r = (m * opts.depth_scale).floor();
    if r >= u16::MAX as f64 {
        u16::MAX
    } else if r >= 0.0 {
        r as u16
    } else {
        0
    }
}

/// Boundary flags of one image row that is neither the first nor the last: `flags[u]` = 1 when
/// pixel u is a surface pixel, not in the first or last column, with a 4-neighbour in the
/// outside region. `surface` and `flags` have the row's width w; `above`, `row` and `below` are
/// the padded outside flags (width w + 2) of the rows around and of the pixel.
fn boundary_flags(flags: &mut [u8], surface: &[u8], above: &[u8], row: &[u8], below: &[u8]) {
    let w = flags.len();
    if w < 3 || surface.len() < w || [above, row, below].iter().any(|r| r.len() < w + 2) {
        return;
    }
    let centre = flags[1..w - 1].iter_mut().zip(&surface[1..w - 1]);
    let sides = row[1..].iter().zip(&row[3..]);
    let vertical = above[2..].iter().zip(&below[2..]);
    for (((f, &c), (&l, &r)), (&a, &b)) in centre.zip(sides).zip(vertical) {
        *f = c & ((l | r | a | b) != 0) as u8;
    }
}

/// Run codes of one row of candidate depths: `code[u]` = 0 when pixel u is not a candidate, 1
/// when it starts a run, 2 when it continues the run of its left neighbour (depths continuous).
/// A separate function over plain slices, so that the loop vectorises.
fn run_codes(row: &[u16], code: &mut [u8], jump: f32) {
    if let (Some(c), Some(&d)) = (code.first_mut(), row.first()) {
        *c = (d != 0) as u8;
    }
    for ((c, &a), &b) in code.iter_mut().skip(1).zip(row).zip(row.iter().skip(1)) {
        let continuous = (a.abs_diff(b) as f32) <= jump * a.min(b) as f32;
        *c = (b != 0) as u8 * (1 + continuous as u8);
    }
}

/// Exact median raw depth of the component of root run `root` (`size` pixels): a histogram of
/// the high byte, then one of the low byte inside the median's bucket.
fn median_depth(z: &[u16], w: usize, runs: &Runs, root: usize, size: usize) -> Option<u16> {
    let spans = || runs.iter().filter(move |&(_, r, _)| r == root);
    let mut lanes = [[0u32; 256]; 4];
    for (v, _, (s, e)) in spans() {
        count_bytes(&z[v * w + s..v * w + e], &mut lanes, |d| {
            Some((d >> 8) as u8)
        });
    }
    let (bucket, below) = rank_bucket(&lanes, size / 2)?;
    let mut lanes = [[0u32; 256]; 4];
    for (v, _, (s, e)) in spans() {
        let in_bucket = |d: u16| (d >> 8 == bucket as u16).then_some(d as u8);
        count_bytes(&z[v * w + s..v * w + e], &mut lanes, in_bucket);
    }
    let (low, _) = rank_bucket(&lanes, size / 2 - below)?;
    Some(((bucket as u16) << 8) | low as u16)
}

/// Adds `key(d)` of every value to four interleaved byte histograms (so that runs of equal
/// values do not serialise the counting); values whose key is `None` are skipped.
fn count_bytes(values: &[u16], lanes: &mut [[u32; 256]; 4], key: impl Fn(u16) -> Option<u8>) {
    let [l0, l1, l2, l3] = lanes;
    let mut chunks = values.chunks_exact(4);
    for c in &mut chunks {
        for (lane, &d) in [&mut *l0, &mut *l1, &mut *l2, &mut *l3].into_iter().zip(c) {
            if let Some(b) = key(d) {
                lane[b as usize] += 1;
            }
        }
    }
    for &d in chunks.remainder() {
        if let Some(b) = key(d) {
            l0[b as usize] += 1;
        }
    }
}

/// The bin holding the value of rank `rank` (from 0) in the summed histograms, and the count
/// of values in the bins before it.
fn rank_bucket(lanes: &[[u32; 256]; 4], rank: usize) -> Option<(u8, usize)> {
    let mut seen = 0usize;
    for b in 0..256 {
        let c: usize = lanes.iter().map(|l| l[b] as usize).sum();
        if seen + c > rank {
            return Some((b as u8, seen));
        }
        seen += c;
    }
    None
}

#[cfg(test)]
mod tests {
    use super::*;

    const W: usize = 320;
    const H: usize = 240;

    /// A rectangle rotated by 12 degrees, centre (160, 120), half-sizes 90 x 60 px.
    struct Scene {
        depth: DepthImage,
        mask: Vec<u8>,
    }

    fn local(u: f64, v: f64) -> (f64, f64) {
        let (s, c) = 12f64.to_radians().sin_cos();
        let (dx, dy) = (u - 160.0, v - 120.0);
        (c * dx + s * dy, -s * dx + c * dy)
    }

    /// Distance inside the rectangle to its contour (negative outside), pixels.
    fn inside_distance(u: f64, v: f64) -> f64 {
        let (x, y) = local(u, v);
        (90.0 - x.abs()).min(60.0 - y.abs())
    }

    /// Sheet depth in millimetres: a tilted plane around 1 m.
    fn sheet_mm(u: f64, v: f64) -> f64 {
        1000.0 + 0.8 * (u - 160.0) + 0.4 * (v - 120.0)
    }

    fn in_hole(u: f64, v: f64) -> bool {
        let (x, y) = local(u, v);
        x.abs() <= 12.0 && y.abs() <= 8.0
    }

    fn scene() -> Scene {
        let mut depth = DepthImage::new(W, H);
        let mut mask = vec![0u8; W * H];
        for v in 0..H {
            for u in 0..W {
                let (uf, vf) = (u as f64, v as f64);
                let i = v * W + u;
                let d = inside_distance(uf, vf);
                let (x, y) = local(uf, vf);
                depth.data[i] = if d >= 0.0 {
                    if in_hole(uf, vf) {
                        // Left half of the hole: no data; right half: the wall seen through it.
                        if x < 0.0 {
                            0
                        } else {
                            2000
                        }
                    } else {
                        sheet_mm(uf, vf).round() as u16
                    }
                } else if x > 90.0 && x <= 91.5 && y.abs() < 48.0 {
                    // Flying pixels along the right edge, depth mixed between sheet and wall.
                    1200 + (v as u16 * 37) % 600
                } else {
                    2000
                };
                mask[i] = (d >= -3.0) as u8;
            }
        }
        Scene { depth, mask }
    }

    /// Default options but every pixel kept (the default stride thins the interior).
    fn full() -> ReadOptions {
        ReadOptions {
            stride: 1,
            ..ReadOptions::default()
        }
    }

    fn camera() -> Intrinsics {
        Intrinsics {
            width: W,
            height: H,
            fx: 300.0,
            fy: 300.0,
            cx: 159.5,
            cy: 119.5,
        }
    }

    fn check_sheet(seg: &RangeSegmentation) {
        assert_eq!(seg.boundary_pixels.len(), seg.frame.boundary.len());
        // Pixels with a 4-neighbour outside form an 8-connected contour: about 600 * cos(12 deg)
        // = 587 pixels for this rectangle.
        assert!(
            seg.boundary_pixels.len() > 570,
            "{} boundary",
            seg.boundary_pixels.len()
        );
        for (px, p) in seg.boundary_pixels.iter().zip(&seg.frame.boundary) {
            let (u, v) = (px[0] as f64, px[1] as f64);
            let d = inside_distance(u, v);
            assert!(
                (0.0..=1.0).contains(&d),
                "boundary pixel {px:?} at {d} px from the contour"
            );
            assert!(
                (p[2] - sheet_mm(u, v) / 1000.0).abs() < 6e-4,
                "depth {} at {px:?}",
                p[2]
            );
            let (x, y) = local(u, v);
            assert!(
                x.abs() > 16.0 || y.abs() > 12.0,
                "boundary pixel {px:?} next to the hole"
            );
        }
        let area = 180.0 * 120.0 - 24.0 * 16.0;
        let n = seg.frame.len() as f64;
        assert!(
            (n - area).abs() < 0.03 * area,
            "{n} points for an area of {area}"
        );
        assert!(
            seg.frame.all_points().all(|p| p[2] < 1.2),
            "a wall or flying point is in the frame"
        );
    }

    #[test]
    fn sheet_with_spilling_mask_and_flying_pixels() {
        let s = scene();
        let seg = range_frame(&s.depth, Some(&s.mask), &camera(), &full());
        check_sheet(&seg);
    }

    #[test]
    fn mixed_pixels_within_the_jump_ratio_are_dropped() {
        // Every third pixel just beyond the left edge is a flying pixel 15 mm behind the sheet:
        // within the jump ratio (3 %), it joins the sheet at its contour.
        let mut s = scene();
        let mut planted = 0;
        for v in 0..H {
            for u in 0..W {
                let (x, y) = local(u as f64, v as f64);
                if (-91.0..-90.0).contains(&x) && y.abs() < 48.0 && v % 3 == 0 {
                    s.depth.data[v * W + u] = (sheet_mm(u as f64, v as f64) + 15.0).round() as u16;
                    planted += 1;
                }
            }
        }
        let k = camera();
        let seg = range_frame(&s.depth, Some(&s.mask), &k, &full());
        assert!(
            seg.mixed_pixels * 10 >= planted * 9,
            "{} of {planted} dropped",
            seg.mixed_pixels
        );
        // Those left are the only points, boundary or data, off the sheet's plane.
        let off = seg
            .frame
            .all_points()
            .filter(|p| {
                let (u, v) = (k.fx * p[0] / p[2] + k.cx, k.fy * p[1] / p[2] + k.cy);
                (p[2] - sheet_mm(u.round(), v.round()) / 1000.0).abs() > 1e-3
            })
            .count();
        assert!(seg.mixed_pixels <= planted, "{} dropped", seg.mixed_pixels);
        assert!(
            off + seg.mixed_pixels <= planted,
            "{off} points off the sheet"
        );
        // The clean scene has none, and the same contour but for the planted pixels.
        let clean = range_frame(&scene().depth, Some(&s.mask), &k, &full());
        assert_eq!(clean.mixed_pixels, 0);
        let (n, n0) = (seg.frame.boundary.len(), clean.frame.boundary.len());
        assert!(
            n + planted >= n0 && n <= n0 + planted,
            "{n} boundary points, clean {n0}"
        );
    }

    #[test]
    fn without_mask_the_sheet_wins_over_the_wall() {
        let s = scene();
        let seg = range_frame(&s.depth, None, &camera(), &full());
        check_sheet(&seg);
    }

    #[test]
    fn stride_thins_the_interior_only() {
        let s = scene();
        let k = camera();
        let all = range_frame(&s.depth, Some(&s.mask), &k, &full());
        // (At 3 this surface would keep fewer than MIN_THINNED_POINTS: see the test below.)
        let opts = ReadOptions {
            stride: 2,
            ..full()
        };
        let thin = range_frame(&s.depth, Some(&s.mask), &k, &opts);
        assert_eq!(thin.boundary_pixels, all.boundary_pixels);
        let ratio = thin.frame.interior.len() as f64 / all.frame.interior.len() as f64;
        assert!((ratio - 1.0 / 4.0).abs() < 0.02, "{ratio}");
    }

    /// A 60x40 image of a sheet at 1 m over `columns` and rows 5-34, a wall at 2 m elsewhere,
    /// and its camera.
    fn sheet_on_wall(columns: std::ops::Range<usize>) -> (DepthImage, Intrinsics) {
        let mut depth = DepthImage::new(60, 40);
        for v in 0..40 {
            for u in 0..60 {
                let sheet = columns.contains(&u) && (5..35).contains(&v);
                depth.data[v * 60 + u] = if sheet { 1000 } else { 2000 };
            }
        }
        let k = Intrinsics {
            width: 60,
            height: 40,
            fx: 50.0,
            fy: 50.0,
            cx: 29.5,
            cy: 19.5,
        };
        (depth, k)
    }

    #[test]
    fn max_depth_and_image_border() {
        // A sheet at 1 m covering the left part of the image, wall at 2 m, cut by max_depth.
        let (depth, k) = sheet_on_wall(0..30);
        let opts = ReadOptions {
            max_depth: Some(1.5),
            ..full()
        };
        let seg = range_frame(&depth, None, &k, &opts);
        assert_eq!(seg.candidate_pixels, 30 * 30);
        assert_eq!(seg.frame.len(), 30 * 30);
        for px in &seg.boundary_pixels {
            assert!(px[0] > 0, "pixel on the image border flagged: {px:?}");
            assert!(px[0] == 29 || px[1] == 5 || px[1] == 34, "{px:?}");
        }
        assert_eq!(seg.boundary_pixels.len(), 29 + 29 + 28);
        let none = ReadOptions {
            max_depth: Some(0.5),
            ..full()
        };
        assert!(range_frame(&depth, None, &k, &none).frame.is_empty());
    }

    #[test]
    fn region_of_interest_edges_are_not_the_sheets_edge() {
        // A sheet at 1 m over columns 10-49 and rows 5-34 of a 60x40 image, wall at 2 m. A
        // region of interest over columns 20-59 and rows 0-29 cuts it at column 20 and row 29:
        // the sheet continues beyond the view there, as beyond the image's own border.
        let (depth, k) = sheet_on_wall(10..50);
        let opts = ReadOptions {
            max_depth: Some(1.5),
            roi: Some([20, 0, 60, 30]),
            ..full()
        };
        let seg = range_frame(&depth, None, &k, &opts);
        assert_eq!(seg.candidate_pixels, 30 * 25);
        assert_eq!(seg.frame.len(), 30 * 25);
        for px in &seg.boundary_pixels {
            assert!(
                px[0] > 20 && px[1] < 29,
                "pixel on the region's edge flagged: {px:?}"
            );
            assert!(px[0] == 49 || px[1] == 5, "{px:?}");
        }
        // The top edge (row 5, columns 21-49) and the right edge (column 49, rows 6-28).
        assert_eq!(seg.boundary_pixels.len(), 29 + 23);
    }

    #[test]
    fn speckle_and_odd_inputs() {
        let mut depth = DepthImage::new(20, 20);
        for v in 5..15 {
            for u in 5..15 {
                depth.data[v * 20 + u] = 800;
            }
        }
        // A one-pixel spur sticking out of the square.
        depth.data[10 * 20 + 15] = 800;
        depth.data[10 * 20 + 16] = 800;
        let k = Intrinsics {
            width: 20,
            height: 20,
            fx: 20.0,
            fy: 20.0,
            cx: 9.5,
            cy: 9.5,
        };
        let seg = range_frame(&depth, Some(&[1; 7]), &k, &full());
        assert!(seg.frame.is_empty());
        let seg = range_frame(&depth, None, &k, &full());
        assert_eq!(seg.surface_pixels, 100 + 1);
        assert!(!seg.boundary_pixels.contains(&[16, 10]));
        let short = DepthImage {
            width: 20,
            height: 20,
            data: vec![500; 10],
        };
        assert_eq!(range_frame(&short, None, &k, &full()).candidate_pixels, 10);
        let empty = DepthImage::new(0, 0);
        assert!(range_frame(&empty, None, &k, &full()).frame.is_empty());
    }

    #[test]
    fn a_bent_sheet_on_a_wide_camera_has_no_occluder() {
        // Frame 22 of a generated `bend` seen by a 512x424 camera of 365 px (a Kinect v2's
        // depth camera): its flank tilts past 56 degrees, which a step of 0.8 % of the depth
        // cuts on this camera; the step ratio scaled to the pixel footprint does not (before
        // it, 347 pixels of the sheet were taken out as an occluder, 13 mm of drift).
        use crate::synth::{generate_frame, SynthKind, SynthOptions};
        let k = Intrinsics {
            width: 512,
            height: 424,
            fx: 365.0,
            fy: 365.0,
            cx: 255.5,
            cy: 211.5,
        };
        let opts = SynthOptions {
            camera: k,
            ..SynthOptions::default()
        };
        let f = generate_frame(SynthKind::Bend, &opts, 22).expect("the frame");
        let depth = DepthImage {
            width: k.width,
            height: k.height,
            data: f.depth,
        };
        let seg = range_frame(&depth, Some(&f.mask), &k, &ReadOptions::default());
        let region = seg.region.expect("the sheet's region");
        assert_eq!(region.occluder, 0);
        assert!(region.size > 8000, "{} pixels", region.size);
    }

    #[test]
    fn the_stride_keeps_a_small_surface_whole() {
        assert_eq!(thinned_stride(2, 20_000), 2);
        assert_eq!(thinned_stride(2, 4 * MIN_THINNED_POINTS), 2);
        assert_eq!(thinned_stride(2, 4 * MIN_THINNED_POINTS - 1), 1);
        assert_eq!(thinned_stride(3, 5 * MIN_THINNED_POINTS), 2);
        assert_eq!(thinned_stride(3, 100), 1);
        assert_eq!(thinned_stride(0, 100_000), 1);
        // The surface of the test scene (about 21,000 pixels) at a stride of 4 would keep about
        // 1,300 points: it is kept at 2, and every kept interior pixel is on that stride.
        let s = scene();
        let opts = ReadOptions {
            stride: 4,
            ..ReadOptions::default()
        };
        let seg = range_frame(&s.depth, Some(&s.mask), &camera(), &opts);
        assert_eq!(seg.stride, 2);
        let k = camera();
        let interior = seg.frame.interior.len();
        assert!(interior >= MIN_THINNED_POINTS, "{interior} interior points");
        for p in &seg.frame.interior {
            let (u, v) = k.pixel(*p).expect("in view");
            assert!(u % 2 == 0 && v % 2 == 0, "({u}, {v}) off the stride");
        }
    }
}
