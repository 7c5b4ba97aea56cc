//! A fixed number of controller steps (the `paper_body_near` bench case), for measuring
//! CPU time on a loaded machine: `perf stat -e task-clock cargo run --release -p
//! handover_control --example step_loop -- 200000 paper` (or `whole_arm`; a third argument
//! `scale_speed` selects the SSM scaling mode).

use handover_control::test_support::{input_at, person_capsules};
use handover_control::{AvoidanceMode, Controller, ControllerConfig, ControllerParams};
use handover_core::{Point3, TimeNs, Workspace};
use handover_robot::{ArmModel, PAPER_Q0_RAD};
use std::hint::black_box;

fn main() {
    let mut args = std::env::args().skip(1);
    let n: u64 = args.next().and_then(|s| s.parse().ok()).unwrap_or(200_000);
    let mode = match args.next().as_deref() {
        Some("whole_arm") => AvoidanceMode::WholeArm,
        _ => AvoidanceMode::Paper,
    };
    let scale_speed = args.next().as_deref() == Some("scale_speed");
    let model = ArmModel::iiwa14();
    let mut data = model.new_data();
    let hand = Point3::new(0.45, 0.05, 0.75);
    let body = person_capsules(0.95, hand);
    let q = PAPER_Q0_RAD;
    let qd = [0.05, -0.1, 0.02, 0.1, -0.05, 0.08, 0.0];
    let mut cfg = ControllerConfig::default();
    cfg.avoidance.mode = mode;
    if scale_speed {
        cfg.ssm.mode = handover_control::SsmMode::ScaleSpeed;
    }
    let Ok(params) = ControllerParams::try_from(cfg) else {
        return;
    };
    let Ok(mut ctrl) = Controller::new(&model, params, Workspace::default()) else {
        return;
    };
    let mut acc = 0.0;
    let start = std::time::Instant::now();
    for k in 0..n {
        let input = input_at(&q, &qd, Some(hand), &body, TimeNs(k as i64 * 33_333_333));
        acc += ctrl.step(&model, &mut data, black_box(&input)).qd_cmd[0];
    }
    let wall = start.elapsed().as_secs_f64();
    println!(
        "{n} steps ({mode:?}): wall {:.3} us/step (checksum {acc:.6})",
        wall * 1e6 / n as f64
    );
}
