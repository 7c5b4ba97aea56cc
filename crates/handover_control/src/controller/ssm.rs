//! The human's speeds, and ISO/TS 15066 speed-and-separation monitoring
//! of the final command (research reproduction, not a safety function).

use handover_core::{Point3, TimeNs, Vector3};
use handover_robot::{ArmData, ArmModel, point_jacobian};

use super::input::{ControllerInput, HumanSensing};
use super::output::{ClosestPair, ControllerOutput};
use super::state::ControllerState;
use crate::config::{SsmConfig, SsmMode};
use crate::terms::{protective_distance_m, ssm_speed_scale};

/// The human's speeds of this tick into `out.ssm`: the approach speed v_h at
/// `out.closest_pair` ([`human_approach_speed`], `assumed` m/s when not measurable) and the
/// hand's speed ([`hand_speed_m_s`]). Reads the previous samples in `state`; call
/// [`remember_human`] after it.
pub(super) fn human_speeds(
    state: &ControllerState,
    input: &ControllerInput<'_>,
    hand: Option<Point3>,
    assumed: f64,
    out: &mut ControllerOutput,
) {
    let (v_h, measured) = human_approach_speed(state, input, out.closest_pair, assumed);
    out.ssm.human_speed_m_s = v_h;
    out.ssm.human_speed_measured = measured;
    out.ssm.hand_speed_m_s = hand_speed_m_s(state, hand, input.time);
}

/// The human's approach speed v_h toward the robot at the closest pair (m/s, ≥ 0) and
/// whether it was measured: the displacement of the closest body point (the same segment
/// parameter on the body part's axis, now and at `state.previous_body`) over the time
/// between the two samples, projected on the direction body → link,
/// `v_h = max(0, (p_now − p_before)/Δt · (p_link − p_body)/|·|)`. `assumed` (m/s) when it
/// cannot be measured (no closest pair, no previous sample of that part, Δt ≤ 0).
pub(super) fn human_approach_speed(
    state: &ControllerState,
    input: &ControllerInput<'_>,
    closest: Option<ClosestPair>,
    assumed: f64,
) -> (f64, bool) {
    let Some(c) = closest else {
        return (assumed, false);
    };
    let Some((prev, t_prev)) = &state.previous_body else {
        return (assumed, false);
    };
    let dt = (input.time.0 - t_prev.0) as f64 * 1e-9;
    let k = c.part.index();
    let (Some(now), Some(before)) = (&input.body_capsules_in_world[k], &prev[k]) else {
        return (assumed, false);
    };
    if dt <= 0.0 {
        return (assumed, false);
    }
    let s = now.segment.closest_parameter(&c.on_body);
    let vel = (now.segment.at(s) - before.segment.at(s)) / dt;
    let toward = c.on_link - c.on_body;
    let nrm = toward.norm();
    if nrm < 1e-9 || !vel.iter().all(|x| x.is_finite()) {
        return (vel.norm(), true);
    }
    ((vel.dot(&toward) / nrm).max(0.0), true)
}

/// The hand's speed `|p_h − p_h,prev| / Δt` (m/s) from `state.previous_hand`; `None` on the
/// first sample or when Δt ≤ 0 (logged only).
pub(super) fn hand_speed_m_s(
    state: &ControllerState,
    hand: Option<Point3>,
    time: TimeNs,
) -> Option<f64> {
    let (h, (hp, tp)) = (hand?, state.previous_hand?);
    let dt = (time.0 - tp.0) as f64 * 1e-9;
    (dt > 0.0).then(|| (h - hp).norm() / dt)
}

/// Memory for the next tick: the hand (if any) and the body capsules with their time.
pub(super) fn remember_human(
    state: &mut ControllerState,
    input: &ControllerInput<'_>,
    hand: Option<Point3>,
) {
    if let Some(h) = hand {
        state.previous_hand = Some((h, input.time));
    }
    state.previous_body = Some((*input.body_capsules_in_world, input.time));
}

/// ISO/TS 15066 monitoring of the current `out.qd_cmd`: the robot's speed toward the human
/// at the closest pair, `v_r = max(0, (J_p q̇)·(p_body − p_link)/|·|)` (J_p the point
/// Jacobian of the link's closest point), S_p = [`protective_distance_m`]`(v_h, v_r)` with
/// `v_h = out.ssm.human_speed_m_s`, and the margin `d_min − S_p` (m). In `scale_speed` mode
/// the command is first scaled by [`ssm_speed_scale`] so that the margin stays ≥ 0.
/// Without a body only S_p(v_h, 0) is written. Returns the factor applied (1 = none).
///
/// Z_d is the measured human uncertainty when `sensing` gives one: `ssm_sigma_gain` × σ of
/// the closest body part (`config.human_uncertainty_m` when it gives none).
pub(super) fn separation_monitoring(
    out: &mut ControllerOutput,
    config: &SsmConfig,
    sensing: &HumanSensing<'_>,
    ssm_sigma_gain: f64,
    data: &mut ArmData,
    model: &ArmModel,
) -> f64 {
    let mut config = config.clone();
    if let (Some(sigmas), Some(c)) = (sensing.body_part_sigma_m, out.closest_pair) {
        config.human_uncertainty_m = ssm_sigma_gain * sigmas[c.part.index()];
    }
    let config = &config;
    let v_h = out.ssm.human_speed_m_s;
    let Some(c) = out.closest_pair else {
        out.ssm.protective_distance_m = protective_distance_m(config, v_h, 0.0);
        return 1.0;
    };
    let frame = model.capsules[c.link].frame;
    let jp = point_jacobian(model, data, frame, &c.on_link);
    let vel: Vector3 = jp * &out.qd_cmd;
    let toward = c.on_body - c.on_link;
    let nrm = toward.norm();
    let v_r = if nrm > 1e-9 {
        (vel.dot(&toward) / nrm).max(0.0)
    } else {
        vel.norm()
    };
    let mut scale = 1.0;
    if config.mode == SsmMode::ScaleSpeed {
        scale = ssm_speed_scale(config, c.distance_m, v_h, v_r);
        if scale < 1.0 {
            out.qd_cmd *= scale;
        }
    }
    let v_r = v_r * scale;
    out.ssm.robot_speed_m_s = v_r;
    out.ssm.scale = scale;
    out.ssm.protective_distance_m = protective_distance_m(config, v_h, v_r);
    out.ssm.margin_m = Some(c.distance_m - out.ssm.protective_distance_m);
    scale
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;
    use handover_core::{BodyPart, Capsule, Side};
    use handover_robot::forward_kinematics;

    fn input<'a>(
        body: &'a [Option<Capsule>; BodyPart::COUNT],
        time: TimeNs,
    ) -> ControllerInput<'a> {
        ControllerInput {
            q: &[],
            qd: &[],
            hand_in_world: None,
            body_capsules_in_world: body,
            receiving_side: Side::Right,
            time,
            dt_s: 1.0 / 30.0,
            sensing: HumanSensing::EXACT,
        }
    }

    fn pair() -> ClosestPair {
        ClosestPair {
            link: 0,
            part: BodyPart::Head,
            distance_m: 0.3,
            on_link: Point3::new(0.0, 0.0, 0.5),
            on_body: Point3::new(0.5, 0.0, 0.5),
        }
    }

    #[test]
    fn approach_speed_from_two_samples_toward_the_link() {
        let mut state = ControllerState::default();
        let mut before = [None; BodyPart::COUNT];
        let at = |x: f64| Capsule::new(Point3::new(x, -0.1, 0.5), Point3::new(x, 0.1, 0.5), 0.1);
        before[BodyPart::Head.index()] = Some(at(0.55));
        let mut now = [None; BodyPart::COUNT];
        now[BodyPart::Head.index()] = Some(at(0.5));
        // First sample: the assumed speed.
        let first = input(&before, TimeNs(0));
        assert_eq!(
            human_approach_speed(&state, &first, Some(pair()), 1.6),
            (1.6, false)
        );
        remember_human(&mut state, &first, Some(Point3::new(0.4, 0.0, 0.5)));
        // 0.05 m toward the link (−x) in 0.1 s: 0.5 m/s.
        let second = input(&now, TimeNs(100_000_000));
        let (v, measured) = human_approach_speed(&state, &second, Some(pair()), 1.6);
        assert!(measured);
        assert_relative_eq!(v, 0.5, epsilon = 1e-12);
        // Moving away counts as 0; no pair: assumed.
        let mut away = [None; BodyPart::COUNT];
        away[BodyPart::Head.index()] = Some(at(0.6));
        let third = input(&away, TimeNs(100_000_000));
        assert_eq!(
            human_approach_speed(&state, &third, Some(pair()), 1.6),
            (0.0, true)
        );
        assert_eq!(
            human_approach_speed(&state, &second, None, 1.6),
            (1.6, false)
        );
        // The hand: 0.1 m in 0.1 s.
        let h = Some(Point3::new(0.4, 0.1, 0.5));
        assert_relative_eq!(
            hand_speed_m_s(&state, h, TimeNs(100_000_000)).unwrap(),
            1.0,
            epsilon = 1e-12
        );
        assert_eq!(hand_speed_m_s(&state, h, TimeNs(0)), None);
        assert_eq!(hand_speed_m_s(&state, None, TimeNs(100_000_000)), None);
    }

    #[test]
    fn margin_is_separation_minus_s_p_and_scale_speed_keeps_it_non_negative() {
        // q = 0, joint 1 (about z) at 1 rad/s: the frame-1 point (0, 0.5, 0.3) moves at
        // z × p = (−0.5, 0, 0) m/s, straight toward a body point at −x: v_r = 0.5 m/s.
        let model = ArmModel::iiwa14();
        let mut data = model.new_data();
        forward_kinematics(&model, &mut data, &[0.0; 7]);
        let link = model.capsules.iter().position(|c| c.frame == 1).unwrap();
        let mut out = ControllerOutput::zeroed(7, model.capsules.len());
        out.qd_cmd[0] = 1.0;
        out.ssm.human_speed_m_s = 1.0;
        out.closest_pair = Some(ClosestPair {
            link,
            part: BodyPart::HandLeft,
            distance_m: 0.8,
            on_link: Point3::new(0.0, 0.5, 0.3),
            on_body: Point3::new(-0.8, 0.5, 0.3),
        });
        let mut config = SsmConfig::default();
        // T_r = 0.167 s, T_s = 0.25 s, Z_d + Z_r = 0.06 m:
        // S_p = 1.0 · 0.417 + 0.5 · 0.167 + 0.5 · 0.125 + 0.06 = 0.623 m.
        let scale = separation_monitoring(
            &mut out,
            &config,
            &HumanSensing::EXACT,
            2.0,
            &mut data,
            &model,
        );
        assert_eq!(scale, 1.0);
        assert_relative_eq!(out.ssm.robot_speed_m_s, 0.5, epsilon = 1e-12);
        assert_relative_eq!(out.ssm.protective_distance_m, 0.623, epsilon = 1e-12);
        assert_relative_eq!(out.ssm.margin_m.unwrap(), 0.8 - 0.623, epsilon = 1e-12);
        // 0.55 m only: 0.477 + 0.292 s v_r = 0.55 gives s = 0.073 / 0.146 = 0.5.
        config.mode = SsmMode::ScaleSpeed;
        out.closest_pair = out.closest_pair.map(|c| ClosestPair {
            distance_m: 0.55,
            ..c
        });
        let scale = separation_monitoring(
            &mut out,
            &config,
            &HumanSensing::EXACT,
            2.0,
            &mut data,
            &model,
        );
        assert_relative_eq!(scale, 0.5, epsilon = 1e-12);
        assert_relative_eq!(out.ssm.robot_speed_m_s, 0.25, epsilon = 1e-12);
        assert_relative_eq!(out.ssm.margin_m.unwrap(), 0.0, epsilon = 1e-12);
        assert_relative_eq!(out.qd_cmd[0], scale, epsilon = 1e-15);
        // Without a body: S_p(v_h, 0) only.
        out.closest_pair = None;
        out.ssm.margin_m = None;
        assert_eq!(
            separation_monitoring(
                &mut out,
                &config,
                &HumanSensing::EXACT,
                2.0,
                &mut data,
                &model
            ),
            1.0
        );
        assert_relative_eq!(out.ssm.protective_distance_m, 0.477, epsilon = 1e-12);
        assert_eq!(out.ssm.margin_m, None);
    }
}
