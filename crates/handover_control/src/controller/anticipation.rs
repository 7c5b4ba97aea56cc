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

/// The "none of them" hypothesis beside the posterior over the meeting spheres (which is
/// normalised over the spheres, so it names one even for a reach toward none, such as a
/// hand going to the head or to the table): true if the ray from the sensed `hand` (m,
/// world) toward the fitted endpoint `endpoint_m`, `{p_h + t u, t ≥ 0}` with
/// `u = (endpoint − p_h)/|endpoint − p_h|` (the hand itself when the two coincide within
/// 1 mm), passes farther than `r + NO_MEETING_SPHERE_MARGIN_M` from every meeting sphere's
/// center. A ray, not the endpoint: early in a reach the fit falls short and half-way
/// through a curved recorded reach it overshoots by metres, but it points where the hand is
/// heading.
pub fn heading_for_no_meeting_sphere(
    prediction: &crate::predict::ReachPrediction,
    hand: &Point3,
    workspace: &Workspace,
) -> bool {
    let to_end = prediction.endpoint_m - hand;
    let n = to_end.norm();
    workspace.meeting_spheres.iter().all(|s| {
        let to_c = s.center_m - hand;
        let miss = if n < 1e-3 {
            to_c.norm()
        } else {
            let u = to_end / n;
            (to_c - u * to_c.dot(&u).max(0.0)).norm()
        };
        miss > s.radius_m + NO_MEETING_SPHERE_MARGIN_M
    })
}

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

/// The predictive approach, in this order (the first that applies):
/// 1. the sensed hand within `stop distance + guard_m` of the tool and σ_hand above
///    `uncertainty.max_hand_over_sigma_m` (too uncertain to declare a hand-over on; in the
///    fault matrix with sensor B blind the arm hid the hand from sensor A, whose inferred
///    hand was 0.12 m off with σ 0.05 m, and following it brought the tool 0.075 m from the
///    true hand): `Brake(UncertainInput)`, hold until the hand is certain again; else the
///    sensed hand inside a meeting sphere V_MP (with the hysteresis band
///    [`MEETING_ZONE_HYSTERESIS_M`] once inside), or within `stop distance + guard_m` of
///    the tool: `follow_hand` (the reactive law on the sensed hand; the prediction never
///    holds the tool in the hand's way), or `Brake(OutsideOperationalSpace)` if p_h ∉ V_OS;
/// 2. no sensed body (`min_body_distance_m` is `None`: the body occluded,
///    lost or stale, only the hand seen): `Brake(StaleInput)`, hold where it is: without a
///    body the guard cannot be judged, and a missing body never counts as clear;
/// 3. a prediction naming a meeting sphere whose meeting volume (the spheres connected to it
///    by overlaps) has a posterior `volume_confidence` ≥ `min_confidence`, not heading
///    for none of them ([`heading_for_no_meeting_sphere`]: then rule 5), and the
///    sensed body at least `body_guard_m` from every link: follow the predicted hand-over
///    point `target_m` (the posterior mean over that volume) to the stop distance
///    `R_H + k σ_hand + prediction_margin_m` at the approach's cap;
/// 4. p_h ∈ V_OS and the body at least `body_guard_m` away, and no reach toward none of
///    the meeting spheres under way: `follow_hand`, as the reactive law (after such a reach
///    has ended, a hand resting in V_OS is followed again);
/// 5. otherwise (the person in view but not reaching toward a meeting sphere, or the body
///    near the arm): the ready point `ready_point_m`, at `ready_speed_m_s` (at the approach's
///    cap when the body is near), or `Brake(OutsideOperationalSpace)` (hold) once within
///    `phases.home_tolerance_m` of it, or when the body is near the arm and the sensed body
///    is within `body_guard_m` of the ready point itself (the person leaning over it: the
///    move there would go into them).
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
    let near_tool = (input.hand - input.tool).norm() < input.stop_distance_m + pr.guard_m;
    if near_tool && input.sigma_m > params.uncertainty.max_hand_over_sigma_m {
        // Near the hand on a hand too uncertain to declare the hand-over on (typically the
        // arm hides it from a sensor and the inferred hand is biased by more than its σ
        // says): hold instead of creeping after it; the hand-over waits for a certain hand.
        return Gate::Brake(ControlStatus::UncertainInput);
    }
    if input.in_meeting_zone || near_tool {
        return hand_or_brake();
    }
    // A missing body is not a clear body: hold, as the reactive mode does on missing data.
    let Some(body_m) = input.min_body_distance_m else {
        return Gate::Brake(ControlStatus::StaleInput);
    };
    let body_clear = body_m >= pr.body_guard_m;
    // A reach toward none of the meeting spheres: stay at (or go back to) the ready point.
    let toward_none = predictor
        .prediction()
        .is_some_and(|p| heading_for_no_meeting_sphere(p, input.hand, workspace));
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
    if input.in_operational_space && body_clear && !toward_none {
        return follow_hand;
    }
    let ready = Point3::from(pr.ready_point_m);
    if (input.tool - ready).norm() <= params.phases.home_tolerance_m {
        return Gate::Brake(ControlStatus::OutsideOperationalSpace);
    }
    // The body near the arm and the person over the ready point itself (leaning in): going
    // there would go into them; hold instead.
    if !body_clear
        && body_distance_from_m(&ready, input.body_capsules).is_some_and(|d| d < pr.body_guard_m)
    {
        return Gate::Brake(ControlStatus::OutsideOperationalSpace);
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
                        Gate::Brake(ControlStatus::OutsideOperationalSpace),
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
        for i in 0..ws.meeting_spheres.len() {
            for fraction in [0.25, 0.5, 0.75] {
                let pred = predictor_toward(&ws, i, fraction);
                let c = ws.meeting_spheres[i].center_m;
                let start = c + Vector3::new(0.40, 0.15 * c.y.signum(), -0.40);
                let hand = start + (c - start) * crate::predict::minimum_jerk_fraction(fraction);
                if let Some(pr) = pred.prediction() {
                    assert!(
                        !heading_for_no_meeting_sphere(pr, &hand, &ws),
                        "{i} {fraction}"
                    );
                }
            }
        }
    }

    /// The input of one tick: the body clear (0.5 m from every link), the zone without
    /// hysteresis.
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
            body_capsules: &crate::test_support::NO_BODY,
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
        for predictor in [&pred, &ReachPredictor::default()] {
            let uncertain = AnticipationInput {
                sigma_m: max + 1e-3,
                ..input(&near, &ready, true)
            };
            assert_eq!(
                anticipate(predictor, &p, &ws, &uncertain, FOLLOW),
                Gate::Brake(ControlStatus::UncertainInput)
            );
            // Certain enough to declare on: the sensed hand, as before.
            let certain = AnticipationInput {
                sigma_m: max,
                ..uncertain
            };
            assert_eq!(anticipate(predictor, &p, &ws, &certain, FOLLOW), FOLLOW);
            // Far from the tool, inside a meeting sphere: still the sensed hand (the arm
            // moves toward it, slowed by σ, and holds once near).
            let far = AnticipationInput {
                sigma_m: max + 1e-3,
                ..input(&in_mp, &ready, true)
            };
            assert_eq!(anticipate(predictor, &p, &ws, &far, FOLLOW), FOLLOW);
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
                    Gate::Brake(ControlStatus::StaleInput),
                    "hand {hand:?}, tool {tool:?}"
                );
            }
        }
        // The sensed hand inside a meeting sphere: the reactive law, as in the reactive mode
        // (the receiving limb is left out of the body there, so it may be all there is).
        let in_mp = ws.meeting_spheres[0].center_m;
        let i = AnticipationInput {
            min_body_distance_m: None,
            ..input(&in_mp, &ready, true)
        };
        assert_eq!(anticipate(&pred, &p, &ws, &i, FOLLOW), FOLLOW);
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
                Gate::Brake(ControlStatus::OutsideOperationalSpace)
            );
            // At the ready point: hold.
            let there = AnticipationInput {
                tool: &ready,
                ..near
            };
            assert_eq!(
                anticipate(predictor, &p, &ws, &there, FOLLOW),
                Gate::Brake(ControlStatus::OutsideOperationalSpace)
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
        assert_eq!(g, Gate::Brake(ControlStatus::OutsideOperationalSpace));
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
        // The hand inside a meeting sphere, or near the tool: the sensed hand wins.
        let in_mp = ws.meeting_spheres[0].center_m;
        assert_eq!(
            anticipate(&pred, &p, &ws, &input(&in_mp, &ready, true), follow),
            follow
        );
        let near = ready + Vector3::new(0.2, 0.0, 0.0);
        assert_eq!(
            anticipate(&pred, &p, &ws, &input(&near, &ready, true), follow),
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
}
