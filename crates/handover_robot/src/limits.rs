//! Joint limits: speed scaling that keeps direction, position clamping, and the braking
//! bound that slows a joint down before its position limit.

use crate::model::ArmModel;

/// Scales `qd` (in place) by one common factor `s ∈ (0, 1]` so that `|qd_i| ≤ v_max,i` for
/// every joint with a speed limit, keeping the direction of the joint-velocity vector.
/// Returns `s` (1 when nothing was limited). Joints without a limit are not constrained.
///
/// ```text
/// s = min(1, min_i v_max,i / |q̇_i|)      q̇ ← s q̇
/// ```
/// Scaling all joints by one factor keeps the direction of `q̇`, hence (to first order) the
/// direction of the tip twist `J q̇`, which clipping each joint separately would not.
pub fn scale_to_speed_limits(model: &ArmModel, qd: &mut [f64]) -> f64 {
    let mut s: f64 = 1.0;
    for (j, v) in model.joints.iter().zip(qd.iter()) {
        if let Some(vmax) = j.limits.velocity {
            let a = v.abs();
            if a > vmax {
                s = s.min(vmax / a);
            }
        }
    }
    if s < 1.0 {
        for v in qd.iter_mut() {
            *v *= s;
        }
    }
    s
}

/// Clamps each `q_i` into `[lower_i, upper_i]` (rad or m); returns true if any joint was
/// clamped. Continuous joints (infinite limits) are never clamped.
pub fn clamp_to_position_limits(model: &ArmModel, q: &mut [f64]) -> bool {
    let mut clamped = false;
    for (j, x) in model.joints.iter().zip(q.iter_mut()) {
        let c = x.clamp(j.limits.lower, j.limits.upper);
        if c != *x {
            *x = c;
            clamped = true;
        }
    }
    clamped
}

/// Largest speed (≥ 0) at which joint `i` may move toward its limit from `q` and still stop
/// on it with deceleration `a_max`: `v ≤ sqrt(2 a_max d)` with `d` the distance to the limit
/// in the direction of motion (Drake documents the same bound for its
/// `JointVelocityLimitConstraint`). Returns `(max_speed_down, max_speed_up)` for motion
/// toward the lower and the upper limit; without an acceleration limit, `fallback_accel`
/// is used (rad/s² or m/s²).
///
/// # Panics
/// If `i >= model.dof()`.
pub fn braking_speed_bounds(model: &ArmModel, i: usize, q: f64, fallback_accel: f64) -> (f64, f64) {
    let lim = &model.joints[i].limits;
    let a = lim.acceleration.unwrap_or(fallback_accel);
    let down = (2.0 * a * (q - lim.lower).max(0.0)).sqrt();
    let up = (2.0 * a * (lim.upper - q).max(0.0)).sqrt();
    (down, up)
}
