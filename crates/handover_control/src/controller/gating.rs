//! Table 1 lines 5 and 12: the hand observation and the gate "while p_h ∈ V_OS and not
//! (p_e, p_h ∈ V_MP)", as the phase machine approach → hand-over → hold → retreat, with the
//! answer to the sensed hand's uncertainty and the declaration on robust evidence (crate
//! docs, *Hand-over rule*).

use handover_core::{
    BodyPart, Capsule, ControlStatus, FusionStatus, HandOverPhase, Point3, TimeNs, Workspace,
};

use super::anticipation;
use super::input::HumanSensing;
use super::output::ControllerOutput;
use super::state::ControllerState;
use crate::config::{ControllerMode, ControllerParams, HandOverRule, MAX_HAND_OVER_CONFIRM_TICKS};

/// The hand target of this tick, if usable: `hand_in_world` when all its coordinates are
/// finite, else `None` (a non-finite hand counts as missing).
///
/// Writes `out.in_hand_over_zone` (p_h inside any meeting sphere V_MP of `workspace`) and
/// `out.hand_tool_distance_m` = |p_h − p_e| (m).
pub(super) fn observe_hand(
    hand_in_world: Option<Point3>,
    workspace: &Workspace,
    tool: &Point3,
    out: &mut ControllerOutput,
) -> Option<Point3> {
    let hand = hand_in_world.filter(|h| h.coords.iter().all(|x| x.is_finite()));
    out.in_hand_over_zone =
        hand.is_some_and(|h| workspace.meeting_spheres.iter().any(|s| s.contains(&h)));
    out.hand_tool_distance_m = hand.map(|h| (h - *tool).norm());
    hand
}

/// What the gate lets through this tick.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(super) enum Gate {
    /// Brake to a standstill with this status (`StaleInput`: no hand; `UncertainInput`:
    /// σ_hand ≥ the hold threshold; `OutsideOperationalSpace`: p_h ∉ V_OS, Table 1 line 12;
    /// `HandOverReached`: the hand-over and hold phases).
    Brake(ControlStatus),
    /// Hold where it is, with the avoidance on (beyond the paper: the predictive approach's
    /// holds). The tool moves toward nothing: of the following term only the back-off
    /// `(d − R) ĥ` from `target` is kept, and only while `d = |target − p_e| < R` =
    /// `stop_distance_m` (m); the tool's and the links' repulsion from the sensed body stay
    /// on, under the TCP cap `cap_m_s` (m/s), the joint limits and speed-and-separation
    /// monitoring. When neither the back-off nor the avoidance acts (the tool avoidance's
    /// speed at most `avoidance.status_threshold_m_s` and no whole-arm push) the tick is a
    /// `Brake(status)`; when one does, the arm yields and the tick reports the moving status
    /// of the stages (`Avoiding`, `SeparationLimited`, ...), so that the robot follows the
    /// command instead of its stop ramp.
    Hold {
        /// The point to keep `stop_distance_m` from (m, world): the sensed hand, or the tool
        /// itself when there is nothing to back off from.
        target: Point3,
        /// The back-off distance (m): `R_H + k σ_hand` from the hand, 0 from the tool.
        stop_distance_m: f64,
        /// The TCP speed cap of this tick (m/s).
        cap_m_s: f64,
        /// The status of the tick when nothing moves it (a braking status).
        status: ControlStatus,
    },
    /// Follow (Table 1 line 5): regulate to `stop_distance_m` from `target` (m, world) with
    /// the TCP capped at `cap_m_s`.
    Follow {
        /// The point to approach (m, world): the sensed hand, or the start pose in the retreat.
        target: Point3,
        /// Distance (m) from `target` at which the tool stops: `R_H + k σ_hand`, 0 in the
        /// retreat.
        stop_distance_m: f64,
        /// The TCP speed cap of this tick (m/s).
        cap_m_s: f64,
        /// True in the retreat phase.
        retreating: bool,
        /// True when `target` is the predicted hand-over point or the ready point
        /// (predictive mode), not the sensed hand or the retreat's home.
        predicted: bool,
    },
}

/// What the gate reads besides the state and parameters.
#[derive(Debug, Clone, Copy)]
pub(super) struct GateInput<'a> {
    /// The hand (m, world), if usable.
    pub hand: Option<Point3>,
    /// The tool position p_e (m, world).
    pub tool: &'a Point3,
    /// The actual TCP speed |(J q̇_meas)_lin| (m/s).
    pub tcp_speed_m_s: f64,
    /// σ_hand (m) and the fusion status.
    pub sensing: &'a HumanSensing<'a>,
    /// Time of this tick.
    pub now: TimeNs,
    /// The sensed body's smallest link distance (m), `None` without a body.
    pub min_body_distance_m: Option<f64>,
    /// The sensed body capsules (m, world), for the predictive mode's ready point.
    pub body_capsules: &'a [Option<Capsule>; BodyPart::COUNT],
}

fn enter(state: &mut ControllerState, phase: HandOverPhase, now: TimeNs) {
    state.phase = phase;
    state.phase_since = Some(now);
    // The meeting zone's hysteresis belongs to one stretch of approach ticks: a new phase
    // starts without it (the hand must be inside a sphere again to count as in the zone).
    state.in_meeting_zone = false;
}

fn seconds_since(since: Option<TimeNs>, now: TimeNs) -> f64 {
    since.map_or(0.0, |t| (now.0 - t.0) as f64 * 1e-9)
}

/// The Table 1 gate as a phase machine (approach → hand-over → hold → retreat, see
/// [`HandOverPhase`]):
/// - **approach**: no hand → `Brake(StaleInput)`; σ_hand ≥ `hold_sigma_m` →
///   `Brake(UncertainInput)`; the streak of [`update_hand_over_latch`] is updated; p_h ∉ V_OS →
///   `Brake(OutsideOperationalSpace)`; a declared hand-over → phase `hand_over` and
///   `Brake(HandOverReached)`; else `Follow` the hand to `R_H + k σ_hand` at the cap
///   `v_max s(σ_hand)`;
/// - **hand_over / hold**: `Brake(HandOverReached)`; `hand_over` becomes `hold` once the TCP
///   speed is ≤ `hold_speed_m_s`; both end in the retreat when a certain hand has been outside
///   the sphere of the declaration for `hand_over_confirm_ticks` ticks, or after
///   `hold_timeout_s` from the declaration;
/// - **retreat**: no hand → `Brake(StaleInput)`; σ_hand ≥ `hold_sigma_m` →
///   `Brake(UncertainInput)`; else `Follow` the start pose (stop
///   distance 0) at `retreat_speed_m_s`; once there and with the hand outside every meeting
///   sphere, back to approach.
pub(super) fn gate(
    state: &mut ControllerState,
    params: &ControllerParams,
    workspace: &Workspace,
    input: &GateInput<'_>,
) -> Gate {
    let now = input.now;
    state.single_view_since = match input.sensing.fusion_status {
        FusionStatus::OnlyA | FusionStatus::OnlyB => state.single_view_since.or(Some(now)),
        _ => None,
    };
    if params.mode == ControllerMode::Predictive {
        (state.reach_toward_none_ticks, state.reach_toward_none_reach) =
            anticipation::reach_toward_none_latch(
                state.reach_toward_none_ticks,
                state.reach_toward_none_reach,
                &state.predictor,
                input.hand.as_ref(),
                workspace,
            );
    }
    if matches!(state.phase, HandOverPhase::HandOver | HandOverPhase::Hold)
        && let Some(gate) = hold(state, params, workspace, input)
    {
        return gate;
    }
    if state.phase == HandOverPhase::Retreat {
        return retreat(state, params, workspace, input);
    }
    approach(state, params, workspace, input)
}

/// The hand-over and hold phases: `Some(Brake(HandOverReached))` while they last, `None`
/// once the retreat begins (the phase is then `retreat`).
fn hold(
    state: &mut ControllerState,
    params: &ControllerParams,
    workspace: &Workspace,
    input: &GateInput<'_>,
) -> Option<Gate> {
    let sphere = state.hand_over_latched.map(|(i, _)| i);
    // The hand has left only when a certain hand (σ below the declaration threshold) is
    // outside the sphere for `hand_over_confirm_ticks` ticks in a row: one bad frame (a swap,
    // an outlier, a jump) cannot end the hold.
    let outside = match (input.hand, sphere) {
        (Some(h), Some(i)) => {
            input.sensing.hand_sigma_m <= params.uncertainty.max_hand_over_sigma_m
                && !workspace
                    .meeting_spheres
                    .get(i)
                    .is_some_and(|s| s.contains(&h))
        }
        _ => false,
    };
    state.hand_outside_ticks = if outside {
        state.hand_outside_ticks + 1
    } else {
        0
    };
    let left = state.hand_outside_ticks >= params.hand_over_confirm_ticks;
    let declared_at = state.hand_over_latched_at.or(state.phase_since);
    if left || seconds_since(declared_at, input.now) >= params.phases.hold_timeout_s {
        state.hand_outside_ticks = 0;
        state.hand_over_latched = None;
        enter(state, HandOverPhase::Retreat, input.now);
        return None;
    }
    if state.phase == HandOverPhase::HandOver && input.tcp_speed_m_s <= params.phases.hold_speed_m_s
    {
        enter(state, HandOverPhase::Hold, input.now);
    }
    Some(Gate::Brake(ControlStatus::HandOverReached))
}

fn retreat(
    state: &mut ControllerState,
    params: &ControllerParams,
    workspace: &Workspace,
    input: &GateInput<'_>,
) -> Gate {
    let Some(hand) = input.hand else {
        return Gate::Brake(ControlStatus::StaleInput);
    };
    // The retreat moves near the person too: it holds still on uncertain input.
    if input.sensing.hand_sigma_m >= params.uncertainty.hold_sigma_m {
        return Gate::Brake(ControlStatus::UncertainInput);
    }
    let home = state.home_position.unwrap_or(*input.tool);
    let in_zone = workspace.meeting_spheres.iter().any(|s| s.contains(&hand));
    if (input.tool - home).norm() <= params.phases.home_tolerance_m && !in_zone {
        enter(state, HandOverPhase::Approach, input.now);
        state.hand_over_streak = 0;
        return approach(state, params, workspace, input);
    }
    Gate::Follow {
        target: home,
        stop_distance_m: 0.0,
        cap_m_s: params
            .phases
            .retreat_speed_m_s
            .min(params.max_tcp_speed_m_s),
        retreating: true,
        predicted: false,
    }
}

fn approach(
    state: &mut ControllerState,
    params: &ControllerParams,
    workspace: &Workspace,
    input: &GateInput<'_>,
) -> Gate {
    // The meeting zone's hysteresis holds only from one approach tick that reached the
    // anticipation to the next: every other tick (an early return below, a tick of another
    // phase, `enter`) leaves it false.
    let was_in_meeting_zone = std::mem::take(&mut state.in_meeting_zone);
    // A missing or uncertain hand also breaks the declaration's streak: the confirm window
    // holds consecutive ticks only.
    let Some(hand) = input.hand else {
        state.hand_over_streak = 0;
        return Gate::Brake(ControlStatus::StaleInput);
    };
    let u = &params.uncertainty;
    let sigma = input.sensing.hand_sigma_m;
    if sigma >= u.hold_sigma_m {
        state.hand_over_streak = 0;
        return Gate::Brake(ControlStatus::UncertainInput);
    }
    let stop_distance_m = workspace.hand_stop_distance_m + u.stop_sigma_gain * sigma;
    let hand_tool_distance_m = (hand - input.tool).norm();
    // The predictive mode can be at the hand before it stops: it declares only on a hand
    // that has (nearly) stopped, so the person is not met mid-reach.
    let still = params.mode != ControllerMode::Predictive
        || state
            .predictor
            .mean_speed_m_s(params.hand_over_confirm_ticks)
            .is_some_and(|v| v <= params.predictive.max_hand_over_hand_speed_m_s);
    // A moving hand breaks the streak too (consecutive still ticks only): else distances from
    // before the motion would make up the declaration's median.
    if !still {
        state.hand_over_streak = 0;
    }
    let declared = still
        && update_hand_over_latch(
            state,
            params,
            workspace,
            &Evidence {
                hand: &hand,
                tool: input.tool,
                hand_tool_distance_m,
                stop_distance_m,
                sigma_m: sigma,
                single_view_s: state
                    .single_view_since
                    .map(|t| seconds_since(Some(t), input.now)),
                view_disagreement_m: input.sensing.hand_view_disagreement_m,
            },
        );
    let cap_m_s = params.max_tcp_speed_m_s * u.speed_factor(sigma);
    let predictive = params.mode == ControllerMode::Predictive;
    let in_operational_space = workspace.operational_sphere.contains(&hand);
    if !in_operational_space {
        if declared {
            state.hand_over_latched = None;
        }
        if !predictive {
            return Gate::Brake(ControlStatus::OutsideOperationalSpace);
        }
    }
    if declared && in_operational_space {
        state.hand_over_latched_at = Some(input.now);
        enter(state, HandOverPhase::HandOver, input.now);
        return Gate::Brake(ControlStatus::HandOverReached);
    }
    let follow_hand = Gate::Follow {
        target: hand,
        stop_distance_m,
        cap_m_s,
        retreating: false,
        predicted: false,
    };
    if predictive {
        state.in_meeting_zone =
            anticipation::in_meeting_zone(was_in_meeting_zone, &hand, workspace);
        return anticipation::anticipate(
            &state.predictor,
            params,
            workspace,
            &anticipation::AnticipationInput {
                hand: &hand,
                tool: input.tool,
                stop_distance_m,
                sigma_m: sigma,
                cap_m_s,
                in_operational_space,
                in_meeting_zone: state.in_meeting_zone,
                min_body_distance_m: input.min_body_distance_m,
                body_capsules: input.body_capsules,
                reach_toward_none: state.reach_toward_none_ticks
                    >= anticipation::TOWARD_NONE_CONFIRM_TICKS,
            },
            follow_hand,
        );
    }
    follow_hand
}

/// The evidence of one tick for the declaration.
#[derive(Debug, Clone, Copy)]
pub(super) struct Evidence<'a> {
    /// The sensed hand (m, world).
    pub hand: &'a Point3,
    /// The tool (m, world).
    pub tool: &'a Point3,
    /// |p_h − p_e| (m).
    pub hand_tool_distance_m: f64,
    /// The stop distance of this tick, `R_H + k σ_hand` (m).
    pub stop_distance_m: f64,
    /// σ_hand (m).
    pub sigma_m: f64,
    /// How long (s) a single sensor has been the only source, `None` with both.
    pub single_view_s: Option<f64>,
    /// The two views' hand points' distance (m), when both report the hand.
    pub view_disagreement_m: Option<f64>,
}

/// The declaration on robust evidence (`state.hand_over_latched`, `hand_over_distances_m`,
/// `hand_over_streak`, `hand_over_streak_sphere`). Returns true on the tick it declares.
///
/// 1. The streak of ticks with hand and tool inside the same meeting sphere (the streak's
///    sphere while it holds both, else the first sphere containing both,
///    [`Workspace::shared_meeting_sphere`]) records the hand–tool distance `d` (m); a tick
///    with the two not both inside the streak's sphere restarts it (in another sphere, or
///    none). Where spheres overlap, hand and tool in both keep the streak going.
/// 2. The hand-over is declared in that sphere, at the current hand position, when the rule
///    holds and the evidence is robust:
///    - `SameMeetingSphere`: at once; `SameMeetingSphereAtStopDistance`: the streak has at
///      least `n = hand_over_confirm_ticks` entries and their **median** (one bad frame
///      cannot pull it) is `≤ stop_distance + hand_over_tolerance_m`;
///    - `σ_hand ≤ max_hand_over_sigma_m`;
///    - both sensors whose hand points agree within `max_view_disagreement_m`, or one sensor
///      alone for at least `single_view_steady_s`.
pub(super) fn update_hand_over_latch(
    state: &mut ControllerState,
    params: &ControllerParams,
    workspace: &Workspace,
    e: &Evidence<'_>,
) -> bool {
    // The streak's sphere as long as it still holds both: where spheres overlap, the first
    // sphere containing both changes as the hand crosses into the other one while both stay
    // in the streak's (test 4 at 1.0 T, predictive: a hand on the upper sphere's surface
    // restarted the streak at its fifth tick).
    let kept = state.hand_over_streak_sphere.filter(|&i| {
        workspace
            .meeting_spheres
            .get(i)
            .is_some_and(|s| s.contains(e.hand) && s.contains(e.tool))
    });
    let same = kept.or_else(|| workspace.shared_meeting_sphere(e.hand, e.tool));
    if same.is_none() || same != state.hand_over_streak_sphere {
        state.hand_over_streak = 0;
    }
    state.hand_over_streak_sphere = same;
    if same.is_some() {
        state.hand_over_distances_m[state.hand_over_streak % MAX_HAND_OVER_CONFIRM_TICKS] =
            e.hand_tool_distance_m;
        state.hand_over_streak += 1;
    }
    let close_enough = match params.hand_over_rule {
        HandOverRule::SameMeetingSphere => true,
        HandOverRule::SameMeetingSphereAtStopDistance => {
            let limit_m = e.stop_distance_m + params.hand_over_tolerance_m;
            median_streak_distance_m(state, params.hand_over_confirm_ticks)
                .is_some_and(|median| median <= limit_m)
        }
    };
    let u = &params.uncertainty;
    let certain = e.sigma_m <= u.max_hand_over_sigma_m;
    let steady = e.single_view_s.is_none_or(|s| s >= u.single_view_steady_s);
    let agreeing = e
        .view_disagreement_m
        .is_none_or(|d| d <= u.max_view_disagreement_m);
    if close_enough
        && certain
        && steady
        && agreeing
        && let Some(i) = same
    {
        state.hand_over_latched = Some((i, *e.hand));
        state.hand_over_streak = 0;
        return true;
    }
    false
}

/// Median (m) of the newest `n` distances of the streak (the mean of the two middle ones for
/// even `n`), `None` while it has fewer than `n`. No allocation: `n ≤ 16`.
fn median_streak_distance_m(state: &ControllerState, n: usize) -> Option<f64> {
    if state.hand_over_streak < n || n == 0 {
        return None;
    }
    let newest = state.hand_over_streak - 1;
    let mut window = [0.0f64; MAX_HAND_OVER_CONFIRM_TICKS];
    for (k, w) in window.iter_mut().take(n).enumerate() {
        *w = state.hand_over_distances_m[(newest - k) % MAX_HAND_OVER_CONFIRM_TICKS];
    }
    let window = &mut window[..n];
    window.sort_unstable_by(f64::total_cmp);
    Some(if n % 2 == 1 {
        window[n / 2]
    } else {
        0.5 * (window[n / 2 - 1] + window[n / 2])
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use handover_core::Vector3;

    fn setup() -> (ControllerState, ControllerParams, Workspace) {
        (
            ControllerState::default(),
            ControllerParams::default(),
            Workspace::default(),
        )
    }

    fn sensing(sigma: f64, fusion_status: FusionStatus) -> HumanSensing<'static> {
        HumanSensing {
            hand_sigma_m: sigma,
            body_part_sigma_m: None,
            fusion_status,
            hand_view_disagreement_m: None,
        }
    }

    /// One gate call at tick `k` (30 Hz).
    fn step(
        state: &mut ControllerState,
        params: &ControllerParams,
        ws: &Workspace,
        hand: Option<Point3>,
        tool: &Point3,
        sensing: &HumanSensing<'_>,
        k: u64,
    ) -> Gate {
        let input = GateInput {
            hand,
            tool,
            tcp_speed_m_s: 0.0,
            sensing,
            now: TimeNs::of_tick(k, 30.0),
            min_body_distance_m: None,
            body_capsules: &[None; BodyPart::COUNT],
        };
        gate(state, params, ws, &input)
    }

    #[test]
    fn observe_hand_drops_non_finite_and_flags_the_zone() {
        let ws = Workspace::default();
        let mut out = ControllerOutput::zeroed(7, 8);
        let center = ws.meeting_spheres[0].center_m;
        let tool = center + Vector3::new(0.0, 0.0, 0.3);
        assert_eq!(
            observe_hand(Some(center), &ws, &tool, &mut out),
            Some(center)
        );
        assert!(out.in_hand_over_zone);
        approx::assert_relative_eq!(out.hand_tool_distance_m.unwrap(), 0.3, epsilon = 1e-12);
        let bad = Point3::new(f64::NAN, 0.0, 0.5);
        assert_eq!(observe_hand(Some(bad), &ws, &tool, &mut out), None);
        assert!(!out.in_hand_over_zone);
    }

    #[test]
    fn the_gate_brakes_without_a_hand_on_uncertain_input_and_outside_v_os() {
        let (mut state, params, ws) = setup();
        let tool = Point3::new(0.5, 0.0, 0.8);
        let exact = sensing(0.0, FusionStatus::Both);
        let g = step(&mut state, &params, &ws, None, &tool, &exact, 0);
        assert_eq!(g, Gate::Brake(ControlStatus::StaleInput));
        let hand = Point3::new(0.6, 0.0, 0.6);
        // σ_hand at the hold threshold (8 cm): hold still.
        let uncertain = sensing(0.08, FusionStatus::Both);
        let g = step(&mut state, &params, &ws, Some(hand), &tool, &uncertain, 1);
        assert_eq!(g, Gate::Brake(ControlStatus::UncertainInput));
        // V_OS: center (0, 0, 0.36), R_OS = 0.82: x = 0.83 is just outside.
        let outside = Point3::new(0.83, 0.0, 0.36);
        let g = step(&mut state, &params, &ws, Some(outside), &tool, &exact, 2);
        assert_eq!(g, Gate::Brake(ControlStatus::OutsideOperationalSpace));
    }

    #[test]
    fn sigma_widens_the_stop_distance_and_slows_the_approach() {
        let (mut state, params, ws) = setup();
        let tool = Point3::new(0.3, 0.0, 0.9);
        let hand = Point3::new(0.6, 0.0, 0.9);
        // σ = 0: R_H and the full cap.
        let g = step(
            &mut state,
            &params,
            &ws,
            Some(hand),
            &tool,
            &sensing(0.0, FusionStatus::Both),
            0,
        );
        assert_eq!(
            g,
            Gate::Follow {
                target: hand,
                stop_distance_m: 0.1,
                cap_m_s: 0.25,
                retreating: false,
                predicted: false,
            }
        );
        // σ = 5.5 cm: stop at R_H + 2σ = 0.21 m, cap 0.25 × (0.08 − 0.055)/(0.08 − 0.03) = 0.125.
        let Gate::Follow {
            stop_distance_m,
            cap_m_s,
            ..
        } = step(
            &mut state,
            &params,
            &ws,
            Some(hand),
            &tool,
            &sensing(0.055, FusionStatus::Both),
            1,
        )
        else {
            panic!("not following");
        };
        approx::assert_relative_eq!(stop_distance_m, 0.21, epsilon = 1e-12);
        approx::assert_relative_eq!(cap_m_s, 0.125, epsilon = 1e-12);
    }

    /// Feeds `d` (m) as the hand–tool distance of ticks `k0..`, the hand at a sphere's center
    /// and the tool above it; returns the tick of the declaration, if any.
    fn feed(
        state: &mut ControllerState,
        params: &ControllerParams,
        ws: &Workspace,
        distances: &[f64],
        sensing: &HumanSensing<'_>,
        k0: u64,
    ) -> Option<u64> {
        let hand = ws.meeting_spheres[1].center_m;
        for (i, d) in distances.iter().enumerate() {
            let tool = hand + Vector3::new(0.0, 0.0, *d);
            let k = k0 + i as u64;
            if step(state, params, ws, Some(hand), &tool, sensing, k)
                == Gate::Brake(ControlStatus::HandOverReached)
            {
                return Some(k);
            }
        }
        None
    }

    #[test]
    fn the_declaration_takes_the_median_and_needs_a_certain_steady_hand() {
        let ws = Workspace::default();
        let params = ControllerParams::default();
        let both = sensing(0.0, FusionStatus::Both);
        // One far frame inside the 5-tick window (a mean of 0.116 m > R_H + 3 mm) does not
        // move the median. (All inside the 0.2 m sphere, so the streak goes on.)
        let mut state = ControllerState::default();
        let k = feed(
            &mut state,
            &params,
            &ws,
            &[0.1, 0.1, 0.18, 0.1, 0.1],
            &both,
            0,
        );
        assert_eq!(k, Some(4));
        assert_eq!(state.phase, HandOverPhase::HandOver);
        // Three far frames out of five: the median is far, no declaration.
        let mut state = ControllerState::default();
        let k = feed(
            &mut state,
            &params,
            &ws,
            &[0.1, 0.18, 0.18, 0.18, 0.1],
            &both,
            0,
        );
        assert_eq!(k, None);
        // σ_hand above 4 cm (but below the hold threshold): never declared.
        let mut state = ControllerState::default();
        let unsure = sensing(0.05, FusionStatus::Both);
        // At σ = 5 cm the stop distance is 0.2 m: the tool sits there.
        assert_eq!(feed(&mut state, &params, &ws, &[0.2; 30], &unsure, 0), None);
        // One sensor only: declared once it has been alone for 0.5 s (15 ticks), not before.
        let mut state = ControllerState::default();
        let single = sensing(0.0, FusionStatus::OnlyB);
        let k = feed(&mut state, &params, &ws, &[0.1; 30], &single, 0).unwrap();
        assert_eq!(k, 15);
        // Two views 12 cm apart do not agree: no declaration; 8 cm apart they do.
        let mut state = ControllerState::default();
        let apart = HumanSensing {
            hand_view_disagreement_m: Some(0.12),
            ..both
        };
        assert_eq!(feed(&mut state, &params, &ws, &[0.1; 10], &apart, 0), None);
        let close = HumanSensing {
            hand_view_disagreement_m: Some(0.08),
            ..both
        };
        assert_eq!(feed(&mut state, &params, &ws, &[0.1], &close, 10), Some(10));
        // A missing hand restarts the streak: the window holds consecutive ticks only.
        let mut state = ControllerState::default();
        assert_eq!(feed(&mut state, &params, &ws, &[0.1; 4], &both, 0), None);
        let tool = Point3::new(0.3, 0.0, 0.9);
        step(&mut state, &params, &ws, None, &tool, &both, 4);
        assert_eq!(state.hand_over_streak, 0);
        assert_eq!(feed(&mut state, &params, &ws, &[0.1; 4], &both, 5), None);
        assert_eq!(feed(&mut state, &params, &ws, &[0.1], &both, 9), Some(9));
    }

    /// Overlapping meeting spheres (the default's upper and lower sphere on each side): hand
    /// and tool both inside the streak's sphere keep the streak going while the hand moves
    /// in and out of the other one (the first sphere containing both changes); leaving the
    /// streak's sphere restarts it.
    #[test]
    fn the_streak_keeps_its_sphere_where_meeting_spheres_overlap() {
        let ws = Workspace::default();
        let params = ControllerParams::default();
        let (upper, lower) = (&ws.meeting_spheres[2], &ws.meeting_spheres[3]);
        // The tool in both spheres, 0.14 m from each center.
        let tool = Point3::new(0.60, -0.22, 0.44);
        assert!(upper.contains(&tool) && lower.contains(&tool));
        // In the lower sphere only, and in both; each 0.11 m from the tool.
        let low = Point3::new(0.60, -0.22, 0.33);
        let both = Point3::new(0.60, -0.33, 0.44);
        assert!(lower.contains(&low) && !upper.contains(&low));
        assert!(lower.contains(&both) && upper.contains(&both));
        assert_eq!(ws.shared_meeting_sphere(&both, &tool), Some(2));
        fn evidence<'a>(hand: &'a Point3, tool: &'a Point3) -> Evidence<'a> {
            Evidence {
                hand,
                tool,
                hand_tool_distance_m: (hand - tool).norm(),
                stop_distance_m: 0.12,
                sigma_m: 0.01,
                single_view_s: None,
                view_disagreement_m: None,
            }
        }
        let mut state = ControllerState::default();
        let path = [low, both, low, both, low];
        let declared: Vec<bool> = path
            .iter()
            .map(|h| update_hand_over_latch(&mut state, &params, &ws, &evidence(h, &tool)))
            .collect();
        assert_eq!(declared, [false, false, false, false, true]);
        assert_eq!(state.hand_over_latched.map(|(i, _)| i), Some(3));
        // Out of the streak's (lower) sphere, into the upper one only: a new streak.
        let high = Point3::new(0.60, -0.22, 0.55);
        assert!(upper.contains(&high) && !lower.contains(&high));
        let mut state = ControllerState::default();
        for h in [low, both, low, both] {
            assert!(!update_hand_over_latch(
                &mut state,
                &params,
                &ws,
                &evidence(&h, &tool)
            ));
        }
        assert!(!update_hand_over_latch(
            &mut state,
            &params,
            &ws,
            &evidence(&high, &tool)
        ));
        assert_eq!(
            (state.hand_over_streak, state.hand_over_streak_sphere),
            (1, Some(2))
        );
    }

    #[test]
    fn one_bad_frame_does_not_end_the_hold_but_a_hand_that_left_does() {
        let (mut state, params, ws) = setup();
        let both = sensing(0.0, FusionStatus::Both);
        feed(&mut state, &params, &ws, &[0.1; 5], &both, 0).unwrap();
        let hand = ws.meeting_spheres[1].center_m;
        let tool = hand + Vector3::new(0.0, 0.0, 0.1);
        let away = hand + Vector3::new(0.0, 0.0, -0.3);
        // One frame outside, then back: still holding.
        let g = step(&mut state, &params, &ws, Some(away), &tool, &both, 5);
        assert_eq!(g, Gate::Brake(ControlStatus::HandOverReached));
        step(&mut state, &params, &ws, Some(hand), &tool, &both, 6);
        // An uncertain hand outside does not count either.
        for k in 7..20 {
            let g = step(
                &mut state,
                &params,
                &ws,
                Some(away),
                &tool,
                &sensing(0.06, FusionStatus::Both),
                k,
            );
            assert_eq!(g, Gate::Brake(ControlStatus::HandOverReached), "tick {k}");
        }
        // Five certain ticks outside: the retreat begins, toward the start pose.
        state.home_position = Some(Point3::new(0.5, 0.0, 1.0));
        let mut last = None;
        for k in 20..25 {
            last = Some(step(&mut state, &params, &ws, Some(away), &tool, &both, k));
        }
        assert_eq!(state.phase, HandOverPhase::Retreat);
        assert!(
            matches!(last, Some(Gate::Follow { retreating: true, stop_distance_m, cap_m_s, .. })
            if stop_distance_m == 0.0 && cap_m_s == 0.1)
        );
        // The retreat holds still on uncertain input.
        let g = step(
            &mut state,
            &params,
            &ws,
            Some(away),
            &tool,
            &sensing(0.09, FusionStatus::Both),
            25,
        );
        assert_eq!(g, Gate::Brake(ControlStatus::UncertainInput));
    }

    /// The predictive mode's parameters.
    fn predictive() -> ControllerParams {
        ControllerParams::try_from(crate::config::ControllerConfig {
            mode: ControllerMode::Predictive,
            ..crate::config::ControllerConfig::default()
        })
        .unwrap()
    }

    /// One predictive gate call at tick `k` (30 Hz), the predictor fed the hand first (as
    /// the step does), with the body given as `min_body_distance_m` and `body`.
    #[allow(clippy::too_many_arguments)] // Each argument is a distinct input of the tick.
    fn predictive_step(
        state: &mut ControllerState,
        params: &ControllerParams,
        ws: &Workspace,
        hand: Point3,
        tool: &Point3,
        body: (Option<f64>, &[Option<Capsule>; BodyPart::COUNT]),
        k: u64,
    ) -> Gate {
        let now = TimeNs::of_tick(k, 30.0);
        state.predictor.observe(
            now.as_secs_f64(),
            Some(hand),
            &ws.meeting_spheres,
            &params.predictive,
        );
        let exact = sensing(0.0, FusionStatus::Both);
        let input = GateInput {
            hand: Some(hand),
            tool,
            tcp_speed_m_s: 0.0,
            sensing: &exact,
            now,
            min_body_distance_m: body.0,
            body_capsules: body.1,
        };
        gate(state, params, ws, &input)
    }

    /// Issue 15 review: the meeting zone's hysteresis must not outlive the approach ticks it
    /// belongs to. Declared with the hand at a sphere's center (in the zone), the hand
    /// leaves, the retreat ends, and on the first approach tick the hand rests in the
    /// hysteresis band (0.01 m outside the sphere): it is not in the zone, so without a
    /// body the arm holds and with the body near the arm it goes to the ready point; the
    /// sensed hand is not followed.
    #[test]
    fn the_meeting_zone_hysteresis_does_not_survive_a_hand_over() {
        let ws = Workspace::default();
        let params = predictive();
        let ready = Point3::from(params.predictive.ready_point_m);
        let sphere = ws.meeting_spheres[1];
        let center = sphere.center_m;
        // Sideways (+y), inside V_OS and 0.37 m from the other spheres' centers.
        let band = center + Vector3::new(0.0, sphere.radius_m + 0.01, 0.0);
        assert!(ws.operational_sphere.contains(&band));
        assert!(!ws.meeting_spheres.iter().any(|s| s.contains(&band)));
        let away = center + Vector3::new(0.0, 0.0, -0.3);
        let none = (None, &[None; BodyPart::COUNT]);
        let mut near_body = crate::test_support::person_capsules(1.0, band);
        near_body[BodyPart::HandRight.index()] = None;
        for (what, body, expected) in [
            (
                "no body",
                none,
                Gate::Hold {
                    target: ready,
                    stop_distance_m: 0.0,
                    cap_m_s: 0.25,
                    status: ControlStatus::StaleInput,
                },
            ),
            (
                "the body near",
                (Some(0.05), &near_body),
                Gate::Follow {
                    target: ready,
                    stop_distance_m: 0.0,
                    cap_m_s: 0.25,
                    retreating: false,
                    predicted: true,
                },
            ),
        ] {
            let mut state = ControllerState::default();
            let tool = center + Vector3::new(0.0, 0.0, 0.1);
            let mut k = 0;
            // Rest at the center, the tool at R_H above: in the zone, then declared.
            while state.phase == HandOverPhase::Approach {
                predictive_step(&mut state, &params, &ws, center, &tool, none, k);
                k += 1;
                assert!(k < 60, "{what}: never declared");
            }
            assert_eq!(state.phase, HandOverPhase::HandOver, "{what}");
            // The hand leaves: the retreat, toward a home at the ready point.
            state.home_position = Some(ready);
            while state.phase != HandOverPhase::Retreat {
                predictive_step(&mut state, &params, &ws, away, &tool, none, k);
                k += 1;
                assert!(k < 120, "{what}: no retreat");
            }
            // Home, the hand in the band: back to approach on this tick.
            let g = predictive_step(&mut state, &params, &ws, band, &ready, body, k);
            assert_eq!(state.phase, HandOverPhase::Approach, "{what}");
            assert_eq!(g, expected, "{what}");
            assert!(!state.in_meeting_zone, "{what}");
        }
    }
}
