//! Robust statistics, below the cost and the geometry that both use them: the median and the
//! X84 rejection rule (Hampel): a residual is an outlier when it lies more than 5.2 median
//! absolute deviations (MAD) above the median. 5.2 MAD is about 3.5 standard deviations of a
//! Gaussian.
//!
//! drape applies the rule one-sided, to residual *magnitudes* (distances): a distance far below
//! the median is a good correspondence, never an outlier. A floor on the threshold (a length in
//! data units set by the caller: the capture uses the reference spacing of [`crate::cost::scale`],
//! which depends on the sheet and not on the grid) keeps exact data from rejecting vertices for
//! differences at rounding level, where the MAD is zero.

/// The paper's constant: 5.2 MAD.
pub const X84_MADS: f64 = 5.2;

/// Median of `values` (reordered in place). `None` when empty.
pub fn median_in_place(values: &mut [f64]) -> Option<f64> {
    if values.is_empty() {
        return None;
    }
    let n = values.len();
    let mid = n / 2;
    let (_, m, _) = values.select_nth_unstable_by(mid, f64::total_cmp);
    let upper = *m;
    if n % 2 == 1 {
        return Some(upper);
    }
    let lower = values[..mid]
        .iter()
        .copied()
        .fold(f64::NEG_INFINITY, f64::max);
    Some(0.5 * (lower + upper))
}

/// X84 acceptance threshold for the magnitudes in `values`: `median + 5.2 * MAD`, at least
/// `median + floor`. `scratch` is reused to avoid allocation. Returns +inf for no values.
pub fn x84_threshold(values: &[f64], floor: f64, scratch: &mut Vec<f64>) -> f64 {
    x84_threshold_of(values.iter().copied(), floor, scratch)
}

/// [`x84_threshold`] of the magnitudes that `values` yields (copied into `scratch` once).
pub fn x84_threshold_of(
    values: impl Iterator<Item = f64>,
    floor: f64,
    scratch: &mut Vec<f64>,
) -> f64 {
    scratch.clear();
    scratch.extend(values);
    let Some(med) = median_in_place(scratch) else {
        return f64::INFINITY;
    };
    for v in scratch.iter_mut() {
        *v = (*v - med).abs();
    }
    let mad = median_in_place(scratch).unwrap_or(0.0);
    med + (X84_MADS * mad).max(floor)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn median_odd_even() {
        assert_eq!(median_in_place(&mut [3.0, 1.0, 2.0]), Some(2.0));
        assert_eq!(median_in_place(&mut [4.0, 1.0, 3.0, 2.0]), Some(2.5));
        assert_eq!(median_in_place(&mut []), None);
    }

    #[test]
    fn rejects_planted_outliers() {
        // 200 inlier distances spread uniformly in [0.9, 1.1], 10 planted outliers at 5..14.
        let mut d: Vec<f64> = (0..200).map(|i| 0.9 + 0.2 * i as f64 / 199.0).collect();
        d.extend((0..10).map(|i| 5.0 + i as f64));
        let t = x84_threshold(&d, 0.0, &mut Vec::new());
        assert!(
            d[..200].iter().all(|&x| x <= t),
            "an inlier was rejected (threshold {t})"
        );
        assert!(
            d[200..].iter().all(|&x| x > t),
            "an outlier was kept (threshold {t})"
        );
    }

    #[test]
    fn floor_applies_when_mad_is_zero() {
        let d = vec![1.0; 50];
        assert_eq!(x84_threshold(&d, 0.25, &mut Vec::new()), 1.25);
    }
}
