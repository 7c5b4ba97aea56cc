//! Table 1 line 7: the repulsion of every link, and the collision-avoidance
//! velocity of the tool (Melchiorre et al. 2018, §3.2).

use handover_core::{Point3, Vector3};

use super::output::{ClosestPair, ControllerOutput, LinkTerm};
use crate::config::{AvoidanceConfig, AvoidanceMode, RepulsionLaw};

/// The repulsion of each link from its closest body part (`closest_per_link[l]`, see the
/// distances stage): with `d` its surface distance (m) and `n̂ = (p_link − p_body) / |·|`,
/// `links[l] = { d, v_rep(d), n̂ }` when `d` is below the law's influence distance (2ρ for
/// Flacco's sigmoid, d₀ for Khatib's) and the axes do not touch (`|·| > 1e-9` m); otherwise
/// `{ d, 0, 0 }`, and `{ ∞, 0, 0 }` without a body part. `v_rep` (m/s) is
/// [`RepulsionLaw::speed`].
pub(super) fn link_repulsions(
    law: &RepulsionLaw,
    closest_per_link: &[Option<ClosestPair>],
    links: &mut [LinkTerm],
) {
    let influence = law.influence_distance_m();
    for (term, best) in links.iter_mut().zip(closest_per_link) {
        *term = LinkTerm::NONE;
        let Some(b) = best else { continue };
        term.distance_m = b.distance_m;
        let dir = b.on_link - b.on_body;
        let nrm = dir.norm();
        if b.distance_m < influence && nrm > 1e-9 {
            term.repulsion_m_s = law.speed(b.distance_m);
            term.direction = dir / nrm;
        }
    }
}

/// Table 1 line 7: the tool's repulsive linear velocity `ṗ_ea = v_rep(d_tool) n̂` (m/s,
/// world) from the tool capsule's term `out.terms.links[tool_capsule]`, into
/// `out.terms.avoidance_velocity_m_s` (also returned); zero in mode `off` or without a tool
/// capsule.
///
/// With `approach_priority_in_hand_over_zone` and the hand inside the hand-over zone
/// (`out.in_hand_over_zone`), the component against the approach direction
/// `ĥ = (target − p_e) / |·|` is dropped, `ṗ_ea ← ṗ_ea − min(0, ṗ_ea·ĥ) ĥ`, so the body may
/// steer the tool but not hold it short of R_H (see
/// [`AvoidanceConfig::approach_priority_in_hand_over_zone`]).
pub(super) fn tool_avoidance_velocity(
    config: &AvoidanceConfig,
    tool_capsule: Option<usize>,
    target: &Point3,
    tool_position: &Point3,
    out: &mut ControllerOutput,
) -> Vector3 {
    let mut avoid = Vector3::zeros();
    if config.mode != AvoidanceMode::Off
        && let Some(t) = tool_capsule
    {
        let term = out.terms.links[t];
        avoid = term.direction * term.repulsion_m_s;
        if config.approach_priority_in_hand_over_zone
            && out.in_hand_over_zone
            && let Some(h_hat) = nalgebra::Unit::try_new(target - tool_position, 1e-9)
        {
            let against = avoid.dot(&h_hat);
            if against < 0.0 {
                avoid -= h_hat.into_inner() * against;
            }
        }
    }
    out.terms.avoidance_velocity_m_s = avoid;
    avoid
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;
    use handover_core::BodyPart;

    #[test]
    fn link_terms_follow_the_law_inside_the_influence_distance_only() {
        let law = RepulsionLaw::default(); // Flacco: v(ρ/2 = 0.2 m) = V_max / 2 = 0.125 m/s.
        let pair = |d: f64| ClosestPair {
            link: 0,
            part: BodyPart::Head,
            distance_m: d,
            on_link: Point3::new(0.0, 0.0, 1.0),
            on_body: Point3::new(0.0, 0.0, 1.0 - d - 0.1),
        };
        let closest = [Some(pair(0.2)), Some(pair(0.85)), None];
        let mut links = [LinkTerm::default(); 3];
        link_repulsions(&law, &closest, &mut links);
        assert_relative_eq!(links[0].repulsion_m_s, 0.125, epsilon = 1e-12);
        assert_relative_eq!(links[0].direction, Vector3::z(), epsilon = 1e-12);
        assert_eq!(links[0].distance_m, 0.2);
        // Beyond 2ρ = 0.8 m: the distance is reported, nothing repels.
        assert_eq!((links[1].distance_m, links[1].repulsion_m_s), (0.85, 0.0));
        assert_eq!(links[1].direction, Vector3::zeros());
        assert_eq!(links[2], LinkTerm::NONE);
    }

    #[test]
    fn tool_velocity_drops_only_the_part_against_the_approach_in_the_zone() {
        let config = AvoidanceConfig::default();
        let mut out = ControllerOutput::zeroed(7, 2);
        // Tool capsule 1: 0.2 m/s along (−0.6, 0.8, 0); the hand is along +x.
        out.terms.links[1] = LinkTerm {
            distance_m: 0.1,
            repulsion_m_s: 0.2,
            direction: Vector3::new(-0.6, 0.8, 0.0),
        };
        let (target, tool) = (Point3::new(1.0, 0.0, 0.0), Point3::origin());
        let avoid = |config: &AvoidanceConfig, zone: bool, out: &mut ControllerOutput| {
            out.in_hand_over_zone = zone;
            let v = tool_avoidance_velocity(config, Some(1), &target, &tool, out);
            assert_eq!(v, out.terms.avoidance_velocity_m_s);
            v
        };
        let outside = avoid(&config, false, &mut out);
        assert_relative_eq!(outside, Vector3::new(-0.12, 0.16, 0.0), epsilon = 1e-15);
        let inside = avoid(&config, true, &mut out);
        assert_relative_eq!(inside, Vector3::new(0.0, 0.16, 0.0), epsilon = 1e-15);
        // Pointing along the approach: kept whole.
        out.terms.links[1].direction = Vector3::x();
        let along = avoid(&config, true, &mut out);
        assert_relative_eq!(along, Vector3::new(0.2, 0.0, 0.0), epsilon = 1e-15);
        let off = AvoidanceConfig {
            mode: AvoidanceMode::Off,
            ..config.clone()
        };
        assert_eq!(avoid(&off, false, &mut out), Vector3::zeros());
        let none = tool_avoidance_velocity(&config, None, &target, &tool, &mut out);
        assert_eq!(none, Vector3::zeros());
    }
}
