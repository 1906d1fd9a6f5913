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
//! [`measure`]: over the sheet's pixels on the interior points' stride, the depths that at least
//! [`MIN_LEVEL_PIXELS`] pixels hold are the levels, if they hold [`MIN_ON_LEVELS`] of the pixels
//! (else the depths are too few for their range to tell); each pair of consecutive levels
//! gives its gap over the square of its mean depth, and `c` is the median of these. Noise does not fill the gaps: the sensor
//! quantises last. A spacing under [`MIN_SPACING`] units at the sheet's median depth is read as
//! plain rounding (`c` = 0), so such images are read exactly as without this measurement.
//!
//! Clouds without boundary flags ([`measure_cloud`]): the same on the sheet cluster's `z`, read
//! as metres ([`CLOUD_UNIT`], as the averaging rule reads them; a cloud whose median depth is
//! beyond [`CLOUD_METRES_UP_TO`] is in millimetres, unit 1), the levels being the values
//! that at least [`MIN_LEVEL_PIXELS`] points hold exactly (a cloud back-projected from integer
//! depths keeps them; one moved into another frame has none and is read as before).
//!
//! Where the levels are used (both only on images whose levels are measured):
//! - an occluder's step ([`super::occluder::Step::at`]; for clouds on their direction grid,
//!   `boundary::cloud_occluder`) is one spacing, less the unit, larger;
//! - the interior depths are averaged ([`super::depth_noise::smoothing_radius`]) as if the noise
//!   were the spacing at the sheet's median depth, when that is more than the measured noise: a
//!   terrace's error is the same over its pixels, so a window smaller than a terrace reduces it
//!   less than it reduces independent noise, and a closest-point data term is as loose inside a
//!   band of terraces as inside a band of noise. At 1 m a Kinect v1's 2.9 mm levels give a 3x3
//!   window, at 1.5 m (6.5 mm) 5x5 (clouds: the 9 and 25 nearest directions,
//!   [`super::cloud_noise`]).

use super::contour::ContourContext;

/// A depth is a level when at least this many of the sheet's pixels hold it (so that an
/// outlier or a flying pixel between two levels is not one).
pub const MIN_LEVEL_PIXELS: u32 = 3;
/// Fewest pairs of consecutive levels for a measurement.
pub const MIN_LEVEL_PAIRS: usize = 2;
/// The levels hold at least this share of the depths (a sensor's levels hold all but its
/// outliers; where the depths are too few for their range, so that many units hold fewer
/// than [`MIN_LEVEL_PIXELS`], the units that do are no levels).
pub const MIN_ON_LEVELS: f64 = 0.9;
/// Levels closer than this many units at the sheet's median depth are plain rounding.
pub const MIN_SPACING: f64 = 1.5;
/// The unit of a cloud's depths, read as metres (as the averaging rule reads them,
/// [`super::cloud_noise`]): a cloud back-projected from millimetre depths is plain rounding.
pub const CLOUD_UNIT: f64 = 1e-3;
/// ... unless its median depth is more than this: no sheet is seen that far in metres, so the
/// cloud is in millimetres (or a finer unit) and its unit is 1.
pub const CLOUD_METRES_UP_TO: f64 = 100.0;

/// The levels' spacing `c z^2` (in the depths' units).
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct DepthLevels {
    /// `c`: the spacing at depth `z` is `c z^2` (0: plain rounding to units).
    pub per_square_depth: f64,
    /// The sheet's median depth (0 with plain rounding).
    pub median_depth: f64,
    /// The depths' unit, their plain rounding (1 for a range image's raw depths; 0 with plain
    /// rounding, where it is not needed).
    pub unit: f64,
}

impl DepthLevels {
    /// Whether the depths come on levels wider than the units (module docs).
    pub fn quantised(self) -> bool {
        self.per_square_depth > 0.0
    }

    /// The spacing at the sheet's median depth; `None` with plain rounding.
    pub fn typical_spacing(self) -> Option<f64> {
        self.quantised().then(|| self.spacing(self.median_depth))
    }

    /// The spacing of the levels at depth `z`, at least the unit.
    pub fn spacing(self, z: f64) -> f64 {
        (self.per_square_depth * z * z).max(self.unit)
    }

    /// What the levels add to a difference of two depths near `z` beyond the unit's rounding
    /// (0 with plain rounding).
    pub fn excess(self, z: f64) -> f64 {
        self.spacing(z) - self.unit
    }

    /// The same levels for depths multiplied by `factor` (a change of units).
    pub fn scaled(self, factor: f64) -> DepthLevels {
        if !self.quantised() || factor.is_nan() || factor <= 0.0 {
            return DepthLevels::default();
        }
        DepthLevels {
            per_square_depth: self.per_square_depth / factor,
            median_depth: self.median_depth * factor,
            unit: self.unit * factor,
        }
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
                depths.push(d as f64);
            }
        }
    }
    levels_of(depths, 1.0)
}

/// The levels of a cloud's sheet points, their `z` read as metres ([`CLOUD_UNIT`]), or as
/// whole units beyond [`CLOUD_METRES_UP_TO`].
pub fn measure_cloud(points: &[[f64; 3]]) -> DepthLevels {
    let z = points.iter().map(|p| p[2]).collect();
    levels_in_units(z, |median| {
        if median > CLOUD_METRES_UP_TO {
            1.0
        } else {
            CLOUD_UNIT
        }
    })
}

/// [`measure`] on a list of depths in units `unit` (non-positive and non-finite ones left out).
pub fn levels_of(depths: Vec<f64>, unit: f64) -> DepthLevels {
    levels_in_units(depths, |_| unit)
}

/// [`levels_of`] with the unit given by the depths' median.
fn levels_in_units(mut depths: Vec<f64>, unit_at: impl Fn(f64) -> f64) -> DepthLevels {
    depths.retain(|d| d.is_finite() && *d > 0.0);
    if depths.is_empty() {
        return DepthLevels::default();
    }
    depths.sort_unstable_by(f64::total_cmp);
    let median = depths[depths.len() / 2];
    let unit = unit_at(median);
    let mut levels = Vec::new();
    let (mut start, mut on_levels) = (0, 0);
    while start < depths.len() {
        let end = start + depths[start..].partition_point(|&d| d == depths[start]);
        if end - start >= MIN_LEVEL_PIXELS as usize {
            levels.push(depths[start]);
            on_levels += end - start;
        }
        start = end;
    }
    if (on_levels as f64) < MIN_ON_LEVELS * depths.len() as f64 {
        return DepthLevels::default();
    }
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
    if c * median * median < MIN_SPACING * unit {
        return DepthLevels::default();
    }
    DepthLevels {
        per_square_depth: c,
        median_depth: median,
        unit,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::synth::sensor::disparity_level;

    /// Depths in millimetres of a slope from 900 to 1100 mm, with a deterministic jitter of
    /// `noise` mm, on levels `step` mm apart at 1 m (0: rounding only).
    fn slope(step: f64, noise: f64) -> Vec<f64> {
        (0..20_000)
            .map(|i| {
                let z = 0.9 + 0.2 * i as f64 / 20_000.0;
                let jitter = noise * 1e-3 * ((i * 7919 % 1000) as f64 / 500.0 - 1.0);
                (disparity_level(z + jitter, step) * 1000.0).round()
            })
            .collect()
    }

    #[test]
    fn rounding_to_units_is_no_quantisation() {
        for noise in [0.0, 1.0, 3.0] {
            assert_eq!(levels_of(slope(0.0, noise), 1.0), DepthLevels::default());
        }
        assert_eq!(DepthLevels::default().typical_spacing(), None);
        assert_eq!(DepthLevels::default().excess(1000.0), 0.0);
        assert_eq!(levels_of(vec![], 1.0), DepthLevels::default());
        assert_eq!(levels_of(vec![1000.0; 3], 1.0), DepthLevels::default());
        // A cloud of millimetre depths read as metres, and one in millimetres.
        let metres = slope(0.0, 1.0).iter().map(|d| d / 1000.0).collect();
        assert_eq!(levels_of(metres, CLOUD_UNIT), DepthLevels::default());
        let points = |depths: Vec<f64>| -> Vec<[f64; 3]> {
            depths.into_iter().map(|z| [0.0, 0.0, z]).collect()
        };
        let millimetres = points(slope(0.0, 1.0));
        assert_eq!(measure_cloud(&millimetres), DepthLevels::default());
        let kinect = points(slope(2.9, 1.0).iter().map(|d| d / 1000.0).collect());
        assert!((measure_cloud(&kinect).spacing(1.0) - 2.9e-3).abs() < 0.3e-3);
    }

    #[test]
    fn too_few_depths_for_their_range_are_no_levels() {
        // 450 exact millimetre depths drawn over 300 mm (a steep, small sheet without noise):
        // 1.5 a millimetre, so the millimetres held by 3 or more are a few, far apart.
        let mut state = 7u64;
        let sparse: Vec<f64> = (0..450)
            .map(|_| {
                state = state
                    .wrapping_mul(6364136223846793005)
                    .wrapping_add(1442695040888963407);
                (800.0 + 300.0 * (state >> 11) as f64 / (1u64 << 53) as f64).round()
            })
            .collect();
        assert_eq!(levels_of(sparse, 1.0), DepthLevels::default());
    }

    #[test]
    fn disparity_levels_are_measured() {
        for (step, noise) in [(2.9, 0.0), (2.9, 1.0), (6.0, 2.0), (2.0, 1.0)] {
            let levels = levels_of(slope(step, noise), 1.0);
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
        depths.extend((900..1100).map(f64::from));
        let levels = levels_of(depths, 1.0);
        let at_1m = levels.spacing(1000.0);
        assert!((at_1m - 2.9).abs() < 0.3, "{at_1m}");
        // The same in metres, and scaled back.
        let metres = levels.scaled(1e-3);
        assert!((metres.spacing(1.0) - 2.9e-3).abs() < 0.3e-3);
        assert!((metres.scaled(1e3).spacing(1000.0) - at_1m).abs() < 1e-9);
        assert!((metres.excess(1.0) - (metres.spacing(1.0) - 1e-3)).abs() < 1e-15);
    }
}
