//! Property tests over seeded random inputs (proptest with a fixed seed, and ChaCha8):
//! FK gives proper rigid transforms; the URDF chain equals the product of the file's link
//! transforms; the servo never leaves the limits, whatever the command; speed scaling keeps
//! the direction; the servo converges to the command and follows the exact first-order
//! response `1 − exp(−t/τ)`.

use handover_core::Pose;
use handover_robot::{
    ArmModel, FirstOrderServo, clamp_to_position_limits, forward_kinematics, scale_to_speed_limits,
};
use nalgebra::{Isometry3, Translation3, Unit, UnitQuaternion, Vector3};
use proptest::prelude::*;
use proptest::test_runner::{Config, RngAlgorithm, TestRng, TestRunner};
use std::path::PathBuf;

fn fixture_path() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("tests/fixtures/branchy_arm.urdf")
}

fn models() -> Vec<ArmModel> {
    vec![
        ArmModel::iiwa14(),
        ArmModel::from_urdf_file(fixture_path(), None, Some("flange")).unwrap(),
        ArmModel::from_urdf_file(fixture_path(), Some("link_1"), Some("camera_optical")).unwrap(),
    ]
}

/// A deterministic runner: fixed seed, 256 cases per property.
fn runner() -> TestRunner {
    TestRunner::new_with_rng(
        Config {
            cases: 256,
            failure_persistence: None,
            ..Config::default()
        },
        TestRng::from_seed(RngAlgorithm::ChaCha, &[7; 32]),
    )
}

/// Joint positions within the limits (continuous joints within ±2π), as fractions.
fn q_from_unit(model: &ArmModel, u: &[f64]) -> Vec<f64> {
    model
        .joints
        .iter()
        .zip(u)
        .map(|(j, t)| {
            let lo = j.limits.lower.max(-2.0 * std::f64::consts::PI);
            let hi = j.limits.upper.min(2.0 * std::f64::consts::PI);
            lo + t * (hi - lo)
        })
        .collect()
}

fn assert_rigid(p: &Pose) {
    let r = p.rotation.to_rotation_matrix().into_inner();
    let e = (r.transpose() * r - nalgebra::Matrix3::identity())
        .abs()
        .max();
    assert!(e < 1e-12, "not orthonormal: {e:e}");
    assert!(
        (r.determinant() - 1.0).abs() < 1e-12,
        "det {}",
        r.determinant()
    );
    assert!(p.translation.vector.iter().all(|x| x.is_finite()));
}

#[test]
fn fk_of_random_q_is_a_proper_rigid_transform() {
    for model in models() {
        runner()
            .run(&prop::collection::vec(0.0..=1.0f64, model.dof()), |u| {
                let mut d = model.new_data();
                forward_kinematics(&model, &mut d, &q_from_unit(&model, &u));
                for p in &d.base_from_joint {
                    assert_rigid(p);
                }
                assert_rigid(&d.base_from_tip);
                for a in &d.axes_in_base {
                    prop_assert!((a.norm() - 1.0).abs() < 1e-12);
                }
                Ok(())
            })
            .unwrap();
    }
}

/// Independent chain through the file's links: parse with urdf-rs directly, walk up from the
/// tip, multiply `origin · motion` of every joint (fixed included) with nalgebra's own
/// Euler-angle constructor, and compare every joint frame and the tip.
#[test]
fn urdf_chain_equals_product_of_link_transforms() {
    // urdf-rs alone rejects the fixture's joint without a `velocity` (URDF 1.0 requires it;
    // our loader reports it instead): give it one for this independent parse.
    let text = std::fs::read_to_string(fixture_path()).unwrap().replace(
        r#"upper="1.5" effort="5"/>"#,
        r#"upper="1.5" effort="5" velocity="1"/>"#,
    );
    let robot = urdf_rs::read_from_string(&text).unwrap();
    let model = ArmModel::from_urdf_file(fixture_path(), None, Some("flange")).unwrap();
    let mut chain = Vec::new();
    let mut at = "flange".to_owned();
    while let Some(j) = robot.joints.iter().find(|j| j.child.link == at) {
        chain.push(j.clone());
        at = j.parent.link.clone();
    }
    chain.reverse();
    assert_eq!(chain.len(), 8);
    runner()
        .run(&prop::collection::vec(0.0..=1.0f64, model.dof()), |u| {
            let mut d = model.new_data();
            let q = q_from_unit(&model, &u);
            forward_kinematics(&model, &mut d, &q);
            let mut x = Isometry3::<f64>::identity();
            let mut moving = 0;
            for j in &chain {
                let o = &j.origin;
                x *= Isometry3::from_parts(
                    Translation3::new(o.xyz[0], o.xyz[1], o.xyz[2]),
                    UnitQuaternion::from_euler_angles(o.rpy[0], o.rpy[1], o.rpy[2]),
                );
                let axis = Unit::new_normalize(Vector3::from(j.axis.xyz.0));
                match j.joint_type {
                    urdf_rs::JointType::Fixed => continue,
                    urdf_rs::JointType::Prismatic => {
                        x *= Translation3::from(axis.into_inner() * q[moving]);
                    }
                    _ => x *= UnitQuaternion::from_axis_angle(&axis, q[moving]),
                }
                let ours = d.base_from_joint[moving];
                prop_assert!((ours.translation.vector - x.translation.vector).norm() < 1e-12);
                prop_assert!(ours.rotation.angle_to(&x.rotation) < 1e-7);
                moving += 1;
            }
            prop_assert_eq!(moving, model.dof());
            let tip = d.base_from_tip;
            prop_assert!((tip.translation.vector - x.translation.vector).norm() < 1e-12);
            let dr = (tip.rotation.to_rotation_matrix().into_inner()
                - x.rotation.to_rotation_matrix().into_inner())
            .abs()
            .max();
            prop_assert!(dr < 1e-12);
            Ok(())
        })
        .unwrap();
}

/// Commands: ordinary, large, absurd (±1e300, ±f64::MAX), all NaN-free.
fn command() -> impl Strategy<Value = f64> {
    prop_oneof![
        4 => -3.0..3.0f64,
        2 => -1e6..1e6f64,
        1 => prop::sample::select(vec![1e300, -1e300, f64::MAX, -f64::MAX, 0.0, -0.0]),
    ]
}

#[test]
fn servo_never_exceeds_limits_for_any_command() {
    for model in models() {
        let n = model.dof();
        let strategy = (
            prop::collection::vec(0.0..=1.0f64, n),
            prop::collection::vec(-1.0..=1.0f64, n),
            prop::collection::vec(command(), n),
            1e-4..0.2f64,
            1u32..8,
            prop::collection::vec(1e-4..0.5f64, n),
        );
        runner()
            .run(&strategy, |(u, v, cmd, dt, substeps, taus)| {
                let mut q = q_from_unit(&model, &u);
                // Start within the speed limits (unlimited joints: ±1).
                let mut qd: Vec<f64> = model
                    .joints
                    .iter()
                    .zip(&v)
                    .map(|(j, s)| s * j.limits.velocity.unwrap_or(1.0))
                    .collect();
                let servo = FirstOrderServo {
                    time_constants_s: taus,
                    substeps,
                };
                for _ in 0..5 {
                    servo.step(&model, &mut q, &mut qd, &cmd, dt);
                    for (i, j) in model.joints.iter().enumerate() {
                        prop_assert!(q[i].is_finite() && qd[i].is_finite(), "{q:?} {qd:?}");
                        prop_assert!(j.limits.contains(q[i]), "{} at {}", j.name, q[i]);
                        if let Some(vmax) = j.limits.velocity {
                            prop_assert!(qd[i].abs() <= vmax, "{}: {}", j.name, qd[i]);
                        }
                    }
                }
                Ok(())
            })
            .unwrap();
    }
}

#[test]
fn speed_scaling_keeps_direction_and_respects_limits() {
    let model = ArmModel::iiwa14();
    runner()
        .run(
            &(prop::collection::vec(-1.0..=1.0f64, 7), 1e-3..1e3f64),
            |(dir, magnitude)| {
                let original: Vec<f64> = dir.iter().map(|x| x * magnitude).collect();
                let mut qd = original.clone();
                let s = scale_to_speed_limits(&model, &mut qd);
                prop_assert!(s > 0.0 && s <= 1.0);
                let mut at_limit = false;
                for (i, j) in model.joints.iter().enumerate() {
                    let vmax = j.limits.velocity.unwrap();
                    prop_assert!(qd[i].abs() <= vmax * (1.0 + 1e-12));
                    // Same direction: every component scaled by the same s.
                    prop_assert!((qd[i] - s * original[i]).abs() <= 1e-15 * original[i].abs());
                    at_limit |= (qd[i].abs() - vmax).abs() <= 1e-12 * vmax;
                }
                prop_assert!(
                    s == 1.0 || at_limit,
                    "scaled by {s} but no joint at its limit"
                );
                Ok(())
            },
        )
        .unwrap();
}

#[test]
fn clamping_brings_positions_into_limits() {
    let model = ArmModel::iiwa14();
    let mut q = vec![10.0, -10.0, 0.0, 2.0, -3.0, 0.5, f64::MAX];
    assert!(clamp_to_position_limits(&model, &mut q));
    for (j, x) in model.joints.iter().zip(&q) {
        assert!(j.limits.contains(*x));
    }
    assert_eq!(q[2], 0.0);
    assert_eq!(q[5], 0.5);
    assert!(!clamp_to_position_limits(&model, &mut q));
}

#[test]
fn servo_with_small_time_constant_converges_to_the_command() {
    let model = ArmModel::iiwa14();
    let cmd = [0.3, -0.2, 0.25, 0.1, -0.3, 0.2, -0.1];
    for substeps in [1, 2, 5, 33] {
        let servo = FirstOrderServo {
            time_constants_s: vec![1e-4; 7],
            substeps,
        };
        let mut q = vec![0.0; 7];
        let mut qd = vec![0.0; 7];
        // 1 s at 30 Hz: the acceleration limits (≥ 8.57 rad/s²) reach 0.3 rad/s in 35 ms.
        for _ in 0..30 {
            servo.step(&model, &mut q, &mut qd, &cmd, 1.0 / 30.0);
        }
        for i in 0..7 {
            assert!(
                (qd[i] - cmd[i]).abs() < 1e-12,
                "substeps {substeps}: {qd:?}"
            );
        }
    }
}

#[test]
fn servo_follows_the_exact_first_order_response() {
    // Without acceleration or speed limits in the way, a constant command from rest gives
    // q̇(t) = q̇_cmd (1 − exp(−t/τ)) and q(t) = q̇_cmd (t − τ (1 − exp(−t/τ))) exactly at the
    // step instants for the velocity; the position is integrated with the end-of-step
    // velocity (semi-implicit Euler), so it is compared against that sum.
    let mut model = ArmModel::iiwa14();
    for j in &mut model.joints {
        j.limits.acceleration = None;
    }
    let tau = 0.05;
    let cmd = [0.5, -0.4, 0.3, 0.2, -0.1, 0.6, -0.7];
    for substeps in [1u32, 3, 10] {
        let servo = FirstOrderServo {
            time_constants_s: vec![tau; 7],
            substeps,
        };
        let dt = 1.0 / 30.0;
        let h = dt / f64::from(substeps);
        let mut q = vec![0.0; 7];
        let mut qd = vec![0.0; 7];
        let mut expected_q = [0.0; 7];
        for k in 1..=15 {
            servo.step(&model, &mut q, &mut qd, &cmd, dt);
            let t = k as f64 * dt;
            for i in 0..7 {
                let want = cmd[i] * (1.0 - (-t / tau).exp());
                assert!(
                    (qd[i] - want).abs() < 1e-12,
                    "k {k} joint {i}: {} vs {want}",
                    qd[i]
                );
            }
            // Semi-implicit Euler sum of the exact velocities at the internal steps.
            for s in 1..=substeps {
                let ts = (k - 1) as f64 * dt + f64::from(s) * h;
                for i in 0..7 {
                    expected_q[i] += h * cmd[i] * (1.0 - (-ts / tau).exp());
                }
            }
            for i in 0..7 {
                assert!((q[i] - expected_q[i]).abs() < 1e-12);
            }
        }
    }
}
