//! The sampling spacing of a point cloud: what the cloud rules (the sheet's cluster, its outline
//! on the surface) measure their radii in.

use kiddo::{ImmutableKdTree, SquaredEuclidean};
use std::num::NonZeroUsize;

/// Points sampled to estimate the spacing.
const SPACING_SAMPLES: usize = 2000;

/// Median distance from a sample of up to 2000 of `points` (shape (n, 3)) to their nearest
/// other point; `None` when no sampled point has a neighbour at a positive distance.
pub fn median_spacing_3d(points: &[[f64; 3]]) -> Option<f64> {
    if points.len() < 2 {
        return None;
    }
    let tree: ImmutableKdTree<f64, 3> = ImmutableKdTree::new_from_slice(points).ok()?;
    let step = points.len().div_ceil(SPACING_SAMPLES);
    let four = NonZeroUsize::new(4)?;
    let mut d: Vec<f64> = points
        .iter()
        .step_by(step)
        .filter_map(|q| {
            let near = tree
                .query(q)
                .nearest_n::<SquaredEuclidean<f64>>(four)
                .execute();
            near.iter().map(|r| r.distance).find(|&d| d > 0.0)
        })
        .collect();
    if d.is_empty() {
        return None;
    }
    let mid = d.len() / 2;
    let median = *d.select_nth_unstable_by(mid, f64::total_cmp).1;
    Some(median.sqrt()).filter(|s| s.is_finite() && *s > 0.0)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn median_spacing_matches_a_brute_force_scan() {
        let mut state = 0x9E37_79B9_7F4A_7C15u64;
        let mut next = || {
            state ^= state << 13;
            state ^= state >> 7;
            state ^= state << 17;
            (state >> 11) as f64 / (1u64 << 53) as f64
        };
        let points: Vec<[f64; 3]> = (0..500).map(|_| [next(), next(), 0.1 * next()]).collect();
        let mut brute: Vec<f64> = points
            .iter()
            .enumerate()
            .map(|(i, p)| {
                points
                    .iter()
                    .enumerate()
                    .filter(|&(j, _)| j != i)
                    .map(|(_, q)| {
                        ((p[0] - q[0]).powi(2) + (p[1] - q[1]).powi(2) + (p[2] - q[2]).powi(2))
                            .sqrt()
                    })
                    .fold(f64::INFINITY, f64::min)
            })
            .collect();
        brute.sort_by(f64::total_cmp);
        let expected = brute[brute.len() / 2];
        let got = median_spacing_3d(&points).unwrap();
        assert!((got - expected).abs() < 1e-12, "{got} vs {expected}");
    }

    #[test]
    fn degenerate_inputs_have_no_spacing() {
        assert_eq!(median_spacing_3d(&[]), None);
        assert_eq!(median_spacing_3d(&[[1.0, 2.0, 3.0]; 10]), None);
    }
}
