//! Serial-arm model for handover: the built-in KUKA LBR iiwa 14 R820 and any URDF serial
//! chain; forward kinematics of every link frame, geometric Jacobians at the tip and at any
//! point of any link, damped least squares, joint limits, and the first-order servo model.
//!
//! # Concepts
//! - [`ArmModel`] is the constant description of an arm: its moving joints from base to
//!   tip (each with the pose of its frame in the previous one, its axis and its limits),
//!   the tip's pose in the last joint frame, and collision capsules. Build it with
//!   [`ArmModel::iiwa14`] (the paper's robot, Drake's kinematics, datasheet limits) or from
//!   a URDF with [`ArmModel::from_urdf_file`] / [`load_urdf_file`] (see [`urdf`] for which
//!   chain of a tree is taken and how fixed joints are folded).
//! - [`ArmData`] is the per-thread scratch memory (Pinocchio's Model/Data split): call
//!   [`forward_kinematics`] once per configuration, then any Jacobian function reads the
//!   frames it stored. Nothing allocates per call.
//! - Limits ([`scale_to_speed_limits`], [`clamp_to_position_limits`],
//!   [`braking_speed_bounds`]) and the servo ([`FirstOrderServo`]) act on plain `&mut [f64]`
//!   joint vectors, so the controller and the simulator share them.
//!
//! # Notation
//! - Poses are named `target_from_source` (`base_from_tip` maps tip coordinates to base
//!   coordinates; Drake's `X_BT`). `Pose` is `nalgebra::Isometry3<f64>`.
//! - Frames: `0` = base, `i = 1..=n` = joint frame `i` (the child frame of moving joint `i`
//!   after its motion), then the tip. `z_i` is joint `i`'s unit axis and `o_i` its frame's
//!   origin, both in base coordinates.
//! - Jacobians are geometric, 6 × n, rows `[v; ω] = [vx vy vz wx wy wz]`, expressed in base
//!   axes with the origin at the point considered (Pinocchio's `LOCAL_WORLD_ALIGNED`, the
//!   layout of `data/anchors/*.json`). Column `i` is `[z_i × (p − o_i); z_i]` for a revolute
//!   joint and `[z_i; 0]` for a prismatic one (Siciliano et al. 2009, §3.1.3).
//!
//! # Units
//! All SI: metres, radians, seconds (rad/s, rad/s², m/s for prismatic joints). Datasheet
//! constants in degrees say so in their names (`*_DEG`, `*_DEG_S`).
//!
//! # Sources
//! Kinematics: Drake's `iiwa14_no_collision.urdf` (`data/robots/iiwa14_drake.urdf`); limits:
//! "LBR iiwa 7 R800, LBR iiwa 14 R820 Specification" §4.3.2 via Drake's `iiwa_constants.cc`;
//! checked against Pinocchio 4.1 to 1e-9 (`tests/anchors.rs`).
//!
//! # Examples
//! ```
//! use handover_robot::{ArmModel, PAPER_Q0_RAD, forward_kinematics, jacobian_at_tip};
//! let arm = ArmModel::iiwa14();
//! let mut data = arm.new_data();
//! forward_kinematics(&arm, &mut data, &PAPER_Q0_RAD);
//! let p = data.base_from_tip.translation.vector; // the flange, m
//! assert!((p.z - 1.070141).abs() < 1e-6);
//! let j = jacobian_at_tip(&arm, &mut data); // 6 x 7
//! assert_eq!(j.ncols(), 7);
//! ```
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
    jacobian_gram, point_jacobian, pose_error, smallest_singular_value, update_capsules,
};
pub use limits::{braking_speed_bounds, clamp_to_position_limits, scale_to_speed_limits};
pub use model::{ArmData, ArmModel, JointKind, JointLimits, JointModel, LinkCapsule};
pub use servo::{DEFAULT_SERVO_TIME_CONSTANT_S, FirstOrderServo, stop_time_s};
pub use urdf::{
    DEFAULT_URDF_CAPSULE_RADIUS_M, MAX_CHAIN_JOINTS, MAX_URDF_BYTES, MAX_URDF_ELEMENTS, UrdfArm,
    UrdfOptions, UrdfWarning, load_urdf_file, load_urdf_str,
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
