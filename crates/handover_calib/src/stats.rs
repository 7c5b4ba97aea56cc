//! Robust statistics shared by the fits: the median, the MAD outlier limit and the Huber weight.

/// Median of `values` (sorted in place by [`f64::total_cmp`]); 0 for an empty slice, the mean
/// of the two middle values for an even count.
pub(crate) fn median(values: &mut [f64]) -> f64 {
    if values.is_empty() {
        return 0.0;
    }
    values.sort_by(f64::total_cmp);
    let m = values.len() / 2;
    if values.len() % 2 == 1 {
        values[m]
    } else {
        0.5 * (values[m - 1] + values[m])
    }
}

/// Outlier limit from absolute residuals (m): `max(3 σ_MAD, floor_m)` with the robust standard
/// deviation `σ_MAD = 1.4826 · median |e|` (1.4826 = 1 / Φ⁻¹(3/4) makes it σ for Gaussian
/// residuals). Sorts `abs_residuals`.
pub(crate) fn mad_outlier_limit(abs_residuals: &mut [f64], floor_m: f64) -> f64 {
    let sigma = 1.4826 * median(abs_residuals);
    (3.0 * sigma).max(floor_m)
}

/// Iteratively reweighted least-squares weight of the Huber loss for a residual `e` of
/// weight `w = 1/σ²`: with `z = |e| √w` (the residual in σ), `w` while `z ≤ k` and `w k / z`
/// beyond (the loss grows linearly there).
pub(crate) fn huber_weight(e: f64, w: f64, k: f64) -> f64 {
    let z = e.abs() * w.sqrt();
    if z > k { w * k / z } else { w }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn median_mad_and_huber_closed_forms() {
        assert_eq!(median(&mut []), 0.0);
        assert_eq!(median(&mut [3.0, 1.0, 2.0]), 2.0);
        assert_eq!(median(&mut [4.0, 1.0, 3.0, 2.0]), 2.5);
        // median |e| = 0.002: 3 · 1.4826 · 0.002 above the floor, the floor above that.
        let limit = mad_outlier_limit(&mut [0.001, 0.002, 0.010], 0.004);
        assert!((limit - 3.0 * 1.4826 * 0.002).abs() < 1e-15);
        assert_eq!(mad_outlier_limit(&mut [0.0, 0.001, 0.0], 0.004), 0.004);
        // σ = 1 mm (w = 1e6): inside k = 1 σ the weight is w, at 4 σ it is w / 4.
        assert_eq!(huber_weight(0.0005, 1e6, 1.0), 1e6);
        assert!((huber_weight(-0.004, 1e6, 1.0) - 0.25e6).abs() < 1e-6);
    }
}
