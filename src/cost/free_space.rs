//! Free space: a grazing vertex seen against the background is pulled back behind the contour
//! (drape's addition, not in the paper; range images only).
//!
//! **Why.** Where a roll turns behind itself, its hidden ends have no data: the data terms leave
//! them to the regularisers ([`super::visibility`], [`super::grazing`]), and an end that slides
//! round the roll can stick out past the limb, straight into space the sensor saw through to the
//! wall (measured: 10-27 mm off the roll at its tightest frames). Nothing in eq. (1) sees that:
//! every data term runs from the mesh to the data.
//!
//! **What.** Per frame, the pixels that saw farther than the sheet's farthest point by
//! [`BEYOND_RATIO`] are *background*; [`FreeSpaceMap`] holds each pixel's Euclidean distance in
//! pixels to the nearest pixel that is not (Felzenszwalb and Huttenlocher's transform, over the
//! sheet's bounding box widened by [`BOX_MARGIN`] pixels). A vertex turned more than
//! [`super::grazing::FREE_SPACE_DEGREES`] from its ray that projects at distance `d > 0` (bilinear)
//! and lies in front of the background there has the residual `d z / f`: that distance in the
//! image, as a length at the vertex's depth `z`. Its gradient is the distance's image gradient
//! through the projection (and `d / f` along the depth). The weight is the data term's per unit
//! area ([`FREE_SPACE_WEIGHT`]). Vertices facing the sensor are left out: there, the contour is
//! the sheet's own edge and the boundary attraction already holds the border to it (with them
//! the term moved every hand and box figure by a few hundredths of a millimetre both ways).

use super::grazing::{vertex_turned_beyond, FREE_SPACE_DEGREES};
use super::{Correspondences, ResidualSink, Term};
use crate::frame::ObservedDepth;
use crate::io::intrinsics::Intrinsics;
use std::sync::Arc;

/// A pixel is background when it saw farther than the sheet's farthest point by this share.
pub const BEYOND_RATIO: f64 = 0.02;

/// Pixels added on every side of the sheet's bounding box: what projects farther out is left
/// out (9 cm at 1 m with a 525-pixel focal length).
pub const BOX_MARGIN: usize = 48;

/// The term's weight, relative to the data term's per unit area.
pub const FREE_SPACE_WEIGHT: f64 = 1.0;

/// Each pixel's distance to the nearest pixel that is not background, over a window.
#[derive(Debug, Clone)]
pub struct FreeSpaceMap {
    /// The window's first column and row in the image.
    x0: usize,
    y0: usize,
    width: usize,
    height: usize,
    /// Distance in pixels, row-major over the window.
    distance: Vec<f32>,
    /// The measured depth, row-major over the window (0: none).
    depth: Vec<f32>,
}

impl FreeSpaceMap {
    /// The map of `observed`; `None` when no pixel holds a sheet point (or the image's buffers
    /// disagree with its size).
    pub fn new(observed: &ObservedDepth) -> Option<FreeSpaceMap> {
        let (w, h) = (observed.width, observed.height);
        if w == 0 || observed.depth.len() != w * h || observed.sheet_depth.len() != w * h {
            return None;
        }
        let mut far = 0f32;
        let (mut x0, mut y0, mut x1, mut y1) = (usize::MAX, usize::MAX, 0, 0);
        for (i, &z) in observed.sheet_depth.iter().enumerate() {
            if z > 0.0 {
                far = far.max(z);
                let (x, y) = (i % w, i / w);
                (x0, y0, x1, y1) = (x0.min(x), y0.min(y), x1.max(x), y1.max(y));
            }
        }
        if far <= 0.0 {
            return None;
        }
        let (x0, y0) = (x0.saturating_sub(BOX_MARGIN), y0.saturating_sub(BOX_MARGIN));
        let (x1, y1) = ((x1 + BOX_MARGIN).min(w - 1), (y1 + BOX_MARGIN).min(h - 1));
        let (bw, bh) = (x1 - x0 + 1, y1 - y0 + 1);
        let limit = (far as f64 * (1.0 + BEYOND_RATIO)) as f32;
        let mut depth = Vec::with_capacity(bw * bh);
        for y in y0..=y1 {
            depth.extend_from_slice(&observed.depth[y * w + x0..=y * w + x1]);
        }
        // Larger than every squared distance in the window.
        let unreached = 4.0 * ((bw * bw + bh * bh) as f64);
        let mut f: Vec<f64> = depth
            .iter()
            .map(|&z| if z > limit { unreached } else { 0.0 })
            .collect();
        squared_distance_transform(&mut f, bw, bh);
        Some(FreeSpaceMap {
            x0,
            y0,
            width: bw,
            height: bh,
            distance: f.iter().map(|d| d.sqrt() as f32).collect(),
            depth,
        })
    }

    fn at(&self, x: usize, y: usize) -> f64 {
        self.distance[y * self.width + x] as f64
    }

    /// At image point `(u, v)`: the bilinear distance, its gradient and the measured depth at
    /// the nearest pixel; `None` outside the window.
    fn sample(&self, u: f64, v: f64) -> Option<(f64, [f64; 2], f64)> {
        let (u, v) = (u - self.x0 as f64, v - self.y0 as f64);
        if u < 0.0 || v < 0.0 || u >= (self.width - 1) as f64 || v >= (self.height - 1) as f64 {
            return None;
        }
        let (x, y) = (u.floor() as usize, v.floor() as usize);
        let (a, b) = (u - x as f64, v - y as f64);
        let (d00, d10) = (self.at(x, y), self.at(x + 1, y));
        let (d01, d11) = (self.at(x, y + 1), self.at(x + 1, y + 1));
        let d = (1.0 - b) * ((1.0 - a) * d00 + a * d10) + b * ((1.0 - a) * d01 + a * d11);
        let du = (1.0 - b) * (d10 - d00) + b * (d11 - d01);
        let dv = (1.0 - a) * (d01 - d00) + a * (d11 - d10);
        let nearest = (v.round() as usize) * self.width + u.round() as usize;
        Some((d, [du, dv], self.depth[nearest] as f64))
    }
}

/// Squared Euclidean distance transform of `f` (`w x h`, row-major) in place: 0 at the seeds,
/// any value above every squared distance elsewhere. Columns, then rows.
fn squared_distance_transform(f: &mut [f64], w: usize, h: usize) {
    let n = w.max(h);
    let (mut line, mut out) = (vec![0f64; n], vec![0f64; n]);
    let (mut v, mut z) = (vec![0usize; n], vec![0f64; n + 1]);
    for x in 0..w {
        for y in 0..h {
            line[y] = f[y * w + x];
        }
        lower_envelope(&line[..h], &mut out[..h], &mut v, &mut z);
        for y in 0..h {
            f[y * w + x] = out[y];
        }
    }
    for y in 0..h {
        line[..w].copy_from_slice(&f[y * w..(y + 1) * w]);
        lower_envelope(&line[..w], &mut out[..w], &mut v, &mut z);
        f[y * w..(y + 1) * w].copy_from_slice(&out[..w]);
    }
}

/// `d[q] = min over p of (q - p)^2 + f[p]`: the lower envelope of the parabolas, sampled at
/// every `q`; `v` (the envelope's parabolas) and `z` (the boundaries between them) are scratch,
/// at least `f.len()` and `f.len() + 1` long.
fn lower_envelope(f: &[f64], d: &mut [f64], v: &mut [usize], z: &mut [f64]) {
    let n = f.len();
    let mut k = 0usize;
    v[0] = 0;
    z[0] = f64::NEG_INFINITY;
    z[1] = f64::INFINITY;
    let meet = |q: usize, p: usize| {
        ((f[q] + (q * q) as f64) - (f[p] + (p * p) as f64)) / (2.0 * (q as f64 - p as f64))
    };
    for q in 1..n {
        let mut s = meet(q, v[k]);
        while s <= z[k] {
            k -= 1;
            s = meet(q, v[k]);
        }
        k += 1;
        v[k] = q;
        z[k] = s;
        z[k + 1] = f64::INFINITY;
    }
    k = 0;
    for (q, dq) in d.iter_mut().enumerate() {
        while z[k + 1] < q as f64 {
            k += 1;
        }
        let dx = q as f64 - v[k] as f64;
        *dq = dx * dx + f[v[k]];
    }
}

/// The free-space term of one frame (module docs).
#[derive(Debug, Clone)]
pub struct FreeSpace {
    /// The frame's map.
    pub map: Arc<FreeSpaceMap>,
    /// The camera the map's pixels are of.
    pub camera: Intrinsics,
    /// [`FREE_SPACE_WEIGHT`] times the data term's area weight.
    pub weight: f64,
    /// The grid's `(rows, cols)`, for the vertex normals.
    pub layout: (usize, usize),
}

impl Term for FreeSpace {
    fn name(&self) -> &'static str {
        "free_space"
    }

    fn evaluate(&self, x: &[[f64; 3]], _: &Correspondences, sink: &mut dyn ResidualSink) {
        let (rows, cols) = self.layout;
        if x.len() != rows * cols {
            return;
        }
        let (fx, fy) = (self.camera.fx, self.camera.fy);
        for (i, p) in x.iter().enumerate() {
            if !vertex_turned_beyond(x, rows, cols, i, FREE_SPACE_DEGREES) {
                continue;
            }
            let Some([u, v]) = self.camera.project(*p) else {
                continue;
            };
            let Some((d, [du, dv], behind)) = self.map.sample(u, v) else {
                continue;
            };
            let z = p[2];
            if d <= 0.0 || (behind > 0.0 && z >= behind) {
                continue;
            }
            // r = d(u(p), v(p)) z / fx; du/dp = (fx / z) (1, 0, -x/z), dv/dp = (fy / z) (0, 1, -y/z).
            let s = fy / fx;
            let grad = [du, dv * s, -(du * p[0] + dv * s * p[1]) / z + d / fx];
            sink.scalar_at_point(self.weight, &[i], &[1.0], grad, d * z / fx);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::cost::testing::max_jacobian_error;
    use crate::cost::DataIndex;
    use crate::frame::Frame;

    #[test]
    fn distance_transform_matches_brute_force() {
        let (w, h) = (23, 17);
        let unreached = 4.0 * ((w * w + h * h) as f64);
        let seeds = [(3usize, 4usize), (20, 1), (11, 15)];
        let mut f = vec![unreached; w * h];
        for &(x, y) in &seeds {
            f[y * w + x] = 0.0;
        }
        squared_distance_transform(&mut f, w, h);
        for y in 0..h {
            for x in 0..w {
                let best = seeds
                    .iter()
                    .map(|&(a, b)| (x as f64 - a as f64).powi(2) + (y as f64 - b as f64).powi(2))
                    .fold(f64::INFINITY, f64::min);
                assert_eq!(f[y * w + x], best, "{x} {y}");
            }
        }
    }

    fn camera() -> Intrinsics {
        Intrinsics {
            width: 80,
            height: 60,
            fx: 100.0,
            fy: 100.0,
            cx: 40.0,
            cy: 30.0,
        }
    }

    /// A sheet at 1 m over columns 20-49 of an 80x60 image, a wall at 2 m elsewhere.
    fn observed() -> ObservedDepth {
        let c = camera();
        let (mut depth, mut sheet) = (vec![2.0f32; 80 * 60], vec![0f32; 80 * 60]);
        for y in 0..60 {
            for x in 20..50 {
                depth[y * 80 + x] = 1.0;
                sheet[y * 80 + x] = 1.0;
            }
        }
        ObservedDepth {
            width: c.width,
            height: c.height,
            depth,
            sheet_depth: sheet,
            reach: 1,
            view: [0, 0, 80, 60],
            camera: None,
        }
    }

    /// A 3x3 grid turned edge-on (its normal across the rays), at depth 1 m around image
    /// column `u`.
    fn edge_on(u: f64) -> Vec<[f64; 3]> {
        let x = (u - 40.0) / 100.0;
        let mut g = Vec::new();
        for r in 0..3 {
            for c in 0..3 {
                g.push([x, (r as f64 - 1.0) * 0.02, 1.0 + (c as f64 - 1.0) * 0.02]);
            }
        }
        g
    }

    fn term() -> FreeSpace {
        FreeSpace {
            map: Arc::new(FreeSpaceMap::new(&observed()).unwrap()),
            camera: camera(),
            weight: 1.0,
            layout: (3, 3),
        }
    }

    fn cost(x: &[[f64; 3]]) -> f64 {
        let mut sink = crate::cost::CostSink::default();
        let corr = Correspondences::new(Vec::new(), Vec::new(), 0.0);
        term().evaluate(x, &corr, &mut sink);
        sink.cost
    }

    #[test]
    fn the_map_is_zero_on_the_sheet_and_grows_into_the_background() {
        let map = FreeSpaceMap::new(&observed()).unwrap();
        let at = |u: f64| map.sample(u, 30.0).unwrap().0;
        assert_eq!(at(30.0), 0.0);
        assert_eq!(at(49.0), 0.0);
        assert!((at(53.0) - 4.0).abs() < 1e-9);
        assert!((at(15.5) - 4.5).abs() < 1e-9);
        // The window ends BOX_MARGIN pixels past the sheet, or at the image's border.
        assert!(map.sample(79.5, 30.0).is_none());
    }

    #[test]
    fn only_a_grazing_vertex_over_the_background_costs() {
        // Edge-on over the sheet: nothing; over the wall, 6 pixels out: each vertex its
        // distance as a length at its depth.
        assert_eq!(cost(&edge_on(35.0)), 0.0);
        let c = cost(&edge_on(55.0));
        assert!(c > 0.0);
        // The same grid facing the camera costs nothing, wherever it is.
        let facing: Vec<[f64; 3]> = edge_on(55.0)
            .iter()
            .enumerate()
            .map(|(i, p)| [p[0] + (i % 3) as f64 * 0.02, p[1], 1.0])
            .collect();
        assert_eq!(cost(&facing), 0.0);
    }

    #[test]
    fn jacobian_matches_finite_differences() {
        let x: Vec<[f64; 3]> = edge_on(56.3)
            .iter()
            .map(|p| [p[0] + 0.001 * p[1], p[1], p[2]])
            .collect();
        let data = DataIndex::new(&Frame {
            flagged_boundary: false,
            noise: None,
            interior: vec![[0.0, 0.0, 1.0]],
            boundary: Vec::new(),
            camera: None,
            observed: None,
        });
        let mut corr = Correspondences::new(Vec::new(), Vec::new(), 0.0);
        let err = max_jacobian_error(&term(), &x, &mut corr, &data, 1e-7);
        assert!(err < 1e-4, "Jacobian off by {err}");
    }
}
