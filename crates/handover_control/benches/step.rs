//! One controller step: the iiwa's 8 capsules (base + 7 links) against a full upper-body
//! skeleton (the body capsules of the crate's test person, `test_support::standing_person`),
//! up to 64 exact segment–segment queries, DLS with adaptive damping, null space, braking, servo-aware TCP check, SSM.
//!
//! `predictive_mid_reach`: the predictive mode half-way through a reach (the online reach
//! prediction included).
//!
//! Run: `cargo bench -p handover_control --bench step`.

use criterion::{BatchSize, Criterion, criterion_group, criterion_main};
use handover_control::test_support::{input_at, person_capsules};
use handover_control::{
    AvoidanceMode, Controller, ControllerConfig, ControllerMode, ControllerParams, SsmMode,
    minimum_jerk_fraction, ready_configuration,
};
use handover_core::{Point3, TimeNs, Workspace};
use handover_robot::{ArmModel, PAPER_Q0_RAD};
use std::hint::black_box;

fn bench_step(c: &mut Criterion) {
    let model = ArmModel::iiwa14();
    let mut data = model.new_data();
    // Mid-approach: the hand reaches over the table, outside every meeting sphere, so the
    // controller follows (no hold); the body is within the influence distance of the tool.
    let hand = Point3::new(0.45, 0.05, 0.75);
    let body = person_capsules(0.95, hand);
    let far_body = person_capsules(2.5, Point3::new(2.0, 0.2, 0.6));
    let q = PAPER_Q0_RAD;
    let qd = [0.05, -0.1, 0.02, 0.1, -0.05, 0.08, 0.0];
    let cases = [
        (
            "paper_body_far",
            AvoidanceMode::Paper,
            SsmMode::MonitorOnly,
            &far_body,
        ),
        (
            "paper_body_near",
            AvoidanceMode::Paper,
            SsmMode::MonitorOnly,
            &body,
        ),
        (
            "whole_arm_body_near",
            AvoidanceMode::WholeArm,
            SsmMode::MonitorOnly,
            &body,
        ),
        (
            "whole_arm_ssm_scale",
            AvoidanceMode::WholeArm,
            SsmMode::ScaleSpeed,
            &body,
        ),
    ];
    let mut group = c.benchmark_group("controller_step");
    for (name, mode, ssm, b) in cases {
        let mut cfg = ControllerConfig::default();
        cfg.avoidance.mode = mode;
        cfg.ssm.mode = ssm;
        let params = ControllerParams::try_from(cfg).expect("default config is valid");
        let mut ctrl = Controller::new(&model, params, Workspace::default())
            .expect("iiwa has speed limits, the default workspace is valid");
        let mut tick = 0i64;
        group.bench_function(name, |bencher| {
            bencher.iter(|| {
                tick += 33_333_333;
                let input = input_at(&q, &qd, Some(hand), b, TimeNs(tick));
                let out = ctrl.step(&model, &mut data, black_box(&input));
                black_box(out.qd_cmd[0])
            })
        });
        let out = ctrl.output();
        eprintln!(
            "{name}: status {:?}, min distance {:?} m, tool repulsion {:.3} m/s, whole-arm links {}",
            out.status,
            out.min_body_distance_m,
            out.terms.avoidance_velocity_m_s.norm(),
            out.terms.whole_arm_active_links
        );
    }
    // The predictive mode half-way through a reach: the step includes the online
    // minimum-jerk fit (warm-started Levenberg–Marquardt on up to 32 samples) and the
    // meeting-sphere posterior. Each iteration steps a copy of the controller prepared with
    // 0.5 s of rest and 0.6 s of a 1.2 s reach (the copy is made outside the timing).
    let cfg = ControllerConfig {
        mode: ControllerMode::Predictive,
        ..ControllerConfig::default()
    };
    let mut params = ControllerParams::try_from(cfg).expect("valid");
    params.q0_rad = ready_configuration(&model, &params).expect("the ready point is reachable");
    let ready_q = params.q0_rad.clone();
    let ws = Workspace::default();
    let start = Point3::new(0.95, 0.37, 0.15);
    let end = ws.meeting_spheres[0].center_m;
    let hand_at = |k: i64| {
        let t = k as f64 / 30.0;
        start + (end - start) * minimum_jerk_fraction((t - 0.5) / 1.2)
    };
    let mut ctrl = Controller::new(&model, params, ws).expect("valid");
    let zero = [0.0; 7];
    let k_half = 33;
    for k in 0..k_half {
        let input = input_at(
            &ready_q,
            &zero,
            Some(hand_at(k)),
            &far_body,
            TimeNs(k * 33_333_333),
        );
        ctrl.step(&model, &mut data, &input);
    }
    let next = hand_at(k_half);
    group.bench_function("predictive_mid_reach", |bencher| {
        bencher.iter_batched_ref(
            || (ctrl.clone(), model.new_data()),
            |(c, d)| {
                let input = input_at(
                    &ready_q,
                    &zero,
                    Some(next),
                    &far_body,
                    TimeNs(k_half * 33_333_333),
                );
                let out = c.step(&model, d, black_box(&input));
                black_box(out.qd_cmd[0])
            },
            BatchSize::SmallInput,
        )
    });
    let mut c = ctrl.clone();
    let input = input_at(
        &ready_q,
        &zero,
        Some(next),
        &far_body,
        TimeNs(k_half * 33_333_333),
    );
    let out = c.step(&model, &mut data, &input);
    eprintln!(
        "predictive_mid_reach: status {:?}, prediction {:?}, following the prediction {}",
        out.status,
        out.prediction.map(|p| (p.meeting_sphere, p.confidence)),
        out.following_prediction
    );
    group.finish();
}

criterion_group!(benches, bench_step);
criterion_main!(benches);
