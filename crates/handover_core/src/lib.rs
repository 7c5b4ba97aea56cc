//! Shared vocabulary of the handover workspace.
//!
//! # Concepts
//! - **Frames.** `world` is the common frame F_R of the paper (Melchiorre et al. 2018, §4.1):
//!   origin at the robot base, z up, right-handed, built at start-up from three spherical
//!   markers. A pose is stored as [`Pose`] (an `Isometry3<f64>`) and named
//!   `target_from_source`: it maps coordinates in `source` into `target`, and it is the pose
//!   of `source` in `target` (`world_from_sensor_a`, `base_from_tip`).
//! - **Units.** SI everywhere: metres, radians, seconds, m/s, rad/s. Names of config keys,
//!   flags and message fields carry the unit (`max_tcp_speed_m_s`).
//! - **Time.** Data carry an integer time of validity in nanoseconds ([`TimeNs`]); the
//!   simulator counts ticks at [`TICK_RATE_HZ`] and derives time as `tick × dt`.
//! - **Body.** The 25-joint Kinect v2 skeleton ([`BodyJoint`], [`Skeleton`], [`SkeletonTrack`]).
//! - **Geometry.** Exact segment–segment closest points and capsule distances ([`geometry`]).
//! - **Pose files.** [`PoseToml`], the TOML shape of a pose (translation plus one rotation)
//!   used by every configuration and calibration file.
//! - **Workspace.** [`Workspace`]: V_OS, the meeting spheres V_MP, R_H and the table, validated
//!   once; [`Side`], the body side that reaches.
//! - **Input checks.** [`names::check_file_name`] for every name that becomes a file name;
//!   [`input_limits`] for the bounds readers apply to coordinates and times.
//! - **Fuzzing.** [`fuzz`]: the seeded mutational fuzzer of the readers' `tests/fuzz_*.rs`.
//! - **Messages.** What one tick produces ([`messages`]): controller status and the tick record
//!   that reports, plots and replays read.
#![warn(missing_docs)]

pub mod body;
pub mod body_capsules;
pub mod bounds;
pub mod fuzz;
pub mod geometry;
pub mod input_limits;
pub mod math;
pub mod messages;
pub mod names;
pub mod pose_toml;
pub mod time;
pub mod workspace;

pub use body::{BodyJoint, KINECT_V2_BONES, Skeleton, SkeletonTrack, TrackingState};
pub use body_capsules::{BodyPart, body_capsules, body_part_sigmas};
pub use geometry::{Capsule, ClosestPoints, Segment};
pub use math::{Point3, Pose, Twist, UnitQuaternion, Vector3};
pub use messages::{ControlStatus, FusionStatus, HandOverPhase, TickRecord};
pub use pose_toml::PoseToml;
pub use time::{TICK_RATE_HZ, TimeNs};
pub use workspace::{
    DEFAULT_MEETING_POINTS_M, DEFAULT_MEETING_SPHERE_RADIUS_M, Side, Sphere, Table, Workspace,
    WorkspaceError,
};
