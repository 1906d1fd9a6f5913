//! Folds smaller than the sheet: the bending weight lowered for the whole capture when, on its
//! first frame, the data lie farther from the mesh than the sensor's noise explains (drape's
//! addition; README, "Sheet size and the bending weight").
//!
//! The bending's reference length is the sheet's own `h0` (`cost::scale`), as the paper's
//! weights in grid-index units imply: relative to the data term, a fold of wavelength `l` costs
//! `ls * (h0 / l)^4`. Folds that grow with the sheet are smoothed alike on any sheet, but a fold
//! of a given size is smoothed `(h0 / h0')^4` times more on a larger sheet: an isometric wave
//! of 0.25 m wavelength came out 0.64 mm RMS on the default 0.32 x 0.24 m sheet and 3.13 mm on a
//! 0.6 x 0.45 m one, flattened, at every grid size.
//!
//! The rule, on the first fitted frame only (its result then holds for every frame, and a
//! resumed capture restores it): when the sheet's `h0` exceeds [`FOLD_LENGTH`] (the default
//! sheet's) and the data are not explained by the noise ([`unexplained`]: the inlier points'
//! RMS distance to the mesh over [`RESIDUAL_RATIO`] times the frame's delivered noise, and the
//! excess `sqrt(d^2 - noise^2)` over [`RESIDUAL_EXCESS`]), the bending weight is multiplied by
//! `(FOLD_LENGTH / h0)^4` ([`bending_factor`]): the bending of a sheet of the default size,
//! and the first frame is fitted again with it. Frames without a measured noise (clouds with
//! `boundary` flags) and a bending weight given explicitly keep the weight as it is. The noise
//! is in metres (range images; clouds read as metres, as their noise rule reads them, and
//! left out when their noise would be over [`MAX_NOISE`], that is in other units).
//!
//! Measured (60 frames, 15x20, seed 7): the waves of 0.45 x 0.34, 0.6 x 0.45 and 0.8 x 0.6 m
//! sheets are lowered (factors 0.27, 0.086, 0.027; 1.48 -> 0.63, 3.13 -> 0.67, 5.86 -> 0.74 mm
//! RMS); flat, `bend` and `curl` sheets of the same sizes are not (first frames' ratios
//! 0.96-1.09), and the default-size sheets of the README's tables are never checked, so their
//! meshes are unchanged to the byte.

/// The data's RMS distance from the mesh over this many times the delivered noise is more
/// than the noise explains (with [`RESIDUAL_EXCESS`]). Measured (medians over 60 frames): 0.9-1.25
/// on the README's sequences, 1.4 on the stretching `wave` under `--material cloth`, 1.9-6.4 on
/// isometric waves of 0.45-0.8 m sheets.
pub const RESIDUAL_RATIO: f64 = 1.5;

/// The excess `sqrt(d^2 - noise^2)` over which [`RESIDUAL_RATIO`] counts, metres (a light
/// sensor's 0.5 mm noise makes a ratio of 1.6 out of a 0.65 mm excess on a well-fitted wave).
pub const RESIDUAL_EXCESS: f64 = 1e-3;

/// Frames whose delivered noise is above this, read as metres, are left out: their points are
/// in other units (a cloud in millimetres measures 1 mm of noise as 1).
pub const MAX_NOISE: f64 = 0.01;

/// The bending's reference length for folds of a fixed size, metres: `h0` of the default
/// 0.32 x 0.24 m sheet (`sqrt(0.32 * 0.24 / (14 * 19))`, 17.0 mm).
pub const FOLD_LENGTH: f64 = 0.017;

/// Whether data at RMS distance `distance` from the mesh are more than sensor noise `noise`
/// explains (module docs); false without a positive noise.
pub fn unexplained(distance: f64, noise: f64) -> bool {
    if noise.is_nan() || noise <= 0.0 {
        return false;
    }
    let excess = (distance * distance - noise * noise).max(0.0).sqrt();
    distance > RESIDUAL_RATIO * noise && excess > RESIDUAL_EXCESS
}

/// The factor on the bending weight of a sheet of reference length `h0`: `(FOLD_LENGTH /
/// h0)^4` when `h0` exceeds [`FOLD_LENGTH`], else `None` (a smaller sheet's bending is already
/// the weaker).
pub fn bending_factor(h0: f64) -> Option<f64> {
    (h0 > FOLD_LENGTH).then(|| (FOLD_LENGTH / h0).powi(4))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_noise_explains_distances_up_to_its_ratio_and_excess() {
        assert!(!unexplained(1.05e-3, 1.05e-3));
        // 3.6 times the noise: a flattened wave.
        assert!(unexplained(3.81e-3, 1.05e-3));
        // 1.6 times a light sensor's noise, but 0.65 mm of excess.
        assert!(!unexplained(0.83e-3, 0.52e-3));
        assert!(!unexplained(1.0, 0.0));
        assert!(!unexplained(1.0, f64::NAN));
    }

    #[test]
    fn the_bending_factor_is_the_default_sheets_bending() {
        assert_eq!(bending_factor(0.010), None);
        let h0 = (0.6f64 * 0.45 / 266.0).sqrt();
        let f = bending_factor(h0).unwrap();
        assert!((f - (0.0768f64 / 0.27).powi(2)).abs() < 0.003, "{f}");
    }
}
