//! A recorded reach streamed over UDP (127.0.0.1) into the live loop reaches the
//! hand-over, at the time and distance the offline pipeline finds on the same views.

mod common;

use handover_core::ControlStatus;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};

use handover_core::Workspace;
use handover_live::{LINK_ORIGINS, LiveObserver, StreamFaults, TickSnapshot};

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

/// Counts what it is given; slow on purpose so that the bounded channel fills.
struct Counting {
    started: Arc<AtomicBool>,
    ticks: Arc<AtomicU64>,
    bad: Arc<AtomicU64>,
}

impl LiveObserver for Counting {
    fn on_start(&mut self, workspace: &Workspace) {
        assert!(!workspace.meeting_spheres.is_empty());
        self.started.store(true, Ordering::SeqCst);
    }
    fn on_tick(&mut self, snap: &TickSnapshot) {
        if !self.started.load(Ordering::SeqCst) {
            self.bad.fetch_add(1, Ordering::SeqCst);
        }
        // The tool is the last link origin; the names match the calibration.
        let tool = snap.link_origins_m[LINK_ORIGINS - 1];
        if tool != snap.tool_m || snap.link_origins_m[0] != [0.0; 3] || snap.sensor_names.len() != 2
        {
            self.bad.fetch_add(1, Ordering::SeqCst);
        }
        self.ticks.fetch_add(1, Ordering::SeqCst);
        std::thread::sleep(std::time::Duration::from_micros(500));
    }
}

#[test]
fn the_observer_runs_on_its_own_thread_and_full_channels_drop_and_count() {
    let case = common::case(0, 5.0);
    let started = Arc::new(AtomicBool::new(false));
    let ticks = Arc::new(AtomicU64::new(0));
    let bad = Arc::new(AtomicU64::new(0));
    let obs = Counting {
        started: Arc::clone(&started),
        ticks: Arc::clone(&ticks),
        bad: Arc::clone(&bad),
    };
    let (summary, _) = common::run_virtual_with(
        &case,
        case.plan.clone(),
        &StreamFaults::default(),
        &common::options(&case),
        4.0,
        Some(Box::new(obs)),
        |_, _, _| {},
    );
    // finish() joined the observer: every tick was either seen or dropped and counted.
    assert!(started.load(Ordering::SeqCst));
    assert_eq!(bad.load(Ordering::SeqCst), 0);
    assert_eq!(
        ticks.load(Ordering::SeqCst) + summary.observer_dropped,
        summary.ticks
    );
    assert!(ticks.load(Ordering::SeqCst) > 0);
}

#[test]
fn a_recording_plays_through_one_or_two_virtual_kinects() {
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../../data/recordings/kinect_v2_kinectreader/Ges05_demopoint.csv");
    let layout = handover_perception::SensorLayout::default();
    let one = handover_live::StreamPlan::from_track(&path, &layout, 1, 3).unwrap();
    assert_eq!(one.names, vec!["sensor_a".to_owned()]);
    assert!(one.frames.len() > 100 && one.frames.iter().all(|f| f.sensor == 0));
    let two = handover_live::StreamPlan::from_track(&path, &layout, 2, 3).unwrap();
    assert_eq!(two.names.len(), 2);
    assert!(two.frames.windows(2).all(|w| w[0].t_s <= w[1].t_s));
    // Sensor A's frames are the same with one or two sensors (same seed, same draws).
    let a: Vec<_> = two.frames.iter().filter(|f| f.sensor == 0).collect();
    assert_eq!(a.len(), one.frames.len());
    assert!(handover_live::StreamPlan::from_track(&path, &layout, 3, 3).is_err());
    assert!(
        handover_live::StreamPlan::from_track(&path.with_extension("nope"), &layout, 1, 3).is_err()
    );
}
