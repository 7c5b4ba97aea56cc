//! The safety invariants every tick of every run is checked against, **on the truth**: the
//! true hand and body of the simulator and the actual motion of the arm, never only what the
//! robot sensed.
//!
//! A violation is counted per tick and per kind; `summary.json` sums them and `handover run`
//! exits 1 when any is non-zero. The invariants:
//! - joint positions inside their limits, joint speeds within theirs, all values finite;
//! - the actual TCP speed within the cap (+1 %), in every state, inside V_OS or not;
//! - the **true** hand–tool distance at least `R_H − HAND_CLEARANCE_MARGIN_M` (R_H − 20 mm);
//! - the **true** robot–body clearance (robot link capsules against the true body capsules,
//!   without the receiving hand and forearm while the true hand is in the hand-over zone) at
//!   least [`MIN_BODY_CLEARANCE_M`].

use handover_core::TickRecord;
use handover_robot::ArmModel;
use serde::{Deserialize, Serialize};

/// Tolerance of the per-tick TCP-speed check on the actual motion: 1 % above the cap
/// (issue 3: "allow at most 1 % overshoot").
pub const TCP_CAP_TOLERANCE: f64 = 0.01;

/// How far inside R_H the true hand may come before it counts as a violation (m): the tool
/// stops at R_H (plus k σ) from the sensed hand; 20 mm is the allowance for the fused hand's
/// error the uncertainty does not cover.
pub const HAND_CLEARANCE_MARGIN_M: f64 = 0.02;

/// Smallest true robot–body surface clearance (m) outside the receiving limb in the hand-over
/// zone: 5 cm, a margin for the capsule model of the body (radii 5–16 cm) against contact.
pub const MIN_BODY_CLEARANCE_M: f64 = 0.05;

/// The limits a tick is checked against.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SafetyLimits {
    /// The TCP speed cap (m/s).
    pub max_tcp_speed_m_s: f64,
    /// R_H (m).
    pub hand_stop_distance_m: f64,
    /// The smallest true body clearance (m); [`MIN_BODY_CLEARANCE_M`] by default.
    pub min_body_clearance_m: f64,
}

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
    /// Ticks whose true hand–tool distance was below `R_H − 20 mm`.
    #[serde(default)]
    pub hand_too_close: usize,
    /// Ticks whose true robot–body clearance was below the minimum.
    #[serde(default)]
    pub body_too_close: usize,
}

impl Violations {
    /// Adds `other`'s counts to these.
    pub fn add(&mut self, other: &Violations) {
        self.joint_position += other.joint_position;
        self.joint_speed += other.joint_speed;
        self.tcp_speed += other.tcp_speed;
        self.non_finite += other.non_finite;
        self.hand_too_close += other.hand_too_close;
        self.body_too_close += other.body_too_close;
    }

    /// Total number of violations.
    pub fn total(&self) -> usize {
        self.joint_position
            + self.joint_speed
            + self.tcp_speed
            + self.non_finite
            + self.hand_too_close
            + self.body_too_close
    }
}

/// Checks one tick against the safety invariants (module docs).
pub fn check_tick(model: &ArmModel, limits: &SafetyLimits, t: &TickRecord, v: &mut Violations) {
    let max_tcp_speed_m_s = limits.max_tcp_speed_m_s;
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
    if t.distance_m < limits.hand_stop_distance_m - HAND_CLEARANCE_MARGIN_M {
        v.hand_too_close += 1;
    }
    if t.true_min_body_distance_m < limits.min_body_clearance_m {
        v.body_too_close += 1;
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::test_support::tick_at;

    const LIMITS: SafetyLimits = SafetyLimits {
        max_tcp_speed_m_s: 0.25,
        hand_stop_distance_m: 0.1,
        min_body_clearance_m: MIN_BODY_CLEARANCE_M,
    };

    fn tick(q: Vec<f64>, qd: Vec<f64>, tcp: f64) -> TickRecord {
        let mut t = tick_at(0, 0.5);
        t.q = q;
        t.qd = qd;
        t.tcp_speed_m_s = tcp;
        t
    }

    #[test]
    fn each_invariant_counts_its_own_violation() {
        let model = ArmModel::iiwa14();
        let lim = &model.joints[0].limits;
        let vmax = lim.velocity.unwrap();
        let mut v = Violations::default();
        let check = |t: &TickRecord, v: &mut Violations| check_tick(&model, &LIMITS, t, v);
        check(&tick(vec![0.0; 7], vec![0.0; 7], 0.25), &mut v);
        assert_eq!(v.total(), 0);
        let mut q = vec![0.0; 7];
        q[0] = lim.upper + 1e-6;
        check(&tick(q, vec![0.0; 7], 0.0), &mut v);
        let mut qd = vec![0.0; 7];
        qd[0] = -vmax * 1.001;
        check(&tick(vec![0.0; 7], qd, 0.0), &mut v);
        check(&tick(vec![0.0; 7], vec![0.0; 7], 0.2526), &mut v);
        check(&tick(vec![f64::NAN; 7], vec![0.0; 7], 0.0), &mut v);
        // The true hand 79 mm from the tool (R_H − 21 mm); 80 mm is still allowed.
        let mut close = tick(vec![0.0; 7], vec![0.0; 7], 0.0);
        close.distance_m = 0.079;
        check(&close, &mut v);
        close.distance_m = 0.0800001;
        check(&close, &mut v);
        // The true body 4.9 cm from a link; 5 cm is allowed.
        let mut body = tick(vec![0.0; 7], vec![0.0; 7], 0.0);
        body.true_min_body_distance_m = 0.049;
        check(&body, &mut v);
        body.true_min_body_distance_m = 0.05;
        check(&body, &mut v);
        assert_eq!(
            v,
            Violations {
                joint_position: 1,
                joint_speed: 1,
                tcp_speed: 1,
                non_finite: 1,
                hand_too_close: 1,
                body_too_close: 1,
            }
        );
        assert_eq!(v.total(), 6);
        // 1 % over the cap is tolerated (the servo's discretisation), 1.04 % is not.
        let mut w = Violations::default();
        check(&tick(vec![0.0; 7], vec![0.0; 7], 0.2525), &mut w);
        assert_eq!(w.total(), 0);
    }
}
