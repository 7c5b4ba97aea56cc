//! From marker clouds to `world_from_sensor`: identification, multi-frame averaging,
//! registration, residual report and uncertainty.
//!
//! Each step below is one stage, in its own file; [`calibrate_sensor`] runs them in this
//! order. Measured accuracies and timings are in the calibration section of `BENCHMARKS.md` at
//! the repository root, not here.
//!
//! # Procedure
//! 1. Each cloud (frame) goes through [`crate::detect_marker_candidates`] (`identify.rs`), with
//!    the height prior set to the layout's `cone.height_m` and the cone geometry to the layout's
//!    `cone.base_radius_m` unless the caller set them (`params.rs`). When the table was found,
//!    candidates whose height above it differs from the layout's `cone.height_m` by more than
//!    `max_height_error_m` are dropped (the jig stands on the table).
//! 2. **Identification** (`identify.rs`) by pairwise distances: every triple of candidates in
//!    every order is compared with the layout's sides `(d12, d13, d23)`; the triple with the
//!    smallest largest side error wins if that error is below `max_side_error_m`. A second,
//!    different candidate set also within the limit makes the frame ambiguous. With fewer than
//!    three candidates, a pair whose distance matches one side names the missing marker.
//!
//!    **2b. Guided search** (`guided.rs`). When exactly one marker is missing, every candidate
//!    pair that matches a side predicts, for both of its orders, where the third center must be
//!    (the layout turned about the table normal); the sphere and its cone are fitted there (the
//!    whole-marker fit of [`crate::detect`], within `guided_search_radius_m`, at least
//!    `guided_min_points` points, isolated, nothing standing on it). Exactly one distinct
//!    success completes the triple, which then passes the same checks; otherwise the marker is
//!    reported missing. Far away a sphere can show one or two points while its cone shows many
//!    more. The two orders predict mirror images through the pair's midpoint, so a marker
//!    look-alike at the wrong one turns the pose by 180° (see the crate docs).
//! 3. **Orientation check** (`identify.rs`): the jig normal `(P2 − P1) × (P3 − P1)` must point
//!    towards the sensor (the sensor looks down on the table); otherwise the layout is mirrored,
//!    which is what two markers swapped in the layout file look like.
//! 4. **Averaging** (`average.rs`) over the frames that passed: per marker, centers farther than
//!    `max(center_outlier_sigma · σ_MAD, center_outlier_floor_m)` from the per-axis median are
//!    dropped. The kept frames' inlier points are then pooled (the scene is static) and refitted
//!    once with the radius fixed ([`crate::detect::refit_fixed_radius`]), starting from the mean
//!    of the per-frame centers: one fit over many points has much less small-sample bias than
//!    the mean of few-point fits (far away a cap has only a few points per frame). If the
//!    pooled fit fails or moves more than 3 r, the mean is used. The center covariance is the
//!    scatter covariance divided by the number of frames (with ≥ 3 frames), else the fit
//!    covariance.
//! 5. **Checks** (refusal; `average.rs`, `register.rs`): at least `min_frame_fraction` of the
//!    frames must pass; each marker's mean fit RMS ≤ `max_fit_rms_m` and mean sphere inliers
//!    ≥ `min_inliers` (or at least one sphere inlier and `min_cone_points` cone points); the
//!    averaged triangle's largest side error ≤ `max_average_side_error_m`.
//! 6. **Registration** (`register.rs`, `refine.rs`): Kabsch ([`crate::kabsch`]) of the layout
//!    centers in the jig frame F_M onto the averaged centers gives a first
//!    `sensor_from_marker_frame` (Kabsch's `target_from_source`), then a **joint refit** on all
//!    three markers' points at once refines it: Gauss–Newton over the 6 pose parameters
//!    `(δt, ω)` (`R ← exp(ω) R`, `t ← t + δt`) with the jig's exact triangle, minimising
//!    `Σ w_i e_i² + Σ_m ((n · c_m + d − h)/σ_h)²` with Huber weights (k = 1 σ), where `e_i` is a
//!    sphere point's `‖p − c_m‖ − r` or a cone point's distance to its marker's cone (the cone
//!    residual `e = (ρ − s tan α) cos α` of [`crate::detect`]), `w_i` the Fankhauser weight of
//!    the point and the last sum the height priors. A marker seen with two or three sphere
//!    points leans on its cone and on the other two markers instead of tilting the frame alone.
//!    The refit is kept unless singular or moving a center by more than 3 r; then
//!    `world_from_sensor = world_from_marker_frame · sensor_from_marker_frame⁻¹`. For an exactly
//!    congruent triangle this equals the three-point frame of [`crate::frame_from_three_points`];
//!    with noise it spreads the error over all markers. `registration_rms_m` describes the
//!    Kabsch step.
//! 7. **Uncertainty** (`uncertainty.rs`) by Monte Carlo (seeded, `uncertainty_samples` draws)
//!    of the estimate that was used: with the joint refit, `(δt, ω) ~ N(0, s² (JᵀWJ)⁻¹)` (`s²`
//!    its reduced χ², at least 1); otherwise the centers are redrawn from their covariances and
//!    Kabsch repeated. Each draw then adds independent offsets of `systematic_center_sigma_m`
//!    per axis to the three centers (as the Kabsch correction they cause): errors no number of
//!    frames removes. Reported: the RMS rotation, the RMS displacement of the markers' centroid,
//!    and the 95th percentile of the exact largest displacement of any point within
//!    `workspace_radius_m` of a marker ([`crate::max_displacement_near`]); `BENCHMARKS.md`
//!    counts how often the true error exceeded it. A p95 above `max_workspace_error_p95_m` is
//!    refused ([`CalibError::UncertaintyTooLarge`]).

mod average;
mod guided;
mod identify;
mod params;
mod refine;
mod register;
mod uncertainty;

use serde::{Deserialize, Serialize};

use crate::cloud::PointCloud;
use crate::error::CalibError;
use crate::layout::MarkerLayout;
use handover_core::Pose;

pub use params::{CalibParams, MAX_GUIDED_SEARCH_RADIUS_M};

/// Per-marker residuals.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MarkerReport {
    /// Marker label (1–3).
    pub marker: u8,
    /// Center (m), sensor frame: the pooled multi-frame refit (see the module docs).
    #[serde(alias = "centre_in_sensor_m")]
    pub center_in_sensor_m: [f64; 3],
    /// Frames in which the marker was identified.
    pub frames_detected: usize,
    /// Frames whose center was kept after outlier rejection.
    pub frames_used: usize,
    /// Mean fixed-radius fit RMS over the used frames (m).
    pub fit_rms_m: f64,
    /// Mean inlier count per used frame.
    pub inliers_mean: f64,
    /// Mean number of points per frame on the visible face of the marker's cone (used by the
    /// joint refit; see [`crate::detect::SphereFit::cone_points_in_sensor`]).
    #[serde(default)]
    pub cone_points_mean: f64,
    /// Mean free-radius (algebraic) fit radius (m), for diagnosis of the cap bias.
    pub free_radius_mean_m: f64,
    /// RMS distance of the per-frame centers from the final center (m); 0 with one frame.
    #[serde(alias = "centre_scatter_m")]
    pub center_scatter_m: f64,
    /// Standard deviation of the averaged center (m): sqrt(trace of its covariance).
    #[serde(alias = "centre_sigma_m")]
    pub center_sigma_m: f64,
}

/// Residual report of one sensor's calibration.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CalibReport {
    /// Clouds given.
    pub frames_total: usize,
    /// Clouds in which all three markers were identified.
    pub frames_used: usize,
    /// Why the other frames were skipped (one line each).
    pub skipped_frames: Vec<String>,
    /// Per-marker residuals, markers 1, 2, 3.
    pub markers: Vec<MarkerReport>,
    /// Measured minus layout side lengths of the averaged triangle, order (d12, d13, d23) (m).
    pub side_errors_m: [f64; 3],
    /// RMS of the registration of layout centers onto measured centers (m).
    pub registration_rms_m: f64,
    /// Whether the joint refit (step 6) gave the pose; otherwise the Kabsch fit of the centers
    /// did, and the uncertainty describes that.
    #[serde(default)]
    pub joint_refit_used: bool,
    /// Monte-Carlo RMS rotation error (deg).
    pub rotation_sigma_deg: f64,
    /// Monte-Carlo RMS position error at the markers' centroid (m).
    pub translation_sigma_m: f64,
    /// Monte-Carlo 95th percentile of the largest position error over the workspace, all
    /// points within `workspace_radius_m` of a marker (m), computed exactly for each draw by
    /// [`crate::max_displacement_near`].
    pub workspace_error_p95_m: f64,
    /// The workspace radius around each marker (m).
    pub workspace_radius_m: f64,
}

/// The result for one sensor.
#[derive(Debug, Clone, PartialEq)]
pub struct SensorCalibration {
    /// Pose of the sensor in the world frame F_R (robot base); maps sensor points into the world.
    pub world_from_sensor: Pose,
    /// Residuals and uncertainty.
    pub report: CalibReport,
}

/// Calibrates one sensor from one or more clouds of a static scene: the stages of the module
/// docs, in order.
///
/// # Errors
/// [`CalibError::NoData`] without clouds; the first frame's identification error
/// ([`CalibError::MarkerMissing`], [`CalibError::AmbiguousMarkers`],
/// [`CalibError::TriangleMismatch`], [`CalibError::MirroredLayout`]) when fewer than
/// `min_frame_fraction` of the frames pass; [`CalibError::PoorFit`] or
/// [`CalibError::ResidualTooLarge`] when the averaged result fails a check;
/// [`CalibError::UncertaintyTooLarge`] when its uncertainty exceeds `max_workspace_error_p95_m`;
/// [`CalibError::InvalidConfig`] for parameters out of range or invalid inputs.
///
/// # Examples
/// ```
/// use handover_calib::{calibrate_sensor, look_at, render_marker_cloud, CalibParams, MarkerLayout, RenderParams};
/// use handover_core::{Point3, Vector3};
/// use rand::SeedableRng;
/// let layout = MarkerLayout::default();
/// let world_from_sensor = look_at(&Point3::new(-0.6, 0.4, 1.0), &Point3::new(0.45, -0.1, 0.1), &Vector3::z()).unwrap();
/// let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(3);
/// let clouds = vec![render_marker_cloud(&layout, &world_from_sensor, &RenderParams::default(), &mut rng)];
/// let calib = calibrate_sensor(&layout, &clouds, &CalibParams::default()).unwrap();
/// let error_m = (calib.world_from_sensor.translation.vector - world_from_sensor.translation.vector).norm();
/// assert!(error_m < 0.02);
/// ```
pub fn calibrate_sensor(
    layout: &MarkerLayout,
    clouds: &[PointCloud],
    params: &CalibParams,
) -> Result<SensorCalibration, CalibError> {
    layout.validate()?;
    params.detection.validate()?;
    params.validate_ranges()?;
    let params = &params.with_jig_geometry(layout);
    if clouds.is_empty() {
        return Err(CalibError::NoData {
            reason: "no point cloud was given".to_owned(),
        });
    }
    // 1–3. Per frame: detection, height filter, identification (guided search), orientation;
    // 5. enough frames.
    let identified = identify::identify_frames(clouds, layout, params)?;
    // 4–5. Per marker: robust average, pooled refit, report and checks.
    let markers = average::estimate_markers(&identified.frames, layout, params)?;
    // 5–6. Triangle check, Kabsch, joint refit.
    let registration = register::register(layout, &markers, params)?;
    // 7. Monte-Carlo uncertainty and its limit.
    let uncertainty = uncertainty::monte_carlo(layout, &markers, &registration, params);
    uncertainty::check(&uncertainty, params)?;
    Ok(SensorCalibration {
        world_from_sensor: registration.world_from_sensor,
        report: CalibReport {
            frames_total: clouds.len(),
            frames_used: identified.frames.len(),
            skipped_frames: identified.skipped,
            markers: markers.map(|m| m.report).to_vec(),
            side_errors_m: registration.side_errors_m,
            registration_rms_m: registration.kabsch_rms_m,
            joint_refit_used: registration.joint.is_some(),
            rotation_sigma_deg: uncertainty.rotation_sigma_deg,
            translation_sigma_m: uncertainty.translation_sigma_m,
            workspace_error_p95_m: uncertainty.workspace_error_p95_m,
            workspace_radius_m: params.workspace_radius_m,
        },
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A report written with the earlier British key spellings still reads.
    #[test]
    fn british_spelled_report_keys_still_parse() {
        let report = MarkerReport {
            marker: 2,
            center_in_sensor_m: [0.1, -0.2, 2.0],
            frames_detected: 3,
            frames_used: 3,
            fit_rms_m: 0.001,
            inliers_mean: 5.0,
            cone_points_mean: 12.0,
            free_radius_mean_m: 0.011,
            center_scatter_m: 0.0004,
            center_sigma_m: 0.0003,
        };
        let old = toml::to_string(&report)
            .unwrap()
            .replace("center_", "centre_");
        assert!(old.contains("centre_in_sensor_m"));
        let back: MarkerReport = toml::from_str(&old).unwrap();
        assert_eq!(back, report);
    }
}
