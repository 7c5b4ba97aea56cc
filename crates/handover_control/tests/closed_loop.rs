//! Closed loop with the first-order servo at 30 Hz (the paper's set-up).

mod common;

use common::Loop;
use handover_control::test_support::{DT, NO_BODY, input_at, person_capsules};
use handover_control::{AvoidanceMode, Controller, ControllerConfig, ControllerParams, SsmMode};
use handover_core::{ControlStatus, Point3, TimeNs, Workspace};
use handover_robot::{ArmModel, PAPER_Q0_RAD};

fn controller(cfg: ControllerConfig) -> Controller {
    let model = ArmModel::iiwa14();
    let params = ControllerParams::try_from(cfg).unwrap();
    Controller::new(&model, params, Workspace::default()).unwrap()
}

/// The center of meeting sphere `k` of the default workspace (m, world).
fn meeting_point(k: usize) -> Point3 {
    Workspace::default().meeting_spheres[k].center_m
}

/// Paper: "the hand-over happens in all cases at the distance R_H = 0.1 m". The hand-over is
/// declared when the 5-tick median of the distance is ≤ R_H + 3 mm, and the robot then brakes
/// to a standstill where it is, so the tool stops within R_H ± 4 mm.
const R_H_TOL_M: f64 = 0.004;

/// A configuration whose hold does not time out within a test.
fn long_hold() -> ControllerConfig {
    let mut cfg = ControllerConfig::default();
    cfg.phases.hold_timeout_s = 100.0;
    cfg
}

#[test]
fn static_hand_reached_at_r_h_with_orientation_held() {
    for (mode, with_body) in [
        (AvoidanceMode::Paper, false),
        (AvoidanceMode::Paper, true),
        (AvoidanceMode::WholeArm, true),
    ] {
        for sphere in Workspace::default().meeting_spheres {
            let hand = sphere.center_m;
            let mut cfg = long_hold();
            cfg.avoidance.mode = mode;
            let mut lp = Loop::new(controller(cfg), &PAPER_Q0_RAD);
            // Person far enough to reach with a straight arm.
            let body = if with_body {
                person_capsules(1.15, hand)
            } else {
                NO_BODY
            };
            let mut reached_at = None;
            let mut last = None;
            let mut declared_distance = f64::NAN;
            for k in 0..360 {
                let (out, v) = lp.tick(Some(hand), &body);
                assert!(v <= 0.25 * 1.01, "tick {k}: TCP speed {v}");
                if out.status == ControlStatus::HandOverReached && reached_at.is_none() {
                    reached_at = Some(k);
                    declared_distance = (hand - lp.tool()).norm();
                }
                if let Some(r) = reached_at {
                    // Hold: ≤ 5 mm/s within 0.2 s (6 ticks) of the declaration, no retreat.
                    assert_eq!(out.status, ControlStatus::HandOverReached, "tick {k}");
                    if k >= r + 6 {
                        assert!(v <= 0.005, "tick {k}: {v} m/s in the hold");
                    }
                    let d = (hand - lp.tool()).norm();
                    assert!(d <= declared_distance + 0.001, "backed off to {d}");
                }
                last = Some(out);
            }
            let out = last.unwrap();
            let d = (hand - lp.tool()).norm();
            assert!(
                reached_at.is_some(),
                "{mode:?} body={with_body} {hand:?}: never reached, d = {d}, status {:?}",
                out.status
            );
            assert_eq!(out.status, ControlStatus::HandOverReached);
            assert!(
                (d - 0.1).abs() <= R_H_TOL_M,
                "{mode:?} body={with_body} {hand:?}: final distance {d}"
            );
            // Braked at the declaration, the orientation loop stops too: within 0.6°.
            assert!(
                out.orientation_error_norm < 5e-3,
                "orientation error {}",
                out.orientation_error_norm
            );
            // At 0.25 m/s from ~0.6–0.9 m away, it takes a few seconds, not forever.
            assert!(reached_at.unwrap() < 200, "reached at tick {reached_at:?}");
        }
    }
}

#[test]
fn outside_operational_space_holds_then_follows() {
    let mut lp = Loop::new(controller(ControllerConfig::default()), &PAPER_Q0_RAD);
    let far = Point3::new(1.3, 0.0, 0.5);
    for _ in 0..10 {
        let (out, _) = lp.tick(Some(far), &NO_BODY);
        assert_eq!(out.status, ControlStatus::OutsideOperationalSpace);
        // At rest, the brake command is zero.
        assert!(out.qd_cmd.iter().all(|x| *x == 0.0));
    }
    let mut speed = 0.0;
    for _ in 0..20 {
        let (out, v) = lp.tick(Some(Point3::new(0.5, 0.0, 0.6)), &NO_BODY);
        assert!(out.status.is_moving(), "{:?}", out.status);
        speed = v;
    }
    assert!(speed > 0.2, "moving at {speed} m/s");
    // Missing hand: brake to a standstill, TCP ≤ 0.05 m/s within 2 ticks (67 ms).
    let (out, _) = lp.tick(None, &NO_BODY);
    assert_eq!(out.status, ControlStatus::StaleInput);
    let (_, v2) = lp.tick(None, &NO_BODY);
    assert!(
        v2 <= 0.05,
        "still at {v2} m/s two ticks after the input went stale"
    );
    let (out, v3) = lp.tick(None, &NO_BODY);
    assert_eq!(out.status, ControlStatus::StaleInput);
    assert!(v3 <= 0.005, "{v3}");
}

#[test]
fn moving_hand_is_tracked() {
    // A hand sweeping sideways at 0.1 m/s, outside every meeting sphere, no body: after the
    // transient the tool trails the hand at R_H plus the lag v/C = 0.01 m (plus servo lag).
    let mut lp = Loop::new(controller(ControllerConfig::default()), &PAPER_Q0_RAD);
    let mut worst: f64 = 0.0;
    for k in 0..300 {
        let t = k as f64 * DT;
        let y = -0.3 + 0.1 * (t - 3.0).clamp(0.0, 6.0);
        let hand = Point3::new(0.45, y, 0.9);
        let (out, v) = lp.tick(Some(hand), &NO_BODY);
        assert!(v <= 0.25 * 1.01);
        if t > 4.0 && t < 9.0 {
            assert_eq!(out.status, ControlStatus::Following, "tick {k}");
            let d = out.hand_tool_distance_m.unwrap();
            worst = worst.max((d - 0.1).abs());
        }
    }
    assert!(worst < 0.025, "tracking error {worst}");
    let d = (Point3::new(0.45, 0.3, 0.9) - lp.tool()).norm();
    assert!((d - 0.1).abs() < 0.005, "final distance {d}");
}

#[test]
fn hand_over_unlatches_when_the_hand_leaves() {
    let hand = meeting_point(2);
    let mut lp = Loop::new(controller(long_hold()), &PAPER_Q0_RAD);
    for _ in 0..200 {
        lp.tick(Some(hand), &NO_BODY);
    }
    assert!(lp.ctrl.state.hand_over_latched.is_some());
    // The hand moves within the sphere: still latched, robot holds.
    let (out, _) = lp.tick(
        Some(hand + handover_core::Vector3::new(0.0, 0.0, 0.05)),
        &NO_BODY,
    );
    assert_eq!(out.status, ControlStatus::HandOverReached);
    // The hand leaves the sphere: after 5 ticks outside (one frame is not enough) released,
    // and the robot retreats to its start pose.
    let away = Point3::new(0.4, 0.0, 0.95);
    for _ in 0..4 {
        let (out, _) = lp.tick(Some(away), &NO_BODY);
        assert_eq!(out.status, ControlStatus::HandOverReached);
    }
    let (out, _) = lp.tick(Some(away), &NO_BODY);
    assert!(lp.ctrl.state.hand_over_latched.is_none());
    assert_eq!(out.status, ControlStatus::Retreating);
}

#[test]
fn singular_stretched_configuration_stays_finite_and_bounded() {
    let model = ArmModel::iiwa14();
    let q = [0.0; 7];
    let mut lp = Loop::new(controller(ControllerConfig::default()), &q);
    let mut saw_singular = false;
    for k in 0..150 {
        let hand = Point3::new(0.3, 0.1, 1.0);
        let (out, v) = lp.tick(Some(hand), &NO_BODY);
        saw_singular |= out.status == ControlStatus::NearSingularity;
        assert!(out.qd_cmd.iter().all(|x| x.is_finite()));
        assert!(v <= 0.25 * 1.01, "tick {k}: {v}");
        for (i, j) in model.joints.iter().enumerate() {
            let vmax = j.limits.velocity.unwrap();
            assert!(out.qd_cmd[i].abs() <= vmax * (1.0 + 1e-12));
        }
    }
    assert!(saw_singular, "q = 0 is singular; the status should say so");
    // It left the singularity and made progress toward the hand.
    let d = (Point3::new(0.3, 0.1, 1.0) - lp.tool()).norm();
    assert!(d < 0.2, "distance {d}");
}

#[test]
fn joint_limits_are_respected_when_the_target_pulls_past_them() {
    // Start with joint 4 (elbow, ±120°) 0.1 rad from its limit and ask for a pose that
    // would bend it further; also start with joint 1 at its limit.
    let model = ArmModel::iiwa14();
    let mut q = PAPER_Q0_RAD;
    q[3] = -120f64.to_radians() + 0.1;
    q[0] = 170f64.to_radians();
    let mut lp = Loop::new(controller(ControllerConfig::default()), &q);
    let mut saw_limit = false;
    for _ in 0..200 {
        let (out, _) = lp.tick(Some(Point3::new(0.1, -0.2, 0.45)), &NO_BODY);
        saw_limit |= out.status == ControlStatus::AtJointLimit;
        for (i, j) in model.joints.iter().enumerate() {
            assert!(lp.q[i] >= j.limits.lower - 1e-12 && lp.q[i] <= j.limits.upper + 1e-12);
            assert!(out.qd_cmd[i].is_finite());
        }
    }
    assert!(saw_limit);
}

#[test]
fn invalid_input_gives_zero_and_stale() {
    let model = ArmModel::iiwa14();
    let mut data = model.new_data();
    let mut c = controller(ControllerConfig::default());
    let q = [f64::NAN; 7];
    let qd = [0.0; 7];
    for (qq, dt) in [
        (&q[..], DT),
        (&PAPER_Q0_RAD[..3], DT),
        (&PAPER_Q0_RAD[..], 0.0),
    ] {
        let input = handover_control::ControllerInput {
            dt_s: dt,
            ..input_at(
                qq,
                &qd,
                Some(Point3::new(0.5, 0.0, 0.6)),
                &NO_BODY,
                TimeNs(0),
            )
        };
        let out = c.step(&model, &mut data, &input);
        assert_eq!(out.status, ControlStatus::StaleInput);
        assert!(out.qd_cmd.iter().all(|x| *x == 0.0));
    }
}

#[test]
fn ssm_scale_speed_keeps_the_margin_non_negative() {
    // A person close to the table, hand held out (outside every meeting sphere, so the hand
    // itself counts for the separation): the robot approaches it.
    let hand = Point3::new(0.6, 0.0, 0.75);
    let body = person_capsules(0.85, hand);
    let mut worst_monitor = f64::INFINITY;
    for mode in [SsmMode::MonitorOnly, SsmMode::ScaleSpeed] {
        let mut cfg = ControllerConfig::default();
        cfg.ssm.mode = mode;
        let mut lp = Loop::new(controller(cfg), &PAPER_Q0_RAD);
        let mut limited = 0;
        for k in 0..200 {
            let (out, _) = lp.tick(Some(hand), &body);
            let margin = out.ssm.margin_m.unwrap();
            if k > 0 && out.qd_cmd.norm() > 0.0 && out.ssm.robot_speed_m_s > 0.0 {
                match mode {
                    SsmMode::MonitorOnly => worst_monitor = worst_monitor.min(margin),
                    SsmMode::ScaleSpeed => assert!(margin >= -1e-9, "tick {k}: margin {margin}"),
                }
            }
            if out.status == ControlStatus::SeparationLimited {
                limited += 1;
                assert!(out.ssm.scale < 1.0);
            }
        }
        assert_eq!(
            limited > 0,
            mode == SsmMode::ScaleSpeed,
            "{mode:?}: {limited}"
        );
    }
    // Monitor-only never scales; its margin is only logged.
    assert!(worst_monitor.is_finite());
}

#[test]
fn whole_arm_moves_the_elbow_away_while_the_hand_task_holds() {
    use handover_core::{BodyPart, Capsule};
    let hand = Point3::new(0.45, -0.1, 0.95);
    let mut results = Vec::new();
    for mode in [AvoidanceMode::Paper, AvoidanceMode::WholeArm] {
        let mut cfg = ControllerConfig::default();
        cfg.avoidance.mode = mode;
        cfg.null_space_gain_per_s = 0.0;
        let mut lp = Loop::new(controller(cfg), &PAPER_Q0_RAD);
        for _ in 0..150 {
            lp.tick(Some(hand), &NO_BODY);
        }
        lp.tool();
        let elbow = lp.data.origins_in_base[3];
        // An obstacle (someone's other hand, a ball of 5 cm) 0.25 m from the elbow, on the
        // side away from the tool.
        let away = (elbow - lp.tool()).normalize();
        let ball = elbow + away * 0.25;
        let mut body = [None; BodyPart::COUNT];
        body[BodyPart::HandLeft.index()] = Some(Capsule::new(ball, ball, 0.05));
        let d0 = (lp.data.origins_in_base[3] - ball).norm();
        for _ in 0..150 {
            lp.tick(Some(hand), &body);
        }
        lp.tool();
        let d1 = (lp.data.origins_in_base[3] - ball).norm();
        let hand_dist = (hand - lp.tool()).norm();
        results.push((mode, d1 - d0, hand_dist));
    }
    let (_, paper_gain, paper_hand) = results[0];
    let (_, whole_gain, whole_hand) = results[1];
    assert!(whole_gain > 0.02, "elbow moved away by {whole_gain} m");
    assert!(
        whole_gain > paper_gain + 0.02,
        "{whole_gain} vs paper {paper_gain}"
    );
    // The hand task keeps priority in both.
    assert!((whole_hand - 0.1).abs() < 0.01, "{whole_hand}");
    assert!((paper_hand - 0.1).abs() < 0.01, "{paper_hand}");
}

/// A person standing close, arm bent: the upper arm and trunk are within ρ of the tool at
/// R_H. With the approach priority (default) the hand-over is reached at R_H; without it the
/// repulsion balances the following term short of R_H and it never is (the failure the
/// default scenario's recorded reaches showed).
#[test]
fn body_behind_a_bent_arm_does_not_hold_the_tool_short_of_r_h() {
    let hand = meeting_point(0);
    let body = person_capsules(hand.x + 0.30, hand);
    for priority in [true, false] {
        let mut cfg = long_hold();
        cfg.avoidance.approach_priority_in_hand_over_zone = priority;
        let mut lp = Loop::new(controller(cfg), &PAPER_Q0_RAD);
        let mut reached = false;
        let mut min_body = f64::INFINITY;
        for _ in 0..360 {
            let (out, _) = lp.tick(Some(hand), &body);
            reached |= out.status == ControlStatus::HandOverReached;
            min_body = min_body.min(out.min_body_distance_m.unwrap_or(f64::INFINITY));
        }
        let d = (hand - lp.tool()).norm();
        if priority {
            assert!(reached, "not reached, d = {d}");
            assert!((d - 0.1).abs() <= R_H_TOL_M, "final distance {d}");
            // The rest of the body still keeps its distance: the tool never touches it.
            assert!(min_body > 0.0, "tool touched the body: {min_body}");
        } else {
            assert!(
                !reached,
                "reached without priority (d = {d}): the test set-up is not the hard case"
            );
            // Held short of the declaration limit R_H + 3 mm.
            assert!(d > 0.1 + 0.003, "d = {d}");
        }
    }
}

/// The phases after the declaration: braked to ≤ 5 mm/s within 0.2 s, held until the hold
/// timeout, then back to the start pose at no more than the retreat speed; once home with the
/// hand gone from the meeting spheres, the cycle starts again (approach).
#[test]
fn hold_times_out_into_a_gentle_retreat_to_the_start_pose() {
    use handover_core::HandOverPhase;
    let mut cfg = ControllerConfig::default();
    cfg.phases.hold_timeout_s = 1.0;
    let retreat_speed = cfg.phases.retreat_speed_m_s;
    let hand = meeting_point(1);
    let mut lp = Loop::new(controller(cfg), &PAPER_Q0_RAD);
    let home = lp.tool();
    let mut declared_at = None;
    let mut retreat_started = None;
    for k in 0..600 {
        let (out, v) = lp.tick(Some(hand), &NO_BODY);
        match out.phase {
            HandOverPhase::HandOver | HandOverPhase::Hold => {
                declared_at.get_or_insert(k);
                if k >= declared_at.unwrap() + 6 {
                    assert!(v <= 0.005, "tick {k}: {v} m/s in the hold");
                }
            }
            HandOverPhase::Retreat => {
                retreat_started.get_or_insert(k);
                assert!(v <= retreat_speed * 1.01, "tick {k}: retreat at {v} m/s");
                assert_eq!(out.status, ControlStatus::Retreating);
            }
            HandOverPhase::Approach => {
                assert!(
                    retreat_started.is_none(),
                    "approach again with the hand still there"
                )
            }
        }
    }
    let (d, r) = (
        declared_at.expect("declared"),
        retreat_started.expect("retreated"),
    );
    // The hold lasted the timeout (1 s = 30 ticks, ±1 tick).
    assert!((r as i64 - d as i64 - 30).abs() <= 1, "hold {d}..{r}");
    let back = (lp.tool() - home).norm();
    assert!(back <= 0.01, "{back} m from the start pose");
    // The hand leaves the zone: back to approach.
    let away = Point3::new(0.3, 0.0, 1.1);
    let (out, _) = lp.tick(Some(away), &NO_BODY);
    assert_eq!(out.phase, HandOverPhase::Approach);
}

/// The predictive mode's move to the ready point runs while the hand is outside V_OS (the
/// reactive mode would brake there, Table 1 line 12): it is a move to a validated point on
/// the robot's side, under every limit of an approach. From where a dropped prediction
/// leaves the tool (0.22 m from the ready point toward the right shoulder point), a person standing at rest with the hand outside V_OS: every tick the actual
/// TCP speed stays at or below `ready_speed_m_s` (0.1 m/s), the joints inside their limits,
/// the sensed body beyond `body_guard_m` and the SSM margin (evaluated on every tick) ≥ 0
/// once the person's speed is measured;
/// the tool arrives at the ready point and holds there (`OutsideOperationalSpace`, still).
/// With the same person leaning in (the trunk within `body_guard_m` of the arm) the move is
/// at the approach's cap (0.25 m/s) and its tool avoidance and SSM stay on; with the person
/// over the ready point itself the arm holds, its avoidance on: it moves only away from
/// them.
#[test]
fn the_move_to_the_ready_point_outside_v_os_keeps_every_limit() {
    use handover_control::ControllerMode;
    let mut cfg = long_hold();
    cfg.mode = ControllerMode::Predictive;
    let ws = Workspace::default();
    let ready = Point3::from(cfg.predictive.ready_point_m);
    let (ready_speed, guard) = (cfg.predictive.ready_speed_m_s, cfg.predictive.body_guard_m);
    let tolerance = cfg.phases.home_tolerance_m;
    // The start: the ready pose of a point 0.22 m from the ready point toward the spheres.
    let model = ArmModel::iiwa14();
    let mut away = ControllerParams::try_from(cfg.clone()).unwrap();
    away.predictive.ready_point_m = (ready + handover_core::Vector3::new(0.15, 0.15, 0.05)).into();
    let q_start = handover_control::ready_configuration(&model, &away).unwrap();
    let mut lp = Loop::new(controller(cfg.clone()), &q_start);
    let start = lp.tool();
    let hand = Point3::new(1.0, 0.3, 0.2);
    assert!(!ws.operational_sphere.contains(&hand));
    let body = person_capsules(1.15, hand);
    let limits: Vec<(f64, f64)> = lp
        .model
        .joints
        .iter()
        .map(|j| (j.limits.lower, j.limits.upper))
        .collect();
    let mut arrived = None;
    let (mut fastest, mut closest_body) = (0.0f64, f64::INFINITY);
    for k in 0..300 {
        let (out, v) = lp.tick(Some(hand), &body);
        fastest = fastest.max(v);
        assert!(v <= ready_speed * 1.01, "tick {k}: TCP speed {v} m/s");
        for (q, (lo, hi)) in lp.q.iter().zip(&limits) {
            assert!(q >= lo && q <= hi, "tick {k}: joint at {q}");
        }
        let d = out.min_body_distance_m.expect("the body is sensed");
        closest_body = closest_body.min(d);
        assert!(d >= guard, "tick {k}: body {d} m");
        // SSM on every tick; the person's speed is measured from the second tick on (the
        // first assumes the standard's 1.6 m/s), and from then on a standing person leaves a
        // positive margin.
        let margin = out.ssm.margin_m.expect("SSM evaluated every tick");
        assert_eq!(out.ssm.human_speed_measured, k >= 1, "tick {k}");
        assert!(k == 0 || margin >= 0.0, "tick {k}: SSM margin {margin} m");
        if out.status.is_moving() {
            assert!(out.following_prediction, "tick {k}: {:?}", out.status);
        } else {
            assert_eq!(
                out.status,
                ControlStatus::OutsideOperationalSpace,
                "tick {k}"
            );
            arrived.get_or_insert(k);
        }
    }
    let end = lp.tool();
    println!(
        "to the ready point: {:.3} m at ≤ {fastest:.3} m/s, arrived at tick {arrived:?}, body ≥ {closest_body:.3} m",
        (start - ready).norm()
    );
    assert!(
        (start - ready).norm() > 0.2,
        "the start is not at the ready point"
    );
    assert!((end - ready).norm() <= tolerance + 1e-3, "{end:?}");
    assert!(fastest > 0.5 * ready_speed, "it did move ({fastest} m/s)");
    let (_, v) = lp.tick(Some(hand), &body);
    assert!(v <= 0.005, "holds at the ready point: {v} m/s");

    // The person leaning in, the trunk within `body_guard_m` of the arm at the start. With
    // the ready point clear of them (trunk at x = 0.74 m) the tool goes there at most at the
    // approach's cap, avoidance on, and only ever farther from the body; with the person over
    // the ready point itself (trunk at x = 0.64 m, 0.08 m from it) going there would go into
    // them: it holds where it is.
    for (x_m, holds) in [(0.74, false), (0.64, true)] {
        let mut lp = Loop::new(controller(cfg.clone()), &q_start);
        let near = person_capsules(x_m, hand);
        let (mut fastest, mut moved, mut avoid) = (0.0f64, 0, 0.0f64);
        let mut first_body = None;
        let mut closest_body = f64::INFINITY;
        for k in 0..60 {
            let (out, v) = lp.tick(Some(hand), &near);
            fastest = fastest.max(v);
            assert!(v <= 0.25 * 1.01, "x {x_m}, tick {k}: TCP speed {v} m/s");
            let d = out.min_body_distance_m.unwrap();
            let d0 = *first_body.get_or_insert(d);
            assert!(d0 < guard, "x {x_m}: the body starts near the arm ({d0} m)");
            closest_body = closest_body.min(d);
            assert!(out.ssm.margin_m.is_some());
            if out.status.is_moving() {
                moved += 1;
                if holds {
                    // The hold keeps the avoidance: it moves only to yield, never toward the
                    // ready point (no target, no following term).
                    assert!(
                        !out.following_prediction && out.terms.follow_twist.linear.norm() == 0.0,
                        "x {x_m}, tick {k}: moved ({:?})",
                        out.status
                    );
                } else {
                    assert!(
                        out.following_prediction,
                        "x {x_m}, tick {k}: toward the ready point"
                    );
                }
                avoid = avoid.max(out.terms.avoidance_velocity_m_s.norm());
            } else {
                assert_eq!(out.status, ControlStatus::OutsideOperationalSpace);
            }
        }
        let d0 = first_body.unwrap();
        println!(
            "leaning in (trunk at x = {x_m} m): ≤ {fastest:.3} m/s over {moved} moving ticks, avoidance ≤ {avoid:.3} m/s, body {d0:.3} m at the start, ≥ {closest_body:.3} m"
        );
        assert!(
            closest_body >= d0 - 1e-3,
            "x {x_m}: the arm went toward the body"
        );
        assert!(moved > 0 && avoid > 0.0, "x {x_m}: the avoidance acted");
    }
}

/// Issue 15 review: the predictive approach's holds keep the avoidance and the back-off
/// (`Gate::Hold`), where a brake would stand still. Beside each held loop runs a pure brake
/// (the same controller without a hand: `StaleInput`, the stop ramp) on the same person.
/// 1. At the ready point, the hand outside V_OS, the person walks toward the arm (trunk from
///    x = 1.0 m to 0.62 m at 0.3 m/s, then stands, 0.06 m from the ready point): the held arm
///    yields, the braked one does not.
/// 2. Near the tool, the sensed hand too uncertain to declare on (σ = 0.05 m > 0.04 m, stop
///    distance R_H + 2σ = 0.2 m), the hand coming to 0.12 m of the tool: the held arm backs
///    off to the stop distance, the braked one stays.
#[test]
fn the_predictive_holds_yield_to_a_person_moving_toward_the_arm() {
    use handover_control::{ControllerMode, HumanSensing};
    use handover_core::{FusionStatus, Vector3};
    let mut cfg = long_hold();
    cfg.mode = ControllerMode::Predictive;
    let model = ArmModel::iiwa14();
    let params = ControllerParams::try_from(cfg.clone()).unwrap();
    let ready = Point3::from(cfg.predictive.ready_point_m);
    let q_ready = handover_control::ready_configuration(&model, &params).unwrap();

    // 1. The person walking toward the arm at the ready point.
    let hand = Point3::new(1.0, 0.3, 0.2);
    let (mut held, mut braked) = (
        Loop::new(controller(cfg.clone()), &q_ready),
        Loop::new(controller(cfg.clone()), &q_ready),
    );
    let (mut d_held, mut d_braked) = (f64::INFINITY, f64::INFINITY);
    let mut yielding = 0;
    for k in 0..75 {
        let x_m = (1.0 - 0.01 * k as f64).max(0.62);
        let body = person_capsules(x_m, hand);
        let (out, _) = held.tick(Some(hand), &body);
        if out.status.is_moving() {
            yielding += 1;
        }
        let (b, _) = braked.tick(None, &body);
        assert_eq!(b.status, ControlStatus::StaleInput);
        d_held = out.min_body_distance_m.unwrap();
        d_braked = b.min_body_distance_m.unwrap();
    }
    let moved = (held.tool() - ready).norm();
    println!(
        "walking in: held arm {d_held:.3} m from the body ({yielding} ticks yielding, tool {moved:.3} m from the ready point), braked arm {d_braked:.3} m"
    );
    assert!(yielding > 0, "the held arm never yielded");
    assert!(
        d_held >= d_braked + 0.03,
        "held {d_held} m, braked {d_braked} m"
    );

    // 2. An uncertain hand coming inside the stop distance.
    let unsure = HumanSensing {
        hand_sigma_m: 0.05,
        body_part_sigma_m: None,
        fusion_status: FusionStatus::Both,
        hand_view_disagreement_m: None,
    };
    let (mut held, mut braked) = (
        Loop::new(controller(cfg.clone()), &q_ready),
        Loop::new(controller(cfg.clone()), &q_ready),
    );
    let tool0 = held.tool();
    let (mut d_held, mut d_braked) = (0.0, 0.0);
    for k in 0..60 {
        let toward = (0.25 - 0.01 * k as f64).max(0.12);
        let hand = tool0 + Vector3::new(toward, 0.0, 0.0);
        let body = person_capsules(1.2, hand);
        let (out, _) = held.tick_with(Some(hand), &body, unsure);
        assert!(out.phase == handover_core::HandOverPhase::Approach);
        let (b, _) = braked.tick_with(None, &body, unsure);
        assert_eq!(b.status, ControlStatus::StaleInput);
        d_held = (hand - held.tool()).norm();
        d_braked = (hand - braked.tool()).norm();
    }
    println!(
        "uncertain hand at 0.12 m: held arm {d_held:.3} m from it, braked arm {d_braked:.3} m"
    );
    assert!(d_braked < 0.13, "the braked arm stayed ({d_braked} m)");
    assert!(d_held >= 0.18, "the held arm backed off ({d_held} m)");
}
