//! The live loop's hot path does not allocate: from the first datagram on, handling the
//! sensor frames (parse, checks, fusion, controller, servo, the tick's first command
//! formatted and sent) and the scheduled commands leaves the heap untouched. Covered too:
//! a frame gap of 0.4 s (timer ticks on stale input and the watchdog's brake), the live
//! view's snapshots (a no-op observer: the snapshot and its `try_send`), and the shutdown
//! brake (`begin_stop` 0.5 s before the end), and the cache warm-up before each frame set
//! (`LiveLoop::warm_up`).
//!
//! Not covered, and not allocation-free: a rejected datagram. The reader's error (the
//! field, reason and offset as text, in a boxed `serde_json::Error`) is built and then
//! dropped as the frame is counted as `malformed`; that is off the hot path (no tick, no
//! command follows a malformed datagram).
//!
//! Counted by a global allocator that adds up every byte ever allocated (`cap` with its
//! `stats`), so an allocation freed again at once is seen too. One test in this binary:
//! the count is process-wide.

use std::alloc::System;
use std::net::UdpSocket;
use std::sync::atomic::{AtomicBool, Ordering};

use cap::Cap;
use handover_core::{TimeNs, Workspace};
use handover_live::datagram::format_sensor_frame;
use handover_live::{Clock, LiveLoop, LiveObserver, ManualClock, TickSnapshot};

mod common;

#[global_allocator]
static ALLOC: Cap<System> = Cap::new(System, usize::MAX);

/// The live view's hook, doing nothing with what it is sent.
struct Noop;

/// Set when the observer thread has started.
static OBSERVER_STARTED: AtomicBool = AtomicBool::new(false);

impl LiveObserver for Noop {
    fn on_start(&mut self, _: &Workspace) {
        OBSERVER_STARTED.store(true, Ordering::SeqCst);
    }
    fn on_tick(&mut self, _: &TickSnapshot) {}
}

/// The gap in the frames (s on the plan's clock): no datagram in `[GAP.0, GAP.1)`.
const GAP: (f64, f64) = (2.0, 2.4);
/// The stop begins here (s), 0.5 s before the frames end.
const STOP_AT_S: f64 = 5.5;

#[test]
fn ticks_and_commands_allocate_nothing() {
    let case = common::case(0, 6.0);
    let plan = &case.plan;
    // Datagrams formatted before the count starts.
    let mut buf = Vec::new();
    let datagrams: Vec<(TimeNs, Vec<u8>)> = plan
        .frames
        .iter()
        .filter(|f| !(GAP.0..GAP.1).contains(&f.t_s))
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
    let mut live = LiveLoop::new(
        &case.setup,
        &opts,
        Some(robot),
        Some(Box::new(Noop)),
        common::T0,
    )
    .unwrap();
    let stop_at = TimeNs(common::T0.0 + TimeNs::from_secs_f64(STOP_AT_S).0);
    let mut stopping = false;
    let mut drain = vec![0u8; 65_536];
    let mut received = 0usize;
    // The observer thread's own start (its spawn, its first blocking `recv`) is not the
    // loop's: counted from when it waits for the first snapshot.
    while !OBSERVER_STARTED.load(Ordering::SeqCst) {
        std::thread::yield_now();
    }
    // Then until its start-up allocations are done: the count unchanged over 50 ms (at most
    // 5 s, so a loaded machine that deschedules the observer thread does not fail the test).
    let settle_until = std::time::Instant::now() + std::time::Duration::from_secs(5);
    loop {
        let was = ALLOC.total_allocated();
        std::thread::sleep(std::time::Duration::from_millis(50));
        if ALLOC.total_allocated() == was || std::time::Instant::now() > settle_until {
            break;
        }
    }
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
        // The cache warm-up the receiver runs before the frame set (`LiveLoop::warm_up`).
        if live.warm_up_at().is_some_and(|w| w <= *at) {
            live.warm_up();
        }
        clock.set(*at);
        if !stopping && *at >= stop_at {
            live.begin_stop(clock.now());
            stopping = true;
        }
        live.on_datagram(bytes, &clock);
        live.poll(&clock);
        while sink.recv(&mut drain).is_ok() {
            received += 1;
        }
    }
    let allocated = ALLOC.total_allocated() - before;
    let ticks = live.ticks();
    let reached = live.hand_over_time_s().is_some();
    let summary = live.finish(clock.now());
    assert!(stopping, "the stop began");
    assert!(
        summary.timer_ticks > 0 && summary.stale_ticks > 0,
        "the gap ran timer ticks on stale input: {} timer, {} stale",
        summary.timer_ticks,
        summary.stale_ticks
    );
    assert!(
        summary.events.iter().any(|e| e.event == "shutdown"),
        "{:?}",
        summary.events
    );
    assert!(ticks > 150, "{ticks} ticks");
    assert!(
        summary.warm_ups > 100,
        "{} cache warm-ups ran",
        summary.warm_ups
    );
    assert!(received > 2000, "{received} commands at the robot");
    assert!(reached, "the hand-over was reached");
    assert_eq!(
        allocated, 0,
        "{allocated} bytes allocated over {ticks} ticks and {received} commands"
    );
}
