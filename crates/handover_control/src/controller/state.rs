//! The controller's memory between ticks, explicit so that a step can be replayed.

use handover_core::{BodyPart, Capsule, HandOverPhase, Point3, TimeNs, UnitQuaternion, Vector3};

use crate::config::MAX_HAND_OVER_CONFIRM_TICKS;
use crate::predict::ReachPredictor;

/// Memory carried from tick to tick (explicit, so a step can be replayed).
#[derive(Debug, Clone, PartialEq)]
pub struct ControllerState {
    /// φ_h: the desired tool orientation, the tool's orientation at the first step after
    /// construction or [`Controller::reset`](super::Controller::reset) (the paper: "equal to
    /// the initial value").
    pub desired_orientation: Option<UnitQuaternion>,
    /// Previous hand position and its time, for the human speed.
    pub previous_hand: Option<(Point3, TimeNs)>,
    /// Previous body capsules and their time, for the human approach speed.
    pub previous_body: Option<([Option<Capsule>; BodyPart::COUNT], TimeNs)>,
    /// The meeting sphere (index) in which the hand-over was latched, and the hand position
    /// at the latch (m, world), if any.
    pub hand_over_latched: Option<(usize, Point3)>,
    /// Recent hand–tool distances (m) while hand and tool shared meeting sphere
    /// `hand_over_streak_sphere`, newest at `(hand_over_streak − 1) % 16`, for the averaged
    /// hand-over test.
    pub hand_over_distances_m: [f64; MAX_HAND_OVER_CONFIRM_TICKS],
    /// Number of consecutive ticks recorded in `hand_over_distances_m`.
    pub hand_over_streak: usize,
    /// The sphere of the current streak.
    pub hand_over_streak_sphere: Option<usize>,
    /// Consecutive ticks of the hold with a certain hand outside the declaration's sphere.
    pub hand_outside_ticks: usize,
    /// When the hand-over was declared (the hold timeout counts from here).
    pub hand_over_latched_at: Option<TimeNs>,
    /// The hand-over phase.
    pub phase: HandOverPhase,
    /// When the current phase began (the declaration for `hand_over` and `hold`).
    pub phase_since: Option<TimeNs>,
    /// Since when a single sensor has been the only source (`None` with both or none).
    pub single_view_since: Option<TimeNs>,
    /// The tool position at the first step after construction or [`crate::Controller::reset`]:
    /// where the retreat goes.
    pub home_position: Option<Point3>,
    /// The online reach predictor (predictive mode only).
    pub predictor: ReachPredictor,
    /// The predictive approach's meeting zone, with its hysteresis
    /// ([`crate::MEETING_ZONE_HYSTERESIS_M`]), as of the previous tick if that was an
    /// approach tick that reached the anticipation; false after any other tick (a missing or
    /// uncertain hand, a declaration, another phase) and on entering a phase (predictive mode
    /// only).
    pub in_meeting_zone: bool,
    /// The predictive approach's "none of them" latch, as the count of
    /// `anticipation::reach_toward_none_ticks`: the current reach is decided toward none of
    /// the meeting spheres once it reaches [`crate::TOWARD_NONE_CONFIRM_TICKS`]; 0 between
    /// reaches (predictive mode only).
    pub reach_toward_none_ticks: u32,
    /// The reach (`ReachPredictor::reaches_begun`) that `reach_toward_none_ticks` counts
    /// for: a new reach starts the count from 0, also one begun at once after another.
    pub reach_toward_none_reach: u64,
    /// The minimum-jerk speed profile's last commanded linear velocity (m/s) and its
    /// change per second (m/s²); zero after a brake.
    pub profile_velocity_m_s: Vector3,
    /// See `profile_velocity_m_s`.
    pub profile_acceleration_m_s2: Vector3,
}

impl Default for ControllerState {
    fn default() -> Self {
        Self {
            desired_orientation: None,
            previous_hand: None,
            previous_body: None,
            hand_over_latched: None,
            hand_over_distances_m: [f64::INFINITY; MAX_HAND_OVER_CONFIRM_TICKS],
            hand_over_streak: 0,
            hand_over_streak_sphere: None,
            hand_outside_ticks: 0,
            hand_over_latched_at: None,
            phase: HandOverPhase::Approach,
            phase_since: None,
            single_view_since: None,
            home_position: None,
            predictor: ReachPredictor::default(),
            in_meeting_zone: false,
            reach_toward_none_ticks: 0,
            reach_toward_none_reach: 0,
            profile_velocity_m_s: Vector3::zeros(),
            profile_acceleration_m_s2: Vector3::zeros(),
        }
    }
}
