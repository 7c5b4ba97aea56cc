//! Seeded randomized properties (ChaCha8, fixed seeds): thousands of random states, hand
//! targets and human poses.

mod common;

use common::Loop;
use handover_control::test_support::{DT, input_at, person_capsules};
use handover_control::{
    AvoidanceMode, Controller, ControllerConfig, ControllerInput, ControllerParams, SsmMode,
};
use handover_core::{BodyPart, Capsule, ControlStatus, Point3, Side, TimeNs, Vector3, Workspace};
use handover_robot::{ArmModel, forward_kinematics, jacobian_at_tip, point_jacobian};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

fn random_q(rng: &mut ChaCha8Rng, model: &ArmModel) -> Vec<f64> {
    model
        .joints
        .iter()
        .map(|j| rng.random_range(j.limits.lower..=j.limits.upper))
        .collect()
}

fn random_point(rng: &mut ChaCha8Rng, lo: [f64; 3], hi: [f64; 3]) -> Point3 {
    Point3::new(
        rng.random_range(lo[0]..hi[0]),
        rng.random_range(lo[1]..hi[1]),
        rng.random_range(lo[2]..hi[2]),
    )
}

fn controller(model: &ArmModel, cfg: ControllerConfig) -> Controller {
    let params = ControllerParams::try_from(cfg).unwrap();
    Controller::new(model, params, Workspace::default()).unwrap()
}

fn random_config(rng: &mut ChaCha8Rng) -> ControllerConfig {
    let mut cfg = ControllerConfig::default();
    cfg.avoidance.mode = match rng.random_range(0..3) {
        0 => AvoidanceMode::Off,
        1 => AvoidanceMode::Paper,
        _ => AvoidanceMode::WholeArm,
    };
    if rng.random_bool(0.5) {
        cfg.ssm.mode = SsmMode::ScaleSpeed;
    }
    cfg
}

/// A random person: standing between 0.5 and 1.5 m away, reaching toward `hand`.
fn random_body(rng: &mut ChaCha8Rng, hand: Point3) -> [Option<Capsule>; BodyPart::COUNT] {
    let x = rng.random_range(0.5..1.5);
    let mut caps = person_capsules(x, hand);
    let shift = Vector3::new(
        0.0,
        rng.random_range(-0.4..0.4),
        rng.random_range(-0.1..0.3),
    );
    for c in caps.iter_mut().flatten() {
        c.segment.a += shift;
        c.segment.b += shift;
    }
    // Sometimes a part is not tracked.
    for c in caps.iter_mut() {
        if rng.random_bool(0.05) {
            *c = None;
        }
    }
    caps
}

#[test]
fn single_steps_never_violate_limits_or_the_cap() {
    let model = ArmModel::iiwa14();
    let mut data = model.new_data();
    let mut rng = ChaCha8Rng::seed_from_u64(0x5eed_0001);
    let mut statuses = std::collections::BTreeSet::new();
    for case in 0..3000 {
        let cfg = random_config(&mut rng);
        let margin = cfg.joint_limits.braking_margin_rad;
        let mut ctrl = controller(&model, cfg);
        let q = random_q(&mut rng, &model);
        let qd: Vec<f64> = model
            .joints
            .iter()
            .map(|j| {
                let v = j.limits.velocity.unwrap();
                rng.random_range(-0.5 * v..0.5 * v)
            })
            .collect();
        let hand = random_point(&mut rng, [-0.2, -0.9, -0.1], [1.3, 0.9, 1.4]);
        let body = random_body(&mut rng, hand);
        ctrl.reset(&model, &mut data, &random_q(&mut rng, &model));
        let input = ControllerInput {
            q: &q,
            qd: &qd,
            hand_in_world: if rng.random_bool(0.05) {
                None
            } else {
                Some(hand)
            },
            body_capsules_in_world: &body,
            receiving_side: if rng.random_bool(0.8) {
                Side::Right
            } else {
                Side::Left
            },
            time: TimeNs(case),
            sensing: handover_control::HumanSensing::EXACT,
            dt_s: DT,
        };
        let out = ctrl.step(&model, &mut data, &input).clone();
        statuses.insert(out.status);
        forward_kinematics(&model, &mut data, &q);
        let j = jacobian_at_tip(&model, &mut data).clone();
        let braking = out.status.is_braking();
        if braking {
            // The brake: one common factor c of the measured velocity, so the servo's
            // velocity after the tick, α q̇ + (1 − α) c q̇ = β q̇ with 0 ≤ β < 1, only shrinks
            // along its own direction (the TCP speed cannot grow).
            let c = (0..model.dof())
                .find(|i| qd[*i].abs() > 1e-9)
                .map_or(0.0, |i| out.qd_cmd[i] / qd[i]);
            let alpha = (-DT / 0.05f64).exp();
            let beta = alpha + (1.0 - alpha) * c;
            assert!((-1e-9..1.0).contains(&beta), "case {case}: β = {beta}");
            for (u, v) in out.qd_cmd.iter().zip(&qd) {
                assert!((u - c * v).abs() < 1e-9, "case {case}");
            }
        } else {
            let tcp = (j * &out.qd_cmd).fixed_rows::<3>(0).norm();
            assert!(tcp <= 0.25 * (1.0 + 1e-9), "case {case}: TCP {tcp}");
        }
        for (i, jm) in model.joints.iter().enumerate() {
            let v = out.qd_cmd[i];
            assert!(v.is_finite(), "case {case}: NaN");
            assert!(
                v.abs() <= jm.limits.velocity.unwrap() * (1.0 + 1e-12),
                "case {case}"
            );
            // Braking: the command never takes a joint past (limit − margin) within a tick,
            // and never pushes further into a limit it is already inside the margin of.
            let next = q[i] + v * DT;
            if braking {
                continue;
            }
            if v > 0.0 {
                assert!(
                    next <= (jm.limits.upper - margin).max(q[i]) + 1e-12,
                    "case {case} joint {i}"
                );
            } else if v < 0.0 {
                assert!(
                    next >= (jm.limits.lower + margin).min(q[i]) - 1e-12,
                    "case {case} joint {i}"
                );
            }
        }
        assert!(out.ssm.protective_distance_m.is_finite());
        if let Some(m) = out.ssm.margin_m {
            assert!(m.is_finite());
        }
    }
    // The random cases reach most rules.
    for s in [
        ControlStatus::StaleInput,
        ControlStatus::OutsideOperationalSpace,
        ControlStatus::AtJointLimit,
        ControlStatus::Avoiding,
        ControlStatus::SeparationLimited,
    ] {
        assert!(statuses.contains(&s), "{s:?} never seen: {statuses:?}");
    }
}

#[test]
fn closed_loop_episodes_keep_limits_and_cap_on_the_actual_motion() {
    let mut rng = ChaCha8Rng::seed_from_u64(0x5eed_0002);
    let model = ArmModel::iiwa14();
    let mut worst_tcp: f64 = 0.0;
    for ep in 0..150 {
        let cfg = random_config(&mut rng);
        let ctrl = controller(&model, cfg);
        // Start anywhere, but not inside the braking margin (the servo, not the controller,
        // owns a start beyond it).
        let q0: Vec<f64> = model
            .joints
            .iter()
            .map(|j| rng.random_range(j.limits.lower + 0.1..j.limits.upper - 0.1))
            .collect();
        let mut lp = Loop::new(ctrl, &q0);
        let a = random_point(&mut rng, [0.1, -0.6, 0.1], [0.9, 0.6, 1.1]);
        let b = random_point(&mut rng, [0.1, -0.6, 0.1], [0.9, 0.6, 1.1]);
        let person_x = rng.random_range(0.6..1.4);
        let speed = rng.random_range(0.05..0.8);
        let len = (b - a).norm().max(1e-6);
        for k in 0..90 {
            let t = k as f64 * DT;
            let s = (t * speed / len).min(1.0);
            let hand = a + (b - a) * s;
            let body = person_capsules(person_x, hand);
            let (out, v) = lp.tick(Some(hand), &body);
            worst_tcp = worst_tcp.max(v);
            assert!(
                v <= 0.25 * 1.01,
                "episode {ep} tick {k}: actual TCP {v} ({:?})",
                out.status
            );
            for (i, j) in model.joints.iter().enumerate() {
                assert!(lp.q[i].is_finite() && lp.qd[i].is_finite());
                assert!(lp.q[i] >= j.limits.lower && lp.q[i] <= j.limits.upper);
                assert!(lp.qd[i].abs() <= j.limits.velocity.unwrap() * (1.0 + 1e-12));
            }
        }
    }
    assert!(
        worst_tcp > 0.2,
        "the episodes should reach the cap: {worst_tcp}"
    );
}

/// Speed (m/s) of the point `p` (attached to `frame`) toward `body_point`, under `qd`.
fn speed_toward(
    model: &ArmModel,
    data: &mut handover_robot::ArmData,
    frame: usize,
    p: &Point3,
    body_point: &Point3,
    qd: &nalgebra::DVector<f64>,
) -> f64 {
    let jp = point_jacobian(model, data, frame, p).clone();
    let v = jp * qd;
    let u = (body_point - p).normalize();
    v.dot(&u)
}

#[test]
fn avoidance_never_increases_the_speed_toward_the_body() {
    let model = ArmModel::iiwa14();
    let mut data = model.new_data();
    let mut rng = ChaCha8Rng::seed_from_u64(0x5eed_0003);
    let mut checked_tool = 0;
    let mut checked_link = 0;
    let mut tried = 0;
    while (checked_tool < 1000 || checked_link < 300) && tried < 200_000 {
        tried += 1;
        let q = random_q(&mut rng, &model);
        let qd = vec![0.0; 7];
        let hand = random_point(&mut rng, [0.0, -0.7, 0.0], [1.0, 0.7, 1.2]);
        let body = random_body(&mut rng, hand);
        let run = |mode: AvoidanceMode, data: &mut handover_robot::ArmData| {
            let mut cfg = ControllerConfig::default();
            cfg.avoidance.mode = mode;
            let mut c = controller(&model, cfg);
            c.reset(&model, data, &q);
            let input = input_at(&q, &qd, Some(hand), &body, TimeNs(0));
            c.step(&model, data, &input).clone()
        };
        let off = run(AvoidanceMode::Off, &mut data);
        if !off.status.is_moving() {
            continue;
        }
        let paper = run(AvoidanceMode::Paper, &mut data);
        let whole = run(AvoidanceMode::WholeArm, &mut data);
        forward_kinematics(&model, &mut data, &q);
        let n_caps = model.capsules.len();
        let tool_link = n_caps - 1;
        let influence = 0.8;
        // (1) Tool, task space (exact): the repulsion plus the common cap never raise the
        // tool's speed toward its closest body part.
        let tool_term = paper.terms.links[tool_link];
        if tool_term.distance_m < influence && tool_term.repulsion_m_s > 1e-4 {
            let u = -tool_term.direction;
            let before = paper.terms.follow_twist.linear.dot(&u).max(0.0);
            let after = paper.terms.task_twist.linear.dot(&u);
            assert!(
                after <= before + 1e-12,
                "tool, task space: {after} > {before}"
            );
            assert!(after < before || before == 0.0 || after <= 0.0);
            checked_tool += 1;
        }
        // (2) Whole-arm, realised joint velocities: the link closest to the body does not move
        // toward it faster than without the whole-arm pushes (paper mode).
        let Some(cp) = whole.closest_pair else {
            continue;
        };
        let cap = model.capsules[cp.link];
        if cp.link == tool_link || cap.frame == 0 || cp.distance_m >= influence {
            continue;
        }
        if whole.status == ControlStatus::AtJointLimit
            || paper.status == ControlStatus::AtJointLimit
        {
            // Saturation re-solves the task differently in the two runs.
            continue;
        }
        let with = speed_toward(
            &model,
            &mut data,
            cap.frame,
            &cp.on_link,
            &cp.on_body,
            &whole.qd_cmd,
        );
        let without = speed_toward(
            &model,
            &mut data,
            cap.frame,
            &cp.on_link,
            &cp.on_body,
            &paper.qd_cmd,
        );
        // Common scale factors differ between the runs (speed limits, cap); compare the
        // speeds normalised by them, with a small tolerance for the damping.
        let sw = whole.terms.joint_speed_scale * whole.terms.final_tcp_scale * whole.ssm.scale;
        let sp = paper.terms.joint_speed_scale * paper.terms.final_tcp_scale * paper.ssm.scale;
        if sw < 1.0 || sp < 1.0 {
            continue;
        }
        assert!(
            with <= without.max(0.0) + 1e-6,
            "link {}: toward speed {with} with whole-arm pushes > {without} without",
            cp.link
        );
        checked_link += 1;
    }
    assert!(
        checked_tool >= 1000 && checked_link >= 300,
        "{checked_tool} {checked_link} after {tried}"
    );
}
