//! Braking to a standstill through the servo (stale or uncertain input, V_OS exit, the
//! hand-over and hold phases).
//!
//! A zero command through a first-order servo only lets the speed decay with the lag
//! (`v_{k+1} = α v_k`, α = exp(−Δt/τ): 0.25 → 0.13 → 0.07 m/s at 30 Hz with τ = 50 ms).
//! Instead the command brakes the servo as hard as the joints' acceleration limits allow,
//! **uniformly** (every joint's velocity scaled by one factor β, so the joint velocity keeps
//! its direction and the TCP speed can only fall, as it would not if some joints stopped
//! before others):
//! ```text
//! target after one tick:  v_{k+1} = β q̇_meas
//! command:                u = (β − α)/(1 − α) · q̇_meas       (holding u for the tick gives v_{k+1})
//! β = max(0, max_i (1 − a_i τ (1 − α) / |q̇_i|))
//! ```
//! The initial deceleration of the servo, `|u − v|/τ = (1 − β)|q̇_i| / ((1 − α) τ)`, is then at
//! most `a_i` (the largest rate within the tick, whatever the servo's substeps), so no
//! acceleration clamp bends the direction. β = 0 (a dead-beat stop in one tick) whenever
//! every `|q̇_i| ≤ a_i τ (1 − α)` (0.21 rad/s for the iiwa at 30 Hz, τ = 50 ms); faster
//! joints take two or three ticks. With τ = 0 the servo follows the command exactly and
//! `u = 0` stops it at once.

use handover_robot::ArmModel;
use nalgebra::DVector;

/// Writes the uniform brake command (rad/s) for the measured velocity `qd_meas` into
/// `qd_cmd`, for a servo with time constant `tau_s` (s) over one tick of `dt_s` (s); returns
/// β, the factor the velocity is expected to keep after the tick.
pub(super) fn brake(
    model: &ArmModel,
    qd_meas: &[f64],
    tau_s: f64,
    dt_s: f64,
    qd_cmd: &mut DVector<f64>,
) -> f64 {
    if tau_s <= 0.0 {
        qd_cmd.fill(0.0);
        return 0.0;
    }
    let alpha = (-dt_s / tau_s).exp();
    let mut beta: f64 = 0.0;
    for (j, v) in model.joints.iter().zip(qd_meas) {
        if let Some(a) = j.limits.acceleration
            && v.abs() > 0.0
        {
            beta = beta.max(1.0 - a * tau_s * (1.0 - alpha) / v.abs());
        }
    }
    let gain = (beta - alpha) / (1.0 - alpha);
    // The speed limits: one common factor keeps the direction.
    let mut scale: f64 = 1.0;
    for (j, v) in model.joints.iter().zip(qd_meas) {
        if let Some(limit) = j.limits.velocity {
            let u = (gain * v).abs();
            if u > limit {
                scale = scale.min(limit / u);
            }
        }
    }
    for (u, v) in qd_cmd.iter_mut().zip(qd_meas) {
        *u = gain * scale * v;
    }
    beta
}

#[cfg(test)]
mod tests {
    use super::*;
    use handover_robot::{FirstOrderServo, PAPER_Q0_RAD};

    #[test]
    fn dead_beat_brake_stops_the_servo_in_one_tick() {
        let model = ArmModel::iiwa14();
        let dt = 1.0 / 30.0;
        let servo = FirstOrderServo {
            time_constants_s: vec![0.05; 7],
            substeps: 4,
        };
        let mut q = PAPER_Q0_RAD.to_vec();
        let mut qd = vec![0.3, -0.2, 0.1, 0.25, -0.1, 0.2, 0.15];
        let mut u = DVector::zeros(7);
        let alpha = (-dt / 0.05f64).exp();
        // Slow joints: β = 0, the dead-beat u = −α/(1 − α) q̇ (α = exp(−2/3) = 0.5134).
        let slow = vec![0.1, -0.05, 0.02, 0.08, -0.1, 0.1, 0.15];
        let beta = brake(&model, &slow, 0.05, dt, &mut u);
        assert_eq!(beta, 0.0);
        approx::assert_relative_eq!(u[0], -alpha / (1.0 - alpha) * 0.1, epsilon = 1e-12);
        let mut qs = slow.clone();
        servo.step(&model, &mut q, &mut qs, u.as_slice(), dt);
        assert!(qs.iter().all(|v| v.abs() < 1e-9), "{qs:?}");
        // Fast joints: one common factor β, the servo's velocity stays parallel (no
        // acceleration clamp bites), and the next tick stops it.
        let before = qd.clone();
        let beta = brake(&model, &qd, 0.05, dt, &mut u);
        // Joint 1: a = 8.57 rad/s², a τ (1 − α) = 0.2085 rad/s, β = 1 − 0.2085/0.3.
        approx::assert_relative_eq!(
            beta,
            1.0 - 8.57 * 0.05 * (1.0 - alpha) / 0.3,
            epsilon = 1e-3
        );
        servo.step(&model, &mut q, &mut qd, u.as_slice(), dt);
        for (v, v0) in qd.iter().zip(&before) {
            approx::assert_relative_eq!(*v, beta * v0, epsilon = 1e-9);
        }
        brake(&model, &qd, 0.05, dt, &mut u);
        servo.step(&model, &mut q, &mut qd, u.as_slice(), dt);
        assert!(qd.iter().all(|v| v.abs() < 1e-9), "{qd:?}");
        // A plain zero command only halves the speed.
        let mut qd0 = vec![0.3; 7];
        let mut q0 = PAPER_Q0_RAD.to_vec();
        servo.step(&model, &mut q0, &mut qd0, &[0.0; 7], dt);
        assert!((qd0[0] - 0.3 * alpha).abs() < 1e-9);
        // τ = 0: a zero command.
        assert_eq!(brake(&model, &[0.3; 7], 0.0, dt, &mut u), 0.0);
        assert!(u.iter().all(|v| *v == 0.0));
    }
}
