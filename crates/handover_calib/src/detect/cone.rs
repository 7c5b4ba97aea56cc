//! Step 10 of the module docs: the points on the visible face of a marker's cone.

use super::SphereFit;
use super::model::{HeightPrior, MarkerModel};
use super::params::DetectionParams;
use handover_core::Point3;

/// The points of `points_above_table` (sensor frame, m) on the visible face of the cone below
/// the sphere center `center`: depth below the apex in `(r + 2 τ, height − table cut)` (clear
/// of the sphere and of the table cut), within τ of the cone surface ([`super::model::Cone::residual`]),
/// surface normal facing the sensor. Empty without a cone geometry or a height prior. All
/// points above the table are searched, not only the sphere's cluster: the sphere hides the top
/// of its cone from a sensor that looks down on it, so cap and cone usually form separate
/// clusters.
pub(crate) fn cone_points(
    points_above_table: &[Point3],
    center: &Point3,
    prior: Option<&HeightPrior>,
    r: f64,
    params: &DetectionParams,
) -> Vec<Point3> {
    let Some(model) = MarkerModel::new(r, prior, params) else {
        return Vec::new();
    };
    let (cone, tau) = (model.cone, model.tau_m);
    points_above_table
        .iter()
        .copied()
        .filter(|p| {
            let s = cone.depth_below(p, center);
            if !(s > r + 2.0 * tau && s < model.lowest_m) {
                return false;
            }
            cone.residual(p, center)
                .is_some_and(|(e, g)| e.abs() < tau && g.dot(&(-p.coords)) > 0.0)
        })
        .collect()
}

/// Step 10: fills each candidate's `cone_points_in_sensor` with [`cone_points`] below its
/// center.
pub(crate) fn attach_cone_points(
    candidates: &mut [SphereFit],
    points_above_table: &[Point3],
    r: f64,
    prior: Option<&HeightPrior>,
    params: &DetectionParams,
) {
    for c in candidates {
        c.cone_points_in_sensor =
            cone_points(points_above_table, &c.center_in_sensor, prior, r, params);
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use handover_core::Vector3;

    /// Of points on the cone's front face, its back face, the sphere and off the surface, only
    /// the front-face points between the sphere and the table cut are kept.
    #[test]
    fn only_front_face_points_below_the_sphere_are_kept() {
        let up = Vector3::y();
        let center = Point3::new(0.0, 0.0, 2.0);
        let prior = HeightPrior {
            normal: up,
            offset_m: 0.1 - center.y,
            height_m: 0.1,
            sigma_m: 0.001,
        };
        let params = DetectionParams {
            cone_base_radius_m: Some(0.01),
            ..DetectionParams::default()
        };
        // tan α = 0.1: the face is ρ = 0.1 s.
        let at = |s: f64, towards: f64| center - up * s + Vector3::z() * (towards * 0.1 * s);
        let points = vec![
            at(0.05, -1.0),                       // front face: kept
            at(0.05, 1.0),                        // back face: facing away
            at(0.01, -1.0),                       // within r + 2 τ of the center
            at(0.095, -1.0),                      // below the table cut (0.1 − 0.01)
            at(0.05, -1.0) - Vector3::z() * 0.01, // 10 mm off the face
        ];
        let kept = cone_points(&points, &center, Some(&prior), 0.01, &params);
        assert_eq!(kept, vec![points[0]]);
        assert!(cone_points(&points, &center, None, 0.01, &params).is_empty());
    }
}
