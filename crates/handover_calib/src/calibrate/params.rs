//! The calibration settings ([`CalibParams`]), their validation and the jig's defaults.

use serde::{Deserialize, Serialize};

use crate::detect::DetectionParams;
use crate::error::CalibError;
use crate::layout::MarkerLayout;

/// Calibration settings.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CalibParams {
    /// Detection settings.
    pub detection: DetectionParams,
    /// Identification limit on the largest side error of one frame's triangle (m). Default 0.020
    /// (half of [`crate::layout::MIN_SIDE_DIFFERENCE_M`], so a wrong order cannot match).
    pub max_side_error_m: f64,
    /// Refusal limit on the largest side error of the averaged triangle (m). Default 0.020.
    pub max_average_side_error_m: f64,
    /// Refusal limit on a marker's mean fit RMS (m). Default 0.005 (σ_z is 3 mm at 2.5 m).
    pub max_fit_rms_m: f64,
    /// Refusal limit on a marker's mean number of sphere inliers per frame. Default 2 (with the
    /// table found, the height prior makes two points enough; see
    /// [`DetectionParams::min_sphere_inliers_with_height`]). A marker with fewer passes only with
    /// at least one sphere point and `min_cone_points` on its cone.
    pub min_inliers: usize,
    /// Cone points per frame (mean) that let a marker with fewer than `min_inliers` (but at least
    /// one) sphere inliers pass. Default 4.
    #[serde(default = "default_min_cone_points")]
    pub min_cone_points: usize,
    /// Candidates whose center height above the detected table differs from the layout's
    /// `cone.height_m` by more than this (m) are not markers (for example a fit on the part of a
    /// cone below its sphere). Default 0.015. Skipped when no table plane was found.
    pub max_height_error_m: f64,
    /// Fraction of the frames that must yield all three markers. Default 0.5.
    pub min_frame_fraction: f64,
    /// Per-frame centers beyond this many robust σ from the median are dropped. Default 3.
    #[serde(alias = "centre_outlier_sigma")]
    pub center_outlier_sigma: f64,
    /// Floor of that outlier distance (m). Default 0.003.
    #[serde(alias = "centre_outlier_floor_m")]
    pub center_outlier_floor_m: f64,
    /// Monte-Carlo draws for the uncertainty estimate (0 disables it). Default 200.
    pub uncertainty_samples: usize,
    /// The workspace of the report: every point within this distance (m) of a marker center.
    /// Default 0.5.
    pub workspace_radius_m: f64,
    /// Seed of the Monte-Carlo draws. Default 0.
    pub seed: u64,
    /// Radius (m) around the predicted center within which the guided search (step 2b) looks for
    /// a marker the free detection missed. Default 0.012; 0 disables the search; at most
    /// [`MAX_GUIDED_SEARCH_RADIUS_M`].
    #[serde(default = "default_guided_search_radius_m")]
    pub guided_search_radius_m: f64,
    /// Fewest points (sphere and cone together) within τ of the marker for the guided search
    /// to accept it. Default 6.
    #[serde(default = "default_guided_min_points")]
    pub guided_min_points: usize,
    /// Refusal limit on the Monte-Carlo 95th percentile of the workspace error (m), see
    /// [`crate::CalibReport::workspace_error_p95_m`]; `inf` (TOML `inf`) accepts any. Default
    /// 0.010, the one-frame accuracy target. Not applied when `uncertainty_samples` is 0
    /// (no estimate).
    #[serde(default = "default_max_workspace_error_p95_m")]
    pub max_workspace_error_p95_m: f64,
    /// Systematic error of each marker center (m, σ per axis) that averaging frames cannot
    /// remove: the jig's manufacturing and placement tolerance and sensor effects the noise model
    /// leaves out. It enters only the uncertainty of step 7. Default 0.0005, chosen on the
    /// synthetic benchmark so that the reported p95 also covers many-frame calibrations, whose
    /// statistical uncertainty alone is overconfident (calibration section of `BENCHMARKS.md`).
    /// For a real jig use its tolerance.
    #[serde(
        default = "default_systematic_center_sigma_m",
        alias = "systematic_centre_sigma_m"
    )]
    pub systematic_center_sigma_m: f64,
}

fn default_systematic_center_sigma_m() -> f64 {
    0.0005
}

fn default_max_workspace_error_p95_m() -> f64 {
    0.010
}

/// Largest accepted `guided_search_radius_m` (m): the search grid grows as its square, and a
/// wider search only finds clutter.
pub const MAX_GUIDED_SEARCH_RADIUS_M: f64 = 0.05;

fn default_min_cone_points() -> usize {
    4
}

fn default_guided_search_radius_m() -> f64 {
    0.012
}

fn default_guided_min_points() -> usize {
    6
}

impl Default for CalibParams {
    fn default() -> Self {
        Self {
            detection: DetectionParams::default(),
            max_side_error_m: 0.020,
            max_average_side_error_m: 0.020,
            max_fit_rms_m: 0.005,
            min_inliers: 2,
            min_cone_points: default_min_cone_points(),
            max_height_error_m: 0.015,
            min_frame_fraction: 0.5,
            center_outlier_sigma: 3.0,
            center_outlier_floor_m: 0.003,
            uncertainty_samples: 200,
            workspace_radius_m: 0.5,
            seed: 0,
            guided_search_radius_m: default_guided_search_radius_m(),
            guided_min_points: default_guided_min_points(),
            max_workspace_error_p95_m: default_max_workspace_error_p95_m(),
            systematic_center_sigma_m: default_systematic_center_sigma_m(),
        }
    }
}

impl CalibParams {
    /// Checks the ranges of the guided-search radius, the systematic center σ, the p95 limit
    /// and the workspace radius (the detection settings are checked by
    /// [`DetectionParams::validate`]).
    ///
    /// # Errors
    /// [`CalibError::InvalidConfig`] naming the first value out of range.
    pub(crate) fn validate_ranges(&self) -> Result<(), CalibError> {
        for (name, value, low, high) in [
            (
                "guided_search_radius_m",
                self.guided_search_radius_m,
                0.0,
                MAX_GUIDED_SEARCH_RADIUS_M,
            ),
            (
                "systematic_center_sigma_m",
                self.systematic_center_sigma_m,
                0.0,
                f64::MAX,
            ),
            (
                "max_workspace_error_p95_m",
                self.max_workspace_error_p95_m,
                0.0,
                f64::INFINITY,
            ),
            ("workspace_radius_m", self.workspace_radius_m, 0.0, f64::MAX),
        ] {
            if !(value >= low && value <= high) {
                return Err(CalibError::InvalidConfig {
                    what: format!("calibration parameter {name}"),
                    reason: format!("{value} must be in [{low}, {high}]"),
                });
            }
        }
        Ok(())
    }

    /// These settings with the jig's known geometry filled in where the caller left it open:
    /// `center_height_m` from the layout's `cone.height_m` and `cone_base_radius_m` from its
    /// `cone.base_radius_m`.
    pub(crate) fn with_jig_geometry(&self, layout: &MarkerLayout) -> Self {
        let mut detection = self.detection.clone();
        if detection.center_height_m.is_none() {
            detection.center_height_m = Some(layout.cone.height_m);
        }
        if detection.cone_base_radius_m.is_none() {
            detection.cone_base_radius_m = Some(layout.cone.base_radius_m);
        }
        Self {
            detection,
            ..self.clone()
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The parameters survive a TOML round trip, including `inf` for "accept any uncertainty",
    /// and a file may name only what it changes.
    #[test]
    fn params_round_trip_through_toml() {
        let params = CalibParams {
            max_workspace_error_p95_m: f64::INFINITY,
            ..CalibParams::default()
        };
        let text = toml::to_string(&params).unwrap();
        assert!(text.contains("max_workspace_error_p95_m = inf"), "{text}");
        let back: CalibParams = toml::from_str(&text).unwrap();
        assert_eq!(back, params);
        let default_text = toml::to_string(&CalibParams::default()).unwrap();
        let minimal: String = default_text
            .lines()
            .filter(|l| {
                !["guided_", "max_workspace", "systematic", "min_cone"]
                    .iter()
                    .any(|k| l.starts_with(k))
            })
            .map(|l| format!("{l}\n"))
            .collect();
        let filled: CalibParams = toml::from_str(&minimal).unwrap();
        assert_eq!(filled, CalibParams::default());
    }

    /// Files written with the earlier British spellings still read, with the same values.
    #[test]
    fn british_spelled_keys_still_parse() {
        let text = toml::to_string(&CalibParams::default())
            .unwrap()
            .replace("center_outlier_sigma", "centre_outlier_sigma")
            .replace("center_outlier_floor_m", "centre_outlier_floor_m")
            .replace("systematic_center_sigma_m", "systematic_centre_sigma_m")
            .replace("center_height_sigma_m", "centre_height_sigma_m")
            .replace("center_height_gate_m", "centre_height_gate_m")
            .replace("[detection]\n", "[detection]\ncentre_height_m = 0.1\n");
        assert!(text.contains("centre_outlier_sigma") && text.contains("centre_height_m = 0.1"));
        let parsed: CalibParams = toml::from_str(&text).unwrap();
        let mut expected = CalibParams::default();
        expected.detection.center_height_m = Some(0.1);
        assert_eq!(parsed, expected);
    }
}
