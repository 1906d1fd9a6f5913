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
//! 4. **Speckle removal**: a surface pixel whose 3x3 neighbourhood (itself included) holds fewer
//!    than 3 surface pixels is dropped (isolated pixels and one-pixel spurs).
//! 5. **Outer contour only**: the non-surface pixels are flood-filled from the image border
//!    (4-connectivity); a surface pixel with a 4-neighbour in that outside region is a boundary
//!    point. Holes inside the surface (missing data, background seen through the sheet) are not
//!    boundary, and neither are surface pixels on the image's own first or last row or column
//!    (the sheet continues beyond the view). Every boundary point is a surface pixel at its own
//!    measured depth.
//! 6. **Points**: boundary pixels are all kept; the other surface pixels are kept when
//!    `u % stride == 0 && v % stride == 0`. Pixel (u, v) of raw depth d becomes
//!    `Intrinsics::back_project(u, v, d / depth_scale)`, in metres.
//!
//! The work is a few passes over flat arrays padded by one pixel (no per-pixel allocation); a
//! 640x480 frame takes a couple of milliseconds.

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
}

/// Share of the candidates a component needs to be considered as the sheet without a mask.
const MIN_COMPONENT_SHARE: f64 = 0.05;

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
    let pw = w + 2;
    let n = pw * (h + 2);
    let mut out = RangeSegmentation::default();
    if w == 0 || h == 0 {
        return out;
    }

    // 1. Candidates, as raw depth in a padded image (0 = not a candidate).
    let max_raw = max_raw_depth(opts);
    let mut z = vec![0u16; n];
    for v in 0..h {
        let dst = &mut z[(v + 1) * pw + 1..(v + 1) * pw + 1 + w];
        let src = depth.data.get(v * w..).unwrap_or(&[]);
        let src = &src[..src.len().min(w)];
        match mask {
            None => dst
                .iter_mut()
                .zip(src)
                .for_each(|(d, &s)| *d = if s <= max_raw { s } else { 0 }),
            Some(m) => {
                let m = m.get(v * w..).unwrap_or(&[]);
                for ((d, &s), &mv) in dst.iter_mut().zip(src).zip(m) {
                    *d = if s <= max_raw && mv != 0 { s } else { 0 };
                }
            }
        }
    }

    // 2. Depth-continuous 4-connected components.
    let jump = opts.jump_ratio as f32;
    let mut labels = vec![0u32; n];
    let mut uf = label_components(
        pw,
        &mut labels,
        |p| z[p] > 0,
        |p, q| {
            let (a, b) = (z[p], z[q]);
            (a.abs_diff(b) as f32) <= jump * a.min(b) as f32
        },
    );
    let sizes = uf.root_sizes();
    out.candidate_pixels = sizes.iter().sum::<u32>() as usize;
    if out.candidate_pixels == 0 {
        return out;
    }

    // 3. Choose the surface component (a root label).
    let largest = (1..sizes.len()).max_by_key(|&r| sizes[r]).unwrap_or(1);
    let chosen = match mask {
        Some(_) => largest,
        None => nearest_big_component(&z, &labels, &uf.parent, &sizes).unwrap_or(largest),
    } as u32;

    // 4. Surface with speckle removal: 3x3 counts from column sums.
    let raw_surface: Vec<u8> = labels
        .iter()
        .map(|&l| (l != 0 && uf.parent[l as usize] == chosen) as u8)
        .collect();
    let mut surface = vec![0u8; n];
    let mut column = vec![0u8; pw];
    for v in 1..=h {
        let (above, row, below) = (
            &raw_surface[(v - 1) * pw..v * pw],
            &raw_surface[v * pw..(v + 1) * pw],
            &raw_surface[(v + 1) * pw..(v + 2) * pw],
        );
        for (((c, &a), &b), &d) in column.iter_mut().zip(above).zip(row).zip(below) {
            *c = a + b + d;
        }
        let dst = &mut surface[v * pw + 1..(v + 1) * pw - 1];
        for (x, d) in dst.iter_mut().enumerate() {
            let count = column[x] + column[x + 1] + column[x + 2];
            *d = row[x + 1] & (count >= 3) as u8;
        }
    }
    drop(raw_surface);

    // 5. Outside region: non-surface pixels 4-connected to the padding ring, which is all
    // non-surface and connected, so its component is the one of pixel 0.
    uf = label_components(pw, &mut labels, |p| surface[p] == 0, |_, _| true);
    let outside_root = uf.parent[labels[0] as usize];
    let outside = |q: usize| labels[q] != 0 && uf.parent[labels[q] as usize] == outside_root;

    // 6. Points.
    let stride = opts.stride.max(1);
    out.surface_pixels = surface.iter().filter(|&&s| s != 0).count();
    out.frame
        .interior
        .reserve(out.surface_pixels / (stride * stride) + w + h);
    for v in 0..h {
        let row = (v + 1) * pw + 1;
        for (u, _) in surface[row..row + w]
            .iter()
            .enumerate()
            .filter(|(_, &s)| s != 0)
        {
            let p = row + u;
            let on_border = u == 0 || v == 0 || u + 1 == w || v + 1 == h;
            let is_boundary = !on_border
                && (outside(p - 1) || outside(p + 1) || outside(p - pw) || outside(p + pw));
            if !is_boundary && (u % stride != 0 || v % stride != 0) {
                continue;
            }
            let point = k.back_project(u as f64, v as f64, z[p] as f64 / opts.depth_scale);
            if is_boundary {
                out.frame.boundary.push(point);
                out.boundary_pixels.push([u as u32, v as u32]);
            } else {
                out.frame.interior.push(point);
            }
        }
    }
    out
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

/// Union-find over provisional labels; label 0 is the background. A parent always has a smaller
/// label than its child, so one ordered pass flattens the forest.
struct UnionFind {
    parent: Vec<u32>,
    count: Vec<u32>,
}

impl UnionFind {
    fn find(&mut self, mut a: u32) -> u32 {
        while self.parent[a as usize] != a {
            let grand = self.parent[self.parent[a as usize] as usize];
            self.parent[a as usize] = grand;
            a = grand;
        }
        a
    }

    fn union(&mut self, a: u32, b: u32) {
        let (ra, rb) = (self.find(a), self.find(b));
        let (lo, hi) = if ra < rb { (ra, rb) } else { (rb, ra) };
        self.parent[hi as usize] = lo;
    }

    /// Points every label straight at its root.
    fn flatten(&mut self) {
        for l in 0..self.parent.len() {
            self.parent[l] = self.parent[self.parent[l] as usize];
        }
    }

    /// Pixels per root label (0 for labels that are not roots); call after `flatten`.
    fn root_sizes(&self) -> Vec<u32> {
        let mut sizes = vec![0u32; self.parent.len()];
        for (l, &c) in self.count.iter().enumerate().skip(1) {
            sizes[self.parent[l] as usize] += c;
        }
        sizes
    }
}

/// Two-pass 4-connected labelling of the padded image (row length `pw`, `labels.len()` pixels):
/// foreground pixels are those with `fg(p)`, and a foreground pixel joins its left or upper
/// foreground neighbour `q` when `join(p, q)`. Writes provisional labels (0 = background) and
/// returns the flattened union-find: `parent[labels[p]]` is the component's root label.
fn label_components(
    pw: usize,
    labels: &mut [u32],
    fg: impl Fn(usize) -> bool,
    join: impl Fn(usize, usize) -> bool,
) -> UnionFind {
    let mut uf = UnionFind {
        parent: vec![0],
        count: vec![0],
    };
    for p in 0..labels.len() {
        if !fg(p) {
            labels[p] = 0;
            continue;
        }
        let left = if p % pw != 0 && labels[p - 1] != 0 && join(p, p - 1) {
            labels[p - 1]
        } else {
            0
        };
        let up = if p >= pw && labels[p - pw] != 0 && join(p, p - pw) {
            labels[p - pw]
        } else {
            0
        };
        let l = match (left, up) {
            (0, 0) => {
                let l = uf.parent.len() as u32;
                uf.parent.push(l);
                uf.count.push(0);
                l
            }
            (a, 0) | (0, a) => a,
            (a, b) => {
                if a != b {
                    uf.union(a, b);
                }
                a
            }
        };
        labels[p] = l;
        uf.count[l as usize] += 1;
    }
    uf.flatten();
    uf
}

/// Among components holding at least 5% of the candidates, the one of smallest median depth
/// (exact, from two 256-bin histogram passes). `sizes` is indexed by root label.
fn nearest_big_component(
    z: &[u16],
    labels: &[u32],
    parent: &[u32],
    sizes: &[u32],
) -> Option<usize> {
    let total: u64 = sizes.iter().map(|&s| s as u64).sum();
    let min_size = ((MIN_COMPONENT_SHARE * total as f64).ceil() as u32).max(1);
    let big: Vec<usize> = (1..sizes.len()).filter(|&r| sizes[r] >= min_size).collect();
    if big.len() <= 1 {
        return big.first().copied();
    }
    let mut slot = vec![u8::MAX; sizes.len()];
    for (s, &r) in big.iter().enumerate() {
        slot[r] = s as u8;
    }
    let slot_of = |p: usize| -> Option<usize> {
        let l = *labels.get(p)? as usize;
        let s = *slot.get(*parent.get(l)? as usize)?;
        (l != 0 && s != u8::MAX).then_some(s as usize)
    };
    // Coarse pass on the high byte, then a fine pass inside each component's median bucket.
    let mut coarse = vec![0u32; big.len() * 256];
    for (p, &d) in z.iter().enumerate() {
        if let Some(s) = slot_of(p) {
            coarse[s * 256 + (d >> 8) as usize] += 1;
        }
    }
    let rank = |s: usize| sizes[big[s]] / 2;
    let mut bucket = vec![(0usize, 0u32); big.len()];
    for (s, b) in bucket.iter_mut().enumerate() {
        let mut seen = 0;
        for (i, &c) in coarse[s * 256..(s + 1) * 256].iter().enumerate() {
            if seen + c > rank(s) {
                *b = (i, seen);
                break;
            }
            seen += c;
        }
    }
    let mut fine = vec![0u32; big.len() * 256];
    for (p, &d) in z.iter().enumerate() {
        if let Some(s) = slot_of(p) {
            if (d >> 8) as usize == bucket[s].0 {
                fine[s * 256 + (d & 255) as usize] += 1;
            }
        }
    }
    let mut best: Option<(u32, usize)> = None;
    for (s, &(b, below)) in bucket.iter().enumerate() {
        let mut seen = below;
        for (i, &c) in fine[s * 256..(s + 1) * 256].iter().enumerate() {
            if seen + c > rank(s) {
                let median = (b * 256 + i) as u32;
                if best.is_none_or(|(m, _)| median < m) {
                    best = Some((median, big[s]));
                }
                break;
            }
            seen += c;
        }
    }
    best.map(|(_, r)| r)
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
        let seg = range_frame(&s.depth, Some(&s.mask), &camera(), &ReadOptions::default());
        check_sheet(&seg);
    }

    #[test]
    fn without_mask_the_sheet_wins_over_the_wall() {
        let s = scene();
        let seg = range_frame(&s.depth, None, &camera(), &ReadOptions::default());
        check_sheet(&seg);
    }

    #[test]
    fn stride_thins_the_interior_only() {
        let s = scene();
        let k = camera();
        let all = range_frame(&s.depth, Some(&s.mask), &k, &ReadOptions::default());
        let opts = ReadOptions {
            stride: 3,
            ..ReadOptions::default()
        };
        let thin = range_frame(&s.depth, Some(&s.mask), &k, &opts);
        assert_eq!(thin.boundary_pixels, all.boundary_pixels);
        let ratio = thin.frame.interior.len() as f64 / all.frame.interior.len() as f64;
        assert!((ratio - 1.0 / 9.0).abs() < 0.02, "{ratio}");
    }

    #[test]
    fn max_depth_and_image_border() {
        // A sheet at 1 m covering the left part of the image, wall at 2 m, cut by max_depth.
        let mut depth = DepthImage::new(60, 40);
        for v in 0..40 {
            for u in 0..60 {
                let sheet = u < 30 && (5..35).contains(&v);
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
        let opts = ReadOptions {
            max_depth: Some(1.5),
            ..ReadOptions::default()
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
            ..ReadOptions::default()
        };
        assert!(range_frame(&depth, None, &k, &none).frame.is_empty());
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
        let seg = range_frame(&depth, Some(&[1; 7]), &k, &ReadOptions::default());
        assert!(seg.frame.is_empty());
        let seg = range_frame(&depth, None, &k, &ReadOptions::default());
        assert_eq!(seg.surface_pixels, 100 + 1);
        assert!(!seg.boundary_pixels.contains(&[16, 10]));
        let short = DepthImage {
            width: 20,
            height: 20,
            data: vec![500; 10],
        };
        assert_eq!(
            range_frame(&short, None, &k, &ReadOptions::default()).candidate_pixels,
            10
        );
        let empty = DepthImage::new(0, 0);
        assert!(range_frame(&empty, None, &k, &ReadOptions::default())
            .frame
            .is_empty());
    }
}
#[cfg(test)]
mod scratch_timing {
    use super::*;
    #[test]
    fn scratch_timing() {
        let (w, h) = (640usize, 480usize);
        let mut depth = DepthImage::new(w, h);
        let mut mask = vec![0u8; w * h];
        for v in 0..h {
            for u in 0..w {
                let inside = (120..520).contains(&u) && (90..390).contains(&v);
                let hole = (300..340).contains(&u) && (220..260).contains(&v);
                depth.data[v * w + u] = if inside && !hole {
                    (1000 + u / 4 + v / 8) as u16
                } else if hole {
                    0
                } else {
                    2000
                };
                mask[v * w + u] = ((115..525).contains(&u) && (85..395).contains(&v)) as u8;
            }
        }
        let k = Intrinsics {
            width: w,
            height: h,
            fx: 525.0,
            fy: 525.0,
            cx: 319.5,
            cy: 239.5,
        };
        for (name, m) in [("mask", Some(&mask[..])), ("no mask", None)] {
            let mut t = Vec::new();
            let mut n = 0;
            for _ in 0..30 {
                let s = std::time::Instant::now();
                let seg = range_frame(&depth, m, &k, &ReadOptions::default());
                t.push(s.elapsed().as_secs_f64() * 1e3);
                n = seg.frame.len();
            }
            t.sort_by(f64::total_cmp);
            eprintln!(
                "{name}: median {:.2} ms, min {:.2} ms, {n} points",
                t[15], t[0]
            );
        }
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("d.png");
        depth.write(&p).unwrap();
        let s = std::time::Instant::now();
        for _ in 0..10 {
            crate::io::depth::read_depth(&p, &k).unwrap();
        }
        eprintln!("read_depth {:.2} ms", s.elapsed().as_secs_f64() * 1e2);
        // 300k-point cloud
        let pts: Vec<[f64; 3]> = (0..300_000)
            .map(|i| {
                let (a, b) = ((i % 600) as f64 * 0.002, (i / 600) as f64 * 0.002);
                [a, b, 0.1 * (a * 3.0).sin()]
            })
            .collect();
        let pp = dir.path().join("c.ply");
        crate::io::ply::write_cloud(&pp, &pts, None).unwrap();
        let s = std::time::Instant::now();
        for _ in 0..10 {
            crate::io::ply::read_cloud(&pp).unwrap();
        }
        eprintln!(
            "read_cloud 300k binary {:.2} ms",
            s.elapsed().as_secs_f64() * 1e2
        );
        let s = std::time::Instant::now();
        let seg = crate::boundary::cloud::cloud_segmentation(&pts);
        eprintln!(
            "cloud_segmentation 300k {:.2} ms, {} boundary",
            s.elapsed().as_secs_f64() * 1e3,
            seg.boundary.iter().filter(|&&b| b).count()
        );
        let s = std::time::Instant::now();
        let _ = crate::geometry::plane::fit_plane_robust(&pts);
        eprintln!(
            "  of which fit_plane_robust {:.2} ms",
            s.elapsed().as_secs_f64() * 1e3
        );
        let uv: Vec<[f64; 2]> = pts.iter().map(|p| [p[0], p[1]]).collect();
        let s = std::time::Instant::now();
        let _ = crate::boundary::cloud::median_spacing(&uv);
        eprintln!(
            "  of which median_spacing {:.2} ms",
            s.elapsed().as_secs_f64() * 1e3
        );
        let small: Vec<_> = pts.iter().step_by(30).copied().collect();
        crate::io::ply::write_cloud(&pp, &small, None).unwrap();
        let s = std::time::Instant::now();
        for _ in 0..10 {
            crate::io::ply::read_cloud(&pp).unwrap();
        }
        eprintln!(
            "read_cloud 10k binary {:.3} ms",
            s.elapsed().as_secs_f64() * 1e2
        );
    }
}
