//! Table 1 line 4: direct kinematics of the arm and the tool's orientation error.

use handover_core::{Point3, UnitQuaternion, Vector3};
use handover_robot::{ArmData, ArmModel, forward_kinematics, update_capsules};

use super::output::ControllerOutput;
use super::state::ControllerState;
use crate::terms::quaternion_error;

/// The tool pose of this tick and its orientation error.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(super) struct ToolPose {
    /// p_e (m, world).
    pub position: Point3,
    /// φ_e, the tool orientation (world).
    pub rotation: UnitQuaternion,
    /// e_o (dimensionless, `sin(θ/2) r̂`, world axes) from φ_e to the desired φ_h.
    pub orientation_error: Vector3,
}

/// Direct kinematics at the measured `q` (rad): joint frames and link capsules into `data`,
/// the tool pose p_e, φ_e, and the orientation error
/// `e_o = quaternion_error(φ_e, φ_h)` (Siciliano et al. 2009, eq. 3.91, see
/// [`quaternion_error`]).
///
/// Reads `state.desired_orientation` (φ_h) and, when it is unset (first tick after
/// construction or reset), sets it to φ_e: the paper keeps the tool orientation "equal to
/// the initial value"; likewise `state.home_position` (where the retreat goes). Writes `out.tool_in_world`, `out.tool_rotation` and
/// `out.orientation_error_norm` (|e_o|).
pub(super) fn direct_kinematics(
    model: &ArmModel,
    data: &mut ArmData,
    q: &[f64],
    state: &mut ControllerState,
    out: &mut ControllerOutput,
) -> ToolPose {
    forward_kinematics(model, data, q);
    update_capsules(model, data);
    let position = Point3::from(data.base_from_tip.translation.vector);
    let rotation = data.base_from_tip.rotation;
    out.tool_in_world = position;
    out.tool_rotation = rotation;
    let desired = *state.desired_orientation.get_or_insert(rotation);
    state.home_position.get_or_insert(position);
    let orientation_error = quaternion_error(&rotation, &desired);
    out.orientation_error_norm = orientation_error.norm();
    ToolPose {
        position,
        rotation,
        orientation_error,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;
    use handover_robot::PAPER_Q0_RAD;

    #[test]
    fn tool_at_the_paper_q0_and_orientation_captured_then_held() {
        let model = ArmModel::iiwa14();
        let mut data = model.new_data();
        let mut state = ControllerState::default();
        let mut out = ControllerOutput::zeroed(7, model.capsules.len());
        let pose = direct_kinematics(&model, &mut data, &PAPER_Q0_RAD, &mut state, &mut out);
        // The flange at q0 (closed form of the iiwa 14 chain, see handover_robot).
        let expected = Point3::new(0.082024, 0.082024, 1.070141);
        assert_relative_eq!(pose.position, expected, epsilon = 1e-6);
        assert_eq!(out.tool_in_world, pose.position);
        assert_eq!(state.desired_orientation, Some(pose.rotation));
        assert_eq!(pose.orientation_error, Vector3::zeros());
        // A desired orientation 0.5 rad about world z away: |e_o| = sin(0.25).
        state.desired_orientation =
            Some(UnitQuaternion::from_axis_angle(&Vector3::z_axis(), 0.5) * pose.rotation);
        let pose = direct_kinematics(&model, &mut data, &PAPER_Q0_RAD, &mut state, &mut out);
        assert_relative_eq!(
            pose.orientation_error,
            Vector3::new(0.0, 0.0, 0.25f64.sin()),
            epsilon = 1e-12
        );
        assert_relative_eq!(out.orientation_error_norm, 0.25f64.sin(), epsilon = 1e-12);
    }
}
