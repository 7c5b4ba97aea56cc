//! Accuracy of `calibrate_sensor` on synthetic Kinect v2 clouds (issue 5, "Must show").
//!
//! Sensors are placed 1.5–2.5 m from the markers' centroid at random azimuths (all around the
//! jig), elevations 25–60°, with the optical axis aimed within ±8 cm of the centroid and a
//! random roll of ±10°. Noise is the full model of `render` (Fankhauser axial noise with the
//! incidence term, 1.6 px lateral jitter). The workspace error is the largest displacement the
//! estimated `world_from_sensor` gives any point within 0.5 m of a marker, computed exactly by
//! [`max_displacement_near`] (checked against sampling in the crate's unit tests).

use std::f64::consts::PI;

use handover_calib::{
    CalibParams, MarkerLayout, RenderParams, calibrate_sensor, look_at, max_displacement_near,
    render_marker_cloud,
};
use handover_core::{Point3, Pose, UnitQuaternion, Vector3};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

fn centroid(layout: &MarkerLayout) -> Point3 {
    let c = layout.centers_in_world();
    Point3::from((c[0].coords + c[1].coords + c[2].coords) / 3.0)
}

/// A random sensor pose at `distance_m` from the jig (see the module docs).
fn random_pose(layout: &MarkerLayout, distance_m: f64, rng: &mut ChaCha8Rng) -> Pose {
    let c = centroid(layout);
    let azimuth = rng.random_range(0.0..2.0 * PI);
    let elevation = rng.random_range(25f64.to_radians()..60f64.to_radians());
    let eye = c + Vector3::new(
        elevation.cos() * azimuth.cos(),
        elevation.cos() * azimuth.sin(),
        elevation.sin(),
    ) * distance_m;
    let target = c + Vector3::new(
        rng.random_range(-0.08..0.08),
        rng.random_range(-0.08..0.08),
        0.0,
    );
    let base = look_at(&eye, &target, &Vector3::z()).unwrap();
    let roll = UnitQuaternion::from_axis_angle(
        &Vector3::z_axis(),
        rng.random_range(-10f64..10.0).to_radians(),
    );
    Pose::from_parts(base.translation, base.rotation * roll)
}

/// (workspace error in m, rotation error in deg).
fn errors(layout: &MarkerLayout, truth: &Pose, estimate: &Pose) -> (f64, f64) {
    let delta = estimate * truth.inverse();
    (
        max_displacement_near(&delta, &layout.centers_in_world(), 0.5),
        delta.rotation.angle().to_degrees(),
    )
}

/// One calibration: (workspace error m, rotation error deg, the report's own p95 m).
fn try_run(distance_m: f64, frames: usize, seed: u64) -> Result<(f64, f64, f64), String> {
    let layout = MarkerLayout::default();
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let truth = random_pose(&layout, distance_m, &mut rng);
    let params = RenderParams::default();
    let clouds: Vec<_> = (0..frames)
        .map(|_| render_marker_cloud(&layout, &truth, &params, &mut rng))
        .collect();
    let calib = calibrate_sensor(&layout, &clouds, &CalibParams::default())
        .map_err(|e| format!("seed {seed}, {distance_m} m, {frames} frames: {e}"))?;
    let (e, a) = errors(&layout, &truth, &calib.world_from_sensor);
    Ok((e, a, calib.report.workspace_error_p95_m))
}

fn run(distance_m: f64, frames: usize, seed: u64) -> (f64, f64, f64) {
    try_run(distance_m, frames, seed).unwrap_or_else(|e| panic!("{e}"))
}

/// One frame, 1.5–2.5 m (15 seeded poses, 1.5 + k/14 m): every pose calibrates, within
/// 10 mm / 1°; and the report's uncertainty is honest: its 95th percentile of the workspace
/// error is exceeded by the true error in at most 2 of the 15 poses.
#[test]
fn one_frame_within_10_mm_and_1_deg_from_1_5_to_2_5_m() {
    let mut beyond_own_p95 = 0;
    for k in 0..15u32 {
        let distance = 1.5 + f64::from(k) / 14.0;
        let (e, a, p95) =
            try_run(distance, 1, 100 + u64::from(k)).unwrap_or_else(|e| panic!("{e}"));
        assert!(
            e < 0.010 && a < 1.0,
            "pose {k} at {distance:.2} m: {:.2} mm, {a:.3} deg",
            e * 1e3
        );
        if e > p95 {
            beyond_own_p95 += 1;
        }
    }
    assert!(
        beyond_own_p95 <= 2,
        "{beyond_own_p95} of 15 beyond the reported p95"
    );
}

/// 30 frames at 1.5, 2.0 and 2.5 m: within 3 mm / 0.3°.
#[test]
fn thirty_frames_within_3_mm_and_0_3_deg() {
    for (seed, distance) in [(200, 1.5), (201, 2.0), (202, 2.5)] {
        let (e, a, _) = run(distance, 30, seed);
        assert!(
            e < 0.003 && a < 0.3,
            "seed {seed} at {distance} m: {:.2} mm, {a:.3} deg",
            e * 1e3
        );
    }
}

/// The table in BENCHMARKS.md: `cargo test -p handover_calib --release --test accuracy -- --ignored --nocapture`.
#[test]
#[ignore = "slow; prints the accuracy table for BENCHMARKS.md"]
fn accuracy_table() {
    println!(
        "| distance (m) | frames | calibrated / poses | workspace error mean / max (mm) | rotation error mean / max (deg) | within 10 mm & 1° | within 3 mm & 0.3° | error above own p95 |"
    );
    println!("|---|---|---|---|---|---|---|---|");
    for distance in [1.5, 2.0, 2.5] {
        for frames in [1usize, 5, 30] {
            let poses = 30u64;
            let mut e_all = Vec::new();
            let mut a_all = Vec::new();
            let mut refused = Vec::new();
            let mut above_p95 = 0;
            for k in 0..poses {
                match try_run(distance, frames, 1000 + k) {
                    Ok((e, a, p95)) => {
                        if e > p95 {
                            above_p95 += 1;
                        }
                        e_all.push(e * 1e3);
                        a_all.push(a);
                    }
                    Err(e) => refused.push(e),
                }
            }
            for e in &refused {
                eprintln!("refused: {e}");
            }
            let within = |mm: f64, deg: f64| {
                e_all
                    .iter()
                    .zip(&a_all)
                    .filter(|(e, a)| **e < mm && **a < deg)
                    .count()
            };
            let (good, tight) = (within(10.0, 1.0), within(3.0, 0.3));
            let mean = |v: &[f64]| v.iter().sum::<f64>() / v.len() as f64;
            let max = |v: &[f64]| v.iter().copied().fold(0.0, f64::max);
            println!(
                "| {distance} | {frames} | {} / {poses} | {:.2} / {:.2} | {:.3} / {:.3} | {good} | {tight} | {above_p95} |",
                e_all.len(),
                mean(&e_all),
                max(&e_all),
                mean(&a_all),
                max(&a_all)
            );
        }
    }
}
