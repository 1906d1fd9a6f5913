//! What a real capture holds besides a clean sheet: a hand, other objects, a rough mask,
//! whole-scene or sparse clouds. Each is an option of [`Scene`], applied on top of any kind.
//!
//! - **Hand** ([`Scene::hand`]): a palm (nine spheres of 2.2 cm) just outside the sheet's first
//!   corner (material point (0, 0)), 3 cm in front of it, and four fingers (chains of 8.5 mm
//!   spheres, 7.5 cm long) lying 1.2 to 2.5 cm in front of the sheet across that corner. They
//!   move with the corner. Ray-cast into the depth image like the sheet; the hand is not part of
//!   the silhouette, so the mask leaves it out, and the sheet behind it is hidden (the truth
//!   still holds it). [`Scene::second_hand`] puts the same hand at the other corner of the first
//!   row.
//! - **Near box** ([`Scene::near_box`]): an axis-aligned 14 cm cube whose front face is at
//!   0.68 m, left of the sheet and below the image centre, ray-cast (front and visible sides).
//! - **Box mask** ([`Scene::box_mask`]): the mask is the silhouette's bounding box grown by the
//!   given number of pixels, so it holds a ring of wall (or box) around the sheet.
//! - **Mask offset** ([`Scene::mask_offset`]): the mask is misregistered by `(dx, dy)` pixels,
//!   as one registered from a colour camera a few pixels off: it bites into the sheet on the
//!   sides it moves away from, and spills onto the wall on the others.
//! - **Mask inset** ([`Scene::mask_inset`]): the mask is eroded by a disk of that many pixels,
//!   as a segmentation drawn to keep clear of the background.
//! - **Whole-scene clouds** ([`Scene::scene_clouds`]): `clouds/` holds every valid depth pixel
//!   (wall and objects included), without the `boundary` property.
//! - **Sparse clouds** ([`Scene::sparse_cloud`]): `clouds/` holds a random subset of about that
//!   many of the masked points (a Kinect-like cloud of a sheet), without the `boundary`
//!   property.

use super::rng::Rng;
use super::sensor::Render;
use crate::grid::{vec3, Grid};
use crate::io::intrinsics::Intrinsics;
use serde::{Deserialize, Serialize};

/// Random stream of the sparse clouds' subsampling.
const STREAM_SPARSE: u64 = 6;
/// Largest mask offset and inset, pixels.
pub const MOST_MASK_SHIFT: usize = 20;
/// Closest depth at which an object is rendered, metres.
const NEAR: f64 = 0.01;
/// Edge length of the near box, metres.
const BOX_SIZE: f64 = 0.14;
/// Centre of the near box's front face, camera frame, metres.
const BOX_FRONT: [f64; 3] = [-0.30, 0.14, 0.68];

/// Scene options of a generated sequence (all off by default: the sheet in front of the wall).
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct Scene {
    /// A hand holding the sheet's first corner (module docs).
    #[serde(default)]
    pub hand: bool,
    /// A second hand, holding the other corner of the sheet's first row (with `hand`: the sheet
    /// held up by both top corners, as people hold a page).
    #[serde(default)]
    pub second_hand: bool,
    /// The mask is the silhouette's bounding box grown by this many pixels.
    #[serde(default)]
    pub box_mask: Option<usize>,
    /// The mask misregistered by `[dx, dy]` pixels (mask pixel `(u, v)` is the one at
    /// `(u - dx, v - dy)`).
    #[serde(default)]
    pub mask_offset: Option<[i32; 2]>,
    /// The mask eroded by a disk of this many pixels.
    #[serde(default)]
    pub mask_inset: Option<usize>,
    /// A 14 cm box nearer than the sheet.
    #[serde(default)]
    pub near_box: bool,
    /// Clouds of the whole scene, without the `boundary` property.
    #[serde(default)]
    pub scene_clouds: bool,
    /// Clouds of about this many masked points, without the `boundary` property.
    #[serde(default)]
    pub sparse_cloud: Option<usize>,
}

impl Scene {
    /// True when the clouds carry the `boundary` property.
    pub fn cloud_flags(&self) -> bool {
        !self.scene_clouds && self.sparse_cloud.is_none()
    }

    /// Checks the fields; the error names the field (as on the command line).
    pub fn validate(&self) -> Result<(), (&'static str, String)> {
        if let Some(m) = self.box_mask {
            if m > 10_000 {
                return Err(("box-mask", format!("{m} pixels is more than 10000")));
            }
        }
        if let Some([dx, dy]) = self.mask_offset {
            if dx.unsigned_abs().max(dy.unsigned_abs()) as usize > MOST_MASK_SHIFT {
                return Err((
                    "mask-offset",
                    format!("{dx},{dy}: more than {MOST_MASK_SHIFT} pixels"),
                ));
            }
        }
        if let Some(r) = self.mask_inset {
            if r > MOST_MASK_SHIFT {
                return Err((
                    "mask-inset",
                    format!("{r} pixels is more than {MOST_MASK_SHIFT}"),
                ));
            }
        }
        if let Some(n) = self.sparse_cloud {
            if !(100..=10_000_000).contains(&n) {
                return Err((
                    "sparse-cloud",
                    format!("{n} points is not in 100..=10000000"),
                ));
            }
        }
        if self.scene_clouds && self.sparse_cloud.is_some() {
            return Err((
                "sparse-cloud",
                "cannot be combined with scene-clouds".to_string(),
            ));
        }
        Ok(())
    }
}

/// Ray through pixel `(u, v)`, with z = 1 (so the ray parameter is the depth).
fn ray(k: &Intrinsics, u: usize, v: usize) -> [f64; 3] {
    [(u as f64 - k.cx) / k.fx, (v as f64 - k.cy) / k.fy, 1.0]
}

/// Puts a surface of depth `z` at pixel `i` when it is nearer than what is there.
fn occlude(render: &mut Render, i: usize, z: f64) {
    let current = render.depth[i];
    if z > NEAR && (current <= 0.0 || z < current) {
        render.depth[i] = z;
        render.sheet[i] = false;
    }
}

/// Ray-casts a sphere (centre `c`, radius `r`, metres) into `render`.
fn sphere(render: &mut Render, k: &Intrinsics, c: [f64; 3], r: f64) {
    if c[2] - r <= NEAR {
        return;
    }
    let Some(p) = k.project(c) else { return };
    let reach = r * k.fx.max(k.fy) / (c[2] - r) + 2.0;
    let (w, h) = (render.width as f64, render.height as f64);
    let u0 = (p[0] - reach).floor().max(0.0) as usize;
    let u1 = (p[0] + reach).ceil().min(w - 1.0);
    let v0 = (p[1] - reach).floor().max(0.0) as usize;
    let v1 = (p[1] + reach).ceil().min(h - 1.0);
    if u1 < 0.0 || v1 < 0.0 {
        return;
    }
    for v in v0..=v1 as usize {
        for u in u0..=u1 as usize {
            let d = ray(k, u, v);
            let a = vec3::dot(d, d);
            let b = -2.0 * vec3::dot(d, c);
            let cc = vec3::dot(c, c) - r * r;
            let disc = b * b - 4.0 * a * cc;
            if disc >= 0.0 {
                let t = (-b - disc.sqrt()) / (2.0 * a);
                occlude(render, v * render.width + u, t);
            }
        }
    }
}

/// The hand's spheres `(centre, radius)` for the sheet `truth` (module docs).
pub fn hand_spheres(truth: &Grid) -> Vec<([f64; 3], f64)> {
    hand_at(truth, [(0, 0), (0, 1), (1, 0)])
}

/// The second hand's spheres: the same hand at the other corner of the first row
/// ([`Scene::second_hand`]).
pub fn second_hand_spheres(truth: &Grid) -> Vec<([f64; 3], f64)> {
    let c = truth.cols - 1;
    hand_at(truth, [(0, c), (1, c), (0, c - 1)])
}

/// The hand at grid corner `at[0]`, `at[1]` and `at[2]` its neighbours along the sheet's two
/// directions, in the order that makes their cross product the corner's normal.
fn hand_at(truth: &Grid, at: [(usize, usize); 3]) -> Vec<([f64; 3], f64)> {
    let [corner, s, t] = at.map(|(r, c)| truth.at(r, c));
    let es = vec3::normalize(vec3::sub(s, corner));
    let et = vec3::normalize(vec3::sub(t, corner));
    let mut n = vec3::normalize(vec3::cross(es, et));
    if vec3::dot(n, corner) > 0.0 {
        n = vec3::scale(n, -1.0);
    }
    // Into the sheet along the corner's diagonal, and across it.
    let g = vec3::normalize(vec3::add(es, et));
    let across = vec3::normalize(vec3::sub(es, et));
    let at = |along: f64, side: f64, lift: f64| {
        vec3::add(
            corner,
            vec3::add(
                vec3::scale(g, along),
                vec3::add(vec3::scale(across, side), vec3::scale(n, lift)),
            ),
        )
    };
    let mut out = Vec::new();
    for a in [-0.065, -0.05, -0.035] {
        for s in [-0.02, 0.0, 0.02] {
            out.push((at(a, s, 0.03), 0.022));
        }
    }
    for side in [-0.027f64, -0.009, 0.009, 0.027] {
        let length: f64 = if side.abs() < 0.01 { 0.075 } else { 0.065 };
        let steps = (length / 0.006).round() as usize;
        for j in 0..=steps {
            let f = j as f64 / steps as f64;
            let lift = 0.025 + (0.012 - 0.025) * f;
            out.push((at(-0.035 + f * length, side, lift), 0.0085));
        }
    }
    out
}

/// Ray-casts the near box (module docs) into `render`.
fn near_box(render: &mut Render, k: &Intrinsics) {
    let half = 0.5 * BOX_SIZE;
    let lo = [BOX_FRONT[0] - half, BOX_FRONT[1] - half, BOX_FRONT[2]];
    let hi = [
        BOX_FRONT[0] + half,
        BOX_FRONT[1] + half,
        BOX_FRONT[2] + BOX_SIZE,
    ];
    for v in 0..render.height {
        for u in 0..render.width {
            let d = ray(k, u, v);
            let (mut t0, mut t1) = (0.0f64, f64::INFINITY);
            for a in 0..3 {
                let (ta, tb) = (lo[a] / d[a], hi[a] / d[a]);
                t0 = t0.max(ta.min(tb));
                t1 = t1.min(ta.max(tb));
            }
            if t0 <= t1 {
                occlude(render, v * render.width + u, t0);
            }
        }
    }
}

/// Adds the scene's objects (hand, near box) to the exact rendering of the sheet `truth`.
pub fn add_objects(render: &mut Render, truth: &Grid, k: &Intrinsics, scene: &Scene) {
    if scene.hand {
        for (c, r) in hand_spheres(truth) {
            sphere(render, k, c, r);
        }
    }
    if scene.second_hand {
        for (c, r) in second_hand_spheres(truth) {
            sphere(render, k, c, r);
        }
    }
    if scene.near_box {
        near_box(render, k);
    }
}

/// The mask of the scene: `mask` itself, or with [`Scene::box_mask`] the bounding box of
/// `silhouette` grown by that many pixels; then eroded by [`Scene::mask_inset`] and moved by
/// [`Scene::mask_offset`]. Row-major `w` x `h`, 0 or 255.
pub fn scene_mask(mask: Vec<u8>, silhouette: &[u8], w: usize, h: usize, scene: &Scene) -> Vec<u8> {
    let mask = match scene.box_mask {
        Some(margin) => box_mask(silhouette, w, h, margin),
        None => mask,
    };
    let mask = match scene.mask_inset {
        Some(r) if r > 0 => eroded(&mask, w, h, r),
        _ => mask,
    };
    match scene.mask_offset {
        Some([dx, dy]) if (dx, dy) != (0, 0) => shifted(&mask, w, h, dx as isize, dy as isize),
        _ => mask,
    }
}

/// The bounding box of `silhouette` grown by `margin` pixels, as a mask.
fn box_mask(silhouette: &[u8], w: usize, h: usize, margin: usize) -> Vec<u8> {
    let (mut u0, mut u1, mut v0, mut v1) = (w, 0, h, 0);
    for (i, _) in silhouette.iter().enumerate().filter(|(_, &s)| s != 0) {
        (u0, u1, v0, v1) = (u0.min(i % w), u1.max(i % w), v0.min(i / w), v1.max(i / w));
    }
    let mut out = vec![0u8; w * h];
    if u0 > u1 {
        return out;
    }
    let (u0, v0) = (u0.saturating_sub(margin), v0.saturating_sub(margin));
    let (u1, v1) = ((u1 + margin).min(w - 1), (v1 + margin).min(h - 1));
    for v in v0..=v1 {
        out[v * w + u0..=v * w + u1].fill(255);
    }
    out
}

/// `mask` eroded by a disk of radius `r` pixels: a pixel stays when every pixel within `r` of
/// it is in the image and in the mask.
fn eroded(mask: &[u8], w: usize, h: usize, r: usize) -> Vec<u8> {
    let r = r as isize;
    let offsets: Vec<(isize, isize)> = (-r..=r)
        .flat_map(|a| (-r..=r).map(move |b| (a, b)))
        .filter(|&(a, b)| a * a + b * b <= r * r)
        .collect();
    let on = |x: isize, y: isize| {
        x >= 0
            && y >= 0
            && (x as usize) < w
            && (y as usize) < h
            && mask[y as usize * w + x as usize] != 0
    };
    let mut out = vec![0u8; w * h];
    for v in 0..h {
        for u in 0..w {
            let (x, y) = (u as isize, v as isize);
            if on(x, y) && offsets.iter().all(|&(a, b)| on(x + a, y + b)) {
                out[v * w + u] = 255;
            }
        }
    }
    out
}

/// `mask` moved by `(dx, dy)` pixels; pixels moved in from beyond the image are off.
fn shifted(mask: &[u8], w: usize, h: usize, dx: isize, dy: isize) -> Vec<u8> {
    let mut out = vec![0u8; w * h];
    for v in 0..h {
        for u in 0..w {
            let (x, y) = (u as isize - dx, v as isize - dy);
            if x >= 0 && y >= 0 && (x as usize) < w && (y as usize) < h {
                out[v * w + u] = mask[y as usize * w + x as usize];
            }
        }
    }
    out
}

/// The cloud of a frame, from the back-projected masked points and their contour flags:
/// unchanged by default, every valid pixel with [`Scene::scene_clouds`], a random subset with
/// [`Scene::sparse_cloud`]. Flags are only meaningful when [`Scene::cloud_flags`] holds.
#[allow(clippy::too_many_arguments)]
pub fn scene_cloud(
    points: Vec<[f64; 3]>,
    boundary: Vec<bool>,
    depth: &[u16],
    k: &Intrinsics,
    scene: &Scene,
    seed: u64,
    frame: u64,
) -> (Vec<[f64; 3]>, Vec<bool>) {
    if scene.scene_clouds {
        let mut all = Vec::new();
        for v in 0..k.height {
            for u in 0..k.width {
                let d = depth[v * k.width + u];
                if d != 0 {
                    all.push(k.back_project(u as f64, v as f64, d as f64 / super::DEPTH_SCALE));
                }
            }
        }
        let n = all.len();
        return (all, vec![false; n]);
    }
    if let Some(target) = scene.sparse_cloud {
        let mut rng = Rng::for_stream(seed, STREAM_SPARSE, frame);
        let p = (target as f64 / points.len().max(1) as f64).min(1.0);
        let kept: Vec<[f64; 3]> = points.into_iter().filter(|_| rng.chance(p)).collect();
        let n = kept.len();
        return (kept, vec![false; n]);
    }
    (points, boundary)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::synth::{generate, SynthKind, SynthOptions};

    fn opts(scene: Scene) -> SynthOptions {
        SynthOptions {
            frames: 1,
            scene,
            ..SynthOptions::default()
        }
    }

    #[test]
    fn hand_hides_a_corner_and_is_outside_the_mask() {
        let plain = generate(SynthKind::Bend, &opts(Scene::default())).unwrap();
        let hand = Scene {
            hand: true,
            ..Scene::default()
        };
        let seq = generate(SynthKind::Bend, &opts(hand)).unwrap();
        let (a, b) = (&plain.frames[0], &seq.frames[0]);
        let lost = a.silhouette.iter().filter(|&&s| s != 0).count()
            - b.silhouette.iter().filter(|&&s| s != 0).count();
        let total = a.silhouette.iter().filter(|&&s| s != 0).count();
        let share = lost as f64 / total as f64;
        assert!(
            (0.01..0.1).contains(&share),
            "hand hides {share} of the sheet"
        );
        // Where the hand is (depth changed, nearer), the mask is off.
        let nearer = (0..a.depth.len())
            .filter(|&i| b.depth[i] != 0 && a.depth[i] != 0 && b.depth[i] + 60 < a.depth[i])
            .collect::<Vec<_>>();
        assert!(nearer.len() > 500);
        let masked = nearer.iter().filter(|&&i| b.mask[i] != 0).count();
        assert!(masked * 10 < nearer.len(), "{masked} of {}", nearer.len());
        assert_eq!(a.truth, b.truth);
    }

    #[test]
    fn mask_offset_and_inset_move_and_erode_the_mask() {
        let plain = generate(SynthKind::Flat, &opts(Scene::default())).unwrap();
        let moved = |scene: Scene| generate(SynthKind::Flat, &opts(scene)).unwrap().frames;
        let shifted = moved(Scene {
            mask_offset: Some([3, -2]),
            ..Scene::default()
        });
        let (w, h) = (plain.intrinsics.width, plain.intrinsics.height);
        let (a, b) = (&plain.frames[0].mask, &shifted[0].mask);
        for v in 2..h {
            for u in 0..w - 3 {
                assert_eq!(b[(v - 2) * w + u + 3], a[v * w + u], "pixel {u}, {v}");
            }
        }
        assert_eq!(plain.frames[0].depth, shifted[0].depth);
        let inset = moved(Scene {
            mask_inset: Some(2),
            ..Scene::default()
        });
        let count = |m: &[u8]| m.iter().filter(|&&x| x != 0).count();
        let (n0, n1) = (count(a), count(&inset[0].mask));
        // The sheet (about 168 x 126 pixels) loses two rings of its perimeter of about 590.
        assert!((900..1300).contains(&(n0 - n1)), "{n0} -> {n1}");
        assert!(inset[0].mask.iter().zip(a).all(|(&i, &m)| i == 0 || m != 0));
        for (bad, name) in [
            (
                Scene {
                    mask_offset: Some([21, 0]),
                    ..Scene::default()
                },
                "mask-offset",
            ),
            (
                Scene {
                    mask_inset: Some(21),
                    ..Scene::default()
                },
                "mask-inset",
            ),
        ] {
            assert_eq!(bad.validate().unwrap_err().0, name);
        }
    }

    #[test]
    fn box_mask_near_box_and_clouds() {
        let scene = Scene {
            box_mask: Some(40),
            near_box: true,
            scene_clouds: true,
            ..Scene::default()
        };
        let seq = generate(SynthKind::Bend, &opts(scene)).unwrap();
        let f = &seq.frames[0];
        let on = f.mask.iter().filter(|&&m| m != 0).count();
        let sheet = f.silhouette.iter().filter(|&&m| m != 0).count();
        assert!(on > 2 * sheet, "box mask {on} px for a sheet of {sheet}");
        let near = f
            .depth
            .iter()
            .filter(|&&d| (600..=780).contains(&d))
            .count();
        assert!(near > 10_000, "{near} box pixels");
        let valid = f.depth.iter().filter(|&&d| d != 0).count();
        assert_eq!(f.points.len(), valid);
        let sparse = Scene {
            sparse_cloud: Some(1500),
            ..Scene::default()
        };
        let seq = generate(SynthKind::Bend, &opts(sparse)).unwrap();
        let n = seq.frames[0].points.len();
        assert!((1300..1700).contains(&n), "{n} sparse points");
        assert!(Scene {
            sparse_cloud: Some(5),
            ..Scene::default()
        }
        .validate()
        .is_err());
    }
}
