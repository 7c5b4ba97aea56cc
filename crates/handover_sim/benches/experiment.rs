//! The whole default experiment (8 tests × 5 speeds, virtual Kinects, fusion, calibration
//! at start-up) without figures: `cargo bench -p handover_sim --bench experiment`.
//! Target (issue 6): at most 2 s on the 2-core development machine.

use criterion::{Criterion, criterion_group, criterion_main};
use handover_sim::{Scenario, prepare};

fn bench(c: &mut Criterion) {
    let mut g = c.benchmark_group("experiment");
    g.sample_size(10);
    g.bench_function("prepare (calibration, recordings)", |b| {
        b.iter(|| prepare(Scenario::paper_protocol(), None).unwrap())
    });
    let prep = prepare(Scenario::paper_protocol(), None).unwrap();
    g.bench_function("run_all (40 runs)", |b| {
        b.iter(|| prep.run_all(&|| {}).unwrap())
    });
    g.bench_function(
        "whole default experiment (prepare + run_all + summary)",
        |b| {
            b.iter(|| {
                let prep = prepare(Scenario::paper_protocol(), None).unwrap();
                let runs = prep.run_all(&|| {}).unwrap();
                prep.summarize(runs)
            })
        },
    );
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
