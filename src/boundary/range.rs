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
//! Steps 1 to 3 (candidates, components, the sheet's component) are in
//! `boundary/components.rs`; the tests in `boundary/range_tests.rs`.

use super::components::{
    candidate_depths, choose_component, depth_components, without_attached_occluders,
};
use super::contour::{ContourClass, ContourContext};
use super::mask_edge::{self, InsetSides};
use super::occluder;
use super::region::Region;
use super::runs::Runs;
use super::{depth_levels, depth_noise};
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
    /// Boundary points moved out of the mask to the sheet's depth edge ([`mask_edge`]).
    pub to_depth_edge: usize,
    /// The mask's inset from the depth edge on opposite sides, pixels, when both are inset
    /// ([`mask_edge::inset_all_round`]): left where the mask puts it.
    pub inset_all_round: Option<f64>,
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
    let on_surface = context(images, &surface, k, opts);
    let raw_noise = depth_noise::noise_estimate(&on_surface, stride);
    let levels = depth_levels::measure(&on_surface, stride);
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
            min_thickness: occluder::MIN_THICKNESS,
            levels,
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
        // Depths on levels wider than the noise are averaged as that noise would be.
        let spacing = levels.typical_spacing().unwrap_or(0.0) / opts.depth_scale;
        depth_noise::smoothing_radius(noise.max(spacing)).max(opts.min_smoothing_radius)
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
        r.to_depth_edge = out.to_depth_edge;
        r.inset_all_round = out.inset_all_round;
        r.depth_noise = Some(noise);
        r.depth_levels = levels.typical_spacing().map(|s| s / opts.depth_scale);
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
/// are boundary points, each moved out to the sheet's depth edge on the sides where the mask
/// lies inside it ([`mask_edge`]). Surface pixels on the first or last row or column of `view`
/// (the image, or the region of interest) are not boundary: the sheet may continue beyond the
/// view. With `radius > 0` the interior points' depths are averaged over `(2 radius + 1)^2`
/// pixels ([`depth_noise::smoothed_depth`]) and the contour pixels' taken from a plane fitted to
/// the sheet pixels around them ([`depth_noise::plane_depth`]). Returns the contour counts per
/// [`ContourClass`].
fn collect_points(
    out: &mut RangeSegmentation,
    classes: &ContourContext<'_>,
    outside: &[u8],
    stride: usize,
    view: [usize; 4],
    radius: usize,
) -> [usize; 3] {
    let (w, h, k, z) = (classes.w, classes.h, classes.k, classes.z);
    let (pw, scale, surface) = (w + 2, classes.scale, classes.surface);
    out.frame
        .interior
        .reserve(out.surface_pixels / (stride * stride) + w + h);
    let contour_pixels = contour_pixels(classes, outside, view);
    let means = mask_edge::side_means(
        contour_pixels
            .iter()
            .filter(|p| p.class == ContourClass::Edge)
            .map(|p| &p.insets),
    );
    let inset = InsetSides::of(&means);
    out.inset_all_round = mask_edge::inset_all_round(&means);
    let mut counts = [0usize; 3];
    let mut on_contour = vec![false; w];
    let mut next = contour_pixels.iter().peekable();
    for v in 0..h {
        let row = (v + 1) * pw;
        let s = &surface[row + 1..row + 1 + w];
        let zrow = &z[v * w..(v + 1) * w];
        on_contour.fill(false);
        while let Some(p) = next.next_if(|p| p.v == v) {
            let (u, class) = (p.u, p.class);
            on_contour[u] = true;
            if class == ContourClass::Mixed {
                // A flying pixel: neither boundary nor data point.
                out.mixed_pixels += 1;
                continue;
            }
            counts[class as usize] += 1;
            let on_stride = u % stride == 0 && v % stride == 0;
            if class != ContourClass::Edge && !on_stride {
                continue;
            }
            // An edge pixel inside the depth edge gives its point at the last pixel before it.
            let moved = (class == ContourClass::Edge && inset.any())
                .then(|| inset.moved(u, v, &p.insets))
                .flatten();
            let (x, y, z) = match (moved, radius) {
                (Some((x, y)), 0) => (x, y, classes.valid[y * w + x] as f64),
                (Some((x, y)), r) => (x, y, depth_noise::plane_depth_unmasked(classes, x, y, r)),
                (None, 0) => (u, v, zrow[u] as f64),
                (None, r) => (u, v, depth_noise::plane_depth(classes, u, v, r)),
            };
            out.to_depth_edge += moved.is_some() as usize;
            let point = k.back_project(x as f64, y as f64, z / scale);
            if class == ContourClass::Edge {
                out.frame.boundary.push(point);
                out.boundary_pixels.push([x as u32, y as u32]);
            } else {
                // On the stride: an interior point like its neighbours.
                out.frame.interior.push(point);
            }
        }
        if v % stride != 0 {
            continue;
        }
        for u in (0..w).step_by(stride) {
            if s[u] != 0 && !on_contour[u] {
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
    counts
}

/// A pixel of the sheet's outer contour, its class and, for the physical edge, its insets from
/// the depth edge ([`mask_edge::insets`]; none for the other classes).
struct ContourPixel {
    u: usize,
    v: usize,
    class: ContourClass,
    insets: mask_edge::Insets,
}

/// The contour pixels of step 6, row-major: surface pixels with a 4-neighbour in the `outside`
/// region, but not on the first or last row or column of `view`.
fn contour_pixels(
    classes: &ContourContext<'_>,
    outside: &[u8],
    view: [usize; 4],
) -> Vec<ContourPixel> {
    let [x0, y0, x1, y1] = view;
    let (w, h, pw, surface) = (classes.w, classes.h, classes.w + 2, classes.surface);
    let mut flags = vec![0u8; w];
    let mut pixels = Vec::new();
    for v in 1..h.saturating_sub(1) {
        if v == y0 || v + 1 == y1 {
            continue;
        }
        let row = (v + 1) * pw;
        let rows = &outside[row - pw..row + 2 * pw];
        flags.fill(0);
        boundary_flags(
            &mut flags,
            &surface[row + 1..row + 1 + w],
            &rows[..pw],
            &rows[pw..2 * pw],
            &rows[2 * pw..],
        );
        for u in [x0, x1.wrapping_sub(1)] {
            if let Some(f) = flags.get_mut(u) {
                *f = 0;
            }
        }
        for (u, _) in flags.iter().enumerate().filter(|(_, &f)| f != 0) {
            let class = classes.classify(u, v);
            let insets = match class {
                ContourClass::Edge => mask_edge::insets(classes, u, v, view),
                _ => [None; 4],
            };
            pixels.push(ContourPixel {
                u,
                v,
                class,
                insets,
            });
        }
    }
    pixels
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
