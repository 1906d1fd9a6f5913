//! Weighted rigid alignment of point pairs (Horn's closed form with unit quaternions).

use super::plane::symmetric_eigen;
use crate::grid::vec3;

/// A rotation (row-major 3x3) and a translation: `p -> R p + t`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Rigid {
    /// Rotation matrix, row-major.
    pub rotation: [[f64; 3]; 3],
    /// Translation.
    pub translation: [f64; 3],
}

impl Rigid {
    /// Applies the motion to `p`.
    pub fn apply(&self, p: [f64; 3]) -> [f64; 3] {
        let r = &self.rotation;
        vec3::add(
            [vec3::dot(r[0], p), vec3::dot(r[1], p), vec3::dot(r[2], p)],
            self.translation,
        )
    }
}

/// The rigid motion minimising `sum w_i |R a_i + t - b_i|^2`. `None` without positive weight.
pub fn align(a: &[[f64; 3]], b: &[[f64; 3]], w: &[f64]) -> Option<Rigid> {
    let total: f64 = w.iter().sum();
    if !(total > 0.0) {
        return None;
    }
    let mut ca = [0.0; 3];
    let mut cb = [0.0; 3];
    for i in 0..a.len() {
        ca = vec3::add(ca, vec3::scale(a[i], w[i]));
        cb = vec3::add(cb, vec3::scale(b[i], w[i]));
    }
    ca = vec3::scale(ca, 1.0 / total);
    cb = vec3::scale(cb, 1.0 / total);
    let mut s = [[0.0; 3]; 3];
    for i in 0..a.len() {
        let (p, q) = (vec3::sub(a[i], ca), vec3::sub(b[i], cb));
        for j in 0..3 {
            for k in 0..3 {
                s[j][k] += w[i] * p[j] * q[k];
            }
        }
    }
    let (sxx, sxy, sxz, syx, syy, syz, szx, szy, szz) = (
        s[0][0], s[0][1], s[0][2], s[1][0], s[1][1], s[1][2], s[2][0], s[2][1], s[2][2],
    );
    let n = [
        [sxx + syy + szz, syz - szy, szx - sxz, sxy - syx],
        [syz - szy, sxx - syy - szz, sxy + syx, szx + sxz],
        [szx - sxz, sxy + syx, -sxx + syy - szz, syz + szy],
        [sxy - syx, szx + sxz, syz + szy, -sxx - syy + szz],
    ];
    let (_, vecs) = symmetric_eigen(n);
    let [q0, qx, qy, qz] = vecs[3];
    let rotation = [
        [
            q0 * q0 + qx * qx - qy * qy - qz * qz,
            2.0 * (qx * qy - q0 * qz),
            2.0 * (qx * qz + q0 * qy),
        ],
        [
            2.0 * (qy * qx + q0 * qz),
            q0 * q0 - qx * qx + qy * qy - qz * qz,
            2.0 * (qy * qz - q0 * qx),
        ],
        [
            2.0 * (qz * qx - q0 * qy),
            2.0 * (qz * qy + q0 * qx),
            q0 * q0 - qx * qx - qy * qy + qz * qz,
        ],
    ];
    let r = Rigid {
        rotation,
        translation: [0.0; 3],
    };
    let translation = vec3::sub(cb, r.apply(ca));
    Some(Rigid {
        rotation,
        translation,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn recovers_a_known_motion() {
        let (c, s) = (0.2f64.cos(), 0.2f64.sin());
        let truth = Rigid {
            rotation: [
                [c, -s, 0.0],
                [s * 0.8, c * 0.8, 0.6],
                [-s * 0.6, -c * 0.6, 0.8],
            ],
            translation: [0.1, -0.2, 0.3],
        };
        let a: Vec<[f64; 3]> = (0..50)
            .map(|i| {
                [
                    (i as f64 * 0.37).sin(),
                    (i as f64 * 0.11).cos(),
                    i as f64 * 0.01,
                ]
            })
            .collect();
        let b: Vec<[f64; 3]> = a.iter().map(|p| truth.apply(*p)).collect();
        let r = align(&a, &b, &vec![1.0; 50]).unwrap();
        for (p, q) in a.iter().zip(&b) {
            assert!(vec3::dist(r.apply(*p), *q) < 1e-9);
        }
    }
}
