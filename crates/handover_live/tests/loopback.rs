//! A recorded reach streamed over UDP (127.0.0.1) into the live loop reaches the
//! hand-over, at the time and distance the offline pipeline finds on the same views.

mod common;

use handover_core::ControlStatus;
use handover_live::StreamFaults;

#[test]
fn streamed_recording_reaches_the_hand_over_like_the_offline_pipeline() {
    let case = common::case(0, 12.0);
    let rate = case.exp.scenario.rate_hz;
    let offline = common::offline_hand_over(&case, (12.0 * rate) as u64)
        .expect("the offline pipeline hands over on these views");
    let opts = common::options(&case);
    let (summary, rows) = common::run_virtual(
        &case,
        case.plan.clone(),
        &StreamFaults::default(),
        &opts,
        offline.0 + 1.0,
        |_, _, _| {},
    );
    let live_t = rows
        .iter()
        .find(|r| r.info.status == ControlStatus::HandOverReached)
        .map(|r| r.info.t_s)
        .expect("live hand-over");
    let live_d = rows
        .iter()
        .find(|r| r.info.status == ControlStatus::HandOverReached)
        .and_then(|r| r.info.sensed_distance_m)
        .unwrap();
    eprintln!(
        "offline hand-over {:.4} s at {:.4} m; live {:.4} s at {:.4} m; ticks {} stale {} single {}",
        offline.0,
        offline.1,
        live_t,
        live_d,
        summary.ticks,
        summary.stale_ticks,
        summary.single_sensor_ticks
    );
    assert!(
        (live_t - offline.0).abs() <= 2.0 / rate + 1e-9,
        "hand-over time within two ticks"
    );
    assert!(
        (live_d - offline.1).abs() <= 0.005,
        "hand-over distance within 5 mm"
    );
    // The summary says the same.
    let m = summary.metrics.as_ref().expect("metrics");
    assert_eq!(m.hand_over_time_s, Some(live_t));
    assert!((m.hand_over_sensed_distance_m.unwrap() - live_d).abs() < 1e-12);
    assert!(m.waiting_time_s.is_some());
    assert!(
        summary
            .events
            .iter()
            .any(|e| e.event == "hand_over_reached")
    );
    assert!(summary.events.iter().any(|e| e.event == "shutdown"));
    assert_eq!(summary.dropped.total(), 0);
    assert_eq!(summary.frames_accepted, summary.frames_received);
    assert!(summary.stopped, "braked to rest at the end");
    assert!(summary.ok);
}
