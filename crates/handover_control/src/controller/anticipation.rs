//! The predictive mode's approach (beyond the paper, its future work): where the tool goes
//! while the hand-over is not declared, from the reach prediction (`crate::predict`).

use handover_core::{ControlStatus, Point3, Workspace};

use super::gating::Gate;
use crate::config::ControllerParams;
use crate::predict::ReachPredictor;

/// What the anticipation reads besides the predictor and the parameters.
#[derive(Debug, Clone, Copy)]
pub(super) struct AnticipationInput<'a> {
    /// The sensed hand (m, world).
    pub hand: &'a Point3,
    /// The tool p_e (m, world).
    pub tool: &'a Point3,
    /// `R_H + k σ_hand` (m).
    pub stop_distance_m: f64,
    /// The approach's TCP cap of this tick, `v_max s(σ_hand)` (m/s).
    pub cap_m_s: f64,
    /// p_h ∈ V_OS.
    pub in_operational_space: bool,
    /// The sensed body's smallest distance to a link (m; the receiving hand and forearm
    /// excluded inside V_MP), `None` without a body.
    pub min_body_distance_m: Option<f64>,
}

/// The predictive approach, in this order (the first that applies):
/// 1. the sensed hand inside a meeting sphere V_MP, or within `stop distance + guard_m` of
///    the tool: `follow_hand` (the reactive law on the sensed hand; the prediction never
///    holds the tool in the hand's way), or `Brake(OutsideOperationalSpace)` if p_h ∉ V_OS;
/// 2. a prediction naming a meeting sphere whose meeting volume (the spheres connected to it
///    by overlaps) has a posterior `volume_confidence` ≥ `min_confidence`, and the sensed
///    body at least `body_guard_m` from every link: follow the predicted hand-over point
///    `target_m` (the posterior mean over that volume) to the stop distance
///    `R_H + k σ_hand + prediction_margin_m` at the approach's cap;
/// 3. p_h ∈ V_OS and the body at least `body_guard_m` away: `follow_hand`, as the reactive
///    law;
/// 4. otherwise (the person in view but not reaching toward a meeting sphere, or the body
///    near the arm): the ready point `ready_point_m`, at `ready_speed_m_s` (at the approach's
///    cap when the body is near), or `Brake(OutsideOperationalSpace)` once within
///    `phases.home_tolerance_m` of it.
pub(super) fn anticipate(
    predictor: &ReachPredictor,
    params: &ControllerParams,
    workspace: &Workspace,
    input: &AnticipationInput<'_>,
    follow_hand: Gate,
) -> Gate {
    let pr = &params.predictive;
    let hand_or_brake = || {
        if input.in_operational_space {
            follow_hand
        } else {
            Gate::Brake(ControlStatus::OutsideOperationalSpace)
        }
    };
    let in_meeting_sphere = workspace
        .meeting_spheres
        .iter()
        .any(|s| s.contains(input.hand));
    let near_tool = (input.hand - input.tool).norm() < input.stop_distance_m + pr.guard_m;
    if in_meeting_sphere || near_tool {
        return hand_or_brake();
    }
    let body_clear = input
        .min_body_distance_m
        .is_none_or(|d| d >= pr.body_guard_m);
    if let Some(p) = predictor.prediction()
        && p.meeting_sphere.is_some()
        && p.volume_confidence >= pr.min_confidence
        && body_clear
    {
        return Gate::Follow {
            target: p.target_m,
            stop_distance_m: input.stop_distance_m + pr.prediction_margin_m,
            cap_m_s: input.cap_m_s,
            retreating: false,
            predicted: true,
        };
    }
    if input.in_operational_space && body_clear {
        return follow_hand;
    }
    let ready = Point3::from(pr.ready_point_m);
    if (input.tool - ready).norm() <= params.phases.home_tolerance_m {
        return Gate::Brake(ControlStatus::OutsideOperationalSpace);
    }
    Gate::Follow {
        target: ready,
        stop_distance_m: 0.0,
        // Back to the ready point at the approach's cap when the body came close, gently
        // otherwise.
        cap_m_s: if body_clear {
            pr.ready_speed_m_s.min(input.cap_m_s)
        } else {
            input.cap_m_s
        },
        retreating: false,
        predicted: true,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::config::{ControllerConfig, ControllerMode, PredictiveConfig};
    use handover_core::Vector3;

    fn params() -> ControllerParams {
        ControllerParams::try_from(ControllerConfig {
            mode: ControllerMode::Predictive,
            ..ControllerConfig::default()
        })
        .unwrap()
    }

    /// A predictor fed an exact minimum-jerk reach toward sphere `i` up to `fraction` of it.
    fn predictor_toward(ws: &Workspace, i: usize, fraction: f64) -> ReachPredictor {
        let mut p = ReachPredictor::default();
        let c = ws.meeting_spheres[i].center_m;
        let start = c + Vector3::new(0.40, 0.15 * c.y.signum(), -0.40);
        let cfg = PredictiveConfig::default();
        for k in 0..=((0.5 + fraction) * 30.0) as usize {
            let t = k as f64 / 30.0;
            let s = crate::predict::minimum_jerk_fraction(t - 0.5);
            p.observe(t, Some(start + (c - start) * s), &ws.meeting_spheres, &cfg);
        }
        p
    }

    fn input<'a>(hand: &'a Point3, tool: &'a Point3, in_os: bool) -> AnticipationInput<'a> {
        AnticipationInput {
            hand,
            tool,
            stop_distance_m: 0.12,
            cap_m_s: 0.25,
            in_operational_space: in_os,
            min_body_distance_m: None,
        }
    }

    #[test]
    fn each_rule_in_order() {
        let (ws, p) = (Workspace::default(), params());
        let ready = Point3::from(p.predictive.ready_point_m);
        let follow = Gate::Follow {
            target: Point3::origin(),
            stop_distance_m: 0.12,
            cap_m_s: 0.25,
            retreating: false,
            predicted: false,
        };
        let idle = ReachPredictor::default();
        // A resting hand outside V_OS: at the ready point, hold; elsewhere, go there slowly.
        let far = Point3::new(1.1, 0.3, 0.15);
        let g = anticipate(&idle, &p, &ws, &input(&far, &ready, false), follow);
        assert_eq!(g, Gate::Brake(ControlStatus::OutsideOperationalSpace));
        let off = ready + Vector3::new(0.0, 0.0, 0.2);
        let g = anticipate(&idle, &p, &ws, &input(&far, &off, false), follow);
        assert!(
            matches!(g, Gate::Follow { target, stop_distance_m, cap_m_s, predicted: true, .. }
                if target == ready && stop_distance_m == 0.0 && cap_m_s == 0.1),
            "{g:?}"
        );
        // A confident prediction: its hand-over point at the stop distance plus the margin.
        let pred = predictor_toward(&ws, 1, 0.5);
        let pr = *pred.prediction().unwrap();
        assert_eq!(pr.meeting_sphere, Some(1));
        let g = anticipate(&pred, &p, &ws, &input(&far, &ready, false), follow);
        assert!(
            matches!(g, Gate::Follow { target, stop_distance_m, predicted: true, .. }
                if target == pr.target_m && (stop_distance_m - 0.14).abs() < 1e-12),
            "{g:?}"
        );
        // The hand inside a meeting sphere, or near the tool: the sensed hand wins.
        let in_mp = ws.meeting_spheres[0].center_m;
        assert_eq!(
            anticipate(&pred, &p, &ws, &input(&in_mp, &ready, true), follow),
            follow
        );
        let near = ready + Vector3::new(0.2, 0.0, 0.0);
        assert_eq!(
            anticipate(&pred, &p, &ws, &input(&near, &ready, true), follow),
            follow
        );
        assert_eq!(
            anticipate(&pred, &p, &ws, &input(&near, &ready, false), follow),
            Gate::Brake(ControlStatus::OutsideOperationalSpace)
        );
        // No confident prediction and the hand in V_OS: the reactive law.
        let mid = Point3::new(0.75, 0.0, 0.45);
        assert_eq!(
            anticipate(&idle, &p, &ws, &input(&mid, &ready, true), follow),
            follow
        );
    }
}
