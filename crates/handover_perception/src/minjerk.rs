//! Synthetic minimum-jerk reaches (Flash & Hogan, J. Neurosci. 5(7), 1985) on a plausible
//! whole-body skeleton, for experiments with exact geometry.
//!
//! # Minimum jerk
//! With `τ = (t − t_0)/T` clamped to [0, 1] and `D = x_f − x_0`:
//! ```text
//! x(t) = x_0 + D (10 τ³ − 15 τ⁴ + 6 τ⁵)
//! v(t) = D/T (30 τ² − 60 τ³ + 30 τ⁴)          peak at τ = 0.5: 1.875 D/T
//! a(t) = D/T² (60 τ − 180 τ² + 120 τ³)
//! ```
//!
//! # Body
//! The person stands upright facing the robot (−x; right hand on +y), SpineShoulder at
//! `(position_m[0], position_m[1], shoulder_height_m)`. Trunk, head, hips and legs are
//! fixed; the free arm hangs; the reaching arm's **hand** joint follows the minimum-jerk
//! path. The wrist sits [`HAND_LENGTH_M`] behind the hand on the shoulder–hand line, and the
//! elbow comes from a two-link arm (upper arm [`UPPER_ARM_M`], forearm [`FOREARM_M`]) with
//! the elbow in the plane of the shoulder–wrist line and a pole pointing down and outward.
//! Bone lengths are therefore exact and constant.

use handover_core::{BodyJoint, Point3, Skeleton, SkeletonTrack, TimeNs, TrackingState, Vector3};

use crate::error::{Result, config_err};
use crate::reach::Side;

/// Upper-arm length (m), shoulder to elbow; adult average about 0.30.
pub const UPPER_ARM_M: f64 = 0.30;
/// Forearm length (m), elbow to wrist; adult average about 0.27–0.28.
pub const FOREARM_M: f64 = 0.28;
/// Wrist to hand-center (Kinect `Hand`) distance (m).
pub const HAND_LENGTH_M: f64 = 0.08;

/// A point-to-point minimum-jerk trajectory.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MinimumJerk {
    /// Start point x_0 (m).
    pub start_m: Point3,
    /// End point x_f (m).
    pub end_m: Point3,
    /// Duration T (s), > 0.
    pub duration_s: f64,
}

impl MinimumJerk {
    /// A trajectory from `start_m` to `end_m` in `duration_s`.
    ///
    /// # Errors
    /// [`crate::PerceptionError::Config`] if the duration is not finite and > 0 or a point is not finite.
    pub fn new(start_m: Point3, end_m: Point3, duration_s: f64) -> Result<Self> {
        if !(duration_s.is_finite() && duration_s > 0.0) {
            return Err(config_err(format!(
                "minimum jerk: duration_s must be > 0, got {duration_s}"
            )));
        }
        if !(start_m.iter().chain(end_m.iter()).all(|v| v.is_finite())) {
            return Err(config_err("minimum jerk: start and end must be finite"));
        }
        Ok(Self {
            start_m,
            end_m,
            duration_s,
        })
    }

    fn tau(&self, t_s: f64) -> f64 {
        (t_s / self.duration_s).clamp(0.0, 1.0)
    }

    /// Position at `t_s` seconds after the start (held before and after).
    pub fn position(&self, t_s: f64) -> Point3 {
        let u = self.tau(t_s);
        let s = u * u * u * (10.0 - 15.0 * u + 6.0 * u * u);
        self.start_m + (self.end_m - self.start_m) * s
    }

    /// Velocity (m/s) at `t_s`.
    pub fn velocity(&self, t_s: f64) -> Vector3 {
        if !(0.0..=self.duration_s).contains(&t_s) {
            return Vector3::zeros();
        }
        let u = self.tau(t_s);
        (self.end_m - self.start_m) / self.duration_s * (30.0 * u * u * (1.0 - u) * (1.0 - u))
    }

    /// Acceleration (m/s²) at `t_s`.
    pub fn acceleration(&self, t_s: f64) -> Vector3 {
        if !(0.0..=self.duration_s).contains(&t_s) {
            return Vector3::zeros();
        }
        let u = self.tau(t_s);
        (self.end_m - self.start_m) / (self.duration_s * self.duration_s)
            * (60.0 * u - 180.0 * u * u + 120.0 * u * u * u)
    }

    /// Peak speed (m/s) = 1.875 |D| / T, reached at τ = 0.5.
    pub fn peak_speed_m_s(&self) -> f64 {
        1.875 * (self.end_m - self.start_m).norm() / self.duration_s
    }
}

/// The elbow of a two-link arm from `shoulder` to `wrist` with link lengths `l1`, `l2`,
/// in the plane spanned by the shoulder–wrist line and `pole` (the elbow points toward the
/// component of `pole` orthogonal to that line). Returns `None` if the wrist is out of
/// reach (`|w − s| > l1 + l2` or `< |l1 − l2|`) or `pole` is parallel to the line.
///
/// With `d = |w − s|`, `u = (w − s)/d`: `a = (l1² − l2² + d²)/(2d)`, `r = √(l1² − a²)`,
/// elbow `= s + a u + r n`, `n` = unit(pole − (pole·u) u).
pub fn two_link_elbow(
    shoulder: &Point3,
    wrist: &Point3,
    l1: f64,
    l2: f64,
    pole: &Vector3,
) -> Option<Point3> {
    let sw = wrist - shoulder;
    let d = sw.norm();
    if d > l1 + l2 + 1e-12 || d < (l1 - l2).abs() - 1e-12 || d < 1e-9 {
        return None;
    }
    let u = sw / d;
    let a = (l1 * l1 - l2 * l2 + d * d) / (2.0 * d);
    let r = (l1 * l1 - a * a).max(0.0).sqrt();
    let n = nalgebra::Unit::try_new(pole - u * pole.dot(&u), 1e-9)?;
    Some(shoulder + u * a + n.into_inner() * r)
}

/// A synthetic reach.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct SyntheticReachConfig {
    /// Reaching arm. Default right (the paper's).
    pub side: Side,
    /// Horizontal position (m) of SpineShoulder. Default (1.3, 0.0).
    pub position_m: [f64; 2],
    /// Height (m) of SpineShoulder above the world origin (table top). Default 0.60.
    pub shoulder_height_m: f64,
    /// Hand start (m, world). Default: in front of the hip, elbow bent, for the right arm
    /// (1.22, 0.20, 0.12) with the default body position (moved with it and mirrored for the left).
    pub hand_start_m: Option<[f64; 3]>,
    /// Hand end (m, world). Default (0.75, 0.15, 0.35): forward over the table.
    pub hand_end_m: Option<[f64; 3]>,
    /// Reach duration T (s). Default 1.2.
    pub duration_s: f64,
    /// Rest before the reach (s). Default 0.5.
    pub hold_before_s: f64,
    /// Rest after the reach (s). Default 0.5.
    pub hold_after_s: f64,
    /// Sample rate (Hz). Default 30.
    pub rate_hz: f64,
}

impl Default for SyntheticReachConfig {
    fn default() -> Self {
        Self {
            side: Side::Right,
            position_m: [1.3, 0.0],
            shoulder_height_m: 0.60,
            hand_start_m: None,
            hand_end_m: None,
            duration_s: 1.2,
            hold_before_s: 0.5,
            hold_after_s: 0.5,
            rate_hz: 30.0,
        }
    }
}

/// A standing body and one reaching arm, evaluated at any time.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SyntheticReach {
    /// The configuration.
    pub config: SyntheticReachConfig,
    /// The hand's minimum-jerk path (time from the reach onset).
    pub hand: MinimumJerk,
    rest: Skeleton,
    shoulder: Point3,
    pole: Vector3,
    side: Side,
}

impl SyntheticReach {
    /// Builds the body and checks that the whole hand path is reachable.
    ///
    /// # Errors
    /// [`crate::PerceptionError::Config`] for invalid durations/rates or an unreachable path.
    pub fn new(config: &SyntheticReachConfig) -> Result<Self> {
        let c = config;
        for (name, v) in [
            ("hold_before_s", c.hold_before_s),
            ("hold_after_s", c.hold_after_s),
        ] {
            if !(v.is_finite() && v >= 0.0) {
                return Err(config_err(format!(
                    "synthetic reach: {name} must be >= 0, got {v}"
                )));
            }
        }
        if !(c.rate_hz.is_finite() && c.rate_hz > 0.0) {
            return Err(config_err(format!(
                "synthetic reach: rate_hz must be > 0, got {}",
                c.rate_hz
            )));
        }
        let (px, py, h) = (c.position_m[0], c.position_m[1], c.shoulder_height_m);
        // Lateral sign: +1 for the right side (+y), −1 for the left.
        let sgn = match c.side {
            Side::Right => 1.0,
            Side::Left => -1.0,
        };
        let start = c.hand_start_m.map(Point3::from).unwrap_or(Point3::new(
            px - 0.08,
            py + sgn * 0.20,
            h - 0.48,
        ));
        let end = c.hand_end_m.map(Point3::from).unwrap_or(Point3::new(
            px - 0.55,
            py + sgn * 0.15,
            h - 0.25,
        ));
        let hand = MinimumJerk::new(start, end, c.duration_s)?;
        let rest = standing_body(px, py, h);
        let shoulder = rest.position(match c.side {
            Side::Right => BodyJoint::ShoulderRight,
            Side::Left => BodyJoint::ShoulderLeft,
        });
        let pole = Vector3::new(0.0, sgn * 0.5, -1.0);
        // Reachability along the straight path (the reachable set is a spherical shell
        // about the shoulder; check densely).
        let max_reach = UPPER_ARM_M + FOREARM_M + HAND_LENGTH_M;
        for k in 0..=200 {
            let p = start + (end - start) * (k as f64 / 200.0);
            let d = (p - shoulder).norm();
            if d > max_reach - 1e-3 || d < HAND_LENGTH_M + (UPPER_ARM_M - FOREARM_M).abs() + 0.05 {
                return Err(config_err(format!(
                    "synthetic reach: hand point {p:?} is {d:.3} m from the shoulder, outside the arm's reach ({:.2}..{max_reach:.2} m)",
                    HAND_LENGTH_M + 0.07
                )));
            }
        }
        Ok(Self {
            config: *c,
            hand,
            rest,
            shoulder,
            pole,
            side: c.side,
        })
    }

    /// Total duration (s) including the rests.
    pub fn total_s(&self) -> f64 {
        self.config.hold_before_s + self.config.duration_s + self.config.hold_after_s
    }

    /// The skeleton (world frame, every joint tracked) at `t_s` seconds from the track
    /// start (the reach begins at `hold_before_s`).
    pub fn skeleton_at(&self, t_s: f64) -> Skeleton {
        let mut s = self.rest;
        s.time = TimeNs::from_secs_f64(t_s);
        let hand = self.hand.position(t_s - self.config.hold_before_s);
        let u = (hand - self.shoulder).normalize();
        let wrist = hand - u * HAND_LENGTH_M;
        // Reachability was checked in `new`, so the IK succeeds; fall back to a straight
        // arm (never reached) rather than panicking.
        let elbow = two_link_elbow(&self.shoulder, &wrist, UPPER_ARM_M, FOREARM_M, &self.pole)
            .unwrap_or(self.shoulder + u * UPPER_ARM_M);
        let (e, w, hj, tip, th) = match self.side {
            Side::Right => (
                BodyJoint::ElbowRight,
                BodyJoint::WristRight,
                BodyJoint::HandRight,
                BodyJoint::HandTipRight,
                BodyJoint::ThumbRight,
            ),
            Side::Left => (
                BodyJoint::ElbowLeft,
                BodyJoint::WristLeft,
                BodyJoint::HandLeft,
                BodyJoint::HandTipLeft,
                BodyJoint::ThumbLeft,
            ),
        };
        let tr = TrackingState::Tracked;
        s.set(e, elbow, tr);
        s.set(w, wrist, tr);
        s.set(hj, hand, tr);
        s.set(tip, wrist + u * 0.17, tr);
        s.set(th, wrist + u * 0.06 + Vector3::new(0.0, 0.0, 0.035), tr);
        s
    }

    /// Most frames [`SyntheticReach::track`] produces: 1 h at 30 Hz, as a run
    /// (`handover_core::bounds::MAX_TICKS_PER_RUN`).
    pub const MAX_FRAMES: u64 = handover_core::bounds::MAX_TICKS_PER_RUN;

    /// The whole track sampled at `rate_hz` from 0 to [`SyntheticReach::total_s`].
    ///
    /// # Errors
    /// [`crate::PerceptionError::Config`] if it would have more than
    /// [`SyntheticReach::MAX_FRAMES`] frames (or the duration × rate is not finite): a checked
    /// count instead of an allocation that cannot succeed.
    pub fn track(&self) -> Result<SkeletonTrack> {
        let count = self.total_s() * self.config.rate_hz + 1e-9;
        if !(count.is_finite() && count >= 0.0 && count < Self::MAX_FRAMES as f64) {
            return Err(config_err(format!(
                "synthetic reach: {:.3e} s at {} Hz is {count:.3e} frames, at most {} are allowed",
                self.total_s(),
                self.config.rate_hz,
                Self::MAX_FRAMES
            )));
        }
        let n = count.floor() as u64;
        let frames = (0..=n)
            .map(|k| {
                let t = TimeNs::of_tick(k, self.config.rate_hz);
                self.skeleton_at(t.as_secs_f64())
            })
            .collect();
        Ok(SkeletonTrack {
            name: "synthetic_minimum_jerk".into(),
            metadata: vec![
                (
                    "source".into(),
                    "synthetic minimum-jerk reach (Flash & Hogan 1985)".into(),
                ),
                (
                    "frame".into(),
                    "world (robot base frame F_R): z up, metres".into(),
                ),
                (
                    "reach_onset_s".into(),
                    format!("{}", self.config.hold_before_s),
                ),
                (
                    "reach_duration_s".into(),
                    format!("{}", self.config.duration_s),
                ),
            ],
            frames,
        })
    }
}

/// A standing body facing −x with SpineShoulder at (px, py, h); arms hanging.
fn standing_body(px: f64, py: f64, h: f64) -> Skeleton {
    use BodyJoint as J;
    let ss = Point3::new(px, py, h);
    let mut s = Skeleton::empty(TimeNs(0));
    let tr = TrackingState::Tracked;
    let v = |x: f64, y: f64, z: f64| ss + Vector3::new(x, y, z);
    s.set(J::SpineShoulder, ss, tr);
    s.set(J::Neck, v(0.0, 0.0, 0.07), tr);
    s.set(J::Head, v(0.0, 0.0, 0.22), tr);
    s.set(J::SpineMid, v(0.01, 0.0, -0.25), tr);
    s.set(J::SpineBase, v(0.02, 0.0, -0.50), tr);
    for (sgn, sh, el, wr, ha, tip, th, hip, kn, an, ft) in [
        (
            1.0,
            J::ShoulderRight,
            J::ElbowRight,
            J::WristRight,
            J::HandRight,
            J::HandTipRight,
            J::ThumbRight,
            J::HipRight,
            J::KneeRight,
            J::AnkleRight,
            J::FootRight,
        ),
        (
            -1.0,
            J::ShoulderLeft,
            J::ElbowLeft,
            J::WristLeft,
            J::HandLeft,
            J::HandTipLeft,
            J::ThumbLeft,
            J::HipLeft,
            J::KneeLeft,
            J::AnkleLeft,
            J::FootLeft,
        ),
    ] {
        let shoulder = v(0.0, sgn * 0.18, -0.04);
        s.set(sh, shoulder, tr);
        // Hanging arm: straight down, slightly out.
        let dir = Vector3::new(0.0, sgn * 0.12, -1.0).normalize();
        s.set(el, shoulder + dir * UPPER_ARM_M, tr);
        let wrist = shoulder + dir * (UPPER_ARM_M + FOREARM_M);
        s.set(wr, wrist, tr);
        s.set(ha, wrist + dir * HAND_LENGTH_M, tr);
        s.set(tip, wrist + dir * 0.17, tr);
        s.set(th, wrist + dir * 0.06 + Vector3::new(-0.03, 0.0, 0.0), tr);
        let hip_p = v(0.02, sgn * 0.09, -0.55);
        s.set(hip, hip_p, tr);
        let knee = hip_p + Vector3::new(0.0, 0.0, -0.42);
        s.set(kn, knee, tr);
        let ankle = knee + Vector3::new(0.0, 0.0, -0.40);
        s.set(an, ankle, tr);
        s.set(ft, ankle + Vector3::new(-0.10, 0.0, -0.05), tr);
    }
    s
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;

    #[test]
    fn closed_form_values() {
        let mj =
            MinimumJerk::new(Point3::new(0.0, 0.0, 0.0), Point3::new(0.3, 0.4, 0.0), 1.2).unwrap();
        assert_relative_eq!(mj.position(0.0), mj.start_m);
        assert_relative_eq!(mj.position(1.2), mj.end_m, epsilon = 1e-15);
        assert_relative_eq!(
            mj.position(0.6),
            Point3::new(0.15, 0.2, 0.0),
            epsilon = 1e-15
        );
        assert_relative_eq!(mj.velocity(0.6).norm(), 1.875 * 0.5 / 1.2, epsilon = 1e-12);
        assert_relative_eq!(mj.peak_speed_m_s(), 1.875 * 0.5 / 1.2);
        assert_relative_eq!(mj.velocity(0.0).norm(), 0.0);
        assert_relative_eq!(mj.velocity(1.2).norm(), 0.0, epsilon = 1e-12);
        assert_relative_eq!(mj.acceleration(0.0).norm(), 0.0);
        assert_relative_eq!(mj.acceleration(0.6).norm(), 0.0, epsilon = 1e-12);
        // Velocity is the derivative of position (central differences, h = 1e-5 s).
        for k in 1..20 {
            let t = k as f64 * 0.06;
            let fd = (mj.position(t + 1e-5) - mj.position(t - 1e-5)) / 2e-5;
            assert_relative_eq!(fd, mj.velocity(t), epsilon = 1e-8);
            let fa = (mj.velocity(t + 1e-5) - mj.velocity(t - 1e-5)) / 2e-5;
            assert_relative_eq!(fa, mj.acceleration(t), epsilon = 1e-6);
        }
        // Peak speed at tau = 0.5 is the maximum.
        let vmax = (0..=1200)
            .map(|k| mj.velocity(k as f64 * 1e-3).norm())
            .fold(0.0, f64::max);
        assert_relative_eq!(vmax, mj.peak_speed_m_s(), epsilon = 1e-12);
        assert!(MinimumJerk::new(mj.start_m, mj.end_m, 0.0).is_err());
    }

    #[test]
    fn synthetic_body_has_exact_bones_and_follows_the_path() {
        for side in [Side::Right, Side::Left] {
            let r = SyntheticReach::new(&SyntheticReachConfig {
                side,
                ..Default::default()
            })
            .unwrap();
            let track = r.track().unwrap();
            assert_eq!(
                track.frames.len(),
                (r.total_s() * 30.0).round() as usize + 1
            );
            let (sh, el, wr, ha) = match side {
                Side::Right => (
                    BodyJoint::ShoulderRight,
                    BodyJoint::ElbowRight,
                    BodyJoint::WristRight,
                    BodyJoint::HandRight,
                ),
                Side::Left => (
                    BodyJoint::ShoulderLeft,
                    BodyJoint::ElbowLeft,
                    BodyJoint::WristLeft,
                    BodyJoint::HandLeft,
                ),
            };
            for f in &track.frames {
                assert!(f.states.iter().all(|s| *s == TrackingState::Tracked));
                assert_relative_eq!(
                    (f.position(el) - f.position(sh)).norm(),
                    UPPER_ARM_M,
                    epsilon = 1e-9
                );
                assert_relative_eq!(
                    (f.position(wr) - f.position(el)).norm(),
                    FOREARM_M,
                    epsilon = 1e-9
                );
                assert_relative_eq!(
                    (f.position(ha) - f.position(wr)).norm(),
                    HAND_LENGTH_M,
                    epsilon = 1e-9
                );
                // Elbow below the shoulder–wrist line (points down).
                let mid = nalgebra::center(&f.position(sh), &f.position(wr));
                assert!(f.position(el).z < mid.z);
                let t = f.time.as_secs_f64() - r.config.hold_before_s;
                assert_relative_eq!(f.position(ha), r.hand.position(t), epsilon = 1e-12);
            }
            assert_relative_eq!(
                track.frames[0].position(ha),
                r.hand.start_m,
                epsilon = 1e-12
            );
            assert_relative_eq!(
                track.frames.last().unwrap().position(ha),
                r.hand.end_m,
                epsilon = 1e-12
            );
        }
        let far = SyntheticReachConfig {
            hand_end_m: Some([0.2, 0.0, 0.4]),
            ..Default::default()
        };
        assert!(SyntheticReach::new(&far).is_err());
    }
}
