//! The built-in KUKA LBR iiwa 14 R820.
//!
//! Kinematics are those of Drake's `iiwa14_no_collision.urdf` (`data/robots/iiwa14_drake.urdf`)
//! from `iiwa_link_0` to the flange frame `iiwa_link_ee_kuka`: nominal lengths 0.36 / 0.42 /
//! 0.40 / 0.126 m (sums of that file's joint offsets: 0.1575 + 0.2025, 0.2045 + 0.2155,
//! 0.1845 + 0.2155, and 0.081 + 0.045 to the flange). Limits: datasheet positions ±170, 120,
//! 170, 120, 170, 120, 175° and speeds 85, 85, 100, 75, 130, 135, 135 °/s ("LBR iiwa 7 R800,
//! LBR iiwa 14 R820 Specification" §4.3.2, as carried in Drake's `iiwa_constants.cc`), and the
//! accelerations Drake measured on a real arm, 8.57, 8.57, 8.74, 11.36, 12.23, 15.72,
//! 15.72 rad/s² (not datasheet values).
//!
//! # Collision capsules
//! One capsule per moving link, from its joint-frame origin to the next joint-frame origin
//! (the last one to the flange), plus one for the fixed base. Radii are the real arm's
//! outer housing radii rounded up (the iiwa 14's links are about 0.13–0.15 m across, the
//! wrist about 0.11 m): base 0.09, links 1–4 0.075, link 5 0.07, link 6 0.065, link 7
//! (flange) 0.055 m.

use crate::model::{ArmModel, JointKind, JointLimits, JointModel, LinkCapsule};
use handover_core::{Point3, Pose, Vector3};
use nalgebra::{Translation3, Unit, UnitQuaternion};
use std::f64::consts::{FRAC_PI_2, PI};

/// Datasheet position limits (deg).
pub const IIWA14_POSITION_LIMITS_DEG: [f64; 7] = [170.0, 120.0, 170.0, 120.0, 170.0, 120.0, 175.0];
/// Datasheet speed limits (deg/s).
pub const IIWA14_SPEED_LIMITS_DEG_S: [f64; 7] = [85.0, 85.0, 100.0, 75.0, 130.0, 135.0, 135.0];
/// Measured acceleration limits used by Drake (rad/s²).
pub const IIWA14_ACCELERATION_LIMITS_RAD_S2: [f64; 7] =
    [8.57, 8.57, 8.74, 11.36, 12.23, 15.72, 15.72];
/// The paper's initial configuration q0 (Table 2), rad.
pub const PAPER_Q0_RAD: [f64; 7] = [PI / 4.0, -PI / 6.0, 0.0, -PI / 3.0, 0.0, PI / 3.0, 0.0];

/// URDF origin `(xyz, rpy)` of each iiwa joint in its parent link (Drake's file).
const JOINT_ORIGINS: [([f64; 3], [f64; 3]); 7] = [
    ([0.0, 0.0, 0.1575], [0.0, 0.0, 0.0]),
    ([0.0, 0.0, 0.2025], [FRAC_PI_2, 0.0, PI]),
    ([0.0, 0.2045, 0.0], [FRAC_PI_2, 0.0, PI]),
    ([0.0, 0.0, 0.2155], [FRAC_PI_2, 0.0, 0.0]),
    ([0.0, 0.1845, 0.0], [-FRAC_PI_2, PI, 0.0]),
    ([0.0, 0.0, 0.2155], [FRAC_PI_2, 0.0, 0.0]),
    ([0.0, 0.081, 0.0], [-FRAC_PI_2, PI, 0.0]),
];
/// Flange `iiwa_link_ee_kuka` in link 7: xyz (0, 0, 0.045), rpy (π, π, π) (= identity).
const FLANGE_ORIGIN: ([f64; 3], [f64; 3]) = ([0.0, 0.0, 0.045], [PI, PI, PI]);
/// Capsule radii (m): base, then links 1..7; see the module docs.
const CAPSULE_RADII_M: [f64; 8] = [0.09, 0.075, 0.075, 0.075, 0.075, 0.07, 0.065, 0.055];

/// The pose given by a URDF `<origin xyz rpy>`: `R = Rz(yaw) Ry(pitch) Rx(roll)`.
pub fn pose_from_xyz_rpy(xyz: [f64; 3], rpy: [f64; 3]) -> Pose {
    Pose::from_parts(
        Translation3::new(xyz[0], xyz[1], xyz[2]),
        UnitQuaternion::from_euler_angles(rpy[0], rpy[1], rpy[2]),
    )
}

impl ArmModel {
    /// The built-in LBR iiwa 14 R820, base `iiwa_link_0`, tip the flange `iiwa_link_ee_kuka`.
    pub fn iiwa14() -> Self {
        let joints: Vec<JointModel> = (0..7)
            .map(|i| {
                let (xyz, rpy) = JOINT_ORIGINS[i];
                let lim = IIWA14_POSITION_LIMITS_DEG[i].to_radians();
                JointModel {
                    name: format!("iiwa_joint_{}", i + 1),
                    child_link: format!("iiwa_link_{}", i + 1),
                    kind: JointKind::Revolute,
                    parent_from_joint: pose_from_xyz_rpy(xyz, rpy),
                    axis: Unit::new_unchecked(Vector3::z()),
                    limits: JointLimits {
                        lower: -lim,
                        upper: lim,
                        velocity: Some(IIWA14_SPEED_LIMITS_DEG_S[i].to_radians()),
                        acceleration: Some(IIWA14_ACCELERATION_LIMITS_RAD_S2[i]),
                    },
                }
            })
            .collect();
        let last_from_tip = pose_from_xyz_rpy(FLANGE_ORIGIN.0, FLANGE_ORIGIN.1);
        let mut capsules = vec![LinkCapsule {
            frame: 0,
            a: Point3::origin(),
            b: Point3::new(0.0, 0.0, JOINT_ORIGINS[0].0[2]),
            radius_m: CAPSULE_RADII_M[0],
        }];
        for i in 0..7 {
            // From joint frame i+1's origin to the next joint's origin in that frame.
            let b = if i + 1 < 7 {
                Point3::from(Vector3::from(JOINT_ORIGINS[i + 1].0))
            } else {
                Point3::from(last_from_tip.translation.vector)
            };
            capsules.push(LinkCapsule {
                frame: i + 1,
                a: Point3::origin(),
                b,
                radius_m: CAPSULE_RADII_M[i + 1],
            });
        }
        ArmModel {
            name: "iiwa14".to_owned(),
            base_frame: "iiwa_link_0".to_owned(),
            tip_frame: "iiwa_link_ee_kuka".to_owned(),
            joints,
            last_from_tip,
            capsules,
        }
    }
}
