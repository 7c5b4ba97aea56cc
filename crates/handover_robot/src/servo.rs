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
                let mut x = q[i] + h * v;
                if x < lim.lower {
                    x = lim.lower;
                    v = 0.0;
                } else if x > lim.upper {
                    x = lim.upper;
                    v = 0.0;
                }
                q[i] = x;
                qd[i] = v;
            }
        }
    }
}
