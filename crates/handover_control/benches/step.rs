//! One controller step: the iiwa's 8 capsules (base + 7 links) against a full upper-body
//! skeleton (the body capsules of the crate's test person, `test_support::standing_person`),
//! up to 64 exact segment–segment queries, DLS with adaptive damping, null space, braking, servo-aware TCP check, SSM.
//!
//! Run: `cargo bench -p handover_control --bench step`.

use criterion::{Criterion, criterion_group, criterion_main};
use handover_control::test_support::{input_at, person_capsules};
use handover_control::{AvoidanceMode, Controller, ControllerConfig, ControllerParams, SsmMode};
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
    group.finish();
}

criterion_group!(benches, bench_step);
criterion_main!(benches);
