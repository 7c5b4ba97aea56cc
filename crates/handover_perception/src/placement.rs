//! Placing a recording in the workspace: the rigid transform `world_from_recording`.
//!
//! The transform also absorbs each source's axis conventions (Kinect's x-left camera space,
//! the y-down optical frames of the IIT and Azure data). It is either given by the user
//! ([`Placement`], TOML) or computed by a documented rule from the track itself
//! ([`PersonPlacement::placement_for`]: the person upright, facing the robot, at a chosen
//! spot).
//!
//! # TOML
//! ```toml
//! [world_from_recording]
//! translation_m = [1.3, 0.0, 0.6]
//! roll_pitch_yaw_deg = [90.0, 0.0, -90.0]   # or: quaternion_wxyz = [w, x, y, z]
//! ```

use handover_core::{BodyJoint, Point3, Pose, SkeletonTrack, UnitQuaternion, Vector3};
use nalgebra::{Matrix3, Rotation3, Translation3};

use crate::error::{Result, config_err};

/// A rigid transform as written in configuration files: a translation in metres and a
/// rotation given either as roll/pitch/yaw in degrees or as a unit quaternion (w, x, y, z).
///
/// Roll/pitch/yaw are the extrinsic x-y-z angles of nalgebra's
/// `UnitQuaternion::from_euler_angles`: `R = Rz(yaw) · Ry(pitch) · Rx(roll)`.
/// Exactly one of the two rotation keys must be given.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TransformSpec {
    /// Translation (m): the origin of the source frame in the target frame.
    pub translation_m: [f64; 3],
    /// Rotation as roll, pitch, yaw (deg).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub roll_pitch_yaw_deg: Option<[f64; 3]>,
    /// Rotation as a quaternion `[w, x, y, z]` (normalised on load; must not be zero).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub quaternion_wxyz: Option<[f64; 4]>,
}

impl TransformSpec {
    /// The spec of `pose`, with the rotation as a quaternion `[w, x, y, z]`.
    pub fn from_pose(pose: &Pose) -> Self {
        let q = pose.rotation;
        let t = pose.translation.vector;
        Self {
            translation_m: [t.x, t.y, t.z],
            roll_pitch_yaw_deg: None,
            quaternion_wxyz: Some([q.w, q.i, q.j, q.k]),
        }
    }

    /// The pose, after checking that exactly one rotation is given and all numbers are finite.
    ///
    /// # Errors
    /// [`crate::PerceptionError::Config`] otherwise.
    pub fn to_pose(&self) -> Result<Pose> {
        if self.translation_m.iter().any(|v| !v.is_finite()) {
            return Err(config_err(format!(
                "translation_m {:?} is not finite",
                self.translation_m
            )));
        }
        let rotation = match (self.roll_pitch_yaw_deg, self.quaternion_wxyz) {
            (Some(rpy), None) => {
                if rpy.iter().any(|v| !v.is_finite()) {
                    return Err(config_err(format!(
                        "roll_pitch_yaw_deg {rpy:?} is not finite"
                    )));
                }
                UnitQuaternion::from_euler_angles(
                    rpy[0].to_radians(),
                    rpy[1].to_radians(),
                    rpy[2].to_radians(),
                )
            }
            (None, Some([w, x, y, z])) => {
                let q = nalgebra::Quaternion::new(w, x, y, z);
                let n = q.norm();
                if !(n.is_finite() && n > 1e-9) {
                    return Err(config_err(format!(
                        "quaternion_wxyz {:?} is zero or not finite",
                        [w, x, y, z]
                    )));
                }
                UnitQuaternion::from_quaternion(q)
            }
            (Some(_), Some(_)) => {
                return Err(config_err(
                    "give either roll_pitch_yaw_deg or quaternion_wxyz, not both",
                ));
            }
            (None, None) => {
                return Err(config_err(
                    "a rotation is missing: give roll_pitch_yaw_deg or quaternion_wxyz",
                ));
            }
        };
        let t = self.translation_m;
        Ok(Pose::from_parts(
            Translation3::new(t[0], t[1], t[2]),
            rotation,
        ))
    }
}

/// Where a recording sits in the world: `world_from_recording`.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Placement {
    /// Maps recording coordinates into the world frame (the robot base frame F_R, z up).
    pub world_from_recording: TransformSpec,
}

impl Placement {
    /// A placement from a pose.
    pub fn from_pose(world_from_recording: &Pose) -> Self {
        Self {
            world_from_recording: TransformSpec::from_pose(world_from_recording),
        }
    }

    /// Parses a placement TOML file's text.
    ///
    /// # Errors
    /// [`crate::PerceptionError::Config`] for TOML errors, unknown keys or an invalid rotation.
    pub fn from_toml_str(text: &str) -> Result<Self> {
        let p: Self = toml::from_str(text).map_err(|e| config_err(format!("placement: {e}")))?;
        p.world_from_recording.to_pose()?;
        Ok(p)
    }

    /// The placement as TOML text.
    pub fn to_toml_string(&self) -> String {
        toml::to_string(self).unwrap_or_default()
    }

    /// The transform.
    ///
    /// # Errors
    /// As [`TransformSpec::to_pose`].
    pub fn pose(&self) -> Result<Pose> {
        self.world_from_recording.to_pose()
    }

    /// `track` with every frame mapped into the world frame (states unchanged); the
    /// metadata gets `frame: world …` and the original frame as `recording_frame`.
    ///
    /// # Errors
    /// As [`TransformSpec::to_pose`].
    pub fn apply(&self, track: &SkeletonTrack) -> Result<SkeletonTrack> {
        let world_from_recording = self.pose()?;
        Ok(apply_pose(track, &world_from_recording))
    }
}

/// `track` mapped by `world_from_recording` (see [`Placement::apply`]).
pub fn apply_pose(track: &SkeletonTrack, world_from_recording: &Pose) -> SkeletonTrack {
    let mut metadata: Vec<(String, String)> = Vec::with_capacity(track.metadata.len() + 1);
    for (k, v) in &track.metadata {
        if k == "frame" {
            metadata.push(("recording_frame".into(), v.clone()));
        } else {
            metadata.push((k.clone(), v.clone()));
        }
    }
    metadata.push((
        "frame".into(),
        "world (robot base frame F_R): z up, metres".into(),
    ));
    SkeletonTrack {
        name: track.name.clone(),
        metadata,
        frames: track
            .frames
            .iter()
            .map(|f| f.transformed(world_from_recording))
            .collect(),
    }
}

/// The embedded example placement (identity: for a track already in the world frame).
pub fn default_placement_toml() -> &'static str {
    include_str!("default_placement.toml")
}

/// A rule that places any recording: the person upright (world z up), facing the robot
/// (looking along −x, so their right hand is on +y), with the shoulder center at
/// (`position_m[0]`, `position_m[1]`, `shoulder_height_m`).
///
/// # Rule ([`PersonPlacement::placement_for`])
/// From the track, averaged over every frame where the joints are usable:
/// `up = SpineShoulder − SpineBase` (fallbacks: Neck for SpineShoulder, the hip center or
/// SpineMid for SpineBase), `right = ShoulderRight − ShoulderLeft` (fallback: the hips),
/// orthogonalised against `up`; `forward = up × right`. The rotation maps (right, up,
/// forward) to (+y, +z, −x). The translation brings the mean shoulder center (SpineShoulder,
/// or the midpoint of the shoulders) to the chosen spot. Only a rigid transform is applied:
/// the motion itself is never edited.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PersonPlacement {
    /// Horizontal position (m) of the person's shoulder center in the world (x, y).
    /// Default (1.3, 0.0): 1.3 m in front of the robot base, across the table.
    pub position_m: [f64; 2],
    /// Height (m) of the shoulder center above the world origin (the table top, where the
    /// robot base stands). Default 0.60: a 1.45 m shoulder height above a 0.85 m table.
    pub shoulder_height_m: f64,
}

impl Default for PersonPlacement {
    fn default() -> Self {
        Self {
            position_m: [1.3, 0.0],
            shoulder_height_m: 0.60,
        }
    }
}

impl PersonPlacement {
    /// The placement of `track` by the rule in the type's docs.
    ///
    /// # Errors
    /// [`crate::PerceptionError::Config`] if the track never shows the joints the rule needs.
    pub fn placement_for(&self, track: &SkeletonTrack) -> Result<Placement> {
        use BodyJoint as J;
        let mut up = Vector3::zeros();
        let mut right = Vector3::zeros();
        let mut center = Vector3::zeros();
        let mut n_center = 0usize;
        for f in &track.frames {
            let top = f.usable(J::SpineShoulder).or_else(|| f.usable(J::Neck));
            let hips = match (f.usable(J::HipLeft), f.usable(J::HipRight)) {
                (Some(a), Some(b)) => Some(nalgebra::center(&a, &b)),
                _ => None,
            };
            let bottom = f
                .usable(J::SpineBase)
                .or(hips)
                .or_else(|| f.usable(J::SpineMid));
            if let (Some(t), Some(b)) = (top, bottom) {
                up += t - b;
            }
            let shoulders = match (f.usable(J::ShoulderLeft), f.usable(J::ShoulderRight)) {
                (Some(l), Some(r)) => Some((l, r)),
                _ => None,
            };
            if let Some((l, r)) = shoulders {
                right += r - l;
            } else if let (Some(l), Some(r)) = (f.usable(J::HipLeft), f.usable(J::HipRight)) {
                right += r - l;
            }
            let c = f
                .usable(J::SpineShoulder)
                .or_else(|| shoulders.map(|(l, r)| nalgebra::center(&l, &r)));
            if let Some(c) = c {
                center += c.coords;
                n_center += 1;
            }
        }
        let up = nalgebra::Unit::try_new(up, 1e-9).ok_or_else(|| {
            config_err(format!(
                "{}: no frame shows the spine (cannot find 'up')",
                track.name
            ))
        })?;
        let right = nalgebra::Unit::try_new(right - up.into_inner() * right.dot(&up), 1e-9)
            .ok_or_else(|| {
                config_err(format!(
                    "{}: no frame shows shoulders or hips (cannot find 'right')",
                    track.name
                ))
            })?;
        if n_center == 0 {
            return Err(config_err(format!(
                "{}: no frame shows the shoulder center",
                track.name
            )));
        }
        let forward = up.cross(&right);
        let recording_basis =
            Matrix3::from_columns(&[right.into_inner(), up.into_inner(), forward]);
        let world_basis = Matrix3::from_columns(&[Vector3::y(), Vector3::z(), -Vector3::x()]);
        let rotation = UnitQuaternion::from_rotation_matrix(&Rotation3::from_matrix_unchecked(
            world_basis * recording_basis.transpose(),
        ));
        let center = Point3::from(center / n_center as f64);
        let target = Point3::new(
            self.position_m[0],
            self.position_m[1],
            self.shoulder_height_m,
        );
        let t = target - rotation * center;
        Ok(Placement::from_pose(&Pose::from_parts(
            Translation3::from(t),
            rotation,
        )))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;

    #[test]
    fn rpy_and_quaternion_agree_and_errors_are_reported() {
        let a = Placement::from_toml_str(
            "[world_from_recording]\ntranslation_m = [1.0, 2.0, 3.0]\nroll_pitch_yaw_deg = [0.0, 0.0, 90.0]\n",
        )
        .unwrap();
        let h = std::f64::consts::FRAC_1_SQRT_2;
        let b = Placement::from_toml_str(&format!(
            "[world_from_recording]\ntranslation_m = [1.0, 2.0, 3.0]\nquaternion_wxyz = [{h}, 0.0, 0.0, {h}]\n"
        ))
        .unwrap();
        let p = Point3::new(1.0, 0.0, 0.0);
        let pa = a.pose().unwrap() * p;
        assert_relative_eq!(pa, b.pose().unwrap() * p, epsilon = 1e-12);
        assert_relative_eq!(pa, Point3::new(1.0, 3.0, 3.0), epsilon = 1e-12);
        assert!(
            Placement::from_toml_str("[world_from_recording]\ntranslation_m = [0.0, 0.0, 0.0]\n")
                .is_err()
        );
        assert!(Placement::from_toml_str(
            "[world_from_recording]\ntranslation_m = [0.0, 0.0, 0.0]\nroll_pitch_yaw_deg = [0.0, 0.0, 0.0]\nextra = 1\n"
        )
        .is_err());
        // Round trip through TOML.
        let again = Placement::from_toml_str(&b.to_toml_string()).unwrap();
        assert_relative_eq!(again.pose().unwrap() * p, pa, epsilon = 1e-12);
        assert!(Placement::from_toml_str(default_placement_toml()).is_ok());
    }

    #[test]
    fn person_rule_stands_the_person_up_facing_the_robot() {
        use handover_core::{Skeleton, TimeNs, TrackingState};
        // A person in a y-down optical frame (x right in the image) facing the camera: their
        // right side is on the image's left (-x).
        let mut s = Skeleton::empty(TimeNs(0));
        let tr = TrackingState::Tracked;
        s.set(BodyJoint::SpineShoulder, Point3::new(0.0, -0.4, 2.0), tr);
        s.set(BodyJoint::SpineBase, Point3::new(0.0, 0.1, 2.0), tr);
        s.set(BodyJoint::ShoulderLeft, Point3::new(0.18, -0.38, 2.0), tr);
        s.set(BodyJoint::ShoulderRight, Point3::new(-0.18, -0.38, 2.0), tr);
        s.set(BodyJoint::HandRight, Point3::new(-0.2, -0.3, 1.5), tr);
        let track = SkeletonTrack {
            name: "cam".into(),
            metadata: vec![],
            frames: vec![s],
        };
        let rule = PersonPlacement::default();
        let placed = rule.placement_for(&track).unwrap().apply(&track).unwrap();
        let f = &placed.frames[0];
        assert_relative_eq!(
            f.position(BodyJoint::SpineShoulder),
            Point3::new(1.3, 0.0, 0.6),
            epsilon = 1e-12
        );
        // Up is +z, the right shoulder is on +y, and the hand reaching toward the camera
        // now reaches toward the robot (-x).
        assert!(f.position(BodyJoint::SpineBase).z < 0.2);
        assert!(f.position(BodyJoint::ShoulderRight).y > 0.15);
        assert!(f.position(BodyJoint::HandRight).x < 0.9);
        assert_eq!(
            placed.meta("frame"),
            Some("world (robot base frame F_R): z up, metres")
        );
    }
}
