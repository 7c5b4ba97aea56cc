//! Steps 4–5 of the module docs: per marker, the robust average over frames, the pooled
//! refit of all kept frames' points, the marker's report and its refusal checks.

use nalgebra::Matrix3;

use super::MarkerReport;
use super::identify::FrameMarkers;
use super::params::CalibParams;
use crate::detect::{HeightPrior, SphereFit, refit_fixed_radius};
use crate::error::CalibError;
use crate::layout::MarkerLayout;
use crate::stats::median;
use handover_core::{Point3, Vector3};

/// One marker's estimate from all accepted frames (sensor frame, m).
#[derive(Debug, Clone)]
pub(crate) struct MarkerEstimate {
    /// The center: the pooled refit, or the mean of the kept frames' centers.
    pub center: Point3,
    /// Its covariance (m²).
    pub covariance: Matrix3<f64>,
    /// The kept frames' sphere inliers, pooled.
    pub points: Vec<Point3>,
    /// The kept frames' cone points, pooled.
    pub cone_points: Vec<Point3>,
    /// The mean of the kept frames' height priors ([`mean_prior`]).
    pub prior: Option<HeightPrior>,
    /// The marker's report.
    pub report: MarkerReport,
}

/// Steps 4–5 for the three markers, in order ([`estimate_marker`]); fails at the first marker
/// that fails its check.
pub(crate) fn estimate_markers(
    frames: &[FrameMarkers],
    layout: &MarkerLayout,
    params: &CalibParams,
) -> Result<[MarkerEstimate; 3], CalibError> {
    Ok([
        estimate_marker(0, frames, layout, params)?,
        estimate_marker(1, frames, layout, params)?,
        estimate_marker(2, frames, layout, params)?,
    ])
}

/// Steps 4–5 for marker `m` (0-based): [`average_marker`] keeps the frames near the median;
/// with more than one kept frame their inlier points are pooled and refitted once with the
/// radius fixed ([`refit_fixed_radius`], from the mean center, with the mean height prior):
/// one fit over many points has much less small-sample bias than the mean of few-point fits.
/// If that fit fails or moves more than `3 r`, the mean is used. The covariance is the scatter
/// covariance of the mean with ≥ 3 kept frames, else the pooled fit's (or the mean's).
/// Refused ([`CalibError::PoorFit`]) if the mean fit RMS exceeds `max_fit_rms_m` or the
/// marker has too few points ([`enough_points`]).
fn estimate_marker(
    m: usize,
    frames: &[FrameMarkers],
    layout: &MarkerLayout,
    params: &CalibParams,
) -> Result<MarkerEstimate, CalibError> {
    let r = layout.marker_radius_m;
    let fits: Vec<&SphereFit> = frames.iter().map(|f| &f.fits[m]).collect();
    let (mean_center, mean_cov, kept) = average_marker(&fits, params);
    let points: Vec<Point3> = kept
        .iter()
        .flat_map(|&k| fits[k].inlier_points_in_sensor.iter().copied())
        .collect();
    let prior = mean_prior(kept.iter().filter_map(|&k| fits[k].height_prior));
    let pooled = if kept.len() > 1 {
        refit_fixed_radius(&points, mean_center, r, prior.as_ref(), &params.detection)
            .filter(|(c, _)| (c - mean_center).norm() < 3.0 * r)
    } else {
        None
    };
    let (center, covariance) = match pooled {
        // Keep the scatter-based covariance: it includes frame-to-frame effects.
        Some((c, pooled_cov)) => (
            c,
            if kept.len() >= 3 {
                mean_cov
            } else {
                pooled_cov
            },
        ),
        None => (mean_center, mean_cov),
    };
    let report = marker_report(m, &fits, &kept, &center, &covariance);
    enough_points(&report, params)?;
    Ok(MarkerEstimate {
        center,
        covariance,
        points,
        cone_points: kept
            .iter()
            .flat_map(|&k| fits[k].cone_points_in_sensor.iter().copied())
            .collect(),
        prior,
        report,
    })
}

/// Robust average of one marker's per-frame fits: `(mean center, covariance, kept frames)`.
///
/// Frames whose center is farther than `max(center_outlier_sigma · 1.73 σ, center_outlier_floor_m)`
/// from the per-axis median are dropped (all are kept if that would drop all), with
/// `σ = median distance / 1.54` (for a 3-D Gaussian of σ per axis the distance has median
/// ≈ 1.54 σ, and 1.73 ≈ √3 turns σ per axis into a distance). The covariance of the mean is
/// the scatter `Σ (c − c̄)(c − c̄)ᵀ / ((n − 1) n)` with ≥ 3 kept frames, else the mean of the
/// fits' covariances divided by n.
pub(crate) fn average_marker(
    fits: &[&SphereFit],
    params: &CalibParams,
) -> (Point3, Matrix3<f64>, Vec<usize>) {
    let axis_median = |axis: usize| {
        median(
            &mut fits
                .iter()
                .map(|f| f.center_in_sensor[axis])
                .collect::<Vec<f64>>(),
        )
    };
    let med = Point3::new(axis_median(0), axis_median(1), axis_median(2));
    let dist: Vec<f64> = fits
        .iter()
        .map(|f| (f.center_in_sensor - med).norm())
        .collect();
    let sigma = median(&mut dist.clone()) / 1.54;
    let limit = (params.center_outlier_sigma * sigma * 1.73).max(params.center_outlier_floor_m);
    let kept: Vec<usize> = (0..fits.len()).filter(|&k| dist[k] <= limit).collect();
    let kept = if kept.is_empty() {
        (0..fits.len()).collect()
    } else {
        kept
    };
    let n = kept.len() as f64;
    let mean = kept.iter().fold(Vector3::zeros(), |s, &k| {
        s + fits[k].center_in_sensor.coords
    }) / n;
    let cov = if kept.len() >= 3 {
        let mut scatter = Matrix3::zeros();
        for &k in &kept {
            let d = fits[k].center_in_sensor.coords - mean;
            scatter += d * d.transpose();
        }
        scatter / ((n - 1.0) * n)
    } else {
        kept.iter()
            .fold(Matrix3::zeros(), |s, &k| s + fits[k].center_covariance_m2)
            / (n * n)
    };
    (Point3::from(mean), cov, kept)
}

/// The mean of the frames' height priors (table planes of a static scene): mean normal
/// (renormalised), mean offset; height and σ of the first.
pub(crate) fn mean_prior(priors: impl Iterator<Item = HeightPrior>) -> Option<HeightPrior> {
    let priors: Vec<HeightPrior> = priors.collect();
    let first = *priors.first()?;
    let n = priors.len() as f64;
    let normal = priors.iter().fold(Vector3::zeros(), |s, p| s + p.normal) / n;
    let normal = normal.try_normalize(1e-12)?;
    let offset_m = priors.iter().map(|p| p.offset_m).sum::<f64>() / n;
    Some(HeightPrior {
        normal,
        offset_m,
        ..first
    })
}

/// The report of marker `m` (0-based) over its kept frames: means of the fit RMS, inliers,
/// cone points and free radius; the RMS distance of the kept centers from `center`; and
/// `sqrt(trace covariance)`.
fn marker_report(
    m: usize,
    fits: &[&SphereFit],
    kept: &[usize],
    center: &Point3,
    covariance: &Matrix3<f64>,
) -> MarkerReport {
    let kn = kept.len() as f64;
    let mean_of =
        |f: &dyn Fn(&SphereFit) -> f64| kept.iter().map(|&k| f(fits[k])).sum::<f64>() / kn;
    #[allow(clippy::cast_precision_loss)]
    let (inliers_mean, cone_points_mean) = (
        mean_of(&|f| f.inliers as f64),
        mean_of(&|f| f.cone_points_in_sensor.len() as f64),
    );
    MarkerReport {
        marker: [1u8, 2, 3][m],
        center_in_sensor_m: [center.x, center.y, center.z],
        frames_detected: fits.len(),
        frames_used: kept.len(),
        fit_rms_m: mean_of(&|f| f.rms_m),
        inliers_mean,
        cone_points_mean,
        free_radius_mean_m: mean_of(&|f| f.free_radius_m),
        center_scatter_m: mean_of(&|f| (f.center_in_sensor - center).norm_squared()).sqrt(),
        center_sigma_m: covariance.trace().max(0.0).sqrt(),
    }
}

/// Step 5 for one marker: its mean fit RMS must be ≤ `max_fit_rms_m`, and its rounded mean
/// sphere inliers ≥ `min_inliers`, or ≥ 1 with the rounded mean cone points
/// ≥ `min_cone_points`. Otherwise [`CalibError::PoorFit`].
fn enough_points(report: &MarkerReport, params: &CalibParams) -> Result<(), CalibError> {
    #[allow(clippy::cast_possible_truncation, clippy::cast_sign_loss)]
    let (inliers_rounded, cone_rounded) = (
        report.inliers_mean.round() as usize,
        report.cone_points_mean.round() as usize,
    );
    let enough = inliers_rounded >= params.min_inliers
        || (inliers_rounded >= 1 && cone_rounded >= params.min_cone_points);
    if report.fit_rms_m > params.max_fit_rms_m || !enough {
        return Err(CalibError::PoorFit {
            marker: report.marker,
            rms_m: report.fit_rms_m,
            limit_m: params.max_fit_rms_m,
            inliers: inliers_rounded,
            min_inliers: params.min_inliers,
            cone_points: cone_rounded,
            min_cone_points: params.min_cone_points,
        });
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Of five frames, the one 5 cm off is dropped; the mean of the other four and their
    /// scatter covariance follow in closed form.
    #[test]
    fn the_average_drops_a_far_frame() {
        let base = Point3::new(0.1, 0.2, 2.0);
        let offsets = [0.001, -0.001, 0.002, -0.002, 0.05];
        let fits: Vec<SphereFit> = offsets
            .iter()
            .map(|dx| SphereFit::at(base + Vector3::x() * *dx, 0.01))
            .collect();
        let refs: Vec<&SphereFit> = fits.iter().collect();
        let (mean, cov, kept) = average_marker(&refs, &CalibParams::default());
        assert_eq!(kept, vec![0, 1, 2, 3]);
        assert!((mean - base).norm() < 1e-15);
        // Σ dx² = 1e-5 over (n − 1) n = 12.
        assert!((cov[(0, 0)] - 1e-5 / 12.0).abs() < 1e-16, "{}", cov[(0, 0)]);
        assert!(cov[(1, 1)].abs() < 1e-30);
    }

    #[test]
    fn the_mean_prior_averages_planes() {
        let p = |normal: Vector3, offset_m: f64| HeightPrior {
            normal,
            offset_m,
            height_m: 0.1,
            sigma_m: 0.001,
        };
        let mean = mean_prior([p(Vector3::y(), 1.0), p(Vector3::z(), 2.0)].into_iter()).unwrap();
        assert!((mean.normal - Vector3::new(0.0, 1.0, 1.0).normalize()).norm() < 1e-15);
        assert_eq!(mean.offset_m, 1.5);
        assert!(mean_prior(std::iter::empty()).is_none());
    }
}
