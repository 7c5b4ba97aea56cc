//! From marker clouds to `world_from_sensor`: identification, multi-frame averaging,
//! registration, residual report and uncertainty.
//!
//! # Procedure
//! 1. Each cloud (frame) goes through [`crate::detect_marker_candidates`], with the height prior
//!    set to the layout's `cone.height_m` unless the caller set one. When the table was
//!    found, candidates whose height above it differs from the layout's `cone.height_m` by more
//!    than `max_height_error_m` are dropped (the jig stands on the table).
//! 2. **Identification** by pairwise distances: every triple of candidates in every order is
//!    compared with the layout's sides `(d12, d13, d23)`; the triple with the smallest largest side
//!    error wins if that error is below `max_side_error_m`. A second, different candidate set also
//!    within the limit makes the frame ambiguous. With fewer than three candidates, a pair whose
//!    distance matches one side names the missing marker.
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
//!    mean fit RMS ≤ `max_fit_rms_m` and mean inliers ≥ `min_inliers`; the averaged triangle's
//!    largest side error ≤ `max_average_side_error_m`.
//! 6. **Registration**: Kabsch ([`crate::kabsch`]) of the layout centres in the jig frame F_M onto
//!    the averaged centres gives a first `sensor_from_marker_frame`, then a **joint refit** on all
//!    three markers' inlier points at once (Gauss–Newton over the 6 pose parameters with the
//!    jig's exact triangle, the per-point Fankhauser weights (Huber-robust) and the height priors of the
//!    detection) refines it: a marker seen with two or three points leans on the other two instead
//!    of tilting the frame alone (it is kept unless singular or moving a centre by more than
//!    3 r); then
//!    `world_from_sensor = world_from_marker_frame · sensor_from_marker_frameᐨ¹`. For an exactly
//!    congruent triangle this equals the three-point frame of notes §7.3
//!    ([`crate::frame_from_three_points`]); with noise it spreads the error over all markers.
//!    The Monte-Carlo uncertainty below and `registration_rms_m` describe the Kabsch step.
//! 7. **Uncertainty** by Monte Carlo (seeded): centres are redrawn from their covariances, the
//!    registration repeated, and the spread of the rotation and of the mapped position of
//!    workspace points (the markers, their centroid and 14 points 0.5 m from it) reported.

use nalgebra::Matrix3;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, StandardNormal};
use serde::{Deserialize, Serialize};

use crate::cloud::PointCloud;
use crate::detect::{
    DetectionParams, HeightPrior, SphereFit, detect_marker_candidates, point_weight,
    refit_fixed_radius,
};
use crate::error::CalibError;
use crate::geometry::kabsch;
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
    /// Refusal limit on a marker's mean inlier count. Default 2 (with the table found, the
    /// height prior makes two points enough; see [`DetectionParams::min_sphere_inliers_with_height`]).
    pub min_inliers: usize,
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
    /// Radius of the workspace around the markers' centroid used in the report (m). Default 0.5.
    pub workspace_radius_m: f64,
    /// Seed of the Monte-Carlo draws. Default 0.
    pub seed: u64,
}

impl Default for CalibParams {
    fn default() -> Self {
        Self {
            detection: DetectionParams::default(),
            max_side_error_m: 0.020,
            max_average_side_error_m: 0.020,
            max_fit_rms_m: 0.005,
            min_inliers: 2,
            max_height_error_m: 0.015,
            min_frame_fraction: 0.5,
            centre_outlier_sigma: 3.0,
            centre_outlier_floor_m: 0.003,
            uncertainty_samples: 200,
            workspace_radius_m: 0.5,
            seed: 0,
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
    /// Monte-Carlo RMS rotation error (deg).
    pub rotation_sigma_deg: f64,
    /// Monte-Carlo RMS position error at the markers' centroid (m).
    pub translation_sigma_m: f64,
    /// Monte-Carlo 95th percentile of the largest position error over the workspace points (m).
    pub workspace_error_p95_m: f64,
    /// The workspace radius those points lie at (m).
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
    priors: &[Option<HeightPrior>],
    r: f64,
    detection: &DetectionParams,
) -> Option<Pose> {
    use nalgebra::{Matrix6, Translation3, UnitQuaternion, Vector6};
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
    // Huber IRLS (k = 1 σ): a point far off its sphere (a silhouette pixel with centimetre noise
    // that passed the inlier test) counts linearly, not quadratically. Measured at 2.5 m (one
    // frame, 120 seeded poses): accepted poses beyond 10 mm fell from 7 to 4, mean error
    // 4.5 → 4.0 mm.
    let huber_k = JOINT_HUBER_K;
    let mut rotation = start.rotation;
    let mut t = start.translation.vector;
    for _ in 0..20 {
        let mut jtj = Matrix6::zeros();
        let mut jte = Vector6::zeros();
        for (m, pm) in in_marker_frame.iter().enumerate() {
            let q = rotation * pm.coords;
            let c = q + t;
            for (p, &w) in points[m].iter().zip(&weights[m]) {
                let d = p.coords - c;
                let dist = d.norm();
                if dist < 1e-9 {
                    continue;
                }
                let u = d / dist;
                // e = ‖p − c‖ − r, ∂e/∂t = −u, ∂e/∂ω = −(q × u).
                let qu = q.cross(&u);
                let j = Vector6::new(-u.x, -u.y, -u.z, -qu.x, -qu.y, -qu.z);
                let e = dist - r;
                let z = e.abs() * w.sqrt();
                let w = if z > huber_k { w * huber_k / z } else { w };
                jtj += j * j.transpose() * w;
                jte += j * (e * w);
            }
            if let Some(h) = priors.get(m).copied().flatten() {
                let wh = 1.0 / (h.sigma_m * h.sigma_m);
                let e = h.normal.dot(&c) + h.offset_m - h.height_m;
                let qn = q.cross(&h.normal);
                let j = Vector6::new(h.normal.x, h.normal.y, h.normal.z, qn.x, qn.y, qn.z);
                jtj += j * j.transpose() * wh;
                jte += j * (e * wh);
            }
        }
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
    (moved.is_finite() && moved <= 3.0 * r).then_some(refined)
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

fn workspace_points(centres_in_world: &[Point3; 3], radius: f64) -> Vec<Point3> {
    let centroid = Point3::from(
        (centres_in_world[0].coords + centres_in_world[1].coords + centres_in_world[2].coords)
            / 3.0,
    );
    let mut pts: Vec<Point3> = centres_in_world.to_vec();
    pts.push(centroid);
    for k in 0..3 {
        for s in [-1.0, 1.0] {
            let mut d = Vector3::zeros();
            d[k] = s * radius;
            pts.push(centroid + d);
        }
    }
    let c = radius / 3f64.sqrt();
    for sx in [-1.0, 1.0] {
        for sy in [-1.0, 1.0] {
            for sz in [-1.0, 1.0] {
                pts.push(centroid + Vector3::new(sx * c, sy * c, sz * c));
            }
        }
    }
    pts
}

/// Calibrates one sensor from one or more clouds of a static scene (see the module docs).
///
/// # Errors
/// [`CalibError::NoData`] without clouds; the first frame's identification error
/// ([`CalibError::MarkerMissing`], [`CalibError::AmbiguousMarkers`],
/// [`CalibError::TriangleMismatch`], [`CalibError::MirroredLayout`]) when fewer than
/// `min_frame_fraction` of the frames pass; [`CalibError::PoorFit`] or
/// [`CalibError::ResidualTooLarge`] when the averaged result fails a check;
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
    // The jig's known geometry: sphere centres at the cone height above the table.
    let mut detection = params.detection.clone();
    if detection.centre_height_m.is_none() {
        detection.centre_height_m = Some(layout.cone.height_m);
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
                    identify(k, &candidates, layout, params)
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
        let free_radius_mean_m = kept.iter().map(|&k| fits[k].free_radius_m).sum::<f64>() / kn;
        let centre_scatter_m = (kept
            .iter()
            .map(|&k| (fits[k].centre_in_sensor - centre).norm_squared())
            .sum::<f64>()
            / kn)
            .sqrt();
        let label = [1u8, 2, 3][m];
        #[allow(clippy::cast_possible_truncation, clippy::cast_sign_loss)]
        let inliers_rounded = inliers_mean.round() as usize;
        if fit_rms_m > params.max_fit_rms_m || inliers_rounded < params.min_inliers {
            return Err(CalibError::PoorFit {
                marker: label,
                rms_m: fit_rms_m,
                limit_m: params.max_fit_rms_m,
                inliers: inliers_rounded,
                min_inliers: params.min_inliers,
            });
        }
        centres[m] = centre;
        marker_points.push(
            kept.iter()
                .flat_map(|&k| fits[k].inlier_points_in_sensor.iter().copied())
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
    let sensor_from_marker_frame = joint_refine(
        &fit.target_from_source,
        &in_marker_frame,
        &marker_points,
        &marker_priors,
        layout.marker_radius_m,
        &params.detection,
    )
    .unwrap_or(fit.target_from_source);
    let world_from_marker_frame = layout.world_from_marker_frame();
    let world_from_sensor = world_from_marker_frame * sensor_from_marker_frame.inverse();

    // Monte-Carlo uncertainty.
    let mut rotation_sq = 0.0;
    let mut centroid_sq = 0.0;
    let mut worst_errors = Vec::with_capacity(params.uncertainty_samples);
    let workspace = workspace_points(&layout.centres_in_world(), params.workspace_radius_m);
    let factors: Vec<Matrix3<f64>> = covariances
        .iter()
        .map(|c| {
            c.cholesky().map_or_else(
                || Matrix3::from_diagonal(&c.diagonal().map(|v| v.max(0.0).sqrt())),
                |ch| ch.l(),
            )
        })
        .collect();
    let mut rng = ChaCha8Rng::seed_from_u64(params.seed);
    let sensor_from_world = world_from_sensor.inverse();
    for _ in 0..params.uncertainty_samples {
        let mut drawn = centres;
        for m in 0..3 {
            let xi = Vector3::from_fn(|_, _| StandardNormal.sample(&mut rng));
            drawn[m] = centres[m] + factors[m] * xi;
        }
        let Ok(sample_fit) = kabsch(&in_marker_frame, &drawn) else {
            continue;
        };
        let sample_world_from_sensor =
            world_from_marker_frame * sample_fit.target_from_source.inverse();
        let delta = sample_world_from_sensor * sensor_from_world;
        rotation_sq += delta.rotation.angle().powi(2);
        centroid_sq += (delta * workspace[3] - workspace[3]).norm_squared();
        let worst_here = workspace
            .iter()
            .map(|p| (delta * p - p).norm())
            .fold(0.0, f64::max);
        worst_errors.push(worst_here);
    }
    let draws = worst_errors.len().max(1) as f64;
    worst_errors.sort_by(f64::total_cmp);
    #[allow(clippy::cast_possible_truncation, clippy::cast_sign_loss)]
    let p95 = worst_errors
        .get(((worst_errors.len() as f64) * 0.95).floor() as usize)
        .or(worst_errors.last())
        .copied()
        .unwrap_or(0.0);
    Ok(SensorCalibration {
        world_from_sensor,
        report: CalibReport {
            frames_total: clouds.len(),
            frames_used: frames.len(),
            skipped_frames: skipped,
            markers,
            side_errors_m,
            registration_rms_m: fit.rms_m,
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
}
