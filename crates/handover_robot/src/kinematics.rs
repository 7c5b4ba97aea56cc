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
use nalgebra::{DVector, Matrix6, Matrix6xX, Quaternion, Translation3, UnitQuaternion, Vector6};

/// Forward kinematics of every joint frame and of the tip, for joint positions `q`
/// (rad or m, length = dof). Fills `data.base_from_joint`, `data.axes_in_base`,
/// `data.origins_in_base` and `data.base_from_tip`. Does not allocate.
///
/// For joint `i` with `X_i = parent_from_joint_i` and motion `M_i(q_i)`:
/// ```text
/// base_from_joint_i = base_from_joint_{i−1} · X_i · M_i(q_i)
/// M_i = Rot(a_i, q_i)        (revolute, a_i the unit axis in joint frame i)
/// M_i = Trans(a_i q_i)       (prismatic)
/// z_i = R(base_from_joint_{i−1} · X_i) a_i     (the axis is invariant under its motion)
/// base_from_tip = base_from_joint_n · last_from_tip
/// ```
///
/// # Performance
/// About 7 `sin_cos` and a few dozen multiplications per joint; the rotation chain is
/// carried as quaternions, joint axes equal to `+z` (every joint of the built-in iiwa) take
/// a shorter path, and no isometry is built for the joint motion itself.
///
/// # Panics
/// If `q.len() != model.dof()`, or `data` was made for a model with another number of
/// joints (programming errors, not user input: the CLI checks the joint count first).
pub fn forward_kinematics(model: &ArmModel, data: &mut ArmData, q: &[f64]) {
    assert_eq!(q.len(), model.dof(), "q has the wrong length for this arm");
    let n = model.dof();
    assert!(
        data.base_from_joint.len() == n && data.axes_in_base.len() == n,
        "data was made for another model"
    );
    let mut r_prev = UnitQuaternion::identity();
    let mut p_prev = Vector3::zeros();
    // Zipped iterators: no bounds checks in the loop.
    let outputs = data
        .base_from_joint
        .iter_mut()
        .zip(data.axes_in_base.iter_mut())
        .zip(data.origins_in_base.iter_mut());
    for ((joint, &qi), ((base_from_joint, axis_out), origin_out)) in
        model.joints.iter().zip(q).zip(outputs)
    {
        let x = &joint.parent_from_joint;
        // Pose of joint frame i at q_i = 0.
        let r0 = r_prev * x.rotation;
        let p0 = p_prev + r_prev * x.translation.vector;
        let a = joint.axis.as_ref();
        let z_axis = a.x == 0.0 && a.y == 0.0 && a.z == 1.0;
        let w = r0.quaternion();
        let axis_in_base = if z_axis {
            // Third column of the rotation matrix of r0.
            let (qw, qx, qy, qz) = (w.w, w.i, w.j, w.k);
            Vector3::new(
                2.0 * (qx * qz + qw * qy),
                2.0 * (qy * qz - qw * qx),
                1.0 - 2.0 * (qx * qx + qy * qy),
            )
        } else {
            r0 * a
        };
        let (r, p) = match joint.kind {
            JointKind::Revolute => {
                let (s, c) = (0.5 * qi).sin_cos();
                let rq = if z_axis {
                    // w ⊗ (c, 0, 0, s)
                    Quaternion::new(
                        w.w * c - w.k * s,
                        w.i * c + w.j * s,
                        w.j * c - w.i * s,
                        w.k * c + w.w * s,
                    )
                } else {
                    w * Quaternion::from_parts(c, a * s)
                };
                (UnitQuaternion::new_unchecked(rq), p0)
            }
            JointKind::Prismatic => (r0, p0 + axis_in_base * qi),
        };
        *axis_out = axis_in_base;
        *origin_out = Point3::from(p);
        *base_from_joint = Pose::from_parts(Translation3::from(p), r);
        r_prev = r;
        p_prev = p;
    }
    let t = &model.last_from_tip;
    data.base_from_tip = Pose::from_parts(
        Translation3::from(p_prev + r_prev * t.translation.vector),
        r_prev * t.rotation,
    );
}

/// Geometric Jacobian of the tip (6 × n, `[linear; angular]`, origin at the tip, base axes),
/// written into `data.jacobian_tip` and returned:
/// ```text
/// J_i = [z_i × (p_tip − o_i); z_i]   (revolute)      J_i = [z_i; 0]   (prismatic)
/// ```
/// so that `[v_tip; ω] = J q̇` (m/s, rad/s). Does not allocate.
///
/// # Preconditions
/// Call [`forward_kinematics`] first; the Jacobian is the one at that configuration.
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
/// `frame` (0 = base, i = joint frame i), written into `out`: column `i ≤ frame` is
/// `[z_i × (p − o_i); z_i]` (revolute) or `[z_i; 0]` (prismatic); columns of joints after
/// `frame` are zero, as they do not move the point. The angular rows are frame `frame`'s
/// angular velocity. Used for points on the arm's capsules (collision avoidance). Does not
/// allocate.
///
/// # Preconditions
/// Call [`forward_kinematics`] first; `point_in_base` is in base coordinates at that
/// configuration (e.g. `data.base_from_frame(frame) * point_in_frame`).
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
/// `data.jacobian_point` (the scratch buffer) and returned: the linear rows of
/// [`jacobian_at_point`], `v_p = J q̇` (m/s). Does not allocate.
///
/// # Preconditions
/// Call [`forward_kinematics`] first.
///
/// # Panics
/// If `frame > dof`.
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
    // Column-major storage: column j is out[6j..6j+6].
    let columns = out.as_mut_slice().chunks_exact_mut(6);
    for (((col, joint), z), o) in columns.zip(&model.joints).zip(axes).zip(origins).take(upto) {
        match joint.kind {
            JointKind::Revolute => {
                let v = z.cross(&(p - o));
                col.copy_from_slice(&[v.x, v.y, v.z, z.x, z.y, z.z]);
            }
            JointKind::Prismatic => col.copy_from_slice(&[z.x, z.y, z.z, 0.0, 0.0, 0.0]),
        }
    }
}

/// Updates `data.capsules_in_base` from the frames of the last [`forward_kinematics`]:
/// capsule `k` of the model, attached to frame `f`, becomes
/// `(base_from_frame(f) · a, base_from_frame(f) · b, r)`. Does not allocate.
pub fn update_capsules(model: &ArmModel, data: &mut ArmData) {
    for (k, c) in model.capsules.iter().enumerate() {
        let base_from_frame = data.base_from_frame(c.frame);
        let cap = &mut data.capsules_in_base[k];
        cap.segment.a = base_from_frame * c.a;
        cap.segment.b = base_from_frame * c.b;
        cap.radius_m = c.radius_m;
    }
}

/// Pose error of `base_from_actual` relative to `base_from_desired`, as a 6-vector
/// `[e_p; e_o]` in base axes (m, dimensionless):
/// ```text
/// e_p = p_d − p_a
/// e_o = η_a ε_d − η_d ε_a − ε_d × ε_a      (Siciliano et al. 2009, eq. 3.91)
/// ```
/// with `Q = {η, ε}` the unit quaternions of the two rotations, `Q_d` flipped first when
/// `Q_a · Q_d < 0` so the shorter way round is taken (Antonelli's `QuatError.m` sign fix).
/// `e_o` is the vector part of `Q_d Q_a⁻¹`, i.e. `sin(θ/2) n` for a rotation by `θ` about
/// the unit axis `n` (in base axes) taking the actual to the desired orientation; for small
/// errors `e_o ≈ θ n / 2`. Feeding `K [e_p; e_o]` to [`damped_least_squares`] gives the
/// paper's resolved-rate law `q̇ = J⁺ C e` (§3.1, C = 10).
pub fn pose_error(base_from_actual: &Pose, base_from_desired: &Pose) -> Vector6<f64> {
    let e_p = base_from_desired.translation.vector - base_from_actual.translation.vector;
    let qa = base_from_actual.rotation.quaternion();
    let mut qd = *base_from_desired.rotation.quaternion();
    if qa.coords.dot(&qd.coords) < 0.0 {
        qd = -qd;
    }
    let (eta_a, eps_a) = (qa.w, qa.vector());
    let (eta_d, eps_d) = (qd.w, qd.vector());
    let e_o = eps_d * eta_a - eps_a * eta_d - eps_d.cross(&eps_a);
    Vector6::new(e_p.x, e_p.y, e_p.z, e_o.x, e_o.y, e_o.z)
}

/// Damping `λ` of the least-squares inverse used by default: 0.05 (in the Jacobian's
/// units: m for the linear rows, 1 for the angular ones).
///
/// Why 0.05: each singular value `σ` of `J` is inverted as `σ / (σ² + λ²)`, at most
/// `1 / (2λ)`, so near a singularity `‖q̇‖ ≤ ‖v‖ / (2λ) = 10 ‖v‖`; away from singularities the
/// change is small (at the paper's q0 the damped and undamped reference solutions of
/// `data/anchors/README.md` differ by at most 4 %). The paper inverts `J` without damping.
/// A smaller `λ` tracks more exactly away from singularities but bounds less near them
/// (`λ = 0.01` allows `50 ‖v‖`); 0.05 is also the value of the damped reference vector of
/// `data/anchors/README.md` that the tests reproduce.
pub const DEFAULT_DAMPING: f64 = 0.05;

/// Damped least-squares inverse: `q̇ = Jᵀ (J Jᵀ + λ² I₆)⁻¹ v` (Nakamura & Hanafusa 1986;
/// Wampler 1986). With `λ = 0` it is the Moore–Penrose solution `J⁺ v` of a full-row-rank
/// `J`. Writes into `qd_out` (length n) without allocating.
///
/// Solved by a 6 × 6 Cholesky factorisation of `J Jᵀ + λ² I₆` (never an n × n system).
/// Returns `false` (leaving `qd_out` zero) only if that matrix is not positive definite:
/// for `λ > 0` and finite inputs this cannot happen; with `λ = 0` it happens at a
/// singularity. See [`DEFAULT_DAMPING`].
///
/// # Panics
/// If `qd_out.len() != jacobian.ncols()`.
pub fn damped_least_squares(
    jacobian: &Matrix6xX<f64>,
    twist: &Vector6<f64>,
    damping: f64,
    qd_out: &mut DVector<f64>,
) -> bool {
    let mut gram = jacobian_gram(jacobian);
    for i in 0..6 {
        gram[(i, i)] += damping * damping;
    }
    qd_out.fill(0.0);
    let Some(chol) = gram.cholesky() else {
        return false;
    };
    let y = chol.solve(twist);
    jacobian.tr_mul_to(&y, qd_out);
    true
}

/// The Gram matrix of the Jacobian's rows, `J Jᵀ = Σ_i J_i J_iᵀ` (6 × 6, sum of the columns' outer products) without allocating.
pub fn jacobian_gram(jacobian: &Matrix6xX<f64>) -> Matrix6<f64> {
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
    jacobian_gram(jacobian)
        .symmetric_eigenvalues()
        .min()
        .max(0.0)
        .sqrt()
}
