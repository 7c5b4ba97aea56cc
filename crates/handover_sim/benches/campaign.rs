//! A fault campaign (`handover sweep`) of N cases: the embedded paper protocol (8 tests × 5
//! speed factors) under five fault cells (none, sensor B blind, an outage of A, outliers and
//! extra noise on A, a calibration error of B), with random shifts of the person, seeds
//! 0, 1, … until N cases (200 per seed; N rounded up to a multiple of 200).
//!
//! `CAMPAIGN_CASES=10000 cargo bench -p handover_sim --bench campaign` (default N = 200).
//! Target (BENCHMARKS.md): 10,000 cases in at most 60 s on the 2-core development machine.
//! Each sample runs the whole campaign once (flat sampling, 10 samples).

use criterion::{Criterion, SamplingMode, criterion_group, criterion_main};
use handover_sim::{Campaign, CampaignSpec};

const CASES_PER_SEED: usize = 5 * 8 * 5;

fn spec(cases: usize) -> CampaignSpec {
    let seeds = cases.div_ceil(CASES_PER_SEED).max(1);
    let text = format!(
        r#"
seeds = {{ start = 0, count = {seeds} }}
[random]
person_offset_m = [0.05, 0.05]
meeting_point_offset_m = 0.03
[[cells]]
name = "none"
[[cells]]
name = "blind_b"
[cells.faults.sensor_b]
blind = true
[[cells]]
name = "outage_a"
[cells.faults.sensor_a]
outages = [{{ start_s = 0.8, duration_s = 0.6 }}]
[[cells]]
name = "outliers_noise_a"
[cells.faults.sensor_a]
outlier_probability = 0.05
outlier_magnitude_m = 0.3
extra_noise_sigma_m = 0.01
[[cells]]
name = "calibration_error_b"
[cells.faults.sensor_b]
calibration_error = {{ translation_m = [0.03, 0.0, 0.0], rotation_deg = [0.0, 2.0, 0.0] }}
"#
    );
    CampaignSpec::from_toml_str(&text, "benches/campaign.rs").expect("bench spec")
}

fn bench(c: &mut Criterion) {
    let n: usize = std::env::var("CAMPAIGN_CASES")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(200);
    let spec = spec(n);
    let campaign = Campaign::new(spec.clone(), None).expect("campaign");
    let cases = campaign.cases();
    eprintln!(
        "campaign: {cases} cases on {} threads",
        rayon::current_num_threads()
    );
    let mut g = c.benchmark_group("campaign");
    g.sample_size(10);
    g.sampling_mode(SamplingMode::Flat);
    g.bench_function("Campaign::new (prepare once)", |b| {
        b.iter(|| Campaign::new(spec.clone(), None).expect("campaign"))
    });
    g.bench_function(format!("run {cases} cases (rows only)"), |b| {
        b.iter(|| campaign.run(None, &|| {}).expect("run"))
    });
    g.bench_function(
        format!("whole sweep of {cases} cases (new + run + csv)"),
        |b| {
            b.iter(|| {
                let c = Campaign::new(spec.clone(), None).expect("campaign");
                let rows = c.run(None, &|| {}).expect("run");
                (
                    handover_sim::runs_csv(&rows),
                    handover_sim::campaign_summary(&rows),
                )
            })
        },
    );
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
