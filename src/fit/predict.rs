//! Prediction of a frame's mesh from the last two fitted ones: constant velocity per vertex,
//! `x_k + (x_k - x_{k-1})`. The tracker uses it when the last two meshes come from consecutive
//! frames fitted without a re-initialisation or a jump, as the start of the rigid pre-alignment
//! and as the temporal term's target (so e_t penalises the change of velocity, not the motion;
//! without a prediction it is the paper's `|M - M_prev|^2`).
//!
//! Measured on the generated 30-frame sequences at 15x20 (mean LM steps, mean drift, without ->
//! with): flat 3.8 -> 5.7 steps, 2.4 -> 1.2 mm; bend 5.0 -> 4.8 steps, 1.9 -> 1.3 mm; and on
//! 20 frames at 64x64: flat 23.5 -> 17.2 steps, 2.5 -> 1.2 mm; bend 19.1 -> 9.0 steps,
//! 1.7 -> 0.9 mm. A rigid-only prediction (the best rigid motion from the previous fit to the
//! last, applied once more) and the prediction used only as the start (temporal term against
//! the last fit) gave the same drift with more steps (flat 15x20: 7.5 steps), so neither is used.

/// The constant-velocity prediction `2 current - before`, per vertex (both shape (R*C, 3)).
pub fn constant_velocity(current: &[[f64; 3]], before: &[[f64; 3]]) -> Vec<[f64; 3]> {
    current
        .iter()
        .zip(before)
        .map(|(c, b)| [2.0 * c[0] - b[0], 2.0 * c[1] - b[1], 2.0 * c[2] - b[2]])
        .collect()
}

#[cfg(test)]
mod tests {
    #[test]
    fn extrapolates_a_uniform_motion() {
        let before = [[0.0, 0.0, 1.0], [1.0, 0.0, 1.0]];
        let current = [[0.1, 0.0, 1.0], [1.1, 0.2, 1.0]];
        let p = super::constant_velocity(&current, &before);
        let want = [[0.2, 0.0, 1.0], [1.2, 0.4, 1.0]];
        for (a, b) in p.iter().zip(&want) {
            assert!(
                (0..3).all(|d| (a[d] - b[d]).abs() < 1e-12),
                "{a:?} vs {b:?}"
            );
        }
    }
}
