//! The live loop's hot path does not allocate: from the first datagram on, handling the
//! sensor frames (parse, checks, fusion, controller, servo, the tick's first command
//! formatted and sent) and the scheduled commands leaves the heap untouched.
//!
//! Counted by a global allocator that adds up every byte ever allocated (`cap` with its
//! `stats`), so an allocation freed again at once is seen too. One test in this binary:
//! the count is process-wide.

use std::alloc::System;
use std::net::UdpSocket;

use cap::Cap;
use handover_core::TimeNs;
use handover_live::datagram::format_sensor_frame;
use handover_live::{Clock, LiveLoop, ManualClock};

mod common;

#[global_allocator]
static ALLOC: Cap<System> = Cap::new(System, usize::MAX);

#[test]
fn ticks_and_commands_allocate_nothing() {
    let case = common::case(0, 6.0);
    let plan = &case.plan;
    // Datagrams formatted before the count starts.
    let mut buf = Vec::new();
    let datagrams: Vec<(TimeNs, Vec<u8>)> = plan
        .frames
        .iter()
        .map(|f| {
            let name = &plan.names[f.sensor];
            format_sensor_frame(&mut buf, name, f.t_s, f.frame, &f.skeleton_in_sensor);
            let at = TimeNs(common::T0.0 + TimeNs::from_secs_f64(f.t_s).0);
            (at, buf.clone())
        })
        .collect();
    let sink = UdpSocket::bind("127.0.0.1:0").unwrap();
    sink.set_nonblocking(true).unwrap();
    let robot = UdpSocket::bind("127.0.0.1:0").unwrap();
    robot.connect(sink.local_addr().unwrap()).unwrap();
    let mut opts = common::options(&case);
    opts.robot_rate_hz = 500.0;
    let clock = ManualClock::at(common::T0);
    let mut live = LiveLoop::new(&case.setup, &opts, Some(robot), None, common::T0).unwrap();
    let mut drain = vec![0u8; 65_536];
    let mut received = 0usize;
    let before = ALLOC.total_allocated();
    for (at, bytes) in &datagrams {
        // The scheduled commands and deadlines up to this frame, then the frame.
        loop {
            let wake = live.next_wakeup();
            if wake >= *at {
                break;
            }
            // At least 1 µs on (as the loopback tests step).
            clock.set(TimeNs(wake.0.max(clock.now().0 + 1_000)));
            live.poll(&clock);
        }
        clock.set(*at);
        live.on_datagram(bytes, &clock);
        live.poll(&clock);
        while sink.recv(&mut drain).is_ok() {
            received += 1;
        }
    }
    let allocated = ALLOC.total_allocated() - before;
    let ticks = live.ticks();
    assert!(ticks > 150, "{ticks} ticks");
    assert!(received > 2000, "{received} commands at the robot");
    assert!(
        live.hand_over_time_s().is_some(),
        "the hand-over was reached"
    );
    assert_eq!(
        allocated, 0,
        "{allocated} bytes allocated over {ticks} ticks and {received} commands"
    );
}
