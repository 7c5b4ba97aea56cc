//! Table 1 line 8: the task twist, following plus avoidance.

use handover_core::Twist;

use super::output::ControlTerms;
use crate::terms::cap_norm;

/// Table 1 line 8: `v = [cap(v_f,lin + ṗ_ea); ω_f]` (m/s, rad/s), the twist handed to the
/// inverse kinematics, into `terms.task_twist`: the tool's repulsion
/// `terms.avoidance_velocity_m_s` is added to the linear part of `terms.follow_twist`, and
/// the sum capped again at `max_tcp_speed_m_s` keeping its direction ([`cap_norm`]); the
/// angular part is the following one. `terms.tcp_cap_scale` = `follow_scale` (the factor of
/// the following cap) × the factor of this cap.
pub(super) fn task_twist(follow_scale: f64, max_tcp_speed_m_s: f64, terms: &mut ControlTerms) {
    let follow = &terms.follow_twist;
    let (linear, scale) = cap_norm(
        &(follow.linear + terms.avoidance_velocity_m_s),
        max_tcp_speed_m_s,
    );
    terms.task_twist = Twist {
        linear,
        angular: follow.angular,
    };
    terms.tcp_cap_scale = follow_scale * scale;
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::controller::output::ControllerOutput;
    use approx::assert_relative_eq;
    use handover_core::Vector3;

    #[test]
    fn sum_is_capped_keeping_its_direction() {
        let mut terms = ControllerOutput::zeroed(7, 8).terms;
        terms.follow_twist = Twist {
            linear: Vector3::new(0.3, 0.0, 0.0),
            angular: Vector3::new(0.0, 0.1, 0.0),
        };
        // (0.3, 0.4, 0) has norm 0.5: capped to 0.25 m/s, factor 0.5.
        terms.avoidance_velocity_m_s = Vector3::new(0.0, 0.4, 0.0);
        task_twist(0.8, 0.25, &mut terms);
        let v = terms.task_twist;
        assert_relative_eq!(v.linear, Vector3::new(0.15, 0.2, 0.0), epsilon = 1e-15);
        assert_eq!(v.angular, terms.follow_twist.angular);
        assert_relative_eq!(terms.tcp_cap_scale, 0.4, epsilon = 1e-15);
        // Repulsion cancelling the approach: (0.3 − 0.2, 0, 0), not capped.
        terms.avoidance_velocity_m_s = Vector3::new(-0.2, 0.0, 0.0);
        task_twist(1.0, 0.25, &mut terms);
        let v = terms.task_twist;
        assert_relative_eq!(v.linear, Vector3::new(0.1, 0.0, 0.0), epsilon = 1e-15);
        assert_eq!(terms.tcp_cap_scale, 1.0);
    }
}
