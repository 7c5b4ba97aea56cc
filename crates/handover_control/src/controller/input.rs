//! The input of one tick and its validation (done once, up front, before any stage runs).

use handover_core::{BodyPart, Capsule, FusionStatus, Point3, Side, TimeNs};
use handover_robot::{ArmData, ArmModel};

use super::output::ControllerOutput;

/// How well the person is sensed in this tick (from fusion).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct HumanSensing<'a> {
    /// σ of the hand point (m, half the 95 % error radius); 0 for exact data.
    pub hand_sigma_m: f64,
    /// σ of each body part (m), indexed by [`BodyPart::index`], or `None` to use the
    /// constant `ssm.human_uncertainty_m`.
    pub body_part_sigma_m: Option<&'a [f64; BodyPart::COUNT]>,
    /// Which sensors the fused data came from.
    pub fusion_status: FusionStatus,
    /// Distance (m) between the two views' hand points this tick, when both report it; `None`
    /// with one view (or exact data).
    pub hand_view_disagreement_m: Option<f64>,
}

impl HumanSensing<'_> {
    /// Exact data (ideal sensing, tests): σ = 0 from both sensors.
    pub const EXACT: HumanSensing<'static> = HumanSensing {
        hand_sigma_m: 0.0,
        body_part_sigma_m: None,
        fusion_status: FusionStatus::Both,
        hand_view_disagreement_m: None,
    };
}

/// Everything the controller needs for one tick (world = robot base, F_R).
#[derive(Debug, Clone, Copy)]
pub struct ControllerInput<'a> {
    /// Measured joint positions (rad), length = dof.
    pub q: &'a [f64],
    /// Measured joint velocities (rad/s), length = dof.
    pub qd: &'a [f64],
    /// The hand target p_h (m, world); `None` = missing or stale → zero command, `StaleInput`.
    pub hand_in_world: Option<Point3>,
    /// Body capsules in the world frame, indexed by [`BodyPart::index`] (`None` = not tracked).
    pub body_capsules_in_world: &'a [Option<Capsule>; BodyPart::COUNT],
    /// The side of the receiving (hand-over) hand: its hand and forearm do not repel inside
    /// the hand-over zone.
    pub receiving_side: Side,
    /// Time of validity of the human data.
    pub time: TimeNs,
    /// Control period Δt_k (s), > 0 (the paper: 1/30 s).
    pub dt_s: f64,
    /// How well the person is sensed.
    pub sensing: HumanSensing<'a>,
}

impl ControllerInput<'_> {
    /// True when the input can be stepped: `q` and `qd` have length dof and are finite,
    /// `dt_s` is finite and > 0, and `data` and `output` were sized for `model`. The hand
    /// and the body are checked where they are read (a non-finite hand counts as missing).
    pub(super) fn is_valid_for(
        &self,
        model: &ArmModel,
        data: &ArmData,
        output: &ControllerOutput,
    ) -> bool {
        let n = model.dof();
        self.q.len() == n
            && self.qd.len() == n
            && self.q.iter().chain(self.qd.iter()).all(|x| x.is_finite())
            && self.dt_s.is_finite()
            && self.dt_s > 0.0
            && self.sensing.hand_sigma_m >= 0.0
            && data.jacobian_tip.ncols() == n
            && data.capsules_in_base.len() == model.capsules.len()
            && output.qd_cmd.len() == n
            && output.terms.links.len() == model.capsules.len()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use handover_robot::PAPER_Q0_RAD;

    #[test]
    fn rejects_wrong_lengths_non_finite_values_and_bad_periods() {
        let model = ArmModel::iiwa14();
        let data = model.new_data();
        let output = ControllerOutput::zeroed(model.dof(), model.capsules.len());
        let body = [None; BodyPart::COUNT];
        let nan = [f64::NAN; 7];
        let input = |q: &'static [f64], dt_s: f64| ControllerInput {
            q,
            qd: &[0.0; 7],
            hand_in_world: None,
            body_capsules_in_world: &body,
            receiving_side: Side::Right,
            time: TimeNs(0),
            dt_s,
            sensing: HumanSensing::EXACT,
        };
        assert!(input(&PAPER_Q0_RAD, 0.03).is_valid_for(&model, &data, &output));
        assert!(!input(&PAPER_Q0_RAD[..6], 0.03).is_valid_for(&model, &data, &output));
        assert!(!input(&PAPER_Q0_RAD, 0.0).is_valid_for(&model, &data, &output));
        assert!(!input(&PAPER_Q0_RAD, f64::INFINITY).is_valid_for(&model, &data, &output));
        let q_nan = ControllerInput {
            q: &nan,
            ..input(&PAPER_Q0_RAD, 0.03)
        };
        assert!(!q_nan.is_valid_for(&model, &data, &output));
        let wrong_output = ControllerOutput::zeroed(6, model.capsules.len());
        assert!(!input(&PAPER_Q0_RAD, 0.03).is_valid_for(&model, &data, &wrong_output));
    }
}
