//! The receiver thread of a real session (`LiveRunner::run` on the wall clock) runs the
//! cache warm-up between frame sets, also after the ticks the scheduler fires (a set that
//! misses a dropped frame waits for it until the deadline). In a file of its own, so that no
//! other test of this binary competes for the two CPUs of the CI machine.

use std::sync::atomic::AtomicBool;

use handover_live::{LiveRunner, StreamFaults, WallClock};

mod common;

/// A session of `seconds` of test1 streamed in real time from another thread with `faults`;
/// its summary.
fn session(warm: bool, faults: StreamFaults) -> handover_live::LiveSummary {
    let case = common::case(0, 4.5);
    let mut opts = common::options(&case);
    opts.duration_s = Some(4.6);
    opts.warm_up = warm;
    let clock = WallClock::new();
    let mut runner = LiveRunner::bind(&case.setup, &opts, None, &clock).expect("bind");
    let to = runner.sensor_addr().unwrap();
    let plan = case.plan.clone();
    let sender = std::thread::spawn(move || {
        let stop = AtomicBool::new(false);
        handover_live::stream(plan, &faults, to, &stop).unwrap()
    });
    let stop = AtomicBool::new(false);
    runner.run(&clock, &stop).expect("the session runs");
    sender.join().unwrap();
    runner.finish(&clock)
}

/// Most ticks had a warm-up before them (a tick has none when its set came before the
/// warm-up's time, or was found late on a loaded machine: the bar is a quarter); with
/// `--no-warm-up`, none ran.
#[test]
fn a_real_time_session_warms_up_between_frame_sets() {
    let drops = StreamFaults {
        drop_prob: 0.3,
        seed: 3,
        ..StreamFaults::default()
    };
    for (warm, faults, what) in [
        (true, StreamFaults::default(), "every frame"),
        (true, drops, "30 % of the frames dropped"),
        (false, StreamFaults::default(), "no warm-up"),
    ] {
        let dropping = faults.drop_prob > 0.0;
        let summary = session(warm, faults);
        let frame_ticks = summary.ticks - summary.timer_ticks;
        eprintln!(
            "{what}: {} warm-ups, {} ticks ({} with frames, {} by the deadline), receive_to_command_us {:?}",
            summary.warm_ups,
            summary.ticks,
            frame_ticks,
            summary.deadline_ticks,
            summary.latency.receive_to_command_us
        );
        assert!(frame_ticks > 100, "{what}: {frame_ticks} ticks with frames");
        if warm {
            assert!(
                summary.warm_ups * 4 > frame_ticks,
                "{what}: {} warm-ups over {frame_ticks} ticks with frames",
                summary.warm_ups
            );
        } else {
            assert_eq!(summary.warm_ups, 0);
        }
        if dropping {
            assert!(
                summary.deadline_ticks > 10,
                "{what}: {} deadline ticks",
                summary.deadline_ticks
            );
        }
    }
}
