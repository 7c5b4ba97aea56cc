//! Step 7 of the module docs: the Monte-Carlo uncertainty of the registration.

use nalgebra::{SMatrix, Translation3, UnitQuaternion, Vector6};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, StandardNormal};

use super::average::MarkerEstimate;
use super::params::CalibParams;
use super::register::Registration;
use crate::error::CalibError;
use crate::geometry::{kabsch, max_displacement_near};
use crate::layout::MarkerLayout;
use handover_core::{Point3, Pose, Vector3};

/// The Monte-Carlo summary (world frame).
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct Uncertainty {
    /// RMS rotation error of the draws (deg).
    pub rotation_sigma_deg: f64,
    /// RMS displacement of the markers' centroid (m).
    pub translation_sigma_m: f64,
    /// 95th percentile of the largest displacement of any point within `workspace_radius_m`
    /// of a marker (m).
    pub workspace_error_p95_m: f64,
}

/// Lower Cholesky factor `L` (`L Lᵀ = c`) of a covariance, or the square roots of its diagonal
/// if it is not positive definite.
pub(crate) fn cholesky_or_diagonal<const D: usize>(c: &SMatrix<f64, D, D>) -> SMatrix<f64, D, D> {
    c.cholesky().map_or_else(
        || SMatrix::from_diagonal(&c.diagonal().map(|v| v.max(0.0).sqrt())),
        |ch| ch.l(),
    )
}

/// Step 7: `uncertainty_samples` seeded draws (`seed`) of the estimate that was used, each
/// turned into `world_from_sensor` and compared with the estimate (`δ = drawn · estimate⁻¹`,
/// world frame): the RMS of δ's rotation angle, the RMS displacement of the markers' centroid
/// and the 95th percentile (index ⌊0.95 n⌋ of the sorted draws) of the exact largest
/// displacement near the markers ([`max_displacement_near`] within `workspace_radius_m`).
/// A draw is [`Draw::sensor_from_marker`] followed by [`add_systematic`]. With no draws all
/// three are 0.
pub(crate) fn monte_carlo(
    layout: &MarkerLayout,
    markers: &[MarkerEstimate; 3],
    registration: &Registration,
    params: &CalibParams,
) -> Uncertainty {
    let mut rotation_sq = 0.0;
    let mut centroid_sq = 0.0;
    let mut worst_errors = Vec::with_capacity(params.uncertainty_samples);
    let markers_in_world = layout.centers_in_world();
    let centroid_in_world = Point3::from(
        (markers_in_world[0].coords + markers_in_world[1].coords + markers_in_world[2].coords)
            / 3.0,
    );
    let in_marker_frame = layout.centers_in_marker_frame();
    let world_from_marker_frame = layout.world_from_marker_frame();
    let mut rng = ChaCha8Rng::seed_from_u64(params.seed);
    let sensor_from_world = registration.world_from_sensor.inverse();
    let draw = Draw::new(markers, registration, &in_marker_frame);
    for _ in 0..params.uncertainty_samples {
        let Some(sample) = draw.sensor_from_marker(&mut rng) else {
            continue;
        };
        let sample = add_systematic(
            &sample,
            &in_marker_frame,
            params.systematic_center_sigma_m,
            &mut rng,
        );
        let delta = world_from_marker_frame * sample.inverse() * sensor_from_world;
        rotation_sq += delta.rotation.angle().powi(2);
        centroid_sq += (delta * centroid_in_world - centroid_in_world).norm_squared();
        worst_errors.push(max_displacement_near(
            &delta,
            &markers_in_world,
            params.workspace_radius_m,
        ));
    }
    let draws = worst_errors.len().max(1) as f64;
    worst_errors.sort_by(f64::total_cmp);
    #[allow(clippy::cast_possible_truncation, clippy::cast_sign_loss)]
    let p95 = worst_errors
        .get(((worst_errors.len() as f64) * 0.95).floor() as usize)
        .or(worst_errors.last())
        .copied()
        .unwrap_or(0.0);
    Uncertainty {
        rotation_sigma_deg: (rotation_sq / draws).sqrt().to_degrees(),
        translation_sigma_m: (centroid_sq / draws).sqrt(),
        workspace_error_p95_m: p95,
    }
}

/// Refuses an uncertainty whose p95 exceeds `max_workspace_error_p95_m` (when it was
/// estimated, `uncertainty_samples` > 0).
///
/// # Errors
/// [`CalibError::UncertaintyTooLarge`].
pub(crate) fn check(uncertainty: &Uncertainty, params: &CalibParams) -> Result<(), CalibError> {
    let p95 = uncertainty.workspace_error_p95_m;
    let limit_m = params.max_workspace_error_p95_m;
    if params.uncertainty_samples > 0 && p95 > limit_m {
        return Err(CalibError::UncertaintyTooLarge {
            p95_m: p95,
            limit_m,
            workspace_radius_m: params.workspace_radius_m,
        });
    }
    Ok(())
}

/// What one draw samples from: the joint refit's pose covariance factor, or, without the
/// joint refit, the centers and their covariance factors.
#[derive(Debug)]
struct Draw<'a> {
    sensor_from_marker_frame: Pose,
    pose_factor: Option<SMatrix<f64, 6, 6>>,
    centers: [Point3; 3],
    center_factors: [SMatrix<f64, 3, 3>; 3],
    in_marker_frame: &'a [Point3; 3],
}

impl<'a> Draw<'a> {
    fn new(
        markers: &[MarkerEstimate; 3],
        registration: &Registration,
        in_marker_frame: &'a [Point3; 3],
    ) -> Self {
        Self {
            sensor_from_marker_frame: registration.sensor_from_marker_frame,
            pose_factor: registration
                .joint
                .as_ref()
                .map(|(_, cov)| cholesky_or_diagonal(cov)),
            centers: [markers[0].center, markers[1].center, markers[2].center],
            center_factors: [
                cholesky_or_diagonal(&markers[0].covariance),
                cholesky_or_diagonal(&markers[1].covariance),
                cholesky_or_diagonal(&markers[2].covariance),
            ],
            in_marker_frame,
        }
    }

    /// One draw of `sensor_from_marker_frame`: with the joint refit,
    /// `(δt, ω) = L ξ ~ N(0, Σ)` applied as in its steps (`R ← exp(ω) R`, `t ← t + δt`);
    /// otherwise each center `c_m + L_m ξ_m` and Kabsch again (`None` if that fails).
    fn sensor_from_marker(&self, rng: &mut ChaCha8Rng) -> Option<Pose> {
        let estimate = &self.sensor_from_marker_frame;
        if let Some(l) = &self.pose_factor {
            let xi = l * Vector6::from_fn(|_, _| StandardNormal.sample(&mut *rng));
            let dt = Vector3::new(xi[0], xi[1], xi[2]);
            let omega = Vector3::new(xi[3], xi[4], xi[5]);
            return Some(Pose::from_parts(
                Translation3::from(estimate.translation.vector + dt),
                UnitQuaternion::from_scaled_axis(omega) * estimate.rotation,
            ));
        }
        let mut drawn = self.centers;
        for ((d, c), l) in drawn
            .iter_mut()
            .zip(&self.centers)
            .zip(&self.center_factors)
        {
            let xi = Vector3::from_fn(|_, _| StandardNormal.sample(&mut *rng));
            *d = c + l * xi;
        }
        kabsch(self.in_marker_frame, &drawn)
            .ok()
            .map(|fit| fit.target_from_source)
    }
}

/// Systematic center errors (jig tolerance, unmodelled sensor effects) that no number of
/// frames averages away: independent offsets of `sigma_m` per axis on the three centers
/// `sample · P_m`, applied as the Kabsch correction they cause
/// (`correction · sample`). Unchanged for `sigma_m = 0` or if Kabsch fails.
fn add_systematic(
    sample: &Pose,
    in_marker_frame: &[Point3; 3],
    sigma_m: f64,
    rng: &mut ChaCha8Rng,
) -> Pose {
    if sigma_m <= 0.0 {
        return *sample;
    }
    let nominal: Vec<Point3> = in_marker_frame.iter().map(|p| sample * p).collect();
    let offset: Vec<Point3> = nominal
        .iter()
        .map(|c| c + Vector3::from_fn(|_, _| StandardNormal.sample(&mut *rng)) * sigma_m)
        .collect();
    match kabsch(&nominal, &offset) {
        Ok(correction) => correction.target_from_source * sample,
        Err(_) => *sample,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::Matrix3;

    #[test]
    fn cholesky_or_diagonal_factors() {
        let c = Matrix3::new(4.0, 2.0, 0.0, 2.0, 5.0, 0.0, 0.0, 0.0, 9.0);
        let l = cholesky_or_diagonal(&c);
        assert!((l * l.transpose() - c).norm() < 1e-12);
        // Not positive definite: the square roots of the (clamped) diagonal.
        let bad = Matrix3::new(1.0, 2.0, 0.0, 2.0, 1.0, 0.0, 0.0, 0.0, -1.0);
        assert_eq!(
            cholesky_or_diagonal(&bad),
            Matrix3::from_diagonal(&nalgebra::Vector3::new(1.0, 1.0, 0.0))
        );
    }
}
