//! Post-processing of long runs: the findings of one test at five speeds and the path
//! deviation between two tool paths, each run 1 h simulated at 30 Hz (108,000 ticks):
//! `cargo bench -p handover_results --bench post`.
//! Target (issue 13): findings and distances over a 1 h simulated run within 2 s.
//!
//! The tool paths are seeded random walks (steps up to 4 mm per tick, 0.12 m/s) around a
//! smooth reaching curve, so that they wander over the workspace as a long run would; no
//! run has a hand-over, so every tick enters the path comparison. The quadratic scan the
//! findings used before is timed beside it on 2-minute paths (3,600 ticks) for scale.

use criterion::{Criterion, criterion_group, criterion_main};
use handover_core::{Point3, Segment, Vector3};
use handover_results::test_support::tick_at;
use handover_results::{
    MetricsContext, RunResult, StageTimings, Violations, compute_metrics, findings,
    path_deviation_m,
};

/// Ticks of 1 h at 30 Hz.
const HOUR_TICKS: usize = 3600 * 30;

/// splitmix64 in [0, 1).
fn next(state: &mut u64) -> f64 {
    *state = state.wrapping_add(0x9E37_79B9_7F4A_7C15);
    let mut z = *state;
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    ((z ^ (z >> 31)) >> 11) as f64 / (1u64 << 53) as f64
}

/// A seeded tool path of `n` ticks: a slow circle of radius 0.4 m (one turn per 10 min)
/// plus a random walk of up to 4 mm per tick, pulled back toward the circle.
fn tool_path(n: usize, seed: u64) -> Vec<Point3> {
    let mut s = seed;
    let mut off = Vector3::zeros();
    (0..n)
        .map(|k| {
            let a = k as f64 / (600.0 * 30.0) * std::f64::consts::TAU;
            let c = Point3::new(0.5 + 0.4 * a.cos(), 0.4 * a.sin(), 0.6);
            off = 0.98 * off
                + 0.004 * Vector3::new(next(&mut s) - 0.5, next(&mut s) - 0.5, next(&mut s) - 0.5);
            c + off
        })
        .collect()
}

/// One run of `n` ticks with the tool on `path`, no hand-over.
fn run(path: &[Point3], factor: f64) -> RunResult {
    let ticks: Vec<_> = path
        .iter()
        .enumerate()
        .map(|(k, p)| {
            let mut t = tick_at(k as u64, 0.0);
            t.tool_in_world = *p;
            t.distance_m = (t.hand_true_in_world - p).norm();
            t
        })
        .collect();
    let ctx = MetricsContext {
        operational_sphere: handover_core::Sphere::new([0.0, 0.0, 0.36], 1.0),
        meeting_sphere: handover_core::Sphere::new([0.6, 0.0, 0.5], 0.2),
        reach_duration_s: 1.0 / factor,
        hand_stop_time_s: 2.0,
        joint_speed_limits: vec![Some(1.0); 7],
        dt_s: 1.0 / 30.0,
    };
    RunResult {
        name: format!("test1_x{factor}"),
        test: "test1".into(),
        test_index: 1,
        set: "recorded".into(),
        meeting_point: 1,
        meeting_point_m: [0.6, 0.0, 0.5],
        speed_factor: factor,
        source: "bench".into(),
        metrics: compute_metrics(&ticks, &ctx),
        compute_time_us: StageTimings::from_ticks(&ticks),
        violations: Violations::default(),
        controller_mode: "reactive".into(),
        wait_floor_s: None,
        prediction: None,
        warnings: Vec::new(),
        ticks,
        sensor_views: Vec::new(),
    }
}

/// The quadratic scan the findings used before (for scale only).
fn quadratic_deviation_m(a: &[Point3], b: &[Point3]) -> f64 {
    a.iter()
        .map(|p| {
            b.windows(2)
                .map(|w| Segment::new(w[0], w[1]).distance_to_point(p))
                .fold(f64::INFINITY, f64::min)
        })
        .fold(0.0, f64::max)
}

fn bench(c: &mut Criterion) {
    let mut g = c.benchmark_group("post");
    g.sample_size(10);
    let runs: Vec<RunResult> = [0.6, 0.8, 1.0, 1.3, 1.6]
        .iter()
        .enumerate()
        .map(|(i, f)| run(&tool_path(HOUR_TICKS, 13 + i as u64), *f))
        .collect();
    g.bench_function("findings, 1 test x 5 speeds, each 1 h at 30 Hz", |b| {
        b.iter(|| findings(&runs, "recorded", 0.1))
    });
    let (a, bpath) = (tool_path(HOUR_TICKS, 1), tool_path(HOUR_TICKS, 2));
    g.bench_function("path_deviation_m both ways, two 1 h paths", |b| {
        b.iter(|| path_deviation_m(&a, &bpath).max(path_deviation_m(&bpath, &a)))
    });
    let (a2, b2) = (&a[..3600], &bpath[..3600]);
    assert_eq!(
        path_deviation_m(a2, b2).to_bits(),
        quadratic_deviation_m(a2, b2).to_bits()
    );
    g.bench_function("path_deviation_m both ways, two 2 min paths", |b| {
        b.iter(|| path_deviation_m(a2, b2).max(path_deviation_m(b2, a2)))
    });
    g.bench_function("quadratic scan both ways, two 2 min paths (before)", |b| {
        b.iter(|| quadratic_deviation_m(a2, b2).max(quadratic_deviation_m(b2, a2)))
    });
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
