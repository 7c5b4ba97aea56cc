//! Jacobians against finite differences of the forward kinematics at 1,000 seeded random
//! configurations within the limits, for the built-in iiwa and for the synthetic URDF
//! fixture (revolute, continuous, prismatic and fixed joints; rpy origins; oblique axes).
//!
//! - Tip: linear rows against central differences of the tip position; angular rows against
//!   `log(R(q + h e_j) R(q − h e_j)ᵀ) / 2h` (the central form of `log(R(q + h e_j) R(q)ᵀ)/h`).
//! - Points: a random point fixed on a random frame `k < n` (base included), through
//!   [`jacobian_at_point`] (6 rows, the angular ones being frame k's) and [`point_jacobian`].

use handover_core::{Point3, Pose};
use handover_robot::{
    ArmData, ArmModel, forward_kinematics, jacobian_at_point, jacobian_at_tip, point_jacobian,
};
use nalgebra::{Matrix6xX, UnitQuaternion, Vector3};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use std::path::PathBuf;

const CONFIGURATIONS: usize = 1000;
/// Step of the central differences (rad or m).
const H: f64 = 1e-6;
/// Central differences with h = 1e-6 on O(1 m) arms: truncation ~h² = 1e-12, rounding
/// ~ε/h = 2e-10; 1e-8 leaves a safety factor of 50.
const FD_TOL: f64 = 1e-8;

fn fixture() -> ArmModel {
    let path = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("tests/fixtures/branchy_arm.urdf");
    ArmModel::from_urdf_file(path, None, Some("flange")).unwrap()
}

/// Uniform within the limits; continuous joints in [−π, π].
fn random_q(model: &ArmModel, rng: &mut ChaCha8Rng) -> Vec<f64> {
    model
        .joints
        .iter()
        .map(|j| {
            let lo = j.limits.lower.max(-std::f64::consts::PI);
            let hi = j.limits.upper.min(std::f64::consts::PI);
            rng.random_range(lo..=hi)
        })
        .collect()
}

/// `base_from_frame(k)` at `q` (0 = base, n + 1 = tip).
fn frame_at(model: &ArmModel, data: &mut ArmData, q: &[f64], k: usize) -> Pose {
    forward_kinematics(model, data, q);
    if k == model.dof() + 1 {
        data.base_from_tip
    } else {
        data.base_from_frame(k)
    }
}

/// Finite-difference 6 × n Jacobian of point `local` fixed on frame `k`.
fn fd_jacobian(model: &ArmModel, q: &[f64], k: usize, local: &Point3) -> Matrix6xX<f64> {
    let n = model.dof();
    let mut d = model.new_data();
    let mut out = Matrix6xX::zeros(n);
    let mut qp = q.to_vec();
    for j in 0..n {
        qp[j] = q[j] + H;
        let plus = frame_at(model, &mut d, &qp, k);
        qp[j] = q[j] - H;
        let minus = frame_at(model, &mut d, &qp, k);
        qp[j] = q[j];
        let v = (plus * local - minus * local) / (2.0 * H);
        let w = rotation_log(&(plus.rotation * minus.rotation.inverse())) / (2.0 * H);
        out.fixed_view_mut::<3, 1>(0, j).copy_from(&v);
        out.fixed_view_mut::<3, 1>(3, j).copy_from(&w);
    }
    out
}

/// `log(R)` as a rotation vector, from the quaternion with `atan2` (an `acos` of the trace
/// or of `w` would lose half the digits of the 2e-6 rad angles used here).
fn rotation_log(r: &UnitQuaternion<f64>) -> Vector3<f64> {
    let v = r.quaternion().vector().into_owned();
    let s = v.norm();
    if s == 0.0 {
        return Vector3::zeros();
    }
    let w = r.quaternion().w;
    v * (2.0 * s.atan2(w) / s)
}

fn assert_close(what: &str, got: &Matrix6xX<f64>, want: &Matrix6xX<f64>, q: &[f64]) {
    let err = (got - want).abs().max();
    assert!(
        err < FD_TOL,
        "{what}: max error {err:e} at q = {q:?}\n{got}\n{want}"
    );
}

fn check_tip(model: &ArmModel, seed: u64) {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut d = model.new_data();
    for _ in 0..CONFIGURATIONS {
        let q = random_q(model, &mut rng);
        forward_kinematics(model, &mut d, &q);
        let j = jacobian_at_tip(model, &mut d).clone();
        let fd = fd_jacobian(model, &q, model.dof() + 1, &Point3::origin());
        assert_close("tip", &j, &fd, &q);
    }
}

fn check_points(model: &ArmModel, seed: u64) {
    let n = model.dof();
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut d = model.new_data();
    let mut j6 = Matrix6xX::zeros(n);
    for _ in 0..CONFIGURATIONS {
        let q = random_q(model, &mut rng);
        let k = rng.random_range(0..n);
        let local = Point3::new(
            rng.random_range(-0.3..0.3),
            rng.random_range(-0.3..0.3),
            rng.random_range(-0.3..0.3),
        );
        forward_kinematics(model, &mut d, &q);
        let in_base = d.base_from_frame(k) * local;
        jacobian_at_point(model, &d, k, &in_base, &mut j6);
        let fd = fd_jacobian(model, &q, k, &local);
        assert_close(&format!("point on frame {k}"), &j6, &fd, &q);
        // Joints after frame k do not move the point.
        for c in k..n {
            assert!(j6.column(c).iter().all(|x| *x == 0.0));
        }
        let j3 = point_jacobian(model, &mut d, k, &in_base).clone();
        assert_eq!(j3, j6.fixed_rows::<3>(0).into_owned());
    }
}

#[test]
fn iiwa14_tip_jacobian_matches_finite_differences() {
    check_tip(&ArmModel::iiwa14(), 1);
}

#[test]
fn iiwa14_point_jacobians_match_finite_differences() {
    check_points(&ArmModel::iiwa14(), 2);
}

#[test]
fn urdf_fixture_tip_jacobian_matches_finite_differences() {
    let m = fixture();
    assert_eq!(m.dof(), 5);
    check_tip(&m, 3);
}

#[test]
fn urdf_fixture_point_jacobians_match_finite_differences() {
    check_points(&fixture(), 4);
}

#[test]
fn rosi_urdf_tip_jacobian_matches_finite_differences() {
    let path = PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("../../data/robots/lbr_iiwa_14_r820_rosi.urdf");
    check_tip(&ArmModel::from_urdf_file(path, None, None).unwrap(), 5);
}

#[test]
fn prismatic_column_is_the_axis_with_no_angular_part() {
    let m = fixture();
    let mut d = m.new_data();
    let q = vec![0.3, 0.1, -0.4, 0.5, 0.2];
    forward_kinematics(&m, &mut d, &q);
    let j = jacobian_at_tip(&m, &mut d).clone();
    let axis = d.axes_in_base[1];
    assert!((axis.norm() - 1.0).abs() < 1e-12);
    let lin: Vector3<f64> = j.fixed_view::<3, 1>(0, 1).into_owned();
    assert!((lin - axis).norm() < 1e-15);
    assert!(j.fixed_view::<3, 1>(3, 1).norm() == 0.0);
}
