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
//! Default time constant τ = 0.05 s for every axis: the paper gives none (gap, see
//! `shared/notes/algorithms.md` §3.4); 50 ms is a typical closed-loop velocity response of
//! an industrial servo axis (bandwidth ≈ 3 Hz), fast against the 33 ms sensor period times
//! a few, slow enough to show lag. Configurable per axis.

use crate::model::ArmModel;

/// Default servo time constant (s); see the module docs.
pub const DEFAULT_SERVO_TIME_CONSTANT_S: f64 = 0.05;

/// First-order servo model of every axis.
#[derive(Debug, Clone, PartialEq)]
pub struct FirstOrderServo {
    /// Time constant per axis (s), > 0.
    pub time_constants_s: Vec<f64>,
    /// Number of internal integration steps per call (≥ 1).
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

    /// Advances `q` and `qd` (actual) by `dt_s` under command `qd_cmd`, with speed,
    /// acceleration and position limits applied at every internal step. Does not allocate.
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
