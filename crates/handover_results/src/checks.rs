//! The safety invariants every tick of every run is checked against.
//!
//! A violation is counted per tick and per kind; `summary.json` sums them and `handover run`
//! exits 1 when any is non-zero.

use handover_core::TickRecord;
use handover_robot::ArmModel;
use serde::{Deserialize, Serialize};

/// Tolerance of the per-tick TCP-speed check on the actual motion: 1 % above the cap
/// (issue 3: "allow at most 1 % overshoot").
pub const TCP_CAP_TOLERANCE: f64 = 0.01;

/// Counts of ticks that broke a safety invariant (all must be zero).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
pub struct Violations {
    /// Ticks with a joint outside its position limits.
    pub joint_position: usize,
    /// Ticks with a joint faster than its speed limit.
    pub joint_speed: usize,
    /// Ticks whose actual TCP speed exceeded the cap by more than 1 %.
    pub tcp_speed: usize,
    /// Ticks with a non-finite joint value.
    pub non_finite: usize,
}

impl Violations {
    /// Adds `other`'s counts to these.
    pub fn add(&mut self, other: &Violations) {
        self.joint_position += other.joint_position;
        self.joint_speed += other.joint_speed;
        self.tcp_speed += other.tcp_speed;
        self.non_finite += other.non_finite;
    }

    /// Total number of violations.
    pub fn total(&self) -> usize {
        self.joint_position + self.joint_speed + self.tcp_speed + self.non_finite
    }
}

/// Checks one tick against the safety invariants.
pub fn check_tick(model: &ArmModel, max_tcp_speed_m_s: f64, t: &TickRecord, v: &mut Violations) {
    const EPS: f64 = 1e-9;
    if t.q.iter().chain(t.qd.iter()).any(|x| !x.is_finite()) || !t.tcp_speed_m_s.is_finite() {
        v.non_finite += 1;
    }
    if model
        .joints
        .iter()
        .zip(&t.q)
        .any(|(j, q)| *q < j.limits.lower - EPS || *q > j.limits.upper + EPS)
    {
        v.joint_position += 1;
    }
    if model.joints.iter().zip(&t.qd).any(|(j, qd)| {
        j.limits
            .velocity
            .is_some_and(|vmax| qd.abs() > vmax * (1.0 + EPS))
    }) {
        v.joint_speed += 1;
    }
    if t.tcp_speed_m_s > max_tcp_speed_m_s * (1.0 + TCP_CAP_TOLERANCE) {
        v.tcp_speed += 1;
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use handover_core::{ControlStatus, Point3, Skeleton, TimeNs, UnitQuaternion};

    fn tick(q: Vec<f64>, qd: Vec<f64>, tcp: f64) -> TickRecord {
        TickRecord {
            tick: 0,
            t_s: 0.0,
            hand_true_in_world: Point3::origin(),
            hand_in_world: None,
            tool_in_world: Point3::origin(),
            tool_rotation_in_world: UnitQuaternion::identity(),
            distance_m: 1.0,
            q,
            qd,
            link_origins_in_world: vec![],
            tcp_speed_m_s: tcp,
            min_body_distance_m: 1.0,
            ssm_margin_m: 1.0,
            status: ControlStatus::Following,
            speed_capped: false,
            fused: Skeleton::empty(TimeNs(0)),
            fusion_status: Default::default(),
            stage_times: Default::default(),
        }
    }

    #[test]
    fn each_invariant_counts_its_own_violation() {
        let model = ArmModel::iiwa14();
        let lim = &model.joints[0].limits;
        let vmax = lim.velocity.unwrap();
        let mut v = Violations::default();
        check_tick(
            &model,
            0.25,
            &tick(vec![0.0; 7], vec![0.0; 7], 0.25),
            &mut v,
        );
        assert_eq!(v.total(), 0);
        let mut q = vec![0.0; 7];
        q[0] = lim.upper + 1e-6;
        check_tick(&model, 0.25, &tick(q, vec![0.0; 7], 0.0), &mut v);
        let mut qd = vec![0.0; 7];
        qd[0] = -vmax * 1.001;
        check_tick(&model, 0.25, &tick(vec![0.0; 7], qd, 0.0), &mut v);
        check_tick(
            &model,
            0.25,
            &tick(vec![0.0; 7], vec![0.0; 7], 0.2526),
            &mut v,
        );
        check_tick(
            &model,
            0.25,
            &tick(vec![f64::NAN; 7], vec![0.0; 7], 0.0),
            &mut v,
        );
        assert_eq!(
            v,
            Violations {
                joint_position: 1,
                joint_speed: 1,
                tcp_speed: 1,
                non_finite: 1
            }
        );
        // 1 % over the cap is tolerated (the servo's discretisation), 1.04 % is not.
        let mut w = Violations::default();
        check_tick(
            &model,
            0.25,
            &tick(vec![0.0; 7], vec![0.0; 7], 0.2525),
            &mut w,
        );
        assert_eq!(w.total(), 0);
    }
}
