//! Serial-arm model for handover: the built-in KUKA LBR iiwa 14 R820 and any URDF serial
//! chain; forward kinematics of every link frame, geometric Jacobians at the tip and at any
//! point of any link, damped least squares, joint limits, and the first-order servo model.
//!
//! # Concepts
//! [`ArmModel`] is the constant description, [`ArmData`] the per-thread scratch memory
//! (Pinocchio's Model/Data split): call [`forward_kinematics`] once per configuration, then
//! any Jacobian function reads the frames it stored. Nothing allocates per call.
//!
//! # Units
//! All SI: metres, radians, seconds. Jacobian rows are `[linear; angular]` in base axes.
#![warn(missing_docs)]

mod error;
mod iiwa;
mod kinematics;
mod limits;
mod model;
mod servo;
pub mod urdf;

pub use error::RobotError;
pub use iiwa::{
    IIWA14_ACCELERATION_LIMITS_RAD_S2, IIWA14_POSITION_LIMITS_DEG, IIWA14_SPEED_LIMITS_DEG_S,
    PAPER_Q0_RAD, pose_from_xyz_rpy,
};
pub use kinematics::{
    DEFAULT_DAMPING, damped_least_squares, forward_kinematics, jacobian_at_point, jacobian_at_tip,
    jjt, point_jacobian, pose_error, smallest_singular_value, update_capsules,
};
pub use limits::{braking_speed_bounds, clamp_to_position_limits, scale_to_speed_limits};
pub use model::{ArmData, ArmModel, JointKind, JointLimits, JointModel, LinkCapsule};
pub use servo::{DEFAULT_SERVO_TIME_CONSTANT_S, FirstOrderServo};
pub use urdf::{
    DEFAULT_URDF_CAPSULE_RADIUS_M, UrdfArm, UrdfOptions, UrdfWarning, load_urdf_file, load_urdf_str,
};

#[cfg(test)]
mod smoke {
    use super::*;

    #[test]
    fn paper_q0_flange_matches_closed_form() {
        // data/anchors/README.md: at q0 the flange is at (0.082024, 0.082024, 1.070141).
        let m = ArmModel::iiwa14();
        let mut d = m.new_data();
        forward_kinematics(&m, &mut d, &PAPER_Q0_RAD);
        let p = d.base_from_tip.translation.vector;
        let r = 0.126 + (0.40 - 0.42) * 0.5;
        let x = r * std::f64::consts::FRAC_1_SQRT_2;
        let z = 0.36 + 0.82 * (std::f64::consts::PI / 6.0).cos();
        assert!(
            (p.x - x).abs() < 1e-12 && (p.y - x).abs() < 1e-12 && (p.z - z).abs() < 1e-12,
            "{p}"
        );
        let j = jacobian_at_tip(&m, &mut d).clone();
        let mut qd = nalgebra::DVector::zeros(7);
        let v = nalgebra::Vector6::new(0.1, 0.0, 0.0, 0.0, 0.0, 0.0);
        assert!(damped_least_squares(&j, &v, 0.05, &mut qd));
        let expected = [
            0.128616, 0.096572, -0.192806, -0.004144, 0.043579, -0.100453, -0.117898,
        ];
        for i in 0..7 {
            assert!(
                (qd[i] - expected[i]).abs() < 1e-6,
                "{i}: {} vs {}",
                qd[i],
                expected[i]
            );
        }
    }
}
