//! The detection settings ([`DetectionParams`]) and their validation.

use serde::{Deserialize, Serialize};

use crate::defaults;
use crate::error::CalibError;
use handover_core::Point3;

/// Detection settings. Defaults suit a Kinect v2 at 1–3 m and 10 mm spheres.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct DetectionParams {
    /// Points nearer than this depth (m) are dropped. Default 0.5 (Kinect v2).
    pub min_range_m: f64,
    /// Points farther than this depth (m) are dropped. Default 4.5 (Kinect v2).
    pub max_range_m: f64,
    /// Distance to the table plane (m) within which points count as table. Default 0.010.
    pub plane_distance_threshold_m: f64,
    /// RANSAC iterations for the table plane. Default 150.
    pub plane_iterations: usize,
    /// Points the plane hypotheses are scored on (a fixed random subset). Default 4000.
    pub plane_score_points: usize,
    /// Fraction of the points the table plane must hold to be removed. Default 0.1.
    pub min_plane_fraction: f64,
    /// Voxel edge (m) of the Euclidean clustering. Default 0.012.
    pub cluster_voxel_m: f64,
    /// Smallest cluster (points) examined. Default 3 (a far sphere cut off from its cone).
    pub min_cluster_points: usize,
    /// Largest cluster (points) examined. Default 50000.
    pub max_cluster_points: usize,
    /// Half-width of the radius window of the free RANSAC hypotheses (m). Default 0.004.
    pub radius_tolerance_m: f64,
    /// Inlier threshold τ on `|‖p − c‖ − r|` (m). Default 0.005.
    pub sphere_inlier_threshold_m: f64,
    /// Floor of the robust outlier threshold (m). Default 0.004 (about 2 σ_z at 2 m).
    pub min_outlier_threshold_m: f64,
    /// RANSAC iterations per cluster. Default 200.
    pub sphere_iterations: usize,
    /// Fewest inliers for a sphere candidate (at least 3: the center of a sphere of known radius
    /// through 3 points is determined). Default 3: at 2.5 m a marker shows only 3–7 points.
    pub min_sphere_inliers: usize,
    /// Fewest inliers for a sphere candidate when the height prior is in use (at least 2: with
    /// the known height two points determine the center). Default 2.
    #[serde(default = "default_min_sphere_inliers_with_height")]
    pub min_sphere_inliers_with_height: usize,
    /// Largest fraction of "neighbour" points an isolated sphere may have (step 8). Default 0.3.
    pub isolation_max_fraction: f64,
    /// Noise floor σ_0 added to the model noise in the weights (m). Default 0.0005.
    pub noise_floor_m: f64,
    /// Seed of the RANSAC random numbers. Default 0.
    pub seed: u64,
    /// Known height of the sphere centers above the table plane (m), the cone height of the jig;
    /// `None` disables the height prior (step 6). [`crate::calibrate_sensor`] fills it from the
    /// layout's `cone.height_m` when it is `None`. Default `None`.
    #[serde(default, alias = "centre_height_m")]
    pub center_height_m: Option<f64>,
    /// Standard deviation of that height (m): cone manufacturing and placement tolerance plus
    /// the table plane's own error. Default 0.001.
    #[serde(
        default = "default_center_height_sigma_m",
        alias = "centre_height_sigma_m"
    )]
    pub center_height_sigma_m: f64,
    /// Gate of the height prior (m): it is used only if the points alone put the center within
    /// this distance of the known height. Default 0.015.
    #[serde(
        default = "default_center_height_gate_m",
        alias = "centre_height_gate_m"
    )]
    pub center_height_gate_m: f64,
    /// Radius of the cone at the table (m) when each sphere sits on a cone whose apex is the
    /// sphere center and whose base is on the table `center_height_m` below it (the jig of the
    /// paper). With it and the height prior, the points above the table on the visible face of
    /// the cone are collected (step 10) and every candidate is refitted as the whole marker
    /// (step 11); the joint refit of [`crate::calibrate_sensor`] uses them. `None`
    /// disables that; [`crate::calibrate_sensor`] fills it from the layout's `cone.base_radius_m`
    /// when it is `None`. Default `None`.
    #[serde(default)]
    pub cone_base_radius_m: Option<f64>,
}

fn default_min_sphere_inliers_with_height() -> usize {
    2
}

fn default_center_height_gate_m() -> f64 {
    0.015
}

fn default_center_height_sigma_m() -> f64 {
    0.001
}

impl Default for DetectionParams {
    fn default() -> Self {
        Self {
            min_range_m: defaults::KINECT_V2_MIN_RANGE_M,
            max_range_m: defaults::KINECT_V2_MAX_RANGE_M,
            plane_distance_threshold_m: 0.010,
            plane_iterations: 150,
            plane_score_points: 4000,
            min_plane_fraction: 0.1,
            cluster_voxel_m: 0.012,
            min_cluster_points: 3,
            max_cluster_points: 50_000,
            radius_tolerance_m: 0.004,
            sphere_inlier_threshold_m: 0.005,
            min_outlier_threshold_m: 0.004,
            sphere_iterations: 200,
            min_sphere_inliers: 3,
            min_sphere_inliers_with_height: default_min_sphere_inliers_with_height(),
            isolation_max_fraction: 0.3,
            noise_floor_m: 0.0005,
            seed: 0,
            center_height_m: None,
            center_height_sigma_m: default_center_height_sigma_m(),
            center_height_gate_m: default_center_height_gate_m(),
            cone_base_radius_m: None,
        }
    }
}

impl DetectionParams {
    /// The crop of step 1: a finite point with depth in `[min_range_m, max_range_m]`.
    pub(crate) fn in_range(&self, p: &Point3) -> bool {
        p.coords.iter().all(|v| v.is_finite()) && p.z >= self.min_range_m && p.z <= self.max_range_m
    }

    /// Checks that all values are finite and in range.
    ///
    /// # Errors
    /// [`CalibError::InvalidConfig`] naming the value.
    pub fn validate(&self) -> Result<(), CalibError> {
        let bad = |reason: &str| {
            Err(CalibError::InvalidConfig {
                what: "detection parameters".to_owned(),
                reason: reason.to_owned(),
            })
        };
        let positive = [
            self.plane_distance_threshold_m,
            self.cluster_voxel_m,
            self.radius_tolerance_m,
            self.sphere_inlier_threshold_m,
            self.min_outlier_threshold_m,
        ];
        if !positive.iter().all(|v| v.is_finite() && *v > 0.0) {
            return bad("thresholds and the voxel size must be finite and > 0");
        }
        if !(self.min_range_m.is_finite() && self.max_range_m > self.min_range_m) {
            return bad("need finite min_range_m < max_range_m");
        }
        if self.plane_iterations == 0
            || self.sphere_iterations == 0
            || self.min_sphere_inliers < 3
            || self.min_sphere_inliers_with_height < 2
        {
            return bad(
                "iterations must be > 0, min_sphere_inliers >= 3 and min_sphere_inliers_with_height >= 2",
            );
        }
        let fractions_ok = (0.0..=1.0).contains(&self.min_plane_fraction)
            && (0.0..=1.0).contains(&self.isolation_max_fraction);
        let floor_ok = self.noise_floor_m.is_finite() && self.noise_floor_m >= 0.0;
        if !(fractions_ok && floor_ok) {
            return bad("fractions must be in [0, 1] and noise_floor_m >= 0");
        }
        let height_ok = self
            .center_height_m
            .is_none_or(|h| h.is_finite() && h > 0.0)
            && self.center_height_sigma_m.is_finite()
            && self.center_height_sigma_m > 0.0
            && self.center_height_gate_m.is_finite()
            && self.center_height_gate_m > 0.0;
        let cone_ok = self
            .cone_base_radius_m
            .is_none_or(|b| b.is_finite() && b > 0.0);
        if !(height_ok && cone_ok) {
            return bad(
                "center_height_m must be finite and > 0, center_height_sigma_m > 0, cone_base_radius_m > 0",
            );
        }
        Ok(())
    }
}
