//! Per-point weights from the Kinect v2 noise model (Fankhauser et al., ICAR 2015).

use handover_core::{Point3, Vector3};

use crate::defaults;

/// Weight `1 / ((σ_z cos θ)² + σ_0²)` (1/m²) of a point `p` (sensor frame, m) on a surface of
/// outward unit normal `normal`: `σ_z(z, θ)` is [`crate::fankhauser_axial_sigma_m`] at the
/// depth `z = p.z` and the incidence angle θ between the normal and the ray to the sensor, and
/// `σ_z cos θ` the part of the depth noise along the normal; `sigma0` (m) is a noise floor.
/// Points facing away from the sensor get the grazing-angle noise: cos θ is kept ≥ cos 88°.
pub(crate) fn surface_point_weight(p: &Point3, normal: &Vector3, sigma0: f64) -> f64 {
    let depth = p.z.max(1e-3);
    let Some(to_sensor) = (-p.coords).try_normalize(1e-12) else {
        return 0.0;
    };
    let cos_t = normal.dot(&to_sensor).clamp(88f64.to_radians().cos(), 1.0);
    let sigma_z = defaults::fankhauser_axial_sigma_m(depth, cos_t.acos());
    1.0 / ((sigma_z * cos_t).powi(2) + sigma0 * sigma0)
}

/// [`surface_point_weight`] of a point on a sphere of center `c`: the normal is
/// `(p − c)/‖p − c‖`; 0 at the center.
pub(crate) fn point_weight(p: &Point3, c: &Point3, sigma0: f64) -> f64 {
    (p - c)
        .try_normalize(1e-12)
        .map_or(0.0, |normal| surface_point_weight(p, &normal, sigma0))
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Head-on at 2 m (θ = 0) the weight is `1 / (σ_z(2, 0)² + σ_0²)` with σ_z = 1.7 mm; near
    /// the silhouette (θ = 85°) it is `1 / ((σ_z(2, θ) cos θ)² + σ_0²)` with
    /// `σ_z = 1.7 + 0.1 · 2^1.5 · θ² / (π/2 − θ)²` mm, far smaller.
    #[test]
    fn weight_matches_the_noise_model() {
        let p = Point3::new(0.0, 0.0, 2.0);
        let head_on = point_weight(&p, &Point3::new(0.0, 0.0, 2.01), 0.0005);
        let expected = 1.0 / (0.0017f64.powi(2) + 0.0005f64.powi(2));
        assert!(
            (head_on / expected - 1.0).abs() < 1e-9,
            "{head_on} vs {expected}"
        );
        let theta = 85f64.to_radians();
        let grazing = Vector3::new(theta.sin(), 0.0, -theta.cos());
        let angle_term = theta * theta / (std::f64::consts::FRAC_PI_2 - theta).powi(2);
        let sigma_z = (1.7 + 0.1 * 2f64.powf(1.5) * angle_term) * 1e-3;
        let expected = 1.0 / ((sigma_z * theta.cos()).powi(2) + 0.0005f64.powi(2));
        let w = surface_point_weight(&p, &grazing, 0.0005);
        assert!((w / expected - 1.0).abs() < 1e-9, "{w} vs {expected}");
        assert!(w < 0.2 * head_on);
        assert_eq!(point_weight(&p, &p, 0.0005), 0.0);
    }
}
