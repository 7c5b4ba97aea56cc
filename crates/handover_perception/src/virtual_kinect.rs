//! Virtual Kinect v2 sensors: the paper's two-sensor view produced from one real stream.
//!
//! # Sensor frame
//! Kinect v2 camera space: origin at the sensor, **x to the sensor's left**, y up, z along
//! the optical axis away from the sensor (right-handed). `world_from_sensor` maps it into
//! the world frame. A sensor configured by `position_m` and `look_at_m` gets
//! `z = unit(look_at − position)`, `y = unit(z_world − (z_world·z) z)`, `x = y × z`.
//!
//! # Observation model ([`VirtualKinect::observe`]), per frame
//! 1. **Dropped frame** with probability `drop_probability` → `None`.
//! 2. **Left/right confusion**: if the torso normal `n = (SpineShoulder − SpineBase) ×
//!    (ShoulderRight − ShoulderLeft)` (pointing where the person faces) points away from the
//!    sensor, the SDK's front-facing assumption swaps the labels of left and right joints
//!    with probability `lr_confusion_probability`.
//! 3. Per joint usable in the truth, with `p` in the sensor frame:
//!    - **not tracked** if outside the field of view (`|x/z| > tan(h_fov/2)`,
//!      `|y/z| > tan(v_fov/2)`) or the depth range (`z` outside `[min_range_m, max_range_m]`);
//!    - **inferred** if the line of sight from the sensor to the joint (stopping
//!      `occlusion_margin_m` short of it) passes through a body capsule
//!      ([`handover_core::body_capsules()`]) other than the joint's own parts (e.g. the wrist
//!      ignores its forearm and hand, the hips the trunk) or through a robot-link capsule;
//!      its position is the truth plus an isotropic Gaussian offset of
//!      `inferred_offset_sigma_m` per axis (the SDK's body-model guess);
//!    - **tracked** otherwise, with Fankhauser et al. (ICAR 2015) Kinect v2 noise
//!      (their eq. for the axial and lateral deviation) at θ = 0 (a joint has no surface normal):
//!      axial `σ_z = (1.5 − 0.5 z + 0.3 z²) mm` on z, lateral
//!      `σ_L = lateral_noise_px · z / focal_length_px` on x and y (1.6 px, f = 365.456 px:
//!      8.8 mm at 2 m), both multiplied by `noise_scale`.
//!
//! All randomness comes from the caller's `ChaCha8Rng`, so a seed gives the same views.

use handover_core::{
    BodyJoint, BodyPart, Capsule, Point3, Pose, Segment, Skeleton, TrackingState, Vector3,
    body_capsules, geometry::closest_points_segment_segment,
};
use rand::Rng;
use rand_chacha::ChaCha8Rng;
use rand_distr::StandardNormal;

use crate::error::{Result, config_err};

/// Kinect v2 sensor model parameters (defaults: the Kinect v2 data sheet and §6.3).
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct KinectModel {
    /// Horizontal field of view (deg). Default 70.
    pub horizontal_fov_deg: f64,
    /// Vertical field of view (deg). Default 60.
    pub vertical_fov_deg: f64,
    /// Nearest depth (m). Default 0.5.
    pub min_range_m: f64,
    /// Farthest depth (m). Default 4.5.
    pub max_range_m: f64,
    /// Depth-camera focal length (px). Default 365.456 (CodingTrain Kinect v2 intrinsics).
    pub focal_length_px: f64,
    /// Lateral noise (px). Default 1.6 (Fankhauser et al. 2015).
    pub lateral_noise_px: f64,
    /// Multiplier on both noise terms (1 = the model). Default 1.
    pub noise_scale: f64,
    /// Offset of inferred joints (m, per-axis standard deviation). Default 0.04.
    pub inferred_offset_sigma_m: f64,
    /// Correlation time of the inferred-joint offsets (s), ≥ 0, used by
    /// [`VirtualKinect::observe_with_state`]; 0 draws a fresh offset every frame. Default
    /// 0.5 s: the SDK's body-model guess for an occluded joint drifts over a few frames
    /// rather than jumping by centimetres at 30 Hz (a modelling choice, not a measurement).
    #[serde(default = "default_inferred_offset_correlation_s")]
    pub inferred_offset_correlation_s: f64,
    /// The line of sight stops this short of the joint (m), so that the flesh around the
    /// joint does not hide it. Default 0.03.
    pub occlusion_margin_m: f64,
    /// Probability that a frame is dropped. Default 0.02.
    pub drop_probability: f64,
    /// Probability of swapped left/right labels in a frame seen from behind. Default 0.5.
    pub lr_confusion_probability: f64,
}

impl Default for KinectModel {
    fn default() -> Self {
        Self {
            horizontal_fov_deg: 70.0,
            vertical_fov_deg: 60.0,
            min_range_m: 0.5,
            max_range_m: 4.5,
            focal_length_px: 365.456,
            lateral_noise_px: 1.6,
            noise_scale: 1.0,
            inferred_offset_sigma_m: 0.04,
            inferred_offset_correlation_s: default_inferred_offset_correlation_s(),
            occlusion_margin_m: 0.03,
            drop_probability: 0.02,
            lr_confusion_probability: 0.5,
        }
    }
}

fn default_inferred_offset_correlation_s() -> f64 {
    0.5
}

impl KinectModel {
    /// Checks every value.
    ///
    /// # Errors
    /// [`crate::PerceptionError::Config`] naming the first bad key.
    pub fn validate(&self) -> Result<()> {
        let pos = [
            ("horizontal_fov_deg", self.horizontal_fov_deg),
            ("vertical_fov_deg", self.vertical_fov_deg),
            ("max_range_m", self.max_range_m),
            ("focal_length_px", self.focal_length_px),
        ];
        for (k, v) in pos {
            if !(v.is_finite() && v > 0.0) {
                return Err(config_err(format!(
                    "kinect.{k} must be finite and > 0, got {v}"
                )));
            }
        }
        for (k, v) in [
            ("min_range_m", self.min_range_m),
            ("lateral_noise_px", self.lateral_noise_px),
            ("noise_scale", self.noise_scale),
            ("inferred_offset_sigma_m", self.inferred_offset_sigma_m),
            (
                "inferred_offset_correlation_s",
                self.inferred_offset_correlation_s,
            ),
            ("occlusion_margin_m", self.occlusion_margin_m),
        ] {
            if !(v.is_finite() && v >= 0.0) {
                return Err(config_err(format!(
                    "kinect.{k} must be finite and >= 0, got {v}"
                )));
            }
        }
        for (k, v) in [
            ("drop_probability", self.drop_probability),
            ("lr_confusion_probability", self.lr_confusion_probability),
        ] {
            if !(0.0..=1.0).contains(&v) {
                return Err(config_err(format!("kinect.{k} must be in [0, 1], got {v}")));
            }
        }
        if self.horizontal_fov_deg >= 180.0 || self.vertical_fov_deg >= 180.0 {
            return Err(config_err("kinect field of view must be < 180 deg"));
        }
        if self.min_range_m >= self.max_range_m {
            return Err(config_err("kinect.min_range_m must be < max_range_m"));
        }
        Ok(())
    }
}

/// `world_from_sensor` for a Kinect at `position` looking at `look_at` with world z up
/// (see the module docs for the axes).
///
/// # Errors
/// [`crate::PerceptionError::Config`] if a coordinate is not finite, the points coincide or
/// the view is vertical.
pub fn look_at_pose(position: &Point3, look_at: &Point3) -> Result<Pose> {
    if !(position.iter().all(|c| c.is_finite()) && look_at.iter().all(|c| c.is_finite())) {
        return Err(config_err(format!(
            "sensor position {:?} and look_at {:?} must be finite",
            position.coords.as_slice(),
            look_at.coords.as_slice()
        )));
    }
    if (look_at - position).norm() <= 1e-9 {
        return Err(config_err("sensor position and look_at coincide"));
    }
    handover_core::math::look_at(position, look_at, &Vector3::z())
        .ok_or_else(|| config_err("sensor looks straight up or down; the up axis is undefined"))
}

/// Body parts that do not hide joint `j` (its own limb parts), as a bit mask over
/// [`BodyPart::index`].
fn own_parts(j: BodyJoint) -> u8 {
    use BodyJoint as J;
    let b = |p: BodyPart| 1u8 << p.index();
    match j {
        J::SpineBase | J::SpineMid | J::HipLeft | J::HipRight => b(BodyPart::Trunk),
        J::SpineShoulder | J::Neck | J::Head => b(BodyPart::Trunk) | b(BodyPart::Head),
        J::ShoulderLeft => b(BodyPart::Trunk) | b(BodyPart::UpperArmLeft),
        J::ShoulderRight => b(BodyPart::Trunk) | b(BodyPart::UpperArmRight),
        J::ElbowLeft => b(BodyPart::UpperArmLeft) | b(BodyPart::ForearmLeft),
        J::ElbowRight => b(BodyPart::UpperArmRight) | b(BodyPart::ForearmRight),
        J::WristLeft | J::HandLeft | J::HandTipLeft | J::ThumbLeft => {
            b(BodyPart::ForearmLeft) | b(BodyPart::HandLeft)
        }
        J::WristRight | J::HandRight | J::HandTipRight | J::ThumbRight => {
            b(BodyPart::ForearmRight) | b(BodyPart::HandRight)
        }
        J::KneeLeft | J::AnkleLeft | J::FootLeft | J::KneeRight | J::AnkleRight | J::FootRight => 0,
    }
}

/// The direction the person faces (unit), from the torso: `(up) × (right)`, with up =
/// SpineShoulder − SpineBase (or the shoulder/hip centers) and right = ShoulderRight −
/// ShoulderLeft (or the hips). `None` if the joints are not usable.
pub fn torso_facing(s: &Skeleton) -> Option<Vector3> {
    use BodyJoint as J;
    let top = s.usable(J::SpineShoulder).or_else(|| s.usable(J::Neck))?;
    let bottom = s
        .usable(J::SpineBase)
        .or_else(|| s.usable(J::SpineMid))
        .or_else(|| {
            Some(nalgebra::center(
                &s.usable(J::HipLeft)?,
                &s.usable(J::HipRight)?,
            ))
        })?;
    let right = match (s.usable(J::ShoulderLeft), s.usable(J::ShoulderRight)) {
        (Some(l), Some(r)) => r - l,
        _ => s.usable(J::HipRight)? - s.usable(J::HipLeft)?,
    };
    nalgebra::Unit::try_new((top - bottom).cross(&right), 1e-9).map(|u| u.into_inner())
}

/// The skeleton with left and right labels exchanged (midline joints unchanged).
pub fn swap_left_right(s: &Skeleton) -> Skeleton {
    let mut out = *s;
    for j in BodyJoint::ALL {
        let m = j.mirrored();
        out.positions[j.index()] = s.positions[m.index()];
        out.states[j.index()] = s.states[m.index()];
    }
    out
}

/// Per-sensor memory of [`VirtualKinect::observe_with_state`]: the current offset of each
/// inferred joint (sensor frame, m) and the time of the last observation.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct KinectNoiseState {
    /// Offset of each joint while it is inferred (m, sensor frame).
    pub offsets_m: [Vector3; BodyJoint::COUNT],
    /// Whether each joint was inferred in the last observation.
    pub inferred: [bool; BodyJoint::COUNT],
    /// Time of the last observation.
    pub last_time: Option<handover_core::TimeNs>,
}

/// One virtual Kinect v2 at a fixed pose.
#[derive(Debug, Clone, PartialEq)]
pub struct VirtualKinect {
    /// A name for reports (`sensor_a`).
    pub name: String,
    /// Pose of the sensor (Kinect camera space) in the world.
    pub world_from_sensor: Pose,
    /// The model.
    pub model: KinectModel,
    sensor_from_world: Pose,
    tan_half_h: f64,
    tan_half_v: f64,
}

impl VirtualKinect {
    /// A sensor at `world_from_sensor` with `model`.
    ///
    /// # Errors
    /// [`crate::PerceptionError::Config`] if the model is invalid.
    pub fn new(name: &str, world_from_sensor: Pose, model: KinectModel) -> Result<Self> {
        model.validate()?;
        Ok(Self {
            name: name.to_string(),
            world_from_sensor,
            model,
            sensor_from_world: world_from_sensor.inverse(),
            tan_half_h: (model.horizontal_fov_deg.to_radians() / 2.0).tan(),
            tan_half_v: (model.vertical_fov_deg.to_radians() / 2.0).tan(),
        })
    }

    /// The sensor origin in the world.
    pub fn position_in_world(&self) -> Point3 {
        Point3::from(self.world_from_sensor.translation.vector)
    }

    /// True if `p_in_sensor` is inside the field of view and depth range.
    pub fn in_view(&self, p_in_sensor: &Point3) -> bool {
        let z = p_in_sensor.z;
        z >= self.model.min_range_m
            && z <= self.model.max_range_m
            && p_in_sensor.x.abs() <= self.tan_half_h * z
            && p_in_sensor.y.abs() <= self.tan_half_v * z
    }

    /// True if the line of sight to `joint` at `p_in_world` is blocked by a body capsule
    /// (other than the joint's own parts) or a robot capsule.
    pub fn is_occluded(
        &self,
        joint: BodyJoint,
        p_in_world: &Point3,
        body: &[Option<Capsule>; BodyPart::COUNT],
        robot_capsules_in_world: &[Capsule],
    ) -> bool {
        let origin = self.position_in_world();
        let ray = p_in_world - origin;
        let len = ray.norm();
        if len <= self.model.occlusion_margin_m {
            return false;
        }
        let sight = Segment::new(
            origin,
            origin + ray * ((len - self.model.occlusion_margin_m) / len),
        );
        let own = own_parts(joint);
        let blocked = |c: &Capsule| {
            closest_points_segment_segment(&sight, &c.segment).distance_m < c.radius_m
        };
        body.iter()
            .enumerate()
            .any(|(k, c)| own & (1 << k) == 0 && c.as_ref().is_some_and(blocked))
            || robot_capsules_in_world.iter().any(blocked)
    }

    /// What this sensor reports for the true skeleton `truth_in_world` (world frame), with
    /// the robot links as capsules in the world: the skeleton in the sensor frame (Kinect
    /// camera space), or `None` for a dropped frame. The time is the truth's.
    ///
    /// # Performance
    /// No allocation; about 25 × (8 + robot capsules) segment–segment tests.
    pub fn observe(
        &self,
        truth_in_world: &Skeleton,
        robot_capsules_in_world: &[Capsule],
        rng: &mut ChaCha8Rng,
    ) -> Option<Skeleton> {
        self.observe_with_state(
            &mut KinectNoiseState::default(),
            truth_in_world,
            robot_capsules_in_world,
            rng,
        )
    }

    /// As [`VirtualKinect::observe`], with the offsets of inferred joints correlated in time
    /// through `state` (one state per sensor and run): while a joint stays inferred its
    /// offset follows a first-order autoregressive process
    /// `o_k = a o_{k−1} + sqrt(1 − a²) σ n_k`, `a = exp(−Δt / τ)`, with
    /// τ = `inferred_offset_correlation_s` and σ = `inferred_offset_sigma_m`, so it has the
    /// same spread as `observe`'s but drifts instead of jumping every frame, as the SDK's
    /// body-model guess does. A joint that becomes tracked or leaves the view starts a fresh
    /// offset when it is inferred again. Same random draws as `observe`.
    pub fn observe_with_state(
        &self,
        state: &mut KinectNoiseState,
        truth_in_world: &Skeleton,
        robot_capsules_in_world: &[Capsule],
        rng: &mut ChaCha8Rng,
    ) -> Option<Skeleton> {
        let m = &self.model;
        let a = match state.last_time {
            Some(t0) if m.inferred_offset_correlation_s > 0.0 && truth_in_world.time > t0 => {
                (-(truth_in_world.time.0 - t0.0) as f64 * 1e-9 / m.inferred_offset_correlation_s)
                    .exp()
            }
            _ => 0.0,
        };
        state.last_time = Some(truth_in_world.time);
        // Draw the frame-level events first, so that the per-joint draws do not shift them.
        let u_drop: f64 = rng.random();
        let u_swap: f64 = rng.random();
        if u_drop < m.drop_probability {
            return None;
        }
        let body = body_capsules(truth_in_world);
        let mut out = Skeleton::empty(truth_in_world.time);
        for j in BodyJoint::ALL {
            // Draw the same number of normals for every joint: deterministic per-joint streams.
            let n: [f64; 3] = [
                rng.sample(StandardNormal),
                rng.sample(StandardNormal),
                rng.sample(StandardNormal),
            ];
            let ji = j.index();
            let was_inferred = std::mem::replace(&mut state.inferred[ji], false);
            let Some(p_w) = truth_in_world.usable(j) else {
                continue;
            };
            let p_s = self.sensor_from_world * p_w;
            if !self.in_view(&p_s) {
                continue;
            }
            let (q, st) = if self.is_occluded(j, &p_w, &body, robot_capsules_in_world) {
                let fresh = Vector3::new(n[0], n[1], n[2]) * m.inferred_offset_sigma_m;
                let offset = if was_inferred {
                    state.offsets_m[ji] * a + fresh * (1.0 - a * a).sqrt()
                } else {
                    fresh
                };
                state.offsets_m[ji] = offset;
                state.inferred[ji] = true;
                (p_s + offset, TrackingState::Inferred)
            } else {
                let z = p_s.z;
                let sigma_z = (1.5 - 0.5 * z + 0.3 * z * z) * 1e-3 * m.noise_scale;
                let sigma_l = m.lateral_noise_px * z / m.focal_length_px * m.noise_scale;
                (
                    p_s + Vector3::new(n[0] * sigma_l, n[1] * sigma_l, n[2] * sigma_z),
                    TrackingState::Tracked,
                )
            };
            out.set(j, q, st);
        }
        if let Some(facing) = torso_facing(truth_in_world) {
            let center = truth_in_world
                .usable(BodyJoint::SpineShoulder)
                .unwrap_or(Point3::origin());
            let to_sensor = self.position_in_world() - center;
            if facing.dot(&to_sensor) < 0.0 && u_swap < m.lr_confusion_probability {
                out = swap_left_right(&out);
            }
        }
        Some(out)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::minjerk::{SyntheticReach, SyntheticReachConfig};
    use approx::assert_relative_eq;
    use rand::SeedableRng;

    fn sensor_facing_person() -> VirtualKinect {
        let pose = look_at_pose(&Point3::new(-0.5, 0.0, 0.8), &Point3::new(1.3, 0.0, 0.3)).unwrap();
        VirtualKinect::new(
            "a",
            pose,
            KinectModel {
                drop_probability: 0.0,
                ..Default::default()
            },
        )
        .unwrap()
    }

    #[test]
    fn kinect_axes_are_x_left_y_up_z_away() {
        let pose = look_at_pose(&Point3::new(0.0, 0.0, 1.0), &Point3::new(2.0, 0.0, 1.0)).unwrap();
        let sensor_from_world = pose.inverse();
        // Sensor looks along +x_world: its left is +y_world.
        assert_relative_eq!(
            sensor_from_world * Point3::new(2.0, 0.0, 1.0),
            Point3::new(0.0, 0.0, 2.0),
            epsilon = 1e-12
        );
        assert_relative_eq!(
            sensor_from_world * Point3::new(0.0, 1.0, 1.0),
            Point3::new(1.0, 0.0, 0.0),
            epsilon = 1e-12
        );
        assert_relative_eq!(
            sensor_from_world * Point3::new(0.0, 0.0, 2.0),
            Point3::new(0.0, 1.0, 0.0),
            epsilon = 1e-12
        );
        assert_relative_eq!(
            pose.rotation.to_rotation_matrix().matrix().determinant(),
            1.0,
            epsilon = 1e-12
        );
    }

    #[test]
    fn fov_noise_occlusion_and_determinism() {
        let k = sensor_facing_person();
        let truth = SyntheticReach::new(&SyntheticReachConfig::default())
            .unwrap()
            .skeleton_at(0.0);
        let mut rng = ChaCha8Rng::seed_from_u64(1);
        let mut rng2 = ChaCha8Rng::seed_from_u64(1);
        let a = k.observe(&truth, &[], &mut rng).unwrap();
        let b = k.observe(&truth, &[], &mut rng2).unwrap();
        assert_eq!(a, b);
        // Facing the sensor, standing free: the arm joints are tracked, near the truth.
        for j in [
            BodyJoint::HandRight,
            BodyJoint::WristRight,
            BodyJoint::ElbowLeft,
            BodyJoint::Head,
            BodyJoint::SpineShoulder,
        ] {
            assert_eq!(a.state(j), TrackingState::Tracked, "{j:?}");
            let e = (k.world_from_sensor * a.position(j) - truth.position(j)).norm();
            assert!(e < 0.05, "{j:?} {e}");
        }
        // A wall of robot capsule in front of the person hides the hand.
        let hand = truth.position(BodyJoint::HandRight);
        let sensor = k.position_in_world();
        let mid = sensor + (hand - sensor) * 0.5;
        let wall = Capsule::new(mid - Vector3::y() * 0.2, mid + Vector3::y() * 0.2, 0.08);
        let c = k.observe(&truth, &[wall], &mut rng).unwrap();
        assert_eq!(c.state(BodyJoint::HandRight), TrackingState::Inferred);
        // A sensor behind the person: hands hidden by the trunk, labels swapped sometimes.
        let behind =
            look_at_pose(&Point3::new(3.5, 0.0, 0.8), &Point3::new(1.3, 0.0, 0.3)).unwrap();
        let kb = VirtualKinect::new(
            "b",
            behind,
            KinectModel {
                drop_probability: 0.0,
                lr_confusion_probability: 1.0,
                ..Default::default()
            },
        )
        .unwrap();
        let d = kb.observe(&truth, &[], &mut rng).unwrap();
        // Labels swapped: reported HandLeft is (near) the true right hand.
        let e = (kb.world_from_sensor * d.position(BodyJoint::HandLeft)
            - truth.position(BodyJoint::HandRight))
        .norm();
        assert!(e < 0.2, "{e}");
        // Out of range: everything not tracked.
        let far = look_at_pose(&Point3::new(-5.0, 0.0, 0.8), &Point3::new(1.3, 0.0, 0.3)).unwrap();
        let kf = VirtualKinect::new("f", far, KinectModel::default()).unwrap();
        if let Some(s) = kf.observe(&truth, &[], &mut rng) {
            assert!(s.states.iter().all(|s| *s == TrackingState::NotTracked));
        }
        // Field of view: a point 40 deg off the axis horizontally (> 35) is out, 30 deg is in;
        // vertically 25 deg is in, 35 deg (> 30) out.
        let at = |h: f64, v: f64| {
            Point3::new(2.0 * h.to_radians().tan(), 2.0 * v.to_radians().tan(), 2.0)
        };
        assert!(k.in_view(&at(30.0, 0.0)) && !k.in_view(&at(40.0, 0.0)));
        assert!(k.in_view(&at(0.0, 25.0)) && !k.in_view(&at(0.0, 35.0)));
        assert!(!k.in_view(&Point3::new(0.0, 0.0, 0.4)) && !k.in_view(&Point3::new(0.0, 0.0, 4.6)));
        // Drop rate.
        let kd = VirtualKinect::new(
            "d",
            k.world_from_sensor,
            KinectModel {
                drop_probability: 0.3,
                ..Default::default()
            },
        )
        .unwrap();
        let drops = (0..2000)
            .filter(|_| kd.observe(&truth, &[], &mut rng).is_none())
            .count();
        assert!((500..700).contains(&drops), "{drops}");
    }

    #[test]
    fn correlated_inferred_offsets_drift_with_the_same_spread() {
        // A robot capsule between the sensor and the person hides every joint.
        let k = sensor_facing_person();
        let reach = SyntheticReach::new(&SyntheticReachConfig::default()).unwrap();
        let wall = Capsule::new(Point3::new(0.2, -1.5, 0.4), Point3::new(0.2, 1.5, 0.4), 0.9);
        let j = BodyJoint::SpineShoulder.index();
        let mut state = KinectNoiseState::default();
        let mut rng = ChaCha8Rng::seed_from_u64(5);
        let (mut steps, mut offsets) = (Vec::new(), Vec::new());
        let mut prev: Option<Point3> = None;
        for f in 0..3000u64 {
            let mut truth = reach.skeleton_at(0.0);
            truth.time = handover_core::TimeNs::of_tick(f, 30.0);
            let Some(v) = k.observe_with_state(&mut state, &truth, &[wall], &mut rng) else {
                prev = None;
                continue;
            };
            assert_eq!(v.states[j], TrackingState::Inferred);
            let p = v.positions[j];
            offsets.push((p - k.sensor_from_world * truth.positions[j]).x);
            if let Some(q) = prev {
                steps.push((p - q).norm());
            }
            prev = Some(p);
        }
        let n = offsets.len() as f64;
        let mean = offsets.iter().sum::<f64>() / n;
        let sd = (offsets.iter().map(|o| (o - mean).powi(2)).sum::<f64>() / n).sqrt();
        // Stationary spread σ = 0.04 m (AR(1) with unit stationary variance).
        assert!((sd - 0.04).abs() < 0.01, "spread {sd}");
        // Frame-to-frame steps: sqrt(2(1 − a)) σ √3 ≈ 0.025 m for a = exp(−1/15), against
        // √2 σ √3 ≈ 0.098 m for independent offsets.
        let step = steps.iter().sum::<f64>() / steps.len() as f64;
        assert!(step < 0.035, "mean step {step}");
        // Without state the offsets are independent from frame to frame.
        let mut white = Vec::new();
        let mut prev: Option<Point3> = None;
        for f in 0..300u64 {
            let mut truth = reach.skeleton_at(0.0);
            truth.time = handover_core::TimeNs::of_tick(f, 30.0);
            if let Some(v) = k.observe(&truth, &[wall], &mut rng) {
                if let Some(q) = prev {
                    white.push((v.positions[j] - q).norm());
                }
                prev = Some(v.positions[j]);
            }
        }
        let white_step = white.iter().sum::<f64>() / white.len() as f64;
        assert!(white_step > 0.07, "white step {white_step}");
    }
}
