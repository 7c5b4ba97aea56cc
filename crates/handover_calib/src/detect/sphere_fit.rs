//! Sphere primitives and the fixed-radius fit (steps 5–7 of the module docs use them).
//!
//! A sphere `‖p − c‖ = r` written out is `x² + y² + z² + D x + E y + F z + G = 0` with
//! `c = −(D, E, F)/2` and `r² = ‖c‖² − G`: linear in `(D, E, F, G)`, so 4 points determine it
//! and more points give a linear least-squares problem (the "algebraic" fit). On a small cap the
//! radius and the center's distance along the view ray move the visible surface almost the same
//! way, so a free-radius fit trades one for the other and noise biases both; the center
//! therefore comes from the fit with the radius fixed at the known value.

use nalgebra::{Matrix3, Matrix4, Vector4};

use super::model::{HeightPrior, residual, visible_residual};
use super::params::DetectionParams;
use super::weights::point_weight;
use crate::stats::mad_outlier_limit;
use handover_core::{Point3, Vector3};

/// The sphere through 4 points (sensor frame, m): `(center, radius)` from the 4 × 4 linear
/// system of the algebraic form (module docs). `None` if the points are coplanar or the
/// radius is not real.
pub(crate) fn sphere_from_4(p: [&Point3; 4]) -> Option<(Point3, f64)> {
    let mut a = Matrix4::zeros();
    let mut b = Vector4::zeros();
    for (k, q) in p.iter().enumerate() {
        a[(k, 0)] = q.x;
        a[(k, 1)] = q.y;
        a[(k, 2)] = q.z;
        a[(k, 3)] = 1.0;
        b[k] = -q.coords.norm_squared();
    }
    let x = a.lu().solve(&b)?;
    let c = Point3::new(-x[0] / 2.0, -x[1] / 2.0, -x[2] / 2.0);
    let r2 = c.coords.norm_squared() - x[3];
    (r2 > 0.0 && r2.is_finite()).then(|| (c, r2.sqrt()))
}

/// Least-squares algebraic sphere (free radius) through `points[idx]`, at least 4: the normal
/// equations of the algebraic form, solved by Cholesky. Biased on a cap; diagnosis only.
pub(crate) fn sphere_algebraic(points: &[Point3], idx: &[usize]) -> Option<(Point3, f64)> {
    if idx.len() < 4 {
        return None;
    }
    let mut ata = Matrix4::zeros();
    let mut atb = Vector4::zeros();
    for &i in idx {
        let q = points[i];
        let row = Vector4::new(q.x, q.y, q.z, 1.0);
        ata += row * row.transpose();
        atb += row * (-q.coords.norm_squared());
    }
    let x = ata.cholesky()?.solve(&atb);
    let c = Point3::new(-x[0] / 2.0, -x[1] / 2.0, -x[2] / 2.0);
    let r2 = c.coords.norm_squared() - x[3];
    (r2 > 0.0 && r2.is_finite()).then(|| (c, r2.sqrt()))
}

/// The center of the sphere of radius `r` through 3 points: the triangle's circumcenter
/// `cc` moved by `±sqrt(r² − ρ²)` along the triangle's normal (ρ the circumradius); of the two
/// solutions the one farther from the sensor (the origin), since the visible cap faces the
/// sensor. `None` for a degenerate triangle or ρ > r.
pub(crate) fn sphere_from_3_fixed(p: [&Point3; 3], r: f64) -> Option<Point3> {
    let (a, b, c) = (p[0], p[1], p[2]);
    let ab = b - a;
    let ac = c - a;
    let n = ab.cross(&ac);
    let n2 = n.norm_squared();
    if n2 < 1e-14 {
        return None;
    }
    // Circumcenter of the triangle.
    let cc = a + (ac.norm_squared() * n.cross(&ab) + ab.norm_squared() * ac.cross(&n)) / (2.0 * n2);
    let rho2 = (cc - a).norm_squared();
    if rho2 > r * r {
        return None;
    }
    let h = (r * r - rho2).sqrt();
    let n_unit = n / n2.sqrt();
    let c1 = cc + n_unit * h;
    let c2 = cc - n_unit * h;
    Some(if c1.coords.norm() > c2.coords.norm() {
        c1
    } else {
        c2
    })
}

/// Gauss–Newton on `Σ w_i (‖p_i − c‖ − r)²` over `points[idx]` with `r` fixed, from `start`,
/// plus `((n · c + d − h)/σ_h)²` with a height `prior`. Returns the center (sensor frame, m) and
/// its covariance (m²) `s² (Σ w_i u_i u_iᵀ + n nᵀ/σ_h²)⁻¹`, `s²` the reduced χ² (at least 1).
///
/// Notation: `u_i = (p_i − c)/‖p_i − c‖`, `e_i = ‖p_i − c‖ − r`; the step solves
/// `(Σ w_i u_i u_iᵀ) δ = Σ w_i e_i u_i`, limited to `r`, then `c ← c + δ` (at most 30 steps).
/// The weights `w_i` ([`point_weight`], noise floor `sigma0`) are those of `start` and stay
/// fixed: weights that follow the moving center reward moving so that disagreeing points look
/// grazing, and the fit runs away. Needs 3 points, 2 with the prior.
pub(crate) fn fixed_radius_fit(
    points: &[Point3],
    idx: &[usize],
    start: Point3,
    r: f64,
    sigma0: f64,
    prior: Option<&HeightPrior>,
) -> Option<(Point3, Matrix3<f64>)> {
    if idx.len() < if prior.is_some() { 2 } else { 3 } {
        return None;
    }
    let mut c = start;
    let mut normal_matrix = Matrix3::zeros();
    let weights: Vec<f64> = idx
        .iter()
        .map(|&i| point_weight(&points[i], &start, sigma0))
        .collect();
    for _ in 0..30 {
        let mut jtj = Matrix3::zeros();
        let mut jte = Vector3::zeros();
        for (&i, &w) in idx.iter().zip(&weights) {
            let p = &points[i];
            let d = p - c;
            let dist = d.norm();
            if dist < 1e-9 {
                continue;
            }
            let u = d / dist;
            jtj += u * u.transpose() * w;
            jte += u * ((dist - r) * w);
        }
        if let Some(h) = prior {
            let wh = 1.0 / (h.sigma_m * h.sigma_m);
            jtj += h.normal * h.normal.transpose() * wh;
            jte -= h.normal * (h.residual(&c) * wh);
        }
        let damping = 1e-9 * jtj.trace();
        let step = (jtj + Matrix3::identity() * damping)
            .cholesky()?
            .solve(&jte);
        // Limit the step: a cap with few points can make the first steps large.
        let step = if step.norm() > r {
            step * (r / step.norm())
        } else {
            step
        };
        c += step;
        normal_matrix = jtj;
        if step.norm() < 1e-8 {
            break;
        }
    }
    let mut chi2 = 0.0;
    for (&i, &w) in idx.iter().zip(&weights) {
        chi2 += w * residual(&points[i], &c, r).powi(2);
    }
    let mut observations = idx.len() as f64;
    if let Some(h) = prior {
        chi2 += (h.residual(&c) / h.sigma_m).powi(2);
        observations += 1.0;
    }
    let dof = (observations - 3.0).max(1.0);
    let s2 = (chi2 / dof).max(1.0);
    let cov = normal_matrix.try_inverse()? * s2;
    c.coords.iter().all(|v| v.is_finite()).then_some((c, cov))
}

/// Fixed-radius refit of pooled points (for example one marker's inliers from many frames of a
/// static scene; sensor frame, m), starting at `start`: Gauss–Newton as in step 6 of the module
/// docs (with the height `prior` if given and `start` is within `center_height_gate_m` of it),
/// then twice the robust rejection of step 7 (keep the visible points within
/// `max(3 σ_MAD, min_outlier_threshold_m)`) and a refit. Returns the center (m) and its
/// covariance (m²), or `None` if too few points remain or the normal equations are singular.
pub fn refit_fixed_radius(
    points_in_sensor: &[Point3],
    start: Point3,
    radius_m: f64,
    prior: Option<&HeightPrior>,
    params: &DetectionParams,
) -> Option<(Point3, Matrix3<f64>)> {
    let all: Vec<usize> = (0..points_in_sensor.len()).collect();
    let prior = prior.filter(|h| h.residual(&start).abs() <= params.center_height_gate_m);
    let (mut center, mut cov) = fixed_radius_fit(
        points_in_sensor,
        &all,
        start,
        radius_m,
        params.noise_floor_m,
        prior,
    )?;
    for _ in 0..2 {
        let mut abs_res: Vec<f64> = all
            .iter()
            .map(|&i| residual(&points_in_sensor[i], &center, radius_m).abs())
            .collect();
        let limit = mad_outlier_limit(&mut abs_res, params.min_outlier_threshold_m);
        let kept: Vec<usize> = all
            .iter()
            .copied()
            .filter(|&i| visible_residual(&points_in_sensor[i], &center, radius_m).abs() <= limit)
            .collect();
        let (c, cv) = fixed_radius_fit(
            points_in_sensor,
            &kept,
            center,
            radius_m,
            params.noise_floor_m,
            prior,
        )?;
        center = c;
        cov = cv;
    }
    Some((center, cov))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn on_sphere(c: Point3, r: f64) -> impl Fn(f64, f64) -> Point3 {
        move |a: f64, b: f64| c + Vector3::new(a.cos() * b.sin(), a.sin() * b.sin(), -b.cos()) * r
    }

    #[test]
    fn sphere_primitives_are_exact() {
        let c = Point3::new(0.1, -0.2, 2.0);
        let r = 0.01;
        let on = on_sphere(c, r);
        let p = [on(0.0, 0.3), on(1.0, 0.8), on(2.5, 0.5), on(4.0, 1.1)];
        let (c4, r4) = sphere_from_4([&p[0], &p[1], &p[2], &p[3]]).unwrap();
        assert!((c4 - c).norm() < 1e-9 && (r4 - r).abs() < 1e-9);
        let c3 = sphere_from_3_fixed([&p[0], &p[1], &p[2]], r).unwrap();
        assert!((c3 - c).norm() < 1e-9, "far-side solution");
        let pts: Vec<Point3> = (0..20)
            .map(|k| on(f64::from(k), 0.2 + 0.04 * f64::from(k)))
            .collect();
        let idx: Vec<usize> = (0..pts.len()).collect();
        let (cf, _) = fixed_radius_fit(
            &pts,
            &idx,
            c + Vector3::new(0.003, -0.002, 0.004),
            r,
            0.0005,
            None,
        )
        .unwrap();
        assert!((cf - c).norm() < 1e-9);
        let (ca, ra) = sphere_algebraic(&pts, &idx).unwrap();
        assert!((ca - c).norm() < 1e-9 && (ra - r).abs() < 1e-9);
    }

    /// The pooled refit recovers the center of an exact cap with one gross outlier, and the
    /// height prior it is given moves the center onto the known height.
    #[test]
    fn pooled_refit_rejects_an_outlier_and_uses_the_prior() {
        let c = Point3::new(-0.05, 0.1, 2.2);
        let r = 0.01;
        let on = on_sphere(c, r);
        let mut pts: Vec<Point3> = (0..30)
            .map(|k| on(0.7 * f64::from(k), 0.15 + 0.03 * f64::from(k)))
            .collect();
        pts.push(on(1.0, 0.5) - Vector3::z() * 0.01);
        let params = DetectionParams::default();
        let start = c + Vector3::new(0.002, 0.001, -0.002);
        let (fit, _) = refit_fixed_radius(&pts, start, r, None, &params).unwrap();
        assert!((fit - c).norm() < 1e-9, "{:?}", fit - c);
        // A prior 0.5 mm above the true height, σ 0.01 mm: the center follows it.
        let prior = HeightPrior {
            normal: Vector3::y(),
            offset_m: 0.0,
            height_m: c.y + 0.0005,
            sigma_m: 1e-5,
        };
        let (lifted, _) = refit_fixed_radius(&pts, start, r, Some(&prior), &params).unwrap();
        assert!((lifted.y - prior.height_m).abs() < 5e-5, "{}", lifted.y);
    }
}
