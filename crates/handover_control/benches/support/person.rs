//! The standing person of the controller benchmark and of `examples/step_loop.rs` (one
//! definition, included by both with `#[path]`): the right arm straight toward the hand.

use handover_core::{BodyJoint as J, Point3, Skeleton, TimeNs, TrackingState, Vector3};

/// A person at `x_m` facing the robot, right arm reaching toward `hand` (as in the tests).
pub(crate) fn skeleton(x_m: f64, hand: Point3) -> Skeleton {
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
    let dir = (hand - sr).normalize();
    set(J::ShoulderRight, sr);
    set(J::ElbowRight, sr + dir * 0.28);
    set(J::WristRight, hand - dir * 0.08);
    set(J::HandRight, hand);
    set(J::HandTipRight, hand + dir * 0.06);
    s
}
