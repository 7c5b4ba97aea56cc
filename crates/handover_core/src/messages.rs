//! Messages that cross crate boundaries once per tick.
//!
//! Algorithm crates depend on these types rather than on each other's internals (the
//! message-passing style of Drake's systems and Rerun's archetypes): the controller reports a [`ControlStatus`], fusion a
//! [`FusionStatus`], and the simulator (or the live runner) writes one [`TickRecord`] per
//! tick, which metrics, figures and replays read.

use crate::body::Skeleton;
use crate::math::{Point3, UnitQuaternion};

/// The rule that governed the controller's command in one tick (the paper's Table 1, plus
/// the safety layers added here). When several apply, the first in this list wins.
#[derive(
    Debug,
    Clone,
    Copy,
    PartialEq,
    Eq,
    PartialOrd,
    Ord,
    Hash,
    Default,
    serde::Serialize,
    serde::Deserialize,
)]
#[serde(rename_all = "snake_case")]
pub enum ControlStatus {
    /// No fresh human data (missing or stale): the robot brakes to a standstill and holds.
    #[default]
    StaleInput,
    /// The sensed hand is too uncertain (σ_hand above the hold threshold): the robot brakes
    /// to a standstill and holds.
    UncertainInput,
    /// The hand is outside the operational sphere V_OS: brake and hold (Table 1 line 12).
    OutsideOperationalSpace,
    /// The hand-over was declared (hand and tool in the same meeting sphere, the tool at the
    /// stop distance on robust evidence): phases `hand_over` and `hold`, the robot brakes to
    /// a standstill and holds there.
    HandOverReached,
    /// After the hold: back to the start pose at the gentle retreat speed (phase `retreat`).
    Retreating,
    /// The speed-and-separation monitor scaled the command down (ISO/TS 15066 mode).
    SeparationLimited,
    /// A joint is at (or braking before) its position limit.
    AtJointLimit,
    /// The arm is close to a singularity (damping dominates the inverse).
    NearSingularity,
    /// The repulsion from the body changed the command noticeably.
    Avoiding,
    /// The TCP speed cap (0.25 m/s by default) or a joint speed limit scaled the command.
    SpeedCapped,
    /// Plain hand following (Table 1 lines 6–11).
    Following,
}

impl ControlStatus {
    /// All statuses in priority order.
    pub const ALL: [ControlStatus; 11] = [
        ControlStatus::StaleInput,
        ControlStatus::UncertainInput,
        ControlStatus::OutsideOperationalSpace,
        ControlStatus::HandOverReached,
        ControlStatus::Retreating,
        ControlStatus::SeparationLimited,
        ControlStatus::AtJointLimit,
        ControlStatus::NearSingularity,
        ControlStatus::Avoiding,
        ControlStatus::SpeedCapped,
        ControlStatus::Following,
    ];

    /// The snake-case name used in CSV and JSON (`speed_capped`).
    pub fn name(self) -> &'static str {
        match self {
            ControlStatus::StaleInput => "stale_input",
            ControlStatus::UncertainInput => "uncertain_input",
            ControlStatus::OutsideOperationalSpace => "outside_operational_space",
            ControlStatus::HandOverReached => "hand_over_reached",
            ControlStatus::Retreating => "retreating",
            ControlStatus::SeparationLimited => "separation_limited",
            ControlStatus::AtJointLimit => "at_joint_limit",
            ControlStatus::NearSingularity => "near_singularity",
            ControlStatus::Avoiding => "avoiding",
            ControlStatus::SpeedCapped => "speed_capped",
            ControlStatus::Following => "following",
        }
    }

    /// Parses [`ControlStatus::name`].
    pub fn from_name(name: &str) -> Option<Self> {
        Self::ALL.iter().copied().find(|s| s.name() == name)
    }

    /// True for the statuses under which the robot brakes to a standstill and holds (its stop
    /// ramp): stale or uncertain input, the hand outside V_OS, the hand-over.
    pub fn is_braking(self) -> bool {
        matches!(
            self,
            ControlStatus::StaleInput
                | ControlStatus::UncertainInput
                | ControlStatus::OutsideOperationalSpace
                | ControlStatus::HandOverReached
        )
    }

    /// True when the command may move the robot toward the hand.
    pub fn is_moving(self) -> bool {
        !matches!(
            self,
            ControlStatus::StaleInput
                | ControlStatus::UncertainInput
                | ControlStatus::OutsideOperationalSpace
                | ControlStatus::HandOverReached
        )
    }
}

/// The phase of the hand-over: approach → hand-over → hold → retreat.
///
/// - `approach`: the robot follows the hand (or waits, gated by V_OS and the input's
///   uncertainty) until the hand-over is declared;
/// - `hand_over`: declared; the robot brakes to a standstill;
/// - `hold`: at a standstill (TCP speed ≤ the hold speed), until the hand leaves the meeting
///   sphere or the hold timeout;
/// - `retreat`: back to the start pose at a gentle speed; once there, and the hand has left
///   the hand-over zone, the cycle starts again with `approach`.
#[derive(
    Debug,
    Clone,
    Copy,
    PartialEq,
    Eq,
    PartialOrd,
    Ord,
    Hash,
    Default,
    serde::Serialize,
    serde::Deserialize,
)]
#[serde(rename_all = "snake_case")]
pub enum HandOverPhase {
    /// Following the hand toward the meeting point.
    #[default]
    Approach,
    /// Declared; braking to a standstill.
    HandOver,
    /// Holding still while the person takes or gives the object.
    Hold,
    /// Returning to the start pose.
    Retreat,
}

impl HandOverPhase {
    /// All phases in order.
    pub const ALL: [HandOverPhase; 4] = [
        HandOverPhase::Approach,
        HandOverPhase::HandOver,
        HandOverPhase::Hold,
        HandOverPhase::Retreat,
    ];

    /// The snake-case name used in CSV and JSON (`hand_over`).
    pub fn name(self) -> &'static str {
        match self {
            HandOverPhase::Approach => "approach",
            HandOverPhase::HandOver => "hand_over",
            HandOverPhase::Hold => "hold",
            HandOverPhase::Retreat => "retreat",
        }
    }
}

/// Which sensors contributed to a fused skeleton.
#[derive(
    Debug,
    Clone,
    Copy,
    PartialEq,
    Eq,
    PartialOrd,
    Ord,
    Hash,
    Default,
    serde::Serialize,
    serde::Deserialize,
)]
#[serde(rename_all = "snake_case")]
pub enum FusionStatus {
    /// Both sensors, fused by the bone-length-constrained solve.
    Both,
    /// Only sensor A was fresh.
    OnlyA,
    /// Only sensor B was fresh.
    OnlyB,
    /// Neither sensor was fresh: the output must not move the robot.
    #[default]
    Stale,
}

/// Wall-clock compute time of each pipeline stage in one tick (ns). Measured only; never
/// fed back into results.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, serde::Serialize, serde::Deserialize)]
pub struct StageTimesNs {
    /// Producing the sensor views (virtual Kinects).
    pub sensors_ns: u64,
    /// Duplex fusion.
    pub fusion_ns: u64,
    /// Hand target and body capsules.
    pub human_ns: u64,
    /// Controller (following, avoidance, limits, SSM).
    pub control_ns: u64,
    /// Servo model integration.
    pub servo_ns: u64,
}

/// Everything recorded about one tick, in the world frame F_R (m, rad, s).
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct TickRecord {
    /// Tick index from 0.
    pub tick: u64,
    /// Simulation time (s) = tick / rate.
    pub t_s: f64,
    /// The true hand position (from the recording), world frame.
    pub hand_true_in_world: Point3,
    /// The hand position the controller used (fused), or `None` when stale.
    pub hand_in_world: Option<Point3>,
    /// Tool (TCP) position, world frame.
    pub tool_in_world: Point3,
    /// Tool orientation, world frame.
    pub tool_rotation_in_world: UnitQuaternion,
    /// Distance between the **true** hand and the tool (m).
    pub distance_m: f64,
    /// Distance between the sensed (fused) hand the controller used and the tool (m), `None`
    /// when it had none.
    pub sensed_distance_m: Option<f64>,
    /// The fused hand's uncertainty σ (m, half the 95 % error radius); 0 with ideal sensing,
    /// `None` without a sensed hand.
    pub hand_sigma_m: Option<f64>,
    /// Joint positions (rad or m), actual, after the servo step.
    pub q: Vec<f64>,
    /// Joint velocities, actual, after the servo step.
    pub qd: Vec<f64>,
    /// Origins of the link frames, base first, tip last (for drawing the arm).
    pub link_origins_in_world: Vec<Point3>,
    /// Actual TCP linear speed (m/s).
    pub tcp_speed_m_s: f64,
    /// Minimum surface distance robot–body (m), excluding the receiving hand and forearm in
    /// the hand-over zone.
    pub min_body_distance_m: f64,
    /// Minimum surface distance between the robot's link capsules and the **true** body's
    /// capsules (m), with the same exclusion of the receiving hand and forearm while the true
    /// hand is in the hand-over zone.
    pub true_min_body_distance_m: f64,
    /// True when the true hand is inside a meeting sphere (the hand-over zone).
    pub true_hand_in_zone: bool,
    /// ISO/TS 15066 margin: separation − protective separation distance S_p (m).
    pub ssm_margin_m: f64,
    /// The rule that governed the command.
    pub status: ControlStatus,
    /// The hand-over phase.
    pub phase: HandOverPhase,
    /// True when the TCP cap or a joint speed limit scaled the command.
    pub speed_capped: bool,
    /// The fused skeleton (world frame) the controller saw.
    pub fused: Skeleton,
    /// Fusion status.
    pub fusion_status: FusionStatus,
    /// Per-stage compute times.
    pub stage_times: StageTimesNs,
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn status_names_round_trip() {
        for s in ControlStatus::ALL {
            assert_eq!(ControlStatus::from_name(s.name()), Some(s));
        }
        assert!(ControlStatus::Following.is_moving());
        assert!(!ControlStatus::StaleInput.is_moving());
    }
}
