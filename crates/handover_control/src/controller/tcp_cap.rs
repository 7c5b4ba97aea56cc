//! The final TCP speed check, on the command and on the motion the servo will make
//! of it.

use handover_core::Vector3;
use handover_robot::{ArmData, ArmModel, forward_kinematics, jacobian_at_tip};
use nalgebra::{DVector, Matrix6xX, Vector6};

use super::input::ControllerInput;
use super::joint_limits::JointSpeedBounds;
use super::output::ControllerOutput;
use crate::config::ControllerParams;

/// Relative margin of the final TCP check (0.2 %), which absorbs the servo's convex blend
/// of the previous actual velocity (capped under the previous Jacobian) with the command.
pub const TCP_CAP_MARGIN: f64 = 0.002;

/// Bisection steps of the servo-aware scale (resolution 2⁻¹² of the start scale).
const BISECTION_STEPS: usize = 12;

/// The first-order servo of the arm as the TCP check predicts it (the model of
/// `handover_robot::FirstOrderServo`): over one tick Δt with α = exp(−Δt/τ), joint i moves at
///
/// ```text
/// v_i(s) = clamp(α q̇_meas,i + (1 − α) s q̇_cmd,i,  q̇_meas,i ± a_i Δt,  ±v_max,i)
/// ```
///
/// (each clamp only where the model has that limit).
#[derive(Debug, Clone, Copy)]
pub(super) struct ServoPrediction<'a> {
    /// The arm (its acceleration and speed limits).
    pub model: &'a ArmModel,
    /// q_meas (rad), the configuration at the start of the tick.
    pub q_meas: &'a [f64],
    /// q̇_meas (rad/s).
    pub qd_meas: &'a [f64],
    /// Δt (s).
    pub dt_s: f64,
    /// α = exp(−Δt/τ).
    pub alpha: f64,
    /// Deceleration (rad/s²) assumed for joints without an acceleration limit (coasting).
    pub fallback_acceleration_rad_s2: f64,
}

impl<'a> ServoPrediction<'a> {
    /// The servo of this tick: `model`, q, q̇ and Δt of `input`, τ =
    /// `params.servo_time_constant_s`, the fallback deceleration of `params.joint_limits`;
    /// `None` when τ = 0 (no prediction).
    pub(super) fn of_tick(
        model: &'a ArmModel,
        input: &ControllerInput<'a>,
        params: &ControllerParams,
    ) -> Option<Self> {
        (params.servo_time_constant_s > 0.0).then(|| Self {
            model,
            q_meas: input.q,
            qd_meas: input.qd,
            dt_s: input.dt_s,
            alpha: (-input.dt_s / params.servo_time_constant_s).exp(),
            fallback_acceleration_rad_s2: params.joint_limits.fallback_acceleration_rad_s2,
        })
    }

    /// `v(s)` for the command `qd_cmd` scaled by `s`, into `velocity` (rad/s).
    pub(super) fn velocity(&self, s: f64, qd_cmd: &DVector<f64>, velocity: &mut DVector<f64>) {
        let (alpha, dt) = (self.alpha, self.dt_s);
        for i in 0..self.qd_meas.len() {
            let lim = &self.model.joints[i].limits;
            let mut v = alpha * self.qd_meas[i] + (1.0 - alpha) * s * qd_cmd[i];
            if let Some(a) = lim.acceleration {
                v = v.clamp(self.qd_meas[i] - a * dt, self.qd_meas[i] + a * dt);
            }
            if let Some(vm) = lim.velocity {
                v = v.clamp(-vm, vm);
            }
            velocity[i] = v;
        }
    }

    /// The coasting command, for when even a zero command would exceed the cap (the servo's
    /// deceleration clamps would break the joint-speed cancellation of a near-singular
    /// motion): `q̇_cmd = c q̇_meas`, slowed down uniformly as fast as the acceleration limits
    /// allow (keeping the direction), `c = max(0, max_i 1 − a_i Δt / ((1 − α)|q̇_meas,i|))`,
    /// the least c the servo follows unclamped, and at most `cap / |(J q̇_meas)_lin|`;
    /// clamped into `bounds`. `buffer` is scratch (length dof).
    fn coast(
        &self,
        jacobian: &Matrix6xX<f64>,
        cap_m_s: f64,
        bounds: &JointSpeedBounds,
        buffer: &mut DVector<f64>,
        qd_cmd: &mut DVector<f64>,
    ) {
        let n = self.qd_meas.len();
        let mut c: f64 = 0.0;
        for i in 0..n {
            let a = self.model.joints[i]
                .limits
                .acceleration
                .unwrap_or(self.fallback_acceleration_rad_s2);
            let dv = (1.0 - self.alpha) * self.qd_meas[i].abs();
            if dv > 0.0 {
                c = c.max(1.0 - a * self.dt_s / dv);
            }
        }
        for i in 0..n {
            buffer[i] = self.qd_meas[i];
        }
        let meas = tcp_linear(jacobian, buffer).norm();
        if c * meas > cap_m_s {
            c = cap_m_s / meas;
        }
        for i in 0..n {
            qd_cmd[i] = (c * self.qd_meas[i])
                .clamp(bounds.lower_bound_rad_s[i], bounds.upper_bound_rad_s[i]);
        }
    }
}

/// The final check's preallocated buffers.
#[derive(Debug, Clone)]
pub(super) struct TcpCap {
    /// v(s), the predicted joint velocity (rad/s).
    predicted_qd: DVector<f64>,
    /// q + Δt v(s), the predicted configuration at the end of the tick (rad).
    predicted_end_q_rad: Vec<f64>,
    /// Kinematics at `predicted_end_q_rad`.
    predicted_end_data: ArmData,
}

impl TcpCap {
    /// Buffers for `model`.
    pub(super) fn new(model: &ArmModel) -> Self {
        Self {
            predicted_qd: DVector::zeros(model.dof()),
            predicted_end_q_rad: vec![0.0; model.dof()],
            predicted_end_data: model.new_data(),
        }
    }

    /// The final TCP check on the linear part of `J q̇` (null space and avoidance included),
    /// against the effective cap `v_cap = max_tcp_speed_m_s (1 − TCP_CAP_MARGIN)`:
    ///
    /// 1. the command itself: the largest `s ∈ [0, 1]` with `|(J s q̇_cmd)_lin| ≤ v_cap`;
    /// 2. with a servo model (`servo`, τ > 0), the motion it will cause: the largest
    ///    `s` (from step 1 down) with `max(|(J v(s))_lin|, |(J_end v(s))_lin|) ≤ v_cap`, J at
    ///    the start (`jacobian`, at q_meas) and at the predicted end `q + Δt v(s₁)` of the tick,
    ///    by 12 bisection steps when the clamps make v(s) non-affine. The chord the tool
    ///    travels in one tick is bounded by the largest |J v| along the way, so the cap holds
    ///    on the motion. If even `s = 0` exceeds it, the command becomes the coasting one
    ///    ([`ServoPrediction::coast`]).
    ///
    /// Scales `out.qd_cmd` (rad/s) by s when s < 1 and writes `out.terms.final_tcp_scale`
    /// (s) and `out.speed_capped` (coasting, or any of the TCP cap, joint-speed and final
    /// factors below 1).
    pub(super) fn check(
        &mut self,
        jacobian: &Matrix6xX<f64>,
        servo: Option<ServoPrediction<'_>>,
        max_tcp_speed_m_s: f64,
        bounds: &JointSpeedBounds,
        out: &mut ControllerOutput,
    ) {
        let qd_cmd = &mut out.qd_cmd;
        let cap_eff = max_tcp_speed_m_s * (1.0 - TCP_CAP_MARGIN);
        let b_cmd = tcp_linear(jacobian, qd_cmd);
        let mut scale = largest_scale(&Vector3::zeros(), &b_cmd, cap_eff);
        let mut coasting = false;
        if let Some(servo) = servo {
            let Self {
                predicted_qd,
                predicted_end_q_rad,
                predicted_end_data,
            } = self;
            servo.velocity(scale, qd_cmd, predicted_qd);
            for i in 0..servo.q_meas.len() {
                predicted_end_q_rad[i] = servo.q_meas[i] + predicted_qd[i] * servo.dt_s;
            }
            forward_kinematics(servo.model, predicted_end_data, predicted_end_q_rad);
            let j_end = jacobian_at_tip(servo.model, predicted_end_data);
            let predicted_speed = |s: f64, buf: &mut DVector<f64>, qd_cmd: &DVector<f64>| {
                servo.velocity(s, qd_cmd, buf);
                tcp_linear(jacobian, buf)
                    .norm()
                    .max(tcp_linear(j_end, buf).norm())
            };
            if predicted_speed(scale, predicted_qd, qd_cmd) > cap_eff {
                if predicted_speed(0.0, predicted_qd, qd_cmd) > cap_eff {
                    servo.coast(jacobian, cap_eff, bounds, predicted_qd, qd_cmd);
                    scale = 1.0;
                    coasting = true;
                } else {
                    let (mut lo, mut hi) = (0.0, scale);
                    for _ in 0..BISECTION_STEPS {
                        let mid = 0.5 * (lo + hi);
                        if predicted_speed(mid, predicted_qd, qd_cmd) <= cap_eff {
                            lo = mid;
                        } else {
                            hi = mid;
                        }
                    }
                    scale = lo;
                }
            }
        }
        out.terms.final_tcp_scale = scale;
        if scale < 1.0 {
            out.qd_cmd *= scale;
        }
        out.speed_capped = coasting
            || out.terms.tcp_cap_scale < 1.0
            || out.terms.joint_speed_scale < 1.0
            || out.terms.final_tcp_scale < 1.0;
    }
}

/// `(J q̇)_lin` (m/s).
fn tcp_linear(j: &Matrix6xX<f64>, qd: &DVector<f64>) -> Vector3 {
    let jq: Vector6<f64> = j * qd;
    Vector3::new(jq[0], jq[1], jq[2])
}

/// Largest `s ∈ [0, 1]` with `|a + s b| ≤ c` (0 if `|a| ≥ c` already): the positive root of
/// `|b|² s² + 2 a·b s + |a|² − c² = 0`.
fn largest_scale(a: &Vector3, b: &Vector3, c: f64) -> f64 {
    if (a + b).norm() <= c {
        return 1.0;
    }
    let aa = a.norm_squared();
    if aa >= c * c {
        return 0.0;
    }
    let bb = b.norm_squared();
    let ab = a.dot(b);
    // Its discriminant is > 0 since aa < c².
    let disc = (ab * ab - bb * (aa - c * c)).max(0.0);
    ((-ab + disc.sqrt()) / bb).clamp(0.0, 1.0)
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;
    use handover_robot::PAPER_Q0_RAD;

    #[test]
    fn largest_scale_closed_forms() {
        let b = Vector3::new(0.5, 0.0, 0.0);
        assert_relative_eq!(
            largest_scale(&Vector3::zeros(), &b, 0.25),
            0.5,
            epsilon = 1e-15
        );
        // 0.1 + 0.3 s = 0.25 → s = 0.5.
        let (a, b) = (Vector3::new(0.1, 0.0, 0.0), Vector3::new(0.3, 0.0, 0.0));
        assert_relative_eq!(largest_scale(&a, &b, 0.25), 0.5, epsilon = 1e-15);
        assert_eq!(largest_scale(&a, &Vector3::new(0.1, 0.0, 0.0), 0.25), 1.0);
        assert_eq!(largest_scale(&Vector3::new(0.3, 0.0, 0.0), &b, 0.25), 0.0);
    }

    #[test]
    fn servo_prediction_blends_and_clamps_at_the_acceleration_limit() {
        let model = ArmModel::iiwa14();
        let alpha = (-1.0f64 / 1.5).exp(); // Δt = 1/30 s, τ = 0.05 s.
        let mut qd_meas = [0.0; 7];
        qd_meas[0] = 0.5;
        qd_meas[1] = 1.0;
        let servo = ServoPrediction {
            model: &model,
            q_meas: &PAPER_Q0_RAD,
            qd_meas: &qd_meas,
            dt_s: 1.0 / 30.0,
            alpha,
            fallback_acceleration_rad_s2: 5.0,
        };
        let (cmd, mut v) = (DVector::zeros(7), DVector::zeros(7));
        servo.velocity(1.0, &cmd, &mut v);
        // Joint 1: 0.5 → 0.5 α = 0.257 (a change of 0.243 < a Δt = 8.57/30 = 0.286).
        assert_relative_eq!(v[0], 0.5 * alpha, epsilon = 1e-15);
        // Joint 2: 1.0 → α would be a change of 0.487 > 0.286: clamped at 1 − 0.286.
        assert_relative_eq!(v[1], 1.0 - 8.57 / 30.0, epsilon = 1e-12);
    }

    #[test]
    fn command_above_the_cap_is_scaled_to_the_effective_cap() {
        let model = ArmModel::iiwa14();
        let mut data = model.new_data();
        forward_kinematics(&model, &mut data, &PAPER_Q0_RAD);
        let jacobian = jacobian_at_tip(&model, &mut data).clone();
        let mut bounds = JointSpeedBounds::new(7);
        bounds.lower_bound_rad_s.fill(-1.0);
        bounds.upper_bound_rad_s.fill(1.0);
        let mut out = ControllerOutput::zeroed(7, model.capsules.len());
        out.qd_cmd[0] = 1.0; // Joint 1 about z at q0: the tool moves at r = |(x, y)| of the flange.
        let r = (0.082024f64.powi(2) * 2.0).sqrt();
        let mut cap = TcpCap::new(&model);
        cap.check(&jacobian, None, 0.05, &bounds, &mut out);
        let expected = 0.05 * (1.0 - TCP_CAP_MARGIN) / r;
        assert!(out.speed_capped);
        assert_relative_eq!(out.terms.final_tcp_scale, expected, epsilon = 1e-5);
        assert_relative_eq!(out.qd_cmd[0], expected, epsilon = 1e-5);
        // From rest, the servo reaches only (1 − α) of that: the command check governs.
        let qd_meas = [0.0; 7];
        let servo = ServoPrediction {
            model: &model,
            q_meas: &PAPER_Q0_RAD,
            qd_meas: &qd_meas,
            dt_s: 1.0 / 30.0,
            alpha: (-1.0f64 / 1.5).exp(),
            fallback_acceleration_rad_s2: 5.0,
        };
        let mut out2 = ControllerOutput::zeroed(7, model.capsules.len());
        out2.qd_cmd[0] = 1.0;
        cap.check(&jacobian, Some(servo), 0.05, &bounds, &mut out2);
        assert_eq!(out2.terms.final_tcp_scale, out.terms.final_tcp_scale);
        assert_eq!(out2.qd_cmd, out.qd_cmd);
        // Below the cap: untouched.
        let mut out3 = ControllerOutput::zeroed(7, model.capsules.len());
        out3.qd_cmd[0] = 0.1;
        cap.check(&jacobian, Some(servo), 0.05, &bounds, &mut out3);
        assert!(!out3.speed_capped);
        assert_eq!(out3.qd_cmd[0], 0.1);
    }
}
