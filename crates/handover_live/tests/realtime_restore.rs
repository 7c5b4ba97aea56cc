//! `--realtime-priority` and `--pin-cpus` act on the loop's own threads only: after a
//! session the caller's thread has the scheduling policy and CPU set it had before (the
//! bench runs its sessions one after the other on one thread, and a library caller keeps
//! its thread).

mod common;

use std::sync::atomic::AtomicBool;

use handover_live::{LiveRunner, WallClock};
use thread_priority::{ThreadSchedulePolicy, thread_native_id, thread_schedule_policy_param};

#[test]
fn a_real_time_session_leaves_the_callers_thread_as_it_was() {
    let case = common::case(0, 0.5);
    let mut opts = common::options(&case);
    opts.realtime_priority = Some(1);
    opts.pin_cpus = vec![0];
    opts.duration_s = Some(0.2);
    let before = thread_schedule_policy_param(thread_native_id()).expect("policy");
    assert!(
        matches!(before.0, ThreadSchedulePolicy::Normal(_)),
        "the test thread starts under a normal policy: {before:?}"
    );
    let affinity_before =
        nix::sched::sched_getaffinity(nix::unistd::Pid::from_raw(0)).expect("affinity");
    let clock = WallClock::new();
    let mut runner = LiveRunner::bind(&case.setup, &opts, None, &clock).expect("bind");
    let stop = AtomicBool::new(false);
    match runner.run(&clock, &stop) {
        Ok(()) => {}
        // Without the privilege SCHED_FIFO is refused, by name; the caller is still checked.
        Err(e) => assert!(e.to_string().contains("--realtime-priority 1"), "{e}"),
    }
    let after = thread_schedule_policy_param(thread_native_id()).expect("policy");
    assert_eq!(
        format!("{after:?}"),
        format!("{before:?}"),
        "the caller's scheduling policy changed"
    );
    let affinity_after =
        nix::sched::sched_getaffinity(nix::unistd::Pid::from_raw(0)).expect("affinity");
    assert_eq!(
        affinity_after, affinity_before,
        "the caller's CPU set changed"
    );
}

#[test]
fn a_refused_scheduler_set_up_ends_the_session_before_any_command() {
    use handover_live::datagram::format_sensor_frame;
    // The scheduler cannot be pinned (CPU 1023 passes the option check, the machine has
    // no such CPU): the session ends with that error, and the frames already waiting on
    // the sensor port were never read, no tick run, no command sent.
    let case = common::case(0, 1.0);
    let mut opts = common::options(&case);
    let mut sink = common::RobotSink::new();
    opts.robot_udp = Some(sink.addr());
    opts.pin_cpus = vec![0, 1023];
    opts.duration_s = Some(0.5);
    let clock = WallClock::new();
    let mut runner = LiveRunner::bind(&case.setup, &opts, None, &clock).expect("bind");
    let to = runner.sensor_addr().unwrap();
    let sender = std::net::UdpSocket::bind("127.0.0.1:0").unwrap();
    let mut buf = Vec::new();
    for f in case.plan.frames.iter().take(20) {
        let name = &case.plan.names[f.sensor];
        format_sensor_frame(&mut buf, name, f.t_s, f.frame, &f.skeleton_in_sensor);
        sender.send_to(&buf, to).unwrap();
    }
    let stop = AtomicBool::new(false);
    let e = runner.run(&clock, &stop).unwrap_err().to_string();
    assert!(
        e.contains("cannot pin the scheduler thread to CPU 1023"),
        "{e}"
    );
    std::thread::sleep(std::time::Duration::from_millis(50));
    sink.drain();
    assert_eq!(sink.commands.len(), 0, "commands were sent");
    assert_eq!(runner.live().ticks(), 0, "a tick ran");
}
