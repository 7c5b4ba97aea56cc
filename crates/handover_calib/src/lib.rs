//! Workspace calibration: the common frame F_R from three spherical markers in depth-sensor
//! point clouds (Melchiorre et al., ICINCO 2018, §4.1).
//!
//! # Concepts
//! - **Frames.** `world` is F_R, the robot base frame (z up, right-handed); the table top is the
//!   plane z = 0 in the default scene. Each depth sensor measures in its own frame, Kinect camera
//!   space (x left, y up, z forward). The jig frame F_M is built from the three sphere centers
//!   (origin at marker 1, x towards marker 2, z up for a counter-clockwise layout; see
//!   [`layout`]) and sits at the layout's `world_from_marker_frame`. Calibration estimates
//!   `world_from_sensor = world_from_marker_frame · (sensor_from_marker_frame)⁻¹`.
//! - **Pipeline.** [`read_ply`] → [`detect_marker_candidates`] (crop, RANSAC table plane, voxel
//!   clustering, RANSAC sphere with a radius window, fixed-radius Gauss–Newton refit weighted by
//!   the Fankhauser σ per point with the center height above the table as a prior, outlier
//!   rejection, then a refit of each candidate as the whole marker, sphere and cone) →
//!   identification by the scalene triangle's side lengths, with a guided search for one missed
//!   marker → averaging over frames → [`kabsch`] and a joint refit of the jig pose on all
//!   markers' sphere and cone points → [`SensorCalibration`] with a [`CalibReport`] (fit RMS,
//!   points, side errors, Monte-Carlo pose uncertainty of the joint refit).
//!   [`calibrate_sensor`] does all of it.
//! - **Accuracy from one frame** (issue 5; table in `BENCHMARKS.md`). At 1.5–2.5 m a 10 mm
//!   sphere shows only a few points (counts in `BENCHMARKS.md`), so four choices carry the one-frame accuracy: the default
//!   jig is large (sides 0.80 / 0.64 / 0.72 m: the rotation error falls roughly as 1 / side,
//!   see `default_layout.toml` for the measured comparison); the known cone height pins each
//!   center's height above the (well measured) table plane, which removes a cap's weakest
//!   direction and lets two points locate a sphere; the cone under each sphere (several times the
//!   sphere's points) pins the center sideways, where a small cap is weakest, and finds a marker whose sphere
//!   shows one point; and the joint refit uses the exact triangle, so one poorly seen marker
//!   does not tilt the frame. A frame in which a marker cannot be found is refused
//!   (`MarkerMissing`), and so is a result whose own 95 % workspace error exceeds 10 mm
//!   (`UncertaintyTooLarge`).
//! - **What cannot be told apart.** The three spheres are alike and known only by their
//!   distances. With one marker absent, an object that looks like a marker (isolated, as thin as
//!   the cone, its top within the height gate, 15 mm, of the sphere centers) where the missing
//!   marker, or its mirror image through the midpoint of the other two, would stand is taken
//!   for it; at the mirror image that turns the pose by 180°. Box corners, edges and walls are
//!   rejected (isolation), and so are posts whose top is clearly above or below the spheres
//!   (`tests/false_markers.rs`). Keep the jig's three spheres on it and the spots around it clear.
//! - **Synthetic data.** [`render_marker_cloud`] ray-casts the table, the cones with their spheres
//!   and clutter with Kinect v2 intrinsics and the Fankhauser noise model ([`render`]).
//! - **Files.** PLY clouds ([`cloud`]), the layout TOML ([`default_layout_toml`]), `calib.toml`
//!   and the sensor-pose file ([`calib_file`]): `sensors.<name>.world_from_sensor.{translation_m,
//!   quaternion_wxyz, rotation_rowmajor}` plus `sensors.<name>.residuals`.
//!
//! # Units
//! All SI (metres, radians) unless a name says otherwise (`_deg`, `_px`).
//!
//! # Example: what a simulator does at start-up
//! ```
//! use handover_calib::*;
//! use handover_core::{Point3, Vector3};
//! use rand::SeedableRng;
//! let layout = MarkerLayout::from_toml_str(default_layout_toml()).unwrap();
//! let truth = look_at(&Point3::new(-0.7, 0.6, 1.1), &Point3::new(0.45, -0.1, 0.1), &Vector3::z()).unwrap();
//! let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(1);
//! let cloud = render_marker_cloud(&layout, &truth, &RenderParams::default(), &mut rng);
//! let calib = calibrate_sensor(&layout, &[cloud], &CalibParams::default()).unwrap();
//! assert!(calib.world_from_sensor.rotation.angle_to(&truth.rotation).to_degrees() < 1.0);
//! ```
#![warn(missing_docs)]

pub mod calib_file;
pub mod calibrate;
pub mod cloud;
pub mod defaults;
pub mod detect;
mod error;
pub mod geometry;
pub mod layout;
pub mod pose_toml;
pub mod render;
mod stats;

pub use calib_file::{
    calibration_to_toml, parse_sensor_poses, read_calibration, read_sensor_poses, write_calibration,
};
pub use calibrate::{
    CalibParams, CalibReport, MAX_GUIDED_SEARCH_RADIUS_M, MarkerReport, SensorCalibration,
    calibrate_sensor,
};
pub use cloud::{PlyEncoding, PointCloud, read_ply, read_ply_from, write_ply, write_ply_to};
pub use defaults::fankhauser_axial_sigma_m;
pub use detect::{
    Detection, DetectionParams, HeightPrior, SphereFit, detect_marker_candidates,
    refit_fixed_radius,
};
pub use error::CalibError;
pub use geometry::{RigidFit, frame_from_three_points, kabsch, look_at, max_displacement_near};
pub use layout::{ConeGeometry, MarkerDistances, MarkerLayout, default_layout_toml};
pub use pose_toml::PoseToml;
pub use render::{
    BoxParams, CylinderParams, DepthIntrinsics, NoiseParams, RenderParams, SceneParams,
    TableParams, render_frames, render_frames_iter, render_marker_cloud,
};
