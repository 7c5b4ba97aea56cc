//! The TCP speed cap and the joint speed limits hold on the commands sent to the robot
//! (not only on the loop's model), with ticks coming irregularly (T/2 and 1.25 T apart).

mod common;

use handover_live::StreamFaults;
use handover_robot::forward_kinematics;

#[test]
fn commands_respect_the_tcp_cap_and_joint_limits_with_irregular_ticks() {
    let case = common::case(0, 6.0);
    let period = 1.0 / case.exp.scenario.rate_hz;
    // Frame k of each sensor moves to a time whose spacings cycle T/2, 1.25 T, 1.25 T.
    let mut plan = case.plan.clone();
    let spacing = [0.5, 1.25, 1.25];
    for f in &mut plan.frames {
        let k = (f.t_s / period).round() as usize;
        let base: f64 = (0..k).map(|i| spacing[i % 3] * period).sum();
        f.t_s = base + (f.t_s - k as f64 * period);
    }
    plan.frames
        .sort_by(|a, b| a.t_s.total_cmp(&b.t_s).then(a.sensor.cmp(&b.sensor)));
    let mut robot = common::RobotSink::new();
    let mut opts = common::options(&case);
    opts.robot_udp = Some(robot.addr());
    opts.robot_rate_hz = 500.0;
    let (summary, _) = common::run_virtual(
        &case,
        plan,
        &StreamFaults::default(),
        &opts,
        5.0,
        |_, _, _| {
            robot.drain();
        },
    );
    robot.drain();
    assert!(robot.commands.len() > 1000, "{}", robot.commands.len());
    let cap = case.exp.params.max_tcp_speed_m_s;
    let model = &case.exp.model;
    let mut data = model.new_data();
    let mut tool = |q: &[f64; 7]| {
        forward_kinematics(model, &mut data, q);
        data.base_from_tip.translation.vector
    };
    let mut max_speed: f64 = 0.0;
    let mut moved = 0.0;
    for w in robot.commands.windows(2) {
        let dt = w[1].stamp_s - w[0].stamp_s;
        assert!(dt >= 0.0, "stamps in order");
        let d = (tool(&w[1].q_rad) - tool(&w[0].q_rad)).norm();
        moved += d;
        if dt > 0.0 {
            max_speed = max_speed.max(d / dt);
        }
        assert!(d <= cap * dt * 1.01 + 1e-9, "tool step {d} m in {dt} s");
        for (i, j) in model.joints.iter().enumerate() {
            let v = j.limits.velocity.unwrap();
            let step = (w[1].q_rad[i] - w[0].q_rad[i]).abs();
            assert!(
                step <= v * dt * 1.01 + 1e-12,
                "joint {i}: {step} rad in {dt} s"
            );
        }
    }
    eprintln!(
        "commands {} max speed {max_speed} summary {} limited {} moved {moved}",
        robot.commands.len(),
        summary.max_command_tcp_speed_m_s,
        summary.commands_limited
    );
    assert!(moved > 0.1, "the arm moved ({moved} m)");
    assert!(summary.max_command_tcp_speed_m_s <= cap * 1.001);
    assert!(summary.max_command_joint_speed_ratio <= 1.001);
    assert!(summary.ticks > 100);
}
