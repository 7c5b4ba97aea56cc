//! Controller configuration (`*Config`, as written by people, serde) and its validated form
//! (`*Params`, what the algorithm reads): a config is checked once, by
//! `ControllerParams::try_from`, and the algorithm never sees an unchecked value.
//!
//! Every key carries its SI unit in its name. [`ControllerConfig::default`] is the paper's
//! Table 2 (Melchiorre et al. 2018): C = 10 s⁻¹, 0.25 m/s, q0 = [π/4, −π/6, 0, −π/3, 0, π/3,
//! 0]; the workspace values of Table 2 (R_OS = 0.82 m, R_MP = 0.2 m, R_H = 0.1 m) are
//! [`handover_core::Workspace`]'s, given to [`Controller::new`](crate::Controller::new).
//! Everything else is documented where it is defined.

use handover_core::WorkspaceError;
use handover_robot::{DEFAULT_DAMPING, DEFAULT_SERVO_TIME_CONSTANT_S, PAPER_Q0_RAD};

/// Errors of this crate: an invalid configuration or a model the controller cannot drive.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum ControlError {
    /// A numeric key is outside its valid range (or not finite).
    #[error("{field} = {value}, must be {requirement}")]
    InvalidValue {
        /// The dotted key path, e.g. `avoidance.repulsion.rho_m`.
        field: String,
        /// The offending value.
        value: f64,
        /// What it must satisfy.
        requirement: &'static str,
    },
    /// A list has the wrong length for the arm.
    #[error("{field} has {got} entries, the arm has {expected} joints")]
    WrongLength {
        /// The key path.
        field: String,
        /// Joints of the arm.
        expected: usize,
        /// Entries given.
        got: usize,
    },
    /// A joint of the arm has no speed limit: the controller cannot keep speeds bounded.
    #[error("joint {joint} has no speed limit; give one before controlling the arm")]
    MissingSpeedLimit {
        /// The joint name.
        joint: String,
    },
    /// The workspace (V_OS, V_MP, R_H) is invalid; the source names the key and the value.
    #[error("invalid workspace")]
    Workspace(#[from] WorkspaceError),
}

/// Largest `hand_over_confirm_ticks` (the size of the controller's distance history).
pub const MAX_HAND_OVER_CONFIRM_TICKS: usize = 16;

/// How "hand-over reached" is decided (see the crate docs, *Hand-over rule*).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum HandOverRule {
    /// Default. Latched when hand and tool are inside the same meeting sphere V_MP **and**
    /// the hand–tool distance is at most `R_H + hand_over_tolerance_m`; this reproduces the
    /// paper's "the hand-over happens in all cases at the distance R_H = 0.1 m".
    #[default]
    SameMeetingSphereAtStopDistance,
    /// Table 1 line 5 read literally: hold as soon as both are inside the same V_MP (the tool
    /// then stops up to 2 R_MP from the hand; kept for comparison).
    SameMeetingSphere,
}

/// Magnitude law of the repulsive velocity as a function of the surface distance `d` (m)
/// between a robot capsule and a body capsule. The paper takes its law from Mauro et al.
/// 2018 without stating its formula or constants, so the default is Flacco et al.'s (ICRA
/// 2012), a published law of the same kind (a repulsive speed that falls off with distance).
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(tag = "law", rename_all = "snake_case", deny_unknown_fields)]
pub enum RepulsionLaw {
    /// Flacco, Kröger, De Luca, Khatib, ICRA 2012:
    /// `v(d) = V_max / (1 + exp((2 d / ρ − 1) α))`, so `v(0) = 0.9975 V_max`,
    /// `v(ρ/2) = 0.5 V_max`, `v(ρ) = 0.0025 V_max`. Distances beyond 2ρ (where
    /// `v < 1.6e-8 V_max`) are ignored.
    FlaccoSigmoid {
        /// V_max (m/s), > 0. Default 0.25 m/s, equal to the TCP cap, so that near contact
        /// the repulsion can almost cancel a full-speed approach.
        max_speed_m_s: f64,
        /// ρ (m), > 0: the distance where the speed has fallen to 0.25 %. Default 0.4 m
        /// (Flacco's value, in two public implementations).
        rho_m: f64,
        /// α (dimensionless), > 0: steepness. Default 6 (Flacco's value).
        alpha: f64,
    },
    /// Khatib-type (1986) law `v(d) = η (1/d − 1/d₀) / d²` for `d < d₀`, 0 beyond, capped
    /// at `max_speed_m_s` (and at the cap for `d ≤ 0`).
    Khatib {
        /// η (m⁴/s), > 0.
        gain_m4_s: f64,
        /// d₀ (m), > 0: influence distance.
        influence_m: f64,
        /// Cap on the speed (m/s), > 0.
        max_speed_m_s: f64,
    },
}

impl Default for RepulsionLaw {
    fn default() -> Self {
        RepulsionLaw::FlaccoSigmoid {
            max_speed_m_s: 0.25,
            rho_m: 0.4,
            alpha: 6.0,
        }
    }
}

/// Where the repulsion acts.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum AvoidanceMode {
    /// No repulsion (distances and SSM are still computed and reported).
    Off,
    /// The paper (Table 1 line 8): one repulsive linear velocity of the tool, added to the
    /// following velocity before the inverse kinematics.
    #[default]
    Paper,
    /// Beyond the paper: the tool term as in `paper`, plus every other link's closest point
    /// pushed away through its point Jacobian, projected into the null space of the hand
    /// task (which keeps priority); on the 7-joint iiwa this moves the elbow.
    WholeArm,
}

/// Potential-field collision avoidance (paper §3.2).
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct AvoidanceConfig {
    /// `off`, `paper` (default) or `whole_arm`.
    pub mode: AvoidanceMode,
    /// The magnitude law (table with key `law`).
    pub repulsion: RepulsionLaw,
    /// Damping ε (m) of the per-link null-space push `N g v / (|g|² + ε²)`, `g = J_pᵀ n`,
    /// which bounds it where the link point barely moves (near the base). > 0; default 0.05 m.
    pub whole_arm_damping_m: f64,
    /// A repulsive speed above this (m/s) sets the status `Avoiding`. ≥ 0; default 0.005.
    pub status_threshold_m_s: f64,
    /// Inside the hand-over zone, drop the part of the tool's repulsion that points against
    /// the approach to the hand (`v_a ← v_a − min(0, v_a·ĥ) ĥ`), so the body behind the
    /// receiving hand steers the tool but cannot hold it short of R_H. Default true: without
    /// it, a body part within ρ of the tool at R_H (the upper arm or trunk of a person with a
    /// bent arm) balances the following term `C (d − R_H)` a few millimetres to centimetres
    /// short of R_H, and the hand-over is never reached. Outside the zone it has no effect.
    pub approach_priority_in_hand_over_zone: bool,
}

impl Default for AvoidanceConfig {
    fn default() -> Self {
        Self {
            mode: AvoidanceMode::Paper,
            repulsion: RepulsionLaw::default(),
            whole_arm_damping_m: 0.05,
            status_threshold_m_s: 0.005,
            approach_priority_in_hand_over_zone: true,
        }
    }
}

/// What the speed-and-separation monitor does with its result.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum SsmMode {
    /// Default: compute and log S_p and the margin only (the paper's behaviour is unchanged).
    #[default]
    MonitorOnly,
    /// Scale the whole joint-velocity command down so that the margin stays ≥ 0
    /// (status `SeparationLimited`); stop when no speed keeps it.
    ScaleSpeed,
}

/// ISO/TS 15066:2016 §5.5.4.2.3 speed and separation monitoring: the protective separation
/// distance `S_p = S_h + S_r + S_s + C + Z_d + Z_r`, here with both speeds constant over the
/// reaction time T_r and the stopping time T_s and a uniform deceleration while stopping
/// (`S_h = v_h (T_r + T_s)`, `S_r = v_r T_r`, `S_s = v_r T_s / 2`):
///
/// ```text
/// S_p = v_h (T_r + T_s) + v_r T_r + v_r T_s / 2 + C + Z_d + Z_r,   T_r = reaction + sensor latency
/// ```
///
/// **Research reproduction, not a safety function**: the inputs (Kinect skeleton, a
/// simulated robot) are not safety-rated, and the defaults are assumptions, not measured
/// stopping data.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct SsmConfig {
    /// `monitor_only` (default) or `scale_speed`.
    pub mode: SsmMode,
    /// Robot system reaction time (s), ≥ 0. Default 0.1 s (about three 33 ms control ticks).
    pub reaction_time_s: f64,
    /// Sensing latency (s), ≥ 0, added to T_r. Default 0.067 s: two Kinect frames
    /// (the latency is not published; §6.4 of the notes).
    pub sensor_latency_s: f64,
    /// Robot stopping time T_s (s), ≥ 0. Default 0.25 s (assumed stop-1 time at 0.25 m/s;
    /// not a KUKA datasheet value). The stopping distance is `v_r T_s / 2` (linear ramp).
    pub stopping_time_s: f64,
    /// Intrusion distance C (m), ≥ 0. Default 0: the body capsule radii already contain the
    /// limbs (ISO 13855's `C = 8 (d − 14) mm` is for optical protective devices).
    pub intrusion_distance_m: f64,
    /// Human position uncertainty Z_d (m), ≥ 0. Default 0.05 m (Kinect skeleton joints).
    pub human_uncertainty_m: f64,
    /// Robot position uncertainty Z_r (m), ≥ 0. Default 0.01 m.
    pub robot_uncertainty_m: f64,
    /// Human approach speed (m/s) used when it cannot be measured (first tick, no previous
    /// body): ISO 13855's 1.6 m/s. ≥ 0.
    pub assumed_human_speed_m_s: f64,
}

impl Default for SsmConfig {
    fn default() -> Self {
        Self {
            mode: SsmMode::MonitorOnly,
            reaction_time_s: 0.1,
            sensor_latency_s: 0.067,
            stopping_time_s: 0.25,
            intrusion_distance_m: 0.0,
            human_uncertainty_m: 0.05,
            robot_uncertainty_m: 0.01,
            assumed_human_speed_m_s: 1.6,
        }
    }
}

/// Joint position limits: braking before them.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct JointLimitConfig {
    /// Braking starts so as to stop this far (rad) inside each position limit, ≥ 0.
    /// Default 0.05 rad (2.9°), which also absorbs the servo lag (about `v τ`).
    pub braking_margin_rad: f64,
    /// Deceleration (rad/s²) for joints without an acceleration limit, > 0. Default 5.
    pub fallback_acceleration_rad_s2: f64,
}

impl Default for JointLimitConfig {
    fn default() -> Self {
        Self {
            braking_margin_rad: 0.05,
            fallback_acceleration_rad_s2: 5.0,
        }
    }
}

/// Damped least squares with adaptive damping (Nakamura & Hanafusa 1986; Maciejewski & Klein
/// 1988): `λ² = λ_max² (1 − (σ_min/ε)²)` when `σ_min < ε`, else `λ² = λ_min²`.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct DampingConfig {
    /// λ_max (dimensionless, mixed m/rad rows), > 0. Default 0.05 (`handover_robot::DEFAULT_DAMPING`).
    pub max_damping: f64,
    /// λ_min ≥ 0, always present (keeps the factorisation well posed). Default 1e-3.
    pub min_damping: f64,
    /// ε: σ_min below this sets `NearSingularity` and ramps the damping in. > 0. Default 0.05.
    pub singular_value_threshold: f64,
}

impl Default for DampingConfig {
    fn default() -> Self {
        Self {
            max_damping: DEFAULT_DAMPING,
            min_damping: 1e-3,
            singular_value_threshold: 0.05,
        }
    }
}

/// How the controller answers the sensed hand's uncertainty σ_hand (m, half the 95 % error
/// radius, as fusion reports it; TOML `[controller.uncertainty]`).
///
/// - **Stop distance**: the tool stops at `R_H + k σ_hand` from the sensed hand
///   (`k = stop_sigma_gain`), so that the true hand is at least R_H away in 95 % of frames.
/// - **Approach speed**: the TCP cap is scaled by
///   `s(σ) = clamp((σ_hold − σ) / (σ_hold − σ_full), 0, 1)`: full speed up to `full_speed_sigma_m`,
///   zero at `hold_sigma_m`.
/// - **Hold**: at `σ_hand ≥ hold_sigma_m` the robot brakes and holds (`uncertain_input`).
/// - **Declaration**: the hand-over is declared only with `σ_hand ≤ max_hand_over_sigma_m`,
///   on two views that agree (hand points at most `max_view_disagreement_m` apart) or, on a
///   single sensor, after `single_view_steady_s` of that sensor alone.
/// - **Separation monitoring**: Z_d = `ssm_sigma_gain` σ of the body part closest to the
///   robot (instead of the constant `ssm.human_uncertainty_m`, which is used only when no σ
///   is given).
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct InputUncertaintyConfig {
    /// k (dimensionless, ≥ 0) of the stop distance `R_H + k σ_hand`. Default 2.
    pub stop_sigma_gain: f64,
    /// σ_hand (m, ≥ 0) up to which the approach runs at the full TCP cap. Default 0.03.
    pub full_speed_sigma_m: f64,
    /// σ_hand (m, > `full_speed_sigma_m`) at which the robot holds still. Default 0.08.
    pub hold_sigma_m: f64,
    /// Largest σ_hand (m, > 0) with which a hand-over may be declared. Default 0.04.
    pub max_hand_over_sigma_m: f64,
    /// Time (s, ≥ 0) a single sensor must have been the only source before a hand-over is
    /// declared on it. Default 0.5.
    pub single_view_steady_s: f64,
    /// Largest distance (m, > 0) between the two views' hand points with which a hand-over
    /// may be declared on both views: the views must agree. Default 0.1 (2.5 × the 4 cm
    /// per-axis offset of an inferred Kinect joint; 5 cm delayed hand-overs at the hip-level
    /// meeting points, where one view often infers the hand).
    pub max_view_disagreement_m: f64,
    /// k (dimensionless, ≥ 0) of the separation monitor's Z_d = k σ_part. Default 2.
    pub ssm_sigma_gain: f64,
}

impl Default for InputUncertaintyConfig {
    fn default() -> Self {
        Self {
            stop_sigma_gain: 2.0,
            full_speed_sigma_m: 0.03,
            hold_sigma_m: 0.08,
            max_hand_over_sigma_m: 0.04,
            single_view_steady_s: 0.5,
            max_view_disagreement_m: 0.1,
            ssm_sigma_gain: 2.0,
        }
    }
}

impl InputUncertaintyConfig {
    /// The TCP-cap factor s(σ) ∈ [0, 1] (see the type docs).
    pub fn speed_factor(&self, sigma_m: f64) -> f64 {
        ((self.hold_sigma_m - sigma_m) / (self.hold_sigma_m - self.full_speed_sigma_m))
            .clamp(0.0, 1.0)
    }
}

/// The phases after the declaration (TOML `[controller.phases]`, see
/// [`handover_core::HandOverPhase`]).
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct PhaseConfig {
    /// TCP speed (m/s, > 0) below which the braking `hand_over` phase becomes `hold`.
    /// Default 0.005 (5 mm/s).
    pub hold_speed_m_s: f64,
    /// Longest hold (s, > 0) before the retreat when the hand stays. Default 3.
    pub hold_timeout_s: f64,
    /// TCP speed cap (m/s, > 0) of the retreat to the start pose. Default 0.1.
    pub retreat_speed_m_s: f64,
    /// The start pose counts as reached within this distance (m, > 0). Default 0.01.
    pub home_tolerance_m: f64,
}

impl Default for PhaseConfig {
    fn default() -> Self {
        Self {
            hold_speed_m_s: 0.005,
            hold_timeout_s: 3.0,
            retreat_speed_m_s: 0.1,
            home_tolerance_m: 0.01,
        }
    }
}

/// Which controller runs (scenario key `[controller] mode`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ControllerMode {
    /// Default: the paper's law, which reacts to the sensed hand only (Melchiorre et al.
    /// 2018): the tool starts at q0, brakes while the hand is outside V_OS and follows it
    /// inside.
    #[default]
    Reactive,
    /// Anticipation (the paper's future work): the tool waits at the ready point
    /// (`predictive.ready_point_m`, the ready pose replaces q0), predicts the reach online
    /// ([`crate::ReachPredictor`]) and moves toward the predicted hand-over point once the
    /// prediction's confidence reaches `predictive.min_confidence`; inside V_MP it follows
    /// the sensed hand as the reactive law does. Every limit of the reactive mode stays.
    Predictive,
}

impl ControllerMode {
    /// The scenario's name of the mode (`reactive`, `predictive`).
    pub fn name(self) -> &'static str {
        match self {
            ControllerMode::Reactive => "reactive",
            ControllerMode::Predictive => "predictive",
        }
    }
}

/// The tool's speed profile toward its target (scenario key `[controller] speed_profile`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum SpeedProfile {
    /// Default: the paper's `v = C e_p`, capped at `max_tcp_speed_m_s` (a plateau at the cap
    /// and an exponential tail with time constant 1/C).
    #[default]
    Paper,
    /// A human-like bell-shaped profile: every tick the linear velocity is that of the
    /// minimum-jerk quintic (Flash & Hogan 1985) from the tool's position, the last commanded
    /// velocity and acceleration to the stop point at rest, over
    /// `D = max(0.2 s, 1.875 |Δ| / v_max)` (the quintic's peak speed
    /// `1.875 |Δ| / D` from rest is then at most the cap), re-planned each tick (Hoff &
    /// Arbib 1993), then capped at `max_tcp_speed_m_s` like the paper's.
    MinimumJerk,
}

/// The predictive mode (TOML `[controller.predictive]`); read only with `mode = "predictive"`.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct PredictiveConfig {
    /// The ready (standby) point of the tool (m, world): where it waits while the person is
    /// in view but not reaching, and where the retreat returns; the ready pose
    /// ([`crate::ready_configuration`]) puts the tool there. Default (0.45, 0.0, 0.60): on the
    /// robot's side of the four default meeting spheres, 0.27 m from the two upper centers
    /// and 0.40 m from the two lower ones (between them in y, at the upper ones' height, 0.15
    /// m nearer the robot than their plane x = 0.6 m) and outside all of them. A person
    /// standing behind the table edge lifts the hand from below the table top and sweeps the
    /// hand and forearm up in front of the spheres, so the point must stay out of that path:
    /// at (0.50, 0.0, 0.45) test 1's rising hand passed 0.03 m from the waiting arm, which at
    /// 0.25 m/s cannot get out of the way of a 0.4 s reach. From (0.45, 0.0, 0.60) the arm
    /// standing still stays at least `body_guard_m` from the true body of every default
    /// reach at every speed (`handover_sim`'s `tests/predictive.rs`; closest 0.135 m, test 1,
    /// against 0.125 m from the earlier (0.40, 0.0, 0.46)), and a person at rest is farther
    /// from it than the protective separation distance at rest (`tests/experiment.rs`). Being
    /// nearer the spheres and level with the upper ones, it shortens the way to a hand that
    /// rises past the lower sphere to the upper one (test 1 at 1.0 T: 0.59 T of wait against
    /// 1.23 T from the earlier point).
    pub ready_point_m: [f64; 3],
    /// Confidence (0–1) of the predicted meeting volume (the named sphere and those connected
    /// to it by overlaps, `ReachPrediction::volume_confidence`) from which the tool moves
    /// toward the predicted hand-over point. Default 0.6.
    pub min_confidence: f64,
    /// Extra stop distance (m, ≥ 0) from a **predicted** hand-over point, added to
    /// `R_H + k σ_hand`: the tool waits a little farther out until the sensed hand is there.
    /// Default 0.02.
    pub prediction_margin_m: f64,
    /// When the sensed hand comes within `stop distance + guard_m` (m, ≥ 0) of the tool, the
    /// tool follows the sensed hand whatever the prediction says (a wrong prediction cannot
    /// hold the tool in the hand's way) — or, when σ_hand is above
    /// `uncertainty.max_hand_over_sigma_m` (too uncertain to declare a hand-over on), holds
    /// where it is, backing off from the hand to the stop distance and with the avoidance on,
    /// until the hand is certain again. Default 0.10.
    pub guard_m: f64,
    /// Hand speed (m/s, > 0) above which the predictor declares a reach onset (two ticks in
    /// a row). Default 0.15.
    pub onset_speed_m_s: f64,
    /// Distance (m, > 0) from the resting hand beyond which a fast hand counts as a reach
    /// onset; the onset is traced back to the last sample within half of it. Default 0.03.
    pub onset_distance_m: f64,
    /// Hand speed (m/s, > 0, < `onset_speed_m_s`) at which a reach has ended (four ticks in
    /// a row). Default 0.05.
    pub rest_speed_m_s: f64,
    /// σ (m, > 0) of one hand sample about the minimum-jerk model, for the meeting-sphere
    /// likelihoods. Default 0.03.
    pub sample_sigma_m: f64,
    /// TCP speed cap (m/s, > 0) on the way to the ready point. Default 0.1.
    pub ready_speed_m_s: f64,
    /// The prediction (and, outside V_MP, the sensed hand) is followed only while the sensed
    /// body is at least this far (m, ≥ 0) from every link; closer, the tool goes back to the
    /// ready point at the approach's cap (a wrong prediction must not lead the arm into the
    /// person), or holds where it is with the avoidance on when the sensed body is also
    /// within this distance of the ready point itself (the person over it); while the person
    /// is over the ready point the tool never moves there. Default 0.10.
    pub body_guard_m: f64,
    /// The hand-over is declared only on a hand whose mean speed over the last
    /// `hand_over_confirm_ticks` samples is below this (m/s, > 0): the predictive tool can be
    /// at the hand before it stops. Default 0.2 (3.3 cm over 5 ticks, above the fused hand's
    /// frame-to-frame noise).
    pub max_hand_over_hand_speed_m_s: f64,
}

impl Default for PredictiveConfig {
    fn default() -> Self {
        Self {
            ready_point_m: [0.45, 0.0, 0.60],
            min_confidence: 0.6,
            prediction_margin_m: 0.02,
            guard_m: 0.10,
            onset_speed_m_s: 0.15,
            onset_distance_m: 0.03,
            rest_speed_m_s: 0.05,
            sample_sigma_m: 0.03,
            ready_speed_m_s: 0.1,
            body_guard_m: 0.10,
            max_hand_over_hand_speed_m_s: 0.2,
        }
    }
}

/// The whole controller configuration (TOML `controller.toml`). `Default` = Table 2.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ControllerConfig {
    /// C (1/s) of eqs. 3–4, > 0. Table 2: 10.
    pub gain_c_per_s: f64,
    /// Cap on the tool's linear speed (m/s), > 0. Table 2: 0.25 (ISO 10218-1 reduced speed).
    pub max_tcp_speed_m_s: f64,
    /// Hand-over reached within `R_H + hand_over_tolerance_m` (m), ≥ 0. Default 0.003.
    pub hand_over_tolerance_m: f64,
    /// Number of consecutive ticks (1–16) over which the hand–tool distance is averaged for
    /// the stop-distance test of the hand-over rule; hand and tool must share the meeting
    /// sphere in all of them. Default 5 (0.17 s at 30 Hz): a single-frame jump of the fused
    /// hand (an occluded, inferred joint) then cannot end the approach early, while a hand
    /// held still is confirmed within 5 ticks. 1 gives the instantaneous test.
    pub hand_over_confirm_ticks: usize,
    /// How hand-over is decided; default `same_meeting_sphere_at_stop_distance`.
    pub hand_over_rule: HandOverRule,
    /// Joint-centring posture for the null-space task (rad). Default the paper's q0.
    pub q0_rad: Vec<f64>,
    /// Null-space joint-centring gain k (1/s), ≥ 0: `(I − J⁺J) k (q0 − q)`. Default 0.5.
    pub null_space_gain_per_s: f64,
    /// Time constant τ (s) of the first-order servo, ≥ 0, used only to predict the actual
    /// velocity for the final TCP check (`v = α q̇_meas + (1 − α) q̇_cmd`, α = exp(−Δt/τ)), so
    /// that the cap holds on the motion, not only on the command; 0 disables the prediction.
    /// Default 0.05 s = `handover_robot::DEFAULT_SERVO_TIME_CONSTANT_S`.
    ///
    /// Not a TOML key: the servo belongs to the robot, so a scenario sets it once, as
    /// `[servo] time_constant_s`, and the simulator copies it here.
    #[serde(skip)]
    pub servo_time_constant_s: f64,
    /// Damped least squares.
    pub damping: DampingConfig,
    /// Collision avoidance.
    pub avoidance: AvoidanceConfig,
    /// ISO/TS 15066 speed and separation monitoring.
    pub ssm: SsmConfig,
    /// Joint position limit braking.
    pub joint_limits: JointLimitConfig,
    /// The answer to the sensed hand's uncertainty.
    pub uncertainty: InputUncertaintyConfig,
    /// The hold and retreat phases.
    pub phases: PhaseConfig,
    /// `reactive` (default, the paper) or `predictive` ([`ControllerMode`]).
    pub mode: ControllerMode,
    /// `paper` (default) or `minimum_jerk` ([`SpeedProfile`]), in either mode.
    pub speed_profile: SpeedProfile,
    /// The predictive mode's ready point, prediction and thresholds.
    pub predictive: PredictiveConfig,
}

impl Default for ControllerConfig {
    fn default() -> Self {
        Self {
            gain_c_per_s: 10.0,
            max_tcp_speed_m_s: 0.25,
            hand_over_tolerance_m: 0.003,
            hand_over_confirm_ticks: 5,
            hand_over_rule: HandOverRule::default(),
            q0_rad: PAPER_Q0_RAD.to_vec(),
            null_space_gain_per_s: 0.5,
            servo_time_constant_s: DEFAULT_SERVO_TIME_CONSTANT_S,
            damping: DampingConfig::default(),
            avoidance: AvoidanceConfig::default(),
            ssm: SsmConfig::default(),
            joint_limits: JointLimitConfig::default(),
            uncertainty: InputUncertaintyConfig::default(),
            phases: PhaseConfig::default(),
            mode: ControllerMode::default(),
            speed_profile: SpeedProfile::default(),
            predictive: PredictiveConfig::default(),
        }
    }
}

/// Validated controller parameters (built by `TryFrom<ControllerConfig>`); the algorithm
/// reads only these. Field meanings and units are those of [`ControllerConfig`].
#[derive(Debug, Clone, PartialEq)]
pub struct ControllerParams {
    /// C (1/s).
    pub gain_c_per_s: f64,
    /// TCP linear speed cap (m/s).
    pub max_tcp_speed_m_s: f64,
    /// Hand-over tolerance (m).
    pub hand_over_tolerance_m: f64,
    /// Ticks averaged by the hand-over distance test (1–16).
    pub hand_over_confirm_ticks: usize,
    /// Hand-over rule.
    pub hand_over_rule: HandOverRule,
    /// q0 (rad).
    pub q0_rad: Vec<f64>,
    /// k (1/s).
    pub null_space_gain_per_s: f64,
    /// Servo time constant for the TCP prediction (s).
    pub servo_time_constant_s: f64,
    /// Damping.
    pub damping: DampingConfig,
    /// Avoidance.
    pub avoidance: AvoidanceConfig,
    /// SSM.
    pub ssm: SsmConfig,
    /// Joint limits.
    pub joint_limits: JointLimitConfig,
    /// Uncertainty answer.
    pub uncertainty: InputUncertaintyConfig,
    /// Phases.
    pub phases: PhaseConfig,
    /// Controller mode.
    pub mode: ControllerMode,
    /// Speed profile.
    pub speed_profile: SpeedProfile,
    /// Predictive mode.
    pub predictive: PredictiveConfig,
}

impl Default for ControllerParams {
    fn default() -> Self {
        // The default config is valid by construction (checked by a unit test).
        Self::from_valid(ControllerConfig::default())
    }
}

fn check(field: &str, value: f64, ok: bool, requirement: &'static str) -> Result<(), ControlError> {
    if value.is_finite() && ok {
        Ok(())
    } else {
        Err(ControlError::InvalidValue {
            field: field.to_owned(),
            value,
            requirement,
        })
    }
}

fn positive(field: &str, v: f64) -> Result<(), ControlError> {
    check(field, v, v > 0.0, "finite and > 0")
}

fn non_negative(field: &str, v: f64) -> Result<(), ControlError> {
    check(field, v, v >= 0.0, "finite and >= 0")
}

fn finite(field: &str, v: f64) -> Result<(), ControlError> {
    check(field, v, true, "finite")
}

impl ControllerParams {
    fn from_valid(c: ControllerConfig) -> Self {
        Self {
            gain_c_per_s: c.gain_c_per_s,
            max_tcp_speed_m_s: c.max_tcp_speed_m_s,
            hand_over_tolerance_m: c.hand_over_tolerance_m,
            hand_over_confirm_ticks: c.hand_over_confirm_ticks,
            hand_over_rule: c.hand_over_rule,
            q0_rad: c.q0_rad,
            null_space_gain_per_s: c.null_space_gain_per_s,
            servo_time_constant_s: c.servo_time_constant_s,
            damping: c.damping,
            avoidance: c.avoidance,
            ssm: c.ssm,
            joint_limits: c.joint_limits,
            uncertainty: c.uncertainty,
            phases: c.phases,
            mode: c.mode,
            speed_profile: c.speed_profile,
            predictive: c.predictive,
        }
    }
}

impl TryFrom<ControllerConfig> for ControllerParams {
    type Error = ControlError;

    /// Checks every key (finite, signs, ranges); the error names the key and the value.
    fn try_from(c: ControllerConfig) -> Result<Self, ControlError> {
        positive("gain_c_per_s", c.gain_c_per_s)?;
        positive("max_tcp_speed_m_s", c.max_tcp_speed_m_s)?;
        non_negative("hand_over_tolerance_m", c.hand_over_tolerance_m)?;
        if !(1..=MAX_HAND_OVER_CONFIRM_TICKS).contains(&c.hand_over_confirm_ticks) {
            return Err(ControlError::InvalidValue {
                field: "hand_over_confirm_ticks".into(),
                value: c.hand_over_confirm_ticks as f64,
                requirement: "an integer from 1 to 16 (MAX_HAND_OVER_CONFIRM_TICKS)",
            });
        }
        for (i, x) in c.q0_rad.iter().enumerate() {
            finite(&format!("q0_rad[{i}]"), *x)?;
        }
        non_negative("null_space_gain_per_s", c.null_space_gain_per_s)?;
        non_negative("servo_time_constant_s", c.servo_time_constant_s)?;
        positive("damping.max_damping", c.damping.max_damping)?;
        let d = &c.damping;
        check(
            "damping.min_damping",
            d.min_damping,
            d.min_damping >= 0.0 && d.min_damping <= d.max_damping,
            "finite, >= 0 and <= damping.max_damping",
        )?;
        positive(
            "damping.singular_value_threshold",
            c.damping.singular_value_threshold,
        )?;
        match &c.avoidance.repulsion {
            RepulsionLaw::FlaccoSigmoid {
                max_speed_m_s,
                rho_m,
                alpha,
            } => {
                positive("avoidance.repulsion.max_speed_m_s", *max_speed_m_s)?;
                positive("avoidance.repulsion.rho_m", *rho_m)?;
                positive("avoidance.repulsion.alpha", *alpha)?;
            }
            RepulsionLaw::Khatib {
                gain_m4_s,
                influence_m,
                max_speed_m_s,
            } => {
                positive("avoidance.repulsion.gain_m4_s", *gain_m4_s)?;
                positive("avoidance.repulsion.influence_m", *influence_m)?;
                positive("avoidance.repulsion.max_speed_m_s", *max_speed_m_s)?;
            }
        }
        positive(
            "avoidance.whole_arm_damping_m",
            c.avoidance.whole_arm_damping_m,
        )?;
        non_negative(
            "avoidance.status_threshold_m_s",
            c.avoidance.status_threshold_m_s,
        )?;
        let s = &c.ssm;
        non_negative("ssm.reaction_time_s", s.reaction_time_s)?;
        non_negative("ssm.sensor_latency_s", s.sensor_latency_s)?;
        non_negative("ssm.stopping_time_s", s.stopping_time_s)?;
        non_negative("ssm.intrusion_distance_m", s.intrusion_distance_m)?;
        non_negative("ssm.human_uncertainty_m", s.human_uncertainty_m)?;
        non_negative("ssm.robot_uncertainty_m", s.robot_uncertainty_m)?;
        non_negative("ssm.assumed_human_speed_m_s", s.assumed_human_speed_m_s)?;
        non_negative(
            "joint_limits.braking_margin_rad",
            c.joint_limits.braking_margin_rad,
        )?;
        positive(
            "joint_limits.fallback_acceleration_rad_s2",
            c.joint_limits.fallback_acceleration_rad_s2,
        )?;
        let u = &c.uncertainty;
        non_negative("uncertainty.stop_sigma_gain", u.stop_sigma_gain)?;
        non_negative("uncertainty.full_speed_sigma_m", u.full_speed_sigma_m)?;
        check(
            "uncertainty.hold_sigma_m",
            u.hold_sigma_m,
            u.hold_sigma_m > u.full_speed_sigma_m,
            "finite and > uncertainty.full_speed_sigma_m",
        )?;
        positive("uncertainty.max_hand_over_sigma_m", u.max_hand_over_sigma_m)?;
        non_negative("uncertainty.single_view_steady_s", u.single_view_steady_s)?;
        positive(
            "uncertainty.max_view_disagreement_m",
            u.max_view_disagreement_m,
        )?;
        non_negative("uncertainty.ssm_sigma_gain", u.ssm_sigma_gain)?;
        let ph = &c.phases;
        positive("phases.hold_speed_m_s", ph.hold_speed_m_s)?;
        positive("phases.hold_timeout_s", ph.hold_timeout_s)?;
        positive("phases.retreat_speed_m_s", ph.retreat_speed_m_s)?;
        positive("phases.home_tolerance_m", ph.home_tolerance_m)?;
        let pr = &c.predictive;
        for (i, x) in pr.ready_point_m.iter().enumerate() {
            finite(&format!("predictive.ready_point_m[{i}]"), *x)?;
        }
        check(
            "predictive.min_confidence",
            pr.min_confidence,
            (0.0..=1.0).contains(&pr.min_confidence),
            "finite and in [0, 1]",
        )?;
        non_negative("predictive.prediction_margin_m", pr.prediction_margin_m)?;
        non_negative("predictive.guard_m", pr.guard_m)?;
        positive("predictive.onset_speed_m_s", pr.onset_speed_m_s)?;
        positive("predictive.onset_distance_m", pr.onset_distance_m)?;
        check(
            "predictive.rest_speed_m_s",
            pr.rest_speed_m_s,
            pr.rest_speed_m_s > 0.0 && pr.rest_speed_m_s < pr.onset_speed_m_s,
            "finite, > 0 and < predictive.onset_speed_m_s",
        )?;
        positive("predictive.sample_sigma_m", pr.sample_sigma_m)?;
        positive("predictive.ready_speed_m_s", pr.ready_speed_m_s)?;
        non_negative("predictive.body_guard_m", pr.body_guard_m)?;
        positive(
            "predictive.max_hand_over_hand_speed_m_s",
            pr.max_hand_over_hand_speed_m_s,
        )?;
        Ok(Self::from_valid(c))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn default_is_table_2_and_valid() {
        let c = ControllerConfig::default();
        let p = ControllerParams::try_from(c.clone()).unwrap();
        assert_eq!(p, ControllerParams::default());
        assert_eq!(p.gain_c_per_s, 10.0);
        assert_eq!(p.max_tcp_speed_m_s, 0.25);
        assert_eq!(p.q0_rad, PAPER_Q0_RAD.to_vec());
        assert_eq!(p.null_space_gain_per_s, 0.5);
        assert_eq!(p.hand_over_confirm_ticks, 5);
    }

    #[test]
    fn toml_round_trip_and_unknown_keys_rejected() {
        let c = ControllerConfig::default();
        let text = toml::to_string(&c).unwrap();
        let back: ControllerConfig = toml::from_str(&text).unwrap();
        assert_eq!(back, c);
        let bad = text.replace("gain_c_per_s", "gain_c");
        assert!(toml::from_str::<ControllerConfig>(&bad).is_err());
        let khatib = text.replace(
            "law = \"flacco_sigmoid\"\nmax_speed_m_s = 0.25\nrho_m = 0.4\nalpha = 6.0",
            "law = \"khatib\"\ngain_m4_s = 1e-4\ninfluence_m = 0.3\nmax_speed_m_s = 0.2",
        );
        assert_ne!(
            khatib, text,
            "the repulsion table was not found in:\n{text}"
        );
        let k: ControllerConfig = toml::from_str(&khatib).unwrap();
        assert!(matches!(k.avoidance.repulsion, RepulsionLaw::Khatib { .. }));
        let typo = text.replace("rho_m", "rho");
        assert!(toml::from_str::<ControllerConfig>(&typo).is_err());
    }

    #[test]
    fn invalid_values_name_the_field() {
        let mut c = ControllerConfig::default();
        c.avoidance.repulsion = RepulsionLaw::FlaccoSigmoid {
            max_speed_m_s: 0.25,
            rho_m: -1.0,
            alpha: 6.0,
        };
        let e = ControllerParams::try_from(c).unwrap_err();
        assert_eq!(
            e.to_string(),
            "avoidance.repulsion.rho_m = -1, must be finite and > 0"
        );
        let c = ControllerConfig {
            max_tcp_speed_m_s: f64::NAN,
            ..ControllerConfig::default()
        };
        let e = ControllerParams::try_from(c).unwrap_err();
        assert!(e.to_string().starts_with("max_tcp_speed_m_s = NaN"));
        let mut c = ControllerConfig::default();
        c.q0_rad[2] = f64::INFINITY;
        let e = ControllerParams::try_from(c).unwrap_err();
        assert_eq!(e.to_string(), "q0_rad[2] = inf, must be finite");
        let mut c = ControllerConfig::default();
        c.damping.min_damping = 1.0;
        assert!(ControllerParams::try_from(c).is_err());
    }
}
