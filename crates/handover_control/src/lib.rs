//! Hand-following controller of Melchiorre et al. 2018 (ICINCO, §3, Tables 1–2) with
//! potential-field avoidance, joint limits and ISO/TS 15066 speed-and-separation monitoring.
//!
//! # Concepts
//! [`Controller`] holds validated [`ControllerParams`], the validated
//! [`handover_core::Workspace`] (V_OS, the meeting spheres V_MP, R_H), preallocated scratch
//! and the last [`ControllerOutput`]; its memory between ticks is the explicit
//! [`ControllerState`].
//! [`Controller::step`] (or [`Controller::step_with_state`] with a state of your own) runs
//! one Kinect sample and returns the command with every term kept apart ([`ControlTerms`]).
//! Nothing allocates per step. The step is a recipe of named stages in the order of Table 1
//! below (one source file each, under `src/controller/`).
//!
//! # Examples
//! ```
//! use handover_control::{
//!     Controller, ControllerConfig, ControllerInput, ControllerParams, HumanSensing,
//! };
//! use handover_core::{BodyPart, Point3, Side, TimeNs, Workspace};
//! use handover_robot::{ArmModel, PAPER_Q0_RAD};
//!
//! let model = ArmModel::iiwa14();
//! let mut data = model.new_data();
//! let params = ControllerParams::try_from(ControllerConfig::default())?;
//! let mut ctrl = Controller::new(&model, params, Workspace::default())?;
//! let body = [None; BodyPart::COUNT];
//! let input = ControllerInput {
//!     q: &PAPER_Q0_RAD,
//!     qd: &[0.0; 7],
//!     hand_in_world: Some(Point3::new(0.5, 0.0, 0.7)),
//!     body_capsules_in_world: &body,
//!     receiving_side: Side::Right,
//!     time: TimeNs(0),
//!     dt_s: 1.0 / 30.0,
//!     sensing: HumanSensing::EXACT,
//! };
//! let out = ctrl.step(&model, &mut data, &input);
//! assert!(out.status.is_moving());
//! assert!(out.qd_cmd.iter().all(|v| v.is_finite()));
//! # Ok::<(), handover_control::ControlError>(())
//! ```
//!
//! # Units and frames
//! SI everywhere. World = the robot base = the paper's F_R. The tool is the model's tip
//! (the flange for the built-in iiwa).
//!
//! # The law, one tick (Table 1)
//! ```text
//! gating   : no hand → 0 (StaleInput); p_h ∉ V_OS → 0 (OutsideOperationalSpace);
//!            hand-over latched → hold at R_H from the latched p_h (HandOverReached) (5, 12)
//! follow   : d = |p_h − p_e|, ĥ = (p_h − p_e)/d, e_p = (d − R_H) ĥ           (R_H stop)
//!            e_o = η_e ε_d − η_d ε_e − ε_d × ε_e  (Siciliano eq. 3.91, double-cover fix)
//!            v_f = C [e_p; e_o], linear part capped at v_max keeping direction (eqs. 3–4)
//! avoid    : v_a = v_rep(d_tool) n̂  (closest body part to the tool capsule)  (line 7)
//!            v = [cap(v_f,lin + v_a); ω_f]                                    (line 8)
//! inverse  : q̇ = J⁺_λ v + N z,  J⁺_λ = Jᵀ (J Jᵀ + λ² I)⁻¹,  N = I − J⁺_λ J     (eq. 5)
//!            z = k (q0 − q) + Σ_links N-projected pushes (whole_arm mode)
//!            λ² = λ_max² (1 − (σ_min/ε)²) if σ_min < ε, else λ_min²
//! limits   : braking bounds −min(√(2 a d_lo), d_lo/Δt) ≤ q̇_i ≤ min(√(2 a d_hi), d_hi/Δt),
//!            d = distance to (limit − margin); violating joints are saturated and the task
//!            re-solved with the others; then one common factor for the joint speed limits;
//!            then one common factor so that |(J q̇)_lin| ≤ v_max.
//! SSM      : S_p = v_h (T_r + T_s) + v_r T_r + v_r T_s/2 + C + Z_d + Z_r,
//!            margin = d_min − S_p; `scale_speed` mode scales q̇ to keep margin ≥ 0.
//! ```
//!
//! # R_H stop
//! The "target offset" form: the tool is driven to `p_h − R_H ĥ`, i.e. `e_p = (d − R_H) ĥ`.
//! It approaches along the line to the hand and settles exactly at R_H (backing off if the
//! hand comes closer). The orientation loop runs throughout.
//!
//! # Hand-over rule
//! Table 1 line 5 follows "while p_h ∈ V_OS and not (p_e, p_h ∈ V_MP)", yet the paper's
//! result is that "the hand-over happens in all cases at the distance R_H". Read literally,
//! the tool would stop on entering V_MP up to 0.4 m from the hand. So by default
//! ([`HandOverRule::SameMeetingSphereAtStopDistance`]) the hand-over is **reached** when hand
//! and tool are inside the **same** meeting sphere **and** `|p_h − p_e| ≤ R_H + tolerance`
//! (3 mm), the distance averaged over the last `hand_over_confirm_ticks` (5) ticks in that
//! sphere, so that one frame's jump of the sensed hand cannot end the approach. It is then **latched** (`HandOverReached`) until the hand leaves that sphere, or
//! [`Controller::reset`]: the robot holds its hand-over pose, i.e. it keeps regulating to
//! R_H from the hand position frozen at the latch (so the servo's residual motion after the
//! latch is taken back, and the final distance is R_H, not R_H + drift). Inside V_MP but farther than
//! R_H, the robot keeps following. The literal reading is [`HandOverRule::SameMeetingSphere`].
//!
//! # Avoidance
//! Robot link capsules against body capsules with exact segment–segment closest points
//! (Ericson). For each link the closest body part gives a distance d and a direction n̂ (body
//! → link); the magnitude law is Flacco et al. 2012's sigmoid by default, because the
//! paper's own law (Mauro et al. 2018) is not published; a Khatib-type law is the
//! alternative. While the hand is inside any meeting sphere (the hand-over zone), the
//! receiving hand and forearm repel nothing and are left out of `min_body_distance_m`; the
//! rest of the body still repels; by default (`approach_priority_in_hand_over_zone`) it may
//! steer the tool sideways but not push it back along the approach direction ĥ, since a
//! body part within ρ of the tool at R_H would otherwise hold it short of R_H.
//! - `paper`: the tool link's repulsion is added to the following velocity (line 8).
//! - `whole_arm`: in addition, every other moving link within the influence distance is
//!   pushed along n̂ by the minimum-norm joint velocity `g v_rep / (|g|² + ε²)`, `g = J_pᵀ n̂`
//!   (J_p: point Jacobian of the link's closest point); the sum is **projected into the null
//!   space N of the hand task**, so the hand task keeps priority and, with 7 joints and a
//!   6-D task, the push moves the elbow (the self-motion). Because N is symmetric positive
//!   semi-definite, one link's own push never increases its speed toward the body
//!   (`gᵀ N g ≥ 0`); if the summed pushes would move the closest link toward the body, only
//!   that link's push is kept (`whole_arm_critical_only`).
//!
//! # Status
//! One [`handover_core::ControlStatus`] per tick, the first that applies in its priority
//! order: StaleInput, OutsideOperationalSpace, HandOverReached, SeparationLimited,
//! AtJointLimit (a braking bound saturated a joint), NearSingularity (σ_min < ε), Avoiding
//! (tool repulsion above the threshold, or any whole-arm push), SpeedCapped, Following.
//!
//! # Safety
//! The ISO/TS 15066 monitor here is a **research reproduction, not a safety function**.
#![warn(missing_docs)]

mod config;
mod controller;
pub mod predict;
mod ready;
mod terms;
#[doc(hidden)]
pub mod test_support;

pub use config::{
    AvoidanceConfig, AvoidanceMode, ControlError, ControllerConfig, ControllerMode,
    ControllerParams, DampingConfig, HandOverRule, InputUncertaintyConfig, JointLimitConfig,
    MAX_HAND_OVER_CONFIRM_TICKS, PhaseConfig, PredictiveConfig, RepulsionLaw, SpeedProfile,
    SsmConfig, SsmMode,
};
pub use controller::{
    ClosestPair, ControlTerms, Controller, ControllerInput, ControllerOutput, ControllerState,
    HumanSensing, LinkTerm, MEETING_ZONE_HYSTERESIS_M, NO_MEETING_SPHERE_MARGIN_M,
    NO_MEETING_SPHERE_MIN_LEAD_M, REQUIRED_BODY_PART, SsmReport, TCP_CAP_MARGIN,
    TOWARD_NONE_CONFIRM_TICKS, heading_for_no_meeting_sphere,
};
pub use predict::{ReachPrediction, ReachPredictor, minimum_jerk_fraction};
pub use ready::{
    READY_POSE_ITERATIONS, READY_POSE_PULL, READY_POSE_STEP_M, READY_POSE_TOLERANCE_M,
    ready_configuration,
};
pub use terms::{
    cap_norm, protective_distance_affine, protective_distance_m, quaternion_error, ssm_speed_scale,
    stop_offset_error,
};
