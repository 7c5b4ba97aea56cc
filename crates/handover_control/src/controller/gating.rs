//! Table 1 lines 5 and 12: the hand observation and the gate "while
//! p_h ∈ V_OS and not (p_e, p_h ∈ V_MP)", with the hand-over latch of the crate docs
//! (*Hand-over rule*).

use handover_core::{Point3, Workspace};

use super::output::ControllerOutput;
use super::state::ControllerState;
use crate::config::{ControllerParams, HandOverRule, MAX_HAND_OVER_CONFIRM_TICKS};
use handover_core::ControlStatus;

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
    /// Zero command with this status (`StaleInput`: no hand; `OutsideOperationalSpace`:
    /// p_h ∉ V_OS, Table 1 line 12).
    Stop(ControlStatus),
    /// Follow (Table 1 line 5): regulate to R_H from `target` (m, world), the hand, or the
    /// hand position frozen at the latch while `holding` the hand-over pose.
    Follow {
        /// The point to approach to R_H (m, world).
        target: Point3,
        /// True while the hand-over is latched (status `HandOverReached`).
        holding: bool,
    },
}

/// The Table 1 gate. Without a hand: `Stop(StaleInput)`, the latch untouched. Otherwise the
/// hand-over latch is updated first ([`update_hand_over_latch`], with the hand–tool distance
/// `|p_h − p_e|`), then `p_h ∉ V_OS` (`|p_h − c_OS| > R_OS`) gives
/// `Stop(OutsideOperationalSpace)`; else `Follow`, with the latched hand position as the
/// target while latched (the robot holds its hand-over pose: it keeps regulating to R_H from
/// there, so the servo's residual motion is taken back, and later hand motion inside the
/// sphere is ignored).
pub(super) fn gate(
    state: &mut ControllerState,
    params: &ControllerParams,
    workspace: &Workspace,
    hand: Option<Point3>,
    tool: &Point3,
) -> Gate {
    let Some(hand) = hand else {
        return Gate::Stop(ControlStatus::StaleInput);
    };
    let hand_tool_distance_m = (hand - tool).norm();
    update_hand_over_latch(state, params, workspace, &hand, tool, hand_tool_distance_m);
    if !workspace.operational_sphere.contains(&hand) {
        return Gate::Stop(ControlStatus::OutsideOperationalSpace);
    }
    Gate::Follow {
        target: state.hand_over_latched.map_or(hand, |(_, h)| h),
        holding: state.hand_over_latched.is_some(),
    }
}

/// The hand-over latch (`state.hand_over_latched`, `hand_over_distances_m`,
/// `hand_over_streak`, `hand_over_streak_sphere`).
///
/// 1. A latch is released when the hand leaves the sphere it was latched in.
/// 2. Unlatched, the streak of ticks with hand and tool inside the same meeting sphere
///    (the first sphere containing both, [`Workspace::shared_meeting_sphere`]) records the
///    hand–tool distance `d` (m); a tick outside, or in another sphere, restarts it.
/// 3. The latch is set in that sphere, at the current hand position, when the rule holds:
///    `SameMeetingSphere` at once; `SameMeetingSphereAtStopDistance` when the streak has at
///    least `n = hand_over_confirm_ticks` entries and their mean
///    `(1/n) Σ_{k<n} d_{newest−k} ≤ R_H + hand_over_tolerance_m`.
pub(super) fn update_hand_over_latch(
    state: &mut ControllerState,
    params: &ControllerParams,
    workspace: &Workspace,
    hand: &Point3,
    tool: &Point3,
    hand_tool_distance_m: f64,
) {
    if let Some((i, _)) = state.hand_over_latched
        && !workspace
            .meeting_spheres
            .get(i)
            .is_some_and(|s| s.contains(hand))
    {
        state.hand_over_latched = None;
    }
    if state.hand_over_latched.is_some() {
        return;
    }
    let same = workspace.shared_meeting_sphere(hand, tool);
    if same.is_none() || same != state.hand_over_streak_sphere {
        state.hand_over_streak = 0;
    }
    state.hand_over_streak_sphere = same;
    if same.is_some() {
        state.hand_over_distances_m[state.hand_over_streak % MAX_HAND_OVER_CONFIRM_TICKS] =
            hand_tool_distance_m;
        state.hand_over_streak += 1;
    }
    let close_enough = match params.hand_over_rule {
        HandOverRule::SameMeetingSphere => true,
        HandOverRule::SameMeetingSphereAtStopDistance => {
            let stop_distance_m = workspace.hand_stop_distance_m + params.hand_over_tolerance_m;
            mean_streak_distance_m(state, params.hand_over_confirm_ticks)
                .is_some_and(|mean| mean <= stop_distance_m)
        }
    };
    if close_enough && let Some(i) = same {
        state.hand_over_latched = Some((i, *hand));
        state.hand_over_streak = 0;
    }
}

/// Mean (m) of the newest `n` distances of the streak, `None` while it has fewer than `n`.
fn mean_streak_distance_m(state: &ControllerState, n: usize) -> Option<f64> {
    if state.hand_over_streak < n {
        return None;
    }
    let newest = state.hand_over_streak - 1;
    let sum = (0..n)
        .map(|k| state.hand_over_distances_m[(newest - k) % MAX_HAND_OVER_CONFIRM_TICKS])
        .sum::<f64>();
    Some(sum / n as f64)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn setup() -> (ControllerState, ControllerParams, Workspace) {
        (
            ControllerState::default(),
            ControllerParams::default(),
            Workspace::default(),
        )
    }

    #[test]
    fn observe_hand_drops_non_finite_and_flags_the_zone() {
        let ws = Workspace::default();
        let mut out = ControllerOutput::zeroed(7, 8);
        let tool = Point3::new(0.6, 0.22, 0.95);
        let centre = ws.meeting_spheres[0].center_m;
        assert_eq!(
            observe_hand(Some(centre), &ws, &tool, &mut out),
            Some(centre)
        );
        assert!(out.in_hand_over_zone);
        // 0.95 − 0.65 = 0.3 m straight above the sphere centre.
        approx::assert_relative_eq!(out.hand_tool_distance_m.unwrap(), 0.3, epsilon = 1e-12);
        assert_eq!(observe_hand(Some(tool), &ws, &tool, &mut out), Some(tool));
        assert!(!out.in_hand_over_zone);
        let bad = Point3::new(f64::NAN, 0.0, 0.5);
        assert_eq!(observe_hand(Some(bad), &ws, &tool, &mut out), None);
        assert_eq!(out.hand_tool_distance_m, None);
        assert!(!out.in_hand_over_zone);
    }

    #[test]
    fn gate_stops_without_a_hand_and_outside_v_os() {
        let (mut state, params, ws) = setup();
        let tool = Point3::new(0.5, 0.0, 0.8);
        let stop = gate(&mut state, &params, &ws, None, &tool);
        assert_eq!(stop, Gate::Stop(ControlStatus::StaleInput));
        // V_OS: centre (0, 0, 0.36), R_OS = 0.82: x = 0.83 is just outside.
        let outside = Point3::new(0.83, 0.0, 0.36);
        let stop = gate(&mut state, &params, &ws, Some(outside), &tool);
        assert_eq!(stop, Gate::Stop(ControlStatus::OutsideOperationalSpace));
        let inside = Point3::new(0.81, 0.0, 0.36);
        let go = gate(&mut state, &params, &ws, Some(inside), &tool);
        assert_eq!(
            go,
            Gate::Follow {
                target: inside,
                holding: false
            }
        );
    }

    #[test]
    fn latch_needs_the_mean_of_n_ticks_at_r_h_and_releases_when_the_hand_leaves() {
        let (mut state, params, ws) = setup();
        let n = params.hand_over_confirm_ticks;
        let c = ws.meeting_spheres[1].center_m;
        let hand = c;
        let tool = c + handover_core::Vector3::new(0.0, 0.0, 0.1);
        // R_H + tolerance = 0.103 m: n − 1 ticks at 0.1 m are not enough.
        for _ in 0..n - 1 {
            update_hand_over_latch(&mut state, &params, &ws, &hand, &tool, 0.1);
            assert_eq!(state.hand_over_latched, None);
        }
        // One far tick lifts the mean to (4 · 0.1 + 0.12) / 5 = 0.104 > 0.103: not latched.
        update_hand_over_latch(&mut state, &params, &ws, &hand, &tool, 0.12);
        assert_eq!(state.hand_over_latched, None);
        // The far tick stays in the window of the next n − 1 ticks (mean 0.104 each time);
        // the n-th near tick pushes it out (mean 0.1 ≤ 0.103): latched, at the hand.
        for _ in 0..n - 1 {
            update_hand_over_latch(&mut state, &params, &ws, &hand, &tool, 0.1);
            assert_eq!(state.hand_over_latched, None);
        }
        update_hand_over_latch(&mut state, &params, &ws, &hand, &tool, 0.1);
        assert_eq!(state.hand_over_latched, Some((1, hand)));
        assert_eq!(state.hand_over_streak, 0);
        // Latched: the target is the latched hand even if the hand moves inside the sphere.
        let moved = c + handover_core::Vector3::new(0.0, 0.05, 0.0);
        let go = gate(&mut state, &params, &ws, Some(moved), &tool);
        assert_eq!(
            go,
            Gate::Follow {
                target: hand,
                holding: true
            }
        );
        // The hand leaves sphere 1: released.
        let away = c + handover_core::Vector3::new(0.0, 0.0, -0.21);
        update_hand_over_latch(&mut state, &params, &ws, &away, &tool, 0.3);
        assert_eq!(state.hand_over_latched, None);
    }

    #[test]
    fn literal_rule_latches_on_entering_the_same_sphere() {
        let (mut state, mut params, ws) = setup();
        params.hand_over_rule = HandOverRule::SameMeetingSphere;
        let c = ws.meeting_spheres[2].center_m;
        let tool = c + handover_core::Vector3::new(0.19, 0.0, 0.0);
        let hand = c - handover_core::Vector3::new(0.19, 0.0, 0.0);
        update_hand_over_latch(&mut state, &params, &ws, &hand, &tool, 0.38);
        assert_eq!(state.hand_over_latched, Some((2, hand)));
    }
}
