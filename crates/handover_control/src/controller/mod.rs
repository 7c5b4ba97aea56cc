//! The per-tick controller: explicit state, preallocated scratch, one `step` per sample.
//!
//! [`Controller::step_with_state`] is a recipe of stages, one file each, in the order of
//! the paper's Table 1 (Melchiorre et al. 2018); every stage documents what it reads and
//! writes, and is unit-tested on its own:
//!
//! | file | stage | Table 1 |
//! |---|---|---|
//! | `input.rs` | `ControllerInput::is_valid_for` (validation, up front) | — |
//! | `kinematics.rs` | `direct_kinematics`: p_e, φ_e, e_o | line 4 |
//! | `gating.rs` | `observe_hand`: p_h, in the hand-over zone? | — |
//! | `distances.rs` | `link_body_distances`: closest body part per link | input of line 7 |
//! | `avoidance.rs` | `link_repulsions`: v_rep(d) n̂ per link | input of line 7 |
//! | `ssm.rs` | `human_speeds`, `remember_human`: v_h, hand speed | — |
//! | `gating.rs` | `gate`, `update_hand_over_latch`: p_h ∈ V_OS, V_MP, latch | lines 5, 12 |
//! | `following.rs` | `hand_following`: v_f = C [e_p; e_o] | line 6 |
//! | `avoidance.rs` | `tool_avoidance_velocity`: ṗ_ea | line 7 |
//! | `sum.rs` | `task_twist`: v = cap(v_f + ṗ_ea) | line 8 |
//! | `damping.rs` | `adaptive_damping`: λ² from σ_min | eq. 5 |
//! | `whole_arm.rs` | `WholeArm::push_links`: z_wa (beyond the paper) | — |
//! | `null_space.rs` | `null_space_input`: z = k (q0 − q) + z_wa | eq. 5 |
//! | `joint_limits.rs` | `braking_bounds` | — |
//! | `solve.rs` | `Solver::solve`: q̇ = J⁺_λ v + N z, saturation | eq. 5 |
//! | `joint_limits.rs` | `joint_speed_limits` | — |
//! | `tcp_cap.rs` | `TcpCap::check`: cap on the command and the servo's motion | — |
//! | `ssm.rs` | `separation_monitoring`: S_p, margin, `scale_speed` | — |
//! | `status.rs` | `zero_if_not_finite`, `decide_status` | — |
//!
//! The state between ticks is `state.rs`, the output (the command and every term) is
//! `output.rs`; the stages share nothing else.

mod anticipation;
mod avoidance;
mod braking;
mod damping;
mod distances;
mod following;
mod gating;
mod input;
mod joint_limits;
mod kinematics;
mod null_space;
mod output;
mod solve;
mod ssm;
mod state;
mod status;
mod sum;
mod tcp_cap;
mod whole_arm;

pub use anticipation::{
    MEETING_ZONE_HYSTERESIS_M, NO_MEETING_SPHERE_MARGIN_M, NO_MEETING_SPHERE_MIN_LEAD_M,
    REQUIRED_BODY_PART, TOWARD_NONE_CONFIRM_TICKS, heading_for_no_meeting_sphere,
};
pub use input::{ControllerInput, HumanSensing};
pub use output::{ClosestPair, ControlTerms, ControllerOutput, LinkTerm, SsmReport};
pub use state::ControllerState;
pub use tcp_cap::TCP_CAP_MARGIN;

use handover_core::{ControlStatus, Workspace};
use handover_robot::{ArmData, ArmModel, forward_kinematics, jacobian_at_tip};
use nalgebra::DVector;

use crate::config::{ControlError, ControllerMode, ControllerParams, SpeedProfile};
use gating::{Gate, GateInput};
use joint_limits::JointSpeedBounds;
use solve::{DlsTask, Solver};
use status::StatusFlags;
use tcp_cap::{ServoPrediction, TcpCap};
use whole_arm::WholeArm;

/// Preallocated per-tick scratch, one part per stage that needs one.
#[derive(Debug, Clone)]
struct Scratch {
    /// The closest body part of each link capsule (distances stage).
    closest_per_link: Vec<Option<ClosestPair>>,
    /// Whole-arm pushes.
    whole_arm: WholeArm,
    /// z, the null-space input (rad/s).
    null_space_input: DVector<f64>,
    /// Braking bounds on q̇ (rad/s).
    bounds: JointSpeedBounds,
    /// Damped least squares with saturation.
    solver: Solver,
    /// Final TCP check.
    tcp_cap: TcpCap,
}

/// The hand-following controller (see the crate docs for the law and the rules).
#[derive(Debug, Clone)]
pub struct Controller {
    params: ControllerParams,
    workspace: Workspace,
    /// The explicit state used by [`Controller::step`].
    pub state: ControllerState,
    tool_capsule: Option<usize>,
    scratch: Scratch,
    output: ControllerOutput,
}

/// Extra relative margin (2 %) of the final TCP check while the arm is near a singularity
/// (σ_min below the damping threshold): a random-placement campaign found one tick at 1.04 %
/// over the cap there with the usual 0.2 % margin alone.
pub const NEAR_SINGULAR_TCP_MARGIN: f64 = 0.02;

/// The actual TCP speed |(J q̇)_lin| (m/s) of joint velocity `qd` (rad/s).
fn tcp_speed_m_s(jacobian: &nalgebra::Matrix6xX<f64>, qd: &[f64]) -> f64 {
    let mut v = handover_core::Vector3::zeros();
    for (i, w) in qd.iter().enumerate() {
        v += jacobian.fixed_view::<3, 1>(0, i) * *w;
    }
    v.norm()
}

/// The brake of a tick (`Gate::Brake`, or a `Gate::Hold` that nothing moves): the
/// minimum-jerk profile's memory zeroed, the braking command, `status`, and
/// speed-and-separation monitoring.
fn brake_tick(
    p: &ControllerParams,
    model: &ArmModel,
    data: &mut ArmData,
    state: &mut ControllerState,
    input: &ControllerInput<'_>,
    status: ControlStatus,
    out: &mut ControllerOutput,
) {
    state.profile_velocity_m_s = handover_core::Vector3::zeros();
    state.profile_acceleration_m_s2 = handover_core::Vector3::zeros();
    let fallback = p.joint_limits.fallback_acceleration_rad_s2;
    braking::brake(model, input.qd, fallback, input.dt_s, &mut out.qd_cmd);
    out.status = status;
    let gain = p.uncertainty.ssm_sigma_gain;
    ssm::separation_monitoring(out, &p.ssm, &input.sensing, gain, data, model);
}

impl Controller {
    /// A controller for `model` with validated `params` in `workspace` (V_OS, V_MP, R_H).
    ///
    /// # Errors
    /// [`ControlError::WrongLength`] if `q0_rad` does not match the arm,
    /// [`ControlError::MissingSpeedLimit`] if a joint has no speed limit,
    /// [`ControlError::Workspace`] if `workspace.validate()` fails.
    pub fn new(
        model: &ArmModel,
        params: ControllerParams,
        workspace: Workspace,
    ) -> Result<Self, ControlError> {
        let n = model.dof();
        if params.q0_rad.len() != n {
            return Err(ControlError::WrongLength {
                field: "q0_rad".into(),
                expected: n,
                got: params.q0_rad.len(),
            });
        }
        if let Some(j) = model.joints.iter().find(|j| j.limits.velocity.is_none()) {
            return Err(ControlError::MissingSpeedLimit {
                joint: j.name.clone(),
            });
        }
        workspace.validate()?;
        let ncap = model.capsules.len();
        // The tool capsule is the last capsule attached to the last joint frame.
        let tool_capsule = model.capsules.iter().rposition(|c| c.frame == n);
        Ok(Self {
            params,
            workspace,
            state: ControllerState::default(),
            tool_capsule,
            scratch: Scratch {
                closest_per_link: vec![None; ncap],
                whole_arm: WholeArm::new(n, tool_capsule),
                null_space_input: DVector::zeros(n),
                bounds: JointSpeedBounds::new(n),
                solver: Solver::new(n),
                tcp_cap: TcpCap::new(model),
            },
            output: ControllerOutput::zeroed(n, ncap),
        })
    }

    /// The parameters.
    pub fn params(&self) -> &ControllerParams {
        &self.params
    }

    /// The workspace (V_OS, V_MP, R_H, table).
    pub fn workspace(&self) -> &Workspace {
        &self.workspace
    }

    /// The last output.
    pub fn output(&self) -> &ControllerOutput {
        &self.output
    }

    /// Forgets all memory and captures the desired orientation from configuration `q`
    /// (the tool's orientation there). `q` must have length dof.
    pub fn reset(&mut self, model: &ArmModel, data: &mut ArmData, q: &[f64]) {
        self.state = ControllerState::default();
        if q.len() == model.dof() && q.iter().all(|x| x.is_finite()) {
            forward_kinematics(model, data, q);
            self.state.desired_orientation = Some(data.base_from_tip.rotation);
        }
    }

    /// One tick with the controller's own [`Controller::state`].
    pub fn step(
        &mut self,
        model: &ArmModel,
        data: &mut ArmData,
        input: &ControllerInput<'_>,
    ) -> &ControllerOutput {
        // The state is borrowed in place beside the other fields (it holds the predictor's
        // sample buffers, about 5 KB: moving it out and back each tick costs more than the
        // rest of the bookkeeping).
        let (mut parts, state) = self.split();
        parts.step(model, data, state, input);
        parts.output
    }

    /// One tick with an explicit `state` (read and updated). Does not allocate.
    ///
    /// Invalid input (wrong lengths, non-finite values, `dt_s ≤ 0`) gives a zero command
    /// with status `StaleInput`, never a panic; so does a non-finite result.
    pub fn step_with_state(
        &mut self,
        model: &ArmModel,
        data: &mut ArmData,
        state: &mut ControllerState,
        input: &ControllerInput<'_>,
    ) -> &ControllerOutput {
        let (mut parts, _) = self.split();
        parts.step(model, data, state, input);
        parts.output
    }

    /// The fields a step reads and writes, beside the controller's own state.
    fn split(&mut self) -> (Parts<'_>, &mut ControllerState) {
        let Self {
            params,
            workspace,
            state,
            tool_capsule,
            scratch,
            output,
        } = self;
        let parts = Parts {
            params,
            workspace,
            tool_capsule: *tool_capsule,
            scratch,
            output,
        };
        (parts, state)
    }
}

/// The controller's fields but its state, borrowed for one step.
struct Parts<'c> {
    params: &'c ControllerParams,
    workspace: &'c Workspace,
    tool_capsule: Option<usize>,
    scratch: &'c mut Scratch,
    output: &'c mut ControllerOutput,
}

impl Parts<'_> {
    /// The body of [`Controller::step_with_state`].
    fn step(
        &mut self,
        model: &ArmModel,
        data: &mut ArmData,
        state: &mut ControllerState,
        input: &ControllerInput<'_>,
    ) {
        self.output.clear();
        if !input.is_valid_for(model, data, self.output) {
            return;
        }
        let Self {
            params: p,
            workspace: ws,
            tool_capsule,
            scratch: sc,
            output: out,
        } = self;
        let (p, ws): (&ControllerParams, &Workspace) = (p, ws);

        // Line 4: direct kinematics, p_e, φ_e and e_o.
        let tool = kinematics::direct_kinematics(model, data, input.q, state, out);
        // The human: p_h, the link–body distances and repulsions, the speeds.
        let hand = gating::observe_hand(input.hand_in_world, ws, &tool.position, out);
        distances::link_body_distances(
            &data.capsules_in_base,
            input,
            &mut sc.closest_per_link,
            out,
        );
        avoidance::link_repulsions(
            &p.avoidance.repulsion,
            &sc.closest_per_link,
            &mut out.terms.links,
        );
        // Predictive mode: the reach prediction from the sensed hand (module `predict`).
        if p.mode == ControllerMode::Predictive {
            let t_s = input.time.as_secs_f64();
            out.prediction = state
                .predictor
                .observe(t_s, hand, &ws.meeting_spheres, &p.predictive)
                .copied();
        }
        ssm::human_speeds(state, input, hand, p.ssm.assumed_human_speed_m_s, out);
        ssm::remember_human(state, input, hand);

        // Lines 5 and 12, as phases: follow while p_h ∈ V_OS and the hand-over is not
        // declared; brake to a standstill otherwise.
        let jacobian = jacobian_at_tip(model, data);
        let gate_input = GateInput {
            hand,
            tool: &tool.position,
            tcp_speed_m_s: tcp_speed_m_s(jacobian, input.qd),
            sensing: &input.sensing,
            now: input.time,
            min_body_distance_m: out.min_body_distance_m,
            body_capsules: input.body_capsules_in_world,
        };
        let gate = gating::gate(state, p, ws, &gate_input);
        out.phase = state.phase;
        let (target, stop_distance_m, cap_m_s, retreating, hold) = match gate {
            Gate::Follow {
                target,
                stop_distance_m,
                cap_m_s,
                retreating,
                predicted,
            } => {
                out.following_prediction = predicted;
                (target, stop_distance_m, cap_m_s, retreating, None)
            }
            Gate::Hold {
                target,
                stop_distance_m,
                cap_m_s,
                status,
            } => (target, stop_distance_m, cap_m_s, false, Some(status)),
            Gate::Brake(status) => {
                brake_tick(p, model, data, state, input, status, out);
                return;
            }
        };
        out.stop_distance_m = stop_distance_m;
        // Line 6: hand following (in a hold, only its back-off).
        let follow_scale =
            following::hand_following(p, stop_distance_m, cap_m_s, &target, &tool, &mut out.terms);
        let backing_off = hold.is_some()
            && following::back_off_only(stop_distance_m, &target, &tool.position, &mut out.terms);
        if hold.is_some() {
            state.profile_velocity_m_s = handover_core::Vector3::zeros();
            state.profile_acceleration_m_s2 = handover_core::Vector3::zeros();
        } else if p.speed_profile == SpeedProfile::MinimumJerk {
            following::minimum_jerk_profile(
                state,
                stop_distance_m,
                cap_m_s,
                &target,
                &tool.position,
                input.dt_s,
                &mut out.terms,
            );
        }
        // Line 7: collision avoidance at the tool.
        let avoid = avoidance::tool_avoidance_velocity(
            &p.avoidance,
            *tool_capsule,
            &target,
            &tool.position,
            out,
        );
        // Line 8: sum, capped again.
        sum::task_twist(follow_scale, cap_m_s, &mut out.terms);

        // Eq. 5, inverse kinematics: q̇ = J⁺_λ v + N z within the braking bounds.
        let jacobian = &data.jacobian_tip;
        let damping = damping::adaptive_damping(&p.damping, jacobian, &mut out.terms);
        let pushed = sc.whole_arm.push_links(
            model,
            data,
            &p.avoidance,
            &sc.closest_per_link,
            damping.lambda2,
            &mut out.terms,
        );
        // A hold that nothing moves (no back-off, no avoidance above the status threshold, no
        // whole-arm push) is a brake with its status.
        let avoiding = avoid.norm() > p.avoidance.status_threshold_m_s || pushed;
        if let Some(status) = hold
            && !backing_off
            && !avoiding
        {
            out.terms.follow_twist = handover_core::Twist::default();
            out.terms.avoidance_velocity_m_s = handover_core::Vector3::zeros();
            out.terms.task_twist = handover_core::Twist::default();
            brake_tick(p, model, data, state, input, status, out);
            return;
        }
        null_space::null_space_input(p, input.q, &out.terms, &mut sc.null_space_input);
        joint_limits::braking_bounds(model, &p.joint_limits, input.q, input.dt_s, &mut sc.bounds);
        let dls = DlsTask {
            jacobian: &data.jacobian_tip,
            twist: out.terms.task_twist.to_vector6(),
            null_space_input: &sc.null_space_input,
            lambda2: damping.lambda2,
            max_lambda2: p.damping.max_damping * p.damping.max_damping,
        };
        let (qd_cmd, null_space_qd) = (&mut out.qd_cmd, &mut out.terms.null_space_qd);
        out.terms.saturated_joints = sc.solver.solve(&dls, &sc.bounds, qd_cmd, null_space_qd);

        // Speed limits: the joints, then the TCP on the motion the servo will make.
        out.terms.joint_speed_scale = joint_limits::joint_speed_limits(model, &mut out.qd_cmd);
        let servo = ServoPrediction::of_tick(model, input, p);
        // Near a singularity the Jacobian turns fast within a tick, so the tool's speed
        // between the two checked ends of the tick can exceed both: a larger margin there.
        let check_cap_m_s = if damping.near_singular {
            cap_m_s * (1.0 - NEAR_SINGULAR_TCP_MARGIN)
        } else {
            cap_m_s
        };
        sc.tcp_cap
            .check(&data.jacobian_tip, servo, check_cap_m_s, &sc.bounds, out);

        // ISO/TS 15066 speed and separation monitoring, then the status.
        let gain = p.uncertainty.ssm_sigma_gain;
        let ssm_scale = ssm::separation_monitoring(out, &p.ssm, &input.sensing, gain, data, model);
        out.status = if status::zero_if_not_finite(&mut out.qd_cmd) {
            ControlStatus::StaleInput
        } else {
            status::decide_status(&StatusFlags {
                retreating,
                separation_limited: ssm_scale < 1.0,
                at_joint_limit: out.terms.saturated_joints > 0,
                near_singular: damping.near_singular,
                avoiding,
                speed_capped: out.speed_capped,
            })
        };
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use handover_core::{BodyPart, Point3, Side, TimeNs};
    use handover_robot::PAPER_Q0_RAD;

    #[test]
    fn new_validates_the_workspace_and_keeps_the_source() {
        let model = ArmModel::iiwa14();
        let ws = Workspace {
            hand_stop_distance_m: -0.1,
            ..Workspace::default()
        };
        let e = Controller::new(&model, ControllerParams::default(), ws).unwrap_err();
        assert!(matches!(e, ControlError::Workspace(_)), "{e:?}");
        let source = std::error::Error::source(&e).expect("the workspace error is the source");
        assert!(
            source
                .to_string()
                .starts_with("workspace.hand_stop_distance_m = -0.1")
        );
        let mut params = ControllerParams::default();
        params.q0_rad.pop();
        let e = Controller::new(&model, params, Workspace::default()).unwrap_err();
        assert!(matches!(
            e,
            ControlError::WrongLength {
                expected: 7,
                got: 6,
                ..
            }
        ));
        let c = Controller::new(&model, ControllerParams::default(), Workspace::default()).unwrap();
        assert_eq!(c.workspace(), &Workspace::default());
    }

    #[test]
    fn replaying_a_tick_from_the_same_state_gives_the_same_output() {
        let model = ArmModel::iiwa14();
        let mut data = model.new_data();
        let mut ctrl =
            Controller::new(&model, ControllerParams::default(), Workspace::default()).unwrap();
        let body = crate::test_support::person_capsules(1.0, Point3::new(0.5, 0.1, 0.7));
        let input = ControllerInput {
            q: &PAPER_Q0_RAD,
            qd: &[0.0; 7],
            hand_in_world: Some(Point3::new(0.5, 0.1, 0.7)),
            body_capsules_in_world: &body,
            receiving_side: Side::Right,
            time: TimeNs(0),
            dt_s: 1.0 / 30.0,
            sensing: HumanSensing::EXACT,
        };
        let mut state = ControllerState::default();
        let first = ctrl
            .step_with_state(&model, &mut data, &mut state.clone(), &input)
            .clone();
        let again = ctrl
            .step_with_state(&model, &mut data, &mut state, &input)
            .clone();
        assert_eq!(first, again);
        assert!(first.status.is_moving());
        assert_eq!(
            first.terms.links.len(),
            BodyPart::COUNT.min(model.capsules.len())
        );
    }
}
