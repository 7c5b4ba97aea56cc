//! One odd datagram does not blind a sensor for good: a huge frame number, a future
//! `stamp_s`, a sender restart (frames from 0 again); nor does a long `fusion.max_age_s`.

mod common;

use std::net::UdpSocket;

use handover_live::datagram::format_sensor_frame;
use handover_live::{LiveSummary, StreamFaults, StreamPlan};
use handover_sim::Clock;

/// Runs case 0 for 6 s with `poison(frame number, stamp)` of sensor 0 sent once at 1 s.
fn run_with(plan: StreamPlan, poison: Option<(u64, f64)>) -> LiveSummary {
    let case = common::case(0, 6.0);
    let sock = UdpSocket::bind("127.0.0.1:0").unwrap();
    let mut sent = false;
    let skel = case.plan.frames[0].skeleton_in_sensor;
    let name = case.plan.names[0].clone();
    let (summary, _) = common::run_virtual(
        &case,
        plan,
        &StreamFaults::default(),
        &common::options(&case),
        5.0,
        |_, clock, addr| {
            let t = (clock.now().0 - common::T0.0) as f64 * 1e-9;
            if let Some((frame, stamp_ahead_s)) = poison
                && !sent
                && t >= 1.0
            {
                sent = true;
                let mut buf = Vec::new();
                let stamp = clock.now().as_secs_f64() + stamp_ahead_s;
                format_sensor_frame(&mut buf, &name, stamp, frame, &skel);
                sock.send_to(&buf, addr).unwrap();
            }
        },
    );
    summary
}

#[test]
fn a_huge_frame_number_is_taken_as_a_restart() {
    let case = common::case(0, 6.0);
    let s = run_with(case.plan.clone(), Some((u64::MAX, 0.0)));
    eprintln!("{:?}", s.sensors[0].dropped);
    assert!(s.sensors[0].dropped.reordered <= 1, "{:?}", s.sensors[0]);
    assert!(s.sensors[0].accepted > 100);
}

#[test]
fn a_future_stamp_does_not_make_every_later_frame_late() {
    let case = common::case(0, 6.0);
    // The frame number it would have next (so no restart is involved).
    let next = case
        .plan
        .frames
        .iter()
        .filter(|f| f.sensor == 0 && f.t_s >= 1.0)
        .map(|f| f.frame)
        .min()
        .unwrap();
    let s = run_with(case.plan.clone(), Some((next, 1000.0)));
    eprintln!("{:?}", s.sensors[0].dropped);
    assert!(s.sensors[0].dropped.late <= 2, "{:?}", s.sensors[0]);
    assert!(s.sensors[0].accepted > 100);
}

#[test]
fn a_sender_restart_is_followed() {
    let case = common::case(0, 6.0);
    // From 2 s on, the sender counts its frames from 0 again.
    let mut plan = case.plan.clone();
    let first_after = plan
        .frames
        .iter()
        .filter(|f| f.t_s >= 2.0)
        .map(|f| f.frame)
        .min()
        .unwrap();
    for f in &mut plan.frames {
        if f.t_s >= 2.0 {
            f.frame -= first_after;
        }
    }
    let s = run_with(plan, None);
    eprintln!("{:?}", s.sensors);
    for sc in &s.sensors {
        assert!(sc.dropped.reordered <= 1, "{sc:?}");
        assert!(sc.accepted > 130, "{sc:?}");
    }
}

#[test]
fn a_fusion_max_age_of_two_periods_or_more_is_refused() {
    let case = common::case(0, 1.0);
    let mut scenario = case.exp.scenario.clone();
    scenario.fusion.max_age_s = 1.0;
    let poses = case
        .kinects
        .iter()
        .map(|k| (k.name.clone(), k.world_from_sensor))
        .collect::<Vec<_>>();
    let e = handover_live::LiveSetup::new(scenario, None, poses).unwrap_err();
    let msg = e.to_string();
    assert!(msg.contains("fusion.max_age_s = 1 s"), "{msg}");
    assert!(msg.contains("two sensor periods"), "{msg}");
}

#[test]
fn a_sensor_named_fused_is_refused() {
    let case = common::case(0, 1.0);
    let poses = case
        .kinects
        .iter()
        .enumerate()
        .map(|(i, k)| {
            let name = if i == 0 {
                "fused".to_owned()
            } else {
                k.name.clone()
            };
            (name, k.world_from_sensor)
        })
        .collect::<Vec<_>>();
    let e = handover_live::LiveSetup::new(case.exp.scenario.clone(), None, poses).unwrap_err();
    let msg = e.to_string();
    assert!(
        msg.contains("sensor 'fused'") && msg.contains("reserved"),
        "{msg}"
    );
}

#[test]
fn a_robot_that_never_sent_is_lost_only_after_the_connect_timeout() {
    let case = common::case(0, 3.0);
    let mut opts = common::options(&case);
    opts.robot_state_listen = Some("127.0.0.1:0".parse().unwrap());
    opts.robot_state_connect_timeout_s = 1.0;
    let (summary, _) = common::run_virtual(
        &case,
        case.plan.clone(),
        &StreamFaults::default(),
        &opts,
        2.0,
        |_, _, _| {},
    );
    let lost = summary
        .events
        .iter()
        .find(|e| e.event == "robot_state_lost")
        .expect("lost after the connect timeout");
    assert!(lost.t_s > 0.99 && lost.t_s < 1.1, "lost at {} s", lost.t_s);
}

#[test]
fn a_lagging_robot_brakes_the_setpoints_and_is_reported() {
    use handover_live::datagram::RobotCommandMsg;
    let case = common::case(0, 8.0);
    let robot = UdpSocket::bind("127.0.0.1:0").unwrap();
    robot.set_nonblocking(true).unwrap();
    let state_tx = UdpSocket::bind("127.0.0.1:0").unwrap();
    let mut opts = common::options(&case);
    opts.robot_udp = Some(robot.local_addr().unwrap());
    opts.robot_state_listen = Some("127.0.0.1:0".parse().unwrap());
    let q0 = case.exp.params.q0_rad.clone();
    let mut buf = vec![0u8; 65536];
    let mut last: Option<RobotCommandMsg> = None;
    let mut worst: f64 = 0.0;
    let (summary, _) = common::run_virtual(
        &case,
        case.plan.clone(),
        &StreamFaults::default(),
        &opts,
        7.0,
        |runner, clock, _| {
            while let Ok(n) = robot.recv(&mut buf) {
                last = Some(serde_json::from_slice(&buf[..n]).unwrap());
            }
            // The robot does only a third of each move from q0.
            let q: Vec<f64> = match &last {
                Some(c) => (0..7).map(|i| q0[i] + (c.q_rad[i] - q0[i]) / 3.0).collect(),
                None => q0.clone(),
            };
            if let Some(c) = &last {
                for (c, m) in c.q_rad.iter().zip(&q) {
                    worst = worst.max((c - m).abs());
                }
            }
            let t = clock.now().as_secs_f64();
            let msg = serde_json::json!({"stamp_s": t, "q_rad": q}).to_string();
            state_tx
                .send_to(msg.as_bytes(), runner.robot_state_addr().unwrap())
                .unwrap();
        },
    );
    eprintln!("following_error {} worst {worst}", summary.following_error);
    assert!(summary.following_error > 0);
    // Braking holds the error near the threshold (one tick of motion beyond it).
    assert!(worst < 0.12, "setpoint − measured {worst} rad");
}
