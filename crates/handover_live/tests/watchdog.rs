//! The watchdog and the receiver's checks, over UDP in virtual time: both sensors stop,
//! one stops, junk at 10× the frame rate, bursts, reordering, duplicates, robot state lost.
//! No case panics, and the arm ends at rest.

mod common;

use std::net::UdpSocket;

use handover_core::{ControlStatus, FusionStatus, TimeNs};
use handover_live::datagram::format_sensor_frame;
use handover_live::{StreamFaults, StreamPlan};
use handover_sim::Clock;

use common::{Case, Row};

/// The first time (s) the nominal run moves the tool faster than 0.15 m/s, and the
/// nominal run's hand-over time.
fn moving_time(case: &Case) -> (f64, f64) {
    let opts = common::options(case);
    let (_, rows) = common::run_virtual(
        case,
        case.plan.clone(),
        &StreamFaults::default(),
        &opts,
        8.0,
        |_, _, _| {},
    );
    let moving = rows
        .iter()
        .find(|r| r.info.tcp_speed_m_s > 0.15)
        .expect("the arm moves")
        .info
        .t_s;
    let ho = rows
        .iter()
        .find(|r| r.info.status == ControlStatus::HandOverReached)
        .expect("hand-over")
        .info
        .t_s;
    (moving, ho)
}

fn rows_between(rows: &[Row], a: f64, b: f64) -> Vec<Row> {
    rows.iter()
        .filter(|r| r.info.t_s >= a && r.info.t_s < b)
        .copied()
        .collect()
}

#[test]
fn both_sensors_stop_brake_within_two_ticks_and_recover() {
    let case = common::case(0, 10.0);
    let (t_move, _) = moving_time(&case);
    let period = 1.0 / case.exp.scenario.rate_hz;
    let faults = StreamFaults {
        outage_start_s: Some(t_move),
        outage_duration_s: 1.0,
        ..StreamFaults::default()
    };
    let (summary, rows) = common::run_virtual(
        &case,
        case.plan.clone(),
        &faults,
        &common::options(&case),
        8.0,
        |_, _, _| {},
    );
    let during = rows_between(&rows, t_move, t_move + 1.0);
    assert!(!during.is_empty());
    // The first tick with no fresh frame brakes (stale_input); two ticks later the tool is
    // at most 0.05 m/s, and it stays braked for the rest of the outage.
    let first = during
        .iter()
        .position(|r| r.info.status == ControlStatus::StaleInput)
        .expect("a stale_input tick");
    assert!(
        during[first].info.t_s <= t_move + 2.0 * period + 1e-9,
        "within 2 periods"
    );
    for r in &during[first..] {
        assert_eq!(r.info.status, ControlStatus::StaleInput);
        assert_eq!(r.info.fusion_status, FusionStatus::Stale);
    }
    // The speeds are those of the commands the robot gets (each tick's first command):
    // the path-keeping stop ramp at the joints' acceleration limits. Braking starts
    // 1.25 T after the last frames (before the 2 periods of the watchdog); two ticks later
    // (2.5 T after that, 3.75 T after the last frames: within "2 periods + 2 ticks") the
    // tool is at most 0.05 m/s, and the tick between is already slower than the first.
    let speeds: Vec<f64> = during[first..]
        .iter()
        .map(|r| r.info.tcp_speed_m_s)
        .collect();
    let times: Vec<f64> = during[first..]
        .iter()
        .map(|r| r.info.t_s - t_move)
        .collect();
    eprintln!(
        "braking: commanded TCP {:?} m/s at {:?} s after the outage",
        &speeds[..speeds.len().min(4)],
        &times[..times.len().min(4)]
    );
    assert!(speeds.len() > 3);
    assert!(speeds[1] < speeds[0].max(1e-9), "{speeds:?}");
    assert!(
        during[first + 2].info.t_s <= during[first].info.t_s + 2.5 * period + 1e-3,
        "two timer ticks"
    );
    for (r, v) in during[first + 2..].iter().zip(&speeds[2..]) {
        assert!(*v <= 0.05, "TCP {v} m/s at {}", r.info.t_s);
    }
    assert!(summary.stale_ticks as usize >= during.len() - first);
    assert!(summary.timer_ticks > 0);
    // Frames come back: the run goes on to the hand-over.
    assert!(
        summary
            .events
            .iter()
            .any(|e| e.event == "hand_over_reached")
    );
    assert!(summary.stopped);
}

#[test]
fn one_sensor_stops_the_other_goes_on_alone_with_larger_sigma() {
    let case = common::case(0, 10.0);
    let (t_move, _) = moving_time(&case);
    let period = 1.0 / case.exp.scenario.rate_hz;
    let faults = StreamFaults {
        outage_start_s: Some(t_move),
        outage_duration_s: 100.0,
        outage_sensor: Some("sensor_b".into()),
        ..StreamFaults::default()
    };
    let (summary, rows) = common::run_virtual(
        &case,
        case.plan.clone(),
        &faults,
        &common::options(&case),
        8.0,
        |_, _, _| {},
    );
    // After the lost sensor's grace (2 periods), fusion runs on sensor A alone and never
    // goes stale.
    let alone = rows_between(&rows, t_move + 3.0 * period, 8.0);
    assert!(alone.len() > 100);
    let only_a = alone
        .iter()
        .filter(|r| r.info.fusion_status == FusionStatus::OnlyA)
        .count();
    assert!(
        only_a + 5 >= alone.len(),
        "{only_a} of {} ticks on A alone",
        alone.len()
    );
    // A stale tick only where sensor A dropped a frame itself (its 2 % drops).
    let a_frames = case
        .plan
        .frames
        .iter()
        .filter(|f| f.sensor == 0 && f.t_s >= t_move + 3.0 * period && f.t_s < 8.0)
        .count();
    let expected = ((8.0 - (t_move + 3.0 * period)) / period).round() as usize;
    let missing = expected.saturating_sub(a_frames);
    let stale = alone
        .iter()
        .filter(|r| r.info.status == ControlStatus::StaleInput)
        .count();
    assert!(
        stale <= missing + 1,
        "{stale} stale ticks, {missing} frames of A missing"
    );
    // σ_hand alone is larger than with both (mean over the ticks with a hand).
    let mean_sigma = |rs: &[Row]| {
        let v: Vec<f64> = rs.iter().filter_map(|r| r.info.hand_sigma_m).collect();
        v.iter().sum::<f64>() / v.len() as f64
    };
    let both = rows_between(&rows, 0.5, t_move);
    assert!(mean_sigma(&alone) > mean_sigma(&both));
    assert_eq!(summary.sensors[1].name, "sensor_b");
    assert_eq!(summary.sensors[1].lost, 1);
    assert!(summary.single_sensor_ticks as usize >= only_a);
    assert!(summary.stopped);
}

#[test]
fn junk_at_ten_times_the_frame_rate_is_counted_and_changes_nothing() {
    let case = common::case(0, 8.0);
    let (_, ho) = moving_time(&case);
    let rate = case.exp.scenario.rate_hz;
    let faults = StreamFaults {
        junk_rate_hz: 10.0 * rate,
        seed: 3,
        ..StreamFaults::default()
    };
    let (summary, rows) = common::run_virtual(
        &case,
        case.plan.clone(),
        &faults,
        &common::options(&case),
        6.0,
        |_, _, _| {},
    );
    let d = summary.dropped;
    eprintln!("{d:?}");
    assert!(d.malformed > 0 && d.oversized > 0 && d.unknown_sensor > 0);
    assert_eq!(d.duplicated + d.reordered + d.late, 0);
    assert_eq!(summary.frames_accepted + d.total(), summary.frames_received);
    let junk_ho = rows
        .iter()
        .find(|r| r.info.status == ControlStatus::HandOverReached)
        .expect("hand-over despite the junk")
        .info
        .t_s;
    assert!((junk_ho - ho).abs() < 1e-9, "junk does not change the run");
    assert!(summary.stopped);
}

#[test]
fn a_burst_after_a_stall_is_merged_and_the_arm_brakes_during_the_stall() {
    let case = common::case(0, 8.0);
    let (t_move, _) = moving_time(&case);
    let period = 1.0 / case.exp.scenario.rate_hz;
    // Frames in [t_move, t_move + 0.5) are held back and all sent at t_move + 0.5.
    let mut plan = case.plan.clone();
    let release = t_move + 0.5;
    // The burst goes out 10 ms before the first frame after the stall.
    let burst_at = release - 0.01;
    let held: Vec<_> = plan
        .frames
        .iter()
        .filter(|f| f.t_s >= t_move && f.t_s < release)
        .copied()
        .collect();
    plan.frames.retain(|f| f.t_s < t_move || f.t_s >= release);
    let mut sent_burst = false;
    let (summary, rows) = common::run_virtual(
        &case,
        plan,
        &StreamFaults::default(),
        &common::options(&case),
        6.0,
        |_, clock, addr| {
            let t = (clock.now().0 - common::T0.0) as f64 * 1e-9;
            if !sent_burst && t >= burst_at {
                sent_burst = true;
                let s = UdpSocket::bind("127.0.0.1:0").unwrap();
                let mut buf = Vec::new();
                for f in &held {
                    let stamp = (common::T0.0 as f64 * 1e-9) + f.t_s;
                    format_sensor_frame(
                        &mut buf,
                        &case.plan.names[f.sensor],
                        stamp,
                        f.frame,
                        &f.skeleton_in_sensor,
                    );
                    s.send_to(&buf, addr).unwrap();
                }
            }
        },
    );
    assert!(sent_burst);
    // The stall: braked within two periods, slow after two more ticks.
    let stall = rows_between(&rows, t_move, burst_at);
    let first = stall
        .iter()
        .position(|r| r.info.status == ControlStatus::StaleInput)
        .expect("braking in the stall");
    assert!(stall[first].info.t_s <= t_move + 2.0 * period + 1e-9);
    assert!(
        stall[first + 2..]
            .iter()
            .all(|r| r.info.tcp_speed_m_s <= 0.05)
    );
    // The burst: old frames are late by their stamps (or superseded); ticks stay spaced.
    assert!(summary.dropped.late > 0, "{:?}", summary.dropped);
    for w in rows.windows(2) {
        let dt = w[1].info.fired_s - w[0].info.fired_s;
        assert!(
            dt >= 0.5 * period - 1e-6,
            "ticks {dt} s apart at {}",
            w[1].info.t_s
        );
    }
    assert!(
        summary
            .events
            .iter()
            .any(|e| e.event == "hand_over_reached")
    );
    assert!(summary.stopped);
}

#[test]
fn reordered_and_duplicated_frames_are_dropped_and_counted() {
    let case = common::case(0, 8.0);
    let period = 1.0 / case.exp.scenario.rate_hz;
    // Jitter of 2.5 periods reorders frames; every frame is also sent twice.
    let mut plan = case.plan.clone();
    let copies = plan.frames.clone();
    plan.frames.extend(copies);
    plan.frames
        .sort_by(|a, b| a.t_s.total_cmp(&b.t_s).then(a.sensor.cmp(&b.sensor)));
    let faults = StreamFaults {
        jitter_s: 2.5 * period,
        seed: 11,
        ..StreamFaults::default()
    };
    let (summary, rows) = common::run_virtual(
        &case,
        plan,
        &faults,
        &common::options(&case),
        7.0,
        |_, _, _| {},
    );
    let d = summary.dropped;
    eprintln!("{d:?}; ticks {}", summary.ticks);
    assert!(d.reordered > 0 && d.duplicated > 0, "{d:?}");
    assert_eq!(d.malformed + d.oversized + d.unknown_sensor, 0);
    assert_eq!(summary.frames_accepted + d.total(), summary.frames_received);
    // Accepted frames are in order per sensor, so the run stays sane: ticks spaced, the arm
    // at rest at the end, no command above the TCP cap (with its 0.2 % margin). The
    // model's per-tick speed (its one-period predictions, ticks T/2..1.25 T apart) may
    // read a little above it; the commands are what the cap is enforced on.
    let cap = case.exp.params.max_tcp_speed_m_s * 1.002;
    assert!(summary.max_command_tcp_speed_m_s <= cap + 1e-9);
    let worst = rows
        .iter()
        .map(|r| r.info.tcp_speed_m_s)
        .fold(0.0, f64::max);
    assert!(worst <= cap + 1e-9, "commanded tcp speed {worst} m/s");
    assert!(summary.stopped);
}

#[test]
fn robot_commands_at_1_khz_follow_the_documented_json_and_stop_when_the_state_is_lost() {
    let case = common::case(0, 4.0);
    let mut robot = common::RobotSink::new();
    let mut opts = common::options(&case);
    opts.robot_udp = Some(robot.addr());
    opts.robot_rate_hz = 1000.0;
    opts.robot_state_listen = Some("127.0.0.1:0".parse().unwrap());
    let state_tx = UdpSocket::bind("127.0.0.1:0").unwrap();
    let mut state_until_lost = 0u64;
    let q0 = case.exp.params.q0_rad.clone();
    let (summary, _) = common::run_virtual(
        &case,
        case.plan.clone(),
        &StreamFaults::default(),
        &opts,
        3.0,
        |runner, clock, _| {
            let t = (clock.now().0 - common::T0.0) as f64 * 1e-9;
            // The robot reports its state for 2 s (holding q0 ± what it was told), then dies.
            if t < 2.0 {
                let q = robot
                    .commands
                    .last()
                    .map(|c| c.q_rad.to_vec())
                    .unwrap_or(q0.clone());
                let msg = serde_json::json!({"stamp_s": t, "q_rad": q}).to_string();
                state_tx
                    .send_to(msg.as_bytes(), runner.robot_state_addr().unwrap())
                    .unwrap();
                state_until_lost += 1;
            }
            robot.drain();
        },
    );
    eprintln!(
        "commands {} summary {} states {}",
        robot.commands.len(),
        summary.commands,
        summary.robot_states_received
    );
    assert!(summary.robot_state_lost && !summary.ok);
    assert!(summary.events.iter().any(|e| e.event == "robot_state_lost"));
    // About 1000 commands per second while the state came in (2 s), none after.
    let last_stamp = robot.commands.last().unwrap().stamp_s - common::T0.as_secs_f64();
    assert!(
        last_stamp < 2.0 + 0.1 + 0.01,
        "no command after the loss ({last_stamp})"
    );
    assert!(
        robot.commands.len() >= 1900 && robot.commands.len() <= 2300,
        "{}",
        robot.commands.len()
    );
    assert_eq!(summary.commands as usize, robot.commands.len());
    // Setpoints are continuous: consecutive positions differ by at most v_max / rate.
    let vmax = case
        .exp
        .model
        .joints
        .iter()
        .map(|j| j.limits.velocity.unwrap())
        .fold(0.0, f64::max);
    for w in robot.commands.windows(2) {
        let dt = (w[1].stamp_s - w[0].stamp_s).max(1e-3);
        for i in 0..7 {
            assert!(
                (w[1].q_rad[i] - w[0].q_rad[i]).abs() <= vmax * dt * 1.5 + 1e-9,
                "joint {i}: {:?} -> {:?}",
                w[0],
                w[1]
            );
        }
        assert!(!w[1].status.is_empty() && !w[1].phase.is_empty());
    }
    let _ = TimeNs(0);
}

#[test]
fn views_written_like_handover_sensors_stream_from_a_folder() {
    // A plan from a folder of views (sensors.toml + <name>.csv).
    let case = common::case(0, 1.0);
    let dir = tempfile::tempdir().unwrap();
    let mut poses = handover_perception::SensorPoses::default();
    for k in &case.kinects {
        poses.insert(&k.name, &k.world_from_sensor);
    }
    std::fs::write(dir.path().join("sensors.toml"), poses.to_toml_string()).unwrap();
    for (i, k) in case.kinects.iter().enumerate() {
        let track = handover_core::SkeletonTrack {
            name: k.name.clone(),
            metadata: vec![],
            frames: case
                .plan
                .frames
                .iter()
                .filter(|f| f.sensor == i)
                .map(|f| f.skeleton_in_sensor)
                .collect(),
        };
        handover_perception::write_kinect_reader_csv(
            &dir.path().join(format!("{}.csv", k.name)),
            &track,
        )
        .unwrap();
    }
    let plan = StreamPlan::from_views_dir(dir.path()).unwrap();
    assert_eq!(
        plan.names,
        vec!["sensor_a".to_owned(), "sensor_b".to_owned()]
    );
    assert_eq!(plan.frames.len(), case.plan.frames.len());
    for (a, b) in plan.frames.iter().zip(&case.plan.frames) {
        assert_eq!(a.sensor, b.sensor);
        assert!((a.t_s - b.t_s).abs() < 1e-3);
        for j in 0..25 {
            assert!(
                (a.skeleton_in_sensor.positions[j] - b.skeleton_in_sensor.positions[j]).norm()
                    < 1e-3
            );
        }
    }
    assert!(StreamPlan::from_views_dir(&dir.path().join("missing")).is_err());
}

#[test]
fn the_first_command_to_a_robot_away_from_q0_is_where_it_is() {
    let case = common::case(0, 3.0);
    let mut robot = common::RobotSink::new();
    let mut opts = common::options(&case);
    opts.robot_udp = Some(robot.addr());
    opts.robot_state_listen = Some("127.0.0.1:0".parse().unwrap());
    let state_tx = UdpSocket::bind("127.0.0.1:0").unwrap();
    // The robot rests 0.3 rad from q0 on joint 2 and 0.2 rad on joint 4, and reports
    // where it was last told to go from then on; it speaks only after 0.5 s.
    let mut here = case.exp.params.q0_rad.clone();
    here[1] += 0.3;
    here[3] -= 0.2;
    let start = here.clone();
    let (summary, _) = common::run_virtual(
        &case,
        case.plan.clone(),
        &StreamFaults::default(),
        &opts,
        2.5,
        |runner, clock, _| {
            let t = (clock.now().0 - common::T0.0) as f64 * 1e-9;
            robot.drain();
            if let Some(c) = robot.commands.last() {
                here = c.q_rad.to_vec();
            }
            if t > 0.5 {
                let msg = serde_json::json!({"stamp_s": t, "q_rad": here}).to_string();
                state_tx
                    .send_to(msg.as_bytes(), runner.robot_state_addr().unwrap())
                    .unwrap();
            }
        },
    );
    let first = robot
        .commands
        .first()
        .expect("commands once the robot spoke");
    for (c, s) in first.q_rad.iter().zip(&start) {
        assert!(
            (c - s).abs() < 1e-9,
            "first command {:?} vs robot {start:?}",
            first.q_rad
        );
    }
    assert!(first.qd_rad_s.iter().all(|v| v.abs() < 1e-9));
    // And the caps hold from there: no command step faster than the joint limits.
    let vmax = case
        .exp
        .model
        .joints
        .iter()
        .map(|j| j.limits.velocity.unwrap())
        .collect::<Vec<_>>();
    for w in robot.commands.windows(2) {
        let dt = w[1].stamp_s - w[0].stamp_s;
        for (i, vm) in vmax.iter().enumerate() {
            let v = (w[1].q_rad[i] - w[0].q_rad[i]).abs() / dt.max(1e-6);
            assert!(v <= vm * 1.001, "joint {i}: {v} rad/s");
        }
    }
    assert_eq!(summary.following_error, 0, "the curve starts at the robot");
}

#[test]
fn with_fixed_cycle_every_command_is_on_the_schedule_and_the_last_is_at_rest() {
    let case = common::case(0, 4.0);
    let mut robot = common::RobotSink::new();
    let mut opts = common::options(&case);
    opts.robot_udp = Some(robot.addr());
    opts.fixed_cycle = true;
    let (summary, _) = common::run_virtual(
        &case,
        case.plan.clone(),
        &StreamFaults::default(),
        &opts,
        // Stop while the arm moves toward the hand (before the hand-over).
        1.2,
        |_, _, _| {
            robot.drain();
        },
    );
    robot.drain();
    let period = 1.0 / opts.robot_rate_hz;
    for w in robot.commands.windows(2) {
        let dt = w[1].stamp_s - w[0].stamp_s;
        assert!((dt - period).abs() < 1e-4, "command spacing {dt} s");
    }
    assert!(summary.latency.receive_to_command_us.count > 0);
    // The stop: the last command sent is at rest and where the braking curve ended.
    assert!(summary.stopped);
    let last = robot.commands.last().unwrap();
    assert!(
        last.qd_rad_s.iter().all(|v| v.abs() < 1e-3),
        "last command q̇ {:?}",
        last.qd_rad_s
    );
    assert_eq!(last.status, "shutdown");
}
