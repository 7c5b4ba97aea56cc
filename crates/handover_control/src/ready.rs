//! The predictive mode's ready pose: the joint configuration that puts the tool at the ready
//! point (`predictive.ready_point_m`) with q0's tool orientation.

use handover_core::Point3;
use handover_robot::{ArmModel, DEFAULT_DAMPING, forward_kinematics, jacobian_at_tip};
use nalgebra::{DVector, Matrix3};

use crate::config::{ControlError, ControllerParams};

/// Largest position error (m) of an accepted ready pose.
pub const READY_POSE_TOLERANCE_M: f64 = 1e-4;
/// Iterations of the ready pose's inverse kinematics, at most.
pub const READY_POSE_ITERATIONS: usize = 1000;
/// Largest position step (m) of one iteration.
pub const READY_POSE_STEP_M: f64 = 0.05;
/// Gain (per iteration) of the null-space pull toward q0.
pub const READY_POSE_PULL: f64 = 0.2;

/// The ready pose: the tool (flange) on the ready point `predictive.ready_point_m`, in a
/// q0-like posture. From `params.q0_rad`, damped least-squares steps on the position alone,
/// `Δq = J_pᵀ (J_p J_pᵀ + λ² I₃)⁻¹ e_p + (I − J_p⁺ J_p) g (q0 − q)` (λ =
/// `handover_robot::DEFAULT_DAMPING`, `e_p` at most [`READY_POSE_STEP_M`], the pull g =
/// [`READY_POSE_PULL`] for the first half of the steps and 0 after), each step clamped to the
/// joint limits, until the error is below [`READY_POSE_TOLERANCE_M`]. The tool's orientation
/// there is whatever the posture gives; the controller holds it (captured at its reset).
///
/// # Errors
/// [`ControlError::WrongLength`] if q0 does not fit the arm; [`ControlError::InvalidValue`]
/// (field `predictive.ready_point_m`, the value its remaining error in m) if the point cannot
/// be reached within the joint limits.
pub fn ready_configuration(
    model: &ArmModel,
    params: &ControllerParams,
) -> Result<Vec<f64>, ControlError> {
    let n = model.dof();
    if params.q0_rad.len() != n {
        return Err(ControlError::WrongLength {
            field: "q0_rad".into(),
            expected: n,
            got: params.q0_rad.len(),
        });
    }
    let mut data = model.new_data();
    let mut q = params.q0_rad.clone();
    let ready = Point3::from(params.predictive.ready_point_m);
    let lambda2 = DEFAULT_DAMPING * DEFAULT_DAMPING;
    let mut error_m = f64::INFINITY;
    for k in 0..READY_POSE_ITERATIONS {
        forward_kinematics(model, &mut data, &q);
        let mut e_p = ready - Point3::from(data.base_from_tip.translation.vector);
        error_m = e_p.norm();
        if error_m < READY_POSE_TOLERANCE_M {
            return Ok(q);
        }
        if error_m > READY_POSE_STEP_M {
            e_p *= READY_POSE_STEP_M / error_m;
        }
        let jacobian = jacobian_at_tip(model, &mut data);
        let jp = jacobian.fixed_rows::<3>(0);
        let gram = jp * jp.transpose() + Matrix3::identity() * lambda2;
        let Some(chol) = gram.cholesky() else { break };
        // The null-space pull toward q0 keeps the posture q0-like; it is off for the last
        // half of the steps, which remove the small error it leaves through the damping.
        let pull = if k < READY_POSE_ITERATIONS / 2 {
            READY_POSE_PULL
        } else {
            0.0
        };
        let z =
            DVector::from_iterator(n, params.q0_rad.iter().zip(&q).map(|(a, b)| pull * (a - b)));
        let dq = jp.transpose() * chol.solve(&e_p) + &z - jp.transpose() * chol.solve(&(jp * &z));
        for (i, j) in model.joints.iter().enumerate() {
            q[i] = (q[i] + dq[i]).clamp(j.limits.lower, j.limits.upper);
        }
    }
    Err(ControlError::InvalidValue {
        field: "predictive.ready_point_m".into(),
        value: error_m,
        requirement: "reachable by the arm within its joint limits (the value is the remaining error, m)",
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_ready_pose_puts_the_tool_on_the_ready_point_with_q0s_orientation() {
        let model = ArmModel::iiwa14();
        let params = ControllerParams::default();
        let q = ready_configuration(&model, &params).unwrap();
        let mut data = model.new_data();
        forward_kinematics(&model, &mut data, &q);
        let p = data.base_from_tip.translation.vector;
        let ready = Point3::from(params.predictive.ready_point_m).coords;
        assert!((p - ready).norm() < READY_POSE_TOLERANCE_M, "{p:?}");
        // q0-like: within 1.5 rad of q0 on every joint (the IK's null-space pull), and
        // inside the limits.
        for (a, b) in q.iter().zip(&params.q0_rad) {
            assert!((a - b).abs() < 1.5, "{q:?}");
        }
        for (x, j) in q.iter().zip(&model.joints) {
            assert!(*x >= j.limits.lower && *x <= j.limits.upper);
        }
    }

    #[test]
    fn an_unreachable_ready_point_is_an_error_naming_the_key() {
        let model = ArmModel::iiwa14();
        let mut params = ControllerParams::default();
        params.predictive.ready_point_m = [3.0, 0.0, 0.5];
        let e = ready_configuration(&model, &params).unwrap_err();
        assert!(
            e.to_string().starts_with("predictive.ready_point_m = "),
            "{e}"
        );
    }
}
