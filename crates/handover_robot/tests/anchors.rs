//! Reproduces every case of `data/anchors/*.json` (computed with Pinocchio 4.1; Drake and
//! the Robotics Toolbox agree to 2e-16) to 1e-9, with the built-in model and with both
//! URDFs loaded from `data/robots/`, and the resolved-rate reference vectors of
//! `data/anchors/README.md` to their printed precision.

use handover_robot::{
    ArmModel, PAPER_Q0_RAD, damped_least_squares, forward_kinematics, jacobian_at_tip,
};
use nalgebra::{DVector, Vector6};
use serde_json::Value;
use std::path::PathBuf;

/// The anchors are double-precision results of the same formulas; 1e-9 leaves room only
/// for rounding of trigonometric functions and of the printed rpy values.
const ANCHOR_TOL: f64 = 1e-9;

fn data(rel: &str) -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("../../data")
        .join(rel)
}

fn anchor(name: &str) -> Value {
    let text = std::fs::read_to_string(data(&format!("anchors/{name}"))).unwrap();
    serde_json::from_str(&text).unwrap()
}

fn floats(v: &Value) -> Vec<f64> {
    v.as_array()
        .unwrap()
        .iter()
        .map(|x| x.as_f64().unwrap())
        .collect()
}

fn check_close(what: &str, got: &[f64], want: &[f64], tol: f64) {
    assert_eq!(got.len(), want.len(), "{what}: length");
    for (i, (g, w)) in got.iter().zip(want).enumerate() {
        assert!((g - w).abs() <= tol, "{what}[{i}]: got {g}, want {w}");
    }
}

/// Checks names, limits and every case of anchor file `file` against `model`.
fn check_model_against(model: &ArmModel, file: &str) {
    let a = anchor(file);
    assert_eq!(model.tip_frame, a["tip_frame"].as_str().unwrap());
    let names: Vec<&str> = a["joint_names"]
        .as_array()
        .unwrap()
        .iter()
        .map(|v| v.as_str().unwrap())
        .collect();
    let ours: Vec<&str> = model.joints.iter().map(|j| j.name.as_str()).collect();
    assert_eq!(ours, names);
    // Limits: the built-in model derives them from degrees, the anchors print 12 digits.
    let lower: Vec<f64> = model.lower_limits().collect();
    let upper: Vec<f64> = model.upper_limits().collect();
    let vel: Vec<f64> = model
        .joints
        .iter()
        .map(|j| j.limits.velocity.unwrap())
        .collect();
    check_close("lower", &lower, &floats(&a["lower_limit_rad"]), 1e-9);
    check_close("upper", &upper, &floats(&a["upper_limit_rad"]), 1e-9);
    check_close("velocity", &vel, &floats(&a["velocity_limit_rad_s"]), 1e-9);

    let mut d = model.new_data();
    let cases = a["cases"].as_array().unwrap();
    assert_eq!(cases.len(), 3);
    for (c, case) in cases.iter().enumerate() {
        let q = floats(&case["q_rad"]);
        forward_kinematics(model, &mut d, &q);
        let p = d.base_from_tip.translation.vector;
        check_close(
            &format!("{file} case {c} position"),
            &[p.x, p.y, p.z],
            &floats(&case["tip_position_m"]),
            ANCHOR_TOL,
        );
        let r = d.base_from_tip.rotation.to_rotation_matrix();
        let rm = r.matrix();
        let row_major: Vec<f64> = (0..3)
            .flat_map(|i| (0..3).map(move |j| rm[(i, j)]))
            .collect();
        check_close(
            &format!("{file} case {c} rotation"),
            &row_major,
            &floats(&case["tip_rotation_rowmajor"]),
            ANCHOR_TOL,
        );
        let j = jacobian_at_tip(model, &mut d);
        let rows = case["jacobian_rows_linear_then_angular"]
            .as_array()
            .unwrap();
        assert_eq!(rows.len(), 6);
        for (i, row) in rows.iter().enumerate() {
            let ours: Vec<f64> = (0..model.dof()).map(|k| j[(i, k)]).collect();
            check_close(
                &format!("{file} case {c} jacobian row {i}"),
                &ours,
                &floats(row),
                ANCHOR_TOL,
            );
        }
    }
}

#[test]
fn built_in_iiwa14_matches_drake_flange_anchor() {
    check_model_against(&ArmModel::iiwa14(), "iiwa14_drake_flange.json");
}

#[test]
fn drake_urdf_at_flange_matches_drake_flange_anchor() {
    let path = data("robots/iiwa14_drake.urdf");
    let m = ArmModel::from_urdf_file(&path, None, Some("iiwa_link_ee_kuka")).unwrap();
    assert_eq!(m.base_frame, "base");
    check_model_against(&m, "iiwa14_drake_flange.json");
    // Drake's measured accelerations come through its `drake:acceleration` attribute.
    let acc: Vec<f64> = m
        .joints
        .iter()
        .map(|j| j.limits.acceleration.unwrap())
        .collect();
    assert_eq!(
        acc,
        handover_robot::IIWA14_ACCELERATION_LIMITS_RAD_S2.to_vec()
    );
}

#[test]
fn drake_urdf_matches_built_in_model_exactly_in_structure() {
    let path = data("robots/iiwa14_drake.urdf");
    let urdf =
        ArmModel::from_urdf_file(&path, Some("iiwa_link_0"), Some("iiwa_link_ee_kuka")).unwrap();
    let built_in = ArmModel::iiwa14();
    assert_eq!(urdf.dof(), built_in.dof());
    for (a, b) in urdf.joints.iter().zip(&built_in.joints) {
        assert_eq!(a.name, b.name);
        assert_eq!(a.kind, b.kind);
        assert!((a.axis.into_inner() - b.axis.into_inner()).norm() < 1e-15);
        let dt = (a.parent_from_joint.translation.vector - b.parent_from_joint.translation.vector)
            .norm();
        let dr = a
            .parent_from_joint
            .rotation
            .angle_to(&b.parent_from_joint.rotation);
        assert!(dt < 1e-15 && dr < 1e-12, "{}: {dt} {dr}", a.name);
        assert_eq!(a.limits.acceleration, b.limits.acceleration);
    }
}

#[test]
fn rosi_urdf_at_tool0_matches_its_anchor() {
    let path = data("robots/lbr_iiwa_14_r820_rosi.urdf");
    let m = ArmModel::from_urdf_file(&path, None, Some("tool0")).unwrap();
    assert_eq!(m.base_frame, "base_link");
    check_model_against(&m, "lbr_iiwa_14_r820_rosi_tool0.json");
    // The file has no acceleration limits.
    assert!(m.joints.iter().all(|j| j.limits.acceleration.is_none()));
}

#[test]
fn rosi_urdf_default_tip_is_tool0() {
    let path = data("robots/lbr_iiwa_14_r820_rosi.urdf");
    let m = ArmModel::from_urdf_file(&path, None, None).unwrap();
    assert_eq!(m.tip_frame, "tool0");
    check_model_against(&m, "lbr_iiwa_14_r820_rosi_tool0.json");
}

#[test]
fn drake_urdf_default_tip_is_ambiguous_and_names_both_leaves() {
    let path = data("robots/iiwa14_drake.urdf");
    let err = ArmModel::from_urdf_file(&path, None, None).unwrap_err();
    let msg = err.to_string();
    let handover_robot::RobotError::AmbiguousTip {
        candidates,
        moving_joints,
        ..
    } = err
    else {
        panic!("expected AmbiguousTip, got {msg}");
    };
    assert_eq!(candidates, ["iiwa_link_ee_kuka", "iiwa_link_ee"]);
    assert_eq!(moving_joints, 7);
    assert!(
        msg.contains("iiwa_link_ee_kuka") && msg.contains("iiwa_link_ee"),
        "{msg}"
    );
}

/// `data/anchors/README.md`: resolved-rate reference at q0, v = (0.1, 0, 0, 0, 0, 0), printed
/// to 6 decimals, so compared to 5e-7 (half a unit of the last printed digit).
const PRINTED_TOL: f64 = 5e-7 + 1e-12;

fn resolved_rate(model: &ArmModel, damping: f64) -> Vec<f64> {
    let mut d = model.new_data();
    forward_kinematics(model, &mut d, &PAPER_Q0_RAD);
    let j = jacobian_at_tip(model, &mut d).clone();
    let mut qd = DVector::zeros(7);
    let v = Vector6::new(0.1, 0.0, 0.0, 0.0, 0.0, 0.0);
    assert!(damped_least_squares(&j, &v, damping, &mut qd));
    qd.iter().copied().collect()
}

#[test]
fn resolved_rate_pseudo_inverse_matches_reference() {
    let want = [
        0.134059, 0.097202, -0.200254, -0.004860, 0.045456, -0.102062, -0.122855,
    ];
    check_close(
        "pinv",
        &resolved_rate(&ArmModel::iiwa14(), 0.0),
        &want,
        PRINTED_TOL,
    );
}

#[test]
fn resolved_rate_damped_matches_reference() {
    let want = [
        0.128616, 0.096572, -0.192806, -0.004144, 0.043579, -0.100453, -0.117898,
    ];
    check_close(
        "damped 0.05",
        &resolved_rate(&ArmModel::iiwa14(), 0.05),
        &want,
        PRINTED_TOL,
    );
    // The same through the URDF-loaded model.
    let path = data("robots/iiwa14_drake.urdf");
    let m = ArmModel::from_urdf_file(&path, None, Some("iiwa_link_ee_kuka")).unwrap();
    check_close(
        "damped 0.05 (URDF)",
        &resolved_rate(&m, 0.05),
        &want,
        PRINTED_TOL,
    );
}
