//! The TOML shape of a pose, shared by the marker layout, the sensor-pose files
//! (`sensors.toml` of `handover sensors`, `--sensor-pose` of `handover render-markers`) and
//! `calib.toml`, so that every crate reads and writes them the same way.

use nalgebra::{Matrix3, Quaternion, Rotation3, Translation3};
use serde::{Deserialize, Serialize};

use crate::{Point3, Pose, UnitQuaternion, Vector3};

/// Largest accepted deviation of a quaternion's norm from 1, and of `rotation_rowmajor` from the
/// quaternion's matrix (element-wise), before a pose table is refused.
pub const ROTATION_TOLERANCE: f64 = 1e-4;

/// A pose as written in TOML: `translation_m` plus exactly one orientation, or
/// `quaternion_wxyz` together with a consistent `rotation_rowmajor` (as `calib.toml` writes it).
///
/// ```toml
/// translation_m = [1.2, -1.5, 1.4]          # position of the source frame's origin in the target frame (m)
/// quaternion_wxyz = [0.5, -0.5, 0.5, -0.5]  # w, x, y, z; normalised on reading (norm within 1e-4 of 1)
/// # or: rotation_rowmajor = [r11, r12, r13, r21, …, r33]
/// # or: roll_pitch_yaw_deg = [r, p, y]     # R = Rz(yaw) Ry(pitch) Rx(roll), angles in degrees
/// # or: look_at_m = [x, y, z]              # sensor poses only: optical axis towards this world point,
/// #                                         # image up towards world +z (Kinect axes x left, y up, z forward)
/// ```
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, Default)]
#[serde(deny_unknown_fields)]
pub struct PoseToml {
    /// Translation (m): the source frame's origin in the target frame.
    pub translation_m: [f64; 3],
    /// Rotation as a unit quaternion, order w, x, y, z.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub quaternion_wxyz: Option<[f64; 4]>,
    /// Rotation matrix, row-major (9 numbers).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub rotation_rowmajor: Option<[f64; 9]>,
    /// Rotation as extrinsic roll, pitch, yaw about x, y, z (deg): `R = Rz(yaw) Ry(pitch) Rx(roll)`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub roll_pitch_yaw_deg: Option<[f64; 3]>,
    /// Look-at target (m, in the target frame); the rotation is then [`crate::math::look_at`] with up = +z.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub look_at_m: Option<[f64; 3]>,
}

impl PoseToml {
    /// The table `calib.toml` writes: translation, quaternion (w ≥ 0) and the row-major matrix.
    pub fn from_pose(pose: &Pose) -> Self {
        let mut q = *pose.rotation.quaternion();
        if q.w < 0.0 {
            q = -q;
        }
        let m = pose.rotation.to_rotation_matrix().into_inner();
        let t = pose.translation.vector;
        Self {
            translation_m: [t.x, t.y, t.z],
            quaternion_wxyz: Some([q.w, q.i, q.j, q.k]),
            rotation_rowmajor: Some([
                m[(0, 0)],
                m[(0, 1)],
                m[(0, 2)],
                m[(1, 0)],
                m[(1, 1)],
                m[(1, 2)],
                m[(2, 0)],
                m[(2, 1)],
                m[(2, 2)],
            ]),
            roll_pitch_yaw_deg: None,
            look_at_m: None,
        }
    }

    /// The pose, after checking that exactly one orientation is given (a quaternion and a
    /// matching matrix count as one), that all numbers are finite and that `translation_m`
    /// and `look_at_m` lie within ±[`crate::input_limits::MAX_ABS_COORDINATE_M`] (100 m).
    ///
    /// # Errors
    /// A message naming the problem (the caller adds the file and table).
    pub fn to_pose(&self) -> Result<Pose, String> {
        let t = Vector3::from(self.translation_m);
        if !t.iter().all(|v| v.is_finite()) {
            return Err("translation_m must be finite".to_owned());
        }
        crate::input_limits::check_coordinates_m("translation_m", &self.translation_m)?;
        if let Some(target) = &self.look_at_m {
            crate::input_limits::check_coordinates_m("look_at_m", target)?;
        }
        let given = usize::from(self.quaternion_wxyz.is_some() || self.rotation_rowmajor.is_some())
            + usize::from(self.roll_pitch_yaw_deg.is_some())
            + usize::from(self.look_at_m.is_some());
        if given != 1 {
            return Err(
                "give exactly one of quaternion_wxyz (optionally with rotation_rowmajor), \
                 rotation_rowmajor, roll_pitch_yaw_deg, look_at_m"
                    .to_owned(),
            );
        }
        let from_matrix = |m: &[f64; 9]| -> Result<UnitQuaternion, String> {
            if !m.iter().all(|v| v.is_finite()) {
                return Err("rotation_rowmajor must be finite".to_owned());
            }
            let mat = Matrix3::from_row_slice(m);
            let orthonormality = (mat.transpose() * mat - Matrix3::identity()).abs().max();
            if orthonormality > ROTATION_TOLERANCE || mat.determinant() < 0.0 {
                return Err(format!(
                    "rotation_rowmajor is not a rotation (‖RᵀR − I‖max = {orthonormality:.2e}, det = {:.4})",
                    mat.determinant()
                ));
            }
            Ok(UnitQuaternion::from_rotation_matrix(
                &Rotation3::from_matrix_unchecked(mat),
            ))
        };
        let rotation = if let Some(q) = self.quaternion_wxyz {
            if !q.iter().all(|v| v.is_finite()) {
                return Err("quaternion_wxyz must be finite".to_owned());
            }
            let quat = Quaternion::new(q[0], q[1], q[2], q[3]);
            let norm = quat.norm();
            if (norm - 1.0).abs() > ROTATION_TOLERANCE {
                return Err(format!(
                    "quaternion_wxyz has norm {norm:.6}, expected 1 (order is w, x, y, z)"
                ));
            }
            let rotation = UnitQuaternion::from_quaternion(quat);
            if let Some(m) = &self.rotation_rowmajor {
                let from_m = from_matrix(m)?;
                let dev = (rotation.to_rotation_matrix().into_inner() - Matrix3::from_row_slice(m))
                    .abs()
                    .max();
                if dev > ROTATION_TOLERANCE || from_m.angle_to(&rotation) > 1e-3 {
                    return Err(format!(
                        "rotation_rowmajor disagrees with quaternion_wxyz (largest element difference {dev:.2e})"
                    ));
                }
            }
            rotation
        } else if let Some(m) = &self.rotation_rowmajor {
            from_matrix(m)?
        } else if let Some([r, p, y]) = self.roll_pitch_yaw_deg {
            if ![r, p, y].iter().all(|v| v.is_finite()) {
                return Err("roll_pitch_yaw_deg must be finite".to_owned());
            }
            UnitQuaternion::from_euler_angles(r.to_radians(), p.to_radians(), y.to_radians())
        } else if let Some(target) = self.look_at_m {
            let eye = Point3::from(t);
            let pose = crate::math::look_at(&eye, &Point3::from(target), &Vector3::z())
                .ok_or_else(|| {
                    "look_at_m must differ from translation_m and not be straight above or below it"
                        .to_owned()
                })?;
            pose.rotation
        } else {
            return Err("no orientation given".to_owned());
        };
        Ok(Pose::from_parts(Translation3::from(t), rotation))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn round_trip_and_consistency_checks() {
        let pose = Pose::new(Vector3::new(1.0, -2.0, 0.5), Vector3::new(0.3, -1.0, 2.5));
        let table = PoseToml::from_pose(&pose);
        let back = table.to_pose().unwrap();
        assert!((back.translation.vector - pose.translation.vector).norm() < 1e-12);
        assert!(back.rotation.angle_to(&pose.rotation) < 1e-9);

        let mut bad = table.clone();
        bad.rotation_rowmajor = Some([1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0]);
        assert!(bad.to_pose().unwrap_err().contains("disagrees"));

        let mut two = table.clone();
        two.roll_pitch_yaw_deg = Some([0.0, 0.0, 0.0]);
        assert!(two.to_pose().is_err());

        let unnormalised = PoseToml {
            quaternion_wxyz: Some([2.0, 0.0, 0.0, 0.0]),
            ..PoseToml::default()
        };
        assert!(unnormalised.to_pose().unwrap_err().contains("norm"));

        let far = PoseToml {
            translation_m: [1e308, 0.0, 0.0],
            quaternion_wxyz: Some([1.0, 0.0, 0.0, 0.0]),
            ..PoseToml::default()
        };
        assert_eq!(
            far.to_pose().unwrap_err(),
            "translation_m: 1e308 m is outside ±100 m (the largest coordinate accepted)"
        );
        let look = PoseToml {
            translation_m: [1.0, 0.0, 0.0],
            look_at_m: Some([0.0, -1e308, 0.0]),
            ..PoseToml::default()
        };
        assert!(look.to_pose().unwrap_err().starts_with("look_at_m: "));
    }

    #[test]
    fn roll_pitch_yaw_is_extrinsic_xyz() {
        let table = PoseToml {
            roll_pitch_yaw_deg: Some([0.0, 0.0, 90.0]),
            ..PoseToml::default()
        };
        let pose = table.to_pose().unwrap();
        let x = pose.rotation * Vector3::x();
        assert!((x - Vector3::y()).norm() < 1e-12);
    }
}
