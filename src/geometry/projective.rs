//! Closest points of a range image's points in O(1) per query: project the query into the depth
//! image and search a window of pixels around it, with a bound that proves the window's best
//! candidate is the exact closest point (otherwise the caller asks the k-d tree).
//!
//! **Why the bound holds.** Every point of a range image lies on the ray of its pixel. Let `q`
//! be a query at depth `z > 0` whose projection falls in pixel `(u0, v0)` (rounded), and let the
//! window be the pixels within `w` of it along both axes. A pixel outside the window is more
//! than `w + 1/2` pixels from `q`'s projection along one axis, so on the plane `z = 1` its ray
//! passes at least `a = (w + 1/2) / max(fx, fy)` from `q / z`. That ray meets the plane at an
//! angle whose sine is at least `1 / R`, `R` the largest `|(x, y, 1)|` over the image's pixels;
//! so the ray, and every point on it, is at least `z a / R` from `q`. A window candidate closer
//! than that is therefore the closest point of the whole set (ties aside).
//!
//! The map is built only when every point projects onto a pixel centre (within 1e-6 pixel) and
//! no two points share a pixel, which holds for points back-projected from one range image;
//! otherwise the set is queried with the k-d tree alone.

use crate::io::intrinsics::{round, Intrinsics};

/// Window half-widths tried in turn, in pixels.
pub const WINDOWS: [usize; 2] = [3, 8];

/// The pixel of each point of a set, for windowed closest-point queries.
#[derive(Debug, Clone)]
pub struct ProjectiveMap {
    camera: Intrinsics,
    /// Per pixel of the points' lattice within their bounding box `[u0, u1] x [v0, v1]`,
    /// row-major: index of the point seen there plus one, 0 when none (no point is seen outside
    /// the box or off the lattice).
    pixel: Vec<u32>,
    /// The bounding box `[u0, v0, u1, v1]` of the points' pixels (inclusive).
    bbox: [isize; 4],
    /// The lattice's steps `[su, sv]` in pixels: every point's pixel is `(u0 + i su, v0 + j
    /// sv)` (a range image thinned by a stride of 2 has steps of 2: a window then reads a
    /// quarter of its pixels).
    step: [isize; 2],
    /// `1 / (max(fx, fy) R)`: the bound per pixel of window margin and unit depth.
    bound_scale: f64,
}

/// The outcome of a windowed query.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum WindowResult {
    /// The exact closest point `(index, squared distance)`, proven by the bound.
    Exact(usize, f64),
    /// The window cannot prove its best candidate; ask the k-d tree.
    Unknown,
}

impl ProjectiveMap {
    /// Maps `points` onto `camera`'s pixels, or `None` when they are not one range image's
    /// back-projected pixels (module docs).
    pub fn new(camera: Intrinsics, points: &[[f64; 3]]) -> Option<ProjectiveMap> {
        let (w, h) = (camera.width, camera.height);
        if w == 0
            || h == 0
            || !(camera.fx > 0.0 && camera.fy > 0.0)
            || points.len() >= u32::MAX as usize
        {
            return None;
        }
        // The points' pixels, checked, and their bounding box; then the map over the box only
        // (a sheet covers a small part of the frame).
        let mut at = Vec::with_capacity(points.len());
        let mut bbox = [isize::MAX, isize::MAX, isize::MIN, isize::MIN];
        for p in points {
            if !(p[2] > 0.0) {
                return None;
            }
            let u = camera.fx * p[0] / p[2] + camera.cx;
            let v = camera.fy * p[1] / p[2] + camera.cy;
            let (ur, vr) = (u.round(), v.round());
            if (u - ur).abs() > 1e-6 || (v - vr).abs() > 1e-6 {
                return None;
            }
            if ur < 0.0 || vr < 0.0 || ur >= w as f64 || vr >= h as f64 {
                return None;
            }
            let (ui, vi) = (ur as isize, vr as isize);
            bbox = [
                bbox[0].min(ui),
                bbox[1].min(vi),
                bbox[2].max(ui),
                bbox[3].max(vi),
            ];
            at.push((ui, vi));
        }
        if points.is_empty() {
            bbox = [0, 0, -1, -1];
        }
        let step = lattice_steps(&at, [bbox[0], bbox[1]]);
        let bw = ((bbox[2] - bbox[0]) / step[0] + 1).max(0) as usize;
        let bh = ((bbox[3] - bbox[1]) / step[1] + 1).max(0) as usize;
        let mut pixel = vec![0u32; bw * bh];
        for (i, &(u, v)) in at.iter().enumerate() {
            let k = ((v - bbox[1]) / step[1]) as usize * bw + ((u - bbox[0]) / step[0]) as usize;
            if pixel[k] != 0 {
                return None;
            }
            pixel[k] = i as u32 + 1;
        }
        let ex = ((0.0 - camera.cx)
            .abs()
            .max((w as f64 - 1.0 - camera.cx).abs()))
            / camera.fx;
        let ey = ((0.0 - camera.cy)
            .abs()
            .max((h as f64 - 1.0 - camera.cy).abs()))
            / camera.fy;
        let radius = (1.0 + ex * ex + ey * ey).sqrt();
        Some(ProjectiveMap {
            camera,
            pixel,
            bbox,
            step,
            bound_scale: 1.0 / (camera.fx.max(camera.fy) * radius),
        })
    }

    /// The closest of `points` (the set given to [`ProjectiveMap::new`]) to `q`, when a window
    /// of [`WINDOWS`] proves it.
    #[inline]
    pub fn nearest(&self, points: &[[f64; 3]], q: &[f64; 3]) -> WindowResult {
        let c = &self.camera;
        if !(q[2] > 0.0) {
            return WindowResult::Unknown;
        }
        let u = c.fx * q[0] / q[2] + c.cx;
        let v = c.fy * q[1] / q[2] + c.cy;
        if !(u.is_finite() && v.is_finite()) {
            return WindowResult::Unknown;
        }
        let [u0, v0, u1, v1] = self.bbox;
        let [su, sv] = self.step;
        let bw = ((u1 - u0) / su + 1).max(0) as usize;
        // Queries far outside the image: clamp far enough that no window reaches the image.
        let limit = 1 << 30;
        let (u, v) = (
            round(u.clamp(-limit as f64, limit as f64)) as isize,
            round(v.clamp(-limit as f64, limit as f64)) as isize,
        );
        // The lattice indices `lo..=hi` of the pixels within `[a, b]` along an axis whose lattice
        // starts at `origin` with `step` (a few divisions a window, none a pixel).
        let span = |a: isize, b: isize, origin: isize, step: isize| {
            (
                floor_div(a - origin + step - 1, step),
                floor_div(b - origin, step),
            )
        };
        let mut best: Option<(usize, f64)> = None;
        let mut done = 0isize;
        for &radius in &WINDOWS {
            let r = radius as isize;
            // Only the box's pixels can hold a point; on the rows of the smaller window, its
            // columns were scanned already.
            let (r0, r1) = span((v - r).max(v0), (v + r).min(v1), v0, sv);
            let (c0, c1) = span((u - r).max(u0), (u + r).min(u1), u0, su);
            let (s0, s1) = span(u - done, u + done, u0, su);
            for jr in r0..=r1 {
                let inner_row = done > 0 && (v0 + jr * sv - v).abs() <= done;
                let start = jr as usize * bw;
                let line = &self.pixel[start..start + bw];
                let mut jc = c0;
                while jc <= c1 {
                    if inner_row && jc >= s0 && jc <= s1 {
                        jc = s1 + 1;
                        continue;
                    }
                    let k = line[jc as usize];
                    if k != 0 {
                        let i = (k - 1) as usize;
                        let p = &points[i];
                        let d =
                            (p[0] - q[0]).powi(2) + (p[1] - q[1]).powi(2) + (p[2] - q[2]).powi(2);
                        if best.is_none_or(|(_, b)| d < b) {
                            best = Some((i, d));
                        }
                    }
                    jc += 1;
                }
            }
            done = r;
            if let Some((i, d)) = best {
                let bound = q[2] * (radius as f64 + 0.5) * self.bound_scale;
                if d <= bound * bound {
                    return WindowResult::Exact(i, d);
                }
            }
        }
        WindowResult::Unknown
    }
}

/// `floor(a / b)` for `b > 0`; a shift for the steps of 1 and 2 (a thinned range image's).
#[inline]
fn floor_div(a: isize, b: isize) -> isize {
    match b {
        1 => a,
        2 => a >> 1,
        _ => a.div_euclid(b),
    }
}

/// The largest steps `[su, sv]` such that every pixel of `at` is `origin + (i su, j sv)`: the
/// greatest common divisors of the offsets from `origin` (1 along an axis with no offset).
fn lattice_steps(at: &[(isize, isize)], origin: [isize; 2]) -> [isize; 2] {
    fn gcd(mut a: isize, mut b: isize) -> isize {
        while b != 0 {
            (a, b) = (b, a % b);
        }
        a
    }
    let (mut su, mut sv) = (0, 0);
    for &(u, v) in at {
        su = gcd(su, u - origin[0]);
        sv = gcd(sv, v - origin[1]);
    }
    [su.max(1), sv.max(1)]
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geometry::closest::{nearest_brute_force, PointIndex};

    fn camera() -> Intrinsics {
        Intrinsics {
            width: 160,
            height: 120,
            fx: 131.0,
            fy: 129.0,
            cx: 79.5,
            cy: 59.5,
        }
    }

    /// A bent sheet seen by `camera()`: every `stride`-th pixel inside a disc, back-projected.
    fn range_points(stride: usize) -> Vec<[f64; 3]> {
        disc_points(stride, [70.0, 60.0], 55.0)
    }

    /// The range image's points inside a disc of pixels (centre, radius).
    fn disc_points(stride: usize, centre: [f64; 2], radius: f64) -> Vec<[f64; 3]> {
        let c = camera();
        let mut pts = Vec::new();
        for v in (0..c.height).step_by(stride) {
            for u in (0..c.width).step_by(stride) {
                let (du, dv) = (u as f64 - centre[0], v as f64 - centre[1]);
                if du * du + dv * dv > radius * radius {
                    continue;
                }
                let z = 1.0 + 0.15 * (du / 40.0).sin() + 0.002 * (dv / 3.0).cos();
                pts.push([
                    (u as f64 - c.cx) * z / c.fx,
                    (v as f64 - c.cy) * z / c.fy,
                    z,
                ]);
            }
        }
        pts
    }

    #[test]
    fn window_queries_are_exact() {
        window_queries_on(range_points);
    }

    /// The map covers only the points' bounding box: queries over, beside and far from a small
    /// patch near the image's corner are exact too.
    #[test]
    fn window_queries_are_exact_beside_a_small_patch() {
        window_queries_on(|stride| disc_points(stride, [18.0, 100.0], 14.0));
    }

    /// A lattice that starts off the image's first pixel: the points of `range_points(1)` on
    /// odd columns and rows of `stride`.
    #[test]
    fn window_queries_are_exact_on_an_offset_lattice() {
        window_queries_on(|stride| {
            let c = camera();
            range_points(1)
                .into_iter()
                .filter(|p| {
                    let u = (c.fx * p[0] / p[2] + c.cx).round() as usize;
                    let v = (c.fy * p[1] / p[2] + c.cy).round() as usize;
                    u % stride == 1 % stride && v % stride == 1 % stride
                })
                .collect()
        });
    }

    fn window_queries_on(points: impl Fn(usize) -> Vec<[f64; 3]>) {
        let mut s = 777u64;
        let mut rnd = || {
            s = s
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            (s >> 11) as f64 / (1u64 << 53) as f64 - 0.5
        };
        for stride in [1, 2, 3] {
            let pts = points(stride);
            let index = PointIndex::with_camera(pts.clone(), Some(camera()));
            assert!(index.is_projective());
            let map = ProjectiveMap::new(camera(), &pts).unwrap();
            let mut by_window = 0;
            let queries = 2000;
            for k in 0..queries {
                let p = pts[(k * 7919) % pts.len()];
                // Near the surface (the fit's case) and, for one query in ten, far off it.
                let spread = if k % 10 == 0 { 0.2 } else { 0.006 };
                let q = [
                    p[0] + spread * rnd(),
                    p[1] + spread * rnd(),
                    p[2] + spread * rnd(),
                ];
                let (_, d) = index.nearest(&q).unwrap();
                let (_, e) = nearest_brute_force(&pts, &q).unwrap();
                assert!((d - e).abs() <= 1e-15, "stride {stride}: {d} vs exact {e}");
                if let WindowResult::Exact(_, w) = map.nearest(&pts, &q) {
                    assert!((w - e).abs() <= 1e-15);
                    by_window += 1;
                }
            }
            // Most queries near the surface are answered by the window alone.
            assert!(
                by_window as f64 > 0.8 * queries as f64,
                "stride {stride}: {by_window} of {queries} by the window"
            );
        }
    }

    #[test]
    fn a_thinned_image_is_mapped_on_its_lattice() {
        let map = ProjectiveMap::new(camera(), &range_points(2)).unwrap();
        assert_eq!(map.step, [2, 2]);
        assert_eq!(
            ProjectiveMap::new(camera(), &range_points(1)).unwrap().step,
            [1, 1]
        );
        // Offsets from the box's corner of 3 and 6 columns, 4 and 10 rows: steps 3 and 2.
        assert_eq!(lattice_steps(&[(5, 7), (8, 11), (11, 17)], [5, 7]), [3, 2]);
        assert_eq!(lattice_steps(&[(5, 7)], [5, 7]), [1, 1]);
    }

    #[test]
    fn points_off_pixel_centres_get_no_map() {
        let mut pts = range_points(2);
        assert!(ProjectiveMap::new(camera(), &pts).is_some());
        pts[10][0] += 1e-4;
        assert!(ProjectiveMap::new(camera(), &pts).is_none());
        let mut twice = range_points(2);
        twice.push(twice[5]);
        assert!(ProjectiveMap::new(camera(), &twice).is_none());
        // A query behind the camera is left to the tree.
        let pts = range_points(2);
        let map = ProjectiveMap::new(camera(), &pts).unwrap();
        assert_eq!(map.nearest(&pts, &[0.0, 0.0, -1.0]), WindowResult::Unknown);
    }
}
