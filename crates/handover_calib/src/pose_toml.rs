//! The TOML shape of a pose: [`handover_core::pose_toml`], re-exported here because the
//! marker layout, the sensor-pose file and `calib.toml` of this crate are written in it.

pub use handover_core::pose_toml::{PoseToml, ROTATION_TOLERANCE};
