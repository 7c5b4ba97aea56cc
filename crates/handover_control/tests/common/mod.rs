//! Shared helpers: a standing person facing the robot, and a closed loop with the servo.
#![allow(dead_code)]

use handover_control::{Controller, ControllerInput, ControllerOutput};
use handover_core::{
    BodyJoint as J, BodyPart, Capsule, Point3, Skeleton, TimeNs, TrackingState, Vector3,
    body_capsules,
};
use handover_robot::{ArmData, ArmModel, FirstOrderServo, forward_kinematics};

/// The control period of the paper (s).
pub const DT: f64 = 1.0 / 30.0;

/// A person standing at `x_m` on the other side of the table, facing the robot (−x), so
/// their right is +y. Shoulders at z = 0.60 m, hips at 0.25 m (the meeting-point heights of
/// the default config). The right arm reaches toward `hand`, straight: elbow and wrist on
/// the shoulder–hand line at the real segment lengths when it can reach, otherwise bent
/// downward.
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
        // Bent: elbow below the shoulder–hand midpoint so both segments keep ~their length.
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

/// No body at all.
pub const NO_BODY: [Option<Capsule>; BodyPart::COUNT] = [None; BodyPart::COUNT];

/// A closed loop: controller → first-order servo, one tick per call.
pub struct Loop {
    pub model: ArmModel,
    pub data: ArmData,
    pub servo: FirstOrderServo,
    pub ctrl: Controller,
    pub q: Vec<f64>,
    pub qd: Vec<f64>,
    pub tick: u64,
}

impl Loop {
    pub fn new(ctrl: Controller, q: &[f64]) -> Self {
        let model = ArmModel::iiwa14();
        let data = model.new_data();
        let servo = FirstOrderServo::new(&model);
        Self {
            ctrl,
            q: q.to_vec(),
            qd: vec![0.0; q.len()],
            model,
            data,
            servo,
            tick: 0,
        }
    }

    /// Tool position at the current q.
    pub fn tool(&mut self) -> Point3 {
        forward_kinematics(&self.model, &mut self.data, &self.q);
        Point3::from(self.data.base_from_tip.translation.vector)
    }

    /// One tick; returns the output and the actual TCP speed over the tick (FK difference).
    pub fn tick(
        &mut self,
        hand: Option<Point3>,
        body: &[Option<Capsule>; BodyPart::COUNT],
    ) -> (ControllerOutput, f64) {
        let before = self.tool();
        let input = ControllerInput {
            q: &self.q,
            qd: &self.qd,
            hand_in_world: hand,
            body_capsules_in_world: body,
            receiving_side_right: true,
            time: TimeNs::of_tick(self.tick, 30.0),
            dt_s: DT,
        };
        let out = self.ctrl.step(&self.model, &mut self.data, &input).clone();
        let cmd: Vec<f64> = out.qd_cmd.iter().copied().collect();
        self.servo
            .step(&self.model, &mut self.q, &mut self.qd, &cmd, DT);
        self.tick += 1;
        let after = self.tool();
        (out, (after - before).norm() / DT)
    }
}
