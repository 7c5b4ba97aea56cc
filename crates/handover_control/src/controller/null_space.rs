//! The null-space input z of the inverse kinematics (eq. 5).

use nalgebra::DVector;

use super::output::ControlTerms;
use crate::config::{AvoidanceMode, ControllerParams};

/// `z = k (q0 − q)` (rad/s), the joint-centring term toward the posture `params.q0_rad`
/// with gain k = `params.null_space_gain_per_s` (1/s), plus, in `whole_arm` mode, the
/// whole-arm pushes `terms.whole_arm_qd` (z ← z + z_wa), into `z`. The solve projects z into
/// the null space of the hand task, `N z` with `N = I − J⁺_λ J` (Liégeois 1977; q0 is the
/// paper's Table 2 posture by default).
pub(super) fn null_space_input(
    params: &ControllerParams,
    q: &[f64],
    terms: &ControlTerms,
    z: &mut DVector<f64>,
) {
    for i in 0..z.len() {
        z[i] = params.null_space_gain_per_s * (params.q0_rad[i] - q[i]);
    }
    if params.avoidance.mode == AvoidanceMode::WholeArm {
        *z += &terms.whole_arm_qd;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn centring_toward_q0_plus_the_push_in_whole_arm_mode_only() {
        let mut params = ControllerParams {
            null_space_gain_per_s: 0.5,
            q0_rad: vec![1.0, 0.0, -1.0],
            ..ControllerParams::default()
        };
        let mut terms = crate::controller::output::ControllerOutput::zeroed(3, 1).terms;
        terms.whole_arm_qd = DVector::from_column_slice(&[0.25, 0.25, 1.0]);
        let mut z = DVector::zeros(3);
        null_space_input(&params, &[0.0, 0.5, -1.0], &terms, &mut z);
        assert_eq!(z.as_slice(), &[0.5, -0.25, 0.0]);
        params.avoidance.mode = AvoidanceMode::WholeArm;
        null_space_input(&params, &[0.0, 0.5, -1.0], &terms, &mut z);
        assert_eq!(z.as_slice(), &[0.75, 0.0, 1.0]);
    }
}
