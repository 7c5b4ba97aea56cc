//! Shared helpers: the crate's test person (`handover_control::test_support`), and a closed
//! loop with the servo.
#![allow(dead_code)]

use handover_control::test_support::{DT, input_at};
use handover_control::{Controller, ControllerInput, ControllerOutput, HumanSensing};
use handover_core::{BodyPart, Capsule, Point3, TimeNs};
use handover_robot::{ArmData, ArmModel, FirstOrderServo, forward_kinematics};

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
        self.tick_with(hand, body, HumanSensing::EXACT)
    }

    /// [`Loop::tick`] with the given sensing (σ_hand, fusion status).
    pub fn tick_with(
        &mut self,
        hand: Option<Point3>,
        body: &[Option<Capsule>; BodyPart::COUNT],
        sensing: HumanSensing<'static>,
    ) -> (ControllerOutput, f64) {
        let before = self.tool();
        let input = ControllerInput {
            sensing,
            ..input_at(
                &self.q,
                &self.qd,
                hand,
                body,
                TimeNs::of_tick(self.tick, 30.0),
            )
        };
        let out = self.ctrl.step(&self.model, &mut self.data, &input).clone();
        let cmd: Vec<f64> = out.qd_cmd.iter().copied().collect();
        // While the controller brakes, the robot runs its own stop ramp (as the simulator's
        // pipeline does); otherwise the servo follows the command.
        if out.status.is_braking() {
            let fallback = self.ctrl.params().joint_limits.fallback_acceleration_rad_s2;
            self.servo
                .brake(&self.model, &mut self.q, &mut self.qd, DT, fallback);
        } else {
            self.servo
                .step(&self.model, &mut self.q, &mut self.qd, &cmd, DT);
        }
        self.tick += 1;
        let after = self.tool();
        (out, (after - before).norm() / DT)
    }
}
