//! Masks of the sheet: the sensor's noisy segmentation, and the true silhouette's outer contour.

use super::rng::Rng;
use super::sensor::STREAM_MASK;

/// Largest displacement of the mask's border, pixels.
const MASK_JITTER: f64 = 2.0;
/// Radius range of the mask's blobs, pixels.
const BLOB_RADIUS: [f64; 2] = [2.0, 5.0];
/// Probability that a frame's mask has blobs (one or two).
const BLOB_PROBABILITY: f64 = 0.6;

/// The 4-neighbours of pixel `(u, v)` inside a `w` x `h` image, as indices.
pub(crate) fn neighbours(u: usize, v: usize, w: usize, h: usize) -> impl Iterator<Item = usize> {
    let cand = [
        (u > 0).then(|| v * w + u - 1),
        (u + 1 < w).then(|| v * w + u + 1),
        (v > 0).then(|| (v - 1) * w + u),
        (v + 1 < h).then(|| (v + 1) * w + u),
    ];
    cand.into_iter().flatten()
}

/// Calls `f` on every pixel index within `radius` pixels of `(cu, cv)`.
pub(crate) fn disk(cu: f64, cv: f64, radius: f64, w: usize, h: usize, mut f: impl FnMut(usize)) {
    let v0 = (cv - radius).ceil().max(0.0) as usize;
    let v1 = ((cv + radius).floor().max(-1.0) as isize).min(h as isize - 1);
    let u0 = (cu - radius).ceil().max(0.0) as usize;
    let u1 = ((cu + radius).floor().max(-1.0) as isize).min(w as isize - 1);
    for v in v0 as isize..=v1 {
        for u in u0 as isize..=u1 {
            let (du, dv) = (u as f64 - cu, v as f64 - cv);
            if du * du + dv * dv <= radius * radius {
                f(v as usize * w + u as usize);
            }
        }
    }
}

/// The silhouette seen through a smooth random warp of at most [`MASK_JITTER`] pixels, plus an
/// occasional blob on its border (spilling out or biting in).
pub(crate) fn noisy_mask(silhouette: &[u8], w: usize, h: usize, seed: u64, frame: u64) -> Vec<u8> {
    let mut rng = Rng::for_stream(seed, STREAM_MASK, frame);
    // Three plane waves per axis, wavelengths 15 to 60 px; amplitudes sum to MASK_JITTER.
    let mut waves = Vec::new();
    for _ in 0..6 {
        let dir = rng.range(0.0, std::f64::consts::TAU);
        let n = std::f64::consts::TAU / rng.range(15.0, 60.0);
        waves.push([
            n * dir.cos(),
            n * dir.sin(),
            rng.range(0.0, std::f64::consts::TAU),
        ]);
    }
    let amp = MASK_JITTER / 3.0;
    let offset = |u: f64, v: f64, axis: usize| -> f64 {
        waves[3 * axis..3 * axis + 3]
            .iter()
            .map(|q| amp * (q[0] * u + q[1] * v + q[2]).sin())
            .sum()
    };
    let mut mask = vec![0u8; w * h];
    let on: Vec<usize> = (0..w * h).filter(|&i| silhouette[i] != 0).collect();
    if on.is_empty() {
        return mask;
    }
    // Only pixels within the jitter of the silhouette's bounding box can change.
    let margin = MASK_JITTER.ceil() as usize + 1;
    let (mut u0, mut u1, mut v0, mut v1) = (w, 0, h, 0);
    for &i in &on {
        (u0, u1, v0, v1) = (u0.min(i % w), u1.max(i % w), v0.min(i / w), v1.max(i / w));
    }
    for v in v0.saturating_sub(margin)..(v1 + margin + 1).min(h) {
        for u in u0.saturating_sub(margin)..(u1 + margin + 1).min(w) {
            let su = (u as f64 + offset(u as f64, v as f64, 0)).round();
            let sv = (v as f64 + offset(u as f64, v as f64, 1)).round();
            if su >= 0.0 && sv >= 0.0 && (su as usize) < w && (sv as usize) < h {
                mask[v * w + u] = silhouette[sv as usize * w + su as usize];
            }
        }
    }
    let edge: Vec<usize> = on
        .iter()
        .copied()
        .filter(|&i| neighbours(i % w, i / w, w, h).any(|j| silhouette[j] == 0))
        .collect();
    if !edge.is_empty() && rng.chance(BLOB_PROBABILITY) {
        for _ in 0..1 + rng.below(2) {
            let c = edge[rng.below(edge.len())];
            let radius = rng.range(BLOB_RADIUS[0], BLOB_RADIUS[1]);
            let value = if rng.chance(0.5) { 255 } else { 0 };
            disk((c % w) as f64, (c / w) as f64, radius, w, h, |j| {
                mask[j] = value
            });
        }
    }
    mask
}

/// The outer contour of a silhouette (0 / non-zero, row-major `w` x `h`): its pixels with a
/// 4-neighbour outside it, or on the image border. "Outside" is the background connected to the
/// image border, so the rims of holes inside the silhouette are not part of the contour.
pub fn outer_contour(silhouette: &[u8], w: usize, h: usize) -> Vec<bool> {
    let mut outside = vec![false; w * h];
    let mut stack: Vec<usize> = (0..w * h)
        .filter(|&i| {
            let (u, v) = (i % w, i / w);
            (u == 0 || v == 0 || u + 1 == w || v + 1 == h) && silhouette[i] == 0
        })
        .collect();
    for &i in &stack {
        outside[i] = true;
    }
    while let Some(i) = stack.pop() {
        for j in neighbours(i % w, i / w, w, h) {
            if !outside[j] && silhouette[j] == 0 {
                outside[j] = true;
                stack.push(j);
            }
        }
    }
    (0..w * h)
        .map(|i| {
            let (u, v) = (i % w, i / w);
            silhouette[i] != 0
                && (u == 0
                    || v == 0
                    || u + 1 == w
                    || v + 1 == h
                    || neighbours(u, v, w, h).any(|j| outside[j]))
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn outer_contour_skips_holes() {
        let (w, h) = (20, 20);
        let mut sil = vec![0u8; w * h];
        for v in 5..15 {
            for u in 5..15 {
                sil[v * w + u] = 255;
            }
        }
        sil[10 * w + 10] = 0;
        let c = outer_contour(&sil, w, h);
        assert_eq!(c.iter().filter(|&&b| b).count(), 36);
        for i in neighbours(10, 10, w, h) {
            assert!(!c[i]);
        }
        assert!(c[5 * w + 5] && c[14 * w + 9] && !c[6 * w + 6]);
    }
}
