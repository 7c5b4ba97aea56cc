//! Rigid-frame geometry: the marker frame from three centers, least-squares rigid registration
//! (Kabsch with the reflection fix), and a look-at helper for sensor poses.
//!
//! All quantities SI (metres, radians).

use nalgebra::{Matrix3, Rotation3, Translation3, Unit};

use crate::error::CalibError;
use handover_core::{Point3, Pose, UnitQuaternion, Vector3};

/// Smallest accepted side length and triangle height (m) for a frame from three points.
const MIN_FRAME_EXTENT_M: f64 = 1e-6;

/// The frame defined by three points (the jig frame F_M of [`crate::layout`]):
///
/// ```text
/// origin O = P1,   x = (P2 − P1)/‖P2 − P1‖,   z = x × (P3 − P1) normalised,   y = z × x
/// ```
///
/// Returns `points_from_frame` (the frame's pose in the points' frame): a point `q` given in
/// the new frame maps to `R q + O` with `R = [x y z]` (columns).
///
/// # Errors
/// [`CalibError::Degenerate`] when the points are (nearly) coincident or collinear.
///
/// # Examples
/// ```
/// use handover_calib::frame_from_three_points;
/// use handover_core::Point3;
/// let f = frame_from_three_points(
///     &Point3::new(1.0, 0.0, 0.0), &Point3::new(2.0, 0.0, 0.0), &Point3::new(1.0, 1.0, 0.0)).unwrap();
/// assert!((f.translation.vector.x - 1.0).abs() < 1e-12);
/// assert!(f.rotation.angle() < 1e-12); // x along +x, z up: the identity rotation
/// ```
pub fn frame_from_three_points(p1: &Point3, p2: &Point3, p3: &Point3) -> Result<Pose, CalibError> {
    let x = Unit::try_new(p2 - p1, MIN_FRAME_EXTENT_M).ok_or_else(|| CalibError::Degenerate {
        reason: "markers 1 and 2 coincide".to_owned(),
    })?;
    let z = Unit::try_new(x.cross(&(p3 - p1)), MIN_FRAME_EXTENT_M * MIN_FRAME_EXTENT_M)
        .ok_or_else(|| CalibError::Degenerate {
            reason: "the three markers are collinear".to_owned(),
        })?;
    let y = z.cross(&x);
    let rotation = Rotation3::from_matrix_unchecked(Matrix3::from_columns(&[
        x.into_inner(),
        y,
        z.into_inner(),
    ]));
    Ok(Pose::from_parts(
        Translation3::from(p1.coords),
        UnitQuaternion::from_rotation_matrix(&rotation),
    ))
}

/// Result of a least-squares rigid registration.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RigidFit {
    /// The transform that maps source points onto target points: `target ≈ target_from_source · source`.
    pub target_from_source: Pose,
    /// Root-mean-square distance between mapped source points and target points (m).
    pub rms_m: f64,
}

/// Least-squares rigid registration (Kabsch 1976; Arun, Huang & Blostein 1987), with the
/// reflection fix of Umeyama (1991):
///
/// ```text
/// c_a, c_b = centroids;   H = Σ (a_i − c_a)(b_i − c_b)ᵀ = U S Vᵀ
/// R = V diag(1, 1, d) Uᵀ,  d = sign det(V Uᵀ)   (the sign flip is on the smallest singular value)
/// t = c_b − R c_a
/// ```
///
/// Minimises Σ ‖R a_i + t − b_i‖² over proper rotations. With three points (always coplanar)
/// the naive `V Uᵀ` is a reflection about half the time; the fix recomputes `R` with the
/// diagonal sign matrix (a common bug is to flip a row of `Vᵀ` after `R` was formed and not
/// recompute it).
///
/// # Errors
/// [`CalibError::Degenerate`] with fewer than three pairs, different lengths, or collinear points.
///
/// # Examples
/// ```
/// use handover_calib::kabsch;
/// use handover_core::{Point3, Pose, Vector3};
/// let target_from_source = Pose::new(Vector3::new(0.1, 0.2, 0.3), Vector3::new(0.0, 0.0, 1.0));
/// let src = [Point3::origin(), Point3::new(1.0, 0.0, 0.0), Point3::new(0.0, 2.0, 0.0)];
/// let dst: Vec<_> = src.iter().map(|p| target_from_source * p).collect();
/// let fit = kabsch(&src, &dst).unwrap();
/// assert!(fit.rms_m < 1e-12);
/// assert!((fit.target_from_source.rotation.angle() - 1.0).abs() < 1e-12);
/// ```
#[allow(non_snake_case)] // H, U, V, R as in the formula.
pub fn kabsch(source: &[Point3], target: &[Point3]) -> Result<RigidFit, CalibError> {
    if source.len() != target.len() {
        return Err(CalibError::Degenerate {
            reason: format!(
                "registration needs pairs: {} source points, {} target points",
                source.len(),
                target.len()
            ),
        });
    }
    if source.len() < 3 {
        return Err(CalibError::Degenerate {
            reason: format!("registration needs at least 3 pairs, got {}", source.len()),
        });
    }
    let n = source.len() as f64;
    let c_a = source.iter().fold(Vector3::zeros(), |s, p| s + p.coords) / n;
    let c_b = target.iter().fold(Vector3::zeros(), |s, p| s + p.coords) / n;
    let mut H = Matrix3::zeros();
    for (a, b) in source.iter().zip(target) {
        H += (a.coords - c_a) * (b.coords - c_b).transpose();
    }
    let svd = H.svd(true, true);
    let (Some(U), Some(V_t)) = (svd.u, svd.v_t) else {
        return Err(CalibError::Degenerate {
            reason: "SVD failed".to_owned(),
        });
    };
    let s = svd.singular_values;
    let mut order = [0usize, 1, 2];
    order.sort_by(|&i, &j| s[j].total_cmp(&s[i]));
    if s[order[1]] <= 1e-12 * s[order[0]].max(1e-300) {
        return Err(CalibError::Degenerate {
            reason: "the registration points are collinear".to_owned(),
        });
    }
    let V = V_t.transpose();
    let d = (V * U.transpose()).determinant().signum();
    let mut D = Matrix3::identity();
    D[(order[2], order[2])] = d;
    let R = V * D * U.transpose();
    let rotation = UnitQuaternion::from_rotation_matrix(&Rotation3::from_matrix_unchecked(R));
    let t = c_b - rotation * c_a;
    let target_from_source = Pose::from_parts(Translation3::from(t), rotation);
    let sq: f64 = source
        .iter()
        .zip(target)
        .map(|(a, b)| (target_from_source * a - b).norm_squared())
        .sum();
    Ok(RigidFit {
        target_from_source,
        rms_m: (sq / n).sqrt(),
    })
}
pub use handover_core::math::look_at;

/// The largest displacement `‖δ p − p‖` a rigid transform `δ` gives any point within
/// `radius_m` of one of `centers` (m): the exact maximum, not a sample.
///
/// With `δ p = R p + t`, rotation angle θ about the unit axis `a`, and `d = δ c − c` at a center
/// `c`, a point `p = c + u`, `‖u‖ ≤ ρ`, moves by `d + (R − I) u`. `(R − I) u` fills the disk of
/// radius `2 sin(θ/2) ρ` perpendicular to `a`, so the maximum over the ball is
/// `sqrt((a · d)² + (‖d − (a · d) a‖ + 2 sin(θ/2) ρ)²)`, and the result is the largest of these
/// over the centers.
///
/// # Examples
/// ```
/// use handover_calib::max_displacement_near;
/// use handover_core::{Point3, Pose, Vector3};
/// // A pure translation moves every point by its length.
/// let delta = Pose::new(Vector3::new(0.003, 0.0, 0.004), Vector3::zeros());
/// let m = max_displacement_near(&delta, &[Point3::new(1.0, 2.0, 0.0)], 0.5);
/// assert!((m - 0.005).abs() < 1e-12);
/// ```
pub fn max_displacement_near(delta: &Pose, centers: &[Point3], radius_m: f64) -> f64 {
    let angle = delta.rotation.angle();
    let axis = delta
        .rotation
        .axis()
        .map_or_else(Vector3::z, |a| a.into_inner());
    let disk = 2.0 * (angle / 2.0).sin() * radius_m.max(0.0);
    centers
        .iter()
        .map(|c| {
            let d = delta * c - c;
            let along = d.dot(&axis);
            let across = (d - axis * along).norm();
            along.hypot(across + disk)
        })
        .fold(0.0, f64::max)
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;

    #[test]
    fn kabsch_recovers_a_random_pose_from_noiseless_points() {
        let truth = Pose::new(Vector3::new(0.3, -1.2, 2.0), Vector3::new(0.4, -2.0, 0.7));
        let src = [
            Point3::new(0.0, 0.0, 0.0),
            Point3::new(0.5, 0.0, 0.0),
            Point3::new(0.2, 0.34, 0.0),
            Point3::new(0.1, 0.1, 0.3),
        ];
        let dst: Vec<_> = src.iter().map(|p| truth * p).collect();
        let fit = kabsch(&src, &dst).unwrap();
        assert!(fit.rms_m < 1e-12);
        assert_relative_eq!(
            fit.target_from_source.to_homogeneous(),
            truth.to_homogeneous(),
            epsilon = 1e-12
        );
    }

    /// Three coplanar points mapped by a proper rotation: the cross-covariance H has a zero
    /// singular value, and for this input the naive `V Uᵀ` is a reflection (det −1). The fix
    /// must return a proper rotation that maps the points exactly.
    #[test]
    fn kabsch_reflection_fix_on_coplanar_points() {
        let src = [
            Point3::new(0.0, 0.0, 0.0),
            Point3::new(0.5, 0.0, 0.0),
            Point3::new(0.2, 0.34, 0.0),
        ];
        let mut naive_reflections = 0;
        for k in 0..40 {
            let a = f64::from(k) * 0.37;
            let truth = Pose::new(
                Vector3::new(0.1 * a.cos(), 0.2, -0.3),
                Vector3::new(a.sin(), (2.0 * a).cos(), 0.5 * a) * 1.3,
            );
            let dst: Vec<_> = src.iter().map(|p| truth * p).collect();
            // Naive Kabsch, without the fix.
            let ca = src.iter().fold(Vector3::zeros(), |s, p| s + p.coords) / 3.0;
            let cb = dst.iter().fold(Vector3::zeros(), |s, p| s + p.coords) / 3.0;
            let mut h = Matrix3::zeros();
            for (p, q) in src.iter().zip(&dst) {
                h += (p.coords - ca) * (q.coords - cb).transpose();
            }
            let svd = h.svd(true, true);
            let naive = svd.v_t.unwrap().transpose() * svd.u.unwrap().transpose();
            if naive.determinant() < 0.0 {
                naive_reflections += 1;
            }
            let fit = kabsch(&src, &dst).unwrap();
            let r = fit.target_from_source.rotation.to_rotation_matrix();
            assert_relative_eq!(r.matrix().determinant(), 1.0, epsilon = 1e-9);
            assert!(fit.rms_m < 1e-9, "rms {}", fit.rms_m);
        }
        assert!(
            naive_reflections > 0,
            "the input must exercise the reflection case"
        );
    }

    /// A mirrored point set cannot be fitted by a rotation: the best proper fit leaves a residual.
    #[test]
    fn kabsch_never_returns_a_reflection_for_mirrored_input() {
        let src = [
            Point3::new(0.0, 0.0, 0.0),
            Point3::new(0.5, 0.0, 0.0),
            Point3::new(0.2, 0.34, 0.0),
            Point3::new(0.1, 0.1, 0.3),
        ];
        let dst: Vec<_> = src.iter().map(|p| Point3::new(p.x, p.y, -p.z)).collect();
        let fit = kabsch(&src, &dst).unwrap();
        let r = fit.target_from_source.rotation.to_rotation_matrix();
        assert_relative_eq!(r.matrix().determinant(), 1.0, epsilon = 1e-9);
        assert!(fit.rms_m > 0.01);
    }

    #[test]
    fn kabsch_refuses_collinear_and_short_input() {
        let line = [
            Point3::new(0.0, 0.0, 0.0),
            Point3::new(1.0, 0.0, 0.0),
            Point3::new(2.0, 0.0, 0.0),
        ];
        assert!(matches!(
            kabsch(&line, &line),
            Err(CalibError::Degenerate { .. })
        ));
        assert!(matches!(
            kabsch(&line[..2], &line[..2]),
            Err(CalibError::Degenerate { .. })
        ));
    }

    #[test]
    fn three_point_frame_agrees_with_kabsch_on_a_congruent_triangle() {
        let local = [
            Point3::new(0.0, 0.0, 0.0),
            Point3::new(0.5, 0.0, 0.0),
            Point3::new(0.2075, 0.342, 0.0),
        ];
        let truth = Pose::new(Vector3::new(0.3, 0.1, 1.8), Vector3::new(2.0, 0.3, -0.4));
        let seen: Vec<_> = local.iter().map(|p| truth * p).collect();
        let frame = frame_from_three_points(&seen[0], &seen[1], &seen[2]).unwrap();
        let fit = kabsch(&local, &seen).unwrap();
        assert_relative_eq!(
            frame.to_homogeneous(),
            fit.target_from_source.to_homogeneous(),
            epsilon = 1e-9
        );
        assert!(frame_from_three_points(&seen[0], &seen[0], &seen[2]).is_err());
    }

    /// The closed form bounds every sampled point of the balls and is reached by one of them
    /// (within 0.5 %), over seeded random transforms.
    #[test]
    fn max_displacement_is_the_maximum_over_the_balls() {
        use rand::{Rng, SeedableRng};
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(11);
        let centers = [
            Point3::new(0.2, -0.4, 0.1),
            Point3::new(1.0, -0.3, 0.1),
            Point3::new(0.5, 0.2, 0.1),
        ];
        for _ in 0..50 {
            let delta = Pose::new(
                Vector3::from_fn(|_, _| rng.random_range(-0.01..0.01)),
                Vector3::from_fn(|_, _| rng.random_range(-0.02..0.02)),
            );
            let exact = max_displacement_near(&delta, &centers, 0.5);
            let mut sampled: f64 = 0.0;
            for c in &centers {
                for _ in 0..4000 {
                    let u = Vector3::from_fn(|_, _| rng.random_range(-1.0..1.0));
                    let Some(dir) = u.try_normalize(1e-9) else {
                        continue;
                    };
                    let p = c + dir * 0.5 * rng.random_range(0.0f64..1.0).cbrt();
                    sampled = sampled.max((delta * p - p).norm());
                }
                // The maximiser lies on the sphere: try the surface too.
                for _ in 0..4000 {
                    let u = Vector3::from_fn(|_, _| rng.random_range(-1.0..1.0));
                    if let Some(dir) = u.try_normalize(1e-9) {
                        let p = c + dir * 0.5;
                        sampled = sampled.max((delta * p - p).norm());
                    }
                }
            }
            assert!(sampled <= exact * (1.0 + 1e-12), "{sampled} > {exact}");
            assert!(sampled >= exact * 0.995, "{sampled} << {exact}");
        }
    }
}
