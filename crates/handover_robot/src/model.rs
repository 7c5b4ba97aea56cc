//! The constant description of a serial arm ([`ArmModel`]) and its per-thread scratch
//! memory ([`ArmData`]), following Pinocchio's Model/Data split: algorithms never mutate
//! the model, and every per-call result lives in preallocated data, so nothing allocates
//! per call.
//!
//! # Frames
//! - `base`: the arm's base frame (the paper puts it at F_R, so `world = base` by default).
//! - joint frame `i` (1-based, i = 1..=n): the child frame of moving joint `i` after its
//!   motion, i.e. `base_from_joint[i-1] = base_from_joint[i-2] · parent_from_joint_i · M_i(q_i)`
//!   where `M_i` is a rotation about (revolute) or a translation along (prismatic) the
//!   joint axis, expressed in the joint frame. Fixed joints are folded into the next
//!   `parent_from_joint` (or into `last_from_tip`).
//! - `tip`: the chosen tip frame (the flange for the built-in iiwa), rigidly attached to
//!   joint frame n through `last_from_tip`.
//!
//! All quantities SI (m, rad, s).

use handover_core::{Capsule, Point3, Pose, Vector3};
use nalgebra::{Matrix3xX, Matrix6xX, Unit};

/// Kind of a moving joint.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum JointKind {
    /// Rotation about the axis (rad). URDF `revolute` and `continuous`.
    Revolute,
    /// Translation along the axis (m). URDF `prismatic`.
    Prismatic,
}

/// Limits of one joint, in its own unit (rad or m).
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct JointLimits {
    /// Lower position limit (rad or m); `-inf` for a continuous joint.
    pub lower: f64,
    /// Upper position limit (rad or m); `+inf` for a continuous joint.
    pub upper: f64,
    /// Speed limit (rad/s or m/s), `None` when the source gave none (or zero): such an arm
    /// must be given a limit before it is controlled, it is never treated as immobile.
    pub velocity: Option<f64>,
    /// Acceleration limit (rad/s² or m/s²), `None` when unknown.
    pub acceleration: Option<f64>,
}

impl JointLimits {
    /// True if `q` lies within `[lower, upper]`.
    pub fn contains(&self, q: f64) -> bool {
        q >= self.lower && q <= self.upper
    }
}

/// One moving joint.
#[derive(Debug, Clone, PartialEq)]
pub struct JointModel {
    /// Joint name (from the URDF, or `iiwa_joint_1` … for the built-in model).
    pub name: String,
    /// Name of the link it moves (its child link).
    pub child_link: String,
    /// Revolute or prismatic.
    pub kind: JointKind,
    /// Pose of this joint's frame (at q = 0) in the previous joint frame (or the base).
    pub parent_from_joint: Pose,
    /// Unit axis in the joint frame.
    pub axis: Unit<Vector3>,
    /// Position, speed and acceleration limits.
    pub limits: JointLimits,
}

/// A collision capsule rigidly attached to a link, for distance queries.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LinkCapsule {
    /// The frame it is attached to: 0 = base, i = joint frame i (1..=n).
    pub frame: usize,
    /// Start of the axis, in that frame (m).
    pub a: Point3,
    /// End of the axis, in that frame (m).
    pub b: Point3,
    /// Radius (m).
    pub radius_m: f64,
}

/// Constant description of a serial arm: joints, tip, limits, collision capsules.
#[derive(Debug, Clone, PartialEq)]
pub struct ArmModel {
    /// A short name (`iiwa14`, or the URDF robot name).
    pub name: String,
    /// Name of the base frame.
    pub base_frame: String,
    /// Name of the tip frame.
    pub tip_frame: String,
    /// The moving joints from base to tip.
    pub joints: Vec<JointModel>,
    /// Pose of the tip in the last joint frame (fixed joints folded in).
    pub last_from_tip: Pose,
    /// Collision capsules, one or more per link.
    pub capsules: Vec<LinkCapsule>,
}

impl ArmModel {
    /// Number of moving joints (degrees of freedom).
    pub fn dof(&self) -> usize {
        self.joints.len()
    }

    /// Fresh scratch data sized for this model.
    pub fn new_data(&self) -> ArmData {
        ArmData::new(self)
    }

    /// Lower position limits.
    pub fn lower_limits(&self) -> impl Iterator<Item = f64> + '_ {
        self.joints.iter().map(|j| j.limits.lower)
    }

    /// Upper position limits.
    pub fn upper_limits(&self) -> impl Iterator<Item = f64> + '_ {
        self.joints.iter().map(|j| j.limits.upper)
    }

    /// Names of joints that have no usable speed limit (missing or zero in the source).
    pub fn joints_without_velocity_limit(&self) -> Vec<&str> {
        self.joints
            .iter()
            .filter(|j| j.limits.velocity.is_none())
            .map(|j| j.name.as_str())
            .collect()
    }
}

/// Scratch memory and results for one [`ArmModel`]; one per thread, reused every tick.
///
/// Filled by [`crate::forward_kinematics`]; the Jacobian functions read it.
#[derive(Debug, Clone)]
pub struct ArmData {
    /// `base_from_joint[i]`: pose of joint frame i+1 in the base, after the motion.
    pub base_from_joint: Vec<Pose>,
    /// Pose of the tip in the base.
    pub base_from_tip: Pose,
    /// Joint axes in base coordinates (unit; for prismatic joints, the translation axis).
    pub axes_in_base: Vec<Vector3>,
    /// Joint-frame origins in base coordinates.
    pub origins_in_base: Vec<Point3>,
    /// Geometric Jacobian of the tip, 6 × n, rows `[linear; angular]`, origin at the tip,
    /// axes of the base (Pinocchio's `LOCAL_WORLD_ALIGNED`). Filled by
    /// [`crate::jacobian_at_tip`].
    pub jacobian_tip: Matrix6xX<f64>,
    /// Scratch 3 × n positional Jacobian of a point (see [`crate::point_jacobian`]).
    pub jacobian_point: Matrix3xX<f64>,
    /// The model's capsules in base coordinates, updated by [`crate::update_capsules`].
    pub capsules_in_base: Vec<Capsule>,
}

impl ArmData {
    /// Scratch data sized for `model`.
    pub fn new(model: &ArmModel) -> Self {
        let n = model.dof();
        Self {
            base_from_joint: vec![Pose::identity(); n],
            base_from_tip: Pose::identity(),
            axes_in_base: vec![Vector3::z(); n],
            origins_in_base: vec![Point3::origin(); n],
            jacobian_tip: Matrix6xX::zeros(n),
            jacobian_point: Matrix3xX::zeros(n),
            capsules_in_base: model
                .capsules
                .iter()
                .map(|c| Capsule::new(c.a, c.b, c.radius_m))
                .collect(),
        }
    }

    /// Pose of frame `frame` (0 = base, i = joint frame i) in the base, as left by the last
    /// [`crate::forward_kinematics`].
    ///
    /// # Panics
    /// If `frame > dof`.
    pub fn base_from_frame(&self, frame: usize) -> Pose {
        if frame == 0 {
            Pose::identity()
        } else {
            self.base_from_joint[frame - 1]
        }
    }
}
