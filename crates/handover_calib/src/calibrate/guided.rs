//! Step 2b of the module docs: the guided search for one marker the free detection missed.

use nalgebra::{Matrix3, Unit};

use super::identify::{FrameMarkers, identify};
use super::params::CalibParams;
use crate::cloud::PointCloud;
use crate::detect::{HeightPrior, SphereFit, crop, fit_marker_near, points_above};
use crate::layout::MarkerLayout;
use handover_core::{Point3, Vector3};

/// Which markers the sides `(d12, d13, d23)` join, as 0-based indices.
const SIDE_INDICES: [(usize, usize); 3] = [(0, 1), (0, 2), (1, 2)];

/// The guided search: one marker is missing, and a pair of candidates matches one side of the
/// layout. For each such pair and both orders, [`predict_third`] gives the missing center and
/// [`fit_marker_near`] fits the sphere and its cone there within `guided_search_radius_m`, with
/// at least `guided_min_points` points; the find must have nothing standing on it
/// ([`uncovered`]), must not be one of the pair (3 r) and must pass [`identify`] as a triple.
/// Exactly one distinct success (3 r apart) is kept; none or several give `None`, and the
/// caller reports the marker as missing. Needs the table (`table`: normal towards the sensor,
/// offset `d`, sensor frame) and a search radius > 0.
pub(crate) fn guided_search(
    frame: usize,
    cloud: &PointCloud,
    candidates: &[SphereFit],
    table: Option<(Unit<Vector3>, f64)>,
    layout: &MarkerLayout,
    params: &CalibParams,
) -> Option<FrameMarkers> {
    if params.guided_search_radius_m <= 0.0 {
        return None;
    }
    let (n, offset) = table?;
    let n = n.into_inner();
    let det = &params.detection;
    let prior = HeightPrior {
        normal: n,
        offset_m: offset,
        height_m: det.center_height_m.unwrap_or(layout.cone.height_m),
        sigma_m: det.center_height_sigma_m,
    };
    // The detection's crop, then the points above the table cut.
    let above = points_above(
        &crop(&cloud.points_in_sensor, det),
        &n,
        offset,
        det.plane_distance_threshold_m,
    );
    let apart = 3.0 * layout.marker_radius_m;
    let layout_sides = layout.distances.as_array();
    let mut found: Vec<(FrameMarkers, Point3)> = Vec::new();
    for i in 0..candidates.len() {
        for j in 0..candidates.len() {
            if i == j {
                continue;
            }
            let (ci, cj) = (
                candidates[i].center_in_sensor,
                candidates[j].center_in_sensor,
            );
            for (q, &(a, b)) in SIDE_INDICES.iter().enumerate() {
                if ((cj - ci).norm() - layout_sides[q]).abs() > params.max_side_error_m {
                    continue;
                }
                // i is marker a, j is marker b.
                let Some(predicted) = predict_third(&ci, &cj, (a, b), &n, layout) else {
                    continue;
                };
                let Some(fit) = fit_marker_near(
                    &above,
                    &predicted,
                    layout.marker_radius_m,
                    &prior,
                    det,
                    params.guided_search_radius_m,
                    params.guided_min_points,
                )
                .filter(|f| {
                    uncovered(
                        f,
                        &above,
                        &n,
                        layout.marker_radius_m,
                        det.sphere_inlier_threshold_m,
                    )
                }) else {
                    continue;
                };
                let center = fit.center_in_sensor;
                // Not one of the candidates already used.
                if (center - ci).norm() < apart || (center - cj).norm() < apart {
                    continue;
                }
                let triple = [candidates[i].clone(), candidates[j].clone(), fit];
                if let Ok(markers) = identify(frame, &triple, layout, params)
                    && !found.iter().any(|(_, c)| (c - center).norm() < apart)
                {
                    found.push((markers, center));
                }
            }
        }
    }
    (found.len() == 1).then(|| found.swap_remove(0).0)
}

/// Where the third marker must be (sensor frame, m) when `ci` is marker `a` and `cj` marker
/// `b` (0-based): the layout turned about the table normal `n` (which is the jig's z) so that
/// the horizontal direction from `a` to `b` matches, `c_k = c_i + R (P_k − P_a)` with
/// `R = [x̂_s, n × x̂_s, n] [x̂_m, ẑ × x̂_m, ẑ]ᵀ`, `x̂` the horizontal unit directions from `a`
/// to `b` in the sensor and the jig frame. `None` if either direction is vertical.
fn predict_third(
    ci: &Point3,
    cj: &Point3,
    (a, b): (usize, usize),
    n: &Vector3,
    layout: &MarkerLayout,
) -> Option<Point3> {
    let in_marker_frame = layout.centers_in_marker_frame();
    let k = 3 - a - b;
    let horizontal = |v: Vector3, up: &Vector3| (v - up * up.dot(&v)).try_normalize(1e-9);
    let xs = horizontal(cj - ci, n)?;
    let xm = horizontal(in_marker_frame[b] - in_marker_frame[a], &Vector3::z())?;
    let sensor_axes = Matrix3::from_columns(&[xs, n.cross(&xs), *n]);
    let marker_axes = Matrix3::from_columns(&[xm, Vector3::z().cross(&xm), Vector3::z()]);
    let rotation = sensor_axes * marker_axes.transpose();
    Some(ci + rotation * (in_marker_frame[k] - in_marker_frame[a]))
}

/// Nothing stands on a marker: no point of `above` within `r + τ` of the fit's vertical axis
/// (along `n`) from `r + 2 τ` to 0.1 m above its center (a post or an edge taller than the
/// spheres fails).
fn uncovered(fit: &SphereFit, above: &[Point3], n: &Vector3, r: f64, tau: f64) -> bool {
    let c = fit.center_in_sensor;
    !above.iter().any(|p| {
        let d = p - c;
        let h = n.dot(&d);
        h > r + 2.0 * tau && h < 0.1 && (d - n * h).norm() < r + tau
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::detect::{DetectionParams, detect_marker_candidates};
    use crate::render::{RenderParams, render_marker_cloud};
    use rand::SeedableRng;
    use rand_chacha::ChaCha8Rng;

    /// The prediction of the third center is exact for the layout's own triangle, from either
    /// pair and order.
    #[test]
    fn the_third_center_is_predicted_from_any_pair() {
        let layout = MarkerLayout::default();
        let sensor_from_marker_frame =
            handover_core::Pose::new(Vector3::new(0.1, -0.2, 2.0), Vector3::new(2.5, 0.3, -0.4));
        let c = layout
            .centers_in_marker_frame()
            .map(|p| sensor_from_marker_frame * p);
        let n = sensor_from_marker_frame.rotation * Vector3::z();
        for (a, b) in [(0, 1), (1, 0), (0, 2), (2, 0), (1, 2), (2, 1)] {
            let k = 3 - a - b;
            let predicted = predict_third(&c[a], &c[b], (a, b), &n, &layout).unwrap();
            assert!((predicted - c[k]).norm() < 1e-12, "{a}{b}");
        }
    }

    /// The guided search finds a marker the candidates lack, from the other two and the
    /// table, and finds nothing where the marker's points are gone.
    #[test]
    fn guided_search_finds_the_missing_marker() {
        let layout = MarkerLayout::default();
        let world_from_sensor = crate::look_at(
            &Point3::new(-0.6, 0.7, 1.1),
            &Point3::new(0.45, -0.1, 0.1),
            &Vector3::z(),
        )
        .unwrap();
        let cloud = render_marker_cloud(
            &layout,
            &world_from_sensor,
            &RenderParams::default(),
            &mut ChaCha8Rng::seed_from_u64(8),
        );
        let detection = DetectionParams {
            center_height_m: Some(layout.cone.height_m),
            cone_base_radius_m: Some(layout.cone.base_radius_m),
            ..DetectionParams::default()
        };
        detection.validate().unwrap();
        let params = CalibParams {
            detection: detection.clone(),
            ..CalibParams::default()
        };
        let found = detect_marker_candidates(&cloud, layout.marker_radius_m, &detection).unwrap();
        let table = found.table_normal_in_sensor.zip(found.table_offset_m);
        let truth: Vec<Point3> = layout
            .centers_in_world()
            .iter()
            .map(|c| world_from_sensor.inverse() * c)
            .collect();
        let others: Vec<SphereFit> = found
            .candidates
            .iter()
            .filter(|c| (c.center_in_sensor - truth[1]).norm() > 0.03)
            .cloned()
            .collect();
        assert!(identify(0, &others, &layout, &params).is_err());
        let markers = guided_search(0, &cloud, &others, table, &layout, &params).unwrap();
        for (fit, t) in markers.fits.iter().zip(&truth) {
            assert!((fit.center_in_sensor - t).norm() < 0.005);
        }
        // Remove marker 2 and its cone from the cloud: nothing to find.
        let up = world_from_sensor.inverse().rotation * Vector3::z();
        let stripped = PointCloud::new(
            cloud
                .points_in_sensor
                .iter()
                .copied()
                .filter(|p| {
                    let d = p - truth[1];
                    (d - up * up.dot(&d)).norm() > 0.03
                })
                .collect(),
        );
        assert!(guided_search(0, &stripped, &others, table, &layout, &params).is_none());
        let disabled = CalibParams {
            guided_search_radius_m: 0.0,
            ..params
        };
        assert!(guided_search(0, &cloud, &others, table, &layout, &disabled).is_none());
    }
}
