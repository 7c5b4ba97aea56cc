//! The human body as capsules between skeleton joints, for avoidance, occlusion and
//! distance metrics.
//!
//! Radii are rough adult sizes (m), chosen to contain the limb rather than fit it:
//!
//! | part | axis | radius (m) | why |
//! |---|---|---|---|
//! | head | Neck → Head (SpineShoulder → Head without a neck) | 0.11 | head breadth ≈ 0.15–0.16 m plus hair and tracking noise |
//! | trunk | SpineShoulder → SpineBase | 0.16 | half the chest depth/breadth average (≈ 0.25–0.35 m) |
//! | upper arm | Shoulder → Elbow | 0.06 | upper-arm circumference ≈ 0.30 m |
//! | forearm | Elbow → Wrist | 0.05 | forearm circumference ≈ 0.25–0.28 m |
//! | hand | Wrist → HandTip (→ Hand without a tip; a ball at the wrist without either) | 0.05 | hand breadth ≈ 0.09 m |
//!
//! A part whose joints are not usable (not tracked) is absent (`None`): nothing is made up.

use crate::body::{BodyJoint, Skeleton};
use crate::geometry::Capsule;
use crate::workspace::Side;

/// One body part modelled as a capsule.
#[allow(missing_docs)] // Names are self-explanatory.
#[derive(
    Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash, serde::Serialize, serde::Deserialize,
)]
#[serde(rename_all = "snake_case")]
pub enum BodyPart {
    Head,
    Trunk,
    UpperArmLeft,
    ForearmLeft,
    HandLeft,
    UpperArmRight,
    ForearmRight,
    HandRight,
}

impl BodyPart {
    /// Number of parts.
    pub const COUNT: usize = 8;
    /// All parts, in index order.
    pub const ALL: [BodyPart; 8] = [
        BodyPart::Head,
        BodyPart::Trunk,
        BodyPart::UpperArmLeft,
        BodyPart::ForearmLeft,
        BodyPart::HandLeft,
        BodyPart::UpperArmRight,
        BodyPart::ForearmRight,
        BodyPart::HandRight,
    ];

    /// Index in [`BodyPart::ALL`].
    pub fn index(self) -> usize {
        self as usize
    }

    /// Capsule radius (m); see the module table.
    pub fn radius_m(self) -> f64 {
        match self {
            BodyPart::Head => 0.11,
            BodyPart::Trunk => 0.16,
            BodyPart::UpperArmLeft | BodyPart::UpperArmRight => 0.06,
            BodyPart::ForearmLeft | BodyPart::ForearmRight => 0.05,
            BodyPart::HandLeft | BodyPart::HandRight => 0.05,
        }
    }

    /// True for the hand and forearm of `side` (the receiving limb, which must not repel
    /// the tool inside the hand-over zone).
    pub fn is_receiving_limb(self, side: Side) -> bool {
        match side {
            Side::Right => matches!(self, BodyPart::HandRight | BodyPart::ForearmRight),
            Side::Left => matches!(self, BodyPart::HandLeft | BodyPart::ForearmLeft),
        }
    }
}

/// The body capsules of `skeleton`, indexed by [`BodyPart::index`], in the skeleton's frame.
pub fn body_capsules(skeleton: &Skeleton) -> [Option<Capsule>; BodyPart::COUNT] {
    use BodyJoint as J;
    let seg = |a: J, b: J, part: BodyPart| -> Option<Capsule> {
        Some(Capsule::new(
            skeleton.usable(a)?,
            skeleton.usable(b)?,
            part.radius_m(),
        ))
    };
    let first = |a: J, bs: &[J], part: BodyPart| -> Option<Capsule> {
        let pa = skeleton.usable(a)?;
        let pb = bs.iter().find_map(|b| skeleton.usable(*b)).unwrap_or(pa);
        Some(Capsule::new(pa, pb, part.radius_m()))
    };
    let head = seg(J::Neck, J::Head, BodyPart::Head)
        .or_else(|| seg(J::SpineShoulder, J::Head, BodyPart::Head));
    [
        head,
        seg(J::SpineShoulder, J::SpineBase, BodyPart::Trunk),
        seg(J::ShoulderLeft, J::ElbowLeft, BodyPart::UpperArmLeft),
        seg(J::ElbowLeft, J::WristLeft, BodyPart::ForearmLeft),
        first(
            J::WristLeft,
            &[J::HandTipLeft, J::HandLeft],
            BodyPart::HandLeft,
        ),
        seg(J::ShoulderRight, J::ElbowRight, BodyPart::UpperArmRight),
        seg(J::ElbowRight, J::WristRight, BodyPart::ForearmRight),
        first(
            J::WristRight,
            &[J::HandTipRight, J::HandRight],
            BodyPart::HandRight,
        ),
    ]
}

/// The uncertainty σ (m) of each body part, indexed by [`BodyPart::index`]: the largest σ of
/// the joints that define its capsule in [`body_capsules`] (`joint_sigma_m` indexed by
/// [`BodyJoint::index`]).
pub fn body_part_sigmas(joint_sigma_m: &[f64; BodyJoint::COUNT]) -> [f64; BodyPart::COUNT] {
    use BodyJoint as J;
    let max = |js: &[J]| {
        js.iter()
            .map(|j| joint_sigma_m[j.index()])
            .fold(0.0, f64::max)
    };
    [
        max(&[J::Neck, J::Head, J::SpineShoulder]),
        max(&[J::SpineShoulder, J::SpineBase]),
        max(&[J::ShoulderLeft, J::ElbowLeft]),
        max(&[J::ElbowLeft, J::WristLeft]),
        max(&[J::WristLeft, J::HandTipLeft, J::HandLeft]),
        max(&[J::ShoulderRight, J::ElbowRight]),
        max(&[J::ElbowRight, J::WristRight]),
        max(&[J::WristRight, J::HandTipRight, J::HandRight]),
    ]
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::body::TrackingState;
    use crate::math::Point3;

    #[test]
    fn missing_joints_give_missing_parts() {
        let mut s = Skeleton::empty(crate::TimeNs(0));
        assert!(body_capsules(&s).iter().all(|c| c.is_none()));
        s.set(
            J::WristRight,
            Point3::new(1.0, 0.0, 1.0),
            TrackingState::Tracked,
        );
        s.set(
            J::ElbowRight,
            Point3::new(0.8, 0.0, 1.0),
            TrackingState::Inferred,
        );
        let caps = body_capsules(&s);
        let fore = caps[BodyPart::ForearmRight.index()].unwrap();
        assert_eq!(fore.segment.length(), 0.19999999999999996);
        // No hand joint: a ball at the wrist.
        let hand = caps[BodyPart::HandRight.index()].unwrap();
        assert_eq!(hand.segment.length(), 0.0);
        assert!(caps[BodyPart::Trunk.index()].is_none());
    }
    use crate::body::BodyJoint as J;

    #[test]
    fn part_sigma_is_the_largest_of_its_joints() {
        let mut sigma = [0.01; BodyJoint::COUNT];
        sigma[J::WristRight.index()] = 0.05;
        let parts = body_part_sigmas(&sigma);
        assert_eq!(parts[BodyPart::ForearmRight.index()], 0.05);
        assert_eq!(parts[BodyPart::HandRight.index()], 0.05);
        assert_eq!(parts[BodyPart::UpperArmRight.index()], 0.01);
        assert_eq!(parts[BodyPart::ForearmLeft.index()], 0.01);
    }
}
