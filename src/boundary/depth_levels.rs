//! The spacing of the depth levels in a range image, measured on each frame (drape's addition).
//!
//! A structured-light or stereo sensor measures disparity and quantises it: its depths come on
//! levels `c z^2` apart (a Kinect v1's about 2.9 mm at 1 m and 6.5 mm at 1.5 m; `drape synth
//! --depth-step-mm`). The sheet is then seen as terraces, and two neighbouring pixels on a
//! smooth slope can differ by up to one level more than the slope gives: a steep flank passes
//! for a step, and the terrace beyond it for an object held in front ([`super::occluder`]).
//! A sensor whose depths are only rounded to its units (a time-of-flight camera, this
//! project's default generated sequences) has levels one unit apart.
//!
//! [`measure`]: over the sheet's pixels on the interior points' stride, the depths that at least [`MIN_LEVEL_PIXELS`] pixels
//! hold are the levels; each pair of consecutive levels gives its gap over the square of its
//! mean depth, and `c` is the median of these. Noise does not fill the gaps: the sensor
//! quantises last. A spacing under [`MIN_SPACING`] units at the sheet's median depth is read as
//! plain rounding (`c` = 0), so such images are read exactly as without this measurement.
//!
//! Where the levels are used (both only on images whose levels are measured):
//! - an occluder's step ([`super::occluder::Step::at`]) is one spacing, less the unit, larger;
//! - the interior depths are averaged ([`super::depth_noise::smoothing_radius`]) as if the noise
//!   were the spacing at the sheet's median depth, when that is more than the measured noise: a
//!   terrace's error is the same over its pixels, so a window smaller than a terrace reduces it
//!   less than it reduces independent noise, and a closest-point data term is as loose inside a
//!   band of terraces as inside a band of noise. At 1 m a Kinect v1's 2.9 mm levels give a 3x3
//!   window, at 1.5 m (6.5 mm) 5x5.

use super::contour::ContourContext;

/// A depth is a level when at least this many of the sheet's pixels hold it (so that an
/// outlier or a flying pixel between two levels is not one).
pub const MIN_LEVEL_PIXELS: u32 = 3;
/// Fewest pairs of consecutive levels for a measurement.
pub const MIN_LEVEL_PAIRS: usize = 2;
/// Levels closer than this many raw units at the sheet's median depth are plain rounding.
pub const MIN_SPACING: f64 = 1.5;

/// The levels' spacing `c z^2` (raw units, `c` per raw unit).
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct DepthLevels {
    /// `c`: the spacing at depth `z` is `c z^2` (0: plain rounding to units).
    pub per_square_depth: f64,
    /// The sheet's median raw depth (0 with plain rounding).
    pub median_depth: f64,
}

impl DepthLevels {
    /// Whether the depths come on levels wider than the units (module docs).
    pub fn quantised(self) -> bool {
        self.per_square_depth > 0.0
    }

    /// The spacing at the sheet's median depth, raw units; `None` with plain rounding.
    pub fn typical_spacing(self) -> Option<f64> {
        self.quantised().then(|| self.spacing(self.median_depth))
    }

    /// The spacing of the levels at raw depth `z`, raw units (1 with plain rounding).
    pub fn spacing(self, z: f64) -> f64 {
        (self.per_square_depth * z * z).max(1.0)
    }

    /// What the levels add to a difference of two depths near `z` beyond the unit's rounding,
    /// raw units (0 with plain rounding).
    pub fn excess(self, z: f64) -> f64 {
        self.spacing(z) - 1.0
    }
}

/// The levels of the raw depths `c.z` on the sheet's pixels (module docs), every `stride`-th
/// pixel in x and y.
pub fn measure(c: &ContourContext<'_>, stride: usize) -> DepthLevels {
    let stride = stride.max(1);
    let mut depths = Vec::new();
    for v in (0..c.h).step_by(stride) {
        for u in (0..c.w).step_by(stride) {
            let d = c.z[v * c.w + u];
            if d != 0 && c.is_surface(u, v) {
                depths.push(d);
            }
        }
    }
    levels_of(&depths)
}

/// [`measure`] on a list of raw depths (0 = none).
pub fn levels_of(depths: &[u16]) -> DepthLevels {
    let valid = || depths.iter().copied().filter(|&d| d != 0);
    let (Some(lo), Some(hi)) = (valid().min(), valid().max()) else {
        return DepthLevels::default();
    };
    let mut counts = vec![0u32; (hi - lo) as usize + 1];
    for d in valid() {
        counts[(d - lo) as usize] += 1;
    }
    let levels: Vec<f64> = (0..counts.len())
        .filter(|&i| counts[i] >= MIN_LEVEL_PIXELS)
        .map(|i| lo as f64 + i as f64)
        .collect();
    let mut ratios: Vec<f64> = levels
        .windows(2)
        .map(|p| {
            let mean = 0.5 * (p[0] + p[1]);
            (p[1] - p[0]) / (mean * mean)
        })
        .collect();
    if ratios.len() < MIN_LEVEL_PAIRS {
        return DepthLevels::default();
    }
    let m = ratios.len() / 2;
    let (_, &mut c, _) = ratios.select_nth_unstable_by(m, f64::total_cmp);
    let mut all: Vec<u16> = valid().collect();
    let half = all.len() / 2;
    let (_, &mut median, _) = all.select_nth_unstable(half);
    let median = median as f64;
    if c * median * median < MIN_SPACING {
        return DepthLevels::default();
    }
    DepthLevels {
        per_square_depth: c,
        median_depth: median,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::synth::sensor::disparity_level;

    /// Depths in millimetres of a slope from 900 to 1100 mm, with a deterministic jitter of
    /// `noise` mm, on levels `step` mm apart at 1 m (0: rounding only).
    fn slope(step: f64, noise: f64) -> Vec<u16> {
        (0..20_000)
            .map(|i| {
                let z = 0.9 + 0.2 * i as f64 / 20_000.0;
                let jitter = noise * 1e-3 * ((i * 7919 % 1000) as f64 / 500.0 - 1.0);
                (disparity_level(z + jitter, step) * 1000.0).round() as u16
            })
            .collect()
    }

    #[test]
    fn rounding_to_units_is_no_quantisation() {
        for noise in [0.0, 1.0, 3.0] {
            assert_eq!(levels_of(&slope(0.0, noise)), DepthLevels::default());
        }
        assert_eq!(DepthLevels::default().typical_spacing(), None);
        assert_eq!(DepthLevels::default().excess(1000.0), 0.0);
        assert_eq!(levels_of(&[]), DepthLevels::default());
        assert_eq!(levels_of(&[1000, 1000, 1000]), DepthLevels::default());
    }

    #[test]
    fn disparity_levels_are_measured() {
        for (step, noise) in [(2.9, 0.0), (2.9, 1.0), (6.0, 2.0), (2.0, 1.0)] {
            let levels = levels_of(&slope(step, noise));
            let at_1m = levels.spacing(1000.0);
            assert!((levels.median_depth - 1000.0).abs() <= 0.6 * step);
            let typical = levels.typical_spacing().unwrap();
            assert!((typical - at_1m).abs() < 0.01 * step);
            assert!((at_1m - step).abs() < 0.1 * step, "{step} mm: {at_1m}");
            assert!((levels.excess(1000.0) - (at_1m - 1.0)).abs() < 1e-12);
        }
    }

    #[test]
    fn stray_depths_between_the_levels_are_not_levels() {
        let mut depths = slope(2.9, 1.0);
        // One stray pixel on each millimetre (outliers, flying pixels).
        depths.extend(900..1100u16);
        let at_1m = levels_of(&depths).spacing(1000.0);
        assert!((at_1m - 2.9).abs() < 0.3, "{at_1m}");
    }
}
