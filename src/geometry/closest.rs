//! Exact closest-point queries on a frame's data points: a k-d tree, and for the points of a
//! range image first a window of pixels around the query's projection
//! ([`super::projective`]), which answers most queries exactly in O(1). A brute-force twin is
//! there for tests.

use super::projective::{ProjectiveMap, WindowResult};
use crate::io::intrinsics::Intrinsics;
use kiddo::{ImmutableKdTree, SquaredEuclidean};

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
