//! Eq. 5: inverse kinematics by damped least squares with the null-space term,
//! saturating the joints that violate their braking bounds.

use handover_robot::jacobian_gram;
use nalgebra::{DVector, Matrix6, Matrix6xX, Vector6};

use super::joint_limits::JointSpeedBounds;

/// `J Jᵀ + λ² I` (6 × 6) of the damped least squares.
pub(super) fn damped_gram(jacobian: &Matrix6xX<f64>, lambda2: f64) -> Matrix6<f64> {
    let mut m: Matrix6<f64> = jacobian_gram(jacobian);
    for d in 0..6 {
        m[(d, d)] += lambda2;
    }
    m
}

/// The task the solve inverts.
#[derive(Debug, Clone, Copy)]
pub(super) struct DlsTask<'a> {
    /// J, the tip Jacobian (6 × n).
    pub jacobian: &'a Matrix6xX<f64>,
    /// v, the task twist (m/s, rad/s).
    pub twist: Vector6<f64>,
    /// z, the null-space input (rad/s).
    pub null_space_input: &'a DVector<f64>,
    /// λ² of this tick (adaptive damping).
    pub lambda2: f64,
    /// λ_max², the least damping of the re-solves after a saturation.
    pub max_lambda2: f64,
}

/// The solver's preallocated buffers (length dof).
#[derive(Debug, Clone)]
pub(super) struct Solver {
    /// J_m: J with the columns of the saturated joints zeroed.
    free_joint_jacobian: Matrix6xX<f64>,
    /// J_m⁺ v_res (rad/s).
    task_qd: DVector<f64>,
    /// z with the saturated joints' entries zeroed (rad/s).
    free_null_space_input: DVector<f64>,
    /// Joints saturated at their bound.
    saturated: Vec<bool>,
    /// The velocity a saturated joint is held at (rad/s).
    saturated_qd_rad_s: Vec<f64>,
}

impl Solver {
    /// Buffers for `dof` joints.
    pub(super) fn new(dof: usize) -> Self {
        Self {
            free_joint_jacobian: Matrix6xX::zeros(dof),
            task_qd: DVector::zeros(dof),
            free_null_space_input: DVector::zeros(dof),
            saturated: vec![false; dof],
            saturated_qd_rad_s: vec![0.0; dof],
        }
    }

    /// Inverse kinematics (eq. 5) with saturation in the null space (a simple form of
    /// Flacco, De Luca, Khatib 2012, "Motion control of redundant robots under joint
    /// constraints: saturation in the null space"):
    ///
    /// ```text
    /// q̇ = J_m⁺ (v − J_s q̇_s) + (I − J_m⁺ J_m) z_m + q̇_s,   J_m⁺ = J_mᵀ (J_m J_mᵀ + λ² I)⁻¹
    /// ```
    ///
    /// J_m is J with the saturated joints' columns zeroed, z_m is z with their entries
    /// zeroed, and q̇_s holds each saturated joint at its bound. Starting with none
    /// saturated and λ² = `task.lambda2`, every joint outside `bounds` after a solve is
    /// saturated at the bound it violated and the task re-solved with the others, with
    /// `λ² = max(λ², λ_max²)` (at most dof + 1 solves). The result is clamped into `bounds`
    /// (zero if the first factorisation fails). Writes `qd_cmd` (rad/s) and `null_space_qd`
    /// (the last `(I − J_m⁺ J_m) z_m`); returns the number of saturated joints.
    pub(super) fn solve(
        &mut self,
        task: &DlsTask<'_>,
        bounds: &JointSpeedBounds,
        qd_cmd: &mut DVector<f64>,
        null_space_qd: &mut DVector<f64>,
    ) -> usize {
        let n = task.jacobian.ncols();
        self.free_joint_jacobian.copy_from(task.jacobian);
        self.saturated.fill(false);
        let mut saturated_count = 0;
        let mut solved = false;
        for iteration in 0..=n {
            let lambda2 = if iteration == 0 {
                task.lambda2
            } else {
                task.lambda2.max(task.max_lambda2)
            };
            if !self.solve_free_joints(task, lambda2, qd_cmd, null_space_qd) {
                break;
            }
            solved = true;
            let newly = self.saturate_violating_joints(bounds, qd_cmd);
            saturated_count += newly;
            if newly == 0 {
                break;
            }
        }
        if !solved {
            qd_cmd.fill(0.0);
        }
        let (lower, upper) = (&bounds.lower_bound_rad_s, &bounds.upper_bound_rad_s);
        for i in 0..n {
            qd_cmd[i] = qd_cmd[i].clamp(lower[i], upper[i]);
        }
        saturated_count
    }

    /// One solve with the current saturation set and damping `lambda2`; false if
    /// `J_m J_mᵀ + λ² I` has no Cholesky factor (then `qd_cmd` is untouched).
    fn solve_free_joints(
        &mut self,
        task: &DlsTask<'_>,
        lambda2: f64,
        qd_cmd: &mut DVector<f64>,
        null_space_qd: &mut DVector<f64>,
    ) -> bool {
        let n = task.jacobian.ncols();
        // Residual task: v − J_s q̇_s.
        let mut v_res = task.twist;
        for i in 0..n {
            if self.saturated[i] {
                v_res -= task.jacobian.column(i) * self.saturated_qd_rad_s[i];
            }
        }
        let Some(chol) = damped_gram(&self.free_joint_jacobian, lambda2).cholesky() else {
            return false;
        };
        let jm = &self.free_joint_jacobian;
        let y = chol.solve(&v_res);
        jm.tr_mul_to(&y, &mut self.task_qd);
        // Null-space part N z = z − J_mᵀ (J_m J_mᵀ + λ²)⁻¹ J_m z, saturated entries zeroed.
        for i in 0..n {
            self.free_null_space_input[i] = if self.saturated[i] {
                0.0
            } else {
                task.null_space_input[i]
            };
        }
        let jz: Vector6<f64> = jm * &self.free_null_space_input;
        let yz = chol.solve(&jz);
        jm.tr_mul_to(&yz, qd_cmd);
        for i in 0..n {
            qd_cmd[i] = self.free_null_space_input[i] - qd_cmd[i];
            null_space_qd[i] = qd_cmd[i];
            qd_cmd[i] += self.task_qd[i];
            if self.saturated[i] {
                qd_cmd[i] = self.saturated_qd_rad_s[i];
            }
        }
        true
    }

    /// Saturates every free joint outside its bounds at the bound it violated (and zeroes
    /// its column of J_m); returns how many.
    fn saturate_violating_joints(
        &mut self,
        bounds: &JointSpeedBounds,
        qd_cmd: &DVector<f64>,
    ) -> usize {
        let mut newly = 0;
        for i in 0..qd_cmd.len() {
            if self.saturated[i] {
                continue;
            }
            let (lo, hi) = (bounds.lower_bound_rad_s[i], bounds.upper_bound_rad_s[i]);
            let x = qd_cmd[i];
            if x < lo || x > hi {
                self.saturated[i] = true;
                self.saturated_qd_rad_s[i] = x.clamp(lo, hi);
                self.free_joint_jacobian.column_mut(i).fill(0.0);
                newly += 1;
            }
        }
        newly
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;

    /// J = [I₆ | 0]: joint 7 is the null space.
    fn identity_jacobian() -> Matrix6xX<f64> {
        let mut j = Matrix6xX::zeros(7);
        for i in 0..6 {
            j[(i, i)] = 1.0;
        }
        j
    }

    #[test]
    fn free_solve_is_v_over_one_plus_lambda2_and_z_in_the_null_space() {
        let j = identity_jacobian();
        let z = DVector::from_column_slice(&[0.3, 0.0, 0.0, 0.0, 0.0, 0.0, 0.7]);
        let v = Vector6::new(0.1, -0.2, 0.05, 0.0, 0.3, -0.1);
        let task = DlsTask {
            jacobian: &j,
            twist: v,
            null_space_input: &z,
            lambda2: 0.01,
            max_lambda2: 0.0025,
        };
        let mut bounds = JointSpeedBounds::new(7);
        bounds.lower_bound_rad_s.fill(-10.0);
        bounds.upper_bound_rad_s.fill(10.0);
        let (mut qd, mut ns) = (DVector::zeros(7), DVector::zeros(7));
        let saturated = Solver::new(7).solve(&task, &bounds, &mut qd, &mut ns);
        assert_eq!(saturated, 0);
        // Task: v_i / 1.01; null space: z_1 (1 − 1/1.01) on joint 1, z_7 whole on joint 7.
        for i in 0..6 {
            let ns_i = z[i] * (1.0 - 1.0 / 1.01);
            assert_relative_eq!(qd[i], v[i] / 1.01 + ns_i, epsilon = 1e-15);
            assert_relative_eq!(ns[i], ns_i, epsilon = 1e-15);
        }
        assert_relative_eq!(qd[6], 0.7, epsilon = 1e-15);
    }

    #[test]
    fn a_violating_joint_is_held_at_its_bound_and_the_rest_re_solved() {
        let j = identity_jacobian();
        let z = DVector::zeros(7);
        let v = Vector6::new(0.5, 0.2, 0.0, 0.0, 0.0, 0.0);
        let task = DlsTask {
            jacobian: &j,
            twist: v,
            null_space_input: &z,
            lambda2: 1e-6,
            max_lambda2: 0.0025,
        };
        let mut bounds = JointSpeedBounds::new(7);
        bounds.lower_bound_rad_s.fill(-10.0);
        bounds.upper_bound_rad_s.fill(10.0);
        bounds.upper_bound_rad_s[0] = 0.1;
        let (mut qd, mut ns) = (DVector::zeros(7), DVector::zeros(7));
        let saturated = Solver::new(7).solve(&task, &bounds, &mut qd, &mut ns);
        assert_eq!(saturated, 1);
        assert_eq!(qd[0], 0.1);
        // Re-solved with λ² = max(1e-6, 0.0025): joint 2 gets 0.2 / 1.0025.
        assert_relative_eq!(qd[1], 0.2 / 1.0025, epsilon = 1e-15);
        assert_eq!(qd[6], 0.0);
    }
}
