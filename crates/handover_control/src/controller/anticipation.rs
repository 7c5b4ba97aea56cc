//! The predictive mode's approach (beyond the paper, its future work): where the tool goes
//! while the hand-over is not declared, from the reach prediction (`crate::predict`).

use handover_core::{BodyPart, Capsule, ControlStatus, Point3, Workspace};

use super::gating::Gate;
use crate::config::ControllerParams;
use crate::predict::ReachPredictor;

/// Width (m) of the hysteresis band of the first rule's meeting zone: once the sensed hand
/// was inside a meeting sphere V_MP, it counts as inside until it is farther than
/// `radius + MEETING_ZONE_HYSTERESIS_M` from every sphere's center (`in_meeting_zone`).
/// Without it a hand resting on a sphere's surface would switch the approach between the
/// sensed hand (inside) and the ready point (outside, where the receiving forearm counts for
/// the body guard again) from frame to frame. 0.03 m: the fused hand's frame-to-frame
/// noise is about 0.01 m.
pub const MEETING_ZONE_HYSTERESIS_M: f64 = 0.03;

/// Margin (m) beyond a meeting sphere's radius of the "none of them" test
/// ([`heading_for_no_meeting_sphere`]).
pub const NO_MEETING_SPHERE_MARGIN_M: f64 = 0.1;

/// Shortest distance (m) between two points of a reach (the fitted endpoint and the sensed
/// hand, or the fitted rest point and the endpoint) from which the direction between them
/// counts as a heading in [`heading_for_no_meeting_sphere`]. 0.05 m: the fused hand moves
/// about 0.01 m from frame to frame by noise alone, and a fit whose endpoint lies within a
/// few centimetres of a hand still moving fast (it falls short early in a reach) points
/// anywhere; on test 4 at 1.0 T such endpoints, 0.005–0.01 m from the hand 0.5 m before the
/// meeting spheres, sent the tool back toward the ready point on 3 ticks of a reach toward
/// the low left sphere.
pub const NO_MEETING_SPHERE_MIN_LEAD_M: f64 = 0.05;

/// The "none of them" hypothesis beside the posterior over the meeting spheres (which is
/// normalised over the spheres, so it names one even for a reach toward none, such as a
/// hand going to the head or to the table): true if the ray from the sensed `hand` (m,
/// world) along the reach's heading, `{p_h + t u, t ≥ 0}`, passes farther than
/// `r + NO_MEETING_SPHERE_MARGIN_M` from every meeting sphere's center. The heading `u` is
/// the direction from the hand toward the fitted endpoint, `(endpoint − p_h)/|endpoint −
/// p_h|`, when the endpoint is at least [`NO_MEETING_SPHERE_MIN_LEAD_M`] ahead of the hand;
/// else the fitted reach's own direction, from its rest point to its endpoint, when those
/// are that far apart; else (no direction at all) the test is on the hand itself
/// (`|p_h − c|`). A ray, not the endpoint: early in a reach the fit falls short and half-way
/// through a curved recorded reach it overshoots by metres, but it points where the hand is
/// heading; an endpoint a few millimetres from the hand points nowhere in particular.
///
/// With no meeting spheres at all every reach counts as toward none of them (the test is
/// vacuously true); a validated workspace has at least one (`Workspace::validate`).
pub fn heading_for_no_meeting_sphere(
    prediction: &crate::predict::ReachPrediction,
    hand: &Point3,
    workspace: &Workspace,
) -> bool {
    let lead = prediction.endpoint_m - hand;
    let reach = prediction.endpoint_m - prediction.start_m;
    let heading = [lead, reach]
        .into_iter()
        .find(|d| d.norm() >= NO_MEETING_SPHERE_MIN_LEAD_M)
        .map(|d| d / d.norm());
    workspace.meeting_spheres.iter().all(|s| {
        let to_c = s.center_m - hand;
        let miss = match heading {
            Some(u) => (to_c - u * to_c.dot(&u).max(0.0)).norm(),
            None => to_c.norm(),
        };
        miss > s.radius_m + NO_MEETING_SPHERE_MARGIN_M
    })
}

/// Consecutive ticks of a reach whose prediction is [`heading_for_no_meeting_sphere`] after
/// which the reach counts as toward none of the meeting spheres for the rest of it
/// (`reach_toward_none_ticks` in the controller's anticipation stage).
pub const TOWARD_NONE_CONFIRM_TICKS: u32 = 5;

/// The "none of them" latch of the current reach, as a count: `ticks` (the previous tick's
/// count) + 1 on a tick whose prediction, with the sensed `hand` (m, world), is
/// [`heading_for_no_meeting_sphere`], 0 on one whose prediction is not (or without a hand or
/// a prediction) — until it reaches [`TOWARD_NONE_CONFIRM_TICKS`]: from then on the reach is
/// decided toward none of them and the count stays for the rest of the reach, i.e. while
/// `predictor.reaching()`; 0 between reaches. Updated on every tick of the predictive mode,
/// whatever the phase, so that the end of a reach is never missed. Once decided, the target
/// no longer flips between the sensed hand (or the predicted point) and the ready point as
/// the fit changes its mind; before, one tick heading for none sends the tool toward the
/// ready point for that tick only (a transient early in a reach toward a sphere must not
/// cost the whole reach: on test 4 a latch on the first such tick raised the wait at 1.0 T
/// from 0.26 T to 1.19 T).
pub(super) fn reach_toward_none_ticks(
    ticks: u32,
    predictor: &ReachPredictor,
    hand: Option<&Point3>,
    workspace: &Workspace,
) -> u32 {
    if !predictor.reaching() {
        return 0;
    }
    if ticks >= TOWARD_NONE_CONFIRM_TICKS {
        return ticks;
    }
    let heading = predictor
        .prediction()
        .zip(hand)
        .is_some_and(|(p, h)| heading_for_no_meeting_sphere(p, h, workspace));
    if heading { ticks + 1 } else { 0 }
}

/// [`reach_toward_none_ticks`] for the reach `latch_reach` the count `ticks` belongs to:
/// when the predictor has begun another reach since (`ReachPredictor::reaches_begun`; a
/// reach can begin at once after another, with `reaching()` true across both), the count
/// starts again from 0, so a decision on one reach is never carried into the next. Returns
/// the new count and the reach it belongs to.
pub(super) fn reach_toward_none_latch(
    ticks: u32,
    latch_reach: u64,
    predictor: &ReachPredictor,
    hand: Option<&Point3>,
    workspace: &Workspace,
) -> (u32, u64) {
    let reach = predictor.reaches_begun();
    let ticks = if reach == latch_reach { ticks } else { 0 };
    (
        reach_toward_none_ticks(ticks, predictor, hand, workspace),
        reach,
    )
}

/// The body part that must be tracked for the sensed body to count at all in the
/// predictive approach's body guard: the trunk. Any other part may be missing (occluded
/// limbs, the receiving forearm left out inside V_MP), but without the trunk the person's
/// largest part is unseen, and the smallest distance over the parts that are tracked says
/// nothing about it.
pub const REQUIRED_BODY_PART: BodyPart = BodyPart::Trunk;

/// The first rule's meeting zone, with hysteresis: true if the sensed `hand` (m, world) is
/// inside a meeting sphere (`|p_h − c| ≤ r`), or if it was in the zone on the previous tick
/// (`was_in`) and is within `r + MEETING_ZONE_HYSTERESIS_M` of a sphere's center.
pub(super) fn in_meeting_zone(was_in: bool, hand: &Point3, workspace: &Workspace) -> bool {
    workspace.meeting_spheres.iter().any(|s| {
        let band = if was_in {
            MEETING_ZONE_HYSTERESIS_M
        } else {
            0.0
        };
        (hand - s.center_m).norm() <= s.radius_m + band
    })
}

/// What the anticipation reads besides the predictor and the parameters.
#[derive(Debug, Clone, Copy)]
pub(super) struct AnticipationInput<'a> {
    /// The sensed hand (m, world).
    pub hand: &'a Point3,
    /// The tool p_e (m, world).
    pub tool: &'a Point3,
    /// `R_H + k σ_hand` (m).
    pub stop_distance_m: f64,
    /// σ_hand (m).
    pub sigma_m: f64,
    /// The approach's TCP cap of this tick, `v_max s(σ_hand)` (m/s).
    pub cap_m_s: f64,
    /// p_h ∈ V_OS.
    pub in_operational_space: bool,
    /// p_h in the meeting zone, with hysteresis ([`in_meeting_zone`]).
    pub in_meeting_zone: bool,
    /// The sensed body's smallest distance to a link (m; the receiving hand and forearm
    /// excluded inside V_MP), `None` without a body.
    pub min_body_distance_m: Option<f64>,
    /// The sensed body capsules (m, world).
    pub body_capsules: &'a [Option<Capsule>; BodyPart::COUNT],
    /// The "none of them" latch of the current reach ([`reach_toward_none_ticks`]).
    pub reach_toward_none: bool,
}

/// The sensed body's smallest surface distance (m) from `point`, `|p − axis| − r` over the
/// tracked capsules; `None` without any.
pub(super) fn body_distance_from_m(
    point: &Point3,
    capsules: &[Option<Capsule>; BodyPart::COUNT],
) -> Option<f64> {
    capsules
        .iter()
        .flatten()
        .map(|c| c.distance_to_point(point))
        .reduce(f64::min)
}

/// The sensed hand's speed toward the tool (m/s), `v_close = v̄_h · (p_tool − p_h)/|p_tool −
/// p_h|`, with `v̄_h` the hand's mean velocity over the predictor's last
/// `hand_over_confirm_ticks` sample intervals ([`ReachPredictor::mean_velocity_m_s`], the
/// window of the declaration's stillness test); negative for a hand moving away. `None`
/// without enough samples or with the hand at the tool (within 1 mm).
pub(super) fn hand_closing_speed_m_s(
    predictor: &ReachPredictor,
    params: &ControllerParams,
    hand: &Point3,
    tool: &Point3,
) -> Option<f64> {
    let to_tool = tool - hand;
    let d = to_tool.norm();
    if d < 1e-3 {
        return None;
    }
    predictor
        .mean_velocity_m_s(params.hand_over_confirm_ticks)
        .map(|v| v.dot(&to_tool) / d)
}

/// Rule 1's closing-speed hold: true when the sensed hand closes on the tool faster than
/// `predictive.max_hand_over_hand_speed_m_s`, `v_close > v_slow` ([`hand_closing_speed_m_s`]),
/// and would reach the stop distance within the speed-and-separation horizon,
/// `|p_h − p_tool| − stop_distance < v_close (T_r + T_latency + T_s)` (`ssm.reaction_time_s +
/// ssm.sensor_latency_s + ssm.stopping_time_s`, 0.417 s by default: the time the robot needs
/// to notice and stop). A hand still far on its way to a meeting sphere is followed as
/// before (the tool gains ground); a near one coming fast is met once it slows.
pub(super) fn hand_coming_at_the_tool(
    predictor: &ReachPredictor,
    params: &ControllerParams,
    hand: &Point3,
    tool: &Point3,
    stop_distance_m: f64,
) -> bool {
    let horizon_s =
        params.ssm.reaction_time_s + params.ssm.sensor_latency_s + params.ssm.stopping_time_s;
    let gap_m = (hand - tool).norm() - stop_distance_m;
    hand_closing_speed_m_s(predictor, params, hand, tool).is_some_and(|v| {
        v > params.predictive.max_hand_over_hand_speed_m_s && gap_m < v * horizon_s
    })
}

/// The predictive approach, in this order (the first that applies):
/// 1. the sensed hand within `stop distance + guard_m` of the tool and σ_hand above
///    `uncertainty.max_hand_over_sigma_m` (too uncertain to declare a hand-over on; in the
///    fault matrix with sensor B blind the arm hid the hand from sensor A, whose inferred
///    hand was 0.12 m off with σ 0.05 m, and following it brought the tool 0.075 m from the
///    true hand): [`Gate::Hold`] with status `UncertainInput`, the back-off from that hand
///    to the stop distance and the avoidance on, until the hand is certain again; else the
///    sensed hand inside a meeting sphere V_MP (with the hysteresis band
///    [`MEETING_ZONE_HYSTERESIS_M`] once inside), or within `stop distance + guard_m` of
///    the tool: `follow_hand` (the reactive law on the sensed hand; the prediction never
///    holds the tool in the hand's way), or `Brake(OutsideOperationalSpace)` if p_h ∉ V_OS;
///    but while p_h ∈ V_OS and the hand is still coming at the tool fast, its closing speed
///    `v_close = v̄_h · (p_tool − p_h)/|p_tool − p_h|` ([`hand_closing_speed_m_s`]: the
///    mean velocity over the last `hand_over_confirm_ticks` samples) above
///    `predictive.max_hand_over_hand_speed_m_s` (0.2 m/s, the speed below which a hand-over
///    can be declared) and the hand that near that it would reach the stop distance within
///    the speed-and-separation horizon, `|p_h − p_tool| − stop distance < v_close (T_r +
///    T_latency + T_s)` ([`hand_coming_at_the_tool`], 0.417 s by default), the tool does not
///    advance toward it: [`Gate::Hold`] with status
///    `Following`, the back-off from the hand to the stop distance and the avoidance on.
///    The person brings the hand; the robot meets it once it slows. Following a hand that
///    closes at up to 1–2 m/s at the cap adds the two speeds: in the fault matrix (sensor B
///    blind, test 1 at 1.0 T) the true hand's capsule came 46 mm from the tool's;
/// 2. no usable sensed body (`min_body_distance_m` is `None`, or the
///    [`REQUIRED_BODY_PART`], the trunk, is not tracked: the body occluded, lost or stale,
///    only the hand or a few limbs seen): [`Gate::Hold`] with status `StaleInput` where the
///    tool is, the avoidance of whatever parts are tracked on: without the body the guard
///    cannot be judged, and a missing or partial body never counts as clear (stricter than
///    the reactive mode, which brakes only on a missing hand);
/// 3. a prediction naming a meeting sphere whose meeting volume (the spheres connected to it
///    by overlaps) has a posterior `volume_confidence` ≥ `min_confidence`, the reach not
///    toward none of them (rule 5), and the sensed body at least `body_guard_m` from every
///    link: follow the predicted hand-over point `target_m` (the posterior mean over that
///    volume) to the stop distance `R_H + k σ_hand + prediction_margin_m` at the approach's
///    cap;
/// 4. p_h ∈ V_OS and the body at least `body_guard_m` away, and neither a reach toward none
///    of the meeting spheres nor a reach without a prediction under way: `follow_hand`, as
///    the reactive law (a hand resting in V_OS, or moving slowly below the onset, is
///    followed; so is a reach whose prediction names no sphere with confidence);
/// 5. otherwise: the ready point `ready_point_m`, at `ready_speed_m_s` (at the approach's
///    cap when the body is near). This is the case of the person in view but not reaching
///    toward a meeting sphere, of a reach toward none of them (once a prediction of the
///    reach was [`heading_for_no_meeting_sphere`], latched for the rest of that reach:
///    [`reach_toward_none_ticks`], `AnticipationInput::reach_toward_none`), of a reach under way
///    (`ReachPredictor::reaching`) without a prediction (its first samples, or a failed
///    fit), and of the body near the arm. At the ready point (within
///    `phases.home_tolerance_m` of it), or with the sensed body within `body_guard_m` of the
///    ready point itself (the person leaning over it: the move there would go into them),
///    the tool stays where it is with the avoidance on:
///    [`Gate::Hold`] with status `OutsideOperationalSpace` if p_h ∉ V_OS; if p_h ∈ V_OS a
///    `Follow` of the ready point (at it) or of the tool itself (leaning), stop distance 0,
///    whose status is that of a moving tick (`Following`, `Avoiding`, ...).
///
/// Only the sensed hand (rules 1 and 4) and the predicted point (rule 3) bring the tool
/// toward the person; during a reach toward none of the meeting spheres or without a
/// prediction the tool neither follows the prediction nor the sensed hand, unless the hand
/// comes into a meeting sphere or near the tool (rule 1).
///
/// # The move to the ready point while p_h ∉ V_OS
/// Rules 3 and 5 move the tool while the hand is outside V_OS, where the reactive mode
/// brakes (Table 1 line 12). That brake exists because the reactive target, the hand, is
/// out of reach there; the predictive targets are not the hand. The move stays under every
/// limit of an approach: a sensed hand and a sensed body are required (else the gate's
/// `StaleInput` brake and rule 2); the ready point is validated where the scenario is read
/// and prepared (inside V_OS, above the table, reachable, at least `body_guard_m` from every
/// predictive test's person at their placement: `handover_sim`'s `ready_point` checks); the
/// speed is at most `ready_speed_m_s` (0.1 m/s) with the body clear, the approach's cap
/// `v_max s(σ_hand)` when it is near; and every later stage of the step runs as in the
/// reactive mode: the tool and link avoidance, the joint limits, the TCP cap checked on the
/// servo's motion and speed-and-separation monitoring (`handover_control`'s
/// `tests/closed_loop.rs`, `the_move_to_the_ready_point_outside_v_os_keeps_every_limit`).
pub(super) fn anticipate(
    predictor: &ReachPredictor,
    params: &ControllerParams,
    workspace: &Workspace,
    input: &AnticipationInput<'_>,
    follow_hand: Gate,
) -> Gate {
    let pr = &params.predictive;
    let hand_or_brake = || {
        if input.in_operational_space {
            follow_hand
        } else {
            Gate::Brake(ControlStatus::OutsideOperationalSpace)
        }
    };
    // Stay where the tool is, the avoidance on (`Gate::Hold`).
    let hold_here = |status| Gate::Hold {
        target: *input.tool,
        stop_distance_m: 0.0,
        cap_m_s: input.cap_m_s,
        status,
    };
    // Hold at the hand's stop distance: backing off if it comes inside, the avoidance on.
    let hold_off_hand = |status| Gate::Hold {
        target: *input.hand,
        stop_distance_m: input.stop_distance_m,
        cap_m_s: input.cap_m_s,
        status,
    };
    let near_tool = (input.hand - input.tool).norm() < input.stop_distance_m + pr.guard_m;
    if near_tool && input.sigma_m > params.uncertainty.max_hand_over_sigma_m {
        // Near the hand on a hand too uncertain to declare the hand-over on (typically the
        // arm hides it from a sensor and the inferred hand is biased by more than its σ
        // says): hold instead of creeping after it, backing off if it comes inside the stop
        // distance; the hand-over waits for a certain hand.
        return hold_off_hand(ControlStatus::UncertainInput);
    }
    if input.in_meeting_zone || near_tool {
        // The hand still coming at the tool fast: the tool does not advance toward it (the
        // person brings the hand; the robot meets it once it slows), it holds where it is,
        // backing off from the hand inside the stop distance, the avoidance on.
        if input.in_operational_space
            && hand_coming_at_the_tool(
                predictor,
                params,
                input.hand,
                input.tool,
                input.stop_distance_m,
            )
        {
            return hold_off_hand(ControlStatus::Following);
        }
        return hand_or_brake();
    }
    // A missing or partial body is not a clear body: hold (the reactive mode holds only on
    // a missing hand; here the body guard needs the body).
    let trunk_tracked = input.body_capsules[REQUIRED_BODY_PART.index()].is_some();
    let Some(body_m) = input.min_body_distance_m.filter(|_| trunk_tracked) else {
        return hold_here(ControlStatus::StaleInput);
    };
    let body_clear = body_m >= pr.body_guard_m;
    // A reach toward none of the meeting spheres (latched for the reach): stay at (or go
    // back to) the ready point.
    let toward_none = input.reach_toward_none
        || predictor
            .prediction()
            .is_some_and(|p| heading_for_no_meeting_sphere(p, input.hand, workspace));
    // A reach under way that the predictor cannot say anything about yet.
    let unpredicted_reach = predictor.reaching() && predictor.prediction().is_none();
    if let Some(p) = predictor.prediction()
        && !toward_none
        && p.meeting_sphere.is_some()
        && p.volume_confidence >= pr.min_confidence
        && body_clear
    {
        return Gate::Follow {
            target: p.target_m,
            stop_distance_m: input.stop_distance_m + pr.prediction_margin_m,
            cap_m_s: input.cap_m_s,
            retreating: false,
            predicted: true,
        };
    }
    if input.in_operational_space && body_clear && !toward_none && !unpredicted_reach {
        return follow_hand;
    }
    let ready = Point3::from(pr.ready_point_m);
    // Stay at `target` with the avoidance on: a hold outside V_OS, a follow of `target`
    // (at it) at `cap_m_s` inside, where `OutsideOperationalSpace` would be wrong.
    let stay = |target: Point3, cap_m_s: f64| {
        if input.in_operational_space {
            Gate::Follow {
                target,
                stop_distance_m: 0.0,
                cap_m_s,
                retreating: false,
                predicted: true,
            }
        } else {
            hold_here(ControlStatus::OutsideOperationalSpace)
        }
    };
    if (input.tool - ready).norm() <= params.phases.home_tolerance_m {
        // Gently with the body clear, at the approach's cap (for the avoidance) when near.
        let cap_m_s = if body_clear {
            pr.ready_speed_m_s.min(input.cap_m_s)
        } else {
            input.cap_m_s
        };
        return stay(ready, cap_m_s);
    }
    // The person over the ready point itself (leaning in): going there would go into them;
    // hold instead (also once the hold's avoidance has taken the arm clear of them, else it
    // would go back toward them and yield again).
    if body_distance_from_m(&ready, input.body_capsules).is_some_and(|d| d < pr.body_guard_m) {
        return stay(*input.tool, input.cap_m_s);
    }
    Gate::Follow {
        target: ready,
        stop_distance_m: 0.0,
        // Back to the ready point at the approach's cap when the body came close, gently
        // otherwise.
        cap_m_s: if body_clear {
            pr.ready_speed_m_s.min(input.cap_m_s)
        } else {
            input.cap_m_s
        },
        retreating: false,
        predicted: true,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::config::{ControllerConfig, ControllerMode, PredictiveConfig};
    use handover_core::Vector3;

    fn params() -> ControllerParams {
        ControllerParams::try_from(ControllerConfig {
            mode: ControllerMode::Predictive,
            ..ControllerConfig::default()
        })
        .unwrap()
    }

    /// A predictor fed an exact minimum-jerk reach toward sphere `i` up to `fraction` of it.
    fn predictor_toward(ws: &Workspace, i: usize, fraction: f64) -> ReachPredictor {
        let c = ws.meeting_spheres[i].center_m;
        let start = c + Vector3::new(0.40, 0.15 * c.y.signum(), -0.40);
        predictor_along(ws, start, c, 1.0, fraction)
    }

    /// A predictor whose hand has come to rest: a reach toward sphere 1 ended 0.5 s ago (its
    /// mean velocity 0, so rule 1's closing-speed hold does not apply whatever the hand).
    fn settled(ws: &Workspace) -> ReachPredictor {
        predictor_toward(ws, 1, 1.5)
    }

    /// A predictor fed an exact minimum-jerk reach of `duration_s` from rest at `start` to
    /// `end` (m, world) up to `fraction` of it, after 0.5 s at rest.
    fn predictor_along(
        ws: &Workspace,
        start: Point3,
        end: Point3,
        duration_s: f64,
        fraction: f64,
    ) -> ReachPredictor {
        let mut p = ReachPredictor::default();
        let cfg = PredictiveConfig::default();
        for k in 0..=((0.5 + fraction * duration_s) * 30.0) as usize {
            let t = k as f64 / 30.0;
            let s = crate::predict::minimum_jerk_fraction((t - 0.5) / duration_s);
            p.observe(
                t,
                Some(start + (end - start) * s),
                &ws.meeting_spheres,
                &cfg,
            );
        }
        p
    }

    #[test]
    fn a_reach_toward_none_of_the_meeting_spheres_leaves_the_tool_at_the_ready_point() {
        let (ws, p) = (Workspace::default(), params());
        let ready = Point3::from(p.predictive.ready_point_m);
        // The default minimum-jerk person's resting right hand, standing at x = 1.0 m.
        let rest = Point3::new(0.95, 0.29, 0.15);
        let (mut named, mut checked) = (0, 0);
        for (what, end) in [
            ("scratching the head", Point3::new(1.0, 0.1, 0.85)),
            ("reaching to the table", Point3::new(0.78, 0.42, 0.02)),
            ("reaching sideways", Point3::new(1.0, 0.75, 0.3)),
        ] {
            for fraction in [0.25, 0.5, 0.75] {
                let pred = predictor_along(&ws, rest, end, 1.0, fraction);
                let Some(pr) = pred.prediction() else {
                    continue;
                };
                checked += 1;
                named += usize::from(pr.meeting_sphere.is_some());
                // The sensed hand on the way.
                let hand = rest + (end - rest) * crate::predict::minimum_jerk_fraction(fraction);
                assert!(
                    heading_for_no_meeting_sphere(pr, &hand, &ws),
                    "{what} at {fraction}: {pr:?}"
                );
                // Wherever it is (in V_OS or not), the ready point.
                for in_os in [false, true] {
                    assert_eq!(
                        anticipate(&pred, &p, &ws, &input(&hand, &ready, in_os), FOLLOW),
                        stay(ready, in_os, 0.1),
                        "{what} at {fraction}"
                    );
                }
            }
        }
        assert!(checked >= 6, "only {checked} predictions");
        // The posterior alone names a sphere for such reaches: the gate is what keeps the
        // tool back.
        assert!(named > 0);
        // A reach toward each meeting sphere is not "none", from a quarter of the way on.
        let mut toward_checked = 0;
        for i in 0..ws.meeting_spheres.len() {
            for fraction in [0.25, 0.5, 0.75] {
                let pred = predictor_toward(&ws, i, fraction);
                let c = ws.meeting_spheres[i].center_m;
                let start = c + Vector3::new(0.40, 0.15 * c.y.signum(), -0.40);
                let hand = start + (c - start) * crate::predict::minimum_jerk_fraction(fraction);
                if let Some(pr) = pred.prediction() {
                    toward_checked += 1;
                    assert!(
                        !heading_for_no_meeting_sphere(pr, &hand, &ws),
                        "{i} {fraction}"
                    );
                }
            }
        }
        // Every sphere at every fraction has a prediction to check.
        assert_eq!(toward_checked, 3 * ws.meeting_spheres.len());
    }

    /// A sensed body of the trunk alone, standing back at x = 1.5 m.
    fn far_trunk() -> [Option<Capsule>; BodyPart::COUNT] {
        let mut body = crate::test_support::NO_BODY;
        body[BodyPart::Trunk.index()] = Some(Capsule::new(
            Point3::new(1.5, 0.0, 0.0),
            Point3::new(1.5, 0.0, 0.6),
            0.15,
        ));
        body
    }

    static FAR_TRUNK: std::sync::LazyLock<[Option<Capsule>; BodyPart::COUNT]> =
        std::sync::LazyLock::new(far_trunk);

    /// The input of one tick: the body clear (0.5 m from every link, the trunk tracked), the
    /// zone without hysteresis, no reach latched toward none.
    fn input<'a>(hand: &'a Point3, tool: &'a Point3, in_os: bool) -> AnticipationInput<'a> {
        AnticipationInput {
            hand,
            tool,
            stop_distance_m: 0.12,
            sigma_m: 0.01,
            cap_m_s: 0.25,
            in_operational_space: in_os,
            in_meeting_zone: in_meeting_zone(false, hand, &Workspace::default()),
            min_body_distance_m: Some(0.5),
            body_capsules: &FAR_TRUNK,
            reach_toward_none: false,
        }
    }

    /// What staying at `at` (the tool's position) looks like: outside V_OS a hold with the
    /// avoidance on (status `OutsideOperationalSpace`), inside a follow of `at` itself at
    /// `cap_m_s`.
    fn stay(at: Point3, in_os: bool, cap_m_s: f64) -> Gate {
        if in_os {
            Gate::Follow {
                target: at,
                stop_distance_m: 0.0,
                cap_m_s,
                retreating: false,
                predicted: true,
            }
        } else {
            hold_at(at, ControlStatus::OutsideOperationalSpace)
        }
    }

    /// A hold at the tool `at` with `status`, the approach's cap 0.25 m/s.
    fn hold_at(at: Point3, status: ControlStatus) -> Gate {
        Gate::Hold {
            target: at,
            stop_distance_m: 0.0,
            cap_m_s: 0.25,
            status,
        }
    }

    const FOLLOW: Gate = Gate::Follow {
        target: Point3::new(0.0, 0.0, 0.0),
        stop_distance_m: 0.12,
        cap_m_s: 0.25,
        retreating: false,
        predicted: false,
    };

    #[test]
    fn near_the_tool_an_uncertain_hand_holds_the_arm() {
        let (ws, p) = (Workspace::default(), params());
        let ready = Point3::from(p.predictive.ready_point_m);
        let pred = predictor_toward(&ws, 1, 0.5);
        let max = p.uncertainty.max_hand_over_sigma_m;
        let near = ready + Vector3::new(0.2, 0.0, 0.0);
        let in_mp = ws.meeting_spheres[0].center_m;
        let still = settled(&ws);
        for predictor in [&pred, &still, &ReachPredictor::default()] {
            let uncertain = AnticipationInput {
                sigma_m: max + 1e-3,
                ..input(&near, &ready, true)
            };
            assert_eq!(
                anticipate(predictor, &p, &ws, &uncertain, FOLLOW),
                Gate::Hold {
                    target: near,
                    stop_distance_m: 0.12,
                    cap_m_s: 0.25,
                    status: ControlStatus::UncertainInput
                }
            );
            // Certain enough to declare on: the sensed hand, as before (unless it is still
            // coming at the tool fast: `pred`'s samples are mid-reach).
            let certain = AnticipationInput {
                sigma_m: max,
                ..uncertain
            };
            let fast = hand_closing_speed_m_s(predictor, &p, &near, &ready)
                .is_some_and(|v| v > p.predictive.max_hand_over_hand_speed_m_s);
            assert_eq!(fast, std::ptr::eq(predictor, &pred));
            let expected = if fast {
                Gate::Hold {
                    target: near,
                    stop_distance_m: 0.12,
                    cap_m_s: 0.25,
                    status: ControlStatus::Following,
                }
            } else {
                FOLLOW
            };
            assert_eq!(anticipate(predictor, &p, &ws, &certain, FOLLOW), expected);
            // Far from the tool, inside a meeting sphere: still the sensed hand (the arm
            // moves toward it, slowed by σ, and holds once near).
            let far = AnticipationInput {
                sigma_m: max + 1e-3,
                ..input(&in_mp, &ready, true)
            };
            if std::ptr::eq(predictor, &pred) {
                // `pred`'s hand is coming at the tool fast: held, not followed.
                assert!(matches!(
                    anticipate(predictor, &p, &ws, &far, FOLLOW),
                    Gate::Hold {
                        status: ControlStatus::Following,
                        ..
                    }
                ));
            } else {
                assert_eq!(anticipate(predictor, &p, &ws, &far, FOLLOW), FOLLOW);
            }
        }
    }

    #[test]
    fn a_missing_body_holds_and_never_counts_as_clear() {
        let (ws, p) = (Workspace::default(), params());
        let ready = Point3::from(p.predictive.ready_point_m);
        let pred = predictor_toward(&ws, 1, 0.5);
        assert!(pred.prediction().unwrap().confidence >= p.predictive.min_confidence);
        let far = Point3::new(1.1, 0.3, 0.15);
        let mid = Point3::new(0.75, 0.0, 0.45);
        let off = ready + Vector3::new(0.0, 0.0, 0.2);
        for (predictor, hand, in_os) in [
            // A confident prediction: no move toward the predicted point without a body.
            (&pred, &far, false),
            (&pred, &mid, true),
            // No prediction, the hand in V_OS: no reactive following without a body either.
            (&ReachPredictor::default(), &mid, true),
        ] {
            for tool in [&ready, &off] {
                let i = AnticipationInput {
                    min_body_distance_m: None,
                    ..input(hand, tool, in_os)
                };
                assert_eq!(
                    anticipate(predictor, &p, &ws, &i, FOLLOW),
                    hold_at(*tool, ControlStatus::StaleInput),
                    "hand {hand:?}, tool {tool:?}"
                );
                // A partly tracked body (every part but the trunk, 0.5 m from the arm) is
                // not a clear body either.
                let mut limbs =
                    crate::test_support::person_capsules(1.0, Point3::new(0.9, 0.2, 0.3));
                limbs[REQUIRED_BODY_PART.index()] = None;
                let partial = AnticipationInput {
                    body_capsules: &limbs,
                    ..input(hand, tool, in_os)
                };
                assert_eq!(
                    anticipate(predictor, &p, &ws, &partial, FOLLOW),
                    hold_at(*tool, ControlStatus::StaleInput),
                    "trunk missing: hand {hand:?}, tool {tool:?}"
                );
                // The same body with its trunk: clear.
                let whole = crate::test_support::person_capsules(1.0, Point3::new(0.9, 0.2, 0.3));
                let tracked = AnticipationInput {
                    body_capsules: &whole,
                    ..input(hand, tool, in_os)
                };
                assert!(!matches!(
                    anticipate(predictor, &p, &ws, &tracked, FOLLOW),
                    Gate::Hold {
                        status: ControlStatus::StaleInput,
                        ..
                    }
                ));
            }
        }
        // The sensed hand inside a meeting sphere: the reactive law, as in the reactive mode
        // (the receiving limb is left out of the body there, so it may be all there is).
        let in_mp = ws.meeting_spheres[0].center_m;
        let i = AnticipationInput {
            min_body_distance_m: None,
            ..input(&in_mp, &ready, true)
        };
        assert_eq!(anticipate(&settled(&ws), &p, &ws, &i, FOLLOW), FOLLOW);
    }

    #[test]
    fn a_body_near_the_arm_sends_the_tool_to_the_ready_point_at_the_approach_cap() {
        let (ws, p) = (Workspace::default(), params());
        let ready = Point3::from(p.predictive.ready_point_m);
        let pred = predictor_toward(&ws, 1, 0.5);
        let off = ready + Vector3::new(0.0, 0.0, 0.2);
        let mid = Point3::new(0.75, 0.0, 0.45);
        let guard = p.predictive.body_guard_m;
        for (predictor, hand, in_os) in [
            (&pred, &Point3::new(1.1, 0.3, 0.15), false),
            (&pred, &mid, true),
            (&ReachPredictor::default(), &mid, true),
        ] {
            let near = AnticipationInput {
                min_body_distance_m: Some(guard - 1e-3),
                ..input(hand, &off, in_os)
            };
            let g = anticipate(predictor, &p, &ws, &near, FOLLOW);
            assert!(
                matches!(g, Gate::Follow { target, stop_distance_m, cap_m_s, predicted: true, .. }
                    if target == ready && stop_distance_m == 0.0 && cap_m_s == 0.25),
                "{g:?}"
            );
            // The person leaning over the ready point itself: hold where it is.
            let mut over = crate::test_support::NO_BODY;
            over[BodyPart::Trunk.index()] = Some(Capsule::new(
                ready + Vector3::new(0.12, 0.0, -0.2),
                ready + Vector3::new(0.12, 0.0, 0.2),
                0.05,
            ));
            let leaning = AnticipationInput {
                body_capsules: &over,
                ..near
            };
            assert_eq!(
                anticipate(predictor, &p, &ws, &leaning, FOLLOW),
                stay(off, in_os, 0.25)
            );
            // At the ready point: hold.
            let there = AnticipationInput {
                tool: &ready,
                ..near
            };
            assert_eq!(
                anticipate(predictor, &p, &ws, &there, FOLLOW),
                stay(ready, in_os, 0.25)
            );
            // At the guard exactly the body is clear: the prediction or the sensed hand.
            let clear = AnticipationInput {
                min_body_distance_m: Some(guard),
                ..near
            };
            let g = anticipate(predictor, &p, &ws, &clear, FOLLOW);
            assert!(
                !matches!(g, Gate::Follow { target, .. } if target == ready),
                "{g:?}"
            );
        }
    }

    /// The pure function and the rule; how the gate keeps (and drops) the state between
    /// ticks is `gating`'s `the_meeting_zone_hysteresis_does_not_survive_a_hand_over`.
    #[test]
    fn the_meeting_zone_has_hysteresis_so_a_hand_on_the_surface_does_not_flicker() {
        let (ws, p) = (Workspace::default(), params());
        let s = ws.meeting_spheres[1];
        // Outward from the sphere, away from the robot.
        let out = Vector3::new(1.0, 0.0, 0.0);
        let at = |d: f64| s.center_m + out * (s.radius_m + d);
        assert!(in_meeting_zone(false, &at(-0.01), &ws));
        assert!(!in_meeting_zone(false, &at(0.01), &ws));
        assert!(in_meeting_zone(true, &at(0.01), &ws));
        assert!(in_meeting_zone(
            true,
            &at(MEETING_ZONE_HYSTERESIS_M - 1e-6),
            &ws
        ));
        assert!(!in_meeting_zone(
            true,
            &at(MEETING_ZONE_HYSTERESIS_M + 1e-6),
            &ws
        ));
        // A hand resting on the surface, ±1 cm of noise, the forearm near the arm when it
        // counts (outside the zone): after it first entered, the sensed hand every tick.
        let ready = Point3::from(p.predictive.ready_point_m);
        let tool = ready + Vector3::new(0.0, 0.0, 0.05);
        let idle = ReachPredictor::default();
        let mut was_in = false;
        let mut gates = Vec::new();
        for k in 0..20 {
            let hand = at(if k % 2 == 0 { -0.01 } else { 0.01 });
            was_in = in_meeting_zone(was_in, &hand, &ws);
            let i = AnticipationInput {
                in_meeting_zone: was_in,
                min_body_distance_m: Some(if was_in { 0.3 } else { 0.05 }),
                ..input(&hand, &tool, true)
            };
            gates.push(anticipate(&idle, &p, &ws, &i, FOLLOW));
        }
        assert!(gates.iter().all(|g| *g == FOLLOW), "{gates:?}");
        // Leaving for good: beyond the band, the body guard again.
        let hand = at(MEETING_ZONE_HYSTERESIS_M + 0.01);
        was_in = in_meeting_zone(was_in, &hand, &ws);
        assert!(!was_in);
    }

    #[test]
    fn each_rule_in_order() {
        let (ws, p) = (Workspace::default(), params());
        let ready = Point3::from(p.predictive.ready_point_m);
        let follow = FOLLOW;
        let idle = ReachPredictor::default();
        // A resting hand outside V_OS: at the ready point, hold; elsewhere, go there slowly.
        let far = Point3::new(1.1, 0.3, 0.15);
        let g = anticipate(&idle, &p, &ws, &input(&far, &ready, false), follow);
        assert_eq!(g, stay(ready, false, 0.1));
        let off = ready + Vector3::new(0.0, 0.0, 0.2);
        let g = anticipate(&idle, &p, &ws, &input(&far, &off, false), follow);
        assert!(
            matches!(g, Gate::Follow { target, stop_distance_m, cap_m_s, predicted: true, .. }
                if target == ready && stop_distance_m == 0.0 && cap_m_s == 0.1),
            "{g:?}"
        );
        // A confident prediction: its hand-over point at the stop distance plus the margin.
        let pred = predictor_toward(&ws, 1, 0.5);
        let pr = *pred.prediction().unwrap();
        assert_eq!(pr.meeting_sphere, Some(1));
        let g = anticipate(&pred, &p, &ws, &input(&far, &ready, false), follow);
        assert!(
            matches!(g, Gate::Follow { target, stop_distance_m, predicted: true, .. }
                if target == pr.target_m && (stop_distance_m - 0.14).abs() < 1e-12),
            "{g:?}"
        );
        // The hand inside a meeting sphere, or near the tool: the sensed hand wins (a hand
        // that has slowed; `pred`'s samples are mid-reach, see
        // `a_hand_coming_at_the_tool_fast_holds_the_tool`).
        let still = settled(&ws);
        let in_mp = ws.meeting_spheres[0].center_m;
        assert_eq!(
            anticipate(&still, &p, &ws, &input(&in_mp, &ready, true), follow),
            follow
        );
        let near = ready + Vector3::new(0.2, 0.0, 0.0);
        assert_eq!(
            anticipate(&still, &p, &ws, &input(&near, &ready, true), follow),
            follow
        );
        assert_eq!(
            anticipate(&pred, &p, &ws, &input(&near, &ready, false), follow),
            Gate::Brake(ControlStatus::OutsideOperationalSpace)
        );
        // No confident prediction and the hand in V_OS: the reactive law.
        let mid = Point3::new(0.75, 0.0, 0.45);
        assert_eq!(
            anticipate(&idle, &p, &ws, &input(&mid, &ready, true), follow),
            follow
        );
    }

    /// A hand inside a meeting sphere still coming at the tool fast (0.5 m/s along the
    /// hand→tool direction): the tool holds where it is (back-off and avoidance on) instead
    /// of following it; the same hand coming slowly (0.1 m/s), or moving away at 0.5 m/s,
    /// is followed. Before the rule the fast one was followed too.
    #[test]
    fn a_hand_coming_at_the_tool_fast_holds_the_tool() {
        let (ws, p) = (Workspace::default(), params());
        let hand = ws.meeting_spheres[0].center_m;
        let tool = hand + Vector3::new(-0.25, 0.0, 0.05);
        let u = (tool - hand).normalize();
        let cfg = PredictiveConfig::default();
        // The predictor fed 1 s of the hand moving at `v` (m/s) along `u`, ending at `hand`.
        let moving = |v: f64| {
            let mut pr = ReachPredictor::default();
            for k in 0..=30 {
                let t = k as f64 / 30.0;
                let at = hand - u * v * (1.0 - t);
                pr.observe(t, Some(at), &ws.meeting_spheres, &cfg);
            }
            pr
        };
        let inp = input(&hand, &tool, true);
        assert!(inp.in_meeting_zone);
        let fast = moving(0.5);
        let v = hand_closing_speed_m_s(&fast, &p, &hand, &tool).unwrap();
        assert!((v - 0.5).abs() < 1e-9, "{v}");
        assert_eq!(
            anticipate(&fast, &p, &ws, &inp, FOLLOW),
            Gate::Hold {
                target: hand,
                stop_distance_m: 0.12,
                cap_m_s: 0.25,
                status: ControlStatus::Following,
            }
        );
        for v in [0.1, -0.5] {
            assert_eq!(anticipate(&moving(v), &p, &ws, &inp, FOLLOW), FOLLOW, "{v}");
        }
        // The same fast hand 0.6 m from the tool, 0.48 m beyond the stop distance (more than
        // 0.5 m/s × 0.417 s): followed (the tool gains ground while the hand is far).
        let far_tool = hand + u * 0.6;
        assert!(in_meeting_zone(false, &hand, &ws));
        assert_eq!(
            anticipate(&fast, &p, &ws, &input(&hand, &far_tool, true), FOLLOW),
            FOLLOW
        );
        // Outside V_OS the brake of rule 1 stays.
        assert_eq!(
            anticipate(&fast, &p, &ws, &input(&hand, &tool, false), FOLLOW),
            Gate::Brake(ControlStatus::OutsideOperationalSpace)
        );
    }

    /// Issue 15 review: between the onset and the first fit (`MIN_FIT_SAMPLES` samples),
    /// the predictor knows a reach is under way but has no prediction; the sensed hand in
    /// V_OS is then not followed (it could be going to the head): the ready point.
    #[test]
    fn a_reach_without_a_prediction_yet_keeps_the_tool_at_the_ready_point() {
        let (ws, p) = (Workspace::default(), params());
        let ready = Point3::from(p.predictive.ready_point_m);
        let off = ready + Vector3::new(0.0, 0.0, 0.2);
        let (rest, end) = (Point3::new(0.95, 0.29, 0.15), Point3::new(0.75, 0.1, 0.45));
        let cfg = PredictiveConfig::default();
        let mut unpredicted = 0;
        // Fast reaches: the onset test fires a few samples after the traced-back onset.
        for duration_s in [0.3, 0.4, 0.6] {
            let mut pred = ReachPredictor::default();
            for k in 0..=45 {
                let t = k as f64 / 30.0;
                let hand = rest
                    + (end - rest) * crate::predict::minimum_jerk_fraction((t - 0.5) / duration_s);
                pred.observe(t, Some(hand), &ws.meeting_spheres, &cfg);
                if !(pred.reaching() && pred.prediction().is_none()) {
                    continue;
                }
                unpredicted += 1;
                for tool in [&ready, &off] {
                    let i = input(&hand, tool, true);
                    assert!(!i.in_meeting_zone && (hand - tool).norm() > 0.22);
                    let g = anticipate(&pred, &p, &ws, &i, FOLLOW);
                    let expected = if tool == &ready {
                        stay(ready, true, 0.1)
                    } else {
                        Gate::Follow {
                            target: ready,
                            stop_distance_m: 0.0,
                            cap_m_s: 0.1,
                            retreating: false,
                            predicted: true,
                        }
                    };
                    assert_eq!(g, expected, "tick {k}");
                }
            }
        }
        println!("{unpredicted} ticks of a reach without a prediction");
        assert!(unpredicted >= 1, "no tick of a reach without a prediction");
        // Resting (no reach): the hand in V_OS is followed, as before.
        let idle = ReachPredictor::default();
        let mid = Point3::new(0.75, 0.1, 0.45);
        assert_eq!(
            anticipate(&idle, &p, &ws, &input(&mid, &off, true), FOLLOW),
            FOLLOW
        );
    }

    /// A fitted endpoint within [`NO_MEETING_SPHERE_MIN_LEAD_M`] of the hand gives no
    /// heading: the fitted reach's own direction (rest point to endpoint) is judged instead,
    /// so a reach toward a sphere whose fit falls short at the hand is not "none of them";
    /// a resolvable lead away from every sphere still is, and so is a fit without any
    /// direction with the hand far from every sphere.
    #[test]
    fn an_endpoint_at_the_hand_gives_no_heading_toward_none() {
        let ws = Workspace::default();
        let c = ws.meeting_spheres[3].center_m;
        // A reach from 0.6 m beyond the low left sphere toward it, a tenth of the way on,
        // the hand still farther than r + margin from every center.
        let start = c + Vector3::new(0.6, -0.1, 0.1);
        let hand = start + (c - start) * 0.1;
        let far = ws
            .meeting_spheres
            .iter()
            .all(|s| (hand - s.center_m).norm() > s.radius_m + NO_MEETING_SPHERE_MARGIN_M);
        assert!(far);
        let mut pr = *predictor_toward(&ws, 3, 0.5).prediction().unwrap();
        pr.start_m = start;
        // The fit's endpoint 6 mm behind the hand (away from the spheres): the old ray from
        // the hand toward it said "none of them".
        let back = Vector3::new(1.0, 0.0, 0.2).normalize();
        pr.endpoint_m = hand + back * 0.006;
        assert!(!heading_for_no_meeting_sphere(&pr, &hand, &ws));
        // A resolvable lead away from every sphere: none of them.
        pr.endpoint_m = hand + back * 2.0 * NO_MEETING_SPHERE_MIN_LEAD_M;
        assert!(heading_for_no_meeting_sphere(&pr, &hand, &ws));
        // No direction at all (rest point, endpoint and hand within millimetres): the hand
        // itself, far from every sphere.
        pr.endpoint_m = hand + back * 0.006;
        pr.start_m = hand - back * 0.006;
        assert!(heading_for_no_meeting_sphere(&pr, &hand, &ws));
    }

    /// Issue 15 review: once a reach was decided toward none of the meeting spheres
    /// (`TOWARD_NONE_CONFIRM_TICKS` ticks in a row) it stays so until it ends, whatever later
    /// fits say (no flipping between the ready point and a target); fewer ticks do not
    /// decide it; the latch drops between reaches.
    #[test]
    fn the_none_of_them_decision_is_latched_for_the_reach() {
        let (ws, p) = (Workspace::default(), params());
        let ready = Point3::from(p.predictive.ready_point_m);
        let off = ready + Vector3::new(0.0, 0.0, 0.2);
        let n = TOWARD_NONE_CONFIRM_TICKS;
        let toward = predictor_toward(&ws, 1, 0.5);
        let pr = *toward.prediction().unwrap();
        let c = ws.meeting_spheres[1].center_m;
        let start = c + Vector3::new(0.40, 0.15, -0.40);
        let hand = start + (c - start) * crate::predict::minimum_jerk_fraction(0.5);
        assert!(toward.reaching() && pr.confidence >= p.predictive.min_confidence);
        assert!(!heading_for_no_meeting_sphere(&pr, &hand, &ws));
        // This tick's fit names sphere 1, but the reach was decided: it stays decided, and
        // the tool goes to the ready point.
        assert_eq!(reach_toward_none_ticks(n, &toward, Some(&hand), &ws), n);
        let latched = AnticipationInput {
            reach_toward_none: true,
            ..input(&hand, &off, true)
        };
        let g = anticipate(&toward, &p, &ws, &latched, FOLLOW);
        assert!(
            matches!(g, Gate::Follow { target, predicted: true, .. } if target == ready),
            "{g:?}"
        );
        // Not decided yet: a tick toward the sphere restarts the count, and the tool goes to
        // the predicted point.
        assert_eq!(reach_toward_none_ticks(n - 1, &toward, Some(&hand), &ws), 0);
        let g = anticipate(&toward, &p, &ws, &input(&hand, &off, true), FOLLOW);
        assert!(
            matches!(g, Gate::Follow { target, .. } if target == pr.target_m),
            "{g:?}"
        );
        // A reach to the head, fed tick by tick: decided within the first half of the reach,
        // and kept for the rest of it (a tick without a hand included); between reaches, 0.
        let rest = Point3::new(0.95, 0.29, 0.15);
        let head = Point3::new(1.0, 0.1, 0.85);
        let cfg = PredictiveConfig::default();
        let mut pred = ReachPredictor::default();
        let (mut ticks, mut decided_at) = (0, None);
        for k in 0..=45 {
            let t = k as f64 / 30.0;
            let h = rest + (head - rest) * crate::predict::minimum_jerk_fraction(t - 0.5);
            pred.observe(t, Some(h), &ws.meeting_spheres, &cfg);
            let hand = (k != 30).then_some(&h);
            let before = ticks;
            ticks = reach_toward_none_ticks(ticks, &pred, hand, &ws);
            if before >= n {
                assert_eq!(ticks, before, "tick {k}: the decision was dropped");
            }
            if ticks >= n {
                decided_at.get_or_insert(t - 0.5);
            }
        }
        let decided_at = decided_at.expect("never decided");
        println!("reach to the head decided at {decided_at:.2} s of 1 s");
        assert!(decided_at <= 0.5, "decided at {decided_at} s");
        assert_eq!(
            reach_toward_none_ticks(n, &ReachPredictor::default(), Some(&rest), &ws),
            0
        );
        // The decision belongs to its reach: on the same reach it stays, and a reach begun
        // since (here the head reach's predictor has begun at least one: the count was made
        // for reach 0) starts from 0 — one tick heading for none counts 1, not `n`.
        let reach = pred.reaches_begun();
        assert!(reach >= 1 && pred.reaching());
        assert_eq!(
            reach_toward_none_latch(n, reach, &pred, Some(&head), &ws),
            (n, reach)
        );
        let (fresh, now) = reach_toward_none_latch(n, reach - 1, &pred, Some(&head), &ws);
        assert_eq!(now, reach);
        assert!(fresh <= 1, "a new reach inherited the decision: {fresh}");
    }
}
