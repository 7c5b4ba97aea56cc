//! The cache warm-up (`LiveOptions::warm_up`, `LiveLoop::warm_up`) runs the tick's fusion
//! and control on a copy of the loop's core and throws the result away: it must change
//! nothing the loop decides, commands or records. Two sessions over the same datagrams in
//! virtual time, one with a warm-up between every two ticks (the receiver runs it
//! `WARM_UP_LEAD_S` before the next frame set; here at every step it is due), give the
//! same ticks, the same commands at the robot and the same summary.

use handover_live::{Clock, LiveSummary, StreamFaults, WARM_UP_LEAD_S};

mod common;

fn session(warm: bool) -> (LiveSummary, Vec<common::Row>, common::RobotSink) {
    let case = common::case(0, 8.0);
    let mut sink = common::RobotSink::new();
    let mut opts = common::options(&case);
    opts.robot_udp = Some(sink.addr());
    opts.warm_up = warm;
    let (summary, rows) = common::run_virtual(
        &case,
        case.plan.clone(),
        &StreamFaults::default(),
        &opts,
        6.0,
        |runner, clock, _| {
            let live = runner.live_mut();
            if live.warm_up_at().is_some_and(|at| clock.now() >= at) {
                live.warm_up();
            }
            sink.drain();
        },
    );
    // The last commands of the session.
    std::thread::sleep(std::time::Duration::from_millis(20));
    sink.drain();
    (summary, rows, sink)
}

#[test]
fn the_warm_up_changes_no_tick_and_no_command() {
    const { assert!(WARM_UP_LEAD_S > 0.0 && WARM_UP_LEAD_S < 1.0 / 30.0) };
    let (cold, cold_rows, cold_sink) = session(false);
    let (warm, warm_rows, warm_sink) = session(true);
    assert_eq!(cold.warm_ups, 0, "off: no warm-up is ever due");
    assert!(
        warm.warm_ups as f64 > 0.8 * warm.ticks as f64,
        "{} warm-ups over {} ticks",
        warm.warm_ups,
        warm.ticks
    );
    assert!(cold.ticks > 150 && cold_sink.commands.len() > 1000);
    assert!(
        cold.metrics
            .as_ref()
            .and_then(|m| m.hand_over_time_s)
            .is_some(),
        "the session reaches the hand-over"
    );
    assert_eq!(cold_rows.len(), warm_rows.len());
    for (a, b) in cold_rows.iter().zip(&warm_rows) {
        assert_eq!(a.info, b.info, "the same tick");
    }
    assert_eq!(cold_sink.commands.len(), warm_sink.commands.len());
    for (a, b) in cold_sink.commands.iter().zip(&warm_sink.commands) {
        assert_eq!(
            serde_json::to_string(a).unwrap(),
            serde_json::to_string(b).unwrap(),
            "the same command"
        );
    }
    // `received_to_fused_us` adds the fusion's own time measured on the wall clock (not the
    // session's): it differs between any two runs.
    let mut warm = warm;
    warm.warm_ups = 0;
    warm.latency.received_to_fused_us = cold.latency.received_to_fused_us;
    assert_eq!(
        serde_json::to_value(&cold).unwrap(),
        serde_json::to_value(&warm).unwrap(),
        "the same summary but for the warm-up count"
    );
}

/// After a tick that waited (fired by the wait deadline when a set misses a dropped frame,
/// up to T/2 after its frame came), the warm-up is due one period after the tick's data, where the
/// next frame set comes, not one period after the tick.
#[test]
fn after_a_tick_that_waited_the_warm_up_is_due_before_the_next_frame_set() {
    let case = common::case(0, 4.0);
    let opts = common::options(&case);
    // Frames dropped at random: a set missing one frame waits for it until the deadline.
    let faults = StreamFaults {
        drop_prob: 0.3,
        seed: 3,
        ..StreamFaults::default()
    };
    let period_s = 1.0 / case.exp.scenario.rate_hz;
    let mut seen = 0u64;
    let mut waited_checked = 0;
    let (summary, _) = common::run_virtual(
        &case,
        case.plan.clone(),
        &faults,
        &opts,
        3.0,
        |runner, _, _| {
            let live = runner.live_mut();
            if live.ticks() != seen {
                seen = live.ticks();
                let tick = live.last_tick().unwrap();
                let expected =
                    common::T0.0 + ((tick.t_s + period_s - WARM_UP_LEAD_S) * 1e9).round() as i64;
                let due = live
                    .warm_up_at()
                    .expect("a warm-up is due after every tick");
                assert!(
                    (due.0 - expected).abs() < 2_000,
                    "due {} ns after T0, expected {} (tick data {:.4} s, fired {:.4} s)",
                    due.0 - common::T0.0,
                    expected - common::T0.0,
                    tick.t_s,
                    tick.fired_s
                );
                if tick.fired_s - tick.t_s > 0.25 * period_s {
                    waited_checked += 1;
                }
            }
        },
    );
    assert!(
        summary.deadline_ticks > 20,
        "{} deadline ticks",
        summary.deadline_ticks
    );
    assert!(
        waited_checked > 20,
        "{waited_checked} ticks that waited were checked"
    );
}
