//! Least-squares and robust plane fits (PCA with X84 rejection of point-to-plane distances).

use crate::grid::vec3;
use crate::stats::x84_threshold;

/// A plane with an orthonormal frame: `normal` is the smallest principal axis, `axis_u` the
/// largest, `axis_v = normal x axis_u`. Lengths in the points' units.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Plane {
    /// A point on the plane (the centroid of the points used).
    pub centroid: [f64; 3],
    /// Unit normal.
    pub normal: [f64; 3],
    /// Unit in-plane axis of largest spread.
    pub axis_u: [f64; 3],
    /// Unit in-plane axis completing a right-handed frame (`normal x axis_u`).
    pub axis_v: [f64; 3],
}

impl Plane {
    /// Signed distance of `p` to the plane, along `normal`.
    pub fn signed_distance(&self, p: [f64; 3]) -> f64 {
        vec3::dot(vec3::sub(p, self.centroid), self.normal)
    }

    /// In-plane coordinates `(u, v)` of the projection of `p`.
    pub fn to_plane(&self, p: [f64; 3]) -> [f64; 2] {
        let d = vec3::sub(p, self.centroid);
        [vec3::dot(d, self.axis_u), vec3::dot(d, self.axis_v)]
    }

    /// The 3D point of in-plane coordinates `(u, v)`.
    pub fn from_plane(&self, uv: [f64; 2]) -> [f64; 3] {
        vec3::add(
            self.centroid,
            vec3::add(
                vec3::scale(self.axis_u, uv[0]),
                vec3::scale(self.axis_v, uv[1]),
            ),
        )
    }
}

/// Centroid, covariance eigenvalues (ascending) and their unit eigenvectors of `points`: the
/// principal axes, the first the direction of least variance. `None` for fewer than 3 points.
pub fn principal_axes<'a>(
    points: impl IntoIterator<Item = &'a [f64; 3]> + Clone,
) -> Option<([f64; 3], [f64; 3], [[f64; 3]; 3])> {
    let mut n = 0usize;
    let mut c = [0.0; 3];
    for p in points.clone() {
        c = vec3::add(c, *p);
        n += 1;
    }
    if n < 3 {
        return None;
    }
    c = vec3::scale(c, 1.0 / n as f64);
    let mut m = [[0.0; 3]; 3];
    for p in points {
        let d = vec3::sub(*p, c);
        for i in 0..3 {
            for j in 0..3 {
                m[i][j] += d[i] * d[j];
            }
        }
    }
    let (vals, vecs) = symmetric_eigen3(m);
    Some((c, vals, vecs))
}

/// Least-squares plane through `points` (PCA). `None` for fewer than 3 points or when the
/// points are collinear or not finite.
pub fn fit_plane<'a>(points: impl IntoIterator<Item = &'a [f64; 3]> + Clone) -> Option<Plane> {
    let (c, vals, vecs) = principal_axes(points)?;
    if !vals.iter().all(|v| v.is_finite()) || vals[1] <= 1e-12 * vals[2].max(f64::MIN_POSITIVE) {
        return None;
    }
    let normal = vecs[0];
    let axis_u = vecs[2];
    let axis_v = vec3::normalize(vec3::cross(normal, axis_u));
    Some(Plane {
        centroid: c,
        normal,
        axis_u,
        axis_v,
    })
}

/// Robust plane: a least-median-of-squares start (the best of deterministic random triples, scored
/// on up to 2000 points), then repeated X84 rejection of point-to-plane distances and PCA refit.
/// Also returns the inlier flags of the final fit, one per point. Survives up to about half the
/// points being outliers.
pub fn fit_plane_robust(points: &[[f64; 3]]) -> Option<(Plane, Vec<bool>)> {
    let mut plane = least_median_plane(points)?;
    let mut inlier = vec![true; points.len()];
    let mut scratch = Vec::new();
    // A floor at rounding level of the cloud's extent: exact planar data has a MAD of zero.
    let floor = 1e-9 * bounding_diagonal(points);
    for _ in 0..8 {
        let d: Vec<f64> = points
            .iter()
            .map(|p| plane.signed_distance(*p).abs())
            .collect();
        let t = x84_threshold(&d, floor, &mut scratch);
        let next: Vec<bool> = d.iter().map(|&x| x <= t).collect();
        let changed = next != inlier;
        inlier = next;
        let kept = points
            .iter()
            .zip(&inlier)
            .filter(|(_, &k)| k)
            .map(|(p, _)| p);
        plane = fit_plane(kept)?;
        if !changed {
            break;
        }
    }
    Some((plane, inlier))
}

fn least_median_plane(points: &[[f64; 3]]) -> Option<Plane> {
    let n = points.len();
    if n < 3 {
        return None;
    }
    let mut state = 0x9E37_79B9_7F4A_7C15u64;
    let mut next = move || {
        state = state.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = state;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        ((z ^ (z >> 31)) % n as u64) as usize
    };
    let step = n.div_ceil(2000);
    let sample: Vec<[f64; 3]> = points.iter().step_by(step).copied().collect();
    let mut best: Option<(f64, Plane)> = None;
    let mut d = Vec::with_capacity(sample.len());
    for _ in 0..128 {
        let (a, b, c) = (points[next()], points[next()], points[next()]);
        let normal = vec3::cross(vec3::sub(b, a), vec3::sub(c, a));
        if vec3::norm(normal) <= 0.0 || !vec3::norm(normal).is_finite() {
            continue;
        }
        let normal = vec3::normalize(normal);
        d.clear();
        d.extend(
            sample
                .iter()
                .map(|p| vec3::dot(vec3::sub(*p, a), normal).abs()),
        );
        let med = crate::stats::median_in_place(&mut d).unwrap_or(f64::INFINITY);
        if best.as_ref().is_none_or(|(m, _)| med < *m) {
            let axis_u = vec3::normalize(vec3::sub(b, a));
            let axis_v = vec3::normalize(vec3::cross(normal, axis_u));
            best = Some((
                med,
                Plane {
                    centroid: a,
                    normal,
                    axis_u,
                    axis_v,
                },
            ));
        }
    }
    match best {
        Some((_, p)) => Some(p),
        None => fit_plane(points.iter()),
    }
}

/// Length of the diagonal of the axis-aligned bounding box of `points` (0 when empty).
pub fn bounding_diagonal(points: &[[f64; 3]]) -> f64 {
    let mut lo = [f64::INFINITY; 3];
    let mut hi = [f64::NEG_INFINITY; 3];
    for p in points {
        for k in 0..3 {
            lo[k] = lo[k].min(p[k]);
            hi[k] = hi[k].max(p[k]);
        }
    }
    if points.is_empty() {
        return 0.0;
    }
    vec3::dist(lo, hi)
}

/// Eigen-decomposition of a symmetric 3x3 matrix by cyclic Jacobi rotations.
/// Returns eigenvalues ascending and the matching unit eigenvectors.
pub fn symmetric_eigen3(a: [[f64; 3]; 3]) -> ([f64; 3], [[f64; 3]; 3]) {
    symmetric_eigen(a)
}

/// Eigen-decomposition of a symmetric NxN matrix by cyclic Jacobi rotations.
/// Returns eigenvalues ascending and the matching unit eigenvectors.
pub fn symmetric_eigen<const N: usize>(mut a: [[f64; N]; N]) -> ([f64; N], [[f64; N]; N]) {
    let mut v = [[0.0; N]; N];
    for (i, row) in v.iter_mut().enumerate() {
        row[i] = 1.0;
    }
    for _ in 0..64 {
        let mut off = 0.0;
        let mut diag = 0.0;
        for i in 0..N {
            diag += a[i][i].abs();
            for j in i + 1..N {
                off += a[i][j].abs();
            }
        }
        if off <= 1e-300 || off <= 1e-15 * diag {
            break;
        }
        for p in 0..N {
            for q in p + 1..N {
                if a[p][q] == 0.0 {
                    continue;
                }
                let theta = (a[q][q] - a[p][p]) / (2.0 * a[p][q]);
                let t = if theta == 0.0 {
                    1.0
                } else {
                    theta.signum() / (theta.abs() + (theta * theta + 1.0).sqrt())
                };
                let c = 1.0 / (t * t + 1.0).sqrt();
                let s = t * c;
                for k in 0..N {
                    let (akp, akq) = (a[k][p], a[k][q]);
                    a[k][p] = c * akp - s * akq;
                    a[k][q] = s * akp + c * akq;
                }
                for k in 0..N {
                    let (apk, aqk) = (a[p][k], a[q][k]);
                    a[p][k] = c * apk - s * aqk;
                    a[q][k] = s * apk + c * aqk;
                }
                for row in v.iter_mut() {
                    let (vp, vq) = (row[p], row[q]);
                    row[p] = c * vp - s * vq;
                    row[q] = s * vp + c * vq;
                }
            }
        }
    }
    let mut order = [0usize; N];
    for (i, o) in order.iter_mut().enumerate() {
        *o = i;
    }
    order.sort_by(|&i, &j| a[i][i].total_cmp(&a[j][j]));
    let mut vals = [0.0; N];
    let mut vecs = [[0.0; N]; N];
    for (k, &j) in order.iter().enumerate() {
        vals[k] = a[j][j];
        let norm = (0..N).map(|i| v[i][j] * v[i][j]).sum::<f64>().sqrt();
        for i in 0..N {
            vecs[k][i] = v[i][j] / norm;
        }
    }
    (vals, vecs)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn eigen_of_known_matrix() {
        let (vals, vecs) = symmetric_eigen3([[2.0, 1.0, 0.0], [1.0, 2.0, 0.0], [0.0, 0.0, 5.0]]);
        assert!(
            (vals[0] - 1.0).abs() < 1e-12
                && (vals[1] - 3.0).abs() < 1e-12
                && (vals[2] - 5.0).abs() < 1e-12
        );
        let e = vecs[0];
        assert!((e[0] + e[1]).abs() < 1e-9 && e[2].abs() < 1e-9);
    }

    #[test]
    fn robust_fit_ignores_outliers() {
        let mut pts = Vec::new();
        for i in 0..30 {
            for j in 0..20 {
                let (x, y) = (i as f64 * 0.01, j as f64 * 0.01);
                pts.push([x, y, 1.0 + 0.1 * x - 0.2 * y]);
            }
        }
        for k in 0..40 {
            pts.push([0.1 + k as f64 * 1e-3, 0.1, 3.0 + k as f64 * 0.01]);
        }
        let (plane, inlier) = fit_plane_robust(&pts).unwrap();
        let n = vec3::normalize([-0.1, 0.2, 1.0]);
        assert!(vec3::dot(plane.normal, n).abs() > 1.0 - 1e-9);
        assert!(inlier[600..].iter().all(|&k| !k));
        assert!(inlier[..600].iter().all(|&k| k));
    }
}
