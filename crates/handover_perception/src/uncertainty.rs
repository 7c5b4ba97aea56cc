//! How wrong each fused joint may be: a per-joint uncertainty σ_j (m) that fusion reports
//! beside every position, and that the controller turns into a larger stop distance, a
//! slower approach or a hold.
//!
//! # Meaning
//! σ_j is **half the radius of the 95 % error ball**: the claim is that the true joint lies
//! within `2 σ_j` of the fused one in at least 95 % of frames. (For an isotropic Gaussian
//! error with per-axis deviation s this is σ = 1.40 s, since the 95 % radius of a 3-D
//! Gaussian is 2.80 s; in terms of its RMS radius √3 s, σ = 0.807 × RMS radius.) The claim is checked against the simulator's truth on every
//! embedded recording over several seeds (`tests/uncertainty.rs`, table in BENCHMARKS.md).
//!
//! # Model
//! Every term is something fusion knows this frame; independent terms add in quadrature.
//! For a view m that reports joint j usable:
//! ```text
//! σ_{m,j}² = σ_state² + σ_depth(z)² + σ_calib,m²,   σ_state = tracked_sigma_m | inferred_sigma_m
//! σ_depth(z) = 0.807 √(σ_z(z)² + 2 σ_L(z)²),  σ_z = (1.5 − 0.5 z + 0.3 z²) mm,  σ_L = 1.6 px · z / 365.456 px
//! ```
//! (Fankhauser et al., ICAR 2015, Kinect v2 noise at incidence 0; z the joint's range from
//! the sensor; 1.6 px is `lateral_noise_px`, and the whole term is scaled by
//! `depth_noise_scale`) plus the data's age: `σ_{m,j} += v_h · age_m` with `v_h = max_joint_speed_m_s`.
//! Then, for the fused joint:
//! - **both views**: `σ² = w_A² σ_A² + w_B² σ_B² + (κ d_AB)²`, with `d_AB = |p_A − p_B|` the
//!   views' disagreement and κ = `disagreement_gain` (when one view is wrong the weighted
//!   mean lies between them, off by up to d_AB);
//! - **one view** (single-sensor fallback): `σ² = σ_m² + single_view_sigma_m²` (no cross
//!   check);
//! - **bone-length consistency**: the constrained solve moved the joint by `s_j = |x_j − x̄_j|`
//!   away from the data; `(γ s_j)²` is added, γ = `bone_shift_gain` (the move corrects the
//!   data as often as it spoils it, so only a share of it counts);
//! - **seen by neither view**: the joint keeps its last position, so its σ grows from the
//!   last one by `v_h · (now − last seen)`; a stale frame (no fresh view) grows every joint
//!   that way.
//!
//! Each σ is clamped to `max_sigma_m`.

use handover_core::{BodyJoint, Point3, TrackingState};

use crate::error::{Result, config_err};

/// Kinect v2 depth focal length (px) of the noise model (the SDK's depth intrinsics).
const FOCAL_LENGTH_PX: f64 = 365.456;
/// σ (this module's meaning, half the 95 % radius) of an isotropic 3-D Gaussian per unit of
/// its RMS radius √(3 s²): chi with 3 degrees of freedom, r₉₅ = 2.7955 s, so
/// σ = 2.7955 / (2 √3) = 0.807 × RMS radius.
const SIGMA_PER_RMS_RADIUS: f64 = 2.7955 / (2.0 * 1.732_050_807_568_877_2);

/// Parameters of the uncertainty model (TOML `[fusion.uncertainty]`). Defaults are chosen
/// so that the 2σ claim holds on the embedded recordings (see the module docs).
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct UncertaintyConfig {
    /// σ_state of a tracked joint (m), > 0: how far the tracker's joint may be from the
    /// person's, beyond depth noise. Default 0.006.
    pub tracked_sigma_m: f64,
    /// σ_state of an inferred joint (m), > 0 (the tracker's body-model guess). Default 0.05.
    pub inferred_sigma_m: f64,
    /// Extra σ (m), ≥ 0, when only one view reports the joint. Default 0.006.
    pub single_view_sigma_m: f64,
    /// κ (dimensionless, ≥ 0): share of the two views' disagreement added. Default 0.3.
    pub disagreement_gain: f64,
    /// γ (dimensionless, ≥ 0): share of the bone-constraint shift added. Default 0.8.
    pub bone_shift_gain: f64,
    /// v_h (m/s), ≥ 0: how fast an unseen or old joint may have moved. Default 1.6 m/s
    /// (ISO 13855's walking speed, also a fast hand).
    pub max_joint_speed_m_s: f64,
    /// Upper clamp of every σ (m), > 0. Default 1.
    pub max_sigma_m: f64,
    /// Lateral noise of the sensors (px), ≥ 0: Fankhauser et al. 2015's 1.6 px by default;
    /// the simulator sets it from its virtual sensors' model.
    pub lateral_noise_px: f64,
    /// Factor on the whole depth-noise model (dimensionless), ≥ 0; 1 by default, the
    /// simulator's `noise_scale` when it runs its virtual sensors.
    pub depth_noise_scale: f64,
}

impl Default for UncertaintyConfig {
    fn default() -> Self {
        Self {
            tracked_sigma_m: 0.006,
            inferred_sigma_m: 0.05,
            single_view_sigma_m: 0.006,
            disagreement_gain: 0.3,
            bone_shift_gain: 0.8,
            max_joint_speed_m_s: 1.6,
            max_sigma_m: 1.0,
            lateral_noise_px: 1.6,
            depth_noise_scale: 1.0,
        }
    }
}

impl UncertaintyConfig {
    /// Checks every value.
    ///
    /// # Errors
    /// [`crate::PerceptionError::Config`] naming the key.
    pub fn validate(&self) -> Result<()> {
        for (k, v, positive) in [
            ("tracked_sigma_m", self.tracked_sigma_m, true),
            ("inferred_sigma_m", self.inferred_sigma_m, true),
            ("single_view_sigma_m", self.single_view_sigma_m, false),
            ("disagreement_gain", self.disagreement_gain, false),
            ("bone_shift_gain", self.bone_shift_gain, false),
            ("max_joint_speed_m_s", self.max_joint_speed_m_s, false),
            ("max_sigma_m", self.max_sigma_m, true),
            ("lateral_noise_px", self.lateral_noise_px, false),
            ("depth_noise_scale", self.depth_noise_scale, false),
        ] {
            let ok = v.is_finite() && if positive { v > 0.0 } else { v >= 0.0 };
            if !ok {
                return Err(config_err(format!(
                    "fusion.uncertainty.{k} must be finite and {} 0, got {v}",
                    if positive { ">" } else { ">=" }
                )));
            }
        }
        Ok(())
    }

    /// σ_depth (m) of a joint at `range_m` from the sensor: the Kinect v2 noise model (with
    /// `lateral_noise_px` and `depth_noise_scale`) in this module's σ (half the 95 % radius).
    pub fn depth_sigma_m(&self, range_m: f64) -> f64 {
        let z = range_m.max(0.0);
        let axial = (1.5 - 0.5 * z + 0.3 * z * z) * 1e-3;
        let lateral = self.lateral_noise_px * z / FOCAL_LENGTH_PX;
        self.depth_noise_scale
            * SIGMA_PER_RMS_RADIUS
            * (axial * axial + 2.0 * lateral * lateral).sqrt()
    }

    /// σ_{m,j} (m) of one view's joint: its tracking state, its range from the sensor at
    /// `sensor_in_world` (if known), the sensor's calibration σ and the view's age (s).
    pub fn view_sigma_m(
        &self,
        state: TrackingState,
        joint_in_world: &Point3,
        sensor_in_world: Option<&Point3>,
        calibration_sigma_m: f64,
        age_s: f64,
    ) -> f64 {
        let s_state = match state {
            TrackingState::Tracked => self.tracked_sigma_m,
            _ => self.inferred_sigma_m,
        };
        let s_depth =
            sensor_in_world.map_or(0.0, |s| self.depth_sigma_m((joint_in_world - s).norm()));
        (s_state * s_state + s_depth * s_depth + calibration_sigma_m * calibration_sigma_m).sqrt()
            + self.max_joint_speed_m_s * age_s.max(0.0)
    }

    /// σ (m) of a joint both views report: weights `w`, per-view σ `s`, disagreement `d_m`.
    pub fn two_view_sigma_m(&self, w: [f64; 2], s: [f64; 2], disagreement_m: f64) -> f64 {
        let k = self.disagreement_gain * disagreement_m;
        (w[0] * w[0] * s[0] * s[0] + w[1] * w[1] * s[1] * s[1] + k * k).sqrt()
    }

    /// σ (m) of a joint one view reports with σ `s`.
    pub fn one_view_sigma_m(&self, s: f64) -> f64 {
        (s * s + self.single_view_sigma_m * self.single_view_sigma_m).sqrt()
    }

    /// Adds the bone-constraint shift `shift_m` (its share γ) and clamps.
    pub fn with_shift(&self, sigma_m: f64, shift_m: f64) -> f64 {
        let s = self.bone_shift_gain * shift_m;
        (sigma_m * sigma_m + s * s).sqrt().min(self.max_sigma_m)
    }

    /// σ (m) of a joint last known with σ `last_sigma_m`, `elapsed_s` ago.
    pub fn grown_sigma_m(&self, last_sigma_m: f64, elapsed_s: f64) -> f64 {
        (last_sigma_m + self.max_joint_speed_m_s * elapsed_s.max(0.0)).min(self.max_sigma_m)
    }
}

/// The joints whose uncertainty a safety decision reads: hands, wrists, elbows, shoulders.
pub const SAFETY_JOINTS: [BodyJoint; 8] = [
    BodyJoint::HandLeft,
    BodyJoint::HandRight,
    BodyJoint::WristLeft,
    BodyJoint::WristRight,
    BodyJoint::ElbowLeft,
    BodyJoint::ElbowRight,
    BodyJoint::ShoulderLeft,
    BodyJoint::ShoulderRight,
];

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn depth_noise_matches_the_model_at_two_metres() {
        // At 2 m: σ_z = 1.5 − 1 + 1.2 = 1.7 mm, σ_L = 1.6 · 2 / 365.456 = 8.756 mm.
        let per_axis = ((1.7e-3f64).powi(2) + 2.0 * (3.2 / 365.456f64).powi(2)).sqrt();
        let s = UncertaintyConfig::default().depth_sigma_m(2.0);
        assert!((s - 0.806993 * per_axis).abs() < 1e-6, "{s}");
        assert!(UncertaintyConfig::default().depth_sigma_m(3.0) > s);
    }

    #[test]
    fn terms_add_in_quadrature_and_grow_with_age_and_disagreement() {
        let c = UncertaintyConfig::default();
        let p = Point3::new(0.0, 0.0, 2.0);
        let o = Point3::origin();
        let tracked = c.view_sigma_m(TrackingState::Tracked, &p, Some(&o), 0.0, 0.0);
        let inferred = c.view_sigma_m(TrackingState::Inferred, &p, Some(&o), 0.0, 0.0);
        assert!(inferred > tracked && tracked > c.tracked_sigma_m);
        let d = UncertaintyConfig::default().depth_sigma_m(2.0);
        assert!((tracked - (0.006f64.powi(2) + d * d).sqrt()).abs() < 1e-12);
        let old = c.view_sigma_m(TrackingState::Tracked, &p, Some(&o), 0.0, 0.1);
        assert!((old - tracked - 0.16).abs() < 1e-12);
        // Equal weights and σ, no disagreement: σ/√2; a 10 cm disagreement adds 3 cm.
        let two = c.two_view_sigma_m([0.5, 0.5], [0.02, 0.02], 0.0);
        assert!((two - 0.02 / 2f64.sqrt()).abs() < 1e-12);
        let far = c.two_view_sigma_m([0.5, 0.5], [0.02, 0.02], 0.1);
        assert!((far - (two * two + 0.03f64.powi(2)).sqrt()).abs() < 1e-12);
        assert!(c.one_view_sigma_m(0.02) > 0.02);
        assert!((c.with_shift(0.03, 0.05) - 0.05).abs() < 1e-12);
        assert_eq!(c.grown_sigma_m(0.9, 1.0), c.max_sigma_m);
    }

    #[test]
    fn invalid_values_name_the_key() {
        let c = UncertaintyConfig {
            tracked_sigma_m: 0.0,
            ..Default::default()
        };
        let e = c.validate().unwrap_err().to_string();
        assert!(e.contains("fusion.uncertainty.tracked_sigma_m"), "{e}");
        let c = UncertaintyConfig {
            disagreement_gain: f64::NAN,
            ..Default::default()
        };
        assert!(c.validate().is_err());
        UncertaintyConfig::default().validate().unwrap();
    }
}
