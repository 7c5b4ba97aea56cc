//! Marker detection in one point cloud: crop, table-plane removal, clustering, sphere fits.
//!
//! Each step below is one stage, in its own file; [`detect_marker_candidates`] runs them in
//! this order. Measured timings and accuracies are in the calibration section of
//! `BENCHMARKS.md` at the repository root, not here.
//!
//! # Pipeline
//! 1. **Crop** (`crop.rs`) to the depth range `[min_range_m, max_range_m]` (drops Kinect's zero
//!    "no return" points too).
//! 2. **Table plane** (`plane.rs`) by RANSAC (3-point planes, scored on a fixed random subset,
//!    refitted by least squares on the inliers). Its normal, oriented towards the sensor, is
//!    "up". Only points more than `plane_distance_threshold_m` above it are kept: this cuts the
//!    cones off the table. If no plane holds `min_plane_fraction` of the points, nothing is
//!    removed and "up" is the direction towards the sensor.
//! 3. **Euclidean clustering** (`cluster.rs`) on a voxel grid: points are binned into cubes of
//!    `cluster_voxel_m`; occupied cubes that touch (26-neighbourhood) form one cluster, so points
//!    closer than one voxel edge always share a cluster. Clusters outside
//!    `[min_cluster_points, max_cluster_points]` are dropped.
//! 4. **Cap selection** (`cap.rs`): a marker's sphere is a local top of its cluster (the cone is
//!    below it): a point with at least two neighbours within `2 r` (one when the height prior of
//!    step 6 is available: then two points suffice) is *supported*; every supported point that
//!    is the highest supported point along "up" within `3 r` horizontally anchors a candidate
//!    cap (an unsupported noisy point floating above a sphere neither anchors nor hides its top),
//!    the points within `2 r + 2 τ` of it (`r` the marker radius, `τ` the inlier threshold).
//!    Several anchors per cluster are needed because table points seen at grazing angles have
//!    centimetre noise and can link a marker to clutter in one cluster.
//! 5. **RANSAC sphere** (`ransac.rs`) on the cap (seeded): hypotheses alternate between the exact
//!    sphere through 4 points (accepted only with a radius in `r ± radius_tolerance_m`, the radius
//!    window) and the sphere of radius `r` through 3 points (the center on the far side from the
//!    sensor), and, with the height prior, every third one is the sphere of radius `r` through 2
//!    points with its center at the known height (the far-side solution); each is scored by the
//!    MSAC cost `Σ min((‖p − c‖ − r)², τ²)` over the cap (Torr & Zisserman 2000), which prefers
//!    tight fits where plain inlier counting ties. A point counts only if its outward normal on
//!    the hypothesised sphere faces the sensor: otherwise a center in front of the cap (the cap
//!    read as a concave bowl) fits as well as the true one.
//! 6. **Fixed-radius refit** (`refine.rs`, `sphere_fit.rs`): Gauss–Newton on
//!    `Σ w_i (‖p_i − c‖ − r)²` with the radius fixed at the known `r`, because only a cap is
//!    visible: on a small cap the radius and the center's distance along the ray move the
//!    visible surface almost alike, so a free-radius fit trades one for the other and is biased.
//!    Weights `w_i = 1/σ_i²`, `σ_i² = (σ_z(z_i, θ_i) cos θ_i)² + σ_0²` from the Fankhauser model
//!    ([`crate::fankhauser_axial_sigma_m`], `weights.rs`), θ_i the incidence angle on the sphere
//!    the refit starts from (kept fixed during the iterations): points near the silhouette are
//!    noisier and count less. **Height prior** (the jig's known geometry, `model.rs`): when the
//!    table plane was found and `center_height_m` is set (calibration sets it to the layout's
//!    cone height), the residual `(n · c + d − h) / σ_h` joins the sum, `n · p + d` the height
//!    above the table, σ_h = `center_height_sigma_m`. It removes the worst-determined direction
//!    of a few-point cap (mostly along the ray) and makes two points enough. It is used only if
//!    the RANSAC center is within `2 · center_height_gate_m` of the height, every inlier lies in
//!    the sphere's height band `h ± (r + τ)`, and (with 4 or more inliers) the free-height refit
//!    of the same points is within `center_height_gate_m`; otherwise the fit runs without it, so
//!    the prior never pulls a fit on clutter or on a cone's lower part up to the markers' height.
//! 7. **Outlier rejection** (`refine.rs`): inliers are re-selected from the whole cluster, then
//!    residuals beyond `max(3 σ_MAD, τ_min)` (σ_MAD = 1.4826 · median |residual|) are dropped,
//!    and the refit repeated.
//! 8. **Isolation test** (`isolation.rs`): a sphere on a thin cone has nothing beside it; a cap
//!    that fits a sphere on a flat face (box or cylinder top) does. Candidates with more than
//!    `max(3, isolation_max_fraction · inliers)` cluster points at horizontal distance
//!    `(r + 2τ, 4r]` from the center and height `[−r, 2r]` relative to it are rejected. The band
//!    is narrow on purpose: table points seen at grazing angles have centimetre noise, float
//!    above the table and can join a marker's cluster without being beside its sphere.
//! 9. **Duplicates** (`dedup.rs`) are dropped: a candidate closer than `3 r` to a better one
//!    (more inliers), and, when the table was found, a candidate that lies below another one
//!    within `3 r` horizontally (a marker is the top of its cone; the part of a cone below the
//!    sphere, cut off into its own cluster by the sphere's shadow, can fit a sphere too). Two
//!    spheres of radius `r` cannot be closer than `2 r`.
//! 10. **Cone points** (`cone.rs`; with `cone_base_radius_m` and the height prior): each marker
//!     sits on a cone with its apex at the sphere center and its base on the table. The points
//!     above the table whose depth below the center lies in `(r + 2 τ, height − table cut)` and
//!     that lie within τ of that cone's front face are collected (`cone_points_in_sensor`). The
//!     whole cloud above the table is searched, not only the sphere's cluster: seen from above,
//!     the sphere hides the top of its cone, so cap and cone usually form separate clusters. The
//!     residual of a cone point is `e = (ρ − s tan α) cos α` (`s` the depth below the apex, `ρ`
//!     the distance from the axis, α the half angle) with gradient `g = cos α ρ̂ + sin α n`.
//! 11. **Whole-marker refit** (`whole_marker.rs`, same condition): every candidate within
//!     `center_height_gate_m` of the known height (others stay as they are, so clutter is not
//!     lifted to the markers' height) is refitted as sphere and cone together around its center
//!     (1.5 r): a grid over horizontal offsets at the known height (1 mm steps, MSAC cost) and
//!     then Levenberg–Marquardt on the Huber cost of the points within τ plus the height prior;
//!     the fit must be isolated like step 8, over sphere and cone. A cap of a few points leaves
//!     the center free sideways by up to a radius; the cone, which shows several times as many
//!     points, pins the axis. The refit replaces the candidate if it explains at least as many points as the
//!     cap had inliers; duplicates (within 3 r) are then dropped again, keeping the candidate
//!     with more points.
//!
//! The sphere, the cone and the height prior are one marker model (`model.rs`), shared by the
//! fits here and by the joint refit of [`crate::calibrate_sensor`].
//!
//! All quantities SI (metres), all points and centers in the sensor frame.

mod cap;
mod cluster;
mod cone;
mod crop;
mod dedup;
mod isolation;
mod model;
mod params;
mod plane;
mod ransac;
mod refine;
mod sphere_fit;
mod weights;
mod whole_marker;

use nalgebra::{Matrix3, Unit};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};

use crate::cloud::PointCloud;
use crate::error::CalibError;
use handover_core::{Point3, Vector3};

pub(crate) use crop::crop;
pub(crate) use model::Cone;
pub use model::HeightPrior;
pub use params::DetectionParams;
pub(crate) use plane::points_above;
pub use sphere_fit::refit_fixed_radius;
pub(crate) use weights::{point_weight, surface_point_weight};
pub(crate) use whole_marker::fit_marker_near;

/// One sphere found in a cloud, fitted with the radius fixed.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SphereFit {
    /// Fitted center (m), sensor frame.
    #[serde(alias = "centre_in_sensor")]
    pub center_in_sensor: Point3,
    /// The fixed radius used (m).
    pub radius_m: f64,
    /// RMS of `‖p − c‖ − r` over the inliers (m).
    pub rms_m: f64,
    /// Number of inlier points.
    pub inliers: usize,
    /// Radius of an unconstrained algebraic fit to the same inliers (m), for diagnosis only: it
    /// is biased on a cap, which is why the center comes from the fixed-radius fit.
    pub free_radius_m: f64,
    /// Covariance of the center (m²), first order: `s² (Σ w_i u_i u_iᵀ)⁻¹`, `s²` the reduced χ²
    /// (at least 1).
    #[serde(alias = "centre_covariance_m2")]
    pub center_covariance_m2: Matrix3<f64>,
    /// The inlier points (m), sensor frame; multi-frame calibration refits them pooled.
    pub inlier_points_in_sensor: Vec<Point3>,
    /// The height prior available in this frame (table plane and center height), whether or not
    /// the gate let the fit use it; the pooled multi-frame refit uses it again.
    #[serde(skip)]
    pub height_prior: Option<HeightPrior>,
    /// Points above the table on the visible face of the marker's cone (m), sensor frame (step 10
    /// of the module docs; any cluster); empty without a cone geometry or a height prior.
    #[serde(default)]
    pub cone_points_in_sensor: Vec<Point3>,
}

#[cfg(test)]
impl SphereFit {
    /// A test fit at `center`: 10 inliers, RMS 1 mm, covariance 10⁻⁶ I, no points.
    pub(crate) fn at(center: Point3, radius_m: f64) -> Self {
        Self {
            center_in_sensor: center,
            radius_m,
            rms_m: 0.001,
            inliers: 10,
            free_radius_m: radius_m,
            center_covariance_m2: Matrix3::identity() * 1e-6,
            inlier_points_in_sensor: Vec::new(),
            height_prior: None,
            cone_points_in_sensor: Vec::new(),
        }
    }
}

/// What [`detect_marker_candidates`] found.
#[derive(Debug, Clone, PartialEq)]
pub struct Detection {
    /// Sphere candidates, best (most inliers) first.
    pub candidates: Vec<SphereFit>,
    /// The table normal (towards the sensor), sensor frame, if a plane was found.
    pub table_normal_in_sensor: Option<Unit<Vector3>>,
    /// Distance of the sensor origin above the table plane (m), if a plane was found: the height
    /// of a point `p` above the table is `n · p + table_offset_m`.
    pub table_offset_m: Option<f64>,
    /// Points after cropping.
    pub cropped_points: usize,
    /// Points removed as table.
    pub plane_points: usize,
    /// Clusters examined.
    pub clusters: usize,
}

/// Finds sphere candidates of radius `marker_radius_m` in one cloud: the stages of the module
/// docs, in order. The RANSAC stages (table plane, then the spheres) draw from one generator
/// seeded with `params.seed`.
///
/// # Errors
/// [`CalibError::InvalidConfig`] for invalid parameters or radius.
///
/// # Examples
/// ```
/// use handover_calib::{detect_marker_candidates, look_at, render_marker_cloud, DetectionParams, MarkerLayout, RenderParams};
/// use handover_core::{Point3, Vector3};
/// use rand::SeedableRng;
/// let layout = MarkerLayout::default();
/// let world_from_sensor = look_at(&Point3::new(-0.6, 0.4, 1.0), &Point3::new(0.45, -0.1, 0.1), &Vector3::z()).unwrap();
/// let cloud = render_marker_cloud(&layout, &world_from_sensor, &RenderParams::default(),
///     &mut rand_chacha::ChaCha8Rng::seed_from_u64(3));
/// let found = detect_marker_candidates(&cloud, layout.marker_radius_m, &DetectionParams::default()).unwrap();
/// assert_eq!(found.candidates.len(), 3);
/// ```
pub fn detect_marker_candidates(
    cloud: &PointCloud,
    marker_radius_m: f64,
    params: &DetectionParams,
) -> Result<Detection, CalibError> {
    params.validate()?;
    if !(marker_radius_m.is_finite() && marker_radius_m > 0.0) {
        return Err(CalibError::InvalidConfig {
            what: "marker radius".to_owned(),
            reason: format!("{marker_radius_m} m must be finite and > 0"),
        });
    }
    let r = marker_radius_m;
    let mut rng = ChaCha8Rng::seed_from_u64(params.seed);
    // 1. Crop.
    let cropped = crop(&cloud.points_in_sensor, params);
    // 2. Table plane; the points above it; the height prior of the sphere centers.
    let table = plane::split_table(&cropped, params, &mut rng);
    let prior = table.height_prior(params);
    // 3. Clusters.
    let clusters = cluster::voxel_clusters(&table.above, params.cluster_voxel_m);
    // 4–8. Per cap anchor: RANSAC sphere, refit, outlier rejection, isolation.
    let fits = fit_clusters(
        &table.above,
        &clusters,
        table.normal,
        r,
        prior,
        params,
        &mut rng,
    );
    // 9. Duplicates.
    let mut candidates = dedup::drop_duplicates(fits.candidates, table.normal, r);
    // 10. Cone points.
    cone::attach_cone_points(&mut candidates, &table.above, r, prior.as_ref(), params);
    // 11. Whole-marker refit.
    let candidates =
        whole_marker::refit_whole_markers(candidates, &table.above, r, prior.as_ref(), params);
    Ok(Detection {
        candidates,
        table_normal_in_sensor: table.normal,
        table_offset_m: table.offset_m,
        cropped_points: cropped.len(),
        plane_points: table.plane_points,
        clusters: fits.examined,
    })
}

/// Steps 4–8 over every examined cluster (indices into `points`, the points above the table):
/// each cap anchor ([`cap::cap_anchors`], one neighbour of support with the height prior, two
/// without) gives at most one candidate ([`fit_candidate`]), in cluster and anchor order. "Up" is the table normal, or, without
/// a table, the direction from the cluster towards the sensor ([`cluster::cluster_up`]).
fn fit_clusters(
    points: &[Point3],
    clusters: &[Vec<usize>],
    table_normal: Option<Unit<Vector3>>,
    r: f64,
    prior: Option<HeightPrior>,
    params: &DetectionParams,
    rng: &mut ChaCha8Rng,
) -> ClusterFits {
    let mut candidates = Vec::new();
    let mut examined = 0;
    for cluster in clusters.iter().filter(|c| cluster::examined(c, params)) {
        examined += 1;
        let Some(up) = cluster::cluster_up(points, cluster, table_normal) else {
            continue;
        };
        let min_support = if prior.is_some() { 1 } else { 2 };
        for anchor in cap::cap_anchors(points, cluster, &up, r, min_support) {
            let fit = fit_candidate(points, cluster, anchor, &up, r, prior.as_ref(), params, rng);
            candidates.extend(fit);
        }
    }
    ClusterFits {
        candidates,
        examined,
    }
}

/// The candidates of steps 4–8 and the number of clusters examined.
#[derive(Debug)]
struct ClusterFits {
    candidates: Vec<SphereFit>,
    examined: usize,
}

/// Steps 4–8 for one cap anchor of one cluster: the cap ([`cap::cap_points`]), the RANSAC
/// sphere ([`ransac::ransac_sphere`]), the fixed-radius refit with outlier rejection and the
/// gated height prior ([`refine::ClusterSphere::refine`]) and the isolation test
/// ([`isolation::sphere_is_isolated`]). `None` if the cap has fewer than the fewest inliers
/// (`min_sphere_inliers_with_height` with the prior, else `min_sphere_inliers`) or a stage
/// fails. The candidate's cone points are left empty (step 10 fills them).
#[allow(clippy::too_many_arguments)]
fn fit_candidate(
    points: &[Point3],
    cluster: &[usize],
    anchor: usize,
    up: &Vector3,
    r: f64,
    prior: Option<&HeightPrior>,
    params: &DetectionParams,
    rng: &mut ChaCha8Rng,
) -> Option<SphereFit> {
    let tau = params.sphere_inlier_threshold_m;
    let cap = cap::cap_points(points, cluster, anchor, r, tau);
    // With the height prior two points determine the center (two spheres of radius r through
    // them meet the plane at the known height in at most two points).
    let min_inliers = if prior.is_some() {
        params.min_sphere_inliers_with_height
    } else {
        params.min_sphere_inliers
    };
    if cap.len() < min_inliers {
        return None;
    }
    let start = ransac::ransac_sphere(points, &cap, r, prior, params, rng)?;
    let (center, cov, inliers) = refine::ClusterSphere {
        points,
        cluster,
        r,
        min_inliers,
        params,
    }
    .refine(start, prior)?;
    if !isolation::sphere_is_isolated(points, cluster, &center, up, r, inliers.len(), params) {
        return None;
    }
    let rms = (inliers
        .iter()
        .map(|&i| model::residual(&points[i], &center, r).powi(2))
        .sum::<f64>()
        / inliers.len() as f64)
        .sqrt();
    let free_radius_m =
        sphere_fit::sphere_algebraic(points, &inliers).map_or(f64::NAN, |(_, rr)| rr);
    Some(SphereFit {
        center_in_sensor: center,
        radius_m: r,
        rms_m: rms,
        inliers: inliers.len(),
        free_radius_m,
        center_covariance_m2: cov,
        inlier_points_in_sensor: inliers.iter().map(|&i| points[i]).collect(),
        height_prior: prior.copied(),
        cone_points_in_sensor: Vec::new(),
    })
}
