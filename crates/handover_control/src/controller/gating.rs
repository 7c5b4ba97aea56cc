//! Table 1 lines 5 and 12: the hand observation and the gate "while p_h ∈ V_OS and not
//! (p_e, p_h ∈ V_MP)", as the phase machine approach → hand-over → hold → retreat, with the
//! answer to the sensed hand's uncertainty and the declaration on robust evidence (crate
//! docs, *Hand-over rule*).

use handover_core::{ControlStatus, FusionStatus, HandOverPhase, Point3, TimeNs, Workspace};

use super::input::HumanSensing;
use super::output::ControllerOutput;
use super::state::ControllerState;
use crate::config::{ControllerParams, HandOverRule, MAX_HAND_OVER_CONFIRM_TICKS};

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
}

fn enter(state: &mut ControllerState, phase: HandOverPhase, now: TimeNs) {
    state.phase = phase;
    state.phase_since = Some(now);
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
///   speed is ≤ `hold_speed_m_s`; both end in the retreat when the hand leaves the sphere of
///   the declaration or after `hold_timeout_s` from it;
/// - **retreat**: no hand → `Brake(StaleInput)`; else `Follow` the start pose (stop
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
    let left = match (input.hand, sphere) {
        (Some(h), Some(i)) => !workspace
            .meeting_spheres
            .get(i)
            .is_some_and(|s| s.contains(&h)),
        _ => false,
    };
    let declared_at = state.hand_over_latched_at.or(state.phase_since);
    if left || seconds_since(declared_at, input.now) >= params.phases.hold_timeout_s {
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
    }
}

fn approach(
    state: &mut ControllerState,
    params: &ControllerParams,
    workspace: &Workspace,
    input: &GateInput<'_>,
) -> Gate {
    let Some(hand) = input.hand else {
        return Gate::Brake(ControlStatus::StaleInput);
    };
    let u = &params.uncertainty;
    let sigma = input.sensing.hand_sigma_m;
    if sigma >= u.hold_sigma_m {
        return Gate::Brake(ControlStatus::UncertainInput);
    }
    let stop_distance_m = workspace.hand_stop_distance_m + u.stop_sigma_gain * sigma;
    let hand_tool_distance_m = (hand - input.tool).norm();
    let declared = update_hand_over_latch(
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
        },
    );
    if !workspace.operational_sphere.contains(&hand) {
        return Gate::Brake(ControlStatus::OutsideOperationalSpace);
    }
    if declared {
        state.hand_over_latched_at = Some(input.now);
        enter(state, HandOverPhase::HandOver, input.now);
        return Gate::Brake(ControlStatus::HandOverReached);
    }
    Gate::Follow {
        target: hand,
        stop_distance_m,
        cap_m_s: params.max_tcp_speed_m_s * u.speed_factor(sigma),
        retreating: false,
    }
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
}

/// The declaration on robust evidence (`state.hand_over_latched`, `hand_over_distances_m`,
/// `hand_over_streak`, `hand_over_streak_sphere`). Returns true on the tick it declares.
///
/// 1. The streak of ticks with hand and tool inside the same meeting sphere (the first
///    sphere containing both, [`Workspace::shared_meeting_sphere`]) records the hand–tool
///    distance `d` (m); a tick outside, or in another sphere, restarts it.
/// 2. The hand-over is declared in that sphere, at the current hand position, when the rule
///    holds and the evidence is robust:
///    - `SameMeetingSphere`: at once; `SameMeetingSphereAtStopDistance`: the streak has at
///      least `n = hand_over_confirm_ticks` entries and their **median** (one bad frame
///      cannot pull it) is `≤ stop_distance + hand_over_tolerance_m`;
///    - `σ_hand ≤ max_hand_over_sigma_m`;
///    - both sensors, or one sensor alone for at least `single_view_steady_s`.
pub(super) fn update_hand_over_latch(
    state: &mut ControllerState,
    params: &ControllerParams,
    workspace: &Workspace,
    e: &Evidence<'_>,
) -> bool {
    let same = workspace.shared_meeting_sphere(e.hand, e.tool);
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
    if close_enough
        && certain
        && steady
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
