//! The isolation tests (step 8 of the module docs, and its whole-marker form in step 11): a
//! sphere on a thin cone has nothing beside it; a cap that fits a sphere on a flat face (a box
//! or cylinder top, a box corner, an edge, a wall) does.

use super::model::MarkerModel;
use super::params::DetectionParams;
use handover_core::{Point3, Vector3};

/// Height above the table (m) below which the whole-marker isolation test ignores points:
/// table points seen at grazing angles have centimetre noise and float above the cut.
const ISOLATION_TABLE_CLEARANCE_M: f64 = 0.03;

/// Whether `neighbours` points beside a fit of `fit_points` points is few enough:
/// at most `max(3, isolation_max_fraction · fit_points)`.
fn few_enough(neighbours: usize, fit_points: usize, params: &DetectionParams) -> bool {
    #[allow(clippy::cast_precision_loss)]
    let allowed = (params.isolation_max_fraction * fit_points as f64).max(3.0);
    #[allow(clippy::cast_precision_loss)]
    let too_many = neighbours as f64 > allowed;
    !too_many
}

/// Step 8: whether a sphere candidate of center `center` (sensor frame, m) and `inliers`
/// points is isolated in its cluster: at most `max(3, isolation_max_fraction · inliers)`
/// cluster points at horizontal distance `(r + 2τ, 4r]` from the center and height `[−r, 2r]`
/// relative to it (along the unit `up`). The band is narrow on purpose: table points seen at
/// grazing angles have centimetre noise, float above the table and can join a marker's cluster
/// without being beside its sphere.
pub(crate) fn sphere_is_isolated(
    points: &[Point3],
    cluster: &[usize],
    center: &Point3,
    up: &Vector3,
    r: f64,
    inliers: usize,
    params: &DetectionParams,
) -> bool {
    let tau = params.sphere_inlier_threshold_m;
    let neighbours = cluster
        .iter()
        .filter(|&&i| {
            let d = points[i] - center;
            let h = up.dot(&d);
            let horizontal = (d - up * h).norm();
            (-r..=2.0 * r).contains(&h) && horizontal > r + 2.0 * tau && horizontal <= 4.0 * r
        })
        .count();
    few_enough(neighbours, inliers, params)
}

/// The whole-marker form (step 11): whether at most `max(3, isolation_max_fraction · points)`
/// of `points_above_table` lie in a band `2 τ` to `2 τ + 2 r` outside the marker's local
/// radius `max(r, depth · tan α)` (sphere above, cone below), from `2 r` above the center down
/// to `ISOLATION_TABLE_CLEARANCE_M` (3 cm) above the table.
pub(crate) fn marker_is_isolated(
    points_above_table: &[Point3],
    center: &Point3,
    model: &MarkerModel,
    points: usize,
    params: &DetectionParams,
) -> bool {
    let (r, tau, cone) = (model.radius_m, model.tau_m, &model.cone);
    let up = cone.up;
    let beside = points_above_table
        .iter()
        .filter(|p| {
            let d = *p - center;
            let h = up.dot(&d);
            if h > 2.0 * r || h < -(cone.height_m - ISOLATION_TABLE_CLEARANCE_M) {
                return false;
            }
            let horizontal = (d - up * h).norm();
            let local = r.max(-h * cone.tan_half_angle);
            horizontal > local + 2.0 * tau && horizontal <= local + 2.0 * tau + 2.0 * r
        })
        .count();
    few_enough(beside, points, params)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Points of a flat face beside a sphere (a box top) break its isolation; the same points
    /// farther than 4 r do not.
    #[test]
    fn a_face_beside_the_sphere_breaks_isolation() {
        let (r, up) = (0.01, Vector3::y());
        let center = Point3::new(0.0, 0.0, 2.0);
        let params = DetectionParams::default();
        let face = |dx: f64| -> Vec<Point3> {
            (0..6)
                .map(|k| center + Vector3::new(dx, 0.0, 0.004 * f64::from(k)))
                .collect()
        };
        let beside = face(0.025);
        let idx: Vec<usize> = (0..beside.len()).collect();
        assert!(!sphere_is_isolated(
            &beside, &idx, &center, &up, r, 10, &params
        ));
        let far = face(0.05);
        assert!(sphere_is_isolated(&far, &idx, &center, &up, r, 10, &params));
    }
}
