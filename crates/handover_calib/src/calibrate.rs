//! From marker clouds to `world_from_sensor`: identification, multi-frame averaging,
//! registration, residual report and uncertainty.
//!
//! # Procedure
//! 1. Each cloud (frame) goes through [`crate::detect_marker_candidates`], with the height prior
//!    set to the layout's `cone.height_m` and the cone geometry to the layout's
//!    `cone.base_radius_m` unless the caller set them. When the table was found, candidates whose
//!    height above it differs from the layout's `cone.height_m` by more than `max_height_error_m`
//!    are dropped (the jig stands on the table).
//! 2. **Identification** by pairwise distances: every triple of candidates in every order is
//!    compared with the layout's sides `(d12, d13, d23)`; the triple with the smallest largest side
//!    error wins if that error is below `max_side_error_m`. A second, different candidate set also
//!    within the limit makes the frame ambiguous. With fewer than three candidates, a pair whose
//!    distance matches one side names the missing marker.
//!
//!    **2b. Guided search.** When exactly one marker is missing, every candidate pair that matches
//!    a side predicts, for both of its orders, where the third centre must be (the layout turned
//!    about the table normal); the sphere and its cone are fitted there
//!    ([`crate::detect`] `fit_marker_near`, within `guided_search_radius_m`, at least
//!    `guided_min_points` points, isolated, nothing standing on it). Exactly one distinct
//!    success completes the triple, which then passes the same checks; otherwise the marker is
//!    reported missing. At 2.5 m a sphere can show one or two points while its cone shows ten
//!    or more. The two orders predict mirror images through the pair's midpoint, so a marker
//!    look-alike at the wrong one turns the pose by 180° (see the crate docs).
//! 3. **Orientation check**: the jig normal `(P2 − P1) × (P3 − P1)` must point towards the sensor
//!    (the sensor looks down on the table); otherwise the layout is mirrored, which is what two
//!    markers swapped in the layout file look like.
//! 4. **Averaging** over the frames that passed: per marker, centres farther than
//!    `max(centre_outlier_sigma · σ_MAD, centre_outlier_floor_m)` from the per-axis median are
//!    dropped. The kept frames' inlier points are then pooled (the scene is static) and refitted
//!    once with the radius fixed ([`crate::detect::refit_fixed_radius`]), starting from the mean of
//!    the per-frame centres: one fit over many points has much less small-sample bias than the
//!    mean of few-point fits (at 2.5 m a cap has 3–8 points per frame). If the pooled fit fails or
//!    moves more than 3 r, the mean is used. The centre covariance is the scatter covariance
//!    divided by the number of frames (with ≥ 3 frames), else the fit covariance.
//! 5. **Checks** (refusal): at least `min_frame_fraction` of the frames must pass; each marker's
//!    mean fit RMS ≤ `max_fit_rms_m` and mean sphere inliers ≥ `min_inliers` (or at least one
//!    sphere inlier and `min_cone_points` cone points); the averaged triangle's largest side
//!    error ≤ `max_average_side_error_m`.
//! 6. **Registration**: Kabsch ([`crate::kabsch`]) of the layout centres in the jig frame F_M onto
//!    the averaged centres gives a first `sensor_from_marker_frame`, then a **joint refit** on all
//!    three markers' points at once refines it: Gauss–Newton over the 6 pose parameters
//!    `(δt, ω)` (`R ← exp(ω) R`, `t ← t + δt`) with the jig's exact triangle, minimising
//!    `Σ w_i e_i² + Σ_m ((n · c_m + d − h)/σ_h)²` with Huber weights (k = 1 σ), where `e_i` is a
//!    sphere point's `‖p − c_m‖ − r` or a cone point's distance to its marker's cone
//!    ([`crate::detect`] `Cone::residual`), `w_i` the Fankhauser weight of the point and the last
//!    sum the height priors. A marker seen with two or three sphere points leans on its cone and
//!    on the other two markers instead of tilting the frame alone. The refit is kept unless
//!    singular or moving a centre by more than 3 r; then
//!    `world_from_sensor = world_from_marker_frame · sensor_from_marker_frameᐨ¹`. For an exactly
//!    congruent triangle this equals the three-point frame of notes §7.3
//!    ([`crate::frame_from_three_points`]); with noise it spreads the error over all markers.
//!    `registration_rms_m` describes the Kabsch step.
//! 7. **Uncertainty** by Monte Carlo (seeded, `uncertainty_samples` draws) of the estimate that
//!    was used: with the joint refit, `(δt, ω) ~ N(0, s² (JᵀWJ)⁻¹)` (`s²` its reduced χ², at
//!    least 1); otherwise the centres are redrawn from their covariances and Kabsch repeated.
//!    Each draw then adds independent offsets of `systematic_centre_sigma_m` per axis to the
//!    three centres (as the Kabsch correction they cause): errors no number of frames removes.
//!    Reported: the RMS rotation, the RMS displacement of the markers' centroid, and the 95th
//!    percentile of the exact largest displacement of any point within `workspace_radius_m` of
//!    a marker ([`crate::max_displacement_near`]). Over the 630 seeded one-frame poses at
//!    1.5–2.5 m of BENCHMARKS.md the true workspace error exceeded this p95 once; over the 180
//!    5- and 30-frame poses of its table, never. A p95 above `max_workspace_error_p95_m` is
//!    refused ([`CalibError::UncertaintyTooLarge`]).

use nalgebra::{Matrix3, Matrix6};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, StandardNormal};
use serde::{Deserialize, Serialize};

use crate::cloud::PointCloud;
use crate::detect::{
    Cone, DetectionParams, HeightPrior, SphereFit, detect_marker_candidates, fit_marker_near,
    marker_cone, point_weight, refit_fixed_radius, surface_point_weight,
};
use crate::error::CalibError;
use crate::geometry::{kabsch, max_displacement_near};
use crate::layout::MarkerLayout;
use handover_core::{Point3, Pose, Vector3};

/// Calibration settings.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CalibParams {
    /// Detection settings.
    pub detection: DetectionParams,
    /// Identification limit on the largest side error of one frame's triangle (m). Default 0.020
    /// (half of [`crate::layout::MIN_SIDE_DIFFERENCE_M`], so a wrong order cannot match).
    pub max_side_error_m: f64,
    /// Refusal limit on the largest side error of the averaged triangle (m). Default 0.020.
    pub max_average_side_error_m: f64,
    /// Refusal limit on a marker's mean fit RMS (m). Default 0.005 (σ_z is 3 mm at 2.5 m).
    pub max_fit_rms_m: f64,
    /// Refusal limit on a marker's mean number of sphere inliers per frame. Default 2 (with the
    /// table found, the height prior makes two points enough; see
    /// [`DetectionParams::min_sphere_inliers_with_height`]). A marker with fewer passes only with
    /// at least one sphere point and `min_cone_points` on its cone.
    pub min_inliers: usize,
    /// Cone points per frame (mean) that let a marker with fewer than `min_inliers` (but at least
    /// one) sphere inliers pass. Default 4.
    #[serde(default = "default_min_cone_points")]
    pub min_cone_points: usize,
    /// Candidates whose centre height above the detected table differs from the layout's
    /// `cone.height_m` by more than this (m) are not markers (for example a fit on the part of a
    /// cone below its sphere). Default 0.015. Skipped when no table plane was found.
    pub max_height_error_m: f64,
    /// Fraction of the frames that must yield all three markers. Default 0.5.
    pub min_frame_fraction: f64,
    /// Per-frame centres beyond this many robust σ from the median are dropped. Default 3.
    pub centre_outlier_sigma: f64,
    /// Floor of that outlier distance (m). Default 0.003.
    pub centre_outlier_floor_m: f64,
    /// Monte-Carlo draws for the uncertainty estimate (0 disables it). Default 200.
    pub uncertainty_samples: usize,
    /// The workspace of the report: every point within this distance (m) of a marker centre.
    /// Default 0.5.
    pub workspace_radius_m: f64,
    /// Seed of the Monte-Carlo draws. Default 0.
    pub seed: u64,
    /// Radius (m) around the predicted centre within which the guided search (step 2b) looks for
    /// a marker the free detection missed. Default 0.012; 0 disables the search; at most
    /// [`MAX_GUIDED_SEARCH_RADIUS_M`].
    #[serde(default = "default_guided_search_radius_m")]
    pub guided_search_radius_m: f64,
    /// Fewest points (sphere and cone together) within τ of the marker for the guided search
    /// to accept it. Default 6.
    #[serde(default = "default_guided_min_points")]
    pub guided_min_points: usize,
    /// Refusal limit on the Monte-Carlo 95th percentile of the workspace error (m), see
    /// [`CalibReport::workspace_error_p95_m`]; `inf` (TOML `inf`) accepts any. Default 0.010, the
    /// issue's one-frame accuracy target (at 1.5–2.5 m one frame reports 2–5 mm). Not applied
    /// when `uncertainty_samples` is 0 (no estimate).
    #[serde(default = "default_max_workspace_error_p95_m")]
    pub max_workspace_error_p95_m: f64,
    /// Systematic error of each marker centre (m, σ per axis) that averaging frames cannot
    /// remove: the jig's manufacturing and placement tolerance and sensor effects the noise model
    /// leaves out. It enters only the uncertainty of step 7. Default 0.0005: on the synthetic
    /// benchmark (BENCHMARKS.md) the 30-frame errors, 0.5–1.2 mm in the mean, exceeded a purely
    /// statistical p95 in 40 of 90 poses. For a real jig use its tolerance.
    #[serde(default = "default_systematic_centre_sigma_m")]
    pub systematic_centre_sigma_m: f64,
}

fn default_systematic_centre_sigma_m() -> f64 {
    0.0005
}

fn default_max_workspace_error_p95_m() -> f64 {
    0.010
}

/// Largest accepted `guided_search_radius_m` (m): the search grid grows as its square, and a
/// wider search only finds clutter.
pub const MAX_GUIDED_SEARCH_RADIUS_M: f64 = 0.05;

fn default_min_cone_points() -> usize {
    4
}

fn default_guided_search_radius_m() -> f64 {
    0.012
}

fn default_guided_min_points() -> usize {
    6
}

impl Default for CalibParams {
    fn default() -> Self {
        Self {
            detection: DetectionParams::default(),
            max_side_error_m: 0.020,
            max_average_side_error_m: 0.020,
            max_fit_rms_m: 0.005,
            min_inliers: 2,
            min_cone_points: default_min_cone_points(),
            max_height_error_m: 0.015,
            min_frame_fraction: 0.5,
            centre_outlier_sigma: 3.0,
            centre_outlier_floor_m: 0.003,
            uncertainty_samples: 200,
            workspace_radius_m: 0.5,
            seed: 0,
            guided_search_radius_m: default_guided_search_radius_m(),
            guided_min_points: default_guided_min_points(),
            max_workspace_error_p95_m: default_max_workspace_error_p95_m(),
            systematic_centre_sigma_m: default_systematic_centre_sigma_m(),
        }
    }
}

/// Per-marker residuals.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MarkerReport {
    /// Marker label (1–3).
    pub marker: u8,
    /// Centre (m), sensor frame: the pooled multi-frame refit (see the module docs).
    pub centre_in_sensor_m: [f64; 3],
    /// Frames in which the marker was identified.
    pub frames_detected: usize,
    /// Frames whose centre was kept after outlier rejection.
    pub frames_used: usize,
    /// Mean fixed-radius fit RMS over the used frames (m).
    pub fit_rms_m: f64,
    /// Mean inlier count per used frame.
    pub inliers_mean: f64,
    /// Mean number of points per frame on the visible face of the marker's cone (used by the
    /// joint refit; see [`crate::detect::SphereFit::cone_points_in_sensor`]).
    #[serde(default)]
    pub cone_points_mean: f64,
    /// Mean free-radius (algebraic) fit radius (m), for diagnosis of the cap bias.
    pub free_radius_mean_m: f64,
    /// RMS distance of the per-frame centres from the final centre (m); 0 with one frame.
    pub centre_scatter_m: f64,
    /// Standard deviation of the averaged centre (m): sqrt(trace of its covariance).
    pub centre_sigma_m: f64,
}

/// Residual report of one sensor's calibration.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CalibReport {
    /// Clouds given.
    pub frames_total: usize,
    /// Clouds in which all three markers were identified.
    pub frames_used: usize,
    /// Why the other frames were skipped (one line each).
    pub skipped_frames: Vec<String>,
    /// Per-marker residuals, markers 1, 2, 3.
    pub markers: Vec<MarkerReport>,
    /// Measured minus layout side lengths of the averaged triangle, order (d12, d13, d23) (m).
    pub side_errors_m: [f64; 3],
    /// RMS of the registration of layout centres onto measured centres (m).
    pub registration_rms_m: f64,
    /// Whether the joint refit (step 6) gave the pose; otherwise the Kabsch fit of the centres
    /// did, and the uncertainty describes that.
    #[serde(default)]
    pub joint_refit_used: bool,
    /// Monte-Carlo RMS rotation error (deg).
    pub rotation_sigma_deg: f64,
    /// Monte-Carlo RMS position error at the markers' centroid (m).
    pub translation_sigma_m: f64,
    /// Monte-Carlo 95th percentile of the largest position error over the workspace, all
    /// points within `workspace_radius_m` of a marker (m), computed exactly for each draw by
    /// [`crate::max_displacement_near`].
    pub workspace_error_p95_m: f64,
    /// The workspace radius around each marker (m).
    pub workspace_radius_m: f64,
}

/// The result for one sensor.
#[derive(Debug, Clone, PartialEq)]
pub struct SensorCalibration {
    /// Pose of the sensor in the world frame F_R (robot base); maps sensor points into the world.
    pub world_from_sensor: Pose,
    /// Residuals and uncertainty.
    pub report: CalibReport,
}

/// The three fits of one frame, in marker order.
#[derive(Debug, Clone)]
struct FrameMarkers {
    fits: [SphereFit; 3],
}

/// Side lengths (d12, d13, d23) of three points.
fn sides(p: [&Point3; 3]) -> [f64; 3] {
    [
        (p[1] - p[0]).norm(),
        (p[2] - p[0]).norm(),
        (p[2] - p[1]).norm(),
    ]
}

const PERMUTATIONS: [[usize; 3]; 6] = [
    [0, 1, 2],
    [0, 2, 1],
    [1, 0, 2],
    [1, 2, 0],
    [2, 0, 1],
    [2, 1, 0],
];

/// Identifies the layout markers among one frame's candidates (steps 2–3 of the module docs).
fn identify(
    frame: usize,
    candidates: &[SphereFit],
    layout: &MarkerLayout,
    params: &CalibParams,
) -> Result<FrameMarkers, CalibError> {
    let layout_sides = layout.distances.as_array();
    let limit = params.max_side_error_m;
    let n = candidates.len();
    // Best (largest side error, sorted index set, assignment) per candidate set.
    let mut matches: Vec<(f64, [usize; 3])> = Vec::new();
    let mut best_any = f64::INFINITY;
    for i in 0..n {
        for j in i + 1..n {
            for k in j + 1..n {
                let set = [i, j, k];
                let mut best_here: Option<(f64, [usize; 3])> = None;
                for perm in PERMUTATIONS {
                    let a = [set[perm[0]], set[perm[1]], set[perm[2]]];
                    let s = sides([
                        &candidates[a[0]].centre_in_sensor,
                        &candidates[a[1]].centre_in_sensor,
                        &candidates[a[2]].centre_in_sensor,
                    ]);
                    let err = (0..3)
                        .map(|q| (s[q] - layout_sides[q]).abs())
                        .fold(0.0, f64::max);
                    if best_here.is_none_or(|(e, _)| err < e) {
                        best_here = Some((err, a));
                    }
                }
                if let Some((err, a)) = best_here {
                    best_any = best_any.min(err);
                    if err <= limit {
                        matches.push((err, a));
                    }
                }
            }
        }
    }
    matches.sort_by(|x, y| x.0.total_cmp(&y.0));
    match matches.as_slice() {
        [] => {
            // Which markers can a matching pair account for?
            let mut present: Vec<u8> = Vec::new();
            for i in 0..n {
                for j in i + 1..n {
                    let d =
                        (candidates[i].centre_in_sensor - candidates[j].centre_in_sensor).norm();
                    let pairs = [(1u8, 2u8), (1, 3), (2, 3)];
                    for (q, (a, b)) in pairs.iter().enumerate() {
                        if (d - layout_sides[q]).abs() <= limit {
                            for m in [*a, *b] {
                                if !present.contains(&m) {
                                    present.push(m);
                                }
                            }
                        }
                    }
                }
            }
            if n >= 3 && present.len() == 3 {
                return Err(CalibError::TriangleMismatch {
                    frame,
                    candidates: n,
                    best_side_error_m: best_any,
                    limit_m: limit,
                });
            }
            let missing_markers = if present.len() == 2 {
                (1u8..=3).filter(|m| !present.contains(m)).collect()
            } else if n == 0 {
                vec![1, 2, 3]
            } else {
                Vec::new()
            };
            if n >= 3 && present.len() < 2 {
                return Err(CalibError::TriangleMismatch {
                    frame,
                    candidates: n,
                    best_side_error_m: best_any,
                    limit_m: limit,
                });
            }
            Err(CalibError::MarkerMissing {
                frame,
                found: present.len().min(n),
                candidates: n,
                missing_markers,
            })
        }
        [(err, a), rest @ ..] => {
            let mut set = *a;
            set.sort_unstable();
            if let Some((err2, _)) = rest.iter().find(|(_, b)| {
                let mut s = *b;
                s.sort_unstable();
                s != set
            }) {
                return Err(CalibError::AmbiguousMarkers {
                    frame,
                    best_side_error_m: *err,
                    second_side_error_m: *err2,
                    limit_m: limit,
                });
            }
            let fits = [
                candidates[a[0]].clone(),
                candidates[a[1]].clone(),
                candidates[a[2]].clone(),
            ];
            let (p1, p2, p3) = (
                fits[0].centre_in_sensor,
                fits[1].centre_in_sensor,
                fits[2].centre_in_sensor,
            );
            let normal = (p2 - p1).cross(&(p3 - p1));
            let centroid = Point3::from((p1.coords + p2.coords + p3.coords) / 3.0);
            let to_sensor = -centroid.coords;
            let cos = normal.dot(&to_sensor) / (normal.norm() * to_sensor.norm()).max(1e-300);
            if cos <= 0.0 {
                return Err(CalibError::MirroredLayout {
                    frame,
                    normal_dot_view: cos,
                });
            }
            Ok(FrameMarkers { fits })
        }
    }
}

/// Step 2b, the guided search: one marker is missing, and a pair of candidates matches one side
/// of the layout. For each such pair and both orders, the layout (turned about the table
/// normal, which is the jig's) predicts the missing centre; [`fit_marker_near`] fits the sphere
/// and its cone there within `guided_search_radius_m`. Exactly one distinct success is kept and the
/// triple goes through the normal identification (side errors, orientation); none or several
/// give `None`, and the caller reports the marker as missing.
fn guided_search(
    frame: usize,
    cloud: &PointCloud,
    candidates: &[SphereFit],
    table: Option<(nalgebra::Unit<Vector3>, f64)>,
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
        height_m: det.centre_height_m.unwrap_or(layout.cone.height_m),
        sigma_m: det.centre_height_sigma_m,
    };
    // The detection's crop, then the points above the table cut.
    let above: Vec<Point3> = cloud
        .points_in_sensor
        .iter()
        .copied()
        .filter(|p| det.in_range(p) && n.dot(&p.coords) + offset >= det.plane_distance_threshold_m)
        .collect();
    let r = layout.marker_radius_m;
    let tau = det.sphere_inlier_threshold_m;
    // Nothing stands on a marker: no point within r + τ of the axis from r + 2 τ to 0.1 m above
    // the centre (a post or an edge taller than the spheres fails).
    let uncovered = |fit: &SphereFit| {
        let c = fit.centre_in_sensor;
        !above.iter().any(|p| {
            let d = p - c;
            let h = n.dot(&d);
            h > r + 2.0 * tau && h < 0.1 && (d - n * h).norm() < r + tau
        })
    };
    let in_marker_frame = layout.centres_in_marker_frame();
    let layout_sides = layout.distances.as_array();
    let pairs = [(0usize, 1usize), (0, 2), (1, 2)];
    let horizontal = |v: Vector3, up: &Vector3| (v - up * up.dot(&v)).try_normalize(1e-9);
    let mut found: Vec<(FrameMarkers, Point3)> = Vec::new();
    for i in 0..candidates.len() {
        for j in 0..candidates.len() {
            if i == j {
                continue;
            }
            let (ci, cj) = (
                candidates[i].centre_in_sensor,
                candidates[j].centre_in_sensor,
            );
            for (q, &(a, b)) in pairs.iter().enumerate() {
                if ((cj - ci).norm() - layout_sides[q]).abs() > params.max_side_error_m {
                    continue;
                }
                // i is marker a, j is marker b; k the third.
                let k = 3 - a - b;
                let (Some(xs), Some(xm)) = (
                    horizontal(cj - ci, &n),
                    horizontal(in_marker_frame[b] - in_marker_frame[a], &Vector3::z()),
                ) else {
                    continue;
                };
                let sensor_axes = Matrix3::from_columns(&[xs, n.cross(&xs), n]);
                let marker_axes =
                    Matrix3::from_columns(&[xm, Vector3::z().cross(&xm), Vector3::z()]);
                let rotation = sensor_axes * marker_axes.transpose();
                let predicted = ci + rotation * (in_marker_frame[k] - in_marker_frame[a]);
                let Some(fit) = fit_marker_near(
                    &above,
                    &predicted,
                    r,
                    &prior,
                    det,
                    params.guided_search_radius_m,
                    params.guided_min_points,
                )
                .filter(|f| uncovered(f)) else {
                    continue;
                };
                let centre = fit.centre_in_sensor;
                // Not one of the candidates already used.
                if (centre - ci).norm() < 3.0 * layout.marker_radius_m
                    || (centre - cj).norm() < 3.0 * layout.marker_radius_m
                {
                    continue;
                }
                let triple = [candidates[i].clone(), candidates[j].clone(), fit];
                if let Ok(markers) = identify(frame, &triple, layout, params)
                    && !found
                        .iter()
                        .any(|(_, c)| (c - centre).norm() < 3.0 * layout.marker_radius_m)
                {
                    found.push((markers, centre));
                }
            }
        }
    }
    (found.len() == 1).then(|| found.swap_remove(0).0)
}

fn median_of(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    let n = v.len();
    if n == 0 {
        0.0
    } else if n % 2 == 1 {
        v[n / 2]
    } else {
        0.5 * (v[n / 2 - 1] + v[n / 2])
    }
}

/// Robust average of one marker's per-frame fits: (centre, covariance, kept fits).
fn average_marker(fits: &[&SphereFit], params: &CalibParams) -> (Point3, Matrix3<f64>, Vec<usize>) {
    let med = Point3::new(
        median_of(fits.iter().map(|f| f.centre_in_sensor.x).collect()),
        median_of(fits.iter().map(|f| f.centre_in_sensor.y).collect()),
        median_of(fits.iter().map(|f| f.centre_in_sensor.z).collect()),
    );
    let dist: Vec<f64> = fits
        .iter()
        .map(|f| (f.centre_in_sensor - med).norm())
        .collect();
    // For a 3-D Gaussian the distance has median ≈ 1.54 σ (per axis); σ_axis ≈ median / 1.54.
    let sigma = median_of(dist.clone()) / 1.54;
    let limit = (params.centre_outlier_sigma * sigma * 1.73).max(params.centre_outlier_floor_m);
    let kept: Vec<usize> = (0..fits.len()).filter(|&k| dist[k] <= limit).collect();
    let kept = if kept.is_empty() {
        (0..fits.len()).collect()
    } else {
        kept
    };
    let n = kept.len() as f64;
    let mean = kept.iter().fold(Vector3::zeros(), |s, &k| {
        s + fits[k].centre_in_sensor.coords
    }) / n;
    let cov = if kept.len() >= 3 {
        let mut scatter = Matrix3::zeros();
        for &k in &kept {
            let d = fits[k].centre_in_sensor.coords - mean;
            scatter += d * d.transpose();
        }
        scatter / ((n - 1.0) * n)
    } else {
        kept.iter()
            .fold(Matrix3::zeros(), |s, &k| s + fits[k].centre_covariance_m2)
            / (n * n)
    };
    (Point3::from(mean), cov, kept)
}

/// Huber threshold of the joint refit, in units of each point's σ.
const JOINT_HUBER_K: f64 = 1.0;

/// Step 6 of the module docs: refines `sensor_from_marker_frame` on all markers' inlier points at
/// once, with the jig's known triangle and each marker's height prior: Gauss–Newton over the 6
/// pose parameters on `Σ_m Σ_i w_i ρ(‖p_i − (R P_m + t)‖ − r) + Σ_m ((n · (R P_m + t) + d − h)/σ_h)²`
/// (weights `w_i` as in the per-marker fit, from the Kabsch start; ρ the Huber loss with
/// k = [`JOINT_HUBER_K`] σ, by iteratively reweighted least squares). A marker seen with two
/// points then leans on the other two instead of moving the pose on its own. Returns `None` if
/// the normal equations are singular or a centre moves more than 3 r from the start.
fn joint_refine(
    start: &Pose,
    in_marker_frame: &[Point3; 3],
    points: &[Vec<Point3>],
    cone_points: &[Vec<Point3>],
    priors: &[Option<HeightPrior>],
    r: f64,
    detection: &DetectionParams,
) -> Option<(Pose, Matrix6<f64>)> {
    use nalgebra::{Translation3, UnitQuaternion, Vector6};
    let weights: Vec<Vec<f64>> = points
        .iter()
        .zip(in_marker_frame)
        .map(|(pts, pm)| {
            let c = start * pm;
            pts.iter()
                .map(|p| point_weight(p, &c, detection.noise_floor_m))
                .collect()
        })
        .collect();
    let cones: Vec<Option<Cone>> = priors
        .iter()
        .map(|h| marker_cone(h.as_ref(), detection))
        .collect();
    let cone_weights: Vec<Vec<f64>> = cone_points
        .iter()
        .zip(in_marker_frame)
        .zip(&cones)
        .map(|((pts, pm), cone)| {
            let c = start * pm;
            pts.iter()
                .map(|p| {
                    cone.and_then(|k| k.residual(p, &c)).map_or(0.0, |(_, g)| {
                        surface_point_weight(p, &g, detection.noise_floor_m)
                    })
                })
                .collect()
        })
        .collect();
    // Huber IRLS (k = 1 σ): a point far off its sphere (a silhouette pixel with centimetre noise
    // that passed the inlier test) counts linearly, not quadratically. Measured at 2.5 m (one
    // frame, 120 seeded poses): accepted poses beyond 10 mm fell from 7 to 4, mean error
    // 4.5 → 4.0 mm.
    let huber_k = JOINT_HUBER_K;
    let mut rotation = start.rotation;
    let mut t = start.translation.vector;
    let mut information = Matrix6::zeros();
    let mut chi2 = 0.0;
    let mut observations = 0usize;
    for _ in 0..20 {
        let mut jtj = Matrix6::zeros();
        let mut jte = Vector6::zeros();
        chi2 = 0.0;
        observations = 0;
        // One residual e of a centre c = R p_m + t with gradient ∂e/∂c: the row
        // J = (∂e/∂c, q × ∂e/∂c) over (δt, ω), since δc = δt + ω × q.
        let mut add = |e: f64, grad_c: &Vector3, q: &Vector3, w: f64| {
            let qg = q.cross(grad_c);
            let j = Vector6::new(grad_c.x, grad_c.y, grad_c.z, qg.x, qg.y, qg.z);
            jtj += j * j.transpose() * w;
            jte += j * (e * w);
            chi2 += w * e * e;
            observations += 1;
        };
        let huber = |e: f64, w: f64| {
            let z = e.abs() * w.sqrt();
            if z > huber_k { w * huber_k / z } else { w }
        };
        for (m, pm) in in_marker_frame.iter().enumerate() {
            let q = rotation * pm.coords;
            let c = q + t;
            for (p, &w) in points[m].iter().zip(&weights[m]) {
                let d = p.coords - c;
                let dist = d.norm();
                if dist < 1e-9 {
                    continue;
                }
                // e = ‖p − c‖ − r, ∂e/∂c = −u.
                let e = dist - r;
                add(e, &(-d / dist), &q, huber(e, w));
            }
            if let Some(cone) = cones.get(m).copied().flatten() {
                for (p, &w) in cone_points[m].iter().zip(&cone_weights[m]) {
                    // ∂e/∂c = −g (the axis direction is the table's, fixed).
                    if let Some((e, g)) = cone.residual(p, &Point3::from(c)) {
                        add(e, &(-g), &q, huber(e, w));
                    }
                }
            }
            if let Some(h) = priors.get(m).copied().flatten() {
                // e = n · c + d − h, ∂e/∂c = n.
                let e = h.normal.dot(&c) + h.offset_m - h.height_m;
                add(e, &h.normal, &q, 1.0 / (h.sigma_m * h.sigma_m));
            }
        }
        information = jtj;
        let damping = 1e-9 * jtj.trace();
        let step = -(jtj + Matrix6::identity() * damping)
            .cholesky()?
            .solve(&jte);
        let dt = Vector3::new(step[0], step[1], step[2]);
        let omega = Vector3::new(step[3], step[4], step[5]);
        rotation = UnitQuaternion::from_scaled_axis(omega) * rotation;
        t += dt;
        if step.norm() < 1e-10 {
            break;
        }
    }
    let refined = Pose::from_parts(Translation3::from(t), rotation);
    let moved = in_marker_frame
        .iter()
        .map(|pm| (refined * pm - start * pm).norm())
        .fold(0.0, f64::max);
    if !(moved.is_finite() && moved <= 3.0 * r) {
        return None;
    }
    // First-order covariance of (δt, ω), scaled by the reduced χ² (at least 1).
    #[allow(clippy::cast_precision_loss)]
    let dof = (observations as f64 - 6.0).max(1.0);
    let covariance = information.try_inverse()? * (chi2 / dof).max(1.0);
    Some((refined, covariance))
}

/// Lower Cholesky factor of a covariance, or the square roots of its diagonal if it is not
/// positive definite.
fn cholesky_or_diagonal<const D: usize>(
    c: &nalgebra::SMatrix<f64, D, D>,
) -> nalgebra::SMatrix<f64, D, D> {
    c.cholesky().map_or_else(
        || nalgebra::SMatrix::from_diagonal(&c.diagonal().map(|v| v.max(0.0).sqrt())),
        |ch| ch.l(),
    )
}

/// The mean of the frames' height priors (table planes of a static scene): mean normal
/// (renormalised), mean offset.
fn mean_prior(priors: impl Iterator<Item = HeightPrior>) -> Option<HeightPrior> {
    let priors: Vec<HeightPrior> = priors.collect();
    let first = *priors.first()?;
    let n = priors.len() as f64;
    let normal = priors.iter().fold(Vector3::zeros(), |s, p| s + p.normal) / n;
    let normal = normal.try_normalize(1e-12)?;
    let offset_m = priors.iter().map(|p| p.offset_m).sum::<f64>() / n;
    Some(HeightPrior {
        normal,
        offset_m,
        ..first
    })
}

/// Calibrates one sensor from one or more clouds of a static scene (see the module docs).
///
/// # Errors
/// [`CalibError::NoData`] without clouds; the first frame's identification error
/// ([`CalibError::MarkerMissing`], [`CalibError::AmbiguousMarkers`],
/// [`CalibError::TriangleMismatch`], [`CalibError::MirroredLayout`]) when fewer than
/// `min_frame_fraction` of the frames pass; [`CalibError::PoorFit`] or
/// [`CalibError::ResidualTooLarge`] when the averaged result fails a check;
/// [`CalibError::UncertaintyTooLarge`] when its uncertainty exceeds `max_workspace_error_p95_m`;
/// [`CalibError::InvalidConfig`] for parameters out of range;
/// [`CalibError::InvalidConfig`] for invalid inputs.
///
/// # Examples
/// ```
/// use handover_calib::{calibrate_sensor, look_at, render_marker_cloud, CalibParams, MarkerLayout, RenderParams};
/// use handover_core::{Point3, Vector3};
/// use rand::SeedableRng;
/// let layout = MarkerLayout::default();
/// let world_from_sensor = look_at(&Point3::new(-0.6, 0.4, 1.0), &Point3::new(0.45, -0.1, 0.1), &Vector3::z()).unwrap();
/// let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(3);
/// let clouds = vec![render_marker_cloud(&layout, &world_from_sensor, &RenderParams::default(), &mut rng)];
/// let calib = calibrate_sensor(&layout, &clouds, &CalibParams::default()).unwrap();
/// let error_m = (calib.world_from_sensor.translation.vector - world_from_sensor.translation.vector).norm();
/// assert!(error_m < 0.02);
/// ```
pub fn calibrate_sensor(
    layout: &MarkerLayout,
    clouds: &[PointCloud],
    params: &CalibParams,
) -> Result<SensorCalibration, CalibError> {
    layout.validate()?;
    params.detection.validate()?;
    for (name, value, low, high) in [
        (
            "guided_search_radius_m",
            params.guided_search_radius_m,
            0.0,
            MAX_GUIDED_SEARCH_RADIUS_M,
        ),
        (
            "systematic_centre_sigma_m",
            params.systematic_centre_sigma_m,
            0.0,
            f64::MAX,
        ),
        (
            "max_workspace_error_p95_m",
            params.max_workspace_error_p95_m,
            0.0,
            f64::INFINITY,
        ),
        (
            "workspace_radius_m",
            params.workspace_radius_m,
            0.0,
            f64::MAX,
        ),
    ] {
        if !(value >= low && value <= high) {
            return Err(CalibError::InvalidConfig {
                what: format!("calibration parameter {name}"),
                reason: format!("{value} must be in [{low}, {high}]"),
            });
        }
    }
    // The jig's known geometry: sphere centres at the cone height above the table.
    let mut detection = params.detection.clone();
    if detection.centre_height_m.is_none() {
        detection.centre_height_m = Some(layout.cone.height_m);
    }
    if detection.cone_base_radius_m.is_none() {
        detection.cone_base_radius_m = Some(layout.cone.base_radius_m);
    }
    let params = &CalibParams {
        detection,
        ..params.clone()
    };
    if clouds.is_empty() {
        return Err(CalibError::NoData {
            reason: "no point cloud was given".to_owned(),
        });
    }
    let mut frames = Vec::new();
    let mut first_error: Option<CalibError> = None;
    let mut skipped = Vec::new();
    for (k, cloud) in clouds.iter().enumerate() {
        let result = if cloud.is_empty() {
            Err(CalibError::NoData {
                reason: format!("cloud {k} is empty"),
            })
        } else {
            detect_marker_candidates(cloud, layout.marker_radius_m, &params.detection).and_then(
                |d| {
                    let table = d.table_normal_in_sensor.zip(d.table_offset_m);
                    let candidates: Vec<SphereFit> =
                        match (d.table_normal_in_sensor, d.table_offset_m) {
                            (Some(n), Some(offset)) => d
                                .candidates
                                .into_iter()
                                .filter(|c| {
                                    let height = n.dot(&c.centre_in_sensor.coords) + offset;
                                    (height - layout.cone.height_m).abs()
                                        <= params.max_height_error_m
                                })
                                .collect(),
                            _ => d.candidates,
                        };
                    match identify(k, &candidates, layout, params) {
                        Err(CalibError::MarkerMissing {
                            missing_markers, ..
                        }) if missing_markers.len() == 1 => {
                            guided_search(k, cloud, &candidates, table, layout, params).ok_or_else(
                                || {
                                    identify(k, &candidates, layout, params)
                                        .err()
                                        .unwrap_or_else(|| CalibError::NoData {
                                            reason: format!("frame {k}: no markers"),
                                        })
                                },
                            )
                        }
                        other => other,
                    }
                },
            )
        };
        match result {
            Ok(f) => frames.push(f),
            Err(e) => {
                skipped.push(e.to_string());
                if first_error.is_none() {
                    first_error = Some(e);
                }
            }
        }
    }
    let needed = ((params.min_frame_fraction * clouds.len() as f64).ceil() as usize).max(1);
    if frames.len() < needed {
        return Err(first_error.unwrap_or_else(|| CalibError::NoData {
            reason: "no frame yielded the markers".to_owned(),
        }));
    }

    let mut centres = [Point3::origin(); 3];
    let mut covariances = [Matrix3::zeros(); 3];
    let mut markers = Vec::with_capacity(3);
    let mut marker_points: Vec<Vec<Point3>> = Vec::with_capacity(3);
    let mut marker_cone_points: Vec<Vec<Point3>> = Vec::with_capacity(3);
    let mut marker_priors: Vec<Option<HeightPrior>> = Vec::with_capacity(3);
    for m in 0..3 {
        let fits: Vec<&SphereFit> = frames.iter().map(|f| &f.fits[m]).collect();
        let (mean_centre, mean_cov, kept) = average_marker(&fits, params);
        // Pooled refit of the kept frames' inliers (static scene): one fit over all points has
        // less small-sample bias than the mean of few-point fits. Fall back to the mean.
        let (centre, cov) = if kept.len() > 1 {
            let pooled: Vec<Point3> = kept
                .iter()
                .flat_map(|&k| fits[k].inlier_points_in_sensor.iter().copied())
                .collect();
            let prior = mean_prior(kept.iter().filter_map(|&k| fits[k].height_prior));
            match refit_fixed_radius(
                &pooled,
                mean_centre,
                layout.marker_radius_m,
                prior.as_ref(),
                &params.detection,
            ) {
                // Keep the scatter-based covariance: it includes frame-to-frame effects.
                Some((c, pooled_cov))
                    if (c - mean_centre).norm() < 3.0 * layout.marker_radius_m =>
                {
                    (
                        c,
                        if kept.len() >= 3 {
                            mean_cov
                        } else {
                            pooled_cov
                        },
                    )
                }
                _ => (mean_centre, mean_cov),
            }
        } else {
            (mean_centre, mean_cov)
        };
        let kn = kept.len() as f64;
        let fit_rms_m = kept.iter().map(|&k| fits[k].rms_m).sum::<f64>() / kn;
        let inliers_mean = kept.iter().map(|&k| fits[k].inliers as f64).sum::<f64>() / kn;
        let cone_points_mean = kept
            .iter()
            .map(|&k| fits[k].cone_points_in_sensor.len() as f64)
            .sum::<f64>()
            / kn;
        let free_radius_mean_m = kept.iter().map(|&k| fits[k].free_radius_m).sum::<f64>() / kn;
        let centre_scatter_m = (kept
            .iter()
            .map(|&k| (fits[k].centre_in_sensor - centre).norm_squared())
            .sum::<f64>()
            / kn)
            .sqrt();
        let label = [1u8, 2, 3][m];
        #[allow(clippy::cast_possible_truncation, clippy::cast_sign_loss)]
        let (inliers_rounded, cone_rounded) = (
            inliers_mean.round() as usize,
            cone_points_mean.round() as usize,
        );
        let enough_points = inliers_rounded >= params.min_inliers
            || (inliers_rounded >= 1 && cone_rounded >= params.min_cone_points);
        if fit_rms_m > params.max_fit_rms_m || !enough_points {
            return Err(CalibError::PoorFit {
                marker: label,
                rms_m: fit_rms_m,
                limit_m: params.max_fit_rms_m,
                inliers: inliers_rounded,
                min_inliers: params.min_inliers,
                cone_points: cone_rounded,
                min_cone_points: params.min_cone_points,
            });
        }
        centres[m] = centre;
        marker_points.push(
            kept.iter()
                .flat_map(|&k| fits[k].inlier_points_in_sensor.iter().copied())
                .collect(),
        );
        marker_cone_points.push(
            kept.iter()
                .flat_map(|&k| fits[k].cone_points_in_sensor.iter().copied())
                .collect(),
        );
        marker_priors.push(mean_prior(
            kept.iter().filter_map(|&k| fits[k].height_prior),
        ));
        covariances[m] = cov;
        markers.push(MarkerReport {
            marker: label,
            centre_in_sensor_m: [centre.x, centre.y, centre.z],
            frames_detected: fits.len(),
            frames_used: kept.len(),
            fit_rms_m,
            inliers_mean,
            cone_points_mean,
            free_radius_mean_m,
            centre_scatter_m,
            centre_sigma_m: cov.trace().max(0.0).sqrt(),
        });
    }
    let measured = sides([&centres[0], &centres[1], &centres[2]]);
    let layout_sides = layout.distances.as_array();
    let side_errors_m = [
        measured[0] - layout_sides[0],
        measured[1] - layout_sides[1],
        measured[2] - layout_sides[2],
    ];
    let worst = side_errors_m.iter().fold(0.0_f64, |a, e| a.max(e.abs()));
    if worst > params.max_average_side_error_m {
        return Err(CalibError::ResidualTooLarge {
            side_error_m: worst,
            limit_m: params.max_average_side_error_m,
        });
    }
    let in_marker_frame = layout.centres_in_marker_frame();
    let fit = kabsch(&in_marker_frame, &centres)?;
    let joint = joint_refine(
        &fit.target_from_source,
        &in_marker_frame,
        &marker_points,
        &marker_cone_points,
        &marker_priors,
        layout.marker_radius_m,
        &params.detection,
    );
    let sensor_from_marker_frame = joint.as_ref().map_or(fit.target_from_source, |(p, _)| *p);
    let world_from_marker_frame = layout.world_from_marker_frame();
    let world_from_sensor = world_from_marker_frame * sensor_from_marker_frame.inverse();

    // Monte-Carlo uncertainty (step 7): draws of the estimate that was used.
    let mut rotation_sq = 0.0;
    let mut centroid_sq = 0.0;
    let mut worst_errors = Vec::with_capacity(params.uncertainty_samples);
    let markers_in_world = layout.centres_in_world();
    let centroid_in_world = Point3::from(
        (markers_in_world[0].coords + markers_in_world[1].coords + markers_in_world[2].coords)
            / 3.0,
    );
    let factors: Vec<Matrix3<f64>> = covariances.iter().map(cholesky_or_diagonal).collect();
    let pose_factor = joint.as_ref().map(|(_, cov)| cholesky_or_diagonal(cov));
    let mut rng = ChaCha8Rng::seed_from_u64(params.seed);
    let sensor_from_world = world_from_sensor.inverse();
    for _ in 0..params.uncertainty_samples {
        let sample_sensor_from_marker = if let Some(l) = &pose_factor {
            // (δt, ω) ~ N(0, Σ): R ← exp(ω) R, t ← t + δt, as in the refit's steps.
            let xi = l * nalgebra::Vector6::from_fn(|_, _| StandardNormal.sample(&mut rng));
            let dt = Vector3::new(xi[0], xi[1], xi[2]);
            let omega = Vector3::new(xi[3], xi[4], xi[5]);
            Pose::from_parts(
                nalgebra::Translation3::from(sensor_from_marker_frame.translation.vector + dt),
                nalgebra::UnitQuaternion::from_scaled_axis(omega)
                    * sensor_from_marker_frame.rotation,
            )
        } else {
            let mut drawn = centres;
            for m in 0..3 {
                let xi = Vector3::from_fn(|_, _| StandardNormal.sample(&mut rng));
                drawn[m] = centres[m] + factors[m] * xi;
            }
            let Ok(sample_fit) = kabsch(&in_marker_frame, &drawn) else {
                continue;
            };
            sample_fit.target_from_source
        };
        // Systematic centre errors (jig tolerance, unmodelled sensor effects) that no number of
        // frames averages away: independent offsets of σ_sys per axis on the three centres,
        // applied as the Kabsch correction they cause.
        let sample_sensor_from_marker = if params.systematic_centre_sigma_m > 0.0 {
            let nominal: Vec<Point3> = in_marker_frame
                .iter()
                .map(|p| sample_sensor_from_marker * p)
                .collect();
            let offset: Vec<Point3> = nominal
                .iter()
                .map(|c| {
                    c + Vector3::from_fn(|_, _| StandardNormal.sample(&mut rng))
                        * params.systematic_centre_sigma_m
                })
                .collect();
            match kabsch(&nominal, &offset) {
                Ok(correction) => correction.target_from_source * sample_sensor_from_marker,
                Err(_) => sample_sensor_from_marker,
            }
        } else {
            sample_sensor_from_marker
        };
        let sample_world_from_sensor =
            world_from_marker_frame * sample_sensor_from_marker.inverse();
        let delta = sample_world_from_sensor * sensor_from_world;
        rotation_sq += delta.rotation.angle().powi(2);
        centroid_sq += (delta * centroid_in_world - centroid_in_world).norm_squared();
        worst_errors.push(max_displacement_near(
            &delta,
            &markers_in_world,
            params.workspace_radius_m,
        ));
    }
    let draws = worst_errors.len().max(1) as f64;
    worst_errors.sort_by(f64::total_cmp);
    #[allow(clippy::cast_possible_truncation, clippy::cast_sign_loss)]
    let p95 = worst_errors
        .get(((worst_errors.len() as f64) * 0.95).floor() as usize)
        .or(worst_errors.last())
        .copied()
        .unwrap_or(0.0);
    let limit_m = params.max_workspace_error_p95_m;
    if params.uncertainty_samples > 0 && p95 > limit_m {
        return Err(CalibError::UncertaintyTooLarge {
            p95_m: p95,
            limit_m,
            workspace_radius_m: params.workspace_radius_m,
        });
    }
    Ok(SensorCalibration {
        world_from_sensor,
        report: CalibReport {
            frames_total: clouds.len(),
            frames_used: frames.len(),
            skipped_frames: skipped,
            markers,
            side_errors_m,
            registration_rms_m: fit.rms_m,
            joint_refit_used: joint.is_some(),
            rotation_sigma_deg: (rotation_sq / draws).sqrt().to_degrees(),
            translation_sigma_m: (centroid_sq / draws).sqrt(),
            workspace_error_p95_m: p95,
            workspace_radius_m: params.workspace_radius_m,
        },
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn fit_at(p: Point3) -> SphereFit {
        SphereFit {
            centre_in_sensor: p,
            radius_m: 0.01,
            rms_m: 0.001,
            inliers: 10,
            free_radius_m: 0.01,
            centre_covariance_m2: Matrix3::identity() * 1e-6,
            inlier_points_in_sensor: Vec::new(),
            height_prior: None,
            cone_points_in_sensor: Vec::new(),
        }
    }

    /// The layout triangle seen from a sensor 2 m above it (normal towards the sensor).
    fn seen(layout: &MarkerLayout, offset: Vector3) -> Vec<SphereFit> {
        let sensor_from_marker_frame = Pose::new(
            Vector3::new(0.0, 0.0, 2.0) + offset,
            Vector3::new(std::f64::consts::PI, 0.0, 0.0),
        );
        layout
            .centres_in_marker_frame()
            .iter()
            .map(|p| fit_at(sensor_from_marker_frame * p))
            .collect()
    }

    #[test]
    fn identification_orders_shuffled_candidates() {
        let layout = MarkerLayout::default();
        let mut c = seen(&layout, Vector3::zeros());
        let truth: Vec<Point3> = c.iter().map(|f| f.centre_in_sensor).collect();
        c.swap(0, 2);
        c.swap(1, 2);
        let id = identify(0, &c, &layout, &CalibParams::default()).unwrap();
        for (fit, expected) in id.fits.iter().zip(&truth) {
            assert_eq!(fit.centre_in_sensor, *expected);
        }
    }

    #[test]
    fn two_matching_triangles_are_ambiguous() {
        let layout = MarkerLayout::default();
        let mut c = seen(&layout, Vector3::zeros());
        c.extend(seen(&layout, Vector3::new(1.5, 0.0, 0.0)));
        let err = identify(3, &c, &layout, &CalibParams::default()).unwrap_err();
        assert!(
            matches!(err, CalibError::AmbiguousMarkers { frame: 3, .. }),
            "{err}"
        );
    }

    #[test]
    fn wrong_triangles_and_pairs_are_reported() {
        let layout = MarkerLayout::default();
        // A triangle 20 % too large: three candidates, no side within 20 mm.
        let big: Vec<SphereFit> = seen(&layout, Vector3::zeros())
            .into_iter()
            .map(|f| fit_at(Point3::from(f.centre_in_sensor.coords * 1.2)))
            .collect();
        let err = identify(0, &big, &layout, &CalibParams::default()).unwrap_err();
        assert!(matches!(err, CalibError::TriangleMismatch { .. }), "{err}");
        // Marker 2 displaced by 5 cm: sides 1-3 still match, so marker 2 is reported missing.
        let mut c = seen(&layout, Vector3::zeros());
        c[1].centre_in_sensor.x += 0.05;
        let err = identify(0, &c, &layout, &CalibParams::default()).unwrap_err();
        match err {
            CalibError::MarkerMissing {
                missing_markers, ..
            } => assert_eq!(missing_markers, vec![2]),
            other => panic!("{other}"),
        }
        // Two candidates d23 apart: markers 2 and 3, so marker 1 is missing.
        let c = seen(&layout, Vector3::zeros());
        let err = identify(0, &c[1..], &layout, &CalibParams::default()).unwrap_err();
        match err {
            CalibError::MarkerMissing {
                missing_markers,
                found: 2,
                ..
            } => assert_eq!(missing_markers, vec![1]),
            other => panic!("{other}"),
        }
    }

    /// The guided search finds a marker the candidates lack, from the other two and the
    /// table, and finds nothing where the marker's points are gone.
    #[test]
    fn guided_search_finds_the_missing_marker() {
        use crate::render::{RenderParams, render_marker_cloud};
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
            centre_height_m: Some(layout.cone.height_m),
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
            .centres_in_world()
            .iter()
            .map(|c| world_from_sensor.inverse() * c)
            .collect();
        let others: Vec<SphereFit> = found
            .candidates
            .iter()
            .filter(|c| (c.centre_in_sensor - truth[1]).norm() > 0.03)
            .cloned()
            .collect();
        assert!(identify(0, &others, &layout, &params).is_err());
        let markers = guided_search(0, &cloud, &others, table, &layout, &params).unwrap();
        for (fit, t) in markers.fits.iter().zip(&truth) {
            assert!((fit.centre_in_sensor - t).norm() < 0.005);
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

    /// The parameters survive a TOML round trip, including `inf` for "accept any uncertainty",
    /// and a file may name only what it changes.
    #[test]
    fn params_round_trip_through_toml() {
        let params = CalibParams {
            max_workspace_error_p95_m: f64::INFINITY,
            ..CalibParams::default()
        };
        let text = toml::to_string(&params).unwrap();
        assert!(text.contains("max_workspace_error_p95_m = inf"), "{text}");
        let back: CalibParams = toml::from_str(&text).unwrap();
        assert_eq!(back, params);
        let default_text = toml::to_string(&CalibParams::default()).unwrap();
        let minimal: String = default_text
            .lines()
            .filter(|l| {
                !["guided_", "max_workspace", "systematic", "min_cone"]
                    .iter()
                    .any(|k| l.starts_with(k))
            })
            .map(|l| format!("{l}\n"))
            .collect();
        let filled: CalibParams = toml::from_str(&minimal).unwrap();
        assert_eq!(filled, CalibParams::default());
    }
}
