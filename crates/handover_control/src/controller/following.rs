//! Table 1 line 6 (eqs. 3–4): the hand-following twist with the R_H stop.

use handover_core::{Point3, Twist, Vector3};

use super::kinematics::ToolPose;
use super::output::ControlTerms;
use super::state::ControllerState;
use crate::config::ControllerParams;
use crate::terms::{cap_norm, stop_offset_error};

/// Table 1 line 6: the following twist `v_f = C [e_p; e_o]` (m/s, rad/s) into
/// `terms.follow_twist`, with C = `params.gain_c_per_s` (1/s), `e_p = (d − R) ĥ` toward
/// `target` (the "target offset" form of the R_H stop, [`stop_offset_error`], with the stop
/// distance R = `stop_distance_m`: R_H + k σ_hand, or 0 in the retreat), e_o =
/// `tool.orientation_error`, and the linear part capped at `cap_m_s` keeping its direction
/// ([`cap_norm`]).
///
/// Returns the factor of the cap (1 when not capped).
pub(super) fn hand_following(
    params: &ControllerParams,
    stop_distance_m: f64,
    cap_m_s: f64,
    target: &Point3,
    tool: &ToolPose,
    terms: &mut ControlTerms,
) -> f64 {
    let e_p = stop_offset_error(target, &tool.position, stop_distance_m);
    let (linear, scale) = cap_norm(&(e_p * params.gain_c_per_s), cap_m_s);
    let angular = tool.orientation_error * params.gain_c_per_s;
    terms.follow_twist = Twist { linear, angular };
    scale
}

/// A hold's following term (`Gate::Hold`): of `terms.follow_twist` as [`hand_following`]
/// wrote it for `target` (m, world), the tool at `tool` (m, world) and the stop distance
/// R = `stop_distance_m` (m), only the back-off is kept: the linear part while
/// `d = |target − p_e| < R` (then `e_p = (d − R) ĥ` points away from the target); the
/// angular part, and the linear part otherwise, are zeroed. Returns true when a back-off is
/// left.
pub(super) fn back_off_only(
    stop_distance_m: f64,
    target: &Point3,
    tool: &Point3,
    terms: &mut ControlTerms,
) -> bool {
    terms.follow_twist.angular = Vector3::zeros();
    let d = (target - tool).norm();
    let backing_off = d < stop_distance_m && terms.follow_twist.linear.norm() > 0.0;
    if !backing_off {
        terms.follow_twist.linear = Vector3::zeros();
    }
    backing_off
}

/// Shortest duration (s) of the minimum-jerk profile's re-planned quintic.
pub const MINIMUM_JERK_MIN_DURATION_S: f64 = 0.2;

/// The minimum-jerk quintic's velocity `h` seconds into a movement of displacement `delta`
/// (m) over `duration` (s) that starts with velocity `v0` (m/s) and acceleration `a0` (m/s²)
/// and ends at rest (zero velocity and acceleration):
///
/// ```text
/// x(t) = v0 t + a0 t²/2 + c3 t³ + c4 t⁴ + c5 t⁵,
/// c3 = (20 Δ − 12 v0 D − 3 a0 D²) / (2 D³),
/// c4 = (−30 Δ + 16 v0 D + 3 a0 D²) / (2 D⁴),
/// c5 = (12 Δ − 6 v0 D − a0 D²) / (2 D⁵)
/// ```
///
/// (from rest, `Δ (10 τ³ − 15 τ⁴ + 6 τ⁵)`, Flash & Hogan 1985).
pub fn minimum_jerk_velocity(
    delta: &Vector3,
    v0: &Vector3,
    a0: &Vector3,
    duration: f64,
    h: f64,
) -> Vector3 {
    let d = duration;
    let c3 = (delta * 20.0 - v0 * (12.0 * d) - a0 * (3.0 * d * d)) / (2.0 * d.powi(3));
    let c4 = (delta * -30.0 + v0 * (16.0 * d) + a0 * (3.0 * d * d)) / (2.0 * d.powi(4));
    let c5 = (delta * 12.0 - v0 * (6.0 * d) - a0 * (d * d)) / (2.0 * d.powi(5));
    v0 + a0 * h + c3 * (3.0 * h * h) + c4 * (4.0 * h.powi(3)) + c5 * (5.0 * h.powi(4))
}

/// The `minimum_jerk` speed profile ([`crate::SpeedProfile::MinimumJerk`]): replaces the
/// linear part of `terms.follow_twist` by the velocity, one tick `dt_s` ahead, of the
/// minimum-jerk quintic ([`minimum_jerk_velocity`]) from the tool, with the last commanded
/// velocity and acceleration (`state.profile_*`), to the stop point `target − R ĥ` at rest,
/// over `D = max(0.2 s, 1.875 |Δ| / cap)`, capped at `cap_m_s`; remembers the new velocity
/// and acceleration.
pub(super) fn minimum_jerk_profile(
    state: &mut ControllerState,
    stop_distance_m: f64,
    cap_m_s: f64,
    target: &Point3,
    tool: &Point3,
    dt_s: f64,
    terms: &mut ControlTerms,
) {
    let delta = stop_offset_error(target, tool, stop_distance_m);
    let duration = (1.875 * delta.norm() / cap_m_s).max(MINIMUM_JERK_MIN_DURATION_S);
    let v0 = state.profile_velocity_m_s;
    let a0 = state.profile_acceleration_m_s2;
    let v = minimum_jerk_velocity(&delta, &v0, &a0, duration, dt_s);
    let (v, _) = cap_norm(&v, cap_m_s);
    state.profile_acceleration_m_s2 = (v - v0) / dt_s;
    state.profile_velocity_m_s = v;
    terms.follow_twist.linear = v;
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::controller::output::ControllerOutput;
    use approx::assert_relative_eq;
    use handover_core::{UnitQuaternion, Vector3};

    #[test]
    fn proportional_near_r_h_and_capped_far_away() {
        // Table 2: C = 10 1/s, v_max = 0.25 m/s, R_H = 0.1 m.
        let (params, ws) = (
            ControllerParams::default(),
            handover_core::Workspace::default(),
        );
        let (r_h, cap) = (ws.hand_stop_distance_m, params.max_tcp_speed_m_s);
        let mut terms = ControllerOutput::zeroed(7, 8).terms;
        let target = Point3::new(1.0, 0.0, 0.0);
        let at = |x: f64| ToolPose {
            position: Point3::new(x, 0.0, 0.0),
            rotation: UnitQuaternion::identity(),
            orientation_error: Vector3::new(0.0, 0.0, 0.01),
        };
        // 0.12 m from the hand: e_p = 0.02 m, v = 10 · 0.02 = 0.2 m/s (below the cap).
        let s = hand_following(&params, r_h, cap, &target, &at(0.88), &mut terms);
        let v = terms.follow_twist;
        assert_relative_eq!(v.linear, Vector3::new(0.2, 0.0, 0.0), epsilon = 1e-12);
        assert_relative_eq!(v.angular, Vector3::new(0.0, 0.0, 0.1), epsilon = 1e-15);
        assert_eq!(s, 1.0);
        // 1 m away: C (d − R_H) = 9 m/s, capped to 0.25 m/s (factor 0.25 / 9).
        let s = hand_following(&params, r_h, cap, &target, &at(0.0), &mut terms);
        let v = terms.follow_twist;
        assert_relative_eq!(v.linear, Vector3::new(0.25, 0.0, 0.0), epsilon = 1e-15);
        assert_relative_eq!(s, 0.25 / 9.0, epsilon = 1e-15);
        // The angular part is never capped.
        assert_relative_eq!(v.angular, Vector3::new(0.0, 0.0, 0.1), epsilon = 1e-15);
    }

    #[test]
    fn the_quintic_from_rest_is_minimum_jerk_and_meets_its_boundary_conditions() {
        let delta = Vector3::new(0.3, -0.1, 0.2);
        let z = Vector3::zeros();
        let d = 1.2;
        // From rest: v(t) = Δ (30 τ² − 60 τ³ + 30 τ⁴) / D.
        for k in 0..=10 {
            let t = d * k as f64 / 10.0;
            let tau = t / d;
            let expected =
                delta * ((30.0 * tau * tau - 60.0 * tau.powi(3) + 30.0 * tau.powi(4)) / d);
            assert_relative_eq!(
                minimum_jerk_velocity(&delta, &z, &z, d, t),
                expected,
                epsilon = 1e-12
            );
        }
        // With initial velocity and acceleration: v(0) = v0, v(D) = 0, and the position
        // (integrated numerically) reaches Δ.
        let (v0, a0) = (Vector3::new(0.1, 0.05, 0.0), Vector3::new(-0.2, 0.0, 0.3));
        assert_relative_eq!(
            minimum_jerk_velocity(&delta, &v0, &a0, d, 0.0),
            v0,
            epsilon = 1e-12
        );
        assert_relative_eq!(
            minimum_jerk_velocity(&delta, &v0, &a0, d, d),
            z,
            epsilon = 1e-12
        );
        let h = 1e-5;
        let a_num = (minimum_jerk_velocity(&delta, &v0, &a0, d, h)
            - minimum_jerk_velocity(&delta, &v0, &a0, d, 0.0))
            / h;
        assert_relative_eq!(a_num, a0, epsilon = 1e-3);
        let n = 20_000;
        let x: Vector3 = (0..n)
            .map(|i| {
                minimum_jerk_velocity(&delta, &v0, &a0, d, (i as f64 + 0.5) * d / n as f64)
                    * (d / n as f64)
            })
            .sum();
        assert_relative_eq!(x, delta, epsilon = 1e-8);
    }

    #[test]
    fn the_profile_starts_gently_peaks_near_the_cap_and_stays_under_it() {
        let mut state = ControllerState::default();
        let mut terms = ControllerOutput::zeroed(7, 8).terms;
        let target = Point3::new(0.6, 0.0, 0.0);
        let mut tool = Point3::new(0.0, 0.0, 0.0);
        let dt = 1.0 / 30.0;
        let mut speeds = Vec::new();
        for _ in 0..150 {
            minimum_jerk_profile(&mut state, 0.1, 0.25, &target, &tool, dt, &mut terms);
            let v = terms.follow_twist.linear;
            tool += v * dt;
            speeds.push(v.norm());
        }
        assert!(speeds[0] < 0.02, "{}", speeds[0]);
        let peak = speeds.iter().copied().fold(0.0, f64::max);
        assert!(peak <= 0.25 + 1e-12 && peak > 0.2, "{peak}");
        assert!((tool.x - 0.5).abs() < 0.005, "{}", tool.x);
        assert!(*speeds.last().unwrap() < 0.01);
    }
}
