//! Table 1 line 6 (eqs. 3–4): the hand-following twist with the R_H stop.

use handover_core::{Point3, Twist};

use super::kinematics::ToolPose;
use super::output::ControlTerms;
use crate::config::ControllerParams;
use crate::terms::{cap_norm, stop_offset_error};

/// Table 1 line 6: the following twist `v_f = C [e_p; e_o]` (m/s, rad/s) into
/// `terms.follow_twist`, with C = `params.gain_c_per_s` (1/s), `e_p = (d − R) ĥ` toward
/// `target` (the "target offset" form of the R_H stop, [`stop_offset_error`], with the stop
/// distance R = `stop_distance_m`: R_H + k σ_hand, or 0 in the retreat), e_o =
/// `tool.orientation_error`, and the linear part capped at `cap_m_s` keeping its direction
/// ([`cap_norm`]).
///
/// Returns the factor of the cap (1 when not capped).
pub(super) fn hand_following(
    params: &ControllerParams,
    stop_distance_m: f64,
    cap_m_s: f64,
    target: &Point3,
    tool: &ToolPose,
    terms: &mut ControlTerms,
) -> f64 {
    let e_p = stop_offset_error(target, &tool.position, stop_distance_m);
    let (linear, scale) = cap_norm(&(e_p * params.gain_c_per_s), cap_m_s);
    let angular = tool.orientation_error * params.gain_c_per_s;
    terms.follow_twist = Twist { linear, angular };
    scale
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::controller::output::ControllerOutput;
    use approx::assert_relative_eq;
    use handover_core::{UnitQuaternion, Vector3};

    #[test]
    fn proportional_near_r_h_and_capped_far_away() {
        // Table 2: C = 10 1/s, v_max = 0.25 m/s, R_H = 0.1 m.
        let (params, ws) = (
            ControllerParams::default(),
            handover_core::Workspace::default(),
        );
        let (r_h, cap) = (ws.hand_stop_distance_m, params.max_tcp_speed_m_s);
        let mut terms = ControllerOutput::zeroed(7, 8).terms;
        let target = Point3::new(1.0, 0.0, 0.0);
        let at = |x: f64| ToolPose {
            position: Point3::new(x, 0.0, 0.0),
            rotation: UnitQuaternion::identity(),
            orientation_error: Vector3::new(0.0, 0.0, 0.01),
        };
        // 0.12 m from the hand: e_p = 0.02 m, v = 10 · 0.02 = 0.2 m/s (below the cap).
        let s = hand_following(&params, r_h, cap, &target, &at(0.88), &mut terms);
        let v = terms.follow_twist;
        assert_relative_eq!(v.linear, Vector3::new(0.2, 0.0, 0.0), epsilon = 1e-12);
        assert_relative_eq!(v.angular, Vector3::new(0.0, 0.0, 0.1), epsilon = 1e-15);
        assert_eq!(s, 1.0);
        // 1 m away: C (d − R_H) = 9 m/s, capped to 0.25 m/s (factor 0.25 / 9).
        let s = hand_following(&params, r_h, cap, &target, &at(0.0), &mut terms);
        let v = terms.follow_twist;
        assert_relative_eq!(v.linear, Vector3::new(0.25, 0.0, 0.0), epsilon = 1e-15);
        assert_relative_eq!(s, 0.25 / 9.0, epsilon = 1e-15);
        // The angular part is never capped.
        assert_relative_eq!(v.angular, Vector3::new(0.0, 0.0, 0.1), epsilon = 1e-15);
    }
}
