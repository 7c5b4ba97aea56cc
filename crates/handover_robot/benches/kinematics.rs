//! Criterion benchmarks of the iiwa's kinematics: FK, FK + tip Jacobian, and one damped
//! resolved-rate step (FK, pose error, Jacobian, DLS), on 256 seeded random configurations
//! built outside the timed closures. Run with
//! `cargo bench -p handover_robot --bench kinematics`; results in `BENCHMARKS.md`.

use criterion::{Criterion, criterion_group, criterion_main};
use handover_robot::{
    ArmModel, DEFAULT_DAMPING, PAPER_Q0_RAD, damped_least_squares, forward_kinematics,
    jacobian_at_tip, pose_error,
};
use nalgebra::DVector;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use std::hint::black_box;

fn configurations(model: &ArmModel, count: usize) -> Vec<[f64; 7]> {
    let mut rng = ChaCha8Rng::seed_from_u64(7);
    (0..count)
        .map(|_| {
            let mut q = [0.0; 7];
            for (x, j) in q.iter_mut().zip(&model.joints) {
                *x = rng.random_range(j.limits.lower..=j.limits.upper);
            }
            q
        })
        .collect()
}

fn bench(c: &mut Criterion) {
    let model = ArmModel::iiwa14();
    let mut data = model.new_data();
    let qs = configurations(&model, 256);
    // Target: the flange at q0 (a typical hand-over reach).
    forward_kinematics(&model, &mut data, &PAPER_Q0_RAD);
    let base_from_target = data.base_from_tip;
    let mut qd = DVector::zeros(7);

    let mut k = 0usize;
    c.bench_function("iiwa14/forward_kinematics", |b| {
        b.iter(|| {
            k = (k + 1) & 255;
            forward_kinematics(&model, &mut data, black_box(&qs[k]));
            black_box(&data.base_from_tip);
        })
    });
    c.bench_function("iiwa14/forward_kinematics+jacobian_at_tip", |b| {
        b.iter(|| {
            k = (k + 1) & 255;
            forward_kinematics(&model, &mut data, black_box(&qs[k]));
            black_box(jacobian_at_tip(&model, &mut data));
        })
    });
    c.bench_function("iiwa14/damped_resolved_rate_step", |b| {
        b.iter(|| {
            k = (k + 1) & 255;
            forward_kinematics(&model, &mut data, black_box(&qs[k]));
            // Pose error -> twist command with the paper's gain C = 10.
            let twist = pose_error(&data.base_from_tip, black_box(&base_from_target)) * 10.0;
            let j = jacobian_at_tip(&model, &mut data);
            black_box(damped_least_squares(j, &twist, DEFAULT_DAMPING, &mut qd));
            black_box(&qd);
        })
    });
}

criterion_group!(benches, bench);
criterion_main!(benches);
