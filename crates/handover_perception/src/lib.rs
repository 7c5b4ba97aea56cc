//! Human input for the hand-over: skeleton recordings, reaches, time scaling, two virtual
//! Kinect v2 sensors and their duplex-Kinect fusion (Melchiorre et al., ICINCO 2018, §2, §3.2
//! and §4; Yeung, Kwok and Wang 2013).
//!
//! # Concepts
//! - **Recordings** ([`io`]): KinectReader CSV, skeleton-track CSV and Azure Kinect JSON
//!   readers with file/line errors, and writers for both CSV formats. [`validate`] checks
//!   non-finite values, timestamps and jumps under a [`ValidationPolicy`].
//! - **Placement** ([`placement`]): `world_from_recording`, given or computed by a rule
//!   ([`PersonPlacement`]).
//! - **Reaches** ([`reach`]): segmentation by hand speed; [`hand_point`] gives p_h.
//! - **Time** ([`resample`](mod@resample)): the paper's time scaling of T and 30 Hz resampling.
//! - **Synthetic reaches** ([`minjerk`]): minimum-jerk hand paths on a whole-body skeleton.
//! - **Sensors** ([`virtual_kinect`], [`layout`]): two Kinect v2 models at configurable
//!   poses with noise, occlusion, field of view, left/right confusion and dropped frames.
//! - **Faults** ([`faults`]): reproducible per-sensor fault injection ([`SensorFaults`],
//!   [`FaultInjector`]): blind sensors, outages, frozen frames, outliers, detector jumps,
//!   left/right swap bursts, extra noise, latency and jitter, calibration error.
//! - **Fusion** ([`fusion`]): [`DuplexFusion`], the bone-length-constrained weighted least
//!   squares of Yeung et al., with swap detection and single-sensor fallback.
//! - **Experiment** ([`twin`]): one real stream → two views → fusion → error statistics.
//!
//! # Frames
//! `world` is F_R (robot base on the table top, z up). Sensor frames are Kinect v2 camera
//! space (x to the sensor's left, y up, z away). Poses are named `target_from_source`.
//!
//! # Units
//! SI everywhere (m, s, m/s); times of validity in integer nanoseconds ([`TimeNs`]).
//!
//! # Examples
//! One tick of the simulator's sensing: two virtual Kinects look at a synthetic reach and
//! their views are fused in the world frame.
//! ```
//! use handover_perception::*;
//! use rand::SeedableRng;
//!
//! let reach = SyntheticReach::new(&SyntheticReachConfig::default())?;
//! let layout = SensorLayout::default();
//! let [a, b] = layout.sensors()?;
//! let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(1);
//! let mut fusion = DuplexFusion::new(FusionConfig::default())?;
//! for k in 0..40 {
//!     let now = TimeNs::of_tick(k, KINECT_RATE_HZ);
//!     let truth = reach.skeleton_at(now.as_secs_f64());
//!     let va = a.observe(&truth, &[], &mut rng).map(|s| view_in_world(&s, &a.world_from_sensor));
//!     let vb = b.observe(&truth, &[], &mut rng).map(|s| view_in_world(&s, &b.world_from_sensor));
//!     let fused = fusion.update(va.as_ref(), vb.as_ref(), now);
//!     if let Some((p_h, _joint)) = hand_point(&fused.skeleton, Side::Right) {
//!         assert!((p_h - truth.position(handover_core::BodyJoint::HandRight)).norm() < 0.1);
//!     }
//! }
//! # Ok::<(), PerceptionError>(())
//! ```
#![warn(missing_docs)]

pub mod error;
pub mod faults;
pub mod fusion;
pub mod io;
pub mod layout;
pub mod minjerk;
pub mod placement;
pub mod reach;
pub mod resample;
pub mod twin;
pub mod uncertainty;
pub mod validate;
pub mod virtual_kinect;

pub use error::{PerceptionError, Result};
pub use faults::{CalibrationError, FaultInjector, FaultWindow, JumpWindow, SensorFaults};
pub use fusion::{DuplexFusion, FusedSkeleton, FusionConfig, view_in_world};
pub use handover_core::TimeNs;
pub use io::{
    BodySelection, RecordingFormat, format_kinect_reader_csv, format_skeleton_track_csv,
    parse_azure_kinect_json, parse_kinect_reader_csv, parse_skeleton_track_csv,
    read_azure_kinect_json, read_kinect_reader_csv, read_recording, read_skeleton_track_csv,
    read_track, write_kinect_reader_csv, write_skeleton_track_csv,
};
pub use layout::{
    SensorLayout, SensorPlacement, SensorPoseEntry, SensorPoses, default_layout_toml,
};
pub use minjerk::{MinimumJerk, SyntheticReach, SyntheticReachConfig, two_link_elbow};
pub use placement::{
    PersonPlacement, Placement, TransformSpec, apply_pose, default_placement_toml,
};
pub use reach::{
    Reach, ReachConfig, ReachKind, Side, SpeedProfile, hand_point, hand_speed_profile,
    segment_reaches,
};
pub use resample::{
    KINECT_RATE_HZ, MAX_RESAMPLED_FRAMES, PAPER_TIME_FACTORS, crop, interpolate_at, resample,
    time_scale,
};
pub use twin::{
    ErrorStats, FusionEvaluation, TwinRun, evaluate, fuse_views, fused_track, run_twin,
    simulate_views, truth_at_sensor_rate,
};
pub use uncertainty::{SAFETY_JOINTS, UncertaintyConfig};
pub use validate::{ValidationConfig, ValidationPolicy, ValidationReport, validate_track};
pub use virtual_kinect::{
    KinectModel, KinectNoiseState, VirtualKinect, look_at_pose, swap_left_right, torso_facing,
};
