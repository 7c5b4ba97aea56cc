//! The cost of one `LiveViz::publish_tick` (robot, fused and two sensor skeletons, target,
//! status, tf, joint states: 8 messages) on the caller's thread, with the WebSocket server
//! running (no client) and an MCAP file being written. The live loop pays this per sensor
//! tick (30 Hz), so it decides whether publishing can stay on the control thread.
//!
//! ```text
//! cargo bench -p handover_viz --bench publish
//! ```

use std::hint::black_box;
use std::time::Duration;

use criterion::{Criterion, criterion_group, criterion_main};
use handover_core::{BodyJoint, Point3, Skeleton, TrackingState, Workspace};
use handover_viz::{LiveViz, VizOptions, VizTick};

fn skeleton(dx: f64) -> Skeleton {
    let mut s = Skeleton::default();
    for j in BodyJoint::ALL {
        let i = j.index() as f64;
        s.positions[j.index()] = Point3::new(1.5 + dx, 0.01 * i, 0.02 * i);
        s.states[j.index()] = TrackingState::Tracked;
    }
    s
}

fn publish(c: &mut Criterion) {
    let dir = tempfile::tempdir().unwrap();
    let viz = LiveViz::start(VizOptions {
        websocket_port: Some(0),
        mcap_path: Some(dir.path().join("bench.mcap")),
        ..Default::default()
    })
    .unwrap();
    viz.publish_workspace(&Workspace::default());
    let (a, b, f) = (skeleton(0.0), skeleton(0.01), skeleton(0.005));
    let links: Vec<[f64; 3]> = (0..9).map(|i| [0.0, 0.0, 0.15 * f64::from(i)]).collect();
    let q = [0.1; 7];
    let mut stamp = 0.0;
    let mut group = c.benchmark_group("viz");
    group.measurement_time(Duration::from_secs(5));
    group.bench_function("publish_tick_2_sensors_ws_and_mcap", |bench| {
        bench.iter(|| {
            stamp += 1.0 / 30.0;
            viz.publish_tick(black_box(&VizTick {
                stamp_s: stamp,
                link_origins_m: &links,
                tool_m: [0.3, 0.1, 1.0],
                fused: Some(&f),
                sensors: &[("sensor_a", &a), ("sensor_b", &b)],
                target_m: Some([0.6, 0.2, 0.65]),
                status: "following",
                phase: "approach",
                latency_us: 40.0,
                q_rad: &q,
                qd_rad_s: &q,
                ..Default::default()
            }))
        })
    });
    group.finish();
    viz.close().unwrap();
}

criterion_group!(benches, publish);
criterion_main!(benches);
