//! `calib.toml` (written by `handover calibrate`, read by `handover fuse --calib`) and the
//! sensor-pose file of `handover render-markers --sensor-pose`.
//!
//! # `calib.toml`
//! ```toml
//! [sensors.kinect_a.world_from_sensor]
//! translation_m = [1.2, -1.5, 1.4]                 # sensor origin in the world frame (m)
//! quaternion_wxyz = [0.56, -0.21, 0.31, -0.74]     # rotation world_from_sensor, w x y z
//! rotation_rowmajor = [r11, r12, r13, r21, r22, r23, r31, r32, r33]   # the same rotation
//!
//! [sensors.kinect_a.residuals]                     # the CalibReport (informative)
//! frames_total = 30
//! # …
//! ```
//! `world_from_sensor` maps a point measured by the sensor (Kinect camera space: x left, y up,
//! z forward) into the world frame F_R (robot base, z up): `p_world = R p_sensor + t`.
//! A reader needs only `sensors.<name>.world_from_sensor.{translation_m, quaternion_wxyz}`;
//! [`read_calibration`] also checks `rotation_rowmajor` against the quaternion when present and
//! ignores `residuals`.
//!
//! # Sensor-pose file
//! The same table shape, `[sensors.<name>.world_from_sensor]`, with `translation_m` and one of
//! `quaternion_wxyz`, `rotation_rowmajor`, `roll_pitch_yaw_deg` or `look_at_m`
//! (see [`PoseToml`]); so a `calib.toml` is also a valid sensor-pose file.

use std::collections::BTreeMap;
use std::path::Path;

use serde::{Deserialize, Serialize};

use crate::calibrate::{CalibReport, SensorCalibration};
use crate::error::CalibError;
use crate::pose_toml::PoseToml;
use handover_core::Pose;

#[derive(Debug, Serialize)]
struct CalibFileOut<'a> {
    sensors: BTreeMap<&'a str, SensorEntryOut<'a>>,
}

#[derive(Debug, Serialize)]
struct SensorEntryOut<'a> {
    world_from_sensor: PoseToml,
    residuals: &'a CalibReport,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct PoseFileIn {
    sensors: BTreeMap<String, SensorEntryIn>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct SensorEntryIn {
    world_from_sensor: PoseToml,
    #[serde(default)]
    #[allow(dead_code)] // Informative only; accepted so that calib.toml is a valid pose file.
    residuals: Option<toml::Value>,
}

/// The text of a `calib.toml` for the given sensors (see the module docs).
///
/// # Errors
/// [`CalibError::InvalidConfig`] if serialisation fails (a non-finite number in the report).
pub fn calibration_to_toml(
    sensors: &BTreeMap<String, SensorCalibration>,
) -> Result<String, CalibError> {
    let file = CalibFileOut {
        sensors: sensors
            .iter()
            .map(|(name, c)| {
                (
                    name.as_str(),
                    SensorEntryOut {
                        world_from_sensor: PoseToml::from_pose(&c.world_from_sensor),
                        residuals: &c.report,
                    },
                )
            })
            .collect(),
    };
    let body = toml::to_string(&file).map_err(|e| CalibError::InvalidConfig {
        what: "calibration output".to_owned(),
        reason: e.to_string(),
    })?;
    Ok(format!(
        "# Written by `handover calibrate` (handover_calib). world_from_sensor maps sensor points\n\
         # (Kinect camera space: x left, y up, z forward, m) into the world frame F_R\n\
         # (robot base, z up, m): p_world = R p_sensor + translation_m. Quaternion order w, x, y, z.\n\n{body}"
    ))
}

/// Writes `calib.toml` (see the module docs).
///
/// # Errors
/// [`CalibError::Io`] on write failure, [`CalibError::InvalidConfig`] if serialisation fails.
pub fn write_calibration(
    path: &Path,
    sensors: &BTreeMap<String, SensorCalibration>,
) -> Result<(), CalibError> {
    let text = calibration_to_toml(sensors)?;
    std::fs::write(path, text).map_err(|source| CalibError::Io {
        path: path.to_owned(),
        source,
    })
}

/// Parses sensor poses (`[sensors.<name>.world_from_sensor]` tables) from TOML text; `name` is
/// used in error messages.
///
/// Sensor names become file names (`render-markers` writes `<name>_<frame>.ply`), so each is
/// checked by [`handover_core::names::check_file_name`].
///
/// # Errors
/// [`CalibError::Toml`] for syntax, shape or pose errors, a sensor name that is not a plain
/// file name (`../../escaped`), or when no sensor is listed.
pub fn parse_sensor_poses(text: &str, name: &Path) -> Result<BTreeMap<String, Pose>, CalibError> {
    let err = |reason: String| CalibError::Toml {
        path: name.to_owned(),
        reason,
    };
    let file: PoseFileIn = toml::from_str(text).map_err(|e| err(e.to_string()))?;
    if file.sensors.is_empty() {
        return Err(err("no [sensors.<name>.world_from_sensor] table".to_owned()));
    }
    file.sensors
        .into_iter()
        .map(|(sensor, entry)| {
            handover_core::names::check_file_name(&sensor)
                .map_err(|e| err(format!("sensors.{sensor:?}: {e}")))?;
            let pose = entry
                .world_from_sensor
                .to_pose()
                .map_err(|e| err(format!("sensors.{sensor}.world_from_sensor: {e}")))?;
            Ok((sensor, pose))
        })
        .collect()
}

/// Reads a sensor-pose file (see the module docs).
///
/// # Errors
/// [`CalibError::Io`] or [`CalibError::Toml`].
pub fn read_sensor_poses(path: &Path) -> Result<BTreeMap<String, Pose>, CalibError> {
    let text = std::fs::read_to_string(path).map_err(|source| CalibError::Io {
        path: path.to_owned(),
        source,
    })?;
    parse_sensor_poses(&text, path)
}

/// Reads `calib.toml`: each sensor's `world_from_sensor`, by sensor name.
///
/// # Errors
/// [`CalibError::Io`] or [`CalibError::Toml`] (including a quaternion of wrong norm or a
/// `rotation_rowmajor` that disagrees with it).
///
/// # Examples
/// ```
/// let dir = std::env::temp_dir().join(format!("handover_calib_doc_{}", std::process::id()));
/// std::fs::create_dir_all(&dir).unwrap();
/// let path = dir.join("calib.toml");
/// std::fs::write(&path, "[sensors.a.world_from_sensor]\ntranslation_m = [1.0, 2.0, 3.0]\nquaternion_wxyz = [1.0, 0.0, 0.0, 0.0]\n").unwrap();
/// let poses = handover_calib::read_calibration(&path).unwrap();
/// assert_eq!(poses["a"].translation.vector.z, 3.0);
/// ```
pub fn read_calibration(path: &Path) -> Result<BTreeMap<String, Pose>, CalibError> {
    read_sensor_poses(path)
}
