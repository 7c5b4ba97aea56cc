//! The two-sensor layout (TOML-configurable, with an embedded default) and the sensor-pose
//! file written next to the views (`sensors.toml`, the layout of a calibration file).
//!
//! # Default layout ([`default_layout_toml`])
//! World = F_R, the robot base on the table top, z up. The person's shoulder center is at
//! (1.3, 0, 0.60) m, facing −x. Sensor A at (−0.3, 1.2, 1.2) m and sensor B at
//! (−0.3, −1.2, 1.2) m, both looking at the hand-over zone (0.9, 0, 0.4) m: on the robot's
//! side of the table, as in the paper's Figure 1, about 1.9 m from the person, so the arm
//! reaching over the table can pass behind the robot's links from one sensor but rarely
//! from both. It is the one default layout: the default scenario (`handover run`) senses
//! with it, `handover sensors` uses it without `--layout`, and
//! `handover config print-default sensor-layout` prints this file.
//! [`SensorLayout::narrow`] is the earlier default (0.8 m to the side at 0.9 m height).
//!
//! # Sensor-pose file
//! The layout of `calib.toml` written by `handover calibrate`, so either file can be given to
//! `handover fuse --calib` (the residual tables of a `calib.toml` are kept and ignored):
//! ```toml
//! [sensors.sensor_a.world_from_sensor]
//! translation_m = [x, y, z]
//! quaternion_wxyz = [w, x, y, z]
//! rotation_rowmajor = [r00, r01, r02, r10, r11, r12, r20, r21, r22]  # informative
//! ```

use std::collections::BTreeMap;

use handover_core::{Point3, Pose, PoseToml};

use crate::error::{Result, config_err};
use crate::placement::PersonPlacement;
use crate::virtual_kinect::{KinectModel, VirtualKinect, look_at_pose};

/// The embedded default layout (TOML), also printed by `handover config print-default`.
pub fn default_layout_toml() -> &'static str {
    include_str!("default_layout.toml")
}

/// A sensor placed by its position and the point it looks at (world z up).
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SensorPlacement {
    /// Sensor origin in the world (m).
    pub position_m: [f64; 3],
    /// The point on the optical axis (m).
    pub look_at_m: [f64; 3],
}

impl SensorPlacement {
    /// `world_from_sensor` (Kinect camera space).
    ///
    /// # Errors
    /// As [`look_at_pose`].
    pub fn world_from_sensor(&self) -> Result<Pose> {
        look_at_pose(
            &Point3::from(self.position_m),
            &Point3::from(self.look_at_m),
        )
    }
}

/// Two virtual Kinects and the person's default placement.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SensorLayout {
    /// Sensor rate (Hz). Default 30.
    pub rate_hz: f64,
    /// Where a recording goes when no explicit placement is given.
    pub person: PersonPlacement,
    /// Sensor A.
    pub sensor_a: SensorPlacement,
    /// Sensor B.
    pub sensor_b: SensorPlacement,
    /// The Kinect model of both sensors.
    #[serde(default)]
    pub kinect: KinectModel,
}

impl Default for SensorLayout {
    fn default() -> Self {
        // The embedded file is checked by a test; fall back to the same values in code.
        Self::from_toml_str(default_layout_toml()).unwrap_or(Self {
            rate_hz: 30.0,
            person: PersonPlacement::default(),
            sensor_a: SensorPlacement {
                position_m: [-0.3, 1.2, 1.2],
                look_at_m: [0.9, 0.0, 0.4],
            },
            sensor_b: SensorPlacement {
                position_m: [-0.3, -1.2, 1.2],
                look_at_m: [0.9, 0.0, 0.4],
            },
            kinect: KinectModel::default(),
        })
    }
}

impl SensorLayout {
    /// The earlier default layout, kept for comparisons (the occlusion example): the default
    /// with both sensors 0.5 m behind the robot base, 0.8 m to either side and 0.9 m above
    /// the table top, looking at the person's chest (1.3, 0, 0.2) m, about 2.1 m away.
    pub fn narrow() -> Self {
        Self {
            sensor_a: SensorPlacement {
                position_m: [-0.5, 0.8, 0.9],
                look_at_m: [1.3, 0.0, 0.2],
            },
            sensor_b: SensorPlacement {
                position_m: [-0.5, -0.8, 0.9],
                look_at_m: [1.3, 0.0, 0.2],
            },
            ..Self::default()
        }
    }

    /// Parses and validates a layout.
    ///
    /// # Errors
    /// [`crate::PerceptionError::Config`] for TOML errors, unknown keys or invalid values.
    pub fn from_toml_str(text: &str) -> Result<Self> {
        let l: Self =
            toml::from_str(text).map_err(|e| config_err(format!("sensor layout: {e}")))?;
        l.validate()?;
        Ok(l)
    }

    /// Checks every value.
    ///
    /// # Errors
    /// [`crate::PerceptionError::Config`].
    pub fn validate(&self) -> Result<()> {
        // Every number finite and inside its range (`handover_core::bounds`, keys under
        // `sensors.`), named as in the layout file.
        handover_core::bounds::check_all(self, "sensors", "")
            .map_err(|e| config_err(e.to_string()))?;
        if !(self.rate_hz.is_finite() && self.rate_hz > 0.0) {
            return Err(config_err(format!(
                "rate_hz must be > 0, got {}",
                self.rate_hz
            )));
        }
        self.kinect.validate()?;
        for (name, p) in [("sensor_a", &self.sensor_a), ("sensor_b", &self.sensor_b)] {
            p.world_from_sensor().map_err(|e| match e {
                crate::PerceptionError::Config { reason } => {
                    config_err(format!("{name}: {reason}"))
                }
                other => other,
            })?;
        }
        Ok(())
    }

    /// The layout as TOML.
    pub fn to_toml_string(&self) -> String {
        toml::to_string(self).unwrap_or_default()
    }

    /// The two sensors, named `sensor_a` and `sensor_b`.
    ///
    /// # Errors
    /// As [`SensorLayout::validate`].
    pub fn sensors(&self) -> Result<[VirtualKinect; 2]> {
        Ok([
            VirtualKinect::new("sensor_a", self.sensor_a.world_from_sensor()?, self.kinect)?,
            VirtualKinect::new("sensor_b", self.sensor_b.world_from_sensor()?, self.kinect)?,
        ])
    }
}

/// One sensor of a sensor-pose file: `[sensors.<name>.world_from_sensor]`, and the
/// calibration residuals when the file is a `calib.toml` (kept, not interpreted here).
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SensorPoseEntry {
    /// The pose of the sensor (Kinect camera space) in the world.
    pub world_from_sensor: PoseToml,
    /// Residuals written by `handover calibrate` (absent in `sensors.toml`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub residuals: Option<toml::Table>,
}

/// Poses of named sensors: `sensors.toml` written by `handover sensors`, or a `calib.toml`
/// written by `handover calibrate` (the same layout):
/// ```toml
/// [sensors.sensor_a.world_from_sensor]
/// translation_m = [-0.5, 0.8, 0.9]
/// quaternion_wxyz = [0.48, 0.69, 0.45, 0.31]
/// rotation_rowmajor = [0.41, 0.31, 0.86, 0.91, -0.14, -0.38, 0.0, 0.94, -0.33]
/// ```
#[derive(Debug, Clone, PartialEq, Default, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SensorPoses {
    /// Sensor name → pose, in name order.
    pub sensors: BTreeMap<String, SensorPoseEntry>,
}

impl SensorPoses {
    /// Adds `name` with `world_from_sensor`, including the rotation matrix.
    pub fn insert(&mut self, name: &str, world_from_sensor: &Pose) {
        self.sensors.insert(
            name.to_string(),
            SensorPoseEntry {
                world_from_sensor: PoseToml::from_pose(world_from_sensor),
                residuals: None,
            },
        );
    }

    /// The pose of `name`.
    ///
    /// # Errors
    /// [`crate::PerceptionError::Config`] if the sensor is missing or its transform invalid.
    pub fn pose(&self, name: &str) -> Result<Pose> {
        self.sensors
            .get(name)
            .ok_or_else(|| config_err(format!("no sensor '{name}' in the sensor-pose file")))
            .and_then(|e| {
                e.world_from_sensor
                    .to_pose()
                    .map_err(|err| config_err(format!("sensor '{name}': {err}")))
            })
    }

    /// Parses a sensor-pose file.
    ///
    /// # Errors
    /// [`crate::PerceptionError::Config`] for TOML errors, unknown keys, or a sensor name
    /// that is not a plain file name ([`handover_core::names::check_file_name`]).
    pub fn from_toml_str(text: &str) -> Result<Self> {
        let p: Self = toml::from_str(text).map_err(|e| config_err(format!("sensor poses: {e}")))?;
        for name in p.sensors.keys() {
            handover_core::names::check_file_name(name)
                .map_err(|e| config_err(format!("sensor poses: sensors.{name:?}: {e}")))?;
            p.pose(name)?;
        }
        Ok(p)
    }

    /// The file text.
    pub fn to_toml_string(&self) -> String {
        toml::to_string(self).unwrap_or_default()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;

    #[test]
    fn default_layout_parses_and_round_trips() {
        let l = SensorLayout::from_toml_str(default_layout_toml()).unwrap();
        assert_eq!(l, SensorLayout::default());
        assert_eq!(SensorLayout::from_toml_str(&l.to_toml_string()).unwrap(), l);
        let [a, b] = l.sensors().unwrap();
        // Both on the robot's side (x < 0), looking toward +x, across the table, at the
        // point of the layout.
        for (s, placement) in [(&a, &l.sensor_a), (&b, &l.sensor_b)] {
            assert!(s.position_in_world().x < 0.0);
            let axis = s.world_from_sensor.rotation * nalgebra::Vector3::z();
            assert!(axis.x > 0.5, "{axis:?}");
            assert!(axis.y * s.position_in_world().y < 0.0, "{axis:?}");
            let to_target = (Point3::from(placement.look_at_m) - s.position_in_world()).normalize();
            assert_relative_eq!(axis, to_target, epsilon = 1e-9);
        }
        assert!(
            SensorLayout::from_toml_str(&format!("{}\nfoo = 1\n", default_layout_toml())).is_err()
        );
        let mut poses = SensorPoses::default();
        poses.insert("sensor_a", &a.world_from_sensor);
        poses.insert("sensor_b", &b.world_from_sensor);
        let back = SensorPoses::from_toml_str(&poses.to_toml_string()).unwrap();
        let p = Point3::new(0.3, -0.2, 1.0);
        assert_relative_eq!(
            back.pose("sensor_b").unwrap() * p,
            b.world_from_sensor * p,
            epsilon = 1e-12
        );
        assert!(back.pose("sensor_c").is_err());
    }
}
