//! Rendering everything (`render_all`) for the default experiment shape: 4 tests × 5 speeds,
//! synthetic runs of realistic length (≈ 150–250 ticks), default sizes. Target: ≤ 20 s.
//!
//! ```text
//! cargo bench -p handover_report --bench render
//! ```
//! The simulator's real runs can replace the synthetic ones later with the same call.

use std::hint::black_box;
use std::time::Duration;

use criterion::{Criterion, criterion_group, criterion_main};
use handover_core::Workspace;
use handover_report::synthetic::{SyntheticSpec, synthetic_experiment, synthetic_meta};
use handover_report::{RenderOptions, ReportMeta, render_all, write_replay};
use handover_results::RunResult;

fn render(c: &mut Criterion) {
    let workspace = Workspace::default();
    let spec = SyntheticSpec::realistic();
    let runs = synthetic_experiment(&workspace, &spec);
    let ticks: usize = runs.iter().map(|r| r.ticks.len()).sum();
    let (lo, hi) = runs
        .iter()
        .map(|r| r.ticks.len())
        .fold((usize::MAX, 0), |(a, b), n| (a.min(n), b.max(n)));
    eprintln!("{} runs, {ticks} ticks ({lo}–{hi} per run)", runs.len());
    let views: Vec<&RunResult> = runs.iter().collect();
    let meta = ReportMeta {
        title: "bench".into(),
        ..synthetic_meta(&workspace, &spec, &runs, RenderOptions::default())
    };
    let dir = std::env::temp_dir().join("handover_report_bench");
    // Also when `render_all` (which creates it) is filtered out: `-- write_replay`.
    std::fs::create_dir_all(&dir).expect("bench output directory");
    let mut group = c.benchmark_group("report");
    group.sample_size(10);
    group.measurement_time(Duration::from_secs(60));
    group.bench_function("render_all_4x5_default_sizes", |b| {
        b.iter(|| black_box(render_all(&dir, &workspace, &views, &meta).map(|f| f.figures.len())))
    });
    let mcap = dir.join("bench_replay.mcap");
    group.bench_function("write_replay_4x5", |b| {
        b.iter(|| {
            black_box(
                write_replay(&workspace, &views, &mcap)
                    .expect("replay")
                    .messages,
            )
        })
    });
    group.finish();
}

criterion_group!(benches, render);
criterion_main!(benches);
