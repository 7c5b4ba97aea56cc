//! Braking to a standstill through the servo (stale or uncertain input, V_OS exit, the
//! hand-over and hold phases).
//!
//! A zero command through a first-order servo only lets the speed decay with the lag
//! (`v_{k+1} = α v_k`, α = exp(−Δt/τ): 0.25 → 0.13 → 0.07 m/s at 30 Hz with τ = 50 ms).
//! Braking is instead the robot's own controlled stop, a path-maintaining stop ramp
//! ([`handover_robot::FirstOrderServo::brake`]): every joint's velocity falls linearly and
//! uniformly to zero in `T = max_i |q̇_i| / a_i` (a_i the joint's acceleration limit, the
//! `joint_limits.fallback_acceleration_rad_s2` without one), so the joint-space direction
//! is kept and the TCP speed only falls. The controller's command while braking is that
//! ramp's velocity at the end of the tick,
//! ```text
//! q̇_cmd = β q̇_meas,   β = max(0, 1 − Δt / T)
//! ```
//! the reference a robot with a velocity interface follows to the same stop.

use handover_robot::{ArmModel, stop_time_s};
use nalgebra::DVector;

/// Writes the stop ramp's end-of-tick velocity (rad/s) for the measured velocity `qd_meas`
/// into `qd_cmd` (module docs); returns β.
pub(super) fn brake(
    model: &ArmModel,
    qd_meas: &[f64],
    fallback_acceleration_rad_s2: f64,
    dt_s: f64,
    qd_cmd: &mut DVector<f64>,
) -> f64 {
    let t_stop = stop_time_s(model, qd_meas, fallback_acceleration_rad_s2);
    let beta = if t_stop > 0.0 {
        (1.0 - dt_s / t_stop).max(0.0)
    } else {
        0.0
    };
    for (u, v) in qd_cmd.iter_mut().zip(qd_meas) {
        *u = beta * v;
    }
    beta
}

#[cfg(test)]
mod tests {
    use super::*;
    use handover_robot::{FirstOrderServo, PAPER_Q0_RAD};

    #[test]
    fn the_command_is_the_stop_ramp_at_the_end_of_the_tick() {
        let model = ArmModel::iiwa14();
        let dt = 1.0 / 30.0;
        let mut u = DVector::zeros(7);
        // Slow joints stop within the tick: β = 0.
        let slow = [0.1, -0.05, 0.02, 0.08, -0.1, 0.1, 0.15];
        assert_eq!(brake(&model, &slow, 5.0, dt, &mut u), 0.0);
        assert!(u.iter().all(|v| *v == 0.0));
        // Joint 1 at 0.6 rad/s (a = 8.57 rad/s²): T = 70 ms, β = 1 − 33.3/70.
        let fast = [0.6, -0.3, 0.2, 0.4, -0.2, 0.3, 0.1];
        let beta = brake(&model, &fast, 5.0, dt, &mut u);
        approx::assert_relative_eq!(beta, 1.0 - dt * 8.57 / 0.6, epsilon = 1e-3);
        // The servo's own stop ends the tick at that velocity.
        let servo = FirstOrderServo::new(&model);
        let (mut q, mut qd) = (PAPER_Q0_RAD.to_vec(), fast.to_vec());
        servo.brake(&model, &mut q, &mut qd, dt, 5.0);
        for (v, c) in qd.iter().zip(u.iter()) {
            approx::assert_relative_eq!(*v, *c, epsilon = 1e-12);
        }
        // At rest: a zero command.
        assert_eq!(brake(&model, &[0.0; 7], 5.0, dt, &mut u), 0.0);
    }
}
