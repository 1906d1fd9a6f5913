//! Exact closest-point queries on a frame's data points: a k-d tree, and for the points of a
//! range image first a window of pixels around the query's projection
//! ([`super::projective`]), which answers most queries exactly in O(1). A brute-force twin is
//! there for tests.

use super::projective::{ProjectiveMap, WindowResult};
use crate::io::intrinsics::Intrinsics;
use kiddo::{ImmutableKdTree, SquaredEuclidean};

/// Points sampled by [`PointIndex::spacing`].
const SPACING_SAMPLES: usize = 2000;

/// A point set with an exact nearest-neighbour index. Built once per frame.
pub struct PointIndex {
    points: Vec<[f64; 3]>,
    tree: Option<ImmutableKdTree<f64, 3>>,
    projective: Option<ProjectiveMap>,
}

impl std::fmt::Debug for PointIndex {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "PointIndex({} points)", self.points.len())
    }
}

impl PointIndex {
    /// Indexes `points` (shape (n, 3)). An empty set gives an index whose queries return `None`.
    pub fn new(points: Vec<[f64; 3]>) -> PointIndex {
        Self::with_camera(points, None)
    }

    /// As [`PointIndex::new`]; with the `camera` the points were back-projected from, queries
    /// try a pixel window first (exact either way).
    pub fn with_camera(points: Vec<[f64; 3]>, camera: Option<Intrinsics>) -> PointIndex {
        let tree = if points.is_empty() {
            None
        } else {
            ImmutableKdTree::new_from_slice(&points).ok()
        };
        let projective = camera.and_then(|c| ProjectiveMap::new(c, &points));
        PointIndex {
            points,
            tree,
            projective,
        }
    }

    /// True when queries try the pixel window before the k-d tree.
    #[cfg(test)]
    pub fn is_projective(&self) -> bool {
        self.projective.is_some()
    }

    /// The indexed points.
    pub fn points(&self) -> &[[f64; 3]] {
        &self.points
    }

    /// True when no point is indexed.
    pub fn is_empty(&self) -> bool {
        self.points.is_empty()
    }

    /// The exact closest point to `q`: `(index, squared distance)`.
    #[inline]
    pub fn nearest(&self, q: &[f64; 3]) -> Option<(usize, f64)> {
        if let Some(map) = &self.projective {
            if let WindowResult::Exact(i, d) = map.nearest(&self.points, q) {
                return Some((i, d));
            }
        }
        self.nearest_in_tree(q)
    }

    /// The points' sampling spacing: the median, over up to 2000 of them taken evenly through
    /// the set, of the distance to the nearest other point at a positive distance (among the
    /// four nearest, as `boundary::spacing::median_spacing_3d`); `None` without a k-d tree or
    /// when no sample has one.
    pub fn spacing(&self) -> Option<f64> {
        let tree = self.tree.as_ref()?;
        let step = self.points.len().div_ceil(SPACING_SAMPLES).max(1);
        let mut d: Vec<f64> = self
            .points
            .iter()
            .step_by(step)
            .filter_map(|q| nearest_positive_squared(tree, q))
            .collect();
        crate::stats::median_in_place(&mut d).map(f64::sqrt)
    }

    /// The exact closest point to `q` from the k-d tree alone.
    #[inline]
    pub fn nearest_in_tree(&self, q: &[f64; 3]) -> Option<(usize, f64)> {
        match &self.tree {
            Some(tree) => {
                let nn = tree
                    .query(q)
                    .nearest_one::<SquaredEuclidean<f64>>()
                    .execute();
                Some((nn.item as usize, nn.distance))
            }
            None => nearest_brute_force(&self.points, q),
        }
    }
}

/// The squared distance from `q` to the nearest point of `tree` at a positive distance, among
/// its four nearest (`None` when all four are copies of `q`).
pub fn nearest_positive_squared(tree: &ImmutableKdTree<f64, 3>, q: &[f64; 3]) -> Option<f64> {
    let four = std::num::NonZeroUsize::new(4)?;
    let near = tree
        .query(q)
        .nearest_n::<SquaredEuclidean<f64>>(four)
        .execute();
    near.iter().map(|r| r.distance).find(|&d| d > 0.0)
}

/// Exact closest point by scanning every point: `(index, squared distance)`.
pub fn nearest_brute_force(points: &[[f64; 3]], q: &[f64; 3]) -> Option<(usize, f64)> {
    let mut best: Option<(usize, f64)> = None;
    for (i, p) in points.iter().enumerate() {
        let d = (p[0] - q[0]).powi(2) + (p[1] - q[1]).powi(2) + (p[2] - q[2]).powi(2);
        if best.is_none_or(|(_, b)| d < b) {
            best = Some((i, d));
        }
    }
    best
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn spacing_of_a_regular_grid_with_copies() {
        // A 60x50 grid of 2 mm with every tenth point doubled: the spacing is 2 mm.
        let mut points = Vec::new();
        for k in 0..3000 {
            let p = [(k % 60) as f64 * 0.002, (k / 60) as f64 * 0.002, 1.0];
            points.push(p);
            if k % 10 == 0 {
                points.push(p);
            }
        }
        let s = PointIndex::new(points).spacing().unwrap();
        assert!((s - 0.002).abs() < 1e-12, "{s}");
        assert_eq!(PointIndex::new(Vec::new()).spacing(), None);
    }

    #[test]
    fn kd_tree_agrees_with_brute_force() {
        let mut s = 12345u64;
        let mut rnd = || {
            s = s
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            (s >> 11) as f64 / (1u64 << 53) as f64
        };
        let pts: Vec<[f64; 3]> = (0..5000).map(|_| [rnd(), rnd(), 0.1 * rnd()]).collect();
        let index = PointIndex::new(pts.clone());
        for _ in 0..500 {
            let q = [rnd() * 1.2 - 0.1, rnd() * 1.2 - 0.1, rnd() * 0.5 - 0.2];
            let (i, d) = index.nearest(&q).unwrap();
            let (j, e) = nearest_brute_force(&pts, &q).unwrap();
            assert!((d - e).abs() <= 1e-15, "kd {d} vs brute {e}");
            assert!(i == j || pts[i] == pts[j]);
        }
        assert!(PointIndex::new(Vec::new()).nearest(&[0.0; 3]).is_none());
    }
}
