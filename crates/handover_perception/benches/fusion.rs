//! Fusing one frame of two 25-joint skeletons (`DuplexFusion::update`), and one virtual
//! Kinect observation. Target: ≤ 10 µs per fused frame (the paper's duplex step: 5 ms).

use std::hint::black_box;

use criterion::{Criterion, criterion_group, criterion_main};
use handover_perception::*;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

fn bench(c: &mut Criterion) {
    let reach = SyntheticReach::new(&SyntheticReachConfig::default()).expect("default reach");
    let layout = SensorLayout::default();
    let [a, b] = layout.sensors().expect("default layout");
    let mut rng = ChaCha8Rng::seed_from_u64(0);
    // Views of 60 frames, brought to the world; the fusion is initialised on the first 30.
    let mut views = Vec::new();
    for k in 0..60u64 {
        let truth = reach.skeleton_at(TimeNs::of_tick(k, 30.0).as_secs_f64());
        let (Some(va), Some(vb)) = (
            a.observe(&truth, &[], &mut rng),
            b.observe(&truth, &[], &mut rng),
        ) else {
            continue;
        };
        views.push((
            view_in_world(&va, &a.world_from_sensor),
            view_in_world(&vb, &b.world_from_sensor),
        ));
    }
    for (name, iterations) in [
        ("fusion_update_1_iteration", 1usize),
        ("fusion_update_10_iterations", 10),
    ] {
        let mut fusion = DuplexFusion::new(FusionConfig {
            iterations,
            ..Default::default()
        })
        .expect("config");
        for (va, vb) in &views[..30] {
            fusion.update(Some(va), Some(vb), va.time);
        }
        let mut k = 30usize;
        c.bench_function(name, |bch| {
            bch.iter(|| {
                let (va, vb) = &views[30 + k % (views.len() - 30)];
                k += 1;
                black_box(fusion.update(Some(black_box(va)), Some(black_box(vb)), va.time))
            })
        });
    }
    let truth = reach.skeleton_at(1.0);
    c.bench_function("virtual_kinect_observe", |bch| {
        bch.iter(|| black_box(a.observe(black_box(&truth), &[], &mut rng)))
    });
}

criterion_group!(benches, bench);
criterion_main!(benches);
