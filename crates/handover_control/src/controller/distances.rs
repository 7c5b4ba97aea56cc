//! Robot-link against body-part distances (input of the collision avoidance,
//! Table 1 line 7, and of the separation monitoring).

use handover_core::geometry::closest_points_segment_segment;
use handover_core::{BodyPart, Capsule, Point3, Segment, Side};

use super::input::ControllerInput;
use super::output::{ClosestPair, ControllerOutput};

/// The link–body distances of this tick: [`closest_body_pairs`] of the arm's capsules
/// `link_capsules` and `input.body_capsules_in_world`, the receiving limb
/// (`input.receiving_side`) exempt while `out.in_hand_over_zone`. Writes
/// `closest_per_link`, `out.closest_pair` and `out.min_body_distance_m` (m).
pub(super) fn link_body_distances(
    link_capsules: &[Capsule],
    input: &ControllerInput<'_>,
    closest_per_link: &mut [Option<ClosestPair>],
    out: &mut ControllerOutput,
) {
    let exempt = out.in_hand_over_zone.then_some(input.receiving_side);
    let body = input.body_capsules_in_world;
    let closest = closest_body_pairs(link_capsules, body, exempt, closest_per_link);
    out.closest_pair = closest;
    out.min_body_distance_m = closest.map(|c| c.distance_m);
}

/// For every link capsule `l` (m, world), the closest body part: exact segment–segment
/// closest points of the two axes (Ericson 2005, *Real-Time Collision Detection*, §5.1.9),
/// surface distance `d = |p_link − p_body| − r_link − r_body` (m, negative = overlap),
/// written to `closest_per_link[l]` (`None` when no body part is tracked). Returns the pair
/// of smallest `d` over all links (the first one on ties).
///
/// `exempt_side`: the receiving hand and forearm of this side are left out (the caller
/// passes it while the hand is inside the hand-over zone). A body part is skipped without
/// the exact query when the bounding spheres of the two axes prove it cannot beat the
/// link's best so far: `|c_l − c_b| − h_l − h_b − r_l − r_b ≥ d_best` (centers `c`, half
/// lengths `h`), a lower bound of `d`.
pub(super) fn closest_body_pairs(
    link_capsules: &[Capsule],
    body_capsules: &[Option<Capsule>; BodyPart::COUNT],
    exempt_side: Option<Side>,
    closest_per_link: &mut [Option<ClosestPair>],
) -> Option<ClosestPair> {
    let mut closest: Option<ClosestPair> = None;
    for (l, cap) in link_capsules.iter().enumerate() {
        let mut best: Option<ClosestPair> = None;
        for (k, body) in body_capsules.iter().enumerate() {
            let Some(body) = body else { continue };
            let part = BodyPart::ALL[k];
            if exempt_side.is_some_and(|side| part.is_receiving_limb(side)) {
                continue;
            }
            if let Some(b) = best {
                let (ca, ha) = center_half_length(&cap.segment);
                let (cb, hb) = center_half_length(&body.segment);
                let lower = (ca - cb).norm() - ha - hb - cap.radius_m - body.radius_m;
                if lower >= b.distance_m {
                    continue;
                }
            }
            let cp = closest_points_segment_segment(&cap.segment, &body.segment);
            let d = cp.distance_m - cap.radius_m - body.radius_m;
            if d.is_finite() && best.is_none_or(|b| d < b.distance_m) {
                best = Some(ClosestPair {
                    link: l,
                    part,
                    distance_m: d,
                    on_link: cp.on_first,
                    on_body: cp.on_second,
                });
            }
        }
        closest_per_link[l] = best;
        if let Some(b) = best
            && closest.is_none_or(|c| b.distance_m < c.distance_m)
        {
            closest = Some(b);
        }
    }
    closest
}

/// Centre and half length of a segment (m).
fn center_half_length(s: &Segment) -> (Point3, f64) {
    (nalgebra::center(&s.a, &s.b), 0.5 * (s.b - s.a).norm())
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;

    #[test]
    fn crossing_axes_give_the_closed_form_distance_and_points() {
        // Link: the z axis from 0 to 1 m, radius 0.05. Forearm: along y at x = 0.5, z = 0.5,
        // radius 0.1: d = 0.5 − 0.15 = 0.35 m between (0, 0, 0.5) and (0.5, 0, 0.5).
        let link = [Capsule::new(
            Point3::origin(),
            Point3::new(0.0, 0.0, 1.0),
            0.05,
        )];
        let mut body = [None; BodyPart::COUNT];
        let forearm = Capsule::new(Point3::new(0.5, -1.0, 0.5), Point3::new(0.5, 1.0, 0.5), 0.1);
        body[BodyPart::ForearmRight.index()] = Some(forearm);
        // A far part (pruned by the bounding spheres) and a nearer one that is exempt.
        let far = Capsule::new(Point3::new(5.0, 0.0, 0.0), Point3::new(5.0, 0.0, 1.0), 0.1);
        body[BodyPart::Head.index()] = Some(far);
        let hand = Capsule::new(Point3::new(0.2, 0.0, 0.5), Point3::new(0.2, 0.0, 0.5), 0.05);
        body[BodyPart::HandLeft.index()] = Some(hand);
        let mut per_link = [None];
        let c = closest_body_pairs(&link, &body, Some(Side::Left), &mut per_link).unwrap();
        assert_eq!(per_link[0], Some(c));
        assert_eq!((c.link, c.part), (0, BodyPart::ForearmRight));
        assert_relative_eq!(c.distance_m, 0.35, epsilon = 1e-12);
        assert_relative_eq!(c.on_link, Point3::new(0.0, 0.0, 0.5), epsilon = 1e-12);
        assert_relative_eq!(c.on_body, Point3::new(0.5, 0.0, 0.5), epsilon = 1e-12);
        // Not exempt, the left hand is closest: 0.2 − 0.1 = 0.1 m.
        let c = closest_body_pairs(&link, &body, None, &mut per_link).unwrap();
        assert_eq!(c.part, BodyPart::HandLeft);
        assert_relative_eq!(c.distance_m, 0.1, epsilon = 1e-12);
        // No body: nothing.
        let none = [None; BodyPart::COUNT];
        assert_eq!(closest_body_pairs(&link, &none, None, &mut per_link), None);
        assert_eq!(per_link[0], None);
    }
}
