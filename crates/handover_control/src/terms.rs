//! The controller's terms as pure functions, each testable against hand-computed cases.

use crate::config::{RepulsionLaw, SsmConfig};
use handover_core::{Point3, UnitQuaternion, Vector3};

/// Unit-quaternion orientation error (Siciliano et al. 2009, eq. 3.91), in base axes:
///
/// ```text
/// e_o = η_e ε_d − η_d ε_e − ε_d × ε_e      (= vector part of Q_d Q_e⁻¹ = sin(θ/2) r̂)
/// ```
///
/// with `Q_e = {η_e, ε_e}` the actual and `Q_d = {η_d, ε_d}` the desired orientation. Double
/// cover fix (Antonelli's `QuatError.m`): if `η_e η_d + ε_eᵀ ε_d < 0`, `Q_d` is replaced by
/// `−Q_d` (same rotation), so the error always takes the short way and `|e_o| ≤ 1`.
/// `ω = C e_o` turns the tool toward the desired orientation.
pub fn quaternion_error(actual: &UnitQuaternion, desired: &UnitQuaternion) -> Vector3 {
    let (eta_e, eps_e) = (actual.w, actual.imag());
    let (mut eta_d, mut eps_d) = (desired.w, desired.imag());
    if eta_e * eta_d + eps_e.dot(&eps_d) < 0.0 {
        eta_d = -eta_d;
        eps_d = -eps_d;
    }
    eps_d * eta_e - eps_e * eta_d - eps_d.cross(&eps_e)
}

/// Caps the norm of `v` at `max` keeping its direction: `v · min(1, max / |v|)`.
/// Returns the capped vector and the factor applied (1 when not capped).
pub fn cap_norm(v: &Vector3, max: f64) -> (Vector3, f64) {
    let n = v.norm();
    if n > max && n > 0.0 {
        let s = max / n;
        (v * s, s)
    } else {
        (*v, 1.0)
    }
}

/// Position error of the R_H stop ("target offset" form): the target is the point at R_H
/// from the hand on the line from the tool to the hand,
///
/// ```text
/// d = |p_h − p_e|,  ĥ = (p_h − p_e)/d,  e_p = (p_h − R_H ĥ) − p_e = (d − R_H) ĥ
/// ```
///
/// so the tool approaches along ĥ and settles at distance R_H (it backs off when the hand
/// comes closer than R_H: R_H is the paper's safety margin). Zero when `d` ≈ 0 (no direction).
pub fn stop_offset_error(hand: &Point3, tool: &Point3, stop_distance_m: f64) -> Vector3 {
    let delta = hand - tool;
    let d = delta.norm();
    if d < 1e-9 {
        return Vector3::zeros();
    }
    delta * ((d - stop_distance_m) / d)
}

impl RepulsionLaw {
    /// Repulsive speed (m/s, ≥ 0) at surface distance `d` (m; ≤ 0 means contact/overlap).
    pub fn speed(&self, d: f64) -> f64 {
        match *self {
            RepulsionLaw::FlaccoSigmoid {
                max_speed_m_s,
                rho_m,
                alpha,
            } => {
                let d = d.max(0.0);
                if d > 2.0 * rho_m {
                    0.0
                } else {
                    max_speed_m_s / (1.0 + ((d * 2.0 / rho_m - 1.0) * alpha).exp())
                }
            }
            RepulsionLaw::Khatib {
                gain_m4_s,
                influence_m,
                max_speed_m_s,
            } => {
                if d >= influence_m {
                    0.0
                } else if d <= 0.0 {
                    max_speed_m_s
                } else {
                    (gain_m4_s * (1.0 / d - 1.0 / influence_m) / (d * d)).min(max_speed_m_s)
                }
            }
        }
    }

    /// Distance (m) beyond which [`RepulsionLaw::speed`] is exactly zero: 2ρ (sigmoid) or d₀.
    pub fn influence_distance_m(&self) -> f64 {
        match *self {
            RepulsionLaw::FlaccoSigmoid { rho_m, .. } => 2.0 * rho_m,
            RepulsionLaw::Khatib { influence_m, .. } => influence_m,
        }
    }
}

/// ISO/TS 15066 protective separation distance (m), constant-speed form
/// (see [`SsmConfig`]): with `T_r = reaction_time_s + sensor_latency_s`,
///
/// ```text
/// S_p = v_h (T_r + T_s) + v_r T_r + v_r T_s / 2 + C + Z_d + Z_r
/// ```
///
/// `v_h` is the human's approach speed toward the robot and `v_r` the robot's speed toward
/// the human (both m/s, clamped at ≥ 0: moving apart does not shrink S_p).
pub fn protective_distance_m(ssm: &SsmConfig, human_speed_m_s: f64, robot_speed_m_s: f64) -> f64 {
    let (a, b) = protective_distance_affine(ssm, human_speed_m_s);
    a + b * robot_speed_m_s.max(0.0)
}

/// `S_p = a + b v_r`: returns `(a, b)`, with `a = v_h (T_r + T_s) + C + Z_d + Z_r` and
/// `b = T_r + T_s / 2`.
pub fn protective_distance_affine(ssm: &SsmConfig, human_speed_m_s: f64) -> (f64, f64) {
    let t_r = ssm.reaction_time_s + ssm.sensor_latency_s;
    let t_s = ssm.stopping_time_s;
    let a = human_speed_m_s.max(0.0) * (t_r + t_s)
        + ssm.intrusion_distance_m
        + ssm.human_uncertainty_m
        + ssm.robot_uncertainty_m;
    (a, t_r + 0.5 * t_s)
}

/// Largest factor `s ∈ [0, 1]` on the robot speed that keeps the margin
/// `separation − S_p(s v_r) ≥ 0`: `s = clamp((separation − a) / (b v_r), 0, 1)`; 1 when the
/// robot is not approaching (`v_r ≤ 0`), since motion away is never slowed.
pub fn ssm_speed_scale(
    ssm: &SsmConfig,
    separation_m: f64,
    human_speed_m_s: f64,
    robot_speed_m_s: f64,
) -> f64 {
    if robot_speed_m_s <= 0.0 {
        return 1.0;
    }
    let (a, b) = protective_distance_affine(ssm, human_speed_m_s);
    let room = separation_m - a;
    if room <= 0.0 {
        0.0
    } else {
        (room / (b * robot_speed_m_s)).min(1.0)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;
    use nalgebra::{Quaternion, Unit};

    // Exact up to a few ulps of the trigonometric functions.
    const EPS: f64 = 1e-12;

    #[test]
    fn quaternion_error_hand_cases() {
        let id = UnitQuaternion::identity();
        assert_relative_eq!(quaternion_error(&id, &id), Vector3::zeros(), epsilon = EPS);
        // Desired = 0.5 rad about z, actual = identity: e_o = sin(0.25) ẑ (turn +z).
        let qd = UnitQuaternion::from_axis_angle(&Vector3::z_axis(), 0.5);
        let e = quaternion_error(&id, &qd);
        assert_relative_eq!(e, Vector3::new(0.0, 0.0, 0.25f64.sin()), epsilon = EPS);
        // Swapped: the opposite error.
        let e = quaternion_error(&qd, &id);
        assert_relative_eq!(e, Vector3::new(0.0, 0.0, -0.25f64.sin()), epsilon = EPS);
        // Hand-computed general case: Q_e = {cos .3, sin .3 x̂}, Q_d = {cos .2, sin .2 ŷ}:
        // e_o = η_e ε_d − η_d ε_e − ε_d × ε_e with ε_d × ε_e = sin.2 sin.3 (ŷ × x̂) = −sin.2 sin.3 ẑ.
        let qe = UnitQuaternion::from_axis_angle(&Vector3::x_axis(), 0.6);
        let qd = UnitQuaternion::from_axis_angle(&Vector3::y_axis(), 0.4);
        let (c2, s2, c3, s3) = (0.2f64.cos(), 0.2f64.sin(), 0.3f64.cos(), 0.3f64.sin());
        let expected = Vector3::new(-c2 * s3, c3 * s2, s2 * s3);
        assert_relative_eq!(quaternion_error(&qe, &qd), expected, epsilon = EPS);
    }

    #[test]
    fn quaternion_error_sign_flip() {
        // The same rotation stored as −Q must give the same (short-way) error.
        let qe = UnitQuaternion::from_axis_angle(&Vector3::x_axis(), 0.6);
        let qd = UnitQuaternion::from_axis_angle(&Vector3::y_axis(), 0.4);
        let neg = Unit::new_unchecked(Quaternion::new(-qd.w, -qd.i, -qd.j, -qd.k));
        assert_relative_eq!(
            quaternion_error(&qe, &neg),
            quaternion_error(&qe, &qd),
            epsilon = EPS
        );
        // A 3.5 rad rotation is 2π − 3.5 = 2.78 rad the other way: the error points −z.
        let far = UnitQuaternion::from_axis_angle(&Vector3::z_axis(), 3.5);
        let e = quaternion_error(&UnitQuaternion::identity(), &far);
        assert!(e.z < 0.0, "{e}");
        assert_relative_eq!(
            e.norm(),
            ((2.0 * std::f64::consts::PI - 3.5) / 2.0).sin(),
            epsilon = EPS
        );
        // Without the fix the raw formula would point +z.
        let raw = far.imag() * 1.0;
        assert!(raw.z > 0.0);
    }

    #[test]
    fn cap_keeps_direction() {
        let (v, s) = cap_norm(&Vector3::new(0.3, 0.4, 0.0), 0.25);
        assert_relative_eq!(v, Vector3::new(0.15, 0.2, 0.0), epsilon = EPS);
        assert_relative_eq!(s, 0.5, epsilon = EPS);
        let (v, s) = cap_norm(&Vector3::new(0.1, 0.0, 0.0), 0.25);
        assert_eq!((v, s), (Vector3::new(0.1, 0.0, 0.0), 1.0));
        assert_eq!(cap_norm(&Vector3::zeros(), 0.25).1, 1.0);
    }

    #[test]
    fn stop_offset_settles_at_r_h() {
        let h = Point3::new(1.0, 0.0, 0.0);
        let e = stop_offset_error(&h, &Point3::origin(), 0.1);
        assert_relative_eq!(e, Vector3::new(0.9, 0.0, 0.0), epsilon = EPS);
        let e = stop_offset_error(&h, &Point3::new(0.9, 0.0, 0.0), 0.1);
        assert_relative_eq!(e, Vector3::zeros(), epsilon = EPS);
        // Closer than R_H: back off.
        let e = stop_offset_error(&h, &Point3::new(0.95, 0.0, 0.0), 0.1);
        assert_relative_eq!(e, Vector3::new(-0.05, 0.0, 0.0), epsilon = EPS);
        assert_eq!(stop_offset_error(&h, &h, 0.1), Vector3::zeros());
    }

    #[test]
    fn flacco_sigmoid_values() {
        let law = RepulsionLaw::default();
        let vmax = 0.25;
        assert_relative_eq!(law.speed(0.0) / vmax, 0.997527, epsilon = 1e-6);
        assert_relative_eq!(law.speed(0.2) / vmax, 0.5, epsilon = EPS);
        assert_relative_eq!(law.speed(0.4) / vmax, 0.002473, epsilon = 1e-6);
        // Overlap counts as contact, and beyond 2ρ nothing.
        assert_eq!(law.speed(-0.1), law.speed(0.0));
        assert_eq!(law.speed(0.81), 0.0);
        // Monotone decreasing.
        let mut prev = f64::INFINITY;
        for i in 0..=80 {
            let v = law.speed(i as f64 * 0.01);
            assert!(v <= prev);
            prev = v;
        }
    }

    #[test]
    fn khatib_values() {
        let law = RepulsionLaw::Khatib {
            gain_m4_s: 1e-3,
            influence_m: 0.5,
            max_speed_m_s: 0.3,
        };
        // d = 0.25: 1e-3 (4 − 2) / 0.0625 = 0.032 m/s.
        assert_relative_eq!(law.speed(0.25), 0.032, epsilon = EPS);
        assert_eq!(law.speed(0.5), 0.0);
        assert_eq!(law.speed(0.01), 0.3);
        assert_eq!(law.speed(-1.0), 0.3);
    }

    #[test]
    fn ssm_formula_on_numbers() {
        let ssm = SsmConfig {
            reaction_time_s: 0.1,
            sensor_latency_s: 0.05,
            stopping_time_s: 0.3,
            intrusion_distance_m: 0.1,
            human_uncertainty_m: 0.05,
            robot_uncertainty_m: 0.02,
            ..SsmConfig::default()
        };
        // 1.0 (0.15 + 0.3) + 0.2 · 0.15 + 0.2 · 0.3 / 2 + 0.1 + 0.05 + 0.02 = 0.68 m.
        assert_relative_eq!(protective_distance_m(&ssm, 1.0, 0.2), 0.68, epsilon = EPS);
        // Moving apart counts as zero.
        assert_relative_eq!(protective_distance_m(&ssm, -1.0, -0.2), 0.17, epsilon = EPS);
        // Scale: a = 0.62, b = 0.3; separation 0.65 → s = 0.03 / (0.3 · 0.2) = 0.5.
        assert_relative_eq!(ssm_speed_scale(&ssm, 0.65, 1.0, 0.2), 0.5, epsilon = 1e-9);
        assert_eq!(ssm_speed_scale(&ssm, 0.9, 1.0, 0.2), 1.0);
        assert_eq!(ssm_speed_scale(&ssm, 0.6, 1.0, 0.2), 0.0);
        assert_eq!(ssm_speed_scale(&ssm, 0.1, 1.0, -0.2), 1.0);
        // At the scale, the margin is exactly zero.
        let s = ssm_speed_scale(&ssm, 0.65, 1.0, 0.2);
        assert_relative_eq!(
            0.65 - protective_distance_m(&ssm, 1.0, s * 0.2),
            0.0,
            epsilon = 1e-12
        );
    }
}
