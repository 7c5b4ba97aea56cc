//! The fused joints' uncertainty is calibrated: on every embedded recording, placed in the
//! workspace and seen by the two virtual Kinects of `SensorLayout::narrow` (the layout of
//! the BENCHMARKS.md table, looking at the placed person) over several seeds, the true joint lies
//! within 2σ of the fused one in at least 95 % of frames, for the hands, wrists, elbows and
//! shoulders (the joints a safety decision reads). Table in BENCHMARKS.md
//! (`cargo test -p handover_perception --release --test uncertainty -- --ignored --nocapture`).

use handover_core::{BodyJoint, FusionStatus};
use handover_perception::*;

mod common;
use common::{RECORDINGS, twin};

/// Coverage counts of one recording and seed: (inside 2σ, frames) per joint group, the
/// single-sensor frames, and the σ and error sums for the mean ratio.
#[derive(Debug, Default, Clone, Copy)]
struct Coverage {
    inside: [usize; 4],
    total: [usize; 4],
    single_inside: usize,
    single_total: usize,
    sigma_sum: f64,
    error_sum: f64,
}

impl Coverage {
    fn add(&mut self, o: &Coverage) {
        for g in 0..4 {
            self.inside[g] += o.inside[g];
            self.total[g] += o.total[g];
        }
        self.single_inside += o.single_inside;
        self.single_total += o.single_total;
        self.sigma_sum += o.sigma_sum;
        self.error_sum += o.error_sum;
    }
    fn share(&self, g: usize) -> f64 {
        self.inside[g] as f64 / self.total[g].max(1) as f64
    }
}

const GROUPS: [&str; 4] = ["hands", "wrists", "elbows", "shoulders"];

fn group(j: BodyJoint) -> usize {
    use BodyJoint::*;
    match j {
        HandLeft | HandRight => 0,
        WristLeft | WristRight => 1,
        ElbowLeft | ElbowRight => 2,
        _ => 3,
    }
}

fn coverage(file: &str, layout: &SensorLayout, seed: u64) -> Coverage {
    let run = twin(file, layout, seed);
    let mut c = Coverage::default();
    for f in &run.fused {
        if f.status == FusionStatus::Stale {
            continue;
        }
        let i = run
            .truth
            .frames
            .partition_point(|t| t.time < f.skeleton.time);
        let Some(truth) = run
            .truth
            .frames
            .get(i)
            .filter(|t| t.time == f.skeleton.time)
        else {
            continue;
        };
        for j in SAFETY_JOINTS {
            let (Some(pt), Some(pf)) = (truth.usable(j), f.skeleton.usable(j)) else {
                continue;
            };
            let e = (pf - pt).norm();
            let s = f.sigma_m[j.index()];
            let ok = e <= 2.0 * s;
            let g = group(j);
            c.total[g] += 1;
            c.inside[g] += usize::from(ok);
            if f.status != FusionStatus::Both {
                c.single_total += 1;
                c.single_inside += usize::from(ok);
            }
            c.sigma_sum += s;
            c.error_sum += e;
        }
    }
    c
}

const SEEDS: [u64; 4] = [1, 2, 3, 4];

#[test]
fn the_true_joint_lies_within_two_sigma_in_95_percent_of_frames() {
    let layout = SensorLayout::narrow();
    let mut all = Coverage::default();
    for f in RECORDINGS {
        let mut rec = Coverage::default();
        for seed in SEEDS {
            rec.add(&coverage(f, &layout, seed));
        }
        // Every recording on its own, every group with data.
        for (g, name) in GROUPS.iter().enumerate() {
            if rec.total[g] > 0 {
                assert!(
                    rec.share(g) >= 0.95,
                    "{f}: {name} inside 2σ in {:.3} of {} frames",
                    rec.share(g),
                    rec.total[g]
                );
            }
        }
        all.add(&rec);
    }
    // Not vacuous: σ is not a blanket. Its mean stays within a few times the mean error.
    let ratio = all.sigma_sum / all.error_sum;
    assert!(ratio < 2.0, "σ is {ratio:.2} × the error on average");
    assert!(all.single_total > 100, "single-sensor frames were scored");
    assert!(all.single_inside as f64 / all.single_total as f64 >= 0.95);
}

#[test]
#[ignore = "table generator for BENCHMARKS.md"]
fn coverage_table() {
    let layout = SensorLayout::narrow();
    println!(
        "| recording | hands | wrists | elbows | shoulders | single-sensor | mean σ / mean error |"
    );
    println!("|---|---|---|---|---|---|---|");
    let mut all = Coverage::default();
    for f in RECORDINGS {
        let mut rec = Coverage::default();
        for seed in SEEDS {
            rec.add(&coverage(f, &layout, seed));
        }
        let cell = |g: usize| {
            if rec.total[g] == 0 {
                "—".to_string()
            } else {
                format!("{:.3} ({})", rec.share(g), rec.total[g])
            }
        };
        println!(
            "| {f} | {} | {} | {} | {} | {:.3} ({}) | {:.2} |",
            cell(0),
            cell(1),
            cell(2),
            cell(3),
            rec.single_inside as f64 / rec.single_total.max(1) as f64,
            rec.single_total,
            rec.sigma_sum / rec.error_sum
        );
        all.add(&rec);
    }
    println!(
        "| all | {:.3} | {:.3} | {:.3} | {:.3} | {:.3} | {:.2} |",
        all.share(0),
        all.share(1),
        all.share(2),
        all.share(3),
        all.single_inside as f64 / all.single_total.max(1) as f64,
        all.sigma_sum / all.error_sum
    );
}
