//! Whole-arm avoidance (`whole_arm` mode only, beyond the paper): every other link pushed away from the
//! body through the null space of the hand task.

use handover_robot::{ArmData, ArmModel, point_jacobian};
use nalgebra::{DVector, Vector6};

use super::output::{ClosestPair, ControlTerms};
use super::solve::damped_gram;
use crate::config::{AvoidanceConfig, AvoidanceMode};

/// The whole-arm pushes, with their preallocated buffers (rad/s, length dof).
#[derive(Debug, Clone)]
pub(super) struct WholeArm {
    /// The tool capsule, whose repulsion is the task-space term instead (not pushed here).
    tool_capsule: Option<usize>,
    /// `g = J_pᵀ n̂` of the link being pushed (m/rad per m).
    link_push_direction: DVector<f64>,
    /// The push of the most critical (closest) link, `k g_c`.
    critical_link_push_qd: DVector<f64>,
    /// `J⁺_λ J z_wa`, the part of the summed push the hand task removes.
    task_part_qd: DVector<f64>,
}

impl WholeArm {
    /// Buffers for `dof` joints; `tool_capsule` is skipped.
    pub(super) fn new(dof: usize, tool_capsule: Option<usize>) -> Self {
        Self {
            tool_capsule,
            link_push_direction: DVector::zeros(dof),
            critical_link_push_qd: DVector::zeros(dof),
            task_part_qd: DVector::zeros(dof),
        }
    }

    /// In `whole_arm` mode (otherwise nothing, false): the summed push `z_wa` (rad/s) into
    /// `terms.whole_arm_qd`; returns true when a pushed link's repulsion exceeds
    /// `status_threshold_m_s` (status `Avoiding`).
    ///
    /// Every link that moves (frame > 0), is not the tool, and has a repulsion
    /// `terms.links[l] = { d, v, n̂ }` with `v > 0` gets the minimum-norm joint velocity that
    /// moves its closest point (`closest_per_link[l].on_link`, point Jacobian J_p) at speed
    /// v along n̂, damped by ε = `whole_arm_damping_m`:
    ///
    /// ```text
    /// z_l = g v / (|g|² + ε²),   g = J_pᵀ n̂,        z_wa = Σ_l z_l
    /// ```
    ///
    /// The null space of the 6-D hand task on 7 joints is the 1-D self-motion, so pushes can
    /// conflict: with more than one pushed link, if `g_cᵀ N z_wa < 0` for the closest link c
    /// (`N = I − J⁺_λ J`, `J⁺_λ = Jᵀ (J Jᵀ + λ² I)⁻¹`, this tick's `lambda2`), only `z_c` is
    /// kept (`terms.whole_arm_critical_only`), which never moves c toward the body since
    /// `N ⪰ 0`. Also writes `terms.whole_arm_active_links`. Reads `data.jacobian_tip` (J).
    pub(super) fn push_links(
        &mut self,
        model: &ArmModel,
        data: &mut ArmData,
        config: &AvoidanceConfig,
        closest_per_link: &[Option<ClosestPair>],
        lambda2: f64,
        terms: &mut ControlTerms,
    ) -> bool {
        if config.mode != AvoidanceMode::WholeArm {
            return false;
        }
        let eps2 = config.whole_arm_damping_m * config.whole_arm_damping_m;
        let mut significant = false;
        let mut critical: Option<usize> = None;
        for (l, cap) in model.capsules.iter().enumerate() {
            let term = terms.links[l];
            if Some(l) == self.tool_capsule || cap.frame == 0 || term.repulsion_m_s <= 0.0 {
                continue;
            }
            let Some(pair) = closest_per_link[l] else {
                continue;
            };
            let jp = point_jacobian(model, data, cap.frame, &pair.on_link);
            jp.tr_mul_to(&term.direction, &mut self.link_push_direction);
            let g = &self.link_push_direction;
            let k = term.repulsion_m_s / (g.norm_squared() + eps2);
            terms.whole_arm_qd.axpy(k, g, 1.0);
            terms.whole_arm_active_links += 1;
            significant |= term.repulsion_m_s > config.status_threshold_m_s;
            if critical.is_none_or(|b| term.distance_m < terms.links[b].distance_m) {
                critical = Some(l);
                self.critical_link_push_qd.copy_from(g);
                self.critical_link_push_qd *= k;
            }
        }
        if terms.whole_arm_active_links > 1 {
            self.keep_critical_if_conflicting(data, lambda2, terms);
        }
        significant
    }

    /// `N z_wa` with the full tip Jacobian and damping `lambda2`; when it moves the critical
    /// link toward the body (`g_cᵀ N z_wa < 0`), `z_wa ← z_c`.
    fn keep_critical_if_conflicting(
        &mut self,
        data: &ArmData,
        lambda2: f64,
        terms: &mut ControlTerms,
    ) {
        let jacobian = &data.jacobian_tip;
        let Some(chol) = damped_gram(jacobian, lambda2).cholesky() else {
            return;
        };
        let jz: Vector6<f64> = jacobian * &terms.whole_arm_qd;
        let y = chol.solve(&jz);
        jacobian.tr_mul_to(&y, &mut self.task_part_qd);
        let mut effect = 0.0;
        for i in 0..jacobian.ncols() {
            effect +=
                self.critical_link_push_qd[i] * (terms.whole_arm_qd[i] - self.task_part_qd[i]);
        }
        if effect < 0.0 {
            terms.whole_arm_qd.copy_from(&self.critical_link_push_qd);
            terms.whole_arm_active_links = 1;
            terms.whole_arm_critical_only = true;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::super::output::{ControllerOutput, LinkTerm};
    use super::*;
    use approx::assert_relative_eq;
    use handover_core::{BodyPart, Point3, Vector3};
    use handover_robot::{forward_kinematics, jacobian_at_tip};

    #[test]
    fn one_link_push_is_the_damped_minimum_norm_velocity() {
        // q = 0: the arm stands straight up along z; joint 1 turns about z. The link of
        // frame 1 pushed along +y at its point (0.1, 0, 0.3): J_p column 1 = z × p =
        // (0, 0.1, 0), so g = J_pᵀ ŷ = (0.1, 0, …) and z = g v / (|g|² + ε²)
        // = 0.1 · 0.2 / (0.01 + 0.0025) = 1.6 rad/s on joint 1 only.
        let model = ArmModel::iiwa14();
        let mut data = model.new_data();
        forward_kinematics(&model, &mut data, &[0.0; 7]);
        jacobian_at_tip(&model, &mut data);
        let link = model.capsules.iter().position(|c| c.frame == 1).unwrap();
        let mut out = ControllerOutput::zeroed(7, model.capsules.len());
        out.terms.links[link] = LinkTerm {
            distance_m: 0.2,
            repulsion_m_s: 0.2,
            direction: Vector3::y(),
        };
        let mut closest = vec![None; model.capsules.len()];
        closest[link] = Some(ClosestPair {
            link,
            part: BodyPart::HandLeft,
            distance_m: 0.2,
            on_link: Point3::new(0.1, 0.0, 0.3),
            on_body: Point3::new(0.1, 0.3, 0.3),
        });
        let mut whole_arm = WholeArm::new(7, Some(model.capsules.len() - 1));
        let config = AvoidanceConfig {
            mode: AvoidanceMode::WholeArm,
            ..AvoidanceConfig::default() // ε = 0.05 m, threshold 0.005 m/s.
        };
        let significant =
            whole_arm.push_links(&model, &mut data, &config, &closest, 1e-6, &mut out.terms);
        assert!(significant);
        assert_eq!(out.terms.whole_arm_active_links, 1);
        let mut expected = DVector::zeros(7);
        expected[0] = 1.6;
        assert_relative_eq!(out.terms.whole_arm_qd, expected, epsilon = 1e-12);
        // The same term on the tool capsule is not pushed.
        let mut out2 = ControllerOutput::zeroed(7, model.capsules.len());
        let tool = model.capsules.len() - 1;
        out2.terms.links[tool] = out.terms.links[link];
        closest.swap(link, tool);
        assert!(!whole_arm.push_links(&model, &mut data, &config, &closest, 1e-6, &mut out2.terms));
        assert_eq!(out2.terms.whole_arm_active_links, 0);
    }
}
