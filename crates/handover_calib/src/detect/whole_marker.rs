//! Step 11 of the module docs: a marker fitted as a whole, sphere and cone together, with its
//! center at the known height. Also the fit of the guided search of [`crate::calibrate_sensor`]
//! for a marker the free detection missed (far away a sphere can show one or two points while
//! its cone shows several times as many).

use nalgebra::Matrix3;

use super::SphereFit;
use super::dedup::keep_most_points;
use super::isolation::marker_is_isolated;
use super::model::{HeightPrior, MarkerModel, horizontal_basis};
use super::params::DetectionParams;
use super::weights::surface_point_weight;
use crate::stats::huber_weight;
use handover_core::{Point3, Vector3};

/// Search radius of the whole-marker refit of step 11, in marker radii.
const MARKER_REFIT_SEARCH_RADII: f64 = 1.5;

/// Step of the start grid of [`fit_marker_near`] (m).
const GRID_STEP_M: f64 = 0.001;

/// Huber threshold of the whole-marker fit, in units of each point's σ.
const HUBER_K: f64 = 1.0;

/// Step 11: refits every candidate within `center_height_gate_m` of the known height as the
/// whole marker ([`fit_marker_near`] within `1.5 r`, at least as many points as the cap had
/// inliers and at least `min_sphere_inliers_with_height`), keeping its `free_radius_m`; the
/// others stay as they are, so clutter (a mug's rim) is not lifted to the markers' height.
/// Then [`keep_most_points`]. Without the cone geometry or the height prior the candidates
/// are returned unchanged.
pub(crate) fn refit_whole_markers(
    mut candidates: Vec<SphereFit>,
    points_above_table: &[Point3],
    r: f64,
    prior: Option<&HeightPrior>,
    params: &DetectionParams,
) -> Vec<SphereFit> {
    let Some(h) = prior.filter(|_| params.cone_base_radius_m.is_some()) else {
        return candidates;
    };
    for c in &mut candidates {
        if h.residual(&c.center_in_sensor).abs() > params.center_height_gate_m {
            continue;
        }
        let min_points = c.inliers.max(params.min_sphere_inliers_with_height);
        if let Some(m) = fit_marker_near(
            points_above_table,
            &c.center_in_sensor,
            r,
            h,
            params,
            MARKER_REFIT_SEARCH_RADII * r,
            min_points,
        ) {
            *c = SphereFit {
                free_radius_m: c.free_radius_m,
                ..m
            };
        }
    }
    keep_most_points(candidates, r)
}

/// Fits one marker (sphere and cone together, center at the known height) near a predicted
/// center (sensor frame, m). Requires the cone geometry (`cone_base_radius_m`) and the
/// height prior.
///
/// 1. The start is `predicted` moved along the table normal to the known height (callers gate
///    how far that may be); the points of `points_above_table` within
///    `search_radius_m + base radius + τ` of its axis and in the marker's height band are
///    examined ([`points_near_axis`]).
/// 2. A grid over horizontal offsets (1 mm steps within `search_radius_m`) at the known height
///    picks the start with the lowest MSAC cost ([`grid_start`]).
/// 3. Levenberg–Marquardt on the Huber cost of the points within τ there refines the center
///    ([`levenberg_marquardt`]).
/// 4. The result is `None` unless the center stays within `search_radius_m` of the start, at
///    least `min_points` points lie within τ of the marker, at least one of them on the sphere
///    or three on the cone, and the marker is isolated ([`marker_is_isolated`]).
///
/// The covariance is `s² (JᵀWJ)⁻¹` of the last step, `s²` the reduced χ² (at least 1); the
/// sphere points are the fit's inliers, `free_radius_m` is NaN.
pub(crate) fn fit_marker_near(
    points_above_table: &[Point3],
    predicted: &Point3,
    r: f64,
    prior: &HeightPrior,
    params: &DetectionParams,
    search_radius_m: f64,
    min_points: usize,
) -> Option<SphereFit> {
    let model = MarkerModel::new(r, Some(prior), params)?;
    let predicted = *predicted - model.cone.up * prior.residual(predicted);
    let near = points_near_axis(points_above_table, &predicted, &model, search_radius_m);
    if near.len() < min_points {
        return None;
    }
    let start = grid_start(&near, &predicted, &model, search_radius_m)?;
    let sigma0 = params.noise_floor_m;
    let weighted: Vec<(Point3, f64)> = near
        .iter()
        .filter_map(|p| {
            let (e, g) = model.residual(p, &start)?;
            (e.abs() < model.tau_m).then(|| (*p, surface_point_weight(p, &g, sigma0)))
        })
        .collect();
    let (c, normal_matrix) = levenberg_marquardt(&weighted, start, &model, prior);
    if (c - predicted).norm() > search_radius_m || !c.coords.iter().all(|v| v.is_finite()) {
        return None;
    }
    let split = MarkerPoints::classify(&near, &c, &model, sigma0);
    let total = split.sphere.len() + split.cone.len();
    if total < min_points || (split.sphere.is_empty() && split.cone.len() < 3) {
        return None;
    }
    if !marker_is_isolated(points_above_table, &c, &model, total, params) {
        return None;
    }
    #[allow(clippy::cast_precision_loss)]
    let dof = (total as f64 + 1.0 - 3.0).max(1.0);
    let cov = normal_matrix.try_inverse()? * (split.chi2 / dof).max(1.0);
    #[allow(clippy::cast_precision_loss)]
    let rms = (split.sum_sq / total as f64).sqrt();
    Some(SphereFit {
        center_in_sensor: c,
        radius_m: r,
        rms_m: rms,
        inliers: split.sphere.len(),
        free_radius_m: f64::NAN,
        center_covariance_m2: cov,
        inlier_points_in_sensor: split.sphere,
        height_prior: Some(*prior),
        cone_points_in_sensor: split.cone,
    })
}

/// The points of `points` within `search_radius_m + max(base radius, r) + τ` horizontally of
/// the axis through `start` and in the marker's height band: from `r + τ` above `start` down
/// to the table cut.
fn points_near_axis(
    points: &[Point3],
    start: &Point3,
    model: &MarkerModel,
    search_radius_m: f64,
) -> Vec<Point3> {
    let (r, tau, cone) = (model.radius_m, model.tau_m, &model.cone);
    let up = cone.up;
    let reach = search_radius_m + (cone.tan_half_angle * cone.height_m).max(r) + tau;
    points
        .iter()
        .copied()
        .filter(|p| {
            let d = p - start;
            let h = up.dot(&d);
            (d - up * h).norm() <= reach && h <= r + tau && h >= -model.lowest_m
        })
        .collect()
}

/// The grid start: of `predicted` and the points `predicted + a e1 + b e2` (1 mm steps,
/// within `search_radius_m`; `e1, e2` horizontal), the one with the lowest MSAC cost
/// `Σ min(e², τ²)` over `near`, `e` the whole-marker residual ([`MarkerModel::residual`]; a
/// point no surface can show costs τ²). Ties keep the earlier one.
fn grid_start(
    near: &[Point3],
    predicted: &Point3,
    model: &MarkerModel,
    search_radius_m: f64,
) -> Option<Point3> {
    let tau = model.tau_m;
    let cost = |c: &Point3| {
        near.iter()
            .map(|p| {
                model
                    .residual(p, c)
                    .map_or(tau * tau, |(e, _)| (e * e).min(tau * tau))
            })
            .sum::<f64>()
    };
    let (e1, e2) = horizontal_basis(&model.cone.up)?;
    #[allow(clippy::cast_possible_truncation)]
    let cells = (search_radius_m / GRID_STEP_M).ceil() as i64;
    let mut best = (cost(predicted), *predicted);
    for a in -cells..=cells {
        for b in -cells..=cells {
            #[allow(clippy::cast_precision_loss)]
            let offset = e1 * (a as f64 * GRID_STEP_M) + e2 * (b as f64 * GRID_STEP_M);
            if offset.norm() > search_radius_m {
                continue;
            }
            let c = predicted + offset;
            let k = cost(&c);
            if k < best.0 {
                best = (k, c);
            }
        }
    }
    Some(best.1)
}

/// The Huber cost (k = 1 σ) of the weighted points (point, weight `1/σ²`) for the marker
/// centered at `c`, plus the height prior `((n · c + d − h)/σ_h)²`; a point that no surface can
/// show costs as at τ.
fn huber_cost(
    weighted: &[(Point3, f64)],
    c: &Point3,
    model: &MarkerModel,
    prior: &HeightPrior,
) -> f64 {
    let wh = 1.0 / (prior.sigma_m * prior.sigma_m);
    weighted
        .iter()
        .map(|(p, w)| {
            let e = model.residual(p, c).map_or(model.tau_m, |(e, _)| e);
            let z = e.abs() * w.sqrt();
            // ρ(z) = z² inside k, 2 k z − k² beyond.
            if z <= HUBER_K {
                z * z
            } else {
                2.0 * HUBER_K * z - HUBER_K * HUBER_K
            }
        })
        .sum::<f64>()
        + prior.residual(c).powi(2) * wh
}

/// The normal equations `(JᵀWJ, JᵀWe)` of the whole-marker residuals at `c`, with the Huber
/// IRLS weights and the height prior. A point's residual is `e = f(p − c)`, so `∂e/∂c = −g`
/// (`g` the surface normal); the sign is folded into the step `δ = (JᵀWJ)⁻¹ JᵀWe`.
fn normal_equations(
    weighted: &[(Point3, f64)],
    c: &Point3,
    model: &MarkerModel,
    prior: &HeightPrior,
) -> (Matrix3<f64>, Vector3) {
    let up = model.cone.up;
    let wh = 1.0 / (prior.sigma_m * prior.sigma_m);
    let mut jtj = Matrix3::zeros();
    let mut jte = Vector3::zeros();
    for (p, w) in weighted {
        let Some((e, g)) = model.residual(p, c) else {
            continue;
        };
        let w = huber_weight(e, *w, HUBER_K);
        jtj += g * g.transpose() * w;
        jte += g * (e * w);
    }
    jtj += up * up.transpose() * wh;
    jte -= up * (prior.residual(c) * wh);
    (jtj, jte)
}

/// Levenberg–Marquardt from `start` on [`huber_cost`] (at most 40 steps; damping λ starts at
/// `10⁻³ trace(JᵀWJ)/3`, ÷3 after an accepted step, ×5 after a rejected one, ×10 if the damped
/// matrix is not positive definite). Returns the center and the last `JᵀWJ`. Plain
/// Gauss–Newton can run away: the front face of a thin cone constrains the axis across the
/// view only through its few silhouette points.
fn levenberg_marquardt(
    weighted: &[(Point3, f64)],
    start: Point3,
    model: &MarkerModel,
    prior: &HeightPrior,
) -> (Point3, Matrix3<f64>) {
    let mut c = start;
    let mut cost_c = huber_cost(weighted, &c, model, prior);
    let (mut normal_matrix, _) = normal_equations(weighted, &c, model, prior);
    let mut lambda = 1e-3 * normal_matrix.trace() / 3.0;
    for _ in 0..40 {
        let (jtj, jte) = normal_equations(weighted, &c, model, prior);
        normal_matrix = jtj;
        let Some(chol) = (jtj + Matrix3::identity() * lambda).cholesky() else {
            lambda *= 10.0;
            continue;
        };
        let delta = chol.solve(&jte);
        let trial = c + delta;
        let cost_trial = huber_cost(weighted, &trial, model, prior);
        if cost_trial < cost_c {
            c = trial;
            cost_c = cost_trial;
            lambda = (lambda / 3.0).max(1e-12);
            if delta.norm() < 1e-8 {
                break;
            }
        } else {
            lambda *= 5.0;
            if lambda > 1e12 * jtj.trace().max(1.0) {
                break;
            }
        }
    }
    (c, normal_matrix)
}

/// The points within τ of a fitted marker, split into sphere points ([`MarkerModel::on_sphere`])
/// and cone points, with `χ² = Σ w e²` (Fankhauser weights) and `Σ e²` over both.
#[derive(Debug)]
struct MarkerPoints {
    sphere: Vec<Point3>,
    cone: Vec<Point3>,
    chi2: f64,
    sum_sq: f64,
}

impl MarkerPoints {
    fn classify(near: &[Point3], c: &Point3, model: &MarkerModel, sigma0: f64) -> Self {
        let mut split = Self {
            sphere: Vec::new(),
            cone: Vec::new(),
            chi2: 0.0,
            sum_sq: 0.0,
        };
        for p in near {
            let Some((e, g)) = model.residual(p, c) else {
                continue;
            };
            if e.abs() >= model.tau_m {
                continue;
            }
            split.chi2 += surface_point_weight(p, &g, sigma0) * e * e;
            split.sum_sq += e * e;
            if model.on_sphere(p, c) {
                split.sphere.push(*p);
            } else {
                split.cone.push(*p);
            }
        }
        split
    }
}

#[cfg(test)]
mod tests {
    use super::super::model::tests::test_cone;
    use super::*;

    /// `fit_marker_near` finds a marker from its cone alone (the sphere hidden), starting 8 mm
    /// off, and finds nothing where there are no points.
    #[test]
    fn marker_fit_recovers_a_marker_from_its_cone() {
        let cone = test_cone();
        let r = 0.01;
        let center = Point3::new(0.2, -0.1, 2.3);
        // The table: the center is 0.1 m above it along `up`.
        let offset_m = cone.height_m - cone.up.dot(&center.coords);
        let prior = HeightPrior {
            normal: cone.up,
            offset_m,
            height_m: cone.height_m,
            sigma_m: 0.001,
        };
        let params = DetectionParams {
            cone_base_radius_m: Some(0.01),
            ..DetectionParams::default()
        };
        let e1 = cone.up.cross(&Vector3::x()).normalize();
        let e2 = cone.up.cross(&e1);
        // Front face of the cone (facing the sensor at the origin), noiseless.
        let mut points = Vec::new();
        for i in 0..12 {
            for j in 0..5 {
                let s = 0.025 + 0.005 * f64::from(i);
                let phi = -1.2 + 0.6 * f64::from(j);
                let towards = (-center.coords - cone.up * cone.up.dot(&-center.coords)).normalize();
                let side = cone.up.cross(&towards);
                let radial = towards * phi.cos() + side * phi.sin();
                points.push(center - cone.up * s + radial * (s * cone.tan_half_angle));
            }
        }
        let start = center + e1 * 0.006 + e2 * 0.005;
        let fit = fit_marker_near(&points, &start, r, &prior, &params, 0.012, 6).unwrap();
        assert!(
            (fit.center_in_sensor - center).norm() < 2e-4,
            "{:?}",
            fit.center_in_sensor - center
        );
        assert_eq!(fit.inliers, 0);
        assert!(fit.cone_points_in_sensor.len() >= 50);
        assert!(fit_marker_near(&[], &start, r, &prior, &params, 0.012, 6).is_none());
        // The same marker 0.2 m away along the table is not found from here.
        let far = start + e1 * 0.2;
        assert!(fit_marker_near(&points, &far, r, &prior, &params, 0.012, 6).is_none());
        // A wall of points beside the cone (a box face 25 mm from the axis) breaks isolation.
        let mut walled = points.clone();
        for i in 0..12 {
            for j in 0..8 {
                walled.push(
                    center + e1 * 0.025 + e2 * (-0.02 + 0.005 * f64::from(j))
                        - cone.up * (0.005 + 0.007 * f64::from(i)),
                );
            }
        }
        assert!(fit_marker_near(&walled, &start, r, &prior, &params, 0.012, 6).is_none());
        // The same wall 70 mm from the axis, outside the isolation band, does not.
        let wall_offset = e1 * 0.045;
        let far_wall: Vec<Point3> = walled
            .iter()
            .enumerate()
            .map(|(k, p)| {
                if k >= points.len() {
                    p + wall_offset
                } else {
                    *p
                }
            })
            .collect();
        assert!(fit_marker_near(&far_wall, &start, r, &prior, &params, 0.012, 6).is_some());
        // Without the cone geometry there is no marker model.
        let no_cone = DetectionParams::default();
        assert!(fit_marker_near(&points, &start, r, &prior, &no_cone, 0.012, 6).is_none());
    }
}
