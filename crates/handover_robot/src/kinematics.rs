//! Forward kinematics, geometric Jacobians and the damped least-squares solve.
//!
//! # Notation
//! `z_j`: axis of joint j in base coordinates; `o_j`: origin of joint frame j; `p`: the
//! point whose velocity the Jacobian maps. For a revolute joint the column is
//! `[z_j × (p − o_j); z_j]`, for a prismatic one `[z_j; 0]` (Siciliano et al. 2009, §3.1.3).
//! Rows are `[linear; angular]`, axes of the base frame, origin at `p`.
//!
//! # Preconditions
//! The Jacobian functions read [`ArmData`] as left by the last [`forward_kinematics`] call.

use crate::model::{ArmData, ArmModel, JointKind};
use handover_core::{Point3, Pose, Vector3};
use nalgebra::{DVector, Matrix6, Matrix6xX, Translation3, UnitQuaternion, Vector6};

/// Forward kinematics of every joint frame and of the tip, for joint positions `q`
/// (rad or m, length = dof). Fills `data.base_from_joint`, `data.axes_in_base`,
/// `data.origins_in_base` and `data.base_from_tip`. Does not allocate.
///
/// # Panics
/// If `q.len() != model.dof()` (a programming error, not a user input).
pub fn forward_kinematics(model: &ArmModel, data: &mut ArmData, q: &[f64]) {
    assert_eq!(q.len(), model.dof(), "q has the wrong length for this arm");
    let mut base_from_prev = Pose::identity();
    for (i, joint) in model.joints.iter().enumerate() {
        let base_from_joint0 = base_from_prev * joint.parent_from_joint;
        let motion = match joint.kind {
            JointKind::Revolute => Pose::from_parts(
                Translation3::identity(),
                UnitQuaternion::from_axis_angle(&joint.axis, q[i]),
            ),
            JointKind::Prismatic => Pose::from_parts(
                Translation3::from(joint.axis.into_inner() * q[i]),
                UnitQuaternion::identity(),
            ),
        };
        let base_from_joint = base_from_joint0 * motion;
        // The axis is invariant under the joint's own motion.
        data.axes_in_base[i] = base_from_joint0.rotation * joint.axis.into_inner();
        data.origins_in_base[i] = Point3::from(base_from_joint.translation.vector);
        data.base_from_joint[i] = base_from_joint;
        base_from_prev = base_from_joint;
    }
    data.base_from_tip = base_from_prev * model.last_from_tip;
}

/// Geometric Jacobian of the tip (6 × n, `[linear; angular]`, origin at the tip, base axes),
/// written into `data.jacobian_tip` and returned. Needs [`forward_kinematics`] first.
pub fn jacobian_at_tip<'a>(model: &ArmModel, data: &'a mut ArmData) -> &'a Matrix6xX<f64> {
    let p = Point3::from(data.base_from_tip.translation.vector);
    let n = model.dof();
    let ArmData {
        jacobian_tip,
        axes_in_base,
        origins_in_base,
        ..
    } = data;
    fill_jacobian(model, axes_in_base, origins_in_base, &p, n, jacobian_tip);
    &data.jacobian_tip
}

/// Geometric Jacobian (6 × n) of the point `point_in_base` rigidly attached to frame
/// `frame` (0 = base, i = joint frame i), written into `out`. Columns of joints after
/// `frame` are zero: they do not move the point. Needs [`forward_kinematics`] first.
///
/// # Panics
/// If `frame > dof` or `out` is not 6 × dof.
pub fn jacobian_at_point(
    model: &ArmModel,
    data: &ArmData,
    frame: usize,
    point_in_base: &Point3,
    out: &mut Matrix6xX<f64>,
) {
    assert!(frame <= model.dof() && out.ncols() == model.dof());
    out.fill(0.0);
    fill_jacobian(
        model,
        &data.axes_in_base,
        &data.origins_in_base,
        point_in_base,
        frame,
        out,
    );
}

/// Positional (3 × n) Jacobian of `point_in_base` attached to frame `frame`, written into
/// `data.jacobian_point` (the scratch buffer) and returned. Needs [`forward_kinematics`].
pub fn point_jacobian<'a>(
    model: &ArmModel,
    data: &'a mut ArmData,
    frame: usize,
    point_in_base: &Point3,
) -> &'a nalgebra::Matrix3xX<f64> {
    assert!(frame <= model.dof());
    let ArmData {
        jacobian_point,
        axes_in_base,
        origins_in_base,
        ..
    } = data;
    jacobian_point.fill(0.0);
    for j in 0..frame {
        let z = axes_in_base[j];
        let col = match model.joints[j].kind {
            JointKind::Revolute => z.cross(&(point_in_base - origins_in_base[j])),
            JointKind::Prismatic => z,
        };
        jacobian_point.set_column(j, &col);
    }
    &data.jacobian_point
}

fn fill_jacobian(
    model: &ArmModel,
    axes: &[Vector3],
    origins: &[Point3],
    p: &Point3,
    upto: usize,
    out: &mut Matrix6xX<f64>,
) {
    for j in 0..upto {
        let z = axes[j];
        let col = match model.joints[j].kind {
            JointKind::Revolute => {
                let v = z.cross(&(p - origins[j]));
                Vector6::new(v.x, v.y, v.z, z.x, z.y, z.z)
            }
            JointKind::Prismatic => Vector6::new(z.x, z.y, z.z, 0.0, 0.0, 0.0),
        };
        out.set_column(j, &col);
    }
}

/// Updates `data.capsules_in_base` from the frames of the last [`forward_kinematics`].
pub fn update_capsules(model: &ArmModel, data: &mut ArmData) {
    for (k, c) in model.capsules.iter().enumerate() {
        let base_from_frame = data.base_from_frame(c.frame);
        let cap = &mut data.capsules_in_base[k];
        cap.segment.a = base_from_frame * c.a;
        cap.segment.b = base_from_frame * c.b;
        cap.radius_m = c.radius_m;
    }
}

/// Damping of the least-squares inverse used by default (dimensionless for the mixed
/// linear/angular rows; 0.05 is the value of the resolved-rate reference in
/// `data/anchors/README.md`). Near a singularity it bounds `‖q̇‖ ≤ ‖v‖ / (2λ)`.
pub const DEFAULT_DAMPING: f64 = 0.05;

/// Damped least-squares inverse: `q̇ = Jᵀ (J Jᵀ + λ² I₆)⁻¹ v` (Nakamura & Hanafusa 1986;
/// Wampler 1986). With `λ = 0` it is the Moore–Penrose solution `J⁺ v` of a full-row-rank
/// `J`. Writes into `qd_out` (length n) without allocating.
///
/// Returns `false` (leaving `qd_out` zero) only if `J Jᵀ + λ² I` is not positive definite,
/// which for `λ > 0` and finite inputs cannot happen.
pub fn damped_least_squares(
    jacobian: &Matrix6xX<f64>,
    twist: &Vector6<f64>,
    damping: f64,
    qd_out: &mut DVector<f64>,
) -> bool {
    let mut jjt = jjt(jacobian);
    for i in 0..6 {
        jjt[(i, i)] += damping * damping;
    }
    qd_out.fill(0.0);
    let Some(chol) = jjt.cholesky() else {
        return false;
    };
    let y = chol.solve(twist);
    jacobian.tr_mul_to(&y, qd_out);
    true
}

/// `J Jᵀ` (6 × 6) without allocating.
pub fn jjt(jacobian: &Matrix6xX<f64>) -> Matrix6<f64> {
    let mut m = Matrix6::<f64>::zeros();
    for c in 0..jacobian.ncols() {
        let col = jacobian.fixed_view::<6, 1>(0, c);
        m += col * col.transpose();
    }
    m
}

/// Smallest singular value of a 6 × n Jacobian (n ≥ 6), `sqrt(λ_min(J Jᵀ))`: zero at a
/// singularity. Costs a 6 × 6 symmetric eigen-decomposition.
pub fn smallest_singular_value(jacobian: &Matrix6xX<f64>) -> f64 {
    jjt(jacobian).symmetric_eigenvalues().min().max(0.0).sqrt()
}
