//! The sensor's depth noise measured on a cloud's sheet, and the averaging of its interior
//! points along their rays: the clouds' counterpart of [`super::depth_noise`] for range images
//! (drape's choice; the paper uses the raw points; see there for why noisy points set the fit's
//! accuracy).
//!
//! Used on clouds without the `boundary` property, whose sheet is chosen as seen from the
//! origin (`super::cluster`): they are in the sensor's frame, so a point's noise lies along its
//! ray from the origin (flagged clouds may be in any frame, and are used as given). A point's *window* is the points of the nearest directions
//! `(x/z, y/z)`, which on a cloud from a depth image are its neighbours in the image (nearest
//! in 3D would not do: where the noise exceeds the points' spacing, the nearest points in 3D
//! are those whose noise happens to match, and the noise is underestimated, a third of it at
//! 3 mm on a 1.9 mm spacing).
//!
//! **Noise.** [`noise_estimate`]: over every [`NOISE_SAMPLE`]-th point, its depth along its own
//! ray less the mean depth of its 8 nearest points along that ray; the noise is
//! `1.4826 * median |difference| / sqrt(9/8)`, as for range images. A window that is lopsided
//! (the point at the sheet's edge: the window's mean direction more than [`LOPSIDED`] of its
//! mean angular distance off the point's) or that spans a depth jump is left out.
//!
//! **Averaging.** Above [`depth_noise::TARGET_NOISE`] every interior point is moved along its
//! ray to the mean depth of its window of 9 or 25 points (the 3x3 and 5x5 windows of range
//! images: the smallest that brings the noise of the mean under the target), unless that window
//! is lopsided or spans a depth jump; then it keeps its depth. Each boundary point, whose window
//! is lopsided by nature, takes the depth of the plane fitted to its window's points within the
//! depth-jump ratio, as on range images.

use super::depth_noise;
use crate::grid::vec3;
use kiddo::{ImmutableKdTree, SquaredEuclidean};
use rayon::prelude::*;
use std::num::NonZeroUsize;

/// Every this many points enters the noise estimate.
pub const NOISE_SAMPLE: usize = 4;

/// A window is lopsided when its points' mean direction lies more than this share of their
/// mean angular distance off the point's.
pub const LOPSIDED: f64 = 0.5;

/// Window sizes (the point included) of the averaging, smallest first: 3x3 and 5x5.
const WINDOWS: [usize; 2] = [9, 25];

/// The sheet's points and a k-d tree of their directions, with the depth-jump ratio of the
/// windows.
pub struct CloudWindows<'a> {
    points: &'a [[f64; 3]],
    tree: ImmutableKdTree<f64, 2>,
    jump_ratio: f64,
}

/// A point's nearest directions: the point's range and ray, its direction, and the points of
/// the nearest directions with their angular distances (direction units).
struct Neighbours {
    range: f64,
    ray: [f64; 3],
    at: [f64; 2],
    near: Vec<([f64; 3], f64)>,
}

/// The direction `(x/z, y/z)` of `p` (`z > 0`).
fn direction(p: &[f64; 3]) -> [f64; 2] {
    [p[0] / p[2], p[1] / p[2]]
}

impl<'a> CloudWindows<'a> {
    /// The windows of `points` (the sheet's, interior and boundary, all with `z > 0`); `None`
    /// when no tree can be built of them (none, or not finite).
    pub fn new(points: &'a [[f64; 3]], jump_ratio: f64) -> Option<CloudWindows<'a>> {
        if points.iter().any(|p| p[2].is_nan() || p[2] <= 0.0) {
            return None;
        }
        let directions: Vec<[f64; 2]> = points.iter().map(direction).collect();
        Some(CloudWindows {
            points,
            tree: ImmutableKdTree::new_from_slice(&directions).ok()?,
            jump_ratio,
        })
    }

    /// The `n` points of the directions nearest `p`'s (itself among them) with `p`'s range
    /// (distance from the origin) and ray; `None` for a point not in front of the origin.
    fn neighbours(&self, p: &[f64; 3], n: usize) -> Option<Neighbours> {
        let range = vec3::norm(*p);
        if p[2] <= 0.0 || range == 0.0 {
            return None;
        }
        let at = direction(p);
        let near = self
            .tree
            .query(&at)
            .nearest_n::<SquaredEuclidean<f64>>(NonZeroUsize::new(n)?)
            .execute();
        Some(Neighbours {
            range,
            ray: vec3::scale(*p, 1.0 / range),
            at,
            near: near
                .iter()
                .map(|r| (self.points[r.item as usize], r.distance.sqrt()))
                .collect(),
        })
    }

    /// The mean depth along `p`'s ray of its `n` nearest points (itself among them), and the
    /// same without `p`; `None` when there are fewer, or the window is lopsided or spans a
    /// depth jump (module docs).
    fn window(&self, p: &[f64; 3], n: usize) -> Option<(f64, f64)> {
        let w = self.neighbours(p, n)?;
        if w.near.len() < n {
            return None;
        }
        let (mut along, mut centre, mut spread) = (0.0, [0.0; 2], 0.0);
        let mut own = None;
        for &(q, angle) in &w.near {
            let t = vec3::dot(q, w.ray);
            if (t - w.range).abs() > self.jump_ratio * w.range {
                return None;
            }
            if q == *p && own.is_none() {
                own = Some(t);
            }
            along += t;
            let d = direction(&q);
            centre = [centre[0] + d[0] - w.at[0], centre[1] + d[1] - w.at[1]];
            spread += angle;
        }
        let own = own?;
        let k = w.near.len() as f64;
        if centre[0].hypot(centre[1]) / k > LOPSIDED * spread / (k - 1.0) {
            return None;
        }
        Some((along / k, (along - own) / (k - 1.0)))
    }

    /// For a boundary point `p`: the depth along its ray of the least-squares plane
    /// `t = a + b du + c dv` (`du`, `dv` the direction offsets) through the `n` points of its
    /// window within the depth-jump ratio of it (a lopsided window, as at the edge, does not
    /// bias a plane the way it biases a mean); `None` when fewer than 6 qualify or they are
    /// nearly collinear.
    fn plane_depth(&self, p: &[f64; 3], n: usize) -> Option<f64> {
        let w = self.neighbours(p, n)?;
        // Offsets in the window's mean angular spacing, of the order of 1.
        let spacing = w.near.iter().map(|&(_, a)| a).sum::<f64>() / w.near.len() as f64;
        if spacing.is_nan() || spacing <= 0.0 {
            return None;
        }
        let mut plane = depth_noise::PlaneSums::default();
        for &(q, _) in &w.near {
            let t = vec3::dot(q, w.ray);
            if (t - w.range).abs() <= self.jump_ratio * w.range {
                let d = direction(&q);
                plane.add((d[0] - w.at[0]) / spacing, (d[1] - w.at[1]) / spacing, t);
            }
        }
        plane.at_origin()
    }
}

/// The robust standard deviation of the depth noise of the sheet's points (module docs),
/// metres; 0 when no point's window qualifies.
pub fn noise_estimate(windows: &CloudWindows<'_>) -> f64 {
    let mut differences: Vec<f64> = windows
        .points
        .par_iter()
        .step_by(NOISE_SAMPLE)
        .filter_map(|p| {
            let (_, others) = windows.window(p, 9)?;
            Some((vec3::dot(*p, *p).sqrt() - others).abs())
        })
        .collect();
    depth_noise::noise_of_differences(&mut differences)
}

/// The window (points, itself included) the averaging uses at noise `sigma`, metres: `None` at
/// or under [`depth_noise::TARGET_NOISE`].
pub fn window_size(sigma: f64) -> Option<usize> {
    if sigma <= depth_noise::TARGET_NOISE {
        return None;
    }
    let fits = |&n: &usize| sigma / (n as f64).sqrt() <= depth_noise::TARGET_NOISE;
    Some(WINDOWS.into_iter().find(fits).unwrap_or(WINDOWS[1]))
}

/// Each of `interior` moved along its ray to the mean depth of its window of `n` points in
/// `windows`, and each of `boundary` to the depth of the plane fitted to its window (module
/// docs); points whose window does not qualify keep their place. Returns how many moved.
pub fn smooth(
    windows: &CloudWindows<'_>,
    interior: &mut [[f64; 3]],
    boundary: &mut [[f64; 3]],
    n: usize,
) -> usize {
    let along = |p: &mut [f64; 3], depth: Option<f64>| match depth {
        Some(t) => {
            *p = vec3::scale(*p, t / vec3::norm(*p));
            1
        }
        None => 0,
    };
    let inner: usize = interior
        .par_iter_mut()
        .map(|p| {
            let mean = windows.window(p, n).map(|(mean, _)| mean);
            along(p, mean)
        })
        .sum();
    let edge: usize = boundary
        .par_iter_mut()
        .map(|p| {
            let plane = windows.plane_depth(p, n);
            along(p, plane)
        })
        .sum();
    inner + edge
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A tilted plane's cloud as a 640x480-like camera at 1 m sees it, every 1.9 mm, with
    /// depth noise `sigma` along the rays (a fixed pseudo-random sequence).
    fn noisy_plane(sigma: f64) -> (Vec<[f64; 3]>, Vec<[f64; 3]>) {
        let (mut clean, mut noisy) = (Vec::new(), Vec::new());
        let mut v = 0.37f64;
        let mut uniform = || {
            v = (v * 9.7 + 0.13).fract();
            v
        };
        for i in 0..120 {
            for j in 0..90 {
                let (x, y) = (-0.11 + i as f64 * 0.0019, -0.085 + j as f64 * 0.0019);
                let p = [x, y, 1.0 + 0.3 * x];
                // A sum of uniforms: about normal, standard deviation 1 for 12 of them.
                let e: f64 = (0..12).map(|_| uniform()).sum::<f64>() - 6.0;
                let r = vec3::dot(p, p).sqrt();
                clean.push(p);
                noisy.push(vec3::scale(p, (r + sigma * e) / r));
            }
        }
        (clean, noisy)
    }

    #[test]
    fn noise_is_measured_and_averaged_away_along_the_rays() {
        for sigma in [0.001, 0.003, 0.005] {
            let (clean, noisy) = noisy_plane(sigma);
            let windows = CloudWindows::new(&noisy, 0.03).unwrap();
            let measured = noise_estimate(&windows);
            assert!(
                (measured / sigma - 1.0).abs() < 0.15,
                "noise {sigma}: measured {measured}"
            );
            let Some(n) = window_size(measured) else {
                assert_eq!(sigma, 0.001, "1 mm is left as it is");
                continue;
            };
            let mut smoothed = noisy.clone();
            let moved = smooth(&windows, &mut smoothed, &mut [], n);
            assert!(moved > 9 * noisy.len() / 10, "{moved} of {}", noisy.len());
            let rms = |v: &[[f64; 3]]| {
                let s: f64 = v
                    .iter()
                    .zip(&clean)
                    .map(|(p, q)| vec3::norm2(vec3::sub(*p, *q)))
                    .sum();
                (s / v.len() as f64).sqrt()
            };
            assert!(
                rms(&smoothed) < 0.5 * rms(&noisy),
                "noise {sigma}: {} -> {}",
                rms(&noisy),
                rms(&smoothed)
            );
            // Every point stays on its own ray.
            for (p, q) in smoothed.iter().zip(&noisy) {
                let c = vec3::cross(*p, *q);
                assert!(vec3::norm2(c).sqrt() < 1e-12 * vec3::norm2(*q));
            }
        }
    }

    #[test]
    fn edge_points_keep_their_depth() {
        let (_, noisy) = noisy_plane(0.004);
        let windows = CloudWindows::new(&noisy, 0.03).unwrap();
        // The first point is a corner of the sheet: its window lies to one side.
        assert!(windows.window(&noisy[0], 9).is_none());
        assert!(windows.window(&noisy[60 * 90 + 45], 9).is_some());
        // Its plane's depth is nearer the truth than its own: over the sheet's first column.
        let (clean, _) = noisy_plane(0.004);
        let (mut before, mut after) = (0.0, 0.0);
        for j in 0..90 {
            let (p, q) = (noisy[j], clean[j]);
            let t = windows.plane_depth(&p, 9).unwrap();
            before += (vec3::norm(p) - vec3::norm(q)).powi(2);
            after += (t - vec3::norm(q)).powi(2);
        }
        assert!(after < 0.5 * before, "{before} -> {after}");
    }
}
