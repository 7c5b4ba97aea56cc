//! The one marker model shared by every fit: a sphere of known radius whose center is the apex
//! of a cone standing on the table, at a known height above it.
//!
//! Frames: all points and centers are in the sensor frame (Kinect camera space, metres), the
//! sensor at the origin. "Up" is the table normal oriented towards the sensor.

use handover_core::{Point3, Vector3};
use serde::{Deserialize, Serialize};

use super::params::DetectionParams;

/// The known height of a sphere center above the detected table plane, used as a Gaussian
/// prior in the fixed-radius fit: residual `(n · c + d − h) / σ_h`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct HeightPrior {
    /// Table normal (unit, towards the sensor), sensor frame.
    pub normal: Vector3,
    /// Plane offset `d`: the height of a point `p` above the table is `n · p + d` (m).
    pub offset_m: f64,
    /// Expected height of the center above the table (m).
    pub height_m: f64,
    /// Standard deviation of that height (m), > 0.
    pub sigma_m: f64,
}

impl HeightPrior {
    /// Height error of a center `c` (m): `n · c + d − h`.
    pub(crate) fn residual(&self, c: &Point3) -> f64 {
        self.normal.dot(&c.coords) + self.offset_m - self.height_m
    }
}

/// Distance of `p` from the sphere of center `c` and radius `r` (m): `‖p − c‖ − r`.
pub(crate) fn residual(p: &Point3, c: &Point3, r: f64) -> f64 {
    (p - c).norm() - r
}

/// Whether `p` can be a visible point of a sphere centered at `c`: its outward normal must face
/// the sensor (the origin), up to noise (cos ≥ −0.2). Without this a center on the sensor's side
/// of the cap (the cap seen as a concave bowl) fits as well as the true one.
pub(crate) fn faces_sensor(p: &Point3, c: &Point3) -> bool {
    let n = p - c;
    let to_sensor = -p.coords;
    n.dot(&to_sensor) >= -0.2 * n.norm() * to_sensor.norm()
}

/// [`residual`] for inlier tests: back-facing points ([`faces_sensor`]) count as infinitely far.
pub(crate) fn visible_residual(p: &Point3, c: &Point3, r: f64) -> f64 {
    if faces_sensor(p, c) {
        residual(p, c, r)
    } else {
        f64::INFINITY
    }
}

/// Two unit vectors `(e1, e2)` spanning the plane normal to `up`, with `e2 = up × e1`
/// (`e1 = up × x̂` normalised, or `up × ŷ` when `up` is along x). `None` only for a zero `up`.
pub(crate) fn horizontal_basis(up: &Vector3) -> Option<(Vector3, Vector3)> {
    let e1 = up
        .cross(&Vector3::x())
        .try_normalize(1e-6)
        .or_else(|| up.cross(&Vector3::y()).try_normalize(1e-6))?;
    Some((e1, up.cross(&e1)))
}

/// The marker's cone: apex at the sphere center, axis along `−n` (the table normal `n`), half
/// angle `α` with `tan α = base_radius / height`, `height` from the apex down to the table.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct Cone {
    /// Unit "up" (the table normal, towards the sensor), sensor frame.
    pub up: Vector3,
    /// `tan α`.
    pub tan_half_angle: f64,
    /// Apex to base (m).
    pub height_m: f64,
}

impl Cone {
    /// The cone of a marker from the table (`prior`: normal and center height) and the
    /// detection's `cone_base_radius_m`; `None` if either is unknown or the height is not > 0.
    pub fn of_marker(prior: Option<&HeightPrior>, params: &DetectionParams) -> Option<Self> {
        let h = prior?;
        let base = params.cone_base_radius_m?;
        (h.height_m > 0.0).then(|| Self {
            up: h.normal,
            tan_half_angle: base / h.height_m,
            height_m: h.height_m,
        })
    }

    /// Signed distance of `p` from the cone surface of apex `apex` and the outward unit normal
    /// there, `(e, g)`: with `d = p − apex`, `s = −n · d` (depth below the apex),
    /// `ρ = ‖d + n s‖` (distance from the axis), `e = (ρ − s tan α) cos α` and
    /// `g = ∂e/∂p = cos α ρ̂ + sin α n`. `None` on the axis.
    pub fn residual(&self, p: &Point3, apex: &Point3) -> Option<(f64, Vector3)> {
        let d = p - apex;
        let s = -self.up.dot(&d);
        let radial = d + self.up * s;
        let rho = radial.norm();
        let rho_hat = radial.try_normalize(1e-12)?;
        let cos_a = 1.0 / (1.0 + self.tan_half_angle * self.tan_half_angle).sqrt();
        let sin_a = self.tan_half_angle * cos_a;
        Some((
            (rho - s * self.tan_half_angle) * cos_a,
            rho_hat * cos_a + self.up * sin_a,
        ))
    }

    /// Depth of `p` below the apex along the axis (m).
    pub fn depth_below(&self, p: &Point3, apex: &Point3) -> f64 {
        -self.up.dot(&(p - apex))
    }
}

/// The whole marker as every fit sees it: the sphere of `radius_m` on its [`Cone`], the inlier
/// threshold τ and the depth below the center where the visible cone ends (the table cut).
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct MarkerModel {
    /// Sphere radius `r` (m).
    pub radius_m: f64,
    /// The cone under the sphere.
    pub cone: Cone,
    /// Inlier threshold τ (m), `sphere_inlier_threshold_m`.
    pub tau_m: f64,
    /// Depth below the center (m) of the lowest point above the table cut:
    /// `cone height − plane_distance_threshold_m`.
    pub lowest_m: f64,
}

impl MarkerModel {
    /// The model from the radius, the table (`prior`) and the detection settings; `None`
    /// without a cone geometry or a height prior (see [`Cone::of_marker`]).
    pub fn new(r: f64, prior: Option<&HeightPrior>, params: &DetectionParams) -> Option<Self> {
        let cone = Cone::of_marker(prior, params)?;
        Some(Self {
            radius_m: r,
            cone,
            tau_m: params.sphere_inlier_threshold_m,
            lowest_m: cone.height_m - params.plane_distance_threshold_m,
        })
    }

    /// Residual of `p` against the whole marker centered at `center`, with the outward unit
    /// normal: the nearer of the two surfaces that can show `p` (the sphere if `p` faces the
    /// sensor on it and lies no lower than `r + τ` below the center, the cone from `r / 2`
    /// below the center down to the table cut, facing the sensor). `None` if neither can.
    pub fn residual(&self, p: &Point3, center: &Point3) -> Option<(f64, Vector3)> {
        let r = self.radius_m;
        let s = self.cone.depth_below(p, center);
        let sphere = (s <= r + self.tau_m && faces_sensor(p, center))
            .then(|| {
                (p - center)
                    .try_normalize(1e-12)
                    .map(|u| (residual(p, center, r), u))
            })
            .flatten();
        let on_cone = (s > 0.5 * r && s < self.lowest_m)
            .then(|| self.cone.residual(p, center))
            .flatten()
            .filter(|(_, g)| g.dot(&(-p.coords)) > 0.0);
        match (sphere, on_cone) {
            (Some(a), Some(b)) => Some(if a.0.abs() <= b.0.abs() { a } else { b }),
            (a, b) => a.or(b),
        }
    }

    /// Whether `p` counts as a sphere point of the marker at `center`: no lower than `r + τ`
    /// below it, facing the sensor and within τ of the sphere.
    pub fn on_sphere(&self, p: &Point3, center: &Point3) -> bool {
        self.cone.depth_below(p, center) <= self.radius_m + self.tau_m
            && faces_sensor(p, center)
            && residual(p, center, self.radius_m).abs() < self.tau_m
    }
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;
    use rand::{Rng, SeedableRng};
    use rand_chacha::ChaCha8Rng;

    pub(crate) fn test_cone() -> Cone {
        Cone {
            up: Vector3::new(0.1, 0.9, -0.3).normalize(),
            tan_half_angle: 0.1,
            height_m: 0.1,
        }
    }

    /// The cone residual is 0 on the surface and its gradient `g` matches central finite
    /// differences at seeded random points around the cone.
    #[test]
    fn cone_residual_and_gradient() {
        let cone = test_cone();
        let apex = Point3::new(0.2, -0.1, 2.3);
        let e1 = cone.up.cross(&Vector3::x()).normalize();
        let e2 = cone.up.cross(&e1);
        let mut rng = ChaCha8Rng::seed_from_u64(5);
        for _ in 0..200 {
            let s = rng.random_range(0.01..0.1);
            let phi = rng.random_range(0.0..std::f64::consts::TAU);
            let radial = e1 * phi.cos() + e2 * phi.sin();
            let on = apex - cone.up * s + radial * (s * cone.tan_half_angle);
            let (e, _) = cone.residual(&on, &apex).unwrap();
            assert!(e.abs() < 1e-12, "{e}");
            let p = on + Vector3::from_fn(|_, _| rng.random_range(-0.004..0.004));
            let (_, g) = cone.residual(&p, &apex).unwrap();
            assert!((g.norm() - 1.0).abs() < 1e-12);
            let h = 1e-7;
            for k in 0..3 {
                let mut dp = Vector3::zeros();
                dp[k] = h;
                let fd = (cone.residual(&(p + dp), &apex).unwrap().0
                    - cone.residual(&(p - dp), &apex).unwrap().0)
                    / (2.0 * h);
                assert!((fd - g[k]).abs() < 1e-6, "axis {k}: {fd} vs {}", g[k]);
            }
        }
    }

    /// The whole-marker residual picks the sphere on the front of the ball and the cone below
    /// it, with the closed-form distances, and nothing behind the ball.
    #[test]
    fn marker_residual_uses_the_nearer_visible_surface() {
        let up = Vector3::y();
        let model = MarkerModel {
            radius_m: 0.01,
            cone: Cone {
                up,
                tan_half_angle: 0.1,
                height_m: 0.1,
            },
            tau_m: 0.005,
            lowest_m: 0.09,
        };
        let center = Point3::new(0.0, 0.0, 2.0);
        // 1 mm outside the sphere, on its front (towards the sensor at the origin).
        let front = center - Vector3::z() * 0.011;
        let (e, g) = model.residual(&front, &center).unwrap();
        assert!((e - 0.001).abs() < 1e-12 && (g + Vector3::z()).norm() < 1e-12);
        assert!(model.on_sphere(&front, &center));
        // On the cone's front face 50 mm below the apex: ρ = s tan α, so e = 0.
        let on_cone = center - up * 0.05 - Vector3::z() * 0.005;
        let (e, _) = model.residual(&on_cone, &center).unwrap();
        assert!(e.abs() < 1e-12, "{e}");
        assert!(!model.on_sphere(&on_cone, &center));
        // Behind the ball: back-facing on the sphere, above the cone.
        let behind = center + Vector3::z() * 0.01;
        assert!(model.residual(&behind, &center).is_none());
    }

    #[test]
    fn horizontal_basis_is_orthonormal() {
        for up in [
            Vector3::z(),
            Vector3::x(),
            Vector3::new(0.3, -0.8, 0.5).normalize(),
        ] {
            let (e1, e2) = horizontal_basis(&up).unwrap();
            assert!((e1.norm() - 1.0).abs() < 1e-12 && (e2.norm() - 1.0).abs() < 1e-12);
            assert!(e1.dot(&up).abs() < 1e-12 && e2.dot(&up).abs() < 1e-12);
            assert!(e1.dot(&e2).abs() < 1e-12);
        }
    }
}
