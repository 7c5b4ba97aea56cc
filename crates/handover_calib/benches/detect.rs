//! Detection on one full 512 × 424 Kinect v2 frame (seeded), and a one-frame calibration.
//!
//! Run: `cargo bench -p handover_calib --bench detect`.

use criterion::{Criterion, criterion_group, criterion_main};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

use handover_calib::{
    CalibParams, DetectionParams, MarkerLayout, RenderParams, calibrate_sensor,
    detect_marker_candidates, look_at, render_marker_cloud,
};
use handover_core::{Point3, Vector3};

fn bench_detect(c: &mut Criterion) {
    let layout = MarkerLayout::default();
    let world_from_sensor = look_at(
        &Point3::new(-1.2, 0.9, 1.3),
        &Point3::new(0.45, -0.1, 0.1),
        &Vector3::z(),
    )
    .expect("valid look-at");
    let cloud = render_marker_cloud(
        &layout,
        &world_from_sensor,
        &RenderParams::default(),
        &mut ChaCha8Rng::seed_from_u64(42),
    );
    let params = DetectionParams::default();
    let found = detect_marker_candidates(&cloud, layout.marker_radius_m, &params).expect("detects");
    assert_eq!(
        found.candidates.len(),
        3,
        "bench scene must show the three markers"
    );
    eprintln!("cloud: {} points", cloud.len());
    c.bench_function("detect_marker_candidates (512x424, 2.2 m)", |b| {
        b.iter(|| {
            detect_marker_candidates(
                std::hint::black_box(&cloud),
                layout.marker_radius_m,
                &params,
            )
        })
    });
    // With the cone height as the center-height prior only.
    let with_prior = DetectionParams {
        center_height_m: Some(layout.cone.height_m),
        ..DetectionParams::default()
    };
    c.bench_function(
        "detect_marker_candidates with height prior (512x424, 2.2 m)",
        |b| {
            b.iter(|| {
                detect_marker_candidates(
                    std::hint::black_box(&cloud),
                    layout.marker_radius_m,
                    &with_prior,
                )
            })
        },
    );
    // As `calibrate_sensor` runs it: the height prior and the cone geometry (cone points and the
    // whole-marker refit of every candidate).
    let with_cone = DetectionParams {
        center_height_m: Some(layout.cone.height_m),
        cone_base_radius_m: Some(layout.cone.base_radius_m),
        ..DetectionParams::default()
    };
    c.bench_function(
        "detect_marker_candidates with height prior and cone (512x424, 2.2 m)",
        |b| {
            b.iter(|| {
                detect_marker_candidates(
                    std::hint::black_box(&cloud),
                    layout.marker_radius_m,
                    &with_cone,
                )
            })
        },
    );
    let calib_params = CalibParams::default();
    let clouds = [cloud.clone()];
    c.bench_function("calibrate_sensor (1 frame, 200 MC draws)", |b| {
        b.iter(|| calibrate_sensor(&layout, std::hint::black_box(&clouds), &calib_params))
    });
    c.bench_function("render_marker_cloud (512x424)", |b| {
        let mut rng = ChaCha8Rng::seed_from_u64(1);
        let params = RenderParams::default();
        b.iter(|| render_marker_cloud(&layout, &world_from_sensor, &params, &mut rng))
    });
}

criterion_group!(benches, bench_detect);
criterion_main!(benches);
