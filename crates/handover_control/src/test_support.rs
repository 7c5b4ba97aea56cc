//! The test person shared by the crate's tests, benchmarks and examples (not part of the
//! API; hidden from the docs).

use handover_core::{
    BodyJoint as J, BodyPart, Capsule, Point3, Side, Skeleton, TimeNs, TrackingState, Vector3,
    body_capsules,
};

use crate::ControllerInput;
use crate::HumanSensing;

/// The control period of the paper (s): 30 Hz.
pub const DT: f64 = 1.0 / 30.0;

/// No body at all.
pub const NO_BODY: [Option<Capsule>; BodyPart::COUNT] = [None; BodyPart::COUNT];

/// A person standing at `x_m` on the other side of the table, facing the robot (−x), so
/// their right is +y. Shoulders at z = 0.60 m, hips at 0.25 m (the meeting-point heights of
/// the default workspace). The right arm reaches toward `hand`, straight: elbow and wrist on
/// the shoulder–hand line at the real segment lengths when it can reach (0.6 m), otherwise
/// bent, the elbow dropped below the shoulder–hand midpoint so that both segments keep
/// about their length (0.3 m).
pub fn standing_person(x_m: f64, hand: Point3) -> Skeleton {
    let mut s = Skeleton::empty(TimeNs(0));
    let mut set = |j: J, p: Point3| s.set(j, p, TrackingState::Tracked);
    set(J::SpineBase, Point3::new(x_m, 0.0, 0.25));
    set(J::SpineMid, Point3::new(x_m, 0.0, 0.45));
    set(J::SpineShoulder, Point3::new(x_m, 0.0, 0.65));
    set(J::Neck, Point3::new(x_m, 0.0, 0.72));
    set(J::Head, Point3::new(x_m, 0.0, 0.85));
    let sl = Point3::new(x_m, -0.2, 0.6);
    set(J::ShoulderLeft, sl);
    set(J::ElbowLeft, sl + Vector3::new(0.0, -0.03, -0.28));
    set(J::WristLeft, sl + Vector3::new(-0.05, -0.03, -0.53));
    set(J::HandLeft, sl + Vector3::new(-0.06, -0.03, -0.6));
    let sr = Point3::new(x_m, 0.2, 0.6);
    set(J::ShoulderRight, sr);
    let to_hand = hand - sr;
    let len = to_hand.norm().max(1e-6);
    let dir = to_hand / len;
    let (elbow, wrist) = if len >= 0.6 {
        (sr + dir * 0.28, hand - dir * 0.08)
    } else {
        let mid = sr + to_hand * 0.5;
        let drop = (0.3f64.powi(2) - (len * 0.5).powi(2)).max(0.0).sqrt();
        (mid - Vector3::z() * drop, hand - dir * 0.08)
    };
    set(J::ElbowRight, elbow);
    set(J::WristRight, wrist);
    set(J::HandRight, hand);
    set(J::HandTipRight, hand + dir * 0.06);
    s
}

/// Body capsules of [`standing_person`].
pub fn person_capsules(x_m: f64, hand: Point3) -> [Option<Capsule>; BodyPart::COUNT] {
    body_capsules(&standing_person(x_m, hand))
}

/// The input of one tick at [`DT`] with the right hand receiving.
pub fn input_at<'a>(
    q: &'a [f64],
    qd: &'a [f64],
    hand_in_world: Option<Point3>,
    body_capsules_in_world: &'a [Option<Capsule>; BodyPart::COUNT],
    time: TimeNs,
) -> ControllerInput<'a> {
    ControllerInput {
        q,
        qd,
        hand_in_world,
        body_capsules_in_world,
        receiving_side: Side::Right,
        time,
        dt_s: DT,
        sensing: HumanSensing::EXACT,
    }
}
