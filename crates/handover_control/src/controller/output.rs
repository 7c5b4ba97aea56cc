//! The output of one tick: the command, the status and every term kept apart.

use handover_core::{
    BodyPart, ControlStatus, HandOverPhase, Point3, Twist, UnitQuaternion, Vector3,
};
use nalgebra::DVector;

use crate::predict::ReachPrediction;

/// The closest robot-link / body-part pair.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ClosestPair {
    /// Index of the link capsule in `ArmModel::capsules`.
    pub link: usize,
    /// The body part.
    pub part: BodyPart,
    /// Surface distance (m): axis distance minus both radii (negative = overlap).
    pub distance_m: f64,
    /// Closest point on the link axis (m, world).
    pub on_link: Point3,
    /// Closest point on the body-part axis (m, world).
    pub on_body: Point3,
}

/// The repulsion acting on one link capsule this tick.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct LinkTerm {
    /// Surface distance (m) to the closest repelling body part (∞ when none).
    pub distance_m: f64,
    /// Repulsive speed v_rep(d) (m/s), 0 outside the influence distance.
    pub repulsion_m_s: f64,
    /// Unit direction of the push (from the body toward the link), world.
    pub direction: Vector3,
}

impl LinkTerm {
    /// No body part in reach: distance ∞, no repulsion.
    pub(super) const NONE: LinkTerm = LinkTerm {
        distance_m: f64::INFINITY,
        repulsion_m_s: 0.0,
        direction: Vector3::new(0.0, 0.0, 0.0),
    };
}

/// ISO/TS 15066 speed-and-separation monitoring of this tick (research reproduction, not a
/// safety function).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct SsmReport {
    /// S_p (m) for the final command.
    pub protective_distance_m: f64,
    /// Minimum separation − S_p (m); `None` without a body.
    pub margin_m: Option<f64>,
    /// Human approach speed v_h (m/s) used (measured, or the assumed one).
    pub human_speed_m_s: f64,
    /// True when v_h was measured from consecutive positions.
    pub human_speed_measured: bool,
    /// Speed of the hand (m/s) from consecutive hand positions; `None` on the first sample.
    pub hand_speed_m_s: Option<f64>,
    /// Robot speed toward the human v_r (m/s, ≥ 0) of the final command.
    pub robot_speed_m_s: f64,
    /// Factor applied to the command by the `scale_speed` mode (1 = none).
    pub scale: f64,
}

/// Every term of the command, kept separately for plots and tests.
#[derive(Debug, Clone, PartialEq)]
pub struct ControlTerms {
    /// Following twist `C [e_p; e_o]` with the linear part capped (Table 1 line 6).
    pub follow_twist: Twist,
    /// Repulsive linear velocity of the tool p_dot_ea (m/s, world; Table 1 line 7).
    pub avoidance_velocity_m_s: Vector3,
    /// The twist actually inverted: follow + avoidance, linear part capped (line 8).
    pub task_twist: Twist,
    /// Per link capsule: the repulsion (all modes report it; only `whole_arm` uses the
    /// non-tool links).
    pub links: Vec<LinkTerm>,
    /// Number of non-tool links pushed in `whole_arm` mode.
    pub whole_arm_active_links: usize,
    /// True when the pushes conflicted and only the closest link's push was kept.
    pub whole_arm_critical_only: bool,
    /// Joint velocity of the null-space terms (centring + whole-arm push), rad/s.
    pub null_space_qd: DVector<f64>,
    /// Whole-arm part of `null_space_qd`, rad/s (zero in other modes).
    pub whole_arm_qd: DVector<f64>,
    /// Factor of the TCP cap on the task twist's linear part (1 = not capped).
    pub tcp_cap_scale: f64,
    /// Common factor of the joint-speed-limit scaling.
    pub joint_speed_scale: f64,
    /// Common factor of the final TCP check on `J q̇`.
    pub final_tcp_scale: f64,
    /// Number of joints saturated by the braking bounds.
    pub saturated_joints: usize,
    /// Smallest singular value of the tip Jacobian when it is below the threshold ε
    /// (exact); otherwise a certified lower bound ≥ ε (see the damping stage).
    pub sigma_min: f64,
    /// Damping λ used.
    pub damping: f64,
}

/// The controller's decision for one tick.
#[derive(Debug, Clone, PartialEq)]
pub struct ControllerOutput {
    /// Joint-velocity command (rad/s), length = dof.
    pub qd_cmd: DVector<f64>,
    /// The rule that governed the command (priority order of [`ControlStatus`]).
    pub status: ControlStatus,
    /// True when the TCP cap or a joint speed limit scaled the command.
    pub speed_capped: bool,
    /// The terms.
    pub terms: ControlTerms,
    /// Tool (flange) position (m, world).
    pub tool_in_world: Point3,
    /// Tool orientation (world).
    pub tool_rotation: UnitQuaternion,
    /// |p_h − p_e| (m); `None` without a hand.
    pub hand_tool_distance_m: Option<f64>,
    /// Minimum link–body surface distance (m), excluding the receiving hand and forearm while
    /// the hand is inside a meeting sphere; `None` without a body.
    pub min_body_distance_m: Option<f64>,
    /// The pair realising `min_body_distance_m`.
    pub closest_pair: Option<ClosestPair>,
    /// Speed and separation monitoring.
    pub ssm: SsmReport,
    /// |e_o| (dimensionless, sin of half the angle) of this tick.
    pub orientation_error_norm: f64,
    /// True if the hand is inside a meeting sphere (the receiving limb does not repel).
    pub in_hand_over_zone: bool,
    /// The hand-over phase after this tick.
    pub phase: HandOverPhase,
    /// The stop distance of this tick (m): `R_H + k σ_hand` while following, 0 in the
    /// retreat, NaN while braking.
    pub stop_distance_m: f64,
    /// The reach prediction of this tick (predictive mode only; `None` otherwise).
    pub prediction: Option<ReachPrediction>,
    /// True when the tool followed the prediction (not the sensed hand) this tick.
    pub following_prediction: bool,
}

impl ControllerOutput {
    /// The output before the first tick: `dof` zero joint velocities, `capsules` default
    /// link terms, status `StaleInput`. Allocates (once, at construction).
    pub(super) fn zeroed(dof: usize, capsules: usize) -> Self {
        let zeros = DVector::zeros(dof);
        Self {
            qd_cmd: zeros.clone(),
            status: ControlStatus::StaleInput,
            speed_capped: false,
            terms: ControlTerms {
                follow_twist: Twist::default(),
                avoidance_velocity_m_s: Vector3::zeros(),
                task_twist: Twist::default(),
                links: vec![LinkTerm::default(); capsules],
                whole_arm_active_links: 0,
                whole_arm_critical_only: false,
                null_space_qd: zeros.clone(),
                whole_arm_qd: zeros,
                tcp_cap_scale: 1.0,
                joint_speed_scale: 1.0,
                final_tcp_scale: 1.0,
                saturated_joints: 0,
                sigma_min: 0.0,
                damping: 0.0,
            },
            tool_in_world: Point3::origin(),
            tool_rotation: UnitQuaternion::identity(),
            hand_tool_distance_m: None,
            min_body_distance_m: None,
            closest_pair: None,
            ssm: SsmReport::default(),
            orientation_error_norm: 0.0,
            in_hand_over_zone: false,
            phase: HandOverPhase::Approach,
            stop_distance_m: f64::NAN,
            prediction: None,
            following_prediction: false,
        }
    }

    /// Resets every field to "nothing computed yet" (zero command, `StaleInput`, scales 1,
    /// link distances ∞) without allocating; the first thing a tick does.
    pub(super) fn clear(&mut self) {
        self.qd_cmd.fill(0.0);
        self.status = ControlStatus::StaleInput;
        self.speed_capped = false;
        let t = &mut self.terms;
        t.follow_twist = Twist::default();
        t.avoidance_velocity_m_s = Vector3::zeros();
        t.task_twist = Twist::default();
        t.links.fill(LinkTerm::NONE);
        t.whole_arm_active_links = 0;
        t.whole_arm_critical_only = false;
        t.null_space_qd.fill(0.0);
        t.whole_arm_qd.fill(0.0);
        t.tcp_cap_scale = 1.0;
        t.joint_speed_scale = 1.0;
        t.final_tcp_scale = 1.0;
        t.saturated_joints = 0;
        t.sigma_min = 0.0;
        t.damping = 0.0;
        self.hand_tool_distance_m = None;
        self.min_body_distance_m = None;
        self.closest_pair = None;
        self.ssm = SsmReport {
            scale: 1.0,
            ..SsmReport::default()
        };
        self.orientation_error_norm = 0.0;
        self.in_hand_over_zone = false;
        self.stop_distance_m = f64::NAN;
        self.prediction = None;
        self.following_prediction = false;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn clear_restores_the_zeroed_output_except_the_pose_and_link_distances() {
        let mut out = ControllerOutput::zeroed(7, 8);
        let fresh = out.clone();
        out.qd_cmd.fill(1.0);
        out.status = ControlStatus::Following;
        out.terms.links[3].repulsion_m_s = 0.2;
        out.terms.tcp_cap_scale = 0.5;
        out.ssm.margin_m = Some(0.3);
        out.in_hand_over_zone = true;
        out.clear();
        assert!(out.terms.links.iter().all(|l| *l == LinkTerm::NONE));
        assert_eq!(out.ssm.scale, 1.0);
        out.terms.links.fill(LinkTerm::default());
        out.ssm.scale = 0.0;
        assert_eq!(out.stop_distance_m.is_nan(), fresh.stop_distance_m.is_nan());
        out.stop_distance_m = 0.0;
        let mut fresh = fresh;
        fresh.stop_distance_m = 0.0;
        assert_eq!(out, fresh);
    }
}
