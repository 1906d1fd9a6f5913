//! Boundary points of a point cloud found on the surface itself, not on a plane projection, so
//! that curled or rolled ends are reached.
//!
//! The rules:
//!
//! 1. For every point, its [`NEIGHBOURS`] nearest neighbours (a k-d tree). Their covariance gives
//!    the local tangent plane (the two largest principal directions).
//! 2. The neighbours' offsets are projected into that plane and sorted by angle. A point is a
//!    boundary candidate when the largest angular gap between consecutive neighbours exceeds
//!    [`GAP_DEGREES`]: on the inside of a surface the neighbours surround the point; on its
//!    edge they lie on one side (the angular-gap criterion, as in PCL's `BoundaryEstimation`).
//! 3. Outer contour only: the candidates are linked when closer than [`LINK_SPACINGS`] times
//!    the cloud's median spacing, and chains holding fewer than [`MIN_CHAIN_SHARE`] of the
//!    largest chain's points are dropped. The rims of small holes (missing data inside the
//!    sheet) form short chains of their own and are not boundary.
//!
//! Work: one k-nearest query per point; about 50 ms for 20,000 points on this project's machine.

use super::spacing::median_spacing_3d;
use crate::geometry::plane::symmetric_eigen3;
use crate::grid::vec3;
use kiddo::{ImmutableKdTree, SquaredEuclidean};
use rayon::prelude::*;
use std::num::NonZeroUsize;

/// Neighbours of a point that decide whether it is on the boundary.
pub const NEIGHBOURS: usize = 20;
/// Largest angular gap between neighbours of an inside point, degrees.
pub const GAP_DEGREES: f64 = 130.0;
/// The neighbour search is first bounded to this many spacings (the same neighbours, found
/// sooner; a point with fewer within it searches the whole tree).
const SEARCH_SPACINGS: f64 = 4.0;
/// Boundary candidates closer than this many spacings are one chain.
pub const LINK_SPACINGS: f64 = 3.0;
/// Chains with fewer points than this share of the largest chain are dropped.
pub const MIN_CHAIN_SHARE: f64 = 0.05;

/// Boundary flags of `points` (shape (n, 3), finite) by the rules in the module docs.
pub fn surface_boundary(points: &[[f64; 3]]) -> Vec<bool> {
    surface_edges(points).0
}

/// The sheet's outline estimated from `points` (shape (n, 3), finite): boundary flags (module
/// docs) and, per point, where the sheet ends. A boundary point's estimate is the point moved
/// outwards (along the middle of its largest angular gap, in its tangent plane) by the excess
/// of the mean sample spacing (the square root of the area per point, from each point's k-th
/// neighbour distance, median over the points) over the median nearest-neighbour spacing. On a
/// regular grid of pixels the two agree and nothing moves (the last pixels are within half a
/// pixel of the edge); on a random subsample (a sparse sensor) the last samples lie inside the
/// edge by about that excess (measured on generated sparse clouds: the developed size comes
/// out 3.5% short without it, within 1% with it). Other points are unchanged.
pub fn surface_edges(points: &[[f64; 3]]) -> (Vec<bool>, Vec<[f64; 3]>) {
    let n = points.len();
    let mut flags = vec![false; n];
    let mut outline = points.to_vec();
    if n <= NEIGHBOURS {
        return (flags, outline);
    }
    let Ok(tree) = ImmutableKdTree::<f64, 3>::new_from_slice(points) else {
        return (flags, outline);
    };
    let k = NonZeroUsize::new(NEIGHBOURS + 1).expect("positive");
    let nearest = median_spacing_3d(points);
    // On an evenly sampled surface the 21 nearest lie within 2.3 spacings.
    let reach = nearest.map_or(f64::INFINITY, |s| (SEARCH_SPACINGS * s).powi(2));
    // One point's neighbourhood at a time, independent of the others: on the rayon pool.
    let per_point: Vec<Option<PointEdge>> = points
        .par_iter()
        .enumerate()
        .map_init(
            || Vec::with_capacity(NEIGHBOURS),
            |angles, (i, p)| point_edge(&tree, points, i, p, k, reach, angles),
        )
        .collect();
    let mut outward = vec![[0.0; 3]; n];
    let mut area_spacing = Vec::with_capacity(n);
    for (i, e) in per_point.into_iter().enumerate() {
        if let Some(e) = e {
            area_spacing.extend(e.area_spacing);
            flags[i] = e.boundary;
            outward[i] = e.outward;
        }
    }
    if let Some(spacing) = nearest {
        keep_long_chains(points, &mut flags, spacing);
    }
    let mean_spacing = crate::stats::median_in_place(&mut area_spacing);
    if let (Some(mean), Some(nearest)) = (mean_spacing, nearest) {
        let spacing = (mean - nearest).max(0.0);
        for i in (0..n).filter(|&i| flags[i]) {
            outline[i] = vec3::add(points[i], vec3::scale(outward[i], spacing));
        }
    }
    (flags, outline)
}

/// One point's boundary test.
struct PointEdge {
    /// The largest angular gap between its neighbours exceeds [`GAP_DEGREES`].
    boundary: bool,
    /// Unit direction, in the neighbours' plane, of the middle of that gap.
    outward: [f64; 3],
    /// The spacing `sqrt(pi r^2 / k)` from the k-th neighbour's distance `r`.
    area_spacing: Option<f64>,
}

/// The boundary test of point `i` at `p` from its `k` nearest points in `tree` (`None` when
/// fewer than 4 of them are at a positive distance); `reach` is a squared distance within
/// which they are likely to lie (a bound on the search, not on the answer); `angles` is
/// scratch space.
fn point_edge(
    tree: &ImmutableKdTree<f64, 3>,
    points: &[[f64; 3]],
    i: usize,
    p: &[f64; 3],
    k: NonZeroUsize,
    reach: f64,
    angles: &mut Vec<f64>,
) -> Option<PointEdge> {
    // The k nearest within `reach` (squared) are the k nearest; fewer, and the whole tree is
    // searched.
    let mut near = tree
        .query(p)
        .nearest_n::<SquaredEuclidean<f64>>(k)
        .within(reach)
        .execute();
    if near.len() < k.get() {
        near = tree
            .query(p)
            .nearest_n::<SquaredEuclidean<f64>>(k)
            .execute();
    }
    let nb: Vec<[f64; 3]> = near
        .iter()
        .filter(|r| r.item as usize != i && r.distance > 0.0)
        .map(|r| points[r.item as usize])
        .collect();
    if nb.len() < 4 {
        return None;
    }
    // The k-th neighbour's distance gives the area per point: pi r^2 / k.
    let area_spacing = near
        .last()
        .map(|far| (std::f64::consts::PI * far.distance / NEIGHBOURS as f64).sqrt());
    let c = vec3::scale(
        nb.iter().fold([0.0; 3], |s, q| vec3::add(s, *q)),
        1.0 / nb.len() as f64,
    );
    let mut m = [[0.0; 3]; 3];
    for q in &nb {
        let d = vec3::sub(*q, c);
        for a in 0..3 {
            for b in 0..3 {
                m[a][b] += d[a] * d[b];
            }
        }
    }
    let (_, vecs) = symmetric_eigen3(m);
    let (e1, e2) = (vecs[2], vecs[1]);
    angles.clear();
    for q in &nb {
        let d = vec3::sub(*q, *p);
        angles.push(vec3::dot(d, e2).atan2(vec3::dot(d, e1)));
    }
    angles.sort_by(f64::total_cmp);
    let mut gap = angles[0] + std::f64::consts::TAU - angles[angles.len() - 1];
    let mut middle = angles[angles.len() - 1] + 0.5 * gap;
    for w in angles.windows(2) {
        if w[1] - w[0] > gap {
            gap = w[1] - w[0];
            middle = 0.5 * (w[0] + w[1]);
        }
    }
    let (sm, cm) = middle.sin_cos();
    Some(PointEdge {
        boundary: gap > GAP_DEGREES.to_radians(),
        outward: vec3::add(vec3::scale(e1, cm), vec3::scale(e2, sm)),
        area_spacing,
    })
}

/// Drops chains of boundary candidates shorter than [`MIN_CHAIN_SHARE`] of the longest.
fn keep_long_chains(points: &[[f64; 3]], flags: &mut [bool], spacing: f64) {
    let idx: Vec<usize> = (0..points.len()).filter(|&i| flags[i]).collect();
    if idx.len() < 2 {
        return;
    }
    let cand: Vec<[f64; 3]> = idx.iter().map(|&i| points[i]).collect();
    let Ok(tree) = ImmutableKdTree::<f64, 3>::new_from_slice(&cand) else {
        return;
    };
    let radius2 = (LINK_SPACINGS * spacing).powi(2);
    let mut chain = vec![usize::MAX; cand.len()];
    let mut sizes = Vec::new();
    for start in 0..cand.len() {
        if chain[start] != usize::MAX {
            continue;
        }
        let id = sizes.len();
        let mut count = 0usize;
        let mut stack = vec![start];
        chain[start] = id;
        while let Some(a) = stack.pop() {
            count += 1;
            let near = tree
                .query(&cand[a])
                .within::<SquaredEuclidean<f64>>(radius2)
                .unsorted()
                .execute();
            for r in near {
                let b = r.item as usize;
                if chain[b] == usize::MAX {
                    chain[b] = id;
                    stack.push(b);
                }
            }
        }
        sizes.push(count);
    }
    let longest = sizes.iter().copied().max().unwrap_or(0);
    let min = (MIN_CHAIN_SHARE * longest as f64).ceil() as usize;
    for (j, &i) in idx.iter().enumerate() {
        flags[i] = sizes[chain[j]] >= min;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A sheet of 0.32 x 0.24 rolled through 200 degrees, jittered samples about 7 mm apart,
    /// with a hole: the boundary is found on the curled ends and not around the hole.
    #[test]
    fn curled_sheet_edges_and_no_hole_rim() {
        let (w, h) = (0.32, 0.24);
        let kappa = 200f64.to_radians() / w;
        let mut pts = Vec::new();
        let mut st = Vec::new();
        let mut seed = 12345u64;
        let mut rnd = || {
            seed = seed
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            (seed >> 11) as f64 / (1u64 << 53) as f64
        };
        for i in 0..46 {
            for j in 0..35 {
                let s = (i as f64 + 0.3 * (rnd() - 0.5)) / 45.0 * w;
                let t = (j as f64 + 0.3 * (rnd() - 0.5)) / 34.0 * h;
                let (s, t) = (s.clamp(0.0, w), t.clamp(0.0, h));
                if ((s - 0.16f64).powi(2) + (t - 0.12f64).powi(2)).sqrt() < 0.012 {
                    continue;
                }
                let u = s - 0.5 * w;
                let p = [
                    (kappa * u).sin() / kappa,
                    t,
                    1.0 + (1.0 - (kappa * u).cos()) / kappa,
                ];
                pts.push(p);
                st.push([s, t]);
            }
        }
        let flags = surface_boundary(&pts);
        let edge_dist = |q: [f64; 2]| q[0].min(w - q[0]).min(q[1]).min(h - q[1]);
        let mut on_ends = 0;
        for (k, &f) in flags.iter().enumerate() {
            let d = edge_dist(st[k]);
            if f {
                assert!(d < 0.012, "boundary point {:?} {d} m inside", st[k]);
            }
            if d < 0.003 && (st[k][0] < 0.003 || st[k][0] > w - 0.003) {
                on_ends += 1;
                assert!(f, "curled end point {:?} not boundary", st[k]);
            }
        }
        assert!(on_ends > 50, "{on_ends}");
        let outer = flags
            .iter()
            .zip(&st)
            .filter(|(&f, q)| f && edge_dist(**q) < 0.003);
        assert!(outer.count() > 140);
    }
}
