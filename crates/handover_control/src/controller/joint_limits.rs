//! The joint-limit braking bounds (before the solve) and the joint speed
//! limits (after it).

use handover_robot::{ArmModel, braking_speed_bounds, scale_to_speed_limits};
use nalgebra::DVector;

use crate::config::JointLimitConfig;

/// Per-joint bounds on the commanded velocity (rad/s), preallocated (length dof).
#[derive(Debug, Clone, PartialEq)]
pub(super) struct JointSpeedBounds {
    /// Lowest allowed q̇_i (rad/s, ≤ 0).
    pub lower_bound_rad_s: Vec<f64>,
    /// Highest allowed q̇_i (rad/s, ≥ 0).
    pub upper_bound_rad_s: Vec<f64>,
}

impl JointSpeedBounds {
    /// Zero bounds for `dof` joints.
    pub(super) fn new(dof: usize) -> Self {
        Self {
            lower_bound_rad_s: vec![0.0; dof],
            upper_bound_rad_s: vec![0.0; dof],
        }
    }
}

/// The braking bounds at the measured `q` (rad, length dof) for the period `dt_s` (s): each
/// joint must
/// be able to stop `m = braking_margin_rad` inside its position limits with its deceleration
/// a (the model's, else `fallback_acceleration_rad_s2`), and must not cross that point
/// within one tick:
///
/// ```text
/// −min(√(2 a (q − m − q_lo)), d_lo / Δt) ≤ q̇ ≤ min(√(2 a (q_hi − (q + m))), d_hi / Δt)
/// d_lo = max(0, q − m − q_lo),   d_hi = max(0, q_hi − m − q)
/// ```
///
/// (the square roots are [`braking_speed_bounds`], each clamped at 0 inside the margin).
pub(super) fn braking_bounds(
    model: &ArmModel,
    config: &JointLimitConfig,
    q: &[f64],
    dt_s: f64,
    bounds: &mut JointSpeedBounds,
) {
    let margin = config.braking_margin_rad;
    let acc = config.fallback_acceleration_rad_s2;
    for (i, &q_i) in q.iter().enumerate() {
        let lim = &model.joints[i].limits;
        let (down, _) = braking_speed_bounds(model, i, q_i - margin, acc);
        let (_, up) = braking_speed_bounds(model, i, q_i + margin, acc);
        let d_down = (q_i - margin - lim.lower).max(0.0);
        let d_up = (lim.upper - margin - q_i).max(0.0);
        bounds.lower_bound_rad_s[i] = -down.min(d_down / dt_s);
        bounds.upper_bound_rad_s[i] = up.min(d_up / dt_s);
    }
}

/// The joint speed limits: `q̇ ← s q̇` with one common factor
/// `s = min(1, min_i v_max,i / |q̇_i|)`, keeping the direction ([`scale_to_speed_limits`]).
/// Returns s.
pub(super) fn joint_speed_limits(model: &ArmModel, qd_cmd: &mut DVector<f64>) -> f64 {
    scale_to_speed_limits(model, qd_cmd.as_mut_slice())
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;

    #[test]
    fn bounds_brake_before_the_margin_and_never_cross_it_in_a_tick() {
        let model = ArmModel::iiwa14();
        let config = JointLimitConfig::default(); // m = 0.05 rad.
        let mut bounds = JointSpeedBounds::new(7);
        let lim = &model.joints[3].limits;
        let a = lim
            .acceleration
            .unwrap_or(config.fallback_acceleration_rad_s2);
        let mut q = [0.0; 7];
        // Joint 4 at 0.25 rad above its lower limit: 0.2 rad to the braking point.
        q[3] = lim.lower + 0.25;
        braking_bounds(&model, &config, &q, 1.0 / 30.0, &mut bounds);
        let expected = (2.0 * a * 0.2).sqrt().min(0.2 * 30.0);
        assert_relative_eq!(bounds.lower_bound_rad_s[3], -expected, epsilon = 1e-9);
        // Inside the margin: no motion toward the limit, free the other way.
        q[3] = lim.lower + 0.01;
        braking_bounds(&model, &config, &q, 1.0 / 30.0, &mut bounds);
        assert_eq!(bounds.lower_bound_rad_s[3], 0.0);
        assert!(bounds.upper_bound_rad_s[3] > 1.0);
        // Close to the braking point the one-tick bound governs: 0.003 rad in 1/30 s.
        q[3] = lim.lower + 0.053;
        braking_bounds(&model, &config, &q, 1.0 / 30.0, &mut bounds);
        assert_relative_eq!(bounds.lower_bound_rad_s[3], -0.09, epsilon = 1e-9);
    }

    #[test]
    fn speed_limits_scale_all_joints_by_one_factor() {
        let model = ArmModel::iiwa14();
        let vmax = model.joints[0].limits.velocity.unwrap();
        let mut qd = DVector::zeros(7);
        qd[0] = 2.0 * vmax;
        qd[1] = 0.1;
        let s = joint_speed_limits(&model, &mut qd);
        assert_relative_eq!(s, 0.5, epsilon = 1e-15);
        assert_relative_eq!(qd[0], vmax, epsilon = 1e-15);
        assert_relative_eq!(qd[1], 0.05, epsilon = 1e-15);
    }
}
