//! Servo model: each axis's velocity follows its command as a first-order system
//! (the paper, §3.1: "the velocity response of each servo axis as a first order system").
//!
//! Per internal step of length `h = dt / substeps`:
//! ```text
//! α      = exp(−h / τ_i)
//! q̇_i   ← α q̇_i + (1 − α) q̇_cmd,i        (exact discretisation for a constant command)
//! q̇_i   ← clamp to ±a_max,i h around the previous q̇_i, then to ±v_max,i
//! q_i    ← q_i + h q̇_i, clamped to [lower_i, upper_i] (velocity zeroed on contact)
//! ```
//! Because the update is a convex combination of the previous velocity and the command, a
//! command that respects a speed bound yields an actual velocity that respects it too: the
//! TCP speed cap holds on the actual motion up to the change of the Jacobian within a tick.
//!
//! Default time constant τ = 0.05 s for every axis, an assumption: the paper gives none.
//! With 50 ms a velocity step reaches 63 % of the command after 50 ms and 95 % after
//! 150 ms (4.5 Kinect periods), a bandwidth of `1/(2πτ)` ≈ 3 Hz, typical of the velocity
//! loop of an industrial axis seen from an external command interface: fast enough that the
//! arm follows a 30 Hz command within a few samples, slow enough that the lag is visible in
//! the results. Configurable per axis.

use crate::model::ArmModel;

/// Default servo time constant (s); see the module docs.
pub const DEFAULT_SERVO_TIME_CONSTANT_S: f64 = 0.05;

/// First-order servo model of every axis.
#[derive(Debug, Clone, PartialEq)]
pub struct FirstOrderServo {
    /// Time constant `τ_i` per axis (s), ≥ 0; default [`DEFAULT_SERVO_TIME_CONSTANT_S`].
    pub time_constants_s: Vec<f64>,
    /// Number of internal integration steps per call (0 is treated as 1). The paper
    /// integrates once per Kinect period (1/30 s); more substeps integrate the position
    /// more finely (the velocity response is exact either way).
    pub substeps: u32,
}

impl FirstOrderServo {
    /// The default servo (τ = 0.05 s on every axis, one step per call, as the paper
    /// integrates at the sensor period).
    pub fn new(model: &ArmModel) -> Self {
        Self {
            time_constants_s: vec![DEFAULT_SERVO_TIME_CONSTANT_S; model.dof()],
            substeps: 1,
        }
    }

    /// Advances `q` and `qd` (actual positions and velocities) by `dt_s` seconds under the
    /// velocity command `qd_cmd`, in `substeps` internal steps of `dt_s / substeps`, with
    /// speed, acceleration and position limits applied at every internal step (the update
    /// of the module docs). Joints without a speed or acceleration limit are not limited
    /// in that respect. For a constant command and no active limit the result is exact:
    /// `q̇(t) = q̇_cmd + (q̇(0) − q̇_cmd) exp(−t/τ)`, whatever the number of substeps.
    /// Does not allocate.
    ///
    /// # Preconditions
    /// `time_constants_s` finite and ≥ 0 (0 = follow the command at once), `dt_s` finite
    /// and ≥ 0, `q` within the position limits.
    ///
    /// # Panics
    /// If `q`, `qd`, `qd_cmd` or `time_constants_s` is shorter than `model.dof()`.
    pub fn step(&self, model: &ArmModel, q: &mut [f64], qd: &mut [f64], qd_cmd: &[f64], dt_s: f64) {
        let n = model.dof();
        let steps = self.substeps.max(1);
        let h = dt_s / steps as f64;
        for _ in 0..steps {
            for i in 0..n {
                let lim = &model.joints[i].limits;
                let tau = self.time_constants_s[i];
                let alpha = if tau > 0.0 { (-h / tau).exp() } else { 0.0 };
                let mut v = alpha * qd[i] + (1.0 - alpha) * qd_cmd[i];
                if let Some(amax) = lim.acceleration {
                    let dv = amax * h;
                    v = v.clamp(qd[i] - dv, qd[i] + dv);
                }
                if let Some(vmax) = lim.velocity {
                    v = v.clamp(-vmax, vmax);
                }
                (q[i], qd[i]) = stop_at_position_limits(lim, q[i] + h * v, v);
            }
        }
    }
}

/// A joint that reached a position limit stops there: `(x, v)` clamped to `[lower, upper]`,
/// with the velocity zeroed at a limit.
fn stop_at_position_limits(lim: &crate::model::JointLimits, x: f64, v: f64) -> (f64, f64) {
    if x < lim.lower {
        (lim.lower, 0.0)
    } else if x > lim.upper {
        (lim.upper, 0.0)
    } else {
        (x, v)
    }
}

/// The time (s) the path-keeping stop ramp needs from joint velocities `qd` (rad/s): every
/// joint decelerates at the same fraction of its speed, the slowest to stop (the largest
/// `|q̇_i| / a_i`) at its acceleration limit `a_i` (rad/s², `fallback_acceleration_rad_s2`
/// for joints without one). 0 at rest.
pub fn stop_time_s(model: &ArmModel, qd: &[f64], fallback_acceleration_rad_s2: f64) -> f64 {
    model
        .joints
        .iter()
        .zip(qd)
        .map(|(j, v)| {
            let a = j
                .limits
                .acceleration
                .unwrap_or(fallback_acceleration_rad_s2);
            if a > 0.0 { v.abs() / a } else { f64::INFINITY }
        })
        .fold(0.0, f64::max)
}

impl FirstOrderServo {
    /// The robot's own controlled stop (a path-maintaining stop ramp, as a cobot's STOP 1 or
    /// 2): for `dt_s` seconds the joint velocity falls linearly and uniformly,
    /// `q̇(t) = q̇(0) · max(0, 1 − t/T)` with `T` = [`stop_time_s`], so the joint-space
    /// direction, and hence the tool's path, is kept and the TCP speed only falls; positions
    /// integrate exactly, `q += q̇(0) (τ − τ²/(2T))` with `τ = min(Δt, T)`; position limits
    /// are applied as in [`FirstOrderServo::step`]. Used while the controller brakes (stale
    /// or uncertain input, hand outside V_OS, hand-over): a zero command through the
    /// first-order lag alone would only let the speed decay with the lag. Does not allocate.
    pub fn brake(
        &self,
        model: &ArmModel,
        q: &mut [f64],
        qd: &mut [f64],
        dt_s: f64,
        fallback_acceleration_rad_s2: f64,
    ) {
        let t_stop = stop_time_s(model, qd, fallback_acceleration_rad_s2);
        let (travel, keep) = if t_stop <= 0.0 {
            (0.0, 0.0)
        } else {
            let tau = dt_s.min(t_stop);
            (
                tau - tau * tau / (2.0 * t_stop),
                (1.0 - dt_s / t_stop).max(0.0),
            )
        };
        for (i, j) in model.joints.iter().enumerate() {
            (q[i], qd[i]) = stop_at_position_limits(&j.limits, q[i] + qd[i] * travel, qd[i] * keep);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn brake_keeps_the_direction_and_stops_at_the_acceleration_limit() {
        let model = ArmModel::iiwa14();
        let servo = FirstOrderServo::new(&model);
        let mut q = crate::PAPER_Q0_RAD.to_vec();
        let v0 = [0.6, -0.3, 0.2, 0.4, -0.2, 0.3, 0.1];
        let mut qd = v0.to_vec();
        // Joint 1 binds: T = 0.6 / 8.57 s = 70 ms.
        let t = stop_time_s(&model, &qd, 5.0);
        assert!((t - 0.6 / 8.57).abs() < 1e-3, "{t}");
        let dt = 1.0 / 30.0;
        let q0 = q.clone();
        servo.brake(&model, &mut q, &mut qd, dt, 5.0);
        let keep = 1.0 - dt / t;
        let travel = dt - dt * dt / (2.0 * t);
        for i in 0..7 {
            assert!((qd[i] - keep * v0[i]).abs() < 1e-12);
            assert!((q[i] - q0[i] - v0[i] * travel).abs() < 1e-12);
        }
        // Every joint decelerates within its limit: |Δv| / Δt ≤ a_i.
        for (i, j) in model.joints.iter().enumerate() {
            let a = j.limits.acceleration.unwrap();
            assert!((v0[i] - qd[i]).abs() / dt <= a * (1.0 + 1e-9));
        }
        // After two ticks (66.7 ms < T = 70 ms) 4.8 % of the speed is left, after three none.
        servo.brake(&model, &mut q, &mut qd, dt, 5.0);
        assert!(qd[0].abs() <= 0.05 * 0.6, "{qd:?}");
        servo.brake(&model, &mut q, &mut qd, dt, 5.0);
        assert!(qd.iter().all(|v| *v == 0.0));
        // At rest nothing moves.
        let before = q.clone();
        servo.brake(&model, &mut q, &mut qd, dt, 5.0);
        assert_eq!(q, before);
    }
}
