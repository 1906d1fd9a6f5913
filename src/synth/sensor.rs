//! The simulated range sensor: exact rendering of the true mesh, then the artefacts of a real one.
//!
//! [`render`] ray-casts every pixel centre (integer coordinates, OpenCV pinhole) against the dense
//! truth mesh with a z-buffer, in front of an optional wall facing the camera. [`noisy_scan`] adds,
//! in this order: flying pixels at the silhouette (with a wall only: each pixel beside the depth
//! edge takes, with probability 0.5, a depth mixed between sheet and wall), Gaussian depth noise
//! with sigma = `depth_noise_mm * (z / 1 m)^2`, two to four disks of missing data on the sheet
//! (0.6 to 1.5 cm radius), 0.5% outlier pixels with a random depth, optionally a structured-light
//! sensor's disparity quantisation (depth levels `step_mm * (z / 1 m)^2` apart), quantisation to millimetres,
//! optionally first the foreground widened at depth edges by a few pixels ([`widened`]),
//! and a mask whose border is jittered by up to 2 px with an occasional blob (2 to 5 px radius)
//! spilling out or biting in. [`exact_scan`] only quantises.

use super::mask::{disk, neighbours, noisy_mask};
use super::rng::Rng;
use crate::grid::{vec3, Grid};
use crate::io::intrinsics::Intrinsics;

/// Closest depth at which a triangle is still rendered, metres.
const NEAR: f64 = 0.01;
/// Tolerance of the inside test in barycentric units: shared edges are covered by both triangles.
const EDGE_EPS: f64 = 1e-9;
/// Probability that a pixel beside the silhouette's depth edge becomes a flying pixel.
const FLYING_PROBABILITY: f64 = 0.5;
/// Share of pixels replaced by an outlier.
const OUTLIER_RATE: f64 = 0.005;
/// Depth range of the outliers, metres.
const OUTLIER_DEPTH: [f64; 2] = [0.4, 2.2];
/// Radius range of the holes on the sheet, metres on the sheet.
const HOLE_RADIUS: [f64; 2] = [0.006, 0.015];

/// Independent random streams, one per artefact.
const STREAM_FLYING: u64 = 1;
const STREAM_NOISE: u64 = 2;
const STREAM_HOLES: u64 = 3;
const STREAM_OUTLIERS: u64 = 4;
/// The mask's stream, used by [`noisy_mask`].
pub(crate) const STREAM_MASK: u64 = 5;

/// The exact rendering of one frame. Images are row-major, `height` rows of `width` pixels.
#[derive(Debug, Clone, PartialEq)]
pub struct Render {
    /// Image width, pixels.
    pub width: usize,
    /// Image height, pixels.
    pub height: usize,
    /// Depth (z) of the nearest surface on each pixel's ray, metres; 0 where the ray hits nothing.
    pub depth: Vec<f64>,
    /// True where that surface is the sheet.
    pub sheet: Vec<bool>,
    /// Texture coordinates `(u, v)` in [0, 1] of the truth grid (`u` along its columns) at the
    /// pixel's sheet point; NaN where the pixel does not see the sheet.
    pub uv: Vec<[f64; 2]>,
}

/// What the sensor delivers for one frame. Images are row-major, `height` rows of `width` pixels.
#[derive(Debug, Clone, PartialEq)]
pub struct Scan {
    /// Depth, millimetres, 0 = no measurement.
    pub depth: Vec<u16>,
    /// The sheet's mask as segmented by the sensor, 0 or 255.
    pub mask: Vec<u8>,
    /// The true silhouette of the sheet, 0 or 255.
    pub silhouette: Vec<u8>,
}

/// Renders the triangles of `truth` (camera frame, metres) with a z-buffer in front of a wall at
/// depth `wall` (metres; `None`: nothing behind the sheet). The depth of a pixel is the exact z of
/// its ray's intersection with the nearest triangle.
pub fn render(truth: &Grid, k: &Intrinsics, wall: Option<f64>) -> Render {
    let (w, h) = (k.width, k.height);
    let mut zbuf = vec![wall.unwrap_or(f64::INFINITY); w * h];
    let mut sheet = vec![false; w * h];
    let mut uvs = vec![[f64::NAN; 2]; w * h];
    let grid_uv = truth.uvs();
    for f in truth.faces() {
        let [ta, tb, tc] = f.map(|i| grid_uv[i]);
        let [a, b, c] = f.map(|i| truth.positions[i]);
        if a[2] <= NEAR || b[2] <= NEAR || c[2] <= NEAR {
            continue;
        }
        let uv = [a, b, c].map(|p| k.project(p).unwrap_or([f64::NAN; 2]));
        let lo = |i: usize| uv[0][i].min(uv[1][i]).min(uv[2][i]);
        let hi = |i: usize| uv[0][i].max(uv[1][i]).max(uv[2][i]);
        let (u0, u1) = (
            (lo(0) - 1e-6).ceil().max(0.0),
            (hi(0) + 1e-6).floor().min(w as f64 - 1.0),
        );
        let (v0, v1) = (
            (lo(1) - 1e-6).ceil().max(0.0),
            (hi(1) + 1e-6).floor().min(h as f64 - 1.0),
        );
        if !(u0 <= u1 && v0 <= v1) {
            continue;
        }
        // Moller-Trumbore from the camera centre: only the direction changes per pixel.
        let e1 = vec3::sub(b, a);
        let e2 = vec3::sub(c, a);
        let tvec = vec3::scale(a, -1.0);
        let qvec = vec3::cross(tvec, e1);
        for v in v0 as usize..=v1 as usize {
            for u in u0 as usize..=u1 as usize {
                let d = [(u as f64 - k.cx) / k.fx, (v as f64 - k.cy) / k.fy, 1.0];
                let pvec = vec3::cross(d, e2);
                let det = vec3::dot(e1, pvec);
                if det.abs() < 1e-18 {
                    continue;
                }
                let inv = 1.0 / det;
                let bu = vec3::dot(tvec, pvec) * inv;
                let bv = vec3::dot(d, qvec) * inv;
                if bu < -EDGE_EPS || bv < -EDGE_EPS || bu + bv > 1.0 + EDGE_EPS {
                    continue;
                }
                // The ray's direction has z = 1, so its parameter is the depth.
                let z = vec3::dot(e2, qvec) * inv;
                let i = v * w + u;
                if z > NEAR && z < zbuf[i] {
                    zbuf[i] = z;
                    sheet[i] = true;
                    let ba = 1.0 - bu - bv;
                    uvs[i] = [0, 1].map(|d| ba * ta[d] + bu * tb[d] + bv * tc[d]);
                }
            }
        }
    }
    let depth = zbuf
        .into_iter()
        .map(|z| if z.is_finite() { z } else { 0.0 })
        .collect();
    Render {
        width: w,
        height: h,
        depth,
        sheet,
        uv: uvs,
    }
}

/// Depth in metres to the images' millimetres, rounded; 0 for no or non-positive depth.
pub fn quantise(z: f64) -> u16 {
    if z > 0.0 {
        (z * super::DEPTH_SCALE).round().min(u16::MAX as f64) as u16
    } else {
        0
    }
}

fn to_mask(sheet: &[bool]) -> Vec<u8> {
    sheet.iter().map(|&s| if s { 255 } else { 0 }).collect()
}

/// The scan of a perfect sensor: exact depth quantised to millimetres, exact mask.
pub fn exact_scan(render: &Render) -> Scan {
    let silhouette = to_mask(&render.sheet);
    Scan {
        depth: render.depth.iter().map(|&z| quantise(z)).collect(),
        mask: silhouette.clone(),
        silhouette,
    }
}

/// The depth artefacts' sizes at 1 m, millimetres.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Noise {
    /// Standard deviation of the depth noise.
    pub depth_mm: f64,
    /// Spacing of the disparity-quantised depth levels (0: none).
    pub step_mm: f64,
    /// Foreground widening at the sheet's depth edges, pixels (0: none; [`widened`]).
    pub edge_widening_px: usize,
}

/// The sheet's depth edges widened onto the background by `px` pixels, as structured-light and
/// stereo sensors widen the foreground: `px` times, every pixel that sees something farther
/// than a 4-neighbour of the sheet (or one already widened) by more than 3 %, or nothing, takes
/// that neighbour's depth. Returns the depths and the pixels that now show the sheet's depth.
pub fn widened(render: &Render, px: usize) -> (Vec<f64>, Vec<bool>) {
    let (w, h) = (render.width, render.height);
    let mut z = render.depth.clone();
    let mut front = render.sheet.clone();
    for _ in 0..px {
        let before = (z.clone(), front.clone());
        for v in 0..h {
            for u in 0..w {
                let i = v * w + u;
                if before.1[i] {
                    continue;
                }
                let nearer = neighbours(u, v, w, h)
                    .filter(|&j| before.1[j])
                    .filter(|&j| before.0[i] <= 0.0 || before.0[i] > 1.03 * before.0[j])
                    .min_by(|&a, &b| before.0[a].total_cmp(&before.0[b]));
                if let Some(j) = nearer {
                    z[i] = before.0[j];
                    front[i] = true;
                }
            }
        }
    }
    (z, front)
}

/// `z` (metres) on the nearest level of a disparity quantisation whose levels are `step_mm`
/// apart at 1 m: the disparity `1 / z` rounded to multiples of `step_mm / 1000` per metre.
pub fn disparity_level(z: f64, step_mm: f64) -> f64 {
    let step = step_mm / super::DEPTH_SCALE;
    if z > 0.0 && step > 0.0 {
        1.0 / ((1.0 / (z * step)).round().max(1.0) * step)
    } else {
        z
    }
}

/// The scan of a realistic sensor (see the module documentation). `seed` and `frame` select the
/// random streams: the same values give the same scan. `k` is the camera of `render`.
pub fn noisy_scan(render: &Render, k: &Intrinsics, noise: Noise, seed: u64, frame: u64) -> Scan {
    let (w, h) = (render.width, render.height);
    // The rendering itself, or its widened copy (made only when asked for).
    let widened_edges =
        (noise.edge_widening_px > 0).then(|| widened(render, noise.edge_widening_px));
    let (exact, sheet) = match &widened_edges {
        Some((z, front)) => (z, front),
        None => (&render.depth, &render.sheet),
    };
    let mut z = exact.clone();

    // Flying pixels: a depth between the two sides of the sheet's depth edge.
    let mut rng = Rng::for_stream(seed, STREAM_FLYING, frame);
    for v in 0..h {
        for u in 0..w {
            let i = v * w + u;
            if exact[i] <= 0.0 {
                continue;
            }
            let other = neighbours(u, v, w, h).find(|&j| sheet[j] != sheet[i] && exact[j] > 0.0);
            if let Some(j) = other {
                if rng.chance(FLYING_PROBABILITY) {
                    let alpha = rng.uniform();
                    z[i] = alpha * exact[i] + (1.0 - alpha) * exact[j];
                }
            }
        }
    }

    let mut rng = Rng::for_stream(seed, STREAM_NOISE, frame);
    let sigma_at_1m = noise.depth_mm / super::DEPTH_SCALE;
    for zi in z.iter_mut().filter(|zi| **zi > 0.0) {
        *zi += sigma_at_1m * *zi * *zi * rng.gaussian();
    }

    // Holes: disks of missing data on the sheet, sized in metres on the sheet.
    let sheet_pixels: Vec<usize> = (0..w * h).filter(|&i| sheet[i]).collect();
    let mut rng = Rng::for_stream(seed, STREAM_HOLES, frame);
    if !sheet_pixels.is_empty() {
        for _ in 0..2 + rng.below(3) {
            let c = sheet_pixels[rng.below(sheet_pixels.len())];
            let radius = rng.range(HOLE_RADIUS[0], HOLE_RADIUS[1]) * k.fx / exact[c];
            disk((c % w) as f64, (c / w) as f64, radius, w, h, |j| {
                if sheet[j] {
                    z[j] = 0.0;
                }
            });
        }
    }

    let mut rng = Rng::for_stream(seed, STREAM_OUTLIERS, frame);
    for zi in z.iter_mut() {
        if rng.chance(OUTLIER_RATE) {
            *zi = rng.range(OUTLIER_DEPTH[0], OUTLIER_DEPTH[1]);
        }
    }

    let silhouette = to_mask(&render.sheet);
    let mask = noisy_mask(&silhouette, w, h, seed, frame);
    Scan {
        depth: z
            .iter()
            .map(|&zi| quantise(disparity_level(zi, noise.step_mm)))
            .collect(),
        mask,
        silhouette,
    }
}

/// Back-projects the valid depth pixels (millimetres, non-zero) inside `mask` (non-zero) to
/// camera-frame points in metres, shape (N, 3), with each point's `contour` flag (length N).
pub fn point_cloud(
    depth: &[u16],
    mask: &[u8],
    contour: &[bool],
    k: &Intrinsics,
) -> (Vec<[f64; 3]>, Vec<bool>) {
    let mut points = Vec::new();
    let mut boundary = Vec::new();
    for v in 0..k.height {
        for u in 0..k.width {
            let i = v * k.width + u;
            if mask[i] != 0 && depth[i] != 0 {
                let z = depth[i] as f64 / super::DEPTH_SCALE;
                points.push(k.back_project(u as f64, v as f64, z));
                boundary.push(contour[i]);
            }
        }
    }
    (points, boundary)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geometry::triangle::TriangleMesh;
    use crate::synth::mask::outer_contour;
    use crate::synth::{surface::SurfaceFrame, SynthKind, SynthOptions, WALL_DEPTH};

    fn truth(kind: SynthKind, frame: usize) -> (Grid, Intrinsics) {
        let o = SynthOptions::default();
        let s = SurfaceFrame::new(kind, frame, o.sheet_width, o.sheet_height);
        (s.grid(o.truth_rows, o.truth_cols), o.camera)
    }

    #[test]
    fn exact_depth_lies_on_the_true_surface() {
        for kind in SynthKind::ALL {
            for frame in [0, 13] {
                let (g, k) = truth(kind, frame);
                let r = render(&g, &k, Some(WALL_DEPTH));
                let scan = exact_scan(&r);
                let mesh = TriangleMesh::from_grid(&g);
                let mut on_sheet = 0;
                for v in 0..k.height {
                    for u in 0..k.width {
                        let i = v * k.width + u;
                        if !r.sheet[i] {
                            assert_eq!(scan.depth[i], 1800);
                            assert_eq!(scan.silhouette[i], 0);
                            continue;
                        }
                        on_sheet += 1;
                        let (uf, vf) = (u as f64, v as f64);
                        let exact = k.back_project(uf, vf, r.depth[i]);
                        assert!(mesh.nearest(exact).unwrap().distance < 1e-9);
                        let p = k.back_project(uf, vf, scan.depth[i] as f64 / 1000.0);
                        let ray = vec3::norm([(uf - k.cx) / k.fx, (vf - k.cy) / k.fy, 1.0]);
                        let d = mesh.nearest(p).unwrap().distance;
                        assert!(d <= 0.0005 * ray + 1e-9, "{kind} frame {frame}: {d} m off");
                    }
                }
                assert!(on_sheet > 10_000, "{kind}: {on_sheet} sheet pixels");
                assert_eq!(scan.mask, scan.silhouette);
            }
        }
    }

    #[test]
    fn silhouette_covers_the_sheet() {
        // The roll hides its ends behind itself by design.
        for kind in SynthKind::ALL.into_iter().filter(|&k| k != SynthKind::Roll) {
            let (g, k) = truth(kind, 5);
            let r = render(&g, &k, None);
            for i in 1..g.rows - 1 {
                for j in 1..g.cols - 1 {
                    let uv = k.project(g.at(i, j)).unwrap();
                    let (u, v) = (uv[0].round() as usize, uv[1].round() as usize);
                    assert!(
                        r.sheet[v * k.width + u],
                        "{kind}: vertex ({i}, {j}) not covered"
                    );
                }
            }
            let covered = r.sheet.iter().filter(|&&s| s).count();
            assert_eq!(covered, r.depth.iter().filter(|&&z| z > 0.0).count());
        }
    }

    const NOISE: Noise = Noise {
        depth_mm: 1.0,
        step_mm: 0.0,
        edge_widening_px: 0,
    };

    #[test]
    fn widened_edges_give_the_background_beside_the_sheet_its_depth() {
        let (truth, k) = truth(SynthKind::Flat, 0);
        let r = render(&truth, &k, Some(1.8));
        let (z, front) = widened(&r, 2);
        let sheet = r.sheet.iter().filter(|&&s| s).count();
        let grown = front.iter().filter(|&&s| s).count() - sheet;
        // Two rings round a sheet of about 168 x 126 pixels (perimeter about 590).
        assert!((1000..1400).contains(&grown), "{grown}");
        for i in (0..z.len()).filter(|&i| front[i] && !r.sheet[i]) {
            assert!(z[i] > 0.5 && z[i] < 1.5, "{}", z[i]); // the sheet, not the wall at 1.8 m
        }
        assert!(r.sheet.iter().zip(&front).all(|(&s, &f)| !s || f));
    }

    #[test]
    fn disparity_levels_are_spaced_with_the_square_of_the_depth() {
        assert_eq!(disparity_level(1.234, 0.0), 1.234);
        for (z, spacing) in [(1.0, 2.9e-3), (2.0, 11.6e-3), (0.5, 0.725e-3)] {
            let level = disparity_level(z, 2.9);
            assert!((level - z).abs() <= 0.51 * spacing, "{z} m -> {level} m");
            let next = disparity_level(level + 1.01 * spacing, 2.9);
            assert!(
                (next - level - spacing).abs() < 0.05 * spacing,
                "{z} m: {next}"
            );
        }
    }

    #[test]
    fn noisy_scan_has_the_artefacts() {
        let (g, k) = truth(SynthKind::Bend, 3);
        let r = render(&g, &k, Some(WALL_DEPTH));
        let s = noisy_scan(&r, &k, NOISE, 1, 3);
        assert_eq!(s, noisy_scan(&r, &k, NOISE, 1, 3));
        assert_ne!(s.depth, noisy_scan(&r, &k, NOISE, 2, 3).depth);
        let (w, h) = (k.width, k.height);
        let contour = outer_contour(&s.silhouette, w, h);
        let edge: Vec<bool> = (0..w * h)
            .map(|i| neighbours(i % w, i / w, w, h).any(|j| r.sheet[j] != r.sheet[i]))
            .collect();
        let err = |i: usize| s.depth[i] as f64 / 1000.0 - r.depth[i];
        let (mut holes, mut sheet, mut flying, mut edges, mut outliers) = (0, 0, 0, 0, 0);
        let mut residuals = Vec::new();
        for (i, &on_edge) in edge.iter().enumerate() {
            if on_edge {
                edges += 1;
                flying += (err(i).abs() > 0.03) as usize;
            } else if r.sheet[i] {
                sheet += 1;
                if s.depth[i] == 0 {
                    holes += 1;
                } else if err(i).abs() > 0.05 {
                    outliers += 1;
                } else {
                    residuals.push(err(i) / (r.depth[i] * r.depth[i]));
                }
            }
        }
        let hole_share = holes as f64 / sheet as f64;
        assert!(
            hole_share > 0.001 && hole_share < 0.15,
            "holes {hole_share}"
        );
        let flying_share = flying as f64 / edges as f64;
        assert!(
            flying_share > 0.3 && flying_share < 0.6,
            "flying {flying_share}"
        );
        let outlier_share = outliers as f64 / sheet as f64;
        assert!(
            outlier_share > 0.002 && outlier_share < 0.01,
            "outliers {outlier_share}"
        );
        let sd = (residuals.iter().map(|e| e * e).sum::<f64>() / residuals.len() as f64).sqrt();
        assert!((0.0009..0.0012).contains(&sd), "depth noise {sd} m at 1 m");
        // The mask differs from the silhouette only near its contour.
        let near_contour = |i: usize| {
            let (u, v) = ((i % w) as isize, (i / w) as isize);
            (-6..=6isize).any(|dv| {
                (-6..=6isize).any(|du| {
                    let (x, y) = (u + du, v + dv);
                    x >= 0
                        && y >= 0
                        && (x as usize) < w
                        && (y as usize) < h
                        && contour[y as usize * w + x as usize]
                })
            })
        };
        let wrong: Vec<usize> = (0..w * h)
            .filter(|&i| s.mask[i] != s.silhouette[i])
            .collect();
        assert!(
            !wrong.is_empty() && wrong.len() < sheet / 10,
            "{} mask pixels differ",
            wrong.len()
        );
        assert!(wrong.iter().all(|&i| near_contour(i)));
    }
}
