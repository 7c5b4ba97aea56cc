//! Physical constants and default values, each with its unit and its source.

/// Kinect v2 depth image width (px), Microsoft's Kinect for Windows v2 specification.
pub const KINECT_V2_DEPTH_WIDTH_PX: usize = 512;
/// Kinect v2 depth image height (px), Microsoft's Kinect for Windows v2 specification.
pub const KINECT_V2_DEPTH_HEIGHT_PX: usize = 424;
/// Kinect v2 depth focal length along u (px); example intrinsics of one calibrated unit from
/// the CodingTrain Kinect v2 point-cloud example (`CameraParams.pde`).
pub const KINECT_V2_DEPTH_FX_PX: f64 = 365.456;
/// Kinect v2 depth focal length along v (px), same source.
pub const KINECT_V2_DEPTH_FY_PX: f64 = 365.456;
/// Kinect v2 depth principal point u (px), same source.
pub const KINECT_V2_DEPTH_CX_PX: f64 = 254.878;
/// Kinect v2 depth principal point v (px), same source.
pub const KINECT_V2_DEPTH_CY_PX: f64 = 205.395;
/// Kinect v2 shortest valid depth (m), Microsoft's Kinect for Windows v2 specification.
pub const KINECT_V2_MIN_RANGE_M: f64 = 0.5;
/// Kinect v2 longest valid depth (m), Microsoft's Kinect for Windows v2 specification.
pub const KINECT_V2_MAX_RANGE_M: f64 = 4.5;
/// Kinect v2 lateral noise away from shadow edges (px), Fankhauser et al. (ICAR 2015), as
/// implemented in `Kinect_Smoothing` (`_lateral_noise_pf`), where it weights pixel distances,
/// hence pixels.
pub const FANKHAUSER_LATERAL_SIGMA_PX: f64 = 1.6;
/// Rays hitting a surface more obliquely than this incidence angle (deg) return no depth.
/// A modelling choice: the Fankhauser angle term diverges at 90°.
pub const MAX_INCIDENCE_DEG: f64 = 85.0;
/// Marker sphere radius (m): "a spherical protruding tip of a 10 mm radius" (paper §4.1).
pub const MARKER_RADIUS_M: f64 = 0.010;

/// Kinect v2 axial (depth) noise: the empirical model of Fankhauser, Bloesch, Rodriguez,
/// Kaestner, Hutter & Siegwart, "Kinect v2 for Mobile Robot Navigation: Evaluation and
/// Modeling" (ICAR 2015), an empirical fit to their measurements:
///
/// ```text
/// σ_z(z, θ) = 1.5 − 0.5 z + 0.3 z² + 0.1 z^{3/2} θ² / (π/2 − θ)²    [mm, z in m, θ in rad]
/// ```
///
/// `z_m` is the depth (m), `incidence_rad` the angle between the ray and the surface normal
/// (rad, clamped to [0, 89.9°]). Returns σ_z in metres.
///
/// # Examples
/// ```
/// let s = handover_calib::fankhauser_axial_sigma_m(2.0, 0.0);
/// assert!((s - 0.0017).abs() < 1e-4); // 1.5 − 0.5 · 2 + 0.3 · 2² = 1.7 mm at 2 m, head-on
/// ```
pub fn fankhauser_axial_sigma_m(z_m: f64, incidence_rad: f64) -> f64 {
    let theta = incidence_rad.clamp(0.0, 89.9_f64.to_radians());
    let half_pi = std::f64::consts::FRAC_PI_2;
    let angle_term = theta * theta / ((half_pi - theta) * (half_pi - theta));
    let sigma_mm = 1.5 - 0.5 * z_m + 0.3 * z_m * z_m + 0.1 * z_m.powf(1.5) * angle_term;
    sigma_mm.max(0.0) * 1e-3
}
